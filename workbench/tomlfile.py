"""The user's TOML files: reading them with refusals that name the file, reading their
sections with typed getters that refuse what they do not know, and writing resolved
documents back as TOML that :mod:`tomllib` reads to the same dict.

:class:`Section` is the one section reader of the workbench's file kinds (design files,
studies, sweep files, ``[signals]`` tables, body files read by :func:`read_json`): one
table of a file, read key by key (:meth:`Section.get`, :meth:`Section.number` with its
unit and lower bound, :meth:`Section.positive`, :meth:`Section.pair`,
:meth:`Section.interval`, :meth:`Section.numbers`), then :meth:`Section.finish` refuses
every key that was not read (or :meth:`Section.expect` every key not among those given),
naming the file, the table and the keys it knows. Each file kind names its keys in its
own style (``[excitation] rms``, ``key 'signals.x'``, ``vary.body.occupant_mass``).
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from collections.abc import Iterable
from datetime import date, datetime
from datetime import time as dtime
from pathlib import Path
from typing import Any

from workbench.errors import InputError

__all__ = ["NUMBER", "Section", "kind_name", "read_json", "read_toml", "toml_dumps"]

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


def read_json(path: str | Path, what: str) -> dict[str, Any]:
    """The one JSON object of a JSON file (e.g. a body file), to read as a :class:`Section`.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for the messages (``"body"``).

    Raises
    ------
    InputError
        ``<what> file not found``, ``not a JSON <what> file: …`` or ``a <what> file holds
        one JSON object``, naming the file.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{what} file not found", str(path))
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not a JSON {what} file: {exc}", str(path)) from None
    if not isinstance(data, dict):
        raise InputError(f"a {what} file holds one JSON object", str(path))
    return data


