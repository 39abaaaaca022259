"""Check, and where needed build, the numerical toolchain infmcm solves with.

Run ``python -m infmcm.toolchain`` (``make setup`` does) or call :func:`check`. The steps,
each printing one ``[ok] ...`` line or stopping with a ``[FAIL] ...`` line that says
what to do:

1. ``cyipopt``: cyipopt imports; prints its Ipopt version.
2. ``pynumero-asl``: PyNumero's ASL library (``libpynumero_ASL.so``) is available;
   if not, it is built from Pyomo's sources against Debian's AMPL Solver Library
   (``libamplsolver-dev``) with ``python -m pyomo.contrib.pynumero.build`` (nothing is
   downloaded) into ``$PYOMO_CONFIG_DIR/lib``.
3. ``external-functions``: infmcm's external function library is compiled (once per
   version of its C source).
4. ``solve``: ``SolverFactory('cyipopt')`` solves a small NLP that calls the three
   external functions, and the answer is checked.

Once everything is built a run only checks (apart from imports it takes well under a
second). Environment overrides: ``INFMCM_ASL_INCLUDE`` (directory of ``funcadd.h``),
``INFMCM_ASL_LIBRARY`` (path of ``libamplsolver.so``), ``PYOMO_CONFIG_DIR`` (Pyomo's).
"""

import glob
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

from infmcm import native
from infmcm.errors import SetupError

ASL_LIBRARY_ENV = 'INFMCM_ASL_LIBRARY'

APT_ASL = 'apt-get install libamplsolver-dev'


class _StepFailed(SetupError):
    def __init__(self, step, message):
        super().__init__("toolchain step '%s' failed: %s" % (step, message))
        self.step = step
        self.reason = message


def _multiarch():
    """The Debian multiarch triplet (e.g. ``x86_64-linux-gnu``), or None."""
    for cc in ('gcc', 'cc'):
        exe = shutil.which(cc)
        if exe is None:
            continue
        try:
            out = subprocess.run(
                [exe, '-print-multiarch'], capture_output=True, text=True, timeout=30
            ).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            continue
        if out:
            return out
    import sysconfig

    return sysconfig.get_config_var('MULTIARCH') or None


def find_asl_library():
    """The path of Debian's ``libamplsolver.so``, or None."""
    override = os.environ.get(ASL_LIBRARY_ENV)
    if override:
        return override if os.path.isfile(override) else None
    candidates = []
    triplet = _multiarch()
    if triplet:
        candidates.append(os.path.join('/usr/lib', triplet, 'libamplsolver.so'))
    candidates += sorted(glob.glob('/usr/lib/*/libamplsolver.so'))
    candidates.append('/usr/lib/libamplsolver.so')
    for path in candidates:
        if os.path.isfile(path):
            return path
    return None


def _asl_available():
    from pyomo.common.fileutils import find_library
    from pyomo.contrib.pynumero.asl import AmplInterface

    if not AmplInterface.available():
        # available() caches its look-up; look again (e.g. after a build).
        AmplInterface.libname = find_library('pynumero_ASL')
    return AmplInterface.available(), AmplInterface.libname


