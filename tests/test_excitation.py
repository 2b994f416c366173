"""Tests of workbench.excitation: spectra, synthesis, drift-free integration, records, bands.

Reference numbers come from closed forms computed here independently of the module
(power-law and Gaussian integrals via scipy.stats, the Butterworth pole formula),
from IEC 61260-1 / ISO 2631-1 band tables, from scipy.signal.lsim as an independent
first-order-hold simulator, and from the FFT of the synthesised records.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.signal
from scipy.integrate import cumulative_trapezoid
from scipy.stats import norm

from workbench.errors import InputError
from workbench.excitation import (
    STANDARD_GRAVITY,
    Spectrum,
    band_edges,
    band_power,
    highpass_state_space,
    integrate,
    load_acceleration_csv,
    load_spectrum_csv,
    psd_comparison,
    synthesize,
    third_octave_bands,
)

FS = 200.0
GAUSS = Spectrum.gaussian(1.5, 0.6)  # the probe spectrum of docs/science.md §2
BAND = Spectrum.band(0.8, 8.0, f_peak=2.5, peak_gain=4.0, peak_q=2.0)  # rail-like, broad


def butterworth_highpass(w: np.ndarray, wc: float, n: int) -> np.ndarray:
    """H_hp(jω) = (jω)^n / Π (jω − p_k), p_k = ωc exp(jπ(2k + n − 1)/(2n)), k = 1..n."""
    k = np.arange(1, n + 1)
    poles = wc * np.exp(1j * np.pi * (2 * k + n - 1) / (2 * n))
    s = 1j * np.asarray(w, dtype=float)
    return s**n / np.prod(s[..., None] - poles, axis=-1)


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ---------------------------------------------------------------------------------------
# spectra
# ---------------------------------------------------------------------------------------
def test_table_interpolates_log_log_and_is_zero_outside() -> None:
    s = Spectrum.from_table([1.0, 10.0, 20.0], [1e-2, 1e-4, 0.0])
    # power law through (1, 1e-2) and (10, 1e-4): S = 1e-2 f^-2
    f = np.array([1.0, 2.0, 10**0.5, 5.0, 10.0])
    np.testing.assert_allclose(s.psd(f), 1e-2 * f**-2, rtol=1e-12)
    # a segment ending at zero PSD is linear
    np.testing.assert_allclose(s.psd(15.0), 0.5e-4, rtol=1e-12)
    np.testing.assert_array_equal(s.psd([0.5, 0.999, 20.001, 100.0]), 0.0)


def test_table_mean_square_is_the_exact_integral() -> None:
    s = Spectrum.from_table([1.0, 10.0], [1e-2, 1e-4])  # S = 1e-2 f^-2
    assert s.mean_square() == pytest.approx(1e-2 * (1 - 0.1), rel=1e-12)
    assert s.mean_square(2.0, 5.0) == pytest.approx(1e-2 * (1 / 2 - 1 / 5), rel=1e-12)
    inv = Spectrum.from_table([1.0, 10.0], [1.0, 0.1])  # S = 1/f, the α = −1 case
    assert inv.mean_square() == pytest.approx(math.log(10.0), rel=1e-9)
    assert inv.rms(0.0, 100.0) == pytest.approx(math.sqrt(math.log(10.0)), rel=1e-9)


def test_gaussian_is_normalised_to_its_rms() -> None:
    s = Spectrum.gaussian(1.5, 0.6, rms=0.7)
    f = np.linspace(0.0, 10.0, 200_001)
    assert np.trapezoid(s.psd(f), f) == pytest.approx(0.49, rel=1e-8)
    assert s.psd(-1.0) == 0.0
    # share of the power within f0 ± σ of a normal density truncated at f = 0
    share = (norm.cdf(1) - norm.cdf(-1)) / (1 - norm.cdf(-1.5 / 0.6))
    assert s.mean_square(0.9, 2.1) == pytest.approx(0.49 * share, rel=1e-12)


def test_band_shape_slopes_peak_and_normalisation() -> None:
    s = Spectrum.band(1.0, 10.0, rms=2.0, order_low=2, order_high=3)
    f = np.geomspace(1e-4, 1e4, 400_001)
    assert np.trapezoid(s.psd(f), f) == pytest.approx(4.0, rel=1e-6)
    # second order below f_low: PSD ∝ f^4 (40 dB/decade); third order above: f^-6
    assert math.log10(s.psd(0.01) / s.psd(0.001)) == pytest.approx(4.0, abs=1e-3)
    assert math.log10(s.psd(1e3) / s.psd(1e4)) == pytest.approx(6.0, abs=1e-3)
    # the peak multiplies the PSD by peak_gain at f_peak and leaves it alone far away
    plain = Spectrum.band(1.0, 10.0)
    peaked = Spectrum.band(1.0, 10.0, f_peak=3.0, peak_gain=5.0, peak_q=4.0)
    ratio = (peaked.psd(3.0) / peaked.scale) / (plain.psd(3.0) / plain.scale)
    assert ratio == pytest.approx(5.0, rel=1e-12)
    far = (peaked.psd(0.05) / peaked.scale) / (plain.psd(0.05) / plain.scale)
    assert far == pytest.approx(1.0, abs=1e-3)
    assert peaked.rms() == pytest.approx(1.0, rel=1e-9)
    with pytest.raises(InputError, match="need f_peak"):
        Spectrum.band(1.0, 10.0, peak_gain=3.0)


def test_sum_weights_are_mean_squares_of_unit_shapes() -> None:
    s = Spectrum.sum([(0.8, GAUSS), (0.2, BAND)])
    f = np.linspace(0.1, 30.0, 50)
    np.testing.assert_allclose(s.psd(f), 0.8 * GAUSS.psd(f) + 0.2 * BAND.psd(f), rtol=1e-14)
    assert s.mean_square() == pytest.approx(1.0, rel=1e-9)
    assert s.scaled(0.5).mean_square() == pytest.approx(0.25, rel=1e-9)
    with pytest.raises(InputError, match="weight"):
        Spectrum.sum([(-1.0, GAUSS)])


def test_from_spec_builds_every_form(tmp_path: Path) -> None:
    (tmp_path / "spectra").mkdir()
    write(tmp_path / "spectra" / "AT1x.csv", "f_hz,psd_m2s4_per_hz\n0.5,0.1\n2,0.4\n8,0.01\n")
    g = Spectrum.from_spec({"shape": "gaussian", "f0": 1.5, "sigma": 0.6})
    np.testing.assert_allclose(g.psd([1.0, 2.0]), GAUSS.psd([1.0, 2.0]), rtol=1e-14)
    b = Spectrum.from_spec(
        {"shape": "band", "f_low": 0.8, "f_high": 8, "f_peak": 2.5, "peak_gain": 4, "peak_q": 2}
    )
    np.testing.assert_allclose(b.psd([1.0, 5.0]), BAND.psd([1.0, 5.0]), rtol=1e-12)
    t = Spectrum.from_spec({"file": "spectra/AT1x.csv", "rms": 0.5}, base_dir=tmp_path)
    assert t.kind == "table" and t.name == "AT1x"
    assert t.rms() == pytest.approx(0.5, rel=1e-12)
    s = Spectrum.from_spec(
        {
            "shape": "sum",
            "terms": [
                {"weight": 0.7, "shape": "gaussian", "f0": 1.5, "sigma": 0.6},
                {"weight": 0.3, "file": "spectra/AT1x.csv", "rms": 1.0},
            ],
            "rms": 2.0,
            "name": "mix",
        },
        source="designs/x.toml [excitation.spectrum]",
        base_dir=tmp_path,
    )
    assert s.name == "mix" and s.rms() == pytest.approx(2.0, rel=1e-9)
    # the resolved spec rebuilds the same spectrum
    for spec in (g, b, t, s):
        again = Spectrum.from_spec(json.loads(spec.to_json()))
        f = np.geomspace(0.3, 30.0, 40)
        np.testing.assert_allclose(again.psd(f), spec.psd(f), rtol=1e-9)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"shape": "lorentz", "f0": 1.0}, "shape = 'lorentz'"),
        ({"shape": "gaussian", "f0": 1.5, "sigma": 0.6, "sgima": 1}, "unknown key 'sgima'"),
        ({"shape": "gaussian", "f0": 1.5}, "missing key 'sigma'"),
        ({"shape": "gaussian", "f0": "1.5", "sigma": 0.6}, "f0 = '1.5'"),
        ({"shape": "gaussian", "f0": 1.5, "sigma": -0.6}, "sigma = -0.6"),
        ({"shape": "band", "f_low": 8.0, "f_high": 1.0}, "f_high"),
        ({"shape": "band", "f_low": 1.0, "f_high": 8.0, "peak_gain": 2}, "'peak_gain' needs"),
        ({"shape": "sum", "terms": [{"shape": "gaussian", "f0": 1, "sigma": 1}]}, "'weight'"),
        ({"file": "nowhere.csv"}, "nowhere.csv"),
        ({"file": "spectra/AT1x.csv", "level": 2}, "unknown key 'level'"),
        ({"f0": 1.5}, "expected a key 'shape'"),
    ],
)
def test_from_spec_refuses_bad_tables(spec: dict, match: str, tmp_path: Path) -> None:
    with pytest.raises(InputError, match=match) as err:
        Spectrum.from_spec(spec, source="designs/x.toml [excitation]", base_dir=tmp_path)
    assert "designs/x.toml" in str(err.value) or "nowhere.csv" in str(err.value)


def test_load_spectrum_csv(tmp_path: Path) -> None:
    path = write(tmp_path / "RV1x.csv", "f_hz, psd_m2s4_per_hz, note\n1,1e-2,a\n10,1e-4,b\n\n")
    s = load_spectrum_csv(path)
    assert s.name == "RV1x" and s.source == str(path)
    assert s.psd(10**0.5) == pytest.approx(1e-3, rel=1e-12)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("f,psd_m2s4_per_hz\n1,1\n2,1\n", "missing column 'f_hz'"),
        ("f_hz,psd\n1,1\n2,1\n", "missing column 'psd_m2s4_per_hz'"),
        ("f_hz,psd_m2s4_per_hz\n1,1\n2,x\n", "'psd_m2s4_per_hz', line 3: 'x'"),
        ("f_hz,psd_m2s4_per_hz\n1,1\n2,nan\n", "line 3"),
        ("f_hz,psd_m2s4_per_hz\n1,1\n3,1\n2,1\n", "'f_hz', line 4: 2.0 Hz after 3.0 Hz"),
        ("f_hz,psd_m2s4_per_hz\n1,1\n2,-1\n", "line 3: -1.0; expected a PSD >= 0"),
        ("f_hz,psd_m2s4_per_hz\n1,1\n", "expected at least 2"),
        ("", "empty"),
    ],
)
def test_load_spectrum_csv_refuses(text: str, match: str, tmp_path: Path) -> None:
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(InputError, match=match) as err:
        load_spectrum_csv(path)
    assert str(path) in str(err.value)


def test_load_spectrum_csv_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="file not found") as err:
        load_spectrum_csv(tmp_path / "AT9x.csv")
    assert "AT9x.csv" in str(err.value)


# ---------------------------------------------------------------------------------------
# synthesis
# ---------------------------------------------------------------------------------------
def third_octave_power_gaussian(centres: np.ndarray, f0: float, sigma: float) -> np.ndarray:
    """Band powers of a unit-power Gaussian truncated at 0, from the normal CDF."""
    lo, hi = band_edges(centres)
    return (norm.cdf(hi, f0, sigma) - norm.cdf(lo, f0, sigma)) / norm.sf(0.0, f0, sigma)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("spectrum", [GAUSS, BAND], ids=["gaussian", "band"])
def test_synthesis_matches_target_in_third_octave_bands(spectrum: Spectrum, seed: int) -> None:
    acc = synthesize(spectrum, 180.0, FS, rms=1.0, seed=seed)
    comp = psd_comparison(acc, FS, spectrum)
    assert comp.in_95.sum() >= 7
    assert comp.coverage > 0.99  # the Gaussian puts 0.3 % below the 0.1 Hz band
    # the requirement is ±1 dB; this estimate of a synthesised record is exact up to the
    # 8-point bin average and the band-edge interpolation, so hold it far tighter
    assert comp.max_error_db_95() < 0.01
    frame = comp.to_frame()
    assert list(frame["centre_hz"]) == list(comp.centres) and frame["in_95"].sum() > 0


def test_95_percent_bands_of_the_gaussian() -> None:
    acc = synthesize(GAUSS, 180.0, FS, rms=1.0, seed=4)
    comp = psd_comparison(acc, FS, GAUSS)
    power = third_octave_power_gaussian(comp.centres, 1.5, 0.6)
    np.testing.assert_allclose(comp.target * (comp.upper - comp.lower), power, atol=1e-12)
    # smallest set of bands, largest first, that holds 95 % of the compared power
    order = np.argsort(-power)
    k = int(np.argmax(np.cumsum(power[order]) >= 0.95 * power.sum())) + 1
    assert set(comp.centres[comp.in_95]) == set(comp.centres[order[:k]])
    assert set(comp.centres[comp.in_95]) == {0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5}


def test_comparison_detects_a_wrong_spectrum() -> None:
    acc = synthesize(GAUSS, 180.0, FS, rms=1.0, seed=0)
    assert psd_comparison(acc, FS, Spectrum.gaussian(1.8, 0.6)).max_error_db_95() > 1.0
    assert psd_comparison(2 * acc, FS, GAUSS).max_error_db_95() == pytest.approx(
        20 * math.log10(2), abs=0.01
    )


@pytest.mark.parametrize("seed", [0, 1])
def test_hann_welch_on_a_long_record_within_one_db(seed: int) -> None:
    acc = synthesize(GAUSS, 600.0, FS, rms=1.0, seed=seed)
    comp = psd_comparison(acc, FS, GAUSS, window="hann", nperseg=acc.size // 4)
    assert comp.window == "hann" and comp.nperseg == acc.size // 4
    assert comp.max_error_db_95() < 1.0


def test_periodogram_equals_bin_power() -> None:
    n_s, fs = 120.0, 50.0
    acc = synthesize(GAUSS, n_s, fs, rms=None, seed=7)
    n = acc.size
    df = fs / n
    pk = 2.0 * np.abs(np.fft.rfft(acc)) ** 2 / n**2  # mean square of each cosine
    k = np.arange(1, n // 2)
    lo, hi = (k - 0.5) * df, (k + 0.5) * df
    exact = (norm.cdf(hi, 1.5, 0.6) - norm.cdf(lo, 1.5, 0.6)) / norm.sf(0.0, 1.5, 0.6)
    strong = exact > 1e-3 * exact.max()
    np.testing.assert_allclose(pk[k][strong], exact[strong], rtol=1e-5)
    # the record holds all power but the bin [0, Δf/2) (and nothing is above fs/2)
    lost = (norm.cdf(df / 2, 1.5, 0.6) - norm.cdf(0.0, 1.5, 0.6)) / norm.sf(0.0, 1.5, 0.6)
    assert np.mean(acc**2) == pytest.approx(1.0 - lost, rel=1e-7)


def test_rms_seed_and_band() -> None:
    a = synthesize(BAND, 60.0, FS, rms=0.37, seed=11)
    assert a.size == 12_000
    assert math.sqrt(np.mean(a**2)) == pytest.approx(0.37, rel=1e-13)
    assert abs(a.mean()) < 1e-12
    np.testing.assert_array_equal(a, synthesize(BAND, 60.0, FS, rms=0.37, seed=11))
    other = synthesize(BAND, 60.0, FS, rms=0.37, seed=12)
    assert not np.allclose(a, other)
    assert abs(np.corrcoef(a, other)[0, 1]) < 0.1
    cut = synthesize(BAND, 60.0, FS, rms=0.37, seed=11, f_band=(1.0, 5.0))
    f = np.fft.rfftfreq(cut.size, 1 / FS)
    spec = np.abs(np.fft.rfft(cut)) ** 2
    assert spec[(f < 1.0) | (f > 5.0)].max() < 1e-20 * spec.max()


def test_synthesis_warns_about_power_beyond_nyquist() -> None:
    with pytest.warns(UserWarning, match="above 1 Hz"):
        synthesize(GAUSS, 30.0, 2.0, rms=1.0, seed=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"duration": 0.0}, "duration"),
        ({"fs": -1.0}, "fs"),
        ({"rms": 0.0}, "rms"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"f_band": (5.0, 1.0)}, "f_band"),
        ({"f_band": (50.0, 60.0)}, "no power"),
    ],
)
def test_synthesis_refuses(kwargs: dict, match: str) -> None:
    args = {"duration": 10.0, "fs": FS, "rms": 1.0, "seed": 0} | kwargs
    with pytest.raises(InputError, match=match):
        synthesize(GAUSS, **args)


# ---------------------------------------------------------------------------------------
# drift-free integration
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("order", [2, 3, 4])
def test_highpass_state_space_is_the_butterworth_chain(order: int) -> None:
    sys = highpass_state_space(0.2, order)
    assert sys.input_labels == ["a_raw"] and sys.output_labels == ["a", "v", "x"]
    assert sys.state_labels[-2:] == ["x", "v"]
    wc = 2 * np.pi * 0.2
    for w in (0.3, 1.0, 12.0):
        h = butterworth_highpass(np.array(w), wc, order)
        resp = np.asarray(sys(1j * w)).ravel()
        np.testing.assert_allclose(resp, [h, h / (1j * w), h / (1j * w) ** 2], rtol=1e-10)
    assert np.all(np.linalg.eigvals(sys.A).real < 0)
    # static gain of the displacement output: 1/ωc² for n = 2, none for n >= 3
    dc_x = float(np.real(np.asarray(sys(0.0)).ravel()[2]))
    assert dc_x == pytest.approx(1 / wc**2 if order == 2 else 0.0, abs=1e-12)


@pytest.mark.parametrize("order", [2, 3])
def test_sine_gives_exact_velocity_and_displacement(order: int) -> None:
    amp, f, fs, hp = 1.3, 2.0, 1000.0, 0.2
    w = 2 * np.pi * f
    t = np.arange(int(60 * fs)) / fs
    m = integrate(amp * np.sin(w * t), fs, highpass_hz=hp, order=order)
    assert (m.fs, m.highpass_hz, m.order) == (fs, hp, order)
    steady = t > 40.0  # transient e^(−ωc t·0.5) < 1e-10 after 40 s
    basis = np.c_[np.sin(w * t[steady]), np.cos(w * t[steady])]

    def phasor(y: np.ndarray) -> complex:
        (s, c), *_ = np.linalg.lstsq(basis, y[steady], rcond=None)
        return complex(s, c)  # y = Im(phasor · e^{jωt})

    h = complex(butterworth_highpass(np.array(w), 2 * np.pi * hp, order))
    gain = 1 / math.sqrt(1 + (hp / f) ** (2 * order))  # |H_hp(jω)|
    assert abs(h) == pytest.approx(gain, rel=1e-12)
    # first-order hold of a sine: the interpolated input loses ≈ (ωT)²/12 ≈ 1.3e-5
    assert abs(phasor(m.velocity)) == pytest.approx(amp / w * gain, rel=1e-4)
    assert abs(phasor(m.displacement)) == pytest.approx(amp / w**2 * gain, rel=1e-4)
    assert phasor(m.velocity) == pytest.approx(amp * h / (1j * w), rel=1e-4)
    assert phasor(m.displacement) == pytest.approx(amp * h / (1j * w) ** 2, rel=1e-4)
    assert phasor(m.acceleration) == pytest.approx(amp * h, rel=1e-4)


@pytest.mark.parametrize("order", [2, 4])
def test_integration_equals_an_independent_first_order_hold(order: int) -> None:
    acc = synthesize(BAND, 20.0, FS, rms=1.0, seed=3)
    m = integrate(acc, FS, highpass_hz=0.3, order=order)
    sys = highpass_state_space(0.3, order)
    _, y, _ = scipy.signal.lsim((sys.A, sys.B, sys.C, sys.D), acc, m.t, interp=True)
    for i, ours in enumerate((m.acceleration, m.velocity, m.displacement)):
        np.testing.assert_allclose(ours, y[:, i], rtol=0, atol=1e-11 * np.abs(y[:, i]).max())


def test_outputs_are_derivatives_of_each_other() -> None:
    acc = synthesize(GAUSS, 60.0, FS, rms=1.0, seed=5)
    m = integrate(acc, FS)
    dt = 1 / FS
    steady = (m.t > 20.0) & (m.t < m.t[-1])  # np.gradient is one-sided at the ends
    dx = np.gradient(m.displacement, dt)[steady]
    dv = np.gradient(m.velocity, dt)[steady]
    # central differences err by ≈ (ωT)²/6 ≈ 1e-3 at the 3–4 Hz end of the content
    assert np.abs(dx - m.velocity[steady]).max() < 2e-3 * np.abs(m.velocity[steady]).max()
    assert np.abs(dv - m.acceleration[steady]).max() < 2e-3 * np.abs(m.acceleration).max()


def test_no_drift_over_a_long_record() -> None:
    acc = synthesize(GAUSS, 600.0, FS, rms=1.0, seed=5)
    m = integrate(acc, FS, highpass_hz=0.2, order=2)
    half = m.t >= 300.0
    x = m.displacement[half]
    rms = math.sqrt(np.mean(x**2))
    assert abs(x.mean()) < 0.1 * rms
    assert np.abs(m.displacement).max() < 10 * rms
    # the same record integrated twice without the high-pass drifts away
    naive = cumulative_trapezoid(cumulative_trapezoid(acc, dx=1 / FS, initial=0), dx=1 / FS)
    assert abs(naive[-1]) > 100 * rms
    summary = json.loads(m.to_json())
    assert summary["highpass_hz"] == 0.2 and summary["highpass_order"] == 2
    assert list(m.to_frame().columns) == [
        "t_s",
        "acceleration_m_per_s2",
        "velocity_m_per_s",
        "displacement_m",
    ]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"order": 1}, "order = 1"),
        ({"order": 2.0}, "order"),
        ({"highpass_hz": 0.0}, "highpass_hz"),
        ({"highpass_hz": 150.0}, "below fs/2"),
    ],
)
def test_integration_refuses(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        integrate(np.zeros(100), FS, **kwargs)
    with pytest.raises(InputError, match=r"acc\[3\]"):
        integrate(np.array([0.0, 1.0, 2.0, np.nan]), FS)


# ---------------------------------------------------------------------------------------
# measured records
# ---------------------------------------------------------------------------------------
def test_record_with_time_column(tmp_path: Path) -> None:
    t = np.arange(500) / 250.0
    a = 0.3 + np.sin(2 * np.pi * 3 * t)
    rows = "\n".join(f"{ti:.6f},{ai:.12f}" for ti, ai in zip(t, a, strict=True))
    path = write(tmp_path / "rec.csv", "Time [s],acc_x\n" + rows + "\n")
    acc, fs = load_acceleration_csv(path)
    assert fs == pytest.approx(250.0, rel=1e-9)
    np.testing.assert_allclose(acc, a - a.mean(), atol=1e-11)
    acc2, _ = load_acceleration_csv(path, column="acc_x", time_column="Time [s]", fs=250.0)
    np.testing.assert_array_equal(acc, acc2)


def test_record_without_time_column_in_g(tmp_path: Path) -> None:
    path = write(tmp_path / "rec.csv", "ax_g,ay_g\n0.1,1\n-0.1,2\n0.3,3\n-0.3,4\n")
    acc, fs = load_acceleration_csv(path, column="ax_g", unit="g", fs=100.0)
    assert fs == 100.0
    np.testing.assert_allclose(acc, np.array([0.1, -0.1, 0.3, -0.3]) * 9.80665, rtol=1e-14)
    assert STANDARD_GRAVITY == 9.80665  # standard gravity, CGPM 1901


@pytest.mark.parametrize(("unit", "factor"), [("m/s2", 1.0), ("mm/s2", 1e-3), ("cm/s2", 1e-2)])
def test_record_units(unit: str, factor: float, tmp_path: Path) -> None:
    path = write(tmp_path / "rec.csv", "a\n1\n-1\n3\n-3\n")
    acc, _ = load_acceleration_csv(path, unit=unit, fs=10.0)
    np.testing.assert_allclose(acc, np.array([1, -1, 3, -3]) * factor, rtol=1e-14)


@pytest.mark.parametrize(
    ("text", "kwargs", "match"),
    [
        ("t,a\n0,1\n0.01,2\n", {"column": "b"}, "column 'b' not found"),
        ("t,a\n0,1\n0.01,2\n", {"time_column": "time"}, "time column 'time' not found"),
        ("t,a\n0,1\n0.01,x\n0.02,3\n", {}, "column 'a', line 3: 'x'"),
        ("t,a\n0,1\n0.01,NaN\n0.02,3\n", {}, "line 3"),
        ("t,a\n0,1\n0.01,\n0.02,3\n", {}, "line 3: ''"),
        ("t,a\n0,1\n0.01,2\n0.01,3\n", {}, "'t', line 4: 0.01 s after 0.01 s"),
        ("t,a\n0,1\n0.01,2\n0.03,3\n0.04,4\n", {}, "'t', line 4: step 0.02 s"),
        ("a\n1\n2\n", {}, "no time column"),
        ("a\n1\n2\n", {"fs": 100.0, "unit": "ft/s2"}, "unit = 'ft/s2'"),
        ("t,a\n0,1\n0.01,2\n", {"fs": 50.0}, "disagrees with the time column"),
        ("a,b\n1,2\n3,4\n", {"fs": 10.0}, "give column="),
        ("t,a\n0,1\n", {}, "at least 2 samples"),
    ],
)
def test_record_refuses(text: str, kwargs: dict, match: str, tmp_path: Path) -> None:
    path = write(tmp_path / "rec.csv", text)
    with pytest.raises(InputError, match=match) as err:
        load_acceleration_csv(path, **kwargs)
    assert str(path) in str(err.value)


def test_record_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="file not found") as err:
        load_acceleration_csv(tmp_path / "none.csv", fs=100.0)
    assert "none.csv" in str(err.value)


# ---------------------------------------------------------------------------------------
# one-third-octave bands
# ---------------------------------------------------------------------------------------
def test_third_octave_bands_of_iso_2631() -> None:
    # ISO 2631-1:1997 Table 3 band centres, 0.5 Hz to 80 Hz
    iso = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25]
    iso += [31.5, 40, 50, 63, 80]
    np.testing.assert_allclose(third_octave_bands(0.5, 80.0), iso, rtol=1e-12)
    lo, hi = band_edges([1000.0, 0.315])
    # IEC 61260-1 base-10 band of 1 kHz: 891.25 Hz … 1122.02 Hz
    np.testing.assert_allclose([lo[0], hi[0]], [891.2509, 1122.0185], rtol=1e-7)
    np.testing.assert_allclose(np.sqrt(lo[1] * hi[1]), 10**-0.5, rtol=1e-12)
    lo, hi = band_edges(third_octave_bands(0.1, 100.0))
    np.testing.assert_allclose(hi[:-1], lo[1:], rtol=1e-14)  # bands tile the axis
    with pytest.raises(InputError, match="1.1 Hz is not a one-third-octave centre"):
        band_edges([1.0, 1.1])


def test_band_power_integrates_the_interpolant() -> None:
    f = np.linspace(0.0, 100.0, 1001)
    centres = np.array([1.0, 8.0, 63.0])
    lo, hi = band_edges(centres)
    np.testing.assert_allclose(band_power(f, np.full_like(f, 2.0), centres), 2 * (hi - lo))
    np.testing.assert_allclose(band_power(f, f, centres), (hi**2 - lo**2) / 2, rtol=1e-12)
    assert np.isnan(band_power(f, f, [100.0])).all()
