"""Target spectra: one-sided acceleration PSDs from tables, shapes, sums and files.

A :class:`Spectrum` S(f) in (m/s²)²/Hz comes from a table (:meth:`Spectrum.from_table`,
:func:`load_spectrum_csv`; log-log interpolation, zero outside the table), a shape
(:meth:`Spectrum.gaussian`, :meth:`Spectrum.band`), a weighted :meth:`Spectrum.sum` of
spectra, or a study-file table (:meth:`Spectrum.from_spec`); docs/science.md §2.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import InputError
from workbench.excitation._checks import _integer, _number
from workbench.excitation._csvfile import _numeric_column, _read_csv
from workbench.excitation._psd_tables import (
    _band_integral,
    _band_shape,
    _loglog_interp,
    _table_integral,
)

__all__ = ["Spectrum", "load_spectrum_csv"]

# Column names of a spectrum table (load_spectrum_csv, Spectrum.from_spec).
_F_COLUMN = "f_hz"
_PSD_COLUMN = "psd_m2s4_per_hz"


# Keys every study-file spectrum table may have (Spectrum.from_spec).
_COMMON_KEYS = frozenset({"rms", "name"})


def _check_keys(keys: set[str], allowed: set[str], required: set[str], src: str | None) -> None:
    """InputError for the first unknown key of ``keys``, then for the first missing one."""
    for key in sorted(keys - allowed, key=str):
        raise InputError(
            f"unknown key {key!r}; expected one of {sorted(allowed)}",
            src,
        )
    for key in sorted(required - keys):
        raise InputError(f"missing key {key!r}", src)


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
        if "shape" in keys:
            return cls._from_shape_spec(spec, name, source, base)
        if "file" in keys:
            _check_keys(keys, {"file"} | _COMMON_KEYS, {"file"}, src)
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
            _check_keys(
                keys, {_F_COLUMN, _PSD_COLUMN} | _COMMON_KEYS, {_F_COLUMN, _PSD_COLUMN}, src
            )
            out = cls.from_table(spec[_F_COLUMN], spec[_PSD_COLUMN], name=name, source=source)
            return out._with_rms(spec, src)
        raise InputError(
            f"spectrum {dict(spec)!r}: expected a key 'shape', 'file' or '{_F_COLUMN}'", src
        )

    @classmethod
    def _from_shape_spec(
        cls, spec: Mapping[str, Any], name: str, source: str, base: Path
    ) -> Spectrum:
        """:meth:`from_spec` for a table with a ``shape`` key."""
        src = source or None
        keys = set(spec)
        shape = spec["shape"]
        if shape == "gaussian":
            _check_keys(keys, {"shape", "f0", "sigma"} | _COMMON_KEYS, {"f0", "sigma"}, src)
            try:
                out = cls.gaussian(spec["f0"], spec["sigma"], spec.get("rms", 1.0), name=name)
            except InputError as err:
                raise InputError(str(err), src) from None
            return out
        if shape == "band":
            optional = {"order_low", "order_high", "f_peak", "peak_gain", "peak_q"}
            allowed = {"shape", "f_low", "f_high"} | optional | _COMMON_KEYS
            _check_keys(keys, allowed, {"f_low", "f_high"}, src)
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
            _check_keys(keys, {"shape", "terms"} | _COMMON_KEYS, {"terms"}, src)
            terms = cls._sum_terms(spec["terms"], source, base)
            try:
                out = cls.sum(terms, name=name)
            except InputError as err:
                raise InputError(str(err), src) from None
            return out._with_rms(spec, src)
        raise InputError(
            f"shape = {shape!r}: unknown shape; expected 'gaussian', 'band' or 'sum'", src
        )

    @classmethod
    def _sum_terms(cls, raw_terms: Any, source: str, base: Path) -> list[tuple[float, Spectrum]]:
        """The ``(weight, spectrum)`` terms of a ``shape="sum"`` table."""
        if not isinstance(raw_terms, Sequence) or isinstance(raw_terms, str):
            raise InputError(f"terms = {raw_terms!r}: expected a list of tables", source or None)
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
        return terms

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
        """The same shape with total rms (over f >= 0) equal to ``rms``.

        Parameters
        ----------
        rms : float
            Total rms acceleration of the result, m/s² (> 0).

        Returns
        -------
        Spectrum
            This spectrum with its level scaled.
        """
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
            return _band_shape(f, p)
        if self.kind == "sum":
            total = np.zeros(np.shape(f))
            for w, s in self.terms:
                total = total + w * s.psd(f)
            return total
        return _loglog_interp(f, self.f_table, self.psd_table)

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
            return _band_integral(p, lo, hi)
        assert self.f_table is not None and self.psd_table is not None
        return _table_integral(self.f_table, self.psd_table, lo, hi)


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
