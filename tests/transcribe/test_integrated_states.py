"""Kernels that form states inside them: those the time scheme integrates
(kernel_states="integrated") and those of linear ODEs from their drivers ("driven")."""

import numpy as np
import pyomo.environ as pyo
import pytest

import infmcm as im
from infmcm.errors import ModelError, TranscriptionError
from infmcm.status import SolveStatus
from infmcm.transcribe import kernels, quadrature
from infmcm.transcribe.options import Collocation, FiniteDifference
from infmcm.transcribe.pyomo_model import transcribe


def vehicle_model(min_time=False, risk=0.5, steering="rate", piecewise="constant"):
    """A vehicle at speed T (the mission time on tau in [0, 1]); the exposure to a target
    at the random point w depends on (x, y, psi). ``steering`` 'rate': the control is
    the heading rate r; 'nomoto': a rudder u (``piecewise`` on the elements, or None)
    through a first-order lag, r' = T (K u - (1 + t / 2) r + 0.05) / 0.3 (linear, with a
    tau-dependent coefficient and a constant term); 'quasi': psi' = T K u."""
    m = im.InfiniteModel("vehicle")
    m.t = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform((0.2, -0.6), (1.2, 0.6)))
    m.T = im.Var(bounds=(0.5, 4.0), start=1.5) if min_time else im.Parameter(1.5)
    m.x = im.InfiniteVar(m.t, start=lambda t: 1.5 * t)
    m.y = im.InfiniteVar(m.t, start=0.0)
    m.psi = im.InfiniteVar(m.t, bounds=(-3, 3), start=0.0)
    m.dx = im.Constraint(im.deriv(m.x, m.t) == m.T * im.cos(m.psi))
    m.dy = im.Constraint(m.T * im.sin(m.psi) == im.deriv(m.y, m.t))  # either side
    if steering == "rate":
        m.r = effort = im.InfiniteVar(m.t, bounds=(-4, 4), start=0.0)
        m.dpsi = im.Constraint(im.deriv(m.psi, m.t) == m.T * m.r)
    else:
        m.K = im.Parameter(2.0)
        m.u = effort = im.InfiniteVar(m.t, bounds=(-1, 1), start=0.1, piecewise=piecewise)
        if steering == "quasi":
            m.dpsi = im.Constraint(im.deriv(m.psi, m.t) == m.T * m.K * m.u)
        else:
            m.r = im.InfiniteVar(m.t, start=0.0)
            m.dpsi = im.Constraint(im.deriv(m.psi, m.t) == m.T * m.r)
            m.dr = im.Constraint(m.T * (m.K * m.u - (1 + 0.5 * m.t) * m.r + 0.05) / 0.3 == im.deriv(m.r, m.t))
            m.r0 = im.Constraint(m.r(0) == 0.1)
    m.x0 = im.Constraint(m.x(0) == 0)
    m.y0 = im.Constraint(m.y(0) == 0)
    m.psi0 = im.Constraint(m.psi(0) == 0.3)
    gamma = 6.0 * im.exp(-((m.x - m.w[0]) ** 2 + (m.y - m.w[1]) ** 2) / 0.1) * (1.0 + 0.2 * im.cos(m.psi))
    risk_expr = im.expect(im.exp(-im.integral(m.T * gamma, m.t)), m.w, form="kernel")
    if min_time:
        m.risk = im.Constraint(risk_expr <= risk)
        m.obj = im.Objective(m.T + 0.01 * im.integral(effort ** 2, m.t))
    else:
        m.obj = im.Objective(risk_expr + 0.01 * im.integral(effort ** 2, m.t))
    return m


GRID = dict(time=Collocation(nfe=4, ncp=2), samples=im.MonteCarlo(12, seed=1))


def _kernel(model, **kw):
    t = transcribe(model, **{**GRID, "kernel_states": "integrated", **kw})
    ((_, out, kern),) = t.kernels.values()
    v0 = np.array([v.value for v in out.parent_block().inputs.values()])
    return t, out, kern, v0


