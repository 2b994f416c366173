"""Tests of workbench.actuators.mr_damper: the MR damper models, their inverses, the
shared hysteresis integrator (against the Noël–Schoukens benchmark signals) and the
input → force frequency response."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import scipy.io
import scipy.signal
from scipy.integrate import solve_ivp

from workbench.actuators.mr_damper import (
    AlgebraicDamper,
    BoucWenDamper,
    bouc_wen_rate,
    frequency_response,
    published_utfsm_parameters,
    rk4_step,
    working_point_state,
)
from workbench.errors import InputError


# -- the published fit in SI ----------------------------------------------------------------
def test_published_fit_converted_to_si():
    # docs/science.md §5 in N, mm, s; × 1e3 for N/mm and N s/mm, × 1e-3 for mm, × 1e6 for mm^-2
    p = published_utfsm_parameters()
    assert p["k1"] == pytest.approx(1238.8)
    assert p["k0"] == pytest.approx(0.1501)
    assert p["x0"] == pytest.approx(2.309e-6)
    assert p["alpha_0"] == pytest.approx(15221.0)
    assert p["alpha_2"] == pytest.approx(-38152.0)
    assert p["beta_0"] == pytest.approx(1.894e6)
    assert p["beta_1"] == pytest.approx(-3.656)
    assert p["c0_0"] == pytest.approx(924.9)
    assert p["c1_1"] == pytest.approx(78337.0)
    assert BoucWenDamper().parameter_vector() == pytest.approx(BoucWenDamper().parameter_vector(p))


def _spencer_mm(t, s, i, amp_mm, omega):
    """docs/science.md §5 in the source's units (N, mm, s): an independent implementation."""
    y, z = s
    x = amp_mm * math.sin(omega * t)
    xd = amp_mm * omega * math.cos(omega * t)
    alpha = -38.152 * i**2 + 41.508 * i + 15.221
    beta = 1.894 * math.exp(-3.656 * i)
    c0 = 7.626 * i + 0.9249
    c1 = 78.337 * i + 9.867
    yd = (alpha * z + 1.501e-4 * (x - y) + c0 * xd) / (c0 + c1)
    vr = xd - yd
    zd = -beta * abs(vr) * z * abs(z) - beta * vr * z * z + 300.0 * vr
    force = c1 * yd + 1.2388 * (x - 2.309e-3)
    return [yd, zd], force


@pytest.mark.parametrize("current", [0.0, 0.6])
def test_si_model_matches_the_mm_model(current):
    # the element (SI, CasADi) and an independent mm-unit model, both integrated by an
    # adaptive stiff solver at tight tolerance, give the same force along a sine stroke
    amp_mm, freq = 5.0, 3.0
    omega = 2 * math.pi * freq
    t_eval = np.linspace(0.0, 0.6, 601)
    ref = solve_ivp(
        lambda t, s: _spencer_mm(t, s, current, amp_mm, omega)[0],
        (0.0, 0.6),
        [0.0, 0.0],
        method="LSODA",
        t_eval=t_eval,
        rtol=1e-9,
        atol=1e-12,
    )
    f_ref = np.array(
        [_spencer_mm(t, s, current, amp_mm, omega)[1] for t, s in zip(ref.t, ref.y.T, strict=True)]
    )
    el = BoucWenDamper()
    fn = el.functions()
    p = el.parameter_vector()

    def rhs(t, s):
        x = amp_mm * 1e-3 * math.sin(omega * t)
        v = amp_mm * 1e-3 * omega * math.cos(omega * t)
        return np.array(fn["dynamics"](s, current, x, v, p)).ravel()

    sol = solve_ivp(
        rhs, (0.0, 0.6), [0.0, 0.0], method="LSODA", t_eval=t_eval, rtol=1e-9, atol=1e-15
    )
    f_si = np.array(
        [
            float(
                fn["force"](
                    s,
                    current,
                    amp_mm * 1e-3 * math.sin(omega * t),
                    amp_mm * 1e-3 * omega * math.cos(omega * t),
                    p,
                )
            )
            for t, s in zip(sol.t, sol.y.T, strict=True)
        ]
    )
    assert np.max(np.abs(f_si - f_ref)) < 1e-4 * np.max(np.abs(f_ref))


