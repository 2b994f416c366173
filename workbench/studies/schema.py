"""The study schema: reading and validating a design file into frozen specs.

A design study is a TOML file (``designs/*.toml``) with the sections ``[body]``,
``[suspension]`` and ``[excitation]`` (reference in the README). Every key is
checked on load (:class:`workbench.tomlfile.Section`): an unknown key, a missing key, a
wrong type or an impossible value is reported with the file, the key and what was
expected (:class:`InputError`, exit code 2). Relative paths resolve against the design
file's folder. Every default applied is :mod:`workbench.defaults`'.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any

from workbench import defaults as D
from workbench import excitation as exc
from workbench.actuators.base import ControlElement
from workbench.actuators.ideal import IdealActuator
from workbench.actuators.registry import load_element
from workbench.body import PRESETS, BodyModel, Link, load_body_file
from workbench.closed_loop import EndStops
from workbench.controller import VelocitySensor
from workbench.controller_structure import ControllerStructure, parameter_bounds, parse_controller
from workbench.design_space import DESIGN_UNITS, parse_design_bounds
from workbench.errors import InputError
from workbench.events import parse_events
from workbench.identify.signals import unit_factor
from workbench.limits import (
    MAX_ACCELERATION_RMS,
    MAX_GAIN,
    MAX_OCCUPANT_MASS,
    MAX_SAMPLES,
    memory_estimate,
)
from workbench.outputs import plain_name, safe_stem
from workbench.pareto import ParetoSettings
from workbench.pareto.flat import FLAT_PENALTY
from workbench.record_input import RecordSource, record_spec
from workbench.sensors import SensorSpec
from workbench.studies.specs import (
    CONTROLLED,
    TRAVEL_KINDS,
    BodySpec,
    ExcitationSpec,
    LoopSpec,
    SuspensionSpec,
    SystemSpec,
)
from workbench.timing import LoopTiming
from workbench.tomlfile import NUMBER, Section, read_toml
from workbench.weighting import axis_weighting, discretize

__all__ = ["read_design"]


def _occupant_mass(sec: Section) -> float | None:
    """``occupant_mass`` (kg), within (0, MAX_OCCUPANT_MASS]."""
    mass = sec.number("occupant_mass", None, "kg", 0.0, exclusive=True)
    if mass is not None and mass > MAX_OCCUPANT_MASS:
        raise sec.error(
            "occupant_mass", f"{mass:g} kg is beyond the limit {MAX_OCCUPANT_MASS:g} kg"
        )
    return mass


def _samples_ok(sec: Section, key: str, samples: float, what: str) -> None:
    """Refuse a record longer than ``MAX_SAMPLES`` (and its memory estimate)."""
    if samples > MAX_SAMPLES:
        raise sec.error(
            key,
            f"{what} is {samples:.3g} samples, beyond the limit of {MAX_SAMPLES:.3g} "
            f"(about {memory_estimate(MAX_SAMPLES) / 1e9:.0f} GB at the peak of a front; "
            f"this one would need about {memory_estimate(samples) / 1e9:.3g} GB)",
        )


def _count_rows(path: Path) -> int:
    """Lines of a text file (its data rows and header), read in blocks."""
    count = 0
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            count += block.count(b"\n")
    return count


def _body(sec: Section, axis: str) -> BodySpec:
    """``[body]``: a preset, a body file, or explicit masses and links."""
    anchors = sec.get("anchors", str, D.ANCHORS)
    if anchors not in ("inertial", "cab"):
        raise sec.error("anchors", f"{anchors!r}; expected 'inertial' or 'cab'")
    if sec.has("preset_file"):
        return _body_from_file(sec, axis, anchors)
    if sec.has("preset"):
        name = sec.get("preset", str)
        if name not in PRESETS:
            raise sec.error("preset", f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
        mass = _occupant_mass(sec)
        model = PRESETS[name]() if mass is None else PRESETS[name](mass)
        sec.finish()
        if model.axis != axis:
            raise sec.error(
                "preset", f"preset {name!r} is for axis {model.axis}, the design is {axis}"
            )
        return BodySpec(model=model, anchors=anchors, preset=name)
    masses = sec.get("masses", list, what="a list of masses in kg (or a preset)")
    if not masses or not all(isinstance(m, NUMBER) and not isinstance(m, bool) for m in masses):
        raise sec.error("masses", "expected a non-empty list of numbers in kg")
    raw_links = sec.get("links", list, [], what="a list of tables {a, b, c, d}")
    links = []
    for i, item in enumerate(raw_links):
        ls = Section(item, f"{sec.where}.links[{i}]", sec.source)
        a = ls.get("a", int, what="a mass index (1-based)")
        b = ls.get("b", int, None, what="a mass index, or omit for an immovable part")
        c = ls.number("c", D.LINK_STIFFNESS, "N/m")
        d = ls.number("d", D.LINK_DAMPING, "N s/m")
        ls.finish()
        links.append(Link(a, b, c, d))
    name = sec.get("name", str, D.BODY_NAME)
    sec.finish()
    try:
        model = BodyModel(
            masses=tuple(float(m) for m in masses), links=tuple(links), axis=axis, name=name
        )
    except InputError as err:
        raise InputError(f"[body] {err}", str(sec.source)) from None
    return BodySpec(model=model, anchors=anchors)


def _body_from_file(sec: Section, axis: str, anchors: str) -> BodySpec:
    """``[body] preset_file``: a body file (``workbench identify --install`` of an
    apparent-mass study), relative to the design file's folder or to the repository."""
    if sec.has("preset"):
        raise sec.error("preset_file", "give either preset or preset_file, not both")
    rel = sec.get("preset_file", str, what="a body file (JSON)")
    mass = _occupant_mass(sec)
    sec.finish()
    tried = [sec.source.parent / rel, Path(__file__).resolve().parents[2] / rel]
    path = next((p for p in tried if p.is_file()), None)
    if path is None:
        raise sec.error("preset_file", f"{rel!r} not found: tried {[str(p) for p in tried]}")
    try:
        model = load_body_file(path, axis)
        model = model if mass is None else model.scaled(mass)
    except InputError as err:
        raise sec.error("preset_file", str(err)) from None
    return BodySpec(model=model, anchors=anchors, preset_file=path)


