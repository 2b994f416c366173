"""Lumped biomechanical body models of one axis (paper §3, eqs 3.1–3.6).

A body is n masses m_1..m_n. Mass 1 is the suspended seat frame (with what moves
rigidly with it); it is tied to the moving seat base q_s by the suspension c_s, d_s
(eq. 5.6: c_1 = c_s, d_1 = d_s). Each pair (j, k) may be linked by a spring c_jk and a
damper d_jk; each mass j ≥ 2 may be tied to an "immovable" vehicle part (hands on the
steering wheel) by c_j, d_j. Then (eqs 3.2–3.6) M = diag(m), and D, C are symmetric
with off-diagonals −d_jk, −c_jk and diagonals d_jj = d_j + Σ_k d_jk,
c_jj = c_j + Σ_k c_jk.

Where the immovable links hang is a modelling choice (docs/science.md §1): on the inertial
frame (the paper's matrices, the default, ``anchors="inertial"``) or on the moving cab,
which moves with the base q_s (``anchors="cab"``), as a real steering wheel does.

The preset :func:`seated_x_3dof` is the paper's horizontal 3-DOF seated occupant
(Fig. 5, §5.1) with *this project's own* illustrative parameters (the paper gives
none; docs/science.md §1). :func:`seated_z_4dof` is a published vertical model.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from workbench.errors import InputError
from workbench.tomlfile import NUMBER, Section, read_json

__all__ = [
    "Link",
    "BodyModel",
    "seated_x_3dof",
    "seated_z_4dof",
    "PRESETS",
    "preset",
    "load_body_file",
]

Axis = Literal["x", "y", "z"]
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Link:
    """A spring-damper link between two masses, or from a mass to an immovable part.

    Parameters
    ----------
    a
        Index of the first mass (1-based).
    b
        Index of the second mass (1-based), or ``None`` for a link to an immovable
        vehicle part (c_j, d_j of eqs 3.4, 3.6).
    c
        Stiffness, N/m (≥ 0).
    d
        Damping, N s/m (≥ 0).
    """

    a: int
    b: int | None
    c: float
    d: float

    @property
    def symbol(self) -> str:
        """The paper's symbol suffix: ``"12"`` for a pair link, ``"2"`` for an anchor."""
        return f"{self.a}" if self.b is None else f"{min(self.a, self.b)}{max(self.a, self.b)}"


