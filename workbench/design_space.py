"""The decision variables of a front: the controller's gains and the seat's own parameters.

A front (paper §5.2) varies the gains k = (k1, k2) of the primary controller (eq. 4.14)
within their bounds. A system may also vary parameters of the seat itself, named in its
``design_bounds`` table (``cs`` the suspension stiffness, N/m; ``ds`` its damping,
N s/m): they then become decision variables beside the gains, and for the passive seat,
which has no controller, they are the only ones (the passive front).

The NLP works in scaled variables ξ ∈ [0, 1] per decision variable:

- gains over decades of both signs, k = c sinh(a + (b − a) ξ) with c the passive
  suspension's own stiffness or damping (so that gains of the size of the suspension get
  as much of ξ as stiff ones), a and b the images of the bounds;
- the seat's parameters, positive by nature, on a log scale, v = lo (hi / lo)^ξ.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.controller_structure import ControllerStructure
from workbench.errors import InputError
from workbench.tomlfile import Section

__all__ = ["DESIGN_UNITS", "GAIN_UNITS", "DesignSpace", "parse_design_bounds"]

#: The seat parameters a ``design_bounds`` table may name, with their units.
DESIGN_UNITS: dict[str, str] = {"cs": "N/m", "ds": "N s/m"}
#: The controller's gains (eq. 4.14), with their units.
GAIN_UNITS: dict[str, str] = {"k1": "N/m", "k2": "N s/m"}


def parse_design_bounds(value: Any, where: str) -> tuple[tuple[str, float, float], ...]:
    """A ``design_bounds`` table as ``((name, lo, hi), ...)`` in :data:`DESIGN_UNITS` order.

    Parameters
    ----------
    value
        The table, e.g. ``{"cs": [2000, 40000], "ds": [100, 8000]}`` (N/m, N s/m).
    where
        The section it came from, for messages (e.g. ``"[passive] design_bounds"``).

    Raises
    ------
    InputError
        An unknown name, bounds that are not two numbers with 0 < lower < upper (a
        stiffness or damping ≤ 0 is not a physical seat), or an empty table.
    """
    if not isinstance(value, Mapping) or not value:
        raise InputError(
            f"{where}: expected a table of bounds, e.g. {{ cs = [2000, 40000], ds = [100, 8000] }}"
        )
    for name in value:
        if name not in DESIGN_UNITS:
            raise InputError(
                f"{where}: unknown name {name!r}; expected one of {list(DESIGN_UNITS)} "
                "(the suspension's stiffness cs, N/m, and damping ds, N s/m)"
            )
    sec = Section(dict(value), where, None, "path")
    return tuple(
        (name, *sec.pair(name, unit)) for name, unit in DESIGN_UNITS.items() if name in value
    )


@dataclass(frozen=True)
class DesignSpace:
    """The decision variables of one front, in order: the gains (if any), then the seat's.

    Attributes
    ----------
    names
        ``("k1", "k2")``, ``("k1", "k2", "cs", "ds")``, ``("cs", "ds")``, ``("ds",)``, ….
    lower, upper
        Bounds in the variables' units (:data:`GAIN_UNITS`, :data:`DESIGN_UNITS`).
    gain_scale
        c of the gains' sinh map, one per gain: the passive suspension's (c_s, d_s), N/m
        and N s/m (for another structure by the gain's unit, the occupant's mass for a
        gain on an acceleration).
    n_controller
        How many of the first variables are the controller's (``None``: 2 when the first
        two are ``k1``, ``k2``, else 0); of them the first ``len(gain_scale)`` are gains
        (sinh map), the rest its filters' corners and dampings (log map, as the seat's).
    controller_units
        ``((name, unit), ...)`` of a controller structure's parameters other than
        ``k1``, ``k2``.
    """

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    gain_scale: tuple[float, ...] = (1e4, 1e3)
    n_controller: int | None = None
    controller_units: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.n_controller is None:
            n = 2 if self.names[:2] == ("k1", "k2") else 0
            object.__setattr__(self, "n_controller", n)

    @classmethod
    def build(
        cls,
        gains: tuple[tuple[float, float], tuple[float, float]] | None,
        design: tuple[tuple[str, float, float], ...],
        gain_scale: tuple[float, float],
    ) -> DesignSpace:
        """From the gains' bounds (``None``: no controller) and the design bounds.

        Parameters
        ----------
        gains
            Bounds ((k1 lo, k1 hi), (k2 lo, k2 hi)) in N/m and N s/m, or ``None`` for a
            front without a controller.
        design
            The seat's varied parameters as (name, lo, hi): ``cs`` in N/m, ``ds`` in N s/m.
        gain_scale
            Scale (c1, c2) of the gains' sinh map, N/m and N s/m.
        """
        names, lo, hi = [], [], []
        if gains is not None:
            for name, (a, b) in zip(GAIN_UNITS, gains, strict=True):
                names.append(name)
                lo.append(float(a))
                hi.append(float(b))
        for name, a, b in design:
            names.append(name)
            lo.append(float(a))
            hi.append(float(b))
        if not names:
            raise InputError("a front needs at least one decision variable")
        return cls(tuple(names), tuple(lo), tuple(hi), tuple(float(v) for v in gain_scale))

    # -- what is varied -------------------------------------------------------------------
    @property
    def size(self) -> int:
        """Number of decision variables."""
        return len(self.names)

    @property
    def controlled(self) -> bool:
        """The front varies the controller's gains (not the passive seat's front)."""
        return self.n_controller > 0

    @property
    def n_gains(self) -> int:
        """How many variables are gains (the sinh map)."""
        return min(len(self.gain_scale), self.n_controller) if self.controlled else 0

    @classmethod
    def for_controller(
        cls,
        structure: ControllerStructure,
        bounds: tuple[tuple[str, float, float], ...],
        suspension: tuple[float, float, float],
        design: tuple[tuple[str, float, float], ...],
        fallback: tuple[tuple[float, float], tuple[float, float], float],
    ) -> DesignSpace:
        """The space of a controller structure other than eq. 4.14's: every parameter a
        decision variable, each gain's sinh scale c by its unit (c_s for N/m, d_s for
        N s/m, the seat's mass m1 for N s²/m).

        Parameters
        ----------
        structure
            The controller's structure.
        bounds
            ``((name, lo, hi), ...)`` of its parameters (empty: its default bounds).
        suspension
            (c_s N/m, d_s N s/m, m1 kg) of the plant.
        design
            The seat's varied parameters as (name, lo, hi).
        fallback
            (k1 bounds, k2 bounds, controller rate Hz) for the default bounds.
        """
        cs, ds, m1 = suspension
        by_unit = {"N/m": cs, "N s/m": ds, "N s2/m": m1}
        units = structure.units()
        scale = [
            by_unit[units[n]] if by_unit[units[n]] > 0 else 1.0 for n in structure.signed_names
        ]
        if not bounds:
            bounds = tuple((n, *b) for n, b in structure.default_bounds(*fallback).items())
        if tuple(b[0] for b in bounds) != structure.parameter_names:
            raise InputError(
                f"controller bounds for {[b[0] for b in bounds]}; the loop's controller has "
                f"{list(structure.parameter_names)}"
            )
        return cls.for_structure(bounds, units, tuple(scale), design)

    @classmethod
    def for_structure(
        cls,
        bounds: tuple[tuple[str, float, float], ...],
        units: dict[str, str],
        gain_scale: tuple[float, ...],
        design: tuple[tuple[str, float, float], ...],
    ) -> DesignSpace:
        """The space of a controller structure's parameters (then the seat's).

        Parameters
        ----------
        bounds
            ``((name, lo, hi), ...)`` of every controller parameter, gains first
            (:mod:`workbench.controller_structure`).
        units
            ``{name: unit}`` of those parameters.
        gain_scale
            c of the sinh map of each gain.
        design
            The seat's varied parameters as (name, lo, hi): ``cs`` N/m, ``ds`` N s/m.
        """
        rows = list(bounds) + list(design)
        return cls(
            tuple(r[0] for r in rows),
            tuple(float(r[1]) for r in rows),
            tuple(float(r[2]) for r in rows),
            tuple(float(c) for c in gain_scale),
            len(bounds),
            tuple((n, units[n]) for n, _, _ in bounds),
        )

    @property
    def design_names(self) -> tuple[str, ...]:
        """The seat parameters varied (``cs``, ``ds``)."""
        return tuple(n for n in self.names if n in DESIGN_UNITS)

    @property
    def bounds(self) -> dict[str, list[float]]:
        """``{name: [lo, hi]}`` of every decision variable."""
        return {n: [a, b] for n, a, b in zip(self.names, self.lower, self.upper, strict=True)}

    def units(self) -> dict[str, str]:
        """``{name: unit}``."""
        return {n: (GAIN_UNITS | DESIGN_UNITS | dict(self.controller_units))[n] for n in self.names}

    # -- the scaled map ξ ↔ values --------------------------------------------------------
    def _gain_ab(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = np.array(self.gain_scale[: self.n_gains], dtype=float)
        m = c.size
        lo, hi = np.array(self.lower[:m]), np.array(self.upper[:m])
        return c, np.arcsinh(lo / c), np.arcsinh(hi / c)

    def values(self, xi: np.ndarray) -> np.ndarray:
        """The decision variables (their units) at scaled ξ ∈ [0, 1]^size.

        Parameters
        ----------
        xi
            Scaled decision variables ξ ∈ [0, 1]^size.
        """
        xi = np.asarray(xi, dtype=float).ravel()
        c, a, b = self._gain_ab()
        m = c.size
        lo, hi = np.array(self.lower[m:]), np.array(self.upper[m:])
        gains = c * np.sinh(a + (b - a) * xi[:m])
        design = lo * (hi / lo) ** xi[m:]
        return np.concatenate([gains, design])

    def scaled(self, values: np.ndarray) -> np.ndarray:
        """Scaled ξ of the decision variables ``values``.

        Parameters
        ----------
        values
            Decision variables in their units (:meth:`units`).
        """
        v = np.asarray(values, dtype=float).ravel()
        c, a, b = self._gain_ab()
        m = c.size
        lo, hi = np.array(self.lower[m:]), np.array(self.upper[m:])
        with np.errstate(divide="ignore", invalid="ignore"):
            design = np.log(v[m:] / lo) / np.log(hi / lo)
        return np.concatenate([(np.arcsinh(v[:m] / c) - a) / (b - a), design])

    def derivative(self, xi: np.ndarray) -> np.ndarray:
        """d values / d ξ (diagonal of the map's Jacobian) at ξ.

        Parameters
        ----------
        xi
            Scaled decision variables ξ ∈ [0, 1]^size.
        """
        xi = np.asarray(xi, dtype=float).ravel()
        c, a, b = self._gain_ab()
        m = c.size
        lo, hi = np.array(self.lower[m:]), np.array(self.upper[m:])
        dg = c * (b - a) * np.cosh(a + (b - a) * xi[:m])
        dd = lo * (hi / lo) ** xi[m:] * np.log(hi / lo)
        return np.concatenate([dg, dd])

    def expr(self, xi: ca.MX) -> tuple[ca.MX, ca.MX]:
        """The values and d values / dξ (columns) as CasADi expressions of ξ.

        Parameters
        ----------
        xi
            Scaled decision variables ξ as a CasADi expression.
        """
        c, a, b = self._gain_ab()
        m = c.size
        lo, hi = np.array(self.lower[m:]), np.array(self.upper[m:])
        parts, dparts = [], []
        if m:
            arg = ca.DM(a) + ca.DM(b - a) * xi[:m]
            parts.append(ca.DM(c) * ca.sinh(arg))
            dparts.append(ca.DM(c * (b - a)) * ca.cosh(arg))
        if lo.size:
            r = ca.DM(np.log(hi / lo))
            v = ca.DM(lo) * ca.exp(r * xi[m:])
            parts.append(v)
            dparts.append(v * r)
        return ca.vertcat(*parts), ca.vertcat(*dparts)

    # -- the parts of a decision vector ---------------------------------------------------
    def gains(self, values: np.ndarray) -> tuple[float, ...]:
        """(k1, k2) of a decision vector (zeros for the passive seat's front); for another
        controller structure every parameter of the controller.

        Parameters
        ----------
        values
            Decision variables in their units.
        """
        v = np.asarray(values, dtype=float).ravel()
        if not self.controlled:
            return (0.0, 0.0)
        return tuple(float(x) for x in v[: self.n_controller])

    def design(self, values: np.ndarray) -> dict[str, float]:
        """The seat parameters of a decision vector, ``{name: value}``.

        Parameters
        ----------
        values
            Decision variables in their units.
        """
        v = np.asarray(values, dtype=float).ravel()
        m = self.n_controller
        return {n: float(x) for n, x in zip(self.design_names, v[m:], strict=True)}

    def named(self, values: np.ndarray) -> dict[str, float]:
        """``{name: value}`` of every decision variable.

        Parameters
        ----------
        values
            Decision variables in their units.
        """
        v = np.asarray(values, dtype=float).ravel()
        return {n: float(x) for n, x in zip(self.names, v, strict=True)}

    def vector(self, named: Mapping[str, float]) -> np.ndarray:
        """The decision vector from ``{name: value}`` (every name of the space).

        Parameters
        ----------
        named
            ``{name: value}`` of every decision variable, in its unit.
        """
        return np.array([float(named[n]) for n in self.names])

    def corners(self) -> list[np.ndarray]:
        """Starting points where the least travel lies: the stiffest corner of the box.

        For the gains, the most negative k1 (eq. 4.14: k1 < 0 stiffens the seat) at low,
        mid and high ξ2; the seat's parameters at their stiffest (ξ near 1).
        """
        nd = len(self.design_names)
        if self.controlled and self.names[0] != "k1":
            return self._structure_corners()
        if self.controlled:
            stiff = [0.98] * nd
            return [np.array([0.02, x2, *stiff]) for x2 in (0.02, 0.5, 0.98)]
        if nd == 1:
            return [np.array([0.98]), np.array([0.5])]
        return [np.array([0.98] * nd), np.array([0.98, 0.5] + [0.98] * (nd - 2))]

    def reference(self) -> np.ndarray:
        """A decision vector that excites every state (multiple shooting's state scales):
        each gain −c (the size of the suspension, its sinh scale c) within its bounds, the
        other variables at their upper bounds (the filters' corners high)."""
        v = np.array(self.upper, dtype=float)
        c = np.array(self.gain_scale[: self.n_gains], dtype=float)
        lo, hi = np.array(self.lower[: self.n_gains]), np.array(self.upper[: self.n_gains])
        v[: self.n_gains] = np.clip(-c, lo, hi)
        return v

    def _structure_corners(self) -> list[np.ndarray]:
        """:meth:`corners` of another controller structure: the gain on the deflection
        (if fed back) most negative, the next gain at low, mid and high ξ, every other
        gain at zero, the filters' corners high (ξ 0.98), their dampings at 0.7, the
        seat's parameters at their stiffest."""
        zero = self.scaled(np.zeros(self.size))
        base = np.full(self.size, 0.98)
        base[: self.n_gains] = np.clip(zero[: self.n_gains], 0.02, 0.98)
        for i, name in enumerate(self.names[: self.n_controller]):
            if name.startswith("zeta_"):
                base[i] = float(np.clip(self.scaled(self._with(i, 0.7))[i], 0.0, 1.0))
        first = 1 if self.names[0] == "k_deflection" else 0
        if first:
            base[0] = 0.02
        out = []
        for x2 in (0.02, 0.5, 0.98):
            xi = base.copy()
            if self.n_gains > first:
                xi[first] = x2
            out.append(xi)
        return out

    def _with(self, i: int, value: float) -> np.ndarray:
        """A vector of ones (inside every log range's sign) with entry i set to value."""
        v = np.array(self.lower, dtype=float)
        v[i] = value
        return v
