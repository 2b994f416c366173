"""Tests of workbench.weighting against ISO 2631-1 and independent calculations.

Sources of the numbers:
- ISO 2631-1:1997 Table 3 (band values of Wd and Wk) and the values at 100 rad/s,
  as given in docs/science.md §3;
- the Annex A formula re-implemented here with plain numpy complex arithmetic;
- scipy.signal.lsim (exact response to a linearly interpolated input) and the
  aliasing identity of the triangle hold, H_d(e^{jωT}) = Σ_k W(j ω_k) sinc²(ω_k T / 2π);
- Parseval (exact periodogram) for the filtering of random signals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from workbench.errors import InputError
from workbench.weighting import (
    MIN_RATE_FACTOR,
    WEIGHTING_NAMES,
    WEIGHTING_PARAMETERS,
    DiscreteWeighting,
    apply_weighting,
    axis_weighting,
    discretize,
    frequency_weighting,
    weighting_response,
    weighting_state_space,
)

INF = math.inf

# Annex A parameters typed in again from docs/science.md §3, independently of the module:
# f1, f2, f3, f4, Q4, f5, Q5, f6, Q6, K.
ANNEX_A = {
    "Wk": (0.4, 100, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0),
    "Wd": (0.4, 100, 2, 2, 0.63, INF, None, INF, None, 1.0),
    "Wc": (0.4, 100, 8, 8, 0.63, INF, None, INF, None, 1.0),
    "We": (0.4, 100, 1, 1, 0.63, INF, None, INF, None, 1.0),
    "Wj": (0.4, 100, INF, INF, None, 3.75, 0.91, 5.32, 0.91, 1.0),
    "Wf": (0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0),
    "Wb": (0.4, 100, 16, 16, 0.55, 2.5, 0.9, 4, 0.95, 1.024),
}


def annex_a(name: str, f: np.ndarray, drop_ht: bool = False) -> np.ndarray:
    """W(j2πf) from the Annex A formula, plain numpy; any real f (negative allowed)."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6, k = ANNEX_A[name]
    s = 2j * np.pi * np.asarray(f, dtype=float)
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2
    q = 1 / np.sqrt(2)
    hh = s**2 / (s**2 + w1 * s / q + w1**2)
    hl = w2**2 / (s**2 + w2 * s / q + w2**2)
    num_t = 1.0 if f3 == INF else 1 + s / (2 * np.pi * f3)
    den_t = 1.0 if f4 == INF else 1 + s / (q4 * 2 * np.pi * f4) + s**2 / (2 * np.pi * f4) ** 2
    ht = 1.0 if drop_ht else num_t / den_t
    if f5 == INF:
        hs = 1.0
    else:
        w5, w6 = 2 * np.pi * f5, 2 * np.pi * f6
        hs = (1 + s / (q5 * w5) + s**2 / w5**2) / (1 + s / (q6 * w6) + s**2 / w6**2)
        hs = hs * (w5 / w6) ** 2
    return k * hh * hl * ht * hs


def tf_magnitude(name: str, f: float) -> float:
    return float(abs(frequency_weighting(name)(2j * np.pi * f)))


# ISO 2631-1:1997 Table 3 at the nominal band frequencies (docs/science.md §3).
TABLE_3 = [
    ("Wd", 1, 1.011),
    ("Wd", 2, 0.890),
    ("Wd", 4, 0.512),
    ("Wd", 8, 0.253),
    ("Wd", 16, 0.125),
    ("Wk", 1, 0.482),
    ("Wk", 2, 0.531),
    ("Wk", 4, 0.967),
    ("Wk", 8, 1.036),
    ("Wk", 16, 0.768),
]


