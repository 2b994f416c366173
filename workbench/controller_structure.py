"""The controller's structure: which signals it feeds back, and through which filters.

A controlled system's ``controller`` table (``[semi-active.controller]``, …) chooses the
signals of the primary controller's desired force (docs/science.md §4)

    F_a = Σ_s k_s · y_s,        y_s the signal s, or its low-pass filtered value,

from

============================ ================================================ ===========
signal                       what it is, how it is measured                   gain unit
============================ ================================================ ===========
``deflection``               q1 − qs, the stroke sensor (noise, anti-alias    N/m
                             filter of ``[loop.deflection]``)
``relative_velocity``        q̇1 − q̇s, ideal (the loop's states)               N s/m
``seat_velocity``            q̇1 through the sensor chain (the integrated      N s/m
                             accelerometer, :mod:`workbench.sensors`)
``seat_acceleration``        q̈1: an accelerometer on the seat, the plant's    N s²/m
                             acceleration output (eq. 4.7) at the sampling
                             instant, before any integrator (noise-free)
``base_acceleration``        q̈s: an accelerometer on the seat base, the       N s²/m
                             record's base acceleration at the instant
============================ ================================================ ===========

each with its gain ``k_<signal>``. The default pair ``["deflection", "seat_velocity"]``
is the paper's F_a = k1 (q1 − qs) + k2 q̇1 (eq. 4.14), its gains named ``k1``, ``k2``.

A signal may pass through a low-pass filter (``filter = { <signal> = { order = 1 } }``):
order 1, H(s) = ω / (s + ω), with ω = 2π ``f_<signal>``; order 2,
H(s) = ω² / (s² + 2ζω s + ω²), with damping ``zeta_<signal>``. The filters run in the
controller, at its rate: each is the step-invariant (zero-order-hold) discretisation of
H at the controller's period T_c, z_j = A_d z_{j−1} + B_d y_j, output C z_j, with
A_d = e^{A T_c} and B_d = A⁻¹ (A_d − I) B in closed form (so that the NLP differentiates
them by ω and ζ); the sample y_j taken at instant j enters the command of instant j (for
order 1 this is the exponential smoother z_j = a z_{j−1} + (1 − a) y_j, a = e^{−ω T_c}).
Their states are the controller's, held between its instants.

A dynamic compensator on one fed-back signal (``compensator = { signal, order }``) adds
its parallel sections (:mod:`workbench.compensator`), states and parameters.

The parameters in order: the gains in the order of ``signals``, the compensator's gains
(``k_c<i>``, ``kd_c<i>``), then per filtered signal (in that order) ``f_<signal>`` (Hz)
and, for order 2, ``zeta_<signal>`` (–), then the compensator's ``f_c<i>``, ``zeta_c<i>``
(the NLP maps the first group by sinh, the rest on log scales). Their bounds:
``design_bounds`` under their names, else :meth:`ControllerStructure.default_bounds`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca

from workbench.compensator import MAX_ORDER, Compensator, section_matrices
from workbench.errors import InputError
from workbench.limits import MAX_GAIN
from workbench.tomlfile import Section

__all__ = [
    "SIGNALS",
    "SIGNAL_UNITS",
    "DEFAULT_SIGNALS",
    "ACCELERATION_GAIN_BOUNDS",
    "FILTER_MIN_HZ",
    "ZETA_BOUNDS",
    "ControllerStructure",
    "parse_controller",
    "parameter_bounds",
]

#: The signals a controller may feed back, with the unit of each and of its gain.
SIGNAL_UNITS: dict[str, tuple[str, str]] = {
    "deflection": ("m", "N/m"),
    "relative_velocity": ("m/s", "N s/m"),
    "seat_velocity": ("m/s", "N s/m"),
    "seat_acceleration": ("m/s2", "N s2/m"),
    "base_acceleration": ("m/s2", "N s2/m"),
}
SIGNALS: tuple[str, ...] = tuple(SIGNAL_UNITS)
#: The paper's pair (eq. 4.14), gains ``k1``, ``k2``.
DEFAULT_SIGNALS: tuple[str, ...] = ("deflection", "seat_velocity")
#: Default bounds of a gain on an acceleration, N s²/m (kg): ± ten occupants' masses.
ACCELERATION_GAIN_BOUNDS: tuple[float, float] = (-1000.0, 1000.0)
#: Default lower bound of a filter's corner, Hz (the upper: a quarter of the rate).
FILTER_MIN_HZ = 0.5
#: Default bounds of a second-order filter's damping ratio, –.
ZETA_BOUNDS: tuple[float, float] = (0.2, 2.0)


@dataclass(frozen=True)
class ControllerStructure:
    """The signals the controller feeds back and their filters.

    Parameters
    ----------
    signals
        Names from :data:`SIGNALS`, each once (default the paper's pair).
    filters
        ``((signal, order), ...)``: a low-pass of order 1 or 2 on fed-back signals.
    compensator
        A dynamic compensator on one fed-back signal (:mod:`workbench.compensator`), or
        ``None``.
    """

    signals: tuple[str, ...] = DEFAULT_SIGNALS
    filters: tuple[tuple[str, int], ...] = ()
    compensator: Compensator | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "signals", tuple(self.signals))
        if not self.signals:
            raise InputError(f"controller signals: empty; expected some of {list(SIGNALS)}")
        for s in self.signals:
            if s not in SIGNAL_UNITS:
                raise InputError(
                    f"controller signals: unknown signal {s!r}; expected some of {list(SIGNALS)}"
                )
        if len(set(self.signals)) != len(self.signals):
            raise InputError(f"controller signals {list(self.signals)}: a signal given twice")
        orders = dict(self.filters)
        for s, order in orders.items():
            if s not in self.signals:
                raise InputError(
                    f"controller filter: {s!r} is not fed back (signals = "
                    f"{list(self.signals)}); a filter needs its signal in signals"
                )
            if isinstance(order, bool) or order not in (1, 2):
                raise InputError(f"controller filter {s!r}: order = {order!r}; expected 1 or 2")
        object.__setattr__(
            self, "filters", tuple((s, int(orders[s])) for s in self.signals if s in orders)
        )
        c = self.compensator
        if c is not None and c.signal not in self.signals:
            raise InputError(
                f"controller compensator: {c.signal!r} is not fed back (signals = "
                f"{list(self.signals)}); a compensator needs its signal in signals"
            )

    # -- what it is --------------------------------------------------------------------
    @property
    def is_default(self) -> bool:
        """The paper's F_a = k1 (q1 − qs) + k2 q̇1 (eq. 4.14), no filter, no compensator."""
        return self.signals == DEFAULT_SIGNALS and not self.filters and self.compensator is None

    @property
    def gain_names(self) -> tuple[str, ...]:
        """The gains: ``k1``, ``k2`` for the default, else ``k_<signal>``."""
        if self.is_default:
            return ("k1", "k2")
        return tuple(f"k_{s}" for s in self.signals)

    @property
    def signed_names(self) -> tuple[str, ...]:
        """The parameters of either sign (the gains, then the compensator's gains), first
        in :attr:`parameter_names`: the NLP maps them by sinh, the rest on log scales."""
        comp = () if self.compensator is None else self.compensator.parameter_names
        return self.gain_names + tuple(n for n in comp if n.startswith(("k_", "kd_")))

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every parameter in order: the gains, the compensator's gains, then ``f_<s>``
        (and ``zeta_<s>``) per filter, then the compensator's frequencies and dampings."""
        names = list(self.signed_names)
        for s, order in self.filters:
            names.append(f"f_{s}")
            if order == 2:
                names.append(f"zeta_{s}")
        if self.compensator is not None:
            names += [n for n in self.compensator.parameter_names if n not in names]
        return tuple(names)

    @property
    def n_parameters(self) -> int:
        """Number of parameters."""
        return len(self.parameter_names)

    @property
    def n_gains(self) -> int:
        """Number of gains (one per signal)."""
        return len(self.signals)

    @property
    def n_states(self) -> int:
        """The controller's states: the filters' orders summed, and the compensator's."""
        comp = 0 if self.compensator is None else self.compensator.order
        return sum(order for _, order in self.filters) + comp

    def units(self) -> dict[str, str]:
        """``{parameter: unit}`` (gains by signal, ``Hz`` for corners, ``–`` for dampings)."""
        out = {g: SIGNAL_UNITS[s][1] for g, s in zip(self.gain_names, self.signals, strict=True)}
        for s, order in self.filters:
            out[f"f_{s}"] = "Hz"
            if order == 2:
                out[f"zeta_{s}"] = "-"
        if self.compensator is not None:
            out |= self.compensator.units(SIGNAL_UNITS[self.compensator.signal][1])
        return out

    def uses(self, signal: str) -> bool:
        """Whether ``signal`` is fed back.

        Parameters
        ----------
        signal
            A name from :data:`SIGNALS`.
        """
        return signal in self.signals

    def default_bounds(
        self, k1_bounds: tuple[float, float], k2_bounds: tuple[float, float], rate: float
    ) -> dict[str, tuple[float, float]]:
        """The bounds of every parameter where ``design_bounds`` names none.

        Gains on the deflection take the system's ``k1`` bounds (N/m), on a velocity its
        ``k2`` bounds (N s/m), on an acceleration :data:`ACCELERATION_GAIN_BOUNDS`
        (N s²/m); corners [:data:`FILTER_MIN_HZ`, rate / 4] Hz; dampings
        :data:`ZETA_BOUNDS`.

        Parameters
        ----------
        k1_bounds
            The system's bounds of k1, N/m.
        k2_bounds
            The system's bounds of k2, N s/m.
        rate
            The controller's rate, Hz.

        Raises
        ------
        InputError
            A filter or compensator at a rate that cannot carry it (rate / 4 ≤
            :data:`FILTER_MIN_HZ`).
        """
        if self.compensator is not None:
            self.compensator.check_rate(rate, FILTER_MIN_HZ)
        if self.filters and rate / 4 <= FILTER_MIN_HZ:
            raise InputError(
                f"controller filter: the controller's rate {rate:g} Hz cannot carry a filter "
                f"(its corner lies in [{FILTER_MIN_HZ:g}, rate / 4] Hz, empty at this rate)"
            )
        by_unit = {"N/m": k1_bounds, "N s/m": k2_bounds, "N s2/m": ACCELERATION_GAIN_BOUNDS}
        units = self.units()
        out: dict[str, tuple[float, float]] = {}
        for name in self.parameter_names:
            if name.startswith("f_"):
                out[name] = (FILTER_MIN_HZ, rate / 4.0)
            elif name.startswith("zeta_"):
                out[name] = ZETA_BOUNDS
            else:
                lo, hi = by_unit[units[name]]
                out[name] = (float(lo), float(hi))
        return out

    def describe(self) -> dict[str, Any]:
        """Plain data: the signals, the filters' orders, the parameters and their units."""
        return {
            "signals": list(self.signals),
            "filter": {s: {"order": order} for s, order in self.filters},
            "compensator": None
            if self.compensator is None
            else {"signal": self.compensator.signal, "order": self.compensator.order},
            "parameters": list(self.parameter_names),
            "units": self.units(),
        }

    # -- the controller at an instant ------------------------------------------------------
    def filter_matrices(self, theta: Any, period: float) -> list[tuple[Any, Any, Any]]:
        """(A_d, B_d, C) of each filter at the controller's period, as CasADi expressions.

        The exact zero-order-hold discretisation of the low-pass (module docstring),
        closed form in ω = 2π f and ζ: order 1 ``A_d = e^{−ω T}``, ``B_d = 1 − A_d``;
        order 2 ``e^{A T}`` of the companion matrix by the 2 × 2 formula
        ``e^{M} = e^{s} (cosh q I + sinh q / q (M − s I))`` (s = tr M / 2, q² = s² − det M,
        its Taylor series near ζ = 1, the trigonometric form for ζ < 1).

        Parameters
        ----------
        theta
            The parameter vector (:attr:`parameter_names` order; CasADi SX/MX/DM).
        period
            The controller's period T_c, s.
        """
        names = self.parameter_names
        out = []
        for s, order in self.filters:
            f = theta[names.index(f"f_{s}")]
            zeta = theta[names.index(f"zeta_{s}")] if order == 2 else None
            Ad, Bd = section_matrices(order, f, zeta, period)
            out.append((Ad, Bd, ca.DM(1.0) if order == 1 else ca.horzcat(1.0, 0.0)))
        return out

    def command_force(
        self, values: dict[str, Any], z: Any, theta: Any, period: float
    ) -> tuple[Any, Any]:
        """The desired force (N) at a controller instant and the filters' next states.

        Parameters
        ----------
        values
            ``{signal: value}`` of every fed-back signal at the instant (SI units).
        z
            The filters' states after the previous instant (:attr:`n_states`).
        theta
            The parameters (:attr:`parameter_names` order, SI; corners in Hz).
        period
            The controller's period T_c, s.

        Returns
        -------
        tuple
            ``(F_a, z_next)``: F_a = Σ k_s y_s (eq. 4.14 for the default pair), with a
            filtered signal's y_s = C z_j, z_j = A_d z_{j−1} + B_d y_j.
        """
        filtered = [s for s, _ in self.filters]
        mats = dict(zip(filtered, self.filter_matrices(theta, period), strict=True))
        fa = 0
        parts = []
        at = 0
        for i, s in enumerate(self.signals):
            y = values[s]
            if s in mats:
                Ad, Bd, C = mats[s]
                order = dict(self.filters)[s]
                zs = z[at : at + order]
                at += order
                zn = Ad @ zs + Bd * y if order == 2 else Ad * zs + Bd * y
                parts.append(zn)
                y = (C @ zn)[0] if order == 2 else zn[0]
            term = theta[i] * y
            fa = term if i == 0 else fa + term
        c = self.compensator
        if c is not None:  # driven by its signal as measured (before its filter)
            names = self.parameter_names
            named = {n: theta[names.index(n)] for n in c.parameter_names}
            fc, zc = c.force(values[c.signal], z[at : at + c.order], named, period)
            fa = fa + fc
            parts.append(zc)
        z_next = ca.vertcat(*parts) if parts else ca.SX.zeros(0, 1)
        return fa, z_next


def parse_controller(sec: Section) -> ControllerStructure:
    """A system's ``controller`` table (``[semi-active.controller]``, …).

    Parameters
    ----------
    sec
        The table: ``signals`` (a list from :data:`SIGNALS`, default the paper's pair)
        and optional ``filter = { <signal> = { order = 1 | 2 } }``.

    Raises
    ------
    InputError
        An unknown key or signal, a filter on a signal not fed back, an order not 1 or 2.
    """
    signals = sec.get("signals", list, list(DEFAULT_SIGNALS), what="a list of signal names")
    if not all(isinstance(s, str) for s in signals):
        raise sec.error("signals", f"{signals!r}; expected names from {list(SIGNALS)}")
    ftab = sec.table("filter", {})
    filters = []
    for name in list(ftab.data):
        sub = ftab.table(name)
        order = sub.get("order", int, what="1 or 2")
        sub.finish()
        filters.append((name, order))
    compensator = None
    if sec.has("compensator"):
        ctab = sec.table("compensator")
        signal = ctab.get("signal", str, what="a fed-back signal's name")
        order = ctab.get("order", int, what=f"an integer from 1 to {MAX_ORDER}")
        ctab.finish()
        try:
            compensator = Compensator(signal, order)
        except InputError as err:
            raise ctab.error("order", str(err)) from None
    sec.finish()
    try:
        return ControllerStructure(tuple(signals), tuple(filters), compensator)
    except InputError as err:
        source = None if sec.source is None else str(sec.source)
        raise InputError(f"[{sec.where}] {err}", source) from None


def parameter_bounds(
    structure: ControllerStructure,
    given: dict[str, Any],
    defaults: dict[str, tuple[float, float]],
    rate: float,
    where: str,
) -> tuple[tuple[str, float, float], ...]:
    """Every parameter's ``(name, lo, hi)``: from ``design_bounds`` where it names it, else
    the default (:meth:`ControllerStructure.default_bounds`).

    Parameters
    ----------
    structure
        The controller's structure.
    given
        ``{name: [lo, hi]}`` of the parameters a ``design_bounds`` table names.
    defaults
        ``{name: (lo, hi)}`` of every parameter.
    rate
        The controller's rate, Hz: a corner must lie below half of it (Nyquist).
    where
        The table, for messages (e.g. ``"[semi-active] design_bounds"``).

    Raises
    ------
    InputError
        Bounds that are not two numbers with lower < upper, a gain beyond
        :data:`workbench.limits.MAX_GAIN`, a corner or damping ≤ 0, a corner at or above
        half the controller's rate.
    """
    out = []
    units = structure.units()
    for name in structure.parameter_names:
        if name not in given:
            lo, hi = defaults[name]
            out.append((name, float(lo), float(hi)))
            continue
        value = given[name]
        ok = isinstance(value, (list, tuple)) and len(value) == 2
        ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if not ok:
            raise InputError(
                f"{where}: {name} = {value!r}; expected [lower, upper] in {units[name]}"
            )
        lo, hi = float(value[0]), float(value[1])
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"{where}: {name} = [{lo:g}, {hi:g}] needs lower < upper")
        if name.startswith(("f_", "zeta_")) and lo <= 0:
            raise InputError(f"{where}: {name} = [{lo:g}, {hi:g}] {units[name]} must be > 0")
        if name.startswith("f_") and hi >= rate / 2:
            raise InputError(
                f"{where}: {name} = [{lo:g}, {hi:g}] Hz reaches half the controller's rate "
                f"({rate / 2:g} Hz): a sampled filter has no corner there"
            )
        if max(abs(lo), abs(hi)) > MAX_GAIN:
            raise InputError(f"{where}: {name} = [{lo:g}, {hi:g}] beyond the limit of {MAX_GAIN:g}")
        out.append((name, lo, hi))
    return tuple(out)