def _suspension(sec: Section) -> SuspensionSpec:
    """``[suspension]``: the passive stiffness and damping, the travel and its end stops."""
    cs = sec.number("cs", ..., "N/m", 0.0)
    ds = sec.number("ds", ..., "N s/m", 0.0)
    limit = sec.number("travel_limit", ..., "m", 0.0, exclusive=True)
    use_stops = sec.get("end_stops", bool, D.END_STOPS)
    k = sec.number("end_stop_stiffness", D.END_STOP_STIFFNESS, "N/m", 0.0)
    d = sec.number("end_stop_damping", D.END_STOP_DAMPING, "N s/m", 0.0)
    kind = sec.get("travel_kind", str, D.TRAVEL_KIND)
    if kind not in TRAVEL_KINDS:
        raise sec.error("travel_kind", f"{kind!r}; expected one of {list(TRAVEL_KINDS)}")
    sec.finish()
    stops = EndStops(limit, k, d) if use_stops else None
    return SuspensionSpec(cs=cs, ds=ds, travel_limit=limit, end_stops=stops, travel_kind=kind)


def _excitation(sec: Section, base: Path) -> ExcitationSpec:
    """``[excitation]``: a spectrum to synthesise, or a measured record (``base``: the
    design file's folder)."""
    fs = sec.number("fs", ..., "Hz", 0.0, exclusive=True)
    raw_events = sec.get("events", list, [], what="a list of event tables")
    transient = sec.number("transient", D.TRANSIENT, "s", 0.0)
    hp = sec.number("highpass_hz", D.HIGHPASS_HZ, "Hz", 0.0, exclusive=True)
    order = sec.get("highpass_order", int, D.HIGHPASS_ORDER)
    if order < 2:
        raise sec.error("highpass_order", f"{order}; expected >= 2 (else displacement drifts)")
    rms = sec.number("rms", None, "m/s2", 0.0, exclusive=True)
    if rms is not None and rms > MAX_ACCELERATION_RMS:
        raise sec.error("rms", f"{rms:g} m/s2 is beyond the limit {MAX_ACCELERATION_RMS:g} m/s2")
    common = {"fs": fs, "transient": transient, "highpass_hz": hp, "highpass_order": order}
    common["rms"] = rms
    if sec.has("record"):
        return _record_excitation(sec, base, raw_events, common)
    return _spectrum_excitation(sec, base, raw_events, common)


