"""Body model from a measured apparent-mass or transmissibility curve (issue 7, item 4).

The body of a design (:mod:`workbench.body`) is fitted to a frequency response measured
on a rigid seat: the seat, mass 1 of the body, moves with the base q_s (a rigid seat
has no suspension of its own), and the occupant's masses m_2..m_n respond through the
links. Two curves are offered:

* **apparent mass** M(jω) = F(jω)/a_s(jω), kg: F is the force the seat exerts on the
  occupant, the sum of the forces of the links from mass 1 (``interface = "seat"``, a
  force plate under the occupant), or that plus the forces of the links to the
  "immovable" parts when these move with the platform (``interface = "platform"``:
  the whole rig on the force plate, hands on a steering wheel fixed to the platform).
  a_s = −ω² q_s is the seat's acceleration. The mass of the seat frame itself is not
  in F (mass cancellation, as in a laboratory test), so m_1 is not identifiable and
  never free.
* **transmissibility** T_k(jω) = a_k(jω)/a_s(jω) = q_k/q_s of a named mass k ≥ 2
  (seat-to-head: the top mass of the preset), dimensionless.

Model (paper eqs 3.1–3.6 on a rigid seat): with q_1 = q_s and the occupant's
coordinates q_o = [q_2..q_n], the occupant's rows of M q̈ + D q̇ + C q = f give, in the
frequency domain,

    (C_oo − ω² M_oo + jω D_oo) q_o = b(jω) q_s,
    b_j = (c_1j + jω d_1j) + [cab anchors] (c_j + jω d_j),

and F = Σ_j (c_1j + jω d_1j)(q_s − q_j) [+ Σ_j (c_j + jω d_j)(q_s − q_j) for
``"platform"``]. ``anchors = "cab"`` (default here) lets the links to immovable parts
(hands on the steering wheel, c_j, d_j) move with the platform, as they do on a test
rig; ``"inertial"`` ties them to the ground (the paper's form for a vehicle, docs/science.md
§1). The complex algebra is written as real and imaginary parts: the complex system
becomes the real one [[K_r, −K_i], [K_i, K_r]] [Re q; Im q] = [Re b; Im b], built and
solved symbolically in CasADi from the body's parameters, so the same expressions give
the response, its exact Jacobian and the fit.

Fit
---
* Residual per frequency: the complex logarithm of model/measured,
  ``ln(H_model/H_meas) = ln|H_model|/|H_meas| + j (φ_model − φ_meas)``: its real part is
  the log-magnitude error (nepers), its imaginary part the phase error in radians,
  wrapped to (−π, π] (no unwrapping needed). The phase part is multiplied by
  ``phase_weight`` (default 1: a relative complex error weighs the same in magnitude
  and phase, which is what a relative measurement noise does). Least squares in these
  residuals is the maximum-likelihood fit for relative (multiplicative) noise.
* Parameters: the free ones (default: every occupant mass and every link's c and d) as
  θ = ln p (log-parameter scaling), within positive bounds (default a factor 10 either
  side of the preset's value). Optionally Σ_{j≥2} m_j = ``static_mass`` (the occupant's
  measured static mass on the seat) as an equality constraint.
* Solver: Ipopt through CasADi ``nlpsol``, exact Jacobian of the residuals (CasADi AD),
  Gauss–Newton Hessian ``JᵀJ`` (+ the exact Hessian of the mass constraint), from
  several seeded starts (the preset's values if asked, and log-uniform draws within the
  bounds); the best converged start is the answer.
* Standard errors: Gauss–Newton covariance ``s² (JᵀJ)⁻¹`` in θ with
  ``s² = ‖r‖²/(m − p)``, projected on the constraint's null space when the total mass is
  fixed (then p counts one parameter fewer), and SE(p) = p SE(θ) (delta method).
* Fit measures: NRMSE of the magnitude and of the phase (docs/science.md §5's definition,
  ‖model − meas‖₂/‖meas − mean(meas)‖₂, over the fitted frequencies).

The result (:class:`ApparentMassResult`) is written to ``results/<study>/`` and, with
``workbench identify --install``, becomes a body file ``data/bodies/<study>.json``
(:func:`install_body`; format in :func:`workbench.body.load_body_file`) that a design
names with ``[body] preset_file``.

Study file (``identification/<name>.toml``)::

    name = "body_x_apparent_mass"          # optional, default the file stem
    description = "..."
    [apparent_mass]
    file = "../data/apparent_mass/x.csv"   # relative to the study file (or --data-root)
    curve = "apparent_mass"                # or "transmissibility" (then mass = 3 or a name)
    columns = { frequency = "f_hz", magnitude = "m_kg", phase = "phase_deg" }
    units = { frequency = "Hz", magnitude = "kg", phase = "deg" }
    preset = "seated_x_3dof"               # or preset_file = "../data/bodies/other.json"
    occupant_mass = 90.0                   # kg, optional: scales the preset first
    axis = "x"                             # optional check of the preset's axis
    anchors = "cab"                        # or "inertial"
    interface = "seat"                     # or "platform"
    free = ["m2", "m3", "c12", "d12"]      # default: all occupant masses and links
    bounds = { m2 = [10.0, 80.0] }         # default: value/10 .. value*10
    static_mass = 55.0                     # kg; needed for magnitude unit "normalised"
    fix_total_mass = false                 # true: m2 + ... + mn = static_mass
    frequency_range = [0.25, 20.0]         # Hz, optional
    phase_weight = 1.0
    starts = 6
    seed = 0
    start_from_preset = true
    max_iter = 200
    tol = 1e-10

Units: frequency ``"Hz"`` or ``"rad/s"``; magnitude ``"kg"`` or ``"normalised"``
(divided by ``static_mass``) for an apparent mass, ``"1"`` or ``"dB"`` (20 log10) for a
transmissibility; phase ``"deg"`` or ``"rad"``.
"""

