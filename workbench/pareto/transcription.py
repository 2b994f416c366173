"""How the ε-constraint NLP sees the record: its transcriptions (paper §5.2, eqs 5.17–5.18).

A transcription builds, from the scaled decision variables ξ of a problem, what the NLP
needs of the simulated record: every decision variable ``w`` (ξ first, then whatever the
transcription adds, such as the segments' initial states) with its bounds, the
constraints of the dynamics (``= 0``), the expressions of the objective (TFE) and of the
travel (the KS soft maximum of |q1 − qs| over the samples, m), and the initial guess of
``w`` from a start ξ0. :class:`SingleShooting` simulates the whole record once from ξ;
:class:`MultipleShooting` splits it into segments whose initial states are decision
variables, with continuity constraints. A collocation transcription fits the same
:class:`Transcription` protocol (its states at the collocation points as ``w``, the
collocation equations as ``dynamics``).

The problem a transcription is built for is any object with the attributes of
:class:`workbench.pareto.ParetoProblem` named in :meth:`Transcription.build`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import casadi as ca
import numpy as np

from workbench.callbacks import CachedCallback
from workbench.closed_loop import JIT_OPTIONS, ClosedLoop
from workbench.errors import InputError
from workbench.ks import ks_max

__all__ = [
    "TRANSCRIPTIONS",
    "Transcribed",
    "Transcription",
    "SingleShooting",
    "MultipleShooting",
    "transcription_named",
    "ks_soft_max",
    "shooting_function",
    "state_trajectory",
]

TRANSCRIPTIONS = ("single_shooting", "multiple_shooting")


def ks_soft_max(d: Any, scale: float, rho: float) -> tuple[Any, Any]:
    """The Kreisselmeier–Steinhauser soft maximum of |d| over the samples, and its weights.

    KS = L (z_max + ln Σ exp(ρ (z_i − z_max)) / ρ) over z = (d, −d) / L: an upper bound of
    max |d| by at most L ln(2 n) / ρ, shifted by its maximum for numerical safety.

    Parameters
    ----------
    d : casadi.MX
        Row of the per-sample values (e.g. the travel q1 − qs, m).
    scale : float
        The scale L the values are normalised by (the travel limit, m).
    rho : float
        Sharpness ρ, relative to ``scale`` (dimensionless).

    Returns
    -------
    ks, weights
        The soft maximum (units of ``d``) and the soft-max weights of z, the derivative
        of KS / L by z (a row of 2 n).
    """
    value, weights = ks_max(ca.horzcat(d, -d) / scale, rho)
    return scale * value, weights


@dataclass
class Transcribed:
    """What a transcription built for one NLP.

    Attributes
    ----------
    xi
        The scaled decision variables ξ the transcription was built from.
    added
        The variables it adds beside ξ (e.g. the segments' initial states; empty for
        single shooting).
    lbw, ubw
        The bounds of every decision variable ``w`` = (ξ, ``added``).
    dynamics
        Constraints of the dynamics, each ``= 0`` (empty for single shooting).
    tfe
        The objective TFE (–).
    ks
        The KS soft maximum of the travel, m.
    initial
        ξ0 -> the initial guess of ``w``.
    callback
        Single shooting: ξ -> [TFE, KS (m)] with its Jacobian, as the NLP calls it.
    """

    xi: ca.MX
    added: list[ca.MX]
    lbw: list[float]
    ubw: list[float]
    dynamics: list[ca.MX]
    tfe: ca.MX
    ks: ca.MX
    initial: Callable[[np.ndarray], np.ndarray]
    callback: CachedCallback | None = None

    @property
    def w(self) -> ca.MX:
        """Every decision variable: ξ, then ``added``."""
        return ca.vertcat(self.xi, *self.added) if self.added else self.xi

    @property
    def n_dynamics(self) -> int:
        """Rows of the constraints of the dynamics."""
        return sum(int(g.numel()) for g in self.dynamics)


class Transcription(Protocol):
    """The interface of a transcription of the ε-constraint NLP."""

    name: str

    def build(self, problem: Any, xi: ca.MX) -> Transcribed:
        """The NLP's variables, dynamics, TFE and travel from the scaled variables ξ.

        Parameters
        ----------
        problem : ParetoProblem
            The problem: its ``nlp_loop``, drive ``W``, samples ``n``, first counted
            sample ``i0``, TFE reference ``aw_base``, ``travel_limit`` (m),
            ``settings.ks_rho``, decision ``space``, ``gain_scale`` and plant parameters
            ``p0``, ``design_index``.
        xi : casadi.MX
            The scaled decision variables ξ ∈ [0, 1]^n.
        """
        ...


def shooting_function(problem: Any, loop: ClosedLoop | None = None) -> ca.Function:
    """ξ -> ([TFE, KS], their Jacobian): one simulation with forward sensitivities.

    The reduction of the per-sample rows to TFE and the KS travel and their derivatives
    happens inside the same (compiled) function
    (:meth:`workbench.pareto.ParetoProblem.shooting_function`).

    Parameters
    ----------
    problem : ParetoProblem
        The problem whose record, transient and TFE reference are used.
    loop : ClosedLoop, optional
        The closed loop to simulate (default: the problem's NLP loop); one with a
        parametric plant gives ``(ξ, p) -> ([TFE, KS], J)``.

    Returns
    -------
    casadi.Function
        Outputs [TFE, KS travel (m)] and their 2 × n Jacobian by ξ.
    """
    if loop is not None and problem.p0 is not None:
        raise InputError(
            "shooting_function(loop): a front that varies the seat's own parameters "
            "simulates its own parametric loop only"
        )
    design = loop is None and problem.p0 is not None  # the seat's parameters are varied
    loop = loop or problem.nlp_loop
    parametric = loop.parametric is not None and not design
    space = problem.space
    nv = space.size
    sens = loop.sensitivity_simulator(
        problem.n,
        parametric=parametric or design,
        wrt=problem.design_index,
        gains=space.controlled,
    )
    xi = ca.MX.sym("xi", nv)
    theta, dtheta = space.expr(xi)
    nk = space.n_controller
    k = theta[:nk] if space.controlled else ca.DM.zeros(loop.n_gains)
    x0 = np.concatenate([loop.initial_state(), np.zeros(nv * loop.n_state)])
    p = [ca.MX.sym("p", loop.n_parameters)] if parametric else []
    args = list(p)
    if design:  # p0 with the varied entries following θ
        pv = ca.MX(ca.DM(problem.p0))
        m = space.n_controller
        for j, i in enumerate(problem.design_index):
            pv[i] = theta[m + j]
        args = [pv]
    rows = sens(ca.DM(x0), ca.DM(problem.W), k, *args)[:, problem.i0 :]
    d, aw = rows[0, :], rows[1, :]
    dd = ca.vertcat(*[rows[2 + 2 * j, :] for j in range(nv)])  # ∂d/∂θ_j
    daw = ca.vertcat(*[rows[3 + 2 * j, :] for j in range(nv)])
    m = problem.n - problem.i0
    tfe = ca.sqrt(ca.sum2(aw**2) / m) / problem.aw_base
    dtfe = (daw @ aw.T) / (m * problem.aw_base**2 * tfe)  # d TFE / dθ, nv x 1
    ks, wts = ks_soft_max(d, problem.travel_limit, problem.settings.ks_rho)
    dks = ca.horzcat(dd, -dd) @ wts.T  # soft-max weights: d KS / dz = weights
    J = ca.vertcat(dtfe.T, dks.T) @ ca.diag(dtheta)  # chain rule to ξ
    opts = JIT_OPTIONS if loop.compiled else {}
    return ca.Function("shooting_metrics", [xi, *p], [ca.vertcat(tfe, ks), J], opts)


def state_trajectory(
    loop: ClosedLoop, W: np.ndarray, k: np.ndarray, bounds: np.ndarray
) -> np.ndarray:
    """Step states at the segment boundaries ``bounds`` (rows), simulated at gains k.

    Parameters
    ----------
    loop : ClosedLoop
        The loop simulated.
    W : numpy.ndarray
        Its drive over the record (:meth:`workbench.closed_loop.ClosedLoop.drive`).
    k : numpy.ndarray
        The gains (N/m, N s/m).
    bounds : numpy.ndarray
        Sample indices of the segments' boundaries, from 0 to the record's length.

    Returns
    -------
    numpy.ndarray
        The state at each boundary, one row each.
    """
    x = loop.initial_state()
    rows = [x]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        xs, _ = loop.simulator(b - a)(x, W[:, a : b + 1], k)  # states after each sample
        x = np.asarray(xs[:, -1]).ravel()
        rows.append(x)
    return np.array(rows)


@dataclass
class SingleShooting:
    """The record as one simulation of ξ, with exact forward sensitivities.

    Attributes
    ----------
    name
        ``"single_shooting"``.
    callback
        The NLP's callback ξ -> [TFE, KS (m)] with its Jacobian, built on the first
        :meth:`build` and shared by later ones.
    """

    name: str = "single_shooting"
    callback: CachedCallback | None = field(default=None, repr=False)

    def build(self, problem: Any, xi: ca.MX) -> Transcribed:
        """The NLP's variables (ξ alone), TFE and KS travel from one simulation.

        Parameters
        ----------
        problem : ParetoProblem
            The problem (see :meth:`Transcription.build`).
        xi : casadi.MX
            The scaled decision variables ξ.

        Returns
        -------
        Transcribed
            No dynamics constraints; ``callback`` set.
        """
        nv = problem.space.size
        if self.callback is None:
            self.callback = CachedCallback(shooting_function(problem), nv, 2, "shooting")
        tfe_ks = self.callback(xi)
        return Transcribed(
            xi,
            [],
            [0.0] * nv,
            [1.0] * nv,
            [],
            tfe_ks[0],
            tfe_ks[1],
            lambda xi0: np.asarray(xi0, dtype=float),
            self.callback,
        )


@dataclass
class MultipleShooting:
    """The record split into segments whose initial states are decision variables.

    Attributes
    ----------
    segments
        Number of segments (at least 1).
    name
        ``"multiple_shooting"``.
    """

    segments: int = 8
    name: str = "multiple_shooting"

    def build(self, problem: Any, xi: ca.MX) -> Transcribed:
        """The segments' scaled initial states beside ξ, continuity as dynamics.

        Parameters
        ----------
        problem : ParetoProblem
            The problem (see :meth:`Transcription.build`).
        xi : casadi.MX
            The scaled decision variables ξ.

        Returns
        -------
        Transcribed
            ``w`` = (ξ, S_1 … S_{m−1}), the states scaled by a reference run.
        """
        loop, W, n = problem.nlp_loop, problem.W, problem.n
        m = max(1, self.segments)
        bounds = np.linspace(0, n, m + 1).round().astype(int)
        nst = loop.n_state
        k = problem.gains_expr(xi)
        x0 = loop.initial_state()
        # State scales from a run at gains of the size of the suspension itself
        # (k = −(c_s, d_s)): every state, the element's force included, is excited.
        ref_k = -problem.gain_scale if problem.space.names[:2] == ("k1", "k2") else None
        if ref_k is None:  # another structure: its gains −c, its filters' corners high
            ref_k = problem.space.reference()[: loop.n_gains]
        ref = state_trajectory(loop, W, ref_k, bounds)
        scale = np.maximum(np.abs(ref).max(axis=0), 1e-6)
        S = [ca.MX.sym(f"S{j}", nst) for j in range(1, m)]
        starts = [ca.DM(x0)] + [ca.DM(scale) * Sj for Sj in S]
        outs, gaps = [], []
        for j in range(m):
            a, b = bounds[j], bounds[j + 1]
            xs, oj = loop.simulator(b - a)(starts[j], ca.DM(W[:, a : b + 1]), k)
            outs.append(oj)
            if j < m - 1:  # the state at the end of the segment is the next one's start
                gaps.append((xs[:, -1] - ca.DM(scale) * S[j]) / ca.DM(scale))
        out = ca.horzcat(*outs)
        aw = out[4, problem.i0 :]
        tfe = ca.sqrt(ca.sum2(aw**2) / (n - problem.i0)) / problem.aw_base
        ks, _ = ks_soft_max(out[1, problem.i0 :], problem.travel_limit, problem.settings.ks_rho)

        def initial(xi0: np.ndarray) -> np.ndarray:
            states = state_trajectory(loop, W, problem.gains(xi0), bounds)
            return np.concatenate([xi0, (states[1:-1] / scale).ravel()])

        return Transcribed(
            xi,
            S,
            [0.0] * problem.space.size + [-np.inf] * (nst * (m - 1)),
            [1.0] * problem.space.size + [np.inf] * (nst * (m - 1)),
            [ca.vertcat(*gaps)],
            tfe,
            ks,
            initial,
        )


def transcription_named(name: str, segments: int) -> Transcription:
    """The transcription of a ``[pareto] transcription`` name.

    Parameters
    ----------
    name : str
        One of :data:`TRANSCRIPTIONS`.
    segments : int
        Segments of the multiple-shooting transcription.

    Returns
    -------
    Transcription
        A fresh transcription object.
    """
    if name == "multiple_shooting":
        return MultipleShooting(segments)
    return SingleShooting()
