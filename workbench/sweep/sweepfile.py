"""The sweep file: its axes, its jobs and their keys (:func:`load_sweep`)."""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from workbench.errors import InputError
from workbench.outputs import plain_name, safe_stem
from workbench.tomlfile import Section, read_toml

EXECUTORS = ("local", "dask", "serial")
JOB_KINDS = ("evaluate", "pareto")
_SYSTEMS = ("passive", "semi-active", "active", "ideal")
_TOP_KEYS = ("name", "description", "design", "job", "systems", "gains", "set", "vary")
_RESERVED = ("job", "kind", "system")  # table columns no variation may take

# Columns of the tidy table, after the job's parameters (results only: no timings).
EVALUATE_COLUMNS = (
    "k1",
    "k2",
    "tfe",
    "travel",
    "travel_rms",
    "travel_max",
    "abscissa",
    "damping_min",
    "damping_min_extra",
    "end_stop_contacts",
    "status",
    "force_peak",
    "force_rms",
    "input_peak",
    "input_rms",
    "input_unit",
)
PARETO_COLUMNS = (
    "point",
    "k1",
    "k2",
    "tfe",
    "travel",
    "travel_rms",
    "status",
    "epsilon",
    "abscissa",
    "end_stop_contacts",
    "force_peak",
    "force_rms",
    "input_peak",
    "input_rms",
    "input_unit",
    "tfe_spread_min",
    "tfe_spread_max",
    "travel_spread_min",
    "travel_spread_max",
    "dominated",
    "damping_min",
    "delay_margin",
    "gain_margin",
    "delay_checked",
    "nlp_iterations",
    "passive_tfe",
    "passive_travel",
)


