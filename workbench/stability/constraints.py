"""The margin rule as constraints of the Pareto NLP, with their exact Jacobians."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from workbench.callbacks import JacobianCallback
from workbench.stability.linearised import LinearisedLoop
from workbench.stability.sampled import MARGIN_BACKOFF, delayed_hold_derivative


class LoopMargins(JacobianCallback):
    """The margin constraints g(k) ≤ 0 of the NLP, with their exact Jacobian.

    Rows: for every plant scenario and every delay, ``min_damping + MARGIN_BACKOFF − ζ_KS``;
    then, with the abscissa rule (``margin`` not ``None``), ``α + margin +
    MARGIN_BACKOFF`` per scenario at the loop's own delay.

    Parameters
    ----------
    linear
        The linearised loop.
    delays
        The delays the damping rule is kept at, s (e.g. the declared delay and the
        declared delay plus ``extra_delay``).
    min_damping
        Least damping ratio ζ_min (–).
    margin
        Abscissa margin σ_min, 1/s, or ``None`` (rule off).
    name
        Name of the CasADi function.
    """

    def __init__(
        self,
        linear: LinearisedLoop,
        delays: list[float],
        min_damping: float,
        margin: float | None = None,
        name: str = "loop_margins",
    ) -> None:
        super().__init__()
        self.linear = linear
        self.delays = [float(d) for d in delays]
        self.min_damping = float(min_damping)
        self.margin = margin
        self.count = linear.count * (len(self.delays) + (1 if margin is not None else 0))
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.construct_callback(name, linear.n_gains, self.count)

    def _values(self, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.asarray(k, dtype=float).ravel()
        if self._cache is not None and np.array_equal(self._cache[0], k):
            return self._cache[1], self._cache[2]
        rows, jac = [], []
        if not np.all(np.isfinite(k)):
            val = np.full(self.count, math.inf)
            J = np.zeros((self.count, self.linear.n_gains))
        else:
            for j in range(self.linear.count):
                for d in self.delays:
                    z, g = self.linear.soft_damping(k, d, j)
                    rows.append(self.min_damping + MARGIN_BACKOFF - z)
                    jac.append(-g)
            if self.margin is not None:
                for j in range(self.linear.count):
                    a, g = self.linear.soft_abscissa(k, self.linear.delay, j)
                    rows.append(a + self.margin + MARGIN_BACKOFF)
                    jac.append(g)
            val, J = np.array(rows), np.array(jac)
        self._cache = (k.copy(), val, J)
        return val, J

    def output(self, k: np.ndarray) -> np.ndarray:
        """The constraint values (≤ 0 where the margins hold).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        """
        return self._values(k)[0]

    def jacobian(self, k: np.ndarray) -> np.ndarray:
        """Their derivatives by k (``count`` × 2).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        """
        return self._values(k)[1]

    def keeps(self, k: np.ndarray, tol: float = 0.0) -> bool:
        """Whether gains k keep every margin (each row ≤ ``tol``).

        Parameters
        ----------
        k
            Gains (k1, k2), N/m and N s/m.
        tol
            Largest constraint value still accepted (≥ 0 relaxes the rule).
        """
        return bool(np.all(self.output(k) <= tol))


class DesignLoopMargins(JacobianCallback):
    """The margin constraints of :class:`LoopMargins` as functions of the gains and of
    plant parameters varied with them, g(k, p_d) ≤ 0, with their exact Jacobian.

    For a front whose decision variables include the seat's own parameters
    (:mod:`workbench.design_space`): at each (k, p_d) the loop is linearised at the
    plant of p_d; the derivatives of the loop matrix by p_d come from the exact
    derivatives of the plant's A and B (CasADi) through the Fréchet derivative of the
    hold's matrix exponential, and enter the same eigenvalue perturbation as those by k.

    Parameters
    ----------
    loop
        The closed loop with a parametric plant (the loop the margins are read from).
    p0
        The plant parameters (:func:`workbench.plant.parameter_symbols` order).
    index
        Indices in p of the varied parameters p_d.
    delays, min_damping, margin
        As for :class:`LoopMargins`.
    name
        Name of the CasADi function.
    """

    def __init__(
        self,
        loop,
        p0: np.ndarray,
        index: tuple[int, ...],
        delays: list[float],
        min_damping: float,
        margin: float | None = None,
        name: str = "design_loop_margins",
    ) -> None:
        super().__init__()
        self.p0 = np.asarray(p0, dtype=float).ravel()
        self.index = tuple(int(i) for i in index)
        self.linear = LinearisedLoop(loop, self.p0[:, None])
        nc = loop.n_continuous
        xs, us = ca.SX.sym("x", nc), ca.SX.sym("u", loop.n_inputs)
        p = ca.SX.sym("p", loop.n_parameters)
        f = loop.rhs_function(parametric=True)(xs, us, p)
        A, B = ca.jacobian(f, xs), ca.jacobian(f, us)
        pd = p[list(self.index)]
        outs = [A, B]
        for j in range(len(self.index)):
            outs += [ca.jacobian(ca.vec(A), pd[j]), ca.jacobian(ca.vec(B), pd[j])]
        self._ab = ca.Function("AB_p", [xs, us, p], outs)
        self._x0 = loop.initial_state()[:nc]
        self._u0 = loop.rest_command()
        self.delays = [float(d) for d in delays]
        self.min_damping = float(min_damping)
        self.margin = margin
        self.count = len(self.delays) + (1 if margin is not None else 0)
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._at: tuple[np.ndarray, list] | None = None
        self.construct_callback(name, self.linear.n_gains + len(self.index), self.count)

    def _plant_at(self, pd: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Set the linearisation's plant to p_d; the derivatives (dA, dB) by each p_d."""
        if self._at is not None and np.array_equal(self._at[0], pd):
            return self._at[1]
        p = self.p0.copy()
        p[list(self.index)] = pd
        out = [np.array(v) for v in self._ab(self._x0, self._u0, p)]
        A, B = out[0], out[1]
        self.linear.set_plants([(A, B)])
        dirs = [
            (out[2 + 2 * j].reshape(A.shape, order="F"), out[3 + 2 * j].reshape(B.shape, order="F"))
            for j in range(len(self.index))
        ]
        self._at = (pd.copy(), dirs)
        return dirs

    def _extra(self, k: np.ndarray, delay: float, dirs: list) -> list[np.ndarray]:
        A, B = self.linear.plants[0]
        C, _ = self.linear.command(k)
        out = []
        for dA, dB in dirs:
            dPhi, dGl, dGe, m = delayed_hold_derivative(A, B, dA, dB, self.linear.period, delay)
            zero = (np.zeros_like(dPhi), np.zeros_like(dGl), None if dGe is None else 0 * dGe)
            lin = self.linear
            out.append(
                lin.feedback_matrix((dPhi, dGl, dGe, m), C, delay=delay)
                - lin.feedback_matrix((*zero, m), C, delay=delay)
            )
        return out

    def _values(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        theta = np.asarray(theta, dtype=float).ravel()
        if self._cache is not None and np.array_equal(self._cache[0], theta):
            return self._cache[1], self._cache[2]
        ng = self.linear.n_gains
        k, pd = theta[:ng], theta[ng:]
        if not np.all(np.isfinite(theta)):
            val, J = np.full(self.count, math.inf), np.zeros((self.count, theta.size))
        else:
            dirs = self._plant_at(pd)
            rows, jac = [], []
            for d in self.delays:
                z, g = self.linear.soft_damping(k, d, 0, extra=self._extra(k, d, dirs))
                rows.append(self.min_damping + MARGIN_BACKOFF - z)
                jac.append(-g)
            if self.margin is not None:
                d = self.linear.delay
                a, g = self.linear.soft_abscissa(k, d, 0, extra=self._extra(k, d, dirs))
                rows.append(a + self.margin + MARGIN_BACKOFF)
                jac.append(g)
            val, J = np.array(rows), np.array(jac)
        self._cache = (theta.copy(), val, J)
        return val, J

    def output(self, theta: np.ndarray) -> np.ndarray:
        """The constraint values (≤ 0 where the margins hold).

        Parameters
        ----------
        theta
            Gains (k1, k2) in N/m and N s/m, then the varied plant parameters p_d in their
            units.
        """
        return self._values(theta)[0]

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Their derivatives by (k, p_d) (``count`` × (2 + len(index))).

        Parameters
        ----------
        theta
            Gains (k1, k2) in N/m and N s/m, then the varied plant parameters p_d in their
            units.
        """
        return self._values(theta)[1]
