"""The closed loop's step over one plant sample, and its controller at an instant.

:func:`build_step` is :class:`workbench.closed_loop.ClosedLoop`'s step function (see
there for the state, the delayed hold and the integration); :func:`controller_function`
the controller alone at rest of the base, which the linearisation of the loop
(:mod:`workbench.stability`) differentiates.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

from workbench.closed_loop.integration import rk4_step
from workbench.controller import PrimaryController

__all__ = ["build_step", "controller_function", "early_slot"]


def early_slot(m: int, frac: float) -> int:
    """Index j of the held command h_{i−j} acting at the start of a plant sample.

    Parameters
    ----------
    m
        Whole plant samples of the delay.
    frac
        The delay's remainder, s (> 0: the earlier command acts on [0, δ]).
    """
    return m + 1 if frac > 0 else m


def _desired_force(loop: Any, values: dict[str, Any], z: Any, k: Any) -> tuple[Any, Any]:
    """F_a (N) and the filters' next states from the signals at an instant."""
    structure = loop.structure
    if structure.is_default:  # eq. (4.14), the expression of every existing result
        fa = PrimaryController().force(ca.vertcat(values["deflection"], values["seat_velocity"]), k)
        return fa, ca.SX.zeros(0, 1)
    return structure.command_force(values, z, k, loop.timing.period)


def _acceleration(loop: Any, M: dict, xc: Any, b: Any, u: Any) -> Any:
    """q̈1 (m/s², eq. 4.7) with base motion ``b`` = [q_s, q̇_s] and held input ``u``."""
    x = xc[: loop.plant.nx]
    fa, _ = loop._forces(xc, b, u)
    return (M["C1"][0, :] @ x + M["D1s"][0, :] @ b + M["D1a"][0, :] @ fa)[0]


def _signals(loop: Any, M: dict, xc: Any, b: Any, meas: tuple, held: Any, qs_ddot: Any) -> dict:
    """The fed-back signals at an instant (only those the structure uses)."""
    structure = loop.structure
    x = xc[: loop.plant.nx]
    values = {"deflection": meas[0], "seat_velocity": meas[1]}
    if structure.uses("relative_velocity"):
        values["relative_velocity"] = x[1] - b[1]
    if structure.uses("seat_acceleration"):
        values["seat_acceleration"] = _acceleration(loop, M, xc, b, held)
    if structure.uses("base_acceleration"):
        values["base_acceleration"] = qs_ddot
    return values


