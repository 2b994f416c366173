"""Body model from a measured apparent-mass or transmissibility curve (issue 7, item 4).

The body of a design (:mod:`workbench.body`) is fitted to a frequency response measured
on a rigid seat: the seat, mass 1 of the body, moves with the base q_s (a rigid seat
has no suspension of its own), and the occupant's masses m_2..m_n respond through the
links. Two curves are offered:

* **apparent mass** M(jω) = F(jω)/a_s(jω), kg: F is the force the seat exerts on the
  occupant, the sum of the forces of the links from mass 1 (``interface = "seat"``, a
  force plate under the occupant), or that plus the forces of the links to the
  "immovable" parts when these move with the platform (``interface = "platform"``:
  the whole rig on the force plate, hands on a steering wheel fixed to the platform).
  a_s = −ω² q_s is the seat's acceleration. The mass of the seat frame itself is not
  in F (mass cancellation, as in a laboratory test), so m_1 is not identifiable and
  never free.
* **transmissibility** T_k(jω) = a_k(jω)/a_s(jω) = q_k/q_s of a named mass k ≥ 2
  (seat-to-head: the top mass of the preset), dimensionless.

Model (paper eqs 3.1–3.6 on a rigid seat): with q_1 = q_s and the occupant's
coordinates q_o = [q_2..q_n], the occupant's rows of M q̈ + D q̇ + C q = f give, in the
frequency domain,

    (C_oo − ω² M_oo + jω D_oo) q_o = b(jω) q_s,
    b_j = (c_1j + jω d_1j) + [cab anchors] (c_j + jω d_j),

and F = Σ_j (c_1j + jω d_1j)(q_s − q_j) [+ Σ_j (c_j + jω d_j)(q_s − q_j) for
``"platform"``]. ``anchors = "cab"`` (default here) lets the links to immovable parts
(hands on the steering wheel, c_j, d_j) move with the platform, as they do on a test
rig; ``"inertial"`` ties them to the ground (the paper's form for a vehicle, docs/science.md
§1). The complex algebra is written as real and imaginary parts: the complex system
becomes the real one [[K_r, −K_i], [K_i, K_r]] [Re q; Im q] = [Re b; Im b], built and
solved symbolically in CasADi from the body's parameters, so the same expressions give
the response, its exact Jacobian and the fit.

Fit
---
* Residual per frequency: the complex logarithm of model/measured,
  ``ln(H_model/H_meas) = ln|H_model|/|H_meas| + j (φ_model − φ_meas)``: its real part is
  the log-magnitude error (nepers), its imaginary part the phase error in radians,
  wrapped to (−π, π] (no unwrapping needed). The phase part is multiplied by
  ``phase_weight`` (default 1: a relative complex error weighs the same in magnitude
  and phase, which is what a relative measurement noise does). Least squares in these
  residuals is the maximum-likelihood fit for relative (multiplicative) noise.
* Parameters: the free ones (default: every occupant mass and every link's c and d) as
  θ = ln p (log-parameter scaling), within positive bounds (default a factor 10 either
  side of the preset's value). Optionally Σ_{j≥2} m_j = ``static_mass`` (the occupant's
  measured static mass on the seat) as an equality constraint.
* Solver: Ipopt through CasADi ``nlpsol``, exact Jacobian of the residuals (CasADi AD),
  Gauss–Newton Hessian ``JᵀJ`` (+ the exact Hessian of the mass constraint), from
  several seeded starts (the preset's values if asked, and log-uniform draws within the
  bounds); the best converged start is the answer.
* Standard errors: Gauss–Newton covariance ``s² (JᵀJ)⁻¹`` in θ with
  ``s² = ‖r‖²/(m − p)``, projected on the constraint's null space when the total mass is
  fixed (then p counts one parameter fewer), and SE(p) = p SE(θ) (delta method).
* Fit measures: NRMSE of the magnitude and of the phase (docs/science.md §5's definition,
  ‖model − meas‖₂/‖meas − mean(meas)‖₂, over the fitted frequencies).

The result (:class:`ApparentMassResult`) is written to ``results/<study>/`` and, with
``workbench identify --install``, becomes a body file ``data/bodies/<study>.json``
(:func:`install_body`; format in :func:`workbench.body.load_body_file`) that a design
names with ``[body] preset_file``.

Study file (``identification/<name>.toml``)::

    name = "body_x_apparent_mass"          # optional, default the file stem
    description = "..."
    [apparent_mass]
    file = "../data/apparent_mass/x.csv"   # relative to the study file (or --data-root)
    curve = "apparent_mass"                # or "transmissibility" (then mass = 3 or a name)
    columns = { frequency = "f_hz", magnitude = "m_kg", phase = "phase_deg" }
    units = { frequency = "Hz", magnitude = "kg", phase = "deg" }
    preset = "seated_x_3dof"               # or preset_file = "../data/bodies/other.json"
    occupant_mass = 90.0                   # kg, optional: scales the preset first
    axis = "x"                             # optional check of the preset's axis
    anchors = "cab"                        # or "inertial"
    interface = "seat"                     # or "platform"
    free = ["m2", "m3", "c12", "d12"]      # default: all occupant masses and links
    bounds = { m2 = [10.0, 80.0] }         # default: value/10 .. value*10
    static_mass = 55.0                     # kg; needed for magnitude unit "normalised"
    fix_total_mass = false                 # true: m2 + ... + mn = static_mass
    frequency_range = [0.25, 20.0]         # Hz, optional
    phase_weight = 1.0
    starts = 6
    seed = 0
    start_from_preset = true
    max_iter = 200
    tol = 1e-10

Units: frequency ``"Hz"`` or ``"rad/s"``; magnitude ``"kg"`` or ``"normalised"``
(divided by ``static_mass``) for an apparent mass, ``"1"`` or ``"dB"`` (20 log10) for a
transmissibility; phase ``"deg"`` or ``"rad"``.

The package's modules: :mod:`~workbench.identify.apparent_mass.study` (the study file),
:mod:`~workbench.identify.apparent_mass.curve` (the measured curve),
:mod:`~workbench.identify.apparent_mass.model` (the response),
:mod:`~workbench.identify.apparent_mass.fit` (the fit),
:mod:`~workbench.identify.apparent_mass.result` (its result) and
:mod:`~workbench.identify.apparent_mass.install` (the body file).
"""

from workbench.identify.apparent_mass.curve import MeasuredCurve, load_curve
from workbench.identify.apparent_mass.fit import IDENTIFIABLE_CONDITION, fit_body, run_study
from workbench.identify.apparent_mass.install import install_body
from workbench.identify.apparent_mass.model import (
    apparent_mass,
    response_function,
    transmissibility,
)
from workbench.identify.apparent_mass.result import ApparentMassResult, ParameterFit
from workbench.identify.apparent_mass.study import CURVES, ApparentMassStudy, load_study

__all__ = [
    "CURVES",
    "ApparentMassStudy",
    "MeasuredCurve",
    "ParameterFit",
    "ApparentMassResult",
    "load_study",
    "load_curve",
    "response_function",
    "apparent_mass",
    "transmissibility",
    "fit_body",
    "run_study",
    "install_body",
    "IDENTIFIABLE_CONDITION",
]
