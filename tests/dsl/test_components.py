"""Parameters, variables, distributions, derivatives and point evaluations: valid data is
kept, invalid data raises ModelError naming the component."""

import math

import numpy as np
import pytest

import infmcm as im
from infmcm.errors import ModelError

NAN, INF = float("nan"), math.inf


@pytest.fixture
def m():
    m = im.InfiniteModel("c")
    m.tau = im.InfiniteParameter(im.Interval(0, 1))
    m.x = im.InfiniteVar(m.tau)
    m.v = im.Var()
    return m


# ---------------------------------------------------------------------- Interval
def test_interval_holds_floats_and_contains():
    iv = im.Interval(-1, 2)
    assert (iv.lb, iv.ub) == (-1.0, 2.0) and isinstance(iv.lb, float)
    assert 0.5 in iv and -1 in iv and 2 in iv and 2.1 not in iv
    assert str(iv) == "[-1, 2]"


@pytest.mark.parametrize("lb, ub", [(1, 1), (2, 1), (0.0, -1e-12)])
def test_interval_empty_or_reversed(lb, ub):
    with pytest.raises(ModelError, match=f"Interval\\({lb}, {ub}\\) is empty or reversed"):
        im.Interval(lb, ub)


@pytest.mark.parametrize("lb, ub, name", [(NAN, 1, "lb"), (0, INF, "ub"), (-INF, 0, "lb"), (0, "1", "ub"), (True, 2, "lb")])
def test_interval_needs_finite_numbers(lb, ub, name):
    with pytest.raises(ModelError, match=f"Interval {name} = .* must be a finite number"):
        im.Interval(lb, ub)


def test_infinite_parameter_domain_and_supports():
    with pytest.raises(ModelError, match="needs an Interval domain"):
        im.InfiniteParameter((0, 1))
    with pytest.raises(ModelError, match="strictly increasing"):
        im.InfiniteParameter(im.Interval(0, 1), supports=[0.5, 0.2])
    with pytest.raises(ModelError, match="leave the domain"):
        im.InfiniteParameter(im.Interval(0, 1), supports=[0.5, 1.5])
    with pytest.raises(ModelError, match="finite"):
        im.InfiniteParameter(im.Interval(0, 1), supports=[NAN])
    assert im.InfiniteParameter(im.Interval(0, 1), supports=[0.25, 0.5]).supports == (0.25, 0.5)


# ---------------------------------------------------------------------- variables
def test_var_bounds_and_starts_are_kept(m):
    m.a = im.Var(bounds=(-1, 2), start=0.5)
    m.b = im.Var(bounds=(None, INF))
    m.c = im.InfiniteVar(m.tau, bounds=(-INF, 3), start=lambda t: t)
    assert m.a.bounds == (-1.0, 2.0) and m.a.start == 0.5
    assert m.b.bounds == (None, None)
    assert m.c.bounds == (None, 3.0) and callable(m.c.start)


@pytest.mark.parametrize("make", [lambda m: im.Var(bounds=(2, 1)), lambda m: im.InfiniteVar(m.tau, bounds=(2, 1))])
def test_reversed_bounds_name_the_variable(m, make):
    with pytest.raises(ModelError, match="bounds of 'speed' are reversed: lb = 2.0 > ub = 1.0"):
        m.speed = make(m)
    assert "speed" not in m._components


@pytest.mark.parametrize(
    "bounds, pattern",
    [
        ((NAN, 1), "lower bound of 'speed' is nan"),
        ((0, NAN), "upper bound of 'speed' is nan"),
        ((INF, None), "lower bound of 'speed' is inf; no value can satisfy it"),
        ((None, -INF), "upper bound of 'speed' is -inf; no value can satisfy it"),
        ((0, "1"), "upper bound of 'speed' is '1'"),
        ((True, 1), "lower bound of 'speed' is True"),
        ((0, 1, 2), "bounds of 'speed' must be a pair"),
        (3.0, "bounds of 'speed' must be a pair"),
    ],
)
def test_invalid_bounds_name_the_variable(m, bounds, pattern):
    with pytest.raises(ModelError, match=pattern):
        m.speed = im.Var(bounds=bounds)


@pytest.mark.parametrize("start", [NAN, INF, -INF, "0", True])
def test_invalid_starts_name_the_variable(m, start):
    with pytest.raises(ModelError, match="start of 'speed' is"):
        m.speed = im.Var(start=start)
    with pytest.raises(ModelError, match="start of 'path' is"):
        m.path = im.InfiniteVar(m.tau, start=start)


def test_infinite_var_parameters(m):
    with pytest.raises(ModelError, match="needs at least one infinite parameter"):
        im.InfiniteVar()
    with pytest.raises(ModelError, match="not an InfiniteParameter or a RandomParameter"):
        im.InfiniteVar(m.v)
    with pytest.raises(ModelError, match="same parameter twice"):
        im.InfiniteVar(m.tau, m.tau)


# ---------------------------------------------------------------------- Parameter
def test_parameter_value_can_change(m):
    m.p = im.Parameter(2)
    assert m.p.value == 2.0 and isinstance(m.p.value, float)
    m.p.value = -0.5
    assert m.p.value == -0.5