def _record_excitation(
    sec: Section, base: Path, raw_events: list, common: dict[str, Any]
) -> ExcitationSpec:
    """``[excitation] record``: a measured record, in the short form or the long one."""
    rec = base / sec.get("record", str, what="a record file path (CSV, TXT or MAT)")
    if rec.is_dir():
        raise sec.error("record", f"{rec} is a folder; expected a record file")
    if not rec.is_file():
        raise sec.error("record", f"file {rec} does not exist")
    _samples_ok(sec, "record", _count_rows(rec) - 1, f"the record {rec.name}")
    duration = sec.number("duration", None, "s", 0.0, exclusive=True)
    if sec.has("signals"):  # the long form: the signal reader's table
        short = [k for k in ("column", "unit", "time_column") if sec.has(k)]
        if short:
            raise sec.error(
                short[0], "give the record's columns in [excitation.signals], not both forms"
            )
        spec = record_spec(sec.get("signals", dict), str(sec.source))
        source = RecordSource(rec, spec)
    else:
        column = sec.get("column", str, None)
        unit = sec.get("unit", str, D.RECORD_UNIT)
        unit_factor("a", unit, "[excitation] unit", str(sec.source))
        source = RecordSource(rec, None, column, unit, sec.get("time_column", str, None))
    sec.finish()
    transient = common["transient"]
    if duration is not None and transient >= duration:
        raise sec.error("transient", f"{transient} s is not shorter than duration {duration} s")
    events = parse_events(raw_events, "[excitation] events", str(sec.source), duration)
    return ExcitationSpec(
        **common, duration=duration, record=rec, record_source=source, events=events
    )


def _spectrum_excitation(
    sec: Section, base: Path, raw_events: list, common: dict[str, Any]
) -> ExcitationSpec:
    """``[excitation] spectrum``: a spectrum CSV or a shape table, synthesised."""
    fs, transient, rms = common["fs"], common["transient"], common["rms"]
    duration = sec.number("duration", ..., "s", 0.0, exclusive=True)
    seed = sec.get("seed", int, D.EXCITATION_SEED)
    spec_raw = sec.get("spectrum", (str, dict), what="a spectrum CSV path or a shape table")
    sec.finish()
    if transient >= duration:
        raise sec.error("transient", f"{transient} s is not shorter than duration {duration} s")
    _samples_ok(sec, "duration", duration * fs, f"{duration:g} s at {fs:g} Hz")
    if isinstance(spec_raw, str):
        path = base / spec_raw
        if not path.is_file():
            raise sec.error("spectrum", f"file {path} does not exist")
        spec_dict: dict[str, Any] = {"file": spec_raw}
    else:
        spec_dict = spec_raw
    try:
        spectrum = exc.Spectrum.from_spec(spec_dict, base_dir=base)
        if rms is not None:  # the level of the study, the shape of the spectrum
            spectrum = spectrum.scaled(rms)
    except InputError as err:
        raise InputError(f"[excitation] spectrum: {err}", str(sec.source)) from None
    events = parse_events(raw_events, "[excitation] events", str(sec.source), duration)
    return ExcitationSpec(
        **common,
        duration=duration,
        seed=seed,
        spectrum=spectrum,
        spectrum_source=str(spec_raw),
        events=events,
    )


