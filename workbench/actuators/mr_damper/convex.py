"""Convex starts of the MR damper fits (bounded least squares in cvxpy) and the start
rescaling of the Bouc–Wen shape (docs/science.md §5); the element classes call these
from :meth:`~workbench.actuators.base.ControlElement.convex_start` and
:meth:`~workbench.actuators.base.ControlElement.rescale_start`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from workbench.actuators.mr_damper.laws import CURRENT_LAWS, rk4_step


def bounded_lsq(
    a: np.ndarray,
    b: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    ineq: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray | None:
    """min ‖a x − b‖² within bounds (and ``G x ≥ h``), with cvxpy on the QR-compressed
    problem (‖a x − b‖² = ‖R x − Qᵀb‖² + const).

    Parameters
    ----------
    a
        Design matrix (m × n).
    b
        Right-hand side (m).
    lower, upper
        Bounds of x (n each; ±inf where unbounded).
    ineq
        ``(G, h)`` of the inequalities ``G x ≥ h``, or None.

    Returns
    -------
    numpy.ndarray or None
        The solution, or None when cvxpy finds none.
    """
    import cvxpy as cp  # heavy third-party library, imported only when a start is formed

    q, r = np.linalg.qr(a)
    rhs = q.T @ b
    colscale = np.maximum(np.abs(r).max(axis=0), 1e-12)
    x = cp.Variable(a.shape[1])
    xs = cp.multiply(x, 1.0 / colscale)
    cons = []
    fin_lo, fin_hi = np.isfinite(lower), np.isfinite(upper)
    if fin_lo.any():
        cons.append(xs[fin_lo] >= lower[fin_lo])
    if fin_hi.any():
        cons.append(xs[fin_hi] <= upper[fin_hi])
    if ineq is not None:
        cons.append(ineq[0] @ xs >= ineq[1])
    prob = cp.Problem(cp.Minimize(cp.sum_squares((r / colscale) @ x - rhs)), cons)
    try:
        prob.solve()
    except cp.error.SolverError:
        return None
    if x.value is None:
        return None
    return np.asarray(x.value) / colscale


def convex_start_tanh(
    element: Any,
    p: np.ndarray,
    free: set[str],
    records: Sequence[Any],
    masks: Sequence[np.ndarray],
    weights: list[float],
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray | None:
    """Convex start of the tanh damper: for each β of a log grid (10–3000 s/m, or the
    fixed β) the law is linear in c_0, c_1, k, f0, alpha_0, alpha_1: bounded least
    squares with ``c(i) ≥ 0``, ``α(i) ≥ 0`` at both current limits; the best β is kept.

    Parameters
    ----------
    element
        The :class:`~workbench.actuators.mr_damper.AlgebraicDamper`.
    p
        Full parameter vector (SI) to start from.
    free
        Names of the free parameters.
    records, masks
        Fit records (``x``, ``v``, ``force``, ``current``) and their evaluated samples.
    weights
        Weight of each record's residual (1/‖F − mean F‖₂, 1/N).
    lo, hi
        Full-vector lower and upper bounds (SI).

    Returns
    -------
    numpy.ndarray or None
        Full parameter vector, or None when the guess cannot be formed.
    """
    names = list(element.parameter_names)
    lin = ["c_0", "c_1", "k", "f0", "alpha_0", "alpha_1"]
    ix = {n: names.index(n) for n in names}
    betas = np.logspace(1, np.log10(3000.0), 12) if "beta" in free else [p[ix["beta"]]]
    best, best_cost = None, np.inf
    i_max = element.current_max
    for beta in betas:
        rows, rhs = _tanh_design(beta, p, ix, free, records, masks, weights, lin)
        use = [n for n in lin if n in free]
        if not use:
            return None
        a, b = np.vstack(rows), np.concatenate(rhs)
        g_rows, h_vals = _tanh_law_rows(use, p, ix, i_max)
        sol = bounded_lsq(
            a,
            b,
            lo[[ix[n] for n in use]],
            hi[[ix[n] for n in use]],
            (np.array(g_rows), np.array(h_vals)),
        )
        if sol is None:
            continue
        cost = float(np.sum((a @ sol - b) ** 2))
        if cost < best_cost:
            best_cost = cost
            best = p.copy()
            best[ix["beta"]] = beta
            for n, val in zip(use, sol, strict=True):
                best[ix[n]] = val
    return best


def _tanh_design(
    beta: float,
    p: np.ndarray,
    ix: dict[str, int],
    free: set[str],
    records: Sequence[Any],
    masks: Sequence[np.ndarray],
    weights: list[float],
    lin: list[str],
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Weighted rows and right-hand sides of the tanh law, linear at a given β."""
    rows, rhs = [], []
    for rec, mask, w in zip(records, masks, weights, strict=True):
        x, v, i = rec.x[mask], rec.v[mask], rec.current
        phi = np.tanh(beta * v + p[ix["delta"]] * x)
        cols = {
            "c_0": v,
            "c_1": i * v,
            "k": x,
            "f0": np.ones_like(x),
            "alpha_0": phi,
            "alpha_1": i * phi,
        }
        b = rec.force[mask].copy()
        for n in lin:
            if n not in free:
                b -= p[ix[n]] * cols[n]
        rows.append(w * np.column_stack([cols[n] for n in lin if n in free]))
        rhs.append(w * b)
    return rows, rhs


