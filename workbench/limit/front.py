"""The limit front: the bound traced over the travel limit ε on a window.

The ε range: from the least travel the element's force range holds on the window (an
LP, :func:`workbench.limit.qp.least_travel`, with the widest box over the free stroke)
up to the travel of the optimum with ε at the free stroke (``[suspension]
travel_limit``, which also caps it), evenly spaced; point No. 1 is the least travel,
No. N the largest (as on the controller fronts). A point whose ε the force range cannot
hold is reported ``infeasible``; a solver failure ``failed``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.errors import InputError
from workbench.limit.result import LimitPoint

__all__ = ["LimitFront", "trace_limit_front", "epsilon_range", "LEAST_MARGIN"]

#: The first ε lies this fraction above the least travel (the LP's optimum is a point).
LEAST_MARGIN = 1e-6
Progress = Callable[[str], None]


@dataclass
class LimitFront:
    """The bound of one system over ε.

    Attributes
    ----------
    system
        The system's name.
    window_s
        Window length, s.
    points
        The points, least ε first.
    seconds
        Wall time, s.
    info
        How the problem was posed (relaxation, force box, solver).
    """

    system: str
    window_s: float
    points: list[LimitPoint]
    seconds: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The object of ``workbench limit --json``: ε and travel in m."""
        return {
            "system": self.system,
            "window_s": float(self.window_s),
            "points": [p.to_json(self._number(i)) for i, p in enumerate(self.points)],
        }

    def _number(self, index: int) -> int:
        """The number of point ``index`` on its own kind's front (1: least ε)."""
        kind = self.points[index].kind
        return sum(p.kind == kind for p in self.points[: index + 1])


def epsilon_range(study: Any, points: int, solver: str = "cvxpy") -> tuple[np.ndarray, dict]:
    """The ε of a front (m): least travel to the loosest optimum's travel, evenly spaced.

    Parameters
    ----------
    study
        A :class:`workbench.limit.study.StudyLimit`.
    points
        Number of points (≥ 2).
    solver
        The route that solves the loosest point.

    Returns
    -------
    tuple
        (ε values in m, a dict with ``least`` and ``loosest`` in m and ``loose_point``,
        the optimum at the free stroke).
    """
    if int(points) < 2:
        raise InputError(f"--points {points}: a front needs at least 2 points")
    top = study.free_stroke
    if top is None:  # no end stops: 1.5 max |q_s| on the window (the seat held still)
        top = float(np.abs(study.window.qs).max()) * 1.5
    widest = study.problem(top)
    least, status = widest.least_travel()
    if not np.isfinite(least):
        raise InputError(f"limit {study.system}: the least-travel LP was not solved ({status})")
    loose = study.solve(top, solver)
    highest = top if loose.travel is None else min(top, loose.travel)
    lowest = least * (1 + LEAST_MARGIN)
    if highest <= lowest:
        highest = lowest * 1.01
    info = {"least": least, "loosest": highest, "loose_point": loose}
    return np.linspace(lowest, highest, int(points)), info


def trace_limit_front(
    study: Any,
    points: int = 10,
    solver: str = "cvxpy",
    progress: Progress | None = None,
    kinds: tuple[str, ...] = ("bound",),
) -> LimitFront:
    """The bound (and the estimate) of ``study``'s system at ``points`` values of ε.

    The estimate's points are at the bound's ε (:func:`epsilon_range`), after them.

    Parameters
    ----------
    study
        A :class:`workbench.limit.study.StudyLimit`.
    points
        Number of points.
    solver
        ``cvxpy``, ``collocation`` or ``multiple_shooting``.
    progress
        Called with a line per point (e.g. the CLI's log on stderr).
    kinds
        ``("bound",)`` (default), ``("estimate",)`` or both.
    """
    t0 = time.perf_counter()
    eps, info = epsilon_range(study, points, solver)
    loose = info.pop("loose_point")
    out = _bounds(study, eps, loose, solver, progress) if "bound" in kinds else []
    if "estimate" in kinds:
        out += _estimates(study, eps, progress)
    info |= {"relaxation": study.relaxation, "solver": solver, "kinds": list(kinds)}
    return LimitFront(study.system, study.window.length, out, time.perf_counter() - t0, info)


def _bounds(
    study: Any, eps: np.ndarray, loose: LimitPoint, solver: str, progress: Progress | None
) -> list[LimitPoint]:
    """The bound at each ε (m): every QP sent at once (:meth:`StudyLimit.solve_many`)."""
    reuse = loose.status == "optimal" and loose.travel == eps[-1]
    todo = [float(e) for e in (eps[:-1] if reuse else eps)]

    def done(k: int, n: int, pt: LimitPoint) -> None:
        if progress is not None:
            tfe = "-" if pt.tfe is None else f"{pt.tfe:.4f}"
            progress(
                f"{study.system} QP {k}/{n}: epsilon {pt.epsilon * 1e3:.3f} mm, TFE {tfe}, "
                f"{pt.status} ({pt.seconds:.1f} s)"
            )

    out = study.solve_many(todo, solver, done)
    if reuse:  # the loosest optimum keeps its travel: it is the optimum at ε = that travel
        out.append(
            LimitPoint(
                float(eps[-1]),
                loose.tfe,
                loose.travel,
                "optimal",
                loose.kind,
                loose.solver,
                loose.seconds,
                loose.commands,
                loose.message,
            )
        )
    if progress is not None:
        for k, (e, pt) in enumerate(zip(eps, out, strict=True), start=1):
            tfe = "-" if pt.tfe is None else f"{pt.tfe:.4f}"
            progress(
                f"{study.system} {k}/{len(eps)}: epsilon {e * 1e3:.3f} mm, TFE {tfe}, {pt.status}"
            )
    return out


def _estimates(study: Any, eps: np.ndarray, progress: Progress | None) -> list[LimitPoint]:
    """The estimate at each ε (m) (:meth:`workbench.limit.study.StudyLimit.estimate`)."""
    out = []
    for k, e in enumerate(eps, start=1):
        pt = study.solve(float(e), kind="estimate")
        out.append(pt)
        if progress is not None:
            tfe = "-" if pt.tfe is None else f"{pt.tfe:.4f}"
            progress(
                f"{study.system} estimate {k}/{len(eps)}: epsilon {e * 1e3:.3f} mm, TFE {tfe}, "
                f"{pt.status} ({pt.seconds:.1f} s; {pt.message})"
            )
    return out
