"""The interior-point step's linear system, solved by a Schur complement over the samples.

The primal-dual system (IPOPT's, with slacks s for the inequality rows d):

    [ W + Dx    0     JE'   JI' ] [dx ]   [r1]
    [  0       Ds     0     -I  ] [ds ] = [r2]        Dx = Sigma_x + dw,  Ds = Sigma_s + dw
    [  JE       0     0      0  ] [dlE]   [r3]
    [  JI      -I     0      0  ] [dlI]   [r4]

First the slacks and the inequality multipliers go (ds = JI dx - r4,
dlI = Ds ds - r2), which adds JI' Ds JI to W. What is left couples the samples only
through the shared variables u. Sample k's block [[Wkk, Bk'], [Bk, 0]] has a square
Jacobian Bk = dc_k/dy_k (its states are fixed by its own equations), so its inverse
needs only solves with Bk: :mod:`infmcm.structured.triangular` does them for every
sample at once (block forward substitution in the equations' block-triangular order).
The shared equations J0 du = r (for a piecewise-constant control, its values inside an
element tied to the element's) are taken by a sparse null-space basis Z of J0, so with
Xk = Bk^-1 Ak Z (Ak = dc_k/du) the samples give the reduced Hessian

    T = Z' W_uu Z - sum_k (Z' Wuk Xk + Xk' Wku Z - Xk' Wkk Xk),

of size n_u - m0e: n_u - m0e right-hand sides per sample, linear in the samples, each
sample's matrices stacked into one sparse matrix so that the sums are single products,
then one dense Cholesky factorisation. Each sample's block has exactly n_y
positive and n_y negative eigenvalues whatever Wkk is (a square nonsingular Bk), so the
whole matrix has IPOPT's wanted inertia (as many positive eigenvalues as variables, as
many negative as equations) exactly when J0 has full row rank and T is positive
definite: that is the inertia test, and a failed Cholesky factorisation asks for a
larger Hessian shift dw.
"""

from __future__ import annotations

import time as _time

import numpy as np
import scipy.linalg as sla
from scipy.sparse import csr_matrix, diags

from ..errors import SolveError
from .group import SampleGroup
from .triangular import SingularBlock

__all__ = ["SchurKKT", "SingularBlock"]


