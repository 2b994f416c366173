"""Design sweeps: one base design over lists of variations, on one machine or a Dask cluster.

A sweep file (``designs/sweeps/*.toml``) names a base design study, the kind of job
(``evaluate`` or ``pareto``), the systems, fixed changes (``[set]``) and variations
(``[vary]``) of any design key, e.g. the occupant mass (the body preset's own scaling:
m2, m3 and the body's springs and dampers in proportion to the mass, docs/science.md §1),
the excitation, the travel limit. Every combination of the variations is one job.

How a variation is applied
--------------------------
The base design's parsed TOML (:attr:`workbench.studies.Design.raw`) is copied and the
dotted keys are set (a table value is merged into the table it replaces). Inside the
worker, the varied document is written as TOML (:func:`toml_dumps`) to a scratch
folder, with the files it names made absolute against the base design's folder (so
that relative paths mean what they mean in the base design), and loaded by
:func:`workbench.studies.load_design`: it is validated exactly as a design file. A
value that the design refuses (a negative mass, an unknown key) fails that job, with
the reason, and no other. Nothing is written beside the base design.

Nothing lost, nothing done twice
--------------------------------
Each job is keyed by a hash of its fully resolved form: the varied design, the kind,
the system, the gains, the contents of every file the design names and the package
version (not the code itself: after changing the code, sweep into a fresh ``--out``
or delete its ``jobs/``). A finished job is written to ``<out>/jobs/<key>.json`` (atomically, by the
process that gathers the results) the moment it completes; a rerun of the same sweep
computes only the keys that are missing. Failed jobs are kept as such (``--retry-failed``
runs them again), except failures of the executor itself (a worker process that died
twice), which say nothing about the job and are retried by any rerun.

Executors
---------
``local`` (default): worker processes of this machine (spawned, one job at a time each;
a worker that dies is replaced and its job given once more). ``dask``: a
``dask.distributed`` LocalCluster on the loopback interface, or, with a scheduler
address, an existing Dask cluster (its workers must import this package and see the
design's files under the same paths). ``serial``: one job after another in this process.
Each job rebuilds its design inside the worker (CasADi objects do not pickle), from
plain data, so every executor computes the same numbers.

Results (``results/<sweep>/`` unless told otherwise): ``sweep.csv`` and
``sweep.parquet`` (one row per point, with its job's parameters; results only),
``timings.csv`` (seconds and worker per job), ``failures.csv``, ``fronts.png`` and
``summary.json``; what a job printed in a worker (solver warnings) goes to
``jobs/<key>.log``, not the terminal.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import hashlib
import itertools
import json
import logging
import math
import os
import shutil
import socket
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from workbench.errors import InputError, WorkbenchError
from workbench.jsonsafe import json_safe, json_text
from workbench.outputs import (
    plain_name,
    safe_stem,
    write_bytes,
    write_csv,
    write_figure,
    write_text,
)
from workbench.tomlfile import read_toml, toml_dumps

__all__ = [
    "Axis",
    "Job",
    "Sweep",
    "SweepResult",
    "load_sweep",
    "run_sweep",
    "run_job",
    "toml_dumps",
    "add_sweep_command",
    "cmd_sweep",
    "EXECUTORS",
    "JOB_KINDS",
]

log = logging.getLogger("workbench")

EXECUTORS = ("local", "dask", "serial")
JOB_KINDS = ("evaluate", "pareto")
_SYSTEMS = ("passive", "semi-active", "active", "ideal")
_TOP_KEYS = ("name", "description", "design", "job", "systems", "gains", "set", "vary")
_RESERVED = ("job", "kind", "system")  # table columns no variation may take
_LOCAL_ATTEMPTS = 2  # a job whose local worker dies is given once more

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
    from importlib import metadata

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
    raw = read_toml(path, "sweep")

    def err(key: str, message: str) -> InputError:
        return InputError(f"{key}: {message}", str(path))

    unknown = sorted(set(raw) - set(_TOP_KEYS))
    if unknown:
        raise err(unknown[0], f"unknown key; expected one of {list(_TOP_KEYS)}")
    name = plain_name(raw["name"], "name", str(path)) if "name" in raw else safe_stem(path.stem)
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise err("description", "expected a string")
    rel = raw.get("design")
    if not isinstance(rel, str):
        raise err("design", "missing; expected the base design file (relative to this file)")
    design = path.parent / rel
    if not design.is_file():
        raise err("design", f"file {design} does not exist")
    base = read_toml(design, "base design")
    kind = raw.get("job", "pareto")
    if kind not in JOB_KINDS:
        raise err("job", f"{kind!r}; expected one of {list(JOB_KINDS)}")
    systems = raw.get("systems")
    if not isinstance(systems, list) or not systems:
        raise err("systems", f"expected a non-empty list of {list(_SYSTEMS)}")
    for s in systems:
        if s not in _SYSTEMS:
            raise err("systems", f"{s!r}; expected one of {list(_SYSTEMS)}")
    if len(set(systems)) != len(systems):
        raise err("systems", "a system appears twice")
    if kind == "pareto" and "passive" in systems:
        raise err("systems", "the passive seat has no gains: a pareto sweep needs controlled ones")
    gains_raw = raw.get("gains", [])
    ok = isinstance(gains_raw, list) and all(
        isinstance(g, list)
        and len(g) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in g)
        and all(math.isfinite(v) for v in g)
        for g in gains_raw
    )
    if not ok:
        raise err("gains", "expected a list of pairs [k1, k2] of finite numbers (N/m, N s/m)")
    gains = tuple((float(a), float(b)) for a, b in gains_raw)
    controlled = [s for s in systems if s != "passive"]
    if kind == "evaluate" and controlled and not gains:
        raise err("gains", f"missing; the evaluate sweep of {controlled} needs gain pairs")
    if kind == "pareto" and gains:
        raise err("gains", "a pareto sweep finds the gains; give gains only with job = 'evaluate'")
    if len(set(gains)) != len(gains):
        raise err("gains", "a gain pair appears twice")
    set_raw = raw.get("set", {})
    if not isinstance(set_raw, dict):
        raise err("set", "expected a table of design keys and values")
    settings = _flatten(set_raw, "", lambda v: False)
    vary_raw = raw.get("vary", {})
    if not isinstance(vary_raw, dict):
        raise err("vary", "expected a table of design keys and lists of values")
    axes = []
    for key, values in _flatten(vary_raw, "", lambda v: False).items():
        if key in _RESERVED or key in EVALUATE_COLUMNS or key in PARETO_COLUMNS:
            raise err(f"vary.{key}", f"{key!r} is a column of the results; vary a design key")
        if not isinstance(values, list) or not values:
            raise err(f"vary.{key}", f"expected a non-empty list of values, got {values!r}")
        if key in settings:
            raise err(f"vary.{key}", "is also in [set]; a key is either set or varied")
        plain, labels = _labels(key, values, str(path))
        axes.append(Axis(key, plain, labels))
    for axis in axes:  # a varied key and a varied key inside it would fight
        for other in axes:
            if other is not axis and other.key.startswith(axis.key + "."):
                raise err(f"vary.{other.key}", f"lies inside the varied {axis.key!r}")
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


# -- one job, inside a worker ----------------------------------------------------------------
_ISOLATED: str | None = None  # the scratch folder a worker process works in


def _absolute_paths(obj: Any, names: dict[str, str], folder: Path) -> Any:
    """``obj`` with every string that names a file of ``names`` made absolute."""
    if isinstance(obj, str):
        return str(folder / obj) if obj in names else obj
    if isinstance(obj, dict):
        return {k: _absolute_paths(v, names, folder) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_absolute_paths(v, names, folder) for v in obj]
    return obj


def _load_varied(spec: dict[str, Any], scratch: Path):
    """The varied design of a job, validated by :func:`workbench.studies.load_design`.

    The document is written to ``scratch/design.toml`` with the files it names (those
    whose digests are part of the job) made absolute against the base design's folder;
    a path that names no file stays relative and is reported as the base design would
    report it (see :func:`_base_names`).
    """
    from workbench.studies import load_design

    resolved = spec["resolved"]
    doc = _absolute_paths(resolved["design"], resolved["files"], Path(spec["design_dir"]))
    path = scratch / "design.toml"
    write_text(path, toml_dumps(doc))
    return load_design(path)


def _base_names(text: str, spec: dict[str, Any], scratch: Path) -> str:
    """A message about the scratch design, told in the base design's names."""
    text = text.replace(str(scratch / "design.toml"), f"{spec['base_design']} (varied)")
    return text.replace(str(scratch), spec["design_dir"])


