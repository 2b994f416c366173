"""Plain, JSON-safe copies of results: what every ``to_json`` hands to ``json.dumps``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["json_safe"]


def json_safe(value: Any) -> Any:
    """A copy with NaN and infinities as None, NumPy scalars and arrays as Python values.

    Parameters
    ----------
    value
        A number, string, None, or dicts, lists, tuples and NumPy arrays of them.

    Returns
    -------
    Any
        The same structure (tuples and arrays as lists) that ``json.dumps`` writes with
        ``allow_nan=False``.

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
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
