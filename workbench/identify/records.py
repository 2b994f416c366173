"""Record-based identification of control elements (docs/science.md §5).

A study (TOML) names a model, a folder of measured records (stroke, velocity and force
against time, each at one constant command input) and the role of each record: fitted
or held out for validation. The fit simulates the element along the measured motion
over each whole record (not one step ahead) from y(0) = x(0), z(0) = 0 (docs/science.md §5),
all fit records at once, and minimises ``½ Σ_records NRMSE²``: the residual of record j
is ``(F_model − F_meas)/‖F_meas − mean(F_meas)‖₂`` on its evaluated samples, so each
record weighs like its NRMSE.

Method
------
* Simulation: classical RK4 in sub-steps within each sample, the measured stroke and
  velocity interpolated linearly (:func:`workbench.actuators.mr_damper.rk4_step`),
  as a CasADi ``mapaccum`` (no Python loop over time): every sample interval is cut
  into its record's sub-steps, the records are laid end to end (a reset flag restarts
  the states at each record's start) in as many balanced chains as threads, and the
  chains run in parallel (``map(..., "thread")``).
  Sub-steps per record: enough that ``h ≤ max_substep`` and that the stiffest
  hysteresis mode allowed stays inside RK4's stability region,
  ``κ_b(i) · max|v| · h ≤ stability_factor`` (docs/science.md §6: time constants near
  0.3 ms at 100 mm/s), with ``κ_b(i)`` = ``kappa_margin`` × the start model's κ at
  the record's current; the fit holds both hysteresis branches below κ_b as
  constraints (``BoucWenDamper.stiffness_constraints``). The result reports the change
  of every NRMSE when the sub-steps are doubled (step halving).
* Time-varying input: a record with ``u`` (one input value per sample) drives the
  element's own :meth:`~ControlElement.dynamics` and :meth:`~ControlElement.force`
  (with a coil lag ``di_eff/dt = (u − i_eff)/τ``, the lag starting steady at
  i_eff(0) = u_0), u held over each sample (zero-order hold, u_k on [t_k, t_k+1), so a
  switching command stays sharp and each RK4 sub-step sees a smooth right-hand side);
  then ``tau_coil`` is fitted with the rest, the sensitivities run in every free
  parameter, the stiffness bounds hold at each input the record visits, and the convex
  start (which groups samples by constant current) is skipped.
* Derivatives: exact, forward-mode AD through the simulation, but only in the few
  quantities that enter the dynamics at each record's constant current
  (:class:`~workbench.actuators.mr_damper.ConstantInputForm`: for Bouc–Wen
  α/(c0+c1), c0/(c0+c1), β, γ), one forward sweep with a seed per quantity, chained to
  the parameters by the symbolic chain rule.
* Solver: Ipopt through CasADi ``nlpsol`` on the scaled parameters ``θ = p/scale``
  (``scale = max(|start value|, 0.01 (upper − lower))``) within bounds, with a Gauss–Newton
  Hessian: the ``hess_lag`` option is ``σ JᵀJ`` (+ the exact Hessian of the small
  constraint functions), ``grad_f = Jᵀr``; r and J are computed once per iterate and
  cached. Constraints: the element's admissible quantities (for Bouc–Wen α, c0, c1
  and β or γ ± β) stay non-negative on 11 currents across the input range, and the
  stiffness bounds hold at every record's current. A final Ipopt iterate worse than the
  best screened point is not kept (the status still reports the final run).
* Starts: a convex initial guess by bounded least squares in cvxpy (the algebraic
  model is linear in c, k, f0, α for a given β: a small grid of β; for Bouc–Wen the
  force is linear in c1 α/(c0+c1), c0 c1/(c0+c1), k1 and k1 x0 for a given hysteresis
  trajectory z, taken from the nominal model; see :func:`convex_start`), the nominal
  values, and seeded log-normal perturbations of the better of the two (redrawn when
  they break a constraint). Every start
  runs ``screen_iter`` Ipopt iterations; the best continues to convergence.
* Uncertainty: the Gauss–Newton covariance ``s² (JᵀJ)⁻¹`` at the optimum, with the
  residual variance taken per record (:func:`gauss_newton_covariance`; one variance
  for all records gives exactly ``s² (JᵀJ)⁻¹``, ``s² = ‖r‖²/(m − p)``). The residuals of
  smoothed records are correlated, so these errors are optimistic there; on data with
  white noise they are the usual asymptotic ones.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from workbench.actuators.base import ControlElement
from workbench.actuators.mr_damper import (
    CURRENT_LAWS,
    AlgebraicDamper,
    BoucWenDamper,
    ConstantInputForm,
    FrequencyResponse,
    frequency_response,
    published_utfsm_parameters,
    rk4_step,
)
from workbench.errors import InputError
from workbench.identify.signals import (
    UNITS,
    SignalSpec,
    parse_signal_spec,
    read_signals,
    split_signals,
)
from workbench.jsonsafe import json_safe
from workbench.outputs import install_text, write_csv, write_figure, write_text
from workbench.tomlfile import read_toml

__all__ = [
    "MODELS",
    "FitOptions",
    "IdentificationResult",
    "MeasuredRecord",
    "RecordFit",
    "RecordSpec",
    "RecordStudy",
    "convex_start",
    "fit_records",
    "gauss_newton_covariance",
    "install_fit",
    "load_installed_fit",
    "load_records",
    "load_study",
    "make_element",
    "nrmse",
    "run_study",
    "simulate_force",
    "study_from_table",
    "record_currents",
    "record_substeps",
]

log = logging.getLogger(__name__)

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
    # data root
    if data_root is not None:
        root = Path(data_root)
    else:
        if "data_root" not in raw:
            raise InputError("missing key 'data_root' (and no data root given)", src)
        if not isinstance(raw["data_root"], str):
            raise InputError(f"key 'data_root' must be a string, got {raw['data_root']!r}", src)
        root = (path.parent / raw["data_root"]).resolve()
    # velocity input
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
    # options
    opts = _load_options(raw, src)
    element = make_element(model, opts.model_options, src)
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
    lo_in, hi_in = element.input_bounds()
    input_unit = element.inputs[0].unit

    def signal_spec(table: dict[str, Any], where: str) -> SignalSpec:
        spec = parse_signal_spec(table, where, src, input_unit)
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

    study_signals = signal_spec(raw_signals, "signals") if raw_signals is not None else None
    if study_signals is not None:
        columns = list(study_signals.quantities)
        units = {
            q: study_signals.units.get(q, input_unit if q == "u" else _SI_UNITS[q]) for q in columns
        }
    # records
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
            spec = signal_spec({**raw_signals, **rec["signals"]}, f"{where}.signals")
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
            records.append(RecordSpec(rec["file"], cur, "fit", spec, "fit"))
            records.append(RecordSpec(rec["file"], cur, "validate", spec, "validate"))
            continue
        role = rec.get("role", "fit")
        if role not in _ROLES:
            raise InputError(
                f"key '{where}.role' ({rec['file']}): {role!r}; expected 'fit' or 'validate'",
                src,
            )
        records.append(RecordSpec(rec["file"], cur, role, spec))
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


# -- measured records ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class MeasuredRecord:
    """One measured record in SI units.

    Attributes
    ----------
    file
        File name as in the study.
    role
        ``"fit"`` or ``"validate"``.
    current
        Constant input (A).
    path
        Full path of the file.
    t, x, v, force
        Time (s), stroke (m), stroke velocity driving the model (m/s), force (N).
    v_column
        The velocity column as given (m/s), or None.
    u
        The input as it varies, one value per sample in SI (A, V or Pa), or None when
        the record holds the constant input ``current`` throughout.
    signals
        On the raw-signal path, what reading the file did
        (:attr:`workbench.identify.signals.RecordSignals.info`: rates, time column,
        resampling, clipped input samples, ...); None on the plain path.
    """

    file: str
    role: str
    current: float
    path: Path
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)
    v_column: np.ndarray | None = field(default=None, repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    signals: dict[str, Any] | None = None


def _parse_table(path: Path, ncols: int) -> tuple[np.ndarray, np.ndarray]:
    """Numbers of a whitespace- or comma-separated file, checking every line."""
    rows = []
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read record: {exc}", str(path)) from exc
    for lineno, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].replace(",", " ").split()
        if not body:
            continue
        if len(body) != ncols:
            raise InputError(
                f"line {lineno}: {len(body)} columns, expected {ncols} (key 'columns')",
                str(path),
            )
        try:
            vals = [float(b) for b in body]
        except ValueError as exc:
            raise InputError(f"line {lineno}: not a number in {line.strip()!r}", str(path)) from exc
        if not all(math.isfinite(v) for v in vals):
            raise InputError(f"line {lineno}: NaN or infinite value in {line.strip()!r}", str(path))
        rows.append((lineno, vals))
    if len(rows) < 3:
        raise InputError(f"{len(rows)} data lines, expected at least 3", str(path))
    data = np.array([r[1] for r in rows], dtype=float)
    data_lines = np.array([r[0] for r in rows])
    return data, data_lines


def load_record(study: RecordStudy, spec: RecordSpec) -> MeasuredRecord:
    """Read one record of a study and convert it to SI.

    With ``spec.signals`` the file goes through the raw-signal path
    (:func:`workbench.identify.signals.read_signals`, then the split part
    ``spec.part``); the record is named ``spec.label``. A record with a ``u`` column and
    no declared ``current`` gets the mean of ``u`` as its ``current``.

    Parameters
    ----------
    study
        The study (data root, columns, units, velocity, model).
    spec
        One of its records.

    Returns
    -------
    MeasuredRecord
        In SI: time (s), stroke (m), velocity (m/s), force (N), input ``u`` (A, V, Pa).

    Raises
    ------
    InputError
        Missing file, wrong number of columns, a non-number or NaN, time not strictly
        increasing, or a stroke without excitation; the message names the file and line.
        On the raw-signal path also a missing column or variable, an unknown unit, rates
        that cannot be reconciled, and an input out of its physical range.
    """
    path = study.data_root / spec.file
    if not path.is_file():
        raise InputError(
            f"record file not found: {path} (key records.file = {spec.file!r}, data root "
            f"{study.data_root})",
            str(study.path),
        )
    u = None
    info = None
    current = spec.current
    if spec.signals is not None:
        channel = make_element(study.model, study.options.model_options, str(study.path)).inputs[0]
        sig = read_signals(
            path,
            spec.signals,
            channel.unit,
            (channel.lower, channel.upper),
            derive=study.velocity == "derived",
        )
        if spec.part is not None:
            sig = split_signals(sig, spec.signals, str(path))[0 if spec.part == "fit" else 1]
        t, x, force, v_column, u, info = sig.t, sig.x, sig.force, sig.v, sig.u, sig.info
        v = v_column if study.velocity == "column" else sig.v_derived
        assert v is not None  # load_study requires a v column or a velocity filter
        if current is None:
            assert u is not None  # load_study requires a current or a u column
            current = float(np.mean(u))
    else:
        data, lines = _parse_table(path, len(study.columns))
        cols = {c: data[:, k] for k, c in enumerate(study.columns) if c not in _SKIP_COLUMNS}
        t = cols["t"] * _UNITS["t"][study.units["t"]]
        bad = np.nonzero(np.diff(t) <= 0)[0]
        if bad.size:
            k = bad[0] + 1
            raise InputError(
                f"line {lines[k]}: time {t[k]} s does not increase (previous {t[k - 1]} s)",
                str(path),
            )
        x = cols["x"] * _UNITS["x"][study.units["x"]]
        v_column = cols["v"] * _UNITS["v"][study.units["v"]] if "v" in cols else None
        v = v_column if study.velocity == "column" else np.gradient(x, t)
        force = cols["F"] * _UNITS["F"][study.units["F"]]
    if np.ptp(x) <= 1e-9 or np.ptp(v) <= 1e-12:
        raise InputError(
            f"no excitation: the stroke is constant (peak-to-peak {np.ptp(x):.3g} m); "
            "a record must move the element",
            str(path),
        )
    if np.ptp(force) <= 0:
        raise InputError("the force is constant: NRMSE is undefined", str(path))
    assert current is not None
    return MeasuredRecord(
        spec.label, spec.role, current, path, t, x, v, force, v_column, u, signals=info
    )


def load_records(study: RecordStudy) -> tuple[MeasuredRecord, ...]:
    """Read all records of a study (see :func:`load_record`)."""
    return tuple(load_record(study, spec) for spec in study.records)


def _mask(rec: MeasuredRecord, warmup: float, source: str | None = None) -> np.ndarray:
    mask = rec.t >= rec.t[0] + warmup - 1e-12
    if mask.sum() < 3:
        raise InputError(
            f"key 'warmup' = {warmup:g} s leaves fewer than 3 samples of {rec.file} "
            f"(record lasts {rec.t[-1] - rec.t[0]:.3f} s)",
            source,
        )
    return mask


def nrmse(model: np.ndarray, measured: np.ndarray) -> float:
    """NRMSE of docs/science.md §5: ‖F_model − F_meas‖₂ / ‖F_meas − mean(F_meas)‖₂.

    Parameters
    ----------
    model, measured
        Modelled and measured force (N) over the evaluated samples.
    """
    m = np.asarray(measured, dtype=float)
    return float(np.linalg.norm(np.asarray(model, dtype=float) - m) / np.linalg.norm(m - m.mean()))


# -- simulation along records --------------------------------------------------------------
def _kappa_bound(
    element: ControlElement, current: float, options: FitOptions, p_ref: np.ndarray
) -> float | None:
    """Largest hysteresis stiffness κ (1/m) allowed at a current, or None without one:
    ``kappa_margin`` times κ of the start parameters ``p_ref``."""
    if not hasattr(element, "hysteresis_rate"):
        return None
    return options.kappa_margin * float(ca.DM(element.hysteresis_rate(p_ref, current)))


def record_substeps(
    element: ControlElement,
    rec: MeasuredRecord,
    options: FitOptions | None = None,
    p_ref: np.ndarray | None = None,
) -> int:
    """RK4 sub-steps per sample of one record (see module docstring).

    Parameters
    ----------
    element
        The element.
    rec
        The record (its sampling and peak velocity count).
    options
        Fit options (``max_substep``, ``kappa_margin``, ``stability_factor``); default
        :class:`FitOptions`.
    p_ref
        Parameters whose hysteresis stiffness, times ``kappa_margin``, bounds the fit's;
        default the element's values.

    ``h ≤ max_substep`` and ``κ_bound(i) · max|v| · h ≤ stability_factor``: on the
    loading branch the driving velocity |ẋ − ẏ| stays below |ẋ| (α, c0, c1 ≥ 0); κ_bound
    at every input the record visits (:func:`record_currents`). With a varying input
    and a coil lag also ``h/τ_min ≤ stability_factor``, τ_min the smallest lag the fit
    may reach (the lower bound of ``tau_coil``).
    """
    options = options or FitOptions()
    p_ref = element.parameter_vector() if p_ref is None else p_ref
    if not element.states:
        return 0
    h = float(np.max(np.diff(rec.t)))
    m = math.ceil(h / options.max_substep - 1e-9)
    bounds = [_kappa_bound(element, i, options, p_ref) for i in record_currents(rec)]
    kappa = max((b for b in bounds if b is not None), default=None)
    if kappa is not None:
        vmax = float(np.max(np.abs(rec.v)))
        m = max(m, math.ceil(h * kappa * vmax / options.stability_factor - 1e-9))
    tau = _lag_floor(element, rec, options, p_ref)
    if tau is not None:
        # the coil lag di/dt = (u − i)/τ relaxes at 1/τ: h/τ ≤ stability_factor
        m = max(m, math.ceil(h / (tau * options.stability_factor) - 1e-9))
    return max(1, m)


def record_currents(rec: MeasuredRecord) -> list[float]:
    """The inputs a record visits (A for a damper): its constant ``current``, or for a
    time-varying input ``u`` its distinct values (11 points across its range when it
    takes more than 11). The hysteresis stiffness bound and the sub-steps hold at each.

    Parameters
    ----------
    rec
        A measured record.
    """
    if rec.u is None:
        return [float(rec.current)]
    values = np.unique(np.asarray(rec.u, dtype=float))
    if values.size > 11:
        values = np.linspace(values[0], values[-1], 11)
    return [float(v) for v in values]


def _input_varies(rec: MeasuredRecord) -> bool:
    return rec.u is not None and bool(np.ptp(rec.u) > 0)


def _lag_floor(
    element: ControlElement, rec: MeasuredRecord, options: FitOptions, p_ref: np.ndarray
) -> float | None:
    """Smallest coil-lag time constant (s) the simulation of a record must resolve, or
    None when the record's input does not vary (the lag then stays at rest) or the
    element has no lag: the fixed value, else the lower bound of ``tau_coil`` (the
    study's, or the parameter's) or its start value if smaller."""
    names = element.parameter_names
    if "tau_coil" not in names or not _input_varies(rec):
        return None
    if "tau_coil" in options.fixed:
        return float(options.fixed["tau_coil"])
    param = next(q for q in element.parameters if q.name == "tau_coil")
    lower = options.bounds.get("tau_coil", (param.lower, param.upper))[0]
    return float(min(max(lower, 1e-12), p_ref[names.index("tau_coil")]))


_BLOCK = 16  # RK4 steps per mapaccum iteration


class _Features:
    """The features φ of every record as MX expressions of θ, with their Jacobians.

    φ_j is the element's feature (for Bouc–Wen ẏ) along record j, simulated with the
    record's sub-steps. Only the entries of ``rho_dyn`` that depend on θ are
    differentiated; the others are literal constants (equal across records) or
    per-record constant inputs.
    """

    def __init__(
        self,
        form: ConstantInputForm,
        records: Sequence[MeasuredRecord],
        rho_dyn: Sequence[ca.MX],
        theta: ca.MX,
        theta_ref: np.ndarray,
        substeps: Sequence[int],
        threads: int,
        jacobian: bool,
    ) -> None:
        nd = len(form.dyn_names)
        self.form = form
        if theta.numel() > 0:
            var = [k for k in range(nd) if any(ca.depends_on(r[k], theta) for r in rho_dyn)]
        else:
            var = []
        const_fn = ca.Function("rho_const", [theta], [ca.horzcat(*rho_dyn)])
        values = np.array(const_fn(ca.DM(np.reshape(theta_ref, (-1, 1))))).reshape(nd, len(records))
        literal, per_record = {}, []
        for k in range(nd):
            if k in var:
                continue
            row = values[k]
            if np.all(row == row[0]):
                literal[k] = float(row[0])
            else:
                per_record.append(k)
        self.var, self.per_record, self.literal = var, per_record, literal
        # phi: features from the plain simulation; phi_j, jac: from the one with
        # sensitivities (same values, a separate graph so the residual alone stays cheap)
        self.phi: list[ca.MX] = []
        self.phi_j: list[ca.MX] = []
        self.jac: list[ca.MX | None] = []
        self.drho: list[ca.MX | None] = []
        rv = [ca.vertcat(*[r[k] for k in var]) if var else ca.MX(0, 1) for r in rho_dyn]
        rc = [values[per_record, j] for j in range(len(records))]
        for j in range(len(records)):
            self.drho.append(ca.jacobian(rv[j], theta) if (jacobian and var) else None)
        if form.states:
            self._stateful(records, rv, rc, substeps, threads, jacobian)
        else:
            self._stateless(records, rv, rc, jacobian)

    def _assemble(self, rv: Any, rc: Any) -> Any:
        entries: list[Any] = []
        for k in range(len(self.form.dyn_names)):
            if k in self.literal:
                entries.append(self.literal[k])
            elif k in self.var:
                entries.append(rv[self.var.index(k)])
            else:
                entries.append(rc[self.per_record.index(k)])
        return ca.vertcat(*entries)

    def _stateless(
        self,
        records: Sequence[MeasuredRecord],
        rv: list[ca.MX],
        rc: list[np.ndarray],
        jacobian: bool,
    ) -> None:
        form = self.form
        nv, nc = len(self.var), len(self.per_record)
        xs, vs, us = ca.SX.sym("x"), ca.SX.sym("v"), ca.SX.sym("u")
        rvs, rcs = ca.SX.sym("rv", nv), ca.SX.sym("rc", nc)
        full = self._assemble(rvs, rcs)
        if isinstance(form, _DrivenForm):  # the input at each sample
            feat = ca.Function(
                "feature", [xs, vs, us, rvs, rcs], [form.feature(ca.SX(0, 1), xs, vs, us, full)]
            )
        else:
            feat = ca.Function(
                "feature", [xs, vs, rvs, rcs], [form.feature(ca.SX(0, 1), xs, vs, full)]
            )
        for j, rec in enumerate(records):
            n = rec.t.size
            fmap = feat.map(n)
            rsym = ca.MX.sym("rv", nv)
            signals = [rec.x[None, :], rec.v[None, :]]
            if isinstance(form, _DrivenForm):
                signals.append(_record_input(rec)[None, :])
            y = fmap(*signals, rsym, ca.DM(np.reshape(rc[j], (-1, 1)))).T
            self.phi.append(ca.Function("rec", [rsym], [y])(rv[j]))
            if jacobian and nv:
                phi_j, jac = ca.Function("rec_j", [rsym], [y, ca.jacobian(y, rsym)])(rv[j])
            else:
                phi_j, jac = self.phi[-1], None
            self.phi_j.append(phi_j)
            self.jac.append(jac)

    def _stateful(
        self,
        records: Sequence[MeasuredRecord],
        rv: list[ca.MX],
        rc: list[np.ndarray],
        substeps: Sequence[int],
        threads: int,
        jacobian: bool,
    ) -> None:
        """Simulate all records as a few balanced chains of single RK4 steps.

        Each sample interval of record j is cut into ``substeps[j]`` RK4 steps with the
        stroke and velocity interpolated linearly (the same as sub-steps within the
        sample), so one step function serves every record. The records are laid end
        to end in ``threads`` chains of equal length, each a ``mapaccum``; a reset flag
        restarts the state from ``initial_state`` at each record's first step. The chains
        run in parallel (``map(..., "thread")``). Sensitivities: one forward sweep with
        ``nv`` directions, the seed of direction d raising ρ_d of every record at once;
        since a reset cuts every dependence on earlier records, the sweep returns
        ∂φ/∂ρ_d of each record's own ρ.
        """
        form = self.form
        ns, nv, nc = len(form.states), len(self.var), len(self.per_record)
        nr = nv + nc
        driven = isinstance(form, _DrivenForm)
        nw = 8 if driven else 6

        def rhs(s: Any, w: Any, rho: Any) -> Any:
            full = self._assemble(rho[:nv], rho[nv:])
            if driven:
                return form.rates(s, w[0], w[1], w[2], full)
            return form.rates(s, w[0], w[1], full)

        rk4 = rk4_step(rhs, ns, 3 if driven else 2, nr, 1, "rk4")
        s = ca.SX.sym("s", ns)
        # x_a, x_b, v_a, v_b, h, reset; driven: u_hold (the input over the step, held),
        # u_end (the input at the step's end sample, for the force there)
        w = ca.SX.sym("w", nw)
        rho = ca.SX.sym("rho", nr)
        full = self._assemble(rho[:nv], rho[nv:])
        if driven:
            u_h, u_e = w[6], w[7]
            s_in = ca.if_else(w[5] > 0.5, form.initial_state(w[0], w[2], u_h, full), s)
            s1 = rk4(s_in, ca.vertcat(w[0], w[2], u_h), ca.vertcat(w[1], w[3], u_h), w[4], rho)
            phi = ca.vertcat(
                form.feature(s_in, w[0], w[2], u_h, full), form.feature(s1, w[1], w[3], u_e, full)
            )
        else:
            s_in = ca.if_else(w[5] > 0.5, form.initial_state(w[0], w[2], full), s)
            s1 = rk4(s_in, ca.vertcat(w[0], w[2]), ca.vertcat(w[1], w[3]), w[4], rho)
            phi = ca.vertcat(
                form.feature(s_in, w[0], w[2], full), form.feature(s1, w[1], w[3], full)
            )
        one = ca.Function("macro_step", [s, w, rho], [s1, phi])
        # K steps per mapaccum iteration: fewer calls of the VM, same arithmetic
        sb = ca.SX.sym("s", ns)
        wb = ca.SX.sym("w", nw, _BLOCK)
        rb = ca.SX.sym("rho", nr, _BLOCK)
        state, phis_b = sb, []
        for k in range(_BLOCK):
            state, ph = one(state, wb[:, k], rb[:, k])
            phis_b.append(ph)
        step = ca.Function("block_step", [sb, wb, rb], [state, ca.horzcat(*phis_b)])
        # data of each record on its refined grid
        cols, starts_out = [], []
        for rec, m in zip(records, substeps, strict=True):
            frac = np.arange(m) / m
            x0, x1 = rec.x[:-1, None], rec.x[1:, None]
            v0, v1 = rec.v[:-1, None], rec.v[1:, None]
            xa = (x0 + (x1 - x0) * frac).ravel()
            xb = (x0 + (x1 - x0) * (frac + 1.0 / m)).ravel()
            va = (v0 + (v1 - v0) * frac).ravel()
            vb = (v0 + (v1 - v0) * (frac + 1.0 / m)).ravel()
            h = np.repeat(np.diff(rec.t) / m, m)
            reset = np.zeros(h.size)
            reset[0] = 1.0
            rows = [xa, xb, va, vb, h, reset]
            if driven:
                # zero-order hold: u_k acts over [t_k, t_k+1); the force at t_k+1 sees u_k+1
                u = _record_input(rec)
                u_hold = np.repeat(u[:-1], m)
                u_end = u_hold.copy()
                u_end[m - 1 :: m] = u[1:]
                rows += [u_hold, u_end]
            cols.append(np.vstack(rows))
            # φ(t_0) is phi_in of column 0; φ(t_k+1) is phi_out of column (k+1) m − 1
            starts_out.append(np.arange(1, rec.t.size) * m - 1)
        nchain = max(1, min(threads, len(records)))
        order = sorted(range(len(records)), key=lambda j: -cols[j].shape[1])
        chains: list[list[int]] = [[] for _ in range(nchain)]
        load = [0] * nchain
        for j in order:
            c = int(np.argmin(load))
            chains[c].append(j)
            load[c] += cols[j].shape[1]
        length = _BLOCK * math.ceil(max(load) / _BLOCK)
        w_all, rv_all, rc_all = [], [], []
        place: dict[int, tuple[int, int]] = {}
        for c, members in enumerate(chains):
            offset = 0
            rv_parts, rc_parts, w_parts = [], [], []
            for j in members:
                ncol = cols[j].shape[1]
                place[j] = (c, offset)
                w_parts.append(cols[j])
                rv_parts.append(ca.repmat(rv[j], 1, ncol))
                rc_parts.append(np.repeat(np.reshape(rc[j], (-1, 1)), ncol, axis=1))
                offset += ncol
            pad = length - offset
            if pad or not members:
                # zero-length steps at rest: the state does not move
                last = cols[members[-1]][:, -1] if members else np.zeros(nw)
                rest = [last[1], last[1], 0.0, 0.0, 0.0, 0.0] + [last[-1]] * (nw - 6)
                filler = np.tile(np.array(rest)[:, None], (1, pad))
                w_parts.append(filler)
                rv_parts.append(ca.repmat(rv[members[-1]] if members else ca.DM.zeros(nv), 1, pad))
                rc_parts.append(np.zeros((nc, pad)))
            w_all.append(np.hstack(w_parts))
            rv_all.append(ca.horzcat(*rv_parts) if nv else ca.DM(0, length))
            rc_all.append(np.hstack(rc_parts) if nc else np.zeros((0, length)))
        chain = step.mapaccum(length // _BLOCK)
        ws = ca.MX.sym("W", nw, length)
        rvs = ca.MX.sym("RV", nv, length)
        rcs = ca.MX.sym("RC", nc, length)
        s_init = ca.DM.zeros(ns)
        rho_cols = ca.vertcat(rvs, rcs)
        states, phis = chain(s_init, ws, rho_cols)
        with_jac = jacobian and nv > 0
        args = (ca.DM(np.hstack(w_all)), ca.horzcat(*rv_all), ca.DM(np.hstack(rc_all)))
        plain = ca.Function("chain", [ws, rvs, rcs], [phis]).map(nchain, "thread", nchain)
        res_f = plain(*args)
        res_j = None
        if with_jac:
            fwd = chain.forward(nv)
            seeds = []
            for d in range(nv):
                unit = ca.DM(ca.Sparsity.triplet(nr, 1, [d], [0]), 1.0)
                seeds.append(ca.repmat(unit, 1, length))
            sens = fwd(
                s_init,
                ws,
                rho_cols,
                states,
                phis,
                ca.DM(ns, nv),
                ca.DM(nw, length * nv),
                ca.horzcat(*seeds),
            )
            sens_fn = ca.Function("chain_j", [ws, rvs, rcs], [phis, sens[1]])
            res_j = sens_fn.map(nchain, "thread", nchain)(*args)
        for j in range(len(records)):
            c, offset = place[j]
            base = c * length + offset
            out_idx = (base + starts_out[j]).tolist()
            self.phi.append(ca.vertcat(res_f[0, base], res_f[1, out_idx].T))
            if res_j is None:
                self.phi_j.append(self.phi[-1])
                self.jac.append(None)
                continue
            self.phi_j.append(ca.vertcat(res_j[0][0, base], res_j[0][1, out_idx].T))
            blocks = []
            for d in range(nv):
                b0 = c * length * nv + d * length + offset
                idx = (b0 + starts_out[j]).tolist()
                blocks.append(ca.vertcat(res_j[1][0, b0], res_j[1][1, idx].T))
            self.jac.append(ca.horzcat(*blocks))


@dataclass
class _Setup:
    """Parameter bookkeeping of a fit: free/fixed split, scaling, bounds."""

    element: ControlElement
    names: tuple[str, ...]
    free: list[int]
    fixed_values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    scale: np.ndarray

    def full(self, theta: Any) -> list[Any]:
        """Full parameter vector (SI) from the scaled free parameters θ, as a list whose
        fixed entries are plain floats (so the model can drop what they switch off)."""
        entries: list[Any] = []
        k = 0
        for idx in range(len(self.names)):
            if idx in self.free:
                entries.append(theta[k] * self.scale[k])
                k += 1
            else:
                entries.append(float(self.fixed_values[idx]))
        return entries

    @property
    def fixed(self) -> dict[str, float]:
        """Fixed parameters by name (SI)."""
        return {
            n: float(self.fixed_values[k]) for k, n in enumerate(self.names) if k not in self.free
        }

    def theta_of(self, p: np.ndarray) -> np.ndarray:
        return np.array([p[i] for i in self.free]) / self.scale

    def p_of(self, theta: np.ndarray) -> np.ndarray:
        p = self.fixed_values.copy()
        for k, i in enumerate(self.free):
            p[i] = theta[k] * self.scale[k]
        return p


def _setup(
    element: ControlElement, model: str, options: FitOptions, src: str, driven: bool = False
) -> _Setup:
    """``driven``: the fit records carry a varying input, which identifies the driver's
    lag, so ``tau_coil`` is released from the default fixed set."""
    names = element.parameter_names
    params = {q.name: q for q in element.parameters}
    defaults = {n: v for n, v in DEFAULT_FIXED.get(model, {}).items() if n in names}
    if driven:
        defaults.pop("tau_coil", None)
    fixed_names = (set(defaults) - set(options.free)) | set(options.fixed)
    values = element.parameter_vector()
    for name, val in defaults.items():
        if name in fixed_names and val is not None:
            values[names.index(name)] = val
    for name, val in options.fixed.items():
        values[names.index(name)] = val
    given = set(options.fixed) | set(options.start)
    for name, val in options.start.items():
        values[names.index(name)] = val
    if isinstance(element, BoucWenDamper):
        _rescale_shape(element, values, given)
    lo = np.array([params[n].lower for n in names])
    hi = np.array([params[n].upper for n in names])
    for name, (a, b) in options.bounds.items():
        lo[names.index(name)], hi[names.index(name)] = a, b
    free = [k for k, n in enumerate(names) if n not in fixed_names]
    if not free:
        raise InputError("every parameter is fixed: nothing to fit (keys 'fixed', 'free')", src)
    for k in free:
        values[k] = float(np.clip(values[k], lo[k], hi[k]))
    scale = np.array([max(abs(values[k]), 0.01 * (hi[k] - lo[k]), 1e-12) for k in free])
    return _Setup(element, names, free, values, lo[free], hi[free], scale)


def _rescale_shape(element: BoucWenDamper, values: np.ndarray, given: set[str]) -> None:
    """Start β, γ for an exponent n other than the nominal one: keep β |z_s|ⁿ (and so
    the loop shape near saturation) at the nominal plateau z_s of 0 A."""
    names = list(element.parameter_names)
    nominal = element.parameter_vector()
    n0, n = nominal[names.index("n")], values[names.index("n")]
    if n == n0:
        return
    bg = float(ca.DM(element.law("beta", nominal, 0.0) + element.law("gamma", nominal, 0.0)))
    z_s = (nominal[names.index("A")] / bg) ** (1.0 / n0)
    for law in ("beta", "gamma") if element.separate_gamma else ("beta",):
        form = element.forms[law]
        coeffs = [f"{law}_{k}" for k in range(CURRENT_LAWS[form])]
        scaled = coeffs[:1] if form == "exponential" else coeffs
        for name in scaled:
            if name not in given:
                values[names.index(name)] *= z_s ** (n0 - n)


@dataclass(frozen=True)
class _DrivenForm:
    """An element's own dynamics and force law, driven by its input as a signal.

    Used for records whose input varies (``MeasuredRecord.u``); it offers what
    :class:`~workbench.actuators.mr_damper.ConstantInputForm` offers, with the input as
    an extra argument: the states are the element's (with a coil lag, its ``i_eff``),
    ``rho_dyn`` is the whole parameter vector (so every free parameter gets its own
    sensitivity direction), rates and feature are :meth:`ControlElement.dynamics` and
    :meth:`ControlElement.force`, the output is the feature itself, and the initial
    state is :meth:`ControlElement.initial_state` at u(t_0) (a coil lag starts steady,
    i_eff(0) = u_0; y(0) = x(0), z(0) = 0 as at constant input).
    """

    element: ControlElement

    @property
    def states(self) -> tuple[str, ...]:
        return tuple(self.element.states)

    @property
    def dyn_names(self) -> tuple[str, ...]:
        return tuple(self.element.parameter_names)

    out_names: tuple[str, ...] = ()

    def rho_dyn(self, p: Any, i: Any) -> Any:
        return ca.vertcat(*p) if isinstance(p, list | tuple) else p

    def rho_out(self, p: Any, i: Any) -> Any:
        return ca.DM(0, 1)

    def rates(self, s: Any, x: Any, v: Any, u: Any, rho: Any) -> Any:
        return self.element.dynamics(s, u, x, v, rho)

    def feature(self, s: Any, x: Any, v: Any, u: Any, rho: Any) -> Any:
        return self.element.force(s, u, x, v, rho)

    def output(self, phi: Any, x: Any, v: Any, ro: Any) -> Any:
        return phi

    def initial_state(self, x0: Any, v0: Any, u0: Any, rho: Any) -> Any:
        return self.element.initial_state(x0, v0, u0, rho)


def _record_input(rec: MeasuredRecord) -> np.ndarray:
    """The input per sample: ``u``, or the constant ``current`` repeated."""
    if rec.u is not None:
        return np.asarray(rec.u, dtype=float)
    return np.full(rec.t.size, float(rec.current))


def _form_for(
    element: ControlElement, records: Sequence[MeasuredRecord], fixed: dict[str, float] | None
) -> Any:
    """The driven form when any record carries its input as a signal, else the element's
    constant-input form (exact and cheaper for records at one constant input)."""
    if any(r.u is not None for r in records):
        return _DrivenForm(element)
    return element.constant_input_form(fixed=fixed)


def simulate_force(
    element: ControlElement,
    p: np.ndarray,
    records: Sequence[MeasuredRecord],
    substeps: Sequence[int],
    threads: int = 1,
    fixed: dict[str, float] | None = None,
) -> list[np.ndarray]:
    """Element force (N) along each record, from y(0) = x(0), z(0) = 0 (docs/science.md §5).

    Parameters
    ----------
    element
        The element (must offer ``constant_input_form()``).
    p
        Parameter vector (SI).
    records
        Measured records (their stroke, velocity and current drive the model; a record
        with an input signal ``u`` drives it with u held over each sample, through the
        element's driver dynamics such as a coil lag).
    substeps
        RK4 sub-steps per sample for each record (ignored for algebraic elements).
    threads
        Threads (parallel chains of records).
    fixed
        Parameters known to be fixed (lets the form drop what they switch off; for
        Bouc–Wen ``k0 = 0`` drops the state y). Must agree with ``p``.

    Returns
    -------
    list of numpy.ndarray
        The modelled force at every sample of each record.
    """
    form = _form_for(element, records, fixed)
    theta = ca.MX.sym("theta", 0)
    pd_ = ca.DM(np.asarray(p, dtype=float))
    rho = [ca.MX(form.rho_dyn(pd_, r.current)) for r in records]
    feats = _Features(form, records, rho, theta, np.zeros(0), substeps, threads, False)
    outs = []
    for j, rec in enumerate(records):
        ro = form.rho_out(pd_, rec.current)
        fexpr = form.output(feats.phi[j], ca.DM(rec.x), ca.DM(rec.v), ca.MX(ro))
        outs.append(fexpr)
    fn = ca.Function("simulate", [theta], outs)
    return [np.array(o).ravel() for o in fn.call([ca.DM(0, 1)])]


class _GaussNewtonCache(ca.Callback):
    """r and J of the residual at the last θ, so grad_f and hess_lag share one J."""

    def __init__(self, rj: ca.Function, n: int) -> None:
        ca.Callback.__init__(self)
        self.rj = rj
        self.n = n
        self.key: np.ndarray | None = None
        self.value: list[np.ndarray] = []
        self.evaluations = 0
        self.construct("gauss_newton_cache", {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 3

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return [
            ca.Sparsity.dense(1, 1),
            ca.Sparsity.dense(self.n, 1),
            ca.Sparsity.dense(self.n, self.n),
        ][i]

    def residuals(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, jac = self.rj(theta)
        return np.array(r).ravel(), np.array(jac)

    def eval(self, arg: Sequence[Any]) -> list[Any]:
        theta = np.array(arg[0]).ravel()
        if self.key is None or not np.array_equal(theta, self.key):
            r, jac = self.residuals(theta)
            self.value = [0.5 * float(r @ r), jac.T @ r, jac.T @ jac]
            self.key = theta.copy()
            self.evaluations += 1
        return [ca.DM(v) for v in self.value]


class _Problem:
    """The least-squares NLP of a study: residuals, constraints, Ipopt solver."""

    def __init__(
        self,
        setup: _Setup,
        records: Sequence[MeasuredRecord],
        masks: list[np.ndarray],
        substeps: Sequence[int],
        options: FitOptions,
        threads: int,
        currents: Sequence[float] = (),
    ) -> None:
        """Build the NLP; ``currents`` adds the stiffness bound at further currents (those
        of the validation records, whose simulation must stay resolved too)."""
        currents = [i for r in records for i in record_currents(r)] + list(currents)
        element = setup.element
        form = _form_for(element, records, setup.fixed)
        nth = len(setup.free)
        self.setup = setup
        theta = ca.MX.sym("theta", nth)
        p = setup.full(theta)
        theta_ref = setup.theta_of(setup.fixed_values)
        rho = [form.rho_dyn(p, r.current) for r in records]
        residual_parts, jac_parts = [], []
        feats = _Features(form, records, rho, theta, theta_ref, substeps, threads, True)
        for j, rec in enumerate(records):
            idx = np.nonzero(masks[j])[0]
            norm = np.linalg.norm(rec.force[idx] - rec.force[idx].mean())
            phi_s = ca.MX.sym("phi", rec.t.size)
            out = form.output(phi_s, ca.DM(rec.x), ca.DM(rec.v), form.rho_out(p, rec.current))
            r_sym = (out[idx.tolist()] - ca.DM(rec.force[idx])) / norm
            residual_parts.append(ca.Function("r", [phi_s, theta], [r_sym])(feats.phi[j], theta))
            fn = ca.Function(
                "rj",
                [phi_s, theta],
                [r_sym, ca.jacobian(r_sym, phi_s), ca.jacobian(r_sym, theta)],
            )
            r_j, dr_dphi, dr_dth = fn(feats.phi_j[j], theta)
            jac = dr_dth
            if feats.jac[j] is not None:
                jac = jac + ca.mtimes(dr_dphi, ca.mtimes(feats.jac[j], feats.drho[j]))
            jac_parts.append((r_j, jac))
        r_all = ca.vertcat(*residual_parts)
        self.residual = ca.Function("residual", [theta], [r_all])
        self.residual_jacobian = ca.Function(
            "residual_jacobian",
            [theta],
            [ca.vertcat(*[a for a, _ in jac_parts]), ca.vertcat(*[b for _, b in jac_parts])],
        )
        self.m = int(r_all.numel())
        # constraints: non-negative laws across the input range, bounded hysteresis rate
        lo_in, hi_in = element.input_bounds()
        grid = np.linspace(lo_in[0], hi_in[0], 11)
        p_nom = setup.fixed_values
        g, lbg, ubg = [], [], []
        if hasattr(element, "admissible"):
            for i in grid:
                scale_fn = getattr(element, "admissible_scale", element.admissible)
                ref = np.abs(np.array(ca.DM(scale_fn(ca.DM(p_nom), i))).ravel())
                ref = np.maximum(ref, 1e-6)
                val = element.admissible(p, i)
                g.append(val / ca.DM(ref))
                lbg += [0.0] * val.numel()
                ubg += [np.inf] * val.numel()
        for i in sorted(set(currents)):
            bound = _kappa_bound(element, i, options, setup.fixed_values)
            if bound is not None:
                gk, upper = element.stiffness_constraints(p, i, bound)
                g.append(gk)
                lbg += [-np.inf] * len(upper)
                ubg += upper
        self.g = ca.vertcat(*g) if g else ca.MX(0, 1)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self.theta = theta
        self.constraint = ca.Function("constraint", [theta], [self.g])
        self.cache = _GaussNewtonCache(self.residual_jacobian, nth)
        f_val, grad, hess = self.cache(theta)
        pp = ca.MX.sym("p", 0)
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", self.g.numel())
        hess_g = ca.hessian(ca.dot(lam_g, self.g), theta)[0] if self.g.numel() else 0
        self.grad_f = ca.Function(
            "grad_f", [theta, pp], [f_val, grad], ["x", "p"], ["f", "grad_f_x"]
        )
        self.hess_lag = ca.Function(
            "hess_lag",
            [theta, pp, lam_f, lam_g],
            [ca.triu(lam_f * hess + hess_g)],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )
        self.f = 0.5 * ca.sumsqr(self.residual(theta))

    def solver(self, max_iter: int, tol: float) -> ca.Function:
        opts = {
            "grad_f": self.grad_f,
            "hess_lag": self.hess_lag,
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter),
            "ipopt.tol": float(tol),
            "ipopt.mu_strategy": "adaptive",
            # the Gauss-Newton steps stall on round-off of the simulated gradient once
            # the objective has settled: stop when it no longer moves
            "ipopt.acceptable_tol": 1000 * float(tol),
            "ipopt.acceptable_iter": 4,
            "ipopt.acceptable_obj_change_tol": 1e-8,
        }
        nlp = {"x": self.theta, "f": self.f, "g": self.g}
        return ca.nlpsol("fit", "ipopt", nlp, opts)

    def objective(self, theta: np.ndarray) -> float:
        r = np.array(self.residual(theta)).ravel()
        return 0.5 * float(r @ r)


# -- starts ----------------------------------------------------------------------------------
def _bounded_lsq(
    a: np.ndarray,
    b: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    ineq: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray | None:
    """min ‖a x − b‖² within bounds (and ``G x ≥ h``), with cvxpy on the QR-compressed
    problem (‖a x − b‖² = ‖R x − Qᵀb‖² + const)."""
    import cvxpy as cp

    q, r = np.linalg.qr(a)
    rhs = q.T @ b
    colscale = np.maximum(np.abs(r).max(axis=0), 1e-12)
    x = cp.Variable(a.shape[1])
    xs = cp.multiply(x, 1.0 / colscale)
    cons = []
    fin_lo, fin_hi = np.isfinite(lower), np.isfinite(upper)
    if fin_lo.any():
        cons.append(xs[fin_lo] >= lower[fin_lo])
    if fin_hi.any():
        cons.append(xs[fin_hi] <= upper[fin_hi])
    if ineq is not None:
        cons.append(ineq[0] @ xs >= ineq[1])
    prob = cp.Problem(cp.Minimize(cp.sum_squares((r / colscale) @ x - rhs)), cons)
    try:
        prob.solve()
    except cp.error.SolverError:
        return None
    if x.value is None:
        return None
    return np.asarray(x.value) / colscale


def convex_start(
    element: ControlElement,
    p0: np.ndarray,
    setup_free: Sequence[str],
    records: Sequence[MeasuredRecord],
    masks: Sequence[np.ndarray],
    substeps: Sequence[int],
    bounds: tuple[np.ndarray, np.ndarray],
) -> np.ndarray | None:
    """Convex initial guess by bounded least squares (cvxpy).

    * ``mr_tanh``: for each β of a log grid (10–3000 s/m, or the fixed β) the law is
      linear in c_0, c_1, k, f0, alpha_0, alpha_1: bounded least squares with
      ``c(i) ≥ 0`` and ``α(i) ≥ 0`` at both current limits; the best β is kept.
    * ``bouc_wen_modified``: with the hysteresis trajectory z (and y) simulated at
      ``p0``, ``F = P(i) z + Q(i) v + k1 x − k1 x0 + c1 κ0 (x − y)`` is linear in
      ``P = c1 α/(c0+c1)``, ``Q = c0 c1/(c0+c1)`` per current and k1, k1 x0 (the tiny κ0
      term is kept at p0). P, Q map back to α, c0, c1 with the ratio c1/c0 of p0, and
      each law's coefficients are fitted to the per-current values (log-linear for an
      exponential law; a law that would vanish at a record's current keeps p0's
      coefficients). β, A, n stay at p0. Not exact, a start.

    Parameters
    ----------
    element
        The element.
    p0
        Full parameter vector (SI) to start from.
    setup_free
        Names of the free parameters (others keep their p0 values).
    records, masks, substeps
        Fit records, their evaluated samples and their RK4 sub-steps.
    bounds
        Full-vector lower and upper bounds (SI).

    Returns
    -------
    numpy.ndarray or None
        Full parameter vector, or None when the guess cannot be formed.
    """
    names = list(element.parameter_names)
    lo, hi = bounds
    p = np.array(p0, dtype=float)
    free = set(setup_free)
    weights = []
    for rec, mask in zip(records, masks, strict=True):
        f = rec.force[mask]
        weights.append(1.0 / np.linalg.norm(f - f.mean()))
    if isinstance(element, AlgebraicDamper):
        return _convex_start_tanh(element, p, free, records, masks, weights, lo, hi)
    if isinstance(element, BoucWenDamper):
        return _convex_start_bouc_wen(
            element, p, free, records, masks, substeps, weights, lo, hi, names
        )
    return None


def _convex_start_tanh(
    element: AlgebraicDamper,
    p: np.ndarray,
    free: set[str],
    records: Sequence[MeasuredRecord],
    masks: Sequence[np.ndarray],
    weights: list[float],
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray | None:
    names = list(element.parameter_names)
    lin = ["c_0", "c_1", "k", "f0", "alpha_0", "alpha_1"]
    ix = {n: names.index(n) for n in names}
    betas = np.logspace(1, np.log10(3000.0), 12) if "beta" in free else [p[ix["beta"]]]
    best, best_cost = None, np.inf
    i_max = element.current_max
    for beta in betas:
        rows, rhs = [], []
        for rec, mask, w in zip(records, masks, weights, strict=True):
            x, v, i = rec.x[mask], rec.v[mask], rec.current
            phi = np.tanh(beta * v + p[ix["delta"]] * x)
            cols = {
                "c_0": v,
                "c_1": i * v,
                "k": x,
                "f0": np.ones_like(x),
                "alpha_0": phi,
                "alpha_1": i * phi,
            }
            b = rec.force[mask].copy()
            for n in lin:
                if n not in free:
                    b -= p[ix[n]] * cols[n]
            rows.append(w * np.column_stack([cols[n] for n in lin if n in free]))
            rhs.append(w * b)
        use = [n for n in lin if n in free]
        if not use:
            return None
        a, b = np.vstack(rows), np.concatenate(rhs)
        g_rows, h_vals = [], []
        for law0, law1 in (("c_0", "c_1"), ("alpha_0", "alpha_1")):
            for cur in (0.0, i_max):
                row = np.zeros(len(use))
                h = 0.0
                for n, factor in ((law0, 1.0), (law1, cur)):
                    if n in use:
                        row[use.index(n)] = factor
                    else:
                        h -= factor * p[ix[n]]
                g_rows.append(row)
                h_vals.append(h)
        sol = _bounded_lsq(
            a,
            b,
            lo[[ix[n] for n in use]],
            hi[[ix[n] for n in use]],
            (np.array(g_rows), np.array(h_vals)),
        )
        if sol is None:
            continue
        cost = float(np.sum((a @ sol - b) ** 2))
        if cost < best_cost:
            best_cost = cost
            best = p.copy()
            best[ix["beta"]] = beta
            for n, val in zip(use, sol, strict=True):
                best[ix[n]] = val
    return best


def _simulate_states(
    element: BoucWenDamper, p: np.ndarray, rec: MeasuredRecord, substeps: int
) -> np.ndarray:
    form = element.constant_input_form()
    rho = np.array(ca.DM(form.rho_dyn(ca.DM(p), rec.current))).ravel()

    def rhs(s: Any, w: Any, r: Any) -> Any:
        return form.rates(s, w[0], w[1], r)

    step = rk4_step(rhs, 2, 2, rho.size, substeps)
    sim = step.mapaccum(rec.t.size - 1)
    s0 = np.array(ca.DM(form.initial_state(rec.x[0], rec.v[0], ca.DM(rho)))).ravel()
    w = np.vstack([rec.x, rec.v])
    traj = sim(s0, w[:, :-1], w[:, 1:], ca.DM(np.diff(rec.t)).T, rho)
    return np.hstack([s0[:, None], np.array(traj)])


def _convex_start_bouc_wen(
    element: BoucWenDamper,
    p: np.ndarray,
    free: set[str],
    records: Sequence[MeasuredRecord],
    masks: Sequence[np.ndarray],
    substeps: Sequence[int],
    weights: list[float],
    lo: np.ndarray,
    hi: np.ndarray,
    names: list[str],
) -> np.ndarray | None:
    ix = {n: k for k, n in enumerate(names)}
    law_names = {q: [n for n in names if n.startswith(f"{q}_")] for q in ("alpha", "c0", "c1")}
    if not any(n in free for q in law_names.values() for n in q) and "k1" not in free:
        return None
    currents = sorted({r.current for r in records})
    nc = len(currents)
    k1, x0 = p[ix["k1"]], p[ix["x0"]]
    rows, rhs = [], []
    for rec, mask, w, m in zip(records, masks, weights, substeps, strict=True):
        states = _simulate_states(element, p, rec, m)
        y, z = states[0][mask], states[1][mask]
        x, v = rec.x[mask], rec.v[mask]
        ju = currents.index(rec.current)
        c0 = float(ca.DM(element.law("c0", ca.DM(p), rec.current)))
        c1 = float(ca.DM(element.law("c1", ca.DM(p), rec.current)))
        kappa_term = c1 * p[ix["k0"]] / (c0 + c1) * (x - y)
        cols = np.zeros((x.size, 2 * nc + 2))
        cols[:, ju] = z
        cols[:, nc + ju] = v
        b = rec.force[mask] - kappa_term
        if "k1" in free:
            cols[:, 2 * nc] = x
            cols[:, 2 * nc + 1] = 1.0
        else:
            b = b - k1 * (x - x0)
        rows.append(w * cols)
        rhs.append(w * b)
    a, b = np.vstack(rows), np.concatenate(rhs)
    keep = np.ones(2 * nc + 2, dtype=bool)
    if "k1" not in free:
        keep[2 * nc :] = False
    lower = np.concatenate([np.zeros(2 * nc), [lo[ix["k1"]], -np.inf]])[keep]
    upper = np.concatenate([np.full(2 * nc, np.inf), [hi[ix["k1"]], np.inf]])[keep]
    sol = _bounded_lsq(a[:, keep], b, lower, upper)
    if sol is None:
        return None
    full = np.zeros(2 * nc + 2)
    full[keep] = sol
    out = p.copy()
    if "k1" in free and full[2 * nc] > 0:
        out[ix["k1"]] = full[2 * nc]
        if "x0" in free:
            out[ix["x0"]] = float(
                np.clip(-full[2 * nc + 1] / full[2 * nc], lo[ix["x0"]], hi[ix["x0"]])
            )
    per = {"alpha": [], "c0": [], "c1": []}
    for ju, cur in enumerate(currents):
        c0 = float(ca.DM(element.law("c0", ca.DM(p), cur)))
        c1 = float(ca.DM(element.law("c1", ca.DM(p), cur)))
        ratio = c1 / c0
        big_p, big_q = full[ju], full[nc + ju]
        if big_p <= 0 or big_q <= 0:
            return out
        per["c0"].append(big_q * (1 + ratio) / ratio)
        per["c1"].append(big_q * (1 + ratio))
        per["alpha"].append(big_p * (1 + ratio) / ratio)
    cur = np.array(currents)
    for q, coeff_names in law_names.items():
        if not all(n in free for n in coeff_names):
            continue
        form = element.forms[q]
        ncoef = len(coeff_names)
        if nc < ncoef:
            continue
        vals = np.array(per[q])
        if form == "exponential":
            c = np.polynomial.polynomial.polyfit(cur, np.log(vals), 1)
            coeffs = [float(np.exp(c[0])), float(c[1])]
        else:
            coeffs = list(np.polynomial.polynomial.polyfit(cur, vals, ncoef - 1))
        trial = out.copy()
        for n, c in zip(coeff_names, coeffs, strict=True):
            trial[ix[n]] = float(np.clip(c, lo[ix[n]], hi[ix[n]]))
        # a law (clipped to its bounds) that vanishes at a record's current would leave
        # c0 + c1 = 0 there and the simulation undefined: keep p0's law then
        at = [float(ca.DM(element.law(q, ca.DM(trial), i))) for i in currents]
        if min(at) > 0:
            out = trial
    return out


# -- results -----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RecordFit:
    """Fit quality on one record.

    Attributes
    ----------
    file, role, current
        As in the study (current in A).
    nrmse
        NRMSE of the fitted model (docs/science.md §5) over the evaluated samples.
    nrmse_reference
        NRMSE of the published UTFSM fit on the same samples, by the same code, driven
        by the records as given (the v column where there is one, as the fit was
        published: 0.117 on average over the 20 records); None without a reference.
    nrmse_reference_same_input
        The same, driven by exactly the model's input (differs from ``nrmse_reference``
        only with ``velocity = "central"``).
    samples, duration_s, substeps
        Evaluated samples, record length (s), RK4 sub-steps per sample.
    t, x, v, force, model, reference
        Time (s), stroke (m), velocity (m/s), measured, modelled and reference force (N)
        over the whole record (for figures; not in JSON).
    u
        The record's time-varying input (SI) when it has one, else None (not in JSON;
        ``input_range`` gives its extremes).
    signals
        How the raw-signal path read the record (:attr:`MeasuredRecord.signals`: rates,
        time column, resampling, clipped input samples), None on the plain path.
    """

    file: str
    role: str
    current: float
    nrmse: float
    nrmse_reference: float | None
    nrmse_reference_same_input: float | None
    samples: int
    duration_s: float
    substeps: int
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)
    model: np.ndarray = field(repr=False)
    reference: np.ndarray | None = field(repr=False)
    u: np.ndarray | None = field(default=None, repr=False)
    signals: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """Plain-data form (no arrays)."""
        return {
            "file": self.file,
            "role": self.role,
            "current": self.current,
            "nrmse": self.nrmse,
            "nrmse_reference": self.nrmse_reference,
            "nrmse_reference_same_input": self.nrmse_reference_same_input,
            "samples": self.samples,
            "duration_s": self.duration_s,
            "substeps": self.substeps,
            "input": "constant" if self.u is None else "signal",
            "input_range": None
            if self.u is None
            else [float(np.min(self.u)), float(np.max(self.u))],
            "signals": self.signals,
        }


def _mean(values: Sequence[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """Outcome of a record-based identification.

    Attributes
    ----------
    study
        Study name (file stem); ``study_path`` its file.
    model, model_options
        Model name and constructor options.
    status, converged
        Ipopt's return status of the final run, and whether it is a success
        (``Solve_Succeeded`` or ``Solved_To_Acceptable_Level``).
    parameters
        Name → value (SI), all parameters (free and fixed).
    standard_errors
        Name → standard error (SI) of the free parameters (None for fixed ones).
    units
        Name → SI unit.
    fixed
        Names of the fixed parameters.
    records
        Per record: :class:`RecordFit`.
    objective
        ½ Σ NRMSE² over the fit records at the optimum.
    iterations
        Ipopt iterations of the final run (after screening).
    elapsed_s
        Wall time of the fit (s).
    starts
        Per start: origin, initial and screened objective, status.
    integrator
        Scheme, sub-steps, κ_max, stability factor, step-halving change of NRMSE.
    reference
        The published UTFSM fit used as reference (name, parameters), or None.
    frequency_response
        The fitted element's input → force response (paper Fig. 6), or None.
    warmup
        Seconds left out of every measure.
    spec
        The resolved study specification and versions.
    """

    study: str
    study_path: str
    model: str
    model_options: dict[str, Any]
    status: str
    converged: bool
    parameters: dict[str, float]
    standard_errors: dict[str, float | None]
    units: dict[str, str]
    fixed: tuple[str, ...]
    records: tuple[RecordFit, ...]
    objective: float
    iterations: int
    elapsed_s: float
    starts: tuple[dict[str, Any], ...]
    integrator: dict[str, Any]
    reference: dict[str, Any] | None
    frequency_response: FrequencyResponse | None
    warmup: float
    spec: dict[str, Any]

    def mean_nrmse(self, role: str | None = None) -> float | None:
        """Mean NRMSE of the fitted model over the records of a role (None: all)."""
        return _mean([r.nrmse for r in self.records if role in (None, r.role)])

    def reference_mean_nrmse(self, role: str | None = None) -> float | None:
        """Mean NRMSE of the published fit over the records of a role (None: all)."""
        return _mean([r.nrmse_reference for r in self.records if role in (None, r.role)])

    def reference_mean_nrmse_same_input(self, role: str | None = None) -> float | None:
        """Mean NRMSE of the published fit driven by the model's own input."""
        return _mean([r.nrmse_reference_same_input for r in self.records if role in (None, r.role)])

    def to_json(self) -> dict[str, Any]:
        """Plain data: model, status, parameters, records, mean NRMSE and reference."""
        by_role = {role: self.mean_nrmse(role) for role in ("fit", "validate")}
        ref_by_role = {role: self.reference_mean_nrmse(role) for role in ("fit", "validate")}
        return json_safe(
            {
                "study": self.study,
                "study_path": self.study_path,
                "model": self.model,
                "model_options": self.model_options,
                "status": self.status,
                "converged": self.converged,
                "parameters": dict(self.parameters),
                "standard_errors": dict(self.standard_errors),
                "units": dict(self.units),
                "fixed": list(self.fixed),
                "records": [r.to_json() for r in self.records],
                "mean_nrmse": self.mean_nrmse(),
                "mean_nrmse_by_role": by_role,
                "reference_mean_nrmse": self.reference_mean_nrmse(),
                "reference_mean_nrmse_by_role": ref_by_role,
                "reference_mean_nrmse_same_input": self.reference_mean_nrmse_same_input(),
                "reference_mean_nrmse_same_input_by_role": {
                    role: self.reference_mean_nrmse_same_input(role) for role in ("fit", "validate")
                },
                "velocity": self.spec.get("study", {}).get("velocity"),
                "objective": self.objective,
                "iterations": self.iterations,
                "elapsed_s": self.elapsed_s,
                "starts": list(self.starts),
                "integrator": self.integrator,
                "reference": self.reference,
                "frequency_response": (
                    self.frequency_response.to_json() if self.frequency_response else None
                ),
                "warmup_s": self.warmup,
                "spec": self.spec,
            }
        )

    def to_frame(self) -> pd.DataFrame:
        """Per-record table: file, role, current, nrmse, nrmse_reference, samples, ...,
        and on the raw-signal path the record's rate (Hz) and clipped input samples."""
        rows = []
        for r in self.records:
            row = r.to_json()
            info = row.pop("signals") or {}
            row["rate_hz"] = info.get("rate_hz")
            row["u_clipped_samples"] = info.get("u_clipped_samples")
            rows.append(row)
        return pd.DataFrame(rows)

    def parameter_frame(self) -> pd.DataFrame:
        """Per-parameter table: name, value, unit, standard_error, fixed, reference."""
        ref = (self.reference or {}).get("parameters", {})
        return pd.DataFrame(
            [
                {
                    "name": n,
                    "value": v,
                    "unit": self.units.get(n, ""),
                    "standard_error": self.standard_errors.get(n),
                    "fixed": n in self.fixed,
                    "reference": ref.get(n) if self.model == "bouc_wen_modified" else None,
                }
                for n, v in self.parameters.items()
            ]
        )

    def write(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write summary.json, records.csv, parameters.csv, figures and report.md.

        Parameters
        ----------
        out_dir
            Folder (created if missing).

        Returns
        -------
        Path
            The folder.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / "summary.json", json.dumps(self.to_json(), indent=2) + "\n")
        write_csv(self.to_frame(), out / "records.csv")
        write_csv(self.parameter_frame(), out / "parameters.csv")
        _plot_loops(self, out / "force_loops.png")
        if self.frequency_response is not None:
            _plot_frequency_response(self.frequency_response, out / "frequency_response.png")
        write_text(out / "report.md", _report(self))
        return out


