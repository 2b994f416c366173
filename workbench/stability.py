"""Stability and robustness margins of the sampled closed loop (docs/science.md §6, §8).

What is linearised
------------------
The real closed loop (:class:`workbench.closed_loop.ClosedLoop`: body, control element
with its dynamics, the sensor chain, the controller's command with the element's exact
inverse, rule and saturation), at rest: the continuous dynamics ẋ = A x + B u of its
continuous state (body, element, sensor chain) about the rest command, and the
command's dependence on that state at a sampling instant, u = C(k) x (CasADi AD of the
step's own expressions; :class:`LinearisedLoop`).

How it is sampled
-----------------
The controller samples every T_c (its rate) and its command acts τ later, held until
the next one. With τ = m T_c + δ (0 ≤ δ < T_c) the exact discretisation of the delayed
hold is (Åström & Wittenmark, *Computer-Controlled Systems*, systems with time delay)

    x_{j+1} = Φ x_j + Γ_late u_{j−m} + Γ_early u_{j−m−1},
    Φ = e^{A T_c},  Γ_late = ∫₀^{T_c−δ} e^{As} ds B,  Γ_early = e^{A(T_c−δ)} ∫₀^δ e^{As} ds B,

with the m (m + 1 when δ > 0) delayed commands as extra states (:func:`delayed_hold`,
:func:`loop_matrix`); no Padé approximation. The block matrix exponential gives each
integral. The nonlinear simulation splits each sample at δ the same way.

Modes and their damping
-----------------------
For a discrete eigenvalue z of the loop matrix, s = ln(z) / T_c and ζ = −Re(s)/|s|
(:func:`damping_ratios`):

- z = 0 (the delay states of a loop that does not feed them back) is infinitely fast:
  ζ = 1;
- a real z in (0, 1) decays without oscillating: ζ = 1; a real z > 1 grows: ζ = −1;
- a negative real z oscillates at the Nyquist frequency, s = (ln|z| + iπ)/T_c, and is
  counted as an oscillation with that ζ;
- z = 1 (within ``MEMORY_TOL``): a pure memory state — a hysteresis state, a sensor
  integrator without a high-pass — is neutral by construction and carries no damping
  information; such modes are left out of the damping rule and of stability. The
  Bouc–Wen damper's memory is not linearised at all: its margin is read on the loop with
  the memoryless surrogate element (as the abscissa rule was).

Each conjugate pair counts once.

What the NLP gets
-----------------
:class:`LoopMargins` gives the constraints g(k) ≤ 0 of the Pareto NLP: for the declared
delay and for the delay plus ``extra_delay``, ζ_min − ζ_KS(k), with ζ_KS the
Kreisselmeier–Steinhauser soft minimum of the modes' damping ratios (sharpness
``DAMPING_RHO``; a lower bound of the least ζ, so meeting it keeps the least ζ too), and
optionally the abscissa rule α(k) + σ_min with α = max ln|z| / T_c. Their exact
derivatives come from the eigenvector formula dz = wᴴ (∂M/∂k) v / (wᴴ v).

What every evaluated point reports
----------------------------------
The least damping ratio, the delay margin (:meth:`LinearisedLoop.delay_margin`: the
largest extra delay that keeps the loop stable, by a scan and bisection on the
linearisation) and the gain margin at the command (:meth:`LinearisedLoop.gain_margin`:
the largest factor on the command's feedback that keeps it stable).

Between the margins and a limit cycle: the linearisation at rest says nothing about
large signals. A point's status also asks the simulated loop to ring down
(:mod:`workbench.evaluation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from workbench.callbacks import JacobianCallback
from workbench.errors import InputError
from workbench.plant import Plant
from workbench.timing import split_delay

__all__ = [
    "MEMORY_TOL",
    "DAMPING_RHO",
    "DELAY_SEARCH_MAX",
    "GAIN_SEARCH_MAX",
    "MARGIN_BACKOFF",
    "primary_loop_matrix",
    "spectral_abscissa",
    "delayed_hold",
    "loop_matrix",
    "damping_ratios",
    "LinearisedLoop",
    "LoopMargins",
    "DesignLoopMargins",
    "delayed_hold_derivative",
    "Margins",
]

#: |z − 1| below this: a pure memory state (neutral by construction, no damping).
MEMORY_TOL = 1e-9
#: Sharpness of the KS soft minimum of the damping ratios in the NLP (–): it lies at
#: most ln(n)/ρ below the least ζ of n modes, and much closer when one mode is least.
DAMPING_RHO = 200.0
#: The NLP keeps its margin constraints this far inside the rule (ζ, and 1/s for the
#: abscissa), so that an answer Ipopt accepts to its constraint tolerance keeps the rule
#: on the exact check.
MARGIN_BACKOFF = 1e-3
#: The delay margin is searched up to this extra delay, s (a larger margin is reported
#: as this value: "at least").
DELAY_SEARCH_MAX = 0.1
#: The gain margin is searched up to this factor (a larger one is reported as this).
GAIN_SEARCH_MAX = 100.0


def primary_loop_matrix(
    plant: Plant, k1: float, k2: float, bandwidth_hz: float, sensor_hz: float | None = None
) -> np.ndarray:
    """Closed-loop matrix of the continuous linear primary loop, for analysis.

    States: the plant's x, the delivered force F (N), and, with ``sensor_hz``, the
    accelerometer chain's state ξ (q̇1_meas = q̇1 − ω_c ξ, dξ/dt = q̇1_meas). It misses
    the sampling, the delay and an element's own stiffness, which is why no margin is
    taken from it.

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


