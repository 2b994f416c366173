"""The walk over ε: one ε-constraint tracer for the nominal and the robust front (paper §5.2).

The two anchors come first (docs/science.md §6): No. 1, the least travel reachable, then
refined to the least objective at that travel; No. N, the least objective with the travel
at the limit. ε is then spread evenly between their travels, each point warm-started from
both neighbours, with fresh seeded random starts where the warm starts fail or end worse
than the previous point (which, feasible at this ε too, is reported again if nothing beats
it). Where the problem asks for it (``branch_starts``, the nominal front), each point is
solved from the previous one first and the start from No. N and the random starts are
spent only where the front may branch (:meth:`EpsilonTracer._where_it_branches`); a point
that repeats a neighbour's parameters is checked by the problem
(:meth:`TracedProblem.check_repeat`). The problem walked over is any :class:`TracedProblem`:
:class:`workbench.pareto.ParetoProblem` (the nominal front) and
:class:`workbench.robust.RobustProblem` (one front over occupant scenarios).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from workbench.errors import InputError
from workbench.pareto.settings import TRAVEL_TOL

__all__ = ["TracedProblem", "TracerDefaults", "EpsilonTracer", "Finished"]

#: (point number, ε (m), answer or ``None``, Ipopt iterations, start time (s)) -> a point.
Record = Callable[[int, float, Any, int, float], Any]


class TracedProblem(Protocol):
    """What the tracer asks of a problem; its answers have ``travel`` (m).

    Attributes
    ----------
    last_gap
        The KS gap (m) the last :meth:`solve_at` answer came from, or ``None``.
    """

    last_gap: float | None

    def reset(self) -> None:
        """Forget what earlier solves left behind (the KS gap)."""
        ...

    def corner_starts(self) -> list[np.ndarray]:
        """Scaled starts at the box's corners kept for No. 1 (may be empty)."""
        ...

    def random_starts(self, count: int, rng: np.random.Generator) -> list[np.ndarray]:
        """Seeded random scaled starts.

        Parameters
        ----------
        count : int
            Starts wanted.
        rng : numpy.random.Generator
            The trace's random generator.
        """
        ...

    def solve_at(
        self,
        eps: float,
        starts: list[np.ndarray],
        least_travel: bool = False,
        gaps: list[float | None] | None = None,
    ) -> tuple[Any, int]:
        """The best exact answer over ``starts`` at ε (or ``None``) and the iterations.

        Parameters
        ----------
        eps : float
            Travel bound ε, m.
        starts : list of numpy.ndarray
            Scaled starts.
        least_travel : bool
            Solve for the least travel (anchor No. 1).
        gaps : list, optional
            The KS gap (m) each start brings, parallel to ``starts``.
        """
        ...

    def start_of(self, answer: Any) -> np.ndarray:
        """The scaled variables of an answer, as a start.

        Parameters
        ----------
        answer : object
            An answer of :meth:`solve_at`.
        """
        ...

    def objective_of(self, answer: Any) -> float:
        """The objective of an answer.

        Parameters
        ----------
        answer : object
            An answer of :meth:`solve_at`.
        """
        ...

    def refine_fallback(self, first: Any) -> Any:
        """No. 1 where its refine found nothing better (e.g. polished; else ``first``).

        Parameters
        ----------
        first : object
            The least-travel answer.
        """
        ...

    def limit_starts(self) -> tuple[list[np.ndarray], int]:
        """Extra starts of No. N (after the random ones and No. 1) and their iterations."""
        ...

    def after_limit(self, last: Any, n: int) -> None:
        """Called once No. N is solved (e.g. to warn about the KS gap).

        Parameters
        ----------
        last : object or None
            No. N's answer.
        n : int
            Its point number.
        """
        ...

    def begin_point(self, no: int, eps: float) -> None:
        """Called as the solve of a point begins (for progress inside it).

        Parameters
        ----------
        no : int
            Point number.
        eps : float
            Its travel bound ε, m (NaN for No. 1 before its travel is known).
        """
        ...

    def trace_state(self) -> dict[str, Any]:
        """What the problem carries from one point to the next (JSON), to resume."""
        ...

    def check_repeat(
        self, no: int, eps: float, answer: Any, neighbours: dict[int, Any]
    ) -> tuple[Any, dict[str, Any] | None, int]:
        """A point that repeats a neighbour's parameters, checked (and maybe solved again).

        Parameters
        ----------
        no : int
            Point number.
        eps : float
            Its travel bound ε, m.
        answer : object
            Its answer.
        neighbours : dict
            ``{point number: answer}`` of the neighbours it was warm-started from.

        Returns
        -------
        answer, info, iterations
            The answer kept, what the check did (``None``: nothing) and its iterations.
        """
        ...

    def restore_state(self, state: dict[str, Any]) -> None:
        """Take back what :meth:`trace_state` gave (a resumed trace).

        Parameters
        ----------
        state : dict
            What :meth:`trace_state` returned after the last finished point.
        """
        ...


