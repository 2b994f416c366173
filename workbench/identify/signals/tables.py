"""Reading record files: delimited text tables (:func:`read_table`) and MATLAB MAT
files (:func:`read_mat`), as the values stand in the file (units are applied later)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import io as sio

from workbench.errors import InputError
from workbench.identify.signals.spec import _DELIMITERS

__all__ = ["Table", "read_mat", "read_table"]


@dataclass(frozen=True)
class Table:
    """Numbers of a CSV/TXT file.

    Attributes
    ----------
    names
        Column names from the header, or None without one.
    data
        Values, shape (rows, columns).
    lines
        1-based line number of every row (for error messages).
    delimiter
        The delimiter used (``"whitespace"``, ``","``, ``";"`` or ``"tab"``).
    """

    names: tuple[str, ...] | None
    data: np.ndarray = field(repr=False)
    lines: np.ndarray = field(repr=False)
    delimiter: str


def _split_line(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    tokens = [tok.strip() for tok in line.split(delim)]
    if tokens and tokens[-1] == "":
        tokens.pop()  # a trailing delimiter
    return tokens


def _to_float(token: str, decimal: str) -> float:
    return float(token.replace(",", ".") if decimal == "," else token)


def _sniff(lines: list[str], decimal: str) -> str | None:
    sample = lines[:5]
    for delim in (";", "\t") + (() if decimal == "," else (",",)):
        if all(delim in ln for ln in sample):
            return delim
    return None


def read_table(
    path: str | Path,
    delimiter: str = "auto",
    header: bool | None = None,
    decimal: str = ".",
    skip_rows: int = 0,
) -> Table:
    """Read a delimited text file of numbers, with or without a header row.

    Parameters
    ----------
    path
        The file.
    delimiter
        ``"auto"`` (sniffed from the first lines: ``;``, then tab, then ``,`` if every
        line has it, else whitespace), ``","``, ``";"``, ``"tab"`` or ``"whitespace"``.
    header
        True: the first line read holds names; False: none; None: detected (the first
        line holds a token that is not a number).
    decimal
        Decimal mark, ``"."`` or ``","``.
    skip_rows
        Lines skipped at the top. Text after ``#`` and blank lines are ignored.

    Returns
    -------
    Table

    Raises
    ------
    InputError
        Unreadable file, a row with another number of columns, a token that is not a
        number, NaN or infinity, or fewer than 3 rows; the message names file and line.
    """
    path = Path(path)
    src = str(path)
    content = _content_lines(path, skip_rows)
    if delimiter == "auto":
        delim = _sniff([b for _, b in content], decimal)
    else:
        delim = _DELIMITERS[delimiter]
    name = {None: "whitespace", "\t": "tab"}.get(delim, delim)
    first = _split_line(content[0][1], delim)
    if header is None:
        try:
            [_to_float(tok, decimal) for tok in first]
            header = False
        except ValueError:
            header = True
    names = None
    if header:
        names = tuple(tok.strip().strip('"').strip("'").strip() for tok in first)
        content = content[1:]
    ncols = len(names) if names is not None else len(first)
    rows = _rows(content, delim, decimal, ncols, name, src)
    return Table(
        names,
        np.asarray(rows, dtype=float),
        np.array([ln for ln, _ in content]),
        name,
    )


def _content_lines(path: Path, skip_rows: int) -> list[tuple[int, str]]:
    """(1-based line number, text before any ``#``) of the non-blank lines kept."""
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read record: {exc}", src) from exc
    content: list[tuple[int, str]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if lineno <= skip_rows:
            continue
        body = line.split("#", 1)[0].strip()
        if body:
            content.append((lineno, body))
    if not content:
        raise InputError("no data lines", src)
    return content


def _rows(
    content: list[tuple[int, str]],
    delim: str | None,
    decimal: str,
    ncols: int,
    name: str,
    src: str,
) -> list[list[float]]:
    """The data lines as numbers, each with ``ncols`` finite values, at least 3 lines."""
    rows = []
    for lineno, body in content:
        tokens = _split_line(body, delim)
        if len(tokens) != ncols:
            raise InputError(
                f"line {lineno}: {len(tokens)} columns, expected {ncols} (delimiter {name!r})",
                src,
            )
        try:
            vals = [_to_float(tok, decimal) for tok in tokens]
        except ValueError as exc:
            raise InputError(f"line {lineno}: not a number in {body!r}", src) from exc
        if not all(math.isfinite(v) for v in vals):
            raise InputError(f"line {lineno}: NaN or infinite value in {body!r}", src)
        rows.append(vals)
    if len(rows) < 3:
        raise InputError(f"{len(rows)} data lines, expected at least 3", src)
    return rows


def read_mat(path: str | Path, names: list[str] | tuple[str, ...]) -> dict[str, np.ndarray]:
    """Named vectors of a MATLAB MAT file (v4, v6, v7 up to 7.2).

    Parameters
    ----------
    path
        The file.
    names
        Variables to read; each must be a real vector (1-D, row or column).

    Returns
    -------
    dict
        Name → 1-D float array (as stored: units are applied later).

    Raises
    ------
    InputError
        Not a MAT file, a v7.3 (HDF5) file, a missing variable (the message lists those
        present), a variable that is not a real vector, or NaN/infinite values.
    """
    path = Path(path)
    src = str(path)
    try:
        content = sio.loadmat(path)
    except NotImplementedError as exc:  # scipy's message for v7.3 files
        raise InputError(
            "MAT file v7.3 (HDF5) is not read; save it with `save(..., '-v7')` in MATLAB or as CSV",
            src,
        ) from exc
    except (ValueError, OSError, TypeError, sio.matlab.MatReadError) as exc:
        raise InputError(f"not a readable MAT file: {exc}", src) from exc
    present = sorted(k for k in content if not k.startswith("__"))
    out = {}
    for name in names:
        if name not in content:
            raise InputError(
                f"variable {name!r} (key 'signals.columns') not in the MAT file; it holds "
                f"{present}",
                src,
            )
        arr = np.asarray(content[name])
        if arr.ndim > 2 or (arr.ndim == 2 and min(arr.shape) != 1) or arr.size < 3:
            raise InputError(
                f"variable {name!r} has shape {arr.shape}; expected a vector of at least 3 values",
                src,
            )
        if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
            raise InputError(f"variable {name!r} is not real numbers ({arr.dtype})", src)
        vec = arr.astype(float).ravel()
        bad = np.nonzero(~np.isfinite(vec))[0]
        if bad.size:
            raise InputError(f"variable {name!r}: NaN or infinite value at index {bad[0]}", src)
        out[name] = vec
    return out
