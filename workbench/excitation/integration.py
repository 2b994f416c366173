"""Drift-free integration of base acceleration to velocity and displacement.

Drift-free integration (``integrate``)
--------------------------------------
Integrating a measured or synthesised acceleration twice drifts. The workbench (as
the paper does for its measured velocity: paper §4 before eq. 4.10, and §5.1) applies a
Butterworth high-pass H_hp(s) of stated corner f_c and order n ≥ 2 to all three
signals, so that they remain exact derivatives of each other::

    a = H_hp(s) a_raw,   v = H_hp(s)/s a_raw,   x = H_hp(s)/s² a_raw,
    H_hp(s) = s^n / D(s),   D(s) the Butterworth polynomial of order n at ω_c = 2π f_c

All three come from one state-space of order n (controllable form of 1/D(s), whose
last two states are x and v), discretised exactly for an input that is linear between
samples (first-order hold, one matrix exponential), and run vectorised in modal
coordinates (one first-order recursion per Butterworth pole, ``scipy.signal.lfilter``)
from a zero initial state. For n = 2 the displacement has a finite DC gain 1/ω_c²; for
n ≥ 3 it has none. The start is a transient of a few 1/(ω_c) that a study discards.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import pandas as pd
import scipy.linalg
import scipy.signal

from workbench.errors import InputError
from workbench.excitation._checks import _number

__all__ = ["BaseMotion", "highpass_state_space", "integrate"]


@dataclass(frozen=True, eq=False)
class BaseMotion:
    """Base acceleration, velocity and displacement, consistent derivatives of each other.

    Attributes
    ----------
    t
        Time, s (t_j = j/fs).
    acceleration
        High-passed base acceleration a = H_hp(s) a_raw, m/s².
    velocity
        Base velocity v = H_hp(s)/s a_raw, m/s.
    displacement
        Base displacement x = H_hp(s)/s² a_raw, m.
    fs
        Sample rate, Hz.
    highpass_hz
        Corner of the Butterworth drift-removal high-pass, Hz.
    order
        Its order (>= 2).
    """

    t: np.ndarray
    acceleration: np.ndarray
    velocity: np.ndarray
    displacement: np.ndarray
    fs: float
    highpass_hz: float
    order: int

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    def summary(self) -> dict[str, Any]:
        """Sample rate (Hz), corner (Hz), order, samples and rms of a (m/s²), v (m/s), x (m)."""
        return {
            "fs_hz": self.fs,
            "highpass_hz": self.highpass_hz,
            "highpass_order": self.order,
            "n_samples": self.n_samples,
            "rms_acceleration_m_per_s2": float(np.sqrt(np.mean(self.acceleration**2))),
            "rms_velocity_m_per_s": float(np.sqrt(np.mean(self.velocity**2))),
            "rms_displacement_m": float(np.sqrt(np.mean(self.displacement**2))),
        }

    def to_json(self, samples: bool = False) -> str:
        """:meth:`summary` as JSON; with ``samples=True`` the time series as well (SI).

        Parameters
        ----------
        samples : bool
            Whether to include the time series t (s), a (m/s²), v (m/s) and x (m).

        Returns
        -------
        str
            The JSON text.
        """
        out = self.summary()
        if samples:
            out |= {k: v.tolist() for k, v in self.to_frame().items()}
        return json.dumps(out)

    def to_frame(self) -> pd.DataFrame:
        """The time series as a table (SI units in the column names)."""
        return pd.DataFrame(
            {
                "t_s": self.t,
                "acceleration_m_per_s2": self.acceleration,
                "velocity_m_per_s": self.velocity,
                "displacement_m": self.displacement,
            }
        )


def _highpass_matrices(
    highpass_hz: float, order: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the drift-removal filter; outputs [a, v, x], input a_raw."""
    wc = 2.0 * np.pi * highpass_hz
    # Butterworth high-pass H(s) = s^n / D(s), D monic: [1, d1, …, dn]
    _, den = scipy.signal.butter(order, wc, btype="highpass", analog=True)
    den = np.asarray(den, dtype=float) / den[0]
    n = order
    # controllable form of 1/D(s): ξ1 = a_raw/D, ξ(i+1) = dξi/dt, so ξn = v, ξ(n−1) = x
    a = np.zeros((n, n))
    a[:-1, 1:] = np.eye(n - 1)
    a[-1, :] = -den[1:][::-1]
    b = np.zeros((n, 1))
    b[-1, 0] = 1.0
    c = np.zeros((3, n))
    c[0, :] = a[-1, :]  # a = s^n ξ1 = dξn/dt = −Σ d_i ξ… + a_raw
    c[1, -1] = 1.0
    c[2, -2] = 1.0
    d = np.array([[1.0], [0.0], [0.0]])
    return a, b, c, d


