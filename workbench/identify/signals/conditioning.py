"""Conditioning a record's signals: units to SI, one uniform time grid, resampling,
velocity from the stroke, trimming and splitting (steps 2–6 of
:mod:`workbench.identify.signals`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal as sps

from workbench.errors import InputError
from workbench.identify.signals.spec import (
    QUANTITIES,
    SignalSpec,
    VelocityFilter,
    input_unit_factor,
    unit_factor,
)
from workbench.identify.signals.tables import read_mat, read_table

__all__ = ["RecordSignals", "derive_velocity", "read_signals", "resample", "split_signals"]

_UNIFORM_TOL = 0.01  # relative spread of time steps still called uniform


def resample(values: np.ndarray, rate_in: float, rate_out: float) -> np.ndarray:
    """Resample a uniformly sampled signal with a zero-phase anti-alias low-pass.

    ``scipy.signal.resample_poly`` with ``up/down = rate_out/rate_in`` as a fraction
    (denominator at most 1000): a polyphase FIR low-pass (Kaiser window, β = 5) at the
    lower of the two Nyquist frequencies, whose delay is removed (linear phase → zero
    phase); the ends are padded along the line through the end values.

    Parameters
    ----------
    values
        Samples at ``rate_in``.
    rate_in, rate_out
        Sampling rates (Hz).

    Returns
    -------
    numpy.ndarray
        Samples at ``rate_out``, ``ceil(n · up/down)`` of them.

    Raises
    ------
    ValueError
        When the ratio is not a fraction with a denominator ≤ 1000 (to 1e-9).
    """
    ratio = Fraction(rate_out / rate_in).limit_denominator(1000)
    if abs(float(ratio) - rate_out / rate_in) > 1e-9 * rate_out / rate_in:
        raise ValueError(
            f"rate ratio {rate_out:g}/{rate_in:g} Hz is not a fraction p/q with q <= 1000"
        )
    if ratio == 1:
        return np.asarray(values, dtype=float).copy()
    return sps.resample_poly(values, ratio.numerator, ratio.denominator, padtype="line")


def derive_velocity(t: np.ndarray, x: np.ndarray, filt: VelocityFilter) -> np.ndarray:
    """Velocity (m/s) from a uniformly sampled stroke (m), without phase lag.

    Parameters
    ----------
    t
        Time (s), uniform steps.
    x
        Stroke (m).
    filt
        The method (see :class:`VelocityFilter`, which states gain and phase).

    Returns
    -------
    numpy.ndarray
        dx/dt (m/s) at every sample.

    Raises
    ------
    InputError
        A cutoff at or above the Nyquist frequency, or a Savitzky–Golay window too
        short for its polynomial or longer than the record.
    """
    dt = float(np.median(np.diff(t)))
    rate = 1.0 / dt
    if filt.method == "butterworth":
        assert filt.cutoff_hz is not None
        if not filt.cutoff_hz < 0.5 * rate:
            raise InputError(
                f"key 'signals.velocity_filter.cutoff_hz' = {filt.cutoff_hz:g} Hz: expected "
                f"below the Nyquist frequency {0.5 * rate:g} Hz"
            )
        sos = sps.butter(filt.order, filt.cutoff_hz, fs=rate, output="sos")
        return np.gradient(sps.sosfiltfilt(sos, x), t)
    if filt.method == "savgol":
        assert filt.window_s is not None
        window = int(round(filt.window_s * rate))
        window += 1 - window % 2  # odd
        if window <= filt.polyorder or window > x.size:
            raise InputError(
                f"key 'signals.velocity_filter.window_s' = {filt.window_s:g} s gives {window} "
                f"samples at {rate:g} Hz; expected more than polyorder {filt.polyorder} and at "
                f"most the record's {x.size}"
            )
        return sps.savgol_filter(x, window, filt.polyorder, deriv=1, delta=dt, mode="interp")
    return np.gradient(x, t)


@dataclass(frozen=True, eq=False)
class RecordSignals:
    """One record's signals in SI on a uniform time grid.

    Attributes
    ----------
    t
        Time (s).
    x
        Stroke (m), or None (an excitation record).
    force
        Force (N), or None (an excitation record).
    v
        Velocity column as given (m/s), or None when the file has none.
    v_derived
        Velocity derived from the stroke by the declared filter (m/s), or None.
    u
        The input per sample in the element's SI unit (A, V, Pa), or None.
    a
        Acceleration (m/s²) of an excitation record, or None.
    info
        What was done: format, mapping, units, rates, time, resampling, velocity, trim,
        split, samples.
    """

    t: np.ndarray = field(repr=False)
    x: np.ndarray | None = field(repr=False)
    force: np.ndarray | None = field(repr=False)
    v: np.ndarray | None = field(default=None, repr=False)
    v_derived: np.ndarray | None = field(default=None, repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    info: dict[str, Any] = field(default_factory=dict)
    a: np.ndarray | None = field(default=None, repr=False)

    def segment(self, keep: np.ndarray, **info: Any) -> RecordSignals:
        """The samples where ``keep`` is true, with ``info`` added to the log.

        Parameters
        ----------
        keep
            Boolean mask over the samples.
        **info
            Entries added to :attr:`info` (e.g. ``trim_s``, ``part``).
        """

        def cut(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[keep]

        return RecordSignals(
            self.t[keep],
            cut(self.x),
            cut(self.force),
            cut(self.v),
            cut(self.v_derived),
            cut(self.u),
            {**self.info, **info, "samples": int(np.count_nonzero(keep))},
            cut(self.a),
        )


def _uniform(t: np.ndarray) -> bool:
    dt = np.diff(t)
    med = float(np.median(dt))
    return med > 0 and float(np.max(np.abs(dt - med))) <= _UNIFORM_TOL * med


def _raw_signals(path: Path, spec: SignalSpec) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Quantity → raw values (file units), and how they were read."""
    fmt = spec.format
    if fmt == "auto":
        fmt = "mat" if path.suffix.lower() == ".mat" else "csv"
    if fmt == "mat":
        values = read_mat(path, list(spec.columns))
        raw = {qty: values[name] for name, qty in spec.columns.items()}
        return raw, {"format": "mat", "variables": dict(spec.columns)}
    # only the mapped columns are read as numbers: the others may hold anything
    table = read_table(
        path, spec.delimiter, spec.header, spec.decimal, spec.skip_rows, spec.columns
    )
    raw = {qty: table.data[:, k] for k, qty in enumerate(spec.columns.values())}
    info = {
        "format": "csv",
        "delimiter": table.delimiter,
        "header": table.names is not None,
        "columns": dict(spec.columns),
    }
    return raw, info


