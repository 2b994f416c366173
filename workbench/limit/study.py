"""The limit problem of a design's system: the body, the element and the window of a study.

The design is read as ``workbench evaluate`` and ``workbench pareto`` read it
(:func:`workbench.studies.load_design`); this module takes the loaded design and asks it
for the plant beside the system's element (:meth:`~workbench.studies.Design.suspension_of`),
the element, the loop's timing and the base motion. An element whose dynamics are affine
(the ideal actuator, paper eq. 4.17) gives the exact QP over its commands
(:func:`workbench.limit.model.element_model`); any other element (the muscle pair, the MR
damper) the convex relaxation over its force (:func:`workbench.limit.model.force_model`)
within :meth:`workbench.actuators.base.ControlElement.force_box` at the stroke ε, held
over each plant sample with no delay (docs/science.md §12). Both are ``bound``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.errors import InputError
from workbench.limit.estimate import ElementEstimate
from workbench.limit.model import element_model, force_model, is_linear_element
from workbench.limit.parallel import solve_tasks
from workbench.limit.problem import LinearLimit
from workbench.limit.segments import SegmentedLimit, check_lengths
from workbench.limit.window import RecordWindow
from workbench.plant import build_plant
from workbench.timing import LoopTiming

__all__ = ["StudyLimit", "RELAXED_SPEED_FACTOR", "DEFAULT_OVERLAP_S"]

#: The relaxation's stroke-velocity range for an element whose force needs motion: this
#: many times the base's largest velocity on the window (a seat held still moves its
#: damper at the base's velocity).
RELAXED_SPEED_FACTOR = 2.0
#: Overlap of a segment on either side, s (:mod:`workbench.limit.segments`): the free
#: start's and the free end's effect on the counted samples decays within it
#: (benchmarks/README.md measures it).
DEFAULT_OVERLAP_S = 5.0


class StudyLimit:
    """The convex limit of one system of a design on a window of its record.

    Parameters
    ----------
    design
        A loaded design (:class:`workbench.studies.Design`).
    system
        A controlled system of the design (one with an element).
    window
        Window length, s (``None``: the whole record).
    starts
        Starts of the estimate (:class:`workbench.limit.estimate.ElementEstimate`).
    seed
        Seed of the estimate's random starts.
    iterations
        Ipopt's iteration limit per start of the estimate.
    segment
        Counted length of a segment, s (:class:`workbench.limit.segments.SegmentedLimit`:
        the bound of a long window within one segment's memory), or ``None``: one QP.
    overlap
        Overlap of the segments on either side of their counted part, s.
    workers
        Worker processes for the points and segments of a front
        (:func:`workbench.limit.parallel.solve_tasks`).
    """

    kind = "bound"

    def __init__(
        self,
        design: Any,
        system: str,
        window: float | None = None,
        starts: int = 3,
        seed: int = 0,
        iterations: int = 100,
        segment: float | None = None,
        overlap: float = DEFAULT_OVERLAP_S,
        workers: int = 1,
    ) -> None:
        spec = design.system(system)  # refuses ``passive`` and unknown systems by name
        self.design, self.system = design, system
        m = design.base_motion()
        e = design.excitation
        self.window = RecordWindow.of_record(
            m.displacement,
            m.velocity,
            m.acceleration,
            e.fs,
            e.transient,
            design.weighting,
            window,
        )
        cs, ds = design.suspension_of(system)
        self.plant = build_plant(design.body.model, cs, ds, design.body.anchors)
        self.element = spec.element
        self.p = self.element.parameter_vector()
        self.free_stroke = design.suspension.travel_limit if design.suspension.end_stops else None
        self.exact = is_linear_element(self.element, self.p)
        self.speed = RELAXED_SPEED_FACTOR * float(np.abs(self.window.qs_dot).max())
        self._exact_problem: LinearLimit | SegmentedLimit | None = None
        self.segment, self.overlap, self.workers = segment, float(overlap), int(workers)
        if segment is not None:  # refuses a bad length before any solve
            check_lengths(segment, overlap)
        self.starts, self.seed, self.iterations = int(starts), int(seed), int(iterations)
        self._estimate: ElementEstimate | None = None

    @property
    def relaxation(self) -> str:
        """``commands`` (the element's own linear dynamics) or ``force`` (the relaxation)."""
        return "commands" if self.exact else "force"

    def problem(self, epsilon: float) -> LinearLimit | SegmentedLimit:
        """The QP at travel limit ε (m): its force box depends on ε for a relaxation.

        Parameters
        ----------
        epsilon
            Travel limit, m.
        """
        if self.exact:
            if self._exact_problem is None:
                lo, hi = self.element.input_bounds()
                model = element_model(self.plant, self.element, self.p)
                timing = self.design.timing
                self._exact_problem = self._posed(model, timing, (lo[0], hi[0]))
            return self._exact_problem
        stroke = epsilon if self.free_stroke is None else min(epsilon, self.free_stroke)
        box = self.element.force_box(stroke, self.speed, self.p)
        timing = LoopTiming(self.window.fs, 0.0)  # the force held per plant sample, no delay
        return self._posed(force_model(self.plant), timing, box)

    def _posed(
        self, model: Any, timing: LoopTiming, box: tuple[float, float]
    ) -> LinearLimit | SegmentedLimit:
        """The QP on the window, or its segments when :attr:`segment` is set."""

        def build(window: RecordWindow, free_start: bool) -> LinearLimit:
            return LinearLimit(
                model, window, timing, box, self.free_stroke, self.system, free_start
            )

        if self.segment is None:
            return build(self.window, False)
        return SegmentedLimit(
            self.window,
            build,
            self.segment,
            self.overlap,
            timing.divisor,
            self.workers,
            self.system,
        )

    def solve_many(
        self, epsilons: list[float], solver: str = "cvxpy", done: Any = None
    ) -> list[Any]:
        """The bound at each ε (m), every QP (point or segment) sent to :attr:`workers`.

        Parameters
        ----------
        epsilons
            Travel limits, m.
        solver
            The bound's route.
        done
            Called as ``done(k, n, point)`` after each QP (progress).
        """
        problems = [self.problem(e) for e in epsilons]
        tasks = [p.tasks(e) for p, e in zip(problems, epsilons, strict=True)]
        flat = [t for ts in tasks for t in ts]
        answers = iter(solve_tasks(flat, solver, self.workers, done))
        out = []
        for p, e, ts in zip(problems, epsilons, tasks, strict=True):
            out.append(p.combine(e, [next(answers) for _ in ts]))
        return out

    def estimate(self) -> ElementEstimate:
        """The element's own model with its input the decision (kind ``estimate``).

        The loop's substeps and rest command (:meth:`workbench.studies.Design.closed_loop`);
        its ``bound`` start tracks the relaxed bound's force at the same ε. Refused for an
        element of affine dynamics, whose bound is already its own model.
        """
        if self.exact:
            raise InputError(
                f"limit {self.system}: its element's dynamics are affine, the bound is exact; "
                "an estimate is for the damper and the muscle pair"
            )
        if self._estimate is None:
            loop = self.design.closed_loop(self.system)
            self._estimate = ElementEstimate(
                self.plant,
                self.element,
                self.p,
                self.window,
                self.design.timing,
                loop.substeps,
                loop.rest_command(),
                self.free_stroke,
                self.system,
                self.starts,
                self.seed,
                self.iterations,
                self.solve,
            )
        return self._estimate

    def solve(self, epsilon: float, solver: str = "cvxpy", kind: str = "bound") -> Any:
        """The bound (:meth:`LinearLimit.solve`) or the estimate at travel limit ε (m).

        Parameters
        ----------
        epsilon
            Travel limit, m.
        solver
            ``cvxpy``, ``collocation`` or ``multiple_shooting`` (the bound's route).
        kind
            ``bound`` or ``estimate`` (:meth:`estimate`).
        """
        if kind == "estimate":
            return self.estimate().solve(epsilon)
        if kind != "bound":
            raise InputError(f"limit kind {kind!r}: expected 'bound' or 'estimate'")
        return self.problem(epsilon).solve(epsilon, solver)