def _bounds(sec: Section, key: str, default: Any = ...) -> tuple[float, float]:
    """A gain's ``[lower, upper]`` bounds, each within ``MAX_GAIN`` in size."""
    value = sec.get(key, list, default, what="a list [lower, upper]")
    if value is None:
        return None
    ok = len(value) == 2 and all(isinstance(v, NUMBER) and not isinstance(v, bool) for v in value)
    if not ok:
        raise sec.error(key, f"expected [lower, upper] numbers, got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not lo < hi:
        raise sec.error(key, f"bounds [{lo}, {hi}] need lower < upper")
    if not (math.isfinite(lo) and math.isfinite(hi)) or max(abs(lo), abs(hi)) > MAX_GAIN:
        raise sec.error(key, f"bounds [{lo:g}, {hi:g}] go beyond the limit of {MAX_GAIN:g} in size")
    return lo, hi


def _pareto(sec: Section) -> dict[str, Any]:
    """``[pareto]``: the fields of :class:`workbench.pareto.ParetoSettings` it sets."""
    out: dict[str, Any] = {
        "k1_bounds": _bounds(sec, "k1", D.K1_BOUNDS),
        "k2_bounds": _bounds(sec, "k2", D.K2_BOUNDS),
        "points": sec.get("points", int, D.POINTS),
        "starts": sec.get("starts", int, D.STARTS),
        "seed": sec.get("seed", int, D.PARETO_SEED),
        "margin": sec.number("margin", D.MARGIN, "1/s", 0.0),
        "min_damping": sec.number("min_damping", D.MIN_DAMPING, ""),
        "extra_delay": sec.number("extra_delay", D.EXTRA_DELAY, "s", 0.0),
        "smoothing": sec.number("smoothing", D.SMOOTHING, "", 0.0, exclusive=True),
        "ks_rho": sec.number("ks_rho", D.KS_RHO, "", 0.0, exclusive=True),
        "transcription": sec.get("transcription", str, D.TRANSCRIPTION),
        "segments": sec.get("segments", int, D.SEGMENTS),
        "max_iter": sec.get("max_iter", int, D.MAX_ITER),
        "spread_seeds": sec.get("spread_seeds", int, D.SPREAD_SEEDS),
        "polish": sec.get("polish", int, D.POLISH),
        "flat_penalty": sec.number("flat_penalty", FLAT_PENALTY, "", 0.0),
    }
    try:  # the settings' own checks (points, starts, transcription, the margin rule)
        ParetoSettings(**out)
    except InputError as err:
        raise InputError(str(err), str(sec.source)) from None
    if out["segments"] < 1 or out["max_iter"] < 1:
        raise sec.error("segments", "segments and max_iter must be at least 1")
    if out["polish"] is not None and out["polish"] < 0:
        raise sec.error("polish", f"{out['polish']}; expected at least 0")
    if out["spread_seeds"] < 1:
        raise sec.error(
            "spread_seeds",
            f"{out['spread_seeds']}; expected at least 1 fresh record (the statistics of each "
            "point come from them)",
        )
    if not 0 <= out["min_damping"] < 1:
        raise sec.error("min_damping", f"{out['min_damping']}; expected a damping ratio in [0, 1)")
    sec.finish()
    return out


def _element_path(base: Path, rel: str, element_dir: Path | None) -> Path:
    """Where a system's fitted-element file is read: ``element_dir`` first, if given."""
    if element_dir is not None and (element_dir / Path(rel).name).is_file():
        return element_dir / Path(rel).name
    return base / rel


def _sensor_spec(sec: Section, key: str, unit: str) -> SensorSpec:
    """A sensor's noise and anti-alias filter: ``[loop.<key>]``."""
    sub = sec.table(key, {})
    noise = sub.number("noise_rms", D.SENSOR_NOISE_RMS, unit, 0.0)
    corner = sub.number("antialias_hz", D.ANTIALIAS_HZ, "Hz", 0.0, exclusive=True)
    order = sub.get("antialias_order", int, D.ANTIALIAS_ORDER)
    sub.finish()
    try:
        return SensorSpec(noise, corner, order)
    except InputError as err:
        raise sub.error("antialias_order", str(err)) from None


def _loop(sec: Section, fs: float) -> LoopSpec:
    """``[loop]``: the controller's rate and delay, and the sensors' noise and filters."""
    rate = sec.number("rate", D.LOOP_RATE, "Hz", 0.0, exclusive=True)
    delay = sec.number("delay", D.LOOP_DELAY, "s", 0.0)
    deflection = _sensor_spec(sec, "deflection", "m")
    accelerometer = _sensor_spec(sec, "accelerometer", "m/s2")
    seed = sec.get("noise_seed", int, D.NOISE_SEED)
    sec.finish()
    try:
        timing = LoopTiming.default(fs, rate) if delay is None else LoopTiming(fs, delay, rate)
    except InputError as err:
        raise InputError(str(err), str(sec.source)) from None
    return LoopSpec(timing, deflection, accelerometer, seed)


def _system(
    name: str,
    sec: Section,
    base: Path,
    pareto: dict[str, Any],
    element_dir: Path | None = None,
    loop: LoopSpec | None = None,
) -> SystemSpec:
    """A controlled system's section (``[semi-active]``, ``[active]``, ``[ideal]``):
    its sensor, suspension overrides and settings, then its element."""
    velocity = sec.get("velocity", str, D.VELOCITY)
    hp = sec.number("velocity_highpass_hz", D.VELOCITY_HIGHPASS_HZ, "Hz", 0.0, exclusive=True)
    try:
        chain = loop.sensors(VelocitySensor(velocity, hp))
    except InputError as err:
        raise sec.error("velocity", str(err)) from None
    cs_override = sec.number("cs", None, "N/m", 0.0)
    ds_override = sec.number("ds", None, "N s/m", 0.0)
    substeps = sec.get("substeps", int, None)
    if substeps is not None and substeps < 1:
        raise sec.error("substeps", f"{substeps}; expected at least 1 (or omit: automatic)")
    structure = parse_controller(sec.table("controller", {}))
    settings = _system_settings(sec, pareto, structure, loop.timing.rate)
    if name == "ideal":
        element, nlp_element, bandwidth, source = _ideal_element(sec)
    else:
        element, nlp_element, bandwidth, source = _fitted_element(name, sec, base, element_dir)
    try:
        ps = ParetoSettings(**settings)
    except InputError as err:
        raise InputError(f"[{name}] {err}", str(sec.source)) from None
    return SystemSpec(
        name,
        element,
        nlp_element,
        chain,
        bandwidth,
        ps,
        substeps,
        source,
        cs_override,
        ds_override,
        structure,
    )


def _system_settings(
    sec: Section, pareto: dict[str, Any], structure: ControllerStructure, rate: float
) -> dict[str, Any]:
    """``[pareto]``'s settings with a system's own bounds and ``design_bounds`` (the
    seat's ``cs``, ``ds`` and the controller's parameters under their names)."""
    k1 = _bounds(sec, "k1", None)
    k2 = _bounds(sec, "k2", None)
    settings = dict(pareto)
    if k1 is not None:
        settings["k1_bounds"] = k1
    if k2 is not None:
        settings["k2_bounds"] = k2
    where = f"[{sec.where}] design_bounds"
    given: dict[str, Any] = {}
    if sec.has("design_bounds"):
        raw = sec.get("design_bounds", dict, what="a table { cs = [lo, hi], ds = [lo, hi] }")
        names = structure.parameter_names
        for name in raw:
            if name not in names and name not in DESIGN_UNITS:
                raise InputError(
                    f"{where}: unknown name {name!r}; expected one of {list(DESIGN_UNITS)} "
                    f"(the seat's) or {list(names)} (the controller's)",
                    str(sec.source),
                )
        given = {n: v for n, v in raw.items() if n in names}
        seat = {n: v for n, v in raw.items() if n not in names}
        if seat:
            try:
                settings["design_bounds"] = parse_design_bounds(seat, where)
            except InputError as err:
                raise InputError(str(err), str(sec.source)) from None
    defaults = structure.default_bounds(settings["k1_bounds"], settings["k2_bounds"], rate)
    try:
        bounds = parameter_bounds(structure, given, defaults, rate, where)
    except InputError as err:
        raise InputError(str(err), str(sec.source)) from None
    if structure.is_default:
        settings["k1_bounds"], settings["k2_bounds"] = (b[1:] for b in bounds)
    else:
        settings["controller_bounds"] = bounds
    return settings


def _ideal_element(sec: Section) -> tuple[ControlElement, None, float, str]:
    """``[ideal]``: the ideal actuator (element, no surrogate, bandwidth Hz, no file)."""
    f_c = sec.number("bandwidth_hz", D.IDEAL_BANDWIDTH_HZ, "Hz", 0.0, exclusive=True)
    fmax = sec.number("max_force", D.IDEAL_MAX_FORCE, "N", 0.0, exclusive=True)
    sec.finish()
    return IdealActuator({"f_c": f_c}, max_force=fmax), None, f_c, ""


def _fitted_element(
    name: str, sec: Section, base: Path, element_dir: Path | None
) -> tuple[ControlElement, ControlElement | None, float, str]:
    """``[semi-active]`` or ``[active]``: the fitted element (and the NLP's surrogate),
    its bandwidth (Hz) and its file."""
    rel = sec.get("element", str, what="a fitted-actuator JSON file (data/actuators/...)")
    source = str(_element_path(base, rel, element_dir))
    options: dict[str, Any] = {}
    if name == "semi-active":
        cmax = sec.number("current_max", None, "A", 0.0, exclusive=True)
        if cmax is not None:
            options["current_max"] = cmax
        fscale = sec.number("force_scale", None, "", 0.0, exclusive=True)
        if fscale is not None:
            options["force_scale"] = fscale
        bandwidth = sec.number(
            "bandwidth_hz", D.SEMI_ACTIVE_BANDWIDTH_HZ, "Hz", 0.0, exclusive=True
        )
        nlp_rel = sec.get("nlp_element", str, None)
    else:
        for key, unit in (
            ("bias_pressure", "Pa"),
            ("max_pressure", "Pa"),
            ("tau", "s"),
            ("stroke", "m"),
        ):
            value = sec.number(key, None, unit, 0.0, exclusive=True)
            if value is not None:
                options[key] = value
        bandwidth = sec.number("bandwidth_hz", D.ACTIVE_BANDWIDTH_HZ, "Hz", 0.0, exclusive=True)
        nlp_rel = None
    sec.finish()
    nlp_element = None
    try:
        element = load_element(_element_path(base, rel, element_dir), options)
        if nlp_rel is not None:
            nlp_element = load_element(_element_path(base, nlp_rel, element_dir), dict(options))
    except InputError as err:
        raise InputError(f"[{name}] element: {err}", str(sec.source)) from None
    if bandwidth is None:  # the muscle pair: its pressure lag
        tau = float(element.parameter_vector()[element.parameter_names.index("tau")])
        bandwidth = 1.0 / (2 * math.pi * tau)
    return element, nlp_element, bandwidth, source


def _design_bounds(sec: Section) -> tuple[tuple[str, float, float], ...]:
    """A section's ``design_bounds`` (:func:`workbench.design_space.parse_design_bounds`)."""
    value = sec.get("design_bounds", dict, what="a table { cs = [lo, hi], ds = [lo, hi] }")
    try:
        return parse_design_bounds(value, f"[{sec.where}] design_bounds")
    except InputError as err:
        raise InputError(str(err), str(sec.source)) from None


def _passive(sec: Section, pareto: dict[str, Any]) -> ParetoSettings:
    """``[passive]``: the passive seat's front over the suspension's own parameters."""
    settings = dict(pareto) | {"controlled": False}
    settings["design_bounds"] = _design_bounds(sec)
    sec.finish()
    try:
        return ParetoSettings(**settings)
    except InputError as err:
        raise InputError(f"[passive] {err}", str(sec.source)) from None


def read_design(path: str | Path, element_dir: str | Path | None = None) -> dict[str, Any]:
    """Read and validate a design file into the fields of a
    :class:`workbench.studies.build.Design` (:func:`workbench.studies.load_design`
    builds the design from them and checks its loops).

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    element_dir : str or pathlib.Path or None
        A folder of fitted-element files read instead of the design's own (see
        :func:`workbench.studies.load_design`).

    Returns
    -------
    dict of str to Any
        ``path``, ``name``, ``axis``, ``description``, the specs ``body``,
        ``suspension``, ``excitation``, ``weighting``, ``systems``, ``raw``,
        ``element_dir``, ``loop`` and ``passive_settings``.

    Raises
    ------
    InputError
        Naming the file, the key and what was expected, for anything wrong.
    """
    path = Path(path)
    raw = read_toml(path, "design")
    top = Section(raw, "top level", path)
    name = (
        plain_name(top.get("name", str), "name", str(path))
        if top.has("name")
        else safe_stem(path.stem)
    )
    description = top.get("description", str, "")
    axis = top.get("axis", str, what="'x', 'y' or 'z'")
    if axis not in ("x", "y", "z"):
        raise top.error("axis", f"{axis!r}; expected 'x', 'y' or 'z'")
    body = _body(Section(top.get("body", dict), "body", path), axis)
    suspension = _suspension(Section(top.get("suspension", dict), "suspension", path))
    excitation = _excitation(Section(top.get("excitation", dict), "excitation", path), path.parent)
    weighting = axis_weighting(axis)
    _check_rate(path, body, suspension, excitation, weighting)
    pareto = _pareto(Section(top.get("pareto", dict, {}), "pareto", path))
    loop = _loop(Section(top.get("loop", dict, {}), "loop", path), excitation.fs)
    edir = Path(element_dir) if element_dir is not None else None
    if edir is not None and not edir.is_dir():
        raise InputError(f"element folder {edir} does not exist", str(path))
    systems = {
        name: _system(
            name, Section(top.get(name, dict), name, path), path.parent, pareto, edir, loop
        )
        for name in CONTROLLED
        if top.has(name)
    }
    passive = (
        _passive(Section(top.get("passive", dict), "passive", path), pareto)
        if top.has("passive")
        else None
    )
    top.finish()
    return {
        "path": path,
        "name": name,
        "axis": axis,
        "description": description,
        "body": body,
        "suspension": suspension,
        "excitation": excitation,
        "weighting": weighting,
        "systems": systems,
        "raw": _resolved_raw(raw, body, edir),
        "element_dir": edir,
        "loop": loop,
        "passive_settings": passive,
    }


def _check_rate(
    path: Path,
    body: BodySpec,
    suspension: SuspensionSpec,
    excitation: ExcitationSpec,
    weighting: str,
) -> None:
    """The sample rate must resolve the weighting and the body modes."""
    try:
        discretize(weighting, excitation.fs)
    except InputError as err:
        raise InputError(f"[excitation] fs: {err}", str(path)) from None
    f_body = body.model.natural_frequencies(suspension.cs, suspension.ds).max()
    need = D.SAMPLES_PER_PERIOD * f_body
    if excitation.fs < need:
        raise InputError(
            f"[excitation] fs: {excitation.fs} Hz is too low for the body's highest mode at "
            f"{f_body:.3g} Hz; expected at least {need:.3g} Hz "
            f"({D.SAMPLES_PER_PERIOD} samples a period)",
            str(path),
        )


def _resolved_raw(raw: dict[str, Any], body: BodySpec, edir: Path | None) -> dict[str, Any]:
    """The parsed TOML with the digests of the files it reads beside it (the study's
    digest covers them)."""
    if body.preset_file is not None:  # the body file's content is part of the study
        raw = raw | {"body_file": hashlib.sha256(body.preset_file.read_bytes()).hexdigest()}
    if edir is not None:  # the refitted files are part of the resolved study
        raw = raw | {
            "element_dir": {
                f.name: hashlib.sha256(f.read_bytes()).hexdigest()
                for f in sorted(edir.glob("*.json"))
            }
        }
    return raw
