"""Evaluation metrics of a seat suspension, in plain NumPy (paper §5.2, docs/science.md §3).

The reference implementation used for reporting and testing; the CasADi versions
used inside the optimisation are built elsewhere (``closed_loop``) and are checked
against these.

- :func:`weighted_rms`: frequency-weighted rms acceleration a_w (ISO 2631-1:1997
  clause 6.1, eq. 1), with the weightings of :mod:`workbench.weighting`.
- :func:`tfe`: the transmissibility factor TFE = a_w(seat) / a_w(base) (paper
  eq. 5.17; the SEAT factor of ISO 10326-1 as a fraction), Wd for x and y, Wk for z.
- :func:`travel`, :func:`travel_stats`: suspension travel s_t of q_1 − q_s (the
  paper's maximum deflection relative to the seat base; also peak-to-peak and rms).
- :func:`vdv`: the fourth-power vibration dose value (ISO 2631-1:1997 clause 6.3.2).
- :func:`running_rms`, :func:`mtvv`: the running rms with linear integration and its
  maximum, the maximum transient vibration value (clause 6.3.1, eq. 2, τ = 1 s).
- :func:`crest_factor`: peak over rms of the weighted acceleration (clause 6.2.1).
- :func:`iso_picture`: the whole ISO 2631-1 picture of a seat beside TFE: crest factor,
  MTVV and VDV of seat and base and their ratios, the clause 6.3.3 ratios, the
  unweighted rms to 80 Hz and the peak seat acceleration, with the standard's rules.
- :func:`transmissibility`: the H1 estimate S_xy/S_xx of the base-to-seat
  transmissibility from Welch spectra, with the coherence (paper Fig. 11).

Every metric excludes an initial transient of stated length ``transient`` (s): the
first ``round(transient · fs)`` samples are dropped after filtering (docs/science.md §3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd
import scipy.signal

from workbench.errors import InputError
from workbench.weighting import apply_weighting, axis_weighting

__all__ = [
    "TravelStats",
    "Transmissibility",
    "weighted_rms",
    "tfe",
    "travel",
    "travel_stats",
    "vdv",
    "running_rms",
    "mtvv",
    "crest_factor",
    "iso_picture",
    "record_statistics",
    "CREST_FACTOR_LIMIT",
    "MTVV_RATIO_LIMIT",
    "VDV_RATIO_LIMIT",
    "transmissibility",
    "default_nperseg",
]

TravelKind = Literal["max", "peak_to_peak", "rms"]
TRAVEL_KINDS: tuple[str, ...] = ("max", "peak_to_peak", "rms")

# Welch defaults (docs/science.md §3): ~20 s Hann segments, 50 % overlap, at least this
# many averages when the record allows it.
_SEGMENT_SECONDS = 20.0
_MIN_AVERAGES = 8
_MIN_NPERSEG = 16


# --------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------


def _as_signal(x: object, what: str) -> np.ndarray:
    """A finite, non-empty 1-D float array, or InputError naming ``what``."""
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what}: expected a 1-D array of numbers") from None
    if arr.ndim != 1:
        raise InputError(f"{what}: expected a 1-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise InputError(f"{what}: the record is empty")
    finite = np.isfinite(arr)
    if not np.all(finite):
        bad = int(np.flatnonzero(~finite)[0])
        raise InputError(f"{what}: non-finite value {arr[bad]!r} at sample {bad}")
    return arr


def _as_rate(fs: object, what: str) -> float:
    try:
        val = float(fs)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{what}: sample rate fs={fs!r} is not a number (Hz)") from None
    if not math.isfinite(val) or val <= 0:
        raise InputError(f"{what}: sample rate fs={fs!r} must be finite and > 0 Hz")
    return val


def _transient_samples(n: int, fs: float | None, transient: object, what: str) -> int:
    """Number of leading samples to drop; at least one sample must remain."""
    try:
        t = float(transient)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{what}: transient={transient!r} is not a number (s)") from None
    if not math.isfinite(t) or t < 0:
        raise InputError(f"{what}: transient={transient!r} must be finite and >= 0 s")
    if t == 0:
        return 0
    if fs is None:
        raise InputError(f"{what}: transient={t:g} s needs the sample rate fs (Hz)")
    n0 = int(round(t * fs))
    if n0 >= n:
        raise InputError(
            f"{what}: transient={t:g} s is not shorter than the record "
            f"({n} samples = {n / fs:g} s at fs={fs:g} Hz)"
        )
    return n0


def _same_length(a: np.ndarray, b: np.ndarray, what: str, names: tuple[str, str]) -> None:
    if a.size != b.size:
        raise InputError(
            f"{what}: {names[0]} has {a.size} samples but {names[1]} has {b.size}; "
            "expected records of equal length on the same time base"
        )


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


# --------------------------------------------------------------------------------------
# Weighted rms, TFE, VDV
# --------------------------------------------------------------------------------------


def weighted_rms(signal: np.ndarray, fs: float, name: str, transient: float = 0.0) -> float:
    """Frequency-weighted rms acceleration a_w (ISO 2631-1:1997 clause 6.1, eq. 1).

    The whole record is weighted first (zero initial filter state), then the first
    ``transient`` seconds are dropped, then a_w = sqrt(mean(a_w(t)²)).

    Parameters
    ----------
    signal
        Unweighted acceleration (m/s²), 1-D, sampled at ``fs``.
    fs
        Sample rate (Hz); see :func:`workbench.weighting.discretize` for the minimum.
    name
        Weighting name, one of ``Wb Wc Wd We Wf Wj Wk``.
    transient
        Initial time excluded from the rms (s), shorter than the record.

    Returns
    -------
    float
        Weighted rms acceleration (m/s²).

    Raises
    ------
    InputError
        On a non-finite or empty record, a bad rate or name, or a transient not
        shorter than the record.
    """
    what = f"weighted_rms({name!r})"
    a = _as_signal(signal, f"{what} signal")
    fs_val = _as_rate(fs, what)
    n0 = _transient_samples(a.size, fs_val, transient, what)
    return _rms(apply_weighting(a, fs_val, name)[n0:])


def tfe(
    seat_acc: np.ndarray,
    base_acc: np.ndarray,
    fs: float,
    axis: str = "x",
    weighting: str | None = None,
    transient: float = 0.0,
) -> float:
    """Transmissibility factor TFE = a_w(seat) / a_w(base) (paper eq. 5.17).

    The ratio of the frequency-weighted rms accelerations of the seat (mass 1) and
    of the seat base: the SEAT factor of ISO 10326-1 as a fraction (docs/science.md §3).

    Parameters
    ----------
    seat_acc
        Seat (mass 1) acceleration (m/s²), 1-D.
    base_acc
        Base acceleration (m/s²), same length and time base as ``seat_acc``.
    fs
        Sample rate (Hz).
    axis
        ``"x"``, ``"y"`` (weighting Wd) or ``"z"`` (Wk); ignored when ``weighting``
        is given.
    weighting
        Weighting name overriding the axis' own, e.g. ``"Wb"``.
    transient
        Initial time excluded from both rms values (s).

    Returns
    -------
    float
        TFE (-); below 1 the seat isolates, above 1 it amplifies.

    Raises
    ------
    InputError
        On records of different length, non-finite values, an unknown axis or
        weighting, a transient not shorter than the record, or a base record whose
        weighted rms is zero (TFE undefined).
    """
    name = weighting if weighting is not None else axis_weighting(axis)
    seat = _as_signal(seat_acc, "tfe seat_acc")
    base = _as_signal(base_acc, "tfe base_acc")
    _same_length(seat, base, "tfe", ("seat_acc", "base_acc"))
    aw_base = weighted_rms(base, fs, name, transient)
    if aw_base == 0.0:
        raise InputError(f"tfe: base_acc has zero {name}-weighted rms; TFE is undefined")
    return weighted_rms(seat, fs, name, transient) / aw_base


def vdv(signal: np.ndarray, fs: float, name: str | None = None, transient: float = 0.0) -> float:
    """Fourth-power vibration dose value (ISO 2631-1:1997 clause 6.3.2).

    VDV = (∫ a(t)⁴ dt)^(1/4) over the evaluated record, the integral taken as the
    sum of a⁴ times the sample interval 1/fs (rectangle rule), after the optional
    weighting and after dropping the first ``transient`` seconds.

    Parameters
    ----------
    signal
        Acceleration (m/s²), 1-D.
    fs
        Sample rate (Hz).
    name
        Weighting applied first (e.g. ``"Wd"``); ``None`` for the unweighted value.
    transient
        Initial time excluded (s).

    Returns
    -------
    float
        VDV (m/s^1.75).

    Raises
    ------
    InputError
        On a non-finite or empty record, a bad rate or name, or a transient not
        shorter than the record.
    """
    what = "vdv" if name is None else f"vdv({name!r})"
    a = _as_signal(signal, f"{what} signal")
    fs_val = _as_rate(fs, what)
    n0 = _transient_samples(a.size, fs_val, transient, what)
    if name is not None:
        a = apply_weighting(a, fs_val, name)
    return float(np.sum(np.power(a[n0:], 4)) / fs_val) ** 0.25


#: ISO 2631-1:1997 clause 6.2.1: above this crest factor the basic method (a_w) may
#: underestimate the effect of shocks; MTVV and VDV are reported besides a_w.
CREST_FACTOR_LIMIT = 9.0
#: Clause 6.3.3, eq. 4 and 5: the additional methods matter beyond these ratios.
MTVV_RATIO_LIMIT = 1.5
VDV_RATIO_LIMIT = 1.75
#: The unweighted seat acceleration is reported band-limited to this frequency, Hz.
UNWEIGHTED_BAND = 80.0


def _weighted(signal: np.ndarray, fs: float, name: str | None, transient: float, what: str):
    a = _as_signal(signal, f"{what} signal")
    fs_val = _as_rate(fs, what)
    n0 = _transient_samples(a.size, fs_val, transient, what)
    if name is not None:
        a = apply_weighting(a, fs_val, name)
    return a[n0:], fs_val


def running_rms(signal: np.ndarray, fs: float, tau: float = 1.0) -> np.ndarray:
    """Running rms with linear integration (ISO 2631-1:1997 eq. 2), m/s².

    a(t0) = [1/τ ∫_{t0−τ}^{t0} a²(t) dt]^½, the integral as the sum of the last
    round(τ fs) samples' a² times 1/fs, for every t0 with a whole window inside the
    record (the first value at the window's end).

    Parameters
    ----------
    signal
        Acceleration, m/s² (already weighted if the weighted value is wanted).
    fs
        Sample rate, Hz.
    tau
        Integration time, s (the standard's 1 s).
    """
    a = np.asarray(signal, dtype=float)
    n = max(1, int(round(tau * fs)))
    if a.size < n:
        raise InputError(f"running rms: the record ({a.size / fs:.3g} s) is shorter than τ {tau} s")
    c = np.concatenate([[0.0], np.cumsum(a * a)])
    return np.sqrt(np.maximum(c[n:] - c[:-n], 0.0) / n)


def mtvv(
    signal: np.ndarray, fs: float, name: str | None = None, transient: float = 0.0, tau: float = 1.0
) -> float:
    """Maximum transient vibration value, the largest running rms (clause 6.3.1), m/s².

    The weighting ``name`` is applied first (None: unweighted), the transient dropped,
    then the maximum of :func:`running_rms` with integration time ``tau``.

    Parameters
    ----------
    signal : numpy.ndarray
        Acceleration, m/s², 1-D.
    fs : float
        Sample rate, Hz.
    name : str or None
        Frequency weighting to apply first (e.g. ``"Wd"``), or None for none.
    transient : float
        Initial time excluded, s.
    tau : float
        Integration time of the running rms, s (the standard's 1 s).

    Returns
    -------
    float
        MTVV, m/s².
    """
    a, fs_val = _weighted(signal, fs, name, transient, "mtvv")
    return float(running_rms(a, fs_val, tau).max())


def crest_factor(
    signal: np.ndarray, fs: float, name: str | None = None, transient: float = 0.0
) -> float:
    """Crest factor: the largest |a| over the rms of the (weighted) acceleration (–).

    Parameters
    ----------
    signal : numpy.ndarray
        Acceleration, m/s², 1-D.
    fs : float
        Sample rate, Hz.
    name : str or None
        Frequency weighting to apply first (e.g. ``"Wd"``), or None for none.
    transient : float
        Initial time excluded, s.

    Returns
    -------
    float
        Crest factor (–); NaN for a record of zero rms.
    """
    a, _ = _weighted(signal, fs, name, transient, "crest factor")
    rms = _rms(a)
    return float(np.abs(a).max() / rms) if rms > 0 else math.nan


def iso_picture(
    seat_acc: np.ndarray,
    base_acc: np.ndarray,
    fs: float,
    name: str,
    transient: float = 0.0,
) -> dict[str, float | bool | str]:
    """The ISO 2631-1 picture of a seat beside TFE (SI units).

    Keys: ``crest_factor`` (seat, weighted), ``aw_seat``, ``vdv_seat``, ``vdv_base``,
    ``vdv_ratio`` (seat / base), ``mtvv_seat``, ``mtvv_base``, ``mtvv_ratio``,
    ``mtvv_aw`` (seat MTVV / a_w, eq. 4), ``vdv_aw`` (seat VDV / (a_w T^¼), eq. 5, T the
    evaluated duration), ``rms_unweighted`` (seat, band-limited to 80 Hz by a zero-phase
    4th-order Butterworth low-pass), ``peak_acceleration`` (seat, unweighted, |q̈1| max),
    and the rules: ``crest_factor_high`` (above 9: report MTVV and VDV besides a_w,
    clause 6.2.1), ``mtvv_aw_high`` (above 1.5), ``vdv_aw_high`` (above 1.75), and
    ``iso_rule``, a sentence saying which applies.

    Parameters
    ----------
    seat_acc, base_acc
        Seat (mass 1) and base accelerations, m/s², the same length.
    fs
        Sample rate, Hz.
    name
        The axis's weighting (``"Wd"``, ``"Wk"``).
    transient
        Initial time excluded, s.
    """
    seat, fs_val = _weighted(seat_acc, fs, name, transient, "seat acceleration")
    base, _ = _weighted(base_acc, fs, name, transient, "base acceleration")
    raw, _ = _weighted(seat_acc, fs, None, transient, "seat acceleration")
    aw = _rms(seat)
    duration = seat.size / fs_val
    vdv_s = float(np.sum(seat**4) / fs_val) ** 0.25
    vdv_b = float(np.sum(base**4) / fs_val) ** 0.25
    mtvv_s = float(running_rms(seat, fs_val).max())
    mtvv_b = float(running_rms(base, fs_val).max())
    full = np.asarray(seat_acc, dtype=float)
    if fs_val / 2 > UNWEIGHTED_BAND:
        sos = scipy.signal.butter(4, UNWEIGHTED_BAND, fs=fs_val, output="sos")
        full = scipy.signal.sosfiltfilt(sos, full)
    band = full[full.size - seat.size :]
    crest = float(np.abs(seat).max() / aw) if aw > 0 else math.nan
    out: dict[str, float | bool | str] = {
        "crest_factor": crest,
        "aw_seat": aw,
        "vdv_seat": vdv_s,
        "vdv_base": vdv_b,
        "vdv_ratio": vdv_s / vdv_b if vdv_b > 0 else math.nan,
        "mtvv_seat": mtvv_s,
        "mtvv_base": mtvv_b,
        "mtvv_ratio": mtvv_s / mtvv_b if mtvv_b > 0 else math.nan,
        "mtvv_aw": mtvv_s / aw if aw > 0 else math.nan,
        "vdv_aw": vdv_s / (aw * duration**0.25) if aw > 0 else math.nan,
        "rms_unweighted": _rms(band),
        "peak_acceleration": float(np.abs(raw).max()),
    }
    out["crest_factor_high"] = bool(crest > CREST_FACTOR_LIMIT)
    out["mtvv_aw_high"] = bool(out["mtvv_aw"] > MTVV_RATIO_LIMIT)
    out["vdv_aw_high"] = bool(out["vdv_aw"] > VDV_RATIO_LIMIT)
    if out["crest_factor_high"] or out["mtvv_aw_high"] or out["vdv_aw_high"]:
        out["iso_rule"] = (
            "shocks matter (crest factor above 9, or MTVV/a_w above 1.5, or VDV/(a_w T^1/4) "
            "above 1.75): judge by MTVV and VDV besides a_w (ISO 2631-1 clauses 6.2.1, 6.3.3)"
        )
    else:
        out["iso_rule"] = "the basic method (a_w) suffices (ISO 2631-1 clause 6.2.1)"
    return out


# --------------------------------------------------------------------------------------
# Travel
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TravelStats:
    """Suspension travel of one record (docs/science.md §3).

    Parameters
    ----------
    max
        max |q_1 − q_s| over the evaluated record (m): the paper's s_t, the default.
    peak_to_peak
        max(q_1 − q_s) − min(q_1 − q_s) (m).
    rms
        sqrt(mean((q_1 − q_s)²)) (m), about zero (the mean is not removed).
    """

    max: float
    peak_to_peak: float
    rms: float

    def to_json(self) -> dict[str, float]:
        """Plain-data form, lengths in metres."""
        return {"max": self.max, "peak_to_peak": self.peak_to_peak, "rms": self.rms}

    def to_frame(self) -> pd.DataFrame:
        """One-row table with columns ``max_m``, ``peak_to_peak_m``, ``rms_m``."""
        return pd.DataFrame(
            [{"max_m": self.max, "peak_to_peak_m": self.peak_to_peak, "rms_m": self.rms}]
        )


def travel_stats(
    relative_displacement: np.ndarray, fs: float | None = None, transient: float = 0.0
) -> TravelStats:
    """All three travel measures of a suspension deflection record.

    Parameters
    ----------
    relative_displacement
        Suspension deflection q_1 − q_s (m), 1-D.
    fs
        Sample rate (Hz); needed only when ``transient`` > 0.
    transient
        Initial time excluded (s).

    Returns
    -------
    TravelStats
        max |q_1 − q_s|, peak-to-peak and rms (m).

    Raises
    ------
    InputError
        On a non-finite or empty record, or a transient without ``fs`` or not
        shorter than the record.
    """
    d = _as_signal(relative_displacement, "travel relative_displacement")
    fs_val = None if fs is None else _as_rate(fs, "travel")
    d = d[_transient_samples(d.size, fs_val, transient, "travel") :]
    return TravelStats(
        max=float(np.max(np.abs(d))),
        peak_to_peak=float(np.max(d) - np.min(d)),
        rms=_rms(d),
    )


def travel(
    relative_displacement: np.ndarray,
    kind: TravelKind = "max",
    fs: float | None = None,
    transient: float = 0.0,
) -> float:
    """Suspension travel s_t of a deflection record (docs/science.md §3).

    Parameters
    ----------
    relative_displacement
        Suspension deflection q_1 − q_s (m), 1-D.
    kind
        ``"max"`` (max |q_1 − q_s|, the paper's maximum deflection relative to the
        seat base; default), ``"peak_to_peak"`` or ``"rms"``.
    fs
        Sample rate (Hz); needed only when ``transient`` > 0.
    transient
        Initial time excluded (s).

    Returns
    -------
    float
        The travel (m).

    Raises
    ------
    InputError
        On an unknown ``kind``, a non-finite or empty record, or a bad transient.
    """
    if kind not in TRAVEL_KINDS:
        raise InputError(f"travel kind={kind!r}: expected one of {', '.join(TRAVEL_KINDS)}")
    return float(getattr(travel_stats(relative_displacement, fs, transient), kind))


# --------------------------------------------------------------------------------------
# Transmissibility (H1 estimate)
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Transmissibility:
    """H1 estimate of the base-to-seat transmissibility (paper Fig. 11).

    Parameters
    ----------
    f
        Frequencies (Hz), 0 to fs/2 in steps of fs/nperseg.
    h1
        |S_xy / S_xx| (-), x the base and y the seat acceleration; NaN at 0 Hz
        (the segment means are removed) and where the base has no power.
    phase
        Angle of S_xy / S_xx (rad), seat relative to base; NaN where h1 is.
    coherence
        Magnitude-squared coherence |S_xy|² / (S_xx S_yy) (-), 0 to 1; NaN where
        h1 is NaN.
    fs
        Sample rate of the records (Hz).
    nperseg
        Welch segment length (samples).
    n_averages
        Number of Hann segments averaged (50 % overlap).
    """

    f: np.ndarray
    h1: np.ndarray
    phase: np.ndarray
    coherence: np.ndarray
    fs: float
    nperseg: int
    n_averages: int

    def to_frame(self) -> pd.DataFrame:
        """Table with columns ``f_Hz``, ``h1``, ``phase_rad``, ``coherence``."""
        return pd.DataFrame(
            {"f_Hz": self.f, "h1": self.h1, "phase_rad": self.phase, "coherence": self.coherence}
        )

    def to_json(self) -> dict:
        """Plain-data form (lists; NaN as ``None``) with fs, nperseg, n_averages."""

        def listed(x: np.ndarray) -> list[float | None]:
            return [None if not np.isfinite(v) else float(v) for v in x]

        return {
            "fs": self.fs,
            "nperseg": self.nperseg,
            "n_averages": self.n_averages,
            "f_Hz": listed(self.f),
            "h1": listed(self.h1),
            "phase_rad": listed(self.phase),
            "coherence": listed(self.coherence),
        }


def _n_averages(n: int, nperseg: int) -> int:
    step = nperseg - nperseg // 2
    return 0 if n < nperseg else 1 + (n - nperseg) // step


def default_nperseg(n: int, fs: float) -> int:
    """Default Welch segment length for :func:`transmissibility`.

    The power of two nearest to 20 s of samples (resolution ≈ 0.05 Hz), halved
    until the record holds at least 8 Hann segments at 50 % overlap, and never
    below 16 samples (nor above the record).

    Parameters
    ----------
    n
        Record length (samples).
    fs
        Sample rate (Hz).

    Returns
    -------
    int
        Segment length (samples).
    """
    nperseg = 2 ** max(4, round(math.log2(_SEGMENT_SECONDS * fs)))
    while nperseg > _MIN_NPERSEG and _n_averages(n, nperseg) < _MIN_AVERAGES:
        nperseg //= 2
    return min(nperseg, n)


def transmissibility(
    base_acc: np.ndarray,
    seat_acc: np.ndarray,
    fs: float,
    nperseg: int | None = None,
    transient: float = 0.0,
) -> Transmissibility:
    """H1 transmissibility estimate from base to seat with its coherence.

    H1(f) = S_xy(f) / S_xx(f), with x the base and y the seat acceleration and
    S_xy = E[X* Y] the Welch cross spectrum (``scipy.signal.csd``), S_xx the Welch
    auto spectrum; Hann window, 50 % overlap, mean removed per segment. H1 is
    unbiased by noise on the seat signal; the coherence |S_xy|²/(S_xx S_yy) says
    where the estimate can be trusted (near 1: linear, noise-free relation).

    Parameters
    ----------
    base_acc
        Base acceleration (m/s²), 1-D (the input).
    seat_acc
        Seat acceleration (m/s²), same length and time base (the output).
    fs
        Sample rate (Hz).
    nperseg
        Segment length (samples, 16 to the record length); default
        :func:`default_nperseg` (about 20 s, a power of two).
    transient
        Initial time excluded (s).

    Returns
    -------
    Transmissibility
        f (Hz), |H1| (-), phase (rad), coherence (-), with the Welch settings.

    Raises
    ------
    InputError
        On records of different length, non-finite values, a bad ``nperseg`` or a
        transient not shorter than the record.
    """
    x = _as_signal(base_acc, "transmissibility base_acc")
    y = _as_signal(seat_acc, "transmissibility seat_acc")
    _same_length(x, y, "transmissibility", ("base_acc", "seat_acc"))
    fs_val = _as_rate(fs, "transmissibility")
    n0 = _transient_samples(x.size, fs_val, transient, "transmissibility")
    x, y = x[n0:], y[n0:]
    seg = _segment_length(nperseg, x.size, fs_val)
    if x.size < _MIN_NPERSEG:
        raise InputError(
            f"transmissibility: the evaluated record has {x.size} samples; "
            f"at least {_MIN_NPERSEG} are needed"
        )
    opts = {
        "fs": fs_val,
        "window": "hann",
        "nperseg": seg,
        "noverlap": seg // 2,
        "detrend": "constant",
        "scaling": "density",
    }
    f, pxy = scipy.signal.csd(x, y, **opts)
    _, pxx = scipy.signal.welch(x, **opts)
    _, pyy = scipy.signal.welch(y, **opts)
    h, coh = _h1_and_coherence(f, pxy, pxx, pyy)
    return Transmissibility(
        f=f,
        h1=np.abs(h),
        phase=np.angle(h),
        coherence=np.clip(coh, 0.0, 1.0),
        fs=fs_val,
        nperseg=seg,
        n_averages=_n_averages(x.size, seg),
    )


def _segment_length(nperseg: int | None, n: int, fs: float) -> int:
    """The Welch segment of :func:`transmissibility`: checked, or :func:`default_nperseg`."""
    if nperseg is None:
        return default_nperseg(n, fs)
    if isinstance(nperseg, bool) or not isinstance(nperseg, int | np.integer):
        raise InputError(f"transmissibility: nperseg={nperseg!r} must be an integer")
    seg = int(nperseg)
    if not _MIN_NPERSEG <= seg <= n:
        raise InputError(
            f"transmissibility: nperseg={seg} must lie between {_MIN_NPERSEG} and the "
            f"evaluated record length {n} samples"
        )
    return seg


def _h1_and_coherence(
    f: np.ndarray, pxy: np.ndarray, pxx: np.ndarray, pyy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """H1 = S_xy/S_xx (complex) and the coherence, NaN where they are not estimated."""
    # No estimate at 0 Hz (the mean of each segment is removed, what is left there is
    # leakage) nor where the base has no power.
    tiny = np.finfo(float).eps * max(float(np.max(pxx)), np.finfo(float).tiny)
    has_x = (pxx > tiny) & (f > 0)
    h = np.full(f.shape, np.nan, dtype=complex)
    np.divide(pxy, pxx, out=h, where=has_x)
    denom = pxx * pyy
    has_xy = has_x & (denom > 0)
    coh = np.full(f.shape, np.nan)
    np.divide(np.abs(pxy) ** 2, denom, out=coh, where=has_xy)
    return h, coh


def record_statistics(tfes: list[float], travels: list[float]) -> dict[str, float]:
    """TFE mean and 95th percentile and the maximum travel's mean and 95th percentile.

    Over several records, with linear interpolation between order statistics (numpy's
    default).

    Parameters
    ----------
    tfes : list of float
        TFE of each record.
    travels : list of float
        Maximum suspension travel of each record, m.

    Returns
    -------
    dict
        ``tfe_mean``, ``tfe_p95``, ``travel_mean``, ``travel_p95`` (m).
    """
    return {
        "tfe_mean": float(np.mean(tfes)),
        "tfe_p95": float(np.percentile(tfes, 95)),
        "travel_mean": float(np.mean(travels)),
        "travel_p95": float(np.percentile(travels, 95)),
    }