#: A warm-started answer above the chord between its neighbours by more than this
#: fraction of TFE: the front may branch there (:meth:`EpsilonTracer._where_it_branches`).
BRANCH_GAIN = 2e-3
#: Two warm-started answers farther apart than this (max-norm, scaled ξ) disagree.
BRANCH_DISTANCE = 1e-2


def _chord(prev: Any, last: Any, travel: float, obj: Callable[[Any], float]) -> float:
    """The objective on the chord from ``prev`` to ``last`` at ``travel`` (m)."""
    span = last.travel - prev.travel
    if not span > 0:
        return math.inf
    return obj(prev) + (obj(last) - obj(prev)) * (travel - prev.travel) / span


@dataclass(frozen=True)
class Finished:
    """A finished point as the tracer carries it on (what a resumed trace restores).

    Attributes
    ----------
    point
        The point (what ``record`` made of the answer).
    answer
        The problem's answer (``None``: none; or not needed to walk on).
    gap
        The KS gap (m) the tracer carries with the point, or ``None``.
    rng
        The random generator's state after the point (``bit_generator.state``).
    state
        The problem's :meth:`TracedProblem.trace_state` after the point.
    """

    point: Any
    answer: Any
    gap: float | None
    rng: dict[str, Any]
    state: dict[str, Any]


class TracerDefaults:
    """The hooks of :class:`TracedProblem` a problem may leave as they are.

    No corner starts, no fall-back for No. 1, no extra starts for No. N, nothing to
    report after it, no KS gap brought along, no progress inside a point, nothing carried
    from point to point.

    Attributes
    ----------
    inside
        The progress inside a point (:class:`workbench.pareto.progress.PointProgress`),
        or ``None``.
    carried
        Names of the attributes the problem carries from one point to the next (a
        resumed trace sets them back, :meth:`restore_state`).
    branch_starts
        Walk each point from the previous one and spend the start from No. N and the
        random starts only where the front may branch
        (:meth:`EpsilonTracer._where_it_branches`); ``False``: both warm starts at
        every point, random starts where both fail.
    """

    last_gap: float | None = None
    inside: Any = None
    carried: tuple[str, ...] = ()
    branch_starts: bool = False

    def corner_starts(self) -> list[np.ndarray]:
        """No corner starts.

        Returns
        -------
        list
            Empty.
        """
        return []

    def refine_fallback(self, first: Any) -> Any:
        """No. 1 unchanged where its refine found nothing better.

        Parameters
        ----------
        first : object
            The least-travel answer.

        Returns
        -------
        object
            ``first``.
        """
        return first

    def limit_starts(self) -> tuple[list[np.ndarray], int]:
        """No extra starts for No. N.

        Returns
        -------
        starts, iterations
            ``[]`` and 0.
        """
        return [], 0

    def after_limit(self, last: Any, n: int) -> None:
        """Nothing to report once No. N is solved.

        Parameters
        ----------
        last : object or None
            No. N's answer.
        n : int
            Its point number.
        """

    def begin_point(self, no: int, eps: float) -> None:
        """The progress inside a point starts over (where the problem keeps one, ``inside``).

        Parameters
        ----------
        no : int
            Point number.
        eps : float
            Its travel bound ε, m.
        """
        if self.inside is not None:
            self.inside.begin(no, eps)

    def check_repeat(
        self, no: int, eps: float, answer: Any, neighbours: dict[int, Any]
    ) -> tuple[Any, dict[str, Any] | None, int]:
        """No check of a point that repeats its neighbour: the answer as it is.

        Parameters
        ----------
        no : int
            Point number.
        eps : float
            Its travel bound ε, m.
        answer : object
            Its answer.
        neighbours : dict
            ``{point number: answer}`` of its neighbours.

        Returns
        -------
        answer, info, iterations
            ``answer``, ``None`` and 0.
        """
        return answer, None, 0

    def trace_state(self) -> dict[str, Any]:
        """The attributes :attr:`carried` names, as they are.

        Returns
        -------
        dict
            ``{name: value}`` (JSON values).
        """
        return {name: getattr(self, name) for name in self.carried}

    def restore_state(self, state: dict[str, Any]) -> None:
        """The attributes :attr:`carried` names, set back.

        Parameters
        ----------
        state : dict
            What :meth:`trace_state` returned.
        """
        for name in self.carried:
            if name in state:  # a points file written before the name was carried
                setattr(self, name, state[name])


