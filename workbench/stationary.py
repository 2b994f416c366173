"""Exact stationary evaluation of linear seat loops driven by the shaping filter.

What this module is for: TFE and suspension travel of a *linear* closed loop (passive,
the primary controller K y of paper eq. 4.14 through the ideal actuator's force lag, or
a full state feedback such as the LQ baseline of docs/science.md §6) under the stand-in
excitation modelled by a :class:`workbench.shaping.ShapingFilter`, with no simulation:
the stationary covariance of the whole loop from one Lyapunov equation.

The augmented plant (:func:`augmented_plant`, built with ``control.interconnect``)::

    noise ─► shaping filter ─► [a, v, x] of the base
             x, v ─► plant (eqs 4.3–4.13), w = [q_s, q̇_s]
             F_a = −F ◄─ actuator lag  dF/dt = 2π f_c (u − F)   (IdealActuator)
             q̈_1 ─► W (axis weighting, ISO 2631-1 Annex A) ─► a_w,seat
             a   ─► W ─► a_w,base

Inputs: white noise (unit two-sided intensity, shaping-module convention) and the
element-force command u (N); F is the element force (positive in tension, so the force
on mass 1 is F_a = −F, workbench.actuators.base). Controllers close u:

- passive: no actuator (F_a = 0);
- K y (eq. 4.14): F_a = k1 (q_1 − q_s) + k2 q̇_1 through the lag, i.e. the command
  u = −(k1 (q_1 − q_s) + k2 q̇_1); y has no feedthrough, so this is the state feedback
  u = −[k1, k2] C_y x;
- state feedback u = −K x on every state of the augmented plant (shaping filter,
  plant, actuator, weighting filters; :attr:`AugmentedPlant.state_labels`).

For a closed loop ẋ = A_cl x + B n the stationary covariance solves
A_cl P + P A_clᵀ + B Bᵀ = 0 and every output y = c x has E[y²] = c P cᵀ; then
a_w = √E[a_w,seat²] (the weighted rms seat acceleration), TFE = a_w,seat / a_w,base
(paper eq. 5.17), travel rms = √E[(q_1 − q_s)²].

Stability: the shaping filter and the base weighting are driven by the noise only (the
loop cannot change their poles), so the loop's eigenvalues are those of the plant and
actuator block (and of the seat weighting filter when a state feedback uses its states).
``max_real_eig`` is the largest real part of those, rad/s; an unstable loop gives
``stable=False`` and NaN metrics, not an exception.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import Any

import control
import numpy as np
import pandas as pd

from workbench.errors import InputError
from workbench.plant import Plant
from workbench.shaping import ShapingFilter, stationary_covariance, white_noise_response
from workbench.weighting import weighting_state_space

__all__ = [
    "DEFAULT_BANDWIDTH_HZ",
    "AugmentedPlant",
    "LinearLoop",
    "StationaryResult",
    "TimeDomainResult",
    "augmented_plant",
    "stationary_passive",
    "stationary_ky",
    "stationary_state_feedback",
]

#: Default bandwidth f_c of the ideal actuator's first-order force lag, Hz
#: (workbench.actuators.ideal.IdealActuator's nominal).
DEFAULT_BANDWIDTH_HZ = 10.0

#: Outputs of the augmented plant (all without feedthrough from the inputs).
OUTPUTS = ("aw_seat", "aw_base", "travel", "seat_acc", "q1_dot", "force")

# Blocks of the augmented state, in interconnect order.
_BLOCKS = ("shaping", "plant", "actuator", "wd_seat", "wd_base")


# ---------------------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------------------
def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple | list):
        return [_clean(v) for v in value]
    return value


@dataclass(frozen=True)
class StationaryResult:
    """Stationary metrics of a linear loop under the modelled excitation (SI units).

    Attributes
    ----------
    system
        ``"passive"``, ``"ky"`` or ``"state_feedback"``.
    tfe
        a_w,seat / a_w,base, – (paper eq. 5.17).
    travel_rms
        rms of q_1 − q_s, m (the stationary rms travel; a maximum has no stationary
        value).
    aw_seat, aw_base
        Weighted rms accelerations of mass 1 and of the base, m/s².
    force_rms
        rms of the actuator's element force F (= rms of F_a), N; 0 for passive.
    command_rms
        rms of the force command u, N; 0 for passive.
    stable
        Whether every loop eigenvalue has a negative real part.
    max_real_eig
        Largest real part of the loop's eigenvalues, rad/s (module docstring).
    weighting
        ISO 2631-1 weighting of the axis (``"Wd"``, ``"Wk"``).
    anchors
        ``"inertial"`` or ``"cab"``: where the body's links to immovable parts hang.
    bandwidth_hz
        f_c of the actuator's force lag, Hz (``None`` for passive).
    gains
        (k1 N/m, k2 N s/m) for K y, else ``None``.
    """

    system: str
    tfe: float
    travel_rms: float
    aw_seat: float
    aw_base: float
    force_rms: float
    command_rms: float
    stable: bool
    max_real_eig: float
    weighting: str
    anchors: str
    bandwidth_hz: float | None = None
    gains: tuple[float, float] | None = None

    def to_json(self) -> dict[str, Any]:
        """Plain data (NaN as ``None``), lengths in m, forces in N."""
        return {k: _clean(v) for k, v in asdict(self).items()}

    def to_frame(self) -> pd.DataFrame:
        """One-row table (SI units in the column names)."""
        d = asdict(self)
        gains = d.pop("gains") or (math.nan, math.nan)
        d |= {"k1_n_per_m": gains[0], "k2_ns_per_m": gains[1]}
        rename = {
            "travel_rms": "travel_rms_m",
            "aw_seat": "aw_seat_m_per_s2",
            "aw_base": "aw_base_m_per_s2",
            "force_rms": "force_rms_n",
            "command_rms": "command_rms_n",
            "max_real_eig": "max_real_eig_per_s",
        }
        return pd.DataFrame([{rename.get(k, k): v for k, v in d.items()}])


@dataclass(frozen=True)
class TimeDomainResult:
    """Metrics of one seeded white-noise run of a linear loop (SI units).

    Attributes
    ----------
    system
        As in :class:`StationaryResult`.
    tfe
        a_w,seat / a_w,base over the record, –.
    travel_max
        max |q_1 − q_s| over the record, m (the paper's s_t).
    travel_rms
        rms of q_1 − q_s, m.
    aw_seat, aw_base
        Weighted rms accelerations, m/s².
    force_rms
        rms element force, N.
    duration, fs
        Record length (s) and sample rate (Hz).
    seed
        Seed of the white noise.
    """

    system: str
    tfe: float
    travel_max: float
    travel_rms: float
    aw_seat: float
    aw_base: float
    force_rms: float
    duration: float
    fs: float
    seed: int

    def to_json(self) -> dict[str, Any]:
        """Plain data (NaN as ``None``), lengths in m, forces in N."""
        return {k: _clean(v) for k, v in asdict(self).items()}

    def to_frame(self) -> pd.DataFrame:
        """One-row table."""
        return pd.DataFrame([asdict(self)])


# ---------------------------------------------------------------------------------------
# loops
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class LinearLoop:
    """A closed loop ẋ = A x + B n driven by unit-intensity white noise.

    Attributes
    ----------
    A, B
        Closed-loop matrices (n × n, n × 1).
    outputs
        Output rows c (1-D, length n) by name: :data:`OUTPUTS` plus ``"command"``.
    loop_states
        Indices of the states whose eigenvalues the controller sets (module docstring).
    system
        ``"passive"``, ``"ky"`` or ``"state_feedback"``.
    weighting, anchors, bandwidth_hz, gains
        As in :class:`StationaryResult`.
    fs
        Default sample rate of :meth:`time_domain`, Hz (the design's).
    """

    A: np.ndarray
    B: np.ndarray
    outputs: Mapping[str, np.ndarray]
    loop_states: np.ndarray
    system: str
    weighting: str
    anchors: str
    bandwidth_hz: float | None
    gains: tuple[float, float] | None
    fs: float

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the loop block, rad/s."""
        idx = self.loop_states
        return np.linalg.eigvals(self.A[np.ix_(idx, idx)])

    @property
    def max_real_eig(self) -> float:
        """Largest real part of :meth:`eigenvalues`, rad/s."""
        return float(np.max(self.eigenvalues().real))

    @property
    def stable(self) -> bool:
        """All loop eigenvalues in the open left half plane."""
        return self.max_real_eig < 0.0

    def covariance(self) -> np.ndarray:
        """Stationary state covariance P (Lyapunov); InputError if unstable."""
        if not self.stable:
            raise InputError(
                f"{self.system} loop is unstable (max Re λ = {self.max_real_eig:.4g} 1/s): "
                "it has no stationary covariance"
            )
        return stationary_covariance(self.A, self.B)

    def stationary(self) -> StationaryResult:
        """Stationary metrics from the Lyapunov equation (NaN when unstable)."""
        nan = math.nan
        values = dict.fromkeys(("aw_seat", "aw_base", "travel", "force", "command"), nan)
        stable = self.stable
        if stable:
            p = self.covariance()
            for name in values:
                c = self.outputs[name]
                values[name] = math.sqrt(max(float(c @ p @ c), 0.0))
        return StationaryResult(
            system=self.system,
            tfe=values["aw_seat"] / values["aw_base"] if stable else nan,
            travel_rms=values["travel"],
            aw_seat=values["aw_seat"],
            aw_base=values["aw_base"],
            force_rms=values["force"],
            command_rms=values["command"],
            stable=stable,
            max_real_eig=self.max_real_eig,
            weighting=self.weighting,
            anchors=self.anchors,
            bandwidth_hz=self.bandwidth_hz,
            gains=self.gains,
        )

    def time_domain(
        self, seed: int, duration: float = 1800.0, fs: float | None = None
    ) -> TimeDomainResult:
        """Metrics of one seeded run: the loop driven by white noise, sampled exactly.

        The whole loop (shaping filter, plant, actuator, weighting filters, controller)
        is discretised for white noise (covariance-matched,
        :func:`workbench.shaping.white_noise_response`) and started from its stationary
        distribution, so no transient is discarded and the weighting filters are exact.

        Parameters
        ----------
        seed
            Seed of the white noise (integer ≥ 0).
        duration
            Record length, s.
        fs
            Sample rate, Hz (default: the design's).

        Returns
        -------
        TimeDomainResult
            NaN metrics for an unstable loop.
        """
        fs = self.fs if fs is None else float(fs)
        if not (math.isfinite(duration) and duration > 0 and math.isfinite(fs) and fs > 0):
            raise InputError(f"duration = {duration!r} s, fs = {fs!r} Hz: expected positive")
        n = int(round(duration * fs))
        if not self.stable:
            nan = math.nan
            return TimeDomainResult(self.system, nan, nan, nan, nan, nan, nan, duration, fs, seed)
        names = ("aw_seat", "aw_base", "travel", "force")
        c = np.vstack([self.outputs[k] for k in names])
        y = white_noise_response(self.A, self.B, c, fs, n, seed)
        rms = np.sqrt(np.mean(y**2, axis=1))
        return TimeDomainResult(
            system=self.system,
            tfe=float(rms[0] / rms[1]),
            travel_max=float(np.max(np.abs(y[2]))),
            travel_rms=float(rms[2]),
            aw_seat=float(rms[0]),
            aw_base=float(rms[1]),
            force_rms=float(rms[3]),
            duration=float(duration),
            fs=fs,
            seed=int(seed),
        )


@dataclass(frozen=True, eq=False)
class AugmentedPlant:
    """Shaping filter + plant + actuator lag + weighting filters, open loop in u.

    Attributes
    ----------
    system
        The interconnection as a ``control.StateSpace``: inputs ``["noise", "u"]``
        (``["noise"]`` without actuator), outputs :data:`OUTPUTS`.
    blocks
        Index ranges of the state blocks ``shaping, plant, actuator, wd_seat,
        wd_base`` (``actuator`` empty without one).
    weighting, anchors
        The axis weighting and the plant's anchors.
    bandwidth_hz
        f_c of the force lag, Hz; ``None`` for the passive plant (no actuator).
    fs
        The design's sample rate, Hz (default of time-domain runs).
    shaping
        The shaping filter inside.
    """

    system: control.StateSpace
    blocks: Mapping[str, range]
    weighting: str
    anchors: str
    bandwidth_hz: float | None
    fs: float
    shaping: ShapingFilter = field(repr=False)

    @property
    def A(self) -> np.ndarray:  # noqa: N802 - the field's symbol
        """State matrix of the open loop."""
        return np.asarray(self.system.A, dtype=float)

    @property
    def B_noise(self) -> np.ndarray:  # noqa: N802
        """Noise input column (n × 1)."""
        return np.asarray(self.system.B, dtype=float)[:, :1]

    def _require_actuator(self, what: str) -> None:
        if self.bandwidth_hz is None:
            raise InputError(
                f"{what}: the passive augmented plant has no force command input; build it "
                "with bandwidth_hz (the actuator's force lag, Hz)"
            )

    @property
    def B_u(self) -> np.ndarray:  # noqa: N802
        """Force-command input column (n × 1); InputError for the passive plant."""
        self._require_actuator("B_u")
        return np.asarray(self.system.B, dtype=float)[:, 1:2]

    @property
    def state_labels(self) -> tuple[str, ...]:
        """Names of the states, in the order of a full state-feedback gain."""
        return tuple(self.system.state_labels)

    @property
    def n_states(self) -> int:
        """Number of states."""
        return int(self.system.nstates)

    def output(self, name: str) -> np.ndarray:
        """Output row c (1-D) of an output.

        Parameters
        ----------
        name : str
            One of :data:`OUTPUTS`.

        Returns
        -------
        numpy.ndarray
        """
        if name not in OUTPUTS:
            raise InputError(f"output {name!r}: expected one of {OUTPUTS}")
        return np.asarray(self.system.C, dtype=float)[OUTPUTS.index(name)]

    def feedthrough_u(self) -> np.ndarray:
        """D of every output from u (N⁻¹ × output unit); zero with the force lag."""
        if self.bandwidth_hz is None:
            return np.zeros(len(OUTPUTS))
        return np.asarray(self.system.D, dtype=float)[:, 1]

    def _loop(
        self, k_full: np.ndarray, system: str, gains: tuple[float, float] | None
    ) -> LinearLoop:
        a = self.A
        outputs = {name: self.output(name) for name in OUTPUTS}
        loop = list(self.blocks["plant"]) + list(self.blocks["actuator"])
        if self.bandwidth_hz is None:
            outputs["command"] = np.zeros(self.n_states)
        else:
            a = a - self.B_u @ k_full[None, :]  # u = −K x
            outputs["command"] = -k_full
            if np.any(k_full[list(self.blocks["wd_seat"])] != 0):
                loop += list(self.blocks["wd_seat"])  # the filter is inside the loop
        return LinearLoop(
            A=a,
            B=self.B_noise,
            outputs=MappingProxyType(outputs),
            loop_states=np.array(sorted(loop)),
            system=system,
            weighting=self.weighting,
            anchors=self.anchors,
            bandwidth_hz=self.bandwidth_hz,
            gains=gains,
            fs=self.fs,
        )

    def passive(self) -> LinearLoop:
        """The passive loop (needs ``bandwidth_hz=None``: no actuator)."""
        if self.bandwidth_hz is not None:
            raise InputError("passive(): build the augmented plant with bandwidth_hz=None")
        return self._loop(np.zeros(self.n_states), "passive", None)

    def ky_gain(self, k1: float, k2: float) -> np.ndarray:
        """The full-state gain K with u = −K x equal to u = −(k1 (q_1 − q_s) + k2 q̇_1).

        Parameters
        ----------
        k1
            Gain on the suspension deflection, N/m (eq. 4.14).
        k2
            Gain on the seat velocity, N s/m (k2 < 0 is skyhook damping).
        """
        for name, val in (("k1", k1), ("k2", k2)):
            if isinstance(val, bool) or not isinstance(val, int | float | np.integer | np.floating):
                raise InputError(f"{name} = {val!r}: expected a number")
            if not math.isfinite(float(val)):
                raise InputError(f"{name} = {val!r}: expected a finite gain")
        return float(k1) * self.output("travel") + float(k2) * self.output("q1_dot")

    def ky(self, k1: float, k2: float) -> LinearLoop:
        """The loop under K y (eq. 4.14) through the actuator lag.

        Parameters
        ----------
        k1
            N/m.
        k2
            N s/m.
        """
        self._require_actuator("ky()")
        return self._loop(self.ky_gain(k1, k2), "ky", (float(k1), float(k2)))

    def state_feedback(self, k_full: np.ndarray, system: str = "state_feedback") -> LinearLoop:
        """The loop under u = −K x.

        Parameters
        ----------
        k_full
            Gain, shape (n,) or (1, n), N per state unit, in :attr:`state_labels` order.
        system
            Label of the result.
        """
        self._require_actuator("state_feedback()")
        k = np.asarray(k_full, dtype=float).reshape(-1)
        if k.size != self.n_states or not np.all(np.isfinite(k)):
            raise InputError(
                f"K_full: {np.shape(k_full)}; expected {self.n_states} finite gains in the "
                f"order of state_labels ({', '.join(self.state_labels[:3])}, …)"
            )
        return self._loop(k, system, None)


def _named(
    sys: control.StateSpace, name: str, inputs: list[str], outputs: list[str]
) -> control.StateSpace:
    """A copy of ``sys`` with signal and state names (states ``x1`` …)."""
    return control.ss(
        sys.A,
        sys.B,
        sys.C,
        sys.D,
        inputs=inputs,
        outputs=outputs,
        states=[f"x{i + 1}" for i in range(sys.nstates)],
        name=name,
    )


def _check_inputs(shaping: Any, bandwidth_hz: Any) -> None:
    """Refuse a shaping filter that is not one, and a bandwidth that is not > 0 Hz."""
    if not isinstance(shaping, ShapingFilter):
        raise InputError(f"shaping = {shaping!r}: expected a ShapingFilter")
    if bandwidth_hz is not None:
        if isinstance(bandwidth_hz, bool) or not isinstance(bandwidth_hz, int | float):
            raise InputError(f"bandwidth_hz = {bandwidth_hz!r}: expected a number in Hz")
        if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
            raise InputError(f"bandwidth_hz = {bandwidth_hz!r}: expected a finite number > 0 Hz")


def _plant_block(plant: Plant, with_force: bool) -> control.StateSpace:
    """The plant's z = [q̈_1, q_1 − q_s] and y_2 = q̇_1, from q_s, q̇_s (and F_a)."""
    ps = plant.to_statespace()
    if not with_force:  # passive: no force input
        ps = control.ss(ps.A, ps.B[:, :2], ps.C, ps.D[:, :2])
        p_inputs = ["qs", "qs_dot"]
    else:
        p_inputs = ["qs", "qs_dot", "Fa"]
    keep = [0, 1, 3]  # z = [q̈_1, q_1 − q_s] (eq. 4.6) and y_2 = q̇_1 (eq. 4.10)
    return control.ss(
        ps.A,
        ps.B,
        ps.C[keep],
        ps.D[keep],
        inputs=p_inputs,
        outputs=["q1_ddot", "travel", "y_q1_dot"],
        states=list(ps.state_labels),
        name="plant",
    )


def _actuator_block(bandwidth_hz: float) -> control.StateSpace:
    """IdealActuator: dF/dt = 2π f_c (u − F); element force F, F_a = −F on mass 1."""
    wc = 2.0 * math.pi * float(bandwidth_hz)
    return control.ss(
        [[-wc]],
        [[wc]],
        [[1.0], [-1.0]],
        [[0.0], [0.0]],
        inputs=["u"],
        outputs=["F", "Fa"],
        states=["F"],
        name="actuator",
    )


def _zero_force(sys: control.StateSpace, inputs: list[str]) -> control.StateSpace:
    """The passive interconnection with its identically zero ``force`` output added."""
    return control.ss(
        sys.A,
        sys.B,
        np.vstack([sys.C, np.zeros((1, sys.nstates))]),
        np.vstack([sys.D, np.zeros((1, sys.ninputs))]),
        inputs=inputs,
        outputs=list(OUTPUTS),
        states=list(sys.state_labels),
        name="augmented",
    )


def _state_blocks(sys: control.StateSpace, sizes: dict[str, int]) -> dict[str, range]:
    """Index ranges of the state blocks, checked against interconnect's state names."""
    blocks: dict[str, range] = {}
    k = 0
    for name in _BLOCKS:
        blocks[name] = range(k, k + sizes[name])
        k += sizes[name]
    labels = list(sys.state_labels)
    for name, idx in blocks.items():  # interconnect keeps the order of the systems
        if name != "actuator" or sizes[name]:
            if not all(labels[i].startswith(name + "_") for i in idx):
                raise RuntimeError(f"augmented plant: unexpected state order {labels}")
    return blocks


def _interconnect(
    systems: list[control.StateSpace],
    connections: list[list[str]],
    inplist: list[str],
    inputs: list[str],
    with_force: bool,
) -> control.StateSpace:
    """The blocks interconnected, with the outputs :data:`OUTPUTS` (``force`` zero
    without an actuator)."""
    force = "actuator.F" if with_force else None
    outlist: list[Any] = [
        "wd_seat.aw",
        "wd_base.aw",
        "plant.travel",
        "plant.q1_ddot",
        "plant.y_q1_dot",
    ]
    sys = control.interconnect(
        systems,
        connections=connections,
        inplist=inplist,
        outlist=outlist + ([force] if force else []),
        inputs=inputs,
        outputs=list(OUTPUTS) if force else list(OUTPUTS[:-1]),
        name="augmented",
    )
    if force is None:  # the passive plant's "force" output is identically zero
        sys = _zero_force(sys, inputs)
    return sys


def augmented_plant(
    plant: Plant,
    weighting: str,
    fs: float,
    shaping: ShapingFilter,
    bandwidth_hz: float | None = DEFAULT_BANDWIDTH_HZ,
) -> AugmentedPlant:
    """Interconnect shaping filter, plant, actuator lag and weighting filters.

    Parameters
    ----------
    plant : workbench.plant.Plant
        The LFT plant of eqs 4.3–4.13 (:meth:`workbench.studies.Design.plant`); its
        anchors are the augmented plant's.
    weighting : str
        The axis weighting (ISO 2631-1 Annex A), e.g. ``"Wd"``.
    fs : float
        The design's sample rate, Hz (the default of time-domain runs).
    shaping : ShapingFilter
        The shaping filter of the excitation (:func:`workbench.shaping.fit_shaping_filter`).
    bandwidth_hz : float or None
        f_c of the ideal actuator's force lag, Hz (> 0); ``None`` for the passive seat
        (no actuator, no command input).

    Returns
    -------
    AugmentedPlant
    """
    _check_inputs(shaping, bandwidth_hz)
    plant_ss = _plant_block(plant, bandwidth_hz is not None)
    w = weighting_state_space(weighting)
    systems = [shaping.statespace, plant_ss]
    connections = [["plant.qs", "shaping.x"], ["plant.qs_dot", "shaping.v"]]
    inplist = ["shaping.noise"]
    inputs = ["noise"]
    if bandwidth_hz is not None:
        systems.append(_actuator_block(bandwidth_hz))
        connections.append(["plant.Fa", "actuator.Fa"])
        inplist.append("actuator.u")
        inputs.append("u")
    systems += [
        _named(w, "wd_seat", ["acc"], ["aw"]),
        _named(w, "wd_base", ["acc"], ["aw"]),
    ]
    connections += [["wd_seat.acc", "plant.q1_ddot"], ["wd_base.acc", "shaping.a"]]
    sys = _interconnect(systems, connections, inplist, inputs, bandwidth_hz is not None)
    sizes = {
        "shaping": shaping.n_states,
        "plant": plant.nx,
        "actuator": 0 if bandwidth_hz is None else 1,
        "wd_seat": w.nstates,
        "wd_base": w.nstates,
    }
    blocks = _state_blocks(sys, sizes)
    if np.any(np.asarray(sys.D) != 0):  # strictly proper filters: no feedthrough at all
        raise RuntimeError("augmented plant: an output feeds through from an input")
    return AugmentedPlant(
        system=sys,
        blocks=MappingProxyType(blocks),
        weighting=weighting,
        anchors=plant.anchors,
        bandwidth_hz=None if bandwidth_hz is None else float(bandwidth_hz),
        fs=float(fs),
        shaping=shaping,
    )


# ---------------------------------------------------------------------------------------
# the evaluations
# ---------------------------------------------------------------------------------------
def stationary_passive(
    plant: Plant, weighting: str, fs: float, shaping: ShapingFilter
) -> StationaryResult:
    """Stationary TFE and rms travel of the passive seat.

    Parameters
    ----------
    plant : workbench.plant.Plant
        The seat's plant (:meth:`workbench.studies.Design.plant`).
    weighting : str
        The axis weighting, e.g. ``"Wd"``.
    fs : float
        The design's sample rate, Hz.
    shaping : ShapingFilter
        The shaping filter of its excitation.

    Returns
    -------
    StationaryResult
        ``system="passive"``.
    """
    return augmented_plant(plant, weighting, fs, shaping, None).passive().stationary()


def stationary_ky(
    plant: Plant,
    weighting: str,
    fs: float,
    shaping: ShapingFilter,
    k1: float,
    k2: float,
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
) -> StationaryResult:
    """Stationary TFE and rms travel under K y (eq. 4.14) through the ideal actuator.

    F_a = k1 (q_1 − q_s) + k2 q̇_1 as the command of a first-order force lag of
    bandwidth f_c (element force F, dF/dt = 2π f_c (u − F), F_a = −F).

    Parameters
    ----------
    plant : workbench.plant.Plant
        The seat's plant (:meth:`workbench.studies.Design.plant`).
    weighting : str
        The axis weighting, e.g. ``"Wd"``.
    fs : float
        The design's sample rate, Hz.
    shaping : ShapingFilter
        The shaping filter of its excitation.
    k1
        N/m (k1 < 0 adds stiffness, k1 > 0 removes it).
    k2
        N s/m (k2 < 0 is skyhook damping).
    bandwidth_hz
        f_c, Hz.

    Returns
    -------
    StationaryResult
        ``system="ky"``; NaN metrics and ``stable=False`` for an unstable loop.
    """
    aug = augmented_plant(plant, weighting, fs, shaping, bandwidth_hz)
    return aug.ky(k1, k2).stationary()


def stationary_state_feedback(
    plant: Plant,
    weighting: str,
    fs: float,
    shaping: ShapingFilter,
    K_full: np.ndarray,  # noqa: N803 - the gain's symbol
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
) -> StationaryResult:
    """Stationary TFE and rms travel under a full state feedback u = −K x.

    Parameters
    ----------
    plant : workbench.plant.Plant
        The seat's plant (:meth:`workbench.studies.Design.plant`).
    weighting : str
        The axis weighting, e.g. ``"Wd"``.
    fs : float
        The design's sample rate, Hz.
    shaping : ShapingFilter
        The shaping filter of its excitation.
    K_full
        Gain on every state of :func:`augmented_plant` (its ``state_labels`` order),
        N per state unit.
    bandwidth_hz
        f_c of the force lag, Hz.

    Returns
    -------
    StationaryResult
        ``system="state_feedback"``; NaN metrics when unstable.
    """
    aug = augmented_plant(plant, weighting, fs, shaping, bandwidth_hz)
    return aug.state_feedback(K_full).stationary()