# ---------------------------------------------------------------- the integration map
@pytest.mark.parametrize("ncp", [1, 2, 3, 5])
def test_cumulative_matrix_integrates_the_schemes_polynomials_exactly(ncp):
    """On Radau elements of unequal length, z(t) - z(0) = C z'(t) for every polynomial z
    of degree <= ncp (what the collocation polynomial reproduces), and the last row of
    C holds the Radau quadrature weights."""
    mod = transcribe(vehicle_model(), time=Collocation(nfe=3, ncp=ncp), samples=im.MonteCarlo(2))
    tau = mod.model.t
    pts, ends = mod.points[tau], mod.elements[tau]
    C = mod.cumulative_matrix(tau)
    assert C.shape == (len(pts), len(pts)) and not C[:, 0].any()
    for k in range(ncp + 1):
        z, dz = pts ** k, (k * pts ** (k - 1) if k else np.zeros_like(pts))
        np.testing.assert_allclose(z - z[0], C @ dz, atol=1e-14)
    np.testing.assert_allclose(C[-1], quadrature.weights(pts, ends, Collocation(3, ncp)), atol=1e-15)
    if ncp == 2:  # a degree-3 solution is not the collocation polynomial
        assert np.abs((pts ** 3 - C @ (3 * pts ** 2))).max() > 1e-4


def test_cumulative_matrix_of_backward_differences_and_of_the_schemes_without_one():
    pts = np.array([0.0, 0.25, 0.5, 1.0])
    C = quadrature.cumulative_matrix(pts, pts, FiniteDifference(3))
    np.testing.assert_allclose(C, [[0, 0, 0, 0], [0, 0.25, 0, 0], [0, 0.25, 0.25, 0], [0, 0.25, 0.25, 0.5]])
    for opt in (FiniteDifference(3, "forward"), FiniteDifference(3, "central"),
                Collocation(3, 2, "legendre")):
        assert quadrature.cumulative_matrix(pts, pts, opt) is None


def test_the_map_solves_pyomo_daes_collocation_equations():
    """States formed by the kernel from arbitrary headings satisfy the Pyomo model's own
    discretisation equations and ODEs to rounding: the kernel's x, y are the model's."""
    t, out, kern, v0 = _kernel(vehicle_model())
    assert isinstance(kern, kernels.IntegratedStatesKernel)
    rng = np.random.default_rng(0)
    v = v0.copy()
    v[: len(kern.P)] = rng.uniform(-2, 2, len(kern.P))  # headings at the kernel's points
    v[len(kern.P):len(kern.P) + 2] = [0.4, -0.2]  # x, y at tau = 0
    u = kern.inner_inputs(v).reshape(kern.inner.N, 3)
    m, pm, grid = t.model, t.pyomo, t.grid[t.model.t]
    kept = [g for g, k in zip(grid, kern.inner.keep) if k]
    for var, col in ((m.x, 0), (m.y, 1), (m.psi, 2)):
        for g, val in zip(kept, u[:, col]):
            t.vars[var][g].set_value(val)
    t.vars[m.x][grid[0]].set_value(0.4)
    t.vars[m.y][grid[0]].set_value(-0.2)
    t.vars[m.psi][grid[0]].set_value(0.3)
    for var, f in ((m.x, np.cos), (m.y, np.sin)):
        dv = t.derivs[(id(var), (id(m.t),))]
        for g in grid:
            dv[g].set_value(1.5 * f(t.vars[m.psi][g].value))
    checked = 0
    for con in pm.component_objects(pyo.Constraint, active=True):
        if con.name not in ("dx_dt_disc_eq", "dy_dt_disc_eq", "dx", "dy"):
            continue
        for c in con.values():
            assert abs(pyo.value(c.body) - pyo.value(c.upper if c.upper is not None else c.lower)) < 1e-12
            checked += 1
    assert checked >= 2 * 2 * (len(grid) - 1)  # both states' collocation equations and ODEs


