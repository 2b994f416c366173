"""Starts of a record fit: the convex guess (by the element), the nominal values,
seeded random perturbations, and the screening that picks the start to continue
(docs/science.md §5)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from workbench.actuators.base import ControlElement
from workbench.identify.records.data import MeasuredRecord
from workbench.identify.records.problem import FitProblem, FitSetup
from workbench.identify.records.study import FitOptions


def convex_start(
    element: ControlElement,
    p0: np.ndarray,
    setup_free: Sequence[str],
    records: Sequence[MeasuredRecord],
    masks: Sequence[np.ndarray],
    substeps: Sequence[int],
    bounds: tuple[np.ndarray, np.ndarray],
) -> np.ndarray | None:
    """Convex initial guess by bounded least squares (cvxpy).

    * ``mr_tanh``: for each β of a log grid (10–3000 s/m, or the fixed β) the law is
      linear in c_0, c_1, k, f0, alpha_0, alpha_1: bounded least squares with
      ``c(i) ≥ 0`` and ``α(i) ≥ 0`` at both current limits; the best β is kept.
    * ``bouc_wen_modified``: with the hysteresis trajectory z (and y) simulated at
      ``p0``, ``F = P(i) z + Q(i) v + k1 x − k1 x0 + c1 κ0 (x − y)`` is linear in
      ``P = c1 α/(c0+c1)``, ``Q = c0 c1/(c0+c1)`` per current and k1, k1 x0 (the tiny κ0
      term is kept at p0). P, Q map back to α, c0, c1 with the ratio c1/c0 of p0, and
      each law's coefficients are fitted to the per-current values (log-linear for an
      exponential law; a law that would vanish at a record's current keeps p0's
      coefficients). β, A, n stay at p0. Not exact, a start.

    Parameters
    ----------
    element
        The element.
    p0
        Full parameter vector (SI) to start from.
    setup_free
        Names of the free parameters (others keep their p0 values).
    records, masks, substeps
        Fit records, their evaluated samples and their RK4 sub-steps.
    bounds
        Full-vector lower and upper bounds (SI).

    Returns
    -------
    numpy.ndarray or None
        Full parameter vector, or None when the guess cannot be formed.
    """
    lo, hi = bounds
    p = np.array(p0, dtype=float)
    free = set(setup_free)
    weights = []
    for rec, mask in zip(records, masks, strict=True):
        f = rec.force[mask]
        weights.append(1.0 / np.linalg.norm(f - f.mean()))
    return element.convex_start(p, free, records, masks, substeps, weights, lo, hi)


def draw_starts(
    problem: FitProblem,
    setup: FitSetup,
    element: ControlElement,
    fit_recs: Sequence[MeasuredRecord],
    fit_masks: Sequence[np.ndarray],
    fit_sub: Sequence[int],
    options: FitOptions,
    say: Callable[[str], None],
) -> list[tuple[str, np.ndarray]]:
    """The starts of a fit: the convex guess (when the element forms one and the input
    is constant along every fit record), the nominal values, then seeded log-normal
    perturbations of the better of the two, redrawn when they break a constraint.

    Parameters
    ----------
    problem
        The fit's NLP (objective and constraints of a start).
    setup
        Its parameter bookkeeping.
    element
        The element.
    fit_recs, fit_masks, fit_sub
        Fit records, their evaluated samples and RK4 sub-steps.
    options
        Fit options (``starts``, ``seed``, ``start_spread``).
    say
        Progress messages.

    Returns
    -------
    list of (str, numpy.ndarray)
        Origin and full parameter vector (SI) of each start, at most ``starts`` of them.
    """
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
    return _random_starts(problem, setup, starts, options, say)


def _random_starts(
    problem: FitProblem,
    setup: FitSetup,
    starts: list[tuple[str, np.ndarray]],
    opts: FitOptions,
    say: Callable[[str], None],
) -> list[tuple[str, np.ndarray]]:
    """Drop the base starts whose objective is not finite, then add seeded random ones."""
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
    return starts[: max(opts.starts, 1)]


def screen_starts(
    problem: FitProblem,
    setup: FitSetup,
    starts: Sequence[tuple[str, np.ndarray]],
    options: FitOptions,
    say: Callable[[str], None],
) -> tuple[tuple[float, np.ndarray, str, int], list[dict[str, Any]]]:
    """Run ``screen_iter`` Ipopt iterations from each start (when there is more than
    one) and pick the best to continue.

    Parameters
    ----------
    problem
        The fit's NLP.
    setup
        Its parameter bookkeeping (scaling, bounds).
    starts
        Origin and full parameter vector (SI) of each start.
    options
        Fit options (``screen_iter``, ``tol``).
    say
        Progress messages.

    Returns
    -------
    best : (float, numpy.ndarray, str, int)
        Objective, scaled parameters θ, origin and index of the best start.
    summaries : list of dict
        Per start: origin, initial and screened objective, Ipopt status.
    """
    screen = options.screen_iter if len(starts) > 1 else 0
    summaries: list[dict[str, Any]] = []
    best: tuple[float, np.ndarray, str, int] | None = None
    lbx = setup.lower / setup.scale
    ubx = setup.upper / setup.scale
    if screen > 0:
        solver = problem.solver(screen, options.tol)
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
    return best, summaries