def read_signals(
    path: str | Path,
    spec: SignalSpec,
    input_unit: str = "A",
    input_range: tuple[float, float] | None = None,
    derive: bool = False,
) -> RecordSignals:
    """Read one record file into SI signals on one uniform time grid (steps 1–6 of
    :mod:`workbench.identify.signals`, without the split: see :func:`split_signals`).

    Parameters
    ----------
    path
        The record file (CSV/TXT or MAT).
    spec
        How to read it.
    input_unit
        SI unit of the element's input (for ``u``): ``"A"``, ``"V"``, ``"Pa"`` or ``"N"``.
    input_range
        Physical range of the input (lower, upper) in that unit; ``u`` outside it (by more
        than ``spec.u_tolerance``) is refused.
    derive
        Derive the velocity from the stroke by ``spec.velocity_filter`` (required then).

    Returns
    -------
    RecordSignals

    Raises
    ------
    InputError
        A missing column or variable, time that does not increase or repeats without a
        declared rate, a declared rate the time column contradicts, signals whose rates
        or lengths cannot be reconciled, a trim outside the record, or an input out of
        its physical range. The message names the file and the key.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise InputError("record file not found", src)
    raw, info = _raw_signals(path, spec)
    # 2. units to SI (eq. value_SI = factor * value)
    si, info["units"] = _to_si(raw, spec, input_unit, src)
    # 3. time and 4. rates of every signal
    rates, t0, time_note = _rates(si, spec, src)
    signals = {q: v for q, v in si.items() if q != "t"}
    ref = _reconciled_durations(signals, rates, src)
    info["rates_hz"] = {q: rates[q] for q in rates}
    info["time"] = time_note
    signals, target, info["resample"] = _common_rate(signals, rates, ref, spec, src)
    n = min(v.size for v in signals.values())
    signals = {q: v[:n] for q, v in signals.items()}
    t = _time_grid(si, spec, t0, target, n)
    info["rate_hz"] = target
    # input range, in SI (linear interpolation keeps u within its measured values)
    u = signals.get("u")
    if u is not None and input_range is not None:
        u, info["u_clipped_samples"] = _within_input_range(u, input_range, spec, t, input_unit, src)
    # 5. velocity from the stroke
    v_derived = None
    if derive:
        v_derived, info["velocity"] = _derived_velocity(t, signals, spec, src)
    else:
        info["velocity"] = "column" if "v" in signals else None
    rec = RecordSignals(
        t,
        signals.get("x"),
        signals.get("F"),
        signals.get("v"),
        v_derived,
        u,
        {**info, "samples": n},
        signals.get("a"),
    )
    # 6. trim
    if spec.trim is not None:
        rec = _trimmed(rec, spec.trim, src)
    return rec


def _to_si(
    raw: dict[str, np.ndarray], spec: SignalSpec, input_unit: str, src: str
) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Every signal in SI (value_SI = factor · value), and the unit each was in."""
    si: dict[str, np.ndarray] = {}
    units_used: dict[str, str] = {}
    for qty, vals in raw.items():
        if qty == "u":
            unit = spec.units.get("u", input_unit)
            factor = input_unit_factor(unit, input_unit, "signals.units.u", src)
        else:
            unit = spec.units.get(qty, QUANTITIES[qty])
            factor = unit_factor(qty, unit, f"signals.units.{qty}", src)
        si[qty] = factor * np.asarray(vals, dtype=float)
        units_used[qty] = unit
    return si, units_used


