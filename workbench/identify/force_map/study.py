"""A force-map study file, validated into a :class:`ForceMapStudy` (keys in
:mod:`workbench.identify.force_map`)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workbench.actuators.muscle import MODELS
from workbench.errors import InputError
from workbench.tomlfile import read_toml

__all__ = ["ForceMapStudy", "PairSettings", "load_study"]

_TOP_KEYS = {
    "kind",
    "name",
    "model",
    "data_root",
    "file",
    "rest_length",
    "inner_radius",
    "description",
}
_PAIR_KEYS = {"tau", "bias_pressure", "max_pressure", "stroke"}


@dataclass(frozen=True)
class PairSettings:
    """The muscle pair whose frequency response the study reports.

    Attributes
    ----------
    tau
        Pressure time constant (s).
    bias_pressure
        Co-contraction bias p0 (Pa).
    max_pressure
        Valve limit p_max (Pa).
    stroke
        Half stroke of the suspension (m).
    """

    tau: float = 0.030
    bias_pressure: float = 300e3
    max_pressure: float = 600e3
    stroke: float = 0.025


@dataclass(frozen=True)
class ForceMapStudy:
    """A validated force-map study.

    Attributes
    ----------
    path
        The study file.
    name
        Study name (results folder, installed file name).
    model
        Force-law form.
    data_file
        The resolved map file.
    rest_length
        L0 (m).
    inner_radius
        r0 (m) or None.
    pair
        The pair of the frequency response.
    description
        Free text.
    """

    path: Path
    name: str
    model: str
    data_file: Path
    rest_length: float
    inner_radius: float | None
    pair: PairSettings = field(default_factory=PairSettings)
    description: str = ""


def _positive(spec: dict[str, Any], key: str, where: str, section: str = "") -> float:
    label = f"{section}.{key}" if section else key
    value = spec[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"key {label!r} = {value!r}: expected a number", where)
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"key {label!r} = {value!r}: expected a positive finite number", where)
    return float(value)


def load_study(path: str | Path, data_root: str | Path | None = None) -> ForceMapStudy:
    """Read and validate a force-map study.

    Parameters
    ----------
    path
        The study TOML file.
    data_root
        Folder holding the map file; overrides the study's ``data_root`` (which is
        relative to the study file). If the file is not in it, its sub-folder named like
        the last part of the study's ``data_root`` is tried, so the shared data root
        itself may be given.

    Raises
    ------
    InputError
        Missing or unreadable study, unknown key, wrong ``kind``, unknown model, missing
        or bad value, missing map file; the message names the file and the key.
    """
    path = Path(path)
    where = str(path)
    spec = read_toml(path, "study")
    unknown = set(spec) - _TOP_KEYS - {"pair"}
    if unknown:
        raise InputError(
            f"unknown key(s) {sorted(unknown)}; expected some of {sorted(_TOP_KEYS | {'pair'})}",
            where,
        )
    if spec.get("kind") != "force_map":
        raise InputError(f"key 'kind' = {spec.get('kind')!r}: expected 'force_map'", where)
    for key in ("model", "file", "rest_length"):
        if key not in spec:
            raise InputError(f"missing key {key!r}", where)
    model = spec["model"]
    if model not in MODELS:
        raise InputError(f"key 'model' = {model!r}: expected one of {list(MODELS)}", where)
    rest_length = _positive(spec, "rest_length", where)
    inner_radius = None
    if "inner_radius" in spec:
        inner_radius = _positive(spec, "inner_radius", where)
    elif model == "tondu_lopez":
        raise InputError("missing key 'inner_radius' (m): model 'tondu_lopez' needs it", where)
    pair = _pair_settings(spec, where)
    name = spec.get("name", path.stem)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise InputError(f"key 'name' = {name!r}: expected letters, digits, '_', '-', '.'", where)
    data_file = _map_file(spec, path, data_root, where)
    description = spec.get("description", "")
    return ForceMapStudy(
        path=path,
        name=name,
        model=model,
        data_file=data_file,
        rest_length=rest_length,
        inner_radius=inner_radius,
        pair=pair,
        description=str(description),
    )


def _pair_settings(spec: dict[str, Any], where: str) -> PairSettings:
    """The ``[pair]`` table (positive values, the bias at most half the valve limit)."""
    pair_spec = spec.get("pair", {})
    if not isinstance(pair_spec, dict):
        raise InputError("key 'pair' must be a table", where)
    unknown = set(pair_spec) - _PAIR_KEYS
    if unknown:
        expected = sorted(f"pair.{k}" for k in _PAIR_KEYS)
        raise InputError(
            f"unknown key(s) {sorted(f'pair.{k}' for k in unknown)}; expected some of {expected}",
            where,
        )
    pair = PairSettings(**{k: _positive(pair_spec, k, where, "pair") for k in pair_spec})
    if pair.bias_pressure > pair.max_pressure / 2:
        raise InputError(
            f"key 'pair.bias_pressure' = {pair.bias_pressure}: must not exceed "
            f"pair.max_pressure / 2 = {pair.max_pressure / 2} Pa",
            where,
        )
    return pair


def _map_file(spec: dict[str, Any], path: Path, data_root: str | Path | None, where: str) -> Path:
    """The map file: in ``data_root`` (or its sub-folder named like the study's), else
    in the study's ``data_root`` relative to the study file."""
    file = spec["file"]
    if not isinstance(file, str) or not file:
        raise InputError(f"key 'file' = {file!r}: expected a file name", where)
    study_root = spec.get("data_root", ".")
    if not isinstance(study_root, str):
        raise InputError(f"key 'data_root' = {study_root!r}: expected a path", where)
    if data_root is not None:
        root = Path(data_root)
        candidates = [root / file, root / Path(study_root).name / file]
    else:
        root = (path.parent / study_root).resolve()
        candidates = [root / file]
    data_file = next((c for c in candidates if c.is_file()), None)
    if data_file is None:
        raise InputError(
            f"key 'file': map file {file!r} not found (looked in {[str(c) for c in candidates]})",
            where,
        )
    return data_file
