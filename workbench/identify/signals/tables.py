"""Reading record files: delimited text tables (:func:`read_table`) and MATLAB MAT
files (:func:`read_mat`), as the values stand in the file (units are applied later).

Only what a study maps is read as numbers: the other columns of a table may hold
anything, empty cells included, and a final empty field on every line (a trailing
delimiter) is no column. A MAT file's 2-D variable gives one channel per column
``name[:, j]`` or row ``name[j, :]`` (:func:`workbench.identify.signals.mat_selection`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import io as sio

from workbench.errors import InputError
from workbench.identify.signals.spec import _DELIMITERS, MatSelection, mat_selection

__all__ = ["Table", "read_mat", "read_table"]


@dataclass(frozen=True)
class Table:
    """Numbers of a CSV/TXT file.

    Attributes
    ----------
    names
        Column names from the header, or None without one.
    data
        Values of the columns read, shape (rows, columns read), in the order asked.
    lines
        1-based line number of every row (for error messages).
    delimiter
        The delimiter used (``"whitespace"``, ``","``, ``";"`` or ``"tab"``).
    positions
        0-based position in the file of every column of ``data``.
    ncols
        Columns in the file (a trailing delimiter's empty field not counted).
    """

    names: tuple[str, ...] | None
    data: np.ndarray = field(repr=False)
    lines: np.ndarray = field(repr=False)
    delimiter: str
    positions: tuple[int, ...] = ()
    ncols: int = 0


def _split_line(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    return [tok.strip() for tok in line.split(delim)]


def _to_float(token: str, decimal: str) -> float:
    return float(token.replace(",", ".") if decimal == "," else token)


def _is_number(token: str, decimal: str) -> bool:
    try:
        _to_float(token, decimal)
    except ValueError:
        return False
    return True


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
    columns: Sequence[str] | Mapping[str, str] | None = None,
) -> Table:
    """Read a delimited text file, converting to numbers only the columns asked for.

    Parameters
    ----------
    path
        The file.
    delimiter
        ``"auto"`` (sniffed from the first lines: ``;``, then tab, then ``,`` if every
        line has it, else whitespace), ``","``, ``";"``, ``"tab"`` or ``"whitespace"``.
    header
        True: the first line read holds names; False: none; None: detected (the first
        line holds a non-empty token that is not a number).
    decimal
        Decimal mark, ``"."`` or ``","``.
    skip_rows
        Lines skipped at the top. Text after ``#`` and blank lines are ignored.
    columns
        The columns read as numbers, each by header name or 1-based position (a name
        first); a mapping gives each one's quantity too, for the messages. ``None``: every
        column. The others are only counted: they may hold text or empty cells.

    Returns
    -------
    Table
        ``data`` holds the columns asked for, in their order.

    Raises
    ------
    InputError
        Unreadable file, a column asked for that is not in it, a row with another number
        of columns, an empty cell, a token that is not a number, NaN or infinity in a
        column read, or fewer than 3 rows; the message names the file, line and column.
    """
    path = Path(path)
    src = str(path)
    content = _content_lines(path, skip_rows)
    if delimiter == "auto":
        delim = _sniff([b for _, b in content], decimal)
    else:
        delim = _DELIMITERS[delimiter]
    name = {None: "whitespace", "\t": "tab"}.get(delim, delim)
    tokens = [(lineno, _split_line(body, delim)) for lineno, body in content]
    first = tokens[0][1]
    if header is None:
        header = not all(_is_number(tok, decimal) for tok in first if tok)
    names = None
    if header:
        names = [tok.strip().strip('"').strip("'").strip() for tok in first]
        if len(names) > 1 and names[-1] == "":
            names.pop()  # the header's trailing delimiter
        names = tuple(names)
        tokens = tokens[1:]
    ncols = len(names) if names is not None else _width(first, tokens)
    quantities = dict(columns) if isinstance(columns, Mapping) else {}
    wanted = list(range(ncols)) if columns is None else list(columns)
    positions = [
        k if isinstance(k, int) else _position(k, names, ncols, quantities.get(k), src)
        for k in wanted
    ]
    labels = [
        _label(k, names, quantities.get(w) if isinstance(w, str) else None)
        for k, w in zip(positions, wanted, strict=True)
    ]
    data = _rows(tokens, positions, labels, decimal, ncols, name, src)
    return Table(
        names,
        data,
        np.array([ln for ln, _ in tokens]),
        name,
        tuple(positions),
        ncols,
    )


def _width(first: list[str], tokens: list[tuple[int, list[str]]]) -> int:
    """Columns of a file without a header: the first line's, less a final field that is
    empty on every line (a trailing delimiter)."""
    last = len(first) - 1
    trailing = last > 0 and all(len(t) <= last or t[last] == "" for _, t in tokens)
    return last if trailing else last + 1


def _position(
    column: str, names: tuple[str, ...] | None, ncols: int, quantity: str | None, src: str
) -> int:
    """0-based position of a column named by header name or 1-based position."""
    if names is not None and column in names:
        return names.index(column)
    if column.isdigit() and 1 <= int(column) <= ncols:
        return int(column) - 1
    have = (
        f"the header has {list(names)}"
        if names is not None
        else f"no header, {ncols} columns (name them by position 1..{ncols})"
    )
    sel = mat_selection(column)
    hint = (
        f"; {column!r} is the form of a MAT file's {sel.describe()}" if sel.axis is not None else ""
    )
    qty = f", quantity {quantity!r}" if quantity else ""
    raise InputError(
        f"column {column!r} (key 'signals.columns'{qty}) not in the file; {have}{hint}", src
    )


def _label(k: int, names: tuple[str, ...] | None, quantity: str | None) -> str:
    """A column as messages name it, e.g. ``column 'F_kN' (3, quantity 'F')``."""
    qty = f", quantity {quantity!r}" if quantity else ""
    if names is not None:
        return f"column {names[k]!r} ({k + 1}{qty})"
    return f"column {k + 1}" + (f" (quantity {quantity!r})" if quantity else "")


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
    tokens: list[tuple[int, list[str]]],
    positions: list[int],
    labels: list[str],
    decimal: str,
    ncols: int,
    name: str,
    src: str,
) -> np.ndarray:
    """The columns at ``positions`` as numbers, every line having ``ncols`` fields (and
    perhaps a trailing delimiter's empty one); at least 3 lines, every value finite."""
    data = np.empty((len(tokens), len(positions)))
    for row, (lineno, toks) in enumerate(tokens):
        if len(toks) == ncols + 1 and toks[-1] == "":
            toks = toks[:-1]  # a trailing delimiter
        if len(toks) != ncols:
            raise InputError(
                f"line {lineno}: {len(toks)} columns, expected {ncols} (delimiter {name!r})",
                src,
            )
        for col, (k, label) in enumerate(zip(positions, labels, strict=True)):
            tok = toks[k]
            if not tok:
                raise InputError(f"line {lineno}: empty cell in {label}", src)
            try:
                value = _to_float(tok, decimal)
            except ValueError as exc:
                raise InputError(f"line {lineno}: not a number in {label}: {tok!r}", src) from exc
            if not math.isfinite(value):
                raise InputError(f"line {lineno}: NaN or infinite value in {label}: {tok!r}", src)
            data[row, col] = value
    if len(tokens) < 3:
        raise InputError(f"{len(tokens)} data lines, expected at least 3", src)
    return data


def read_mat(path: str | Path, names: list[str] | tuple[str, ...]) -> dict[str, np.ndarray]:
    """Named vectors of a MATLAB MAT file (v4, v6, v7 up to 7.2), read by
    ``scipy.io.loadmat``.

    Parameters
    ----------
    path
        The file.
    names
        What to read, each a variable that is a real vector (1-D, row or column), or a
        column ``name[:, j]`` or row ``name[j, :]`` (0-based) of a real 2-D variable
        (:func:`workbench.identify.signals.mat_selection`).

    Returns
    -------
    dict
        Each of ``names`` → 1-D float array (as stored: units are applied later).

    Raises
    ------
    InputError
        Not a MAT file, a v7.3 (HDF5) file, a missing variable (the message lists those
        present), a variable that is not a real vector, a column or row of a variable
        that is not 2-D or that it does not have, fewer than 3 values, or NaN/infinite
        values.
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
        sel = mat_selection(name)
        if sel.variable not in content:
            hint = (
                "; a column of a 2-D variable is written name[:, j], a row name[j, :] (0-based)"
                if "[" in name and sel.axis is None
                else ""
            )
            raise InputError(
                f"variable {sel.variable!r} (key 'signals.columns') not in the MAT file; it "
                f"holds {present}{hint}",
                src,
            )
        arr = np.asarray(content[sel.variable])
        if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
            raise InputError(f"variable {sel.variable!r} is not real numbers ({arr.dtype})", src)
        vec = _selected(arr, sel, src).astype(float)
        bad = np.nonzero(~np.isfinite(vec))[0]
        if bad.size:
            raise InputError(f"{sel.describe()}: NaN or infinite value at index {bad[0]}", src)
        out[name] = vec
    return out


def _selected(arr: np.ndarray, sel: MatSelection, src: str) -> np.ndarray:
    """The vector a selection takes from a MAT variable, at least 3 values."""
    shape = arr.shape
    if sel.axis is None:
        if arr.ndim > 2 or (arr.ndim == 2 and min(shape) != 1) or arr.size < 3:
            extra = (
                f"; take one column as '{sel.variable}[:, j]' or one row as "
                f"'{sel.variable}[j, :]' (0-based)"
                if arr.ndim == 2 and min(shape) > 1
                else ""
            )
            raise InputError(
                f"variable {sel.variable!r} has shape {shape}; expected a vector of at least 3 "
                f"values{extra}",
                src,
            )
        return arr.ravel()
    what = "column" if sel.axis == 1 else "row"
    if arr.ndim != 2:
        raise InputError(
            f"{sel.describe()}: the variable has shape {shape}; a {what} is taken from a 2-D "
            "variable only",
            src,
        )
    assert sel.index is not None
    count = shape[sel.axis]
    if not 0 <= sel.index < count:
        raise InputError(
            f"{sel.describe()} is out of range: {sel.variable!r} has shape {shape}, {what}s 0 "
            f"to {count - 1} (0-based)",
            src,
        )
    vec = arr[:, sel.index] if sel.axis == 1 else arr[sel.index, :]
    if vec.size < 3:
        raise InputError(
            f"{sel.describe()} holds {vec.size} value(s) (shape {shape}); expected at least 3 "
            f"(a vector is read whole as {sel.variable!r})",
            src,
        )
    return vec
