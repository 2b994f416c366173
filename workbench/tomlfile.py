"""The user's TOML files: reading them with refusals that name the file, reading their
sections with typed getters that refuse what they do not know, and writing resolved
documents back as TOML that :mod:`tomllib` reads to the same dict.

:class:`Section` is the one section reader of the workbench's file kinds: one table of a
file, read key by key (:meth:`Section.get`, :meth:`Section.number` with its unit and
lower bound), then :meth:`Section.finish` refuses every key that was not read, naming the
file, the table and the keys it knows.
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from datetime import date, datetime
from datetime import time as dtime
from pathlib import Path
from typing import Any

from workbench.errors import InputError

__all__ = ["NUMBER", "Section", "kind_name", "read_toml", "toml_dumps"]

#: The types a TOML number reads as (an integer is accepted where a number is expected).
NUMBER = (int, float)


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
    if path.is_dir():
        raise InputError(f"{what} file {path} is a folder; expected a TOML file")
    if path.is_symlink() and not path.exists():
        try:
            path.resolve(strict=True)
        except RuntimeError:  # Python < 3.13 reports a loop so
            raise InputError(f"{what} file {path} is a symbolic link loop") from None
        except OSError as err:
            if "loop" in str(err).lower() or getattr(err, "errno", None) == 40:
                raise InputError(f"{what} file {path} is a symbolic link loop") from None
            raise InputError(
                f"{what} file {path} is a symbolic link to {os.readlink(path)}, which does "
                "not exist"
            ) from None
    if not path.is_file():
        raise InputError(f"{what} file {path} does not exist")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"not valid TOML: {err}", str(path)) from None
    except UnicodeDecodeError:
        raise InputError("not a text file", str(path)) from None


class Section:
    """Typed access to one table of a TOML file, refusing what it does not know.

    Every refusal is an :class:`InputError` ``[<where>] <key>: <message>`` naming the
    file.

    Parameters
    ----------
    data : Any
        The table (anything else is refused: ``[<where>] must be a table``).
    where : str
        The table's name in the messages, e.g. ``"excitation"`` or ``"loop.deflection"``.
    source : pathlib.Path
        The file, for the messages.
    """

    def __init__(self, data: Any, where: str, source: Path) -> None:
        if not isinstance(data, dict):
            raise InputError(f"[{where}] must be a table", str(source))
        self.data = dict(data)
        self.where = where
        self.source = source
        self.used: set[str] = set()

    def error(self, key: str, message: str) -> InputError:
        """The refusal of ``key`` of this table (to raise).

        Parameters
        ----------
        key : str
            The key refused.
        message : str
            What is wrong and what was expected.

        Returns
        -------
        InputError
            ``[<where>] <key>: <message>``, naming the file.
        """
        return InputError(f"[{self.where}] {key}: {message}", str(self.source))

    def has(self, key: str) -> bool:
        """Whether the table gives ``key``.

        Parameters
        ----------
        key : str
            The key.

        Returns
        -------
        bool
        """
        return key in self.data

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = ..., what: str = ""):
        """The value of ``key``, of type ``kind`` (a ``bool`` is never an ``int``).

        Parameters
        ----------
        key : str
            The key (marked as read).
        kind : type or tuple of type
            The accepted types; :data:`NUMBER` returns a ``float``.
        default : Any
            The value when the key is absent; ``...`` (the default): the key is required.
        what : str
            What was expected, for the messages (default: from ``kind``).

        Returns
        -------
        Any
            The value, or ``default``.

        Raises
        ------
        InputError
            ``missing; expected …`` or ``expected …, got <type> <value>``.
        """
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                raise self.error(key, f"missing; expected {what or kind_name(kind)}")
            return default
        value = self.data[key]
        ok = isinstance(value, kind) and not (isinstance(value, bool) and bool not in _tuple(kind))
        if not ok:
            raise self.error(
                key, f"expected {what or kind_name(kind)}, got {type(value).__name__} {value!r}"
            )
        return float(value) if kind == NUMBER else value

    def number(
        self,
        key: str,
        default: Any = ...,
        unit: str = "",
        minimum: float | None = None,
        exclusive: bool = False,
    ) -> float:
        """A finite number in ``unit``, at least (or above) ``minimum``.

        Parameters
        ----------
        key : str
            The key (marked as read).
        default : Any
            The value when the key is absent (returned as is, e.g. ``None``); ``...``:
            required.
        unit : str
            The unit, for the messages (e.g. ``"N/m"``; ``""`` for a pure number).
        minimum : float or None
            The lower bound, in ``unit``, or ``None``.
        exclusive : bool
            Whether the bound itself is refused (``> minimum`` rather than ``>=``).

        Returns
        -------
        float
            The value, in ``unit``, or ``default``.

        Raises
        ------
        InputError
            Not a number, not finite, or below the bound.
        """
        value = self.get(key, NUMBER, default, what=f"a number{f' in {unit}' if unit else ''}")
        if value is None:
            return value
        if not math.isfinite(value):
            raise self.error(key, f"{value} is not finite")
        if minimum is not None and (value <= minimum if exclusive else value < minimum):
            rel = ">" if exclusive else ">="
            raise self.error(key, f"{value} {unit} is impossible; expected {rel} {minimum} {unit}")
        return value

    def table(self, key: str, default: Any = ...) -> Section:
        """The sub-table ``key`` as a section ``[<where>.<key>]``.

        Parameters
        ----------
        key : str
            The key (marked as read).
        default : Any
            The table when the key is absent (e.g. ``{}``); ``...``: required.

        Returns
        -------
        Section
        """
        return Section(self.get(key, dict, default), f"{self.where}.{key}", self.source)

    def finish(self) -> None:
        """Refuse every key of the table that was not read.

        Raises
        ------
        InputError
            ``unknown key; expected one of [<the keys read>]`` for the first unknown key.
        """
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise self.error(
                unknown[0], f"unknown key; expected one of {sorted(self.used)}".replace("'", "")
            )


def _tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def kind_name(kind: type | tuple[type, ...]) -> str:
    """What a type (or types) reads as in a message: ``an integer``, ``a number``, ….

    Parameters
    ----------
    kind : type or tuple of type
        The accepted types.

    Returns
    -------
    str
        E.g. ``"a string or a table"``.
    """
    names = {int: "an integer", float: "a number", str: "a string", bool: "true or false"}
    names |= {list: "a list", dict: "a table"}
    return " or ".join(dict.fromkeys(names.get(k, k.__name__) for k in _tuple(kind)))


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _toml_string(key)


def _toml_string(text: str) -> str:
    # JSON's escapes are TOML's (\" \\ \n \t \uXXXX); DEL must be escaped in TOML too.
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007F")


def _toml_value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # shortest repr that reads back to the same float
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, datetime | date | dtime):
        return value.isoformat()
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v, where) for v in value) + "]"
    if isinstance(value, dict):
        items = (f"{_toml_key(str(k))} = {_toml_value(v, where)}" for k, v in value.items())
        return "{" + ", ".join(items) + "}"
    raise InputError(f"{where}: {type(value).__name__} {value!r} cannot be written as TOML")


def toml_dumps(doc: dict[str, Any]) -> str:
    """Write a document as TOML text that :mod:`tomllib` reads back to the same dict.

    Top-level values first, then one ``[table]`` per top-level table; anything nested
    deeper is written as an inline table or array.

    Parameters
    ----------
    doc
        The document (as :func:`tomllib.loads` returns it).

    Returns
    -------
    str
        TOML text.

    Raises
    ------
    InputError
        For a value TOML has no form for (e.g. ``None``).

    Examples
    --------
    >>> import tomllib
    >>> text = toml_dumps({"axis": "x", "body": {"occupant_mass": 55.0}})
    >>> tomllib.loads(text) == {"axis": "x", "body": {"occupant_mass": 55.0}}
    True
    """
    lines = []
    tables = []
    for key, value in doc.items():
        if isinstance(value, dict):
            tables.append((key, value))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(value, key)}")
    for key, table in tables:
        lines += ["", f"[{_toml_key(key)}]"]
        lines += [f"{_toml_key(k)} = {_toml_value(v, f'{key}.{k}')}" for k, v in table.items()]
    return "\n".join(lines) + "\n"
