"""The estimate of the limit: the element's own non-linear model, its input the decision.

For an element whose dynamics are not affine (the MR damper's fitted modified Bouc–Wen
model, docs/science.md §5; the muscle pair behind its valves) the non-causal problem of
:mod:`workbench.limit.problem` is posed on the element's own model: the decision
variables are the element's inputs u_0 … u_{K−1} on the controller's sample grid within
:meth:`~workbench.actuators.base.ControlElement.input_bounds` (for the damper the coil
current on [0, current_max], the off-state included), passed through the loop's hold and
delay (:func:`workbench.limit.discrete.hold_schedule`), driving the element's states
(y, z and a coil lag where the element has one) and the body. The plant sample is the
loop's own discretisation: classical RK4 with ``substeps`` steps a sample and the base
motion linear within it, split at the delay's remainder as the loop splits it
(:func:`workbench.closed_loop.step.build_step`); the seat acceleration at a sample is the
loop's, with the input acting at its start. The weighting filter, the window, its rest
state and warm-up, the travel bounds (ε on the evaluated samples, the free stroke before)
and the objective (TFE²) are the bound's.

Transcribed by multiple shooting of one sample: the body and element states and the
filter states of every sample are variables (scaled by their magnitudes), the sample's
RK4 map and the filter's recursion equality constraints; Ipopt through CasADi with exact
sparse first and second derivatives. The problem is non-convex: it is solved locally
from several starts (the relaxed bound's force mapped to an input by the element's
inverse model along a forward simulation, a constant mid-range input, seeded random
inputs), each start's initial guess the simulation of its inputs; the best optimum is
the **estimate** (kind ``estimate``), not a bound. Its TFE and travel are those of its
inputs re-simulated through the same discretisation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement, force_on_mass
from workbench.closed_loop.integration import rk4_step
from workbench.controller import ControlStrategy
from workbench.errors import InputError
from workbench.limit.discrete import filter_states, hold_schedule
from workbench.limit.result import LimitPoint
from workbench.limit.window import RecordWindow
from workbench.plant import Plant
from workbench.timing import LoopTiming
from workbench.weighting import discretize

__all__ = ["ElementEstimate", "EstimateTrajectory", "EstimateSolution", "ESTIMATE_OPTIONS"]

#: Ipopt's options for the estimate (a non-convex NLP: exact gradients and Jacobians, a
#: limited-memory Hessian, adaptive barrier). The exact Hessian of the damper's |ẋ − ẏ|
#: is zero on either side of its kink and tells Ipopt nothing of it; with it, on the 0.6 s
#: test window (2 starts, 100 iterations) the best TFE was 0.84006 and the NLP's own force
#: missed its re-simulation by 2.4e-4; with L-BFGS 0.83977 and 2.1e-6 in less time (4.8 s
#: against 6.5 s), and 5e-10 after 1000 iterations (tests/test_limit_estimate.py).
ESTIMATE_OPTIONS = {
    "ipopt.hessian_approximation": "limited-memory",
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-11,
    "ipopt.acceptable_tol": 1e-6,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",  # no banner: ``--json`` prints one object on stdout
    "ipopt.mu_strategy": "adaptive",
    "ipopt.max_iter": 100,
    "print_time": False,
}

#: The starts: ``bound`` (the relaxed bound's force through the inverse model), ``mid``
#: (the input at the middle of its range), ``random`` (seeded uniform inputs).
START_KINDS = ("bound", "mid", "random")


@dataclass(frozen=True)
class EstimateTrajectory:
    """A window simulated through the element's model and the loop's discretisation.

    Attributes
    ----------
    xc
        (n, nx + ns) body and element states per sample.
    acc, weighted
        (n,) seat acceleration and its weighted value, m/s².
    deflection
        (n,) q1 − qs, m.
    force
        (n,) the element force at each sample's start (N, tension positive).
    tfe
        TFE over the evaluated samples (–).
    travel
        Max |q1 − qs| over the evaluated samples, m.
    """

    xc: np.ndarray
    acc: np.ndarray
    weighted: np.ndarray
    deflection: np.ndarray
    force: np.ndarray
    tfe: float
    travel: float


@dataclass(frozen=True)
class EstimateSolution:
    """The NLP's own values at its last iterate of the best start (the NLP's states may
    miss its dynamics by Ipopt's constraint violation when it stopped at its iteration
    limit).

    Attributes
    ----------
    commands
        (K, nu) the inputs, the element input's unit.
    xc
        (n, nx + ns) the NLP's states per sample.
    force
        (n,) the NLP's element force per sample, N (tension positive).
    start
        Which start gave it (:data:`START_KINDS`).
    """

    commands: np.ndarray
    xc: np.ndarray
    force: np.ndarray
    start: str


class ElementEstimate:
    """The limit on the element's own model (kind ``estimate``), solved from several starts.

    Parameters
    ----------
    plant
        The LFT plant beside the element (eqs 4.3–4.13).
    element
        The control element (e.g. the fitted ``bouc_wen_modified`` damper).
    p
        Its parameter vector (SI).
    window
        The window of the record (as the bound's).
    timing
        The loop's hold and delay.
    substeps
        RK4 steps a plant sample (the loop's, :attr:`ClosedLoop.substeps`).
    rest
        (nu,) the input at rest before the first command acts (the loop's rest command).
    free_stroke
        The travel bound during the warm-up, m, or ``None``.
    label
        The system's name, for messages.
    starts
        Number of starts (≥ 1): ``bound``, ``mid``, then seeded ``random`` ones.
    seed
        Seed of the random starts.
    iterations
        Ipopt's iteration limit per start (default 100, ``ipopt.max_iter``).
    bound
        ``bound(epsilon)``: the relaxed bound's point at ε (its commands the element
        force per plant sample, N), or ``None``. Its optimum seeds the ``bound`` start;
        where it is ``infeasible`` the estimate is too (the relaxation holds every force
        sequence of the element, up to the force's variation within a sample).
    """

    kind = "estimate"

    def __init__(
        self,
        plant: Plant,
        element: ControlElement,
        p: np.ndarray,
        window: RecordWindow,
        timing: LoopTiming,
        substeps: int = 1,
        rest: np.ndarray | None = None,
        free_stroke: float | None = None,
        label: str = "",
        starts: int = 3,
        seed: int = 0,
        iterations: int = 100,
        bound: Callable[[float], LimitPoint] | None = None,
    ) -> None:
        if int(starts) < 1:
            raise InputError(f"limit {label}: the estimate needs at least 1 start, not {starts}")
        self.plant, self.element, self.p = plant, element, np.asarray(p, float)
        self.window, self.timing, self.label = window, timing, label
        self.substeps = int(substeps)
        lo, hi = element.input_bounds()
        self.lo, self.hi = np.asarray(lo, float).ravel(), np.asarray(hi, float).ravel()
        self.nu = self.lo.size
        self.rest = self.lo.copy() if rest is None else np.asarray(rest, float).ravel()
        self.free_stroke = None if free_stroke is None else float(free_stroke)
        self.n_starts, self.seed, self.bound = int(starts), int(seed), bound
        if int(iterations) < 1:
            raise InputError(f"limit {label}: --iterations {iterations}: at least 1")
        self.iterations = int(iterations)
        self.schedule = hold_schedule(window.n, timing)
        self.filter = discretize(window.weighting, window.fs)
        self.aw_base = window.aw_base
        self.nx, self.ns = plant.nx, len(element.states)
        s0 = element.initial_state(0.0, 0.0, self.rest, self.p)
        self.x0 = np.concatenate([np.zeros(self.nx), np.asarray(ca.DM(s0), float).ravel()])
        self._step, self._out = self._functions()
        self._sim = self._step.mapaccum(window.n - 1)
        self.solution: EstimateSolution | None = None  # the best optimum of the last solve
        self.scales = self._scales()

    @property
    def n_commands(self) -> int:
        """K: the commands that act within the window."""
        return self.schedule.commands

    def _rhs(self, xc: ca.SX, w: ca.SX, u: ca.SX) -> ca.SX:
        """d xc / dt of the body and the element for base motion w and held input u."""
        x, s = xc[: self.nx], xc[self.nx :]
        d, v = x[0] - w[0], x[1] - w[1]
        pd = ca.DM(self.p)
        fa = force_on_mass(self.element.force(s, u, d, v, pd))
        pl = self.plant
        dx = ca.DM(pl.A) @ x + ca.DM(pl.Bs) @ w + ca.DM(pl.Ba) @ fa
        if self.ns == 0:
            return dx
        return ca.vertcat(dx, self.element.dynamics(s, u, d, v, pd))

    def _functions(self) -> tuple[ca.Function, ca.Function]:
        """The sample map ``(xc, ue, ul, w0, w1) -> xc⁺`` and ``(xc, ue, w) -> (acc, d, F)``."""
        nc = self.nx + self.ns
        xc, w0, w1 = ca.SX.sym("xc", nc), ca.SX.sym("w0", 2), ca.SX.sym("w1", 2)
        ue, ul = ca.SX.sym("ue", self.nu), ca.SX.sym("ul", self.nu)
        h = 1.0 / self.window.fs
        m, frac = self.timing.plant_delay
        if frac > 0:  # the loop's split of the sample at the delay's remainder
            f = frac / h
            n1 = max(1, math.ceil(self.substeps * f - 1e-9))
            n2 = max(1, math.ceil(self.substeps * (1 - f) - 1e-9))
            wf = (1 - f) * w0 + f * w1
            mid = rk4_step(lambda z, w: self._rhs(z, w, ue), xc, w0, wf, frac, n1)
            nxt = rk4_step(lambda z, w: self._rhs(z, w, ul), mid, wf, w1, h - frac, n2)
        else:
            nxt = rk4_step(lambda z, w: self._rhs(z, w, ul), xc, w0, w1, h, self.substeps)
        step = ca.Function("estimate_sample", [xc, ue, ul, w0, w1], [nxt])
        x, s = xc[: self.nx], xc[self.nx :]
        d, v = x[0] - w0[0], x[1] - w0[1]
        force = self.element.force(s, ue, d, v, ca.DM(self.p))
        pl = self.plant
        acc = ca.DM(pl.C1[:1]) @ x + ca.DM(pl.D1s[:1]) @ w0 + ca.DM(pl.D1a[:1]) @ (-force)
        out = ca.Function("estimate_out", [xc, ue, w0], [acc, d, force])
        return step, out

    def inputs(self, commands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(nu, n) early and late inputs of each plant sample for the commands.

        Parameters
        ----------
        commands
            (K, nu) or (K,) the commands, the input's unit.
        """
        c = np.asarray(commands, float).reshape(self.n_commands, self.nu)
        full = np.vstack([self.rest[None, :], c])
        return full[self.schedule.early].T, full[self.schedule.late].T

    def simulate(self, commands: np.ndarray) -> EstimateTrajectory:
        """The window under the commands, through the sample map.

        Parameters
        ----------
        commands
            (K, nu) or (K,) the commands, the input's unit.
        """
        ue, ul = self.inputs(commands)
        W = self.window.w.T
        xs = np.asarray(self._sim(self.x0, ue[:, :-1], ul[:, :-1], W[:, :-1], W[:, 1:]))
        xc = np.column_stack([self.x0, xs]).T
        acc, d, force = (
            np.asarray(o, float).ravel() for o in self._out.map(self.window.n)(xc.T, ue, W)
        )
        f = self.filter
        aw = filter_states(f, acc) @ f.C[0] + f.D[0, 0] * acc
        i0 = self.window.first
        tfe = float(np.sqrt(np.mean(aw[i0:] ** 2)) / self.aw_base)
        travel = float(np.abs(d[i0:]).max())
        return EstimateTrajectory(xc, acc, aw, d, force, tfe, travel)

    def _scales(self) -> dict[str, np.ndarray]:
        """Magnitudes of the states and the filter states under the off and mid inputs."""
        nc = self.nx + self.ns
        zs, xs = np.zeros(nc), np.zeros(self.filter.order)
        for u in (self.lo, 0.5 * (self.lo + self.hi), self.hi):
            tr = self.simulate(np.tile(u, (self.n_commands, 1)))
            if not np.all(np.isfinite(tr.xc)):
                continue
            zs = np.maximum(zs, np.abs(tr.xc).max(axis=0))
            xs = np.maximum(xs, np.abs(filter_states(self.filter, tr.acc)).max(axis=0))
        u = np.maximum(np.maximum(np.abs(self.lo), np.abs(self.hi)), 1e-12)
        return {"xc": np.maximum(zs, 1e-9), "xf": np.maximum(xs, 1e-9), "u": u}

    def _solver(self) -> ca.Function:
        """The NLP (built once; ε only moves the travel's variable bounds)."""
        if getattr(self, "_nlp", None) is not None:
            return self._nlp
        n, nu, K = self.window.n, self.nu, self.n_commands
        nc, no = self.nx + self.ns, self.filter.order
        sx, sf, su = (ca.DM(self.scales[k]) for k in ("xc", "xf", "u"))
        U = ca.MX.sym("U", nu, K)
        X = ca.MX.sym("X", nc, n)
        XF = ca.MX.sym("XF", no, n)
        full = ca.horzcat(ca.DM(self.rest[:, None]), U * ca.repmat(su, 1, K))
        ue = full[:, self.schedule.early.tolist()]
        ul = full[:, self.schedule.late.tolist()]
        Xs = X * ca.repmat(sx, 1, n)
        XFs = XF * ca.repmat(sf, 1, n)
        W = ca.DM(self.window.w.T)
        nxt = self._step.map(n - 1)(Xs[:, :-1], ue[:, :-1], ul[:, :-1], W[:, :-1], W[:, 1:])
        shoot = (nxt - Xs[:, 1:]) / ca.repmat(sx, 1, n - 1)
        acc, _, _ = self._out.map(n)(Xs, ue, W)
        f = self.filter
        rec = XFs[:, 1:] - (ca.DM(f.A) @ XFs[:, :-1] + ca.DM(f.B) @ acc[:, :-1])
        rec = rec / ca.repmat(sf, 1, n - 1)
        aw = ca.DM(f.C) @ XFs + f.D[0, 0] * acc
        i0 = self.window.first
        obj = ca.sumsqr(aw[:, i0:]) / (self.aw_base**2 * (n - i0))
        nlp = {
            "x": ca.vertcat(ca.vec(U), ca.vec(X), ca.vec(XF)),
            "f": obj,
            "g": ca.vertcat(ca.vec(shoot), ca.vec(rec)),
        }
        opts = ESTIMATE_OPTIONS | {"ipopt.max_iter": self.iterations}
        self._nlp = ca.nlpsol("limit_estimate", "ipopt", nlp, opts)
        self._residual = ca.Function("estimate_residual", [nlp["x"]], [nlp["g"]])
        return self._nlp

    def residual(self, commands: np.ndarray) -> float:
        """Max |g| of the NLP's dynamics constraints (scaled) at the commands and their
        simulation (:meth:`simulate`): zero to round-off when the NLP transcribes the
        same discretisation.

        Parameters
        ----------
        commands
            (K, nu) or (K,) the commands, the input's unit (within their range).
        """
        self._solver()
        return float(np.abs(np.asarray(self._residual(self._guess(commands)))).max())

    def _bounds(self, epsilon: float) -> tuple[np.ndarray, np.ndarray]:
        """lbx, ubx: the inputs' range, the rest state, ε and the free stroke on q1."""
        n, K = self.window.n, self.n_commands
        nc, no = self.nx + self.ns, self.filter.order
        su, sx = self.scales["u"], self.scales["xc"]
        lu = np.tile((self.lo / su)[:, None], (1, K)).T.ravel()
        hu = np.tile((self.hi / su)[:, None], (1, K)).T.ravel()
        lx, hx = np.full((nc, n), -np.inf), np.full((nc, n), np.inf)
        qs, i0 = self.window.qs, self.window.first
        lx[0, i0:], hx[0, i0:] = qs[i0:] - epsilon, qs[i0:] + epsilon
        if self.free_stroke is not None:
            lx[0, :i0], hx[0, :i0] = qs[:i0] - self.free_stroke, qs[:i0] + self.free_stroke
        lx[:, 0] = hx[:, 0] = self.x0
        lx, hx = lx / sx[:, None], hx / sx[:, None]
        lf, hf = np.full((no, n), -np.inf), np.full((no, n), np.inf)
        lf[:, 0] = hf[:, 0] = 0.0
        lbx = np.concatenate([lu, lx.T.ravel(), lf.T.ravel()])
        ubx = np.concatenate([hu, hx.T.ravel(), hf.T.ravel()])
        return lbx, ubx

    def _guess(self, commands: np.ndarray) -> np.ndarray:
        """The scaled initial guess: the commands and their simulation's states."""
        c = np.clip(np.asarray(commands, float).reshape(self.n_commands, self.nu), self.lo, self.hi)
        tr = self.simulate(c)
        xf = filter_states(self.filter, tr.acc)
        return np.concatenate(
            [
                (c / self.scales["u"]).ravel(),
                (tr.xc / self.scales["xc"]).ravel(),
                (xf / self.scales["xf"]).ravel(),
            ]
        )

    def tracking_commands(self, force: np.ndarray) -> np.ndarray:
        """(K, nu) inputs that track an element force per plant sample (N) by the inverse
        model (:class:`workbench.controller.ControlStrategy`) along a forward simulation:
        each command is the input that gives the force of the first sample it acts on, at
        that sample's state.

        Parameters
        ----------
        force
            (n,) the element force wanted at each plant sample, N (tension positive).
        """
        strat = ControlStrategy(self.element, self.p)
        fa, s = ca.SX.sym("fa"), ca.SX.sym("s", self.ns)
        d, v = ca.SX.sym("d"), ca.SX.sym("v")
        cmd = ca.Function("track", [fa, s, d, v], [strat.command(fa, s, d, v)])
        cmds = np.tile(0.5 * (self.lo + self.hi), (self.n_commands, 1))
        done = np.zeros(self.n_commands, bool)
        xc, W = self.x0.copy(), self.window.w
        for i in range(self.window.n - 1):
            for j in {int(self.schedule.early[i]), int(self.schedule.late[i])}:
                if j >= 1 and not done[j - 1]:
                    d_i, v_i = xc[0] - W[i, 0], xc[1] - W[i, 1]
                    u = cmd(force_on_mass(force[i]), xc[self.nx :], d_i, v_i)
                    cmds[j - 1] = np.clip(np.asarray(u, float).ravel(), self.lo, self.hi)
                    done[j - 1] = True
            full = np.vstack([self.rest[None, :], cmds])
            ue, ul = full[self.schedule.early[i]], full[self.schedule.late[i]]
            xc = np.asarray(self._step(xc, ue, ul, W[i], W[i + 1]), float).ravel()
        return cmds

    def starts(
        self, epsilon: float, bound: LimitPoint | None = None
    ) -> list[tuple[str, np.ndarray]]:
        """The seeded starts at ε (m): (kind, (K, nu) commands), ``n_starts`` of them.

        Parameters
        ----------
        epsilon
            Travel limit, m.
        bound
            The relaxed bound's point at ε, or ``None`` (no ``bound`` start).
        """
        out: list[tuple[str, np.ndarray]] = []
        if bound is not None and bound.commands is not None:
            force = np.asarray(bound.commands, float)[: self.window.n]
            out.append(("bound", self.tracking_commands(force)))
        out.append(("mid", np.tile(0.5 * (self.lo + self.hi), (self.n_commands, 1))))
        rng = np.random.default_rng(self.seed)
        while len(out) < self.n_starts:
            out.append(("random", rng.uniform(self.lo, self.hi, (self.n_commands, self.nu))))
        return out[: self.n_starts]

    def fixed_travel_excess(self, epsilon: float) -> str | None:
        """Why ε (m) cannot be held on the samples no command reaches, or ``None``.

        The states up to the first plant sample a command acts on follow from the rest
        state and the rest input alone (the loop's delay): a deflection there beyond ε
        (evaluated samples) or beyond the free stroke (warm-up) makes every input
        sequence infeasible.

        Parameters
        ----------
        epsilon
            Travel limit, m.
        """
        acting = np.flatnonzero((self.schedule.early >= 1) | (self.schedule.late >= 1))
        last = int(acting[0]) if acting.size else self.window.n - 1
        d = self.simulate(np.tile(self.rest, (self.n_commands, 1))).deflection[: last + 1]
        i0 = self.window.first
        limit = np.full(d.size, epsilon)
        if self.free_stroke is not None:
            limit[: min(i0, d.size)] = self.free_stroke
        else:
            limit[: min(i0, d.size)] = np.inf
        over = np.flatnonzero(np.abs(d) > limit)
        if over.size == 0:
            return None
        k = int(over[0])
        return (
            f"sample {k}: |q1 - qs| = {abs(d[k]) * 1e3:.3g} mm before any command acts "
            f"(the loop's delay) exceeds {limit[k] * 1e3:.3g} mm"
        )

    def feasible(self, traj: EstimateTrajectory, epsilon: float) -> bool:
        """Whether a simulated window keeps |q1 − qs| ≤ ε (m) after the warm-up and within
        the free stroke during it (to a relative 1e-9).

        Parameters
        ----------
        traj
            A simulated window (:meth:`simulate`).
        epsilon
            Travel limit, m.
        """
        if not np.all(np.isfinite(traj.xc)) or traj.travel > epsilon * (1 + 1e-9):
            return False
        i0 = self.window.first
        if self.free_stroke is not None and i0 > 0:
            return float(np.abs(traj.deflection[:i0]).max()) <= self.free_stroke * (1 + 1e-9)
        return True

    def solve(self, epsilon: float, solver: str = "multiple_shooting") -> LimitPoint:
        """The estimate at travel limit ε (m): the best feasible end of the local searches.

        Each start's Ipopt run ends at convergence or at ``ipopt.max_iter`` (the kinks of
        the element's law, e.g. |ẋ − ẏ| in the Bouc–Wen rate, stall Ipopt's stationarity
        at ~1e-3); its inputs are re-simulated through the same discretisation and kept
        when they hold ε (so are a start's own inputs: a search never ends worse than a
        feasible start). The best kept one is the estimate (status ``optimal``: a
        feasible input sequence of the element's own model, its TFE re-simulated; the
        message gives each start's Ipopt status). ``infeasible`` before any search when
        the samples no command reaches exceed ε (:meth:`fixed_travel_excess`) or the
        relaxed bound is infeasible; none kept: ``infeasible`` when a start detected
        infeasibility, else ``failed``.

        Parameters
        ----------
        epsilon
            Travel limit ε, m.
        solver
            ``multiple_shooting`` (the only route of the estimate; ``cvxpy`` is taken to
            mean the default, so a front's solver option applies to its bound).
        """
        eps = float(epsilon)
        if not (np.isfinite(eps) and eps > 0):
            raise InputError(f"travel limit epsilon = {epsilon!r} m: expected a positive length")
        if solver not in ("multiple_shooting", "cvxpy"):
            raise InputError(f"limit estimate solver {solver!r}: expected 'multiple_shooting'")
        t0 = time.perf_counter()
        msg = self.fixed_travel_excess(eps)
        relaxed = self.bound(eps) if (self.bound is not None and msg is None) else None
        if relaxed is not None and relaxed.status == "infeasible":
            msg = "the relaxed bound is infeasible at this epsilon: so is the element"
        if msg is not None:
            seconds = time.perf_counter() - t0
            return LimitPoint(
                eps, None, None, "infeasible", self.kind, "ipopt-estimate", seconds, message=msg
            )
        nlp = self._solver()
        lbx, ubx = self._bounds(eps)
        ng = nlp.size1_out("g")
        best: tuple[float, str, np.ndarray, EstimateTrajectory] | None = None
        rets, infeasible = [], False
        for kind, cmds in self.starts(eps, relaxed):
            sol = nlp(x0=self._guess(cmds), lbx=lbx, ubx=ubx, lbg=np.zeros(ng), ubg=np.zeros(ng))
            ret = str(nlp.stats().get("return_status", ""))
            infeasible |= ret == "Infeasible_Problem_Detected"
            x = np.asarray(sol["x"], float).ravel()
            traj = self.simulate(
                x[: self.n_commands * self.nu].reshape(-1, self.nu) * self.scales["u"]
            )
            ok = self.feasible(traj, eps)
            tfe = f"{traj.tfe:.4f}" if ok else "-"
            rets.append(f"{kind}: {ret}, TFE {tfe}")
            if ok and (best is None or traj.tfe < best[0]):
                best = (traj.tfe, kind, x, traj)
            own = self.simulate(np.clip(cmds, self.lo, self.hi))
            if self.feasible(own, eps) and (best is None or own.tfe < best[0]):
                best = (own.tfe, f"{kind} (its start)", self._guess(cmds), own)
        seconds = time.perf_counter() - t0
        message = "; ".join(rets)
        name = "ipopt-estimate"
        if best is None:
            status = "infeasible" if infeasible else "failed"
            return LimitPoint(eps, None, None, status, self.kind, name, seconds, message=message)
        self.solution = self._unpack(best[1], best[2])
        traj = best[3]
        return LimitPoint(
            eps,
            traj.tfe,
            traj.travel,
            "optimal",
            self.kind,
            name,
            seconds,
            self.solution.commands,
            message,
        )

    def _unpack(self, kind: str, x: np.ndarray) -> EstimateSolution:
        """The NLP's inputs, states and force from its solution vector."""
        n, K, nu, nc = self.window.n, self.n_commands, self.nu, self.nx + self.ns
        cmds = x[: K * nu].reshape(K, nu) * self.scales["u"]
        xc = x[K * nu : K * nu + n * nc].reshape(n, nc) * self.scales["xc"]
        ue, _ = self.inputs(cmds)
        _, _, force = self._out.map(n)(xc.T, ue, self.window.w.T)
        return EstimateSolution(cmds, xc, np.asarray(force, float).ravel(), kind)
