"""Time and peak memory of the limit of performance (workbench.limit) on designs/seat_x_AT1x.toml.

Part 1: the ideal actuator's bound at one ε against the window length, cvxpy (Clarabel)
and Ipopt (multiple shooting, and collocation where asked) side by side, with the ratio
of their times. Part 2 (``--fronts``): the bound fronts of ideal, active and semi-active,
``--points`` each, on the default window of ``workbench limit``. Every case runs in its
own Python process, so that its peak resident memory (``resource.getrusage`` maxrss,
which counts the solvers' C allocations too) is its own.

    python benchmarks/bench_limit.py [--lengths 20,60,130] [--ipopt-lengths 20]
        [--epsilon 0.003] [--segment-lengths 130 --segment 20 --overlap 5]
        [--fronts] [--points 10] [--workers 2]

With ``--segment-lengths``, those windows are also solved as segments (``workbench limit
--segment``, :mod:`workbench.limit.segments`), their segments in ``--workers`` processes:
the bound of the whole window in one segment's memory, beside the single QP. Peak memory
is the largest of the case process and its workers.

Part 3 (``--check-fronts``): issue 19's check that every front point of every controller
on the three seat_x designs has TFE, on the limit's window and initial state, at or above
the bound at its travel: the stored fronts (``--results DIR``/<design>/pareto_<system>.json,
as ``workbench pareto`` or ``run`` writes them), each optimal point simulated in its loop on
the first ``--window`` s and the bound solved at exactly its window travel
(:func:`workbench.limit_comparison.check_front`); one line per point, then per system the
least ratio and No. 10's.

    python benchmarks/bench_limit.py --lengths "" --check-fronts [--window 20]
        [--results results] [--designs AT1x,AT2x,RV1x]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

from workbench.limit import StudyLimit, trace_limit_front
from workbench.limit_comparison import LIMIT_SYSTEMS, check_front
from workbench.pareto import Front
from workbench.studies import load_design

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "designs" / "seat_x_AT1x.toml"


def _case(
    kind: str,
    system: str,
    window: float,
    epsilon: float,
    solver: str,
    points: int,
    segment: float = 0.0,
    overlap: float = 5.0,
    workers: int = 1,
) -> dict:
    """One case in this process: its result, wall time (s) and peak RSS (MB)."""
    design = load_design(DESIGN)
    t0 = time.perf_counter()
    study = StudyLimit(
        design, system, window, segment=segment or None, overlap=overlap, workers=workers
    )
    if kind == "point":
        pt = study.solve(epsilon, solver)
        out = {"tfe": pt.tfe, "travel": pt.travel, "status": pt.status, "message": pt.message}
    else:
        front = trace_limit_front(study, points, solver)
        out = front.to_json()
    out["seconds"] = time.perf_counter() - t0
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    workers_rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out["maxrss_mb"] = max(own, workers_rss) / 1024
    return out


def _run(*args: str) -> dict:
    cmd = [sys.executable, __file__, "--case", *args]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode:
        return {"error": res.stderr.strip().splitlines()[-1:]}
    return json.loads(res.stdout.strip().splitlines()[-1])


def check_fronts(results: Path, designs: list[str], window: float) -> None:
    """Part 3: every stored controller front point against the bound at its window travel."""
    print(f"controller fronts against the bound, first {window:g} s of each record")
    print(
        "design | system | No. | travel on window mm | controller TFE | bound TFE | ratio | status"
    )
    summary = []
    for name in designs:
        design = load_design(ROOT / "designs" / f"seat_x_{name}.toml")
        for system in LIMIT_SYSTEMS:
            path = results / design.name / f"pareto_{system}.json"
            if not path.is_file():
                print(f"{name} | {system} | no stored front {path}")
                continue
            data = json.loads(path.read_text())
            if data.get("study", {}).get("digest") != design.digest():
                print(f"{name} | {system} | note: {path} was traced from another version")
            t0 = time.perf_counter()
            checks, _ = check_front(
                design, StudyLimit(design, system, window), Front.from_json(data)
            )
            for c in checks:
                lim = "-" if c.tfe_limit is None else f"{c.tfe_limit:.4f}"
                ratio = "-" if c.ratio is None else f"{c.ratio:.3f}"
                print(
                    f"{name} | {system} | {c.point} | {c.travel * 1e3:.2f} | "
                    f"{c.tfe_controller:.4f} | {lim} | {ratio} | {c.status} {c.note}",
                    flush=True,
                )
            ok = [c for c in checks if c.ratio is not None]
            last = max(checks, key=lambda c: c.point) if checks else None
            summary.append(
                (name, system, ok, last, all(c.above for c in ok), time.perf_counter() - t0)
            )
    print(
        "\ndesign | system | points compared | all at or above the bound | least ratio | "
        "No. N ratio | time s"
    )
    for name, system, ok, last, above, sec in summary:
        least = min((c.ratio for c in ok), default=float("nan"))
        lr = "-" if last is None or last.ratio is None else f"{last.ratio:.3f} (No. {last.point})"
        print(f"{name} | {system} | {len(ok)} | {above} | {least:.3f} | {lr} | {sec:.0f}")


def main() -> None:
    """Parse the arguments and print the tables."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lengths", default="20,60,130", help="window lengths, s")
    ap.add_argument("--ipopt-lengths", default="20", help="lengths Ipopt is run on, s")
    ap.add_argument("--collocation-lengths", default="", help="lengths collocation is run on")
    ap.add_argument("--epsilon", type=float, default=0.003, help="travel limit, m")
    ap.add_argument("--fronts", action="store_true", help="also the three fronts")
    ap.add_argument("--points", type=int, default=10)
    ap.add_argument("--window", type=float, default=20.0, help="the fronts' window, s")
    ap.add_argument("--check-fronts", action="store_true", help="part 3: fronts against the bound")
    ap.add_argument("--results", default=str(ROOT / "results"), help="the stored fronts' folder")
    ap.add_argument("--designs", default="AT1x,AT2x,RV1x", help="seat_x designs to check")
    ap.add_argument("--segment-lengths", default="", help="windows also solved in segments, s")
    ap.add_argument("--segment", type=float, default=20.0, help="segment length, s")
    ap.add_argument("--overlap", type=float, default=5.0, help="segments' overlap, s")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (segments, fronts)")
    ap.add_argument("--case", nargs=9, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        kind, system, window, eps, solver, points, seg, ov, wk = args.case
        res = _case(
            kind,
            system,
            float(window),
            float(eps),
            solver,
            int(points),
            float(seg),
            float(ov),
            int(wk),
        )
        print(json.dumps(res))
        return
    single = ("0", "5", "1")  # no segments, one process
    segmented = {float(x) for x in args.segment_lengths.split(",") if x}
    seg = (str(args.segment), str(args.overlap), str(args.workers))
    lengths = [float(x) for x in args.lengths.split(",") if x]
    ipopt = {float(x) for x in args.ipopt_lengths.split(",") if x}
    coll = {float(x) for x in args.collocation_lengths.split(",") if x}
    eps = args.epsilon
    print(f"ideal bound at epsilon {eps * 1e3:g} mm, seat_x_AT1x (first S s of the record)")
    print("window s | solver | TFE | travel mm | status | time s | peak MB | time / cvxpy")
    for length in lengths:
        base = _run("point", "ideal", str(length), str(eps), "cvxpy", "0", *single)
        rows = [("cvxpy", base)]
        if length in segmented:
            label = f"cvxpy, {args.segment:g} s segments, overlap {args.overlap:g} s"
            rows.append((label, _run("point", "ideal", str(length), str(eps), "cvxpy", "0", *seg)))
        for solver, which in (("multiple_shooting", ipopt), ("collocation", coll)):
            if length in which:
                r = _run("point", "ideal", str(length), str(eps), solver, "0", *single)
                rows.append((solver, r))
        for solver, r in rows:
            if "error" in r:
                print(f"{length:g} | {solver} | error {r['error']}")
                continue
            ratio = r["seconds"] / base["seconds"] if "seconds" in base else float("nan")
            tfe = "-" if r["tfe"] is None else f"{r['tfe']:.7f}"
            tr = "-" if r["travel"] is None else f"{r['travel'] * 1e3:.4f}"
            print(
                f"{length:g} | {solver} | {tfe} | {tr} | {r['status']} | {r['seconds']:.1f} | "
                f"{r['maxrss_mb']:.0f} | {ratio:.2f}"
            )
    if args.check_fronts:
        check_fronts(Path(args.results), [d for d in args.designs.split(",") if d], args.window)
    if not args.fronts:
        return
    print(
        f"\nbound fronts, {args.points} points, window {args.window:g} s, cvxpy, "
        f"{args.workers} worker(s)"
    )
    total = 0.0
    fronts = ("0", "5", str(args.workers))
    for system in ("ideal", "active", "semi-active"):
        r = _run("front", system, str(args.window), "0", "cvxpy", str(args.points), *fronts)
        if "error" in r:
            print(f"{system}: error {r['error']}")
            continue
        total += r["seconds"]
        ok = [p for p in r["points"] if p["status"] == "optimal"]
        print(
            f"{system}: {r['seconds']:.1f} s, peak {r['maxrss_mb']:.0f} MB, {len(ok)} optimal; "
            + ", ".join(f"{p['travel'] * 1e3:.2f} mm/{p['tfe']:.3f}" for p in ok)
        )
    print(f"all fronts: {total:.1f} s")


if __name__ == "__main__":
    main()
