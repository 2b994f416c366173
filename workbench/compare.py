"""Passive, semi-active and active side by side, with the LQ baseline (paper §5.3).

For a design: the Table 1 of the paper (passive; semi-active and active at Pareto point
No. N — the softest — by default, or the point the user names), the fronts of all
systems with the LQ curve and the passive point in one figure, the transmissibility
functions of the systems (Fig. 11, |H1| from the simulated base and seat acceleration,
with coherence) and the step response with the control element's force error
(Fig. 12). Every number is from the exact model on the design's record.

:func:`write_run_report` compares a design's traced fronts with its LQ baselines and
writes the comparison's files and ``report.md`` (its text from
:func:`workbench.report.run_report_markdown`). The design is read here, one floor above
:mod:`workbench.lq` and :mod:`workbench.lq_sampled`, which take its values
(:func:`design_lq_curve`, :func:`sampled_lq_baselines`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from workbench import defaults as D
from workbench import metrics, plots
from workbench.constant_input import constant_input_line, constant_statistics
from workbench.design_space import DESIGN_UNITS
from workbench.errors import InputError, SolverError
from workbench.evaluation import GainEvaluator, record_spread
from workbench.limit_comparison import LimitSettings, limit_comparison, limit_markdown, write_limit
from workbench.lq import DEFAULT_R, LqCurve, lq_curve
from workbench.lq_sampled import LABELS, SampledLqPoint, sampled_lq_curves
from workbench.outputs import save_figure, write_csv, write_json, write_text
from workbench.pareto import Front
from workbench.report import run_report_markdown, write_input_psd
from workbench.studies import Design

__all__ = [
    "Comparison",
    "SystemRow",
    "compare",
    "pick_point",
    "best_passive_rows",
    "design_lq_curve",
    "lq_baseline",
    "sampled_lq_baselines",
    "write_comparison",
    "write_run_report",
]

log = logging.getLogger("workbench")


@dataclass(frozen=True)
class SystemRow:
    """One row of the comparison table (lengths m, gains N/m and N s/m)."""

    system: str
    tfe: float
    travel: float
    travel_rms: float
    k1: float | None = None
    k2: float | None = None
    point: int | None = None
    end_stop_contacts: int = 0
    peak_acceleration: float = math.nan
    damping_min: float = math.nan
    delay_margin: float = math.nan
    tfe_mean: float = math.nan
    tfe_p95: float = math.nan
    travel_p95: float = math.nan
    parameters: dict[str, float] = field(default_factory=dict)
    label: str = ""

    def to_json(self) -> dict[str, Any]:
        """Plain dict (controlled rows carry k1, k2 and the point; NaN as ``None``)."""

        def num(v: float) -> float | None:
            return None if v is None or not math.isfinite(v) else v

        out: dict[str, Any] = {
            "tfe": self.tfe,
            "travel": self.travel,
            "travel_rms": self.travel_rms,
            "end_stop_contacts": self.end_stop_contacts,
            "peak_acceleration": self.peak_acceleration,
            "damping_min": num(self.damping_min),
            "delay_margin": num(self.delay_margin),
            "tfe_mean": num(self.tfe_mean),
            "tfe_p95": num(self.tfe_p95),
            "travel_p95": num(self.travel_p95),
        }
        if self.point is not None:
            out |= {"k1": self.k1, "k2": self.k2, "point": self.point}
        if self.parameters:
            out["parameters"] = dict(self.parameters)
        return out


@dataclass(frozen=True)
class Comparison:
    """The comparison of a design's systems."""

    design: str
    rows: dict[str, SystemRow]
    fronts: dict[str, Front]
    lq: list[dict[str, Any]] = field(default_factory=list)
    transmissibility: dict[str, metrics.Transmissibility] = field(default_factory=dict)
    steps: dict[str, Any] = field(default_factory=dict)
    travel_limit: float = math.nan
    lq_info: dict[str, Any] = field(default_factory=dict)
    constant: dict[str, list[Any]] = field(default_factory=dict)
    best_passive: dict[str, SystemRow] = field(default_factory=dict)
    passive_front: Front | None = None
    lq_sampled: dict[str, list[Any]] = field(default_factory=dict)
    constant_stats: dict[str, dict[str, float]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The comparison as ``workbench compare --json`` prints it."""
        return {
            "design": self.design,
            "systems": {k: r.to_json() for k, r in self.rows.items()},
            "best_passive": {k: r.to_json() for k, r in self.best_passive.items()},
            "gain_over_best_passive": self.gains_over_best_passive(),
            "lq": self.lq,
            "lq_settings": self.lq_info,
            "lq_sampled": {k: [p.to_json() for p in v] for k, v in self.lq_sampled.items()},
            "travel_limit": self.travel_limit,
            "constant_input": {s: [p.to_json() for p in ps] for s, ps in self.constant.items()},
            "best_constant_input": {
                s: c.to_json() | self.constant_stats.get(s, {})
                for s in self.constant
                if (c := self.best_constant(s)) is not None
            },
        }

    def gains_over_best_passive(self) -> dict[str, float]:
        """``1 − TFE / TFE_best passive`` of each controlled row (–; positive: lower)."""
        return {
            s: 1.0 - self.rows[s].tfe / b.tfe
            for s, b in self.best_passive.items()
            if s in self.rows and math.isfinite(b.tfe)
        }

    def best_constant(self, system: str) -> Any | None:
        """The constant-input point with the least TFE at no more travel than ``system``'s.

        Parameters
        ----------
        system : str
            A controlled system of the comparison.

        Returns
        -------
        workbench.constant_input.ConstantPoint or None
            ``None`` when no fixed input keeps within that travel.
        """
        row = self.rows.get(system)
        pts = self.constant.get(system, [])
        within = [p for p in pts if row is not None and p.travel <= row.travel * (1 + 1e-9)]
        return min(within, key=lambda p: p.tfe) if within else None

    def table1(self) -> list[SystemRow]:
        """Table 1 in its order: the calibrated passive seat, then per controlled system
        the best passive seat at its travel, its element at the best fixed input at no
        more travel, and its chosen point."""
        out = [replace(self.rows["passive"], label="passive (calibrated)")]
        for name, r in self.rows.items():
            if name == "passive":
                continue
            if name in self.best_passive:
                out.append(self.best_passive[name])
            c = self.best_constant(name)
            if c is not None:
                out.append(
                    SystemRow(
                        name,
                        c.tfe,
                        c.travel,
                        c.travel_rms,
                        end_stop_contacts=c.end_stop_contacts,
                        peak_acceleration=c.peak_acceleration,
                        label=f"{name} element, fixed {c.describe()}",
                        **self.constant_stats.get(name, {}),
                    )
                )
            out.append(replace(r, label=f"{name} No. {r.point}"))
        return out

    def table(self) -> pd.DataFrame:
        """Table 1 of the paper for this design (:meth:`table1`)."""
        rows = []
        for r in self.table1():
            rows.append(
                {
                    "system": r.label or r.system,
                    "TFE": r.tfe,
                    "TFE_mean": r.tfe_mean,
                    "TFE_p95": r.tfe_p95,
                    "travel_mm": r.travel * 1e3,
                    "travel_p95_mm": r.travel_p95 * 1e3,
                    "travel_rms_mm": r.travel_rms * 1e3,
                    "point": r.point,
                    "k1_N_per_m": r.k1,
                    "k2_Ns_per_m": r.k2,
                    "end_stop_contacts": r.end_stop_contacts,
                    "peak_seat_acceleration_m_per_s2": r.peak_acceleration,
                    "damping_min": r.damping_min,
                    "delay_margin_s": r.delay_margin,
                    "cs_N_per_m": r.parameters.get("cs"),
                    "ds_Ns_per_m": r.parameters.get("ds"),
                }
            )
        return pd.DataFrame(rows)


def pick_point(front: Front, point: int | None) -> Any:
    """The front point to compare: ``point`` (1-based), or the softest optimal one.

    Parameters
    ----------
    front : Front
        A traced front.
    point : int or None
        The point's number (1-based), or ``None`` for the softest optimal point (No. N).

    Returns
    -------
    workbench.pareto.FrontPoint

    Raises
    ------
    InputError
        When the named point does not exist or is not optimal.
    """
    pts = {p.point: p for p in front.points}
    if point is None:
        ok = [p for p in front.points if p.status == "optimal"]
        if not ok:
            raise InputError(f"the {front.system} front has no optimal point")
        return max(ok, key=lambda p: p.point)
    if point not in pts:
        raise InputError(
            f"point {point} does not exist on the {front.system} front (points 1..{len(pts)})"
        )
    if pts[point].status != "optimal":
        raise InputError(f"point {point} of the {front.system} front is {pts[point].status}")
    return pts[point]


_LQ_INFO = ("controller", "bandwidth_hz", "r_per_kg2", "weighting", "time_domain", "shaping_filter")


def _lq_row(row: dict[str, Any]) -> dict[str, Any]:
    """One LQ point under the comparison's names (ρ in s⁻⁴, lengths in m)."""
    return {
        "weight": row["weight_per_s4"],
        "tfe": row.get("tfe_time_domain"),
        "travel": row.get("travel_max_time_domain_m"),
        "travel_rms": row.get("travel_rms_time_domain_m"),
        "tfe_stationary": row["tfe_stationary"],
        "travel_rms_stationary": row["travel_rms_stationary_m"],
        "force_rms": row.get("force_rms_n"),
    }


def design_lq_curve(design: Design) -> LqCurve:
    """The design's LQ curve (:func:`workbench.lq.lq_curve`, no time-domain runs).

    Its plant is the design's augmented plant with the shaping filter fitted to its
    excitation (a record's fitted to its Welch PSD) and the default force lag.

    Parameters
    ----------
    design : Design
        The study.

    Returns
    -------
    LqCurve
    """
    plant = design.augmented_plant(design.shaping_filter())
    return lq_curve(plant, design.name)


def lq_baseline(design: Design, seed: int | None = None, duration: float | None = None) -> Any:
    """The design's LQ curve with seeded white-noise runs through the shaping filter.

    The runs use the design's seed and record length (docs/science.md §6: the LQ controller
    feeds back shaping-filter states, so it is driven by white noise through the filter,
    not by the synthesised record).

    Parameters
    ----------
    design : Design
        The study.
    seed : int or None
        Seed of the white noise (default: the design's).
    duration : float or None
        Length of the runs, s (default: the design's record; 130 s without one).

    Returns
    -------
    LqCurve
        With :attr:`~workbench.lq.LqCurve.runs`.
    """
    e = design.excitation
    curve = design_lq_curve(design)  # a record's shaping filter is fitted to its Welch PSD
    length = duration or (design.measured_record().duration if e.record else e.duration)
    return curve.with_time_domain(e.seed if seed is None else seed, length or 130.0)


def sampled_lq_baselines(
    design: Design,
    lq: LqCurve | None = None,
    weights: Any = None,
    force_limit: float | None = None,
    seed: int | None = None,
    duration: float | None = None,
) -> dict[str, list[SampledLqPoint]]:
    """The design's sampled LQ and LQG baselines (:func:`workbench.lq_sampled.
    sampled_lq_curves` on the design's loop).

    Parameters
    ----------
    design : Design
        The study: its ``[loop]`` rate, delay and sensor noise; its ideal actuator's
        force limit (default 2 kN without an ``[ideal]`` section).
    lq : LqCurve or None
        The design's LQ curve (its plant and r), or ``None`` to build it
        (:func:`design_lq_curve`).
    weights : sequence of float or None
        ρ values, s⁻⁴ (default :data:`workbench.lq.DEFAULT_WEIGHTS`).
    force_limit : float or None
        Clip of the force command, N (default: the ideal actuator's ``max_force``).
    seed : int or None
        The white noise's seed (default the design's).
    duration : float or None
        The white noise's length, s (default the design's record; 130 s without one).

    Returns
    -------
    dict
        ``dlq`` and, where the sensors have noise, ``lqg``: one point per weight.
    """
    curve = design_lq_curve(design) if lq is None else lq
    timing = design.timing
    if force_limit is None:
        ideal = design.systems.get("ideal")
        force_limit = float(ideal.element.max_force) if ideal else D.IDEAL_MAX_FORCE
    e = design.excitation
    length = duration or (design.measured_record().duration if e.record else e.duration)
    lp = design.loop
    noise = (lp.deflection.noise_rms, lp.accelerometer.noise_rms) if lp is not None else (0.0, 0.0)
    return sampled_lq_curves(
        curve.plant,
        timing.period,
        timing.delay,
        force_limit,
        float(length or 130.0),
        e.seed if seed is None else int(seed),
        noise,
        weights,
        curve.r if hasattr(curve, "r") else DEFAULT_R,
    )


def compare(
    design: Design,
    fronts: dict[str, Front],
    point: int | None = None,
    lq: Any = None,
    step_amplitude: float = 0.01,
    passive_front: Front | None = None,
    lq_sampled: dict[str, list[Any]] | None = None,
) -> Comparison:
    """Compare the passive seat with the controlled systems of ``fronts``.

    Parameters
    ----------
    design : Design
        The study.
    fronts : dict of str to Front
        Traced fronts by system.
    point : int or None
        Point of every front to compare (default: the softest optimal point, No. N).
    lq : LqCurve or None
        An LQ baseline (:class:`workbench.lq.LqCurve`) or ``None``.
    step_amplitude : float
        Height of the base displacement step of Fig. 12, m.
    passive_front : Front or None
        The passive seat's own front (``[passive] design_bounds``), drawn with the others;
        with ``[passive]`` the best passive seat at each controlled point's travel is solved
        by the passive front's NLP at exactly that travel (``--epsilon``).
    lq_sampled : dict or None
        The sampled, delay-augmented LQ and the LQG baselines
        (:func:`sampled_lq_baselines`), or ``None``.

    Returns
    -------
    Comparison
    """
    sim_p = design.simulate("passive")
    rows = {"passive": _passive_row(design, sim_p)}
    trans = {"passive": _transmissibility(sim_p)}
    steps: dict[str, Any] = {}
    for system, front in fronts.items():
        row, trans[system], steps[system] = _controlled_row(
            design, system, pick_point(front, point), step_amplitude
        )
        rows[system] = row
    constant, constant_stats = _constant_lines(design, fronts, rows)
    lq_rows, lq_info = _lq_rows(lq)
    best = best_passive_rows(design, {s: r for s, r in rows.items() if s != "passive"})
    return Comparison(
        design=design.name,
        rows=rows,
        fronts=fronts,
        lq=lq_rows,
        transmissibility=trans,
        steps=steps,
        travel_limit=design.suspension.travel_limit,
        lq_info=lq_info,
        constant=constant,
        best_passive=best,
        passive_front=passive_front,
        lq_sampled=lq_sampled or {},
        constant_stats=constant_stats,
    )


def _transmissibility(sim: Any) -> metrics.Transmissibility:
    """|H1| of a simulation's seat to base acceleration, after its transient."""
    return metrics.transmissibility(sim.base_acc, sim.seat_acc, sim.fs, transient=sim.transient)


def _passive_row(design: Design, sim: Any) -> SystemRow:
    """The calibrated passive seat's row, from its simulation and its fresh records."""
    sp = sim.summary(design.suspension.travel_kind)
    stats = _passive_statistics(design)
    return SystemRow(
        "passive",
        sp["tfe"],
        sp["travel"],
        sp["travel_rms"],
        end_stop_contacts=sp["end_stop_contacts"],
        peak_acceleration=sp["peak_acceleration"],
        **stats,
    )


def _controlled_row(
    design: Design, system: str, p: Any, step_amplitude: float
) -> tuple[SystemRow, metrics.Transmissibility, Any]:
    """A controlled system at its front's point ``p``: its row, its transmissibility and
    its step response (on the point's own seat where its front varied the seat)."""
    # a front that varied the seat's own parameters: its point's seat, not the design's
    seat = {n: v for n, v in p.parameters.items() if n in DESIGN_UNITS} or None
    ev = design.gain_evaluator(system, seat)
    structure = design.system(system).controller
    if structure.is_default:
        k = (p.k1, p.k2)
    else:  # another controller structure: its parameters from the point
        missing = [n for n in structure.parameter_names if n not in p.parameters]
        if missing:
            raise InputError(
                f"the stored {system} front has no {missing}: it was traced with another "
                f"controller than the design's {list(structure.parameter_names)}; re-trace it "
                "(compare --refresh)"
            )
        k = tuple(float(p.parameters[n]) for n in structure.parameter_names)
    sim = ev.simulate(*k)
    s = sim.summary(design.suspension.travel_kind)
    row = SystemRow(
        system,
        s["tfe"],
        s["travel"],
        s["travel_rms"],
        p.k1,
        p.k2,
        p.point,
        s["end_stop_contacts"],
        s["peak_acceleration"],
        p.damping_min,
        p.delay_margin,
        p.tfe_mean,
        p.tfe_p95,
        p.travel_p95,
        dict(seat or {}) if structure.is_default else dict(p.parameters),
    )
    trans = _transmissibility(sim)
    step = design.closed_loop(system, suspension=seat).step_response(step_amplitude, 3.0, gains=k)
    return row, trans, step


def _constant_lines(
    design: Design, fronts: dict[str, Front], rows: dict[str, SystemRow]
) -> tuple[dict[str, list[Any]], dict[str, dict[str, float]]]:
    """The constant-input lines of the traced semi-active and active systems, and the
    fresh-record statistics of each one's best fixed input at no more travel."""
    constant = {
        s: constant_input_line(design, s)
        for s in design.systems
        if s in ("semi-active", "active") and s in fronts
    }
    constant_stats = {}
    for s, pts in constant.items():
        within = [p for p in pts if p.travel <= rows[s].travel * (1 + 1e-9)]
        if within:  # the statistics of the best fixed input at no more travel
            constant_stats[s] = constant_statistics(design, min(within, key=lambda p: p.tfe))
    return constant, constant_stats


def _lq_rows(lq: Any) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The LQ curve's points under the comparison's names, and its settings."""
    if lq is None:
        return [], {}
    js = lq.to_json()
    return [_lq_row(row) for row in js["points"]], {k: v for k, v in js.items() if k in _LQ_INFO}


def _passive_statistics(design: Design) -> dict[str, float]:
    """The calibrated passive seat's TFE mean and 95th percentile and travel p95 (m) over
    the fresh records its fronts' points are re-evaluated on (none for a record)."""
    m = design.base_motion()
    ev = GainEvaluator(
        design.closed_loop("passive"),
        (m.displacement, m.velocity, m.acceleration),
        design.excitation.transient,
    )
    stats = record_spread(ev, design.spread_motions(design.spread_seeds))
    return {k: stats[k] for k in ("tfe_mean", "tfe_p95", "travel_p95") if k in stats}


def best_passive_rows(design: Design, rows: dict[str, SystemRow]) -> dict[str, SystemRow]:
    """The best passive seat at each controlled row's travel: the passive front's NLP at
    ε = that travel (:meth:`workbench.pareto.ParetoProblem.trace` with ``epsilons``).

    Parameters
    ----------
    design : Design
        The study (none without ``[passive] design_bounds``).
    rows : dict of str to SystemRow
        The controlled systems' rows (their travel, m).

    Returns
    -------
    dict of str to SystemRow
        By system, where the NLP at its travel is optimal.
    """
    if design.passive_settings is None or not rows:
        return {}
    problem = design.pareto_problem("passive", progress=log.info)
    out = {}
    for system, r in rows.items():
        if not (math.isfinite(r.travel) and r.travel > 0):
            continue
        log.info("      the best passive seat at the %s point's travel", system)
        front = problem.trace("passive", epsilons=[r.travel])
        p = front.points[0]
        if p.status != "optimal":
            continue
        out[system] = SystemRow(
            "passive",
            p.tfe,
            p.travel,
            p.travel_rms,
            end_stop_contacts=p.end_stop_contacts,
            peak_acceleration=p.peak_acceleration,
            damping_min=p.damping_min,
            tfe_mean=p.tfe_mean,
            tfe_p95=p.tfe_p95,
            travel_p95=p.travel_p95,
            parameters=dict(p.parameters),
            label=f"best passive at the {system} travel",
        )
    return out


def _level(p: Any) -> str:
    """A constant-input point's label: its first input, in its unit (A, or kPa)."""
    name, value = next(iter(p.inputs.items()))
    return f"{value:g} A" if name == "current" else f"{value / 1e3:g} kPa"


def _lq_lines(comp: Comparison) -> tuple[list[tuple[str, Any, Any]], list[tuple[str, Any, Any]]]:
    """The LQ baselines' ``(label, travel m, TFE)`` curves at maximum and at rms travel."""
    lq_curves, lq_rms = [], []
    if comp.lq:
        tr = [r.get("travel") for r in comp.lq]
        tf = [r.get("tfe") for r in comp.lq]
        rm = [r.get("travel_rms") for r in comp.lq]
        label = "LQ (continuous, full information, no delay or force limit)"
        if all(v is not None for v in tr + tf):
            lq_curves.append((label, np.array(tr), np.array(tf)))
        if all(v is not None for v in rm + tf):
            lq_rms.append((label, np.array(rm), np.array(tf)))
    for kind, pts in comp.lq_sampled.items():
        ok = [p for p in pts if math.isfinite(p.tfe)]
        if ok:
            tf = np.array([p.tfe for p in ok])
            lq_curves.append((LABELS[kind], np.array([p.travel for p in ok]), tf))
            lq_rms.append((LABELS[kind], np.array([p.travel_rms for p in ok]), tf))
    return lq_curves, lq_rms


def write_comparison(design: Design, comp: Comparison, out: Path) -> dict[str, Path]:
    """Write the comparison's table (CSV), JSON and figures.

    Parameters
    ----------
    design : Design
        The study.
    comp : Comparison
        Its comparison.
    out : Path
        Output folder (created if needed).

    Returns
    -------
    dict of str to Path
        The files by role (``table``, ``json``, ``fronts``, ...).
    """
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "table": out / "comparison.csv",
        "json": out / "comparison.json",
        "fronts": out / "fronts.png",
        "fronts_rms": out / "fronts_rms.png",
        "transmissibility": out / "transmissibility.png",
        "step": out / "step_response.png",
    }
    write_csv(comp.table(), paths["table"])
    write_json(paths["json"], comp.to_json())
    lq_curves, lq_rms = _lq_lines(comp)
    passive = comp.rows["passive"]
    drawn = list(comp.fronts.values())
    if comp.passive_front is not None:
        drawn.append(comp.passive_front)
    save_figure(
        plots.front_figure(
            drawn,
            f"{design.name}: Pareto fronts",
            passive={"tfe": passive.tfe, "travel": passive.travel},
            lq=lq_curves,
            travel_limit=comp.travel_limit,
            constant={
                s: [(p.travel, p.tfe, _level(p)) for p in ps] for s, ps in comp.constant.items()
            },
        ),
        paths["fronts"],
    )
    save_figure(
        plots.front_rms_figure(
            drawn,
            f"{design.name}: Pareto fronts at equal rms travel",
            passive={"tfe": passive.tfe, "travel_rms": passive.travel_rms},
            lq=lq_rms,
        ),
        paths["fronts_rms"],
    )
    f_range = write_input_psd(design, out)
    labels = [
        (f"{s}" + (f" (No. {r.point})" if r.point else ""), comp.transmissibility[s])
        for s, r in comp.rows.items()
    ]
    save_figure(
        plots.transmissibility_figure(labels, f"{design.name}: seat / base acceleration", f_range),
        paths["transmissibility"],
    )
    if comp.steps:
        save_figure(
            plots.step_figure(comp.steps, f"{design.name}: base displacement step"), paths["step"]
        )
    return paths


