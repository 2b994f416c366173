"""Reading the user's TOML files (designs, sweeps), with refusals that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from workbench.errors import InputError

__all__ = ["read_toml"]


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The contents of a TOML file.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for the messages (``"design"``, ``"sweep"``).

    Raises
    ------
    InputError
        When the file does not exist, is not text, or is not valid TOML.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} file {path} does not exist")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"not valid TOML: {err}", str(path)) from None
    except UnicodeDecodeError:
        raise InputError("not a text file", str(path)) from None
