"""The traced front and its points, as they are reported and stored (paper §5.2, Fig. 8)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import pandas as pd

from workbench.errors import InputError
from workbench.jsonsafe import json_safe
from workbench.pareto.settings import ParetoSettings

__all__ = ["FrontPoint", "Front", "flag_dominated"]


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
    resolved_repeat
        ``None``, or where the point repeated a neighbour's parameters while an exact
        sample within its ε was better, and it was solved again
        (:func:`workbench.pareto.repeat.resolve_repeat`): ``neighbour`` (its number),
        ``distance`` (scaled ξ), ``tfe_before``, ``sample_tfe``, ``tfe_after``,
        ``samples``, ``feasible``.
    branch
        Why more than the warm start from the previous point was solved (``"none"``:
        nothing; ``"failed"``, ``"worse"``, ``"above_chord"``, with ``"+split"`` where
        the two warm-started answers disagree and ``"+random"`` where random starts were
        spent; :class:`workbench.pareto.tracer.
        EpsilonTracer`); ``""`` for the anchors or a trace that solves both warm starts.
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
    resolved_repeat: dict[str, float] | None = None
    branch: str = ""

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
            row["resolved_repeat"] = row["resolved_repeat"] is not None
            rows.append(row | {n: v for n, v in params.items() if n not in row})
        return pd.DataFrame(rows)

    @classmethod
    def from_json(cls, data: dict[str, Any], source: str = "") -> Front:
        """A front back from :meth:`to_json` (e.g. ``results/<design>/pareto_<system>.json``).

        Parameters
        ----------
        data : dict
            The stored front.
        source : str
            Where it was read from, for the error message.
        """
        try:
            bounds = data["bounds"]
            seat = ("cs", "ds")
            ctrl = tuple(  # another controller structure's parameters (not k1, k2)
                (n, float(v[0]), float(v[1]))
                for n, v in bounds.items()
                if n not in seat and n not in ("k1", "k2")
            )
            controlled = "k1" in bounds or bool(ctrl)
            settings = ParetoSettings(
                k1_bounds=tuple(bounds["k1"]) if "k1" in bounds else (0.0, 1.0),
                k2_bounds=tuple(bounds["k2"]) if "k2" in bounds else (0.0, 1.0),
                design_bounds=tuple(
                    (n, float(v[0]), float(v[1])) for n, v in bounds.items() if n in seat
                ),
                controlled=controlled,
                controller_bounds=ctrl,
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
                    if v is None and k not in ("parameters", "resolved_repeat"):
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


def flag_dominated(points: list[FrontPoint]) -> list[FrontPoint]:
    """Flag optimal points that another optimal point dominates (not silently dropped).

    Parameters
    ----------
    points : list of FrontPoint
        The front's points.

    Returns
    -------
    list of FrontPoint
        The points with ``dominated`` set.
    """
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
