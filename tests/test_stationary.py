"""Exact stationary evaluation against frequency-domain integrals and time-domain runs."""

import json
import math
from dataclasses import replace

import control
import numpy as np
import pytest
import scipy.signal

from workbench import metrics
from workbench.errors import InputError
from workbench.stationary import (
    stationary_ky,
    stationary_passive,
    stationary_state_feedback,
)
from workbench.studies import load_design
from workbench.weighting import weighting_response

KY = [(5000.0, -800.0), (-3000.0, -1500.0)]  # (k1 N/m, k2 N s/m), the brief's two designs
FS = 500.0
TRANSIENT = 10.0


@pytest.fixture(scope="module")
def at1x(repo):
    design = load_design(repo / "designs" / "seat_x_AT1x.toml")
    return design, design.shaping_filter()


def _seat(design):
    """The values the stationary evaluation takes from a design: plant, weighting, fs."""
    return design.plant(), design.weighting, design.excitation.fs


@pytest.fixture(scope="module")
def record(at1x):
    """1800 s (+ 10 s transient) of base motion from the shaping filter, sampled exactly."""
    _, sf = at1x
    return sf.sample(1800.0 + TRANSIENT, FS, seed=7)


def _ky_loop(plant, k1, k2, f_c):
    """K y through a force lag, built independently: F_a = 2πf_c/(s + 2πf_c) (k1 y1 + k2 y2)."""
    ps = plant.to_statespace()
    body = control.ss(
        ps.A, ps.B, ps.C, ps.D, inputs=["qs", "qs_dot", "Fa"], outputs=["acc", "s", "y1", "y2"]
    )
    wc = 2 * math.pi * f_c
    lag = control.ss(
        [[-wc]], [[wc * k1, wc * k2]], [[1.0]], [[0.0, 0.0]], inputs=["y1", "y2"], outputs=["Fa"]
    )
    return control.interconnect([body, lag], inplist=["qs", "qs_dot"], outlist=["acc", "s"])


def test_passive_equals_the_frequency_domain_integral(at1x):
    """TFE and rms travel from ∫ |H|² S_fit df, without any state space of the loop."""
    design, sf = at1x
    res = stationary_passive(*_seat(design), sf)
    p = design.plant()
    f = np.geomspace(1e-3, 300.0, 60_000)
    s = 2j * np.pi * f
    h = np.array([p.C1 @ np.linalg.solve(si * np.eye(p.nx) - p.A, p.Bs) + p.D1s for si in s])
    x_base = sf.psd(f, "x")  # PSD of q_s; q̇_s = s q_s
    h_acc = h[:, 0, 0] + h[:, 0, 1] * s
    h_travel = h[:, 1, 0] + h[:, 1, 1] * s
    w2 = np.abs(weighting_response("Wd", f)) ** 2
    aw_seat = math.sqrt(np.trapezoid(np.abs(h_acc) ** 2 * x_base * w2, f))
    aw_base = math.sqrt(np.trapezoid(sf.psd(f, "a") * w2, f))
    travel = math.sqrt(np.trapezoid(np.abs(h_travel) ** 2 * x_base, f))
    assert res.stable and res.system == "passive" and res.anchors == "inertial"
    assert res.aw_seat == pytest.approx(aw_seat, rel=2e-4)
    assert res.aw_base == pytest.approx(aw_base, rel=2e-4)
    assert res.tfe == pytest.approx(aw_seat / aw_base, rel=2e-4)
    assert res.travel_rms == pytest.approx(travel, rel=2e-4)
    assert res.force_rms == 0.0
    # the body's own slowest mode sets the margin (not the filters)
    assert res.max_real_eig == pytest.approx(np.max(np.linalg.eigvals(p.A).real))


def test_passive_matches_the_synthesised_record(at1x):
    """Against design.simulate('passive') on the design's own record of the true spectrum.

    Measured: stationary TFE 1.1039, rms travel 1.381 mm; the 130 s record 1.1060, 1.376 mm
    (the stand-in was made so that its TFE is the paper's 1.104).
    """
    design, sf = at1x
    res = stationary_passive(*_seat(design), sf)
    sim = design.simulate("passive")
    assert res.tfe == pytest.approx(sim.tfe, rel=0.03)
    assert res.tfe == pytest.approx(1.104, rel=0.03)
    assert res.travel_rms == pytest.approx(sim.travel.rms, rel=0.03)


def test_passive_agrees_with_an_1800_s_run(at1x, record):
    """The CasADi closed loop (RK4, exact Wd) driven by the shaping filter's record.

    The statistical spread of an rms over 1800 s is about 1 % here (√(∫S²df/T)/∫S df of
    the travel and weighted accelerations), so 3 % is a 3 σ bound; TFE, a ratio of two
    correlated rms values, scatters less.
    """
    design, sf = at1x
    res = stationary_passive(*_seat(design), sf)
    sim = design.closed_loop("passive").simulate(
        record.displacement, record.velocity, record.acceleration, transient=TRANSIENT
    )
    assert sim.end_stop_contacts == 0  # the loop is linear over this record
    assert sim.tfe == pytest.approx(res.tfe, rel=0.03)
    assert sim.travel.rms == pytest.approx(res.travel_rms, rel=0.03)


