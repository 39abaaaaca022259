"""Vectorised measure kernels: E_w[F(integral g(z(t), theta, t, w) dt, theta, w)] as one block.

The pattern: an expectation with no free parameter whose body F contains one integral
over an interval parameter tau; the integrand g depends on infinite variables over tau
alone (z), finite variables (theta), tau and w; F outside the integral depends on w and
theta only. Nothing in it is specific to any application: any DSL expression of that
shape gets the kernel.

With q_i the quadrature weights and p_j the sample weights,

    E_j = sum_i q_i g(z_i, theta, t_i, w_j),     R = sum_j p_j F(E_j, theta, w_j).

The integrand is evaluated for all (i, j) at once with second-order forward jets
(:mod:`infmcm.transcribe.jets`), so gradients and Hessians are exact. With numba
installed (``backend="auto"`` or ``"numba"``) the same jets come from a loop compiled
from the integrand's tree (:mod:`infmcm.transcribe.compiled`), which skips structurally
zero derivative entries, hoists what does not depend on the sample or the time, and on
large grids runs the time points on numba's threads; the
numpy jets (``backend="numpy"``) remain the reference and the fallback. The Hessian uses
the structure: with G_j = dE_j/du (a row over the inputs u = (z_1..z_N, theta)),

    d2R/du2 = G^T diag(p F'') G                    (dense, one matrix product)
            + sum_j p_j F'_j d2E_j/du2             (block diagonal over time points,
                                                     plus the theta rows)
            + F' theta cross terms + sum_j p_j d2F/dtheta2.

The block joins the Pyomo model as a PyNumero ``ExternalGreyBoxBlock`` whose inputs are
the model's own variables; the dynamics stay in Pyomo.DAE.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy import sparse

from ..dsl.expressions import Add, Const, Div, Mul, Neg, walk
from ..dsl.measures import Expectation, Integral, Measure
from ..dsl.parameters import InfiniteParameter, Parameter, RandomComponent, RandomParameter
from ..dsl.variables import Deriv, InfiniteVar, PointEval, Var
from ..errors import TranscriptionError
from .jets import Jet, JetEvaluator

#: The default form picks the kernel when (time points with weight) x samples >= this.
KERNEL_MIN_POINTS = 2000

#: ``parallel="auto"`` runs the compiled integrand on numba's threads from this many
#: (time point, sample) pairs (one vehicle, 144 x 512: 22.0 / 12.0 ms for the jets /
#: values on one thread, 11.6 / 5.9 ms on two); smaller grids stay serial, where the
#: threads' start-up would cost more than they save and compiling takes longer.
PARALLEL_MIN_POINTS = 20000


def match(measure):
    """(integral, z_vars, thetas) if ``measure`` has the kernel's shape, else None."""
    if not isinstance(measure, Expectation) or measure.params:
        return None
    w = measure.parameter
    inner = [n for n in walk(measure.body) if isinstance(n, Measure)]
    if len(inner) != 1 or not isinstance(inner[0], Integral):
        return None
    integ = inner[0]
    tau = integ.parameter
    z, thetas = [], []
    for n in walk(integ.body):
        if isinstance(n, (Measure, Deriv, PointEval)):
            return None
        if isinstance(n, InfiniteVar):
            if len(n.parameters) != 1 or n.parameters[0] is not tau:
                return None
            z.append(n)
        elif isinstance(n, Var):
            thetas.append(n)
        elif isinstance(n, (InfiniteParameter, RandomParameter)) and n is not tau and n is not w:
            return None
        elif isinstance(n, RandomComponent) and n.parameter is not w:
            return None
    # F outside the integral: w, finite variables and data only
    stack, seen = [measure.body], set()
    while stack:
        n = stack.pop()
        if id(n) in seen or n is integ:
            continue
        seen.add(id(n))
        if isinstance(n, (InfiniteVar, Deriv, PointEval, Measure, InfiniteParameter)):
            return None
        if isinstance(n, RandomParameter) and n is not w:
            return None
        if isinstance(n, RandomComponent) and n.parameter is not w:
            return None
        if isinstance(n, Var):
            thetas.append(n)
        stack.extend(n.children)
    order = lambda c: c._order
    z = sorted({id(v): v for v in z}.values(), key=order)
    thetas = sorted({id(v): v for v in thetas}.values(), key=order)
    return integ, z, thetas