@dataclass(frozen=True)
class BodyModel:
    """n lumped masses and their links, for one axis.

    Parameters
    ----------
    masses
        m_1..m_n in kg; m_1 is the suspended seat frame.
    links
        Pair links and links to immovable parts (see :class:`Link`). Mass 1's tie to
        the base is the suspension and is not listed here.
    axis
        ``"x"``, ``"y"`` or ``"z"``.
    name
        A label for reports.
    mass_names
        Optional names of the masses, for reports.
    occupant_mass
        The occupant's total mass this body represents (kg), or ``None``.
    note
        Where the numbers come from.

    Raises
    ------
    InputError
        For a non-positive mass or occupant mass, a negative or non-finite coefficient, a
        link to a mass that does not exist or to itself, a duplicate link, or a mass that
        is linked to nothing.
    """

    masses: tuple[float, ...]
    links: tuple[Link, ...]
    axis: Axis = "x"
    name: str = "body"
    mass_names: tuple[str, ...] = field(default=())
    occupant_mass: float | None = None
    note: str = ""

    def __post_init__(self) -> None:
        n = len(self.masses)
        if n < 1:
            raise InputError("a body needs at least one mass (m1, the seat frame)")
        if self.axis not in AXES:
            raise InputError(f"axis {self.axis!r} is not one of {list(AXES)}")
        for j, m in enumerate(self.masses, start=1):
            if not (math.isfinite(m) and m > 0):
                raise InputError(f"mass m{j} = {m} kg: a mass must be positive and finite")
        occupant = self.occupant_mass
        if occupant is not None and not (math.isfinite(occupant) and occupant > 0):
            raise InputError(f"occupant_mass = {occupant} kg: it must be positive and finite")
        seen: set[tuple[int, int | None]] = set()
        for link in self.links:
            label = f"link {link.symbol!r}"
            for j in (link.a, link.b):
                if j is not None and not 1 <= j <= n:
                    raise InputError(f"{label} names mass {j}, but the body has masses 1..{n}")
            if link.b is not None and link.a == link.b:
                raise InputError(f"{label} links mass {link.a} to itself")
            if link.b is None and link.a == 1:
                raise InputError(
                    "link '1' would tie mass 1 to an immovable part; mass 1 is tied to the "
                    "base by the suspension (cs, ds) instead"
                )
            for what, value, unit in (("c", link.c, "N/m"), ("d", link.d, "N s/m")):
                if not (math.isfinite(value) and value >= 0):
                    raise InputError(
                        f"{label}: {what}{link.symbol} = {value} {unit}; expected a finite "
                        "value >= 0"
                    )
            key = (
                (min(link.a, link.b), max(link.a, link.b)) if link.b is not None else (link.a, None)
            )
            if key in seen:
                raise InputError(f"{label} is given twice")
            seen.add(key)
        # Every mass must be connected, through links, to mass 1 or to an immovable part;
        # otherwise it floats free and the system is singular (a zero eigenvalue).
        grounded = {1} | {lk.a for lk in self.links if lk.b is None}
        adjacency: dict[int, set[int]] = {j: set() for j in range(1, n + 1)}
        for lk in self.links:
            if lk.b is not None and (lk.c > 0 or lk.d > 0):
                adjacency[lk.a].add(lk.b)
                adjacency[lk.b].add(lk.a)
        for j in range(2, n + 1):
            if not adjacency[j] and not any(
                lk.a == j and lk.b is None and (lk.c > 0 or lk.d > 0) for lk in self.links
            ):
                raise InputError(f"mass m{j} is linked to nothing (no spring or damper)")
        reached, frontier = set(grounded), list(grounded)
        while frontier:
            j = frontier.pop()
            for k in adjacency[j] - reached:
                reached.add(k)
                frontier.append(k)
        loose = sorted(set(range(1, n + 1)) - reached)
        if loose:
            raise InputError(
                f"mass(es) {', '.join(f'm{j}' for j in loose)} are not connected to the seat or "
                "to an immovable part: the system is singular"
            )
        stiff_reach = self._stiffness_reach()
        unsprung = sorted(set(range(1, n + 1)) - stiff_reach)
        if unsprung:
            raise InputError(
                f"mass(es) {', '.join(f'm{j}' for j in unsprung)} have no stiffness path to the "
                "seat or an immovable part: the stiffness matrix is singular (a free drift mode)"
            )

    def _stiffness_reach(self) -> set[int]:
        grounded = {1} | {lk.a for lk in self.links if lk.b is None and lk.c > 0}
        adjacency: dict[int, set[int]] = {j: set() for j in range(1, self.n + 1)}
        for lk in self.links:
            if lk.b is not None and lk.c > 0:
                adjacency[lk.a].add(lk.b)
                adjacency[lk.b].add(lk.a)
        reached, frontier = set(grounded), list(grounded)
        while frontier:
            j = frontier.pop()
            for k in adjacency[j] - reached:
                reached.add(k)
                frontier.append(k)
        return reached

    @property
    def n(self) -> int:
        """Number of masses."""
        return len(self.masses)

    def matrices(self, cs: float, ds: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Inertia, damping and stiffness matrices M, D, C (eqs 3.2–3.6).

        Parameters
        ----------
        cs
            Suspension stiffness c_s, N/m (eq. 5.6: c_1 = c_s).
        ds
            Suspension damping d_s, N s/m (eq. 5.6: d_1 = d_s).

        Returns
        -------
        M, D, C
            n × n arrays in kg, N s/m and N/m.
        """
        n = self.n
        M = np.diag(np.asarray(self.masses, dtype=float))  # eq. (3.2)
        D = np.zeros((n, n))
        C = np.zeros((n, n))
        D[0, 0] += ds  # d_1 = d_s, eq. (5.6)
        C[0, 0] += cs  # c_1 = c_s
        for lk in self.links:
            a = lk.a - 1
            if lk.b is None:  # c_j, d_j: the immovable part, eqs (3.4), (3.6)
                D[a, a] += lk.d
                C[a, a] += lk.c
                continue
            b = lk.b - 1
            D[a, a] += lk.d
            D[b, b] += lk.d
            D[a, b] -= lk.d  # eq. (3.3): off-diagonals −d_jk
            D[b, a] -= lk.d
            C[a, a] += lk.c
            C[b, b] += lk.c
            C[a, b] -= lk.c  # eq. (3.5)
            C[b, a] -= lk.c
        return M, D, C

    def anchor_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damping of each mass's tie to an immovable part, c_j and d_j.

        Returns
        -------
        c, d
            Length-n arrays (N/m, N s/m); entry 0 (mass 1) is zero.
        """
        c = np.zeros(self.n)
        d = np.zeros(self.n)
        for lk in self.links:
            if lk.b is None:
                c[lk.a - 1] += lk.c
                d[lk.a - 1] += lk.d
        return c, d

    def parameters(self) -> dict[str, float]:
        """The body's values under the paper's symbols without the axis suffix.

        Returns
        -------
        dict
            ``m1..mn`` (kg), ``c12, d12, ...`` for pair links and ``c2, d2, ...`` for
            anchors (N/m, N s/m).
        """
        out = {f"m{j}": float(m) for j, m in enumerate(self.masses, start=1)}
        for lk in self.links:
            out[f"c{lk.symbol}"] = float(lk.c)
            out[f"d{lk.symbol}"] = float(lk.d)
        return out

    def scaled(self, occupant_mass: float) -> BodyModel:
        """The same body for another occupant mass (docs/science.md §1).

        m_2..m_n and the body's own stiffness and damping scale in proportion to the
        occupant mass, so the body's natural frequencies and damping ratios are kept;
        m_1 (the seat frame) and the suspension are left alone.

        Parameters
        ----------
        occupant_mass
            Total occupant mass, kg.
        """
        if self.occupant_mass is None:
            raise InputError(f"body {self.name!r} has no reference occupant mass to scale from")
        if not (math.isfinite(occupant_mass) and occupant_mass > 0):
            raise InputError(f"occupant mass {occupant_mass} kg must be positive")
        r = occupant_mass / self.occupant_mass
        masses = (self.masses[0], *(m * r for m in self.masses[1:]))
        links = tuple(Link(lk.a, lk.b, lk.c * r, lk.d * r) for lk in self.links)
        return replace(self, masses=masses, links=links, occupant_mass=float(occupant_mass))

    def natural_frequencies(self, cs: float, ds: float) -> np.ndarray:
        """Undamped natural frequencies of the body on its suspension, Hz (ascending).

        Parameters
        ----------
        cs : float
            Suspension stiffness, N/m.
        ds : float
            Suspension damping, N s/m (enters the damping matrix only, not the result).

        Returns
        -------
        numpy.ndarray
            Natural frequencies, Hz.
        """
        M, _, C = self.matrices(cs, ds)
        w2 = np.linalg.eigvals(np.linalg.solve(M, C)).real
        return np.sort(np.sqrt(np.clip(w2, 0.0, None))) / (2 * np.pi)


def seated_x_3dof(occupant_mass: float = 90.0) -> BodyModel:
    """The paper's horizontal 3-DOF seated occupant (Fig. 5, §5.1), project parameters.

    Topology as in the paper: m1 the seat upper frame; m2 the part of the body in
    contact with the back support, linked to m1 by c12, d12 (back cushion) and to the
    steering wheel by c2, d2 (hands); m3 the part not in contact with the back support
    (head and upper trunk), linked to m2 by c23, d23.

    The numbers are this project's own, illustrative, for a 90 kg occupant (docs/science.md
    §1; not from the literature): m1 = 30, m2 = 40, m3 = 15 kg; c12 = 25 kN/m,
    d12 = 500 N s/m; c23 = 8 kN/m, d23 = 200 N s/m; c2 = 2 kN/m, d2 = 150 N s/m. m2 + m3
    (55 kg) is the occupant's effective moving mass; the rest is carried by the feet
    and the floor. Other occupant masses scale m2, m3 and the body's c, d in proportion
    (natural frequencies kept), and leave m1 and the suspension alone.

    Parameters
    ----------
    occupant_mass
        Total occupant mass, kg (default 90 kg, the paper's Table 1).
    """
    body = BodyModel(
        masses=(30.0, 40.0, 15.0),
        links=(
            Link(1, 2, 25e3, 500.0),
            Link(2, 3, 8e3, 200.0),
            Link(2, None, 2e3, 150.0),
        ),
        axis="x",
        name="seated_x_3dof",
        mass_names=("seat frame", "trunk on the backrest", "head and upper trunk"),
        occupant_mass=90.0,
        note=(
            "Project's own illustrative parameters for a 90 kg occupant (docs/science.md §1), "
            "topology of the paper's Fig. 5; not from the literature."
        ),
    )
    return body if occupant_mass == 90.0 else body.scaled(occupant_mass)


def seated_z_4dof(occupant_mass: float = 75.4) -> BodyModel:
    """Vertical seated-body model with a seat frame below a published 4-DOF occupant.

    The occupant is the 4-DOF vertical model of Boileau and Rakheja (1998), "Whole-body
    vertical biodynamic response characteristics of the seated vehicle driver",
    International Journal of Industrial Ergonomics 22, 449–472: thighs and pelvis
    (12.78 kg), lower torso (8.62 kg), upper torso and chest (28.49 kg), head and neck
    (5.31 kg), in a chain; k = 90.0, 162.8, 183.0, 310.0 kN/m and c = 2064, 4585, 4750,
    400 N s/m from the seat upwards. Its reference occupant mass is 75.4 kg (the
    model's 55.2 kg of moving mass plus the legs and feet carried by the floor). Here
    the model's seat-contact spring sits on a suspended seat frame m1 = 20 kg (the
    project's own value) instead of on a rigid seat.

    Parameters
    ----------
    occupant_mass
        Total occupant mass, kg; other masses scale the occupant as in
        :meth:`BodyModel.scaled`.
    """
    body = BodyModel(
        masses=(20.0, 12.78, 8.62, 28.49, 5.31),
        links=(
            Link(1, 2, 90.0e3, 2064.0),
            Link(2, 3, 162.8e3, 4585.0),
            Link(3, 4, 183.0e3, 4750.0),
            Link(4, 5, 310.0e3, 400.0),
        ),
        axis="z",
        name="seated_z_4dof",
        mass_names=("seat frame", "thighs and pelvis", "lower torso", "upper torso", "head"),
        occupant_mass=75.4,
        note=(
            "Occupant: Boileau & Rakheja (1998) 4-DOF vertical model; seat frame 20 kg "
            "(project's value)."
        ),
    )
    return body if occupant_mass == 75.4 else body.scaled(occupant_mass)


PRESETS = {"seated_x_3dof": seated_x_3dof, "seated_z_4dof": seated_z_4dof}


def preset(name: str, occupant_mass: float | None = None) -> BodyModel:
    """A body preset by name, optionally scaled to an occupant mass.

    Parameters
    ----------
    name : str
        The preset, a key of :data:`PRESETS`.
    occupant_mass : float or None
        Total occupant mass, kg; None keeps the preset's reference mass.

    Returns
    -------
    BodyModel
    """
    if name not in PRESETS:
        raise InputError(f"unknown body preset {name!r}; expected one of {sorted(PRESETS)}")
    return PRESETS[name]() if occupant_mass is None else PRESETS[name](occupant_mass)


_BODY_FILE_KEYS = {
    "format",
    "name",
    "axis",
    "masses",
    "mass_names",
    "links",
    "occupant_mass",
    "note",
    "anchors",
    "units",
    "standard_errors",
    "provenance",
}


def load_body_file(path: str | os.PathLike[str], axis: str | None = None) -> BodyModel:
    """A body read from a body file (JSON), as ``workbench identify --install`` writes it.

    The format (``data/bodies/<name>.json``, written by
    :func:`workbench.identify.apparent_mass.install_body`) is one JSON object:
    ``axis`` (``"x"``, ``"y"`` or ``"z"``), ``masses`` (m_1..m_n in kg, m_1 the seat
    frame), ``links`` (a list of ``{"a": j, "b": k, "c": N/m, "d": N s/m}``; without
    ``b`` a link of mass a to an immovable part, c_j and d_j of eqs 3.4, 3.6), and
    optionally ``name``, ``mass_names``, ``occupant_mass`` (kg: the body then scales
    like a preset, :meth:`BodyModel.scaled`), ``note``, and, kept for the reader but not
    used here, ``format``, ``anchors`` (the frame the links to immovable parts hung on
    when the values were identified), ``units``, ``standard_errors`` and ``provenance``.

    Parameters
    ----------
    path
        The body file.
    axis
        If given, the axis the body must be for (a design's ``axis``).

    Raises
    ------
    InputError
        Naming the file and the key: a missing file, not JSON, an unknown or missing
        key, a value of the wrong kind, another axis than ``axis``, or a body that
        :class:`BodyModel` refuses.
    """
    path = Path(path)
    sec = Section(read_json(path, "body"), "", path, "key")
    sec.expect(_BODY_FILE_KEYS)
    body_axis = sec.get("axis", str, what=f"one of {list(AXES)}")
    if body_axis not in AXES:
        raise sec.error("axis", f"{body_axis!r}; expected one of {list(AXES)}")
    if axis is not None and body_axis != axis:
        raise sec.error("axis", f"the body is for axis {body_axis!r}, expected {axis!r}")
    masses = sec.numbers("masses", "kg")
    links = _body_links(sec)
    occupant = sec.get("occupant_mass", (*NUMBER, type(None)), None, what="a number in kg")
    names = sec.get("mass_names", list, [], what="a list of strings")
    if not all(isinstance(n, str) for n in names):
        raise sec.error("mass_names", "expected a list of strings")
    if names and len(names) != len(masses):
        raise sec.error("mass_names", f"{len(names)} names for {len(masses)} masses")
    name = sec.get("name", str, path.stem)
    note = sec.get("note", str, f"body file {path.name}")
    try:
        return BodyModel(
            masses=masses,
            links=links,
            axis=body_axis,
            name=name,
            mass_names=tuple(names),
            occupant_mass=None if occupant is None else float(occupant),
            note=note,
        )
    except InputError as err:
        raise InputError(str(err), str(path)) from None


def _body_links(sec: Section) -> tuple[Link, ...]:
    """The ``links`` of a body file: ``{a, b (optional), c, d}`` objects."""
    items = sec.get("links", list, what="a list of {a, b, c, d}")
    links = []
    for i, item in enumerate(items):
        link = Section(item, f"links[{i}]", sec.source, "key")
        link.expect(("a", "b", "c", "d"))
        a = link.get("a", int, what="a mass index (1-based)")
        b = link.get("b", (int, type(None)), None, what="a mass index (1-based), or none")
        c = link.get("c", NUMBER, 0.0, what="a number in N/m")
        d = link.get("d", NUMBER, 0.0, what="a number in N s/m")
        links.append(Link(a, b, c, d))
    return tuple(links)
