"""One group of samples' part of the structured KKT solve (:mod:`infmcm.structured.kkt`).

The Schur complement over the samples is a sum of the samples' parts, and each step's
per-sample work touches only that sample's rows. So the samples are split into
contiguous groups (one a thread, ``options={"sample_threads": n}``), and a
:class:`SampleGroup` holds one group's block solver (:mod:`.triangular`) and its
samples' matrices stacked into single sparse matrices; SchurKKT sums the groups'
parts. With one group this is the whole computation on the calling thread.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix

from .triangular import SingularBlock, block_solver


class Stack:
    """S copies of one sample's sparse pattern (entries at ``rows``, ``cols`` of an
    n1 x n2 matrix) as one CSR matrix: on the diagonal (S n1 x S n2) or stacked
    (S n1 x n2). ``matrix(data)`` takes every sample's data (S, nnz), in the pattern's
    order: the samples' products and solves become single sparse operations."""

    def __init__(self, rows, cols, shape, S, diagonal):
        n1, n2 = shape
        nnz = len(rows)
        k = np.repeat(np.arange(S, dtype=np.int64), nnz)
        R = np.tile(np.asarray(rows, dtype=np.int64), S) + k * n1
        C = np.tile(np.asarray(cols, dtype=np.int64), S) + (k * n2 if diagonal else 0)
        self.shape = (S * n1, S * n2 if diagonal else n2)
        self.perm = np.lexsort((C, R))
        idx = np.int32 if max(self.shape) < 2**31 and S * nnz < 2**31 else np.int64
        self.indices = C[self.perm].astype(idx)
        self.indptr = np.concatenate(([0], np.cumsum(np.bincount(R, minlength=self.shape[0])))).astype(idx)

    def matrix(self, data):
        return csr_matrix((np.ascontiguousarray(data).ravel()[self.perm], self.indices, self.indptr),
                          shape=self.shape)


class SampleGroup:
    """Samples ``a:z``: their solves with dc_k/dy_k and their parts of the reduced
    Hessian and of the step. ``Pkk``, ``Pku`` are the patterns of W_kk and W_ku
    (SchurKKT's products); data arguments are every sample's, (S, ...), and each
    method reads its own rows."""

    def __init__(self, b, Pkk, Pku, a, z):
        self.a, self.z, self.rows = a, z, slice(a, z)
        S, n_y, n_u = z - a, b.n_y, b.n_u
        self.S, self.n_y = S, n_y
        self.solver = block_solver(b.diagonal_blocks, b.JB.rows, b.JB.cols, n_y)
        self.sA = Stack(b.JA.rows, b.JA.cols, (n_y, n_u), S, diagonal=False)
        self.sKK = Stack(Pkk.prow, Pkk.pcol, (n_y, n_y), S, diagonal=True)
        self.sKU = Stack(Pku.prow, Pku.pcol, (n_y, n_u), S, diagonal=False)
        self.sJIy = Stack(b.JIy.rows, b.JIy.cols, (b.mki, n_y), S, diagonal=True)

    def _flat(self, M, v):
        """M @ v for a stacked matrix M, as (S, n_y)."""
        return np.asarray(M @ v.ravel()).reshape(self.S, -1)

    def prepare(self, D, Wkk0_d, Wku0_d, Z, lead):
        """Factorise the group's dc_k/dy_k, form X = B^-1 A Z, and return the group's
        parts of the reduced Hessian: (sum_k Xk' Wkk Xk, C = sum_k Z' Wuk Xk), the
        cross terms as Z' (Wku' X), which never forms the tall Wku Z. (SchurKKT adds
        the parts in one order whatever the groups, so that one group gives the same
        sums as the whole.)"""
        g, S, n_y = self.rows, self.S, self.n_y
        try:
            self.solver.factorise(D["B"][g])
        except SingularBlock as exc:
            raise SingularBlock(_renumbered(str(exc), self.a)) from None
        self.A = self.sA.matrix(D["A"][g])
        AZ = np.asarray(self.A @ Z).reshape(S, n_y, -1)
        X = self.solver.solve(AZ, lead=lead, overwrite=True).reshape(S * n_y, -1)   # in A Z's memory
        if not np.all(np.isfinite(X)):
            k = int(np.flatnonzero((~np.isfinite(X.reshape(S, -1))).any(axis=1))[0])
            raise SingularBlock(f"sample {self.a + k}: dc/dy is numerically singular")
        self.X = X
        C0 = Z.T @ np.asarray(self.sKU.matrix(Wku0_d[g]).T @ X)
        return X.T @ np.asarray(self.sKK.matrix(Wkk0_d[g]) @ X), C0

    def shift_part(self, D, Wku1_d, Z):
        """The group's parts of T1, the reduced Hessian's part that multiplies dw:
        (sum_k Xk' Xk + (JIy Xk)' (JIy Xk), its cross terms C)."""
        X = self.X
        JX = np.asarray(self.sJIy.matrix(D["JIy"][self.rows]) @ X)
        C1 = Z.T @ np.asarray(self.sKU.matrix(Wku1_d[self.rows]).T @ X)
        return X.T @ X + JX.T @ JX, C1   # numpy: a syrk each

    def set_shift(self, Wkk_d, Wku_d):
        """W_kk and W_ku at the accepted shift."""
        self.Wkk = self.sKK.matrix(Wkk_d[self.rows])
        self.Wku = self.sKU.matrix(Wku_d[self.rows])

    def suu_part(self, v):
        """The group's parts of S_uu v = Wuu v - sum_k (Wuk a_k + Ak' c_k): the two sums."""
        a = self.solver.solve(self._flat(self.A, v))
        c = self.solver.solve(self._flat(self.Wku, v) - self._flat(self.Wkk, a), trans=True)
        return self.Wku.T @ a.ravel(), self.A.T @ c.ravel()

    def reduce(self, r3k, ry):
        """The group's parts of the shared right-hand side's sums, (sum_k Wuk x_k,
        sum_k Ak' g_k) with Bk x_k = r3_k and Bk' g_k = ry_k - Wkk x_k."""
        g = self.rows
        xk = self.solver.solve(r3k[g])
        gk = self.solver.solve(ry[g] - self._flat(self.Wkk, xk), trans=True)
        return self.Wku.T @ xk.ravel(), self.A.T @ gk.ravel()

    def expand(self, r3k, ry, du, dY, dlke):
        """The group's rows of the step, dY and dlke (written in place), and its parts
        of the shared residual's sums, (sum_k Wuk dY_k, sum_k Ak' dlke_k)."""
        g = self.rows
        dY[g] = self.solver.solve(r3k[g] - self._flat(self.A, du))
        dlke[g] = self.solver.solve(ry[g] - self._flat(self.Wku, du) - self._flat(self.Wkk, dY[g]), trans=True)
        return self.Wku.T @ dY[g].ravel(), self.A.T @ dlke[g].ravel()


def _renumbered(message, offset):
    """A solver's "sample k: ..." message with k counted over all samples."""
    head, sep, rest = message.partition(": ")
    if head.startswith("sample ") and head[7:].isdigit():
        return f"sample {int(head[7:]) + offset}{sep}{rest}"
    return message