class _Product:
    """The pattern of H + diag(e) + P' diag(w) Q for patterns P (m x n1), Q (m x n2)
    over the same rows and an optional base pattern H (n1 x n2), with its data for
    every sample at once and each sample's CSR matrix."""

    def __init__(self, P, Q, base=None, diagonal=False):
        n1, n2 = P.shape[1], Q.shape[1]
        self.shape = (n1, n2)
        pp, qq = [], []
        q_by_row = {}
        for j, r in enumerate(Q.rows.tolist()):
            q_by_row.setdefault(r, []).append(j)
        for i, r in enumerate(P.rows.tolist()):
            for j in q_by_row.get(r, ()):
                pp.append(i)
                qq.append(j)
        self.pp, self.qq = np.array(pp, dtype=np.int64), np.array(qq, dtype=np.int64)
        self.rr = P.rows[self.pp] if len(pp) else np.zeros(0, dtype=np.int64)
        keys = [P.cols[self.pp] * n2 + Q.cols[self.qq]]
        if base is not None:
            keys.append(base.rows * n2 + base.cols)
        if diagonal:
            keys.append(np.arange(n1) * n2 + np.arange(n1))
        U = np.unique(np.concatenate(keys))
        self.n = len(U)
        self.pos_pair = np.searchsorted(U, keys[0])
        self.pos_base = np.searchsorted(U, keys[1]) if base is not None else None
        self.pos_diag = np.searchsorted(U, keys[-1]) if diagonal else None
        self.scatter = csr_matrix((np.ones(len(pp)), (np.arange(len(pp)), self.pos_pair)),
                                  shape=(len(pp), self.n))
        rows, self.indices = (U // n2), (U % n2).astype(np.int32)
        self.prow, self.pcol = rows.astype(np.int64), self.indices.astype(np.int64)
        self.indptr = np.concatenate(([0], np.cumsum(np.bincount(rows, minlength=n1)))).astype(np.int32)

    def data(self, Pd, Qd, w, base=None, diag=None):
        out = np.zeros((Pd.shape[0], self.n))
        if base is not None:
            out[:, self.pos_base] += base
        if diag is not None:
            out[:, self.pos_diag] += diag
        if len(self.pp):
            out += np.asarray(self.scatter.T @ (Pd[:, self.pp] * Qd[:, self.qq] * w[:, self.rr]).T).T
        return out

    def matrix(self, row):
        return csr_matrix((row, self.indices, self.indptr), shape=self.shape)


class SchurKKT:
    """Factorise and solve the structured primal-dual system; counts its seconds in
    ``seconds_factorise`` and ``seconds_backsolve``, its factorisations (one Cholesky
    factorisation of the reduced Hessian for each trial shift) and ``passes`` (the
    factorisations of every sample's block, one per point and diagonals)."""

    def __init__(self, blocks):
        b = blocks
        self.b = b
        self.seconds_factorise = 0.0
        self.seconds_backsolve = 0.0
        self.factorisations = 0
        self.ok = False
        self._refs = None
        self._singular = False
        self.passes = 0
        self.Pkk = _Product(b.JIy, b.JIy, base=b.Hyy, diagonal=True)
        self.Pku = _Product(b.JIy, b.JIu, base=b.Hyu)
        self.Puu = _Product(b.JIu, b.JIu)
        self.groups = [SampleGroup(b, self.Pkk, self.Pku, a, z) for a, z in b.groups]
        self.blocks = self.groups[0].solver   # the pattern's steps, the same in every group
        self._A_pattern = csr_matrix((np.ones(len(b.JA.rows)), (b.JA.rows, b.JA.cols)), shape=(b.n_y, b.n_u))

    def _each(self, fn):
        """The sums over the groups of fn(group)'s parts (a pair), fn run on the blocks'
        threads when there are several groups."""
        parts = self.b.map(fn, self.groups)
        return sum(p[0] for p in parts), sum(p[1] for p in parts)

    def factorise(self, D, Dx_u, Dx_y, Ds0, Dsk, dw):
        """Factorise at the derivative blocks ``D`` (SampleBlocks.derivatives) with
        diagonals Dx_u (n_u), Dx_y (S, n_y), Ds0 (m0i), Dsk (S, mki) and the Hessian
        shift ``dw``. Returns "ok" (the inertia is right), "indefinite" (T is not
        positive definite: shift more) or "singular" (J0 is rank deficient)."""
        t0 = _time.perf_counter()
        try:
            return self._factorise(D, Dx_u, Dx_y, Ds0, Dsk, dw)
        finally:
            self.factorisations += 1
            self.seconds_factorise += _time.perf_counter() - t0

    def _factorise(self, D, Dx_u, Dx_y, Ds0, Dsk, dw):
        # The samples' block factors and X = B^-1 A Z do not depend on dw, and the
        # reduced Hessian is T0 + dw T1: the samples are passed once per point and
        # diagonals, and each trial shift of an inertia correction costs one small
        # Cholesky factorisation (T1 is formed at the first nonzero shift).
        refs = (D, Dx_u, Dx_y, Ds0, Dsk)
        if self._refs is None or any(a is not b for a, b in zip(refs, self._refs)):
            self._refs = None
            self._prepare(D, Dx_u, Dx_y, Ds0, Dsk)
            self._refs = refs
        self.ok = False
        if self._singular:
            return "singular"
        if dw != 0.0 and self.T1 is None:
            self.T1 = self._shift_part()
        try:
            self.chol = sla.cho_factor(self.T0 + dw * self.T1 if dw != 0.0 else self.T0)
        except np.linalg.LinAlgError:
            return "indefinite"
        self.dw = dw
        self.D0 = Ds0 + dw
        self.Dk = Dsk + dw
        self.Wuu = (self.Wuu0 + dw * self.Wuu1).tocsr()
        Wkk_d, Wku_d = self.Wkk0_d + dw * self.Wkk1_d, self.Wku0_d + dw * self.Wku1_d
        for g in self.groups:
            g.set_shift(Wkk_d, Wku_d)
        self.ok = True
        return "ok"

    def _prepare(self, D, Dx_u, Dx_y, Ds0, Dsk):
        b = self.b
        self.passes += 1
        self.D = D
        self._singular = False
        self.T1 = None
        S, n_u, n_y, m0e = b.S, b.n_u, b.n_y, b.m0e
        if m0e:
            J = D["J0e"].toarray()
            Q, R = np.linalg.qr(J.T)
            d = np.abs(np.diag(R))
            if d.min() <= 1e-12 * max(1.0, d.max()):
                self._singular = True
                return
            self.Yb, self.R = Q, R
            Z = self._null_basis(J)
        else:
            self.Yb, self.R = np.zeros((n_u, 0)), np.zeros((0, 0))
            Z = np.eye(n_u)
        self._ones_k = np.ones_like(Dsk)
        Wuu0 = D["Huu"] + diags(Dx_u)
        Wuu1 = diags(np.ones(n_u))
        if b.m0i:
            J0i = D["J0i"]
            Wuu0 = Wuu0 + J0i.T @ diags(Ds0) @ J0i
            Wuu1 = Wuu1 + J0i.T @ J0i
        Wuu0 = Wuu0 + self.Puu.matrix(self.Puu.data(D["JIu"], D["JIu"], Dsk).sum(axis=0))
        Wuu1 = Wuu1 + self.Puu.matrix(self.Puu.data(D["JIu"], D["JIu"], self._ones_k).sum(axis=0))
        self.Wuu0, self.Wuu1 = Wuu0.tocsr(), Wuu1.tocsr()
        self.Wkk0_d = self.Pkk.data(D["JIy"], D["JIy"], Dsk, base=D["Hyy"], diag=Dx_y)
        self.Wkk1_d = self.Pkk.data(D["JIy"], D["JIy"], self._ones_k, diag=np.ones_like(Dx_y))
        self.Wku0_d = self.Pku.data(D["JIy"], D["JIu"], Dsk, base=D["Hyu"])
        self.Wku1_d = self.Pku.data(D["JIy"], D["JIu"], self._ones_k)
        # Z's columns in the order of the first diagonal block their A Z reaches (from
        # the pattern of A, the same for every sample): then B^-1 A Z is zero in each
        # block beyond its leading columns (a control of a later element moves no
        # earlier state), and the solve skips those zeros
        reach = (self._A_pattern @ (Z != 0)) > 0
        first = self.blocks.first_step(reach[None])
        order = np.argsort(first, kind="stable")
        Z = self.Z = np.ascontiguousarray(Z[:, order])
        lead = np.searchsorted(first[order], np.arange(self.blocks.n_steps), side="right")
        # T0 = Z' Wuu Z + sum_k (Xk' Wkk Xk - Z' Wuk Xk - Xk' Wku Z), X = B^-1 A Z
        XWX, C0 = self._each(lambda g: g.prepare(D, self.Wkk0_d, self.Wku0_d, Z, lead))
        T0 = XWX + Z.T @ (self.Wuu0 @ Z) - C0 - C0.T
        self.T0 = 0.5 * (T0 + T0.T)

    @staticmethod
    def _null_basis(J):
        """A basis of J's null space that keeps J's sparsity: the columns P [-J_B^-1 J_N; I]
        for basic columns J_B chosen by a column-pivoted QR factorisation (the best
        conditioned choice it finds). For a piecewise-constant control's ties (its values
        in an element equal) each column is one element's values: A Z is as sparse as
        A, which the solve of B^-1 A Z uses. (The LU solve keeps exact zeros where J_B
        is block diagonal after a permutation.)"""
        m, n = J.shape
        _, piv = sla.qr(J, mode="r", pivoting=True)
        basic, non = piv[:m], piv[m:]
        Z = np.zeros((n, n - m))
        Z[basic] = -sla.solve(J[:, basic], J[:, non])
        Z[non, np.arange(n - m)] = 1.0
        return Z

    def _shift_part(self):
        """T1, the reduced Hessian's part that multiplies the shift dw."""
        Z = self.Z
        XX, C1 = self._each(lambda g: g.shift_part(self.D, self.Wku1_d, Z))
        T1 = XX + Z.T @ (self.Wuu1 @ Z) - C1 - C1.T
        return 0.5 * (T1 + T1.T)

    def _suu_dot(self, v):
        """S_uu v, the Schur complement (before the null-space reduction) times v."""
        wa, ac = self._each(lambda g: g.suu_part(v))
        return self.Wuu @ v - wa - ac

    def solve(self, r1u, r1y, r2s0, r2sk, r30, r3k, r40, r4k):
        """The step (du, dY, ds0, dsk, dl0e, dlke, dl0i, dlki) for the right-hand sides
        (row blocks as in the module docstring, shared and per sample)."""
        if not self.ok:
            raise SolveError("the structured KKT system is not factorised")
        t0 = _time.perf_counter()
        b, D = self.b, self.D
        q0 = self.D0 * r40 + r2s0
        qk = self.Dk * r4k + r2sk
        ru0 = r1u + b.JIu.rmatvec(D["JIu"], qk).sum(axis=0)
        if b.m0i:
            ru0 += D["J0i"].T @ q0
        ry = r1y + b.JIy.rmatvec(D["JIy"], qk)
        wx, ag = self._each(lambda g: g.reduce(r3k, ry))
        ru = ru0 - wx - ag
        du = np.zeros(b.n_u)
        if b.m0e and np.any(r30):
            du = self.Yb @ sla.solve_triangular(self.R, r30, trans="T")
            rhs = ru - self._suu_dot(du)
        else:
            rhs = ru
        du = du + self.Z @ sla.cho_solve(self.chol, self.Z.T @ rhs)
        dY, dlke = np.empty_like(r1y), np.empty_like(r3k)
        wy, al = self._each(lambda g: g.expand(r3k, ry, du, dY, dlke))
        rest = ru0 - self.Wuu @ du - wy - al
        dsk = b.JIy.matvec(D["JIy"], dY) + b.JIu.matvec(D["JIu"], du) - r4k
        dl0e = sla.solve_triangular(self.R, self.Yb.T @ rest) if b.m0e else np.zeros(0)
        ds0 = (D["J0i"] @ du - r40) if b.m0i else np.zeros(0)
        dl0i = self.D0 * ds0 - r2s0
        dlki = self.Dk * dsk - r2sk
        self.seconds_backsolve += _time.perf_counter() - t0
        return du, dY, ds0, dsk, dl0e, dlke, dl0i, dlki
