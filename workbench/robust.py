"""Robust Pareto front: one front of gains for several occupants at once (issue 6, item 4).

The scenarios are occupant masses M_1 … M_S of the design's body preset (its own scaling,
docs/science.md §1: m2, m3 and the body's springs and dampers in proportion to the mass; the
seat frame, the suspension and the input unchanged). For a system of the design, each
point of the front solves one NLP over all scenarios (the ε-constraint problem of
paper §5.2, eqs 5.17–5.18, made robust):

    min_k  max_s TFE_s(k)     (``objective="worst"``; or the mean over s, ``"mean"``)
    s.t.   s_t,s(k) ≤ ε  and  α_s(k) ≤ −σ_min   for every scenario s,

the worst case written as an epigraph (min t s.t. TFE_s(k) ≤ t for every s), so that
the NLP stays smooth. Anchor No. 1 is the least objective at the least worst-case
travel, No. N the least objective with every scenario's travel within the design's
limit; ε is spread between their worst travels.

The scenarios are a parameter of one model: the NLP's closed loop is built once with
its plant as expressions of the plant parameter vector p (masses, the body's springs
and dampers, the suspension; :func:`workbench.plant.symbolic_plant`), and one function
f(ξ, p) -> ([TFE, KS travel], their Jacobian by ξ) — one simulation with exact forward
sensitivities (:meth:`workbench.pareto.ParetoProblem.shooting_function`), compiled once
— is evaluated for all scenarios by one CasADi ``map`` (``"thread"``: the scenarios
run on parallel threads). The sampled loop's abscissa of every scenario comes likewise
from one map of the parametric loop's linearisation
(:class:`workbench.stability.LoopAbscissa` with ``scenarios``). The former form, one
:class:`workbench.pareto.ParetoProblem` per scenario stacked side by side, is kept as
``evaluation="stacked"`` for comparison (the same numbers; ``benchmarks/bench_robust.py``
times both).

Each scenario's own :class:`workbench.pareto.ParetoProblem` still serves what is per
scenario by nature: its exact model, on which every answer is re-evaluated (exact
element, true maximum travel at every sample), and its own optimum at the travel limit,
a start of anchor No. N. The outer ε correction of the nominal front (the KS
over-estimate of the worst travel) is kept, and so is its polish: where the NLP
differentiates a surrogate element (the semi-active seat), each point's answer is
polished on every scenario's exact model by the nominal front's compass search
(:meth:`RobustProblem.polish`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.callbacks import CachedCallback
from workbench.errors import InputError
from workbench.evaluation import GainEvaluation
from workbench.pareto import (
    TRAVEL_TOL,
    EpsilonTracer,
    ParetoProblem,
    SingleShooting,
    TracerDefaults,
    compass_search,
)
from workbench.pareto.transcription import Transcribed
from workbench.plant import parameter_vector, symbolic_plant
from workbench.robust_front import RobustFront, RobustPoint, parse_robust, scenario_designs
from workbench.robust_report import own_fronts, write_robust_report
from workbench.stability import LinearisedLoop, LoopMargins
from workbench.studies import Design

__all__ = [
    "OBJECTIVES",
    "EVALUATIONS",
    "RobustPoint",
    "RobustFront",
    "RobustProblem",
    "parse_robust",
    "scenario_designs",
    "own_fronts",
    "write_robust_report",
]

OBJECTIVES = ("worst", "mean")
EVALUATIONS = ("map", "stacked")


@dataclass(frozen=True)
class _Answer:
    """The exact model of every scenario at one gain pair."""

    k: tuple[float, float]
    evaluations: tuple[GainEvaluation, ...]
    objective: float
    travel: float
    status: str


class RobustProblem(TracerDefaults):
    """The robust ε-constraint problems of one system over occupant masses.

    Parameters
    ----------
    design
        The design (its body a preset).
    system
        ``"semi-active"``, ``"active"`` or ``"ideal"``.
    masses
        Occupant masses of the scenarios, kg.
    objective
        ``"worst"`` (max over the scenarios) or ``"mean"`` TFE.
    progress
        Callable for progress lines.
    evaluation
        ``"map"`` (default): the scenarios as a parameter of one model, evaluated by one
        CasADi ``map``; ``"stacked"``: each scenario's own ParetoProblem functions side
        by side in the NLP (the former form, for comparison). A transcription other
        than single shooting (``[pareto] transcription``) is always stacked: each
        scenario's own transcription of the shared gains, its added variables and
        dynamics constraints beside the others'.
    threads
        Threads of the ``map`` (``"thread"`` parallelisation; 1 evaluates the scenarios
        one after another in one call).
    **overrides
        Pareto settings to override (``points``, ``starts``, …), as
        :meth:`workbench.studies.Design.pareto_problem` takes them.

    Attributes
    ----------
    problems
        Each scenario's own :class:`workbench.pareto.ParetoProblem`.
    parameters
        The scenarios' plant parameter vectors, one column each (``"map"``; SI units,
        :func:`workbench.plant.parameter_symbols` order).
    scenario_metrics
        ``"map"``: the NLP's callback ξ -> [TFE_1..S, KS_1..S (m)] with its Jacobian,
        one mapped call for all scenarios (``None`` when stacked).
    scenario_margins
        ``"map"``: k -> the margin constraints of every scenario (≤ 0 where kept,
        :class:`workbench.stability.LoopMargins`), from the loop's linearisation at every
        scenario's plant (``None`` when stacked).
    """

    def __init__(
        self,
        design: Design,
        system: str,
        masses: tuple[float, ...],
        objective: str = "worst",
        progress: Callable[[str], None] | None = None,
        evaluation: str = "map",
        threads: int = 2,
        **overrides: Any,
    ) -> None:
        if objective not in OBJECTIVES:
            raise InputError(f"robust objective {objective!r}; expected one of {OBJECTIVES}")
        if evaluation not in EVALUATIONS:
            raise InputError(f"robust evaluation {evaluation!r}; expected one of {EVALUATIONS}")
        if not (isinstance(threads, int) and threads >= 1):
            raise InputError(f"robust threads: {threads!r}; expected an integer >= 1")
        if not masses:
            raise InputError("--robust needs at least one occupant mass")
        self.design = design
        self.system = system
        self.masses = tuple(float(m) for m in masses)
        self.objective = objective
        self.progress = progress or (lambda _line: None)
        quiet = lambda _line: None  # noqa: E731 - the scenarios' own problems stay silent
        if design.settings_of(system).design_bounds:  # refused before anything is built
            raise InputError(
                f"--robust: the {system} front varies the seat's own parameters "
                "(design_bounds); the robust front varies the gains only: remove "
                "design_bounds for it"
            )
        self.problems: list[ParetoProblem] = [
            d.pareto_problem(system, progress=quiet, **overrides)
            for d in scenario_designs(design, self.masses)
        ]
        p0 = self.problems[0]
        for p in self.problems[1:]:  # one gain scaling for all (same suspension and bounds)
            if not (np.allclose(p.a, p0.a) and np.allclose(p.b, p0.b)):
                raise InputError("the scenarios do not share the gains' scaling")
        self.settings = p0.settings
        self.travel_limit = p0.travel_limit
        #: Decision variables: every parameter of the system's controller (k1, k2 for
        #: eq. 4.14), shared by the scenarios.
        self.nv = p0.space.size
        # One mapped function of (ξ, p) is single shooting's; the scenarios of another
        # transcription are stacked, each its own transcription of the gains.
        if not isinstance(p0.transcription, SingleShooting):
            evaluation = "stacked"
        self.evaluation = evaluation
        self.threads = threads
        self.evaluations = 0
        self._gap = 0.0
        self.last_gap: float | None = None  # the tracer's warm starts bring no KS gap
        self.parameters: np.ndarray | None = None
        self.scenario_metrics: CachedCallback | None = None
        self.scenario_margins: LoopMargins | None = None
        self._added_metrics: ca.Function | None = None  # (ξ, added) -> [TFE, KS (m)]
        self.transcribed: list[Transcribed] = []  # stacked: each scenario's transcription
        if evaluation == "map":
            self._build_map(scenario_designs(design, self.masses))
        self._build()

    # -- the scenarios as one parametric model --------------------------------------------
    def _build_map(self, designs: list[Design]) -> None:
        """f(ξ, p) and the loop's linearisation, built once, mapped over the scenarios."""
        p0 = self.problems[0]
        body = designs[0].body
        sp = symbolic_plant(body.model, body.anchors)
        columns = []
        for d, p in zip(designs, self.problems, strict=True):
            plant = p.nlp_loop.plant
            m1 = 1.0 / plant.Ba[1, 0]
            pv = parameter_vector(d.body.model, plant.Bs[1, 0] * m1, plant.Bs[1, 1] * m1)
            mats = dict(zip(sp.function.name_out(), sp.function(pv), strict=True))
            for loop in (p.nlp_loop, p.margin_loop or p.exact_loop):
                for name, value in mats.items():
                    if not np.allclose(np.array(value), getattr(loop.plant, name), rtol=1e-12):
                        raise InputError(
                            f"occupant {d.body.model.occupant_mass} kg: the parametric plant's "
                            f"{name} differs from the scenario's own plant"
                        )
            columns.append(pv)
        P = np.column_stack(columns)
        self.parameters = P
        S = P.shape[1]
        # One RK4 substep count for all: the most any scenario's own loop takes.
        nlp_loop = p0.nlp_loop.with_parametric(sp, max(p.nlp_loop.substeps for p in self.problems))
        margin = [p.margin_loop or p.exact_loop for p in self.problems]
        margin_loop = margin[0].with_parametric(sp, max(m.substeps for m in margin))
        f = p0.shooting_function(nlp_loop)  # (ξ, p) -> ([TFE, KS], J): compiled once
        fmap = f.map(S, "thread", min(self.threads, S)) if self.threads > 1 else f.map(S)
        nv = self.nv
        xi = ca.MX.sym("xi", nv)
        vals, jacs = fmap(ca.repmat(xi, 1, S), ca.DM(P))  # 2 × S, 2 × nv S
        # Rows: TFE of every scenario, then KS travel (m) of every scenario.
        out = ca.vertcat(vals[0, :].T, vals[1, :].T)
        jac = ca.vertcat(*[jacs[r, nv * j : nv * (j + 1)] for r in (0, 1) for j in range(S)])
        scenarios = ca.Function("robust_scenarios", [xi], [out, jac])
        self.scenario_metrics = CachedCallback(scenarios, nv, 2 * S, "robust_shooting")
        linear = LinearisedLoop(margin_loop, scenarios=P)
        s = p0.settings
        self.scenario_margins = LoopMargins(
            linear,
            [linear.delay, linear.delay + s.extra_delay],
            s.min_damping,
            s.margin,
            "robust_margins",
        )

    # -- the one NLP over all scenarios ---------------------------------------------------
    def _build(self) -> None:
        """The one NLP over all scenarios (the epigraph of the worst, or the mean, TFE)."""
        s, L = self.settings, self.travel_limit
        p0 = self.problems[0]
        S = len(self.problems)
        xi = ca.MX.sym("xi", self.nv)
        t = ca.MX.sym("t")  # epigraph of the worst TFE (or, for anchor No. 1, travel / L)
        eps = ca.MX.sym("eps")
        mode = ca.MX.sym("mode")  # 1: least worst travel (No. 1); 0: objective s.t. travel <= eps
        k = p0.gains_expr(xi)
        added, dynamics = [], []
        if self.scenario_metrics is not None:
            m = self.scenario_metrics(xi)  # [TFE_1..S, KS_1..S]: one map over the scenarios
            tfe, ks = m[:S], m[S:] / L
            g_margin = self.scenario_margins(k)
        else:
            tfe, ks, g_margin = [], [], []
            self.transcribed = [p.transcription.build(p, xi) for p in self.problems]
            for p, tr in zip(self.problems, self.transcribed, strict=True):
                tfe.append(tr.tfe)  # this scenario's TFE and KS travel, exact derivatives
                ks.append(tr.ks / L)
                g_margin.append(p.margins(k))
                added += tr.added
                dynamics += tr.dynamics
            tfe, ks, g_margin = ca.vertcat(*tfe), ca.vertcat(*ks), ca.vertcat(*g_margin)
            if added:
                self._added_metrics = ca.Function("robust_metrics", [xi, *added], [tfe, ks * L])
        if self.objective == "worst":
            f = t
            g_obj = mode * (ks - t) + (1 - mode) * (tfe - t)
        else:
            f = mode * t + (1 - mode) * ca.sum1(tfe) / S
            g_obj = mode * (ks - t)
        g = ca.vertcat(*dynamics, g_obj, (1 - mode) * (ks - eps / L), g_margin)
        nlp = {"x": ca.vertcat(xi, *added, t), "f": f, "g": g, "p": ca.vertcat(eps, mode)}
        opts = {
            "ipopt.hessian_approximation": "limited-memory",
            "ipopt.max_iter": s.max_iter,
            "ipopt.tol": 1e-6,
            "ipopt.acceptable_tol": 1e-4,
            "ipopt.acceptable_iter": 5,
            "ipopt.acceptable_constr_viol_tol": 1e-4,  # below the margins' back-off
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            # Warm starts: the starts are good gains (neighbours, each scenario's own
            # optimum); a small initial barrier and bound push keep Ipopt near them
            # instead of restarting from the interior.
            "ipopt.mu_init": 1e-4,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.bound_push": 1e-8,
            "ipopt.bound_frac": 1e-8,
            "ipopt.slack_bound_push": 1e-8,
            "ipopt.slack_bound_frac": 1e-8,
            "ipopt.warm_start_bound_push": 1e-8,
            "ipopt.warm_start_slack_bound_push": 1e-8,
            "ipopt.warm_start_mult_bound_push": 1e-8,
        }
        self.solver = ca.nlpsol("robust_pareto", "ipopt", nlp, opts)
        self.ubg = [0.0] * g.numel()
        self.n_dynamics = sum(int(d.numel()) for d in dynamics)

    def metrics(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The NLP's TFE and KS travel (m) of every scenario at scaled gains ξ.

        Parameters
        ----------
        xi
            Scaled gains, [0, 1]².

        Returns
        -------
        tfe, ks
            One value per scenario each (the NLP's loop: smoothed rule, surrogate).
        """
        xi = np.asarray(xi, dtype=float)
        if self.scenario_metrics is not None:
            v = self.scenario_metrics.output(xi)
            S = len(self.problems)
            return v[:S].copy(), v[S:].copy()
        if self._added_metrics is not None:  # the added variables from one run at ξ
            tfe, ks = self._added_metrics(xi, *self._added_start(xi))
            return np.asarray(tfe).ravel(), np.asarray(ks).ravel()
        vals = [p.metrics(xi) for p in self.problems]
        return np.array([v[0] for v in vals]), np.array([v[1] for v in vals])

    def _added_start(self, xi0: np.ndarray) -> list[np.ndarray]:
        """The initial guess of every scenario's added variables at ξ0 (stacked order)."""
        out = []
        for tr in self.transcribed:
            if tr.added:
                w0 = tr.initial(np.asarray(xi0, dtype=float))
                sizes = np.cumsum([0] + [int(a.numel()) for a in tr.added]) + 2
                out += [w0[a:b] for a, b in zip(sizes[:-1], sizes[1:], strict=True)]
        return out

    def abscissas(self, *k: float) -> np.ndarray:
        """The loop abscissa α of every scenario at gains (N/m, N s/m), 1/s.

        Parameters
        ----------
        k : float
            The controller's parameters (k1 N/m, k2 N s/m of eq. 4.14).
        """
        return np.array([p.evaluator.abscissa(*k) for p in self.problems])

    def keeps_margin(self, *k: float) -> bool:
        """Whether gains (N/m, N s/m) keep the margin rule in every scenario.

        Parameters
        ----------
        k : float
            The controller's parameters (k1 N/m, k2 N s/m of eq. 4.14).
        """
        return all(p.evaluator.keeps_margin(*k) for p in self.problems)

    def solve(
        self, eps: float, xi0: np.ndarray, least_travel: bool = False
    ) -> tuple[np.ndarray, int, float]:
        """One NLP from ``xi0``: scaled gains, Ipopt iterations, worst KS travel (m).

        Parameters
        ----------
        eps : float
            The NLP's bound ε on every scenario's KS travel, m.
        xi0 : numpy.ndarray
            Scaled starting gains ξ0.
        least_travel : bool
            Minimise the worst travel (anchor No. 1) instead of the objective.
        """
        tfe0, ks0 = self.metrics(np.asarray(xi0, dtype=float))
        t_lo, t_hi = -np.inf, np.inf
        if least_travel:
            t0 = float(np.max(ks0)) / self.travel_limit
        elif self.objective == "worst":
            t0 = float(np.max(tfe0))
        else:
            # The epigraph variable is fixed where nothing uses it (the mean objective):
            # a free variable with no gradient stalls Ipopt's quasi-Newton steps.
            t0 = t_lo = t_hi = 0.0
        t0 = t0 if math.isfinite(t0) else 10.0  # a start the loop diverges from
        if self._added_metrics is None:
            res = self.solver(
                x0=[*xi0, t0],
                lbx=[0.0] * self.nv + [t_lo],
                ubx=[1.0] * self.nv + [t_hi],
                lbg=-np.inf,
                ubg=self.ubg,
                p=[eps, 1.0 if least_travel else 0.0],
            )
        else:  # the scenarios' added variables and their dynamics constraints (= 0)
            added = np.concatenate(self._added_start(xi0))
            nv = self.nv
            lbw = np.concatenate([tr.lbw[nv:] for tr in self.transcribed])
            ubw = np.concatenate([tr.ubw[nv:] for tr in self.transcribed])
            nd = self.n_dynamics
            res = self.solver(
                x0=[*xi0, *added, t0],
                lbx=[0.0] * nv + [*lbw, t_lo],
                ubx=[1.0] * nv + [*ubw, t_hi],
                lbg=[0.0] * nd + [-np.inf] * (len(self.ubg) - nd),
                ubg=self.ubg,
                p=[eps, 1.0 if least_travel else 0.0],
            )
        st = self.solver.stats()
        xi = np.clip(np.asarray(res["x"]).ravel()[: self.nv], 0.0, 1.0)
        _, ks = self.metrics(xi)
        return xi, int(st.get("iter_count", 0)), float(np.max(ks))

    # -- the exact model of every scenario ------------------------------------------------
    def evaluate(self, *k: float) -> _Answer:
        """Gains (N/m, N s/m) on the exact model of every scenario.

        One scenario after the other: the exact models build their CasADi functions on
        first use, which is not safe on parallel threads (tried: the process crashed).

        Parameters
        ----------
        k : float
            The controller's parameters: k1 (N/m), k2 (N s/m) of eq. 4.14, or another
            structure's in its ``parameter_names`` order.
        """
        k = tuple(float(v) for v in k)
        if self.problems[0].space.names == ("k1", "k2"):
            evs = tuple(p.evaluate(*k) for p in self.problems)
        else:
            evs = tuple(p.evaluate_theta(np.array(k)) for p in self.problems)
        self.evaluations += len(evs)
        statuses = {e.status for e in evs}
        status = next(s for s in ("unstable", "margin", "ok") if s in statuses)
        if status == "unstable":
            return _Answer(k, evs, math.nan, math.nan, status)
        tfes = [e.tfe for e in evs]
        obj = max(tfes) if self.objective == "worst" else float(np.mean(tfes))
        return _Answer(k, evs, obj, max(e.travel for e in evs), status)

    def random_starts(self, count: int, rng: np.random.Generator) -> list[np.ndarray]:
        """Seeded uniform starts in the scaled box that keep the margin in every scenario.

        Parameters
        ----------
        count : int
            Starts wanted.
        rng : numpy.random.Generator
            The random generator (seeded by the trace).
        """
        out: list[np.ndarray] = []
        p0 = self.problems[0]
        for _ in range(50 * count):
            xi = rng.uniform(0.0, 1.0, self.nv)
            k = p0.gains(xi)
            if self.keeps_margin(*k):
                out.append(xi)
                if len(out) == count:
                    break
        return out

    def _point(self, eps: float, starts: list[np.ndarray], least_travel: bool = False):
        """Best exact answer over the starts, with the outer ε correction of the KS gap."""
        best: _Answer | None = None
        iters = 0
        L = self.travel_limit
        target = eps * (1 - TRAVEL_TOL / 2)
        p0 = self.problems[0]
        for xi0 in starts:
            start = self.evaluate(*p0.gains(xi0))
            if start.status == "ok" and (least_travel or start.travel <= eps):
                # The start competes too: the NLP's answer is kept only where it is better.
                key = start.travel if least_travel else start.objective
                if best is None or key < (best.travel if least_travel else best.objective):
                    best = start
            eps_nlp = target + self._gap
            ans, gap = None, None
            for _ in range(self.settings.corrections + 1):
                xi, it, ks = self.solve(eps_nlp, xi0, least_travel)
                iters += it
                ans = self.evaluate(*p0.gains(xi))
                if ans.status == "unstable" or least_travel:
                    break
                gap = ks - ans.travel
                active = ks >= eps_nlp - 1e-4 * L
                if ans.travel <= eps and (not active or ans.travel >= eps * (1 - TRAVEL_TOL)):
                    break
                eps_nlp = target + max(gap, 0.0)
                xi0 = xi
            if ans is None or ans.status != "ok":
                continue
            if least_travel:
                key, best_key = ans.travel, (best.travel if best else math.inf)
            else:
                if ans.travel > eps:
                    continue
                if gap is not None:
                    self._gap = max(gap, 0.0)
                key, best_key = ans.objective, (best.objective if best else math.inf)
            if key < best_key:
                best = ans
        if best is not None:
            best = self.polish(best, eps, least_travel)
        return best, iters

    def polish(self, start: _Answer, eps: float, least_travel: bool = False) -> _Answer:
        """Polish a robust answer on every scenario's exact model (compass search).

        The robust counterpart of :meth:`workbench.pareto.ParetoProblem.polish`: where
        the NLP differentiates a surrogate element (the semi-active seat's memoryless MR
        model), its optimum, re-evaluated on Bouc–Wen, need not be Bouc–Wen's. A
        :func:`workbench.pareto.compass_search` in the scaled gains keeps a step that
        lowers the objective (the worst travel for ``least_travel``) while every
        scenario keeps status ``"ok"`` and the worst exact travel stays ≤ ε. The budget
        is the scenarios' ``polish_evaluations`` (``[pareto] polish``; 0 without a
        surrogate), counted in robust evaluations: each one simulates every scenario.

        Parameters
        ----------
        start
            The exact answer of the NLP (every scenario).
        eps
            Bound ε on the worst travel, m (not used for ``least_travel``).
        least_travel
            Minimise the worst travel instead of the objective (anchor No. 1).

        Returns
        -------
        _Answer
            The best exact answer found (``start`` when nothing beats it).
        """
        p0 = self.problems[0]
        return compass_search(
            start,
            p0.scaled(list(start.k)),
            p0.gains,
            self.evaluate,
            lambda a: a.objective,
            eps,
            p0.polish_evaluations,
            least_travel,
        )

    def _record(
        self, no: int, eps: float, ans: _Answer | None, iters: int, t0: float
    ) -> RobustPoint:
        """The point of an answer, reported as a progress line (the tracer's ``record``)."""
        seconds = time.perf_counter() - t0
        point = RobustPoint.of(no, eps, ans, iters, seconds, self.problems[0].space.names)
        self.progress(
            f"  robust {self.system} point {no}/{self.settings.points}: ε {eps * 1e3:.2f} mm -> "
            + (
                f"{self.objective} TFE {point.objective:.3f}, worst travel "
                f"{point.travel * 1e3:.2f} mm, "
                + (
                    f"k1 {point.k1:.0f} N/m, k2 {point.k2:.0f} N s/m"
                    if tuple(point.parameters) == ("k1", "k2")
                    else ", ".join(f"{n} {v:.4g}" for n, v in point.parameters.items())
                )
                if point.status == "optimal"
                else point.status
            )
            + f" ({seconds:.1f} s)"
        )
        return point

    # -- what the ε tracer asks (:class:`workbench.pareto.tracer.TracedProblem`) ----------
    def reset(self) -> None:
        """Forget the KS gap of earlier solves, this problem's and its scenarios'."""
        self._gap = 0.0
        for p in self.problems:
            p.reset()

    def solve_at(
        self,
        eps: float,
        starts: list[np.ndarray],
        least_travel: bool = False,
        gaps: list[float | None] | None = None,
    ) -> tuple[_Answer | None, int]:
        """The best exact answer over ``starts`` at ε, or ``None``; the iterations.

        Parameters
        ----------
        eps : float
            Bound ε on the worst travel, m.
        starts : list of numpy.ndarray
            Scaled starting gains ξ.
        least_travel : bool
            Solve anchor No. 1 (least worst travel) instead.
        gaps : list, optional
            Not used: every start begins from the last KS gap seen.

        Returns
        -------
        answer, iterations
            The best exact answer of every scenario and the Ipopt iterations.
        """
        return self._point(eps, starts, least_travel)

    def start_of(self, answer: _Answer) -> np.ndarray:
        """The scaled gains ξ of an answer.

        Parameters
        ----------
        answer : _Answer
            An exact answer.

        Returns
        -------
        numpy.ndarray
            ξ ∈ [0, 1]².
        """
        return self.problems[0].scaled(list(answer.k))

    def objective_of(self, answer: _Answer) -> float:
        """The worst (or mean) exact TFE of an answer.

        Parameters
        ----------
        answer : _Answer
            An exact answer.

        Returns
        -------
        float
            The objective (–).
        """
        return answer.objective

    def limit_starts(self) -> tuple[list[np.ndarray], int]:
        """Each scenario's own optimum at the limit, as starts of No. N.

        The robust optimum lies near the hardest scenario's (found from the same seeded
        random starts).

        Returns
        -------
        starts, iterations
            The scaled optima and the Ipopt iterations they took.
        """
        s, p0 = self.settings, self.problems[0]
        starts, iters = [], 0
        for p in self.problems:
            own, it = p.solve_point(
                self.travel_limit, self.random_starts(s.starts, np.random.default_rng(s.seed))
            )
            iters += it
            if own is not None:
                starts.append(p0.scaled(p.theta_of(own[0])))
        return starts, iters

    def trace(self) -> RobustFront:
        """Trace the robust front: both anchors, then ε spread between them (warm-started).

        The nominal front's walk (:class:`workbench.pareto.tracer.EpsilonTracer`), with
        each scenario's own optimum as a start of No. N and fresh random starts where a
        warm-started point only ties with the previous one (the warm-started NLPs may
        stop at max_iter far from a solution). Every trace starts from a clean KS gap,
        its own and its scenarios' (same study, same numbers, whatever was solved with
        this problem before).

        Returns
        -------
        RobustFront
            The front.
        """
        s = self.settings
        t_start = time.perf_counter()

        def failed(no: int) -> RobustPoint:
            nan = math.nan
            return RobustPoint(no, nan, nan, nan, nan, (), (), (), "failed", nan)

        tracer = EpsilonTracer(
            self, self.travel_limit, s.points, s.starts, s.seed, self._record, failed, True
        )
        points = tracer.trace()
        return RobustFront(
            design=self.design.name,
            system=self.system,
            objective=self.objective,
            masses=self.masses,
            points=tuple(points),
            travel_limit=self.travel_limit,
            margin=s.rule.describe(),
            seconds=time.perf_counter() - t_start,
        )