def _plot_loops(result: IdentificationResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    recs = list(result.records)
    n = len(recs)
    ncol = min(5, n)
    nrow_groups = math.ceil(n / ncol)
    fig, axes = plt.subplots(
        2 * nrow_groups, ncol, figsize=(3.2 * ncol, 2.6 * 2 * nrow_groups), squeeze=False
    )
    for k, rec in enumerate(recs):
        row, col = 2 * (k // ncol), k % ncol
        for off, (xs, label) in enumerate(
            ((rec.x * 1e3, "stroke x [mm]"), (rec.v * 1e3, "velocity v [mm/s]"))
        ):
            ax = axes[row + off][col]
            ax.plot(xs, rec.force, color="0.6", lw=0.8, label="measured")
            ax.plot(xs, rec.model, color="C0", lw=0.8, label="model")
            if rec.reference is not None:
                ax.plot(xs, rec.reference, color="C3", lw=0.6, ls="--", label="published fit")
            ax.set_xlabel(label, fontsize=7)
            ax.set_ylabel("force F [N]", fontsize=7)
            ax.tick_params(labelsize=6)
            if off == 0:
                ax.set_title(f"{rec.file} ({rec.role}) NRMSE {rec.nrmse:.3f}", fontsize=7)
    for k in range(n, nrow_groups * ncol):
        row, col = 2 * (k // ncol), k % ncol
        axes[row][col].axis("off")
        axes[row + 1][col].axis("off")
    axes[0][0].legend(fontsize=6)
    fig.suptitle(f"{result.study}: {result.model}, measured vs modelled force", fontsize=10)
    fig.tight_layout()
    write_figure(fig, path, dpi=90)
    plt.close(fig)


def _plot_frequency_response(fr: FrequencyResponse, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    a1.loglog(fr.frequencies_hz, fr.magnitude)
    if fr.bandwidth_hz:
        a1.axvline(fr.bandwidth_hz, color="C3", ls="--", label=f"-3 dB: {fr.bandwidth_hz:.1f} Hz")
        a1.legend(fontsize=8)
    a1.set_ylabel(f"|dF/du| [N/{fr.working_point['input_unit']}]")
    a2.semilogx(fr.frequencies_hz, fr.phase_deg)
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [Hz]")
    wp = fr.working_point
    a1.set_title(
        f"{fr.element}: input to force at {wp['bias']:g} {wp['input_unit']}, "
        f"v = {wp['velocity_m_s'] * 1e3:g} mm/s",
        fontsize=9,
    )
    fig.tight_layout()
    write_figure(fig, path, dpi=90)
    plt.close(fig)


def _signals_lines(study: dict[str, Any]) -> list[str]:
    """Report lines on how raw record files were read (raw-signal path only)."""
    sig = study.get("signals")
    if not sig:
        return []
    vf = sig.get("velocity_filter")
    split = sig.get("split")
    header = {True: "a header row", False: "no header"}.get(sig["header"], "header detected")
    rate = (
        "from each file's time column"
        if sig["sample_rate_hz"] is None
        else f"sample_rate {sig['sample_rate_hz']:g} Hz where a file has no usable time column"
    )
    if sig["sample_rates_hz"]:
        rate += f"; per signal {sig['sample_rates_hz']} Hz"
    lines = [
        f"- signals: format {sig['format']}, delimiter {sig['delimiter']}, {header}; columns "
        f"{sig['columns']} (name in file → quantity); units {study.get('units')}",
        f"- rates: {rate}; resampled to "
        + (
            f"{sig['resample_hz']:g} Hz ({sig['resample_method']})"
            if sig["resample_hz"]
            else "– (as recorded)"
        ),
        f"- velocity: {study.get('velocity')}"
        + (f", {vf['description']}" if vf and study.get("velocity") == "derived" else ""),
        f"- trim: {sig['trim_s'] if sig['trim_s'] else '–'} s; split: "
        + (
            "–"
            if not split
            else f"first {split['fraction']:g} of each record fitted, the rest validates"
            if "fraction" in split
            else f"first {split['time_s']:g} s of each record fitted, the rest validates"
        ),
    ]
    own = [r["file"] for r in study.get("records", []) if "signals" in r]
    if own:
        lines.append(f"- records with their own signals keys: {', '.join(sorted(set(own)))}")
    return lines


def _report(result: IdentificationResult) -> str:
    def fmt(v: float | None) -> str:
        return "–" if v is None else f"{v:.4f}"

    velocity = result.spec.get("study", {}).get("velocity", "column")
    same = velocity != "column"
    lines = [
        f"# Identification: {result.study}",
        "",
        f"- model: `{result.model}` {json.dumps(result.model_options)}",
        f"- Ipopt status: {result.status} (converged: {result.converged}), "
        f"{result.iterations} iterations after screening, {result.elapsed_s:.1f} s",
        f"- velocity input: {velocity}"
        + (
            " (as given in the records)"
            if not same
            else " (derived from the stroke, see signals below; the published fit is shown "
            "both on the records as given and on this same input)"
            if velocity == "derived"
            else " (central differences of the stroke; the published fit is shown both on the "
            "records as given and on this same input)"
        ),
    ]
    lines += _signals_lines(result.spec.get("study", {}))
    for r in result.records:
        if r.signals:
            clipped = r.signals.get("u_clipped_samples")
            lines.append(
                f"- {r.file}: {r.signals.get('rate_hz', float('nan')):g} Hz, time: "
                f"{r.signals.get('time')}"
                + ("" if not clipped else f"; input clipped to its range at {clipped} samples")
            )
    for role, label in (
        ("fit", "fit records"),
        ("validate", "validation records"),
        (None, "all records"),
    ):
        text = (
            f"- {label}: mean NRMSE {fmt(result.mean_nrmse(role))} (published fit "
            f"{fmt(result.reference_mean_nrmse(role))}"
        )
        if same:
            text += f"; on the same input {fmt(result.reference_mean_nrmse_same_input(role))}"
        lines.append(text + ")")
    lines += [
        f"- NRMSE = ‖F_model − F_meas‖₂/‖F_meas − mean‖₂ (docs/science.md §5), warm-up "
        f"{result.warmup:g} s excluded; states start at y(0) = x(0), z(0) = 0.",
        f"- integrator: {result.integrator.get('scheme')}; step halving changes NRMSE by at "
        f"most {result.integrator.get('step_halving_max_change', float('nan')):.2g}",
    ]
    if result.frequency_response is not None:
        fr = result.frequency_response
        bw = "beyond the grid" if fr.bandwidth_hz is None else f"{fr.bandwidth_hz:.1f} Hz"
        lines.append(
            f"- input → force response at {fr.working_point['bias']:g} A, "
            f"{fr.working_point['velocity_m_s'] * 1e3:g} mm/s: −3 dB bandwidth {bw}"
            + (
                ""
                if result.model_options.get("coil_lag")
                else " (no coil lag: constant-current records do not identify one)"
            )
        )
    head = "| record | role | current [A] | NRMSE | published fit |"
    rule = "|---|---|---|---|---|"
    if same:
        head += " published, same input |"
        rule += "---|"
    lines += ["", head, rule]
    for r in result.records:
        cur = f"{r.current:g}" if r.u is None else f"u(t): {np.min(r.u):g}–{np.max(r.u):g}"
        row = f"| {r.file} | {r.role} | {cur} | {r.nrmse:.4f} | {fmt(r.nrmse_reference)} |"
        if same:
            row += f" {fmt(r.nrmse_reference_same_input)} |"
        lines.append(row)
    lines += ["", "| parameter | value | unit | std. error | fixed |", "|---|---|---|---|---|"]
    for n, v in result.parameters.items():
        se = result.standard_errors.get(n)
        lines.append(
            f"| {n} | {v:.6g} | {result.units.get(n, '')} | "
            f"{'–' if se is None else f'{se:.3g}'} | {'yes' if n in result.fixed else ''} |"
        )
    lines += ["", "Figures: force_loops.png, frequency_response.png.", ""]
    return "\n".join(lines)


# -- the fit ---------------------------------------------------------------------------------
def _versions() -> dict[str, str]:
    import scipy

    return {
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


def _reference_element(study: RecordStudy) -> tuple[BoucWenDamper, np.ndarray] | None:
    if not study.options.reference:
        return None
    current_max = float(study.options.model_options.get("current_max", 1.0))
    ref = BoucWenDamper(current_max=current_max)
    return ref, ref.parameter_vector(published_utfsm_parameters())


def gauss_newton_covariance(
    residuals: np.ndarray, jacobian: np.ndarray, block_sizes: Sequence[int]
) -> np.ndarray:
    """Covariance of least-squares estimates from the Gauss–Newton approximation.

    ``Cov = H⁻¹ (Σ_j s_j² J_jᵀ J_j) H⁻¹`` with ``H = JᵀJ`` and ``s_j²`` the residual
    variance of block (record) j, ``‖r_j‖²/(n_j (m − p)/m)``. With one variance for all
    records it is the textbook ``s² (JᵀJ)⁻¹``, ``s² = ‖r‖²/(m − p)``; per record it stays
    right when records differ in noise relative to their force range (a load cell's
    noise in N is the same at 0 A and at 1 A, the normalisation is not).

    Parameters
    ----------
    residuals
        Residual vector r at the optimum (length m), blocks in order.
    jacobian
        ∂r/∂θ (m × p).
    block_sizes
        Length of each block (sums to m).

    Returns
    -------
    numpy.ndarray
        p × p covariance of θ (pseudo-inverse where H is singular).
    """
    m, npar = jacobian.shape
    if sum(block_sizes) != m:
        raise ValueError("block sizes do not add up to the number of residuals")
    h_inv = np.linalg.pinv(jacobian.T @ jacobian)
    share = max(m - npar, 1) / m
    middle = np.zeros((npar, npar))
    start = 0
    for n in block_sizes:
        rj, jj = residuals[start : start + n], jacobian[start : start + n]
        middle += float(rj @ rj) / max(n * share, 1.0) * (jj.T @ jj)
        start += n
    return h_inv @ middle @ h_inv


def fit_records(
    study: RecordStudy,
    records: Sequence[MeasuredRecord] | None = None,
    progress: Callable[[str], None] | None = None,
) -> IdentificationResult:
    """Fit a study's model to its fit records and evaluate it on all records.

    Parameters
    ----------
    study
        A study from :func:`load_study`.
    records
        Its records, if already loaded (default: read them).
    progress
        Called with one-line progress messages (default: ``logging`` at INFO).

    Returns
    -------
    IdentificationResult
        Also when Ipopt did not converge (then ``converged`` is False).

    Raises
    ------
    InputError
        When the fit records have no more evaluated samples than free parameters.
    """
    say = progress or log.info
    t_start = time.perf_counter()
    src = str(study.path)
    opts = study.options
    recs = tuple(records) if records is not None else load_records(study)
    element = make_element(study.model, opts.model_options, src)
    driven = any(_input_varies(r) for r in recs if r.role == "fit")
    setup = _setup(element, study.model, opts, src, driven)
    masks = [_mask(r, opts.warmup, src) for r in recs]
    threads = opts.threads or os.cpu_count() or 1
    fit_idx = [k for k, r in enumerate(recs) if r.role == "fit"]
    fit_recs = [recs[k] for k in fit_idx]
    fit_masks = [masks[k] for k in fit_idx]
    n_fit = int(sum(np.count_nonzero(m) for m in fit_masks))
    if n_fit <= len(setup.free):
        # as many parameters as samples: any fit is exact and its standard errors are 0
        raise InputError(
            f"the fit records have {n_fit} evaluated samples (warm-up {opts.warmup:g} s left "
            f"out) for {len(setup.free)} free parameters; expected more samples than "
            "free parameters (longer records, a shorter warm-up, or fewer free parameters)",
            src,
        )
    substeps_all = [record_substeps(element, r, opts, setup.fixed_values) for r in recs]
    fit_sub = [substeps_all[k] for k in fit_idx]
    say(
        f"{study.name}: {study.model}, {len(fit_recs)} fit and {len(recs) - len(fit_recs)} "
        f"validation records, {len(setup.free)} free parameters"
    )
    other_currents = [i for r in recs if r.role != "fit" for i in record_currents(r)]
    problem = _Problem(setup, fit_recs, fit_masks, fit_sub, opts, threads, other_currents)
    # starts
    starts: list[tuple[str, np.ndarray]] = []
    full_lo = setup.fixed_values.copy()
    full_hi = setup.fixed_values.copy()
    full_lo[setup.free], full_hi[setup.free] = setup.lower, setup.upper
    free_names = [setup.names[k] for k in setup.free]
    guess = None
    if any(r.u is not None for r in fit_recs):
        # the convex start groups samples by their constant current (P(i), Q(i) per
        # current); a time-varying, lagged current forms no such groups
        say("convex start skipped: the input varies along the records")
    else:
        try:
            guess = convex_start(
                element,
                setup.fixed_values,
                free_names,
                fit_recs,
                fit_masks,
                fit_sub,
                (full_lo, full_hi),
            )
        except (ValueError, np.linalg.LinAlgError) as exc:  # a start, not the answer
            say(f"convex start failed: {exc}")
    if guess is not None:
        starts.append(("convex", guess))
    starts.append(("nominal", setup.fixed_values.copy()))
    base_theta = [setup.theta_of(p) for _, p in starts]
    base_obj = [problem.objective(th) for th in base_theta]
    if not np.all(np.isfinite(base_obj)) and np.any(np.isfinite(base_obj)):
        # a start whose simulation is not finite (e.g. a convex guess outside what the
        # sub-steps resolve) cannot start Ipopt: drop it
        for (origin, _), f in zip(starts, base_obj, strict=True):
            if not np.isfinite(f):
                say(f"start {origin} dropped: its objective is not finite")
        keep = [k for k, f in enumerate(base_obj) if np.isfinite(f)]
        starts = [starts[k] for k in keep]
        base_theta = [base_theta[k] for k in keep]
        base_obj = [base_obj[k] for k in keep]
    base = (
        base_theta[int(np.nanargmin(base_obj))] if np.any(np.isfinite(base_obj)) else base_theta[-1]
    )
    rng = np.random.default_rng(opts.seed)
    lo_th, hi_th = setup.lower / setup.scale, setup.upper / setup.scale
    tries = 0
    while len(starts) < max(opts.starts, 1) and tries < 100 * max(opts.starts, 1):
        # log-normal around the better base; draws that break a constraint (a law
        # negative, the hysteresis too stiff for the sub-steps) are drawn again
        tries += 1
        xi = rng.standard_normal(base.size)
        big = np.abs(base) > 0.05
        th = np.where(
            big, base * np.exp(opts.start_spread * xi), base + 0.1 * opts.start_spread * xi
        )
        th = np.clip(th, lo_th + 1e-6 * (hi_th - lo_th), hi_th - 1e-6 * (hi_th - lo_th))
        gval = np.array(problem.constraint(th)).ravel()
        if np.all(gval >= problem.lbg) and np.all(gval <= problem.ubg):
            starts.append((f"random {len(starts)}", setup.p_of(th)))
    starts = starts[: max(opts.starts, 1)]
    # screening
    screen = opts.screen_iter if len(starts) > 1 else 0
    summaries = []
    best: tuple[float, np.ndarray, str, int] | None = None
    lbx = setup.lower / setup.scale
    ubx = setup.upper / setup.scale
    if screen > 0:
        solver = problem.solver(screen, opts.tol)
        for k, (origin, p0) in enumerate(starts):
            th0 = np.clip(setup.theta_of(p0), lbx, ubx)
            f0 = problem.objective(th0)
            sol = solver(x0=th0, lbx=lbx, ubx=ubx, lbg=problem.lbg, ubg=problem.ubg)
            st = solver.stats()
            # the objective at the returned point (a failed run may report a stale f)
            fk = problem.objective(np.array(sol["x"]).ravel())
            summaries.append(
                {
                    "start": k,
                    "origin": origin,
                    "objective_initial": f0,
                    "objective_screened": fk,
                    "status": st["return_status"],
                }
            )
            say(
                f"start {k + 1}/{len(starts)} ({origin}): objective {f0:.5f} -> {fk:.5f} "
                f"after {st['iter_count']} iterations"
            )
            theta_k = np.array(sol["x"]).ravel()
            if np.isfinite(fk) and (best is None or fk < best[0]):
                best = (fk, theta_k, origin, k)
    if best is None:
        origin, p0 = starts[0]
        th0 = np.clip(setup.theta_of(p0), lbx, ubx)
        f0 = problem.objective(th0)
        best = (f0 if np.isfinite(f0) else np.inf, th0, origin, 0)
        if not summaries:
            summaries.append(
                {
                    "start": 0,
                    "origin": origin,
                    "objective_initial": f0,
                    "objective_screened": None,
                    "status": "not screened",
                }
            )
    say(f"continuing from start {best[3] + 1} ({best[2]})")
    solver = problem.solver(opts.max_iter, opts.tol)
    sol = solver(x0=best[1], lbx=lbx, ubx=ubx, lbg=problem.lbg, ubg=problem.ubg)
    stats = solver.stats()
    status = str(stats["return_status"])
    converged = status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    theta = np.array(sol["x"]).ravel()
    objective = problem.objective(theta)
    kept = "final Ipopt iterate"
    if not objective <= best[0] and np.isfinite(best[0]):
        # Ipopt may end (e.g. at its iteration limit) worse than where it started: keep
        # the best point seen; the status still says how the final run ended
        theta, objective, kept = best[1], best[0], f"screened point of start {best[3] + 1}"
    p_fit = setup.p_of(theta)
    say(f"Ipopt: {status} after {stats['iter_count']} iterations, objective {objective:.6f}")
    # uncertainty: the Gauss–Newton covariance with one residual variance per record
    r, jac = problem.cache.residuals(theta)
    names = setup.names
    se: dict[str, float | None] = {n: None for n in names}
    if np.all(np.isfinite(r)) and np.all(np.isfinite(jac)):
        cov = gauss_newton_covariance(r, jac, [int(m.sum()) for m in fit_masks])
        se_theta = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        for k, idx in enumerate(setup.free):
            se[names[idx]] = float(se_theta[k] * setup.scale[k])
    else:
        say("no standard errors: the residuals or their Jacobian are not finite")
    # evaluation on every record, and the published reference by the same code
    fixed = setup.fixed
    f_model = simulate_force(element, p_fit, recs, substeps_all, threads, fixed)
    f_half = simulate_force(element, p_fit, recs, [2 * m for m in substeps_all], threads, fixed)
    ref = _reference_element(study)
    f_ref: list[np.ndarray | None] = [None] * len(recs)
    f_ref_same: list[np.ndarray | None] = [None] * len(recs)
    ref_info = None
    if ref is not None:
        ref_el, ref_p = ref
        ref_sub = [record_substeps(ref_el, r, opts, ref_p) for r in recs]
        f_ref_same = list(simulate_force(ref_el, ref_p, recs, ref_sub, threads))
        as_given = [r if r.v_column is None else dataclasses.replace(r, v=r.v_column) for r in recs]
        if any(a.v is not r.v for a, r in zip(as_given, recs, strict=True)):
            ref_sub = [record_substeps(ref_el, r, opts, ref_p) for r in as_given]
            f_ref = list(simulate_force(ref_el, ref_p, as_given, ref_sub, threads))
        else:
            f_ref = f_ref_same
        ref_info = {
            "name": "published UTFSM fit (docs/science.md §5), SI",
            "model": ref_el.name,
            "parameters": dict(zip(ref_el.parameter_names, map(float, ref_p), strict=True)),
        }
    fits, halving = [], 0.0
    for k, rec in enumerate(recs):
        m = masks[k]
        e = nrmse(f_model[k][m], rec.force[m])
        halving = max(halving, abs(e - nrmse(f_half[k][m], rec.force[m])))
        e_ref = nrmse(f_ref[k][m], rec.force[m]) if f_ref[k] is not None else None
        e_same = nrmse(f_ref_same[k][m], rec.force[m]) if f_ref_same[k] is not None else None
        fits.append(
            RecordFit(
                rec.file,
                rec.role,
                rec.current,
                e,
                e_ref,
                e_same,
                int(m.sum()),
                float(rec.t[-1] - rec.t[0]),
                substeps_all[k],
                rec.t,
                rec.x,
                rec.v,
                rec.force,
                f_model[k],
                f_ref[k],
                u=rec.u,
                signals=rec.signals,
            )
        )
    try:
        fr = frequency_response(element, p_fit)
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        say(f"frequency response failed: {exc}")
        fr = None
    elapsed = time.perf_counter() - t_start
    scheme = (
        "RK4 sub-steps per sample, stroke and velocity interpolated linearly"
        if element.states
        else "algebraic (no state)"
    )
    if any(r.u is not None for r in recs):
        scheme += (
            "; input u held over each sample (zero-order hold: u_k over [t_k, t_k+1)) and "
            "fed through the element's driver dynamics"
        )

    def kappa_of(rec: MeasuredRecord) -> float | None:
        vals = [_kappa_bound(element, i, opts, setup.fixed_values) for i in record_currents(rec)]
        return max((v for v in vals if v is not None), default=None)

    integrator = {
        "scheme": scheme,
        "substeps": {rec.file: m for rec, m in zip(recs, substeps_all, strict=True)},
        "kappa_margin": opts.kappa_margin,
        "kappa_bound_1_m": {rec.file: kappa_of(rec) for rec in recs},
        "stability_factor": opts.stability_factor,
        "max_substep_s": opts.max_substep,
        "step_halving_max_change": halving,
        "gauss_newton_evaluations": problem.cache.evaluations,
        "result_from": kept,
    }
    result = IdentificationResult(
        study=study.name,
        study_path=str(study.path),
        model=study.model,
        model_options=element.options(),  # type: ignore[attr-defined]
        status=status,
        converged=converged,
        parameters=dict(zip(names, map(float, p_fit), strict=True)),
        standard_errors=se,
        units={q.name: q.unit for q in element.parameters},
        fixed=tuple(n for k, n in enumerate(names) if k not in setup.free),
        records=tuple(fits),
        objective=objective,
        iterations=int(stats["iter_count"]),
        elapsed_s=elapsed,
        starts=tuple(summaries),
        integrator=integrator,
        reference=ref_info,
        frequency_response=fr,
        warmup=opts.warmup,
        spec={"study": study.to_json(), "versions": _versions()},
    )
    say(
        f"{study.name}: mean NRMSE fit {_fmt(result.mean_nrmse('fit'))}, validate "
        f"{_fmt(result.mean_nrmse('validate'))}; published fit "
        f"{_fmt(result.reference_mean_nrmse('fit'))} / "
        f"{_fmt(result.reference_mean_nrmse('validate'))} ({elapsed:.1f} s)"
    )
    return result


def _fmt(v: float | None) -> str:
    return "–" if v is None else f"{v:.4f}"


def run_study(
    path: str | os.PathLike[str],
    data_root: str | os.PathLike[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> IdentificationResult:
    """Load a record-based study, read its records and fit (no files written).

    Parameters
    ----------
    path
        The study file (TOML).
    data_root
        Folder of the records, overriding the study's ``data_root``.
    progress
        Called with progress messages.
    """
    study = load_study(path, data_root)
    return fit_records(study, load_records(study), progress)


# -- installing a fit for designs ---------------------------------------------------------------
def install_fit(
    result: IdentificationResult,
    data_dir: str | os.PathLike[str],
    extra: dict[str, Any] | None = None,
    force: bool = False,
) -> Path:
    """Write a fit where designs can use it without the measured data.

    Parameters
    ----------
    result
        An identification result.
    data_dir
        The project's ``data`` folder (the file goes to ``data_dir/actuators/``), or the
        ``actuators`` folder itself (a folder named ``actuators`` is used as is).
    extra
        Further entries of the file (e.g. a model choice's table), added as given.
    force
        Replace an installed fit of the same name that differs
        (:func:`workbench.outputs.install_text`: never through a symbolic link).

    Returns
    -------
    Path
        ``<actuators>/<study stem>.json`` with model, model options, parameters (SI),
        units, standard errors, source study, date, Ipopt status and mean NRMSE.
    """
    folder = Path(data_dir)
    if folder.name != "actuators":
        folder = folder / "actuators"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{result.study}.json"
    payload = {
        "model": result.model,
        "model_options": result.model_options,
        "parameters": result.parameters,
        "units": result.units,
        "standard_errors": result.standard_errors,
        "fixed": list(result.fixed),
        "source_study": Path(result.study_path).name,
        "date": date.today().isoformat(),
        "status": result.status,
        "converged": result.converged,
        "mean_nrmse": result.mean_nrmse(),
        "mean_nrmse_by_role": {r: result.mean_nrmse(r) for r in ("fit", "validate")},
        "reference_mean_nrmse": result.reference_mean_nrmse(),
        "records": [
            {"file": r.file, "role": r.role, "current": r.current, "nrmse": r.nrmse}
            for r in result.records
        ],
        "nrmse_definition": "||F_model - F_meas||_2 / ||F_meas - mean(F_meas)||_2 per record, "
        f"warm-up {result.warmup:g} s excluded (docs/science.md §5)",
        **(extra or {}),
    }
    return install_text(path, json.dumps(json_safe(payload), indent=2) + "\n", force)


def load_installed_fit(path: str | os.PathLike[str]) -> ControlElement:
    """The element of an installed fit (:func:`install_fit`), with its parameters.

    Parameters
    ----------
    path
        A ``data/actuators/<name>.json`` file.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read fitted actuator: {exc}", str(path)) from exc
    for key in ("model", "parameters"):
        if key not in data:
            raise InputError(f"missing key {key!r}", str(path))
    options = dict(data.get("model_options", {}))
    element = make_element(data["model"], options, str(path))
    element.values = {k: float(v) for k, v in data["parameters"].items()}
    element.parameter_vector(element.values)
    return element
