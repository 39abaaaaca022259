"""The expression tree: arithmetic, parameter dependence, functions, and what is refused."""

import math

import numpy as np
import pytest

import infmcm as im
from infmcm.dsl.expressions import Add, Call, Const, Mul, Neg, Pow, Relation
from infmcm.errors import ModelError


@pytest.fixture
def m():
    m = im.InfiniteModel("e")
    m.tau = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform(0, 1))
    m.x = im.InfiniteVar(m.tau)
    m.y = im.InfiniteVar(m.tau, m.w)
    m.v = im.Var()
    m.p = im.Parameter(2.0)
    return m


# ---------------------------------------------------------------------- structure
def test_arithmetic_builds_nodes_and_folds_constants(m):
    e = 2 * m.v + 3
    assert isinstance(e, Add) and isinstance(e.terms[0], Mul)
    assert isinstance(Const(2.0) * 3 + 1, Const) and (Const(2.0) * 3 + 1).value == 7.0
    assert (m.v + 0) is m.v and (m.v * 1) is m.v and (m.v / 1) is m.v and (m.v**1) is m.v
    assert isinstance(-(-m.v), type(m.v)) and -(-m.v) is m.v
    assert isinstance(m.v - m.v, Add)  # no algebraic simplification beyond constants
    # sums are flattened
    assert len((m.v + m.p + m.x + 1).terms) == 4


def test_params_track_infinite_dependence(m):
    assert m.x.params == (m.tau,)
    assert m.y.params == (m.tau, m.w)
    assert (m.x + m.w).params == (m.tau, m.w)
    assert (m.w * m.x).params == (m.tau, m.w)  # declaration order, not operand order
    assert im.integral(m.y, m.tau).params == (m.w,)
    assert im.expect(im.integral(m.y, m.tau), m.w).params == ()
    assert m.x(0).params == ()
    assert m.y(0.5, m.w).params == (m.w,)
    assert im.deriv(m.y, m.tau).params == (m.tau, m.w)
    assert (m.v * m.p).params == ()


def test_relations_are_not_expressions(m):
    r = m.v <= 3
    assert isinstance(r, Relation) and r.op == "<=" and r.params == ()
    assert (m.x == m.tau).params == (m.tau,)
    assert (m.v >= m.p).op == ">="


def test_numpy_ufuncs_map_to_infmcm_functions(m):
    e = np.exp(m.v)
    assert isinstance(e, Call) and e.function is im.exp
    assert np.arctan2(m.v, m.p).function is im.atan2
    assert isinstance(np.float64(2.0) * m.v, Mul)
    assert isinstance(np.array(3.0) + m.v, Add)
    assert isinstance(np.negative(m.v), Neg)
    assert isinstance(np.power(m.v, 2), Pow)


def test_functions_fold_numbers_and_map_arrays():
    assert im.atan2(1.0, -1.0) == math.atan2(1.0, -1.0)
    assert im.exp(0.0) == 1.0
    assert isinstance(im.exp(Const(1.0)), Const) and im.exp(Const(1.0)).value == math.e
    arr = np.array([-1.0, 0.0, 2.0])
    np.testing.assert_array_equal(im.normal_cdf(arr), 0.5 * (1 + np.vectorize(math.erf)(arr / math.sqrt(2))))
    np.testing.assert_array_equal(im.sigmoid(arr), 1 / (1 + np.exp(-arr)))


# ---------------------------------------------------------------------- refused
def test_strict_inequalities_are_refused(m):
    with pytest.raises(ModelError, match="strict inequality '<'.*'<='"):
        m.v < 1
    with pytest.raises(ModelError, match="strict inequality '>'.*'>='"):
        m.x > m.v


def test_chained_comparison_is_refused(m):
    with pytest.raises(ModelError, match="chained comparison") as info:
        im.Constraint(0 <= m.v <= 1)
    assert "'v >= 0'" in str(info.value) and "Constraint((lo, e, hi))" in str(info.value)
    with pytest.raises(ModelError, match="truth value of the infmcm expression 'v \\+ 1'"):
        if m.v + 1:
            pass


def test_math_functions_on_expressions_are_refused(m):
    with pytest.raises(ModelError, match="'x\\(tau\\)' has no numeric value.*infmcm.exp"):
        math.exp(m.x)
    with pytest.raises(ModelError, match="'v' has no numeric value"):
        math.atan2(m.v, 1.0)


@pytest.mark.parametrize("ufunc", [np.arcsinh, np.floor, np.abs])
def test_unsupported_numpy_ufunc_names_the_function(m, ufunc):
    with pytest.raises(ModelError, match=f"numpy function '{ufunc.__name__}' is not supported"):
        ufunc(m.v)


def test_numpy_non_ufunc_functions_are_refused(m):
    with pytest.raises(ModelError, match="numpy function 'fft' is not supported"):
        np.fft.fft(m.x)
    with pytest.raises(ModelError, match="numpy function 'sort'"):
        np.sort(m.v)
    with pytest.raises(ModelError, match="numpy function 'sum'"):
        np.sum(m.v)
    with pytest.raises(ModelError, match="numpy function 'add' is not supported"):
        np.add.reduce(m.v)  # a ufunc method other than a call


@pytest.mark.parametrize("bad", [float("nan"), math.inf, -math.inf, np.float64("nan")])
def test_non_finite_constants_are_refused(m, bad):
    with pytest.raises(ModelError, match="not finite"):
        m.v + bad
    with pytest.raises(ModelError, match="not finite"):
        bad * m.x


@pytest.mark.parametrize("bad", [True, "a", [1.0, 2.0], None, 1j])
def test_non_numbers_are_refused(m, bad):
    with pytest.raises(ModelError):
        m.v + bad


def test_division_by_constant_zero(m):
    with pytest.raises(ModelError, match="division of 'v' by the constant zero"):
        m.v / 0


def test_function_arity_and_domain():
    with pytest.raises(ModelError, match="atan2\\(\\) takes 2 argument"):
        im.atan2(1.0)
    with pytest.raises(ModelError, match="log\\(-1.0,\\) is undefined"):
        im.log(Const(-1.0))
    # plain numbers take the same path as constants: the package's error, not math's
    with pytest.raises(ModelError, match="log.*is undefined"):
        im.log(-1.0)
    with pytest.raises(ModelError, match="exp.*is undefined"):
        im.exp(1e4)
    with pytest.raises(ModelError, match="sqrt.*is undefined"):
        im.sqrt(Const(-4.0))