# -- inverses ---------------------------------------------------------------------------------
def _states_along_sine(el, p, current):
    """States (y, z) of the damper along a 5 mm, 3 Hz sine at a constant current."""
    form = el.constant_input_form()
    rho = form.rho_dyn(ca.DM(p), current)
    step = rk4_step(lambda s, w, r: form.rates(s, w[0], w[1], r), 2, 2, rho.numel(), 20)
    t = np.arange(0.0, 0.5, 1e-3)
    x = 5e-3 * np.sin(2 * np.pi * 3 * t)
    v = 5e-3 * 2 * np.pi * 3 * np.cos(2 * np.pi * 3 * t)
    w = np.vstack([x, v])
    traj = step.mapaccum(t.size - 1)([x[0], 0.0], w[:, :-1], w[:, 1:], 1e-3, rho)
    return np.array(traj).T[200::7], x[1:][200::7], v[1:][200::7]


def test_bouc_wen_inverse_meets_reachable_forces_and_clips_the_rest():
    el = BoucWenDamper()
    p = el.parameter_vector()
    fn = el.functions()
    grid = np.linspace(0.0, 1.0, 41)
    checked = non_monotone = 0
    for states, xs, vs in [_states_along_sine(el, p, c) for c in (0.2, 0.8)]:
        for s, x, v in zip(states, xs, vs, strict=True):
            forces = np.array([float(fn["force"](s, i, x, v, p)) for i in grid])
            if not (np.all(np.diff(forces) > 0) or np.all(np.diff(forces) < 0)):
                non_monotone += 1  # α(i) quadratic: the force can peak inside the range
            # every force between the two limits' forces is met
            lo, hi = sorted((forces[0], forces[-1]))
            for f in np.linspace(lo, hi, 7)[1:-1]:
                i = float(fn["inverse"](f, s, x, v, p))
                assert 0.0 <= i <= 1.0
                assert float(fn["force"](s, i, x, v, p)) == pytest.approx(f, abs=1e-6)
                if f * v > 0:
                    assert float(fn["command"](f, s, x, v, p)) == pytest.approx(i)
                checked += 1
            # beyond reach: the current of the nearest reachable force (a limit or the peak)
            top = float(
                fn["force"](s, float(fn["inverse"](forces.max() + 100, s, x, v, p)), x, v, p)
            )
            low = float(
                fn["force"](s, float(fn["inverse"](forces.min() - 100, s, x, v, p)), x, v, p)
            )
            assert top >= forces.max() - 1e-6
            assert low <= forces.min() + 1e-6
            # against the velocity: the damper rule gives 0 A (docs/science.md §4)
            assert float(fn["command"](-np.sign(v) * 300.0, s, x, v, p)) == 0.0
    assert checked >= 400
    assert non_monotone > 20


def test_bouc_wen_inverse_is_differentiable_with_the_implicit_derivative():
    el = BoucWenDamper()
    p = el.parameter_vector()
    f = ca.SX.sym("F")
    s, x, v = np.array([0.001, 0.006]), 0.002, 0.05
    d_inv = ca.Function("d", [f], [ca.jacobian(el.inverse(f, ca.DM(s), x, v, ca.DM(p)), f)])
    i = ca.SX.sym("i")
    d_force = ca.Function("df", [i], [ca.jacobian(el.force_at(i, ca.DM(s), x, v, ca.DM(p)), i)])
    f0 = 300.0
    i0 = float(el.functions()["inverse"](f0, s, x, v, p))
    assert 0 < i0 < 1
    assert float(d_inv(f0)) == pytest.approx(1.0 / float(d_force(i0)), rel=1e-8)