def _hold(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{Ah}, ∫₀^h e^{As} ds B) by one block matrix exponential."""
    n, nu = B.shape
    blk = np.zeros((n + nu, n + nu))
    blk[:n, :n] = A * h
    blk[:n, n:] = B * h
    E = scipy.linalg.expm(blk)
    return E[:n, :n], E[:n, n:]


def delayed_hold(
    A: np.ndarray, B: np.ndarray, period: float, delay: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """Exact discretisation of ẋ = A x + B u(t − τ) with u held over each period.

    Parameters
    ----------
    A, B
        Continuous dynamics (n × n, n × nu).
    period
        Sample period T_c, s.
    delay
        Dead time τ, s (≥ 0).

    Returns
    -------
    Phi, G_late, G_early, m
        x_{j+1} = Φ x_j + Γ_late u_{j−m} + Γ_early u_{j−m−1} with τ = m T_c + δ; ``G_early``
        is ``None`` for a whole number of periods (δ = 0).
    """
    if not (math.isfinite(delay) and delay >= 0):
        raise InputError(f"delay {delay} s must be a number >= 0")
    m, frac = split_delay(delay, period)
    Phi, G = _hold(A, B, period)
    if frac == 0.0:
        return Phi, G, None, m
    E_late, G_late = _hold(A, B, period - frac)
    _, G_d = _hold(A, B, frac)
    return Phi, G_late, E_late @ G_d, m


def loop_matrix(
    Phi: np.ndarray,
    G_late: np.ndarray,
    G_early: np.ndarray | None,
    m: int,
    C: np.ndarray,
    constant: bool = True,
) -> np.ndarray:
    """The delayed sampled loop's matrix on [x; u_{j−1}; …; u_{j−L}].

    ``u_j = C x_j``; L = m + 1 with ``G_early``, else m. With ``constant=False`` the
    terms that do not depend on C (Φ and the buffer's shift) are left out: the matrix is
    then linear in C, e.g. ∂M/∂k for C = ∂C/∂k.
    """
    n = Phi.shape[0]
    nu = C.shape[0]
    L = m + (1 if G_early is not None else 0)
    N = n + nu * L
    M = np.zeros((N, N))
    if constant:
        M[:n, :n] = Phi

    def place(rows: slice, G: np.ndarray, j: int) -> None:
        # u_{j-ago}: C x for ago = 0, else buffer slot ago (columns n + nu (ago − 1) …).
        if j == 0:
            M[rows, :n] += G @ C
        elif constant:
            M[rows, n + nu * (j - 1) : n + nu * j] += G

    place(slice(0, n), G_late, m)
    if G_early is not None:
        place(slice(0, n), G_early, m + 1)
    if L:
        M[n : n + nu, :n] = C
        if constant:
            for j in range(1, L):
                M[n + nu * j : n + nu * (j + 1), n + nu * (j - 1) : n + nu * j] = np.eye(nu)
    return M


def _modes(z: np.ndarray) -> np.ndarray:
    """Indices of the modes of eigenvalues ``z``: memory states out, one per conjugate pair."""
    keep = (np.abs(z - 1.0) > MEMORY_TOL) & (z.imag >= -1e-12 * np.maximum(1.0, np.abs(z)))
    return np.flatnonzero(keep)


def damping_ratios(z: np.ndarray) -> np.ndarray:
    """Damping ratio ζ = −Re(s)/|s| of discrete eigenvalues, s = ln(z)/T (any T).

    z = 0 gives 1 (infinitely fast), a real z in (0, 1) gives 1 and a real z > 1 gives
    −1; z = 1 (a memory state) gives NaN. See the module docstring.
    """
    z = np.asarray(z, dtype=complex)
    r = np.abs(z)
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = np.log(r)
        theta = np.abs(np.angle(z))
        zeta = -sigma / np.hypot(sigma, theta)
    zeta = np.where(r == 0, 1.0, zeta)
    return np.where(np.abs(z - 1.0) <= MEMORY_TOL, np.nan, zeta)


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
        k = ca.SX.sym("k", 2)
        u = loop.command_function()(xs, k)
        C = ca.substitute(ca.jacobian(u, xs), xs, ca.DM(x0))
        dC = ca.jacobian(ca.vec(C), k)
        self._command = ca.Function("command_jacobian", [k], [C, dC])
        self.n, self.nu = nc, loop.n_inputs
        self.period = loop.timing.period
        self.delay = loop.timing.delay
        self._holds: dict[tuple[int, float], tuple] = {}

    @property
    def count(self) -> int:
        """Number of plant scenarios."""
        return len(self.plants)

    def command(self, k: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """C(k) (nu × n) and its derivatives by k1 and k2."""
        C, dC = (np.array(v) for v in self._command(np.asarray(k, dtype=float)))
        n, nu = self.n, self.nu
        return C, [dC[:, i].reshape(nu, n, order="F") for i in range(2)]

    def hold(self, delay: float, scenario: int = 0) -> tuple:
        """:func:`delayed_hold` of a scenario at a delay (cached)."""
        key = (scenario, float(delay))
        if key not in self._holds:
            A, B = self.plants[scenario]
            self._holds[key] = delayed_hold(A, B, self.period, float(delay))
        return self._holds[key]

    def matrix(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> np.ndarray:
        """The loop matrix at gains k (N/m, N s/m), a delay (s, default the loop's) and a
        factor ``gain`` on the command's feedback."""
        C, _ = self.command(k)
        held = self.hold(self.delay if delay is None else delay, scenario)
        return loop_matrix(*held, gain * C)

    def eigenvalues(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> np.ndarray:
        """Eigenvalues z of :meth:`matrix` (inf where the matrix is not finite)."""
        M = self.matrix(k, delay, scenario, gain)
        if not np.all(np.isfinite(M)):
            return np.array([np.inf + 0j])
        return np.linalg.eigvals(M)

    def spectral_radius(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> float:
        """Largest |z| over the modes (memory states out); < 1 is stable."""
        z = self.eigenvalues(k, delay, scenario, gain)
        if not np.all(np.isfinite(z)):
            return math.inf
        z = z[np.abs(z - 1.0) > MEMORY_TOL]
        return float(np.abs(z).max()) if z.size else 0.0

    def stable(
        self, k: np.ndarray, delay: float | None = None, scenario: int = 0, gain: float = 1.0
    ) -> bool:
        """Whether every mode lies inside the unit circle."""
        return self.spectral_radius(k, delay, scenario, gain) < 1.0

    def damping_min(self, k: np.ndarray, delay: float | None = None, scenario: int = 0) -> float:
        """Least damping ratio of the modes (–; −inf for a non-finite loop)."""
        z = self.eigenvalues(k, delay, scenario)
        if not np.all(np.isfinite(z)):
            return -math.inf
        zeta = damping_ratios(z[_modes(z)])
        return float(np.min(zeta)) if zeta.size else 1.0

    def abscissa(self, k: np.ndarray, delay: float | None = None, scenario: int = 0) -> float:
        """Equivalent abscissa α = max ln|z| / T_c over the modes, 1/s (inf: not finite)."""
        rho = self.spectral_radius(k, delay, scenario)
        if not math.isfinite(rho):
            return math.inf
        return -math.inf if rho == 0 else math.log(rho) / self.period

    # -- the NLP's smooth constraints --------------------------------------------------------
    def _eig(self, k: np.ndarray, delay: float, scenario: int, extra: list | None = None):
        C, dC = self.command(k)
        held = self.hold(delay, scenario)
        M = loop_matrix(*held, C)
        if not (np.all(np.isfinite(M)) and all(np.all(np.isfinite(d)) for d in dC)):
            return None
        dM = [loop_matrix(*held, d, constant=False) for d in dC] + list(extra or [])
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
        """
        ng = 2 + len(extra or [])
        got = self._eig(np.asarray(k, dtype=float), delay, scenario, extra)
        if got is None:
            return -math.inf, np.zeros(ng)
        lam, wl, vr, dM = got
        idx = _modes(lam)
        if idx.size == 0:
            return 1.0, np.zeros(ng)
        zeta = damping_ratios(lam[idx])
        zmin = float(zeta.min())
        e = np.exp(-rho * (zeta - zmin))
        value = zmin - math.log(e.sum()) / rho
        wts = e / e.sum()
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
        (``extra`` as for :meth:`soft_damping`)."""
        ng = 2 + len(extra or [])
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
        """:class:`Margins` of gains k (N/m, N s/m)."""
        k = np.asarray(k, dtype=float)
        if not np.all(np.isfinite(k)):
            return Margins(-math.inf, 0.0, math.nan)
        return Margins(
            self.damping_min(k, None, scenario),
            self.delay_margin(k, scenario),
            self.gain_margin(k, scenario),
        )


class LoopMargins(JacobianCallback):
    """The margin constraints g(k) ≤ 0 of the NLP, with their exact Jacobian.

    Rows: for every plant scenario and every delay, ``min_damping + MARGIN_BACKOFF − ζ_KS``;
    then, with the abscissa rule (``margin`` not ``None``), ``α + margin +
    MARGIN_BACKOFF`` per scenario at the loop's own delay.

    Parameters
    ----------
    linear
        The linearised loop.
    delays
        The delays the damping rule is kept at, s (e.g. the declared delay and the
        declared delay plus ``extra_delay``).
    min_damping
        Least damping ratio ζ_min (–).
    margin
        Abscissa margin σ_min, 1/s, or ``None`` (rule off).
    name
        Name of the CasADi function.
    """

    def __init__(
        self,
        linear: LinearisedLoop,
        delays: list[float],
        min_damping: float,
        margin: float | None = None,
        name: str = "loop_margins",
    ) -> None:
        super().__init__()
        self.linear = linear
        self.delays = [float(d) for d in delays]
        self.min_damping = float(min_damping)
        self.margin = margin
        self.count = linear.count * (len(self.delays) + (1 if margin is not None else 0))
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.construct_callback(name, 2, self.count)

    def _values(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.asarray(k, dtype=float).ravel()
        if self._cache is not None and np.array_equal(self._cache[0], k):
            return self._cache[1], self._cache[2]
        rows, jac = [], []
        if not np.all(np.isfinite(k)):
            val = np.full(self.count, math.inf)
            J = np.zeros((self.count, 2))
        else:
            for j in range(self.linear.count):
                for d in self.delays:
                    z, g = self.linear.soft_damping(k, d, j)
                    rows.append(self.min_damping + MARGIN_BACKOFF - z)
                    jac.append(-g)
            if self.margin is not None:
                for j in range(self.linear.count):
                    a, g = self.linear.soft_abscissa(k, self.linear.delay, j)
                    rows.append(a + self.margin + MARGIN_BACKOFF)
                    jac.append(g)
            val, J = np.array(rows), np.array(jac)
        self._cache = (k.copy(), val, J)
        return val, J

    def output(self, k: np.ndarray) -> np.ndarray:
        """The constraint values (≤ 0 where the margins hold)."""
        return self._values(k)[0]

    def jacobian(self, k: np.ndarray) -> np.ndarray:
        """Their derivatives by k (``count`` × 2)."""
        return self._values(k)[1]

    def keeps(self, k: np.ndarray, tol: float = 0.0) -> bool:
        """Whether gains k keep every margin (each row ≤ ``tol``)."""
        return bool(np.all(self.output(k) <= tol))


def _hold_derivative(
    A: np.ndarray, B: np.ndarray, dA: np.ndarray, dB: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_hold` and its exact directional derivative along (dA, dB) (the Fréchet
    derivative of the block matrix exponential, ``scipy.linalg.expm_frechet``)."""
    n, nu = B.shape
    blk = np.zeros((n + nu, n + nu))
    blk[:n, :n], blk[:n, n:] = A * h, B * h
    dblk = np.zeros_like(blk)
    dblk[:n, :n], dblk[:n, n:] = dA * h, dB * h
    E, dE = scipy.linalg.expm_frechet(blk, dblk)
    return E[:n, :n], E[:n, n:], dE[:n, :n], dE[:n, n:]


def delayed_hold_derivative(
    A: np.ndarray, B: np.ndarray, dA: np.ndarray, dB: np.ndarray, period: float, delay: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
    """The derivative of :func:`delayed_hold`'s (Φ, Γ_late, Γ_early) along (dA, dB)."""
    m, frac = split_delay(delay, period)
    _, _, dPhi, dG = _hold_derivative(A, B, dA, dB, period)
    if frac == 0.0:
        return dPhi, dG, None, m
    E_late, G_late, dE_late, dG_late = _hold_derivative(A, B, dA, dB, period - frac)
    _, G_d, _, dG_d = _hold_derivative(A, B, dA, dB, frac)
    return dPhi, dG_late, dE_late @ G_d + E_late @ dG_d, m


class DesignLoopMargins(JacobianCallback):
    """The margin constraints of :class:`LoopMargins` as functions of the gains and of
    plant parameters varied with them, g(k, p_d) ≤ 0, with their exact Jacobian.

    For a front whose decision variables include the seat's own parameters
    (:mod:`workbench.design_space`): at each (k, p_d) the loop is linearised at the
    plant of p_d; the derivatives of the loop matrix by p_d come from the exact
    derivatives of the plant's A and B (CasADi) through the Fréchet derivative of the
    hold's matrix exponential, and enter the same eigenvalue perturbation as those by k.

    Parameters
    ----------
    loop
        The closed loop with a parametric plant (the loop the margins are read from).
    p0
        The plant parameters (:func:`workbench.plant.parameter_symbols` order).
    index
        Indices in p of the varied parameters p_d.
    delays, min_damping, margin
        As for :class:`LoopMargins`.
    """

    def __init__(
        self,
        loop,
        p0: np.ndarray,
        index: tuple[int, ...],
        delays: list[float],
        min_damping: float,
        margin: float | None = None,
        name: str = "design_loop_margins",
    ) -> None:
        super().__init__()
        self.p0 = np.asarray(p0, dtype=float).ravel()
        self.index = tuple(int(i) for i in index)
        self.linear = LinearisedLoop(loop, self.p0[:, None])
        nc = loop.n_continuous
        xs, us = ca.SX.sym("x", nc), ca.SX.sym("u", loop.n_inputs)
        p = ca.SX.sym("p", loop.n_parameters)
        f = loop.rhs_function(parametric=True)(xs, us, p)
        A, B = ca.jacobian(f, xs), ca.jacobian(f, us)
        pd = p[list(self.index)]
        outs = [A, B]
        for j in range(len(self.index)):
            outs += [ca.jacobian(ca.vec(A), pd[j]), ca.jacobian(ca.vec(B), pd[j])]
        self._ab = ca.Function("AB_p", [xs, us, p], outs)
        self._x0 = loop.initial_state()[:nc]
        self._u0 = loop.rest_command()
        self.delays = [float(d) for d in delays]
        self.min_damping = float(min_damping)
        self.margin = margin
        self.count = len(self.delays) + (1 if margin is not None else 0)
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._at: tuple[np.ndarray, list] | None = None
        self.construct_callback(name, 2 + len(self.index), self.count)

    def _plant_at(self, pd: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Set the linearisation's plant to p_d; the derivatives (dA, dB) by each p_d."""
        if self._at is not None and np.array_equal(self._at[0], pd):
            return self._at[1]
        p = self.p0.copy()
        p[list(self.index)] = pd
        out = [np.array(v) for v in self._ab(self._x0, self._u0, p)]
        A, B = out[0], out[1]
        self.linear.plants = [(A, B)]
        self.linear._holds = {}
        dirs = [
            (out[2 + 2 * j].reshape(A.shape, order="F"), out[3 + 2 * j].reshape(B.shape, order="F"))
            for j in range(len(self.index))
        ]
        self._at = (pd.copy(), dirs)
        return dirs

    def _extra(self, k: np.ndarray, delay: float, dirs: list) -> list[np.ndarray]:
        A, B = self.linear.plants[0]
        C, _ = self.linear.command(k)
        out = []
        for dA, dB in dirs:
            dPhi, dGl, dGe, m = delayed_hold_derivative(A, B, dA, dB, self.linear.period, delay)
            zero = (np.zeros_like(dPhi), np.zeros_like(dGl), None if dGe is None else 0 * dGe)
            out.append(loop_matrix(dPhi, dGl, dGe, m, C) - loop_matrix(*zero, m, C))
        return out

    def _values(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.asarray(theta, dtype=float).ravel()
        if self._cache is not None and np.array_equal(self._cache[0], theta):
            return self._cache[1], self._cache[2]
        k, pd = theta[:2], theta[2:]
        if not np.all(np.isfinite(theta)):
            val, J = np.full(self.count, math.inf), np.zeros((self.count, theta.size))
        else:
            dirs = self._plant_at(pd)
            rows, jac = [], []
            for d in self.delays:
                z, g = self.linear.soft_damping(k, d, 0, extra=self._extra(k, d, dirs))
                rows.append(self.min_damping + MARGIN_BACKOFF - z)
                jac.append(-g)
            if self.margin is not None:
                d = self.linear.delay
                a, g = self.linear.soft_abscissa(k, d, 0, extra=self._extra(k, d, dirs))
                rows.append(a + self.margin + MARGIN_BACKOFF)
                jac.append(g)
            val, J = np.array(rows), np.array(jac)
        self._cache = (theta.copy(), val, J)
        return val, J

    def output(self, theta: np.ndarray) -> np.ndarray:
        """The constraint values (≤ 0 where the margins hold)."""
        return self._values(theta)[0]

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Their derivatives by (k, p_d) (``count`` × (2 + len(index)))."""
        return self._values(theta)[1]
