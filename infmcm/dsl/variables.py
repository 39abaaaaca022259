"""Decision variables, point evaluations and derivatives.

* :class:`Var`: a finite decision (a number), e.g. the final time ``tf``.
* :class:`InfiniteVar`: a function of one or more infinite parameters, e.g. ``x(tau)``
  or a recourse ``y(tau, w)``; transcribed to one Pyomo variable per support point.
* ``x(0)`` (:class:`PointEval`): the variable at a point of its interval parameter.
* ``deriv(x, tau)`` (:class:`Deriv`): d x / d tau, transcribed by Pyomo.DAE.

Start values are numbers, callables of the variable's parameters (interval parameters
pass a float, random parameters their point as an array), or anything with an
``__infmcm_start__(var)`` method returning such a callable (solve results have one).
"""

from __future__ import annotations

import math
import numbers

from ..errors import ModelError
from .components import Component
from .expressions import Expr
from .parameters import InfiniteParameter, RandomParameter


def _check_bounds(label, bounds):
    if bounds is None:
        return (None, None)
    try:
        lb, ub = bounds
    except (TypeError, ValueError):
        raise ModelError(f"bounds of '{label}' must be a pair (lb, ub), got {bounds!r}") from None
    out = []
    for name, b in (("lower", lb), ("upper", ub)):
        if b is None:
            out.append(None)
            continue
        if isinstance(b, bool) or not isinstance(b, numbers.Real) or math.isnan(b):
            raise ModelError(f"{name} bound of '{label}' is {b!r}; give a number or None")
        out.append(None if math.isinf(b) else float(b))
        if math.isinf(b) and (b > 0) == (name == "lower"):
            raise ModelError(
                f"{name} bound of '{label}' is {b}; no value can satisfy it"
            )
    if out[0] is not None and out[1] is not None and out[0] > out[1]:
        raise ModelError(
            f"bounds of '{label}' are reversed: lb = {out[0]} > ub = {out[1]}; swap them"
        )
    return tuple(out)


def _check_start(label, start):
    if start is None or callable(start) or hasattr(start, "__infmcm_start__"):
        return start
    if isinstance(start, bool) or not isinstance(start, numbers.Real) or not math.isfinite(start):
        raise ModelError(
            f"start of '{label}' is {start!r}; give a finite number, a function of the "
            "variable's parameters, or a previous result"
        )
    return float(start)


class _VarBase(Component, Expr):
    def __init__(self, bounds, start):
        Component.__init__(self)
        self._bounds = bounds
        self._start = start
        # Checked when the model names the variable (_attach), so that errors name it.
        self.bounds = (None, None)
        self.start = None

    def _attach(self, model, name):
        super()._attach(model, name)
        self.bounds = _check_bounds(name, self._bounds)
        self.start = _check_start(name, self._start)


class Var(_VarBase):
    """A finite decision variable ``lb <= v <= ub`` (either bound may be None)."""

    kind = "variable"

    def __init__(self, bounds=None, start=None):
        super().__init__(bounds, start)

    @property
    def params(self):
        return ()


class InfiniteVar(_VarBase):
    """A variable that is a function of the given infinite parameters.

    ``InfiniteVar(m.tau, bounds=(-1, 1), start=0.0)``; ``InfiniteVar(m.tau, m.w)`` for a
    variable that may differ per time point and per sample of ``w``.

    ``piecewise="constant"`` makes the variable constant on each finite element of its
    interval parameters (a zero-order-hold control): under collocation Pyomo.DAE's
    ``reduce_collocation_points`` ties its collocation values together; finite
    differences have one value per element already. Controls that may change at every
    collocation point let the optimiser exploit the discretisation of stiff dynamics.
    """

    kind = "infinite variable"

    def __init__(self, *parameters, bounds=None, start=None, piecewise=None):
        super().__init__(bounds, start)
        if piecewise not in (None, "constant"):
            raise ModelError(
                f"InfiniteVar piecewise={piecewise!r}: give None (a value per support point) "
                "or 'constant' (one value per finite element, a zero-order-hold control)"
            )
        self.piecewise = piecewise
        if not parameters:
            raise ModelError(
                "InfiniteVar needs at least one infinite parameter, e.g. "
                "InfiniteVar(m.tau); a variable without one is a Var"
            )
        for p in parameters:
            if not isinstance(p, (InfiniteParameter, RandomParameter)):
                raise ModelError(
                    f"InfiniteVar depends on {p!r}, which is not an InfiniteParameter or "
                    "a RandomParameter"
                )
        if len({id(p) for p in parameters}) != len(parameters):
            raise ModelError("InfiniteVar lists the same parameter twice")
        self.parameters = tuple(parameters)

    @property
    def params(self):
        return tuple(sorted(self.parameters, key=lambda p: p._order))

    def __call__(self, *point) -> "PointEval":
        return PointEval(self, self.parameters, point)