def test_tanh_inverse_is_closed_form_and_exact():
    el = AlgebraicDamper()
    p = el.parameter_vector()
    fn = el.functions()
    rng = np.random.default_rng(3)
    for _ in range(50):
        x, v = rng.uniform(-0.02, 0.02), rng.uniform(-0.1, 0.1)
        f = rng.uniform(-2000, 2000)
        i = float(fn["inverse"](f, [], x, v, p))
        assert float(fn["force"]([], i, x, v, p)) == pytest.approx(f, rel=1e-12, abs=1e-9)
        u = float(fn["command"](f, [], x, v, p))
        f0 = float(fn["force"]([], 0.0, x, v, p))
        f1 = float(fn["force"]([], 1.0, x, v, p))
        if f * v <= 0:
            assert u == 0.0  # damper rule
        elif min(f0, f1) <= f <= max(f0, f1):
            assert float(fn["force"]([], u, x, v, p)) == pytest.approx(f, rel=1e-12)
        else:
            assert u in (0.0, 1.0)  # clipped at a limit
            nearer = f1 if abs(f - f1) < abs(f - f0) else f0
            assert float(fn["force"]([], u, x, v, p)) == pytest.approx(nearer)


# -- the integrator ---------------------------------------------------------------------------
def test_rk4_step_is_fourth_order():
    # ds/dt = -s + w with w linear in t: RK4 with linear interpolation of w is 4th order
    step1 = rk4_step(lambda s, w, r: -s + w, 1, 1, 0, 1)
    step2 = rk4_step(lambda s, w, r: -s + w, 1, 1, 0, 2)
    h = 0.4
    exact = math.exp(-h) * 1.0 + (h - 1 + math.exp(-h))  # s(0) = 1, w = t
    e1 = abs(float(step1(1.0, 0.0, h, h, [])) - exact)
    e2 = abs(float(step2(1.0, 0.0, h, h, [])) - exact)
    assert 12 < e1 / e2 < 20


def _noel_schoukens_step(substeps: int) -> ca.Function:
    # m y'' + c y' + k y + z = u, z' = α y' − β(γ |y'| |z|^(ν−1) z + δ y' |z|^ν)
    # (benchmark Table 1, data README), through the generic bouc_wen_rate
    m, c, k, alpha, beta, gamma, delta, nu = 2.0, 10.0, 5e4, 5e4, 1e3, 0.8, -1.1, 1.0

    def rhs(s, w, r):
        y, yd, z = s[0], s[1], s[2]
        zd = bouc_wen_rate(z, yd, alpha, beta * delta, beta * gamma, nu)
        return ca.vertcat(yd, (w[0] - c * yd - k * y - z) / m, zd)

    return rk4_step(rhs, 3, 1, 0, substeps)


def _simulate_benchmark(u: np.ndarray, fs: float, upsample: int) -> np.ndarray:
    uu = scipy.signal.resample(u, u.size * upsample)  # band-limited (FFT) interpolation
    step = _noel_schoukens_step(1).mapaccum(uu.size - 1)
    traj = step([0.0, 0.0, 0.0], uu[None, :-1], uu[None, 1:], 1.0 / (fs * upsample), [])
    y = np.concatenate([[0.0], np.array(traj[0, :]).ravel()])
    return y[::upsample]


def _load(shared_data, name):
    return scipy.io.loadmat(shared_data / "boucwen_benchmark" / f"{name}.mat")[name].ravel()


def test_noel_schoukens_sine_sweep(shared_data):
    u, y = _load(shared_data, "uval_sinesweep"), _load(shared_data, "yval_sinesweep")
    ym = _simulate_benchmark(u, 750.0, 4)
    rel = np.sqrt(np.mean((ym - y) ** 2) / np.mean(y**2))
    assert rel < 0.01


def test_noel_schoukens_multisine(shared_data):
    u, y = _load(shared_data, "uval_multisine"), _load(shared_data, "yval_multisine")
    periods = 4
    ym = _simulate_benchmark(np.tile(u, periods), 750.0, 4)
    last = ym[-u.size :]
    rel = np.sqrt(np.mean((last - y) ** 2) / np.mean(y**2))
    assert rel < 0.015


# -- frequency response (paper Fig. 6) --------------------------------------------------------
def test_tanh_with_coil_lag_has_the_lag_bandwidth():
    el = AlgebraicDamper(coil_lag=True)
    p = el.parameter_vector()
    tau = p[el.parameter_names.index("tau_coil")]
    fr = frequency_response(el, p, velocity=0.05, frequencies=np.logspace(-1, 3, 400))
    assert fr.bandwidth_hz == pytest.approx(1.0 / (2 * math.pi * tau), rel=2e-3)
    # static gain b = ∂F/∂i = c_1 v + alpha_1 tanh(β v + δ x)
    q = dict(zip(el.parameter_names, p, strict=True))
    b = q["c_1"] * 0.05 + q["alpha_1"] * math.tanh(q["beta"] * 0.05)
    assert fr.magnitude[0] == pytest.approx(b, rel=1e-4)


