"""The study schema's frozen specs: what each section of a design file resolves to.

:mod:`workbench.studies.schema` reads and validates the TOML into these values;
:class:`workbench.studies.build.Design` turns them into loops and problems.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from workbench import excitation as exc
from workbench.actuators.base import ControlElement
from workbench.body import BodyModel
from workbench.closed_loop import EndStops
from workbench.controller import VelocitySensor
from workbench.controller_structure import ControllerStructure
from workbench.pareto import ParetoSettings
from workbench.sensors import SensorChain, SensorSpec
from workbench.timing import LoopTiming

__all__ = [
    "SYSTEMS",
    "CONTROLLED",
    "TRAVEL_KINDS",
    "BodySpec",
    "SuspensionSpec",
    "ExcitationSpec",
    "LoopSpec",
    "SystemSpec",
]

SYSTEMS = ("passive", "semi-active", "active", "ideal")
CONTROLLED = ("semi-active", "active", "ideal")
TRAVEL_KINDS = ("max", "peak_to_peak", "rms")


@dataclass(frozen=True)
class BodySpec:
    """The ``[body]`` section: a preset or a body file (optionally scaled), or explicit
    masses and links."""

    model: BodyModel
    anchors: str = "inertial"
    preset: str | None = None
    preset_file: Path | None = None


@dataclass(frozen=True)
class SuspensionSpec:
    """The ``[suspension]`` section (SI units).

    Attributes
    ----------
    cs, ds
        Passive stiffness (N/m) and damping (N s/m), eq. 5.6.
    travel_limit
        Free stroke either side of centre, m.
    end_stops
        Buffers past the travel limit, or ``None``.
    travel_kind
        Which travel the results report as ``travel``: ``max``, ``peak_to_peak``, ``rms``.
    """

    cs: float
    ds: float
    travel_limit: float
    end_stops: EndStops | None
    travel_kind: str = "max"


@dataclass(frozen=True)
class ExcitationSpec:
    """The ``[excitation]`` section: a spectrum to synthesise, or a measured record."""

    fs: float
    transient: float
    highpass_hz: float
    highpass_order: int
    duration: float | None = None
    seed: int = 0
    rms: float | None = None
    spectrum: exc.Spectrum | None = None
    spectrum_source: str = ""
    record: Path | None = None
    record_source: Any = None  # workbench.record_input.RecordSource of a measured record
    events: tuple = ()  # workbench.events.Event: shocks added after drift removal


@dataclass(frozen=True)
class LoopSpec:
    """The ``[loop]`` section: the control path every controlled system runs through.

    Attributes
    ----------
    timing
        The controller's rate and the dead time between measurement and command.
    deflection, accelerometer
        Noise and anti-alias filter of the stroke sensor and of the accelerometer.
    noise_seed
        Seed of the sensors' noise.
    """

    timing: LoopTiming
    deflection: SensorSpec = field(default_factory=SensorSpec)
    accelerometer: SensorSpec = field(default_factory=SensorSpec)
    noise_seed: int = 0

    def sensors(self, velocity: VelocitySensor) -> SensorChain:
        """The sensor chain of a system that measures q̇1 with ``velocity``.

        Parameters
        ----------
        velocity : workbench.controller.VelocitySensor
            How the system measures q̇1 (the accelerometer's noise and filter enter the
            chain only when ``velocity.kind == "accelerometer"``).

        Returns
        -------
        workbench.sensors.SensorChain
        """
        acc = self.accelerometer if velocity.kind == "accelerometer" else SensorSpec()
        return SensorChain(velocity, self.deflection, acc, self.noise_seed)

    def describe(self) -> dict[str, Any]:
        """Plain data (SI units)."""
        return {
            **self.timing.describe(),
            "deflection": self.deflection.describe("m"),
            "accelerometer": self.accelerometer.describe("m/s2"),
            "noise_seed": self.noise_seed,
        }


@dataclass(frozen=True)
class SystemSpec:
    """A controlled system of a design (``[semi-active]``, ``[active]``, ``[ideal]``).

    Attributes
    ----------
    name
        ``"semi-active"``, ``"active"`` or ``"ideal"``.
    element
        The control element every result is evaluated with.
    nlp_element
        A smooth surrogate the NLP differentiates instead (or ``None``: the element).
    sensor
        What the controller measures (the sensor chain, with the design's ``[loop]``
        sensor noise and filters).
    bandwidth_hz
        The element's force bandwidth, Hz (the export's rate check).
    settings
        The Pareto settings of this system (bounds may differ per system).
    substeps
        RK4 steps per sample, or ``None`` (automatic).
    source
        The fitted-parameter file, or ``""``.
    cs, ds
        The passive suspension stiffness (N/m) and damping (N s/m) that stay beside the
        element, when they differ from ``[suspension]`` (e.g. ``ds = 0``: the MR damper
        replaces the passive damper), or ``None``.
    controller
        The signals the controller feeds back and their filters (the system's
        ``controller`` table; default eq. 4.14).
    """

    name: str
    element: ControlElement
    nlp_element: ControlElement | None
    sensor: SensorChain
    bandwidth_hz: float
    settings: ParetoSettings
    substeps: int | None = None
    source: str = ""
    cs: float | None = None
    ds: float | None = None
    controller: ControllerStructure = field(default_factory=ControllerStructure)