class IntegralExpectationKernel:
    """Value, gradient and Hessian of R(u) for one matched measure on a transcription grid.

    ``backend``: "numpy" (jets on arrays), "numba" (the compiled integrand), or "auto"
    (numba if it imports). :attr:`backend` tells which one is in use: an integrand the
    compiler has no rule for falls back to numpy with a RuntimeWarning naming the node.

    ``parallel`` (numba backend): True runs the compiled loop over the time points on
    numba's threads (``NUMBA_NUM_THREADS``, default one per core; the same results to the
    bit), False on one, "auto" (default) on the threads when there is more than one and
    the grid has at least :data:`PARALLEL_MIN_POINTS` pairs. :attr:`parallel` tells."""

    def __init__(self, measure, integ, z, thetas, times, qweights, points, pweights, chunk=None,
                 backend="auto", parallel="auto"):
        self.measure, self.integ, self.z, self.thetas = measure, integ, z, thetas
        keep = np.asarray(qweights) != 0.0
        self.times = np.asarray(times, dtype=float)[keep]
        self.q = np.asarray(qweights, dtype=float)[keep]
        self.keep = keep
        self.points = np.asarray(points, dtype=float)
        self.p = np.asarray(pweights, dtype=float)
        self.N, self.Kz, self.nth = len(self.times), len(z), len(thetas)
        self.n = self.N * self.Kz + self.nth
        K = self.Kz + self.nth
        # The jets of a chunk hold about k^2 N chunk doubles per node (k the variables
        # one term depends on, often 3-4 whatever the fleet): chunks of about 8000 / N
        # samples keep them in the processor's cache (measured at 41 x 512: 66 ms per
        # evaluation with 64 samples a chunk, 91 ms with all 512 in one).
        self.chunk = chunk or int(min(len(self.p), max(16, round(8000 / max(1, self.N)))))
        self._u = None
        self._cache = None
        self._jets = None  # (u, the jets of each chunk) from value(), for evaluate(u)
        self._buffers = {}  # the jets' arrays of each chunk (:meth:`_compiled_jets`)
        self._compiled = None
        #: seconds spent generating the source and compiling it (or loading numba's cache)
        self.compile_seconds = 0.0
        if parallel not in ("auto", True, False):
            raise TranscriptionError(f"kernel parallel must be 'auto', True or False, not {parallel!r}")
        self.parallel = parallel
        self.backend = self._choose_backend(backend)
        if self.backend == "numpy":
            self.parallel = False
        if self.backend == "numba" and not chunk:
            # the compiled jets hold only the structurally nonzero entries, one double per
            # entry and grid point: larger chunks cost little memory and amortise the
            # per-chunk matrix products (1 vehicle, 80 x 512: 256 or 512 a chunk is about
            # twice as fast as 100)
            self.chunk = int(min(len(self.p), 512))

    def describe(self):
        """The kernel's inputs and backend, in words (Results.kernels, the solve log)."""
        names = ", ".join(v.name for v in self.z)
        th = f" and {', '.join(v.name for v in self.thetas)}" if self.thetas else ""
        threads = ", threaded" if self.parallel else ""
        return (f"{self.n} inputs ({names} at {self.N} time points{th}); {len(self.p)} samples; "
                f"{self.backend}{threads}")

    # ---------------------------------------------------------------- backends
    def _choose_backend(self, backend):
        """"numpy": jets on arrays (:mod:`jets`); "numba": the integrand compiled by
        :mod:`compiled`; "auto": numba if it imports, else numpy. An integrand the
        generator has no rule for falls back to numpy with a warning naming the node."""
        from . import compiled

        if backend not in ("auto", "numpy", "numba"):
            raise TranscriptionError(f"kernel backend must be 'auto', 'numpy' or 'numba', not {backend!r}")
        if backend == "numpy":
            return "numpy"
        if not compiled.available():
            if backend == "numba":
                raise TranscriptionError("kernel backend 'numba' needs numba: pip install numba")
            return "numpy"
        if self.parallel == "auto":
            import numba

            self.parallel = (numba.config.NUMBA_NUM_THREADS > 1
                             and self.N * len(self.p) >= PARALLEL_MIN_POINTS)
        t0 = time.perf_counter()
        try:
            # always the threaded source (prange): numba writes the loop body as a
            # function of its own, where LLVM vectorises the derivative loop (case 1, one
            # thread: 8.20 against 17.96 ms a fill, benchmarks/kernel_fill.py and its
            # --serial-source); without threads it runs on one (:meth:`_run`), the same
            # results to the bit
            source, params = compiled.generate(self.integ.body, self._leaf_kind, self.Kz,
                                               self.Kz + self.nth, parallel=True)
        except compiled.Unsupported as err:
            warnings.warn(f"the numba kernel backend cannot compile the node '{err.node}' "
                          f"({err}); using the numpy jets", RuntimeWarning, stacklevel=3)
            return "numpy"
        try:
            mod, _ = compiled.load(source)
        except Exception as err:  # numba's typing or lowering errors
            warnings.warn(f"numba failed to compile the kernel integrand ({type(err).__name__}: "
                          f"{err}); using the numpy jets", RuntimeWarning, stacklevel=3)
            return "numpy"
        self.compile_seconds = time.perf_counter() - t0
        self._compiled = (mod, params)
        return "numba"

    def _leaf_kind(self, n):
        """The compiled backend's view of the leaves of :meth:`_leaf_g` (same order)."""
        tau, w = self.integ.parameter, self.measure.parameter
        if isinstance(n, InfiniteVar):
            return ("z", [id(v) for v in self.z].index(id(n)))
        if isinstance(n, Var):
            return ("theta", [id(v) for v in self.thetas].index(id(n)))
        if isinstance(n, Parameter):
            return ("param", n)
        if n is tau:
            return ("tau", None)
        if isinstance(n, RandomComponent):
            return ("w", n.index)
        if n is w:
            return ("w", 0)
        return None

    def _inputs(self, zvals, theta, pts):
        mod, params = self._compiled
        return (np.ascontiguousarray(zvals, dtype=float), np.ascontiguousarray(theta, dtype=float),
                np.array([p.value for p in params], dtype=float), self.times,
                np.ascontiguousarray(pts, dtype=float))

    def _compiled_jets(self, zvals, theta, pts, slot):
        """The compiled integrand's jets, compact: gv (N, M), gg (len(GKEYS), N, M),
        gh (len(HPAIRS), N, M) (see :mod:`compiled`), written into the arrays kept for
        the chunk ``slot`` (its first sample) and overwritten by its next fill, instead
        of new ones (about 6 MB a chunk on the mission: fresh pages to fault in at every
        IPOPT evaluation); the caller must be done with the chunk's previous jets."""
        mod = self._compiled[0]
        N, M = self.N, len(pts)
        kept = self._buffers.get(slot)
        if kept is None or kept[0].shape != (N, M):
            kept = self._buffers[slot] = (np.empty((N, M)), np.empty((len(mod.GKEYS), N, M)),
                                          np.empty((len(mod.HPAIRS), N, M)))
        gv, gg, gh = kept
        self._run(mod.fill, *self._inputs(zvals, theta, pts), gv, gg, gh)
        return gv, gg, gh

    def _run(self, driver, *args):
        """A compiled driver on numba's threads, or on one without :attr:`parallel`
        (numba's thread count is the calling thread's own, restored after)."""
        if self.parallel:
            return driver(*args)
        import numba

        was = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            return driver(*args)
        finally:
            numba.set_num_threads(was)

    def _G_compact(self, gg, M):
        """G = dE_j/du (M, n) from the compact gradient of the compiled integrand."""
        N, Kz, n = self.N, self.Kz, self.n
        mod = self._compiled[0]
        G = np.zeros((M, n))
        cols = np.array([k if k < Kz else -1 for k in mod.GKEYS], dtype=np.int64)
        mod.scatter_gradient(gg, self.q, cols, G)
        for p, k in enumerate(mod.GKEYS):
            if k >= Kz:
                G[:, N * Kz + k - Kz] = self.q @ gg[p]
        return G

    def _grad_compact(self, gg, fI):
        """G^T fI (n,) from the compact gradient of the compiled integrand, without G:
        G[j, i Kz + k] = q_i gg[p, i, j] over the infinite variable k, and q^T gg[p] in a
        finite variable's column."""
        N, Kz = self.N, self.Kz
        out = np.zeros(self.n)
        gf = gg @ fI  # (len(GKEYS), N)
        for p, k in enumerate(self._compiled[0].GKEYS):
            if k < Kz:
                out[k: N * Kz: Kz] += self.q * gf[p]
            else:
                out[N * Kz + k - Kz] += self.q @ gf[p]
        return out

    def _integrand(self, zvals, theta, pts):
        """gv (N, M), gg (K, N, M), gh (K, K, N, M) or None: the integrand's jets (numpy)."""
        N, K, M = self.N, self.Kz + self.nth, len(pts)
        gj = JetEvaluator(self._leaf_g(zvals, theta, pts)).evaluate(self.integ.body)
        gv = np.broadcast_to(gj.v, (N, M))
        gj.v = gv
        gd, hd = gj.dense(K)
        gg = np.broadcast_to(gd, (K, N, M))
        gh = None if gj.h is None else np.broadcast_to(hd, (K, K, N, M))
        return gv, gg, gh

    def _integrand_values(self, zvals, theta, pts):
        N, M = self.N, len(pts)
        if self.backend == "numba":
            gv = np.empty((N, M))
            self._run(self._compiled[0].values, *self._inputs(zvals, theta, pts), gv)
            return gv
        gj = JetEvaluator(self._leaf_g(zvals, theta, pts, seeds=False)).evaluate(self.integ.body)
        return np.broadcast_to(gj.v, (N, M))

    # ---------------------------------------------------------------- evaluation
    def _leaf_g(self, zvals, theta, pts, seeds=True):
        index_z = {id(v): k for k, v in enumerate(self.z)}
        index_t = {id(v): k for k, v in enumerate(self.thetas)}
        tau, w = self.integ.parameter, self.measure.parameter

        def seeded(v, k):
            if not seeds:
                return Jet(v)
            # the gradient always has the grid's two axes, so broadcasting keeps the
            # variable axis first
            return Jet(v, np.ones((1, 1, 1)), None, (k,))

        def leaf(n):
            if isinstance(n, InfiniteVar):
                k = index_z[id(n)]
                return seeded(zvals[:, k][:, None], k)
            if isinstance(n, Var):
                k = self.Kz + index_t[id(n)]
                return seeded(np.asarray(theta[index_t[id(n)]]), k)
            if isinstance(n, Parameter):
                return Jet(np.asarray(n.value))
            if n is tau:
                return Jet(self.times[:, None])
            if isinstance(n, RandomComponent):
                return Jet(pts[:, n.index][None, :])
            if n is w:
                return Jet(pts[:, 0][None, :])
            return None

        return leaf

    def _leaf_f(self, E, theta, pts, seeds=True):
        index_t = {id(v): k for k, v in enumerate(self.thetas)}
        w = self.measure.parameter

        def seeded(v, k):
            if not seeds:
                return Jet(v)
            return Jet(v, np.ones((1, 1)), None, (k,))  # variable axis, sample axis

        def leaf(n):
            if n is self.integ:
                return seeded(E, 0)
            if isinstance(n, Var):
                return seeded(np.asarray(theta[index_t[id(n)]]), 1 + index_t[id(n)])
            if isinstance(n, Parameter):
                return Jet(np.asarray(n.value))
            if isinstance(n, RandomComponent):
                return Jet(pts[:, n.index])
            if n is w:
                return Jet(pts[:, 0])
            return None

        return leaf

    def value(self, u):
        """R alone at inputs u (IPOPT's line-search trials). The numba backend computes the
        integrand's jets here and keeps them for :meth:`evaluate` at the same u: IPOPT
        asks for the derivatives at the trial point it accepts, and the jets cost about
        1.4 times the plain values (which they include), so an accepted trial saves the
        values' pass (case 1, 144 x 512: 14 of 34 ms)."""
        u = np.asarray(u, dtype=float)
        if self._u is not None and np.array_equal(u, self._u):
            return self._cache[0]
        N, Kz = self.N, self.Kz
        zvals = u[: N * Kz].reshape(N, Kz)
        theta = u[N * Kz:]
        R = 0.0
        if self.backend == "numba":
            chunks = []
            for a in range(0, len(self.p), self.chunk):
                pts = self.points[a:a + self.chunk]
                jets = self._compiled_jets(zvals, theta, pts, a)
                chunks.append(jets)
                E = self.q @ jets[0]
                fj = JetEvaluator(self._leaf_f(E, theta, pts, seeds=False)).evaluate(self.measure.body)
                R += float(self.p[a:a + self.chunk] @ np.broadcast_to(fj.v, (len(pts),)))
            self._jets = (u.copy(), chunks)
            return R
        step = max(self.chunk, 4096)
        for a in range(0, len(self.p), step):
            pts = self.points[a:a + step]
            pw = self.p[a:a + step]
            E = self.q @ self._integrand_values(zvals, theta, pts)
            fj = JetEvaluator(self._leaf_f(E, theta, pts, seeds=False)).evaluate(self.measure.body)
            R += float(pw @ np.broadcast_to(fj.v, (len(pw),)))
        return R

    def evaluate(self, u, project=None, project_gradients=None):
        """(R, gradient (n,), Hessian (n, n)) at inputs u = (z by time then variable, theta).

        ``project``: a matrix P (n, m); the Hessian returned is then P^T H P (m, m),
        assembled in the m columns (the dense part as (G P)^T D (G P), the block-diagonal
        part block by block) without forming H; the gradient stays the one over u.
        ``project_gradients`` (numba backend, with ``project``): a callable giving G P
        (M, m) from the chunk's compact integrand gradients gg (len(GKEYS), N, M), for a
        P whose structure it knows (:class:`IntegratedStatesKernel`): G (M, n) itself
        is then never formed. Projected results are not cached."""
        u = np.asarray(u, dtype=float)
        if project is None and self._u is not None and np.array_equal(u, self._u):
            return self._cache
        N, Kz, nth, n = self.N, self.Kz, self.nth, self.n
        P = None if project is None else np.asarray(project, dtype=float)
        if P is not None and P.shape[0] != n:
            raise TranscriptionError(f"kernel projection has {P.shape[0]} rows for {n} inputs")
        m = n if P is None else P.shape[1]
        zvals = u[: N * Kz].reshape(N, Kz)
        theta = u[N * Kz:]
        R = 0.0
        grad = np.zeros(n)
        H = np.zeros((m, m))
        ctP = np.zeros((m, nth)) if P is not None else None
        kept = self._jets[1] if self._jets is not None and np.array_equal(u, self._jets[0]) else None
        self._jets = None
        block = np.zeros((N, Kz, Kz))
        cross = np.zeros((N, Kz, nth))
        tt = np.zeros((nth, nth))
        numba = self.backend == "numba"
        for c, a in enumerate(range(0, len(self.p), self.chunk)):
            pts = self.points[a:a + self.chunk]
            pw = self.p[a:a + self.chunk]
            M = len(pw)
            if kept is not None:
                gv, gg, gh = kept[c]
            elif numba:
                gv, gg, gh = self._compiled_jets(zvals, theta, pts, a)
            else:
                gv, gg, gh = self._integrand(zvals, theta, pts)
            E = self.q @ gv  # (M,)
            fj = JetEvaluator(self._leaf_f(E, theta, pts)).evaluate(self.measure.body)
            KF = 1 + nth
            fv = np.broadcast_to(fj.v, (M,))
            fj.v = fv
            fgd, fhd = fj.dense(KF)
            fg = np.broadcast_to(fgd, (KF, M))
            fh = np.broadcast_to(fhd, (KF, KF, M))
            R += float(pw @ fv)
            fI = pw * fg[0]
            if numba and P is not None and project_gradients is not None:
                grad += self._grad_compact(gg, fI)
                GP = project_gradients(gg)
            else:
                # G: dE_j/du, (M, n)
                if numba:
                    G = self._G_compact(gg, M)
                else:
                    G = np.empty((M, n))
                    G[:, : N * Kz] = (self.q[None, :, None] * np.transpose(gg[:Kz], (2, 1, 0))).reshape(M, N * Kz)
                    G[:, N * Kz:] = np.einsum("i,kij->jk", self.q, gg[Kz:]) if nth else np.zeros((M, 0))
                grad += G.T @ fI
                GP = G if P is None else G @ P
            if nth:
                grad[N * Kz:] += fg[1:] @ pw
            H += (GP.T * (pw * fh[0, 0])) @ GP
            if nth:
                # F_I,theta cross terms
                ct = GP.T @ (pw[:, None] * fh[0, 1:].T)  # (m, nth)
                if P is None:
                    H[:, N * Kz:] += ct
                    H[N * Kz:, :] += ct.T
                else:
                    ctP += ct
                tt += np.einsum("j,abj->ab", pw, fh[1:, 1:])
            if numba:
                # sum_j p_j F'_j q_i d2g_ij for each structurally nonzero pair (k, l)
                pairs = self._compiled[0].HPAIRS
                if pairs:
                    S = (gh.reshape(len(pairs) * N, M) @ fI).reshape(len(pairs), N) * self.q
                    for p, (k, l) in enumerate(pairs):
                        if l < Kz:
                            block[:, k, l] += S[p]
                            if k != l:
                                block[:, l, k] += S[p]
                        elif k < Kz:
                            cross[:, k, l - Kz] += S[p]
                        else:
                            a_, b_ = k - Kz, l - Kz
                            tt[a_, b_] += S[p].sum()
                            if a_ != b_:
                                tt[b_, a_] += S[p].sum()
            elif gh is not None:
                wq = fI  # p_j F'_j
                block += np.einsum("j,i,klij->ikl", wq, self.q, gh[:Kz, :Kz])
                if nth:
                    cross += np.einsum("j,i,kmij->ikm", wq, self.q, gh[:Kz, Kz:])
                    tt += np.einsum("j,i,abij->ab", wq, self.q, gh[Kz:, Kz:])
        if P is not None:
            # P^T (block diagonal + theta rows) P, block by block
            Pz, Pt = P[: N * Kz], P[N * Kz:]
            BP = np.einsum("ikl,ilv->ikv", block, Pz.reshape(N, Kz, m)).reshape(N * Kz, m)
            H += Pz.T @ BP
            if nth:
                Y = ctP + Pz.T @ cross.reshape(N * Kz, nth)  # (m, nth)
                YP = Y @ Pt
                H += YP + YP.T + Pt.T @ tt @ Pt
            return R, grad, H
        for i in range(N):
            s = slice(i * Kz, (i + 1) * Kz)
            H[s, s] += block[i]
            if nth:
                H[s, N * Kz:] += cross[i]
                H[N * Kz:, s] += cross[i].T
        if nth:
            H[N * Kz:, N * Kz:] += tt
        self._u = u.copy()
        self._cache = (R, grad, H)
        return self._cache


