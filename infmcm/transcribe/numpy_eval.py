"""Vectorised numpy evaluation of DSL expressions on a grid of supports.

Each infinite parameter owns one array axis; an expression evaluates to an array with
length 1 on the axes it does not depend on, so broadcasting does the bookkeeping.
Measures become weighted sums along their axis. Used for results (``res.value(expr)``),
for validation on grids and sample sets other than the optimiser's, and by any code
that needs a model quantity evaluated independently of Pyomo.

atan2, erf and the normal CDF are numpy's arctan2 and scipy.special's erf and ndtr:
exact to rounding, like the compiled functions of the Pyomo backend.
"""

from __future__ import annotations

import numpy as np

from ..dsl import functions
from ..dsl.expressions import Add, Call, Const, Div, Expr, Mul, Neg, Pow
from ..dsl.measures import Integral, Measure
from ..dsl.parameters import InfiniteParameter, Parameter, RandomComponent, RandomParameter
from ..dsl.variables import Deriv, InfiniteVar, PointEval, Var
from ..errors import ModelError

#: name -> vectorised implementation, the same ones the DSL functions use on arrays.
FUNCTIONS = {name: f.numpy for name, f in functions.ALL.items()}


def deriv_key(d: Deriv):
    return (id(d.variable), tuple(id(p) for p in d.wrt))


class Grid:
    """Supports of the infinite parameters: points and weights, one axis each.

    ``points[p]`` is (N,) for an interval parameter, (M, d) for a random one;
    ``weights[p]`` (N,) or (M,) are its quadrature or sample weights; ``end_weights[p]``
    an interval parameter's trapezoid on its element ends (``integral(...,
    nodes="ends")``), where known.
    """

    def __init__(self, parameters, points, weights, end_weights=None):
        self.parameters = list(parameters)
        self.axis = {id(p): i for i, p in enumerate(self.parameters)}
        self.points = {id(p): np.asarray(points[p], dtype=float) for p in self.parameters}
        self.weights = {id(p): np.asarray(weights[p], dtype=float) for p in self.parameters}
        self.end_weights = {id(p): np.asarray(w, dtype=float) for p, w in (end_weights or {}).items()}
        self.ndim = len(self.parameters)

    def weights_of(self, measure) -> np.ndarray:
        """The weights ``measure`` sums with on its parameter's axis."""
        p = measure.parameter
        if isinstance(measure, Integral) and measure.nodes == "ends":
            if id(p) not in self.end_weights:
                raise ModelError(f"no element-end weights for '{measure}' on this grid")
            return self.end_weights[id(p)]
        return self.weights[id(p)]

    def size(self, p) -> int:
        return self.points[id(p)].shape[0]

    def along(self, p, values) -> np.ndarray:
        shape = [1] * self.ndim
        shape[self.axis[id(p)]] = -1
        return np.asarray(values, dtype=float).reshape(shape)

    def place(self, params, array) -> np.ndarray:
        """Put an array indexed in ``params`` order onto the grid's axes."""
        arr = np.asarray(array, dtype=float)
        axes = [self.axis[id(p)] for p in params]
        order = np.argsort(axes)
        arr = np.transpose(arr, order) if arr.ndim > 1 else arr
        shape = [1] * self.ndim
        for p in params:
            shape[self.axis[id(p)]] = self.size(p)
        return arr.reshape(shape)

    def index_of(self, p, value) -> int:
        pts = self.points[id(p)]
        i = int(np.argmin(np.abs(pts - value)))
        if abs(pts[i] - value) > 1e-9 * max(1.0, abs(value)):
            raise ModelError(f"{p.label} = {value} is not a point of the evaluation grid")
        return i


class NumpyEvaluator:
    """Evaluates expressions given variable values on a :class:`Grid`.

    ``values`` maps Var/Parameter -> float, InfiniteVar -> array in the variable's
    parameter order, and :func:`deriv_key` of a derivative -> array likewise.
    """

    def __init__(self, grid: Grid, values: dict, derivs: dict | None = None):
        self.grid = grid
        self.values = {id(k): v for k, v in values.items()}
        self.derivs = dict(derivs or {})
        self.cache = {}

    def __call__(self, expr: Expr) -> np.ndarray:
        return self.eval(expr)

    def squeeze(self, expr: Expr, array: np.ndarray) -> np.ndarray:
        """The value as an array indexed by ``expr.params`` in order."""
        full = np.broadcast_to(array, [self.grid.size(p) if any(p is q for q in expr.params) else 1 for p in self.grid.parameters])
        axes = [self.grid.axis[id(p)] for p in expr.params]
        keep = np.squeeze(full, axis=tuple(i for i in range(self.grid.ndim) if i not in axes))
        if len(axes) > 1:
            keep = np.transpose(keep, np.argsort(np.argsort(axes)))
        return np.array(keep)

    def eval(self, node):
        hit = self.cache.get(id(node))
        if hit is None:
            hit = self._eval(node)
            self.cache[id(node)] = hit
        return hit

    def _eval(self, node):
        g = self.grid
        if isinstance(node, Const):
            return np.asarray(node.value).reshape([1] * g.ndim)
        if isinstance(node, Add):
            out = self.eval(node.terms[0])
            for t in node.terms[1:]:
                out = out + self.eval(t)
            return out
        if isinstance(node, Mul):
            return self.eval(node.left) * self.eval(node.right)
        if isinstance(node, Div):
            return self.eval(node.left) / self.eval(node.right)
        if isinstance(node, Pow):
            return self.eval(node.left) ** self.eval(node.right)
        if isinstance(node, Neg):
            return -self.eval(node.arg)
        if isinstance(node, Call):
            return FUNCTIONS[node.function.name](*(self.eval(a) for a in node.args))
        if isinstance(node, InfiniteParameter):
            return g.along(node, g.points[id(node)])
        if isinstance(node, RandomComponent):
            return g.along(node.parameter, g.points[id(node.parameter)][:, node.index])
        if isinstance(node, RandomParameter):
            if node.dim != 1:
                raise ModelError(f"use the components of the random parameter '{node.label}'")
            return g.along(node, g.points[id(node)][:, 0])
        if isinstance(node, (Var, Parameter)):
            v = self.values.get(id(node))
            if v is None and isinstance(node, Parameter):
                v = node.value
            if v is None:
                raise ModelError(f"no value for '{node.label}' in this evaluation")
            return np.asarray(float(v)).reshape([1] * g.ndim)
        if isinstance(node, InfiniteVar):
            v = self.values.get(id(node))
            if v is None:
                raise ModelError(f"no values for '{node.label}' in this evaluation")
            return g.place(node.parameters, v)
        if isinstance(node, Deriv):
            v = self.derivs.get(deriv_key(node))
            if v is None:
                raise ModelError(f"no values for '{node}' in this evaluation")
            return g.place(node.variable.parameters, v)
        if isinstance(node, PointEval):
            arr = self.eval(node.target)
            for p, value in node.point.items():
                ax = g.axis[id(p)]
                if arr.shape[ax] > 1:
                    arr = np.take(arr, [g.index_of(p, value)], axis=ax)
            return arr
        if isinstance(node, Measure):
            p = node.parameter
            ax = g.axis[id(p)]
            body = self.eval(node.body)
            w = g.along(p, g.weights_of(node))
            return np.sum(body * w, axis=ax, keepdims=True)
        raise ModelError(f"cannot evaluate {type(node).__name__} with numpy")


__all__ = ["FUNCTIONS", "Grid", "Integral", "NumpyEvaluator", "deriv_key"]
