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
        c of the gains' sinh map: the passive suspension's (c_s, d_s), N/m and N s/m.
    """

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    gain_scale: tuple[float, float] = (1e4, 1e3)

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
        return self.names[:2] == ("k1", "k2")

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
        return {n: (GAIN_UNITS | DESIGN_UNITS)[n] for n in self.names}

    # -- the scaled map ξ ↔ values --------------------------------------------------------
    def _gain_ab(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = np.array(self.gain_scale[: 2 if self.controlled else 0], dtype=float)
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
    def gains(self, values: np.ndarray) -> tuple[float, float]:
        """(k1, k2) of a decision vector (zeros for the passive seat's front).

        Parameters
        ----------
        values
            Decision variables in their units.
        """
        v = np.asarray(values, dtype=float).ravel()
        return (float(v[0]), float(v[1])) if self.controlled else (0.0, 0.0)

    def design(self, values: np.ndarray) -> dict[str, float]:
        """The seat parameters of a decision vector, ``{name: value}``.

        Parameters
        ----------
        values
            Decision variables in their units.
        """
        v = np.asarray(values, dtype=float).ravel()
        m = 2 if self.controlled else 0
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
        if self.controlled:
            stiff = [0.98] * nd
            return [np.array([0.02, x2, *stiff]) for x2 in (0.02, 0.5, 0.98)]
        if nd == 1:
            return [np.array([0.98]), np.array([0.5])]
        return [np.array([0.98] * nd), np.array([0.98, 0.5] + [0.98] * (nd - 2))]
