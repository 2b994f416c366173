"""Continuation along ε from the previous point's primal–dual answer (issue 18 item 3).

Ipopt gets the multipliers of an earlier answer (CasADi ``nlpsol`` ``lam_x0``,
``lam_g0``) with ``warm_start_init_point yes``, so that the interior point does not start
again from the central path where the answer moves only a little with ε
(:attr:`workbench.pareto.ParetoProblem.continuation`):

- ``"corrections"`` (the default): each outer ε correction of a start
  (:mod:`workbench.pareto.corrections`) from the primal–dual answer of the one before;
- ``"points"``: also each point's warm start from its neighbour's multipliers. Measured
  and left off (docs/science.md §6): on the AT1x ideal front (8 s) it ended No. 2 1.2 %
  worse;
- ``"off"``: every solve from the primal start alone.

Which multipliers go with which start: every ε-point's answer (after the exact
re-evaluation and the polish) leaves the multipliers of the NLP answer it came from
under the key of its scaled ξ (:func:`remember`), and a start at exactly that ξ (the
tracer's warm start from that point) takes them (:func:`dual_for`). Random starts and
the anchors' least-travel solves start without. The store is part of what the problem
carries from point to point (a resumed trace restores it).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["WARM_START_OPTIONS", "dual_for", "remember", "warm_solver"]

#: Ipopt's warm start: the given point and multipliers, pushed only slightly inside the
#: bounds (the defaults, 1e-3, would move a point on its active travel bound away).
WARM_START_OPTIONS = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_bound_frac": 1e-6,
    "ipopt.warm_start_slack_bound_push": 1e-6,
    "ipopt.warm_start_slack_bound_frac": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    "ipopt.mu_init": 1e-4,
}
#: Answers whose multipliers are kept (the newest).
KEPT = 64


def warm_solver(problem: Any) -> ca.Function:
    """The problem's NLP with Ipopt's warm start (built once, cached on the problem).

    Parameters
    ----------
    problem : ParetoProblem
        The problem (its ``nlp`` and Ipopt options ``nlp_options``).

    Returns
    -------
    casadi.Function
        The ``nlpsol`` that takes ``lam_x0``, ``lam_g0``.
    """
    if getattr(problem, "_warm_solver", None) is None:
        opts = problem.nlp_options | WARM_START_OPTIONS
        problem._warm_solver = ca.nlpsol("pareto_warm", "ipopt", problem.nlp, opts)
    return problem._warm_solver


def _key(xi: np.ndarray) -> str:
    """The store's key of scaled variables ξ (exact: each float to 17 digits)."""
    return ",".join(f"{v:.17g}" for v in np.asarray(xi, dtype=float).ravel())


def remember(problem: Any, xi: np.ndarray, dual: tuple[np.ndarray, np.ndarray] | None) -> None:
    """Keep the multipliers of the NLP answer an ε-point's answer at ξ came from.

    Parameters
    ----------
    problem : ParetoProblem
        The problem (its ``duals`` store, JSON: key -> ``[lam_x, lam_g]``).
    xi : numpy.ndarray
        The point's scaled variables ξ (as the tracer's warm start gives them).
    dual : tuple or None
        ``(lam_x, lam_g)`` of that NLP answer; ``None``: nothing kept.
    """
    if dual is None:
        return
    store = problem.duals
    store[_key(xi)] = [np.asarray(d, dtype=float).tolist() for d in dual]
    while len(store) > KEPT:
        store.pop(next(iter(store)))


def dual_for(problem: Any, xi0: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The multipliers kept for a start at ξ0 (``None``: none, or not ``"points"``).

    Parameters
    ----------
    problem : ParetoProblem
        The problem (``continuation``, ``duals``).
    xi0 : numpy.ndarray
        The start's scaled variables ξ0.

    Returns
    -------
    tuple or None
        ``(lam_x, lam_g)``.
    """
    if problem.continuation != "points":
        return None
    found = problem.duals.get(_key(xi0))
    return None if found is None else (np.asarray(found[0]), np.asarray(found[1]))