def _evaluate(design, system: str, gains: list[float] | None) -> tuple[list[dict], str | None]:
    kind = design.suspension.travel_kind
    if system == "passive":
        s = design.simulate("passive").summary(kind)
        row = dict.fromkeys(EVALUATE_COLUMNS) | {
            k: s[k] for k in ("tfe", "travel", "travel_rms", "travel_max", "end_stop_contacts")
        }
        row["status"] = "ok"
        return [{k: json_safe(v) for k, v in row.items()}], None
    ev = design.gain_evaluator(system)(*gains)
    row = {k: json_safe(v) for k, v in ev.to_json().items() if k in EVALUATE_COLUMNS}
    reason = None
    if ev.status == "unstable":
        reason = (
            f"unstable gains k1 {ev.k1:g} N/m, k2 {ev.k2:g} N s/m (loop abscissa "
            f"{ev.abscissa:.4g} 1/s, or the simulation diverged or did not ring down)"
        )
    return [dict.fromkeys(EVALUATE_COLUMNS) | row], reason


def _pareto(design, system: str) -> tuple[list[dict], str | None]:
    problem = design.pareto_problem(system, progress=lambda _line: None)
    passive = design.simulate("passive").summary(design.suspension.travel_kind)
    front = problem.trace(system, passive={k: passive[k] for k in ("tfe", "travel", "travel_rms")})
    rows = []
    for p in front.to_json()["points"]:
        row = {k: json_safe(v) for k, v in p.items() if k in PARETO_COLUMNS}
        for name in ("tfe_spread", "travel_spread"):
            spread = p.get(name) or []
            row[f"{name}_min"] = json_safe(min(spread)) if spread else None
            row[f"{name}_max"] = json_safe(max(spread)) if spread else None
        row["passive_tfe"] = json_safe(passive["tfe"])
        row["passive_travel"] = json_safe(passive["travel"])
        rows.append(dict.fromkeys(PARETO_COLUMNS) | row)
    reason = None
    if not any(r["status"] == "optimal" for r in rows):
        statuses = sorted({r["status"] for r in rows})
        reason = f"no point of the front is optimal (statuses {statuses})"
    return rows, reason


