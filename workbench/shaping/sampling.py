"""Exact sampling of linear systems driven by white noise (:mod:`workbench.shaping`).

The covariance-matched discretisation x[k+1] = Φ x[k] + w[k], Φ = e^{A T},
E[w wᵀ] = Q_d = ∫_0^T e^{Aτ} B Bᵀ e^{Aᵀτ} dτ (Van Loan's matrix exponential), started
from a draw of the stationary covariance, run in modal coordinates (one
``scipy.signal.lfilter`` recursion per eigenvalue, in chunks) with its residual checked,
and a plain loop where the eigenvectors are too ill-conditioned for that.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal

from workbench.errors import InputError

__all__ = ["covariance_discretization", "stationary_covariance", "white_noise_response"]

_CHUNK = 1 << 16  # samples per chunk of white_noise_response
_RESIDUAL_TOL = 1e-9  # relative residual of the modal recursion accepted as exact


def _positive(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"{key} = {value!r}: expected a number")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise InputError(f"{key} = {value!r}: expected a finite number > 0")
    return x


def stationary_covariance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stationary state covariance P of ẋ = A x + B n, n unit-intensity white noise.

    Solves A P + P Aᵀ + B Bᵀ = 0 (``scipy.linalg.solve_continuous_lyapunov``) and
    symmetrises the result.

    Parameters
    ----------
    a
        State matrix (n × n), Hurwitz.
    b
        Noise input matrix (n × m).

    Returns
    -------
    numpy.ndarray
        P (n × n), in the squared units of the states.
    """
    p = scipy.linalg.solve_continuous_lyapunov(a, -b @ b.T)
    return 0.5 * (p + p.T)


