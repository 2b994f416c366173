"""Magneto-rheological (MR) damper models (docs/science.md §5, paper §4 and Fig. 6).

Two control elements of kind ``"damper"`` behind :class:`~workbench.actuators.base.ControlElement`:

* :class:`BoucWenDamper` (``"bouc_wen_modified"``): the modified Bouc–Wen model of
  Spencer, Dyke, Sain and Carlson (1997), "Phenomenological model for magnetorheological
  dampers", J. Eng. Mech. 123(3), exactly as written in docs/science.md §5, with
  current-dependent α, β (= γ by default), c0, c1 and an optional first-order coil lag.
  Its nominal values are the UTFSM fit published with the measured records, converted
  to SI (see :func:`published_utfsm_parameters`).
* :class:`AlgebraicDamper` (``"mr_tanh"``): a smooth algebraic model
  ``F = c(i) v + k x + f0 + α(i) tanh(β v + δ x)``, affine in the current, whose inverse
  is closed form.

Both elements also expose a :class:`ConstantInputForm`: the same force law split into
the part that carries internal dynamics and the part that maps them to force, at a
constant coil current. Record-based identification
(:mod:`workbench.identify.records`) simulates that form; the element's own
:meth:`dynamics` and :meth:`force` are built from the very same functions, so there is
one model.

The package also holds the hysteresis integrator shared by the dampers, the fit and the
tests (the Noël–Schoukens benchmark): :func:`bouc_wen_rate`, the generic Bouc–Wen rate,
and :func:`rk4_step`, fixed-step RK4 sub-steps within one sample with the exogenous
signals interpolated linearly; and :func:`frequency_response`, the small-signal gain from
input to force at a stated working point (paper Fig. 6).

Modules: :mod:`~workbench.actuators.mr_damper.laws` (current laws, published values,
the Bouc–Wen rate, RK4, :class:`ConstantInputForm`),
:mod:`~workbench.actuators.mr_damper.bouc_wen`,
:mod:`~workbench.actuators.mr_damper.algebraic` (the two elements, with their inverse
models), :mod:`~workbench.actuators.mr_damper.convex` (their convex fit starts) and
:mod:`~workbench.actuators.mr_damper.frequency` (the frequency response).
"""

from workbench.actuators.mr_damper.algebraic import AlgebraicDamper
from workbench.actuators.mr_damper.bouc_wen import BoucWenDamper
from workbench.actuators.mr_damper.frequency import (
    FrequencyResponse,
    frequency_response,
    working_point_state,
)
from workbench.actuators.mr_damper.laws import (
    CURRENT_LAWS,
    PUBLISHED_UTFSM_MM,
    ConstantInputForm,
    bouc_wen_rate,
    current_law,
    published_utfsm_parameters,
    rk4_step,
)

__all__ = [
    "CURRENT_LAWS",
    "PUBLISHED_UTFSM_MM",
    "AlgebraicDamper",
    "BoucWenDamper",
    "ConstantInputForm",
    "FrequencyResponse",
    "bouc_wen_rate",
    "current_law",
    "frequency_response",
    "published_utfsm_parameters",
    "rk4_step",
    "working_point_state",
]
