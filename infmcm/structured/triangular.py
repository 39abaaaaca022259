"""Every sample's square Jacobian B_k = dc_k/dy_k solved at once, block by block.

The samples' equations have one sparsity pattern, and for the models the structured
path takes (an initial-value problem per sample) that pattern is block lower
triangular: a perfect matching of rows to variables, then the strongly connected
components of "row i uses the variable matched to row j" in topological order, are the
discretised dynamics element by element in time (:func:`triangular_blocks`). So
B_k X_k = R_k is a forward substitution over small dense diagonal blocks, and
:class:`TriangularSolver` runs each step for all S samples in one batched numpy
operation (an (S, nb, nb) inverse of the diagonal blocks, an (S, nb, m) product): a
few numpy calls per block of the pattern, whatever S, where a sparse LU factorisation
of each sample in turn costs a Python-level call per sample (SuperLU's ordering and
set-up dominate for matrices this small).

Consecutive blocks are merged up to ``merge`` variables (a merged block is block lower
triangular inside, so it is nonsingular when its parts are): fewer, larger steps.
Where the pattern has a strongly connected block larger than ``largest`` (a boundary-
value problem per sample: one large block), dense blocks would cost more than they
save, and :class:`SampleLU` factorises each sample with SuperLU instead. Both raise
:class:`SingularBlock` naming the first sample whose B_k is singular.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_bipartite_matching
from scipy.sparse.linalg import splu


class SingularBlock(Exception):
    """A sample's Jacobian dc_k/dy_k is singular at this point."""


def triangular_blocks(rows, cols, n):
    """The block-triangular order of an n x n pattern (entries at ``rows``, ``cols``):
    [(variable indices, row indices)] in topological order, each block solvable once
    the ones before it are; None when the pattern is structurally singular."""
    P = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    var_of_row = maximum_bipartite_matching(P, perm_type="column")
    if np.any(var_of_row < 0):
        return None
    row_of_var = np.empty_like(var_of_row)
    row_of_var[var_of_row] = np.arange(n)
    r, c = P.nonzero()
    G = csr_matrix((np.ones(len(r)), (row_of_var[c], r)), shape=(n, n))  # j -> i
    ncomp, label = connected_components(G, directed=True, connection="strong")
    cr, cc = label[row_of_var[c]], label[r]
    edges = {(a, b) for a, b in zip(cr.tolist(), cc.tolist()) if a != b}
    indeg = np.zeros(ncomp, dtype=int)
    succ = [[] for _ in range(ncomp)]
    for a, b in edges:
        succ[a].append(b)
        indeg[b] += 1
    order, ready = [], [i for i in range(ncomp) if indeg[i] == 0]
    while ready:
        a = ready.pop()
        order.append(a)
        for b in succ[a]:
            indeg[b] -= 1
            if indeg[b] == 0:
                ready.append(b)
    rows_by = [[] for _ in range(ncomp)]
    for i, lab in enumerate(label):
        rows_by[lab].append(i)
    return [(var_of_row[np.array(rows_by[a])], np.array(rows_by[a])) for a in order]


def _index(idx):
    """A slice where the indices are a contiguous range (a view, no copy), else them."""
    if len(idx) and idx[-1] - idx[0] + 1 == len(idx):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


class _Step:
    """One (merged) diagonal block, rows and variables lo:hi, and the gathers of its
    entries from a sample's data vector (index ``nnz`` reads a zero): ``diag`` the
    block, ``fwd`` its rows' entries in earlier variables ``dep_cols``, ``bwd`` its
    variables' entries in later rows ``dep_rows``."""

    def __init__(self, lo, hi, pos, nnz):
        self.lo, self.hi = lo, hi
        self.diag = self._gather(pos[lo:hi, lo:hi], nnz)
        self.dep_cols = np.setdiff1d(np.unique(pos[lo:hi].indices), np.arange(lo, hi))
        self.fwd = self._gather(pos[lo:hi][:, self.dep_cols], nnz)
        self.dep_rows = np.setdiff1d(np.unique(pos[:, lo:hi].tocsc().indices), np.arange(lo, hi))
        self.bwd = self._gather(pos[self.dep_rows][:, lo:hi], nnz)
        self.cols_at, self.rows_at = _index(self.dep_cols), _index(self.dep_rows)

    @staticmethod
    def _gather(block, nnz):
        g = block.toarray().astype(np.int64) - 1
        g[g < 0] = nnz
        return g


