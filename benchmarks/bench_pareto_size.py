"""The workbench's ε-constraint trace against NSGA-II and SLSQP at 2, 4, 6 and 8 variables.

Issue 18 item 4. For each system (``--systems``, default the semi-active and the active
seat of ``designs/seat_x_AT1x.toml``) and each size N (``--sizes``, default 2 and 4), a
variant of the design is written into a temporary directory (tracked files are never
touched) on a short record (``--window`` s, default 12, of which ``--transient`` s, default
2, are left out of every metric; the same for all three methods):

- N = 2: the default gains k1, k2 (F = k1 (q1 − qs) + k2 q̇1, paper eq. 4.14);
- N = 4: the same signals as a ``controller`` table (``k_deflection``,
  ``k_seat_velocity``), a 2nd-order low-pass on the seat velocity (``f_seat_velocity``
  Hz, ``zeta_seat_velocity``);
- N = 6: + the seat's c_s, d_s (``design_bounds``: cs 2–40 kN/m, ds 1 (semi-active, whose
  damper replaces d_s) or 100 to 8000 N s/m);
- N = 8: + a first-order compensator on the deflection (``k_c1`` N/m, ``f_c1`` Hz).

Three methods, each in its own spawned process, one after the other (one heavy job at a
time), each on one core (the workbench's trace is serial, so NSGA-II evaluates its
population serially too; ``OPENBLAS_NUM_THREADS`` and its kin are set to 1 where not
set):

- **workbench**: ``design.pareto_problem(system)`` and its ε walk
  (:class:`workbench.pareto.tracer.EpsilonTracer`: anchors, ε spread, warm starts, random
  starts, ε corrections, the polish), without what only reporting needs: no fresh-seed
  statistics, no delay-margin confirmation, no delay check (the tracer's points are taken
  as they come, not made into ``FrontPoint`` s).
- **SLSQP** (``scipy.optimize.minimize(method="SLSQP")``): the same problem object and the
  same walk (the same starts, warm starts along ε, ε corrections and polish), with every
  NLP solved by SLSQP instead of Ipopt: the same objective (TFE plus the flat direction's
  penalty, or the KS travel for No. 1) and constraints (KS travel ≤ ε, the margin rows),
  the TFE and KS travel from plain simulations of the NLP's loop (no sensitivities)
  differentiated by SLSQP's forward finite differences; the margin rows come with their
  exact Jacobian (a linear analysis, no simulation), as the workbench's NLP has them.
- **NSGA-II** (pymoo, the ``bench`` extra): population 10·N (``--pop-factor``), at most
  ``--max-gen`` (300) generations, seed ``--seed``, over the workbench's own scaled
  variables ξ ∈ [0, 1]^N; each individual evaluated by the exact model
  (``problem.evaluator_at(θ)``); objectives travel / limit and TFE; constraints the margin
  rule (status ``"ok"``) and travel ≤ limit. It stops early once it meets the 1 %
  criterion against the reference of every evaluation so far (all three methods'),
  unless ``--ga-full``.

Every exact evaluation of each method is logged with its time (from the start of that
method's search; setup — loading the design, building the problem and its NLP — is
timed apart). Afterwards the **reference front** is built from the feasible evaluations
(status ``"ok"``, travel ≤ limit) of all three, as the workbench places its points: τ_1 the
least travel any of them reached, τ_N the travel of the least TFE, τ_i evenly between,
and at each τ_i the least TFE of any evaluation with travel ≤ τ_i (1 + s), s = 0.1 % (the
workbench's own slack for No. 1's travel, half of ``TRAVEL_TOL``). A method meets the
criterion at the first time when at every τ_i one of its evaluations so far has travel
≤ τ_i (1 + s) and TFE within 1 % (and, printed too, 5 %) of the reference's.

Run: ``python benchmarks/bench_pareto.py --size 2`` or ``python
benchmarks/bench_pareto_size.py --sizes 2,4 --systems semi-active,active --window 12``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_pareto as bp  # noqa: E402 - the shared helpers (child processes, counting)

REPO = Path(__file__).resolve().parents[1]
DESIGN = REPO / "designs" / "seat_x_AT1x.toml"
SIZES = (2, 4, 6, 8)
TOLERANCES = (0.01, 0.05)  # TFE within 1 % (the criterion) and 5 %
TRAVEL_SLACK = 1e-3  # travel within 0.1 % above τ_i counts as "no more travel"
#: One BLAS thread per process: the workbench's trace is serial, and on a shared machine
#: OpenBLAS's threads contend (the margin Jacobian of a co-designed seat took 0.96 s for
#: three calls with the default threads under load, 0.10 s with one).
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
GOALS = {2: 1.0, 4: 5.0, 6: 5.0, 8: 20.0}  # NSGA-II / workbench time wanted (issue 18)


# -- the design variants -------------------------------------------------------------------
def variant_text(text: str, system: str, size: int, window: float, transient: float) -> str:
    """The design's TOML text as the variant of ``size`` decision variables.

    Parameters
    ----------
    text
        The design's TOML (``designs/seat_x_AT1x.toml``), its data paths relative.
    system
        The system varied (``"semi-active"``, ``"active"``, ``"ideal"``).
    size
        2, 4, 6 or 8 (module docstring).
    window
        Length of the record, s.
    transient
        Initial time left out of every metric, s.

    Returns
    -------
    str
        The variant: data paths absolute, the record ``window`` s long, one spread seed,
        the system's ``design_bounds`` and ``controller`` table as the size asks
        (``ValueError`` for a size not in :data:`SIZES`, a window not longer than the
        transient, or a design without the keys replaced).
    """
    if size not in SIZES:
        raise ValueError(f"--size {size}: expected one of {list(SIZES)}")
    if not window > transient >= 0:
        raise ValueError(f"--window {window:g} s must exceed --transient {transient:g} s")
    out = text.replace('"../data/', f'"{REPO}/data/')
    for old, new in (
        ("duration = 130.0", f"duration = {float(window)!r}"),
        ("transient = 10.0", f"transient = {float(transient)!r}"),
        ("[pareto]\n", "[pareto]\nspread_seeds = 1\n"),
        (f"\n[{system}]\n", f"\n[{system}]\n"),
    ):
        if old not in out:
            raise ValueError(f"the design has no {old.strip()!r} to set")
        out = out.replace(old, new, 1)
    if size >= 6:
        ds_low = 1.0 if system == "semi-active" else 100.0  # the MR damper replaces d_s = 0
        bounds = f"design_bounds = {{ cs = [2000.0, 40000.0], ds = [{ds_low!r}, 8000.0] }}"
        out = out.replace(f"\n[{system}]\n", f"\n[{system}]\n{bounds}\n", 1)
    if size >= 4:
        out += (
            f'\n[{system}.controller]\nsignals = ["deflection", "seat_velocity"]\n'
            "filter = { seat_velocity = { order = 2 } }\n"
        )
    if size >= 8:
        out += 'compensator = { signal = "deflection", order = 1 }\n'
    return out


# -- the criterion -------------------------------------------------------------------------
def reference_front(
    travel: np.ndarray, tfe: np.ndarray, points: int, slack: float = TRAVEL_SLACK
) -> tuple[np.ndarray, np.ndarray]:
    """The reference front of a set of feasible evaluations, placed as the workbench does.

    Parameters
    ----------
    travel
        Travels of the feasible evaluations, m.
    tfe
        Their TFE, –.
    points
        Points of the front (both anchors included, ≥ 2).
    slack
        Relative travel slack: "no more travel than τ" means travel ≤ τ (1 + slack).

    Returns
    -------
    taus, best
        τ_1 … τ_N (m): the least travel, evenly spaced up to the travel of the least TFE;
        and at each, the least TFE with travel ≤ τ_i (1 + slack).

    Examples
    --------
    >>> t, f = reference_front(np.array([1.0, 2.0, 3.0]), np.array([0.9, 0.5, 0.2]), 3)
    >>> t.tolist(), f.tolist()
    ([1.0, 2.0, 3.0], [0.9, 0.5, 0.2])
    """
    travel, tfe = np.asarray(travel, dtype=float), np.asarray(tfe, dtype=float)
    ok = np.isfinite(travel) & np.isfinite(tfe)
    travel, tfe = travel[ok], tfe[ok]
    if travel.size == 0:
        return np.zeros(0), np.zeros(0)
    best = np.flatnonzero(tfe == tfe.min())
    top = float(travel[best].min())
    taus = np.linspace(float(travel.min()), top, points)
    ref = np.array([tfe[travel <= tau * (1 + slack)].min() for tau in taus])
    return taus, ref


def time_to_criterion(
    t: np.ndarray,
    travel: np.ndarray,
    tfe: np.ndarray,
    taus: np.ndarray,
    ref: np.ndarray,
    tol: float,
    slack: float = TRAVEL_SLACK,
) -> tuple[float | None, int | None, float]:
    """When a method's evaluations first matched every reference point.

    Point i is matched by an evaluation with travel ≤ τ_i (1 + slack) and TFE ≤
    (1 + tol) ref_i; matching is for good once it happens, so the time is the latest of
    the points' first matches.

    Parameters
    ----------
    t
        Times of the method's feasible evaluations from the start of its search, s.
    travel
        Their travels, m.
    tfe
        Their TFE, –.
    taus
        The reference's travels, m (:func:`reference_front`).
    ref
        The reference's TFE at each.
    tol
        Relative TFE tolerance (0.01: within 1 %).
    slack
        Relative travel slack.

    Returns
    -------
    seconds, evaluations, excess
        The time (s) and the evaluations counted up to it (``None``, ``None`` when not
        met); and the worst relative TFE excess over the reference at the end (inf where
        a τ_i has no evaluation at no more travel).

    Examples
    --------
    >>> time_to_criterion(np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 1.0]),
    ...                   np.array([0.95, 0.5, 0.9]), np.array([1.0, 2.0]),
    ...                   np.array([0.9, 0.5]), 0.01)
    (3.0, 3, 0.0)
    """
    t, travel, tfe = (np.asarray(a, dtype=float) for a in (t, travel, tfe))
    first, excess = [], []
    for tau, f in zip(taus, ref, strict=True):
        within = travel <= tau * (1 + slack)
        excess.append(tfe[within].min() / f - 1.0 if within.any() else math.inf)
        hit = within & (tfe <= (1 + tol) * f)
        first.append(t[hit].min() if hit.any() else math.inf)
    worst = max(excess, default=math.inf)
    when = max(first, default=math.inf)
    if not math.isfinite(when):
        return None, None, float(worst)
    return float(when), int(np.sum(t <= when)), float(worst)


# -- the logs each side keeps --------------------------------------------------------------
class EvaluationLog:
    """Every exact evaluation of one side: time from the search's start (s), travel (m),
    TFE, feasible (status ``"ok"`` and travel ≤ the limit)."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        self.rows: list[tuple[float, float, float, bool]] = []
        self.t0 = time.perf_counter()

    def start(self) -> None:
        """The search starts now."""
        self.t0 = time.perf_counter()

    def add(self, ev: Any) -> Any:
        """Log an exact evaluation; return it.

        Parameters
        ----------
        ev
            A :class:`workbench.evaluation.GainEvaluation`.
        """
        ok = ev.status == "ok" and math.isfinite(ev.travel) and ev.travel <= self.limit
        self.rows.append((time.perf_counter() - self.t0, float(ev.travel), float(ev.tfe), ok))
        return ev

    def feasible(self) -> list[list[float]]:
        """``[t, travel, tfe]`` of the feasible evaluations."""
        return [[t, d, f] for t, d, f, ok in self.rows if ok]


