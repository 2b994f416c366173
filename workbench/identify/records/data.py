"""Measured records: reading them in SI, the evaluated samples and the NRMSE
(docs/science.md §5)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import InputError
from workbench.identify.records.study import (
    _SKIP_COLUMNS,
    _UNITS,
    RecordSpec,
    RecordStudy,
    make_element,
)
from workbench.identify.signals import (
    read_signals,
    split_signals,
)


# -- measured records ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MeasuredRecord:
    """One measured record in SI units.

    Attributes
    ----------
    file
        File name as in the study.
    role
        ``"fit"`` or ``"validate"``.
    current
        Constant input (A).
    path
        Full path of the file.
    t, x, v, force
        Time (s), stroke (m), stroke velocity driving the model (m/s), force (N).
    v_column
        The velocity column as given (m/s), or None.
    u
        The input as it varies, one value per sample in SI (A, V or Pa), or None when
        the record holds the constant input ``current`` throughout.
    signals
        On the raw-signal path, what reading the file did
        (:attr:`workbench.identify.signals.RecordSignals.info`: rates, time column,
        resampling, clipped input samples, ...); None on the plain path.
    """

    file: str
    role: str
    current: float
    path: Path
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)
    v_column: np.ndarray | None = field(default=None, repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    signals: dict[str, Any] | None = None


def _parse_table(path: Path, ncols: int) -> tuple[np.ndarray, np.ndarray]:
    """Numbers of a whitespace- or comma-separated file, checking every line."""
    rows = []
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read record: {exc}", str(path)) from exc
    for lineno, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].replace(",", " ").split()
        if not body:
            continue
        if len(body) != ncols:
            raise InputError(
                f"line {lineno}: {len(body)} columns, expected {ncols} (key 'columns')",
                str(path),
            )
        try:
            vals = [float(b) for b in body]
        except ValueError as exc:
            raise InputError(f"line {lineno}: not a number in {line.strip()!r}", str(path)) from exc
        if not all(math.isfinite(v) for v in vals):
            raise InputError(f"line {lineno}: NaN or infinite value in {line.strip()!r}", str(path))
        rows.append((lineno, vals))
    if len(rows) < 3:
        raise InputError(f"{len(rows)} data lines, expected at least 3", str(path))
    data = np.array([r[1] for r in rows], dtype=float)
    data_lines = np.array([r[0] for r in rows])
    return data, data_lines


def load_record(study: RecordStudy, spec: RecordSpec) -> MeasuredRecord:
    """Read one record of a study and convert it to SI.

    With ``spec.signals`` the file goes through the raw-signal path
    (:func:`workbench.identify.signals.read_signals`, then the split part
    ``spec.part``); the record is named ``spec.label``. A record with a ``u`` column and
    no declared ``current`` gets the mean of ``u`` as its ``current``.

    Parameters
    ----------
    study
        The study (data root, columns, units, velocity, model).
    spec
        One of its records.

    Returns
    -------
    MeasuredRecord
        In SI: time (s), stroke (m), velocity (m/s), force (N), input ``u`` (A, V, Pa).

    Raises
    ------
    InputError
        Missing file, wrong number of columns, a non-number or NaN, time not strictly
        increasing, or a stroke without excitation; the message names the file and line.
        On the raw-signal path also a missing column or variable, an unknown unit, rates
        that cannot be reconciled, and an input out of its physical range.
    """
    path = study.data_root / spec.file
    if not path.is_file():
        raise InputError(
            f"record file not found: {path} (key records.file = {spec.file!r}, data root "
            f"{study.data_root})",
            str(study.path),
        )
    current = spec.current
    if spec.signals is not None:
        t, x, v, force, v_column, u, info, current = _read_raw(study, spec, path)
    else:
        t, x, v, force, v_column = _read_plain(study, path)
        u, info = None, None
    if np.ptp(x) <= 1e-9 or np.ptp(v) <= 1e-12:
        raise InputError(
            f"no excitation: the stroke is constant (peak-to-peak {np.ptp(x):.3g} m); "
            "a record must move the element",
            str(path),
        )
    if np.ptp(force) <= 0:
        raise InputError("the force is constant: NRMSE is undefined", str(path))
    assert current is not None
    return MeasuredRecord(
        spec.label, spec.role, current, path, t, x, v, force, v_column, u, signals=info
    )


def _read_raw(study: RecordStudy, spec: RecordSpec, path: Path) -> tuple[Any, ...]:
    """A record on the raw-signal path: t, x, v, force, v column, u, info, current."""
    assert spec.signals is not None
    current = spec.current
    channel = make_element(study.model, study.options.model_options, str(study.path)).inputs[0]
    sig = read_signals(
        path,
        spec.signals,
        channel.unit,
        (channel.lower, channel.upper),
        derive=study.velocity == "derived",
    )
    if spec.part is not None:
        sig = split_signals(sig, spec.signals, str(path))[0 if spec.part == "fit" else 1]
    t, x, force, v_column, u, info = sig.t, sig.x, sig.force, sig.v, sig.u, sig.info
    v = v_column if study.velocity == "column" else sig.v_derived
    assert v is not None  # load_study requires a v column or a velocity filter
    if current is None:
        assert u is not None  # load_study requires a current or a u column
        current = float(np.mean(u))
    return t, x, v, force, v_column, u, info, current


def _read_plain(study: RecordStudy, path: Path) -> tuple[Any, ...]:
    """A record on the plain path (columns, units): t, x, v, force, v column in SI."""
    data, lines = _parse_table(path, len(study.columns))
    cols = {c: data[:, k] for k, c in enumerate(study.columns) if c not in _SKIP_COLUMNS}
    t = cols["t"] * _UNITS["t"][study.units["t"]]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        k = bad[0] + 1
        raise InputError(
            f"line {lines[k]}: time {t[k]} s does not increase (previous {t[k - 1]} s)",
            str(path),
        )
    x = cols["x"] * _UNITS["x"][study.units["x"]]
    v_column = cols["v"] * _UNITS["v"][study.units["v"]] if "v" in cols else None
    v = v_column if study.velocity == "column" else np.gradient(x, t)
    force = cols["F"] * _UNITS["F"][study.units["F"]]
    return t, x, v, force, v_column


def load_records(study: RecordStudy) -> tuple[MeasuredRecord, ...]:
    """Read all records of a study (see :func:`load_record`).

    Parameters
    ----------
    study
        A record-based study.
    """
    return tuple(load_record(study, spec) for spec in study.records)


def record_mask(rec: MeasuredRecord, warmup: float, source: str | None = None) -> np.ndarray:
    """The evaluated samples of a record: those after the warm-up (at least 3).

    Parameters
    ----------
    rec
        A measured record.
    warmup
        Seconds (s) at the record's start left out.
    source
        File name for error messages.
    """
    mask = rec.t >= rec.t[0] + warmup - 1e-12
    if mask.sum() < 3:
        raise InputError(
            f"key 'warmup' = {warmup:g} s leaves fewer than 3 samples of {rec.file} "
            f"(record lasts {rec.t[-1] - rec.t[0]:.3f} s)",
            source,
        )
    return mask


def nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    """NRMSE of docs/science.md §5: ‖F_model − F_meas‖₂ / ‖F_meas − mean(F_meas)‖₂.

    Parameters
    ----------
    model, measured
        Modelled and measured force (N) over the evaluated samples.
    """
    m = np.asarray(measured, dtype=float)
    return float(np.linalg.norm(np.asarray(model, dtype=float) - m) / np.linalg.norm(m - m.mean()))


def record_currents(rec: MeasuredRecord) -> list[float]:
    """The inputs a record visits (A for a damper): its constant ``current``, or for a
    time-varying input ``u`` its distinct values (11 points across its range when it
    takes more than 11). The hysteresis stiffness bound and the sub-steps hold at each.

    Parameters
    ----------
    rec
        A measured record.
    """
    if rec.u is None:
        return [float(rec.current)]
    values = np.unique(np.asarray(rec.u, dtype=float))
    if values.size > 11:
        values = np.linspace(values[0], values[-1], 11)
    return [float(v) for v in values]


def _input_varies(rec: MeasuredRecord) -> bool:
    return rec.u is not None and bool(np.ptp(rec.u) > 0)


def _record_input(rec: MeasuredRecord) -> np.ndarray:
    """The input per sample: ``u``, or the constant ``current`` repeated."""
    if rec.u is not None:
        return np.asarray(rec.u, dtype=float)
    return np.full(rec.t.size, float(rec.current))
