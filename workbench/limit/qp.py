"""The convex limit as a cvxpy QP (Clarabel): the exact discretisation as equality constraints.

Decision variables: the commands u_0 … u_{K−1}, the states z_0 … z_{n−1} and the weighting
filter's states; constraints: z_0 at rest, z_{i+1} = Φ z_i + Γ_e u_early,i + Γ_l u_late,i +
Γ_0 w_i + Γ_1 w_{i+1} (:mod:`workbench.limit.discrete`), the filter's recursion, the input's
range and the travel bounds; objective: TFE² (the weighted seat acceleration's mean
square over the evaluated samples over a_w,base²). The states are scaled by their
magnitudes under zero input (:attr:`workbench.limit.problem.LinearLimit.scales`).
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from workbench.limit.result import FreeStart, LimitPoint

__all__ = ["solve_qp", "least_travel", "CLARABEL_OPTIONS"]

#: Clarabel's tolerances: fine enough for 1e-6 in TFE.
CLARABEL_OPTIONS = {"tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8, "tol_feas": 1e-8, "max_iter": 400}


def _selection(index: np.ndarray, k: int, skip_rest: bool = False) -> sp.csr_matrix:
    """(n, K + 1) 0/1 matrix picking ũ[index] from ũ = [u_rest, u_0, …].

    With ``skip_rest`` the rows of samples held from before the first command are zero (a
    free start gives those samples inputs of their own).
    """
    n = index.size
    rows = np.arange(n)
    keep = index > 0 if skip_rest else np.ones(n, bool)
    return sp.csr_matrix((np.ones(int(keep.sum())), (rows[keep], index[keep])), shape=(n, k + 1))


def _scatter(slots: np.ndarray, n: int, offset: int, size: int) -> sp.csr_matrix:
    """(n, size) 0/1 matrix placing pre-input ``offset + j`` at sample ``slots[j]``."""
    m = slots.size
    return sp.csr_matrix((np.ones(m), (slots, offset + np.arange(m))), shape=(n, size))


def _expressions(problem: Any) -> dict[str, Any]:
    """The variables and the affine expressions of the window (scaled)."""
    k, n = problem.n_commands, problem.window.n
    sm, mdl, f = problem.map, problem.model, problem.filter
    sz, sf, su = problem.scales["z"], problem.scales["xf"], problem.scales["u"]
    us = cp.Variable(k)  # the commands over the input's scale
    zt = cp.Variable((n, mdl.nz))  # z / sz
    xt = cp.Variable((n, f.order))  # xf / sf
    full = cp.hstack([np.array([problem.rest / su]), us]) * su
    free = problem.free_start
    ue = _selection(problem.schedule.early, k, free) @ full
    ul = _selection(problem.schedule.late, k, free) @ full
    w = problem.window.w
    z = zt @ np.diag(sz)
    xf = xt @ np.diag(sf)
    cons = [] if free else [zt[0] == mdl.z0 / sz, xt[0] == 0]
    pre = None
    if free:  # the state, the filter's state and the inputs held before u_0 are free
        se, sl = problem.pre_slots
        npre = se.size + sl.size
        pre = cp.Variable(npre) if npre else None
        if pre is not None:
            ue = ue + _scatter(se, n, 0, npre) @ pre * su
            ul = ul + _scatter(sl, n, se.size, npre) @ pre * su
            cons += [pre >= problem.bounds[0] / su, pre <= problem.bounds[1] / su]
    nxt = (
        z[:-1] @ sm.Phi.T
        + cp.reshape(ue[:-1], (n - 1, 1), order="C") @ sm.Ge[None, :]
        + cp.reshape(ul[:-1], (n - 1, 1), order="C") @ sm.Gl[None, :]
        + w[:-1] @ sm.G0.T
        + w[1:] @ sm.G1.T
    )
    cons.append(zt[1:] == nxt @ np.diag(1 / sz))
    acc = z @ mdl.ca + w @ mdl.dw + mdl.du[0] * ue
    xnext = xf[:-1] @ f.A.T + cp.reshape(acc[:-1], (n - 1, 1), order="C") @ f.B.T
    cons.append(xt[1:] == xnext @ np.diag(1 / sf))
    aw = xf @ f.C[0] + f.D[0, 0] * acc
    cons += [us >= problem.bounds[0] / su, us <= problem.bounds[1] / su]
    d = z[:, 0] - w[:, 0]
    i0 = problem.window.first
    if problem.free_stroke is not None and i0 > 0 and not free:
        cons.append(cp.abs(d[:i0]) / problem.free_stroke <= 1)
    return {
        "u": us,
        "scale": su,
        "cons": cons,
        "aw": aw,
        "d": d,
        "i0": i0,
        "travel_from": problem.travel_from,
        "start": (zt, xt, pre),
    }


def _answer(problem: Any, e: dict[str, Any]) -> tuple[np.ndarray, Any]:
    """The optimal commands (the input's unit) and, on a free start, the start found."""
    u = np.asarray(e["u"].value, float) * e["scale"]
    if not problem.free_start:
        return u, None
    zt, xt, pre = e["start"]
    pv = np.zeros(0) if pre is None else np.asarray(pre.value, float) * e["scale"]
    z0 = np.asarray(zt.value[0], float) * problem.scales["z"]
    xf0 = np.asarray(xt.value[0], float) * problem.scales["xf"]
    return u, FreeStart(z0, xf0, pv)


def _solve(prob: cp.Problem) -> None:
    """Clarabel at :data:`CLARABEL_OPTIONS`; an inaccurate optimum is told by its status."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        prob.solve(solver=cp.CLARABEL, **CLARABEL_OPTIONS)


def _status(prob: cp.Problem) -> str:
    if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return "optimal"
    if prob.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return "infeasible"
    return "failed"


def solve_qp(problem: Any, epsilon: float) -> LimitPoint:
    """The convex limit at travel limit ε (m) by cvxpy and Clarabel.

    Parameters
    ----------
    problem
        A :class:`workbench.limit.problem.LinearLimit`.
    epsilon
        Travel limit ε, m (on every evaluated sample).

    Returns
    -------
    LimitPoint
        Status ``optimal``, ``infeasible`` (Clarabel's certificate) or ``failed``; TFE and
        travel from the exact re-simulation of the optimal commands.
    """
    t0 = time.perf_counter()
    e = _expressions(problem)
    share = problem.window.shares
    idx = np.flatnonzero(share > 0)
    cons = [*e["cons"], cp.abs(e["d"][e["travel_from"] :]) / epsilon <= 1]
    scale = np.sqrt(share[idx]) / (problem.aw_base * np.sqrt(problem.window.counted))
    prob = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(scale, e["aw"][idx]))), cons)
    try:
        _solve(prob)
    except cp.error.SolverError as err:
        return LimitPoint(
            epsilon,
            None,
            None,
            "failed",
            problem.kind,
            "cvxpy-clarabel",
            time.perf_counter() - t0,
            message=str(err),
        )
    status = _status(prob)
    seconds = time.perf_counter() - t0
    if status != "optimal":
        return LimitPoint(
            epsilon,
            None,
            None,
            status,
            problem.kind,
            "cvxpy-clarabel",
            seconds,
            message=str(prob.status),
        )
    u, start = _answer(problem, e)
    traj = problem.simulate(u, start)
    return LimitPoint(
        epsilon,
        traj.tfe,
        traj.travel,
        "optimal",
        problem.kind,
        "cvxpy-clarabel",
        seconds,
        u,
        str(prob.status),
    )


def least_travel(problem: Any) -> tuple[float, str]:
    """The least travel (m) the input's range holds on the window: an LP.

    Parameters
    ----------
    problem
        A :class:`workbench.limit.problem.LinearLimit`.

    Returns
    -------
    tuple
        (least max |q1 − qs| over the evaluated samples in m, cvxpy's status); NaN when
        the LP was not solved.
    """
    e = _expressions(problem)
    t = cp.Variable()
    cons = [*e["cons"], cp.abs(e["d"][e["travel_from"] :]) <= t]
    prob = cp.Problem(cp.Minimize(t * 1e3), cons)
    try:
        _solve(prob)
    except cp.error.SolverError as err:
        return float("nan"), str(err)
    if _status(prob) != "optimal":
        return float("nan"), str(prob.status)
    return problem.simulate(*_answer(problem, e)).travel, str(prob.status)
