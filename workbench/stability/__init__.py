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

from workbench.stability.constraints import DesignLoopMargins, LoopMargins
from workbench.stability.linearised import LinearisedLoop, Margins
from workbench.stability.sampled import (
    DAMPING_RHO,
    DELAY_SEARCH_MAX,
    GAIN_SEARCH_MAX,
    MARGIN_BACKOFF,
    MEMORY_TOL,
    damping_ratios,
    delayed_hold,
    delayed_hold_derivative,
    loop_matrix,
    primary_loop_matrix,
    spectral_abscissa,
)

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
