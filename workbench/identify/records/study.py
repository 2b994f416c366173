"""Study files of record-based identification: the TOML keys, their validation and
the element a study names (docs/science.md §5)."""

from __future__ import annotations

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
from workbench.tomlfile import Section, read_toml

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

#: Reference fits a study may name (key ``reference``): name → what it is and where it
#: comes from. A study evaluates its reference on the same records by the same code and
#: reports its NRMSE beside the fit's; a study without one reports none. ``true`` in a
#: study file is read as ``"utfsm"`` (the key was a bool before it named a reference).
REFERENCES: dict[str, str] = {
    "utfsm": "published UTFSM fit: the modified Bouc–Wen model fitted by the source of the "
    "UTFSM records (thesis at Universidad Técnica Federico Santa María, repository "
    "DanielMaurelE/vRTHS_AMBC_MRdamper, MIT) over its 20 sinusoidal tests; A = 300, n = 2, "
    "γ = β; docs/science.md §5",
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
    "reference": f"the reference fit evaluated beside the fit, one of {sorted(REFERENCES)}, "
    "or false (none)",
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
        Name of the reference fit evaluated on the same records (a key of
        :data:`REFERENCES`: ``"utfsm"``, the published UTFSM fit, docs/science.md §5), or
        None (default): no reference. ``True`` is read as ``"utfsm"``, ``False`` as None.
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
    reference: str | None = None
    threads: int = 0
    model_options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        ref = self.reference
        if ref is True:
            object.__setattr__(self, "reference", "utfsm")
        elif ref is False:
            object.__setattr__(self, "reference", None)
        elif ref is not None and ref not in REFERENCES:
            raise InputError(
                f"key 'reference': unknown reference {ref!r}; expected one of "
                f"{sorted(REFERENCES)} or false (none)"
            )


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
        "bouc_wen_modified": {
            "current_max",
            "forms",
            "separate_gamma",
            "coil_lag",
            "force_offset",
            "input",
        },
        "mr_tanh": {"current_max", "coil_lag", "force_offset", "input"},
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
    top = Section(raw, "", src, style="key")
    top.expect(_TOP_KEYS)
    raw_signals = top.table("signals").data if top.has("signals") else None
    model = top.get("model", str, what=f"a {_TOP_KEYS['model']}, one of {sorted(MODELS)}")
    recs_raw = top.get(
        "records", list, what=f"a non-empty array of tables ({_TOP_KEYS['records']})"
    )
    if raw_signals is None:
        top.get("columns", list, what=f"a list of names ({_TOP_KEYS['columns']})")
    if model not in MODELS:
        raise InputError(
            f"key 'model': unknown model {model!r}; expected one of {sorted(MODELS)}", src
        )
    columns, units, named = _columns_and_units(top, raw_signals, src)
    root = _data_root(top, path, data_root)
    velocity = _velocity(raw, raw_signals, named, src)
    opts = _load_options(top, src)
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
    records = _record_specs(recs_raw, raw_signals, study_signals, element, model, velocity, src)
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
    top: Section, raw_signals: dict[str, Any] | None, src: str
) -> tuple[list[str], dict[str, str], list[str]]:
    """Columns, their units and the named columns (plain path; empty with [signals]).

    Parameters
    ----------
    top : Section
        The study's top level.
    raw_signals : dict or None
        The study's ``[signals]`` table, or ``None`` (the plain path).
    src : str
        The study file, for the messages.

    Returns
    -------
    tuple
        The columns in file order, column → unit name, the named columns.
    """
    raw = top.data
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
        return columns, units, named
    # columns and units (plain path)
    columns = raw["columns"]
    if not all(isinstance(c, str) for c in columns):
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
    given = top.table("units", {})
    units = {c: _SI_UNITS[c] for c in named}
    for c, u in given.data.items():
        if c not in named:
            raise given.error(c, f"no such column in {columns!r}")
        if u not in _UNITS[c]:
            raise given.error(c, f"unknown unit {u!r}; expected one of {sorted(_UNITS[c])}")
        units[c] = u
    return columns, units, named


def _data_root(top: Section, path: Path, data_root: str | os.PathLike[str] | None) -> Path:
    """The records' folder: the one given, else ``data_root`` relative to the study.

    Parameters
    ----------
    top : Section
        The study's top level.
    path : pathlib.Path
        The study file (its folder anchors a relative ``data_root``).
    data_root : path-like or None
        The folder given instead of the study's ``data_root``, or ``None``.

    Returns
    -------
    pathlib.Path
    """
    if data_root is not None:
        return Path(data_root)
    what = f"a string ({_TOP_KEYS['data_root']}; no data root was given)"
    return (path.parent / top.get("data_root", str, what=what)).resolve()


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
    recs_raw: list[Any],
    raw_signals: dict[str, Any] | None,
    study_signals: SignalSpec | None,
    element: ControlElement,
    model: str,
    velocity: str,
    src: str,
) -> list[RecordSpec]:
    """The ``records`` array: each record's file, current, role and signals (a split
    record gives its fit and its validation part).

    Parameters
    ----------
    recs_raw : list
        The study's ``records``.
    raw_signals : dict or None
        The study's ``[signals]`` table, or ``None`` (the plain path).
    study_signals : SignalSpec or None
        The study's parsed ``[signals]``, or ``None``.
    element : ControlElement
        The study's element (its input range and unit).
    model : str
        The study's model name, for the messages.
    velocity : str
        The study's ``velocity``.
    src : str
        The study file, for the messages.

    Returns
    -------
    list of RecordSpec
    """
    if not recs_raw:
        raise InputError("key 'records': expected a non-empty array of tables, got []", src)
    records = []
    for k, rec in enumerate(recs_raw):
        sec = Section(rec, f"records[{k}]", src, style="key")
        sec.expect(
            {"file", "current", "role"} | ({"signals"} if raw_signals is not None else set())
        )
        sec.get("file", str)
        spec = study_signals
        if sec.has("signals"):
            own = sec.table("signals")
            assert raw_signals is not None  # 'signals' is allowed only with [signals]
            table = {**raw_signals, **own.data}
            spec = _signal_spec(table, own.where, element, model, velocity, src)
        records += _record_entries(sec, spec, element, src)
    return records