@pytest.mark.parametrize(("name", "f", "printed"), TABLE_3)
def test_table_3_band_values(name: str, f: float, printed: float) -> None:
    # Printed to 3 decimals: 0.2 % or half a unit of the last printed digit, whichever is
    # larger (Wd at 16 Hz is 0.12541, which rounds to the printed 0.125 but is 0.33 % off).
    tol = max(2e-3 * printed, 0.5e-3)
    assert abs(tf_magnitude(name, f) - printed) <= tol
    assert abs(abs(weighting_response(name, f)) - printed) <= tol


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("Wk", 0.7718),
        ("Wd", 0.1261),
        ("Wc", 0.5145),
        ("We", 0.06287),
        ("Wj", 1.019),
        ("Wb", 0.8126),
    ],
)
def test_values_at_100_rad_per_s(name: str, value: float) -> None:
    g = frequency_weighting(name)
    assert abs(g(100j)) == pytest.approx(value, rel=2e-3)


def test_wd_at_10_hz_is_the_formula_not_the_printed_table() -> None:
    w = tf_magnitude("Wd", 10.0)
    assert w == pytest.approx(0.2017, rel=2e-3)
    assert abs(w / 0.212 - 1) > 0.04  # the printed 0.212 is not reproduced


def test_wf_keeps_the_denominator_of_ht() -> None:
    f = np.array([0.02, 0.05, 0.1, 0.16, 0.25, 0.4, 0.63, 1.0, 2.0, 4.0])
    ours = np.array([frequency_weighting("Wf")(2j * np.pi * fi) for fi in f])
    np.testing.assert_allclose(ours, annex_a("Wf", f), rtol=1e-9)
    np.testing.assert_allclose(weighting_response("Wf", f), annex_a("Wf", f), rtol=1e-9)
    # Dropping H_t whole would be ~60x too large at 2 Hz (docs/science.md §3).
    wrong = abs(annex_a("Wf", 2.0, drop_ht=True))
    assert wrong / abs(ours[f == 2.0][0]) > 50


@pytest.mark.parametrize("name", WEIGHTING_NAMES)
def test_transfer_function_equals_formula(name: str) -> None:
    f = np.logspace(-3, 3, 121)
    g = frequency_weighting(name)
    np.testing.assert_allclose(g(2j * np.pi * f), annex_a(name, f), rtol=1e-9)
    np.testing.assert_allclose(weighting_response(name, f), annex_a(name, f), rtol=1e-12)


@pytest.mark.parametrize("name", WEIGHTING_NAMES)
def test_state_space_is_minimal_well_conditioned_and_equal(name: str) -> None:
    sys = weighting_state_space(name)
    order = len(frequency_weighting(name).den[0][0]) - 1
    assert sys.nstates == order  # 6 (Wd Wc We Wj) or 8 (Wk Wf Wb)
    f = np.logspace(-3, 3, 121)
    h = np.array([sys(2j * np.pi * fi) for fi in f]).ravel()
    np.testing.assert_allclose(h, annex_a(name, f), rtol=1e-9)
    a, b, c = sys.A, sys.B, sys.C
    assert np.all(np.linalg.eigvals(a).real < 0)
    assert np.linalg.cond(np.linalg.eig(a)[1]) < 1e3
    # Minimal: every Hankel singular value well above round-off.
    wc = scipy.linalg.solve_continuous_lyapunov(a, -b @ b.T)
    wo = scipy.linalg.solve_continuous_lyapunov(a.T, -c.T @ c)
    hsv = np.sqrt(np.abs(np.linalg.eigvals(wc @ wo)))
    assert hsv.min() > 1e-8 * hsv.max()


@pytest.mark.parametrize(
    ("name", "fs"), [("Wk", 250.0), ("Wd", 1000.0), ("Wj", 500.0), ("Wf", 2.0)]
)
def test_discretisation_is_the_exact_triangle_hold(name: str, fs: float) -> None:
    d = discretize(name, fs)
    assert isinstance(d, DiscreteWeighting) and d.hold == "foh" and d.fs == fs
    f = np.linspace(0.002 * fs, 0.45 * fs, 200)
    k = np.arange(-2000, 2001)[:, None]
    fk = f[None, :] + k * fs
    aliased = np.sum(annex_a(name, fk) * np.sinc(fk / fs) ** 2, axis=0)
    err = np.abs(d.frequency_response(f) - aliased) / np.abs(annex_a(name, f))
    assert err.max() < 1e-8


