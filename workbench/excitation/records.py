"""Measured acceleration records from CSV files, in m/s² with their sample rate."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench.errors import InputError
from workbench.excitation._checks import _number
from workbench.excitation._csvfile import _numeric_column, _read_csv

__all__ = ["STANDARD_GRAVITY", "ACCELERATION_UNITS", "load_acceleration_csv"]

#: Standard acceleration of gravity, m/s² (3rd CGPM 1901; ISO 80000-3).
STANDARD_GRAVITY = 9.80665

#: Accepted acceleration units of measured records and their factor to m/s².
ACCELERATION_UNITS: Mapping[str, float] = {
    "m/s2": 1.0,
    "g": STANDARD_GRAVITY,
    "mm/s2": 1e-3,
    "cm/s2": 1e-2,
}

# A time column is taken as uniform when every step is within this share of the mean.
_TIME_STEP_TOLERANCE = 0.01

# Header names taken as a time column when time_column is not given (lower case,
# spaces removed).
_TIME_NAME = re.compile(r"^(t|time)(_s|\[s\]|\(s\)|_sec|\[sec\])?$")


def _unit_factor(unit: Any, src: str) -> float:
    key = str(unit).strip().lower().replace(" ", "").replace("^", "").replace("²", "2")
    if key not in ACCELERATION_UNITS:
        raise InputError(
            f"unit = {unit!r}: unknown acceleration unit; expected one of "
            f"{list(ACCELERATION_UNITS)}",
            src,
        )
    return ACCELERATION_UNITS[key]


def _is_time_name(name: str) -> bool:
    return bool(_TIME_NAME.match(name.strip().lower().replace(" ", "")))


def _uniform_rate(t: np.ndarray, column: str, src: str) -> float:
    """Sample rate from a time column that must be increasing and uniform."""
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise InputError(
            f"time column {column!r}, line {i + 2}: {t[i]} s after {t[i - 1]} s; expected "
            "strictly increasing time",
            src,
        )
    typical = float(np.median(steps))
    off = np.abs(steps - typical) > _TIME_STEP_TOLERANCE * typical
    if off.any():
        i = int(np.argmax(off)) + 1
        raise InputError(
            f"time column {column!r}, line {i + 2}: step {steps[i - 1]:g} s against a "
            f"typical step of {typical:g} s; expected a uniform sample rate (steps within "
            f"{100 * _TIME_STEP_TOLERANCE:g} %): resample the record first",
            src,
        )
    return (t.size - 1) / (t[-1] - t[0])


def load_acceleration_csv(
    path: str | Path,
    column: str | None = None,
    unit: str = "m/s2",
    fs: float | None = None,
    time_column: str | None = None,
) -> tuple[np.ndarray, float]:
    """A measured acceleration record from a CSV file with a header line.

    The sample rate comes from the time column when the file has one (``time_column``,
    or else a column named ``t``, ``time``, ``t_s``, ``time_s``, ``t [s]``, ``time (s)``,
    any case); it must be finite, strictly increasing and uniform (every step within
    1 % of the median step). Without a time column ``fs`` is required. The mean (sensor
    offset) is removed.

    Parameters
    ----------
    path
        The CSV file.
    column
        The acceleration column; None takes the only column that is not the time.
    unit
        Unit of the acceleration column: ``"m/s2"``, ``"g"`` (9.80665 m/s²),
        ``"mm/s2"`` or ``"cm/s2"``.
    fs
        Sample rate, Hz: required without a time column; with one, it must agree with
        it within 1 %.
    time_column
        The time column (s); None looks for one by name.

    Returns
    -------
    acceleration : numpy.ndarray
        The record in m/s², mean removed.
    fs : float
        Its sample rate, Hz.

    Raises
    ------
    InputError
        A missing file or column, a non-numeric or NaN value, a non-increasing or
        non-uniform time column, no sample rate, an unknown unit; the message names the
        file, the column or line, and what was expected.
    """
    p = Path(path)
    src = str(p)
    factor = _unit_factor(unit, src)
    frame = _read_csv(p)
    column, t_col = _record_columns(list(frame.columns), column, time_column, src)
    acc = _numeric_column(frame, column, src)
    if acc.size < 2:
        raise InputError(f"{acc.size} data row(s); expected a record of at least 2 samples", src)
    rate = _record_rate(frame, t_col, fs, src)
    acc = acc * factor
    return acc - acc.mean(), rate


def _record_columns(
    columns: list[str], column: str | None, time_column: str | None, src: str
) -> tuple[str, str | None]:
    """The acceleration column and the time column (None: no time column) of a record."""
    if time_column is not None:
        if time_column not in columns:
            raise InputError(
                f"time column {time_column!r} not found; the file has columns {columns}", src
            )
        t_col: str | None = time_column
    else:
        found = [c for c in columns if _is_time_name(c) and c != column]
        if len(found) > 1:
            raise InputError(f"several time columns {found}; give time_column= to pick one", src)
        t_col = found[0] if found else None
    if column is None:
        candidates = [c for c in columns if c != t_col]
        if len(candidates) != 1:
            raise InputError(
                f"the file has columns {columns}; give column= to say which one is the "
                "acceleration",
                src,
            )
        column = candidates[0]
    elif column not in columns:
        raise InputError(f"column {column!r} not found; the file has columns {columns}", src)
    if column == t_col:
        raise InputError(f"column {column!r} is the time column; expected an acceleration", src)
    return column, t_col


def _record_rate(frame: pd.DataFrame, t_col: str | None, fs: float | None, src: str) -> float:
    """Sample rate, Hz, from the time column (checked against ``fs``) or from ``fs``."""
    if t_col is not None:
        rate = _uniform_rate(_numeric_column(frame, t_col, src), t_col, src)
        if fs is not None:
            given = _number(fs, "fs", src)
            if abs(given - rate) > _TIME_STEP_TOLERANCE * rate:
                raise InputError(
                    f"fs = {given:g} Hz disagrees with the time column {t_col!r} "
                    f"({rate:g} Hz); expected agreement within 1 % or fs=None",
                    src,
                )
        return rate
    if fs is None:
        raise InputError(
            f"no time column (columns {list(frame.columns)}) and no fs; expected fs= (Hz) or a "
            "time column such as 't' or 'time'",
            src,
        )
    return _number(fs, "fs", src)