class PointEval(Expr):
    """An infinite variable (or derivative) at fixed values of some of its parameters.

    ``point`` maps interval parameters to numbers in their domain; the others stay free.
    """

    __slots__ = ("target", "point")

    def __init__(self, target, parameters, args):
        label = getattr(target, "label", str(target))
        if len(args) != len(parameters):
            names = ", ".join(p.label for p in parameters)
            raise ModelError(
                f"'{label}' depends on ({names}); give one value per parameter (the "
                "parameter itself to leave it free)"
            )
        point = {}
        for p, a in zip(parameters, args):
            if a is p:
                continue
            if isinstance(p, RandomParameter):
                raise ModelError(
                    f"'{label}' cannot be evaluated at a fixed value of the random "
                    f"parameter '{p.label}'; pass the parameter itself"
                )
            if isinstance(a, bool) or not isinstance(a, numbers.Real) or not math.isfinite(a):
                raise ModelError(
                    f"'{label}' evaluated at {a!r}: give a number in {p.domain} for "
                    f"'{p.label}' or the parameter itself"
                )
            if float(a) not in p.domain:
                raise ModelError(
                    f"'{label}' evaluated at {p.label} = {a}, outside its domain {p.domain}"
                )
            point[p] = float(a)
        if not point:
            raise ModelError(f"'{label}' called with every parameter left free; use '{label}' itself")
        self.target = target
        self.point = point

    @property
    def children(self):
        return (self.target,)

    @property
    def params(self):
        return tuple(p for p in self.target.params if p not in self.point)


class Deriv(Expr):
    """The derivative ``d target / d parameter`` of an infinite variable (or derivative)."""

    __slots__ = ("target", "parameter")

    def __init__(self, target, parameter):
        label = getattr(target, "label", str(target))
        if isinstance(target, Var):
            raise ModelError(
                f"deriv of the finite variable '{label}': it does not depend on "
                f"'{getattr(parameter, 'label', parameter)}'; only InfiniteVar has derivatives"
            )
        if not isinstance(target, (InfiniteVar, Deriv)):
            raise ModelError(
                f"deriv takes an InfiniteVar (or a deriv of one), got '{target}'; to "
                "differentiate an expression, introduce a variable equal to it"
            )
        if not isinstance(parameter, InfiniteParameter):
            raise ModelError(
                f"deriv of '{label}' with respect to {getattr(parameter, 'label', parameter)!r}: "
                "derivatives are taken with respect to an InfiniteParameter on an interval"
            )
        if not any(parameter is p for p in target.params):
            raise ModelError(
                f"deriv of '{label}' with respect to '{parameter.label}', which '{label}' "
                "does not depend on"
            )
        self.target = target
        self.parameter = parameter

    @property
    def variable(self) -> InfiniteVar:
        t = self.target
        while isinstance(t, Deriv):
            t = t.target
        return t

    @property
    def wrt(self) -> tuple:
        """The parameters differentiated against, innermost first."""
        out, t = [self.parameter], self.target
        while isinstance(t, Deriv):
            out.append(t.parameter)
            t = t.target
        return tuple(reversed(out))

    @property
    def children(self):
        return (self.target,)

    @property
    def params(self):
        return self.target.params

    @property
    def parameters(self):
        return self.variable.parameters

    @property
    def label(self):
        return str(self)

    def __call__(self, *point) -> PointEval:
        return PointEval(self, self.variable.parameters, point)


def deriv(target, parameter, order: int = 1) -> Deriv:
    """``d^order target / d parameter^order``."""
    if not isinstance(order, numbers.Integral) or order < 1:
        raise ModelError(f"deriv order must be a positive integer, got {order!r}")
    out = target
    for _ in range(order):
        out = Deriv(out, parameter)
    return out