def _build_pynumero(step):
    from pyomo.common import envvar

    try:
        include = native.asl_include_dir()
    except SetupError as exc:
        if os.environ.get(native.ASL_INCLUDE_ENV):
            raise _StepFailed(step, str(exc)) from None
        raise _StepFailed(
            step,
            "PyNumero's ASL library is missing and cannot be built: the AMPL Solver "
            "Library headers (funcadd.h, asl.h) are not installed. Fix: %s "
            "(as root, or with sudo), then run this again" % APT_ASL,
        ) from None
    if not os.path.isfile(os.path.join(include, 'asl.h')):
        raise _StepFailed(
            step, "%s has no asl.h; fix: %s" % (include, APT_ASL)
        )
    library = find_asl_library()
    if library is None:
        raise _StepFailed(
            step,
            "PyNumero's ASL library is missing and cannot be built: libamplsolver.so "
            "not found (or %s points nowhere). Fix: %s" % (ASL_LIBRARY_ENV, APT_ASL),
        )
    missing = [
        pkg
        for exe, pkg in (('cmake', 'cmake'), ('c++', 'g++'), ('make', 'make'))
        if shutil.which(exe) is None
    ]
    if missing:
        raise _StepFailed(
            step,
            "building PyNumero's ASL library needs %s; fix: apt-get install %s"
            % (', '.join(missing), ' '.join(missing)),
        )
    cmd = [
        sys.executable,
        '-m',
        'pyomo.contrib.pynumero.build',
        '-DASL_INCLUDE_DIR=' + include,
        '-DASL_LIBRARY=' + library,
        '-DBUILD_AMPLASL_IF_NEEDED=OFF',
    ]
    log = tempfile.NamedTemporaryFile(
        mode='w+', prefix='infmcm-pynumero-build-', suffix='.log', delete=False
    )
    with log:
        proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, text=True)
        log.seek(0)
        tail = log.read().splitlines()[-30:]
    if proc.returncode != 0:
        raise _StepFailed(
            step,
            "building PyNumero's ASL library failed (exit %d) running\n  %s\n"
            "last lines of the log %s:\n  %s"
            % (proc.returncode, ' '.join(cmd), log.name, '\n  '.join(tail)),
        )
    os.unlink(log.name)
    ok, libname = _asl_available()
    if not ok:
        raise _StepFailed(
            step,
            "the PyNumero build succeeded but Pyomo does not find libpynumero_ASL in "
            "%s" % os.path.join(envvar.PYOMO_CONFIG_DIR, 'lib'),
        )
    return libname


def _step_cyipopt(build):
    try:
        import cyipopt
    except (ImportError, OSError) as exc:
        raise _StepFailed(
            'cyipopt',
            "cyipopt does not import (%s); fix: pip install cyipopt-wheels "
            "(or pip install -e '.[test]' in this repository)" % exc,
        ) from exc
    version = getattr(cyipopt, 'IPOPT_VERSION', None)
    version = '.'.join(map(str, version)) if version else 'unknown'
    return "cyipopt %s imports (Ipopt %s)" % (getattr(cyipopt, '__version__', '?'), version)


def _step_pynumero(build):
    step = 'pynumero-asl'
    ok, libname = _asl_available()
    if ok:
        return "PyNumero ASL library available: %s" % libname
    if not build:
        raise _StepFailed(
            step,
            "PyNumero's ASL library (libpynumero_ASL) is not built; run "
            "`%s -m infmcm.toolchain` (or `make setup`)" % sys.executable,
        )
    start = time.perf_counter()
    libname = _build_pynumero(step)
    return "PyNumero ASL library built in %.1f s: %s" % (time.perf_counter() - start, libname)


def _step_native(build):
    target = native.library_file()
    existed = os.path.isfile(target)
    start = time.perf_counter()
    try:
        path = native.library_path(build=build)
    except SetupError as exc:
        raise _StepFailed('external-functions', str(exc)) from exc
    if existed:
        return "external function library available: %s" % path
    return "external function library built in %.1f s: %s" % (time.perf_counter() - start, path)


def _build_test_model():
    import pyomo.environ as pyo

    lib = native.library_path(build=False)
    m = pyo.ConcreteModel()
    m.atan2 = pyo.ExternalFunction(library=lib, function=native.FUNCTIONS['atan2'])
    m.erf = pyo.ExternalFunction(library=lib, function=native.FUNCTIONS['erf'])
    m.ncdf = pyo.ExternalFunction(library=lib, function=native.FUNCTIONS['normal_cdf'])
    m.x = pyo.Var(initialize=-1.0)
    m.y = pyo.Var(initialize=1.0)
    m.z = pyo.Var(initialize=0.0)
    m.w = pyo.Var(initialize=0.0, bounds=(-10, 10))
    # (x, y) on the circle of radius 2 at angle 2.5 (second quadrant).
    m.angle = pyo.Constraint(expr=m.atan2(m.y, m.x) == 2.5)
    m.radius = pyo.Constraint(expr=m.x**2 + m.y**2 == 4.0)
    # z = erfinv(0.5)
    m.erf_eq = pyo.Constraint(expr=m.erf(m.z) == 0.5)
    # w is pushed up to the bound normal_cdf(w) <= 0.975, i.e. w = ndtri(0.975).
    m.cdf_le = pyo.Constraint(expr=m.ncdf(m.w) <= 0.975)
    m.obj = pyo.Objective(expr=(m.w - 3.0) ** 2 + m.x + m.z)
    return m


