"""The polish on the exact model: a derivative-free compass search in the scaled variables."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["POLISH_EVALUATIONS", "POLISH_STEP", "POLISH_MIN_STEP", "compass_search"]

POLISH_EVALUATIONS = 24  # exact evaluations per solve of the polish, with a surrogate element
POLISH_STEP = 1.0 / 32  # first step of the polish in the scaled gains ξ ∈ [0, 1]²
POLISH_MIN_STEP = 1.0 / 512  # the polish stops below this step


def compass_search(
    start: Any,
    x0: np.ndarray,
    gains: Callable[[np.ndarray], np.ndarray],
    evaluate: Callable[[float, float], Any],
    value: Callable[[Any], float],
    eps: float,
    budget: int,
    least_travel: bool = False,
) -> Any:
    """Compass search in the scaled variables ξ ∈ [0, 1]^n from an evaluated answer.

    Tries steps of ``POLISH_STEP`` along ±ξ_i (the last successful direction first),
    keeps the first step whose answer has status ``"ok"``, travel ≤ ε and a lower
    ``value`` (travel for ``least_travel``) than the best so far, and halves the step
    when none does, down to ``POLISH_MIN_STEP`` or ``budget`` evaluations.
    Derivative-free on purpose: it runs on the exact model, which is what is not smooth
    (:meth:`ParetoProblem.polish`, :meth:`workbench.robust.RobustProblem.polish`).

    Parameters
    ----------
    start
        The answer at ``x0`` (already evaluated): any object with ``status`` and
        ``travel`` (m), such as a :class:`~workbench.evaluation.GainEvaluation`.
    x0
        Its scaled variables (clipped to [0, 1]^n: values on a bound may round to just outside,
        and the step back onto the bound would spend an evaluation on the same gains).
    gains
        ξ -> the decision variables (e.g. k1 in N/m, k2 in N s/m).
    evaluate
        (*variables) -> answer: one exact evaluation, counted against ``budget``.
    value
        answer -> the value to lower (e.g. TFE).
    eps
        Travel bound ε, m (not used for ``least_travel``).
    budget
        Evaluations allowed (0: ``start`` is returned as it is).
    least_travel
        Lower the travel instead of ``value`` (anchor No. 1).

    Returns
    -------
    object
        The best answer found (``start`` when nothing beats it).
    """
    key = (lambda a: a.travel) if least_travel else value
    best, x = start, np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
    eye = np.eye(x.size)
    dirs = [sgn * eye[i] for i in range(x.size) for sgn in (1.0, -1.0)]
    h, used = POLISH_STEP, 0
    while used < budget and h >= POLISH_MIN_STEP:
        moved = False
        for j, d in enumerate(dirs):
            xn = np.clip(x + h * d, 0.0, 1.0)
            if np.array_equal(xn, x) or used >= budget:
                continue
            ans = evaluate(*(float(v) for v in gains(xn)))
            used += 1
            feasible = ans.status == "ok" and (least_travel or ans.travel <= eps)
            if feasible and key(ans) < key(best):
                best, x, moved = ans, xn, True
                dirs.insert(0, dirs.pop(j))
                break
        if not moved:
            h /= 2
    return best
