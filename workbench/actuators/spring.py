"""Adjustable spring: a control element whose stiffness is the command (paper §4, eq. 4.15).

The element transmits F = k(u) x (N, tension positive, element convention of
:mod:`workbench.actuators.base`) at stroke x = q1 − qs (m); the input is the
stiffness command itself, k(u) = u (N/m), within the physical range [k_min, k_max]
of the mechanism (a variable-lever or variable-length leaf spring, say). It has no
internal state: the stiffness is taken to follow the command at once.

Inverse: u = f⁻¹(x, F), derived symbolically from the force law (CasADi derivative of
the affine law in u, not retyped). The spring rule of docs/science.md §4 (eq. 4.15 in the
workbench's sign convention) comes from :meth:`ControlElement.command`: a spring can
only realise an element force with the sign of the stroke (F·x > 0, i.e. F_a pulling
mass 1 back towards the base's position); otherwise the input goes to k_min, and any
stiffness outside [k_min, k_max] is clipped. At x = 0 every stiffness gives F = 0: the
inverse then returns k_min.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement, InputChannel, Parameter, Sym
from workbench.errors import InputError

__all__ = ["AdjustableSpring"]


class AdjustableSpring(ControlElement):
    """A spring of commanded stiffness between the seat base and mass 1.

    Parameters
    ----------
    values
        Parameter values by name (the element has none; kept for the common interface).
    k_min, k_max
        Stiffness range of the mechanism (N/m), 0 ≤ k_min < k_max. The defaults
        (1–40 kN/m, around the passive horizontal suspension's 10–20 kN/m of
        docs/science.md §1) are illustrative, not from a data sheet.

    Attributes
    ----------
    states
        None.
    inputs
        ``stiffness`` (N/m) in [k_min, k_max].
    parameters
        None.
    """

    name = "adjustable_spring"
    kind = "spring"

    def __init__(
        self,
        values: dict[str, float] | None = None,
        *,
        k_min: float = 1e3,
        k_max: float = 40e3,
    ) -> None:
        if not (math.isfinite(k_min) and math.isfinite(k_max) and 0 <= k_min < k_max):
            raise InputError(
                f"adjustable_spring: need 0 <= k_min < k_max, got {k_min}, {k_max} N/m"
            )
        self.k_min = float(k_min)
        self.k_max = float(k_max)
        super().__init__(values)
        unknown = set(self.values) - set(self.parameter_names)
        if unknown:  # checked here too: base.ControlElement.__init__ lets them through
            raise InputError(
                f"unknown parameter(s) {sorted(unknown)} for model {self.name!r}; "
                f"expected some of {list(self.parameter_names)}"
            )
        f, x, u = ca.SX.sym("F"), ca.SX.sym("x"), ca.SX.sym("u")
        law = self._stiffness_force(u, x)
        slope = ca.jacobian(law, u)
        if ca.depends_on(slope, u):  # the closed form below needs an affine law
            raise InputError("adjustable_spring: force law is not affine in the input")
        u_sol = -ca.substitute(law - f, u, ca.SX.zeros(1)) / slope
        u_sol = ca.if_else(slope != 0, u_sol, self.k_min)  # x = 0: any u gives F = 0
        self._inverse_fn = ca.Function("adjustable_spring_u", [f, x], [u_sol], ["F", "x"], ["u"])

    @staticmethod
    def _stiffness_force(u: Sym, x: Sym) -> Sym:
        # F = k(u) x with k(u) = u (N/m).
        return u * x

    @property
    def states(self) -> tuple[str, ...]:
        """No internal state."""
        return ()

    @property
    def inputs(self) -> tuple[InputChannel, ...]:
        """The stiffness command (N/m) in [k_min, k_max]."""
        return (InputChannel("stiffness", "N/m", self.k_min, self.k_max),)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """No parameters: the stiffness range is a property of the mechanism (constructor)."""
        return ()

    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """The empty state.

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
        return ca.DM.zeros(0, 1)

    def dynamics(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """No dynamics (an empty derivative).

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
        return ca.DM.zeros(0, 1)

    def force(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Element force k(u) x (N, tension positive) at stroke ``x`` (m).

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
        return self._stiffness_force(u[0], x)

    def inverse(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Stiffness (N/m) giving ``f_desired`` (N) at stroke ``x`` (m), before rule and limits.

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
        return self._inverse_fn(f_desired, x)
