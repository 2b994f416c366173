"""Study files of record-based identification: the TOML keys, their validation and
the element a study names (docs/science.md §5)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workbench.actuators.base import ControlElement
from workbench.actuators.mr_damper import (
    AlgebraicDamper,
    BoucWenDamper,
)
from workbench.errors import InputError
from workbench.identify.signals import (
    UNITS,
    SignalSpec,
    parse_signal_spec,
)
from workbench.tomlfile import read_toml

#: Model names of study files → element classes.
MODELS: dict[str, type[ControlElement]] = {
    "bouc_wen_modified": BoucWenDamper,
    "mr_tanh": AlgebraicDamper,
}

#: Parameters each model keeps fixed unless the study frees them (``free = [...]``),
#: with their values (None: the model's nominal). A is not identifiable beside α, β and
#: γ; n = 2 as published; k0 = 0: the published 0.15 N/m changes no force on these
#: records by more than 0.01 N, and at 0 the state y drops out of the simulation;
#: constant-current records carry no information on a coil lag (``tau_coil`` is
#: released when the fit records carry a varying input ``u``).
DEFAULT_FIXED: dict[str, dict[str, float | None]] = {
    "bouc_wen_modified": {"A": None, "n": None, "k0": 0.0, "tau_coil": None},
    "mr_tanh": {"tau_coil": None},
}

# unit name → factor to SI, per column: the raw-signal path's table (one for both paths)
_UNITS: dict[str, dict[str, float]] = UNITS
_SI_UNITS = {"t": "s", "x": "m", "v": "m/s", "F": "N"}
_SKIP_COLUMNS = {"_", "-"}
_ROLES = ("fit", "validate")

_TOP_KEYS = {
    "model": "model name",
    "data_root": "folder of the records, relative to the study file",
    "columns": "column names",
    "units": "units of the columns",
    "records": "the records",
    "starts": "number of starts",
    "seed": "random seed",
    "warmup": "seconds left out of the measure at the start of each record",
    "bounds": "parameter bounds",
    "fixed": "fixed parameter values",
    "start": "start values of parameters",
    "free": "parameters to free from the model's default fixed set",
    "max_iter": "Ipopt iteration limit",
    "screen_iter": "Ipopt iterations per start before the best continues",
    "tol": "Ipopt tolerance",
    "start_spread": "spread of the random starts",
    "kappa_margin": "largest hysteresis stiffness allowed, relative to the nominal",
    "stability_factor": "largest kappa |v| h allowed for RK4",
    "max_substep": "largest RK4 sub-step (s)",
    "reference": "compare with the published UTFSM fit",
    "threads": "threads for the record maps",
    "model_options": "options of the model",
    "description": "free text",
    "velocity": "'column' (the v column as given), 'central' (central differences of x) "
    "or, with [signals], 'derived' (signals.velocity_filter)",
    "signals": "how raw record files are read (workbench.identify.signals)",
}


# -- study specification -------------------------------------------------------------------
@dataclass(frozen=True)
class RecordSpec:
    """One record of a study.

    Parameters
    ----------
    file
        File name relative to the data root.
    current
        Constant command input during the record (A for a damper); None when the record
        carries its input as a ``u`` column and no constant is declared.
    role
        ``"fit"`` or ``"validate"``.
    signals
        How the raw file is read (the study's ``[signals]`` with the record's own
        ``signals`` keys over it), or None for the plain path.
    part
        ``"fit"`` or ``"validate"``: which part of a split record this is; None unsplit.
    """

    file: str
    current: float | None
    role: str
    signals: SignalSpec | None = None
    part: str | None = None

    @property
    def label(self) -> str:
        """The record's name in results: the file, with ``:fit``/``:validate`` when split."""
        return self.file if self.part is None else f"{self.file}:{self.part}"


