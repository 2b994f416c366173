"""The flat direction of a co-designed front: the seat's spring beside the deflection gain.

With the seat's stiffness c_s free beside the controller's deflection gain k1 (eq. 4.14;
``k_deflection`` of another structure), the loop sees the total stiffness c_s − k1
(docs/science.md §4: F_a = k1 (q1 − qs) acts on mass 1, the spring −c_s (q1 − qs)) as
long as the element delivers the commanded force exactly: then every point of the line
c_s − k1 = const is the same seat and the NLP's optimum is a line, not a point. Where the
element has a lag, the controller a hold and the loop a delay, the gain's stiffness is a
lagged one and the two are not the same; how far they are is measured, not assumed.

**Detection** (:func:`flatness`). At the reference vector of the box (every gain zero,
the seat's parameters at the design's values within their bounds, a filter's corner at
its geometric mid-range) the columns of the NLP's own derivatives by c_s and by k1 —
the rows [TFE / TFE, KS travel / L] of the objective and the travel constraint (single
shooting, exact algorithmic derivatives; L the travel limit) — are compared in the
variables' own units: the direction is flat where ‖J_cs + J_k1‖ ≤ :data:`FLAT_TOL` ‖J_cs‖
(the two effects cancel along (δc_s, δk1) = (1, 1) N/m: the columns are collinear with
ratio −1 to the tolerance). The margin rule's rows are left out on purpose: they tell
the two apart (the lagged stiffness moves the modes' damping differently, 5–12 % on a
1 kHz actuator), so where the margin binds it cuts the line at a point and the answer is
unique without a rule; where it does not bind only the objective and the travel count.

**The rule** where it is flat: prefer the passive element. The NLP's objective gains
μ (ξ_k1 − ξ_k1(0))², ξ the NLP's scaled variable of k1 and ξ_k1(0) the image of k1 = 0,
μ = ``ParetoSettings.flat_penalty`` (default :data:`FLAT_PENALTY`, at most μ in TFE: a
tenth of the tracer's 0.2 % tolerance on a TFE of 0.5); the best exact answer over the
starts is chosen by the same penalised TFE. Along the line it picks the least |k1|
(the spring carries the stiffness it can, within its bounds, and the element's force
range is spent on what a spring cannot do); off a flat line its gradient, ≤ 2 μ per unit
of ξ, is far below the TFE's own and the answer does not move.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = [
    "FLAT_PENALTY",
    "FLAT_TOL",
    "deflection_gain",
    "detect",
    "flatness",
    "penalty",
    "penalty_expr",
    "reference_theta",
]

#: Tolerance on ‖J_cs + J_k1‖ / ‖J_cs‖ below which c_s and −k1 are one direction.
FLAT_TOL = 0.05
#: Default weight μ of the rule's penalty (TFE units, at most μ).
FLAT_PENALTY = 1e-4


def deflection_gain(space: Any) -> int | None:
    """Index of the deflection gain (``k1``, ``k_deflection``) where ``cs`` is free too.

    Parameters
    ----------
    space
        The front's :class:`workbench.design_space.DesignSpace`.
    """
    if "cs" not in space.names:
        return None
    for name in ("k1", "k_deflection"):
        if name in space.names[: space.n_gains]:
            return space.names.index(name)
    return None


def reference_theta(problem: Any) -> np.ndarray:
    """The decision vector the direction is measured at: gains zero, the seat's
    parameters at the design's values within their bounds, the rest mid-box (ξ = 0.5).

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.problem.ParetoProblem`.
    """
    space = problem.space
    theta = space.values(np.full(space.size, 0.5))
    lo, hi = np.array(space.lower), np.array(space.upper)
    theta[: space.n_gains] = np.clip(0.0, lo[: space.n_gains], hi[: space.n_gains])
    for name in space.design_names:
        i = space.names.index(name)
        theta[i] = float(
            np.clip(problem.p0[problem.design_index[i - space.n_controller]], lo[i], hi[i])
        )
    return theta


def flatness(problem: Any, theta: np.ndarray | None = None) -> float | None:
    """‖J_cs + J_k1‖ / ‖J_cs‖ of the NLP's rows at θ (module docstring); ``None`` where
    the front has no such pair (no free c_s or no deflection gain, no single shooting).

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.problem.ParetoProblem` (its transcription built).
    theta
        The decision vector (its units); default :func:`reference_theta`.
    """
    i = deflection_gain(problem.space)
    if i is None or problem.shooting is None:
        return None
    space = problem.space
    theta = reference_theta(problem) if theta is None else np.asarray(theta, dtype=float)
    xi = space.scaled(theta)
    vals = np.asarray(problem.shooting.output(xi), dtype=float).ravel()
    jac = np.asarray(problem.shooting.jacobian(xi), dtype=float).reshape(2, space.size)
    rows = jac / np.array([[vals[0]], [problem.travel_limit]])
    per_value = rows / space.derivative(xi)  # d row / d value (N/m for both)
    j = space.names.index("cs")
    a, b = per_value[:, j], per_value[:, i]
    return float(np.linalg.norm(a + b) / np.linalg.norm(a))


def _zero_image(space: Any, i: int) -> float:
    """ξ of the deflection gain at k = 0 (clipped into [0, 1])."""
    v = np.array(space.values(np.full(space.size, 0.5)))
    v[i] = 0.0
    return float(np.clip(space.scaled(v)[i], 0.0, 1.0))


def penalty_expr(problem: Any, xi: ca.MX) -> ca.MX | float:
    """The rule's penalty μ (ξ_k1 − ξ_k1(0))² as a CasADi expression (0 where the front
    has no flat direction, :attr:`ParetoProblem.flat_index` ``None``).

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.problem.ParetoProblem`.
    xi
        The NLP's scaled decision variables.
    """
    i = problem.flat_index
    if i is None:
        return 0.0
    mu = problem.settings.flat_penalty
    return mu * (xi[i] - _zero_image(problem.space, i)) ** 2


def penalty(problem: Any, theta: np.ndarray) -> float:
    """The rule's penalty at a decision vector θ (its units), TFE units.

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.problem.ParetoProblem`.
    theta
        The decision vector.
    """
    i = getattr(problem, "flat_index", None)
    if i is None:
        return 0.0
    xi = problem.space.scaled(np.asarray(theta, dtype=float))[i]
    return float(problem.settings.flat_penalty * (xi - _zero_image(problem.space, i)) ** 2)


def detect(problem: Any) -> int | None:
    """The deflection gain's index where the direction is flat (:func:`flatness` ≤
    :data:`FLAT_TOL` and a penalty μ > 0), else ``None``; announced on progress.

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.problem.ParetoProblem` (its transcription built).
    """
    r = flatness(problem)
    problem.flatness = r
    if r is None:
        return None
    flat = r <= FLAT_TOL
    i = deflection_gain(problem.space)
    name = problem.space.names[i]
    problem.progress(
        f"  cs and {name}: ‖J_cs + J_{name}‖ / ‖J_cs‖ = {r:.3g} "
        + (
            f"<= {FLAT_TOL:g}: one direction; the rule prefers the spring (penalty "
            f"{problem.settings.flat_penalty:g})"
            if flat
            else f"> {FLAT_TOL:g}: distinct directions"
        )
    )
    return i if flat and problem.settings.flat_penalty > 0 else None
