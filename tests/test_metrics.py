"""Tests of workbench.metrics against closed forms and known filters.

Sources of the numbers:
- weighted rms of a sine: |W(f)| A / √2 with |W| from ISO 2631-1 Table 3
  (docs/science.md §3) or the Annex A formula;
- VDV of a sine over whole periods: ∫₀ᵀ A⁴ sin⁴ ωt dt = 3 A⁴ T / 8 (mean of sin⁴ is
  3/8), so VDV = A (3T/8)^(1/4);
- travel of a sine: max = A, peak-to-peak = 2A, rms = A/√2;
- H1 of white noise through a known digital resonance: its |H| from scipy.signal.freqz;
  coherence with independent output noise of variance σ²: |H|² / (|H|² + σ²).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from workbench.errors import InputError
from workbench.metrics import (
    Transmissibility,
    TravelStats,
    default_nperseg,
    tfe,
    transmissibility,
    travel,
    travel_stats,
    vdv,
    weighted_rms,
)
from workbench.weighting import weighting_response


def sine(f: float, amplitude: float, duration: float, fs: float) -> np.ndarray:
    t = np.arange(int(round(duration * fs))) / fs
    return amplitude * np.sin(2 * np.pi * f * t)


FS = 500.0


# ---------------------------------------------------------------- TFE and weighted rms


def test_tfe_of_identical_signals_is_one() -> None:
    base = np.random.default_rng(1).standard_normal(int(60 * FS))
    assert tfe(base, base.copy(), FS) == pytest.approx(1.0, abs=1e-12)
    assert tfe(base, base.copy(), FS, axis="z", transient=5.0) == pytest.approx(1.0, abs=1e-12)


def test_tfe_of_half_the_signal_is_one_half() -> None:
    base = np.random.default_rng(2).standard_normal(int(60 * FS))
    assert tfe(0.5 * base, base, FS, transient=2.0) == pytest.approx(0.5, rel=1e-12)


@pytest.mark.parametrize(("f", "amplitude"), [(0.8, 1.0), (2.0, 0.3), (6.3, 2.5)])
def test_weighted_rms_of_a_sine(f: float, amplitude: float) -> None:
    # 10 s transient dropped, then 40 s of whole periods.
    a = sine(f, amplitude, 50.0, FS)
    expected = abs(weighting_response("Wd", f)) * amplitude / math.sqrt(2)
    assert weighted_rms(a, FS, "Wd", transient=10.0) == pytest.approx(expected, rel=2e-3)


@pytest.mark.parametrize(("axis", "w_seat", "w_base"), [("x", 0.512, 1.011), ("z", 0.967, 0.482)])
def test_tfe_uses_the_axis_weighting(axis: str, w_seat: float, w_base: float) -> None:
    # Seat at 4 Hz, base at 1 Hz, same amplitude: TFE is the ratio of the Table 3
    # factors of the axis' weighting (Wd for x, Wk for z), to their 3 printed digits.
    seat, base = sine(4.0, 1.0, 40.0, FS), sine(1.0, 1.0, 40.0, FS)
    assert tfe(seat, base, FS, axis=axis, transient=10.0) == pytest.approx(
        w_seat / w_base, rel=2e-3
    )


def test_tfe_weighting_overrides_axis() -> None:
    seat, base = sine(4.0, 1.0, 40.0, FS), sine(1.0, 1.0, 40.0, FS)
    assert tfe(seat, base, FS, axis="x", weighting="Wk", transient=10.0) == pytest.approx(
        tfe(seat, base, FS, axis="z", transient=10.0), rel=1e-12
    )


def test_tfe_input_checks() -> None:
    base = np.ones(1000)
    with pytest.raises(InputError, match="999 samples.*1000"):
        tfe(base[:999], base, FS)
    with pytest.raises(InputError, match="non-finite.*sample 3"):
        tfe(np.array([0, 1, 2, np.inf, 4.0]), np.zeros(5), FS)
    with pytest.raises(InputError, match="transient=3 s.*record"):
        tfe(base, base, FS, transient=3.0)
    with pytest.raises(InputError, match="zero"):
        tfe(base, np.zeros(1000), FS)
    with pytest.raises(InputError, match="axis"):
        tfe(base, base, FS, axis="w")


def test_weighted_rms_input_checks() -> None:
    with pytest.raises(InputError, match="transient=-1"):
        weighted_rms(np.zeros(100), FS, "Wd", transient=-1.0)
    with pytest.raises(InputError, match="empty"):
        weighted_rms(np.array([]), FS, "Wd")
    with pytest.raises(InputError, match="fs=0"):
        weighted_rms(np.zeros(100), 0.0, "Wd")
    with pytest.raises(InputError, match="Wk, Wd, Wc, We, Wj, Wf, Wb"):
        weighted_rms(np.zeros(100), FS, "Wq")


# ------------------------------------------------------------------------------- VDV


@pytest.mark.parametrize(("amplitude", "f", "duration"), [(1.0, 1.0, 60.0), (2.3, 3.5, 20.0)])
def test_vdv_of_a_sine_closed_form(amplitude: float, f: float, duration: float) -> None:
    a = sine(f, amplitude, duration, FS)
    assert vdv(a, FS) == pytest.approx(amplitude * (3 * duration / 8) ** 0.25, rel=1e-9)


def test_weighted_vdv_of_a_sine() -> None:
    a = sine(2.0, 1.5, 70.0, FS)
    w = abs(weighting_response("Wk", 2.0))
    expected = w * 1.5 * (3 * 60.0 / 8) ** 0.25  # 10 s transient dropped
    assert vdv(a, FS, name="Wk", transient=10.0) == pytest.approx(expected, rel=2e-3)


def test_vdv_input_checks() -> None:
    with pytest.raises(InputError, match="transient"):
        vdv(np.ones(10), FS, transient=1.0)
    with pytest.raises(InputError, match="1-D"):
        vdv(np.ones((2, 5)), FS)


# ---------------------------------------------------------------------------- travel


def test_travel_kinds_of_a_sine() -> None:
    amplitude, fs = 0.012, 100.0  # 1 Hz at 100 Hz: the peaks are samples
    d = sine(1.0, amplitude, 10.0, fs)
    assert travel(d) == pytest.approx(amplitude, rel=1e-12)
    assert travel(d, "max") == pytest.approx(amplitude, rel=1e-12)
    assert travel(d, "peak_to_peak") == pytest.approx(2 * amplitude, rel=1e-12)
    assert travel(d, "rms") == pytest.approx(amplitude / math.sqrt(2), rel=1e-12)
    stats = travel_stats(d)
    assert isinstance(stats, TravelStats)
    assert (stats.max, stats.peak_to_peak) == pytest.approx((amplitude, 2 * amplitude))
    assert stats.to_json()["rms"] == pytest.approx(amplitude / math.sqrt(2))
    assert list(stats.to_frame().columns) == ["max_m", "peak_to_peak_m", "rms_m"]


def test_travel_of_an_offset_sine() -> None:
    # q1 - qs = c + A sin: max |.| = c + A, peak-to-peak 2A, rms sqrt(c² + A²/2).
    amplitude, offset = 0.010, 0.004
    d = offset + sine(1.0, amplitude, 10.0, 100.0)
    stats = travel_stats(d)
    assert stats.max == pytest.approx(offset + amplitude, rel=1e-12)
    assert stats.peak_to_peak == pytest.approx(2 * amplitude, rel=1e-12)
    assert stats.rms == pytest.approx(math.sqrt(offset**2 + amplitude**2 / 2), rel=1e-12)


def test_travel_excludes_the_transient() -> None:
    fs = 100.0
    d = sine(1.0, 0.01, 10.0, fs)
    d[:150] += 0.5  # a start-up excursion inside the first 1.5 s
    assert travel(d, fs=fs) == pytest.approx(0.51, rel=1e-9)
    assert travel(d, fs=fs, transient=1.5) == pytest.approx(0.01, rel=1e-12)
    assert travel(d, "peak_to_peak", fs=fs, transient=1.5) == pytest.approx(0.02, rel=1e-12)


def test_travel_input_checks() -> None:
    with pytest.raises(InputError, match="kind='mean'.*max, peak_to_peak, rms"):
        travel(np.zeros(10), "mean")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="needs the sample rate"):
        travel(np.zeros(10), transient=1.0)
    with pytest.raises(InputError, match="non-finite"):
        travel(np.array([0.0, np.nan]))
    with pytest.raises(InputError, match="not shorter than the record"):
        travel_stats(np.zeros(100), fs=10.0, transient=10.0)


# ------------------------------------------------------------------ transmissibility

FS_H1 = 200.0


def _resonance() -> tuple[np.ndarray, np.ndarray]:
    # Base-excitation transmissibility of a 3 Hz, Q = 5 oscillator, digital (bilinear).
    w0, q = 2 * np.pi * 3.0, 5.0
    return scipy.signal.bilinear([w0 / q, w0**2], [1, w0 / q, w0**2], FS_H1)


@pytest.fixture(scope="module")
def excited() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    b, a = _resonance()
    rng = np.random.default_rng(7)
    x = rng.standard_normal(int(300 * FS_H1))
    y = scipy.signal.lfilter(b, a, x)
    noise = 0.5 * rng.standard_normal(x.size)
    return x, y, noise, np.array([0.5])


def test_h1_matches_the_filter_where_coherent(excited) -> None:
    x, y, _, _ = excited
    h = transmissibility(x, y, FS_H1)
    assert isinstance(h, Transmissibility)
    assert h.nperseg == 4096 and h.n_averages == 28
    b, a = _resonance()
    _, ref = scipy.signal.freqz(b, a, worN=h.f, fs=FS_H1)
    band = (h.f > 0) & (h.f <= 50.0)
    assert np.all(h.coherence[band & (h.f >= 0.2)] > 0.98)  # noiseless: ~1
    ok = band & (h.coherence > 0.9)
    assert ok.sum() > 900
    np.testing.assert_allclose(h.h1[ok], np.abs(ref[ok]), rtol=3e-2)
    phase_err = np.angle(np.exp(1j * (h.phase[ok] - np.angle(ref[ok]))))
    assert np.max(np.abs(phase_err)) < 0.05
    assert np.isnan(h.h1[0])  # no input power at 0 Hz after the mean is removed


def test_coherence_drops_with_independent_noise(excited) -> None:
    x, y, noise, (sigma,) = excited
    h = transmissibility(x, y + noise, FS_H1)
    b, a = _resonance()
    _, ref = scipy.signal.freqz(b, a, worN=h.f, fs=FS_H1)
    theory = np.abs(ref) ** 2 / (np.abs(ref) ** 2 + sigma**2)
    band = (h.f >= 0.2) & (h.f <= 10.0)
    assert np.median(np.abs(h.coherence[band] - theory[band])) < 0.05
    above = (h.f >= 5.0) & (h.f <= 10.0)  # |H| < σ there: coherence well below 1
    assert np.mean(h.coherence[above]) < 0.5
    # H1 is not biased by output noise: still right where the coherence is high.
    good = band & (theory > 0.9)
    assert np.median(np.abs(h.h1[good] / np.abs(ref[good]) - 1)) < 0.03


def test_transmissibility_table_and_options(excited) -> None:
    x, y, _, _ = excited
    h = transmissibility(x, y, FS_H1, nperseg=1024, transient=10.0)
    assert h.nperseg == 1024 and h.f[1] == pytest.approx(FS_H1 / 1024)
    frame = h.to_frame()
    assert list(frame.columns) == ["f_Hz", "h1", "phase_rad", "coherence"]
    assert len(frame) == 513
    data = h.to_json()
    assert data["h1"][0] is None and data["nperseg"] == 1024


def test_default_nperseg() -> None:
    assert default_nperseg(60_000, 200.0) == 4096  # 20.48 s, the power of 2 nearest 20 s
    assert default_nperseg(600_000, 1000.0) == 16384
    n = 4000  # too short for 8 averages of 4096: halved to 512 (14 averages)
    seg = default_nperseg(n, 200.0)
    assert seg == 512 and 1 + (n - seg) // (seg // 2) >= 8


def test_transmissibility_input_checks() -> None:
    x = np.random.default_rng(3).standard_normal(2000)
    with pytest.raises(InputError, match="2000 samples.*1999"):
        transmissibility(x, x[:-1], FS_H1)
    with pytest.raises(InputError, match="nperseg=4096"):
        transmissibility(x, x, FS_H1, nperseg=4096)
    with pytest.raises(InputError, match="integer"):
        transmissibility(x, x, FS_H1, nperseg=256.0)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="transient=20 s"):
        transmissibility(x, x, FS_H1, transient=20.0)
    y = x.copy()
    y[10] = np.nan
    with pytest.raises(InputError, match="seat_acc.*sample 10"):
        transmissibility(x, y, FS_H1)


# -- the whole ISO 2631-1 picture (clauses 6.2.1, 6.3) against hand calculation ----------
def _sine(amplitude, f, fs=2000.0, seconds=20.0):
    t = np.arange(int(seconds * fs)) / fs
    return t, amplitude * np.sin(2 * np.pi * f * t)


def test_vdv_mtvv_and_crest_factor_of_a_sine():
    """a = A sin(ωt) over whole periods: VDV = (3 A⁴ T / 8)^¼, MTVV = A/√2 (every 1 s
    window holds whole periods), crest factor √2."""
    from workbench.metrics import crest_factor, mtvv

    fs, A, T = 2000.0, 1.3, 20.0
    _, a = _sine(A, 4.0, fs, T)
    assert vdv(a, fs) == pytest.approx((3 * A**4 * T / 8) ** 0.25, rel=1e-9)
    assert mtvv(a, fs) == pytest.approx(A / np.sqrt(2), rel=1e-9)
    assert crest_factor(a, fs) == pytest.approx(np.sqrt(2), rel=1e-6)


def test_vdv_and_mtvv_of_a_sum_of_sines():
    """A sin(2π 2t) + B sin(2π 5t): mean a⁴ = 3(A⁴ + B⁴)/8 + 3 A² B²/2 (the cross terms
    of different frequencies average out), mean a² = (A² + B²)/2 in every 1 s window."""
    from workbench.metrics import mtvv

    fs, A, B, T = 2000.0, 0.8, 0.5, 10.0
    t = np.arange(int(T * fs)) / fs
    a = A * np.sin(2 * np.pi * 2 * t) + B * np.sin(2 * np.pi * 5 * t)
    mean4 = 3 * (A**4 + B**4) / 8 + 3 * A**2 * B**2 / 2
    assert vdv(a, fs) == pytest.approx((mean4 * T) ** 0.25, rel=1e-9)
    assert mtvv(a, fs) == pytest.approx(np.sqrt((A**2 + B**2) / 2), rel=1e-9)


def test_vdv_mtvv_and_crest_factor_of_a_half_sine_shock():
    """A half-sine of peak P and length D in a silent record of length T:
    VDV = (3 P⁴ D / 8)^¼, MTVV = P √(D / (2 τ)) (τ = 1 s ≥ D), crest = P / √(P² D / (2T))."""
    from workbench.metrics import crest_factor, mtvv

    fs, P, D, T = 2000.0, 4.0, 0.25, 10.0
    a = np.zeros(int(T * fs))
    k = np.arange(int(D * fs))
    a[5000 : 5000 + k.size] = P * np.sin(np.pi * k / (D * fs))
    assert vdv(a, fs) == pytest.approx((3 * P**4 * D / 8) ** 0.25, rel=1e-9)
    assert mtvv(a, fs) == pytest.approx(P * np.sqrt(D / 2), rel=1e-6)
    assert crest_factor(a, fs) == pytest.approx(P / np.sqrt(P**2 * D / (2 * T)), rel=1e-3)


def test_the_crest_factor_rule_of_the_iso_picture():
    """A sine is judged by a_w alone; the same sine with a shock of 25 times its amplitude
    (crest factor above 9) asks for MTVV and VDV besides a_w (clause 6.2.1)."""
    from workbench.metrics import iso_picture

    fs = 500.0
    t, a = _sine(0.2, 4.0, fs, 30.0)
    calm = iso_picture(a, a, fs, "Wd", transient=2.0)
    assert not calm["crest_factor_high"] and not calm["vdv_aw_high"]
    assert calm["vdv_ratio"] == pytest.approx(1.0) and calm["mtvv_ratio"] == pytest.approx(1.0)
    assert "basic method" in calm["iso_rule"]
    shock = a.copy()
    i = int(15 * fs)
    shock[i : i + 50] += 5.0 * np.sin(np.pi * np.arange(50) / 50)
    hit = iso_picture(shock, a, fs, "Wd", transient=2.0)
    assert hit["crest_factor"] > 9 and hit["crest_factor_high"]
    assert hit["peak_acceleration"] == pytest.approx(np.abs(shock[int(2 * fs) :]).max())
    assert hit["vdv_ratio"] > 1.5 and "MTVV and VDV" in hit["iso_rule"]
