"""LQ baselines: optimality checks, physical limits, and the curve below every K y design."""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from workbench.compare import design_lq_curve
from workbench.errors import InputError
from workbench.lq import DEFAULT_R, lq_curve, lq_for_travel, lq_point
from workbench.studies import load_design


@pytest.fixture(scope="module")
def at1x(repo):
    design = load_design(repo / "designs" / "seat_x_AT1x.toml")
    sf = design.shaping_filter()
    return design, sf, lq_curve(design.augmented_plant(sf), design.name)


@pytest.fixture(scope="module")
def dense(at1x):
    """A denser, wider sweep (4 per decade) covering the travel of the stiffest K y designs."""
    design, sf, _ = at1x
    return lq_curve(design.augmented_plant(sf), design.name, weights=np.logspace(-1.0, 8.0, 37))


def test_riccati_cost_is_the_lyapunov_cost(at1x):
    """J from the Riccati solution (Bᵀ S B) and from the closed loop's covariance agree."""
    _, _, curve = at1x
    assert len(curve.points) >= 10
    riccati = np.array([p.riccati_cost for p in curve.points])
    np.testing.assert_allclose(curve.cost, riccati, rtol=1e-6)
    assert all(p.result.stable for p in curve.points)
    # the base weighting filter is outside the problem: no gain on it
    wd_base = [i for i, s in enumerate(curve.state_labels) if s.startswith("wd_base_")]
    assert np.all(curve.gains[:, wd_base] == 0)


def test_trade_off_is_monotonic_and_has_the_physical_limits(at1x):
    _, _, curve = at1x
    travel, tfe = curve.travel_rms_stationary, curve.tfe_stationary
    assert np.all(np.diff(travel) < 0)  # more weight on travel, less travel ...
    assert np.all(np.diff(tfe) > 0)  # ... bought with more seat vibration
    # ρ → ∞ locks the seat to its base: the seat moves with it, TFE → 1
    assert tfe[-1] == pytest.approx(1.0, abs=0.02)
    assert travel[-1] < 0.05 * travel[0]


def test_lq_gain_is_a_local_minimum_of_its_cost(at1x):
    """Seeded perturbations of K (1 % of each gain) never lower J (Lyapunov evaluation)."""
    design, sf, curve = at1x
    aug = curve.plant
    p = curve.points[6]
    k = np.array(p.gain)
    rng = np.random.default_rng(5)
    for _ in range(12):
        kk = k * (1 + 0.01 * rng.standard_normal(k.size))
        res = aug.state_feedback(kk).stationary()
        j = res.aw_seat**2 + p.weight * res.travel_rms**2 + p.r * res.command_rms**2
        assert j >= p.cost * (1 - 1e-9)


def _ky_grid(aug):
    """Stable K y designs on a signed-log grid as wide as the designs' Pareto bounds."""
    k1s = np.concatenate([-np.logspace(2, 6, 9), [0.0], np.logspace(2, np.log10(14500.0), 5)])
    k2s = np.concatenate([-np.logspace(1, 5, 9), [0.0], np.logspace(1, 4, 3)])
    out = []
    for k1 in k1s:
        for k2 in k2s:
            res = aug.ky(k1, k2).stationary()
            if res.stable:
                out.append(res)
    return out


def test_lq_lies_below_every_ky_design(dense):
    """State feedback is optimal over linear controllers for the modelled excitation.

    (a) Exactly, for every ρ of the sweep: J_LQ(ρ) ≤ E[a_w²] + ρ E[s²] + r E[u²] of each
    K y design (through the same 10 Hz lag). (b) At equal rms travel (the LQ curve
    interpolated in log travel): TFE_LQ ≤ TFE_Ky + 1 %. Measured on this grid (k1 from
    −1e6 to 1.45e4 N/m, k2 from −1e5 to 1e4 N s/m): the LQ TFE is at least 8 % below every
    K y design at the same rms travel, the closest ones at the stiff end (rms travel
    near 0.1 mm).
    """
    aug = dense.plant
    grid = _ky_grid(aug)
    assert len(grid) >= 150
    travel, tfe = dense.travel_rms_stationary, dense.tfe_stationary
    compared = 0
    for ky in grid:
        j_ky = ky.aw_seat**2 + dense.weights * ky.travel_rms**2 + dense.r * ky.command_rms**2
        assert np.all(dense.cost <= j_ky * (1 + 1e-9))
        if travel[-1] <= ky.travel_rms <= travel[0]:
            lq = np.interp(np.log(ky.travel_rms), np.log(travel[::-1]), tfe[::-1])
            assert lq <= ky.tfe * 1.01
            compared += 1
    assert compared >= 120


