"""The optional force offset of the MR damper models (``model_options.force_offset``).

The record is generated independently of the fit: the modified Bouc–Wen ODE
(docs/science.md §5, k0 = 0 so the state y drops out) written out here in numpy and
integrated by scipy's ``solve_ivp`` (Radau, tight tolerances) along a known sine motion,
with a known +100 N offset and seeded noise; the fit simulates the element's own
constant-input form by RK4.
"""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.actuators.mr_damper import AlgebraicDamper, BoucWenDamper
from workbench.actuators.registry import load_element
from workbench.errors import InputError
from workbench.identify.records import (
    fit_records,
    load_records,
    make_element,
    record_mask,
    record_substeps,
    study_from_table,
)

# the known model: constant current laws, k0 = 0 (the fit's default), x0 = 0
TRUTH = {
    "alpha_0": 20_000.0,  # N/m
    "beta_0": 2.0e6,  # m^-2 (γ = β)
    "c0_0": 1_000.0,  # N s/m
    "c1_0": 10_000.0,  # N s/m
    "k1": 1_500.0,  # N/m
    "A": 300.0,
    "n": 2.0,
    "x0": 0.0,  # m
    "f_offset": 100.0,  # N
}
CONSTANT_FORMS = {"alpha": "constant", "beta": "constant", "c0": "constant", "c1": "constant"}
AMPLITUDE, FREQUENCY, RATE = 0.005, 3.0, 1000.0  # m, Hz, samples/s
NOISE = 1.0  # N rms


