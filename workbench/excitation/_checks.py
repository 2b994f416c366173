"""Small validators shared by the modules of :mod:`workbench.excitation`."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workbench.errors import InputError


def _number(value: Any, key: str, source: str | None, *, positive: bool = True) -> float:
    """A finite real number (positive unless told), else InputError naming the key."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"{key} = {value!r}: expected a number", source)
    x = float(value)
    if not math.isfinite(x) or (positive and x <= 0):
        want = "a finite number > 0" if positive else "a finite number"
        raise InputError(f"{key} = {value!r}: expected {want}", source)
    return x


def _integer(value: Any, key: str, source: str | None, minimum: int) -> int:
    """An integer >= minimum (an integral float is accepted), else InputError."""
    if isinstance(value, bool):
        raise InputError(f"{key} = {value!r}: expected an integer >= {minimum}", source)
    if isinstance(value, float | np.floating) and float(value).is_integer():
        value = int(value)
    if not isinstance(value, int | np.integer) or int(value) < minimum:
        raise InputError(f"{key} = {value!r}: expected an integer >= {minimum}", source)
    return int(value)
