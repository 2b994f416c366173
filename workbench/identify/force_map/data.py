"""The measured points of a static force map, read from its CSV file (layout in
:mod:`workbench.identify.force_map`)."""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import InputError

__all__ = ["ForceMap", "load_force_map"]

_HEADER_FORCE = re.compile(r"^F_N_at_L=([0-9.eE+-]+)m$")


@dataclass(frozen=True)
class ForceMap:
    """The measured points of a static force map (zeros removed).

    Attributes
    ----------
    file
        The map file.
    pressure
        Gauge pressure of each point (Pa).
    length
        Muscle length of each point (m).
    force
        Measured pulling force (N, > 0).
    pressures, lengths
        The grid of the file (Pa, m), including rows/columns without any force.
    """

    file: Path
    pressure: np.ndarray
    length: np.ndarray
    force: np.ndarray
    pressures: np.ndarray
    lengths: np.ndarray

    @property
    def n(self) -> int:
        """Number of measured points."""
        return int(self.force.size)


def load_force_map(path: str | Path) -> ForceMap:
    """Read a force-map CSV (:mod:`workbench.identify.force_map`); zeros are missing points.

    Parameters
    ----------
    path
        The CSV file.

    Raises
    ------
    InputError
        Missing file, wrong header or row layout, a value that is not a finite number,
        a negative pressure, length or force, or no measured (non-zero) point at all;
        the message names the file and the line.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("force-map file not found", str(path))
    with path.open(newline="") as fh:
        rows = [
            (i, row)
            for i, row in enumerate(csv.reader(fh), start=1)
            if row and not row[0].lstrip().startswith("#") and any(c.strip() for c in row)
        ]
    if not rows:
        raise InputError(
            "no header and no data (expected 'pressure_Pa,F_N_at_L=<L>m,...')", str(path)
        )
    line, header = rows[0]
    header = [h.strip() for h in header]
    if header[0] != "pressure_Pa" or len(header) < 2:
        raise InputError(
            f"line {line}: header must start with 'pressure_Pa' followed by 'F_N_at_L=<L>m' "
            f"columns, got {header[:3]}",
            str(path),
        )
    lengths = []
    for h in header[1:]:
        m = _HEADER_FORCE.match(h)
        if not m:
            raise InputError(
                f"line {line}: column {h!r} is not of the form 'F_N_at_L=<L>m'", str(path)
            )
        lengths.append(float(m.group(1)))
    lengths_arr = np.array(lengths)
    if not (np.all(np.isfinite(lengths_arr)) and np.all(lengths_arr > 0)):
        raise InputError(f"line {line}: muscle lengths must be positive, got {lengths}", str(path))
    pressures, P, L, F = [], [], [], []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise InputError(
                f"line {line}: {len(row)} values, expected {len(header)} (as the header)", str(path)
            )
        try:
            values = [float(c) for c in row]
        except ValueError:
            raise InputError(f"line {line}: a value is not a number: {row}", str(path)) from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"line {line}: values must be finite: {row}", str(path))
        p, forces = values[0], values[1:]
        if p < 0 or any(f < 0 for f in forces):
            raise InputError(f"line {line}: negative pressure or force: {row}", str(path))
        pressures.append(p)
        for length, f in zip(lengths, forces, strict=True):
            if f > 0:  # 0 = no force recorded at that point: missing, not a zero force
                P.append(p)
                L.append(length)
                F.append(f)
    if not F:
        raise InputError(
            "no measured point (every force is 0 or there are no data rows)", str(path)
        )
    return ForceMap(
        file=path,
        pressure=np.array(P),
        length=np.array(L),
        force=np.array(F),
        pressures=np.array(pressures),
        lengths=lengths_arr,
    )
