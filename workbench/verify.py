"""Checking a traced front against a grid of gains on the exact model (issue 4).

A front traced by the ε-constraint NLP (paper §5.2) is a claim: at each travel, no gain
pair within the bounds gives a lower TFE. The check evaluates an n × n grid of gains
spread evenly over the region of the bounds where the margin rule can hold (k1, k2 in
N/m and N s/m: the bounding box of the gains that keep the rule on a ``SCAN`` × ``SCAN``
scan of the linearised loop over the bounds in the NLP's own scaled gains, one scan cell
wider each side — gains outside it cannot be ``"ok"``, and a box mostly outside it would
leave the grid with a handful of admissible pairs) with the same exact model the
front's points were re-evaluated on (every sample, the exact control-element rules), and
for each front point looks for a grid pair with status ``"ok"`` (stable with the margin)
whose travel is at most the point's and whose TFE is lower by more than the tolerance
(1 % by default). A point so beaten is a failure of the NLP (a local optimum, a start
that missed a branch); none beaten is what the issue's done-check asks.

A front that varies the seat's own parameters instead (the passive seat's front over
``cs``, ``ds``) is checked the same way on a grid over those, spaced geometrically over
their bounds (they span decades, and are positive); it has no feedback, so no margin
rule shrinks the region. A front of more than two decision variables is refused (n³ or
more evaluations is no check one runs): :func:`random_check` samples any number of
variables instead (N seeded points uniform in the NLP's scaled box, each evaluated on
the exact model, every point of the front checked against them the same way).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from workbench.errors import InputError

__all__ = ["GridCheck", "PointCheck", "grid_check", "random_check", "rule_region", "SCAN"]

#: Points per scaled gain of the scan of the margin rule that sizes the grid's region.
SCAN = 61


@dataclass(frozen=True)
class PointCheck:
    """One front point against the grid.

    Attributes
    ----------
    point
        The point's number (from 1).
    tfe, travel
        The point's TFE (-) and travel (m).
    best_grid_tfe
        The least TFE of an ``"ok"`` grid pair with travel ≤ the point's, or None.
    best_grid_k1, best_grid_k2
        That pair's gains (N/m, N s/m), or None.
    advantage
        ``1 − best_grid_tfe / tfe``: how much lower the grid's best is (positive: the
        grid is better), or None.
    beaten
        The grid's best is lower by more than the tolerance.
    best_grid
        That grid point's decision variables, ``{name: value}`` (empty: none).
    """

    point: int
    tfe: float
    travel: float
    best_grid_tfe: float | None
    best_grid_k1: float | None
    best_grid_k2: float | None
    advantage: float | None
    beaten: bool
    best_grid: dict[str, float] | None = None


@dataclass(frozen=True)
class GridCheck:
    """A front checked against an n × n grid of gains.

    Attributes
    ----------
    system
        The system of the front.
    n
        Grid points per gain.
    tolerance
        Relative TFE margin a grid pair must beat a point by to count (-).
    bounds
        ``{"k1": [lo, hi], "k2": [lo, hi]}`` in N/m and N s/m: the region the grid spans.
    design_bounds
        The front's bounds, N/m and N s/m.
    grid
        Every grid evaluation: k1, k2, status, tfe, travel (m), travel_rms (m); the
        metrics are None where the gains leave the loop unstable (not simulated).
    points
        Each optimal front point's check.
    seconds
        Wall time of the grid's evaluations, s.
    """

    system: str
    n: int
    tolerance: float
    bounds: dict[str, list[float]]
    design_bounds: dict[str, list[float]]
    grid: tuple[dict[str, Any], ...]
    points: tuple[PointCheck, ...]
    seconds: float

    @property
    def passed(self) -> bool:
        """No front point is beaten by an ``"ok"`` grid pair beyond the tolerance."""
        return not any(p.beaten for p in self.points)

    @property
    def ok_count(self) -> int:
        """Number of grid pairs with status ``"ok"``."""
        return sum(g["status"] == "ok" for g in self.grid)

    def to_json(self) -> dict[str, Any]:
        """The check as plain data (lengths in m)."""
        return {
            "system": self.system,
            "n": self.n,
            "tolerance": self.tolerance,
            "bounds": self.bounds,
            "design_bounds": self.design_bounds,
            "passed": self.passed,
            "grid_ok": self.ok_count,
            "grid_size": len(self.grid),
            "seconds": self.seconds,
            "points": [p.__dict__ for p in self.points],
            "grid": list(self.grid),
        }

    def to_frame(self) -> pd.DataFrame:
        """The grid's evaluations, one row each."""
        return pd.DataFrame(list(self.grid))