def write_run_report(
    design: Design,
    passive: dict[str, Any],
    fronts: dict[str, dict[str, Any]],
    out: Path,
    point: int | None = None,
    lq: Any = None,
    limit: LimitSettings | None = None,
) -> dict[str, Any]:
    """Compare the systems and write ``report.md`` beside the tables and figures.

    Parameters
    ----------
    design : Design
        The study.
    passive : dict
        The passive summary.
    fronts : dict of str to dict
        Front JSON by system (as written by ``workbench pareto``).
    out : Path
        Output folder.
    point : int or None
        Point of every front to compare (default: No. N, the softest).
    lq : LqCurve or None
        The LQ baseline, or ``None``.
    limit : LimitSettings or None
        With settings: each system's limit of performance on the window beside its front
        (:func:`workbench.limit_comparison.limit_comparison`: ``fronts_limit.png``,
        ``limit_comparison.csv/.json``, a report section, the key ``limit``); ``None`` (the
        default): no limit is traced.

    Returns
    -------
    dict
        The comparison as JSON, with the report's path.
    """
    order = ("semi-active", "active", "ideal")
    objs = {s: Front.from_json(fronts[s]) for s in order if s in fronts}
    passive_front = Front.from_json(fronts["passive"]) if "passive" in fronts else None
    for fr in objs.values():  # a point not on a front is refused before the LQ baseline
        pick_point(fr, point)
    if lq is None:
        log.info("      LQ baseline (full-information state feedback, %s)", design.weighting)
        lq = lq_baseline(design)
    log.info("      sampled LQ and LQG baselines (the loop's rate, delay and force limit)")
    try:
        sampled = sampled_lq_baselines(design, lq=lq)
    except SolverError as err:
        log.warning("      the sampled LQ baselines are left out: %s", err)
        sampled = {}
    comp = compare(
        design, objs, point=point, lq=lq, passive_front=passive_front, lq_sampled=sampled
    )
    write_comparison(design, comp, out)
    text = design.travel_warning(passive) if "travel_max" in passive else None
    warning = f"\n\n**Warning:** {text}." if text else ""
    report = run_report_markdown(design, comp, out, warning)
    extra: dict[str, Any] = {}
    if limit is not None:
        log.info("      the limit of performance, first %g s of the record", limit.window)
        limits = limit_comparison(design, objs, limit, progress=lambda m: log.info("      %s", m))
        write_limit(design.name, limits, out)
        report += "\n" + limit_markdown(limits)
        extra["limit"] = {s: r.to_json() for s, r in limits.items()}
    write_text(out / "report.md", report)
    return comp.to_json() | extra | {"report": str(out / "report.md")}