def _rates(
    si: dict[str, np.ndarray], spec: SignalSpec, src: str
) -> tuple[dict[str, float], float, str]:
    """Every signal's rate (Hz), the first time (s) and how the time was found."""
    rates: dict[str, float] = {}
    t0 = 0.0
    time_note = "no time column: rebuilt from sample_rate"
    if "t" in si:
        t0 = float(si["t"][0])
        rates["t"], time_note = _time_column_rate(si["t"], spec, src)
    _signal_rates(si, spec, rates, src)
    return rates, t0, time_note


def _time_grid(
    si: dict[str, np.ndarray], spec: SignalSpec, t0: float, rate: float, n: int
) -> np.ndarray:
    """The time (s) of the n samples: the time column if intact and kept, else rebuilt."""
    if "t" in si and spec.resample is None and _uniform(si["t"]):
        return si["t"][:n]
    return t0 + np.arange(n) / rate


def _time_column_rate(t: np.ndarray, spec: SignalSpec, src: str) -> tuple[float, str]:
    """The rate (Hz) of the time column, and how it was found (intact or rebuilt)."""
    steps = np.diff(t)
    bad = np.nonzero(steps < 0)[0]
    if bad.size:
        k = int(bad[0]) + 1
        raise InputError(
            f"sample {k + 1}: time {t[k]:g} s goes back (previous {t[k - 1]:g} s)", src
        )
    if _uniform(t):
        rate_t = 1.0 / float(np.median(steps))
        if spec.sample_rate is not None and abs(rate_t / spec.sample_rate - 1) > 0.01:
            raise InputError(
                f"key 'signals.sample_rate' = {spec.sample_rate:g} Hz cannot be reconciled "
                f"with the time column ({rate_t:.6g} Hz)",
                src,
            )
        return rate_t, f"time column ({rate_t:.6g} Hz)"
    repeated = int(np.count_nonzero(steps == 0))
    why = (
        f"{repeated} repeated values (printed too coarsely)"
        if repeated
        else f"uneven steps {steps.min():.3g}–{steps.max():.3g} s"
    )
    if spec.sample_rate is None:
        raise InputError(
            f"the time column has {why}; declare signals.sample_rate (Hz) to rebuild it",
            src,
        )
    span = (t.size - 1) / spec.sample_rate
    if abs(span - (t[-1] - t[0])) > max(2 * steps.max(), 0.01 * span):
        raise InputError(
            f"key 'signals.sample_rate' = {spec.sample_rate:g} Hz cannot be reconciled "
            f"with the time column: {t.size} samples span {t[-1] - t[0]:.6g} s, the "
            f"rate gives {span:.6g} s",
            src,
        )
    rate_t = spec.sample_rate
    return rate_t, f"time column had {why}: rebuilt from sample_rate {rate_t:g} Hz"


