"""Current laws, the published UTFSM parameters, the Bouc–Wen rate, the RK4 sub-step
integrator and the constant-input form shared by the MR damper models
(docs/science.md §5)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.actuators.base import Parameter
from workbench.errors import InputError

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
    law: str,
    form: str,
    current_max: float,
    nominal: Sequence[float],
    signed: bool = False,
    input_unit: str = "A",
) -> list[Parameter]:
    """Parameters of one law of the command, with bounds scaled to the command's range;
    ``signed`` lets the law (its value at 0) be negative; ``input_unit`` the command's
    unit (A for a current, V for Spencer's filtered voltage)."""
    iu = input_unit
    unit = _LAW_UNITS[law]
    limit = _LAW_LIMITS[law]
    out = []
    for k, nom in enumerate(nominal):
        if form == "exponential" and k == 1:
            rate_limit = 20.0 / current_max
            out.append(
                Parameter(
                    f"{law}_1",
                    f"1/{iu}",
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
        u = unit if k == 0 else f"{unit}/{iu}" if k == 1 else f"{unit}/{iu}^{k}"
        desc = (
            f"{_LAW_TEXT[law]}: coefficient of i^{k}"
            if form != "exponential"
            else (f"{_LAW_TEXT[law]}: value at 0 {iu}")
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


def _check_current_max(current_max: float) -> float:
    try:
        value = float(current_max)
    except (TypeError, ValueError) as exc:
        raise InputError(f"current_max must be a number (A), got {current_max!r}") from exc
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"current_max must be a positive number of A, got {current_max!r}")
    return value


#: The command of an MR damper and its unit: a coil current, or Spencer's voltage.
INPUT_UNITS = {"current": "A", "voltage": "V"}


def _check_input(value: Any) -> str:
    """The damper's command, ``"current"`` or ``"voltage"`` (``[model_options] input``)."""
    if value not in INPUT_UNITS:
        raise InputError(
            f"model_options.input = {value!r}; expected one of {sorted(INPUT_UNITS)} "
            "(voltage: Spencer's first-order filter of the voltage, time constant tau_coil)"
        )
    return str(value)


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
