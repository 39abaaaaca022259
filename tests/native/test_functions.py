"""The external function library: values, exact derivatives, and use inside an IPOPT solve."""

import math
import os

import numpy as np
import pyomo.environ as pyo
import pytest
from scipy import special

from infmcm import native
from infmcm.errors import ModelError, SetupError

RTOL = 1e-12
ATOL = 1e-300


def close(a, b, rtol=RTOL, atol=ATOL):
    return abs(a - b) <= max(rtol * abs(b), atol)


@pytest.fixture(scope='module')
def funcs():
    lib = native.library_path()
    m = pyo.ConcreteModel()
    m.atan2 = pyo.ExternalFunction(library=lib, function=native.FUNCTIONS['atan2'])
    m.erf = pyo.ExternalFunction(library=lib, function=native.FUNCTIONS['erf'])
    m.normal_cdf = pyo.ExternalFunction(library=lib, function=native.FUNCTIONS['normal_cdf'])
    return m


# (y, x): all four quadrants, the axes, near the negative x-axis on both sides, and
# very large / very small magnitudes.
ATAN2_POINTS = [
    (1.0, 2.0),
    (3.0, -0.5),
    (-0.7, -4.0),
    (-2.5, 1.5),
    (1.0, 0.0),
    (-1.0, 0.0),
    (0.0, 1.0),
    (0.0, -1.0),
    (1e-9, -1.0),
    (-1e-9, -1.0),
    (1e-300, -1.0),
    (-1e-300, -1.0),
    (1e-3, -7.0),
    (-1e-3, -7.0),
    (1e200, 3e200),
    (-2e-200, -1e-200),
]

ERF_POINTS = [-6.0, -2.0, -0.5, -1e-10, 0.0, 1e-10, 0.3, 1.0, 2.5, 5.9, 27.0]

NCDF_POINTS = [-38.0, -30.0, -12.0, -5.0, -1.0, -1e-8, 0.0, 0.5, 1.959963984540054, 4.0, 8.0, 40.0]


def test_function_names():
    assert native.FUNCTIONS == {
        'atan2': 'infmcm_atan2',
        'erf': 'infmcm_erf',
        'normal_cdf': 'infmcm_normal_cdf',
    }


def test_library_path_is_hashed_and_in_pyomo_config_dir():
    from pyomo.common import envvar

    path = native.library_path()
    assert os.path.isabs(path) and os.path.isfile(path)
    assert os.path.dirname(path) == os.path.join(envvar.PYOMO_CONFIG_DIR, 'lib')
    assert os.path.basename(path) == 'libinfmcm_functions-%s.so' % native.source_hash()
    assert len(native.source_hash()) == 8


def test_compile_library_to_new_target(tmp_path):
    target = str(tmp_path / 'sub' / 'libtest.so')
    assert native.compile_library(target) == target
    assert os.path.isfile(target)
    assert [p.name for p in (tmp_path / 'sub').iterdir()] == ['libtest.so']  # no temp left


def test_missing_library_without_build_raises(monkeypatch, tmp_path):
    from pyomo.common import envvar

    monkeypatch.setattr(envvar, 'PYOMO_CONFIG_DIR', str(tmp_path))
    with pytest.raises(SetupError, match='infmcm.toolchain'):
        native.library_path(build=False)


def test_missing_header_raises_with_fix(monkeypatch, tmp_path):
    monkeypatch.setenv(native.ASL_INCLUDE_ENV, str(tmp_path))
    with pytest.raises(SetupError, match='apt-get install libamplsolver-dev'):
        native.compile_library(str(tmp_path / 'lib.so'))


def test_external_function_helper():
    m = pyo.ConcreteModel()
    m.erf = native.external_function('erf')
    assert isinstance(m.erf, pyo.ExternalFunction)
    assert close(pyo.value(m.erf(0.5)), math.erf(0.5))
    with pytest.raises(ModelError):
        native.external_function('sin')


@pytest.mark.parametrize('y,x', ATAN2_POINTS)
def test_atan2_value(funcs, y, x):
    got = pyo.value(funcs.atan2(y, x))
    assert close(got, float(np.arctan2(y, x))), (got, np.arctan2(y, x))


def test_atan2_origin_is_zero(funcs):
    f, g, h = funcs.atan2.evaluate_fgh([0.0, 0.0])
    assert f == 0.0
    assert list(g) == [0.0, 0.0]
    assert list(h) == [0.0, 0.0, 0.0]
    assert pyo.value(funcs.atan2(-0.0, -0.0)) == 0.0


@pytest.mark.parametrize('x', ERF_POINTS)
def test_erf_value(funcs, x):
    got = pyo.value(funcs.erf(x))
    assert close(got, float(special.erf(x))), (got, special.erf(x))


@pytest.mark.parametrize('x', NCDF_POINTS)
def test_normal_cdf_value(funcs, x):
    got = pyo.value(funcs.normal_cdf(x))
    assert close(got, float(special.ndtr(x))), (got, special.ndtr(x))


def test_normal_cdf_tails(funcs):
    # the lower tail keeps full relative accuracy (no 1 + erf cancellation)
    assert close(pyo.value(funcs.normal_cdf(-30.0)), 4.906713927148187e-198)
    assert pyo.value(funcs.normal_cdf(-30.0)) > 0.0
    assert close(pyo.value(funcs.normal_cdf(8.0)), 1.0 - 6.22096057427178e-16)


def vec_close(got, want, rtol=RTOL):
    # relative to the largest entry: entries such as y^2 - x^2 may cancel
    scale = max(max(abs(w) for w in want), ATOL)
    return all(abs(g - w) <= rtol * max(abs(w), scale) for g, w in zip(got, want)) and len(
        got
    ) == len(want)


