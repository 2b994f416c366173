"""The record fit: starts, Ipopt, uncertainty and the evaluation on every record
(docs/science.md §5)."""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement
from workbench.actuators.mr_damper import (
    BoucWenDamper,
    FrequencyResponse,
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
    FitSetup,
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
from workbench.identify.records.starts import draw_starts, screen_starts
from workbench.identify.records.study import (
    REFERENCES,
    FitOptions,
    RecordStudy,
    load_study,
    make_element,
)

# -- the fit ---------------------------------------------------------------------------------
#: Relative eigenvalue of JᵀJ below which a direction of the parameters is not determined by
#: the records (:func:`undetermined`): some 1e4 times round-off of JᵀJ in double precision.
UNDETERMINED_RTOL = 1e-12

#: the package's logger, as before the module became a package
log = logging.getLogger(__package__)


def _versions() -> dict[str, str]:
    import scipy  # heavy third-party library, imported only for the version string

    return {
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


#: A reference fit: its element, its parameters (SI) and its ``name`` and ``label``
#: (what tables and figures call it).
_Reference = tuple[ControlElement, np.ndarray, dict[str, str]]


def _utfsm_reference(study: RecordStudy) -> _Reference:
    """The published UTFSM fit (docs/science.md §5) at the study's ``current_max``.

    A current-driven damper: a study whose damper is commanded by a voltage is refused
    it (its records' command is not that damper's coil current).
    """
    if study.options.model_options.get("input", "current") != "current":
        raise InputError(
            "key 'reference': 'utfsm' is a current-driven damper, not comparable with a "
            "voltage-driven one; name no reference",
            str(study.path),
        )
    current_max = float(study.options.model_options.get("current_max", 1.0))
    ref = BoucWenDamper(current_max=current_max)
    names = {"name": "published UTFSM fit (docs/science.md §5), SI", "label": "published fit"}
    return ref, ref.parameter_vector(published_utfsm_parameters()), names


#: Builders of the reference fits a study may name (``REFERENCES`` gives their sources).
_REFERENCE_BUILDERS: dict[str, Callable[[RecordStudy], _Reference]] = {
    "utfsm": _utfsm_reference,
}


def _reference_element(study: RecordStudy) -> _Reference | None:
    """The reference the study names (element, parameters SI, names), or None."""
    name = study.options.reference
    if name is None:
        return None
    return _REFERENCE_BUILDERS[name](study)


def fit_records(
    study: RecordStudy,
    records: Sequence[MeasuredRecord] | None = None,
    progress: Callable[[str], None] | None = None,
    checkpoint: Callable[[dict[str, Any]], None] | None = None,
) -> IdentificationResult:
    """Fit a study's model to its fit records and evaluate it on all records.

    Parameters
    ----------
    study
        A study from :func:`load_study`.
    records
        Its records, if already loaded (default: read them).
    progress
        Called with one-line progress messages (default: ``logging`` at INFO), also
        while Ipopt runs (objective and step, at most every ``PROGRESS_INTERVAL_S``).
    checkpoint
        Called with :func:`fit_checkpoint` the moment Ipopt ends, before the standard
        errors, the evaluation and the figures (a run killed later keeps its fit).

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
    setup, masks, threads, fit_idx, substeps_all = _prepare(study, recs, element)
    fit_recs, fit_masks, fit_sub = ([q[k] for k in fit_idx] for q in (recs, masks, substeps_all))
    say(
        f"{study.name}: {study.model}, {len(fit_recs)} fit and {len(recs) - len(fit_recs)} "
        f"validation records, {len(setup.free)} free parameters"
    )
    other_currents = [i for r in recs if r.role != "fit" for i in record_currents(r)]
    problem = FitProblem(setup, fit_recs, fit_masks, fit_sub, opts, threads, other_currents)
    problem.cache.progress = say
    starts = draw_starts(problem, setup, element, fit_recs, fit_masks, fit_sub, opts, say)
    best, summaries = screen_starts(problem, setup, starts, opts, say)
    say(f"continuing from start {best[3] + 1} ({best[2]})")
    theta, objective, kept, stats = _final_run(problem, setup, best, opts)
    status = str(stats["return_status"])
    converged = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    p_fit = setup.p_of(theta)
    say(f"Ipopt: {status} after {stats['iter_count']} iterations, objective {objective:.6f}")
    if checkpoint is not None:
        checkpoint(fit_checkpoint(study, element, p_fit, status, objective, stats, kept))
    se = _standard_errors(problem, setup, theta, fit_masks, say)
    fits, halving, ref_info = _evaluate(
        study, element, p_fit, recs, masks, substeps_all, setup, threads
    )
    fr = _frequency_response(element, p_fit, say)
    integrator = _integrator_info(element, recs, substeps_all, opts, setup, halving, problem, kept)
    result = IdentificationResult(
        **_identity(study, element, setup, p_fit, status, converged),
        standard_errors=se,
        records=tuple(fits),
        objective=objective,
        iterations=int(stats["iter_count"]),
        elapsed_s=time.perf_counter() - t_start,
        starts=tuple(summaries),
        integrator=integrator,
        reference=ref_info,
        frequency_response=fr,
        warmup=opts.warmup,
        spec={"study": study.to_json(), "versions": _versions()},
    )
    for line in [_summary_line(result)] + [f"{study.name}: {f}" for f in result.flag_lines()]:
        say(line)
    return result


def fit_checkpoint(
    study: RecordStudy,
    element: ControlElement,
    p_fit: np.ndarray,
    status: str,
    objective: float,
    stats: dict[str, Any],
    kept: str,
) -> dict[str, Any]:
    """What a fit keeps the moment Ipopt ends: its parameters, status and objective.

    Parameters
    ----------
    study
        The study fitted.
    element
        Its element (parameter names and units).
    p_fit
        The fitted parameter vector (SI), in the element's order.
    status
        Ipopt's return status.
    objective
        ½ Σ NRMSE² over the fit records.
    stats
        Ipopt's statistics (``iter_count``).
    kept
        Which point was kept (the final iterate, or the best screened start).

    Returns
    -------
    dict
        Plain data: ``study``, ``model``, ``status``, ``objective``, ``iterations``,
        ``kept``, ``parameters`` and ``units`` (SI), and ``stage`` (what was still to
        come when it was written).
    """
    names = [q.name for q in element.parameters]
    return {
        "study": study.name,
        "model": study.model,
        "status": status,
        "objective": float(objective),
        "iterations": int(stats["iter_count"]),
        "kept": kept,
        "parameters": {n: float(v) for n, v in zip(names, p_fit, strict=True)},
        "units": {q.name: q.unit for q in element.parameters},
        "stage": "Ipopt ended; standard errors, evaluation, figures and report followed",
    }


def _summary_line(result: IdentificationResult) -> str:
    """The fit's one-line summary: mean NRMSE by role, the reference's, the fit status."""
    text = (
        f"{result.study}: mean NRMSE fit {_fmt(result.mean_nrmse('fit'))}, validate "
        f"{_fmt(result.mean_nrmse('validate'))}"
    )
    if result.reference is not None:
        text += (
            f"; {result.reference.get('label', 'reference')} "
            f"{_fmt(result.reference_mean_nrmse('fit'))} / "
            f"{_fmt(result.reference_mean_nrmse('validate'))}"
        )
    return text + f"; {result.fit_status} ({result.elapsed_s:.1f} s)"


def _frequency_response(
    element: ControlElement, p_fit: np.ndarray, say: Callable[[str], None]
) -> FrequencyResponse | None:
    """The fitted element's input → force response, or None when it fails."""
    try:
        return frequency_response(element, p_fit)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        say(f"frequency response failed: {exc}")
        return None


def _identity(
    study: RecordStudy,
    element: ControlElement,
    setup: FitSetup,
    p_fit: np.ndarray,
    status: str,
    converged: bool,
) -> dict[str, Any]:
    """The result's study, model, status and parameter entries (with the bounds of the
    free parameters, SI, as the fit held them)."""
    names = setup.names
    return {
        "study": study.name,
        "study_path": str(study.path),
        "model": study.model,
        "model_options": element.options(),  # type: ignore[attr-defined]
        "status": status,
        "converged": converged,
        "parameters": dict(zip(names, map(float, p_fit), strict=True)),
        "units": {q.name: q.unit for q in element.parameters},
        "fixed": tuple(n for k, n in enumerate(names) if k not in setup.free),
        "bounds": {
            names[idx]: (float(setup.lower[k]), float(setup.upper[k]))
            for k, idx in enumerate(setup.free)
        },
    }


def _prepare(
    study: RecordStudy, recs: Sequence[MeasuredRecord], element: ControlElement
) -> tuple[FitSetup, list[np.ndarray], int, list[int], list[int]]:
    """Setup, evaluated samples, threads, indices of the fit records and sub-steps of
    every record; refuses fit records with no more samples than free parameters."""
    src = str(study.path)
    opts = study.options
    driven = any(_input_varies(r) for r in recs if r.role == "fit")
    setup = setup_fit(element, study.model, opts, src, driven)
    masks = [record_mask(r, opts.warmup, src) for r in recs]
    threads = opts.threads or os.cpu_count() or 1
    fit_idx = [k for k, r in enumerate(recs) if r.role == "fit"]
    n_fit = int(sum(np.count_nonzero(masks[k]) for k in fit_idx))
    if n_fit <= len(setup.free):
        # as many parameters as samples: any fit is exact and its standard errors are 0
        raise InputError(
            f"the fit records have {n_fit} evaluated samples (warm-up {opts.warmup:g} s left "
            f"out) for {len(setup.free)} free parameters; expected more samples than "
            "free parameters (longer records, a shorter warm-up, or fewer free parameters)",
            src,
        )
    substeps_all = [record_substeps(element, r, opts, setup.fixed_values) for r in recs]
    return setup, masks, threads, fit_idx, substeps_all


def _final_run(
    problem: FitProblem,
    setup: FitSetup,
    best: tuple[float, np.ndarray, str, int],
    opts: FitOptions,
) -> tuple[np.ndarray, float, str, dict[str, Any]]:
    """Ipopt to convergence from the best screened start; θ, objective, which point was
    kept, and Ipopt's statistics."""
    lbx = setup.lower / setup.scale
    ubx = setup.upper / setup.scale
    solver = problem.solver(opts.max_iter, opts.tol)
    sol = solver(x0=best[1], lbx=lbx, ubx=ubx, lbg=problem.lbg, ubg=problem.ubg)
    stats = solver.stats()
    theta = np.array(sol["x"]).ravel()
    objective = problem.objective(theta)
    kept = "final Ipopt iterate"
    if not objective <= best[0] and np.isfinite(best[0]):
        # Ipopt may end (e.g. at its iteration limit) worse than where it started: keep
        # the best point seen; the status still says how the final run ended
        theta, objective, kept = best[1], best[0], f"screened point of start {best[3] + 1}"
    return theta, objective, kept, stats


def _standard_errors(
    problem: FitProblem,
    setup: FitSetup,
    theta: np.ndarray,
    fit_masks: Sequence[np.ndarray],
    say: Callable[[str], None],
) -> dict[str, float | None]:
    """Standard errors (SI) from the Gauss–Newton covariance with one residual variance
    per record; None for fixed parameters (all None when r or J is not finite); infinite
    for a parameter the records do not determine (:func:`undetermined`)."""
    r, jac = problem.cache.residuals(theta)
    names = setup.names
    se: dict[str, float | None] = {n: None for n in names}
    if np.all(np.isfinite(r)) and np.all(np.isfinite(jac)):
        cov = gauss_newton_covariance(r, jac, [int(m.sum()) for m in fit_masks])
        se_theta = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        flat = undetermined(jac)
        se_theta[flat] = math.inf
        if np.any(flat):
            said = ", ".join(names[setup.free[k]] for k in np.nonzero(flat)[0])
            say(f"not determined by the fit records (no effect on their force): {said}")
        for k, idx in enumerate(setup.free):
            se[names[idx]] = float(se_theta[k] * setup.scale[k])
    else:
        say("no standard errors: the residuals or their Jacobian are not finite")
    return se


def undetermined(jacobian: np.ndarray, rtol: float = UNDETERMINED_RTOL) -> np.ndarray:
    """Which parameters the residuals do not determine: those with a share of a direction
    in which the Gauss–Newton Hessian JᵀJ is singular (an eigenvalue at most ``rtol``
    times the largest). Their covariance is infinite along it — the pseudo-inverse would
    report it as zero — so their standard error is infinite (e.g. a current law's slope
    fitted to records at 0 A only, or two parameters whose effects cancel).

    Parameters
    ----------
    jacobian
        ∂r/∂θ (m × p) at the optimum, θ the scaled free parameters.
    rtol
        Relative size of an eigenvalue of JᵀJ below which its direction carries no
        information.

    Returns
    -------
    numpy.ndarray
        Boolean mask over the p parameters.
    """
    w, vecs = np.linalg.eigh(jacobian.T @ jacobian)
    null = vecs[:, w <= rtol * max(float(w.max(initial=0.0)), 0.0)]
    return np.any(np.abs(null) > 1e-6, axis=1)


def _reference_forces(
    study: RecordStudy, recs: Sequence[MeasuredRecord], threads: int
) -> tuple[list[np.ndarray | None], list[np.ndarray | None], dict[str, Any] | None]:
    """The study's reference fit (None: no reference) along the records as given and on
    the model's own input."""
    opts = study.options
    ref = _reference_element(study)
    f_ref: list[np.ndarray | None] = [None] * len(recs)
    f_ref_same: list[np.ndarray | None] = [None] * len(recs)
    if ref is None:
        return f_ref, f_ref_same, None
    ref_el, ref_p, names = ref
    ref_sub = [record_substeps(ref_el, r, opts, ref_p) for r in recs]
    f_ref_same = list(simulate_force(ref_el, ref_p, recs, ref_sub, threads))
    as_given = [r if r.v_column is None else dataclasses.replace(r, v=r.v_column) for r in recs]
    if any(a.v is not r.v for a, r in zip(as_given, recs, strict=True)):
        ref_sub = [record_substeps(ref_el, r, opts, ref_p) for r in as_given]
        f_ref = list(simulate_force(ref_el, ref_p, as_given, ref_sub, threads))
    else:
        f_ref = f_ref_same
    ref_info = {
        "key": opts.reference,
        **names,
        "source": REFERENCES[str(opts.reference)],
        "model": ref_el.name,
        "parameters": dict(zip(ref_el.parameter_names, map(float, ref_p), strict=True)),
    }
    return f_ref, f_ref_same, ref_info


def _evaluate(
    study: RecordStudy,
    element: ControlElement,
    p_fit: np.ndarray,
    recs: Sequence[MeasuredRecord],
    masks: Sequence[np.ndarray],
    substeps_all: Sequence[int],
    setup: FitSetup,
    threads: int,
) -> tuple[list[RecordFit], float, dict[str, Any] | None]:
    """Evaluation on every record (and at doubled sub-steps), with the published
    reference by the same code: the record fits, the step-halving change, the reference."""
    fixed = setup.fixed
    f_model = simulate_force(element, p_fit, recs, substeps_all, threads, fixed)
    f_half = simulate_force(element, p_fit, recs, [2 * m for m in substeps_all], threads, fixed)
    f_ref, f_ref_same, ref_info = _reference_forces(study, recs, threads)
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
    return fits, halving, ref_info


def _integrator_info(
    element: ControlElement,
    recs: Sequence[MeasuredRecord],
    substeps_all: Sequence[int],
    opts: FitOptions,
    setup: FitSetup,
    halving: float,
    problem: FitProblem,
    kept: str,
) -> dict[str, Any]:
    """The result's ``integrator`` entry: scheme, sub-steps, κ bounds, step halving."""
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

    return {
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


def _fmt(v: float | None) -> str:
    return "–" if v is None else f"{v:.4f}"


def run_study(
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
    checkpoint: Callable[[dict[str, Any]], None] | None = None,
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
    checkpoint
        Called with the fitted parameters the moment Ipopt ends (:func:`fit_records`).
    """
    study = load_study(path, data_root)
    return fit_records(study, load_records(study), progress, checkpoint)
