"""The export of a design point: CasADi's generated step, the C interface, README, metadata."""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import pandas as pd

from workbench.errors import InputError
from workbench.export.controller import (
    _IDENT,
    DEFAULT_VELOCITY_MAX,
    DigitalController,
    Signal,
    _signal_json,
    digital_controller,
)
from workbench.export.front import read_front_point
from workbench.export.interface import c_header, c_source, readme
from workbench.jsonsafe import json_text
from workbench.outputs import versions, write_text


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote, and the design point it came from.

    Attributes
    ----------
    directory
        The output folder.
    prefix
        Prefix of every C symbol and file name.
    files
        File name → SHA-256 of its contents.
    rate_hz
        The fixed sample rate, Hz.
    gains
        (k1 N/m, k2 N s/m); another controller structure's parameters in its order.
    names
        The parameters' names (``k1``, ``k2`` for eq. 4.14).
    design, system
        Design name and system.
    point
        Point number on the front, or ``None`` for gains given directly.
    measurements, commands
        The step's inputs and outputs.
    observer_substeps
        RK4 sub-steps of the element observer a sample (0: no observer).
    design_point
        The content of ``design_point.json``.
    """

    directory: Path
    prefix: str
    files: dict[str, str]
    rate_hz: float
    gains: tuple[float, ...]
    design: str
    system: str
    point: int | None
    measurements: tuple[Signal, ...]
    commands: tuple[Signal, ...]
    observer_substeps: int
    design_point: dict[str, Any] = field(repr=False, default_factory=dict)
    names: tuple[str, ...] = ("k1", "k2")

    def to_json(self) -> dict[str, Any]:
        """Plain-data form (SI units)."""
        return {
            "directory": str(self.directory),
            "prefix": self.prefix,
            "files": dict(self.files),
            "rate_hz": self.rate_hz,
            **_gains_keys(self.names, self.gains),
            "design": self.design,
            "system": self.system,
            "point": self.point,
            "measurements": [_signal_json(s) for s in self.measurements],
            "commands": [_signal_json(s) for s in self.commands],
            "observer_substeps": self.observer_substeps,
        }

    def to_frame(self) -> pd.DataFrame:
        """The step's signals, one row each: role, index, name, unit, limits."""
        rows = [
            {"role": "measurement", "index": i, "name": s.name, "unit": s.unit}
            | {"lower": s.lower, "upper": s.upper, "description": s.description}
            for i, s in enumerate(self.measurements)
        ]
        rows += [
            {"role": "command", "index": i, "name": s.name, "unit": s.unit}
            | {"lower": s.lower, "upper": s.upper, "description": s.description}
            for i, s in enumerate(self.commands)
        ]
        return pd.DataFrame(rows)


def _default_prefix(design_name: str, system: str) -> str:
    text = re.sub(r"[^A-Za-z0-9_]", "_", f"{design_name}_{system}").lower()
    return text if re.match(r"^[a-z_]", text) else f"wb_{text}"


def export_controller(
    design: Any,
    system: str,
    out: str | Path,
    *,
    gains: tuple[float, ...] | None = None,
    point: int | None = None,
    front: str | Path | None = None,
    rate_hz: float | None = None,
    velocity_max: float = DEFAULT_VELOCITY_MAX,
    prefix: str | None = None,
) -> ExportResult:
    """Export a design point of ``system`` as C source for a real-time target.

    Parameters
    ----------
    design
        A :class:`workbench.studies.Design`.
    system
        ``"semi-active"``, ``"active"`` or ``"ideal"``.
    out
        Output folder (created).
    gains
        (k1 N/m, k2 N s/m), another structure's parameters, or ``None`` with ``point``.
    point
        Point number (1-based) on the stored front, or ``None`` with ``gains``.
    front
        The front file; default ``results/<design>/pareto_<system>.json``.
    rate_hz
        Sample rate, Hz; default the design's rate.
    velocity_max
        Stroke-velocity range the element observer resolves, m/s.
    prefix
        Prefix of the C symbols and files (a C identifier); default from the design
        name and the system.

    Returns
    -------
    ExportResult

    Raises
    ------
    InputError
        The passive system, a missing system, gains and point both or neither given, a
        point not on the stored front (or not optimal), a front traced on another
        design, a rate below what the element needs, a bad prefix.
    """
    if system == "passive":
        raise InputError(
            "the passive seat has no controller to export: --system must be semi-active, "
            "active or ideal"
        )
    spec = design.system(system)  # unknown or absent system: InputError
    entry, gains = _gains_of(design, system, gains, point, front)
    prefix = prefix or _default_prefix(design.name, system)
    if not _IDENT.match(prefix):
        raise InputError(f"prefix {prefix!r} is not a C identifier (letters, digits, _)")
    ctrl = digital_controller(design, system, gains, rate_hz, velocity_max, name=f"{prefix}_policy")
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create the output folder {out}: {err.strerror}") from None
    meta = _metadata(design, system, spec, entry, gains, prefix, ctrl)
    files = _write_files(ctrl, prefix, meta, out)
    return ExportResult(
        directory=out,
        prefix=prefix,
        files=files,
        rate_hz=ctrl.rate_hz,
        gains=ctrl.gains,
        design=design.name,
        system=system,
        point=meta["point"],
        measurements=ctrl.measurements,
        commands=ctrl.commands,
        observer_substeps=ctrl.observer_substeps,
        design_point=meta,
        names=ctrl.structure.parameter_names,
    )


