"""Fit a muscle force law to a measured static force map (docs/science.md §5).

A force-map study is a TOML file (keys below; any other key is refused)::

    kind = "force_map"
    name = "dmsp20_muscle"           # optional; default: the file's stem
    model = "tondu_lopez"            # or "polynomial" (workbench.actuators.muscle)
    data_root = "../../shared/data/fluidic_muscle_dmsp"   # relative to the study file
    file = "DMSP-20-300_MartensBoblan2017_A1.csv"
    rest_length = 0.300              # m, nominal muscle length L0
    inner_radius = 0.010             # m, needed by tondu_lopez
    description = "..."              # optional

    [pair]                           # optional: the muscle pair of the frequency response
    tau = 0.030                      # s, pressure time constant
    bias_pressure = 300e3            # Pa, co-contraction bias p0
    max_pressure = 600e3             # Pa, valve limit
    stroke = 0.025                   # m, half stroke of the suspension

The map file (layout of ``shared/data/fluidic_muscle_dmsp``): ``#`` comment lines, a
header ``pressure_Pa,F_N_at_L=<length>m,...``, then one row per gauge pressure (Pa)
with the force (N) at each muscle length (m). A force of 0 means that no force was
recorded there (the muscle was slack): such points are missing and are left out of
the fit and of every measure, not fitted as zeros.

The fit: the law's coefficients θ minimise ½ Σ (F(p_i, ε_i; θ) − F_i)² over the
measured points with Ipopt through CasADi (exact first and second derivatives,
coefficients scaled by their starting values, bounds from
:func:`workbench.actuators.muscle.law_parameters`). The starting point is a convex
least-squares fit with cvxpy of the coefficients in which the law is linear, the others
(``eps_e`` of the Tondu–Lopez law) fixed on a grid, keeping the best. Standard errors
come from the Gauss–Newton covariance σ² (JᵀJ)⁻¹, σ² = RSS/(N − n). The fit measure is
docs/science.md §5's NRMSE, ‖F_model − F_meas‖₂ / ‖F_meas − mean(F_meas)‖₂, applied to the
map's measured points (the model with its ``max(0, ·)``). A leave-one-length-out check
refits without each measured length and predicts it, to show how the law interpolates.

The package's modules: :mod:`~workbench.identify.force_map.data` (the map file),
:mod:`~workbench.identify.force_map.study` (the study file),
:mod:`~workbench.identify.force_map.fit` (the fit),
:mod:`~workbench.identify.force_map.result` (its result),
:mod:`~workbench.identify.force_map.run` (the whole study) and
:mod:`~workbench.identify.force_map.install` (the installed law).
"""

from workbench.identify.force_map.data import ForceMap, load_force_map
from workbench.identify.force_map.fit import ForceMapFit, fit_force_map
from workbench.identify.force_map.install import install_fit
from workbench.identify.force_map.result import ForceMapResult
from workbench.identify.force_map.run import run_study
from workbench.identify.force_map.study import ForceMapStudy, PairSettings, load_study

__all__ = [
    "ForceMap",
    "PairSettings",
    "ForceMapStudy",
    "ForceMapFit",
    "ForceMapResult",
    "load_force_map",
    "load_study",
    "fit_force_map",
    "run_study",
    "install_fit",
]