# -- the sweep file ------------------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One variation: a design key and the values it takes.

    Attributes
    ----------
    key
        Dotted design key (``body.occupant_mass``), or ``system`` / ``gains``.
    values
        The values set in the design (tables merge into the table they replace).
    labels
        What the table shows for each value (the value itself, a table's ``label``,
        or its compact JSON).
    """

    key: str
    values: tuple[Any, ...]
    labels: tuple[Any, ...]


@dataclass(frozen=True)
class Job:
    """One fully resolved job of a sweep.

    Attributes
    ----------
    index
        Position in the sweep's expansion (the order of the table).
    key
        Hash of the resolved job (:attr:`resolved`), 16 hex digits.
    kind
        ``"evaluate"`` or ``"pareto"``.
    system
        ``"passive"``, ``"semi-active"``, ``"active"`` or ``"ideal"``.
    params
        The job's variation labels by axis key (the table's parameter columns).
    gains
        ``(k1 N/m, k2 N s/m)`` for an evaluate job of a controlled system, else ``None``.
    resolved
        What the key hashes: kind, system, gains, the varied design document, digests
        of the files it names, the package version.
    design_dir
        Folder the design's relative paths resolve against (the base design's).
    base_design
        The base design file (for messages).
    """

    index: int
    key: str
    kind: str
    system: str
    params: dict[str, Any]
    gains: tuple[float, float] | None
    resolved: dict[str, Any] = field(repr=False)
    design_dir: str = ""
    base_design: str = ""

    @property
    def label(self) -> str:
        """``system, key=value, …`` for progress lines."""
        parts = [self.system] + [f"{k}={v}" for k, v in self.params.items() if k != "system"]
        if self.gains is not None:
            parts.append(f"k1={self.gains[0]:g}, k2={self.gains[1]:g}")
        return ", ".join(parts)

    def spec(self) -> dict[str, Any]:
        """Plain data for a worker process: everything :func:`run_job` needs."""
        return {
            "key": self.key,
            "resolved": self.resolved,
            "design_dir": self.design_dir,
            "base_design": self.base_design,
            "label": self.label,
        }


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file.

    Attributes
    ----------
    path
        The sweep file.
    name
        Its name (default: the file stem); results go to ``results/<name>/``.
    description
        Free text.
    design
        The base design file.
    kind
        ``"evaluate"`` or ``"pareto"``.
    systems
        The systems every variation runs with.
    gains
        Gain pairs (N/m, N s/m) of an evaluate sweep's controlled systems.
    settings
        Fixed changes of every job, by dotted design key (``[set]``).
    axes
        The variations (``[vary]``), in file order; every combination is a job.
    base
        The base design's parsed TOML.
    """

    path: Path
    name: str
    description: str
    design: Path
    kind: str
    systems: tuple[str, ...]
    gains: tuple[tuple[float, float], ...]
    settings: dict[str, Any]
    axes: tuple[Axis, ...]
    base: dict[str, Any] = field(repr=False)

    def jobs(self) -> list[Job]:
        """Every job of the sweep: each combination of the axes, each system (and gain pair).

        Returns
        -------
        list of Job
            In expansion order: the axes in file order (the last varying fastest), then
            the systems, then the gain pairs.
        """
        folder = self.design.resolve().parent
        doc0 = copy.deepcopy(self.base)
        doc0.setdefault("name", self.design.stem)  # the varied file's stem is not the name
        for key, value in self.settings.items():
            _apply(doc0, key, value, f"{self.path}: [set] {key}")
        jobs: list[Job] = []
        combos = itertools.product(*(range(len(a.values)) for a in self.axes))
        for combo in combos:
            doc = copy.deepcopy(doc0)
            params: dict[str, Any] = {}
            for axis, i in zip(self.axes, combo, strict=True):
                _apply(doc, axis.key, axis.values[i], f"{self.path}: [vary] {axis.key}")
                params[axis.key] = axis.labels[i]
            files = _file_digests(doc, folder)
            for system in self.systems:
                pairs: list[tuple[float, float] | None]
                if self.kind == "evaluate" and system != "passive":
                    pairs = list(self.gains)
                else:
                    pairs = [None]
                for gains in pairs:
                    resolved = {
                        "kind": self.kind,
                        "system": system,
                        "gains": None if gains is None else list(gains),
                        "design": doc,
                        "files": files,
                        "workbench": _version(),
                    }
                    jobs.append(
                        Job(
                            index=len(jobs),
                            key=_digest(resolved),
                            kind=self.kind,
                            system=system,
                            params=params | {"system": system},
                            gains=gains,
                            resolved=resolved,
                            design_dir=str(folder),
                            base_design=os.path.normpath(self.design),
                        )
                    )
        return jobs


def _version() -> str:
    try:
        return metadata.version("workbench")
    except metadata.PackageNotFoundError:
        return "unknown"


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _strings(obj: Any) -> Iterator[str]:
    if isinstance(obj, str):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _strings(v)
    elif isinstance(obj, list | tuple):
        for v in obj:
            yield from _strings(v)


def _file_digests(doc: dict[str, Any], folder: Path) -> dict[str, str]:
    """SHA-256 of every file a string of the design names (relative to ``folder``).

    A design names its spectra, records and fitted actuators by path; their contents are
    part of the job, so a changed data file changes the key.
    """
    out = {}
    for text in sorted(set(_strings(doc))):
        if not text or len(text) > 1024 or "\n" in text:
            continue
        try:
            path = folder / text
            if not path.is_file():
                continue
            out[text] = hashlib.sha256(path.read_bytes()).hexdigest()
        except (OSError, ValueError):
            continue
    return out


def _apply(doc: dict[str, Any], dotted: str, value: Any, where: str) -> None:
    """Set ``dotted`` (``section.key``) in ``doc``; a table merges into a table."""
    parts = dotted.split(".")
    node = doc
    for part in parts[:-1]:
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise InputError(f"{where}: {part!r} is a value in the design, not a table")
        node = nxt
    last = parts[-1]
    if isinstance(value, dict) and isinstance(node.get(last), dict):
        node[last] = {**node[last], **copy.deepcopy(value)}
    else:
        node[last] = copy.deepcopy(value)


