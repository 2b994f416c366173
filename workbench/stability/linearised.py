"""The closed loop linearised at rest, and the margins every evaluated point reports."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from workbench.errors import InputError
from workbench.ks import ks_max
from workbench.stability.sampled import (
    DAMPING_RHO,
    DELAY_SEARCH_MAX,
    GAIN_SEARCH_MAX,
    MEMORY_TOL,
    _modes,
    damping_ratios,
    delayed_hold,
    loop_matrix,
    structure_loop_matrix,
)
from workbench.timing import split_delay


@dataclass(frozen=True)
class Margins:
    """The robustness margins of one gain pair (SI units).

    Attributes
    ----------
    damping_min
        Least damping ratio of the loop's modes at the declared delay (–).
    delay_margin
        Largest extra delay that keeps the loop stable, s (``DELAY_SEARCH_MAX``: at
        least that; 0 when the loop is unstable at its own delay).
    gain_margin
        Largest factor on the command's feedback that keeps the loop stable (–;
        ``GAIN_SEARCH_MAX``: at least that; NaN when unstable at factor 1).
    """

    damping_min: float
    delay_margin: float
    gain_margin: float


class LinearisedLoop:
    """The closed loop linearised at rest, sampled at the controller's rate with any delay.

    Parameters
    ----------
    loop
        The closed loop (:class:`workbench.closed_loop.ClosedLoop`), with the strategy
        the margin is read with (the exact rule; with a hysteresis element, the loop with
        its memoryless surrogate).
    scenarios
        Plant parameter vectors of several scenarios (``n_p`` × S, one column each) of a
        loop with a parametric plant, or ``None`` for the loop's own plant.
    """

    def __init__(self, loop, scenarios: np.ndarray | None = None) -> None:
        if loop.element is None:
            raise InputError("the passive seat has no controller: nothing to linearise")
        nc = loop.n_continuous
        x0 = loop.initial_state()[:nc]
        u0 = loop.rest_command()
        xs, us = ca.SX.sym("x", nc), ca.SX.sym("u", loop.n_inputs)
        if scenarios is None:
            f = loop.rhs_function()(xs, us)
            fn = ca.Function("AB", [xs, us], [ca.jacobian(f, xs), ca.jacobian(f, us)])
            A, B = fn(x0, u0)
            self.plants = [(np.array(A), np.array(B))]
        else:
            P = np.asarray(scenarios, dtype=float)
            if P.ndim != 2 or P.shape[0] != loop.n_parameters or P.shape[1] < 1:
                raise InputError(
                    f"scenarios: {P.shape} parameter array; expected {loop.n_parameters} rows "
                    "(the loop's plant parameters) and one column per scenario"
                )
            p = ca.SX.sym("p", loop.n_parameters)
            f = loop.rhs_function(parametric=True)(xs, us, p)
            fn = ca.Function("AB", [xs, us, p], [ca.jacobian(f, xs), ca.jacobian(f, us)])
            self.plants = []
            for j in range(P.shape[1]):
                A, B = fn(x0, u0, P[:, j])
                self.plants.append((np.array(A), np.array(B)))
        #: The controller's parameters (2 for eq. 4.14) and whether it is the paper's.
        self.n_gains = loop.n_gains
        self.default = loop.structure.is_default
        k = ca.SX.sym("k", self.n_gains)
        if self.default:
            u = loop.command_function()(xs, k)
            C = ca.substitute(ca.jacobian(u, xs), xs, ca.DM(x0))
            dC = ca.jacobian(ca.vec(C), k)
            self._command = ca.Function("command_jacobian", [k], [C, dC])
        else:
            self._command = _controller_jacobian(loop, x0, u0, k)
        self.n, self.nu = nc, loop.n_inputs
        self.period = loop.timing.period
        self.delay = loop.timing.delay
        self._holds: dict[tuple[int, float], tuple] = {}

    @property
    def count(self) -> int:
        """Number of plant scenarios."""
        return len(self.plants)

    def set_plants(self, plants: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """Linearise at other plants: the scenarios' (A, B), and the holds recomputed.

        Parameters
        ----------
        plants
            (A, B) of the continuous dynamics of each scenario (n × n, n × nu).
        """
        self.plants = list(plants)
        self._holds = {}

    def command(self, k: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """C(k) (nu × n) and its derivatives by k1 and k2 (the default structure); for
        another structure the blocks of :func:`structure_loop_matrix` and theirs by
        every parameter.

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m (another structure: its parameters).
        """
        got = [np.array(v) for v in self._command(np.asarray(k, dtype=float))]
        if not self.default:
            nb = len(got) // 2
            blocks, dblocks = tuple(got[:nb]), got[nb:]
            ders = [
                tuple(
                    d[:, i].reshape(b.shape, order="F")
                    for b, d in zip(blocks, dblocks, strict=True)
                )
                for i in range(self.n_gains)
            ]
            return blocks, ders
        C, dC = got
        n, nu = self.n, self.nu
        return C, [dC[:, i].reshape(nu, n, order="F") for i in range(self.n_gains)]

    def feedback_matrix(self, held: tuple, C, constant: bool = True, delay: float | None = None):
        """The loop matrix of a hold (:func:`delayed_hold`) and a command: C (the default
        structure) or the blocks of :func:`structure_loop_matrix`.

        Parameters
        ----------
        held
            ``(Φ, Γ_late, Γ_early, m)`` (or their derivatives).
        C
            What :meth:`command` returned first (or one of its derivatives).
        constant
            Include the terms that do not depend on the command.
        delay
            The hold's delay, s (default the loop's): sets the acting command's slot.
        """
        if self.default:
            return loop_matrix(*held, C, constant=constant)
        m, frac = split_delay(self.delay if delay is None else delay, self.period)
        acting = m + 1 if frac > 0 else m
        return structure_loop_matrix(*held, C, acting, constant=constant)

    def hold(self, delay: float, scenario: int = 0) -> tuple:
        """:func:`delayed_hold` of a scenario at a delay (cached).

        Parameters
        ----------
        delay
            Dead time, s.
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        """
        key = (scenario, float(delay))
        if key not in self._holds:
            A, B = self.plants[scenario]
            self._holds[key] = delayed_hold(A, B, self.period, float(delay))
        return self._holds[key]

    def matrix(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> np.ndarray:
        """The loop matrix at gains k (N/m, N s/m), a delay (s, default the loop's) and a
        factor ``gain`` on the command's feedback.

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time between measurement and command, s (default: the loop's own).
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        gain
            Factor on the command's feedback (1: the loop as designed).
        """
        C, _ = self.command(k)
        delay = self.delay if delay is None else delay
        held = self.hold(delay, scenario)
        if self.default:
            return loop_matrix(*held, gain * C)
        Cx, Cz, Ca, *rest = C
        return self.feedback_matrix(held, (gain * Cx, gain * Cz, gain * Ca, *rest), delay=delay)

    def eigenvalues(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> np.ndarray:
        """Eigenvalues z of :meth:`matrix` (inf where the matrix is not finite).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time between measurement and command, s (default: the loop's own).
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        gain
            Factor on the command's feedback (1: the loop as designed).
        """
        M = self.matrix(k, delay, scenario, gain)
        if not np.all(np.isfinite(M)):
            return np.array([np.inf + 0j])
        return np.linalg.eigvals(M)

    def spectral_radius(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> float:
        """Largest |z| over the modes (memory states out); < 1 is stable.

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time between measurement and command, s (default: the loop's own).
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        gain
            Factor on the command's feedback (1: the loop as designed).
        """
        z = self.eigenvalues(k, delay, scenario, gain)
        if not np.all(np.isfinite(z)):
            return math.inf
        z = z[np.abs(z - 1.0) > MEMORY_TOL]
        return float(np.abs(z).max()) if z.size else 0.0

    def stable(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> bool:
        """Whether every mode lies inside the unit circle.

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time between measurement and command, s (default: the loop's own).
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        gain
            Factor on the command's feedback (1: the loop as designed).
        """
        return self.spectral_radius(k, delay, scenario, gain) < 1.0

    def damping_min(self, k: np.ndarray, delay: float | None = None, scenario: int = 0) -> float:
        """Least damping ratio of the modes (–; −inf for a non-finite loop).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time between measurement and command, s (default: the loop's own).
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        """
        z = self.eigenvalues(k, delay, scenario)
        if not np.all(np.isfinite(z)):
            return -math.inf
        zeta = damping_ratios(z[_modes(z)])
        return float(np.min(zeta)) if zeta.size else 1.0

    def abscissa(self, k: np.ndarray, delay: float | None = None, scenario: int = 0) -> float:
        """Equivalent abscissa α = max ln|z| / T_c over the modes, 1/s (inf: not finite).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time between measurement and command, s (default: the loop's own).
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        """
        rho = self.spectral_radius(k, delay, scenario)
        if not math.isfinite(rho):
            return math.inf
        return -math.inf if rho == 0 else math.log(rho) / self.period

    # -- the NLP's smooth constraints --------------------------------------------------------
    def _eig(self, k: np.ndarray, delay: float, scenario: int, extra: list | None = None):
        C, dC = self.command(k)
        held = self.hold(delay, scenario)
        M = self.feedback_matrix(held, C, delay=delay)
        dM = [self.feedback_matrix(held, d, False, delay) for d in dC]
        if not (np.all(np.isfinite(M)) and all(np.all(np.isfinite(d)) for d in dM)):
            return None
        dM += list(extra or [])
        lam, wl, vr = scipy.linalg.eig(M, left=True, right=True)
        return lam, wl, vr, dM

    @staticmethod
    def _dz(i: int, lam, wl, vr, dM) -> np.ndarray:
        """dz_i/dk (2 complex) of a simple eigenvalue (0 where it is defective)."""
        v, w = vr[:, i], wl[:, i]
        den = np.vdot(w, v)
        if abs(den) < 1e-12 * np.linalg.norm(w) * np.linalg.norm(v):
            return np.zeros(len(dM), dtype=complex)
        return np.array([np.vdot(w, d @ v) / den for d in dM])

    def soft_damping(
        self,
        k: np.ndarray,
        delay: float,
        scenario: int = 0,
        rho: float = DAMPING_RHO,
        extra: list[np.ndarray] | None = None,
    ) -> tuple[float, np.ndarray]:
        """ζ_KS = −ln Σ exp(−ρ ζ_i) / ρ over the modes and its gradient by k.

        A lower bound of the least damping ratio, smooth where the modes are simple
        (−inf and a zero gradient for a non-finite loop). ``extra``: derivatives of the
        loop matrix by further variables (e.g. the plant's parameters,
        :class:`DesignLoopMargins`), whose gradient entries follow k's.

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time, s.
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        rho
            KS aggregation weight ρ (–); larger is closer to the minimum.
        extra
            Derivatives of the loop matrix by further variables, or ``None``.
        """
        ng = self.n_gains + len(extra or [])
        got = self._eig(np.asarray(k, dtype=float), delay, scenario, extra)
        if got is None:
            return -math.inf, np.zeros(ng)
        lam, wl, vr, dM = got
        idx = _modes(lam)
        if idx.size == 0:
            return 1.0, np.zeros(ng)
        zeta = damping_ratios(lam[idx])
        soft_max, wts = ks_max(-zeta, rho)  # the soft minimum is −KS(−ζ)
        value = -soft_max
        grad = np.zeros(ng)
        for wt, i in zip(wts, idx, strict=True):
            if wt < 1e-12:
                continue
            z = lam[i]
            if abs(z) < 1e-300 or abs(z.imag) <= 1e-14 * abs(z) and z.real > 0:
                continue  # z = 0 or a positive real z: ζ = ±1, locally constant
            dlog = self._dz(i, lam, wl, vr, dM) / z  # d ln z = dσ + i dθ
            sigma, theta = math.log(abs(z)), abs(math.atan2(z.imag, z.real))
            sgn = 1.0 if z.imag >= 0 else -1.0
            r3 = math.hypot(sigma, theta) ** 3
            dzeta = -theta * (theta * dlog.real - sigma * sgn * dlog.imag) / r3
            grad += wt * dzeta
        return value, grad

    def soft_abscissa(
        self, k: np.ndarray, delay: float, scenario: int = 0, extra: list | None = None
    ) -> tuple[float, np.ndarray]:
        """α = ln|z|max / T_c (1/s) and its gradient at the mode of largest modulus
        (``extra`` as for :meth:`soft_damping`).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        delay
            Dead time, s.
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        extra
            Derivatives of the loop matrix by further variables, or ``None``.
        """
        ng = self.n_gains + len(extra or [])
        got = self._eig(np.asarray(k, dtype=float), delay, scenario, extra)
        if got is None:
            return math.inf, np.zeros(ng)
        lam, wl, vr, dM = got
        cand = np.flatnonzero(np.abs(lam - 1.0) > MEMORY_TOL)
        if cand.size == 0:
            return -math.inf, np.zeros(ng)
        i = int(cand[np.argmax(np.abs(lam[cand]))])
        z = lam[i]
        if abs(z) == 0:
            return -math.inf, np.zeros(ng)
        dlog = self._dz(i, lam, wl, vr, dM) / z
        return math.log(abs(z)) / self.period, dlog.real / self.period

    # -- reported margins --------------------------------------------------------------------
    def delay_margin(
        self, k: np.ndarray, scenario: int = 0, limit: float = DELAY_SEARCH_MAX
    ) -> float:
        """Largest extra delay Δ (s) such that the loop is stable for every extra in [0, Δ].

        Scanned in steps of a quarter controller period from 0 to ``limit``, then
        bisected to 1e-7 s between the last stable and the first unstable step (a
        stability window narrower than the step could be missed). 0 when the loop is
        unstable at its own delay; ``limit`` when no scanned delay up to it destabilises.

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        limit
            Largest extra delay searched, s.
        """
        k = np.asarray(k, dtype=float)
        if not self.stable(k, self.delay, scenario):
            return 0.0
        step = self.period / 4
        lo = 0.0
        for j in range(1, int(math.ceil(limit / step)) + 1):
            hi = min(j * step, limit)
            if not self.stable(k, self.delay + hi, scenario):
                break
            lo = hi
        else:
            return float(limit)
        while hi - lo > 1e-7:
            mid = 0.5 * (lo + hi)
            if self.stable(k, self.delay + mid, scenario):
                lo = mid
            else:
                hi = mid
        return float(lo)

    def gain_margin(
        self, k: np.ndarray, scenario: int = 0, limit: float = GAIN_SEARCH_MAX
    ) -> float:
        """Largest factor g on the command's feedback (u = u_rest + g C x) keeping stability.

        The loop broken at the command: every path from the states to the command (gains,
        sensor chain, the inverse model's own feedback) scaled by g, at the loop's delay.
        Scanned on a geometric grid (ratio 1.02) from 1 to ``limit``, then bisected to a
        relative 1e-6. NaN when unstable at g = 1; ``limit`` when stable up to it.

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        limit
            Largest feedback factor searched (–).
        """
        k = np.asarray(k, dtype=float)
        if not self.stable(k, self.delay, scenario, 1.0):
            return math.nan
        lo, g = 1.0, 1.0
        while g < limit:
            g = min(g * 1.02, limit)
            if not self.stable(k, self.delay, scenario, g):
                break
            lo = g
        else:
            return float(limit)
        hi = g
        while hi / lo - 1 > 1e-6:
            mid = math.sqrt(lo * hi)
            if self.stable(k, self.delay, scenario, mid):
                lo = mid
            else:
                hi = mid
        return float(lo)

    def margins(self, k: np.ndarray, scenario: int = 0) -> Margins:
        """:class:`Margins` of gains k (N/m, N s/m).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        scenario
            Index of the plant scenario (occupant), 0 for the nominal plant.
        """
        k = np.asarray(k, dtype=float)
        if not np.all(np.isfinite(k)):
            return Margins(-math.inf, 0.0, math.nan)
        return Margins(
            self.damping_min(k, None, scenario),
            self.delay_margin(k, scenario),
            self.gain_margin(k, scenario),
        )


def _controller_jacobian(loop, x0: np.ndarray, u0: np.ndarray, k: ca.SX) -> ca.Function:
    """k -> the blocks (C_x, C_z, C_a, A_zx, A_zz, A_za) of the controller linearised at
    rest (:func:`workbench.stability.sampled.structure_loop_matrix`), then the Jacobian
    of each (vectorised) by k."""
    nc, nz, nu = loop.n_continuous, loop.n_controller, loop.n_inputs
    xs, zs, us = ca.SX.sym("x", nc), ca.SX.sym("z", nz), ca.SX.sym("ua", nu)
    u, zn = loop.controller_function()(xs, zs, us, k)
    at = [xs, zs, us]
    rest = [ca.DM(x0), ca.DM.zeros(nz), ca.DM(u0)]
    blocks = [ca.jacobian(out, var) for out in (u, zn) for var in at]
    blocks = [ca.substitute(b, ca.vertcat(*at), ca.vertcat(*rest)) for b in blocks]
    ders = [ca.jacobian(ca.vec(b), k) for b in blocks]
    return ca.Function("controller_jacobian", [k], blocks + ders)