@pytest.mark.parametrize('y,x', [p for p in ATAN2_POINTS if 1e-100 < max(map(abs, p)) < 1e100])
def test_atan2_derivatives(funcs, y, x):
    f, g, h = funcs.atan2.evaluate_fgh([y, x])
    r2 = x * x + y * y
    assert close(f, math.atan2(y, x))
    assert vec_close(g, [x / r2, -y / r2])
    # upper triangle, column-wise: (y,y), (y,x), (x,x)
    assert vec_close(h, [-2 * x * y / r2**2, (y * y - x * x) / r2**2, 2 * x * y / r2**2])


@pytest.mark.parametrize(
    'scale,check_hessian', [(1e155, False), (1e100, True), (1e-152, True), (1e-160, False)]
)
def test_atan2_derivatives_extreme_magnitudes(funcs, scale, check_hessian):
    """hypot-based formulas stay exact where x*x + y*y would overflow or underflow.

    (At 1e155 the Hessian, ~1e-310, is subnormal; at 1e-160 it overflows to inf.)
    """
    yy, xx = -2.0, 1.5
    f, g, h = funcs.atan2.evaluate_fgh([yy * scale, xx * scale])
    r2 = xx * xx + yy * yy
    assert close(f, math.atan2(yy, xx))
    assert vec_close(g, [xx / r2 / scale, -yy / r2 / scale])
    if check_hessian:
        want = [-2 * xx * yy / r2**2, (yy * yy - xx * xx) / r2**2, 2 * xx * yy / r2**2]
        assert vec_close([v * scale * scale for v in h], want)


@pytest.mark.parametrize('x', ERF_POINTS)
def test_erf_derivatives(funcs, x):
    f, g, h = funcs.erf.evaluate_fgh([x])
    d1 = 2.0 / math.sqrt(math.pi) * math.exp(-x * x)
    assert close(f, math.erf(x))
    assert vec_close(g, [d1])
    assert vec_close(h, [-2.0 * x * d1]) or (x == 0.0 and h[0] == 0.0)


@pytest.mark.parametrize('x', NCDF_POINTS)
def test_normal_cdf_derivatives(funcs, x):
    f, g, h = funcs.normal_cdf.evaluate_fgh([x])
    phi = math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)
    assert vec_close(g, [phi]) or (phi == 0.0 and g[0] == 0.0)
    assert vec_close(h, [-x * phi]) or (x * phi == 0.0 and h[0] == 0.0)


@pytest.mark.parametrize(
    'name,args',
    [('atan2', [0.8, -1.3]), ('atan2', [-0.4, 0.9]), ('erf', [0.7]), ('normal_cdf', [-1.2])],
)
def test_derivatives_match_finite_differences(funcs, name, args):
    """Independent of the analytic formulas above: g and h against central differences."""
    fn = getattr(funcs, name)
    f, g, h = fn.evaluate_fgh(args)
    n = len(args)
    eps = 1e-6
    for j in range(n):
        up = list(args)
        dn = list(args)
        up[j] += eps
        dn[j] -= eps
        fu, gu, _ = fn.evaluate_fgh(up)
        fd, gd, _ = fn.evaluate_fgh(dn)
        assert abs((fu - fd) / (2 * eps) - g[j]) < 1e-8
        for i in range(j + 1):
            assert abs((gu[i] - gd[i]) / (2 * eps) - h[i + j * (j + 1) // 2]) < 1e-8


def _solve(m):
    solver = pyo.SolverFactory('cyipopt')
    assert solver.available(), "run `python -m infmcm.toolchain` first"
    res = solver.solve(m, options={'print_level': 0, 'sb': 'yes', 'tol': 1e-12})
    assert res.solver.termination_condition == pyo.TerminationCondition.optimal
    return m


@pytest.mark.parametrize('angle', [2.5, -3.0, 0.4])
def test_cyipopt_solve_atan2(funcs, angle):
    m = pyo.ConcreteModel()
    m.f = pyo.ExternalFunction(library=native.library_path(), function='infmcm_atan2')
    m.x = pyo.Var(initialize=math.cos(angle) * 0.8 + 0.05)
    m.y = pyo.Var(initialize=math.sin(angle) * 0.8 - 0.05)
    m.c_angle = pyo.Constraint(expr=m.f(m.y, m.x) == angle)
    m.c_circle = pyo.Constraint(expr=m.x**2 + m.y**2 == 1.0)
    m.obj = pyo.Objective(expr=m.x + m.y)
    _solve(m)
    assert abs(pyo.value(m.x) - math.cos(angle)) < 1e-8
    assert abs(pyo.value(m.y) - math.sin(angle)) < 1e-8


def test_cyipopt_solve_erf_and_normal_cdf():
    lib = native.library_path()
    m = pyo.ConcreteModel()
    m.erf = pyo.ExternalFunction(library=lib, function='infmcm_erf')
    m.ncdf = pyo.ExternalFunction(library=lib, function='infmcm_normal_cdf')
    m.z = pyo.Var(initialize=0.0)
    m.w = pyo.Var(initialize=0.0)
    m.c_erf = pyo.Constraint(expr=m.erf(m.z) == 0.5)
    m.c_cdf = pyo.Constraint(expr=m.ncdf(m.w) == 0.1)
    # the objective is smooth and its minimiser over (z, w) is the unique feasible point
    m.obj = pyo.Objective(expr=(m.z - 1.0) ** 2 + (m.w + 2.0) ** 2)
    _solve(m)
    assert abs(pyo.value(m.z) - special.erfinv(0.5)) < 1e-8
    assert abs(pyo.value(m.w) - special.ndtri(0.1)) < 1e-8