class TriangularSolver:
    """B_k X_k = R_k and B_k' X_k = R_k for every sample k at once, by batched forward
    (backward) substitution over the diagonal blocks. Built from one sample's pattern
    (``rows``, ``cols``, n x n, the data's order) whose diagonal blocks are the
    contiguous ranges ``ranges`` ([(start, stop)], block lower triangular: a block's
    rows use only its own and earlier variables); ``factorise(data)`` takes every
    sample's values, (S, nnz)."""

    def __init__(self, ranges, rows, cols, n, merge=16):
        self.n = n
        nnz = len(rows)
        self.nnz = nnz
        pos = csr_matrix((np.arange(1, nnz + 1, dtype=np.float64), (rows, cols)), shape=(n, n))
        if pos.nnz != nnz:
            raise ValueError("the pattern has repeated entries")
        merged = []
        for a, z in ranges:
            if merged and z - merged[-1][0] <= merge:
                merged[-1] = (merged[-1][0], z)
            else:
                merged.append((a, z))
        self.steps = [_Step(a, z, pos, nnz) for a, z in merged]
        self._starts = np.array([st.lo for st in self.steps])
        # the diagonal blocks grouped by size: one gather and one batched inverse a size
        self._by_size = {}
        for j, st in enumerate(self.steps):
            self._by_size.setdefault(st.hi - st.lo, []).append(j)
        self._by_size = {size: (js, np.stack([self.steps[j].diag for j in js]))
                         for size, js in self._by_size.items()}
        if any(len(st.dep_cols) and st.dep_cols[-1] >= st.lo for st in self.steps):
            raise ValueError("the ranges are not block lower triangular in the pattern")

    @property
    def n_steps(self):
        return len(self.steps)

    def first_step(self, R):
        """For each column of R (S, n, m): the first step whose rows are nonzero in it
        (in any sample), or n_steps when it is zero."""
        nz = np.any(R != 0, axis=0)
        rows = np.argmax(nz, axis=0)
        first = np.searchsorted(self._starts, rows, side="right") - 1
        first[~nz.any(axis=0)] = len(self.steps)
        return first

    def factorise(self, data):
        """The inverses of every sample's diagonal blocks and their couplings, from the
        samples' data (S, nnz); SingularBlock when a block is singular."""
        S = data.shape[0]
        Dz = np.concatenate([data, np.zeros((S, 1))], axis=1)
        self.inv = [None] * len(self.steps)
        for size, (which, gather) in self._by_size.items():
            blk = Dz[:, gather]                       # (S, steps of this size, nb, nb)
            try:
                inv = np.linalg.inv(blk)
            except np.linalg.LinAlgError:
                inv = None
            if inv is None or not np.all(np.isfinite(inv)):
                self._singular(blk, which)
            for i, j in enumerate(which):
                self.inv[j] = inv[:, i]
        self.fwd = [Dz[:, st.fwd] for st in self.steps]
        self.bwd = [np.swapaxes(Dz[:, st.bwd], 1, 2).copy() for st in self.steps]

    def _singular(self, blk, which):
        for k in range(blk.shape[0]):
            for i, j in enumerate(which):
                b = blk[k, i]
                if not np.all(np.isfinite(b)) or np.linalg.matrix_rank(b) < b.shape[0]:
                    st = self.steps[j]
                    raise SingularBlock(f"sample {k}: dc/dy is singular in its variables "
                                        f"{st.lo}-{st.hi - 1} (block-triangular order)")
        raise SingularBlock("a sample's dc/dy is numerically singular")

    def solve(self, R, trans=False, lead=None, overwrite=False):
        """X with B_k X_k = R_k (B_k' X_k = R_k with ``trans``) for R (S, n) or (S, n, m).
        ``lead`` (forward solves): for each step, how many leading columns of X can be
        nonzero in its rows (R zero beyond them there and in every earlier step's rows);
        the rest is left as R has it, zero. ``overwrite`` (forward solves): X in R's
        memory (each step reads its rows of R before it writes them)."""
        vec = R.ndim == 2
        R3 = R[:, :, None] if vec else R
        if not trans:
            m = R3.shape[2]
            X = R3 if overwrite else (R3.copy() if lead is not None else np.empty_like(R3))
            for j, (st, inv, off) in enumerate(zip(self.steps, self.inv, self.fwd)):
                c = m if lead is None else int(lead[j])
                if c == 0:
                    continue
                r = R3[:, st.lo:st.hi, :c]
                if len(st.dep_cols):
                    r = r - off @ X[:, st.cols_at, :c]
                elif X is R3:
                    r = r.copy()
                np.matmul(inv, r, out=X[:, st.lo:st.hi, :c])
        else:
            X = np.empty_like(R3)
            # B' x = r: block j's multipliers x[j] solve B[j, j]' x[j] = r[j] - B[D, j]' x[D],
            # D the later rows that use block j's variables
            for st, inv, offT in zip(reversed(self.steps), reversed(self.inv), reversed(self.bwd)):
                r = R3[:, st.lo:st.hi, :]
                if len(st.dep_rows):
                    r = r - offT @ X[:, st.rows_at, :]
                np.matmul(np.swapaxes(inv, 1, 2), r, out=X[:, st.lo:st.hi, :])
        return X[:, :, 0] if vec else X


