"""Pneumatic muscle force law and the antagonistic muscle pair (workbench.actuators.muscle)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pandas as pd
import pytest

from workbench.actuators.muscle import (
    DEFAULT_LAW_FILE,
    MuscleForceLaw,
    MusclePair,
    law_parameters,
)
from workbench.errors import InputError

MAP_FILE = "fluidic_muscle_dmsp/DMSP-20-300_MartensBoblan2017_A1.csv"


@pytest.fixture(scope="module")
def law() -> MuscleForceLaw:
    """The shipped DMSP-20-300 fit (data/actuators/dmsp20_muscle.json)."""
    return MuscleForceLaw.from_json(DEFAULT_LAW_FILE)


@pytest.fixture(scope="module")
def pair(law: MuscleForceLaw) -> MusclePair:
    return MusclePair(law)


def _measured_points(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Independent reader of the map: (pressure Pa, length m, force N), zeros dropped."""
    df = pd.read_csv(path, comment="#")
    lengths = [float(c.split("=")[1].rstrip("m")) for c in df.columns[1:]]
    grid = df.iloc[:, 1:].to_numpy()
    p = np.repeat(df.iloc[:, 0].to_numpy(), len(lengths)).reshape(grid.shape)
    L = np.tile(lengths, (len(df), 1))
    keep = grid > 0
    return p[keep], L[keep], grid[keep]


