"""Shocks and manoeuvres added to a design's base motion (a braking pulse, a bump).

Random vibration is only half of a vehicle seat's life: braking and acceleration pulses
and bumps end-stop a seat that random input never does. A design's ``[excitation]`` may
list such events:

```toml
[[excitation.events]]
kind = "pulse"          # braking
shape = "trapezoid"
amplitude = -2.0        # m/s²
duration = 3.0          # s
time = 40.0             # s from the start of the record
ramp = 0.3              # s

[[excitation.events]]
kind = "bump"
shape = "half_sine"
amplitude = 6.0
duration = 0.08
time = 70.0
```

Each event is a base-acceleration pulse a_e(t) (m/s²): a half-sine of the given peak
over ``duration``, or a trapezoid reaching ``amplitude`` after a linear ``ramp`` (s) and
leaving it by the same ramp. It is added **after** the drift-removal high-pass, so the
filter does not shrink it; its velocity and displacement are added alike, as the exact
integrals of the pulse (closed forms below), so the three stay consistent derivatives of
each other and a braking pulse leaves the base moving at its new speed (the body's links
should then hang on the cab: ``anchors = "cab"``). ``kind`` names what the event stands
for (``pulse``: braking or accelerating; ``bump``: a road obstacle); the shape is what
is simulated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import InputError
from workbench.tomlfile import Section

__all__ = ["Event", "KINDS", "SHAPES", "parse_events", "event_motion"]

KINDS = ("pulse", "bump")
SHAPES = ("half_sine", "trapezoid")


@dataclass(frozen=True)
class Event:
    """One base-acceleration event (SI units).

    Parameters
    ----------
    kind
        ``"pulse"`` (braking or accelerating) or ``"bump"``.
    shape
        ``"half_sine"`` or ``"trapezoid"``.
    amplitude
        Peak acceleration, m/s² (negative: braking in +x).
    duration
        Length of the pulse, s.
    time
        Its start, s from the start of the record.
    ramp
        Trapezoid only: rise and fall time, s (at most half the duration).
    """

    kind: str
    shape: str
    amplitude: float
    duration: float
    time: float
    ramp: float = 0.0

    def acceleration(self, t: np.ndarray) -> np.ndarray:
        """a_e(t), m/s².

        Parameters
        ----------
        t : numpy.ndarray
            Time, s.
        """
        tau = np.asarray(t, dtype=float) - self.time
        a, d = self.amplitude, self.duration
        inside = (tau >= 0) & (tau <= d)
        if self.shape == "half_sine":
            return np.where(inside, a * np.sin(np.pi * np.clip(tau, 0, d) / d), 0.0)
        r = self.ramp
        up = np.clip(tau / r, 0.0, 1.0) if r > 0 else (tau >= 0).astype(float)
        down = np.clip((d - tau) / r, 0.0, 1.0) if r > 0 else (tau <= d).astype(float)
        return np.where(inside, a * np.minimum(up, down), 0.0)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """v_e(t) = ∫ a_e, m/s (exact).

        Parameters
        ----------
        t : numpy.ndarray
            Time, s.
        """
        tau = np.asarray(t, dtype=float) - self.time
        a, d = self.amplitude, self.duration
        if self.shape == "half_sine":
            tt = np.clip(tau, 0.0, d)
            return a * d / np.pi * (1 - np.cos(np.pi * tt / d))
        return _trapezoid_integral(tau, a, d, self.ramp, 1)

    def displacement(self, t: np.ndarray) -> np.ndarray:
        """x_e(t) = ∫∫ a_e, m (exact).

        Parameters
        ----------
        t : numpy.ndarray
            Time, s.
        """
        tau = np.asarray(t, dtype=float) - self.time
        a, d = self.amplitude, self.duration
        if self.shape == "half_sine":
            tt = np.clip(tau, 0.0, d)
            inside = a * d / np.pi * (tt - d / np.pi * np.sin(np.pi * tt / d))
            after = np.maximum(tau - d, 0.0) * (2 * a * d / np.pi)
            return np.where(tau < 0, 0.0, inside + after)
        return _trapezoid_integral(tau, a, d, self.ramp, 2)

    @property
    def peak(self) -> float:
        """The stated peak acceleration, m/s²."""
        return self.amplitude

    def describe(self) -> dict[str, Any]:
        """Plain data."""
        return {
            "kind": self.kind,
            "shape": self.shape,
            "amplitude_m_per_s2": self.amplitude,
            "duration_s": self.duration,
            "time_s": self.time,
            "ramp_s": self.ramp if self.shape == "trapezoid" else None,
            "velocity_change_m_per_s": float(
                self.velocity(np.array([self.time + self.duration]))[0]
            ),
        }


def _trapezoid_integral(tau: np.ndarray, a: float, d: float, r: float, order: int) -> np.ndarray:
    """First (order 1) or second (order 2) integral of the trapezoid from its start.

    The trapezoid as a sum of four ramps: a/r [R(τ) − R(τ − r) − R(τ − d + r) + R(τ − d)]
    with R(s) = max(s, 0); R integrates to max(s, 0)²/2 and max(s, 0)³/6. A ramp r = 0
    is the rectangle a [H(τ) − H(τ − d)], integrating to max(s, 0) and max(s, 0)²/2.
    """
    if r > 0:
        p = order + 1
        f = math.factorial(p)

        def ramp(s: np.ndarray) -> np.ndarray:
            return np.maximum(s, 0.0) ** p / f

        return a / r * (ramp(tau) - ramp(tau - r) - ramp(tau - d + r) + ramp(tau - d))
    f = math.factorial(order)
    return a * (np.maximum(tau, 0.0) ** order - np.maximum(tau - d, 0.0) ** order) / f


def parse_events(raw: Any, where: str, source: str, record_length: float | None) -> tuple:
    """The ``[excitation] events`` list as :class:`Event` objects.

    Parameters
    ----------
    raw
        The list of tables from the design file.
    where
        Key path for messages (``"[excitation] events"``).
    source
        The design file.
    record_length
        The record's length, s, when known at load (a synthesised record), else None.

    Raises
    ------
    InputError
        Naming the event and the key: an unknown kind, shape or key, a non-positive
        duration, a negative time, a ramp over half the duration, a non-finite amplitude,
        or an event that does not end within the record.
    """
    if not isinstance(raw, list):
        raise InputError(f"{where}: expected a list of tables {{ kind, shape, ... }}", source)
    out = []
    for i, item in enumerate(raw):
        key = f"{where}[{i}]"
        sec = Section(item, key, source, "path")
        sec.expect(("kind", "shape", "amplitude", "duration", "time", "ramp"))
        kind = sec.get("kind", str, what=f"one of {list(KINDS)}")
        if kind not in KINDS:
            raise sec.error("kind", f"{kind!r}; expected one of {list(KINDS)}")
        shape = sec.get("shape", str, "half_sine", f"one of {list(SHAPES)}")
        if shape not in SHAPES:
            raise sec.error("shape", f"{shape!r}; expected one of {list(SHAPES)}")
        vals = {
            "amplitude": sec.number("amplitude", unit="m/s²"),
            "duration": sec.number("duration", unit="s", minimum=0, exclusive=True),
            "time": sec.number("time", unit="s", minimum=0),
            "ramp": sec.number("ramp", None, "s"),
        }
        if vals["ramp"] is None:
            vals["ramp"] = 0.1 * vals["duration"] if shape == "trapezoid" else 0.0
        if not 0 <= vals["ramp"] <= vals["duration"] / 2:
            raise sec.error("ramp", f"{vals['ramp']:g} s; expected 0 to half the duration")
        end = vals["time"] + vals["duration"]
        if record_length is not None and end > record_length:
            raise InputError(
                f"{key}: the event ends at {end:g} s, after the record's {record_length:g} s",
                source,
            )
        out.append(Event(kind, shape, **vals))
    return tuple(out)


def event_motion(
    events: tuple[Event, ...], t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The events' summed acceleration (m/s²), velocity (m/s) and displacement (m) at t.

    Parameters
    ----------
    events : tuple of Event
        The events to sum.
    t : numpy.ndarray
        Time, s.

    Returns
    -------
    acceleration, velocity, displacement : numpy.ndarray
        m/s², m/s, m at ``t``.
    """
    acc = np.zeros_like(t, dtype=float)
    vel = np.zeros_like(acc)
    disp = np.zeros_like(acc)
    for e in events:
        acc += e.acceleration(t)
        vel += e.velocity(t)
        disp += e.displacement(t)
    return acc, vel, disp
