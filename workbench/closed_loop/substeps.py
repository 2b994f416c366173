"""How fast each part of a loop is, and the refusal of a loop that needs too many substeps.

The RK4 substeps of a sample are chosen so that h·|λ|max ≤ 0.5 for the fastest part of
the continuous dynamics (:meth:`workbench.closed_loop.ClosedLoop.fastest_rate`).
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from workbench.closed_loop.integration import EndStops
from workbench.limits import MAX_SUBSTEPS
from workbench.plant import Plant

__all__ = ["body_rates", "rate_at_input_limits", "too_many_substeps"]


def body_rates(plant: Plant, end_stops: EndStops | None) -> dict[str, float]:
    """Largest |eigenvalue| of the body on its suspension, free and on its buffers, rad/s.

    Parameters
    ----------
    plant
        The body on its suspension.
    end_stops
        The buffers past the travel limit, or ``None``.

    Returns
    -------
    dict
        ``body``, and with buffers ``end stops`` (the buffers' stiffness and damping
        added to mass 1's row).
    """
    out = {"body": float(np.abs(np.linalg.eigvals(plant.A)).max())}
    A = plant.A.copy()
    if end_stops is not None:
        m1 = 1.0 / plant.Ba[1, 0]
        A[1, 0] -= end_stops.stiffness / m1
        A[1, 1] -= end_stops.damping / m1
        out["end stops"] = float(np.abs(np.linalg.eigvals(A)).max())
    return out


def rate_at_input_limits(
    rhs: Callable[[ca.SX, ca.DM, ca.DM], ca.SX], x0: np.ndarray, bounds: tuple
) -> float:
    """Largest |eigenvalue| of the continuous dynamics at rest, the input at each limit, rad/s.

    Parameters
    ----------
    rhs
        The continuous right-hand side ``rhs(x, w, u)`` (state, base motion, input).
    x0
        The rest state of the continuous part.
    bounds
        The element input's (lower, upper) limits (e.g. 0 and 1 A).
    """
    xc = ca.SX.sym("xc", np.asarray(x0).size)
    w = ca.DM.zeros(2)
    rate = 0.0
    for u in bounds:
        J = np.array(ca.Function("J", [xc], [ca.jacobian(rhs(xc, w, ca.DM(u)), xc)])(x0))
        if np.all(np.isfinite(J)):
            rate = max(rate, float(np.abs(np.linalg.eigvals(J)).max()))
    return rate


#: The study-file keys that set the speed of each part of the continuous dynamics.
_ELEMENT_KEYS = {
    "semi-active": "current_max, force_scale",
    "active": "tau, bias_pressure, max_pressure",
    "ideal": "bandwidth_hz",
}


def too_many_substeps(
    system: str, substeps: int, fs: float, rates: dict[str, float], stated: bool
) -> str:
    """The message refusing a loop that needs more RK4 substeps than ``MAX_SUBSTEPS``.

    Parameters
    ----------
    system
        Label of the system (``"passive"``, ``"semi-active"``, ``"active"``, ``"ideal"``).
    substeps
        RK4 steps per sample that the loop would need.
    fs
        Sample rate of the plant simulation, Hz.
    rates
        Fastest rate of each part of the dynamics, 1/s
        (:meth:`workbench.closed_loop.ClosedLoop.rate_sources`); unused when ``stated``.
    stated
        Whether the design stated the substeps itself (then its key is named).
    """
    head = f"{system}: {substeps} RK4 substeps a sample at {fs:g} Hz"
    if stated:
        return f"[{system}] substeps: {head} exceed the limit {MAX_SUBSTEPS}"
    source = max(rates, key=rates.get)
    element_keys = _ELEMENT_KEYS.get(system, "its element's parameters")
    keys = {
        "body": "[body], [suspension] cs and ds",
        "end stops": "[suspension] end_stop_stiffness, end_stop_damping",
        "element": f"[{system}] {element_keys}",
        "sensor chain": f"[loop] antialias_hz, [{system}] velocity_highpass_hz",
    }
    return (
        f"{head} would be needed, beyond the limit {MAX_SUBSTEPS} (h |λ| <= 0.5 per "
        f"substep): the fastest part is the {source}, {rates[source]:.3g} 1/s "
        f"(keys {keys[source]}). Refused before the loop is built"
    )
