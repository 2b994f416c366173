"""Fitting a muscle force law to measured points: a convex cvxpy start, then Ipopt with
exact derivatives and Gauss–Newton standard errors (:func:`fit_force_map`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.actuators.muscle import law_parameters, muscle_force_expression
from workbench.errors import InputError, SolverError

__all__ = ["ForceMapFit", "fit_force_map"]

#: Grid of the non-linear coefficients for the convex starting fit.
_GRID_POINTS = 25


@dataclass(frozen=True)
class ForceMapFit:
    """Ipopt's answer for one set of points.

    Attributes
    ----------
    theta
        Fitted coefficients (SI, order of :func:`law_parameters`).
    std_errors
        Gauss–Newton standard errors (same units); ``inf`` where undetermined.
    initial
        The starting coefficients (the convex cvxpy fit unless given).
    status, converged, iterations
        Ipopt's return status, whether it reports success, its iteration count.
    rss
        Residual sum of squares of the raw law (N²).
    """

    theta: np.ndarray
    std_errors: np.ndarray
    initial: np.ndarray
    status: str
    converged: bool
    iterations: int
    rss: float


def _residual_functions(
    model: str, inner_radius: float | None, n: int
) -> tuple[ca.Function, ca.Function]:
    """Mapped raw law F(p, ε; θ) over n points and its Jacobian in θ."""
    npar = len(law_parameters(model))
    p, e, th = ca.SX.sym("p"), ca.SX.sym("eps"), ca.SX.sym("theta", npar)
    raw = muscle_force_expression(model, p, e, th, inner_radius)
    one = ca.Function("law", [p, e, th], [raw, ca.gradient(raw, th)])
    P, E = ca.SX.sym("P", 1, n), ca.SX.sym("E", 1, n)
    F, J = one.map(n)(P, E, ca.repmat(th, 1, n))
    law = ca.Function("law_map", [P, E, th], [F.T])
    jac = ca.Function("law_jac", [P, E, th], [J.T])  # n × npar
    return law, jac


def _convex_start(
    model: str, inner_radius: float | None, pressure: np.ndarray, eps: np.ndarray, force: np.ndarray
) -> np.ndarray:
    """Convex least squares (cvxpy) in the linear coefficients, non-linear ones on a grid."""
    # cvxpy is heavy: imported only for a starting fit
    import cvxpy as cp

    params = law_parameters(model)
    npar = len(params)
    n = force.size
    law, jac = _residual_functions(model, inner_radius, n)
    # Which coefficients enter linearly: the Hessian of the law in them is zero.
    p, e, th = ca.SX.sym("p"), ca.SX.sym("eps"), ca.SX.sym("theta", npar)
    raw = muscle_force_expression(model, p, e, th, inner_radius)
    hess = ca.jacobian(ca.gradient(raw, th), th).sparsity()  # structural non-zeros
    nonlinear = [i for i in range(npar) if hess.has_nz(i, i)]
    linear = [i for i in range(npar) if i not in nonlinear]
    if len(nonlinear) > 1 or any(hess.has_nz(i, j) for i in linear for j in linear):
        # Not the case for the shipped laws: each is linear in all but at most one.
        raise InputError(f"model {model!r}: no convex starting fit (not linear in all but one)")
    grid: list[float | None] = [None]
    if nonlinear:
        q = params[nonlinear[0]]
        grid = list(np.geomspace(q.lower, q.upper, _GRID_POINTS))
    lo = np.array([params[i].lower for i in linear])
    hi = np.array([params[i].upper for i in linear])
    X = cp.Parameter((n, len(linear)))
    y = cp.Parameter(n)
    c = cp.Variable(len(linear))  # scaled coefficients c = θ_lin · column scale
    c_lo, c_hi = cp.Parameter(len(linear)), cp.Parameter(len(linear))
    problem = cp.Problem(cp.Minimize(cp.sum_squares(X @ c - y) / n), [c >= c_lo, c <= c_hi])
    fscale = float(np.std(force)) or 1.0
    best: tuple[float, np.ndarray] | None = None
    for g in grid:
        theta = np.array([q.nominal for q in params], dtype=float)
        if g is not None:
            theta[nonlinear[0]] = g
        theta[linear] = 0.0
        offset = np.array(law(pressure[None, :], eps[None, :], theta)).ravel()
        A = np.array(jac(pressure[None, :], eps[None, :], theta))[:, linear]
        scale = np.linalg.norm(A, axis=0) / math.sqrt(n)
        scale[scale == 0] = 1.0
        X.value = A / scale / fscale
        y.value = (force - offset) / fscale
        c_lo.value, c_hi.value = lo * scale, hi * scale
        problem.solve(solver="CLARABEL")
        if c.value is None or problem.status not in ("optimal", "optimal_inaccurate"):
            continue
        theta[linear] = c.value / scale
        rss = float(
            np.sum((np.array(law(pressure[None, :], eps[None, :], theta)).ravel() - force) ** 2)
        )
        if best is None or rss < best[0]:
            best = (rss, theta.copy())
    if best is None:
        raise SolverError(f"model {model!r}: the convex starting fit failed at every grid point")
    return best[1]


def fit_force_map(
    model: str,
    pressure: np.ndarray,
    contraction: np.ndarray,
    force: np.ndarray,
    inner_radius: float | None = None,
    start: np.ndarray | None = None,
    max_iter: int = 500,
) -> ForceMapFit:
    """Fit a muscle law to measured points with Ipopt (exact derivatives, bounds, scaling).

    Parameters
    ----------
    model
        ``"tondu_lopez"`` or ``"polynomial"``.
    pressure, contraction, force
        Measured points: gauge pressure (Pa), contraction ε (1), force (N).
    inner_radius
        r0 (m) for ``"tondu_lopez"``.
    start
        Starting coefficients (SI); default: the convex cvxpy fit.
    max_iter
        Ipopt iteration limit.

    Returns
    -------
    ForceMapFit
        Coefficients, Gauss–Newton standard errors, start, Ipopt status, iterations, RSS (N²).

    Raises
    ------
    InputError
        Fewer points than coefficients.
    """
    params = law_parameters(model)
    npar = len(params)
    n = force.size
    if n <= npar:
        raise InputError(f"{n} measured points cannot determine {npar} coefficients of {model!r}")
    theta0 = (
        _convex_start(model, inner_radius, pressure, contraction, force) if start is None else start
    )
    lo = np.array([q.lower for q in params])
    hi = np.array([q.upper for q in params])
    theta0 = np.clip(theta0, lo, hi)
    # Scale each coefficient by its start (or its nominal where the start is ~0).
    nominal = np.array([abs(q.nominal) for q in params])
    scale = np.where(np.abs(theta0) > 1e-9 * np.maximum(nominal, 1e-300), np.abs(theta0), nominal)
    law, jac = _residual_functions(model, inner_radius, n)
    fscale = float(np.std(force)) or 1.0
    solver = _solver(law, pressure, contraction, force, scale, fscale, max_iter)
    sol = solver(x0=theta0 / scale, lbx=lo / scale, ubx=hi / scale)
    stats = solver.stats()
    theta = np.array(sol["x"]).ravel() * scale
    res = np.array(law(pressure[None, :], contraction[None, :], theta)).ravel() - force
    rss = float(res @ res)
    J = np.array(jac(pressure[None, :], contraction[None, :], theta))
    return ForceMapFit(
        theta=theta,
        std_errors=_std_errors(J, scale, rss / (n - npar)),
        initial=theta0,
        status=str(stats["return_status"]),
        converged=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        rss=rss,
    )


def _solver(
    law: ca.Function,
    pressure: np.ndarray,
    contraction: np.ndarray,
    force: np.ndarray,
    scale: np.ndarray,
    fscale: float,
    max_iter: int,
) -> ca.Function:
    """Ipopt on ½ mean((F(z · scale) − F_meas)/fscale)² in the scaled coefficients z."""
    n = force.size
    z = ca.SX.sym("z", scale.size)
    r = (law(pressure[None, :], contraction[None, :], z * scale) - force) / fscale
    return ca.nlpsol(
        "force_map_fit",
        "ipopt",
        {"x": z, "f": 0.5 * ca.sumsqr(r) / n},
        {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": 1e-12,
            "ipopt.max_iter": max_iter,
        },
    )


def _std_errors(J: np.ndarray, scale: np.ndarray, sigma2: float) -> np.ndarray:
    """Gauss–Newton standard errors √diag(σ²(JᵀJ)⁻¹), SI."""
    # Gauss–Newton covariance σ²(JᵀJ)⁻¹, computed in scaled coordinates for conditioning.
    # From the SVD J_s = U S Vᵀ: diag(V S⁻² Vᵀ) is never negative, and a direction the
    # data do not determine (S ≈ 0) shows as a huge or infinite error, not as noise.
    _, sv, vt = np.linalg.svd(J * scale, full_matrices=False)
    with np.errstate(divide="ignore"):
        inv_s2 = np.where(sv > 0, 1.0 / sv**2, np.inf)
    return np.sqrt(sigma2 * (vt.T**2 @ inv_s2)) * scale


def _nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    """docs/science.md §5: ‖F_model − F_meas‖₂ / ‖F_meas − mean(F_meas)‖₂."""
    den = float(np.linalg.norm(measured - measured.mean()))
    return float(np.linalg.norm(model - measured)) / den if den > 0 else math.inf