def _odes(t, tau):
    """{id(v): (v, [rhs, ...])}: the right-hand sides of the model's ``deriv(v, tau) == rhs``
    (either side) for each InfiniteVar v."""
    odes = {}
    for c in t.model.constraints:
        rel = getattr(c, "relation", None)
        if rel is None or rel.op != "==":
            continue
        for lhs, rhs in ((rel.lhs, rel.rhs), (rel.rhs, rel.lhs)):
            if isinstance(lhs, Deriv) and lhs.parameter is tau and isinstance(lhs.target, InfiniteVar):
                odes.setdefault(id(lhs.target), (lhs.target, []))[1].append(rhs)
    return odes


def integrators(t, integ, z):
    """({k: rhs}, C): the kernel inputs z[k] that the time scheme integrates explicitly
    from the others, and the scheme's integration map C on tau's grid
    (:func:`~infmcm.transcribe.quadrature.cumulative_matrix`: Radau collocation,
    backward differences; ({}, None) for the other schemes). z[k] qualifies when the
    model holds exactly one ``deriv(z[k], tau) == rhs`` (either side) and ``rhs``
    depends only on other kernel inputs at the same time point (none of them itself
    such a state), finite variables, parameters and tau."""
    tau = integ.parameter
    C = t.cumulative_matrix(tau)
    if C is None:
        return {}, None
    zid = {id(v): k for k, v in enumerate(z)}
    odes = {zid[i]: rhss for i, (_, rhss) in _odes(t, tau).items() if i in zid}
    found = {}
    for k, rhss in odes.items():
        if len(rhss) != 1 or z[k].piecewise is not None:
            continue
        uses, ok = set(), True
        for n in walk(rhss[0]):
            if isinstance(n, (Measure, Deriv, PointEval, RandomParameter, RandomComponent)):
                ok = False
            elif isinstance(n, InfiniteVar):
                if id(n) not in zid or zid[id(n)] == k:
                    ok = False
                else:
                    uses.add(zid[id(n)])
            elif isinstance(n, InfiniteParameter) and n is not tau:
                ok = False
        if ok:
            found[k] = (rhss[0], uses)
    return {k: rhs for k, (rhs, uses) in found.items() if not uses & found.keys()}, C