def _check_highpass(highpass_hz: Any, order: Any) -> tuple[float, int]:
    hp = _number(highpass_hz, "highpass_hz", None)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or int(order) < 2:
        raise InputError(
            f"order = {order!r}: expected an integer >= 2 (with order 1 the displacement "
            "H_hp(s)/s² is improper and drifts)"
        )
    if int(order) > 8:
        raise InputError(f"order = {order!r}: expected an integer from 2 to 8")
    return hp, int(order)


def highpass_state_space(highpass_hz: float, order: int = 2) -> control.StateSpace:
    """The drift-removal high-pass as one state-space: input a_raw, outputs [a, v, x].

    a = H_hp(s) a_raw, v = H_hp(s)/s a_raw, x = H_hp(s)/s² a_raw with H_hp the
    Butterworth high-pass of the given corner and order (module docstring). The states
    are ξ1 … ξn with ξ1 = a_raw/D(s) and ξ(i+1) = dξi/dt; the last two are x and v.

    Parameters
    ----------
    highpass_hz
        Corner frequency f_c, Hz (> 0).
    order
        Butterworth order n, 2 … 8.

    Returns
    -------
    control.StateSpace
        Continuous-time, inputs ``["a_raw"]`` (m/s²), outputs ``["a", "v", "x"]``
        (m/s², m/s, m), states ``["hp1", …, "x", "v"]``.

    Raises
    ------
    InputError
        A corner <= 0 or an order outside 2 … 8.

    Examples
    --------
    >>> sys = highpass_state_space(0.2, 2)
    >>> sys.output_labels
    ['a', 'v', 'x']
    """
    hp, n = _check_highpass(highpass_hz, order)
    a, b, c, d = _highpass_matrices(hp, n)
    states = [f"hp{i + 1}" for i in range(n - 2)] + ["x", "v"]
    return control.ss(
        a, b, c, d, inputs=["a_raw"], outputs=["a", "v", "x"], states=states, name="drift_highpass"
    )


