"""Running a sweep: the jobs not finished yet, then every result gathered."""

from __future__ import annotations

import contextlib
import io
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.errors import InputError
from workbench.outputs import versions, write_bytes, write_csv, write_text
from workbench.sweep.executors import _dask_results, _LocalPool, _serial_results
from workbench.sweep.results import (
    SweepResult,
    _dask_versions,
    _fronts_figure,
    _gather,
    _read_record,
    _read_record_plain,
    _write_atomic,
)
from workbench.sweep.sweepfile import EXECUTORS, Job, Sweep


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
    _check_options(executor, workers, scheduler)
    say = progress or (lambda _line: None)
    t_start = time.perf_counter()
    out = Path(out) if out is not None else Path("results") / sweep.name
    store = _job_store(out)
    jobs = sweep.jobs()
    records, todo, kept_failed = _stored_records(jobs, store, retry_failed)
    reused = tuple(records)
    n_workers = 0
    if executor != "serial" and todo:
        n_workers = min(workers or os.cpu_count() or 1, len(todo))
    plan = (len(jobs), len(reused), kept_failed, len(todo))
    say(_plan_line(sweep, plan, executor, n_workers, scheduler))
    computed: list[str] = []
    if todo:
        stream = _results_stream([j.spec() for j in todo], executor, n_workers, scheduler)
        try:
            _store_results(stream, executor, store, records, computed, len(todo), say, on_record)
        except KeyboardInterrupt:
            say(_interrupted_line(sweep, len(computed), len(todo), store))
            raise
    result = _gathered(sweep, jobs, records, computed, reused, executor, n_workers, out)
    result = replace(result, seconds=time.perf_counter() - t_start)
    _write_summary(sweep, result, executor)
    n_ok = result.jobs - len(result.failed)
    say(
        f"sweep {sweep.name}: {n_ok} of {result.jobs} jobs ok, {len(result.failed)} failed; "
        f"{len(result.table)} rows in {result.files['table_csv']}"
    )
    return result


def _check_options(executor: str, workers: int | None, scheduler: str | None) -> None:
    """Refuse an unknown executor, a scheduler without Dask, fewer than one worker."""
    if executor not in EXECUTORS:
        raise InputError(f"executor {executor!r}; expected one of {list(EXECUTORS)}")
    if scheduler and executor != "dask":
        raise InputError(f"--scheduler {scheduler} needs the dask executor, not {executor!r}")
    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers}; expected at least 1")


def _job_store(out: Path) -> Path:
    """The folder of the job records, ``<out>/jobs``, created."""
    store = out / "jobs"
    try:
        store.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create the output folder {store}: {err.strerror}") from None
    return store


def _plan_line(
    sweep: Sweep,
    plan: tuple[int, int, int, int],
    executor: str,
    n_workers: int,
    scheduler: str | None,
) -> str:
    """The progress line that says what the run will do.

    ``plan`` is (jobs, already done, failed among those, to run).
    """
    n_jobs, n_reused, kept_failed, n_todo = plan
    where = executor if not scheduler else f"dask at {scheduler}"
    return (
        f"sweep {sweep.name}: {n_jobs} {sweep.kind} jobs, {n_reused} already done"
        + (f" ({kept_failed} of them failed; --retry-failed reruns those)" if kept_failed else "")
        + (f", {n_todo} to run on {where}" if n_todo else ", nothing to run")
        + (f" ({n_workers} workers)" if n_workers and not scheduler else "")
    )


def _interrupted_line(sweep: Sweep, n_done: int, n_todo: int, store: Path) -> str:
    """The progress line of an interrupted run: what is kept, what a rerun computes."""
    return (
        f"sweep {sweep.name} interrupted: {n_done} of {n_todo} jobs "
        f"finished and kept in {store}; rerun to compute the "
        f"{n_todo - n_done} others"
    )


def _gathered(
    sweep: Sweep,
    jobs: list[Job],
    records: dict[str, dict[str, Any]],
    computed: list[str],
    reused: tuple[str, ...],
    executor: str,
    n_workers: int,
    out: Path,
) -> SweepResult:
    """Gather: the table of every point, timings, failures and figure (``seconds`` 0)."""
    axes = [a.key for a in sweep.axes]
    table = _gather(jobs, records, sweep.kind, axes)
    files, timings = _write_tables(sweep, jobs, records, computed, table, out)
    failed = tuple(
        (j.key, j.label, records[j.key]["reason"])
        for j in jobs
        if j.key in records and records[j.key]["status"] == "failed"
    )
    return SweepResult(
        name=sweep.name,
        out=out,
        kind=sweep.kind,
        jobs=len({j.key for j in jobs}),
        computed=tuple(computed),
        reused=reused,
        failed=failed,
        executor=executor,
        workers=n_workers,
        seconds=0.0,
        files=files,
        table=table,
        timings=timings,
    )


def _write_summary(sweep: Sweep, result: SweepResult, executor: str) -> None:
    """``summary.json``: the result's summary, the sweep file's settings, the versions."""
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
    _write_atomic(Path(result.files["summary"]), summary)


def _stored_records(
    jobs: list[Job], store: Path, retry_failed: bool
) -> tuple[dict[str, dict[str, Any]], list[Job], int]:
    """The finished records in ``store``, the jobs still to run, and the failed ones kept."""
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
    return records, todo, kept_failed


def _results_stream(
    specs: list[dict[str, Any]], executor: str, n_workers: int, scheduler: str | None
) -> Iterator[tuple[dict, dict, int]]:
    """The executor's stream of (spec, payload, running) as jobs complete."""
    if executor == "serial":
        return _serial_results(specs)
    if executor == "local":
        return _LocalPool(n_workers).results(specs)
    return _dask_results(specs, n_workers, scheduler)


def _store_results(
    stream: Iterator[tuple[dict, dict, int]],
    executor: str,
    store: Path,
    records: dict[str, dict[str, Any]],
    computed: list[str],
    n_todo: int,
    say: Callable[[str], None],
    on_record: Callable[[dict[str, Any], dict[str, int]], None] | None,
) -> None:
    """Write each record (and its timing and log) the moment its job completes."""
    failed_now = 0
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
                "todo": n_todo,
            }
            state = "ok" if rec["status"] == "ok" else f"FAILED: {rec['reason']}"
            say(
                f"  [{len(computed)}/{n_todo} done, {max(running, 0)} running, "
                f"{failed_now} failed] {spec['label']}: {state} "
                f"({timing['seconds']:.1f} s"
                + (f"; its output in {log_path}" if payload.get("log") else "")
                + ")"
            )
            if on_record is not None:
                on_record(rec, counts)


def _write_tables(
    sweep: Sweep,
    jobs: list[Job],
    records: dict[str, dict[str, Any]],
    computed: list[str],
    table: pd.DataFrame,
    out: Path,
) -> tuple[dict[str, str], pd.DataFrame]:
    """Write the table (CSV, Parquet), timings, failures and figure; the files and timings."""
    store = out / "jobs"
    axes = [a.key for a in sweep.axes]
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
        buf = io.BytesIO()
        table.to_parquet(buf, index=False)
        write_bytes(Path(files["table_parquet"]), buf.getvalue())
    except ImportError:
        raise InputError("writing Parquet needs pyarrow (pip install pyarrow)") from None
    write_csv(timings, files["timings"])
    failed_frame = pd.DataFrame(failures, columns=["job", *axes, "system", "cause", "reason"])
    write_csv(failed_frame, files["failures"])
    _fronts_figure(sweep, table, Path(files["figure"]))
    return files, timings