@pytest.mark.parametrize(("name", "fs"), [("Wk", 250.0), ("Wd", 500.0), ("Wb", 1000.0)])
def test_discrete_response_matches_analog_below_nyquist(name: str, fs: float) -> None:
    # The triangle hold attenuates by sinc²(f/fs): 1 - sinc²(1/26) = 0.49 %, so the
    # 0.5 % band reaches fs/26 (at fs/10 the hold itself costs 3.2 %).
    d = discretize(name, fs)
    f = np.linspace(0.01, fs / 26, 300)
    ratio = np.abs(d.frequency_response(f)) / np.abs(annex_a(name, f))
    assert np.max(np.abs(ratio - 1)) < 5e-3
    f10 = fs / 10
    assert abs(d.frequency_response(f10)) / abs(annex_a(name, f10)) == pytest.approx(
        np.sinc(0.1) ** 2, rel=2e-3
    )


@pytest.mark.parametrize(("name", "fs"), [("Wk", 500.0), ("Wd", 250.0), ("Wf", 4.0)])
def test_filtering_is_exact_for_a_piecewise_linear_input(name: str, fs: float) -> None:
    rng = np.random.default_rng(11)
    n = int(40 * fs)
    t = np.arange(n) / fs
    u = rng.standard_normal(n)
    u[0] = 0.0  # then the zero state of the digital filter is the continuous zero state
    sys = weighting_state_space(name)
    _, y_cont, _ = scipy.signal.lsim((sys.A, sys.B, sys.C, sys.D), u, t)
    y = apply_weighting(u, fs, name)
    assert np.max(np.abs(y - y_cont)) < 1e-9 * np.std(y_cont)


def test_apply_weighting_equals_the_state_recursion() -> None:
    fs = 500.0
    d = discretize("Wk", fs)
    u = np.random.default_rng(5).standard_normal(3000)
    x = np.zeros(d.order)
    y_ref = np.empty_like(u)
    for k, uk in enumerate(u):  # the recursion the closed loop will run
        y_ref[k] = (d.C @ x)[0] + d.D[0, 0] * uk
        x = d.A @ x + d.B[:, 0] * uk
    np.testing.assert_allclose(apply_weighting(u, fs, "Wk"), y_ref, rtol=0, atol=1e-11)


def _band_limited_noise(rng: np.random.Generator, n: int, fs: float, f_lo: float, f_hi: float):
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / fs)
    spec[(f < f_lo) | (f > f_hi)] = 0.0
    return np.fft.irfft(spec, n)


@pytest.mark.parametrize("name", WEIGHTING_NAMES)
def test_weighted_rms_of_random_signal_equals_psd_integral(name: str) -> None:
    rng = np.random.default_rng(2024)
    if name == "Wf":
        fs, duration, band = 10.0, 3600.0, (0.01, 1.0)
    else:
        fs, duration, band = 500.0, 600.0, (0.1, 40.0)
    n = int(duration * fs)
    u = _band_limited_noise(rng, n, fs, *band)
    y = apply_weighting(u, fs, name)
    rms_time = np.sqrt(np.mean(y**2))
    # Exact periodogram (Parseval): mean(y²) = Σ |W(f_k)|² |U_k|² / N² over all FFT bins.
    spec = np.fft.fft(u)
    f = np.fft.fftfreq(n, 1 / fs)
    rms_freq = np.sqrt(np.sum(np.abs(annex_a(name, f)) ** 2 * np.abs(spec) ** 2) / n**2)
    assert rms_time == pytest.approx(rms_freq, rel=1e-2)


@pytest.mark.parametrize("name", ["Wd", "Wk"])
def test_weighted_rms_of_white_noise_equals_analytic_integral(name: str) -> None:
    fs, n = 1000.0, 600_000
    u = np.random.default_rng(99).standard_normal(n)  # one-sided S = 2/fs (m/s²)²/Hz
    rms_time = np.sqrt(np.mean(apply_weighting(u, fs, name) ** 2))
    f = np.linspace(0.0, fs / 2, 500_001)
    rms_psd = np.sqrt(np.trapezoid(np.abs(annex_a(name, f)) ** 2 * (2 / fs), f))
    assert rms_time == pytest.approx(rms_psd, rel=1e-2)


