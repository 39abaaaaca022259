"""The vectorised measure kernel: exact derivatives, agreement with the Pyomo forms."""

import numpy as np
import pyomo.environ as pyo
import pytest

import infmcm as im
from infmcm.dsl.measures import MeasureForm
from infmcm.transcribe import kernels
from infmcm.transcribe.pyomo_model import transcribe


def tracking_model(form):
    """min int u^2 s.t. E_w[exp(-int (x - w)^2 + theta w sin(x) dt)] >= 0.8 with a finite theta."""
    m = im.InfiniteModel("tracking")
    m.t = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform((0.5, -1.0), (1.5, 1.0)))
    m.th = im.Var(bounds=(-1, 1), start=0.3)
    m.x = im.InfiniteVar(m.t, start=lambda t: 0.5 * t)
    m.u = im.InfiniteVar(m.t, bounds=(-5, 5), start=0.5)
    m.ode = im.Constraint(im.deriv(m.x, m.t) == m.u)
    m.x0 = im.Constraint(m.x(0) == 0)
    g = (m.x - m.w[0]) ** 2 + 0.2 * m.th * m.w[1] * im.sin(m.x) + 0.1 * m.th**2
    m.cover = im.Constraint(im.expect(im.exp(-im.integral(g, m.t)), m.w, form=form) >= 0.8)
    m.obj = im.Objective(im.integral(m.u**2, m.t) + (m.th - 0.5) ** 2)
    return m


GRID = dict(time=im.Collocation(nfe=5, ncp=2), samples=im.MonteCarlo(30, seed=3))


def _kernel(model):
    t = transcribe(model, **GRID)
    ((meas, out, kern),) = t.kernels.values()
    u0 = np.array([v.value for v in out.parent_block().inputs.values()])
    return t, out, kern, u0


def test_kernel_matches_its_shape_and_is_chosen():
    t, out, kern, u0 = _kernel(tracking_model("kernel"))
    ((meas, _, _),) = t.kernels.values()
    inner = meas.body.args[0].arg  # exp(-integral(...))
    assert t.forms[id(meas)][1] is MeasureForm.KERNEL
    assert t.forms[id(inner)][1] is MeasureForm.KERNEL
    others = [f for m, f in t.forms.values() if m is not meas and m is not inner]
    assert others == [MeasureForm.EXPAND]  # the objective's integral of u^2
    assert kern.Kz == 1 and kern.nth == 1 and kern.N == 10  # Radau points of 5 elements
    assert kern.n == 11 and len(u0) == 11


def test_kernel_value_equals_the_pyomo_expression():
    m = tracking_model("kernel")
    t, out, kern, u0 = _kernel(m)
    expanded = transcribe(tracking_model("expand"), **GRID)
    body = pyo.value(expanded.pyomo.component("cover").body)  # at the same start values
    assert kern.evaluate(u0)[0] == pytest.approx(body, rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_derivatives_agree_with_finite_differences(seed):
    _, _, kern, u0 = _kernel(tracking_model("kernel"))
    rng = np.random.default_rng(seed)
    u = u0 + 0.3 * rng.standard_normal(u0.size)
    R, g, H = kern.evaluate(u)
    d = rng.standard_normal(u.size)
    h = 1e-5
    fd_g = (kern.evaluate(u + h * d)[0] - kern.evaluate(u - h * d)[0]) / (2 * h)
    assert fd_g == pytest.approx(g @ d, rel=1e-8)
    fd_h = (kern.evaluate(u + h * d)[1] - kern.evaluate(u - h * d)[1]) / (2 * h)
    np.testing.assert_allclose(fd_h, H @ d, rtol=1e-6, atol=1e-8 * np.abs(H @ d).max())
    np.testing.assert_allclose(H, H.T, atol=1e-13)


def test_kernel_and_lift_reach_the_same_optimum():
    r_k = tracking_model("kernel").solve(**GRID, progress=False)
    r_l = tracking_model("lift").solve(**GRID, progress=False)
    assert r_k.objective == pytest.approx(r_l.objective, rel=1e-6)
    m = r_k.model
    np.testing.assert_allclose(r_k.value(m.x), r_l.value(r_l.model.x), atol=1e-5)
    assert r_k.value(m.th) == pytest.approx(r_l.value(r_l.model.th), abs=1e-5)
    assert r_k.measure_forms() != r_l.measure_forms()


def test_auto_picks_the_kernel_on_large_grids_only():
    small = transcribe(tracking_model("auto"), **GRID)
    assert not small.kernels and small.lifted
    big = transcribe(tracking_model("auto"), time=im.Collocation(nfe=20, ncp=2),
                     samples=im.MonteCarlo(kernels.KERNEL_MIN_POINTS // 40 + 1, seed=0))
    assert big.kernels


def test_measures_of_other_shapes_are_not_kernels():
    m = im.InfiniteModel("other")
    m.t = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform(0, 1))
    m.y = im.InfiniteVar(m.t, m.w)  # depends on w: not the kernel's shape
    e = im.expect(im.integral(m.y**2, m.t), m.w)
    assert kernels.match(e) is None
    assert kernels.match(im.integral(m.y, m.t)) is None


def test_value_only_path_equals_the_full_evaluation():
    _, _, kern, u0 = _kernel(tracking_model("kernel"))
    u = u0 + 0.1
    v = kern.value(u)  # not cached yet: the derivative-free path
    assert v == pytest.approx(kern.evaluate(u)[0], rel=1e-13)
