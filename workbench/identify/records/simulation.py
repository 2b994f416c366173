"""Simulation of an element along measured records: RK4 sub-steps, the stiffness
bound, the record features as CasADi graphs with their sensitivities
(docs/science.md §5, §6)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement
from workbench.actuators.mr_damper import (
    ConstantInputForm,
    rk4_step,
)
from workbench.identify.records.data import (
    MeasuredRecord,
    _input_varies,
    _record_input,
    record_currents,
)
from workbench.identify.records.study import (
    FitOptions,
)
from workbench.jit import JIT_OPTIONS, have_compiler


# -- simulation along records --------------------------------------------------------------
def _kappa_bound(
    element: ControlElement, current: float, options: FitOptions, p_ref: np.ndarray
) -> float | None:
    """Largest hysteresis stiffness κ (1/m) allowed at a current, or None without one:
    ``kappa_margin`` times κ of the start parameters ``p_ref``."""
    rate = element.hysteresis_rate(p_ref, current)
    if rate is None:
        return None
    return options.kappa_margin * float(ca.DM(rate))


def record_substeps(
    element: ControlElement,
    rec: MeasuredRecord,
    options: FitOptions | None = None,
    p_ref: np.ndarray | None = None,
) -> int:
    """RK4 sub-steps per sample of one record (see module docstring).

    Parameters
    ----------
    element
        The element.
    rec
        The record (its sampling and peak velocity count).
    options
        Fit options (``max_substep``, ``kappa_margin``, ``stability_factor``); default
        :class:`FitOptions`.
    p_ref
        Parameters whose hysteresis stiffness, times ``kappa_margin``, bounds the fit's;
        default the element's values.

    ``h ≤ max_substep`` and ``κ_bound(i) · max|v| · h ≤ stability_factor``: on the
    loading branch the driving velocity |ẋ − ẏ| stays below |ẋ| (α, c0, c1 ≥ 0); κ_bound
    at every input the record visits (:func:`record_currents`). With a varying input
    and a coil lag also ``h/τ_min ≤ stability_factor``, τ_min the smallest lag the fit
    may reach (the lower bound of ``tau_coil``).
    """
    options = options or FitOptions()
    p_ref = element.parameter_vector() if p_ref is None else p_ref
    if not element.states:
        return 0
    h = float(np.max(np.diff(rec.t)))
    m = math.ceil(h / options.max_substep - 1e-9)
    bounds = [_kappa_bound(element, i, options, p_ref) for i in record_currents(rec)]
    kappa = max((b for b in bounds if b is not None), default=None)
    if kappa is not None:
        vmax = float(np.max(np.abs(rec.v)))
        m = max(m, math.ceil(h * kappa * vmax / options.stability_factor - 1e-9))
    tau = _lag_floor(element, rec, options, p_ref)
    if tau is not None:
        # the coil lag di/dt = (u − i)/τ relaxes at 1/τ: h/τ ≤ stability_factor
        m = max(m, math.ceil(h / (tau * options.stability_factor) - 1e-9))
    return max(1, m)


def _lag_floor(
    element: ControlElement, rec: MeasuredRecord, options: FitOptions, p_ref: np.ndarray
) -> float | None:
    """Smallest coil-lag time constant (s) the simulation of a record must resolve, or
    None when the record's input does not vary (the lag then stays at rest) or the
    element has no lag: the fixed value, else the lower bound of ``tau_coil`` (the
    study's, or the parameter's) or its start value if smaller."""
    names = element.parameter_names
    if "tau_coil" not in names or not _input_varies(rec):
        return None
    if "tau_coil" in options.fixed:
        return float(options.fixed["tau_coil"])
    param = next(q for q in element.parameters if q.name == "tau_coil")
    lower = options.bounds.get("tau_coil", (param.lower, param.upper))[0]
    return float(min(max(lower, 1e-12), p_ref[names.index("tau_coil")]))


_BLOCK = 16  # RK4 steps per mapaccum iteration

#: Least number of RK4 steps (over all chains) for which the simulation of a fit (its
#: residual and Jacobian) is compiled to C (when a compiler is on the PATH): below it
#: CasADi's virtual machine is done before the compiler would be (compiling takes some
#: 5–10 s, a step with its sensitivities some 10 µs in the virtual machine).
COMPILE_STEPS = 200_000

#: RK4 steps per block of a chain with sensitivities (a block is one compiled function:
#: longer blocks cost less per step but their Jacobian takes long to compile).
_SENS_BLOCK = 8


class _Features:
    """The features φ of every record as MX expressions of θ, with their Jacobians.

    φ_j is the element's feature (for Bouc–Wen ẏ) along record j, simulated with the
    record's sub-steps. Only the entries of ``rho_dyn`` that depend on θ are
    differentiated; the others are literal constants (equal across records) or
    per-record constant inputs.
    """

    def __init__(
        self,
        form: ConstantInputForm,
        records: Sequence[MeasuredRecord],
        rho_dyn: Sequence[ca.MX],
        theta: ca.MX,
        theta_ref: np.ndarray,
        substeps: Sequence[int],
        threads: int,
        jacobian: bool,
    ) -> None:
        nd = len(form.dyn_names)
        self.form = form
        if theta.numel() > 0:
            var = [k for k in range(nd) if any(ca.depends_on(r[k], theta) for r in rho_dyn)]
        else:
            var = []
        const_fn = ca.Function("rho_const", [theta], [ca.horzcat(*rho_dyn)])
        values = np.array(const_fn(ca.DM(np.reshape(theta_ref, (-1, 1))))).reshape(nd, len(records))
        literal, per_record = {}, []
        for k in range(nd):
            if k in var:
                continue
            row = values[k]
            if np.all(row == row[0]):
                literal[k] = float(row[0])
            else:
                per_record.append(k)
        self.var, self.per_record, self.literal = var, per_record, literal
        # phi: features from the plain simulation; phi_j, jac: from the one with
        # sensitivities (same values, a separate graph so the residual alone stays cheap)
        self.phi: list[ca.MX] = []
        self.phi_j: list[ca.MX] = []
        self.jac: list[ca.MX | None] = []
        self.drho: list[ca.MX | None] = []
        rv = [ca.vertcat(*[r[k] for k in var]) if var else ca.MX(0, 1) for r in rho_dyn]
        rc = [values[per_record, j] for j in range(len(records))]
        for j in range(len(records)):
            self.drho.append(ca.jacobian(rv[j], theta) if (jacobian and var) else None)
        if form.states:
            self._stateful(records, rv, rc, substeps, threads, jacobian)
        else:
            self._stateless(records, rv, rc, jacobian)

    def _assemble(self, rv: Any, rc: Any) -> Any:
        entries: list[Any] = []
        for k in range(len(self.form.dyn_names)):
            if k in self.literal:
                entries.append(self.literal[k])
            elif k in self.var:
                entries.append(rv[self.var.index(k)])
            else:
                entries.append(rc[self.per_record.index(k)])
        return ca.vertcat(*entries)

    def _stateless(
        self,
        records: Sequence[MeasuredRecord],
        rv: list[ca.MX],
        rc: list[np.ndarray],
        jacobian: bool,
    ) -> None:
        form = self.form
        nv, nc = len(self.var), len(self.per_record)
        xs, vs, us = ca.SX.sym("x"), ca.SX.sym("v"), ca.SX.sym("u")
        rvs, rcs = ca.SX.sym("rv", nv), ca.SX.sym("rc", nc)
        full = self._assemble(rvs, rcs)
        if isinstance(form, _DrivenForm):  # the input at each sample
            feat = ca.Function(
                "feature", [xs, vs, us, rvs, rcs], [form.feature(ca.SX(0, 1), xs, vs, us, full)]
            )
        else:
            feat = ca.Function(
                "feature", [xs, vs, rvs, rcs], [form.feature(ca.SX(0, 1), xs, vs, full)]
            )
        for j, rec in enumerate(records):
            n = rec.t.size
            fmap = feat.map(n)
            rsym = ca.MX.sym("rv", nv)
            signals = [rec.x[None, :], rec.v[None, :]]
            if isinstance(form, _DrivenForm):
                signals.append(_record_input(rec)[None, :])
            y = fmap(*signals, rsym, ca.DM(np.reshape(rc[j], (-1, 1)))).T
            self.phi.append(ca.Function("rec", [rsym], [y])(rv[j]))
            if jacobian and nv:
                phi_j, jac = ca.Function("rec_j", [rsym], [y, ca.jacobian(y, rsym)])(rv[j])
            else:
                phi_j, jac = self.phi[-1], None
            self.phi_j.append(phi_j)
            self.jac.append(jac)

    def _stateful(
        self,
        records: Sequence[MeasuredRecord],
        rv: list[ca.MX],
        rc: list[np.ndarray],
        substeps: Sequence[int],
        threads: int,
        jacobian: bool,
    ) -> None:
        """Simulate all records as a few balanced chains of single RK4 steps.

        Each sample interval of record j is cut into ``substeps[j]`` RK4 steps with the
        stroke and velocity interpolated linearly (the same as sub-steps within the
        sample), so one step function serves every record. The records are laid end
        to end in ``threads`` chains of equal length, each a ``mapaccum``; a reset flag
        restarts the state from ``initial_state`` at each record's first step. The chains
        run in parallel (``map(..., "thread")``), compiled to C when they are long
        (:data:`COMPILE_STEPS`). Sensitivities ride along: the accumulated state carries
        S = ∂s/∂ρ (ns × nv), advanced by each block's own Jacobian (the exact discrete
        forward sensitivities of the RK4 steps), direction d raising ρ_d of every record
        at once; since a reset sets S to ∂s₀/∂ρ and so cuts every dependence on earlier
        records, the sweep returns ∂φ/∂ρ_d of each record's own ρ.
        """
        form = self.form
        ns, nv, nc = len(form.states), len(self.var), len(self.per_record)
        driven = isinstance(form, _DrivenForm)
        nw = 8 if driven else 6
        cols, starts_out = _refined_columns(records, substeps, driven)
        step = self._block_step(ns, nv, nv + nc, nw, driven, _SENS_BLOCK)
        nchain, length, place, w_all, rv_all, rc_all = _chains(
            records, cols, rv, rc, threads, nv, nc, nw
        )
        # compiled for a fit (its residual and Jacobian are evaluated many times), not
        # for a one-off simulation, which the virtual machine finishes before the compiler
        big = jacobian and nchain * length >= COMPILE_STEPS
        opts = JIT_OPTIONS if big and have_compiler() else {}
        sizes = (ns, nv, nc, nw)
        if driven and nc == 0:
            # one ρ for every record (a driven form's is the parameter vector): carried
            # in the state rather than read as a column per step
            args = (ca.DM(np.hstack(w_all)), ca.repmat(rv[0], 1, nchain))
            build = _carried_map
        else:
            args = (ca.DM(np.hstack(w_all)), ca.horzcat(*rv_all), ca.DM(np.hstack(rc_all)))
            build = _chain_map
        res_f = build(step, sizes, False, nchain, length, opts)(*args)
        res_j = None
        if jacobian and nv > 0:
            res_j = build(step, sizes, True, nchain, length, opts)(*args)

        def column(c: int, d: int, cols: np.ndarray) -> np.ndarray:
            # within a chain block by block, each block direction by direction
            block, k = np.divmod(cols, _SENS_BLOCK)
            return c * length * nv + block * _SENS_BLOCK * nv + d * _SENS_BLOCK + k

        self._pick(records, place, length, nv, starts_out, res_f, res_j, column)

    def _block_step(
        self, ns: int, nv: int, nr: int, nw: int, driven: bool, size: int = _BLOCK
    ) -> ca.Function:
        """``size`` RK4 steps of the states with the features at both ends of each."""
        form = self.form

        def rhs(s: Any, w: Any, rho: Any) -> Any:
            full = self._assemble(rho[:nv], rho[nv:])
            if driven:
                return form.rates(s, w[0], w[1], w[2], full)
            return form.rates(s, w[0], w[1], full)

        rk4 = rk4_step(rhs, ns, 3 if driven else 2, nr, 1, "rk4")
        s = ca.SX.sym("s", ns)
        # x_a, x_b, v_a, v_b, h, reset; driven: u_hold (the input over the step, held),
        # u_end (the input at the step's end sample, for the force there)
        w = ca.SX.sym("w", nw)
        rho = ca.SX.sym("rho", nr)
        full = self._assemble(rho[:nv], rho[nv:])
        if driven:
            u_h, u_e = w[6], w[7]
            s_in = ca.if_else(w[5] > 0.5, form.initial_state(w[0], w[2], u_h, full), s)
            s1 = rk4(s_in, ca.vertcat(w[0], w[2], u_h), ca.vertcat(w[1], w[3], u_h), w[4], rho)
            phi = ca.vertcat(
                form.feature(s_in, w[0], w[2], u_h, full), form.feature(s1, w[1], w[3], u_e, full)
            )
        else:
            s_in = ca.if_else(w[5] > 0.5, form.initial_state(w[0], w[2], full), s)
            s1 = rk4(s_in, ca.vertcat(w[0], w[2]), ca.vertcat(w[1], w[3]), w[4], rho)
            phi = ca.vertcat(
                form.feature(s_in, w[0], w[2], full), form.feature(s1, w[1], w[3], full)
            )
        one = ca.Function("macro_step", [s, w, rho], [s1, phi])
        # K steps per mapaccum iteration: fewer calls of the VM, same arithmetic
        sb = ca.SX.sym("s", ns)
        wb = ca.SX.sym("w", nw, size)
        rb = ca.SX.sym("rho", nr, size)
        state, phis_b = sb, []
        for k in range(size):
            state, ph = one(state, wb[:, k], rb[:, k])
            phis_b.append(ph)
        step = ca.Function("block_step", [sb, wb, rb], [state, ca.horzcat(*phis_b)])
        return step

    def _pick(
        self,
        records: Sequence[MeasuredRecord],
        place: dict[int, tuple[int, int]],
        length: int,
        nv: int,
        starts_out: list[np.ndarray],
        res_f: Any,
        res_j: Any,
        column: Callable[[int, int, np.ndarray], np.ndarray],
    ) -> None:
        """Each record's features φ (and their Jacobians) from the chains' outputs;
        ``column(c, d, cols)`` places the sensitivity of chain c in direction d at the
        chain's columns ``cols``."""
        for j in range(len(records)):
            c, offset = place[j]
            base = c * length + offset
            out_idx = (base + starts_out[j]).tolist()
            self.phi.append(ca.vertcat(res_f[0, base], res_f[1, out_idx].T))
            if res_j is None:
                self.phi_j.append(self.phi[-1])
                self.jac.append(None)
                continue
            self.phi_j.append(ca.vertcat(res_j[0][0, base], res_j[0][1, out_idx].T))
            blocks = []
            for d in range(nv):
                b0 = int(column(c, d, np.array([offset]))[0])
                idx = column(c, d, offset + starts_out[j]).tolist()
                blocks.append(ca.vertcat(res_j[1][0, b0], res_j[1][1, idx].T))
            self.jac.append(ca.horzcat(*blocks))


