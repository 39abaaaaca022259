"""Options of SearchMission.solve that trade compute for mission time, on the paper's cases 1 and 3, over seeds.

    .venv/bin/python benchmarks/solve_options.py [--seeds 4] [--first-seed 0]
        [--sets default,noretarget,cutfinish,rt70,inputs,driven,quasi,racetrack,stagecap,win3,win2,tf125,tf150,tf110,tf100,monotone,mono01first,capped,tol1pct,early,early70,dvars,dvars85,dvars70,push,theta1,theta01,e60,e30,ends,ends30,
        collocated,start100,start095,start090,start085,lbfgs,lbfgsfirst,sfplan,sfall,exact,exactsoc0,sfsoc4] [--case 1]
        [--vehicles 1]
        [--n-time N | --element-s S] [--n-samples 512] [--jobs 1] [--json OUT]

Most of a case-1 solve's IPOPT iterations are spent in the re-optimisations of cut
plans (``strategy="shorten"``), each of which starts from a plan that already meets the
risk; a few of them wander for hundreds of iterations to a worse local minimum, and the
last steps shorten the mission by well under 1 % each. The option sets (``SETS``):

- ``default``: the solve's defaults;
- ``noretarget``: ``retarget`` None and ``finish`` 'cut' (the defaults before
  2026-12-18: plans judged by their in-sample risk within a pass, the validation only at
  the pass's end, a meeting round when it misses); ``cutfinish``: ``finish`` 'cut'
  alone; ``rt70``: ``retarget`` 0.7 (the plans from 70 % of the asked in-sample risk up
  validated, not from 50 %);
- ``inputs``: ``kernel_states`` 'inputs' (x, y and the heading of each vehicle all risk
  kernel inputs at every time point: three inputs per vehicle and time point instead of
  the default 'integrated''s one; the default before 2026-12-17);
- ``driven``: ``kernel_states`` 'driven' (the headings formed inside the kernel from the
  rudders through the steering's linear ODEs: one rudder an element and the initial
  states as inputs, about half the integrated form's);
- ``quasi``: the mission's ``steering`` 'quasi_steady' (r = K u: no turn-rate state and
  no stiff lag in the optimisation model; the validation re-simulates the full Nomoto
  model either way);
- ``racetrack``: the mission's ``guess`` 'racetrack' (the first solve starts from
  straight legs joined by turns instead of the spiral);
- ``stagecap`` (case 3): IPOPT's ``max_iter`` 150 for the continuation's stages before
  the last (each a start for the next; they converge to in-sample risks near 0 in
  120-750 iterations); ``stages`` in a set holds solve options for those stages;
- ``win3``, ``win2`` (case 3): the continuation over the ripple windows 0.8, 0.2, 0.1 or
  0.4, 0.1 rad instead of the scenario's ``CONTINUATION`` (0.8, 0.4, 0.2, 0.14, 0.1;
  its ``build(windows=...)``, as ``time_factor`` below);
- ``tf100``, ``tf110``, ``tf125``, ``tf150`` (case 3): the continuation at 1.0, 1.1, 1.25
  or 1.5 x the flat-floor mission time (the scenario's ``CONTINUATION_TIME_FACTOR``: 1.5 until
  2026-12-18, 1.1 since);
- ``monotone``: ``warm_options`` = a monotone barrier from mu_init 1e-4 with bound pushes
  of 1e-6 for the re-optimisations (IPOPT's default adaptive barrier moves a start that
  is already good into the interior);
- ``lbfgs``: IPOPT's limited-memory quasi-Newton Hessian (L-BFGS) for every solve;
  ``lbfgsfirst``: for the solves from the spiral only (``options``), the exact Hessian
  for those from a plan (``warm_options``);
- ``mono01first``: a monotone barrier from mu_init 0.01 for the solves from the spiral
  (``options``), the default adaptive one for those from a plan (``warm_options``);
- ``capped``: ``warm_options`` = max_iter 400 for the re-optimisations (the converging
  ones take 30-250 iterations; one that hits the cap counts as missing the risk, so the
  next cut is halved);
- ``tol1pct``: ``time_tol`` 0.01 (stop shortening once a cut gains under 1 %, not 0.5 %);
- ``early``: ``early_stop`` 0.85 and ``retarget`` None (in a pass that a meeting round may follow, each
  accepted plan at 85 % of the asked risk or more is validated; the first that misses
  10 % on fresh samples stops the pass, and the next meeting round starts at once;
  before 2026-12-18 only the first such plan was validated);
- ``early70``: ``early_stop`` 0.7 (and ``retarget`` None);
- ``dvars``, ``dvars85``, ``dvars70``: ``eliminate_derivatives`` False (the derivative
  values IPOPT variables with their discretisation equations, the form before
  2026-12-18), alone and with ``early_stop`` 0.85 and 0.7 (``retarget`` None);
- ``push``: ``warm_options`` = bound pushes of 1e-8 for the solves that start from a
  plan (IPOPT's default 1e-2 moves the start into the interior; see
  ``benchmarks/warm_restart.py``);
- ``theta1``, ``theta01``: ``warm_options`` = ``theta_max_fact`` 1.0 or 0.1 for the
  solves that start from a plan (the continuation's stages too): IPOPT's filter line
  search accepts no trial point whose constraint violation exceeds theta_max_fact x
  max(1, the start's), default 1e4; some re-optimisations of cut plans stepped to
  dynamics violations of 10 to 600 and spent hundreds of iterations restoring them at a
  worse risk;
- ``ends``: the mission's ``exposure_nodes`` 'ends' (the exposure integral by the
  trapezoid on the element ends: half the kernel's time points; ``mission`` in a set
  holds SearchMission attributes, set on every stage);
- ``ends30``: ``ends`` on elements of at most 30 s (``element_s`` 30): a third more
  element ends than 40 s elements give, fewer kernel time points than the scheme's
  nodes on 40 s elements (96 against 144 at 2841.90 s);
- ``collocated``: ``plan_start`` 'collocated' (the solves that start from a plan start
  from :meth:`SearchMission.collocated_track`: one rudder per element of the new grid
  that ends it on the plan's heading, the states the grid's own discretised dynamics
  under it, a start that violates no equation);
- ``start100``, ``start095``, ``start090``, ``start085`` (case 1): ``start_time_s`` = 1.0, 0.95, 0.9 or 0.85 x the sweep-width
  time (1 - R) A / (W V n) (area A, flat-floor sweep width W, speed V, n vehicles)
  instead of the default first solve's 1.1 x (``SearchMission.initial_mission_time``);
- ``sfplan``: ``kernel_hessian`` ('saddle_free', 'exact'): the saddle-free Hessian in
  the solves from the spiral, the exact one (``mission.KERNEL_HESSIAN``, the default)
  in those from a plan; ``sfall``: the saddle-free Hessian in every solve; ``exact``:
  the exact Hessian with IPOPT's max_soc 4 (its own default; ``solve()`` gives 0 where a
  kernel is IPOPT's objective); ``exactsoc0``: the exact Hessian, max_soc 0 (the
  default); ``sfsoc4``: ``sfplan`` with max_soc 4;
- ``e60``, ``e30``: ``element_s`` 60 or 30 (the default grid's longest element, seconds;
  the default is ``mission.ELEMENT_S`` = 40; 60 was the default before): on one vehicle
  the mission time sets the elements (max(40, ceil(T / element_s))), on two the floor of
  40 elements mostly does.

For every set and seed this runs case ``--case`` (1, or 3: the continuation over the
ripple window) of ``scenarios/paper_sand_ripples.py``
(defaults: ``shorten`` with ``tighten`` rounds, the default grid unless ``--n-time``)
with the set's options added to the case's ``solve_options``, each run in its own
subprocess (one BLAS and one numba thread unless the environment says otherwise), and
prints the final mission time, in-sample and validated risk, whether the validated upper bound meets
10 %, the compute time and the IPOPT iterations; then per set the mean and sd over the
seeds. Not part of the test run (minutes per run). Under a minute:

    .venv/bin/python benchmarks/solve_options.py --seeds 1 --n-time 4 --n-samples 16 --sets default,capped
"""

