"""The non-causal optimal control problem on a window: the limit of performance.

Given the whole window of the record in advance, choose the element's input on the
controller's sample grid (through the loop's hold and delay, :mod:`workbench.limit.
discrete`) to minimise the mean square of the ISO-weighted seat acceleration over the
evaluated samples subject to the input's range and |q1 − qs| ≤ ε on every evaluated
sample (docs/science.md §12). The weighting filter is the workbench's own exact
discretisation (:func:`workbench.weighting.discretize`) run from its zero state on the
sampled seat acceleration, as the loop does, so

    TFE = sqrt(mean_{i ≥ i0} a_w,i²) / a_w,base

is the TFE of :attr:`workbench.closed_loop.Simulation.tfe` on the same window.

:class:`LinearLimit` is the convex problem (a QP): the body, the element's affine
dynamics or the force relaxation, the hold and the filter are linear. Its optimum is a
``bound``. Every problem class has :attr:`kind` and :meth:`solve`; an estimate (the
element's own non-linear model, kind ``estimate``) is another class with the same two.
To keep the model linear the free stroke (``[suspension] travel_limit``) also bounds the
travel during the warm-up: the end-stop buffers never engage.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from workbench.errors import InputError
from workbench.limit.discrete import (
    HoldSchedule,
    SampleMap,
    filter_states,
    hold_schedule,
    sample_map,
)
from workbench.limit.model import LinearModel
from workbench.limit.nlp import solve_nlp
from workbench.limit.qp import least_travel, solve_qp
from workbench.limit.result import FreeStart, LimitPoint
from workbench.limit.transcription import TRANSCRIPTIONS
from workbench.limit.window import RecordWindow
from workbench.timing import LoopTiming
from workbench.weighting import DiscreteWeighting, discretize

__all__ = ["LimitProblem", "LinearLimit", "Trajectory", "FreeStart"]


class LimitProblem(Protocol):
    """What the limit front asks of a problem: :meth:`solve`, and for a front of bounds
    ``tasks(epsilon)`` (the QPs a point needs, each solvable in a worker),
    ``combine(epsilon, answers)`` (the point from their answers) and ``least_travel()``
    (:class:`LinearLimit`, :class:`workbench.limit.segments.SegmentedLimit`)."""

    kind: str

    def solve(self, epsilon: float, solver: str = "cvxpy") -> LimitPoint:
        """The limit at travel limit ``epsilon`` (m) by ``solver``.

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        solver
            The route, e.g. ``cvxpy``.
        """
        ...


@dataclass(frozen=True)
class Trajectory:
    """A window simulated by the exact recursion.

    Attributes
    ----------
    z
        (n, nz) states.
    acc
        (n,) seat acceleration, m/s².
    weighted
        (n,) weighted seat acceleration, m/s².
    deflection
        (n,) q1 − qs, m.
    tfe
        TFE over the evaluated samples (–).
    travel
        Max |q1 − qs| over the evaluated samples, m.
    """

    z: np.ndarray
    acc: np.ndarray
    weighted: np.ndarray
    deflection: np.ndarray
    tfe: float
    travel: float


class LinearLimit:
    """The convex limit problem (kind ``bound``): a QP over the commands of a window.

    Parameters
    ----------
    model
        The continuous linear model (:func:`workbench.limit.model.element_model` or
        :func:`~workbench.limit.model.force_model`).
    window
        The window of the record.
    timing
        The hold and delay the input passes through.
    bounds
        The input's range (lower, upper), in its unit.
    free_stroke
        The travel bound of every sample, warm-up included, m (the end stops' travel
        limit), or ``None``.
    label
        What the problem is, for messages (e.g. ``ideal``).
    free_start
        ``False``: the window starts at rest (the record's head). ``True``: a segment of
        the record whose initial state, filter state and the inputs held before its first
        command are free and whose every sample holds |q1 − qs| ≤ ε, counted by the
        window's shares (:mod:`workbench.limit.segments`).
    """

    kind = "bound"

    def __init__(
        self,
        model: LinearModel,
        window: RecordWindow,
        timing: LoopTiming,
        bounds: tuple[float, float],
        free_stroke: float | None = None,
        label: str = "",
        free_start: bool = False,
    ) -> None:
        lo, hi = (float(b) for b in bounds)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise InputError(f"limit {label}: input range [{lo}, {hi}] is empty or not finite")
        self.model = model
        self.window = window
        self.timing = timing
        self.bounds = (lo, hi)
        self.free_stroke = None if free_stroke is None else float(free_stroke)
        self.label = label
        m, frac = timing.plant_delay
        self.map: SampleMap = sample_map(model, 1.0 / window.fs, frac)
        self.schedule: HoldSchedule = hold_schedule(window.n, timing)
        self.filter: DiscreteWeighting = discretize(window.weighting, window.fs)
        self.aw_base = window.aw_base
        self.rest = 0.0  # the input at rest before the first command acts
        self.free_start = bool(free_start)
        self.scales = self._scales()

    @property
    def pre_slots(self) -> tuple[np.ndarray, np.ndarray]:
        """Plant samples whose early and late input is held from before the first command.

        Empty unless :attr:`free_start`: at rest they all take :attr:`rest`; on a free
        start each is a free input of its own (the record's commands before a segment may
        differ sample by sample, so one value for all would not be a relaxation).
        """
        if not self.free_start:
            return np.zeros(0, int), np.zeros(0, int)
        return np.flatnonzero(self.schedule.early == 0), np.flatnonzero(self.schedule.late == 0)

    @property
    def travel_from(self) -> int:
        """First sample that must hold |q1 − qs| ≤ ε: the evaluated ones, or all of a segment."""
        return 0 if self.free_start else self.window.first

    @property
    def n_commands(self) -> int:
        """K: the commands that act within the window."""
        return self.schedule.commands

    def inputs(
        self, commands: np.ndarray, pre: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The early and late input of each plant sample for commands u_0 … u_{K−1}.

        Parameters
        ----------
        commands
            (K,) the commands, the input's unit.
        pre
            The inputs of :attr:`pre_slots` (a free start), or ``None`` (:attr:`rest`).
        """
        full = np.concatenate([[self.rest], np.asarray(commands, float).ravel()])
        ue, ul = full[self.schedule.early], full[self.schedule.late]
        if pre is not None:
            se, sl = self.pre_slots
            ue[se], ul[sl] = pre[: se.size], pre[se.size :]
        return ue, ul

    def simulate(self, commands: np.ndarray, start: FreeStart | None = None) -> Trajectory:
        """The window under commands u_0 … u_{K−1}, by the exact recursion.

        Parameters
        ----------
        commands
            (K,) the commands, the input's unit.
        start
            The free start of a segment, or ``None``: from rest.
        """
        ue, ul = self.inputs(commands, None if start is None else start.pre)
        w = self.window.w
        n, sm, f = self.window.n, self.map, self.filter
        z = np.zeros((n, self.model.nz))
        z[0] = self.model.z0 if start is None else start.z0
        drive = np.outer(ue[:-1], sm.Ge) + np.outer(ul[:-1], sm.Gl) + w[:-1] @ sm.G0.T
        drive += w[1:] @ sm.G1.T
        for i in range(n - 1):
            z[i + 1] = sm.Phi @ z[i] + drive[i]
        acc = z @ self.model.ca + w @ self.model.dw + ue * self.model.du[0]
        xf = filter_states(f, acc, None if start is None else start.xf0)
        aw = xf @ f.C[0] + f.D[0, 0] * acc
        d = z[:, 0] - w[:, 0]
        share = self.window.shares
        tfe = float(np.sqrt(np.sum(share * aw**2) / self.window.counted) / self.aw_base)
        return Trajectory(z, acc, aw, d, tfe, float(np.abs(d[self.travel_from :]).max()))

    def _scales(self) -> dict[str, np.ndarray | float]:
        """Magnitudes of the states, the filter states and the input (for the scaling).

        The larger of each state's peak under zero input and under seeded random commands
        of a tenth of the input's range (so that a state the input alone drives, such as
        the element's force, has its own magnitude).
        """
        u = max(abs(self.bounds[0]), abs(self.bounds[1]))
        rng = np.random.default_rng(0)
        lo, hi = self.bounds
        mid = 0.5 * (lo + hi)
        probe = mid + 0.1 * (hi - lo) * rng.uniform(-0.5, 0.5, self.n_commands)
        zs, xs = np.zeros(self.model.nz), np.zeros(self.filter.order)
        for cmds in (np.zeros(self.n_commands), probe):
            traj = self.simulate(cmds)
            zs = np.maximum(zs, np.abs(traj.z).max(axis=0))
            xs = np.maximum(xs, np.abs(filter_states(self.filter, traj.acc)).max(axis=0))
        return {"z": np.maximum(zs, 1e-9), "xf": np.maximum(xs, 1e-9), "u": u}

    def check_epsilon(self, epsilon: float) -> float:
        """ε as a float, refused unless finite and positive (m).

        Parameters
        ----------
        epsilon
            Travel limit, m.
        """
        eps = float(epsilon)
        if not (np.isfinite(eps) and eps > 0):
            raise InputError(f"travel limit epsilon = {epsilon!r} m: expected a positive length")
        return eps

    def solve(self, epsilon: float, solver: str = "cvxpy") -> LimitPoint:
        """The bound at travel limit ``epsilon`` (m).

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        solver
            ``cvxpy`` (Clarabel), ``collocation`` or ``multiple_shooting`` (Ipopt).
        """
        eps = self.check_epsilon(epsilon)
        if solver == "cvxpy":
            return solve_qp(self, eps)
        if self.free_start:
            raise InputError(f"limit {self.label}: a segment of the record is solved by cvxpy only")
        if solver in TRANSCRIPTIONS:
            return solve_nlp(self, eps, solver)
        raise InputError(f"limit solver {solver!r}: expected one of {['cvxpy', *TRANSCRIPTIONS]}")

    def tasks(self, epsilon: float) -> list[tuple[LinearLimit, float]]:
        """The solves the point at ``epsilon`` (m) needs: this problem alone.

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        """
        return [(self, float(epsilon))]

    def combine(self, epsilon: float, points: list[LimitPoint]) -> LimitPoint:
        """The point at ``epsilon`` (m) from the answers to :meth:`tasks`.

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        points
            The one answer.
        """
        return points[0]

    def least_travel(self) -> tuple[float, str]:
        """The least travel (m) the input's range holds: :func:`workbench.limit.qp.least_travel`."""
        return least_travel(self)