def _load(path: str, system: str) -> tuple[Any, Any, float]:
    """The design, its problem (setup), and the setup's seconds."""
    from workbench.studies import load_design

    t0 = time.perf_counter()
    design = load_design(path)
    problem = design.pareto_problem(system, progress=bp._stderr)
    return design, problem, time.perf_counter() - t0


def _trace(problem: Any, log: EvaluationLog) -> list[dict[str, Any]]:
    """The ε walk of ``problem`` (its answers logged), without the reporting steps."""
    from workbench.pareto.tracer import EpsilonTracer

    inner = problem.evaluate_theta
    problem.evaluate_theta = lambda theta: log.add(inner(theta))

    def record(no: int, eps: float, ans: Any, iters: int, t0: float) -> dict[str, Any]:
        row = {"no": no, "eps": eps, "iterations": iters, "t": time.perf_counter() - log.t0}
        if ans is not None:
            row |= {"travel": ans.travel, "tfe": ans.tfe, "theta": problem.theta_of(ans).tolist()}
        bp._stderr(
            f"    point {no}: ε {eps * 1e3:.2f} mm -> "
            + (f"TFE {ans.tfe:.4f}, travel {ans.travel * 1e3:.2f} mm" if ans else "none")
            + f" ({row['t']:.1f} s)"
        )
        return row

    s = problem.settings
    tracer = EpsilonTracer(
        problem,
        problem.travel_limit,
        s.points,
        s.starts,
        s.seed,
        record,
        lambda no: {"no": no, "failed": True},
    )
    log.start()
    return tracer.trace()


