"""A measured record as a design's excitation: read, conditioned, described.

A design's ``[excitation]`` may name a measured base-acceleration record instead of a
spectrum. The file is read by the same signal reader identification uses
(:func:`workbench.identify.signals.read_signals`), declared either by the long form,
an ``[excitation.signals]`` table (``format``, ``delimiter``, ``header``, ``decimal``,
``skip_rows``, ``columns`` mapping a file column to ``a`` (the base acceleration) or
``t``, ``units`` with ``a`` in ``m/s2``, ``g``, ``mm/s2`` or ``cm/s2``, ``sample_rate``
the file's rate, ``trim``), or by the short form (``column``, ``unit``, ``time_column``:
a CSV with a header line; a column named ``t``, ``time``, ``t_s`` … is the time).

Conditioning, in this order, every step written to :attr:`MeasuredRecord.info`:

1. **Read** and convert to m/s² (``units.a``).
2. **Trim** ``[start_s, end_s]`` (``signals.trim``), then keep the first ``duration``
   seconds (``[excitation] duration``, optional for a record); the design's ``transient``
   counts from the start of what remains.
3. **Resample** to the design's rate ``[excitation] fs`` when the file's rate differs
   (``scipy.signal.resample_poly``: polyphase FIR, zero phase; as identification does),
   e.g. a 500 Hz vehicle record for a vertical body that needs 850 Hz or more.
4. **Mean removed**: the sensor's offset, and gravity on a vertical channel (the value is
   stated). Drift: the design's drift-removal high-pass acts on acceleration, velocity
   and displacement alike (:func:`workbench.excitation.integrate`), as for a spectrum.

The record's PSD (:func:`welch_spectrum`: Welch, Hann segments of ``WELCH_SEGMENT`` s,
50 % overlap) stands in for the spectrum where one is needed: the shaping filter and the
LQ curve are fitted to it, and the report draws it.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal

from workbench import excitation as exc
from workbench.errors import InputError
from workbench.identify.signals import (
    SignalSpec,
    parse_signal_spec,
    read_signals,
    read_table,
    resample,
)
from workbench.limits import MAX_SAMPLES

__all__ = [
    "MIN_EVALUATED",
    "WELCH_SEGMENT",
    "RecordSource",
    "MeasuredRecord",
    "record_spec",
    "read_record",
    "welch_spectrum",
]

#: A record must last at least this long after the design's transient, s.
MIN_EVALUATED = 5.0
#: Welch segment of the record's PSD estimate, s (Hann window, 50 % overlap).
WELCH_SEGMENT = 16.0
_TIME_NAMES = {"t", "time", "t_s", "time_s", "t [s]", "time (s)", "time [s]", "t (s)"}


@dataclass(frozen=True)
class RecordSource:
    """Where a design's measured excitation comes from, and how it is read.

    Attributes
    ----------
    path
        The record file.
    spec
        The long form (``[excitation.signals]``), or ``None`` for the short form.
    column, unit, time_column
        The short form's keys.
    """

    path: Path
    spec: SignalSpec | None = None
    column: str | None = None
    unit: str = "m/s2"
    time_column: str | None = None

    @property
    def short_form(self) -> bool:
        """Whether the record is declared by the short form (``column``, ``unit``)."""
        return self.spec is None


@dataclass(frozen=True)
class MeasuredRecord:
    """A conditioned record: base acceleration at the design's rate, and how it was made.

    Attributes
    ----------
    acceleration
        Base acceleration, m/s², mean removed, at ``fs``.
    fs
        The design's sample rate, Hz.
    info
        What was done (file and its SHA-256, the file's rate, trim, duration, resampling,
        the mean removed); plain data.
    """

    acceleration: np.ndarray = field(repr=False)
    fs: float
    info: dict[str, Any]

    @property
    def duration(self) -> float:
        """Length of the conditioned record, s."""
        return self.acceleration.size / self.fs


def record_spec(raw: dict[str, Any], source: str) -> SignalSpec:
    """The ``[excitation.signals]`` table as a signal spec (``a`` required; no ``resample``).

    Parameters
    ----------
    raw : dict
        The ``[excitation.signals]`` table as read from the design file.
    source : str
        The design file, for messages.

    Returns
    -------
    SignalSpec
        The parsed spec, with ``a`` and optionally ``t`` mapped.

    Raises
    ------
    InputError
        Anything :func:`~workbench.identify.signals.parse_signal_spec` refuses, a mapped
        quantity other than ``a`` and ``t``, or ``resample`` (the design's ``fs`` is the
        rate the record is brought to).
    """
    if isinstance(raw, dict) and "resample" in raw:
        raise InputError(
            "[excitation.signals] resample: the record is resampled to [excitation] fs, the "
            "design's rate; give the file's own rate as signals.sample_rate",
            source,
        )
    spec = parse_signal_spec(raw, "excitation.signals", source, required=("a",))
    other = sorted(set(spec.quantities) - {"a", "t"})
    if other:
        raise InputError(
            f"[excitation.signals] columns: {other} are not quantities of an excitation "
            "record; expected 'a' (base acceleration) and optionally 't'",
            source,
        )
    return spec


def _short_spec(src: RecordSource, fs: float) -> SignalSpec:
    """The short form as a signal spec: a CSV with a header, time column found by name."""
    table = read_table(src.path, "auto", True, ".", 0, columns=())  # the names only
    names = list(table.names or [])
    if src.time_column is not None and src.time_column not in names:
        raise InputError(
            f"[excitation] time_column: {src.time_column!r} not found; the file has columns "
            f"{names}",
            str(src.path),
        )
    tcol = src.time_column
    if tcol is None:
        found = [n for n in names if n.strip().lower() in _TIME_NAMES and n != src.column]
        if len(found) > 1:
            raise InputError(
                f"several time columns {found}; give [excitation] time_column", str(src.path)
            )
        tcol = found[0] if found else None
    column = src.column
    if column is None:
        rest = [n for n in names if n != tcol]
        if len(rest) != 1:
            raise InputError(
                f"[excitation] column: the file has columns {names}; name the acceleration one",
                str(src.path),
            )
        column = rest[0]
    if column not in names:
        raise InputError(
            f"[excitation] column: {column!r} not found; the file has columns {names}",
            str(src.path),
        )
    columns = {column: "a"} | ({tcol: "t"} if tcol is not None else {})
    units = {"a": src.unit}
    raw: dict[str, Any] = {"columns": columns, "units": units, "header": True}
    if tcol is None:
        raw["sample_rate"] = fs
    return parse_signal_spec(raw, "excitation", str(src.path), required=("a",))


def read_record(
    src: RecordSource,
    fs: float,
    duration: float | None,
    transient: float,
    where: str = "",
) -> MeasuredRecord:
    """Read and condition a design's record (module docstring, steps 1–4).

    Parameters
    ----------
    src
        The record and how to read it.
    fs
        The design's sample rate, Hz (the record is resampled to it).
    duration
        Keep the first this many seconds after the trim, or ``None`` (all).
    transient
        The design's transient, s: the record must last ``MIN_EVALUATED`` s longer.
    where
        The design file, for messages.

    Raises
    ------
    InputError
        What the reader refuses (a missing column, an unknown unit, time that goes back),
        a record too short for the transient, a record longer than the sample limit
        once resampled.
    """
    spec = src.spec if src.spec is not None else _short_spec(src, fs)
    rec = read_signals(src.path, spec, input_unit="A")
    acc, rate = np.asarray(rec.a, dtype=float), float(rec.info["rate_hz"])
    info: dict[str, Any] = {
        "file": str(src.path),
        "sha256": hashlib.sha256(src.path.read_bytes()).hexdigest(),
        "form": "short (column, unit, time_column)" if src.short_form else "[excitation.signals]",
        "reader": {k: v for k, v in rec.info.items() if k != "samples"},
        "file_rate_hz": rate,
    }
    acc = _keep_duration(acc, rate, duration, bool(spec.trim), info, where)
    acc = _to_design_rate(acc, rate, fs, info, where)
    mean = float(np.mean(acc)) if acc.size else math.nan
    acc = acc - mean
    info["mean_removed_m_per_s2"] = mean
    info["duration_s"] = acc.size / fs
    info["samples"] = int(acc.size)
    if acc.size / fs < transient + MIN_EVALUATED:
        raise InputError(
            f"[excitation] transient: the record lasts {acc.size / fs:.3g} s"
            + (" after its trim and duration" if (spec.trim or duration) else "")
            + f", not more than transient {transient:g} s + {MIN_EVALUATED:g} s to evaluate",
            where,
        )
    return MeasuredRecord(acc, fs, info)


def _keep_duration(
    acc: np.ndarray,
    rate: float,
    duration: float | None,
    trimmed: bool,
    info: dict[str, Any],
    where: str,
) -> np.ndarray:
    """The first ``duration`` s of the record at its file rate (all with None); notes it."""
    if duration is not None:
        n_keep = int(round(duration * rate))
        if n_keep > acc.size:
            raise InputError(
                f"[excitation] duration: {duration:g} s is longer than the record's "
                f"{acc.size / rate:.6g} s" + (" after its trim" if trimmed else ""),
                where,
            )
        acc = acc[:n_keep]
        info["duration_kept_s"] = duration
    return acc


def _to_design_rate(
    acc: np.ndarray, rate: float, fs: float, info: dict[str, Any], where: str
) -> np.ndarray:
    """The record resampled from its file rate to the design's ``fs`` (Hz); notes how."""
    if abs(rate - fs) > 1e-9 * fs:
        n_out = acc.size * fs / rate
        if n_out > MAX_SAMPLES:
            raise InputError(
                f"[excitation] fs: the record resampled to {fs:g} Hz is {n_out:.3g} samples, "
                f"beyond the limit of {MAX_SAMPLES:.3g}",
                where,
            )
        try:
            acc = resample(acc, rate, fs)
        except ValueError as err:
            raise InputError(
                f"[excitation] fs: the record at {rate:g} Hz cannot be resampled to {fs:g} Hz "
                f"({err})",
                where,
            ) from None
        info["resampled"] = {
            "from_hz": rate,
            "to_hz": fs,
            "method": "scipy.signal.resample_poly: polyphase FIR low-pass (Kaiser, beta 5), "
            "zero phase",
        }
    else:
        info["resampled"] = None
    return acc


def welch_spectrum(acc: np.ndarray, fs: float, name: str = "record") -> exc.Spectrum:
    """The record's one-sided acceleration PSD as a spectrum table, (m/s²)²/Hz.

    Welch's estimate with Hann segments of ``WELCH_SEGMENT`` s (or the whole record if
    shorter), 50 % overlap, mean removed per segment.

    Parameters
    ----------
    acc : numpy.ndarray
        The acceleration record, m/s².
    fs : float
        Its sample rate, Hz.
    name : str
        Label of the spectrum.

    Returns
    -------
    workbench.excitation.Spectrum
        ``kind="table"``.
    """
    nper = int(min(acc.size, round(WELCH_SEGMENT * fs)))
    f, p = scipy.signal.welch(
        acc, fs, window="hann", nperseg=nper, noverlap=nper // 2, detrend="constant"
    )
    keep = np.isfinite(p)
    return exc.Spectrum.from_table(f[keep], np.maximum(p[keep], 0.0), name=name)