@dataclass(frozen=True)
class FitOptions:
    """Optional study keys, with their defaults.

    Parameters
    ----------
    starts
        Number of starts (convex guess, nominal, then seeded random), default 4 (the
        20-record Bouc–Wen fit stays near 2 min on 2 cores; more starts cost about
        3 Gauss–Newton iterations each).
    seed
        Seed of the random starts, default 0.
    warmup
        Time (s) at the start of each record left out of residuals and NRMSE (the
        simulation still starts at the first sample), default 0.
    max_iter
        Ipopt iteration limit of the final run, default 100.
    screen_iter
        Ipopt iterations each start gets before the best continues, default 3.
    tol
        Ipopt tolerance (scaled problem), default 1e-6.
    start_spread
        Standard deviation of the log-normal start perturbation, default 0.3.
    bounds
        Parameter name → (lower, upper) in SI, overriding the model's bounds.
    fixed
        Parameter name → value (SI) to hold fixed, besides the model's default set.
    start
        Parameter name → start value (SI) instead of the nominal. When n starts (or is
        fixed) away from its nominal, the β, γ scale coefficients not given here start
        so that β |z_s|ⁿ keeps its nominal value (z_s the nominal plateau at 0 A).
    free
        Names to release from the model's default fixed set.
    kappa_margin
        The fit may raise the hysteresis stiffness κ(i) at each record's current to this
        multiple of the nominal model's (default 1.5, i.e. β up to 2.25× for n = 2); the
        RK4 sub-steps are sized for that bound.
    stability_factor
        Largest ``κ |v| h`` allowed for the RK4 sub-steps, default 2.2 (RK4's real-axis
        limit is 2.785).
    max_substep
        Largest sub-step (s), default 1e-3.
    reference
        Evaluate the published UTFSM fit on the same records (docs/science.md §5), default True.
    threads
        Threads per record map, default the number of CPUs.
    model_options
        Keyword options of the model class (``current_max``, ``forms``,
        ``separate_gamma``, ``coil_lag``).
    """

    starts: int = 4
    seed: int = 0
    warmup: float = 0.0
    max_iter: int = 100
    screen_iter: int = 3
    tol: float = 1e-6
    start_spread: float = 0.3
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    fixed: dict[str, float] = field(default_factory=dict)
    start: dict[str, float] = field(default_factory=dict)
    free: tuple[str, ...] = ()
    kappa_margin: float = 1.5
    stability_factor: float = 2.2
    max_substep: float = 1e-3
    reference: bool = True
    threads: int = 0
    model_options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RecordStudy:
    """A validated record-based study.

    Attributes
    ----------
    path
        The study file.
    name
        The study's stem (used for results/ and data/actuators/).
    model
        Model name (a key of :data:`MODELS`).
    data_root
        Folder of the records.
    columns
        Column names in file order (``t``, ``x``, ``v``, ``F``; ``_`` skips a column;
        without ``v`` the velocity is the central difference of ``x``).
    units
        Column → unit name.
    records
        The records.
    options
        The optional keys.
    velocity
        ``"column"``: the model is driven by the v column as given; ``"central"``: by
        the central difference of x (second order; the UTFSM v column is the backward
        difference (x_k − x_k−1)/Δt, half a sample late). Default ``"column"`` when
        there is a v column, else ``"central"``. With ``[signals]``: ``"column"`` or
        ``"derived"`` (by ``signals.velocity_filter``, default without a v column).
    signals
        The study's ``[signals]`` table (raw-signal path), or None for the plain path;
        each record's own (merged) spec is in :attr:`RecordSpec.signals`.
    """

    path: Path
    name: str
    model: str
    data_root: Path
    columns: tuple[str, ...]
    units: dict[str, str]
    records: tuple[RecordSpec, ...]
    options: FitOptions
    velocity: str = "column"
    signals: SignalSpec | None = None

    def to_json(self) -> dict[str, Any]:
        """The resolved specification as plain data (with ``signals``: the declared
        processing of the raw files, and each record's own where it differs)."""
        opts = self.options

        def record(r: RecordSpec) -> dict[str, Any]:
            out: dict[str, Any] = {"file": r.file, "current": r.current, "role": r.role}
            if r.part is not None:
                out["part"] = r.part
            if r.signals is not None and r.signals != self.signals:
                out["signals"] = r.signals.to_json()
            return out

        return {
            "path": str(self.path),
            "model": self.model,
            "data_root": str(self.data_root),
            "columns": list(self.columns),
            "units": dict(self.units),
            "velocity": self.velocity,
            "signals": self.signals.to_json() if self.signals is not None else None,
            "records": [record(r) for r in self.records],
            "options": {
                "starts": opts.starts,
                "seed": opts.seed,
                "warmup": opts.warmup,
                "max_iter": opts.max_iter,
                "screen_iter": opts.screen_iter,
                "tol": opts.tol,
                "start_spread": opts.start_spread,
                "bounds": {k: list(v) for k, v in opts.bounds.items()},
                "fixed": dict(opts.fixed),
                "start": dict(opts.start),
                "free": list(opts.free),
                "kappa_margin": opts.kappa_margin,
                "stability_factor": opts.stability_factor,
                "max_substep": opts.max_substep,
                "reference": opts.reference,
                "threads": opts.threads,
                "model_options": opts.model_options,
            },
        }


