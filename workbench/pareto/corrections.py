"""The outer ε correction: the NLP re-solved until the exact travel keeps ε (paper §5.2).

The KS soft maximum, and a surrogate element where the NLP differentiates one, make the
NLP's travel differ from the exact model's; the NLP's ε is corrected by that gap
(:func:`corrected_point`), and the best exact answer over the starts is polished on the
exact model (:meth:`workbench.pareto.ParetoProblem.polish`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workbench.evaluation import GainEvaluation
from workbench.pareto.continuation import dual_for, remember
from workbench.pareto.flat import penalty
from workbench.pareto.settings import TRAVEL_TOL

__all__ = ["corrected_point"]


def corrected_point(
    problem: Any,
    eps: float,
    starts: list[np.ndarray],
    least_travel: bool = False,
    gaps: list[float | None] | None = None,
    polish: bool = True,
) -> tuple[tuple[GainEvaluation, int] | None, int]:
    """Best exact answer over the starts, with the outer ε correction.

    The KS soft maximum over-estimates the true maximum travel by a gap that hardly
    changes between neighbouring solutions; the NLP's ε is set to ε + gap, and
    corrected with the gap at the new solution until the exact travel lands within
    ``TRAVEL_TOL`` below ε (or the travel constraint is inactive), or until Ipopt
    reports the NLP infeasible with the exact travel above the target (the
    corrected ε would be out of its reach too). Answers whose
    exact travel exceeds ε are never kept. A warm start brings its own point's gap
    (``gaps``, parallel to ``starts``): with a surrogate element the gap also holds
    the surrogate's travel error, which differs between branches of the front (on
    the AT2x semi-active seat −0.3 mm on the soft branch, k1 > 0, against about 0 on
    the stiff one); other starts begin from the last gap seen. The gap at the NLP's
    answer the best answer came from (before :meth:`polish` moves it; ``None`` for
    ``least_travel`` or no answer) is left in ``last_gap``.

    Parameters
    ----------
    problem : ParetoProblem
        The problem: its :meth:`~workbench.pareto.ParetoProblem.solve`,
        :meth:`~workbench.pareto.ParetoProblem.evaluate_theta`,
        :meth:`~workbench.pareto.ParetoProblem.polish` and its ``ks_gap`` (m).
    eps : float
        The travel bound ε, m.
    starts : list of numpy.ndarray
        Scaled starting variables ξ.
    least_travel : bool
        Solve anchor No. 1 (least travel) instead.
    gaps : list, optional
        The KS gap (m) each start brings, parallel to ``starts``.
    polish : bool
        Polish the best answer on the exact model (``False``: the caller does).

    Returns
    -------
    answer, iterations
        ``(evaluation, iterations)`` of the best answer, or ``None`` when no start met ε;
        and the Ipopt iterations over all starts.
    """

    best: GainEvaluation | None = None
    best_gap: float | None = None
    best_dual = None
    iters = 0
    target = eps * (1 - TRAVEL_TOL / 2)  # aim inside the accepted band below ε
    for j, xi0 in enumerate(starts):
        problem.inside.at_start(j + 1, len(starts))
        own = None if gaps is None or j >= len(gaps) else gaps[j]
        eps_nlp = target + (problem.ks_gap if own is None else own)
        dual = None if least_travel else dual_for(problem, xi0)
        ev, gap, it, dual = _corrected(problem, eps, xi0, eps_nlp, least_travel, dual)
        iters += it
        if ev is None or ev.status != "ok":
            continue
        if least_travel:
            key, best_key = ev.travel, (best.travel if best else math.inf)
        else:
            if ev.travel > eps:
                continue
            if gap is not None:
                problem.ks_gap = gap
            key = ev.tfe + penalty(problem, problem.theta_of(ev))  # the flat direction's rule
            best_key = best.tfe + penalty(problem, problem.theta_of(best)) if best else math.inf
        if key < best_key:
            best, best_gap, best_dual = ev, gap, dual
    if best is not None and polish:
        best = problem.polish(best, eps, least_travel)
        if problem.continuation == "points" and not least_travel:  # for the next point
            remember(problem, problem.start_of(best), best_dual)
    problem.last_gap = best_gap
    return (None if best is None else (best, iters)), iters


def _corrected(
    problem: Any,
    eps: float,
    xi0: np.ndarray,
    eps_nlp: float,
    least_travel: bool,
    dual: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[GainEvaluation | None, float | None, int, Any]:
    """One start's NLP and its ε corrections: the exact answer, its KS gap (m), iterations
    and the last NLP's multipliers (each correction warm-started from the one before,
    with ``problem.continuation``)."""
    ev, gap, iters = None, None, 0
    L = problem.travel_limit
    target = eps * (1 - TRAVEL_TOL / 2)
    for c in range(problem.settings.corrections + 1):
        problem.inside.at_correction(c, eps_nlp, least_travel)
        xi, it, status, ks = problem.solve(eps_nlp, xi0, least_travel, dual)
        iters += it
        warm = problem.continuation != "off" and not least_travel
        dual = problem.last_dual_solve if warm else None
        ev = problem.evaluate_theta(problem.gains(xi))
        if ev.status == "unstable" or least_travel:
            break
        gap = ks - ev.travel
        active = ks >= eps_nlp - 1e-4 * L
        if ev.travel <= eps and (not active or ev.travel >= eps * (1 - TRAVEL_TOL)):
            break
        if status == "Infeasible_Problem_Detected" and ev.travel > target:
            # The NLP reached no KS travel below its ε (ks is about the least it can
            # reach), and the exact travel there is above the target, so the corrected
            # ε (target + gap < ks) is out of its reach too: a surrogate whose least
            # travel lies above the exact model's (AT2x semi-active No. 1: 3.12 against
            # 2.82 mm) would repeat the same infeasible solve at every correction.
            break
        # The gap holds the KS over-estimate and, with a surrogate element, the
        # surrogate's error against the exact model: it may be negative.
        eps_nlp = target + gap
        xi0 = xi
    return ev, gap, iters, dual