class Section:
    """Typed access to one table of a user's file, refusing what it does not know.

    Every refusal is an :class:`InputError` naming the file and the key, the key labelled
    in the file kind's own way (``style``):

    ========= ============================== =======================================
    style     a key is named                 used by
    ========= ============================== =======================================
    ``table`` ``[<where>] <key>``            design files, apparent-mass studies
    ``key``   ``key '<where>.<key>'``        force-map studies, ``[signals]``, body
              (``key '<key>'`` at the top)   files (JSON)
    ``path``  ``<where>.<key>``              a table inside a table of the ``table``
              (``<key>`` at the top)         style: ``where`` is that table's label,
                                             e.g. ``[excitation] events[0]``; sweep
                                             files (``where = ""``)
    ========= ============================== =======================================

    and the refusal reads ``<label>: <message>``, or ``<label> = <value>; <message>``
    where it names the value given (:meth:`error`).

    Parameters
    ----------
    data : Any
        The table (anything else is refused: ``[<where>] must be a table``).
    where : str
        The table's name in the messages, e.g. ``"excitation"`` or ``"loop.deflection"``
        (``""``: the file's top level, in the ``key`` style).
    source : pathlib.Path or str or None
        The file, for the messages (``None``: the caller names it).
    style : str
        ``"table"`` (the default), ``"key"`` or ``"path"``, see above.
    """

    def __init__(
        self, data: Any, where: str, source: Path | str | None, style: str = "table"
    ) -> None:
        if style not in _STYLES:
            raise ValueError(f"style {style!r}: expected one of {list(_STYLES)}")
        self.where = where
        self.source = source
        self.style = style
        if not isinstance(data, dict):
            got = "" if style == "table" else f", got {type(data).__name__} {data!r}"
            raise InputError(f"{self.label()} must be a table{got}", self._file())
        self.data = dict(data)
        self.used: set[str] = set()

    def _file(self) -> str | None:
        return None if self.source is None else str(self.source)

    def label(self, key: str | None = None) -> str:
        """How the messages name ``key`` of this table (or, without a key, the table).

        Parameters
        ----------
        key : str or None
            The key, or ``None`` for the table itself.

        Returns
        -------
        str
            E.g. ``[excitation] rms``, ``key 'signals.sample_rate'``, ``[excitation]
            events[0].time``.
        """
        if self.style == "table":
            return f"[{self.where}]" if key is None else f"[{self.where}] {key}"
        if key is None:
            path = self.where or "top level"
        else:
            path = f"{self.where}.{key}" if self.where else key
        return f"key '{path}'" if self.style == "key" else path

    def error(self, key: str, message: str, value: str | None = None) -> InputError:
        """The refusal of ``key`` of this table (to raise).

        Parameters
        ----------
        key : str
            The key refused.
        message : str
            What is wrong and what was expected.
        value : str or None
            The value given, as the message shows it (with its unit), or ``None``.

        Returns
        -------
        InputError
            ``<label>: <message>`` (e.g. ``[<where>] <key>: <message>``), or
            ``<label> = <value>; <message>``, naming the file.
        """
        if value is not None:
            return InputError(f"{self.label(key)} = {value}; {message}", self._file())
        return InputError(f"{self.label(key)}: {message}", self._file())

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
        integer: bool = False,
    ) -> float | int:
        """A finite number in ``unit``, at least (or above) ``minimum`` (or a whole number).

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
        integer : bool
            Whether a whole number is expected (``4`` or ``4.0``; returned as ``int``).

        Returns
        -------
        float or int
            The value, in ``unit``, or ``default``.

        Raises
        ------
        InputError
            Not a number, not finite, below the bound, or (``integer``) ``<label> =
            <value>; expected an integer``.
        """
        what = f"an integer{_in(unit)}" if integer else f"a number{_in(unit)}"
        value = self.get(key, NUMBER, default, what=what)
        if value is None:
            return value
        if not math.isfinite(value):
            raise self.error(key, f"{value} is not finite")
        if integer and key in self.data:
            if not value.is_integer():
                raise self.error(key, "expected an integer", value=repr(self.data[key]))
            value = int(value)
        if minimum is not None and (value <= minimum if exclusive else value < minimum):
            rel = ">" if exclusive else ">="
            raise self.error(key, f"{value} {unit} is impossible; expected {rel} {minimum} {unit}")
        return value

    def positive(
        self, key: str, default: Any = ..., unit: str = "", integer: bool = False
    ) -> float | int:
        """A finite number above zero in ``unit`` (or a whole number ≥ 1).

        Parameters
        ----------
        key : str
            The key (marked as read).
        default : Any
            The value when the key is absent (returned as is); ``...``: required.
        unit : str
            The unit, for the messages (``""`` for a pure number).
        integer : bool
            Whether a whole number is expected (``4`` or ``4.0``; returned as ``int``).

        Returns
        -------
        float or int
            The value, in ``unit``, or ``default``.

        Raises
        ------
        InputError
            ``expected a positive number in <unit>, got <type> <value>``, or
            ``<label> = <value> <unit>; expected a positive finite number`` (``… a
            positive integer``).
        """
        what = "a positive integer" if integer else f"a positive number{_in(unit)}"
        value = self.get(key, NUMBER, default, what=what)
        if key not in self.data:
            return value
        ok = math.isfinite(value) and value > 0 and (value.is_integer() or not integer)
        if not ok:
            expected = "a positive integer" if integer else "a positive finite number"
            shown = f"{self.data[key]!r}{f' {unit}' if unit else ''}"
            raise self.error(key, f"expected {expected}", value=shown)
        return int(value) if integer else value

    def _two_numbers(self, key: str, unit: str, default: Any) -> tuple[float, float] | Any:
        """``[a, b]`` as two floats (the default when the key is absent): what
        :meth:`pair` and :meth:`interval` share before their own range checks."""
        expected = f"[lower, upper]{_in(unit)}"
        value = self.get(key, (list, tuple), default, what=expected)
        if key not in self.data:
            return value
        if len(value) != 2 or not all(_is_number(v) for v in value):
            raise self.error(key, f"expected {expected}", value=repr(value))
        return float(value[0]), float(value[1])

    def pair(self, key: str, unit: str, default: Any = ...) -> tuple[float, float] | Any:
        """A pair ``[lower, upper]`` of finite numbers in ``unit``, 0 < lower < upper.

        Parameters
        ----------
        key : str
            The key (marked as read).
        unit : str
            The unit, for the messages (e.g. ``"Hz"``).
        default : Any
            The value when the key is absent (returned as is, e.g. ``None``); ``...``:
            required.

        Returns
        -------
        tuple of float
            (lower, upper), in ``unit``, or ``default``.

        Raises
        ------
        InputError
            ``<label> = <value>; expected [lower, upper] in <unit>`` (not two numbers) or
            ``<label> = [lo, hi] <unit>; expected 0 < lower < upper``.
        """
        if key not in self.data:
            return self._two_numbers(key, unit, default)
        lo, hi = self._two_numbers(key, unit, default)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
            raise self.error(key, "expected 0 < lower < upper", value=f"[{lo:g}, {hi:g}] {unit}")
        return lo, hi

    def interval(self, key: str, unit: str = "", default: Any = ...) -> tuple[float, float] | Any:
        """A pair ``[lower, upper]`` of finite numbers of any sign in ``unit``, lower ≤ upper.

        Unlike :meth:`pair` (a positive range), the bounds may be zero or negative, and
        equal (a range of one value).

        Parameters
        ----------
        key : str
            The key (marked as read).
        unit : str
            The unit, for the messages (``""`` for a pure number).
        default : Any
            The value when the key is absent (returned as is, e.g. ``None``); ``...``:
            required.

        Returns
        -------
        tuple of float
            (lower, upper), in ``unit``, or ``default``.

        Raises
        ------
        InputError
            ``<label> = <value>; expected [lower, upper] in <unit>`` (not two numbers),
            ``<label>: <value> is not finite`` or ``<label>: lower bound <lo> > upper
            bound <hi>``.
        """
        if key not in self.data:
            return self._two_numbers(key, unit, default)
        lo, hi = self._two_numbers(key, unit, default)
        for v in (lo, hi):
            if not math.isfinite(v):
                raise self.error(key, f"{v} is not finite")
        if lo > hi:
            u = f" {unit}" if unit else ""
            raise self.error(key, f"lower bound {lo}{u} > upper bound {hi}{u}")
        return lo, hi

    def numbers(self, key: str, unit: str, default: Any = ...) -> tuple[float, ...] | Any:
        """A non-empty list of numbers in ``unit`` (an element is refused as ``<key>[i]``).

        Parameters
        ----------
        key : str
            The key (marked as read).
        unit : str
            The unit, for the messages (e.g. ``"kg"``).
        default : Any
            The value when the key is absent (returned as is); ``...``: required.

        Returns
        -------
        tuple of float
            The numbers, in ``unit``, or ``default``.

        Raises
        ------
        InputError
            Not a non-empty list, or an element not a number.
        """
        value = self.get(key, list, default, what=f"a non-empty list of numbers{_in(unit)}")
        if key not in self.data:
            return value
        if not value:
            raise self.error(key, f"expected a non-empty list of numbers{_in(unit)}, got []")
        for i, v in enumerate(value):
            if not _is_number(v):
                raise self.error(
                    f"{key}[{i}]", f"expected a number{_in(unit)}, got {type(v).__name__} {v!r}"
                )
        return tuple(float(v) for v in value)

    def table(self, key: str, default: Any = ...) -> Section:
        """The sub-table ``key`` as a section ``[<where>.<key>]`` (of the same style).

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
        where = f"{self.where}.{key}" if self.where else key
        return Section(self.get(key, dict, default), where, self.source, self.style)

    def expect(self, keys: Iterable[str], context: str = "") -> None:
        """Accept the keys ``keys`` (read or not) and refuse now every other key.

        For a table whose keys are read only in some cases: the refusal lists all of
        them. :meth:`finish` afterwards refuses nothing more.

        Parameters
        ----------
        keys : iterable of str
            Every key the table may hold.
        context : str
            Said after the unknown keys, e.g. ``"for method 'savgol'"`` (``""``: nothing).

        Raises
        ------
        InputError
            As :meth:`finish`.
        """
        self.used |= set(keys)
        self.finish(context)

    def finish(self, context: str = "") -> None:
        """Refuse every key of the table that was not read.

        Parameters
        ----------
        context : str
            Said after the unknown keys, e.g. ``"for method 'savgol'"`` (``""``: nothing).

        Raises
        ------
        InputError
            ``unknown key; expected one of [<the keys read>]`` for the first unknown key;
            in the ``key`` style ``key '<where>': unknown key(s) ['<where>.<key>', …];
            expected some of ['<key>', …]`` naming every unknown key (at the top level
            headed by the first unknown key, ``key '<key>': ``).
        """
        unknown = sorted(set(self.data) - self.used)
        if not unknown:
            return
        extra = f" {context}" if context else ""
        if self.style == "key":
            paths = [f"{self.where}.{k}" if self.where else k for k in unknown]
            message = f"unknown key(s) {paths}{extra}; expected some of {sorted(self.used)}"
            # in a sub-table the table is refused (its keys are named in full); at the top
            # level the first unknown key
            head = self.label() if self.where else self.label(unknown[0])
            head += ": "
            raise InputError(head + message, self._file())
        else:
            message = f"unknown key{extra}; expected one of {sorted(self.used)}".replace("'", "")
        raise self.error(unknown[0], message)


_STYLES = ("table", "key", "path")


def _in(unit: str) -> str:
    return f" in {unit}" if unit else ""


def _is_number(value: Any) -> bool:
    return isinstance(value, NUMBER) and not isinstance(value, bool)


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
