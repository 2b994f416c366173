"""The exact Pareto front of TFE against travel by ε-constraint NLPs (paper §5.2, Fig. 8).

For a system (semi-active, active, ideal) of a design, the decision variables are the
gains k = (k1, k2) of the primary controller (eqs 5.15–5.16) within the design's
bounds. Each point of the front solves (eqs 5.17–5.18)

    min_k  TFE(k)   subject to   s_t(k) ≤ ε,   ζ_KS(k; τ) ≥ ζ_min,   ζ_KS(k; τ + Δτ) ≥ ζ_min,

with TFE and s_t from a simulation of the whole record (transient excluded) in the
loop's own timing and sensor chain, and ζ_KS a smooth lower bound of the least damping
ratio of the real sampled closed loop linearised at rest, with the declared dead time τ
and with an extra ``extra_delay`` Δτ (:class:`workbench.stability.LoopMargins`); the
abscissa rule α(k) ≤ −σ_min is an option (``margin``). The two
anchors come first (docs/science.md §6): No. 1, the least travel reachable (min s_t), and
No. N, the least TFE with the travel at the design's limit; ε is then spread evenly
between them (default N = 10).

How it is solved, and what is exact
-----------------------------------
- Ipopt through CasADi, exact first derivatives by algorithmic differentiation of the
  simulation (CasADi ``mapaccum``), a limited-memory quasi-Newton Hessian; the gains are
  scaled to [0, 1] over their bounds.
- Transcriptions behind one option (``transcription``): ``"single_shooting"`` (the
  record is one simulation of the gains) and ``"multiple_shooting"`` (the record split
  into segments whose initial states are decision variables, with continuity
  constraints). A test checks that they agree.
- On the way, two smooth surrogates: the per-sample travel constraint |q1 − qs|_i ≤ ε
  is aggregated by a Kreisselmeier–Steinhauser soft maximum (``ks_rho``), and the
  dissipativity switch and saturation of the control element are smoothed with the
  stated ``smoothing`` width (:class:`workbench.controller.ControlStrategy`). Where a
  design names a surrogate element for the NLP (e.g. the smooth algebraic MR model in
  place of Bouc–Wen), the NLP uses it.
- Every solution is then re-evaluated on the exact model (exact element, exact rule,
  true maximum over every sample); that is what is reported. If the exact travel
  exceeds ε, the NLP's ε is lowered by the excess and the point solved again from
  there (an outer correction loop, at most ``corrections`` times); a point that still
  breaks ε is reported ``"infeasible"``.
- Random starting points within the bounds (seeded, ``starts`` of them) for each anchor,
  and warm starts along the sweep (the neighbour's solution plus fresh random starts);
  the best exact result is kept.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from workbench.callbacks import CachedCallback
from workbench.closed_loop import JIT_OPTIONS, ClosedLoop, Simulation
from workbench.design_space import DesignSpace
from workbench.errors import InputError
from workbench.evaluation import (
    ISO_KEYS,
    GainEvaluation,
    GainEvaluator,
    MarginRule,
    confirm_delay_margin,
    record_spread,
)
from workbench.jsonsafe import json_safe

__all__ = [
    "ParetoSettings",
    "FrontPoint",
    "Front",
    "ParetoProblem",
    "TRANSCRIPTIONS",
    "compass_search",
]

log = logging.getLogger("workbench")
TRANSCRIPTIONS = ("single_shooting", "multiple_shooting")
TRAVEL_TOL = 2e-3  # an ε-point is settled when its exact travel lies within 0.2 % below ε
POLISH_EVALUATIONS = 24  # exact evaluations per solve of the polish, with a surrogate element
POLISH_STEP = 1.0 / 32  # first step of the polish in the scaled gains ξ ∈ [0, 1]²
POLISH_MIN_STEP = 1.0 / 512  # the polish stops below this step


def _is_budget(value: Any) -> bool:
    """Whether ``value`` is a count of evaluations: an integer >= 0 (not a bool)."""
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
    """

    k1_bounds: tuple[float, float]
    k2_bounds: tuple[float, float]
    points: int = 10
    starts: int = 3
    seed: int = 0
    margin: float | None = None
    min_damping: float = 0.1
    extra_delay: float = 0.005
    smoothing: float = 0.05
    ks_rho: float = 200.0
    transcription: str = "single_shooting"
    segments: int = 8
    max_iter: int = 40
    corrections: int = 4
    spread_seeds: int = 20
    polish: int | None = None
    design_bounds: tuple[tuple[str, float, float], ...] = ()
    controlled: bool = True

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
        if self.polish is not None and not _is_budget(self.polish):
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
        """``{name: [lo, hi]}`` of every decision variable: ``k1``, ``k2`` (N/m, N s/m)
        unless passive, then the ``design_bounds`` (``cs`` N/m, ``ds`` N s/m)."""
        out = {"k1": list(self.k1_bounds), "k2": list(self.k2_bounds)} if self.controlled else {}
        return out | {n: [lo, hi] for n, lo, hi in self.design_bounds}