@pytest.mark.parametrize(("k1", "k2"), [(5000.0, -800.0), (-3000.0, -1500.0)])
def test_lq_at_the_same_travel_as_ky(at1x, k1, k2):
    """At exactly equal rms travel: E[a_w²] + r E[u²] of LQ is at most that of K y."""
    _, _, curve = at1x
    aug = curve.plant
    ky = aug.ky(k1, k2).stationary()
    lq = lq_for_travel(aug, ky.travel_rms)
    assert lq.result.travel_rms == pytest.approx(ky.travel_rms, rel=1e-5)
    r = lq.r
    assert lq.result.aw_seat**2 + r * lq.result.command_rms**2 <= (
        ky.aw_seat**2 + r * ky.command_rms**2
    )
    assert lq.result.tfe < ky.tfe


def test_lq_beats_passive_at_the_passive_travel(at1x):
    """Passive is K y with k1 = k2 = 0 (u = 0): LQ at its rms travel has E[a_w²] + r E[u²]
    at most the passive E[a_w²]. Measured: TFE 0.576 against the passive 1.104 at 1.38 mm.
    """
    design, sf, curve = at1x
    passive = design.augmented_plant(sf, None).passive().stationary()
    lq = lq_for_travel(curve.plant, passive.travel_rms)
    assert lq.result.aw_seat**2 + lq.r * lq.result.command_rms**2 <= passive.aw_seat**2
    assert lq.result.tfe < passive.tfe


def test_time_domain_agrees_with_stationary(at1x):
    """1800 s seeded white-noise runs through the shaping filter (3 % ≈ 3 σ of an rms)."""
    design, sf, curve = at1x
    two = lq_curve(curve.plant, design.name, weights=curve.weights[[4, 8]])
    two = two.with_time_domain(3, 1800.0)
    run = two.runs
    assert run.rows == (0, 1) and run.duration == 1800.0 and run.fs == design.excitation.fs
    for i in range(2):
        assert run.tfe[i] == pytest.approx(two.tfe_stationary[i], rel=0.03)
        assert run.travel_rms[i] == pytest.approx(two.travel_rms_stationary[i], rel=0.03)
        # a Gaussian record of 900 000 samples peaks at a few rms
        assert 3.0 < run.travel_max[i] / run.travel_rms[i] < 6.0
    points = two.to_json()["points"]
    assert [p["travel"] for p in points] == list(run.travel_max)
    assert [p["tfe"] for p in points] == list(run.tfe)
    # one row alone gives the same numbers (same seed)
    one = curve.time_domain(seed=3, duration=1800.0, rows=[8])
    assert one.tfe[0] == pytest.approx(run.tfe[1], rel=1e-9)


def test_curve_as_plain_data(at1x):
    _, _, curve = at1x
    frame = curve.to_frame()
    assert len(frame) == len(curve.points)
    assert frame.travel_rms_stationary_m.iloc[0] == curve.travel_rms_stationary[0]
    assert "K_actuator_F" in frame.columns
    data = curve.to_json()
    json.dumps(data)  # plain data
    assert data["r_per_kg2"] == DEFAULT_R and data["bandwidth_hz"] == 10.0
    assert len(data["points"]) == len(curve.points)
    assert data["points"][0]["travel"] is None  # no maximum without a time-domain run
    assert len(data["points"][0]["K"]) == len(curve.state_labels)


def test_bad_input_is_refused(at1x):
    design, sf, curve = at1x
    with pytest.raises(InputError, match="weights"):
        lq_curve(design.augmented_plant(sf), design.name, weights=[10.0, -1.0])
    with pytest.raises(InputError, match="r ="):
        lq_point(curve.plant, 10.0, r=0.0)
    with pytest.raises(InputError, match="force command"):
        lq_point(design.augmented_plant(sf, None), 10.0)
    with pytest.raises(InputError, match="outside the LQ range"):
        lq_for_travel(curve.plant, 10.0)  # 10 m rms
    # a record's LQ curve is designed on the shaping filter fitted to its Welch PSD
    # (tests/test_record_input.py); a record that is not there is named
    record = replace(
        design, excitation=replace(design.excitation, spectrum=None, record=Path("x.csv"))
    )
    with pytest.raises(InputError, match="x.csv: cannot read record"):
        design_lq_curve(record)
    assert math.isfinite(curve.points[0].result.tfe)
