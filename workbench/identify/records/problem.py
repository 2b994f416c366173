"""The least-squares problem of a record fit: parameter bookkeeping (free, fixed,
scaled), residuals and their Gauss–Newton Jacobian, constraints, the Ipopt solver and
the Gauss–Newton covariance (docs/science.md §5)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement
from workbench.errors import InputError
from workbench.identify.records.data import (
    MeasuredRecord,
    record_currents,
)
from workbench.identify.records.simulation import (
    _Features,
    _form_for,
    _kappa_bound,
)
from workbench.identify.records.study import (
    DEFAULT_FIXED,
    FitOptions,
)

#: Least time between two progress lines of a running Ipopt fit, s.
PROGRESS_INTERVAL_S = 10.0


@dataclass
class FitSetup:
    """Parameter bookkeeping of a fit: free/fixed split, scaling, bounds."""

    element: ControlElement
    names: tuple[str, ...]
    free: list[int]
    fixed_values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    scale: np.ndarray

    def full(self, theta: Any) -> list[Any]:
        """Full parameter vector (SI) from the scaled free parameters θ, as a list whose
        fixed entries are plain floats (so the model can drop what they switch off).

        Parameters
        ----------
        theta
            Scaled free parameters θ = p/scale (dimensionless).
        """
        entries: list[Any] = []
        k = 0
        for idx in range(len(self.names)):
            if idx in self.free:
                entries.append(theta[k] * self.scale[k])
                k += 1
            else:
                entries.append(float(self.fixed_values[idx]))
        return entries

    @property
    def fixed(self) -> dict[str, float]:
        """Fixed parameters by name (SI)."""
        return {
            n: float(self.fixed_values[k]) for k, n in enumerate(self.names) if k not in self.free
        }

    def theta_of(self, p: np.ndarray) -> np.ndarray:
        """Scaled free parameters θ of a full parameter vector (SI).

        Parameters
        ----------
        p
            Parameter vector (SI), in the order of :attr:`parameters`.
        """
        return np.array([p[i] for i in self.free]) / self.scale

    def p_of(self, theta: np.ndarray) -> np.ndarray:
        """Full parameter vector (SI) of scaled free parameters θ.

        Parameters
        ----------
        theta
            Scaled free parameters θ = p/scale (dimensionless).
        """
        p = self.fixed_values.copy()
        for k, i in enumerate(self.free):
            p[i] = theta[k] * self.scale[k]
        return p


def setup_fit(
    element: ControlElement, model: str, options: FitOptions, src: str, driven: bool = False
) -> FitSetup:
    """The parameter bookkeeping of a fit: which parameters are free, their start values
    (the study's ``fixed`` and ``start``, rescaled by :meth:`ControlElement.rescale_start`,
    clipped to the bounds), bounds and scales. With ``driven`` (the fit records carry a
    varying input, which identifies the driver's lag) ``tau_coil`` is released from the
    default fixed set.

    Parameters
    ----------
    element
        The element to fit.
    model
        Model name (a key of :data:`MODELS`).
    options
        Fit options (bounds, fixed, start, free).
    src
        File name for error messages.
    driven
        Whether the fit records carry a varying input (releases ``tau_coil``).
    """
    names = element.parameter_names
    params = {q.name: q for q in element.parameters}
    defaults = {n: v for n, v in DEFAULT_FIXED.get(model, {}).items() if n in names}
    defaults.update(element.default_fixed())
    if driven:
        defaults.pop("tau_coil", None)
    fixed_names = (set(defaults) - set(options.free)) | set(options.fixed)
    values = element.parameter_vector()
    for name, val in defaults.items():
        if name in fixed_names and val is not None:
            values[names.index(name)] = val
    for name, val in options.fixed.items():
        values[names.index(name)] = val
    given = set(options.fixed) | set(options.start)
    for name, val in options.start.items():
        values[names.index(name)] = val
    element.rescale_start(values, given)
    lo = np.array([params[n].lower for n in names])
    hi = np.array([params[n].upper for n in names])
    for name, (a, b) in options.bounds.items():
        lo[names.index(name)], hi[names.index(name)] = a, b
    free = [k for k, n in enumerate(names) if n not in fixed_names]
    if not free:
        raise InputError("every parameter is fixed: nothing to fit (keys 'fixed', 'free')", src)
    flat = element.unidentifiable({names[k] for k in free})
    if flat:
        raise InputError(flat, src)
    for k in free:
        values[k] = float(np.clip(values[k], lo[k], hi[k]))
    scale = np.array([max(abs(values[k]), 0.01 * (hi[k] - lo[k]), 1e-12) for k in free])
    return FitSetup(element, names, free, values, lo[free], hi[free], scale)


class _GaussNewtonCache(ca.Callback):
    """r and J of the residual at the last θ, so grad_f and hess_lag share one J."""

    def __init__(self, rj: ca.Function, n: int) -> None:
        ca.Callback.__init__(self)
        self.rj = rj
        self.n = n
        self.key: np.ndarray | None = None
        self.value: list[np.ndarray] = []
        self.evaluations = 0
        #: Called with a progress line at most every PROGRESS_INTERVAL_S while Ipopt runs.
        self.progress: Callable[[str], None] | None = None
        self._said = time.perf_counter()
        self.construct("gauss_newton_cache", {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 3

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return [
            ca.Sparsity.dense(1, 1),
            ca.Sparsity.dense(self.n, 1),
            ca.Sparsity.dense(self.n, self.n),
        ][i]

    def residuals(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, jac = self.rj(theta)
        return np.array(r).ravel(), np.array(jac)

    def eval(self, arg: Sequence[Any]) -> list[Any]:
        theta = np.array(arg[0]).ravel()
        if self.key is None or not np.array_equal(theta, self.key):
            r, jac = self.residuals(theta)
            step = math.nan if self.key is None else float(np.linalg.norm(theta - self.key))
            self.value = [0.5 * float(r @ r), jac.T @ r, jac.T @ jac]
            self.key = theta.copy()
            self.evaluations += 1
            self._report(step)
        return [ca.DM(v) for v in self.value]

    def _report(self, step: float) -> None:
        """A progress line (objective, scaled step) when PROGRESS_INTERVAL_S has passed."""
        now = time.perf_counter()
        if self.progress is None or now - self._said < PROGRESS_INTERVAL_S:
            return
        self._said = now
        self.progress(
            f"  Ipopt: evaluation {self.evaluations}, objective {self.value[0]:.6g}, "
            f"scaled step {step:.3g}"
        )


class _Objective(ca.Callback):
    """½ ‖r(θ)‖², evaluated numerically by the plain residual function: the NLP's f as one
    opaque node, so that Ipopt's setup does not propagate sparsity through the whole
    simulation (its gradient and Hessian come from :class:`_GaussNewtonCache`)."""

    def __init__(self, residual: ca.Function, gradient: ca.Function, n: int) -> None:
        ca.Callback.__init__(self)
        self.residual = residual
        self.gradient = gradient
        self.n = n
        self.construct("objective", {})

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: Any, onames: Any, opts: Any) -> ca.Function:
        theta = ca.MX.sym("theta", self.n)
        out = ca.MX.sym("f", 1, 1)
        return ca.Function(name, [theta, out], [self.gradient(theta).T], inames, onames)

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(1, 1)

    def eval(self, arg: Sequence[Any]) -> list[Any]:
        r = np.array(self.residual(arg[0])).ravel()
        return [ca.DM(0.5 * float(r @ r))]


class FitProblem:
    """The least-squares NLP of a study: residuals, constraints, Ipopt solver.

    Parameters
    ----------
    setup
        Parameter bookkeeping (:func:`setup_fit`).
    records
        The fit records.
    masks
        Their evaluated samples (:func:`~workbench.identify.records.data.record_mask`).
    substeps
        RK4 sub-steps per sample of each record.
    options
        Fit options (``kappa_margin`` for the stiffness bounds).
    threads
        Threads (parallel chains of records).
    currents
        Further currents (A) at which the stiffness bound holds (those of the validation
        records, whose simulation must stay resolved too).
    """

    def __init__(
        self,
        setup: FitSetup,
        records: Sequence[MeasuredRecord],
        masks: list[np.ndarray],
        substeps: Sequence[int],
        options: FitOptions,
        threads: int,
        currents: Sequence[float] = (),
    ) -> None:
        currents = [i for r in records for i in record_currents(r)] + list(currents)
        nth = len(setup.free)
        self.setup = setup
        theta = ca.MX.sym("theta", nth)
        p = setup.full(theta)
        r_all, jac_parts = self._residuals(setup, records, masks, substeps, threads, theta, p)
        self.residual = ca.Function("residual", [theta], [r_all])
        self.residual_jacobian = ca.Function(
            "residual_jacobian",
            [theta],
            [ca.vertcat(*[a for a, _ in jac_parts]), ca.vertcat(*[b for _, b in jac_parts])],
        )
        self.m = int(r_all.numel())
        self.g, self.lbg, self.ubg = _constraints(setup, p, currents, options)
        self.theta = theta
        self.constraint = ca.Function("constraint", [theta], [self.g])
        self.cache = _GaussNewtonCache(self.residual_jacobian, nth)
        f_val, grad, hess = self.cache(theta)
        pp = ca.MX.sym("p", 0)
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", self.g.numel())
        hess_g = ca.hessian(ca.dot(lam_g, self.g), theta)[0] if self.g.numel() else 0
        self.grad_f = ca.Function(
            "grad_f", [theta, pp], [f_val, grad], ["x", "p"], ["f", "grad_f_x"]
        )
        self.hess_lag = ca.Function(
            "hess_lag",
            [theta, pp, lam_f, lam_g],
            [ca.triu(lam_f * hess + hess_g)],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )
        grad_only = ca.Function("gradient", [theta], [grad])
        self._objective = _Objective(self.residual, grad_only, nth)
        self.f = self._objective(theta)

    @staticmethod
    def _residuals(
        setup: FitSetup,
        records: Sequence[MeasuredRecord],
        masks: list[np.ndarray],
        substeps: Sequence[int],
        threads: int,
        theta: ca.MX,
        p: list[Any],
    ) -> tuple[ca.MX, list[tuple[ca.MX, ca.MX]]]:
        """The residuals of every record (normalised by its force range) and, from the
        graph with sensitivities, each record's residual with its Jacobian in θ."""
        element = setup.element
        form = _form_for(element, records, setup.fixed)
        theta_ref = setup.theta_of(setup.fixed_values)
        rho = [form.rho_dyn(p, r.current) for r in records]
        residual_parts, jac_parts = [], []
        feats = _Features(form, records, rho, theta, theta_ref, substeps, threads, True)
        for j, rec in enumerate(records):
            idx = np.nonzero(masks[j])[0]
            norm = np.linalg.norm(rec.force[idx] - rec.force[idx].mean())
            phi_s = ca.MX.sym("phi", rec.t.size)
            out = form.output(phi_s, ca.DM(rec.x), ca.DM(rec.v), form.rho_out(p, rec.current))
            r_sym = (out[idx.tolist()] - ca.DM(rec.force[idx])) / norm
            residual_parts.append(ca.Function("r", [phi_s, theta], [r_sym])(feats.phi[j], theta))
            fn = ca.Function(
                "rj",
                [phi_s, theta],
                [r_sym, ca.jacobian(r_sym, phi_s), ca.jacobian(r_sym, theta)],
            )
            r_j, dr_dphi, dr_dth = fn(feats.phi_j[j], theta)
            jac = dr_dth
            if feats.jac[j] is not None:
                jac = jac + ca.mtimes(dr_dphi, ca.mtimes(feats.jac[j], feats.drho[j]))
            jac_parts.append((r_j, jac))
        return ca.vertcat(*residual_parts), jac_parts

    def solver(self, max_iter: int, tol: float) -> ca.Function:
        """An Ipopt solver of the NLP with the Gauss–Newton Hessian.

        Parameters
        ----------
        max_iter
            Ipopt iteration limit.
        tol
            Ipopt tolerance (scaled problem).
        """
        opts = {
            "grad_f": self.grad_f,
            "hess_lag": self.hess_lag,
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": int(max_iter),
            "ipopt.tol": float(tol),
            "ipopt.mu_strategy": "adaptive",
            # the Gauss-Newton steps stall on round-off of the simulated gradient once
            # the objective has settled: stop when it no longer moves
            "ipopt.acceptable_tol": 1000 * float(tol),
            "ipopt.acceptable_iter": 4,
            "ipopt.acceptable_obj_change_tol": 1e-8,
        }
        nlp = {"x": self.theta, "f": self.f, "g": self.g}
        return ca.nlpsol("fit", "ipopt", nlp, opts)

    def objective(self, theta: np.ndarray) -> float:
        """The objective ½ Σ NRMSE² at θ.

        Parameters
        ----------
        theta
            Scaled free parameters θ = p/scale (dimensionless).
        """
        r = np.array(self.residual(theta)).ravel()
        return 0.5 * float(r @ r)


def _constraints(
    setup: FitSetup, p: list[Any], currents: Sequence[float], options: FitOptions
) -> tuple[ca.MX, np.ndarray, np.ndarray]:
    """Non-negative laws across the input range (11 currents, scaled by their nominal
    size) and the bounded hysteresis rate at every current: g, lower and upper bounds."""
    element = setup.element
    lo_in, hi_in = element.input_bounds()
    grid = np.linspace(lo_in[0], hi_in[0], 11)
    p_nom = setup.fixed_values
    g, lbg, ubg = [], [], []
    if element.admissible(ca.DM(p_nom), grid[0]) is not None:
        for i in grid:
            ref = np.abs(np.array(ca.DM(element.admissible_scale(ca.DM(p_nom), i))).ravel())
            ref = np.maximum(ref, 1e-6)
            val = element.admissible(p, i)
            g.append(val / ca.DM(ref))
            lbg += [0.0] * val.numel()
            ubg += [np.inf] * val.numel()
    for i in sorted(set(currents)):
        bound = _kappa_bound(element, i, options, setup.fixed_values)
        if bound is not None:
            gk, upper = element.stiffness_constraints(p, i, bound)
            g.append(gk)
            lbg += [-np.inf] * len(upper)
            ubg += upper
    return (ca.vertcat(*g) if g else ca.MX(0, 1)), np.array(lbg), np.array(ubg)


def gauss_newton_covariance(
    residuals: np.ndarray, jacobian: np.ndarray, block_sizes: Sequence[int]
) -> np.ndarray:
    """Covariance of least-squares estimates from the Gauss–Newton approximation.

    ``Cov = H⁻¹ (Σ_j s_j² J_jᵀ J_j) H⁻¹`` with ``H = JᵀJ`` and ``s_j²`` the residual
    variance of block (record) j, ``‖r_j‖²/(n_j (m − p)/m)``. With one variance for all
    records it is the textbook ``s² (JᵀJ)⁻¹``, ``s² = ‖r‖²/(m − p)``; per record it stays
    right when records differ in noise relative to their force range (a load cell's
    noise in N is the same at 0 A and at 1 A, the normalisation is not).

    Parameters
    ----------
    residuals
        Residual vector r at the optimum (length m), blocks in order.
    jacobian
        ∂r/∂θ (m × p).
    block_sizes
        Length of each block (sums to m).

    Returns
    -------
    numpy.ndarray
        p × p covariance of θ (pseudo-inverse where H is singular).
    """
    m, npar = jacobian.shape
    if sum(block_sizes) != m:
        raise ValueError("block sizes do not add up to the number of residuals")
    h_inv = np.linalg.pinv(jacobian.T @ jacobian)
    share = max(m - npar, 1) / m
    middle = np.zeros((npar, npar))
    start = 0
    for n in block_sizes:
        rj, jj = residuals[start : start + n], jacobian[start : start + n]
        middle += float(rj @ rj) / max(n * share, 1.0) * (jj.T @ jj)
        start += n
    return h_inv @ middle @ h_inv
