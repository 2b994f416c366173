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
from workbench.tomlfile import Section, read_toml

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


def _study_body(sec: Section, base: Path) -> tuple[BodyModel, str]:
    """The body fitted: a preset or a body file, scaled to ``occupant_mass`` if given."""
    if sec.has("preset") and sec.has("preset_file"):
        raise sec.error("preset_file", "give either preset or preset_file, not both")
    mass = sec.positive("occupant_mass", None, "kg")
    if sec.has("preset_file"):
        rel = sec.get("preset_file", str, what="a body file (JSON)")
        source = str(base / rel)
        try:
            body = load_body_file(base / rel)
            body = body if mass is None else body.scaled(mass)
        except InputError as err:
            raise sec.error("preset_file", str(err)) from None
    else:
        name = sec.get("preset", str, what=f"a body preset, one of {sorted(PRESETS)}")
        if name not in PRESETS:
            raise sec.error("preset", f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
        body = PRESETS[name]() if mass is None else PRESETS[name](mass)
        source = name
    if body.n < 2:
        raise sec.error("preset", "the body needs an occupant mass beside the seat (m1)")
    return body, source


def _mass_index(sec: Section, body: BodyModel) -> int:
    """``mass``: the measured mass of a transmissibility, as its 1-based index."""
    value = sec.get("mass", (int, str), body.n, f"a mass index 2..{body.n} or a mass name")
    if isinstance(value, str):
        if value.startswith("m") and value[1:].isdigit():
            value = int(value[1:])
        elif value in body.mass_names:
            value = body.mass_names.index(value) + 1
        else:
            raise sec.error(
                "mass",
                f"{value!r} is not a mass of {body.name}; expected one of "
                f"{[f'm{j}' for j in range(2, body.n + 1)] + list(body.mass_names[1:])}",
            )
    if not 2 <= value <= body.n:
        raise sec.error("mass", f"{value}: expected an occupant mass 2..{body.n} (m1 is the seat)")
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
    top = Section(read_toml(path, "study"), "top level", path)
    top.expect(("name", "description", "apparent_mass"))
    name = top.get("name", str, path.stem)
    description = top.get("description", str, "")
    sec = Section(top.get("apparent_mass", dict, None), "apparent_mass", path)
    sec.expect(_STUDY_KEYS)
    base = path.parent
    rel = sec.get("file", str, what="the curve file (CSV)")
    data_file = (Path(data_root) if data_root is not None else base) / rel

    curve = sec.get("curve", str, "apparent_mass", f"one of {list(CURVES)}")
    if curve not in CURVES:
        raise sec.error("curve", f"{curve!r}; expected one of {list(CURVES)}")
    body, body_source = _study_body(sec, base)
    axis = sec.get("axis", str, None, "'x', 'y' or 'z'")
    if axis is not None and axis != body.axis:
        raise sec.error(
            "axis", f"the study is for axis {axis!r}, body {body.name!r} is {body.axis!r}"
        )
    mass: int | None = None
    if curve == "transmissibility":
        mass = _mass_index(sec, body)
    elif sec.has("mass"):
        raise sec.error("mass", "only a transmissibility names a mass")
    columns, units = _columns_and_units(sec, curve)
    anchors, interface = _anchors_and_interface(sec)
    free, bounds = _free_and_bounds(sec, body)
    static_mass, fix_total = _total_mass(sec, body, units, free, bounds)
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
        **_solver_settings(sec),
    )


def _columns_and_units(sec: Section, curve: str) -> tuple[dict[str, str], dict[str, str]]:
    """``columns`` (role → column name) and ``units`` (role → unit, defaults filled in)."""
    what = "a table {frequency, magnitude, phase}"
    cols = Section(sec.get("columns", dict, what=what), sec.label("columns"), sec.source, "path")
    cols.expect(COLUMN_ROLES)
    columns = {r: cols.get(r, str, what="the column's name (a string)") for r in COLUMN_ROLES}
    given = Section(sec.get("units", dict, {}, what), sec.label("units"), sec.source, "path")
    given.expect(COLUMN_ROLES)
    default_mag = MAGNITUDE_UNITS[curve][0]
    units = {"frequency": "Hz", "magnitude": default_mag, "phase": "deg"} | given.data
    allowed = {
        "frequency": tuple(FREQUENCY_UNITS),
        "magnitude": MAGNITUDE_UNITS[curve],
        "phase": tuple(PHASE_UNITS),
    }
    for role, unit in units.items():
        if unit not in allowed[role]:
            raise given.error(
                role,
                f"unknown unit {unit!r} for a {curve} curve; expected one of {list(allowed[role])}",
            )
    return columns, units


