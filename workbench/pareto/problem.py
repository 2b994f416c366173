"""The ε-constraint problems of one system of a design (paper §5.2, eqs 5.17–5.18).

:class:`ParetoProblem` holds the NLP (the transcription's TFE and KS travel, the margin
constraints, Ipopt), the outer ε corrections against the exact model, the polish and the
exact model itself; :class:`workbench.pareto.tracer.EpsilonTracer` walks it over ε
(:meth:`ParetoProblem.trace`, :func:`workbench.pareto.points_log.trace_front`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace

import casadi as ca
import numpy as np

from workbench.callbacks import CachedCallback
from workbench.closed_loop import ClosedLoop, Simulation
from workbench.design_space import DesignSpace
from workbench.errors import InputError
from workbench.evaluation import GainEvaluation, GainEvaluator
from workbench.pareto.continuation import warm_solver
from workbench.pareto.corrections import corrected_point
from workbench.pareto.finish import delayed_evaluator
from workbench.pareto.flat import detect, penalty_expr
from workbench.pareto.points_log import PointsLog, trace_front
from workbench.pareto.polish import compass_search
from workbench.pareto.progress import IpoptIterations, PointProgress
from workbench.pareto.repeat import resolve_repeat
from workbench.pareto.results import Front
from workbench.pareto.settings import TRAVEL_TOL, ParetoSettings, is_budget
from workbench.pareto.tracer import TracerDefaults
from workbench.pareto.transcription import (
    Transcribed,
    Transcription,
    shooting_function,
    transcription_named,
)
from workbench.stability import DesignLoopMargins
from workbench.weighting import apply_weighting

__all__ = ["ParetoProblem"]

log = logging.getLogger("workbench")


class ParetoProblem(TracerDefaults):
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
    transcription
        How the NLP sees the record (:class:`workbench.pareto.transcription.
        Transcription`; default: the one ``settings.transcription`` names).
    """

    #: Starts beyond the previous point's only where the front may branch (the tracer).
    branch_starts = True
    #: Ipopt warm-started with multipliers (:mod:`workbench.pareto.continuation`):
    #: ``"corrections"`` (each ε correction from the one before), ``"points"`` (also
    #: each point from its neighbours'), ``"off"``.
    continuation = "corrections"
    #: From point to point of a trace (a resume restores them): the KS gap and the
    #: multipliers kept (``duals``, :mod:`workbench.pareto.continuation`).
    carried = ("ks_gap", "duals")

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
        transcription: Transcription | None = None,
    ) -> None:
        self.nlp_loop = nlp_loop
        budget = polish if polish is not None else (settings.polish or 0)
        if not is_budget(budget):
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
        #: Where the point being solved is (:class:`workbench.pareto.progress.PointProgress`).
        self.inside = PointProgress(lambda line: self.progress(line))
        self.duals: dict[str, list[list[float]]] = {}  # multipliers kept, by ξ
        self.design = design
        self.travel_kind = travel_kind
        self.spread_motions = list(spread_motions or [])
        if travel_kind != "max":
            raise InputError(
                f"the Pareto front constrains the maximum travel; travel_kind {travel_kind!r} "
                "is reported but cannot be the constraint"
            )
        self.W = nlp_loop.drive(self.qs, self.qs_dot, qs_ddot=self.base_acc)
        wb = apply_weighting(self.base_acc, exact_loop.fs, exact_loop.weighting)
        self.aw_base = float(np.sqrt(np.mean(wb[self.i0 :] ** 2)))
        self.plant = exact_loop.plant
        self.margin_loop = margin_loop
        self._scale_gains(settings)
        self._vary_design(plant_parameters, parameter_names)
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
        #: The last KS over-estimate of the maximum travel, m.
        self.ks_gap = 0.0
        self.last_gap: float | None = None  # the gap at the last answer of _point, m
        self._solvers: dict[str, ca.Function] = {}
        self._delayed: GainEvaluator | None = None
        #: How the NLP sees the record (:mod:`workbench.pareto.transcription`).
        self.transcription: Transcription = transcription or transcription_named(
            settings.transcription, settings.segments
        )
        self._build()

    def _scale_gains(self, settings: ParetoSettings) -> None:
        """The gains' sinh scaling (``gain_scale``, ``a``, ``b``) and the decision ``space``."""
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
        structure = self.nlp_loop.structure
        if settings.controlled and not structure.is_default:
            self.space = DesignSpace.for_controller(
                structure,
                settings.controller_bounds,
                (cs, ds, m1),
                settings.design_bounds,
                (settings.k1_bounds, settings.k2_bounds, self.nlp_loop.timing.rate),
            )

    def _vary_design(
        self, plant_parameters: np.ndarray | None, parameter_names: tuple[str, ...]
    ) -> None:
        """``p0`` and ``design_index``: the plant's parameters the decision varies."""
        self.design_index: tuple[int, ...] = ()
        self.p0 = None
        if self.space.design_names:
            if plant_parameters is None or self.nlp_loop.parametric is None:
                raise InputError(
                    "design_bounds: the front needs the loops with a parametric plant and the "
                    "plant's parameters (Design.pareto_problem builds them)"
                )
            names = list(parameter_names)
            self.p0 = np.asarray(plant_parameters, dtype=float).ravel()
            self.design_index = tuple(names.index(n) for n in self.space.design_names)

    def _margin_constraints(self):
        """The margin rule as the NLP's constraint function of the decision variables."""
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
        then the seat's varied parameters (N/m, N s/m) (:attr:`space`).

        Parameters
        ----------
        xi : numpy.ndarray
            Scaled decision variables ξ ∈ [0, 1]^n.
        """
        return self.space.values(xi)

    def scaled(self, k: np.ndarray) -> np.ndarray:
        """Scaled variables ξ of decision variables ``k`` (e.g. gains).

        Parameters
        ----------
        k : numpy.ndarray
            Decision variables (gains N/m, N s/m; the seat's N/m, N s/m).
        """
        return self.space.scaled(k)

    def gains_expr(self, xi: ca.MX) -> ca.MX:
        """The decision variables as a CasADi expression of the scaled variables ξ.

        Parameters
        ----------
        xi : casadi.MX
            Scaled decision variables ξ.
        """
        return self.space.expr(xi)[0]

    def theta_of(self, ev: GainEvaluation) -> np.ndarray:
        """The decision vector of an exact evaluation (gains, then its ``design``).

        Parameters
        ----------
        ev : GainEvaluation
            An exact evaluation.
        """
        names = self.space.names[: self.space.n_controller]
        if self.space.names[:2] == ("k1", "k2") or not ev.parameters:
            gains = [ev.k1, ev.k2] if self.space.controlled else []
        else:
            gains = [ev.parameters[n] for n in names]
        return np.array(gains + [ev.design[n] for n in self.space.design_names], dtype=float)

    def plant_vector(self, theta: np.ndarray) -> np.ndarray | None:
        """The plant's parameters at decision vector θ (``None``: the plant is fixed).

        Parameters
        ----------
        theta : numpy.ndarray
            Decision vector (:attr:`space` order).
        """
        if self.p0 is None:
            return None
        p = self.p0.copy()
        p[list(self.design_index)] = list(self.space.design(theta).values())
        return p

    def evaluator_at(self, theta: np.ndarray) -> GainEvaluator:
        """The exact model at the seat's parameters of θ (cached by them).

        Parameters
        ----------
        theta : numpy.ndarray
            Decision vector (:attr:`space` order).
        """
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

    @property
    def shooting(self) -> CachedCallback | None:
        """[TFE, KS travel (m)](ξ) with its Jacobian, as the NLP calls it (single shooting).

        ``None`` for another transcription.
        """
        return self.transcribed.callback

    def metrics(self, xi: np.ndarray) -> tuple[float, float]:
        """The NLP's TFE and KS travel (m) at ξ (single shooting; cached by ξ).

        Parameters
        ----------
        xi : numpy.ndarray
            Scaled decision variables ξ ∈ [0, 1]^n.

        Returns
        -------
        tfe, ks
            The NLP's TFE (–) and KS travel (m).

        Raises
        ------
        InputError
            For the multiple-shooting transcription (no single simulation of ξ).
        """
        if self.shooting is None:
            raise InputError("ParetoProblem.metrics needs the single-shooting transcription")
        tfe, ks = self.shooting.output(np.asarray(xi, dtype=float))
        return float(tfe), float(ks)

    def _build(self) -> None:
        """The NLP: the transcription's TFE and KS travel, the margin rule, Ipopt."""
        s = self.settings
        xi = ca.MX.sym("xi", self.space.size)
        eps = ca.MX.sym("eps")
        mode = ca.MX.sym("mode")  # 1: minimise travel (anchor No. 1); 0: TFE s.t. travel <= eps
        k = self.gains_expr(xi)
        #: What the transcription built (:class:`workbench.pareto.transcription.Transcribed`).
        self.transcribed: Transcribed = self.transcription.build(self, xi)
        tr = self.transcribed
        tfe, ks = tr.tfe, tr.ks
        self.flat_index = detect(self)  # c_s beside k1: docs/science.md §6, the flat direction
        g_margin = [] if self.margins is None else [self.margins(k)]
        # Objective: TFE, or the travel (relative) for anchor No. 1.
        f = (1 - mode) * (tfe + penalty_expr(self, xi)) + mode * ks / self.travel_limit
        g = ca.vertcat(*tr.dynamics, (ks - eps) / self.travel_limit * (1 - mode), *g_margin)
        self.nlp = nlp = {"x": tr.w, "f": f, "g": g, "p": ca.vertcat(eps, mode)}
        self.nlp_options = opts = {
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
        self._iterations = IpoptIterations(nlp, self.inside)  # reads the iterates only
        self.solver = ca.nlpsol(
            "pareto", "ipopt", nlp, opts | {"iteration_callback": self._iterations}
        )
        self.lbw, self.ubw = tr.lbw, tr.ubw
        nm, nd = self.n_margins, tr.n_dynamics
        self.lbg = [0.0] * nd + [-np.inf] + [-np.inf] * nm
        self.ubg = [0.0] * nd + [0.0] + [0.0] * nm

    def shooting_function(self, loop: ClosedLoop | None = None) -> ca.Function:
        """ξ -> ([TFE, KS], their Jacobian): one simulation with forward sensitivities.

        The reduction of the per-sample rows to TFE and the KS travel and their
        derivatives happens inside the same (compiled) function
        (:func:`workbench.pareto.transcription.shooting_function`).

        Parameters
        ----------
        loop : ClosedLoop, optional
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
        return shooting_function(self, loop)

    def solve(
        self,
        eps: float,
        xi0: np.ndarray,
        least_travel: bool = False,
        dual: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, int, str, float]:
        """One NLP from ``xi0`` (its multipliers are left in ``last_dual_solve``).

        Parameters
        ----------
        eps : float
            The NLP's travel bound ε, m.
        xi0 : numpy.ndarray
            Scaled starting variables ξ0.
        least_travel : bool
            Minimise the travel (anchor No. 1) instead of TFE.
        dual : tuple, optional
            ``(lam_x, lam_g)`` to warm-start Ipopt with (:mod:`workbench.pareto.continuation`).

        Returns
        -------
        xi, iterations, status, ks
            The scaled decision variables ξ, the Ipopt iterations, its status, and the
            NLP's KS travel at the solution (m).
        """
        w0 = self.transcribed.initial(xi0)
        args = {"lbx": self.lbw, "ubx": self.ubw, "lbg": self.lbg, "ubg": self.ubg}
        solver = self.solver if dual is None else warm_solver(self)
        if dual is not None:
            args |= {"lam_x0": dual[0], "lam_g0": dual[1]}
        res = solver(x0=w0, p=[eps, 1.0 if least_travel else 0.0], **args)
        st = solver.stats()
        self.last_dual_solve = (np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel())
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

        Parameters
        ----------
        k1 : float
            Gain k1, N/m.
        k2 : float
            Gain k2, N s/m.
        """
        if self.space.names != ("k1", "k2"):
            raise InputError(
                f"this front varies {list(self.space.names)}: evaluate it with evaluate_theta"
            )
        self.evaluations += 1
        return self.evaluator(k1, k2)

    def evaluate_theta(self, theta: np.ndarray) -> GainEvaluation:
        """Evaluate a decision vector (:attr:`space` order) on the exact model; the
        evaluation's ``design`` holds the seat's parameters it was evaluated with.

        Parameters
        ----------
        theta : numpy.ndarray
            Decision vector (:attr:`space` order).
        """
        theta = np.asarray(theta, dtype=float).ravel()
        self.evaluations += 1
        self.inside.at_evaluation()
        ev = self.evaluator_at(theta)(*self.space.gains(theta))
        design = self.space.design(theta)
        return replace(ev, design=design) if design else ev

    def simulate(self, k1: float, k2: float) -> Simulation:
        """The exact model's simulation at gains (k1, k2).

        Parameters
        ----------
        k1 : float
            Gain k1, N/m.
        k2 : float
            Gain k2, N s/m.
        """
        return self.evaluator.simulate(k1, k2)

    def simulate_theta(self, theta: np.ndarray) -> Simulation:
        """The exact model's simulation at decision vector θ.

        Parameters
        ----------
        theta : numpy.ndarray
            Decision vector (:attr:`space` order).
        """
        return self.evaluator_at(theta).simulate(*self.space.gains(theta))

    # -- the front ------------------------------------------------------------------------
    def solve_point(
        self, eps: float, starts: list[np.ndarray], least_travel: bool = False
    ) -> tuple[tuple[GainEvaluation, int] | None, int]:
        """One point of the front: the best exact answer over ``starts``
        (:func:`workbench.pareto.corrections.corrected_point`).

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
        return corrected_point(self, eps, starts, least_travel)

    def reset(self) -> None:
        """Forget the KS gap and multipliers of earlier solves (a trace starts from here)."""
        self.ks_gap, self.last_gap, self.duals = 0.0, None, {}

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

    def delayed_evaluator(self, theta: np.ndarray | None = None) -> GainEvaluator:
        """The exact model with the rule's extra delay added to the declared one (cached;
        at the seat's parameters of θ where the front varies them).

        Parameters
        ----------
        theta : numpy.ndarray, optional
            Decision vector (:attr:`space` order); ``None``: the design's own seat.
        """
        return delayed_evaluator(self, theta)

    def _keeps_margin(self, xi: np.ndarray) -> bool:
        theta = self.gains(xi)
        return self.evaluator_at(theta).keeps_margin(*self.space.gains(theta))

    def random_starts(self, count: int, rng: np.random.Generator) -> list[np.ndarray]:
        """Seeded uniform starting points in the scaled box that keep the margin.

        Candidates are drawn uniformly; those whose primary loop breaks the stability
        margin are drawn again (up to 50 tries per start), since a simulation from
        unstable gains diverges and teaches the NLP nothing.

        Parameters
        ----------
        count : int
            Starts wanted.
        rng : numpy.random.Generator
            The random generator (seeded by the trace).
        """
        out: list[np.ndarray] = []
        for _ in range(50 * count):
            xi = rng.uniform(0.0, 1.0, self.space.size)
            if self._keeps_margin(xi):
                out.append(xi)
                if len(out) == count:
                    break
        return out

    # -- what the ε tracer asks (:class:`workbench.pareto.tracer.TracedProblem`) ----------
    def corner_starts(self) -> list[np.ndarray]:
        """The box's corners that keep the margin, as starts of No. 1 (least travel lies
        at the stiff corners for every element: the most negative k1)."""
        return [c for c in self.space.corners() if self._keeps_margin(c)]

    def solve_at(
        self,
        eps: float,
        starts: list[np.ndarray],
        least_travel: bool = False,
        gaps: list[float | None] | None = None,
        polish: bool = True,
    ) -> tuple[GainEvaluation | None, int]:
        """The best exact answer over ``starts`` at ε, or ``None``; the iterations.

        Parameters
        ----------
        eps : float
            The travel bound ε, m.
        starts : list of numpy.ndarray
            Scaled starting variables ξ.
        least_travel : bool
            Solve anchor No. 1 (least travel) instead.
        gaps : list, optional
            The KS gap (m) each start brings (:func:`workbench.pareto.corrections.
            corrected_point`, the outer ε correction).
        polish : bool
            Polish the best answer (:meth:`polish`); ``False``: the caller does, once
            over the answers of several calls (the tracer's branch rule).

        Returns
        -------
        answer, iterations
            The exact evaluation of the best answer (``None`` when no start met ε) and
            the Ipopt iterations over all starts.
        """
        res, iters = corrected_point(self, eps, starts, least_travel, gaps, polish)
        return (None if res is None else res[0]), iters

    def start_of(self, answer: GainEvaluation) -> np.ndarray:
        """The scaled variables ξ of an exact answer.

        Parameters
        ----------
        answer : GainEvaluation
            An exact evaluation.
        """
        return self.scaled(self.theta_of(answer))

    def objective_of(self, answer: GainEvaluation) -> float:
        """The objective of an exact answer: its TFE.

        Parameters
        ----------
        answer : GainEvaluation
            An exact evaluation.
        """
        return answer.tfe

    def refine_fallback(self, first: GainEvaluation) -> GainEvaluation:
        """No. 1 where its refine found nothing better: the polish alone.

        Where the surrogate's least travel lies above the exact model's, its NLP has no
        feasible point at ε = that travel: the polish on the exact model from the
        least-travel answer does it alone.

        Parameters
        ----------
        first : GainEvaluation
            The least-travel answer.

        Returns
        -------
        GainEvaluation
            The polished answer where it has a lower TFE, else ``first``.
        """
        polished = self.polish(first, first.travel * (1 + TRAVEL_TOL / 2))
        return polished if polished.tfe < first.tfe else first

    def check_repeat(
        self, no: int, eps: float, answer: GainEvaluation, neighbours: dict[int, GainEvaluation]
    ) -> tuple[GainEvaluation, dict[str, float] | None, int]:
        """A point on a neighbour's parameters, checked by seeded exact samples near it and
        solved again where one is better by more than 0.2 %
        (:func:`workbench.pareto.repeat.resolve_repeat`, docs/science.md §6).

        Parameters
        ----------
        no : int
            Point number.
        eps : float
            Its travel bound ε, m.
        answer : GainEvaluation
            Its exact answer.
        neighbours : dict
            ``{point number: exact answer}`` of the neighbours it was warm-started from.

        Returns
        -------
        answer, info, iterations
            The answer kept, what was done (``None``: no new solve), Ipopt iterations.
        """
        return resolve_repeat(self, no, eps, answer, neighbours, self.settings.starts)

    def after_limit(self, last: GainEvaluation | None, n: int) -> None:
        """Warn where the KS soft maximum's over-estimate swamps No. N's travel.

        The KS soft maximum is normalised by the travel limit L: where the front's
        travels are far below L its over-estimate, about L ln(2 n) / ρ, swamps them and
        the ε-points struggle (slow, or infeasible).

        Parameters
        ----------
        last : GainEvaluation or None
            No. N's answer.
        n : int
            Its point number.
        """
        if last is not None and self.ks_gap > 0.5 * last.travel:
            rho0 = self.settings.ks_rho
            rho = rho0 * self.ks_gap / (0.1 * last.travel)
            self.progress(
                f"  warning: the KS soft maximum over-estimates the travel by "
                f"{self.ks_gap * 1e3:.3g} mm at No. {n} ({last.travel * 1e3:.3g} mm): the "
                f"travels are far below the limit; raise [pareto] ks_rho ({rho0:g}) to "
                f"about {float(f'{rho:.2g}'):g}"
            )

    def trace(
        self,
        system: str,
        passive: dict[str, float] | None = None,
        epsilons: list[float] | None = None,
        points_log: PointsLog | None = None,
    ) -> Front:
        """Trace the front: both anchors, then ε spread between them (warm-started).

        The walk is :class:`workbench.pareto.tracer.EpsilonTracer`'s. A trace starts
        from the same KS gap every time (that of earlier solves is forgotten,
        :meth:`reset`), so that the same study gives the same front whatever was solved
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
        points_log
            Where each point is written as it finishes; with points read back, the trace
            goes on after them (:func:`workbench.pareto.points_log.trace_front`).

        Returns
        -------
        Front
            The front, its points flagged, spread over fresh records, delay-checked.
        """
        return trace_front(self, system, passive, epsilons, points_log)
