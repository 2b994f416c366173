"""Exact evaluation of gain pairs: metrics, margins and stability status (docs/science.md §6, §8).

Every number the workbench reports for a controlled system comes from here: the exact
model (exact control element, exact dissipativity rule and saturation, the loop's
timing and sensor chain, the true maximum of |q1 − qs| over every sample after the
transient), with the status of the gains — an answer, not a crash:

- ``"unstable"``: the loop linearised at rest with its declared delay has a mode on or
  outside the unit circle, or the simulated loop diverges (non-finite also with the RK4
  step halved twice: ``REFINE`` — a stiff hysteresis at high stroke velocity can make a
  fixed step diverge where the loop itself does not, e.g. the Bouc–Wen damper at
  large skyhook gains with one substep; a semi-active seat cannot diverge), or its
  oscillation grows or persists: after the record the base comes smoothly to rest (its
  velocity decays with the time constant ``RING_STOP``, no jump) and the sensors are
  noise-free, and the seat acceleration's rms over the last ``RING_WINDOW`` s of a
  ``RING_DOWN`` s ring-down is not below ``RING_RATIO`` times that over its first
  ``RING_WINDOW`` s (a limit cycle, or a growth the linearisation at rest cannot see);
- ``"margin"``: stable, but the margin rule (:class:`MarginRule`) is broken: a mode's
  damping ratio below ``min_damping`` at the declared delay or at the declared delay
  plus ``extra_delay``, or, with the abscissa rule, an abscissa above −``margin``;
- ``"ok"``: stable with the margins kept.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from workbench.closed_loop import ClosedLoop, Simulation
from workbench.errors import InputError
from workbench.limits import MAX_GAIN
from workbench.metrics import iso_picture, record_statistics
from workbench.stability import DELAY_SEARCH_MAX, LinearisedLoop, LoopMargins, Margins

__all__ = [
    "GainEvaluation",
    "GainEvaluator",
    "MarginRule",
    "MARGIN_TOL",
    "ring_down",
    "ring_down_motion",
    "demand_within_range",
    "record_spread",
    "free_response_grows",
    "confirm_delay_margin",
]

MARGIN_TOL = 1e-6  # the NLP meets the margin constraints to its tolerance (1/s, or ζ)
#: The ISO 2631-1 picture every evaluated point carries (workbench.metrics.iso_picture).
ISO_KEYS = (
    "crest_factor",
    "vdv_ratio",
    "mtvv_ratio",
    "mtvv_aw",
    "vdv_aw",
    "rms_unweighted",
    "peak_acceleration",
)
RING_DOWN = 2.0  # s of ring-down after the record
RING_STOP = 0.05  # s: time constant of the base's velocity coming to rest in the ring-down
RING_WINDOW = 0.4  # s: the windows compared
RING_RATIO = 0.9  # the last window's rms at or above this fraction of the first: grows
RING_FLOOR = 1e-9  # m/s²: accelerations below this are at rest (round-off)
FREE_OFFSET = 1e-4  # m: the seat's offset a free response starts from (linear regime)
REFINE = (2, 4)  # substep factors a non-finite simulation is tried again with


@dataclass(frozen=True)
class MarginRule:
    """The robust stability rule a design's points must keep (``[pareto]``).

    Attributes
    ----------
    min_damping
        Least damping ratio ζ_min of every mode (–, in [0, 1)).
    extra_delay
        The rule also holds with this much more dead time than declared, s (≥ 0).
    margin
        Abscissa rule σ_min, 1/s: every mode's equivalent real part ≤ −σ_min; ``None``:
        off.
    """

    min_damping: float = 0.1
    extra_delay: float = 0.005
    margin: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.min_damping, (int, float)) and 0 <= self.min_damping < 1):
            raise InputError(
                f"[pareto] min_damping: {self.min_damping!r}; expected a damping ratio in [0, 1)"
            )
        if not (
            isinstance(self.extra_delay, (int, float))
            and math.isfinite(self.extra_delay)
            and self.extra_delay >= 0
        ):
            raise InputError(f"[pareto] extra_delay: {self.extra_delay!r}; expected >= 0 s")
        if self.margin is not None and not (math.isfinite(self.margin) and self.margin >= 0):
            raise InputError(f"[pareto] margin: {self.margin} 1/s must be >= 0")

    def describe(self) -> dict[str, float | None]:
        """Plain data (ζ_min, extra delay in s, abscissa margin in 1/s or ``None``)."""
        return {
            "min_damping": self.min_damping,
            "extra_delay": self.extra_delay,
            "margin": self.margin,
        }


@dataclass(frozen=True)
class GainEvaluation:
    """The exact model at one gain pair (gains N/m and N s/m, lengths m).

    Attributes
    ----------
    k1, k2
        The gains.
    tfe
        Frequency-weighted transmissibility factor.
    travel
        The design's travel kind (maximum |q1 − qs| for the Pareto front), m.
    travel_rms, travel_max
        rms and maximum of q1 − qs, m.
    abscissa
        Equivalent abscissa max ln|z| / T_c of the sampled loop linearised at rest with
        its declared delay, 1/s (:class:`workbench.stability.LinearisedLoop`).
    end_stop_contacts
        Entries into the buffers.
    status
        ``"ok"``, ``"margin"`` or ``"unstable"`` (module docstring).
    force_peak, force_rms
        Peak and rms of the force on mass 1 from the element and the buffers, N.
    input_peak, input_rms
        Peak and rms of the element's input (largest over its channels), in
        ``input_unit``.
    input_unit
        Unit of the element's input (A, Pa, N).
    damping_min
        Least damping ratio of the linearised loop's modes at the declared delay (–).
    damping_min_extra
        The same with the rule's extra delay added (–).
    delay_margin
        Largest extra delay keeping the linearised loop stable, s (NaN: not computed;
        :data:`workbench.stability.DELAY_SEARCH_MAX`: at least that).
    gain_margin
        Largest factor on the command's feedback keeping it stable (–; NaN: not
        computed or unstable; :data:`workbench.stability.GAIN_SEARCH_MAX`: at least).
    delay_margin_confirmed
        Simulations of the loop agree with the delay margin (:func:`confirm_delay_margin`:
        its free response decays with 0.9 of it added and grows with 1.1), or ``None``
        (not computed, or a margin at the search's limit or zero).
    crest_factor, vdv_ratio, mtvv_ratio, mtvv_aw, vdv_aw, rms_unweighted, peak_acceleration
        The ISO 2631-1 picture beside TFE (:func:`workbench.metrics.iso_picture`): the
        seat's weighted crest factor, VDV and MTVV seat/base, seat MTVV/a_w and
        VDV/(a_w T^¼), the unweighted rms to 80 Hz (m/s²) and peak (m/s²) of the seat.
    design
        The seat's own parameters the gains were evaluated with, where a front varies
        them (``{"cs": N/m, "ds": N s/m}``; empty otherwise).
    parameters
        The controller's parameters evaluated, ``{name: value}`` (``k1``, ``k2`` for
        eq. 4.14; ``k1``, ``k2`` above are NaN for another structure).
    demand_within_range
        Fraction of the record's samples (after the transient) whose demanded force the
        element can deliver at its stroke at rest (:func:`demand_within_range`; NaN for
        an element without a force range, such as the MR damper, whose reachable force
        depends on the stroke velocity and its history).
    """

    k1: float
    k2: float
    tfe: float
    travel: float
    travel_rms: float
    travel_max: float
    abscissa: float
    end_stop_contacts: int
    status: str
    force_peak: float = math.nan
    force_rms: float = math.nan
    input_peak: float = math.nan
    input_rms: float = math.nan
    input_unit: str = ""
    damping_min: float = math.nan
    damping_min_extra: float = math.nan
    delay_margin: float = math.nan
    gain_margin: float = math.nan
    delay_margin_confirmed: bool | None = None
    crest_factor: float = math.nan
    vdv_ratio: float = math.nan
    mtvv_ratio: float = math.nan
    mtvv_aw: float = math.nan
    vdv_aw: float = math.nan
    rms_unweighted: float = math.nan
    peak_acceleration: float = math.nan
    design: dict[str, float] = field(default_factory=dict)
    demand_within_range: float = math.nan
    parameters: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Plain dict, NaN and ±inf as ``None``."""
        return {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in asdict(self).items()
        }


