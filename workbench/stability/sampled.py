"""The sampled loop's algebra: the exact delayed hold, the loop matrix, damping ratios.

See :mod:`workbench.stability` for how the loop is sampled and how its modes count.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from workbench.errors import InputError
from workbench.plant import Plant
from workbench.timing import split_delay

#: |z − 1| below this: a pure memory state (neutral by construction, no damping).
MEMORY_TOL = 1e-9
#: Sharpness of the KS soft minimum of the damping ratios in the NLP (–): it lies at
#: most ln(n)/ρ below the least ζ of n modes, and much closer when one mode is least.
DAMPING_RHO = 200.0
#: The NLP keeps its margin constraints this far inside the rule (ζ, and 1/s for the
#: abscissa), so that an answer Ipopt accepts to its constraint tolerance keeps the rule
#: on the exact check.
MARGIN_BACKOFF = 1e-3
#: The delay margin is searched up to this extra delay, s (a larger margin is reported
#: as this value: "at least").
DELAY_SEARCH_MAX = 0.1
#: The gain margin is searched up to this factor (a larger one is reported as this).
GAIN_SEARCH_MAX = 100.0


def primary_loop_matrix(
    plant: Plant, k1: float, k2: float, bandwidth_hz: float, sensor_hz: float | None = None
) -> np.ndarray:
    """Closed-loop matrix of the continuous linear primary loop, for analysis.

    States: the plant's x, the delivered force F (N), and, with ``sensor_hz``, the
    accelerometer chain's state ξ (q̇1_meas = q̇1 − ω_c ξ, dξ/dt = q̇1_meas). It misses
    the sampling, the delay and an element's own stiffness, which is why no margin is
    taken from it.

    Parameters
    ----------
    plant
        The LFT plant.
    k1, k2
        Gains, N/m and N s/m (eq. 4.14).
    bandwidth_hz
        The element's force bandwidth f_b, Hz: dF/dt = 2π f_b (K y − F).
    sensor_hz
        High-pass corner of the velocity sensor chain, Hz, or ``None`` (ideal).
    """
    nx = plant.nx
    wb = 2 * np.pi * bandwidth_hz
    ns = 0 if sensor_hz is None else 1
    A = np.zeros((nx + 1 + ns, nx + 1 + ns))
    A[:nx, :nx] = plant.A
    A[:nx, nx] = plant.Ba[:, 0]
    row = k1 * plant.C2[0] + k2 * plant.C2[1]
    A[nx, :nx] = wb * row
    A[nx, nx] = -wb
    if ns:
        wc = 2 * np.pi * sensor_hz
        A[nx, nx + 1] = -wb * k2 * wc
        A[nx + 1, :nx] = plant.C2[1]
        A[nx + 1, nx + 1] = -wc
    return A


def spectral_abscissa(A: np.ndarray) -> float:
    """Largest real part of the eigenvalues of ``A``, 1/s.

    Parameters
    ----------
    A
        Square system matrix (continuous time), 1/s.
    """
    return float(np.linalg.eigvals(A).real.max())


def _hold(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{Ah}, ∫₀^h e^{As} ds B) by one block matrix exponential."""
    n, nu = B.shape
    blk = np.zeros((n + nu, n + nu))
    blk[:n, :n] = A * h
    blk[:n, n:] = B * h
    E = scipy.linalg.expm(blk)
    return E[:n, :n], E[:n, n:]


