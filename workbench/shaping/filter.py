"""The shaping filter's result types and its realisation (:mod:`workbench.shaping`).

G(s) = K · Π_j N_j(s) / Π_i D_i(s), a cascade of first- and second-order
:class:`Section` factors; :class:`ShapingFilter` realises it with the drift-removal
high-pass as a state space whose outputs are the base's a, v and x, and samples it
exactly (:func:`workbench.shaping.sampling.white_noise_response`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import pandas as pd

from workbench.errors import InputError
from workbench.excitation import BaseMotion, Spectrum, highpass_state_space
from workbench.shaping.sampling import _positive, stationary_covariance, white_noise_response

__all__ = ["DEFAULT_ORDER", "POWER_FRACTION", "FitError", "Section", "ShapingFilter"]

#: Default number of poles of G(s): the smallest even order that fits all three
#: stand-in spectra to < 1 dB rms and < 3 dB max over the band (order 8 leaves AT2x at
#: 0.77 dB rms / 3.5 dB max, see tests/test_shaping.py).
DEFAULT_ORDER = 10

#: Share of the power (acceleration and displacement, after the high-pass) that the
#: default fit band holds.
POWER_FRACTION = 0.999

_N_STARTS = 8  # deterministic start + seeded random starts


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

        Parameters
        ----------
        n : int
            Number of points.

        Returns
        -------
        pandas.DataFrame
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
# evaluation and realisation
# ---------------------------------------------------------------------------------------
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
