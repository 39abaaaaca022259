"""GridValues: a DSL expression compiled over a (time point, sample) grid, against the
same formula written with numpy here."""

import numpy as np
import pytest
from scipy import special

import infmcm as im
from infmcm.errors import ModelError
from infmcm.transcribe import compiled
from infmcm.transcribe.grid_values import GridValues

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not installed")


def model():
    m = im.InfiniteModel("grid-values")
    m.t = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform((0.5, -1.0), (1.5, 1.0)))
    m.p = im.Parameter(1.7)
    m.x = im.InfiniteVar(m.t)
    m.y = im.InfiniteVar(m.t)
    x, y, w0, w1 = m.x, m.y, m.w[0], m.w[1]
    s = (x - w0) ** 2 + (y - w1) ** 2
    g = (im.exp(-s) * im.erf(x * w1) + im.atan2(y - w1, x - w0) + im.log10(2.0 + im.sin(x))
         + im.sigmoid(3.0 * (y - w0)) + im.sqrt(1.0 + s) * m.p + im.normal_cdf(x - y) / (2.0 + w0))
    return m, g


def reference(X, Y, W, p):
    x, y = X[:, None], Y[:, None]
    w0, w1 = W[:, 0][None, :], W[:, 1][None, :]
    s = (x - w0) ** 2 + (y - w1) ** 2
    return (np.exp(-s) * special.erf(x * w1) + np.arctan2(y - w1, x - w0) + np.log10(2.0 + np.sin(x))
            + special.expit(3.0 * (y - w0)) + np.sqrt(1.0 + s) * p + special.ndtr(x - y) / (2.0 + w0))


def data(N=13, M=23, seed=3):
    rng = np.random.default_rng(seed)
    Z = rng.uniform(-1.0, 2.0, (N, 2))
    W = np.column_stack([rng.uniform(0.5, 1.5, M), rng.uniform(-1.0, 1.0, M)])
    return Z, W


def test_values_and_integrals_equal_the_numpy_formula():
    m, g = model()
    Z, W = data()
    gv = GridValues(g, [m.x, m.y], m.w)
    ref = reference(Z[:, 0], Z[:, 1], W, 1.7)
    np.testing.assert_allclose(gv.values(Z, W), ref, rtol=1e-13, atol=1e-14)
    q = np.linspace(0.5, 1.5, len(Z))
    # chunks of 7 over 23 samples: two full chunks and a short one
    np.testing.assert_allclose(gv.integrals(Z, W, q, chunk=7), q @ ref, rtol=1e-13)
    assert np.array_equal(gv.integrals(Z, W, q, chunk=7), gv.integrals(Z, W, q, chunk=23))
    # the columns of Z follow the order of z
    swapped = GridValues(g, [m.y, m.x], m.w)
    np.testing.assert_array_equal(swapped.values(Z[:, ::-1], W), gv.values(Z, W))


def test_threads_give_the_same_values_to_the_bit_and_parameters_are_read_at_each_call():
    m, g = model()
    Z, W = data(N=41, M=17)
    gv = GridValues(g, [m.x, m.y], m.w)
    assert np.array_equal(gv.values(Z, W, threads=1), gv.values(Z, W, threads=2))
    before = gv.values(Z, W)
    m.p.value = 2.5
    np.testing.assert_allclose(gv.values(Z, W), reference(Z[:, 0], Z[:, 1], W, 2.5), rtol=1e-13, atol=1e-14)
    assert not np.array_equal(before, gv.values(Z, W))


def test_bad_leaves_and_shapes_are_errors_naming_the_fix():
    m, g = model()
    m.th = im.Var(start=0.1)
    m.other = im.InfiniteVar(m.t)
    with pytest.raises(ModelError, match="not one of z"):
        GridValues(g + m.other, [m.x, m.y], m.w)
    with pytest.raises(ModelError, match="neither one of z"):
        GridValues(g * m.th, [m.x, m.y], m.w)
    with pytest.raises(ModelError, match="neither one of z"):
        GridValues(g * m.t, [m.x, m.y], m.w)
    m.v = im.RandomParameter(im.Uniform(0.0, 1.0))
    with pytest.raises(ModelError, match="another random parameter"):
        GridValues(g + m.v, [m.x, m.y], m.w)
    gv = GridValues(g, [m.x, m.y], m.w)
    Z, W = data()
    with pytest.raises(ModelError, match="one column per variable"):
        gv.values(Z[:, :1], W)
    with pytest.raises(ModelError, match="weights"):
        gv.integrals(Z, W, np.ones(len(Z) + 1))
    with pytest.raises(ModelError, match="chunk"):
        gv.integrals(Z, W, np.ones(len(Z)), chunk=0)
    with pytest.raises(ModelError, match="threads"):
        gv.values(Z, W, threads=0)
