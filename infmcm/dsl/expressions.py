"""The expression tree of the modelling language.

An expression is an immutable tree of :class:`Expr` nodes. Arithmetic on nodes, numbers
and model components builds new nodes; comparisons build :class:`Relation` objects that
:class:`~infmcm.dsl.constraints.Constraint` turns into constraints. Nothing here is
evaluated: a backend (Pyomo, numpy) walks the tree later.

Every node knows the infinite parameters it depends on (:attr:`Expr.params`): a variable
over ``tau`` depends on ``tau``; ``integral(e, tau)`` no longer does; ``x(0)`` neither.
That set decides over which supports a constraint is enforced.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import ModelError


def _ordered_union(groups):
    """Union of parameter tuples, ordered by declaration (each parameter has ``_order``)."""
    seen = {}
    for group in groups:
        for p in group:
            seen[id(p)] = p
    return tuple(sorted(seen.values(), key=lambda p: p._order))


class Expr:
    """Base class of every node of the expression tree."""

    __slots__ = ()
    # Comparisons are overloaded to build relations, so identity is the hash.
    __hash__ = object.__hash__
    #: Precedence used when printing; higher binds tighter.
    _prec = 100

    # ------------------------------------------------------------------ structure
    @property
    def children(self) -> tuple:
        return ()

    @property
    def params(self) -> tuple:
        """The infinite parameters this expression depends on, in declaration order."""
        return _ordered_union(c.params for c in self.children)

    # ------------------------------------------------------------------ arithmetic
    def __add__(self, other):
        return Add.of(self, as_expr(other))

    def __radd__(self, other):
        return Add.of(as_expr(other), self)

    def __sub__(self, other):
        return Add.of(self, Neg.of(as_expr(other)))

    def __rsub__(self, other):
        return Add.of(as_expr(other), Neg.of(self))

    def __mul__(self, other):
        return Mul.of(self, as_expr(other))

    def __rmul__(self, other):
        return Mul.of(as_expr(other), self)

    def __truediv__(self, other):
        return Div.of(self, as_expr(other))

    def __rtruediv__(self, other):
        return Div.of(as_expr(other), self)

    def __pow__(self, other):
        return Pow.of(self, as_expr(other))

    def __rpow__(self, other):
        return Pow.of(as_expr(other), self)

    def __neg__(self):
        return Neg.of(self)

    def __pos__(self):
        return self

    # ------------------------------------------------------------------ relations
    def __eq__(self, other):
        return Relation(self, "==", as_expr(other))

    def __le__(self, other):
        return Relation(self, "<=", as_expr(other))

    def __ge__(self, other):
        return Relation(self, ">=", as_expr(other))

    def __lt__(self, other):
        raise ModelError(
            "strict inequality '<' in an infmcm expression: a nonlinear program cannot "
            "enforce it; write '<=' instead"
        )

    def __gt__(self, other):
        raise ModelError(
            "strict inequality '>' in an infmcm expression: a nonlinear program cannot "
            "enforce it; write '>=' instead"
        )

    def __bool__(self):
        raise ModelError(
            f"the truth value of the infmcm expression '{self}' is undefined: it is "
            "symbolic. A chained comparison 'lo <= e <= hi' must be written as "
            "Constraint((lo, e, hi)) or Constraint(e, lb=lo, ub=hi)"
        )

    def __float__(self):
        raise ModelError(
            f"the infmcm expression '{self}' has no numeric value: use infmcm's functions "
            "(infmcm.exp, infmcm.sin, ...) instead of math's, and read values from the "
            "solve results"
        )

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        from . import functions

        fn = functions.NUMPY_UFUNCS.get(ufunc.__name__)
        if method != "__call__" or fn is None or kwargs:
            raise ModelError(
                f"numpy function '{ufunc.__name__}' is not supported on infmcm "
                f"expressions; use one of infmcm.{', infmcm.'.join(functions.NAMES)}"
            )
        return fn(*inputs)

    def __array_function__(self, func, types, args, kwargs):
        # numpy functions that are not ufuncs (np.fft.fft, np.linalg.norm, np.sort, ...)
        raise ModelError(
            f"numpy function '{func.__name__}' is not supported on infmcm expressions; "
            "build the expression from arithmetic and infmcm's functions"
        )

    # ------------------------------------------------------------------ printing
    def __str__(self):
        from .printing import to_text

        return to_text(self)

    def __repr__(self):
        return f"<{type(self).__name__} {self}>"


def as_expr(value) -> Expr:
    """Turn a number or an expression into an :class:`Expr`, rejecting anything else."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, (bool, np.bool_)):
        raise ModelError(f"a boolean ({value}) cannot be used in an expression")
    if isinstance(value, numbers.Real):
        return Const(float(value))
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return Const(float(value))
    raise ModelError(
        f"cannot use {type(value).__name__} {value!r} in an infmcm expression: only "
        "numbers and infmcm components (parameters, variables, expressions) combine"
    )


