"""Shaping filter: a rational model of the base excitation driven by white noise.

What this module is for: the LQ baseline and the exact stationary evaluation (docs/science.md
§6) need the excitation of paper §3 (a one-sided acceleration PSD S(f), docs/science.md §2)
as the output of a finite-dimensional linear system driven by white noise. This module
fits that system, realises it as a state space with the drift-removal high-pass of
:func:`workbench.excitation.integrate` included, and samples it exactly.

Convention
----------
The filter is driven by white noise n(t) of two-sided intensity 1,
E[n(t) n(t + τ)] = δ(τ). Its output y = G(s) n then has the two-sided PSD
|G(j2πf)|² over −∞ < f < ∞, so its one-sided PSD (the convention of
:class:`workbench.excitation.Spectrum`) is::

    S_y(f) = 2 |G(j2πf)|²,    f ≥ 0,    and   E[y²] = ∫_0^∞ S_y df = C P Cᵀ

with P the stationary state covariance, A P + P Aᵀ + B Bᵀ = 0 (Lyapunov). The fitted
raw acceleration is a_raw = G(s) n with 2|G|² ≈ S; the filter's outputs are then the
base motion exactly as :func:`workbench.excitation.integrate` makes it from a_raw::

    a = H_hp(s) G(s) n,    v = H_hp(s)/s G(s) n,    x = H_hp(s)/s² G(s) n

(H_hp the Butterworth high-pass of stated corner and order, docs/science.md §2), so that the
base displacement is stationary (without H_hp the Riccati and Lyapunov equations of
docs/science.md §6 have no finite solution).

Parametrisation and fit
-----------------------
G(s) = K · Π_j N_j(s) / Π_i D_i(s), a cascade of second-order sections (one first-order
section when the degree is odd), each s² + 2ζω s + ω² (or s + c) with ω, 2ζ, c > 0 as
the exponentials of the fitted parameters: every pole and zero lies in the open left
half plane, so G is stable and minimum phase by construction. The numerator has degree
``order − 2``: G is strictly proper (a finite variance of a) and its PSD falls as f⁻⁴
above the band, like the stand-in spectra's skirts.

The fit is least squares in dB, 10·log10(2|G|²) − 10·log10 S, on 300 log-spaced points
of the fit band, by ``scipy.optimize.least_squares`` (trust-region reflective, analytic
Jacobian, bounds on the parameters), from a deterministic start (sections log-spaced over
the band) and seeded random starts; the best cost wins. The fit band is, by default, the
union of the bands holding the central 99.9 % (0.05 % cut off each side) of the power of
the high-passed acceleration S|H_hp|² and of the high-passed displacement
S|H_hp|²/(2πf)⁴: with links to the inertial frame (docs/science.md §1) the suspension travel
follows the low-frequency base displacement, so the fit must hold where the displacement
has its power, not only where the acceleration has. Outside the band, a decade either
side, the fitted PSD is held below a ceiling (one-sided residuals in dB): the larger of
the target and the band-edge level falling as f² below and f⁻⁴ above the band, so the
fit cannot put spurious power where it is not measured. ``fit_error_db`` reports the
in-band errors only.

Sampling
--------
:func:`white_noise_response` samples a linear system driven by white noise exactly: the
covariance-matched discretisation x[k+1] = Φ x[k] + w[k], Φ = e^{A T},
E[w wᵀ] = Q_d = ∫_0^T e^{Aτ} B Bᵀ e^{Aᵀτ} dτ (Van Loan's matrix exponential), started
from a draw of the stationary covariance, so every sample has the stationary
distribution of the continuous process and no transient is needed. It runs in modal
coordinates (one ``scipy.signal.lfilter`` recursion per eigenvalue, in chunks), checks
the recursion's residual, and falls back to a plain loop when the eigenvectors are too
ill-conditioned for that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import control
import numpy as np
import pandas as pd
import scipy.linalg
import scipy.optimize
import scipy.signal

from workbench.errors import InputError
from workbench.excitation import BaseMotion, Spectrum, highpass_state_space

if TYPE_CHECKING:  # no runtime import: studies sits above this module
    from workbench.studies import Design

__all__ = [
    "DEFAULT_ORDER",
    "POWER_FRACTION",
    "Section",
    "FitError",
    "ShapingFilter",
    "fit_band",
    "fit_shaping_filter",
    "design_shaping_filter",
    "covariance_discretization",
    "stationary_covariance",
    "white_noise_response",
]

#: Default number of poles of G(s): the smallest even order that fits all three
#: stand-in spectra to < 1 dB rms and < 3 dB max over the band (order 8 leaves AT2x at
#: 0.77 dB rms / 3.5 dB max, see tests/test_shaping.py).
DEFAULT_ORDER = 10

#: Share of the power (acceleration and displacement, after the high-pass) that the
#: default fit band holds.
POWER_FRACTION = 0.999

_LN10 = math.log(10.0)
_DB = 10.0 / _LN10  # d(10 log10 m)/d(ln m)
_N_BAND = 300  # fit points in the band (log-spaced)
_N_CEILING = 40  # ceiling points per decade outside the band
_SLOPE_BELOW = 2.0  # the ceiling below the band rises as f^2 ...
_SLOPE_ABOVE = 4.0  # ... and falls as f^-4 above it
_N_STARTS = 8  # deterministic start + seeded random starts
_MAX_NFEV = 600  # per start; a start that has not converged by then is a poor one
_SPAN = 30.0  # sections' frequencies are bounded to [f_lo/30, 30 f_hi]
_TWO_ZETA = (1e-3, 10.0)  # bounds of 2ζ
_CHUNK = 1 << 16  # samples per chunk of white_noise_response
_RESIDUAL_TOL = 1e-9  # relative residual of the modal recursion accepted as exact


# ---------------------------------------------------------------------------------------
# result types
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Section:
    """One factor of G(s): ``s² + 2ζω s + ω²`` (second order) or ``s + ω`` (first order).

    Attributes
    ----------
    omega
        ω, rad/s (for a first-order factor the corner c = ω).
    two_zeta
        2ζ, – (``nan`` for a first-order factor).
    """

    omega: float
    two_zeta: float = math.nan

    @property
    def degree(self) -> int:
        """1 or 2."""
        return 1 if math.isnan(self.two_zeta) else 2

    @property
    def f_hz(self) -> float:
        """ω/2π, Hz."""
        return self.omega / (2.0 * math.pi)

    def polynomial(self) -> np.ndarray:
        """Coefficients, highest power first: ``[1, 2ζω, ω²]`` or ``[1, ω]``."""
        if self.degree == 1:
            return np.array([1.0, self.omega])
        return np.array([1.0, self.two_zeta * self.omega, self.omega**2])

    def to_json(self) -> dict[str, float | None]:
        """``{"f_hz", "zeta"}`` (ζ ``None`` for a first-order factor)."""
        return {"f_hz": self.f_hz, "zeta": None if self.degree == 1 else self.two_zeta / 2}


@dataclass(frozen=True)
class FitError:
    """Error of the fitted PSD against the target over the fit band, dB.

    Attributes
    ----------
    max
        max |10 log10(S_fit / S)|, dB.
    rms
        rms of 10 log10(S_fit / S) over the log-spaced band grid, dB.
    """

    max: float
    rms: float


@dataclass(frozen=True, eq=False)
class ShapingFilter:
    """A fitted shaping filter (convention and method: module docstring).

    Attributes
    ----------
    spectrum
        The target one-sided acceleration PSD S(f), (m/s²)²/Hz.
    highpass_hz, highpass_order
        Corner (Hz) and order of the drift-removal Butterworth high-pass H_hp included
        in the outputs.
    gain
        K of G(s) = K Π N_j / Π D_i (units (m/s²)·s^½ for unit-intensity noise).
    poles, zeros
        The factors D_i and N_j of G(s), sorted by frequency.
    band
        (f_lo, f_hi), Hz: the fit band.
    fit_error_db
        In-band error of the fit, dB (max and rms).
    n_starts
        Starting points tried; ``seed`` seeds the random ones.
    seed
        Seed of the random starting points.
    """

    spectrum: Spectrum
    highpass_hz: float
    highpass_order: int
    gain: float
    poles: tuple[Section, ...]
    zeros: tuple[Section, ...]
    band: tuple[float, float]
    fit_error_db: FitError
    n_starts: int = _N_STARTS
    seed: int = 0

    # -- structure ------------------------------------------------------------------------
    @property
    def order(self) -> int:
        """Number of poles of G(s) (the high-pass adds ``highpass_order`` more states)."""
        return sum(p.degree for p in self.poles)

    @property
    def n_states(self) -> int:
        """States of :attr:`statespace`: ``order + highpass_order``."""
        return self.order + self.highpass_order

    @property
    def statespace(self) -> control.StateSpace:
        """The filter as a state space: input white noise, outputs the base motion.

        Returns
        -------
        control.StateSpace
            Input ``["noise"]`` (unit two-sided intensity), outputs ``["a", "v", "x"]``
            (base acceleration m/s², velocity m/s, displacement m: H_hp G, H_hp G/s,
            H_hp G/s²), states ``["g1", …, "hp…", "x", "v"]``: the cascade of scaled
            sections of G, then the states of
            :func:`workbench.excitation.highpass_state_space`. No feedthrough (D = 0).
        """
        ag, bg, cg = _cascade(self.gain, self.poles, self.zeros)
        hp = highpass_state_space(self.highpass_hz, self.highpass_order)
        ah, bh, ch, dh = (np.asarray(m, dtype=float) for m in (hp.A, hp.B, hp.C, hp.D))
        ng, nh = ag.shape[0], ah.shape[0]
        a = np.block([[ag, np.zeros((ng, nh))], [bh @ cg, ah]])
        b = np.vstack([bg, np.zeros((nh, 1))])
        c = np.hstack([dh @ cg, ch])
        states = [f"g{i + 1}" for i in range(ng)] + list(hp.state_labels)
        return control.ss(
            a,
            b,
            c,
            np.zeros((3, 1)),
            inputs=["noise"],
            outputs=["a", "v", "x"],
            states=states,
            name="shaping",
        )

    # -- frequency domain -----------------------------------------------------------------
    def raw_psd(self, f: np.ndarray | float) -> np.ndarray:
        """The fitted model of S(f) before the high-pass: 2 |G(j2πf)|², (m/s²)²/Hz.

        Parameters
        ----------
        f
            Frequencies, Hz (any shape, ≥ 0).
        """
        s = 2j * np.pi * np.asarray(f, dtype=float)
        return 2.0 * np.abs(_evaluate(self.gain, self.poles, self.zeros, s)) ** 2

    def psd(self, f: np.ndarray | float, output: str = "a") -> np.ndarray:
        """One-sided PSD of a filter output, 2 |H(j2πf)|².

        Parameters
        ----------
        f
            Frequencies, Hz (any shape, > 0 for ``"v"`` and ``"x"``).
        output
            ``"a"`` (high-passed acceleration, (m/s²)²/Hz), ``"v"`` ((m/s)²/Hz) or
            ``"x"`` (m²/Hz).

        Returns
        -------
        numpy.ndarray
            The PSD, same shape as ``f``.
        """
        power = {"a": 0, "v": 1, "x": 2}
        if output not in power:
            raise InputError(f"output = {output!r}: expected 'a', 'v' or 'x'")
        fa = np.asarray(f, dtype=float)
        w = 2.0 * np.pi * fa
        with np.errstate(divide="ignore", invalid="ignore"):
            return (
                self.raw_psd(fa) * _highpass_gain2(fa, self.highpass_hz, self.highpass_order)
            ) / w ** (2 * power[output])

    # -- time domain ----------------------------------------------------------------------
    def covariance(self) -> np.ndarray:
        """Stationary state covariance P of :attr:`statespace` (Lyapunov)."""
        sys = self.statespace
        return stationary_covariance(np.asarray(sys.A), np.asarray(sys.B))

    def variance(self) -> dict[str, float]:
        """Stationary variances of the outputs from the Lyapunov equation.

        Returns
        -------
        dict
            ``{"a": (m/s²)², "v": (m/s)², "x": m²}``.
        """
        sys = self.statespace
        c = np.asarray(sys.C)
        p = self.covariance()
        return {name: float(c[i] @ p @ c[i]) for i, name in enumerate(("a", "v", "x"))}

    def sample(self, duration: float, fs: float, seed: int) -> BaseMotion:
        """A seeded record of base motion: the filter driven by white noise, sampled exactly.

        Covariance-matched discretisation of the whole filter (G and H_hp), started from
        its stationary distribution (:func:`white_noise_response`), so a, v and x are
        exact samples of the stationary continuous process, consistent derivatives of
        each other, with no start-up transient.

        Parameters
        ----------
        duration
            Length, s; round(duration·fs) samples.
        fs
            Sample rate, Hz.
        seed
            Seed of ``numpy.random.default_rng`` (integer ≥ 0).

        Returns
        -------
        workbench.excitation.BaseMotion
            t (s), acceleration (m/s²), velocity (m/s), displacement (m).
        """
        fs = _positive(fs, "fs")
        n = int(round(_positive(duration, "duration") * fs))
        if n < 2:
            raise InputError(f"duration·fs = {duration * fs:g}: expected at least 2 samples")
        sys = self.statespace
        y = white_noise_response(
            np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), fs, n, seed
        )
        motion = BaseMotion(
            t=np.arange(n) / fs,
            acceleration=np.ascontiguousarray(y[0]),
            velocity=np.ascontiguousarray(y[1]),
            displacement=np.ascontiguousarray(y[2]),
            fs=fs,
            highpass_hz=self.highpass_hz,
            order=self.highpass_order,
        )
        for arr in (motion.t, motion.acceleration, motion.velocity, motion.displacement):
            arr.setflags(write=False)
        return motion

    # -- plain data -----------------------------------------------------------------------
    def to_frame(self, n: int = 200) -> pd.DataFrame:
        """Target and fitted PSD on ``n`` log-spaced points of the fit band.

        Columns ``f_hz``, ``target_psd_m2s4_per_hz`` (S), ``fitted_psd_m2s4_per_hz``
        (2|G|²), ``error_db``, ``highpassed_psd_m2s4_per_hz`` (the output a).
        """
        f = np.geomspace(*self.band, n)
        target, fitted = self.spectrum.psd(f), self.raw_psd(f)
        with np.errstate(divide="ignore"):
            err = 10.0 * np.log10(fitted / target)
        return pd.DataFrame(
            {
                "f_hz": f,
                "target_psd_m2s4_per_hz": target,
                "fitted_psd_m2s4_per_hz": fitted,
                "error_db": err,
                "highpassed_psd_m2s4_per_hz": self.psd(f),
            }
        )

    def to_json(self) -> dict[str, Any]:
        """The filter's parameters, band, fit error and output variances (plain data, SI)."""
        var = self.variance()
        out: dict[str, Any] = {
            "spectrum": self.spectrum.name or self.spectrum.source,
            "convention": "unit two-sided white noise; one-sided output PSD 2|G(j2pi f)|^2",
            "order": self.order,
            "gain": self.gain,
            "poles": [p.to_json() for p in self.poles],
            "zeros": [z.to_json() for z in self.zeros],
            "highpass_hz": self.highpass_hz,
            "highpass_order": self.highpass_order,
            "band_hz": list(self.band),
            "fit_error_db": {"max": self.fit_error_db.max, "rms": self.fit_error_db.rms},
            "rms_acceleration_m_per_s2": math.sqrt(var["a"]),
            "rms_velocity_m_per_s": math.sqrt(var["v"]),
            "rms_displacement_m": math.sqrt(var["x"]),
            "n_starts": self.n_starts,
            "seed": self.seed,
        }
        return out