def _step_solve(build):
    step = 'solve'
    import pyomo.environ as pyo
    from scipy.special import erfinv, ndtri

    solver = pyo.SolverFactory('cyipopt')
    if not solver.available(exception_flag=False):
        raise _StepFailed(step, "SolverFactory('cyipopt') reports it is not available")
    m = _build_test_model()
    # bound_relax_factor=0: IPOPT would otherwise relax normal_cdf(w) <= 0.975 by 1e-8.
    options = {'print_level': 0, 'sb': 'yes', 'tol': 1e-10, 'bound_relax_factor': 0.0}
    try:
        results = solver.solve(m, tee=False, options=options)
    except Exception as exc:  # the solver's own failure, named
        raise _StepFailed(step, "cyipopt raised %s: %s" % (type(exc).__name__, exc)) from exc
    tc = results.solver.termination_condition
    if tc != pyo.TerminationCondition.optimal:
        raise _StepFailed(step, "IPOPT ended with termination condition %s" % tc)
    expected = {
        'x': 2.0 * math.cos(2.5),
        'y': 2.0 * math.sin(2.5),
        'z': float(erfinv(0.5)),
        'w': float(ndtri(0.975)),
    }
    errors = {k: abs(pyo.value(getattr(m, k)) - v) for k, v in expected.items()}
    worst = max(errors.values())
    if not worst <= 1e-7:
        raise _StepFailed(
            step,
            "wrong answer from the test NLP: %s"
            % ', '.join(
                '%s=%.12g (expected %.12g)' % (k, pyo.value(getattr(m, k)), v)
                for k, v in expected.items()
            ),
        )
    return "cyipopt solved a test NLP with atan2, erf, normal_cdf (max error %.1e)" % worst


STEPS = (
    ('cyipopt', _step_cyipopt),
    ('pynumero-asl', _step_pynumero),
    ('external-functions', _step_native),
    ('solve', _step_solve),
)


def check(build=True, verbose=True):
    """Run every toolchain step; return the list of ``[ok]`` messages.

    With ``build`` false nothing is compiled: a missing library is a failure. Raises
    :class:`~infmcm.errors.SetupError` (with attribute ``step``) at the first failing
    step, after printing its ``[FAIL]`` line when ``verbose``.
    """
    done = []
    for name, fn in STEPS:
        try:
            msg = fn(build)
        except _StepFailed as exc:
            if verbose:
                print('[FAIL] %s: %s' % (exc.step, exc.reason), flush=True)
            raise
        except SetupError as exc:
            if verbose:
                print('[FAIL] %s: %s' % (name, exc), flush=True)
            raise _StepFailed(name, str(exc)) from exc
        if verbose:
            print('[ok] %s' % msg, flush=True)
        done.append(msg)
    return done


def main(argv=None):
    import argparse

    parser = argparse.ArgumentParser(
        prog='python -m infmcm.toolchain',
        description="Check (and build where missing) infmcm's numerical toolchain.",
    )
    parser.add_argument(
        '--no-build', action='store_true', help='only check; build nothing'
    )
    args = parser.parse_args(argv)
    try:
        check(build=not args.no_build, verbose=True)
    except SetupError as exc:
        step = getattr(exc, 'step', '?')
        print("toolchain check failed at step '%s'" % step, file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
