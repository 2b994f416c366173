"""Starts of a record fit: the convex guess (by the element), the nominal values,
seeded random perturbations, and the screening that picks the start to continue
(docs/science.md §5)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from workbench.actuators.base import ControlElement
from workbench.identify.records.data import (
    MeasuredRecord,
)


def convex_start(
    element: ControlElement,
    p0: np.ndarray,
    setup_free: Sequence[str],
    records: Sequence[MeasuredRecord],
    masks: Sequence[np.ndarray],
    substeps: Sequence[int],
    bounds: tuple[np.ndarray, np.ndarray],
) -> np.ndarray | None:
    """Convex initial guess by bounded least squares (cvxpy).

    * ``mr_tanh``: for each β of a log grid (10–3000 s/m, or the fixed β) the law is
      linear in c_0, c_1, k, f0, alpha_0, alpha_1: bounded least squares with
      ``c(i) ≥ 0`` and ``α(i) ≥ 0`` at both current limits; the best β is kept.
    * ``bouc_wen_modified``: with the hysteresis trajectory z (and y) simulated at
      ``p0``, ``F = P(i) z + Q(i) v + k1 x − k1 x0 + c1 κ0 (x − y)`` is linear in
      ``P = c1 α/(c0+c1)``, ``Q = c0 c1/(c0+c1)`` per current and k1, k1 x0 (the tiny κ0
      term is kept at p0). P, Q map back to α, c0, c1 with the ratio c1/c0 of p0, and
      each law's coefficients are fitted to the per-current values (log-linear for an
      exponential law; a law that would vanish at a record's current keeps p0's
      coefficients). β, A, n stay at p0. Not exact, a start.

    Parameters
    ----------
    element
        The element.
    p0
        Full parameter vector (SI) to start from.
    setup_free
        Names of the free parameters (others keep their p0 values).
    records, masks, substeps
        Fit records, their evaluated samples and their RK4 sub-steps.
    bounds
        Full-vector lower and upper bounds (SI).

    Returns
    -------
    numpy.ndarray or None
        Full parameter vector, or None when the guess cannot be formed.
    """
    lo, hi = bounds
    p = np.array(p0, dtype=float)
    free = set(setup_free)
    weights = []
    for rec, mask in zip(records, masks, strict=True):
        f = rec.force[mask]
        weights.append(1.0 / np.linalg.norm(f - f.mean()))
    return element.convex_start(p, free, records, masks, substeps, weights, lo, hi)
