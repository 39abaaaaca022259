"""Sample rules: reproducible by seed, inside the support, weights summing to 1,
independent replicates, validated fixed samples."""

import warnings

import numpy as np
import pytest

import infmcm as im
from infmcm.errors import ModelError
from infmcm.sampling import FixedSamples, Halton, MonteCarlo, SampleRule, Samples, Sobol

BOX = im.Uniform([5.0, -2.0, 0.0], [25.0, 2.0, 1e-3])
RULES = [MonteCarlo, Sobol, Halton]


@pytest.fixture(autouse=True)
def _quiet_sobol_balance_warning():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*balance properties of Sobol.*")
        yield


@pytest.mark.parametrize("rule", RULES, ids=lambda r: r.__name__)
def test_reproducible_by_seed(rule):
    a = rule(64, seed=3).samples(BOX)
    b = rule(64, seed=3).samples(BOX)
    c = rule(64, seed=4).samples(BOX)
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.allclose(a.points, c.points)


@pytest.mark.parametrize("rule", RULES, ids=lambda r: r.__name__)
def test_points_in_the_box_and_weights(rule):
    s = rule(100, seed=1).samples(BOX)
    assert s.points.shape == (100, 3) and s.n == 100 and s.dim == 3
    assert np.all(BOX.contains(s.points))
    lo, hi = BOX.bounding_box()
    # the points spread over the box, not a corner of it
    assert np.all(s.points.min(axis=0) < lo + 0.1 * (hi - lo))
    assert np.all(s.points.max(axis=0) > hi - 0.1 * (hi - lo))
    np.testing.assert_allclose(s.weights, 0.01)
    assert s.weights.sum() == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("rule", RULES, ids=lambda r: r.__name__)
def test_replicates_are_distinct_and_reproducible(rule):
    reps = rule(32, seed=7).replicate(4)
    assert len(reps) == 4 and all(type(r) is rule and r.n == 32 for r in reps)
    assert len({r.seed for r in reps}) == 4
    pts = [r.samples(BOX).points for r in reps]
    for i in range(4):
        for j in range(i):
            assert not np.allclose(pts[i], pts[j])
    again = rule(32, seed=7).replicate(4)
    assert [r.seed for r in again] == [r.seed for r in reps]
    assert rule(32, seed=8).replicate(1)[0].seed != reps[0].seed


def test_low_discrepancy_rules_beat_monte_carlo_on_a_smooth_mean():
    """Mean of w over U(5, 25): QMC error ~ 1/n against MC's ~ 1/sqrt(n), averaged over
    replicates so that one lucky draw does not decide."""
    dist = im.Uniform(5.0, 25.0)

    def rms(rule):
        errs = [r.samples(dist).points[:, 0].mean() - 15.0 for r in rule.replicate(8)]
        return float(np.sqrt(np.mean(np.square(errs))))

    mc, sob, hal = rms(MonteCarlo(256, seed=1)), rms(Sobol(256, seed=1)), rms(Halton(256, seed=1))
    sigma = 20 / np.sqrt(12)
    assert mc < 3 * sigma / 16  # sigma / sqrt(256) = sigma/16 in expectation
    assert sob < mc / 10 and hal < mc / 10


def test_sobol_first_points_are_balanced():
    """2^m scrambled Sobol' points put exactly one point in each of the 2^m cells."""
    u = Sobol(16, seed=0).unit_points(1)[:, 0]
    assert sorted(np.floor(u * 16).astype(int)) == list(range(16))


def test_rule_arguments():
    for bad in (0, -3, 2.5, True, "8"):
        with pytest.raises(ModelError, match="MonteCarlo: the number of samples must be a positive integer"):
            MonteCarlo(bad)
    for bad in (-1, 1.5, False):
        with pytest.raises(ModelError, match="Sobol: the seed must be a non-negative integer"):
            Sobol(8, seed=bad)
    with pytest.raises(ModelError, match="replicate: the number of samples must be a positive integer"):
        MonteCarlo(8).replicate(0)
    with pytest.raises(ModelError, match="needs a Distribution"):
        MonteCarlo(8).samples((0, 1))
    with pytest.raises(NotImplementedError):
        SampleRule(4).samples(BOX)
    assert MonteCarlo(8, seed=2).with_n(16) == MonteCarlo(16, seed=2)
    assert MonteCarlo(8, seed=2).describe() == "MonteCarlo(n=8, seed=2)"


def test_zero_samples_in_a_solve():
    m = im.InfiniteModel("zero")
    m.w = im.RandomParameter(im.Uniform(0, 1))
    m.x = im.Var()
    m.obj = im.Objective(im.expect((m.x - m.w) ** 2, m.w))
    with pytest.raises(ModelError, match="positive integer, got 0"):
        m.solve(samples=MonteCarlo(0), progress=False)


# ---------------------------------------------------------------------- fixed samples
def test_fixed_samples():
    fs = FixedSamples(points=[0.1, 0.5, 0.9])
    assert fs.n == 3 and fs.points.shape == (3, 1)
    np.testing.assert_allclose(fs.weights, 1 / 3)
    s = fs.samples(im.Uniform(0, 1))
    np.testing.assert_array_equal(s.points[:, 0], [0.1, 0.5, 0.9])
    fw = FixedSamples(points=[[0, 0], [1, 1]], weights=[0.25, 0.75])
    np.testing.assert_array_equal(fw.samples(im.Uniform([0, 0], [1, 1])).weights, [0.25, 0.75])
    assert fw.describe() == "FixedSamples(n=2)"


@pytest.mark.parametrize(
    "points, weights, pattern",
    [
        (np.zeros((3, 2)), [0.5, 0.5], "points of shape \\(M, d\\) and weights of shape \\(M,\\), got \\(3, 2\\) and \\(2,\\)"),
        (np.zeros((2, 2, 2)), None, "got \\(2, 2, 2\\)"),
        (np.zeros((0, 1)), None, "zero samples"),
        ([0.1, 0.2], [0.5, 0.6], "sum to 1"),
        ([0.1, 0.2], [1.5, -0.5], "non-negative"),
        ([0.1, np.nan], None, "finite"),
        ([0.1, 0.2], [np.inf, 0.0], "finite"),
    ],
)
def test_fixed_samples_validation(points, weights, pattern):
    with pytest.raises(ModelError, match=pattern):
        FixedSamples(points=points, weights=weights)


def test_fixed_samples_dimension_and_replicates():
    with pytest.raises(ModelError, match="FixedSamples has points of dimension 1, the random parameter has dimension 3"):
        FixedSamples(points=[0.1, 0.2]).samples(BOX)
    with pytest.raises(ModelError, match="not randomised"):
        FixedSamples(points=[0.1]).replicate(2)


def test_samples_container():
    s = Samples(np.array([1.0, 2.0]), np.array([0.5, 0.5]))
    assert s.points.shape == (2, 1)
    with pytest.raises(ModelError, match="sum to 1"):
        Samples(np.array([[1.0]]), np.array([0.9]))
