"""Pneumatic muscle pair: the static force law of one fluidic muscle and two muscles
pulling against each other across the seat (docs/science.md §4–5, paper §5.2 and Fig. 6).

Force law of one muscle
-----------------------
A fluidic muscle (a rubber tube in a braided sleeve, e.g. Festo DMSP-20-300) pulls
when pressurised and shortens. Its static pulling force F (N, F ≥ 0) is a function of
the gauge pressure p (Pa) and the contraction ε = 1 − L/L0 (L0 the nominal length:
DMSP-20-300 L0 = 0.300 m, DMSP-10-250 L0 = 0.250 m). Two forms are offered, both
*affine in p* for fixed ε (so the inverse in p is exact) and smooth:

``"tondu_lopez"`` (default)
    F = π r0² p [a (1 − ε)² − b] − f0 − fe (1 − exp(−ε/ε_e)),
    the Tondu–Lopez law (Tondu & Lopez, IEEE Control Systems 20(2), 2000, eq. 1;
    a = 3/tan²α0, b = 1/sin²α0 of the braid angle α0, r0 the inner radius) with two
    correction terms for the force the rubber membrane withholds: a constant f0 and a
    threshold fe that builds up over the first contraction ε_e. Why: on the DMSP-20-300
    map (Martens & Boblan 2017) F is affine in p at each length to a few newtons, and
    its zero-pressure intercept is −112 N at ε = 0.013 but ≈ −300 N for every ε ≥ 0.06,
    which the pure law (intercept 0) cannot follow: NRMSE 0.31 without the corrections,
    0.021 with them. Tondu–Lopez's own correction factor k in (1 − k ε)² was tried and
    left out: with it a, b, k trade off along the nearly straight slope ∂F/∂p(ε)
    (a = 39, b = 31, k = 0.38 for an NRMSE of 0.019) and are not identifiable from
    this map. Non-linear in ε_e only.
``"polynomial"``
    F = p (g0 + g1 ε) + h0 + h1 ε + h2 ε² + h3 ε³, linear in all six coefficients.
    It interpolates the measured lengths closely but extrapolates worse between them
    (see the hold-out check of :mod:`workbench.identify.force_map`).

Outside the contracted range the law was fitted on (:attr:`MuscleForceLaw.contraction_range`)
both forms are extrapolations; the pair refuses mounts that leave it over the stroke.
The law returned by :meth:`MuscleForceLaw.force` is ``max(0, raw)``: a muscle cannot push.

The pair (geometry and sign convention)
---------------------------------------
Muscle 1 runs from a base anchor on the −x side of mass 1 to mass 1, muscle 2 from a
base anchor on the +x side. Both are mounted at the same length L_mount = L0 (1 − ε_mount)
at zero stroke. A stroke x = q1 − qs (m) lengthens muscle 1 and shortens muscle 2:

    L1 = L_mount + x,  ε1 = ε_mount − x / L0;   L2 = L_mount − x,  ε2 = ε_mount + x / L0.

Muscle 1 pulls mass 1 towards −x, muscle 2 towards +x, so in the element convention of
:mod:`workbench.actuators.base` (tension positive, F_a = −element force)

    element force = F(p1, ε1) − F(p2, ε2).

Pressures follow the valve commands through first-order dynamics (docs/science.md §4,
τ = 10–50 ms): dp_i/dt = (p_ic − p_i)/τ; states ``p1, p2`` (Pa), inputs ``p1c, p2c``
(Pa) in [0, p_max] (DMSP-20: 6 bar gauge = 600 kPa, a constructor argument).

Inverse (co-contraction, docs/science.md §4)
---------------------------------------
One force, two pressures: p1 = p0 + Δp, p2 = p0 − Δp around the bias p0 (a design
parameter). The static law at the *commanded* pressures (the steady state of the
pressure dynamics; the actual pressures lag behind) is solved for Δp. Because the law
is affine in p, the slope and offset of each muscle are taken from the law's CasADi
expression (``ca.jacobian`` and substitution), never retyped. A muscle whose raw law
is negative is slack (force 0), so the net force is a continuous, non-decreasing,
piecewise-affine function of Δp with two kinks: the inverse picks the right piece
(both taut, only muscle 1, only muscle 2). Pressures are then clipped one by one to
[0, p_max] by :meth:`ControlElement.command`. When |Δp| > p0 the pressure that would
go negative is clipped to 0: that muscle is already slack there, so the force is still
exact, and the pair reaches beyond ±F(2 p0): the reachable range at stroke x is
[−F(p_max, ε2) + F(0, ε1), F(p_max, ε1) − F(0, ε2)] (:meth:`MusclePair.force_range`),
provided p0 ≤ p_max/2 (enforced: the bound of ``p0``). Beyond it the command saturates
at the nearer extreme.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import casadi as ca
import control
import numpy as np

from workbench.actuators.base import ControlElement, InputChannel, Parameter, Sym
from workbench.errors import InputError

__all__ = [
    "MODELS",
    "DEFAULT_LAW_FILE",
    "law_parameters",
    "muscle_force_expression",
    "MuscleForceLaw",
    "MusclePair",
]

MODELS = ("tondu_lopez", "polynomial")

#: The fitted DMSP-20-300 law the project ships (written by
#: :func:`workbench.identify.force_map.install_fit`).
DEFAULT_LAW_FILE = Path(__file__).resolve().parents[2] / "data" / "actuators" / "dmsp20_muscle.json"

_PARAMETERS: dict[str, tuple[Parameter, ...]] = {
    "tondu_lopez": (
        Parameter("a", "1", 0.0, 100.0, 16.0, "Tondu–Lopez braid factor a = 3/tan²α0"),
        Parameter("b", "1", 0.0, 100.0, 7.0, "Tondu–Lopez braid factor b = 1/sin²α0"),
        Parameter("f0", "N", -2000.0, 2000.0, 100.0, "constant force withheld by the membrane"),
        Parameter("fe", "N", 0.0, 5000.0, 300.0, "threshold force reached beyond ε_e"),
        Parameter("eps_e", "1", 1e-3, 0.3, 0.03, "contraction scale of the threshold term"),
    ),
    "polynomial": (
        Parameter("g0", "N/Pa", -1.0, 1.0, 2.5e-3, "pressure gain at ε = 0"),
        Parameter("g1", "N/Pa", -1.0, 1.0, -9e-3, "change of the pressure gain with ε"),
        Parameter("h0", "N", -1e5, 1e5, -100.0, "force offset, constant term"),
        Parameter("h1", "N", -1e6, 1e6, -5e3, "force offset, ε term"),
        Parameter("h2", "N", -1e7, 1e7, 3e4, "force offset, ε² term"),
        Parameter("h3", "N", -1e8, 1e8, -8e4, "force offset, ε³ term"),
    ),
}


def law_parameters(model: str) -> tuple[Parameter, ...]:
    """Parameters (names, units, bounds, nominals) of a muscle force-law form.

    Parameters
    ----------
    model
        ``"tondu_lopez"`` or ``"polynomial"``.

    Returns
    -------
    tuple of Parameter
        In the order of the coefficient vector.
    """
    if model not in _PARAMETERS:
        raise InputError(
            f"unknown muscle force-law model {model!r}; expected one of {list(MODELS)}"
        )
    return _PARAMETERS[model]


def muscle_force_expression(
    model: str,
    pressure: Sym | float,
    contraction: Sym | float,
    theta: Sym | np.ndarray,
    inner_radius: float | None = None,
) -> Sym:
    """Raw static force of one muscle (N), before ``max(0, ·)``; affine in ``pressure``.

    Parameters
    ----------
    model
        ``"tondu_lopez"`` or ``"polynomial"`` (see the module docstring for the forms).
    pressure
        Gauge pressure p (Pa).
    contraction
        ε = 1 − L/L0 (dimensionless).
    theta
        Coefficients in the order of :func:`law_parameters` (SI units).
    inner_radius
        r0 (m), needed by ``"tondu_lopez"``.

    Returns
    -------
    casadi expression
        The raw pulling force (N); negative where the muscle would be slack.
    """
    p, e = pressure, contraction
    if model == "tondu_lopez":
        if inner_radius is None or not inner_radius > 0:
            raise InputError(
                f"tondu_lopez needs a positive inner radius r0 (m), got {inner_radius}"
            )
        a, b, f0, fe, eps_e = (theta[i] for i in range(5))
        area = math.pi * inner_radius**2
        # Tondu & Lopez (2000) eq. 1 with k = 1, plus the membrane corrections f0, fe.
        return area * p * (a * (1 - e) ** 2 - b) - f0 - fe * (1 - ca.exp(-e / eps_e))
    if model == "polynomial":
        g0, g1, h0, h1, h2, h3 = (theta[i] for i in range(6))
        return p * (g0 + g1 * e) + h0 + h1 * e + h2 * e**2 + h3 * e**3
    raise InputError(f"unknown muscle force-law model {model!r}; expected one of {list(MODELS)}")


def _solve_affine(residual: ca.SX, unknown: ca.SX) -> ca.SX:
    """Root in ``unknown`` of a residual affine in it: −r(0) / (∂r/∂unknown)."""
    slope = ca.jacobian(residual, unknown)
    if ca.depends_on(slope, unknown):
        raise InputError("the force law is not affine in the input: no closed-form inverse")
    return -ca.substitute(residual, unknown, ca.SX.zeros(1)) / slope


@dataclass(frozen=True)
class MuscleForceLaw:
    """Static force law F(p, ε) of one fluidic muscle (see the module docstring).

    Parameters
    ----------
    model
        ``"tondu_lopez"`` or ``"polynomial"``.
    values
        Coefficients by name (SI units, see :func:`law_parameters`).
    rest_length
        Nominal length L0 (m); ε = 1 − L/L0.
    inner_radius
        Inner radius r0 (m) of the tube (``"tondu_lopez"``); DMSP-20: 0.010 m.
    contraction_range
        (ε_min, ε_max) over which the law was fitted (dimensionless); outside it the
        law extrapolates.
    source
        Where the coefficients come from (study, data file).
    """

    model: str
    values: Mapping[str, float]
    rest_length: float
    inner_radius: float | None = None
    contraction_range: tuple[float, float] = (0.0, 0.25)
    source: str = ""
    nrmse: float | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        names = [q.name for q in law_parameters(self.model)]
        given = set(self.values)
        if given != set(names):
            raise InputError(
                f"muscle law {self.model!r}: coefficients {sorted(given)} given, "
                f"expected exactly {names}"
            )
        for n in names:
            if not math.isfinite(float(self.values[n])):
                raise InputError(f"muscle law coefficient {n} = {self.values[n]} is not finite")
        if not (math.isfinite(self.rest_length) and self.rest_length > 0):
            raise InputError(f"rest_length {self.rest_length} m must be positive")
        if self.model == "tondu_lopez" and not (self.inner_radius and self.inner_radius > 0):
            raise InputError(f"tondu_lopez needs inner_radius > 0 (m), got {self.inner_radius}")
        lo, hi = self.contraction_range
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(
                f"contraction_range {self.contraction_range} must be (lo, hi), lo < hi"
            )
        object.__setattr__(self, "values", {n: float(self.values[n]) for n in names})

    def __hash__(self) -> int:
        return hash((self.model, tuple(self.values.items()), self.rest_length, self.inner_radius))

    # -- declarations --------------------------------------------------------------------
    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """Coefficients with units and bounds, in vector order."""
        return law_parameters(self.model)

    @property
    def theta(self) -> np.ndarray:
        """Coefficient vector (SI units) in the order of :attr:`parameters`."""
        return np.array([self.values[q.name] for q in self.parameters])

    # -- the law -------------------------------------------------------------------------
    def contraction(self, length: Sym | float) -> Sym | float:
        """Contraction ε = 1 − L/L0 (dimensionless) of a muscle of length ``length`` (m).

        Parameters
        ----------
        length
            Muscle length (m).
        """
        return 1 - length / self.rest_length

    def raw_force(self, pressure: Sym | float, contraction: Sym | float) -> Sym:
        """Raw law (N) before ``max(0, ·)``; affine in ``pressure`` (Pa).

        Parameters
        ----------
        pressure
            Gauge pressure (Pa).
        contraction
            Contraction ε = 1 − L/L0 (dimensionless).
        """
        return muscle_force_expression(
            self.model, pressure, contraction, self.theta, self.inner_radius
        )

    def force(self, pressure: Sym | float, contraction: Sym | float) -> Sym:
        """Pulling force (N, ≥ 0) at gauge pressure ``pressure`` (Pa) and contraction ε.

        Parameters
        ----------
        pressure
            Gauge pressure (Pa).
        contraction
            Contraction ε = 1 − L/L0 (dimensionless).
        """
        return ca.fmax(0, self.raw_force(pressure, contraction))

    @cached_property
    def _functions(self) -> dict[str, ca.Function]:
        p, e, f = ca.SX.sym("p"), ca.SX.sym("eps"), ca.SX.sym("F")
        raw = self.raw_force(p, e)
        gain = ca.jacobian(raw, p)  # ∂F/∂p (N/Pa); independent of p (affine law)
        return {
            "force": ca.Function("muscle_force", [p, e], [ca.fmax(0, raw)], ["p", "eps"], ["F"]),
            "gain": ca.Function("muscle_gain", [e], [gain], ["eps"], ["dF_dp"]),
            "pressure": ca.Function(
                "muscle_pressure", [f, e], [_solve_affine(raw - f, p)], ["F", "eps"], ["p"]
            ),
        }

    def evaluate(self, pressure: Any, contraction: Any) -> np.ndarray:
        """Numeric pulling force (N, ≥ 0), element-wise over broadcast arrays.

        Parameters
        ----------
        pressure
            Gauge pressure (Pa), scalar or array.
        contraction
            Contraction ε (dimensionless), scalar or array.
        """
        p, e = np.broadcast_arrays(np.asarray(pressure, float), np.asarray(contraction, float))
        fn = self._functions["force"].map(max(p.size, 1))
        return np.asarray(fn(p.ravel()[None, :], e.ravel()[None, :])).reshape(p.shape)

    def pressure_gain(self, contraction: Any) -> np.ndarray:
        """∂F/∂p (N/Pa) of the raw law at contraction ε, element-wise.

        Parameters
        ----------
        contraction
            Contraction ε = 1 − L/L0 (dimensionless).
        """
        e = np.asarray(contraction, float)
        fn = self._functions["gain"].map(max(e.size, 1))
        return np.asarray(fn(e.ravel()[None, :])).reshape(e.shape)

    def pressure_for(self, force: Any, contraction: Any, p_max: float | None = None) -> np.ndarray:
        """Gauge pressure (Pa) at which one muscle pulls ``force`` (N) at contraction ε.

        The exact inverse of the affine law (derived from its CasADi expression). It
        needs ∂F/∂p > 0, i.e. a contraction short of the muscle's maximum; within the
        fitted range this holds.

        Parameters
        ----------
        force
            Desired pulling force (N), scalar or array.
        contraction
            Contraction ε (dimensionless), scalar or array.
        p_max
            If given, the pressure is clipped to [0, p_max] (Pa): a force beyond the
            reach of the muscle gives the limit pressure.
        """
        f, e = np.broadcast_arrays(np.asarray(force, float), np.asarray(contraction, float))
        fn = self._functions["pressure"].map(max(f.size, 1))
        p = np.asarray(fn(f.ravel()[None, :], e.ravel()[None, :])).reshape(f.shape)
        return np.clip(p, 0.0, p_max) if p_max is not None else p

    # -- files ---------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (SI units), the layout of ``data/actuators/*.json``."""
        return {
            "model": self.model,
            "parameters": dict(self.values),
            "units": {q.name: q.unit for q in self.parameters},
            "rest_length": self.rest_length,
            "inner_radius": self.inner_radius,
            "contraction_range": list(self.contraction_range),
            "source": self.source,
            "nrmse": self.nrmse,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "") -> MuscleForceLaw:
        """Build a law from :meth:`to_dict`'s layout.

        Parameters
        ----------
        data
            Mapping with ``model``, ``parameters``, ``rest_length`` (m) and optionally
            ``inner_radius`` (m), ``contraction_range``, ``source``, ``nrmse``.
        source
            Name of the file the data came from, for error messages.
        """
        where = source or "muscle law"
        for key in ("model", "parameters", "rest_length"):
            if key not in data:
                raise InputError(f"missing key {key!r}", where)
        params = data["parameters"]
        if not isinstance(params, Mapping):
            raise InputError("key 'parameters' must be a table of name -> value", where)
        try:
            return cls(
                model=str(data["model"]),
                values={str(k): float(v) for k, v in params.items()},
                rest_length=float(data["rest_length"]),
                inner_radius=(
                    None if data.get("inner_radius") is None else float(data["inner_radius"])
                ),
                contraction_range=tuple(data.get("contraction_range", (0.0, 0.25))),  # type: ignore[arg-type]
                source=str(data.get("source", source)),
                nrmse=None if data.get("nrmse") is None else float(data["nrmse"]),
            )
        except InputError as err:
            raise InputError(str(err), where) from None
        except (TypeError, ValueError) as err:
            raise InputError(f"bad value: {err}", where) from None

    @classmethod
    def from_json(cls, path: str | Path) -> MuscleForceLaw:
        """Read a law written by :func:`workbench.identify.force_map.install_fit`.

        Parameters
        ----------
        path
            The JSON file (e.g. ``data/actuators/dmsp20_muscle.json``).
        """
        path = Path(path)
        if not path.is_file():
            raise InputError("muscle law file not found", str(path))
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise InputError(f"not valid JSON: {err}", str(path)) from None
        return cls.from_dict(data, str(path))