def build_step(loop: Any, parametric: bool = False) -> ca.Function:
    """The loop's step ``(state, w0, w1, k[, p]) -> (next, out)`` over one plant sample.

    The state is [body, element, sensor chain | held commands | controller filters |
    weighting filter]; ``k`` the controller's parameters
    (:attr:`workbench.controller_structure.ControllerStructure.parameter_names`).

    Why long: the step is one expression graph (measurements, command, delayed hold, the
    split integration, outputs) whose parts share the symbols of one sample.

    Parameters
    ----------
    loop
        The :class:`workbench.closed_loop.ClosedLoop`.
    parametric
        With the plant parameters p as a fifth input.
    """
    p = ca.SX.sym("p", loop.n_parameters) if parametric else None
    M = loop._matrices(p)
    nc, nb, nz = loop.n_continuous, loop.n_buffer, loop.n_controller
    rows = loop.input_rows
    nw = len(rows)
    st = ca.SX.sym("state", loop.n_state)
    xc, buf = st[:nc], st[nc : nc + nb]
    zc, xf = st[nc + nb : nc + nb + nz], st[nc + nb + nz :]
    w0 = ca.SX.sym("w0", nw)
    w1 = ca.SX.sym("w1", nw)
    k = ca.SX.sym("k", loop.n_gains)
    x, s, xi = loop._split(xc)
    b0, b1 = w0[:2], w1[:2]  # the base motion, interpolated within the sample
    noise = w0[nw - len(loop.noise_channels) :] if loop.noise_channels else ca.SX.zeros(0)
    d, v = x[0] - b0[0], x[1] - b0[1]
    nu, L = loop.n_inputs, loop.buffer_length
    m, frac = loop.timing.plant_delay
    h = loop.h
    f = frac / h  # fraction of the sample before the delayed command arrives
    if loop.strategy is not None:
        held = [buf[j * nu : (j + 1) * nu] for j in range(L)]  # h_{i-1}, …, h_{i-L}
        d_meas, v_meas = loop.sensors.output(xi, d, x[1], noise)
        early = early_slot(m, frac)
        acting = held[early - 1] if early >= 1 else None  # the command acting at the instant
        qs_ddot = w0[rows.index("qs_ddot")] if "qs_ddot" in rows else None
        values = _signals(loop, M, xc, b0, (d_meas, v_meas), acting, qs_ddot)
        fa_des, z_new = _desired_force(loop, values, zc, k)  # eq. (4.14) for the default
        u_new = loop.strategy.command(fa_des, s, d_meas, v)
        flag = w0[rows.index("controller_sample")] > 0.5 if loop._phased else None
        h_now = ca.if_else(flag, u_new, held[0]) if loop._phased else u_new
        z_next = ca.if_else(flag, z_new, zc) if (loop._phased and nz) else z_new
        seq = [h_now, *held]  # seq[j] = h_{i-j}
        u_late = seq[m]  # acts on [δ, T]
        u_early = seq[m + 1] if frac > 0 else u_late  # acts on [0, δ]
        buf_next = ca.vertcat(*seq[:L]) if L else ca.SX.zeros(0)
        measured = ca.vertcat(d_meas, v_meas)
    else:
        fa_des = ca.SX(0)
        h_now = u_late = u_early = ca.SX.zeros(0, 1)
        buf_next = ca.SX.zeros(0)
        z_next = ca.SX.zeros(0)
        measured = ca.SX.zeros(0, 1)
    fa, _ = loop._forces(xc, b0, u_early)
    acc = (M["C1"][0, :] @ x + M["D1s"][0, :] @ b0 + M["D1a"][0, :] @ fa)[0]  # (4.7)
    Fd = loop.filter
    aw = (ca.DM(Fd.C) @ xf + ca.DM(Fd.D) * acc)[0]
    xf_next = ca.DM(Fd.A) @ xf + ca.DM(Fd.B) * acc

    def rhs(u: ca.SX):
        return lambda zz, w: loop._rhs(zz, w, u, M, noise)

    if frac > 0:
        n1 = max(1, math.ceil(loop.substeps * f - 1e-9))
        n2 = max(1, math.ceil(loop.substeps * (1 - f) - 1e-9))
        bf = (1 - f) * b0 + f * b1
        mid = rk4_step(rhs(u_early), xc, b0, bf, frac, n1)
        xc_next = rk4_step(rhs(u_late), mid, bf, b1, h - frac, n2)
    else:
        xc_next = rk4_step(rhs(u_late), xc, b0, b1, h, loop.substeps)
    out = ca.vertcat(acc, d, x[1], fa, aw, fa_des, h_now, measured)
    ins, names = [st, w0, w1, k], ["state", "w0", "w1", "k"]
    if parametric:
        ins, names = [*ins, p], [*names, "p"]
    return ca.Function(
        "closed_loop_pstep" if parametric else "closed_loop_step",
        ins,
        [ca.vertcat(xc_next, buf_next, z_next, xf_next), out],
        names,
        ["next", "out"],
    )


def controller_function(loop: Any) -> ca.Function:
    """The controller at an instant, base at rest and noise zero:
    ``(xc, z, u_acting, k) -> (u, z_next)``.

    ``xc`` the continuous state (body, element, sensor chain), ``z`` the filters' states
    after the previous instant, ``u_acting`` the element input acting at the instant (it
    sets the seat's acceleration), ``k`` the parameters; ``u`` the element input the
    strategy sends, ``z_next`` the filters' states after the instant.

    Parameters
    ----------
    loop
        The :class:`workbench.closed_loop.ClosedLoop` (with a controller).
    """
    xc = ca.SX.sym("xc", loop.n_continuous)
    z = ca.SX.sym("z", loop.n_controller)
    ua = ca.SX.sym("u_acting", loop.n_inputs)
    k = ca.SX.sym("k", loop.n_gains)
    x, s, xi = loop._split(xc)
    noise = ca.SX.zeros(len(loop.noise_channels))
    meas = loop.sensors.output(xi, x[0], x[1], noise)
    b = ca.DM.zeros(2)
    values = _signals(loop, loop._matrices(), xc, b, meas, ua, ca.SX(0))
    fa_des, z_next = _desired_force(loop, values, z, k)
    u = loop.strategy.command(fa_des, s, meas[0], x[1])
    return ca.Function(
        "controller", [xc, z, ua, k], [u, z_next], ["xc", "z", "u_acting", "k"], ["u", "z_next"]
    )