def _tanh_law_rows(
    use: list[str], p: np.ndarray, ix: dict[str, int], i_max: float
) -> tuple[list[np.ndarray], list[float]]:
    """Rows of ``c(i) ≥ 0`` and ``α(i) ≥ 0`` at 0 and ``i_max`` in the free parameters."""
    g_rows, h_vals = [], []
    for law0, law1 in (("c_0", "c_1"), ("alpha_0", "alpha_1")):
        for cur in (0.0, i_max):
            row = np.zeros(len(use))
            h = 0.0
            for n, factor in ((law0, 1.0), (law1, cur)):
                if n in use:
                    row[use.index(n)] = factor
                else:
                    h -= factor * p[ix[n]]
            g_rows.append(row)
            h_vals.append(h)
    return g_rows, h_vals


def _simulate_states(element: Any, p: np.ndarray, rec: Any, substeps: int) -> np.ndarray:
    form = element.constant_input_form()
    rho = np.array(ca.DM(form.rho_dyn(ca.DM(p), rec.current))).ravel()

    def rhs(s: Any, w: Any, r: Any) -> Any:
        return form.rates(s, w[0], w[1], r)

    step = rk4_step(rhs, 2, 2, rho.size, substeps)
    sim = step.mapaccum(rec.t.size - 1)
    s0 = np.array(ca.DM(form.initial_state(rec.x[0], rec.v[0], ca.DM(rho)))).ravel()
    w = np.vstack([rec.x, rec.v])
    traj = sim(s0, w[:, :-1], w[:, 1:], ca.DM(np.diff(rec.t)).T, rho)
    return np.hstack([s0[:, None], np.array(traj)])