class Const(Expr):
    """A real constant. NaN and infinities are rejected where they are written."""

    __slots__ = ("value",)

    @property
    def _prec(self):
        # a negative number prints with a leading minus: it binds like a negation, so that
        # (-3)^x keeps its parentheses
        return Neg._prec if self.value < 0 else Expr._prec

    def __init__(self, value: float):
        value = float(value)
        if not math.isfinite(value):
            raise ModelError(
                f"the constant {value} in an expression is not finite; NaN and infinite "
                "data have no meaning in a nonlinear program"
            )
        self.value = value

    @property
    def params(self):
        return ()


class Add(Expr):
    """A sum of two or more terms."""

    __slots__ = ("terms", "_params")
    _prec = 10

    def __init__(self, terms):
        self.terms = tuple(terms)
        self._params = None

    @classmethod
    def of(cls, a: Expr, b: Expr) -> Expr:
        if isinstance(a, Const) and a.value == 0.0:
            return b
        if isinstance(b, Const) and b.value == 0.0:
            return a
        if isinstance(a, Const) and isinstance(b, Const):
            return Const(a.value + b.value)
        terms = (a.terms if isinstance(a, Add) else (a,)) + (
            b.terms if isinstance(b, Add) else (b,)
        )
        return cls(terms)

    @property
    def children(self):
        return self.terms

    @property
    def params(self):
        if self._params is None:
            self._params = _ordered_union(t.params for t in self.terms)
        return self._params


class _Binary(Expr):
    __slots__ = ("left", "right", "_params")

    def __init__(self, left: Expr, right: Expr):
        self.left = left
        self.right = right
        self._params = None

    @property
    def children(self):
        return (self.left, self.right)

    @property
    def params(self):
        if self._params is None:
            self._params = _ordered_union((self.left.params, self.right.params))
        return self._params


class Mul(_Binary):
    """A product ``left * right``."""

    __slots__ = ()
    _prec = 20

    @classmethod
    def of(cls, a: Expr, b: Expr) -> Expr:
        if isinstance(a, Const) and isinstance(b, Const):
            return Const(a.value * b.value)
        if isinstance(a, Const) and a.value == 1.0:
            return b
        if isinstance(b, Const) and b.value == 1.0:
            return a
        return cls(a, b)


class Div(_Binary):
    """A quotient ``left / right``."""

    __slots__ = ()
    _prec = 20

    @classmethod
    def of(cls, a: Expr, b: Expr) -> Expr:
        if isinstance(b, Const) and b.value == 0.0:
            raise ModelError(f"division of '{a}' by the constant zero")
        if isinstance(a, Const) and isinstance(b, Const):
            return Const(a.value / b.value)
        if isinstance(b, Const) and b.value == 1.0:
            return a
        return cls(a, b)


class Pow(_Binary):
    """A power ``left ** right``."""

    __slots__ = ()
    _prec = 40

    @classmethod
    def of(cls, a: Expr, b: Expr) -> Expr:
        if isinstance(a, Const) and isinstance(b, Const):
            return Const(a.value**b.value)
        if isinstance(b, Const) and b.value == 1.0:
            return a
        return cls(a, b)


class Neg(Expr):
    """The negation ``-arg``."""

    __slots__ = ("arg",)
    _prec = 30

    def __init__(self, arg: Expr):
        self.arg = arg

    @classmethod
    def of(cls, a: Expr) -> Expr:
        if isinstance(a, Const):
            return Const(-a.value)
        if isinstance(a, Neg):
            return a.arg
        return cls(a)

    @property
    def children(self):
        return (self.arg,)

    @property
    def params(self):
        return self.arg.params


class Call(Expr):
    """An intrinsic function applied to arguments (see :mod:`infmcm.dsl.functions`)."""

    __slots__ = ("function", "args", "_params")

    def __init__(self, function, args):
        self.function = function
        self.args = tuple(args)
        self._params = None

    @property
    def children(self):
        return self.args

    @property
    def params(self):
        if self._params is None:
            self._params = _ordered_union(a.params for a in self.args)
        return self._params


class Relation:
    """``lhs (==|<=|>=) rhs``: what a comparison of expressions returns.

    A relation is not an expression; :class:`~infmcm.dsl.constraints.Constraint` takes it.
    """

    __slots__ = ("lhs", "op", "rhs")

    def __init__(self, lhs: Expr, op: str, rhs: Expr):
        self.lhs, self.op, self.rhs = lhs, op, rhs

    def __bool__(self):
        raise ModelError(
            f"the relation '{self}' has no truth value. A chained comparison "
            "'lo <= e <= hi' must be written as Constraint((lo, e, hi)) or "
            "Constraint(e, lb=lo, ub=hi)"
        )

    def __le__(self, other):
        raise ModelError(
            "a chained comparison 'lo <= e <= hi' cannot be expressed in Python; write "
            "Constraint((lo, e, hi)) or Constraint(e, lb=lo, ub=hi)"
        )

    __ge__ = __le__

    @property
    def params(self):
        return _ordered_union((self.lhs.params, self.rhs.params))

    def __str__(self):
        return f"{self.lhs} {self.op} {self.rhs}"

    __repr__ = __str__


def walk(expr: Expr):
    """Yield every node of ``expr`` once, parents before children (a DAG is walked once)."""
    seen = set()
    stack = [expr]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        yield node
        stack.extend(reversed(node.children))