def record_spread(
    evaluator: GainEvaluator,
    motions: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    *k: float,
) -> dict[str, Any]:
    """One design over fresh records of the same length: the statistics every front point,
    the calibrated passive seat and a fixed input report beside their own record.

    A record on which the loop diverges counts as infinite TFE, travel and contacts.

    Parameters
    ----------
    evaluator
        The design's evaluator (its loop, transient and margin rule).
    motions
        The fresh records as (q_s in m, q̇_s in m/s, q̈_s in m/s²), each as long as the
        design's record.
    k
        The controller's parameters: (k1 N/m, k2 N s/m) of eq. 4.14 (default zeros), or
        those of the loop's structure in its ``parameter_names`` order.

    Returns
    -------
    dict
        :func:`workbench.metrics.record_statistics` (``tfe_mean``, ``tfe_p95``,
        ``travel_mean``, ``travel_p95`` in m) with ``tfe_spread`` and ``travel_spread``
        ([min, max]) and ``contacts_mean`` (end-stop contacts per record); ``{}``
        without records.
    """
    if not motions:
        return {}
    k = k or (0.0, 0.0)
    tfes, travels, contacts = [], [], []
    for motion in motions:
        sim, _ = evaluator.simulate_motion(motion, *k)
        if not (np.all(np.isfinite(sim.deflection)) and np.all(np.isfinite(sim.weighted_seat))):
            tfes.append(math.inf)
            travels.append(math.inf)
            contacts.append(math.inf)
            continue
        tfes.append(sim.tfe)
        travels.append(sim.travel.max)
        contacts.append(sim.end_stop_contacts)
    return record_statistics(tfes, travels) | {
        "tfe_spread": (min(tfes), max(tfes)),
        "travel_spread": (min(travels), max(travels)),
        "contacts_mean": float(np.mean(contacts)),
    }


