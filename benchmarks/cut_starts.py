"""One cut re-optimisation of the 'shorten' search from different starts.

    .venv/bin/python benchmarks/cut_starts.py [--n-samples 512] [--seed 0]

The paper's case 1 (one vehicle, flat floor): the fixed-time risk minimisation from the
spiral at the first solve's mission time (``SearchMission.initial_mission_time``, the
default grid, scrambled Sobol' samples), its plan cut where its in-sample risk reaches
the 'shorten' target (1 - 0.03 / 2) R, as ``SearchMission._shorten`` cuts it, and the
cut re-optimised at the cut time on the default grid for that time from each start:

- ``interpolated``: the plan's states and rudder interpolated at the new grid's points
  (``solve(plan_start="interpolated")``, the default);
- ``collocated``: ``SearchMission.collocated_track`` (``plan_start="collocated"``): one
  rudder per element ending it on the plan's heading, the states the new grid's own
  collocation equations under it;

each with IPOPT's default barrier (the solve's options) and with the ``monotone`` set of
``solve_options.py`` (a monotone barrier from mu_init 1e-4, bound pushes of 1e-6). Prints
per start the largest violation of the dynamics at the start (the ODE constraints,
tau = 0 left out: its derivative is tied by no collocation equation), the iterations,
the minimised risk and the status. Not part of the test run (about a minute).
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "scenarios"))

MONOTONE = {"mu_strategy": "monotone", "mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6}


def start_violation(model, grid, samples):
    """The largest violation of the ODE constraints at the start, tau = 0 left out."""
    import pyomo.environ as pyo

    from infmcm.transcribe.pyomo_model import transcribe

    tr = transcribe(model, time=grid, samples=samples, measure_form="kernel")
    worst = 0.0
    for con in tr.pyomo.component_data_objects(pyo.Constraint, active=True):
        name = con.parent_component().name
        if not (name.startswith("d") and name[1:2] in "xypr") or con.index() == 0.0:
            continue
        worst = max(worst, abs(pyo.value(con.body) - pyo.value(con.upper)))
    return worst


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-samples", type=int, default=512)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    import paper_sand_ripples as paper

    from infmcm.mcm.mission import IPOPT_OPTIONS, default_grid
    from infmcm.sampling import Sobol

    mission = paper.mission(1)
    samples = Sobol(a.n_samples, seed=a.seed)
    kw = dict(samples=samples, measure_form="kernel", progress=False, check=False)
    tf = mission.initial_mission_time()
    model = mission.build("min_risk", mission_time_s=tf)
    grid = default_grid(tf)
    res = model.solve(time=grid, options=dict(IPOPT_OPTIONS), **kw)
    plan = mission.track_from(res, model, grid)
    pts = samples.samples(mission.area.distribution())
    cut = mission.cut_time(plan, mission.risk * (1 - 0.03 / 2), pts)
    print(f"case 1, one vehicle, {a.n_samples} Sobol' samples (seed {a.seed}): from the spiral at "
          f"{tf:.2f} s, {res.ipopt_status} after {res.iterations} iterations, risk {res.objective:.4f}; "
          f"cut at {cut:.2f} s")
    grid = default_grid(cut)
    truncated = plan.truncated(cut)
    starts = {"interpolated": truncated,
              "collocated": mission.collocated_track(truncated, cut, grid)}
    print(f"{'start':<14} {'barrier':<9} {'dynamics violation':>19} {'iterations':>10} "
          f"{'risk':>8}  status")
    for name, guess in starts.items():
        for barrier, extra in (("default", {}), ("monotone", MONOTONE)):
            m = mission.build("min_risk", mission_time_s=cut, guess=guess)
            viol = start_violation(m, grid, samples)
            r = m.solve(time=grid, options={**IPOPT_OPTIONS, **extra}, **kw)
            print(f"{name:<14} {barrier:<9} {viol:>19.2e} {r.iterations:>10d} {r.objective:>8.4f}  "
                  f"{r.ipopt_status}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
