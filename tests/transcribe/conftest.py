"""Shared checks of the transcription tests."""

import numpy as np
import pytest


def _check_derivatives(kern, u, d, h, hess_atol=1e-8, sym_atol=1e-13, value=None):
    """The kernel's gradient and Hessian at ``u`` along ``d`` against central finite
    differences of its value (``value``, default ``kern.value``) and of its gradient:
    the gradient to 1e-8 relative, the Hessian-vector product to 1e-6 relative with
    ``hess_atol`` x its largest entry absolute; the Hessian symmetric to ``sym_atol``."""
    value = kern.value if value is None else value
    R, g, H = kern.evaluate(u)
    fd_g = (value(u + h * d) - value(u - h * d)) / (2 * h)
    assert fd_g == pytest.approx(g @ d, rel=1e-8)
    fd_h = (kern.evaluate(u + h * d)[1] - kern.evaluate(u - h * d)[1]) / (2 * h)
    np.testing.assert_allclose(fd_h, H @ d, rtol=1e-6, atol=hess_atol * np.abs(H @ d).max())
    np.testing.assert_allclose(H, H.T, atol=sym_atol)
    return R, g, H


@pytest.fixture
def check_derivatives():
    """:func:`_check_derivatives`."""
    return _check_derivatives
