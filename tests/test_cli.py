"""The command line: JSON on stdout only, files with --out, clear errors and exit codes."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from workbench.cli import main

REPO = Path(__file__).resolve().parents[1]
AT1X = str(REPO / "designs" / "seat_x_AT1x.toml")


def test_evaluate_json_prints_one_object_with_the_interface_keys(capsys):
    assert main(["evaluate", AT1X, "--system", "passive", "--json"]) == 0
    out, err = capsys.readouterr()
    obj = json.loads(out)  # exactly one JSON object, nothing else on stdout
    for key in ("tfe", "travel", "travel_max", "travel_rms"):
        assert isinstance(obj[key], float)
    assert obj["travel"] == obj["travel_max"]  # the design's travel kind is "max"
    assert obj["tfe"] == pytest.approx(1.104, rel=0.03)  # paper Table 1, passive AT1x
    assert obj["travel"] == pytest.approx(5.3e-3, rel=0.2)  # metres
    assert "evaluating" in err


def test_evaluate_out_writes_series_summary_and_figures(tmp_path, capsys):
    assert main(["-q", "evaluate", AT1X, "--out", str(tmp_path)]) == 0
    for name in (
        "timeseries_passive.csv",
        "summary.json",
        "input_psd.png",
        "transmissibility_passive.png",
        "time_history_passive.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["study"]["anchors"] == "inertial"
    assert "casadi" in summary["versions"]
    table = capsys.readouterr().out
    assert "TFE" in table and "mm" in table


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["evaluate", "designs/none.toml"], 2, "does not exist"),
        (["evaluate", AT1X, "--system", "rocket"], 2, "system 'rocket'"),
        # refused before minutes of tracing, not after (0 was silently no check at all)
        (["pareto", AT1X, "--system", "ideal", "--check-grid", "0"], 2, "--check-grid 0"),
        (["pareto", AT1X, "--system", "ideal", "--check-grid", "1"], 2, "at least 2"),
        (
            ["pareto", AT1X, "--system", "active", "--robust", "masses=60,80", "--check-grid", "5"],
            2,
            "does not go with --robust",
        ),
    ],
)
def test_user_mistakes_exit_2_with_one_line_and_no_traceback(argv, code, message):
    proc = subprocess.run(
        [sys.executable, "-m", "workbench.cli", *argv], capture_output=True, text=True, cwd=REPO
    )
    assert proc.returncode == code
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_bad_design_key_exits_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(AT1X).read_text().replace("seed = 1", "seed = -1.0"))
    proc = subprocess.run(
        [sys.executable, "-m", "workbench.cli", "evaluate", str(bad), "--json"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 2
    assert "seed" in proc.stderr and str(bad) in proc.stderr
    assert proc.stdout == ""


def test_run_writes_the_report_and_says_where(tmp_path, capsys):
    design = small_design(tmp_path)
    assert main(["run", str(design), "--out", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "report.md" in out
    report = (tmp_path / "r" / "report.md").read_text()
    assert "| passive (calibrated) |" in report and "| active No. 3 |" in report
    # the best passive seat at the active point's travel, from the passive front's NLP
    assert "| best passive at the active travel |" in report
    assert "best passive seat at the same travel" in report
    assert "## The loop" in report and "**2 ms** later" in report  # what the loop assumes
    assert "integrated accelerometer, high-pass 0.1 Hz" in report
    for name in (
        "fronts.png",
        "transmissibility.png",
        "step_response.png",
        "comparison.csv",
        "pareto_active.json",
        "pareto_passive.json",
        "fronts_rms.png",
        "run.json",
    ):
        assert (tmp_path / "r" / name).stat().st_size > 0, name
    run = json.loads((tmp_path / "r" / "run.json").read_text())
    assert len(run["lq"]) >= 10
    assert run["systems"]["active"]["tfe"] < run["systems"]["passive"]["tfe"]
    best = run["best_passive"]["active"]
    assert best["travel"] <= run["systems"]["active"]["travel"]
    assert set(best["parameters"]) == {"cs", "ds"}
    assert set(run["lq_sampled"]) == {"dlq", "lqg"} and len(run["lq_sampled"]["dlq"]) >= 10


def small_design(tmp_path, points=3, semi_active=False):
    """The AT1x design on a 24 s record with a 3-point front (reduced size)."""
    text = Path(AT1X).read_text().replace('"../data/', f'"{REPO}/data/')
    text = text.replace("duration = 130.0", "duration = 24.0").replace(
        "transient = 10.0", "transient = 4.0"
    )
    text = text.replace("points = 10 ", f"points = {points} ").replace("starts = 3 ", "starts = 1 ")
    text = text.replace("[pareto]\n", "[pareto]\nspread_seeds = 1\n")
    if not semi_active:  # the MR front is the slowest; tests/test_compare.py traces it
        a, b = text.index("\n[semi-active]\n"), text.index("\n[active]\n")
        text = text[:a] + text[b:]
    path = tmp_path / "small.toml"
    path.write_text(text)
    return path


def test_pareto_json_has_the_interface_keys(tmp_path, capsys):
    design = small_design(tmp_path)
    code = main(["pareto", str(design), "--system", "ideal", "--json", "--out", str(tmp_path)])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0
    assert obj["system"] == "ideal"
    assert obj["bounds"] == {"k1": [-1e6, 5e4], "k2": [-1e5, 1e4]}
    assert [p["point"] for p in obj["points"]] == [1, 2, 3]
    assert (obj["min_damping"], obj["extra_delay"], obj["margin"]) == (0.1, 0.005, None)
    for p in obj["points"]:
        assert set(p) >= {"point", "k1", "k2", "tfe", "travel", "travel_rms", "status"}
        assert p["status"] in ("optimal", "infeasible", "failed")
        if p["status"] == "optimal":  # the interface's margins, and the rule kept
            assert p["damping_min"] >= 0.1 and p["delay_margin"] > 0.005
            assert p["gain_margin"] > 1.0 and p["delay_checked"] is True
    assert (tmp_path / "pareto_ideal.png").stat().st_size > 0
    assert (tmp_path / "pareto_ideal.csv").stat().st_size > 0


def test_evaluate_gains_negative_form_and_gains_file(tmp_path, capsys):
    design = small_design(tmp_path)
    assert (
        main(["evaluate", str(design), "--system", "ideal", "--gains=-3000,-1500", "--json"]) == 0
    )
    one = json.loads(capsys.readouterr().out)
    assert one["k1"] == -3000.0 and one["status"] == "ok"
    assert set(one) >= {"tfe", "travel", "travel_rms", "status"}
    gains = tmp_path / "g.csv"
    gains.write_text("k1,k2\n-3000,-1500\n1e5,0\n14000,-10000\n")
    assert (
        main(["evaluate", str(design), "--system", "ideal", "--gains-file", str(gains), "--json"])
        == 0
    )
    many = json.loads(capsys.readouterr().out)
    assert [r["status"] for r in many["results"]] == ["ok", "unstable", "margin"]
    assert many["results"][0]["tfe"] == pytest.approx(one["tfe"], rel=1e-12)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--system", "ideal"], "needs --gains"),
        (["--system", "passive", "--gains=1,2"], "no controller"),
        (["--system", "ideal", "--gains=1"], "two numbers"),
        (["--system", "ideal", "--gains-file", "nope.csv"], "does not exist"),
    ],
)
def test_evaluate_refuses_bad_gain_requests(extra, message):
    proc = subprocess.run(
        [sys.executable, "-m", "workbench.cli", "evaluate", AT1X, *extra],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 2 and message in proc.stderr and "Traceback" not in proc.stderr


def test_gains_file_without_columns_is_refused(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "workbench.cli",
            "evaluate",
            AT1X,
            "--system",
            "ideal",
            "--gains-file",
            str(bad),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 2 and "k1" in proc.stderr


def test_pareto_refuses_idealising_the_passive_seat_and_bad_bounds(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "workbench.cli",
            "pareto",
            AT1X,
            "--system",
            "passive",
            "--idealisations",
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 2 and "passive seat has no control loop" in proc.stderr
    design = small_design(tmp_path)
    design.write_text(design.read_text().replace("k1 = [-1000000.0, 50000.0]", "k1 = [5.0, 1.0]"))
    proc = subprocess.run(
        [sys.executable, "-m", "workbench.cli", "pareto", str(design), "--system", "ideal"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 2 and "lower < upper" in proc.stderr


def test_json_text_of_files_and_stdout_is_the_one_conversion(tmp_path, capsys):
    """``--json`` and the written files share jsonsafe: NaN/inf as null, NumPy and paths plain."""
    import numpy as np

    from workbench.cli import print_json
    from workbench.report import write_json

    obj = {
        "tfe": np.float64(0.5),
        "bad": float("nan"),
        "inf": np.float64(np.inf),
        "n": np.int64(3),
        "k": np.array([1.0, 2.0]),
        "out": tmp_path,
    }
    expected = {"tfe": 0.5, "bad": None, "inf": None, "n": 3, "k": [1.0, 2.0], "out": str(tmp_path)}
    print_json(obj)
    out, _ = capsys.readouterr()
    assert json.loads(out) == expected
    write_json(tmp_path / "x.json", obj)
    assert json.loads((tmp_path / "x.json").read_text()) == expected


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("delay = 0.002 ", "delay = -0.001 ", "[loop] delay: -0.001 s is impossible"),
        ("rate = 500.0 ", "rate = 300.0 ", "does not divide the sample rate"),
        ("min_damping = 0.1 ", "min_damping = 1.0 ", "min_damping: 1.0; expected a damping"),
        ("min_damping = 0.1 ", "min_damping = -0.2 ", "min_damping"),
        (
            "deflection = { noise_rms = 5.0e-6 }",
            "deflection = { noise_rms = -1.0e-6 }",
            "[loop.deflection] noise_rms",
        ),
        ("extra_delay = 0.005 ", "extra_delay = -0.005 ", "extra_delay"),
    ],
)
def test_bad_loop_and_margin_settings_exit_2_naming_the_key(tmp_path, old, new, message):
    text = Path(AT1X).read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new).replace('"../data/', f'"{REPO / "data"}/'))
    proc = subprocess.run(
        [sys.executable, "-m", "workbench.cli", "evaluate", str(bad), "--json"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and str(bad) in proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""


def test_evaluate_reports_the_margins_and_calls_the_ringing_point_unstable(capsys):
    """The idealised loop's active No. 10 (TFE 0.089 with no delay and an ideal velocity)
    in the design's real loop, 2 ms of delay and the accelerometer chain: unstable, its
    least damping ratio negative; a moderate point keeps the rule, with a delay margin
    above the rule's 5 ms and a gain margin above 2."""
    assert main(["evaluate", AT1X, "--system", "active", "--gains=-10453,-66482", "--json"]) == 0
    bad = json.loads(capsys.readouterr().out)
    assert bad["status"] == "unstable" and bad["damping_min"] < 0 and bad["delay_margin"] == 0
    assert main(["evaluate", AT1X, "--system", "active", "--gains=-20000,-3000", "--json"]) == 0
    ok = json.loads(capsys.readouterr().out)
    assert ok["status"] == "ok" and ok["damping_min"] >= 0.1
    assert ok["delay_margin"] > 0.005 and ok["gain_margin"] > 2.0
    iso = ("crest_factor", "vdv_ratio", "mtvv_ratio", "mtvv_aw", "vdv_aw", "rms_unweighted")
    assert all(isinstance(ok[k], float) and ok[k] > 0 for k in (*iso, "peak_acceleration"))
    assert ok["peak_acceleration"] >= ok["rms_unweighted"]  # a peak is at least the rms
