"""The epsilon-constraint front: transcriptions agree, no grid point beats it, statuses."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from workbench.studies import load_design
from workbench.verify import grid_check

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def short_design():
    """The AT1x design on a 24 s record (reduced size; same model and sample rate)."""
    d = load_design(REPO / "designs" / "seat_x_AT1x.toml")
    return replace(d, excitation=replace(d.excitation, duration=24.0, transient=4.0), _motion=None)


@pytest.fixture(scope="module")
def ideal_front(short_design):
    problem = short_design.pareto_problem(
        "ideal",
        points=4,
        starts=2,
        spread_seeds=1,
        k1_bounds=(-4e4, 2e4),
        k2_bounds=(-1.5e4, 2e3),
    )
    return problem, problem.trace("ideal")


def test_front_is_solved_falls_with_travel_and_meets_every_epsilon(ideal_front):
    _, front = ideal_front
    pts = front.points
    assert [p.point for p in pts] == [1, 2, 3, 4]
    assert all(p.status == "optimal" for p in pts)
    tfe = [p.tfe for p in pts]
    travel = [p.travel for p in pts]
    assert all(a > b for a, b in zip(tfe, tfe[1:], strict=False))  # TFE falls ...
    assert all(a < b for a, b in zip(travel, travel[1:], strict=False))  # ... as travel grows
    for p in pts[1:]:  # the exact maximum over every sample keeps each ε
        assert p.travel <= p.epsilon
        assert p.travel >= p.epsilon * (1 - 3e-3) or p.point == 4
    assert len(pts[0].tfe_spread) == 2 and pts[0].tfe_spread[0] <= pts[0].tfe_spread[1]
    assert not any(p.dominated for p in pts)
    js = front.to_json()
    assert js["bounds"] == {"k1": [-4e4, 2e4], "k2": [-1.5e4, 2e3]}
    assert set(js["points"][0]) >= {"point", "k1", "k2", "tfe", "travel", "travel_rms", "status"}


def test_no_grid_point_beats_the_front_by_more_than_one_percent(ideal_front):
    problem, front = ideal_front
    check = grid_check(problem, front, n=7)
    assert check.ok_count >= 10 and len(check.grid) == 49
    assert check.design_bounds == {"k1": [-4e4, 2e4], "k2": [-1.5e4, 2e3]}
    for key, (lo, hi) in check.bounds.items():  # the region where the rule can hold
        assert check.design_bounds[key][0] <= lo < hi <= check.design_bounds[key][1]
    assert check.passed, [c for c in check.points if c.beaten]
    # the check itself: recomputed from the grid by hand for each point
    ok = [g for g in check.grid if g["status"] == "ok"]
    for p, c in zip(front.points, check.points, strict=True):
        best = min((g["tfe"] for g in ok if g["travel"] <= p.travel), default=None)
        assert c.best_grid_tfe == best
    # a point whose TFE the grid's best beats by 2 % is caught, by 0.5 % it is not
    last = front.points[-1]
    best = check.points[-1].best_grid_tfe
    for factor, beaten in ((1.02, True), (1.005, False)):
        moved = replace(front, points=[replace(last, tfe=best * factor)])
        again = grid_check(_Cached(problem, check), moved, n=7, region=check.bounds)
        assert again.points[0].beaten is beaten and again.passed is not beaten
        assert again.points[0].advantage == pytest.approx(1 - 1 / factor)


class _Cached:
    """The same problem, answering grid evaluations from an earlier check (no re-runs)."""

    def __init__(self, problem, check):
        self.settings = problem.settings
        self._by_gains = {(g["k1"], g["k2"]): g for g in check.grid}

    def evaluate(self, k1, k2):
        from types import SimpleNamespace

        return SimpleNamespace(**self._by_gains[(k1, k2)])


def test_single_and_multiple_shooting_agree(short_design):
    eps = (0.008, 0.015)
    results = {}
    for tr in ("single_shooting", "multiple_shooting"):
        problem = short_design.pareto_problem("ideal", transcription=tr, segments=2)
        starts = [problem.scaled([0.0, -1000.0]), problem.scaled([-5000.0, -5000.0])]
        results[tr] = [problem.solve_at(e, starts)[0] for e in eps]
    for a, b in zip(results["single_shooting"], results["multiple_shooting"], strict=True):
        assert a.tfe == pytest.approx(b.tfe, rel=0.01)
        assert a.travel == pytest.approx(b.travel, rel=0.01)


def test_an_epsilon_below_the_least_travel_is_infeasible(ideal_front):
    problem, front = ideal_front
    res, _ = problem.solve_at(front.points[0].travel * 0.5, [problem.scaled([0.0, -1000.0])])
    assert res is None


def test_gain_statuses_come_back_as_answers(short_design):
    ev = short_design.gain_evaluator("ideal")
    assert ev(1000.0, -3000.0).status == "ok"
    # k1 far above c_s: the net stiffness is negative, the primary loop unstable.
    bad = ev(1e5, 0.0)
    assert bad.status == "unstable" and bad.tfe != bad.tfe  # NaN metrics
    # Less net stiffness with skyhook: stable, but slower than the 0.3 1/s margin.
    slow = ev(14000.0, -10000.0)
    assert -0.3 < slow.abscissa < 0 and slow.status == "margin"


def test_grid_check_of_unstable_gains_writes_plain_json(ideal_front):
    """Gains that leave the loop unstable have no metrics: None in the JSON, not NaN."""
    import json
    import math

    problem, front = ideal_front
    check = grid_check(problem, front, n=2)  # the corners of the rule's region
    grid = [dict(g) for g in check.grid]
    grid[0] |= {"status": "unstable", "tfe": math.nan, "travel": math.nan, "travel_rms": math.nan}
    cached = _Cached(problem, replace(check, grid=tuple(grid)))
    again = grid_check(cached, front, n=2, region=check.bounds)
    assert again.grid[0]["tfe"] is None and again.grid[0]["status"] == "unstable"
    json.dumps(again.to_json(), allow_nan=False)


def test_the_grids_region_holds_every_gain_pair_that_keeps_the_rule(ideal_front):
    """Seeded random gains over the bounds: every pair that keeps the margin rule lies in
    the region the grid check spans (and some do not keep it: the region is smaller)."""
    from workbench.verify import rule_region

    problem, _ = ideal_front
    box = rule_region(problem)
    rng = np.random.default_rng(5)
    kept = 0
    for xi in rng.uniform(0, 1, (300, 2)):
        k1, k2 = problem.gains(xi)
        if problem.evaluator.keeps_margin(k1, k2):
            kept += 1
            assert box["k1"][0] <= k1 <= box["k1"][1] and box["k2"][0] <= k2 <= box["k2"][1]
    assert 10 < kept < 300


@pytest.mark.parametrize(
    ("n", "tolerance", "message"),
    [(1, 0.01, "--check-grid 1: expected at least 2"), (7, 1.0, "tolerance 1.0: expected 0 <=")],
)
def test_grid_check_refuses_a_grid_of_one_and_a_tolerance_of_100_percent(n, tolerance, message):
    from workbench.errors import InputError

    with pytest.raises(InputError, match=message):
        grid_check(None, None, n=n, tolerance=tolerance)


@pytest.fixture(scope="module")
def semi_active_polish(short_design):
    """The semi-active system with a polish budget large enough that the compass search
    stops on its step size, not on the budget."""
    return short_design.pareto_problem("semi-active", spread_seeds=0, polish=400)


def test_the_polish_ends_where_no_compass_step_improves(semi_active_polish):
    """From gains well off the front, at ε = their own travel, the polish on the exact
    Bouc–Wen model lowers TFE by more than 5 %, keeps ε and the margin, and ends where no
    step of the smallest size along ±ξ1, ±ξ2 is a feasible improvement (checked here by
    fresh evaluations)."""
    from workbench.pareto import POLISH_MIN_STEP

    problem = semi_active_polish
    k = problem.gains(np.array([0.3, 0.6]))
    start = problem.evaluate(float(k[0]), float(k[1]))
    eps = start.travel
    polished = problem.polish(start, eps)
    assert polished.status == "ok" and polished.travel <= eps
    assert polished.tfe < 0.95 * start.tfe
    x = problem.scaled([polished.k1, polished.k2])
    for d in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        xn = np.clip(x + POLISH_MIN_STEP * np.array(d), 0, 1)
        if np.array_equal(xn, x):
            continue
        k = problem.gains(xn)
        ev = problem.evaluator(float(k[0]), float(k[1]))
        assert not (ev.status == "ok" and ev.travel <= eps and ev.tfe < polished.tfe), d


def test_the_polish_and_the_nlp_find_the_same_least_tfe(semi_active_polish, short_design):
    """Two independent routes to the least TFE (ε = the travel limit, inactive): the NLP
    on the tanh surrogate, re-evaluated on Bouc–Wen, without polish; and the polish alone
    from the middle of the box. They agree within 0.15 % in TFE (measured in the delayed
    loop with the accelerometer chain: 0.9154 by the polish, 0.9164 by the NLP; 0.03 %
    apart in the loop without delay and with an ideal velocity)."""
    plain = short_design.pareto_problem("semi-active", spread_seeds=0, polish=0)
    limit = plain.travel_limit
    res, _ = plain.solve_point(limit, [np.array([0.5, 0.5])])
    assert res is not None
    problem = semi_active_polish
    k = problem.gains(np.array([0.5, 0.5]))
    alone = problem.polish(problem.evaluate(float(k[0]), float(k[1])), limit)
    assert alone.tfe == pytest.approx(res[0].tfe, rel=1.5e-3)


def test_a_negative_polish_budget_is_refused(tmp_path):
    from workbench.errors import InputError

    text = (REPO / "designs" / "seat_x_AT1x.toml").read_text()
    text = text.replace("[pareto]\n", "[pareto]\npolish = -1\n", 1)
    text = text.replace('"../data/', f'"{REPO / "data"}/')
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(InputError, match="polish"):
        load_design(path)


@pytest.mark.parametrize("value", [2.5, True, "24", -1])
def test_a_polish_budget_that_is_not_a_count_is_refused(value):
    """The budget is a count of exact evaluations: an integer >= 0, also from Python
    (``Design.pareto_problem(..., polish=...)`` replaces the settings' field)."""
    from workbench.errors import InputError
    from workbench.pareto import ParetoSettings

    with pytest.raises(InputError, match="polish"):
        ParetoSettings((-1e4, 1e4), (-1e3, 1e3), polish=value)


@pytest.mark.parametrize("value", ["2.5", "true"])
def test_a_polish_budget_that_is_not_an_integer_is_refused_in_the_file(tmp_path, value):
    from workbench.errors import InputError

    text = (REPO / "designs" / "seat_x_AT1x.toml").read_text()
    text = text.replace("[pareto]\n", f"[pareto]\npolish = {value}\n", 1)
    text = text.replace('"../data/', f'"{REPO / "data"}/')
    path = tmp_path / "d.toml"
    path.write_text(text)
    with pytest.raises(InputError, match="polish: expected an integer"):
        load_design(path)


def test_a_second_trace_of_the_same_problem_gives_the_same_front(ideal_front):
    """Same study, same numbers: a solve at another ε leaves its KS gap behind, and the
    next trace of the same problem must not start from it (the robust front solves its
    scenarios' problems before their own fronts are traced)."""
    problem, front = ideal_front
    assert problem.solve_point(0.002, [np.array([0.1, 0.5])])[0] is not None
    again = problem.trace("ideal")
    assert [(p.k1, p.k2, p.tfe, p.travel) for p in again.points] == [
        (p.k1, p.k2, p.tfe, p.travel) for p in front.points
    ]


def test_an_out_of_reach_epsilon_is_given_up_not_corrected_again(ideal_front, monkeypatch):
    """At an ε far below the least travel (0.1 mm), Ipopt reports the NLP infeasible with
    the exact travel above the target: the start is given up then, not re-solved at every
    one of the ``corrections`` (the AT2x semi-active No. 1 repeated the same infeasible
    solve five times per start, 196 s)."""
    problem, _ = ideal_front
    statuses = []
    solve = problem.solve

    def counting(*args, **kwargs):
        out = solve(*args, **kwargs)
        statuses.append(out[2])
        return out

    monkeypatch.setattr(problem, "solve", counting)
    res, _ = problem.solve_at(1e-4, [np.array([0.5, 0.5])])
    assert res is None
    assert statuses[-1] == "Infeasible_Problem_Detected"
    assert len(statuses) < problem.settings.corrections + 1


def test_each_point_carries_its_statistics_over_fresh_records(ideal_front, short_design):
    """The front's statistics come from fresh records (seed + 1 …): recomputed here by
    evaluating the same gains on the design with that seed, and summarised by the mean
    and the 95th percentile; the front says how many records they come from."""
    problem, front = ideal_front
    assert front.spread_records == 1 and "fresh records" in front.spread_note
    fresh = short_design.with_seed(short_design.excitation.seed + 1).gain_evaluator("ideal")
    for p in front.points:
        ev = fresh(p.k1, p.k2)
        assert p.tfe_mean == pytest.approx(ev.tfe, rel=1e-12) == p.tfe_p95
        assert p.travel_p95 == pytest.approx(ev.travel_max, rel=1e-12)
        assert p.contacts_mean == ev.end_stop_contacts
        assert p.travel_p95_over_limit is (p.travel_p95 > front.travel_limit)
    js = front.to_json()["points"][0]
    assert {"tfe_mean", "tfe_p95", "travel_mean", "travel_p95"} <= set(js)


def test_percentiles_of_several_records_follow_numpy():
    """Mean and 95th percentile as numpy defines them (linear interpolation)."""
    values = [0.5, 0.7, 0.6, 0.9, 0.65]
    assert float(np.percentile(values, 95)) == pytest.approx(0.9 - 0.05 * 4 * (0.9 - 0.7))


def test_zero_fresh_records_in_a_design_are_refused(tmp_path):
    from workbench.errors import InputError

    text = (
        (REPO / "designs" / "seat_x_AT1x.toml").read_text().replace('"../data/', f'"{REPO}/data/')
    )
    path = tmp_path / "d.toml"
    path.write_text(text.replace("[pareto]\n", "[pareto]\nspread_seeds = 0\n"))
    with pytest.raises(InputError, match=r"\[pareto\] spread_seeds: 0; expected at least 1"):
        load_design(path)
