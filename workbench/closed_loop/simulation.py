"""A simulated record of one axis and its metrics (:class:`Simulation`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from workbench import metrics
from workbench.errors import InputError

__all__ = ["Simulation"]


@dataclass(frozen=True)
class Simulation:
    """A simulated record of one axis and its metrics (SI units).

    Attributes
    ----------
    t
        Time, s.
    qs, qs_dot, base_acc
        Base displacement (m), velocity (m/s) and acceleration (m/s²).
    seat_acc
        Acceleration of mass 1, q̈_1 (m/s²).
    deflection
        Suspension deflection q_1 − q_s (m).
    q1_dot
        Velocity of mass 1 (m/s).
    force
        Force on mass 1 from the control element and the buffers (N).
    weighted_seat, weighted_base
        Frequency-weighted seat and base accelerations (m/s²).
    fs
        Sample rate, Hz.
    transient
        Initial time excluded from every metric, s.
    weighting
        ISO 2631-1 weighting used (``"Wd"``, ``"Wk"``, …).
    travel_limit
        The design's travel limit, m (``None`` without end stops).
    anchors
        Where the body's links to immovable parts hang (``"inertial"`` or ``"cab"``).
    system
        ``"passive"``, ``"semi-active"``, … .
    """

    t: np.ndarray
    qs: np.ndarray
    qs_dot: np.ndarray
    base_acc: np.ndarray
    seat_acc: np.ndarray
    deflection: np.ndarray
    q1_dot: np.ndarray
    force: np.ndarray
    weighted_seat: np.ndarray
    weighted_base: np.ndarray
    fs: float
    transient: float
    weighting: str
    travel_limit: float | None = None
    anchors: str = "inertial"
    system: str = "passive"
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def from_outputs(
        cls,
        out: np.ndarray,
        names: tuple[str, ...],
        qs: np.ndarray,
        qs_dot: np.ndarray,
        base_acc: np.ndarray,
        **fields,
    ) -> Simulation:
        """The record from the rows of a loop's simulator.

        Parameters
        ----------
        out
            The simulator's output rows, one column per sample: seat acceleration,
            deflection, q̇1, force, weighted seat acceleration, desired force, then the
            extra channels (:attr:`workbench.closed_loop.ClosedLoop.output_names`).
        names
            Names of the rows; rows from the seventh on go to :attr:`extra`.
        qs, qs_dot, base_acc
            Base displacement (m), velocity (m/s) and acceleration (m/s²).
        **fields
            The other fields: ``weighted_base``, ``fs``, ``transient``, ``weighting``,
            ``travel_limit``, ``anchors``, ``system``.
        """
        extra = {f"{names[i]}": out[i] for i in range(6, len(names))}
        extra["force_desired_N"] = out[5]
        return cls(
            t=np.arange(np.asarray(qs).size) / fields["fs"],
            qs=np.asarray(qs, dtype=float),
            qs_dot=np.asarray(qs_dot, dtype=float),
            base_acc=np.asarray(base_acc, dtype=float),
            seat_acc=out[0],
            deflection=out[1],
            q1_dot=out[2],
            force=out[3],
            weighted_seat=out[4],
            extra=extra,
            **fields,
        )

    def _steady(self, x: np.ndarray) -> np.ndarray:
        return x[int(round(self.transient * self.fs)) :]

    @property
    def tfe(self) -> float:
        """Frequency-weighted transmissibility factor a_w(seat) / a_w(base) (docs/science.md §3)."""
        ws, wb = self._steady(self.weighted_seat), self._steady(self.weighted_base)
        return float(np.sqrt(np.mean(ws**2) / np.mean(wb**2)))

    @property
    def travel(self) -> metrics.TravelStats:
        """Suspension travel statistics of q_1 − q_s after the transient, m."""
        return metrics.travel_stats(self.deflection, fs=self.fs, transient=self.transient)

    @property
    def end_stop_contacts(self) -> int:
        """Number of times the seat entered a buffer (after the transient)."""
        if self.travel_limit is None:
            return 0
        inside = np.abs(self._steady(self.deflection)) > self.travel_limit
        return int(np.count_nonzero(inside[1:] & ~inside[:-1]) + int(inside[0]))

    def summary(self, travel_kind: str = "max") -> dict[str, float | int | str]:
        """The metrics as a flat dict (lengths in m, accelerations in m/s²).

        Parameters
        ----------
        travel_kind
            Which travel is reported as ``travel``: ``max``, ``peak_to_peak`` or ``rms``.
        """
        tr = self.travel
        kinds = {"max": tr.max, "peak_to_peak": tr.peak_to_peak, "rms": tr.rms}
        if travel_kind not in kinds:
            raise InputError(f"travel kind {travel_kind!r} is not one of {sorted(kinds)}")
        aw_seat = float(np.sqrt(np.mean(self._steady(self.weighted_seat) ** 2)))
        aw_base = float(np.sqrt(np.mean(self._steady(self.weighted_base) ** 2)))
        iso = metrics.iso_picture(
            self.seat_acc, self.base_acc, self.fs, self.weighting, self.transient
        )
        return {
            "system": self.system,
            "tfe": self.tfe,
            "travel": kinds[travel_kind],
            "travel_kind": travel_kind,
            "travel_max": tr.max,
            "travel_peak_to_peak": tr.peak_to_peak,
            "travel_rms": tr.rms,
            "aw_seat": aw_seat,
            "aw_base": aw_base,
            "vdv_seat": metrics.vdv(self.seat_acc, self.fs, self.weighting, self.transient),
            "end_stop_contacts": self.end_stop_contacts,
            "weighting": self.weighting,
            "anchors": self.anchors,
            "transient": self.transient,
            "fs": self.fs,
        } | {k: v for k, v in iso.items() if k != "aw_seat"}

    def head(self, n: int) -> Simulation:
        """The first ``n`` samples (every series cut; the metrics then see only those).

        Parameters
        ----------
        n
            Number of samples kept from the start.
        """
        from dataclasses import replace

        cut = {
            name: getattr(self, name)[:n]
            for name in (
                "t",
                "qs",
                "qs_dot",
                "base_acc",
                "seat_acc",
                "deflection",
                "q1_dot",
                "force",
                "weighted_seat",
                "weighted_base",
            )
        }
        return replace(self, extra={k: v[:n] for k, v in self.extra.items()}, **cut)

    def to_frame(self) -> pd.DataFrame:
        """The time series as a table (SI units in the column names)."""
        cols = {
            "t_s": self.t,
            "qs_m": self.qs,
            "qs_dot_m_per_s": self.qs_dot,
            "base_acc_m_per_s2": self.base_acc,
            "seat_acc_m_per_s2": self.seat_acc,
            "deflection_m": self.deflection,
            "q1_dot_m_per_s": self.q1_dot,
            "force_N": self.force,
            "weighted_seat_m_per_s2": self.weighted_seat,
            "weighted_base_m_per_s2": self.weighted_base,
        }
        cols |= self.extra
        return pd.DataFrame(cols)
