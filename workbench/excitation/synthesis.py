"""Synthesis of seeded random acceleration records with a target PSD (paper §3, Fig. 7).

Synthesis (``synthesize``)
--------------------------
The record of N = round(duration·fs) samples is a sum of cosines at the FFT
frequencies f_k = k·Δf, Δf = fs/N, k = 1 … ⌈N/2⌉ − 1 (no DC; the Nyquist bin of an
even N is left empty, since a cosine there cannot take a random phase)::

    a(t_j) = Σ_k A_k cos(2π f_k t_j + φ_k),   A_k = √(2 P_k),   φ_k ~ U[0, 2π)

with P_k the target power in the bin [f_k − Δf/2, f_k + Δf/2] (the mean of S over
the bin, by an 8-point midpoint rule, times Δf). The amplitudes are deterministic
and only the phases are random (seeded ``numpy.random.default_rng(seed)``), so the
periodogram of the record equals the bin powers exactly and the PSD is matched
exactly on average over any band of bins; the record is periodic with period
``duration`` and, as a sum of many independent-phase terms, near-Gaussian. The sum is
evaluated by one inverse real FFT (X_k = (N/2)·A_k·e^{jφ_k}). Target power below Δf/2
and above fs/2 − Δf/2 is not represented. A given rms is met exactly by scaling.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from workbench.errors import InputError
from workbench.excitation._checks import _integer, _number
from workbench.excitation.spectrum import Spectrum

__all__ = ["synthesize"]

# Sub-bin points of the midpoint rule that averages S(f) over one FFT bin (synthesize).
_BIN_POINTS = 8


def synthesize(
    spectrum: Spectrum,
    duration: float,
    fs: float,
    rms: float | None,
    seed: int,
    f_band: tuple[float, float] | None = None,
) -> np.ndarray:
    """A seeded random acceleration record with the target PSD (method: module docstring).

    Parameters
    ----------
    spectrum
        Target one-sided PSD, (m/s²)²/Hz.
    duration
        Length of the record, s; N = round(duration·fs) samples (at least 4).
    fs
        Sample rate, Hz.
    rms
        Target rms of the record, m/s² (> 0), met exactly by scaling; None keeps the
        spectrum's own level (the record's mean square is then the target power in the
        represented bins).
    seed
        Seed of ``numpy.random.default_rng`` for the phases (integer >= 0).
    f_band
        ``(f_min, f_max)`` in Hz: keep only the bins with f_min <= f_k <= f_max; None
        keeps all bins.

    Returns
    -------
    numpy.ndarray
        Acceleration, m/s², N samples at t_j = j/fs, zero mean.

    Raises
    ------
    InputError
        Non-positive duration, fs or rms, a bad seed or band, or no target power in the
        represented bins.

    Warns
    -----
    UserWarning
        When more than 1 % of the spectrum's power lies outside the bins the record can
        represent (below Δf/2 or above fs/2) and no ``f_band`` was asked for.

    Examples
    --------
    >>> a = synthesize(Spectrum.gaussian(1.5, 0.6), 60.0, 100.0, rms=0.8, seed=1)
    >>> a.size, round(float(np.sqrt(np.mean(a**2))), 12)
    (6000, 0.8)
    """
    if not isinstance(spectrum, Spectrum):
        raise InputError(f"spectrum = {spectrum!r}: expected a Spectrum")
    duration = _number(duration, "duration", None)
    fs = _number(fs, "fs", None)
    if rms is not None:
        rms = _number(rms, "rms", None)
    seed = _integer(seed, "seed", None, 0)
    n = int(round(duration * fs))
    if n < 4:
        raise InputError(f"duration·fs = {duration * fs:g} samples: expected at least 4")
    df = fs / n
    fk = np.arange(n // 2 + 1) * df
    power = _bin_power(spectrum, fk, df, n)
    if f_band is not None:
        _keep_band(power, fk, f_band)
    _check_represented(spectrum, power, df, fs, rms, f_band)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=fk.size)
    amplitude = np.sqrt(2.0 * power)
    acc = np.fft.irfft(0.5 * n * amplitude * np.exp(1j * phase), n=n)
    if rms is not None:
        acc *= rms / np.sqrt(np.mean(acc**2))
    return acc


def _bin_power(spectrum: Spectrum, fk: np.ndarray, df: float, n: int) -> np.ndarray:
    """Target power P_k of each FFT bin, (m/s²)²; zero at DC and at an even N's Nyquist."""
    # mean of S over each bin [f_k − Δf/2, f_k + Δf/2] by the midpoint rule, times Δf
    offsets = ((np.arange(_BIN_POINTS) + 0.5) / _BIN_POINTS - 0.5) * df
    power = spectrum.psd(fk[:, None] + offsets[None, :]).mean(axis=1) * df
    power[0] = 0.0
    if n % 2 == 0:
        power[-1] = 0.0
    return power


def _keep_band(power: np.ndarray, fk: np.ndarray, f_band: tuple[float, float]) -> None:
    """Zero (in place) the power of the bins outside ``f_band`` = (f_min, f_max), Hz."""
    try:
        f_lo, f_hi = f_band
    except (TypeError, ValueError):
        raise InputError(f"f_band = {f_band!r}: expected (f_min, f_max) in Hz") from None
    f_lo = _number(f_lo, "f_band[0]", None, positive=False)
    f_hi = _number(f_hi, "f_band[1]", None)
    if not f_hi > f_lo:
        raise InputError(f"f_band = {f_band!r}: expected f_min < f_max")
    power[(fk < f_lo) | (fk > f_hi)] = 0.0


def _check_represented(
    spectrum: Spectrum,
    power: np.ndarray,
    df: float,
    fs: float,
    rms: float | None,
    f_band: tuple[float, float] | None,
) -> None:
    """InputError without power in the bins; without ``f_band``, a UserWarning (at
    synthesize's caller) when more than 1 % of the spectrum's power is not in them."""
    represented = float(power.sum())
    if not represented > 0:
        raise InputError(
            f"the spectrum has no power in the represented bins ({df:g} Hz … {fs / 2:g} Hz"
            + (f", f_band {f_band}" if f_band is not None else "")
            + "); expected some"
        )
    if f_band is not None:
        return
    total = spectrum.mean_square()
    if math.isfinite(total) and represented < 0.99 * total:
        warnings.warn(
            f"synthesize: {100 * (1 - represented / total):.1f} % of the spectrum's "
            f"power lies below {df / 2:g} Hz or above {fs / 2:g} Hz and is not in the "
            "record" + ("; the rms target is met by scaling the rest" if rms else ""),
            UserWarning,
            stacklevel=3,
        )
