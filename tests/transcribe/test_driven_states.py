"""Kernels on the drivers of linear ODEs (kernel_states="driven")."""

import numpy as np
import pyomo.environ as pyo
import pytest

import infmcm as im
from infmcm.status import SolveStatus
from infmcm.transcribe import kernels
from infmcm.transcribe.options import Collocation, FiniteDifference
from infmcm.transcribe.pyomo_model import transcribe


def nomoto_model(min_time=False, piecewise="constant", quasi_steady=False):
    """A vehicle at speed T (the mission time on tau in [0, 1]) steered by a rudder u
    through a first-order lag (r' = T (K u - r) / T_N), or with r = K u at once; the
    exposure to a target at the random point w depends on (x, y, psi)."""
    m = im.InfiniteModel("nomoto")
    m.t = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform((0.2, -0.6), (1.2, 0.6)))
    m.T = im.Var(bounds=(0.5, 4.0), start=1.5) if min_time else im.Parameter(1.5)
    m.K = im.Parameter(2.0)
    m.x = im.InfiniteVar(m.t, start=lambda t: 1.5 * t)
    m.y = im.InfiniteVar(m.t, start=0.0)
    m.psi = im.InfiniteVar(m.t, bounds=(-3, 3), start=0.0)
    m.u = im.InfiniteVar(m.t, bounds=(-1, 1), start=0.1, piecewise=piecewise)
    m.dx = im.Constraint(im.deriv(m.x, m.t) == m.T * im.cos(m.psi))
    m.dy = im.Constraint(m.T * im.sin(m.psi) == im.deriv(m.y, m.t))
    if quasi_steady:
        m.dpsi = im.Constraint(im.deriv(m.psi, m.t) == m.T * m.K * m.u)
    else:
        m.r = im.InfiniteVar(m.t, start=0.0)
        m.dpsi = im.Constraint(im.deriv(m.psi, m.t) == m.T * m.r)
        # linear with a tau-dependent coefficient and a constant term, written either side
        m.dr = im.Constraint(m.T * (m.K * m.u - (1 + 0.5 * m.t) * m.r + 0.05) / 0.3 == im.deriv(m.r, m.t))
        m.r0 = im.Constraint(m.r(0) == 0.1)
    m.x0 = im.Constraint(m.x(0) == 0)
    m.y0 = im.Constraint(m.y(0) == 0)
    m.psi0 = im.Constraint(m.psi(0) == 0.3)
    gamma = 6.0 * im.exp(-((m.x - m.w[0]) ** 2 + (m.y - m.w[1]) ** 2) / 0.1) * (1.0 + 0.2 * im.cos(m.psi))
    risk = im.expect(im.exp(-im.integral(m.T * gamma, m.t)), m.w, form="kernel")
    if min_time:
        m.risk = im.Constraint(risk <= 0.5)
        m.obj = im.Objective(m.T + 0.01 * im.integral(m.u ** 2, m.t))
    else:
        m.obj = im.Objective(risk + 0.01 * im.integral(m.u ** 2, m.t))
    return m


GRID = dict(time=Collocation(nfe=5, ncp=3), samples=im.MonteCarlo(12, seed=1))


def _kernel(model, **kw):
    t = transcribe(model, **{**GRID, "kernel_states": "driven", **kw})
    ((_, out, kern),) = t.kernels.values()
    w0 = np.array([v.value for v in out.parent_block().inputs.values()])
    return t, out, kern, w0


