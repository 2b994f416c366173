"""The robust front's scenarios: stacked side by side against one CasADi ``map``.

Issue 6, item 4. The semi-active AT1x seat (``designs/seat_x_AT1x.toml``, the UTFSM MR
damper) for occupants of 55, 75, 90 and 110 kg, on a shortened record (30 s, 5 s
transient) so that the benchmark takes minutes. Two measurements, each for the former
form (``evaluation="stacked"``: one ParetoProblem per scenario, each scenario's compiled
simulation called one after the other) and the map (``evaluation="map"``: one
parametric function of the occupant's plant parameters, ``f.map(S, "thread", 2)``):

1. What one NLP evaluation costs: TFE, KS travel and their Jacobians of every scenario
   at one gain pair (Ipopt's function and derivative call), best of ``--repeat`` at
   fresh gains, wall and CPU time; the map also with one thread (serial map).
2. The whole robust front (``--points`` points, ``--starts`` starts): build and trace
   time, Ipopt iterations, NLP evaluations, and the points of both.

Prints both times and the ratios, and the load average (other jobs on the 2 shared
cores slow everything and take the threads' second core).

Run: ``python benchmarks/bench_robust.py [--duration 30] [--points 4] [--no-front]``
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from workbench.robust import RobustProblem
from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]


def _problem(args: argparse.Namespace, evaluation: str, threads: int) -> RobustProblem:
    design = load_design(REPO / "designs" / "seat_x_AT1x.toml")
    e = replace(design.excitation, duration=args.duration, transient=args.transient)
    design = replace(design, excitation=e, _motion=None)
    return RobustProblem(
        design,
        args.system,
        tuple(args.masses),
        "worst",
        evaluation=evaluation,
        threads=threads,
        points=args.points,
        starts=args.starts,
        spread_seeds=0,
    )


def _evaluation_cost(problem: RobustProblem, repeat: int, rng: np.random.Generator):
    """Best wall and CPU time of one all-scenario metric evaluation with Jacobians, s."""
    best_wall = best_cpu = np.inf
    for _ in range(repeat):
        xi = rng.uniform(0.2, 0.8, 2)  # fresh gains: no cached answer
        t, c = time.perf_counter(), time.process_time()
        if problem.evaluation == "map":
            problem.scenario_metrics.values(xi)  # the NLP's callback: values and Jacobians together
        else:
            for p in problem.problems:
                p.shooting.values(xi)
        best_wall = min(best_wall, time.perf_counter() - t)
        best_cpu = min(best_cpu, time.process_time() - c)
    return best_wall, best_cpu


def _instrument(problem: RobustProblem) -> dict[str, float]:
    """Time (wall) the robust NLP's evaluations, the scenarios' own optima, the exact ones.

    The wrappers are instance attributes, which shadow the methods for every caller.
    """
    spent = {"robust NLP": 0.0, "own optima": 0.0, "exact (robust)": 0.0}
    inside_own = [False]

    def timed(fn, key, skip_in_own=False):
        def call(*args):
            t = time.perf_counter()
            try:
                return fn(*args)
            finally:
                if not (skip_in_own and inside_own[0]):
                    spent[key] += time.perf_counter() - t

        return call

    def own(fn):
        def call(*args):
            inside_own[0] = True
            t = time.perf_counter()
            try:
                return fn(*args)
            finally:
                inside_own[0] = False
                spent["own optima"] += time.perf_counter() - t

        return call

    if problem.scenario_metrics is not None:
        problem.scenario_metrics.fn = timed(problem.scenario_metrics.fn, "robust NLP")
    for p in problem.problems:
        if problem.scenario_metrics is None:  # stacked: they serve the robust NLP too
            p.shooting.fn = timed(p.shooting.fn, "robust NLP", skip_in_own=True)
        p.solve_point = own(p.solve_point)
    problem.evaluate = timed(problem.evaluate, "exact (robust)")
    return spent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="semi-active")
    parser.add_argument("--masses", type=float, nargs="+", default=[55.0, 75.0, 90.0, 110.0])
    parser.add_argument("--duration", type=float, default=30.0, help="record length, s")
    parser.add_argument("--transient", type=float, default=5.0, help="transient, s")
    parser.add_argument("--points", type=int, default=4)
    parser.add_argument("--starts", type=int, default=2)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--no-front", action="store_true", help="only the evaluation cost")
    args = parser.parse_args()
    print(
        f"{args.system}, occupants {args.masses} kg, {args.duration:g} s record; "
        f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"
    )
    sides = {
        "stacked": ("stacked", 1),
        "map, 1 thread": ("map", 1),
        f"map, {args.threads} threads": ("map", args.threads),
    }
    problems, build = {}, {}
    for label, (evaluation, threads) in sides.items():
        t0 = time.perf_counter()
        problems[label] = _problem(args, evaluation, threads)
        build[label] = time.perf_counter() - t0
        print(f"built {label}: {build[label]:.1f} s (compiles included)")
    # 1. One NLP evaluation: the sides in turn, several rounds, best of each.
    cost = {label: (np.inf, np.inf) for label in sides}
    for r in range(3):
        for label, problem in problems.items():
            w, c = _evaluation_cost(problem, args.repeat, np.random.default_rng(r))
            cost[label] = (min(cost[label][0], w), min(cost[label][1], c))
    base = cost["stacked"][0]
    print("one evaluation of every scenario's TFE, KS travel and Jacobians (best):")
    for label, (w, c) in cost.items():
        ratio = base / w
        print(f"  {label:>16}: {w * 1e3:7.1f} ms wall, {c * 1e3:7.1f} ms CPU; ratio {ratio:.2f}x")
    if args.no_front:
        return
    # 2. The whole front, stacked and the map with the threads.
    fronts = {}
    for label in ("stacked", f"map, {args.threads} threads"):
        problem = problems[label]
        spent = _instrument(problem)
        t0 = time.perf_counter()
        front = problem.trace()
        seconds = time.perf_counter() - t0
        iters = sum(p.nlp_iterations for p in front.points)
        calls = problem.scenario_metrics.calls if problem.scenario_metrics is not None else None
        own = sum(p.shooting.calls for p in problem.problems)
        fronts[label] = (front, seconds)
        print(
            f"{label}: trace {seconds:.1f} s, build {build[label]:.1f} s; {iters} Ipopt "
            f"iterations; evaluations: map {calls}, per-scenario callbacks {own}"
        )
        print(
            "    time in: "
            + ", ".join(f"{k} {v:.1f} s" for k, v in spent.items())
            + f", the rest (Ipopt, Python) {seconds - sum(spent.values()):.1f} s"
        )
        for p in front.points:
            print(
                f"    {p.point}: worst TFE {p.objective:.5f}, worst travel "
                f"{p.travel * 1e3:6.3f} mm, k1 {p.k1:9.1f} N/m, k2 {p.k2:8.1f} N s/m, "
                f"travels [{', '.join(f'{t * 1e3:.3f}' for t in p.travels)}] mm"
            )
    (fa, ta), (fb, tb) = fronts.values()
    diff = max(
        abs(p.objective - q.objective) / p.objective
        for p, q in zip(fa.points, fb.points, strict=True)
        if p.status == q.status == "optimal"
    )
    print(f"largest relative difference of the worst TFE, point by point: {diff:.2e}")
    print(f"trace ratio stacked / map: {ta / tb:.2f}x")
    print(f"load average after: {os.getloadavg()[0]:.2f} (others' work slows both)")


if __name__ == "__main__":
    main()
