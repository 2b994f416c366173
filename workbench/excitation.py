"""Input vibration of the seat base: target spectra, synthesis, integration, records.

What this module is for: the base excitation of paper §3 (Fig. 7) and docs/science.md §2.
A one-sided acceleration power spectral density (PSD) is given as a table or a
parametric shape; a seeded random record with that PSD (and a target rms) is
synthesised; it is integrated twice, drift-free, to base velocity and displacement;
and the generated PSD is compared with the target in one-third-octave bands (Fig. 7).
Measured acceleration records (CSV) can be loaded instead of a synthesised one.

- :class:`Spectrum`: a one-sided acceleration PSD S(f) in (m/s²)²/Hz, from a table
  (:meth:`Spectrum.from_table`, :func:`load_spectrum_csv`; log-log interpolation,
  zero outside the table), a shape (:meth:`Spectrum.gaussian`, :meth:`Spectrum.band`),
  a weighted :meth:`Spectrum.sum` of spectra, or a study-file table
  (:meth:`Spectrum.from_spec`).
- :func:`synthesize`: random-phase sum of sinusoids on the FFT grid (method below).
- :func:`highpass_state_space`, :func:`integrate`: the drift-removal high-pass applied
  consistently to acceleration, velocity and displacement (method below), giving a
  :class:`BaseMotion`.
- :func:`load_acceleration_csv`: a measured record in m/s² with its sample rate.
- :func:`third_octave_bands`, :func:`band_edges`, :func:`band_power`,
  :func:`psd_comparison`: one-third-octave bands of IEC 61260-1 (base 10) and the
  band comparison of target and generated PSD, a :class:`PsdComparison`.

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

One-third-octave bands
----------------------
Base-10 bands of IEC 61260-1:2014 (5.2–5.4): exact mid-band frequency
f_m = 10^(n/10) Hz (n integer; 1000 Hz for n = 30), edges f_m·10^(∓1/20), labelled by
the nominal (preferred, ISO 266) frequencies 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3,
8 × 10^k Hz. Nominal values are labels only: every computation uses the exact edges.
"""

from __future__ import annotations

import json
import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import control
import numpy as np
import pandas as pd
import scipy.integrate
import scipy.linalg
import scipy.signal
import scipy.special

from workbench.errors import InputError

__all__ = [
    "STANDARD_GRAVITY",
    "ACCELERATION_UNITS",
    "Spectrum",
    "load_spectrum_csv",
    "synthesize",
    "BaseMotion",
    "highpass_state_space",
    "integrate",
    "load_acceleration_csv",
    "third_octave_bands",
    "band_edges",
    "band_power",
    "PsdComparison",
    "psd_comparison",
]

#: Standard acceleration of gravity, m/s² (3rd CGPM 1901; ISO 80000-3).
STANDARD_GRAVITY = 9.80665

#: Accepted acceleration units of measured records and their factor to m/s².
ACCELERATION_UNITS: Mapping[str, float] = {
    "m/s2": 1.0,
    "g": STANDARD_GRAVITY,
    "mm/s2": 1e-3,
    "cm/s2": 1e-2,
}

# Column names of a spectrum table (load_spectrum_csv, Spectrum.from_spec).
_F_COLUMN = "f_hz"
_PSD_COLUMN = "psd_m2s4_per_hz"

# Sub-bin points of the midpoint rule that averages S(f) over one FFT bin (synthesize).
_BIN_POINTS = 8

# The share of the target's power that selects the bands checked in psd_comparison.
_MAIN_FRACTION = 0.95

# Preferred (nominal) mantissas of one-third-octave mid-band frequencies (ISO 266,
# IEC 61260-1:2014 Annex E), indexed by n mod 10 where f_m = 10^(n/10).
_NOMINAL_MANTISSA = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)

# Ratio of a band's width to its exact mid-band frequency: 10^(1/20) − 10^(−1/20).
_BAND_WIDTH_RATIO = 10 ** (1 / 20) - 10 ** (-1 / 20)

# A time column is taken as uniform when every step is within this share of the mean.
_TIME_STEP_TOLERANCE = 0.01

# Header names taken as a time column when time_column is not given (lower case,
# spaces removed).
_TIME_NAME = re.compile(r"^(t|time)(_s|\[s\]|\(s\)|_sec|\[sec\])?$")


