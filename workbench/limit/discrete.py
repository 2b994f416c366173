"""Exact discretisation of the limit's linear model over one plant sample, and its hold.

Over the plant sample [t_i, t_i + T] the base motion w = [q_s, q̇_s] is linear between its
samples (as the loop interpolates it, :mod:`workbench.closed_loop`) and the element's input
is held: the loop's zero-order hold at the controller's rate, shifted by the delay τ = m T +
δ (:mod:`workbench.timing`), so that u = h_{i−m−1} on [0, δ] and h_{i−m} on [δ, T], where
h_i = u_⌊i / divisor⌋ is the command held at plant sample i and h_j = u_rest for j < 0.
For this input the state map is exact (one matrix exponential per part, no integration
step):

    z_{i+1} = Φ z_i + Γ_e u_early,i + Γ_l u_late,i + Γ_0 w_i + Γ_1 w_{i+1},

from the exponential of the augmented generator [[A, B_u, B_w, 0], [0, 0, 0, 0],
[0, 0, 0, I], [0, 0, 0, 0]] acting on (z, u, w(t), ẇ) (w linear: ẇ = (w_{i+1} − w_i)/T).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from workbench.limit.model import LinearModel
from workbench.timing import LoopTiming
from workbench.weighting import DiscreteWeighting

__all__ = ["SampleMap", "HoldSchedule", "sample_map", "hold_schedule", "filter_states"]


@dataclass(frozen=True)
class SampleMap:
    """z_{i+1} = Φ z_i + Γ_e u_early + Γ_l u_late + Γ_0 w_i + Γ_1 w_{i+1} (exact).

    Attributes
    ----------
    Phi, Ge, Gl, G0, G1
        (nz, nz), (nz,), (nz,), (nz, 2), (nz, 2).
    period
        The plant sample T, s.
    fraction
        δ / T: the share of the sample before the delayed command arrives (0 when whole).
    """

    Phi: np.ndarray
    Ge: np.ndarray
    Gl: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    period: float
    fraction: float


def _part(model: LinearModel, length: float) -> tuple[np.ndarray, ...]:
    """Over one part of ``length`` s: z(b) = P z(a) + Γ_u u + Γ_w w(a) + Γ_r ẇ."""
    nz = model.nz
    big = np.zeros((nz + 5, nz + 5))
    big[:nz, :nz] = model.A
    big[:nz, nz] = model.Bu[:, 0]
    big[:nz, nz + 1 : nz + 3] = model.Bw
    big[nz + 1 : nz + 3, nz + 3 :] = np.eye(2)
    e = scipy.linalg.expm(big * length)
    return e[:nz, :nz], e[:nz, nz], e[:nz, nz + 1 : nz + 3], e[:nz, nz + 3 :]


def sample_map(model: LinearModel, period: float, delay_fraction: float = 0.0) -> SampleMap:
    """The exact map of one plant sample with the input switching at δ (s).

    Parameters
    ----------
    model
        The continuous linear model.
    period
        The plant sample T, s.
    delay_fraction
        δ, s (0 ≤ δ < T): when within the sample the delayed command arrives.

    Returns
    -------
    SampleMap
    """
    T = float(period)
    d = float(delay_fraction)
    P2, U2, W2, R2 = _part(model, T - d)
    if d <= 0:
        ge, gl = np.zeros(model.nz), U2
        # w(0) = w_i, ẇ = (w_{i+1} − w_i) / T
        g0, g1 = W2 - R2 / T, R2 / T
        return SampleMap(P2, ge, gl, g0, g1, T, 0.0)
    P1, U1, W1, R1 = _part(model, d)
    # after part 1: z_d = P1 z + U1 ue + W1 w_i + R1 ẇ; w(δ) = w_i + δ ẇ
    phi = P2 @ P1
    ge = P2 @ U1
    gl = U2
    gw = P2 @ W1 + W2  # by w_i
    gr = P2 @ R1 + W2 * d + R2  # by ẇ
    return SampleMap(phi, ge, gl, gw - gr / T, gr / T, T, d / T)


@dataclass(frozen=True)
class HoldSchedule:
    """Which command acts within each plant sample: indices into ũ = [u_rest, u_0, u_1, …].

    Attributes
    ----------
    early, late
        (n,) integer indices: the input on [0, δ] and on [δ, T] of each plant sample
        (equal when the delay is a whole number of samples).
    commands
        Number of decision commands K (u_0 … u_{K−1}) that act within the window.
    """

    early: np.ndarray
    late: np.ndarray
    commands: int


def hold_schedule(n: int, timing: LoopTiming) -> HoldSchedule:
    """The loop's hold and delay over ``n`` plant samples (:mod:`workbench.timing`).

    Parameters
    ----------
    n
        Plant samples in the window.
    timing
        The controller's rate and delay.

    Returns
    -------
    HoldSchedule
    """
    m, frac = timing.plant_delay
    div = timing.divisor
    i = np.arange(int(n))

    def held(j: np.ndarray) -> np.ndarray:
        return np.where(j >= 0, np.floor_divide(np.maximum(j, 0), div) + 1, 0)

    late = held(i - m)
    early = held(i - m - 1) if frac > 0 else late
    k = int(max(late.max(), early.max()))
    return HoldSchedule(early.astype(int), late.astype(int), k)


def filter_states(
    f: DiscreteWeighting, acc: np.ndarray, x0: np.ndarray | None = None
) -> np.ndarray:
    """(n, order) the weighting filter's states under ``acc`` (m/s²), from ``x0``.

    Parameters
    ----------
    f
        The discrete weighting filter.
    acc
        (n,) the seat acceleration, m/s².
    x0
        (order,) the first state, or ``None``: the zero state.
    """
    xf = np.zeros((acc.size, f.order))
    x = np.zeros(f.order) if x0 is None else np.asarray(x0, float).copy()
    b = f.B[:, 0]
    for i, a in enumerate(acc):
        xf[i] = x
        x = f.A @ x + b * a
    return xf
