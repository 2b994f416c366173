"""The shaping filter: fit to the stand-in spectra, realisation, exact white-noise sampling."""

import math

import numpy as np
import pytest

from workbench.errors import InputError
from workbench.excitation import Spectrum
from workbench.shaping import (
    DEFAULT_ORDER,
    covariance_discretization,
    fit_shaping_filter,
    stationary_covariance,
    white_noise_response,
)
from workbench.studies import load_design

NAMES = ("AT1x", "AT2x", "RV1x")


@pytest.fixture(scope="module")
def filters(repo):
    """Shaping filters of the three shipped designs (their spectra at the designs' rms)."""
    out = {}
    for name in NAMES:
        design = load_design(repo / "designs" / f"seat_x_{name}.toml")
        out[name] = (design, design.shaping_filter())
    return out


def _integral(spectrum, hp_hz, hp_order, power):
    """∫ S(f) |H_hp|² / (2πf)^(2·power) df by the trapezoid rule on 400 000 log points."""
    f = np.geomspace(1e-4, 1e3, 400_000)
    r = (f / hp_hz) ** (2 * hp_order)
    g = spectrum.psd(f) * r / (1 + r) / (2 * np.pi * f) ** (2 * power)
    return float(np.trapezoid(g, f))


@pytest.mark.parametrize("name", NAMES)
def test_fit_error_of_the_stand_in_spectra(filters, name):
    # Measured with the default order 10 (fit band, rms dB, max dB):
    #   AT1x 0.050-5.67 Hz, 0.056, 0.35;  AT2x 0.078-7.21 Hz, 0.27, 1.24;
    #   RV1x 0.059-47.0 Hz, 0.023, 0.12.  Order 8 leaves AT2x at 0.77 / 3.46 dB.
    _, sf = filters[name]
    assert sf.order == DEFAULT_ORDER
    assert sf.fit_error_db.rms < 1.0
    assert sf.fit_error_db.max < 3.0
    # the reported error is the error of the fitted PSD on the band, recomputed here
    frame = sf.to_frame(n=500)
    err = 10 * np.log10(frame.fitted_psd_m2s4_per_hz / frame.target_psd_m2s4_per_hz)
    assert np.max(np.abs(err)) <= sf.fit_error_db.max + 0.05


@pytest.mark.parametrize("name", NAMES)
def test_lyapunov_variances_match_the_spectrum(filters, name):
    design, sf = filters[name]
    e = design.excitation
    var = sf.variance()
    # acceleration: the spectrum's mean square through the high-pass, within 2 %
    assert var["a"] == pytest.approx(
        _integral(e.spectrum, e.highpass_hz, e.highpass_order, 0), rel=0.02
    )
    # the high-pass removes a little: the level of the design (its rms) is nearly kept
    assert math.sqrt(var["a"]) == pytest.approx(e.rms, rel=0.01)
    assert var["v"] == pytest.approx(
        _integral(e.spectrum, e.highpass_hz, e.highpass_order, 1), rel=0.02
    )
    # displacement: within 5 % (AT1x +2.8 %: its table stops at 0.05 Hz with a cliff that
    # a rational filter rounds off, and the 0.2 Hz second-order high-pass passes that)
    assert var["x"] == pytest.approx(
        _integral(e.spectrum, e.highpass_hz, e.highpass_order, 2), rel=0.05
    )


def test_realisation_matches_the_fitted_factors(filters):
    """The state space (scaled cascade + high-pass) has the frequency response of the factors."""
    _, sf = filters["AT2x"]
    sys = sf.statespace
    assert sys.input_labels == ["noise"] and sys.output_labels == ["a", "v", "x"]
    assert np.all(np.asarray(sys.D) == 0)
    A, B, C = (np.asarray(m) for m in (sys.A, sys.B, sys.C))
    assert np.max(np.linalg.eigvals(A).real) < 0  # stable
    for z in sf.zeros:  # minimum phase by construction
        assert np.all(np.roots(z.polynomial()).real < 0)
    f = np.geomspace(0.01, 100.0, 37)
    for i, out in enumerate("avx"):
        h = np.array(
            [C[i] @ np.linalg.solve(2j * np.pi * fi * np.eye(A.shape[0]) - A, B[:, 0]) for fi in f]
        )
        np.testing.assert_allclose(2 * np.abs(h) ** 2, sf.psd(f, out), rtol=1e-8)
    # and the variance is the integral of the fitted PSD (Parseval, convention 2|G|²)
    ff = np.geomspace(1e-4, 1e4, 200_000)
    assert np.trapezoid(sf.psd(ff), ff) == pytest.approx(sf.variance()["a"], rel=1e-6)


def test_small_gaussian_example_fits():
    sf = fit_shaping_filter(Spectrum.gaussian(1.5, 0.6, 0.5), 0.2, 2, order=6)
    assert (sf.order, sf.n_states) == (6, 8)
    assert sf.fit_error_db.rms < 1.0
    assert math.sqrt(sf.variance()["a"]) == pytest.approx(0.5, rel=0.03)


