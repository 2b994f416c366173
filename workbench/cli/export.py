"""``workbench export``: write a designed controller as C for a real-time target."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from workbench.cli.common import log, output_lock, print_json
from workbench.cli.evaluate import read_gains_file
from workbench.controller import parse_gains
from workbench.errors import InputError
from workbench.export import DEFAULT_VELOCITY_MAX, export_controller
from workbench.studies import load_design

__all__ = ["add_parser", "cmd_export"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``workbench export`` on the CLI's subparsers (``set_defaults(func=cmd_export)``).

    Parameters
    ----------
    subparsers
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``export`` subparser.
    """
    p = subparsers.add_parser("export", help="write a designed controller as C for a target")
    p.add_argument("design", help="design study (TOML)")
    p.add_argument("--system", required=True, help="semi-active, active or ideal")
    p.add_argument("--point", type=int, help="point N (1-based) of the stored front")
    p.add_argument(
        "--gains",
        help="K1,K2: the gains instead of a front point, N/m and N s/m (write --gains=K1,K2)",
    )
    p.add_argument(
        "--gains-file",
        help="CSV of one row with a column per controller parameter, instead of a front "
        "point (any controller structure)",
    )
    p.add_argument("--front", help="front file (default: results/<design>/pareto_<system>.json)")
    p.add_argument("--out", help="output folder (default: results/<design>/export_<system>/)")
    p.add_argument(
        "--rate",
        type=float,
        help="sample rate, Hz: the design's [loop] rate, the only one accepted (default)",
    )
    p.add_argument(
        "--max-velocity",
        type=float,
        default=DEFAULT_VELOCITY_MAX,
        help=f"stroke velocity the element observer resolves, m/s (default {DEFAULT_VELOCITY_MAX})",
    )
    p.add_argument("--prefix", help="prefix of the C symbols and files (a C identifier)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_export)
    return p


def cmd_export(args: argparse.Namespace) -> int:
    """``workbench export``: write the C controller of a design point (see :mod:`workbench.export`).

    Parameters
    ----------
    args
        The parsed ``export`` arguments.

    Returns
    -------
    int
        0.
    """
    design = load_design(args.design)
    if args.system == "passive":
        raise InputError(
            "the passive seat has no controller to export: --system must be semi-active, "
            "active or ideal"
        )
    given = [a for a in (args.point, args.gains, args.gains_file) if a is not None]
    if len(given) != 1:
        raise InputError(
            "give exactly one of --point N (a point of the stored front), --gains or --gains-file"
        )
    structure = design.system(args.system).controller
    if args.gains is not None and not structure.is_default:
        raise InputError(
            f"--gains=K1,K2 is for the default controller (deflection, seat_velocity); system "
            f"{args.system!r} feeds back {list(structure.signals)}: give --point N or "
            f"--gains-file F.csv with columns {list(structure.parameter_names)}"
        )
    gains = parse_gains(args.gains) if args.gains is not None else None
    if args.gains_file is not None:
        rows = read_gains_file(Path(args.gains_file), structure.parameter_names, structure.units())
        if len(rows) != 1:
            raise InputError(f"{len(rows)} rows; an export takes one design", args.gains_file)
        gains = rows[0]
    if args.rate is not None and not (math.isfinite(args.rate) and args.rate > 0):
        raise InputError(f"--rate {args.rate}: expected a positive rate in Hz")
    out = Path(args.out) if args.out else Path("results") / design.name / f"export_{args.system}"
    log.info("exporting %s, system %s, to %s", design.name, args.system, out)
    with output_lock(out):
        result = export_controller(
            design,
            args.system,
            out,
            gains=gains,
            point=args.point,
            front=args.front,
            rate_hz=args.rate,
            velocity_max=args.max_velocity,
            prefix=args.prefix,
        )
    if args.json:
        print_json(result.to_json())
    else:
        src = f"point {result.point}" if result.point is not None else "gains given"
        if structure.is_default:
            shown = f"k1 {result.gains[0]:g} N/m, k2 {result.gains[1]:g} N s/m"
        else:
            shown = ", ".join(f"{n} {v:g}" for n, v in zip(result.names, result.gains, strict=True))
        print(
            f"{result.design}: {result.system} controller ({src}), {shown}, {result.rate_hz:g} Hz"
        )
        print("  in:  " + ", ".join(f"{s.name} [{s.unit}]" for s in result.measurements))
        print(
            "  out: "
            + ", ".join(
                f"{s.name} [{s.unit}] in [{s.lower:g}, {s.upper:g}]" for s in result.commands
            )
        )
        print(f"files: {result.directory} ({', '.join(result.files)})")
    return 0