class IntegratedStatesKernel:
    """A measure kernel whose inputs leave out the states the time scheme integrates
    explicitly (:func:`integrators`): such a state z_e at the kernel's time points is

        z_e(t_i) = z_e(t_0) + sum_c C_ic f_e(y_c, theta, t_c),

    C the scheme's integration map (exact for its discrete solution, so at any point that
    satisfies the model's collocation equations the value is the inner kernel's), f_e
    the right-hand side of z_e' = f_e and y_c the other inputs at the collocation point
    c. The inputs v are the other states at the grid points they are needed at, each
    integrated state at t_0, and the finite variables; the dynamics stay in Pyomo. For a
    vehicle whose exposure depends on (x, y, heading) with x' = T V cos(heading),
    y' = T V sin(heading), that takes the dense Hessian block from 3 N to N + 2 inputs.

    Derivatives by the chain rule through u = Phi(v), J = dPhi/dv (dense in the
    integrated rows, lower triangular in time):
    grad_v = J^T grad_u, H_v = J^T H_u J + sum_(e, c) lambda_ec d2 f_e(c)/dv2, with
    lambda_ec = sum_i (dR/dz_e(t_i)) C_ic. Everything else is read from the inner kernel
    (:attr:`inner`)."""

    def __init__(self, inner, elim, C, grid_points, extra_thetas=()):
        self.inner = inner
        Kz = inner.Kz
        self.elim = sorted(elim)
        self.rhs = [elim[k] for k in self.elim]
        self.kept = [k for k in range(Kz) if k not in elim]
        gi = np.nonzero(inner.keep)[0]  # grid indices of the kernel's time points
        colloc = np.nonzero(np.any(C != 0.0, axis=0))[0]
        uses = any(isinstance(n, InfiniteVar) for r in self.rhs for n in walk(r))
        P = np.union1d(gi, colloc) if uses else gi
        self.P = P  # grid indices of the kept states' inputs
        where = {int(p): j for j, p in enumerate(P)}
        self._pos_i = np.array([where[int(g)] for g in gi], dtype=int)
        self._pos_c = np.array([where[int(c)] for c in colloc], dtype=int) if uses else None
        self.colloc = colloc
        self.Cg = np.ascontiguousarray(C[gi][:, colloc])
        self._cg_parts()
        self.times_c = np.asarray(grid_points, dtype=float)[colloc]
        self.thetas = list(inner.thetas) + [v for v in extra_thetas
                                             if all(v is not w for w in inner.thetas)]
        self.Kk, self.ne, self.nth = len(self.kept), len(self.elim), len(self.thetas)
        self._bz0 = len(P) * self.Kk
        self._bth = self._bz0 + self.ne
        self.n = self._bth + self.nth
        self._u = None
        self._cache = None

    def _cg_parts(self):
        """Cg split as far + near: an integration matrix's column c holds one value b_c
        in every row from r_c down (the rows after the element of c: the quadrature
        weight of c in every later state), the near part the rest (sparse: the element's
        own rows). Then Cg^T A = b * R[r] + near^T A, R the reverse cumulative sums of
        A's rows: O(N M) instead of a dense N x Nc x M product, the same sums in
        another order. A matrix without that structure has all of it near."""
        from scipy import sparse

        Cg = self.Cg
        N = Cg.shape[0]
        b = Cg[-1, :].copy() if N else np.zeros(Cg.shape[1])
        eq = Cg == b[None, :]
        trailing = np.where(eq.all(axis=0), N, np.argmax(~eq[::-1], axis=0))
        self._cg_r = (N - trailing).astype(np.int64)  # the first row of each column's far part
        self._cg_b = b
        near = Cg * (np.arange(N)[:, None] < self._cg_r[None, :])
        self._cg_nearT = sparse.csr_matrix(near.T)
        self._cg_indptr = self._cg_nearT.indptr.astype(np.int64)  # the compiled helper's types
        self._cg_indices = self._cg_nearT.indices.astype(np.int64)

    def _cg_rows(self, A):
        """Cg^T A (Nc, M) for A (N, M), by :meth:`_cg_parts` (compiled:
        :data:`compiled.HELPERS_SOURCE`)."""
        from . import compiled

        out = np.empty((self.Cg.shape[1], A.shape[1]))
        compiled.helpers().integrated_rows(np.ascontiguousarray(A), self._cg_b, self._cg_r, self._cg_indptr,
                                           self._cg_indices, self._cg_nearT.data, out)
        return out

    def _projected_gradients(self, gg, grads, outer):
        """G J (L) (M, n or m) from the inner kernel's compact gradients gg: the Jacobian J
        of :meth:`evaluate` applied by its structure (kept states: rows moved; the
        eliminated states' starts: sums over time; their integrals: :meth:`_cg_rows`),
        assembled as its transpose, one contiguous row per input, and returned as a
        view (G (M, n) and the dense product G J are never formed: at 144 x 512 they were
        about 2.7 ms of every evaluation)."""
        inner = self.inner
        Kz, Kk = inner.Kz, self.Kk
        q = inner.q
        M = gg.shape[2]
        kept = {k: j for j, k in enumerate(self.kept)}
        elim = {k: e for e, k in enumerate(self.elim)}
        GJt = np.zeros((self.n, M))
        for p, k in enumerate(inner._compiled[0].GKEYS):
            if k >= Kz:  # an inner finite variable: its own row
                GJt[self._bth + k - Kz] += q @ gg[p]
                continue
            A = q[:, None] * gg[p]  # (N, M)
            if k in kept:
                GJt[self._pos_i * Kk + kept[k]] += A
                continue
            e = elim[k]
            GJt[self._bz0 + e] += A.sum(axis=0)
            CA = None
            for j in range(Kk):
                if np.any(grads[e, j]):
                    CA = self._cg_rows(A) if CA is None else CA
                    GJt[self._pos_c * Kk + j] += CA * grads[e, j][:, None]
            for j in range(self.nth):
                if np.any(grads[e, Kk + j]):
                    CA = self._cg_rows(A) if CA is None else CA
                    GJt[self._bth + j] += grads[e, Kk + j] @ CA
        return GJt.T if outer is None else GJt.T @ outer

    def describe(self):
        inner = self.inner
        kept = ", ".join(inner.z[k].name for k in self.kept)
        elim = ", ".join(inner.z[k].name for k in self.elim)
        th = f" and {', '.join(v.name for v in self.thetas)}" if self.thetas else ""
        threads = ", threaded" if inner.parallel else ""
        return (f"{self.n} inputs ({kept} at {len(self.P)} time points, {elim} at the start{th}; "
                f"{elim} formed inside from their ODEs at {inner.N} time points: "
                f"{inner.n} inputs otherwise); {len(inner.p)} samples; {inner.backend}{threads}")

    def __getattr__(self, name):  # N, p, z, backend, parallel, ... of the inner kernel
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    # ------------------------------------------------------------------ the map
    def _rhs_jets(self, Zk, th, seeds=True):
        """(values (ne, Nc), gradients (ne, K2, Nc), Hessians (ne, K2, K2, Nc)) of the
        right-hand sides at the collocation points, over (kept states at c, thetas)."""
        kept = {id(self.inner.z[k]): j for j, k in enumerate(self.kept)}
        tix = {id(v): j for j, v in enumerate(self.thetas)}
        tau = self.inner.integ.parameter
        Kk, K2, Nc = self.Kk, self.Kk + self.nth, len(self.colloc)

        def leaf(n):
            if isinstance(n, InfiniteVar):
                j = kept[id(n)]
                v = Zk[self._pos_c, j]
                return Jet(v, np.ones((1, 1)), None, (j,)) if seeds else Jet(v)
            if isinstance(n, Var):
                j = tix[id(n)]
                v = np.asarray(th[j])
                return Jet(v, np.ones((1, 1)), None, (Kk + j,)) if seeds else Jet(v)
            if isinstance(n, Parameter):
                return Jet(np.asarray(n.value))
            if n is tau:
                return Jet(self.times_c)
            return None

        vals = np.empty((self.ne, Nc))
        grads = np.zeros((self.ne, K2, Nc)) if seeds else None
        hess = np.zeros((self.ne, K2, K2, Nc)) if seeds else None
        for e, rhs in enumerate(self.rhs):
            j = JetEvaluator(leaf).evaluate(rhs)
            vals[e] = np.broadcast_to(j.v, (Nc,))
            if seeds:
                j.v = vals[e]
                g, h = j.dense(K2)
                grads[e] = np.broadcast_to(g, (K2, Nc))
                hess[e] = np.broadcast_to(h, (K2, K2, Nc))
        return vals, grads, hess

    def _split(self, v):
        Zk = v[: self._bz0].reshape(len(self.P), self.Kk)
        return Zk, v[self._bz0: self._bth], v[self._bth:]

    def _inner_u(self, Zk, z0, th, vals):
        inner = self.inner
        Z = np.empty((inner.N, inner.Kz))
        Z[:, self.kept] = Zk[self._pos_i]
        for e, k in enumerate(self.elim):
            Z[:, k] = z0[e] + self.Cg @ vals[e]
        return np.concatenate([Z.ravel(), th[: inner.nth]])

    def inner_inputs(self, v):
        """The inner kernel's inputs u = Phi(v)."""
        v = np.asarray(v, dtype=float)
        Zk, z0, th = self._split(v)
        return self._inner_u(Zk, z0, th, self._rhs_jets(Zk, th, seeds=False)[0])

    # ------------------------------------------------------------------ evaluation
    def value(self, v):
        v = np.asarray(v, dtype=float)
        if self._u is not None and np.array_equal(v, self._u):
            return self._cache[0]
        return self.inner.value(self.inner_inputs(v))

    def evaluate(self, v, outer=None):
        """(R, gradient (n,), Hessian (n, n)) at inputs v.

        ``outer``: a matrix L (n, m) of inputs v = L w + l0 (:class:`DrivenStatesKernel`);
        the gradient and Hessian returned are then those over w (m and (m, m)), with the
        inner kernel's dense part assembled in the m columns. Not cached."""
        v = np.asarray(v, dtype=float)
        if outer is None and self._u is not None and np.array_equal(v, self._u):
            return self._cache
        inner = self.inner
        N, Kz, Kk, nth_in = inner.N, inner.Kz, self.Kk, inner.nth
        Zk, z0, th = self._split(v)
        vals, grads, hess = self._rhs_jets(Zk, th)
        # J = dPhi/dv (n_u, n_v)
        J = np.zeros((inner.n, self.n))
        rows = np.arange(N) * Kz
        for j, k in enumerate(self.kept):
            J[rows + k, self._pos_i * Kk + j] = 1.0
        for e, k in enumerate(self.elim):
            J[rows + k, self._bz0 + e] = 1.0
            for j in range(Kk):
                if np.any(grads[e, j]):
                    J[np.ix_(rows + k, self._pos_c * Kk + j)] = self.Cg * grads[e, j][None, :]
            for j in range(self.nth):
                J[rows + k, self._bth + j] = self.Cg @ grads[e, Kk + j]
        for j in range(nth_in):
            J[N * Kz + j, self._bth + j] = 1.0
        JL = J if outer is None else J @ outer
        # J^T H_u J assembled in the reduced space (H_u itself is never formed)
        gp = None
        if inner.backend == "numba":
            def gp(gg):
                return self._projected_gradients(gg, grads, outer)
        R, gu, H = inner.evaluate(self._inner_u(Zk, z0, th, vals), project=JL, project_gradients=gp)
        grad = JL.T @ gu
        # the right-hand sides' own curvature, weighted by lambda_ec (over v: into H, or
        # into Hv, then projected on w)
        gz = gu[: N * Kz].reshape(N, Kz)
        if self.ne:
            Hv = H if outer is None else np.zeros((self.n, self.n))
            S = np.zeros_like(hess[0])
            for e, k in enumerate(self.elim):
                S += (self.Cg.T @ gz[:, k])[None, None, :] * hess[e]
            cols_c = [self._pos_c * Kk + j for j in range(Kk)] if self._pos_c is not None else []
            for a in range(Kk):
                for b in range(Kk):
                    if np.any(S[a, b]):
                        Hv[cols_c[a], cols_c[b]] += S[a, b]
                for b in range(self.nth):
                    if np.any(S[a, Kk + b]):
                        Hv[cols_c[a], self._bth + b] += S[a, Kk + b]
                        Hv[self._bth + b, cols_c[a]] += S[a, Kk + b]
            for a in range(self.nth):
                for b in range(self.nth):
                    Hv[self._bth + a, self._bth + b] += S[Kk + a, Kk + b].sum()
            if outer is not None:
                H += outer.T @ (Hv @ outer)
        if outer is not None:
            return R, grad, H
        self._u = v.copy()
        self._cache = (R, grad, H)
        return self._cache


