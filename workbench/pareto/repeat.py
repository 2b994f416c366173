"""A point that repeats its neighbour's parameters, checked on the exact model (issue 18).

Where the warm-started NLP at ε ends on (or is replaced by) its neighbour's answer, the
point may be a local optimum the walk carried on: on a measured tram-like record the
active seat's No. 9 equalled No. 8 while gains within its ε were 0.8 % better. The check
(:func:`resolve_repeat`, docs/science.md §6):

1. **repeat**: the point's scaled decision variables ξ lie within
   :data:`REPEAT_DISTANCE` (max-norm over ξ ∈ [0, 1]^n) of a neighbour's (the previous
   point or No. N, the two it was warm-started from);
2. **local exact check**: :data:`REPEAT_SAMPLES` seeded exact evaluations (the exact
   model every answer is re-evaluated on) drawn uniformly within :data:`REPEAT_RADIUS`
   of its ξ; those with status ``"ok"`` and exact travel ≤ ε count;
3. where the best of them has a TFE lower by more than :data:`REPEAT_GAIN` (0.2 %), the
   point is solved again from that sample and fresh seeded random starts, and the best
   of the point, the sample and the new answers is kept.

The samples and the fresh starts come from a generator seeded by the trace's seed and
the point number, apart from the trace's own stream, so a front where no point repeats
is the one traced without the check, and a resumed trace draws the same samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "REPEAT_DISTANCE",
    "REPEAT_GAIN",
    "REPEAT_RADIUS",
    "REPEAT_SAMPLES",
    "repeat_distance",
    "resolve_repeat",
]

#: Max-norm distance in scaled ξ below which a point repeats its neighbour (–).
REPEAT_DISTANCE = 1e-3
#: A local exact sample lower in TFE by more than this fraction triggers a new solve.
REPEAT_GAIN = 2e-3
#: Half-width of the box in scaled ξ the local exact samples are drawn from (–).
REPEAT_RADIUS = 0.05
#: Exact evaluations of the local check.
REPEAT_SAMPLES = 6


def repeat_distance(problem: Any, answer: Any, neighbour: Any) -> float:
    """Max-norm distance in scaled ξ between two answers' decision variables.

    Parameters
    ----------
    problem : ParetoProblem
        The problem (its ``start_of``).
    answer, neighbour : GainEvaluation
        Two exact answers.

    Returns
    -------
    float
        ``max |ξ_answer − ξ_neighbour|`` (–).
    """
    return float(np.max(np.abs(problem.start_of(answer) - problem.start_of(neighbour))))


def local_samples(
    problem: Any, answer: Any, eps: float, rng: np.random.Generator
) -> tuple[Any | None, int]:
    """The best of :data:`REPEAT_SAMPLES` seeded exact evaluations near ``answer``.

    Parameters
    ----------
    problem : ParetoProblem
        The problem (``start_of``, ``gains``, ``evaluate_theta``).
    answer : GainEvaluation
        The point's exact answer.
    eps : float
        The point's travel bound ε, m: samples above it do not count.
    rng : numpy.random.Generator
        The check's generator.

    Returns
    -------
    best, feasible
        The lowest-TFE sample with status ``"ok"`` and travel ≤ ε (``None``: none), and
        how many samples were.
    """
    xi = problem.start_of(answer)
    best, feasible = None, 0
    for _ in range(REPEAT_SAMPLES):
        x = np.clip(xi + rng.uniform(-REPEAT_RADIUS, REPEAT_RADIUS, xi.size), 0.0, 1.0)
        ev = problem.evaluate_theta(problem.gains(x))
        if ev.status != "ok" or not ev.travel <= eps:
            continue
        feasible += 1
        if best is None or ev.tfe < best.tfe:
            best = ev
    return best, feasible


def resolve_repeat(
    problem: Any, no: int, eps: float, answer: Any, neighbours: dict[int, Any], starts: int
) -> tuple[Any, dict[str, Any] | None, int]:
    """The point solved again where it repeats a neighbour and a local sample beats it.

    Parameters
    ----------
    problem : ParetoProblem
        The problem (``solve_at``, ``random_starts``, ``settings.seed``, ``progress``).
    no : int
        The point's number.
    eps : float
        Its travel bound ε, m.
    answer : GainEvaluation
        Its exact answer.
    neighbours : dict
        ``{point number: exact answer}`` of the neighbours it was warm-started from.
    starts : int
        Fresh seeded random starts of the new solve.

    Returns
    -------
    answer, info, iterations
        The answer kept; ``None`` where the check did not solve again, else
        ``{"neighbour", "distance", "tfe_before", "sample_tfe", "tfe_after", "samples",
        "feasible"}`` (distance in scaled ξ, TFE –); the Ipopt iterations spent.
    """
    near = [(repeat_distance(problem, answer, nb), k) for k, nb in neighbours.items()]
    near = [(d, k) for d, k in near if d < REPEAT_DISTANCE]
    if not near:
        return answer, None, 0
    distance, k = min(near)
    rng = np.random.default_rng([problem.settings.seed, no])
    sample, feasible = local_samples(problem, answer, eps, rng)
    if sample is None or not sample.tfe < answer.tfe * (1 - REPEAT_GAIN):
        return answer, None, 0
    starts_again = [problem.start_of(sample), *problem.random_starts(starts, rng)]
    again, iters = problem.solve_at(eps, starts_again)
    best = min((a for a in (answer, sample, again) if a is not None), key=lambda a: a.tfe)
    info = {
        "neighbour": int(k),
        "distance": distance,
        "tfe_before": float(answer.tfe),
        "sample_tfe": float(sample.tfe),
        "tfe_after": float(best.tfe),
        "samples": REPEAT_SAMPLES,
        "feasible": feasible,
    }
    problem.progress(
        f"  point {no}: repeats No. {k}'s parameters (Δξ {distance:.1e}) while an exact "
        f"sample within its ε has TFE {sample.tfe:.4f} < {answer.tfe:.4f}: solved again "
        f"from it and {starts} fresh starts -> TFE {best.tfe:.4f}"
    )
    return best, info, iters
