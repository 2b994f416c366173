"""The ``[apparent_mass]`` study: its keys, validated into an :class:`ApparentMassStudy`
(layout in :mod:`workbench.identify.apparent_mass`)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from workbench.body import PRESETS, BodyModel, load_body_file
from workbench.errors import InputError
from workbench.tomlfile import read_toml

__all__ = [
    "ANCHORS",
    "COLUMN_ROLES",
    "CURVES",
    "FREQUENCY_UNITS",
    "INTERFACES",
    "MAGNITUDE_UNITS",
    "PHASE_UNITS",
    "ApparentMassStudy",
    "load_study",
]

CURVES = ("apparent_mass", "transmissibility")
ANCHORS = ("cab", "inertial")
INTERFACES = ("seat", "platform")
FREQUENCY_UNITS = {"Hz": 1.0, "rad/s": 1.0 / (2 * math.pi)}  # to Hz
PHASE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}  # to rad
MAGNITUDE_UNITS = {"apparent_mass": ("kg", "normalised"), "transmissibility": ("1", "dB")}
COLUMN_ROLES = ("frequency", "magnitude", "phase")

_STUDY_KEYS = {
    "file",
    "curve",
    "mass",
    "columns",
    "units",
    "preset",
    "preset_file",
    "occupant_mass",
    "axis",
    "anchors",
    "interface",
    "free",
    "bounds",
    "static_mass",
    "fix_total_mass",
    "frequency_range",
    "phase_weight",
    "starts",
    "seed",
    "start_from_preset",
    "max_iter",
    "tol",
}


# -- the study -----------------------------------------------------------------------------
@dataclass(frozen=True)
class ApparentMassStudy:
    """A validated ``[apparent_mass]`` study.

    Attributes
    ----------
    name, description, path
        Study name (default the file stem), text, and the study file.
    data_file
        The measured curve (CSV).
    curve
        ``"apparent_mass"`` or ``"transmissibility"``.
    mass
        For a transmissibility: the 1-based index of the mass whose response is measured
        (≥ 2); None for an apparent mass.
    columns
        Role (``frequency``, ``magnitude``, ``phase``) → column name in the CSV.
    units
        Role → unit (see :mod:`workbench.identify.apparent_mass`).
    body
        The body whose parameters are fitted (a preset, scaled if asked); its values are
        the nominal values and the centre of the default bounds.
    body_source
        The preset's name or the body file it came from.
    anchors, interface
        See :mod:`workbench.identify.apparent_mass`.
    free
        Names of the free parameters (paper symbols without the axis suffix).
    bounds
        Free parameter → (lower, upper), SI, both positive.
    static_mass
        The occupant's measured static mass on the seat, kg, or None.
    fix_total_mass
        Whether Σ_{j≥2} m_j = ``static_mass`` is imposed.
    frequency_range
        (f_min, f_max) in Hz of the points fitted, or None for all.
    phase_weight
        Weight of the phase residual (rad) relative to the log-magnitude one (Np).
    starts, seed, start_from_preset
        Number of starts, seed of the random ones, and whether the first start is the
        body's own values.
    max_iter, tol
        Ipopt's iteration limit and tolerance.
    """

    name: str
    description: str
    path: Path
    data_file: Path
    curve: str
    mass: int | None
    columns: dict[str, str]
    units: dict[str, str]
    body: BodyModel
    body_source: str
    anchors: str
    interface: str
    free: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    static_mass: float | None
    fix_total_mass: bool
    frequency_range: tuple[float, float] | None
    phase_weight: float
    starts: int
    seed: int
    start_from_preset: bool
    max_iter: int
    tol: float

    def to_json(self) -> dict[str, Any]:
        """The resolved study as plain data (SI units)."""
        return {
            "name": self.name,
            "description": self.description,
            "path": str(self.path),
            "data_file": str(self.data_file),
            "curve": self.curve,
            "mass": self.mass,
            "columns": dict(self.columns),
            "units": dict(self.units),
            "body": self.body_source,
            "axis": self.body.axis,
            "occupant_mass_kg": self.body.occupant_mass,
            "anchors": self.anchors,
            "interface": self.interface,
            "free": list(self.free),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "static_mass_kg": self.static_mass,
            "fix_total_mass": self.fix_total_mass,
            "frequency_range_hz": list(self.frequency_range) if self.frequency_range else None,
            "phase_weight": self.phase_weight,
            "starts": self.starts,
            "seed": self.seed,
            "start_from_preset": self.start_from_preset,
            "max_iter": self.max_iter,
            "tol": self.tol,
        }


def _err(src: str, key: str, message: str) -> InputError:
    return InputError(f"[apparent_mass] {key}: {message}", src)


def _get(
    sec: dict[str, Any], key: str, kind: type | tuple[type, ...], default: Any, src: str, what: str
) -> Any:
    if key not in sec:
        if default is ...:
            raise _err(src, key, f"missing; expected {what}")
        return default
    value = sec[key]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        raise _err(src, key, f"expected {what}, got {type(value).__name__} {value!r}")
    return value


def _positive(value: Any, src: str, key: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _err(src, key, f"expected a number in {unit}, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise _err(src, key, f"{value} {unit}: expected a positive finite number")
    return value


def _study_body(sec: dict[str, Any], base: Path, src: str) -> tuple[BodyModel, str]:
    if "preset" in sec and "preset_file" in sec:
        raise _err(src, "preset_file", "give either preset or preset_file, not both")
    mass = sec.get("occupant_mass")
    if mass is not None:
        mass = _positive(mass, src, "occupant_mass", "kg")
    if "preset_file" in sec:
        rel = _get(sec, "preset_file", str, ..., src, "a body file (JSON)")
        source = str(base / rel)
        try:
            body = load_body_file(base / rel)
            body = body if mass is None else body.scaled(mass)
        except InputError as err:
            raise _err(src, "preset_file", str(err)) from None
    else:
        name = _get(sec, "preset", str, ..., src, f"a body preset, one of {sorted(PRESETS)}")
        if name not in PRESETS:
            raise _err(src, "preset", f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
        body = PRESETS[name]() if mass is None else PRESETS[name](mass)
        source = name
    if body.n < 2:
        raise _err(src, "preset", "the body needs an occupant mass beside the seat (m1)")
    return body, source


def _mass_index(value: Any, body: BodyModel, src: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise _err(src, "mass", f"expected a mass index 2..{body.n} or a mass name, got {value!r}")
    if isinstance(value, str):
        if value.startswith("m") and value[1:].isdigit():
            value = int(value[1:])
        elif value in body.mass_names:
            value = body.mass_names.index(value) + 1
        else:
            raise _err(
                src,
                "mass",
                f"{value!r} is not a mass of {body.name}; expected one of "
                f"{[f'm{j}' for j in range(2, body.n + 1)] + list(body.mass_names[1:])}",
            )
    if not 2 <= value <= body.n:
        raise _err(src, "mass", f"{value}: expected an occupant mass 2..{body.n} (m1 is the seat)")
    return int(value)


def load_study(
    path: str | os.PathLike[str], data_root: str | os.PathLike[str] | None = None
) -> ApparentMassStudy:
    """Read and validate an apparent-mass study (layout in
    :mod:`workbench.identify.apparent_mass`).

    Parameters
    ----------
    path
        The study file (TOML) with an ``[apparent_mass]`` table.
    data_root
        Folder of the curve file, overriding the study file's folder.

    Raises
    ------
    InputError
        Naming the file, the key and what was expected, for anything wrong (the curve
        file itself is read by :func:`workbench.identify.apparent_mass.load_curve`).
    """
    path = Path(path)
    src = str(path)
    raw = read_toml(path, "study")
    unknown_top = sorted(set(raw) - {"name", "description", "apparent_mass"})
    if unknown_top:
        raise InputError(
            f"{unknown_top[0]}: unknown key; expected name, description, [apparent_mass]", src
        )
    sec = raw.get("apparent_mass")
    if not isinstance(sec, dict):
        raise InputError("[apparent_mass] must be a table", src)
    unknown = sorted(set(sec) - _STUDY_KEYS)
    if unknown:
        raise _err(src, unknown[0], f"unknown key; expected one of {sorted(_STUDY_KEYS)}")
    name = raw.get("name", path.stem)
    description = raw.get("description", "")
    if not isinstance(name, str) or not isinstance(description, str):
        raise InputError("name and description must be strings", src)
    base = path.parent
    rel = _get(sec, "file", str, ..., src, "the curve file (CSV)")
    data_file = (Path(data_root) if data_root is not None else base) / rel

    curve = _get(sec, "curve", str, "apparent_mass", src, f"one of {list(CURVES)}")
    if curve not in CURVES:
        raise _err(src, "curve", f"{curve!r}; expected one of {list(CURVES)}")
    body, body_source = _study_body(sec, base, src)
    axis = _get(sec, "axis", str, None, src, "'x', 'y' or 'z'")
    if axis is not None and axis != body.axis:
        raise _err(
            src, "axis", f"the study is for axis {axis!r}, body {body.name!r} is {body.axis!r}"
        )
    mass: int | None = None
    if curve == "transmissibility":
        mass = _mass_index(_get(sec, "mass", (int, str), body.n, src, "a mass"), body, src)
    elif "mass" in sec:
        raise _err(src, "mass", "only a transmissibility names a mass")
    columns, units = _columns_and_units(sec, curve, src)
    anchors, interface = _anchors_and_interface(sec, src)
    free, bounds = _free_and_bounds(sec, body, src)
    static_mass, fix_total = _total_mass(sec, body, units, free, bounds, src)
    return ApparentMassStudy(
        name=name,
        description=description,
        path=path,
        data_file=data_file,
        curve=curve,
        mass=mass,
        columns=columns,
        units=units,
        body=body,
        body_source=body_source,
        anchors=anchors,
        interface=interface,
        free=free,
        bounds=bounds,
        static_mass=static_mass,
        fix_total_mass=fix_total,
        **_solver_settings(sec, src),
    )


def _columns_and_units(
    sec: dict[str, Any], curve: str, src: str
) -> tuple[dict[str, str], dict[str, str]]:
    """``columns`` (role → column name) and ``units`` (role → unit, defaults filled in)."""
    columns = _get(sec, "columns", dict, ..., src, "a table {frequency, magnitude, phase}")
    bad = sorted(set(columns) - set(COLUMN_ROLES))
    if bad:
        raise _err(src, f"columns.{bad[0]}", f"unknown role; expected {list(COLUMN_ROLES)}")
    for role in COLUMN_ROLES:
        if not isinstance(columns.get(role), str):
            raise _err(src, f"columns.{role}", "missing; expected the column's name (a string)")
    units = _get(sec, "units", dict, {}, src, "a table {frequency, magnitude, phase}")
    bad = sorted(set(units) - set(COLUMN_ROLES))
    if bad:
        raise _err(src, f"units.{bad[0]}", f"unknown role; expected {list(COLUMN_ROLES)}")
    default_mag = MAGNITUDE_UNITS[curve][0]
    units = {"frequency": "Hz", "magnitude": default_mag, "phase": "deg"} | dict(units)
    allowed = {
        "frequency": tuple(FREQUENCY_UNITS),
        "magnitude": MAGNITUDE_UNITS[curve],
        "phase": tuple(PHASE_UNITS),
    }
    for role, unit in units.items():
        if unit not in allowed[role]:
            raise _err(
                src,
                f"units.{role}",
                f"unknown unit {unit!r} for a {curve} curve; expected one of {list(allowed[role])}",
            )
    return {r: columns[r] for r in COLUMN_ROLES}, units


def _anchors_and_interface(sec: dict[str, Any], src: str) -> tuple[str, str]:
    """``anchors`` and ``interface``, checked together (``platform`` needs ``cab``)."""
    anchors = _get(sec, "anchors", str, "cab", src, f"one of {list(ANCHORS)}")
    if anchors not in ANCHORS:
        raise _err(src, "anchors", f"{anchors!r}; expected one of {list(ANCHORS)}")
    interface = _get(sec, "interface", str, "seat", src, f"one of {list(INTERFACES)}")
    if interface not in INTERFACES:
        raise _err(src, "interface", f"{interface!r}; expected one of {list(INTERFACES)}")
    if interface == "platform" and anchors != "cab":
        raise _err(
            src,
            "interface",
            "'platform' adds the forces of links to parts moving with the "
            "platform: it needs anchors = 'cab'",
        )
    return anchors, interface


def _free_and_bounds(
    sec: dict[str, Any], body: BodyModel, src: str
) -> tuple[tuple[str, ...], dict[str, tuple[float, float]]]:
    """The free parameters in the body's order, and their (positive) bounds, SI."""
    values = body.parameters()
    all_free = [k for k in values if k != "m1"]
    free = _get(sec, "free", list, all_free, src, f"a list of parameter names from {all_free}")
    if not free or not all(isinstance(k, str) for k in free):
        raise _err(src, "free", f"expected a non-empty list of names from {all_free}")
    for k in free:
        if k == "m1":
            raise _err(
                src,
                "free",
                "m1 is the rigid seat in this test: its mass is not in the "
                "measured force and cannot be fitted",
            )
        if k not in values:
            raise _err(src, "free", f"unknown parameter {k!r}; expected names from {all_free}")
    if len(set(free)) != len(free):
        raise _err(src, "free", "a parameter is named twice")
    free = tuple(k for k in values if k in free)  # the body's order

    raw_bounds = _get(sec, "bounds", dict, {}, src, "a table name = [lower, upper]")
    bounds: dict[str, tuple[float, float]] = {}
    for k in free:
        if k in raw_bounds:
            pair = raw_bounds[k]
            if not isinstance(pair, list) or len(pair) != 2:
                raise _err(src, f"bounds.{k}", f"expected [lower, upper], got {pair!r}")
            lo = _positive(pair[0], src, f"bounds.{k}", "SI (log-scaled: must be > 0)")
            hi = _positive(pair[1], src, f"bounds.{k}", "SI (log-scaled: must be > 0)")
            if not lo < hi:
                raise _err(src, f"bounds.{k}", f"lower {lo} must be below upper {hi}")
        else:
            v = values[k]
            if v <= 0:
                raise _err(
                    src,
                    f"bounds.{k}",
                    f"{k} is {v} in the body: a log-scaled parameter needs "
                    "explicit positive bounds",
                )
            lo, hi = v / 10.0, v * 10.0
        bounds[k] = (lo, hi)
    extra = sorted(set(raw_bounds) - set(free))
    if extra:
        raise _err(src, f"bounds.{extra[0]}", f"not a free parameter; free are {list(free)}")
    return free, bounds