# ---------------------------------------------------------------------------------------
# evaluation helpers
# ---------------------------------------------------------------------------------------
def _positive(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"{key} = {value!r}: expected a number")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise InputError(f"{key} = {value!r}: expected a finite number > 0")
    return x


def _evaluate(
    gain: float, poles: tuple[Section, ...], zeros: tuple[Section, ...], s: np.ndarray
) -> np.ndarray:
    """G(s) = K Π N_j(s) / Π D_i(s), factor by factor."""
    g = np.full(np.shape(s), gain, dtype=complex)
    for z in zeros:
        g *= np.polyval(z.polynomial(), s)
    for p in poles:
        g /= np.polyval(p.polynomial(), s)
    return g


def _highpass_gain2(f: np.ndarray, highpass_hz: float, order: int) -> np.ndarray:
    """|H_hp(j2πf)|² of the Butterworth high-pass: (f/f_c)^2n / (1 + (f/f_c)^2n)."""
    r = (np.asarray(f, dtype=float) / highpass_hz) ** (2 * order)
    return r / (1.0 + r)


def _section_ss(
    num: np.ndarray, den: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scaled realisation of num(s)/den(s), den monic of degree 1 or 2, deg num ≤ deg den.

    Degree 2, den = s² + a1 s + ω²: states x1 = ω²/den · u (unit DC gain) and
    x2 = ẋ1/ω, so that entries are of order ω and states of the order of the input.
    Degree 1, den = s + c: x = c/(s + c) · u.
    """
    if den.size == 3:
        a1, a0 = den[1], den[2]
        w = math.sqrt(a0)
        b = np.zeros(3)
        b[3 - num.size :] = num
        b2, b1, b0 = b
        a = np.array([[0.0, w], [-w, -a1]])
        bb = np.array([[0.0], [w]])
        # num = b2·den + (b1 − b2 a1) s + (b0 − b2 ω²); x1 ↔ ω²/den, x2 ↔ ω s/den
        c = np.array([[(b0 - b2 * a0) / a0, (b1 - b2 * a1) / w]])
        return a, bb, c, np.array([[b2]])
    c0 = den[1]
    b = np.zeros(2)
    b[2 - num.size :] = num
    b1, b0 = b
    # num = b1·den + (b0 − b1 c); x ↔ c/den
    return (
        np.array([[-c0]]),
        np.array([[c0]]),
        np.array([[(b0 - b1 * c0) / c0]]),
        np.array([[b1]]),
    )


def _cascade(
    gain: float, poles: tuple[Section, ...], zeros: tuple[Section, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of G(s) as a cascade of scaled sections (D = 0: G is strictly proper).

    Each zero factor is paired with the pole factor nearest to it in log frequency (of
    the same degree where possible), so that every biproper section is close to 1 away
    from its corner; the remaining poles form strictly proper sections of unit DC gain,
    placed first so the white noise is filtered before anything else.
    """
    free = list(range(len(poles)))
    pairs: list[tuple[Section, Section | None]] = []
    for z in sorted(zeros, key=lambda s: (s.degree, s.omega), reverse=True):
        same = [i for i in free if poles[i].degree == z.degree] or free
        i = min(same, key=lambda j: abs(math.log(poles[j].omega / z.omega)))
        free.remove(i)
        pairs.append((poles[i], z))
    lone = [(poles[i], None) for i in free]
    scale = gain
    blocks = []
    for p, z in lone + sorted(pairs, key=lambda pz: pz[0].omega):
        den = p.polynomial()
        if z is None:
            num = np.array([den[-1]])  # unit DC gain, ω² or c
            scale /= den[-1]
        else:
            num = z.polynomial()
        blocks.append(_section_ss(num, den))
    a, b, c, d = blocks[0]
    for a2, b2, c2, d2 in blocks[1:]:
        n1, n2 = a.shape[0], a2.shape[0]
        a = np.block([[a, np.zeros((n1, n2))], [b2 @ c, a2]])
        b = np.vstack([b, b2 @ d])
        c = np.hstack([d2 @ c, c2])
        d = d2 @ d
    if np.any(d != 0):  # pragma: no cover - the first block is strictly proper
        raise RuntimeError("shaping filter: the cascade is not strictly proper")
    return a, b, scale * c


# ---------------------------------------------------------------------------------------
# the fit
# ---------------------------------------------------------------------------------------
def _layout(order: int, n_zeros: int) -> tuple[list[int], list[int]]:
    """Degrees of the pole and zero factors (second-order sections, then one first)."""
    poles = [2] * (order // 2) + [1] * (order % 2)
    zeros = [2] * (n_zeros // 2) + [1] * (n_zeros % 2)
    return poles, zeros


def _log_psd(
    p: np.ndarray, w: np.ndarray, degrees: list[int], n_poles: int
) -> tuple[np.ndarray, np.ndarray]:
    """10·log10(2|G(jω)|²) and its Jacobian in the parameters.

    p = [ln K, then per factor ln ω (and ln 2ζ for second order)]; the first
    ``n_poles`` factors are poles (sign −1), the rest zeros (+1).
    """
    val = np.full(w.shape, 20.0 * p[0] / _LN10 + 10.0 * math.log10(2.0))
    jac = np.zeros((w.size, p.size))
    jac[:, 0] = 20.0 / _LN10
    k = 1
    for i, deg in enumerate(degrees):
        sign = -1.0 if i < n_poles else 1.0
        om = math.exp(p[k])
        if deg == 2:
            tz = math.exp(p[k + 1])
            re, im = om * om - w * w, tz * om * w
            m2 = re * re + im * im
            val += sign * 10.0 * np.log10(m2)
            jac[:, k] = sign * _DB * (4.0 * re * om * om + 2.0 * im * im) / m2
            jac[:, k + 1] = sign * _DB * 2.0 * im * im / m2
            k += 2
        else:
            m2 = w * w + om * om
            val += sign * 10.0 * np.log10(m2)
            jac[:, k] = sign * _DB * 2.0 * om * om / m2
            k += 1
    return val, jac


def fit_band(
    spectrum: Spectrum, highpass_hz: float, highpass_order: int, fraction: float = POWER_FRACTION
) -> tuple[float, float]:
    """The default fit band: where the high-passed acceleration and displacement have power.

    The union of the bands that hold the central ``fraction`` of the power of
    S(f)|H_hp(j2πf)|² (acceleration) and of S(f)|H_hp|²/(2πf)⁴ (displacement), each
    cutting (1 − fraction)/2 off either end, from a cumulative trapezoid integral on
    40 000 log-spaced points from 1e-3 to 1e4 Hz, kept within the grid points where
    S > 0.

    Parameters
    ----------
    spectrum
        Target acceleration PSD, (m/s²)²/Hz.
    highpass_hz, highpass_order
        The drift-removal high-pass (Hz, –).
    fraction
        Share of the power held, 0 < fraction < 1.

    Returns
    -------
    tuple of float
        (f_lo, f_hi), Hz.
    """
    if not (isinstance(fraction, float | int) and 0.0 < float(fraction) < 1.0):
        raise InputError(f"fraction = {fraction!r}: expected a number between 0 and 1")
    f = np.geomspace(1e-3, 1e4, 40_000)
    sh = spectrum.psd(f) * _highpass_gain2(f, highpass_hz, highpass_order)
    cut = 0.5 * (1.0 - float(fraction))
    lo, hi = math.inf, 0.0
    for weight in (1.0, (2.0 * np.pi * f) ** -4):
        g = sh * weight
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(f))))
        total = cum[-1]
        if not total > 0:
            raise InputError("the spectrum has no power after the high-pass; nothing to fit")
        lo = min(lo, float(f[np.searchsorted(cum, cut * total)]))
        hi = max(hi, float(f[min(np.searchsorted(cum, (1.0 - cut) * total), f.size - 1)]))
    # keep the band where S > 0 (a table ends with a cliff between two grid points)
    positive = f[sh > 0]
    return max(lo, float(positive[0])), min(hi, float(positive[-1]))


