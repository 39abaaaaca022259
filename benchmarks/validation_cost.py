"""What a plan's validation costs: the re-simulation and the fresh-sample risk, by method and threads.

    .venv/bin/python benchmarks/validation_cost.py [--mission-time 2254] [--n-samples 32768]
        [--n-time 575] [--repeats 3]

On the paper's case 1 (one vehicle), the spiral laid for ``--mission-time`` seconds
with a held rudder (115 points, as a solved plan of that length has), this times
(best of ``--repeats``):

- the re-simulation of the vehicle under the held rudder on ``--n-time`` points, with
  ``NomotoVehicle.simulate`` (scipy's DOP853 at its default tolerances, the validation's
  method before 2026-12-18) and with ``NomotoVehicle.simulate_held`` (the steering in
  closed form piece by piece, the positions by Gauss-Legendre), and the largest state
  difference of each against DOP853 at rtol 1e-12;
- ``SearchMission.evaluate`` (the validation: re-simulation, then the risk on
  ``--n-samples`` fresh scrambled Sobol' samples) with each backend ('numpy': the
  exposure rate on numpy arrays; 'compiled', the default: the same expression compiled
  by ``GridValues``; the best of the repeats leaves out its first compile) on one thread
  and on two.

Not part of the test run (about 30 s).
"""

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "scenarios"))


def best(f, repeats):
    out, times = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return out, min(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mission-time", type=float, default=2254.0)
    ap.add_argument("--n-samples", type=int, default=32768)
    ap.add_argument("--n-time", type=int, default=575)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    if args.mission_time <= 0 or args.n_samples < 1 or args.n_time < 2 or args.repeats < 1:
        ap.error("--mission-time, --n-samples, --repeats must be positive and --n-time at least 2")
    import paper_sand_ripples as paper

    mission = paper.mission(1)
    track = mission.initial_track(mission_time_s=args.mission_time, n=115)
    track.rudder_hold = "right"  # as a solved plan holds it
    v = mission.vehicles[0]
    t = np.linspace(0.0, track.mission_time_s, args.n_time)
    kt, ku = track.rudder_knots(0)
    unit = mission.length_unit_m
    ref = v.simulate(t, track.rudder(0), unit, rtol=1e-12, atol=1e-13)
    old, s_old = best(lambda: v.simulate(t, track.rudder(0), unit), args.repeats)
    new, s_new = best(lambda: v.simulate_held(t, kt, ku, "right", unit), args.repeats)
    print(f"case 1, one vehicle, the spiral at {args.mission_time:g} s (115 points, held rudder), "
          f"{args.n_time} time points")
    print(f"{'re-simulation':<34} {'seconds':>8} {'max |x - ref|, |y - ref| (100 m)':>34}")
    for name, out, s in (("DOP853 (simulate)", old, s_old), ("closed form (simulate_held)", new, s_new)):
        err = np.abs(out - ref).max(axis=1)
        print(f"{name:<34} {s:>8.3f} {err[0]:>16.2e} {err[1]:>16.2e}")
    print(f"\n{'validation (evaluate)':<44} {'seconds':>8} {'risk':>12}")
    for backend in ("numpy", "compiled"):
        for threads in (1, 2):
            ev, s = best(lambda: mission.evaluate(track, n_samples=args.n_samples, n_time=args.n_time,
                                                  seed=3, threads=threads, backend=backend), args.repeats)
            print(f"{f'{backend}, {ev.n_samples} samples, {threads} thread(s)':<44} {s:>8.3f} "
                  f"{ev.risk:>12.8f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
