"""Quadrature weights on a discretised interval, consistent with the time scheme.

For an element [a, b] of length h the scheme's own nodes carry the weights:

* backward differences: the node b, weight h (z_{k+1} = z_k + h g_{k+1});
* forward differences: the node a, weight h;
* central differences (Pyomo.DAE's leapfrog): the trapezoid, a and b with weight h/2
  each; second order like the scheme, but not derived from it;
* Radau collocation: the ncp Radau nodes in (a, b], the interpolatory (Radau) weights,
  exact for polynomials of degree 2 ncp - 2;
* Legendre collocation: the ncp Gauss nodes inside (a, b), the Gauss weights, exact for
  degree 2 ncp - 1; element ends get weight 0.

So ``integral(g, tau)`` equals what the scheme would give for a state ``z' = g``
(except for central differences, see above). ``integral(g, tau, nodes="ends")`` takes
:func:`end_weights` instead: the trapezoid on the element ends, h/2 at each end of an
element, whatever the scheme (on a finite-difference grid the same as central).

Pyomo.DAE stores collocation points rounded to 6 decimals, but its collocation equations
use the exact roots: :func:`scheme_points` recovers the exact positions, at which the
weights are computed and the model's expressions in ``tau`` are evaluated.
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


def scheme_points(points, elements, tau=None) -> np.ndarray:
    """Exact positions of the sorted grid ``points`` in the scheme.

    On each element [a, b] (its ends as Pyomo.DAE stores them) the collocation equations
    place point j at a + (b - a) tau_j, with ``tau`` the scheme's exact roots on [0, 1]
    (Pyomo's ``tau_points``); the grid holds these rounded to 6 decimals. Element ends,
    and every point of a finite-difference grid (``tau`` None), are exact as stored.
    """
    pts = np.asarray(points, dtype=float)
    out = pts.copy()
    if tau is None:
        return out
    nodes = np.asarray([s for s in tau if 0.0 < s < 1.0], dtype=float)
    ends = np.asarray(elements, dtype=float)
    for a, b in zip(ends[:-1], ends[1:]):
        tol = 1e-12 * max(1.0, abs(b - a))
        sel = np.nonzero((pts > a + tol) & (pts < b - tol))[0]
        if len(sel) == len(nodes):
            out[sel] = a + (b - a) * nodes
    return out


def weights(points, elements, option) -> np.ndarray:
    """Weights for ``points`` (sorted grid, exact positions from :func:`scheme_points`)
    given the element boundaries and the scheme."""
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


def end_weights(points, elements) -> np.ndarray:
    """Trapezoid weights on the element ends among ``points`` (0 at the other points)."""
    pts = np.asarray(points, dtype=float)
    ends = np.asarray(elements, dtype=float)
    w = np.zeros_like(pts)
    index = {p: i for i, p in enumerate(pts.tolist())}  # element ends are exact grid points
    for a, b in zip(ends[:-1], ends[1:]):
        w[index[a]] += 0.5 * (b - a)
        w[index[b]] += 0.5 * (b - a)
    return w


def lagrange_derivative_matrix(nodes) -> np.ndarray:
    """D with D[k, j] = l_j'(s_k): the derivative at node k of the Lagrange basis
    polynomial of node j (barycentric formula)."""
    s = np.asarray(nodes, dtype=float)
    diff = s[:, None] - s[None, :]
    np.fill_diagonal(diff, 1.0)
    bary = 1.0 / diff.prod(axis=1)
    D = (bary[None, :] / bary[:, None]) / diff
    np.fill_diagonal(D, 0.0)
    np.fill_diagonal(D, -D.sum(axis=1))
    return D


def cumulative_matrix(points, elements, option):
    """C with z(points) = z(points[0]) + C @ z'(points) for the scheme's own discrete
    solution of z' = f, or None where the scheme gives no such explicit map.

    Radau collocation (and backward differences, its one-point case): on an element
    [a, b] with nodes a = s_0 < s_1 < ... < s_ncp = b the collocation equations are
    sum_j D_kj z_j = z'_k (k = 1..ncp, D the Lagrange derivative matrix), so
    z_k = z_0 + sum_l A_kl z'_l with A = inverse of D[1:, 1:]; each element starts where
    the one before ended. The columns of ``points[0]`` and of the other element starts
    are zero. Forward and central differences and Legendre collocation (whose element
    ends are extrapolated, not collocated) return None."""
    pts = np.asarray(points, dtype=float)
    ends = np.asarray(elements, dtype=float)
    if isinstance(option, FiniteDifference):
        if option.scheme != "backward":
            return None
    elif not (isinstance(option, Collocation) and option.scheme == "radau"):
        return None
    index = {p: i for i, p in enumerate(pts.tolist())}
    C = np.zeros((len(pts), len(pts)))
    for a, b in zip(ends[:-1], ends[1:]):
        h = b - a
        tol = 1e-12 * max(1.0, abs(h))
        sel = np.nonzero((pts > a + tol) & (pts <= b + tol))[0]
        local = np.concatenate(([0.0], (pts[sel] - a) / h))
        A = h * np.linalg.inv(lagrange_derivative_matrix(local)[1:, 1:])
        start = C[index[a]]
        for k, row in enumerate(sel):
            C[row] = start
            C[row, sel] += A[k]
    return C