class SampleLU:
    """The same solves by a SuperLU factorisation of each sample in turn."""

    def __init__(self, rows, cols, n):
        order = np.lexsort((rows, cols))
        self.order = order
        self.indices = np.asarray(rows)[order].astype(np.int32)
        self.indptr = np.concatenate(([0], np.cumsum(np.bincount(np.asarray(cols)[order], minlength=n)))).astype(np.int32)
        self.n = n

    def factorise(self, data):
        self.lus = []
        for k in range(data.shape[0]):
            B = csc_matrix((data[k, self.order], self.indices, self.indptr), shape=(self.n, self.n))
            try:
                self.lus.append(splu(B))
            except RuntimeError as exc:
                raise SingularBlock(f"sample {k}: {exc}") from None

    n_steps = 1

    def first_step(self, R):
        return np.zeros(R.shape[2], dtype=np.int64)

    def solve(self, R, trans=False, lead=None, overwrite=False):
        """As TriangularSolver.solve (``lead`` is not needed: every column is solved)."""
        X = R if overwrite else np.empty_like(R)
        t = "T" if trans else "N"
        for k, lu in enumerate(self.lus):
            X[k] = lu.solve(np.asfortranarray(R[k]), trans=t)
        if not np.all(np.isfinite(X)):
            k = int(np.flatnonzero(~np.isfinite(X.reshape(X.shape[0], -1)).any(axis=1))[0])
            raise SingularBlock(f"sample {k}: dc/dy is numerically singular")
        return X


def block_solver(ranges, rows, cols, n, largest=64, merge=16):
    """The solver for a pattern with the diagonal blocks ``ranges``: triangular when the
    largest block has at most ``largest`` variables, else one sparse LU per sample;
    None when the pattern is structurally singular (``ranges`` None)."""
    if ranges is None:
        return None
    if max(z - a for a, z in ranges) <= largest:
        return TriangularSolver(ranges, rows, cols, n, merge=merge)
    return SampleLU(rows, cols, n)
