"""The exact Pareto front of TFE against travel by ε-constraint NLPs (paper §5.2, Fig. 8).

For a system (semi-active, active, ideal) of a design, the decision variables are the
gains k = (k1, k2) of the primary controller (eqs 5.15–5.16) within the design's
bounds. Each point of the front solves (eqs 5.17–5.18)

    min_k  TFE(k)   subject to   s_t(k) ≤ ε,   ζ_KS(k; τ) ≥ ζ_min,   ζ_KS(k; τ + Δτ) ≥ ζ_min,

with TFE and s_t from a simulation of the whole record (transient excluded) in the
loop's own timing and sensor chain, and ζ_KS a smooth lower bound of the least damping
ratio of the real sampled closed loop linearised at rest, with the declared dead time τ
and with an extra ``extra_delay`` Δτ (:class:`workbench.stability.LoopMargins`); the
abscissa rule α(k) ≤ −σ_min is an option (``margin``). The two
anchors come first (docs/science.md §6): No. 1, the least travel reachable (min s_t), and
No. N, the least TFE with the travel at the design's limit; ε is then spread evenly
between them (default N = 10).

How it is solved, and what is exact
-----------------------------------
- Ipopt through CasADi, exact first derivatives by algorithmic differentiation of the
  simulation (CasADi ``mapaccum``), a limited-memory quasi-Newton Hessian; the gains are
  scaled to [0, 1] over their bounds.
- Transcriptions behind one option (``transcription``) and one interface
  (:mod:`workbench.pareto.transcription`): ``"single_shooting"`` (the record is one
  simulation of the gains) and ``"multiple_shooting"`` (the record split into segments
  whose initial states are decision variables, with continuity constraints). A test
  checks that they agree.
- On the way, two smooth surrogates: the per-sample travel constraint |q1 − qs|_i ≤ ε
  is aggregated by a Kreisselmeier–Steinhauser soft maximum (``ks_rho``), and the
  dissipativity switch and saturation of the control element are smoothed with the
  stated ``smoothing`` width (:class:`workbench.controller.ControlStrategy`). Where a
  design names a surrogate element for the NLP (e.g. the smooth algebraic MR model in
  place of Bouc–Wen), the NLP uses it.
- Every solution is then re-evaluated on the exact model (exact element, exact rule,
  true maximum over every sample); that is what is reported. If the exact travel
  exceeds ε, the NLP's ε is lowered by the excess and the point solved again from
  there (an outer correction loop, at most ``corrections`` times); a point that still
  breaks ε is reported ``"infeasible"``.
- Random starting points within the bounds (seeded, ``starts`` of them) for each anchor,
  and warm starts along the sweep (the neighbour's solution plus fresh random starts);
  the best exact result is kept.

The package: :mod:`~workbench.pareto.settings` (the ``[pareto]`` settings),
:mod:`~workbench.pareto.transcription` (how the NLP sees the record, the KS soft
maximum), :mod:`~workbench.pareto.problem` (the ε-constraint NLP, its corrections, the
exact model), :mod:`~workbench.pareto.polish` (the compass search),
:mod:`~workbench.pareto.tracer` (the walk over ε, shared with the robust front),
:mod:`~workbench.pareto.finish` and :mod:`~workbench.pareto.results` (the points and the
front).
"""

from workbench.pareto.polish import POLISH_EVALUATIONS, POLISH_MIN_STEP, POLISH_STEP, compass_search
from workbench.pareto.problem import ParetoProblem
from workbench.pareto.results import Front, FrontPoint
from workbench.pareto.settings import TRAVEL_TOL, ParetoSettings
from workbench.pareto.tracer import EpsilonTracer, TracedProblem, TracerDefaults
from workbench.pareto.transcription import (
    TRANSCRIPTIONS,
    MultipleShooting,
    SingleShooting,
    Transcription,
    ks_soft_max,
)

__all__ = [
    "ParetoSettings",
    "FrontPoint",
    "Front",
    "ParetoProblem",
    "TRANSCRIPTIONS",
    "TRAVEL_TOL",
    "POLISH_EVALUATIONS",
    "POLISH_STEP",
    "POLISH_MIN_STEP",
    "compass_search",
    "EpsilonTracer",
    "TracedProblem",
    "TracerDefaults",
    "Transcription",
    "SingleShooting",
    "MultipleShooting",
    "ks_soft_max",
]
