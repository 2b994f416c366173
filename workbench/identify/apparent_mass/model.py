"""The body's frequency response on a rigid seat (paper eqs 3.1–3.6), built in CasADi:
:func:`response_function`, and evaluated, :func:`apparent_mass` and
:func:`transmissibility` (the model in :mod:`workbench.identify.apparent_mass`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from workbench.body import BodyModel
from workbench.errors import InputError
from workbench.identify.apparent_mass.study import ANCHORS, CURVES, INTERFACES

__all__ = ["apparent_mass", "response_function", "transmissibility"]


def response_function(
    body: BodyModel,
    curve: str = "apparent_mass",
    mass: int | None = None,
    anchors: str = "cab",
    interface: str = "seat",
) -> ca.Function:
    """The body's frequency response on a rigid seat as a CasADi function.

    Parameters
    ----------
    body
        The body (its topology; the values are the function's input).
    curve
        ``"apparent_mass"`` (kg) or ``"transmissibility"`` (1).
    mass
        For a transmissibility, the 1-based index (≥ 2) of the responding mass.
    anchors
        ``"cab"``: links to immovable parts move with the platform; ``"inertial"``:
        they are tied to the ground.
    interface
        ``"seat"`` (force of the links from mass 1) or ``"platform"`` (plus the links to
        the moving immovable parts; needs ``anchors="cab"``).

    Returns
    -------
    casadi.Function
        ``response(p, omega) -> (re, im)``: p the body's parameters in the order of
        :meth:`BodyModel.parameters` (kg, N/m, N s/m), omega in rad/s (scalar);
        re and im of H(jω).
    """
    _check_response(body, curve, mass, anchors, interface)
    names = list(body.parameters())
    p = ca.SX.sym("p", len(names))
    w = ca.SX.sym("omega")
    sym = dict(zip(names, ca.vertsplit(p), strict=True))
    no = body.n - 1  # occupant masses 2..n -> rows 0..no-1
    kr, ki, br, bi, seat_c, seat_d = _occupant_system(body, sym, w, anchors, interface)
    big = ca.vertcat(ca.horzcat(kr, -ki), ca.horzcat(ki, kr))
    sol = ca.solve(big, ca.vertcat(br, bi))
    qr, qi = sol[:no], sol[no:]
    if curve == "transmissibility":
        re, im = qr[mass - 2], qi[mass - 2]  # a_k/a_s = q_k/q_s
    else:
        # F = Σ (c + jω d)(q_s − q_j) with q_s = 1; M = F/a_s, a_s = −ω²
        ur, ui = 1 - qr, -qi
        fr = ca.sum1(seat_c * ur - w * seat_d * ui)
        fi = ca.sum1(seat_c * ui + w * seat_d * ur)
        re, im = -fr / w**2, -fi / w**2
    return ca.Function(f"{curve}_response", [p, w], [re, im], ["p", "omega"], ["re", "im"])


def _check_response(
    body: BodyModel, curve: str, mass: int | None, anchors: str, interface: str
) -> None:
    """Refuse a curve, anchors, interface or mass the body's response cannot have."""
    if curve not in CURVES:
        raise InputError(f"curve {curve!r}; expected one of {list(CURVES)}")
    if anchors not in ANCHORS:
        raise InputError(f"anchors {anchors!r}; expected one of {list(ANCHORS)}")
    if interface not in INTERFACES or (interface == "platform" and anchors != "cab"):
        raise InputError(f"interface {interface!r} with anchors {anchors!r} is not possible")
    if body.n < 2:
        raise InputError(f"body {body.name!r} has no occupant mass beside the seat")
    if curve == "transmissibility" and (mass is None or not 2 <= mass <= body.n):
        raise InputError(f"transmissibility needs a mass 2..{body.n}, got {mass!r}")


def _occupant_system(
    body: BodyModel, sym: dict[str, Any], w: ca.SX, anchors: str, interface: str
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX, ca.SX, ca.SX]:
    """The occupant's rows in the frequency domain, q_s = 1: real and imaginary parts of
    C_oo − ω² M_oo + jω D_oo and of b(jω), and the c, d of the links whose force is
    measured (per occupant mass)."""
    no = body.n - 1  # occupant masses 2..n -> rows 0..no-1
    kr = ca.SX.zeros(no, no)  # C_oo − ω² M_oo (eqs 3.2, 3.5)
    ki = ca.SX.zeros(no, no)  # ω D_oo (eq. 3.3)
    br = ca.SX.zeros(no, 1)  # b(jω): what the moving seat (and cab) imposes, q_s = 1
    bi = ca.SX.zeros(no, 1)
    seat_c, seat_d = ca.SX.zeros(no, 1), ca.SX.zeros(no, 1)  # links whose force is measured
    for j in range(2, body.n + 1):
        kr[j - 2, j - 2] -= w**2 * sym[f"m{j}"]
    for lk in body.links:
        c, d = sym[f"c{lk.symbol}"], sym[f"d{lk.symbol}"]
        if lk.b is None:  # c_j, d_j to an immovable part, eqs (3.4), (3.6)
            i = lk.a - 2
            kr[i, i] += c
            ki[i, i] += w * d
            if anchors == "cab":
                br[i] += c
                bi[i] += w * d
                if interface == "platform":
                    seat_c[i] += c
                    seat_d[i] += d
            continue
        a, b = sorted((lk.a, lk.b))
        if a == 1:  # from the seat: its end moves with q_s
            i = b - 2
            kr[i, i] += c
            ki[i, i] += w * d
            br[i] += c
            bi[i] += w * d
            seat_c[i] += c
            seat_d[i] += d
            continue
        i, k = a - 2, b - 2
        for r, s, sign in ((i, i, 1), (k, k, 1), (i, k, -1), (k, i, -1)):
            kr[r, s] += sign * c
            ki[r, s] += sign * w * d
    return kr, ki, br, bi, seat_c, seat_d


def _evaluate(
    body: BodyModel,
    frequencies_hz: Sequence[float] | np.ndarray,
    curve: str,
    mass: int | None,
    anchors: str,
    interface: str,
) -> np.ndarray:
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    if f.size == 0 or np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise InputError("frequencies must be positive and finite, Hz")
    fn = response_function(body, curve, mass, anchors, interface).map(f.size)
    p = np.array(list(body.parameters().values()))
    re, im = fn(np.tile(p[:, None], (1, f.size)), 2 * np.pi * f[None, :])
    return np.array(re).ravel() + 1j * np.array(im).ravel()


def apparent_mass(
    body: BodyModel,
    frequencies_hz: Sequence[float] | np.ndarray,
    anchors: str = "cab",
    interface: str = "seat",
) -> np.ndarray:
    """Apparent mass M(jω) = F/a_s of a body on a rigid seat, kg (complex).

    Parameters
    ----------
    body
        The body model; mass 1 is the seat and moves with the base.
    frequencies_hz
        Frequencies, Hz (> 0).
    anchors
        ``"cab"`` (default) or ``"inertial"``: see :func:`response_function`.
    interface
        ``"seat"`` (default) or ``"platform"``.

    Returns
    -------
    numpy.ndarray
        Complex apparent mass, kg, one per frequency.

    Examples
    --------
    A single mass on a spring-damper tends to its mass at low frequency:

    >>> from workbench.body import BodyModel, Link
    >>> body = BodyModel((10.0, 50.0), (Link(1, 2, 2.0e4, 300.0),))
    >>> round(float(abs(apparent_mass(body, [0.01])[0])), 3)
    50.0
    """
    return _evaluate(body, frequencies_hz, "apparent_mass", None, anchors, interface)


def transmissibility(
    body: BodyModel,
    frequencies_hz: Sequence[float] | np.ndarray,
    mass: int | None = None,
    anchors: str = "cab",
) -> np.ndarray:
    """Seat-to-mass transmissibility a_k/a_s of a body on a rigid seat (complex, 1).

    Parameters
    ----------
    body
        The body model; mass 1 is the seat and moves with the base.
    frequencies_hz
        Frequencies, Hz (> 0).
    mass
        The responding mass, 1-based, ≥ 2 (default: the last, the head in the presets).
    anchors
        ``"cab"`` (default) or ``"inertial"``.

    Returns
    -------
    numpy.ndarray
        Complex transmissibility, one per frequency.
    """
    k = body.n if mass is None else mass
    return _evaluate(body, frequencies_hz, "transmissibility", k, anchors, "seat")