@pytest.mark.parametrize(
    ("name", "f"), [("Wd", 0.5), ("Wd", 2.0), ("Wk", 1.0), ("Wk", 8.0), ("Wk", 16.0)]
)
def test_sine_comes_out_with_amplitude_and_phase_of_w(name: str, f: float) -> None:
    fs, amplitude = 1000.0, 1.7
    t = np.arange(int(40 * fs)) / fs
    y = apply_weighting(amplitude * np.sin(2 * np.pi * f * t), fs, name)
    # Steady state: last 10 s (whole periods), least-squares fit of sin and cos.
    tail = t >= 30.0
    basis = np.column_stack([np.sin(2 * np.pi * f * t[tail]), np.cos(2 * np.pi * f * t[tail])])
    (a_s, a_c), *_ = np.linalg.lstsq(basis, y[tail], rcond=None)
    w = annex_a(name, f)
    assert math.hypot(a_s, a_c) == pytest.approx(amplitude * abs(w), rel=2e-3)
    assert math.atan2(a_c, a_s) == pytest.approx(np.angle(w), abs=5e-3)


def test_low_sample_rate_is_refused_with_the_minimum() -> None:
    with pytest.raises(InputError, match=r"Wk.*250 Hz"):
        discretize("Wk", 200.0)
    with pytest.raises(InputError, match=r"Wd"):
        apply_weighting(np.zeros(10), 100.0, "Wd")
    with pytest.raises(InputError, match=r"Wf.*1\.575 Hz"):
        discretize("Wf", 1.0)
    assert discretize("Wf", 1.6).order == 8
    for name in WEIGHTING_NAMES:
        fs_min = MIN_RATE_FACTOR * WEIGHTING_PARAMETERS[name].highest_corner
        assert discretize(name, fs_min).fs == fs_min


@pytest.mark.parametrize("bad", [0.0, -5.0, math.nan, math.inf, "fast"])
def test_bad_sample_rate_is_refused(bad: object) -> None:
    with pytest.raises(InputError, match="fs"):
        discretize("Wd", bad)  # type: ignore[arg-type]


def test_unknown_weighting_lists_the_valid_names() -> None:
    for call in (
        lambda: frequency_weighting("Wx"),
        lambda: weighting_state_space("W"),
        lambda: discretize("Wq", 500.0),
        lambda: apply_weighting(np.zeros(4), 500.0, "Wz"),
        lambda: weighting_response("Wa", 1.0),
    ):
        with pytest.raises(InputError) as err:
            call()
        assert all(name in str(err.value) for name in WEIGHTING_NAMES)
    with pytest.raises(InputError, match="Wk"):
        frequency_weighting(3)  # type: ignore[arg-type]


def test_names_are_case_insensitive_and_canonical() -> None:
    assert discretize("wd", 500.0).name == "Wd"
    assert frequency_weighting("WK").name == "Wk"


def test_apply_weighting_rejects_bad_signals() -> None:
    with pytest.raises(InputError, match="non-finite"):
        apply_weighting(np.array([0.0, np.nan, 1.0]), 500.0, "Wd")
    with pytest.raises(InputError, match="1-D"):
        apply_weighting(np.zeros((3, 3)), 500.0, "Wd")


def test_axis_weighting() -> None:
    assert [axis_weighting(a) for a in ("x", "y", "z", "Z")] == ["Wd", "Wd", "Wk", "Wk"]
    with pytest.raises(InputError, match="'x', 'y', 'z'"):
        axis_weighting("roll")


def test_discrete_weighting_is_a_read_only_value() -> None:
    d = discretize("Wd", 500.0)
    with pytest.raises(ValueError):
        d.A[0, 0] = 1.0
    frame = d.to_frame()
    assert frame.shape == (d.order + 1, d.order + 1)
    data = d.to_json()
    assert data["name"] == "Wd" and data["hold"] == "foh" and len(data["A"]) == d.order
    assert d.dt == pytest.approx(1 / 500.0)
