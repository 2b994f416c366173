"""Tests of record-based identification with a time-varying input (issue 7, part 1):
records that carry their command input as a signal drive the element through its
driver dynamics (the modified Bouc–Wen damper's first-order coil lag), whose time
constant is fitted with the rest.

The synthetic records come from an independent implementation of docs/science.md §5 (the
modified Bouc–Wen equations typed again below in NumPy, integrated by SciPy's LSODA at
tight tolerances, piece by piece between the input's switching instants), not from the
simulator under test.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.actuators.mr_damper import AlgebraicDamper, BoucWenDamper
from workbench.identify.model_choice import information_criteria
from workbench.identify.records import (
    FitOptions,
    MeasuredRecord,
    RecordSpec,
    RecordStudy,
    fit_records,
    nrmse,
    record_substeps,
    simulate_force,
)

FS = 1000.0  # sampling rate (Hz)
TAU = 0.015  # true coil lag (s)
NOISE = 5.0  # load-cell noise (N, standard deviation)


def _stroke(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A measured-like stroke: two sines of a few Hz and mm (m, m/s)."""
    a1, f1, a2, f2, ph = 4e-3, 2.0, 1.5e-3, 5.3, 0.7
    x = a1 * np.sin(2 * np.pi * f1 * t) + a2 * np.sin(2 * np.pi * f2 * t + ph)
    v = (
        2
        * np.pi
        * (a1 * f1 * np.cos(2 * np.pi * f1 * t) + a2 * f2 * np.cos(2 * np.pi * f2 * t + ph))
    )
    return x, v


def _on_off(n: int, seed: int) -> np.ndarray:
    """A random on/off current (0 / 1 A) switching at random sample instants, dwell
    times exponential with mean 0.12 s and at least 0.03 s."""
    rng = np.random.default_rng(seed)
    u = np.zeros(n)
    k, level = 0, float(rng.integers(0, 2))
    while k < n:
        dwell = int(FS * max(0.03, rng.exponential(0.12)))
        u[k : k + dwell] = level
        k += dwell
        level = 1.0 - level
    return u


