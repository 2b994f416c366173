"""One point of a stored Pareto front, read for an export (:func:`read_front_point`)."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

from workbench.errors import InputError


def read_front_point(path: str | Path, point: int, system: str) -> dict[str, Any]:
    """One point of a stored Pareto front (``pareto_<system>.json``).

    Parameters
    ----------
    path
        The front file written by ``workbench pareto``.
    point
        Point number, 1-based as on the front.
    system
        The system the front must belong to.

    Returns
    -------
    dict
        The point's entry (k1 N/m, k2 N s/m, tfe, travel m, status, ...), plus the keys
        ``front_file``, ``front_sha256`` and ``front_digest`` (the design digest the
        front was traced on, or ``None``).

    Raises
    ------
    InputError
        A missing or unreadable file, a front of another system, a point that is not
        on it, or a point whose status is not ``"optimal"``.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(
            f"stored front {path} does not exist (trace it with `workbench pareto DESIGN "
            f"--system {system}`, or name it with --front FILE)"
        )
    raw = path.read_bytes()
    try:
        doc = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"not a front file (JSON): {err}", str(path)) from None
    if not isinstance(doc, dict) or not isinstance(doc.get("points"), list):
        raise InputError("not a front file: expected a 'points' list", str(path))
    if doc.get("system") != system:
        raise InputError(
            f"the front is of system {doc.get('system')!r}, the export asks for {system!r}",
            str(path),
        )
    numbers = [q.get("point") for q in doc["points"] if isinstance(q, dict)]
    match = [q for q in doc["points"] if isinstance(q, dict) and q.get("point") == point]
    if not match:
        raise InputError(
            f"point {point} is not on the stored front; it has points {numbers}", str(path)
        )
    entry = dict(match[0])
    if entry.get("status") != "optimal":
        raise InputError(
            f"point {point} has status {entry.get('status')!r}, not 'optimal': it has no "
            "design to export",
            str(path),
        )
    params = entry.get("parameters") if isinstance(entry.get("parameters"), dict) else {}
    # eq. 4.14's k1, k2; another controller structure's parameters (k1, k2 null)
    keys = ("k1", "k2") if entry.get("k1") is not None or not params else tuple(params)
    for key in keys:
        value = entry.get(key) if key in ("k1", "k2") else params.get(key)
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise InputError(f"point {point}: {key} = {value!r} is not a finite gain", str(path))
    study = doc.get("study") if isinstance(doc.get("study"), dict) else {}
    return entry | {
        "front_file": str(path),
        "front_sha256": hashlib.sha256(raw).hexdigest(),
        "front_digest": study.get("digest"),
    }