def _record_entries(
    sec: Section, spec: SignalSpec | None, element: ControlElement, src: str
) -> list[RecordSpec]:
    """One record's current (checked against the input range) and role.

    Parameters
    ----------
    sec : Section
        The record (``records[i]``), its ``file`` checked.
    spec : SignalSpec or None
        How its file is read, or ``None`` (the plain path).
    element : ControlElement
        The study's element (its input range and unit).
    src : str
        The study file, for the messages.

    Returns
    -------
    list of RecordSpec
        The record, or its fit and its validation part when split.
    """
    rec, where = sec.data, sec.where
    lo_in, hi_in = element.input_bounds()
    input_unit = element.inputs[0].unit
    has_u = spec is not None and "u" in spec.quantities
    if "current" not in rec and not has_u:
        raise InputError(f"key '{where}.current' missing ({rec['file']})", src)
    cur = sec.number("current", None, input_unit)
    if cur is not None and not lo_in[0] <= cur <= hi_in[0]:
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


#: The number keys of a study: key → (unit, whole number, above zero); a key not above
#: zero must not be negative.
_NUMBER_KEYS: dict[str, tuple[str, bool, bool]] = {
    "starts": ("", True, True),
    "seed": ("", True, False),
    "max_iter": ("", True, True),
    "screen_iter": ("", True, False),
    "threads": ("", True, False),
    "tol": ("", False, True),
    "start_spread": ("", False, False),
    "kappa_margin": ("", False, True),
    "stability_factor": ("", False, True),
    "max_substep": ("s", False, True),
    "warmup": ("s", False, False),
}


def _load_options(top: Section, src: str) -> FitOptions:
    """The optional keys of a study (:class:`FitOptions`).

    Parameters
    ----------
    top : Section
        The study's top level.
    src : str
        The study file, for the messages.

    Returns
    -------
    FitOptions
    """
    kw: dict[str, Any] = {}
    for key, (unit, integer, positive) in _NUMBER_KEYS.items():
        if not top.has(key):
            continue
        if positive:
            kw[key] = top.positive(key, unit=unit, integer=integer)
        else:
            kw[key] = top.number(key, unit=unit, integer=integer)
            if kw[key] < 0:
                raise top.error(key, f"must not be negative, got {top.data[key]!r}")
    if "stability_factor" in kw and kw["stability_factor"] >= 2.785:
        raise InputError(
            f"key 'stability_factor' = {kw['stability_factor']}: RK4 is unstable beyond "
            "2.785; expected a smaller value",
            src,
        )
    if top.has("reference"):  # a name, or true/false; FitOptions checks the name
        what = f"a reference name, one of {sorted(REFERENCES)}, or false (no reference)"
        kw["reference"] = top.get("reference", (str, bool), what=what)
    kw |= _parameter_tables(top, src)
    if top.has("free"):
        free = top.get("free", list, what="a list of names")
        if not all(isinstance(n, str) for n in free):
            raise InputError(f"key 'free' must be a list of names, got {free!r}", src)
        kw["free"] = tuple(free)
    if top.has("model_options"):
        kw["model_options"] = dict(top.get("model_options", dict))
    try:
        return FitOptions(**kw)
    except InputError as exc:  # an unknown reference name (the getters name the file)
        raise InputError(str(exc), src) from exc


def _parameter_tables(top: Section, src: str) -> dict[str, Any]:
    """The study's ``bounds``, ``fixed`` and ``start`` tables, those it gives.

    Parameters
    ----------
    top : Section
        The study's top level.
    src : str
        The study file, for the messages.

    Returns
    -------
    dict
        ``bounds``: name → (lower, upper), ``fixed`` and ``start``: name → value (SI).
    """
    kw: dict[str, Any] = {}
    if top.has("bounds"):
        table = top.get("bounds", dict, what="a table name = [lower, upper]")
        bounds = Section(table, "bounds", src, style="key")
        kw["bounds"] = {name: bounds.interval(name) for name in bounds.data}
    for key in ("fixed", "start"):
        if top.has(key):
            values = Section(top.get(key, dict, what="a table name = value"), key, src, "key")
            kw[key] = {name: values.number(name) for name in values.data}
    return kw