def test_kernel_sizes_and_which_states_are_integrated():
    t, _, kern, _ = _kernel(vehicle_model())
    N = kern.inner.N
    assert [kern.inner.z[k].name for k in kern.elim] == ["x", "y"]
    assert [kern.inner.z[k].name for k in kern.kept] == ["psi"]
    assert (kern.inner.n, kern.n) == (3 * N, N + 2)  # psi at N points, x(0), y(0)
    assert not kern.thetas  # T is a Parameter here
    _, _, kt, _ = _kernel(vehicle_model(min_time=True))
    assert [v.name for v in kt.thetas] == ["T"] and kt.n == N + 3  # T enters the ODEs too
    _, _, plain, _ = _kernel(vehicle_model(), kernel_states="inputs")
    assert isinstance(plain, kernels.IntegralExpectationKernel) and plain.n == 3 * N
    ((_, _, default),) = transcribe(vehicle_model(), **GRID).kernels.values()
    assert isinstance(default, kernels.IntegratedStatesKernel)  # "integrated" is the default
    # psi' = T r: r is not an input of the kernel, so psi stays one; Legendre has no map
    _, _, leg, _ = _kernel(vehicle_model(), time=Collocation(nfe=4, ncp=2, scheme="legendre"))
    assert isinstance(leg, kernels.IntegralExpectationKernel)
    with pytest.raises(ModelError, match="kernel_states = 'states'.*'integrated'.*'inputs'"):
        transcribe(vehicle_model(), kernel_states="states", **GRID)


@pytest.mark.parametrize("min_time", [False, True])
@pytest.mark.parametrize("seed", [0, 1])
def test_integrated_kernel_derivatives_agree_with_finite_differences(min_time, seed, check_derivatives):
    _, _, kern, v0 = _kernel(vehicle_model(min_time=min_time))
    rng = np.random.default_rng(seed)
    v = v0 + 0.2 * rng.standard_normal(v0.size)
    R, _, H = kern.evaluate(v)
    assert kern.value(v) == R
    d = rng.standard_normal(v.size)
    check_derivatives(kern, v, d, 1e-6, hess_atol=1e-7, sym_atol=1e-13 * np.abs(H).max())


@pytest.mark.parametrize("min_time", [False, True])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_projected_hessian_is_the_full_one_projected(min_time, backend):
    """evaluate(u, project=P) gives P^T H P, assembled without H, and the same R and
    gradient; unprojected results stay cached, projected ones do not replace them."""
    t = transcribe(vehicle_model(min_time=min_time), **{**GRID, "kernel_states": "inputs"})
    ((_, out, k),) = t.kernels.values()
    args = (k.measure, k.integ, k.z, k.thetas, k.times, k.q, k.points, k.p)  # as test_kernels.py
    inner = kernels.IntegralExpectationKernel(*args, backend=backend)
    assert inner.backend == backend and inner.nth == (1 if min_time else 0)
    rng = np.random.default_rng(3)
    u = np.array([v.value for v in out.parent_block().inputs.values()]) + 0.1 * rng.standard_normal(inner.n)
    R, g, H = inner.evaluate(u)
    P = rng.standard_normal((inner.n, 7))
    Rp, gp, Hp = inner.evaluate(u, project=P)
    assert Rp == R and np.array_equal(gp, g)
    assert np.allclose(Hp, P.T @ H @ P, rtol=0, atol=1e-12 * np.abs(P.T @ H @ P).max())
    assert inner.evaluate(u)[2] is H  # the cache holds the unprojected result
    with pytest.raises(TranscriptionError, match="projection has 3 rows"):
        inner.evaluate(u, project=np.ones((3, 2)))


@pytest.mark.parametrize("min_time", [False, True])
def test_structured_projection_equals_the_dense_one(min_time, monkeypatch):
    """The numba path assembles G J from the integration matrix's structure (far part:
    one value per column below its element; near part: sparse) without G: the same R,
    gradient and Hessian as the dense G @ J to rounding; Cg^T A by the compiled helper
    equals the dense product, and Radau's Cg is mostly far (a few near entries a column)."""
    _, _, kern, v0 = _kernel(vehicle_model(min_time=min_time))
    inner = kern.inner
    assert inner.backend == "numba"
    rng = np.random.default_rng(4)
    v = v0 + 0.2 * rng.standard_normal(v0.size)
    A = rng.standard_normal((kern.Cg.shape[0], 9))
    np.testing.assert_allclose(kern._cg_rows(A), kern.Cg.T @ A, rtol=0, atol=1e-14 * np.abs(A).sum())
    assert kern._cg_nearT.nnz <= 3 * kern.Cg.shape[1] < np.count_nonzero(kern.Cg)
    R, g, H = kern.evaluate(v)
    real = inner.evaluate
    monkeypatch.setattr(inner, "evaluate", lambda u, project=None, project_gradients=None: real(u, project=project))
    kern._u = None
    Rd, gd, Hd = kern.evaluate(v)
    assert R == Rd
    np.testing.assert_allclose(g, gd, rtol=1e-12, atol=1e-14 * np.abs(gd).max())
    np.testing.assert_allclose(H, Hd, rtol=1e-11, atol=1e-13 * np.abs(Hd).max())


