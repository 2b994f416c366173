"""``workbench sweep``: run a design over variations (:mod:`workbench.sweep`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from workbench.cli.common import log, output_lock, print_json
from workbench.sweep import EXECUTORS, load_sweep, run_sweep

__all__ = ["add_parser", "cmd_sweep"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``workbench sweep`` on the CLI's subparsers (``set_defaults(func=cmd_sweep)``).

    Parameters
    ----------
    subparsers
        The object ``ArgumentParser.add_subparsers()`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``sweep`` subparser.
    """
    p = subparsers.add_parser(
        "sweep", help="run a design over variations (occupant mass, input, system, any key)"
    )
    p.add_argument("sweep", help="sweep file (TOML), e.g. designs/sweeps/occupants_AT1x.toml")
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        help="local: worker processes of this machine (default); dask: a Dask LocalCluster "
        "on 127.0.0.1 (or the cluster of --scheduler); serial: one job after another",
    )
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
    p.add_argument("--workers", type=int, help="worker processes (default: the machine's cores)")
    p.add_argument("--out", help="output folder (default: results/<sweep>/)")
    p.add_argument(
        "--retry-failed", action="store_true", help="run failed jobs again (default: keep them)"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args: argparse.Namespace) -> int:
    """The ``sweep`` command: run the sweep, print the summary; 1 if any job failed.

    Parameters
    ----------
    args
        Parsed arguments of :func:`add_parser`.

    Returns
    -------
    int
        0 when every job finished, 1 when some failed (recorded in ``failures.csv``).
    """
    sweep = load_sweep(args.sweep)
    executor = args.executor or ("dask" if args.scheduler else "local")
    out = Path(args.out) if args.out is not None else Path("results") / sweep.name
    with output_lock(out):  # one sweep per folder; its workers write under this lock
        result = run_sweep(
            sweep,
            out=out,
            executor=executor,
            workers=args.workers,
            scheduler=args.scheduler,
            retry_failed=args.retry_failed,
            progress=log.info,
        )
    if args.json:
        print_json(result.to_json())
    else:
        print(
            f"{result.name}: {result.jobs} {result.kind} jobs, {len(result.computed)} computed, "
            f"{len(result.reused)} already done, {len(result.failed)} failed"
        )
        for _key, label, reason in result.failed:
            print(f"  failed: {label}: {reason}")
        print(
            f"table: {result.files['table_csv']} (and .parquet), figure: {result.files['figure']}"
        )
    if result.failed:
        log.error(
            "%d of %d jobs failed (see %s)",
            len(result.failed),
            result.jobs,
            result.files["failures"],
        )
        return 1
    return 0
