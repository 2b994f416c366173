"""The workbench's control policy as one fixed-step function (:class:`DigitalController`)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import scipy.signal
from scipy.integrate import solve_ivp

from workbench.actuators.base import ControlElement
from workbench.closed_loop import Simulation, rk4_step
from workbench.controller import ControlStrategy, PrimaryController, VelocitySensor
from workbench.controller_structure import ControllerStructure
from workbench.errors import InputError
from workbench.timing import split_delay

#: The export rate must be at least this many times the element's force bandwidth
#: (a digital loop sampling its actuator's dynamics at ten samples a period or more).
RATE_FACTOR = 10.0
#: h·|λ|max per RK4 sub-step of the observer, the rule of
#: :meth:`workbench.closed_loop.ClosedLoop.default_substeps` (RK4 is stable to ≈ 2.8).
RK4_ACCURACY = 0.5
#: More observer sub-steps than this per sample is too costly for a real-time step:
#: the rate is refused (raise it, or lower the observer's velocity range).
MAX_OBSERVER_SUBSTEPS = 256
#: Default stroke-velocity range over which the observer resolves the element's
#: dynamics, m/s (the AT1x closed loops stay below 0.05 m/s).
DEFAULT_VELOCITY_MAX = 0.3
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Signal:
    """One input or output of the exported step.

    Parameters
    ----------
    name
        C-friendly name, e.g. ``"deflection"``.
    unit
        SI unit, e.g. ``"m"``.
    description
        What it is, in the field's words.
    lower, upper
        Limits (commands only: the saturation), same unit; ``None`` for measurements.
    """

    name: str
    unit: str
    description: str
    lower: float | None = None
    upper: float | None = None


def _symbolic_command(
    strategy: ControlStrategy,
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX]:
    el = strategy.element
    fa = ca.SX.sym("fa")
    s = ca.SX.sym("s", len(el.states))
    x = ca.SX.sym("x")
    v = ca.SX.sym("v")
    return strategy.command(fa, s, x, v), fa, s, x, v


def element_rate(
    element: ControlElement,
    parameters: np.ndarray,
    velocity_max: float = DEFAULT_VELOCITY_MAX,
    duration: float = 0.05,
) -> float:
    """Fastest rate of the element's own dynamics, rad/s (1/s).

    The element's ``fastest_rate(p)`` where it states one; otherwise a probe: from
    :meth:`~ControlElement.initial_state`, the element slides at ±``velocity_max`` with
    each input held at its lower and at its upper limit for ``duration`` (integrated
    by scipy's LSODA, which handles the stiff hysteresis), and the largest modulus of
    an eigenvalue of ∂(ds/dt)/∂s along those slides is returned. For the Bouc–Wen
    damper this is close to the saturated hysteresis rate κ |ẋ − ẏ| (1.8e4 1/s at
    0.3 m/s and 0 A for the published UTFSM fit); for linear lags it is 1/τ.

    Parameters
    ----------
    element
        The control element.
    parameters
        Its parameter vector (SI).
    velocity_max
        Largest stroke velocity the rate must cover, m/s.
    duration
        Length of each probing slide, s.
    """
    stated = element.fastest_rate(parameters)
    if stated is not None:
        return float(stated)
    ns = len(element.states)
    if ns == 0:
        return 0.0
    fns = element.functions()
    dyn = fns["dynamics"]
    s = ca.SX.sym("s", ns)
    u = ca.SX.sym("u", len(element.inputs))
    x = ca.SX.sym("x")
    v = ca.SX.sym("v")
    p = ca.DM(parameters)
    jac = ca.Function("state_jacobian", [s, u, x, v], [ca.jacobian(dyn(s, u, x, v, p), s)])
    lo, hi = element.input_bounds()
    rate = 0.0
    for u0 in (lo, hi):
        for vel in (velocity_max, -velocity_max):
            s0 = np.asarray(ca.DM(element.initial_state(0.0, vel, u0, parameters))).ravel()

            def rhs(t: float, st: np.ndarray, u0=u0, vel=vel) -> np.ndarray:
                return np.asarray(dyn(st, u0, vel * t, vel, p)).ravel()

            sol = solve_ivp(
                rhs,
                (0.0, duration),
                s0,
                method="LSODA",
                rtol=1e-6,
                atol=1e-12,
                t_eval=np.linspace(0.0, duration, 201),
            )
            for t, st in zip(sol.t, sol.y.T, strict=True):
                J = np.asarray(jac(st, u0, vel * t, vel))
                rate = max(rate, float(np.abs(np.linalg.eigvals(J)).max()))
    return rate


def minimum_rate(bandwidth_hz: float) -> float:
    """Lowest export rate for an element of force bandwidth ``bandwidth_hz`` (Hz): Hz.

    :data:`RATE_FACTOR` samples per period of the bandwidth. An observer needs, in
    addition, no more than :data:`MAX_OBSERVER_SUBSTEPS` sub-steps a sample
    (checked by :class:`DigitalController`).

    Parameters
    ----------
    bandwidth_hz
        The element's force bandwidth, Hz.

    Returns
    -------
    float
        The lowest export rate, Hz.
    """
    return RATE_FACTOR * float(bandwidth_hz)


class DigitalController:
    """The workbench's control policy as one fixed-step function at a fixed rate.

    ``step(state, meas) -> (next, cmd, force_desired)``: the controller memory
    ``state`` (column, :attr:`state_names`), the measurements of this sample ``meas``
    (:attr:`measurements`), the command to send ``cmd`` (:attr:`commands`) and the
    desired force on mass 1 ``force_desired`` (N, eq. 4.14). See the module docstring
    for what it computes.

    Parameters
    ----------
    element
        The control element.
    parameters
        Its parameter vector (SI).
    sensor
        How q̇1 is measured.
    gains
        (k1 N/m, k2 N s/m) of eq. 4.14; for another ``structure`` its parameters in its
        ``parameter_names`` order.
    rate_hz
        The fixed sample rate, Hz.
    bandwidth_hz
        The element's force bandwidth, Hz (the rate must be :func:`minimum_rate`).
    velocity_max
        Stroke-velocity range the observer resolves, m/s (elements with an observer).
    name
        Name of the CasADi function (a C identifier).
    delay_s
        The dead time between measurement and command that the design's margins assume
        (``[loop] delay``), s: stated in the header and README, not added by the step.
    structure
        The signals fed back and their filters (default eq. 4.14): the filters' states
        are the step's (``filter_<signal>[_j]``), updated each sample as the closed
        loop's controller updates them (:mod:`workbench.controller_structure`).
    """

    def __init__(
        self,
        element: ControlElement,
        parameters: np.ndarray,
        sensor: VelocitySensor,
        gains: tuple[float, float],
        rate_hz: float,
        bandwidth_hz: float,
        velocity_max: float = DEFAULT_VELOCITY_MAX,
        name: str = "controller_step",
        delay_s: float = 0.0,
        structure: ControllerStructure | None = None,
    ) -> None:
        self.structure = structure if structure is not None else ControllerStructure()
        names = self.structure.parameter_names
        if len(gains) != len(names):
            raise InputError(f"{len(gains)} parameter value(s) for a controller of {list(names)}")
        theta = tuple(float(g) for g in gains)
        if not all(math.isfinite(g) for g in theta):
            if self.structure.is_default:
                raise InputError(f"gains k1 = {theta[0]} N/m, k2 = {theta[1]} N s/m must be finite")
            raise InputError(f"parameters {dict(zip(names, theta, strict=True))} must be finite")
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise InputError(f"export rate {rate_hz} Hz must be a positive number")
        if not (math.isfinite(velocity_max) and velocity_max > 0):
            raise InputError(f"observer velocity range {velocity_max} m/s must be positive")
        f_min = minimum_rate(bandwidth_hz)
        if rate_hz < f_min:
            raise InputError(
                f"export rate {rate_hz:g} Hz is too low for the element {element.name!r} "
                f"(force bandwidth {bandwidth_hz:.3g} Hz): expected at least {f_min:.3g} Hz "
                f"({RATE_FACTOR:g} x the bandwidth)"
            )
        if not _IDENT.match(name):
            raise InputError(f"function name {name!r} is not a C identifier")
        self.element = element
        self.parameters = np.asarray(parameters, dtype=float)
        self.sensor = sensor
        self.gains = theta
        self.rate_hz = float(rate_hz)
        self.h = 1.0 / self.rate_hz
        self.delay_s = float(delay_s)
        self.bandwidth_hz = float(bandwidth_hz)
        self.velocity_max = float(velocity_max)
        self.strategy = ControlStrategy(element, self.parameters)
        u_sym, _, s_sym, _, v_sym = _symbolic_command(self.strategy)
        ns = len(element.states)
        #: The command depends on the element state: the step runs an observer.
        self.has_observer = ns > 0 and bool(ca.depends_on(u_sym, s_sym))
        needs_v = bool(ca.depends_on(u_sym, v_sym))
        self.observer_rate = 0.0
        self.observer_substeps = 0
        if self.has_observer:
            dyn = element.dynamics(
                s_sym, ca.SX.sym("u", len(element.inputs)), ca.SX.sym("x"), v_sym, self.parameters
            )
            needs_v = needs_v or bool(ca.depends_on(dyn, v_sym))
            self.observer_rate = element_rate(element, self.parameters, self.velocity_max)
            self.observer_substeps = max(1, math.ceil(self.h * self.observer_rate / RK4_ACCURACY))
            if self.observer_substeps > MAX_OBSERVER_SUBSTEPS:
                f_obs = self.observer_rate / (RK4_ACCURACY * MAX_OBSERVER_SUBSTEPS)
                raise InputError(
                    f"export rate {rate_hz:g} Hz is too low for the observer of "
                    f"{element.name!r}: its dynamics reach {self.observer_rate:.3g} 1/s up to "
                    f"{velocity_max:g} m/s, which needs {self.observer_substeps} RK4 sub-steps "
                    f"a sample (at most {MAX_OBSERVER_SUBSTEPS}); expected at least "
                    f"{f_obs:.3g} Hz"
                )
        self.needs_velocity = needs_v
        self.sensor_matrices = self._sensor_matrices()
        self.measurements = self._measurement_signals()
        self.commands = tuple(
            Signal(c.name, c.unit, f"command input {c.name} of {element.name}", c.lower, c.upper)
            for c in element.inputs
        )
        self.state_names = self._state_names()
        self.name = name
        self.step = self._build()
        self._runs: dict[int, ca.Function] = {}

    # -- layout -----------------------------------------------------------------------
    def _sensor_matrices(self) -> tuple[float, float, float, float] | None:
        if self.sensor.kind == "ideal":
            return None
        wc = 2 * math.pi * self.sensor.highpass_hz
        # dv/dt = −ω_c v + q̈1, v = q̇1_meas; exact for a piecewise-linear q̈1 (FOH).
        ad, bd, cd, dd, _ = scipy.signal.cont2discrete(
            (np.array([[-wc]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]])),
            self.h,
            method="foh",
        )
        return float(ad[0, 0]), float(bd[0, 0]), float(cd[0, 0]), float(dd[0, 0])

    def _measurement_signals(self) -> tuple[Signal, ...]:
        sig = [Signal("deflection", "m", "suspension deflection q1 - qs (stroke)")]
        acc = Signal("seat_acceleration", "m/s^2", "acceleration of the seat (mass 1), q1''")
        if self.sensor.kind == "ideal":
            sig.append(Signal("seat_velocity", "m/s", "velocity of the seat (mass 1), dq1/dt"))
        else:
            sig.append(acc)
        if self.needs_velocity or self.structure.uses("relative_velocity"):
            sig.append(
                Signal("relative_velocity", "m/s", "stroke velocity dq1/dt - dqs/dt (measured)")
            )
        if self.structure.uses("seat_acceleration") and acc not in sig:
            sig.append(acc)
        if self.structure.uses("base_acceleration"):
            sig.append(Signal("base_acceleration", "m/s^2", "acceleration of the seat base, qs''"))
        return tuple(sig)

    @property
    def n_filter(self) -> int:
        """States of the controller's signal filters (0 for eq. 4.14)."""
        return self.structure.n_states

    def _state_names(self) -> tuple[str, ...]:
        names: list[str] = []
        if self.sensor_matrices is not None:
            names.append("sensor_filter")
        for signal, order in self.structure.filters:
            names += (
                [f"filter_{signal}"] if order == 1 else [f"filter_{signal}_{j}" for j in (0, 1)]
            )
        comp = self.structure.compensator
        if comp is not None:
            names += [f"compensator_{j}" for j in range(comp.order)]
        if self.has_observer:
            names.append("observer_started")
            names += [f"observer_{n}" for n in self.element.states]
            names += ["previous_deflection", "previous_relative_velocity"]
            for j in range(1, self.n_previous + 1):
                tag = "previous" if j == 1 else f"previous{j}"
                names += [f"{tag}_{c.name}" for c in self.element.inputs]
        return tuple(names)

    @property
    def n_previous(self) -> int:
        """Past commands the observer remembers: the element receives the command sent
        ``delay_s`` earlier, so over the last sample it saw u_{k−m−1} (and u_{k−m−2} up to
        the delay's fraction δ of the sample), with ``delay_s = m h + δ``."""
        m, frac = split_delay(self.delay_s, self.h)
        return m + 1 + (1 if frac > 0 else 0)

    @property
    def n_state(self) -> int:
        """Size of the controller memory."""
        return len(self.state_names)

    def initial_state(self) -> np.ndarray:
        """Controller memory before the first sample (filter zero, observer not started)."""
        x0 = np.zeros(self.n_state)
        if self.has_observer:
            lo, _ = self.element.input_bounds()
            x0[-len(lo) * self.n_previous :] = np.tile(lo, self.n_previous)
        return x0

    # -- the step -----------------------------------------------------------------------
    def _build(self) -> ca.Function:
        """The step: SX throughout; with an observer, an MX composition whose RK4
        sub-steps are one ``mapaccum`` (a loop in the generated C, not unrolled)."""
        el = self.element
        ns = len(el.states)
        measure = self._measure_function()
        # The element strategy: inverse, rule, saturation (docs/science.md §4).
        fd, s, x, v = ca.SX.sym("fa"), ca.SX.sym("s", ns), ca.SX.sym("x"), ca.SX.sym("v")
        command = ca.Function(
            "command", [fd, s, x, v], ca.cse([self.strategy.command(fd, s, x, v)])
        )
        if not self.has_observer:
            n_meas = len(self.measurements)
            n_sensor = int(self.sensor_matrices is not None) + self.n_filter
            state = ca.SX.sym("state", self.n_state)
            meas = ca.SX.sym("meas", n_meas)
            f_a, nxt = measure(state[:n_sensor], meas)
            vel = meas[self._index("relative_velocity")] if self.needs_velocity else 0
            u = command(f_a, ca.SX.zeros(ns), meas[0], vel)
            return ca.Function(
                self.name,
                [state, meas],
                ca.cse([nxt, u, f_a]),
                ["state", "meas"],
                ["next", "cmd", "force_desired"],
            )
        return self._observer_step(measure, command)

    def _index(self, name: str) -> int:
        """Index of a measurement by name."""
        return [s.name for s in self.measurements].index(name)

    def _measure_function(self) -> ca.Function:
        """Measurement processing and K y (eq. 4.14; another structure's signals through
        its filters), as one SX function of (sensor and filter states, measurements)."""
        n_meas, n_sensor = len(self.measurements), int(self.sensor_matrices is not None)
        w = ca.SX.sym("sensor_state", n_sensor + self.n_filter)
        m = ca.SX.sym("meas", n_meas)
        if self.sensor_matrices is None:
            v_meas, w_next = m[1], ca.SX(0, 1)
        else:
            ad, bd, cd, dd = self.sensor_matrices
            v_meas = cd * w[0] + dd * m[1]  # FOH, state-shifted: output from this sample
            w_next = ad * w[0] + bd * m[1]
        if self.structure.is_default:
            fa = PrimaryController().force(ca.vertcat(m[0], v_meas), ca.DM(self.gains))
            return ca.Function("measure", [w, m], [fa, w_next])
        values = {"deflection": m[0], "seat_velocity": v_meas}
        for name in ("relative_velocity", "seat_acceleration", "base_acceleration"):
            if self.structure.uses(name):
                values[name] = m[self._index(name)]
        fa, z_next = self.structure.command_force(values, w[n_sensor:], ca.DM(self.gains), self.h)
        return ca.Function("measure", [w, m], [fa, ca.vertcat(w_next, z_next)])

    def _observer_pieces(self) -> tuple[list[tuple[float, int]], list[ca.Function]]:
        """The sample's pieces (fraction, RK4 sub-steps) and each piece's observer run."""
        el = self.element
        ns, nu = len(el.states), len(el.inputs)
        # Observer: RK4 steps from W_j to W_{j+1} (stroke, velocity), the command the element
        # received held: with the delay m h + δ, u_{k−m−2} on [0, δ] and u_{k−m−1} on [δ, h].
        pd = ca.DM(self.parameters)
        z, uh = ca.SX.sym("s", ns), ca.SX.sym("u", nu)
        wa, wc = ca.SX.sym("wa", 2), ca.SX.sym("wc", 2)
        n_sub = self.observer_substeps
        _, delta = split_delay(self.delay_s, self.h)
        f = delta / self.h
        pieces = (
            [
                (f, max(1, math.ceil(n_sub * f - 1e-9))),
                (1 - f, max(1, math.ceil(n_sub * (1 - f) - 1e-9))),
            ]
            if delta > 0
            else [(1.0, n_sub)]
        )

        def observer(length: float, count: int, tag: str):
            z_next = rk4_step(
                lambda zz, ww: el.dynamics(zz, uh, ww[0], ww[1], pd),
                z,
                wa,
                wc,
                self.h * length / count,
                1,
            )
            sub = ca.Function(f"observer_substep{tag}", [z, uh, wa, wc], ca.cse([z_next]))
            return sub.mapaccum(f"observer{tag}", count)

        observers = [observer(length, count, str(j)) for j, (length, count) in enumerate(pieces)]
        return pieces, observers

    def _observer_step(self, measure: ca.Function, command: ca.Function) -> ca.Function:
        """The step of an element whose command needs its state: observer, then command."""
        el = self.element
        ns, nu = len(el.states), len(el.inputs)
        n_meas = len(self.measurements)
        n_sensor = int(self.sensor_matrices is not None) + self.n_filter
        pieces, observers = self._observer_pieces()
        m_d, delta = split_delay(self.delay_s, self.h)
        x, v = ca.SX.sym("x"), ca.SX.sym("v")
        lo, _ = el.input_bounds()
        start = ca.Function(
            "observer_start", [x, v], [ca.vertcat(el.initial_state(x, v, lo, self.parameters))]
        )
        state = ca.MX.sym("state", self.n_state)
        meas = ca.MX.sym("meas", n_meas)
        f_a, nxt = measure(state[:n_sensor], meas)
        i = n_sensor
        started = state[i]
        s_prev = state[i + 1 : i + 1 + ns]
        w0 = state[i + 1 + ns : i + 3 + ns]  # previous deflection, relative velocity
        j0 = i + 3 + ns
        prev = [state[j0 + nu * j : j0 + nu * (j + 1)] for j in range(self.n_previous)]
        received = [prev[m_d + 1], prev[m_d]] if delta > 0 else [prev[m_d]]  # u_{k-1-j}
        vel = meas[self._index("relative_velocity")] if self.needs_velocity else ca.MX(0)
        w1 = ca.vertcat(meas[0], vel)
        s_obs, t0 = s_prev, 0.0
        for run, (length, count), u_el in zip(observers, pieces, received, strict=True):
            frac = ca.DM(np.linspace(t0, t0 + length, count + 1)).T
            W = ca.repmat(w0, 1, count + 1) + (w1 - w0) @ frac  # linear within the sample
            s_obs = run(s_obs, ca.repmat(u_el, 1, count), W[:, :count], W[:, 1:])[:, -1]
            t0 += length
        s_now = ca.if_else(started > 0.5, s_obs, start(meas[0], vel))
        u = command(f_a, s_now, meas[0], vel)
        next_state = ca.vertcat(nxt, ca.MX(1), s_now, w1, u, *prev[:-1])
        return ca.Function(
            self.name,
            [state, meas],
            [next_state, u, f_a],
            ["state", "meas"],
            ["next", "cmd", "force_desired"],
        )

    # -- running in Python (CasADi) -----------------------------------------------------
    def run(self, measurements: np.ndarray, return_states: bool = False) -> tuple[np.ndarray, ...]:
        """The policy over a record, evaluated by CasADi (one ``mapaccum``, no JIT).

        Parameters
        ----------
        measurements
            One row per sample, columns :attr:`measurements` (SI units).
        return_states
            Also return the controller memory after each sample.

        Returns
        -------
        commands, force_desired[, states]
            One row per sample: the commands (columns :attr:`commands`, their units);
            the desired force on mass 1, N; and with ``return_states`` the memory after
            the sample (columns :attr:`state_names`).
        """
        meas = self._check_measurements(measurements)
        n = meas.shape[0]
        if n not in self._runs:
            self._runs[n] = self.step.mapaccum(f"{self.name}_run", n, [0], [0])
        states, cmd, fa = self._runs[n](self.initial_state(), meas.T)
        out = (np.asarray(cmd).T.reshape(n, -1), np.asarray(fa).ravel())
        if return_states:
            out += (np.asarray(states).T.reshape(n, -1),)
        return out

    def _check_measurements(self, measurements: np.ndarray) -> np.ndarray:
        meas = np.atleast_2d(np.asarray(measurements, dtype=float))
        if meas.ndim != 2 or meas.shape[1] != len(self.measurements) or meas.shape[0] == 0:
            raise InputError(
                f"measurements of shape {np.shape(measurements)}: expected (samples, "
                f"{len(self.measurements)}) with columns {[s.name for s in self.measurements]}"
            )
        return meas

    def measurements_from(self, sim: Simulation) -> np.ndarray:
        """The measurements of this controller taken from a simulated record.

        Parameters
        ----------
        sim
            A closed-loop simulation at this controller's rate.

        Returns
        -------
        numpy.ndarray
            One row per sample: q1 − qs (m), q̇1 (m/s) or q̈1 (m/s²), and q̇1 − q̇s (m/s)
            where the controller takes it.
        """
        if abs(sim.fs - self.rate_hz) > 1e-9 * self.rate_hz:
            raise InputError(
                f"the record is sampled at {sim.fs:g} Hz, the controller runs at "
                f"{self.rate_hz:g} Hz"
            )
        by_name = {
            "deflection": sim.deflection,
            "seat_velocity": sim.q1_dot,
            "seat_acceleration": sim.seat_acc,
            "relative_velocity": sim.q1_dot - sim.qs_dot,
            "base_acceleration": sim.base_acc,
        }
        return np.column_stack([by_name[s.name] for s in self.measurements])

    def _gains_json(self) -> dict[str, float]:
        return _gains_json_of(self)

    def describe(self) -> dict[str, Any]:
        """What the step computes, as plain data (SI units)."""
        lo, hi = self.element.input_bounds()
        return {
            "rate_hz": self.rate_hz,
            "period_s": self.h,
            "delay_s": self.delay_s,
            "gains": self._gains_json(),
            "controller": self.structure.describe()
            | {"filters_discretisation": "zero-order hold at the rate, read after the update"},
            "sensor": {
                "kind": self.sensor.kind,
                "highpass_hz": self.sensor.highpass_hz if self.sensor_matrices else None,
                "discretisation": "exact, first-order hold" if self.sensor_matrices else None,
                "matrices_A_B_C_D": list(self.sensor_matrices) if self.sensor_matrices else None,
            },
            "element": {
                "model": self.element.name,
                "kind": self.element.kind,
                "parameters": dict(
                    zip(self.element.parameter_names, map(float, self.parameters), strict=True)
                ),
                "states": list(self.element.states),
                "bandwidth_hz": self.bandwidth_hz,
            },
            "observer": {
                "used": self.has_observer,
                "scheme": "RK4, stroke and velocity interpolated linearly, command held"
                if self.has_observer
                else None,
                "substeps": self.observer_substeps,
                "fastest_rate_per_s": self.observer_rate,
                "velocity_max_m_per_s": self.velocity_max if self.has_observer else None,
            },
            "measurements": [_signal_json(s) for s in self.measurements],
            "commands": [_signal_json(s) for s in self.commands],
            "command_limits": {
                c.name: [float(a), float(b)]
                for c, a, b in zip(self.element.inputs, lo, hi, strict=True)
            },
            "state": list(self.state_names),
            "minimum_rate_hz": minimum_rate(self.bandwidth_hz),
        }


def _gains_json_of(ctrl: DigitalController) -> dict[str, float]:
    """The controller's parameters for ``describe``: eq. 4.14's keys for the default."""
    if ctrl.structure.is_default:
        return {"k1_N_per_m": ctrl.gains[0], "k2_N_s_per_m": ctrl.gains[1]}
    return dict(zip(ctrl.structure.parameter_names, ctrl.gains, strict=True))


def _signal_json(s: Signal) -> dict[str, Any]:
    out: dict[str, Any] = {"name": s.name, "unit": s.unit, "description": s.description}
    if s.lower is not None:
        out |= {"lower": s.lower, "upper": s.upper}
    return out


def digital_controller(
    design: Any,
    system: str,
    gains: tuple[float, float],
    rate_hz: float | None = None,
    velocity_max: float = DEFAULT_VELOCITY_MAX,
    name: str = "controller_step",
) -> DigitalController:
    """The policy of a design's controlled system at a fixed rate.

    Parameters
    ----------
    design
        A :class:`workbench.studies.Design`.
    system
        ``"semi-active"``, ``"active"`` or ``"ideal"``.
    gains
        (k1 N/m, k2 N s/m); for another controller structure of the system its
        parameters in its ``parameter_names`` order.
    rate_hz
        Sample rate, Hz; default the design's controller rate (``[loop] rate``), the only
        one accepted: the margins of the design's points hold at that rate.
    velocity_max
        Observer velocity range, m/s.
    name
        Name of the step function (a C identifier).
    """
    if system == "passive":
        raise InputError(
            "the passive seat has no controller to export: --system must be semi-active, "
            "active or ideal"
        )
    spec = design.system(system)
    el = spec.element
    timing = design.timing
    if rate_hz is not None and abs(float(rate_hz) - timing.rate) > 1e-9 * timing.rate:
        raise InputError(
            f"export rate {float(rate_hz):g} Hz: the design's controller runs at [loop] rate = "
            f"{timing.rate:g} Hz and its margins (damping, delay margin) were designed for "
            "that rate; change [loop] rate and re-trace the front to export at another"
        )
    return DigitalController(
        el,
        el.parameter_vector(),
        spec.sensor.velocity,
        gains,
        timing.rate,
        spec.bandwidth_hz,
        velocity_max=velocity_max,
        name=name,
        delay_s=timing.delay,
        structure=spec.controller,
    )