# ---------------------------------------------------------------------------------------
# small validators
# ---------------------------------------------------------------------------------------
def _number(value: Any, key: str, source: str | None, *, positive: bool = True) -> float:
    """A finite real number (positive unless told), else InputError naming the key."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InputError(f"{key} = {value!r}: expected a number", source)
    x = float(value)
    if not math.isfinite(x) or (positive and x <= 0):
        want = "a finite number > 0" if positive else "a finite number"
        raise InputError(f"{key} = {value!r}: expected {want}", source)
    return x


def _integer(value: Any, key: str, source: str | None, minimum: int) -> int:
    """An integer >= minimum (an integral float is accepted), else InputError."""
    if isinstance(value, bool):
        raise InputError(f"{key} = {value!r}: expected an integer >= {minimum}", source)
    if isinstance(value, float | np.floating) and float(value).is_integer():
        value = int(value)
    if not isinstance(value, int | np.integer) or int(value) < minimum:
        raise InputError(f"{key} = {value!r}: expected an integer >= {minimum}", source)
    return int(value)


# ---------------------------------------------------------------------------------------
# spectra
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Spectrum:
    """A one-sided acceleration power spectral density S(f), (m/s²)²/Hz, f in Hz.

    Build one with :meth:`from_table`, :func:`load_spectrum_csv`, :meth:`gaussian`,
    :meth:`band`, :meth:`sum` or :meth:`from_spec`, not by calling the class. One-sided
    means the mean square of the acceleration is the integral of S over f ≥ 0. S is
    zero for f < 0.

    Attributes
    ----------
    kind
        ``"table"``, ``"gaussian"``, ``"band"`` or ``"sum"``.
    parameters
        The shape's parameters as ``(name, value)`` pairs, in the units of the
        constructor that made it (Hz, or dimensionless).
    scale
        Level, (m/s²)²/Hz: the peak of a Gaussian, the plateau of a band shape, the
        factor applied to a table or to a weighted sum.
    f_table, psd_table
        The table's points (Hz, (m/s²)²/Hz, before ``scale``) for ``kind="table"``.
    terms
        ``(weight, spectrum)`` pairs of a ``"sum"``; weights dimensionless.
    name
        A label (e.g. the file stem ``"AT1x"``).
    source
        Where it came from (a file path, or empty).
    """

    kind: str
    parameters: tuple[tuple[str, float], ...] = ()
    scale: float = 1.0
    f_table: np.ndarray | None = None
    psd_table: np.ndarray | None = None
    terms: tuple[tuple[float, Spectrum], ...] = ()
    name: str = ""
    source: str = ""

    # -- constructors ---------------------------------------------------------------------
    @classmethod
    def from_table(
        cls,
        f: Sequence[float] | np.ndarray,
        psd: Sequence[float] | np.ndarray,
        *,
        name: str = "",
        source: str = "",
    ) -> Spectrum:
        """A spectrum given by points, interpolated log-log, zero outside the table.

        Between two points with positive frequency and positive PSD, S follows the power
        law through them (a straight line on log-log axes); on a segment touching f = 0
        or a zero PSD value it is linear. Outside [f[0], f[-1]] it is zero.

        Parameters
        ----------
        f
            Frequencies, Hz: at least two, finite, >= 0, strictly increasing.
        psd
            One-sided acceleration PSD at ``f``, (m/s²)²/Hz: finite, >= 0, not all zero.
        name
            A label.
        source
            Where the table came from (a file), used in error messages.

        Returns
        -------
        Spectrum
            ``kind="table"``.

        Raises
        ------
        InputError
            Wrong lengths, non-increasing or negative frequencies, negative PSD.

        Examples
        --------
        >>> s = Spectrum.from_table([1.0, 10.0], [1e-2, 1e-4])
        >>> round(float(s.psd(10**0.5)), 15)  # the power law through the points
        0.001
        """
        src = source or None
        try:
            fa = np.asarray(f, dtype=float).ravel()
            sa = np.asarray(psd, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
            raise InputError(f"spectrum table: expected numbers ({exc})", src) from None
        if fa.size != sa.size:
            raise InputError(
                f"spectrum table: {fa.size} frequencies ({_F_COLUMN}) but {sa.size} PSD "
                f"values ({_PSD_COLUMN}); expected the same number",
                src,
            )
        if fa.size < 2:
            raise InputError(f"spectrum table: {fa.size} point(s); expected at least 2", src)
        for col, arr in ((_F_COLUMN, fa), (_PSD_COLUMN, sa)):
            bad = ~np.isfinite(arr)
            if bad.any():
                i = int(np.argmax(bad))
                raise InputError(f"{col}[{i}] = {arr[i]}: expected a finite number", src)
        if fa[0] < 0:
            raise InputError(f"{_F_COLUMN}[0] = {fa[0]} Hz: expected >= 0", src)
        steps = np.diff(fa)
        if (steps <= 0).any():
            i = int(np.argmax(steps <= 0)) + 1
            raise InputError(
                f"{_F_COLUMN}[{i}] = {fa[i]} Hz after {fa[i - 1]} Hz: expected strictly "
                "increasing frequencies",
                src,
            )
        if (sa < 0).any():
            i = int(np.argmax(sa < 0))
            raise InputError(f"{_PSD_COLUMN}[{i}] = {sa[i]}: expected a PSD >= 0", src)
        if not (sa > 0).any():
            raise InputError(f"{_PSD_COLUMN}: all values are zero; expected some power", src)
        fa.setflags(write=False)
        sa.setflags(write=False)
        return cls("table", f_table=fa, psd_table=sa, name=name, source=source)

    @classmethod
    def gaussian(cls, f0: float, sigma: float, rms: float = 1.0, *, name: str = "") -> Spectrum:
        """A Gaussian bump S(f) = L·exp(−(f − f0)²/(2σ²)) for f >= 0.

        Parameters
        ----------
        f0
            Centre frequency, Hz (> 0).
        sigma
            Standard deviation σ of the bump, Hz (> 0).
        rms
            Total rms acceleration of the spectrum, m/s² (> 0): the level L,
            (m/s²)²/Hz, is chosen so that the integral of S over f >= 0 is rms².
        name
            A label.

        Returns
        -------
        Spectrum
            ``kind="gaussian"``.

        Examples
        --------
        >>> s = Spectrum.gaussian(1.5, 0.6, rms=1.0)
        >>> round(s.rms(), 12)
        1.0
        """
        f0 = _number(f0, "f0", None)
        sigma = _number(sigma, "sigma", None)
        rms = _number(rms, "rms", None)
        shape = cls("gaussian", parameters=(("f0", f0), ("sigma", sigma)), name=name)
        return replace(shape, scale=rms**2 / shape._base_integral(0.0, math.inf))

    @classmethod
    def band(
        cls,
        f_low: float,
        f_high: float,
        rms: float = 1.0,
        *,
        order_low: int = 2,
        order_high: int = 2,
        f_peak: float | None = None,
        peak_gain: float = 1.0,
        peak_q: float = 2.0,
        name: str = "",
    ) -> Spectrum:
        """A smooth band-pass shape in log frequency, with an optional resonance peak.

        S(f) = L·B_low(f)·B_high(f)·P(f) with the squared magnitudes of Butterworth
        filters, B_low = 1/(1 + (f_low/f)^(2 n_l)) (a rise as f^(2 n_l) below f_low:
        40 dB/decade for the default second order) and B_high = 1/(1 + (f/f_high)^(2 n_h))
        (a fall as f^(−2 n_h) above f_high), and the squared magnitude of a second-order
        peaking filter (s² + s·√g·ω_p/Q + ω_p²)/(s² + s·ω_p/Q + ω_p²) at s = j2πf::

            P(f) = ((1 − r²)² + g (r/Q)²) / ((1 − r²)² + (r/Q)²),   r = f/f_peak

        which is 1 far from f_peak and g at f_peak.

        Parameters
        ----------
        f_low
            Lower corner, Hz (> 0).
        f_high
            Upper corner, Hz (> f_low).
        rms
            Total rms acceleration, m/s² (> 0): the level L, (m/s²)²/Hz, is chosen so
            that the integral of S over f >= 0 is rms².
        order_low, order_high
            Orders n_l, n_h (integers >= 1) of the rise and the fall.
        f_peak
            Frequency of the resonance peak, Hz (> 0), or None for no peak.
        peak_gain
            g, the PSD ratio at f_peak with and without the peak (> 0; < 1 is a notch).
        peak_q
            Q of the peak (> 0); its half-power width is about f_peak/Q.
        name
            A label.

        Returns
        -------
        Spectrum
            ``kind="band"``.

        Raises
        ------
        InputError
            A corner, order or peak parameter out of range.
        """
        f_low = _number(f_low, "f_low", None)
        f_high = _number(f_high, "f_high", None)
        if f_high <= f_low:
            raise InputError(f"f_high = {f_high} Hz: expected > f_low = {f_low} Hz")
        params: list[tuple[str, float]] = [
            ("f_low", f_low),
            ("f_high", f_high),
            ("order_low", float(_integer(order_low, "order_low", None, 1))),
            ("order_high", float(_integer(order_high, "order_high", None, 1))),
        ]
        if f_peak is None and (peak_gain != 1.0 or peak_q != 2.0):
            raise InputError("peak_gain and peak_q need f_peak (the peak's frequency, Hz)")
        if f_peak is not None:
            params += [
                ("f_peak", _number(f_peak, "f_peak", None)),
                ("peak_gain", _number(peak_gain, "peak_gain", None)),
                ("peak_q", _number(peak_q, "peak_q", None)),
            ]
        rms = _number(rms, "rms", None)
        shape = cls("band", parameters=tuple(params), name=name)
        return replace(shape, scale=rms**2 / shape._base_integral(0.0, math.inf))

    @classmethod
    def sum(cls, terms: Sequence[tuple[float, Spectrum]], *, name: str = "") -> Spectrum:
        """A weighted sum S(f) = Σ w_i S_i(f) of spectra.

        With shapes made at their default rms of 1 m/s², a weight is the term's mean
        square in (m/s²)², so ``[(0.8, tractor_bump), (0.2, broad_band)]`` puts 80 % of
        the power in the bump and has a total rms of 1 m/s².

        Parameters
        ----------
        terms
            ``(weight, spectrum)`` pairs; weights dimensionless, >= 0, not all zero.
        name
            A label.

        Returns
        -------
        Spectrum
            ``kind="sum"``.
        """
        checked: list[tuple[float, Spectrum]] = []
        for i, term in enumerate(terms):
            try:
                weight, spectrum = term
            except (TypeError, ValueError):
                raise InputError(f"terms[{i}]: expected a (weight, Spectrum) pair") from None
            if not isinstance(spectrum, Spectrum):
                raise InputError(f"terms[{i}]: {spectrum!r} is not a Spectrum")
            w = _number(weight, f"terms[{i}] weight", None, positive=False)
            if w < 0:
                raise InputError(f"terms[{i}] weight = {w}: expected >= 0")
            checked.append((w, spectrum))
        if not checked or all(w == 0 for w, _ in checked):
            raise InputError("sum of spectra: expected at least one term with a weight > 0")
        return cls("sum", terms=tuple(checked), name=name)

    @classmethod
    def from_spec(
        cls,
        spec: Mapping[str, Any],
        source: str = "",
        base_dir: str | Path | None = None,
    ) -> Spectrum:
        """A spectrum from a study-file table.

        Accepted forms (keys in brackets are optional; ``rms`` in m/s² sets the total
        rms of the result, default 1 for shapes and unchanged for tables and sums;
        ``name`` is a label)::

            {shape="gaussian", f0=1.5, sigma=0.6, [rms], [name]}
            {shape="band", f_low=0.8, f_high=8, [order_low=2], [order_high=2],
             [f_peak], [peak_gain=1], [peak_q=2], [rms], [name]}
            {shape="sum", terms=[{weight=0.8, shape=...}, {weight=0.2, file=...}],
             [rms], [name]}
            {file="data/spectra/AT1x.csv", [rms], [name]}
            {f_hz=[...], psd_m2s4_per_hz=[...], [rms], [name]}

        Parameters
        ----------
        spec
            The table (a mapping, e.g. from ``tomllib``).
        source
            Where the table is (file and section), used in error messages.
        base_dir
            Directory that relative ``file`` paths are resolved against (default: the
            current directory).

        Returns
        -------
        Spectrum

        Raises
        ------
        InputError
            Unknown shape or key, a missing or wrong value, an unreadable file; the
            message names the key.
        """
        src = source or None
        if not isinstance(spec, Mapping):
            raise InputError(f"spectrum: {spec!r}: expected a table", src)
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        keys = set(spec)
        name = spec.get("name", "")
        if not isinstance(name, str):
            raise InputError(f"name = {name!r}: expected a string", src)

        def check_keys(allowed: set[str], required: set[str]) -> None:
            for key in sorted(keys - allowed, key=str):
                raise InputError(
                    f"unknown key {key!r}; expected one of {sorted(allowed)}",
                    src,
                )
            for key in sorted(required - keys):
                raise InputError(f"missing key {key!r}", src)

        common = {"rms", "name"}
        if "shape" in keys:
            shape = spec["shape"]
            if shape == "gaussian":
                check_keys({"shape", "f0", "sigma"} | common, {"f0", "sigma"})
                try:
                    out = cls.gaussian(spec["f0"], spec["sigma"], spec.get("rms", 1.0), name=name)
                except InputError as err:
                    raise InputError(str(err), src) from None
                return out
            if shape == "band":
                optional = {"order_low", "order_high", "f_peak", "peak_gain", "peak_q"}
                check_keys({"shape", "f_low", "f_high"} | optional | common, {"f_low", "f_high"})
                if "f_peak" not in keys:
                    for key in ("peak_gain", "peak_q"):
                        if key in keys:
                            raise InputError(f"key {key!r} needs 'f_peak'", src)
                kwargs = {k: spec[k] for k in optional if k in keys}
                try:
                    out = cls.band(
                        spec["f_low"], spec["f_high"], spec.get("rms", 1.0), name=name, **kwargs
                    )
                except InputError as err:
                    raise InputError(str(err), src) from None
                return out
            if shape == "sum":
                check_keys({"shape", "terms"} | common, {"terms"})
                raw_terms = spec["terms"]
                if not isinstance(raw_terms, Sequence) or isinstance(raw_terms, str):
                    raise InputError(f"terms = {raw_terms!r}: expected a list of tables", src)
                terms: list[tuple[float, Spectrum]] = []
                for i, raw in enumerate(raw_terms):
                    where = f"{source} terms[{i}]".strip()
                    if not isinstance(raw, Mapping):
                        raise InputError(f"{raw!r}: expected a table with 'weight'", where)
                    if "weight" not in raw:
                        raise InputError("missing key 'weight'", where)
                    weight = _number(raw["weight"], "weight", where, positive=False)
                    if weight < 0:
                        raise InputError(f"weight = {weight}: expected >= 0", where)
                    rest = {k: v for k, v in raw.items() if k != "weight"}
                    terms.append((weight, cls.from_spec(rest, where, base)))
                try:
                    out = cls.sum(terms, name=name)
                except InputError as err:
                    raise InputError(str(err), src) from None
                return out._with_rms(spec, src)
            raise InputError(
                f"shape = {shape!r}: unknown shape; expected 'gaussian', 'band' or 'sum'", src
            )
        if "file" in keys:
            check_keys({"file"} | common, {"file"})
            file = spec["file"]
            if not isinstance(file, str | Path):
                raise InputError(f"file = {file!r}: expected a path", src)
            path = Path(file)
            if not path.is_absolute():
                path = base / path
            out = load_spectrum_csv(path)
            if name:
                out = replace(out, name=name)
            return out._with_rms(spec, src)
        if _F_COLUMN in keys or _PSD_COLUMN in keys:
            check_keys({_F_COLUMN, _PSD_COLUMN} | common, {_F_COLUMN, _PSD_COLUMN})
            out = cls.from_table(spec[_F_COLUMN], spec[_PSD_COLUMN], name=name, source=source)
            return out._with_rms(spec, src)
        raise InputError(
            f"spectrum {dict(spec)!r}: expected a key 'shape', 'file' or '{_F_COLUMN}'", src
        )

    # -- evaluation -----------------------------------------------------------------------
    def psd(self, f: float | np.ndarray) -> np.ndarray:
        """The PSD at frequencies ``f``.

        Parameters
        ----------
        f
            Frequency, Hz (any shape; S = 0 for f < 0).

        Returns
        -------
        numpy.ndarray
            S(f), (m/s²)²/Hz, same shape as ``f``.
        """
        fa = np.asarray(f, dtype=float)
        return self.scale * self._base_psd(fa)

    def mean_square(self, f_min: float = 0.0, f_max: float = math.inf) -> float:
        """The integral of S over [f_min, f_max]: the mean square in that band.

        Exact for tables (power-law segments) and Gaussians (error function); adaptive
        quadrature in log frequency for band shapes.

        Parameters
        ----------
        f_min, f_max
            Band limits, Hz (f_max may be ``inf``).

        Returns
        -------
        float
            Mean square acceleration, (m/s²)².
        """
        lo, hi = max(float(f_min), 0.0), float(f_max)
        if not hi > lo:
            return 0.0
        return self.scale * self._base_integral(lo, hi)

    def rms(self, f_min: float = 0.0, f_max: float = math.inf) -> float:
        """The rms acceleration in [f_min, f_max], m/s² (square root of :meth:`mean_square`).

        Parameters
        ----------
        f_min, f_max
            Band limits, Hz.
        """
        return math.sqrt(self.mean_square(f_min, f_max))

    def scaled(self, rms: float) -> Spectrum:
        """The same shape with total rms (over f >= 0) equal to ``rms``, m/s² (> 0)."""
        rms = _number(rms, "rms", self.source or None)
        return replace(self, scale=self.scale * rms**2 / self.mean_square())

    # -- plain data -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The resolved spec: a table that :meth:`from_spec` turns back into this spectrum.

        Tables are written inline (``f_hz``, ``psd_m2s4_per_hz`` with the level applied),
        shapes by their parameters; ``rms`` (m/s²) is the total rms.
        """
        out: dict[str, Any]
        if self.kind == "table":
            assert self.f_table is not None and self.psd_table is not None
            out = {
                _F_COLUMN: self.f_table.tolist(),
                _PSD_COLUMN: (self.scale * self.psd_table).tolist(),
            }
        elif self.kind == "sum":
            out = {
                "shape": "sum",
                "terms": [{"weight": w, **s.to_dict()} for w, s in self.terms],
                "rms": self.rms(),
            }
        else:
            p = dict(self.parameters)
            for key in ("order_low", "order_high"):
                if key in p:
                    p[key] = int(p[key])
            out = {"shape": self.kind, **p, "rms": self.rms()}
        if self.name:
            out["name"] = self.name
        return out

    def to_json(self) -> str:
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict())

    # -- internals --------------------------------------------------------------------------
    def _with_rms(self, spec: Mapping[str, Any], src: str | None) -> Spectrum:
        if "rms" not in spec:
            return self
        rms = _number(spec["rms"], "rms", src)
        return self.scaled(rms)

    def _base_psd(self, f: np.ndarray) -> np.ndarray:
        p = dict(self.parameters)
        if self.kind == "gaussian":
            g = np.exp(-0.5 * ((f - p["f0"]) / p["sigma"]) ** 2)
            return np.where(f >= 0, g, 0.0)
        if self.kind == "band":
            return self._band_shape(f, p)
        if self.kind == "sum":
            total = np.zeros(np.shape(f))
            for w, s in self.terms:
                total = total + w * s.psd(f)
            return total
        return _loglog_interp(f, self.f_table, self.psd_table)

    @staticmethod
    def _band_shape(f: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
        fp = np.where(f > 0, f, 1.0)  # placeholder where f <= 0 (result set to 0 there)
        with np.errstate(over="ignore"):
            b_low = 1.0 / (1.0 + (p["f_low"] / fp) ** (2 * p["order_low"]))
            b_high = 1.0 / (1.0 + (fp / p["f_high"]) ** (2 * p["order_high"]))
        shape = b_low * b_high
        if "f_peak" in p:
            r = fp / p["f_peak"]
            d2 = (1.0 - r**2) ** 2
            rq2 = (r / p["peak_q"]) ** 2
            shape = shape * (d2 + p["peak_gain"] * rq2) / (d2 + rq2)
        return np.where(f > 0, shape, 0.0)

    def _base_integral(self, lo: float, hi: float) -> float:
        """Integral of the unscaled shape over [lo, hi], 0 <= lo < hi <= inf."""
        p = dict(self.parameters)
        if self.kind == "gaussian":
            # ∫ exp(−(f−f0)²/2σ²) df = σ √(π/2) [erf((f−f0)/(σ√2))] between the limits
            k = p["sigma"] * math.sqrt(2.0)
            e_hi = 1.0 if math.isinf(hi) else math.erf((hi - p["f0"]) / k)
            return p["sigma"] * math.sqrt(math.pi / 2) * (e_hi - math.erf((lo - p["f0"]) / k))
        if self.kind == "sum":
            return sum(w * s.mean_square(lo, hi) for w, s in self.terms)
        if self.kind == "band":
            return _band_integral(self, p, lo, hi)
        assert self.f_table is not None and self.psd_table is not None
        return _table_integral(self.f_table, self.psd_table, lo, hi)


def _band_integral(spectrum: Spectrum, p: Mapping[str, float], lo: float, hi: float) -> float:
    """∫ of the band shape over [lo, hi] by adaptive quadrature in u = ln f.

    The tails beyond 1e-6·f_low and 1e6·f_high hold a share below 1e-6 of the total
    (the shape falls at least as f^2 below f_low and as f^-2 above f_high) and are
    left out.
    """
    a = max(lo, p["f_low"] * 1e-6)
    b = min(hi, p["f_high"] * 1e6)
    if not b > a:
        return 0.0
    marks = [p["f_low"], p["f_high"]]
    if "f_peak" in p:
        q = p["peak_q"]
        marks += [p["f_peak"] * (1 - 0.5 / q), p["f_peak"], p["f_peak"] * (1 + 0.5 / q)]
    cuts = sorted({math.log(a), math.log(b), *(math.log(m) for m in marks if a < m < b)})

    def integrand(u: float) -> float:
        f = math.exp(u)
        return float(spectrum._band_shape(np.array(f), p)) * f

    total = 0.0
    for u0, u1 in zip(cuts[:-1], cuts[1:], strict=True):
        val, _ = scipy.integrate.quad(integrand, u0, u1, epsabs=0.0, epsrel=1e-10, limit=200)
        total += val
    return total


def _loglog_segments(ft: np.ndarray, st: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per table segment: whether it is a power law, and its exponent."""
    power_law = (ft[:-1] > 0) & (st[:-1] > 0) & (st[1:] > 0)
    alpha = np.zeros(ft.size - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha[power_law] = np.log(st[1:][power_law] / st[:-1][power_law]) / np.log(
            ft[1:][power_law] / ft[:-1][power_law]
        )
    return power_law, alpha


def _loglog_interp(f: np.ndarray, ft: np.ndarray | None, st: np.ndarray | None) -> np.ndarray:
    """Table interpolation: power law between positive points, linear otherwise, 0 outside."""
    assert ft is not None and st is not None
    out = np.zeros(np.shape(f))
    inside = (f >= ft[0]) & (f <= ft[-1])
    if not inside.any():
        return out
    x = f[inside]
    i = np.clip(np.searchsorted(ft, x, side="right") - 1, 0, ft.size - 2)
    power_law, alpha = _loglog_segments(ft, st)
    f1, f2, s1, s2 = ft[i], ft[i + 1], st[i], st[i + 1]
    linear = s1 + (s2 - s1) * (x - f1) / (f2 - f1)
    with np.errstate(divide="ignore", invalid="ignore"):
        law = s1 * (x / f1) ** alpha[i]
    out[inside] = np.where(power_law[i], law, linear)
    return out


def _table_integral(ft: np.ndarray, st: np.ndarray, lo: float, hi: float) -> float:
    """Exact integral of the table interpolant over [lo, hi] (0 outside the table)."""
    a, b = max(lo, ft[0]), min(hi, ft[-1])
    if not b > a:
        return 0.0
    grid = np.concatenate(([a], ft[(ft > a) & (ft < b)], [b]))
    s = _loglog_interp(grid, ft, st)
    mid = 0.5 * (grid[:-1] + grid[1:])
    seg = np.clip(np.searchsorted(ft, mid, side="right") - 1, 0, ft.size - 2)
    power_law, alpha = _loglog_segments(ft, st)
    f1, f2, s1, s2 = grid[:-1], grid[1:], s[:-1], s[1:]
    area = 0.5 * (s1 + s2) * (f2 - f1)  # linear segments: trapezoid is exact
    law = power_law[seg] & (s1 > 0)
    if law.any():
        al, g1, g2, h1 = alpha[seg][law], f1[law], f2[law], s1[law]
        ratio = g2 / g1
        near_minus_one = np.abs(al + 1.0) < 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            general = h1 * g1 * (ratio ** (al + 1.0) - 1.0) / (al + 1.0)
        area[law] = np.where(near_minus_one, h1 * g1 * np.log(ratio), general)
    return float(area.sum())


def _read_csv(path: Path) -> pd.DataFrame:
    """A CSV file with a header line as strings; blank rows at the end dropped."""
    src = str(path)
    if not path.is_file():
        raise InputError("file not found; expected a CSV file with a header line", src)
    try:
        frame = pd.read_csv(
            path, dtype=str, keep_default_na=False, skip_blank_lines=False, skipinitialspace=True
        )
    except pd.errors.EmptyDataError:
        raise InputError("the file is empty; expected a header line and data rows", src) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable CSV file ({exc})", src) from None
    frame.columns = [str(c).strip() for c in frame.columns]
    frame = frame.fillna("")
    empty = (frame == "").all(axis=1).to_numpy()
    n = len(frame)
    while n > 0 and empty[n - 1]:
        n -= 1
    return frame.iloc[:n]


def _numeric_column(frame: pd.DataFrame, column: str, src: str) -> np.ndarray:
    """One column as finite floats; InputError naming the column and line otherwise."""
    raw = frame[column].astype(str).str.strip()
    values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(
            f"column {column!r}, line {i + 2}: {raw.iloc[i]!r} is not a finite number", src
        )
    return values


def load_spectrum_csv(path: str | Path, *, name: str | None = None) -> Spectrum:
    """A tabulated spectrum from a CSV file with columns ``f_hz`` and ``psd_m2s4_per_hz``.

    The file has a header line; other columns are ignored. The spectrum is interpolated
    log-log between the points and is zero outside the table (:meth:`Spectrum.from_table`).

    Parameters
    ----------
    path
        The CSV file.
    name
        Label of the spectrum (default: the file stem, e.g. ``"AT1x"``).

    Returns
    -------
    Spectrum
        ``kind="table"``, with ``source`` the file path.

    Raises
    ------
    InputError
        A missing file or column, a non-numeric value, non-increasing frequencies or a
        negative PSD; the message names the file, the column and the line.
    """
    p = Path(path)
    src = str(p)
    frame = _read_csv(p)
    for col in (_F_COLUMN, _PSD_COLUMN):
        if col not in frame.columns:
            raise InputError(
                f"missing column {col!r}; the file has {list(frame.columns)}, expected "
                f"columns {_F_COLUMN!r} (Hz) and {_PSD_COLUMN!r} ((m/s²)²/Hz)",
                src,
            )
    f = _numeric_column(frame, _F_COLUMN, src)
    s = _numeric_column(frame, _PSD_COLUMN, src)
    if f.size < 2:
        raise InputError(f"{f.size} data row(s); expected at least 2", src)
    steps = np.diff(f)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise InputError(
            f"column {_F_COLUMN!r}, line {i + 2}: {f[i]} Hz after {f[i - 1]} Hz; expected "
            "strictly increasing frequencies",
            src,
        )
    if f[0] < 0:
        raise InputError(f"column {_F_COLUMN!r}, line 2: {f[0]} Hz; expected >= 0", src)
    if (s < 0).any():
        i = int(np.argmax(s < 0))
        raise InputError(f"column {_PSD_COLUMN!r}, line {i + 2}: {s[i]}; expected a PSD >= 0", src)
    return Spectrum.from_table(f, s, name=p.stem if name is None else name, source=src)


# ---------------------------------------------------------------------------------------
# synthesis
# ---------------------------------------------------------------------------------------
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
    # mean of S over each bin [f_k − Δf/2, f_k + Δf/2] by the midpoint rule, times Δf
    offsets = ((np.arange(_BIN_POINTS) + 0.5) / _BIN_POINTS - 0.5) * df
    power = spectrum.psd(fk[:, None] + offsets[None, :]).mean(axis=1) * df
    power[0] = 0.0
    if n % 2 == 0:
        power[-1] = 0.0
    if f_band is not None:
        try:
            f_lo, f_hi = f_band
        except (TypeError, ValueError):
            raise InputError(f"f_band = {f_band!r}: expected (f_min, f_max) in Hz") from None
        f_lo = _number(f_lo, "f_band[0]", None, positive=False)
        f_hi = _number(f_hi, "f_band[1]", None)
        if not f_hi > f_lo:
            raise InputError(f"f_band = {f_band!r}: expected f_min < f_max")
        power[(fk < f_lo) | (fk > f_hi)] = 0.0
    represented = float(power.sum())
    if not represented > 0:
        raise InputError(
            f"the spectrum has no power in the represented bins ({df:g} Hz … {fs / 2:g} Hz"
            + (f", f_band {f_band}" if f_band is not None else "")
            + "); expected some"
        )
    if f_band is None:
        total = spectrum.mean_square()
        if math.isfinite(total) and represented < 0.99 * total:
            warnings.warn(
                f"synthesize: {100 * (1 - represented / total):.1f} % of the spectrum's "
                f"power lies below {df / 2:g} Hz or above {fs / 2:g} Hz and is not in the "
                "record" + ("; the rms target is met by scaling the rest" if rms else ""),
                UserWarning,
                stacklevel=2,
            )
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=fk.size)
    amplitude = np.sqrt(2.0 * power)
    acc = np.fft.irfft(0.5 * n * amplitude * np.exp(1j * phase), n=n)
    if rms is not None:
        acc *= rms / np.sqrt(np.mean(acc**2))
    return acc


# ---------------------------------------------------------------------------------------
# drift-free integration
# ---------------------------------------------------------------------------------------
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
        """:meth:`summary` as JSON; with ``samples=True`` the time series as well (SI)."""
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
    try:
        u = np.asarray(acc, dtype=float)
    except (TypeError, ValueError):
        raise InputError("acc: expected an array of numbers (m/s²)") from None
    if u.ndim != 1 or u.size < 2:
        raise InputError(f"acc: shape {u.shape}; expected a 1-D record of >= 2 samples")
    if not np.isfinite(u).all():
        i = int(np.argmax(~np.isfinite(u)))
        raise InputError(f"acc[{i}] = {u[i]}: expected finite samples")
    dt = 1.0 / fs
    a, b, c, d = _highpass_matrices(hp, n)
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
    xi = (v @ eta).real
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


# ---------------------------------------------------------------------------------------
# measured records
# ---------------------------------------------------------------------------------------
def _unit_factor(unit: Any, src: str) -> float:
    key = str(unit).strip().lower().replace(" ", "").replace("^", "").replace("²", "2")
    if key not in ACCELERATION_UNITS:
        raise InputError(
            f"unit = {unit!r}: unknown acceleration unit; expected one of "
            f"{list(ACCELERATION_UNITS)}",
            src,
        )
    return ACCELERATION_UNITS[key]


def _is_time_name(name: str) -> bool:
    return bool(_TIME_NAME.match(name.strip().lower().replace(" ", "")))


def _uniform_rate(t: np.ndarray, column: str, src: str) -> float:
    """Sample rate from a time column that must be increasing and uniform."""
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise InputError(
            f"time column {column!r}, line {i + 2}: {t[i]} s after {t[i - 1]} s; expected "
            "strictly increasing time",
            src,
        )
    typical = float(np.median(steps))
    off = np.abs(steps - typical) > _TIME_STEP_TOLERANCE * typical
    if off.any():
        i = int(np.argmax(off)) + 1
        raise InputError(
            f"time column {column!r}, line {i + 2}: step {steps[i - 1]:g} s against a "
            f"typical step of {typical:g} s; expected a uniform sample rate (steps within "
            f"{100 * _TIME_STEP_TOLERANCE:g} %): resample the record first",
            src,
        )
    return (t.size - 1) / (t[-1] - t[0])


def load_acceleration_csv(
    path: str | Path,
    column: str | None = None,
    unit: str = "m/s2",
    fs: float | None = None,
    time_column: str | None = None,
) -> tuple[np.ndarray, float]:
    """A measured acceleration record from a CSV file with a header line.

    The sample rate comes from the time column when the file has one (``time_column``,
    or else a column named ``t``, ``time``, ``t_s``, ``time_s``, ``t [s]``, ``time (s)``,
    any case); it must be finite, strictly increasing and uniform (every step within
    1 % of the median step). Without a time column ``fs`` is required. The mean (sensor
    offset) is removed.

    Parameters
    ----------
    path
        The CSV file.
    column
        The acceleration column; None takes the only column that is not the time.
    unit
        Unit of the acceleration column: ``"m/s2"``, ``"g"`` (9.80665 m/s²),
        ``"mm/s2"`` or ``"cm/s2"``.
    fs
        Sample rate, Hz: required without a time column; with one, it must agree with
        it within 1 %.
    time_column
        The time column (s); None looks for one by name.

    Returns
    -------
    acceleration : numpy.ndarray
        The record in m/s², mean removed.
    fs : float
        Its sample rate, Hz.

    Raises
    ------
    InputError
        A missing file or column, a non-numeric or NaN value, a non-increasing or
        non-uniform time column, no sample rate, an unknown unit; the message names the
        file, the column or line, and what was expected.
    """
    p = Path(path)
    src = str(p)
    factor = _unit_factor(unit, src)
    frame = _read_csv(p)
    columns = list(frame.columns)
    if time_column is not None:
        if time_column not in columns:
            raise InputError(
                f"time column {time_column!r} not found; the file has columns {columns}", src
            )
        t_col: str | None = time_column
    else:
        found = [c for c in columns if _is_time_name(c) and c != column]
        if len(found) > 1:
            raise InputError(f"several time columns {found}; give time_column= to pick one", src)
        t_col = found[0] if found else None
    if column is None:
        candidates = [c for c in columns if c != t_col]
        if len(candidates) != 1:
            raise InputError(
                f"the file has columns {columns}; give column= to say which one is the "
                "acceleration",
                src,
            )
        column = candidates[0]
    elif column not in columns:
        raise InputError(f"column {column!r} not found; the file has columns {columns}", src)
    if column == t_col:
        raise InputError(f"column {column!r} is the time column; expected an acceleration", src)
    acc = _numeric_column(frame, column, src)
    if acc.size < 2:
        raise InputError(f"{acc.size} data row(s); expected a record of at least 2 samples", src)
    if t_col is not None:
        rate = _uniform_rate(_numeric_column(frame, t_col, src), t_col, src)
        if fs is not None:
            given = _number(fs, "fs", src)
            if abs(given - rate) > _TIME_STEP_TOLERANCE * rate:
                raise InputError(
                    f"fs = {given:g} Hz disagrees with the time column {t_col!r} "
                    f"({rate:g} Hz); expected agreement within 1 % or fs=None",
                    src,
                )
    else:
        if fs is None:
            raise InputError(
                f"no time column (columns {columns}) and no fs; expected fs= (Hz) or a "
                "time column such as 't' or 'time'",
                src,
            )
        rate = _number(fs, "fs", src)
    acc = acc * factor
    return acc - acc.mean(), rate


# ---------------------------------------------------------------------------------------
# one-third-octave comparison (paper Fig. 7)
# ---------------------------------------------------------------------------------------
def _band_index(centres: np.ndarray) -> np.ndarray:
    """Band numbers n (f_m = 10^(n/10)) of nominal centres; InputError if off-nominal."""
    c = np.asarray(centres, dtype=float)
    if c.ndim != 1 or not np.isfinite(c).all() or (c <= 0).any():
        raise InputError(f"centres = {centres!r}: expected positive one-third-octave centres")
    x = 10.0 * np.log10(c)
    n = np.round(x)
    off = np.abs(x - n) > 0.1  # nominal labels sit within 0.05 of the exact value
    if off.any():
        raise InputError(
            f"centres: {c[np.argmax(off)]} Hz is not a one-third-octave centre "
            "(IEC 61260-1: 10^(n/10) Hz, nominally 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8 "
            "× 10^k)"
        )
    return n.astype(int)


def third_octave_bands(f_min: float, f_max: float) -> np.ndarray:
    """Nominal mid-band frequencies of the one-third-octave bands in [f_min, f_max].

    A band is included when its exact mid-band frequency 10^(n/10) Hz lies in the
    range, to within the rounding of the nominal label (so ``(0.5, 80)`` gives the
    bands 0.5 … 80 Hz of ISO 2631-1 Table 3).

    Parameters
    ----------
    f_min, f_max
        Range of mid-band frequencies, Hz (0 < f_min <= f_max).

    Returns
    -------
    numpy.ndarray
        Nominal centres, Hz (IEC 61260-1:2014 Annex E / ISO 266 preferred numbers); use
        :func:`band_edges` for the exact edges.

    Examples
    --------
    >>> third_octave_bands(0.8, 3.2).tolist()
    [0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15]
    """
    lo = _number(f_min, "f_min", None)
    hi = _number(f_max, "f_max", None)
    if hi < lo:
        raise InputError(f"f_max = {hi} Hz: expected >= f_min = {lo} Hz")
    n_lo = math.ceil(10.0 * math.log10(lo) - 0.1)
    n_hi = math.floor(10.0 * math.log10(hi) + 0.1)
    n = np.arange(n_lo, n_hi + 1)
    mantissa = np.array(_NOMINAL_MANTISSA)[np.mod(n, 10)]
    return np.round(mantissa * 10.0 ** np.floor_divide(n, 10), 12)


def band_edges(centres: np.ndarray | Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Exact lower and upper edges of one-third-octave bands, Hz (IEC 61260-1, base 10).

    Parameters
    ----------
    centres
        Nominal (or exact) mid-band frequencies, Hz.

    Returns
    -------
    lower, upper : numpy.ndarray
        10^(n/10)·10^(∓1/20) Hz.

    Examples
    --------
    >>> lo, hi = band_edges([1000.0])
    >>> round(float(lo[0]), 2), round(float(hi[0]), 2)
    (891.25, 1122.02)
    """
    n = _band_index(np.atleast_1d(np.asarray(centres, dtype=float)))
    fm = 10.0 ** (n / 10.0)
    return fm * 10 ** (-1 / 20), fm * 10 ** (1 / 20)


def band_power(f: np.ndarray, psd: np.ndarray, centres: np.ndarray | Sequence[float]) -> np.ndarray:
    """Power of a sampled PSD in one-third-octave bands.

    The integral over each band's exact edges of the PSD interpolated linearly between
    the samples (exact for that interpolant, partial end intervals included).

    Parameters
    ----------
    f
        Frequencies, Hz, strictly increasing.
    psd
        One-sided PSD at ``f``, (m/s²)²/Hz.
    centres
        Nominal mid-band frequencies, Hz.

    Returns
    -------
    numpy.ndarray
        Mean square in each band, (m/s²)²; NaN for a band not inside [f[0], f[-1]].
        Divide by the band width (``band_edges``) for the band-mean PSD.
    """
    fa = np.asarray(f, dtype=float)
    sa = np.asarray(psd, dtype=float)
    if fa.ndim != 1 or fa.shape != sa.shape or fa.size < 2:
        raise InputError(
            f"band_power: f {fa.shape} and psd {sa.shape}; expected 1-D arrays of one length"
        )
    if not (np.diff(fa) > 0).all():
        raise InputError("band_power: f must be strictly increasing")
    lower, upper = band_edges(centres)
    # cumulative integral of the linear interpolant, evaluated at any frequency
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (sa[1:] + sa[:-1]) * np.diff(fa))))

    def cumulative(x: np.ndarray) -> np.ndarray:
        i = np.clip(np.searchsorted(fa, x, side="right") - 1, 0, fa.size - 2)
        h = x - fa[i]
        slope = (sa[i + 1] - sa[i]) / (fa[i + 1] - fa[i])
        return cum[i] + sa[i] * h + 0.5 * slope * h**2

    out = cumulative(upper) - cumulative(lower)
    outside = (lower < fa[0]) | (upper > fa[-1])
    out[outside] = np.nan
    return out


