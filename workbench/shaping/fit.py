"""Fitting the shaping filter to an acceleration PSD (:mod:`workbench.shaping`).

Least squares in dB on 300 log-spaced points of the fit band (:func:`fit_band`) from a
deterministic start and seeded random starts, with a ceiling outside the band (the
package docstring).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from workbench.errors import InputError
from workbench.excitation import Spectrum, highpass_state_space
from workbench.shaping.filter import (
    _N_STARTS,
    DEFAULT_ORDER,
    POWER_FRACTION,
    FitError,
    Section,
    ShapingFilter,
    _highpass_gain2,
)

__all__ = ["fit_band", "fit_shaping_filter"]

_LN10 = math.log(10.0)
_DB = 10.0 / _LN10  # d(10 log10 m)/d(ln m)
_N_BAND = 300  # fit points in the band (log-spaced)
_N_CEILING = 40  # ceiling points per decade outside the band
_SLOPE_BELOW = 2.0  # the ceiling below the band rises as f^2 ...
_SLOPE_ABOVE = 4.0  # ... and falls as f^-4 above it
_MAX_NFEV = 600  # per start; a start that has not converged by then is a poor one
_SPAN = 30.0  # sections' frequencies are bounded to [f_lo/30, 30 f_hi]
_TWO_ZETA = (1e-3, 10.0)  # bounds of 2ζ


def _layout(order: int, n_zeros: int) -> tuple[list[int], list[int]]:
    """Degrees of the pole and zero factors (second-order sections, then one first)."""
    poles = [2] * (order // 2) + [1] * (order % 2)
    zeros = [2] * (n_zeros // 2) + [1] * (n_zeros % 2)
    return poles, zeros


def _log_psd(
    p: np.ndarray, w: np.ndarray, degrees: list[int], n_poles: int
) -> tuple[np.ndarray, np.ndarray]:
    """10·log10(2|G(jω)|²) and its Jacobian in the parameters.

    p = [ln K, then per factor ln ω (and ln 2ζ for second order)]; the first
    ``n_poles`` factors are poles (sign −1), the rest zeros (+1).
    """
    val = np.full(w.shape, 20.0 * p[0] / _LN10 + 10.0 * math.log10(2.0))
    jac = np.zeros((w.size, p.size))
    jac[:, 0] = 20.0 / _LN10
    k = 1
    for i, deg in enumerate(degrees):
        sign = -1.0 if i < n_poles else 1.0
        om = math.exp(p[k])
        if deg == 2:
            tz = math.exp(p[k + 1])
            re, im = om * om - w * w, tz * om * w
            m2 = re * re + im * im
            val += sign * 10.0 * np.log10(m2)
            jac[:, k] = sign * _DB * (4.0 * re * om * om + 2.0 * im * im) / m2
            jac[:, k + 1] = sign * _DB * 2.0 * im * im / m2
            k += 2
        else:
            m2 = w * w + om * om
            val += sign * 10.0 * np.log10(m2)
            jac[:, k] = sign * _DB * 2.0 * om * om / m2
            k += 1
    return val, jac


def fit_band(
    spectrum: Spectrum, highpass_hz: float, highpass_order: int, fraction: float = POWER_FRACTION
) -> tuple[float, float]:
    """The default fit band: where the high-passed acceleration and displacement have power.

    The union of the bands that hold the central ``fraction`` of the power of
    S(f)|H_hp(j2πf)|² (acceleration) and of S(f)|H_hp|²/(2πf)⁴ (displacement), each
    cutting (1 − fraction)/2 off either end, from a cumulative trapezoid integral on
    40 000 log-spaced points from 1e-3 to 1e4 Hz, kept within the grid points where
    S > 0.

    Parameters
    ----------
    spectrum
        Target acceleration PSD, (m/s²)²/Hz.
    highpass_hz, highpass_order
        The drift-removal high-pass (Hz, –).
    fraction
        Share of the power held, 0 < fraction < 1.

    Returns
    -------
    tuple of float
        (f_lo, f_hi), Hz.
    """
    if not (isinstance(fraction, float | int) and 0.0 < float(fraction) < 1.0):
        raise InputError(f"fraction = {fraction!r}: expected a number between 0 and 1")
    f = np.geomspace(1e-3, 1e4, 40_000)
    sh = spectrum.psd(f) * _highpass_gain2(f, highpass_hz, highpass_order)
    cut = 0.5 * (1.0 - float(fraction))
    lo, hi = math.inf, 0.0
    for weight in (1.0, (2.0 * np.pi * f) ** -4):
        g = sh * weight
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(f))))
        total = cum[-1]
        if not total > 0:
            raise InputError("the spectrum has no power after the high-pass; nothing to fit")
        lo = min(lo, float(f[np.searchsorted(cum, cut * total)]))
        hi = max(hi, float(f[min(np.searchsorted(cum, (1.0 - cut) * total), f.size - 1)]))
    # keep the band where S > 0 (a table ends with a cliff between two grid points)
    positive = f[sh > 0]
    return max(lo, float(positive[0])), min(hi, float(positive[-1]))


def _start(
    lo: float, hi: float, poles: list[int], zeros: list[int], rng: np.random.Generator | None
) -> np.ndarray:
    """A starting point: factor frequencies spread over the band, poles and zeros interlaced.

    Deterministic (``rng`` None): log-spaced, ζ = 0.35; otherwise log-uniform
    frequencies and 2ζ uniform in [0.2, 1.5].
    """
    n = len(poles) + len(zeros)
    if rng is None:
        fr = np.geomspace(lo, hi, n + 2)[1:-1]
        tz = np.full(n, 0.7)
    else:
        fr = np.sort(np.exp(rng.uniform(math.log(lo), math.log(hi), n)))
        tz = rng.uniform(0.2, 1.5, n)
    order = list(range(0, n, 2)) + list(range(1, n, 2))  # alternate poles and zeros
    p = [0.0]
    for j, deg in enumerate(poles + zeros):
        p.append(math.log(2 * math.pi * fr[order[j]]))
        if deg == 2:
            p.append(math.log(tz[order[j]]))
    return np.array(p)


def fit_shaping_filter(
    spectrum: Spectrum,
    highpass_hz: float,
    highpass_order: int,
    order: int = DEFAULT_ORDER,
    band: tuple[float, float] | None = None,
    *,
    n_starts: int = _N_STARTS,
    seed: int = 0,
) -> ShapingFilter:
    """Fit a stable, minimum-phase shaping filter to an acceleration PSD (module docstring).

    Parameters
    ----------
    spectrum
        Target one-sided acceleration PSD S(f), (m/s²)²/Hz, at the level of the study
        (e.g. ``design.excitation.spectrum``, already scaled to the design's rms).
    highpass_hz
        Corner of the drift-removal Butterworth high-pass, Hz (as in the study).
    highpass_order
        Its order, 2 … 8.
    order
        Number of poles of G(s), ≥ 2; the numerator has degree ``order − 2``.
        Default :data:`DEFAULT_ORDER`.
    band
        (f_lo, f_hi) in Hz to fit over; default :func:`fit_band`.
    n_starts
        Starting points: one deterministic, the rest seeded random (≥ 1).
    seed
        Seed of the random starting points (integer ≥ 0).

    Returns
    -------
    ShapingFilter
        With ``fit_error_db`` the in-band max and rms error, dB.

    Raises
    ------
    InputError
        A bad spectrum, high-pass, order, band or start count; a spectrum with no power
        in the band.

    Examples
    --------
    >>> sf = fit_shaping_filter(Spectrum.gaussian(1.5, 0.6, 0.5), 0.2, 2, order=6)
    >>> sf.order, sf.n_states, sf.fit_error_db.rms < 1.0
    (6, 8, True)
    """
    hp, n_hp = _checked(spectrum, highpass_hz, highpass_order, order, n_starts, seed)
    lo, hi = _band(spectrum, hp, n_hp, band)
    f = np.geomspace(lo, hi, _N_BAND)
    target = spectrum.psd(f)
    if not np.all(target > 0):
        bad = f[np.argmax(~(target > 0))]
        raise InputError(f"band = ({lo:g}, {hi:g}) Hz: the spectrum is zero at {bad:g} Hz")
    target_db = 10.0 * np.log10(target)
    w = 2 * np.pi * f
    ceiling_db, w_out = _ceiling(spectrum, lo, hi)
    pole_deg, zero_deg = _layout(int(order), int(order) - 2)
    degrees = pole_deg + zero_deg
    n_poles = len(pole_deg)

    best = _best_fit(w, target_db, w_out, ceiling_db, (lo, hi), pole_deg, zero_deg, n_starts, seed)
    err = best.fun[: f.size]
    gain, poles, zeros = _unpack(best.x, degrees, n_poles)
    return ShapingFilter(
        spectrum=spectrum,
        highpass_hz=hp,
        highpass_order=n_hp,
        gain=gain,
        poles=poles,
        zeros=zeros,
        band=(lo, hi),
        fit_error_db=FitError(max=float(np.max(np.abs(err))), rms=float(np.sqrt(np.mean(err**2)))),
        n_starts=int(n_starts),
        seed=int(seed),
    )


def _best_fit(
    w: np.ndarray,
    target_db: np.ndarray,
    w_out: np.ndarray,
    ceiling_db: np.ndarray,
    band: tuple[float, float],
    pole_deg: list[int],
    zero_deg: list[int],
    n_starts: int,
    seed: int,
) -> scipy.optimize.OptimizeResult:
    """The least-squares fit in dB (in the band, and above the ceiling outside it) of
    least cost over the deterministic start and ``n_starts − 1`` seeded random ones."""
    lo, hi = band
    degrees = pole_deg + zero_deg
    n_poles = len(pole_deg)

    def residual(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v, j = _log_psd(p, w, degrees, n_poles)
        vo, jo = _log_psd(p, w_out, degrees, n_poles)
        over = vo > ceiling_db
        return (
            np.concatenate((v - target_db, np.where(over, vo - ceiling_db, 0.0))),
            np.vstack((j, jo * over[:, None])),
        )

    lb_a, ub_a = _parameter_bounds(degrees, lo, hi)
    rng = np.random.default_rng(int(seed))
    best: scipy.optimize.OptimizeResult | None = None
    for k in range(int(n_starts)):
        p0 = _start(lo, hi, pole_deg, zero_deg, None if k == 0 else rng)
        v0, _ = _log_psd(p0, w, degrees, n_poles)
        p0[0] -= np.mean(v0 - target_db) / 20.0 * _LN10  # level matched on average
        p0 = np.clip(p0, lb_a + 1e-9, ub_a - 1e-9)
        sol = scipy.optimize.least_squares(
            lambda p: residual(p)[0],
            p0,
            jac=lambda p: residual(p)[1],
            bounds=(lb_a, ub_a),
            method="trf",
            x_scale="jac",
            max_nfev=_MAX_NFEV,
        )
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    return best


def _checked(
    spectrum: Spectrum,
    highpass_hz: float,
    highpass_order: int,
    order: int,
    n_starts: int,
    seed: int,
) -> tuple[float, int]:
    """Refuse a bad spectrum, high-pass, order, start count or seed; the high-pass's
    corner (Hz) and order."""
    if not isinstance(spectrum, Spectrum):
        raise InputError(f"spectrum = {spectrum!r}: expected a workbench.excitation.Spectrum")
    highpass_state_space(highpass_hz, highpass_order)  # validates corner and order
    hp, n_hp = float(highpass_hz), int(highpass_order)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 2:
        raise InputError(f"order = {order!r}: expected an integer >= 2 (poles of G)")
    if order > 20:
        raise InputError(f"order = {order!r}: expected at most 20 (poles of G)")
    if isinstance(n_starts, bool) or not isinstance(n_starts, int | np.integer) or n_starts < 1:
        raise InputError(f"n_starts = {n_starts!r}: expected an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed = {seed!r}: expected an integer >= 0")
    return hp, n_hp


def _band(
    spectrum: Spectrum, hp: float, n_hp: int, band: tuple[float, float] | None
) -> tuple[float, float]:
    """The fit band (Hz): ``band`` checked, or :func:`fit_band`."""
    if band is None:
        return fit_band(spectrum, hp, n_hp)
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise InputError(f"band = {band!r}: expected (f_lo, f_hi) in Hz") from None
    if not (0 < lo < hi and math.isfinite(hi)):
        raise InputError(f"band = {band!r}: expected 0 < f_lo < f_hi, Hz")
    return lo, hi


def _ceiling(spectrum: Spectrum, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The ceiling outside the band (package docstring): its level in dB and its points'
    angular frequencies, rad/s."""
    f_below = np.geomspace(lo / 10.0, lo, _N_CEILING + 1)[:-1]
    f_above = np.geomspace(hi, 10.0 * hi, _N_CEILING + 1)[1:]
    s_lo, s_hi = float(spectrum.psd(lo)), float(spectrum.psd(hi))
    ceiling = np.concatenate(
        (
            np.maximum(spectrum.psd(f_below), s_lo * (f_below / lo) ** _SLOPE_BELOW),
            np.maximum(spectrum.psd(f_above), s_hi * (f_above / hi) ** -_SLOPE_ABOVE),
        )
    )
    return 10.0 * np.log10(ceiling), 2 * np.pi * np.concatenate((f_below, f_above))


def _parameter_bounds(degrees: list[int], lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the parameters: frequencies within [lo/30, 30 hi], 2ζ within _TWO_ZETA."""
    lb, ub = [-np.inf], [np.inf]
    for deg in degrees:
        lb.append(math.log(2 * math.pi * lo / _SPAN))
        ub.append(math.log(2 * math.pi * hi * _SPAN))
        if deg == 2:
            lb.append(math.log(_TWO_ZETA[0]))
            ub.append(math.log(_TWO_ZETA[1]))
    return np.array(lb), np.array(ub)


def _unpack(
    p: np.ndarray, degrees: list[int], n_poles: int
) -> tuple[float, tuple[Section, ...], tuple[Section, ...]]:
    gain = math.exp(p[0])
    factors: list[Section] = []
    k = 1
    for deg in degrees:
        if deg == 2:
            factors.append(Section(math.exp(p[k]), math.exp(p[k + 1])))
            k += 2
        else:
            factors.append(Section(math.exp(p[k])))
            k += 1

    def key(s: Section) -> float:
        return s.omega

    return (
        gain,
        tuple(sorted(factors[:n_poles], key=key)),
        tuple(sorted(factors[n_poles:], key=key)),
    )
