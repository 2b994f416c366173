"""LQ baselines: full-information state feedback under the modelled excitation.

What this module is for: the trade-off curve that the K y fronts are held against
(paper §1, docs/science.md §6). On the augmented plant of :mod:`workbench.stationary`
(shaping filter with the drift-removal high-pass, body on its suspension, the ideal
actuator's first-order force lag, and the axis weighting filter of the seat
acceleration, built with ``control.interconnect``), ``control.lqr`` gives the state
feedback u = −K x that minimises, for unit-intensity white noise into the shaping filter,

    J = E[a_w²] + ρ E[s²] + r E[u²]

with a_w the weighted seat acceleration (m/s²), s = q_1 − q_s the suspension travel (m),
u the element-force command (N), ρ the travel weight (s⁻⁴) swept over several decades,
and r a small control weight (kg⁻², i.e. (m/s²)² per N²; control.lqr needs R > 0). In
the LQR's terms Q = C_zᵀ Q_y C_z, R = r + D_zuᵀ Q_y D_zu, N = C_zᵀ Q_y D_zu for
z = [a_w, s], Q_y = diag(1, ρ); the Wd filter is strictly proper and the actuator lag
makes the force a state, so D_zu = 0 and there is no cross term (checked in code). The
base weighting filter is not part of the problem (uncontrollable and not in J); its
gains are zero.

The controller feeds back every state, the shaping filter's included (full
information), so a record-driven run cannot use it: compare LQ and K y in stationary
terms (same modelled excitation, Lyapunov) or, in the time domain, drive the shaping
filter with seeded white noise for both (:meth:`LqCurve.time_domain`).

Why it bounds the K y designs: for each ρ the LQ gain minimises J over all stabilising
linear controllers for this model, K y through the same lag included, so
E[a_w²] + r E[u²] of LQ at a given rms travel is at most that of any K y design with
that rms travel or more. With r small the r E[u²] term is negligible and the LQ curve
is the lower-left boundary of (TFE, rms travel) for linear controllers.

The control weight (:data:`DEFAULT_R`): r = 1e-8 kg⁻² penalises the force like the
acceleration it would give a mass of r^-½ = 10 t, against about 85 kg moved by the
suspension. Along the curve of the stand-in AT1x design it keeps r E[u²] below 0.7 % of
E[a_w²] wherever TFE ≥ 0.39 (the range of the K y designs) and the command rms within
2.5× the force rms; with r = 1e-10 the gain beats the 10 Hz force lag by high gain (a
command 12× the force, closed-loop poles near 150 Hz), which no real actuator allows,
for a TFE lower by 1 % or less at equal ρ.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import control
import numpy as np
import pandas as pd
import scipy.optimize

from workbench.errors import InputError, SolverError
from workbench.jsonsafe import json_safe
from workbench.stationary import OUTPUTS, AugmentedPlant, LinearLoop, StationaryResult

__all__ = [
    "DEFAULT_R",
    "DEFAULT_WEIGHTS",
    "LqPoint",
    "LqCurve",
    "LqTimeDomain",
    "lq_point",
    "lq_for_travel",
    "lq_curve",
]

#: Default control weight r, kg⁻² (module docstring: why this value).
DEFAULT_R = 1e-8

#: Default travel weights ρ, s⁻⁴: 13 values over six decades, from a soft seat (AT1x:
#: rms travel 8 mm, beyond the ±25 mm stroke in peaks) to a seat locked to its base.
DEFAULT_WEIGHTS = np.logspace(0.0, 6.0, 13)


@dataclass(frozen=True)
class LqPoint:
    """One LQ design (SI units).

    Attributes
    ----------
    weight
        ρ, s⁻⁴.
    r
        Control weight, kg⁻².
    gain
        K of u = −K x, in the augmented plant's state order (N per state unit).
    result
        Its stationary evaluation (Lyapunov).
    cost
        J = E[a_w²] + ρ E[s²] + r E[u²] from the Lyapunov covariance, (m/s²)².
    riccati_cost
        The same J from the Riccati solution S, Bᵀ S B (B the noise input), (m/s²)².
    """

    weight: float
    r: float
    gain: tuple[float, ...]
    result: StationaryResult
    cost: float
    riccati_cost: float


def _rows_ok(plant: AugmentedPlant) -> np.ndarray:
    """States of the LQ problem: all but the base weighting filter."""
    drop = set(plant.blocks["wd_base"])
    return np.array([i for i in range(plant.n_states) if i not in drop])


def _check_weight(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"{key} = {value!r}: expected a number")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise InputError(f"{key} = {value!r}: expected a finite number > 0")
    return x


def lq_point(plant: AugmentedPlant, weight: float, r: float = DEFAULT_R) -> LqPoint:
    """The LQ state feedback for one travel weight, and its stationary evaluation.

    Parameters
    ----------
    plant
        Augmented plant with an actuator (:func:`workbench.stationary.augmented_plant`).
    weight
        ρ, s⁻⁴ (> 0).
    r
        Control weight, kg⁻² (> 0).

    Returns
    -------
    LqPoint

    Raises
    ------
    InputError
        Non-positive weights, or a passive plant.
    SolverError
        If the Riccati equation has no stabilising solution.
    """
    rho = _check_weight(weight, "weight")
    r = _check_weight(r, "r")
    b_u = plant.B_u  # raises for the passive plant
    keep = _rows_ok(plant)
    a = plant.A[np.ix_(keep, keep)]
    b = b_u[keep]
    c_z = np.vstack([plant.output("aw_seat"), plant.output("travel")])[:, keep]
    d_zu = plant.feedthrough_u()[[OUTPUTS.index("aw_seat"), OUTPUTS.index("travel")]]
    q_y = np.diag([1.0, rho])
    if np.any(d_zu != 0):  # the lag makes F a state and W is strictly proper
        raise RuntimeError(f"LQ: an output of J feeds through from u (D_zu = {d_zu})")
    q = c_z.T @ q_y @ c_z
    n_cross = c_z.T @ q_y @ d_zu[:, None]  # N = C_zᵀ Q_y D_zu (zero here)
    r_mat = np.array([[r + float(d_zu @ q_y @ d_zu)]])
    try:
        k_red, s_ric, _ = control.lqr(a, b, q, r_mat, n_cross)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as err:
        raise SolverError(f"LQ: no stabilising Riccati solution for ρ = {rho:g} ({err})") from None
    k = np.zeros(plant.n_states)
    k[keep] = np.asarray(k_red, dtype=float).reshape(-1)
    loop = plant.state_feedback(k, system="lq")
    res = loop.stationary()
    if not res.stable:
        raise SolverError(f"LQ: the loop for ρ = {rho:g} is not stable (numerical trouble)")
    cost = res.aw_seat**2 + rho * res.travel_rms**2 + r * res.command_rms**2
    bn = plant.B_noise[keep]
    ric = float((bn.T @ np.asarray(s_ric) @ bn)[0, 0])
    return LqPoint(
        weight=rho, r=r, gain=tuple(float(x) for x in k), result=res, cost=cost, riccati_cost=ric
    )


def lq_for_travel(
    plant: AugmentedPlant,
    travel_rms: float,
    r: float = DEFAULT_R,
    bracket: tuple[float, float] = (1e-3, 1e9),
) -> LqPoint:
    """The LQ design whose stationary rms travel equals a given value.

    The rms travel falls monotonically as ρ grows; ρ is found by Brent's method in
    log ρ (relative tolerance 1e-6 on the travel).

    Parameters
    ----------
    plant
        Augmented plant with an actuator.
    travel_rms
        Target rms travel, m.
    r
        Control weight, kg⁻².
    bracket
        Range of ρ searched, s⁻⁴.

    Raises
    ------
    InputError
        If the target lies outside the travel range of the bracket.
    """
    target = _check_weight(travel_rms, "travel_rms")
    lo, hi = (math.log(_check_weight(b, "bracket")) for b in bracket)

    def gap(log_rho: float) -> float:
        return math.log(lq_point(plant, math.exp(log_rho), r).result.travel_rms / target)

    g_lo, g_hi = gap(lo), gap(hi)
    if not (g_lo >= 0 >= g_hi):
        raise InputError(
            f"travel_rms = {target:g} m lies outside the LQ range "
            f"[{target * math.exp(g_hi):g}, {target * math.exp(g_lo):g}] m for ρ in {bracket}"
        )
    log_rho = scipy.optimize.brentq(gap, lo, hi, xtol=1e-8, rtol=1e-10)
    return lq_point(plant, math.exp(log_rho), r)


@dataclass(frozen=True)
class LqTimeDomain:
    """Seeded white-noise runs of the LQ designs (one row per weight, SI units).

    Attributes
    ----------
    rows
        Indices of the curve's points that were run.
    weights
        ρ, s⁻⁴.
    tfe
        a_w,seat / a_w,base of each run, –.
    travel_max
        max |q_1 − q_s|, m (the paper's s_t).
    travel_rms
        rms of q_1 − q_s, m.
    force_rms
        rms element force, N.
    seed, duration, fs
        The noise seed, record length (s) and sample rate (Hz).
    """

    rows: tuple[int, ...]
    weights: tuple[float, ...]
    tfe: tuple[float, ...]
    travel_max: tuple[float, ...]
    travel_rms: tuple[float, ...]
    force_rms: tuple[float, ...]
    seed: int
    duration: float
    fs: float

    def to_frame(self) -> pd.DataFrame:
        """One row per weight."""
        return pd.DataFrame(
            {
                "weight_per_s4": self.weights,
                "tfe": self.tfe,
                "travel_max_m": self.travel_max,
                "travel_rms_m": self.travel_rms,
                "force_rms_n": self.force_rms,
            }
        )

    def to_json(self) -> dict[str, Any]:
        """Run settings and one record per row (plain data, NaN as ``None``)."""
        return {
            "seed": self.seed,
            "duration_s": self.duration,
            "fs_hz": self.fs,
            "rows": [json_safe(r) for r in self.to_frame().to_dict(orient="records")],
        }


@dataclass(frozen=True, eq=False)
class LqCurve:
    """The LQ trade-off curve of a design: one LQ design per travel weight ρ.

    Attributes
    ----------
    design
        Name of the design study.
    points
        The designs, in the order of the weights.
    bandwidth_hz
        f_c of the actuator's force lag, Hz.
    r
        Control weight, kg⁻².
    weighting, anchors
        The axis weighting and the plant's anchors.
    state_labels
        Order of the gains' entries.
    plant
        The augmented plant (with the shaping filter inside).
    runs
        Seeded white-noise runs of every point (:meth:`with_time_domain`), or ``None``.
    """

    design: str
    points: tuple[LqPoint, ...]
    bandwidth_hz: float
    r: float
    weighting: str
    anchors: str
    state_labels: tuple[str, ...]
    plant: AugmentedPlant = field(repr=False)
    runs: LqTimeDomain | None = None

    # -- columns ------------------------------------------------------------------------
    @property
    def weights(self) -> np.ndarray:
        """ρ, s⁻⁴."""
        return np.array([p.weight for p in self.points])

    @property
    def gains(self) -> np.ndarray:
        """K, one row per weight (N per state unit)."""
        return np.array([p.gain for p in self.points])

    @property
    def tfe_stationary(self) -> np.ndarray:
        """Stationary TFE, –."""
        return np.array([p.result.tfe for p in self.points])

    @property
    def travel_rms_stationary(self) -> np.ndarray:
        """Stationary rms travel, m."""
        return np.array([p.result.travel_rms for p in self.points])

    @property
    def aw(self) -> np.ndarray:
        """Stationary weighted rms seat acceleration, m/s²."""
        return np.array([p.result.aw_seat for p in self.points])

    @property
    def force_rms(self) -> np.ndarray:
        """Stationary rms element force, N."""
        return np.array([p.result.force_rms for p in self.points])

    @property
    def command_rms(self) -> np.ndarray:
        """Stationary rms force command, N."""
        return np.array([p.result.command_rms for p in self.points])

    @property
    def cost(self) -> np.ndarray:
        """J of each design, (m/s²)²."""
        return np.array([p.cost for p in self.points])

    def loop(self, i: int) -> LinearLoop:
        """The closed loop of row ``i``.

        Parameters
        ----------
        i : int
            Index of the row (the point), 0-based.
        """
        return self.plant.state_feedback(np.array(self.points[i].gain), system="lq")

    # -- time domain ----------------------------------------------------------------------
    def time_domain(
        self,
        seed: int,
        duration: float = 1800.0,
        fs: float | None = None,
        rows: Sequence[int] | None = None,
    ) -> LqTimeDomain:
        """Seeded white-noise runs of the designs through the shaping filter.

        Each row's whole loop is sampled exactly (covariance-matched discretisation,
        stationary start: :meth:`workbench.stationary.LinearLoop.time_domain`), with the
        same seed for every row.

        Parameters
        ----------
        seed
            Seed of the white noise (integer ≥ 0).
        duration
            Record length, s.
        fs
            Sample rate, Hz (default: the design's).
        rows
            Indices of the rows to run (default: all).

        Returns
        -------
        LqTimeDomain
        """
        idx = list(range(len(self.points))) if rows is None else [int(i) for i in rows]
        runs = [self.loop(i).time_domain(seed, duration, fs) for i in idx]
        return LqTimeDomain(
            rows=tuple(idx),
            weights=tuple(self.points[i].weight for i in idx),
            tfe=tuple(t.tfe for t in runs),
            travel_max=tuple(t.travel_max for t in runs),
            travel_rms=tuple(t.travel_rms for t in runs),
            force_rms=tuple(t.force_rms for t in runs),
            seed=int(seed),
            duration=float(duration),
            fs=runs[0].fs if runs else float(fs or self.plant.fs),
        )

    def with_time_domain(
        self, seed: int, duration: float = 1800.0, fs: float | None = None
    ) -> LqCurve:
        """The same curve with a seeded white-noise run of every point attached.

        Parameters
        ----------
        seed, duration, fs
            As in :meth:`time_domain`.
        """
        return replace(self, runs=self.time_domain(seed, duration, fs))

    # -- plain data -----------------------------------------------------------------------
    def to_frame(self) -> pd.DataFrame:
        """One row per weight: ρ, stationary TFE, rms travel, a_w, forces, J, K.

        With :attr:`runs`, also ``tfe_time_domain``, ``travel_max_time_domain_m``,
        ``travel_rms_time_domain_m``.
        """
        frame = pd.DataFrame(
            {
                "weight_per_s4": self.weights,
                "tfe_stationary": self.tfe_stationary,
                "travel_rms_stationary_m": self.travel_rms_stationary,
                "aw_m_per_s2": self.aw,
                "aw_base_m_per_s2": [p.result.aw_base for p in self.points],
                "force_rms_n": self.force_rms,
                "command_rms_n": self.command_rms,
                "cost_m2_per_s4": self.cost,
                "max_real_eig_per_s": [p.result.max_real_eig for p in self.points],
            }
        )
        if self.runs is not None:
            for col, values in (
                ("tfe_time_domain", self.runs.tfe),
                ("travel_max_time_domain_m", self.runs.travel_max),
                ("travel_rms_time_domain_m", self.runs.travel_rms),
            ):
                column = np.full(len(self.points), math.nan)
                column[list(self.runs.rows)] = values
                frame[col] = column
        gains = pd.DataFrame(self.gains, columns=[f"K_{s}" for s in self.state_labels])
        return pd.concat([frame, gains], axis=1)

    def to_json(self) -> dict[str, Any]:
        """The curve as plain data (SI units, NaN as ``None``).

        ``points`` holds one record per weight with the columns of :meth:`to_frame`
        (the gains as a list ``K``), plus ``tfe`` and ``travel`` for plotting beside K y
        fronts whose travel is the maximum |q_1 − q_s|: with :attr:`runs`, the
        time-domain TFE and maximum travel; without, the stationary TFE and ``None``
        (a stationary process has no maximum).
        """
        frame = self.to_frame()
        k_cols = [c for c in frame.columns if c.startswith("K_")]
        runs = self.runs
        points = []
        for i, row in enumerate(frame.drop(columns=k_cols).to_dict(orient="records")):
            rec = json_safe(row)
            rec["K"] = list(self.points[i].gain)
            if runs is not None and i in runs.rows:
                rec["tfe"] = rec["tfe_time_domain"]
                rec["travel"] = rec["travel_max_time_domain_m"]
            else:
                rec["tfe"] = rec["tfe_stationary"]
                rec["travel"] = None
            points.append(rec)
        return {
            "design": self.design,
            "controller": "LQ full-information state feedback (docs/science.md §6)",
            "bandwidth_hz": self.bandwidth_hz,
            "r_per_kg2": self.r,
            "weighting": self.weighting,
            "anchors": self.anchors,
            "travel_kind": "max (time domain), rms (stationary)",
            "time_domain": None
            if runs is None
            else {"seed": runs.seed, "duration_s": runs.duration, "fs_hz": runs.fs},
            "shaping_filter": self.plant.shaping.to_json(),
            "state_labels": list(self.state_labels),
            "points": points,
        }


def lq_curve(
    plant: AugmentedPlant,
    name: str,
    weights: Sequence[float] | np.ndarray = DEFAULT_WEIGHTS,
    r: float = DEFAULT_R,
) -> LqCurve:
    """The LQ trade-off curve on an augmented plant over a sweep of the travel weight ρ.

    Parameters
    ----------
    plant : AugmentedPlant
        The augmented plant with an actuator (:func:`workbench.stationary.augmented_plant`
        of a design and the shaping filter fitted to its excitation,
        :meth:`workbench.studies.Design.shaping_filter`); its force lag's f_c is the
        curve's ``bandwidth_hz``.
    name : str
        Name of the design study (the curve's ``design``).
    weights : sequence of float
        ρ values, s⁻⁴ (positive; default :data:`DEFAULT_WEIGHTS`).
    r : float
        Control weight, kg⁻² (default :data:`DEFAULT_R`).

    Returns
    -------
    LqCurve

    Raises
    ------
    InputError
        Bad weights, a non-positive r, or a passive plant (no actuator).
    SolverError
        If a Riccati equation has no stabilising solution.
    """
    w = np.atleast_1d(np.asarray(weights, dtype=float))
    if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InputError(f"weights = {weights!r}: expected positive, finite values in s^-4")
    r = _check_weight(r, "r")
    points = tuple(lq_point(plant, float(rho), r) for rho in w)
    return LqCurve(
        design=name,
        points=points,
        bandwidth_hz=float(plant.bandwidth_hz),
        r=r,
        weighting=plant.weighting,
        anchors=plant.anchors,
        state_labels=plant.state_labels,
        plant=plant,
    )
