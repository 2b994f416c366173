"""Magneto-rheological (MR) damper models (docs/science.md §5, paper §4 and Fig. 6).

Two control elements of kind ``"damper"`` behind :class:`~workbench.actuators.base.ControlElement`:

* :class:`BoucWenDamper` (``"bouc_wen_modified"``): the modified Bouc–Wen model of
  Spencer, Dyke, Sain and Carlson (1997), "Phenomenological model for magnetorheological
  dampers", J. Eng. Mech. 123(3), exactly as written in docs/science.md §5, with
  current-dependent α, β (= γ by default), c0, c1 and an optional first-order coil lag.
  Its nominal values are the UTFSM fit published with the measured records, converted
  to SI (see :func:`published_utfsm_parameters`).
* :class:`AlgebraicDamper` (``"mr_tanh"``): a smooth algebraic model
  ``F = c(i) v + k x + f0 + α(i) tanh(β v + δ x)``, affine in the current, whose inverse
  is closed form.

Both elements also expose a :class:`ConstantInputForm`: the same force law split into
the part that carries internal dynamics and the part that maps them to force, at a
constant coil current. Record-based identification
(:mod:`workbench.identify.records`) simulates that form; the element's own
:meth:`dynamics` and :meth:`force` are built from the very same functions, so there is
one model.

The module also holds the hysteresis integrator shared by the dampers, the fit and the
tests (the Noël–Schoukens benchmark): :func:`bouc_wen_rate`, the generic Bouc–Wen rate,
and :func:`rk4_step`, fixed-step RK4 sub-steps within one sample with the exogenous
signals interpolated linearly; and :func:`frequency_response`, the small-signal gain from
input to force at a stated working point (paper Fig. 6).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from workbench.actuators.base import ControlElement, InputChannel, Parameter, Sym
from workbench.errors import InputError

__all__ = [
    "CURRENT_LAWS",
    "PUBLISHED_UTFSM_MM",
    "AlgebraicDamper",
    "BoucWenDamper",
    "ConstantInputForm",
    "FrequencyResponse",
    "bouc_wen_rate",
    "current_law",
    "frequency_response",
    "published_utfsm_parameters",
    "rk4_step",
]

#: Forms of a current-dependent quantity q(i) and their coefficient counts:
#: ``constant`` q0; ``linear`` q0 + q1 i; ``quadratic`` q0 + q1 i + q2 i²;
#: ``exponential`` q0 exp(q1 i).
CURRENT_LAWS: dict[str, int] = {"constant": 1, "linear": 2, "quadratic": 3, "exponential": 2}

#: The UTFSM fit of the modified Bouc–Wen model as published with the records, in the
#: source's units N, mm, s (docs/science.md §5): A = 300, n = 2, γ = β, i in A.
PUBLISHED_UTFSM_MM: dict[str, Any] = {
    "A": 300.0,
    "n": 2.0,
    "k0": 1.501e-4,  # N/mm
    "k1": 1.2388,  # N/mm
    "x0": 2.309e-3,  # mm
    "alpha": ("quadratic", (15.221, 41.508, -38.152)),  # N/mm; i² coefficient last
    "beta": ("exponential", (1.894, -3.656)),  # mm^-2 and 1/A
    "c0": ("linear", (0.9249, 7.626)),  # N s/mm
    "c1": ("linear", (9.867, 78.337)),  # N s/mm
}

_LAW_UNITS = {"alpha": "N/m", "beta": "m^-n", "gamma": "m^-n", "c0": "N s/m", "c1": "N s/m"}
_LAW_TEXT = {
    "alpha": "Bouc-Wen force scale α(i)",
    "beta": "Bouc-Wen shape β(i)",
    "gamma": "Bouc-Wen shape γ(i)",
    "c0": "viscous damping c0(i) (high velocity)",
    "c1": "viscous damping c1(i) (low velocity, roll-off)",
}
# Iterations of the inverse's extremum search and of its safeguarded Newton solve.
_INVERSE_ITERATIONS = 16
# Generous magnitude limits per quantity (SI), used for coefficient bounds.
_LAW_LIMITS = {"alpha": 1e6, "beta": 1e9, "gamma": 1e9, "c0": 1e6, "c1": 1e6}


def published_utfsm_parameters() -> dict[str, float]:
    """The published UTFSM fit (docs/science.md §5) converted to SI, default law forms.

    Conversion from (N, mm, s) with lengths x, y, z in m (z carries the unit of a
    displacement, A is dimensionless):

    * k0, k1 and α in N/mm → N/m: × 1e3 (all coefficients of α(i));
    * c0, c1 in N s/mm → N s/m: × 1e3;
    * x0 in mm → m: × 1e-3;
    * β, γ in mm⁻ⁿ → m⁻ⁿ: × 1e3ⁿ = × 1e6 for n = 2 (β |z|ⁿ must keep its value when
      z is expressed in m); the exponent rate −3.656 1/A is unit-free in length;
    * A and n unchanged.

    Returns
    -------
    dict
        Parameter name → SI value, names as in :class:`BoucWenDamper` with default forms:
        ``k0`` (N/m), ``k1`` (N/m), ``x0`` (m), ``A`` (-), ``n`` (-), ``alpha_0..2``
        (N/m, N/(m A), N/(m A²)), ``beta_0`` (m⁻²), ``beta_1`` (1/A), ``c0_0``, ``c1_0``
        (N s/m), ``c0_1``, ``c1_1`` (N s/(m A)).
    """
    pub = PUBLISHED_UTFSM_MM
    n = pub["n"]
    out = {
        "k0": pub["k0"] * 1e3,
        "k1": pub["k1"] * 1e3,
        "x0": pub["x0"] * 1e-3,
        "A": pub["A"],
        "n": n,
    }
    for k, c in enumerate(pub["alpha"][1]):
        out[f"alpha_{k}"] = c * 1e3
    beta0, beta1 = pub["beta"][1]
    out["beta_0"] = beta0 * 1e3**n
    out["beta_1"] = beta1
    for law in ("c0", "c1"):
        for k, c in enumerate(pub[law][1]):
            out[f"{law}_{k}"] = c * 1e3
    return out


def current_law(form: str, coefficients: Sequence[Any], current: Any) -> Any:
    """Value of a current-dependent quantity q(i).

    Parameters
    ----------
    form
        One of :data:`CURRENT_LAWS`.
    coefficients
        The law's coefficients (q0, q1, ...), in the quantity's SI unit per A^k
        (exponential: q0 in the quantity's unit, q1 in 1/A).
    current
        Coil current i (A), number or CasADi expression.

    Returns
    -------
    q(i), same type family as the inputs.
    """
    c = list(coefficients)
    if form == "constant":
        return c[0] + 0 * current
    if form == "linear":
        return c[0] + c[1] * current
    if form == "quadratic":
        return c[0] + c[1] * current + c[2] * current**2
    if form == "exponential":
        return c[0] * ca.exp(c[1] * current)
    raise InputError(f"unknown current law {form!r}; expected one of {sorted(CURRENT_LAWS)}")


def _as_constant(value: Any) -> float | None:
    """The float value of a number or a constant CasADi scalar, else None."""
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, ca.SX | ca.DM) and value.is_scalar() and value.is_constant():
        return float(value)
    return None


def bouc_wen_rate(z: Any, v_rel: Any, A: Any, beta: Any, gamma: Any, n: Any) -> Any:
    """Rate of the Bouc–Wen hysteresis variable (Spencer et al. 1997, docs/science.md §5).

    ``ż = −γ |v| z |z|^(n−1) − β v |z|^n + A v`` with ``v`` the relative velocity that
    drives the hysteresis (for the MR damper ``ẋ − ẏ``). The Noël–Schoukens benchmark
    form ``ż = α ẏ − β_NS (γ_NS |ẏ| |z|^(ν−1) z + δ_NS ẏ |z|^ν)`` is the same law with
    ``A = α``, ``γ = β_NS γ_NS``, ``β = β_NS δ_NS``, ``n = ν``.

    Parameters
    ----------
    z
        Hysteresis variable (unit of a displacement, m, when A is dimensionless).
    v_rel
        Driving velocity (m/s).
    A
        Linear gain (-).
    beta, gamma
        Shape parameters (m⁻ⁿ).
    n
        Exponent (-). A constant integer n is expanded into products (fast, smooth);
        a symbolic n uses ``max(|z|, 1e-30)^(n−1)`` so the derivative in n stays finite
        at z = 0.

    Returns
    -------
    ż (m/s), same type as the inputs.
    """
    az = ca.fabs(z)
    n_const = _as_constant(n)
    if n_const is not None and n_const.is_integer() and n_const >= 1:
        power = 1.0
        for _ in range(int(n_const) - 1):
            power = power * az
    else:
        power = ca.fmax(az, 1e-30) ** (n - 1)
    return -gamma * ca.fabs(v_rel) * z * power - beta * v_rel * az * power + A * v_rel


def rk4_step(
    rhs: Callable[[Any, Any, Any], Any],
    n_states: int,
    n_signals: int,
    n_params: int,
    substeps: int,
    name: str = "rk4_step",
) -> ca.Function:
    """One sample of classical RK4 in ``substeps`` equal sub-steps, as an SX Function.

    The exogenous signals ``w`` (stroke, velocity, force, ...) are known at the sample
    instants and interpolated linearly in time within the sample; the parameters are
    constant over the sample.

    Parameters
    ----------
    rhs
        ``rhs(s, w, rho) -> ds/dt`` built from CasADi SX operations.
    n_states, n_signals, n_params
        Sizes of ``s``, ``w`` and ``rho``.
    substeps
        Number of RK4 sub-steps per sample (≥ 1).
    name
        Name of the returned Function.

    Returns
    -------
    casadi.Function
        ``step(s, w0, w1, h, rho) -> s_next`` with ``w0``, ``w1`` the signals at the
        start and end of the sample and ``h`` the sample interval (s).
    """
    if substeps < 1:
        raise InputError(f"rk4_step: substeps must be >= 1, got {substeps}")
    s = ca.SX.sym("s", n_states)
    w0 = ca.SX.sym("w0", n_signals)
    w1 = ca.SX.sym("w1", n_signals)
    h = ca.SX.sym("h")
    rho = ca.SX.sym("rho", n_params)
    dh = h / substeps
    state = s
    for k in range(substeps):
        wa = w0 + (w1 - w0) * (k / substeps)
        wb = w0 + (w1 - w0) * ((k + 0.5) / substeps)
        wc = w0 + (w1 - w0) * ((k + 1.0) / substeps)
        k1 = rhs(state, wa, rho)
        k2 = rhs(state + dh / 2 * k1, wb, rho)
        k3 = rhs(state + dh / 2 * k2, wb, rho)
        k4 = rhs(state + dh * k3, wc, rho)
        state = state + dh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function(name, [s, w0, w1, h, rho], [state], ["s", "w0", "w1", "h", "rho"], ["s1"])


@dataclass(frozen=True)
class ConstantInputForm:
    """An element's force law at a constant input, split for simulation and fitting.

    The internal states ``s`` obey ``ds/dt = rates(s, x, v, rho_dyn)``; the force is
    ``output(phi, x, v, rho_out)`` with the feature ``phi = feature(s, x, v, rho_dyn)``.
    ``rho_dyn(p, i)`` and ``rho_out(p, i)`` resolve the parameter vector ``p`` at the
    constant current ``i``. Splitting the parameters this way lets a fit differentiate
    the simulation only with respect to the few quantities that enter the dynamics.

    Attributes
    ----------
    states
        Names of the states (empty for an algebraic law).
    dyn_names, out_names
        Names of the entries of ``rho_dyn`` and ``rho_out``.
    rho_dyn, rho_out
        ``(p, i) -> vector``.
    rates
        ``(s, x, v, rho_dyn) -> ds/dt``.
    feature
        ``(s, x, v, rho_dyn) -> phi`` (scalar).
    output
        ``(phi, x, v, rho_out) -> F`` (N, element convention).
    initial_state
        ``(x0, v0, rho_dyn) -> s(0)``.
    """

    states: tuple[str, ...]
    dyn_names: tuple[str, ...]
    out_names: tuple[str, ...]
    rho_dyn: Callable[[Any, Any], Any]
    rho_out: Callable[[Any, Any], Any]
    rates: Callable[[Any, Any, Any, Any], Any]
    feature: Callable[[Any, Any, Any, Any], Any]
    output: Callable[[Any, Any, Any, Any], Any]
    initial_state: Callable[[Any, Any, Any], Any]


def _law_parameters(
    law: str, form: str, current_max: float, nominal: Sequence[float], signed: bool = False
) -> list[Parameter]:
    """Parameters of one current law, with bounds scaled to the current range; ``signed``
    lets the law (its value at 0 A) be negative."""
    unit = _LAW_UNITS[law]
    limit = _LAW_LIMITS[law]
    out = []
    for k, nom in enumerate(nominal):
        if form == "exponential" and k == 1:
            rate_limit = 20.0 / current_max
            out.append(
                Parameter(
                    f"{law}_1",
                    "1/A",
                    -rate_limit,
                    rate_limit,
                    float(nom),
                    f"{_LAW_TEXT[law]}: exponential rate",
                )
            )
            continue
        if k == 0:
            lo, hi = (-limit if signed else 0.0), limit
        else:
            lo, hi = -limit / current_max**k, limit / current_max**k
        u = unit if k == 0 else f"{unit}/A" if k == 1 else f"{unit}/A^{k}"
        desc = (
            f"{_LAW_TEXT[law]}: coefficient of i^{k}"
            if form != "exponential"
            else (f"{_LAW_TEXT[law]}: value at 0 A")
        )
        out.append(Parameter(f"{law}_{k}", u, lo, hi, float(np.clip(nom, lo, hi)), desc))
    return out


def _approximate_law(
    form: str, values: Callable[[np.ndarray], np.ndarray], current_max: float
) -> list[float]:
    """Coefficients of ``form`` fitted by least squares to a law on [0, current_max].

    Used for nominal values when a form other than the published one is chosen.
    """
    i = np.linspace(0.0, current_max, 51)
    q = values(i)
    if form == "constant":
        return [float(np.mean(q))]
    if form == "linear":
        return [float(c) for c in np.polynomial.polynomial.polyfit(i, q, 1)]
    if form == "quadratic":
        return [float(c) for c in np.polynomial.polynomial.polyfit(i, q, 2)]
    if form == "exponential":
        c0, c1 = np.polynomial.polynomial.polyfit(i, np.log(np.maximum(q, 1e-300)), 1)
        return [float(np.exp(c0)), float(c1)]
    raise InputError(f"unknown current law {form!r}; expected one of {sorted(CURRENT_LAWS)}")


def _published_law_values(law: str) -> Callable[[np.ndarray], np.ndarray]:
    pub = published_utfsm_parameters()
    form = BoucWenDamper.DEFAULT_FORMS["beta" if law == "gamma" else law]
    key = "beta" if law == "gamma" else law
    coeffs = [pub[f"{key}_{k}"] for k in range(CURRENT_LAWS[form])]

    def values(i: np.ndarray) -> np.ndarray:
        return np.array(ca.DM(current_law(form, coeffs, ca.DM(i)))).ravel()

    return values


def _check_current_max(current_max: float) -> float:
    try:
        value = float(current_max)
    except (TypeError, ValueError) as exc:
        raise InputError(f"current_max must be a number (A), got {current_max!r}") from exc
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"current_max must be a positive number of A, got {current_max!r}")
    return value


def _coil_lag_parameter() -> Parameter:
    # Order of magnitude from Spencer et al. (1997): their current driver/coil filter
    # has η = 190 1/s, τ = 1/η ≈ 5.3 ms. Constant-current records carry no information
    # on it; records with a varying input (MeasuredRecord.u) identify it.
    return Parameter(
        "tau_coil",
        "s",
        1e-4,
        0.5,
        1.0 / 190.0,
        "first-order coil lag time constant (Spencer et al. 1997: 1/190 s)",
    )


class BoucWenDamper(ControlElement):
    """Modified Bouc–Wen MR damper (Spencer et al. 1997), docs/science.md §5, SI units.

    States ``y`` (m, internal displacement), ``z`` (m, hysteresis variable) and, with a
    coil lag, ``i_eff`` (A). With stroke ``x`` and stroke velocity ``v = ẋ``:

    * ``ẏ = (α z + k0 (x − y) + c0 v)/(c0 + c1)``
    * ``ż = −γ |v − ẏ| z |z|^(n−1) − β (v − ẏ) |z|^n + A (v − ẏ)``
    * ``F = c1 ẏ + k1 (x − x0)`` (element force, tension positive)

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

    Notes
    -----
    Parameter names: ``k0``, ``k1`` (N/m), ``x0`` (m), ``A`` (-), ``n`` (-), then
    ``<law>_<k>`` for each law's coefficients (e.g. ``alpha_2`` in N/(m A²), ``beta_1``
    in 1/A for the exponential rate), and ``tau_coil`` (s) with a coil lag.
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
    forward model.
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
    ) -> None:
        self.current_max = _check_current_max(current_max)
        self.separate_gamma = bool(separate_gamma)
        self.coil_lag = bool(coil_lag)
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
            params += _law_parameters(law, form, self.current_max, nominal, signed)
        if self.coil_lag:
            params.append(_coil_lag_parameter())
        return tuple(params)

    @property
    def states(self) -> tuple[str, ...]:
        return ("y", "z", "i_eff") if self.coil_lag else ("y", "z")

    @property
    def inputs(self) -> tuple[InputChannel, ...]:
        return (InputChannel("current", "A", 0.0, self.current_max),)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        return self._parameters

    def options(self) -> dict[str, Any]:
        """Constructor options (current_max, forms, separate_gamma, coil_lag) as plain data."""
        return {
            "current_max": self.current_max,
            "forms": {law: self.forms[law] for law in self.laws},
            "separate_gamma": self.separate_gamma,
            "coil_lag": self.coil_lag,
        }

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
        """Typical magnitudes of :meth:`admissible` (same order), for scaling."""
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
        and ``F = c1 ẏ + k1 (x − x0)``.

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

        def rho_out(p: Any, i: Any) -> Any:
            return ca.vertcat(self.law("c1", p, i), self._p(p, "k1"), self._p(p, "x0"))

        def output(phi: Any, x: Any, v: Any, ro: Any) -> Any:
            return ro[0] * phi + ro[1] * (x - ro[2])

        def initial_state(x0: Any, v0: Any, rho: Any) -> Any:
            # docs/science.md §5: y(0) = x(0), z(0) = 0 (what gives the published 0.117)
            return 0 * x0 if drop_y else ca.vertcat(x0, 0 * x0)

        dyn = ("a", "b") + (() if drop_y else ("kappa0",)) + ("beta",)
        dyn += (("gamma",) if sep else ()) + ("A", "n")
        return ConstantInputForm(
            states=("z",) if drop_y else ("y", "z"),
            dyn_names=dyn,
            out_names=("c1", "k1", "x0"),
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
        """Element force (N) with the law evaluated at a given (effective) current (A)."""
        form = self.constant_input_form()
        rho = form.rho_dyn(p, current)
        phi = form.feature(s, x, v, rho)
        return form.output(phi, x, v, form.rho_out(p, current))

    # -- ControlElement -------------------------------------------------------------------
    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """``y = x0``, ``z = 0`` (docs/science.md §5) and, with a lag, ``i_eff = u0``."""
        u = ca.DM(u0) if not isinstance(u0, ca.SX | ca.MX) else u0
        parts = [x0, 0 * x0]
        if self.coil_lag:
            parts.append(u[0])
        return ca.vertcat(*parts)

    def dynamics(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        form = self.constant_input_form()
        i = self._current(s, u)
        # the hysteresis sees (y, z) only: with a coil lag, i_eff is the last state
        core = form.rates(self._mechanical(s), x, v, form.rho_dyn(p, i))
        if self.coil_lag:
            core = ca.vertcat(core, (u[0] - s[2]) / self._p(p, "tau_coil"))
        return core

    def force(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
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

    def inverse(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        return self._inverse_fn(f_desired, s, x, v, p)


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
    ) -> None:
        self.current_max = _check_current_max(current_max)
        self.coil_lag = bool(coil_lag)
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
        im = self.current_max
        params = [
            Parameter("c_0", "N s/m", 0.0, 1e5, float(c_line[0]), "viscous damping at 0 A"),
            Parameter(
                "c_1", "N s/(m A)", -1e5 / im, 1e5 / im, float(c_line[1]), "viscous damping per A"
            ),
            Parameter("k", "N/m", -1e4, 1e5, pub["k1"], "stiffness"),
            Parameter("f0", "N", -1e3, 1e3, 0.0, "force offset"),
            Parameter("alpha_0", "N", 0.0, 1e4, float(a_line[0]), "yield force at 0 A"),
            Parameter("alpha_1", "N/A", -1e4 / im, 1e4 / im, float(a_line[1]), "yield force per A"),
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
        return (InputChannel("current", "A", 0.0, self.current_max),)

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        return self._parameters

    def options(self) -> dict[str, Any]:
        """Constructor options (current_max, coil_lag) as plain data."""
        return {"current_max": self.current_max, "coil_lag": self.coil_lag}

    def _p(self, p: Any, name: str) -> Any:
        return p[self._index[name]]

    def law(self, quantity: str, p: Any, current: Any) -> Any:
        """``c`` (N s/m) or ``alpha`` (N) at a current (A)."""
        if quantity == "c":
            return self._p(p, "c_0") + self._p(p, "c_1") * current
        if quantity == "alpha":
            return self._p(p, "alpha_0") + self._p(p, "alpha_1") * current
        raise InputError(f"mr_tanh has no law {quantity!r}; expected 'c' or 'alpha'")

    def admissible(self, p: Any, current: Any) -> Any:
        """Quantities that must not be negative at a current (A): c(i), α(i)."""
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
        """Element force (N) at a given (effective) current (A)."""
        form = self.constant_input_form()
        phi = form.feature(s, x, v, form.rho_dyn(p, current))
        return form.output(phi, x, v, form.rho_out(p, current))

    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """Empty, or ``i_eff = u0`` with a coil lag."""
        if not self.coil_lag:
            return ca.DM(0, 1)
        u = ca.DM(u0) if not isinstance(u0, ca.SX | ca.MX) else u0
        return u[0]

    def dynamics(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        if not self.coil_lag:
            return ca.SX(0, 1) if not isinstance(u, ca.MX) else ca.MX(0, 1)
        return (u[0] - s[0]) / self._p(p, "tau_coil")

    def force(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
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

    def inverse(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        return self._inverse_fn(f_desired, s, x, v, p)


# -- frequency response (paper Fig. 6) ---------------------------------------------------
@dataclass(frozen=True)
class FrequencyResponse:
    """Small-signal gain from the command input to the element force.

    Attributes
    ----------
    element
        Model name.
    frequencies_hz
        Frequencies (Hz).
    magnitude
        |δF/δu| (N per input unit, N/A for a damper).
    phase_deg
        Phase of δF/δu (degrees, unwrapped).
    bandwidth_hz
        −3 dB bandwidth (Hz): the lowest frequency at which the magnitude falls to
        1/√2 of its value at the lowest frequency of the grid; None if it does not
        within the grid.
    working_point
        Bias input, stroke velocity (m/s), stroke (m), settling time (s), state.
    """

    element: str
    frequencies_hz: np.ndarray = field(repr=False)
    magnitude: np.ndarray = field(repr=False)
    phase_deg: np.ndarray = field(repr=False)
    bandwidth_hz: float | None
    working_point: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """Plain-data form (lists of floats)."""
        return {
            "element": self.element,
            "bandwidth_hz": self.bandwidth_hz,
            "working_point": self.working_point,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "magnitude": [float(m) for m in self.magnitude],
            "phase_deg": [float(p) for p in self.phase_deg],
        }

    def to_frame(self) -> pd.DataFrame:
        """Table with columns frequency_hz, magnitude, phase_deg."""
        return pd.DataFrame(
            {
                "frequency_hz": self.frequencies_hz,
                "magnitude": self.magnitude,
                "phase_deg": self.phase_deg,
            }
        )


def working_point_state(
    element: ControlElement,
    p: np.ndarray,
    bias: float,
    velocity: float,
    stroke: float,
    settle: float,
    step: float = 1e-4,
) -> np.ndarray:
    """Internal state after sliding at a constant stroke velocity at a constant input.

    The element starts from :meth:`~ControlElement.initial_state` at the stroke
    ``stroke − velocity·settle`` and slides at ``velocity`` (m/s) for ``settle`` (s) with
    the input held at ``bias``, integrated by :func:`rk4_step` (sub-step ``step``, s),
    so the stroke ends at ``stroke`` (m).

    Returns
    -------
    numpy.ndarray
        The state at the end (units of the element's states).
    """
    ns = len(element.states)
    x_start = stroke - velocity * settle
    u0 = np.array([bias], dtype=float)
    s0 = np.array(ca.DM(element.initial_state(x_start, velocity, u0, p))).ravel()
    if ns == 0:
        return s0
    n = max(1, int(math.ceil(settle / step)))
    h = settle / n

    def rhs(s: Any, w: Any, rho: Any) -> Any:
        return element.dynamics(s, rho[0:1], w[0], w[1], rho[1:])

    one = rk4_step(rhs, ns, 2, 1 + len(p), 1, "working_point_step")
    sim = one.mapaccum(n)
    t = np.linspace(0.0, settle, n + 1)
    x = x_start + velocity * t
    w = np.vstack([x, np.full_like(x, velocity)])
    traj = sim(s0, w[:, :-1], w[:, 1:], h, np.concatenate([[bias], p]))
    return np.array(traj[:, -1]).ravel()


def frequency_response(
    element: ControlElement,
    p: np.ndarray | None = None,
    *,
    bias: float | None = None,
    velocity: float = 0.05,
    stroke: float = 0.0,
    settle: float = 0.2,
    frequencies: np.ndarray | None = None,
) -> FrequencyResponse:
    """Gain from a small input modulation to the element force at a working point.

    Working point: the element slides at the constant stroke velocity ``velocity``
    through the stroke ``stroke`` with the input held at ``bias``, after ``settle``
    seconds of such sliding from its initial state (for the Bouc–Wen damper: the
    hysteresis saturated on its loading branch, z at its plateau). The dynamics and the
    force law are linearised there with CasADi Jacobians in the state and the input
    (``A = ∂f/∂s``, ``B = ∂f/∂u``, ``C = ∂F/∂s``, ``D = ∂F/∂u``, with the stroke advancing
    at ``velocity``; the Jacobians do not depend on the drift of x − y), and
    ``G(jω) = C (jω I − A)⁻¹ B + D``.

    Parameters
    ----------
    element
        A single-input control element.
    p
        Parameter vector (SI); default the element's values.
    bias
        Bias input (A for a damper); default the middle of the input range.
    velocity
        Stroke velocity at the working point (m/s), default 0.05 m/s.
    stroke
        Stroke at the working point (m), default 0.
    settle
        Sliding time before the working point (s), default 0.2 s.
    frequencies
        Frequencies (Hz), default 60 points log-spaced from 0.1 Hz to 1 kHz.

    Returns
    -------
    FrequencyResponse
    """
    if len(element.inputs) != 1:
        raise InputError(f"frequency_response: {element.name!r} has more than one input")
    pv = element.parameter_vector() if p is None else np.asarray(p, dtype=float)
    lo, hi = element.input_bounds()
    u0 = float((lo[0] + hi[0]) / 2) if bias is None else float(bias)
    freqs = np.logspace(-1, 3, 60) if frequencies is None else np.asarray(frequencies, dtype=float)
    if freqs.ndim != 1 or freqs.size == 0 or np.any(freqs <= 0):
        raise InputError("frequency_response: frequencies must be positive Hz values")
    s_wp = working_point_state(element, pv, u0, velocity, stroke, settle)
    ns = len(element.states)
    s = ca.SX.sym("s", ns)
    u = ca.SX.sym("u", 1)
    x = ca.SX.sym("x")
    v = ca.SX.sym("v")
    psym = ca.SX.sym("p", len(pv))
    ds = element.dynamics(s, u, x, v, psym)
    f = element.force(s, u, x, v, psym)
    lin = ca.Function(
        "linearise",
        [s, u, x, v, psym],
        [ca.jacobian(ds, s), ca.jacobian(ds, u), ca.jacobian(f, s), ca.jacobian(f, u)],
    )
    a, b, c, d = (np.array(m, dtype=float) for m in lin(s_wp, u0, stroke, velocity, pv))
    g = np.empty(freqs.size, dtype=complex)
    eye = np.eye(ns)
    for k, fk in enumerate(freqs):
        jw = 2j * np.pi * fk
        resp = d.astype(complex)
        if ns:
            resp = resp + c @ np.linalg.solve(jw * eye - a, b)
        g[k] = resp[0, 0]
    mag = np.abs(g)
    phase = np.degrees(np.unwrap(np.angle(g)))
    bandwidth = None
    target = mag[0] / math.sqrt(2.0)
    below = np.nonzero(mag <= target)[0]
    if below.size and below[0] > 0:
        k = below[0]
        # log-log interpolation between the bracketing grid points
        lf = np.interp(
            math.log(target),
            [math.log(mag[k]), math.log(mag[k - 1])],
            [math.log(freqs[k]), math.log(freqs[k - 1])],
        )
        bandwidth = float(math.exp(lf))
    wp = {
        "bias": u0,
        "input_unit": element.inputs[0].unit,
        "velocity_m_s": float(velocity),
        "stroke_m": float(stroke),
        "settle_s": float(settle),
        "state": {name: float(val) for name, val in zip(element.states, s_wp, strict=True)},
        "eigenvalues_1_s": [complex(e).real for e in np.linalg.eigvals(a)] if ns else [],
    }
    return FrequencyResponse(element.name, freqs, mag, phase, bandwidth, wp)
