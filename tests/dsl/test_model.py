"""The model: declaration, constraints, the objective, validation, and print(model)."""

import math

import pytest

import infmcm as im
from infmcm.errors import ModelError


@pytest.fixture
def m():
    m = im.InfiniteModel("demo")
    m.tau = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform(0, 2))
    m.x = im.InfiniteVar(m.tau, start=0.0)
    m.u = im.InfiniteVar(m.tau, bounds=(-1, 1))
    m.y = im.InfiniteVar(m.tau, m.w)
    m.z = im.InfiniteVar(m.w, bounds=(0, None))
    m.tf = im.Var(bounds=(0.5, 10))
    m.k = im.Parameter(0.25)
    return m


# ---------------------------------------------------------------------- declaration
def test_components_by_kind(m):
    assert m.infinite_parameters == [m.tau] and m.random_parameters == [m.w]
    assert m.variables == [m.tf] and m.infinite_variables == [m.x, m.u, m.y, m.z]
    assert m.parameters == [m.k]
    assert m.component("x") is m.x and m.x.name == "x" and m.x.model is m
    assert m.add("q", im.Var()) is m.q


def test_declaration_errors(m):
    with pytest.raises(ModelError, match="already has a infinite variable named 'x'"):
        m.x = im.InfiniteVar(m.tau)
    with pytest.raises(ModelError, match="'x' is a infinite variable of model 'demo'"):
        m.x = 3.0
    other = im.InfiniteModel("other")
    with pytest.raises(ModelError, match="variable 'tf' already belongs to model 'demo'"):
        other.tf = m.tf
    with pytest.raises(ModelError, match="component name 'a b'"):
        m.add("a b", im.Var())
    with pytest.raises(ModelError, match="not a model component"):
        m.add("q", 3.0)
    with pytest.raises(ModelError, match="model 'demo' has no component 'nope'"):
        m.component("nope")
    with pytest.raises(AttributeError):
        m.nope
    del m.k
    assert m.parameters == []


def test_two_objectives_are_refused(m):
    m.obj = im.Objective(m.tf)
    with pytest.raises(ModelError, match="model 'demo' already has the objective 'obj'; a model has one objective"):
        m.obj2 = im.Objective(2 * m.tf)
    del m.obj
    m.obj2 = im.Objective(2 * m.tf)
    assert m.objective is m.obj2


def test_missing_objective(m):
    with pytest.raises(ModelError, match="model 'demo' has no objective"):
        m.objective
    m.c = im.Constraint(m.tf >= 1)
    with pytest.raises(ModelError, match="model 'demo' has no objective"):
        m.solve(time=im.FiniteDifference(2), samples=im.MonteCarlo(2))


def test_objective_checks(m):
    with pytest.raises(ModelError, match="objective 'cost' depends on tau.*integral"):
        m.cost = im.Objective(m.x)
    with pytest.raises(ModelError, match="objective 'cost' depends on w.*expect"):
        m.cost = im.Objective(m.z)
    with pytest.raises(ModelError, match="sense must be 'min' or 'max'"):
        im.Objective(m.tf, sense="minimise")
    m.cost = im.Objective(im.integral(m.x**2, m.tau) + im.expect(m.z, m.w), sense="max")
    assert m.cost.sense == "max"


# ---------------------------------------------------------------------- constraints
def test_constraint_forms(m):
    m.eq = im.Constraint(im.deriv(m.x, m.tau) == m.u)
    m.le = im.Constraint(m.x <= 2)
    m.ge = im.Constraint(m.z >= m.w)
    m.rng = im.Constraint((-1, m.x + m.tf, 3))
    m.kw = im.Constraint(m.tf, lb=1, ub=m.k)
    m.pt = im.Constraint(m.x(0) == 1)
    assert m.eq.is_equality and m.eq.params == (m.tau,)
    assert m.le.lb is None and m.le.ub.value == 2.0 and m.le.body is m.x
    assert m.ge.params == (m.w,) and m.ge.lb.value == 0.0
    assert (m.rng.lb.value, m.rng.ub.value) == (-1.0, 3.0) and not m.rng.is_equality
    assert m.kw.ub is m.k
    assert m.pt.params == () and m.pt.is_equality


def test_constraint_with_no_variable_names_it(m):
    with pytest.raises(ModelError, match="constraint 'fixed' involves no variable: 'k\\*tau' is fixed data"):
        m.fixed = im.Constraint(m.k * m.tau >= 0)
    with pytest.raises(ModelError, match="constraint 'fixed' involves no variable"):
        m.fixed = im.Constraint(m.w <= 3)


@pytest.mark.parametrize(
    "make, pattern",
    [
        (lambda m: im.Constraint((2, m.tf, 1)), "constraint 'bad' has lb = 2.0 > ub = 1.0"),
        (lambda m: im.Constraint(m.tf, lb=3, ub=-3), "constraint 'bad' has lb = 3.0 > ub = -3.0"),
        (lambda m: im.Constraint(m.tf), "constraint 'bad' has neither a relation nor bounds"),
        (lambda m: im.Constraint(m.tf <= 1, lb=0), "constraint 'bad' gives a relation and lb/ub"),
        (lambda m: im.Constraint((0, m.tf)), "constraint 'bad': a range is a triple"),
        (lambda m: im.Constraint((None, m.tf, None)), "constraint 'bad' has no bound at all"),
        (lambda m: im.Constraint(m.tf, ub=math.inf), "upper bound of constraint 'bad' is infinite"),
        (lambda m: im.Constraint(m.tf, lb=float("nan")), "lower bound of constraint 'bad' is nan"),
        (lambda m: im.Constraint(m.tf, ub=m.tau), "upper bound of constraint 'bad' depends on tau"),
        (lambda m: im.Constraint(1 <= 2), "constraint 'bad' got the boolean True"),
    ],
)
def test_constraint_errors_name_the_constraint(m, make, pattern):
    with pytest.raises(ModelError, match=pattern):
        m.bad = make(m)
    assert "bad" not in m._components