def _flatten(table: dict[str, Any], prefix: str, leaf: Callable[[Any], bool]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and not leaf(value):
            out |= _flatten(value, name + ".", leaf)
        else:
            out[name] = value
    return out


def _labels(key: str, values: list[Any], where: str) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """The values to set and the labels the table shows (one type per column)."""
    plain, labels = [], []
    for v in values:
        if isinstance(v, dict) and "label" in v:
            label = v["label"]
            if not isinstance(label, str) or not label:
                raise InputError(f"{where}: [vary] {key}: 'label' must be a non-empty string")
            plain.append({k: x for k, x in v.items() if k != "label"})
            labels.append(label)
        elif isinstance(v, dict | list):
            plain.append(v)
            labels.append(json.dumps(v, sort_keys=True, default=str))
        else:
            plain.append(v)
            labels.append(v)
    numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in labels)
    if not numeric and not all(isinstance(x, str) for x in labels):
        labels = [x if isinstance(x, str) else json.dumps(x, default=str) for x in labels]
    if len({json.dumps(x, sort_keys=True, default=str) for x in labels}) != len(labels):
        raise InputError(f"{where}: [vary] {key}: values repeat; expected distinct values")
    return tuple(plain), tuple(labels)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file.

    Parameters
    ----------
    path
        The sweep TOML: ``design`` (base design, relative to this file), ``job``
        (``evaluate`` or ``pareto``), ``systems``, optional ``gains`` (pairs of
        k1 N/m, k2 N s/m for an evaluate sweep), ``[set]`` and ``[vary]`` (dotted
        design keys; ``[vary]`` values are lists).

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    InputError
        Naming the file, the key and what was expected, for anything wrong.
    """
    path = Path(path)
    top = Section(read_toml(path, "sweep"), "", path, style="path")
    top.expect(_TOP_KEYS)
    name = safe_stem(path.stem)
    if top.has("name"):  # plain_name refuses a name not fit for a folder, naming the key
        name = plain_name(top.data["name"], "name", str(path))
    description = top.get("description", str, "")
    rel = top.get("design", str, what="the base design file (relative to this file)")
    design = path.parent / rel
    if not design.is_file():
        raise top.error("design", f"file {design} does not exist")
    base = read_toml(design, "base design")
    kind = top.get("job", str, "pareto", what=f"one of {list(JOB_KINDS)}")
    if kind not in JOB_KINDS:
        raise top.error("job", f"{kind!r}; expected one of {list(JOB_KINDS)}")
    systems = _systems(top, kind)
    gains = _gains(top, kind, systems)
    if kind == "evaluate":
        _default_controllers(top, base, systems)
    set_raw = top.get("set", dict, {}, what="a table of design keys and values")
    settings = _flatten(set_raw, "", lambda v: False)
    axes = _axes(top, settings, path)
    sweep = Sweep(
        path=path,
        name=name,
        description=description,
        design=design,
        kind=kind,
        systems=tuple(systems),
        gains=gains,
        settings=settings,
        axes=tuple(axes),
        base=base,
    )
    sweep.jobs()  # a key that cannot be set (a value where a table is) is the file's mistake
    return sweep


def _systems(top: Section, kind: str) -> list[str]:
    """The sweep file's ``systems``, validated for a sweep of ``kind``.

    Parameters
    ----------
    top : Section
        The sweep file's top level.
    kind : str
        The sweep's job, ``"evaluate"`` or ``"pareto"``.

    Returns
    -------
    list of str
        The systems, in file order.
    """
    expected = f"a non-empty list of {list(_SYSTEMS)}"
    systems = top.get("systems", list, what=expected)
    if not systems:
        raise top.error("systems", f"expected {expected}, got []")
    for s in systems:
        if s not in _SYSTEMS:
            raise top.error("systems", f"{s!r}; expected one of {list(_SYSTEMS)}")
    if len(set(systems)) != len(systems):
        raise top.error("systems", "a system appears twice")
    if kind == "pareto" and "passive" in systems:
        raise top.error(
            "systems", "the passive seat has no gains: a pareto sweep needs controlled ones"
        )
    return systems


def _gains(top: Section, kind: str, systems: list[str]) -> tuple[tuple[float, float], ...]:
    """The sweep file's ``gains`` (k1 N/m, k2 N s/m), validated for ``kind`` and ``systems``.

    Parameters
    ----------
    top : Section
        The sweep file's top level.
    kind : str
        The sweep's job, ``"evaluate"`` or ``"pareto"``.
    systems : list of str
        The sweep's systems.

    Returns
    -------
    tuple of (float, float)
        The gain pairs (k1 N/m, k2 N s/m; either may be negative), in file order.
    """
    expected = "a list of pairs [k1, k2] of finite numbers (N/m, N s/m)"
    gains_raw = top.get("gains", list, [], what=expected)
    ok = all(
        isinstance(g, list)
        and len(g) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in g)
        and all(math.isfinite(v) for v in g)
        for g in gains_raw
    )
    if not ok:
        raise top.error("gains", f"expected {expected}")
    gains = tuple((float(a), float(b)) for a, b in gains_raw)
    controlled = [s for s in systems if s != "passive"]
    if kind == "evaluate" and controlled and not gains:
        raise top.error("gains", f"missing; the evaluate sweep of {controlled} needs gain pairs")
    if kind == "pareto" and gains:
        raise top.error(
            "gains", "a pareto sweep finds the gains; give gains only with job = 'evaluate'"
        )
    if len(set(gains)) != len(gains):
        raise top.error("gains", "a gain pair appears twice")
    return gains


def _default_controllers(top: Section, base: dict[str, Any], systems: list[str]) -> None:
    """An evaluate sweep's gains are pairs (k1, k2) of eq. 4.14: refuse a system of the base
    design that feeds back other signals or filters them (``[<system>.controller]``;
    a pareto sweep traces any structure).

    Parameters
    ----------
    top : Section
        The sweep file's top level.
    base : dict
        The base design's TOML.
    systems : list of str
        The sweep's systems.
    """
    for system in systems:
        sec = base.get(system)
        ctrl = sec.get("controller") if isinstance(sec, dict) else None
        if not isinstance(ctrl, dict):
            continue
        signals = ctrl.get("signals", ["deflection", "seat_velocity"])
        if signals != ["deflection", "seat_velocity"] or ctrl.get("filter"):
            raise top.error(
                "gains",
                f"pairs (k1, k2) of eq. 4.14, but the base design's [{system}.controller] "
                f"feeds back {signals}"
                + (" with filters" if ctrl.get("filter") else "")
                + ": an evaluate sweep takes the default controller only; sweep it with "
                "job = 'pareto', or evaluate it with `workbench evaluate --gains-file`",
            )


def _axes(top: Section, settings: dict[str, Any], path: Path) -> list[Axis]:
    """The sweep file's ``[vary]`` axes, in file order.

    Parameters
    ----------
    top : Section
        The sweep file's top level.
    settings : dict
        The sweep's ``[set]`` changes, by dotted design key (a key is set or varied).
    path : pathlib.Path
        The sweep file, for the messages.

    Returns
    -------
    list of Axis
    """
    what = "a table of design keys and lists of values"
    vary_raw = top.get("vary", dict, {}, what=what)
    axes = []
    for key, values in _flatten(vary_raw, "", lambda v: False).items():
        where = f"vary.{key}"
        if key in _RESERVED or key in EVALUATE_COLUMNS or key in PARETO_COLUMNS:
            raise top.error(where, f"{key!r} is a column of the results; vary a design key")
        if not isinstance(values, list) or not values:
            raise top.error(where, f"expected a non-empty list of values, got {values!r}")
        if key in settings:
            raise top.error(where, "is also in [set]; a key is either set or varied")
        plain, labels = _labels(key, values, str(path))
        axes.append(Axis(key, plain, labels))
    for axis in axes:  # a varied key and a varied key inside it would fight
        for other in axes:
            if other is not axis and other.key.startswith(axis.key + "."):
                raise top.error(f"vary.{other.key}", f"lies inside the varied {axis.key!r}")
    return axes