class MusclePair(ControlElement):
    """Two fluidic muscles pulling against each other across the seat (see module docstring).

    Parameters
    ----------
    law
        Static force law of one muscle (both muscles are equal). ``None`` reads the
        shipped DMSP-20-300 fit, :data:`DEFAULT_LAW_FILE`.
    values
        Parameter values by name (SI): ``tau`` (s), ``p0`` (Pa), ``eps_mount`` (1).
    max_pressure
        Upper valve pressure limit p_max (Pa, gauge); DMSP-20: 600 kPa.
    stroke
        Half stroke of the suspension (m) over which both muscles must stay within the
        law's fitted contraction range; it sets the bounds of ``eps_mount``.

    Attributes
    ----------
    states
        ``("p1", "p2")``: muscle pressures (Pa).
    inputs
        ``p1c, p2c``: valve pressure commands (Pa) in [0, max_pressure].
    parameters
        ``tau`` (s, pressure time constant), ``p0`` (Pa, co-contraction bias,
        ≤ max_pressure/2), ``eps_mount`` (1, contraction of both muscles at x = 0).
    """

    name = "muscle_pair"
    kind = "actuator"

    def __init__(
        self,
        law: MuscleForceLaw | None = None,
        values: dict[str, float] | None = None,
        *,
        max_pressure: float = 600e3,
        stroke: float = 0.025,
    ) -> None:
        self.law = law if law is not None else MuscleForceLaw.from_json(DEFAULT_LAW_FILE)
        if not (math.isfinite(max_pressure) and max_pressure > 0):
            raise InputError(f"max_pressure {max_pressure} Pa must be positive")
        if not (math.isfinite(stroke) and stroke >= 0):
            raise InputError(f"stroke {stroke} m must be non-negative")
        self.max_pressure = float(max_pressure)
        self.stroke = float(stroke)
        lo, hi = self.law.contraction_range
        span = self.stroke / self.law.rest_length
        self._mount_bounds = (lo + span, hi - span)
        if not self._mount_bounds[0] < self._mount_bounds[1]:
            raise InputError(
                f"stroke ±{stroke} m moves the muscles (L0 = {self.law.rest_length} m) beyond "
                f"the fitted contraction range {self.law.contraction_range} at every mount"
            )
        super().__init__(values)
        self._check_values(self.parameter_vector())

    # -- declarations --------------------------------------------------------------------
    @property
    def states(self) -> tuple[str, ...]:
        """Muscle pressures p1, p2 (Pa)."""
        return ("p1", "p2")

    @property
    def inputs(self) -> tuple[InputChannel, ...]:
        """Valve pressure commands (Pa, gauge) in [0, p_max]."""
        return (
            InputChannel("p1c", "Pa", 0.0, self.max_pressure),
            InputChannel("p2c", "Pa", 0.0, self.max_pressure),
        )

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """``tau`` (s), ``p0`` (Pa), ``eps_mount`` (1)."""
        lo, hi = self._mount_bounds
        return (
            # docs/science.md §4: valve-to-muscle pressure dynamics of 10–50 ms.
            Parameter("tau", "s", 0.010, 0.050, 0.030, "pressure time constant"),
            Parameter(
                "p0", "Pa", 0.0, self.max_pressure / 2, self.max_pressure / 2, "co-contraction bias"
            ),
            Parameter("eps_mount", "1", lo, hi, 0.5 * (lo + hi), "contraction of both at x = 0"),
        )

    def _check_values(self, p: np.ndarray) -> None:
        unknown = set(self.values) - set(self.parameter_names)
        if unknown:  # checked here too: base.ControlElement.__init__ lets them through
            raise InputError(
                f"unknown parameter(s) {sorted(unknown)} for model {self.name!r}; "
                f"expected some of {list(self.parameter_names)}"
            )
        tau, p0, em = (float(v) for v in p)
        if not tau > 0:
            raise InputError(f"muscle_pair: tau = {tau} s must be positive")
        if not 0 <= p0 <= self.max_pressure / 2:
            raise InputError(
                f"muscle_pair: p0 = {p0} Pa must lie in [0, max_pressure/2 = "
                f"{self.max_pressure / 2}] (co-contraction around the bias, see the docs)"
            )
        lo, hi = self._mount_bounds
        if not lo <= em <= hi:
            raise InputError(
                f"muscle_pair: eps_mount = {em} must lie in [{lo:.4f}, {hi:.4f}] so that both "
                f"muscles stay in the fitted contraction range over a ±{self.stroke} m stroke"
            )

    # -- geometry ------------------------------------------------------------------------
    def contractions(self, x: Sym | float, eps_mount: Sym | float) -> tuple[Sym, Sym]:
        """Contractions (ε1, ε2) of the two muscles at stroke ``x`` (m).

        Parameters
        ----------
        x
            Stroke q1 − qs (m); positive lengthens muscle 1.
        eps_mount
            Contraction of both muscles at x = 0 (dimensionless).
        """
        L0 = self.law.rest_length
        return eps_mount - x / L0, eps_mount + x / L0

    def mount_length(self, eps_mount: float | None = None) -> float:
        """Length L_mount = L0 (1 − ε_mount) of both muscles at x = 0 (m).

        Parameters
        ----------
        eps_mount
            Contraction of each muscle at mid stroke (dimensionless).
        """
        em = self.parameter_vector()[2] if eps_mount is None else eps_mount
        return float(self.law.rest_length * (1 - em))

    # -- model ---------------------------------------------------------------------------
    def initial_state(self, x0: float, v0: float, u0: np.ndarray, p: Sym | np.ndarray) -> Sym:
        """Pressures at rest at the first command: p_i(0) = p_ic(0) (Pa).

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
        return ca.vertcat(u0[0], u0[1])

    def dynamics(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """First-order pressure dynamics dp_i/dt = (p_ic − p_i)/τ (Pa/s).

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
        return (ca.vertcat(u[0], u[1]) - ca.vertcat(s[0], s[1])) / p[0]

    def force(self, s: Sym, u: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Element force F(p1, ε1) − F(p2, ε2) (N, tension positive) at the actual pressures.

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
        e1, e2 = self.contractions(x, p[2])
        return self.law.force(s[0], e1) - self.law.force(s[1], e2)

    @cached_property
    def _inverse_function(self) -> ca.Function:
        """Δp(F, x, p0, ε_mount) of the co-contraction, from the law's expression."""
        f, x, p0, em, dp = (ca.SX.sym(n) for n in ("F", "x", "p0", "eps_mount", "dp"))
        e1, e2 = self.contractions(x, em)
        g1 = self.law.raw_force(p0 + dp, e1)  # raw pull of muscle 1, rises with Δp
        g2 = self.law.raw_force(p0 - dp, e2)  # raw pull of muscle 2, falls with Δp
        both = _solve_affine(g1 - g2 - f, dp)  # both muscles taut
        only1 = _solve_affine(g1 - f, dp)  # muscle 2 slack
        only2 = _solve_affine(-g2 - f, dp)  # muscle 1 slack
        b1 = _solve_affine(g1, dp)  # muscle 1 taut for Δp > b1
        b2 = _solve_affine(g2, dp)  # muscle 2 slack for Δp > b2

        def net(d: ca.SX) -> ca.SX:
            return ca.fmax(0, ca.substitute(g1, dp, d)) - ca.fmax(0, ca.substitute(g2, dp, d))

        lo, hi = ca.fmin(b1, b2), ca.fmax(b1, b2)
        # Between the kinks: both taut (b1 < b2), or both slack (net 0: take Δp nearest 0).
        middle = ca.if_else(b1 <= b2, both, ca.fmin(ca.fmax(0, lo), hi))
        sol = ca.if_else(f <= net(lo), only2, ca.if_else(f >= net(hi), only1, middle))
        return ca.Function(
            "muscle_pair_dp", [f, x, p0, em], [sol], ["F", "x", "p0", "eps_mount"], ["dp"]
        )

    def pressure_difference(
        self, f_desired: Sym | float, x: Sym | float, p: Sym | np.ndarray
    ) -> Sym:
        """Co-contraction Δp (Pa) that gives the element force ``f_desired`` (N) at stroke x (m).

        Parameters
        ----------
        f_desired
            Desired element force (N, tension positive).
        x
            Stroke (m).
        p
            Parameter vector ``[tau, p0, eps_mount]``.
        """
        return self._inverse_function(f_desired, x, p[1], p[2])

    def inverse(self, f_desired: Sym, s: Sym, x: Sym, v: Sym, p: Sym) -> Sym:
        """Pressure commands [p0 + Δp, p0 − Δp] (Pa) before saturation (static law).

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
        dp = self.pressure_difference(f_desired, x, p)
        return ca.vertcat(p[1] + dp, p[1] - dp)

    # -- analysis ------------------------------------------------------------------------
    def force_range(self, x: float, p: np.ndarray | None = None) -> tuple[float, float]:
        """Least and greatest element force (N) reachable at stroke ``x`` (m), at rest.

        Parameters
        ----------
        x
            Stroke (m).
        p
            Parameter vector; defaults to :meth:`parameter_vector`.
        """
        p = self.parameter_vector() if p is None else np.asarray(p, float)
        e1, e2 = self.contractions(x, p[2])
        pm = self.max_pressure
        f = self.law.evaluate
        return (
            float(f(0.0, e1) - f(pm, e2)),
            float(f(pm, e1) - f(0.0, e2)),
        )

    def pressure_to_force(self, x: float = 0.0, p: np.ndarray | None = None) -> control.StateSpace:
        """Small-signal model from the co-contraction command Δp (Pa) to the element force (N).

        Linearised with CasADi derivatives of :meth:`dynamics` and :meth:`force` at rest
        at stroke ``x`` with p1 = p2 = p0 (paper Fig. 6: a first-order lag whose
        half-power bandwidth is 1/(2π τ); its gain is the sum of the taut muscles'
        ∂F/∂p, so it drops where a muscle is slack at the operating point).

        Parameters
        ----------
        x
            Stroke of the operating point (m).
        p
            Parameter vector; defaults to :meth:`parameter_vector`.

        Returns
        -------
        control.StateSpace
            Input Δp (Pa), output element force (N), states p1, p2 (Pa).
        """
        p = self.parameter_vector() if p is None else np.asarray(p, float)
        s, u, dp = ca.SX.sym("s", 2), ca.SX.sym("u", 2), ca.SX.sym("dp")
        xs, vs = ca.SX.sym("x"), ca.SX.sym("v")
        ucc = ca.vertcat(p[1] + dp, p[1] - dp)
        ds = ca.substitute(self.dynamics(s, u, xs, vs, ca.DM(p)), u, ucc)
        fo = ca.substitute(self.force(s, u, xs, vs, ca.DM(p)), u, ucc)
        jac = ca.Function(
            "lin",
            [s, dp, xs, vs],
            [ca.jacobian(ds, s), ca.jacobian(ds, dp), ca.jacobian(fo, s), ca.jacobian(fo, dp)],
        )
        A, B, C, D = (np.array(m, dtype=float) for m in jac([p[1], p[1]], 0.0, x, 0.0))
        return control.ss(A, B, C, D, inputs=["dp"], outputs=["force"], states=["p1", "p2"])
