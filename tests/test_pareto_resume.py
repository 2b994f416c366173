"""A front's points written as they finish, ``pareto --resume``, progress inside a point."""

import json
from pathlib import Path

import pytest

import workbench.pareto.points_log as points_log
from workbench.cli import main
from workbench.errors import InputError
from workbench.pareto import ParetoSettings
from workbench.pareto.finish import report_point
from workbench.pareto.points_log import PointsLog, points_path

REPO = Path(__file__).resolve().parents[1]


def tiny_design(tmp_path, points=4):
    """The AT1x design's ideal seat alone on an 8 s record, a 4-point front, one start."""
    text = (
        (REPO / "designs" / "seat_x_AT1x.toml").read_text().replace('"../data/', f'"{REPO}/data/')
    )
    text = text.replace("duration = 130.0", "duration = 8.0").replace(
        "transient = 10.0", "transient = 2.0"
    )
    text = text.replace("points = 10 ", f"points = {points} ").replace("starts = 3 ", "starts = 1 ")
    text = text.replace("[pareto]\n", "[pareto]\nspread_seeds = 1\n")
    a, b = text.index("\n[semi-active]\n"), text.index("\n[ideal]\n")
    path = tmp_path / "tiny.toml"
    path.write_text(text[:a] + text[b:])
    return path


def _interrupt_at(monkeypatch, call):
    """Ctrl-C as the ``call``-th point of a run is reported (before it is written)."""
    real, calls = points_log.report_point, []

    def report(*args):
        calls.append(1)
        if len(calls) == call:
            raise KeyboardInterrupt
        real(*args)

    monkeypatch.setattr(points_log, "report_point", report)


def _without_seconds(obj):
    """A front's (or a points file's) JSON without its wall times."""
    if isinstance(obj, dict):
        return {k: _without_seconds(v) for k, v in obj.items() if k != "seconds"}
    if isinstance(obj, list):
        return [_without_seconds(v) for v in obj]
    return obj


def _lines(path):
    return [json.loads(t) for t in path.read_text().splitlines()]


def test_a_resumed_trace_equals_an_uninterrupted_one(tmp_path, monkeypatch, capsys):
    design = tiny_design(tmp_path)
    monkeypatch.setattr("workbench.pareto.progress.PROGRESS_INTERVAL_S", 0.0)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    args = ["pareto", str(design), "--system", "ideal", "--json", "--out"]
    assert main([*args, str(whole)]) == 0
    out, err = capsys.readouterr()
    uninterrupted = json.loads(out)
    # progress inside a point: the start, the ε correction, Ipopt's iteration and objective
    assert "ideal point 1/4: start 1/" in err and "Ipopt iteration" in err
    assert "objective" in err and "ε correction 0" in err
    reference = _lines(points_path(whole, "ideal"))
    assert [e["point"]["point"] for e in reference[1:]] == [1, 4, 2, 3]  # as they finish

    _interrupt_at(monkeypatch, 2)  # killed while No. N is reported: No. 1 written
    assert main([*args, str(cut)]) == 130
    assert [e["point"]["point"] for e in _lines(points_path(cut, "ideal"))[1:]] == [1]
    _interrupt_at(monkeypatch, 3)  # resumed, killed again at No. 3: No. N and No. 2 added
    assert main([*args, str(cut), "--resume"]) == 130
    assert [e["point"]["point"] for e in _lines(points_path(cut, "ideal"))[1:]] == [1, 4, 2]
    monkeypatch.setattr(points_log, "report_point", report_point)
    capsys.readouterr()
    assert main([*args, str(cut), "--resume"]) == 0
    out, err = capsys.readouterr()
    resumed = json.loads(out)
    assert "resumed after 3 of 4 points" in err
    # the same front, key for key (but the wall times), and the same points file
    assert resumed["points"][0]["tfe"] == uninterrupted["points"][0]["tfe"]
    assert _without_seconds(resumed) == _without_seconds(uninterrupted)
    assert _without_seconds(_lines(points_path(cut, "ideal"))) == _without_seconds(reference)
    for name in ("pareto_ideal.json", "pareto_ideal.csv"):
        assert (cut / name).stat().st_size > 0

    # a points file of other settings is refused, naming them
    capsys.readouterr()
    assert main([*args, str(cut), "--resume", "--points", "5"]) == 2
    assert "points 4 (this run: 5)" in capsys.readouterr().err


