"""Record-based identification of control elements (docs/science.md §5).

A study (TOML) names a model, a folder of measured records (stroke, velocity and force
against time, each at one constant command input) and the role of each record: fitted
or held out for validation. The fit simulates the element along the measured motion
over each whole record (not one step ahead) from y(0) = x(0), z(0) = 0 (docs/science.md §5),
all fit records at once, and minimises ``½ Σ_records NRMSE²``: the residual of record j
is ``(F_model − F_meas)/‖F_meas − mean(F_meas)‖₂`` on its evaluated samples, so each
record weighs like its NRMSE.

Method
------
* Simulation: classical RK4 in sub-steps within each sample, the measured stroke and
  velocity interpolated linearly (:func:`workbench.actuators.mr_damper.rk4_step`),
  as a CasADi ``mapaccum`` (no Python loop over time): every sample interval is cut
  into its record's sub-steps, the records are laid end to end (a reset flag restarts
  the states at each record's start) in as many balanced chains as threads, and the
  chains run in parallel (``map(..., "thread")``).
  Sub-steps per record: enough that ``h ≤ max_substep`` and that the stiffest
  hysteresis mode allowed stays inside RK4's stability region,
  ``κ_b(i) · max|v| · h ≤ stability_factor`` (docs/science.md §6: time constants near
  0.3 ms at 100 mm/s), with ``κ_b(i)`` = ``kappa_margin`` × the start model's κ at
  the record's current; the fit holds both hysteresis branches below κ_b as
  constraints (``BoucWenDamper.stiffness_constraints``). The result reports the change
  of every NRMSE when the sub-steps are doubled (step halving).
* Time-varying input: a record with ``u`` (one input value per sample) drives the
  element's own :meth:`~ControlElement.dynamics` and :meth:`~ControlElement.force`
  (with a coil lag ``di_eff/dt = (u − i_eff)/τ``, the lag starting steady at
  i_eff(0) = u_0), u held over each sample (zero-order hold, u_k on [t_k, t_k+1), so a
  switching command stays sharp and each RK4 sub-step sees a smooth right-hand side);
  then ``tau_coil`` is fitted with the rest, the sensitivities run in every free
  parameter, the stiffness bounds hold at each input the record visits, and the convex
  start (which groups samples by constant current) is skipped.
* Derivatives: exact, forward-mode AD through the simulation, but only in the few
  quantities that enter the dynamics at each record's constant current
  (:class:`~workbench.actuators.mr_damper.ConstantInputForm`: for Bouc–Wen
  α/(c0+c1), c0/(c0+c1), β, γ), one forward sweep with a seed per quantity, chained to
  the parameters by the symbolic chain rule.
* Solver: Ipopt through CasADi ``nlpsol`` on the scaled parameters ``θ = p/scale``
  (``scale = max(|start value|, 0.01 (upper − lower))``) within bounds, with a Gauss–Newton
  Hessian: the ``hess_lag`` option is ``σ JᵀJ`` (+ the exact Hessian of the small
  constraint functions), ``grad_f = Jᵀr``; r and J are computed once per iterate and
  cached. Constraints: the element's admissible quantities (for Bouc–Wen α, c0, c1
  and β or γ ± β) stay non-negative on 11 currents across the input range, and the
  stiffness bounds hold at every record's current. A final Ipopt iterate worse than the
  best screened point is not kept (the status still reports the final run).
* Starts: a convex initial guess by bounded least squares in cvxpy (the algebraic
  model is linear in c, k, f0, α for a given β: a small grid of β; for Bouc–Wen the
  force is linear in c1 α/(c0+c1), c0 c1/(c0+c1), k1 and k1 x0 for a given hysteresis
  trajectory z, taken from the nominal model; see :func:`convex_start`), the nominal
  values, and seeded log-normal perturbations of the better of the two (redrawn when
  they break a constraint). Every start
  runs ``screen_iter`` Ipopt iterations; the best continues to convergence.
* Uncertainty: the Gauss–Newton covariance ``s² (JᵀJ)⁻¹`` at the optimum, with the
  residual variance taken per record (:func:`gauss_newton_covariance`; one variance
  for all records gives exactly ``s² (JᵀJ)⁻¹``, ``s² = ‖r‖²/(m − p)``). The residuals of
  smoothed records are correlated, so these errors are optimistic there; on data with
  white noise they are the usual asymptotic ones.
"""

from workbench.identify.records.data import (
    MeasuredRecord,
    load_record,
    load_records,
    nrmse,
    record_currents,
    record_mask,
)
from workbench.identify.records.fit import fit_checkpoint, fit_records, run_study
from workbench.identify.records.install import install_fit, load_installed_fit
from workbench.identify.records.problem import (
    FitProblem,
    FitSetup,
    gauss_newton_covariance,
    setup_fit,
)
from workbench.identify.records.result import IdentificationResult, RecordFit
from workbench.identify.records.simulation import record_substeps, simulate_force
from workbench.identify.records.starts import convex_start
from workbench.identify.records.study import (
    DEFAULT_FIXED,
    MODELS,
    REFERENCES,
    FitOptions,
    RecordSpec,
    RecordStudy,
    load_study,
    make_element,
    study_from_table,
)

__all__ = [
    "DEFAULT_FIXED",
    "MODELS",
    "REFERENCES",
    "FitOptions",
    "FitProblem",
    "FitSetup",
    "IdentificationResult",
    "MeasuredRecord",
    "RecordFit",
    "RecordSpec",
    "RecordStudy",
    "convex_start",
    "fit_checkpoint",
    "fit_records",
    "gauss_newton_covariance",
    "install_fit",
    "load_installed_fit",
    "load_record",
    "load_records",
    "load_study",
    "make_element",
    "nrmse",
    "record_currents",
    "record_mask",
    "record_substeps",
    "run_study",
    "setup_fit",
    "simulate_force",
    "study_from_table",
]
