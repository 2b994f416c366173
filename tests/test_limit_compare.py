"""compare --limit: the controller fronts against the limit of performance on a window.

A short AT1x record (12 s, 4 s warm-up), the muscle pair's front at 2 points, its bound
(the convex relaxation over the force box) on the first 6 s. The bound is checked
against the controllers it must bound (issue 19, "Done means"): every point's TFE on the
window, simulated in its own loop, at or above the QP's optimum at its own window travel.
"""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from workbench import compare as compare_module
from workbench.cli import compare as cli_compare
from workbench.cli import main
from workbench.compare import write_run_report
from workbench.limit import StudyLimit
from workbench.limit_comparison import (
    LimitSettings,
    check_front,
    controller_on_window,
    limit_comparison,
    limit_markdown,
)
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
WINDOW = 6.0


def short():
    d = load_design(REPO / "designs" / "seat_x_AT1x.toml")
    ex = replace(d.excitation, duration=12.0, transient=4.0)
    return replace(d, excitation=ex, _motion=None)


@pytest.fixture(scope="module")
def traced():
    design = short()
    front = design.pareto_problem("active", points=2, starts=1, spread_seeds=0).trace("active")
    assert all(p.status == "optimal" for p in front.points)
    return design, front


def test_the_window_is_the_head_of_the_controllers_own_simulation(traced):
    """The controller's window metrics are those of its loop's head: the same weighted
    base as the limit's (the loop's filter from rest = apply_weighting), and a TFE that is
    not the whole record's."""
    design, front = traced
    study = StudyLimit(design, "active", WINDOW)
    p = front.points[-1]
    c = controller_on_window(design, "active", p, study.window.n)
    assert c["aw_base"] == pytest.approx(study.window.aw_base, rel=1e-9)
    sim = design.gain_evaluator("active").simulate(p.k1, p.k2)
    assert sim.tfe == pytest.approx(p.tfe, rel=1e-9)  # the front's own number
    i0, n = study.window.first, study.window.n
    ws = sim.weighted_seat[i0:n]
    assert c["tfe"] == pytest.approx(np.sqrt(np.mean(ws**2)) / study.window.aw_base, rel=1e-12)
    assert c["travel"] == pytest.approx(np.abs(sim.deflection[i0:n]).max())


def test_every_controller_point_is_at_or_above_the_bound_at_its_travel(traced):
    design, front = traced
    study = StudyLimit(design, "active", WINDOW)
    checks, curve = check_front(design, study, front)
    assert [c.point for c in checks] == [1, 2] and len(curve) == 2
    for c in checks:
        assert c.status == "optimal" and c.kind == "bound"
        assert c.tfe_limit < c.tfe_controller  # the bound below every causal controller
        assert c.ratio >= 1.0


@pytest.fixture(scope="module")
def reports(traced, tmp_path_factory):
    """write_run_report (the body of ``workbench compare``) with --limit's settings."""
    design, front = traced
    passive = design.simulate("passive").summary(design.suspension.travel_kind)
    out = tmp_path_factory.mktemp("limited")
    settings = LimitSettings(window=WINDOW, points=2)
    return out, write_run_report(design, passive, {"active": front.to_json()}, out, limit=settings)


def test_default_compare_asks_for_no_limit(traced, tmp_path, monkeypatch, capsys):
    """``compare`` without --limit: the report is written with ``limit=None``, and
    ``limit=None`` never reaches the limit's code (the comparison itself is
    tests/test_compare.py's; here its heavy body is replaced by a recorder)."""
    design, front = traced
    seen = {}

    def record(*args, **kwargs):
        seen.update(kwargs)
        return {"systems": {}, "report": str(tmp_path / "report.md")}

    def refuse(*args, **kwargs):
        raise AssertionError("the default compare traced a limit")

    monkeypatch.setattr(cli_compare, "write_run_report", record)
    monkeypatch.setattr(cli_compare, "stored_or_traced_fronts", lambda *a, **k: {})
    monkeypatch.setattr(compare_module, "limit_comparison", refuse)
    path = str(REPO / "designs" / "seat_x_AT1x.toml")
    assert main(["compare", path, "--out", str(tmp_path), "--json"]) == 0
    assert seen["limit"] is None
    assert "limit" not in json.loads(capsys.readouterr().out)
    assert main(["compare", path, "--out", str(tmp_path), "--limit", "--json"]) == 0
    assert seen["limit"] == LimitSettings(20.0, 10, "cvxpy")


