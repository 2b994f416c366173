"""A record fit never loses its answer: the parameters are written the moment Ipopt ends
(before the standard errors, figures and report), a run interrupted after that says what
it kept, Ipopt's progress reaches stderr while it runs, and long records are drawn
decimated so that the figures take a bounded time."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import main
from workbench.identify import CHECKPOINT, identify_study
from workbench.identify.records import IdentificationResult, fit_records, load_study
from workbench.identify.records import problem as fit_problem
from workbench.identify.records.result import FIGURE_SAMPLES, figure_stride


def _study(tmp_path: Path) -> Path:
    """Two short 5 Hz sine records of a viscous + friction force, and their mr_tanh study."""
    data = tmp_path / "data"
    data.mkdir()
    t = np.arange(200) * 0.005
    for name, amp in (("a.txt", 2.0), ("b.txt", 3.0)):
        x = amp * np.sin(2 * np.pi * 5.0 * t)
        v = np.gradient(x, t)
        f = 800.0 * v / 1e3 + 100.0 * np.tanh(v / 5.0)
        np.savetxt(data / name, np.column_stack([t, x, v, f]))
    path = tmp_path / "kept.toml"
    path.write_text(
        'model = "mr_tanh"\ndata_root = "data"\ncolumns = ["t", "x", "v", "F"]\n'
        'units = { x = "mm", v = "mm/s", F = "N" }\nstarts = 1\nthreads = 1\n'
        '[[records]]\nfile = "a.txt"\ncurrent = 0.0\nrole = "fit"\n'
        '[[records]]\nfile = "b.txt"\ncurrent = 0.5\nrole = "validate"\n'
    )
    return path


def test_the_parameters_are_written_before_the_other_files(tmp_path, monkeypatch):
    study, out = _study(tmp_path), tmp_path / "out"
    seen = {}
    write = IdentificationResult.write

    def spy(self, out_dir):
        seen["kept"] = json.loads((Path(out_dir) / CHECKPOINT).read_text())
        seen["summary_before"] = (Path(out_dir) / "summary.json").exists()
        return write(self, out_dir)

    monkeypatch.setattr(IdentificationResult, "write", spy)
    result = identify_study(study, out=out, progress=lambda m: None)
    assert seen["summary_before"] is False  # the checkpoint came first
    kept = seen["kept"]
    assert kept["status"] == result.status and kept["model"] == "mr_tanh"
    assert kept["iterations"] == result.iterations
    assert kept["objective"] == result.objective
    assert kept["parameters"] == result.parameters  # the same fit, to the last digit
    assert kept["units"]["c_0"] == "N s/m"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"] == kept["parameters"]


def test_an_interrupted_run_says_what_it_kept(tmp_path, monkeypatch, capsys):
    study, out = _study(tmp_path), tmp_path / "out"

    def killed(self, out_dir):  # interrupted while writing figures and report
        raise KeyboardInterrupt

    monkeypatch.setattr(IdentificationResult, "write", killed)
    assert main(["identify", str(study), "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert f"the fit Ipopt ended with is kept in {out / CHECKPOINT}" in err
    assert "workbench: interrupted" in err
    kept = json.loads((out / CHECKPOINT).read_text())
    assert kept["status"] == "Solve_Succeeded" and set(kept["parameters"]) >= {"c_0", "beta"}


def test_a_reused_folder_never_shows_an_earlier_summary_beside_a_new_checkpoint(
    tmp_path, monkeypatch, capsys
):
    study, out = _study(tmp_path), tmp_path / "out"
    assert main(["identify", str(study), "--out", str(out)]) == 0
    earlier = json.loads((out / "summary.json").read_text())
    write = IdentificationResult.write

    def killed(self, out_dir):  # the second run is interrupted after its checkpoint
        raise KeyboardInterrupt

    monkeypatch.setattr(IdentificationResult, "write", killed)
    assert main(["identify", str(study), "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "an earlier fit's results in" in err
    assert not (out / "summary.json").exists()  # only this run's checkpoint is left
    assert (out / CHECKPOINT).exists()
    (moved,) = out.glob("earlier-*")
    assert json.loads((moved / "summary.json").read_text()) == earlier  # nothing lost
    assert {p.name for p in moved.iterdir()} >= {"summary.json", "report.md", CHECKPOINT}
    monkeypatch.setattr(IdentificationResult, "write", write)
    assert main(["identify", str(study), "--out", str(out)]) == 0
    assert len(list(out.glob("earlier-*"))) == 2  # the killed run's checkpoint kept too


def test_an_interruption_before_ipopt_ends_keeps_nothing(tmp_path, monkeypatch, capsys):
    study, out = _study(tmp_path), tmp_path / "out"

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("workbench.identify.records.fit._final_run", killed)
    assert main(["identify", str(study), "--out", str(out)]) == 130
    assert "interrupted before Ipopt ended: no fit kept" in capsys.readouterr().err
    assert not (out / CHECKPOINT).exists()


def test_ipopt_reports_its_progress_while_it_runs(tmp_path, monkeypatch):
    monkeypatch.setattr(fit_problem, "PROGRESS_INTERVAL_S", 0.0)  # every evaluation
    lines: list[str] = []
    result = fit_records(load_study(_study(tmp_path)), progress=lines.append)
    running = [m for m in lines if m.startswith("  Ipopt: evaluation")]
    assert running, lines
    # the objectives reported while Ipopt ran come down to the fit's
    objectives = [float(m.split("objective ")[1].split(",")[0]) for m in running]
    assert min(objectives) == pytest.approx(result.objective, rel=1e-2)
    assert max(objectives) > 100 * result.objective  # from a start far above it
    assert all("scaled step" in m for m in running)


def test_long_records_are_drawn_decimated():
    assert figure_stride(1) == 1
    assert figure_stride(FIGURE_SAMPLES) == 1
    assert figure_stride(FIGURE_SAMPLES + 1) == 2
    # 25 s at 3 kHz, the random-stroke record of another lab: every 4th sample
    assert figure_stride(75_000) == 4
    assert 75_000 / figure_stride(75_000) <= FIGURE_SAMPLES
