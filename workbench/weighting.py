"""Frequency weightings of ISO 2631-1:1997 for whole-body vibration.

What this module is for: the weighting filters that turn a measured or simulated
acceleration into the frequency-weighted acceleration a_w of ISO 2631-1, from which
the paper's criterion TFE_x (paper eq. 5.17, §5.2) is formed. It gives

- :data:`WEIGHTING_PARAMETERS`, the parameters of the transfer functions
  (ISO 2631-1:1997 Annex A, identical in ISO 8041-1; Wb as in ISO 2631-4),
- :func:`frequency_weighting`, the analog transfer function as a
  ``control.TransferFunction``, built from the Annex A formula,
- :func:`weighting_response`, the same formula evaluated directly (complex),
- :func:`weighting_state_space`, a minimal, well-scaled state-space realisation,
- :func:`discretize`, the exact first-order-hold discretisation at a sample rate,
- :func:`apply_weighting`, filtering of a sampled signal with that discretisation,
- :func:`axis_weighting`, the weighting of a translational seat axis (Wd for x and
  y, Wk for z: ISO 2631-1:1997 Table 1, docs/science.md §3).

The formula (ISO 2631-1:1997 Annex A; docs/science.md §3), with s = jω and ω_i = 2π f_i::

    W   = K · H_h · H_l · H_t · H_s
    H_h = s² / (s² + ω1 s/Q1 + ω1²)                  high-pass (band limit), Q1 = 1/√2
    H_l = ω2² / (s² + ω2 s/Q2 + ω2²)                 low-pass (band limit), Q2 = 1/√2
    H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)      acceleration-velocity transition
    H_s = (1 + s/(Q5 ω5) + s²/ω5²) / (1 + s/(Q6 ω6) + s²/ω6²) · (ω5/ω6)²   upward step

A frequency given as infinite removes its own term and only that term: f3 = ∞ turns
the numerator of H_t into 1 but keeps its denominator (Wf); f3 = f4 = ∞ gives H_t = 1
(Wj); f5 = f6 = ∞ gives H_s = 1. Dropping H_t whole for Wf would be wrong by orders of
magnitude.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import control
import numpy as np
import pandas as pd
import scipy.linalg
import scipy.signal

from workbench.errors import InputError

__all__ = [
    "WeightingParameters",
    "WEIGHTING_PARAMETERS",
    "WEIGHTING_NAMES",
    "MIN_RATE_FACTOR",
    "DiscreteWeighting",
    "frequency_weighting",
    "weighting_response",
    "weighting_state_space",
    "discretize",
    "apply_weighting",
    "axis_weighting",
]

_INF = math.inf
# Q1 = Q2 = 1/√2: the band-limiting filters are second-order Butterworth sections
# (ISO 2631-1:1997 Annex A).
_Q_BAND = 1.0 / math.sqrt(2.0)

#: The discretisation refuses sample rates below this multiple of the weighting's
#: highest finite corner frequency (the 100 Hz band limit for all but Wf).
MIN_RATE_FACTOR = 2.5


@dataclass(frozen=True)
class WeightingParameters:
    """Parameters of one ISO 2631-1 frequency weighting (Annex A).

    Parameters
    ----------
    f1
        Corner of the band-limiting high-pass H_h (Hz).
    f2
        Corner of the band-limiting low-pass H_l (Hz).
    f3
        Corner of the numerator of the a-v transition H_t (Hz); ``inf`` drops it.
    f4
        Corner of the denominator of H_t (Hz); ``inf`` drops it.
    q4
        Quality factor of the denominator of H_t (-); ``nan`` when f4 is ``inf``.
    f5
        Corner of the numerator of the upward step H_s (Hz); ``inf`` drops H_s.
    q5
        Quality factor of the numerator of H_s (-); ``nan`` when f5 is ``inf``.
    f6
        Corner of the denominator of H_s (Hz); ``inf`` drops H_s.
    q6
        Quality factor of the denominator of H_s (-); ``nan`` when f6 is ``inf``.
    k
        Gain factor K (-).
    """

    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float
    k: float

    @property
    def highest_corner(self) -> float:
        """Highest finite corner frequency of the weighting (Hz)."""
        finite = [f for f in (self.f1, self.f2, self.f3, self.f4, self.f5, self.f6) if f < _INF]
        return max(finite)


_NAN = math.nan

#: Parameters of the transfer functions, ISO 2631-1:1997 Annex A (identical in
#: ISO 8041-1); Wb (rail vehicles) is the weighting of ISO 2631-4:2001, K = 1.024.
#: Values as tabulated in docs/science.md §3. Frequencies in Hz, quality factors and K
#: dimensionless; ``inf`` marks a term that is absent.
WEIGHTING_PARAMETERS: Mapping[str, WeightingParameters] = MappingProxyType(
    {
        "Wk": WeightingParameters(0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0),
        "Wd": WeightingParameters(0.4, 100.0, 2.0, 2.0, 0.63, _INF, _NAN, _INF, _NAN, 1.0),
        "Wc": WeightingParameters(0.4, 100.0, 8.0, 8.0, 0.63, _INF, _NAN, _INF, _NAN, 1.0),
        "We": WeightingParameters(0.4, 100.0, 1.0, 1.0, 0.63, _INF, _NAN, _INF, _NAN, 1.0),
        "Wj": WeightingParameters(0.4, 100.0, _INF, _INF, _NAN, 3.75, 0.91, 5.32, 0.91, 1.0),
        "Wf": WeightingParameters(0.08, 0.63, _INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0),
        "Wb": WeightingParameters(0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),
    }
)

#: The valid weighting names, in the order of docs/science.md §3.
WEIGHTING_NAMES: tuple[str, ...] = tuple(WEIGHTING_PARAMETERS)

# Translational seat axes, seated person (ISO 2631-1:1997 Table 1; docs/science.md §3).
_AXIS_WEIGHTING = MappingProxyType({"x": "Wd", "y": "Wd", "z": "Wk"})


def _canonical_name(name: object) -> str:
    """Return the canonical spelling of a weighting name or raise InputError."""
    if isinstance(name, str):
        for valid in WEIGHTING_NAMES:
            if name.strip().lower() == valid.lower():
                return valid
    raise InputError(
        f"unknown frequency weighting {name!r}; expected one of {', '.join(WEIGHTING_NAMES)}"
    )


# --------------------------------------------------------------------------------------
# The factors of Annex A as (numerator, denominator) polynomials in s, highest power
# first, each written as in the standard (normalised to 1 at s = 0 where the standard
# does so), so that no coefficient spans more than a few decades.
# --------------------------------------------------------------------------------------
_Poly = tuple[np.ndarray, np.ndarray]


def _factors(p: WeightingParameters) -> list[_Poly]:
    """The non-trivial factors H_h, H_l, H_t, H_s of Annex A for parameters ``p``."""
    w1, w2 = 2 * math.pi * p.f1, 2 * math.pi * p.f2
    factors: list[_Poly] = [
        # H_h: band-limiting high-pass
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / _Q_BAND, w1**2])),
        # H_l: band-limiting low-pass
        (np.array([w2**2]), np.array([1.0, w2 / _Q_BAND, w2**2])),
    ]
    # H_t: each of its two terms drops out on its own when its frequency is infinite.
    num_t = np.array([1.0]) if p.f3 == _INF else np.array([1.0 / (2 * math.pi * p.f3), 1.0])
    if p.f4 == _INF:
        den_t = np.array([1.0])
    else:
        w4 = 2 * math.pi * p.f4
        den_t = np.array([1.0 / w4**2, 1.0 / (p.q4 * w4), 1.0])
    if len(num_t) > 1 or len(den_t) > 1:
        factors.append((num_t, den_t))
    # H_s: present only when both f5 and f6 are finite.
    if p.f5 < _INF and p.f6 < _INF:
        w5, w6 = 2 * math.pi * p.f5, 2 * math.pi * p.f6
        num_s = np.array([1.0 / w5**2, 1.0 / (p.q5 * w5), 1.0]) * (w5 / w6) ** 2
        den_s = np.array([1.0 / w6**2, 1.0 / (p.q6 * w6), 1.0])
        factors.append((num_s, den_s))
    elif p.f5 < _INF or p.f6 < _INF:  # pragma: no cover - guarded by the table
        raise RuntimeError("H_s needs both f5 and f6 finite or both infinite")
    return factors


def frequency_weighting(name: str) -> control.TransferFunction:
    """Analog ISO 2631-1 frequency weighting as a transfer function.

    Built from the formula of ISO 2631-1:1997 Annex A (docs/science.md §3),
    W(s) = K H_h H_l H_t H_s, with the terms whose frequency is infinite removed
    term by term.

    Parameters
    ----------
    name
        One of ``Wb Wc Wd We Wf Wj Wk`` (case-insensitive).

    Returns
    -------
    control.TransferFunction
        W(s), input acceleration (m/s²), output weighted acceleration (m/s²);
        denominator normalised to a leading coefficient of 1.

    Raises
    ------
    InputError
        If ``name`` is not one of the valid weightings.

    Examples
    --------
    >>> w = frequency_weighting("Wd")
    >>> round(float(abs(w(2j * 3.141592653589793 * 1.0))), 3)  # ISO 2631-1 Table 3: 1.011
    1.011
    """
    key = _canonical_name(name)
    p = WEIGHTING_PARAMETERS[key]
    num, den = np.array([p.k]), np.array([1.0])
    for n, d in _factors(p):
        num, den = np.polymul(num, n), np.polymul(den, d)
    lead = den[0]
    return control.tf(num / lead, den / lead, name=key)


def weighting_response(name: str, f: np.ndarray | float) -> np.ndarray:
    """Complex value of the weighting W(j 2π f) evaluated factor by factor.

    Parameters
    ----------
    name
        One of ``Wb Wc Wd We Wf Wj Wk`` (case-insensitive).
    f
        Frequency or frequencies (Hz), any shape, finite and ≥ 0.

    Returns
    -------
    numpy.ndarray
        Complex W (-, acceleration over acceleration), same shape as ``f``.

    Raises
    ------
    InputError
        If ``name`` is unknown or ``f`` is negative or not finite.
    """
    key = _canonical_name(name)
    f_arr = np.asarray(f, dtype=float)
    if not np.all(np.isfinite(f_arr)) or np.any(f_arr < 0):
        raise InputError(f"weighting_response({key!r}): frequencies must be finite and >= 0 Hz")
    s = 2j * np.pi * f_arr
    p = WEIGHTING_PARAMETERS[key]
    out = np.full(s.shape, p.k, dtype=complex)
    for n, d in _factors(p):
        out *= np.polyval(n, s) / np.polyval(d, s)
    return out


# --------------------------------------------------------------------------------------
# State space: a cascade of scaled second-order sections.
# --------------------------------------------------------------------------------------


def _section(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, ...]:
    """Scaled realisation of one factor num(s)/den(s) of degree ≤ 2.

    A second-order section with denominator a2 s² + a1 s + a0 is put in the form
    ω²/(s² + ω s/Q + ω²) with states x1 (unit DC gain from the input) and
    x2 = ẋ1/ω, so that every matrix entry is of order ω and the states are of the
    order of the input whatever the corner frequency: a 100 Hz and a 0.08 Hz
    section then sit in one matrix without trouble.
    """
    den = np.trim_zeros(den, "f")
    num = np.trim_zeros(num, "f")
    if len(den) == 3:
        a2 = den[0]
        a1, a0 = den[1] / a2, den[2] / a2
        b = np.zeros(3)
        b[3 - len(num) :] = num / a2
        b2, b1, b0 = b
        w = math.sqrt(a0)
        wq = a1  # ω/Q
        a_mat = np.array([[0.0, w], [-w, -wq]])
        b_mat = np.array([[0.0], [w]])
        # num = b2·den + (b1 − b2 ω/Q) s + (b0 − b2 ω²); x1 ↔ ω²/den, x2 ↔ ω s/den
        c_mat = np.array([[(b0 - b2 * w**2) / w**2, (b1 - b2 * wq) / w]])
        d_mat = np.array([[b2]])
        return a_mat, b_mat, c_mat, d_mat
    raise RuntimeError(f"factor of unexpected order {len(den) - 1}")  # pragma: no cover


def _series(
    first: tuple[np.ndarray, ...], second: tuple[np.ndarray, ...]
) -> tuple[np.ndarray, ...]:
    """State space of ``second`` driven by the output of ``first``."""
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.block([[a1, np.zeros((n1, n2))], [b2 @ c1, a2]])
    b = np.vstack([b1, b2 @ d1])
    c = np.hstack([d2 @ c1, c2])
    d = d2 @ d1
    return a, b, c, d


@functools.cache
def _state_space_matrices(key: str) -> tuple[np.ndarray, ...]:
    p = WEIGHTING_PARAMETERS[key]
    sections = [_section(n, d) for n, d in _factors(p)]
    sys = sections[0]
    for sec in sections[1:]:
        sys = _series(sys, sec)
    a, b, c, d = sys
    c, d = p.k * c, p.k * d
    for m in (a, b, c, d):
        m.setflags(write=False)
    return a, b, c, d


def weighting_state_space(name: str) -> control.StateSpace:
    """Minimal, well-scaled state-space realisation of a weighting.

    The realisation is the cascade H_h → H_l → H_t → H_s of Annex A's own factors,
    each second-order section scaled so that its states have unit DC gain (first
    state) or are the first state's derivative divided by the section's corner
    frequency (second state). Matrix entries are then of the order of the corner
    frequencies (rad/s) and states of the order of the input, so the 100 Hz band
    limit and the 0.4 Hz high-pass coexist without ill-conditioning. No factor
    shares a pole or zero with another, so the realisation is minimal
    (order 6 for Wd, Wc, We, Wj; 8 for Wk, Wf, Wb).

    Parameters
    ----------
    name
        One of ``Wb Wc Wd We Wf Wj Wk`` (case-insensitive).

    Returns
    -------
    control.StateSpace
        ẋ = A x + B u, y = C x + D u; u the unweighted acceleration (m/s²),
        y the weighted acceleration (m/s²), states in m/s² (scaled).

    Raises
    ------
    InputError
        If ``name`` is unknown.
    """
    key = _canonical_name(name)
    a, b, c, d = (np.array(m) for m in _state_space_matrices(key))
    return control.ss(a, b, c, d, name=key)


# --------------------------------------------------------------------------------------
# Exact discretisation (first-order hold).
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DiscreteWeighting:
    """Exact first-order-hold discretisation of a weighting at a sample rate.

    Recursion (standard form, the input sample ``u[k]`` and the state ``x[k]`` only)::

        x[k+1] = A x[k] + B u[k]
        y[k]   = C x[k] + D u[k]

    The state is the shifted one of the triangle hold, x[k] = x_c(k T) − Λ u[k]
    (see :func:`discretize`); x[0] = 0 is the zero state of the digital filter.

    Parameters
    ----------
    name
        Weighting name, e.g. ``"Wd"``.
    fs
        Sample rate (Hz).
    A, B, C, D
        Discrete matrices (read-only arrays), shapes (n, n), (n, 1), (1, n), (1, 1);
        input and output in m/s².
    hold
        The hold assumed between samples: ``"foh"`` (first-order / triangle hold).
    """

    name: str
    fs: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    hold: str = "foh"

    @property
    def dt(self) -> float:
        """Sample interval (s)."""
        return 1.0 / self.fs

    @property
    def order(self) -> int:
        """Number of states (-)."""
        return int(self.A.shape[0])

    def frequency_response(self, f: np.ndarray | float) -> np.ndarray:
        """Complex response C (z I − A)⁻¹ B + D at z = exp(j 2π f / fs).

        Parameters
        ----------
        f
            Frequencies (Hz), any shape.

        Returns
        -------
        numpy.ndarray
            Complex response (-), same shape as ``f``.
        """
        f_arr = np.asarray(f, dtype=float)
        z = np.exp(2j * np.pi * f_arr.ravel() / self.fs)
        eye = np.eye(self.order)
        # One batched solve over all frequencies.
        lhs = z[:, None, None] * eye[None] - self.A[None]
        rhs = np.broadcast_to(self.B, (z.size, *self.B.shape))
        h = (self.C[None] @ np.linalg.solve(lhs, rhs))[:, 0, 0] + self.D[0, 0]
        return h.reshape(f_arr.shape)

    def to_json(self) -> dict:
        """Plain-data form: name, fs (Hz), hold and the matrices as nested lists."""
        return {
            "name": self.name,
            "fs": self.fs,
            "hold": self.hold,
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
        }

    def to_frame(self) -> pd.DataFrame:
        """The block matrix [[A, B], [C, D]] as a table, rows/columns named by state."""
        states = [f"x{i}" for i in range(self.order)]
        block = np.block([[self.A, self.B], [self.C, self.D]])
        return pd.DataFrame(block, index=[*states, "y"], columns=[*states, "u"])


def _check_fs(key: str, fs: object) -> float:
    try:
        fs_val = float(fs)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"sample rate fs={fs!r} for {key}: expected a number in Hz") from None
    if not math.isfinite(fs_val) or fs_val <= 0:
        raise InputError(f"sample rate fs={fs!r} for {key}: expected a finite rate > 0 Hz")
    f_min = MIN_RATE_FACTOR * WEIGHTING_PARAMETERS[key].highest_corner
    if fs_val < f_min:
        raise InputError(
            f"sample rate fs={fs_val:g} Hz is too low for weighting {key}: its highest corner "
            f"is {WEIGHTING_PARAMETERS[key].highest_corner:g} Hz, so fs must be at least "
            f"{f_min:g} Hz ({MIN_RATE_FACTOR:g} x the corner)"
        )
    return fs_val


@functools.lru_cache(maxsize=64)
def _foh_matrices(key: str, fs: float) -> tuple[np.ndarray, ...]:
    a, b, c, d = _state_space_matrices(key)
    n, m = b.shape
    t = 1.0 / fs
    # Block exponential (triangle-hold equivalent, Franklin, Powell & Workman, Digital
    # Control of Dynamic Systems):
    #   expm([[A, B, 0], [0, 0, I/T], [0, 0, 0]] T) = [[Φ, Γ0, Λ], [0, I, I], [0, 0, I]]
    # with Φ = e^{AT}, Γ0 = ∫₀ᵀ e^{Aσ} dσ B, Λ = (1/T) ∫₀ᵀ e^{Aσ} (T − σ) dσ B.
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n] = a * t
    big[:n, n : n + m] = b * t
    big[n : n + m, n + m :] = np.eye(m)
    e = scipy.linalg.expm(big)
    phi, gamma0, lam = e[:n, :n], e[:n, n : n + m], e[:n, n + m :]
    # x_c[k+1] = Φ x_c[k] + (Γ0 − Λ) u[k] + Λ u[k+1]; with x[k] = x_c[k] − Λ u[k]:
    ad = phi
    bd = gamma0 + (phi - np.eye(n)) @ lam
    cd = c.copy()
    dd = d + c @ lam
    for mat in (ad, bd, cd, dd):
        mat.setflags(write=False)
    return ad, bd, cd, dd


def discretize(name: str, fs: float) -> DiscreteWeighting:
    """Exact discretisation of a weighting with a first-order (triangle) hold.

    The input is taken as piecewise linear between samples (first-order hold, the
    non-causal triangle hold of Franklin & Powell), for which the discretisation is
    exact: the matrices come from one matrix exponential, no integration step.
    With the continuous realisation ẋ_c = A_c x_c + B_c u, y = C_c x_c + D_c u of
    :func:`weighting_state_space` and T = 1/fs,

    - Φ = e^{A_c T}, Γ0 = ∫₀ᵀ e^{A_c σ} dσ B_c, Λ = (1/T) ∫₀ᵀ e^{A_c σ}(T − σ) dσ B_c,
    - exactly, x_c[k+1] = Φ x_c[k] + (Γ0 − Λ) u[k] + Λ u[k+1];
    - with the usual state shift x[k] = x_c[k] − Λ u[k] this becomes the standard
      recursion in u[k] and x[k] only: A = Φ, B = Γ0 + (Φ − I) Λ, C = C_c,
      D = D_c + C_c Λ.

    x[0] = 0 (the zero state of the digital filter) means x_c(0) = Λ u[0]: the record
    is taken to be preceded by zero and to ramp linearly to u[0] over one sample.

    Exact for a piecewise-linear input is not the same as equal to the analog
    response for a sampled sine: linear interpolation between samples attenuates a
    component at f by sinc²(f/fs) (images above fs/2 aside), so |H_d| / |W| − 1 is
    −0.5 % at fs/26 and −3.2 % at fs/10. Choose fs at least ~25 times the highest
    frequency that matters (seat accelerations: a few Hz to 20 Hz).

    Parameters
    ----------
    name
        One of ``Wb Wc Wd We Wf Wj Wk`` (case-insensitive).
    fs
        Sample rate (Hz); at least :data:`MIN_RATE_FACTOR` times the weighting's
        highest finite corner (250 Hz for all weightings with the 100 Hz band limit,
        1.575 Hz for Wf).

    Returns
    -------
    DiscreteWeighting
        The matrices A, B, C, D (read-only) and fs.

    Raises
    ------
    InputError
        If ``name`` is unknown or ``fs`` is not a finite rate above the minimum.
    """
    key = _canonical_name(name)
    fs_val = _check_fs(key, fs)
    ad, bd, cd, dd = _foh_matrices(key, fs_val)
    return DiscreteWeighting(name=key, fs=fs_val, A=ad, B=bd, C=cd, D=dd)


@functools.lru_cache(maxsize=64)
def _sos(key: str, fs: float) -> np.ndarray:
    """Second-order sections of the FOH discretisation (for scipy.signal.sosfilt).

    Poles are the eigenvalues of A; zeros are the finite generalised eigenvalues of the
    Rosenbrock pencil ([[A, B], [C, D]], diag(I, 0)); the gain matches the state-space
    response at a mid-band frequency. Sections avoid the loss of precision of one
    high-order polynomial whose poles crowd near z = 1.
    """
    ad, bd, cd, dd = _foh_matrices(key, fs)
    n = ad.shape[0]
    poles = np.linalg.eigvals(ad)
    pencil_a = np.block([[ad, bd], [cd, dd]])
    pencil_b = np.zeros((n + 1, n + 1))
    pencil_b[:n, :n] = np.eye(n)
    gen = scipy.linalg.eigvals(pencil_a, pencil_b)
    zeros = gen[np.isfinite(gen) & (np.abs(gen) < 1e8)]
    # H_h's double zero at s = 0 is an exact double zero at z = 1 of the triangle-hold
    # equivalent, H(z) = (z − 1)²/(T z) · Z{W(s)/s²} with W(s)/s² regular at s = 0;
    # the pencil gives it only to ~1e-10, which would matter at low frequencies.
    nearest = np.argsort(np.abs(zeros - 1.0))[:2]
    zeros[nearest] = 1.0
    # Complex zeros and poles come in conjugate pairs; clean the round-off.
    zeros = _conjugate_pairs(zeros)
    poles = _conjugate_pairs(poles)
    p = WEIGHTING_PARAMETERS[key]
    f_ref = math.sqrt(p.f1 * min(p.f2, 0.2 * fs))  # mid-band, well below Nyquist
    z_ref = np.exp(2j * math.pi * f_ref / fs)
    h_ref = DiscreteWeighting(key, fs, ad, bd, cd, dd).frequency_response(f_ref)
    shape = np.prod(z_ref - zeros) / np.prod(z_ref - poles)
    gain = float(np.real(h_ref / shape))
    return scipy.signal.zpk2sos(zeros, poles, gain)


def _conjugate_pairs(roots: np.ndarray) -> np.ndarray:
    """Make nearly-real roots real and complex ones exact conjugate pairs."""
    roots = np.asarray(roots, dtype=complex)
    real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))].real
    upper = roots[roots.imag > 1e-9 * np.maximum(1.0, np.abs(roots))]
    return np.concatenate([real.astype(complex), upper, upper.conj()])


def apply_weighting(signal: np.ndarray, fs: float, name: str) -> np.ndarray:
    """Frequency-weight a sampled acceleration with the exact discretised filter.

    The filter is the first-order-hold discretisation of :func:`discretize`, run
    from the zero state (x[0] = 0), vectorised as second-order sections
    (``scipy.signal.sosfilt``; no Python loop over samples). Its output equals the
    state recursion of :class:`DiscreteWeighting` sample for sample (to ~1e-12
    relative), and the analog filter's exact response to the linearly interpolated
    record; a component near fs/2 is attenuated by the hold (see :func:`discretize`).

    Parameters
    ----------
    signal
        Unweighted acceleration (m/s²), one-dimensional, finite.
    fs
        Sample rate (Hz), at least :data:`MIN_RATE_FACTOR` times the weighting's
        highest corner.
    name
        One of ``Wb Wc Wd We Wf Wj Wk`` (case-insensitive).

    Returns
    -------
    numpy.ndarray
        Weighted acceleration (m/s²), same length as ``signal``.

    Raises
    ------
    InputError
        If the name or rate is invalid, or ``signal`` is not a finite 1-D array.
    """
    key = _canonical_name(name)
    fs_val = _check_fs(key, fs)
    u = np.asarray(signal, dtype=float)
    if u.ndim != 1:
        raise InputError(f"apply_weighting({key!r}): signal must be 1-D, got shape {u.shape}")
    if not np.all(np.isfinite(u)):
        bad = int(np.flatnonzero(~np.isfinite(u))[0])
        raise InputError(f"apply_weighting({key!r}): signal has a non-finite value at {bad}")
    return scipy.signal.sosfilt(_sos(key, fs_val), u)


def axis_weighting(axis: str) -> str:
    """Name of the weighting for a translational seat axis.

    ISO 2631-1:1997 Table 1 (principal weightings, seated person): Wd for the horizontal axes x and
    y, Wk for the vertical axis z (docs/science.md §3).

    Parameters
    ----------
    axis
        ``"x"``, ``"y"`` or ``"z"`` (case-insensitive).

    Returns
    -------
    str
        ``"Wd"`` or ``"Wk"``.

    Raises
    ------
    InputError
        If ``axis`` is not one of x, y, z.
    """
    if isinstance(axis, str) and axis.strip().lower() in _AXIS_WEIGHTING:
        return _AXIS_WEIGHTING[axis.strip().lower()]
    raise InputError(f"unknown axis {axis!r}; expected one of 'x', 'y', 'z'")