import argparse
import json
import os
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from _common import add_element_s, element_s_of, fmt, run_marked  # noqa: E402
SCENARIO = os.path.join(HERE, "..", "scenarios", "paper_sand_ripples.py")
MARK = "SOLVE_OPTIONS_RESULT "
RISK = 0.10

#: name -> options added to the case's solve_options (SearchMission.solve keywords)
SETS = {
    "default": {},
    "noretarget": {"retarget": None, "finish": "cut"},
    "cutfinish": {"finish": "cut"},
    "rt70": {"retarget": 0.7},
    "inputs": {"kernel_states": "inputs"},
    "driven": {"kernel_states": "driven"},
    "quasi": {"mission": {"steering": "quasi_steady"}},
    "racetrack": {"mission": {"guess": "racetrack"}},
    "stagecap": {"stages": {"options": {"max_iter": 150}}},
    "win3": {"windows": (0.8, 0.2, 0.1)},
    "win2": {"windows": (0.4, 0.1)},
    "tf125": {"time_factor": 1.25},
    "tf150": {"time_factor": 1.5},
    "tf110": {"time_factor": 1.1},
    "tf100": {"time_factor": 1.0},
    "monotone": {"warm_options": {"mu_strategy": "monotone", "mu_init": 1e-4, "bound_push": 1e-6,
                                  "bound_frac": 1e-6}},
    "capped": {"warm_options": {"max_iter": 400}},
    "lbfgs": {"options": {"hessian_approximation": "limited-memory"}},
    "lbfgsfirst": {"options": {"hessian_approximation": "limited-memory"},
                   "warm_options": {"hessian_approximation": "exact"}},
    "mono01first": {"options": {"mu_strategy": "monotone", "mu_init": 0.01},
                    "warm_options": {"mu_strategy": "adaptive", "mu_init": 0.1}},
    "tol1pct": {"time_tol": 0.01},
    "early": {"early_stop": 0.85, "retarget": None},
    "early70": {"early_stop": 0.7, "retarget": None},
    "dvars": {"eliminate_derivatives": False},
    "dvars85": {"eliminate_derivatives": False, "early_stop": 0.85, "retarget": None},
    "dvars70": {"eliminate_derivatives": False, "early_stop": 0.7, "retarget": None},
    "push": {"warm_options": {"bound_push": 1e-8, "bound_frac": 1e-8}},
    "theta1": {"warm_options": {"theta_max_fact": 1.0}},
    "theta01": {"warm_options": {"theta_max_fact": 0.1}},
    "e60": {"element_s": 60.0},
    "e30": {"element_s": 30.0},
    "ends": {"mission": {"exposure_nodes": "ends"}},
    "ends30": {"mission": {"exposure_nodes": "ends"}, "element_s": 30.0},
    "collocated": {"plan_start": "collocated"},
    "start100": {"start_sweep": 1.0},
    "start095": {"start_sweep": 0.95},
    "start090": {"start_sweep": 0.9},
    "start085": {"start_sweep": 0.85},
    "sfplan": {"kernel_hessian": ("saddle_free", "exact")},
    "sfall": {"kernel_hessian": "saddle_free"},
    "exact": {"kernel_hessian": "exact", "options": {"max_soc": 4}},
    "exactsoc0": {"kernel_hessian": "exact"},
    "sfsoc4": {"kernel_hessian": ("saddle_free", "exact"), "options": {"max_soc": 4}},
}