@dataclass(frozen=True, eq=False)
class PsdComparison:
    """Target and generated PSD in one-third-octave bands (paper Fig. 7).

    The bands checked (``in_95``) are the smallest set of bands, contiguous or not,
    that holds at least 95 % of the target's power in the compared bands: the bands
    taken in order of decreasing target power until their sum reaches 95 %.

    Attributes
    ----------
    centres
        Nominal mid-band frequencies, Hz.
    lower, upper
        Exact band edges, Hz.
    target
        Band-mean target PSD (band power / band width), (m/s²)²/Hz.
    generated
        Band-mean PSD of the record from Welch's estimate, (m/s²)²/Hz.
    level_db
        10·log10(generated/target), dB (NaN where the target is zero).
    in_95
        Boolean mask of the bands that hold 95 % of the target's power.
    coverage
        Share of the target's power from 0 to fs/2 that the compared bands hold, –.
    f
        Frequencies of the Welch estimate, Hz.
    psd
        Welch PSD of the record, (m/s²)²/Hz.
    fs
        Sample rate of the record, Hz.
    nperseg
        Welch segment length, samples (50 % overlap).
    window
        Welch window name.
    """

    centres: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    target: np.ndarray
    generated: np.ndarray
    level_db: np.ndarray
    in_95: np.ndarray
    coverage: float
    f: np.ndarray
    psd: np.ndarray
    fs: float
    nperseg: int
    window: str

    def max_error_db_95(self) -> float:
        """Largest |level difference| over the bands holding 95 % of the power, dB."""
        return float(np.max(np.abs(self.level_db[self.in_95])))

    def to_frame(self) -> pd.DataFrame:
        """One row per band (SI units in the column names)."""
        return pd.DataFrame(
            {
                "centre_hz": self.centres,
                "lower_hz": self.lower,
                "upper_hz": self.upper,
                "target_psd_m2s4_per_hz": self.target,
                "generated_psd_m2s4_per_hz": self.generated,
                "level_difference_db": self.level_db,
                "in_95": self.in_95,
            }
        )

    def to_json(self) -> str:
        """Bands, the 95 % set, coverage and the largest error as JSON (NaN -> null)."""

        def clean(arr: np.ndarray) -> list[float | None]:
            return [float(x) if math.isfinite(x) else None for x in arr]

        return json.dumps(
            {
                "centre_hz": self.centres.tolist(),
                "target_psd_m2s4_per_hz": clean(self.target),
                "generated_psd_m2s4_per_hz": clean(self.generated),
                "level_difference_db": clean(self.level_db),
                "in_95": self.in_95.tolist(),
                "coverage": self.coverage,
                "max_error_db_95": self.max_error_db_95(),
                "fs_hz": self.fs,
                "welch_nperseg": self.nperseg,
                "welch_window": self.window,
            }
        )