def _affine(expr, is_var):
    """({id(v): (v, coefficient)}, constant) with expr = sum coefficient v + constant, the
    coefficients and the constant expressions free of the nodes ``is_var`` accepts, or
    None if expr is not affine in them."""
    if is_var(expr):
        return {id(expr): (expr, Const(1.0))}, Const(0.0)
    if not any(is_var(n) for n in walk(expr)):
        return {}, expr
    if isinstance(expr, Add):
        terms, const = {}, Const(0.0)
        for t in expr.terms:
            part = _affine(t, is_var)
            if part is None:
                return None
            for i, (v, c) in part[0].items():
                terms[i] = (v, terms[i][1] + c) if i in terms else (v, c)
            const = const + part[1]
        return terms, const
    if isinstance(expr, Neg):
        part = _affine(expr.arg, is_var)
        if part is None:
            return None
        return {i: (v, -c) for i, (v, c) in part[0].items()}, -part[1]
    if isinstance(expr, (Mul, Div)):
        a, b = expr.left, expr.right
        free_b = not any(is_var(n) for n in walk(b))
        if isinstance(expr, Div):
            if not free_b:
                return None
            part = _affine(a, is_var)
            return None if part is None else ({i: (v, c / b) for i, (v, c) in part[0].items()}, part[1] / b)
        if not free_b:
            a, b = b, a
            if any(is_var(n) for n in walk(b)):
                return None
        part = _affine(a, is_var)
        return None if part is None else ({i: (v, c * b) for i, (v, c) in part[0].items()}, part[1] * b)
    return None