def _signal_rates(
    si: dict[str, np.ndarray], spec: SignalSpec, rates: dict[str, float], src: str
) -> None:
    """Add to ``rates`` the rate (Hz) of every signal but the time column."""
    n_t = si["t"].size if "t" in si else None
    for qty, vals in si.items():
        if qty == "t":
            continue
        if qty in spec.sample_rates:
            rates[qty] = spec.sample_rates[qty]
        elif n_t is not None and vals.size == n_t:
            rates[qty] = rates["t"]
        elif spec.sample_rate is not None and n_t is None:
            rates[qty] = spec.sample_rate
        else:
            length = "" if n_t is None else f" ({vals.size} samples, the time column {n_t})"
            raise InputError(
                f"no sampling rate for {qty!r}{length}; declare signals.sample_rate or "
                f"signals.sample_rates.{qty} (Hz)",
                src,
            )


def _reconciled_durations(signals: dict[str, np.ndarray], rates: dict[str, float], src: str) -> str:
    """The fastest signal, after checking that all last equally long (1.5 samples)."""
    durations = {q: v.size / rates[q] for q, v in signals.items()}
    ref = max(durations, key=lambda q: rates[q])
    for qty, dur in durations.items():
        slack = 1.5 / min(rates[qty], rates[ref])
        if abs(dur - durations[ref]) > slack:
            raise InputError(
                f"signals cannot be reconciled: {qty!r} lasts {dur:.6g} s ({signals[qty].size} "
                f"samples at {rates[qty]:g} Hz), {ref!r} lasts {durations[ref]:.6g} s "
                f"({signals[ref].size} at {rates[ref]:g} Hz); check signals.sample_rate(s)",
                src,
            )
    return ref


def _common_rate(
    signals: dict[str, np.ndarray],
    rates: dict[str, float],
    ref: str,
    spec: SignalSpec,
    src: str,
) -> tuple[dict[str, np.ndarray], float, dict[str, Any] | None]:
    """The signals at one rate (resampled if declared), that rate (Hz), the log entry."""
    distinct = sorted({round(r, 9) for r in rates.values()})
    target = spec.resample
    if target is None and len(distinct) > 1:
        listing = ", ".join(f"{q} {r:g} Hz" for q, r in rates.items())
        raise InputError(
            f"signals come at different rates ({listing}); declare signals.resample = <Hz>",
            src,
        )
    if target is None:
        return signals, rates[ref], None
    out = {}
    for qty, vals in signals.items():
        if qty == "u":  # linear interpolation: no ringing beyond an on/off range
            n_new = math.ceil(vals.size * target / rates[qty])
            out[qty] = np.interp(np.arange(n_new) / target, np.arange(vals.size) / rates[qty], vals)
            continue
        try:
            out[qty] = resample(vals, rates[qty], target)
        except ValueError as exc:
            raise InputError(
                f"signals cannot be reconciled: {qty!r} at {rates[qty]:g} Hz cannot be "
                f"resampled to signals.resample = {target:g} Hz ({exc})",
                src,
            ) from exc
    note = {
        "rate_hz": target,
        "method": "resample_poly (FIR low-pass, Kaiser beta 5, zero phase); u linear",
    }
    return out, target, note


