"""The algebraic (tanh) MR damper ``F = c(i) v + k x + f0 + α(i) tanh(β v + δ x)``
(docs/science.md §5)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement, InputChannel, Parameter, Sym
from workbench.actuators.mr_damper.convex import convex_start_tanh
from workbench.actuators.mr_damper.laws import (
    INPUT_UNITS,
    ConstantInputForm,
    _check_current_max,
    _check_input,
    _coil_lag_parameter,
    published_utfsm_parameters,
)
from workbench.errors import InputError


class AlgebraicDamper(ControlElement):
    """Smooth algebraic MR damper ``F = c(i) v + k x + f0 + α(i) tanh(β v + δ x)``.

    ``c(i) = c_0 + c_1 i`` and ``α(i) = alpha_0 + alpha_1 i`` are affine in the
    current, so the law is affine in i: ``F = a(x, v) + b(x, v) i``. The inverse is the
    closed form ``i = (F − a)/b`` with ``a`` the law at i = 0 (``ca.substitute``) and
    ``b = ∂F/∂i`` (``ca.jacobian``), both taken from the one symbolic law, not typed a
    second time; where ``|b|`` is below 1e-9 N/A the inverse returns 0 A. Without a
    coil lag the element has no state.

    Parameters
    ----------
    values
        Parameter values by name (SI); the rest take their nominals.
    current_max
        Upper current limit (A); the lower limit is 0 A.
    coil_lag
        Add the state ``i_eff`` (A) and the parameter ``tau_coil`` (s).
    force_offset
        Accepted for symmetry with :class:`BoucWenDamper` and changes nothing: ``f0`` is
        this model's constant force offset (N), always in the law and free by default,
        and the law has no ``x0`` to trade against it (``k x``, not ``k (x − x0)``).
    input
        The command: ``"current"`` (A, the default) or ``"voltage"`` (V): Spencer et
        al.'s (1997) voltage-driven form, whose laws are written in the command filtered
        by his first-order filter u̇ = −(u − v)/``tau_coil`` (η = 1/``tau_coil``), so a
        voltage implies the filter state and ``tau_coil``; the laws' units are then per
        V, and ``current_max`` is the command's upper limit in V.

    Notes
    -----
    Parameters: ``c_0`` (N s/m), ``c_1`` (N s/(m A)), ``k`` (N/m), ``f0`` (N),
    ``alpha_0`` (N), ``alpha_1`` (N/A), ``beta`` (s/m), ``delta`` (1/m), ``tau_coil`` (s).
    Nominal c(i) and α(i) are the straight lines (least squares on [0, 1] A) through
    the post-yield asymptote of the published Bouc–Wen fit, ``c0 c1/(c0+c1)`` and
    ``c1 α z_s/(c0+c1)`` with ``z_s = (A/(2β))^(1/2)``; ``k`` is its k1; β = 200 s/m
    (the knee near 5 mm/s) and δ = 0 are order-of-magnitude starts, not measured.
    """

    name = "mr_tanh"
    kind = "damper"

    def __init__(
        self,
        values: dict[str, float] | None = None,
        *,
        current_max: float = 1.0,
        coil_lag: bool = False,
        force_offset: bool = False,
        input: str = "current",  # noqa: A002 - the study key's name
    ) -> None:
        self.current_max = _check_current_max(current_max)
        self.input = _check_input(input)
        self.coil_lag = bool(coil_lag) or self.input == "voltage"
        if not isinstance(force_offset, bool):
            raise InputError(
                f"model_options.force_offset must be true or false, not {force_offset!r}"
            )
        self.force_offset = force_offset  # f0 is the offset either way
        self._parameters = self._build_parameters()
        self._index = {q.name: k for k, q in enumerate(self._parameters)}
        super().__init__(values)
        self._inverse_fn = self._build_inverse()

    def _build_parameters(self) -> tuple[Parameter, ...]:
        pub = published_utfsm_parameters()
        i = np.linspace(0.0, 1.0, 21)
        alpha = pub["alpha_0"] + pub["alpha_1"] * i + pub["alpha_2"] * i**2
        beta = pub["beta_0"] * np.exp(pub["beta_1"] * i)
        c0 = pub["c0_0"] + pub["c0_1"] * i
        c1 = pub["c1_0"] + pub["c1_1"] * i
        z_s = np.sqrt(pub["A"] / (2 * beta))
        c_line = np.polynomial.polynomial.polyfit(i, c0 * c1 / (c0 + c1), 1)
        a_line = np.polynomial.polynomial.polyfit(i, c1 * alpha * z_s / (c0 + c1), 1)
        im, iu = self.current_max, INPUT_UNITS[self.input]
        params = [
            Parameter("c_0", "N s/m", 0.0, 1e5, float(c_line[0]), f"viscous damping at 0 {iu}"),
            Parameter(
                "c_1",
                f"N s/(m {iu})",
                -1e5 / im,
                1e5 / im,
                float(c_line[1]),
                f"viscous damping per {iu}",
            ),
            Parameter("k", "N/m", -1e4, 1e5, pub["k1"], "stiffness"),
            Parameter("f0", "N", -1e3, 1e3, 0.0, "force offset"),
            Parameter("alpha_0", "N", 0.0, 1e4, float(a_line[0]), f"yield force at 0 {iu}"),
            Parameter(
                "alpha_1", f"N/{iu}", -1e4 / im, 1e4 / im, float(a_line[1]), f"yield force per {iu}"
            ),
            Parameter("beta", "s/m", 0.0, 1e4, 200.0, "velocity sharpness of the tanh"),
            Parameter("delta", "1/m", -1e3, 1e3, 0.0, "stroke term inside the tanh"),
        ]
        if self.coil_lag:
            params.append(_coil_lag_parameter())
        return tuple(params)

    @property
    def states(self) -> tuple[str, ...]:
        return ("i_eff",) if self.coil_lag else ()

    @property
    def inputs(self) -> tuple[InputChannel, ...]:
        return (InputChannel(self.input, INPUT_UNITS[self.input], 0.0, self.current_max),)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        return self._parameters

    def options(self) -> dict[str, Any]:
        """Constructor options (current_max, coil_lag and, when given, force_offset) as
        plain data."""
        out: dict[str, Any] = {"current_max": self.current_max, "coil_lag": self.coil_lag}
        if self.force_offset:  # only when on: results without it stay as they were
            out["force_offset"] = True
        if self.input != "current":
            out["input"] = self.input
        return out

    def _p(self, p: Any, name: str) -> Any:
        return p[self._index[name]]

    def law(self, quantity: str, p: Any, current: Any) -> Any:
        """``c`` (N s/m) or ``alpha`` (N) at a current (A).

        Parameters
        ----------
        quantity
            Name of the current-dependent quantity (e.g. ``alpha``, ``c``).
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        current
            Coil current (A).
        """
        if quantity == "c":
            return self._p(p, "c_0") + self._p(p, "c_1") * current
        if quantity == "alpha":
            return self._p(p, "alpha_0") + self._p(p, "alpha_1") * current
        raise InputError(f"mr_tanh has no law {quantity!r}; expected 'c' or 'alpha'")

    def admissible(self, p: Any, current: Any) -> Any:
        """Quantities that must not be negative at a current (A): c(i), α(i).

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        current
            Coil current (A).
        """
        return ca.vertcat(self.law("c", p, current), self.law("alpha", p, current))

    def constant_input_form(self, fixed: dict[str, float] | None = None) -> ConstantInputForm:
        """The law at constant current: no state, ``rho_dyn = (beta, delta)``,
        feature ``tanh(β v + δ x)``, ``rho_out = (c(i), k, f0, α(i))``.

        Parameters
        ----------
        fixed
            Accepted for interface symmetry; nothing can be dropped here.
        """

        def rho_dyn(p: Any, i: Any) -> Any:
            return ca.vertcat(self._p(p, "beta"), self._p(p, "delta"))

        def feature(s: Any, x: Any, v: Any, rho: Any) -> Any:
            return ca.tanh(rho[0] * v + rho[1] * x)

        def rho_out(p: Any, i: Any) -> Any:
            return ca.vertcat(
                self.law("c", p, i), self._p(p, "k"), self._p(p, "f0"), self.law("alpha", p, i)
            )

        def output(phi: Any, x: Any, v: Any, ro: Any) -> Any:
            return ro[0] * v + ro[1] * x + ro[2] + ro[3] * phi

        def rates(s: Any, x: Any, v: Any, rho: Any) -> Any:
            return ca.SX(0, 1)

        def initial_state(x0: Any, v0: Any, rho: Any) -> Any:
            return ca.SX(0, 1)

        return ConstantInputForm(
            states=(),
            dyn_names=("beta", "delta"),
            out_names=("c", "k", "f0", "alpha"),
            rho_dyn=rho_dyn,
            rho_out=rho_out,
            rates=rates,
            feature=feature,
            output=output,
            initial_state=initial_state,
        )

    def force_at(self, current: Any, s: Any, x: Any, v: Any, p: Any) -> Any:
        """Element force (N) at a given (effective) current (A).

        Parameters
        ----------
        current
            Coil current (A).
        s
            Internal state (column, units of :attr:`states`).
        x
            Stroke (m).
        v
            Stroke velocity (m/s).
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        form = self.constant_input_form()
        phi = form.feature(s, x, v, form.rho_dyn(p, current))
        return form.output(phi, x, v, form.rho_out(p, current))

    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """Empty, or ``i_eff = u0`` with a coil lag.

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
        if not self.coil_lag:
            return ca.DM(0, 1)
        u = ca.DM(u0) if not isinstance(u0, ca.SX | ca.MX) else u0
        return u[0]

    def dynamics(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Time derivative of the internal state, ``ds/dt``.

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
        if not self.coil_lag:
            return ca.SX(0, 1) if not isinstance(u, ca.MX) else ca.MX(0, 1)
        return (u[0] - s[0]) / self._p(p, "tau_coil")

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
        i = s[0] if self.coil_lag else u[0]
        return self.force_at(i, s, x, v, p)

    def _build_inverse(self) -> ca.Function:
        ns, npar = len(self.states), len(self.parameters)
        f = ca.SX.sym("F")
        s = ca.SX.sym("s", ns)
        x = ca.SX.sym("x")
        v = ca.SX.sym("v")
        p = ca.SX.sym("p", npar)
        i = ca.SX.sym("i")
        law = self.force_at(i, s, x, v, p)
        a = ca.substitute(law, i, ca.SX(0))  # F at 0 A
        b = ca.jacobian(law, i)  # ∂F/∂i, free of i since the law is affine in i
        if ca.depends_on(b, i):  # pragma: no cover - guards a future non-affine edit
            raise RuntimeError("mr_tanh law is no longer affine in the current")
        cur = ca.if_else(ca.fabs(b) > 1e-9, (f - a) / b, 0.0)
        return ca.Function("mr_tanh_inverse", [f, s, x, v, p], [cur])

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
        """Convex start over a grid of β, bounded least squares in the linear parameters
        (:func:`~workbench.actuators.mr_damper.convex.convex_start_tanh`).

        Parameters
        ----------
        p
            Full parameter vector (SI) to start from.
        free
            Names of the free parameters.
        records
            Fit records (``t`` s, ``x`` m, ``v`` m/s, ``force`` N, constant ``current`` A).
        masks
            Evaluated samples of each record.
        substeps
            RK4 sub-steps per sample of each record.
        weights
            Weight of each record's residual, 1/‖F − mean F‖₂ (1/N).
        lower, upper
            Full-vector bounds (SI).
        """
        return convex_start_tanh(self, p, free, records, masks, list(weights), lower, upper)

    def inverse(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Input that realises the desired element force, before any rule or limit.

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
        return self._inverse_fn(f_desired, s, x, v, p)
