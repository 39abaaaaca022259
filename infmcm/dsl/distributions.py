"""Distributions of random parameters.

A distribution describes the law of a random vector ``w`` in R^d. Sample rules
(:mod:`infmcm.sampling`) draw points in the unit cube [0, 1)^d and map them with
:meth:`Distribution.from_unit`, a measure-preserving map, so that low-discrepancy rules
keep their structure on the distribution.

To add a distribution, subclass :class:`Distribution` and implement :attr:`dim`,
:meth:`from_unit` and :meth:`contains`; :meth:`mean` has a sampling fallback.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..errors import ModelError


class Distribution(ABC):
    """Law of a random vector in R^d, given by a measure-preserving map from [0,1)^d."""

    @property
    @abstractmethod
    def dim(self) -> int:
        """Dimension d of the random vector."""

    @abstractmethod
    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Map points ``u`` of shape (M, d) in [0, 1)^d to points of shape (M, d)."""

    @abstractmethod
    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the points (M, d) inside the support."""

    def mean(self) -> np.ndarray:
        """E[w], shape (d,)."""
        raise NotImplementedError(f"{type(self).__name__}.mean")

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of a box containing the support."""
        raise NotImplementedError(f"{type(self).__name__}.bounding_box")


def _as_finite_vector(name, value):
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1:
        raise ModelError(f"{name} must be a number or a flat sequence, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{name} = {value!r} is not finite; give finite numbers")
    return arr


class Uniform(Distribution):
    """Uniform law on the box ``low[i] <= w[i] <= high[i]``, density 1 / prod(high - low).

    ``low`` and ``high`` are numbers (a 1-D parameter) or sequences of equal length.
    """

    def __init__(self, low, high):
        lo = _as_finite_vector("Uniform low", low)
        hi = _as_finite_vector("Uniform high", high)
        if lo.shape != hi.shape:
            raise ModelError(
                f"Uniform: low has {lo.size} entries and high {hi.size}; give one bound "
                "pair per dimension"
            )
        bad = np.nonzero(~(hi > lo))[0]
        if bad.size:
            i = int(bad[0])
            raise ModelError(
                f"Uniform: high[{i}] = {hi[i]} is not above low[{i}] = {lo[i]}; an empty "
                "box has no uniform law"
            )
        self.low, self.high = lo, hi

    @property
    def dim(self):
        return self.low.size

    def from_unit(self, u):
        u = np.asarray(u, dtype=float)
        return self.low + u * (self.high - self.low)

    def contains(self, points):
        p = np.asarray(points, dtype=float)
        return np.all((p >= self.low) & (p <= self.high), axis=-1)

    def mean(self):
        return 0.5 * (self.low + self.high)

    def bounding_box(self):
        return self.low.copy(), self.high.copy()

    @property
    def volume(self) -> float:
        return float(np.prod(self.high - self.low))

    def __repr__(self):
        fmt = lambda a: (f"{a[0]:g}" if a.size == 1 else "(" + ", ".join(f"{v:g}" for v in a) + ")")
        return f"Uniform({fmt(self.low)}, {fmt(self.high)})"

    def describe(self) -> str:
        if self.dim == 1:
            return f"U[{self.low[0]:g}, {self.high[0]:g}]"
        return " x ".join(f"[{a:g}, {b:g}]" for a, b in zip(self.low, self.high)).join(("U(", ")"))