@dataclass(frozen=True)
class FrontPoint:
    """One point of the front (lengths in m, gains N/m and N s/m, forces N).

    Attributes
    ----------
    point
        Point number, from 1 (No. 1: least travel) to N (least TFE at the travel limit).
    k1, k2
        Optimal gains.
    tfe, travel, travel_rms
        Exact-model TFE, maximum travel and rms travel on the design's record.
    status
        ``"optimal"``, ``"infeasible"`` (no start met ε on the exact model) or
        ``"failed"`` (no ε range: an anchor failed).
    epsilon
        The travel bound ε of the point, m.
    abscissa
        Equivalent abscissa of the sampled loop linearised at rest, 1/s.
    end_stop_contacts
        Entries into the buffers.
    force_peak, force_rms, input_peak, input_rms, input_unit
        Actuator effort (see :class:`workbench.evaluation.GainEvaluation`).
    tfe_spread, travel_spread
        [min, max] of TFE and maximum travel over fresh realisations of the excitation
        (other seeds, docs/science.md §6); empty when the input is a measured record.
    tfe_mean, tfe_p95, travel_mean, travel_p95
        Mean and 95th percentile (linear interpolation between order statistics) of TFE
        and of the maximum travel (m) over those realisations; NaN without them.
    contacts_mean
        End-stop contacts per realisation, mean.
    travel_p95_over_limit
        The 95th-percentile travel exceeds the travel limit (``None``: no statistics).
    dominated
        Another point of the front has lower or equal TFE and travel.
    damping_min
        Least damping ratio of the linearised loop's modes at the declared delay (–).
    delay_margin
        Largest extra delay keeping the linearised loop stable, s.
    gain_margin
        Largest factor on the command's feedback keeping it stable (–).
    delay_checked
        Simulated with the declared delay plus the rule's ``extra_delay``, the point is
        not unstable (``None``: not checked).
    delay_margin_confirmed
        The delay margin agrees with simulations of the loop
        (:func:`workbench.evaluation.confirm_delay_margin`), or ``None`` (a margin at the
        search's limit: nothing to cross).
    crest_factor, vdv_ratio, mtvv_ratio, mtvv_aw, vdv_aw, rms_unweighted, peak_acceleration
        The ISO 2631-1 picture beside TFE (see :class:`workbench.evaluation.GainEvaluation`).
    demand_within_range
        Fraction of the record whose demanded force the element can deliver at its stroke
        (:func:`workbench.evaluation.demand_within_range`; NaN without a force range).
    nlp_iterations, seconds
        Ipopt iterations over all starts and corrections, and wall time.
    parameters
        Every decision variable at the point, ``{name: value}``: the gains as ``k1``,
        ``k2`` (N/m, N s/m) and the seat's varied parameters (``cs`` N/m, ``ds`` N s/m).
    """

    point: int
    k1: float
    k2: float
    tfe: float
    travel: float
    travel_rms: float
    status: str
    epsilon: float
    abscissa: float = math.nan
    end_stop_contacts: int = 0
    force_peak: float = math.nan
    force_rms: float = math.nan
    input_peak: float = math.nan
    input_rms: float = math.nan
    input_unit: str = ""
    tfe_spread: tuple[float, ...] = ()
    travel_spread: tuple[float, ...] = ()
    dominated: bool = False
    nlp_iterations: int = 0
    seconds: float = 0.0
    damping_min: float = math.nan
    delay_margin: float = math.nan
    gain_margin: float = math.nan
    delay_checked: bool | None = None
    delay_margin_confirmed: bool | None = None
    crest_factor: float = math.nan
    vdv_ratio: float = math.nan
    mtvv_ratio: float = math.nan
    mtvv_aw: float = math.nan
    vdv_aw: float = math.nan
    rms_unweighted: float = math.nan
    peak_acceleration: float = math.nan
    tfe_mean: float = math.nan
    tfe_p95: float = math.nan
    travel_mean: float = math.nan
    travel_p95: float = math.nan
    contacts_mean: float = math.nan
    travel_p95_over_limit: bool | None = None
    parameters: dict[str, float] = field(default_factory=dict)
    demand_within_range: float = math.nan

    def to_json(self) -> dict[str, Any]:
        """Plain dict with NaN as ``None`` (:func:`workbench.jsonsafe.json_safe`)."""
        return json_safe(asdict(self))


