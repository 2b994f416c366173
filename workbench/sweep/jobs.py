"""One job of a sweep, inside a worker: the varied design, its evaluation or front."""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import socket
import sys
import tempfile
import time
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from workbench.errors import InputError, WorkbenchError
from workbench.jsonsafe import json_safe
from workbench.outputs import write_text
from workbench.studies import load_design
from workbench.sweep.sweepfile import EVALUATE_COLUMNS, PARETO_COLUMNS
from workbench.tomlfile import toml_dumps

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


def load_varied(spec: dict[str, Any], scratch: Path):
    """The varied design of a job, validated by :func:`workbench.studies.load_design`.

    The document is written to ``scratch/design.toml`` with the files it names (those
    whose digests are part of the job) made absolute against the base design's folder;
    a path that names no file stays relative and is reported as the base design would
    report it (see :func:`_base_names`).

    Parameters
    ----------
    spec
        The job's plain spec (:meth:`Job.spec`).
    scratch
        Folder the varied design file is written to.

    Returns
    -------
    workbench.studies.Design
        The varied design.
    """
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
    structure = design.system(system).controller
    if not structure.is_default:  # a varied [<system>.controller]: the pairs do not fit
        raise InputError(
            f"the sweep's gains are pairs (k1, k2) of eq. 4.14; the varied design's {system} "
            f"controller has {list(structure.parameter_names)}: sweep it with job = 'pareto'"
        )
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
        # another controller structure's parameters as columns of their own (k1, k2 null)
        extra = {n: json_safe(v) for n, v in (p.get("parameters") or {}).items() if n not in row}
        rows.append(dict.fromkeys(PARETO_COLUMNS) | row | extra)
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
    with captured_output(Path(workdir)) as captured:
        payload = _run_job(spec, workdir)
    return payload | {"log": captured["text"]}


_LOG_LIMIT = 20_000  # characters of a job's captured output kept (the last ones)


@contextlib.contextmanager
def captured_output(folder: Path) -> Iterator[dict[str, str]]:
    """File descriptors 1 and 2 into a file for the duration (C++ warnings included).

    Parameters
    ----------
    folder
        Folder of the temporary capture file (removed at the end).

    Yields
    ------
    dict
        ``{"text": …}``: the captured output (its last characters), filled at the end.
    """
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
        design = load_varied(spec, scratch)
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
