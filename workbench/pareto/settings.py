"""How a front is traced: the ``[pareto]`` settings of a design (paper §5.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench import defaults as D
from workbench.errors import InputError
from workbench.evaluation import MarginRule
from workbench.pareto.flat import FLAT_PENALTY
from workbench.pareto.transcription import TRANSCRIPTIONS

__all__ = ["ParetoSettings", "TRAVEL_TOL", "is_budget"]

TRAVEL_TOL = 2e-3  # an ε-point is settled when its exact travel lies within 0.2 % below ε


def is_budget(value: Any) -> bool:
    """Whether ``value`` is a count of evaluations: an integer >= 0 (not a bool).

    Parameters
    ----------
    value : object
        The value to check.

    Returns
    -------
    bool
        ``True`` for an integer >= 0 that is not a bool.
    """
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 0


@dataclass(frozen=True)
class ParetoSettings:
    """How a front is traced (the design's ``[pareto]`` section).

    Attributes
    ----------
    k1_bounds, k2_bounds
        Bounds of the gains, N/m and N s/m.
    points
        Number of front points including both anchors (default 10).
    starts
        Random starting points per anchor (seeded).
    seed
        Seed of the random starts.
    margin
        Abscissa rule σ_min, 1/s: every mode's equivalent real part ≤ −σ_min, or ``None``
        (off, the default).
    min_damping
        Least damping ratio ζ_min of every mode of the linearised loop (–, default 0.1).
    extra_delay
        The damping rule also holds with this much more dead time, s (default 0.005).
    smoothing
        Width of the smoothed dissipativity switch and saturation inside the NLP.
    ks_rho
        Sharpness of the KS soft maximum of the travel (dimensionless, relative to ε).
    transcription
        ``"single_shooting"`` or ``"multiple_shooting"``.
    segments
        Segments of the multiple-shooting transcription.
    max_iter
        Ipopt iterations per NLP.
    corrections
        Outer ε corrections per point after the exact re-evaluation.
    spread_seeds
        Fresh excitation seeds every point is re-evaluated on (docs/science.md §6).
    polish
        Exact-model evaluations allowed per solve for the compass search that polishes
        the NLP's answer on the exact model (:meth:`ParetoProblem.polish`); ``None``:
        ``POLISH_EVALUATIONS`` where the NLP differentiates a surrogate element, else 0.
    design_bounds
        The seat's own parameters varied beside the gains, ``((name, lo, hi), ...)``
        (:func:`workbench.design_space.parse_design_bounds`; N/m, N s/m).
    controlled
        The front varies the controller's gains (``False``: the passive seat's front,
        whose only decision variables are ``design_bounds``).
    controller_bounds
        ``((name, lo, hi), ...)`` of every parameter of a controller structure other
        than eq. 4.14's (:mod:`workbench.controller_structure`), in its order; empty for
        the default, whose gains' bounds are ``k1_bounds``, ``k2_bounds``.
    flat_penalty
        Weight μ (TFE units) of the rule that prefers the seat's spring where c_s and
        the deflection gain are one direction (:mod:`workbench.pareto.flat`); 0: no rule.
    """

    k1_bounds: tuple[float, float]
    k2_bounds: tuple[float, float]
    points: int = D.POINTS
    starts: int = D.STARTS
    seed: int = D.PARETO_SEED
    margin: float | None = D.MARGIN
    min_damping: float = D.MIN_DAMPING
    extra_delay: float = D.EXTRA_DELAY
    smoothing: float = D.SMOOTHING
    ks_rho: float = D.KS_RHO
    transcription: str = D.TRANSCRIPTION
    segments: int = D.SEGMENTS
    max_iter: int = D.MAX_ITER
    corrections: int = D.CORRECTIONS
    spread_seeds: int = D.SPREAD_SEEDS
    polish: int | None = D.POLISH
    design_bounds: tuple[tuple[str, float, float], ...] = ()
    controlled: bool = True
    controller_bounds: tuple[tuple[str, float, float], ...] = ()
    flat_penalty: float = FLAT_PENALTY

    def __post_init__(self) -> None:
        for name, (lo, hi) in (("k1", self.k1_bounds), ("k2", self.k2_bounds)):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise InputError(f"[pareto] {name}: bounds [{lo}, {hi}] need lower < upper")
        if self.points < 2:
            raise InputError(f"[pareto] points: {self.points}; expected at least 2")
        if self.starts < 1:
            raise InputError(f"[pareto] starts: {self.starts}; expected at least 1")
        if self.transcription not in TRANSCRIPTIONS:
            raise InputError(
                f"[pareto] transcription: {self.transcription!r}; expected one of {TRANSCRIPTIONS}"
            )
        MarginRule(self.min_damping, self.extra_delay, self.margin)  # checks them
        if not self.smoothing > 0:
            raise InputError(f"[pareto] smoothing: {self.smoothing} must be > 0")
        if not (math.isfinite(self.flat_penalty) and self.flat_penalty >= 0):
            raise InputError(f"[pareto] flat_penalty: {self.flat_penalty}; expected >= 0")
        if self.polish is not None and not is_budget(self.polish):
            raise InputError(f"[pareto] polish: {self.polish!r}; expected an integer >= 0")
        if not self.controlled and not self.design_bounds:
            raise InputError(
                "[passive] design_bounds: missing; the passive seat's front varies the "
                "suspension's own parameters, e.g. design_bounds = { ds = [100, 8000] }"
            )
        if self.design_bounds and self.transcription != "single_shooting":
            raise InputError(
                "design_bounds: the seat's parameters are decision variables of the "
                "single-shooting transcription only (transcription = 'single_shooting')"
            )

    @property
    def rule(self) -> MarginRule:
        """The margin rule of the front's points."""
        return MarginRule(self.min_damping, self.extra_delay, self.margin)

    @property
    def bounds(self) -> dict[str, list[float]]:
        """``{name: [lo, hi]}`` of every decision variable: ``k1``, ``k2`` (N/m, N s/m; or
        the ``controller_bounds``) unless passive, then the ``design_bounds`` (``cs``
        N/m, ``ds`` N s/m)."""
        out = {"k1": list(self.k1_bounds), "k2": list(self.k2_bounds)} if self.controlled else {}
        if self.controlled and self.controller_bounds:
            out = {n: [lo, hi] for n, lo, hi in self.controller_bounds}
        return out | {n: [lo, hi] for n, lo, hi in self.design_bounds}
