"""The record fit: starts, Ipopt, uncertainty and the evaluation on every record
(docs/science.md §5)."""

from __future__ import annotations

import dataclasses
import logging
import os
import platform
import time
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

from workbench.actuators.mr_damper import (
    BoucWenDamper,
    frequency_response,
    published_utfsm_parameters,
)
from workbench.errors import InputError
from workbench.identify.records.data import (
    MeasuredRecord,
    _input_varies,
    load_records,
    nrmse,
    record_currents,
    record_mask,
)
from workbench.identify.records.problem import (
    FitProblem,
    gauss_newton_covariance,
    setup_fit,
)
from workbench.identify.records.result import (
    IdentificationResult,
    RecordFit,
)
from workbench.identify.records.simulation import (
    _kappa_bound,
    record_substeps,
    simulate_force,
)
from workbench.identify.records.starts import (
    convex_start,
)
from workbench.identify.records.study import (
    RecordStudy,
    load_study,
    make_element,
)

# -- the fit ---------------------------------------------------------------------------------
#: the package's logger, as before the module became a package
log = logging.getLogger(__package__)


def _versions() -> dict[str, str]:
    import scipy

    return {
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


def _reference_element(study: RecordStudy) -> tuple[BoucWenDamper, np.ndarray] | None:
    if not study.options.reference:
        return None
    current_max = float(study.options.model_options.get("current_max", 1.0))
    ref = BoucWenDamper(current_max=current_max)
    return ref, ref.parameter_vector(published_utfsm_parameters())


def fit_records(
    study: RecordStudy,
    records: Sequence[MeasuredRecord] | None = None,
    progress: Callable[[str], None] | None = None,
) -> IdentificationResult:
    """Fit a study's model to its fit records and evaluate it on all records.

    Parameters
    ----------
    study
        A study from :func:`load_study`.
    records
        Its records, if already loaded (default: read them).
    progress
        Called with one-line progress messages (default: ``logging`` at INFO).

    Returns
    -------
    IdentificationResult
        Also when Ipopt did not converge (then ``converged`` is False).

    Raises
    ------
    InputError
        When the fit records have no more evaluated samples than free parameters.
    """
    say = progress or log.info
    t_start = time.perf_counter()
    src = str(study.path)
    opts = study.options
    recs = tuple(records) if records is not None else load_records(study)
    element = make_element(study.model, opts.model_options, src)
    driven = any(_input_varies(r) for r in recs if r.role == "fit")
    setup = setup_fit(element, study.model, opts, src, driven)
    masks = [record_mask(r, opts.warmup, src) for r in recs]
    threads = opts.threads or os.cpu_count() or 1
    fit_idx = [k for k, r in enumerate(recs) if r.role == "fit"]
    fit_recs = [recs[k] for k in fit_idx]
    fit_masks = [masks[k] for k in fit_idx]
    n_fit = int(sum(np.count_nonzero(m) for m in fit_masks))
    if n_fit <= len(setup.free):
        # as many parameters as samples: any fit is exact and its standard errors are 0
        raise InputError(
            f"the fit records have {n_fit} evaluated samples (warm-up {opts.warmup:g} s left "
            f"out) for {len(setup.free)} free parameters; expected more samples than "
            "free parameters (longer records, a shorter warm-up, or fewer free parameters)",
            src,
        )
    substeps_all = [record_substeps(element, r, opts, setup.fixed_values) for r in recs]
    fit_sub = [substeps_all[k] for k in fit_idx]
    say(
        f"{study.name}: {study.model}, {len(fit_recs)} fit and {len(recs) - len(fit_recs)} "
        f"validation records, {len(setup.free)} free parameters"
    )
    other_currents = [i for r in recs if r.role != "fit" for i in record_currents(r)]
    problem = FitProblem(setup, fit_recs, fit_masks, fit_sub, opts, threads, other_currents)
    # starts
    starts: list[tuple[str, np.ndarray]] = []
    full_lo = setup.fixed_values.copy()
    full_hi = setup.fixed_values.copy()
    full_lo[setup.free], full_hi[setup.free] = setup.lower, setup.upper
    free_names = [setup.names[k] for k in setup.free]
    guess = None
    if any(r.u is not None for r in fit_recs):
        # the convex start groups samples by their constant current (P(i), Q(i) per
        # current); a time-varying, lagged current forms no such groups
        say("convex start skipped: the input varies along the records")
    else:
        try:
            guess = convex_start(
                element,
                setup.fixed_values,
                free_names,
                fit_recs,
                fit_masks,
                fit_sub,
                (full_lo, full_hi),
            )
        except (ValueError, np.linalg.LinAlgError) as exc:  # a start, not the answer
            say(f"convex start failed: {exc}")
    if guess is not None:
        starts.append(("convex", guess))
    starts.append(("nominal", setup.fixed_values.copy()))
    base_theta = [setup.theta_of(p) for _, p in starts]
    base_obj = [problem.objective(th) for th in base_theta]
    if not np.all(np.isfinite(base_obj)) and np.any(np.isfinite(base_obj)):
        # a start whose simulation is not finite (e.g. a convex guess outside what the
        # sub-steps resolve) cannot start Ipopt: drop it
        for (origin, _), f in zip(starts, base_obj, strict=True):
            if not np.isfinite(f):
                say(f"start {origin} dropped: its objective is not finite")
        keep = [k for k, f in enumerate(base_obj) if np.isfinite(f)]
        starts = [starts[k] for k in keep]
        base_theta = [base_theta[k] for k in keep]
        base_obj = [base_obj[k] for k in keep]
    base = (
        base_theta[int(np.nanargmin(base_obj))] if np.any(np.isfinite(base_obj)) else base_theta[-1]
    )
    rng = np.random.default_rng(opts.seed)
    lo_th, hi_th = setup.lower / setup.scale, setup.upper / setup.scale
    tries = 0
    while len(starts) < max(opts.starts, 1) and tries < 100 * max(opts.starts, 1):
        # log-normal around the better base; draws that break a constraint (a law
        # negative, the hysteresis too stiff for the sub-steps) are drawn again
        tries += 1
        xi = rng.standard_normal(base.size)
        big = np.abs(base) > 0.05
        th = np.where(
            big, base * np.exp(opts.start_spread * xi), base + 0.1 * opts.start_spread * xi
        )
        th = np.clip(th, lo_th + 1e-6 * (hi_th - lo_th), hi_th - 1e-6 * (hi_th - lo_th))
        gval = np.array(problem.constraint(th)).ravel()
        if np.all(gval >= problem.lbg) and np.all(gval <= problem.ubg):
            starts.append((f"random {len(starts)}", setup.p_of(th)))
    starts = starts[: max(opts.starts, 1)]
    # screening
    screen = opts.screen_iter if len(starts) > 1 else 0
    summaries = []
    best: tuple[float, np.ndarray, str, int] | None = None
    lbx = setup.lower / setup.scale
    ubx = setup.upper / setup.scale
    if screen > 0:
        solver = problem.solver(screen, opts.tol)
        for k, (origin, p0) in enumerate(starts):
            th0 = np.clip(setup.theta_of(p0), lbx, ubx)
            f0 = problem.objective(th0)
            sol = solver(x0=th0, lbx=lbx, ubx=ubx, lbg=problem.lbg, ubg=problem.ubg)
            st = solver.stats()
            # the objective at the returned point (a failed run may report a stale f)
            fk = problem.objective(np.array(sol["x"]).ravel())
            summaries.append(
                {
                    "start": k,
                    "origin": origin,
                    "objective_initial": f0,
                    "objective_screened": fk,
                    "status": st["return_status"],
                }
            )
            say(
                f"start {k + 1}/{len(starts)} ({origin}): objective {f0:.5f} -> {fk:.5f} "
                f"after {st['iter_count']} iterations"
            )
            theta_k = np.array(sol["x"]).ravel()
            if np.isfinite(fk) and (best is None or fk < best[0]):
                best = (fk, theta_k, origin, k)
    if best is None:
        origin, p0 = starts[0]
        th0 = np.clip(setup.theta_of(p0), lbx, ubx)
        f0 = problem.objective(th0)
        best = (f0 if np.isfinite(f0) else np.inf, th0, origin, 0)
        if not summaries:
            summaries.append(
                {
                    "start": 0,
                    "origin": origin,
                    "objective_initial": f0,
                    "objective_screened": None,
                    "status": "not screened",
                }
            )
    say(f"continuing from start {best[3] + 1} ({best[2]})")
    solver = problem.solver(opts.max_iter, opts.tol)
    sol = solver(x0=best[1], lbx=lbx, ubx=ubx, lbg=problem.lbg, ubg=problem.ubg)
    stats = solver.stats()
    status = str(stats["return_status"])
    converged = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    theta = np.array(sol["x"]).ravel()
    objective = problem.objective(theta)
    kept = "final Ipopt iterate"
    if not objective <= best[0] and np.isfinite(best[0]):
        # Ipopt may end (e.g. at its iteration limit) worse than where it started: keep
        # the best point seen; the status still says how the final run ended
        theta, objective, kept = best[1], best[0], f"screened point of start {best[3] + 1}"
    p_fit = setup.p_of(theta)
    say(f"Ipopt: {status} after {stats['iter_count']} iterations, objective {objective:.6f}")
    # uncertainty: the Gauss–Newton covariance with one residual variance per record
    r, jac = problem.cache.residuals(theta)
    names = setup.names
    se: dict[str, float | None] = {n: None for n in names}
    if np.all(np.isfinite(r)) and np.all(np.isfinite(jac)):
        cov = gauss_newton_covariance(r, jac, [int(m.sum()) for m in fit_masks])
        se_theta = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        for k, idx in enumerate(setup.free):
            se[names[idx]] = float(se_theta[k] * setup.scale[k])
    else:
        say("no standard errors: the residuals or their Jacobian are not finite")
    # evaluation on every record, and the published reference by the same code
    fixed = setup.fixed
    f_model = simulate_force(element, p_fit, recs, substeps_all, threads, fixed)
    f_half = simulate_force(element, p_fit, recs, [2 * m for m in substeps_all], threads, fixed)
    ref = _reference_element(study)
    f_ref: list[np.ndarray | None] = [None] * len(recs)
    f_ref_same: list[np.ndarray | None] = [None] * len(recs)
    ref_info = None
    if ref is not None:
        ref_el, ref_p = ref
        ref_sub = [record_substeps(ref_el, r, opts, ref_p) for r in recs]
        f_ref_same = list(simulate_force(ref_el, ref_p, recs, ref_sub, threads))
        as_given = [r if r.v_column is None else dataclasses.replace(r, v=r.v_column) for r in recs]
        if any(a.v is not r.v for a, r in zip(as_given, recs, strict=True)):
            ref_sub = [record_substeps(ref_el, r, opts, ref_p) for r in as_given]
            f_ref = list(simulate_force(ref_el, ref_p, as_given, ref_sub, threads))
        else:
            f_ref = f_ref_same
        ref_info = {
            "name": "published UTFSM fit (docs/science.md §5), SI",
            "model": ref_el.name,
            "parameters": dict(zip(ref_el.parameter_names, map(float, ref_p), strict=True)),
        }
    fits, halving = [], 0.0
    for k, rec in enumerate(recs):
        m = masks[k]
        e = nrmse(f_model[k][m], rec.force[m])
        halving = max(halving, abs(e - nrmse(f_half[k][m], rec.force[m])))
        e_ref = nrmse(f_ref[k][m], rec.force[m]) if f_ref[k] is not None else None
        e_same = nrmse(f_ref_same[k][m], rec.force[m]) if f_ref_same[k] is not None else None
        fits.append(
            RecordFit(
                rec.file,
                rec.role,
                rec.current,
                e,
                e_ref,
                e_same,
                int(m.sum()),
                float(rec.t[-1] - rec.t[0]),
                substeps_all[k],
                rec.t,
                rec.x,
                rec.v,
                rec.force,
                f_model[k],
                f_ref[k],
                u=rec.u,
                signals=rec.signals,
            )
        )
    try:
        fr = frequency_response(element, p_fit)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        say(f"frequency response failed: {exc}")
        fr = None
    elapsed = time.perf_counter() - t_start
    scheme = (
        "RK4 sub-steps per sample, stroke and velocity interpolated linearly"
        if element.states
        else "algebraic (no state)"
    )
    if any(r.u is not None for r in recs):
        scheme += (
            "; input u held over each sample (zero-order hold: u_k over [t_k, t_k+1)) and "
            "fed through the element's driver dynamics"
        )

    def kappa_of(rec: MeasuredRecord) -> float | None:
        vals = [_kappa_bound(element, i, opts, setup.fixed_values) for i in record_currents(rec)]
        return max((v for v in vals if v is not None), default=None)

    integrator = {
        "scheme": scheme,
        "substeps": {rec.file: m for rec, m in zip(recs, substeps_all, strict=True)},
        "kappa_margin": opts.kappa_margin,
        "kappa_bound_1_m": {rec.file: kappa_of(rec) for rec in recs},
        "stability_factor": opts.stability_factor,
        "max_substep_s": opts.max_substep,
        "step_halving_max_change": halving,
        "gauss_newton_evaluations": problem.cache.evaluations,
        "result_from": kept,
    }
    result = IdentificationResult(
        study=study.name,
        study_path=str(study.path),
        model=study.model,
        model_options=element.options(),  # type: ignore[attr-defined]
        status=status,
        converged=converged,
        parameters=dict(zip(names, map(float, p_fit), strict=True)),
        standard_errors=se,
        units={q.name: q.unit for q in element.parameters},
        fixed=tuple(n for k, n in enumerate(names) if k not in setup.free),
        records=tuple(fits),
        objective=objective,
        iterations=int(stats["iter_count"]),
        elapsed_s=elapsed,
        starts=tuple(summaries),
        integrator=integrator,
        reference=ref_info,
        frequency_response=fr,
        warmup=opts.warmup,
        spec={"study": study.to_json(), "versions": _versions()},
    )
    say(
        f"{study.name}: mean NRMSE fit {_fmt(result.mean_nrmse('fit'))}, validate "
        f"{_fmt(result.mean_nrmse('validate'))}; published fit "
        f"{_fmt(result.reference_mean_nrmse('fit'))} / "
        f"{_fmt(result.reference_mean_nrmse('validate'))} ({elapsed:.1f} s)"
    )
    return result


def _fmt(v: float | None) -> str:
    return "–" if v is None else f"{v:.4f}"


def run_study(
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> IdentificationResult:
    """Load a record-based study, read its records and fit (no files written).

    Parameters
    ----------
    path
        The study file (TOML).
    data_root
        Folder of the records, overriding the study's ``data_root``.
    progress
        Called with progress messages.
    """
    study = load_study(path, data_root)
    return fit_records(study, load_records(study), progress)
