"""A force-map study file, validated into a :class:`ForceMapStudy` (keys in
:mod:`workbench.identify.force_map`)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from workbench.actuators.muscle import MODELS
from workbench.errors import InputError
from workbench.tomlfile import Section, read_toml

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
    top = Section(read_toml(path, "study"), "", path, "key")
    top.expect(_TOP_KEYS | {"pair"})
    kind = top.get("kind", str, None, "'force_map'")
    if kind != "force_map":
        raise top.error("kind", "expected 'force_map'", value=repr(kind))
    model = top.get("model", str, what=f"one of {list(MODELS)}")
    if model not in MODELS:
        raise top.error("model", f"expected one of {list(MODELS)}", value=repr(model))
    rest_length = top.positive("rest_length", unit="m")
    inner_radius = top.positive("inner_radius", None, "m")
    if inner_radius is None and model == "tondu_lopez":
        raise InputError("missing key 'inner_radius' (m): model 'tondu_lopez' needs it", str(path))
    pair = _pair_settings(top)
    name = top.get("name", str, path.stem, "letters, digits, '_', '-', '.'")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise top.error("name", "expected letters, digits, '_', '-', '.'", value=repr(name))
    data_file = _map_file(top, path, data_root)
    return ForceMapStudy(
        path=path,
        name=name,
        model=model,
        data_file=data_file,
        rest_length=rest_length,
        inner_radius=inner_radius,
        pair=pair,
        description=str(top.data.get("description", "")),
    )


#: The units of the ``[pair]`` keys.
_PAIR_UNITS = {"tau": "s", "bias_pressure": "Pa", "max_pressure": "Pa", "stroke": "m"}


def _pair_settings(top: Section) -> PairSettings:
    """The ``[pair]`` table (positive values, the bias at most half the valve limit)."""
    sec = top.table("pair", {})
    sec.expect(_PAIR_UNITS)
    pair = PairSettings(**{k: sec.positive(k, unit=_PAIR_UNITS[k]) for k in sec.data})
    if pair.bias_pressure > pair.max_pressure / 2:
        raise sec.error(
            "bias_pressure",
            f"must not exceed pair.max_pressure / 2 = {pair.max_pressure / 2} Pa",
            value=repr(pair.bias_pressure),
        )
    return pair


def _map_file(top: Section, path: Path, data_root: str | Path | None) -> Path:
    """The map file: in ``data_root`` (or its sub-folder named like the study's), else
    in the study's ``data_root`` relative to the study file."""
    file = top.get("file", str, what="a file name")
    if not file:
        raise top.error("file", "expected a file name", value=repr(file))
    study_root = top.get("data_root", str, ".", "a path")
    if data_root is not None:
        root = Path(data_root)
        candidates = [root / file, root / Path(study_root).name / file]
    else:
        root = (path.parent / study_root).resolve()
        candidates = [root / file]
    data_file = next((c for c in candidates if c.is_file()), None)
    if data_file is None:
        raise top.error(
            "file", f"map file {file!r} not found (looked in {[str(c) for c in candidates]})"
        )
    return data_file
