"""The modified Bouc–Wen MR damper (Spencer et al. 1997; docs/science.md §5)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement, InputChannel, Parameter, Sym
from workbench.actuators.mr_damper.convex import convex_start_bouc_wen, rescale_shape
from workbench.actuators.mr_damper.laws import (
    _INVERSE_ITERATIONS,
    CURRENT_LAWS,
    INPUT_UNITS,
    ConstantInputForm,
    _approximate_law,
    _check_current_max,
    _check_input,
    _coil_lag_parameter,
    _law_parameters,
    bouc_wen_rate,
    current_law,
    published_utfsm_parameters,
)
from workbench.errors import InputError


def _offset_parameter() -> Parameter:
    # ±1 kN: the size of the UTFSM damper's forces; the shaking-table damper of issue 20
    # carries about +100 N (accumulator preload or a load-cell offset)
    return Parameter(
        "f_offset", "N", -1e3, 1e3, 0.0, "constant force offset (preload, load-cell offset)"
    )


def _published_law_values(law: str) -> Callable[[np.ndarray], np.ndarray]:
    pub = published_utfsm_parameters()
    form = BoucWenDamper.DEFAULT_FORMS["beta" if law == "gamma" else law]
    key = "beta" if law == "gamma" else law
    coeffs = [pub[f"{key}_{k}"] for k in range(CURRENT_LAWS[form])]

    def values(i: np.ndarray) -> np.ndarray:
        return np.array(ca.DM(current_law(form, coeffs, ca.DM(i)))).ravel()

    return values


class BoucWenDamper(ControlElement):
    """Modified Bouc–Wen MR damper (Spencer et al. 1997), docs/science.md §5, SI units.

    States ``y`` (m, internal displacement), ``z`` (m, hysteresis variable) and, with a
    coil lag, ``i_eff`` (A). With stroke ``x`` and stroke velocity ``v = ẋ``:

    * ``ẏ = (α z + k0 (x − y) + c0 v)/(c0 + c1)``
    * ``ż = −γ |v − ẏ| z |z|^(n−1) − β (v − ẏ) |z|^n + A (v − ẏ)``
    * ``F = c1 ẏ + k1 (x − x0)`` (element force, tension positive), with
      ``force_offset`` ``F = c1 ẏ + k1 (x − x0) + f_offset``

    with α, β, γ, c0, c1 functions of the effective current (see :data:`CURRENT_LAWS`;
    defaults are the published fit's forms: α quadratic, β exponential, c0 and c1
    linear; γ = β unless ``separate_gamma``). With ``coil_lag`` the force sees
    ``i_eff``, ``di_eff/dt = (i − i_eff)/tau_coil``.

    Parameters
    ----------
    values
        Parameter values by name (SI); the rest take their nominals. The nominals are
        the published UTFSM fit converted to SI (:func:`published_utfsm_parameters`);
        for a non-default form, the least-squares approximation of the published law
        on [0, current_max].
    current_max
        Upper current limit (A); the lower limit is 0 A. Default 1 A (UTFSM damper).
    forms
        Law form per quantity, keys among ``alpha``, ``beta``, ``gamma``, ``c0``, ``c1``.
    separate_gamma
        Fit γ(i) separately (same form as β unless given); default γ = β as published.
        Then β may be negative within |β| ≤ γ (:meth:`admissible`): loading saturates
        (γ + β > 0) and unloading may be faster than loading.
    coil_lag
        Add the first-order coil lag state ``i_eff`` and the parameter ``tau_coil`` (s).
    force_offset
        Add a constant force ``f_offset`` (N, bounds ±1000 N, nominal 0) to the force
        law only, not to the dynamics (an accumulator preload or a load-cell offset).
        k1·x0 is a constant force too, so the two are one direction of the fit: with
        the offset the element holds ``x0`` fixed at 0 (:meth:`default_fixed`) and
        refuses a fit that frees both (:meth:`unidentifiable`). Default off: the model
        is the published one.
    input
        The command: ``"current"`` (A, the default) or ``"voltage"`` (V): Spencer et
        al.'s (1997) voltage-driven form, whose laws are written in the command filtered
        by his first-order filter u̇ = −(u − v)/``tau_coil`` (η = 1/``tau_coil``), so a
        voltage implies the filter state and ``tau_coil``; the laws' units are then per
        V, and ``current_max`` is the command's upper limit in V.

    Notes
    -----
    Parameter names: ``k0``, ``k1`` (N/m), ``x0`` (m), ``A`` (-), ``n`` (-), then
    ``<law>_<k>`` for each law's coefficients (e.g. ``alpha_2`` in N/(m A²), ``beta_1``
    in 1/A for the exponential rate), ``tau_coil`` (s) with a coil lag and ``f_offset``
    (N, after ``x0``) with a force offset.
    A is not identifiable together with α, β and γ: z → λ z maps (A, α, β, γ) to
    (A/λ, α λ, β λⁿ⁻¹, γ λⁿ⁻¹) with the same force, so fits keep A fixed.

    The inverse (:meth:`inverse`) is an SX expression built from the symbolic force law
    in i (derivatives by ``ca.jacobian``): the law's interior extremum is located by
    Newton on dF/di = 0 (α(i) quadratic lets the force peak inside the current range),
    a bracket with a sign change of the force error is taken on one side of it, [0, i*]
    or [i*, i_max], where the law is monotone, and a safeguarded Newton iteration
    (bisection whenever Newton leaves the bracket), 16 steps, solves F(i) = F_desired in
    it. A force within reach is met to round-off (forward(inverse(F)) = F); without a
    sign change the current of the nearest reachable force among the limits and the
    extremum is returned (a force beyond reach gives a limit or the peak). The result
    is differentiable (the converged Newton step carries the implicit-function
    derivative) and, unlike a ``ca.rootfinder``, can be evaluated inside SX functions.
    With a coil lag the inverse is the static one (i_eff = i): the lag acts in the
    forward model. The force offset is part of the force law, so the inverse subtracts
    it.
    """

    name = "bouc_wen_modified"
    kind = "damper"
    DEFAULT_FORMS: dict[str, str] = {
        "alpha": "quadratic",
        "beta": "exponential",
        "c0": "linear",
        "c1": "linear",
    }

    def __init__(
        self,
        values: dict[str, float] | None = None,
        *,
        current_max: float = 1.0,
        forms: dict[str, str] | None = None,
        separate_gamma: bool = False,
        coil_lag: bool = False,
        force_offset: bool = False,
        input: str = "current",  # noqa: A002 - the study key's name
    ) -> None:
        self.current_max = _check_current_max(current_max)
        self.separate_gamma = bool(separate_gamma)
        self.input = _check_input(input)
        self.coil_lag = bool(coil_lag) or self.input == "voltage"
        if not isinstance(force_offset, bool):
            raise InputError(
                f"model_options.force_offset must be true or false, not {force_offset!r}"
            )
        self.force_offset = force_offset
        chosen = dict(self.DEFAULT_FORMS)
        allowed = {"alpha", "beta", "gamma", "c0", "c1"}
        for key, form in (forms or {}).items():
            if key not in allowed:
                raise InputError(
                    f"model_options.forms: unknown quantity {key!r}; expected some of "
                    f"{sorted(allowed)}"
                )
            if form not in CURRENT_LAWS:
                raise InputError(
                    f"model_options.forms.{key}: unknown form {form!r}; expected one of "
                    f"{sorted(CURRENT_LAWS)}"
                )
            chosen[key] = form
        if "gamma" in (forms or {}) and not self.separate_gamma:
            raise InputError(
                "model_options.forms.gamma is given but separate_gamma is false (γ = β)"
            )
        if self.separate_gamma:
            chosen.setdefault("gamma", chosen["beta"])
        self.forms: dict[str, str] = chosen
        self.laws: tuple[str, ...] = (
            ("alpha", "beta", "gamma", "c0", "c1")
            if self.separate_gamma
            else ("alpha", "beta", "c0", "c1")
        )
        self._parameters = self._build_parameters()
        self._index = {q.name: k for k, q in enumerate(self._parameters)}
        super().__init__(values)
        self._inverse_fn = self._build_inverse()

    # -- declarations -----------------------------------------------------------------
    def _build_parameters(self) -> tuple[Parameter, ...]:
        pub = published_utfsm_parameters()
        params = [
            Parameter("k0", "N/m", 0.0, 1e5, pub["k0"], "accumulator stiffness k0"),
            Parameter("k1", "N/m", 0.0, 1e5, pub["k1"], "stiffness k1 of the force offset"),
            Parameter("x0", "m", -0.05, 0.05, pub["x0"], "initial displacement of k1"),
            *([_offset_parameter()] if self.force_offset else []),
            Parameter("A", "-", 1.0, 1e4, pub["A"], "Bouc-Wen linear gain A"),
            Parameter("n", "-", 1.0, 4.0, pub["n"], "Bouc-Wen exponent n"),
        ]
        for law in self.laws:
            form = self.forms[law]
            key = "beta" if law == "gamma" else law
            if form == self.DEFAULT_FORMS[key]:
                nominal = [pub[f"{key}_{k}"] for k in range(CURRENT_LAWS[form])]
            else:
                nominal = _approximate_law(form, _published_law_values(law), self.current_max)
            # with a separate γ, β may be negative within |β| ≤ γ (see admissible)
            signed = law == "beta" and self.separate_gamma
            params += _law_parameters(
                law, form, self.current_max, nominal, signed, INPUT_UNITS[self.input]
            )
        if self.coil_lag:
            params.append(_coil_lag_parameter())
        return tuple(params)

    @property
    def states(self) -> tuple[str, ...]:
        return ("y", "z", "i_eff") if self.coil_lag else ("y", "z")

    @property
    def inputs(self) -> tuple[InputChannel, ...]:
        return (InputChannel(self.input, INPUT_UNITS[self.input], 0.0, self.current_max),)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        return self._parameters

    def options(self) -> dict[str, Any]:
        """Constructor options (current_max, forms, separate_gamma, coil_lag and, when on,
        force_offset) as plain data."""
        out: dict[str, Any] = {
            "current_max": self.current_max,
            "forms": {law: self.forms[law] for law in self.laws},
            "separate_gamma": self.separate_gamma,
            "coil_lag": self.coil_lag,
        }
        if self.force_offset:  # only when on: results without it stay as they were
            out["force_offset"] = True
        if self.input != "current":
            out["input"] = self.input
        return out

    def default_fixed(self) -> dict[str, float | None]:
        """``x0 = 0`` with a force offset (k1·x0 and ``f_offset`` are one constant force,
        a flat direction of the fit), else none.

        Returns
        -------
        dict
            Parameter name → value (SI).
        """
        return {"x0": 0.0} if self.force_offset else {}

    def unidentifiable(self, free: set[str]) -> str | None:
        """Refuses ``x0`` and ``f_offset`` free together (see :meth:`default_fixed`).

        Parameters
        ----------
        free
            Names of the parameters a fit would leave free.
        """
        if {"x0", "f_offset"} <= free:
            return (
                "x0 and f_offset are both free: k1·x0 and the force offset are one constant "
                "force, so the fit cannot tell them apart; fix one (x0 is fixed at 0 by "
                "default with force_offset = true: do not free it, or fix f_offset)"
            )
        return None

    # -- laws ---------------------------------------------------------------------------
    def _p(self, p: Any, name: str) -> Any:
        return p[self._index[name]]

    def law(self, quantity: str, p: Any, current: Any) -> Any:
        """Value of a current-dependent quantity at a current.

        Parameters
        ----------
        quantity
            ``alpha`` (N/m), ``beta``, ``gamma`` (m⁻ⁿ), ``c0`` or ``c1`` (N s/m).
        p
            Parameter vector.
        current
            Coil current (A).
        """
        if quantity == "gamma" and not self.separate_gamma:
            quantity = "beta"
        form = self.forms[quantity]
        coeffs = [self._p(p, f"{quantity}_{k}") for k in range(CURRENT_LAWS[form])]
        return current_law(form, coeffs, current)

    def admissible(self, p: Any, current: Any) -> Any:
        """Quantities that must not be negative at a current: α, β, c0, c1 (γ = β), or
        α, γ + β, γ − β, c0, c1 with a separate γ (|β| ≤ γ: the hysteresis saturates on
        loading and the loop stays bounded).

        Parameters
        ----------
        p
            Parameter vector.
        current
            Coil current (A).
        """
        if not self.separate_gamma:
            return ca.vertcat(*[self.law(q, p, current) for q in self.laws])
        beta, gamma = self.law("beta", p, current), self.law("gamma", p, current)
        return ca.vertcat(
            self.law("alpha", p, current),
            gamma + beta,
            gamma - beta,
            self.law("c0", p, current),
            self.law("c1", p, current),
        )

    def admissible_scale(self, p: Any, current: Any) -> Any:
        """Typical magnitudes of :meth:`admissible` (same order), for scaling.

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        current
            Coil current (A).
        """
        if not self.separate_gamma:
            return ca.fabs(self.admissible(p, current))
        bg = ca.fabs(self.law("beta", p, current)) + ca.fabs(self.law("gamma", p, current))
        return ca.vertcat(
            ca.fabs(self.law("alpha", p, current)),
            bg,
            bg,
            ca.fabs(self.law("c0", p, current)),
            ca.fabs(self.law("c1", p, current)),
        )

    def stiffness_constraints(
        self, p: Any, current: Any, kappa_bound: float
    ) -> tuple[Any, list[float]]:
        """Constraints ``g ≤ upper`` that keep both hysteresis branches below ``κ_b``.

        Loading (v z > 0) relaxes at ``|v| n (γ+β) |z|^(n−1)``, unloading at
        ``|v| n (γ−β) |z|^(n−1)``, with ``|z| ≤ z_s = (A/(γ+β))^(1/n)``. Written without
        fractional powers (smooth where γ ± β vanish):
        ``nⁿ (γ+β) A^(n−1) ≤ κ_bⁿ`` and ``nⁿ (γ−β)ⁿ A^(n−1) ≤ κ_bⁿ (γ+β)^(n−1)`` (the
        second only with a separate γ; with γ = β unloading is not stiff), scaled by the
        nominal γ + β at the current.

        Parameters
        ----------
        p
            Parameter vector.
        current
            Coil current (A).
        kappa_bound
            κ_b (1/m).

        Returns
        -------
        (g, upper)
        """
        n = self._p(p, "n")
        big_a = self._p(p, "A")
        beta, gamma = self.law("beta", p, current), self.law("gamma", p, current)
        loading = n**n * (gamma + beta) * big_a ** (n - 1) / kappa_bound**n
        if not self.separate_gamma:
            return loading, [1.0]
        nominal = self.parameter_vector()
        ref = float(ca.DM(self.law("beta", nominal, current) + self.law("gamma", nominal, current)))
        unloading = (
            n**n * (gamma - beta) ** n * big_a ** (n - 1) / kappa_bound**n
            - (gamma + beta) ** (n - 1)
        ) / ref ** (n - 1)
        return ca.vertcat(loading, unloading), [1.0, 0.0]

    def hysteresis_rate(self, p: Any, current: Any) -> Any:
        """Stiffness of the saturated hysteresis per unit driving velocity κ (1/m),
        loading branch (see :meth:`stiffness_constraints` for both branches).

        On the loading branch ``z`` relaxes to ``z_s = (A/(β+γ))^(1/n)`` with the rate
        ``|v_rel| · κ``, ``κ = n (β+γ)^(1/n) A^((n−1)/n)`` (∂ż/∂z at z_s). An explicit
        integrator needs ``κ |v_rel| h`` below its stability limit (about 2.8 for RK4).

        Parameters
        ----------
        p
            Parameter vector.
        current
            Coil current (A).
        """
        n = self._p(p, "n")
        a = self._p(p, "A")
        bg = self.law("beta", p, current) + self.law("gamma", p, current)
        return n * bg ** (1 / n) * a ** ((n - 1) / n)

    # -- the one force law ----------------------------------------------------------------
    def constant_input_form(self, fixed: dict[str, float] | None = None) -> ConstantInputForm:
        """The force law at a constant current, split for simulation (see class doc).

        ``rho_dyn = (a, b, kappa0, beta[, gamma], A, n)`` with ``a = α/(c0+c1)`` (1/s),
        ``b = c0/(c0+c1)`` (-), ``kappa0 = k0/(c0+c1)`` (1/s), so that
        ``ẏ = a z + kappa0 (x − y) + b v``; ``rho_out = (c1, k1, x0)``; the feature is ẏ
        and ``F = c1 ẏ + k1 (x − x0)``; with a force offset ``rho_out`` ends in
        ``f_offset`` (N), added to F.

        Parameters
        ----------
        fixed
            Parameters known to stay at these values (SI). With ``k0 = 0`` the state y
            no longer acts on the force and is dropped (states ``(z,)``, no ``kappa0``).
        """
        sep = self.separate_gamma
        drop_y = fixed is not None and fixed.get("k0") == 0.0

        def rho_dyn(p: Any, i: Any) -> Any:
            c0 = self.law("c0", p, i)
            c1 = self.law("c1", p, i)
            total = c0 + c1
            parts = [self.law("alpha", p, i) / total, c0 / total]
            if not drop_y:
                parts.append(self._p(p, "k0") / total)
            parts.append(self.law("beta", p, i))
            if sep:
                parts.append(self.law("gamma", p, i))
            parts += [self._p(p, "A"), self._p(p, "n")]
            return ca.vertcat(*parts)

        def unpack(rho: Any) -> tuple[Any, ...]:
            a, b = rho[0], rho[1]
            k = 2 if drop_y else 3
            kappa0 = 0.0 if drop_y else rho[2]
            beta = rho[k]
            gamma = rho[k + 1] if sep else beta
            big_a, n = rho[-2], rho[-1]
            return a, b, kappa0, beta, gamma, big_a, n

        def ydot(s: Any, x: Any, v: Any, rho: Any) -> Any:
            a, b, kappa0, *_ = unpack(rho)
            if drop_y:
                return a * s[0] + b * v
            return a * s[1] + kappa0 * (x - s[0]) + b * v

        def rates(s: Any, x: Any, v: Any, rho: Any) -> Any:
            _, _, _, beta, gamma, big_a, n = unpack(rho)
            yd = ydot(s, x, v, rho)
            zd = bouc_wen_rate(s[-1], v - yd, big_a, beta, gamma, n)
            return zd if drop_y else ca.vertcat(yd, zd)

        offset = ("f_offset",) if self.force_offset else ()

        def rho_out(p: Any, i: Any) -> Any:
            parts = [self.law("c1", p, i), self._p(p, "k1"), self._p(p, "x0")]
            return ca.vertcat(*parts, *[self._p(p, name) for name in offset])

        def output(phi: Any, x: Any, v: Any, ro: Any) -> Any:
            force = ro[0] * phi + ro[1] * (x - ro[2])
            return force + ro[3] if offset else force  # the offset: force only, not dynamics

        def initial_state(x0: Any, v0: Any, rho: Any) -> Any:
            # docs/science.md §5: y(0) = x(0), z(0) = 0 (what gives the published 0.117)
            return 0 * x0 if drop_y else ca.vertcat(x0, 0 * x0)

        dyn = ("a", "b") + (() if drop_y else ("kappa0",)) + ("beta",)
        dyn += (("gamma",) if sep else ()) + ("A", "n")
        return ConstantInputForm(
            states=("z",) if drop_y else ("y", "z"),
            dyn_names=dyn,
            out_names=("c1", "k1", "x0", *offset),
            rho_dyn=rho_dyn,
            rho_out=rho_out,
            rates=rates,
            feature=ydot,
            output=output,
            initial_state=initial_state,
        )

    def _current(self, s: Any, u: Any) -> Any:
        return s[2] if self.coil_lag else u[0]

    @staticmethod
    def _mechanical(s: Any) -> Any:
        """The states y, z of the force law (without the coil lag's i_eff, last)."""
        return s[0:2]

    def force_at(self, current: Any, s: Any, x: Any, v: Any, p: Any) -> Any:
        """Element force (N) with the law evaluated at a given (effective) current (A).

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
        rho = form.rho_dyn(p, current)
        phi = form.feature(s, x, v, rho)
        return form.output(phi, x, v, form.rho_out(p, current))

    # -- ControlElement -------------------------------------------------------------------
    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """``y = x0``, ``z = 0`` (docs/science.md §5) and, with a lag, ``i_eff = u0``.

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
        u = ca.DM(u0) if not isinstance(u0, ca.SX | ca.MX) else u0
        parts = [x0, 0 * x0]
        if self.coil_lag:
            parts.append(u[0])
        return ca.vertcat(*parts)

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
        form = self.constant_input_form()
        i = self._current(s, u)
        # the hysteresis sees (y, z) only: with a coil lag, i_eff is the last state
        core = form.rates(self._mechanical(s), x, v, form.rho_dyn(p, i))
        if self.coil_lag:
            core = ca.vertcat(core, (u[0] - s[2]) / self._p(p, "tau_coil"))
        return core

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
        return self.force_at(self._current(s, u), self._mechanical(s), x, v, p)

    def _build_inverse(self) -> ca.Function:
        ns, npar = len(self.states), len(self.parameters)
        f = ca.SX.sym("F")
        s = ca.SX.sym("s", ns)
        x = ca.SX.sym("x")
        v = ca.SX.sym("v")
        p = ca.SX.sym("p", npar)
        i = ca.SX.sym("i")
        g = self.force_at(i, s, x, v, p) - f  # force error at current i
        dg = ca.jacobian(g, i)
        g_fn = ca.Function("g", [i, f, s, x, v, p], [g, dg, ca.jacobian(dg, i)])
        args = (f, s, x, v, p)
        lo, hi = 0.0, self.current_max
        g_lo, _, _ = g_fn(lo, *args)
        g_hi, _, _ = g_fn(hi, *args)
        # interior extremum of the law (α(i) quadratic: F(i) may peak inside the range):
        # Newton on dF/di = 0 from the middle, kept inside the range
        ext = (lo + hi) / 2
        for _ in range(_INVERSE_ITERATIONS):
            _, d1, d2 = g_fn(ext, *args)
            move = ca.if_else(ca.fabs(d2) > 1e-12, d1 / d2, 0.0)
            ext = ca.fmin(ca.fmax(ext - move, lo), hi)
        g_ext, _, _ = g_fn(ext, *args)
        # a bracket with a sign change of the error on one side of the extremum, where
        # the law is monotone (for a unimodal law one side has it if the limits differ)
        left = g_lo * g_ext <= 0
        right = g_ext * g_hi <= 0
        a = ca.if_else(left, lo, ext)
        b = ca.if_else(left, ext, hi)
        g_a = ca.if_else(left, g_lo, g_ext)
        bracketed = left + right > 0
        # safeguarded Newton inside the bracket (bisection when Newton leaves it)
        cur = (a + b) / 2
        for _ in range(_INVERSE_ITERATIONS):
            gi, dgi, _ = g_fn(cur, *args)
            same = gi * g_a > 0
            a, g_a = ca.if_else(same, cur, a), ca.if_else(same, gi, g_a)
            b = ca.if_else(same, b, cur)
            newton = cur - ca.if_else(ca.fabs(dgi) > 1e-12, gi / dgi, 0.0)
            inside = (newton - ca.fmin(a, b)) * (ca.fmax(a, b) - newton) >= 0
            cur = ca.if_else(inside, newton, (a + b) / 2)
        # no sign change: the limit (or extremum) with the smallest force error
        best = ca.if_else(ca.fabs(g_lo) <= ca.fabs(g_hi), lo, hi)
        g_best = ca.fmin(ca.fabs(g_lo), ca.fabs(g_hi))
        best = ca.if_else(ca.fabs(g_ext) < g_best, ext, best)
        result = ca.if_else(bracketed, cur, best)
        return ca.Function("bouc_wen_inverse", [f, s, x, v, p], [result])

    def rescale_start(self, values: np.ndarray, given: set[str]) -> None:
        """Start β, γ for an exponent n other than the nominal one (keeps β |z_s|ⁿ at the
        nominal plateau z_s of 0 A; :func:`~workbench.actuators.mr_damper.convex.rescale_shape`).

        Parameters
        ----------
        values
            Full start vector (SI), changed in place.
        given
            Names whose start the study gives (left as given).
        """
        rescale_shape(self, values, given)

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
        """Convex start by bounded least squares with the hysteresis trajectory of ``p``
        (:func:`~workbench.actuators.mr_damper.convex.convex_start_bouc_wen`).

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
        names = list(self.parameter_names)
        return convex_start_bouc_wen(
            self, p, free, records, masks, substeps, list(weights), lower, upper, names
        )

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
