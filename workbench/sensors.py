"""The sensor chain of the loop: what the controller measures, and how (docs/science.md §8).

The primary controller (eq. 4.14) reads two signals:

- the suspension deflection q1 − qs (m), from a stroke sensor;
- the seat velocity q̇1 (m/s): by default from an accelerometer on the seat, integrated
  by an analog integrator with a high-pass, v = 1/(s + ω_c) a, the paper's chain (§4,
  §5.1); ``velocity = "ideal"`` reads the state q̇1 itself, a named idealisation.

Each sensor may carry

- noise: white, seeded, held over each plant sample, of a stated rms (m for the stroke
  sensor, m/s² for the accelerometer), added to the sensor's physical signal;
- an anti-alias filter: an analog Butterworth low-pass of stated order and corner on
  that signal (noise included), before the sampler (and, for the accelerometer, before
  the integrator).

So the measured velocity is v = H_aa(s) / (s + ω_c) (q̈1 + n_a) and the measured stroke
d = H_aa(s) (q1 − qs + n_d). The chain is continuous (analog) and is integrated with the
body by the closed loop's RK4 (:mod:`workbench.closed_loop`); the controller samples
its outputs. The noise sequences are part of the loop's input rows
(:meth:`SensorChain.noise`), seeded by ``noise_seed`` and the channel, so the same
design gives the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.signal

from workbench.controller import VelocitySensor
from workbench.errors import InputError

__all__ = ["SensorSpec", "SensorChain", "butterworth"]


def butterworth(order: int, corner_hz: float) -> tuple[np.ndarray, ...]:
    """State space (A, B, C, D) of an analog Butterworth low-pass with unit DC gain.

    Parameters
    ----------
    order
        Filter order (≥ 1).
    corner_hz
        −3 dB corner, Hz.

    Returns
    -------
    tuple of numpy.ndarray
        ``A`` (order × order, 1/s), ``B`` (order × 1), ``C`` (1 × order), ``D`` (1 × 1).
    """
    wc = 2 * math.pi * corner_hz
    z, p, k = scipy.signal.butter(order, wc, btype="low", analog=True, output="zpk")
    A, B, C, D = scipy.signal.zpk2ss(z, p, k)
    return tuple(np.asarray(m, dtype=float) for m in (A, B, C, D))


@dataclass(frozen=True)
class SensorSpec:
    """The imperfections of one sensor.

    Parameters
    ----------
    noise_rms
        Rms of the white noise added to the signal, in the signal's unit (m for the
        stroke sensor, m/s² for the accelerometer); 0 for none.
    antialias_hz
        Corner of the analog anti-alias Butterworth low-pass, Hz, or ``None`` for none.
    antialias_order
        Order of that filter (1 to 8).
    """

    noise_rms: float = 0.0
    antialias_hz: float | None = None
    antialias_order: int = 2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.noise_rms) and self.noise_rms >= 0):
            raise InputError(f"noise_rms {self.noise_rms} is negative; expected >= 0")
        if self.antialias_hz is not None and not (
            math.isfinite(self.antialias_hz) and self.antialias_hz > 0
        ):
            raise InputError(f"antialias_hz {self.antialias_hz} Hz must be positive")
        order = self.antialias_order
        if isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= 8:
            raise InputError(f"antialias_order {order!r}; expected an integer from 1 to 8")

    @property
    def n_filter(self) -> int:
        """States of the anti-alias filter (its order, or 0)."""
        return 0 if self.antialias_hz is None else self.antialias_order

    def filter_matrices(self) -> tuple[np.ndarray, ...] | None:
        """(A, B, C, D) of the anti-alias filter, or ``None``."""
        if self.antialias_hz is None:
            return None
        return butterworth(self.antialias_order, self.antialias_hz)

    def describe(self, unit: str) -> dict[str, object]:
        """Plain data: noise (in ``unit``) and the filter.

        Parameters
        ----------
        unit : str
            Unit of the measured quantity and of its noise rms (e.g. ``"m"``).
        """
        return {
            "noise_rms": self.noise_rms,
            "noise_unit": unit,
            "antialias_hz": self.antialias_hz,
            "antialias_order": self.antialias_order if self.antialias_hz is not None else None,
        }


@dataclass(frozen=True)
class SensorChain:
    """What the controller measures: the stroke and the seat velocity.

    Parameters
    ----------
    velocity
        How q̇1 is measured: ``VelocitySensor("accelerometer", f_c)`` (the default, the
        paper's integrated accelerometer with its high-pass corner f_c) or
        ``VelocitySensor("ideal")``.
    deflection
        The stroke sensor's noise and anti-alias filter.
    accelerometer
        The accelerometer's noise and anti-alias filter (used with the accelerometer).
    noise_seed
        Seed of the sensors' noise sequences.
    """

    velocity: VelocitySensor = field(default_factory=lambda: VelocitySensor("accelerometer"))
    deflection: SensorSpec = field(default_factory=SensorSpec)
    accelerometer: SensorSpec = field(default_factory=SensorSpec)
    noise_seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.velocity, VelocitySensor):
            raise InputError(f"velocity sensor {self.velocity!r}: expected a VelocitySensor")
        if self.velocity.kind == "ideal" and self.accelerometer != SensorSpec():
            raise InputError(
                "the accelerometer's noise and filter need velocity = 'accelerometer' "
                "(the ideal velocity has no accelerometer)"
            )

    # -- what the export and the reports read ------------------------------------------------
    @property
    def kind(self) -> str:
        """``"ideal"`` or ``"accelerometer"`` (the velocity measurement)."""
        return self.velocity.kind

    @property
    def highpass_hz(self) -> float:
        """High-pass corner of the accelerometer's integrator, Hz."""
        return self.velocity.highpass_hz

    @property
    def ideal(self) -> bool:
        """Whether the chain measures both signals ideally (no accelerometer, noise, filter)."""
        return self.kind == "ideal" and self.deflection == SensorSpec()

    # -- layout --------------------------------------------------------------------------
    @property
    def _accel(self) -> bool:
        return self.kind == "accelerometer"

    @property
    def n_states(self) -> int:
        """Continuous states: stroke filter, accelerometer filter, integrator."""
        n = self.deflection.n_filter
        if self._accel:
            n += self.accelerometer.n_filter + 1
        return n

    @property
    def noise_channels(self) -> tuple[str, ...]:
        """The noisy signals, in the order of the loop's noise rows."""
        out = []
        if self.deflection.noise_rms > 0:
            out.append("deflection")
        if self._accel and self.accelerometer.noise_rms > 0:
            out.append("accelerometer")
        return tuple(out)

    def noise(self, n: int) -> np.ndarray:
        """The noise sequences, one row per :attr:`noise_channels`, ``n`` samples (seeded).

        Parameters
        ----------
        n : int
            Number of samples.
        """
        rows = []
        for j, name in enumerate(self.noise_channels):
            spec = self.deflection if name == "deflection" else self.accelerometer
            rng = np.random.default_rng([int(self.noise_seed), j + 1])
            rows.append(spec.noise_rms * rng.standard_normal(int(n)))
        return np.array(rows).reshape(len(rows), int(n))

    def _noise_of(self, noise: ca.SX, name: str) -> ca.SX:
        ch = self.noise_channels
        return noise[ch.index(name)] if name in ch else ca.SX(0)

    # -- the model -----------------------------------------------------------------------
    def output(self, xi: ca.SX, d: ca.SX, q1_dot: ca.SX, noise: ca.SX) -> tuple[ca.SX, ca.SX]:
        """The measured stroke (m) and velocity (m/s) at a sampling instant.

        Parameters
        ----------
        xi
            The chain's states.
        d
            True deflection q1 − qs, m.
        q1_dot
            True seat velocity, m/s.
        noise
            This sample's noise values (:attr:`noise_channels`).
        """
        nd = self.deflection.n_filter
        fm = self.deflection.filter_matrices()
        if fm is None:
            d_meas = d + self._noise_of(noise, "deflection")
        else:
            d_meas = (ca.DM(fm[2]) @ xi[:nd])[0]
        v_meas = xi[self.n_states - 1] if self._accel else q1_dot
        return d_meas, v_meas

    def dynamics(self, xi: ca.SX, d: ca.SX, q1_ddot: ca.SX, noise: ca.SX) -> ca.SX:
        """d xi / dt from the true deflection (m), seat acceleration (m/s²) and the noise.

        Parameters
        ----------
        xi : casadi.SX
            The chain's states.
        d : casadi.SX
            True deflection q1 − qs, m.
        q1_ddot : casadi.SX
            True seat acceleration, m/s².
        noise : casadi.SX
            This sample's noise values (:attr:`noise_channels`).
        """
        parts = []
        nd = self.deflection.n_filter
        fm = self.deflection.filter_matrices()
        if fm is not None:
            A, B = ca.DM(fm[0]), ca.DM(fm[1])
            parts.append(A @ xi[:nd] + B * (d + self._noise_of(noise, "deflection")))
        if self._accel:
            a = q1_ddot + self._noise_of(noise, "accelerometer")
            na = self.accelerometer.n_filter
            fa = self.accelerometer.filter_matrices()
            if fa is not None:
                za = xi[nd : nd + na]
                parts.append(ca.DM(fa[0]) @ za + ca.DM(fa[1]) * a)
                a = (ca.DM(fa[2]) @ za)[0]
            wc = 2 * math.pi * self.highpass_hz
            parts.append(a - wc * xi[self.n_states - 1])  # v' = a − ω_c v: v = a / (s + ω_c)
        return ca.vertcat(*parts) if parts else ca.SX.zeros(0, 1)

    def fastest_rate(self) -> float:
        """Largest |pole| of the chain's filters, rad/s (0 without filters)."""
        rate = 0.0
        for spec in (self.deflection, self.accelerometer):
            if spec.antialias_hz is not None:
                rate = max(rate, 2 * math.pi * spec.antialias_hz)
        if self._accel:
            rate = max(rate, 2 * math.pi * self.highpass_hz)
        return rate

    def velocity_response(self, f_hz: np.ndarray) -> np.ndarray:
        """Frequency response of the measured velocity to the true q̇1 (noise-free), –.

        v / q̇1 = H_aa(iω) · iω / (iω + ω_c) with the accelerometer, 1 for the ideal sensor.

        Parameters
        ----------
        f_hz : numpy.ndarray
            Frequencies, Hz.
        """
        s = 2j * math.pi * np.asarray(f_hz, dtype=float)
        if not self._accel:
            return np.ones_like(s)
        h = s / (s + 2 * math.pi * self.highpass_hz)
        fa = self.accelerometer.filter_matrices()
        if fa is not None:
            A, B, C, D = fa
            eye = np.eye(A.shape[0])
            h = h * np.array([(C @ np.linalg.solve(si * eye - A, B) + D)[0, 0] for si in s])
        return h

    def describe(self) -> dict[str, object]:
        """What the loop assumes of its sensors (plain data, SI units)."""
        out: dict[str, object] = {
            "velocity": self.kind,
            "velocity_highpass_hz": self.highpass_hz if self._accel else None,
            "deflection": self.deflection.describe("m"),
            "noise_seed": self.noise_seed,
        }
        if self._accel:
            out["accelerometer"] = self.accelerometer.describe("m/s2")
        return out