@pytest.mark.parametrize("bad", [NAN, INF, -INF, True, "2", None])
def test_parameter_needs_a_finite_number(m, bad):
    with pytest.raises(ModelError, match="parameter 'gain' must hold a finite number"):
        m.gain = im.Parameter(bad)
    m.p = im.Parameter(1.0)
    with pytest.raises(ModelError, match="parameter 'p' must hold a finite number"):
        m.p.value = bad
    assert m.p.value == 1.0


# ---------------------------------------------------------------------- random parameters
def test_uniform_distribution():
    u = im.Uniform([0, -1], [2, 3])
    assert u.dim == 2 and u.volume == 8.0
    np.testing.assert_array_equal(u.mean(), [1.0, 1.0])
    np.testing.assert_array_equal(u.from_unit([[0.5, 0.25]]), [[1.0, 0.0]])
    np.testing.assert_array_equal(u.contains([[1, 0], [2.5, 0]]), [True, False])
    assert u.describe() == "U([0, 2] x [-1, 3])" and im.Uniform(2, 5).describe() == "U[2, 5]"


@pytest.mark.parametrize(
    "low, high, pattern",
    [
        (NAN, 1, "Uniform low = nan is not finite"),
        (0, INF, "Uniform high = inf is not finite"),
        (-INF, 0, "Uniform low = -inf is not finite"),
        ([0, NAN], [1, 1], "Uniform low .* is not finite"),
        (1, 0, "high\\[0\\] = 0.0 is not above low\\[0\\] = 1.0"),
        ([0, 1], [1, 1], "high\\[1\\] = 1.0 is not above low\\[1\\] = 1.0"),
        ([0, 0], [1, 1, 1], "low has 2 entries and high 3"),
        ([[0]], [[1]], "flat sequence"),
    ],
)
def test_uniform_invalid(low, high, pattern):
    with pytest.raises(ModelError, match=pattern):
        im.Uniform(low, high)


def test_random_parameter(m):
    m.w = im.RandomParameter(im.Uniform([0, 0], [1, 1]))
    assert m.w.dim == 2 == len(m.w) and m.w[1].index == 1 and m.w[-1].index == 1
    assert [c.index for c in m.w] == [0, 1]
    with pytest.raises(ModelError, match="random parameter 'w' has 2 component\\(s\\); index 2"):
        m.w[2]
    with pytest.raises(ModelError, match="needs a Distribution"):
        im.RandomParameter((0, 1))


# ---------------------------------------------------------------------- derivatives
def test_deriv_of_a_finite_variable_names_it(m):
    with pytest.raises(ModelError, match="deriv of the finite variable 'v'.*'tau'"):
        im.deriv(m.v, m.tau)


def test_deriv_misuse(m):
    m.w = im.RandomParameter(im.Uniform(0, 1))
    m.s = im.InfiniteParameter(im.Interval(0, 2))
    with pytest.raises(ModelError, match="with respect to 'w'.*InfiniteParameter"):
        im.deriv(im.InfiniteVar(m.tau, m.w), m.w)
    with pytest.raises(ModelError, match="deriv of 'x' with respect to 's', which 'x' does not depend on"):
        im.deriv(m.x, m.s)
    with pytest.raises(ModelError, match="deriv takes an InfiniteVar"):
        im.deriv(m.x + 1, m.tau)
    with pytest.raises(ModelError, match="order must be a positive integer"):
        im.deriv(m.x, m.tau, order=0)
    d2 = im.deriv(m.x, m.tau, 2)
    assert d2.variable is m.x and d2.wrt == (m.tau, m.tau) and str(d2) == "d^2x/dtau^2"


# ---------------------------------------------------------------------- point evaluation
@pytest.mark.parametrize("t", [-0.1, 1.5])
def test_point_evaluation_outside_the_domain(m, t):
    with pytest.raises(ModelError, match=f"'x' evaluated at tau = {t}, outside its domain \\[0, 1\\]"):
        m.x(t)


def test_point_evaluation_misuse(m):
    m.w = im.RandomParameter(im.Uniform(0, 1))
    m.y = im.InfiniteVar(m.tau, m.w)
    with pytest.raises(ModelError, match="'y' depends on \\(tau, w\\); give one value per parameter"):
        m.y(0.5)
    with pytest.raises(ModelError, match="fixed value of the random parameter 'w'"):
        m.y(0.5, 0.3)
    with pytest.raises(ModelError, match="'x' evaluated at nan"):
        m.x(NAN)
    with pytest.raises(ModelError, match="every parameter left free"):
        m.x(m.tau)
    assert m.y(1, m.w).point == {m.tau: 1.0}
    dx1 = im.deriv(m.x, m.tau)(1.0)
    assert str(dx1) == "[dx/dtau](1)"


# ---------------------------------------------------------------------- measures
def test_measure_parameters(m):
    m.w = im.RandomParameter(im.Uniform(0, 1))
    with pytest.raises(ModelError, match="integral over the random parameter 'w': use expect"):
        im.integral(m.x, m.w)
    with pytest.raises(ModelError, match="expect over the interval parameter 'tau': use integral"):
        im.expect(m.x, m.tau)
    with pytest.raises(ModelError, match="must be an InfiniteParameter"):
        im.integral(m.x, m.v)
    with pytest.raises(ModelError, match="must be a RandomParameter"):
        im.expect(m.x, m.v)
    with pytest.raises(ModelError, match="measure form 'dense' is unknown"):
        im.integral(m.x, m.tau, form="dense")
    assert im.integral(m.x, m.tau, form="lift").form is im.MeasureForm.LIFT
