"""Case 3's continuation at one fixed mission time, from a chosen starting track.

    .venv/bin/python benchmarks/case3_starts.py --time 4200 --guess spiral [--windows 0.8,0.4,0.2,0.14,0.1]
        [--vehicles 1] [--n-time 40] [--n-samples 512]

Minimises the risk on the paper's rippled floor at the fixed mission time for each
ripple window in turn (the first from the starting track, 'spiral' or 'racetrack', each
next warm-started from the one before), and prints per window the IPOPT status,
iterations, minimised in-sample risk and seconds; then the last plan's validated risk
(16384 fresh Sobol' samples in 8 replicates, the vehicle re-simulated on 5 x the grid).
This is how the scenario's continuation time and starting track were chosen (see the
README, case 3). Not part of the test run.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenarios"))
import paper_sand_ripples as paper  # noqa: E402

from infmcm.mcm import paper_seafloor  # noqa: E402
from infmcm.mcm.mission import IPOPT_OPTIONS  # noqa: E402
from infmcm.sampling import Sobol  # noqa: E402
from infmcm.transcribe.options import Collocation  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--time", type=float, required=True, help="mission time, seconds")
    ap.add_argument("--guess", choices=("spiral", "racetrack"), default="spiral")
    ap.add_argument("--windows", default="0.8,0.4,0.2,0.14,0.1")
    ap.add_argument("--vehicles", type=int, default=1)
    ap.add_argument("--n-time", type=int, default=40)
    ap.add_argument("--n-samples", type=int, default=512)
    args = ap.parse_args()
    grid = Collocation(nfe=args.n_time, ncp=2)
    print(f"{args.vehicles} vehicle(s), T = {args.time} s, from the {args.guess}, "
          f"{args.n_time} elements x 2, {args.n_samples} Sobol' samples")
    print(f"{'window rad':>10} {'status':<28} {'iters':>6} {'risk':>8} {'s':>7}")
    track, t00 = None, time.perf_counter()
    for w in (float(x) for x in args.windows.split(",")):
        m = paper.mission(args.vehicles, paper_seafloor(window_rad=w))
        guess = track if track is not None else m.initial_track(400, args.time, pattern=args.guess)
        model = m.build("min_risk", mission_time_s=args.time, guess=guess)
        t0 = time.perf_counter()
        res = model.solve(time=grid, samples=Sobol(args.n_samples, seed=0), options=IPOPT_OPTIONS,
                          progress=False, check=False)
        track = m.track_from(res, model, grid)
        print(f"{w:>10} {res.ipopt_status:<28} {res.iterations:>6} {m._risk_of(res, model):>8.4f} "
              f"{time.perf_counter() - t0:>7.1f}", flush=True)
    ev = m.evaluate(track, n_samples=20 * args.n_samples, n_time=5 * len(track.times_s))
    print(f"validated {ev.risk:.4f} (95 % CI {ev.ci95[0]:.4f}-{ev.ci95[1]:.4f}, {ev.n_samples} samples); "
          f"{time.perf_counter() - t00:.0f} s in all")


if __name__ == "__main__":
    main()
