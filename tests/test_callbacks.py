"""CasADi callbacks with supplied Jacobians: Ipopt solves through them, one call per point."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from workbench.callbacks import CachedCallback, JacobianCallback


def _rosenbrock(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residuals r = [10 (x2 − x1²), 1 − x1] (sum of squares: Rosenbrock) and dr/dx."""
    r = np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0]])
    J = np.array([[-20.0 * x[0], 10.0], [-1.0, 0.0]])
    return r, J


def test_ipopt_finds_rosenbrocks_minimum_through_a_cached_callback():
    """Rosenbrock's minimum is (1, 1) with value 0; the gradient comes from the callback."""
    cb = CachedCallback(_rosenbrock, 2, 2, "rosenbrock")
    x = ca.MX.sym("x", 2)
    r = cb(x)
    nlp = {"x": x, "f": ca.sumsqr(r)}
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    opts["ipopt.hessian_approximation"] = "limited-memory"
    solver = ca.nlpsol("s", "ipopt", nlp, opts)
    res = solver(x0=[-1.2, 1.0])  # the classical start
    assert solver.stats()["success"]
    np.testing.assert_allclose(np.array(res["x"]).ravel(), [1.0, 1.0], atol=1e-5)
    assert float(res["f"]) < 1e-10


def test_value_and_jacobian_come_from_one_call_per_point():
    cb = CachedCallback(_rosenbrock, 2, 2, "rosenbrock_count")
    x = ca.MX.sym("x", 2)
    both = ca.Function("both", [x], [cb(x), ca.jacobian(cb(x), x)])
    r, J = both([0.5, 2.0])
    assert cb.calls == 1  # the value and the Jacobian callback share one evaluation
    np.testing.assert_allclose(np.array(r).ravel(), [17.5, 0.5])
    np.testing.assert_allclose(np.array(J), [[-10.0, 10.0], [-1.0, 0.0]])
    both([0.5, 2.0])
    assert cb.calls == 1
    both([0.6, 2.0])
    assert cb.calls == 2


class _Quadratic(JacobianCallback):
    """y = A x with its Jacobian A, value and Jacobian computed separately."""

    def __init__(self, A: np.ndarray) -> None:
        super().__init__()
        self.A = np.asarray(A, dtype=float)
        self.construct_callback("quadratic", self.A.shape[1], self.A.shape[0])

    def output(self, x: np.ndarray) -> np.ndarray:
        return self.A @ x

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        return self.A


def test_jacobian_callback_sizes_and_derivative():
    A = np.array([[1.0, 2.0, 3.0], [0.0, -1.0, 4.0]])
    cb = _Quadratic(A)
    assert (cb.size1_in(0), cb.size1_out(0)) == (3, 2)
    x = ca.MX.sym("x", 3)
    jac = ca.Function("j", [x], [ca.jacobian(cb(x), x)])
    np.testing.assert_array_equal(np.array(jac([1.0, 1.0, 1.0])), A)
    np.testing.assert_array_equal(np.array(cb([1.0, 0.0, -1.0])).ravel(), [-2.0, -4.0])
    with pytest.raises(NotImplementedError):
        JacobianCallback.output(cb, np.zeros(3))
