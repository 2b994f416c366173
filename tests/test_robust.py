"""The robust front over occupant masses: every scenario's constraints, exact numbers.

A short record (20 s) and 3 points keep this to seconds; the ideal force actuator is
the quickest controlled system. The scenarios enter the NLP as one CasADi map of one
parametric function; each scenario's own ParetoProblem (built anyway for its exact
model) is the independent reference it must reproduce.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from workbench.body import seated_x_3dof
from workbench.cli.pareto import add_robust_arguments
from workbench.closed_loop import ClosedLoop
from workbench.errors import InputError
from workbench.evaluation import MARGIN_TOL
from workbench.plant import symbolic_plant
from workbench.robust import (
    RobustProblem,
    parse_robust,
    scenario_designs,
)
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
MASSES = (55.0, 110.0)


def _short_design():
    design = load_design(REPO / "designs" / "seat_x_AT1x.toml")
    e = replace(design.excitation, duration=20.0, transient=5.0)
    return replace(design, excitation=e, _motion=None)


@pytest.fixture(scope="module")
def traced():
    design = _short_design()
    problem = RobustProblem(design, "ideal", MASSES, "worst", points=3, starts=2, spread_seeds=0)
    return design, problem, problem.trace()


def test_every_point_keeps_travel_and_margin_in_every_scenario(traced):
    _, problem, front = traced
    assert [p.point for p in front.points] == [1, 2, 3]
    assert all(p.status == "optimal" for p in front.points)
    rule = problem.settings.rule
    for p in front.points:
        assert max(p.travels) == p.travel <= p.epsilon * (1 + 1e-12)
        for q in problem.problems:  # every mode damped, also with the extra delay
            lin = q.evaluator.linear
            k = np.array([p.k1, p.k2])
            assert lin.damping_min(k) >= rule.min_damping - MARGIN_TOL
            assert lin.damping_min(k, lin.delay + rule.extra_delay) >= rule.min_damping - MARGIN_TOL
        assert p.objective == max(p.tfe)  # the worst scenario
    travels = [p.travel for p in front.points]
    assert travels == sorted(travels) and front.points[-1].epsilon == 0.025
    tfes = [p.objective for p in front.points]
    assert tfes == sorted(tfes, reverse=True)  # more travel buys a lower worst TFE
    # ... strictly: No. 2 (ε 11.1 mm) is not No. 1 again (worst TFE 1.053 at 0.50 mm).
    # Ipopt from three seeded random starts converges at ε 11.1 mm to worst TFE 0.463
    # (exact model, 10.7 mm); the warm starts from the anchors stop at max_iter.
    assert tfes[0] > tfes[1] > tfes[2]
    assert tfes[1] < 0.5 * tfes[0]


def test_reported_numbers_are_each_scenarios_exact_model(traced):
    """The scenario designs, built by hand from the preset, give the same numbers."""
    design, _, front = traced
    for j, m in enumerate(MASSES):
        alone = replace(design, body=replace(design.body, model=seated_x_3dof(m)))
        evaluator = alone.gain_evaluator("ideal")
        for p in front.points:
            ev = evaluator(p.k1, p.k2)
            assert ev.status == "ok"
            assert (ev.tfe, ev.travel) == (p.tfe[j], p.travels[j])


@pytest.mark.parametrize("no", [1, 3])
def test_no_neighbouring_gains_do_better_in_the_worst_case(traced, no):
    """Local optimality of No. 1 and No. N: no gains around the point keep every
    constraint (No. N: the travel limit; No. 1: its own worst travel, the least there is)
    with a lower worst TFE."""
    _, problem, front = traced
    point = front.points[no - 1]
    bound = problem.travel_limit if no == len(front.points) else point.travel
    p0 = problem.problems[0]
    xi = p0.scaled([point.k1, point.k2])
    for d1 in (-0.01, 0.0, 0.01):
        for d2 in (-0.01, 0.0, 0.01):
            if d1 == d2 == 0.0:
                continue
            k = p0.gains(np.clip(xi + [d1, d2], 0.0, 1.0))
            ans = problem.evaluate(float(k[0]), float(k[1]))
            feasible = ans.status == "ok" and ans.travel <= bound
            assert not (feasible and ans.objective < point.objective * (1 - 1e-3)), (d1, d2)


def test_one_map_reproduces_every_scenarios_own_functions(traced):
    """The mapped parametric model = each scenario's own compiled model, values and slopes."""
    _, problem, _ = traced
    assert problem.evaluation == "map" and problem.parameters.shape == (11, len(MASSES))
    # The occupant scales m2, m3 and the body's links; m1 (row 0) and cs (row 9) stay.
    assert np.allclose(problem.parameters[1] / problem.parameters[1, 0], np.array(MASSES) / 55)
    assert np.ptp(problem.parameters[[0, 9]], axis=1).max() == 0.0
    S = len(MASSES)
    for xi in (np.array([0.3, 0.7]), np.array([0.55, 0.45])):
        y, J = problem.scenario_metrics.values(xi)
        k = problem.problems[0].gains(xi)
        g = problem.scenario_margins.output(k)
        dg = problem.scenario_margins.jacobian(k)
        per = len(g) // S  # each scenario's rows: the damping rule at both delays
        for j, p in enumerate(problem.problems):
            yj, Jj = p.shooting.values(xi)
            np.testing.assert_allclose([y[j], y[S + j]], yj, rtol=1e-12)
            np.testing.assert_allclose(J[[j, S + j]], Jj, rtol=1e-9, atol=1e-12 * abs(Jj).max())
            np.testing.assert_allclose(g[per * j : per * (j + 1)], p.margins.output(k), rtol=1e-10)
            np.testing.assert_allclose(
                dg[per * j : per * (j + 1)], p.margins.jacobian(k), rtol=1e-7, atol=1e-12
            )
    stacked_tfe, stacked_ks = zip(*(p.metrics(xi) for p in problem.problems), strict=True)
    tfe, ks = problem.metrics(xi)
    np.testing.assert_allclose(tfe, stacked_tfe, rtol=1e-12)
    np.testing.assert_allclose(ks, stacked_ks, rtol=1e-12)