def test_bouc_wen_response_matches_a_modulated_simulation():
    el = BoucWenDamper()
    p = el.parameter_vector()
    bias, vel, amp = 0.5, 0.05, 0.002
    freqs = np.array([5.0, 80.0, 300.0])
    fr = frequency_response(el, p, bias=bias, velocity=vel, frequencies=freqs)
    s_wp = working_point_state(el, p, bias, vel, 0.0, 0.2)
    fn = el.functions()
    h = 2e-5

    def rhs(s, w, r):
        return el.dynamics(s, w[1], w[0], vel, ca.DM(p))

    step = rk4_step(rhs, 2, 2, 0, 1)
    for f, mag in zip(freqs, fr.magnitude, strict=True):
        n_per = max(1, int(round(1.0 / (f * h))))
        periods = 40 if f > 50 else 4
        n = n_per * periods
        t = np.arange(n + 1) * h
        x = vel * t
        runs = []
        for a in (0.0, amp):
            u = bias + a * np.sin(2 * np.pi * f * t)
            w = np.vstack([x, u])
            traj = np.array(step.mapaccum(n)(s_wp, w[:, :-1], w[:, 1:], h, [])).T
            force = np.array(fn["force"].map(n)(traj.T, u[1:][None, :], x[1:][None, :], vel, p))
            runs.append(force.ravel())
        d = runs[1] - runs[0]
        tail = slice(n - 2 * n_per, n)  # two periods after the transient
        ph = 2 * np.pi * f * t[1:][tail]
        gain = 2 * np.hypot(np.mean(d[tail] * np.sin(ph)), np.mean(d[tail] * np.cos(ph))) / amp
        assert gain == pytest.approx(mag, rel=0.02)


# -- refused inputs ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [
        {"forms": {"alpha": "cubic"}},
        {"forms": {"delta": "linear"}},
        {"forms": {"gamma": "linear"}},  # γ = β unless separate_gamma
        {"current_max": 0.0},
        {"current_max": "one"},
    ],
)
def test_bouc_wen_refuses_bad_options(kwargs):
    with pytest.raises(InputError):
        BoucWenDamper(**kwargs)


def test_unknown_parameter_name_is_refused():
    with pytest.raises(InputError, match="unknown parameter"):
        BoucWenDamper({"alpha_9": 1.0})


def test_stiffness_bound_of_the_loading_branch_is_the_hysteresis_rate():
    # with γ = β the bound is (κ/κ_b)ⁿ ≤ 1, κ = n (β+γ)^(1/n) A^((n−1)/n) (∂ż/∂z at z_s)
    el = BoucWenDamper()
    p = el.parameter_vector()
    g, upper = el.stiffness_constraints(p, 0.3, 5e4)
    kappa = float(el.hysteresis_rate(p, 0.3))
    assert float(g) == pytest.approx((kappa / 5e4) ** 2)
    assert upper == [1.0]
    # and κ is the relaxation rate of ż at the plateau, by finite differences
    q = dict(zip(el.parameter_names, p, strict=True))
    beta = q["beta_0"] * math.exp(q["beta_1"] * 0.3)
    z_s = math.sqrt(q["A"] / (2 * beta))
    dz = 1e-9
    rate = -(
        bouc_wen_rate(z_s + dz, 1.0, q["A"], beta, beta, 2.0)
        - bouc_wen_rate(z_s - dz, 1.0, q["A"], beta, beta, 2.0)
    ) / (2 * dz)
    assert float(rate) == pytest.approx(kappa, rel=1e-6)


