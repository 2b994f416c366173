"""The robust front's scenarios, points and front (:mod:`workbench.robust`).

The scenarios are occupant masses of the design's body preset (its own scaling,
docs/science.md §1); a :class:`RobustPoint` holds the shared gains and every scenario's
exact numbers, a :class:`RobustFront` the points and how they were traced.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import pandas as pd

from workbench.body import PRESETS
from workbench.errors import InputError
from workbench.jsonsafe import json_safe, json_text
from workbench.outputs import write_csv, write_text
from workbench.studies import Design

__all__ = ["RobustPoint", "RobustFront", "parse_robust", "scenario_designs"]


def parse_robust(text: str) -> tuple[float, ...]:
    """The occupant masses of ``--robust masses=55,75,90,110``.

    Parameters
    ----------
    text
        ``masses=M1,M2,…`` with the masses in kg.

    Returns
    -------
    tuple of float
        The masses, kg, in the given order.

    Raises
    ------
    InputError
        For another key, a value that is not a positive number, or a repeated mass.

    Examples
    --------
    >>> parse_robust("masses=55,90")
    (55.0, 90.0)
    """
    key, _, values = text.partition("=")
    expected = "expected masses=M1,M2,... (occupant masses in kg)"
    if key.strip() != "masses" or not values.strip():
        raise InputError(f"--robust {text!r}: {expected}")
    try:
        masses = tuple(float(v) for v in values.split(","))
    except ValueError:
        raise InputError(f"--robust {text!r}: {expected}") from None
    bad = [m for m in masses if not (math.isfinite(m) and m > 0)]
    if bad:
        raise InputError(f"--robust {text!r}: mass {bad[0]} kg is impossible; expected > 0 kg")
    if len(set(masses)) != len(masses):
        raise InputError(f"--robust {text!r}: a mass appears twice")
    return masses


def scenario_designs(design: Design, masses: tuple[float, ...]) -> list[Design]:
    """The design with its body preset scaled to each occupant mass (docs/science.md §1).

    Parameters
    ----------
    design
        The design; its ``[body]`` must be a preset.
    masses
        Occupant masses, kg.

    Returns
    -------
    list of Design
        One design per mass; the base motion is shared (the input does not change).
    """
    if design.body.preset is None:
        raise InputError(
            "--robust masses=… scales the body preset; the design's [body] has explicit "
            "masses (give [body] preset = ...)",
            str(design.path),
        )
    make = PRESETS[design.body.preset]
    motion = design.base_motion()
    return [
        replace(design, body=replace(design.body, model=make(float(m))), _motion=motion)
        for m in masses
    ]


@dataclass(frozen=True)
class RobustPoint:
    """One point of the robust front (gains N/m and N s/m, lengths m).

    Attributes
    ----------
    point
        Point number, 1 (least worst-case travel; the least objective there) to N
        (least objective at the limit).
    k1, k2
        The gains, the same for every scenario.
    objective
        Worst (or mean) exact TFE over the scenarios.
    travel
        Worst exact maximum travel over the scenarios.
    tfe, travels, abscissas
        Per scenario: exact TFE, maximum travel, loop abscissa (1/s).
    status
        ``"optimal"``, ``"infeasible"`` (an anchor: no start met ε and the margin in
        every scenario) or ``"failed"`` (an anchor failed: no ε range). An ε-point that
        no start improves on reports the previous point again (its worst travel is
        within this ε too).
    epsilon
        The travel bound ε, m.
    nlp_iterations, seconds
        Ipopt iterations over all starts and corrections, and wall time.
    parameters
        Every decision variable by name (``k1``, ``k2`` for eq. 4.14; another
        controller structure's parameters, ``k1``, ``k2`` then NaN).
    """

    point: int
    k1: float
    k2: float
    objective: float
    travel: float
    tfe: tuple[float, ...]
    travels: tuple[float, ...]
    abscissas: tuple[float, ...]
    status: str
    epsilon: float
    nlp_iterations: int = 0
    seconds: float = 0.0
    parameters: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Plain dict, NaN as ``None`` (:func:`workbench.jsonsafe.json_safe`)."""
        return json_safe(asdict(self))

    @classmethod
    def of(
        cls,
        no: int,
        eps: float,
        ans: Any,
        iters: int,
        seconds: float,
        names: tuple[str, ...] = ("k1", "k2"),
    ) -> RobustPoint:
        """The point of a robust answer (``"infeasible"`` without one).

        Parameters
        ----------
        no : int
            Point number.
        eps : float
            The travel bound ε, m.
        ans : object or None
            The exact answer of every scenario (its ``k``, ``evaluations``,
            ``objective``, ``travel``), or ``None``.
        iters : int
            Ipopt iterations over all starts and corrections.
        seconds : float
            Wall time, s.
        names : tuple of str
            The decision variables' names, in the order of the answer's ``k``.

        Returns
        -------
        RobustPoint
            The point.
        """
        if ans is None:
            nan = math.nan
            return cls(no, nan, nan, nan, nan, (), (), (), "infeasible", eps, iters, seconds)
        evs = ans.evaluations
        default = tuple(names) == ("k1", "k2")
        return cls(
            no,
            ans.k[0] if default else math.nan,
            ans.k[1] if default else math.nan,
            ans.objective,
            ans.travel,
            tuple(e.tfe for e in evs),
            tuple(e.travel for e in evs),
            tuple(e.abscissa for e in evs),
            "optimal",
            eps,
            iters,
            seconds,
            dict(zip(names, (float(v) for v in ans.k), strict=True)),
        )


@dataclass(frozen=True)
class RobustFront:
    """A robust front over occupant scenarios.

    Attributes
    ----------
    design, system
        What it was traced for.
    objective
        ``"worst"`` or ``"mean"`` TFE over the scenarios.
    masses
        The scenarios' occupant masses, kg.
    points
        The points, No. 1 to N.
    travel_limit
        The design's travel limit, m.
    margin
        The margin rule kept in every scenario: ``min_damping``, ``extra_delay`` (s) and
        the abscissa ``margin`` (1/s, or ``None``).
    seconds
        Wall time, s.
    """

    design: str
    system: str
    objective: str
    masses: tuple[float, ...]
    points: tuple[RobustPoint, ...]
    travel_limit: float
    margin: dict[str, float | None]
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The front as one JSON object."""
        return {
            "design": self.design,
            "system": self.system,
            "robust": {"masses": list(self.masses), "objective": self.objective},
            "travel_limit": self.travel_limit,
            "margin": self.margin,
            "seconds": self.seconds,
            "points": [p.to_json() for p in self.points],
        }

    def to_frame(self) -> pd.DataFrame:
        """One row per point and scenario: the shared gains, that scenario's metrics."""
        rows = []
        for p in self.points:
            for j, m in enumerate(self.masses):
                rows.append(
                    {
                        "point": p.point,
                        "occupant_mass": m,
                        "k1": p.k1,
                        "k2": p.k2,
                        "tfe": p.tfe[j] if p.tfe else math.nan,
                        "travel": p.travels[j] if p.travels else math.nan,
                        "abscissa": p.abscissas[j] if p.abscissas else math.nan,
                        "objective": p.objective,
                        "worst_travel": p.travel,
                        "status": p.status,
                        "epsilon": p.epsilon,
                    }
                )
        return pd.DataFrame(rows)

    def write(self, out: str | Path) -> Path:
        """Write ``robust_front_<system>.csv`` and ``.json`` to ``out``; returns the JSON.

        Parameters
        ----------
        out : str or Path
            Output folder.
        """
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_csv(self.to_frame(), out / f"robust_front_{self.system}.csv")
        path = out / f"robust_front_{self.system}.json"
        write_text(path, json_text(self.to_json()) + "\n")
        return path
