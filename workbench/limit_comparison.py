"""Each controller front beside the limit of performance on the limit's window.

For every system of a comparison that has a control element, :func:`limit_comparison`
traces its limit front on the first ``window`` seconds of the record
(:func:`workbench.limit.trace_limit_front`, kind ``bound``; the ``estimate``, minutes a
point, is left to ``workbench limit --kind estimate``) and checks every optimal point of the
system's controller front against it: the controller simulated on the design's record in
its own loop, cut to the window (:meth:`workbench.closed_loop.Simulation.head`: the same
rest state, the same warm-up excluded, the loop's causal weighting from its zero state),
gives its TFE and travel on the window; the limit is solved at exactly that travel
(ε = the point's window travel), so the ratio controller / bound is exact, not
interpolated. A bound is valid for the point when the point's command sequence is a
feasible point of the limit's problem: its travel on the window, warm-up included, within
the free stroke (the limit keeps the end-stop buffers disengaged), on the design's own seat
(docs/science.md §12). Every number is labelled with its kind.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd

from workbench.design_space import DESIGN_UNITS
from workbench.errors import InputError
from workbench.limit import StudyLimit, trace_limit_front
from workbench.outputs import save_figure, write_csv, write_json

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = [
    "LIMIT_SYSTEMS",
    "LimitSettings",
    "PointCheck",
    "SystemLimit",
    "controller_on_window",
    "check_front",
    "limit_comparison",
    "limit_table",
    "limit_markdown",
    "write_limit",
]

#: The systems with a control element, in the comparison's order.
LIMIT_SYSTEMS = ("semi-active", "active", "ideal")
#: Relative slack of the check ``controller TFE ≥ bound`` (the QP's tolerance).
BOUND_SLACK = 1e-6
Progress = Callable[[str], None]


@dataclass(frozen=True)
class LimitSettings:
    """What ``compare --limit`` traces.

    Attributes
    ----------
    window
        Window: the first ``window`` seconds of the record, s.
    points
        Points of each limit front.
    solver
        The route of the limit (``cvxpy``, ``collocation``, ``multiple_shooting``).
    kind
        ``bound``, or ``both``: also the estimate on the element's own model where the
        element is not affine (:class:`workbench.limit.ElementEstimate`; minutes a point).
    starts
        Starts of each estimate point.
    """

    window: float = 20.0
    points: int = 10
    solver: str = "cvxpy"
    kind: str = "bound"
    starts: int = 2

    def check(self, record_s: float) -> None:
        """Refuse settings the record cannot carry, before anything is traced.

        Parameters
        ----------
        record_s
            The record's length, s.
        """
        if not (math.isfinite(self.window) and self.window > 0):
            raise InputError(f"--limit-window {self.window!r} s: expected a positive length")
        if self.window > record_s + 1e-9:
            raise InputError(
                f"--limit-window {self.window:g} s is longer than the record ({record_s:g} s)"
            )
        if int(self.points) < 2:
            raise InputError(f"--limit-points {self.points}: a limit front needs at least 2")


@dataclass(frozen=True)
class PointCheck:
    """One controller front point against one limit on the limit's window.

    Attributes
    ----------
    system
        The system.
    point
        The point's number on the controller front.
    kind
        ``bound`` or ``estimate``.
    tfe_controller
        The controller's TFE on the window (–).
    travel
        The controller's max |q1 − qs| on the window after the warm-up, m: the ε the
        limit is solved at.
    tfe_limit
        The limit's TFE at that travel (–), ``None`` unless ``status`` is ``optimal``.
    status
        The limit's status at that ε (``optimal``, ``infeasible``, ``failed``), or
        ``not comparable`` (the point's seat is not the design's, or its travel, warm-up
        included, leaves the free stroke).
    note
        Why a point is not comparable, else empty.
    """

    system: str
    point: int
    kind: str
    tfe_controller: float
    travel: float
    tfe_limit: float | None
    status: str
    note: str = ""

    @property
    def ratio(self) -> float | None:
        """Controller TFE / limit TFE (–); ``None`` without a limit."""
        if self.tfe_limit is None or self.tfe_limit <= 0:
            return None
        return self.tfe_controller / self.tfe_limit

    @property
    def above(self) -> bool | None:
        """The controller at or above the limit (within :data:`BOUND_SLACK`)."""
        if self.tfe_limit is None:
            return None
        return self.tfe_controller >= self.tfe_limit * (1 - BOUND_SLACK)

    def to_json(self) -> dict[str, Any]:
        """Plain dict: travel in m, TFE and ratio dimensionless."""
        return {
            "system": self.system,
            "point": int(self.point),
            "kind": self.kind,
            "travel_window": float(self.travel),
            "tfe_controller_window": float(self.tfe_controller),
            "tfe_limit": self.tfe_limit,
            "ratio": self.ratio,
            "status": self.status,
            "note": self.note,
        }


@dataclass
class SystemLimit:
    """A system's limit fronts and its controller's points against them.

    Attributes
    ----------
    system
        The system.
    window_s
        The window, s.
    fronts
        The limit fronts by kind (:class:`workbench.limit.LimitFront`).
    checks
        The controller's points against each limit.
    controller
        The controller front on the window: ``[(point, travel m, TFE)]``.
    """

    system: str
    window_s: float
    fronts: dict[str, Any] = field(default_factory=dict)
    checks: list[PointCheck] = field(default_factory=list)
    controller: list[tuple[int, float, float]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The ``limit`` entry of the comparison's JSON for this system."""
        return {
            "system": self.system,
            "window_s": float(self.window_s),
            "fronts": {k: f.to_json() for k, f in self.fronts.items()},
            "points": [c.to_json() for c in self.checks],
        }


