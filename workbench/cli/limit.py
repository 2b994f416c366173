"""``workbench limit``: the limit of performance of a system over the travel limit ε."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.cli.common import log, output_lock, print_json
from workbench.errors import InputError
from workbench.limit import TRANSCRIPTIONS, StudyLimit, trace_limit_front
from workbench.limit.figure import limit_front_figure
from workbench.limit.parallel import default_workers
from workbench.limit.study import DEFAULT_OVERLAP_S
from workbench.outputs import save_figure, write_csv, write_json
from workbench.studies import SYSTEMS, load_design

__all__ = ["add_parser", "cmd_limit", "DEFAULT_WINDOW_S", "ESTIMATE_EVALUATED_S", "KINDS"]

#: Default window, s: the first 20 s of the record (10 s evaluated after a 10 s warm-up;
#: on AT1x about 20 s and 0.6 GB a point, benchmarks/README.md).
DEFAULT_WINDOW_S = 20.0
#: With ``--kind estimate|both`` the default window is the warm-up plus this many s
#: evaluated (the estimate's NLP is far larger than the QP; docs/science.md §12).
ESTIMATE_EVALUATED_S = 2.0
#: QPs of at least this many plant samples are solved in worker processes by default (a
#: spawned worker costs seconds of imports; a smaller QP takes less) ...
PARALLEL_SAMPLES = 5000
#: ... and of at most this many (a 30 000-sample QP peaks at about 1.4 GB a worker; a
#: longer window without ``--segment`` is solved one QP at a time).
PARALLEL_MAX_SAMPLES = 30000
#: ``--kind``: the bound, the estimate (the element's own model) or both.
KINDS = {"bound": ("bound",), "estimate": ("estimate",), "both": ("bound", "estimate")}


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``workbench limit`` on the CLI's subparsers.

    Parameters
    ----------
    sub
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``limit`` subparser.
    """
    p = sub.add_parser("limit", help="the limit of performance: the bound over the travel limit")
    p.add_argument("design", help="design study (TOML)")
    p.add_argument("--system", required=True, help="a system with an element")
    p.add_argument("--points", type=int, default=10, help="points of the front (default 10)")
    p.add_argument(
        "--window",
        type=float,
        default=None,
        help=f"window: the first S seconds of the record (default {DEFAULT_WINDOW_S:g}; with "
        f"--kind estimate or both the warm-up + {ESTIMATE_EVALUATED_S:g})",
    )
    p.add_argument(
        "--kind",
        default="bound",
        choices=list(KINDS),
        help="bound (default), estimate (the element's own model, several starts) or both",
    )
    p.add_argument(
        "--starts", type=int, default=3, help="starts of each estimate point (default 3)"
    )
    p.add_argument(
        "--iterations",
        type=int,
        default=100,
        help="Ipopt iterations per start of the estimate (default 100)",
    )
    p.add_argument(
        "--solver",
        default="cvxpy",
        choices=["cvxpy", *TRANSCRIPTIONS],
        help="cvxpy (Clarabel, default) or Ipopt with a transcription",
    )
    p.add_argument(
        "--segment",
        type=float,
        default=None,
        help="solve the bound in segments of S counted seconds, each with a free start and "
        "an overlap: a bound of the whole window in one segment's memory (default: one QP)",
    )
    p.add_argument(
        "--overlap",
        type=float,
        default=DEFAULT_OVERLAP_S,
        help=f"segments' overlap on either side, s (default {DEFAULT_OVERLAP_S:g})",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes for the bound's points and segments (default: the machine's "
        f"cores for QPs of {PARALLEL_SAMPLES}-{PARALLEL_MAX_SAMPLES} plant samples, else 1)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", help="also write limit_<system>.csv/.json and a figure here")
    p.set_defaults(func=cmd_limit)
    return p


