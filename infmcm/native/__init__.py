"""The AMPL external function library of infmcm (``infmcm_functions.c``).

IPOPT sees a Pyomo model through PyNumero's AMPL Solver Library interface, so functions
that Pyomo cannot write into an NL file (``atan2``, ``erf``, the normal distribution
function) are supplied as AMPL external functions, with exact first and second
derivatives, from a small C library. :func:`library_path` compiles it on first use into
Pyomo's own directory for compiled extensions (``$PYOMO_CONFIG_DIR/lib``, by default
``~/.pyomo/lib``) under a name that carries a hash of the C source, so an edited source is
rebuilt and an unchanged one never is.

:data:`FUNCTIONS` maps the DSL's function names to the library's symbol names; use them
as ``pyomo.environ.ExternalFunction(library=library_path(), function=FUNCTIONS[name])``
(or :func:`external_function`).
"""

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile

from infmcm.errors import ModelError, SetupError

#: DSL function name -> symbol registered by ``funcadd_ASL`` in the library.
FUNCTIONS = {
    'atan2': 'infmcm_atan2',
    'erf': 'infmcm_erf',
    'normal_cdf': 'infmcm_normal_cdf',
}

SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'infmcm_functions.c')

#: Where Debian's ``libamplsolver-dev`` puts ``funcadd.h``.
DEFAULT_ASL_INCLUDE = '/usr/include/ampl-netlib-solvers'

#: Environment variable naming another directory that holds ``funcadd.h``.
ASL_INCLUDE_ENV = 'INFMCM_ASL_INCLUDE'

_APT_HINT = (
    "install the AMPL Solver Library headers: apt-get install libamplsolver-dev "
    "(as root, or with sudo), or set {env} to the directory holding funcadd.h"
).format(env=ASL_INCLUDE_ENV)

_library_cache = {}


def source_hash():
    """The first 8 hex digits of the SHA-256 of the C source."""
    with open(SOURCE, 'rb') as f:
        return hashlib.sha256(f.read()).hexdigest()[:8]


def library_dir():
    """Pyomo's directory for compiled extensions: ``$PYOMO_CONFIG_DIR/lib``."""
    from pyomo.common import envvar

    return os.path.join(envvar.PYOMO_CONFIG_DIR, 'lib')


def library_file():
    """The absolute path the compiled library has (whether it exists yet or not)."""
    return os.path.join(library_dir(), 'libinfmcm_functions-%s.so' % source_hash())


def asl_include_dir():
    """The directory holding ``funcadd.h``; raises :class:`SetupError` if there is none."""
    override = os.environ.get(ASL_INCLUDE_ENV)
    if override:
        if os.path.isfile(os.path.join(override, 'funcadd.h')):
            return os.path.abspath(override)
        raise SetupError(
            "%s=%s holds no funcadd.h: point it at the directory of the AMPL Solver "
            "Library headers, or unset it and run: apt-get install libamplsolver-dev"
            % (ASL_INCLUDE_ENV, override)
        )
    if os.path.isfile(os.path.join(DEFAULT_ASL_INCLUDE, 'funcadd.h')):
        return DEFAULT_ASL_INCLUDE
    raise SetupError(
        "cannot compile the infmcm external function library: funcadd.h not found in %s; "
        "%s" % (DEFAULT_ASL_INCLUDE, _APT_HINT)
    )


def c_compiler():
    """The C compiler command: ``$CC`` if set, else ``cc``; raises :class:`SetupError`."""
    cc = os.environ.get('CC') or 'cc'
    path = shutil.which(cc)
    if path is None:
        raise SetupError(
            "cannot compile the infmcm external function library: no C compiler %r on "
            "PATH; install a C compiler: apt-get install gcc (or set CC)" % cc
        )
    return path


def _check_loads(path):
    try:
        lib = ctypes.CDLL(path)
        lib.funcadd_ASL  # noqa: B018 -- raises AttributeError when the symbol is missing
    except (OSError, AttributeError) as exc:
        raise SetupError(
            "the compiled external function library %s does not load or lacks "
            "funcadd_ASL: %s" % (path, exc)
        ) from exc


def compile_library(target=None):
    """Compile the C source into ``target`` (default :func:`library_file`) atomically.

    The compiler writes to a temporary file in the target's directory, the result is
    loaded once to check it exports ``funcadd_ASL``, and only then renamed onto the
    target, so a concurrent or interrupted build never leaves a broken library behind.
    """
    target = target or library_file()
    include = asl_include_dir()
    cc = c_compiler()
    outdir = os.path.dirname(target)
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as exc:
        raise SetupError(
            "cannot create %s for the external function library: %s; make it writable "
            "or set PYOMO_CONFIG_DIR to a writable directory" % (outdir, exc)
        ) from exc
    fd, tmp = tempfile.mkstemp(prefix='.libinfmcm_functions-', suffix='.so.tmp', dir=outdir)
    os.close(fd)
    cmd = [cc, '-O2', '-shared', '-fPIC', '-I' + include, '-o', tmp, SOURCE, '-lm']
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SetupError(
                "compiling the infmcm external function library failed (%s):\n%s\n"
                "check that a working C compiler is installed (apt-get install gcc) and "
                "that %s holds the AMPL headers (apt-get install libamplsolver-dev)"
                % (' '.join(cmd), (proc.stderr or proc.stdout).strip(), include)
            )
        _check_loads(tmp)
        os.chmod(tmp, 0o755)  # mkstemp made it private; a library is world-readable
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def library_path(build=True):
    """The absolute path of the compiled external function library.

    Compiles it first if it is absent (unless ``build`` is false, in which case a missing
    library raises :class:`SetupError`). Raises :class:`SetupError`, saying what to
    install, when it cannot be built.
    """
    target = library_file()
    if _library_cache.get(target):
        return target
    if not os.path.isfile(target):
        if not build:
            raise SetupError(
                "the infmcm external function library %s has not been built; run "
                "`%s -m infmcm.toolchain` (or `make setup`)" % (target, sys.executable)
            )
        compile_library(target)
    _library_cache[target] = True
    return target


def external_function(name):
    """A new ``pyomo.environ.ExternalFunction`` for the DSL function ``name``."""
    from pyomo.environ import ExternalFunction

    try:
        symbol = FUNCTIONS[name]
    except KeyError:
        raise ModelError(
            "no external function %r; known: %s" % (name, ', '.join(sorted(FUNCTIONS)))
        ) from None
    return ExternalFunction(library=library_path(), function=symbol)
