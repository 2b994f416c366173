"""The body fit: log-parameters, complex-log residuals, Ipopt from several starts,
Gauss–Newton standard errors (method in :mod:`workbench.identify.apparent_mass`)."""

from __future__ import annotations

import logging
import math
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from workbench.body import BodyModel, Link
from workbench.errors import InputError
from workbench.identify.apparent_mass.curve import MeasuredCurve, load_curve
from workbench.identify.apparent_mass.model import _evaluate, response_function
from workbench.identify.apparent_mass.result import ApparentMassResult, ParameterFit
from workbench.identify.apparent_mass.study import ApparentMassStudy, load_study

__all__ = ["IDENTIFIABLE_CONDITION", "fit_body", "run_study"]

log = logging.getLogger(__name__)

# Largest condition number of the (constraint-projected) Jacobian in ln p for which the
# free parameters count as determined by the curve: beyond it a direction is flat to
# within what 3 % noise on a few dozen points can resolve by many orders of magnitude.
IDENTIFIABLE_CONDITION = 1.0e6


def _nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    den = float(np.linalg.norm(measured - measured.mean()))
    return float(np.linalg.norm(model - measured)) / den if den > 0 else math.nan


def _versions() -> dict[str, str]:
    return {"python": platform.python_version(), "casadi": ca.__version__, "numpy": np.__version__}


@dataclass(frozen=True, eq=False)
class _Problem:
    """The fit as a CasADi NLP in θ = ln p of the free parameters.

    ``names``: every body parameter; ``free``, ``idx``: the free ones and their
    positions; ``p_nominal``: the body's values; ``mass_free``: positions in θ of the
    free masses; ``solver``, ``rj`` (residuals and Jacobian), ``objective``: functions
    of θ; ``lo``, ``hi``: bounds in θ; ``lbg``, ``ubg``: of the mass constraint.
    """

    names: list[str]
    free: list[str]
    idx: list[int]
    p_nominal: np.ndarray
    mass_free: list[int]
    solver: ca.Function
    rj: ca.Function
    objective: ca.Function
    lo: np.ndarray
    hi: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray


def _problem(study: ApparentMassStudy, curve: MeasuredCurve) -> _Problem:
    """Build residuals, Jacobian, Gauss–Newton Hessian and the Ipopt solver."""
    body = study.body
    values = body.parameters()
    names = list(values)
    free = list(study.free)
    idx = [names.index(k) for k in free]
    nf = len(free)
    theta = ca.SX.sym("theta", nf)
    p_nominal = np.array([values[k] for k in names])
    p_sym = [ca.SX(v) for v in p_nominal]
    for k, i in enumerate(idx):
        p_sym[i] = ca.exp(theta[k])  # log-parameter scaling: θ = ln p
    r = _residual(study, curve, ca.vertcat(*p_sym))
    jac = ca.jacobian(r, theta)
    f_obj = 0.5 * ca.sumsqr(r)
    mass_free = [k for k, n in enumerate(free) if n.startswith("m")]
    if study.fix_total_mass:
        fixed_mass = sum(values[f"m{j}"] for j in range(2, body.n + 1) if f"m{j}" not in free)
        g = ca.sum1(ca.vertcat(*[ca.exp(theta[k]) for k in mass_free])) + fixed_mass
        g = (g - float(study.static_mass)) / float(study.static_mass)  # type: ignore[arg-type]
        lbg = ubg = np.zeros(1)
    else:
        g = ca.SX(0, 1)
        lbg = ubg = np.zeros(0)
    return _Problem(
        names=names,
        free=free,
        idx=idx,
        p_nominal=p_nominal,
        mass_free=mass_free,
        solver=_solver(study, theta, jac, f_obj, g),
        rj=ca.Function("rj", [theta], [r, jac]),
        objective=ca.Function("objective", [theta], [f_obj]),
        lo=np.log([study.bounds[k][0] for k in free]),
        hi=np.log([study.bounds[k][1] for k in free]),
        lbg=lbg,
        ubg=ubg,
    )


