"""The models the structured-path tests share."""

import pytest

import infmcm as im


def drag_transfer_model(objective="tf", periodic=False):
    """Reach x >= 2 with |v| <= 0.3 at the end, one control u(tau) and one final time tf
    for every sample of an uncertain drag w: x' = tf v, v' = tf (u - w v). ``objective``:
    'tf', 'tf2' (tf squared) or 'samples' (tf + E[x(1)]: an objective that reads the
    samples, which the structured path does not take). ``periodic``: v(1) = v(0) in place
    of v(0) = 0 (each sample's equations then one large block, not one per element)."""
    m = im.InfiniteModel("drag-transfer")
    m.tau = im.InfiniteParameter(im.Interval(0, 1))
    m.w = im.RandomParameter(im.Uniform(0.1, 0.3))
    m.tf = im.Var(bounds=(0.5, 50), start=5.0)
    m.u = im.InfiniteVar(m.tau, bounds=(-1, 1), start=0.0, piecewise="constant")
    m.x = im.InfiniteVar(m.tau, m.w, start=0.0)
    m.v = im.InfiniteVar(m.tau, m.w, start=0.0)
    m.dx = im.Constraint(im.deriv(m.x, m.tau) == m.tf * m.v)
    m.dv = im.Constraint(im.deriv(m.v, m.tau) == m.tf * (m.u - m.w * m.v))
    m.x0 = im.Constraint(m.x(0, m.w) == 0)
    m.v0 = im.Constraint(m.v(1, m.w) == m.v(0, m.w) if periodic else m.v(0, m.w) == 0)
    m.reach = im.Constraint(m.x(1, m.w) >= 2.0)
    m.slow = im.Constraint((-0.3, m.v(1, m.w), 0.3))
    obj = {"tf": m.tf, "tf2": m.tf * m.tf, "samples": None}[objective]
    m.obj = im.Objective(m.tf + im.expect(m.x(1, m.w), m.w) if obj is None else obj, sense="min")
    return m


@pytest.fixture
def drag_transfer():
    """drag_transfer_model, for a test to call with its objective."""
    return drag_transfer_model