def _number(
    value: Any,
    where: str,
    *,
    positive: bool = False,
    integer: bool = False,
    source: str | None = None,
) -> Any:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok and integer and not float(value).is_integer():
        ok = False
    if ok and not math.isfinite(float(value)):
        ok = False
    if ok and positive and not value > 0:
        ok = False
    if not ok:
        kind = "a positive " if positive else "a "
        kind += "integer" if integer else "number"
        raise InputError(f"{where} must be {kind}, got {value!r}", source)
    return int(value) if integer else float(value)


def make_element(
    model: str, model_options: dict[str, Any] | None = None, source: str | None = None
) -> ControlElement:
    """Build the element of a study's ``model`` with its ``model_options``.

    Parameters
    ----------
    model
        A key of :data:`MODELS`.
    model_options
        Keyword options of the class (e.g. ``current_max`` in A, ``forms``).
    source
        File name for error messages.
    """
    if model not in MODELS:
        raise InputError(
            f"key 'model': unknown model {model!r}; expected one of {sorted(MODELS)}", source
        )
    cls = MODELS[model]
    opts = dict(model_options or {})
    allowed = {
        "bouc_wen_modified": {"current_max", "forms", "separate_gamma", "coil_lag"},
        "mr_tanh": {"current_max", "coil_lag"},
    }[model]
    unknown = set(opts) - allowed
    if unknown:
        raise InputError(
            f"key 'model_options': unknown option(s) {sorted(unknown)} for {model!r}; "
            f"expected some of {sorted(allowed)}",
            source,
        )
    try:
        return cls(**opts)
    except InputError as exc:
        raise InputError(f"key 'model_options': {exc}", source) from exc


def load_study(
    path: str | os.PathLike[str], data_root: str | os.PathLike[str] | None = None
) -> RecordStudy:
    """Read and validate a record-based study file (TOML).

    Two ways to describe the record files: the plain path (``columns`` in file order,
    ``units``, whitespace- or comma-separated text) and the raw-signal path (a
    ``[signals]`` table, :mod:`workbench.identify.signals`: CSV of any delimiter with or
    without a header, or MAT variables; a column map, units, rates, velocity derived
    from the stroke, resampling, trimming and splitting). A record's own ``signals``
    table replaces the study's keys it names (e.g. its ``sample_rate``). A split record
    becomes two records, ``<file>:fit`` and ``<file>:validate``.

    Parameters
    ----------
    path
        The study file.
    data_root
        Folder of the records, overriding the study's ``data_root`` (which is relative
        to the study file's folder).

    Returns
    -------
    RecordStudy

    Raises
    ------
    InputError
        For a missing or malformed file, an unknown key, model, parameter, unit, quantity
        or role, a bound with lower > upper, or a study without fit records. The message
        names the file and the key.
    """
    raw = read_toml(path, "study")
    return study_from_table(raw, path, data_root)