def _total_mass(
    sec: dict[str, Any],
    body: BodyModel,
    units: dict[str, str],
    free: tuple[str, ...],
    bounds: dict[str, tuple[float, float]],
    src: str,
) -> tuple[float | None, bool]:
    """``static_mass`` (kg or None) and ``fix_total_mass``, reachable within the bounds."""
    values = body.parameters()
    static_mass = sec.get("static_mass")
    if static_mass is not None:
        static_mass = _positive(static_mass, src, "static_mass", "kg")
    fix_total = _get(sec, "fix_total_mass", bool, False, src, "true or false")
    if (fix_total or units["magnitude"] == "normalised") and static_mass is None:
        why = "fix_total_mass" if fix_total else "units.magnitude = 'normalised'"
        raise _err(src, "static_mass", f"missing; {why} needs the occupant's static mass in kg")
    if fix_total and not any(k.startswith("m") for k in free):
        raise _err(src, "fix_total_mass", "no mass is free: nothing to fix the total with")
    if fix_total:  # Σ m_j = static_mass must be reachable within the bounds
        occupant = [f"m{j}" for j in range(2, body.n + 1)]
        low = sum(bounds[m][0] if m in free else values[m] for m in occupant)
        high = sum(bounds[m][1] if m in free else values[m] for m in occupant)
        if not low <= static_mass <= high:
            raise _err(
                src,
                "static_mass",
                f"{static_mass:g} kg cannot be met with fix_total_mass: within their bounds "
                f"the occupant's masses m2..m{body.n} sum to {low:g}..{high:g} kg",
            )
    return static_mass, fix_total