def demand_within_range(loop: ClosedLoop, sim: Simulation, tolerance: float = 1e-6) -> float:
    """Fraction of samples whose demanded force the element can deliver at its stroke.

    The demanded element force is −F_a,desired (tension positive, eq. 4.14's force on
    mass 1 with the sign turned); the reachable range at stroke x = q1 − qs is the
    element's ``force_range(x)`` (the muscle pair: one muscle at 0, the other at the
    maximum pressure), taken on 101 strokes over the record's range and interpolated.
    Samples after the transient; ``tolerance`` N of slack at the range's ends.

    Parameters
    ----------
    loop
        The closed loop the simulation ran in (its element and parameters).
    sim
        The simulated record (with ``force_desired_N`` among its extra channels).
    tolerance
        Slack at the ends of the reachable range, N.

    Returns
    -------
    float
        The fraction (–), or NaN for an element without a force range
        (:meth:`workbench.actuators.base.ControlElement.force_range` is None).
    """
    el = loop.element
    if el is None or "force_desired_N" not in sim.extra:
        return math.nan
    p = np.asarray(loop.strategy.parameters, dtype=float)
    if el.force_range(0.0, p) is None:
        return math.nan
    i0 = int(round(sim.transient * sim.fs))
    d = np.asarray(sim.deflection[i0:], dtype=float)
    demand = -np.asarray(sim.extra["force_desired_N"][i0:], dtype=float)
    if d.size == 0 or not (np.all(np.isfinite(d)) and np.all(np.isfinite(demand))):
        return math.nan
    xs = np.linspace(d.min(), d.max(), 101) if d.max() > d.min() else np.array([d[0]])
    ranges = np.array([el.force_range(float(x), p) for x in xs])
    if xs.size == 1:
        lo, hi = np.full(d.size, ranges[0, 0]), np.full(d.size, ranges[0, 1])
    else:
        lo, hi = np.interp(d, xs, ranges[:, 0]), np.interp(d, xs, ranges[:, 1])
    return float(np.mean((demand >= lo - tolerance) & (demand <= hi + tolerance)))


