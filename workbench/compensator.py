"""A dynamic compensator on one fed-back signal, in parallel (modal) form.

``compensator = { signal = "<signal>", order = n }`` in a system's ``controller`` table
adds to the desired force the output of an n-th order linear compensator driven by that
signal as measured (before its own filter, if it has one):

    C(s) = Σ_i [k_ci ω_i² + kd_ci 2ζ_i ω_i s] / (s² + 2ζ_i ω_i s + ω_i²)   (⌊n/2⌋ pairs)
           + k_cm ω_m / (s + ω_m)                                           (n odd)

so that with the signal's own gain k_s (the direct term) the controller from that
signal is k_s + C(s), any proper transfer function of order n with distinct poles. The
parametrisation is the well-conditioned one: each section's natural frequency
``f_c<i>`` (Hz) and damping ``zeta_c<i>`` are physical numbers on log scales, and its two
gains (``k_c<i>`` on the unit-DC low-pass output, ``kd_c<i>`` on the unit-peak band-pass
output 2ζω s / (s² + 2ζω s + ω²)) are in the signal's gain unit; no coefficient of a
polynomial, whose roots move by orders of magnitude under small changes, is a
decision variable. Each section is discretised exactly as the signals' filters
(:mod:`workbench.controller_structure`: zero-order hold at the controller's period,
closed form, state read after the update), its states the controller's.

The rate must carry it: the sections' frequencies lie in [``FILTER_MIN_HZ``, rate / 4];
a rate at or below 4 × that has no room for a section and is refused, as is an order
above :data:`MAX_ORDER`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca

from workbench.errors import InputError

__all__ = ["MAX_ORDER", "Compensator", "section_matrices"]

#: The highest compensator order (four second-order sections).
MAX_ORDER = 8
#: Below this |q²| the order-2 exponential uses its Taylor series (ζ near 1).
_TAYLOR = 1e-4


def _companion_expm(w: Any, zeta: Any, T: float) -> Any:
    """e^{A T} of A = [[0, 1], [−ω², −2ζω]] (closed form, differentiable in ω and ζ)."""
    s = -zeta * w * T
    x = (w * T) ** 2 * (zeta**2 - 1)  # q², negative for ζ < 1
    r = ca.sqrt(ca.fmax(ca.fabs(x), 1e-30))
    taylor_c = 1 + x / 2 + x**2 / 24 + x**3 / 720
    taylor_s = 1 + x / 6 + x**2 / 120 + x**3 / 5040
    c = ca.if_else(ca.fabs(x) < _TAYLOR, taylor_c, ca.if_else(x > 0, ca.cosh(r), ca.cos(r)))
    sq = ca.if_else(
        ca.fabs(x) < _TAYLOR, taylor_s, ca.if_else(x > 0, ca.sinh(r) / r, ca.sin(r) / r)
    )
    e = ca.exp(s)
    # M − s I = [[ζωT, T], [−ω²T, −ζωT]]
    a00 = e * (c + sq * zeta * w * T)
    a01 = e * sq * T
    a10 = -e * sq * w**2 * T
    a11 = e * (c - sq * zeta * w * T)
    return ca.vertcat(ca.horzcat(a00, a01), ca.horzcat(a10, a11))


def section_matrices(order: int, f_hz: Any, zeta: Any, period: float) -> tuple[Any, Any]:
    """(A_d, B_d) of a unit-DC low-pass section, zero-order hold at ``period``.

    Order 1: ω / (s + ω), A_d = e^{−ωT}, B_d = 1 − A_d. Order 2: the companion form of
    ω² / (s² + 2ζωs + ω²) (state [y, ẏ]), A_d by the 2 × 2 exponential's closed form,
    B_d = A⁻¹ (A_d − I) B.

    Parameters
    ----------
    order
        1 or 2.
    f_hz
        Corner (natural frequency), Hz (a CasADi expression or a number).
    zeta
        Damping ratio (order 2; ignored for order 1), –.
    period
        The controller's period T, s.
    """
    w = 2 * math.pi * f_hz
    T = float(period)
    if order == 1:
        a = ca.exp(-w * T)
        return a, 1 - a
    Ad = _companion_expm(w, zeta, T)
    b0 = -2 * zeta * w * Ad[0, 1] - (Ad[1, 1] - 1)
    b1 = w**2 * Ad[0, 1]
    return Ad, ca.vertcat(b0, b1)


@dataclass(frozen=True)
class Compensator:
    """An n-th order compensator on one signal, in parallel form (module docstring).

    Parameters
    ----------
    signal
        The fed-back signal that drives it.
    order
        1 to :data:`MAX_ORDER`.
    """

    signal: str
    order: int

    def __post_init__(self) -> None:
        order = self.order
        if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= MAX_ORDER:
            raise InputError(
                f"controller compensator: order = {order!r}; expected an integer from 1 to "
                f"{MAX_ORDER}"
            )

    @property
    def sections(self) -> tuple[int, ...]:
        """The sections' orders: ⌊n/2⌋ pairs, then a first-order one for odd n."""
        return (2,) * (self.order // 2) + ((1,) if self.order % 2 else ())

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Per section i (from 1): ``f_c<i>``, ``zeta_c<i>`` (pairs), ``k_c<i>``, ``kd_c<i>``
        (pairs)."""
        names: list[str] = []
        for i, order in enumerate(self.sections, 1):
            names.append(f"f_c{i}")
            if order == 2:
                names.append(f"zeta_c{i}")
            names.append(f"k_c{i}")
            if order == 2:
                names.append(f"kd_c{i}")
        return tuple(names)

    def units(self, gain_unit: str) -> dict[str, str]:
        """``{parameter: unit}``: Hz, –, and the signal's gain unit.

        Parameters
        ----------
        gain_unit
            The unit of a gain on the compensator's signal.
        """
        out = {}
        for n in self.parameter_names:
            out[n] = "Hz" if n.startswith("f_") else ("-" if n.startswith("zeta_") else gain_unit)
        return out

    def check_rate(self, rate: float, min_hz: float) -> None:
        """Refuse a controller rate that cannot carry a section.

        Parameters
        ----------
        rate
            The controller's rate, Hz.
        min_hz
            The lowest corner a section may have, Hz.

        Raises
        ------
        InputError
            ``rate / 4 ≤ min_hz``: the sections' frequency box is empty.
        """
        if rate / 4 <= min_hz:
            raise InputError(
                f"controller compensator of order {self.order}: the controller's rate "
                f"{rate:g} Hz cannot carry it (its sections' frequencies lie in "
                f"[{min_hz:g}, rate / 4] Hz, empty at this rate)"
            )

    def force(self, y: Any, z: Any, theta: dict[str, Any], period: float) -> tuple[Any, Any]:
        """The compensator's force (N) at an instant and its next states.

        Parameters
        ----------
        y
            The signal's value at the instant (SI).
        z
            Its states after the previous instant (:attr:`order` of them).
        theta
            ``{name: value}`` of its parameters (:attr:`parameter_names`).
        period
            The controller's period, s.
        """
        fa = 0
        parts = []
        at = 0
        for i, order in enumerate(self.sections, 1):
            zeta = theta[f"zeta_c{i}"] if order == 2 else None
            Ad, Bd = section_matrices(order, theta[f"f_c{i}"], zeta, period)
            zs = z[at : at + order]
            at += order
            if order == 1:
                zn = Ad * zs + Bd * y
                term = theta[f"k_c{i}"] * zn[0]
            else:
                zn = Ad @ zs + Bd * y
                w = 2 * math.pi * theta[f"f_c{i}"]
                band = 2 * zeta / w * zn[1]  # 2ζω s / (s² + 2ζω s + ω²): unit peak
                term = theta[f"k_c{i}"] * zn[0] + theta[f"kd_c{i}"] * band
            parts.append(zn)
            fa = term if i == 1 else fa + term
        return fa, ca.vertcat(*parts)