def test_first_order_noise_statistics_are_exact():
    """x' = −α x + β n sampled exactly: variance β²/2α and lag-1 correlation e^{−αT}."""
    alpha, beta, fs, n = 3.0, 2.0, 50.0, 400_000
    y = white_noise_response([[-alpha]], [[beta]], [[1.0]], fs, n, seed=11)[0]
    var = beta**2 / (2 * alpha)
    rho1 = math.exp(-alpha / fs)
    # standard errors of the estimates for this AR(1) process (Bartlett): 0.9 % for the
    # variance, (1 − ρ²)/√n for the correlation; 5 σ margins
    assert np.mean(y**2) == pytest.approx(var, rel=0.045)
    assert np.mean(y[1:] * y[:-1]) / np.mean(y**2) == pytest.approx(
        rho1, abs=5 * (1 - rho1**2) / math.sqrt(n)
    )
    # stationary from the first sample: the first samples of 200 seeds have the variance
    # (a zero start would give 0)
    first = np.array(
        [white_noise_response([[-alpha]], [[beta]], [[1.0]], fs, 2, s)[0, 0] for s in range(200)]
    )
    assert np.mean(first**2) == pytest.approx(var, rel=5 * math.sqrt(2 / 200))


@pytest.mark.parametrize("a", [[[-1.0, 0.7], [-0.7, -0.4]], [[-1.0, 1.0], [0.0, -1.0]]])
def test_modal_recursion_equals_the_plain_recursion(a):
    """Diagonalisable and defective (Jordan block: the plain-loop fallback) systems."""
    a = np.array(a)
    b = np.array([[0.3], [1.0]])
    c = np.array([[1.0, -2.0]])
    fs, n, seed = 20.0, 70_000, 4  # more than one chunk of 65 536 samples
    y = white_noise_response(a, b, c, fs, n, seed, x0=np.array([0.5, -0.25]))
    # reference: the same draws, the recursion step by step
    phi, qd = covariance_discretization(a, b, 1 / fs)
    lam, vec = np.linalg.eigh(qd)
    keep = lam > 1e-15 * lam.max()
    root = vec[:, keep] * np.sqrt(lam[keep])
    rng = np.random.default_rng(seed)
    x = np.array([0.5, -0.25])
    ref = np.empty(n)
    k0 = 0
    while k0 < n:
        m = min(65_536, n - k0)
        w = root @ rng.standard_normal((root.shape[1], m))
        for k in range(m):
            ref[k0 + k] = c[0] @ x
            x = phi @ x + w[:, k]
        k0 += m
    np.testing.assert_allclose(y[0], ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(ref)))


def test_sampled_record_has_the_stationary_variances(filters):
    """600 s of the AT1x filter: sample variances of a, v, x against Lyapunov."""
    _, sf = filters["AT1x"]
    m = sf.sample(600.0, 200.0, seed=2)
    var = sf.variance()
    assert m.highpass_hz == sf.highpass_hz and m.order == sf.highpass_order
    # relative standard error of a variance estimate: sqrt(∫S² df / T) / ∫S df
    f = np.geomspace(1e-4, 1e2, 100_000)
    for key, series in (("a", m.acceleration), ("x", m.displacement)):
        s = sf.psd(f, key)
        sigma = math.sqrt(np.trapezoid(s**2, f) / 600.0) / np.trapezoid(s, f)
        assert np.mean(series**2) == pytest.approx(var[key], rel=4 * sigma)
    # v and x are the integrals of a (same high-pass): finite differences agree
    dv = np.gradient(m.velocity, 1 / 200.0)
    assert np.corrcoef(dv, m.acceleration)[0, 1] > 0.999


def test_stationary_covariance_solves_lyapunov():
    a = np.array([[0.0, 1.0], [-4.0, -0.8]])
    b = np.array([[0.0], [2.0]])
    p = stationary_covariance(a, b)
    np.testing.assert_allclose(a @ p + p @ a.T + b @ b.T, 0, atol=1e-12)
    # closed form for x'' + d x' + k x = b n: E[x²] = b²/(2 d k), E[x'²] = b²/(2 d)
    assert p[0, 0] == pytest.approx(4.0 / (2 * 4.0 * 0.8))
    assert p[1, 1] == pytest.approx(4.0 / (2 * 0.8))


def test_bad_input_is_refused(filters):
    spec = Spectrum.gaussian(1.5, 0.6)
    with pytest.raises(InputError, match="order"):
        fit_shaping_filter(spec, 0.2, 2, order=1)
    with pytest.raises(InputError, match="band"):
        fit_shaping_filter(spec, 0.2, 2, band=(5.0, 1.0))
    with pytest.raises(InputError, match="expected a workbench.excitation.Spectrum"):
        fit_shaping_filter("AT1x.csv", 0.2, 2)
    with pytest.raises(InputError, match="order"):
        fit_shaping_filter(spec, 0.2, 1)  # the high-pass order
    table = filters["AT1x"][1].spectrum
    with pytest.raises(InputError, match="zero at"):
        fit_shaping_filter(table, 0.2, 2, band=(60.0, 100.0))  # beyond the table
    with pytest.raises(InputError, match="output"):
        filters["AT1x"][1].psd(1.0, "jerk")
