"""The structured path's solves with every sample's dc/dy: batched block-triangular against SuperLU.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/block_solves.py [--samples 192] [--nfe 50]
        [--merge 1,9,12,16,24,32] [--repeat 5]

On the pandemic example (examples/pandemic.py) at its simulated start, for S samples:
the seconds of one factorisation of every sample's dc_k/dy_k and of one solve with 51
right-hand sides a sample (the reduced Hessian's B^-1 A Z) and with one, by

- ``SampleLU``: a SuperLU factorisation of each sample in turn (scipy's splu);
- ``SampleLU, 2 threads``: the same, the samples split over two threads;
- ``one SuperLU``: one SuperLU factorisation of the block-diagonal matrix of all samples;
- ``TriangularSolver`` (merge M): the batched forward substitution the path uses, its
  blocks merged up to M variables.

Then TriangularSolver's factorisation and solve with 51 right-hand sides on one thread,
and on two threads, each with half of the samples; and the evaluations an iteration
needs at every sample (constraints, Jacobian,
objective, Hessian of the Lagrangian, through PyNumero's AMPL interface as
SampleBlocks.derivatives calls it) on one thread, and split over two threads with an
AMPL interface each (the calls release the interpreter lock).

The largest difference to SampleLU's solution (relative to its largest entry) is
printed as a check. The best of ``--repeat`` runs of each.
"""

import argparse
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=192)
    ap.add_argument("--nfe", type=int, default=50)
    ap.add_argument("--merge", default="1,9,12,16,24,32")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    sys.path.insert(0, os.path.join(HERE, "..", "examples"))
    from pandemic import pandemic_model
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    import infmcm as im
    from infmcm.structured.driver import prepare
    from infmcm.structured.triangular import SampleLU, TriangularSolver

    b = prepare(pandemic_model(), im.Collocation(nfe=args.nfe, ncp=3), im.MonteCarlo(args.samples, seed=42),
                "auto", {})[3]
    u, Y = b.start()
    Y, _ = b.simulate(u, Y)
    S, n = b.S, b.n_y
    zeros = (np.zeros(b.m0e), np.zeros((S, n)), np.zeros(b.m0i), np.zeros((S, b.mki)))
    data = b.derivatives(u, Y, 1.0, *zeros)["B"]
    rng = np.random.default_rng(0)
    R, r1 = rng.random((S, n, 51)), rng.random((S, n))
    rows, cols, r = b.JB.rows, b.JB.cols, args.repeat
    print(f"{S} samples, {n} variables a sample, {len(rows)} entries of dc/dy, {len(b.diagonal_blocks)} diagonal blocks")
    print(f"{'method':40s} {'factorise s':>12s} {'solve 51 s':>11s} {'solve 1 s':>10s} {'rel diff':>9s}")

    lu = SampleLU(rows, cols, n)
    tf, _ = best(lambda: lu.factorise(data), r)
    ts, ref = best(lambda: lu.solve(R), r)
    t1, _ = best(lambda: lu.solve(r1), r)
    print(f"{'SampleLU':40s} {tf:12.4f} {ts:11.4f} {t1:10.4f} {0.0:9.1e}")

    mats = [csc_matrix((data[k, lu.order], lu.indices, lu.indptr), shape=(n, n)) for k in range(S)]

    def half(ks):
        for k in ks:
            splu(mats[k]).solve(R[k])

    with ThreadPoolExecutor(2) as ex:
        tt, _ = best(lambda: list(ex.map(half, [range(0, S, 2), range(1, S, 2)])), r)
    tser, _ = best(lambda: half(range(S)), r)
    print(f"{'SampleLU, 2 threads':40s} {'':>12s} {tt:11.4f} {'':>10s}   (factorise + solve; serial {tser:.4f})")

    k = np.repeat(np.arange(S), len(rows))
    big = csc_matrix((data.ravel(), (np.tile(rows, S) + k * n, np.tile(cols, S) + k * n)), shape=(S * n, S * n))
    tf, one = best(lambda: splu(big), r)
    ts, X = best(lambda: one.solve(np.asfortranarray(R.reshape(S * n, -1))), r)
    print(f"{'one SuperLU':40s} {tf:12.4f} {ts:11.4f} {'':>10s} {np.abs(X.reshape(R.shape) - ref).max() / np.abs(ref).max():9.1e}")

    for merge in [int(x) for x in args.merge.split(",")]:
        tri = TriangularSolver(b.diagonal_blocks, rows, cols, n, merge=merge)
        tf, _ = best(lambda: tri.factorise(data), r)
        ts, X = best(lambda: tri.solve(R), r)
        t1, _ = best(lambda: tri.solve(r1), r)
        name = f"TriangularSolver (merge {merge}, {tri.n_steps} steps)"
        print(f"{name:40s} {tf:12.4f} {ts:11.4f} {t1:10.4f} {np.abs(X - ref).max() / np.abs(ref).max():9.1e}")

    h = S // 2
    halves = [TriangularSolver(b.diagonal_blocks, rows, cols, n) for _ in range(2)]
    whole = TriangularSolver(b.diagonal_blocks, rows, cols, n)

    def on_half(i):
        part = slice(0, h) if i == 0 else slice(h, S)
        halves[i].factorise(data[part])
        halves[i].solve(R[part])

    t_one, _ = best(lambda: (whole.factorise(data), whole.solve(R)), r)
    with ThreadPoolExecutor(2) as ex:
        t_two, _ = best(lambda: list(ex.map(on_half, [0, 1])), r)
    print(f"TriangularSolver (merge 16), factorise + solve 51: one thread {t_one:.4f} s, two threads on "
          f"halves of the samples {t_two:.4f} s (ratio {t_two / t_one:.2f})")

    from pyomo.contrib.pynumero.interfaces.pyomo_nlp import PyomoNLP

    asls = [b._asls[0], PyomoNLP(b.tr.pyomo)._asl]
    X = np.tile(b.x_template, (S, 1))
    gs = [np.zeros(b.m), np.zeros(b.m)]
    jac, low, lam = np.zeros((S, b.nnz_jac)), np.zeros((S, b._nnz_lower)), rng.random(b.m)

    def evaluate(t, ks):
        a = asls[t]
        for k in ks:
            a.eval_g(X[k], gs[t])
            a.eval_jac_g(X[k], jac[k])
            a.eval_f(X[k])
            a.eval_hes_lag(X[k], lam, low[k], obj_factor=0.0)

    t_one, _ = best(lambda: evaluate(0, range(S)), r)
    with ThreadPoolExecutor(2) as ex:
        t_two, _ = best(lambda: list(ex.map(evaluate, [0, 1], [range(0, S, 2), range(1, S, 2)])), r)
    print(f"evaluations at {S} samples: one thread {t_one:.4f} s, two threads {t_two:.4f} s "
          f"(ratio {t_two / t_one:.2f})")


if __name__ == "__main__":
    main()