def test_resume_without_a_points_file_is_refused(tmp_path, capsys):
    design = tiny_design(tmp_path)
    args = ["pareto", str(design), "--system", "ideal", "--out", str(tmp_path / "r"), "--resume"]
    assert main(args) == 2
    assert "no points file points_ideal.jsonl" in capsys.readouterr().err
    assert main([*args, "--epsilon", "0.004"]) == 2
    assert "no points file points_ideal_epsilon.jsonl" in capsys.readouterr().err


def test_a_resumed_epsilon_run_equals_an_uninterrupted_one(tmp_path, monkeypatch, capsys):
    design = tiny_design(tmp_path)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    args = ["pareto", str(design), "--system", "ideal", "--epsilon", "0.004,0.008,0.006"]
    args += ["--json", "--out"]
    assert main([*args, str(whole)]) == 0
    uninterrupted = json.loads(capsys.readouterr().out)
    reference = _lines(points_path(whole, "ideal_epsilon"))
    assert reference[0]["epsilons"] == [0.004, 0.008, 0.006]
    assert [e["point"]["point"] for e in reference[1:]] == [1, 2, 3]  # in the given order
    _interrupt_at(monkeypatch, 3)  # killed as No. 3 is reported: No. 1 and No. 2 written
    assert main([*args, str(cut)]) == 130
    assert len(_lines(points_path(cut, "ideal_epsilon"))) == 3
    monkeypatch.setattr(points_log, "report_point", report_point)
    capsys.readouterr()
    assert main([*args, str(cut), "--resume"]) == 0
    out, err = capsys.readouterr()
    assert "resumed after 2 of 3 points" in err
    assert _without_seconds(json.loads(out)) == _without_seconds(uninterrupted)
    assert _without_seconds(_lines(points_path(cut, "ideal_epsilon"))) == _without_seconds(
        reference
    )
    other = [a if a != "0.004,0.008,0.006" else "0.004,0.008,0.007" for a in args]
    assert main([*other, str(cut), "--resume"]) == 2
    assert "epsilons [0.004, 0.008, 0.006] (this run: [0.004, 0.008, 0.007])" in (
        capsys.readouterr().err
    )


SETTINGS = ParetoSettings(k1_bounds=(-1e5, 5e4), k2_bounds=(-1e4, 1e4), points=4)


def _written(tmp_path, entries):
    header = PointsLog.make_header("d", "ideal", b"design text", SETTINGS)
    log = PointsLog.begin(tmp_path / "points_ideal.jsonl", header)
    for no in entries:
        log.append(
            {"point": {"point": no}, "theta": None, "gap": None, "state": {}, "rng": {}}
            | {"evaluations": 0, "seconds": 0.0}
        )
    return log.path, header


def test_the_points_file_reads_back_what_was_written(tmp_path):
    path, header = _written(tmp_path, [1, 4, 2])
    log = PointsLog.resume(path, header)
    assert [e["point"]["point"] for e in log.entries] == [1, 4, 2]
    assert log.header["fingerprint"] == json.loads(path.read_text().splitlines()[0])["fingerprint"]


@pytest.mark.parametrize(
    "change, message",
    [
        ({"design_text": b"another design"}, "the design file's content changed"),
        ({"system": "active"}, "system 'ideal' (this run: 'active')"),
        (
            {"settings": ParetoSettings((-1e5, 5e4), (-1e4, 1e4), points=4, seed=7)},
            "seed 0 (this run: 7)",
        ),
    ],
)
def test_a_points_file_of_another_trace_is_refused(tmp_path, change, message):
    path, _ = _written(tmp_path, [1])
    kw = {"design": "d", "system": "ideal", "design_text": b"design text", "settings": SETTINGS}
    header = PointsLog.make_header(**(kw | change))
    with pytest.raises(InputError, match="of another trace") as err:
        PointsLog.resume(path, header)
    assert message in str(err.value)


def test_a_truncated_or_disordered_points_file_is_named(tmp_path):
    path, header = _written(tmp_path, [1, 4])
    text = path.read_text()
    path.write_text(text[: len(text) - 20])  # the last line cut short (a hand edit)
    with pytest.raises(InputError, match="line 3 is not a whole JSON line"):
        PointsLog.resume(path, header)
    path, header = _written(tmp_path, [1, 2])
    with pytest.raises(InputError, match=r"point No. 2, expected No. 4"):
        PointsLog.resume(path, header)
    path, header = _written(tmp_path, [1, 4, 2, 3, 3])
    with pytest.raises(InputError, match="5 points for a front of 4"):
        PointsLog.resume(path, header)
    path.write_text('{"kind": "something else"}\n')
    with pytest.raises(InputError, match="not a points file"):
        PointsLog.resume(path, header)