def _reference_force(p: dict[str, float], t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Modified Bouc–Wen with coil lag (docs/science.md §5), independent of the workbench.

    States y, z, i_eff from y(0) = x(0), z(0) = 0, i_eff(0) = u(0); the current held at
    u_k over [t_k, t_k+1); F = c1 ẏ + k1 (x − x0). γ = β, published law forms.
    """

    def laws(i: float) -> tuple[float, float, float, float]:
        alpha = p["alpha_0"] + p["alpha_1"] * i + p["alpha_2"] * i**2
        beta = p["beta_0"] * np.exp(p["beta_1"] * i)
        c0 = p["c0_0"] + p["c0_1"] * i
        c1 = p["c1_0"] + p["c1_1"] * i
        return alpha, beta, c0, c1

    def ydot(s: np.ndarray, x: float, v: float) -> tuple[float, float]:
        alpha, _, c0, c1 = laws(s[2])
        return (alpha * s[1] + p["k0"] * (x - s[0]) + c0 * v) / (c0 + c1), c1

    def rhs(tk: float, s: np.ndarray, level: float) -> list[float]:
        x, v = _stroke(np.array([tk]))
        x, v = float(x[0]), float(v[0])
        _, beta, _, _ = laws(s[2])
        yd, _ = ydot(s, x, v)
        vr = v - yd
        az = abs(s[1])
        zd = -beta * abs(vr) * s[1] * az - beta * vr * az**2 + p["A"] * vr  # n = 2, γ = β
        return [yd, zd, (level - s[2]) / p["tau_coil"]]

    x, v = _stroke(t)
    state = np.array([x[0], 0.0, u[0]])
    states = np.empty((t.size, 3))
    states[0] = state
    edges = np.concatenate([[0], np.nonzero(np.diff(u))[0] + 1, [t.size - 1]])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        sol = solve_ivp(
            rhs,
            (t[a], t[b]),
            state,
            method="LSODA",
            t_eval=t[a : b + 1],
            args=(u[a],),
            rtol=1e-9,
            atol=[1e-12, 1e-12, 1e-10],
        )
        assert sol.success
        states[a : b + 1] = sol.y.T
        state = sol.y[:, -1]
    force = np.empty(t.size)
    for k in range(t.size):
        yd, c1 = ydot(states[k], x[k], v[k])
        force[k] = c1 * yd + p["k1"] * (x[k] - p["x0"])
    return force


def _study(records: list[MeasuredRecord], options: FitOptions) -> RecordStudy:
    return RecordStudy(
        path=Path("synthetic_input.toml"),
        name="synthetic_input",
        model="bouc_wen_modified",
        data_root=Path("."),
        columns=("t", "x", "v", "F"),
        units={"t": "s", "x": "m", "v": "m/s", "F": "N"},
        records=tuple(RecordSpec(r.file, r.current, r.role) for r in records),
        options=options,
    )


@pytest.fixture(scope="module")
def lagged_records():
    """3 s along the stroke at a random on/off current: the first 2 s to fit, the last
    1 s to validate, each as its own record."""
    el = BoucWenDamper(coil_lag=True)
    truth = dict(zip(el.parameter_names, el.parameter_vector(), strict=True))
    truth["k0"] = 0.0  # as the fits hold it
    truth["tau_coil"] = TAU
    t = np.arange(int(3 * FS)) / FS
    u = _on_off(t.size, seed=7)
    clean = _reference_force(truth, t, u)
    noisy = clean + NOISE * np.random.default_rng(8).standard_normal(t.size)
    x, v = _stroke(t)
    split = int(2 * FS)
    recs, floors = [], {}
    for role, sl in (("fit", slice(0, split)), ("validate", slice(split, None))):
        name = f"{role}.txt"
        recs.append(
            MeasuredRecord(
                name,
                role,
                0.5,
                Path(name),
                t[sl] - t[sl][0],
                x[sl],
                v[sl],
                noisy[sl],
                u=u[sl],
            )
        )
        floors[role] = (clean[sl], noisy[sl])
    return el, truth, recs, floors


def test_constant_signal_gives_the_constant_current_force(lagged_records):
    # a record whose input signal is constant: the driven path (element dynamics with a
    # steady coil lag) gives the force of the established constant-current path
    el, truth, recs, _ = lagged_records
    plain = BoucWenDamper()
    p_plain = plain.parameter_vector({k: v for k, v in truth.items() if k != "tau_coil"})
    rec = recs[0]
    const = MeasuredRecord(rec.file, "fit", 0.5, rec.path, rec.t, rec.x, rec.v, rec.force)
    signal = MeasuredRecord(
        rec.file, "fit", 0.5, rec.path, rec.t, rec.x, rec.v, rec.force, u=np.full(rec.t.size, 0.5)
    )
    m = record_substeps(plain, const)
    f_const = simulate_force(plain, p_plain, [const], [m])[0]
    f_signal = simulate_force(el, el.parameter_vector(truth), [signal], [m])[0]
    assert np.max(np.abs(f_signal - f_const)) < 1e-6 * np.max(np.abs(f_const))


def test_simulation_matches_the_independent_integration(lagged_records):
    # the driven simulation (RK4 sub-steps, input held per sample) against LSODA on the
    # same equations, both from y = x, z = 0, i_eff = u_0 at the first sample. What is
    # left (max 0.31 N, rms 0.07 N, the same with 2x and 4x the sub-steps) comes from
    # the stroke and velocity interpolated linearly between samples, as in every fit
    # of sampled records: far below the noise
    el, truth, recs, floors = lagged_records
    p = el.parameter_vector(truth)
    rec = recs[0]
    force = simulate_force(el, p, [rec], [record_substeps(el, rec)])[0]
    err = force - floors["fit"][0]
    assert np.max(np.abs(err)) < 0.1 * NOISE
    assert np.sqrt(np.mean(err**2)) < 0.02 * NOISE


def test_algebraic_law_sees_the_input_of_each_sample():
    # no state: the force at sample k is the law at u_k exactly (independent NumPy law)
    el = AlgebraicDamper()
    p = el.parameter_vector()
    par = dict(zip(el.parameter_names, p, strict=True))
    t = np.arange(400) / FS
    x, v = _stroke(t)
    u = _on_off(t.size, seed=3)
    rec = MeasuredRecord("a", "fit", 0.0, Path("a"), t, x, v, np.ones(t.size), u=u)
    f = simulate_force(el, p, [rec], [0])[0]
    c = par["c_0"] + par["c_1"] * u
    alpha = par["alpha_0"] + par["alpha_1"] * u
    law = c * v + par["k"] * x + par["f0"] + alpha * np.tanh(par["beta"] * v + par["delta"] * x)
    assert f == pytest.approx(law, rel=1e-12, abs=1e-9)


def test_coil_lag_and_laws_recovered_from_an_on_off_input(lagged_records):
    el, truth, recs, floors = lagged_records
    free = ("tau_coil", "alpha_0", "alpha_1", "c1_0")
    fixed = {n: v for n, v in truth.items() if n not in free}
    start = {
        "tau_coil": 0.006,
        "alpha_0": 0.8 * truth["alpha_0"],
        "alpha_1": 1.25 * truth["alpha_1"],
        "c1_0": 1.3 * truth["c1_0"],
    }
    options = FitOptions(
        starts=1,
        warmup=0.1,  # each record restarts at z = 0, i_eff = u_0: its first 0.1 s is left out
        fixed=fixed,
        start=start,
        bounds={"tau_coil": (1e-3, 0.1)},
        model_options={"coil_lag": True},
        reference=False,
        threads=2,
    )
    result = fit_records(_study(recs, options), recs, progress=lambda m: None)
    assert result.converged, result.status
    assert set(result.fixed) == set(fixed)
    for name in free:
        se = result.standard_errors[name]
        assert se is not None and 0 < se < 0.05 * abs(truth[name]), (name, se)
        assert abs(result.parameters[name] - truth[name]) < 3 * se, (
            name,
            result.parameters[name],
            truth[name],
            se,
        )
    # the lag is resolved: τ within a few per cent
    assert result.parameters["tau_coil"] == pytest.approx(TAU, rel=0.05)
    # on the part it was not fitted on, the error is the noise's
    by_role = {r.role: r for r in result.records}
    for role, rec in by_role.items():
        clean, noisy = floors[role]
        mask = rec.t >= 0.1 - 1e-12
        floor = nrmse(clean[mask], noisy[mask])
        assert rec.nrmse == pytest.approx(floor, rel=0.01), (role, rec.nrmse, floor)
    js = result.to_json()
    assert js["records"][1]["input"] == "signal"
    assert js["records"][1]["input_range"] == [0.0, 1.0]
    assert "zero-order hold" in js["integrator"]["scheme"]
    assert js["integrator"]["step_halving_max_change"] < 1e-5


def test_without_the_lag_the_information_criteria_refuse_the_model(lagged_records):
    # the same records fitted by the damper without a coil lag (the current acts at
    # once): its residual stays far above the noise, and BIC, despite one parameter
    # fewer, prefers the lagged model by a wide margin
    el, truth, recs, floors = lagged_records
    free = ("alpha_0", "alpha_1", "c1_0")
    fixed = {n: v for n, v in truth.items() if n not in free and n != "tau_coil"}
    options = FitOptions(starts=1, warmup=0.1, fixed=fixed, reference=False, threads=2)
    study = dataclasses.replace(_study(recs, options), name="no_lag")
    result = fit_records(study, recs, progress=lambda m: None)
    fit = [r for r in result.records if r.role == "fit"][0]
    clean, noisy = floors["fit"]
    mask = fit.t >= 0.1 - 1e-12
    assert fit.nrmse > 2 * nrmse(clean[mask], noisy[mask])
    k_lag, k_none, n = 4, 3, int(mask.sum())
    floor_rss = nrmse(clean[mask], noisy[mask]) ** 2  # what the lagged fit reaches
    _, bic_lag = information_criteria(floor_rss, n, k_lag)
    _, bic_none = information_criteria(fit.nrmse**2, n, k_none)
    assert bic_none - bic_lag > 100


@pytest.mark.parametrize(
    "column, unit, option, per_input",
    [
        ("coil_mA", "mA", "coil_lag = true", "A"),
        # Spencer et al.'s voltage-driven form: the same first-order filter of the command
        # (u̇ = −(u − v)/tau_coil), the laws written in the filtered voltage
        ("command_mV", "mV", 'input = "voltage"', "V"),
    ],
)
def test_on_off_input_column_through_a_lab_file(
    lagged_records, tmp_path, column, unit, option, per_input
):
    """The issue's case end to end: one lab file (CSV with a header, stroke in mm, force in
    kN, the command as a column in mA — or, for a voltage-driven damper, in mV — no
    velocity column), read by a study's [signals] table, velocity derived from the
    stroke, the record split into a fit part (first 2 s) and a validation part; the
    command's lag and the laws are recovered within 3 standard errors from the file as
    they are from the arrays, and the validation NRMSE is at the noise floor."""
    from workbench.identify import identify_study

    el, truth, recs, floors = lagged_records
    t = np.concatenate([recs[0].t, recs[1].t + recs[0].t[-1] + 1 / FS])
    x = np.concatenate([r.x for r in recs])
    force = np.concatenate([r.force for r in recs])
    u = np.concatenate([r.u for r in recs])
    table = np.column_stack([t, 1e3 * x, 1e-3 * force, 1e3 * u])
    np.savetxt(
        tmp_path / "onoff.csv",
        table,
        delimiter=";",
        header=f"time_s;stroke_mm;force_kN;{column}",
        comments="",
        fmt="%.9g",
    )
    free = ("tau_coil", "alpha_0", "alpha_1", "c1_0")
    fixed = ", ".join(f"{n} = {float(v)!r}" for n, v in truth.items() if n not in free)
    start = (
        f"tau_coil = 0.006, alpha_0 = {float(0.8 * truth['alpha_0'])!r}, "
        f"alpha_1 = {float(1.25 * truth['alpha_1'])!r}, c1_0 = {float(1.3 * truth['c1_0'])!r}"
    )
    (tmp_path / "onoff.toml").write_text(
        f"""