def _foh_discretise(
    a: np.ndarray, b: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Φ, Γ0, Γ1 with ξ[k+1] = Φ ξ[k] + (Γ0 − Γ1) u[k] + Γ1 u[k+1], exact for linear u.

    Γ0 = ∫0^T e^{As} ds B and Γ1 = ∫0^T e^{As} (T − s)/T ds B, read from one matrix
    exponential of [[A T, B T, 0], [0, 0, 1], [0, 0, 0]].
    """
    n = a.shape[0]
    m = np.zeros((n + 2, n + 2))
    m[:n, :n] = a * dt
    m[:n, n] = b[:, 0] * dt
    m[n, n + 1] = 1.0
    e = scipy.linalg.expm(m)
    return e[:n, :n], e[:n, n], e[:n, n + 1]


def integrate(acc: np.ndarray, fs: float, highpass_hz: float = 0.2, order: int = 2) -> BaseMotion:
    """Drift-free base velocity and displacement from an acceleration record.

    The same Butterworth high-pass is applied to acceleration, velocity and
    displacement (module docstring), discretised exactly for an input linear between
    samples, run vectorised from a zero state.

    Parameters
    ----------
    acc
        Raw acceleration a_raw, m/s², 1-D, finite, at least 2 samples.
    fs
        Sample rate, Hz (> 0).
    highpass_hz
        Corner f_c of the high-pass, Hz (> 0, below fs/2). Suspension travel depends on
        it (docs/science.md §1): state it with every result.
    order
        Butterworth order n, 2 … 8 (n = 1 lets the displacement drift).

    Returns
    -------
    BaseMotion
        t (s), acceleration (m/s²), velocity (m/s), displacement (m), fs, corner, order.

    Raises
    ------
    InputError
        Bad samples, sample rate, corner or order.

    Examples
    --------
    >>> m = integrate(np.zeros(100), 100.0)
    >>> m.highpass_hz, m.order, float(m.t[-1])
    (0.2, 2, 0.99)
    """
    fs = _number(fs, "fs", None)
    hp, n = _check_highpass(highpass_hz, order)
    if hp >= fs / 2:
        raise InputError(f"highpass_hz = {hp} Hz: expected below fs/2 = {fs / 2} Hz")
    u = _checked_record(acc)
    dt = 1.0 / fs
    a, b, c, d = _highpass_matrices(hp, n)
    xi = _modal_states(a, b, hp, dt, u)
    k = np.arange(u.size)
    out = c @ xi + d @ u[None, :]
    ro = lambda arr: np.ascontiguousarray(arr)  # noqa: E731
    motion = BaseMotion(
        t=k * dt,
        acceleration=ro(out[0]),
        velocity=ro(out[1]),
        displacement=ro(out[2]),
        fs=fs,
        highpass_hz=hp,
        order=n,
    )
    for arr in (motion.t, motion.acceleration, motion.velocity, motion.displacement):
        arr.setflags(write=False)
    return motion


def _checked_record(acc: np.ndarray) -> np.ndarray:
    """``acc`` as a finite 1-D float array of >= 2 samples, else InputError."""
    try:
        u = np.asarray(acc, dtype=float)
    except (TypeError, ValueError):
        raise InputError("acc: expected an array of numbers (m/s²)") from None
    if u.ndim != 1 or u.size < 2:
        raise InputError(f"acc: shape {u.shape}; expected a 1-D record of >= 2 samples")
    if not np.isfinite(u).all():
        i = int(np.argmax(~np.isfinite(u)))
        raise InputError(f"acc[{i}] = {u[i]}: expected finite samples")
    return u


def _modal_states(a: np.ndarray, b: np.ndarray, hp: float, dt: float, u: np.ndarray) -> np.ndarray:
    """The filter's states ξ at each sample (n × N), first-order hold, from a zero state."""
    n = a.shape[0]
    phi, g0, g1 = _foh_discretise(a, b, dt)
    # modal coordinates: ξ = V η; scale the states by ω_c^i first so V is well conditioned
    wc = 2.0 * np.pi * hp
    s = np.diag(wc ** np.arange(n))
    s_inv = np.diag(wc ** -np.arange(n))
    poles, vb = np.linalg.eig(s_inv @ a @ s)
    v = s @ vb
    v_inv = np.linalg.solve(vb, s_inv)
    lam = np.diag(v_inv @ phi @ v)  # = exp(p_i T)
    h0 = v_inv @ (g0 - g1)
    h1 = v_inv @ g1
    k = np.arange(u.size)
    eta = np.empty((n, u.size), dtype=complex)
    for i in range(n):  # one first-order recursion per pole, vectorised over samples
        y = scipy.signal.lfilter([h1[i], h0[i]], [1.0, -lam[i]], u.astype(complex))
        # lfilter starts from η[0] = h1 u[0]; the zero state needs that free decay removed
        eta[i] = y - h1[i] * u[0] * lam[i] ** k
    return (v @ eta).real
