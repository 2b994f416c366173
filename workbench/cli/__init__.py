"""Command line of the workbench: argument parsing only, no science.

Every command is a call into the Python API. With ``--json`` a command prints exactly
one JSON object on stdout and nothing else; progress and logs go to stderr. A user
mistake (a wrong file, key, unit or value) prints one line naming it and exits with
2, a solver failure exits with 1; neither prints a traceback.

One module per command (:mod:`~workbench.cli.evaluate`, :mod:`~workbench.cli.pareto`,
:mod:`~workbench.cli.compare`, :mod:`~workbench.cli.run`, :mod:`~workbench.cli.export`,
:mod:`~workbench.cli.sweep`, :mod:`~workbench.cli.identify`, :mod:`~workbench.cli.limit`),
each with its ``add_parser`` and its ``cmd_*``; what they share is in :mod:`~workbench.cli.common`.
"""

from __future__ import annotations

import argparse

from workbench.cli import compare, evaluate, export, identify, limit, pareto, run, sweep
from workbench.cli.common import print_json, run_command, setup_logging
from workbench.cli.run import DEFAULT_DESIGN

__all__ = ["main", "build_parser", "DEFAULT_DESIGN", "print_json"]

#: The commands in the order ``workbench --help`` lists them.
COMMANDS = (evaluate, pareto, compare, run, export, sweep, identify, limit)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``workbench`` command.

    Returns
    -------
    argparse.ArgumentParser
        The parser, with one subcommand per module of :data:`COMMANDS`.
    """
    parser = argparse.ArgumentParser(
        prog="workbench",
        description="Design semi-active and active seat suspensions: ISO 2631-1 evaluation, "
        "actuator identification, Pareto fronts.",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``workbench`` command; returns the exit code.

    Parameters
    ----------
    argv
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 done, 1 a solver failure or a failed check, 2 a user mistake,
        130 interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    setup_logging(args.quiet)
    return run_command(args)