def _side_result(method: str, log: EvaluationLog, setup: float, search: float, **kw: Any):
    return {
        "method": method,
        "setup_seconds": setup,
        "search_seconds": search,
        "evaluations_exact": len(log.rows),
        "feasible": log.feasible(),
        "peak_rss_mib": bp._peak_rss_mib(),
    } | kw


# -- the workbench ---------------------------------------------------------------------------
def _workbench_side(path: str, system: str, out: Any) -> None:
    design, problem, setup = _load(path, system)
    counter = bp._CountingShooting(problem.shooting.fn) if problem.shooting else None
    if counter is not None:
        problem.shooting.fn = counter
    log = EvaluationLog(problem.travel_limit)
    points = _trace(problem, log)
    search = time.perf_counter() - log.t0
    out.put(
        _side_result(
            "workbench",
            log,
            setup,
            search,
            evaluations=problem.evaluations,
            simulations_nlp=counter.calls if counter else 0,
            points=points,
            names=list(problem.space.names),
            n_margins=problem.n_margins,
        )
    )


# -- SLSQP with finite differences ------------------------------------------------------------
def value_function(problem: Any) -> Any:
    """ξ -> [TFE, KS travel (m)] of the problem's NLP by a plain simulation (no sensitivities).

    The same numbers as the NLP's single-shooting function (its loop, drive, transient,
    TFE reference and KS soft maximum), checked by the SLSQP side at its start.

    Parameters
    ----------
    problem
        A :class:`workbench.pareto.ParetoProblem` (single shooting).

    Returns
    -------
    casadi.Function
        ``xi -> [TFE, KS]``.
    """
    import casadi as ca

    from workbench.pareto.transcription import ks_soft_max

    loop, space = problem.nlp_loop, problem.space
    xi = ca.MX.sym("xi", space.size)
    theta = space.expr(xi)[0]
    nk = space.n_controller
    k = theta[:nk] if space.controlled else ca.DM.zeros(loop.n_gains)
    x0, W = ca.DM(loop.initial_state()), ca.DM(problem.W)
    if problem.p0 is not None:
        pv = ca.MX(ca.DM(problem.p0))
        for j, i in enumerate(problem.design_index):
            pv[i] = theta[nk + j]
        _, rows = loop.parametric_simulator(problem.n)(x0, W, k, pv)
    else:
        _, rows = loop.simulator(problem.n)(x0, W, k)
    rows = rows[:, problem.i0 :]
    d, aw = rows[1, :], rows[4, :]  # deflection, weighted seat acceleration (output_names)
    m = problem.n - problem.i0
    tfe = ca.sqrt(ca.sum2(aw**2) / m) / problem.aw_base
    ks, _ = ks_soft_max(d, problem.travel_limit, problem.settings.ks_rho)
    return ca.Function("nlp_values", [xi], [ca.vertcat(tfe, ks)])


