"""The closed loop of one axis as one CasADi model, simulated at a fixed step.

Plant (eqs 4.3–4.9) + suspension forces (end-stop buffers past the travel limit,
docs/science.md §4) + the control element and the sensor chain + the digital controller with
its rate and dead time (:mod:`workbench.timing`, docs/science.md §8) + the ISO 2631-1
weighting filter of the axis (for the metrics) form one discrete-time step function,
and a whole record is one ``mapaccum`` call: no Python loop over time.

Integration scheme
------------------
The continuous part (body, control element, sensor chain) is integrated with the
classical fourth-order Runge–Kutta scheme, ``substeps`` steps per sample, with the base
motion w = [q_s, q̇_s] interpolated linearly within the sample; where a delayed command
arrives within a sample, the sample is integrated in two parts, each with its own held
command and its share of the substeps. The number of substeps
is chosen so that h·|λ|max ≤ 0.5 for the fastest eigenvalue of the body on its
suspension *with the end-stop buffers engaged* (RK4 is stable up to about 2.8; 0.5 keeps
the amplitude error per step below 1e-4). The weighting filter is linear and is not
integrated at all: it runs as its exact discretisation (matrix exponential,
:func:`workbench.weighting.discretize`) on the sampled seat acceleration, so its
100 Hz band-limit pole can never make the loop unstable (docs/science.md §3).

Sign convention: F_a is the force on mass 1 (eq. 4.3); the buffers push mass 1 back
towards the centre.
"""

from workbench.closed_loop.integration import JIT_OPTIONS, EndStops, have_compiler, rk4_step
from workbench.closed_loop.loop import ClosedLoop
from workbench.closed_loop.simulation import Simulation

__all__ = ["EndStops", "ClosedLoop", "Simulation", "rk4_step", "have_compiler", "JIT_OPTIONS"]