def _isolate_worker(workdir: str) -> None:
    """Once per worker process the sweep started: fd 1 to stderr, work in ``workdir``.

    Nothing a solver prints may reach a ``--json`` stdout, and CasADi's JIT writes its C
    sources to the working folder, where a killed worker would leave them behind (the
    sweep removes ``workdir`` when its workers have stopped).
    """
    global _ISOLATED
    if _ISOLATED == workdir:
        return
    sys.stdout.flush()
    os.dup2(2, 1)
    os.chdir(workdir)
    _ISOLATED = workdir


def run_job(spec: dict[str, Any], workdir: str | None = None) -> dict[str, Any]:
    """Run one job from its plain spec (:meth:`Job.spec`); never raises for a failed job.

    Parameters
    ----------
    spec
        The job's spec: key, resolved job, the base design's folder and file.
    workdir
        For a worker process the sweep started itself: a scratch folder to work in,
        its stdout sent to stderr, and what the job prints (solver warnings) captured
        for the job's log instead of the terminal (the spec's paths are absolute).
        ``None``: as is.

    Returns
    -------
    dict
        ``{"record": …, "timing": …, "log": …}``: the record (key, kind, system, status
        ``"ok"`` or ``"failed"``, reason, cause, rows, the resolved job), the timing
        (seconds, worker, start and end, UTC) and the captured output (``""``).
    """
    if workdir is None:
        return _run_job(spec) | {"log": ""}
    _isolate_worker(workdir)
    with _captured_output(Path(workdir)) as captured:
        payload = _run_job(spec, workdir)
    return payload | {"log": captured["text"]}


_LOG_LIMIT = 20_000  # characters of a job's captured output kept (the last ones)


@contextlib.contextmanager
def _captured_output(folder: Path) -> Iterator[dict[str, str]]:
    """File descriptors 1 and 2 into a file for the duration (C++ warnings included)."""
    sys.stdout.flush()
    sys.stderr.flush()
    path = folder / f"job-output-{os.getpid()}.txt"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    saved = os.dup(1), os.dup(2)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    box = {"text": ""}
    try:
        yield box
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
        with contextlib.suppress(OSError):
            box["text"] = path.read_text(errors="replace")[-_LOG_LIMIT:]
            path.unlink()


