"""``workbench evaluate``: simulate a design and print TFE and travel."""

from __future__ import annotations

import argparse
import contextlib
import csv
import math
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.cli.common import log, output_lock, print_json, table
from workbench.controller import check_gains, parse_gains
from workbench.errors import InputError
from workbench.report import write_evaluation, write_gain_table
from workbench.studies import SYSTEMS, load_design

__all__ = ["add_parser", "cmd_evaluate", "read_gains_file"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``workbench evaluate`` on the CLI's subparsers.

    Parameters
    ----------
    sub
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``evaluate`` subparser.
    """
    p = sub.add_parser("evaluate", help="simulate a design and print TFE and travel")
    p.add_argument("design", help="design study (TOML)")
    p.add_argument("--system", default="passive", help="system to evaluate (default: passive)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--out", help="also write time series, summary.json and figures here")
    p.add_argument("--gains", help="K1,K2: gains of the controlled system (N/m, N s/m)")
    p.add_argument(
        "--gains-file",
        help="CSV with a column per controller parameter (k1, k2 for the default): "
        "evaluate every row",
    )
    p.set_defaults(func=cmd_evaluate)
    return p


def read_gains_file(
    path: Path, names: tuple[str, ...] = ("k1", "k2"), units: dict[str, str] | None = None
) -> list[tuple[float, ...]]:
    """The parameter rows of a CSV file with a column per name (default ``k1`` in N/m and
    ``k2`` in N s/m; other columns are ignored).

    Parameters
    ----------
    path
        The CSV file.
    names
        The controller's parameters (:mod:`workbench.controller_structure`), in order.
    units
        ``{name: unit}`` for the messages (default eq. 4.14's).

    Returns
    -------
    list of tuple
        The values per row in ``names`` order; the default pair checked
        (:func:`workbench.controller.check_gains`).

    Raises
    ------
    InputError
        A missing file or a folder, a malformed table, a missing column, a value that
        is not a finite number, no rows.
    """
    if path.is_dir():
        raise InputError(f"gains file {path} is a folder; expected a CSV file")
    if not path.is_file():
        raise InputError(f"gains file {path} does not exist")
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(f"not a CSV table: {err}", str(path)) from None
    if rows:  # every row as many fields as the header: no field may shift into another
        width = len(rows[0])
        for i, row in enumerate(rows[1:], start=2):
            if row and len(row) != width:
                raise InputError(
                    f"line {i}: {len(row)} fields, the header {rows[0]} has {width}", str(path)
                )
    try:
        frame = pd.read_csv(path, index_col=False)
    except (ValueError, pd.errors.ParserError) as err:
        raise InputError(f"not a CSV table: {err}", str(path)) from None
    names = tuple(names)
    default = names == ("k1", "k2")
    units = units or {"k1": "N/m", "k2": "N s/m"}
    missing = [c for c in names if c not in frame.columns]
    if missing:
        expected = ", ".join(f"{n} ({units.get(n, '')})".replace(" ()", "") for n in names)
        raise InputError(
            f"missing column(s) {missing}; expected columns {expected}, "
            f"found {list(frame.columns)}",
            str(path),
        )
    values = frame[list(names)].apply(pd.to_numeric, errors="coerce")
    bad = values.index[values.isna().any(axis=1) | ~values.abs().lt(math.inf).all(axis=1)]
    if len(bad):
        what = "k1 and k2" if default else ", ".join(names)
        raise InputError(f"line {int(bad[0]) + 2}: {what} must be finite numbers", str(path))
    if values.empty:
        raise InputError(
            "no gain pairs in the file" if default else "no rows in the file", str(path)
        )
    rows = [tuple(float(v) for v in row) for row in values.itertuples(index=False)]
    if default:
        for i, pair in enumerate(rows, start=2):
            check_gains(pair, f"{path}: line {i}")
    return rows


def cmd_evaluate(args: argparse.Namespace) -> int:
    """``workbench evaluate DESIGN``: one system, at given gains or a file of gain pairs.

    Parameters
    ----------
    args
        The parsed ``evaluate`` arguments.

    Returns
    -------
    int
        0.
    """
    if args.system not in SYSTEMS:
        raise InputError(f"--system {args.system!r} is not one of {list(SYSTEMS)}")
    if args.gains and args.gains_file:
        raise InputError("give --gains or --gains-file, not both")
    design = load_design(args.design)
    if args.system != "passive":
        design.system(args.system)  # the design has that system's section
    lock = output_lock(Path(args.out)) if args.out else contextlib.nullcontext()
    with lock:
        return _evaluate(args, design)


def _evaluate(args: argparse.Namespace, design: Any) -> int:
    """The evaluation under the output folder's lock (if any)."""
    if args.system == "passive" and (args.gains or args.gains_file):
        raise InputError("the passive seat has no controller: --gains needs a controlled system")
    if args.system != "passive" and not (args.gains or args.gains_file):
        raise InputError(f"system {args.system!r} needs --gains=K1,K2 or --gains-file F.csv")
    if args.gains_file:
        return _evaluate_file(args, design)
    if args.system != "passive":
        structure = design.system(args.system).controller
        if not structure.is_default:
            raise InputError(
                f"--gains=K1,K2 is for the default controller (deflection, seat_velocity); "
                f"system {args.system!r} feeds back {list(structure.signals)}: give "
                f"--gains-file F.csv with columns {list(structure.parameter_names)}"
            )
    gains = parse_gains(args.gains) if args.gains else (0.0, 0.0)
    log.info("evaluating %s, system %s", design.name, args.system)
    if args.system == "passive":
        sim = design.simulate("passive")
        summary = {"design": design.name} | sim.summary(design.suspension.travel_kind)
        warning = design.travel_warning(summary)
        if warning:
            log.warning("warning: %s", warning)
    else:
        evaluator = design.gain_evaluator(args.system)
        ev = evaluator(*gains, margins=True)
        sim = evaluator.simulate(*gains) if ev.status != "unstable" else None
        summary = {"design": design.name, "system": args.system} | ev.to_json()
        if sim is not None:
            extra = sim.summary(design.suspension.travel_kind)
            summary |= {
                k: extra[k]
                for k in ("aw_seat", "aw_base", "vdv_seat", "weighting", "anchors", "travel_kind")
            }
    if args.out and sim is not None:
        out = write_evaluation(design, sim, Path(args.out))
        log.info("wrote time series, summary.json and figures to %s", out)
    if args.json:
        print_json(summary)
    else:
        _print_summary(args, design, gains, summary)
    return 0


def _evaluate_file(args: argparse.Namespace, design: Any) -> int:
    """``--gains-file``: every row of the file, one line (or JSON entry) each."""
    structure = design.system(args.system).controller
    names = structure.parameter_names
    pairs = read_gains_file(Path(args.gains_file), names, structure.units())
    evaluator = design.gain_evaluator(args.system)
    results = []
    for i, theta in enumerate(pairs, start=1):
        ev = evaluator(*theta)
        results.append(ev.to_json())
        shown = ", ".join(f"{n} {v:.4g}" for n, v in zip(names, theta, strict=True))
        log.info("  %d/%d %s: %s", i, len(pairs), shown, ev.status)
    doc = {"design": design.name, "system": args.system, "results": results}
    if not structure.is_default:
        doc["controller"] = structure.describe()
        doc["parameters"] = list(names)
    if args.out:
        log.info("wrote %s", write_gain_table(doc, Path(args.out)))
    if args.json:
        print_json(doc)
    else:
        print(f"{design.name}: {args.system}, {len(results)} gain pairs")
        for r in results:
            tfe = "-" if r["tfe"] is None else f"{r['tfe']:.3f}"
            tr = "-" if r["travel"] is None else f"{r['travel'] * 1e3:.2f} mm"
            if structure.is_default:
                head = f"k1 {r['k1']:>10.0f}  k2 {r['k2']:>9.0f}"
            else:
                head = "  ".join(f"{n} {v:.4g}" for n, v in r["parameters"].items())
            print(f"  {head}  TFE {tfe:>6}  travel {tr:>9}  {r['status']}")
    return 0


def _print_summary(
    args: argparse.Namespace, design: Any, gains: tuple[float, float], summary: dict[str, Any]
) -> None:
    """The text form of one evaluation: a header line and a table."""
    print(
        f"{design.name}: {args.system} seat ({design.weighting}, "
        f"{design.body.anchors} anchors)"
        + (f", k1 {gains[0]:g} N/m, k2 {gains[1]:g} N s/m" if args.system != "passive" else "")
    )
    if summary.get("tfe") is None:
        print(f"status: {summary.get('status')} (no metrics)")
        return
    rows = [
        ("TFE", f"{summary['tfe']:.3f}"),
        ("travel max", f"{summary['travel_max'] * 1e3:.2f} mm"),
        ("travel rms", f"{summary['travel_rms'] * 1e3:.2f} mm"),
        ("end-stop contacts", str(summary["end_stop_contacts"])),
    ]
    if "status" in summary:
        rows.append(("status", str(summary["status"])))
    if "aw_seat" in summary:
        rows.insert(
            3, ("a_w seat / base", f"{summary['aw_seat']:.3f} / {summary['aw_base']:.3f} m/s²")
        )
    print(table(rows))