def _bouc_wen_record(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """t (s), x (m), v (m/s), F (N) of the known model along two periods of a sine."""
    w = 2 * np.pi * FREQUENCY
    a, b, c0, c1 = TRUTH["alpha_0"], TRUTH["beta_0"], TRUTH["c0_0"], TRUTH["c1_0"]
    big_a = TRUTH["A"]

    def ydot(t: float, z: float) -> float:
        return (a * z + c0 * AMPLITUDE * w * np.cos(w * t)) / (c0 + c1)

    def rhs(t: float, s: np.ndarray) -> list[float]:
        z = s[0]
        rel = AMPLITUDE * w * np.cos(w * t) - ydot(t, z)  # n = 2
        return [-b * abs(rel) * z * abs(z) - b * rel * z * z + big_a * rel]

    t = np.arange(int(2 / FREQUENCY * RATE)) / RATE
    sol = solve_ivp(rhs, (t[0], t[-1]), [0.0], method="Radau", t_eval=t, rtol=1e-10, atol=1e-12)
    assert sol.success
    z = sol.y[0]
    x, v = AMPLITUDE * np.sin(w * t), AMPLITUDE * w * np.cos(w * t)
    force = c1 * ydot(t, z) + TRUTH["k1"] * (x - TRUTH["x0"]) + TRUTH["f_offset"]
    force = force + NOISE * np.random.default_rng(seed).standard_normal(t.size)
    return t, x, v, force


@pytest.fixture(scope="module")
def record_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("offset")
    np.savetxt(folder / "offset.txt", np.column_stack(_bouc_wen_record()))
    return folder


def _study(folder: Path, model_options: dict, **keys):
    raw = {
        "model": "bouc_wen_modified",
        "data_root": str(folder),
        "columns": ["t", "x", "v", "F"],
        "model_options": {"forms": dict(CONSTANT_FORMS), **model_options},
        "starts": 2,
        "start": {"beta_0": 1.5e6},  # the stiffness bound follows the start (κ_b)
        "reference": False,
        "records": [{"file": "offset.txt", "current": 0.0}],
        **keys,
    }
    return study_from_table(raw, folder / "study.toml")


@pytest.fixture(scope="module")
def fits(record_dir: Path):
    quiet = {"progress": lambda message: None}
    with_offset = fit_records(_study(record_dir, {"force_offset": True}), **quiet)
    without = fit_records(_study(record_dir, {}), **quiet)
    return with_offset, without


def _noise_floor(folder: Path) -> float:
    """The NRMSE of the true model on the record: the noise over the force's spread."""
    force = np.loadtxt(folder / "offset.txt")[:, 3]
    return NOISE * np.sqrt(force.size) / np.linalg.norm(force - force.mean())


def test_fit_recovers_the_offset_with_x0_fixed(fits, record_dir: Path):
    result, _ = fits
    assert result.converged
    assert "x0" in result.fixed and "f_offset" not in result.fixed
    assert result.parameters["x0"] == 0.0  # held, not pushed anywhere
    # the known +100 N within 0.2 N (measured 99.98 ± 0.04 N) and within 3 of its own
    # standard error
    off, se = result.parameters["f_offset"], result.standard_errors["f_offset"]
    assert off == pytest.approx(TRUTH["f_offset"], abs=0.2)
    assert abs(off - TRUTH["f_offset"]) < 3 * se
    for name in ("alpha_0", "beta_0", "c0_0", "c1_0", "k1"):
        value, se = result.parameters[name], result.standard_errors[name]
        assert abs(value - TRUTH[name]) < 3 * se, (name, value, se)
    # what is left is the noise (floor 0.0047 here, fit 0.0048)
    assert result.mean_nrmse() == pytest.approx(_noise_floor(record_dir), rel=0.05)


def test_without_the_offset_x0_takes_the_offset_and_the_fit_is_worse(fits, record_dir: Path):
    with_offset, without = fits
    assert "f_offset" not in without.parameters
    # k1 x0 stands in for the 100 N: x0 runs to its bound (−0.05 m), k1 to about
    # 100 N / 0.05 m = 2000 N/m for the true 1500, and the stiffness misfit is left over
    assert without.parameters["x0"] == pytest.approx(-0.05, abs=1e-4)
    assert without.parameters["k1"] > 1.25 * TRUTH["k1"]
    # measured 0.0083 against 0.0048 with the offset (noise floor 0.0047)
    assert without.mean_nrmse() > 1.5 * with_offset.mean_nrmse()
    assert without.mean_nrmse() > 1.5 * _noise_floor(record_dir)


@pytest.mark.parametrize("k1_free", [True, False])
def test_convex_start_takes_the_offset_as_a_linear_unknown(record_dir: Path, k1_free: bool):
    # with the true hysteresis trajectory (the true dynamics, offset 0, k1 off by 20 %)
    # the force is linear in the offset: the start finds it to the noise
    study = _study(record_dir, {"force_offset": True})
    el = make_element("bouc_wen_modified", study.options.model_options)
    recs = load_records(study)
    names = list(el.parameter_names)
    p = el.parameter_vector({**TRUTH, "k0": 0.0, "f_offset": 0.0, "k1": 1.2 * TRUTH["k1"]})
    if not k1_free:
        p[names.index("k1")] = TRUTH["k1"]
    free = {"alpha_0", "c0_0", "c1_0", "f_offset"} | ({"k1"} if k1_free else set())
    lo = np.array([q.lower for q in el.parameters])
    hi = np.array([q.upper for q in el.parameters])
    masks = [record_mask(r, 0.0) for r in recs]
    weights = [1.0 / np.linalg.norm(r.force - r.force.mean()) for r in recs]
    sub = [record_substeps(el, r) for r in recs]
    start = el.convex_start(p, free, recs, masks, sub, weights, lo, hi)
    assert start is not None
    assert start[names.index("x0")] == 0.0
    assert start[names.index("f_offset")] == pytest.approx(TRUTH["f_offset"], abs=1.0)
    assert start[names.index("k1")] == pytest.approx(TRUTH["k1"], rel=0.05)


def test_study_freeing_x0_and_offset_is_refused(record_dir: Path):
    study = _study(record_dir, {"force_offset": True}, free=["x0"])
    with pytest.raises(InputError, match="x0 and f_offset are both free"):
        fit_records(study, progress=lambda message: None)
    # one of the two fixed is fine: x0 free, the offset held at a known value
    element = make_element("bouc_wen_modified", {"force_offset": True})
    assert element.unidentifiable({"x0", "k1"}) is None
    assert element.default_fixed() == {"x0": 0.0}


def test_option_off_leaves_the_model_as_it_was():
    plain, off = BoucWenDamper(), BoucWenDamper(force_offset=False)
    assert plain.parameter_names == off.parameter_names
    assert "f_offset" not in plain.parameter_names and "force_offset" not in plain.options()
    assert plain.default_fixed() == {} and plain.unidentifiable({"x0", "k1"}) is None
    with pytest.raises(InputError, match="force_offset must be true or false"):
        make_element("bouc_wen_modified", {"force_offset": 1})


def test_inverse_with_offset_gives_the_desired_force():
    el = BoucWenDamper(force_offset=True)
    p = el.parameter_vector({"f_offset": 100.0})
    p_plain = BoucWenDamper().parameter_vector()
    s, x, v = ca.DM([0.001, 0.004]), 0.003, 0.05
    for f in (220.0, 350.0, 500.0):  # within reach at this state (202–561 N)
        i = float(el.inverse(f, s, x, v, p))
        assert 0.0 < i < el.current_max
        assert float(el.force(s, ca.DM([i]), x, v, p)) == pytest.approx(f, abs=1e-8)
        # the offset is subtracted: the plain model needs the current of f − 100 N
        i_plain = float(BoucWenDamper().inverse(f - 100.0, s, x, v, p_plain))
        assert i == pytest.approx(i_plain, abs=1e-9)


def test_offset_enters_force_not_dynamics():
    el = BoucWenDamper(force_offset=True)
    p = el.parameter_vector({"f_offset": 100.0})
    p0 = el.parameter_vector({"f_offset": 0.0})
    s, u, x, v = ca.DM([0.001, 0.004]), ca.DM([0.5]), 0.003, 0.05
    assert float(el.force(s, u, x, v, p) - el.force(s, u, x, v, p0)) == pytest.approx(100.0)
    assert np.array(el.dynamics(s, u, x, v, p)) == pytest.approx(
        np.array(el.dynamics(s, u, x, v, p0)), abs=0
    )


def test_mr_tanh_f0_is_its_offset():
    # f0 is already the constant force of the tanh law, free by default; the option
    # is accepted and changes nothing
    el, on = AlgebraicDamper(), make_element("mr_tanh", {"force_offset": True})
    assert el.parameter_names == on.parameter_names and "f0" in el.parameter_names
    p = el.parameter_vector({"f0": 100.0})
    p0 = el.parameter_vector({"f0": 0.0})
    u, x, v = ca.DM([0.5]), 0.003, 0.05
    assert float(el.force(ca.DM(0, 1), u, x, v, p) - el.force(ca.DM(0, 1), u, x, v, p0)) == (
        pytest.approx(100.0)
    )
    i = float(on.inverse(150.0, ca.DM(0, 1), x, v, p))
    assert float(on.force(ca.DM(0, 1), ca.DM([i]), x, v, p)) == pytest.approx(150.0)


def test_force_scale_scales_the_offset(tmp_path: Path):
    # a design's force_scale multiplies every force of the fitted damper, the offset too
    nominal = BoucWenDamper(force_offset=True)
    values = dict(zip(nominal.parameter_names, map(float, nominal.parameter_vector()), strict=True))
    values["f_offset"] = 100.0
    path = tmp_path / "d.json"
    data = {"model": "bouc_wen_modified", "model_options": nominal.options(), "parameters": values}
    path.write_text(json.dumps(data))
    ref, half = load_element(path), load_element(path, {"force_scale": 0.5})
    assert half.values["f_offset"] == 50.0 and ref.values["f_offset"] == 100.0
    p, q = ca.DM(half.parameter_vector()), ca.DM(ref.parameter_vector())
    s, u, x, v = ca.DM([0.001, 0.004]), ca.DM([0.5]), 0.003, 0.05
    g = float(ref.force(s, u, x, v, q))
    assert float(half.force(s, u, x, v, p)) == pytest.approx(0.5 * g, rel=1e-12)
