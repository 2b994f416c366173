"""Plain, JSON-safe copies of results: what every ``to_json`` hands to ``json.dumps``.

:func:`json_text` is the one place results become JSON text: the files the workbench
writes and what a command prints with ``--json``.
"""

from __future__ import annotations

import json
import math
from pathlib import PurePath
from typing import Any

import numpy as np

__all__ = ["json_safe", "json_text"]


def json_safe(value: Any) -> Any:
    """A copy with NaN and infinities as None, NumPy scalars and arrays as Python values.

    Parameters
    ----------
    value
        A number, string, path, None, or dicts, lists, tuples and NumPy arrays of them.

    Returns
    -------
    Any
        The same structure (tuples and arrays as lists, paths as strings) that
        ``json.dumps`` writes with ``allow_nan=False``.

    Examples
    --------
    >>> json_safe({"a": np.float64(1.5), "b": [float("nan"), np.int64(2)]})
    {'a': 1.5, 'b': [None, 2]}
    """
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(value: Any, indent: int | None = 2) -> str:
    """JSON text of :func:`json_safe` of ``value`` (no NaN; other objects by their ``str``).

    Parameters
    ----------
    value
        What :func:`json_safe` takes.
    indent
        Indentation, spaces (``None``: one line).

    Returns
    -------
    str
        The JSON text, without a trailing newline.

    Examples
    --------
    >>> json_text({"tfe": float("inf"), "k": np.arange(2)}, indent=None)
    '{"tfe": null, "k": [0, 1]}'
    """
    return json.dumps(json_safe(value), indent=indent, allow_nan=False, default=str)