def test_parametric_loop_refuses_another_topology_and_a_missing_plant(traced):
    design, problem, _ = traced
    loop = problem.problems[0].nlp_loop
    with pytest.raises(InputError, match="no parametric plant"):
        loop.parametric_step()
    from workbench.body import seated_z_4dof

    other = symbolic_plant(seated_z_4dof(), "inertial")
    with pytest.raises(InputError, match="another body topology"):
        ClosedLoop(loop.plant, loop.fs, loop.weighting, parametric=other)
    with pytest.raises(InputError, match="evaluation 'pooled'"):
        RobustProblem(design, "ideal", MASSES, evaluation="pooled")


def test_frame_json_and_files(traced, tmp_path):
    _, _, front = traced
    frame = front.to_frame()
    assert len(frame) == 3 * len(MASSES)
    assert list(frame["occupant_mass"][:2]) == list(MASSES)
    path = front.write(tmp_path)
    doc = json.loads(path.read_text())
    assert doc["robust"] == {"masses": list(MASSES), "objective": "worst"}
    assert (tmp_path / "robust_front_ideal.csv").stat().st_size > 0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("mass=55,90", "expected masses="),
        ("masses=", "expected masses="),
        ("masses=55,heavy", "expected masses="),
        ("masses=55,-3", "-3.0 kg is impossible"),
        ("masses=55,55", "appears twice"),
    ],
)
def test_robust_argument_mistakes(text, message):
    with pytest.raises(InputError, match=message):
        parse_robust(text)


def test_robust_needs_a_preset_and_a_known_objective(tmp_path):
    design = _short_design()
    explicit = replace(design, body=replace(design.body, preset=None))
    with pytest.raises(InputError, match="scales the body preset"):
        scenario_designs(explicit, MASSES)
    with pytest.raises(InputError, match="objective 'median'"):
        RobustProblem(design, "ideal", MASSES, "median")
    parser = argparse.ArgumentParser()
    add_robust_arguments(parser)
    args = parser.parse_args(["--robust", "masses=55,90"])
    assert parse_robust(args.robust) == (55.0, 90.0) and args.robust_objective == "worst"
    assert math.isfinite(sum(parse_robust(args.robust)))


def test_report_shows_the_robust_front_beside_each_occupants_own(traced, tmp_path):
    """The report's own fronts are each occupant's optimum: no robust point gives an
    occupant a lower TFE than its own front's least-TFE point (No. N, the least TFE within
    the travel limit, which every robust point also keeps)."""
    from workbench.robust import own_fronts, write_robust_report

    design, problem, front = traced
    own = own_fronts(problem)
    assert sorted(own) == list(MASSES)
    for j, m in enumerate(MASSES):
        best = own[m].points[-1]
        assert best.status == "optimal" and best.travel <= problem.travel_limit
        for p in front.points:
            assert p.travels[j] <= problem.travel_limit
            assert best.tfe <= p.tfe[j] * (1 + 2e-3), (m, p.point, best.tfe, p.tfe[j])
    path = write_robust_report(design, front, own, tmp_path)
    text = path.read_text()
    assert "robust_ideal.png" in text and (tmp_path / "robust_ideal.png").stat().st_size > 10_000
    for m in MASSES:
        assert f"| {m:g} | 3 | {own[m].points[-1].tfe:.3f}" in text
        data = json.loads((tmp_path / f"robust_own_ideal_{m:g}kg.json").read_text())
        assert len(data["points"]) == 3
    worst = front.points[-1]
    assert f"| {worst.point} | {worst.k1:.0f} | {worst.k2:.0f} | {worst.objective:.3f} |" in text