def test_compare_limit_writes_the_figure_the_table_and_ratios_at_least_one(reports):
    out, result = reports
    assert (out / "fronts_limit.png").stat().st_size > 10_000
    doc = result["limit"]["active"]
    assert doc["window_s"] == pytest.approx(WINDOW)
    bound = doc["fronts"]["bound"]["points"]
    assert len(bound) == 2 and all(p["kind"] == "bound" for p in bound)
    # the bound's TFE falls as the travel limit loosens
    assert bound[0]["tfe"] > bound[1]["tfe"]
    assert [p["point"] for p in doc["points"]] == [1, 2]
    for p in doc["points"]:
        assert p["kind"] == "bound" and p["status"] == "optimal"
        assert p["ratio"] == pytest.approx(p["tfe_controller_window"] / p["tfe_limit"])
        assert p["ratio"] >= 1.0
    table = pd.read_csv(out / "limit_comparison.csv")
    assert {"tfe_controller_window", "tfe_limit", "ratio", "kind"} <= set(table.columns)
    assert (table["ratio"] >= 1.0).all()
    assert json.loads((out / "limit_comparison.json").read_text())["active"]["points"]
    text = (out / "report.md").read_text()
    assert "## The limit of performance" in text
    assert "| controller TFE | limit | limit TFE | ratio |" in text
    assert text.count("| active | ") >= 2 and "| bound |" in text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--limit", "--limit-window", "500"], "longer than the record"),
        (["--limit", "--limit-window", "-3"], "positive length"),
        (["--limit", "--limit-points", "1"], "at least 2"),
        (["--limit-window", "10"], "is for --limit"),
        (["--limit", "--limit-starts", "3"], "is for --limit-kind both"),
        (["--limit", "--limit-kind", "both", "--limit-starts", "0"], "--limit-starts 0"),
    ],
)
@pytest.mark.parametrize("command", ["compare", "run"])
def test_bad_limit_input_is_named_before_any_front_is_traced(
    command, argv, message, tmp_path, capsys
):
    design = str(REPO / "designs" / "seat_x_AT1x.toml")
    code = main([command, design, "--out", str(tmp_path / "o"), *argv])
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "o" / "pareto_active.json").exists()


def test_both_kinds_put_the_estimate_beside_the_bound(traced):
    """--limit-kind both: the estimate's front and, at every controller point's window
    travel, the estimate beside the bound. The estimate is a trajectory of the element's
    own model, which the relaxation contains, so it is never below the bound."""
    design, front = traced
    ex = replace(design.excitation, transient=0.2)
    quick = replace(design, excitation=ex, _motion=None)  # 0.2 s warm-up: a 0.6 s window
    settings = LimitSettings(window=0.6, points=2, kind="both", starts=1)
    res = limit_comparison(quick, {"active": front}, settings)["active"]
    assert set(res.fronts) == {"bound", "estimate"}
    assert {p.kind for p in res.fronts["estimate"].points} == {"estimate"}
    by = {(c.kind, c.point): c for c in res.checks}
    assert set(by) == {(k, n) for k in ("bound", "estimate") for n in (1, 2)}
    for n in (1, 2):
        b, e = by["bound", n], by["estimate", n]
        assert b.status == e.status == "optimal"
        assert b.travel == e.travel  # solved at the same window travel
        assert e.tfe_limit >= b.tfe_limit * (1 - 1e-6)
    assert "| estimate |" in limit_markdown({"active": res})
