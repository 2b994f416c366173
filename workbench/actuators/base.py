"""The one interface every control element implements (paper §3–4, Fig. 3).

A control element sits between the seat base and mass 1. It has internal states
(hysteresis, coil current, muscle pressures), command inputs with physical limits
(coil current, valve pressure, force command), parameters with units and bounds, a
forward force law with its own dynamics, and an inverse (desired force → input).
Everything is a CasADi expression so that the same element serves simulation,
identification, the Pareto NLP and code export.

Sign convention
---------------
All element methods work in the *element* (load-cell) convention of a test press:
``x`` is the element's stroke (m), ``v = dx/dt`` (m/s), and ``force`` is the force
the element transmits, positive in tension, so a damper gives ``force ≈ c v`` with
``c > 0``. Mounted in the seat, the stroke is the suspension deflection
``x = q1 − qs`` and the force on mass 1 (the paper's F_a, eq. 4.3) is
``F_a = −force``. :func:`force_on_mass` and :func:`element_force` convert.

The dissipativity rule of docs/science.md §4 in this convention: a spring or damper can
only realise a desired element force that has the sign of the stroke (spring) or of
the stroke velocity (damper); otherwise the input goes to its minimum.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from workbench.errors import InputError

__all__ = [
    "Parameter",
    "InputChannel",
    "ControlElement",
    "force_on_mass",
    "element_force",
]

Kind = Literal["spring", "damper", "actuator"]
Sym = ca.SX | ca.MX


@dataclass(frozen=True)
class Parameter:
    """One model parameter.

    Parameters
    ----------
    name
        Symbol, e.g. ``"c0a"``.
    unit
        SI unit of the value as the model uses it, e.g. ``"N s/m"``.
    lower, upper
        Bounds used by identification (same unit).
    nominal
        A typical value (same unit), used as the default and to scale the fit.
    description
        What the parameter means.
    """

    name: str
    unit: str
    lower: float
    upper: float
    nominal: float
    description: str = ""

    def __post_init__(self) -> None:
        if not self.lower <= self.upper:
            raise InputError(
                f"parameter {self.name!r}: lower bound {self.lower} > upper bound {self.upper}"
            )


@dataclass(frozen=True)
class InputChannel:
    """One command input with its physical limits.

    Parameters
    ----------
    name
        e.g. ``"current"``.
    unit
        e.g. ``"A"``, ``"Pa"``, ``"N"``.
    lower, upper
        Physical limits (saturation), same unit.
    """

    name: str
    unit: str
    lower: float
    upper: float


class ControlElement(ABC):
    """A control element: states, inputs, parameters, forward law, dynamics, inverse.

    Subclasses set the class attributes ``name`` and ``kind`` and implement the
    abstract methods with
    CasADi expressions (they must also accept NumPy floats where noted).

    Attributes
    ----------
    name
        Model name as used in study files (e.g. ``"bouc_wen_modified"``).
    kind
        ``"spring"``, ``"damper"`` or ``"actuator"``: which rule of docs/science.md §4 the
        command strategy applies.
    states
        Names of the internal states (may be empty).
    inputs
        The command inputs with their limits.
    parameters
        The parameters with units and bounds.
    values
        Current parameter values by name (SI units); defaults to the nominals.

    Parameters
    ----------
    values
        Parameter values by name (SI units); missing names take their nominals.
    """

    name: str = ""
    kind: Kind = "actuator"

    def __init__(self, values: dict[str, float] | None = None) -> None:
        values = dict(values or {})
        unknown = sorted(set(values) - set(self.parameter_names))
        if unknown:
            raise InputError(
                f"unknown parameter(s) {unknown} for model {self.name!r}; "
                f"expected some of {list(self.parameter_names)}"
            )
        self.values: dict[str, float] = {k: float(v) for k, v in values.items()}

    # -- declarations -----------------------------------------------------------------
    @property
    @abstractmethod
    def states(self) -> tuple[str, ...]:
        """Names of the internal states."""

    @property
    @abstractmethod
    def inputs(self) -> tuple[InputChannel, ...]:
        """Command inputs with their physical limits."""

    @property
    @abstractmethod
    def parameters(self) -> tuple[Parameter, ...]:
        """Parameters with units and bounds."""

    # -- model ------------------------------------------------------------------------
    @abstractmethod
    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """Internal state at the start of a record or a simulation.

        Parameters
        ----------
        x0, v0
            Stroke (m) and stroke velocity (m/s) at t = 0.
        u0
            Input at t = 0 (units of :attr:`inputs`).
        p
            Parameter vector in the order of :attr:`parameters`.
        """

    @abstractmethod
    def dynamics(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Time derivative of the internal state, ``ds/dt`` (state units per second).

        Parameters
        ----------
        s
            Internal state (column, length ``len(states)``).
        u
            Command input (column, length ``len(inputs)``).
        x, v
            Stroke (m) and stroke velocity (m/s).
        p
            Parameter vector.
        """

    @abstractmethod
    def force(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Element force (N, element convention, positive in tension).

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

    @abstractmethod
    def inverse(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Input that realises the desired element force, before any rule or limit.

        Derived symbolically from :meth:`force` where the law allows it.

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

    # -- shared machinery --------------------------------------------------------------
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the parameters, in vector order."""
        return tuple(q.name for q in self.parameters)

    def parameter_vector(self, values: dict[str, float] | None = None) -> np.ndarray:
        """Parameter values as a vector in :attr:`parameters` order.

        Parameters
        ----------
        values
            Values by name (SI); missing names fall back to :attr:`values`, then to
            the nominals. An unknown name raises :class:`InputError`.
        """
        merged = {q.name: q.nominal for q in self.parameters}
        merged.update(self.values)
        if values:
            unknown = set(values) - set(merged)
            if unknown:
                raise InputError(
                    f"unknown parameter(s) {sorted(unknown)} for model {self.name!r}; "
                    f"expected some of {list(self.parameter_names)}"
                )
            merged.update(values)
        return np.array([float(merged[n]) for n in self.parameter_names])

    # -- fitting hooks (record-based identification, workbench.identify.records) -------
    def rescale_start(self, values: np.ndarray, given: set[str]) -> None:
        """Adjust a fit's start vector in place where one start value implies others.

        The default does nothing; the Bouc–Wen damper rescales β, γ for an exponent n
        other than the nominal one.

        Parameters
        ----------
        values
            Full start vector (SI), in :attr:`parameters` order.
        given
            Names whose start (or fixed value) the study gives; these stay as given.
        """
        return None

    def default_fixed(self) -> dict[str, float | None]:
        """Parameters the element itself holds fixed unless a study frees them, beside
        its model's default fixed set (``workbench.identify.records.DEFAULT_FIXED``).

        Values are SI; None means the nominal value. The default holds none; the
        Bouc–Wen damper with a force offset holds ``x0`` (k1·x0 and the offset are one
        constant force).

        Returns
        -------
        dict
            Parameter name → value (SI) or None.
        """
        return {}

    def unidentifiable(self, free: set[str]) -> str | None:
        """Why a fit cannot free these parameters together (a flat direction), or None.

        The default accepts any set.

        Parameters
        ----------
        free
            Names of the parameters a fit would leave free.

        Returns
        -------
        str or None
            The reason, for an error message, or None when the set can be fitted.
        """
        return None

    def convex_start(
        self,
        p: np.ndarray,
        free: set[str],
        records: Sequence[Any],
        masks: Sequence[np.ndarray],
        substeps: Sequence[int],
        weights: Sequence[float],
        lower: np.ndarray,
        upper: np.ndarray,
    ) -> np.ndarray | None:
        """Convex initial guess of a record fit, or None when the model has none.

        The default has none; the MR dampers form one by bounded least squares.

        Parameters
        ----------
        p
            Full parameter vector (SI) to start from.
        free
            Names of the free parameters (the others keep their values in ``p``).
        records
            Fit records (``t`` in s, ``x`` in m, ``v`` in m/s, ``force`` in N,
            constant ``current``).
        masks
            Evaluated samples of each record (boolean arrays).
        substeps
            RK4 sub-steps per sample of each record.
        weights
            Weight of each record's residual, 1/‖F − mean F‖₂ (1/N).
        lower, upper
            Full-vector bounds (SI).

        Returns
        -------
        numpy.ndarray or None
            Full parameter vector, or None.
        """
        return None

    # -- what only some elements have: each default says "none" --------------------------
    def fastest_rate(self, p: Sym | np.ndarray) -> float | None:
        """The fastest rate of the element's own dynamics (1/s), where the model states it.

        The default states none: the loop and the export then probe the element
        (:meth:`workbench.closed_loop.ClosedLoop.fastest_rate`).

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        return None

    def force_range(self, x: float, p: np.ndarray | None = None) -> tuple[float, float] | None:
        """Least and greatest element force (N) reachable at stroke ``x`` (m), or None.

        The default has no range (a damper's force depends on the velocity, not on a
        reachable set at rest); the muscle pair gives one.

        Parameters
        ----------
        x
            Stroke (m).
        p
            Parameter vector; defaults to :meth:`parameter_vector`.
        """
        return None

    def force_box(
        self, stroke: float, speed: float, p: np.ndarray | None = None
    ) -> tuple[float, float]:
        """The widest element force range (N) over strokes |x| ≤ ``stroke`` and velocities.

        The box of forces the element can produce at some input and state, with no rule
        of docs/science.md §4 (no passivity): what the convex relaxation of the limit of
        performance (:mod:`workbench.limit`) lets the force be. With a static range
        (:meth:`force_range`) it is the envelope of that range over 41 strokes in
        [−stroke, stroke]; without one (a damper, whose force needs motion) it is the
        envelope of the force over a steady cycle x = stroke sin ω t with ω = speed /
        stroke, at each corner of the inputs' limits, the model's own dynamics
        integrated by LSODA (the last of three periods read, 401 samples).

        Parameters
        ----------
        stroke
            Largest stroke |x| (m), > 0.
        speed
            Largest stroke velocity |v| (m/s) of the cycle, > 0 (unused with a static range).
        p
            Parameter vector; defaults to :meth:`parameter_vector`.

        Returns
        -------
        tuple of float
            Least and greatest element force (N, tension positive).
        """
        if not (np.isfinite(stroke) and stroke > 0 and np.isfinite(speed) and speed > 0):
            raise InputError(f"force_box: stroke {stroke} m and speed {speed} m/s must be > 0")
        p = self.parameter_vector() if p is None else np.asarray(p, float)
        if self.force_range(0.0, p) is not None:
            ranges = np.array(
                [self.force_range(float(x), p) for x in np.linspace(-1, 1, 41) * stroke]
            )
            return float(ranges[:, 0].min()), float(ranges[:, 1].max())
        return self._cycle_envelope(float(stroke), float(speed), p)

    def _cycle_envelope(self, stroke: float, speed: float, p: np.ndarray) -> tuple[float, float]:
        """Least and greatest force (N) over a steady sinusoidal cycle at each input corner."""
        fun = self.functions()
        omega = speed / stroke
        period = 2 * np.pi / omega
        lo, hi = self.input_bounds()
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(len(lo), -1).T
        forces = []
        for u in corners:
            s0 = np.asarray(ca.DM(self.initial_state(0.0, speed, u, p))).ravel()

            def rate(t: float, s_: np.ndarray, u_: np.ndarray = u) -> np.ndarray:
                x, v = stroke * np.sin(omega * t), speed * np.cos(omega * t)
                return np.asarray(fun["dynamics"](s_, u_, x, v, p)).ravel()

            t_read = np.linspace(2 * period, 3 * period, 401)
            sol = solve_ivp(rate, (0.0, 3 * period), s0, "LSODA", t_eval=t_read, rtol=1e-8)
            if not sol.success:
                raise InputError(f"force_box: the {self.name} cycle did not integrate")
            for t, s_t in zip(t_read, sol.y.T, strict=True):
                x, v = stroke * np.sin(omega * t), speed * np.cos(omega * t)
                forces.append(float(fun["force"](s_t, u, x, v, p)))
        return float(min(forces)), float(max(forces))

    def hysteresis_rate(self, p: Any, current: Any) -> Any:
        """Stiffness of a saturated hysteresis per unit driving velocity κ (1/m), or None.

        The default has no hysteresis; the Bouc–Wen damper gives its κ.

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        current
            Command input (e.g. coil current, A).
        """
        return None

    def admissible(self, p: Any, current: Any) -> Any:
        """Quantities of the model's laws that must not be negative at an input, or None.

        The default has none; the MR dampers keep their current laws non-negative.

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        current
            Command input (e.g. coil current, A).
        """
        return None

    def admissible_scale(self, p: Any, current: Any) -> Any:
        """Typical magnitudes of :meth:`admissible` (same order), for scaling.

        The default is :meth:`admissible` itself.

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        current
            Command input (e.g. coil current, A).
        """
        return self.admissible(p, current)

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper input limits as vectors."""
        return (
            np.array([c.lower for c in self.inputs], dtype=float),
            np.array([c.upper for c in self.inputs], dtype=float),
        )

    def saturate(self, u: Sym) -> Sym:
        """Clip an input to its physical limits.

        Parameters
        ----------
        u
            Command input (column, units of :attr:`inputs`).
        """
        lo, hi = self.input_bounds()
        return ca.fmin(ca.fmax(u, ca.DM(lo)), ca.DM(hi))

    def command(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Input that the control strategy sends for a desired element force.

        Applies the rule of docs/science.md §4 for the element's :attr:`kind` (in the
        element convention: a spring realises only ``f_desired · x > 0``, a damper only
        ``f_desired · v > 0``, else its minimum input), then saturation.

        Parameters
        ----------
        f_desired
            Desired element force (N, element convention; ``= −F_a``).
        s, x, v, p
            As in :meth:`force`.
        """
        u = self.inverse(f_desired, s, x, v, p)
        lo, _ = self.input_bounds()
        if self.kind == "spring":
            u = ca.if_else(f_desired * x > 0, u, ca.DM(lo))
        elif self.kind == "damper":
            u = ca.if_else(f_desired * v > 0, u, ca.DM(lo))
        return self.saturate(u)

    def functions(self) -> dict[str, ca.Function]:
        """Named CasADi functions of the element (SX), for simulation and export.

        Returns
        -------
        dict
            ``"dynamics"(s, u, x, v, p) -> ds``, ``"force"(s, u, x, v, p) -> F``,
            ``"inverse"(F, s, x, v, p) -> u``, ``"command"(F, s, x, v, p) -> u``.
        """
        ns, nu, npar = len(self.states), len(self.inputs), len(self.parameters)
        s = ca.SX.sym("s", ns)
        u = ca.SX.sym("u", nu)
        x = ca.SX.sym("x")
        v = ca.SX.sym("v")
        p = ca.SX.sym("p", npar)
        f = ca.SX.sym("F")
        args = ["s", "u", "x", "v", "p"]
        return {
            "dynamics": ca.Function(
                f"{self.name}_dynamics",
                [s, u, x, v, p],
                [self.dynamics(s, u, x, v, p)],
                args,
                ["ds"],
            ),
            "force": ca.Function(
                f"{self.name}_force", [s, u, x, v, p], [self.force(s, u, x, v, p)], args, ["F"]
            ),
            "inverse": ca.Function(
                f"{self.name}_inverse",
                [f, s, x, v, p],
                [self.inverse(f, s, x, v, p)],
                ["F", "s", "x", "v", "p"],
                ["u"],
            ),
            "command": ca.Function(
                f"{self.name}_command",
                [f, s, x, v, p],
                [self.command(f, s, x, v, p)],
                ["F", "s", "x", "v", "p"],
                ["u"],
            ),
        }


def force_on_mass(element_force_n: Sym | float) -> Sym | float:
    """Force on mass 1 (the paper's F_a, N) from the element force (N, tension +).

    Parameters
    ----------
    element_force_n
        Element force (N, tension positive).
    """
    return -element_force_n


def element_force(force_on_mass_n: Sym | float) -> Sym | float:
    """Element force (N, tension +) that puts ``force_on_mass_n`` (N) on mass 1.

    Parameters
    ----------
    force_on_mass_n
        Force on mass 1 (N).
    """
    return -force_on_mass_n