def ring_down_motion(
    qs: float, qs_dot: float, fs: float, hold_velocity: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The base coming smoothly to rest after a record: ``RING_DOWN`` s at ``fs``.

    From the record's last displacement ``qs`` (m) and velocity ``qs_dot`` (m/s), the
    velocity decays with the time constant ``RING_STOP`` (no jump): q̇_s = q̇_end e^{−t/T},
    q_s = q_end + q̇_end T (1 − e^{−t/T}). Returns displacement, velocity, acceleration.

    With ``hold_velocity`` the base keeps its last velocity instead (no acceleration):
    for a body whose links hang on the cab, a base moving at constant speed excites
    nothing, while stopping a base that a braking pulse left at 5 m/s within ``RING_STOP``
    would be a 100 m/s² shock of the ring-down's own making.

    Parameters
    ----------
    qs
        The record's last base displacement, m.
    qs_dot
        Its last base velocity, m/s.
    fs
        Sample rate, Hz.
    hold_velocity
        Keep the last velocity instead of coming to rest.
    """
    n = int(round(RING_DOWN * fs))
    if hold_velocity:
        t = np.arange(n) / fs
        return float(qs) + float(qs_dot) * t, np.full(n, float(qs_dot)), np.zeros(n)
    decay = np.exp(-np.arange(n) / fs / RING_STOP)
    velocity = float(qs_dot) * decay
    return float(qs) + float(qs_dot) * RING_STOP * (1 - decay), velocity, -velocity / RING_STOP


def ring_down(seat_acc: np.ndarray, fs: float) -> bool:
    """Whether the seat's oscillation grows or persists over a ring-down (module docstring).

    Parameters
    ----------
    seat_acc
        The seat acceleration over the ring-down, m/s².
    fs
        Its sample rate, Hz.

    Returns
    -------
    bool
        ``True`` when it does not decay (or is not finite).
    """
    acc = np.asarray(seat_acc, dtype=float)
    if not np.all(np.isfinite(acc)):
        return True
    w = int(round(RING_WINDOW * fs))
    first = float(np.sqrt(np.mean(acc[:w] ** 2)))
    last = float(np.sqrt(np.mean(acc[-w:] ** 2)))
    return last > RING_FLOOR and last >= RING_RATIO * first


def free_response_grows(loop: ClosedLoop, gains: tuple[float, float], seconds: float = 3.0) -> bool:
    """Whether the loop's free response from a small seat offset grows (noise-free, base
    at rest): the seat acceleration's rms over the last second above that over the second
    before. The acceleration, not the deflection: a slow, well-damped mode (the
    accelerometer's high-pass near zero net stiffness, 0.1 Hz) swings the deflection
    between windows; in the acceleration it weighs ω² less than the ringing mode a delay
    destabilises.

    Parameters
    ----------
    loop
        The closed loop (any timing).
    gains
        (k1 N/m, k2 N s/m).
    seconds
        Length of the response, s (at least 2).
    """
    n = int(round(seconds * loop.fs))
    one = int(round(loop.fs))
    x0 = loop.initial_state()
    x0[0] = FREE_OFFSET
    zero = np.zeros(n)
    sim = loop.simulate(zero, zero, zero, 0.0, gains=gains, noise=False, x0=x0)
    a = sim.seat_acc
    if not np.all(np.isfinite(a)):
        return True
    last = float(np.sqrt(np.mean(a[-one:] ** 2)))
    before = float(np.sqrt(np.mean(a[-2 * one : -one] ** 2)))
    return last > before


def confirm_delay_margin(
    loop: ClosedLoop, gains: tuple[float, float], margin: float, spread: float = 0.1
) -> bool | None:
    """A delay margin (s) confirmed by simulations of the loop itself: its free response
    decays with (1 − ``spread``) of the margin added to its delay and grows with
    (1 + ``spread``) of it. ``None`` when the margin is the search's limit (nothing to
    cross) or zero (unstable already). The loops are simulated in CasADi's virtual
    machine (short records do not repay a compile).

    Parameters
    ----------
    loop
        The closed loop whose free response is simulated.
    gains
        (k1, k2), N/m and N s/m.
    margin
        The delay margin to confirm, s.
    spread
        Relative distance either side of the margin that is simulated (–).
    """
    if not (0 < margin < DELAY_SEARCH_MAX):
        return None
    t = loop.timing
    below = loop._copy(timing=t.with_delay(t.delay + (1 - spread) * margin), compiled=False)
    above = loop._copy(timing=t.with_delay(t.delay + (1 + spread) * margin), compiled=False)
    return (not free_response_grows(below, gains)) and free_response_grows(above, gains)


class GainEvaluator:
    """Evaluates gains of one system on its exact model over one record.

    Parameters
    ----------
    loop
        The exact closed loop.
    motion
        ``(qs, qs_dot, base_acc)``, m, m/s, m/s².
    transient
        Initial time excluded from the metrics, s.
    rule
        The margin rule (default :class:`MarginRule` ()).
    travel_kind
        Which travel ``travel`` reports: ``max``, ``peak_to_peak`` or ``rms``.
    margin_loop
        The loop the margins are read from, when not ``loop`` itself: for an element with
        hysteresis (Bouc–Wen), the loop with its memoryless surrogate, since rate-
        independent memory states are neutrally stable at rest by construction.
    """

    def __init__(
        self,
        loop: ClosedLoop,
        motion: tuple[np.ndarray, np.ndarray, np.ndarray],
        transient: float,
        rule: MarginRule | None = None,
        travel_kind: str = "max",
        margin_loop: ClosedLoop | None = None,
    ) -> None:
        self.loop = loop
        self.motion = tuple(np.asarray(a, dtype=float) for a in motion)
        self.transient = transient
        self.rule = rule if rule is not None else MarginRule()
        self.travel_kind = travel_kind
        self.margin_loop = margin_loop
        self.count = 0
        self._finer: dict[int, ClosedLoop] = {}
        self._linear: LinearisedLoop | None = None
        self._constraints: LoopMargins | None = None

    @property
    def linear(self) -> LinearisedLoop:
        """The linearised loop the margins are read from (built on first use)."""
        if self._linear is None:
            self._linear = LinearisedLoop(self.margin_loop or self.loop)
        return self._linear

    @property
    def constraints(self) -> LoopMargins:
        """The margin rule as the NLP's constraint function g(k) ≤ 0."""
        if self._constraints is None:
            lin = self.linear
            self._constraints = LoopMargins(
                lin,
                [lin.delay, lin.delay + self.rule.extra_delay],
                self.rule.min_damping,
                self.rule.margin,
            )
        return self._constraints

    def abscissa(self, *k: float) -> float:
        """Equivalent abscissa of the sampled loop at rest at k, 1/s.

        Parameters
        ----------
        k
            The controller's parameters: (k1 N/m, k2 N s/m) of eq. 4.14, or those of the
            loop's structure in its ``parameter_names`` order.
        """
        k = np.array(k, dtype=float)
        if not np.all(np.isfinite(k)):
            return math.inf
        return self.linear.abscissa(k)

    def keeps_margin(self, *k: float) -> bool:
        """Whether k keeps the margin rule (stable, ζ_min at both delays, abscissa).

        Parameters
        ----------
        k
            The controller's parameters: (k1 N/m, k2 N s/m) of eq. 4.14, or those of the
            loop's structure in its ``parameter_names`` order.
        """
        k = np.array(k, dtype=float)
        if not np.all(np.isfinite(k)):
            return False
        return self._rule_status(k)[0] == "ok"

    def _rule_status(self, k: np.ndarray) -> tuple[str, float, float, float]:
        if self.loop.element is None:
            # The passive seat has no feedback: the rule (a guard on the controller's loop)
            # does not apply; its modes are the body's on c_s, d_s (stable for positive
            # values), and their least damping ratio is reported.
            lam = np.linalg.eigvals(self.loop.plant.A)
            alpha = float(lam.real.max())
            zeta = float(np.min(-lam.real / np.abs(lam)))
            return ("ok" if alpha < 0 else "unstable"), alpha, zeta, zeta
        lin, rule = self.linear, self.rule
        alpha = lin.abscissa(k)
        zmin = lin.damping_min(k)
        zext = lin.damping_min(k, lin.delay + rule.extra_delay)
        if not (math.isfinite(alpha) or alpha == -math.inf) or alpha >= 0:
            return "unstable", alpha, zmin, zext
        ok = zmin >= rule.min_damping - MARGIN_TOL and zext >= rule.min_damping - MARGIN_TOL
        if rule.margin is not None:
            ok = ok and alpha <= -rule.margin + MARGIN_TOL
        return ("ok" if ok else "margin"), alpha, zmin, zext

    def margins(self, *k: float) -> Margins:
        """Least damping ratio, delay margin (s) and gain margin (–) at k.

        Parameters
        ----------
        k
            The controller's parameters: (k1 N/m, k2 N s/m) of eq. 4.14, or those of the
            loop's structure in its ``parameter_names`` order.
        """
        return self.linear.margins(np.array(k, dtype=float))

    def simulate(self, *k: float) -> Simulation:
        """The exact model's simulation of the record at k.

        Parameters
        ----------
        k
            The controller's parameters: (k1 N/m, k2 N s/m) of eq. 4.14, or those of the
            loop's structure in its ``parameter_names`` order.
        """
        return self._run(k)[0]

    def simulate_motion(
        self, motion: tuple[np.ndarray, np.ndarray, np.ndarray], *k: float
    ) -> tuple[Simulation, bool]:
        """Another record of the same length (e.g. a fresh seed) at k: its
        simulation and whether its ring-down grows (see :meth:`_run`).

        Parameters
        ----------
        motion
            The record as (q_s in m, q̇_s in m/s, q̈_s in m/s²).
        k
            The controller's parameters: (k1 N/m, k2 N s/m) of eq. 4.14, or those of the
            loop's structure in its ``parameter_names`` order.
        """
        sim, tail = self._run(k, motion)
        return sim, ring_down(tail, sim.fs)

    def _run(self, k: tuple, motion: tuple | None = None) -> tuple[Simulation, np.ndarray]:
        """The record and, in the same simulation, the ring-down after it (noise-free):
        the record's samples are those of a simulation of the record alone (the ring-down
        starts from the record's last base displacement and velocity), and the loop's
        simulator is compiled once for both."""
        qs, qs_dot, acc = self.motion if motion is None else motion
        n = qs.size
        # links on the cab: a base at constant speed is at rest for the body (see there)
        cab = self.loop.plant.anchors == "cab"
        tail = ring_down_motion(qs[-1], qs_dot[-1], self.loop.fs, hold_velocity=cab)
        ext = [np.concatenate([a, b]) for a, b in zip((qs, qs_dot, acc), tail, strict=True)]
        self.count += 1
        sim = self.loop.simulate(*ext, self.transient, gains=k, noise_samples=n)
        for factor in REFINE:  # a fixed step that diverges is halved before blaming the loop
            if np.all(np.isfinite(sim.deflection)) and np.all(np.isfinite(sim.seat_acc)):
                break
            if factor not in self._finer:
                self._finer[factor] = self.loop._copy(substeps=factor * self.loop.substeps)
            sim = self._finer[factor].simulate(*ext, self.transient, gains=k, noise_samples=n)
        return sim.head(n), sim.seat_acc[n:]

    def __call__(self, *theta: float, margins: bool = False) -> GainEvaluation:
        """Evaluate the controller's parameters: metrics and status; with ``margins``
        also the delay and gain margins (a search on the linearisation, about a second).

        Parameters
        ----------
        theta
            (k1 N/m, k2 N s/m) of eq. 4.14, or the parameters of the loop's structure in
            its ``parameter_names`` order.
        margins
            Also the delay and gain margins.
        """
        structure = self.loop.structure
        if len(theta) != structure.n_parameters:
            raise InputError(
                f"{len(theta)} parameter value(s) for a controller of "
                f"{list(structure.parameter_names)}"
            )
        k = np.array(theta, dtype=float)
        named = dict(zip(structure.parameter_names, (float(v) for v in k), strict=True))
        k1, k2 = (float(k[0]), float(k[1])) if structure.is_default else (math.nan, math.nan)
        nan = math.nan
        if not np.all(np.isfinite(k)):
            return GainEvaluation(
                k1, k2, nan, nan, nan, nan, math.inf, 0, "unstable", parameters=named
            )
        if np.abs(k).max() > MAX_GAIN:  # an answer would be a number of nothing
            raise InputError(
                f"parameters {named}: beyond the limit of {MAX_GAIN:g} in size (no seat "
                "suspension has gains this large)"
            )
        status, alpha, zmin, zext = self._rule_status(k)
        extra: dict[str, Any] = {"damping_min": zmin, "damping_min_extra": zext}
        extra["parameters"] = named
        if margins:
            m = self.margins(*k)
            extra |= {
                "delay_margin": m.delay_margin,
                "gain_margin": m.gain_margin,
                "delay_margin_confirmed": confirm_delay_margin(
                    self.margin_loop or self.loop, tuple(k), m.delay_margin
                ),
            }
        if status == "unstable":
            return GainEvaluation(k1, k2, nan, nan, nan, nan, alpha, 0, "unstable", **extra)
        sim, tail = self._run(tuple(k))
        finite = np.all(np.isfinite(sim.weighted_seat)) and np.all(np.isfinite(sim.deflection))
        if not finite or ring_down(tail, sim.fs):
            return GainEvaluation(k1, k2, nan, nan, nan, nan, alpha, 0, "unstable", **extra)
        tr = sim.travel
        kinds = {"max": tr.max, "peak_to_peak": tr.peak_to_peak, "rms": tr.rms}
        i0 = int(round(self.transient * sim.fs))
        force = sim.force[i0:]
        inputs = [np.asarray(v)[i0:] for name, v in sim.extra.items() if name.startswith("u_")]
        el = self.loop.element
        unit = el.inputs[0].unit if el is not None and el.inputs else ""
        iso = iso_picture(sim.seat_acc, sim.base_acc, sim.fs, sim.weighting, sim.transient)
        extra |= {key: iso[key] for key in ISO_KEYS}
        extra["demand_within_range"] = demand_within_range(self.loop, sim)
        return GainEvaluation(
            k1,
            k2,
            sim.tfe,
            kinds[self.travel_kind],
            tr.rms,
            tr.max,
            alpha,
            sim.end_stop_contacts,
            status,
            force_peak=float(np.abs(force).max()),
            force_rms=float(np.sqrt(np.mean(force**2))),
            input_peak=float(max(np.abs(u).max() for u in inputs)) if inputs else math.nan,
            input_rms=float(max(np.sqrt(np.mean(u**2)) for u in inputs)) if inputs else math.nan,
            input_unit=unit,
            **extra,
        )
