"""The structured NLP: shared variables u, one block of variables y_k per sample.

    min f(u)   s.t.  c0(u) = 0,  dl0 <= d0(u) <= du0,                      (shared rows)
                     c(y_k, u; xi_k) = 0,  dl <= d(y_k, u; xi_k) <= du,     k = 1..S
                     bounds on u and on every y_k

Every sample's rows are the template's (:mod:`infmcm.structured.template`) at the
sample's xi_k, evaluated through PyNumero's AMPL interface. ``c`` has as many rows as
``y_k`` has entries (the sample's states are fixed by its own equations once u is: an
initial-value problem for each sample), which the KKT solve relies on
(:mod:`infmcm.structured.kkt`).

Vectors are kept as ``u`` (n_u,) and ``Y`` (S, n_y); per-sample row values as (S, rows).
"""

from __future__ import annotations

import time as _time

import numpy as np
import pyomo.environ as pyo
from pyomo.core.expr.visitor import identify_variables
from scipy.sparse import csc_matrix

from ..errors import ModelError
from .template import per_sample_variables
from .triangular import triangular_blocks


class _Pattern:
    """A fixed sparsity pattern taken out of a COO vector: ``matrix(data)`` builds the
    CSC matrix from the full COO data without sorting; ``matvec`` and ``rmatvec``
    multiply every sample's matrix at once (data (S, nnz) from ``take``)."""

    def __init__(self, sel, rows, cols, shape):
        from scipy.sparse import csr_matrix

        order = np.lexsort((rows, cols))
        self.sel = np.asarray(sel)[order]
        self.rows = np.asarray(rows)[order].astype(np.int64)
        self.cols = np.asarray(cols)[order].astype(np.int64)
        self.indices = self.rows.astype(np.int32)
        counts = np.bincount(self.cols, minlength=shape[1])
        self.indptr = np.concatenate(([0], np.cumsum(counts))).astype(np.int32)
        self.shape = shape
        k = len(self.sel)
        self._to_rows = csr_matrix((np.ones(k), (np.arange(k), self.rows)), shape=(k, shape[0]))
        self._to_cols = csr_matrix((np.ones(k), (np.arange(k), self.cols)), shape=(k, shape[1]))

    def take(self, full):
        return np.ascontiguousarray(full[..., self.sel])

    def matrix(self, data):
        """The matrix from this pattern's own data (``take``) of one sample."""
        return csc_matrix((data, self.indices, self.indptr), shape=self.shape)

    def matvec(self, d, x):
        """Every sample's M_k x_k: d (S, nnz), x (S, ncols) or (ncols,)."""
        xc = x[..., self.cols]
        return np.asarray(self._to_rows.T @ (d * xc).T).T

    def rmatvec(self, d, v):
        """Every sample's M_k' v_k: d (S, nnz), v (S, nrows)."""
        return np.asarray(self._to_cols.T @ (d * v[..., self.rows]).T).T


def _local(index_list, n):
    pos = np.full(n, -1, dtype=np.int64)
    pos[np.asarray(index_list, dtype=np.int64)] = np.arange(len(index_list))
    return pos