@pytest.mark.parametrize("time", [Collocation(nfe=5, ncp=3), Collocation(nfe=6, ncp=2)])
@pytest.mark.parametrize("quasi_steady", [False, True])
def test_the_map_solves_pyomo_daes_equations_of_the_chain(time, quasi_steady):
    """The chain's states formed from arbitrary rudders and initial states satisfy the
    Pyomo model's own (derivative-eliminated) ODE equations and the rudder's hold on
    each element to rounding: the kernel's headings are the model's."""
    t, out, kern, w0 = _kernel(nomoto_model(quasi_steady=quasi_steady), time=time)
    assert isinstance(kern, kernels.DrivenStatesKernel)
    m, grid = t.model, t.grid[t.model.t]
    chain = [m.psi] if quasi_steady else [m.psi, m.r]
    assert [s.name for s in kern.chain] == [s.name for s in chain] and kern.drivers == [m.u]
    rng = np.random.default_rng(0)
    w = rng.uniform(-1, 1, kern.n)
    S = kern.chain_values(w)
    for k, s in enumerate(chain):
        for g, val in zip(grid, S[k]):
            t.vars[s][g].set_value(val)
    ends = [grid[i] for i in kern.driver_points[0]]
    for g in grid[1:]:  # the rudder of the element a point belongs to
        e = next(e for e in ends if e >= g - 1e-12)
        t.vars[m.u][g].set_value(w[ends.index(e)])
    checked = 0
    names = {"dpsi", "dr", "u_interpolation_constraints"}
    for con in t.pyomo.component_objects(pyo.Constraint, active=True):
        if con.name not in names:
            continue
        for i, c in con.items():
            # at t_0 the ODE holds the derivative value there, a variable of its own
            if c.active and not (con.name != "u_interpolation_constraints" and i == grid[0]):
                assert abs(pyo.value(c.body) - pyo.value(c.upper)) < 1e-11
                checked += 1
    assert checked >= len(chain) * (len(grid) - 1)
    # the wrapped kernel's inputs: the headings at its points, from the same solution
    L, l0 = kern.affine_map()
    v = kern.base_inputs(w)
    P = kern.base.P
    np.testing.assert_allclose(v[: len(P)], S[0, P], rtol=0, atol=1e-14)
    assert np.array_equal(v[len(P):], w[-len(v[len(P):]):])  # x(0), y(0) pass through


def test_driven_kernel_sizes_and_what_it_says():
    t, out, kern, _ = _kernel(nomoto_model())
    base = kern.base
    assert isinstance(base, kernels.IntegratedStatesKernel)
    assert (kern.nD, kern.m, kern.n) == (5, 2, 5 + 2 + 2)  # u a element; psi, r, x, y at t_0
    assert base.n == len(base.P) + 2
    text = kern.describe()
    assert "u at 5 elements" in text and "psi, r formed inside from their linear ODEs" in text
    inputs = list(out.parent_block().inputs.values())
    grid = t.grid[t.model.t]
    ends = [grid[i] for i in kern.driver_points[0]]
    assert inputs[:5] == [t.vars[t.model.u][g] for g in ends]
    assert inputs[5:] == [t.vars[v][grid[0]] for v in (t.model.psi, t.model.r, t.model.x, t.model.y)]
    # a rudder free at every collocation point: one input a point (15 of them), more
    # than the headings' 15 + 2, so the transcription keeps the wrapped kernel; built
    # by hand, the map still solves the chain's equations
    tf, _, plain, _ = _kernel(nomoto_model(piecewise=None))
    assert type(plain) is kernels.IntegratedStatesKernel
    grid = tf.grid[tf.model.t]
    index = {g: i for i, g in enumerate(grid)}
    free = kernels.DrivenStatesKernel(plain, *kernels.linear_chain(tf, tf.model.t, [tf.model.psi]),
                                      tf.cumulative_matrix(tf.model.t), tf.points[tf.model.t],
                                      [index[e] for e in tf.elements[tf.model.t][1:]])
    assert free.nD == 15 and free.n == 15 + 2 + 2 and "u at 15 points" in free.describe()
    w = np.random.default_rng(2).uniform(-1, 1, free.n)
    S = free.chain_values(w)
    for k, var in enumerate(free.chain):
        for g, val in zip(grid, S[k]):
            tf.vars[var][g].set_value(val)
    for g, val in zip(grid[1:], w[:15]):
        tf.vars[tf.model.u][g].set_value(val)
    for name in ("dpsi", "dr"):
        con = tf.pyomo.component(name)
        assert max(abs(pyo.value(con[g].body) - pyo.value(con[g].upper)) for g in grid[1:]) < 1e-11
    # one point an element (backward differences, Radau with one point): a rudder an
    # element and the chain's initial states are more inputs than the headings; the
    # kernel stays the wrapped one
    for time in (Collocation(nfe=8, ncp=1), FiniteDifference(8)):
        _, _, k, _ = _kernel(nomoto_model(), time=time)
        assert type(k) is kernels.IntegratedStatesKernel
        chain = kernels.linear_chain(t, t.model.t, [t.model.psi])
        assert [s.name for s, _, _ in chain[0]] == ["psi", "r"] and chain[1] == [t.model.u]


