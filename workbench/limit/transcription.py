"""How the Ipopt route sees the window: collocation or multiple shooting, one interface.

A transcription builds, from the (scaled) commands ``u`` of a convex limit problem, what the
NLP needs: the variables it adds with their bounds and initial guess, the constraints of
the dynamics (``= 0``), and the per-sample expressions of the weighted seat acceleration
(m/s²) and of the deflection q1 − qs (m). :mod:`workbench.limit.nlp` then poses the
objective and the travel bounds on them, the same for every transcription.

- :class:`Collocation`: direct collocation of the *continuous* ODE ż = A z + B_w w + B_u u
  (:mod:`workbench.limit.model`): on each part of each plant sample where the input is
  constant (one part, or two when the delay splits the sample) the state is a polynomial
  of degree d through the part's start and d Gauss–Legendre points (order 2d at the
  sample instants), its derivative equal to the dynamics at those points, with the base
  motion linear within the sample as the loop has it. The weighting filter, which the
  workbench defines as a discrete recursion on the sampled seat acceleration, is that
  recursion as equality constraints. Independent of the matrix exponential of
  :mod:`workbench.limit.discrete`: it checks it.
- :class:`MultipleShooting`: the whole window in segments of ``segment`` samples whose
  initial states (body, element and filter) are variables; within a segment the exact
  recursion of :mod:`workbench.limit.discrete`; continuity constraints between segments.

The protocol of :mod:`workbench.pareto.transcription` transcribes the loop's non-linear
simulation of a gain pair (two decision variables, a KS soft maximum of the travel); the
limit's decision variables are the whole command sequence with a hard bound per sample,
so it has this protocol of its own, with the same idea: a transcription adds variables
and dynamics constraints and hands back the quantities the objective and constraints
are written in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import casadi as ca
import numpy as np

from workbench.limit.discrete import filter_states

__all__ = [
    "TRANSCRIPTIONS",
    "Transcribed",
    "LimitTranscription",
    "Collocation",
    "MultipleShooting",
    "transcription_named",
]

TRANSCRIPTIONS = ("collocation", "multiple_shooting")


@dataclass
class Transcribed:
    """What a transcription built for one NLP.

    Attributes
    ----------
    added
        The variables added beside the commands (scaled).
    lbw, ubw, w0
        Their bounds and initial guess.
    dynamics
        Constraints of the dynamics, ``= 0`` (scaled).
    weighted
        (1, n) weighted seat acceleration per sample, m/s².
    deflection
        (1, n) q1 − qs per sample, m.
    """

    added: ca.MX
    lbw: np.ndarray
    ubw: np.ndarray
    w0: np.ndarray
    dynamics: ca.MX
    weighted: ca.MX
    deflection: ca.MX


class LimitTranscription(Protocol):
    """The interface of a transcription of the convex limit."""

    name: str

    def build(self, problem: Any, ue: ca.MX, ul: ca.MX) -> Transcribed:
        """The NLP's parts for ``problem`` with the early and late inputs per sample.

        Parameters
        ----------
        problem
            A :class:`workbench.limit.problem.LinearLimit`.
        ue, ul
            (1, n) the input on the first and on the last part of each plant sample.
        """
        ...


def _lagrange(d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Legendre points τ (with τ0 = 0), derivative matrix C and end weights D."""
    tau = np.array([0.0, *ca.collocation_points(d, "legendre")])
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    for j in range(d + 1):
        basis = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                basis *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = basis(1.0)
        deriv = np.polyder(basis)
        C[j] = [deriv(t) for t in tau]
    return tau, C, D


def _filter_and_outputs(problem: Any, Z: ca.MX, XF: ca.MX, ue: ca.MX) -> tuple[ca.MX, ...]:
    """Seat acceleration, the filter's recursion (= 0, scaled), weighted acc and deflection."""
    mdl, f, w = problem.model, problem.filter, problem.window.w
    acc = ca.mtimes(ca.DM(mdl.ca[None, :]), Z) + ca.DM((w @ mdl.dw)[None, :]) + mdl.du[0] * ue
    sf = ca.DM(problem.scales["xf"])
    rec = XF[:, 1:] - (ca.mtimes(ca.DM(f.A), XF[:, :-1]) + ca.mtimes(ca.DM(f.B), acc[:, :-1]))
    rec = rec / ca.repmat(sf, 1, rec.shape[1])
    aw = ca.mtimes(ca.DM(f.C), XF) + f.D[0, 0] * acc
    d = Z[0, :] - ca.DM(w[:, 0][None, :])
    return rec, aw, d