class SampleBlocks:
    """The template's PyNumero NLP, split into the shared part and one block a sample.

    Attributes: ``n_u``, ``n_y``, ``S``; row counts ``m0e``, ``m0i``, ``mki``; bounds
    ``u_lb, u_ub, y_lb, y_ub, d0_lb, d0_ub, dk_lb, dk_ub``; ``xi`` (S, dim) the samples;
    ``seconds_eval`` the seconds spent in function evaluations."""

    def __init__(self, tr, rp, rv, points, threads=1):
        from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

        self.tr = tr
        self.nlp = nlp = PyomoNLP(tr.pyomo)
        self.xi = np.asarray(points, dtype=float)
        self.S = self.xi.shape[0]
        pvars = nlp.get_pyomo_variables()
        self.pvars = pvars
        n = len(pvars)
        per = per_sample_variables(tr, rp)
        rv_ids = {id(rv[j]): j for j in rv}
        self.ixi = [(i, rv_ids[id(v)]) for i, v in enumerate(pvars) if id(v) in rv_ids]
        self.iu = np.array([i for i, v in enumerate(pvars) if id(v) not in per and id(v) not in rv_ids], dtype=np.int64)
        self.iy = np.array([i for i, v in enumerate(pvars) if id(v) in per], dtype=np.int64)
        self.n_u, self.n_y = len(self.iu), len(self.iy)
        if self.n_y == 0:
            raise ModelError(f"model '{tr.model.name}': no variable depends on the random parameter, so "
                             "there are no per-sample blocks to separate")
        shared = {id(pvars[i]) for i in self.iu}
        obj = nlp.get_pyomo_objective()
        bad = [v.name for v in identify_variables(obj.expr, include_fixed=False) if id(v) not in shared]
        if bad:
            raise ModelError(f"model '{tr.model.name}': the objective uses each sample's variables "
                             f"({bad[0]}, ...); the structured path takes an objective of the shared "
                             "variables only")
        self.x_template = nlp.init_primals().copy()
        for i, j in self.ixi:
            self.x_template[i] = 0.0
        # rows: per-sample where a column is a sample's variable or the random value
        jac = nlp.evaluate_jacobian()
        jr, jc = jac.row, jac.col
        kind = np.zeros(n, dtype=np.int8)  # 0 shared, 1 sample, 2 random value
        kind[self.iy] = 1
        for i, _ in self.ixi:
            kind[i] = 2
        m = nlp.n_constraints()
        per_row = np.zeros(m, dtype=bool)
        np.logical_or.at(per_row, jr, kind[jc] > 0)
        lb, ub = nlp.constraints_lb(), nlp.constraints_ub()
        eq = lb == ub
        self.c_rhs = np.where(eq, lb, 0.0)
        self.r0e = np.flatnonzero(~per_row & eq)
        self.r0i = np.flatnonzero(~per_row & ~eq)
        self.rke = np.flatnonzero(per_row & eq)
        self.rki = np.flatnonzero(per_row & ~eq)
        self.m0e, self.m0i, self.mki = len(self.r0e), len(self.r0i), len(self.rki)
        if len(self.rke) != self.n_y:
            raise ModelError(
                f"model '{tr.model.name}': each sample has {self.n_y} variables but {len(self.rke)} "
                "equations; the structured path takes samples whose variables its own equations "
                "fix once the shared variables are given (an initial-value problem per sample)")
        self._block_order(jr, jc, n, m)
        if self.diagonal_blocks is None:
            raise ModelError(f"model '{tr.model.name}': each sample's equations are structurally singular in "
                             "its variables (no matching of equations to variables), so they do not fix "
                             "the sample's states once the shared variables are given")
        # bounds
        xl, xu = nlp.primals_lb(), nlp.primals_ub()
        self.u_lb, self.u_ub = xl[self.iu], xu[self.iu]
        self.y_lb, self.y_ub = xl[self.iy], xu[self.iy]
        self.d0_lb, self.d0_ub = lb[self.r0i], ub[self.r0i]
        self.dk_lb, self.dk_ub = lb[self.rki], ub[self.rki]
        # Jacobian patterns
        pu, py = _local(self.iu, n), _local(self.iy, n)
        p0e, p0i, pke, pki = (_local(r, m) for r in (self.r0e, self.r0i, self.rke, self.rki))
        ku, ky = kind[jc] == 0, kind[jc] == 1

        def jpat(rowpos, colpos, colmask, shape):
            sel = np.flatnonzero((rowpos[jr] >= 0) & colmask)
            return _Pattern(sel, rowpos[jr[sel]], colpos[jc[sel]], shape)

        self.J0e = jpat(p0e, pu, ku, (self.m0e, self.n_u))
        self.J0i = jpat(p0i, pu, ku, (self.m0i, self.n_u))
        self.JB = jpat(pke, py, ky, (self.n_y, self.n_y))      # dc/dy: square
        self.JA = jpat(pke, pu, ku, (self.n_y, self.n_u))      # dc/du
        self.JIy = jpat(pki, py, ky, (self.mki, self.n_y))
        self.JIu = jpat(pki, pu, ku, (self.mki, self.n_u))
        hes = nlp.evaluate_hessian_lag()
        hr, hc = hes.row, hes.col
        kr, kc = kind[hr], kind[hc]

        def hpat(rowpos, colpos, mask, shape):
            sel = np.flatnonzero(mask)
            return _Pattern(sel, rowpos[hr[sel]], colpos[hc[sel]], shape)

        self.Huu = hpat(pu, pu, (kr == 0) & (kc == 0), (self.n_u, self.n_u))
        self.Hyy = hpat(py, py, (kr == 1) & (kc == 1), (self.n_y, self.n_y))
        self.Hyu = hpat(py, pu, (kr == 1) & (kc == 0), (self.n_y, self.n_u))
        self.m = m
        self.nnz_jac, self.nnz_hes = len(jr), len(hr)
        self.seconds_eval = 0.0
        self.evaluations = 0
        # PyNumero's Hessian is ASL's lower triangle, then its off-diagonal entries again
        # (the mirrored ones): read the triangle for every sample, mirror once
        ndiag = int(np.count_nonzero(hr == hc))
        self._nnz_lower = (len(hr) + ndiag) // 2
        low = self._nnz_lower
        self._mirror = np.flatnonzero(hr[:low] != hc[:low])
        if not (np.array_equal(hr[low:], hc[:low][self._mirror]) and np.array_equal(hc[low:], hr[:low][self._mirror])):
            raise ModelError("PyNumero's Hessian is not its lower triangle and the mirrored entries")
        self._set_threads(threads)

    def _set_threads(self, threads):
        """The samples in ``threads`` contiguous groups (``groups``, [(start, stop)]), one
        a thread, each evaluated through an AMPL interface of its own (a second
        PyomoNLP of the same template: the same variables and constraints in the same
        order, checked) and with its own buffers; ``map`` runs a function on each."""
        from concurrent.futures import ThreadPoolExecutor

        from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

        n = max(1, min(int(threads), self.S))
        cuts = np.linspace(0, self.S, n + 1).round().astype(int).tolist()
        self.groups = list(zip(cuts[:-1], cuts[1:]))
        names = [v.name for v in self.pvars]
        rows = [c.name for c in self.nlp.get_pyomo_constraints()]
        self._asls = [self.nlp._asl]
        for _ in range(n - 1):
            other = PyomoNLP(self.tr.pyomo)
            if ([v.name for v in other.get_pyomo_variables()] != names
                    or [c.name for c in other.get_pyomo_constraints()] != rows):
                raise ModelError(f"model '{self.tr.model.name}': a second PyNumero NLP of the template orders "
                                 "its variables or constraints differently; solve with sample_threads 1")
            self._asls.append(other._asl)
        self._bufs = [(self.x_template.copy(), np.zeros(self.m), np.zeros(self.m)) for _ in range(n)]
        lo, hi = np.zeros(self.m), np.zeros(self.m)
        self._asls[0].get_g_lower_bounds(lo)
        self._asls[0].get_g_upper_bounds(hi)
        self._g_rhs = np.where(lo == hi, hi, 0.0)   # PyNumero's right-hand sides of the equalities
        self._pool = ThreadPoolExecutor(n) if n > 1 else None

    def map(self, fn, items):
        """[fn(item)] for one item per group, on the groups' threads when there are several."""
        if self._pool is None:
            return [fn(x) for x in items]
        return list(self._pool.map(fn, items))

    def close(self):
        """Stop the groups' threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def _fill(self, x, u, y, k):
        """x, the template's full point, with the shared values u and sample k's y and xi."""
        x[self.iu] = u
        x[self.iy] = y
        for i, j in self.ixi:
            x[i] = self.xi[k, j]
        return x

    def _block_order(self, jr, jc, n, m):
        """Order each sample's variables and equations block-triangularly
        (:func:`~infmcm.structured.triangular.triangular_blocks`): the diagonal blocks are
        then contiguous ranges, which the solves over all samples read as slices. Sets
        ``diagonal_blocks`` ([(start, stop)]), None when dc/dy is structurally singular."""
        pr, pc = _local(self.rke, m), _local(self.iy, n)
        sel = (pr[jr] >= 0) & (pc[jc] >= 0)
        blocks = triangular_blocks(pr[jr[sel]], pc[jc[sel]], self.n_y)
        if blocks is None:
            self.diagonal_blocks = None
            return
        self.iy = self.iy[np.concatenate([v for v, _ in blocks])]
        self.rke = self.rke[np.concatenate([c for _, c in blocks])]
        ends = np.cumsum([len(v) for v, _ in blocks])
        self.diagonal_blocks = list(zip([0, *ends[:-1].tolist()], ends.tolist()))

    # ------------------------------------------------------------------ start point
    def start(self):
        """(u, Y): the template's start values, the same for every sample."""
        x = self.x_template
        u = np.nan_to_num(x[self.iu].copy())
        Y = np.tile(np.nan_to_num(x[self.iy]), (self.S, 1))
        return u, Y

    def simulate(self, u, Y, tol=1e-10, max_iter=50):
        """Each sample's variables solved from its own equations c(y_k, u; xi_k) = 0 at
        the shared values ``u``: a start on which every sample is feasible, so that the
        linearisation of its dynamics is that of a real trajectory (around the start
        values of an epidemic, constant states, it grows like e^(40) over the horizon).
        The samples go in the order of their first coordinate; each starts with damped
        Newton on all its equations from its neighbour's solution, and where that fails
        (the first sample, or a neighbour too far) solves them block by block in their
        block-triangular order (for an initial-value problem, element by element in
        time) from ``Y``. A sample that fails both ways keeps its start values;
        returns (Y, number solved)."""
        t0 = _time.perf_counter()
        nlp = self.nlp
        blocks = [(np.arange(a, z), np.arange(a, z)) for a, z in self.diagonal_blocks]
        Y = Y.copy()
        lo, hi = self.y_lb, self.y_ub
        solved, prev = 0, None
        everything = [(np.arange(self.n_y), np.arange(self.n_y))]
        for k in np.argsort(self.xi[:, 0], kind="stable"):
            y = None
            if prev is not None:
                y = self._newton(u, prev.copy(), k, everything, tol, max_iter, sparse=True)
            if y is None:
                y = self._newton(u, Y[k].copy(), k, blocks, tol, max_iter, sparse=False)
            if y is not None and np.all(y >= lo - 1e-9) and np.all(y <= hi + 1e-9):
                Y[k] = y
                prev = y
                solved += 1
        self.seconds_eval += _time.perf_counter() - t0
        return Y, solved

    def _newton(self, u, y, k, blocks, tol, max_iter, sparse):
        """Damped Newton on sample k's equations, block by block; the solution or None."""
        from scipy.sparse.linalg import splu

        nlp = self.nlp

        def resid(y):
            nlp.set_primals(self._x(u, y, k))
            return (nlp.evaluate_constraints() - self.c_rhs)[self.rke]

        for vs, cs in blocks:
            r = resid(y)[cs]
            nr = np.abs(r).max()
            for _ in range(max_iter):
                if nr <= tol:
                    break
                B = self.JB.matrix(self.JB.take(nlp.evaluate_jacobian().data))
                try:
                    if sparse:
                        dy = -splu(B).solve(r)
                    else:
                        dy = -np.linalg.solve(B.tocsr()[cs][:, vs].toarray(), r)
                except (RuntimeError, np.linalg.LinAlgError):
                    return None
                alpha = 1.0
                while alpha > 1e-8:
                    yt = y.copy()
                    yt[vs] += alpha * dy
                    rt = resid(yt)[cs]
                    nt = np.abs(rt).max()
                    if np.isfinite(nt) and nt < (1 - 1e-4 * alpha) * nr:
                        break
                    alpha *= 0.5
                else:
                    return None
                y, r, nr = yt, rt, nt
                nlp.set_primals(self._x(u, y, k))
            if nr > tol:
                return None
        return y

    def _x(self, u, y, k):
        return self._fill(self.x_template, u, y, k)

    # ------------------------------------------------------------------ evaluations
    def objective(self, u):
        t0 = _time.perf_counter()
        self.nlp.set_primals(self._x(u, self.x_template[self.iy], 0))
        f = float(self.nlp.evaluate_objective())
        self.seconds_eval += _time.perf_counter() - t0
        return f

    def gradient(self, u):
        t0 = _time.perf_counter()
        self.nlp.set_primals(self._x(u, self.x_template[self.iy], 0))
        g = self.nlp.evaluate_grad_objective()[self.iu]
        self.seconds_eval += _time.perf_counter() - t0
        return g

    def constraints(self, u, Y):
        """(c0e, d0, ce (S, n_y), dk (S, mki)): equality residuals (value - rhs) and
        inequality values."""
        t0 = _time.perf_counter()
        ce = np.empty((self.S, self.n_y))
        dk = np.empty((self.S, self.mki))
        first = []

        def group(i):
            (a, z), asl, (x, g, _) = self.groups[i], self._asls[i], self._bufs[i]
            for k in range(a, z):
                asl.eval_g(self._fill(x, u, Y[k], k), g)
                c = g - self._g_rhs
                if k == 0:
                    first.append((c[self.r0e], c[self.r0i]))
                ce[k] = c[self.rke]
                dk[k] = c[self.rki]

        self.map(group, range(len(self.groups)))
        c0e, d0 = first[0]
        self.seconds_eval += _time.perf_counter() - t0
        self.evaluations += 1
        return c0e, d0, ce, dk

    def derivatives(self, u, Y, sigma, l0e, lke, l0i, lki):
        """Jacobian and Lagrangian Hessian (L = sigma f + lambda' c + lambda' d) at every
        sample: a dict with the shared matrices ``J0e``, ``J0i``, ``Huu`` (sigma f and
        the shared rows, plus every sample's u-u part) and each pattern's data for all
        samples, (S, nnz): ``B`` (dc/dy), ``A`` (dc/du), ``JIy``, ``JIu`` (dd/dy, dd/du),
        ``Hyy``, ``Hyu``."""
        t0 = _time.perf_counter()
        S = self.S
        jac = np.empty((S, self.nnz_jac))
        low = np.empty((S, self._nnz_lower))
        # PyNumero's AMPL interface called directly (PyomoNLP's methods copy and rebuild
        # a matrix each call, which costs more than one sample's evaluation); its Hessian
        # needs the objective and the constraints evaluated at the same point first

        def group(i):
            (a, z), asl, (x, g, duals) = self.groups[i], self._asls[i], self._bufs[i]
            for k in range(a, z):
                self._fill(x, u, Y[k], k)
                asl.eval_g(x, g)
                asl.eval_jac_g(x, jac[k])
                asl.eval_f(x)
                duals[:] = 0.0
                duals[self.rke], duals[self.rki] = lke[k], lki[k]
                asl.eval_hes_lag(x, duals, low[k], obj_factor=0.0)

        self.map(group, range(len(self.groups)))
        # the objective and the shared rows' part, once (at the first sample's values)
        x, g, duals = self._bufs[0]
        self._fill(x, u, Y[0], 0)
        asl = self._asls[0]
        asl.eval_g(x, g)
        asl.eval_f(x)
        duals[:] = 0.0
        duals[self.r0e], duals[self.r0i] = l0e, l0i
        h0 = np.empty(self._nnz_lower)
        asl.eval_hes_lag(x, duals, h0, obj_factor=float(sigma))
        hes = np.concatenate([low, low[:, self._mirror]], axis=1)
        h0 = np.concatenate([h0, h0[self._mirror]])
        out = {
            "J0e": self.J0e.matrix(self.J0e.take(jac[0])), "J0i": self.J0i.matrix(self.J0i.take(jac[0])),
            "Huu": self.Huu.matrix(self.Huu.take(h0 + hes.sum(axis=0))),
        }
        for key, pat in (("B", self.JB), ("A", self.JA), ("JIy", self.JIy), ("JIu", self.JIu)):
            out[key] = pat.take(jac)
        out["Hyy"], out["Hyu"] = self.Hyy.take(hes), self.Hyu.take(hes)
        self.seconds_eval += _time.perf_counter() - t0
        return out

    # ------------------------------------------------------------------ results
    def load(self, u, Y, k):
        """Put sample ``k``'s values (and the shared ones) into the template's Pyomo variables."""
        x = self._x(u, Y[k], k)
        for i, v in enumerate(self.pvars):
            v.set_value(float(x[i]), skip_validation=True)
        self.tr.refresh_derivative_values()

    def objective_value(self, u):
        return self.objective(u)


def value_of(v):
    return np.nan if v.value is None else float(pyo.value(v))
