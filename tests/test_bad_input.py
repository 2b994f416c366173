"""The bad-input campaign as tests: one case per class of defect (issue 22).

Each case runs the command line as a user does (a subprocess), and asserts the exit code
2, the key or value named in the one-line message, no traceback, nothing on stdout, and
nothing written to the output folder; the limits are those of :mod:`workbench.limits`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.outputs import LOCK_NAME, OutputLock, install_text, plain_name, write_text

REPO = Path(__file__).resolve().parents[1]
AT1X = REPO / "designs" / "seat_x_AT1x.toml"


def _design(tmp_path: Path, old: str = "", new: str = "", name: str = "d.toml") -> Path:
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    if old:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def _cli(*argv: str, cwd: Path = REPO, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "workbench.cli", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )


def _refused(proc: subprocess.CompletedProcess, *words: str) -> None:
    assert proc.returncode == 2, proc.stderr
    for w in words:
        assert w in proc.stderr, (w, proc.stderr)
    assert "Traceback" not in proc.stderr and proc.stdout == ""


# -- 1. limits, checked when the design is loaded ------------------------------------------
@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ("current_max = 1.0 ", "current_max = 1e6 ", ("semi-active", "current_max", "1000")),
        ("bandwidth_hz = 10.0 ", "bandwidth_hz = 1e9 ", ("[ideal] bandwidth_hz", "limit 1000")),
        ("end_stop_stiffness = 2.0e5", "end_stop_stiffness = 1e15", ("end_stop_stiffness",)),
        ("tau = 0.03 ", "tau = 1e-9 ", ("[active] tau", "substeps")),
        ("force_scale = 0.1 ", "force_scale = 1e6 ", ("force_scale",)),
        ("duration = 130.0 ", "duration = 1e9 ", ("[excitation] duration", "samples")),
        ("fs = 500.0 ", "fs = 1e9 ", ("[excitation] duration", "1e+09 Hz", "GB")),
        ("rms = 0.2582 ", "rms = 1e300 ", ("[excitation] rms", "limit 1000")),
        ("occupant_mass = 90.0 ", "occupant_mass = 1e300 ", ("[body] occupant_mass",)),
    ],
)
def test_values_past_the_limits_are_refused_at_load_in_seconds(tmp_path, old, new, words):
    design = _design(tmp_path, old, new)
    out = tmp_path / "out"
    t0 = time.perf_counter()
    proc = _cli("evaluate", str(design), "--json", "--out", str(out))
    assert time.perf_counter() - t0 < 60  # not minutes of building (a loose bound)
    _refused(proc, str(design), *words)
    assert not out.exists()


def test_a_record_longer_than_the_sample_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    """The row count against MAX_SAMPLES (lowered here to 1000 so that the file is small)."""
    import workbench.studies as studies

    rows = "\n".join(f"{i / 500:.4f},{np.sin(i / 10):.5f}" for i in range(2000))
    (tmp_path / "rec.csv").write_text("t,acc\n" + rows + "\n")
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace('spectrum = "../data/spectra/AT1x.csv"', "").replace(
        'spectrum = "' + str(REPO) + '/data/spectra/AT1x.csv"', 'record = "rec.csv"'
    )
    for key in ("duration = 130.0", "seed = 1\n", "rms = 0.2582"):
        text = text.replace(key, "#")
    text = text.replace("transient = 10.0", "transient = 1.0")
    path = tmp_path / "rec.toml"
    path.write_text(text)
    monkeypatch.setattr(studies.schema, "MAX_SAMPLES", 1000)
    with pytest.raises(InputError, match=r"\[excitation\] record: the record rec.csv is 2e\+03"):
        studies.load_design(path)


# -- 2. no silent wrong result -----------------------------------------------------------
def test_a_gains_row_with_a_field_too_many_is_refused_with_its_line(tmp_path):
    gains = tmp_path / "g.csv"
    gains.write_text("k1,k2\n-1000,-500\n-3000,-1500,7\n")
    proc = _cli("evaluate", str(AT1X), "--system", "ideal", "--gains-file", str(gains))
    _refused(proc, "line 3: 3 fields", "has 2")


def test_gains_and_a_gains_file_together_are_refused(tmp_path):
    gains = tmp_path / "g.csv"
    gains.write_text("k1,k2\n-1000,-500\n")
    proc = _cli(
        "evaluate", str(AT1X), "--system", "ideal", "--gains=-1,-1", "--gains-file", str(gains)
    )
    _refused(proc, "--gains or --gains-file, not both")


@pytest.mark.parametrize("gains", ["--gains=1e200,-1000", "--gains=-1000,-2e9"])
def test_absurd_gains_are_refused(gains):
    proc = _cli("evaluate", str(AT1X), "--system", "semi-active", gains)
    _refused(proc, "beyond the limit of 1e+09")


@pytest.mark.parametrize(
    ("kind", "value", "scale"), [("constant", 0.3, True), ("zero", 0.0, False)]
)
def test_a_record_with_no_excitation_is_refused(tmp_path, kind, value, scale):
    """A constant record (mean removed: round-off left) scaled by rms, or all zeros: no
    excitation, refused (it gave TFE 0.899 and 21.7 mm of travel from round-off)."""
    t = np.arange(5000) / 500
    (tmp_path / "r.csv").write_text("t,acc\n" + "\n".join(f"{a:.4f},{value}" for a in t) + "\n")
    text = AT1X.read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace(f'spectrum = "{REPO}/data/spectra/AT1x.csv"', 'record = "r.csv"')
    text = text.replace("duration = 130.0", "#").replace("seed = 1\n", "\n")
    text = text.replace("transient = 10.0", "transient = 1.0")
    if not scale:
        text = text.replace("rms = 0.2582", "#")
    path = tmp_path / "r.toml"
    path.write_text(text)
    _refused(_cli("evaluate", str(path), "--json"), "has no excitation", "r.csv")


@pytest.mark.parametrize("flag", ["--points", "--starts"])
def test_a_robust_override_of_zero_is_refused_like_the_plain_one(flag):
    for extra in ((), ("--robust", "masses=60,80")):
        proc = _cli("pareto", str(AT1X), "--system", "ideal", *extra, flag, "0")
        _refused(proc, flag.lstrip("-"))


# -- 3. output confined --------------------------------------------------------------------
@pytest.mark.parametrize("name", ["../../x", "/tmp/x", "a/b", "..", ".hidden"])
def test_a_design_name_that_is_not_a_plain_name_is_refused(tmp_path, name):
    design = _design(tmp_path, 'name = "seat_x_AT1x"', f"name = {json.dumps(name)}")
    for argv in (
        ("pareto", str(design), "--system", "ideal"),
        ("export", str(design), "--system", "ideal", "--gains=-1000,-100"),
        ("compare", str(design)),
    ):
        proc = _cli(*argv, cwd=tmp_path)
        _refused(proc, "name:", "is not a plain name")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml"]  # nothing written


def test_a_sweep_named_dot_dot_is_refused(tmp_path):
    (tmp_path / "s.toml").write_text(
        f'name = ".."\ndesign = "{AT1X}"\njob = "evaluate"\nsystems = ["passive"]\n'
        '[vary]\n"body.occupant_mass" = [60.0]\n'
    )
    proc = _cli("sweep", str(tmp_path / "s.toml"), "--executor", "serial", cwd=tmp_path)
    _refused(proc, "name:", "not a plain name")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


# -- 4. safe install -----------------------------------------------------------------------
def test_install_never_writes_through_a_link_and_asks_before_replacing(tmp_path):
    target = tmp_path / "elsewhere.json"
    target.write_text('{"model": "x"}')
    link = tmp_path / "fit.json"
    link.symlink_to(target)
    with pytest.raises(InputError, match="symbolic link"):
        install_text(link, '{"model": "y"}')
    assert target.read_text() == '{"model": "x"}'  # the link's target is untouched
    fit = tmp_path / "own.json"
    fit.write_text(json.dumps({"model": "m", "parameters": {"a": 1.0}, "date": "2026-01-01"}))
    same = json.dumps({"model": "m", "parameters": {"a": 1.0}, "date": "2026-12-17"})
    install_text(fit, same)  # only the date differs: not a different fit
    other = json.dumps({"model": "m", "parameters": {"a": 2.0}})
    with pytest.raises(InputError, match=r"parameter a: 1.0 -> 2.0.*--force"):
        install_text(fit, other)
    install_text(fit, other, force=True)
    assert json.loads(fit.read_text())["parameters"]["a"] == 2.0


def test_force_without_install_is_refused():
    proc = _cli("identify", str(REPO / "identification" / "dmsp20_muscle.toml"), "--force")
    _refused(proc, "--force goes with --install")


# -- 5. one run per output folder, files whole ---------------------------------------------
def test_a_second_run_on_a_held_folder_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "out"
    with OutputLock(out, command="workbench run (test holder)"):
        proc = _cli("evaluate", str(AT1X), "--out", str(out))
        _refused(proc, "is in use by workbench run (test holder)", f"pid {os.getpid()}")
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]  # the second wrote nothing
    # released: a run now goes through (and leaves its files, no temporaries)
    proc = _cli("-q", "evaluate", str(AT1X), "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "timeseries_passive.csv"} <= names
    assert not any(n.endswith(".tmp") for n in names)


def test_a_lock_dies_with_its_holder(tmp_path):
    """A killed holder leaves no stale lock: the kernel releases flock with the process."""
    out = tmp_path / "out"
    code = (
        "import time, sys; from workbench.outputs import OutputLock; "
        f"l = OutputLock({str(out)!r}, 'holder').__enter__(); print('held', flush=True); "
        "time.sleep(60)"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(InputError, match="in use by holder"):
            OutputLock(out).__enter__()
    finally:
        holder.kill()
        holder.wait()
    with OutputLock(out):
        pass


def test_files_are_written_whole(tmp_path):
    path = write_text(tmp_path / "a.txt", "x" * 100_000)
    assert path.read_text() == "x" * 100_000
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


# -- 6. errors found up front --------------------------------------------------------------
def test_an_unwritable_output_folder_is_refused_before_the_work(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as a user who can write a read-only folder (root)")
        t0 = time.perf_counter()
        proc = _cli("pareto", str(AT1X), "--system", "active", "--out", str(ro / "x"))
        _refused(proc, "cannot be written")
        assert time.perf_counter() - t0 < 60  # before any front
    finally:
        ro.chmod(0o700)


def test_a_file_in_place_of_the_output_folder_is_refused_before_the_work(tmp_path):
    blocker = tmp_path / "out"
    blocker.write_text("not a folder")
    proc = _cli("pareto", str(AT1X), "--system", "active", "--out", str(blocker))
    _refused(proc, "cannot be written")


def test_compare_with_a_point_beyond_the_fronts_is_refused_before_tracing(tmp_path):
    t0 = time.perf_counter()
    proc = _cli("compare", str(AT1X), "--point", "99", "--out", str(tmp_path / "c"))
    _refused(proc, "--point 99", "points 1..10")
    assert time.perf_counter() - t0 < 60
    assert not (tmp_path / "c").exists()


def test_weak_messages_now_name_the_problem(tmp_path):
    _refused(_cli("evaluate", str(AT1X), "--system", "rocket"), "--system 'rocket'")
    _refused(_cli("evaluate", str(tmp_path)), "is a folder")
    loop = tmp_path / "loop.toml"
    loop.symlink_to(tmp_path / "loop2.toml")
    (tmp_path / "loop2.toml").symlink_to(loop)
    _refused(_cli("evaluate", str(loop)), "symbolic link loop")


def test_plain_names():
    assert plain_name("seat_x_AT1x.v2") == "seat_x_AT1x.v2"
    for bad in ("", "a/b", "..", "a..b", "/abs", ".hidden", "x" * 200, 3):
        with pytest.raises(InputError, match="not a plain name"):
            plain_name(bad)


def test_absurd_gains_through_the_api_and_the_bounds_are_refused(tmp_path):
    from workbench.studies import load_design

    design = load_design(AT1X)
    with pytest.raises(InputError, match="beyond the limit of 1e\\+09"):
        design.gain_evaluator("semi-active")(1e200, -1000.0)
    bad = _design(tmp_path, "k1 = [-1000000.0, 50000.0]", "k1 = [-1e12, 50000.0]")
    _refused(_cli("evaluate", str(bad)), "[pareto] k1", "beyond the limit")