@dataclass(frozen=True)
class Collocation:
    """Direct collocation of the continuous dynamics (Gauss–Legendre, degree ``degree``).

    Parameters
    ----------
    degree
        Collocation points per part of a sample (order 2·degree at the sample instants).
    """

    degree: int = 3
    name: str = "collocation"

    def build(self, problem: Any, ue: ca.MX, ul: ca.MX) -> Transcribed:
        """See :meth:`LimitTranscription.build`.

        Parameters
        ----------
        problem
            A :class:`workbench.limit.problem.LinearLimit`.
        ue, ul
            (1, n) the early and late input of each plant sample.
        """
        mdl, f, n = problem.model, problem.filter, problem.window.n
        nz, d = mdl.nz, self.degree
        T, frac = problem.map.period, problem.map.fraction
        parts = [(0.0, frac, 0), (frac, 1.0, 1)] if frac > 0 else [(0.0, 1.0, 1)]
        sz = problem.scales["z"]
        tau, C, D = _lagrange(d)
        # one sample's collocation equations (scaled states), mapped over the window
        zi, zn = ca.SX.sym("zi", nz), ca.SX.sym("zn", nz)
        zc = ca.SX.sym("zc", nz * d * len(parts))
        u2 = ca.SX.sym("u", 2)
        wi, wn = ca.SX.sym("wi", 2), ca.SX.sym("wn", 2)
        S, A = ca.DM(sz), ca.DM(mdl.A)
        start, res, k = zi * S, [], 0
        for a, b, which in parts:
            h = (b - a) * T
            pts = [start] + [zc[(k + r) * nz : (k + r + 1) * nz] * S for r in range(d)]
            for r in range(1, d + 1):
                t = (a + tau[r] * (b - a)) * T
                wt = wi + (wn - wi) * (t / T)
                slope = sum(C[j, r] * pts[j] for j in range(d + 1))
                rhs = A @ pts[r] + ca.DM(mdl.Bw) @ wt + ca.DM(mdl.Bu) * u2[which]
                res.append((slope - h * rhs) / S)
            start = sum(D[j] * pts[j] for j in range(d + 1))
            k += d
        res.append((zn * S - start) / S)
        col = ca.Function("collocation_sample", [zi, zc, zn, u2, wi, wn], [ca.vertcat(*res)])
        ncz = nz * d * len(parts)
        flat = [
            ca.MX.sym("Z", nz * n),
            ca.MX.sym("Zc", ncz * (n - 1)),
            ca.MX.sym("XF", f.order * n),
        ]
        Zt = ca.reshape(flat[0], nz, n)
        Zc = ca.reshape(flat[1], ncz, n - 1)
        XFt = ca.reshape(flat[2], f.order, n)
        w = problem.window.w
        W = ca.DM(w.T)
        dyn = col.map(n - 1)(
            Zt[:, :-1], Zc, Zt[:, 1:], ca.vertcat(ue[:, :-1], ul[:, :-1]), W[:, :-1], W[:, 1:]
        )
        Z = Zt * ca.repmat(ca.DM(sz), 1, n)
        XF = XFt * ca.repmat(ca.DM(problem.scales["xf"]), 1, n)
        rec, aw, dfl = _filter_and_outputs(problem, Z, XF, ue)
        traj = problem.simulate(np.zeros(problem.n_commands))
        z0 = traj.z / sz
        lb = np.full((nz, n), -np.inf)
        ub = np.full((nz, n), np.inf)
        lb[:, 0] = ub[:, 0] = mdl.z0 / sz
        lbf = np.full((f.order, n), -np.inf)
        ubf = np.full((f.order, n), np.inf)
        lbf[:, 0] = ubf[:, 0] = 0.0
        zc0 = np.repeat(z0[:-1], d * len(parts), axis=1).T  # each point at the sample start
        xf0 = filter_states(problem.filter, traj.acc) / problem.scales["xf"]
        lbw = np.concatenate([lb.ravel("F"), np.full(zc0.size, -np.inf), lbf.ravel("F")])
        ubw = np.concatenate([ub.ravel("F"), np.full(zc0.size, np.inf), ubf.ravel("F")])
        w0 = np.concatenate([z0.T.ravel("F"), zc0.ravel("F"), xf0.T.ravel("F")])
        return Transcribed(
            ca.vertcat(*flat), lbw, ubw, w0, ca.vertcat(ca.vec(dyn), ca.vec(rec)), aw, dfl
        )