model = "bouc_wen_modified"
data_root = "."
velocity = "derived"
starts = 1
warmup = 0.1
reference = false
threads = 2
fixed = {{ {fixed} }}
start = {{ {start} }}
bounds = {{ tau_coil = [1e-3, 0.1] }}
[model_options]
{option}
[signals]
delimiter = ";"
header = true
columns = {{ time_s = "t", stroke_mm = "x", force_kN = "F", {column} = "u" }}
units = {{ t = "s", x = "mm", F = "kN", u = "{unit}" }}
velocity_filter = {{ method = "central" }}
split = {{ time_s = 2.0 }}
[[records]]
file = "onoff.csv"
"""
    )
    result = identify_study(tmp_path / "onoff.toml", out=tmp_path / "out", progress=lambda m: None)
    assert result.converged, result.status
    roles = sorted(r.role for r in result.records)
    assert roles == ["fit", "validate"]
    for name in free:
        se = result.standard_errors[name]
        assert se is not None and abs(result.parameters[name] - truth[name]) < 3 * se, (
            name,
            result.parameters[name],
            truth[name],
            se,
        )
    assert result.parameters["tau_coil"] == pytest.approx(TAU, rel=0.05)
    validate = next(r for r in result.records if r.role == "validate")
    clean, noisy = floors["validate"]
    floor = nrmse(clean[100:], noisy[100:])
    assert validate.nrmse < 1.1 * floor, (validate.nrmse, floor)
    assert result.units["alpha_1"] == f"N/m/{per_input}"  # the laws per unit of command
    assert result.units["tau_coil"] == "s"
