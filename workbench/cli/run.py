"""``workbench run``: the whole chain for a design (default: the bundled study)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from workbench.cli.common import REPO, output_lock, print_json
from workbench.cli.compare import add_limit_arguments, limit_settings
from workbench.errors import InputError
from workbench.pipeline import run_design
from workbench.studies import load_design

__all__ = ["DEFAULT_DESIGN", "add_parser", "cmd_run", "default_design"]

#: The bundled default study, relative to the working folder or the checkout.
DEFAULT_DESIGN = Path("designs") / "seat_x_AT1x.toml"


def default_design() -> Path:
    """The bundled default study: ``designs/seat_x_AT1x.toml`` of this checkout.

    Returns
    -------
    pathlib.Path
        The file under the working folder where there is one, else the checkout's.
    """
    here = Path.cwd() / DEFAULT_DESIGN
    return here if here.is_file() else REPO / DEFAULT_DESIGN


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``workbench run`` on the CLI's subparsers.

    Parameters
    ----------
    sub
        What ``ArgumentParser.add_subparsers`` returned.

    Returns
    -------
    argparse.ArgumentParser
        The ``run`` subparser.
    """
    p = sub.add_parser("run", help="the whole chain for a design (default: the bundled study)")
    p.add_argument("design", nargs="?", help=f"design study (default: {DEFAULT_DESIGN})")
    p.add_argument("--out", help="output folder (default: results/<design>/)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument(
        "--refit",
        action="store_true",
        help="identify the design's actuators afresh from the measured data (their studies in "
        "identification/) and use those fits for this run only (written to <out>/refit/)",
    )
    p.add_argument(
        "--data-root", help="with --refit: folder of the measured data (default: the studies')"
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue each front from the points already in --out's points_<system>.jsonl "
        "(a front without a points file of this design and settings is traced afresh)",
    )
    add_limit_arguments(p)
    p.set_defaults(func=cmd_run)
    return p


def cmd_run(args: argparse.Namespace) -> int:
    """``workbench run [DESIGN]``: evaluation, fronts, comparison and report.

    Parameters
    ----------
    args
        The parsed ``run`` arguments.

    Returns
    -------
    int
        0.
    """
    path = Path(args.design) if args.design else default_design()
    design = load_design(path)
    out = Path(args.out) if args.out else Path("results") / design.name
    data_root = Path(args.data_root) if args.data_root else None
    if data_root is not None and not args.refit:
        raise InputError("--data-root is for --refit (the measured data of a fresh fit)")
    limit = limit_settings(args, design)
    with output_lock(out):  # one lock for the run: its worker processes write under it
        result = run_design(
            design, out, refit=args.refit, data_root=data_root, limit=limit, resume=args.resume
        )
    if args.json:
        print_json(result)
    else:
        print(f"report: {out / 'report.md'}")
    return 0
