"""The ripple factor inline in the kernel's integrand or lifted into variables, per iteration.

    .venv/bin/python benchmarks/ripple_forms.py [--scenarios quadrilateral,paper]
        [--forms inline,lifted] [--max-iter 40] [--n-samples 512] [--element-s 40]

One row per (scenario, form): the last window (0.1 rad) of the rippled case at the
continuation's mission time (1.5 x the flat-floor estimate) on the default grid
(elements of at most ``--element-s`` seconds, default ``mission.ELEMENT_S``; at least 40), the fixed-time risk minimisation from the
spiral that every stage of the continuation solves, stopped after ``--max-iter``
IPOPT iterations: the point is the cost per iteration, not the optimum. Columns: time
points N, vehicles V, ripple zones, the kernel's inputs per time point (3 per vehicle
inline, 3 + zones per vehicle lifted; the dense risk Hessian is (N x inputs)^2), build seconds, IPOPT iterations, seconds per iteration, the
in-sample risk reached. ``quadrilateral`` is `scenarios/quadrilateral_area.py` (three
vehicles, two zones), ``paper`` the paper's case 3 (one vehicle, one zone; ``--vehicles
2`` for two). Not part of the test run (a few minutes).
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "scenarios"))
from _common import add_element_s, element_s_of, fmt, width  # noqa: E402


def mission_of(name, vehicles):
    """The last stage of the scenario's continuation case and the continuation's time."""
    if name == "quadrilateral":
        import quadrilateral_area as scenario

        case = scenario.build("2")
    elif name == "paper":
        import paper_sand_ripples as scenario

        case = scenario.build("3", vehicles=vehicles)
    else:
        raise SystemExit(f"unknown scenario {name!r}: choose quadrilateral or paper")
    return case.stages[-1], case.stage_options[0]["start_time_s"]


def row(name, form, vehicles, max_iter, n_samples, element_s=None):
    import infmcm as im
    from infmcm.mcm.mission import default_grid
    from infmcm.transcribe import kernels

    mission, T = mission_of(name, vehicles)
    mission.ripples = form
    grid = default_grid(T) if element_s is None else default_grid(T, element_s)
    model = mission.build("min_risk", mission_time_s=T)
    res = model.solve(time=grid, samples=im.Sobol(n_samples, seed=0),
                      measure_form="kernel", options={"max_iter": max_iter, "mu_strategy": "adaptive"},
                      progress=False, check=False)
    _, z, _ = kernels.match(model.risk_expr)
    it = max(res.iterations, 1)
    return {"scenario": name, "form": form, "N": 2 * grid.nfe + 1, "V": len(mission.vehicles),
            "zones": len(mission.seafloor.zones), "inputs": len(z), "T_s": T,
            "build_s": res.seconds["transcribe"], "iterations": res.iterations,
            "s_per_iter": res.seconds["ipopt_iterations"] / it, "risk": mission._risk_of(res, model),
            "status": res.ipopt_status}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenarios", default="quadrilateral,paper")
    ap.add_argument("--forms", default="inline,lifted")
    ap.add_argument("--vehicles", type=int, default=1, help="vehicles of the paper's case 3")
    ap.add_argument("--max-iter", type=int, default=40)
    ap.add_argument("--n-samples", type=int, default=512)
    add_element_s(ap)
    a = ap.parse_args()
    element_s_of(ap, a)
    cols = (("scenario", "14s"), ("form", "7s"), ("N", "4d"), ("V", "2d"), ("zones", "5d"),
            ("inputs", "6d"), ("T_s", "9.2f"), ("build_s", "8.2f"), ("iterations", "10d"),
            ("s_per_iter", "10.3f"), ("risk", "8.4f"), ("status", "s"))
    print(" ".join(c.ljust(width(s)) for c, s in cols))
    for name in a.scenarios.split(","):
        for form in a.forms.split(","):
            r = row(name, form, a.vehicles, a.max_iter, a.n_samples, a.element_s)
            print(" ".join(fmt(r[c], s) for c, s in cols), flush=True)


if __name__ == "__main__":
    main()