def linear_chain(t, tau, states):
    """The states' linear ODEs and what drives them, or None.

    From ``states`` (InfiniteVars over tau alone), follow each one's ODE
    ``deriv(s, tau) == rhs``: each must be the only one of s and affine in InfiniteVars
    over tau alone, with coefficients of constants, Parameters and tau; an InfiniteVar in
    it with an ODE joins the chain (the same rules), one without is a driver (a control).
    Returns (chain [(state, {id(v): (v, coefficient)}, constant)], drivers [InfiniteVar]);
    None if a state's ODE is missing, not the only one, or not of that form (finite
    variables in it included: with T_f a variable, T_f r is not affine)."""
    odes = _odes(t, tau)

    def over_tau(n):
        return isinstance(n, InfiniteVar) and len(n.parameters) == 1 and n.parameters[0] is tau

    chain, drivers, seen = [], [], set()
    todo = list(states)
    while todo:
        s = todo.pop(0)
        if id(s) in seen:
            continue
        seen.add(id(s))
        if id(s) not in odes:
            if any(s is q for q in states):
                return None  # a kernel input without an ODE stays an input (no chain)
            drivers.append(s)
            continue
        rhss = odes[id(s)][1]
        if len(rhss) != 1 or s.piecewise is not None or not over_tau(s):
            return None
        for n in walk(rhss[0]):
            if isinstance(n, (Measure, Deriv, PointEval, RandomParameter, RandomComponent, Var)):
                return None
            if isinstance(n, InfiniteVar) and not over_tau(n):
                return None
            if isinstance(n, InfiniteParameter) and n is not tau:
                return None
        part = _affine(rhss[0], over_tau)
        if part is None:
            return None
        chain.append((s, part[0], part[1]))
        todo += [v for v, _ in part[0].values() if id(v) not in seen]
    order = lambda c: c._order
    return chain, sorted(drivers, key=order)


