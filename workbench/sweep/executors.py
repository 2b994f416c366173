"""Executors of a sweep: each yields (spec, payload, running) as jobs complete."""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import shutil
import signal
import tempfile
from collections import deque
from collections.abc import Iterator
from multiprocessing.connection import wait
from typing import Any

from workbench.errors import InputError
from workbench.sweep.jobs import _executor_failure, run_job

log = logging.getLogger("workbench")
_LOCAL_ATTEMPTS = 2  # a job whose local worker dies is given once more


def _serial_results(specs: list[dict[str, Any]]) -> Iterator[tuple[dict, dict, int]]:
    for spec in specs:
        yield spec, run_job(spec), 0


def _local_worker(conn, workdir: str) -> None:
    """Body of a local worker process: jobs in over a pipe, results out, until ``None``."""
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
    try:  # lazy: a heavy third-party library, needed by the dask executor only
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