def _residual(study: ApparentMassStudy, curve: MeasuredCurve, p_vec: ca.SX) -> ca.SX:
    """Log-magnitude residuals (Np), then the weighted wrapped phase residuals (rad)."""
    body = study.body
    resp = response_function(body, study.curve, study.mass, study.anchors, study.interface)
    meas = curve.response
    omega = 2 * np.pi * curve.frequency_hz
    r_mag, r_ph = [], []
    for k in range(omega.size):
        a, b = resp(p_vec, omega[k])
        c, d = float(meas[k].real), float(meas[k].imag)
        # ln(H_model/H_meas) = ln|H_model| − ln|H_meas| + j·(wrapped phase difference)
        r_mag.append(0.5 * ca.log(a**2 + b**2) - math.log(abs(meas[k])))
        r_ph.append(ca.atan2(b * c - a * d, a * c + b * d))
    return ca.vertcat(*r_mag, study.phase_weight * ca.vertcat(*r_ph))


def _solver(
    study: ApparentMassStudy, theta: ca.SX, jac: ca.SX, f_obj: ca.SX, g: ca.SX
) -> ca.Function:
    """Ipopt with the Gauss–Newton Hessian JᵀJ (+ the exact one of the constraint)."""
    nf = theta.numel()
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", g.numel())
    hess_g = ca.hessian(ca.dot(lam_g, g), theta)[0] if g.numel() else ca.SX.zeros(nf, nf)
    hess_lag = ca.Function(
        "hess_lag",
        [theta, ca.SX.sym("p", 0), lam_f, lam_g],
        [ca.triu(lam_f * ca.mtimes(jac.T, jac) + hess_g)],  # Gauss–Newton: JᵀJ
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    opts = {
        "hess_lag": hess_lag,
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": study.max_iter,
        "ipopt.tol": study.tol,
        "ipopt.acceptable_tol": 1e3 * study.tol,
        "ipopt.acceptable_obj_change_tol": 1e-12,
    }
    return ca.nlpsol("body_fit", "ipopt", {"x": theta, "f": f_obj, "g": g}, opts)


def _solve_starts(
    study: ApparentMassStudy, pb: _Problem, curve: MeasuredCurve, say: Callable[[str], None]
) -> tuple[list[dict[str, Any]], tuple[float, np.ndarray, str, int, bool]]:
    """Ipopt from every start; the summaries and the best (objective, θ, status, start,
    converged): a converged start beats any that did not converge, then the lower
    objective."""
    lo, hi = pb.lo, pb.hi
    rng = np.random.default_rng(study.seed)
    starts: list[tuple[str, np.ndarray]] = []
    if study.start_from_preset:
        starts.append(("preset", np.clip(np.log(pb.p_nominal[pb.idx]), lo, hi)))
    while len(starts) < study.starts:
        starts.append((f"random {len(starts) + 1}", rng.uniform(lo, hi)))  # log-uniform
    say(
        f"{study.name}: {study.curve}, {curve.frequency_hz.size} points, {len(pb.free)} free "
        f"parameters, {len(starts)} starts"
    )
    summaries: list[dict[str, Any]] = []
    best: tuple[float, np.ndarray, str, int, bool] | None = None
    for k, (origin, th0) in enumerate(starts):
        f0 = float(pb.objective(th0))
        sol = pb.solver(x0=th0, lbx=lo, ubx=hi, lbg=pb.lbg, ubg=pb.ubg)
        stats = pb.solver.stats()
        status = str(stats["return_status"])
        ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        th = np.array(sol["x"]).ravel()
        fk = float(pb.objective(th))
        summaries.append(
            {
                "start": k + 1,
                "origin": origin,
                "objective_initial": f0,
                "objective_final": fk,
                "status": status,
                "iterations": int(stats["iter_count"]),
            }
        )
        say(f"start {k + 1}/{len(starts)} ({origin}): {f0:.4g} -> {fk:.6g}, {status}")
        # a converged start beats any that did not converge; then the lower objective
        if np.isfinite(fk) and (best is None or (ok, -fk) > (best[4], -best[0])):
            best = (fk, th, status, k, ok)
    if best is None:
        raise InputError(f"no start gave a finite objective for {study.name}", str(study.path))
    return summaries, best


@dataclass(frozen=True)
class _Uncertainty:
    """Gauss–Newton uncertainty at the optimum: s², degrees of freedom, SE(θ), the
    condition number, identifiability and the least determined direction."""

    s2: float
    dof: int
    se_theta: np.ndarray
    condition: float
    identifiable: bool
    null_direction: dict[str, float]


def _uncertainty(study: ApparentMassStudy, pb: _Problem, th: np.ndarray) -> _Uncertainty:
    """Gauss–Newton covariance, projected on the mass constraint if any."""
    nf = len(pb.free)
    rv, jv = (np.array(v) for v in pb.rj(th))
    rv = rv.ravel()
    m = rv.size
    basis = np.eye(nf)
    if study.fix_total_mass:
        grad_g = np.zeros(nf)
        grad_g[pb.mass_free] = np.exp(th[pb.mass_free])
        _, _, vt = np.linalg.svd(grad_g[None, :])
        basis = vt[1:].T  # null space of the constraint's gradient
    p_eff = basis.shape[1]
    dof = max(m - p_eff, 1)
    s2 = float(rv @ rv) / dof
    jz = jv @ basis
    # full inverse through the SVD, no truncation: a direction the curve does not
    # determine shows up as a huge standard error, not as a hidden zero
    _, sv, vt = np.linalg.svd(jz, full_matrices=False)
    sv_safe = np.maximum(sv, np.finfo(float).tiny)
    cov = s2 * basis @ (vt.T / sv_safe**2) @ vt @ basis.T
    se_theta = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    condition = float(sv[0] / sv_safe[-1])
    null = basis @ vt[-1]
    null /= np.abs(null).max()
    return _Uncertainty(
        s2=s2,
        dof=dof,
        se_theta=se_theta,
        condition=condition,
        identifiable=condition < IDENTIFIABLE_CONDITION,
        null_direction={pb.free[k]: float(v) for k, v in enumerate(null) if abs(v) >= 0.05},
    )


def _parameter_table(
    study: ApparentMassStudy, pb: _Problem, th: np.ndarray, se_theta: np.ndarray
) -> tuple[np.ndarray, list[ParameterFit]]:
    """Every body parameter's fitted value (SI) and its :class:`ParameterFit`."""
    lo, hi, free = pb.lo, pb.hi, pb.free
    p_fit = pb.p_nominal.copy()
    p_fit[pb.idx] = np.exp(th)
    params = []
    for i, n in enumerate(pb.names):
        if n in free:
            k = free.index(n)
            tol_b = 1e-6 * (hi[k] - lo[k])
            params.append(
                ParameterFit(
                    n,
                    float(p_fit[i]),
                    _unit(n),
                    float(p_fit[i] * se_theta[k]),
                    True,
                    float(pb.p_nominal[i]),
                    study.bounds[n][0],
                    study.bounds[n][1],
                    bool(th[k] - lo[k] < tol_b or hi[k] - th[k] < tol_b),
                )
            )
        else:
            params.append(
                ParameterFit(
                    n,
                    float(p_fit[i]),
                    _unit(n),
                    None,
                    False,
                    float(pb.p_nominal[i]),
                    None,
                    None,
                    False,
                )
            )
    return p_fit, params


def _unit(name: str) -> str:
    return {"m": "kg", "c": "N/m", "d": "N s/m"}[name[0]]


def fit_body(
    study: ApparentMassStudy,
    curve: MeasuredCurve | None = None,
    progress: Callable[[str], None] | None = None,
) -> ApparentMassResult:
    """Fit the study's free body parameters to its curve (method in
    :mod:`workbench.identify.apparent_mass`).

    Parameters
    ----------
    study
        From :func:`~workbench.identify.apparent_mass.load_study`.
    curve
        The measured curve, if already loaded (default:
        :func:`~workbench.identify.apparent_mass.load_curve`).
    progress
        Called with one-line progress messages (default: ``logging`` at INFO).

    Returns
    -------
    ApparentMassResult
        Also when Ipopt did not converge from any start (then ``converged`` is False).
    """
    say = progress or log.info
    t0 = time.perf_counter()
    curve = curve if curve is not None else load_curve(study)
    pb = _problem(study, curve)
    summaries, (fk, th, status, kbest, converged) = _solve_starts(study, pb, curve, say)
    say(f"best: start {kbest + 1} ({summaries[kbest]['origin']}), objective {fk:.6g}")
    unc = _uncertainty(study, pb, th)
    if not unc.identifiable:
        say(
            f"{study.name}: the curve does not determine every free parameter (condition "
            f"number {unc.condition:.3g}); undetermined direction in ln p: "
            f"{unc.null_direction}. Fix the total mass (static_mass, fix_total_mass) or free "
            "fewer parameters."
        )
    p_fit, params = _parameter_table(study, pb, th, unc.se_theta)
    fitted = _with_values(
        study.body, dict(zip(pb.names, p_fit, strict=True)), study.name, curve.file
    )
    model = _evaluate(
        fitted, curve.frequency_hz, study.curve, study.mass, study.anchors, study.interface
    )
    dphi = np.angle(model / curve.response)
    meas_deg = np.degrees(curve.phase_rad)
    elapsed = time.perf_counter() - t0
    result = ApparentMassResult(
        study=study,
        status=status,
        converged=converged,
        parameters=tuple(params),
        body=fitted,
        curve=curve,
        model_response=model,
        objective=fk,
        residual_sigma=math.sqrt(unc.s2),
        rms_log_magnitude=float(np.sqrt(np.mean(np.log(np.abs(model) / curve.magnitude) ** 2))),
        rms_phase_rad=float(np.sqrt(np.mean(dphi**2))),
        nrmse_magnitude=_nrmse(np.abs(model), curve.magnitude),
        nrmse_phase=_nrmse(meas_deg + np.degrees(dphi), meas_deg),
        dof=unc.dof,
        condition_number=unc.condition,
        identifiable=unc.identifiable,
        null_direction=unc.null_direction,
        iterations=int(summaries[kbest]["iterations"]),
        elapsed_s=elapsed,
        starts=tuple(summaries),
        versions=_versions(),
    )
    say(
        f"{study.name}: {status}, NRMSE magnitude {result.nrmse_magnitude:.4f}, phase "
        f"{result.nrmse_phase:.4f} ({elapsed:.1f} s)"
    )
    return result


def _with_values(
    body: BodyModel, values: dict[str, float], name: str, source: str = "-"
) -> BodyModel:
    masses = tuple(float(values[f"m{j}"]) for j in range(1, body.n + 1))
    links = tuple(
        Link(lk.a, lk.b, float(values[f"c{lk.symbol}"]), float(values[f"d{lk.symbol}"]))
        for lk in body.links
    )
    return BodyModel(
        masses=masses,
        links=links,
        axis=body.axis,
        name=name,
        mass_names=body.mass_names,
        occupant_mass=body.occupant_mass,
        note=f"{body.name} fitted to the curve {Path(source).name} by identification study "
        f"{name!r}",
    )


def run_study(
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> ApparentMassResult:
    """Load an apparent-mass study, read its curve and fit (no files written).

    Parameters
    ----------
    path
        The study file (TOML).
    data_root
        Folder of the curve file, overriding the study file's folder.
    progress
        Called with progress messages.
    """
    study = load_study(path, data_root)
    return fit_body(study, load_curve(study), progress)
