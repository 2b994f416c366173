"""The validated design and its builders: the loops, evaluators and problems of a study.

:class:`Design` holds the specs :mod:`workbench.studies.schema` read from a design file
and builds from them the closed loops (:mod:`workbench.closed_loop`), the exact gain
evaluator (:mod:`workbench.evaluation`), the ε-constraint problems
(:mod:`workbench.pareto`), the base motion and the linear models of the stationary
evaluation (:mod:`workbench.shaping`, :mod:`workbench.stationary`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from workbench import defaults as D
from workbench import excitation as exc
from workbench.closed_loop import ClosedLoop, Simulation
from workbench.controller import ControlStrategy
from workbench.errors import InputError
from workbench.evaluation import GainEvaluator
from workbench.events import event_motion
from workbench.limits import EXCITATION_FLOOR
from workbench.pareto import POLISH_EVALUATIONS, ParetoProblem, ParetoSettings
from workbench.plant import Plant, build_plant, parameter_vector, symbolic_plant
from workbench.record_input import MeasuredRecord, RecordSource, read_record, welch_spectrum
from workbench.shaping import DEFAULT_ORDER, ShapingFilter, fit_shaping_filter
from workbench.stationary import DEFAULT_BANDWIDTH_HZ, AugmentedPlant, augmented_plant
from workbench.studies.specs import (
    SYSTEMS,
    BodySpec,
    ExcitationSpec,
    LoopSpec,
    SuspensionSpec,
    SystemSpec,
)
from workbench.timing import LoopTiming
from workbench.weighting import apply_weighting

__all__ = ["Design"]


@dataclass
class Design:
    """A validated design study.

    Attributes
    ----------
    path
        The design file.
    name
        The study's name (defaults to the file stem).
    axis
        ``"x"``, ``"y"`` or ``"z"``.
    description
        The study's description (``""``).
    body, suspension, excitation
        The validated sections.
    weighting
        The ISO 2631-1 weighting of the axis (Wd for x and y, Wk for z).
    systems
        The controlled systems by name (:class:`SystemSpec`).
    raw
        The parsed TOML (with the digests of the files it names), the source of
        :meth:`digest`.
    element_dir
        The folder of refitted element files read instead of the design's own, or None
        (see :func:`load_design`).
    loop
        The control path (``[loop]``): timing and sensors.
    passive_settings
        The passive seat's front (``[passive] design_bounds``), or ``None``.
    """

    path: Path
    name: str
    axis: str
    description: str
    body: BodySpec
    suspension: SuspensionSpec
    excitation: ExcitationSpec
    weighting: str
    systems: dict[str, SystemSpec] = field(default_factory=dict)
    raw: dict[str, Any] = field(repr=False, default_factory=dict)
    element_dir: Path | None = None
    loop: LoopSpec | None = None
    passive_settings: ParetoSettings | None = None
    _motion: exc.BaseMotion | None = field(default=None, repr=False)
    _record: Any = field(default=None, repr=False)

    # -- the model ------------------------------------------------------------------------
    @property
    def parameters(self) -> dict[str, float]:
        """Body and suspension values under the paper's symbols (SI), e.g. ``m1 … cs ds``."""
        return self.body.model.parameters() | {"cs": self.suspension.cs, "ds": self.suspension.ds}

    def plant(self, anchors: str | None = None) -> Plant:
        """The LFT plant of eqs 4.3–4.13.

        Parameters
        ----------
        anchors : str or None
            ``"inertial"`` or ``"cab"``; ``None``: the design's choice.

        Returns
        -------
        workbench.plant.Plant
        """
        return build_plant(
            self.body.model, self.suspension.cs, self.suspension.ds, anchors or self.body.anchors
        )

    def system(self, name: str) -> SystemSpec:
        """The controlled system ``name`` of the design.

        Parameters
        ----------
        name : str
            ``"semi-active"``, ``"active"`` or ``"ideal"``.

        Returns
        -------
        SystemSpec

        Raises
        ------
        InputError
            Not a system, or the design has no such section.
        """
        if name not in SYSTEMS:
            raise InputError(f"system {name!r} is not one of {list(SYSTEMS)}")
        if name == "passive" or name not in self.systems:
            raise InputError(
                f"system {name!r}: the design has no [{name}] section"
                + (f" (it has {sorted(self.systems)})" if self.systems else ""),
                str(self.path),
            )
        return self.systems[name]

    def suspension_of(self, system: str) -> tuple[float, float]:
        """The passive stiffness (N/m) and damping (N s/m) beside ``system``'s element.

        Parameters
        ----------
        system : str
            ``"passive"`` or a controlled system of the design.

        Returns
        -------
        tuple of float
            c_s (N/m), d_s (N s/m).
        """
        if system == "passive":
            return self.suspension.cs, self.suspension.ds
        spec = self.system(system)
        cs = self.suspension.cs if spec.cs is None else spec.cs
        ds = self.suspension.ds if spec.ds is None else spec.ds
        return cs, ds

    def closed_loop(
        self,
        system: str = "passive",
        smoothing: float | None = None,
        surrogate: bool = False,
        suspension: dict[str, float] | None = None,
    ) -> ClosedLoop:
        """The closed loop of ``system`` as one CasADi model.

        Parameters
        ----------
        system
            ``"passive"``, ``"semi-active"``, ``"active"`` or ``"ideal"``.
        smoothing
            ``None`` for the exact control-element rule; a width for the NLP's smoothed one.
        surrogate
            Use the system's NLP surrogate element where it has one.
        suspension
            ``{"cs": N/m, "ds": N s/m}`` (either) in place of the system's own, e.g. a
            point of a front that varies them.
        """
        if system not in SYSTEMS:
            raise InputError(f"system {system!r} is not available; expected one of {SYSTEMS}")
        common = {"end_stops": self.suspension.end_stops, "system": system}
        values = dict(zip(("cs", "ds"), self.suspension_of(system), strict=True))
        values |= suspension or {}
        plant = build_plant(self.body.model, values["cs"], values["ds"], self.body.anchors)
        if system == "passive":
            return ClosedLoop(plant, self.excitation.fs, self.weighting, **common)
        spec = self.system(system)
        el = spec.nlp_element if (surrogate and spec.nlp_element is not None) else spec.element
        strategy = ControlStrategy(el, el.parameter_vector(), smoothing=smoothing)
        return ClosedLoop(
            plant,
            self.excitation.fs,
            self.weighting,
            substeps=spec.substeps,
            strategy=strategy,
            sensor=spec.sensor,
            timing=self.timing,
            controller=spec.controller,
            **common,
        )

    @property
    def timing(self) -> LoopTiming:
        """The controller's rate and delay (``[loop]``; default one sample at ``fs``)."""
        if self.loop is not None:
            return self.loop.timing
        return LoopTiming.default(self.excitation.fs)

    def gain_evaluator(
        self, system: str, suspension: dict[str, float] | None = None
    ) -> GainEvaluator:
        """Exact evaluation of gain pairs of ``system`` over the study's record.

        Parameters
        ----------
        system : str
            A controlled system of the design.
        suspension : dict of str to float or None
            ``{"cs": N/m, "ds": N s/m}`` (either) in place of the system's own, as
            :meth:`closed_loop`.

        Returns
        -------
        workbench.evaluation.GainEvaluator
        """
        spec = self.system(system)
        m = self.base_motion()
        return GainEvaluator(
            self.closed_loop(system, suspension=suspension),
            (m.displacement, m.velocity, m.acceleration),
            self.excitation.transient,
            spec.settings.rule,
            self.suspension.travel_kind,
            margin_loop=self.margin_loop(system, suspension),
        )

    def margin_loop(
        self, system: str, suspension: dict[str, float] | None = None
    ) -> ClosedLoop | None:
        """The loop the stability margin is read from, or ``None`` (the exact loop).

        With a surrogate element (the memoryless MR model beside Bouc–Wen), the margin is
        read from the loop with the surrogate and the exact rule: a hysteresis's memory
        states are neutrally stable at rest by construction and would say nothing.

        Parameters
        ----------
        system : str
            A controlled system of the design.
        suspension : dict of str to float or None
            c_s, d_s in place of the system's own, as :meth:`closed_loop`.

        Returns
        -------
        ClosedLoop or None
        """
        spec = self.system(system)
        if spec.nlp_element is None:
            return None
        return self.closed_loop(system, surrogate=True, suspension=suspension)

    def pareto_problem(
        self, system: str, progress=None, transcription: str | None = None, **overrides: Any
    ) -> ParetoProblem:
        """The ε-constraint problems of ``system`` (settings from the design, overridable).

        ``"passive"`` is the passive seat's front over its ``[passive] design_bounds``.
        Where the settings carry ``design_bounds``, the loops get a parametric plant (its
        RK4 substeps those the stiffest corner of the bounds needs) and the problem the
        plant's parameters at the design's values.

        Parameters
        ----------
        system : str
            ``"passive"`` or a controlled system of the design.
        progress : callable or None
            Called with each point's progress (:class:`workbench.pareto.ParetoProblem`).
        transcription : str or None
            ``"single_shooting"`` or ``"multiple_shooting"`` in place of the design's.
        **overrides : Any
            Fields of :class:`workbench.pareto.ParetoSettings` in place of the design's.

        Returns
        -------
        workbench.pareto.ParetoProblem
        """
        settings = self.settings_of(system)
        surrogate = system != "passive" and self.system(system).nlp_element is not None
        if transcription is not None:
            overrides["transcription"] = transcription
        if overrides:
            try:
                settings = replace(settings, **overrides)
            except InputError as err:
                raise InputError(str(err), str(self.path)) from None
        m = self.base_motion()
        nlp_loop = self.closed_loop(system, smoothing=settings.smoothing, surrogate=True)
        exact_loop = self.closed_loop(system)
        margin_loop = self.margin_loop(system) if system != "passive" else None
        extra: dict[str, Any] = {}
        if settings.design_bounds:
            sp = symbolic_plant(self.body.model, self.body.anchors)
            corner = {n: hi for n, _, hi in settings.design_bounds}

            def parametric(loop: ClosedLoop, **kw: Any) -> ClosedLoop:
                stiff = self.closed_loop(system, suspension=corner, **kw).substeps
                return loop.with_parametric(sp, max(loop.substeps, stiff))

            nlp_loop = parametric(nlp_loop, smoothing=settings.smoothing, surrogate=True)
            exact_loop = parametric(exact_loop)
            if margin_loop is not None:
                margin_loop = parametric(margin_loop, surrogate=True)
            cs, ds = self.suspension_of(system)
            extra = {
                "plant_parameters": parameter_vector(self.body.model, cs, ds),
                "parameter_names": tuple(sp.names),
            }
        return ParetoProblem(
            nlp_loop=nlp_loop,
            exact_loop=exact_loop,
            motion=(m.displacement, m.velocity, m.acceleration),
            transient=self.excitation.transient,
            settings=settings,
            travel_limit=self.suspension.travel_limit,
            progress=progress,
            design=self.name,
            travel_kind=self.suspension.travel_kind,
            spread_motions=self.spread_motions(settings.spread_seeds),
            margin_loop=margin_loop,
            polish=(
                settings.polish
                if settings.polish is not None
                else (POLISH_EVALUATIONS if surrogate else 0)
            ),
            **extra,
        )

    def settings_of(self, system: str) -> ParetoSettings:
        """The Pareto settings of ``system``.

        Parameters
        ----------
        system : str
            A controlled system, or ``"passive"``: its ``[passive]`` section.

        Returns
        -------
        workbench.pareto.ParetoSettings
        """
        if system == "passive":
            if self.passive_settings is None:
                raise InputError(
                    "system 'passive': the design has no [passive] section; its front varies "
                    "the suspension's own parameters, e.g. [passive] design_bounds = "
                    "{ cs = [2000, 40000], ds = [100, 8000] } (N/m, N s/m)",
                    str(self.path),
                )
            return self.passive_settings
        return self.system(system).settings

    @property
    def spread_seeds(self) -> int:
        """Fresh records every front point is re-evaluated on (``[pareto] spread_seeds``,
        shared by the systems)."""
        for settings in [s.settings for s in self.systems.values()] + [self.passive_settings]:
            if settings is not None:
                return settings.spread_seeds
        return D.SPREAD_SEEDS

    def spread_motions(self, count: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Base motions of ``count`` fresh seeds (seed + 1, …), for the spread of a front.

        Parameters
        ----------
        count : int
            Number of fresh records (none for a measured record or ``count <= 0``).

        Returns
        -------
        list of tuple of numpy.ndarray
            (displacement m, velocity m/s, acceleration m/s2) of each.
        """
        if self.excitation.record is not None or count <= 0:
            return []
        out = []
        for j in range(1, count + 1):
            m = self.with_seed(self.excitation.seed + j).base_motion()
            out.append((m.displacement, m.velocity, m.acceleration))
        return out

    def check_limits(self) -> None:
        """Build every loop of the design (not its steps: cheap) so that one needing more
        RK4 substeps than :data:`workbench.limits.MAX_SUBSTEPS` is refused at load.

        Raises
        ------
        InputError
            Naming the system, the substeps needed, the part of the loop that needs them
            and its keys.
        """
        try:
            self.closed_loop("passive")
            for name, spec in self.systems.items():
                self.closed_loop(name)
                if spec.nlp_element is not None:
                    self.closed_loop(name, spec.settings.smoothing, surrogate=True)
        except InputError as err:
            raise InputError(str(err), str(self.path)) from None

    # -- the input ------------------------------------------------------------------------
    def base_motion(self) -> exc.BaseMotion:
        """Base acceleration, velocity and displacement of the study (cached)."""
        if self._motion is None:
            e = self.excitation
            if e.record is not None:
                acc = self.measured_record().acceleration
                own = float(np.sqrt(np.mean(acc**2)))  # about its mean (removed on reading)
                if not own >= EXCITATION_FLOOR:
                    raise InputError(
                        f"[excitation] record: {e.record.name} has no excitation: its rms about "
                        f"its mean is {own:.3g} m/s2, below {EXCITATION_FLOOR:g} m/s2 (a "
                        "constant or empty record; scaling it by rms would scale round-off)",
                        str(self.path),
                    )
                if e.rms is not None:
                    acc = acc * (e.rms / np.sqrt(np.mean(acc**2)))
            else:
                acc = exc.synthesize(e.spectrum, e.duration, e.fs, rms=e.rms, seed=e.seed)
            i0 = int(round(e.transient * e.fs))
            aw = float(np.sqrt(np.mean(apply_weighting(acc, e.fs, self.weighting)[i0:] ** 2)))
            if not aw >= EXCITATION_FLOOR:
                raise InputError(
                    f"[excitation] the base's weighted acceleration a_w = {aw:.3g} m/s2 "
                    f"({self.weighting}, after the transient) is below {EXCITATION_FLOOR:g} "
                    "m/s2: no excitation to isolate (TFE would be a ratio of round-off)",
                    str(self.path),
                )
            motion = exc.integrate(acc, e.fs, highpass_hz=e.highpass_hz, order=e.highpass_order)
            if e.events:  # after the drift removal: the high-pass does not shrink them
                motion = self._with_events(motion)
            self._motion = motion
        return self._motion

    def _with_events(self, motion: exc.BaseMotion) -> exc.BaseMotion:
        """``motion`` with the excitation's events added (each must end within it)."""
        e = self.excitation
        length = motion.t.size / e.fs
        for i, ev in enumerate(e.events):
            if ev.time + ev.duration > length:
                raise InputError(
                    f"[excitation] events[{i}]: the event ends at "
                    f"{ev.time + ev.duration:g} s, after the record's {length:g} s",
                    str(self.path),
                )
        a_e, v_e, x_e = event_motion(e.events, motion.t)
        return replace(
            motion,
            acceleration=motion.acceleration + a_e,
            velocity=motion.velocity + v_e,
            displacement=motion.displacement + x_e,
        )

    def measured_record(self) -> MeasuredRecord:
        """The conditioned measured record (:class:`workbench.record_input.MeasuredRecord`,
        cached), for a design whose excitation is a record.

        Raises
        ------
        InputError
            The design's excitation is a spectrum, or the record cannot be read.
        """
        e = self.excitation
        if e.record is None:
            raise InputError("the design's excitation is a spectrum, not a record", str(self.path))
        if self._record is None:
            src = e.record_source or RecordSource(Path(e.record))  # the short form's defaults
            self._record = read_record(src, e.fs, e.duration, e.transient, str(self.path))
        return self._record

    def input_spectrum(self) -> exc.Spectrum:
        """The excitation's one-sided acceleration PSD, (m/s²)²/Hz: the design's spectrum,
        or a record's Welch estimate (:func:`workbench.record_input.welch_spectrum`, of the
        record as the design uses it: conditioned and scaled to ``rms``)."""
        e = self.excitation
        if e.spectrum is not None:
            return e.spectrum
        return welch_spectrum(self.base_motion().acceleration, e.fs, e.record.name)

    def travel_warning(self, passive: dict[str, Any]) -> str | None:
        """A warning when the passive seat's travel already exceeds the travel limit.

        Parameters
        ----------
        passive
            The passive seat's summary (``travel_max`` m, ``end_stop_contacts``).

        Returns
        -------
        str or None
            The warning, naming the likely cause, or ``None`` within the limit.
        """
        travel, limit = float(passive["travel_max"]), self.suspension.travel_limit
        if not travel > limit:
            return None
        e = self.excitation
        head = (
            f"the passive seat's travel {travel * 1e3:.1f} mm already exceeds the travel limit "
            f"{limit * 1e3:g} mm ({passive.get('end_stop_contacts', 0)} end-stop contacts): "
        )
        if self.body.anchors == "inertial" and e.record is not None:
            peak = float(np.abs(self.base_motion().displacement).max())
            return head + (
                "with anchors = 'inertial' the body's links to immovable parts hang on the "
                f"inertial frame, and the record's drift-filtered base displacement ({peak:.3g} m "
                "peak) pulls the body through them. A vehicle record suits anchors = 'cab' "
                "(the links on the moving cab); the inertial frame suits a shaker's input"
            )
        return head + (
            f"the input (rms {float(np.sqrt(np.mean(self.base_motion().acceleration ** 2))):.3g} "
            "m/s2) is too strong for this suspension, or the suspension too soft "
            "([excitation] rms, [suspension] cs, ds, travel_limit)"
        )

    def with_seed(self, seed: int) -> Design:
        """The same design with another excitation seed (a fresh realisation).

        Parameters
        ----------
        seed : int
            The excitation's seed.

        Returns
        -------
        Design
        """
        return replace(self, excitation=replace(self.excitation, seed=int(seed)), _motion=None)

    # -- running ----------------------------------------------------------------------------
    def simulate(
        self, system: str = "passive", gains: tuple[float, float] = (0.0, 0.0)
    ) -> Simulation:
        """Simulate ``system`` over the study's record.

        Parameters
        ----------
        system : str
            ``"passive"`` or a controlled system of the design.
        gains : tuple of float
            (k1 N/m, k2 N s/m).

        Returns
        -------
        workbench.closed_loop.Simulation
        """
        m = self.base_motion()
        loop = self.closed_loop(system)
        return loop.simulate(
            m.displacement,
            m.velocity,
            m.acceleration,
            transient=self.excitation.transient,
            gains=gains,
        )

    # -- the linear models of the stationary evaluation ---------------------------------
    def shaping_filter(self, order: int = DEFAULT_ORDER) -> ShapingFilter:
        """The shaping filter of the study's excitation.

        Fits the study's spectrum (already at the study's rms) with the study's high-pass;
        for a measured record, the record's Welch PSD (:meth:`input_spectrum`).

        Parameters
        ----------
        order : int
            Poles of G(s).

        Returns
        -------
        workbench.shaping.ShapingFilter

        Raises
        ------
        InputError
            If the fit fails (the message names the spectrum).
        """
        e = self.excitation
        return fit_shaping_filter(self.input_spectrum(), e.highpass_hz, e.highpass_order, order)

    def augmented_plant(
        self, shaping: ShapingFilter, bandwidth_hz: float | None = DEFAULT_BANDWIDTH_HZ
    ) -> AugmentedPlant:
        """The study's plant, weighting and sample rate interconnected with ``shaping``
        (:func:`workbench.stationary.augmented_plant`).

        Parameters
        ----------
        shaping : workbench.shaping.ShapingFilter
            The shaping filter of the excitation (:meth:`shaping_filter`).
        bandwidth_hz : float or None
            f_c of the ideal actuator's force lag, Hz; ``None`` for the passive seat.

        Returns
        -------
        workbench.stationary.AugmentedPlant
        """
        return augmented_plant(
            self.plant(), self.weighting, float(self.excitation.fs), shaping, bandwidth_hz
        )

    def describe(self) -> dict[str, Any]:
        """What the study resolved to, for writing beside results."""
        e = self.excitation
        return {
            "design": self.name,
            "file": str(self.path),
            "axis": self.axis,
            "weighting": self.weighting,
            "anchors": self.body.anchors,
            "body": self.body.preset
            or (str(self.body.preset_file) if self.body.preset_file else "explicit"),
            "occupant_mass_kg": self.body.model.occupant_mass,
            "parameters": self.parameters,
            "travel_limit_m": self.suspension.travel_limit,
            "travel_kind": self.suspension.travel_kind,
            "excitation": {
                "source": str(e.record) if e.record else e.spectrum_source,
                "kind": "record" if e.record else "spectrum",
                "duration_s": self.measured_record().duration if e.record else e.duration,
                "fs_hz": e.fs,
                "seed": None if e.record else e.seed,
                "rms_m_per_s2": e.rms,
                "highpass_hz": e.highpass_hz,
                "highpass_order": e.highpass_order,
                "transient_s": e.transient,
                "events": [ev.describe() for ev in e.events],
            }
            | ({"record": self.measured_record().info} if e.record else {}),
            "loop": (self.loop or LoopSpec(self.timing)).describe(),
            "systems": {n: {"sensors": s.sensor.describe()} for n, s in self.systems.items()},
            "digest": self.digest(),
        }

    def digest(self) -> str:
        """A short hash of the resolved study."""
        text = json.dumps(self.raw, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:12]