from __future__ import annotations

import json
import logging
import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from workbench.body import PRESETS, BodyModel, Link, load_body_file
from workbench.errors import InputError
from workbench.jsonsafe import json_safe
from workbench.outputs import install_text, write_csv, write_figure, write_text
from workbench.tomlfile import read_toml

__all__ = [
    "CURVES",
    "ApparentMassStudy",
    "MeasuredCurve",
    "ParameterFit",
    "ApparentMassResult",
    "load_study",
    "load_curve",
    "response_function",
    "apparent_mass",
    "transmissibility",
    "fit_body",
    "run_study",
    "install_body",
    "IDENTIFIABLE_CONDITION",
]

log = logging.getLogger(__name__)

CURVES = ("apparent_mass", "transmissibility")
ANCHORS = ("cab", "inertial")
INTERFACES = ("seat", "platform")
FREQUENCY_UNITS = {"Hz": 1.0, "rad/s": 1.0 / (2 * math.pi)}  # to Hz
PHASE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}  # to rad
MAGNITUDE_UNITS = {"apparent_mass": ("kg", "normalised"), "transmissibility": ("1", "dB")}
COLUMN_ROLES = ("frequency", "magnitude", "phase")
# Largest condition number of the (constraint-projected) Jacobian in ln p for which the
# free parameters count as determined by the curve: beyond it a direction is flat to
# within what 3 % noise on a few dozen points can resolve by many orders of magnitude.
IDENTIFIABLE_CONDITION = 1.0e6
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
        Role → unit (see the module docstring).
    body
        The body whose parameters are fitted (a preset, scaled if asked); its values are
        the nominal values and the centre of the default bounds.
    body_source
        The preset's name or the body file it came from.
    anchors, interface
        See the module docstring.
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
    """Read and validate an apparent-mass study (layout in the module docstring).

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
        file itself is read by :func:`load_curve`).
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
    return ApparentMassStudy(
        name=name,
        description=description,
        path=path,
        data_file=data_file,
        curve=curve,
        mass=mass,
        columns={r: columns[r] for r in COLUMN_ROLES},
        units=units,
        body=body,
        body_source=body_source,
        anchors=anchors,
        interface=interface,
        free=free,
        bounds=bounds,
        static_mass=static_mass,
        fix_total_mass=fix_total,
        frequency_range=frange,
        phase_weight=phase_weight,
        starts=starts,
        seed=seed,
        start_from_preset=from_preset,
        max_iter=max_iter,
        tol=tol,
    )


# -- the measured curve ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MeasuredCurve:
    """A measured frequency response in SI units.

    Attributes
    ----------
    file
        Where it was read from.
    curve
        ``"apparent_mass"`` or ``"transmissibility"``.
    frequency_hz
        Frequencies, Hz (ascending).
    magnitude
        |H|: kg for an apparent mass, 1 for a transmissibility.
    phase_rad
        Phase of H, rad.
    """

    file: str
    curve: str
    frequency_hz: np.ndarray = field(repr=False)
    magnitude: np.ndarray = field(repr=False)
    phase_rad: np.ndarray = field(repr=False)

    @property
    def response(self) -> np.ndarray:
        """H as complex numbers (kg or 1)."""
        return self.magnitude * np.exp(1j * self.phase_rad)


def load_curve(study: ApparentMassStudy) -> MeasuredCurve:
    """Read a study's curve file and convert it to SI.

    Parameters
    ----------
    study
        From :func:`load_study`.

    Raises
    ------
    InputError
        For a missing file, a missing column (naming the columns found), a value that is
        not a finite number (naming the line), a non-positive frequency or magnitude,
        a repeated frequency, or fewer points in the frequency range than free
        parameters.
    """
    path = study.data_file
    src = str(path)
    if not path.is_file():
        raise InputError(f"curve file not found (study {study.path})", src)
    try:
        table = pd.read_csv(path, comment="#", skipinitialspace=True)
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputError(f"not a CSV table: {exc}", src) from None
    table.columns = [str(c).strip() for c in table.columns]
    cols = [study.columns[r] for r in COLUMN_ROLES]
    missing = [c for c in cols if c not in table.columns]
    if missing:
        role = COLUMN_ROLES[cols.index(missing[0])]
        raise InputError(
            f"missing column {missing[0]!r} (the study's columns.{role}); found "
            f"{list(table.columns)}",
            src,
        )
    values = table[cols].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float)
    bad = np.nonzero(~np.isfinite(values).all(axis=1))[0]
    if bad.size:
        raise InputError(f"row {int(bad[0]) + 1} of the data: {cols} must be finite numbers", src)
    if values.shape[0] == 0:
        raise InputError("no data rows", src)
    f = values[:, 0] * FREQUENCY_UNITS[study.units["frequency"]]
    mag = values[:, 1]
    phase = values[:, 2] * PHASE_UNITS[study.units["phase"]]
    unit = study.units["magnitude"]
    if unit == "dB":
        mag = 10.0 ** (mag / 20.0)
    if np.any(f <= 0):
        raise InputError(f"column {cols[0]!r}: frequencies must be positive", src)
    if np.any(mag <= 0):
        raise InputError(f"column {cols[1]!r}: magnitudes must be positive ({unit})", src)
    if unit == "normalised":
        mag = mag * float(study.static_mass)  # type: ignore[arg-type]
    order = np.argsort(f)
    f, mag, phase = f[order], mag[order], phase[order]
    if np.any(np.diff(f) <= 0):
        raise InputError(f"column {cols[0]!r}: a frequency is repeated", src)
    if study.frequency_range is not None:
        keep = (f >= study.frequency_range[0]) & (f <= study.frequency_range[1])
        f, mag, phase = f[keep], mag[keep], phase[keep]
    if 2 * f.size <= len(study.free):
        raise InputError(
            f"{f.size} points in the frequency range cannot determine {len(study.free)} parameters",
            src,
        )
    return MeasuredCurve(src, study.curve, f, mag, phase)


# -- the model ---------------------------------------------------------------------------------
def response_function(
    body: BodyModel,
    curve: str = "apparent_mass",
    mass: int | None = None,
    anchors: str = "cab",
    interface: str = "seat",
) -> ca.Function:
    """The body's frequency response on a rigid seat as a CasADi function.

    Parameters
    ----------
    body
        The body (its topology; the values are the function's input).
    curve
        ``"apparent_mass"`` (kg) or ``"transmissibility"`` (1).
    mass
        For a transmissibility, the 1-based index (≥ 2) of the responding mass.
    anchors
        ``"cab"``: links to immovable parts move with the platform; ``"inertial"``:
        they are tied to the ground.
    interface
        ``"seat"`` (force of the links from mass 1) or ``"platform"`` (plus the links to
        the moving immovable parts; needs ``anchors="cab"``).

    Returns
    -------
    casadi.Function
        ``response(p, omega) -> (re, im)``: p the body's parameters in the order of
        :meth:`BodyModel.parameters` (kg, N/m, N s/m), omega in rad/s (scalar);
        re and im of H(jω).
    """
    if curve not in CURVES:
        raise InputError(f"curve {curve!r}; expected one of {list(CURVES)}")
    if anchors not in ANCHORS:
        raise InputError(f"anchors {anchors!r}; expected one of {list(ANCHORS)}")
    if interface not in INTERFACES or (interface == "platform" and anchors != "cab"):
        raise InputError(f"interface {interface!r} with anchors {anchors!r} is not possible")
    if body.n < 2:
        raise InputError(f"body {body.name!r} has no occupant mass beside the seat")
    if curve == "transmissibility" and (mass is None or not 2 <= mass <= body.n):
        raise InputError(f"transmissibility needs a mass 2..{body.n}, got {mass!r}")
    names = list(body.parameters())
    p = ca.SX.sym("p", len(names))
    w = ca.SX.sym("omega")
    sym = dict(zip(names, ca.vertsplit(p), strict=True))
    no = body.n - 1  # occupant masses 2..n -> rows 0..no-1
    kr = ca.SX.zeros(no, no)  # C_oo − ω² M_oo (eqs 3.2, 3.5)
    ki = ca.SX.zeros(no, no)  # ω D_oo (eq. 3.3)
    br = ca.SX.zeros(no, 1)  # b(jω): what the moving seat (and cab) imposes, q_s = 1
    bi = ca.SX.zeros(no, 1)
    seat_c, seat_d = ca.SX.zeros(no, 1), ca.SX.zeros(no, 1)  # links whose force is measured
    for j in range(2, body.n + 1):
        kr[j - 2, j - 2] -= w**2 * sym[f"m{j}"]
    for lk in body.links:
        c, d = sym[f"c{lk.symbol}"], sym[f"d{lk.symbol}"]
        if lk.b is None:  # c_j, d_j to an immovable part, eqs (3.4), (3.6)
            i = lk.a - 2
            kr[i, i] += c
            ki[i, i] += w * d
            if anchors == "cab":
                br[i] += c
                bi[i] += w * d
                if interface == "platform":
                    seat_c[i] += c
                    seat_d[i] += d
            continue
        a, b = sorted((lk.a, lk.b))
        if a == 1:  # from the seat: its end moves with q_s
            i = b - 2
            kr[i, i] += c
            ki[i, i] += w * d
            br[i] += c
            bi[i] += w * d
            seat_c[i] += c
            seat_d[i] += d
            continue
        i, k = a - 2, b - 2
        for r, s, sign in ((i, i, 1), (k, k, 1), (i, k, -1), (k, i, -1)):
            kr[r, s] += sign * c
            ki[r, s] += sign * w * d
    big = ca.vertcat(ca.horzcat(kr, -ki), ca.horzcat(ki, kr))
    sol = ca.solve(big, ca.vertcat(br, bi))
    qr, qi = sol[:no], sol[no:]
    if curve == "transmissibility":
        re, im = qr[mass - 2], qi[mass - 2]  # a_k/a_s = q_k/q_s
    else:
        # F = Σ (c + jω d)(q_s − q_j) with q_s = 1; M = F/a_s, a_s = −ω²
        ur, ui = 1 - qr, -qi
        fr = ca.sum1(seat_c * ur - w * seat_d * ui)
        fi = ca.sum1(seat_c * ui + w * seat_d * ur)
        re, im = -fr / w**2, -fi / w**2
    return ca.Function(f"{curve}_response", [p, w], [re, im], ["p", "omega"], ["re", "im"])


def _evaluate(
    body: BodyModel,
    frequencies_hz: Sequence[float] | np.ndarray,
    curve: str,
    mass: int | None,
    anchors: str,
    interface: str,
) -> np.ndarray:
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    if f.size == 0 or np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise InputError("frequencies must be positive and finite, Hz")
    fn = response_function(body, curve, mass, anchors, interface).map(f.size)
    p = np.array(list(body.parameters().values()))
    re, im = fn(np.tile(p[:, None], (1, f.size)), 2 * np.pi * f[None, :])
    return np.array(re).ravel() + 1j * np.array(im).ravel()


def apparent_mass(
    body: BodyModel,
    frequencies_hz: Sequence[float] | np.ndarray,
    anchors: str = "cab",
    interface: str = "seat",
) -> np.ndarray:
    """Apparent mass M(jω) = F/a_s of a body on a rigid seat, kg (complex).

    Parameters
    ----------
    body
        The body model; mass 1 is the seat and moves with the base.
    frequencies_hz
        Frequencies, Hz (> 0).
    anchors
        ``"cab"`` (default) or ``"inertial"``: see :func:`response_function`.
    interface
        ``"seat"`` (default) or ``"platform"``.

    Returns
    -------
    numpy.ndarray
        Complex apparent mass, kg, one per frequency.

    Examples
    --------
    A single mass on a spring-damper tends to its mass at low frequency:

    >>> from workbench.body import BodyModel, Link
    >>> body = BodyModel((10.0, 50.0), (Link(1, 2, 2.0e4, 300.0),))
    >>> round(float(abs(apparent_mass(body, [0.01])[0])), 3)
    50.0
    """
    return _evaluate(body, frequencies_hz, "apparent_mass", None, anchors, interface)


def transmissibility(
    body: BodyModel,
    frequencies_hz: Sequence[float] | np.ndarray,
    mass: int | None = None,
    anchors: str = "cab",
) -> np.ndarray:
    """Seat-to-mass transmissibility a_k/a_s of a body on a rigid seat (complex, 1).

    Parameters
    ----------
    body
        The body model; mass 1 is the seat and moves with the base.
    frequencies_hz
        Frequencies, Hz (> 0).
    mass
        The responding mass, 1-based, ≥ 2 (default: the last, the head in the presets).
    anchors
        ``"cab"`` (default) or ``"inertial"``.

    Returns
    -------
    numpy.ndarray
        Complex transmissibility, one per frequency.
    """
    k = body.n if mass is None else mass
    return _evaluate(body, frequencies_hz, "transmissibility", k, anchors, "seat")


# -- results -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParameterFit:
    """One fitted (or fixed) body parameter.

    Attributes
    ----------
    name
        Paper symbol without the axis suffix (``m2``, ``c12``, ``d2``, ...).
    value
        Fitted value (SI: kg, N/m, N s/m).
    unit
        Its SI unit.
    standard_error
        Gauss–Newton standard error (SI), None for a fixed parameter.
    free
        Whether it was fitted.
    nominal
        The body's value before the fit (the preset's).
    lower, upper
        Bounds of a free parameter (SI), else None.
    at_bound
        Whether the fitted value sits on a bound (its standard error then means little).
    """

    name: str
    value: float
    unit: str
    standard_error: float | None
    free: bool
    nominal: float
    lower: float | None
    upper: float | None
    at_bound: bool

    def to_json(self) -> dict[str, Any]:
        """Plain data."""
        return dict(self.__dict__)


def _unit(name: str) -> str:
    return {"m": "kg", "c": "N/m", "d": "N s/m"}[name[0]]


@dataclass(frozen=True, eq=False)
class ApparentMassResult:
    """Outcome of a body fit to an apparent-mass or transmissibility curve.

    Attributes
    ----------
    study
        The study (resolved).
    status, converged
        Ipopt's return status of the chosen start, and whether it is a success.
    parameters
        Per body parameter: :class:`ParameterFit` (free and fixed), in the body's order.
    body
        The fitted body (a :class:`BodyModel`; name = the study's name).
    curve
        The measured curve (fitted frequencies only).
    model_response
        The fitted model's complex response at the measured frequencies.
    objective
        ½ ‖r‖² at the optimum (r: log-magnitude and weighted phase residuals).
    residual_sigma
        √(‖r‖²/(m − p)): the estimated noise level of one residual (Np or rad).
    rms_log_magnitude, rms_phase_rad
        Root mean square of the log-magnitude (Np ≈ relative) and phase (rad) errors.
    nrmse_magnitude, nrmse_phase
        NRMSE of |H| and of the phase (docs/science.md §5's definition).
    dof
        Residuals minus effective free parameters.
    condition_number
        Of the Jacobian in ln p (projected on the mass constraint, if any).
    identifiable
        Whether the condition number is below :data:`IDENTIFIABLE_CONDITION`: if not,
        the curve leaves a combination of parameters undetermined (their standard errors
        are then huge, not hidden).
    null_direction
        The least determined direction in ln p (largest component 1; components under
        0.05 left out).
    iterations, elapsed_s
        Ipopt iterations of the chosen start; wall time of the whole fit (s).
    starts
        Per start: origin, initial and final objective, status, iterations.
    versions
        Software versions.
    """

    study: ApparentMassStudy
    status: str
    converged: bool
    parameters: tuple[ParameterFit, ...]
    body: BodyModel
    curve: MeasuredCurve
    model_response: np.ndarray = field(repr=False)
    objective: float = 0.0
    residual_sigma: float = 0.0
    rms_log_magnitude: float = 0.0
    rms_phase_rad: float = 0.0
    nrmse_magnitude: float = 0.0
    nrmse_phase: float = 0.0
    dof: int = 0
    condition_number: float = 0.0
    identifiable: bool = True
    null_direction: dict[str, float] = field(default_factory=dict)
    iterations: int = 0
    elapsed_s: float = 0.0
    starts: tuple[dict[str, Any], ...] = ()
    versions: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The study's name."""
        return self.study.name

    def value(self, name: str) -> float:
        """Fitted value of a parameter (SI)."""
        return next(p.value for p in self.parameters if p.name == name)

    def standard_error(self, name: str) -> float | None:
        """Standard error of a parameter (SI), None if fixed."""
        return next(p.standard_error for p in self.parameters if p.name == name)

    def to_json(self) -> dict[str, Any]:
        """Plain data: status, parameters with standard errors, fit measures, study."""
        unit = "kg" if self.study.curve == "apparent_mass" else "1"
        return json_safe(
            {
                "study": self.study.name,
                "kind": "apparent_mass",
                "curve": self.study.curve,
                "mass": self.study.mass,
                "status": self.status,
                "converged": self.converged,
                "parameters": {p.name: p.value for p in self.parameters},
                "standard_errors": {p.name: p.standard_error for p in self.parameters},
                "units": {p.name: p.unit for p in self.parameters},
                "parameter_table": [p.to_json() for p in self.parameters],
                "body": _body_payload(self.body),
                "objective": self.objective,
                "residual": (
                    "complex log of model/measured: ln|H_model/H_meas| (Np) and "
                    f"{self.study.phase_weight:g} x phase difference (rad)"
                ),
                "residual_sigma": self.residual_sigma,
                "rms_log_magnitude": self.rms_log_magnitude,
                "rms_phase_rad": self.rms_phase_rad,
                "nrmse_magnitude": self.nrmse_magnitude,
                "nrmse_phase": self.nrmse_phase,
                "nrmse_definition": "||model - meas||_2 / ||meas - mean(meas)||_2 of |H| "
                f"({unit}) and of the phase (deg), over the fitted frequencies",
                "points": int(self.curve.frequency_hz.size),
                "frequency_range_hz": [
                    float(self.curve.frequency_hz[0]),
                    float(self.curve.frequency_hz[-1]),
                ],
                "dof": self.dof,
                "condition_number": self.condition_number,
                "identifiable": self.identifiable,
                "null_direction": dict(self.null_direction),
                "iterations": self.iterations,
                "elapsed_s": self.elapsed_s,
                "starts": list(self.starts),
                "spec": self.study.to_json(),
                "versions": self.versions,
            }
        )

    def to_frame(self) -> pd.DataFrame:
        """Per frequency: measured and model magnitude (kg or 1) and phase (deg)."""
        meas, model = self.curve.response, self.model_response
        dphi = np.angle(model / meas)
        return pd.DataFrame(
            {
                "frequency_hz": self.curve.frequency_hz,
                "magnitude_measured": np.abs(meas),
                "magnitude_model": np.abs(model),
                "phase_measured_deg": np.degrees(self.curve.phase_rad),
                "phase_model_deg": np.degrees(self.curve.phase_rad + dphi),
            }
        )

    def parameter_frame(self) -> pd.DataFrame:
        """Per parameter: name, value, unit, standard_error, free, nominal, bounds."""
        return pd.DataFrame([p.to_json() for p in self.parameters])

    def report(self) -> str:
        """A short Markdown report."""
        st = self.study
        what = (
            "apparent mass F/a_s [kg]"
            if st.curve == "apparent_mass"
            else f"transmissibility a_m{st.mass}/a_s [1]"
        )
        lines = [
            f"# Body fit: {st.name}",
            "",
            st.description,
            "",
            f"- curve: {what}, {self.curve.frequency_hz.size} points "
            f"{self.curve.frequency_hz[0]:.3g}–{self.curve.frequency_hz[-1]:.3g} Hz from "
            f"`{Path(self.curve.file).name}`",
            f"- body: {st.body_source} ({st.body.axis} axis, occupant "
            f"{st.body.occupant_mass} kg), rigid seat, anchors {st.anchors}, interface "
            f"{st.interface}",
            f"- Ipopt status: {self.status} (converged: {self.converged}), "
            f"{self.iterations} iterations, {len(self.starts)} starts, {self.elapsed_s:.1f} s",
            "- residual: complex log of model/measured (ln-magnitude in Np, phase in rad × "
            f"{st.phase_weight:g}), exact Jacobian, Gauss–Newton Hessian, log-parameters",
            f"- NRMSE magnitude {self.nrmse_magnitude:.4f}, phase {self.nrmse_phase:.4f}; rms "
            f"log-magnitude error {self.rms_log_magnitude:.4f} Np, rms phase error "
            f"{math.degrees(self.rms_phase_rad):.3f}° (residual σ {self.residual_sigma:.4f})",
        ]
        if st.fix_total_mass:
            lines.append(f"- total occupant mass fixed to the static mass {st.static_mass:g} kg")
        lines.append(
            f"- identifiability: condition number of the Jacobian in ln p "
            f"{self.condition_number:.3g}"
            + (
                " (every free parameter determined)"
                if self.identifiable
                else f": NOT IDENTIFIABLE, undetermined direction {self.null_direction}; fix "
                "the total mass or free fewer parameters (standard errors are meaningless)"
            )
        )
        lines += [
            "- standard errors: Gauss–Newton covariance s²(JᵀJ)⁻¹ in log-parameters, "
            f"s² = ‖r‖²/(m − p) with {self.dof} degrees of freedom; SE(p) = p·SE(ln p)",
            "",
            "| parameter | value | unit | std. error | nominal | bounds | |",
            "|---|---|---|---|---|---|---|",
        ]
        for p in self.parameters:
            se = "–" if p.standard_error is None else f"{p.standard_error:.3g}"
            bd = "fixed" if not p.free else f"{p.lower:.4g} – {p.upper:.4g}"
            flag = "at bound" if p.at_bound else ""
            lines.append(
                f"| {p.name} | {p.value:.5g} | {p.unit} | {se} | {p.nominal:.5g} | {bd} | {flag} |"
            )
        lines += ["", "| start | origin | objective start | objective end | status |"]
        lines.append("|---|---|---|---|---|")
        for s in self.starts:
            lines.append(
                f"| {s['start']} | {s['origin']} | {s['objective_initial']:.4g} | "
                f"{s['objective_final']:.6g} | {s['status']} |"
            )
        lines += ["", "Figure: response.png (data vs fitted model, magnitude and phase).", ""]
        return "\n".join(lines)

    def write(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write summary.json, curve.csv, parameters.csv, response.png and report.md.

        Parameters
        ----------
        out_dir
            Folder (created if missing).

        Returns
        -------
        Path
            The folder.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / "summary.json", json.dumps(self.to_json(), indent=2) + "\n")
        write_csv(self.to_frame(), out / "curve.csv")
        write_csv(self.parameter_frame(), out / "parameters.csv")
        _plot_response(self, out / "response.png")
        write_text(out / "report.md", self.report())
        return out


def _plot_response(result: ApparentMassResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    st = result.study
    f = result.curve.frequency_hz
    fine = np.geomspace(f[0], f[-1], 400)
    model = _evaluate(result.body, fine, st.curve, st.mass, st.anchors, st.interface)
    # the model's phase continued from the measured one at the first point
    phase = np.unwrap(np.angle(model))
    phase += 2 * np.pi * np.round((result.curve.phase_rad[0] - phase[0]) / (2 * np.pi))
    ylabel = "apparent mass |M| [kg]" if st.curve == "apparent_mass" else f"|a_m{st.mass}/a_s| [1]"
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    a1.semilogx(f, result.curve.magnitude, "o", ms=3, color="0.45", label="data")
    a1.semilogx(fine, np.abs(model), color="C0", label="fitted model")
    a1.set_ylabel(ylabel)
    a1.legend(fontsize=8)
    a1.grid(True, which="both", lw=0.3)
    a2.semilogx(f, np.degrees(result.curve.phase_rad), "o", ms=3, color="0.45")
    a2.semilogx(fine, np.degrees(phase), color="C0")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    a2.grid(True, which="both", lw=0.3)
    a1.set_title(
        f"{st.name}: NRMSE magnitude {result.nrmse_magnitude:.3f}, phase {result.nrmse_phase:.3f}",
        fontsize=9,
    )
    fig.tight_layout()
    write_figure(fig, path, dpi=90)
    plt.close(fig)


# -- the fit ---------------------------------------------------------------------------------
def _nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    den = float(np.linalg.norm(measured - measured.mean()))
    return float(np.linalg.norm(model - measured)) / den if den > 0 else math.nan


def _versions() -> dict[str, str]:
    return {"python": platform.python_version(), "casadi": ca.__version__, "numpy": np.__version__}


def fit_body(
    study: ApparentMassStudy,
    curve: MeasuredCurve | None = None,
    progress: Callable[[str], None] | None = None,
) -> ApparentMassResult:
    """Fit the study's free body parameters to its curve (method in the module docstring).

    Parameters
    ----------
    study
        From :func:`load_study`.
    curve
        The measured curve, if already loaded (default: :func:`load_curve`).
    progress
        Called with one-line progress messages (default: ``logging`` at INFO).

    Returns
    -------
    ApparentMassResult
        Also when Ipopt did not converge from any start (then ``converged`` is False).
    """
    say = progress or log.info
    t0 = time.perf_counter()
    curve = curve if curve is not None else load_curve(study)
    body = study.body
    values = body.parameters()
    names = list(values)
    free = list(study.free)
    idx = [names.index(k) for k in free]
    nf = len(free)
    theta = ca.SX.sym("theta", nf)
    p_nominal = np.array([values[k] for k in names])
    p_sym = [ca.SX(v) for v in p_nominal]
    for k, i in enumerate(idx):
        p_sym[i] = ca.exp(theta[k])  # log-parameter scaling: θ = ln p
    p_vec = ca.vertcat(*p_sym)
    resp = response_function(body, study.curve, study.mass, study.anchors, study.interface)
    meas = curve.response
    omega = 2 * np.pi * curve.frequency_hz
    r_mag, r_ph = [], []
    for k in range(omega.size):
        a, b = resp(p_vec, omega[k])
        c, d = float(meas[k].real), float(meas[k].imag)
        # ln(H_model/H_meas) = ln|H_model| − ln|H_meas| + j·(wrapped phase difference)
        r_mag.append(0.5 * ca.log(a**2 + b**2) - math.log(abs(meas[k])))
        r_ph.append(ca.atan2(b * c - a * d, a * c + b * d))
    r = ca.vertcat(*r_mag, study.phase_weight * ca.vertcat(*r_ph))
    jac = ca.jacobian(r, theta)
    f_obj = 0.5 * ca.sumsqr(r)
    mass_free = [k for k, n in enumerate(free) if n.startswith("m")]
    if study.fix_total_mass:
        fixed_mass = sum(values[f"m{j}"] for j in range(2, body.n + 1) if f"m{j}" not in free)
        g = ca.sum1(ca.vertcat(*[ca.exp(theta[k]) for k in mass_free])) + fixed_mass
        g = (g - float(study.static_mass)) / float(study.static_mass)  # type: ignore[arg-type]
        lbg = ubg = np.zeros(1)
    else:
        g = ca.SX(0, 1)
        lbg = ubg = np.zeros(0)
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", g.numel())
    hess_g = ca.hessian(ca.dot(lam_g, g), theta)[0] if g.numel() else ca.SX.zeros(nf, nf)
    hess_lag = ca.Function(
        "hess_lag",
        [theta, ca.SX.sym("p", 0), lam_f, lam_g],
        [ca.triu(lam_f * ca.mtimes(jac.T, jac) + hess_g)],  # Gauss–Newton: JᵀJ
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    opts = {
        "hess_lag": hess_lag,
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": study.max_iter,
        "ipopt.tol": study.tol,
        "ipopt.acceptable_tol": 1e3 * study.tol,
        "ipopt.acceptable_obj_change_tol": 1e-12,
    }
    solver = ca.nlpsol("body_fit", "ipopt", {"x": theta, "f": f_obj, "g": g}, opts)
    rj = ca.Function("rj", [theta], [r, jac])
    objective = ca.Function("objective", [theta], [f_obj])
    lo = np.log([study.bounds[k][0] for k in free])
    hi = np.log([study.bounds[k][1] for k in free])

    rng = np.random.default_rng(study.seed)
    starts: list[tuple[str, np.ndarray]] = []
    if study.start_from_preset:
        starts.append(("preset", np.clip(np.log(p_nominal[idx]), lo, hi)))
    while len(starts) < study.starts:
        starts.append((f"random {len(starts) + 1}", rng.uniform(lo, hi)))  # log-uniform
    say(
        f"{study.name}: {study.curve}, {curve.frequency_hz.size} points, {nf} free parameters, "
        f"{len(starts)} starts"
    )
    summaries: list[dict[str, Any]] = []
    best: tuple[float, np.ndarray, str, int, bool] | None = None
    for k, (origin, th0) in enumerate(starts):
        f0 = float(objective(th0))
        sol = solver(x0=th0, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        status = str(stats["return_status"])
        ok = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        th = np.array(sol["x"]).ravel()
        fk = float(objective(th))
        summaries.append(
            {
                "start": k + 1,
                "origin": origin,
                "objective_initial": f0,
                "objective_final": fk,
                "status": status,
                "iterations": int(stats["iter_count"]),
            }
        )
        say(f"start {k + 1}/{len(starts)} ({origin}): {f0:.4g} -> {fk:.6g}, {status}")
        # a converged start beats any that did not converge; then the lower objective
        if np.isfinite(fk) and (best is None or (ok, -fk) > (best[4], -best[0])):
            best = (fk, th, status, k, ok)
    if best is None:
        raise InputError(f"no start gave a finite objective for {study.name}", str(study.path))
    fk, th, status, kbest, converged = best
    say(f"best: start {kbest + 1} ({summaries[kbest]['origin']}), objective {fk:.6g}")

    # uncertainty: Gauss–Newton covariance, projected on the mass constraint if any
    rv, jv = (np.array(v) for v in rj(th))
    rv = rv.ravel()
    m = rv.size
    basis = np.eye(nf)
    if study.fix_total_mass:
        grad_g = np.zeros(nf)
        grad_g[mass_free] = np.exp(th[mass_free])
        _, _, vt = np.linalg.svd(grad_g[None, :])
        basis = vt[1:].T  # null space of the constraint's gradient
    p_eff = basis.shape[1]
    dof = max(m - p_eff, 1)
    s2 = float(rv @ rv) / dof
    jz = jv @ basis
    # full inverse through the SVD, no truncation: a direction the curve does not
    # determine shows up as a huge standard error, not as a hidden zero
    _, sv, vt = np.linalg.svd(jz, full_matrices=False)
    sv_safe = np.maximum(sv, np.finfo(float).tiny)
    cov = s2 * basis @ (vt.T / sv_safe**2) @ vt @ basis.T
    se_theta = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    condition = float(sv[0] / sv_safe[-1])
    identifiable = condition < IDENTIFIABLE_CONDITION
    null = basis @ vt[-1]
    null /= np.abs(null).max()
    null_direction = {free[k]: float(v) for k, v in enumerate(null) if abs(v) >= 0.05}
    if not identifiable:
        say(
            f"{study.name}: the curve does not determine every free parameter (condition "
            f"number {condition:.3g}); undetermined direction in ln p: {null_direction}. "
            "Fix the total mass (static_mass, fix_total_mass) or free fewer parameters."
        )

    p_fit = p_nominal.copy()
    p_fit[idx] = np.exp(th)
    params = []
    for i, n in enumerate(names):
        if n in free:
            k = free.index(n)
            tol_b = 1e-6 * (hi[k] - lo[k])
            params.append(
                ParameterFit(
                    n,
                    float(p_fit[i]),
                    _unit(n),
                    float(p_fit[i] * se_theta[k]),
                    True,
                    float(p_nominal[i]),
                    study.bounds[n][0],
                    study.bounds[n][1],
                    bool(th[k] - lo[k] < tol_b or hi[k] - th[k] < tol_b),
                )
            )
        else:
            params.append(
                ParameterFit(
                    n,
                    float(p_fit[i]),
                    _unit(n),
                    None,
                    False,
                    float(p_nominal[i]),
                    None,
                    None,
                    False,
                )
            )
    fitted = _with_values(body, dict(zip(names, p_fit, strict=True)), study.name, curve.file)
    model = _evaluate(
        fitted, curve.frequency_hz, study.curve, study.mass, study.anchors, study.interface
    )
    dphi = np.angle(model / meas)
    meas_deg = np.degrees(curve.phase_rad)
    elapsed = time.perf_counter() - t0
    result = ApparentMassResult(
        study=study,
        status=status,
        converged=converged,
        parameters=tuple(params),
        body=fitted,
        curve=curve,
        model_response=model,
        objective=fk,
        residual_sigma=math.sqrt(s2),
        rms_log_magnitude=float(np.sqrt(np.mean(np.log(np.abs(model) / curve.magnitude) ** 2))),
        rms_phase_rad=float(np.sqrt(np.mean(dphi**2))),
        nrmse_magnitude=_nrmse(np.abs(model), curve.magnitude),
        nrmse_phase=_nrmse(meas_deg + np.degrees(dphi), meas_deg),
        dof=dof,
        condition_number=condition,
        identifiable=identifiable,
        null_direction=null_direction,
        iterations=int(summaries[kbest]["iterations"]),
        elapsed_s=elapsed,
        starts=tuple(summaries),
        versions=_versions(),
    )
    say(
        f"{study.name}: {status}, NRMSE magnitude {result.nrmse_magnitude:.4f}, phase "
        f"{result.nrmse_phase:.4f} ({elapsed:.1f} s)"
    )
    return result


def _with_values(
    body: BodyModel, values: dict[str, float], name: str, source: str = "-"
) -> BodyModel:
    masses = tuple(float(values[f"m{j}"]) for j in range(1, body.n + 1))
    links = tuple(
        Link(lk.a, lk.b, float(values[f"c{lk.symbol}"]), float(values[f"d{lk.symbol}"]))
        for lk in body.links
    )
    return BodyModel(
        masses=masses,
        links=links,
        axis=body.axis,
        name=name,
        mass_names=body.mass_names,
        occupant_mass=body.occupant_mass,
        note=f"{body.name} fitted to the curve {Path(source).name} by identification study "
        f"{name!r}",
    )


def run_study(
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> ApparentMassResult:
    """Load an apparent-mass study, read its curve and fit (no files written).

    Parameters
    ----------
    path
        The study file (TOML).
    data_root
        Folder of the curve file, overriding the study file's folder.
    progress
        Called with progress messages.
    """
    study = load_study(path, data_root)
    return fit_body(study, load_curve(study), progress)


# -- the body file ------------------------------------------------------------------------------
def _body_payload(body: BodyModel) -> dict[str, Any]:
    return {
        "name": body.name,
        "axis": body.axis,
        "masses": [float(m) for m in body.masses],
        "mass_names": list(body.mass_names),
        "links": [
            {"a": lk.a, "c": lk.c, "d": lk.d}
            if lk.b is None
            else {"a": lk.a, "b": lk.b, "c": lk.c, "d": lk.d}
            for lk in body.links
        ],
        "occupant_mass": body.occupant_mass,
    }


def install_body(
    result: ApparentMassResult, folder: str | os.PathLike[str], force: bool = False
) -> Path:
    """Write a fitted body as a body file that a design names with ``preset_file``.

    Parameters
    ----------
    result
        A converged fit.
    folder
        The ``data/bodies`` folder (created if missing).

    Returns
    -------
    Path
        ``<folder>/<study>.json`` in the format read by
        :func:`workbench.body.load_body_file`: axis, masses (kg), links (a, b, c in N/m,
        d in N s/m; no b for a link to an immovable part), the anchors the fit assumed,
        occupant mass (kg), standard errors, and provenance (study, date, curve, NRMSE,
        Ipopt status).

    Raises
    ------
    InputError
        Naming the study, for a fit that did not converge or that does not determine
        every free parameter (nothing is written).
    """
    src = str(result.study.path)
    if not result.converged:
        raise InputError(f"body not installed: the fit did not converge ({result.status})", src)
    if not result.identifiable:
        raise InputError(
            "body not installed: the curve does not determine every free parameter "
            f"(undetermined: {result.null_direction}); fix the total mass (static_mass, "
            "fix_total_mass) or free fewer parameters",
            src,
        )
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{result.study.name}.json"
    st = result.study
    payload = {
        "format": "workbench body 1",
        **_body_payload(result.body),
        "anchors": st.anchors,
        "units": {"masses": "kg", "c": "N/m", "d": "N s/m", "occupant_mass": "kg"},
        "standard_errors": {p.name: p.standard_error for p in result.parameters if p.free},
        "note": result.body.note,
        "provenance": {
            "study": Path(st.path).name,
            "date": date.today().isoformat(),
            "curve": st.curve,
            "mass": st.mass,
            "data_file": Path(result.curve.file).name,
            "body": st.body_source,
            "anchors": st.anchors,
            "interface": st.interface,
            "fix_total_mass": st.fix_total_mass,
            "static_mass": st.static_mass,
            "status": result.status,
            "converged": result.converged,
            "nrmse_magnitude": result.nrmse_magnitude,
            "nrmse_phase": result.nrmse_phase,
            "points": int(result.curve.frequency_hz.size),
        },
    }
    return install_text(path, json.dumps(json_safe(payload), indent=2) + "\n", force)
