"""The continuous linear model of the limit of performance: body, element, base motion.

The non-causal problem of :mod:`workbench.limit` sees one axis as a linear system

    ż = A z + B_w w(t) + B_u u(t),     q̈1 = c_a z + d_w w + d_u u,     q1 − qs = z[0] − w[0],

with z the body's state x (eq. 4.1) followed by the element's states, w = [q_s, q̇_s]
the base motion (eq. 4.2) and u the element's input. Two models are built here:

- :func:`element_model`: the element's own dynamics and force law, which must be affine in
  its states, input, stroke and stroke velocity (the ideal actuator's force bandwidth,
  paper eq. 4.17); an element that is not is refused by name. u is the element's command.
- :func:`force_model`: the element force itself is the input (the convex relaxation of an
  element with non-linear dynamics), z = x.

The element force F (N, tension positive) acts on mass 1 as F_a = −F (paper eq. 4.3,
:func:`workbench.actuators.base.force_on_mass`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.actuators.base import ControlElement
from workbench.errors import InputError
from workbench.plant import Plant

__all__ = ["LinearModel", "element_model", "force_model", "is_linear_element"]


@dataclass(frozen=True)
class LinearModel:
    """ż = A z + B_w w + B_u u; seat acceleration q̈1 = c_a z + d_w w + d_u u (SI).

    Attributes
    ----------
    A, Bw, Bu
        (nz, nz), (nz, 2), (nz, 1): state, base-motion [q_s (m), q̇_s (m/s)] and input.
    ca, dw, du
        (nz,), (2,), (1,): the seat acceleration's row (m/s²).
    z0
        State at rest, (nz,).
    input_name, input_unit
        The input: e.g. ``force``, ``N``.
    """

    A: np.ndarray
    Bw: np.ndarray
    Bu: np.ndarray
    ca: np.ndarray
    dw: np.ndarray
    du: np.ndarray
    z0: np.ndarray
    input_name: str = "force"
    input_unit: str = "N"

    @property
    def nz(self) -> int:
        """Number of states."""
        return int(self.A.shape[0])


def _element_symbols(element: ControlElement) -> tuple[ca.SX, ...]:
    ns, nu = len(element.states), len(element.inputs)
    return ca.SX.sym("s", ns), ca.SX.sym("u", nu), ca.SX.sym("x"), ca.SX.sym("v")


def is_linear_element(element: ControlElement, p: np.ndarray) -> bool:
    """Whether the element's dynamics and force are affine in (s, u, x, v) with one input.

    Parameters
    ----------
    element
        The control element.
    p
        Its parameter vector (SI).
    """
    if len(element.inputs) != 1:
        return False
    s, u, x, v = _element_symbols(element)
    args = ca.vertcat(s, u, x, v)
    exprs = [element.force(s, u, x, v, ca.DM(p))]
    if s.numel():
        exprs.append(element.dynamics(s, u, x, v, ca.DM(p)))
    return all(bool(ca.is_linear(ca.vertcat(e), args)) or not ca.depends_on(e, args) for e in exprs)


def _affine(expr: ca.SX, args: list[ca.SX]) -> list[np.ndarray]:
    """The Jacobians of an affine expression by each argument, and its value at zero."""
    allargs = ca.vertcat(*args)
    fun = ca.Function("aff", args, [ca.jacobian(expr, a) for a in args] + [expr])
    out = fun(*[np.zeros(a.numel()) for a in args])
    if ca.depends_on(ca.jacobian(expr, allargs), allargs):
        raise InputError("the element's law is not affine")
    return [np.array(o, dtype=float) for o in out]


def element_model(plant: Plant, element: ControlElement, p: np.ndarray) -> LinearModel:
    """The body and an element of affine dynamics (e.g. the ideal actuator), input u.

    Parameters
    ----------
    plant
        The LFT plant (eqs 4.3–4.13).
    element
        A control element whose dynamics and force are affine in its states, input,
        stroke and stroke velocity, with one input (:func:`is_linear_element`).
    p
        The element's parameter vector (SI).

    Returns
    -------
    LinearModel
        z = [x, s], u the element's input (its unit).
    """
    if not is_linear_element(element, p):
        raise InputError(
            f"element {element.name!r}: its dynamics are not affine in state, input, stroke "
            "and velocity with one input; its limit is the force relaxation"
        )
    s, u, x, v = _element_symbols(element)
    ns, nx = int(s.numel()), plant.nx
    pd = ca.DM(p)
    Fs, Fu, Fx, Fv, F0 = _affine(element.force(s, u, x, v, pd), [s, u, x, v])
    if ns:
        Gs, Gu, Gx, Gv, G0 = _affine(element.dynamics(s, u, x, v, pd), [s, u, x, v])
    else:
        Gs, Gu, Gx, Gv, G0 = (np.zeros((0, k)) for k in (0, 1, 1, 1, 1))
    if np.any(np.abs(F0) > 0) or np.any(np.abs(G0) > 0):
        raise InputError(f"element {element.name!r}: a constant force or rate at rest")
    # stroke = x[0] − w[0], velocity = x[1] − w[1]; as rows of (x, w)
    sx = np.zeros((2, nx))
    sx[0, 0], sx[1, 1] = 1.0, 1.0
    sw = -np.eye(2)
    jv = np.hstack([Fx, Fv])  # force by (stroke, velocity), (1, 2)
    gv = np.hstack([Gx, Gv])  # (ns, 2)
    ba = plant.Ba  # force on mass 1 is −F
    A = np.zeros((nx + ns, nx + ns))
    A[:nx, :nx] = plant.A - ba @ (jv @ sx)
    A[:nx, nx:] = -ba @ Fs
    A[nx:, :nx] = gv @ sx
    A[nx:, nx:] = Gs
    Bw = np.vstack([plant.Bs - ba @ (jv @ sw), gv @ sw])
    Bu = np.vstack([-ba @ Fu, Gu])
    d1a = plant.D1a[0, 0]
    ca_row = np.concatenate([plant.C1[0] - d1a * (jv @ sx)[0], -d1a * Fs[0]])
    dw = plant.D1s[0] - d1a * (jv @ sw)[0]
    du = np.array([-d1a * Fu[0, 0]])
    unit = element.inputs[0].unit
    return LinearModel(A, Bw, Bu, ca_row, dw, du, np.zeros(nx + ns), element.inputs[0].name, unit)


def force_model(plant: Plant) -> LinearModel:
    """The body with the element force (N, tension positive) itself as the input.

    Parameters
    ----------
    plant
        The LFT plant (eqs 4.3–4.13).

    Returns
    -------
    LinearModel
        z = x, u the element force (F_a = −u on mass 1).
    """
    d1a = plant.D1a[0, 0]
    return LinearModel(
        plant.A.copy(),
        plant.Bs.copy(),
        -plant.Ba.copy(),
        plant.C1[0].copy(),
        plant.D1s[0].copy(),
        np.array([-d1a]),
        np.zeros(plant.nx),
    )
