"""The closed loop of one axis as one CasADi step function (:class:`ClosedLoop`).

See :mod:`workbench.closed_loop` for the integration scheme and the sign convention.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from workbench.actuators.base import force_on_mass
from workbench.closed_loop.integration import JIT_OPTIONS, EndStops, have_compiler
from workbench.closed_loop.sensitivity import sensitivity_simulator
from workbench.closed_loop.simulation import Simulation
from workbench.closed_loop.step import build_step, controller_function, early_slot
from workbench.closed_loop.substeps import body_rates, rate_at_input_limits, too_many_substeps
from workbench.controller import ControlStrategy, PrimaryController, VelocitySensor
from workbench.controller_structure import ControllerStructure
from workbench.errors import InputError
from workbench.limits import MAX_SUBSTEPS
from workbench.plant import MATRICES, Plant, SymbolicPlant
from workbench.sensors import SensorChain
from workbench.timing import LoopTiming
from workbench.weighting import apply_weighting, discretize

__all__ = ["ClosedLoop"]


class ClosedLoop:
    """One axis in closed loop as a CasADi step function, simulated with ``mapaccum``.

    The step state is [body x (2n), element state s, sensor-chain state ξ | the held
    commands h_{i−1} … h_{i−L} | the weighting filter]. At each controller sample the
    controller reads the sensor chain's outputs y = [q1 − qs, q̇1]_meas (eq. 4.10,
    :class:`workbench.sensors.SensorChain`), computes F_a = K y (eq. 4.14) and the
    element input u = strategy(F_a) (inverse model, rule, saturation), and holds it
    (zero-order hold at the controller's rate); the element receives it ``delay``
    seconds later (:class:`workbench.timing.LoopTiming`). Over each plant sample the
    element's input therefore changes at most once, at the delay's fraction δ of the
    sample: the step integrates [0, δ] with the earlier held command and [δ, T] with the
    later one (the exact discretisation of a delayed hold). The element's forward model
    with its dynamics gives the actual force, integrated with the body and the sensor
    chain by RK4.

    The step's second input row block holds, per sample, the base motion [q_s, q̇_s]
    (interpolated linearly within the sample), then the controller's sampling flag
    (when it runs slower than the plant) and the sensors' noise (held): see
    :meth:`drive` and :attr:`input_rows`.

    Parameters
    ----------
    plant
        The LFT plant (eqs 4.3–4.13).
    fs
        Sample rate of the excitation and of the plant simulation, Hz.
    weighting
        ISO 2631-1 weighting of the metrics (``"Wd"`` for x and y, ``"Wk"`` for z).
    end_stops
        Buffers past the travel limit, or ``None``.
    substeps
        RK4 steps per sample; ``None`` picks the smallest count with h·|λ|max ≤ 0.5
        for the body (buffers engaged), the element's :meth:`fastest_rate` and the
        sensor chain's filters.
    system
        Label of the system, for results.
    strategy
        The control element and its strategy, or ``None`` for the passive seat.
    sensor
        What the controller measures: a :class:`~workbench.sensors.SensorChain`, or a
        :class:`~workbench.controller.VelocitySensor` alone (ideal stroke sensor);
        default ideal measurements.
    compiled
        Compile the simulation loop to C (CasADi JIT); ``None`` does so when a C
        compiler is on the PATH.
    parametric
        The plant as expressions of its parameter vector p (:func:`workbench.plant.
        symbolic_plant`, the same body topology as ``plant``), or ``None``. With it the
        loop also has a step with p as a symbolic input (:meth:`parametric_step`), so
        one function serves several occupants (scenarios) and is evaluated for all of
        them by one CasADi ``map``; ``plant`` stays the reference for the substeps and
        the nominal step.
    timing
        The controller's rate and delay; default the controller at ``fs`` with no delay
        (designs default to one controller sample of delay, :func:`workbench.studies.
        load_design`).
    """

    def __init__(
        self,
        plant: Plant,
        fs: float,
        weighting: str,
        end_stops: EndStops | None = None,
        substeps: int | None = None,
        system: str = "passive",
        strategy: ControlStrategy | None = None,
        sensor: SensorChain | VelocitySensor | None = None,
        compiled: bool | None = None,
        parametric: SymbolicPlant | None = None,
        timing: LoopTiming | None = None,
        controller: ControllerStructure | None = None,
    ) -> None:
        if not (math.isfinite(fs) and fs > 0):
            raise InputError(f"sample rate {fs} Hz must be positive")
        self.plant = plant
        self.fs = float(fs)
        self.h = 1.0 / self.fs
        self.weighting = weighting
        self.end_stops = end_stops
        self.system = system
        self.strategy = strategy
        if sensor is None:
            sensor = SensorChain(VelocitySensor("ideal"))
        elif isinstance(sensor, VelocitySensor):
            sensor = SensorChain(sensor)
        self.sensors: SensorChain = sensor
        self.timing = timing if timing is not None else LoopTiming(self.fs, 0.0)
        if abs(self.timing.fs - self.fs) > 1e-9 * self.fs:
            raise InputError(
                f"loop timing for {self.timing.fs:g} Hz, the loop runs at {self.fs:g} Hz"
            )
        self.controller = PrimaryController()
        #: The signals the controller feeds back and their filters (default eq. 4.14).
        self.structure = controller if controller is not None else ControllerStructure()
        if self.structure.uses("seat_acceleration") and strategy is not None:
            if early_slot(*self.timing.plant_delay) == 0:
                raise InputError(
                    f"{system}: the controller feeds back seat_acceleration with no loop delay: "
                    "the command would set the acceleration it reads (an algebraic loop); "
                    "give [loop] delay > 0 s"
                )
        self.filter = discretize(weighting, self.fs)
        self.compiled = have_compiler() if compiled is None else bool(compiled)
        self.substeps = substeps if substeps is not None else self.default_substeps()
        if self.substeps < 1:
            raise InputError(f"substeps must be at least 1, not {self.substeps}")
        if self.substeps > MAX_SUBSTEPS:
            raise InputError(self._too_many_substeps(substeps is not None))
        self.parametric = parametric
        if parametric is not None:
            for name in MATRICES:
                shape = getattr(plant, name).shape
                if parametric.matrices[name].shape != shape:
                    raise InputError(
                        f"parametric plant: matrix {name} is {parametric.matrices[name].shape}, "
                        f"the plant's is {shape} (another body topology)"
                    )
        self._built: dict[bool, ca.Function] = {}  # the steps, built on first use
        self._sims: dict[int, ca.Function] = {}
        self._psims: dict[int | tuple, ca.Function] = {}
        #: ``(parent, p)`` for a loop bound to plant parameters (:meth:`at_parameters`).
        self._bound: tuple[ClosedLoop, np.ndarray] | None = None
        self._copies: dict[tuple, ClosedLoop] = {}  # copies of a parent, by their changes

    @property
    def _step(self) -> ca.Function:
        """The nominal step (built on first use: constructing a loop stays cheap)."""
        if False not in self._built:
            self._built[False] = build_step(self)
        return self._built[False]

    @property
    def _pstep(self) -> ca.Function | None:
        """The step with the plant parameters as an input, or ``None`` without them."""
        if self.parametric is None:
            return None
        if True not in self._built:
            self._built[True] = build_step(self, parametric=True)
        return self._built[True]

    def _too_many_substeps(self, stated: bool) -> str:
        """The refusal of a loop that needs more RK4 substeps than ``MAX_SUBSTEPS``."""
        rates = {} if stated else self.rate_sources()
        return too_many_substeps(self.system, self.substeps, self.fs, rates, stated)

    @property
    def sensor(self) -> VelocitySensor:
        """How q̇1 is measured (the velocity part of :attr:`sensors`)."""
        return self.sensors.velocity

    # -- sizes ----------------------------------------------------------------------------
    @property
    def element(self):
        """The control element, or ``None``."""
        return None if self.strategy is None else self.strategy.element

    @property
    def n_element(self) -> int:
        """Number of element states."""
        return 0 if self.element is None else len(self.element.states)

    @property
    def n_inputs(self) -> int:
        """Number of element inputs."""
        return 0 if self.element is None else len(self.element.inputs)

    @property
    def n_sensor(self) -> int:
        """Number of sensor-chain states (0 for the passive seat: nothing is measured)."""
        return 0 if self.element is None else self.sensors.n_states

    @property
    def n_continuous(self) -> int:
        """Size of the continuous state: body, element, sensor chain."""
        return self.plant.nx + self.n_element + self.n_sensor

    @property
    def buffer_length(self) -> int:
        """Held commands the step remembers (0 for the passive seat)."""
        return 0 if self.element is None else self.timing.buffer_length

    @property
    def n_buffer(self) -> int:
        """Size of the command buffer: inputs × :attr:`buffer_length`."""
        return self.n_inputs * self.buffer_length

    @property
    def n_controller(self) -> int:
        """The controller's own states (its signals' filters; 0 for the passive seat)."""
        return 0 if self.element is None else self.structure.n_states

    @property
    def n_gains(self) -> int:
        """Length of the controller's parameter vector k (2 for eq. 4.14)."""
        return self.structure.n_parameters

    @property
    def n_feedback(self) -> int:
        """States that feed back: continuous, the command buffer and the controller's
        filters (not the weighting filter)."""
        return self.n_continuous + self.n_buffer + self.n_controller

    @property
    def n_state(self) -> int:
        """Size of the whole step state (continuous, buffer, controller, weighting filter)."""
        return self.n_feedback + self.filter.A.shape[0]

    @property
    def noise_channels(self) -> tuple[str, ...]:
        """The noisy sensor signals (noise rows of :meth:`drive`)."""
        return () if self.element is None else self.sensors.noise_channels

    @property
    def _phased(self) -> bool:
        return self.element is not None and self.timing.divisor > 1

    @property
    def input_rows(self) -> tuple[str, ...]:
        """Rows of the per-sample input ``W`` of the step and the simulators."""
        rows = ["qs", "qs_dot"]
        if self.element is not None and self.structure.uses("base_acceleration"):
            rows.append("qs_ddot")
        if self._phased:
            rows.append("controller_sample")
        return tuple(rows + [f"noise_{c}" for c in self.noise_channels])

    @property
    def n_parameters(self) -> int:
        """Length of the plant parameter vector p of :meth:`parametric_step` (0 without)."""
        return 0 if self.parametric is None else int(self.parametric.p.numel())

    @property
    def output_names(self) -> tuple[str, ...]:
        """Rows of the simulator's output, one column per sample."""
        names = ("seat_acc", "deflection", "q1_dot", "force", "weighted_seat", "force_desired")
        inputs = () if self.element is None else tuple(c.name for c in self.element.inputs)
        measured = () if self.element is None else ("measured_deflection", "measured_velocity")
        return names + tuple(f"u_{n}" for n in inputs) + measured

    def drive(
        self,
        qs: np.ndarray,
        qs_dot: np.ndarray,
        noise: bool = True,
        noise_samples: int | None = None,
        qs_ddot: np.ndarray | None = None,
    ) -> np.ndarray:
        """The per-sample input of the simulators for a record (:attr:`input_rows`).

        Parameters
        ----------
        qs, qs_dot
            Base displacement (m) and velocity (m/s), n samples.
        noise
            Include the sensors' seeded noise (``False``: zero noise rows).
        noise_samples
            Noise on the first this many samples only (zero after), or ``None``: all.
        qs_ddot
            Base acceleration (m/s², n samples): needed (and only read) when the
            controller feeds back ``base_acceleration``.

        Returns
        -------
        numpy.ndarray
            ``len(input_rows)`` × (n + 1): the last column only closes the interpolation
            of the final sample.
        """
        qs = np.asarray(qs, dtype=float).ravel()
        qs_dot = np.asarray(qs_dot, dtype=float).ravel()
        n = qs.size
        rows = [np.append(qs, qs[-1]), np.append(qs_dot, qs_dot[-1])]
        if "qs_ddot" in self.input_rows:
            if qs_ddot is None:
                raise InputError("the controller feeds back base_acceleration: give qs_ddot")
            a = np.asarray(qs_ddot, dtype=float).ravel()
            rows.append(np.append(a, a[-1]))
        if self._phased:
            rows.append(self.timing.phases(n + 1))
        if self.noise_channels:
            nz = self.sensors.noise(n + 1)
            if not noise:
                nz = np.zeros_like(nz)
            elif noise_samples is not None:
                nz[:, int(noise_samples) :] = 0.0
            rows += list(nz)
        return np.vstack(rows)

    # -- model ---------------------------------------------------------------------------
    def rate_sources(self) -> dict[str, float]:
        """The fastest rate of each part of the continuous dynamics, rad/s (see
        :meth:`fastest_rate`): ``body``, ``end stops``, and with a controller
        ``element`` and ``sensor chain``."""
        out = body_rates(self.plant, self.end_stops)
        el = self.element
        if el is not None:
            rate = self._element_rate()
            stated = el.fastest_rate(self.strategy.parameters)
            if stated is not None:
                rate = max(rate, float(stated))
            out["element"] = rate
            out["sensor chain"] = self.sensors.fastest_rate()
        return out

    def fastest_rate(self) -> float:
        """Largest rate of the continuous dynamics, rad/s.

        The body on its suspension with the buffers engaged, the loop with the element
        linearised at rest (:meth:`_element_rate`), the element's own fastest rate
        where it states one (``element.fastest_rate(p)``), and the sensor chain's
        filters. A hysteresis that only stiffens in motion (Bouc–Wen at large |z|) is
        not seen at rest: its design states its substeps, checked by step halving
        (tests).
        """
        rates = self.rate_sources()
        return max(r for r in rates.values() if math.isfinite(r))

    def _element_rate(self) -> float:
        """Largest |eigenvalue| of the continuous dynamics with the element, at rest, rad/s.

        The element's input is held at each of its limits in turn (e.g. 0 and 1 A), so an
        element whose force is steep in the velocity at rest (a tanh law) counts.
        """
        x0 = self.initial_state()[: self.n_continuous]
        return rate_at_input_limits(self._rhs, x0, self.element.input_bounds())

    def default_substeps(self) -> int:
        """Smallest number of RK4 steps per sample with h·|λ|max ≤ 0.5."""
        return max(1, math.ceil(self.h * self.fastest_rate() / 0.5))

    def rest_command(self) -> np.ndarray:
        """The element input at rest: what the exact strategy sends for zero force at rest.

        E.g. both muscles at the bias pressure, or zero coil current (empty without an
        element).
        """
        el = self.element
        if el is None:
            return np.zeros(0)
        if self.strategy.fixed is not None:  # no controller: the element's fixed input
            return np.asarray(self.strategy.fixed, dtype=float).ravel()
        p = self.strategy.parameters
        lo, _ = el.input_bounds()
        s_guess = ca.DM(el.initial_state(0.0, 0.0, lo, p))
        exact = ControlStrategy(el, p)
        return np.asarray(ca.DM(exact.command(ca.DM(0), s_guess, ca.DM(0), ca.DM(0)))).ravel()

    def initial_state(self) -> np.ndarray:
        """Step state at rest: body, sensors and filter zero, the element at its rest command.

        The rest command (:meth:`rest_command`) fills the command buffer and sets the
        element's state, so the loop starts in equilibrium.
        """
        x0 = np.zeros(self.n_state)
        el = self.element
        if el is not None:
            p = self.strategy.parameters
            u0 = self.rest_command()
            s0 = el.initial_state(0.0, 0.0, u0, p)
            nx = self.plant.nx
            x0[nx : nx + self.n_element] = np.asarray(ca.DM(s0)).ravel()
            nc = self.n_continuous
            x0[nc : nc + self.n_buffer] = np.tile(u0, self.buffer_length)
        return x0

    def _split(self, xc: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
        nx, ne = self.plant.nx, self.n_element
        return xc[:nx], xc[nx : nx + ne], xc[nx + ne :]

    def _matrices(self, p: ca.SX | None = None) -> dict[str, ca.DM | ca.SX]:
        """The plant matrices: numeric constants, or SX expressions of the parameters p."""
        if p is None:
            return {name: ca.DM(getattr(self.plant, name)) for name in MATRICES}
        mats = self.parametric.function(p)
        return dict(zip(MATRICES, mats, strict=True))

    def _forces(self, xc: ca.SX, w: ca.SX, u: ca.SX) -> tuple[ca.SX, ca.SX]:
        """Force on mass 1 (N) and the element-state derivative, for held input ``u``."""
        x, s, _ = self._split(xc)
        d, v = x[0] - w[0], x[1] - w[1]
        fa = ca.SX(0)
        ds = ca.SX.zeros(0, 1)
        if self.end_stops is not None:
            fa = fa + self.end_stops.force(d, v)
        el = self.element
        if el is not None:
            p = ca.DM(self.strategy.parameters)
            fa = fa + force_on_mass(el.force(s, u, d, v, p))
            ds = el.dynamics(s, u, d, v, p)
        return fa, ds

    def _rhs(
        self, xc: ca.SX, w: ca.SX, u: ca.SX, M: dict | None = None, noise: ca.SX | None = None
    ) -> ca.SX:
        """d xc / dt for base motion ``w`` = [q_s, q̇_s], held input ``u`` and sensor noise."""
        M = M if M is not None else self._matrices()
        x, _, xi = self._split(xc)
        fa, ds = self._forces(xc, w, u)
        dx = M["A"] @ x + M["Bs"] @ w[:2] + M["Ba"] @ fa  # eq. (4.3)
        if self.n_sensor == 0:
            return ca.vertcat(dx, ds)
        noise = ca.SX.zeros(len(self.noise_channels)) if noise is None else noise
        dxi = self.sensors.dynamics(xi, x[0] - w[0], dx[1], noise)
        return ca.vertcat(dx, ds, dxi)

    def command_function(self) -> ca.Function:
        """The controller's command at a sampling instant: ``(xc, k) -> u`` (base at rest).

        ``xc`` the continuous state (body, element, sensor chain), k the gains; the
        element input the strategy sends (inverse model, rule, saturation) from the
        sensor chain's outputs, with the base motion and the noise zero. For a structure
        with filters or the seat's acceleration see :meth:`controller_function`.
        """
        xc = ca.SX.sym("xc", self.n_continuous)
        k = ca.SX.sym("k", self.n_gains)
        if self.strategy is None:
            return ca.Function("command", [xc, k], [ca.SX.zeros(0, 1)])
        x, s, xi = self._split(xc)
        noise = ca.SX.zeros(len(self.noise_channels))
        d_meas, v_meas = self.sensors.output(xi, x[0], x[1], noise)
        fa_des = self.controller.force(ca.vertcat(d_meas, v_meas), k)
        return ca.Function("command", [xc, k], [self.strategy.command(fa_des, s, d_meas, x[1])])

    def controller_function(self) -> ca.Function:
        """The controller at an instant, ``(xc, z, u_acting, k) -> (u, z_next)``
        (:func:`workbench.closed_loop.step.controller_function`)."""
        return controller_function(self)

    def rhs_function(self, parametric: bool = False) -> ca.Function:
        """The continuous dynamics at rest of the base: ``(xc, u[, p]) -> d xc / dt``.

        Parameters
        ----------
        parametric
            With the plant's parameter vector p as a third input.
        """
        xc = ca.SX.sym("xc", self.n_continuous)
        u = ca.SX.sym("u", self.n_inputs)
        p = ca.SX.sym("p", self.n_parameters) if parametric else None
        M = self._matrices(p)
        ins = [xc, u] + ([p] if parametric else [])
        return ca.Function("rhs", ins, [self._rhs(xc, ca.DM.zeros(2), u, M)])

    def _copy(self, **changes) -> ClosedLoop:
        if self._bound is not None:  # a bound loop's copy: the parent's copy, bound again
            parent, p = self._bound
            try:  # one copy of the parent per change: its compiled simulator serves every p
                key = tuple(sorted(changes.items()))
                hash(key)
            except TypeError:
                return parent._copy(**changes).at_parameters(p)
            if key not in parent._copies:
                parent._copies[key] = parent._copy(**changes)
            return parent._copies[key].at_parameters(p)
        kw = self._options() | changes
        return ClosedLoop(self.plant, self.fs, self.weighting, **kw)

    def _options(self) -> dict:
        """The constructor's options of this loop (for copies)."""
        return {
            "end_stops": self.end_stops,
            "substeps": self.substeps,
            "system": self.system,
            "strategy": self.strategy,
            "sensor": self.sensors,
            "compiled": self.compiled,
            "parametric": self.parametric,
            "timing": self.timing,
            "controller": self.structure,
        }

    def with_parametric(self, parametric: SymbolicPlant, substeps: int | None = None) -> ClosedLoop:
        """The same loop with a parametric plant (see the ``parametric`` parameter).

        Parameters
        ----------
        parametric
            The plant as expressions of its parameter vector (same body topology).
        substeps
            RK4 steps per sample (default: this loop's), e.g. the most that any of the
            scenarios it will serve needs.
        """
        return self._copy(
            parametric=parametric, substeps=self.substeps if substeps is None else substeps
        )

    def at_parameters(self, p: np.ndarray) -> ClosedLoop:
        """This loop with its plant at parameters p, sharing the compiled simulators.

        The loop returned has the numeric plant at p (so its linearisation, its
        substeps' reference and its matrices are those of p) and simulates through this
        loop's parametric simulator (:meth:`parametric_simulator`) with p fixed: one
        compilation serves every p, e.g. the stiffness and damping of a seat on its
        passive front (:mod:`workbench.design_space`).

        Parameters
        ----------
        p
            The plant parameters in :func:`workbench.plant.parameter_symbols` order (SI).

        Raises
        ------
        InputError
            If the loop was built without ``parametric``.
        """
        if self.parametric is None:
            raise InputError("this closed loop has no parametric plant (give parametric=...)")
        p = np.asarray(p, dtype=float).ravel()
        mats = self.parametric.function(p)
        plant = Plant(
            **{k: np.array(v, dtype=float) for k, v in zip(MATRICES, mats, strict=True)},
            anchors=self.plant.anchors,
            axis=self.plant.axis,
        )
        loop = ClosedLoop(plant, self.fs, self.weighting, **self._options())
        loop._bound = (self, p)
        return loop

    def parametric_simulator(self, n_samples: int) -> ca.Function:
        """:meth:`simulator` with the plant parameters an input: ``sim(x0, W, k, p)`` (cached,
        compiled like :meth:`simulator`).

        Parameters
        ----------
        n_samples
            Samples of the record.
        """
        key = ("sim", n_samples)
        if key not in self._psims:
            acc = self.parametric_step().mapaccum("closed_loop_p", n_samples, [0], [0])
            x = ca.MX.sym("state", self.n_state)
            W = ca.MX.sym("W", len(self.input_rows), n_samples + 1)
            k = ca.MX.sym("k", self.n_gains)
            p = ca.MX.sym("p", self.n_parameters)
            reps = [ca.repmat(v, 1, n_samples) for v in (k, p)]
            xn, out = acc(x, W[:, :n_samples], W[:, 1:], *reps)
            opts = JIT_OPTIONS if self.compiled else {}
            self._psims[key] = ca.Function(
                "closed_loop_psim",
                [x, W, k, p],
                [xn, out],
                ["state", "W", "k", "p"],
                ["next", "out"],
                opts,
            )
        return self._psims[key]

    def with_timing(self, timing: LoopTiming) -> ClosedLoop:
        """The same loop (same substeps) with another controller rate or delay.

        Parameters
        ----------
        timing
            The controller's rate and delay of the copy.
        """
        return self._copy(timing=timing)

    def parametric_step(self) -> ca.Function:
        """The step with the plant parameters as an input: ``(state, w0, w1, k, p) -> (next, out)``.

        The same step as the nominal one (rows :attr:`output_names`), with the plant
        matrices the expressions of p of the ``parametric`` plant; at the parameters of
        ``plant`` it gives the nominal step's numbers.

        Raises
        ------
        InputError
            If the loop was built without ``parametric``.
        """
        if self._pstep is None:
            raise InputError("this closed loop has no parametric plant (give parametric=...)")
        return self._pstep

    def simulator(self, n_samples: int) -> ca.Function:
        """The step repeated over a record: ``sim(x0, W, k) -> (states, out)`` (cached).

        ``W`` is the per-sample input (:meth:`drive`, rows :attr:`input_rows`) at
        ``n_samples + 1`` samples (the last one only closes the interpolation of the
        final sample), ``k = [k1, k2]`` the gains; ``states`` holds the step state after
        each sample (the last column is the end state), ``out`` one column per sample,
        rows :attr:`output_names`. The loop is one ``mapaccum``; with :attr:`compiled`
        it is generated as C and compiled once by CasADi's just-in-time compiler (the
        machine's ``cc``, ``-O2``), several times faster than CasADi's virtual machine,
        with the same numbers.

        Parameters
        ----------
        n_samples
            Samples of the record.
        """
        if self._bound is not None:
            parent, p = self._bound
            if n_samples not in self._sims:
                psim = parent.parametric_simulator(n_samples)
                x = ca.MX.sym("state", self.n_state)
                W = ca.MX.sym("W", len(self.input_rows), n_samples + 1)
                k = ca.MX.sym("k", self.n_gains)
                xn, out = psim(x, W, k, ca.DM(p))
                self._sims[n_samples] = ca.Function(
                    "closed_loop_sim", [x, W, k], [xn, out], ["state", "W", "k"], ["next", "out"]
                )
            return self._sims[n_samples]
        if n_samples not in self._sims:
            acc = self._step.mapaccum("closed_loop", n_samples, [0], [0])
            x = ca.MX.sym("state", self.n_state)
            W = ca.MX.sym("W", len(self.input_rows), n_samples + 1)
            k = ca.MX.sym("k", self.n_gains)
            xn, out = acc(x, W[:, :n_samples], W[:, 1:], ca.repmat(k, 1, n_samples))
            opts = JIT_OPTIONS if self.compiled else {}
            self._sims[n_samples] = ca.Function(
                "closed_loop_sim", [x, W, k], [xn, out], ["state", "W", "k"], ["next", "out"], opts
            )
        return self._sims[n_samples]

    def sensitivity_simulator(
        self,
        n_samples: int,
        parametric: bool = False,
        wrt: tuple[int, ...] = (),
        gains: bool = True,
    ) -> ca.Function:
        """Simulation with forward sensitivities to the gains, in one pass (cached).

        ``sens(x0, W, k) -> out`` with rows q1 − qs, the weighted q̈1, and their
        derivatives by k1 and k2 (four rows), one column per sample. The sensitivities
        S = ∂x/∂k are propagated with the state by the step's exact Jacobians
        (S⁺ = ∂f/∂x S + ∂f/∂k, CasADi AD of the step), so the Pareto NLP gets exact
        first derivatives at about three times the cost of one simulation. The function
        is not compiled here: callers compose it with their reductions and compile the
        whole (the rows are large; a reduction to a few numbers avoids moving them).

        Parameters
        ----------
        n_samples
            Samples of the record.
        parametric
            Build it from :meth:`parametric_step`: ``sens(x0, W, k, p) -> out``, with the
            plant parameters p (constant over the record) a fifth input.
        wrt
            With ``parametric``: also the sensitivities to these entries of p (indices),
            after those to the gains: the rows are q1 − qs, the weighted q̈1, then per
            variable (k1, k2, p[wrt[0]], …) its two derivative rows.
        gains
            Include the sensitivities to the gains (``False``: the passive seat's front,
            which varies only plant parameters).
        """
        cache = self._psims if parametric else self._sims
        key = -n_samples if (not wrt and gains) else ("sens", n_samples, tuple(wrt), gains)
        if wrt and not parametric:
            raise InputError("sensitivities to plant parameters need parametric=True")
        if key not in cache:
            step = self.parametric_step() if parametric else self._step
            cache[key] = sensitivity_simulator(
                step,
                n_state=self.n_state,
                n_inputs=len(self.input_rows),
                n_parameters=self.n_parameters if parametric else 0,
                n_samples=n_samples,
                wrt=wrt,
                gains=gains,
                n_gains=self.n_gains,
            )
        return cache[key]

    # -- simulation ----------------------------------------------------------------------
    def simulate(
        self,
        qs: np.ndarray,
        qs_dot: np.ndarray,
        base_acc: np.ndarray,
        transient: float = 0.0,
        travel_limit: float | None = None,
        gains: tuple[float, ...] = (0.0, 0.0),
        noise: bool = True,
        x0: np.ndarray | None = None,
        noise_samples: int | None = None,
    ) -> Simulation:
        """Simulate a record of base motion from rest.

        Parameters
        ----------
        qs, qs_dot, base_acc
            Base displacement (m), velocity (m/s) and acceleration (m/s²) at the sample
            rate, consistent with each other (see :func:`workbench.excitation.integrate`).
        transient
            Initial time excluded from the metrics, s.
        travel_limit
            Travel limit to report contacts against, m (default: the end stops' limit).
        gains
            (k1, k2) of the primary controller, N/m and N s/m (ignored when passive); for
            another structure its parameters (:attr:`structure`'s ``parameter_names``).
        noise
            Include the sensors' noise (``False``: noise-free sensors).
        x0
            Initial step state (default: rest, :meth:`initial_state`).
        noise_samples
            Sensor noise on the first this many samples only (default: all).
        """
        qs = np.asarray(qs, dtype=float)
        n = qs.size
        if not (np.asarray(qs_dot).size == n == np.asarray(base_acc).size):
            raise InputError("qs, qs_dot and base_acc must have the same length")
        if transient < 0 or transient >= n / self.fs:
            raise InputError(
                f"transient {transient} s must be within the record of {n / self.fs:.3g} s"
            )
        W = self.drive(qs, qs_dot, noise=noise, noise_samples=noise_samples, qs_ddot=base_acc)
        start = self.initial_state() if x0 is None else np.asarray(x0, dtype=float)
        _, out = self.simulator(n)(start, W, np.asarray(gains, dtype=float))
        out = out.full()
        weighted_base = apply_weighting(np.asarray(base_acc, dtype=float), self.fs, self.weighting)
        if travel_limit is None and self.end_stops is not None:
            travel_limit = self.end_stops.limit
        return Simulation.from_outputs(
            out,
            self.output_names,
            qs=qs,
            qs_dot=qs_dot,
            base_acc=base_acc,
            weighted_base=weighted_base,
            fs=self.fs,
            transient=transient,
            weighting=self.weighting,
            travel_limit=travel_limit,
            anchors=self.plant.anchors,
            system=self.system,
        )

    def step_response(
        self, amplitude: float = 0.01, duration: float = 3.0, gains: tuple[float, float] = (0, 0)
    ) -> Simulation:
        """Response to a base displacement step q_s = amplitude·H(t) at rest (Fig. 12).

        The step acts through the suspension spring (q̇_s = 0), as a sudden offset of the
        seat base. ``force_desired_N`` minus ``force`` in the result is the control
        element's force error. The sensors are noise-free here.

        Parameters
        ----------
        amplitude
            Step height, m.
        duration
            Length of the response, s.
        gains
            (k1, k2), N/m and N s/m.
        """
        n = int(round(duration * self.fs))
        qs = np.full(n, float(amplitude))
        zero = np.zeros(n)
        return self.simulate(qs, zero, zero, transient=0.0, gains=gains, noise=False)
