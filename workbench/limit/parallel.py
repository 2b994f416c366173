"""Independent limit QPs solved one after another or by worker processes.

A limit front's points, and a segmented bound's segments (:mod:`workbench.limit.segments`),
are independent convex problems: each is posed in full (plain NumPy data) and solved where
it is sent, so the answers do not depend on the number of workers. Workers are spawned
processes (``multiprocessing`` spawn: no state shared with the parent's solvers).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from typing import Any

from workbench.errors import InputError, SolverError
from workbench.limit.result import LimitPoint

__all__ = ["solve_tasks", "default_workers"]

#: Called after each solve with (number done, number of tasks, the answer).
Done = Callable[[int, int, LimitPoint], None]


def default_workers() -> int:
    """Worker processes by default: ``WORKBENCH_WORKERS`` if set, else the cores this
    process may run on."""
    env = os.environ.get("WORKBENCH_WORKERS", "")
    if env.isdigit() and int(env) > 0:
        return int(env)
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _solve(problem: Any, epsilon: float, solver: str) -> LimitPoint:
    """One task, in a worker: the problem's own :meth:`solve`."""
    return problem.solve(epsilon, solver)


def solve_tasks(
    tasks: list[tuple[Any, float]],
    solver: str = "cvxpy",
    workers: int = 1,
    done: Done | None = None,
) -> list[LimitPoint]:
    """The answers to ``tasks`` (problem, ε in m), in their order.

    Parameters
    ----------
    tasks
        Pairs of a problem with :meth:`solve` (e.g. a
        :class:`workbench.limit.problem.LinearLimit`) and its travel limit ε, m.
    solver
        The route every task is solved by.
    workers
        Worker processes (1: in this process; never more than the tasks).
    done
        Called after each answer, in the tasks' order.
    """
    if int(workers) < 1:
        raise InputError(f"--workers {workers}: expected at least 1")
    n = len(tasks)
    if int(workers) == 1 or n <= 1:
        out = []
        for k, (problem, eps) in enumerate(tasks, start=1):
            out.append(problem.solve(eps, solver))
            if done is not None:
                done(k, n, out[-1])
        return out
    answers: list[LimitPoint | None] = [None] * n
    ctx = get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(int(workers), n), mp_context=ctx) as pool:
        futures = [pool.submit(_solve, p, e, solver) for p, e in tasks]
        for k, fut in enumerate(futures):
            try:
                answers[k] = fut.result()
            except BrokenProcessPool as err:  # a worker died (killed, out of memory)
                raise SolverError(f"a limit worker died ({err}); try --workers 1") from None
            if done is not None:
                done(k + 1, n, answers[k])
    return [a for a in answers if a is not None]
