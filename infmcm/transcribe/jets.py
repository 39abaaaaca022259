"""Second-order forward-mode differentiation of DSL expressions on numpy arrays.

A :class:`Jet` carries a value ``v`` (an array), its gradient ``g`` (shape (K, ...)) and
Hessian ``h`` (shape (K, K, ...)) with respect to K seed variables, ``None`` standing
for zero. Evaluating a DSL expression tree with jets gives exact first and second
derivatives at every point of a grid at once: the kernels in
:mod:`infmcm.transcribe.kernels` use it for the per-(t, w) integrand of a measure.

Rules (u, a, b jets; f a function): f(u): g = f'(u) g_u, h = f''(u) g_u g_u^T + f'(u) h_u;
a b: g = a g_b + b g_a, h = a h_b + b h_a + g_a g_b^T + g_b g_a^T.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

from ..dsl.expressions import Add, Call, Const, Div, Mul, Neg, Pow
from ..errors import TranscriptionError


class Jet:
    """Value ``v``; gradient ``g`` (len(idx), ...) and Hessian ``h`` (len(idx), len(idx),
    ...) over the seed variables ``idx`` (sorted indices) the value depends on. Keeping
    only the active variables makes a sum over vehicles cost V small jets, not one big."""

    __slots__ = ("v", "idx", "g", "h")

    def __init__(self, v, g=None, h=None, idx=()):
        self.v, self.g, self.h, self.idx = v, g, h, tuple(idx)

    def dense(self, K):
        """(g, h) over all K seed variables."""
        shape = np.shape(self.v)
        g = np.zeros((K,) + shape)
        h = np.zeros((K, K) + shape)
        if self.idx:
            ix = np.asarray(self.idx)
            g[ix] = self.g
            if self.h is not None:
                h[np.ix_(ix, ix)] = self.h
        return g, h


def _outer(a, b):
    return a[:, None] * b[None, :]


def _union(a, b):
    if a == b:
        return a
    return tuple(sorted(set(a) | set(b)))


def _embed_g(g, idx, into):
    if g is None or idx == into:
        return g
    pos = [into.index(i) for i in idx]
    out = np.zeros((len(into),) + g.shape[1:])
    out[pos] = g
    return out


def _embed_h(h, idx, into):
    if h is None or idx == into:
        return h
    pos = [into.index(i) for i in idx]
    out = np.zeros((len(into), len(into)) + h.shape[2:])
    out[np.ix_(pos, pos)] = h
    return out


def _add(x, y):
    if x is None:
        return y
    if y is None:
        return x
    return x + y


def _scale(c, x):
    return None if x is None else c * x


def unary(u: Jet, f, d1, d2) -> Jet:
    g = _scale(d1, u.g)
    h = _scale(d1, u.h)
    if u.g is not None:
        h = _add(h, d2 * _outer(u.g, u.g))
    return Jet(f, g, h, u.idx)


def add(a: Jet, b: Jet) -> Jet:
    U = _union(a.idx, b.idx)
    return Jet(a.v + b.v, _add(_embed_g(a.g, a.idx, U), _embed_g(b.g, b.idx, U)),
               _add(_embed_h(a.h, a.idx, U), _embed_h(b.h, b.idx, U)), U)


def neg(a: Jet) -> Jet:
    return Jet(-a.v, _scale(-1.0, a.g), _scale(-1.0, a.h), a.idx)


def mul(a: Jet, b: Jet) -> Jet:
    U = _union(a.idx, b.idx)
    ag, bg = _embed_g(a.g, a.idx, U), _embed_g(b.g, b.idx, U)
    g = _add(_scale(a.v, bg), _scale(b.v, ag))
    h = _add(_scale(a.v, _embed_h(b.h, b.idx, U)), _scale(b.v, _embed_h(a.h, a.idx, U)))
    if ag is not None and bg is not None:
        cross = _outer(ag, bg)
        h = _add(h, cross + np.swapaxes(cross, 0, 1))
    return Jet(a.v * b.v, g, h, U)


def reciprocal(b: Jet) -> Jet:
    r = 1.0 / b.v
    return unary(b, r, -r * r, 2.0 * r * r * r)


_SQRT_PI = math.sqrt(math.pi)
_LN10 = math.log(10.0)


def call(name, args) -> Jet:
    if name == "atan2":
        y, x = args
        U = _union(y.idx, x.idx)
        yg, xg = _embed_g(y.g, y.idx, U), _embed_g(x.g, x.idx, U)
        yh, xh = _embed_h(y.h, y.idx, U), _embed_h(x.h, x.idx, U)
        r2 = x.v * x.v + y.v * y.v
        v = np.arctan2(y.v, x.v)
        dy, dx = x.v / r2, -y.v / r2
        r4 = r2 * r2
        dyy, dxx, dxy = -2.0 * x.v * y.v / r4, 2.0 * x.v * y.v / r4, (y.v * y.v - x.v * x.v) / r4
        g = _add(_scale(dy, yg), _scale(dx, xg))
        h = _add(_scale(dy, yh), _scale(dx, xh))
        if yg is not None:
            h = _add(h, dyy * _outer(yg, yg))
        if xg is not None:
            h = _add(h, dxx * _outer(xg, xg))
        if xg is not None and yg is not None:
            c = _outer(xg, yg)
            h = _add(h, dxy * (c + np.swapaxes(c, 0, 1)))
        return Jet(v, g, h, U)
    (u,) = args
    x = u.v
    if name == "exp":
        e = np.exp(x)
        return unary(u, e, e, e)
    if name == "log":
        return unary(u, np.log(x), 1.0 / x, -1.0 / (x * x))
    if name == "log10":
        return unary(u, np.log10(x), 1.0 / (x * _LN10), -1.0 / (x * x * _LN10))
    if name == "sqrt":
        s = np.sqrt(x)
        return unary(u, s, 0.5 / s, -0.25 / (s * x))
    if name == "sin":
        s, c = np.sin(x), np.cos(x)
        return unary(u, s, c, -s)
    if name == "cos":
        s, c = np.sin(x), np.cos(x)
        return unary(u, c, -s, -c)
    if name == "tan":
        t = np.tan(x)
        d = 1.0 + t * t
        return unary(u, t, d, 2.0 * t * d)
    if name == "atan":
        d = 1.0 / (1.0 + x * x)
        return unary(u, np.arctan(x), d, -2.0 * x * d * d)
    if name == "tanh":
        t = np.tanh(x)
        d = 1.0 - t * t
        return unary(u, t, d, -2.0 * t * d)
    if name == "erf":
        e = 2.0 / _SQRT_PI * np.exp(-x * x)
        return unary(u, special.erf(x), e, -2.0 * x * e)
    if name == "normal_cdf":
        phi = np.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)
        return unary(u, special.ndtr(x), phi, -x * phi)
    if name == "sigmoid":
        s = special.expit(x)
        d = s * (1.0 - s)
        return unary(u, s, d, d * (1.0 - 2.0 * s))
    raise TranscriptionError(f"function '{name}' has no derivative rule in the kernel")


def power(a: Jet, b: Jet) -> Jet:
    if b.g is None and b.h is None:
        c = b.v
        return unary(a, a.v ** c, c * a.v ** (c - 1.0), c * (c - 1.0) * a.v ** (c - 2.0))
    return call("exp", [mul(b, call("log", [a]))])


class JetEvaluator:
    """Evaluates one expression tree with jets; ``leaf(node)`` returns the Jet of every
    non-arithmetic node (variables, parameters, placeholders), or None to recurse."""

    def __init__(self, leaf):
        self.leaf = leaf

    def evaluate(self, root) -> Jet:
        # Reference counts let intermediate jets be freed once their last parent used them.
        counts = {}
        stack = [root]
        while stack:
            n = stack.pop()
            counts[id(n)] = counts.get(id(n), 0) + 1
            if counts[id(n)] == 1 and self.leaf(n) is None:
                stack.extend(n.children)
        cache = {}

        def ev(n):
            key = id(n)
            hit = cache.get(key)
            if hit is None:
                hit = self._node(n, ev)
                cache[key] = hit
            counts[key] -= 1
            if counts[key] == 0:
                cache.pop(key, None)
            return hit

        return ev(root)

    def _node(self, n, ev):
        leaf = self.leaf(n)
        if leaf is not None:
            return leaf
        if isinstance(n, Const):
            return Jet(np.asarray(n.value))
        if isinstance(n, Add):
            out = ev(n.terms[0])
            for t in n.terms[1:]:
                out = add(out, ev(t))
            return out
        if isinstance(n, Mul):
            return mul(ev(n.left), ev(n.right))
        if isinstance(n, Div):
            return mul(ev(n.left), reciprocal(ev(n.right)))
        if isinstance(n, Pow):
            return power(ev(n.left), ev(n.right))
        if isinstance(n, Neg):
            return neg(ev(n.arg))
        if isinstance(n, Call):
            return call(n.function.name, [ev(a) for a in n.args])
        raise TranscriptionError(f"the kernel cannot differentiate {type(n).__name__} '{n}'")