def _tondu_lopez_reference(law: MuscleForceLaw, p: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """Independent NumPy form of the documented law, clipped at 0."""
    c = law.values
    area = math.pi * law.inner_radius**2
    raw = area * p * (c["a"] * (1 - eps) ** 2 - c["b"]) - c["f0"]
    raw -= c["fe"] * (1 - np.exp(-eps / c["eps_e"]))
    return np.maximum(raw, 0.0)


def _steady_force(pair: MusclePair, u: np.ndarray, x: float, p: np.ndarray) -> float:
    """Element force once the pressures have settled at the commands."""
    return float(pair.functions()["force"](u, u, x, 0.0, p))


# -- the force law -----------------------------------------------------------------------------
def test_shipped_law_fits_measured_map_within_five_percent(law, shared_data):
    p, L, F = _measured_points(shared_data / MAP_FILE)
    assert F.size == 60  # 21 × 6 grid of the source minus its zeros (README: 0 = missing)
    eps = 1 - L / 0.300
    model = law.evaluate(p, eps)
    nrmse = np.linalg.norm(model - F) / np.linalg.norm(F - F.mean())  # docs/science.md §5
    assert nrmse <= 0.05
    assert nrmse == pytest.approx(law.nrmse, rel=1e-9)


def test_law_matches_independent_formula(law):
    p = np.array([0.0, 1e5, 3e5, 6e5, 6.75e5])
    eps = np.array([0.0, 0.05, 0.1, 0.15, 0.21])
    P, E = np.meshgrid(p, eps)
    assert law.evaluate(P, E) == pytest.approx(_tondu_lopez_reference(law, P, E), abs=1e-9)
    assert law.rest_length == 0.300 and law.inner_radius == 0.010
    assert law.contraction(0.267) == pytest.approx(0.11)


def test_single_muscle_inverse_within_and_outside_the_map(law, shared_data):
    p, L, F = _measured_points(shared_data / MAP_FILE)
    eps = 1 - L / 0.300
    # Within the map: forward(inverse(F)) = F at every measured force and contraction.
    p_inv = law.pressure_for(F, eps, p_max=600e3)
    inside = F <= law.evaluate(600e3, eps)
    assert inside.sum() > 40
    assert law.evaluate(p_inv[inside], eps[inside]) == pytest.approx(F[inside], abs=1e-8)
    # Affine law: the pressure error times the gain ∂F/∂p is the force residual.
    gain = law.pressure_gain(eps[inside])
    residual = F[inside] - law.evaluate(p[inside], eps[inside])
    assert (p_inv[inside] - p[inside]) * gain == pytest.approx(residual, abs=1e-6)
    # Beyond the map: the pressure clips to 6 bar and the force to F(6 bar, ε).
    big = law.evaluate(600e3, eps) + 100.0
    assert law.pressure_for(big, eps, p_max=600e3) == pytest.approx(600e3)
    assert law.evaluate(law.pressure_for(big, eps, p_max=600e3), eps) == pytest.approx(
        law.evaluate(600e3, eps)
    )


def test_law_refuses_bad_coefficients():
    with pytest.raises(InputError, match="expected exactly"):
        MuscleForceLaw("tondu_lopez", {"a": 1.0}, 0.3, 0.01)
    with pytest.raises(InputError, match="unknown muscle force-law model"):
        law_parameters("mckibben")
    with pytest.raises(InputError, match="inner_radius"):
        MuscleForceLaw(
            "tondu_lopez", {q.name: q.nominal for q in law_parameters("tondu_lopez")}, 0.3
        )
    with pytest.raises(InputError, match="not found"):
        MuscleForceLaw.from_json("/nonexistent/law.json")


# -- the pair ---------------------------------------------------------------------------------
def test_pair_declares_states_inputs_parameters(pair, law):
    assert pair.name == "muscle_pair" and pair.kind == "actuator"
    assert MusclePair().law == law  # the default is the shipped DMSP-20-300 fit
    assert hash(MusclePair().law) == hash(law)
    assert pair.states == ("p1", "p2")
    assert [(c.name, c.unit, c.lower, c.upper) for c in pair.inputs] == [
        ("p1c", "Pa", 0.0, 600e3),
        ("p2c", "Pa", 0.0, 600e3),
    ]
    names = {q.name: q for q in pair.parameters}
    assert names["tau"].lower == 0.010 and names["tau"].upper == 0.050  # docs/science.md §4
    assert names["p0"].upper == 300e3
    lo, hi = pair.law.contraction_range
    # Both muscles stay in the fitted range over the ±25 mm stroke.
    assert names["eps_mount"].lower == pytest.approx(lo + 0.025 / 0.3)
    assert names["eps_mount"].upper == pytest.approx(hi - 0.025 / 0.3)


def test_net_force_zero_at_centre_with_equal_pressures(pair):
    p = pair.parameter_vector()
    for pressure in (0.0, 150e3, 300e3, 600e3):
        assert _steady_force(pair, np.array([pressure, pressure]), 0.0, p) == pytest.approx(
            0.0, abs=1e-9
        )


def test_pair_geometry_signs_and_symmetry(pair, law):
    p = pair.parameter_vector()
    em = p[2]
    x = 0.02
    u = np.array([400e3, 250e3])
    f = _steady_force(pair, u, x, p)
    # Independent: muscle 1 lengthened (ε1 = εm − x/L0), muscle 2 shortened.
    ref = _tondu_lopez_reference(law, u[0], em - x / 0.3) - _tondu_lopez_reference(
        law, u[1], em + x / 0.3
    )
    assert f == pytest.approx(float(ref), abs=1e-9)
    # Mirror symmetry: swapping sides and pressures reverses the force.
    assert _steady_force(pair, u[::-1].copy(), -x, p) == pytest.approx(-f, abs=1e-9)
    # Equal pressures: the pair is a positive spring (tension when stretched), so the
    # force on mass 1, F_a = −element force, pulls it back (docs/science.md §4 sign convention).
    fe = _steady_force(pair, np.array([300e3, 300e3]), 0.01, p)
    assert fe > 0


def test_pressure_dynamics_time_constant(pair):
    p = pair.parameter_vector()
    tau = p[0]
    s = ca.MX.sym("s", 2)
    u = ca.DM([500e3, 100e3])
    ode = pair.dynamics(s, u, 0.0, 0.0, ca.DM(p))
    integ = ca.integrator(
        "I", "cvodes", {"x": s, "ode": ode}, 0.0, tau, {"abstol": 1e-6, "reltol": 1e-10}
    )
    s_tau = np.array(integ(x0=[0.0, 0.0])["xf"]).ravel()
    assert s_tau == pytest.approx((1 - math.exp(-1)) * np.array([500e3, 100e3]), rel=1e-7)


def test_pair_inverse_reproduces_reachable_forces_and_clips_the_rest(pair):
    fn = pair.functions()
    p = pair.parameter_vector()
    for x in np.linspace(-0.025, 0.025, 7):
        fmin, fmax = pair.force_range(x)
        assert fmin < 0 < fmax
        for f in np.linspace(fmin, fmax, 41)[1:-1]:
            u = np.array(fn["command"](f, [0, 0], x, 0.0, p)).ravel()
            assert np.all((u >= 0) & (u <= 600e3))
            assert _steady_force(pair, u, x, p) == pytest.approx(f, abs=1e-6)
        for f, limit in ((fmax + 200.0, fmax), (fmin - 200.0, fmin)):
            u = np.array(fn["command"](f, [0, 0], x, 0.0, p)).ravel()
            assert _steady_force(pair, u, x, p) == pytest.approx(limit, abs=1e-6)


def test_co_contraction_around_the_bias(pair, law):
    p = pair.parameter_vector()
    fn = pair.functions()
    # A small force: p1 = p0 + Δp, p2 = p0 − Δp, with Δp = F / (c(εm) + c(εm)) at x = 0.
    u = np.array(fn["inverse"](50.0, [0, 0], 0.0, 0.0, p)).ravel()
    assert u.mean() == pytest.approx(p[1])
    gain = math.pi * law.inner_radius**2 * (law.values["a"] * (1 - p[2]) ** 2 - law.values["b"])
    assert (u[0] - u[1]) / 2 == pytest.approx(50.0 / (2 * gain), rel=1e-9)
    # Below p_max/2 a large force needs Δp > p0: p2 is clipped to 0 where muscle 2 is
    # slack anyway, so the force is still exact.
    low = MusclePair(law, {"p0": 200e3})
    pl = low.parameter_vector()
    f = 0.95 * low.force_range(0.0)[1]
    u_raw = np.array(low.functions()["inverse"](f, [0, 0], 0.0, 0.0, pl)).ravel()
    assert u_raw[0] - pl[1] > pl[1] and u_raw[1] < 0
    u = np.array(low.functions()["command"](f, [0, 0], 0.0, 0.0, pl)).ravel()
    assert u[1] == 0.0 and u[0] == pytest.approx(u_raw[0])
    assert _steady_force(low, u, 0.0, pl) == pytest.approx(f, abs=1e-6)


def test_inverse_with_both_muscles_slack_at_low_bias(law):
    pair = MusclePair(law, {"p0": 50e3})  # both slack at x = 0, p = 50 kPa
    p = pair.parameter_vector()
    assert _steady_force(pair, np.array([50e3, 50e3]), 0.0, p) == 0.0
    fmin, fmax = pair.force_range(0.0)
    for f in (fmin * 0.5, -1.0, 0.0, 1.0, 300.0, 0.5 * fmax):
        u = np.array(pair.functions()["command"](f, [0, 0], 0.0, 0.0, p)).ravel()
        assert _steady_force(pair, u, 0.0, p) == pytest.approx(f, abs=1e-6)


def test_inverse_accepts_mx_for_the_nlp(pair):
    p = pair.parameter_vector()
    f, x = ca.MX.sym("f"), ca.MX.sym("x")
    u = pair.command(f, ca.MX.zeros(2), x, 0.0, ca.DM(p))
    g = ca.Function("g", [f, x], [u])
    ref = pair.functions()["command"](123.0, [0, 0], 0.01, 0.0, p)
    assert np.array(g(123.0, 0.01)) == pytest.approx(np.array(ref))


def test_pair_small_signal_bandwidth_is_first_order_lag(pair, law):
    import control

    p = pair.parameter_vector()
    sys = pair.pressure_to_force(0.0)
    assert np.sort(np.linalg.eigvals(sys.A).real) == pytest.approx([-1 / p[0]] * 2)
    gain = math.pi * law.inner_radius**2 * (law.values["a"] * (1 - p[2]) ** 2 - law.values["b"])
    assert float(control.dcgain(sys)) == pytest.approx(2 * gain, rel=1e-9)
    half_power = control.bandwidth(sys, dbdrop=20 * math.log10(1 / math.sqrt(2)))
    assert half_power / (2 * math.pi) == pytest.approx(1 / (2 * math.pi * p[0]), rel=1e-4)


def test_pair_refuses_bad_design(law):
    with pytest.raises(InputError, match="p0"):
        MusclePair(law, {"p0": 400e3})  # above p_max / 2
    with pytest.raises(InputError, match="eps_mount"):
        MusclePair(law, {"eps_mount": 0.02})  # muscle 1 would leave the fitted range
    with pytest.raises(InputError, match="stroke"):
        MusclePair(law, stroke=0.05)  # ±50 mm spans more than the fitted range
    with pytest.raises(InputError, match="unknown parameter"):
        MusclePair(law, {"pressure": 1.0})
    with pytest.raises(InputError, match="tau"):
        MusclePair(law, {"tau": 0.0})