def _anchors_and_interface(sec: Section) -> tuple[str, str]:
    """``anchors`` and ``interface``, checked together (``platform`` needs ``cab``)."""
    anchors = sec.get("anchors", str, "cab", f"one of {list(ANCHORS)}")
    if anchors not in ANCHORS:
        raise sec.error("anchors", f"{anchors!r}; expected one of {list(ANCHORS)}")
    interface = sec.get("interface", str, "seat", f"one of {list(INTERFACES)}")
    if interface not in INTERFACES:
        raise sec.error("interface", f"{interface!r}; expected one of {list(INTERFACES)}")
    if interface == "platform" and anchors != "cab":
        raise sec.error(
            "interface",
            "'platform' adds the forces of links to parts moving with the "
            "platform: it needs anchors = 'cab'",
        )
    return anchors, interface


def _free_and_bounds(
    sec: Section, body: BodyModel
) -> tuple[tuple[str, ...], dict[str, tuple[float, float]]]:
    """The free parameters in the body's order, and their (positive) bounds, SI."""
    values = body.parameters()
    all_free = [k for k in values if k != "m1"]
    free = sec.get("free", list, all_free, f"a list of parameter names from {all_free}")
    if not free or not all(isinstance(k, str) for k in free):
        raise sec.error("free", f"expected a non-empty list of names from {all_free}")
    for k in free:
        if k == "m1":
            raise sec.error(
                "free",
                "m1 is the rigid seat in this test: its mass is not in the "
                "measured force and cannot be fitted",
            )
        if k not in values:
            raise sec.error("free", f"unknown parameter {k!r}; expected names from {all_free}")
    if len(set(free)) != len(free):
        raise sec.error("free", "a parameter is named twice")
    free = tuple(k for k in values if k in free)  # the body's order

    raw = sec.get("bounds", dict, {}, "a table name = [lower, upper]")
    given = Section(raw, sec.label("bounds"), sec.source, "path")
    bounds: dict[str, tuple[float, float]] = {}
    for k in free:
        if given.has(k):
            bounds[k] = given.pair(k, "SI (log-scaled)")
            continue
        v = values[k]
        if v <= 0:
            raise given.error(
                k, f"{k} is {v} in the body: a log-scaled parameter needs explicit positive bounds"
            )
        bounds[k] = (v / 10.0, v * 10.0)
    extra = sorted(set(given.data) - set(free))
    if extra:
        raise given.error(extra[0], f"not a free parameter; free are {list(free)}")
    return free, bounds


def _total_mass(
    sec: Section,
    body: BodyModel,
    units: dict[str, str],
    free: tuple[str, ...],
    bounds: dict[str, tuple[float, float]],
) -> tuple[float | None, bool]:
    """``static_mass`` (kg or None) and ``fix_total_mass``, reachable within the bounds."""
    values = body.parameters()
    static_mass = sec.positive("static_mass", None, "kg")
    fix_total = sec.get("fix_total_mass", bool, False)
    if (fix_total or units["magnitude"] == "normalised") and static_mass is None:
        why = "fix_total_mass" if fix_total else "units.magnitude = 'normalised'"
        raise sec.error("static_mass", f"missing; {why} needs the occupant's static mass in kg")
    if fix_total and not any(k.startswith("m") for k in free):
        raise sec.error("fix_total_mass", "no mass is free: nothing to fix the total with")
    if fix_total:  # Σ m_j = static_mass must be reachable within the bounds
        occupant = [f"m{j}" for j in range(2, body.n + 1)]
        low = sum(bounds[m][0] if m in free else values[m] for m in occupant)
        high = sum(bounds[m][1] if m in free else values[m] for m in occupant)
        if not low <= static_mass <= high:
            raise sec.error(
                "static_mass",
                f"{static_mass:g} kg cannot be met with fix_total_mass: within their bounds "
                f"the occupant's masses m2..m{body.n} sum to {low:g}..{high:g} kg",
            )
    return static_mass, fix_total


def _solver_settings(sec: Section) -> dict[str, Any]:
    """``frequency_range``, ``phase_weight`` and the solver's starts, seed and limits."""
    frange = sec.pair("frequency_range", "Hz", None)
    phase_weight = sec.positive("phase_weight", 1.0)
    starts = sec.get("starts", int, 6, "a whole number of starts >= 1")
    seed = sec.get("seed", int, 0, "an integer seed")
    from_preset = sec.get("start_from_preset", bool, True)
    max_iter = sec.get("max_iter", int, 200, "an iteration limit >= 1")
    tol = sec.positive("tol", 1e-10)
    if starts < 1 or max_iter < 1:
        raise sec.error("starts" if starts < 1 else "max_iter", "must be at least 1")
    return {
        "frequency_range": frange,
        "phase_weight": phase_weight,
        "starts": starts,
        "seed": seed,
        "start_from_preset": from_preset,
        "max_iter": max_iter,
        "tol": tol,
    }
