"""Ideal force actuator with a first-order force bandwidth (paper §4, eq. 4.17).

The reference for the active elements: the element force F (N, tension positive,
element convention of :mod:`workbench.actuators.base`) follows the force command u
through a first-order lag of cut-off frequency f_c (Hz),

    dF/dt = 2π f_c (u − F),    element force = F,

with u limited to ±F_max (N). The inverse is the identity, derived like the other
elements' inverses rather than typed: the steady state of the dynamics is solved for
F, and that static force law is solved for u (both affine, via CasADi derivatives).
The force does not depend on stroke or velocity, and there is no dissipativity rule
(kind ``"actuator"``).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from workbench import defaults as D
from workbench.actuators.base import ControlElement, InputChannel, Parameter, Sym
from workbench.errors import InputError

__all__ = ["IdealActuator"]


def _solve_affine(residual: ca.SX, unknown: ca.SX) -> ca.SX:
    """Root in ``unknown`` of a residual affine in it: −r(0) / (∂r/∂unknown)."""
    slope = ca.jacobian(residual, unknown)
    if ca.depends_on(slope, unknown):
        raise InputError("ideal_force: the law is not affine; no closed-form inverse")
    return -ca.substitute(residual, unknown, ca.SX.zeros(1)) / slope


class IdealActuator(ControlElement):
    """A force source with a first-order bandwidth between the seat base and mass 1.

    Parameters
    ----------
    values
        Parameter values by name: ``f_c`` (Hz).
    max_force
        Force command limit F_max (N): the command lies in [−F_max, F_max].

    Attributes
    ----------
    states
        ``("F",)``: the element force (N).
    inputs
        ``force``: the force command (N) in ±F_max.
    parameters
        ``f_c``: cut-off frequency of the force bandwidth (Hz).
    """

    name = "ideal_force"
    kind = "actuator"

    def __init__(
        self, values: dict[str, float] | None = None, *, max_force: float = D.IDEAL_MAX_FORCE
    ) -> None:
        if not (math.isfinite(max_force) and max_force > 0):
            raise InputError(f"ideal_force: max_force {max_force} N must be positive")
        self.max_force = float(max_force)
        super().__init__(values)
        unknown = set(self.values) - set(self.parameter_names)
        if unknown:  # checked here too: base.ControlElement.__init__ lets them through
            raise InputError(
                f"unknown parameter(s) {sorted(unknown)} for model {self.name!r}; "
                f"expected some of {list(self.parameter_names)}"
            )
        f_c = float(self.parameter_vector()[0])
        if not (math.isfinite(f_c) and f_c > 0):
            raise InputError(f"ideal_force: f_c = {f_c} Hz must be positive")
        # Static law: steady state of the dynamics (dF/dt = 0) solved for F, then the
        # force at that state solved for the command.
        f, s, u, p = ca.SX.sym("F_des"), ca.SX.sym("s"), ca.SX.sym("u"), ca.SX.sym("p")
        x, v = ca.SX.sym("x"), ca.SX.sym("v")
        s_static = _solve_affine(self.dynamics(s, u, x, v, p), s)
        f_static = ca.substitute(self.force(s, u, x, v, p), s, s_static)
        u_sol = ca.simplify(_solve_affine(f_static - f, u))
        self._inverse_fn = ca.Function("ideal_force_u", [f, p], [u_sol], ["F", "p"], ["u"])

    @property
    def states(self) -> tuple[str, ...]:
        """The element force F (N)."""
        return ("F",)

    @property
    def inputs(self) -> tuple[InputChannel, ...]:
        """The force command (N) within ±F_max."""
        return (InputChannel("force", "N", -self.max_force, self.max_force),)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """``f_c``: cut-off frequency (Hz)."""
        return (Parameter("f_c", "Hz", 0.1, 100.0, 10.0, "cut-off frequency of the force lag"),)

    def time_constant(self, p: np.ndarray | None = None) -> float:
        """Time constant τ = 1/(2π f_c) (s) of the force lag.

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        p = self.parameter_vector() if p is None else np.asarray(p, float)
        return 1.0 / (2 * math.pi * float(p[0]))

    def force_box(
        self, stroke: float, speed: float, p: np.ndarray | None = None
    ) -> tuple[float, float]:
        """±F_max (N): the force follows the command within its limits at any stroke.

        Parameters
        ----------
        stroke
            Largest stroke (m); the force does not depend on it.
        speed
            Largest stroke velocity (m/s); the force does not depend on it.
        p
            Parameter vector (unused).
        """
        return -self.max_force, self.max_force

    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """At rest at the first command: F(0) = u(0) (N).

        Parameters
        ----------
        x0
            Stroke at t = 0 (m).
        v0
            Stroke velocity at t = 0 (m/s).
        u0
            Input at t = 0 (units of :attr:`inputs`).
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        return ca.vertcat(u0[0])

    def dynamics(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """dF/dt = 2π f_c (u − F) (N/s).

        Parameters
        ----------
        s
            Internal state (column, units of :attr:`states`).
        u
            Command input (column, units of :attr:`inputs`).
        x
            Stroke (m).
        v
            Stroke velocity (m/s).
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        return 2 * math.pi * p[0] * (u[0] - s[0])

    def force(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Element force = the state F (N).

        Parameters
        ----------
        s
            Internal state (column, units of :attr:`states`).
        u
            Command input (column, units of :attr:`inputs`).
        x
            Stroke (m).
        v
            Stroke velocity (m/s).
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        return s[0]

    def inverse(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Force command (N) for ``f_desired`` (N): the identity, before saturation.

        Parameters
        ----------
        f_desired
            Desired element force (N, tension positive).
        s
            Internal state (column, units of :attr:`states`).
        x
            Stroke (m).
        v
            Stroke velocity (m/s).
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        return self._inverse_fn(f_desired, p[0])
