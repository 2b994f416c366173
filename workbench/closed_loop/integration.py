"""The pieces of one closed-loop sample: RK4 with interpolated input, end stops, the JIT.

The classical fourth-order Runge–Kutta step with the base motion interpolated linearly
within the sample, the end-stop buffers past the travel limit (docs/science.md §4) and
the options of CasADi's C just-in-time compilation (:mod:`workbench.jit`) that every
compiled simulation of the workbench uses.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from workbench.errors import InputError
from workbench.jit import JIT_OPTIONS, have_compiler

__all__ = ["EndStops", "rk4_step", "have_compiler", "JIT_OPTIONS"]


@dataclass(frozen=True)
class EndStops:
    """Buffers that the seat hits beyond its travel limit (docs/science.md §4).

    Parameters
    ----------
    limit
        Free travel either side of centre before contact, m (> 0).
    stiffness
        Buffer stiffness, N/m (≥ 0), engaging linearly past the limit.
    damping
        Buffer damping, N s/m (≥ 0), acting only while in contact.
    """

    limit: float
    stiffness: float = 2.0e5
    damping: float = 500.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.limit) and self.limit > 0):
            raise InputError(f"end-stop limit {self.limit} m must be positive")
        if not (self.stiffness >= 0 and self.damping >= 0):
            raise InputError("end-stop stiffness and damping must be non-negative")

    def force(self, d: ca.SX, v: ca.SX) -> ca.SX:
        """Force on mass 1 (N) for deflection ``d = q1 − qs`` (m) and its rate ``v`` (m/s).

        Parameters
        ----------
        d
            Deflection q1 − qs, m.
        v
            Its rate q̇1 − q̇s, m/s.
        """
        over = ca.fmax(d - self.limit, 0) + ca.fmin(d + self.limit, 0)  # penetration, m
        contact = ca.fabs(d) > self.limit
        return -self.stiffness * over - ca.if_else(contact, self.damping * v, 0)


def rk4_step(
    f: Callable[[ca.SX, ca.SX], ca.SX], x: ca.SX, w0: ca.SX, w1: ca.SX, h: float, substeps: int
) -> ca.SX:
    """Advance ``dx/dt = f(x, w)`` over one sample with RK4 and linear input interpolation.

    Parameters
    ----------
    f
        Right-hand side, ``f(x, w)``.
    x
        State at the start of the sample.
    w0, w1
        Inputs at the start and the end of the sample.
    h
        Sample period, s.
    substeps
        RK4 steps per sample.
    """
    hs = h / substeps
    for i in range(substeps):
        a, b = i / substeps, (i + 0.5) / substeps
        c = (i + 1) / substeps
        wa, wb, wc = (1 - a) * w0 + a * w1, (1 - b) * w0 + b * w1, (1 - c) * w0 + c * w1
        k1 = f(x, wa)
        k2 = f(x + hs / 2 * k1, wb)
        k3 = f(x + hs / 2 * k2, wb)
        k4 = f(x + hs * k3, wc)
        x = x + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x
