"""LQ baselines on equal terms: sampled at the loop's rate, with its delay and force limit.

The full-information LQ curve of :mod:`workbench.lq` is continuous, undelayed and
unsaturated, so it bounds the fronts of the real loop only loosely. This module gives
two baselines that use what the real loop has, each labelled by the information it uses:

- **discrete LQ, delay-augmented, full information**: the augmented plant of
  :mod:`workbench.stationary` (shaping filter, body, the ideal actuator's force lag,
  weighting filters) held over the controller's period T with the loop's dead time
  τ = m T + δ (the exact delayed hold of :func:`workbench.stability.delayed_hold`), on
  the state [x_j; u_{j−1}; …; u_{j−L}] (the commands in flight are known to the
  controller); ``control.dlqr`` gives u_j = −K [x_j; u_{j−1}; …] minimising
  Σ (a_w² + ρ s² + r u²) per sample; the force command is clipped at the element's
  force limit in simulation;
- **LQG from the measured signals**: the same gain on the estimate of a steady-state
  Kalman filter (``control.dlqe``) fed by the signals the loop measures, the deflection
  q1 − qs and the seat acceleration, with the white noise of the design's ``[loop]``
  sensors; the process noise is the shaping filter's white noise over one period
  (covariance-matched, :func:`workbench.shaping.covariance_discretization`).

Each design is run on seeded white noise through the shaping filter (like the LQ
curve's time-domain runs; it feeds back the shaping filter's states, so it cannot run
on a synthesised record) at the controller's rate for the design's record length, and
reports TFE, maximum and rms travel, rms force and how often the limit clipped it.

Why these states: the base weighting filter (uncontrollable, not in the cost) is left
out of the gain and the estimator, as in :mod:`workbench.lq`; it is simulated for the
TFE's reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from workbench.errors import InputError, SolverError
from workbench.jsonsafe import json_safe
from workbench.lq import DEFAULT_R, DEFAULT_WEIGHTS
from workbench.shaping import covariance_discretization
from workbench.stability import delayed_hold
from workbench.stationary import OUTPUTS, AugmentedPlant

__all__ = [
    "DelayedPlant",
    "SampledLqPoint",
    "delayed_plant",
    "discrete_lq_gain",
    "kalman_gain",
    "simulate",
    "sampled_lq_curves",
    "LABELS",
]

#: The baselines' labels: the information each uses.
LABELS = {
    "dlq": "discrete LQ, delay-augmented, full information, force-limited",
    "lqg": "LQG from measured deflection and seat acceleration, delay-augmented, force-limited",
}


@dataclass(frozen=True)
class DelayedPlant:
    """The augmented plant sampled with the loop's hold and delay (SI units).

    State ζ_j = [x_j; u_{j−1}; …; u_{j−L}] (x the augmented plant's state, the buffer
    the commands in flight): ζ_{j+1} = A ζ_j + B u_j + w_j, w_j ~ N(0, Q) on x only.

    Attributes
    ----------
    A, B, Q
        The sampled matrices.
    keep
        Indices of ζ that the gain and the estimator use (all but the base weighting
        filter).
    n_x
        States of the augmented plant (the first block of ζ).
    period
        The controller's period T, s.
    delay
        The dead time τ, s.
    rows
        Output rows of ζ: ``aw_seat``, ``aw_base``, ``travel``, ``seat_acc``, ``force``.
    """

    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    keep: np.ndarray
    n_x: int
    period: float
    delay: float
    rows: dict[str, np.ndarray]


def delayed_plant(plant: AugmentedPlant, period: float, delay: float) -> DelayedPlant:
    """Sample the augmented plant with the exact delayed hold (module docstring).

    Parameters
    ----------
    plant : AugmentedPlant
        The augmented plant with an actuator (:func:`workbench.stationary.augmented_plant`).
    period : float
        The controller's period T, s (> 0).
    delay : float
        The loop's dead time τ, s (≥ 0).

    Returns
    -------
    DelayedPlant
    """
    if not (math.isfinite(period) and period > 0):
        raise InputError(f"period {period!r} s: expected > 0")
    a, bu, bn = plant.A, plant.B_u, plant.B_noise
    phi, g_late, g_early, m = delayed_hold(a, bu, period, delay)
    _, qd = covariance_discretization(a, bn, period)
    n = a.shape[0]
    L = m + (1 if g_early is not None else 0)
    N = n + L
    A = np.zeros((N, N))
    B = np.zeros((N, 1))
    A[:n, :n] = phi

    def place(G: np.ndarray, ago: int) -> None:  # u_{j−ago} acts through G
        if ago == 0:
            B[:n] += G
        else:
            A[:n, n + ago - 1 : n + ago] += G

    place(g_late, m)
    if g_early is not None:
        place(g_early, m + 1)
    if L:
        B[n, 0] = 1.0  # the new command enters the buffer
        for j in range(1, L):
            A[n + j, n + j - 1] = 1.0
    Q = np.zeros((N, N))
    Q[:n, :n] = qd
    drop = set(plant.blocks["wd_base"])
    keep = np.array([i for i in range(N) if i not in drop])
    rows = {}
    for name in ("aw_seat", "aw_base", "travel", "seat_acc", "force"):
        r = np.zeros(N)
        r[:n] = plant.output(name)
        rows[name] = r
    rows_u = [OUTPUTS.index(k) for k in ("aw_seat", "travel", "seat_acc")]
    if np.any(plant.feedthrough_u()[rows_u] != 0):
        raise SolverError("sampled LQ: an output of the cost or the sensors feeds through from u")
    return DelayedPlant(A, B, Q, keep, n, float(period), float(delay), rows)


def discrete_lq_gain(dp: DelayedPlant, weight: float, r: float) -> np.ndarray:
    """K of u_j = −K ζ_j (zeros on the dropped states) by ``control.dlqr``.

    Per-sample cost a_w² + ρ s² + r u².

    Parameters
    ----------
    dp : DelayedPlant
        The sampled plant.
    weight : float
        ρ, s⁻⁴.
    r : float
        Control weight, kg⁻².

    Returns
    -------
    numpy.ndarray
        K, one entry per state of ζ (N per state unit).
    """
    k = dp.keep
    a, b = dp.A[np.ix_(k, k)], dp.B[k]
    cz = np.vstack([dp.rows["aw_seat"][k], dp.rows["travel"][k]])
    q = cz.T @ np.diag([1.0, float(weight)]) @ cz
    try:
        gain, _, _ = control.dlqr(a, b, q, np.array([[float(r)]]))
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as err:
        raise SolverError(
            f"discrete LQ: no stabilising solution for ρ = {weight:g} ({err})"
        ) from None
    out = np.zeros(dp.A.shape[0])
    out[k] = np.asarray(gain, dtype=float).ravel()
    return out


def kalman_gain(dp: DelayedPlant, noise: tuple[float, float]) -> np.ndarray:
    """The steady-state predictor gain of ``control.dlqe`` on the kept states.

    Parameters
    ----------
    dp : DelayedPlant
        The sampled plant.
    noise : tuple of float
        rms of the deflection (m) and seat-acceleration (m/s²) measurement noise, each
        > 0.
    """
    if not all(math.isfinite(v) and v > 0 for v in noise):
        raise InputError(
            f"LQG: sensor noise {noise} (m, m/s2) must be > 0: set [loop] deflection and "
            "accelerometer noise_rms"
        )
    k = dp.keep
    a = dp.A[np.ix_(k, k)]
    c = np.vstack([dp.rows["travel"][k], dp.rows["seat_acc"][k]])
    qn = dp.Q[np.ix_(k, k)]
    g = np.eye(k.size)
    rn = np.diag([noise[0] ** 2, noise[1] ** 2])
    try:
        gain, _, _ = control.dlqe(a, g, c, qn, rn)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as err:
        raise SolverError(f"LQG: no steady-state Kalman filter ({err})") from None
    out = np.zeros((dp.A.shape[0], 2))
    out[k] = np.asarray(gain, dtype=float)
    return out


@dataclass(frozen=True)
class SampledLqPoint:
    """One seeded run of a sampled LQ design (SI units).

    Attributes
    ----------
    kind
        ``"dlq"`` or ``"lqg"`` (:data:`LABELS`).
    weight
        ρ, s⁻⁴.
    tfe, travel, travel_rms
        TFE, maximum and rms travel (m) of the run.
    force_rms
        rms of the force (N).
    clipped
        Fraction of samples whose command the force limit clipped (–).
    """

    kind: str
    weight: float
    tfe: float
    travel: float
    travel_rms: float
    force_rms: float
    clipped: float

    def to_json(self) -> dict[str, Any]:
        """Plain dict, NaN as ``None``."""
        return json_safe(self.__dict__ | {"label": LABELS[self.kind]})


def simulate(
    dp: DelayedPlant,
    gain: np.ndarray,
    n_samples: int,
    seed: int,
    force_limit: float,
    kalman: np.ndarray | None = None,
    noise: tuple[float, float] = (0.0, 0.0),
) -> dict[str, float]:
    """Run the sampled loop on seeded white noise from rest, the command clipped.

    With ``kalman`` the controller acts on the estimate of the predictor
    ζ̂_{j+1} = A ζ̂_j + B u_j + L (y_j − C ζ̂_j), y the measured deflection and seat
    acceleration with seeded white noise of the rms ``noise`` (m, m/s²).

    Parameters
    ----------
    dp : DelayedPlant
        The sampled plant.
    gain : numpy.ndarray
        K of u_j = −K ζ_j (:func:`discrete_lq_gain`).
    n_samples : int
        Samples of the run (at the controller's rate).
    seed : int
        Seed of the process (and measurement) noise.
    force_limit : float
        Clip of the force command, N.
    kalman : numpy.ndarray or None
        The predictor gain (:func:`kalman_gain`) for the LQG; ``None``: full information.
    noise : tuple of float
        rms of the deflection (m) and seat-acceleration (m/s²) measurement noise.

    Returns
    -------
    dict
        ``tfe``, ``travel`` (m), ``travel_rms`` (m), ``force_rms`` (N), ``clipped`` (–);
        NaN where the run diverges. The first tenth of the record is excluded.
    """
    rng = np.random.default_rng(int(seed))
    N = dp.A.shape[0]
    lam, vec = np.linalg.eigh(dp.Q[: dp.n_x, : dp.n_x])  # Q is singular: one noise input
    root = vec * np.sqrt(np.clip(lam, 0.0, None))
    w = rng.standard_normal((n_samples, dp.n_x)) @ root.T
    v = rng.standard_normal((n_samples, 2)) * np.asarray(noise, dtype=float)
    A, b = dp.A, dp.B[:, 0]
    rows = np.vstack([dp.rows[k] for k in ("aw_seat", "aw_base", "travel", "force")])
    C = np.vstack([dp.rows["travel"], dp.rows["seat_acc"]])
    z = np.zeros(N)
    zh = np.zeros(N)
    out = np.empty((n_samples, 4))
    clipped = 0
    for j in range(n_samples):
        u = -float(gain @ (z if kalman is None else zh))
        if abs(u) > force_limit:
            u = math.copysign(force_limit, u)
            clipped += 1
        out[j] = rows @ z
        if kalman is not None:
            y = C @ z + v[j]
            zh = A @ zh + b * u + kalman @ (y - C @ zh)
        z = A @ z + b * u
        z[: dp.n_x] += w[j]
        if not np.all(np.isfinite(z)) or np.abs(z).max() > 1e12:
            nan = math.nan
            return {"tfe": nan, "travel": nan, "travel_rms": nan, "force_rms": nan, "clipped": nan}
    i0 = n_samples // 10
    o = out[i0:]
    rms = np.sqrt(np.mean(o**2, axis=0))
    return {
        "tfe": float(rms[0] / rms[1]),
        "travel": float(np.abs(o[:, 2]).max()),
        "travel_rms": float(rms[2]),
        "force_rms": float(rms[3]),
        "clipped": clipped / n_samples,
    }


def sampled_lq_curves(
    plant: AugmentedPlant,
    period: float,
    delay: float,
    force_limit: float,
    duration: float,
    seed: int,
    noise: tuple[float, float] = (0.0, 0.0),
    weights: Sequence[float] | np.ndarray | None = None,
    r: float = DEFAULT_R,
) -> dict[str, list[SampledLqPoint]]:
    """Both baselines (``dlq``, ``lqg``) over the travel weights.

    Returns only the baselines that exist: no ``lqg`` where the sensors have no noise (a
    Kalman filter of noise-free measurements is no estimate) or no steady-state filter
    exists. (:func:`workbench.compare.sampled_lq_baselines` takes these values from a
    design.)

    Parameters
    ----------
    plant : AugmentedPlant
        The LQ curve's augmented plant (:attr:`workbench.lq.LqCurve.plant`).
    period : float
        The controller's period, s.
    delay : float
        The loop's dead time, s.
    force_limit : float
        Clip of the force command, N.
    duration : float
        Length of the white-noise runs, s.
    seed : int
        The white noise's seed.
    noise : tuple of float
        rms of the deflection (m) and seat-acceleration (m/s²) measurement noise; no
        LQG unless both are > 0.
    weights : sequence of float or None
        ρ values, s⁻⁴ (default :data:`workbench.lq.DEFAULT_WEIGHTS`).
    r : float
        Control weight, kg⁻² (the LQ curve's).
    """
    rho = np.asarray(DEFAULT_WEIGHTS if weights is None else weights, dtype=float)
    dp = delayed_plant(plant, period, delay)
    n = int(round(float(duration) / period))
    out: dict[str, list[SampledLqPoint]] = {"dlq": []}
    L = None
    if all(v > 0 for v in noise):  # without sensor noise there is no LQG to speak of
        try:
            L = kalman_gain(dp, noise)
            out["lqg"] = []
        except SolverError:
            L = None
    for w in rho:
        K = discrete_lq_gain(dp, float(w), r)
        res = simulate(dp, K, n, seed, force_limit)
        out["dlq"].append(SampledLqPoint("dlq", float(w), **res))
        if L is not None:
            res = simulate(dp, K, n, seed, force_limit, kalman=L, noise=noise)
            out["lqg"].append(SampledLqPoint("lqg", float(w), **res))
    return out