@dataclass(frozen=True)
class Front:
    """A traced front and how it was traced."""

    design: str
    system: str
    settings: ParetoSettings
    points: tuple[FrontPoint, ...]
    travel_kind: str
    travel_limit: float
    passive: dict[str, float] = field(default_factory=dict)
    evaluations: int = 0
    seconds: float = 0.0
    spread_records: int = 0
    spread_note: str = ""

    def to_json(self) -> dict[str, Any]:
        """The front as the CLI prints it with ``--json``."""
        s = self.settings
        return {
            "design": self.design,
            "system": self.system,
            "bounds": s.bounds,
            "travel_kind": self.travel_kind,
            "travel_limit": self.travel_limit,
            "margin": s.margin,
            "min_damping": s.min_damping,
            "extra_delay": s.extra_delay,
            "transcription": s.transcription,
            "smoothing": s.smoothing,
            "starts": s.starts,
            "seed": s.seed,
            "passive": self.passive,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
            "spread_records": self.spread_records,
            "spread_note": self.spread_note,
            "points": [p.to_json() for p in self.points],
        }

    def to_frame(self) -> pd.DataFrame:
        """One row per point (the ``parameters`` as columns of their names)."""
        rows = []
        for p in self.points:
            row = p.to_json()
            params = row.pop("parameters") or {}
            rows.append(row | {n: v for n, v in params.items() if n not in row})
        return pd.DataFrame(rows)

    @classmethod
    def from_json(cls, data: dict[str, Any], source: str = "") -> Front:
        """A front back from :meth:`to_json` (e.g. ``results/<design>/pareto_<system>.json``)."""
        try:
            bounds = data["bounds"]
            controlled = "k1" in bounds
            settings = ParetoSettings(
                k1_bounds=tuple(bounds["k1"]) if controlled else (0.0, 1.0),
                k2_bounds=tuple(bounds["k2"]) if controlled else (0.0, 1.0),
                design_bounds=tuple(
                    (n, float(v[0]), float(v[1]))
                    for n, v in bounds.items()
                    if n not in ("k1", "k2")
                ),
                controlled=controlled,
                points=max(2, len(data["points"])),  # an --epsilon run may hold one
                starts=int(data.get("starts", 1)),
                seed=int(data.get("seed", 0)),
                margin=None if data.get("margin") is None else float(data["margin"]),
                min_damping=float(data.get("min_damping", 0.0)),
                extra_delay=float(data.get("extra_delay", 0.0)),
                smoothing=float(data.get("smoothing", 0.05)),
                transcription=data.get("transcription", "single_shooting"),
            )
            names = {f.name for f in FrontPoint.__dataclass_fields__.values()}
            points = []
            for row in data["points"]:
                kw = {k: v for k, v in row.items() if k in names}
                for k, v in kw.items():
                    if v is None and k != "parameters":
                        kw[k] = math.nan
                    elif isinstance(v, list):
                        kw[k] = tuple(v)
                points.append(FrontPoint(**kw))
            return cls(
                design=data.get("design", ""),
                system=data["system"],
                settings=settings,
                points=tuple(points),
                travel_kind=data.get("travel_kind", "max"),
                travel_limit=float(data.get("travel_limit", math.nan)),
                passive=data.get("passive") or {},
                evaluations=int(data.get("evaluations", 0)),
                seconds=float(data.get("seconds", 0.0)),
                spread_records=int(data.get("spread_records", 0)),
                spread_note=str(data.get("spread_note", "")),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise InputError(f"not a stored front ({err})", source) from None


def compass_search(
    start: Any,
    x0: np.ndarray,
    gains: Callable[[np.ndarray], np.ndarray],
    evaluate: Callable[[float, float], Any],
    value: Callable[[Any], float],
    eps: float,
    budget: int,
    least_travel: bool = False,
) -> Any:
    """Compass search in the scaled variables ξ ∈ [0, 1]^n from an evaluated answer.

    Tries steps of ``POLISH_STEP`` along ±ξ_i (the last successful direction first),
    keeps the first step whose answer has status ``"ok"``, travel ≤ ε and a lower
    ``value`` (travel for ``least_travel``) than the best so far, and halves the step
    when none does, down to ``POLISH_MIN_STEP`` or ``budget`` evaluations.
    Derivative-free on purpose: it runs on the exact model, which is what is not smooth
    (:meth:`ParetoProblem.polish`, :meth:`workbench.robust.RobustProblem.polish`).

    Parameters
    ----------
    start
        The answer at ``x0`` (already evaluated): any object with ``status`` and
        ``travel`` (m), such as a :class:`~workbench.evaluation.GainEvaluation`.
    x0
        Its scaled variables (clipped to [0, 1]^n: values on a bound may round to just outside,
        and the step back onto the bound would spend an evaluation on the same gains).
    gains
        ξ -> the decision variables (e.g. k1 in N/m, k2 in N s/m).
    evaluate
        (*variables) -> answer: one exact evaluation, counted against ``budget``.
    value
        answer -> the value to lower (e.g. TFE).
    eps
        Travel bound ε, m (not used for ``least_travel``).
    budget
        Evaluations allowed (0: ``start`` is returned as it is).
    least_travel
        Lower the travel instead of ``value`` (anchor No. 1).

    Returns
    -------
    object
        The best answer found (``start`` when nothing beats it).
    """
    key = (lambda a: a.travel) if least_travel else value
    best, x = start, np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
    eye = np.eye(x.size)
    dirs = [sgn * eye[i] for i in range(x.size) for sgn in (1.0, -1.0)]
    h, used = POLISH_STEP, 0
    while used < budget and h >= POLISH_MIN_STEP:
        moved = False
        for j, d in enumerate(dirs):
            xn = np.clip(x + h * d, 0.0, 1.0)
            if np.array_equal(xn, x) or used >= budget:
                continue
            ans = evaluate(*(float(v) for v in gains(xn)))
            used += 1
            feasible = ans.status == "ok" and (least_travel or ans.travel <= eps)
            if feasible and key(ans) < key(best):
                best, x, moved = ans, xn, True
                dirs.insert(0, dirs.pop(j))
                break
        if not moved:
            h /= 2
    return best


class ParetoProblem:
    """The ε-constraint problems of one system of a design.

    Parameters
    ----------
    nlp_loop
        Closed loop the NLP differentiates (smoothed strategy, surrogate element).
    exact_loop
        Closed loop every answer is re-evaluated on (exact strategy and element).
    motion
        ``(qs, qs_dot, base_acc)`` of the record, m, m/s, m/s².
    transient
        Initial time excluded from every metric, s.
    settings
        How to trace the front.
    travel_limit
        The design's travel limit, m (anchor No. N).
    progress
        Callable for progress lines (stderr in the CLI).
    design, travel_kind
        Labels for the results.
    spread_motions
        Fresh realisations of the excitation (other seeds), each ``(qs, qs_dot, acc)``,
        that every point is re-evaluated on.
    margin_loop
        The loop the stability margin is read from (default: ``exact_loop``); see
        :class:`workbench.evaluation.GainEvaluator`.
    polish
        Exact evaluations per solve for :meth:`polish` (default ``settings.polish``,
        or 0 when that is ``None``).
    plant_parameters
        With ``settings.design_bounds``: the plant's parameter vector at the design's
        values (:func:`workbench.plant.parameter_vector`), and the loops are built with a
        parametric plant (:meth:`workbench.closed_loop.ClosedLoop.with_parametric`); the
        varied entries (``cs``, ``ds``) then follow the decision variables.
    parameter_names
        The names of ``plant_parameters`` (:func:`workbench.plant.parameter_symbols`).
    """

    def __init__(
        self,
        nlp_loop: ClosedLoop,
        exact_loop: ClosedLoop,
        motion: tuple[np.ndarray, np.ndarray, np.ndarray],
        transient: float,
        settings: ParetoSettings,
        travel_limit: float,
        progress: Callable[[str], None] | None = None,
        design: str = "",
        travel_kind: str = "max",
        spread_motions: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None,
        margin_loop: ClosedLoop | None = None,
        polish: int | None = None,
        plant_parameters: np.ndarray | None = None,
        parameter_names: tuple[str, ...] = (),
    ) -> None:
        self.nlp_loop = nlp_loop
        budget = polish if polish is not None else (settings.polish or 0)
        if not _is_budget(budget):
            raise InputError(f"polish: {budget!r}; expected an integer >= 0 (exact evaluations)")
        self.polish_evaluations = int(budget)
        self.exact_loop = exact_loop
        self.qs, self.qs_dot, self.base_acc = (np.asarray(a, dtype=float) for a in motion)
        self.n = self.qs.size
        self.transient = transient
        self.i0 = int(round(transient * nlp_loop.fs))
        self.settings = settings
        self.travel_limit = travel_limit
        self.progress = progress or log.info
        self.design = design
        self.travel_kind = travel_kind
        self.spread_motions = list(spread_motions or [])
        if travel_kind != "max":
            raise InputError(
                f"the Pareto front constrains the maximum travel; travel_kind {travel_kind!r} "
                "is reported but cannot be the constraint"
            )
        self.W = nlp_loop.drive(self.qs, self.qs_dot)
        wb = _weighted(exact_loop, self.base_acc)
        self.aw_base = float(np.sqrt(np.mean(wb[self.i0 :] ** 2)))
        self.plant = exact_loop.plant
        self.margin_loop = margin_loop
        lo = np.array([settings.k1_bounds[0], settings.k2_bounds[0]])
        hi = np.array([settings.k1_bounds[1], settings.k2_bounds[1]])
        # Gains over decades: k = c sinh(a + (b − a) ξ), ξ ∈ [0, 1], with c the passive
        # suspension's own stiffness and damping (c_s, d_s), so that gains of the size of
        # the suspension get as much of ξ as stiff ones; a, b the bounds' images.
        m1 = 1.0 / self.plant.Ba[1, 0]
        cs, ds = self.plant.Bs[1, 0] * m1, self.plant.Bs[1, 1] * m1
        self.gain_scale = np.array([cs if cs > 0 else 1e4, ds if ds > 0 else 1e3])
        self.a = np.arcsinh(lo / self.gain_scale)
        self.b = np.arcsinh(hi / self.gain_scale)
        #: The decision variables (:class:`workbench.design_space.DesignSpace`).
        self.space = DesignSpace.build(
            (settings.k1_bounds, settings.k2_bounds) if settings.controlled else None,
            settings.design_bounds,
            (float(self.gain_scale[0]), float(self.gain_scale[1])),
        )
        self.design_index: tuple[int, ...] = ()
        self.p0 = None
        if self.space.design_names:
            if plant_parameters is None or nlp_loop.parametric is None:
                raise InputError(
                    "design_bounds: the front needs the loops with a parametric plant and the "
                    "plant's parameters (Design.pareto_problem builds them)"
                )
            names = list(parameter_names)
            self.p0 = np.asarray(plant_parameters, dtype=float).ravel()
            self.design_index = tuple(names.index(n) for n in self.space.design_names)
        self._evaluators: dict[tuple[float, ...], GainEvaluator] = {}
        self._delayed_at: dict[tuple[float, ...], GainEvaluator] = {}
        self.evaluator = GainEvaluator(
            exact_loop if self.p0 is None else exact_loop.at_parameters(self.p0),
            motion,
            transient,
            settings.rule,
            travel_kind,
            margin_loop=(
                margin_loop
                if self.p0 is None or margin_loop is None
                else margin_loop.at_parameters(self.p0)
            ),
        )
        #: The margin rule as constraints g(θ) <= 0 (:class:`workbench.stability.
        #: LoopMargins`; with the seat's parameters varied, :class:`workbench.stability.
        #: DesignLoopMargins`; none for the passive seat, which has no feedback).
        self.margins = self._margin_constraints()
        self.evaluations = 0
        self._gap = 0.0  # last KS over-estimate of the maximum travel, m
        self.last_gap: float | None = None  # the gap at the last answer of _point, m
        self._solvers: dict[str, ca.Function] = {}
        self._delayed: GainEvaluator | None = None
        self._build()

    def _margin_constraints(self):
        """The margin rule as the NLP's constraint function of the decision variables."""
        from workbench.stability import DesignLoopMargins

        if not self.space.controlled:
            return None
        if self.p0 is None:
            return self.evaluator.constraints
        ml = self.margin_loop or self.exact_loop
        rule = self.settings.rule
        return DesignLoopMargins(
            ml,
            self.p0,
            self.design_index,
            [ml.timing.delay, ml.timing.delay + rule.extra_delay],
            rule.min_damping,
            rule.margin,
        )

    @property
    def n_margins(self) -> int:
        """Rows of the margin constraints (0 for the passive seat's front)."""
        return 0 if self.margins is None else self.margins.count

    # -- the NLP --------------------------------------------------------------------------
    def gains(self, xi: np.ndarray) -> np.ndarray:
        """The decision variables from the scaled ξ ∈ [0, 1]^n: the gains (N/m, N s/m),
        then the seat's varied parameters (N/m, N s/m) (:attr:`space`)."""
        return self.space.values(xi)

    def scaled(self, k: np.ndarray) -> np.ndarray:
        """Scaled variables ξ of decision variables ``k`` (e.g. gains)."""
        return self.space.scaled(k)

    def gains_expr(self, xi: ca.MX) -> ca.MX:
        """The decision variables as a CasADi expression of the scaled variables ξ."""
        return self.space.expr(xi)[0]

    def theta_of(self, ev: GainEvaluation) -> np.ndarray:
        """The decision vector of an exact evaluation (gains, then its ``design``)."""
        gains = [ev.k1, ev.k2] if self.space.controlled else []
        return np.array(gains + [ev.design[n] for n in self.space.design_names], dtype=float)

    def plant_vector(self, theta: np.ndarray) -> np.ndarray | None:
        """The plant's parameters at decision vector θ (``None``: the plant is fixed)."""
        if self.p0 is None:
            return None
        p = self.p0.copy()
        p[list(self.design_index)] = list(self.space.design(theta).values())
        return p

    def evaluator_at(self, theta: np.ndarray) -> GainEvaluator:
        """The exact model at the seat's parameters of θ (cached by them)."""
        if self.p0 is None:
            return self.evaluator
        key = tuple(self.space.design(theta).values())
        if key not in self._evaluators:
            if len(self._evaluators) > 256:
                self._evaluators.clear()
            p = self.plant_vector(theta)
            ml = self.margin_loop
            self._evaluators[key] = GainEvaluator(
                self.exact_loop.at_parameters(p),
                (self.qs, self.qs_dot, self.base_acc),
                self.transient,
                self.settings.rule,
                self.travel_kind,
                margin_loop=None if ml is None else ml.at_parameters(p),
            )
        return self._evaluators[key]

    _mx_gains = gains_expr

    @property
    def shooting(self) -> CachedCallback | None:
        """[TFE, KS travel (m)](ξ) with its Jacobian, as the NLP calls it (single shooting).

        ``None`` for the multiple-shooting transcription.
        """
        return self._shooting

    def metrics(self, xi: np.ndarray) -> tuple[float, float]:
        """The NLP's TFE and KS travel (m) at ξ (single shooting; cached by ξ).

        Raises
        ------
        InputError
            For the multiple-shooting transcription (no single simulation of ξ).
        """
        if self._shooting is None:
            raise InputError("ParetoProblem.metrics needs the single-shooting transcription")
        tfe, ks = self._shooting.output(np.asarray(xi, dtype=float))
        return float(tfe), float(ks)

    def _metrics_expr(self, out: ca.MX) -> tuple[ca.MX, ca.MX]:
        """TFE and the KS travel (relative to ε-scale L) from the simulator output."""
        aw = out[4, self.i0 :]
        d = out[1, self.i0 :]
        tfe = ca.sqrt(ca.sum2(aw**2) / (self.n - self.i0)) / self.aw_base
        rho, L = self.settings.ks_rho, self.travel_limit
        # Kreisselmeier–Steinhauser soft maximum of |d| over the samples, in metres,
        # shifted by its maximum for numerical safety (an upper bound of max |d|).
        z = ca.horzcat(d, -d) / L
        zmax = ca.mmax(z)
        ks = L * (zmax + ca.log(ca.sum2(ca.exp(rho * (z - zmax)))) / rho)
        return tfe, ks

    def _build(self) -> None:
        s = self.settings
        nv = self.space.size
        xi = ca.MX.sym("xi", nv)
        eps = ca.MX.sym("eps")
        mode = ca.MX.sym("mode")  # 1: minimise travel (anchor No. 1); 0: TFE s.t. travel <= eps
        k = self._mx_gains(xi)
        x0 = self.nlp_loop.initial_state()
        self._shooting: CachedCallback | None = None
        if s.transcription == "single_shooting":
            self._shooting = CachedCallback(self.shooting_function(), nv, 2, "shooting")
            tfe_ks = self._shooting(xi)
            tfe, ks = tfe_ks[0], tfe_ks[1]
            w = xi
            lbw, ubw = [0.0] * nv, [1.0] * nv
            g_extra, lbg_extra, ubg_extra = [], [], []
            self._ms = None
        else:
            out, w, lbw, ubw, g_extra = self._multiple_shooting(xi, k, x0)
            lbg_extra = [0.0] * g_extra.numel()
            ubg_extra = [0.0] * g_extra.numel()
            g_extra = [g_extra]
            tfe, ks = self._metrics_expr(out)
        g_margin = [] if self.margins is None else [self.margins(k)]
        # Objective: TFE, or the travel (relative) for anchor No. 1.
        f = (1 - mode) * tfe + mode * ks / self.travel_limit
        g = ca.vertcat(*g_extra, (ks - eps) / self.travel_limit * (1 - mode), *g_margin)
        p = ca.vertcat(eps, mode)
        nlp = {"x": w, "f": f, "g": g, "p": p}
        opts = {
            "ipopt.hessian_approximation": "limited-memory",
            "ipopt.max_iter": s.max_iter,
            "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4,
            "ipopt.acceptable_iter": 5,
            "ipopt.acceptable_constr_viol_tol": 1e-4,  # below the margins' back-off
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "show_eval_warnings": False,  # NaN from diverging trial gains: Ipopt backtracks
        }
        self.solver = ca.nlpsol("pareto", "ipopt", nlp, opts)
        self.lbw, self.ubw = lbw, ubw
        nm = self.n_margins
        self.lbg = [*lbg_extra, -np.inf] + [-np.inf] * nm
        self.ubg = [*ubg_extra, 0.0] + [0.0] * nm

    def shooting_function(self, loop: ClosedLoop | None = None) -> ca.Function:
        """ξ -> ([TFE, KS], their Jacobian): one simulation with forward sensitivities.

        The reduction of the per-sample rows to TFE and the KS travel and their
        derivatives happens inside the same (compiled) function.

        Parameters
        ----------
        loop
            The closed loop to simulate (default: the NLP's loop). A loop with a
            parametric plant (:class:`workbench.closed_loop.ClosedLoop` ``parametric``)
            gives ``(ξ, p) -> ([TFE, KS], J)`` with the plant parameters p an input,
            e.g. to ``map`` it over occupant scenarios; the record, the transient and
            the TFE's reference (the weighted base motion) are this problem's.

        Returns
        -------
        casadi.Function
            Outputs [TFE, KS travel (m)] and their 2 × n Jacobian by ξ (n decision
            variables).
        """
        if loop is not None and self.p0 is not None:
            raise InputError(
                "shooting_function(loop): a front that varies the seat's own parameters "
                "simulates its own parametric loop only"
            )
        design = loop is None and self.p0 is not None  # the seat's parameters are varied
        loop = loop or self.nlp_loop
        parametric = loop.parametric is not None and not design
        space = self.space
        nv = space.size
        sens = loop.sensitivity_simulator(
            self.n,
            parametric=parametric or design,
            wrt=self.design_index,
            gains=space.controlled,
        )
        xi = ca.MX.sym("xi", nv)
        theta, dtheta = space.expr(xi)
        k = theta[:2] if space.controlled else ca.DM.zeros(2)
        x0 = np.concatenate([loop.initial_state(), np.zeros(nv * loop.n_state)])
        p = [ca.MX.sym("p", loop.n_parameters)] if parametric else []
        args = list(p)
        if design:  # p0 with the varied entries following θ
            pv = ca.MX(ca.DM(self.p0))
            m = 2 if space.controlled else 0
            for j, i in enumerate(self.design_index):
                pv[i] = theta[m + j]
            args = [pv]
        rows = sens(ca.DM(x0), ca.DM(self.W), k, *args)[:, self.i0 :]
        d, aw = rows[0, :], rows[1, :]
        dd = ca.vertcat(*[rows[2 + 2 * j, :] for j in range(nv)])  # ∂d/∂θ_j
        daw = ca.vertcat(*[rows[3 + 2 * j, :] for j in range(nv)])
        m = self.n - self.i0
        tfe = ca.sqrt(ca.sum2(aw**2) / m) / self.aw_base
        dtfe = (daw @ aw.T) / (m * self.aw_base**2 * tfe)  # d TFE / dθ, nv x 1
        rho, L = self.settings.ks_rho, self.travel_limit
        z = ca.horzcat(d, -d) / L
        zmax = ca.mmax(z)
        e = ca.exp(rho * (z - zmax))
        ks = L * (zmax + ca.log(ca.sum2(e)) / rho)
        wts = e / ca.sum2(e)  # soft-max weights: d KS / dz = weights
        dks = ca.horzcat(dd, -dd) @ wts.T
        J = ca.vertcat(dtfe.T, dks.T) @ ca.diag(dtheta)  # chain rule to ξ
        opts = JIT_OPTIONS if loop.compiled else {}
        return ca.Function("shooting_metrics", [xi, *p], [ca.vertcat(tfe, ks), J], opts)

    def _multiple_shooting(self, xi, k, x0):
        s = self.settings
        m = max(1, s.segments)
        bounds = np.linspace(0, self.n, m + 1).round().astype(int)
        nst = self.nlp_loop.n_state
        # State scales from a run at gains of the size of the suspension itself
        # (k = −(c_s, d_s)): every state, the element's force included, is excited.
        centre = -self.gain_scale
        sim_full = self.nlp_loop.simulator(self.n)
        ref = _state_trajectory(self.nlp_loop, self.W, centre, bounds)
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-6)
        S = [ca.MX.sym(f"S{j}", nst) for j in range(1, m)]
        starts = [ca.DM(x0)] + [ca.DM(scale) * Sj for Sj in S]
        outs, gaps = [], []
        for j in range(m):
            a, b = bounds[j], bounds[j + 1]
            seg = self.nlp_loop.simulator(b - a)
            xs, oj = seg(starts[j], ca.DM(self.W[:, a : b + 1]), k)
            xe = xs[:, -1]  # the state at the end of the segment
            outs.append(oj)
            if j < m - 1:
                gaps.append((xe - ca.DM(scale) * S[j]) / ca.DM(scale))
        del sim_full
        out = ca.horzcat(*outs)
        w = ca.vertcat(xi, *S)
        self._ms = (bounds, scale)
        lbw = [0.0, 0.0] + [-np.inf] * (nst * (m - 1))
        ubw = [1.0, 1.0] + [np.inf] * (nst * (m - 1))
        return out, w, lbw, ubw, ca.vertcat(*gaps)

    def _initial_w(self, xi0: np.ndarray) -> np.ndarray:
        if self._ms is None:
            return np.asarray(xi0, dtype=float)
        bounds, scale = self._ms
        ref = _state_trajectory(self.nlp_loop, self.W, self.gains(xi0), bounds)
        return np.concatenate([xi0, (ref[1:-1] / scale).ravel()])

    def solve(
        self, eps: float, xi0: np.ndarray, least_travel: bool = False
    ) -> tuple[np.ndarray, int, str, float]:
        """One NLP from ``xi0``.

        Returns the scaled decision variables ξ, the Ipopt iterations, its status, and the NLP's KS
        travel at the solution (m).
        """
        w0 = self._initial_w(xi0)
        res = self.solver(
            x0=w0,
            lbx=self.lbw,
            ubx=self.ubw,
            lbg=self.lbg,
            ubg=self.ubg,
            p=[eps, 1.0 if least_travel else 0.0],
        )
        st = self.solver.stats()
        self.evaluations += int(st.get("iter_count", 0)) + 1
        xi = np.clip(np.asarray(res["x"]).ravel()[: self.space.size], 0.0, 1.0)
        g = np.asarray(res["g"]).ravel()
        ks = (
            float(res["f"]) * self.travel_limit
            if least_travel
            else float(g[-1 - self.n_margins]) * self.travel_limit + eps
        )
        return xi, int(st.get("iter_count", 0)), str(st.get("return_status", "")), ks

    # -- the exact model ------------------------------------------------------------------
    def evaluate(self, k1: float, k2: float) -> GainEvaluation:
        """Evaluate gains on the exact model (full record, every sample).

        For a front that varies the seat's own parameters, :meth:`evaluate_theta`.
        """
        if self.space.names != ("k1", "k2"):
            raise InputError(
                f"this front varies {list(self.space.names)}: evaluate it with evaluate_theta"
            )
        self.evaluations += 1
        return self.evaluator(k1, k2)

    def evaluate_theta(self, theta: np.ndarray) -> GainEvaluation:
        """Evaluate a decision vector (:attr:`space` order) on the exact model; the
        evaluation's ``design`` holds the seat's parameters it was evaluated with."""
        from dataclasses import replace

        theta = np.asarray(theta, dtype=float).ravel()
        self.evaluations += 1
        k1, k2 = self.space.gains(theta)
        ev = self.evaluator_at(theta)(k1, k2)
        design = self.space.design(theta)
        return replace(ev, design=design) if design else ev

    def simulate(self, k1: float, k2: float) -> Simulation:
        """The exact model's simulation at gains (k1, k2)."""
        return self.evaluator.simulate(k1, k2)

    def simulate_theta(self, theta: np.ndarray) -> Simulation:
        """The exact model's simulation at decision vector θ."""
        return self.evaluator_at(theta).simulate(*self.space.gains(theta))

    # -- the front ------------------------------------------------------------------------
    def solve_point(
        self, eps: float, starts: list[np.ndarray], least_travel: bool = False
    ) -> tuple[tuple[GainEvaluation, int] | None, int]:
        """One point of the front: the best exact answer over ``starts`` (see ``_point``).

        Parameters
        ----------
        eps
            The travel bound ε, m.
        starts
            Scaled starting gains ξ.
        least_travel
            Solve anchor No. 1 (least travel) instead.

        Returns
        -------
        answer, iterations
            ``(evaluation, iterations)`` of the best answer, or ``None`` when no start
            met ε; and the Ipopt iterations over all starts.
        """
        return self._point(eps, starts, least_travel)

    def _point(
        self,
        eps: float,
        starts: list[np.ndarray],
        least_travel: bool = False,
        gaps: list[float | None] | None = None,
    ):
        """Best exact answer over the starts, with the outer ε correction.

        The KS soft maximum over-estimates the true maximum travel by a gap that hardly
        changes between neighbouring solutions; the NLP's ε is set to ε + gap, and
        corrected with the gap at the new solution until the exact travel lands within
        ``TRAVEL_TOL`` below ε (or the travel constraint is inactive), or until Ipopt
        reports the NLP infeasible with the exact travel above the target (the
        corrected ε would be out of its reach too). Answers whose
        exact travel exceeds ε are never kept. A warm start brings its own point's gap
        (``gaps``, parallel to ``starts``): with a surrogate element the gap also holds
        the surrogate's travel error, which differs between branches of the front (on
        the AT2x semi-active seat −0.3 mm on the soft branch, k1 > 0, against about 0 on
        the stiff one); other starts begin from the last gap seen. The gap at the NLP's
        answer the best answer came from (before :meth:`polish` moves it; ``None`` for
        ``least_travel`` or no answer) is left in ``last_gap``.
        """
        best: GainEvaluation | None = None
        best_gap: float | None = None
        iters = 0
        L = self.travel_limit
        target = eps * (1 - TRAVEL_TOL / 2)  # aim inside the accepted band below ε
        for j, xi0 in enumerate(starts):
            own = None if gaps is None or j >= len(gaps) else gaps[j]
            eps_nlp = target + (self._gap if own is None else own)
            ev, gap = None, None
            for _ in range(self.settings.corrections + 1):
                xi, it, status, ks = self.solve(eps_nlp, xi0, least_travel)
                iters += it
                ev = self.evaluate_theta(self.gains(xi))
                if ev.status == "unstable" or least_travel:
                    break
                gap = ks - ev.travel
                active = ks >= eps_nlp - 1e-4 * L
                if ev.travel <= eps and (not active or ev.travel >= eps * (1 - TRAVEL_TOL)):
                    break
                if status == "Infeasible_Problem_Detected" and ev.travel > target:
                    # The NLP reached no KS travel below its ε (ks is about the least it
                    # can reach), and the exact travel there is above the target, so
                    # the corrected ε (target + gap < ks) is out of its reach too: a
                    # surrogate whose least travel lies above the exact model's (AT2x
                    # semi-active No. 1: 3.12 against 2.82 mm) would repeat the same
                    # infeasible solve at every correction.
                    break
                # The gap holds the KS over-estimate and, with a surrogate element, the
                # surrogate's error against the exact model: it may be negative.
                eps_nlp = target + gap
                xi0 = xi
            if ev is None or ev.status != "ok":
                continue
            if least_travel:
                key, best_key = ev.travel, (best.travel if best else math.inf)
            else:
                if ev.travel > eps:
                    continue
                if gap is not None:
                    self._gap = gap
                key, best_key = ev.tfe, (best.tfe if best else math.inf)
            if key < best_key:
                best, best_gap = ev, gap
        if best is not None:
            best = self.polish(best, eps, least_travel)
        self.last_gap = best_gap
        return (None if best is None else (best, iters)), iters

    def reset(self) -> None:
        """Forget the KS gap of earlier solves (a trace starts from here)."""
        self._gap, self.last_gap = 0.0, None

    def polish(self, start: GainEvaluation, eps: float, least_travel: bool = False):
        """Polish an answer on the exact model by a compass search in the scaled gains.

        Where the NLP differentiates a surrogate element (the memoryless MR model beside
        Bouc–Wen), its optimum, re-evaluated on the exact model, need not be the exact
        model's optimum. From that answer a :func:`compass_search` tries steps of
        ``POLISH_STEP`` along ±ξ1, ±ξ2 (the last successful direction first), keeps a step
        that lowers TFE (travel for ``least_travel``) while the gains keep status ``"ok"``
        and the exact travel stays ≤ ε, and halves the step when none does, down to
        ``POLISH_MIN_STEP`` or ``polish_evaluations`` exact evaluations. Derivative-free
        on purpose: the exact model is what is not smooth.

        Parameters
        ----------
        start
            The exact evaluation of the NLP's answer.
        eps
            Travel bound ε, m (not used for ``least_travel``).
        least_travel
            Minimise the travel instead of TFE (anchor No. 1).

        Returns
        -------
        GainEvaluation
            The best exact evaluation found (``start`` when nothing beats it).
        """
        x0 = self.scaled(self.theta_of(start))
        return compass_search(
            start,
            x0,
            self.gains,
            lambda *theta: self.evaluate_theta(np.array(theta)),
            lambda e: e.tfe,
            eps,
            self.polish_evaluations,
            least_travel,
        )

    def _spread(self, points: list[FrontPoint]) -> list[FrontPoint]:
        """TFE and travel of each optimal point over fresh realisations of the excitation."""
        from dataclasses import replace

        if not self.spread_motions:
            return points
        out = []
        for p in points:
            if p.status != "optimal":
                out.append(p)
                continue
            ev = self.evaluator_at(self.space.vector(p.parameters))
            stats = record_spread(ev, self.spread_motions, p.k1, p.k2)
            self.evaluations += len(self.spread_motions)
            over = bool(stats["travel_p95"] > self.travel_limit)
            out.append(replace(p, **stats, travel_p95_over_limit=over))
        over = [p.point for p in out if p.travel_p95_over_limit]
        self.progress(
            f"  re-evaluated every point on {len(self.spread_motions)} fresh seeds"
            + (f"; the 95th-percentile travel exceeds the limit at No. {over}" if over else "")
        )
        return out

    def delayed_evaluator(self, theta: np.ndarray | None = None) -> GainEvaluator:
        """The exact model with the rule's extra delay added to the declared one (cached;
        at the seat's parameters of θ where the front varies them)."""
        if self.p0 is not None and theta is not None:
            key = tuple(self.space.design(theta).values())
            if key not in self._delayed_at:
                base = self.delayed_evaluator()
                p = self.plant_vector(theta)
                ml = base.margin_loop
                self._delayed_at[key] = GainEvaluator(
                    base.loop._bound[0].at_parameters(p),
                    base.motion,
                    self.transient,
                    self.settings.rule,
                    self.travel_kind,
                    margin_loop=None if ml is None else ml._bound[0].at_parameters(p),
                )
            return self._delayed_at[key]
        if self._delayed is None:
            extra = self.settings.extra_delay
            ex = self.exact_loop
            loop = ex.with_timing(ex.timing.with_delay(ex.timing.delay + extra))
            ml = self.margin_loop
            margin = (
                None
                if ml is None
                else ml.with_timing(ml.timing.with_delay(ml.timing.delay + extra))
            )
            if self.p0 is not None:
                loop = loop.at_parameters(self.p0)
                margin = None if margin is None else margin.at_parameters(self.p0)
            self._delayed = GainEvaluator(
                loop,
                (self.qs, self.qs_dot, self.base_acc),
                self.transient,
                self.settings.rule,
                self.travel_kind,
                margin_loop=margin,
            )
        return self._delayed

    def _check_delay(self, points: list[FrontPoint]) -> list[FrontPoint]:
        """Each optimal point simulated with the declared delay plus ``extra_delay``."""
        from dataclasses import replace

        if not any(p.status == "optimal" for p in points) or not self.space.controlled:
            return points  # the passive seat has no controller: no delay to add
        out = []
        for p in points:
            if p.status != "optimal":
                out.append(p)
                continue
            res = self.delayed_evaluator(self.space.vector(p.parameters))(p.k1, p.k2)
            self.evaluations += 1
            out.append(replace(p, delay_checked=res.status != "unstable"))
        bad = [p.point for p in out if p.delay_checked is False]
        self.progress(
            f"  simulated every point with {self.settings.extra_delay * 1e3:g} ms more delay: "
            + (f"unstable at No. {bad}" if bad else "none unstable")
        )
        return out

    def _keeps_margin(self, xi: np.ndarray) -> bool:
        theta = self.gains(xi)
        return self.evaluator_at(theta).keeps_margin(*self.space.gains(theta))

    def random_starts(self, count: int, rng: np.random.Generator) -> list[np.ndarray]:
        """Seeded uniform starting points in the scaled box that keep the margin.

        Candidates are drawn uniformly; those whose primary loop breaks the stability
        margin are drawn again (up to 50 tries per start), since a simulation from
        unstable gains diverges and teaches the NLP nothing.
        """
        out: list[np.ndarray] = []
        for _ in range(50 * count):
            xi = rng.uniform(0.0, 1.0, self.space.size)
            if self._keeps_margin(xi):
                out.append(xi)
                if len(out) == count:
                    break
        return out

    def trace(
        self,
        system: str,
        passive: dict[str, float] | None = None,
        epsilons: list[float] | None = None,
    ) -> Front:
        """Trace the front: both anchors, then ε spread between them (warm-started).

        A trace starts from the same KS gap every time (that of earlier solves is
        forgotten, :meth:`reset`), so that the same study gives the same front whatever was solved
        with this problem before (the robust front solves its scenarios' problems).

        Parameters
        ----------
        system
            The system's label.
        passive
            The passive seat's summary, stored with the front.
        epsilons
            Travel limits ε (m) to solve the NLP at instead of the anchors and the even
            spread (``workbench pareto --epsilon``): one point each, in the given order,
            from the stiff corners, seeded random starts and the previous point.
        """
        self.reset()
        e0 = self.evaluations  # the front counts its own evaluations only
        s = self.settings
        t_start = time.perf_counter()
        rng = np.random.default_rng(s.seed)
        points: list[FrontPoint] = []
        n = len(epsilons) if epsilons else s.points

        def record(no: int, eps: float, res, iters: int, t0: float) -> FrontPoint:
            if res is None:
                fp = FrontPoint(
                    no,
                    *(math.nan,) * 5,
                    "infeasible",
                    eps,
                    nlp_iterations=iters,
                    seconds=time.perf_counter() - t0,
                )
            else:
                ev = res[0]
                theta = self.theta_of(ev)
                evaluator = self.evaluator_at(theta)
                if self.space.controlled:
                    mg = evaluator.margins(ev.k1, ev.k2)
                    margin_loop = evaluator.margin_loop or evaluator.loop
                    confirmed = confirm_delay_margin(margin_loop, (ev.k1, ev.k2), mg.delay_margin)
                    zmin, dm, gm = mg.damping_min, mg.delay_margin, mg.gain_margin
                else:  # no feedback: no delay or gain margin; the modes' least damping
                    confirmed, zmin, dm, gm = None, ev.damping_min, math.nan, math.nan
                fp = FrontPoint(
                    no,
                    ev.k1,
                    ev.k2,
                    ev.tfe,
                    ev.travel,
                    ev.travel_rms,
                    "optimal",
                    eps,
                    ev.abscissa,
                    ev.end_stop_contacts,
                    ev.force_peak,
                    ev.force_rms,
                    ev.input_peak,
                    ev.input_rms,
                    ev.input_unit,
                    nlp_iterations=iters,
                    seconds=time.perf_counter() - t0,
                    damping_min=zmin,
                    delay_margin=dm,
                    gain_margin=gm,
                    delay_margin_confirmed=confirmed,
                    parameters=self.space.named(theta),
                    demand_within_range=ev.demand_within_range,
                    **{key: getattr(ev, key) for key in ISO_KEYS},
                )
            units = self.space.units()
            named = ", ".join(f"{k} {v:.0f} {units[k]}" for k, v in fp.parameters.items())
            self.progress(
                f"  {system} point {no:>2}/{n}: ε {eps * 1e3:6.2f} mm -> "
                + (
                    f"TFE {fp.tfe:.3f}, travel {fp.travel * 1e3:.2f} mm, {named}, "
                    f"ζ_min {fp.damping_min:.3f}"
                    + (
                        f", delay margin {fp.delay_margin * 1e3:.1f} ms"
                        if self.space.controlled
                        else ""
                    )
                    if fp.status == "optimal"
                    else fp.status
                )
                + f" ({fp.seconds:.1f} s)"
            )
            return fp

        if epsilons is not None:
            return self._trace_epsilons(system, passive, epsilons, record, rng, t_start, e0)

        t0 = time.perf_counter()
        # No. 1 also starts from the stiff corners of the box (least travel lies there for
        # every element: the most negative k1), kept only where they keep the margin.
        corners = [c for c in self.space.corners() if self._keeps_margin(c)]
        first, it1 = self._point(
            self.travel_limit, corners + self.random_starts(s.starts, rng), True
        )
        refined = None
        if first is not None:
            # No. 1 is a point of the front, not only the least travel: among the gains
            # that reach it (travel is flat near its minimum) the least TFE, solved as
            # the ε-point at ε = that travel (+ TRAVEL_TOL / 2: within 0.1 % of it)
            # from the least-travel answer and the corners.
            refined, it_r = self._point(
                first[0].travel * (1 + TRAVEL_TOL / 2),
                [self.scaled(self.theta_of(first[0])), *corners],
            )
            it1 += it_r
            if refined is not None and refined[0].tfe < first[0].tfe:
                first = refined
            else:
                # The refine found nothing better (where the surrogate's least travel lies
                # above the exact model's, its NLP has no feasible point): the polish on
                # the exact model from the least-travel answer does it alone.
                polished = self.polish(first[0], first[0].travel * (1 + TRAVEL_TOL / 2))
                if polished.tfe < first[0].tfe:
                    first = (polished, first[1])
        gap_first = self.last_gap if first is refined else None
        fp1 = record(1, first[0].travel if first else math.nan, first, it1, t0)
        t0 = time.perf_counter()
        starts_last = self.random_starts(s.starts, rng)
        if first is not None:
            starts_last.append(self.scaled(self.theta_of(first[0])))
        last, itn = self._point(self.travel_limit, starts_last)
        gap_last = self.last_gap
        fpn = record(n, self.travel_limit, last, itn, t0)
        if last is not None and self._gap > 0.5 * last[0].travel:
            # The KS soft maximum is normalised by the travel limit L: where the front's
            # travels are far below L its over-estimate, about L ln(2 n) / ρ, swamps
            # them and the ε-points struggle (slow, or infeasible).
            rho = s.ks_rho * self._gap / (0.1 * last[0].travel)
            self.progress(
                f"  warning: the KS soft maximum over-estimates the travel by "
                f"{self._gap * 1e3:.3g} mm at No. {n} ({last[0].travel * 1e3:.3g} mm): the "
                f"travels are far below the limit; raise [pareto] ks_rho ({s.ks_rho:g}) to "
                f"about {float(f'{rho:.2g}'):g}"
            )
        points = [fp1]
        if first is not None and last is not None:
            prev, gap_prev = first[0], gap_first
            # ε spread between the anchors' travels: No. N may stop short of the limit
            # when the least TFE needs less travel than allowed (a semi-active seat).
            eps_top = min(last[0].travel, self.travel_limit)
            for j, eps in enumerate(np.linspace(first[0].travel, eps_top, n)[1:-1], 2):
                t0 = time.perf_counter()
                # Warm starts from both neighbours; fresh random starts if both fail or
                # end worse than the previous point, which is feasible here too (its
                # travel is below this ε). If they all do, that point is the best known
                # answer at this ε and is reported again (a local optimum of the NLP
                # does not replace a better known one). Each warm start brings the KS
                # gap of its own point (see _point).
                starts = [self.scaled(self.theta_of(prev)), self.scaled(self.theta_of(last[0]))]
                res, it = self._point(float(eps), starts, gaps=[gap_prev, gap_last])
                gap = self.last_gap
                if res is None or res[0].tfe > prev.tfe:
                    again, it2 = self._point(float(eps), self.random_starts(s.starts, rng))
                    it += it2
                    if again is not None and (res is None or again[0].tfe < res[0].tfe):
                        res, gap = again, self.last_gap
                    if res is None or res[0].tfe > prev.tfe:
                        res, gap = (prev, 0), gap_prev
                points.append(record(j, float(eps), res, it, t0))
                prev, gap_prev = res[0], gap
        else:  # without both anchors there is no ε range to sweep
            nan = math.nan
            points += [FrontPoint(j, nan, nan, nan, nan, nan, "failed", nan) for j in range(2, n)]
        points.append(fpn)
        return self._finish(system, passive, points, t_start, e0)

    def _trace_epsilons(self, system, passive, epsilons, record, rng, t_start, e0) -> Front:
        """The NLP at each given ε (see :meth:`trace`)."""
        eps_list = [float(e) for e in epsilons]
        bad = [e for e in eps_list if not (math.isfinite(e) and e > 0)]
        if not eps_list or bad:
            raise InputError(f"--epsilon: {bad or 'none'}; expected travel limits > 0 in m")
        corners = [c for c in self.space.corners() if self._keeps_margin(c)]
        points, prev = [], None
        for no, eps in enumerate(eps_list, 1):
            t0 = time.perf_counter()
            starts = corners + self.random_starts(self.settings.starts, rng)
            if prev is not None:
                starts.insert(0, self.scaled(self.theta_of(prev)))
            res, it = self._point(eps, starts)
            if res is not None:
                prev = res[0]
            points.append(record(no, eps, res, it, t0))
        return self._finish(system, passive, points, t_start, e0)

    def _finish(self, system, passive, points, t_start, e0) -> Front:
        """Flag, spread over fresh records, check the delay; the front."""
        points = self._check_delay(self._spread(_flag_dominated(points)))
        return Front(
            design=self.design,
            system=system,
            settings=self.settings,
            points=tuple(points),
            travel_kind=self.travel_kind,
            travel_limit=self.travel_limit,
            passive=passive or {},
            evaluations=self.evaluations - e0,
            seconds=time.perf_counter() - t_start,
            spread_records=len(self.spread_motions),
            spread_note=(
                f"mean and 95th percentile over {len(self.spread_motions)} fresh records of the "
                "same spectrum (other seeds)"
                if self.spread_motions
                else "absent: the input is one measured record (no fresh realisations of it)"
            ),
        )