class SlsqpSolve:
    """``problem.solve`` by SLSQP: the same NLP, finite differences for the simulation.

    Parameters
    ----------
    problem
        The :class:`workbench.pareto.ParetoProblem` whose ``solve`` it replaces.
    """

    def __init__(self, problem: Any) -> None:
        self.problem = problem
        self.values = value_function(problem)
        self.simulations = 0
        self.iterations = 0

    def check(self, xi: np.ndarray) -> float:
        """Largest relative difference to the NLP's own [TFE, KS] at ξ (one simulation each).

        Parameters
        ----------
        xi
            Scaled decision variables.
        """
        mine = np.array(self.values(xi)).ravel()
        theirs = np.array(self.problem.shooting.fn(xi)[0]).ravel()
        return float(np.max(np.abs(mine / theirs - 1.0)))

    def __call__(
        self, eps: float, xi0: np.ndarray, least_travel: bool = False
    ) -> tuple[np.ndarray, int, str, float]:
        """One NLP from ``xi0`` (the signature of ``ParetoProblem.solve``).

        Parameters
        ----------
        eps
            The NLP's travel bound ε, m.
        xi0
            Scaled start.
        least_travel
            Minimise the KS travel (No. 1) instead of TFE.
        """
        from scipy.optimize import minimize

        from workbench.pareto.flat import penalty

        pb, L = self.problem, self.problem.travel_limit
        cache: dict[bytes, np.ndarray] = {}

        def v(x: np.ndarray) -> np.ndarray:
            key = np.asarray(x, dtype=float).tobytes()
            if key not in cache:
                self.simulations += 1
                val = np.array(self.values(x)).ravel()
                cache[key] = np.where(np.isfinite(val), val, [1e3, 10 * L])  # diverged
            return cache[key]

        def fun(x: np.ndarray) -> float:
            if least_travel:
                return float(v(x)[1] / L)
            return float(v(x)[0] + penalty(pb, pb.gains(x)))

        cons: list[dict[str, Any]] = []
        if not least_travel:
            cons.append({"type": "ineq", "fun": lambda x: np.array([(eps - v(x)[1]) / L])})
        if pb.margins is not None:
            cons.append(
                {
                    "type": "ineq",
                    "fun": lambda x: -np.asarray(pb.margins.output(pb.gains(x))).ravel(),
                    "jac": lambda x: (
                        -np.asarray(pb.margins.jacobian(pb.gains(x)))
                        * pb.space.derivative(x)[None, :]
                    ),
                }
            )
        res = minimize(
            fun,
            np.clip(np.asarray(xi0, dtype=float), 0.0, 1.0),
            method="SLSQP",
            bounds=[(0.0, 1.0)] * pb.space.size,
            constraints=cons,
            options={"maxiter": pb.settings.max_iter, "ftol": 1e-6},
        )
        xi = np.clip(np.asarray(res.x, dtype=float), 0.0, 1.0)
        it = int(res.nit)
        self.iterations += it
        pb.evaluations += it + 1
        status = "Infeasible_Problem_Detected" if res.status == 4 else str(res.message)
        return xi, it, status, float(v(xi)[1])