class DrivenStatesKernel:
    """A kernel on the drivers of linear ODEs: where the states an
    :class:`IntegratedStatesKernel` keeps as inputs (a heading) follow linear ODEs
    (:func:`linear_chain`: psi' = T_f r, r' = T_f (K u - r) / T_N) driven by controls
    (the rudder u), the scheme's discrete solution of those ODEs is affine in the
    controls' values and the chain's initial states,

        S = A^-1 (B w + b),   A = I - (C scaled by the chain's coefficients),

    C the scheme's integration map (:func:`integrators`): every collocation equation of
    the chain at once, exact for the discrete solution the Pyomo model's equations hold.
    The kernel's inputs w are the drivers (one value an element for a piecewise-constant
    control, else one a collocation point), the chain's states at t_0, then the wrapped
    kernel's integrated states at t_0 and finite variables; its inputs v = L w + l0. The
    value, gradient L^T g_v and Hessian L^T H_v L are the wrapped kernel's through that
    map; the dense Hessian block is over the drivers (on the paper's vehicle one rudder an
    element instead of a heading a grid point: about half the rows). The chain's
    coefficients are read at every evaluation (Parameters may change); the Pyomo model
    keeps every state and equation."""

    def __init__(self, base, chain, drivers, C, grid_points, ends):
        self.base = base
        self.chain = [s for s, _, _ in chain]
        self._terms = [(terms, const) for _, terms, const in chain]
        self.drivers = list(drivers)
        self.tau = base.inner.integ.parameter
        Ng = len(grid_points)
        self.Cc = C[:, base.colloc]  # the integration map's collocation columns, every row
        self.colloc = base.colloc
        self.ends = np.asarray(ends, dtype=int)  # grid indices of the element ends after t_0
        # each driver's columns: per element (piecewise constant) or per collocation point
        self.driver_points, self._select = [], []
        for d in self.drivers:
            if d.piecewise == "constant":
                pos = np.searchsorted(self.ends, self.colloc, side="left")
                self.driver_points.append(self.ends)
            else:
                pos = np.arange(len(self.colloc))
                self.driver_points.append(self.colloc)
            E = np.zeros((len(self.colloc), len(self.driver_points[-1])))
            E[np.arange(len(self.colloc)), pos] = 1.0
            self._select.append(E)
        self.nD = sum(len(p) for p in self.driver_points)
        self.m = len(self.chain)
        self.Ng = Ng
        where = {id(s): k for k, s in enumerate(self.chain)}
        self._rows = []  # for each input row of base's kept states: (chain index, grid index)
        for gp in base.P:
            for k in base.kept:
                self._rows.append((where[id(base.inner.z[k])], int(gp)))
        self.nrest = base.n - base._bz0  # integrated states at t_0, finite variables
        self.n = self.nD + self.m + self.nrest
        self._params = sorted({id(n): n for _, terms, const in chain
                               for e in [const] + [c for _, c in terms.values()]
                               for n in walk(e) if isinstance(n, Parameter)}.values(),
                              key=lambda p: p._order)
        self._map_for = None
        self._u = None
        self._cache = None

    def __getattr__(self, name):  # N, p, z, inner, backend, parallel, ... of the wrapped kernel
        if name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)

    def describe(self):
        base, inner = self.base, self.base.inner
        per = ", ".join(f"{d.name} at {len(p)} {'elements' if d.piecewise == 'constant' else 'points'}"
                        for d, p in zip(self.drivers, self.driver_points))
        chain = ", ".join(s.name for s in self.chain)
        elim = ", ".join(inner.z[k].name for k in base.elim)
        th = f" and {', '.join(v.name for v in base.thetas)}" if base.thetas else ""
        start = ", ".join(filter(None, [chain, elim]))
        formed = f"{chain} formed inside from their linear ODEs"
        if elim:
            formed += f", {elim} from their ODEs"
        threads = ", threaded" if inner.parallel else ""
        return (f"{self.n} inputs ({per}; {start} at the start{th}; {formed} at {inner.N} time "
                f"points: {base.n} inputs otherwise, {inner.n} with every state); "
                f"{len(inner.p)} samples; {inner.backend}{threads}")

    # ------------------------------------------------------------------ the map
    def _coefficient(self, expr):
        """The value of a coefficient expression at the collocation points (Nc,)."""
        tc = self.base.times_c

        def leaf(n):
            if isinstance(n, Parameter):
                return Jet(np.asarray(n.value, dtype=float))
            if n is self.tau:
                return Jet(tc)
            return None

        return np.broadcast_to(np.asarray(JetEvaluator(leaf).evaluate(expr).v, dtype=float), tc.shape)

    def affine_map(self):
        """(L, l0): the wrapped kernel's inputs v = L w + l0 (kept for the Parameters'
        current values)."""
        key = tuple(float(p.value) for p in self._params)
        if self._map_for is not None and self._map_for[0] == key:
            return self._map_for[1]
        Ng, m, cols, Cc = self.Ng, self.m, self.colloc, self.Cc
        A = np.eye(m * Ng)
        B = np.zeros((m * Ng, self.nD + m))
        b = np.zeros(m * Ng)
        where = {id(s): k for k, s in enumerate(self.chain)}
        offsets = np.concatenate(([0], np.cumsum([len(p) for p in self.driver_points])))
        dpos = {id(d): j for j, d in enumerate(self.drivers)}
        for k, (terms, const) in enumerate(self._terms):
            rows = slice(k * Ng, (k + 1) * Ng)
            for v, coef in terms.values():
                Cw = Cc * self._coefficient(coef)[None, :]
                if id(v) in where:
                    l = where[id(v)]
                    A[rows, l * Ng + cols] -= Cw
                else:
                    j = dpos[id(v)]
                    B[rows, offsets[j]:offsets[j + 1]] += Cw @ self._select[j]
            b[rows] += Cc @ self._coefficient(const)
            B[rows, self.nD + k] = 1.0
        try:
            X = np.linalg.solve(A, np.column_stack([B, b]))
        except np.linalg.LinAlgError as err:
            raise TranscriptionError(f"the linear ODEs of {', '.join(s.name for s in self.chain)} have "
                                     f"no unique discrete solution on this grid ({err}); use "
                                     "kernel_states='integrated'") from err
        base = self.base
        L = np.zeros((base.n, self.n))
        l0 = np.zeros(base.n)
        for r, (k, g) in enumerate(self._rows):
            L[r, : self.nD + m] = X[k * Ng + g, :-1]
            l0[r] = X[k * Ng + g, -1]
        L[base._bz0:, self.nD + m:] = np.eye(self.nrest)
        self._map_for = (key, (L, l0), X)
        return L, l0

    def chain_values(self, w):
        """The chain's states at every grid point (m, N_grid) for inputs w: the scheme's
        discrete solution of their linear ODEs."""
        self.affine_map()
        X = self._map_for[2]
        w = np.asarray(w, dtype=float)
        return (X[:, :-1] @ w[: self.nD + self.m] + X[:, -1]).reshape(self.m, self.Ng)

    def base_inputs(self, w):
        """The wrapped kernel's inputs v = L w + l0."""
        L, l0 = self.affine_map()
        return L @ np.asarray(w, dtype=float) + l0

    def inner_inputs(self, w):
        """The inner kernel's inputs u."""
        return self.base.inner_inputs(self.base_inputs(w))

    def value(self, w):
        w = np.asarray(w, dtype=float)
        if self._u is not None and np.array_equal(w, self._u):
            return self._cache[0]
        return self.base.value(self.base_inputs(w))

    def evaluate(self, w):
        """(R, gradient (n,), Hessian (n, n)) at inputs w."""
        w = np.asarray(w, dtype=float)
        if self._u is not None and np.array_equal(w, self._u):
            return self._cache
        L, l0 = self.affine_map()
        self._cache = self.base.evaluate(L @ w + l0, outer=L)
        self._u = w.copy()
        return self._cache


#: the Hessians a kernel's grey box can hand IPOPT (``transcribe(kernel_hessian=...)``)
KERNEL_HESSIANS = ("exact", "saddle_free")


def saddle_free(H):
    """V |Lambda| V^T for the symmetric H = V Lambda V^T: the Hessian with each
    eigenvalue replaced by its absolute value (the saddle-free Newton form of a
    modified Newton method). It is positive semidefinite and equals H where H is;
    along a direction of negative curvature the step it gives still descends, as far
    as a step along a positive curvature of the same size would. A matrix with a
    non-finite entry is returned as it is (IPOPT then reports the evaluation)."""
    H = np.asarray(H, dtype=float)
    if not np.all(np.isfinite(H)):
        return H
    lam, V = np.linalg.eigh(H)
    return (V * np.abs(lam)) @ V.T