# ---------------------------------------------------------------------- validation
def test_measure_over_a_parameter_of_another_model(m):
    other = im.InfiniteModel("other")
    other.s = im.InfiniteParameter(im.Interval(0, 1))
    m.obj = im.Objective(m.tf + im.integral(m.tf * other.s, other.s))
    with pytest.raises(ModelError, match="'obj': integral over 's', a parameter that model 'demo' does not own"):
        m.validate()
    with pytest.raises(ModelError, match="integral over 's'"):
        m.solve(time=im.FiniteDifference(2), samples=im.MonteCarlo(2))


def test_measure_over_an_undeclared_random_parameter(m):
    v = im.RandomParameter(im.Uniform(0, 1))
    m.obj = im.Objective(im.expect((m.tf - v) ** 2, v))
    with pytest.raises(ModelError, match="'obj': expect over '<unnamed random parameter>', a parameter that model 'demo' does not own"):
        m.validate()


def test_variable_of_another_model(m):
    other = im.InfiniteModel("other")
    other.q = im.Var()
    m.c = im.Constraint(m.tf + other.q >= 1)
    m.obj = im.Objective(m.tf)
    with pytest.raises(ModelError, match="'c' uses the variable 'q', which model 'demo' does not own"):
        m.validate()


def test_derivatives_are_collected_once(m):
    m.a = im.Constraint(im.deriv(m.x, m.tau) == m.u)
    m.b = im.Constraint(im.deriv(m.x, m.tau) <= 1)
    m.c = im.Constraint(im.deriv(m.y, m.tau, 2) == 0)
    ds = m.derivatives()
    # one per variable and order; d2y/dtau2 contains dy/dtau as a node of its tree
    assert sorted((d.variable.name, len(d.wrt)) for d in ds) == [("x", 1), ("y", 1), ("y", 2)]


# ---------------------------------------------------------------------- printing
def test_print_model_shows_mathematics_and_ranges(m):
    m.dyn = im.Constraint(im.deriv(m.x, m.tau) == m.tf * m.u)
    m.dec = im.Constraint(im.deriv(m.y, m.tau) == -m.w * m.y)
    m.rec = im.Constraint(m.z >= m.w - m.tf)
    m.x0 = im.Constraint(m.x(0) == 1)
    m.box = im.Constraint((-2, m.x + m.k, 2))
    m.obj = im.Objective(
        m.tf + im.expect(im.exp(-m.tf * im.integral((m.y - m.w) ** 2, m.tau)), m.w) + im.expect(m.z, m.w)
    )
    text = str(m)
    lines = text.splitlines()
    assert lines[0] == "InfiniteModel 'demo'"
    for expected in [
        "    tau in [0, 1]",
        "    w ~ U[0, 2]  (random, dimension 1)",
        "    k = 0.25  (fixed)",
        "    tf in [0.5, 10]",
        "    x(tau)",
        "    u(tau) in [-1, 1]",
        "    y(tau, w)",
        "    z(w) in [0, inf]",
        "  minimise  tf + E[w](exp(-tf*integral[tau in [0, 1]]((y(tau, w) - w)^2))) + E[w](z(w))",
        "    dyn: dx/dtau == tf*u(tau)    for all tau in [0, 1]",
        "    dec: dy/dtau == -w*y(tau, w)    for all tau in [0, 1], samples of w",
        "    rec: z(w) >= w - tf    for all samples of w",
        "    x0: x(0) == 1",
        "    box: -2 <= x(tau) + k <= 2    for all tau in [0, 1]",
    ]:
        assert expected in lines, (expected, text)


@pytest.mark.parametrize(
    "make, text",
    [
        (lambda m: m.tf - 3 * m.k, "tf - 3*k"),
        (lambda m: m.tf + (-3) * m.k, "tf - 3*k"),
        (lambda m: m.tf - (-3) * m.k, "tf + 3*k"),
        (lambda m: m.tf - (-m.k) / m.tf, "tf + k/tf"),
        (lambda m: m.tf - (m.k + 1), "tf - (k + 1)"),
        (lambda m: -(m.tf + 1) * m.k, "-(tf + 1)*k"),
        (lambda m: (m.tf + 1) ** 2, "(tf + 1)^2"),
        (lambda m: -m.tf**2, "-tf^2"),
        (lambda m: (-m.tf) ** 2, "(-tf)^2"),
        (lambda m: (-2.0) ** m.tf, "(-2)^tf"),
        (lambda m: m.tf ** -1, "tf^(-1)"),
        (lambda m: m.tf / (m.k * m.tf), "tf/(k*tf)"),
        (lambda m: m.tf - 0.5, "tf - 0.5"),
        (lambda m: im.atan2(m.k, m.tf), "atan2(k, tf)"),
        (lambda m: m.y(0.5, m.w), "y(0.5, w)"),
        (lambda m: im.deriv(m.x, m.tau)(0), "[dx/dtau](0)"),
    ],
)
def test_expression_text(m, make, text):
    assert str(make(m)) == text