def _slsqp_side(path: str, system: str, out: Any) -> None:
    design, problem, setup = _load(path, system)
    solver = SlsqpSolve(problem)
    t = time.perf_counter()
    diff = solver.check(np.full(problem.space.size, 0.5))
    if diff > 1e-9:
        raise SystemExit(f"SLSQP's values differ from the NLP's by {diff:.3g}")
    setup += time.perf_counter() - t
    solver.simulations = 0
    problem.solve = solver
    log = EvaluationLog(problem.travel_limit)
    points = _trace(problem, log)
    search = time.perf_counter() - log.t0
    out.put(
        _side_result(
            "slsqp",
            log,
            setup,
            search,
            evaluations=problem.evaluations,
            simulations_nlp=solver.simulations,
            iterations=solver.iterations,
            points=points,
            check=diff,
        )
    )


# -- NSGA-II ---------------------------------------------------------------------------------
def _nsga2_side(
    path: str,
    system: str,
    pop: int,
    max_gen: int,
    seed: int,
    prior: list[list[float]],
    stop_early: bool,
    out: Any,
) -> None:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.config import Config
    from pymoo.core.problem import Problem
    from pymoo.core.termination import TerminateIfAny, Termination
    from pymoo.optimize import minimize
    from pymoo.termination.max_gen import MaximumGenerationTermination

    Config.warnings["not_compiled"] = False
    design, problem, setup = _load(path, system)
    space, limit = problem.space, problem.travel_limit
    log = EvaluationLog(limit)
    points = problem.settings.points
    before = np.array(prior, dtype=float).reshape(-1, 3)
    state = {"generation": 0}

    class Search(Problem):
        """ξ ∈ [0, 1]^N -> (travel / limit, TFE), constraints ≤ 0 (margin rule, travel)."""

        def __init__(self) -> None:
            super().__init__(n_var=space.size, n_obj=2, n_ieq_constr=2, xl=0.0, xu=1.0)

        def _evaluate(self, X: np.ndarray, out: dict, *args: Any, **kwargs: Any) -> None:
            F, G = np.empty((len(X), 2)), np.empty((len(X), 2))
            for i, xi in enumerate(X):
                theta = space.values(xi)
                evaluator = problem.evaluator_at(theta)
                ev = log.add(evaluator(*space.gains(theta)))
                g = bp.margin_violation(evaluator, ev)
                if ev.status == "unstable" or not math.isfinite(ev.travel):
                    F[i], G[i] = 10.0, [max(g, 1.0), 10.0]
                else:
                    F[i], G[i] = [ev.travel / limit, ev.tfe], [g, ev.travel / limit - 1.0]
            out["F"], out["G"] = F, G

    class Matched(Termination):
        """Stops once every reference point is matched to 1 % (when ``stop_early``)."""

        def _update(self, algorithm: Any) -> float:
            state["generation"] = int(algorithm.n_gen)
            mine = np.array(log.feasible(), dtype=float).reshape(-1, 3)
            if not stop_early or not len(mine):
                return 0.0
            both = np.vstack([before, mine])
            taus, ref = reference_front(both[:, 1], both[:, 2], points)
            sec, _, excess = time_to_criterion(*mine.T, taus, ref, TOLERANCES[0])
            bp._stderr(
                f"    NSGA-II generation {algorithm.n_gen}: {len(log.rows)} evaluations, worst "
                f"excess {excess * 100:+.2f} % ({time.perf_counter() - log.t0:.1f} s)"
            )
            return 1.0 if sec is not None else 0.0

    log.start()
    minimize(
        Search(),
        NSGA2(pop_size=pop),
        TerminateIfAny(Matched(), MaximumGenerationTermination(max_gen)),
        seed=seed,
        verbose=False,
    )
    search = time.perf_counter() - log.t0
    out.put(_side_result("nsga2", log, setup, search, generations=state["generation"], pop=pop))