def study_from_table(
    raw: dict[str, Any],
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    source: str | None = None,
) -> RecordStudy:
    """Validate a parsed record-based study table (what :func:`load_study` reads).

    Parameters
    ----------
    raw
        The study's TOML table.
    path
        The file it came from: its folder anchors a relative ``data_root``, its stem
        names the study.
    data_root
        Folder of the records, overriding the table's ``data_root``.
    source
        What error messages name as the source (default: ``path``).

    Returns
    -------
    RecordStudy

    Raises
    ------
    InputError
        As :func:`load_study`, naming ``source``.
    """
    path = Path(path)
    src = str(path) if source is None else source
    unknown = set(raw) - set(_TOP_KEYS)
    if unknown:
        raise InputError(
            f"unknown key(s) {sorted(unknown)}; expected some of {sorted(_TOP_KEYS)}", src
        )
    raw_signals = raw.get("signals")
    if raw_signals is not None and not isinstance(raw_signals, dict):
        raise InputError(f"key 'signals' must be a table, got {raw_signals!r}", src)
    for key in ("model", "records") + (("columns",) if raw_signals is None else ()):
        if key not in raw:
            raise InputError(f"missing key {key!r} ({_TOP_KEYS[key]})", src)
    model = raw["model"]
    if not isinstance(model, str) or model not in MODELS:
        raise InputError(
            f"key 'model': unknown model {model!r}; expected one of {sorted(MODELS)}", src
        )
    columns, units, named = _columns_and_units(raw, raw_signals, src)
    root = _data_root(raw, path, data_root, src)
    velocity = _velocity(raw, raw_signals, named, src)
    opts = _load_options(raw, src)
    element = make_element(model, opts.model_options, src)
    _check_parameter_keys(opts, element, model, src)
    study_signals = None
    if raw_signals is not None:
        study_signals = _signal_spec(raw_signals, "signals", element, model, velocity, src)
        columns = list(study_signals.quantities)
        input_unit = element.inputs[0].unit
        units = {
            q: study_signals.units.get(q, input_unit if q == "u" else _SI_UNITS[q]) for q in columns
        }
    records = _record_specs(raw, raw_signals, study_signals, element, model, velocity, src)
    if not any(r.role == "fit" for r in records):
        raise InputError("no record has role 'fit'; at least one is needed", src)
    return RecordStudy(
        path=path,
        name=path.stem,
        model=model,
        data_root=root,
        columns=tuple(columns),
        units=units,
        records=tuple(records),
        options=opts,
        velocity=velocity,
        signals=study_signals,
    )


def _columns_and_units(
    raw: dict[str, Any], raw_signals: dict[str, Any] | None, src: str
) -> tuple[list[str], dict[str, str], list[str]]:
    """Columns, their units and the named columns (plain path; empty with [signals])."""
    if raw_signals is not None:
        for key in ("columns", "units"):
            if key in raw:
                raise InputError(
                    f"key {key!r}: with a [signals] table the columns and units are given as "
                    f"signals.{key}",
                    src,
                )
        columns: list[str] = []
        units: dict[str, str] = {}
        named = (
            list(raw_signals.get("columns", {}).values())
            if isinstance(raw_signals.get("columns"), dict)
            else []
        )
    else:
        # columns and units (plain path)
        columns = raw["columns"]
        if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns):
            raise InputError(f"key 'columns' must be a list of names, got {columns!r}", src)
        for c in columns:
            if c not in _UNITS and c not in _SKIP_COLUMNS:
                raise InputError(
                    f"key 'columns': unknown column {c!r}; expected t, x, v, F or '_' to skip",
                    src,
                )
        named = [c for c in columns if c not in _SKIP_COLUMNS]
        if len(set(named)) != len(named):
            raise InputError(f"key 'columns': repeated column name in {columns!r}", src)
        for c in ("t", "x", "F"):
            if c not in named:
                raise InputError(f"key 'columns': column {c!r} is required, got {columns!r}", src)
        units_raw = raw.get("units", {})
        if not isinstance(units_raw, dict):
            raise InputError(f"key 'units' must be a table, got {units_raw!r}", src)
        units = {c: _SI_UNITS[c] for c in named}
        for c, u in units_raw.items():
            if c not in named:
                raise InputError(f"key 'units.{c}': no such column in {columns!r}", src)
            if u not in _UNITS[c]:
                raise InputError(
                    f"key 'units.{c}': unknown unit {u!r}; expected one of {sorted(_UNITS[c])}",
                    src,
                )
            units[c] = u
    return columns, units, named


def _data_root(
    raw: dict[str, Any],
    path: Path,
    data_root: str | os.PathLike[str] | None,
    src: str,
) -> Path:
    """The records' folder: the one given, else ``data_root`` relative to the study."""
    if data_root is not None:
        root = Path(data_root)
    else:
        if "data_root" not in raw:
            raise InputError("missing key 'data_root' (and no data root given)", src)
        if not isinstance(raw["data_root"], str):
            raise InputError(f"key 'data_root' must be a string, got {raw['data_root']!r}", src)
        root = (path.parent / raw["data_root"]).resolve()
    return root


