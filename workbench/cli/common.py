"""What the commands share: the logger, JSON on stdout, the output lock, tables, errors.

Every command is a call into the Python API. With ``--json`` a command prints exactly
one JSON object on stdout and nothing else (:func:`print_json`); progress and logs go
to stderr (:data:`log`). A user mistake (a wrong file, key, unit or value) prints one
line naming it and exits with 2, a solver failure exits with 1; neither prints a
traceback (:func:`run_command`).
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError
from workbench.jsonsafe import json_text
from workbench.outputs import OutputLock

__all__ = ["log", "REPO", "print_json", "output_lock", "table", "setup_logging", "run_command"]

#: The workbench's logger: progress and warnings of the commands, on stderr.
log = logging.getLogger("workbench")
#: The checkout the package runs from (its ``designs/`` and ``data/``).
REPO = Path(__file__).resolve().parents[2]


def print_json(obj: dict[str, Any]) -> None:
    """The one JSON object of ``--json`` on stdout (:func:`workbench.jsonsafe.json_text`).

    Parameters
    ----------
    obj
        The command's result as plain data (NumPy values, paths and NaN are converted).
    """
    sys.stdout.write(json_text(obj) + "\n")


def output_lock(out: Path) -> OutputLock:
    """The lock of an output folder for this run (:class:`workbench.outputs.OutputLock`).

    Parameters
    ----------
    out
        The output folder.

    Returns
    -------
    OutputLock
        The lock, to be used as a context manager.
    """
    return OutputLock(out)


def table(rows: list[tuple[str, str]]) -> str:
    """Two aligned columns: each row's name, padded, then its value.

    Parameters
    ----------
    rows
        (name, value) pairs.

    Returns
    -------
    str
        The lines of the table, joined by newlines.
    """
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def setup_logging(quiet: bool) -> None:
    """Send the workbench's log to stderr as ``workbench: message``.

    Parameters
    ----------
    quiet
        Only warnings and errors (``-q``), no progress.
    """
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("workbench: %(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(logging.WARNING if quiet else logging.INFO)
    log.propagate = False


def run_command(args: argparse.Namespace) -> int:
    """Run the parsed command; its exit code, errors told in one line on stderr.

    Parameters
    ----------
    args
        The parsed arguments (``args.func`` is the command).

    Returns
    -------
    int
        The command's code; a workbench error's own code (2 a user mistake, 1 a solver
        failure); 2 for a file that cannot be read or written; 130 when interrupted.
    """
    try:
        return int(args.func(args) or 0)
    except WorkbenchError as err:
        print(f"workbench: error: {err}", file=sys.stderr)
        return err.exit_code
    except OSError as err:  # a file the user named cannot be read or written
        where = f" {err.filename}" if err.filename else ""
        print(f"workbench: error:{where}: {err.strerror or err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("workbench: interrupted", file=sys.stderr)
        return 130
