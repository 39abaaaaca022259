"""Quadrature weights on a discretised interval, consistent with the time scheme.

For an element [a, b] of length h the scheme's own nodes carry the weights:

* backward differences: the node b, weight h (z_{k+1} = z_k + h g_{k+1});
* forward differences: the node a, weight h;
* central differences: a and b, weight h/2 each (trapezoid);
* Radau collocation: the ncp Radau nodes in (a, b], the interpolatory (Radau) weights,
  exact for polynomials of degree 2 ncp - 2;
* Legendre collocation: the ncp Gauss nodes inside (a, b), the Gauss weights, exact for
  degree 2 ncp - 1; element ends get weight 0.

So ``integral(g, tau)`` equals what the scheme would give for a state ``z' = g``.
"""

from __future__ import annotations

import numpy as np

from .options import Collocation, FiniteDifference


def interpolatory_weights(nodes: np.ndarray) -> np.ndarray:
    """Weights w with sum_j w_j s_j^k = 1/(k+1), k < len(nodes), for nodes s in [0, 1]."""
    n = len(nodes)
    vander = np.vander(nodes, n, increasing=True).T
    moments = 1.0 / np.arange(1, n + 1)
    return np.linalg.solve(vander, moments)


def weights(points, elements, option) -> np.ndarray:
    """Weights for ``points`` (sorted grid) given the element boundaries and the scheme."""
    pts = np.asarray(points, dtype=float)
    ends = np.asarray(elements, dtype=float)
    w = np.zeros_like(pts)
    index = {p: i for i, p in enumerate(pts.tolist())}
    for a, b in zip(ends[:-1], ends[1:]):
        h = b - a
        if isinstance(option, FiniteDifference):
            if option.scheme == "backward":
                w[index[b]] += h
            elif option.scheme == "forward":
                w[index[a]] += h
            else:
                w[index[a]] += h / 2
                w[index[b]] += h / 2
            continue
        assert isinstance(option, Collocation)
        tol = 1e-12 * max(1.0, abs(h))
        if option.scheme == "radau":
            sel = np.nonzero((pts > a + tol) & (pts <= b + tol))[0]
        else:
            sel = np.nonzero((pts > a + tol) & (pts < b - tol))[0]
        local = (pts[sel] - a) / h
        w[sel] += h * interpolatory_weights(local)
    return w