@dataclass
class EpsilonTracer:
    """The walk over ε of one problem.

    Attributes
    ----------
    problem
        The problem (:class:`TracedProblem`).
    travel_limit
        The design's travel limit, m (No. N's ε).
    points
        Points of the front, both anchors included.
    starts
        Random starts per anchor and per fall-back.
    seed
        Seed of the random starts.
    record
        Makes a point of an answer (and reports it): see :data:`Record`.
    failed
        Point number -> the point of an ε range that failed (an anchor failed).
    retry_on_tie
        Fresh random starts also where the warm-started answer only ties with the
        previous point (the robust front), not only where it is worse (the nominal one).
    finished
        Called with each point as it is finished (:class:`Finished`), e.g. to write it.
    resumed
        The points an earlier trace finished, in the order it finished them (No. 1,
        No. N, No. 2 …): :meth:`trace` walks on after them as it would have walked on
        then (their answers, gaps, the generator's and the problem's state).
    """

    problem: TracedProblem
    travel_limit: float
    points: int
    starts: int
    seed: int
    record: Record
    failed: Callable[[int], Any]
    retry_on_tie: bool = False
    finished: Callable[[Finished], None] | None = None
    resumed: list[Finished] = field(default_factory=list)

    def _done(self, point: Any, answer: Any, gap: float | None, rng: np.random.Generator) -> Any:
        """Hand a finished point to :attr:`finished`; the point."""
        if self.finished is not None:
            state = self.problem.trace_state()
            self.finished(Finished(point, answer, gap, rng.bit_generator.state, state))
        return point

    def trace(self) -> list[Any]:
        """Both anchors, then ε spread between them (warm-started).

        Returns
        -------
        list
            The points, No. 1 to N.
        """
        pb, n, L = self.problem, self.points, self.travel_limit
        pb.reset()
        rng = np.random.default_rng(self.seed)
        done = list(self.resumed)
        if len(done) > n:
            raise InputError(f"resume: {len(done)} finished points for a front of {n}")
        if done:  # walk on as the trace that finished them would have
            rng.bit_generator.state = done[-1].rng
            pb.restore_state(done[-1].state)
        if done:
            first, gap_first, fp1 = done[0].answer, done[0].gap, done[0].point
        else:
            t0 = time.perf_counter()
            pb.begin_point(1, math.nan)
            first, it1, gap_first = self._first(rng)
            fp1 = self.record(1, first.travel if first is not None else math.nan, first, it1, t0)
            self._done(fp1, first, gap_first, rng)
        if len(done) > 1:
            last, gap_last, fpn = done[1].answer, done[1].gap, done[1].point
        else:
            t0 = time.perf_counter()
            pb.begin_point(n, L)
            starts_last = pb.random_starts(self.starts, rng)
            if first is not None:
                starts_last.append(pb.start_of(first))
            extra, it_extra = pb.limit_starts()
            last, itn = pb.solve_at(L, starts_last + extra)
            gap_last = pb.last_gap
            fpn = self.record(n, L, last, itn + it_extra, t0)
            pb.after_limit(last, n)
            self._done(fpn, last, gap_last, rng)
        points = [fp1]
        if first is not None and last is not None:
            points += self._sweep(first, gap_first, last, gap_last, rng, done[2:])
        else:  # without both anchors there is no ε range to sweep
            points += [self.failed(j) for j in range(2, n)]
        points.append(fpn)
        return points

    def _first(self, rng: np.random.Generator) -> tuple[Any, int, float | None]:
        """No. 1, its iterations and the KS gap it came from (``None``: not a refine)."""
        pb = self.problem
        # No. 1 also starts from the corners of the box (the nominal front: least travel
        # lies there for every element, the most negative k1).
        corners = pb.corner_starts()
        first, it1 = pb.solve_at(
            self.travel_limit, corners + pb.random_starts(self.starts, rng), True
        )
        refined = False
        if first is not None:
            # No. 1 is a point of the front, not only the least travel: among the gains
            # that reach it (travel is flat near its minimum) the least objective, solved
            # as the ε-point at ε = that travel (+ TRAVEL_TOL / 2: within 0.1 % of it)
            # from the least-travel answer and the corners.
            again, it_r = pb.solve_at(
                first.travel * (1 + TRAVEL_TOL / 2), [pb.start_of(first), *corners]
            )
            it1 += it_r
            if again is not None and pb.objective_of(again) < pb.objective_of(first):
                first, refined = again, True
            else:
                first = pb.refine_fallback(first)
        return first, it1, (pb.last_gap if refined else None)

    def _sweep(
        self,
        first: Any,
        gap_first: float | None,
        last: Any,
        gap_last: float | None,
        rng: np.random.Generator,
        done: list[Finished] | None = None,
    ) -> list[Any]:
        """Points No. 2 … N − 1: ε spread between the anchors' travels (after ``done``)."""
        pb, n = self.problem, self.points
        points = []
        prev, gap_prev = first, gap_first
        done = done or []
        # No. N may stop short of the limit when the least objective needs less travel
        # than allowed (a semi-active seat).
        eps_top = min(last.travel, self.travel_limit)
        for j, eps in enumerate(np.linspace(first.travel, eps_top, self.points)[1:-1], 2):
            if j - 2 < len(done):  # finished by the trace resumed; the last is warm-started from
                points.append(done[j - 2].point)
                prev, gap_prev = done[j - 2].answer, done[j - 2].gap
                continue
            t0 = time.perf_counter()
            pb.begin_point(j, float(eps))
            if pb.branch_starts:
                res, gap, it, branch = self._where_it_branches(
                    float(eps), prev, gap_prev, last, gap_last, rng
                )
            else:
                (res, gap, it), branch = (
                    self._both_warm(float(eps), prev, gap_prev, last, gap_last, rng),
                    None,
                )
            # A point on its neighbour's parameters is checked on the exact model near it
            # (workbench.pareto.repeat): solved again where a sample within ε beats it.
            res, repeat, it3 = pb.check_repeat(j, float(eps), res, {j - 1: prev, n: last})
            if repeat is not None:
                it, gap = it + it3, pb.last_gap
            point = self.record(j, float(eps), res, it, t0)
            if repeat is not None:
                point = replace(point, resolved_repeat=repeat)
            if branch is not None:
                point = replace(point, branch=branch)
            points.append(self._done(point, res, gap, rng))
            prev, gap_prev = res, gap
        return points

    def _both_warm(
        self, eps: float, prev: Any, gap_prev: Any, last: Any, gap_last: Any, rng: Any
    ) -> tuple[Any, float | None, int]:
        """A point from both neighbours, random starts where both fail: answer, gap, its."""
        pb, obj = self.problem, self.problem.objective_of
        # Warm starts from both neighbours, each with the KS gap of its own point;
        # fresh random starts if both fail or end worse than the previous point,
        # which is feasible here too (its travel is below this ε). If they all do,
        # that point is the best known answer at this ε and is reported again (a
        # local optimum of the NLP does not replace a better known one).
        starts = [pb.start_of(prev), pb.start_of(last)]
        res, it = pb.solve_at(eps, starts, gaps=[gap_prev, gap_last])
        gap = pb.last_gap
        if res is None or (obj(res) >= obj(prev) if self.retry_on_tie else obj(res) > obj(prev)):
            res, gap, it = self._random(eps, res, gap, it, prev, gap_prev, rng)
        return res, gap, it

    def _random(
        self, eps: float, res: Any, gap: Any, it: int, prev: Any, gap_prev: Any, rng: Any
    ) -> tuple[Any, float | None, int]:
        """Fresh random starts beside ``res``; the best, or ``prev`` where all end worse."""
        pb, obj = self.problem, self.problem.objective_of
        again, it2 = pb.solve_at(eps, pb.random_starts(self.starts, rng))
        it += it2
        if again is not None and (res is None or obj(again) < obj(res)):
            res, gap = again, pb.last_gap
        if res is None or obj(res) > obj(prev):
            res, gap = prev, gap_prev
        return res, gap, it

    def _where_it_branches(
        self, eps: float, prev: Any, gap_prev: Any, last: Any, gap_last: Any, rng: Any
    ) -> tuple[Any, float | None, int, str]:
        """A point continued from the previous one; more starts only where it may branch.

        The warm start from the previous point comes first. The front may branch there
        when that answer fails, ends worse than the previous point, or lies above the
        chord between the previous point and No. N by more than ``BRANCH_GAIN`` (on a
        convex front every point lies below it): then the warm start from No. N is
        solved too, and fresh random starts where the better of the two still fails or
        ends worse, or where the two disagree (two branches) and the better still lies
        above the chord (a concave stretch of the front alone, the semi-active seat's
        fall into No. N, spends none). The answers are polished once, the best of
        them (as where both warm starts are solved together); the problem's
        ``solve_at`` takes ``polish`` and it has ``polish`` (:class:`workbench.pareto.
        ParetoProblem`).

        Returns
        -------
        answer, gap, iterations, branch
            ``branch``: ``"none"`` (one warm start), ``"failed"``, ``"worse"``,
            ``"above_chord"`` (why the start from No. N was solved), with ``"+split"``
            where the two answers disagree (scaled ξ farther apart than
            ``BRANCH_DISTANCE``) and ``"+random"`` where random starts were spent.
        """
        pb, obj = self.problem, self.problem.objective_of
        res, it = pb.solve_at(eps, [pb.start_of(prev)], gaps=[gap_prev], polish=False)
        gap = pb.last_gap

        def suspect(a: Any) -> str:
            if a is None:
                return "failed"
            if obj(a) >= obj(prev) if self.retry_on_tie else obj(a) > obj(prev):
                return "worse"
            if obj(a) > _chord(prev, last, a.travel, obj) * (1 + BRANCH_GAIN):
                return "above_chord"
            return ""

        branch = suspect(res)
        if not branch:
            return pb.polish(res, eps), gap, it, "none"
        other, it2 = pb.solve_at(eps, [pb.start_of(last)], gaps=[gap_last], polish=False)
        it += it2
        if res is not None and other is not None:
            d = float(np.max(np.abs(pb.start_of(res) - pb.start_of(other))))
            branch += "+split" if d > BRANCH_DISTANCE else ""
        if other is not None and (res is None or obj(other) < obj(res)):
            res, gap = other, pb.last_gap
        if res is not None:
            res = pb.polish(res, eps)
        still = suspect(res)
        if still in ("failed", "worse") or (still and branch.endswith("+split")):
            res, gap, it = self._random(eps, res, gap, it, prev, gap_prev, rng)
            branch += "+random"
        return res, gap, it, branch

    def at_epsilons(self, epsilons: list[float]) -> list[Any]:
        """The NLP at each given ε, in the given order (``workbench pareto --epsilon``).

        Each from the corners, seeded random starts and the previous point. Each point
        is handed to :attr:`finished` as it is finished; with :attr:`resumed`, the run
        walks on after those points (their generator's and problem's state, the last
        answer).

        Parameters
        ----------
        epsilons : list of float
            Travel limits ε, m.

        Returns
        -------
        list
            One point per ε.
        """
        pb = self.problem
        pb.reset()
        rng = np.random.default_rng(self.seed)
        eps_list = [float(e) for e in epsilons]
        bad = [e for e in eps_list if not (math.isfinite(e) and e > 0)]
        if not eps_list or bad:
            raise InputError(f"--epsilon: {bad or 'none'}; expected travel limits > 0 in m")
        done = list(self.resumed)
        if len(done) > len(eps_list):
            raise InputError(f"resume: {len(done)} finished points for {len(eps_list)} ε")
        corners = pb.corner_starts()
        points, prev = [d.point for d in done], None
        if done:  # walk on as the run that finished them would have
            rng.bit_generator.state = done[-1].rng
            pb.restore_state(done[-1].state)
            prev = next((d.answer for d in reversed(done) if d.answer is not None), None)
        for no, eps in enumerate(eps_list[len(done) :], len(done) + 1):
            t0 = time.perf_counter()
            pb.begin_point(no, eps)
            starts = corners + pb.random_starts(self.starts, rng)
            if prev is not None:
                starts.insert(0, pb.start_of(prev))
            res, it = pb.solve_at(eps, starts)
            if res is not None:
                prev = res
            points.append(self._done(self.record(no, eps, res, it, t0), res, pb.last_gap, rng))
        return points