def _within_input_range(
    u: np.ndarray,
    input_range: tuple[float, float],
    spec: SignalSpec,
    t: np.ndarray,
    input_unit: str,
    src: str,
) -> tuple[np.ndarray, int]:
    """``u`` clipped to its physical range, and how many samples were clipped; refused
    beyond ``spec.u_tolerance``."""
    lo, hi = input_range
    tol = spec.u_tolerance
    out_of = np.nonzero((u < lo - tol) | (u > hi + tol))[0]
    if out_of.size:
        k = int(out_of[np.argmax(np.abs(u[out_of] - 0.5 * (lo + hi)))])
        name = next(nm for nm, q in spec.columns.items() if q == "u")
        raise InputError(
            f"input column {name!r} (quantity 'u'): {u[k]:g} {input_unit} at t = "
            f"{t[k]:g} s is outside the physical range [{lo:g}, {hi:g}] {input_unit} "
            f"({out_of.size} samples; signals.u_tolerance = {tol:g})",
            src,
        )
    clipped = int(np.count_nonzero((u < lo) | (u > hi)))
    return np.clip(u, lo, hi), clipped


def _derived_velocity(
    t: np.ndarray, signals: dict[str, np.ndarray], spec: SignalSpec, src: str
) -> tuple[np.ndarray, str]:
    """The velocity from the stroke by the declared filter (one must be declared), and
    the log entry saying how."""
    if spec.velocity_filter is None:
        raise InputError(
            "velocity is derived from the stroke but no filter is declared; set "
            "signals.velocity_filter = { method = 'butterworth', cutoff_hz = ... } "
            "(or 'savgol', 'central')",
            src,
        )
    try:
        v_derived = derive_velocity(t, signals["x"], spec.velocity_filter)
    except InputError as exc:
        raise InputError(str(exc), src) from exc
    return v_derived, "derived: " + spec.velocity_filter.describe()


def _trimmed(rec: RecordSignals, trim: tuple[float, float], src: str) -> RecordSignals:
    """The samples within ``trim`` (s from the first sample), at least 3."""
    t = rec.t
    start, end = trim
    duration = float(t[-1] - t[0])
    if start >= duration:
        raise InputError(
            f"key 'signals.trim' = [{start:g}, {end:g}] s starts after the record's end "
            f"({duration:.6g} s)",
            src,
        )
    rel = t - t[0]
    keep = (rel >= start - 1e-9) & (rel <= end + 1e-9)
    if np.count_nonzero(keep) < 3:
        raise InputError(f"key 'signals.trim' = [{start:g}, {end:g}] s keeps < 3 samples", src)
    return rec.segment(keep, trim_s=[start, min(end, duration)])


def split_signals(
    rec: RecordSignals, spec: SignalSpec, source: str | None = None
) -> tuple[RecordSignals, RecordSignals]:
    """Cut a record into a fit part and a validation part.

    Parameters
    ----------
    rec
        The conditioned (trimmed) record.
    spec
        ``split_fraction`` (the first fraction of the duration is fitted) or
        ``split_time_s`` (the first seconds are fitted).
    source
        File for error messages.

    Returns
    -------
    tuple
        (fit part, validation part); the validation part starts at the first sample
        after the fit part (the model's states restart there).

    Raises
    ------
    InputError
        When either part would hold fewer than 10 samples.
    """
    rel = rec.t - rec.t[0]
    duration = float(rel[-1])
    cut = (
        spec.split_fraction * duration
        if spec.split_fraction is not None
        else float(spec.split_time_s or 0.0)
    )
    fit = rel < cut - 1e-9
    n_fit, n_val = int(np.count_nonzero(fit)), int(np.count_nonzero(~fit))
    if min(n_fit, n_val) < 10:
        raise InputError(
            f"key 'signals.split' at {cut:.6g} s of {duration:.6g} s leaves {n_fit} fit and "
            f"{n_val} validation samples; expected at least 10 each",
            source,
        )
    at = {"split_at_s": cut}
    return rec.segment(fit, part="fit", **at), rec.segment(~fit, part="validate", **at)
