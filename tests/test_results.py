"""Results: values over supports, expressions evaluated on the solution, long-form tables,
and files that read back to the same numbers."""

import json
import os

import numpy as np
import pandas as pd
import pytest

import infmcm as im
from infmcm.errors import ModelError

N_T = 4 * 2 + 1  # Collocation(4, 2): 4 elements x 2 points + the start
N_W = 5


def _model():
    m = im.InfiniteModel("res")
    m.tau = im.InfiniteParameter(im.Interval(0, 2))
    m.w = im.RandomParameter(im.Uniform([0, -1], [1, 1]))
    m.x = im.InfiniteVar(m.tau, start=0.0)
    m.u = im.InfiniteVar(m.tau, bounds=(-1, 1), start=0.0)
    m.y = im.InfiniteVar(m.tau, m.w, start=0.0)
    m.z = im.InfiniteVar(m.w, start=0.0)
    m.k = im.Parameter(0.5)
    m.c = im.Var(start=1.0)
    m.dx = im.Constraint(im.deriv(m.x, m.tau) == m.u)
    m.x0 = im.Constraint(m.x(0) == 0)
    m.dy = im.Constraint(im.deriv(m.y, m.tau) == m.x - m.w[0] * m.y)
    m.y0 = im.Constraint(m.y(0, m.w) == m.w[1])
    m.zc = im.Constraint(m.z >= m.w[0] + m.c)
    m.obj = im.Objective(
        im.integral((m.x - 1) ** 2 + m.k * m.u**2, m.tau)
        + im.expect(im.integral(m.y**2, m.tau, name="energy") + m.z, m.w)
        + m.c**2
    )
    return m


@pytest.fixture(scope="module")
def solved():
    m = _model()
    res = m.solve(time=im.Collocation(4, 2), samples=im.MonteCarlo(N_W, seed=1), progress=False)
    assert res.success
    return m, res


# ---------------------------------------------------------------------- values
def test_values_over_supports(solved):
    m, res = solved
    tau, w = res.supports(m.tau), res.supports(m.w)
    assert tau.shape == (N_T,) and tau[0] == 0.0 and tau[-1] == 2.0 and np.all(np.diff(tau) > 0)
    assert w.shape == (N_W, 2)
    assert res.value(m.x).shape == (N_T,) and res.value(m.u).shape == (N_T,)
    assert res.value(m.y).shape == (N_T, N_W) and res.value(m.z).shape == (N_W,)
    assert isinstance(res.value(m.c), float)
    # min E[z] + c^2 with z >= w0 + c: c = -1/2 and z_j = w0_j + c
    assert res.value(m.c) == pytest.approx(-0.5, abs=1e-7)
    np.testing.assert_allclose(res.value(m.z), w[:, 0] - 0.5, atol=1e-7)
    np.testing.assert_allclose(res.value(m.y)[0], w[:, 1], atol=1e-10)  # y(0, w) = w[1]
    assert res.value(m.k) == 0.5
    # arrays are copies
    res.value(m.x)[:] = 99
    assert not np.any(res.value(m.x) == 99)


def test_weights(solved):
    m, res = solved
    assert res.weights(m.tau).sum() == pytest.approx(2.0, rel=1e-14)
    assert res.weights(m.w).sum() == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(res.weights(m.w), 1 / N_W)


def test_value_of_expressions(solved):
    m, res = solved
    tau, w = res.supports(m.tau), res.supports(m.w)
    x, y, z, q = res.value(m.x), res.value(m.y), res.value(m.z), res.weights(m.tau)
    np.testing.assert_allclose(res.value(m.x**2 + m.tau), x**2 + tau, rtol=1e-15)
    np.testing.assert_allclose(res.value(m.y * m.w[0]), y * w[None, :, 0], rtol=1e-15)
    np.testing.assert_allclose(res.value(m.x + m.w[1]), x[:, None] + w[None, :, 1], rtol=1e-15)
    np.testing.assert_allclose(res.value(im.integral(m.y**2, m.tau)), q @ y**2, rtol=1e-14)
    assert res.value(im.expect(m.z, m.w)) == pytest.approx(z.mean(), rel=1e-14)
    assert res.value(m.x(2)) == x[-1]
    np.testing.assert_allclose(res.value(m.y(2, m.w)), y[-1])
    np.testing.assert_allclose(res.value(im.deriv(m.x, m.tau)), res.trajectories()["dx/dtau"])
    assert isinstance(res.value(m.k * m.c), float) and res.value(m.k * m.c) == pytest.approx(-0.25, abs=1e-7)
    # the numpy evaluation of the objective reproduces the Pyomo model's value (which
    # reads the lifted 'energy' auxiliaries: equal to their definition to IPOPT's tolerance)
    assert res.value(m.obj.expr) == pytest.approx(res.objective, rel=1e-9)
    with pytest.raises(ModelError, match="Results.value takes a variable or an expression"):
        res.value("x")


def test_measure_forms_keep_every_measure(solved):
    _, res = solved
    forms = res.measure_forms()
    assert forms == {
        "integral[tau]((x(tau) - 1)^2 + k*u(tau)^2)": "expand",
        "expect[w](integral[tau in [0, 2]](y(tau, w)^2) + z(w))": "expand",
        "energy": "lift",
    }


# ---------------------------------------------------------------------- tables
def test_trajectories(solved):
    m, res = solved
    df = res.trajectories()
    assert list(df.columns) == ["tau", "x", "u", "dx/dtau"] and len(df) == N_T
    np.testing.assert_array_equal(df["tau"], res.supports(m.tau))
    np.testing.assert_array_equal(df["x"], res.value(m.x))
    np.testing.assert_allclose(df["dx/dtau"][1:], df["u"][1:], atol=1e-9)  # dx/dtau = u


