"""Small-signal frequency response from the command input to the element force
(paper Fig. 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd

from workbench.actuators.base import ControlElement
from workbench.actuators.mr_damper.laws import (
    rk4_step,
)
from workbench.errors import InputError


# -- frequency response (paper Fig. 6) ---------------------------------------------------
@dataclass(frozen=True)
class FrequencyResponse:
    """Small-signal gain from the command input to the element force.

    Attributes
    ----------
    element
        Model name.
    frequencies_hz
        Frequencies (Hz).
    magnitude
        |δF/δu| (N per input unit, N/A for a damper).
    phase_deg
        Phase of δF/δu (degrees, unwrapped).
    bandwidth_hz
        −3 dB bandwidth (Hz): the lowest frequency at which the magnitude falls to
        1/√2 of its value at the lowest frequency of the grid; None if it does not
        within the grid.
    working_point
        Bias input, stroke velocity (m/s), stroke (m), settling time (s), state.
    """

    element: str
    frequencies_hz: np.ndarray = field(repr=False)
    magnitude: np.ndarray = field(repr=False)
    phase_deg: np.ndarray = field(repr=False)
    bandwidth_hz: float | None
    working_point: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """Plain-data form (lists of floats)."""
        return {
            "element": self.element,
            "bandwidth_hz": self.bandwidth_hz,
            "working_point": self.working_point,
            "frequencies_hz": [float(f) for f in self.frequencies_hz],
            "magnitude": [float(m) for m in self.magnitude],
            "phase_deg": [float(p) for p in self.phase_deg],
        }

    def to_frame(self) -> pd.DataFrame:
        """Table with columns frequency_hz, magnitude, phase_deg."""
        return pd.DataFrame(
            {
                "frequency_hz": self.frequencies_hz,
                "magnitude": self.magnitude,
                "phase_deg": self.phase_deg,
            }
        )


def working_point_state(
    element: ControlElement,
    p: np.ndarray,
    bias: float,
    velocity: float,
    stroke: float,
    settle: float,
    step: float = 1e-4,
) -> np.ndarray:
    """Internal state after sliding at a constant stroke velocity at a constant input.

    The element starts from :meth:`~ControlElement.initial_state` at the stroke
    ``stroke − velocity·settle`` and slides at ``velocity`` (m/s) for ``settle`` (s) with
    the input held at ``bias``, integrated by :func:`rk4_step` (sub-step ``step``, s),
    so the stroke ends at ``stroke`` (m).

    Parameters
    ----------
    element
        The element to fit.
    p
        Parameter vector (SI), in the order of :attr:`parameters`.
    bias
        Input held during the sliding (A for a damper).
    velocity
        Stroke velocity of the sliding (m/s).
    stroke
        Stroke at the end of the sliding (m).
    settle
        Sliding time (s).
    step
        RK4 sub-step (s).

    Returns
    -------
    numpy.ndarray
        The state at the end (units of the element's states).
    """
    ns = len(element.states)
    x_start = stroke - velocity * settle
    u0 = np.array([bias], dtype=float)
    s0 = np.array(ca.DM(element.initial_state(x_start, velocity, u0, p))).ravel()
    if ns == 0:
        return s0
    n = max(1, int(math.ceil(settle / step)))
    h = settle / n

    def rhs(s: Any, w: Any, rho: Any) -> Any:
        return element.dynamics(s, rho[0:1], w[0], w[1], rho[1:])

    one = rk4_step(rhs, ns, 2, 1 + len(p), 1, "working_point_step")
    sim = one.mapaccum(n)
    t = np.linspace(0.0, settle, n + 1)
    x = x_start + velocity * t
    w = np.vstack([x, np.full_like(x, velocity)])
    traj = sim(s0, w[:, :-1], w[:, 1:], h, np.concatenate([[bias], p]))
    return np.array(traj[:, -1]).ravel()


def _linearise(
    element: ControlElement,
    s_wp: np.ndarray,
    u0: float,
    stroke: float,
    velocity: float,
    pv: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A = ∂f/∂s``, ``B = ∂f/∂u``, ``C = ∂F/∂s``, ``D = ∂F/∂u`` at the working point."""
    ns = len(element.states)
    s = ca.SX.sym("s", ns)
    u = ca.SX.sym("u", 1)
    x = ca.SX.sym("x")
    v = ca.SX.sym("v")
    psym = ca.SX.sym("p", len(pv))
    ds = element.dynamics(s, u, x, v, psym)
    f = element.force(s, u, x, v, psym)
    lin = ca.Function(
        "linearise",
        [s, u, x, v, psym],
        [ca.jacobian(ds, s), ca.jacobian(ds, u), ca.jacobian(f, s), ca.jacobian(f, u)],
    )
    a, b, c, d = (np.array(m, dtype=float) for m in lin(s_wp, u0, stroke, velocity, pv))
    return a, b, c, d


def _bandwidth(freqs: np.ndarray, mag: np.ndarray) -> float | None:
    """−3 dB bandwidth (Hz) relative to the lowest grid frequency, or None."""
    bandwidth = None
    target = mag[0] / math.sqrt(2.0)
    below = np.nonzero(mag <= target)[0]
    if below.size and below[0] > 0:
        k = below[0]
        # log-log interpolation between the bracketing grid points
        lf = np.interp(
            math.log(target),
            [math.log(mag[k]), math.log(mag[k - 1])],
            [math.log(freqs[k]), math.log(freqs[k - 1])],
        )
        bandwidth = float(math.exp(lf))
    return bandwidth


def frequency_response(
    element: ControlElement,
    p: np.ndarray | None = None,
    *,
    bias: float | None = None,
    velocity: float = 0.05,
    stroke: float = 0.0,
    settle: float = 0.2,
    frequencies: np.ndarray | None = None,
) -> FrequencyResponse:
    """Gain from a small input modulation to the element force at a working point.

    Working point: the element slides at the constant stroke velocity ``velocity``
    through the stroke ``stroke`` with the input held at ``bias``, after ``settle``
    seconds of such sliding from its initial state (for the Bouc–Wen damper: the
    hysteresis saturated on its loading branch, z at its plateau). The dynamics and the
    force law are linearised there with CasADi Jacobians in the state and the input
    (``A = ∂f/∂s``, ``B = ∂f/∂u``, ``C = ∂F/∂s``, ``D = ∂F/∂u``, with the stroke advancing
    at ``velocity``; the Jacobians do not depend on the drift of x − y), and
    ``G(jω) = C (jω I − A)⁻¹ B + D``.

    Parameters
    ----------
    element
        A single-input control element.
    p
        Parameter vector (SI); default the element's values.
    bias
        Bias input (A for a damper); default the middle of the input range.
    velocity
        Stroke velocity at the working point (m/s), default 0.05 m/s.
    stroke
        Stroke at the working point (m), default 0.
    settle
        Sliding time before the working point (s), default 0.2 s.
    frequencies
        Frequencies (Hz), default 60 points log-spaced from 0.1 Hz to 1 kHz.

    Returns
    -------
    FrequencyResponse
    """
    if len(element.inputs) != 1:
        raise InputError(f"frequency_response: {element.name!r} has more than one input")
    pv = element.parameter_vector() if p is None else np.asarray(p, dtype=float)
    lo, hi = element.input_bounds()
    u0 = float((lo[0] + hi[0]) / 2) if bias is None else float(bias)
    freqs = np.logspace(-1, 3, 60) if frequencies is None else np.asarray(frequencies, dtype=float)
    if freqs.ndim != 1 or freqs.size == 0 or np.any(freqs <= 0):
        raise InputError("frequency_response: frequencies must be positive Hz values")
    s_wp = working_point_state(element, pv, u0, velocity, stroke, settle)
    ns = len(element.states)
    a, b, c, d = _linearise(element, s_wp, u0, stroke, velocity, pv)
    g = np.empty(freqs.size, dtype=complex)
    eye = np.eye(ns)
    for k, fk in enumerate(freqs):
        jw = 2j * np.pi * fk
        resp = d.astype(complex)
        if ns:
            resp = resp + c @ np.linalg.solve(jw * eye - a, b)
        g[k] = resp[0, 0]
    mag = np.abs(g)
    phase = np.degrees(np.unwrap(np.angle(g)))
    bandwidth = _bandwidth(freqs, mag)
    wp = {
        "bias": u0,
        "input_unit": element.inputs[0].unit,
        "velocity_m_s": float(velocity),
        "stroke_m": float(stroke),
        "settle_s": float(settle),
        "state": {name: float(val) for name, val in zip(element.states, s_wp, strict=True)},
        "eigenvalues_1_s": [complex(e).real for e in np.linalg.eigvals(a)] if ns else [],
    }
    return FrequencyResponse(element.name, freqs, mag, phase, bandwidth, wp)