@pytest.mark.parametrize("kernel_states", ["integrated", "inputs"])
def test_value_keeps_the_jets_for_the_derivatives_at_the_same_point(kernel_states, monkeypatch):
    """value(u) computes the jets once; evaluate(u) right after reuses them (the same
    results as evaluate alone), and at another point computes its own."""
    _, _, kern, v0 = _kernel(vehicle_model(), kernel_states=kernel_states)
    inner = getattr(kern, "inner", kern)
    assert inner.backend == "numba"
    calls = []
    real = inner._compiled_jets
    monkeypatch.setattr(inner, "_compiled_jets", lambda *a, **k: calls.append(1) or real(*a, **k))
    v = v0 + 0.05
    R = kern.value(v)
    assert len(calls) == 1
    R1, g1, H1 = kern.evaluate(v)
    assert len(calls) == 1 and R1 == R  # the kept jets
    fresh = _kernel(vehicle_model(), kernel_states=kernel_states)[2]
    R2, g2, H2 = fresh.evaluate(v)
    assert R2 == R1 and np.array_equal(g2, g1) and np.array_equal(H2, H1)
    kern.value(v + 0.01)
    kern.evaluate(v + 0.02)  # not the point of the last value: its own jets
    assert len(calls) == 3
    assert inner._jets is None  # dropped once used or passed over
    # the jets' arrays are kept per chunk and refilled: a point's results do not depend
    # on what the arrays held before
    arrays = [id(a) for b in inner._buffers.values() for a in b]
    kern.value(v + 0.03)
    kern.value(v)
    R3, g3, H3 = kern.evaluate(v + 0.03)  # the arrays now hold v's jets: computed again
    R4, g4, H4 = _kernel(vehicle_model(), kernel_states=kernel_states)[2].evaluate(v + 0.03)
    assert R3 == R4 and np.array_equal(g3, g4) and np.array_equal(H3, H4)
    assert [id(a) for b in inner._buffers.values() for a in b] == arrays


@pytest.mark.parametrize("min_time", [False, True])
def test_integrated_and_input_states_reach_the_same_optimum(min_time):
    opts = dict(**GRID, progress=False, options={"tol": 1e-9})
    ri = vehicle_model(min_time).solve(kernel_states="integrated", **opts)
    rs = vehicle_model(min_time).solve(kernel_states="inputs", **opts)
    assert ri.objective == pytest.approx(rs.objective, rel=1e-6)
    for name in ("x", "y", "psi"):
        np.testing.assert_allclose(ri.value(getattr(ri.model, name)), rs.value(getattr(rs.model, name)),
                                   atol=1e-5)
    assert ri.measure_forms() == rs.measure_forms()


# ---------------------------------------------------------------- driven states
DRIVEN_GRID = dict(time=Collocation(nfe=5, ncp=3), samples=im.MonteCarlo(12, seed=1))


def _driven(model, **kw):
    return _kernel(model, **{**DRIVEN_GRID, "kernel_states": "driven", **kw})