def convex_start_bouc_wen(
    element: Any,
    p: np.ndarray,
    free: set[str],
    records: Sequence[Any],
    masks: Sequence[np.ndarray],
    substeps: Sequence[int],
    weights: list[float],
    lo: np.ndarray,
    hi: np.ndarray,
    names: list[str],
) -> np.ndarray | None:
    """Convex start of the modified Bouc–Wen damper.

    With the hysteresis trajectory z (and y) simulated at ``p``,
    ``F = P(i) z + Q(i) v + k1 x − k1 x0 + c1 κ0 (x − y)`` is linear in
    ``P = c1 α/(c0+c1)``, ``Q = c0 c1/(c0+c1)`` per current and k1, k1 x0 (the tiny κ0
    term is kept at p). P, Q map back to α, c0, c1 with the ratio c1/c0 of p, and each
    law's coefficients are fitted to the per-current values (log-linear for an
    exponential law; a law that would vanish at a record's current keeps p's
    coefficients). β, A, n stay at p. Not exact, a start. With a force offset
    (``element.force_offset``) the constant column carries ``f_offset − k1 x0`` (x0
    fixed), one more linear unknown; a fixed offset is taken off the force first.

    Parameters
    ----------
    element
        The :class:`~workbench.actuators.mr_damper.BoucWenDamper`.
    p
        Full parameter vector (SI) to start from.
    free
        Names of the free parameters.
    records, masks, substeps
        Fit records (``t``, ``x``, ``v``, ``force``, ``current``), their evaluated
        samples and their RK4 sub-steps per sample.
    weights
        Weight of each record's residual (1/‖F − mean F‖₂, 1/N).
    lo, hi
        Full-vector lower and upper bounds (SI).
    names
        The element's parameter names.

    Returns
    -------
    numpy.ndarray or None
        Full parameter vector, or None when the guess cannot be formed.
    """
    ix = {n: k for k, n in enumerate(names)}
    law_names = {q: [n for n in names if n.startswith(f"{q}_")] for q in ("alpha", "c0", "c1")}
    offset = element.force_offset and "f_offset" in free
    if not any(n in free for q in law_names.values() for n in q) and "k1" not in free:
        if not offset:
            return None
    currents = sorted({r.current for r in records})
    nc = len(currents)
    a, b = _bouc_wen_design(element, p, free, records, masks, substeps, weights, ix, currents)
    keep = np.ones(2 * nc + 2, dtype=bool)
    if "k1" not in free:
        keep[2 * nc] = False
        keep[2 * nc + 1] = offset  # the constant column: f_offset alone
    lower = np.concatenate([np.zeros(2 * nc), [lo[ix["k1"]], -np.inf]])[keep]
    upper = np.concatenate([np.full(2 * nc, np.inf), [hi[ix["k1"]], np.inf]])[keep]
    sol = bounded_lsq(a[:, keep], b, lower, upper)
    if sol is None:
        return None
    full = np.zeros(2 * nc + 2)
    full[keep] = sol
    out = p.copy()
    if offset:  # constant = f_offset − k1 x0 with x0 fixed (k1 as fitted, or 0 if not free)
        f_off = full[2 * nc + 1] + full[2 * nc] * p[ix["x0"]]
        out[ix["f_offset"]] = float(np.clip(f_off, lo[ix["f_offset"]], hi[ix["f_offset"]]))
    if "k1" in free and full[2 * nc] > 0:
        out[ix["k1"]] = full[2 * nc]
        if "x0" in free:
            out[ix["x0"]] = float(
                np.clip(-full[2 * nc + 1] / full[2 * nc], lo[ix["x0"]], hi[ix["x0"]])
            )
    return _bouc_wen_laws(element, p, out, full, free, currents, law_names, lo, hi, ix)


def _bouc_wen_design(
    element: Any,
    p: np.ndarray,
    free: set[str],
    records: Sequence[Any],
    masks: Sequence[np.ndarray],
    substeps: Sequence[int],
    weights: list[float],
    ix: dict[str, int],
    currents: list[float],
) -> tuple[np.ndarray, np.ndarray]:
    """The weighted least-squares rows in (P(i), Q(i) per current, k1, k1 x0), the last
    ``f_offset − k1 x0`` with a free force offset."""
    nc = len(currents)
    k1, x0 = p[ix["k1"]], p[ix["x0"]]
    rows, rhs = [], []
    for rec, mask, w, m in zip(records, masks, weights, substeps, strict=True):
        states = _simulate_states(element, p, rec, m)
        y, z = states[0][mask], states[1][mask]
        x, v = rec.x[mask], rec.v[mask]
        ju = currents.index(rec.current)
        c0 = float(ca.DM(element.law("c0", ca.DM(p), rec.current)))
        c1 = float(ca.DM(element.law("c1", ca.DM(p), rec.current)))
        kappa_term = c1 * p[ix["k0"]] / (c0 + c1) * (x - y)
        cols = np.zeros((x.size, 2 * nc + 2))
        cols[:, ju] = z
        cols[:, nc + ju] = v
        b = rec.force[mask] - kappa_term
        if element.force_offset and "f_offset" not in free:
            b = b - p[ix["f_offset"]]  # a fixed offset is known force
        if "k1" in free:
            cols[:, 2 * nc] = x
            cols[:, 2 * nc + 1] = 1.0
        else:
            b = b - k1 * (x - x0)
            if element.force_offset and "f_offset" in free:
                cols[:, 2 * nc + 1] = 1.0
        rows.append(w * cols)
        rhs.append(w * b)
    return np.vstack(rows), np.concatenate(rhs)


