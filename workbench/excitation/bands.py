"""One-third-octave bands and the comparison of a record's PSD with its target (Fig. 7).

One-third-octave bands
----------------------
Base-10 bands of IEC 61260-1:2014 (5.2–5.4): exact mid-band frequency
f_m = 10^(n/10) Hz (n integer; 1000 Hz for n = 30), edges f_m·10^(∓1/20), labelled by
the nominal (preferred, ISO 266) frequencies 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3,
8 × 10^k Hz. Nominal values are labels only: every computation uses the exact edges.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.signal

from workbench.errors import InputError
from workbench.excitation._checks import _integer, _number
from workbench.excitation.spectrum import Spectrum

__all__ = ["third_octave_bands", "band_edges", "band_power", "PsdComparison", "psd_comparison"]

# The share of the target's power that selects the bands checked in psd_comparison.
_MAIN_FRACTION = 0.95

# Preferred (nominal) mantissas of one-third-octave mid-band frequencies (ISO 266,
# IEC 61260-1:2014 Annex E), indexed by n mod 10 where f_m = 10^(n/10).
_NOMINAL_MANTISSA = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)

# Ratio of a band's width to its exact mid-band frequency: 10^(1/20) − 10^(−1/20).
_BAND_WIDTH_RATIO = 10 ** (1 / 20) - 10 ** (-1 / 20)


def _band_index(centres: np.ndarray) -> np.ndarray:
    """Band numbers n (f_m = 10^(n/10)) of nominal centres; InputError if off-nominal."""
    c = np.asarray(centres, dtype=float)
    if c.ndim != 1 or not np.isfinite(c).all() or (c <= 0).any():
        raise InputError(f"centres = {centres!r}: expected positive one-third-octave centres")
    x = 10.0 * np.log10(c)
    n = np.round(x)
    off = np.abs(x - n) > 0.1  # nominal labels sit within 0.05 of the exact value
    if off.any():
        raise InputError(
            f"centres: {c[np.argmax(off)]} Hz is not a one-third-octave centre "
            "(IEC 61260-1: 10^(n/10) Hz, nominally 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 "
            "× 10^k)"
        )
    return n.astype(int)


def third_octave_bands(f_min: float, f_max: float) -> np.ndarray:
    """Nominal mid-band frequencies of the one-third-octave bands in [f_min, f_max].

    A band is included when its exact mid-band frequency 10^(n/10) Hz lies in the
    range, to within the rounding of the nominal label (so ``(0.5, 80)`` gives the
    bands 0.5 … 80 Hz of ISO 2631-1 Table 3).

    Parameters
    ----------
    f_min, f_max
        Range of mid-band frequencies, Hz (0 < f_min <= f_max).

    Returns
    -------
    numpy.ndarray
        Nominal centres, Hz (IEC 61260-1:2014 Annex E / ISO 266 preferred numbers); use
        :func:`band_edges` for the exact edges.

    Examples
    --------
    >>> third_octave_bands(0.8, 3.2).tolist()
    [0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15]
    """
    lo = _number(f_min, "f_min", None)
    hi = _number(f_max, "f_max", None)
    if hi < lo:
        raise InputError(f"f_max = {hi} Hz: expected >= f_min = {lo} Hz")
    n_lo = math.ceil(10.0 * math.log10(lo) - 0.1)
    n_hi = math.floor(10.0 * math.log10(hi) + 0.1)
    n = np.arange(n_lo, n_hi + 1)
    mantissa = np.array(_NOMINAL_MANTISSA)[np.mod(n, 10)]
    return np.round(mantissa * 10.0 ** np.floor_divide(n, 10), 12)


def band_edges(centres: np.ndarray | Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Exact lower and upper edges of one-third-octave bands, Hz (IEC 61260-1, base 10).

    Parameters
    ----------
    centres
        Nominal (or exact) mid-band frequencies, Hz.

    Returns
    -------
    lower, upper : numpy.ndarray
        10^(n/10)·10^(∓1/20) Hz.

    Examples
    --------
    >>> lo, hi = band_edges([1000.0])
    >>> round(float(lo[0]), 2), round(float(hi[0]), 2)
    (891.25, 1122.02)
    """
    n = _band_index(np.atleast_1d(np.asarray(centres, dtype=float)))
    fm = 10.0 ** (n / 10.0)
    return fm * 10 ** (-1 / 20), fm * 10 ** (1 / 20)


