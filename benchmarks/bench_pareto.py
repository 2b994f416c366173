"""The workbench's ε-constraint front against pymoo's NSGA-II on the same exact model.

Traces the front of one system of ``designs/seat_x_AT1x.toml`` (the design's full
record, 130 s at 500 Hz, and its ``[pareto]`` settings) two ways in one run, each side in
its own child process (``multiprocessing`` spawn) so that its peak memory can be read:

- **workbench**: ``design.pareto_problem(system).trace(system)``: the ε-constraint NLPs
  (Ipopt, exact forward sensitivities), every point re-evaluated on the exact model,
  plus the re-evaluation of every point on three fresh seeds (docs/science.md §6), which
  NSGA-II is not asked to do; its time is counted against the workbench all the same.
- **NSGA-II** (pymoo, the benchmark-only extra ``bench``): two variables, the same
  sinh-scaled gains ξ ∈ [0, 1]² the workbench's NLP uses (``problem.gains(ξ)``), each
  individual evaluated by the workbench's exact gain evaluator
  (``design.gain_evaluator(system)``: exact element and rule, true maximum of
  |q1 − qs| over every sample after the transient). Objectives: travel / travel limit
  and TFE / passive TFE. Constraints: ζ_min − ζ ≤ 0 at the declared delay and with the
  extra delay (and α + σ_min ≤ 0 where the abscissa rule is set: the evaluator's status
  ``"ok"``, the margin rule kept) and travel / limit − 1 ≤ 0; gains whose loop is unstable or
  whose simulation diverged are infeasible.

Hypervolume: in (travel / travel limit, TFE / passive TFE), reference point (1, 1), of
the non-dominated feasible points (points outside the box ignored), by the exact 2-D
sweep :func:`hypervolume_2d` (checked against pymoo's indicator at the end). For the
workbench, of its front's optimal points; for NSGA-II, of *every feasible evaluation so
far* (the archive: the most generous reading for NSGA-II), checked after each
generation. The issue's criterion is that hypervolume reaching 99 % of the
workbench's. Since a dense cloud of slightly worse points gains hypervolume that a
front of ten points cannot have, NSGA-II runs on (to the generation cap) and the
generation, evaluations and time at which it first meets stricter criteria are
printed too: the hypervolume of its best ten points (:func:`best_subset_hypervolume`)
and, at every travel of the workbench's front, a feasible point of no more travel
with TFE within 5 % and 1 % of the workbench's. Wall times count everything after
the imports: building the model (and CasADi's JIT compilation) and the search. Peak
memory is ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of each child.

Run: ``python benchmarks/bench_pareto.py [--system semi-active|active|ideal]``
(needs ``pip install -e .[bench]``; several minutes on 2 cores). With ``--size N`` (or
``--sizes``) it runs ``benchmarks/bench_pareto_size.py`` instead: the workbench against
NSGA-II and SLSQP at N decision variables (issue 18), its options passed on.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import platform
import resource
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DESIGN = REPO / "designs" / "seat_x_AT1x.toml"
HV_FRACTION = 0.99  # NSGA-II stops at 99 % of the workbench's hypervolume (issue 4)
REF = (1.0, 1.0)  # reference point in (travel / limit, TFE / passive TFE)
MEMORY_GOAL_MIB = 4096.0  # peak memory under 4 GB (issue 4)
SPEED_GOAL = 5.0  # the workbench at least 5x faster (issue 4)


def hypervolume_2d(points: np.ndarray, ref: tuple[float, float] = REF) -> float:
    """Exact hypervolume of a set of 2-D points, both objectives minimised.

    Parameters
    ----------
    points
        ``(n, 2)`` objective vectors (dimensionless here: travel / limit, TFE / passive
        TFE). Rows with a non-finite entry, or not strictly inside the box below
        ``ref``, are ignored; dominated rows add nothing.
    ref
        Reference point (upper corner of the box), same units as ``points``.

    Returns
    -------
    float
        The area dominated by ``points`` inside the box, in the objectives' units
        squared (0 for no point inside).

    Examples
    --------
    >>> hypervolume_2d(np.array([[0.2, 0.8], [0.5, 0.5], [0.8, 0.2], [0.6, 0.6]]))
    0.37
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    r1, r2 = ref
    p = p[np.all(np.isfinite(p), axis=1) & (p[:, 0] < r1) & (p[:, 1] < r2)]
    if p.size == 0:
        return 0.0
    p = p[np.lexsort((p[:, 1], p[:, 0]))]  # by f1, ties by f2
    area, best_f2 = 0.0, r2
    for f1, f2 in p:  # sweep in f1: each new best f2 adds a rectangle out to f1 = r1
        if f2 < best_f2:
            area += (r1 - f1) * (best_f2 - f2)
            best_f2 = f2
    return round(float(area), 12)


