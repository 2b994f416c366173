"""The front's points from the exact answers: margins, fresh records, the delay check.

What :meth:`workbench.pareto.ParetoProblem.trace` makes of the tracer's answers
(:class:`workbench.pareto.tracer.EpsilonTracer`): each answer as a :class:`FrontPoint`
with its margins (damping, delay and gain margin, the delay margin confirmed by
simulation), reported as a progress line; then the front flagged for dominated points,
re-evaluated on fresh realisations of the excitation (docs/science.md §6) and simulated
with the rule's extra delay.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from workbench.evaluation import (
    ISO_KEYS,
    GainEvaluation,
    GainEvaluator,
    confirm_delay_margin,
    record_spread,
)
from workbench.pareto.results import Front, FrontPoint, flag_dominated

__all__ = [
    "delayed_evaluator",
    "front_point",
    "report_point",
    "spread_points",
    "check_delay",
    "finish_front",
]


def front_point(
    problem: Any, no: int, eps: float, answer: GainEvaluation | None, iters: int, t0: float
) -> FrontPoint:
    """The point of an exact answer, with its margins (``"infeasible"`` without one).

    Parameters
    ----------
    problem : ParetoProblem
        The problem the answer belongs to.
    no : int
        Point number.
    eps : float
        The point's travel bound ε, m.
    answer : GainEvaluation or None
        The exact evaluation of the best answer, or ``None``.
    iters : int
        Ipopt iterations over all starts and corrections.
    t0 : float
        When the point's solve began (``time.perf_counter``), s.

    Returns
    -------
    FrontPoint
        The point.
    """
    if answer is None:
        fp = FrontPoint(
            no,
            *(math.nan,) * 5,
            "infeasible",
            eps,
            nlp_iterations=iters,
            seconds=time.perf_counter() - t0,
        )
    else:
        ev = answer
        theta = problem.theta_of(ev)
        evaluator = problem.evaluator_at(theta)
        if problem.space.controlled:
            k = problem.space.gains(theta)
            mg = evaluator.margins(*k)
            margin_loop = evaluator.margin_loop or evaluator.loop
            confirmed = confirm_delay_margin(margin_loop, k, mg.delay_margin)
            zmin, dm, gm = mg.damping_min, mg.delay_margin, mg.gain_margin
        else:  # no feedback: no delay or gain margin; the modes' least damping
            confirmed, zmin, dm, gm = None, ev.damping_min, math.nan, math.nan
        fp = FrontPoint(
            no,
            ev.k1,
            ev.k2,
            ev.tfe,
            ev.travel,
            ev.travel_rms,
            "optimal",
            eps,
            ev.abscissa,
            ev.end_stop_contacts,
            ev.force_peak,
            ev.force_rms,
            ev.input_peak,
            ev.input_rms,
            ev.input_unit,
            nlp_iterations=iters,
            seconds=time.perf_counter() - t0,
            damping_min=zmin,
            delay_margin=dm,
            gain_margin=gm,
            delay_margin_confirmed=confirmed,
            parameters=problem.space.named(theta),
            demand_within_range=ev.demand_within_range,
            **{key: getattr(ev, key) for key in ISO_KEYS},
        )
    return fp


def report_point(problem: Any, system: str, n: int, fp: FrontPoint) -> None:
    """One progress line for a point of the front.

    Parameters
    ----------
    problem : ParetoProblem
        The problem (its ``progress`` and decision ``space``).
    system : str
        The system's label.
    n : int
        Points of the front.
    fp : FrontPoint
        The point.
    """
    no, eps = fp.point, fp.epsilon
    units = problem.space.units()
    named = ", ".join(f"{k} {v:.0f} {units[k]}" for k, v in fp.parameters.items())
    problem.progress(
        f"  {system} point {no:>2}/{n}: ε {eps * 1e3:6.2f} mm -> "
        + (
            f"TFE {fp.tfe:.3f}, travel {fp.travel * 1e3:.2f} mm, {named}, "
            f"ζ_min {fp.damping_min:.3f}"
            + (f", delay margin {fp.delay_margin * 1e3:.1f} ms" if problem.space.controlled else "")
            if fp.status == "optimal"
            else fp.status
        )
        + f" ({fp.seconds:.1f} s)"
    )


def spread_points(problem: Any, points: list[FrontPoint]) -> list[FrontPoint]:
    """TFE and travel of each optimal point over fresh realisations of the excitation.

    Parameters
    ----------
    problem : ParetoProblem
        The problem (its ``spread_motions``; its ``evaluations`` are counted).
    points : list of FrontPoint
        The front's points.

    Returns
    -------
    list of FrontPoint
        The points with their statistics over the fresh records.
    """
    if not problem.spread_motions:
        return points
    out = []
    for p in points:
        if p.status != "optimal":
            out.append(p)
            continue
        theta = problem.space.vector(p.parameters)
        ev = problem.evaluator_at(theta)
        stats = record_spread(ev, problem.spread_motions, *problem.space.gains(theta))
        problem.evaluations += len(problem.spread_motions)
        over = bool(stats["travel_p95"] > problem.travel_limit)
        out.append(replace(p, **stats, travel_p95_over_limit=over))
    over = [p.point for p in out if p.travel_p95_over_limit]
    problem.progress(
        f"  re-evaluated every point on {len(problem.spread_motions)} fresh seeds"
        + (f"; the 95th-percentile travel exceeds the limit at No. {over}" if over else "")
    )
    return out


def check_delay(problem: Any, points: list[FrontPoint]) -> list[FrontPoint]:
    """Each optimal point simulated with the declared delay plus ``extra_delay``.

    Parameters
    ----------
    problem : ParetoProblem
        The problem (:meth:`~workbench.pareto.ParetoProblem.delayed_evaluator`).
    points : list of FrontPoint
        The front's points.

    Returns
    -------
    list of FrontPoint
        The points with ``delay_checked``.
    """
    if not any(p.status == "optimal" for p in points) or not problem.space.controlled:
        return points  # the passive seat has no controller: no delay to add
    out = []
    for p in points:
        if p.status != "optimal":
            out.append(p)
            continue
        theta = problem.space.vector(p.parameters)
        res = problem.delayed_evaluator(theta)(*problem.space.gains(theta))
        problem.evaluations += 1
        out.append(replace(p, delay_checked=res.status != "unstable"))
    bad = [p.point for p in out if p.delay_checked is False]
    problem.progress(
        f"  simulated every point with {problem.settings.extra_delay * 1e3:g} ms more delay: "
        + (f"unstable at No. {bad}" if bad else "none unstable")
    )
    return out


def finish_front(
    problem: Any,
    system: str,
    passive: dict[str, float] | None,
    points: list[FrontPoint],
    t_start: float,
    e0: int,
) -> Front:
    """Flag, spread over fresh records, check the delay; the front.

    Parameters
    ----------
    problem : ParetoProblem
        The problem traced.
    system : str
        The system's label.
    passive : dict, optional
        The passive seat's summary, stored with the front.
    points : list of FrontPoint
        The traced points.
    t_start : float
        When the trace began (``time.perf_counter``), s.
    e0 : int
        The problem's evaluations before the trace.

    Returns
    -------
    Front
        The front.
    """
    points = check_delay(problem, spread_points(problem, flag_dominated(points)))
    return Front(
        design=problem.design,
        system=system,
        settings=problem.settings,
        points=tuple(points),
        travel_kind=problem.travel_kind,
        travel_limit=problem.travel_limit,
        passive=passive or {},
        evaluations=problem.evaluations - e0,
        seconds=time.perf_counter() - t_start,
        spread_records=len(problem.spread_motions),
        spread_note=(
            f"mean and 95th percentile over {len(problem.spread_motions)} fresh records of the "
            "same spectrum (other seeds)"
            if problem.spread_motions
            else "absent: the input is one measured record (no fresh realisations of it)"
        ),
    )


def delayed_evaluator(problem: Any, theta: np.ndarray | None = None) -> GainEvaluator:
    """The exact model with the rule's extra delay added to the declared one (cached on
    the problem; at the seat's parameters of θ where the front varies them).

    Parameters
    ----------
    problem : ParetoProblem
        The problem (its exact and margin loops, record, rule, ``extra_delay``).
    theta : numpy.ndarray, optional
        Decision vector (the problem's ``space`` order); ``None``: the design's own seat.

    Returns
    -------
    GainEvaluator
        The delayed exact model.
    """
    if problem.p0 is not None and theta is not None:
        key = tuple(problem.space.design(theta).values())
        if key not in problem._delayed_at:
            base = delayed_evaluator(problem)
            p = problem.plant_vector(theta)
            ml = base.margin_loop
            problem._delayed_at[key] = GainEvaluator(
                base.loop._bound[0].at_parameters(p),
                base.motion,
                problem.transient,
                problem.settings.rule,
                problem.travel_kind,
                margin_loop=None if ml is None else ml._bound[0].at_parameters(p),
            )
        return problem._delayed_at[key]
    if problem._delayed is None:
        extra = problem.settings.extra_delay
        ex = problem.exact_loop
        loop = ex.with_timing(ex.timing.with_delay(ex.timing.delay + extra))
        ml = problem.margin_loop
        margin = (
            None if ml is None else ml.with_timing(ml.timing.with_delay(ml.timing.delay + extra))
        )
        if problem.p0 is not None:
            loop = loop.at_parameters(problem.p0)
            margin = None if margin is None else margin.at_parameters(problem.p0)
        problem._delayed = GainEvaluator(
            loop,
            (problem.qs, problem.qs_dot, problem.base_acc),
            problem.transient,
            problem.settings.rule,
            problem.travel_kind,
            margin_loop=margin,
        )
    return problem._delayed