def delayed_hold(
    A: np.ndarray, B: np.ndarray, period: float, delay: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """Exact discretisation of ẋ = A x + B u(t − τ) with u held over each period.

    Parameters
    ----------
    A, B
        Continuous dynamics (n × n, n × nu).
    period
        Sample period T_c, s.
    delay
        Dead time τ, s (≥ 0).

    Returns
    -------
    Phi, G_late, G_early, m
        x_{j+1} = Φ x_j + Γ_late u_{j−m} + Γ_early u_{j−m−1} with τ = m T_c + δ; ``G_early``
        is ``None`` for a whole number of periods (δ = 0).
    """
    if not (math.isfinite(delay) and delay >= 0):
        raise InputError(f"delay {delay} s must be a number >= 0")
    m, frac = split_delay(delay, period)
    Phi, G = _hold(A, B, period)
    if frac == 0.0:
        return Phi, G, None, m
    E_late, G_late = _hold(A, B, period - frac)
    _, G_d = _hold(A, B, frac)
    return Phi, G_late, E_late @ G_d, m


def loop_matrix(
    Phi: np.ndarray,
    G_late: np.ndarray,
    G_early: np.ndarray | None,
    m: int,
    C: np.ndarray,
    constant: bool = True,
) -> np.ndarray:
    """The delayed sampled loop's matrix on [x; u_{j−1}; …; u_{j−L}].

    ``u_j = C x_j``; L = m + 1 with ``G_early``, else m. With ``constant=False`` the
    terms that do not depend on C (Φ and the buffer's shift) are left out: the matrix is
    then linear in C, e.g. ∂M/∂k for C = ∂C/∂k.

    Parameters
    ----------
    Phi
        State transition over one controller period, e^{A T_c}.
    G_late
        Input matrix of the command held over the later part of the period.
    G_early
        Input matrix of the earlier command, or ``None`` for a whole number of periods of
        delay.
    m
        Whole controller periods in the delay.
    C
        Command feedback matrix, u_j = C x_j (nu × n).
    constant
        Include the terms that do not depend on C (``False``: the part linear in C).
    """
    n = Phi.shape[0]
    nu = C.shape[0]
    L = m + (1 if G_early is not None else 0)
    N = n + nu * L
    M = np.zeros((N, N))
    if constant:
        M[:n, :n] = Phi

    def place(rows: slice, G: np.ndarray, j: int) -> None:
        # u_{j-ago}: C x for ago = 0, else buffer slot ago (columns n + nu (ago − 1) …).
        if j == 0:
            M[rows, :n] += G @ C
        elif constant:
            M[rows, n + nu * (j - 1) : n + nu * j] += G

    place(slice(0, n), G_late, m)
    if G_early is not None:
        place(slice(0, n), G_early, m + 1)
    if L:
        M[n : n + nu, :n] = C
        if constant:
            for j in range(1, L):
                M[n + nu * j : n + nu * (j + 1), n + nu * (j - 1) : n + nu * j] = np.eye(nu)
    return M


def _modes(z: np.ndarray) -> np.ndarray:
    """Indices of the modes of eigenvalues ``z``: memory states out, one per conjugate pair."""
    keep = (np.abs(z - 1.0) > MEMORY_TOL) & (z.imag >= -1e-12 * np.maximum(1.0, np.abs(z)))
    return np.flatnonzero(keep)


def damping_ratios(z: np.ndarray) -> np.ndarray:
    """Damping ratio ζ = −Re(s)/|s| of discrete eigenvalues, s = ln(z)/T (any T).

    z = 0 gives 1 (infinitely fast), a real z in (0, 1) gives 1 and a real z > 1 gives
    −1; z = 1 (a memory state) gives NaN. See the module docstring.

    Parameters
    ----------
    z
        Eigenvalues of a discrete-time loop matrix (complex).
    """
    z = np.asarray(z, dtype=complex)
    r = np.abs(z)
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = np.log(r)
        theta = np.abs(np.angle(z))
        zeta = -sigma / np.hypot(sigma, theta)
    zeta = np.where(r == 0, 1.0, zeta)
    return np.where(np.abs(z - 1.0) <= MEMORY_TOL, np.nan, zeta)


def _hold_derivative(
    A: np.ndarray, B: np.ndarray, dA: np.ndarray, dB: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_hold` and its exact directional derivative along (dA, dB) (the Fréchet
    derivative of the block matrix exponential, ``scipy.linalg.expm_frechet``)."""
    n, nu = B.shape
    blk = np.zeros((n + nu, n + nu))
    blk[:n, :n], blk[:n, n:] = A * h, B * h
    dblk = np.zeros_like(blk)
    dblk[:n, :n], dblk[:n, n:] = dA * h, dB * h
    E, dE = scipy.linalg.expm_frechet(blk, dblk)
    return E[:n, :n], E[:n, n:], dE[:n, :n], dE[:n, n:]


def delayed_hold_derivative(
    A: np.ndarray, B: np.ndarray, dA: np.ndarray, dB: np.ndarray, period: float, delay: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """The derivative of :func:`delayed_hold`'s (Φ, Γ_late, Γ_early) along (dA, dB).

    Parameters
    ----------
    A, B
        Continuous dynamics (n × n, n × nu).
    dA, dB
        Direction of the derivative: derivatives of A and B by one parameter.
    period
        Sample period T_c, s.
    delay
        Dead time τ, s (≥ 0).
    """
    m, frac = split_delay(delay, period)
    _, _, dPhi, dG = _hold_derivative(A, B, dA, dB, period)
    if frac == 0.0:
        return dPhi, dG, None, m
    E_late, G_late, dE_late, dG_late = _hold_derivative(A, B, dA, dB, period - frac)
    _, G_d, _, dG_d = _hold_derivative(A, B, dA, dB, frac)
    return dPhi, dG_late, dE_late @ G_d + E_late @ dG_d, m


def structure_loop_matrix(
    Phi: np.ndarray,
    G_late: np.ndarray,
    G_early: np.ndarray | None,
    m: int,
    blocks: tuple[np.ndarray, ...],
    acting: int,
    constant: bool = True,
) -> np.ndarray:
    """The delayed sampled loop's matrix with a dynamic controller, on
    [x_j; z_{j−1}; u_{j−1}; …; u_{j−L}].

    The controller at instant j (linearised): u_j = C_x x_j + C_z z_{j−1} + C_a u_{j−a},
    z_j = A_zx x_j + A_zz z_{j−1} + A_za u_{j−a}, with z its filters' states and u_{j−a}
    the command acting at the instant (``acting`` = a, it sets the seat's acceleration;
    C_a and A_za are zero without that signal). With no filter and C_a = 0 it is
    :func:`loop_matrix`. ``constant=False`` as there (the matrix is linear in the blocks).

    Parameters
    ----------
    Phi, G_late, G_early, m
        As :func:`loop_matrix` (:func:`delayed_hold`).
    blocks
        ``(C_x, C_z, C_a, A_zx, A_zz, A_za)``.
    acting
        a: the buffer slot of the command acting at the instant (≥ 1 where C_a ≠ 0).
    constant
        Include the terms that do not depend on the blocks.
    """
    Cx, Cz, Ca, Azx, Azz, Aza = blocks
    n, nz, nu = Phi.shape[0], Azz.shape[0], Cx.shape[0]
    L = m + (1 if G_early is not None else 0)
    if acting > L or (acting == 0 and (np.any(Ca) or np.any(Aza))):
        raise InputError(
            "the seat's acceleration is fed back with no delay: the command would set the "
            "acceleration it reads (an algebraic loop)"
        )
    N = n + nz + nu * L
    M = np.zeros((N, N))
    xs, zs = slice(0, n), slice(n, n + nz)

    def slot(j: int) -> slice:
        return slice(n + nz + nu * (j - 1), n + nz + nu * j)

    def command_into(rows: slice, G: np.ndarray) -> None:
        M[rows, xs] += G @ Cx
        M[rows, zs] += G @ Cz
        if acting >= 1:
            M[rows, slot(acting)] += G @ Ca

    if constant:
        M[xs, xs] = Phi
    for G, ago in ((G_late, m), (G_early, m + 1)):
        if G is None:
            continue
        if ago == 0:
            command_into(xs, G)
        elif constant:
            M[xs, slot(ago)] += G
    M[zs, xs] = Azx
    M[zs, zs] = Azz
    if acting >= 1:
        M[zs, slot(acting)] += Aza
    if L:
        command_into(slot(1), np.eye(nu))
        if constant:
            for j in range(2, L + 1):
                M[slot(j), slot(j - 1)] = np.eye(nu)
    return M
