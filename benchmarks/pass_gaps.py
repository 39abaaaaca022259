"""The gap between in-sample and fresh-sample risk along one 'shorten' pass, plan by plan.

    .venv/bin/python benchmarks/pass_gaps.py [--case 1] [--vehicles 1] [--seed 0] [--n-samples 512]

Runs the first pass of the paper's case (``scenarios/paper_sand_ripples.py``; case 3 is
its continuation) with validation off (no meeting rounds, no ``retarget`` checks:
every plan is judged by its in-sample risk), then validates each accepted plan of the
last stage's pass as the pass's validation would (``SearchMission._validation``, round 0)
and prints per plan: the mission time, the optimiser's in-sample risk r, the plan's
risk on its own samples on the validation's 5 x finer re-simulated time grid, the
validated risk and its upper 95 % bound u, the gap u - r and log(u / r). The ratio
u / r is what ``retarget`` (``SearchMission.solve``) carries from one plan of a pass to
the next. Not part of the test run (about a minute for case 1).
"""

import argparse
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "scenarios"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="1", choices=("1", "3"))
    ap.add_argument("--vehicles", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-samples", type=int, default=512)
    args = ap.parse_args(argv)
    import paper_sand_ripples as paper

    case = paper.build(args.case, vehicles=args.vehicles, seed=args.seed, n_samples=args.n_samples)
    case.solve_options.update(meet=None)
    t0 = time.perf_counter()
    result = None
    for i, mission in enumerate(case.stages):
        opts = dict(case.solve_options)
        if i < len(case.stage_options):
            opts.update(case.stage_options[i])
        result = mission.solve(warm_start=result, progress=False, validate=False, log=None, **opts)
    mission, rule = case.stages[-1], case.solve_options["samples"]
    print(f"case {args.case}, {args.vehicles} vehicle(s), seed {args.seed}, {rule.n} samples: "
          f"{len(result.plans)} accepted plans in the last stage's pass, "
          f"{result.iterations_total} iterations, {time.perf_counter() - t0:.1f} s")
    print(f"{'T s':>9} {'in-sample':>9} {'fine grid':>9} {'validated':>9} {'upper':>7} {'u - r':>7} "
          f"{'log(u/r)':>8}")
    risks = dict((round(t, 6), r) for t, r, _, _ in result.history)
    for T, track in result.plans:
        r = risks[round(T, 6)]
        fine = mission.evaluate(track, rule=rule, replicates=1, n_time=5 * len(track.times_s)).risk
        ev = mission._validation(track, rule.n, args.seed, (20, 5), 0)
        u = ev.ci95[1]
        print(f"{T:9.2f} {r:9.4f} {fine:9.4f} {ev.risk:9.4f} {u:7.4f} {u - r:7.4f} {math.log(u / r):8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
