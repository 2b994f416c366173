"""Tables and shapes of a spectrum: log-log interpolation and exact band integrals.

The numerical kernels behind :class:`workbench.excitation.Spectrum`: the band shape
(:meth:`Spectrum.band`) and its integral by quadrature in log frequency, and the
table interpolant (power law between positive points, linear otherwise, zero outside)
with its exact integral.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import scipy.integrate


def _band_shape(f: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
    """The unscaled band shape B_low·B_high·P of :meth:`Spectrum.band` at ``f``, Hz."""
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


def _band_integral(p: Mapping[str, float], lo: float, hi: float) -> float:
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
        return float(_band_shape(np.array(f), p)) * f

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