@pytest.mark.parametrize("time", [Collocation(nfe=5, ncp=3), Collocation(nfe=6, ncp=2)])
@pytest.mark.parametrize("quasi_steady", [False, True])
def test_the_map_solves_pyomo_daes_equations_of_the_chain(time, quasi_steady):
    """The chain's states formed from arbitrary rudders and initial states satisfy the
    Pyomo model's own (derivative-eliminated) ODE equations and the rudder's hold on
    each element to rounding: the kernel's headings are the model's."""
    t, out, kern, w0 = _driven(vehicle_model(steering="quasi" if quasi_steady else "nomoto"), time=time)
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
    t, out, kern, _ = _driven(vehicle_model(steering="nomoto"))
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
    tf, _, plain, _ = _driven(vehicle_model(steering="nomoto", piecewise=None))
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
        _, _, k, _ = _driven(vehicle_model(steering="nomoto"), time=time)
        assert type(k) is kernels.IntegratedStatesKernel
        chain = kernels.linear_chain(t, t.model.t, [t.model.psi])
        assert [s.name for s, _, _ in chain[0]] == ["psi", "r"] and chain[1] == [t.model.u]


def test_no_chain_where_the_odes_are_not_linear_in_states_and_controls():
    # T a variable: T r is not affine; the kernel forms x, y only
    _, _, kern, _ = _driven(vehicle_model(min_time=True, steering="nomoto"))
    assert type(kern) is kernels.IntegratedStatesKernel
    m = vehicle_model(steering="nomoto")
    m.dr2 = im.Constraint(im.deriv(m.r, m.t) == m.r * m.u)  # a second ODE of r
    assert kernels.linear_chain(transcribe(m, **DRIVEN_GRID), m.t, [m.psi]) is None


@pytest.mark.parametrize("expr, ok", [
    (lambda m: 2.0 * m.u - m.r / 0.3 + m.K * m.t, True),
    (lambda m: -(m.K * (m.u + 1.0)) / m.K, True),
    (lambda m: m.r * m.u, False),
    (lambda m: im.cos(m.r), False),
    (lambda m: m.u / m.r, False),
    (lambda m: m.r ** 2, False),
])
def test_affine_decomposition(expr, ok):
    m = vehicle_model(steering="nomoto")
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
    _, _, kern, w0 = _driven(vehicle_model(steering="nomoto"))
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
    t, _, kern, w0 = _driven(vehicle_model(steering="nomoto"))
    w = w0 + 0.2
    S1 = kern.chain_values(w)
    t.model.T.value = 2.0
    S2 = kern.chain_values(w)
    assert np.abs(S1 - S2).max() > 1e-2
    other = vehicle_model(steering="nomoto")
    other.T.value = 2.0
    assert np.array_equal(S2, _driven(other)[2].chain_values(w))
    t.model.T.value = 1.5
    assert np.array_equal(S1, kern.chain_values(w))


@pytest.mark.parametrize("quasi_steady", [False, True])
def test_driven_and_integrated_kernels_reach_the_same_optimum(quasi_steady):
    opts = dict(**DRIVEN_GRID, progress=False, options={"tol": 1e-9})
    rd = vehicle_model(steering="quasi" if quasi_steady else "nomoto").solve(kernel_states="driven", **opts)
    ri = vehicle_model(steering="quasi" if quasi_steady else "nomoto").solve(kernel_states="integrated", **opts)
    assert rd.status is ri.status is SolveStatus.OPTIMAL
    assert rd.objective == pytest.approx(ri.objective, rel=1e-6)
    for name in ("x", "y", "psi", "u"):
        np.testing.assert_allclose(rd.value(getattr(rd.model, name)), ri.value(getattr(ri.model, name)),
                                   atol=1e-5)


