"""The structured solve path (samples coupled only through shared variables) against the
default one (IPOPT on the whole transcription): same optimum on the pandemic example and
on a free-final-time model, its automatic choice, and its errors."""

import importlib.util
import os

import numpy as np
import pytest

import infmcm as im
from infmcm.errors import ModelError

_EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "pandemic.py")


def _pandemic():
    spec = importlib.util.spec_from_file_location("pandemic_example", _EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.pandemic_model()


def _both(make, **kw):
    out = {}
    for ls in ("structured", "default"):
        out[ls] = make().solve(progress=False, linear_solver=ls, **kw)
    return out["structured"], out["default"]


def test_pandemic_same_optimum():
    kw = dict(time=im.Collocation(nfe=25, ncp=3), samples=im.MonteCarlo(4, seed=42))
    s, d = _both(_pandemic, **kw)
    ms, md = s.model, d.model
    assert s.ipopt_status == "structured: optimal" and d.ipopt_status == "Solve_Succeeded"
    assert s.objective == pytest.approx(d.objective, rel=1e-7)
    us, ud = s.table(ms.t)["u"].to_numpy(), d.table(md.t)["u"].to_numpy()
    assert np.abs(us - ud).max() < 1e-4
    i_s = s.table(ms.t, ms.xi)["i"].to_numpy()
    i_d = d.table(md.t, md.xi)["i"].to_numpy()
    assert i_s.max() <= 0.02 + 1e-6
    assert np.abs(i_s - i_d).max() < 1e-6
    for key in ("structured.factorise", "structured.backsolve", "structured.evaluate"):
        assert 0 < s.seconds[key] <= s.seconds["solve"]


def test_free_final_time_same_optimum(drag_transfer):
    s, d = _both(drag_transfer, time=im.Collocation(nfe=20, ncp=3), samples=im.MonteCarlo(5, seed=3))
    m = s.model
    assert s.objective == pytest.approx(d.objective, rel=1e-7)
    assert s.rules == d.rules and s.scheme == d.scheme
    assert s.value(m.tf) == pytest.approx(d.value(d.model.tf), rel=1e-7)
    x_end = s.table(m.tau, m.w).query("tau == 1.0")["x"].to_numpy()
    assert len(x_end) == 5 and x_end.min() >= 2.0 - 1e-6


def test_auto_takes_the_structured_path_where_the_structure_is(drag_transfer):
    kw = dict(time=im.Collocation(nfe=20, ncp=3), samples=im.MonteCarlo(3, seed=3), progress=False)
    assert drag_transfer().solve(**kw).ipopt_status.startswith("structured")
    # an expectation couples the samples through a sum: IPOPT's path
    dose = _dose()
    res = dose.solve(time=im.Collocation(nfe=5, ncp=3), samples=im.Sobol(8, seed=1), progress=False)
    assert res.ipopt_status == "Solve_Succeeded"
    # options only IPOPT takes send "auto" to IPOPT's path
    res = drag_transfer().solve(options={"mu_strategy": "adaptive"}, **kw)
    assert res.ipopt_status == "Solve_Succeeded"


def _dose():
    m = im.InfiniteModel("stochastic-dose")
    m.t = im.InfiniteParameter(im.Interval(0, 1))
    m.k = im.RandomParameter(im.Uniform(0.5, 1.5))
    m.x0 = im.Var(bounds=(0, 10), start=1.0)
    m.x = im.InfiniteVar(m.t, m.k, start=1.0)
    m.ode = im.Constraint(im.deriv(m.x, m.t) == -m.k * m.x)
    m.init = im.Constraint(m.x(0, m.k) == m.x0)
    m.cover = im.Constraint(im.expect(im.integral(m.x, m.t), m.k) >= 1)
    m.obj = im.Objective(m.x0, sense="min")
    return m


def test_forced_on_a_model_without_the_structure_says_why(drag_transfer):
    with pytest.raises(ModelError, match="expectation over 'k'"):
        _dose().solve(time=im.Collocation(nfe=5, ncp=3), samples=im.Sobol(8, seed=1),
                      linear_solver="structured", progress=False)
    m = drag_transfer("samples")
    with pytest.raises(ModelError, match="expectation over 'w'"):
        m.solve(time=im.Collocation(nfe=5, ncp=3), samples=im.MonteCarlo(3, seed=1),
                linear_solver="structured", progress=False)
    with pytest.raises(ModelError, match="option 'mu_strategy'"):
        drag_transfer().solve(time=im.Collocation(nfe=5, ncp=3), samples=im.MonteCarlo(3, seed=1),
                               linear_solver="structured", options={"mu_strategy": "adaptive"},
                               progress=False)


def test_unknown_linear_solver(drag_transfer):
    with pytest.raises(ModelError, match="linear_solver = 'ma57'"):
        drag_transfer().solve(time=im.Collocation(nfe=5, ncp=3), samples=im.MonteCarlo(3, seed=1),
                               linear_solver="ma57", progress=False)


def test_auto_solves_on_ipopts_path_where_the_structured_path_fails(drag_transfer, monkeypatch, capsys):
    """A structured solve that ends in a failed line search: "auto" solves the model again
    with IPOPT and says so; "structured" raises with the structured path's status."""
    import infmcm.structured.driver as driver
    from infmcm.errors import SolveError

    real = driver.solve_ipm

    def failing(b, opts, callback=None):
        r = real(b, dict(opts, max_iter=2), callback)
        r.status, r.message = "restoration needed", "the line search found no acceptable step (test)"
        return r

    monkeypatch.setattr(driver, "solve_ipm", failing)
    kw = dict(time=im.Collocation(nfe=10, ncp=3), samples=im.MonteCarlo(3, seed=3))
    res = drag_transfer().solve(progress=True, options={"simulate_start": "yes"}, **kw)
    assert res.ipopt_status == "Solve_Succeeded"
    assert res.extra["structured_attempt"].startswith("structured: restoration needed after 2 iterations")
    assert "solving on IPOPT's path instead" in capsys.readouterr().out
    with pytest.raises(SolveError, match="restoration needed"):
        drag_transfer().solve(progress=False, linear_solver="structured", **kw)


def test_sample_threads_give_the_same_solve(drag_transfer):
    """Two and three groups of samples, each on a thread with its own AMPL interface:
    the same iterations and optimum as one group (the groups' sums add in another
    order, so the last digits may differ)."""
    kw = dict(time=im.Collocation(nfe=20, ncp=3), samples=im.MonteCarlo(7, seed=3), progress=False,
              linear_solver="structured")
    one = drag_transfer().solve(**kw)
    for n in (2, 3):
        res = drag_transfer().solve(options={"sample_threads": n}, **kw)
        assert res.iterations == one.iterations
        assert res.objective == pytest.approx(one.objective, rel=1e-10)
        m = res.model
        x = res.table(m.tau, m.w)["x"].to_numpy()
        assert np.abs(x - one.table(one.model.tau, one.model.w)["x"].to_numpy()).max() < 1e-8


def test_structured_options_are_checked(drag_transfer):
    kw = dict(time=im.Collocation(nfe=5, ncp=3), samples=im.MonteCarlo(3, seed=1), progress=False)
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(ModelError, match="sample_threads"):
            drag_transfer().solve(options={"sample_threads": bad}, **kw)
    with pytest.raises(ModelError, match="simulate_start = 'maybe'"):
        drag_transfer().solve(options={"simulate_start": "maybe"}, **kw)
    # IPOPT's path does not take them: an error, not an option dropped in silence
    with pytest.raises(ModelError, match="does not take the structured path's option"):
        drag_transfer().solve(options={"sample_threads": 2}, linear_solver="default", **kw)
    with pytest.raises(ModelError, match="not coupled only through shared variables"):
        _dose().solve(time=im.Collocation(nfe=5, ncp=3), samples=im.Sobol(8, seed=1), progress=False,
                      options={"sample_threads": 2})
