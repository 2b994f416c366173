"""``workbench compare``: passive, semi-active, active and LQ side by side (Table 1)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from workbench.cli.common import log, output_lock, print_json
from workbench.cli.limit import DEFAULT_WINDOW_S, ESTIMATE_EVALUATED_S
from workbench.compare import write_run_report
from workbench.errors import InputError
from workbench.limit import TRANSCRIPTIONS
from workbench.limit_comparison import LimitSettings
from workbench.pipeline import stored_or_traced_fronts
from workbench.studies import load_design

__all__ = ["add_parser", "cmd_compare", "add_limit_arguments", "limit_settings"]

#: The limit's default window, s (as ``workbench limit``).
LIMIT_WINDOW_S = DEFAULT_WINDOW_S


def add_limit_arguments(p: argparse.ArgumentParser) -> None:
    """``--limit`` and its settings, for ``compare`` and ``run``.

    Parameters
    ----------
    p
        The command's parser.
    """
    p.add_argument(
        "--limit",
        action="store_true",
        help="also each system's limit of performance (bound) beside its front, on a window "
        "(minutes a system)",
    )
    p.add_argument(
        "--limit-window",
        type=float,
        default=None,
        help=f"with --limit: the first S seconds of the record (default {LIMIT_WINDOW_S:g}; "
        f"with --limit-kind both the warm-up + {ESTIMATE_EVALUATED_S:g})",
    )
    p.add_argument(
        "--limit-kind",
        default="bound",
        choices=["bound", "both"],
        help="with --limit: the bound (default), or also the estimate on the element's own "
        "model for the semi-active and active seats (minutes a point)",
    )
    p.add_argument(
        "--limit-starts",
        type=int,
        default=2,
        help="with --limit-kind both: starts of each estimate point (default 2)",
    )
    p.add_argument(
        "--limit-points", type=int, default=10, help="with --limit: points of each limit front"
    )
    p.add_argument(
        "--limit-solver",
        default="cvxpy",
        choices=["cvxpy", *TRANSCRIPTIONS],
        help="with --limit: cvxpy (default) or Ipopt with a transcription",
    )


def limit_settings(args: argparse.Namespace, design: Any) -> LimitSettings | None:
    """The limit's settings from the arguments, checked against the record; ``None``
    without ``--limit`` (a ``--limit-*`` option without it is refused).

    Parameters
    ----------
    args
        The parsed arguments.
    design
        The loaded study.
    """
    defaults = (
        ("window", None),
        ("points", 10),
        ("solver", "cvxpy"),
        ("kind", "bound"),
        ("starts", 2),
    )
    given = [f"--limit-{n}" for n, d in defaults if getattr(args, f"limit_{n}") != d]
    if not args.limit:
        if given:
            raise InputError(f"{', '.join(given)} is for --limit")
        return None
    if args.limit_starts != 2 and args.limit_kind != "both":
        raise InputError("--limit-starts is for --limit-kind both (the estimate's starts)")
    if args.limit_starts < 1:
        raise InputError(f"--limit-starts {args.limit_starts}: expected at least 1")
    window = args.limit_window
    if window is None:
        both = args.limit_kind == "both"
        window = design.excitation.transient + ESTIMATE_EVALUATED_S if both else LIMIT_WINDOW_S
    settings = LimitSettings(
        window, args.limit_points, args.limit_solver, args.limit_kind, args.limit_starts
    )
    m = design.base_motion()
    settings.check(m.t.size / design.excitation.fs)
    return settings


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``workbench compare`` on the CLI's subparsers.

    Parameters
    ----------
    sub
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``compare`` subparser.
    """
    p = sub.add_parser("compare", help="passive, semi-active, active and LQ side by side")
    p.add_argument("design", help="design study (TOML)")
    p.add_argument("--point", type=int, help="front point to compare (default: the softest)")
    p.add_argument("--out", help="output folder (default: results/<design>/)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument(
        "--refresh", action="store_true", help="trace the fronts again even where stored ones exist"
    )
    add_limit_arguments(p)
    p.set_defaults(func=cmd_compare)
    return p


def cmd_compare(args: argparse.Namespace) -> int:
    """``workbench compare DESIGN``: the stored (or traced) fronts against the passive seat.

    Parameters
    ----------
    args
        The parsed ``compare`` arguments.

    Returns
    -------
    int
        0.
    """
    design = load_design(args.design)
    out = Path(args.out) if args.out else Path("results") / design.name
    if args.point is not None:  # refused before any front is traced
        counts = {s: spec.settings.points for s, spec in design.systems.items()}
        if args.point < 1 or any(args.point > n for n in counts.values()):
            raise InputError(
                f"--point {args.point}: the fronts have points 1..{min(counts.values())} "
                f"({', '.join(f'{s} {n}' for s, n in counts.items())})"
            )
    limit = limit_settings(args, design)  # refused before any front is traced
    with output_lock(out):
        passive = design.simulate("passive").summary(design.suspension.travel_kind)
        warning = design.travel_warning(passive)
        if warning:
            log.warning("warning: %s", warning)
        fronts = stored_or_traced_fronts(design, out, refresh=args.refresh)
        result = write_run_report(design, passive, fronts, out, point=args.point, limit=limit)
    log.info("report: %s", result["report"])
    if args.json:
        print_json({k: v for k, v in result.items() if k != "report"})
    else:
        print(f"{design.name}: Table 1 (travel {design.suspension.travel_kind} |q1 - qs|)")
        for name, r in result["systems"].items():
            at = ""
            k1 = r.get("k1")
            if "point" in r and k1 is not None and math.isfinite(k1):
                at = f"  point {r['point']}, k1 {r['k1']:.0f} N/m, k2 {r['k2']:.0f} N s/m"
            elif "point" in r:  # another controller structure: its parameters
                named = ", ".join(f"{n} {v:.4g}" for n, v in r.get("parameters", {}).items())
                at = f"  point {r['point']}, {named}"
            print(f"  {name:<12} TFE {r['tfe']:.3f}  travel {r['travel'] * 1e3:6.2f} mm{at}")
        for c in (c for r in result.get("limit", {}).values() for c in r["points"]):
            lim = "-" if c["tfe_limit"] is None else f"{c['tfe_limit']:.4f}"
            ratio = c["status"] if c["ratio"] is None else f"ratio {c['ratio']:.3f}"
            print(
                f"  limit {c['system']:<12} No. {c['point']:>2} on the window: travel "
                f"{c['travel_window'] * 1e3:6.2f} mm, TFE {c['tfe_controller_window']:.4f}, "
                f"{c['kind']} {lim}, {ratio}"
            )
        print(f"report: {result['report']}")
    return 0