def test_a_second_robust_trace_gives_the_same_front(traced):
    """Same study, same numbers: a solve at another ε leaves its KS gap behind, and the
    next trace of the same robust problem must not start from it."""
    _, problem, front = traced
    problem.solve_at(0.002, problem.random_starts(1, np.random.default_rng(5)))
    again = problem.trace()
    assert [(p.k1, p.k2, p.objective, p.travel) for p in again.points] == [
        (p.k1, p.k2, p.objective, p.travel) for p in front.points
    ]


@pytest.fixture(scope="module")
def semi_traced():
    """The semi-active robust front: its NLP differentiates the tanh surrogate damper,
    every answer is re-evaluated and polished on each scenario's Bouc–Wen model."""
    problem = RobustProblem(
        _short_design(), "semi-active", MASSES, "worst", points=3, starts=1, spread_seeds=0
    )
    return problem, problem.trace()


def _compass_neighbours(problem, k1, k2):
    """Fresh exact robust evaluations one smallest compass step away from (k1, k2)."""
    from workbench.pareto import POLISH_MIN_STEP

    p0 = problem.problems[0]
    x = p0.scaled([k1, k2])
    for d in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        xn = np.clip(x + POLISH_MIN_STEP * np.array(d), 0, 1)
        if not np.array_equal(xn, x):
            k = p0.gains(xn)
            yield d, problem.evaluate(float(k[0]), float(k[1]))


def test_the_robust_polish_ends_where_no_compass_step_improves(semi_traced):
    """From gains well off the front, at ε = their own worst travel, the polish within
    the design's default budget (24 robust evaluations, every scenario each) lowers the
    worst exact TFE by more than 5 % (1.116 -> 0.998 when written) and keeps ε and the
    margin in every scenario; given budget enough, it ends where no step of the
    smallest size along ±ξ1, ±ξ2 is a feasible improvement (fresh evaluations)."""
    from workbench.pareto import POLISH_EVALUATIONS

    problem, _ = semi_traced
    p0 = problem.problems[0]
    assert p0.polish_evaluations == POLISH_EVALUATIONS
    k = p0.gains(np.array([0.3, 0.6]))
    start = problem.evaluate(float(k[0]), float(k[1]))
    eps = start.travel
    before = problem.evaluations
    polished = problem.polish(start, eps)
    assert problem.evaluations - before <= POLISH_EVALUATIONS * len(MASSES)
    assert polished.status == "ok" and polished.travel <= eps
    assert polished.objective < 0.95 * start.objective
    p0.polish_evaluations = 400
    try:
        polished = problem.polish(polished, eps)
    finally:
        p0.polish_evaluations = POLISH_EVALUATIONS
    for d, ans in _compass_neighbours(problem, *polished.k):
        better = ans.status == "ok" and ans.travel <= eps and ans.objective < polished.objective
        assert not better, (d, ans.objective - polished.objective)


def test_robust_semi_active_points_are_compass_optima_on_the_exact_models(semi_traced):
    """The trace polishes every point: at No. 2 … N no step of the smallest compass size
    keeps every scenario's margin and the point's ε with a lower worst exact TFE by more
    than 3e-5 (the polish's budget can end a step or two short: measured 1.1e-5 with the
    delayed loop). Without the polish (``polish=0``) both points fail this, by up to 4e-4
    in TFE when written."""
    problem, front = semi_traced
    assert all(p.status == "optimal" for p in front.points)
    for p in front.points[1:]:
        for d, ans in _compass_neighbours(problem, p.k1, p.k2):
            better = (
                ans.status == "ok"
                and ans.travel <= p.epsilon
                and ans.objective < p.objective * (1 - 3e-5)
            )
            assert not better, (p.point, d, ans.objective - p.objective)


def test_a_robust_front_with_multiple_shooting_agrees_with_single_shooting():
    """Every transcription serves the robust front: with multiple shooting (2 segments per
    scenario, the scenarios' transcriptions stacked in the one NLP, each with its own
    segment states and continuity constraints) the anchors are optimal and No. N, the
    least worst TFE at the travel limit, is single shooting's within 1e-5 (measured on
    this case: worst TFE 2.6e-8, worst travel 5.9e-7, k1 9.7e-7, k2 1.3e-8 relative).
    No. 1 from one random start is not compared: there the two NLPs stop at different
    local optima of the least worst travel (1.09 against 1.32 mm; with two starts and
    three points every point agrees within 2e-6)."""
    design = _short_design()
    fronts = {}
    for tr in ("single_shooting", "multiple_shooting"):
        problem = RobustProblem(
            design,
            "ideal",
            MASSES,
            "worst",
            points=2,
            starts=1,
            spread_seeds=0,
            transcription=tr,
            segments=2,
        )
        assert problem.evaluation == ("map" if tr == "single_shooting" else "stacked")
        fronts[tr] = problem.trace()
    ss, ms = fronts["single_shooting"], fronts["multiple_shooting"]
    assert all(p.status == "optimal" for p in ms.points)
    assert all(max(p.travels) <= p.epsilon * (1 + 1e-12) for p in ms.points)
    a, b = ss.points[-1], ms.points[-1]
    for key in ("objective", "travel", "k1", "k2"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-5), key
