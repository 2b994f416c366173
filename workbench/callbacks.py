"""CasADi callbacks of numeric functions with an exact Jacobian (for Ipopt).

The Pareto and robust NLPs take some of their functions from outside CasADi's symbolic
graph: the stability abscissa (an eigenvalue problem in NumPy) and the simulation
metrics, whose value and Jacobian come from one compiled pass with forward
sensitivities. :class:`JacobianCallback` is the CasADi ``Callback`` protocol for such a
function of one dense column vector, x ↦ y, with its Jacobian ∂y/∂x as a second
callback (finite differences are never used). :class:`CachedCallback` is the common case
where value and Jacobian come from one evaluation: Ipopt asks for the objective, the
constraints, the gradient and the Jacobian at the same point one after the other, and
one evaluation serves all four.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

__all__ = ["JacobianCallback", "CachedCallback"]


class JacobianCallback(ca.Callback):
    """A numeric function y = f(x) of dense columns, with its exact Jacobian.

    Subclasses call ``super().__init__()`` first, set their own attributes, then call
    :meth:`construct_callback`, and implement :meth:`output` and :meth:`jacobian`.
    """

    def __init__(self) -> None:
        ca.Callback.__init__(self)
        self.n_in = self.n_out = 0
        self._jacobian_callback: _Jacobian | None = None

    def construct_callback(self, name: str, n_in: int, n_out: int) -> None:
        """Construct the CasADi function.

        Parameters
        ----------
        name
            Name of the CasADi function.
        n_in, n_out
            Sizes of the input column x and the output column y.
        """
        self.n_in, self.n_out = int(n_in), int(n_out)
        self.construct(name, {"enable_fd": False})

    def output(self, x: np.ndarray) -> np.ndarray:
        """y at x (length ``n_out``).

        Parameters
        ----------
        x
            Point of evaluation (length ``n_in``).
        """
        raise NotImplementedError

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂y/∂x at x (``n_out`` × ``n_in``).

        Parameters
        ----------
        x
            Point of evaluation (length ``n_in``).
        """
        raise NotImplementedError

    # -- the CasADi callback protocol -----------------------------------------------------
    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        """Dense column of ``n_in`` (CasADi callback protocol).

        Parameters
        ----------
        i
            Index of the input (CasADi callback protocol; one input).
        """
        return ca.Sparsity.dense(self.n_in, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        """Dense column of ``n_out`` (CasADi callback protocol).

        Parameters
        ----------
        i
            Index of the output (CasADi callback protocol; one output).
        """
        return ca.Sparsity.dense(self.n_out, 1)

    def eval(self, arg):
        """y = :meth:`output` at the input (CasADi callback protocol).

        Parameters
        ----------
        arg
            The inputs as CasADi passes them (one dense column).
        """
        x = np.asarray(arg[0], dtype=float).ravel()
        return [ca.DM(np.asarray(self.output(x), dtype=float).reshape(self.n_out, 1))]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name, inames, onames, opts):
        # CasADi keeps only a reference: the Python object must outlive the NLP.
        """The callback of ∂y/∂x (CasADi callback protocol).

        Parameters
        ----------
        name
            Name CasADi gives the Jacobian function.
        inames
            Names of its inputs (CasADi protocol; unused).
        onames
            Names of its outputs (CasADi protocol; unused).
        opts
            Options CasADi passes (unused).
        """
        self._jacobian_callback = _Jacobian(self, name)
        return self._jacobian_callback


class _Jacobian(ca.Callback):
    """(x, y) ↦ ∂y/∂x of a :class:`JacobianCallback` (CasADi's Jacobian signature)."""

    def __init__(self, parent: JacobianCallback, name: str) -> None:
        ca.Callback.__init__(self)
        self.parent = parent
        self.construct(name, {"enable_fd": False})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.parent.n_in if i == 0 else self.parent.n_out, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.parent.n_out, self.parent.n_in)

    def eval(self, arg):
        p = self.parent
        x = np.asarray(arg[0], dtype=float).ravel()
        return [ca.DM(np.asarray(p.jacobian(x), dtype=float).reshape(p.n_out, p.n_in))]


class CachedCallback(JacobianCallback):
    """y(x) and ∂y/∂x from one call of ``fn``, cached by x.

    Parameters
    ----------
    fn
        ``fn(x) -> (y, J)``: a CasADi function or any callable of a NumPy vector
        returning the value (``n_out``) and the Jacobian (``n_out`` × ``n_in``).
    n_in, n_out
        Sizes of x and y.
    name
        Name of the CasADi function.
    """

    def __init__(
        self,
        fn: Callable[[np.ndarray], tuple[object, object]],
        n_in: int,
        n_out: int,
        name: str = "cached",
    ) -> None:
        super().__init__()
        self.fn = fn
        self.calls = 0
        self._x: np.ndarray | None = None
        self._val: np.ndarray | None = None
        self._jac: np.ndarray | None = None
        self.construct_callback(name, n_in, n_out)

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """y and ∂y/∂x at x (one call of ``fn`` per new x).

        Parameters
        ----------
        x
            The input, length ``n_in``.

        Returns
        -------
        y, J
            Arrays of shape (``n_out``,) and (``n_out``, ``n_in``).
        """
        x = np.asarray(x, dtype=float).ravel()
        if self._x is None or not np.array_equal(x, self._x):
            val, jac = self.fn(x)
            self._val = np.asarray(val, dtype=float).reshape(self.n_out)
            self._jac = np.asarray(jac, dtype=float).reshape(self.n_out, self.n_in)
            self._x = x.copy()
            self.calls += 1
        return self._val, self._jac

    def output(self, x: np.ndarray) -> np.ndarray:
        """y at x, from the cache of :meth:`values`.

        Parameters
        ----------
        x
            Point of evaluation (length ``n_in``).
        """
        return self.values(x)[0]

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂y/∂x at x, from the cache of :meth:`values`.

        Parameters
        ----------
        x
            Point of evaluation (length ``n_in``).
        """
        return self.values(x)[1]