# -- the run and its report -----------------------------------------------------------------
def _criteria(side: dict[str, Any], taus: np.ndarray, ref: np.ndarray) -> dict[str, Any]:
    """Time, evaluations and end excess of one side for each tolerance."""
    rows = np.array(side["feasible"], dtype=float).reshape(-1, 3)
    out = {}
    for tol in TOLERANCES:
        sec, n, excess = time_to_criterion(*rows.T, taus, ref, tol)
        out[f"{tol:g}"] = {"seconds": sec, "evaluations": n, "excess_end": excess}
    return out


def run_case(path: Path, system: str, size: int, args: Any) -> dict[str, Any]:
    """The three methods on one variant, one after the other; the criteria computed after.

    Parameters
    ----------
    path
        The variant's TOML.
    system
        The system.
    size
        Its number of decision variables.
    args
        The parsed options (``pop_factor``, ``max_gen``, ``seed``, ``ga_full``).

    Returns
    -------
    dict
        ``{"system", "size", "names", "reference", "sides": {method: side}}``, each side
        with its ``criteria``.
    """
    bp._stderr(f"== {system}, N = {size}: workbench")
    wb = bp._in_child(_workbench_side, str(path), system)
    if len(wb["names"]) != size:
        raise SystemExit(f"the variant varies {wb['names']}, not {size} variables")
    bp._stderr(f"== {system}, N = {size}: SLSQP with finite differences")
    sq = bp._in_child(_slsqp_side, str(path), system)
    bp._stderr(f"== {system}, N = {size}: NSGA-II")
    prior = wb["feasible"] + sq["feasible"]
    pop = args.pop_factor * size
    ga = bp._in_child(
        _nsga2_side, str(path), system, pop, args.max_gen, args.seed, prior, not args.ga_full
    )
    sides = {"workbench": wb, "slsqp": sq, "nsga2": ga}
    every = np.array(prior + ga["feasible"], dtype=float).reshape(-1, 3)
    taus, ref = reference_front(every[:, 1], every[:, 2], len(wb["points"]))
    for side in sides.values():
        side["criteria"] = _criteria(side, taus, ref)
    return {
        "system": system,
        "size": size,
        "names": wb["names"],
        "reference": {"travel": taus.tolist(), "tfe": ref.tolist()},
        "sides": sides,
    }


