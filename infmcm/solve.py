"""Solve a model: transcribe it, run IPOPT through Pyomo's cyipopt interface, collect results.

``solve(model, time=..., samples=...)`` is what ``model.solve(...)`` calls. IPOPT's own
return status is kept (``Results.ipopt_status``) and mapped to a
:class:`~infmcm.status.SolveStatus`; unless ``check=False`` a solve that is not optimal
raises :class:`~infmcm.errors.SolveError` carrying the results.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import threading
import time as _time
from dataclasses import dataclass, field

from .errors import ModelError, SetupError, SolveError
from .status import IPOPT_STATUS, SolveStatus


@dataclass
class IterationLog:
    """One row per IPOPT iteration (kept on the results)."""

    iteration: list = field(default_factory=list)
    objective: list = field(default_factory=list)
    inf_pr: list = field(default_factory=list)
    inf_du: list = field(default_factory=list)
    mu: list = field(default_factory=list)
    seconds: list = field(default_factory=list)


class _Progress:
    """IPOPT's intermediate callback: records, prints, enforces the time limit and asks the
    stop rule."""

    def __init__(self, stream, time_limit, every, stop=None):
        self.stream = stream
        self.time_limit = time_limit
        self.every = every
        self.stop = stop
        self.stopped = None  # the stop rule's message, once it stopped the solve
        self.log = IterationLog()
        self.start = None
        self.first = None
        self.timed_out = False
        self.last_print = -1e9

    def __call__(self, nlp, alg_mod, iter_count, obj_value, inf_pr, inf_du, mu, d_norm,
                 regularization_size, alpha_du, alpha_pr, ls_trials):
        now = _time.perf_counter()
        if self.first is None:
            self.first = now
        elapsed = now - self.start
        log = self.log
        log.iteration.append(int(iter_count))
        log.objective.append(float(obj_value))
        log.inf_pr.append(float(inf_pr))
        log.inf_du.append(float(inf_du))
        log.mu.append(float(mu))
        log.seconds.append(elapsed)
        if self.stream is not None and (now - self.last_print >= self.every or iter_count == 0):
            if iter_count == 0:
                self.stream.write(f"{'iter':>6} {'objective':>14} {'inf_pr':>9} {'inf_du':>9} {'lg(mu)':>6} {'time s':>8}\n")
            lmu = f"{__import__('math').log10(mu):6.1f}" if mu > 0 else "     -"
            self.stream.write(
                f"{iter_count:6d} {obj_value:14.7e} {inf_pr:9.2e} {inf_du:9.2e} {lmu} {elapsed:8.2f}\n"
            )
            self.stream.flush()
            self.last_print = now
        if self.time_limit is not None and elapsed > self.time_limit:
            self.timed_out = True
            return False
        if self.stop is not None:
            why = self.stop(int(iter_count), float(obj_value), float(inf_pr))
            if why:
                self.stopped = str(why)
                return False
        return True


class _Summation:
    """PyNumero's own summation methods while :func:`fast_hessian_summation` blocks are
    active (``depth`` of them)."""

    lock = threading.Lock()
    depth = 0
    saved = None


@contextlib.contextmanager
def fast_hessian_summation():
    """Within the block, PyNumero's sum of the Hessian blocks (the Pyomo part and each grey
    box, once per IPOPT iteration) is cheaper to build and to run, with the same maps and
    sums; PyNumero's own methods are back after it (nested and concurrent blocks: after
    the last one ends).

    ``CondensedSparseSummation`` finds the union of the blocks' nonzeros and each
    block's map into it with a Python loop over every nonzero, once per solve: with a
    measure kernel's dense Hessian block (tens of thousands of entries) that takes
    seconds. The same sorted union and maps come here from ``np.unique`` and
    ``np.searchsorted`` (tests/test_solve.py checks them against PyNumero's own). The
    maps are kept as CSR matrices, not as the COO ones whose ``dot`` converts to CSR on
    every call; the sums are the same up to the order of the additions. The summed
    matrix's row and column indices are integer arrays, not tuples of Python ints that
    every call copies element by element. See docs/decisions.md, "PyNumero's Hessian
    summation"."""
    from pyomo.contrib.pynumero.interfaces import utils

    cls = utils.CondensedSparseSummation
    with _Summation.lock:
        if _Summation.depth == 0:
            _Summation.saved = (cls._build_maps, cls.sum)
            cls._build_maps, cls.sum = _fast_methods(*_Summation.saved)
        _Summation.depth += 1
    try:
        yield
    finally:
        with _Summation.lock:
            _Summation.depth -= 1
            if _Summation.depth == 0:
                cls._build_maps, cls.sum = _Summation.saved
                _Summation.saved = None


def _fast_methods(plain_build, plain_sum):
    """(build_maps, sum): the vectorised replacements of PyNumero's, falling back to
    ``plain_build`` where its checks and errors apply."""
    import numpy as np
    from scipy.sparse import csr_matrix

    def build_maps(self, list_of_matrices):
        shapes = {m.shape for m in list_of_matrices}
        if len(shapes) != 1 or not any(m.nnz for m in list_of_matrices):
            return plain_build(self, list_of_matrices)  # PyNumero's own checks and errors
        (shape,) = shapes
        keys = [np.asarray(m.row, dtype=np.int64) * shape[1] + np.asarray(m.col, dtype=np.int64)
                for m in list_of_matrices]
        union = np.unique(np.concatenate(keys))  # sorted by (row, col), as PyNumero sorts them
        self._nz_tuples = None  # PyNumero's list of (row, col) tuples: nothing reads it
        self._row, self._col = union // shape[1], union % shape[1]
        self._shape = shape
        self._maps = [csr_matrix((np.ones(len(k)), (np.searchsorted(union, k), np.arange(len(k)))),
                                 shape=(len(union), len(k))) for k in keys]

    def summed(self, list_of_matrices):
        if not isinstance(self._row, np.ndarray):  # built by PyNumero's own loop
            self._maps = [m.tocsr() for m in self._maps]
            self._row = np.asarray(self._row, dtype=np.int64)
            self._col = np.asarray(self._col, dtype=np.int64)
        return plain_sum(self, list_of_matrices)

    return build_maps, summed


def _check_asl():
    from pyomo.contrib.pynumero.asl import AmplInterface

    if not AmplInterface.available():
        raise SetupError(
            "PyNumero's ASL library is missing, so Pyomo cannot evaluate the model for IPOPT or "
            "the structured path; run 'make setup' (or 'python -m infmcm.toolchain') to build it"
        )


def _check_cyipopt():
    import pyomo.environ as pyo

    solver = pyo.SolverFactory("cyipopt")
    if not solver.available(exception_flag=False):
        raise SetupError(
            "cyipopt is not importable: install the 'cyipopt-wheels' package (make setup does)"
        )
    return solver


def solve(
    model,
    time=None,
    samples=None,
    *,
    measure_form="auto",
    eliminate_derivatives=True,
    options=None,
    time_limit=None,
    warm_start=None,
    progress=True,
    progress_every=0.0,
    tee=False,
    check=True,
    blas_threads=1,
    stop=None,
    kernel_hessian="exact",
    linear_solver="auto",
):
    """Transcribe ``model`` and solve it with IPOPT.

    Parameters
    ----------
    time : FiniteDifference | Collocation | dict
        Discretisation of the interval parameters (one option for all, or per parameter).
    samples : SampleRule | dict
        Sample rule of the random parameters (one rule for all, or per parameter).
    measure_form : "auto" | "expand" | "lift" | "kernel"
        Default form of the measures whose own form is "auto".
    eliminate_derivatives : bool
        True (default): each derivative value that a discretisation equation defines is
        substituted by that equation's linear form in the states, and the equation and
        the value leave the NLP (:func:`~infmcm.transcribe.derivatives.eliminate_derivatives_of`:
        the same discretised problem in a smaller KKT system); the values are set from the
        states after the solve. False keeps them as IPOPT variables with their equations.
    options : dict
        IPOPT options passed through unchanged (``max_iter``, ``tol``, ``mu_strategy``...).
        One default differs from IPOPT's: where a measure kernel is IPOPT's objective
        itself, ``max_soc`` is 0 (no second-order corrections) unless given. Each
        correction is another trial point, a full evaluation of the kernel over its
        grid (see docs/decisions.md, "No second-order corrections where a kernel
        is the objective"); a lifted or expanded measure keeps IPOPT's default.
    time_limit : float
        Seconds of IPOPT time after which the solve stops with status TIME_LIMIT.
    warm_start : Results
        Start every variable from a previous result (interpolated onto the new grid).
    progress : bool
        Print one line per IPOPT iteration (at most one each ``progress_every`` seconds).
    tee : bool
        Show IPOPT's own output.
    check : bool
        Raise :class:`SolveError` when the status is not OPTIMAL.
    blas_threads : int | None
        Threads of the BLAS libraries (numpy's, scipy's, IPOPT's) during the transcription
        and the solve, set through ``threadpoolctl`` and restored afterwards; None leaves
        them as they are. Default 1: the matrices of an iteration are small, and a second
        BLAS thread competes with the kernel's numba threads (see docs/decisions.md, "One
        BLAS thread during a solve"); it also makes the solve path independent of the
        machine's BLAS threads.
    stop : callable | None
        ``stop(iteration, objective, inf_pr)``, called at every IPOPT iteration: a falsy
        value goes on, a message stops IPOPT there, with status USER_STOP and that
        message (a rule that knows when an iterate has no use, such as
        :meth:`SearchMission.solve <infmcm.mcm.mission.SearchMission.solve>`'s
        ``abandon``).
    kernel_hessian : "exact" | "saddle_free"
        The Hessian each measure kernel hands IPOPT. "exact" (default): the kernel's own.
        "saddle_free": its dense Hessian H = V Lambda V^T (times the objective factor or
        the constraint multiplier IPOPT gives) replaced by V |Lambda| V^T
        (:func:`~infmcm.transcribe.kernels.saddle_free`): positive semidefinite, so
        IPOPT needs no inertia correction for the kernel's negative curvature (one
        factorisation an iteration where it had two or three), and its steps follow
        a negative curvature downhill instead of being shortened by a shift of the
        whole spectrum. The values and gradients stay exact, so a converged point is a
        KKT point all the same; the convergence near it is no longer quadratic where
        H is indefinite there (see docs/decisions.md, "The exact kernel Hessian").
    linear_solver : "auto" | "structured" | "default"
        "structured": a model whose samples are coupled only through variables that do
        not depend on its random parameter is transcribed for one sample and solved by
        infmcm's interior-point method with a Schur complement over the samples
        (:mod:`infmcm.structured`, docs/structured-solve.md), at a cost per iteration
        linear in the samples; a ModelError says why a model lacks the structure.
        "default": IPOPT with MUMPS on the whole transcription. "auto" (default): the
        structured path where the structure is there, else the default one; where the
        structured path ends without a result (``restoration_failed`` or ``error``:
        it has no full restoration phase) the model is solved again on the default
        path, and ``res.extra["structured_attempt"]`` says how the first attempt ended.
    """
    opts = dict(options or {})
    # IPOPT relaxes bounds by bound_relax_factor while it iterates; project the final point
    # back, so that no returned value violates a declared bound (Pyomo warns on each one).
    opts.setdefault("honor_original_bounds", "yes")
    if "max_wall_time" in opts:
        if time_limit is not None:
            raise ModelError("give either time_limit or the IPOPT option max_wall_time, not both")
        time_limit = float(opts.pop("max_wall_time"))
    if time_limit is not None and not time_limit > 0:
        raise ModelError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    if blas_threads is not None and not (isinstance(blas_threads, int) and not isinstance(blas_threads, bool)
                                         and blas_threads >= 1):
        raise ModelError(f"blas_threads = {blas_threads!r}: give a whole number of threads >= 1, "
                         "or None to leave the BLAS libraries' threads as they are")
    if stop is not None and not callable(stop):
        raise ModelError(f"stop = {stop!r}: give a callable stop(iteration, objective, inf_pr), or None")
    _check_asl()  # both paths evaluate through PyNumero's ASL; only IPOPT's needs cyipopt
    limits = contextlib.nullcontext()
    if blas_threads is not None:
        from threadpoolctl import threadpool_limits

        limits = threadpool_limits(limits=blas_threads, user_api="blas")
    with limits:  # the transcription evaluates the kernels too (their start values)
        from .structured.driver import select
        from .structured.ipm import STRUCTURED_ONLY, check_structured_values

        check_structured_values(opts)
        prepared = select(model, linear_solver, time, samples, measure_form, warm_start, opts)
        only = sorted(k for k in opts if k in STRUCTURED_ONLY)
        if prepared is None and only:
            why = ("the samples are not coupled only through shared variables" if linear_solver == "auto"
                   else f"linear_solver={linear_solver!r}")
            raise ModelError(f"model '{model.name}' is solved on IPOPT's path ({why}), which does not take "
                             f"the structured path's option(s) {', '.join(only)}: drop them")
        attempt = None
        if prepared is not None:
            res = _solve_structured(model, prepared, time_limit, progress, progress_every, stop)
            left = None if time_limit is None else time_limit - res.seconds["solve"]
            if not (linear_solver == "auto" and res.status in _FALL_BACK and (left is None or left > 0)):
                if check and not res.status.success:
                    raise SolveError(f"model '{model.name}': the structured interior-point solve did not "
                                     f"converge: {res.ipopt_status} ({res.status.value}) after "
                                     f"{res.iterations} iterations: {res.message}",
                                     status=res.status, results=res)
                return res
            # "auto" chose the structured path, which stopped where IPOPT, with its full
            # restoration phase, may go on: solve the same model on IPOPT's path
            attempt = (f"{res.ipopt_status} after {res.iterations} iterations in "
                       f"{res.seconds['solve']:.2f} s: {res.message}")
            if progress:
                print(f"structured path: {attempt}; solving on IPOPT's path instead", flush=True)
            opts = {k: v for k, v in opts.items() if k not in STRUCTURED_ONLY}
            time_limit = left
        res = _transcribe_and_solve(model, _check_cyipopt(), opts, time, samples, measure_form,
                                     time_limit, warm_start, progress, progress_every, tee, check,
                                     eliminate_derivatives, stop, kernel_hessian)
        if attempt is not None:
            res.extra["structured_attempt"] = attempt
        return res


#: statuses of the structured path after which linear_solver="auto" solves on IPOPT's path
_FALL_BACK = (SolveStatus.RESTORATION_FAILED, SolveStatus.ERROR)


def _transcribe_and_solve(model, solver, opts, time, samples, measure_form, time_limit,
                          warm_start, progress, progress_every, tee, check, eliminate_derivatives=True,
                          stop=None, kernel_hessian="exact"):
    from .results import Results
    from .transcribe.pipeline import transcribe

    t0 = _time.perf_counter()
    tr = transcribe(model, time=time, samples=samples, measure_form=measure_form, warm_start=warm_start,
                    eliminate_derivatives=eliminate_derivatives,
                    kernel_hessian=kernel_hessian)
    if "max_soc" not in opts and tr.objective_kernel is not None:
        opts["max_soc"] = 0
    transcribe_s = _time.perf_counter() - t0

    stream = None
    if progress:
        # Pyomo captures file descriptors 1 and 2 during the solve; write through a copy.
        stream = io.TextIOWrapper(os.fdopen(os.dup(sys.stdout.fileno()), "wb", buffering=0), write_through=True) \
            if _has_fileno(sys.stdout) else sys.stdout
    cb = _Progress(stream, time_limit, progress_every, stop)
    error = None
    t1 = _time.perf_counter()
    cb.start = t1
    try:
        with fast_hessian_summation():
            pyomo_results = solver.solve(tr.pyomo, tee=tee, options=opts, intermediate_callback=cb)
        code = int(pyomo_results.solver.return_code)
        message = pyomo_results.solver.message
        if isinstance(message, bytes):
            message = message.decode(errors="replace")
    except Exception as exc:  # IPOPT aborted inside an evaluation, or Pyomo failed
        code, message, error = None, f"{type(exc).__name__}: {exc}", exc
    solve_s = _time.perf_counter() - t1
    if error is None:
        tr.refresh_kernel_values()
        tr.refresh_formed_states()
        tr.refresh_derivative_values()
    if stream is not None and stream is not sys.stdout:
        stream.close()

    if code is None:
        ipopt_status, status = "Exception", SolveStatus.ERROR
        if "evaluat" in message.lower() or "nan" in message.lower():
            status = SolveStatus.EVALUATION_ERROR
    else:
        ipopt_status, status = IPOPT_STATUS.get(code, (f"status {code}", SolveStatus.ERROR))
        if status is SolveStatus.USER_STOP and cb.timed_out:
            status = SolveStatus.TIME_LIMIT
            message = f"stopped by infmcm's time limit of {time_limit} s ({message})"
        elif status is SolveStatus.USER_STOP and cb.stopped is not None:
            message = f"stopped by the stop rule: {cb.stopped} ({message})"
    seconds = {"transcribe": transcribe_s, **{f"transcribe.{k}": v for k, v in tr.seconds.items()}}
    seconds["solve"] = solve_s
    seconds["ipopt_setup"] = (cb.first - t1) if cb.first is not None else solve_s
    seconds["ipopt_iterations"] = (solve_s - seconds["ipopt_setup"])
    res = Results.from_transcription(
        tr,
        status=status,
        ipopt_status=ipopt_status,
        message=message,
        iterations=(cb.log.iteration[-1] if cb.log.iteration else 0),
        seconds=seconds,
        log=cb.log,
        options=opts,
        loaded=error is None,
    )
    if check and not status.success:
        raise SolveError(
            f"model '{model.name}': IPOPT did not converge: {ipopt_status} ({status.value}) "
            f"after {res.iterations} iterations: {message}",
            status=status,
            results=res,
        ) from error
    return res


def _solve_structured(model, prepared, time_limit, progress, progress_every, stop):
    """The structured path (:mod:`infmcm.structured`), with the same progress lines, time
    limit and stop rule as IPOPT's."""
    from .structured.driver import solve_structured

    cb = _Progress(sys.stdout if progress else None, time_limit, progress_every, stop)
    cb.start = _time.perf_counter()
    res = solve_structured(prepared, lambda it, f, pr, du, mu: cb(None, None, it, f, pr, du, mu,
                                                                  0, 0, 0, 0, 0), cb.log)
    if res.status is SolveStatus.USER_STOP and cb.timed_out:
        res.status = SolveStatus.TIME_LIMIT
        res.message = f"stopped by infmcm's time limit of {time_limit} s"
    elif res.status is SolveStatus.USER_STOP and cb.stopped is not None:
        res.message = f"stopped by the stop rule: {cb.stopped}"
    return res


def _has_fileno(stream):
    try:
        stream.fileno()
        return True
    except (AttributeError, io.UnsupportedOperation, ValueError):
        return False
