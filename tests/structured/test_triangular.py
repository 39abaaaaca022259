"""Every sample's dc/dy solved at once (infmcm.structured.triangular) against dense solves."""

import numpy as np
import pytest

import infmcm as im
from infmcm.structured.triangular import SampleLU, SingularBlock, TriangularSolver, block_solver, triangular_blocks


def _lower_pattern(rng, sizes):
    """A block lower triangular pattern with dense diagonal blocks of ``sizes`` and a few
    entries below them, shuffled by a row and a column permutation: (rows, cols, n,
    the permutations)."""
    n = sum(sizes)
    ends = np.cumsum(sizes)
    starts = ends - np.array(sizes)
    entries = set()
    for a, z in zip(starts, ends):
        entries |= {(i, j) for i in range(a, z) for j in range(a, z)}
        if a:
            for i in range(a, z):
                entries |= {(i, int(j)) for j in rng.choice(a, size=min(2, a), replace=False)}
    rows, cols = np.array(sorted(entries)).T
    pr, pc = rng.permutation(n), rng.permutation(n)
    return pr[rows], pc[cols], n


def test_block_order_recovers_the_triangular_blocks():
    rng = np.random.default_rng(1)
    rows, cols, n = _lower_pattern(rng, [3, 1, 4, 2, 3])
    blocks = triangular_blocks(rows, cols, n)
    assert sorted(len(v) for v, _ in blocks) == [1, 2, 3, 3, 4]
    seen = set()
    for vs, cs in blocks:  # each block's rows use only its own and earlier variables
        used = {int(c) for r, c in zip(rows, cols) if r in set(cs.tolist())}
        assert used <= seen | set(vs.tolist())
        seen |= set(vs.tolist())
    # a structurally singular pattern (an empty row) has no order
    assert triangular_blocks(np.array([0, 0]), np.array([0, 1]), 2) is None


def _ordered(rng, sizes, S):
    """The pattern in its block order (as SampleBlocks keeps it), with random values for
    S samples whose diagonal blocks are well conditioned."""
    rows, cols, n = _lower_pattern(rng, sizes)
    blocks = triangular_blocks(rows, cols, n)
    vperm = np.concatenate([v for v, _ in blocks])
    rperm = np.concatenate([c for _, c in blocks])
    vpos, rpos = np.empty(n, int), np.empty(n, int)
    vpos[vperm], rpos[rperm] = np.arange(n), np.arange(n)
    r, c = rpos[rows], vpos[cols]
    ends = np.cumsum([len(v) for v, _ in blocks])
    ranges = list(zip([0, *ends[:-1].tolist()], ends.tolist()))
    data = rng.standard_normal((S, len(r)))
    data[:, r == c] += 6.0 * np.sign(data[:, r == c])
    return r, c, n, ranges, data


def _dense(r, c, n, d):
    B = np.zeros((n, n))
    B[r, c] = d
    return B


@pytest.mark.parametrize("merge", [1, 4, 16])
def test_triangular_solves_match_dense_solves(merge):
    rng = np.random.default_rng(2)
    S = 5
    r, c, n, ranges, data = _ordered(rng, [2, 3, 1, 4, 2, 3, 1], S)
    solver = TriangularSolver(ranges, r, c, n, merge=merge)
    solver.factorise(data)
    R = rng.standard_normal((S, n, 3))
    X, XT = solver.solve(R), solver.solve(R, trans=True)
    x1 = solver.solve(R[:, :, 0])
    for k in range(S):
        B = _dense(r, c, n, data[k])
        assert np.allclose(X[k], np.linalg.solve(B, R[k]), atol=1e-10)
        assert np.allclose(XT[k], np.linalg.solve(B.T, R[k]), atol=1e-10)
        assert np.allclose(x1[k], np.linalg.solve(B, R[k, :, 0]), atol=1e-10)
    lu = SampleLU(r, c, n)
    lu.factorise(data)
    assert np.allclose(lu.solve(R), X, atol=1e-10) and np.allclose(lu.solve(R, trans=True), XT, atol=1e-10)


def test_leading_columns_and_overwrite():
    """A right-hand side whose column j is zero before some step: the solve with ``lead``
    computes only the leading columns of each step and gives the full solve's result,
    also in the right-hand side's own memory."""
    rng = np.random.default_rng(3)
    S = 4
    r, c, n, ranges, data = _ordered(rng, [2, 2, 3, 2, 2], S)
    solver = TriangularSolver(ranges, r, c, n, merge=1)
    solver.factorise(data)
    R = rng.standard_normal((S, n, 4))
    starts = [a for a, _ in ranges]
    R[:, :starts[2], 2:] = 0.0          # columns 2, 3 start at the third block
    R[:, :starts[4], 3] = 0.0           # column 3 at the fifth
    first = solver.first_step(R)
    assert first.tolist() == [0, 0, 2, 4]
    lead = np.searchsorted(first, np.arange(solver.n_steps), side="right")
    want = solver.solve(R)
    got = solver.solve(R, lead=lead)
    assert np.allclose(got, want, atol=1e-12)
    R2 = R.copy()
    got2 = solver.solve(R2, lead=lead, overwrite=True)
    assert got2 is R2 and np.allclose(got2, want, atol=1e-12)


def test_a_singular_sample_is_named():
    rng = np.random.default_rng(4)
    r, c, n, ranges, data = _ordered(rng, [2, 3, 2], 3)
    a, z = ranges[1]
    inside = (r >= a) & (r < z) & (c >= a) & (c < z)
    data[1, inside] = 0.0               # sample 1's second block is zero
    solver = TriangularSolver(ranges, r, c, n, merge=1)
    with pytest.raises(SingularBlock, match="sample 1"):
        solver.factorise(data)


def test_a_large_block_takes_one_lu_per_sample():
    rng = np.random.default_rng(5)
    r, c, n, ranges, data = _ordered(rng, [70, 3], 2)
    assert isinstance(block_solver(ranges, r, c, n), SampleLU)
    assert isinstance(block_solver(ranges, r, c, n, largest=80), TriangularSolver)
    assert block_solver(None, r, c, n) is None


def test_periodic_samples_solve_by_sample_lu(drag_transfer):
    """A periodic condition per sample (v(1) = v(0) instead of v(0) = 0) makes each
    sample's equations one large block: solved by one sparse LU per sample, the same
    optimum as IPOPT's path. Its line search finds no acceptable step on the way (at
    iteration 13), and the soft restoration goes on from there."""
    from infmcm.structured.driver import prepare
    from infmcm.structured.kkt import SchurKKT

    kw = dict(time=im.Collocation(nfe=30, ncp=3), samples=im.MonteCarlo(3, seed=3))
    b = prepare(drag_transfer(periodic=True), kw["time"], kw["samples"], "auto", {})[3]
    assert max(z - a for a, z in b.diagonal_blocks) > 64
    assert isinstance(SchurKKT(b).blocks, SampleLU)
    s = drag_transfer(periodic=True).solve(progress=False, linear_solver="structured", **kw)
    d = drag_transfer(periodic=True).solve(progress=False, linear_solver="default", **kw)
    assert s.ipopt_status == "structured: optimal"
    assert s.seconds["structured.soft_restoration_steps"] > 0
    assert s.objective == pytest.approx(d.objective, rel=1e-7)