def _start(
    lo: float, hi: float, poles: list[int], zeros: list[int], rng: np.random.Generator | None
) -> np.ndarray:
    """A starting point: factor frequencies spread over the band, poles and zeros interlaced.

    Deterministic (``rng`` None): log-spaced, ζ = 0.35; otherwise log-uniform
    frequencies and 2ζ uniform in [0.2, 1.5].
    """
    n = len(poles) + len(zeros)
    if rng is None:
        fr = np.geomspace(lo, hi, n + 2)[1:-1]
        tz = np.full(n, 0.7)
    else:
        fr = np.sort(np.exp(rng.uniform(math.log(lo), math.log(hi), n)))
        tz = rng.uniform(0.2, 1.5, n)
    order = list(range(0, n, 2)) + list(range(1, n, 2))  # alternate poles and zeros
    p = [0.0]
    for j, deg in enumerate(poles + zeros):
        p.append(math.log(2 * math.pi * fr[order[j]]))
        if deg == 2:
            p.append(math.log(tz[order[j]]))
    return np.array(p)


def fit_shaping_filter(
    spectrum: Spectrum,
    highpass_hz: float,
    highpass_order: int,
    order: int = DEFAULT_ORDER,
    band: tuple[float, float] | None = None,
    *,
    n_starts: int = _N_STARTS,
    seed: int = 0,
) -> ShapingFilter:
    """Fit a stable, minimum-phase shaping filter to an acceleration PSD (module docstring).

    Parameters
    ----------
    spectrum
        Target one-sided acceleration PSD S(f), (m/s²)²/Hz, at the level of the study
        (e.g. ``design.excitation.spectrum``, already scaled to the design's rms).
    highpass_hz
        Corner of the drift-removal Butterworth high-pass, Hz (as in the study).
    highpass_order
        Its order, 2 … 8.
    order
        Number of poles of G(s), ≥ 2; the numerator has degree ``order − 2``.
        Default :data:`DEFAULT_ORDER`.
    band
        (f_lo, f_hi) in Hz to fit over; default :func:`fit_band`.
    n_starts
        Starting points: one deterministic, the rest seeded random (≥ 1).
    seed
        Seed of the random starting points (integer ≥ 0).

    Returns
    -------
    ShapingFilter
        With ``fit_error_db`` the in-band max and rms error, dB.

    Raises
    ------
    InputError
        A bad spectrum, high-pass, order, band or start count; a spectrum with no power
        in the band.

    Examples
    --------
    >>> sf = fit_shaping_filter(Spectrum.gaussian(1.5, 0.6, 0.5), 0.2, 2, order=6)
    >>> sf.order, sf.n_states, sf.fit_error_db.rms < 1.0
    (6, 8, True)
    """
    if not isinstance(spectrum, Spectrum):
        raise InputError(f"spectrum = {spectrum!r}: expected a workbench.excitation.Spectrum")
    highpass_state_space(highpass_hz, highpass_order)  # validates corner and order
    hp, n_hp = float(highpass_hz), int(highpass_order)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 2:
        raise InputError(f"order = {order!r}: expected an integer >= 2 (poles of G)")
    if order > 20:
        raise InputError(f"order = {order!r}: expected at most 20 (poles of G)")
    if isinstance(n_starts, bool) or not isinstance(n_starts, int | np.integer) or n_starts < 1:
        raise InputError(f"n_starts = {n_starts!r}: expected an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed = {seed!r}: expected an integer >= 0")
    if band is None:
        lo, hi = fit_band(spectrum, hp, n_hp)
    else:
        try:
            lo, hi = (float(b) for b in band)
        except (TypeError, ValueError):
            raise InputError(f"band = {band!r}: expected (f_lo, f_hi) in Hz") from None
        if not (0 < lo < hi and math.isfinite(hi)):
            raise InputError(f"band = {band!r}: expected 0 < f_lo < f_hi, Hz")
    f = np.geomspace(lo, hi, _N_BAND)
    target = spectrum.psd(f)
    if not np.all(target > 0):
        bad = f[np.argmax(~(target > 0))]
        raise InputError(f"band = ({lo:g}, {hi:g}) Hz: the spectrum is zero at {bad:g} Hz")
    target_db = 10.0 * np.log10(target)
    w = 2 * np.pi * f
    # the ceiling outside the band (module docstring)
    f_below = np.geomspace(lo / 10.0, lo, _N_CEILING + 1)[:-1]
    f_above = np.geomspace(hi, 10.0 * hi, _N_CEILING + 1)[1:]
    s_lo, s_hi = float(spectrum.psd(lo)), float(spectrum.psd(hi))
    ceiling = np.concatenate(
        (
            np.maximum(spectrum.psd(f_below), s_lo * (f_below / lo) ** _SLOPE_BELOW),
            np.maximum(spectrum.psd(f_above), s_hi * (f_above / hi) ** -_SLOPE_ABOVE),
        )
    )
    ceiling_db = 10.0 * np.log10(ceiling)
    w_out = 2 * np.pi * np.concatenate((f_below, f_above))

    pole_deg, zero_deg = _layout(int(order), int(order) - 2)
    degrees = pole_deg + zero_deg
    n_poles = len(pole_deg)

    def residual(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v, j = _log_psd(p, w, degrees, n_poles)
        vo, jo = _log_psd(p, w_out, degrees, n_poles)
        over = vo > ceiling_db
        return (
            np.concatenate((v - target_db, np.where(over, vo - ceiling_db, 0.0))),
            np.vstack((j, jo * over[:, None])),
        )

    # bounds: frequencies within [lo/30, 30 hi], 2ζ within _TWO_ZETA
    lb, ub = [-np.inf], [np.inf]
    for deg in degrees:
        lb.append(math.log(2 * math.pi * lo / _SPAN))
        ub.append(math.log(2 * math.pi * hi * _SPAN))
        if deg == 2:
            lb.append(math.log(_TWO_ZETA[0]))
            ub.append(math.log(_TWO_ZETA[1]))
    lb_a, ub_a = np.array(lb), np.array(ub)
    rng = np.random.default_rng(int(seed))
    best: scipy.optimize.OptimizeResult | None = None
    for k in range(int(n_starts)):
        p0 = _start(lo, hi, pole_deg, zero_deg, None if k == 0 else rng)
        v0, _ = _log_psd(p0, w, degrees, n_poles)
        p0[0] -= np.mean(v0 - target_db) / 20.0 * _LN10  # level matched on average
        p0 = np.clip(p0, lb_a + 1e-9, ub_a - 1e-9)
        sol = scipy.optimize.least_squares(
            lambda p: residual(p)[0],
            p0,
            jac=lambda p: residual(p)[1],
            bounds=(lb_a, ub_a),
            method="trf",
            x_scale="jac",
            max_nfev=_MAX_NFEV,
        )
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    err = best.fun[: f.size]
    gain, poles, zeros = _unpack(best.x, degrees, n_poles)
    return ShapingFilter(
        spectrum=spectrum,
        highpass_hz=hp,
        highpass_order=n_hp,
        gain=gain,
        poles=poles,
        zeros=zeros,
        band=(lo, hi),
        fit_error_db=FitError(max=float(np.max(np.abs(err))), rms=float(np.sqrt(np.mean(err**2)))),
        n_starts=int(n_starts),
        seed=int(seed),
    )


def _unpack(
    p: np.ndarray, degrees: list[int], n_poles: int
) -> tuple[float, tuple[Section, ...], tuple[Section, ...]]:
    gain = math.exp(p[0])
    factors: list[Section] = []
    k = 1
    for deg in degrees:
        if deg == 2:
            factors.append(Section(math.exp(p[k]), math.exp(p[k + 1])))
            k += 2
        else:
            factors.append(Section(math.exp(p[k])))
            k += 1

    def key(s: Section) -> float:
        return s.omega

    return (
        gain,
        tuple(sorted(factors[:n_poles], key=key)),
        tuple(sorted(factors[n_poles:], key=key)),
    )


def design_shaping_filter(design: Design, order: int = DEFAULT_ORDER) -> ShapingFilter:
    """The shaping filter of a design study's excitation.

    Fits the study's spectrum (already at the study's rms) with the study's high-pass; for
    a measured record, the record's Welch PSD (:meth:`workbench.studies.Design.
    input_spectrum`).

    Parameters
    ----------
    design
        A loaded design (:func:`workbench.studies.load_design`).
    order
        Poles of G(s).

    Raises
    ------
    InputError
        If the fit fails (the message names the spectrum).
    """
    e = design.excitation
    return fit_shaping_filter(design.input_spectrum(), e.highpass_hz, e.highpass_order, order)


# ---------------------------------------------------------------------------------------
# exact sampling of linear systems driven by white noise
# ---------------------------------------------------------------------------------------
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
    n = a.shape[0]
    fs = _positive(fs, "fs")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed = {seed!r}: expected an integer >= 0")
    rng = np.random.default_rng(int(seed))
    if isinstance(x0, str):
        if x0 != "stationary":
            raise InputError(f"x0 = {x0!r}: expected 'stationary' or a state vector")
        if np.max(np.linalg.eigvals(a).real) >= 0:
            raise InputError("x0 = 'stationary' needs a stable system (Hurwitz A)")
        x = _psd_root(stationary_covariance(a, b))
        state = x @ rng.standard_normal(x.shape[1])
    else:
        state = np.asarray(x0, dtype=float).reshape(n)
    phi, qd = covariance_discretization(a, b, 1.0 / fs)
    root = _psd_root(qd)
    # modal coordinates of the balanced Φ: Φ = T Φ_b T⁻¹, Φ_b = V Λ V⁻¹
    phi_b, t_bal = scipy.linalg.matrix_balance(phi, permute=False, separate=True)
    scale = t_bal[0]
    lam, vec = np.linalg.eig(phi_b)
    try:
        vec_inv = np.linalg.inv(vec)
    except np.linalg.LinAlgError:
        vec_inv = None
    to_modal = None if vec_inv is None else vec_inv / scale[None, :]  # η = V⁻¹ T⁻¹ x
    from_modal = None if vec_inv is None else scale[:, None] * vec  # x = T V η
    if to_modal is not None:  # η noise from e, real and imaginary parts contiguous for BLAS
        noise_re = np.ascontiguousarray((to_modal @ root).real)
        noise_im = np.ascontiguousarray((to_modal @ root).imag)
    out = np.empty((c.shape[0], n_samples))
    check_rng = np.random.default_rng(0)  # where the residual is checked (not the noise)
    k0 = 0
    while k0 < n_samples:
        m = min(_CHUNK, n_samples - k0)
        e = rng.standard_normal((root.shape[1], m))  # w[k] = root e[k]
        y = None
        if to_modal is not None and from_modal is not None:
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
            if not ok:
                y = None
        if y is None:  # plain recursion (slow, exact)
            w = root @ e
            xs = np.empty((n, m))
            xs[:, 0] = state
            for k in range(m - 1):
                xs[:, k + 1] = phi @ xs[:, k] + w[:, k]
            y = c @ xs
            x_end = xs[:, -1]
        out[:, k0 : k0 + m] = y
        state = phi @ x_end + root @ e[:, -1]
        k0 += m
    return out