@dataclass(frozen=True)
class MultipleShooting:
    """Multiple shooting of the whole window: segments of ``segment`` plant samples.

    Parameters
    ----------
    segment
        Plant samples per segment (the last segment is padded with the rest input).
    """

    segment: int = 50
    name: str = "multiple_shooting"

    def build(self, problem: Any, ue: ca.MX, ul: ca.MX) -> Transcribed:
        """See :meth:`LimitTranscription.build`.

        Parameters
        ----------
        problem
            A :class:`workbench.limit.problem.LinearLimit`.
        ue, ul
            (1, n) the early and late input of each plant sample.
        """
        mdl, f, sm, n = problem.model, problem.filter, problem.map, problem.window.n
        nz, nf, S = mdl.nz, f.order, int(self.segment)
        nseg = -(-n // S)
        pad = nseg * S + 1 - n
        w = problem.window.w
        wp = np.vstack([w, np.repeat(w[-1:], pad, axis=0)])
        sz, sf = ca.DM(problem.scales["z"]), ca.DM(problem.scales["xf"])
        # one segment by the exact recursion (SX, unrolled), scaled states in and out
        z, xf = ca.SX.sym("z", nz), ca.SX.sym("xf", nf)
        us, ls = ca.SX.sym("ue", S), ca.SX.sym("ul", S)
        ws = ca.SX.sym("w", 2, S + 1)
        zk, xk, aw, dd = z * sz, xf * sf, [], []
        for k in range(S):
            acc = ca.dot(ca.DM(mdl.ca), zk) + ca.dot(ca.DM(mdl.dw), ws[:, k]) + mdl.du[0] * us[k]
            aw.append(ca.dot(ca.DM(f.C[0]), xk) + f.D[0, 0] * acc)
            dd.append(zk[0] - ws[0, k])
            xk = ca.DM(f.A) @ xk + ca.DM(f.B[:, 0]) * acc
            zk = (
                ca.DM(sm.Phi) @ zk
                + ca.DM(sm.Ge) * us[k]
                + ca.DM(sm.Gl) * ls[k]
                + ca.DM(sm.G0) @ ws[:, k]
                + ca.DM(sm.G1) @ ws[:, k + 1]
            )
        seg = ca.Function(
            "shooting_segment",
            [z, xf, us, ls, ca.vec(ws)],
            [zk / sz, xk / sf, ca.vertcat(*aw), ca.vertcat(*dd)],
        )
        rest = ca.DM.ones(1, pad - 1) * problem.rest
        uep = ca.reshape(ca.horzcat(ue, rest), S, nseg)
        ulp = ca.reshape(ca.horzcat(ul, rest), S, nseg)
        wcols = np.stack([wp[j * S : j * S + S + 1].T.ravel("F") for j in range(nseg)], axis=1)
        flat = [ca.MX.sym("Zs", nz * nseg), ca.MX.sym("Xs", nf * nseg)]
        Zs = ca.reshape(flat[0], nz, nseg)
        Xs = ca.reshape(flat[1], nf, nseg)
        ze, xe, awm, dm = seg.map(nseg)(Zs, Xs, uep, ulp, ca.DM(wcols))
        dyn = ca.vertcat(ca.vec(Zs[:, 1:] - ze[:, :-1]), ca.vec(Xs[:, 1:] - xe[:, :-1]))
        aw_row = ca.reshape(awm, 1, nseg * S)[:, :n]
        d_row = ca.reshape(dm, 1, nseg * S)[:, :n]
        traj = problem.simulate(np.zeros(problem.n_commands))
        starts = np.arange(nseg) * S
        z0 = (traj.z[starts] / problem.scales["z"]).T
        x0 = (filter_states(problem.filter, traj.acc)[starts] / problem.scales["xf"]).T
        lbz, ubz = np.full((nz, nseg), -np.inf), np.full((nz, nseg), np.inf)
        lbz[:, 0] = ubz[:, 0] = mdl.z0 / problem.scales["z"]
        lbx, ubx = np.full((nf, nseg), -np.inf), np.full((nf, nseg), np.inf)
        lbx[:, 0] = ubx[:, 0] = 0.0
        return Transcribed(
            ca.vertcat(*flat),
            np.concatenate([lbz.ravel("F"), lbx.ravel("F")]),
            np.concatenate([ubz.ravel("F"), ubx.ravel("F")]),
            np.concatenate([z0.ravel("F"), x0.ravel("F")]),
            dyn,
            aw_row,
            d_row,
        )


def transcription_named(name: str) -> LimitTranscription:
    """The transcription of a name in :data:`TRANSCRIPTIONS`.

    Parameters
    ----------
    name
        ``collocation`` or ``multiple_shooting``.
    """
    return Collocation() if name == "collocation" else MultipleShooting()
