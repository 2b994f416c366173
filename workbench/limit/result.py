"""One point of the limit of performance: ε, TFE, travel, status, kind; a segment's free start."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["LimitPoint", "FreeStart", "STATUSES", "KINDS"]

#: The statuses of a point: solved, an ε the force range cannot hold, a solver failure.
STATUSES = ("optimal", "infeasible", "failed")
#: ``bound``: a convex problem whose optimum no causal controller can beat on the window;
#: ``estimate``: a local optimum of a non-convex problem (not a bound).
KINDS = ("bound", "estimate")

Status = Literal["optimal", "infeasible", "failed"]


@dataclass
class LimitPoint:
    """The limit at one travel limit ε on a window.

    Attributes
    ----------
    epsilon
        The travel limit ε, m: |q1 − qs| ≤ ε on every evaluated sample.
    tfe
        The least TFE (–), or ``None`` unless ``status`` is ``optimal``.
    travel
        Max |q1 − qs| of the optimum over the evaluated samples, m (``None`` likewise).
    status
        ``optimal``, ``infeasible`` or ``failed``.
    kind
        ``bound`` or ``estimate``.
    solver
        Which route solved it, e.g. ``cvxpy-clarabel``, ``ipopt-collocation``.
    seconds
        Wall time of the solve, s.
    commands
        The optimal commands u_0 … u_{K−1} (the element input's unit), or ``None``.
    message
        The solver's own status text.
    """

    epsilon: float
    tfe: float | None
    travel: float | None
    status: Status
    kind: str
    solver: str
    seconds: float = 0.0
    commands: np.ndarray | None = field(default=None, repr=False)
    message: str = ""

    def to_json(self, point: int) -> dict[str, Any]:
        """The keys of ``workbench limit --json``: ε and travel in m.

        Parameters
        ----------
        point
            The point's number on its front (1: least ε).
        """
        return {
            "point": int(point),
            "epsilon": float(self.epsilon),
            "tfe": None if self.tfe is None else float(self.tfe),
            "travel": None if self.travel is None else float(self.travel),
            "status": self.status,
            "kind": self.kind,
        }


@dataclass(frozen=True)
class FreeStart:
    """The start of a segment whose initial state is free (:mod:`workbench.limit.segments`).

    Attributes
    ----------
    z0
        (nz,) the plant's (and element's) state at the segment's first sample.
    xf0
        (order,) the weighting filter's state there.
    pre
        The inputs of the plant samples that act before the segment's first command: one
        per early slot, then one per late slot (:attr:`LinearLimit.pre_slots`), in the
        input's unit.
    """

    z0: np.ndarray
    xf0: np.ndarray
    pre: np.ndarray