def covariance_discretization(
    a: np.ndarray, b: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ẋ = A x + B n for unit-intensity white noise n.

    x[k+1] = Φ x[k] + w[k] with Φ = e^{A T} and w[k] ~ N(0, Q_d),
    Q_d = ∫_0^T e^{Aτ} B Bᵀ e^{Aᵀτ} dτ, from one matrix exponential (Van Loan 1978):
    expm([[−A, B Bᵀ], [0, Aᵀ]] T) = [[·, M12], [0, M22]], Φ = M22ᵀ, Q_d = Φ M12.

    Parameters
    ----------
    a, b
        Continuous-time matrices (n × n, n × m).
    dt
        Sample interval T, s.

    Returns
    -------
    phi, qd : numpy.ndarray
        Φ and Q_d (symmetric, n × n).
    """
    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a * dt
    m[:n, n:] = b @ b.T * dt
    m[n:, n:] = a.T * dt
    e = scipy.linalg.expm(m)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    return phi, 0.5 * (qd + qd.T)


def _psd_root(q: np.ndarray) -> np.ndarray:
    """L with L Lᵀ = Q for a symmetric positive semi-definite Q (eigenvalues clipped at 0).

    Directions whose variance is below 1e-15 of the largest are left out (they carry no
    noise that double precision can represent).
    """
    lam, vec = np.linalg.eigh(q)
    keep = lam > 1e-15 * max(float(lam.max()), 0.0)
    return vec[:, keep] * np.sqrt(lam[keep])


def white_noise_response(
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    fs: float,
    n_samples: int,
    seed: int,
    x0: np.ndarray | str = "stationary",
) -> np.ndarray:
    """Sampled outputs y = C x of ẋ = A x + B n driven by seeded unit-intensity white noise.

    Exact in distribution at the samples (covariance-matched discretisation,
    :func:`covariance_discretization`); with ``x0="stationary"`` the initial state is a
    draw from the stationary covariance, so the record is stationary from its first
    sample. The recursion runs in modal coordinates of the balanced Φ, one
    ``scipy.signal.lfilter`` per eigenvalue, in chunks of 65 536 samples; each chunk's
    residual |x[k+1] − Φ x[k] − w[k]| (at its first and last steps and 256 random ones)
    is checked against 1e-9 of the state's size, and a chunk that fails it is
    recomputed by the plain recursion.

    Parameters
    ----------
    a, b, c
        Continuous-time matrices (n × n, n × m, p × n); A Hurwitz for a stationary start.
    fs
        Sample rate, Hz.
    n_samples
        Number of samples.
    seed
        Seed of ``numpy.random.default_rng``: the initial state first, then the noise.
    x0
        ``"stationary"``, or an initial state (n,), e.g. zeros.

    Returns
    -------
    numpy.ndarray
        y at t_k = k/fs, shape (p, n_samples), in the units of C x.
    """
    a, b, c = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (a, b, c))
    fs = _positive(fs, "fs")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed = {seed!r}: expected an integer >= 0")
    rng = np.random.default_rng(int(seed))
    state = _initial_state(a, b, x0, rng)
    phi, qd = covariance_discretization(a, b, 1.0 / fs)
    root = _psd_root(qd)
    modal = _modal_form(phi, root)
    out = np.empty((c.shape[0], n_samples))
    check_rng = np.random.default_rng(0)  # where the residual is checked (not the noise)
    k0 = 0
    while k0 < n_samples:
        m = min(_CHUNK, n_samples - k0)
        e = rng.standard_normal((root.shape[1], m))  # w[k] = root e[k]
        y = None
        if modal is not None:
            y, x_end = _modal_chunk(modal, phi, root, c, state, e, check_rng)
        if y is None:  # plain recursion (slow, exact)
            y, x_end = _plain_chunk(phi, root, c, state, e)
        out[:, k0 : k0 + m] = y
        state = phi @ x_end + root @ e[:, -1]
        k0 += m
    return out


def _initial_state(
    a: np.ndarray, b: np.ndarray, x0: np.ndarray | str, rng: np.random.Generator
) -> np.ndarray:
    """The initial state: a draw of the stationary covariance, or ``x0`` itself."""
    if isinstance(x0, str):
        if x0 != "stationary":
            raise InputError(f"x0 = {x0!r}: expected 'stationary' or a state vector")
        if np.max(np.linalg.eigvals(a).real) >= 0:
            raise InputError("x0 = 'stationary' needs a stable system (Hurwitz A)")
        x = _psd_root(stationary_covariance(a, b))
        return x @ rng.standard_normal(x.shape[1])
    return np.asarray(x0, dtype=float).reshape(a.shape[0])


def _modal_form(phi: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """Modal coordinates of the balanced Φ (Φ = T Φ_b T⁻¹, Φ_b = V Λ V⁻¹): the
    eigenvalues, x → η, η → x and the η noise from e (real and imaginary parts); ``None``
    when V is singular."""
    phi_b, t_bal = scipy.linalg.matrix_balance(phi, permute=False, separate=True)
    scale = t_bal[0]
    lam, vec = np.linalg.eig(phi_b)
    try:
        vec_inv = np.linalg.inv(vec)
    except np.linalg.LinAlgError:
        return None
    to_modal = vec_inv / scale[None, :]  # η = V⁻¹ T⁻¹ x
    from_modal = scale[:, None] * vec  # x = T V η
    # η noise from e, real and imaginary parts contiguous for BLAS
    noise_re = np.ascontiguousarray((to_modal @ root).real)
    noise_im = np.ascontiguousarray((to_modal @ root).imag)
    return lam, to_modal, from_modal, noise_re, noise_im


def _modal_chunk(
    modal: tuple[np.ndarray, ...],
    phi: np.ndarray,
    root: np.ndarray,
    c: np.ndarray,
    state: np.ndarray,
    e: np.ndarray,
    check_rng: np.random.Generator,
) -> tuple[np.ndarray | None, np.ndarray]:
    """One chunk by the modal recursion: (y, the last state), y ``None`` when the
    recursion's residual check fails."""
    lam, to_modal, from_modal, noise_re, noise_im = modal
    n, m = phi.shape[0], e.shape[1]
    u = np.empty((n, m), dtype=complex)  # modal noise
    u.real = noise_re @ e
    u.imag = noise_im @ e
    eta0 = to_modal @ state
    eta = np.empty((n, m), dtype=complex)
    for i in range(n):  # η_i[k+1] = λ_i η_i[k] + u_i[k], η_i[0] = η0_i
        seq = np.concatenate(([eta0[i]], u[i, :-1]))
        eta[i] = scipy.signal.lfilter([1.0], [1.0, -lam[i]], seq)
    y = (c @ from_modal @ eta).real
    # the residual of the recursion at the chunk's ends and at 256 random steps
    idx = np.unique(np.r_[0, m - 2, check_rng.integers(0, m - 1, 256)]) if m > 1 else None
    x_end = (from_modal @ eta[:, -1]).real
    ok = np.allclose((from_modal @ eta[:, 0]).real, state, rtol=1e-9, atol=0.0)
    if idx is not None and ok:
        x_k = (from_modal @ eta[:, idx]).real
        x_k1 = (from_modal @ eta[:, idx + 1]).real
        res = x_k1 - phi @ x_k - root @ e[:, idx]
        size = max(float(np.max(np.abs(x_k))), np.finfo(float).tiny)
        ok = float(np.max(np.abs(res))) <= _RESIDUAL_TOL * size
    return (y if ok else None), x_end


def _plain_chunk(
    phi: np.ndarray, root: np.ndarray, c: np.ndarray, state: np.ndarray, e: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One chunk by the plain recursion (slow, exact): (y, the last state)."""
    w = root @ e
    n, m = phi.shape[0], e.shape[1]
    xs = np.empty((n, m))
    xs[:, 0] = state
    for k in range(m - 1):
        xs[:, k + 1] = phi @ xs[:, k] + w[:, k]
    return c @ xs, xs[:, -1]