def _velocity(
    raw: dict[str, Any], raw_signals: dict[str, Any] | None, named: list[str], src: str
) -> str:
    """The ``velocity`` key, checked against the path and the columns."""
    if raw_signals is not None:
        velocity = raw.get("velocity", "column" if "v" in named else "derived")
        if velocity not in ("column", "derived"):
            raise InputError(
                f"key 'velocity': {velocity!r}; expected 'column' or 'derived' (with [signals])",
                src,
            )
    else:
        velocity = raw.get("velocity", "column" if "v" in named else "central")
        if velocity not in ("column", "central"):
            raise InputError(f"key 'velocity': {velocity!r}; expected 'column' or 'central'", src)
        if velocity == "column" and "v" not in named:
            raise InputError("key 'velocity' = 'column' but there is no v column", src)
    return velocity


def _check_parameter_keys(opts: FitOptions, element: ControlElement, model: str, src: str) -> None:
    """The parameter names in ``bounds``, ``fixed``, ``start`` and ``free`` exist."""
    names = set(element.parameter_names)
    for key, table in (("bounds", opts.bounds), ("fixed", opts.fixed), ("start", opts.start)):
        for name in table:
            if name not in names:
                raise InputError(
                    f"key '{key}.{name}': unknown parameter for model {model!r}; expected "
                    f"one of {sorted(names)}",
                    src,
                )
    both = set(opts.free) & set(opts.fixed)
    if both:
        raise InputError(f"keys 'free' and 'fixed' both name {sorted(both)}", src)
    for name in opts.free:
        if name not in names:
            raise InputError(
                f"key 'free': unknown parameter {name!r} for model {model!r}; expected one "
                f"of {sorted(names)}",
                src,
            )


def _signal_spec(
    table: dict[str, Any],
    where: str,
    element: ControlElement,
    model: str,
    velocity: str,
    src: str,
) -> SignalSpec:
    """A ``[signals]`` table, parsed and checked against the model and the velocity."""
    spec = parse_signal_spec(table, where, src, element.inputs[0].unit)
    if "u" in spec.quantities and len(element.inputs) != 1:
        raise InputError(
            f"key '{where}.columns': one input column 'u' but model {model!r} has "
            f"{len(element.inputs)} inputs",
            src,
        )
    if velocity == "column" and "v" not in spec.quantities:
        raise InputError(f"key 'velocity' = 'column' but {where}.columns maps no 'v'", src)
    if velocity == "derived" and spec.velocity_filter is None:
        raise InputError(
            f"key '{where}.velocity_filter' missing: the velocity is derived from the "
            "stroke (no v column, or velocity = 'derived'); expected e.g. { method = "
            "'butterworth', cutoff_hz = 25.0 }",
            src,
        )
    return spec


def _record_specs(
    raw: dict[str, Any],
    raw_signals: dict[str, Any] | None,
    study_signals: SignalSpec | None,
    element: ControlElement,
    model: str,
    velocity: str,
    src: str,
) -> list[RecordSpec]:
    """The ``records`` array: each record's file, current, role and signals (a split
    record gives its fit and its validation part)."""
    recs_raw = raw["records"]
    if not isinstance(recs_raw, list) or not recs_raw:
        raise InputError("key 'records' must be a non-empty array of tables", src)
    records = []
    for k, rec in enumerate(recs_raw):
        where = f"records[{k}]"
        if not isinstance(rec, dict):
            raise InputError(f"key '{where}' must be a table, got {rec!r}", src)
        allowed = {"file", "current", "role"} | ({"signals"} if raw_signals is not None else set())
        extra = set(rec) - allowed
        if extra:
            raise InputError(
                f"key '{where}': unknown key(s) {sorted(extra)}; expected some of "
                f"{sorted(allowed)}",
                src,
            )
        if "file" not in rec or not isinstance(rec["file"], str):
            raise InputError(f"key '{where}.file' missing or not a string", src)
        spec = study_signals
        if "signals" in rec:
            if not isinstance(rec["signals"], dict):
                raise InputError(f"key '{where}.signals' must be a table", src)
            assert raw_signals is not None  # 'signals' is allowed only with [signals]
            spec = _signal_spec(
                {**raw_signals, **rec["signals"]}, f"{where}.signals", element, model, velocity, src
            )
        records += _record_entries(rec, where, spec, element, src)
    return records