def _ratio(other: dict[str, Any], wb: dict[str, Any], tol: str) -> str:
    """``other``'s time to the criterion over the workbench's (a bound where one is not met)."""
    a, b = other["criteria"][tol]["seconds"], wb["criteria"][tol]["seconds"]
    if b is None:
        return "wb not met" if a is None else "< " + f"{a / wb['search_seconds']:.2f}x"
    if a is None:
        return f"> {other['search_seconds'] / b:.2f}x"
    return f"{a / b:.2f}x"


def report(case: dict[str, Any], args: Any) -> None:
    """Print one case: the reference, and per method times, evaluations and ratios.

    Parameters
    ----------
    case
        What :func:`run_case` returned.
    args
        The parsed options (``window``, ``transient``).
    """
    taus, ref = (np.array(case["reference"][k]) for k in ("travel", "tfe"))
    sides = case["sides"]
    wb = sides["workbench"]
    print(
        f"\n{case['system']}, N = {case['size']} ({', '.join(case['names'])}); record "
        f"{args.window:g} s at 500 Hz, the first {args.transient:g} s left out"
    )
    print(
        f"  reference ({len(taus)} points, the best of all three): travel "
        f"{taus[0] * 1e3:.2f}-{taus[-1] * 1e3:.2f} mm, TFE {ref[0]:.4f}-{ref[-1]:.4f}"
    )
    head = f"  {'method':<22} {'setup s':>7} {'search s':>8} {'sims':>6} {'exact':>6}"
    print(head + "   to 1 %: s  evals  wb ratio   to 5 %: s  evals  wb ratio  worst at end")
    labels = {
        "workbench": "workbench (Ipopt)",
        "slsqp": "SLSQP (finite diff.)",
        "nsga2": f"NSGA-II (pop {sides['nsga2']['pop']}, {sides['nsga2']['generations']} g)",
    }
    for name, side in sides.items():
        sims = side.get("simulations_nlp", 0)
        line = (
            f"  {labels[name]:<22} {side['setup_seconds']:7.1f} {side['search_seconds']:8.1f} "
            f"{sims:6d} {side['evaluations_exact']:6d}"
        )
        for tol in (f"{t:g}" for t in TOLERANCES):
            c = side["criteria"][tol]
            ratio = "1" if name == "workbench" else _ratio(side, wb, tol)
            if c["seconds"] is None:
                line += f" {'not met':>11} {'':>6} {ratio:>9}"
            else:
                line += f" {c['seconds']:11.1f} {c['evaluations']:6d} {ratio:>9}"
        print(line + f"  {side['criteria']['0.01']['excess_end'] * 100:+10.2f} %")
    goal = GOALS[case["size"]]
    ga = _ratio(sides["nsga2"], wb, "0.01")
    sq = _ratio(sides["slsqp"], wb, "0.01")
    print(
        f"  issue 18 goals at 1 %: NSGA-II / workbench >= {goal:g}x: {ga}; "
        f"SLSQP / workbench > 1x: {sq}"
    )