def _run_job(spec: dict[str, Any], workdir: str | None = None) -> dict[str, Any]:
    started = datetime.now(UTC).isoformat(timespec="milliseconds")
    t0 = time.perf_counter()
    resolved = spec["resolved"]
    rows: list[dict[str, Any]] = []
    reason = None
    # Inside a worker's folder, which the sweep removes even when it kills the worker.
    scratch = Path(tempfile.mkdtemp(prefix="workbench-job-", dir=workdir))
    try:
        design = _load_varied(spec, scratch)
        if resolved["kind"] == "evaluate":
            rows, reason = _evaluate(design, resolved["system"], resolved["gains"])
        else:
            rows, reason = _pareto(design, resolved["system"])
    except WorkbenchError as err:
        reason = f"{type(err).__name__}: {err}"
    except Exception as err:  # noqa: BLE001 - any failure of one job is that job's answer
        reason = f"{type(err).__name__}: {err}"
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    if reason is not None:
        reason = _base_names(reason, spec, scratch)
    record = {
        "key": spec["key"],
        "kind": resolved["kind"],
        "system": resolved["system"],
        "status": "ok" if reason is None else "failed",
        "reason": reason,
        "cause": None if reason is None else "job",
        "rows": rows,
        "job": resolved,
    }
    timing = {
        "seconds": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "started": started,
        "finished": datetime.now(UTC).isoformat(timespec="milliseconds"),
    }
    return {"record": record, "timing": timing}


def _executor_failure(spec: dict[str, Any], reason: str) -> dict[str, Any]:
    resolved = spec["resolved"]
    now = datetime.now(UTC).isoformat(timespec="milliseconds")
    return {
        "record": {
            "key": spec["key"],
            "kind": resolved["kind"],
            "system": resolved["system"],
            "status": "failed",
            "reason": reason,
            "cause": "executor",
            "rows": [],
            "job": resolved,
        },
        "timing": {"seconds": math.nan, "worker": "", "started": now, "finished": now},
    }


# -- executors: each yields (spec, payload, running) as jobs complete ------------------------
def _serial_results(specs: list[dict[str, Any]]) -> Iterator[tuple[dict, dict, int]]:
    for spec in specs:
        yield spec, run_job(spec), 0


def _local_worker(conn, workdir: str) -> None:
    """Body of a local worker process: jobs in over a pipe, results out, until ``None``."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what an interrupt ends
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            break
        if spec is None:
            break
        conn.send(run_job(spec, workdir))


class _LocalPool:
    """Spawned worker processes, each fed one job at a time over its own pipe.

    A worker that dies (killed, crashed) is seen by its process sentinel: it is
    replaced, and its job is given once more before it is recorded as failed.
    """

    def __init__(self, workers: int) -> None:
        import multiprocessing as mp

        self.ctx = mp.get_context("spawn")
        self.n = workers
        self.procs: list[Any] = []
        self.conns: list[Any] = []
        self.workdir = ""

    def _start(self, i: int | None = None) -> int:
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_local_worker, args=(child, self.workdir), daemon=True)
        with _single_threaded_children():
            proc.start()
        child.close()
        if i is None:
            self.procs.append(proc)
            self.conns.append(parent)
            return len(self.procs) - 1
        self.procs[i], self.conns[i] = proc, parent
        return i

    def results(self, specs: list[dict[str, Any]]) -> Iterator[tuple[dict, dict, int]]:
        from multiprocessing.connection import wait

        pending = deque(specs)
        attempts: dict[str, int] = {}
        busy: dict[int, dict[str, Any]] = {}
        clean = False
        self.workdir = _scratch()
        try:
            for _ in range(min(self.n, len(specs))):
                self._start()
            while pending or busy:
                for i in range(len(self.procs)):
                    if i not in busy and pending:
                        busy[i] = pending.popleft()
                        self.conns[i].send(busy[i])
                watch = [self.conns[i] for i in busy] + [self.procs[i].sentinel for i in busy]
                ready = set(wait(watch))
                for i in list(busy):
                    conn, proc = self.conns[i], self.procs[i]
                    payload = None
                    if conn in ready or conn.poll():
                        with contextlib.suppress(EOFError, OSError):
                            payload = conn.recv()
                    if payload is not None:
                        yield busy.pop(i), payload, len(busy)
                        continue
                    if proc.sentinel in ready or not proc.is_alive():
                        spec = busy.pop(i)
                        proc.join(timeout=1)
                        code = proc.exitcode
                        attempts[spec["key"]] = attempts.get(spec["key"], 0) + 1
                        log.warning(
                            "worker %s died (exit code %s) running %s",
                            proc.pid,
                            code,
                            spec["label"],
                        )
                        self._start(i)
                        if attempts[spec["key"]] < _LOCAL_ATTEMPTS:
                            pending.appendleft(spec)
                        else:
                            reason = (
                                f"the worker process running it died {attempts[spec['key']]} "
                                f"times (last exit code {code})"
                            )
                            yield spec, _executor_failure(spec, reason), len(busy)
            clean = True
        finally:
            self._stop(clean)

    def _stop(self, clean: bool) -> None:
        for conn, proc in zip(self.conns, self.procs, strict=True):
            if clean and proc.is_alive():
                with contextlib.suppress(OSError, BrokenPipeError):
                    conn.send(None)
            else:
                proc.terminate()
        for proc in self.procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
                proc.join()
        for conn in self.conns:
            conn.close()
        _remove_scratch(self.workdir)


def _scratch() -> str:
    """A scratch folder for the workers the sweep starts (removed when they stop)."""
    return tempfile.mkdtemp(prefix="workbench-sweep-")


def _remove_scratch(folder: str) -> None:
    if folder:
        shutil.rmtree(folder, ignore_errors=True)


@contextlib.contextmanager
def _single_threaded_children():
    """Start worker processes with one BLAS/OpenMP thread each: one job is one core."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in names}
    for k in names:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _dask_results(
    specs: list[dict[str, Any]], workers: int, scheduler: str | None
) -> Iterator[tuple[dict, dict, int]]:
    try:
        from distributed import Client, LocalCluster, as_completed
        from distributed.scheduler import KilledWorker
    except ImportError:
        raise InputError(
            "--executor dask needs dask[distributed] (pip install 'dask[distributed]')"
        ) from None
    cluster = None
    workdir = None if scheduler else _scratch()  # only for workers we start ourselves
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({err})") from None
    else:
        with _single_threaded_children():
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        client = Client(cluster)
    futures: dict[Any, dict[str, Any]] = {}
    try:
        for spec in specs:
            fut = client.submit(run_job, spec, workdir, key=f"workbench-job-{spec['key']}")
            futures[fut] = spec
        for fut in as_completed(list(futures)):
            spec = futures[fut]
            try:
                payload = fut.result()
            except KilledWorker as err:
                payload = _executor_failure(spec, f"the Dask workers running it died ({err})")
            except Exception as err:  # noqa: BLE001 - recorded, the sweep goes on
                payload = _executor_failure(spec, f"Dask: {type(err).__name__}: {err}")
            try:
                # tasks the scheduler has put on workers, at most one per worker thread
                threads = client.nthreads()
                running = sum(
                    min(len(keys), threads.get(w, 1)) for w, keys in client.processing().items()
                )
            except Exception:  # noqa: BLE001 - a progress count only
                running = -1
            yield spec, payload, running
    finally:
        with contextlib.suppress(Exception):
            client.cancel(list(futures), force=True)
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()
        _remove_scratch(workdir or "")