def grey_box_class():
    """The ExternalGreyBoxModel subclass (imported lazily: PyNumero needs its libraries)."""
    from pyomo.contrib.pynumero.interfaces.external_grey_box import ExternalGreyBoxModel

    class KernelGreyBox(ExternalGreyBoxModel):
        """R(u) as the grey box's one output (``value == R(u)`` is then an equality of
        the NLP), or, with ``objective`` the sign (+1 to minimise, -1 to maximise), as
        the NLP's objective itself (no output): IPOPT's line search then measures its
        progress on R, not on the output variable with R in a constraint."""

        def __init__(self, kernel, u0, name, objective=None, hessian="exact"):
            if hessian not in KERNEL_HESSIANS:
                raise TranscriptionError(f"kernel '{name}': hessian = {hessian!r}: choose one of "
                                         f"{', '.join(map(repr, KERNEL_HESSIANS))}")
            self.kernel = kernel
            self._u = np.asarray(u0, dtype=float)
            self._lam = np.zeros(1)
            self._name = name
            self._sign = objective
            self._hessian = hessian
            self._rows, self._cols = np.tril_indices(kernel.n)
            self._flat = self._rows * kernel.n + self._cols  # np.take: 3x faster than H[rows, cols]

        def input_names(self):
            return [f"u[{k}]" for k in range(self.kernel.n)]

        def output_names(self):
            return [] if self._sign is not None else [self._name]

        def equality_constraint_names(self):
            return []

        def finalize_block_construction(self, pyomo_block):
            if self._sign is None:
                R, _, _ = self.kernel.evaluate(self._u)
                pyomo_block.outputs[self._name].value = R

        def set_input_values(self, input_values):
            self._u = np.asarray(input_values, dtype=float).copy()

        def set_output_constraint_multipliers(self, output_con_multiplier_values):
            self._lam = np.asarray(output_con_multiplier_values, dtype=float).copy()

        def evaluate_outputs(self):
            return np.array([self.kernel.value(self._u)])

        def evaluate_jacobian_outputs(self):
            g = self.kernel.evaluate(self._u)[1]
            n = self.kernel.n
            return sparse.coo_matrix((g, (np.zeros(n, dtype=int), np.arange(n))), shape=(1, n))

        def evaluate_hessian_outputs(self):
            return self._lower(self._lam[0], self.kernel.evaluate(self._u)[2])

        def _lower(self, factor, H):
            n = self.kernel.n
            if self._hessian == "saddle_free":
                H = saddle_free(factor * np.asarray(H, dtype=float))
                factor = 1.0
            data = factor * np.take(H, self._flat)
            return sparse.coo_matrix((data, (self._rows, self._cols)), shape=(n, n))

        # the objective form (PyNumero multiplies the Hessian by IPOPT's obj_factor)
        def has_objective(self):
            return self._sign is not None

        def evaluate_objective(self):
            return self._sign * float(self.kernel.value(self._u))

        def evaluate_grad_objective(self, out=None):
            g = self._sign * np.asarray(self.kernel.evaluate(self._u)[1], dtype=float)
            if out is not None:
                np.copyto(out, g)
                return out
            return g

        def evaluate_hessian_objective(self):
            return self._lower(self._sign, self.kernel.evaluate(self._u)[2])

    return KernelGreyBox


def build_kernel_block(t, measure, name, objective=None):
    """Add the grey-box block of ``measure`` to the Pyomo model; return its output var.

    ``objective`` (+1 minimise, -1 maximise): the measure is the model's objective and
    the block gives it to IPOPT as the NLP's objective; the var returned is then a
    plain variable of the block that no equation holds, set to R at the start and by
    :meth:`~infmcm.transcribe.pyomo_model.Transcription.refresh_kernel_values` after
    a solve."""
    from pyomo.contrib.pynumero.interfaces.external_grey_box import ExternalGreyBoxBlock

    integ, z, thetas = match(measure)
    tau, w = integ.parameter, measure.parameter
    grid = t.grid[tau]
    times = np.asarray(t.points[tau], dtype=float)
    kernel = IntegralExpectationKernel(measure, integ, z, thetas, times, t.integral_weights(integ),
                                       t.samples[w].points, t.samples[w].weights)
    elim, C = integrators(t, integ, z) if t.kernel_states in ("integrated", "driven") else ({}, None)
    if elim:
        extra = sorted({id(n): n for k in elim for n in walk(elim[k]) if isinstance(n, Var)}.values(),
                       key=lambda c: c._order)
        wrapped = IntegratedStatesKernel(kernel, elim, C, times, extra)
        if wrapped.n < kernel.n:
            kernel = wrapped
    if t.kernel_states == "driven" and C is not None:
        # the states the (integrated) kernel keeps, formed from the drivers of their
        # linear ODEs where that takes fewer inputs
        base = kernel if isinstance(kernel, IntegratedStatesKernel) else IntegratedStatesKernel(kernel, {}, C, times)
        found = linear_chain(t, tau, [z[k] for k in base.kept]) if base.kept else None
        if found is not None:
            index = {g: i for i, g in enumerate(grid)}
            ends = [index[e] for e in t.elements[tau][1:]]
            driven = DrivenStatesKernel(base, *found, C, times, ends)
            if driven.n < kernel.n:
                kernel = driven
    inputs = []
    if isinstance(kernel, DrivenStatesKernel):
        for d, pts in zip(kernel.drivers, kernel.driver_points):
            inputs += [t.vars[d][grid[g]] for g in pts]
        inputs += [t.vars[s][grid[0]] for s in kernel.chain]
        inputs += [t.vars[z[k]][grid[0]] for k in kernel.base.elim]
    elif isinstance(kernel, IntegratedStatesKernel):
        for gp in kernel.P:
            inputs += [t.vars[z[k]][grid[gp]] for k in kernel.kept]
        inputs += [t.vars[z[k]][grid[0]] for k in kernel.elim]
    else:
        kept = [g for g, k in zip(grid, kernel.keep) if k]
        for tp in kept:
            inputs += [t.vars[v][tp] for v in z]
    inputs += [t.vars[v] for v in kernel.thetas]
    u0 = [vd.value if vd.value is not None else 0.0 for vd in inputs]
    Model = grey_box_class()
    blk = ExternalGreyBoxBlock()
    t.pyomo.add_component(name, blk)
    blk.set_external_model(Model(kernel, u0, "value", objective=objective,
                                 hessian=t.kernel_hessian), inputs=inputs)
    if objective is None:
        out = blk.outputs["value"]
    else:
        import pyomo.environ as pyo

        blk.add_component("objective_value", pyo.Var(initialize=kernel.value(np.asarray(u0, dtype=float))))
        out = blk.objective_value
    if not np.isfinite(out.value if out.value is not None else np.nan):
        raise TranscriptionError(f"kernel '{name}' is not finite at the start values")
    return out, kernel


__all__ = ["DrivenStatesKernel", "IntegralExpectationKernel", "IntegratedStatesKernel", "KERNEL_HESSIANS",
           "KERNEL_MIN_POINTS", "build_kernel_block", "linear_chain", "match", "saddle_free"]
