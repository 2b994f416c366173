"""The measured curve of an apparent-mass study, read and converted to SI."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from workbench.errors import InputError
from workbench.identify.apparent_mass.study import (
    COLUMN_ROLES,
    FREQUENCY_UNITS,
    PHASE_UNITS,
    ApparentMassStudy,
)

__all__ = ["MeasuredCurve", "load_curve"]


@dataclass(frozen=True, eq=False)
class MeasuredCurve:
    """A measured frequency response in SI units.

    Attributes
    ----------
    file
        Where it was read from.
    curve
        ``"apparent_mass"`` or ``"transmissibility"``.
    frequency_hz
        Frequencies, Hz (ascending).
    magnitude
        |H|: kg for an apparent mass, 1 for a transmissibility.
    phase_rad
        Phase of H, rad.
    """

    file: str
    curve: str
    frequency_hz: np.ndarray = field(repr=False)
    magnitude: np.ndarray = field(repr=False)
    phase_rad: np.ndarray = field(repr=False)

    @property
    def response(self) -> np.ndarray:
        """H as complex numbers (kg or 1)."""
        return self.magnitude * np.exp(1j * self.phase_rad)


def load_curve(study: ApparentMassStudy) -> MeasuredCurve:
    """Read a study's curve file and convert it to SI.

    Parameters
    ----------
    study
        From :func:`~workbench.identify.apparent_mass.load_study`.

    Raises
    ------
    InputError
        For a missing file, a missing column (naming the columns found), a value that is
        not a finite number (naming the line), a non-positive frequency or magnitude,
        a repeated frequency, or fewer points in the frequency range than free
        parameters.
    """
    path = study.data_file
    src = str(path)
    if not path.is_file():
        raise InputError(f"curve file not found (study {study.path})", src)
    try:
        table = pd.read_csv(path, comment="#", skipinitialspace=True)
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputError(f"not a CSV table: {exc}", src) from None
    table.columns = [str(c).strip() for c in table.columns]
    cols = [study.columns[r] for r in COLUMN_ROLES]
    missing = [c for c in cols if c not in table.columns]
    if missing:
        role = COLUMN_ROLES[cols.index(missing[0])]
        raise InputError(
            f"missing column {missing[0]!r} (the study's columns.{role}); found "
            f"{list(table.columns)}",
            src,
        )
    values = table[cols].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float)
    bad = np.nonzero(~np.isfinite(values).all(axis=1))[0]
    if bad.size:
        raise InputError(f"row {int(bad[0]) + 1} of the data: {cols} must be finite numbers", src)
    if values.shape[0] == 0:
        raise InputError("no data rows", src)
    f = values[:, 0] * FREQUENCY_UNITS[study.units["frequency"]]
    mag = values[:, 1]
    phase = values[:, 2] * PHASE_UNITS[study.units["phase"]]
    unit = study.units["magnitude"]
    if unit == "dB":
        mag = 10.0 ** (mag / 20.0)
    if np.any(f <= 0):
        raise InputError(f"column {cols[0]!r}: frequencies must be positive", src)
    if np.any(mag <= 0):
        raise InputError(f"column {cols[1]!r}: magnitudes must be positive ({unit})", src)
    if unit == "normalised":
        mag = mag * float(study.static_mass)  # type: ignore[arg-type]
    order = np.argsort(f)
    f, mag, phase = f[order], mag[order], phase[order]
    if np.any(np.diff(f) <= 0):
        raise InputError(f"column {cols[0]!r}: a frequency is repeated", src)
    if study.frequency_range is not None:
        keep = (f >= study.frequency_range[0]) & (f <= study.frequency_range[1])
        f, mag, phase = f[keep], mag[keep], phase[keep]
    if 2 * f.size <= len(study.free):
        raise InputError(
            f"{f.size} points in the frequency range cannot determine {len(study.free)} parameters",
            src,
        )
    return MeasuredCurve(src, study.curve, f, mag, phase)
