"""Benchmark: fitting the modified Bouc–Wen MR damper model to the 20 UTFSM records.

Three ways of doing the same fit (same records, same model, same free parameters, same
start, same bounds, same objective ½ Σ NRMSE²):

1. the workbench: :func:`workbench.identify.records.fit_records` (simulation as CasADi
   ``mapaccum`` in parallel chains, exact forward derivatives, Ipopt with a
   Gauss–Newton Hessian);
2. what a user would otherwise write: ``scipy.optimize.least_squares`` with a
   finite-difference Jacobian over a ``scipy.integrate.solve_ivp`` simulation (LSODA,
   the records' stroke and velocity interpolated linearly) of the same equations,
   written here in NumPy; it is capped in wall time (``--cap``) because one objective
   takes many seconds, and the output says so;
3. for reference, ``least_squares`` with finite differences over the workbench's own
   simulation (CasADi residual function, no derivatives).

Run from the repository root::

    .venv/bin/python benchmarks/bench_identify.py [--case utfsm|voltage|all]
        [--data-root DIR] [--cap 600]

The study's model options are used for all three (the NumPy model implements the
published law forms, with γ = β or a separate exponential γ(i)).

``--case voltage`` is a lab's other kind of test: 25 s at 3 kHz of a random stroke (cm)
with the command voltage switched among 0, 0.5 and 1 V, the damper Spencer et al.'s
voltage-driven form (the laws in the command filtered with a 12 ms time constant),
generated here by ``solve_ivp`` at tight tolerances with 1 % load-cell noise, written as a
CSV lab file with its study. The workbench's whole ``identify`` (its 4 default starts,
everything from reading the file to the report) is timed against [2] on the fit part
(the first 20 s), from the workbench's nominal start.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from workbench.identify import identify_study
from workbench.identify.records import (
    FitProblem,
    convex_start,
    fit_records,
    load_records,
    load_study,
    make_element,
    nrmse,
    record_mask,
    record_substeps,
    setup_fit,
    simulate_force,
)

REPO = Path(__file__).resolve().parents[1]


class _TimeUp(Exception):
    pass


def _capped_fit(
    residual, theta0: np.ndarray, bounds: tuple, args: argparse.Namespace, evals: dict
) -> tuple[np.ndarray, str, bool]:
    """``least_squares`` with a finite-difference Jacobian until it stops or ``residual``
    raises :class:`_TimeUp` at the cap: the point, its status and whether it was capped
    (then the best point the residual saw, ``evals["best"]``)."""
    try:
        sp = least_squares(
            residual,
            theta0,
            bounds=bounds,
            jac="2-point",
            diff_step=args.diff_step,
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-8,
        )
        return sp.x, f"status {sp.status}", False
    except _TimeUp:
        return evals["best"][1], f"CAPPED at {args.cap:.0f} s (best point so far)", True


def _numpy_model(names: list[str], separate_gamma: bool):
    """Spencer et al. (1997) as in docs/science.md §5, published law forms, NumPy."""
    ix = {n: k for k, n in enumerate(names)}

    def laws(p: np.ndarray, i: float) -> tuple[float, ...]:
        alpha = p[ix["alpha_0"]] + p[ix["alpha_1"]] * i + p[ix["alpha_2"]] * i**2
        beta = p[ix["beta_0"]] * math.exp(p[ix["beta_1"]] * i)
        gamma = p[ix["gamma_0"]] * math.exp(p[ix["gamma_1"]] * i) if separate_gamma else beta
        c0 = p[ix["c0_0"]] + p[ix["c0_1"]] * i
        c1 = p[ix["c1_0"]] + p[ix["c1_1"]] * i
        return alpha, beta, gamma, c0, c1

    def simulate(p: np.ndarray, rec) -> np.ndarray:
        alpha, beta, gamma, c0, c1 = laws(p, rec.current)
        k0, big_a = p[ix["k0"]], p[ix["A"]]
        t, xs, vs = rec.t, rec.x, rec.v

        def rhs(tt: float, s: np.ndarray) -> list[float]:
            x = np.interp(tt, t, xs)
            v = np.interp(tt, t, vs)
            yd = (alpha * s[1] + k0 * (x - s[0]) + c0 * v) / (c0 + c1)
            vr = v - yd
            zd = -gamma * abs(vr) * s[1] * abs(s[1]) - beta * vr * s[1] ** 2 + big_a * vr
            return [yd, zd]

        sol = solve_ivp(
            rhs, (t[0], t[-1]), [xs[0], 0.0], method="LSODA", t_eval=t, rtol=1e-6, atol=[1e-9, 1e-9]
        )
        if not sol.success or sol.y.shape[1] != t.size:
            return np.full(t.size, np.nan)
        y, z = sol.y
        yd = (alpha * z + k0 * (xs - y) + c0 * vs) / (c0 + c1)
        return c1 * yd + p[ix["k1"]] * (xs - p[ix["x0"]])

    return simulate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument(
        "--case",
        choices=("utfsm", "voltage", "all"),
        default="all",
        help="the 20 UTFSM records, the generated voltage-driven random-stroke test, or both",
    )
    ap.add_argument("--study", default=str(REPO / "identification" / "utfsm_mr_damper.toml"))
    ap.add_argument("--data-root", default=None, help="folder of the UTFSM records")
    ap.add_argument(
        "--cap",
        type=float,
        default=600.0,
        help="wall-time cap (s) of the scipy + solve_ivp baseline",
    )
    ap.add_argument(
        "--diff-step",
        type=float,
        default=1e-4,
        help="relative finite-difference step of the solve_ivp baseline; scipy's "
        "default (~1.5e-8) is below the ODE tolerance and stalls",
    )
    ap.add_argument("--skip-baseline", action="store_true")
    args = ap.parse_args(argv)
    if args.case in ("utfsm", "all"):
        _utfsm_case(args)
    if args.case in ("voltage", "all"):
        _voltage_case(args)
    return 0


def _utfsm_case(args: argparse.Namespace) -> None:
    """The 20 UTFSM records: the workbench against [2] and [3] (module docstring)."""
    study = load_study(args.study, args.data_root)
    records = load_records(study)
    opts = study.options
    print(
        f"study {study.name}: {len(records)} records, model {study.model} "
        f"{opts.model_options}, velocity {study.velocity}, starts {opts.starts}"
    )

    # 1. the workbench: one start (the same start as the baselines), then the study's
    # own multistart
    single = dataclasses.replace(study, options=dataclasses.replace(opts, starts=1))
    t0 = time.perf_counter()
    result = fit_records(single, records, progress=lambda m: None)
    t_wb = time.perf_counter() - t0
    nr_wb = result.mean_nrmse()
    print(
        f"[1] workbench (Ipopt, Gauss-Newton, exact derivatives), 1 start: {t_wb:.1f} s "
        f"(all included: build, fit, evaluation, reference, step halving, figures data), "
        f"mean NRMSE {nr_wb:.4f}, {result.status}, {result.iterations} iterations "
        f"(published fit {result.reference_mean_nrmse():.4f})"
    )
    if opts.starts > 1:
        t0 = time.perf_counter()
        multi = fit_records(study, records, progress=lambda m: None)
        t_multi = time.perf_counter() - t0
        print(
            f"    workbench, the study's {opts.starts} starts: {t_multi:.1f} s, mean NRMSE "
            f"{multi.mean_nrmse():.4f}, {multi.status}"
        )

    # shared problem definition for the baselines: same free parameters, start, bounds
    element = make_element(study.model, opts.model_options)
    setup = setup_fit(element, study.model, opts, str(study.path))
    masks = [record_mask(r, opts.warmup) for r in records]
    norms = [
        np.linalg.norm(r.force[m] - r.force[m].mean()) for r, m in zip(records, masks, strict=True)
    ]
    lb, ub = setup.lower / setup.scale, setup.upper / setup.scale
    sub = [record_substeps(element, r, opts, setup.fixed_values) for r in records]
    full_lo, full_hi = setup.fixed_values.copy(), setup.fixed_values.copy()
    full_lo[setup.free], full_hi[setup.free] = setup.lower, setup.upper
    guess = convex_start(
        element,
        setup.fixed_values,
        [setup.names[k] for k in setup.free],
        list(records),
        masks,
        sub,
        (full_lo, full_hi),
    )
    start = setup.fixed_values if guess is None else guess
    theta0 = np.clip(setup.theta_of(start), lb, ub)  # the workbench's first start

    def mean_nrmse(forces: list[np.ndarray]) -> float:
        return float(
            np.mean(
                [nrmse(f[m], r.force[m]) for f, r, m in zip(forces, records, masks, strict=True)]
            )
        )

    # 3. finite differences over the workbench's own simulation (residual function only)
    problem = FitProblem(setup, list(records), masks, sub, opts, 2)
    t0 = time.perf_counter()
    fd = least_squares(
        lambda th: np.array(problem.residual(th)).ravel(),
        theta0,
        bounds=(lb, ub),
        jac="2-point",
        x_scale=1.0,
        xtol=1e-10,
        ftol=1e-10,
        gtol=1e-8,
        max_nfev=200,
    )
    t_fd = time.perf_counter() - t0
    r = np.array(problem.residual(fd.x)).ravel()
    sizes = [int(m.sum()) for m in masks]
    nr_fd = float(np.mean([np.linalg.norm(b) for b in np.split(r, np.cumsum(sizes)[:-1])]))
    # least_squares knows only bounds: check the constraints Ipopt holds (laws admissible,
    # hysteresis stiffness within what the sub-steps resolve) and the step halving
    g = np.array(problem.constraint(fd.x)).ravel()
    violation = float(np.max(np.concatenate([problem.lbg - g, g - problem.ubg, [0.0]])))
    p_fd = setup.p_of(fd.x)
    f1 = simulate_force(element, p_fd, records, sub, 2, setup.fixed)
    f2 = simulate_force(element, p_fd, records, [2 * m for m in sub], 2, setup.fixed)
    halving = max(
        abs(nrmse(a[m], rec.force[m]) - nrmse(b[m], rec.force[m]))
        for a, b, rec, m in zip(f1, f2, records, masks, strict=True)
    )
    print(
        f"[3] scipy least_squares, finite differences over the workbench simulation: "
        f"{t_fd:.1f} s ({fd.nfev} residual evaluations + finite differences), "
        f"mean NRMSE {nr_fd:.4f}, objective {0.5 * float(r @ r):.6f} (workbench "
        f"{result.objective:.6f}), status {fd.status}; largest constraint violation "
        f"{violation:.3g}, step halving changes NRMSE by {halving:.2g}"
    )

    if args.skip_baseline:
        return
    # 2. scipy least_squares with FD Jacobian over solve_ivp
    simulate = _numpy_model(list(setup.names), bool(opts.model_options.get("separate_gamma")))
    evals = {"n": 0, "best": (np.inf, theta0)}
    t_start = time.perf_counter()

    def residual(th: np.ndarray) -> np.ndarray:
        if time.perf_counter() - t_start > args.cap:
            raise _TimeUp
        p = setup.p_of(th)
        parts = [
            (simulate(p, rec)[m] - rec.force[m]) / nv
            for rec, m, nv in zip(records, masks, norms, strict=True)
        ]
        res = np.concatenate(parts)
        evals["n"] += 1
        cost = 0.5 * float(res @ res)
        if np.isfinite(cost) and cost < evals["best"][0]:
            evals["best"] = (cost, th.copy())
        return res

    t1 = time.perf_counter()
    first = residual(theta0)
    t_one = time.perf_counter() - t1
    print(
        f"    (one solve_ivp objective over the {len(records)} records: {t_one:.1f} s; "
        f"objective at the start {0.5 * float(first @ first):.5f})"
    )
    th_sp, status, capped = _capped_fit(residual, theta0, (lb, ub), args, evals)
    t_sp = time.perf_counter() - t_start
    forces = [simulate(setup.p_of(th_sp), rec) for rec in records]
    nr_sp = mean_nrmse(forces)
    print(
        f"[2] scipy least_squares + solve_ivp (LSODA), finite-difference Jacobian "
        f"(relative step {args.diff_step:g}): "
        f"{t_sp:.1f} s, {evals['n']} objective evaluations, mean NRMSE {nr_sp:.4f}, {status}"
    )
    print(
        f"speed-up of the workbench over [2]: {'at least ' if capped else ''}"
        f"{t_sp / t_wb:.1f}x (NRMSE {nr_wb:.4f} vs {nr_sp:.4f}); over [3]: "
        f"{t_fd / t_wb:.1f}x (NRMSE {nr_wb:.4f} vs {nr_fd:.4f})"
    )


# -- the voltage-driven random-stroke record (issue: a 25 s, 3 kHz lab test) ---------------
#: The generated test: seconds, sampling rate (Hz), stroke rms (m), the command's levels (V),
#: mean dwell (s) and shortest dwell (s) of each level, coil-filter time constant (s), and
#: load-cell noise as a fraction of the force's range.
VOLTAGE_TEST = {
    "seconds": 25.0,
    "fs": 3000.0,
    "stroke_rms": 8e-3,
    "levels": (0.0, 0.5, 1.0),
    "dwell": (0.25, 0.05),
    "tau": 0.012,
    "noise": 0.01,
}


def _voltage_laws(p: dict[str, float], u: float) -> tuple[float, float, float, float]:
    """α, β (= γ), c0, c1 at the filtered voltage u (the study's default law forms)."""
    alpha = p["alpha_0"] + p["alpha_1"] * u + p["alpha_2"] * u**2
    beta = p["beta_0"] * math.exp(p["beta_1"] * u)
    return alpha, beta, p["c0_0"] + p["c0_1"] * u, p["c1_0"] + p["c1_1"] * u


def _voltage_force(
    p: dict[str, float], t: np.ndarray, x: np.ndarray, v: np.ndarray, cmd: np.ndarray, rtol: float
) -> np.ndarray:
    """Spencer et al.'s voltage-driven modified Bouc–Wen (docs/science.md §5) in NumPy:
    states y, z and the filtered voltage, from y(0) = x(0), z(0) = 0 and the filter at
    rest on cmd(0); the command held over each sample; solve_ivp (LSODA) piece by piece
    between the command's switches, stroke and velocity interpolated linearly; n = 2,
    γ = β. NaN when the integration fails."""

    def rhs(tt: float, s: np.ndarray, level: float) -> list[float]:
        xx, vv = np.interp(tt, t, x), np.interp(tt, t, v)
        alpha, beta, c0, c1 = _voltage_laws(p, s[2])
        yd = (alpha * s[1] + p["k0"] * (xx - s[0]) + c0 * vv) / (c0 + c1)
        vr = vv - yd
        az = abs(s[1])
        zd = -beta * abs(vr) * s[1] * az - beta * vr * az**2 + p["A"] * vr
        return [yd, zd, (level - s[2]) / p["tau_coil"]]

    states = np.empty((t.size, 3))
    states[0] = state = np.array([x[0], 0.0, cmd[0]])
    edges = np.concatenate([[0], np.nonzero(np.diff(cmd))[0] + 1, [t.size - 1]])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        sol = solve_ivp(
            rhs,
            (t[a], t[b]),
            state,
            "LSODA",
            t_eval=t[a : b + 1],
            args=(cmd[a],),
            rtol=rtol,
            atol=[1e-10, 1e-10, 1e-9],
        )
        if not sol.success or sol.y.shape[1] != b - a + 1:
            return np.full(t.size, np.nan)
        states[a : b + 1] = sol.y.T
        state = sol.y[:, -1]
    alpha, _, c0, c1 = np.vectorize(lambda u: _voltage_laws(p, u))(states[:, 2])
    yd = (alpha * states[:, 1] + p["k0"] * (x - states[:, 0]) + c0 * v) / (c0 + c1)
    return c1 * yd + p["k1"] * (x - p["x0"])


def _voltage_test(folder: Path) -> tuple[Path, dict[str, float], float]:
    """Write the generated voltage-driven test (CSV: time s, stroke cm, force N, command
    mV) and its study (the lab-file route) into ``folder``; the true parameters and the
    seconds the generation took."""
    spec = VOLTAGE_TEST
    rng = np.random.default_rng(3)
    t = np.arange(int(spec["seconds"] * spec["fs"])) / spec["fs"]
    f = np.linspace(0.3, 6.0, 40)  # a random stroke: 40 sines, amplitude ∝ f^-1/2
    ph = rng.uniform(0.0, 2 * np.pi, f.size)
    amp = 1.0 / np.sqrt(f)
    x = (amp[:, None] * np.sin(2 * np.pi * f[:, None] * t + ph[:, None])).sum(axis=0)
    scale = spec["stroke_rms"] / np.std(x)
    x *= scale
    arg = 2 * np.pi * f[:, None] * t + ph[:, None]
    v = scale * (amp[:, None] * 2 * np.pi * f[:, None] * np.cos(arg)).sum(axis=0)
    cmd = np.zeros(t.size)
    k, level = 0, 0.0
    while k < t.size:  # the command switched among its levels at random dwell times
        dwell = int(spec["fs"] * max(spec["dwell"][1], rng.exponential(spec["dwell"][0])))
        cmd[k : k + dwell] = level
        k += dwell
        level = float(rng.choice(spec["levels"]))
    element = make_element("bouc_wen_modified", {"input": "voltage"})
    truth = dict(zip(element.parameter_names, map(float, element.parameter_vector()), strict=True))
    truth.update(k0=0.0, tau_coil=spec["tau"])
    t0 = time.perf_counter()
    clean = _voltage_force(truth, t, x, v, cmd, 1e-9)
    generated = time.perf_counter() - t0
    noisy = clean + spec["noise"] * np.ptp(clean) * np.random.default_rng(4).standard_normal(t.size)
    np.savetxt(
        folder / "random_stroke.csv",
        np.column_stack([t, 100 * x, noisy, 1000 * cmd]),
        delimiter=",",
        header="time_s,stroke_cm,force_N,command_mV",
        comments="",
        fmt="%.9g",
    )
    split = 0.8 * spec["seconds"]
    study = folder / "random_stroke.toml"
    study.write_text(
        f"""model = "bouc_wen_modified"
data_root = "."
velocity = "derived"
warmup = 0.1
[model_options]
input = "voltage"
[signals]
delimiter = ","
header = true
columns = {{ time_s = "t", stroke_cm = "x", force_N = "F", command_mV = "u" }}
units = {{ t = "s", x = "cm", F = "N", u = "mV" }}
velocity_filter = {{ method = "central" }}
split = {{ time_s = {split!r} }}
[[records]]
file = "random_stroke.csv"
"""
    )
    return study, truth, generated


def _voltage_case(args: argparse.Namespace) -> None:
    """The generated voltage-driven test: the workbench's whole identify (its default
    starts) against least_squares with finite differences over solve_ivp."""
    spec = VOLTAGE_TEST
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path, truth, generated = _voltage_test(folder)
        print(
            f"voltage-driven test: {spec['seconds']:g} s at {spec['fs']:g} Hz, random stroke "
            f"{1e3 * spec['stroke_rms']:g} mm rms, command switched among {spec['levels']} V, "
            f"coil filter {1e3 * spec['tau']:g} ms; generated by solve_ivp in {generated:.1f} s"
        )
        t0 = time.perf_counter()
        result = identify_study(path, out=folder / "out", progress=lambda m: None)
        t_wb = time.perf_counter() - t0
        by_role = {r.role: r.nrmse for r in result.records}
        study = load_study(path)
        opts = study.options
        print(
            f"[1] workbench identify (Ipopt, Gauss-Newton, exact derivatives), "
            f"{opts.starts} starts: {t_wb:.1f} s (all included: reading, build, starts, "
            f"fit, standard errors, evaluation, figures, report), NRMSE fit "
            f"{by_role['fit']:.4f} / validate {by_role['validate']:.4f}, {result.status}, "
            f"{result.iterations} iterations; tau_coil {1e3 * result.parameters['tau_coil']:.2f}"
            f" ms (true {1e3 * spec['tau']:g})"
        )
        records = load_records(study)
    if args.skip_baseline:
        return
    fit = next(r for r in records if r.role == "fit")
    element = make_element(study.model, opts.model_options)
    setup = setup_fit(element, study.model, opts, str(study.path), driven=True)
    mask = record_mask(fit, opts.warmup)
    norm = np.linalg.norm(fit.force[mask] - fit.force[mask].mean())
    lb, ub = setup.lower / setup.scale, setup.upper / setup.scale
    theta0 = np.clip(setup.theta_of(setup.fixed_values), lb, ub)  # the nominal start
    names = list(setup.names)
    evals = {"n": 0, "best": (np.inf, theta0)}
    t_start = time.perf_counter()

    def residual(th: np.ndarray) -> np.ndarray:
        if time.perf_counter() - t_start > args.cap:
            raise _TimeUp
        p = dict(zip(names, setup.p_of(th), strict=True))
        res = (_voltage_force(p, fit.t, fit.x, fit.v, fit.u, 1e-6)[mask] - fit.force[mask]) / norm
        evals["n"] += 1
        cost = 0.5 * float(res @ res)
        if np.isfinite(cost) and cost < evals["best"][0]:
            evals["best"] = (cost, th.copy())
        return np.nan_to_num(res, nan=1e3)

    t1 = time.perf_counter()
    first = residual(theta0)
    print(
        f"    (one solve_ivp objective over the fit part: {time.perf_counter() - t1:.1f} s; "
        f"objective at the start {0.5 * float(first @ first):.5f})"
    )
    th_sp, status, capped = _capped_fit(residual, theta0, (lb, ub), args, evals)
    t_sp = time.perf_counter() - t_start
    p_sp = dict(zip(names, setup.p_of(th_sp), strict=True))
    nr_sp = nrmse(_voltage_force(p_sp, fit.t, fit.x, fit.v, fit.u, 1e-6)[mask], fit.force[mask])
    print(
        f"[2] scipy least_squares + solve_ivp (LSODA), finite-difference Jacobian (relative "
        f"step {args.diff_step:g}): {t_sp:.1f} s, {evals['n']} objective evaluations, NRMSE "
        f"fit {nr_sp:.4f}, {status}"
    )
    print(
        f"speed-up of the workbench over [2]: {'at least ' if capped else ''}{t_sp / t_wb:.1f}x"
        f" (NRMSE fit {by_role['fit']:.4f} vs {nr_sp:.4f})"
    )


if __name__ == "__main__":
    sys.exit(main())