def one(name, seed, n_time, n_samples, vehicles, case_name="1", element_s=None):
    from infmcm.cli import load_scenario, outcome_record

    scenario = load_scenario(SCENARIO)
    options = dict(vehicles=vehicles, n_time=n_time, n_samples=n_samples, seed=seed)
    if element_s is not None:
        options["element_s"] = element_s
    opts = dict(SETS[name])
    continuation = {k: opts.pop(k) for k in ("windows", "time_factor") if k in opts}
    if continuation and case_name != "3":
        raise SystemExit(f"the set {name!r} is for case 3's continuation")
    case = scenario.build(case_name, **options, **continuation)
    if case.mission.risk != RISK:
        raise SystemExit(f"the scenario asks for risk {case.mission.risk}, this script for {RISK}")
    changes = opts.pop("mission", None)  # SearchMission attributes, on every stage
    sweep = opts.pop("start_sweep", None)  # the first solve's time / the sweep-width time
    if sweep is not None:
        if case_name != "1":
            raise SystemExit("the start* sets are for case 1 (case 3 starts its continuation long)")
        from infmcm.mcm.mission import START_MARGIN

        opts["start_time_s"] = sweep * case.mission.initial_mission_time() / START_MARGIN
    if changes:
        case.stages = [st._copy(**changes) for st in case.stages]
    early_stages = opts.pop("stages", None)  # solve options of the stages before the last
    if early_stages:
        if len(case.stages) < 2:
            raise SystemExit(f"the set {name!r} is for a continuation (case 3)")
        for st in case.stage_options[:-1]:
            for key, val in early_stages.items():
                st[key] = {**st.get(key, {}), **val} if isinstance(val, dict) else val
    case.solve_options.update(opts)
    outcome = case.run(progress=False, log=None)
    rec = outcome_record(SCENARIO, outcome, options)
    upper = rec["risk_validated_ci95"][1] if rec["risk_validated_ci95"] else None
    return {"set": name, "seed": seed, "status": rec["solver_status"],
            "mission_time_s": rec["mission_time_s"], "risk_in_sample": rec["risk_in_sample"],
            "risk_validated": rec["risk_validated"], "upper": upper,
            "met": bool(upper is not None and upper <= RISK),
            "compute_time_s": rec["compute_time_s"], "iterations": rec["iterations"]}


