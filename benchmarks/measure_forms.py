"""Cost and convergence of the measure forms (kernel, lift, expand) on the search mission.

Minimises the residual risk of the paper's one-vehicle case 1 at a fixed mission time of
2300 s and prints one row per (grid, form): build and IPOPT set-up seconds, IPOPT
iterations, seconds per iteration, IPOPT's status, the risk reached. Not part of the
test run.

    .venv/bin/python benchmarks/measure_forms.py [--grids 20x50,40x100] [--max-iter 300]

The grid is ``n_time`` collocation elements (2 Radau points each) x ``n_samples`` mine
positions, one vehicle, flat floor, the paper's sonar.
"""

import argparse
import time

import infmcm as im
from infmcm.mcm import NomotoVehicle, SearchMission


def run(nfe, n_samples, form, max_iter):
    mission = SearchMission(vehicles=[NomotoVehicle(turn_rate_max_deg_s=3.0)])
    # the fixed-time risk minimisation (the subproblem of the mission-time search)
    model = mission.build("min_risk", mission_time_s=2300.0)
    t0 = time.perf_counter()
    res = model.solve(time=im.Collocation(nfe=nfe, ncp=2), samples=im.MonteCarlo(n_samples, seed=0),
                      measure_form=form, options={"max_iter": max_iter, "mu_strategy": "adaptive"},
                      progress=False, check=False)
    wall = time.perf_counter() - t0
    it = max(res.iterations, 1)
    return {
        "n_time": 2 * nfe + 1, "n_samples": n_samples, "form": form,
        "transcribe_s": res.seconds["transcribe"], "ipopt_setup_s": res.seconds["ipopt_setup"],
        "iterations": res.iterations, "s_per_iter": res.seconds["ipopt_iterations"] / it,
        "status": res.ipopt_status, "wall_s": wall,
        "forms": ",".join(f"{k}={v}" for k, v in res.measure_forms().items()),
        "risk": res.objective,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--grids", default="20x50,40x100")
    ap.add_argument("--max-iter", type=int, default=300)
    args = ap.parse_args()
    rows = []
    for g in args.grids.split(","):
        nfe, m = (int(v) for v in g.split("x"))
        for form in ("kernel", "lift", "expand"):
            rows.append(run(nfe, m, form, args.max_iter))
            r = rows[-1]
            print(f"{r['n_time']:>6} {r['n_samples']:>6} {r['form']:>7} {r['transcribe_s']:>9.2f} "
                  f"{r['ipopt_setup_s']:>9.2f} {r['iterations']:>5} {r['s_per_iter']:>9.3f} {r['risk']:>8.4f}  {r['status']}  [{r['forms']}]",
                  flush=True)


if __name__ == "__main__":
    print(f"{'N':>6} {'M':>6} {'form':>7} {'build s':>9} {'setup s':>9} {'iter':>5} {'s/iter':>9} {'risk':>8}  status  [measure forms]")
    main()