def _gains_keys(names: tuple[str, ...], gains: tuple[float, ...]) -> dict[str, Any]:
    """``k1``, ``k2`` (eq. 4.14), or ``k1``, ``k2`` null and ``parameters`` by name."""
    if tuple(names) == ("k1", "k2"):
        return {"k1": gains[0], "k2": gains[1]}
    return {"k1": None, "k2": None, "parameters": dict(zip(names, gains, strict=True))}


def _gains_of(
    design: Any,
    system: str,
    gains: tuple[float, ...] | None,
    point: int | None,
    front: str | Path | None,
) -> tuple[dict[str, Any] | None, tuple[float, ...]]:
    """The front entry (``None`` for gains given) and the gains (k1 N/m, k2 N s/m; another
    structure's parameters in its order)."""
    if (gains is None) == (point is None):
        raise InputError("give exactly one of a front point (--point N) or gains (--gains=K1,K2)")
    if point is None:
        return None, gains
    entry = _front_entry(design, system, int(point), front)
    structure = design.system(system).controller
    if structure.is_default:
        return entry, (float(entry["k1"]), float(entry["k2"]))
    params = entry.get("parameters") or {}
    missing = [n for n in structure.parameter_names if n not in params]
    if missing:
        raise InputError(
            f"point {point} of the stored front has no {missing}: it was traced with another "
            f"controller than the design's {list(structure.parameter_names)}; re-trace it"
        )
    return entry, tuple(float(params[n]) for n in structure.parameter_names)


def _front_entry(design: Any, system: str, point: int, front: str | Path | None) -> dict[str, Any]:
    """The front point to export, checked against the design it was traced on."""
    front_path = (
        Path(front)
        if front is not None
        else Path("results") / design.name / f"pareto_{system}.json"
    )
    entry = read_front_point(front_path, point, system)
    if entry["front_digest"] is not None and entry["front_digest"] != design.digest():
        raise InputError(
            f"the front was traced on design digest {entry['front_digest']}, the design "
            f"{design.path} is now {design.digest()}: re-trace the front or give --gains",
            str(front_path),
        )
    return entry


def _generate_core(ctrl: DigitalController, core: str, out: Path) -> dict[str, int]:
    """Write CasADi's C of the step (``<core>.c``, ``<core>.h``); its work sizes."""
    cg = ca.CodeGenerator(
        core,
        {"with_header": True, "casadi_real": "double", "casadi_int": "long long int"},
    )
    cg.add(ctrl.step)
    cg.generate(str(out) + "/")
    core_c = (out / f"{core}.c").read_text()
    sz_w = max([ctrl.step.sz_w()] + [int(m) for m in re.findall(r"_SZ_W (\d+)", core_c)])
    return {
        "arg": ctrl.step.sz_arg(),
        "res": ctrl.step.sz_res(),
        "iw": max(1, ctrl.step.sz_iw()),
        "w": max(1, sz_w),
    }


def _metadata(
    design: Any,
    system: str,
    spec: Any,
    entry: dict[str, Any] | None,
    gains: tuple[float, float],
    prefix: str,
    ctrl: DigitalController,
) -> dict[str, Any]:
    """The content of ``design_point.json`` (before the file hashes)."""
    return {
        "design": design.name,
        "design_file": str(design.path),
        "design_digest": design.digest(),
        "system": system,
        "point": entry["point"] if entry else None,
        **_gains_keys(ctrl.structure.parameter_names, gains),
        "front": {
            k: entry.get(k)
            for k in ("front_file", "front_sha256", "front_digest", "tfe", "travel", "status")
        }
        | {"entry": {k: v for k, v in entry.items() if not k.startswith("front_")}}
        if entry
        else None,
        "element_source": spec.source,
        "travel_limit_m": design.suspension.travel_limit,
        "prefix": prefix,
        "controller": ctrl.describe(),
        "versions": versions(),
    }


def _write_files(
    ctrl: DigitalController, prefix: str, meta: dict[str, Any], out: Path
) -> dict[str, str]:
    """Write every file of the export into ``out``; file name → SHA-256.

    CasADi's step (``<prefix>_core.c``, ``.h``), the interface (``<prefix>.h``, ``.c``),
    ``README.md``, and last ``design_point.json`` (``meta`` with the others' hashes).
    """
    core = f"{prefix}_core"
    sizes = _generate_core(ctrl, core, out)
    write_text(out / f"{prefix}.h", c_header(ctrl, prefix, meta, sizes))
    write_text(out / f"{prefix}.c", c_source(ctrl, prefix, core))
    write_text(out / "README.md", readme(ctrl, prefix, meta))
    names = [f"{prefix}.h", f"{prefix}.c", f"{core}.c", f"{core}.h", "README.md"]
    files = {n: hashlib.sha256((out / n).read_bytes()).hexdigest() for n in names}
    meta["files"] = dict(files)
    write_text(out / "design_point.json", json_text(meta) + "\n")
    files["design_point.json"] = hashlib.sha256(
        (out / "design_point.json").read_bytes()
    ).hexdigest()
    return files