def test_separate_gamma_lets_beta_go_negative_within_gamma():
    el = BoucWenDamper(separate_gamma=True)
    lo = {q.name: q.lower for q in el.parameters}
    assert lo["beta_0"] < 0 and lo["gamma_0"] == 0.0
    p = el.parameter_vector({"beta_0": -1e5, "gamma_0": 3e5})
    adm = np.array(ca.DM(el.admissible(p, 0.0))).ravel()
    # α, γ + β, γ − β, c0, c1
    assert adm[1] == pytest.approx(2e5) and adm[2] == pytest.approx(4e5)
    g, upper = el.stiffness_constraints(p, 0.0, 1e5)
    assert upper == [1.0, 0.0] and np.array(ca.DM(g)).size == 2


def test_other_forms_take_nominals_from_the_published_laws():
    # a linear α(i) gets the least-squares line through the published quadratic on [0, 1] A
    el = BoucWenDamper(forms={"alpha": "linear"}, separate_gamma=True)
    q = dict(zip(el.parameter_names, el.parameter_vector(), strict=True))
    i = np.linspace(0, 1, 51)
    line = np.polynomial.polynomial.polyfit(i, 15221 + 41508 * i - 38152 * i**2, 1)
    assert q["alpha_0"] == pytest.approx(line[0])
    assert q["alpha_1"] == pytest.approx(line[1])
    assert q["gamma_0"] == pytest.approx(q["beta_0"])


# -- a damper of the same family sized for another load (load_element force_scale) -----------
@pytest.mark.parametrize(
    ("model", "options"),
    [
        ("bouc_wen_modified", {"forms": {"c1": "exponential", "alpha": "exponential"}}),
        ("bouc_wen_modified", {"separate_gamma": True, "coil_lag": True}),
        ("mr_tanh", {"coil_lag": True}),
    ],
)
def test_force_scale_scales_the_force_and_nothing_else(tmp_path, model, options):
    """F(s, i, x, v) of the scaled file is exactly 0.5 × the unscaled one at any state,
    with the same state derivative: the exponential laws' rates q1 (1/A) and the coil lag
    tau_coil (s) stay; a scaled file with a non-number parameter is refused, naming it."""
    import json

    from workbench.actuators.registry import load_element

    cls = BoucWenDamper if model == "bouc_wen_modified" else AlgebraicDamper
    nominal = cls(**options)
    values = dict(zip(nominal.parameter_names, map(float, nominal.parameter_vector()), strict=True))
    path = tmp_path / "d.json"
    path.write_text(json.dumps({"model": model, "model_options": options, "parameters": values}))
    ref, half = load_element(path), load_element(path, {"force_scale": 0.5})
    p, q = ca.DM(half.parameter_vector()), ca.DM(ref.parameter_vector())
    kept = {
        n
        for n, a, b in zip(ref.parameter_names, q.full().ravel(), p.full().ravel(), strict=True)
        if a == b
    }
    assert "tau_coil" in kept or not options.get("coil_lag")
    for law, form in options.get("forms", {}).items():
        assert form != "exponential" or f"{law}_1" in kept
    rng = np.random.default_rng(5)
    for _ in range(5):
        s = ca.DM(rng.normal(size=len(ref.states)) * 1e-3)
        u = ca.DM([rng.uniform(0.0, 1.0)])
        x, v = 0.01 * rng.normal(), 0.1 * rng.normal()
        f, g = float(half.force(s, u, x, v, p)), float(ref.force(s, u, x, v, q))
        assert abs(g) > 1.0 and f == pytest.approx(0.5 * g, rel=1e-12)
        fn = ca.Function("a", [], [half.dynamics(s, u, x, v, p)])
        gn = ca.Function("b", [], [ref.dynamics(s, u, x, v, q)])
        np.testing.assert_allclose(fn()["o0"].full(), gn()["o0"].full(), rtol=1e-12)
    name = "c0_0" if model == "bouc_wen_modified" else "c_0"
    path.write_text(
        json.dumps({"model": model, "model_options": options, "parameters": values | {name: "big"}})
    )
    with pytest.raises(InputError, match=rf"parameters.{name}: 'big' is not a number"):
        load_element(path, {"force_scale": 0.5})
    for bad in (0.0, -1.0, math.inf):
        with pytest.raises(InputError, match="force_scale"):
            load_element(path, {"force_scale": bad})