def _chain_map(
    step: ca.Function,
    sizes: tuple[int, int, int, int],
    sens: bool,
    nchain: int,
    length: int,
    opts: dict[str, Any],
) -> ca.Function:
    """``chains(W, ρ_var, ρ_const) -> φ[, ∂φ/∂ρ_var]``: the chains of
    :meth:`_Features._stateful` side by side (``map(..., "thread")``), each a
    ``mapaccum`` of ``step`` (``_SENS_BLOCK`` RK4 steps) compiled with ``opts``. With
    ``sens`` the accumulated state also carries S = ∂s/∂ρ_var, and the second output is
    ∂φ/∂ρ_var, block by block and within a block direction by direction."""
    ns, nv, nc, nw = sizes
    nb = _SENS_BLOCK
    ne = ns * nv if sens else 0
    sa = ca.SX.sym("s", ns + ne)
    wb = ca.SX.sym("w", nw, nb)
    rvb = ca.SX.sym("rv", nv, nb)
    rcb = ca.SX.sym("rc", nc, nb)
    if not sens:
        s_end, phis = step(sa, wb, ca.vertcat(rvb, rcb))
        outs = [s_end, phis]
    else:
        delta = ca.SX.sym("delta", nv)  # raises ρ_var of every step of the block
        s_in = sa[:ns]
        s_d, phis_d = step(s_in, wb, ca.vertcat(rvb + ca.repmat(delta, 1, nb), rcb))
        xs = ca.vertcat(s_in, delta)
        grow = ca.vertcat(ca.reshape(sa[ns:], ns, nv), ca.DM.eye(nv))  # ∂[s; δ]/∂ρ
        at_zero = ca.substitute(
            [s_d, ca.mtimes(ca.jacobian(s_d, xs), grow), ca.jacobian(ca.vec(phis_d), xs)],
            [delta],
            [ca.SX.zeros(nv)],
        )
        s_end, ds_end, dphi = at_zero
        outs = [
            ca.vertcat(s_end, ca.reshape(ds_end, ne, 1)),
            ca.substitute(phis_d, delta, ca.SX.zeros(nv)),
            ca.reshape(ca.mtimes(dphi, grow), 2, nb * nv),  # (2·nb) × nv → 2 × nb·nv
        ]
    block = ca.Function("sens_block" if sens else "block", [sa, wb, rvb, rcb], outs, opts)
    chain = _accumulate(block, length // nb)
    ws = ca.MX.sym("W", nw, length)
    rvs = ca.MX.sym("RV", nv, length)
    rcs = ca.MX.sym("RC", nc, length)
    res = chain(ca.DM.zeros(ns + ne), ws, rvs, rcs)
    return ca.Function("chain", [ws, rvs, rcs], res[1:]).map(nchain, "thread", nchain)


#: Blocks per inner ``mapaccum`` of a long chain (:func:`_accumulate`).
_INNER = 64


def _accumulate(block: ca.Function, n: int) -> ca.Function:
    """``block`` accumulated over ``n`` iterations (its first input and output the state),
    returning the state after each iteration and the other outputs side by side.

    CasADi builds a ``mapaccum`` of n iterations in time proportional to n (1.6 s for
    30 000), so a long chain is a ``mapaccum`` of ``mapaccum``s of :data:`_INNER`
    iterations each (n a multiple of it), the inner one reduced to its last state.
    """
    if n <= 4 * _INNER:
        return block.mapaccum(n)
    inner = block.mapaccum(_INNER)
    args = [ca.MX.sym(f"a{k}", inner.sparsity_in(k)) for k in range(inner.n_in())]
    args[0] = ca.MX.sym("s", block.sparsity_in(0))
    outs = inner(*args)
    last = ca.Function("inner", args, [outs[0][:, -1], *outs[1:]])
    return last.mapaccum(n // _INNER)


def _carried_map(
    step: ca.Function,
    sizes: tuple[int, int, int, int],
    sens: bool,
    nchain: int,
    length: int,
    opts: dict[str, Any],
) -> ca.Function:
    """``chains(W, ρ) -> φ[, ∂φ/∂ρ]`` as :func:`_chain_map` for a ρ shared by every
    record and no ρ_const (a driven form): ρ rides in the accumulated state, constant
    along it, so a step reads only its own signals."""
    ns, nv, _, nw = sizes
    nb = _SENS_BLOCK
    ne = ns * nv if sens else 0
    sa = ca.SX.sym("s", ns + nv + ne)
    wb = ca.SX.sym("w", nw, nb)
    s_in, r = sa[:ns], sa[ns : ns + nv]
    s_end, phis = step(s_in, wb, ca.repmat(r, 1, nb))
    outs = [ca.vertcat(s_end, r), phis]
    if sens:
        xs = ca.vertcat(s_in, r)
        grow = ca.vertcat(ca.reshape(sa[ns + nv :], ns, nv), ca.DM.eye(nv))  # ∂[s; ρ]/∂ρ
        ds_end = ca.mtimes(ca.jacobian(s_end, xs), grow)
        outs[0] = ca.vertcat(outs[0], ca.reshape(ds_end, ne, 1))
        dphi = ca.mtimes(ca.jacobian(ca.vec(phis), xs), grow)  # (2·nb) × nv
        outs.append(ca.reshape(dphi, 2, nb * nv))
    block = ca.Function("carried_block", [sa, wb], outs, opts)
    chain = _accumulate(block, length // nb)
    ws = ca.MX.sym("W", nw, length)
    r0 = ca.MX.sym("r0", nv)
    res = chain(ca.vertcat(ca.DM.zeros(ns), r0, ca.DM.zeros(ne)), ws)
    return ca.Function("chain", [ws, r0], res[1:]).map(nchain, "thread", nchain)


def _refined_columns(
    records: Sequence[MeasuredRecord], substeps: Sequence[int], driven: bool
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Each record on its refined grid (x_a, x_b, v_a, v_b, h, reset; driven also
    u_hold, u_end), and the columns whose end feature is φ(t_k+1)."""
    # data of each record on its refined grid
    cols, starts_out = [], []
    for rec, m in zip(records, substeps, strict=True):
        frac = np.arange(m) / m
        x0, x1 = rec.x[:-1, None], rec.x[1:, None]
        v0, v1 = rec.v[:-1, None], rec.v[1:, None]
        xa = (x0 + (x1 - x0) * frac).ravel()
        xb = (x0 + (x1 - x0) * (frac + 1.0 / m)).ravel()
        va = (v0 + (v1 - v0) * frac).ravel()
        vb = (v0 + (v1 - v0) * (frac + 1.0 / m)).ravel()
        h = np.repeat(np.diff(rec.t) / m, m)
        reset = np.zeros(h.size)
        reset[0] = 1.0
        rows = [xa, xb, va, vb, h, reset]
        if driven:
            # zero-order hold: u_k acts over [t_k, t_k+1); the force at t_k+1 sees u_k+1
            u = _record_input(rec)
            u_hold = np.repeat(u[:-1], m)
            u_end = u_hold.copy()
            u_end[m - 1 :: m] = u[1:]
            rows += [u_hold, u_end]
        cols.append(np.vstack(rows))
        # φ(t_0) is phi_in of column 0; φ(t_k+1) is phi_out of column (k+1) m − 1
        starts_out.append(np.arange(1, rec.t.size) * m - 1)
    return cols, starts_out


def _chains(
    records: Sequence[MeasuredRecord],
    cols: list[np.ndarray],
    rv: list[ca.MX],
    rc: list[np.ndarray],
    threads: int,
    nv: int,
    nc: int,
    nw: int,
) -> tuple[int, int, dict[int, tuple[int, int]], list[np.ndarray], list[Any], list[np.ndarray]]:
    """Records laid end to end in ``threads`` balanced chains, padded with steps at rest
    to a common length (a multiple of ``_BLOCK``): chain count, length, each record's
    (chain, offset), and the per-chain step data, ρ_var and ρ_const columns."""
    nchain = max(1, min(threads, len(records)))
    order = sorted(range(len(records)), key=lambda j: -cols[j].shape[1])
    chains: list[list[int]] = [[] for _ in range(nchain)]
    load = [0] * nchain
    for j in order:
        c = int(np.argmin(load))
        chains[c].append(j)
        load[c] += cols[j].shape[1]
    # a multiple of the blocks of a chain's nested mapaccum (_accumulate)
    quantum = _SENS_BLOCK * _INNER if max(load) > 4 * _INNER * _SENS_BLOCK else _BLOCK
    length = quantum * math.ceil(max(load) / quantum)
    w_all, rv_all, rc_all = [], [], []
    place: dict[int, tuple[int, int]] = {}
    for c, members in enumerate(chains):
        offset = 0
        rv_parts, rc_parts, w_parts = [], [], []
        for j in members:
            ncol = cols[j].shape[1]
            place[j] = (c, offset)
            w_parts.append(cols[j])
            rv_parts.append(ca.repmat(rv[j], 1, ncol))
            rc_parts.append(np.repeat(np.reshape(rc[j], (-1, 1)), ncol, axis=1))
            offset += ncol
        pad = length - offset
        if pad or not members:
            # zero-length steps at rest: the state does not move
            last = cols[members[-1]][:, -1] if members else np.zeros(nw)
            rest = [last[1], last[1], 0.0, 0.0, 0.0, 0.0] + [last[-1]] * (nw - 6)
            filler = np.tile(np.array(rest)[:, None], (1, pad))
            w_parts.append(filler)
            rv_parts.append(ca.repmat(rv[members[-1]] if members else ca.DM.zeros(nv), 1, pad))
            rc_parts.append(np.zeros((nc, pad)))
        w_all.append(np.hstack(w_parts))
        rv_all.append(ca.horzcat(*rv_parts) if nv else ca.DM(0, length))
        rc_all.append(np.hstack(rc_parts) if nc else np.zeros((0, length)))
    return nchain, length, place, w_all, rv_all, rc_all


@dataclass(frozen=True)
class _DrivenForm:
    """An element's own dynamics and force law, driven by its input as a signal.

    Used for records whose input varies (``MeasuredRecord.u``); it offers what
    :class:`~workbench.actuators.mr_damper.ConstantInputForm` offers, with the input as
    an extra argument: the states are the element's (with a coil lag, its ``i_eff``),
    ``rho_dyn`` is the whole parameter vector (so every free parameter gets its own
    sensitivity direction), rates and feature are :meth:`ControlElement.dynamics` and
    :meth:`ControlElement.force`, the output is the feature itself, and the initial
    state is :meth:`ControlElement.initial_state` at u(t_0) (a coil lag starts steady,
    i_eff(0) = u_0; y(0) = x(0), z(0) = 0 as at constant input).
    """

    element: ControlElement

    @property
    def states(self) -> tuple[str, ...]:
        return tuple(self.element.states)

    @property
    def dyn_names(self) -> tuple[str, ...]:
        return tuple(self.element.parameter_names)

    out_names: tuple[str, ...] = ()

    def rho_dyn(self, p: Any, i: Any) -> Any:
        return ca.vertcat(*p) if isinstance(p, list | tuple) else p

    def rho_out(self, p: Any, i: Any) -> Any:
        return ca.DM(0, 1)

    def rates(self, s: Any, x: Any, v: Any, u: Any, rho: Any) -> Any:
        return self.element.dynamics(s, u, x, v, rho)

    def feature(self, s: Any, x: Any, v: Any, u: Any, rho: Any) -> Any:
        return self.element.force(s, u, x, v, rho)

    def output(self, phi: Any, x: Any, v: Any, ro: Any) -> Any:
        return phi

    def initial_state(self, x0: Any, v0: Any, u0: Any, rho: Any) -> Any:
        return self.element.initial_state(x0, v0, u0, rho)


def _form_for(
    element: ControlElement, records: Sequence[MeasuredRecord], fixed: dict[str, float] | None
) -> Any:
    """The driven form when any record carries its input as a signal, else the element's
    constant-input form (exact and cheaper for records at one constant input)."""
    if any(r.u is not None for r in records):
        return _DrivenForm(element)
    return element.constant_input_form(fixed=fixed)


def simulate_force(
    element: ControlElement,
    p: np.ndarray,
    records: Sequence[MeasuredRecord],
    substeps: Sequence[int],
    threads: int = 1,
    fixed: dict[str, float] | None = None,
) -> list[np.ndarray]:
    """Element force (N) along each record, from y(0) = x(0), z(0) = 0 (docs/science.md §5).

    Parameters
    ----------
    element
        The element (must offer ``constant_input_form()``).
    p
        Parameter vector (SI).
    records
        Measured records (their stroke, velocity and current drive the model; a record
        with an input signal ``u`` drives it with u held over each sample, through the
        element's driver dynamics such as a coil lag).
    substeps
        RK4 sub-steps per sample for each record (ignored for algebraic elements).
    threads
        Threads (parallel chains of records).
    fixed
        Parameters known to be fixed (lets the form drop what they switch off; for
        Bouc–Wen ``k0 = 0`` drops the state y). Must agree with ``p``.

    Returns
    -------
    list of numpy.ndarray
        The modelled force at every sample of each record.
    """
    form = _form_for(element, records, fixed)
    theta = ca.MX.sym("theta", 0)
    pd_ = ca.DM(np.asarray(p, dtype=float))
    rho = [ca.MX(form.rho_dyn(pd_, r.current)) for r in records]
    feats = _Features(form, records, rho, theta, np.zeros(0), substeps, threads, False)
    outs = []
    for j, rec in enumerate(records):
        ro = form.rho_out(pd_, rec.current)
        fexpr = form.output(feats.phi[j], ca.DM(rec.x), ca.DM(rec.v), ca.MX(ro))
        outs.append(fexpr)
    fn = ca.Function("simulate", [theta], outs)
    return [np.array(o).ravel() for o in fn.call([ca.DM(0, 1)])]
