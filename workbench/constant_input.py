"""The constant-input line: what each control element gives with no controller.

A semi-active or active seat is worth what it gains over its own hardware left alone.
For each element the line holds its input fixed over the record and sweeps the level:

- the MR damper at fixed coil currents from 0 to its maximum (``current_max``);
- the muscle pair with both muscles at one fixed pressure, from 0 to the maximum
  (co-contraction without control: the pair is a spring whose stiffness grows with the
  pressure, and it pulls both ways alike, so the seat stays centred).

Every level is evaluated on the system's exact model over the design's record (the same
simulation as every front point, :class:`workbench.evaluation.GainEvaluator`, with the
strategy replaced by the fixed input), and gives its TFE and maximum travel. The ideal
force actuator has no constant-input line (a constant force only offsets the seat).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from workbench.controller_structure import ControllerStructure
from workbench.errors import InputError
from workbench.evaluation import GainEvaluator, record_spread

__all__ = ["ConstantPoint", "constant_input_line", "constant_statistics", "LEVELS"]

#: The structure of a loop at a fixed input: the default (its gains are not used).
NO_CONTROLLER = ControllerStructure()

#: Levels of a line, evenly from the input's minimum to its maximum.
LEVELS = 6


@dataclass(frozen=True)
class ConstantPoint:
    """One fixed input of an element (SI units).

    Attributes
    ----------
    system
        The system whose element it is.
    inputs
        The element's input channels and their fixed values (A, Pa, …).
    tfe, travel, travel_rms
        Exact-model TFE, maximum travel (m) and rms travel (m) on the design's record.
    end_stop_contacts
        Entries into the buffers.
    units
        The input channels' units (``A``, ``Pa``).
    peak_acceleration
        Peak seat acceleration, m/s².
    """

    system: str
    inputs: dict[str, float]
    tfe: float
    travel: float
    travel_rms: float
    end_stop_contacts: int
    units: dict[str, str] = field(default_factory=dict)
    peak_acceleration: float = float("nan")

    def describe(self) -> str:
        """The fixed inputs in words with units: pressures in kPa, others in their own (A)."""
        parts = []
        for name, value in self.inputs.items():
            unit = self.units.get(name, "")
            if unit == "Pa":
                parts.append(f"{name} {value / 1e3:g} kPa")
            else:
                parts.append(f"{name} {value:g} {unit}".rstrip())
        return ", ".join(parts)

    def to_json(self) -> dict[str, Any]:
        """Plain dict."""
        return {
            "system": self.system,
            "inputs": dict(self.inputs),
            "tfe": self.tfe,
            "travel": self.travel,
            "travel_rms": self.travel_rms,
            "end_stop_contacts": self.end_stop_contacts,
            "peak_acceleration": self.peak_acceleration,
        }


def _levels(element: Any, count: int) -> list[np.ndarray]:
    lo, hi = (np.asarray(b, dtype=float) for b in element.input_bounds())
    if element.kind == "actuator" and len(lo) == 1 and element.name == "ideal_force":
        raise InputError("the ideal force actuator has no constant-input line")
    return [lo + (hi - lo) * f for f in np.linspace(0.0, 1.0, count)]


def constant_input_line(design: Any, system: str, count: int = LEVELS) -> list[ConstantPoint]:
    """The element of ``system`` at ``count`` fixed inputs, each on the exact model.

    Parameters
    ----------
    design
        The design (:class:`workbench.studies.Design`).
    system
        ``"semi-active"`` or ``"active"``.
    count
        Levels from the input's minimum to its maximum (at least 2).

    Raises
    ------
    InputError
        The passive seat, the ideal actuator, or fewer than two levels.
    """
    if system == "passive":
        raise InputError("the passive seat has no control element: no constant-input line")
    if count < 2:
        raise InputError(f"constant-input line: {count} levels; expected at least 2")
    loop = design.closed_loop(system)
    el = loop.element
    names = [c.name for c in el.inputs]
    m = design.base_motion()
    motion = (m.displacement, m.velocity, m.acceleration)
    out = []
    for u in _levels(el, count):
        # no controller: the fixed input whatever the structure (its default has k1, k2)
        fixed = loop._copy(strategy=replace(loop.strategy, fixed=u), controller=NO_CONTROLLER)
        # the exact evaluator's simulation: a fixed step that diverges is refined
        sim = GainEvaluator(fixed, motion, design.excitation.transient).simulate(0.0, 0.0)
        s = sim.summary(design.suspension.travel_kind)
        out.append(
            ConstantPoint(
                system,
                dict(zip(names, map(float, u), strict=True)),
                s["tfe"],
                s["travel_max"],
                s["travel_rms"],
                s["end_stop_contacts"],
                {c.name: c.unit for c in el.inputs},
                s["peak_acceleration"],
            )
        )
    return out


def constant_statistics(design: Any, point: ConstantPoint) -> dict[str, float]:
    """A fixed input's TFE mean and 95th percentile and travel p95 (m) over the fresh
    records the fronts' points are re-evaluated on (``{}`` for a measured record).

    Parameters
    ----------
    design
        The design (:class:`workbench.studies.Design`).
    point
        The fixed input, as :func:`constant_input_line` gives it.
    """
    spec = design.system(point.system)
    motions = design.spread_motions(spec.settings.spread_seeds)
    loop = design.closed_loop(point.system)
    u = np.array([point.inputs[c.name] for c in loop.element.inputs])
    fixed = loop._copy(strategy=replace(loop.strategy, fixed=u), controller=NO_CONTROLLER)
    m = design.base_motion()
    ev = GainEvaluator(
        fixed, (m.displacement, m.velocity, m.acceleration), design.excitation.transient
    )
    stats = record_spread(ev, motions)
    return {k: stats[k] for k in ("tfe_mean", "tfe_p95", "travel_p95") if k in stats}
