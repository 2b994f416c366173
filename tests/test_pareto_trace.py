"""The cheap trace (issue 18 item 3): a point repeating its neighbour checked on the exact model."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from workbench.pareto.repeat import (
    REPEAT_DISTANCE,
    REPEAT_GAIN,
    REPEAT_RADIUS,
    REPEAT_SAMPLES,
    resolve_repeat,
)
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ideal_front():
    """The AT1x ideal seat on an 8 s record: a 4-point front, one start."""
    d = load_design(REPO / "designs" / "seat_x_AT1x.toml")
    d = replace(d, excitation=replace(d.excitation, duration=8.0, transient=2.0), _motion=None)
    problem = d.pareto_problem(
        "ideal",
        points=4,
        starts=1,
        spread_seeds=1,
        k1_bounds=(-4e4, 2e4),
        k2_bounds=(-1.5e4, 2e3),
    )
    return problem, problem.trace("ideal")


def _exact(problem, point):
    return problem.evaluate_theta(problem.space.vector(point.parameters))


def _samples_by_hand(problem, answer, eps, no):
    """The check's seeded samples drawn and evaluated again, straight on the exact model."""
    rng = np.random.default_rng([problem.settings.seed, no])
    xi = problem.start_of(answer)
    tfes = []
    for _ in range(REPEAT_SAMPLES):
        x = np.clip(xi + rng.uniform(-REPEAT_RADIUS, REPEAT_RADIUS, xi.size), 0.0, 1.0)
        ev = problem.evaluator(*problem.space.gains(problem.gains(x)))
        if ev.status == "ok" and ev.travel <= eps:
            tfes.append(ev.tfe)
    return tfes


def test_a_point_on_its_neighbours_parameters_beaten_nearby_is_solved_again(ideal_front):
    problem, front = ideal_front
    # constructed: No. 3 answered with No. 1's gains (feasible there, its travel is lower)
    first, eps = _exact(problem, front.points[0]), front.points[2].epsilon
    answer, info, iters = resolve_repeat(problem, 3, eps, first, {2: first}, 1)
    assert info is not None and iters > 0
    assert info["distance"] == 0.0 and info["tfe_before"] == first.tfe
    by_hand = _samples_by_hand(problem, first, eps, 3)
    assert info["feasible"] == len(by_hand) > 0
    assert info["sample_tfe"] == pytest.approx(min(by_hand), rel=1e-12)
    assert info["sample_tfe"] < first.tfe * (1 - REPEAT_GAIN)  # 1.139 < 1.153 (1.2 %)
    # solved again: No. 3 of the front (0.358) to 0.2 %, at no more travel than ε
    assert answer.tfe == info["tfe_after"] <= info["sample_tfe"]
    assert answer.travel <= eps
    assert problem.evaluator(*problem.space.gains(problem.theta_of(answer))).tfe == answer.tfe
    assert answer.tfe == pytest.approx(front.points[2].tfe, rel=2e-3)


def test_a_repeat_no_sample_beats_by_0_2_percent_is_kept(ideal_front):
    problem, front = ideal_front
    third, eps = _exact(problem, front.points[2]), front.points[2].epsilon
    answer, info, iters = resolve_repeat(problem, 3, eps, third, {2: third}, 1)
    assert info is None and iters == 0 and answer is third
    by_hand = _samples_by_hand(problem, third, eps, 3)
    assert by_hand and min(by_hand) >= third.tfe * (1 - REPEAT_GAIN)


def test_a_point_away_from_its_neighbours_is_not_sampled(ideal_front):
    problem, front = ideal_front
    second, third = _exact(problem, front.points[1]), _exact(problem, front.points[2])
    assert np.max(np.abs(problem.start_of(second) - problem.start_of(third))) > REPEAT_DISTANCE
    before = problem.evaluations
    answer, info, iters = resolve_repeat(problem, 3, front.points[2].epsilon, third, {2: second}, 1)
    assert (answer, info, iters) == (third, None, 0) and problem.evaluations == before


def test_the_front_records_no_resolved_repeat_where_none_repeats(ideal_front):
    _, front = ideal_front
    assert [p.resolved_repeat for p in front.points] == [None] * 4
    assert "resolved_repeat" in front.to_json()["points"][1]
    assert not front.to_frame()["resolved_repeat"].any()


def test_ipopt_warm_started_from_its_own_answer_stops_at_once(ideal_front):
    problem, front = ideal_front
    eps, xi0 = front.points[2].epsilon, problem.start_of(_exact(problem, front.points[1]))
    xi, cold, status, ks = problem.solve(eps, xi0)
    assert status == "Solve_Succeeded" and cold > 5
    dual = problem.last_dual_solve
    xi_w, warm, status_w, ks_w = problem.solve(eps, xi, dual=dual)
    assert status_w == "Solve_Succeeded" and warm <= 3  # the primal–dual answer is the answer
    assert np.max(np.abs(xi_w - xi)) < 1e-4 and ks_w == pytest.approx(ks, rel=1e-5)


def test_corrections_continued_from_the_one_before_give_the_same_front(ideal_front):
    problem, front = ideal_front
    assert problem.continuation == "corrections"  # the default
    problem.continuation = "off"
    try:
        cold = problem.trace("ideal")
    finally:
        problem.continuation = "corrections"
    for a, b in zip(front.points, cold.points, strict=True):
        assert a.tfe == pytest.approx(b.tfe, rel=2e-3) and a.travel <= a.epsilon
    warm_it = sum(p.nlp_iterations for p in front.points)
    assert warm_it <= sum(p.nlp_iterations for p in cold.points)


def test_starts_only_where_the_front_may_branch_save_evaluations_not_points(ideal_front):
    problem, front = ideal_front
    assert [p.branch for p in front.points] == ["", "none", "none", ""]  # a convex front
    problem.branch_starts = False  # both warm starts at every point
    try:
        both = problem.trace("ideal")
    finally:
        problem.branch_starts = True
    for a, b in zip(front.points, both.points, strict=True):
        assert a.tfe == pytest.approx(b.tfe, rel=2e-3) and a.travel <= a.epsilon
    assert front.evaluations < both.evaluations