def _ratio(r: float) -> str:
    """A ratio for the text: 3 decimals, or 3 digits when the limit is near 0."""
    return f"{r:.3f}" if r < 1e3 else f"{r:.3g}"


def _point_inputs(design: Any, system: str, p: Any) -> tuple[dict | None, tuple[float, ...]]:
    """The point's own seat (or ``None``) and its controller's parameters."""
    seat = {n: v for n, v in p.parameters.items() if n in DESIGN_UNITS} or None
    structure = design.system(system).controller
    if structure.is_default:
        return seat, (p.k1, p.k2)
    missing = [n for n in structure.parameter_names if n not in p.parameters]
    if missing:
        raise InputError(
            f"the stored {system} front has no {missing}: it was traced with another "
            f"controller than the design's {list(structure.parameter_names)}; re-trace it"
        )
    return seat, tuple(float(p.parameters[n]) for n in structure.parameter_names)


def controller_on_window(design: Any, system: str, p: Any, n: int) -> dict[str, Any]:
    """A controller front point simulated in its loop, cut to the first ``n`` samples.

    Parameters
    ----------
    design
        The study (:class:`workbench.studies.Design`).
    system
        The system of the front.
    p
        The front point (:class:`workbench.pareto.FrontPoint`).
    n
        Samples of the window.

    Returns
    -------
    dict
        ``tfe`` (–), ``travel`` (max |q1 − qs| after the warm-up, m), ``travel_all``
        (warm-up included, m), ``aw_base`` (m/s²) and ``seat`` (the point's own seat
        parameters, or ``None``).
    """
    seat, k = _point_inputs(design, system, p)
    sim = design.gain_evaluator(system, seat).simulate(*k).head(n)
    i0 = int(round(sim.transient * sim.fs))
    return {
        "tfe": sim.tfe,
        "travel": float(np.abs(sim.deflection[i0:]).max()),
        "travel_all": float(np.abs(sim.deflection).max()),
        "aw_base": float(np.sqrt(np.mean(sim.weighted_base[i0:] ** 2))),
        "seat": seat,
    }