# -- the result store and the gathered table -----------------------------------------------
def _write_atomic(path: Path, obj: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write_text(tmp, json.dumps(obj, indent=1, allow_nan=False, default=str) + "\n")
    os.replace(tmp, path)


def _read_record(path: Path, key: str) -> dict[str, Any] | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return record if isinstance(record, dict) and record.get("key") == key else None


@dataclass(frozen=True)
class SweepResult:
    """What a sweep run did and gathered.

    Attributes
    ----------
    name
        The sweep's name.
    out
        Its output folder.
    kind
        ``"evaluate"`` or ``"pareto"``.
    jobs
        Number of jobs of the sweep.
    computed
        Keys of the jobs computed by this run.
    reused
        Keys of the jobs whose finished records were already there.
    failed
        ``(key, label, reason)`` of every failed job.
    executor
        ``"local"``, ``"dask"`` or ``"serial"``.
    workers
        Worker processes used (0 for ``serial``; for an existing Dask cluster, its own).
    seconds
        Wall time of the run, s.
    files
        What was written (``table_csv``, ``table_parquet``, ``timings``, ``failures``,
        ``figure``, ``summary``).
    table
        The tidy table: one row per point, with its job's parameters.
    timings
        One row per job: seconds, worker, start and end.
    """

    name: str
    out: Path
    kind: str
    jobs: int
    computed: tuple[str, ...]
    reused: tuple[str, ...]
    failed: tuple[tuple[str, str, str], ...]
    executor: str
    workers: int
    seconds: float
    files: dict[str, str]
    table: Any = field(repr=False)
    timings: Any = field(repr=False)

    @property
    def ok(self) -> bool:
        """Whether every job finished without failure."""
        return not self.failed

    def to_frame(self):
        """The tidy table (a copy): one row per point with its job's parameters."""
        return self.table.copy()

    def to_json(self) -> dict[str, Any]:
        """Plain summary (the CLI's ``--json`` object)."""
        return {
            "sweep": self.name,
            "out": str(self.out),
            "kind": self.kind,
            "jobs": self.jobs,
            "computed": len(self.computed),
            "reused": len(self.reused),
            "failed": [{"job": k, "label": lab, "reason": r} for k, lab, r in self.failed],
            "rows": int(len(self.table)),
            "executor": self.executor,
            "workers": self.workers,
            "seconds": self.seconds,
            "files": self.files,
        }


def _gather(jobs: list[Job], records: dict[str, dict[str, Any]], kind: str, axes: list[str]):
    import pandas as pd

    columns = ["job", "kind", *axes, "system"]
    point_cols = list(EVALUATE_COLUMNS if kind == "evaluate" else PARETO_COLUMNS)
    rows = []
    for job in jobs:
        rec = records.get(job.key)
        if rec is None:
            continue
        head = {"job": job.key, "kind": job.kind} | {k: job.params[k] for k in axes}
        head["system"] = job.system
        for r in rec.get("rows", []):
            rows.append(head | {c: r.get(c) for c in point_cols})
    table = pd.DataFrame.from_records(rows, columns=columns + point_cols)
    for col in point_cols:  # one dtype per column, whichever jobs filled it
        if col in ("point", "end_stop_contacts", "nlp_iterations"):
            table[col] = pd.to_numeric(table[col]).astype("Int64")
        elif col not in ("status", "input_unit", "dominated"):
            table[col] = pd.to_numeric(table[col]).astype("float64")
    return table


def _fronts_figure(sweep: Sweep, table, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = [a.key for a in sweep.axes]
    systems = list(sweep.systems)
    fig, panels = plt.subplots(
        1, len(systems), figsize=(5.2 * len(systems), 4.2), squeeze=False, sharey=True
    )
    for ax, system in zip(panels[0], systems, strict=True):
        sub = table[table["system"] == system]
        groups = sub.groupby(axes, sort=False, dropna=False) if axes else [((), sub)]
        for j, (values, g) in enumerate(groups):
            values = values if isinstance(values, tuple) else (values,)
            label = ", ".join(f"{k.split('.')[-1]} {v}" for k, v in zip(axes, values, strict=True))
            colour = f"C{j % 10}"
            if sweep.kind == "pareto":
                ok = g[g["status"] == "optimal"].sort_values("travel")
                ax.plot(ok["travel"] * 1e3, ok["tfe"], "o-", ms=4, color=colour, label=label)
                passive = g[["passive_travel", "passive_tfe"]].dropna().head(1)
                if len(passive):
                    ax.plot(
                        passive["passive_travel"] * 1e3,
                        passive["passive_tfe"],
                        "s",
                        ms=6,
                        mfc="none",
                        color=colour,
                    )
            else:
                ok = g[g["status"] != "unstable"]
                ax.plot(ok["travel"] * 1e3, ok["tfe"], "o", ms=5, color=colour, label=label)
        ax.set_title(f"{system}" + (" (squares: passive)" if sweep.kind == "pareto" else ""))
        ax.set_xlabel("travel, mm")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    panels[0][0].set_ylabel("TFE (Wd-weighted rms ratio)")
    fig.suptitle(f"{sweep.name}: {sweep.kind} by variation")
    fig.tight_layout()
    write_figure(fig, path, dpi=120)
    plt.close(fig)


# -- running a sweep -----------------------------------------------------------------------
def run_sweep(
    sweep: Sweep,
    out: str | Path | None = None,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: Callable[[str], None] | None = None,
    on_record: Callable[[dict[str, Any], dict[str, int]], None] | None = None,
) -> SweepResult:
    """Run the jobs of a sweep that are not finished yet, and gather every result.

    Parameters
    ----------
    sweep
        The sweep (:func:`load_sweep`).
    out
        Output folder (default ``results/<sweep name>/``); job records go to its
        ``jobs/`` folder.
    executor
        ``"local"`` (worker processes of this machine), ``"dask"`` (a Dask
        LocalCluster on 127.0.0.1, or the cluster at ``scheduler``) or ``"serial"``
        (this process).
    workers
        Worker processes for ``local`` and the LocalCluster (default: the machine's
        cores, at most one per job).
    scheduler
        ``tcp://HOST:PORT`` of a running Dask scheduler (with ``executor="dask"``).
    retry_failed
        Run jobs again whose records say they failed (failures of the executor itself
        are always retried).
    progress
        Callable for progress lines (stderr in the CLI): jobs done, running, failed.
    on_record
        Called with each new record and the counts (``done``, ``failed``, ``running``,
        ``todo``) right after the record is written.

    Returns
    -------
    SweepResult
        Counts, failures, the tidy table and the files written.

    Raises
    ------
    InputError
        For an unknown executor, a bad worker count, an unreachable scheduler or an
        output folder that cannot be written.
    """
    import pandas as pd

    from workbench.report import versions

    if executor not in EXECUTORS:
        raise InputError(f"executor {executor!r}; expected one of {list(EXECUTORS)}")
    if scheduler and executor != "dask":
        raise InputError(f"--scheduler {scheduler} needs the dask executor, not {executor!r}")
    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers}; expected at least 1")
    say = progress or (lambda _line: None)
    t_start = time.perf_counter()
    out = Path(out) if out is not None else Path("results") / sweep.name
    store = out / "jobs"
    try:
        store.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create the output folder {store}: {err.strerror}") from None
    jobs = sweep.jobs()
    by_key = {j.key: j for j in jobs}
    records: dict[str, dict[str, Any]] = {}
    todo: list[Job] = []
    kept_failed = 0
    for job in jobs:
        if job.key in records:  # two combinations resolving to the same job
            continue
        rec = _read_record(store / f"{job.key}.json", job.key)
        retry = rec is not None and rec["status"] == "failed"
        retry = retry and (retry_failed or rec.get("cause") == "executor")
        if rec is None or retry:
            todo.append(job)
        else:
            records[job.key] = rec
            kept_failed += rec["status"] == "failed"
    todo = list({j.key: j for j in todo}.values())
    reused = tuple(records)
    n_workers = 0
    if executor != "serial" and todo:
        n_workers = min(workers or os.cpu_count() or 1, len(todo))
    where = executor if not scheduler else f"dask at {scheduler}"
    say(
        f"sweep {sweep.name}: {len(jobs)} {sweep.kind} jobs, {len(reused)} already done"
        + (f" ({kept_failed} of them failed; --retry-failed reruns those)" if kept_failed else "")
        + (f", {len(todo)} to run on {where}" if todo else ", nothing to run")
        + (f" ({n_workers} workers)" if n_workers and not scheduler else "")
    )
    computed: list[str] = []
    failed_now = 0
    if todo:
        specs = [j.spec() for j in todo]
        if executor == "serial":
            stream = _serial_results(specs)
        elif executor == "local":
            stream = _LocalPool(n_workers).results(specs)
        else:
            stream = _dask_results(specs, n_workers, scheduler)
        try:
            with contextlib.closing(stream):
                for spec, payload, running in stream:
                    rec, timing = payload["record"], payload["timing"]
                    timing = timing | {"executor": executor}
                    log_path = store / f"{spec['key']}.log"
                    if payload.get("log"):
                        write_text(log_path, payload["log"])
                    else:
                        log_path.unlink(missing_ok=True)
                    _write_atomic(store / f"{spec['key']}.timing.json", timing)
                    _write_atomic(store / f"{spec['key']}.json", rec)
                    records[spec["key"]] = rec
                    computed.append(spec["key"])
                    failed_now += rec["status"] == "failed"
                    counts = {
                        "done": len(computed),
                        "failed": failed_now,
                        "running": running,
                        "todo": len(todo),
                    }
                    state = "ok" if rec["status"] == "ok" else f"FAILED: {rec['reason']}"
                    say(
                        f"  [{len(computed)}/{len(todo)} done, {max(running, 0)} running, "
                        f"{failed_now} failed] {spec['label']}: {state} "
                        f"({timing['seconds']:.1f} s"
                        + (f"; its output in {log_path}" if payload.get("log") else "")
                        + ")"
                    )
                    if on_record is not None:
                        on_record(rec, counts)
        except KeyboardInterrupt:
            say(
                f"sweep {sweep.name} interrupted: {len(computed)} of {len(todo)} jobs "
                f"finished and kept in {store}; rerun to compute the "
                f"{len(todo) - len(computed)} others"
            )
            raise
    # Gather: the table of every point, timings, failures, figure, summary.
    axes = [a.key for a in sweep.axes]
    table = _gather(jobs, records, sweep.kind, axes)
    timing_rows = []
    failures = []
    for job in jobs:
        rec = records.get(job.key)
        t = _read_record_plain(store / f"{job.key}.timing.json")
        base = {"job": job.key, **{k: job.params[k] for k in axes}, "system": job.system}
        timing_rows.append(
            base
            | {
                "status": rec["status"] if rec else "missing",
                "computed_now": job.key in computed,
                "seconds": t.get("seconds"),
                "worker": t.get("worker"),
                "executor": t.get("executor"),
                "started": t.get("started"),
                "finished": t.get("finished"),
            }
        )
        if rec and rec["status"] == "failed":
            failures.append(base | {"cause": rec.get("cause"), "reason": rec["reason"]})
    timings = pd.DataFrame(timing_rows)
    files = {
        "table_csv": str(out / "sweep.csv"),
        "table_parquet": str(out / "sweep.parquet"),
        "timings": str(out / "timings.csv"),
        "failures": str(out / "failures.csv"),
        "figure": str(out / "fronts.png"),
        "summary": str(out / "summary.json"),
        "jobs": str(store),
    }
    write_csv(table, files["table_csv"])
    try:
        import io

        buf = io.BytesIO()
        table.to_parquet(buf, index=False)
        write_bytes(Path(files["table_parquet"]), buf.getvalue())
    except ImportError:
        raise InputError("writing Parquet needs pyarrow (pip install pyarrow)") from None
    write_csv(timings, files["timings"])
    failed_frame = pd.DataFrame(failures, columns=["job", *axes, "system", "cause", "reason"])
    write_csv(failed_frame, files["failures"])
    _fronts_figure(sweep, table, Path(files["figure"]))
    failed = tuple(
        (j.key, j.label, records[j.key]["reason"])
        for j in jobs
        if j.key in records and records[j.key]["status"] == "failed"
    )
    result = SweepResult(
        name=sweep.name,
        out=out,
        kind=sweep.kind,
        jobs=len(by_key),
        computed=tuple(computed),
        reused=reused,
        failed=failed,
        executor=executor,
        workers=n_workers,
        seconds=time.perf_counter() - t_start,
        files=files,
        table=table,
        timings=timings,
    )
    summary = result.to_json() | {
        "file": str(sweep.path),
        "design": str(sweep.design),
        "description": sweep.description,
        "systems": list(sweep.systems),
        "set": sweep.settings,
        "vary": {a.key: list(a.labels) for a in sweep.axes},
        "gains": [list(g) for g in sweep.gains],
        "versions": versions() | _dask_versions(executor),
    }
    _write_atomic(Path(files["summary"]), summary)
    say(
        f"sweep {sweep.name}: {len(by_key) - len(failed)} of {len(by_key)} jobs ok, "
        f"{len(failed)} failed; {len(table)} rows in {files['table_csv']}"
    )
    return result


def _read_record_plain(path: Path) -> dict[str, Any]:
    try:
        obj = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    return obj if isinstance(obj, dict) else {}


def _dask_versions(executor: str) -> dict[str, str]:
    if executor != "dask":
        return {}
    from importlib import metadata

    return {"distributed": metadata.version("distributed")}


# -- command line --------------------------------------------------------------------------
def add_sweep_command(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``workbench sweep`` on the CLI's subparsers (``set_defaults(func=cmd_sweep)``).

    Parameters
    ----------
    subparsers
        The object ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``sweep`` subparser.
    """
    p = subparsers.add_parser(
        "sweep", help="run a design over variations (occupant mass, input, system, any key)"
    )
    p.add_argument("sweep", help="sweep file (TOML), e.g. designs/sweeps/occupants_AT1x.toml")
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        help="local: worker processes of this machine (default); dask: a Dask LocalCluster "
        "on 127.0.0.1 (or the cluster of --scheduler); serial: one job after another",
    )
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
    p.add_argument("--workers", type=int, help="worker processes (default: the machine's cores)")
    p.add_argument("--out", help="output folder (default: results/<sweep>/)")
    p.add_argument(
        "--retry-failed", action="store_true", help="run failed jobs again (default: keep them)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args: argparse.Namespace) -> int:
    """The ``sweep`` command: run the sweep, print the summary; 1 if any job failed.

    Parameters
    ----------
    args
        Parsed arguments of :func:`add_sweep_command`.

    Returns
    -------
    int
        0 when every job finished, 1 when some failed (recorded in ``failures.csv``).
    """
    from workbench.outputs import OutputLock

    sweep = load_sweep(args.sweep)
    executor = args.executor or ("dask" if args.scheduler else "local")
    out = Path(args.out) if args.out is not None else Path("results") / sweep.name
    with OutputLock(out):  # one sweep per folder; its workers write under this lock
        result = run_sweep(
            sweep,
            out=out,
            executor=executor,
            workers=args.workers,
            scheduler=args.scheduler,
            retry_failed=args.retry_failed,
            progress=log.info,
        )
    if args.json:
        sys.stdout.write(json_text(result.to_json()) + "\n")
    else:
        print(
            f"{result.name}: {result.jobs} {result.kind} jobs, {len(result.computed)} computed, "
            f"{len(result.reused)} already done, {len(result.failed)} failed"
        )
        for _key, label, reason in result.failed:
            print(f"  failed: {label}: {reason}")
        print(
            f"table: {result.files['table_csv']} (and .parquet), figure: {result.files['figure']}"
        )
    if result.failed:
        log.error(
            "%d of %d jobs failed (see %s)",
            len(result.failed),
            result.jobs,
            result.files["failures"],
        )
        return 1
    return 0