def _finite(value: float | None) -> float | None:
    """A metric as a float, or None where it does not exist (unstable gains: NaN)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def rule_region(problem: Any, scan: int = SCAN) -> dict[str, list[float]]:
    """The part of the front's bounds where the margin rule can hold (N/m, N s/m).

    A ``scan`` × ``scan`` grid in the NLP's scaled gains ξ ∈ [0, 1]² (fine near zero,
    coarse at large gains, :meth:`workbench.pareto.ParetoProblem.gains`), each point
    checked on the linearised loop only (:meth:`workbench.evaluation.GainEvaluator.
    keeps_margin`, no simulation); the bounding box of the points that keep the rule,
    one scan cell wider each side and clipped to the bounds. The whole bounds when no
    scanned point keeps it.

    Parameters
    ----------
    problem : ParetoProblem
        The problem the front was traced with (its ``gains``, ``evaluator``, ``settings``).
    scan : int
        Grid points per scaled gain.

    Returns
    -------
    dict
        ``{"k1": [lo, hi], "k2": [lo, hi]}``, N/m and N s/m.
    """
    xs = np.linspace(0.0, 1.0, scan)
    keep = np.zeros((scan, scan), dtype=bool)
    for i, a in enumerate(xs):
        for j, b in enumerate(xs):
            k = problem.gains(np.array([a, b]))
            keep[i, j] = problem.evaluator.keeps_margin(float(k[0]), float(k[1]))
    s = problem.settings
    if not keep.any():
        return {"k1": [float(v) for v in s.k1_bounds], "k2": [float(v) for v in s.k2_bounds]}
    rows, cols = np.nonzero(keep)
    step = 1.0 / (scan - 1)
    lo = problem.gains(np.clip([xs[rows.min()] - step, xs[cols.min()] - step], 0, 1))
    hi = problem.gains(np.clip([xs[rows.max()] + step, xs[cols.max()] + step], 0, 1))
    return {"k1": [float(lo[0]), float(hi[0])], "k2": [float(lo[1]), float(hi[1])]}


def grid_check(
    problem: Any,
    front: Any,
    n: int = 15,
    tolerance: float = 0.01,
    progress: Callable[[str], None] | None = None,
    region: dict[str, list[float]] | None = None,
) -> GridCheck:
    """Evaluate an n × n grid over the front's bounds and check every point against it.

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.ParetoProblem` the front was traced with (its
        ``evaluate(k1, k2)`` is the exact model).
    front
        The traced :class:`workbench.pareto.Front`.
    n
        Grid points per gain, at least 2 (n² exact evaluations).
    tolerance
        Relative TFE a grid pair must be lower by to beat a point, default 0.01 (1 %).
    progress
        Called with one-line progress messages.
    region
        ``{"k1": [lo, hi], "k2": [lo, hi]}`` the grid spans (N/m, N s/m); default
        :func:`rule_region`.

    Returns
    -------
    GridCheck
    """
    if n < 2:
        raise InputError(f"--check-grid {n}: expected at least 2 points per gain")
    if not 0 <= tolerance < 1:
        raise InputError(f"grid-check tolerance {tolerance}: expected 0 <= tolerance < 1")
    say = progress or (lambda _line: None)
    s = problem.settings
    space = getattr(problem, "space", None)
    if space is not None and space.names != ("k1", "k2"):
        return _design_grid_check(problem, front, n, tolerance, say)
    box = rule_region(problem) if region is None else region
    say(
        f"grid check {front.system}: the margin rule can hold for k1 in "
        f"[{box['k1'][0]:.4g}, {box['k1'][1]:.4g}] N/m, k2 in [{box['k2'][0]:.4g}, "
        f"{box['k2'][1]:.4g}] N s/m: the grid spans that"
    )
    k1s = np.linspace(*box["k1"], n)
    k2s = np.linspace(*box["k2"], n)
    t0 = time.perf_counter()
    grid: list[dict[str, Any]] = []
    for i, k1 in enumerate(k1s):
        for k2 in k2s:
            g = problem.evaluate(float(k1), float(k2))
            grid.append(
                {
                    "k1": float(k1),
                    "k2": float(k2),
                    "status": g.status,
                    "tfe": _finite(g.tfe),
                    "travel": _finite(g.travel),
                    "travel_rms": _finite(g.travel_rms),
                }
            )
        say(f"grid check {front.system}: {(i + 1) * n}/{n * n} gain pairs evaluated")
    checks = _point_checks(front, grid, tolerance, ("k1", "k2"))
    return GridCheck(
        system=front.system,
        n=n,
        tolerance=tolerance,
        bounds={"k1": [float(v) for v in box["k1"]], "k2": [float(v) for v in box["k2"]]},
        design_bounds={
            "k1": [float(v) for v in s.k1_bounds],
            "k2": [float(v) for v in s.k2_bounds],
        },
        grid=tuple(grid),
        points=tuple(checks),
        seconds=time.perf_counter() - t0,
    )


def _design_grid_check(
    problem: Any, front: Any, n: int, tolerance: float, say: Callable[[str], None]
) -> GridCheck:
    """:func:`grid_check` for a front over the seat's own parameters (module docstring)."""
    space = problem.space
    if space.size > 2:
        raise InputError(
            f"--check-grid: the front varies {space.size} decision variables "
            f"({', '.join(space.names)}); the grid check covers fronts of at most two"
        )
    axes = []
    for name, lo, hi in zip(space.names, space.lower, space.upper, strict=True):
        gain = name in ("k1", "k2") or name.startswith("k_")  # gains take either sign
        axes.append(np.linspace(lo, hi, n) if gain else np.geomspace(lo, hi, n))
    total = n**space.size
    units = space.units()
    say(
        f"grid check {front.system}: {' x '.join(str(n) for _ in axes)} grid over "
        + ", ".join(
            f"{nm} in [{lo:.4g}, {hi:.4g}] {units[nm]}"
            for nm, lo, hi in zip(space.names, space.lower, space.upper, strict=True)
        )
    )
    t0 = time.perf_counter()
    grid: list[dict[str, Any]] = []
    for j, values in enumerate(itertools.product(*axes), 1):
        g = problem.evaluate_theta(np.array(values))
        grid.append(
            {nm: float(v) for nm, v in zip(space.names, values, strict=True)}
            | {
                "status": g.status,
                "tfe": _finite(g.tfe),
                "travel": _finite(g.travel),
                "travel_rms": _finite(g.travel_rms),
            }
        )
        if j % n == 0:
            say(f"grid check {front.system}: {j}/{total} grid points evaluated")
    checks = _point_checks(front, grid, tolerance, space.names)
    bounds = space.bounds
    return GridCheck(
        system=front.system,
        n=n,
        tolerance=tolerance,
        bounds=bounds,
        design_bounds=bounds,
        grid=tuple(grid),
        points=tuple(checks),
        seconds=time.perf_counter() - t0,
    )


def _point_checks(
    front: Any, grid: list[dict[str, Any]], tolerance: float, names: tuple[str, ...]
) -> list[PointCheck]:
    """Each optimal front point against the grid's best ``"ok"`` entry at no more travel
    (``names``: the grid's decision variables)."""
    ok = [g for g in grid if g["status"] == "ok"]
    checks = []
    for p in front.points:
        if p.status != "optimal":
            continue
        feasible = [g for g in ok if g["travel"] is not None and g["travel"] <= p.travel]
        best = min(feasible, key=lambda g: g["tfe"]) if feasible else None
        adv = None if best is None else 1.0 - best["tfe"] / p.tfe
        checks.append(
            PointCheck(
                point=p.point,
                tfe=p.tfe,
                travel=p.travel,
                best_grid_tfe=None if best is None else best["tfe"],
                best_grid_k1=None if best is None else best.get("k1"),
                best_grid_k2=None if best is None else best.get("k2"),
                advantage=adv,
                beaten=adv is not None and adv > tolerance,
                best_grid={} if best is None else {nm: best[nm] for nm in names},
            )
        )
    return checks


def random_check(
    problem: Any,
    front: Any,
    n: int,
    seed: int = 0,
    tolerance: float = 0.01,
    progress: Callable[[str], None] | None = None,
) -> GridCheck:
    """A front against N seeded exact evaluations sampled in its decision box (any size).

    The samples are uniform in the NLP's scaled variables ξ ∈ [0, 1]^n
    (:meth:`workbench.pareto.ParetoProblem.gains`: the gains spread over decades of both
    signs, the filters' corners and the seat's parameters on log scales), each
    evaluated on the exact model (:meth:`~workbench.pareto.ParetoProblem.evaluate_theta`);
    each optimal front point is beaten when a sample with status ``"ok"`` at no more
    travel has a TFE lower by more than ``tolerance``.

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.ParetoProblem` the front was traced with.
    front
        The traced :class:`workbench.pareto.Front`.
    n
        Samples (exact evaluations), at least 1.
    seed
        Seed of the samples.
    tolerance
        Relative TFE a sample must be lower by to beat a point, default 0.01 (1 %).
    progress
        Called with one-line progress messages.

    Returns
    -------
    GridCheck
        ``n`` the number of samples, ``grid`` the samples' evaluations.
    """
    if n < 1:
        raise InputError(f"--check-random {n}: expected at least 1 sample")
    say = progress or (lambda _line: None)
    space = problem.space
    rng = np.random.default_rng([int(seed), 18])
    t0 = time.perf_counter()
    grid: list[dict[str, Any]] = []
    for j in range(1, n + 1):
        theta = problem.gains(rng.uniform(0.0, 1.0, space.size))
        g = problem.evaluate_theta(theta)
        grid.append(
            {nm: float(v) for nm, v in zip(space.names, theta, strict=True)}
            | {
                "status": g.status,
                "tfe": _finite(g.tfe),
                "travel": _finite(g.travel),
                "travel_rms": _finite(g.travel_rms),
            }
        )
        if j % 10 == 0 or j == n:
            say(f"random check {front.system}: {j}/{n} samples evaluated")
    bounds = space.bounds
    return GridCheck(
        system=front.system,
        n=n,
        tolerance=tolerance,
        bounds=bounds,
        design_bounds=bounds,
        grid=tuple(grid),
        points=tuple(_point_checks(front, grid, tolerance, space.names)),
        seconds=time.perf_counter() - t0,
    )
