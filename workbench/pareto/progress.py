"""Progress inside a point of the front: Ipopt's iterations, the ε corrections, the start.

A point of a front can take minutes (several starts, each with its outer ε corrections,
each an NLP of tens of iterations, then the polish on the exact model). While it is
solved, :class:`PointProgress` says where it is at most every :data:`PROGRESS_INTERVAL_S`
(like the record fits, :mod:`workbench.identify.records.problem`): the point and its ε,
which start of how many, which ε correction with the NLP's ε, Ipopt's iteration and
objective, the exact evaluations so far. It is fed by :class:`IpoptIterations`, Ipopt's
``iteration_callback`` (it reads the iterates, never changes them: the numbers of a trace
are the same with it), and by the corrections loop
(:func:`workbench.pareto.corrections.corrected_point`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import casadi as ca

__all__ = ["PROGRESS_INTERVAL_S", "PointProgress", "IpoptIterations"]

#: At most this often (s) a progress line while a point is solved.
PROGRESS_INTERVAL_S = 10.0


class PointProgress:
    """Where the solve of a point is, said at most every ``interval`` seconds.

    Parameters
    ----------
    progress : callable
        Called with each progress line (stderr in the CLI).
    interval : float, optional
        Least time between two lines, s (default :data:`PROGRESS_INTERVAL_S`, read as the
        line is due).

    Attributes
    ----------
    label
        The system's label (empty: no trace running, nothing is said).
    of
        Points of the front.
    """

    def __init__(self, progress: Callable[[str], None], interval: float | None = None) -> None:
        self.progress = progress
        self.interval = interval
        self.label = ""
        self.of = 0
        self.begin(0, math.nan)

    def begin(self, no: int, eps: float) -> None:
        """A point's solve begins.

        Parameters
        ----------
        no : int
            Point number.
        eps : float
            Its travel bound ε, m (NaN: not yet known, No. 1).
        """
        self.no, self.eps = no, eps
        self.t0 = self._said = time.perf_counter()
        self.start, self.starts, self.correction, self.eps_nlp = 0, 0, 0, math.nan
        self.iteration, self.objective, self.evaluations = 0, math.nan, 0
        self.least_travel = False

    def at_start(self, j: int, count: int) -> None:
        """Start ``j`` (from 1) of ``count`` begins.

        Parameters
        ----------
        j : int
            The start, from 1.
        count : int
            Starts of this solve.
        """
        self.start, self.starts = j, count

    def at_correction(self, c: int, eps_nlp: float, least_travel: bool = False) -> None:
        """The NLP is solved for the ``c``-th time of a start (0: before any correction).

        Parameters
        ----------
        c : int
            ε corrections so far.
        eps_nlp : float
            The NLP's travel bound, m.
        least_travel : bool
            The NLP minimises the travel (No. 1; its objective is the travel over the
            limit), not TFE.
        """
        self.correction, self.eps_nlp, self.iteration = c, eps_nlp, 0
        self.least_travel = least_travel

    def at_iteration(self, objective: float) -> None:
        """Ipopt finished an iteration.

        Parameters
        ----------
        objective : float
            The NLP's objective there (TFE; relative travel for No. 1's least travel).
        """
        self.iteration += 1
        self.objective = objective
        self._tick()

    def at_evaluation(self) -> None:
        """An exact evaluation was made (a correction's check, the polish)."""
        self.evaluations += 1
        self._tick()

    def _tick(self) -> None:
        now = time.perf_counter()
        interval = PROGRESS_INTERVAL_S if self.interval is None else self.interval
        if not self.label or now - self._said < interval:
            return
        self._said = now
        eps = "" if math.isnan(self.eps) else f", ε {self.eps * 1e3:.2f} mm"
        nlp = "least travel" if self.least_travel else f"NLP ε {self.eps_nlp * 1e3:.3f} mm"
        self.progress(
            f"  {self.label} point {self.no}/{self.of}{eps}: start {self.start}/{self.starts}, "
            f"ε correction {self.correction} ({nlp}), Ipopt "
            f"iteration {self.iteration}, objective {self.objective:.6g}, "
            f"{self.evaluations} exact evaluations ({now - self.t0:.0f} s)"
        )


class IpoptIterations(ca.Callback):
    """Ipopt's ``iteration_callback``: each iteration's objective to a :class:`PointProgress`.

    Parameters
    ----------
    nlp : dict
        The NLP as given to ``casadi.nlpsol`` (``x``, ``g``, ``p``: the sizes).
    inside : PointProgress
        Where the iterations are counted.
    """

    def __init__(self, nlp: dict[str, Any], inside: PointProgress) -> None:
        ca.Callback.__init__(self)
        self.inside = inside
        nx, ng, npar = (nlp[k].numel() for k in ("x", "g", "p"))
        self._sizes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": npar}
        self.construct("ipopt_iterations", {})

    def get_n_in(self) -> int:
        """Ipopt's outputs, one input each."""
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        """One (0: go on)."""
        return 1

    def get_name_in(self, i: int) -> str:
        """Named as Ipopt's outputs.

        Parameters
        ----------
        i : int
            Input index.
        """
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        """``ret``.

        Parameters
        ----------
        i : int
            Output index.
        """
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        """Dense columns of Ipopt's output sizes.

        Parameters
        ----------
        i : int
            Input index.
        """
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg: Any) -> list[Any]:
        """Count the iteration; 0 (Ipopt goes on).

        Parameters
        ----------
        arg : list
            Ipopt's iterate (``x``, ``f``, ``g``, multipliers).
        """
        self.inside.at_iteration(float(arg[1]))
        return [ca.DM(0)]
