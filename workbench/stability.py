"""Stability margin of the closed loop (SCIENCE.md §6).

The margin is read off the real closed loop: its sampled step map (body, control
element with its dynamics and exact inverse and rules, velocity sensor, the digital
controller's zero-order hold, RK4), linearised at rest by CasADi AD
(:class:`LoopAbscissa`). The loop keeps the stated margin σ_min when every
eigenvalue's equivalent real part f_s ln|λ| is ≤ −σ_min. The eigenvalue of largest
modulus is not a smooth function of the gains, so it enters the NLP as a CasADi
callback with its exact derivative where it is simple: for λ with right and left
eigenvectors v, w, dλ/dk = wᴴ (∂J/∂k) v / (wᴴ v).

:func:`primary_loop_matrix` is the continuous linear primary loop with a first-order
force lag (plant + K y through the element's bandwidth), for analysis beside it; it
misses the sample delay and an element's own stiffness, which is why the margin is not
taken from it.

Between the margin and a limit cycle: the linearisation at rest says nothing about
large signals. Gains with a long skyhook arm can keep the margin and still chatter in
saturation after a large step; the step response of the report shows it.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from workbench.callbacks import JacobianCallback
from workbench.errors import InputError
from workbench.plant import Plant

__all__ = [
    "primary_loop_matrix",
    "spectral_abscissa",
    "LoopAbscissa",
    "loop_abscissa",
]


def primary_loop_matrix(
    plant: Plant, k1: float, k2: float, bandwidth_hz: float, sensor_hz: float | None = None
) -> np.ndarray:
    """Closed-loop matrix of the linear primary loop.

    States: the plant's x, the delivered force F (N), and, with ``sensor_hz``, the
    accelerometer chain's state ξ (q̇1_meas = q̇1 − ω_c ξ, dξ/dt = q̇1_meas).

    Parameters
    ----------
    plant
        The LFT plant.
    k1, k2
        Gains, N/m and N s/m (eq. 4.14).
    bandwidth_hz
        The element's force bandwidth f_b, Hz: dF/dt = 2π f_b (K y − F).
    sensor_hz
        High-pass corner of the velocity sensor chain, Hz, or ``None`` (ideal).
    """
    nx = plant.nx
    wb = 2 * np.pi * bandwidth_hz
    ns = 0 if sensor_hz is None else 1
    A = np.zeros((nx + 1 + ns, nx + 1 + ns))
    A[:nx, :nx] = plant.A
    A[:nx, nx] = plant.Ba[:, 0]
    # y = C2 x + D2s w (w = 0 for the homogeneous loop); K y with the sensor chain.
    row = k1 * plant.C2[0] + k2 * plant.C2[1]
    A[nx, :nx] = wb * row
    A[nx, nx] = -wb
    if ns:
        wc = 2 * np.pi * sensor_hz
        A[nx, nx + 1] = -wb * k2 * wc
        A[nx + 1, :nx] = plant.C2[1]
        A[nx + 1, nx + 1] = -wc
    return A


def spectral_abscissa(A: np.ndarray) -> float:
    """Largest real part of the eigenvalues of ``A``, 1/s."""
    return float(np.linalg.eigvals(A).real.max())


class LoopAbscissa(JacobianCallback):
    """Stability of the real sampled closed loop, linearised at rest, as a function of k.

    The closed loop's own step map x⁺ = f(x, w, k) (:class:`workbench.closed_loop.
    ClosedLoop`: body, control element with its dynamics and its exact inverse and rules,
    the velocity sensor, the zero-order hold of the digital controller, the RK4 scheme)
    is linearised at rest (w = 0, the element at its rest command) by CasADi AD. With λ
    the eigenvalue of largest modulus of ∂f/∂x over the continuous states (the
    weighting filter does not feed back), the equivalent abscissa is
    α = f_s · ln|λ| (1/s): the loop keeps the margin σ when α ≤ −σ. This catches what a
    first-order force-lag model misses (an element's own stiffness, the sample delay).
    Its derivative is exact where λ is simple: dα/dk_i = f_s Re(wᴴ (∂J/∂k_i) v / (λ wᴴ v)).

    With ``scenarios``, the loop's step with its plant parameters as an input
    (:meth:`workbench.closed_loop.ClosedLoop.parametric_step`) is linearised once, and
    the Jacobians of all scenarios come from one CasADi ``map`` of it: the callback's
    output is then α of every scenario (a column of S), its Jacobian S × 2.

    Parameters
    ----------
    loop
        The closed loop (its exact strategy); with ``scenarios``, a loop with a
        parametric plant.
    name
        Name of the CasADi function.
    scenarios
        Plant parameter vectors of the scenarios, one column each (``n_p`` × S), or
        ``None`` for the loop's own plant (output α, one number).
    """

    def __init__(self, loop, name: str = "loop_abscissa", scenarios: np.ndarray | None = None):
        super().__init__()
        nc, n = loop.n_continuous, loop.n_state
        xs = ca.SX.sym("x", n)
        k = ca.SX.sym("k", 2)
        zero = ca.DM.zeros(2)
        if scenarios is None:
            ins = [k]
            nxt, _ = loop._step(xs, zero, zero, k)
            count = 1
        else:
            P = np.asarray(scenarios, dtype=float)
            if P.ndim != 2 or P.shape[0] != loop.n_parameters or P.shape[1] < 1:
                raise InputError(
                    f"scenarios: {P.shape} parameter array; expected {loop.n_parameters} rows "
                    "(the loop's plant parameters) and one column per scenario"
                )
            p = ca.SX.sym("p", loop.n_parameters)
            ins = [k, p]
            nxt, _ = loop.parametric_step()(xs, zero, zero, k, p)
            count = P.shape[1]
        J = ca.jacobian(nxt[:nc], xs)[:, :nc]
        J = ca.substitute(J, xs, ca.DM(loop.initial_state()))
        dJ = ca.jacobian(ca.vec(J), k)
        self.fs = loop.fs
        self.nc = nc
        self.count = count
        one = ca.Function("loop_jacobian", ins, [J, dJ])
        if scenarios is None:
            self._jacobians = one
        else:
            # One map of the scenarios' linearisation: J_s and ∂J_s/∂k side by side.
            mapped = one.map(count)
            kk = ca.MX.sym("k", 2)
            Js, dJs = mapped(ca.repmat(kk, 1, count), ca.DM(P))
            self._jacobians = ca.Function("loop_jacobians", [kk], [Js, dJs])
        self.construct_callback(name, 2, count)

    def _matrices(self, k: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """∂f/∂x (nc × nc) and ∂vec(∂f/∂x)/∂k (nc² × 2) of every scenario at gains k."""
        Js, dJs = (np.array(m) for m in self._jacobians(k))
        nc = self.nc
        return (
            [Js[:, j * nc : (j + 1) * nc] for j in range(self.count)],
            [dJs[:, 2 * j : 2 * j + 2] for j in range(self.count)],
        )

    def output(self, k: np.ndarray) -> np.ndarray:
        """α of every scenario at gains ``k``, 1/s (``inf`` where non-finite)."""
        k = np.asarray(k, dtype=float).ravel()
        if not np.all(np.isfinite(k)):
            return np.full(self.count, math.inf)
        out = []
        for J in self._matrices(k)[0]:
            if not np.all(np.isfinite(J)):
                out.append(math.inf)
                continue
            rho = np.abs(np.linalg.eigvals(J)).max()
            out.append(math.inf if rho == 0 else float(self.fs * np.log(rho)))
        return np.array(out)

    def jacobian(self, k: np.ndarray) -> np.ndarray:
        """dα/dk of every scenario (S × 2) at the eigenvalue of largest modulus.

        Zero where α is ``inf`` (non-finite gains or map, see :meth:`output`).
        """
        import scipy.linalg

        k = np.asarray(k, dtype=float).ravel()
        if not np.all(np.isfinite(k)):
            return np.zeros((self.count, 2))
        rows = []
        for J, dJ in zip(*self._matrices(k), strict=True):
            if not (np.all(np.isfinite(J)) and np.all(np.isfinite(dJ))):
                rows.append([0.0, 0.0])
                continue
            lam, wl, vr = scipy.linalg.eig(J, left=True, right=True)
            i = int(np.argmax(np.abs(lam)))
            v, w, li = vr[:, i], wl[:, i], lam[i]
            den = np.vdot(w, v) * li
            row = []
            for j in range(2):
                dM = dJ[:, j].reshape(self.nc, self.nc, order="F")
                row.append(self.fs * (np.vdot(w, dM @ v) / den).real)
            rows.append(row)
        return np.array(rows)

    def value(self, k: np.ndarray) -> float:
        """α at gains ``k``, 1/s (``inf`` for non-finite gains or a non-finite map).

        The first scenario's with ``scenarios``; see :meth:`output` for all.
        """
        return float(self.output(k)[0])

    def gradient(self, k: np.ndarray) -> np.ndarray:
        """dα/dk at the eigenvalue of largest modulus (the first scenario's)."""
        return self.jacobian(k)[0]


def loop_abscissa(loop, k1: float, k2: float) -> float:
    """α of the real sampled loop at (k1, k2), 1/s (see :class:`LoopAbscissa`)."""
    return LoopAbscissa(loop).value(np.array([k1, k2]))
