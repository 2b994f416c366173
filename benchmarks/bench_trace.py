"""The cheap trace's parts, each measured against the trace without it on the same front.

On ``designs/seat_x_AT1x.toml`` cut to a short window (``--duration``, default 8 s, 2 s
transient; same model and sample rate), one front per system and variant, each from a
freshly built problem (so no cache of an earlier trace helps), one start per anchor and
fall-back, one fresh record a point:

- **continuation** (:mod:`workbench.pareto.continuation`): ``off`` (every Ipopt solve
  from the primal start alone), ``corrections`` (each ε correction warm-started from the
  primal–dual answer of the one before; the default), ``points`` (also each point from
  its neighbours' multipliers); with the branch rule off, so that only this differs;
- **branch starts** (:meth:`workbench.pareto.tracer.EpsilonTracer._where_it_branches`):
  ``both`` (both warm starts at every point, random starts where both fail) against
  ``branch`` (the start from No. N and random starts only where the front may branch;
  the default); with the default continuation.

Printed per front: Ipopt iterations, model evaluations (the front's ``evaluations``:
NLP iterations + 1 per solve, exact evaluations, fresh records, the delay check), wall
time of the trace, and the largest relative TFE difference of any point to the first
variant's front (the tracer's tolerance is 0.2 %), with the travel check (every point's
exact travel ≤ its ε).

Run: ``python benchmarks/bench_trace.py [--systems ideal,semi-active,active]
[--duration 8] [--points 6]`` (about 2 min on 2 cores with the defaults).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from workbench.studies import load_design

REPO = Path(__file__).resolve().parents[1]
DESIGN = REPO / "designs" / "seat_x_AT1x.toml"
IDEAL_BOUNDS = {"k1_bounds": (-4e4, 2e4), "k2_bounds": (-1.5e4, 2e3)}  # as tests/test_pareto.py


def _front(design, system: str, points: int, continuation: str, branch: bool) -> dict:
    """One front of one variant, from a freshly built problem."""
    kw = IDEAL_BOUNDS if system == "ideal" else {}
    pb = design.pareto_problem(
        system, points=points, starts=1, spread_seeds=1, progress=lambda line: None, **kw
    )
    pb.continuation, pb.branch_starts = continuation, branch
    t0 = time.perf_counter()
    front = pb.trace(system)
    return {
        "seconds": time.perf_counter() - t0,
        "iterations": sum(p.nlp_iterations for p in front.points),
        "evaluations": front.evaluations,
        "tfe": [p.tfe for p in front.points],
        "travel_ok": all(p.travel <= p.epsilon for p in front.points),
        "branch": [p.branch for p in front.points],
    }


def _compare(rows: dict[str, dict]) -> None:
    """The largest relative TFE difference of each variant to the first one."""
    ref = next(iter(rows.values()))["tfe"]
    for row in rows.values():
        row["max_tfe_diff"] = max(abs(a - b) / b for a, b in zip(row["tfe"], ref, strict=True))


def main(argv: list[str] | None = None) -> int:
    """Measure the continuation and the branch rule on each system's short front.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--systems", default="ideal,semi-active,active")
    ap.add_argument("--duration", type=float, default=8.0, help="record window, s")
    ap.add_argument("--points", type=int, default=6)
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    args = ap.parse_args(argv)
    d = load_design(DESIGN)
    exc = replace(d.excitation, duration=args.duration, transient=min(2.0, args.duration / 4))
    d = replace(d, excitation=exc, _motion=None)
    print(f"load average at start: {os.getloadavg()[0]:.2f}", file=sys.stderr)
    out: dict[str, dict] = {}
    for system in args.systems.split(","):
        cont = {
            c: _front(d, system, args.points, c, False) for c in ("off", "corrections", "points")
        }
        branch = {
            "both": cont["corrections"],
            "branch": _front(d, system, args.points, "corrections", True),
        }
        _compare(cont)
        _compare(branch)
        out[system] = {"continuation": cont, "branch_starts": branch}
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"AT1x on {args.duration:g} s, {args.points} points, one start")
    print(
        f"{'system':<12}{'part':<15}{'variant':<13}{'iter':>6}{'evals':>7}{'s':>7}"
        "  max ΔTFE  ε kept"
    )
    for system, parts in out.items():
        for part, rows in parts.items():
            for name, r in rows.items():
                print(
                    f"{system:<12}{part:<15}{name:<13}{r['iterations']:>6}{r['evaluations']:>7}"
                    f"{r['seconds']:>7.1f}  {r['max_tfe_diff'] * 100:6.3f} %  {r['travel_ok']}"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