def _flag_dominated(points: list[FrontPoint]) -> list[FrontPoint]:
    """Flag optimal points that another optimal point dominates (not silently dropped)."""
    from dataclasses import replace

    ok = [p for p in points if p.status == "optimal"]
    out = []
    for p in points:
        dom = p.status == "optimal" and any(
            q is not p
            and q.tfe <= p.tfe * (1 + 1e-9)
            and q.travel <= p.travel * (1 + 1e-9)
            and (q.tfe < p.tfe * (1 - 1e-6) or q.travel < p.travel * (1 - 1e-6))
            for q in ok
        )
        out.append(replace(p, dominated=dom))
    return out


def _weighted(loop: ClosedLoop, acc: np.ndarray) -> np.ndarray:
    from workbench.weighting import apply_weighting

    return apply_weighting(acc, loop.fs, loop.weighting)


def _state_trajectory(
    loop: ClosedLoop, W: np.ndarray, k: np.ndarray, bounds: np.ndarray
) -> np.ndarray:
    """Step states at the segment boundaries ``bounds`` (rows), simulated at gains k."""
    x = loop.initial_state()
    rows = [x]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        xs, _ = loop.simulator(b - a)(x, W[:, a : b + 1], k)  # states after each sample
        x = np.asarray(xs[:, -1]).ravel()
        rows.append(x)
    return np.array(rows)
