"""IPOPT's barrier-parameter strategy on the paper's fixed-time risk minimisation.

    .venv/bin/python benchmarks/ipopt_options.py [--times 2000,2300,2600] [--vehicles 1] [--n-time 40] [--n-samples 512]

For each mission time T, minimises the case-1 risk at fixed T from the spiral (the
first solve of the 'shorten' strategy) with each option set below on top of
SearchMission.solve's other defaults (max_iter 1500, tol 1e-6), and prints the IPOPT
status, iterations, the minimised in-sample risk and the seconds. Each solve runs in
its own subprocess so that one option set cannot warm another's caches. Not part of the
test run.
"""

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))

OPTION_SETS = {
    "adaptive (quality-function)": {"mu_strategy": "adaptive"},
    "adaptive, probing oracle": {"mu_strategy": "adaptive", "mu_oracle": "probing"},
    "monotone, mu_init 0.01": {"mu_strategy": "monotone", "mu_init": 0.01},
}


def one(T, vehicles, n_time, n_samples, opts):
    sys.path.insert(0, os.path.join(HERE, "..", "scenarios"))
    import paper_sand_ripples as paper

    from infmcm.sampling import Sobol
    from infmcm.transcribe.options import Collocation

    m = paper.mission(vehicles)
    model = m.build("min_risk", mission_time_s=T)
    options = {"max_iter": 1500, "tol": 1e-6, **opts}
    t0 = time.perf_counter()
    res = model.solve(time=Collocation(nfe=n_time, ncp=2), samples=Sobol(n_samples, seed=0),
                      options=options, progress=False, check=False)
    return {"status": res.ipopt_status, "iterations": res.iterations,
            "risk": m._risk_of(res, model), "seconds": time.perf_counter() - t0}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--times", default="2000,2300,2600")
    ap.add_argument("--vehicles", type=int, default=1)
    ap.add_argument("--n-time", type=int, default=40)
    ap.add_argument("--n-samples", type=int, default=512)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        T, opts = json.loads(args.one)
        print(json.dumps(one(T, args.vehicles, args.n_time, args.n_samples, opts)))
        return
    print(f"{args.vehicles} vehicle(s), {args.n_time} Radau elements x 2, {args.n_samples} Sobol' samples")
    print(f"{'T s':>7} {'options':<28} {'status':<28} {'iters':>6} {'risk':>8} {'s':>7}")
    for T in (float(t) for t in args.times.split(",")):
        T = T / args.vehicles
        for name, opts in OPTION_SETS.items():
            cmd = [sys.executable, __file__, "--one", json.dumps([T, opts]), "--vehicles", str(args.vehicles),
                   "--n-time", str(args.n_time), "--n-samples", str(args.n_samples)]
            out = subprocess.run(cmd, capture_output=True, text=True)
            if out.returncode != 0:
                print(f"{T:>7.1f} {name:<28} failed: {out.stderr.strip().splitlines()[-1:]}", flush=True)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{T:>7.1f} {name:<28} {r['status']:<28} {r['iterations']:>6} {r['risk']:>8.4f} "
                  f"{r['seconds']:>7.1f}", flush=True)


if __name__ == "__main__":
    main()
