"""Readable mathematics for expressions and models (``print(model)``)."""

from __future__ import annotations

from .expressions import Add, Call, Const, Div, Mul, Neg, Pow
from .measures import Expectation, Integral
from .parameters import InfiniteParameter, Parameter, RandomComponent, RandomParameter
from .variables import Deriv, InfiniteVar, PointEval, Var


def _num(v: float) -> str:
    return f"{v:.6g}"


def _wrap(text, inner_prec, outer_prec):
    return f"({text})" if inner_prec < outer_prec else text


def to_text(node) -> str:
    """One-line text of an expression, with the fewest parentheses that keep its meaning."""
    if isinstance(node, Const):
        return _num(node.value)
    if isinstance(node, (InfiniteParameter, RandomParameter, Parameter, Var)):
        return node.label
    if isinstance(node, InfiniteVar):
        return f"{node.label}({', '.join(p.label for p in node.parameters)})"
    if isinstance(node, RandomComponent):
        return f"{node.parameter.label}[{node.index}]"
    if isinstance(node, PointEval):
        target = node.target
        args = ", ".join(
            _num(node.point[p]) if p in node.point else p.label for p in target.parameters
        )
        base = target.label if isinstance(target, InfiniteVar) else f"[{to_text(target)}]"
        return f"{base}({args})"
    if isinstance(node, Deriv):
        wrt = node.wrt
        order = len(wrt)
        if all(p is wrt[0] for p in wrt):
            denom = f"d{wrt[0].label}" + (f"^{order}" if order > 1 else "")
        else:
            denom = " ".join(f"d{p.label}" for p in wrt)
        num = "d" + (f"^{order}" if order > 1 else "")
        return f"{num}{node.variable.label}/{denom}"
    if isinstance(node, Integral):
        p = node.parameter
        where = f"{p.label} in {p.domain}" + (", element ends" if node.nodes == "ends" else "")
        return f"integral[{where}]({to_text(node.body)})"
    if isinstance(node, Expectation):
        return f"E[{node.parameter.label}]({to_text(node.body)})"
    if isinstance(node, Call):
        return f"{node.function.name}({', '.join(to_text(a) for a in node.args)})"
    if isinstance(node, Add):
        parts = [to_text(node.terms[0])]
        for t in node.terms[1:]:
            if isinstance(t, Neg):
                sign, text = "-", _wrap(to_text(t.arg), t.arg._prec, Add._prec + 1)
            elif isinstance(t, Const) and t.value < 0:
                sign, text = "-", _num(-t.value)
            else:
                sign, text = "+", to_text(t)
            if text.startswith("-"):
                # the leading minus of a product or quotient, (-a)*b = -(a*b): fold it into
                # the sign rather than print 'x - -a*b' or 'x + -3*y'
                sign, text = ("+" if sign == "-" else "-"), text[1:]
            parts.append(f"{sign} {text}")
        return " ".join(parts)
    if isinstance(node, Neg):
        return f"-{_wrap(to_text(node.arg), node.arg._prec, Neg._prec + 1)}"
    if isinstance(node, Mul):
        return (
            f"{_wrap(to_text(node.left), node.left._prec, Mul._prec)}*"
            f"{_wrap(to_text(node.right), node.right._prec, Mul._prec + 1)}"
        )
    if isinstance(node, Div):
        return (
            f"{_wrap(to_text(node.left), node.left._prec, Div._prec)}/"
            f"{_wrap(to_text(node.right), node.right._prec, Div._prec + 1)}"
        )
    if isinstance(node, Pow):
        return (
            f"{_wrap(to_text(node.left), node.left._prec, Pow._prec + 1)}^"
            f"{_wrap(to_text(node.right), node.right._prec, Pow._prec)}"
        )
    return f"<{type(node).__name__}>"


def _bounds(lb, ub):
    if lb is None and ub is None:
        return ""
    lo = "-inf" if lb is None else _num(lb)
    hi = "inf" if ub is None else _num(ub)
    return f" in [{lo}, {hi}]"


def _domain(params):
    if not params:
        return ""
    parts = []
    for p in params:
        if isinstance(p, InfiniteParameter):
            parts.append(f"{p.label} in {p.domain}")
        else:
            parts.append(f"samples of {p.label}")
    return "    for all " + ", ".join(parts)


def model_to_text(model) -> str:
    lines = [f"InfiniteModel '{model.name}'"]
    lines.append("  parameters:")
    for p in model.infinite_parameters:
        lines.append(f"    {p.label} in {p.domain}")
    for p in model.random_parameters:
        dist = p.distribution
        text = dist.describe() if hasattr(dist, "describe") else repr(dist)
        lines.append(f"    {p.label} ~ {text}  (random, dimension {p.dim})")
    for p in model.parameters:
        lines.append(f"    {p.label} = {_num(p.value)}  (fixed)")
    lines.append("  variables:")
    for v in model.variables:
        lines.append(f"    {v.label}{_bounds(*v.bounds)}")
    for v in model.infinite_variables:
        lines.append(f"    {to_text(v)}{_bounds(*v.bounds)}")
    objs = [c for c in model._components.values() if c.kind == "objective"]
    for o in objs:
        lines.append(f"  {'minimise' if o.sense == 'min' else 'maximise'}  {to_text(o.expr)}")
    if not objs:
        lines.append("  (no objective)")
    lines.append("  subject to:")
    for c in model.constraints:
        body = to_text(c.body)
        if c.relation is not None:
            rel = f"{to_text(c.relation.lhs)} {c.relation.op} {to_text(c.relation.rhs)}"
        elif c.is_equality:
            rel = f"{body} == {to_text(c.ub)}"
        elif c.lb is not None and c.ub is not None:
            rel = f"{to_text(c.lb)} <= {body} <= {to_text(c.ub)}"
        elif c.ub is not None:
            rel = f"{body} <= {to_text(c.ub)}"
        else:
            rel = f"{body} >= {to_text(c.lb)}"
        lines.append(f"    {c.label}: {rel}{_domain(c.params)}")
    return "\n".join(lines)
