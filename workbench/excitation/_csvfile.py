"""Reading CSV tables with a header line (spectra and measured records)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from workbench.errors import InputError


def _read_csv(path: Path) -> pd.DataFrame:
    """A CSV file with a header line as strings; blank rows at the end dropped."""
    src = str(path)
    if not path.is_file():
        raise InputError("file not found; expected a CSV file with a header line", src)
    try:
        frame = pd.read_csv(
            path, dtype=str, keep_default_na=False, skip_blank_lines=False, skipinitialspace=True
        )
    except pd.errors.EmptyDataError:
        raise InputError("the file is empty; expected a header line and data rows", src) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable CSV file ({exc})", src) from None
    frame.columns = [str(c).strip() for c in frame.columns]
    frame = frame.fillna("")
    empty = (frame == "").all(axis=1).to_numpy()
    n = len(frame)
    while n > 0 and empty[n - 1]:
        n -= 1
    return frame.iloc[:n]


def _numeric_column(frame: pd.DataFrame, column: str, src: str) -> np.ndarray:
    """One column as finite floats; InputError naming the column and line otherwise."""
    raw = frame[column].astype(str).str.strip()
    values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(
            f"column {column!r}, line {i + 2}: {raw.iloc[i]!r} is not a finite number", src
        )
    return values