def _record_entries(
    rec: dict[str, Any], where: str, spec: SignalSpec | None, element: ControlElement, src: str
) -> list[RecordSpec]:
    """One record's current (checked against the input range) and role."""
    lo_in, hi_in = element.input_bounds()
    input_unit = element.inputs[0].unit
    has_u = spec is not None and "u" in spec.quantities
    if "current" not in rec and not has_u:
        raise InputError(f"key '{where}.current' missing ({rec['file']})", src)
    cur = None
    if "current" in rec:
        cur = _number(rec["current"], f"key '{where}.current' ({rec['file']})", source=src)
        if not lo_in[0] <= cur <= hi_in[0]:
            raise InputError(
                f"key '{where}.current' ({rec['file']}): {cur} {input_unit} outside the "
                f"input range [{lo_in[0]}, {hi_in[0]}] {input_unit}",
                src,
            )
    if spec is not None and spec.split:
        if "role" in rec:
            raise InputError(
                f"key '{where}.role' ({rec['file']}): a split record has both roles "
                "(its first part is fitted, the rest validates); remove 'role'",
                src,
            )
        return [
            RecordSpec(rec["file"], cur, "fit", spec, "fit"),
            RecordSpec(rec["file"], cur, "validate", spec, "validate"),
        ]
    role = rec.get("role", "fit")
    if role not in _ROLES:
        raise InputError(
            f"key '{where}.role' ({rec['file']}): {role!r}; expected 'fit' or 'validate'",
            src,
        )
    return [RecordSpec(rec["file"], cur, role, spec)]


def _load_options(raw: dict[str, Any], src: str) -> FitOptions:
    kw: dict[str, Any] = {}
    ints = {"starts": True, "seed": False, "max_iter": True, "screen_iter": False, "threads": False}
    for key, positive in ints.items():
        if key in raw:
            kw[key] = _number(raw[key], f"key {key!r}", positive=positive, integer=True, source=src)
            if kw[key] < 0:
                raise InputError(f"key {key!r} must not be negative, got {raw[key]!r}", src)
    floats = {
        "tol": True,
        "start_spread": False,
        "kappa_margin": True,
        "stability_factor": True,
        "max_substep": True,
        "warmup": False,
    }
    for key, positive in floats.items():
        if key in raw:
            kw[key] = _number(raw[key], f"key {key!r}", positive=positive, source=src)
            if kw[key] < 0:
                raise InputError(f"key {key!r} must not be negative, got {raw[key]!r}", src)
    if "stability_factor" in kw and kw["stability_factor"] >= 2.785:
        raise InputError(
            f"key 'stability_factor' = {kw['stability_factor']}: RK4 is unstable beyond "
            "2.785; expected a smaller value",
            src,
        )
    if "reference" in raw:
        if not isinstance(raw["reference"], bool):
            raise InputError(
                f"key 'reference' must be true or false, got {raw['reference']!r}", src
            )
        kw["reference"] = raw["reference"]
    if "bounds" in raw:
        if not isinstance(raw["bounds"], dict):
            raise InputError("key 'bounds' must be a table name = [lower, upper]", src)
        bounds = {}
        for name, pair in raw["bounds"].items():
            where = f"key 'bounds.{name}'"
            if not isinstance(pair, list) or len(pair) != 2:
                raise InputError(f"{where} must be [lower, upper], got {pair!r}", src)
            lo = _number(pair[0], where, source=src)
            hi = _number(pair[1], where, source=src)
            if lo > hi:
                raise InputError(f"{where}: lower bound {lo} > upper bound {hi}", src)
            bounds[name] = (lo, hi)
        kw["bounds"] = bounds
    if "fixed" in raw:
        if not isinstance(raw["fixed"], dict):
            raise InputError("key 'fixed' must be a table name = value", src)
        kw["fixed"] = {
            n: _number(v, f"key 'fixed.{n}'", source=src) for n, v in raw["fixed"].items()
        }
    if "start" in raw:
        if not isinstance(raw["start"], dict):
            raise InputError("key 'start' must be a table name = value", src)
        kw["start"] = {
            n: _number(v, f"key 'start.{n}'", source=src) for n, v in raw["start"].items()
        }
    if "free" in raw:
        free = raw["free"]
        if not isinstance(free, list) or not all(isinstance(n, str) for n in free):
            raise InputError(f"key 'free' must be a list of names, got {free!r}", src)
        kw["free"] = tuple(free)
    if "model_options" in raw:
        if not isinstance(raw["model_options"], dict):
            raise InputError("key 'model_options' must be a table", src)
        kw["model_options"] = dict(raw["model_options"])
    try:
        return FitOptions(**kw)
    except InputError as exc:  # pragma: no cover - _number raises with the key already
        raise InputError(str(exc), src) from exc
