"""Forward sensitivities of a closed-loop record: exact first derivatives in one pass.

The sensitivities S = ∂x/∂θ of the step state to the gains (and, for a parametric
loop, to chosen plant parameters) are propagated with the state by the step's exact
Jacobians, S⁺ = ∂f/∂x S + ∂f/∂θ (CasADi AD of the step), so the Pareto NLP gets exact
first derivatives at about three times the cost of one simulation.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["sensitivity_simulator"]


def sensitivity_simulator(
    step: ca.Function,
    n_state: int,
    n_inputs: int,
    n_parameters: int,
    n_samples: int,
    wrt: tuple[int, ...] = (),
    gains: bool = True,
    n_gains: int = 2,
) -> ca.Function:
    """A record's simulation with forward sensitivities, ``sens(x0, W, k[, p]) -> out``.

    Parameters
    ----------
    step
        The loop's step ``step(x, w0, w1, k[, p]) -> (x_next, out)``; its outputs' rows 1
        and 4 are the deflection q1 − qs (m) and the weighted seat acceleration (m/s²).
    n_state
        Length of the step state.
    n_inputs
        Rows of the step's input block (base motion, sampling flag, noise).
    n_parameters
        Length of the plant's parameter vector p, the step's fifth input; 0 for a step
        without it.
    n_samples
        Samples of the record.
    wrt
        Indices of p whose sensitivities follow those of the gains.
    gains
        Include the sensitivities to the gains (k1, k2; every controller parameter).
    n_gains
        Length of the controller's parameter vector k (2 for eq. 4.14).

    Returns
    -------
    casadi.Function
        Rows: the deflection, the weighted seat acceleration, then per variable (k1, k2,
        p[wrt[0]], …) its two derivative rows; one column per sample. Not compiled:
        callers compose it with their reductions and compile the whole.
    """
    parametric = n_parameters > 0
    ncol = (n_gains if gains else 0) + len(wrt)
    x = ca.SX.sym("state", n_state)
    S = ca.SX.sym("S", n_state, ncol)
    w0 = ca.SX.sym("w0", n_inputs)
    w1 = ca.SX.sym("w1", n_inputs)
    k = ca.SX.sym("k", n_gains)
    p = [ca.SX.sym("p", n_parameters)] if parametric else []
    xn, out = step(x, w0, w1, k, *p)
    sel = ca.vertcat(out[1], out[4])  # deflection, weighted seat acceleration
    vars_ = ([k] if gains else []) + ([p[0][list(wrt)]] if wrt else [])
    theta = ca.vertcat(*vars_)
    Sn = ca.jacobian(xn, x) @ S + ca.jacobian(xn, theta)
    dsel = ca.jacobian(sel, x) @ S + ca.jacobian(sel, theta)
    sens_step = ca.Function(
        "sens_step",
        [ca.vertcat(x, ca.vec(S)), w0, w1, k, *p],
        [ca.vertcat(xn, ca.vec(Sn)), ca.vertcat(sel, *[dsel[:, j] for j in range(ncol)])],
    )
    acc = sens_step.mapaccum("sens", n_samples, [0], [0])
    X = ca.MX.sym("state", n_state * (1 + ncol))
    W = ca.MX.sym("W", n_inputs, n_samples + 1)
    kk = ca.MX.sym("k", n_gains)
    pp = [ca.MX.sym("p", n_parameters)] if parametric else []
    reps = [ca.repmat(v, 1, n_samples) for v in (kk, *pp)]
    _, rows = acc(X, W[:, :n_samples], W[:, 1:], *reps)
    names = ["state", "W", "k"] + (["p"] if parametric else [])
    return ca.Function("closed_loop_sens", [X, W, kk, *pp], [rows], names, ["out"])