def band_power(f: np.ndarray, psd: np.ndarray, centres: np.ndarray | Sequence[float]) -> np.ndarray:
    """Power of a sampled PSD in one-third-octave bands.

    The integral over each band's exact edges of the PSD interpolated linearly between
    the samples (exact for that interpolant, partial end intervals included).

    Parameters
    ----------
    f
        Frequencies, Hz, strictly increasing.
    psd
        One-sided PSD at ``f``, (m/s²)²/Hz.
    centres
        Nominal mid-band frequencies, Hz.

    Returns
    -------
    numpy.ndarray
        Mean square in each band, (m/s²)²; NaN for a band not inside [f[0], f[-1]].
        Divide by the band width (``band_edges``) for the band-mean PSD.
    """
    fa = np.asarray(f, dtype=float)
    sa = np.asarray(psd, dtype=float)
    if fa.ndim != 1 or fa.shape != sa.shape or fa.size < 2:
        raise InputError(
            f"band_power: f {fa.shape} and psd {sa.shape}; expected 1-D arrays of one length"
        )
    if not (np.diff(fa) > 0).all():
        raise InputError("band_power: f must be strictly increasing")
    lower, upper = band_edges(centres)
    # cumulative integral of the linear interpolant, evaluated at any frequency
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (sa[1:] + sa[:-1]) * np.diff(fa))))

    def cumulative(x: np.ndarray) -> np.ndarray:
        i = np.clip(np.searchsorted(fa, x, side="right") - 1, 0, fa.size - 2)
        h = x - fa[i]
        slope = (sa[i + 1] - sa[i]) / (fa[i + 1] - fa[i])
        return cum[i] + sa[i] * h + 0.5 * slope * h**2

    out = cumulative(upper) - cumulative(lower)
    outside = (lower < fa[0]) | (upper > fa[-1])
    out[outside] = np.nan
    return out


@dataclass(frozen=True, eq=False)
class PsdComparison:
    """Target and generated PSD in one-third-octave bands (paper Fig. 7).

    The bands checked (``in_95``) are the smallest set of bands, contiguous or not,
    that holds at least 95 % of the target's power in the compared bands: the bands
    taken in order of decreasing target power until their sum reaches 95 %.

    Attributes
    ----------
    centres
        Nominal mid-band frequencies, Hz.
    lower, upper
        Exact band edges, Hz.
    target
        Band-mean target PSD (band power / band width), (m/s²)²/Hz.
    generated
        Band-mean PSD of the record from Welch's estimate, (m/s²)²/Hz.
    level_db
        10·log10(generated/target), dB (NaN where the target is zero).
    in_95
        Boolean mask of the bands that hold 95 % of the target's power.
    coverage
        Share of the target's power from 0 to fs/2 that the compared bands hold, –.
    f
        Frequencies of the Welch estimate, Hz.
    psd
        Welch PSD of the record, (m/s²)²/Hz.
    fs
        Sample rate of the record, Hz.
    nperseg
        Welch segment length, samples (50 % overlap).
    window
        Welch window name.
    """

    centres: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    target: np.ndarray
    generated: np.ndarray
    level_db: np.ndarray
    in_95: np.ndarray
    coverage: float
    f: np.ndarray
    psd: np.ndarray
    fs: float
    nperseg: int
    window: str

    def max_error_db_95(self) -> float:
        """Largest |level difference| over the bands holding 95 % of the power, dB."""
        return float(np.max(np.abs(self.level_db[self.in_95])))

    def to_frame(self) -> pd.DataFrame:
        """One row per band (SI units in the column names)."""
        return pd.DataFrame(
            {
                "centre_hz": self.centres,
                "lower_hz": self.lower,
                "upper_hz": self.upper,
                "target_psd_m2s4_per_hz": self.target,
                "generated_psd_m2s4_per_hz": self.generated,
                "level_difference_db": self.level_db,
                "in_95": self.in_95,
            }
        )

    def to_json(self) -> str:
        """Bands, the 95 % set, coverage and the largest error as JSON (NaN -> null)."""

        def clean(arr: np.ndarray) -> list[float | None]:
            return [float(x) if math.isfinite(x) else None for x in arr]

        return json.dumps(
            {
                "centre_hz": self.centres.tolist(),
                "target_psd_m2s4_per_hz": clean(self.target),
                "generated_psd_m2s4_per_hz": clean(self.generated),
                "level_difference_db": clean(self.level_db),
                "in_95": self.in_95.tolist(),
                "coverage": self.coverage,
                "max_error_db_95": self.max_error_db_95(),
                "fs_hz": self.fs,
                "welch_nperseg": self.nperseg,
                "welch_window": self.window,
            }
        )


