"""Constraints and the objective.

A constraint ``lb <= body <= ub`` holds at every support of every infinite parameter its
body depends on: ``deriv(x, tau) == u`` holds at each time point, ``y(w) >= 0`` at each
sample of ``w``, ``x(0) == 1`` once.
"""

from __future__ import annotations

import math
import numbers

from ..errors import ModelError
from .components import Component
from .expressions import Const, Expr, Relation, as_expr


def _bound(label, which, v):
    if v is None:
        return None
    if isinstance(v, Expr):
        if v.params:
            raise ModelError(
                f"{which} bound of constraint '{label}' depends on "
                f"{', '.join(p.label for p in v.params)}; move it into the body"
            )
        return v
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or math.isnan(v):
        raise ModelError(f"{which} bound of constraint '{label}' is {v!r}; give a number")
    if math.isinf(v):
        raise ModelError(
            f"{which} bound of constraint '{label}' is infinite; leave it out (None) instead"
        )
    return Const(float(v))


class Constraint(Component):
    """``Constraint(lhs == rhs)``, ``Constraint(lhs <= rhs)``, ``Constraint(lhs >= rhs)``,
    ``Constraint((lo, body, hi))`` or ``Constraint(body, lb=lo, ub=hi)``.

    Stored as ``lb <= body <= ub`` (``lb == ub`` for an equality).
    """

    kind = "constraint"

    def __init__(self, relation, lb=None, ub=None):
        super().__init__()
        self._spec = (relation, lb, ub)  # checked when the model names it (_attach)

    def _attach(self, model, name):
        super()._attach(model, name)
        self._normalise(name)

    def _normalise(self, label):
        relation, lb, ub = self._spec
        if isinstance(relation, Relation):
            if lb is not None or ub is not None:
                raise ModelError(
                    f"constraint '{label}' gives a relation and lb/ub; give one or the other"
                )
            lhs, rhs = relation.lhs, relation.rhs
            body = lhs - rhs
            if relation.op == "==":
                self.lb = self.ub = Const(0.0)
            elif relation.op == "<=":
                self.lb, self.ub = None, Const(0.0)
            else:
                self.lb, self.ub = Const(0.0), None
            # Keep constant sides as bounds so that printing shows 'e <= 0.1'.
            if not rhs.params and not _has_vars(rhs):
                body = lhs
                self.lb = None if self.lb is None else rhs
                self.ub = None if self.ub is None else rhs
            self.relation = relation
        elif isinstance(relation, tuple):
            if len(relation) != 3 or lb is not None or ub is not None:
                raise ModelError(
                    f"constraint '{label}': a range is a triple (lb, body, ub), got "
                    f"{len(relation)} items"
                )
            lo, body, hi = relation
            body = as_expr(body)
            self.lb, self.ub = _bound(label, "lower", lo), _bound(label, "upper", hi)
            self.relation = None
        else:
            if isinstance(relation, bool):
                raise ModelError(
                    f"constraint '{label}' got the boolean {relation}: a comparison of "
                    "plain numbers, not of model expressions"
                )
            body = as_expr(relation)
            if lb is None and ub is None:
                raise ModelError(
                    f"constraint '{label}' has neither a relation nor bounds; write "
                    "Constraint(e == 0) or Constraint(e, lb=..., ub=...)"
                )
            self.lb, self.ub = _bound(label, "lower", lb), _bound(label, "upper", ub)
            self.relation = None
        if self.lb is None and self.ub is None:
            raise ModelError(f"constraint '{label}' has no bound at all")
        if (
            isinstance(self.lb, Const)
            and isinstance(self.ub, Const)
            and self.lb.value > self.ub.value
        ):
            raise ModelError(
                f"constraint '{label}' has lb = {self.lb.value} > ub = {self.ub.value}; "
                "no point satisfies it"
            )
        if not _has_vars(body):
            raise ModelError(
                f"constraint '{label}' involves no variable: '{body}' is fixed data"
            )
        self.body = body

    @property
    def params(self):
        return self.body.params

    @property
    def is_equality(self) -> bool:
        return self.lb is not None and self.lb is self.ub


class Objective(Component):
    """``Objective(expr, sense="min")``: the quantity to minimise (or ``"max"``imise).

    The expression must not depend on an infinite parameter: take a measure of it.
    """

    kind = "objective"

    def __init__(self, expr, sense="min"):
        super().__init__()
        if sense not in ("min", "max"):
            raise ModelError(f"objective sense must be 'min' or 'max', got {sense!r}")
        self.expr = as_expr(expr)
        self.sense = sense  # the expression is checked when the model names it (_attach)

    def _attach(self, model, name):
        super()._attach(model, name)
        self._check(name)

    def _check(self, label):
        if self.expr.params:
            names = ", ".join(p.label for p in self.expr.params)
            raise ModelError(
                f"objective '{label}' depends on {names}: an objective must be one number; "
                "take integral(...) or expect(...) over those parameters"
            )


def _has_vars(expr) -> bool:
    from .expressions import walk
    from .variables import InfiniteVar, Var

    return any(isinstance(n, (Var, InfiniteVar)) for n in walk(expr))
