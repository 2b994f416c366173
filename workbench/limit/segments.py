"""The bound on a long record as a sum of segments: memory of one segment, a valid bound.

The whole-record problem's objective is a sum over its evaluated samples. Split them
among overlapping segments with shares that add up to one on every sample: segment j
covers [a_j − h, b_j + h), its share ramps linearly from 0 to 1 over [a_j − h, a_j + h),
is 1 up to b_j − h and ramps back to 0 over [b_j − h, b_j + h), where segment j + 1
ramps up (the head counts fully from the record's warm-up, the last to the record's
end). Each segment is the same QP with its initial state, the weighting filter's state
and the inputs held before its first command all free, |q1 − qs| ≤ ε on every sample
(each is evaluated in the whole record), and its objective the share-weighted sum of
squares. The head starts at rest from the record's first sample, as the single window
does. The whole record's optimum, cut to segment j, is feasible for it, so each
segment's optimum is at most that trajectory's share of the cost and

    Σ_j min_j  ≤  min Σ_j  ⇒  TFE_seg = sqrt(Σ_j S_j / N) / a_w,base ≤ TFE_whole

(S_j segment j's least share-weighted sum of squares of the weighted seat acceleration,
N the evaluated samples, a_w,base the whole record's): a bound of the whole record. The
shares matter: with the overlaps left uncounted a segment spends them freely to set up
its counted part, and the gap does not close however long they are; counted by shares,
it closes as h grows (docs/science.md §12, measured in benchmarks/README.md). Segments
are independent QPs, solved one after another or by worker processes
(:func:`workbench.limit.parallel.solve_tasks`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from workbench.errors import InputError
from workbench.limit.parallel import solve_tasks
from workbench.limit.problem import LinearLimit
from workbench.limit.result import LimitPoint
from workbench.limit.window import RecordWindow

__all__ = ["SegmentedLimit", "segment_parts", "check_lengths"]

#: Builds a segment's QP on a part of the record (``free_start`` for all but the head).
Build = Callable[[RecordWindow, bool], LinearLimit]


def check_lengths(segment: float, overlap: float) -> None:
    """Refuse a segment length that is not positive or an overlap below 0 s, by name.

    Parameters
    ----------
    segment
        Counted length of a segment, s.
    overlap
        Pre-roll, s.
    """
    if not (np.isfinite(segment) and segment > 0):
        raise InputError(f"--segment {segment!r} s: expected a positive length")
    if not (np.isfinite(overlap) and overlap >= 0):
        raise InputError(f"--overlap {overlap!r} s: expected a length of at least 0 s")


def segment_parts(first: int, n: int, segment: int, overlap: int, divisor: int) -> tuple[list, int]:
    """The segments as (lo, hi, shares, lead): samples [lo, hi), their shares in TFE and
    the warm-up (the head's ``first``, else 0); and the overlap h used, samples.

    The boundaries b_j are whole controller periods (``divisor`` plant samples), so that
    every segment's commands fall on the record's own grid; the overlap is cut to half the
    shortest segment.

    Parameters
    ----------
    first
        The record's first evaluated sample (after the warm-up).
    n
        Samples in the record.
    segment
        Samples per segment (about).
    overlap
        h: samples on either side of a boundary over which the shares ramp.
    divisor
        Plant samples per controller period.
    """
    if segment < 2 * divisor:
        raise InputError(
            f"--segment of {segment} plant samples: expected at least two controller periods "
            f"({2 * divisor} samples)"
        )
    count = max(1, math.ceil((n - first) / segment))
    inner = [first + round(j * (n - first) / count) for j in range(1, count)]
    edges = [first, *[e - e % divisor for e in inner], n]
    shortest = min(b - a for a, b in zip(edges[:-1], edges[1:], strict=True))
    h = min(int(overlap), shortest // 2)
    h -= h % divisor
    out = []
    for j, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        lo = 0 if j == 0 else a - h
        hi = n if j == count - 1 else b + h
        i = np.arange(lo, hi, dtype=float) + 0.5  # the ramps' value at each sample's middle
        shares = np.ones(hi - lo)
        if h and j > 0:
            shares = np.minimum(shares, np.clip((i - (a - h)) / (2 * h), 0.0, 1.0))
        if h and j < count - 1:
            shares = np.minimum(shares, np.clip((b + h - i) / (2 * h), 0.0, 1.0))
        if j == 0:
            shares[: first - lo] = 0.0
        out.append((lo, hi, shares, first if j == 0 else 0))
    return out, h


class SegmentedLimit:
    """The bound of a record in segments (kind ``bound``): the sum of their optima.

    Parameters
    ----------
    window
        The record (or the part of it the limit is posed on), from rest at its start.
    build
        Builds a segment's QP on a part of ``window``: ``build(part, free_start)``.
    segment
        Counted length of a segment, s.
    overlap
        Overlap on either side of a segment's counted part, s.
    divisor
        Plant samples per controller period.
    workers
        Worker processes for the segments (1: in this process).
    label
        The system, for messages.
    """

    kind = "bound"

    def __init__(
        self,
        window: RecordWindow,
        build: Build,
        segment: float,
        overlap: float,
        divisor: int = 1,
        workers: int = 1,
        label: str = "",
    ) -> None:
        check_lengths(segment, overlap)
        fs = window.fs
        self.window, self.label, self.workers = window, label, int(workers)
        self.bounds, self.overlap_used = segment_parts(
            window.first, window.n, round(segment * fs), round(overlap * fs), int(divisor)
        )
        self.segment_s, self.overlap_s = float(segment), float(overlap)

        self.parts = [
            build(window.part(lo, hi, shares, lead), j > 0)
            for j, (lo, hi, shares, lead) in enumerate(self.bounds)
        ]
        self.aw_base = window.aw_base
        self.evaluated = window.counted

    def tasks(self, epsilon: float) -> list[tuple[LinearLimit, float]]:
        """One QP per segment at travel limit ``epsilon`` (m).

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        """
        return [(p, float(epsilon)) for p in self.parts]

    def combine(self, epsilon: float, points: list[LimitPoint]) -> LimitPoint:
        """The record's bound from its segments' optima (the module's sum).

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        points
            The segments' answers, in order.
        """
        seconds = float(sum(p.seconds for p in points))
        for status in ("infeasible", "failed"):  # one infeasible segment: the record is
            bad = [j for j, p in enumerate(points) if p.status == status]
            if bad:
                msg = f"segment {bad[0] + 1} of {len(points)}: {points[bad[0]].message}"
                return LimitPoint(
                    epsilon, None, None, status, self.kind, "cvxpy-clarabel", seconds, None, msg
                )
        total = 0.0
        for part, pt in zip(self.parts, points, strict=True):
            total += (pt.tfe * part.aw_base) ** 2 * part.window.counted
        tfe = math.sqrt(total / self.evaluated) / self.aw_base
        travel = max(p.travel for p in points)
        msg = (
            f"{len(points)} segments of {self.segment_s:g} s, overlap "
            f"{self.overlap_used / self.window.fs:g} s"
        )
        return LimitPoint(
            epsilon, tfe, travel, "optimal", self.kind, "cvxpy-clarabel", seconds, None, msg
        )

    def solve(self, epsilon: float, solver: str = "cvxpy") -> LimitPoint:
        """The record's bound at travel limit ``epsilon`` (m), by cvxpy.

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        solver
            ``cvxpy`` (the only route for segments).
        """
        if solver != "cvxpy":
            raise InputError(f"limit {self.label}: --segment is solved by cvxpy, not {solver!r}")
        t0 = time.perf_counter()
        pt = self.combine(epsilon, solve_tasks(self.tasks(epsilon), solver, self.workers))
        pt.seconds = time.perf_counter() - t0
        return pt

    def least_travel(self) -> tuple[float, str]:
        """The least travel (m) the input's range holds: the largest of the segments'.

        Each segment's least travel from its free start is at most the record's, and at
        their largest every segment is feasible: the segmented bound's front starts there.
        """
        values = [p.least_travel() for p in self.parts]
        bad = [s for v, s in values if not np.isfinite(v)]
        if bad:
            return float("nan"), bad[0]
        return max(v for v, _ in values), values[0][1]