def psd_comparison(
    acc: np.ndarray,
    fs: float,
    spectrum: Spectrum,
    f_min: float | None = None,
    f_max: float | None = None,
    nperseg: int | None = None,
    window: str = "boxcar",
) -> PsdComparison:
    """Compare a record's PSD with a target spectrum in one-third-octave bands (Fig. 7).

    The record's PSD is Welch's estimate (``scipy.signal.welch``, 50 % overlap, mean
    removed per segment); both PSDs are averaged over each band's exact edges; the
    target's band power is the exact integral of the spectrum
    (:meth:`Spectrum.mean_square`).

    Why the default is one boxcar segment over the whole record: a band level already
    averages over the band's B·T frequency bins (B the band width, T the record length),
    which is the most averaging a record of length T allows; cutting it into windowed
    segments does not add any, it adds leakage and window cross-terms between bins. For
    a record from :func:`synthesize` (periodic in T, deterministic amplitudes) this
    estimate is exact, so the comparison checks the synthesis itself; Welch with Hann
    segments of T/4 over 180 s scatters by up to about ±1.8 dB in the 0.5–0.63 Hz bands
    (40 seeds, Gaussian 1.5 Hz / 0.6 Hz) from the estimator alone. For a measured,
    non-periodic record prefer ``window="hann"``, which keeps leakage from the record's
    ends out of weak bands.

    Parameters
    ----------
    acc
        Acceleration record, m/s².
    fs
        Its sample rate, Hz.
    spectrum
        The target PSD, (m/s²)²/Hz, at the record's level (use :meth:`Spectrum.scaled`
        to compare shapes only).
    f_min, f_max
        Range of band centres, Hz. Default: from the lowest band at least 4 Welch bins
        wide to the highest band below fs/2.
    nperseg
        Welch segment length, samples; default: the whole record.
    window
        Welch window (a ``scipy.signal.get_window`` name), default ``"boxcar"``.

    Returns
    -------
    PsdComparison

    Raises
    ------
    InputError
        A record too short, or bands beyond fs/2.
    """
    f, pxx, fs, nperseg = _welch(acc, fs, nperseg, window)
    centres, lower, upper = _compared_bands(fs, nperseg, f_min, f_max)
    width = upper - lower
    generated = band_power(f, pxx, centres) / width
    target_power = np.array([spectrum.mean_square(a, b) for a, b in zip(lower, upper, strict=True)])
    target = target_power / width
    with np.errstate(divide="ignore", invalid="ignore"):
        level_db = np.where(target > 0, 10.0 * np.log10(generated / target), np.nan)
    full = spectrum.mean_square(0.0, fs / 2)
    coverage = float(target_power.sum() / full) if full > 0 else float("nan")
    return PsdComparison(
        centres=centres,
        lower=lower,
        upper=upper,
        target=target,
        generated=generated,
        level_db=level_db,
        in_95=_main_bands(target_power),
        coverage=coverage,
        f=f,
        psd=pxx,
        fs=fs,
        nperseg=nperseg,
        window=str(window),
    )


def _welch(
    acc: np.ndarray, fs: float, nperseg: int | None, window: str
) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Welch PSD of a record (f in Hz, (m/s²)²/Hz), its checked rate (Hz) and segment."""
    x = np.asarray(acc, dtype=float)
    fs = _number(fs, "fs", None)
    if x.ndim != 1 or x.size < 16 or not np.isfinite(x).all():
        raise InputError(f"acc: shape {x.shape}; expected a finite 1-D record of >= 16 samples")
    nperseg = x.size if nperseg is None else _integer(nperseg, "nperseg", None, 8)
    nperseg = min(nperseg, x.size)
    try:
        f, pxx = scipy.signal.welch(
            x, fs=fs, window=window, nperseg=nperseg, noverlap=nperseg // 2, detrend="constant"
        )
    except ValueError as exc:
        raise InputError(f"window = {window!r}: not a usable Welch window ({exc})") from None
    return f, pxx, fs, nperseg


def _compared_bands(
    fs: float, nperseg: int, f_min: float | None, f_max: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nominal centres and exact lower and upper edges (Hz) of the bands compared."""
    df = fs / nperseg
    lo = 4.0 * df / _BAND_WIDTH_RATIO if f_min is None else _number(f_min, "f_min", None)
    hi = (fs / 2) / 10 ** (1 / 20) if f_max is None else _number(f_max, "f_max", None)
    centres = third_octave_bands(lo, hi)
    if centres.size == 0:
        raise InputError(f"no one-third-octave band between {lo:g} Hz and {hi:g} Hz")
    lower, upper = band_edges(centres)
    if upper[-1] > fs / 2 * (1 + 1e-12):
        raise InputError(
            f"f_max = {hi:g} Hz: band {centres[-1]:g} Hz reaches {upper[-1]:g} Hz, above "
            f"fs/2 = {fs / 2:g} Hz"
        )
    return centres, lower, upper


def _main_bands(target_power: np.ndarray) -> np.ndarray:
    """Mask of the smallest set of bands with the largest target power holding >= 95 % of it."""
    total = float(target_power.sum())
    if not total > 0:
        raise InputError("the target has no power in the compared bands")
    order = np.argsort(-target_power, kind="stable")
    cum = np.cumsum(target_power[order])
    k = int(np.searchsorted(cum, _MAIN_FRACTION * total * (1 - 1e-12), side="left")) + 1
    in_95 = np.zeros(target_power.size, dtype=bool)
    in_95[order[:k]] = True
    return in_95
