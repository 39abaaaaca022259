"""Measures: integrals over interval parameters and expectations over random ones.

A measure is a placeholder in the expression tree; the transcription decides how it is
evaluated (:class:`MeasureForm`):

* ``integral(g, tau)`` = the integral of g over tau's interval, by the quadrature that
  matches the time discretisation (see :mod:`infmcm.transcribe.quadrature`);
* ``expect(h, w)`` = E_w[h], by the weights of the sample rule of ``w``.

Measures nest: ``expect(exp(-tf * integral(gamma(x, w), tau)), w)`` is the expectation,
over the mine position w, of a function of an integral over time.
"""

from __future__ import annotations

import enum

from ..errors import ModelError
from .expressions import Expr, as_expr
from .parameters import InfiniteParameter, RandomParameter


class MeasureForm(enum.Enum):
    """How the transcription evaluates a measure."""

    AUTO = "auto"
    """Let the transcription choose: ``kernel`` for an eligible expectation on a large
    grid; ``lift`` for a measure inside another measure or inside a nonlinear function;
    ``expand`` otherwise."""

    EXPAND = "expand"
    """Write the weighted sum into the enclosing expression. Cheap for a measure used
    linearly; inside a nonlinear function it couples every support point in one
    expression (a dense Hessian block per enclosing index)."""

    LIFT = "lift"
    """Introduce one auxiliary variable per value of the parameters the measure still
    depends on, with the equality ``aux == weighted sum``. The sum is linear in its
    terms, so each term's Hessian touches one support point: the Hessian stays sparse."""

    KERNEL = "kernel"
    """Evaluate the measure as one vectorised block with exact first and second
    derivatives (a PyNumero grey box): for an expectation, with no free parameter, of a
    function of one time integral, E_w[F(integral g(z(t), theta, t, w) dt, theta, w)]
    (see :mod:`infmcm.transcribe.kernels`). ``auto`` picks it when the grid has at least
    2000 (time point, sample) pairs; elsewhere the measure falls back to ``auto``'s rule."""

    @classmethod
    def parse(cls, value) -> "MeasureForm":
        if isinstance(value, cls):
            return value
        try:
            return cls(value)
        except ValueError:
            choices = ", ".join(repr(m.value) for m in cls)
            raise ModelError(f"measure form {value!r} is unknown; choose one of {choices}") from None


class Measure(Expr):
    """Base of :class:`Integral` and :class:`Expectation`."""

    __slots__ = ("body", "parameter", "form", "name", "_params")
    _prec = 100
    symbol = "measure"

    def __init__(self, body, parameter, form="auto", name=None):
        self.body = as_expr(body)
        self.parameter = parameter
        self.form = MeasureForm.parse(form)
        self.name = name
        self._params = None

    @property
    def children(self):
        return (self.body,)

    @property
    def params(self):
        if self._params is None:
            self._params = tuple(p for p in self.body.params if p is not self.parameter)
        return self._params


#: Quadrature nodes of a time integral, see :func:`integral`.
INTEGRAL_NODES = ("scheme", "ends")


class Integral(Measure):
    """``integral(body, tau)``: the integral of body over the interval of ``tau``;
    ``nodes`` says at which grid points (see :func:`integral`)."""

    __slots__ = ("nodes",)
    symbol = "integral"

    def __init__(self, body, parameter, form="auto", name=None, nodes="scheme"):
        super().__init__(body, parameter, form, name)
        if nodes not in INTEGRAL_NODES:
            raise ModelError(f"integral nodes {nodes!r}: choose 'scheme' (the time scheme's own "
                             "quadrature) or 'ends' (the trapezoid on the element ends)")
        self.nodes = nodes


class Expectation(Measure):
    """``expect(body, w)``: the expectation of body over the law of ``w``."""

    __slots__ = ()
    symbol = "expect"


def integral(body, parameter, form="auto", name=None, nodes="scheme") -> Integral:
    """The integral of ``body`` over the interval of the InfiniteParameter ``parameter``.

    ``form`` is ``"auto"``, ``"expand"`` or ``"lift"`` (see :class:`MeasureForm`);
    ``name`` labels lifted auxiliary variables and per-sample tables.
    ``nodes``: ``"scheme"`` (default) sums over the grid with the time scheme's own
    weights (:mod:`infmcm.transcribe.quadrature`: on Radau collocation every collocation
    point of an element); ``"ends"`` by the trapezoid on the element ends only, a
    coarser rule (second order; on Radau with 2 points, 1 node an element instead of 2)
    whose gain is in a measure kernel: its inputs, and the dense Hessian block over
    them, are the nodes' (:mod:`infmcm.transcribe.kernels`).
    """
    if isinstance(parameter, RandomParameter):
        raise ModelError(
            f"integral over the random parameter '{parameter.label}': use "
            f"expect(..., {parameter.label}) for an expectation over its law"
        )
    if not isinstance(parameter, InfiniteParameter):
        raise ModelError(
            f"integral over {parameter!r}: the measure parameter must be an "
            "InfiniteParameter of the model"
        )
    return Integral(body, parameter, form, name, nodes)


def expect(body, parameter, form="auto", name=None) -> Expectation:
    """The expectation of ``body`` over the distribution of the RandomParameter ``parameter``."""
    if isinstance(parameter, InfiniteParameter):
        raise ModelError(
            f"expect over the interval parameter '{parameter.label}': use "
            f"integral(..., {parameter.label})"
        )
    if not isinstance(parameter, RandomParameter):
        raise ModelError(
            f"expect over {parameter!r}: the measure parameter must be a RandomParameter "
            "of the model"
        )
    return Expectation(body, parameter, form, name)
