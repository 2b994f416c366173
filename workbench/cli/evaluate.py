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
    p.add_argument("--gains-file", help="CSV with columns k1, k2: evaluate every pair")
    p.set_defaults(func=cmd_evaluate)
    return p


def read_gains_file(path: Path) -> list[tuple[float, float]]:
    """The gain pairs of a CSV file with columns ``k1`` (N/m) and ``k2`` (N s/m).

    Parameters
    ----------
    path
        The CSV file.

    Returns
    -------
    list of tuple
        (k1 N/m, k2 N s/m) per row, each checked (:func:`workbench.controller.check_gains`).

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
    missing = [c for c in ("k1", "k2") if c not in frame.columns]
    if missing:
        raise InputError(
            f"missing column(s) {missing}; expected columns k1 (N/m) and k2 (N s/m), "
            f"found {list(frame.columns)}",
            str(path),
        )
    values = frame[["k1", "k2"]].apply(pd.to_numeric, errors="coerce")
    bad = values.index[values.isna().any(axis=1) | ~values.abs().lt(math.inf).all(axis=1)]
    if len(bad):
        raise InputError(f"line {int(bad[0]) + 2}: k1 and k2 must be finite numbers", str(path))
    if values.empty:
        raise InputError("no gain pairs in the file", str(path))
    pairs = [(float(a), float(b)) for a, b in values.itertuples(index=False)]
    for i, pair in enumerate(pairs, start=2):
        check_gains(pair, f"{path}: line {i}")
    return pairs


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
    """``--gains-file``: every gain pair of the file, one line (or JSON entry) each."""
    pairs = read_gains_file(Path(args.gains_file))
    evaluator = design.gain_evaluator(args.system)
    results = []
    for i, (k1, k2) in enumerate(pairs, start=1):
        ev = evaluator(k1, k2)
        results.append(ev.to_json())
        log.info("  %d/%d k1 %.0f, k2 %.0f: %s", i, len(pairs), k1, k2, ev.status)
    doc = {"design": design.name, "system": args.system, "results": results}
    if args.out:
        log.info("wrote %s", write_gain_table(doc, Path(args.out)))
    if args.json:
        print_json(doc)
    else:
        print(f"{design.name}: {args.system}, {len(results)} gain pairs")
        for r in results:
            tfe = "-" if r["tfe"] is None else f"{r['tfe']:.3f}"
            tr = "-" if r["travel"] is None else f"{r['travel'] * 1e3:.2f} mm"
            print(
                f"  k1 {r['k1']:>10.0f}  k2 {r['k2']:>9.0f}  TFE {tfe:>6}  travel {tr:>9}"
                f"  {r['status']}"
            )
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