def test_a_kernel_with_no_integrated_state_gets_the_chain_too(check_derivatives):
    """An integrand of the heading alone (nothing for the integrated form to take out):
    the driven kernel wraps the plain one and its risk is the plain kernel's at the
    headings the map forms."""
    m = im.InfiniteModel("heading")
    m.t = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform(-1.0, 1.0))
    m.psi = im.InfiniteVar(m.t, start=0.0)
    m.r = im.InfiniteVar(m.t, start=0.0)
    m.u = im.InfiniteVar(m.t, bounds=(-1, 1), start=0.2, piecewise="constant")
    m.dpsi = im.Constraint(im.deriv(m.psi, m.t) == 2.0 * m.r)
    m.dr = im.Constraint(im.deriv(m.r, m.t) == 3.0 * (m.u - m.r))
    m.psi0 = im.Constraint(m.psi(0) == 0.0)
    m.r0 = im.Constraint(m.r(0) == 0.0)
    m.obj = im.Objective(im.expect(im.exp(-im.integral(im.exp(-(m.psi - m.w) ** 2), m.t)), m.w, form="kernel"))
    t, _, kern, w0 = _driven(m)
    assert isinstance(kern, kernels.DrivenStatesKernel) and not kern.base.elim
    assert kern.n == 5 + 2 and kern.base.n == 15
    w = w0 + np.random.default_rng(4).uniform(-0.5, 0.5, kern.n)
    plain = transcribe(m, **{**DRIVEN_GRID, "kernel_states": "inputs"})
    ((_, _, ref),) = plain.kernels.values()
    psi = kern.chain_values(w)[0]
    assert kern.value(w) == pytest.approx(ref.value(psi[kern.base.P]), rel=1e-14)
    check_derivatives(kern, w, np.random.default_rng(5).standard_normal(kern.n), 1e-6, hess_atol=1e-7,
                      sym_atol=1e-13 * np.abs(kern.evaluate(w)[2]).max())
    _, _, integ, _ = _driven(m, kernel_states="integrated")
    assert type(integ) is kernels.IntegralExpectationKernel  # no wrapper without a chain's use


# ---------------------------------------------------------------- formed states out of the NLP
@pytest.mark.parametrize("eliminate", [True, False])
def test_formed_states_leave_the_nlp_and_are_solved_back(eliminate):
    """x and y, formed inside the kernel and used by nothing else, leave the NLP with
    their ODEs; after a solve their values solve those equations again."""
    from pyomo.contrib.pynumero.interfaces.pyomo_grey_box_nlp import PyomoNLPWithGreyBoxBlocks

    t = transcribe(vehicle_model(), **GRID, kernel_states="integrated", eliminate_derivatives=eliminate)
    cons, dvars = t.formed
    # with the derivative values kept, their discretisation equations go too
    want = {"dx", "dy"} | (set() if eliminate else {"dx_dt_disc_eq", "dy_dt_disc_eq"})
    assert {c.parent_component().name for c in cons} == want and len(cons) == len(dvars)
    assert not any(c.active for c in cons)
    first = min(t.grid[next(iter(t.grid))])
    names = PyomoNLPWithGreyBoxBlocks(t.pyomo).primals_names()
    assert not any(n.startswith(("x[", "y[")) and not n.endswith(f"[{first}]") for n in names)
    assert any(n.startswith("psi[") for n in names) and f"x[{first}]" in names
    # the values solve the equations at other headings too
    rng = np.random.default_rng(5)
    for v in t.vars[t.model.psi].values():
        v.set_value(float(rng.uniform(-1, 1)))
    t.refresh_formed_states()
    assert all(c.active for c in cons)
    for c in cons:
        assert abs(pyo.value(c.body) - pyo.value(c.upper)) < 1e-10


@pytest.mark.parametrize("min_time", [False, True])
def test_formed_states_out_of_the_nlp_keep_the_optimum(min_time, monkeypatch):
    from infmcm.transcribe import pyomo_model

    opts = dict(**GRID, progress=False, options={"tol": 1e-10})
    out = vehicle_model(min_time).solve(**opts)
    monkeypatch.setattr(pyomo_model, "drop_formed_states", lambda t: None)
    kept = vehicle_model(min_time).solve(**opts)
    assert out.success and kept.success
    assert out.objective == pytest.approx(kept.objective, rel=1e-7)
    for name in ("x", "y", "psi"):
        np.testing.assert_allclose(out.value(getattr(out.model, name)), kept.value(getattr(kept.model, name)),
                                   atol=1e-6)


def test_formed_states_stay_where_something_else_uses_them():
    m = vehicle_model()
    m.xend = im.Constraint(m.x(1) <= 5)  # another equation holds x at the end
    t = transcribe(m, **GRID, kernel_states="integrated")
    assert t.formed == ((), ()) and all(c.active for c in t.pyomo.dx.values())
    t = transcribe(vehicle_model(), **GRID, kernel_states="inputs")  # x, y kernel inputs
    assert t.formed == ((), ())
