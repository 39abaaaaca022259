"""Direct minimum-time solve against the fixed-time search, on the paper's case 1.

    .venv/bin/python benchmarks/mission_strategies.py [--n-time 40] [--n-samples 512] [--vehicles 1]

Prints per strategy: IPOPT status, mission time, in-sample and validated risk (20x fresh
samples, 5x finer time grid, vehicles re-simulated under their rudder), IPOPT
iterations, seconds. Not part of the test run.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "scenarios"))
import paper_sand_ripples as paper  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n-time", type=int, default=40)
    ap.add_argument("--n-samples", type=int, default=512)
    ap.add_argument("--vehicles", type=int, default=1)
    ap.add_argument("--max-iter", type=int, default=1500)
    args = ap.parse_args()
    print(f"{'strategy':>12} {'status':>28} {'T s':>9} {'in-sample':>9} {'validated':>9} {'iters':>6} {'s':>7}")
    for strategy in ("direct", "time_search"):
        mission = paper.mission(args.vehicles)
        t0 = time.perf_counter()
        r = mission.solve(n_time=args.n_time, n_samples=args.n_samples, strategy=strategy,
                          progress=False, options={"max_iter": args.max_iter})
        s = time.perf_counter() - t0
        status = r.results.ipopt_status + ("" if getattr(r, "converged", True) else " (risk not reached)")
        print(f"{strategy:>12} {status:>28} {r.mission_time_s:9.1f} {r.risk_in_sample:9.4f} "
              f"{r.validation.risk:9.4f} {r.iterations_total:6d} {s:7.1f}", flush=True)


if __name__ == "__main__":
    main()
