"""The ``[signals]`` table of a study: quantities, units, velocity filter, validation.

:func:`parse_signal_spec` turns the table as read from TOML into a :class:`SignalSpec`
(how one record file is read and conditioned); :func:`unit_factor` and
:func:`input_unit_factor` give the factors to SI by the tables :data:`UNITS` and
:data:`INPUT_UNITS`. The processing itself is in
:mod:`workbench.identify.signals.conditioning`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from workbench.errors import InputError
from workbench.tomlfile import Section

__all__ = [
    "INPUT_UNITS",
    "QUANTITIES",
    "UNITS",
    "MatSelection",
    "SignalSpec",
    "VelocityFilter",
    "input_unit_factor",
    "mat_selection",
    "parse_signal_spec",
    "unit_factor",
]

#: The quantities a record can carry and their SI units (``u`` takes its element's).
QUANTITIES: dict[str, str] = {
    "t": "s",
    "x": "m",
    "v": "m/s",
    "F": "N",
    "u": "SI unit of the element's input",
    "a": "m/s2",
}

#: Quantity → unit name → factor to SI (value_SI = factor · value_in_file).
#: 1 mm = 1e-3 m, 1 cm = 1e-2 m, 1 µm = 1e-6 m; 1 kN = 1e3 N (SI brochure, 9th ed.).
UNITS: dict[str, dict[str, float]] = {
    "t": {"s": 1.0, "ms": 1e-3},
    "x": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6},
    "v": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    "F": {"N": 1.0, "kN": 1e3},
    # standard gravity g_n = 9.80665 m/s² (CGPM 1901, ISO 80000-3)
    "a": {"m/s2": 1.0, "g": 9.80665, "mm/s2": 1e-3, "cm/s2": 1e-2},
}

#: SI unit of an element's input → accepted units → factor to SI. 1 bar = 1e5 Pa
#: exactly (ISO 80000-4), 1 kPa = 1e3 Pa, 1 MPa = 1e6 Pa; 1 mA = 1e-3 A; 1 mV = 1e-3 V.
INPUT_UNITS: dict[str, dict[str, float]] = {
    "A": {"A": 1.0, "mA": 1e-3},
    "V": {"V": 1.0, "mV": 1e-3},
    "Pa": {"Pa": 1.0, "kPa": 1e3, "bar": 1e5, "MPa": 1e6},
    "N": {"N": 1.0, "kN": 1e3},
}

_DELIMITERS = {",": ",", ";": ";", "tab": "\t", "\t": "\t", "whitespace": None}
_VELOCITY_METHODS = ("butterworth", "savgol", "central")
_SPEC_KEYS = {
    "format": "'auto', 'csv' or 'mat'",
    "delimiter": "'auto', ',', ';', 'tab' or 'whitespace'",
    "decimal": "'.' or ','",
    "header": "true, false or 'auto'",
    "skip_rows": "lines to skip at the top of a CSV file",
    "columns": (
        "table name_in_file (header name, 1-based position, MAT variable, or a MAT "
        "matrix's column 'name[:, j]' / row 'name[j, :]', 0-based) = quantity"
    ),
    "units": "table quantity = unit",
    "sample_rate": "sampling rate in Hz",
    "sample_rates": "table quantity = sampling rate in Hz",
    "resample": "common rate in Hz",
    "velocity_filter": "table method = 'butterworth' | 'savgol' | 'central', ...",
    "trim": "[start_s, end_s] from the first sample",
    "split": "fraction of the record to fit (0 < f < 1) or { time_s = ... }",
    "u_tolerance": "values of u this far (SI) outside the input range are clipped",
}


# a MAT matrix's column ``name[:, j]`` or row ``name[j, :]`` (0-based, numpy's spelling)
_MAT_INDEX = re.compile(
    r"^(?P<var>[A-Za-z]\w*)\s*\[\s*(?::\s*,\s*(?P<col>-?\d+)|(?P<row>-?\d+)\s*,\s*:)\s*\]$"
)


@dataclass(frozen=True)
class MatSelection:
    """What a mapped name takes from a MAT file: a whole vector, or one column or row of a
    2-D variable (a matrix whose columns, or rows, are channels).

    Parameters
    ----------
    variable
        The MAT variable's name.
    axis
        ``None``: the variable is a vector, read whole; ``1``: ``index`` is a column
        (``name[:, j]``); ``0``: ``index`` is a row (``name[j, :]``).
    index
        The 0-based column or row (``None`` for a whole vector).
    """

    variable: str
    axis: int | None = None
    index: int | None = None

    def describe(self) -> str:
        """The selection in words, e.g. ``"column 1 of 'data'"``."""
        if self.axis is None:
            return f"variable {self.variable!r}"
        return f"{'column' if self.axis == 1 else 'row'} {self.index} of {self.variable!r}"


def mat_selection(name: str) -> MatSelection:
    """Read a mapped name as a MAT selection.

    Parameters
    ----------
    name
        A key of ``signals.columns``: ``"acc"`` (the vector ``acc``), ``"data[:, 1]"``
        (column 1, 0-based, of the 2-D variable ``data``) or ``"data[2, :]"`` (its row 2).

    Returns
    -------
    MatSelection
        A whole variable when ``name`` is not of the indexed form (its range is checked
        against the file by :func:`workbench.identify.signals.read_mat`).
    """
    match = _MAT_INDEX.match(name.strip())
    if match is None:
        return MatSelection(name)
    if match["col"] is not None:
        return MatSelection(match["var"], 1, int(match["col"]))
    return MatSelection(match["var"], 0, int(match["row"]))


# -- specification -------------------------------------------------------------------------
@dataclass(frozen=True)
class VelocityFilter:
    """How the velocity is derived from the stroke when the record has none.

    Parameters
    ----------
    method
        ``"butterworth"``: the stroke low-passed by a Butterworth filter of ``order`` at
        ``cutoff_hz``, run forwards and backwards (``scipy.signal.sosfiltfilt``: zero
        phase, magnitude ``1/(1 + (f/f_c)^(2 order))``), then central differences
        (``numpy.gradient``: zero phase on a uniform grid, gain ``sin(ωΔt)/(ωΔt)``, e.g.
        −0.4 % at 5 Hz sampled at 200 Hz). ``"savgol"``: the first derivative of a
        Savitzky–Golay polynomial fit of ``polyorder`` over ``window_s`` (symmetric
        window: zero phase). ``"central"``: central differences of the raw stroke.
    cutoff_hz
        Butterworth corner (Hz), below the Nyquist frequency.
    order
        Butterworth order (the forward–backward pass doubles it), default 4.
    window_s
        Savitzky–Golay window (s), rounded to an odd number of samples.
    polyorder
        Savitzky–Golay polynomial order, default 3.
    """

    method: str = "central"
    cutoff_hz: float | None = None
    order: int = 4
    window_s: float | None = None
    polyorder: int = 3

    def describe(self) -> str:
        """One line saying what the filter does."""
        if self.method == "butterworth":
            return (
                f"Butterworth low-pass order {self.order} at {self.cutoff_hz:g} Hz, forwards "
                "and backwards (zero phase), then central differences"
            )
        if self.method == "savgol":
            return (
                f"Savitzky-Golay derivative, polynomial order {self.polyorder}, window "
                f"{self.window_s:g} s (symmetric: zero phase)"
            )
        return "central differences of the stroke (zero phase, no filter)"

    def to_json(self) -> dict[str, Any]:
        """Plain-data form."""
        out: dict[str, Any] = {"method": self.method, "description": self.describe()}
        if self.method == "butterworth":
            out.update(cutoff_hz=self.cutoff_hz, order=self.order)
        elif self.method == "savgol":
            out.update(window_s=self.window_s, polyorder=self.polyorder)
        return out


@dataclass(frozen=True)
class SignalSpec:
    """How one record file is read and conditioned (a study's ``[signals]`` table).

    Parameters
    ----------
    columns
        Name in the file → quantity (``t``, ``x``, ``v``, ``F``, ``u``). The name is a
        header name, a 1-based column position (CSV), a MAT variable name, or a column
        ``name[:, j]`` or row ``name[j, :]`` (0-based) of a MAT file's 2-D variable
        (:func:`mat_selection`). Only these columns of a CSV file are read as numbers.
    units
        Quantity → unit as in the file (keys of :data:`UNITS`, :data:`INPUT_UNITS`);
        quantities not named are in SI already.
    format
        ``"auto"`` (by extension: ``.mat`` is MAT, anything else CSV), ``"csv"``, ``"mat"``.
    delimiter
        CSV delimiter: ``"auto"`` (sniffed: ``;``, tab, ``,``, else whitespace),
        ``","``, ``";"``, ``"tab"``, ``"whitespace"``.
    decimal
        Decimal mark of a CSV file, ``"."`` or ``","``.
    header
        Whether the first line read holds column names; ``None``: detected (a line with
        a token that is not a number).
    skip_rows
        Lines skipped at the top of a CSV file before the header or data.
    sample_rate
        Sampling rate (Hz) of signals without a time column of their own length.
    sample_rates
        Quantity → its own rate (Hz), for signals sampled differently (MAT files).
    resample
        Common rate (Hz) all signals are brought to; needed when rates differ.
    velocity_filter
        How the velocity is derived when the study asks for it.
    trim
        ``(start_s, end_s)`` kept, in seconds from the first sample, or None.
    split_fraction, split_time_s
        Split the (trimmed) record: the fit part is the first fraction or the first
        seconds, the validation part the rest; at most one of the two.
    u_tolerance
        Values of ``u`` up to this far outside the element's input range (SI) are
        clipped to it (measurement noise around 0 A); beyond it they are refused.
    """

    columns: dict[str, str]
    units: dict[str, str] = field(default_factory=dict)
    format: str = "auto"
    delimiter: str = "auto"
    decimal: str = "."
    header: bool | None = None
    skip_rows: int = 0
    sample_rate: float | None = None
    sample_rates: dict[str, float] = field(default_factory=dict)
    resample: float | None = None
    velocity_filter: VelocityFilter | None = None
    trim: tuple[float, float] | None = None
    split_fraction: float | None = None
    split_time_s: float | None = None
    u_tolerance: float = 0.0

    @property
    def quantities(self) -> tuple[str, ...]:
        """The quantities the file provides."""
        return tuple(self.columns.values())

    @property
    def split(self) -> bool:
        """Whether each record is split into a fit and a validation part."""
        return self.split_fraction is not None or self.split_time_s is not None

    def to_json(self) -> dict[str, Any]:
        """Plain-data form of the declared processing."""
        return {
            "format": self.format,
            "delimiter": self.delimiter,
            "decimal": self.decimal,
            "header": "auto" if self.header is None else self.header,
            "skip_rows": self.skip_rows,
            "columns": dict(self.columns),
            "units": dict(self.units),
            "sample_rate_hz": self.sample_rate,
            "sample_rates_hz": dict(self.sample_rates),
            "resample_hz": self.resample,
            "resample_method": (
                "scipy.signal.resample_poly: polyphase FIR low-pass (Kaiser window, beta 5) "
                "at the lower Nyquist frequency, delay removed (zero phase); u by linear "
                "interpolation"
                if self.resample is not None
                else None
            ),
            "velocity_filter": self.velocity_filter.to_json() if self.velocity_filter else None,
            "trim_s": list(self.trim) if self.trim else None,
            "split": (
                {"fraction": self.split_fraction}
                if self.split_fraction is not None
                else {"time_s": self.split_time_s}
                if self.split_time_s is not None
                else None
            ),
            "u_tolerance": self.u_tolerance,
        }


def unit_factor(quantity: str, unit: str, where: str = "", source: str | None = None) -> float:
    """Factor from a unit of ``t``, ``x``, ``v`` or ``F`` to SI.

    Parameters
    ----------
    quantity
        ``"t"`` (s), ``"x"`` (m), ``"v"`` (m/s) or ``"F"`` (N).
    unit
        Unit name, e.g. ``"mm"``.
    where
        Key for the error message, e.g. ``"signals.units.x"``.
    source
        File for the error message.

    Returns
    -------
    float
        value_SI = factor · value.

    Raises
    ------
    InputError
        For an unknown quantity or unit; the message lists the accepted units.
    """
    if quantity not in UNITS:
        raise InputError(
            f"key '{where or quantity}': unknown quantity {quantity!r}; expected one of "
            f"{sorted(QUANTITIES)}",
            source,
        )
    table = UNITS[quantity]
    if unit not in table:
        raise InputError(
            f"key '{where or quantity}': unknown unit {unit!r} for {quantity!r}; expected one "
            f"of {list(table)}",
            source,
        )
    return table[unit]


def input_unit_factor(
    unit: str, si_unit: str, where: str = "signals.units.u", source: str | None = None
) -> float:
    """Factor from a unit of the input ``u`` to the element's SI input unit.

    Parameters
    ----------
    unit
        Unit in the file, e.g. ``"mA"``, ``"bar"``.
    si_unit
        The element's input unit (``"A"``, ``"V"``, ``"Pa"`` or ``"N"``).
    where, source
        Key and file for the error message.

    Raises
    ------
    InputError
        For a unit unknown or of another dimension than the element's input.
    """
    accepted = INPUT_UNITS.get(si_unit)
    if accepted is None:
        raise InputError(
            f"key '{where}': the model's input unit {si_unit!r} has no unit table; expected "
            f"one of {sorted(INPUT_UNITS)}",
            source,
        )
    if unit not in accepted:
        other = [k for k, t in INPUT_UNITS.items() if unit in t]
        extra = f" ({unit!r} is a unit of {other[0]}, not of {si_unit})" if other else ""
        raise InputError(
            f"key '{where}': unknown unit {unit!r} for the input{extra}; expected one of "
            f"{list(accepted)}",
            source,
        )
    return accepted[unit]


def _velocity_filter(spec: Section) -> VelocityFilter:
    """``velocity_filter``: the method and its own keys."""
    sec = spec.table("velocity_filter")
    methods = list(_VELOCITY_METHODS)
    method = sec.get("method", str, what=f"one of {methods}")
    if method not in _VELOCITY_METHODS:
        raise sec.error("method", f"{method!r}; expected one of {methods}")
    allowed = {
        "butterworth": {"method", "cutoff_hz", "order"},
        "savgol": {"method", "window_s", "polyorder"},
        "central": {"method"},
    }[method]
    sec.expect(allowed, f"for method {method!r}")
    if method == "butterworth":
        cutoff = sec.positive("cutoff_hz", unit="Hz")  # the Butterworth corner
        return VelocityFilter(
            method, cutoff_hz=cutoff, order=sec.positive("order", 4, integer=True)
        )
    if method == "savgol":
        window = sec.positive("window_s", unit="s")  # the window's length
        poly = sec.positive("polyorder", 3, integer=True)
        return VelocityFilter(method, window_s=window, polyorder=poly)
    return VelocityFilter("central")


def parse_signal_spec(
    raw: dict[str, Any],
    where: str = "signals",
    source: str | None = None,
    input_unit: str | None = None,
    required: tuple[str, ...] = ("x", "F"),
) -> SignalSpec:
    """Validate a ``[signals]`` table of a study.

    Parameters
    ----------
    raw
        The table as read from TOML (a record's own ``signals`` table merged over the
        study's, see :func:`workbench.identify.records.load_study`).
    where
        Key path for error messages, e.g. ``"records[3].signals"``.
    source
        The study file, for error messages.
    input_unit
        SI unit of the element's input (``"A"`` for an MR damper), to check ``units.u``.
    required
        The quantities the file must map: ``("x", "F")`` for an identification record,
        ``("a",)`` for a design's measured excitation (``[excitation.signals]``).

    Returns
    -------
    SignalSpec

    Raises
    ------
    InputError
        For an unknown key, quantity or unit, a repeated quantity, a missing ``x`` or
        ``F``, a non-positive rate, a bad trim or split; the message names the key.
    """
    sec = Section(raw, where, source, "key")
    sec.expect(_SPEC_KEYS)
    columns = _columns(raw, where, source, required)
    units = _units(raw, columns, where, source, input_unit)
    kw: dict[str, Any] = {"columns": columns, "units": units}
    kw.update(_csv_layout(raw, where, source))
    kw.update(_rates(sec, columns))
    if sec.has("velocity_filter"):
        kw["velocity_filter"] = _velocity_filter(sec)
    kw.update(_trim_and_split(sec))
    if "u_tolerance" in raw:
        tol = raw["u_tolerance"]
        if not isinstance(tol, int | float) or isinstance(tol, bool) or not tol >= 0:
            raise InputError(
                f"key '{where}.u_tolerance' must be a number >= 0, got {tol!r}", source
            )
        kw["u_tolerance"] = float(tol)
    return SignalSpec(**kw)


def _columns(
    raw: dict[str, Any], where: str, source: str | None, required: tuple[str, ...]
) -> dict[str, str]:
    """``columns``: name in the file → quantity, each quantity once, the required ones."""
    cols = raw.get("columns")
    if not isinstance(cols, dict) or not cols:
        raise InputError(
            f"key '{where}.columns' missing or not a table name_in_file = quantity "
            f"(quantities {sorted(QUANTITIES)}), got {cols!r}",
            source,
        )
    columns: dict[str, str] = {}
    for name, qty in cols.items():
        if qty not in QUANTITIES:
            raise InputError(
                f"key '{where}.columns.{name}': unknown quantity {qty!r}; expected one of "
                f"{sorted(QUANTITIES)}",
                source,
            )
        if qty in columns.values():
            raise InputError(f"key '{where}.columns': quantity {qty!r} mapped twice", source)
        columns[str(name)] = qty
    for qty in required:
        if qty not in columns.values():
            raise InputError(
                f"key '{where}.columns': no column is mapped to {qty!r} (required), got "
                f"{columns!r}",
                source,
            )
    return columns


def _units(
    raw: dict[str, Any],
    columns: dict[str, str],
    where: str,
    source: str | None,
    input_unit: str | None,
) -> dict[str, str]:
    """``units``: quantity → unit, each of a mapped quantity and known."""
    units_raw = raw.get("units", {})
    if not isinstance(units_raw, dict):
        raise InputError(f"key '{where}.units' must be a table quantity = unit", source)
    units: dict[str, str] = {}
    for qty, unit in units_raw.items():
        key = f"{where}.units.{qty}"
        if qty not in columns.values():
            raise InputError(
                f"key '{key}': {qty!r} is not among the mapped quantities "
                f"{sorted(columns.values())}",
                source,
            )
        if not isinstance(unit, str):
            raise InputError(f"key '{key}' must be a unit name, got {unit!r}", source)
        if qty == "u":
            if input_unit is not None:
                input_unit_factor(unit, input_unit, key, source)
        else:
            unit_factor(qty, unit, key, source)
        units[qty] = unit
    return units


def _csv_layout(raw: dict[str, Any], where: str, source: str | None) -> dict[str, Any]:
    """``format``, ``delimiter``, ``decimal``, ``header`` and ``skip_rows``."""
    kw: dict[str, Any] = {}
    fmt = raw.get("format", "auto")
    if fmt not in ("auto", "csv", "mat"):
        raise InputError(f"key '{where}.format': {fmt!r}; expected 'auto', 'csv' or 'mat'", source)
    kw["format"] = fmt
    delim = raw.get("delimiter", "auto")
    if delim != "auto" and delim not in _DELIMITERS:
        raise InputError(
            f"key '{where}.delimiter': {delim!r}; expected 'auto', ',', ';', 'tab' or 'whitespace'",
            source,
        )
    kw["delimiter"] = delim
    dec = raw.get("decimal", ".")
    if dec not in (".", ","):
        raise InputError(f"key '{where}.decimal': {dec!r}; expected '.' or ','", source)
    if dec == "," and delim == ",":
        raise InputError(
            f"key '{where}': decimal ',' with delimiter ',' cannot be told apart", source
        )
    kw["decimal"] = dec
    header = raw.get("header", "auto")
    if header not in (True, False, "auto"):
        raise InputError(
            f"key '{where}.header': {header!r}; expected true, false or 'auto'", source
        )
    kw["header"] = None if header == "auto" else bool(header)
    if "skip_rows" in raw:
        skip = raw["skip_rows"]
        if not isinstance(skip, int) or isinstance(skip, bool) or skip < 0:
            raise InputError(
                f"key '{where}.skip_rows' must be an integer >= 0, got {skip!r}", source
            )
        kw["skip_rows"] = skip
    return kw


def _rates(sec: Section, columns: dict[str, str]) -> dict[str, Any]:
    """``sample_rate``, ``sample_rates`` and ``resample`` (Hz)."""
    kw: dict[str, Any] = {}
    if sec.has("sample_rate"):
        kw["sample_rate"] = sec.positive("sample_rate", unit="Hz")
    if sec.has("sample_rates"):
        rates = sec.table("sample_rates")
        for qty in rates.data:
            if qty not in columns.values():
                raise rates.error(
                    qty, f"{qty!r} is not among the mapped quantities {sorted(columns.values())}"
                )
        kw["sample_rates"] = {qty: rates.positive(qty, unit="Hz") for qty in rates.data}
    if sec.has("resample"):
        kw["resample"] = sec.positive("resample", unit="Hz")
    return kw


def _trim_and_split(sec: Section) -> dict[str, Any]:
    """``trim`` ([start_s, end_s]) and ``split`` (a fraction or ``{ time_s = ... }``)."""
    raw, where, source = sec.data, sec.where, sec.source
    kw: dict[str, Any] = {}
    if "trim" in raw:
        trim = raw["trim"]
        ok = isinstance(trim, list) and len(trim) == 2
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in trim)
        if not ok or not 0 <= trim[0] < trim[1]:
            raise InputError(
                f"key '{where}.trim' must be [start_s, end_s] with 0 <= start < end, got {trim!r}",
                source,
            )
        kw["trim"] = (float(trim[0]), float(trim[1]))
    if "split" in raw:
        split = raw["split"]
        if isinstance(split, dict):
            table = sec.table("split")
            table.expect({"time_s"})
            kw["split_time_s"] = table.positive("time_s", unit="s")
        else:
            ok = isinstance(split, int | float) and not isinstance(split, bool)
            if not ok or not 0 < split < 1:
                raise InputError(
                    f"key '{where}.split': a fraction 0 < f < 1 of the record to fit, or "
                    f"{{ time_s = ... }}, got {split!r}",
                    source,
                )
            kw["split_fraction"] = float(split)
    return kw
