"""The Kreisselmeier–Steinhauser (KS) soft maximum, the one smooth max of the workbench.

KS_ρ(z) = z_max + ln Σ exp(ρ (z_i − z_max)) / ρ is an upper bound of max z by at most
ln(n)/ρ, smooth in z, shifted by its maximum for numerical safety (Kreisselmeier &
Steinhauser, 1979). Its derivative by z are the soft-max weights exp(ρ (z_i − z_max)) /
Σ exp(ρ (z_j − z_max)). The Pareto NLP bounds the travel with it (docs/science.md §6) and
the margin rule bounds the least damping ratio with its mirror, the soft minimum
−KS_ρ(−ζ) (:mod:`workbench.stability`).
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

__all__ = ["ks_max"]


def ks_max(z: Any, rho: float) -> tuple[Any, Any]:
    """The KS soft maximum of ``z`` and its weights (the derivative of KS by ``z``).

    Parameters
    ----------
    z : numpy.ndarray or casadi.SX or casadi.MX
        The values: a 1-D array, or a CasADi row (one column per value).
    rho : float
        Sharpness ρ, in the inverse unit of ``z`` (larger is closer to the maximum).

    Returns
    -------
    value, weights
        The soft maximum (unit of ``z``; a float for an array, an expression for CasADi)
        and the weights, of the shape of ``z``, summing to 1.
    """
    if isinstance(z, ca.SX | ca.MX | ca.DM):
        zmax = ca.mmax(z)
        e = ca.exp(rho * (z - zmax))
        return zmax + ca.log(ca.sum2(e)) / rho, e / ca.sum2(e)
    z = np.asarray(z, dtype=float)
    zmax = float(z.max())
    e = np.exp(rho * (z - zmax))
    total = e.sum()
    return zmax + math.log(total) / rho, e / total