def best_subset_hypervolume(points: np.ndarray, k: int, ref: tuple[float, float] = REF) -> float:
    """Largest hypervolume of at most ``k`` of ``points`` (exact, dynamic programming).

    Compares a dense set with a front of ``k`` points on equal terms: the plain
    hypervolume rewards many points, and a front of ``k`` evenly spaced ε is never the
    ``k``-point optimum of it, so this is still generous to the dense set.

    Parameters
    ----------
    points
        ``(n, 2)`` objective vectors, both minimised (as :func:`hypervolume_2d`).
    k
        Number of points allowed (``k >= 1``).
    ref
        Reference point.

    Returns
    -------
    float
        The best hypervolume of a subset of at most ``k`` points.

    Examples
    --------
    >>> best_subset_hypervolume(np.array([[0.2, 0.8], [0.5, 0.5], [0.8, 0.2]]), 1)
    0.25
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    r1, r2 = ref
    p = p[np.all(np.isfinite(p), axis=1) & (p[:, 0] < r1) & (p[:, 1] < r2)]
    if p.size == 0:
        return 0.0
    p = _non_dominated(p)  # f1 rising, f2 falling
    f1, f2 = p[:, 0], p[:, 1]
    n = len(p)
    # D[i]: best area of a chain of j points ending at point i; the next point q adds
    # (r1 − f1_q)(f2_i − f2_q) (its own strip below the previous point's f2).
    D = (r1 - f1) * (r2 - f2)
    best = float(D.max())
    later = np.triu(np.ones((n, n), dtype=bool), 1)  # [i, q]: q comes after i
    for _ in range(1, min(k, n)):
        gain = D[:, None] + (r1 - f1)[None, :] * (f2[:, None] - f2[None, :])
        D = np.where(later, gain, -np.inf).max(axis=0)
        best = max(best, float(D.max()))
    return round(best, 12)


@dataclass(frozen=True)
class Milestone:
    """When NSGA-II first met a criterion (checked after each generation).

    Attributes
    ----------
    criterion
        ``"hv"`` (hypervolume of every feasible evaluation so far ≥ 99 % of the
        workbench's: the issue's criterion), ``"hv_k"`` (the best subset of as many
        points as the workbench's front has ≥ 99 % of the workbench's),
        ``"points_5pct"`` and ``"points_1pct"`` (at every travel of the workbench's
        front, a feasible evaluation with no more travel and at most 5 % or 1 % more
        TFE).
    generation, evaluations, simulations
        NSGA-II's generation, gain evaluations and full-record simulations then.
    seconds
        Wall time of the NSGA-II side then, counted like the workbench's (from the
        start of its work after the imports, setup included), s.
    """

    criterion: str
    generation: int
    evaluations: int
    simulations: int
    seconds: float


@dataclass(frozen=True)
class SideResult:
    """What one side of the benchmark measured (times s, memory MiB).

    Attributes
    ----------
    method
        ``"workbench"`` or ``"nsga2"``.
    setup_seconds
        Building the model and the problem (design load, CasADi functions), s.
    search_seconds
        The search itself (trace, or NSGA-II's generations; JIT compilation that
        happens lazily on the first call is in here), s.
    evaluations
        Model evaluations: for the workbench its own count (``Front.evaluations``: one
        per Ipopt iteration and NLP solve, one per exact evaluation and per fresh-seed
        re-evaluation); for NSGA-II one per individual evaluated.
    simulations
        Full-record simulations run: exact ones for both, plus for the workbench the
        simulations with forward sensitivities inside the NLPs (counted separately in
        ``sensitivity_simulations``). NSGA-II's individuals whose linearised loop is
        unstable need no simulation.
    hypervolume
        Of the non-dominated feasible points, (travel / limit, TFE / passive TFE),
        reference (1, 1).
    peak_rss_mib
        ``ru_maxrss`` of the side's own process, MiB.
    sensitivity_simulations
        Workbench only: full-record simulations with forward sensitivities (each one
        serves Ipopt's objective, constraint and Jacobian at one ξ).
    generations
        NSGA-II generations run (0 for the workbench).
    milestones
        NSGA-II only: :class:`Milestone` as dicts, for the criteria met.
    points
        The points the hypervolume was taken of: ``[travel / limit, TFE / passive]``
        (for NSGA-II the non-dominated feasible evaluations at the end).
    """

    method: str
    setup_seconds: float
    search_seconds: float
    evaluations: int
    simulations: int
    hypervolume: float
    peak_rss_mib: float
    sensitivity_simulations: int = 0
    generations: int = 0
    milestones: list[dict[str, Any]] = field(default_factory=list)
    points: list[list[float]] = field(default_factory=list)

    @property
    def seconds(self) -> float:
        """Total wall time after the imports, s."""
        return self.setup_seconds + self.search_seconds

    def to_json(self) -> dict[str, Any]:
        """Plain dict (with the total ``seconds``)."""
        return asdict(self) | {"seconds": self.seconds}


def _best_tfe_within(points: np.ndarray, travel: float) -> float:
    """Least TFE among ``points`` (n, 2) with travel at most ``travel`` (inf if none)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    ok = p[:, 0] <= travel
    return float(p[ok, 1].min()) if ok.any() else math.inf


def margin_violation(evaluator: Any, ev: Any) -> float:
    """The margin rule of an exact evaluation as one constraint value, ≤ 0 where kept.

    The largest of ζ_min − ζ at the declared delay and with the extra delay (and
    α + σ_min where the abscissa rule is set), less the evaluator's tolerance: ≤ 0 exactly
    where the evaluation's status is ``"ok"`` (stable loops); non-finite rows count 1e3.

    Parameters
    ----------
    evaluator
        The :class:`workbench.evaluation.GainEvaluator` (its ``rule``).
    ev
        Its :class:`workbench.evaluation.GainEvaluation`.
    """
    from workbench.evaluation import MARGIN_TOL

    rule = evaluator.rule  # the damping rule (and abscissa rule, where set)
    rows = [rule.min_damping - ev.damping_min, rule.min_damping - ev.damping_min_extra]
    if rule.margin is not None:
        rows.append(ev.abscissa + rule.margin)
    rows = [v if math.isfinite(v) else 1e3 for v in rows]
    return max(rows) - MARGIN_TOL


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def _non_dominated(p: np.ndarray) -> np.ndarray:
    """Rows of ``p`` (n, 2) that no other row dominates (both minimised)."""
    p = p[np.lexsort((p[:, 1], p[:, 0]))]
    keep, best = [], math.inf
    for row in p:
        if row[1] < best:
            keep.append(row)
            best = row[1]
    return np.array(keep).reshape(-1, 2)


class _CountingShooting:
    """Counts the NLP's full-record simulations with forward sensitivities.

    Wraps the single-shooting metrics function of a :class:`ParetoProblem` (a
    measurement only: it passes the call through unchanged).
    """

    def __init__(self, fn: Any) -> None:
        self.fn = fn
        self.calls = 0
        self.seconds = 0.0

    def __call__(self, *args: Any) -> Any:
        self.calls += 1
        t = time.perf_counter()
        try:
            return self.fn(*args)
        finally:
            self.seconds += time.perf_counter() - t


# -- the two sides (each runs in its own spawned process) --------------------------------
def _workbench_side(design_path: str, system: str, passive_tfe: float, out: Any) -> None:
    from workbench.studies import load_design

    t0 = time.perf_counter()
    design = load_design(design_path)
    problem = design.pareto_problem(system, progress=_stderr)
    shooting = problem.shooting  # single shooting only (None for multiple shooting)
    counter = None
    if shooting is not None:
        counter = _CountingShooting(shooting.fn)
        shooting.fn = counter
    t1 = time.perf_counter()
    front = problem.trace(system)
    t2 = time.perf_counter()
    limit = design.suspension.travel_limit
    pts = np.array(
        [[p.travel / limit, p.tfe / passive_tfe] for p in front.points if p.status == "optimal"]
    ).reshape(-1, 2)
    optimal = sum(p.status == "optimal" for p in front.points)
    exact = problem.evaluator.count + optimal * len(problem.spread_motions)  # + fresh seeds
    # After the count: the unit-time simulations are a measurement, not the trace's.
    unit = _unit_seconds(problem, front, counter)
    out.put(
        SideResult(
            method="workbench",
            setup_seconds=t1 - t0,
            search_seconds=t2 - t1,
            evaluations=front.evaluations,
            simulations=exact + (counter.calls if counter else 0),
            sensitivity_simulations=counter.calls if counter else 0,
            hypervolume=hypervolume_2d(pts),
            peak_rss_mib=_peak_rss_mib(),
            points=pts.tolist(),
        ).to_json()
        | {
            "scaling": [problem.gain_scale.tolist(), problem.a.tolist(), problem.b.tolist()],
            "unit_seconds": unit,
        }
    )


def _unit_seconds(problem: Any, front: Any, counter: _CountingShooting | None) -> dict[str, Any]:
    """What one step of the workbench's method costs, measured after the trace (warm).

    ``sensitivity``: mean wall time of one NLP simulation with forward sensitivities
    during the trace (None without single shooting); ``exact``: median of three exact
    full-record simulations at the front's last optimal gains; ``seeds``: fresh seeds
    each optimal point is re-evaluated on; ``points``: optimal points;
    ``fewest_iterations``: the fewest Ipopt iterations any optimal point took.
    """
    optimal = [p for p in front.points if p.status == "optimal"]
    times = []
    if optimal:
        for _ in range(3):
            t = time.perf_counter()
            problem.evaluator.simulate(optimal[-1].k1, optimal[-1].k2)
            times.append(time.perf_counter() - t)
    return {
        "sensitivity": counter.seconds / counter.calls if counter and counter.calls else None,
        "exact": float(np.median(times)) if times else None,
        "seeds": len(problem.spread_motions),
        "points": len(optimal),
        "fewest_iterations": min((p.nlp_iterations for p in optimal), default=0),
    }


def _gain_scaling(design: Any, system: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The workbench's sinh scaling of the gains, without building its NLP.

    As in :class:`workbench.pareto.ParetoProblem`: k = c sinh(a + (b − a) ξ), ξ ∈ [0, 1],
    with c the passive suspension's stiffness and damping read from the plant's first
    velocity row, a and b the images of the bounds. The parent checks that it equals
    the workbench's own (``problem.gain_scale``, ``.a``, ``.b``).
    """
    s = design.system(system).settings
    plant = design.plant()
    m1 = 1.0 / plant.Ba[1, 0]
    cs, ds = plant.Bs[1, 0] * m1, plant.Bs[1, 1] * m1
    c = np.array([cs if cs > 0 else 1e4, ds if ds > 0 else 1e3])
    a = np.arcsinh(np.array([s.k1_bounds[0], s.k2_bounds[0]]) / c)
    b = np.arcsinh(np.array([s.k1_bounds[1], s.k2_bounds[1]]) / c)
    return c, a, b


def _nsga2_side(
    design_path: str,
    system: str,
    passive_tfe: float,
    front_points: list[list[float]],
    pop_size: int,
    max_gen: int,
    seed: int,
    out: Any,
) -> None:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.config import Config
    from pymoo.core.problem import Problem
    from pymoo.core.termination import TerminateIfAny, Termination
    from pymoo.optimize import minimize
    from pymoo.termination.max_gen import MaximumGenerationTermination

    from workbench.studies import load_design

    Config.warnings["not_compiled"] = False
    t0 = time.perf_counter()
    design = load_design(design_path)
    evaluator = design.gain_evaluator(system)
    c, a, b = _gain_scaling(design, system)  # the workbench's own ξ (ParetoProblem.gains)
    limit = design.suspension.travel_limit
    front = np.asarray(front_points, dtype=float).reshape(-1, 2)
    target_hv = hypervolume_2d(front)
    archive: list[list[float]] = []  # feasible evaluations, [travel / limit, TFE / passive]
    # Shared by the termination below (pymoo's minimize works on a deep copy of it).
    state: dict[str, Any] = {"generation": 0, "milestones": {}}
    bad = 10.0  # objective values of unstable gains (infeasible in any case)

    class GainProblem(Problem):
        """ξ ∈ [0, 1]² -> (travel / limit, TFE / passive), constraints ≤ 0."""

        def __init__(self) -> None:
            super().__init__(n_var=2, n_obj=2, n_ieq_constr=2, xl=0.0, xu=1.0)
            self.count = 0

        def _evaluate(self, X: np.ndarray, out: dict, *args: Any, **kwargs: Any) -> None:
            F = np.empty((len(X), 2))
            G = np.empty((len(X), 2))
            for i, xi in enumerate(X):
                k1, k2 = c * np.sinh(a + (b - a) * xi)
                ev = evaluator(k1, k2)
                self.count += 1
                g_margin = margin_violation(evaluator, ev)
                if ev.status == "unstable":
                    F[i] = bad
                    G[i] = [max(g_margin, 1.0), bad]
                    continue
                F[i] = [ev.travel / limit, ev.tfe / passive_tfe]
                G[i] = [g_margin, F[i, 0] - 1.0]
                if ev.status == "ok" and F[i, 0] <= 1.0:
                    archive.append(F[i].tolist())
            out["F"], out["G"] = F, G

    problem = GainProblem()

    class CriteriaMet(Termination):
        """Stops when every criterion of :class:`Milestone` is met; logs each."""

        def _update(self, algorithm: Any) -> float:
            nd = _non_dominated(np.array(archive)) if archive else np.zeros((0, 2))
            hv = hypervolume_2d(nd)
            hv_k = best_subset_hypervolume(nd, len(front))
            excess = max(_best_tfe_within(nd, t) / f - 1.0 for t, f in front)
            met = {
                "hv": hv >= HV_FRACTION * target_hv,
                "hv_k": hv_k >= HV_FRACTION * target_hv,
                "points_5pct": excess <= 0.05,
                "points_1pct": excess <= 0.01,
            }
            state["generation"] = int(algorithm.n_gen)
            for name, ok in met.items():
                if ok and name not in state["milestones"]:
                    state["milestones"][name] = Milestone(
                        name,
                        int(algorithm.n_gen),
                        problem.count,
                        evaluator.count,
                        time.perf_counter() - t0,
                    )
            _stderr(
                f"  NSGA-II generation {algorithm.n_gen:>3}: {problem.count:>5} evaluations, "
                f"HV {hv / target_hv * 100:6.2f} %, best-{len(front)} HV "
                f"{hv_k / target_hv * 100:6.2f} % of the workbench's; worst TFE excess at the "
                f"front's travels {excess * 100:+8.2f} %; {time.perf_counter() - t0:6.1f} s"
            )
            return 1.0 if all(met.values()) else 0.0

    t1 = time.perf_counter()
    minimize(
        problem,
        NSGA2(pop_size=pop_size),
        TerminateIfAny(CriteriaMet(), MaximumGenerationTermination(max_gen)),
        seed=seed,
        verbose=False,
    )
    t2 = time.perf_counter()
    pts = _non_dominated(np.array(archive)) if archive else np.zeros((0, 2))
    out.put(
        SideResult(
            method="nsga2",
            setup_seconds=t1 - t0,
            search_seconds=t2 - t1,
            evaluations=problem.count,
            simulations=evaluator.count,
            hypervolume=hypervolume_2d(pts),
            peak_rss_mib=_peak_rss_mib(),
            generations=state["generation"],
            milestones=[asdict(m) for m in state["milestones"].values()],
            points=pts.tolist(),
        ).to_json()
    )


def _in_child(target: Any, *args: Any) -> dict[str, Any]:
    """Run ``target(*args, queue)`` in a fresh spawned process; its result dict."""
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=target, args=(*args, queue))
    proc.start()
    result = None
    while result is None:
        try:
            result = queue.get(timeout=5.0)
        except Exception:  # queue.Empty: still running, or died
            if not proc.is_alive():
                break
    proc.join()
    if result is None:
        raise SystemExit(f"{target.__name__} failed (exit code {proc.exitcode})")
    return result


def _report(
    wb: dict[str, Any], ga: dict[str, Any], args: Any, passive_tfe: float, limit: float
) -> None:
    """Print the comparison (wb, ga: :meth:`SideResult.to_json` of both sides)."""
    import pymoo
    from pymoo.indicators.hv import HV

    def pymoo_hv(points: list[list[float]]) -> float:
        p = np.array(points).reshape(-1, 2)
        p = p[np.all(p < 1.0, axis=1)]
        return float(HV(ref_point=np.array(REF))(p)) if len(p) else 0.0

    front = np.array(wb["points"]).reshape(-1, 2)
    k = len(front)
    stones = {m["criterion"]: m for m in ga["milestones"]}
    print(f"hypervolume (HV) in (travel / limit, TFE / passive TFE), reference {REF}")
    print(
        f"  {'':<34} {'wall s':>7} {'setup':>6} {'evaluations':>11} {'simulations':>11} "
        f"{'HV':>8} {'peak MiB':>8}"
    )
    for r, label in (
        (wb, f"workbench (ε-constraint, {k} points)"),
        (ga, f"NSGA-II (pop {args.pop}, {ga['generations']} gen)"),
    ):
        print(
            f"  {label:<34} {r['seconds']:7.1f} {r['setup_seconds']:6.1f} "
            f"{r['evaluations']:11d} {r['simulations']:11d} {r['hypervolume']:8.5f} "
            f"{r['peak_rss_mib']:8.0f}"
        )
    print(
        f"  workbench simulations: {wb['sensitivity_simulations']} with forward sensitivities "
        f"(NLP), {wb['simulations'] - wb['sensitivity_simulations']} exact (fresh seeds included)"
    )
    print(
        f"  HV check, pymoo indicator: workbench {pymoo_hv(wb['points']):.5f}, "
        f"NSGA-II {pymoo_hv(ga['points']):.5f}"
    )
    print("NSGA-II against the workbench (time from the start of each side's work, setup in):")
    print(f"  {'criterion':<58} {'gen':>4} {'evals':>6} {'wall s':>7} {'NSGA-II/wb':>10}")
    labels = {
        "hv": "HV of all feasible evaluations >= 99 % (issue 4)",
        "hv_k": f"HV of its best {k} points >= 99 %",
        "points_5pct": "at every front travel, TFE within 5 % of the workbench's",
        "points_1pct": "at every front travel, TFE within 1 % of the workbench's",
    }
    for name, label in labels.items():
        m = stones.get(name)
        if m is None:
            print(
                f"  {label:<58} not met in {ga['generations']} generations, "
                f"{ga['evaluations']} evaluations, {ga['seconds']:.1f} s "
                f"(> {ga['seconds'] / wb['seconds']:.1f}x)"
            )
        else:
            print(
                f"  {label:<58} {m['generation']:4d} {m['evaluations']:6d} {m['seconds']:7.1f} "
                f"{m['seconds'] / wb['seconds']:9.2f}x"
            )
    pts = np.array(ga["points"]).reshape(-1, 2)
    print("the workbench's points against NSGA-II's best feasible TFE at no more travel (end):")
    print(f"  {'travel mm':>9} {'TFE wb':>8} {'TFE NSGA-II':>11} {'difference':>10}")
    for t, f in front[np.argsort(front[:, 0])]:
        g = _best_tfe_within(pts, t)
        diff = f"{(g / f - 1) * 100:+9.2f}%" if math.isfinite(g) else "      none"
        print(f"  {t * limit * 1e3:9.2f} {f * passive_tfe:8.4f} {g * passive_tfe:11.4f} {diff}")
    hv = stones.get("hv")
    ratio = hv["seconds"] / wb["seconds"] if hv else ga["seconds"] / wb["seconds"]
    _floor(wb, hv["seconds"] if hv else None)
    peak = max(wb["peak_rss_mib"], ga["peak_rss_mib"])
    print(
        f"issue 4 goals: workbench >= {SPEED_GOAL:g}x faster (HV criterion): "
        f"{'met' if ratio >= SPEED_GOAL else 'NOT met'} ({ratio:.2f}x"
        + ("" if hv else ", a lower bound")
        + f"); peak memory < 4 GB: {'met' if peak < MEMORY_GOAL_MIB else 'NOT met'} "
        f"({peak:.0f} MiB)"
    )
    print(
        f"pymoo {pymoo.__version__}, Python {platform.python_version()}, {platform.machine()}, "
        f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d %H:%M')}"
    )


def _floor(wb: dict[str, Any], ga_hv_seconds: float | None) -> None:
    """Print the least time the workbench's method could take on this front.

    The floor keeps only what the method cannot do without: building the NLP (the
    measured setup), NLP simulations with sensitivities (one per Ipopt iteration, no
    line search), one exact re-evaluation per point (the reported values) and, with the
    issue's seed spread, the fresh-seed re-evaluations; each at its unit time measured
    in this run. Two floors: one NLP simulation per point (no solver converges in
    fewer), and as many per point as the cheapest point of this trace took Ipopt
    iterations over its starts and corrections. Both are set beside the time the speed
    goal allows: NSGA-II's time to the HV criterion over :data:`SPEED_GOAL`.
    """
    u = wb.get("unit_seconds") or {}
    ts, te, n, s = u.get("sensitivity"), u.get("exact"), u.get("points", 0), u.get("seeds", 0)
    if ts is None or te is None or not n:
        return
    per_point = wb["sensitivity_simulations"] / n
    print(
        f"unit times (this run, warm): NLP simulation with sensitivities {ts * 1e3:.0f} ms, "
        f"exact simulation {te * 1e3:.0f} ms; this trace: {per_point:.0f} NLP simulations "
        "per point"
    )
    allowed = f"{ga_hv_seconds / SPEED_GOAL:.1f} s" if ga_hv_seconds else "n/a"
    print(
        f"floor of the method ({n} points, setup {wb['setup_seconds']:.1f} s, 1 exact "
        f"re-evaluation each; in brackets with the {s} fresh seeds per point); "
        f"the {SPEED_GOAL:g}x goal allows {allowed}:"
    )
    fewest = max(1, int(u.get("fewest_iterations", 1)))
    counts = [(1, "1 NLP simulation per point")]
    if fewest > 1:
        counts.append((fewest, "the cheapest point's"))
    for m, label in counts:
        bare = wb["setup_seconds"] + n * (m * ts + te)
        text = label if m == 1 else f"{label} {m} Ipopt iterations"
        print(f"  {text:<46} {bare:6.1f} s ({bare + n * s * te:.1f} s)")


def main(argv: list[str] | None = None) -> int:
    """Run both sides and print times, evaluations, hypervolumes and peak memory.

    Parameters
    ----------
    argv
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 when both sides ran; 1 when the workbench's front has no optimal point; 2 for
        a design without the system asked for, or without pymoo.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    if any(a.startswith("--size") for a in argv):  # N decision variables, three methods
        import bench_pareto_size

        return bench_pareto_size.main(argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="semi-active", help="semi-active (default), active, ideal")
    ap.add_argument("--design", default=str(DESIGN), help="design study (default AT1x)")
    ap.add_argument("--pop", type=int, default=20, help="NSGA-II population size")
    ap.add_argument("--max-gen", type=int, default=150, help="NSGA-II generation cap")
    ap.add_argument("--seed", type=int, default=1, help="NSGA-II seed")
    ap.add_argument("--json", default="", help="also write the results to this JSON file")
    args = ap.parse_args(argv)

    try:
        import pymoo  # noqa: F401 - the benchmark-only extra
    except ImportError:
        print("pymoo is missing: pip install -e '.[bench]'", file=sys.stderr)
        return 2
    from workbench.errors import InputError
    from workbench.studies import load_design

    try:
        design = load_design(args.design)
        design.system(args.system)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    passive_tfe = float(design.simulate("passive").tfe)
    limit = design.suspension.travel_limit
    e = design.excitation
    print(
        f"{design.name}, {args.system}: {e.duration:g} s at {e.fs:g} Hz, travel limit "
        f"{limit * 1e3:g} mm, passive TFE {passive_tfe:.4f}"
    )

    wb = _in_child(_workbench_side, args.design, args.system, passive_tfe)
    _stderr(f"workbench: HV {wb['hypervolume']:.5f} in {wb['seconds']:.1f} s")
    if not wb["hypervolume"] > 0:
        print(f"the workbench's {args.system} front has no optimal point: nothing to compare")
        return 1
    mine = np.concatenate(_gain_scaling(design, args.system))
    if not np.allclose(mine, np.concatenate([np.array(v) for v in wb["scaling"]]), rtol=1e-12):
        raise SystemExit(f"NSGA-II's gain scaling {mine} differs from the workbench's")
    ga = _in_child(
        _nsga2_side,
        args.design,
        args.system,
        passive_tfe,
        wb["points"],
        args.pop,
        args.max_gen,
        args.seed,
    )
    _report(wb, ga, args, passive_tfe, limit)
    if args.json:
        Path(args.json).write_text(
            json.dumps({"system": args.system, "workbench": wb, "nsga2": ga}, indent=1)
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
