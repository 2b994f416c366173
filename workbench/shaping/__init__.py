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

from workbench.shaping.filter import (
    DEFAULT_ORDER,
    POWER_FRACTION,
    FitError,
    Section,
    ShapingFilter,
)
from workbench.shaping.fit import fit_band, fit_shaping_filter
from workbench.shaping.sampling import (
    covariance_discretization,
    stationary_covariance,
    white_noise_response,
)

__all__ = [
    "DEFAULT_ORDER",
    "POWER_FRACTION",
    "Section",
    "FitError",
    "ShapingFilter",
    "fit_band",
    "fit_shaping_filter",
    "covariance_discretization",
    "stationary_covariance",
    "white_noise_response",
]