def test_per_sample(solved):
    m, res = solved
    df = res.per_sample()
    assert list(df.columns) == ["w_sample", "w_weight", "w[0]", "w[1]", "z", "energy"] and len(df) == N_W
    np.testing.assert_array_equal(df["w_sample"], np.arange(N_W))
    assert df["w_weight"].sum() == pytest.approx(1.0)
    np.testing.assert_array_equal(df[["w[0]", "w[1]"]].to_numpy(), res.supports(m.w))
    np.testing.assert_allclose(df["energy"], res.value(im.integral(m.y**2, m.tau)), rtol=1e-14)


def test_table_over_time_and_samples(solved):
    m, res = solved
    df = res.table(m.tau, m.w)
    assert list(df.columns) == ["tau", "w_sample", "w_weight", "w[0]", "w[1]", "y", "dy/dtau"]
    assert len(df) == N_T * N_W
    y = res.value(m.y)
    tau = res.supports(m.tau)
    for row in df.sample(7, random_state=0).itertuples():
        i = int(np.argmin(np.abs(tau - row.tau)))
        assert row.y == y[i, row.w_sample]
    with pytest.raises(ModelError, match="at least one parameter"):
        res.table()


def test_summary(solved):
    m, res = solved
    df = res.summary()
    assert len(df) == 1
    assert list(df.columns) == [
        "model", "status", "ipopt_status", "objective", "iterations", "transcribe_s", "ipopt_setup_s",
        "ipopt_iterations_s", "solve_s", "n_tau", "n_w", "c",
    ]
    row = df.iloc[0]
    assert row["model"] == "res" and row["status"] == "optimal" and row["ipopt_status"] == "Solve_Succeeded"
    assert row["objective"] == res.objective and row["iterations"] == res.iterations > 0
    assert row["n_tau"] == N_T and row["n_w"] == N_W and row["c"] == res.value(m.c)
    assert all(row[k] >= 0 for k in ("transcribe_s", "ipopt_setup_s", "ipopt_iterations_s", "solve_s"))
    assert row["solve_s"] >= row["ipopt_iterations_s"]


def test_iteration_log(solved):
    _, res = solved
    log = res.log
    assert log.iteration == list(range(res.iterations + 1))
    assert len(log.objective) == len(log.inf_pr) == len(log.mu) == res.iterations + 1
    assert log.objective[-1] == pytest.approx(res.objective, rel=1e-6)
    assert all(b >= a for a, b in zip(log.seconds, log.seconds[1:]))


# ---------------------------------------------------------------------- files
def test_csv_round_trip(solved, tmp_path):
    _, res = solved
    paths = res.to_csv(str(tmp_path / "out"))
    assert set(paths) == {"trajectories", "samples", "summary"}
    for name, frame in (("trajectories", res.trajectories()), ("samples", res.per_sample()),
                        ("summary", res.summary())):
        assert os.path.isfile(paths[name])
        back = pd.read_csv(paths[name])
        assert list(back.columns) == list(frame.columns) and len(back) == len(frame)
        for col in frame.columns:
            if pd.api.types.is_numeric_dtype(frame[col]):
                np.testing.assert_allclose(back[col].to_numpy(float), frame[col].to_numpy(float), rtol=1e-15)
            else:
                assert list(back[col].astype(str)) == list(frame[col].astype(str))


def test_csv_without_random_parameters_has_no_samples_file(tmp_path):
    m = im.InfiniteModel("det")
    m.tau = im.InfiniteParameter(im.Interval(0, 1))
    m.x = im.InfiniteVar(m.tau)
    m.c = im.Constraint(m.x >= m.tau)
    m.obj = im.Objective(im.integral(m.x, m.tau))
    res = m.solve(time=im.FiniteDifference(3), progress=False)
    assert res.per_sample().empty
    assert set(res.to_csv(str(tmp_path))) == {"trajectories", "summary"}
    assert not (tmp_path / "samples.csv").exists()


def test_json_round_trip(solved, tmp_path):
    m, res = solved
    path = tmp_path / "res.json"
    res.to_json(str(path))
    data = json.loads(path.read_text())
    assert set(data) == {"summary", "seconds", "message", "schemes", "sample_rules", "measure_forms",
                         "kernels", "trajectories", "samples"}
    assert data["kernels"] == res.kernels
    assert data["summary"]["objective"] == res.objective and data["summary"]["status"] == "optimal"
    assert data["summary"]["n_tau"] == N_T
    assert data["schemes"] == {"tau": "radau collocation, 4 elements x 2 points"}
    assert data["sample_rules"] == {"w": "MonteCarlo(n=5, seed=1)"}
    assert data["measure_forms"] == res.measure_forms()
    assert data["trajectories"]["tau"] == res.supports(m.tau).tolist()
    assert data["trajectories"]["x"] == res.value(m.x).tolist()
    assert data["samples"]["energy"] == pytest.approx(res.per_sample()["energy"].tolist(), rel=1e-15)
    assert data["seconds"]["solve"] == res.seconds["solve"]


def test_json_of_a_failed_solve_has_no_nan(tmp_path):
    m = im.InfiniteModel("bad")
    m.x = im.Var(start=0.0)
    m.c = im.Constraint(m.x**2 <= -1)
    m.obj = im.Objective(m.x)
    res = m.solve(progress=False, check=False)
    assert not res.success
    res.to_json(str(tmp_path / "bad.json"))
    text = (tmp_path / "bad.json").read_text()
    assert "NaN" not in text and json.loads(text)["summary"]["status"] == res.status.value
