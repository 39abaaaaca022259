"""Parameters: the infinite ones a model ranges over, and finite fixed data.

* :class:`InfiniteParameter` on an :class:`Interval` (time, normalised time, space):
  transcribed to a Pyomo.DAE ``ContinuousSet`` and discretised.
* :class:`RandomParameter` with a :class:`~infmcm.dsl.distributions.Distribution`:
  transcribed to a set of samples with weights from a sample rule.
* :class:`Parameter`: a finite, fixed number that can be changed between solves.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from .components import Component
from .distributions import Distribution
from .expressions import Expr


@dataclass(frozen=True)
class Interval:
    """The closed interval ``lb <= t <= ub`` with finite ``lb < ub``."""

    lb: float
    ub: float

    def __post_init__(self):
        for name in ("lb", "ub"):
            v = getattr(self, name)
            if not isinstance(v, numbers.Real) or isinstance(v, bool) or not math.isfinite(v):
                raise ModelError(f"Interval {name} = {v!r} must be a finite number")
        if not self.ub > self.lb:
            raise ModelError(
                f"Interval({self.lb}, {self.ub}) is empty or reversed: the upper end must "
                "exceed the lower end"
            )
        object.__setattr__(self, "lb", float(self.lb))
        object.__setattr__(self, "ub", float(self.ub))

    def __contains__(self, t):
        return self.lb <= t <= self.ub

    def __str__(self):
        return f"[{self.lb:g}, {self.ub:g}]"


class InfiniteParameter(Component, Expr):
    """A parameter ranging over an interval, e.g. time ``tau`` in [0, 1].

    ``supports`` lists extra points that the transcription grid must contain (points
    where the model evaluates a variable, ``x(0.5)``); they must be strictly increasing
    and inside the interval.
    """

    kind = "infinite parameter"

    def __init__(self, domain: Interval, supports=()):
        Component.__init__(self)
        if not isinstance(domain, Interval):
            raise ModelError(
                f"InfiniteParameter needs an Interval domain, got {domain!r}; write "
                "InfiniteParameter(Interval(0, 1))"
            )
        self.domain = domain
        pts = np.asarray(list(supports), dtype=float)
        if pts.size:
            if not np.all(np.isfinite(pts)):
                raise ModelError("InfiniteParameter supports must be finite numbers")
            if np.any(np.diff(pts) <= 0):
                raise ModelError(
                    f"InfiniteParameter supports {pts.tolist()} must be strictly increasing"
                )
            if pts[0] < domain.lb or pts[-1] > domain.ub:
                raise ModelError(
                    f"InfiniteParameter supports {pts.tolist()} leave the domain {domain}"
                )
        self.supports = tuple(float(p) for p in pts)

    @property
    def params(self):
        return (self,)


class RandomParameter(Component, Expr):
    """A random vector with a distribution, e.g. a mine position ``w ~ U([5,25]^2)``.

    Index it (``w[0]``, ``w[1]``) to use its components; a one-dimensional random
    parameter can be used directly.
    """

    kind = "random parameter"

    def __init__(self, distribution: Distribution):
        Component.__init__(self)
        if not isinstance(distribution, Distribution):
            raise ModelError(
                f"RandomParameter needs a Distribution (e.g. Uniform(low, high)), got "
                f"{distribution!r}"
            )
        self.distribution = distribution
        self._components = tuple(RandomComponent(self, i) for i in range(distribution.dim))

    @property
    def dim(self) -> int:
        return self.distribution.dim

    @property
    def params(self):
        return (self,)

    def __getitem__(self, i) -> "RandomComponent":
        if not isinstance(i, numbers.Integral) or not -self.dim <= i < self.dim:
            raise ModelError(
                f"random parameter '{self.label}' has {self.dim} component(s); index "
                f"{i!r} is out of range"
            )
        return self._components[i]

    def __iter__(self):
        return iter(self._components)

    def __len__(self):
        return self.dim


class RandomComponent(Expr):
    """Component ``i`` of a random parameter: ``w[i]``."""

    __slots__ = ("parameter", "index")

    def __init__(self, parameter: RandomParameter, index: int):
        self.parameter = parameter
        self.index = index

    @property
    def params(self):
        return (self.parameter,)


class Parameter(Component, Expr):
    """Finite fixed data: a number in every expression, changeable between solves.

    ``m.p = Parameter(2.0)``; later ``m.p.value = 3.0`` and solve again.
    """

    kind = "parameter"

    def __init__(self, value: float):
        Component.__init__(self)
        self._value = value  # checked when the model names the parameter (_attach)

    def _attach(self, model, name):
        super()._attach(model, name)
        self.value = self._value

    @property
    def value(self) -> float:
        return self._value

    @value.setter
    def value(self, v):
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            raise ModelError(
                f"parameter '{self.label}' must hold a finite number, got {v!r}"
            )
        self._value = float(v)

    @property
    def params(self):
        return ()
