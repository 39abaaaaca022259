"""How far IPOPT's barrier start moves a warm start: re-solve a converged plan at its own time.

    .venv/bin/python benchmarks/warm_restart.py [--time 2841.9] [--n-samples 512]
        [--pushes 1e-2,1e-8] [--element-s 40]

Solves the paper's case-1 fixed-time risk minimisation (one vehicle, flat floor, the
default grid for that time: max(40, ceil(T / element_s)) Radau elements, ``--element-s``
default ``mission.ELEMENT_S``; scrambled Sobol'
samples, seed 0) from the spiral, then solves the same problem again starting from the
converged plan, once per bound push (IPOPT's ``bound_push`` and ``bound_frac``; 1e-2 is
IPOPT's default). A start that IPOPT keeps converges in a few iterations to the same
risk; one it moves into the interior of the bounds can wander to another local optimum.
Prints the iterations and the minimised risk of each. Not part of the test run (about a
minute).
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "scenarios"))
from _common import add_element_s, element_s_of  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--time", type=float, default=2841.9, help="mission time, seconds")
    ap.add_argument("--n-samples", type=int, default=512)
    ap.add_argument("--pushes", default="1e-2,1e-8")
    add_element_s(ap)
    a = ap.parse_args()
    element_s_of(ap, a)
    import paper_sand_ripples as paper

    from infmcm.sampling import rule_named
    from infmcm.mcm.mission import IPOPT_OPTIONS, default_grid

    mission = paper.build("1").stages[0]
    rule = rule_named("sobol", a.n_samples, seed=0)
    grid = default_grid(a.time) if a.element_s is None else default_grid(a.time, a.element_s)

    def solve(guess, extra):
        model = mission.build("min_risk", mission_time_s=a.time, guess=guess)
        res = model.solve(time=grid, samples=rule, options={**IPOPT_OPTIONS, **extra}, progress=False, check=False)
        return res, model, mission._risk_of(res, model)

    res, model, risk = solve(None, {})
    print(f"from the spiral: T = {a.time:.2f} s, {grid.nfe} elements, {res.iterations} iterations, "
          f"risk {risk:.6f} ({res.ipopt_status})")
    plan = mission.track_from(res, model, grid)
    print(f"{'bound push':>10} {'iterations':>10} {'risk':>10}  status")
    for push in (float(p) for p in a.pushes.split(",")):
        r, m, R = solve(plan, {"bound_push": push, "bound_frac": push})
        print(f"{push:10.0e} {r.iterations:10d} {R:10.6f}  {r.ipopt_status}", flush=True)


if __name__ == "__main__":
    main()