def check_front(
    design: Any,
    study: Any,
    front: Any,
    solver: str = "cvxpy",
    progress: Progress | None = None,
) -> tuple[list[PointCheck], list[tuple[int, float, float]]]:
    """Every optimal point of a controller front against ``study``'s limit at its travel.

    Parameters
    ----------
    design
        The study.
    study
        The limit's problem (:class:`workbench.limit.StudyLimit` or an estimate's).
    front
        The controller front (:class:`workbench.pareto.Front`).
    solver
        The limit's route.
    progress
        Called with a line per point.

    Returns
    -------
    tuple
        The checks, and the controller front on the window ``[(point, travel m, TFE)]``.
    """
    window, kind, system = study.window, study.kind, front.system
    free = study.free_stroke
    checks, curve = [], []
    for p in (q for q in front.points if q.status == "optimal"):
        c = controller_on_window(design, system, p, window.n)
        curve.append((p.point, c["travel"], c["tfe"]))
        note = ""
        if c["seat"]:
            note = f"its seat {sorted(c['seat'])} is not the design's: the limit is the design's"
        elif free is not None and c["travel_all"] > free:
            note = (
                f"its travel {c['travel_all'] * 1e3:.2f} mm on the window leaves the free "
                f"stroke {free * 1e3:.1f} mm (the limit keeps the buffers disengaged)"
            )
        if note:
            checks.append(
                PointCheck(
                    system, p.point, kind, c["tfe"], c["travel"], None, "not comparable", note
                )
            )
        else:
            lim = study.solve(c["travel"], solver)
            checks.append(
                PointCheck(system, p.point, kind, c["tfe"], c["travel"], lim.tfe, lim.status)
            )
        if progress is not None:
            r = checks[-1].ratio
            progress(
                f"{system} No. {p.point} on the {window.length:g} s window: travel "
                f"{c['travel'] * 1e3:.2f} mm, TFE {c['tfe']:.4f}, {kind} "
                + ("-" if r is None else f"{checks[-1].tfe_limit:.4g}, ratio {_ratio(r)}")
                + f" ({checks[-1].status})"
            )
    return checks, curve


def limit_comparison(
    design: Any,
    fronts: dict[str, Any],
    settings: LimitSettings,
    progress: Progress | None = None,
) -> dict[str, SystemLimit]:
    """The limit fronts of every system with an element and its front's points against them.

    Parameters
    ----------
    design
        The study.
    fronts
        The controller fronts by system (:class:`workbench.pareto.Front`); the passive
        seat's front, having no element, is skipped.
    settings
        Window (s), points and route.
    progress
        Called with a line per limit point and per checked point (the CLI's stderr).
    """
    out: dict[str, SystemLimit] = {}
    for system in (s for s in LIMIT_SYSTEMS if s in fronts):
        study = StudyLimit(design, system, settings.window, starts=settings.starts)
        estimating = settings.kind == "both" and not study.exact
        kinds = ("bound", "estimate") if estimating else ("bound",)
        res = SystemLimit(system, study.window.length)
        if progress is not None:
            progress(
                f"limit front ({', '.join(kinds)}) of {system}, first {res.window_s:g} s, "
                f"{settings.points} points"
            )
        both = trace_limit_front(study, settings.points, settings.solver, progress, kinds)
        for kind in kinds:
            res.fronts[kind] = replace(both, points=[p for p in both.points if p.kind == kind])
        # the estimate has its own route (multiple shooting of the element's model)
        problems = [(study, settings.solver)]
        if estimating:
            problems.append((study.estimate(), "cvxpy"))
        for problem, route in problems:
            checks, res.controller = check_front(design, problem, fronts[system], route, progress)
            res.checks.extend(checks)
        out[system] = res
    return out