def cmd_limit(args: argparse.Namespace) -> int:
    """``workbench limit DESIGN --system S``: the bound at ``--points`` values of ε.

    Parameters
    ----------
    args
        The parsed ``limit`` arguments.

    Returns
    -------
    int
        0.
    """
    if args.system not in SYSTEMS:
        raise InputError(f"--system {args.system!r} is not one of {list(SYSTEMS)}")
    if args.system == "passive":
        raise InputError("--system 'passive' has no control element: the limit needs one")
    for name, value, least in (
        ("--points", args.points, 2),
        ("--starts", args.starts, 1),
        ("--iterations", args.iterations, 1),
        ("--workers", 1 if args.workers is None else args.workers, 1),
    ):
        if value < least:
            raise InputError(f"{name} {value}: expected at least {least}")
    design = load_design(args.design)
    kinds = KINDS[args.kind]
    window = args.window
    if window is None:
        estimating = "estimate" in kinds
        window = design.excitation.transient + ESTIMATE_EVALUATED_S if estimating else None
        window = DEFAULT_WINDOW_S if window is None else window
    if args.segment is not None and args.solver != "cvxpy":
        raise InputError(f"--segment is solved by cvxpy only, not --solver {args.solver}")
    if args.segment is not None and "estimate" in kinds:
        raise InputError(f"--segment is for the bound; --kind {args.kind} solves the estimate")
    if args.segment is None and args.overlap != DEFAULT_OVERLAP_S:
        raise InputError("--overlap is for --segment (the segments' overlap)")
    study = StudyLimit(
        design,
        args.system,
        window,
        starts=args.starts,
        iterations=args.iterations,
        segment=args.segment,
        overlap=args.overlap,
    )
    largest = (
        study.window.n
        if args.segment is None
        else round((args.segment + 2 * args.overlap) * study.window.fs)
    )
    if args.workers is not None:
        study.workers = args.workers
    elif PARALLEL_SAMPLES <= min(study.window.n, largest) <= PARALLEL_MAX_SAMPLES:
        study.workers = default_workers()  # a spawned worker pays its imports back
    if "estimate" in kinds:
        study.estimate()  # refuses an element of affine dynamics before any solve
    lock = output_lock(Path(args.out)) if args.out else contextlib.nullcontext()
    with lock:
        log.info(
            "limit of %s, system %s, window %.1f s (%s)%s, %d worker(s)",
            design.name,
            args.system,
            study.window.length,
            study.relaxation,
            "" if args.segment is None else f", segments of {args.segment:g} s",
            study.workers,
        )
        front = trace_limit_front(study, args.points, args.solver, log.info, kinds)
        doc = front.to_json()
        if args.out:
            _write(front, doc, Path(args.out))
        if args.json:
            print_json(doc)
        else:
            _print(doc)
    return 0


def _print(doc: dict[str, Any]) -> None:
    """The text form: one line per point."""
    kinds = sorted({p["kind"] for p in doc["points"]})
    print(f"{doc['system']}: limit ({', '.join(kinds)}) over a {doc['window_s']:g} s window")
    print(f"{'No.':>4} {'epsilon, mm':>12} {'TFE':>8} {'travel, mm':>11}  status  kind")
    for p in doc["points"]:
        tfe = "-" if p["tfe"] is None else f"{p['tfe']:.4f}"
        tr = "-" if p["travel"] is None else f"{p['travel'] * 1e3:.3f}"
        print(
            f"{p['point']:>4} {p['epsilon'] * 1e3:>12.3f} {tfe:>8} {tr:>11}  "
            f"{p['status']}  {p['kind']}"
        )


def _write(front: Any, doc: dict[str, Any], out: Path) -> None:
    """limit_<system>.csv, .json and .png (TFE against travel) in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    stem = f"limit_{front.system}"
    frame = pd.DataFrame(doc["points"])
    write_csv(frame, out / f"{stem}.csv", index=False)
    write_json(out / f"{stem}.json", doc | {"info": front.info, "seconds": front.seconds})
    save_figure(limit_front_figure(doc), out / f"{stem}.png")
    log.info("wrote %s.csv, .json and .png to %s", stem, out)