def psd_comparison(
    acc: np.ndarray,
    fs: float,
    spectrum: Spectrum,
    f_min: float | None = None,
    f_max: float | None = None,
    nperseg: int | None = None,
    window: str = "boxcar",
) -> PsdComparison:
    """Compare a record's PSD with a target spectrum in one-third-octave bands (Fig. 7).

    The record's PSD is Welch's estimate (``scipy.signal.welch``, 50 % overlap, mean
    removed per segment); both PSDs are averaged over each band's exact edges; the
    target's band power is the exact integral of the spectrum
    (:meth:`Spectrum.mean_square`).

    Why the default is one boxcar segment over the whole record: a band level already
    averages over the band's B·T frequency bins (B the band width, T the record length),
    which is the most averaging a record of length T allows; cutting it into windowed
    segments does not add any, it adds leakage and window cross-terms between bins. For
    a record from :func:`synthesize` (periodic in T, deterministic amplitudes) this
    estimate is exact, so the comparison checks the synthesis itself; Welch with Hann
    segments of T/4 over 180 s scatters by up to about ±1.8 dB in the 0.5–0.63 Hz bands
    (40 seeds, Gaussian 1.5 Hz / 0.6 Hz) from the estimator alone. For a measured,
    non-periodic record prefer ``window="hann"``, which keeps leakage from the record's
    ends out of weak bands.

    Parameters
    ----------
    acc
        Acceleration record, m/s².
    fs
        Its sample rate, Hz.
    spectrum
        The target PSD, (m/s²)²/Hz, at the record's level (use :meth:`Spectrum.scaled`
        to compare shapes only).
    f_min, f_max
        Range of band centres, Hz. Default: from the lowest band at least 4 Welch bins
        wide to the highest band below fs/2.
    nperseg
        Welch segment length, samples; default: the whole record.
    window
        Welch window (a ``scipy.signal.get_window`` name), default ``"boxcar"``.

    Returns
    -------
    PsdComparison

    Raises
    ------
    InputError
        A record too short, or bands beyond fs/2.
    """
    x = np.asarray(acc, dtype=float)
    fs = _number(fs, "fs", None)
    if x.ndim != 1 or x.size < 16 or not np.isfinite(x).all():
        raise InputError(f"acc: shape {x.shape}; expected a finite 1-D record of >= 16 samples")
    nperseg = x.size if nperseg is None else _integer(nperseg, "nperseg", None, 8)
    nperseg = min(nperseg, x.size)
    try:
        f, pxx = scipy.signal.welch(
            x, fs=fs, window=window, nperseg=nperseg, noverlap=nperseg // 2, detrend="constant"
        )
    except ValueError as exc:
        raise InputError(f"window = {window!r}: not a usable Welch window ({exc})") from None
    df = fs / nperseg
    lo = 4.0 * df / _BAND_WIDTH_RATIO if f_min is None else _number(f_min, "f_min", None)
    hi = (fs / 2) / 10 ** (1 / 20) if f_max is None else _number(f_max, "f_max", None)
    centres = third_octave_bands(lo, hi)
    if centres.size == 0:
        raise InputError(f"no one-third-octave band between {lo:g} Hz and {hi:g} Hz")
    lower, upper = band_edges(centres)
    if upper[-1] > fs / 2 * (1 + 1e-12):
        raise InputError(
            f"f_max = {hi:g} Hz: band {centres[-1]:g} Hz reaches {upper[-1]:g} Hz, above "
            f"fs/2 = {fs / 2:g} Hz"
        )
    width = upper - lower
    generated = band_power(f, pxx, centres) / width
    target_power = np.array([spectrum.mean_square(a, b) for a, b in zip(lower, upper, strict=True)])
    target = target_power / width
    with np.errstate(divide="ignore", invalid="ignore"):
        level_db = np.where(target > 0, 10.0 * np.log10(generated / target), np.nan)
    # the smallest set of bands with the largest target power holding >= 95 % of it
    total = float(target_power.sum())
    if not total > 0:
        raise InputError("the target has no power in the compared bands")
    order = np.argsort(-target_power, kind="stable")
    cum = np.cumsum(target_power[order])
    k = int(np.searchsorted(cum, _MAIN_FRACTION * total * (1 - 1e-12), side="left")) + 1
    in_95 = np.zeros(centres.size, dtype=bool)
    in_95[order[:k]] = True
    full = spectrum.mean_square(0.0, fs / 2)
    coverage = float(target_power.sum() / full) if full > 0 else float("nan")
    return PsdComparison(
        centres=centres,
        lower=lower,
        upper=upper,
        target=target,
        generated=generated,
        level_db=level_db,
        in_95=in_95,
        coverage=coverage,
        f=f,
        psd=pxx,
        fs=fs,
        nperseg=nperseg,
        window=str(window),
    )
