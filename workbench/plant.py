"""The LFT state-space model of one axis (paper §4, eqs 4.3–4.13; example eqs 5.4–5.14).

State x = [q_1, q̇_1, …, q_n, q̇_n] (eq. 4.1), disturbance w = [q_s, q̇_s] (eq. 4.2),
control force F_a on mass 1:

    ẋ = A x + B_s w + B_a F_a                    (4.3)
    z = [q̈_1, q_1 − q_s] = C_1 x + D_1s w + D_1a F_a   (4.6–4.9)
    y = [q_1 − q_s, q̇_1]  = C_2 x + D_2s w + D_2a F_a   (4.10–4.13)

The matrices are built once, symbolically in CasADi from the parameter vector
(:func:`symbolic_plant`), and evaluated numerically from the same expressions
(:func:`build_plant`), so the numeric and symbolic plants cannot disagree.

With ``anchors="cab"`` the links of masses j ≥ 2 to "immovable" parts hang on the
moving cab (they see q_j − q_s), which adds c_j/m_j, d_j/m_j to row 2j of B_s; the
default ``"inertial"`` is the paper's form (B_s acts on mass 1 only, eq. 4.5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import casadi as ca
import control
import numpy as np

from workbench.body import BodyModel
from workbench.errors import InputError

__all__ = [
    "Plant",
    "SymbolicPlant",
    "symbolic_plant",
    "build_plant",
    "parameter_symbols",
    "parameter_vector",
]

Anchors = Literal["inertial", "cab"]
MATRICES = ("A", "Bs", "Ba", "C1", "D1s", "D1a", "C2", "D2s", "D2a")


def parameter_symbols(body: BodyModel) -> list[str]:
    """Names of the plant parameters in vector order: masses, links, then ``cs, ds``.

    Parameters
    ----------
    body
        The lumped body model.
    """
    return [*body.parameters(), "cs", "ds"]


def parameter_vector(body: BodyModel, cs: float, ds: float) -> np.ndarray:
    """The plant parameters of a body on a suspension, in :func:`parameter_symbols` order.

    Parameters
    ----------
    body
        The body model (masses kg, links N/m and N s/m).
    cs, ds
        Suspension stiffness (N/m) and damping (N s/m).

    Returns
    -------
    numpy.ndarray
        The vector p of :func:`symbolic_plant` (SI units).
    """
    values = body.parameters() | {"cs": float(cs), "ds": float(ds)}
    return np.array([values[k] for k in parameter_symbols(body)], dtype=float)


@dataclass(frozen=True)
class SymbolicPlant:
    """The plant matrices as CasADi SX expressions of a parameter vector.

    Attributes
    ----------
    p
        SX column of the parameters, named by :attr:`names`.
    names
        Parameter names (paper symbols without the axis suffix).
    matrices
        ``{"A": SX, "Bs": SX, ...}`` for the nine matrices of eqs 4.3–4.13.
    function
        ``ca.Function("plant", [p], [A, Bs, Ba, C1, D1s, D1a, C2, D2s, D2a])``.
    """

    p: ca.SX
    names: tuple[str, ...]
    matrices: dict[str, ca.SX]
    function: ca.Function


def symbolic_plant(body: BodyModel, anchors: Anchors = "inertial") -> SymbolicPlant:
    """Build the LFT matrices of eqs 4.4–4.13 symbolically for any number of masses.

    Parameters
    ----------
    body
        The body model (its topology fixes which entries are non-zero).
    anchors
        ``"inertial"`` (paper, default) or ``"cab"`` (see the module docstring).
    """
    if anchors not in ("inertial", "cab"):
        raise InputError(f"anchors must be 'inertial' or 'cab', not {anchors!r}")
    names = parameter_symbols(body)
    p = ca.SX.sym("p", len(names))
    sym = {name: p[i] for i, name in enumerate(names)}
    n = body.n
    m = [sym[f"m{j}"] for j in range(1, n + 1)]
    # D and C of eqs 3.3–3.6 with symbolic entries; c_1 = c_s, d_1 = d_s (eq. 5.6).
    D = ca.SX.zeros(n, n)
    C = ca.SX.zeros(n, n)
    D[0, 0] += sym["ds"]
    C[0, 0] += sym["cs"]
    anchor_c = [ca.SX(0)] * n
    anchor_d = [ca.SX(0)] * n
    for lk in body.links:
        c, d = sym[f"c{lk.symbol}"], sym[f"d{lk.symbol}"]
        a = lk.a - 1
        if lk.b is None:
            D[a, a] += d
            C[a, a] += c
            anchor_c[a] += c
            anchor_d[a] += d
            continue
        b = lk.b - 1
        D[a, a] += d
        D[b, b] += d
        D[a, b] -= d
        D[b, a] -= d
        C[a, a] += c
        C[b, b] += c
        C[a, b] -= c
        C[b, a] -= c
    nx = 2 * n
    A = ca.SX.zeros(nx, nx)  # eq. (4.4)
    Bs = ca.SX.zeros(nx, 2)  # eq. (4.5)
    Ba = ca.SX.zeros(nx, 1)
    for i in range(n):
        A[2 * i, 2 * i + 1] = 1
        for j in range(n):
            A[2 * i + 1, 2 * j] = -C[i, j] / m[i]
            A[2 * i + 1, 2 * j + 1] = -D[i, j] / m[i]
    Bs[1, 0] = sym["cs"] / m[0]
    Bs[1, 1] = sym["ds"] / m[0]
    if anchors == "cab":
        for i in range(1, n):
            Bs[2 * i + 1, 0] = anchor_c[i] / m[i]
            Bs[2 * i + 1, 1] = anchor_d[i] / m[i]
    Ba[1, 0] = 1 / m[0]
    C1 = ca.vertcat(A[1, :], ca.horzcat(1, ca.SX.zeros(1, nx - 1)))  # eq. (4.8)
    D1s = ca.vertcat(Bs[1, :], ca.horzcat(-1, 0))  # eq. (4.9)
    D1a = ca.vertcat(Ba[1, :], 0)
    C2 = ca.SX.zeros(2, nx)  # eq. (4.12)
    C2[0, 0] = 1
    C2[1, 1] = 1
    D2s = ca.SX(np.array([[-1.0, 0.0], [0.0, 0.0]]))  # eq. (4.13)
    D2a = ca.SX.zeros(2, 1)
    mats = {"A": A, "Bs": Bs, "Ba": Ba, "C1": C1, "D1s": D1s, "D1a": D1a}
    mats |= {"C2": C2, "D2s": D2s, "D2a": D2a}
    fun = ca.Function("plant", [p], [mats[k] for k in MATRICES], ["p"], list(MATRICES))
    return SymbolicPlant(p=p, names=tuple(names), matrices=mats, function=fun)


@dataclass(frozen=True)
class Plant:
    """Numeric LFT plant of one axis (eqs 4.3–4.13), SI units.

    Attributes
    ----------
    A, Bs, Ba, C1, D1s, D1a, C2, D2s, D2a
        NumPy arrays of eqs 4.4–4.5, 4.8–4.9, 4.12–4.13.
    anchors
        ``"inertial"`` or ``"cab"``: where the links to immovable parts hang.
    axis
        ``"x"``, ``"y"`` or ``"z"``.
    """

    A: np.ndarray
    Bs: np.ndarray
    Ba: np.ndarray
    C1: np.ndarray
    D1s: np.ndarray
    D1a: np.ndarray
    C2: np.ndarray
    D2s: np.ndarray
    D2a: np.ndarray
    anchors: str = "inertial"
    axis: str = "x"

    @property
    def nx(self) -> int:
        """Number of states (2n)."""
        return self.A.shape[0]

    def to_statespace(self) -> control.StateSpace:
        """The plant as a ``control.StateSpace``.

        Inputs ``[qs, qs_dot, Fa]`` (m, m/s, N); outputs ``[q1_ddot, q1-qs, q1-qs, q1_dot]``
        (z of eq. 4.6 then y of eq. 4.10; m/s², m, m, m/s).
        """
        B = np.hstack([self.Bs, self.Ba])
        C = np.vstack([self.C1, self.C2])
        D = np.vstack([np.hstack([self.D1s, self.D1a]), np.hstack([self.D2s, self.D2a])])
        n = self.nx // 2
        states = [s for j in range(1, n + 1) for s in (f"q{j}", f"q{j}_dot")]
        return control.ss(
            self.A,
            B,
            C,
            D,
            inputs=["qs", "qs_dot", "Fa"],
            outputs=["q1_ddot", "travel", "y_travel", "y_q1_dot"],
            states=states,
            name="plant",
        )

    def eigenvalues(self) -> np.ndarray:
        """Open-loop eigenvalues of A, rad/s."""
        return np.linalg.eigvals(self.A)


def build_plant(body: BodyModel, cs: float, ds: float, anchors: Anchors = "inertial") -> Plant:
    """Numeric plant of a body on a suspension c_s (N/m), d_s (N s/m).

    Evaluates the same CasADi expressions as :func:`symbolic_plant`.

    Parameters
    ----------
    body
        The lumped body model.
    cs
        Suspension stiffness c_s, N/m (≥ 0).
    ds
        Suspension damping d_s, N s/m (≥ 0).
    anchors
        Where the body's links hang: ``inertial`` or ``cab``.
    """
    for name, value in (("cs", cs), ("ds", ds)):
        if not (np.isfinite(value) and value >= 0):
            raise InputError(f"suspension {name} = {value} must be finite and non-negative")
    sp = symbolic_plant(body, anchors)
    out = sp.function(parameter_vector(body, cs, ds))
    mats = {k: np.array(v, dtype=float) for k, v in zip(MATRICES, out, strict=True)}
    plant = Plant(**mats, anchors=anchors, axis=body.axis)
    ev = plant.eigenvalues()
    if np.any(np.abs(ev) < 1e-9 * max(1.0, np.abs(ev).max())):
        raise InputError("the body on its suspension is singular (a zero eigenvalue): check links")
    return plant
