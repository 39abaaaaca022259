"""Compiled values of a DSL expression on a (time point, sample) grid.

``GridValues(expr, z, w)`` compiles g(z(t_i), w_j) -- ``expr`` over the infinite
variables ``z`` (given by their values at the time points) and the components of the
random parameter ``w`` (given by the samples) -- into a numba loop over every (time
point, sample) pair, with the generator of the measure kernels
(:mod:`~infmcm.transcribe.compiled`: the same source text, values only, cached the same
way). :meth:`GridValues.integrals` sums it over the time points with given weights, a
chunk of samples at a time: the exposure of every sample on a fine time grid, the
validation of a plan on fresh samples (:meth:`SearchMission.evaluate
<infmcm.mcm.mission.SearchMission.evaluate>`), in a fraction of what the same
arithmetic costs as numpy arrays (one temporary per node over the grid).

The values are those of the numpy evaluation up to rounding (the same formulas; the
library functions of numba's math against numpy's and scipy's).
"""

from __future__ import annotations

import numpy as np

from ..dsl.expressions import Const
from ..dsl.parameters import Parameter, RandomComponent, RandomParameter
from ..dsl.variables import InfiniteVar
from ..errors import ModelError
from . import compiled


class GridValues:
    """g(z(t_i), w_j) of ``expr`` at every (time point, sample) pair, compiled.

    ``z``: the infinite variables the expression may use, in the column order of the
    values passed (Z[:, k] the values of z[k]); ``w``: the random parameter whose
    components it may use. Parameters are read at every call (their current values).
    Any other leaf (a finite variable, another infinite variable or parameter, a measure)
    raises ModelError naming it. Raises ModelError when numba is missing or cannot
    compile the expression (:func:`available` says beforehand)."""

    def __init__(self, expr, z, w):
        self.expr, self.z, self.w = expr, list(z), w
        index = {id(v): k for k, v in enumerate(self.z)}

        def leaf(n):
            if isinstance(n, InfiniteVar):
                if id(n) not in index:
                    raise ModelError(f"GridValues: the expression uses the infinite variable '{n}', "
                                     f"which is not one of z; pass it in z")
                return ("z", index[id(n)])
            if isinstance(n, (RandomComponent, RandomParameter)) and n is not w:
                if getattr(n, "parameter", n) is not w:
                    raise ModelError(f"GridValues: the expression uses '{n}', of another random "
                                     f"parameter than w; pass that parameter as w")
            if isinstance(n, RandomComponent):
                return ("w", n.index)
            if n is w:
                return ("w", 0)
            if isinstance(n, Parameter):
                return ("param", n)
            if not isinstance(n, Const) and not n.children:
                raise ModelError(f"GridValues: the expression's leaf '{n}' is neither one of z, "
                                 f"a component of w nor a Parameter; give it as one of those")
            return None

        if not compiled.available():
            raise ModelError("GridValues needs numba (pip install numba)")
        try:
            source, self._params = compiled.generate(expr, leaf, len(self.z), len(self.z), parallel=True,
                                                     values_only=True)
        except compiled.Unsupported as err:
            raise ModelError(f"GridValues cannot compile the node '{err.node}' ({err})") from None
        try:
            self._mod, self.compile_seconds = compiled.load(source)
        except Exception as err:  # numba's typing or lowering errors
            raise ModelError(f"numba failed to compile GridValues' expression "
                             f"({type(err).__name__}: {err})") from None

    @staticmethod
    def available():
        """True if numba imports (the class needs it)."""
        return compiled.available()

    def _args(self, Z, W):
        Z = np.ascontiguousarray(Z, dtype=float)
        W = np.ascontiguousarray(W, dtype=float)
        if Z.ndim != 2 or Z.shape[1] != len(self.z):
            raise ModelError(f"GridValues: Z has shape {Z.shape}; give (time points, {len(self.z)}) "
                             f"values, one column per variable of z")
        if W.ndim != 2 or W.shape[1] < 1:
            raise ModelError(f"GridValues: W has shape {W.shape}; give (samples, components)")
        prm = np.array([p.value for p in self._params], dtype=float)
        return Z, np.zeros(0), prm, np.zeros(Z.shape[0]), W

    def values(self, Z, W, threads=None):
        """g at every (time point, sample): (N, M) for Z (N, len(z)) and W (M, d).
        ``threads``: numba's threads for the loop over the time points (default numba's
        own setting; the results are the same to the bit whatever the threads)."""
        Z, TH, prm, T, W = self._args(Z, W)
        out = np.empty((Z.shape[0], W.shape[0]))
        self._run(threads, Z, TH, prm, T, W, out)
        return out

    def integrals(self, Z, W, weights, chunk=2048, threads=None):
        """sum_i weights[i] g(z(t_i), w_j) for every sample j: (M,), a chunk of samples at
        a time (the (N, chunk) values are the only temporary); the same numbers to the bit
        whatever the chunk and the threads."""
        Z, TH, prm, T, W = self._args(Z, W)
        q = np.asarray(weights, dtype=float)
        if q.shape != (Z.shape[0],):
            raise ModelError(f"GridValues.integrals: {q.shape} weights for {Z.shape[0]} time points")
        if not (isinstance(chunk, int) and chunk >= 1):
            raise ModelError(f"GridValues.integrals: chunk = {chunk!r}; give a whole number >= 1")
        out = np.empty(W.shape[0])
        buf = np.empty((Z.shape[0], min(chunk, max(1, W.shape[0]))))
        for a in range(0, W.shape[0], chunk):
            Wc = np.ascontiguousarray(W[a:a + chunk])
            gv = buf if Wc.shape[0] == buf.shape[1] else np.empty((Z.shape[0], Wc.shape[0]))
            self._run(threads, Z, TH, prm, T, Wc, gv)
            # row by row down the time axis: the same sums whatever the chunk's width
            # (a matrix-vector product's blocking depends on it)
            gv *= q[:, None]
            out[a:a + Wc.shape[0]] = gv.sum(axis=0)
        return out

    def _run(self, threads, *args):
        if threads is None:
            return self._mod.values(*args)
        import numba

        if not (isinstance(threads, int) and threads >= 1):
            raise ModelError(f"GridValues: threads = {threads!r}; give a whole number >= 1")
        was = numba.get_num_threads()
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        try:
            return self._mod.values(*args)
        finally:
            numba.set_num_threads(was)


__all__ = ["GridValues"]