@pytest.mark.parametrize(("k1", "k2"), KY)
def test_ky_agrees_with_an_1800_s_run(at1x, record, k1, k2):
    """An independently built K y loop (python-control, scipy lsim with FOH) on the record."""
    design, sf = at1x
    res = stationary_ky(*_seat(design), sf, k1, k2, bandwidth_hz=10.0)
    assert res.stable and res.max_real_eig < -1.0
    assert res.gains == (k1, k2)
    sys = _ky_loop(design.plant(), k1, k2, 10.0)
    assert np.max(np.linalg.eigvals(sys.A).real) == pytest.approx(res.max_real_eig, rel=1e-6)
    t = record.t
    _, y, _ = scipy.signal.lsim(
        (sys.A, sys.B, sys.C, sys.D), np.column_stack([record.displacement, record.velocity]), t
    )
    tfe = metrics.tfe(y[:, 0], record.acceleration, FS, axis="x", transient=TRANSIENT)
    travel = metrics.travel_stats(y[:, 1], FS, transient=TRANSIENT)
    assert tfe == pytest.approx(res.tfe, rel=0.03)
    assert travel.rms == pytest.approx(res.travel_rms, rel=0.03)
    assert travel.max < design.suspension.travel_limit


def test_ky_signs_against_a_stiffer_passive_seat(at1x):
    """k1 < 0 adds stiffness: K y (−5 kN/m, 0) with a fast lag is the seat with c_s + 5 kN/m."""
    design, sf = at1x
    ky = stationary_ky(*_seat(design), sf, -5000.0, 0.0, bandwidth_hz=1e4)
    stiff = replace(design, suspension=replace(design.suspension, cs=design.suspension.cs + 5000.0))
    ref = stationary_passive(*_seat(stiff), sf)
    assert ky.tfe == pytest.approx(ref.tfe, rel=1e-3)
    assert ky.travel_rms == pytest.approx(ref.travel_rms, rel=1e-3)
    # the force is k1 times the travel
    assert ky.force_rms == pytest.approx(5000.0 * ky.travel_rms, rel=1e-3)
    # and k2 < 0 on q̇1 is skyhook damping: it lowers TFE against k2 = 0
    sky = stationary_ky(*_seat(design), sf, 0.0, -1500.0)
    assert sky.tfe < stationary_passive(*_seat(design), sf).tfe


def test_state_feedback_of_the_ky_gain_is_ky(at1x):
    design, sf = at1x
    aug = design.augmented_plant(sf)
    k = aug.ky_gain(5000.0, -800.0)
    assert k.size == aug.n_states == len(aug.state_labels)
    a = stationary_state_feedback(*_seat(design), sf, k)
    b = stationary_ky(*_seat(design), sf, 5000.0, -800.0)
    assert a.tfe == pytest.approx(b.tfe, rel=1e-12)
    assert a.travel_rms == pytest.approx(b.travel_rms, rel=1e-12)


def test_unstable_loop_gives_nan_not_an_exception(at1x):
    """k1 above c_s makes the net stiffness negative: the seat diverges."""
    design, sf = at1x
    res = stationary_ky(*_seat(design), sf, design.suspension.cs + 5000.0, 0.0)
    assert not res.stable
    assert res.max_real_eig > 0
    assert math.isnan(res.tfe) and math.isnan(res.travel_rms)
    assert res.to_json()["tfe"] is None
    run = design.augmented_plant(sf).ky(design.suspension.cs + 5000.0, 0.0).time_domain(1, 10.0)
    assert math.isnan(run.tfe)


def test_results_as_plain_data(at1x):
    design, sf = at1x
    res = stationary_ky(*_seat(design), sf, 5000.0, -800.0)
    frame = res.to_frame()
    assert frame.loc[0, "k1_n_per_m"] == 5000.0
    assert frame.loc[0, "travel_rms_m"] == pytest.approx(res.travel_rms)
    data = res.to_json()
    assert data["system"] == "ky" and data["gains"] == [5000.0, -800.0]
    json.dumps(data)  # plain data


def test_bad_input_is_refused(at1x):
    design, sf = at1x
    with pytest.raises(InputError, match="K_full"):
        stationary_state_feedback(*_seat(design), sf, np.zeros(3))
    with pytest.raises(InputError, match="bandwidth_hz"):
        stationary_ky(*_seat(design), sf, 0.0, 0.0, bandwidth_hz=0.0)
    with pytest.raises(InputError, match="k1"):
        stationary_ky(*_seat(design), sf, math.inf, 0.0)
    with pytest.raises(InputError, match="shaping"):
        stationary_passive(*_seat(design), "AT1x")