def summary(cases: list[dict[str, Any]]) -> None:
    """Print one line per case: the times to 1 % and the ratios to the workbench's.

    Parameters
    ----------
    cases
        What :func:`run_case` returned, in the order run.
    """
    print("\nsummary, to 1 % (search seconds; ratio: the other's time / the workbench's)")
    cols = ("workbench", "SLSQP", "ratio", "NSGA-II", "ratio")
    print(f"  {'system':<12} {'N':>2} " + " ".join(f"{c:>9}" for c in cols))
    for c in cases:
        s = c["sides"]
        wb = s["workbench"]

        def sec(side: dict[str, Any]) -> str:
            v = side["criteria"]["0.01"]["seconds"]
            return "not met" if v is None else f"{v:.1f}"

        print(
            f"  {c['system']:<12} {c['size']:>2} {sec(wb):>9} {sec(s['slsqp']):>9} "
            f"{_ratio(s['slsqp'], wb, '0.01'):>9} {sec(s['nsga2']):>9} "
            f"{_ratio(s['nsga2'], wb, '0.01'):>9}"
        )


def main(argv: list[str] | None = None) -> int:
    """Run the cases and print the report (``--json FILE`` also writes it).

    Parameters
    ----------
    argv
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 when every case ran; 2 for a bad option or without pymoo.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, action="append", help="N (repeatable): 2, 4, 6, 8")
    ap.add_argument("--sizes", default="", help="comma-separated N (default 2,4)")
    ap.add_argument("--systems", default="semi-active,active", help="comma-separated systems")
    ap.add_argument("--design", default=str(DESIGN), help="the design (default AT1x)")
    ap.add_argument("--window", type=float, default=12.0, help="record length, s")
    ap.add_argument("--transient", type=float, default=2.0, help="left out of metrics, s")
    ap.add_argument("--pop-factor", type=int, default=10, help="NSGA-II population / N")
    ap.add_argument("--max-gen", type=int, default=300, help="NSGA-II generation cap")
    ap.add_argument("--seed", type=int, default=1, help="NSGA-II seed")
    ap.add_argument("--ga-full", action="store_true", help="NSGA-II to its generation cap")
    ap.add_argument("--json", default="", help="also write every case to this JSON file")
    args = ap.parse_args(argv)
    sizes = list(args.size or []) + [int(s) for s in args.sizes.split(",") if s.strip()]
    sizes = sizes or [2, 4]
    systems = [s.strip() for s in args.systems.split(",") if s.strip()]
    try:
        import pymoo  # noqa: F401 - the benchmark-only extra
    except ImportError:
        print("pymoo is missing: pip install -e '.[bench]'", file=sys.stderr)
        return 2
    for var in BLAS_THREADS:  # the children: one core each (numpy reads it at import)
        os.environ.setdefault(var, "1")
    text = Path(args.design).read_text()
    cases = []
    load = os.getloadavg()
    print(
        f"bench_pareto --size: {Path(args.design).name}, systems {systems}, sizes {sizes}; "
        f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start; "
        f"{time.strftime('%Y-%m-%d %H:%M')}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for system in systems:
            for size in sizes:
                try:
                    variant = variant_text(text, system, size, args.window, args.transient)
                except ValueError as err:
                    print(f"error: {err}", file=sys.stderr)
                    return 2
                path = Path(tmp) / f"{system}_{size}.toml"
                path.write_text(variant)
                cases.append(run_case(path, system, size, args))
                report(cases[-1], args)
    summary(cases)
    load = os.getloadavg()
    print(
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the end; Python "
        f"{platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(cases, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
