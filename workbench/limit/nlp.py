"""The convex limit by Ipopt through CasADi, with exact sparse derivatives.

The decision variables are the commands u_0 … u_{K−1} (scaled by the input's range) and
what the transcription adds (:mod:`workbench.limit.transcription`); the constraints the
transcription's dynamics (= 0), |q1 − qs| ≤ ε on the evaluated samples and the free stroke
before them; the objective TFE² (the weighted seat acceleration's mean square over the
evaluated samples over a_w,base²). The problem is a QP, so Ipopt is told its Hessian and
Jacobians are constant; CasADi gives them exactly and sparse.
"""

from __future__ import annotations

import time
from typing import Any

import casadi as ca
import numpy as np

from workbench.limit.result import LimitPoint
from workbench.limit.transcription import transcription_named

__all__ = ["solve_nlp", "IPOPT_OPTIONS"]

#: Ipopt's options: tight tolerances (1e-6 in TFE needs the QP solved well below it).
IPOPT_OPTIONS = {
    "ipopt.tol": 1e-11,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.print_level": 0,
    "ipopt.hessian_constant": "yes",
    "ipopt.jac_c_constant": "yes",
    "ipopt.jac_d_constant": "yes",
    "ipopt.mu_strategy": "adaptive",
    "ipopt.max_iter": 500,
    "print_time": False,
}


def solve_nlp(problem: Any, epsilon: float, transcription: str) -> LimitPoint:
    """The convex limit at travel limit ε (m) by Ipopt with ``transcription``.

    Parameters
    ----------
    problem
        A :class:`workbench.limit.problem.LinearLimit`.
    epsilon
        Travel limit ε, m.
    transcription
        ``collocation`` or ``multiple_shooting``.

    Returns
    -------
    LimitPoint
        Status from Ipopt's return status: ``optimal`` (solved, also to an acceptable
        level), ``infeasible`` (infeasibility detected) or ``failed``.
    """
    t0 = time.perf_counter()
    tr = transcription_named(transcription)
    k, su = problem.n_commands, problem.scales["u"]
    us = ca.MX.sym("u", k)  # the commands over the input's scale
    full = ca.vertcat(problem.rest / su, us) * su
    ue = full[problem.schedule.early.tolist()].T
    ul = full[problem.schedule.late.tolist()].T
    parts = tr.build(problem, ue, ul)
    i0, n = problem.window.first, problem.window.n
    scale = 1.0 / (problem.aw_base**2 * (n - i0))
    f = ca.sumsqr(parts.weighted[:, i0:]) * scale
    g = [parts.dynamics, ca.vec(parts.deflection[:, i0:]) / epsilon]
    lbg = [np.zeros(parts.dynamics.numel()), -np.ones(n - i0)]
    ubg = [np.zeros(parts.dynamics.numel()), np.ones(n - i0)]
    if problem.free_stroke is not None and i0 > 0:
        g.append(ca.vec(parts.deflection[:, :i0]) / problem.free_stroke)
        lbg.append(-np.ones(i0))
        ubg.append(np.ones(i0))
    lo, hi = problem.bounds
    nlp = {"x": ca.vertcat(us, parts.added), "f": f, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("limit", "ipopt", nlp, IPOPT_OPTIONS)
    lbx = np.concatenate([np.full(k, lo / su), parts.lbw])
    ubx = np.concatenate([np.full(k, hi / su), parts.ubw])
    x0 = np.concatenate([np.zeros(k), parts.w0])
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    stats = solver.stats()
    ret = str(stats.get("return_status", ""))
    seconds = time.perf_counter() - t0
    name = f"ipopt-{transcription}"
    if ret in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        cmds = np.asarray(sol["x"][:k], float).ravel() * su
        traj = problem.simulate(cmds)
        return LimitPoint(
            epsilon, traj.tfe, traj.travel, "optimal", problem.kind, name, seconds, cmds, ret
        )
    status = "infeasible" if ret == "Infeasible_Problem_Detected" else "failed"
    return LimitPoint(epsilon, None, None, status, problem.kind, name, seconds, message=ret)
