"""The window of a record the limit of performance is solved on.

The window is the first ``length`` seconds of the design's record, started from the
loop's state at rest (:meth:`workbench.closed_loop.ClosedLoop.initial_state`), with the
same warm-up (``[excitation] transient``) excluded from every metric: a controller
simulated on the same first seconds of the record has its TFE and travel on the same
footing (docs/science.md §12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InputError
from workbench.weighting import apply_weighting

__all__ = ["RecordWindow"]


@dataclass(frozen=True)
class RecordWindow:
    """The base motion over the window, with the metrics' conventions.

    Attributes
    ----------
    qs, qs_dot, base_acc
        Base displacement (m), velocity (m/s), acceleration (m/s²), n samples.
    fs
        Sample rate, Hz.
    transient
        Warm-up excluded from TFE and travel, s.
    weighting
        The ISO 2631-1 weighting of the axis (e.g. ``Wd``).
    weights
        (n,) each sample's share in TFE, or ``None``: 1 after the warm-up, 0 in it. A
        segment's shares ramp across its overlaps (:mod:`workbench.limit.segments`).
    """

    qs: np.ndarray
    qs_dot: np.ndarray
    base_acc: np.ndarray
    fs: float
    transient: float
    weighting: str
    weights: np.ndarray | None = None

    @classmethod
    def of_record(
        cls,
        qs: np.ndarray,
        qs_dot: np.ndarray,
        base_acc: np.ndarray,
        fs: float,
        transient: float,
        weighting: str,
        length: float | None = None,
    ) -> RecordWindow:
        """The first ``length`` s of a record (all of it for ``None``).

        Parameters
        ----------
        qs, qs_dot, base_acc
            The record's base displacement (m), velocity (m/s) and acceleration (m/s²).
        fs
            Sample rate, Hz.
        transient
            Warm-up excluded from the metrics, s.
        weighting
            The weighting's name.
        length
            Window length, s: longer than the transient, not longer than the record.
        """
        n_all = int(np.asarray(qs).size)
        record_s = n_all / fs
        if length is None:
            n = n_all
        else:
            if not (np.isfinite(length) and length > 0):
                raise InputError(f"--window {length!r} s: expected a positive length in s")
            if length > record_s + 0.5 / fs:
                raise InputError(
                    f"--window {length:g} s is longer than the record ({record_s:g} s)"
                )
            n = min(n_all, int(round(length * fs)))
        i0 = int(round(transient * fs))
        if n - i0 < 2:
            raise InputError(
                f"--window {n / fs:g} s leaves nothing after the {transient:g} s warm-up "
                "([excitation] transient); give a longer window"
            )
        cut = slice(0, n)
        return cls(
            np.asarray(qs, float)[cut].copy(),
            np.asarray(qs_dot, float)[cut].copy(),
            np.asarray(base_acc, float)[cut].copy(),
            float(fs),
            float(transient),
            weighting,
        )

    def part(self, lo: int, hi: int, weights: np.ndarray, lead: int = 0) -> RecordWindow:
        """Samples ``lo`` … ``hi − 1`` of this window with their shares in TFE.

        Parameters
        ----------
        lo, hi
            The part's first sample and one past its last (indices into this window).
        weights
            (hi − lo,) each sample's share in TFE, in [0, 1].
        lead
            The part's warm-up, samples (:attr:`first`): the head of a record.
        """
        if not (0 <= lo < hi <= self.n):
            raise InputError(f"window part [{lo}, {hi}) is not inside the {self.n} samples")
        cut = slice(int(lo), int(hi))
        return RecordWindow(
            self.qs[cut].copy(),
            self.qs_dot[cut].copy(),
            self.base_acc[cut].copy(),
            self.fs,
            int(lead) / self.fs,
            self.weighting,
            np.asarray(weights, float).copy(),
        )

    @property
    def n(self) -> int:
        """Samples in the window."""
        return int(self.qs.size)

    @property
    def length(self) -> float:
        """Window length, s."""
        return self.n / self.fs

    @property
    def first(self) -> int:
        """First evaluated sample (after the warm-up)."""
        return int(round(self.transient * self.fs))

    @property
    def shares(self) -> np.ndarray:
        """(n,) each sample's share in TFE: :attr:`weights`, or 1 from :attr:`first` on."""
        if self.weights is not None:
            return self.weights
        return (np.arange(self.n) >= self.first).astype(float)

    @property
    def counted(self) -> float:
        """The samples counted in TFE (the sum of :attr:`shares`)."""
        return float(self.shares.sum())

    @property
    def w(self) -> np.ndarray:
        """(n, 2): [q_s, q̇_s] per sample."""
        return np.column_stack([self.qs, self.qs_dot])

    @property
    def aw_base(self) -> float:
        """Weighted rms base acceleration over the counted part, m/s² (as the loop)."""
        aw = apply_weighting(self.base_acc, self.fs, self.weighting)
        return float(np.sqrt(np.sum(self.shares * aw**2) / self.counted))