def _solver_settings(sec: dict[str, Any], src: str) -> dict[str, Any]:
    """``frequency_range``, ``phase_weight`` and the solver's starts, seed and limits."""
    fr = _get(sec, "frequency_range", list, None, src, "[f_min, f_max] in Hz")
    frange: tuple[float, float] | None = None
    if fr is not None:
        if len(fr) != 2:
            raise _err(src, "frequency_range", f"expected [f_min, f_max] in Hz, got {fr!r}")
        lo = _positive(fr[0], src, "frequency_range", "Hz")
        hi = _positive(fr[1], src, "frequency_range", "Hz")
        if not lo < hi:
            raise _err(src, "frequency_range", f"f_min {lo} Hz must be below f_max {hi} Hz")
        frange = (lo, hi)
    phase_weight = _positive(sec.get("phase_weight", 1.0), src, "phase_weight", "(1)")
    starts = _get(sec, "starts", int, 6, src, "a whole number of starts >= 1")
    seed = _get(sec, "seed", int, 0, src, "an integer seed")
    from_preset = _get(sec, "start_from_preset", bool, True, src, "true or false")
    max_iter = _get(sec, "max_iter", int, 200, src, "an iteration limit >= 1")
    tol = _positive(sec.get("tol", 1e-10), src, "tol", "(1)")
    if starts < 1 or max_iter < 1:
        raise _err(src, "starts" if starts < 1 else "max_iter", "must be at least 1")
    return {
        "frequency_range": frange,
        "phase_weight": phase_weight,
        "starts": starts,
        "seed": seed,
        "start_from_preset": from_preset,
        "max_iter": max_iter,
        "tol": tol,
    }