def test_no_chain_where_the_odes_are_not_linear_in_states_and_controls():
    # T a variable: T r is not affine; the kernel forms x, y only
    _, _, kern, _ = _kernel(nomoto_model(min_time=True))
    assert type(kern) is kernels.IntegratedStatesKernel
    m = nomoto_model()
    m.dr2 = im.Constraint(im.deriv(m.r, m.t) == m.r * m.u)  # a second ODE of r
    assert kernels.linear_chain(transcribe(m, **GRID), m.t, [m.psi]) is None


@pytest.mark.parametrize("expr, ok", [
    (lambda m: 2.0 * m.u - m.r / 0.3 + m.K * m.t, True),
    (lambda m: -(m.K * (m.u + 1.0)) / m.K, True),
    (lambda m: m.r * m.u, False),
    (lambda m: im.cos(m.r), False),
    (lambda m: m.u / m.r, False),
    (lambda m: m.r ** 2, False),
])
def test_affine_decomposition(expr, ok):
    m = nomoto_model()
    e = expr(m)
    is_var = lambda n: n is m.u or n is m.r
    part = kernels._affine(e, is_var)
    if not ok:
        assert part is None
        return
    terms, const = part
    rng = np.random.default_rng(1)
    for _ in range(3):  # sum c v + constant reproduces the expression
        vals = {id(m.u): rng.normal(), id(m.r): rng.normal(), id(m.t): rng.uniform()}
        ev = lambda x: _value(x, vals)
        assert ev(e) == pytest.approx(sum(ev(c) * vals[i] for i, (_, c) in terms.items()) + ev(const),
                                      rel=1e-14)


def _value(e, vals):
    from infmcm.transcribe.jets import Jet, JetEvaluator

    def leaf(n):
        if id(n) in vals:
            return Jet(np.asarray(vals[id(n)]))
        if isinstance(n, im.Parameter):
            return Jet(np.asarray(n.value))
        return None

    return float(JetEvaluator(leaf).evaluate(e).v)


@pytest.mark.parametrize("seed", [0, 1])
def test_driven_kernel_is_the_wrapped_one_through_the_map(seed, check_derivatives):
    """R(w) is the wrapped kernel's R at v = L w + l0; the gradient and Hessian over w
    agree with finite differences, and equal L^T g_v and L^T H_v L."""
    _, _, kern, w0 = _kernel(nomoto_model())
    rng = np.random.default_rng(seed)
    w = w0 + 0.3 * rng.standard_normal(w0.size)
    R, g, H = check_derivatives(kern, w, rng.standard_normal(w.size), 1e-6, hess_atol=1e-7,
                                sym_atol=1e-13 * np.abs(kern.evaluate(w)[2]).max())
    L, l0 = kern.affine_map()
    Rv, gv, Hv = kern.base.evaluate(L @ w + l0)
    assert R == Rv and kern.value(w) == R
    np.testing.assert_allclose(g, L.T @ gv, rtol=1e-12, atol=1e-14 * np.abs(gv).max())
    np.testing.assert_allclose(H, L.T @ Hv @ L, rtol=0, atol=1e-12 * np.abs(H).max())


def test_the_map_follows_the_parameters():
    """The chain's coefficients are read at evaluation: a new T moves the headings to
    where a kernel built with that T puts them, and back."""
    t, _, kern, w0 = _kernel(nomoto_model())
    w = w0 + 0.2
    S1 = kern.chain_values(w)
    t.model.T.value = 2.0
    S2 = kern.chain_values(w)
    assert np.abs(S1 - S2).max() > 1e-2
    other = nomoto_model()
    other.T.value = 2.0
    assert np.array_equal(S2, _kernel(other)[2].chain_values(w))
    t.model.T.value = 1.5
    assert np.array_equal(S1, kern.chain_values(w))


@pytest.mark.parametrize("quasi_steady", [False, True])
def test_driven_and_integrated_kernels_reach_the_same_optimum(quasi_steady):
    opts = dict(**GRID, progress=False, options={"tol": 1e-9})
    rd = nomoto_model(quasi_steady=quasi_steady).solve(kernel_states="driven", **opts)
    ri = nomoto_model(quasi_steady=quasi_steady).solve(kernel_states="integrated", **opts)
    assert rd.status is ri.status is SolveStatus.OPTIMAL
    assert rd.objective == pytest.approx(ri.objective, rel=1e-6)
    for name in ("x", "y", "psi", "u"):
        np.testing.assert_allclose(rd.value(getattr(rd.model, name)), ri.value(getattr(ri.model, name)),
                                   atol=1e-5)