def limit_table(results: dict[str, SystemLimit]) -> pd.DataFrame:
    """One row per controller point and limit kind (travel in mm).

    Parameters
    ----------
    results
        :func:`limit_comparison`'s answer.
    """
    rows = []
    for res in results.values():
        for c in res.checks:
            rows.append(
                {
                    "system": c.system,
                    "point": c.point,
                    "kind": c.kind,
                    "travel_window_mm": c.travel * 1e3,
                    "tfe_controller_window": c.tfe_controller,
                    "tfe_limit": c.tfe_limit,
                    "ratio": c.ratio,
                    "status": c.status,
                }
            )
    return pd.DataFrame(rows)


def limit_markdown(results: dict[str, SystemLimit]) -> str:
    """The report's section: per system and point the controller, the limit and the ratio.

    Parameters
    ----------
    results
        :func:`limit_comparison`'s answer.
    """
    if not results:
        return ""
    window = next(iter(results.values())).window_s
    lines = [
        "## The limit of performance",
        "",
        f"On the first {window:g} s of the record (the same rest state and warm-up for the "
        "controller and the limit; docs/science.md §12), each controller front point "
        "simulated in its loop against the limit solved at exactly its travel on the window. "
        "A **bound** no causal controller beats on this window; an **estimate** is a local "
        "optimum of the element's own model, not a bound. Ratio = controller / limit.",
        "",
        "| system | No. | travel on the window, mm | controller TFE | limit | limit TFE | ratio |",
        "|---|---|---|---|---|---|---|",
    ]
    for res in results.values():
        for c in res.checks:
            lim = "–" if c.tfe_limit is None else f"{c.tfe_limit:.4g}"
            ratio = c.status if c.ratio is None else _ratio(c.ratio)
            lines.append(
                f"| {c.system} | {c.point} | {c.travel * 1e3:.2f} | {c.tfe_controller:.4f} | "
                f"{c.kind} | {lim} | {ratio} |"
            )
    notes = [f"- {c.system} No. {c.point}: {c.note}" for r in results.values() for c in r.checks]
    notes = [n for n in notes if not n.endswith(": ")]
    return "\n".join(lines + ([""] + notes if notes else [])) + "\n"


def _figure(name: str, results: dict[str, SystemLimit]) -> Any:
    """TFE against travel on the window: each controller front beside its limit fronts."""
    fig, ax = plt.subplots(figsize=(7, 4.8))
    for i, res in enumerate(results.values()):
        colour = f"C{i}"
        if res.controller:
            tr, tf = zip(*[(t * 1e3, f) for _, t, f in sorted(res.controller)], strict=True)
            ax.plot(tr, tf, "o-", color=colour, label=f"{res.system} controller")
        for kind, front in res.fronts.items():
            ok = [p for p in front.points if p.status == "optimal"]
            style = "--" if kind == "bound" else ":"
            ax.plot(
                [p.travel * 1e3 for p in ok],
                [p.tfe for p in ok],
                style,
                color=colour,
                marker="x" if kind == "bound" else "+",
                label=f"{res.system} limit ({kind})",
            )
    window = next(iter(results.values())).window_s if results else 0.0
    ax.set_xlabel(f"travel max |q1 − qs| on the first {window:g} s, mm")
    ax.set_ylabel("TFE on the window, –")
    ax.set_title(f"{name}: controller fronts and the limit of performance")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def write_limit(name: str, results: dict[str, SystemLimit], out: Path) -> dict[str, Path]:
    """``limit_comparison.csv``, ``.json`` and ``fronts_limit.png`` in ``out``.

    Parameters
    ----------
    name
        The design's name (the figure's title).
    results
        :func:`limit_comparison`'s answer.
    out
        Output folder.
    """
    paths = {
        "limit_table": out / "limit_comparison.csv",
        "limit_json": out / "limit_comparison.json",
        "limit_figure": out / "fronts_limit.png",
    }
    write_csv(limit_table(results), paths["limit_table"], index=False)
    write_json(paths["limit_json"], {s: r.to_json() for s, r in results.items()})
    save_figure(_figure(name, results), paths["limit_figure"])
    return paths