def launch(name, seed, args):
    cmd = [sys.executable, os.path.abspath(__file__), "--one", name, str(seed),
           "--n-samples", str(args.n_samples), "--vehicles", str(args.vehicles),
           "--case", args.case]
    if args.n_time is not None:
        cmd += ["--n-time", str(args.n_time)]
    if args.element_s is not None:
        cmd += ["--element-s", repr(args.element_s)]
    rec, status, error = run_marked(cmd, MARK)
    if rec is None:
        return {"set": name, "seed": seed, "status": status, "error": error, "met": False}
    return rec


def row(r):
    if "error" in r:
        return f"{r['set']:>9} {r['seed']:>4} {r['status']:>18}  {r['error']}"
    return (f"{r['set']:>9} {r['seed']:>4} {r['status']:>18} {fmt(r['mission_time_s'], '9.2f')} "
            f"{fmt(r['risk_in_sample'], '9.4f')} {fmt(r['risk_validated'], '9.4f')} {fmt(r['upper'], '7.4f')} "
            f"{str(r['met']):>5} {fmt(r['compute_time_s'], '9.1f')} {fmt(r['iterations'], '6d')}")


def _stat(values):
    v = [x for x in values if x is not None]
    return (statistics.fmean(v) if v else None, statistics.stdev(v) if len(v) > 1 else None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--sets", default=",".join(SETS), help=f"comma-separated, of {', '.join(SETS)}")
    ap.add_argument("--case", default="1", choices=("1", "3"))
    ap.add_argument("--vehicles", type=int, default=1)
    ap.add_argument("--n-time", type=int, default=None)
    ap.add_argument("--n-samples", type=int, default=512)
    add_element_s(ap)  # every set's, unless the set gives its own
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", default=None)
    ap.add_argument("--one", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        rec = one(args.one[0], int(args.one[1]), args.n_time, args.n_samples, args.vehicles, args.case,
                  args.element_s)
        print(MARK + json.dumps(rec), flush=True)
        return 0
    names = [s.strip() for s in args.sets.split(",") if s.strip()]
    unknown = [s for s in names if s not in SETS]
    if unknown:
        ap.error(f"--sets: unknown {', '.join(unknown)}; choose from {', '.join(SETS)}")
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    todo = [(n, s) for s in seeds for n in names]
    element_s_of(ap, args)
    grid = "default grid" if args.n_time is None else f"{args.n_time} elements"
    if args.element_s is not None:
        grid += f" (elements of at most {args.element_s:g} s)"
    print(f"case {args.case}, {args.vehicles} vehicle(s), {grid}, {args.n_samples} Sobol' samples; "
          f"option sets {', '.join(f'{n} = {SETS[n]}' for n in names)}; seeds "
          f"{seeds[0]}..{seeds[-1]}", flush=True)
    print(f"{'set':>9} {'seed':>4} {'status':>18} {'T s':>9} {'in-sample':>9} {'validated':>9} "
          f"{'upper':>7} {'met':>5} {'compute s':>9} {'iters':>6}", flush=True)
    t0 = time.perf_counter()
    runs = []
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for rec in pool.map(lambda t: launch(*t, args), todo):
            runs.append(rec)
            print(row(rec), flush=True)
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump({"sets": {n: SETS[n] for n in names}, "runs": runs}, fh, indent=1)
    print(f"\nper set (mean, sd over seeds; {time.perf_counter() - t0:.0f} s wall):")
    print(f"{'set':>9} {'runs':>4} {'met':>4} {'T mean':>9} {'T sd':>7} {'compute mean':>12} "
          f"{'iters mean':>10}")
    for n in names:
        rs = [r for r in runs if r["set"] == n and "error" not in r]
        T, comp, its = (_stat([r[k] for r in rs]) for k in ("mission_time_s", "compute_time_s", "iterations"))
        print(f"{n:>9} {len(rs):>4} {sum(r['met'] for r in rs):>4} {fmt(T[0], '9.2f')} {fmt(T[1], '7.2f')} "
              f"{fmt(comp[0], '12.1f')} {fmt(its[0], '10.0f')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
