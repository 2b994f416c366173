"""The primary controller K y and the control-element strategy (paper §4, eqs 4.14–4.17).

Primary controller (eq. 4.14): the desired force on mass 1 is

    F_a = K y = k1 (q1 − qs) + k2 q̇1,

k1 in N/m, k2 in N s/m (docs/science.md §4: k1 < 0 adds stiffness, k1 > 0 removes it,
k2 < 0 is skyhook damping). q̇1 is measured ideally, or through the paper's
integrated-accelerometer chain (an integrator with a high-pass, §5.1 before eq. 5.11):
:class:`VelocitySensor` names the choice, :mod:`workbench.sensors` models the chain.

Control-element strategy: the desired element force ``−F_a`` (element convention of
:mod:`workbench.actuators.base`) goes through the element's inverse model, the
dissipativity rule of its kind (spring: only when F·x > 0; damper: only when F·v > 0;
otherwise the minimum input, e.g. zero coil current) and saturation at the input's
physical limits. The actual force then comes from the element's forward model with its
dynamics, in :mod:`workbench.closed_loop`.

For the NLP the switch and the clipping may be smoothed (:class:`ControlStrategy`
with ``smoothing``): the rule becomes a logistic blend of width ``smoothing`` in the
normalised product, the clip a smooth clamp. Every reported result is evaluated with
``smoothing=None``, the exact rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement
from workbench.errors import InputError
from workbench.limits import MAX_GAIN

__all__ = ["PrimaryController", "VelocitySensor", "ControlStrategy", "parse_gains", "check_gains"]


@dataclass(frozen=True)
class PrimaryController:
    """F_a = k1 (q1 − qs) + k2 q̇1 (eq. 4.14), the gains as a CasADi argument."""

    def force(self, y: ca.SX, k: ca.SX) -> ca.SX:
        """Desired force on mass 1 (N) from measurements ``y = [q1 − qs, q̇1]`` (m, m/s)
        and gains ``k = [k1, k2]`` (N/m, N s/m).

        Parameters
        ----------
        y
            Measurements [q1 − qs, q̇1], m and m/s.
        k
            Gains [k1, k2], N/m and N s/m.
        """
        return k[0] * y[0] + k[1] * y[1]  # eq. (4.14)


@dataclass(frozen=True)
class VelocitySensor:
    """How the controller measures q̇1 (m/s): the choice (the chain's dynamics, noise and
    filters: :class:`workbench.sensors.SensorChain`).

    Parameters
    ----------
    kind
        ``"ideal"`` (the state itself) or ``"accelerometer"``: an accelerometer
        integrated with a first-order high-pass, q̇1_meas = s/(s + ω_c) q̇1 (the
        paper's analog integrator with high-pass filtering, §5.1).
    highpass_hz
        Corner f_c of the high-pass, Hz (accelerometer only).
    """

    kind: str = "ideal"
    highpass_hz: float = 0.1

    def __post_init__(self) -> None:
        if self.kind not in ("ideal", "accelerometer"):
            raise InputError(f"velocity sensor {self.kind!r}: expected 'ideal' or 'accelerometer'")
        if not (math.isfinite(self.highpass_hz) and self.highpass_hz > 0):
            raise InputError(f"velocity sensor high-pass {self.highpass_hz} Hz must be positive")


@dataclass
class ControlStrategy:
    """Desired force → element input: inverse model, dissipativity rule, saturation.

    Parameters
    ----------
    element
        The control element.
    parameters
        Its parameter vector (SI), in :attr:`ControlElement.parameters` order.
    smoothing
        ``None`` for the exact rule (every reported result), or a width > 0 for the
        smoothed rule inside an NLP: the gate is ``0.5 (1 + tanh(r / smoothing))`` with
        ``r = F·v / (F_scale · v_scale)`` (damper; ``F·x / (F_scale · x_scale)`` for a
        spring), and the clip a smooth clamp of the same relative width.
    scales
        ``(F_scale N, x_scale m, v_scale m/s)`` that make the smoothing dimensionless.
    fixed
        A constant element input (its channels, SI) sent whatever the measurements: the
        element with no controller, e.g. the MR damper at a fixed current (the
        constant-input line of :mod:`workbench.constant_input`); ``None``: the strategy.
    """

    element: ControlElement
    parameters: np.ndarray
    smoothing: float | None = None
    scales: tuple[float, float, float] = (100.0, 0.01, 0.05)
    fixed: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.smoothing is not None and not self.smoothing > 0:
            raise InputError(f"smoothing {self.smoothing} must be positive (or None: exact)")

    def command(self, fa_desired: ca.SX, s: ca.SX, x: ca.SX, v: ca.SX) -> ca.SX:
        """Element input for a desired force on mass 1 ``fa_desired`` (N).

        ``s`` the element state, ``x = q1 − qs`` (m), ``v = q̇1 − q̇s`` (m/s).

        Parameters
        ----------
        fa_desired
            Desired force on mass 1, N.
        s
            The element's state.
        x
            Stroke q1 − qs, m.
        v
            Stroke velocity q̇1 − q̇s, m/s.
        """
        el, p = self.element, ca.DM(self.parameters)
        if self.fixed is not None:
            return ca.DM(np.asarray(self.fixed, dtype=float))
        f_el = -fa_desired  # element convention: tension positive
        if self.smoothing is None:
            return el.command(f_el, s, x, v, p)
        lo, hi = (ca.DM(b) for b in el.input_bounds())
        u = el.inverse(f_el, s, x, v, p)
        fs, xs, vs = self.scales
        eps = self.smoothing
        if el.kind == "damper":
            gate = 0.5 * (1 + ca.tanh(f_el * v / (fs * vs) / eps))
            u = lo + gate * (u - lo)
        elif el.kind == "spring":
            gate = 0.5 * (1 + ca.tanh(f_el * x / (fs * xs) / eps))
            u = lo + gate * (u - lo)
        return _smooth_clip(u, lo, hi, eps)


def _smooth_clip(u: ca.SX, lo: ca.DM, hi: ca.DM, eps: float) -> ca.SX:
    """Smooth clamp of ``u`` to [lo, hi], width ``eps`` of the range (softplus form)."""
    width = eps * (hi - lo)

    def softplus(z: ca.SX) -> ca.SX:
        return width * ca.log1p(ca.exp(-ca.fabs(z) / width)) + ca.fmax(z, 0)

    return lo + softplus(u - lo) - softplus(u - hi)


def parse_gains(text: str) -> tuple[float, float]:
    """Gains of eq. 4.14 from their command-line form ``"K1,K2"``.

    Parameters
    ----------
    text
        Two numbers separated by a comma: k1 in N/m, k2 in N s/m (``--gains=-5e4,-2e3``:
        with ``=``, negative gains are not taken for options).

    Returns
    -------
    tuple of float
        ``(k1, k2)``.

    Raises
    ------
    InputError
        Not exactly two finite numbers.
    """
    try:
        parts = [float(v) for v in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 2 or not all(math.isfinite(v) for v in parts):
        raise InputError(f"--gains {text!r}: expected two numbers K1,K2 (N/m, N s/m)")
    return check_gains((parts[0], parts[1]), f"--gains {text!r}")


def check_gains(gains: tuple[float, float], where: str) -> tuple[float, float]:
    """A gain pair asked for, refused when not finite or beyond ``MAX_GAIN``.

    Parameters
    ----------
    gains
        (k1 N/m, k2 N s/m).
    where
        Where the pair came from, for the message.

    Raises
    ------
    InputError
        A gain that is not finite or larger in size than :data:`workbench.limits.MAX_GAIN`.
    """
    for name, unit, value in (("k1", "N/m", gains[0]), ("k2", "N s/m", gains[1])):
        if not math.isfinite(value) or abs(value) > MAX_GAIN:
            raise InputError(
                f"{where}: {name} = {value:g} {unit} is beyond the limit of {MAX_GAIN:g} {unit} "
                "in size (no seat suspension has gains this large)"
            )
    return gains