def _bouc_wen_laws(
    element: Any,
    p: np.ndarray,
    out: np.ndarray,
    full: np.ndarray,
    free: set[str],
    currents: list[float],
    law_names: dict[str, list[str]],
    lo: np.ndarray,
    hi: np.ndarray,
    ix: dict[str, int],
) -> np.ndarray:
    """Map the per-current P, Q back to α, c0, c1 and fit each law's coefficients."""
    nc = len(currents)
    per: dict[str, list[float]] = {"alpha": [], "c0": [], "c1": []}
    for ju, cur in enumerate(currents):
        c0 = float(ca.DM(element.law("c0", ca.DM(p), cur)))
        c1 = float(ca.DM(element.law("c1", ca.DM(p), cur)))
        ratio = c1 / c0
        big_p, big_q = full[ju], full[nc + ju]
        if big_p <= 0 or big_q <= 0:
            return out
        per["c0"].append(big_q * (1 + ratio) / ratio)
        per["c1"].append(big_q * (1 + ratio))
        per["alpha"].append(big_p * (1 + ratio) / ratio)
    cur_arr = np.array(currents)
    for q, coeff_names in law_names.items():
        if not all(n in free for n in coeff_names):
            continue
        form = element.forms[q]
        ncoef = len(coeff_names)
        if nc < ncoef:
            continue
        vals = np.array(per[q])
        if form == "exponential":
            c = np.polynomial.polynomial.polyfit(cur_arr, np.log(vals), 1)
            coeffs = [float(np.exp(c[0])), float(c[1])]
        else:
            coeffs = list(np.polynomial.polynomial.polyfit(cur_arr, vals, ncoef - 1))
        trial = out.copy()
        for n, c in zip(coeff_names, coeffs, strict=True):
            trial[ix[n]] = float(np.clip(c, lo[ix[n]], hi[ix[n]]))
        # a law (clipped to its bounds) that vanishes at a record's current would leave
        # c0 + c1 = 0 there and the simulation undefined: keep p's law then
        at = [float(ca.DM(element.law(q, ca.DM(trial), i))) for i in currents]
        if min(at) > 0:
            out = trial
    return out


def rescale_shape(element: Any, values: np.ndarray, given: set[str]) -> None:
    """Start β, γ for an exponent n other than the nominal one: keep β |z_s|ⁿ (and so
    the loop shape near saturation) at the nominal plateau z_s of 0 A.

    Parameters
    ----------
    element
        The :class:`~workbench.actuators.mr_damper.BoucWenDamper`.
    values
        Full start vector (SI), changed in place.
    given
        Names whose start the study gives (left as given).
    """
    names = list(element.parameter_names)
    nominal = element.parameter_vector()
    n0, n = nominal[names.index("n")], values[names.index("n")]
    if n == n0:
        return
    bg = float(ca.DM(element.law("beta", nominal, 0.0) + element.law("gamma", nominal, 0.0)))
    z_s = (nominal[names.index("A")] / bg) ** (1.0 / n0)
    for law in ("beta", "gamma") if element.separate_gamma else ("beta",):
        form = element.forms[law]
        coeffs = [f"{law}_{k}" for k in range(CURRENT_LAWS[form])]
        scaled = coeffs[:1] if form == "exponential" else coeffs
        for name in scaled:
            if name not in given:
                values[names.index(name)] *= z_s ** (n0 - n)
