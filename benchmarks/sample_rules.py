"""Sample rules of the optimisation compared on the paper's one-vehicle case 1, over seeds.

    .venv/bin/python benchmarks/sample_rules.py [--n-time N | --element-s S] [--n-samples 512] [--seeds 8]
        [--first-seed 0] [--rules sobol,halton,lattice,mc] [--jobs 1] [--json OUT]
    .venv/bin/python benchmarks/sample_rules.py --merge OUT1 OUT2 ...   # tables of saved runs

For every rule (``infmcm.sampling.RULES``: scrambled Sobol', scrambled Halton, the
randomly shifted rank-1 lattice, plain Monte Carlo) and every seed F..F+K-1 (``--first-seed``
F, default 0; ``--seeds`` K, default 8) it runs case 1
of ``scenarios/paper_sand_ripples.py`` with one vehicle, ``build("1", vehicles=1,
n_time=..., n_samples=..., seed=s, rule=r)`` and ``case.run()``: the scenario's defaults
otherwise (``shorten`` with ``tighten`` rounds). Without ``--n-time`` the grid is the
scenario's default (elements of at most ``--element-s`` seconds, default
``mission.ELEMENT_S`` = 40, at least 40 elements); ``--n-samples`` defaults to
the scenario's 512. Each run is its own subprocess
(``--one RULE SEED``, which prints one JSON line), so the runs are independent and
``--jobs 2`` runs two at a time (one per core; the children get one BLAS/OpenMP thread
each unless the environment says otherwise).

What is compared: the optimisation's samples are the rule's ``--n-samples`` points,
randomised by the seed; every plan is validated inside ``SearchMission.solve`` on fresh
scrambled Sobol' samples (8 replicates, at least 20x as many points, a 5x finer time
grid, the vehicle re-simulated), whose seed is derived from the run's seed: the same for
every rule at one seed (a paired comparison) and different across seeds. So the spread
of the validated risk and of the mission time over the seeds is the spread a user gets
from the choice of the rule's randomisation, and that is what the summary reports.

Per run: rule, seed, status, mission time, in-sample risk, validated risk with its upper
95 % bound, whether that bound meets the requested 10 %, compute time, IPOPT iterations,
and the time to the first plan whose validated upper bound is <= 10 %. The meeting
rounds (``result.rounds``: asked risk, T, in-sample risk, validated upper bound,
iterations) are not timed one by one; ``solve`` stops at the first round that meets the
risk, so the time to it is the run's compute time when the risk is met (reported as
such, an upper bound by the last validation's few seconds) and None when it is not.
``first_met_round`` says which round (1 = the first pass) met it.

Per rule: runs, converged runs, mean and standard deviation (ddof=1) over the seeds of
the validated risk and of the mission time (over the runs that have one), how many runs
met the risk, the median compute time of those that did. The final validated risk is
steered towards the requested one by the meeting rounds, so the spread the rule itself
causes shows best in the first pass (every run fits the requested 10 % in sample on the
rule's samples): the per-rule table also gives the mean and sd of the first pass's
validated upper 95 % bound (``first upper``).

Not part of the test run: on the default grid each run takes minutes. A check that it
works end to end (under a minute):

    .venv/bin/python benchmarks/sample_rules.py --seeds 1 --rules sobol,lattice --n-time 4 --n-samples 16
"""

import argparse
import json
import math
import os
import statistics
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from _common import add_element_s, element_s_of, fmt, run_marked  # noqa: E402
SCENARIO = os.path.join(HERE, "..", "scenarios", "paper_sand_ripples.py")
#: the child's result line starts with this (IPOPT may print to stdout as well)
MARK = "SAMPLE_RULES_RESULT "
RISK = 0.10  # the scenario's requested residual risk (checked against the mission's)


def one(rule, seed, n_time, n_samples, vehicles, element_s=None):
    """Run case 1 with ``rule`` and ``seed``; the record of the run."""
    from infmcm.cli import load_scenario, outcome_record

    scenario = load_scenario(SCENARIO)
    options = dict(vehicles=vehicles, n_time=n_time, n_samples=n_samples, seed=seed, rule=rule)
    if element_s is not None:
        options["element_s"] = element_s
    case = scenario.build("1", **options)
    if case.mission.risk != RISK:
        raise SystemExit(f"the scenario asks for risk {case.mission.risk}, this script for {RISK}")
    outcome = case.run(progress=False, log=None)
    rec = outcome_record(SCENARIO, outcome, options)
    ci = rec["risk_validated_ci95"]
    upper = ci[1] if ci else None
    met = bool(upper is not None and upper <= RISK)
    # (asked_risk, T, in_sample, validated_upper, iterations, samples) per round, as solve lists them
    rounds = [dict(zip(("asked_risk", "mission_time_s", "risk_in_sample", "validated_upper"),
                       (v if math.isfinite(v) else None for v in map(float, rd[:4]))),
                   iterations=int(rd[4]), n_samples=int(rd[5])) for rd in outcome.result.rounds]
    first = next((k + 1 for k, rd in enumerate(rounds)
                  if rd["validated_upper"] is not None and rd["validated_upper"] <= RISK), None)
    return {
        "rule": rule, "seed": seed, "sample_rule": rec["sample_rule"],
        "status": rec["solver_status"], "mission_time_s": rec["mission_time_s"],
        "risk_in_sample": rec["risk_in_sample"], "risk_validated": rec["risk_validated"],
        "risk_validated_ci95_upper": upper, "risk_met": met,
        "compute_time_s": rec["compute_time_s"], "iterations": rec["iterations"],
        # rounds are not timed one by one; solve stops at the first that meets the risk
        "time_to_risk_met_s": rec["compute_time_s"] if met else None,
        "first_met_round": first, "rounds": rounds,
        "n_time": rec["n_time"], "n_samples": rec["n_samples"],
        "validation_n_samples": rec["validation_n_samples"],
        "validation_n_time": rec["validation_n_time"],
    }


def launch(rule, seed, args):
    """``one`` in a subprocess; its record, or a record of the failure."""
    cmd = [sys.executable, os.path.abspath(__file__), "--one", rule, str(seed),
           "--n-samples", str(args.n_samples), "--vehicles", str(args.vehicles)]
    if args.n_time is not None:
        cmd += ["--n-time", str(args.n_time)]
    if args.element_s is not None:
        cmd += ["--element-s", repr(args.element_s)]
    t0 = time.perf_counter()
    rec, status, error = run_marked(cmd, MARK)
    wall = time.perf_counter() - t0
    if rec is None:
        return {"rule": rule, "seed": seed, "status": status, "error": error,
                "risk_met": False, "wall_s": wall}
    rec["wall_s"] = wall
    return rec


RUN_HEAD = (f"{'rule':>8} {'seed':>4} {'status':>18} {'T s':>9} {'in-sample':>9} {'validated':>9} "
            f"{'upper':>7} {'met':>5} {'round':>5} {'to met s':>9} {'compute s':>9} {'iters':>6}")


def run_row(r):
    if "error" in r:
        return f"{r['rule']:>8} {r['seed']:>4} {r['status']:>18}  {r['error']}"
    return (f"{r['rule']:>8} {r['seed']:>4} {r['status']:>18} {fmt(r['mission_time_s'], '9.2f')} "
            f"{fmt(r['risk_in_sample'], '9.4f')} {fmt(r['risk_validated'], '9.4f')} "
            f"{fmt(r['risk_validated_ci95_upper'], '7.4f')} {str(r['risk_met']):>5} "
            f"{fmt(r['first_met_round'], '5d')} {fmt(r['time_to_risk_met_s'], '9.1f')} "
            f"{fmt(r['compute_time_s'], '9.1f')} {fmt(r['iterations'], '6d')}")


def _mean_sd(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    mean = statistics.fmean(v) if v else None
    sd = statistics.stdev(v) if len(v) > 1 else None  # ddof=1
    return mean, sd, len(v)


def summary(runs, rules):
    out = []
    for rule in rules:
        rs = [r for r in runs if r["rule"] == rule]
        risk = _mean_sd([r.get("risk_validated") for r in rs])
        tt = _mean_sd([r.get("mission_time_s") for r in rs])
        first = _mean_sd([r["rounds"][0]["validated_upper"] for r in rs if r.get("rounds")])
        met = [r for r in rs if r["risk_met"]]
        out.append({
            "rule": rule, "runs": len(rs), "converged": sum(r.get("status") == "optimal" for r in rs),
            "risk_validated_mean": risk[0], "risk_validated_sd": risk[1], "risk_validated_n": risk[2],
            "risk_in_sample_mean": _mean_sd([r.get("risk_in_sample") for r in rs])[0],
            "first_upper_mean": first[0], "first_upper_sd": first[1],
            "mission_time_mean_s": tt[0], "mission_time_sd_s": tt[1], "mission_time_n": tt[2],
            "risk_met": len(met),
            "median_compute_s_met": statistics.median(r["compute_time_s"] for r in met) if met else None,
        })
    return out


SUM_HEAD = (f"{'rule':>8} {'runs':>4} {'conv':>4} {'validated mean':>14} {'sd':>8} "
            f"{'in-sample mean':>14} {'T mean s':>9} {'T sd s':>8} {'met':>7} {'median s (met)':>14} "
            f"{'first upper':>11} {'sd':>8}")


def sum_row(s):
    return (f"{s['rule']:>8} {s['runs']:>4} {s['converged']:>4} {fmt(s['risk_validated_mean'], '14.4f')} "
            f"{fmt(s['risk_validated_sd'], '8.4f')} {fmt(s['risk_in_sample_mean'], '14.4f')} "
            f"{fmt(s['mission_time_mean_s'], '9.2f')} {fmt(s['mission_time_sd_s'], '8.2f')} "
            f"{str(s['risk_met']) + '/' + str(s['runs']):>7} {fmt(s['median_compute_s_met'], '14.1f')} "
            f"{fmt(s.get('first_upper_mean'), '11.4f')} {fmt(s.get('first_upper_sd'), '8.4f')}")


def _positive(text):
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text} is not a positive integer")
    return v


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-time", type=_positive, default=None,
                    help="finite elements of the time grid (default: the scenario's, elements <= --element-s)")
    add_element_s(ap)
    ap.add_argument("--n-samples", type=_positive, default=512,
                    help="samples of the optimisation (a power of two, for lattice)")
    ap.add_argument("--seeds", type=_positive, default=8, help="seeds 0..K-1 (default 8)")
    ap.add_argument("--rules", default="sobol,halton,lattice,mc", help="comma-separated rule names")
    ap.add_argument("--jobs", type=_positive, default=1, help="runs at a time (default 1)")
    ap.add_argument("--vehicles", type=_positive, default=1)
    ap.add_argument("--json", default=None, help="write the runs and the summary here (after every run)")
    ap.add_argument("--first-seed", type=int, default=0, help="the first seed (default 0)")
    ap.add_argument("--merge", nargs="+", metavar="JSON",
                    help="no runs: print the tables of the runs saved in these --json files "
                         "(same grid and samples; seeds split between them)")
    ap.add_argument("--one", nargs=2, metavar=("RULE", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.merge:
        return merge(args.merge)
    element_s_of(ap, args)

    if args.one:
        rule, seed = args.one[0], int(args.one[1])
        print(MARK + json.dumps(one(rule, seed, args.n_time, args.n_samples, args.vehicles, args.element_s)), flush=True)
        return 0

    from infmcm.errors import InfmcmError
    from infmcm.sampling import RULES, rule_named

    rules = [r.strip() for r in args.rules.split(",") if r.strip()]
    try:
        for r in rules:
            rule_named(r, args.n_samples)  # unknown names, lattice n: before any run
    except InfmcmError as err:
        ap.error(str(err))
    if len(set(rules)) != len(rules):
        ap.error(f"--rules {args.rules}: a rule is named twice")
    if args.json and os.path.dirname(args.json):
        os.makedirs(os.path.dirname(args.json), exist_ok=True)
    # interleaved (all rules at seed 0, then seed 1, ...): a partial benchmark stays balanced
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    todo = [(r, s) for s in seeds for r in rules]
    grid = "default grid" if args.n_time is None else f"{args.n_time} elements"
    if args.element_s is not None:
        grid += f" (elements of at most {args.element_s:g} s)"
    print(f"case 1, {args.vehicles} vehicle(s), {grid}, {args.n_samples} samples; "
          f"rules {', '.join(rules)} (of {', '.join(RULES)}); seeds {seeds[0]}..{seeds[-1]}; "
          f"{len(todo)} runs, {args.jobs} at a time", flush=True)
    print(RUN_HEAD, flush=True)
    runs, lock = [], threading.Lock()
    t0 = time.perf_counter()

    def save():
        if args.json:
            order = sorted(runs, key=lambda r: (rules.index(r["rule"]), r["seed"]))
            data = {"n_time": args.n_time, "element_s": args.element_s,
                    "n_samples": args.n_samples, "vehicles": args.vehicles,
                    "seeds": list(seeds), "rules": rules, "requested_risk": RISK,
                    "runs": order, "summary": summary(order, rules),
                    "complete": len(runs) == len(todo)}
            with open(args.json, "w") as fh:
                json.dump(data, fh, indent=1)

    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(launch, r, s, args) for r, s in todo]
        for fut in as_completed(futures):
            rec = fut.result()
            with lock:
                runs.append(rec)
                print(run_row(rec), flush=True)
                save()
    print(f"\nall runs ({time.perf_counter() - t0:.0f} s wall):")
    tables(runs, rules)
    if args.json:
        print(f"\nwrote {args.json}")
    return 0


def merge(paths):
    """The tables of the runs saved by earlier ``--json`` files (one grid, one sample count)."""
    runs, rules, grids = [], [], set()
    for p in paths:
        with open(p) as fh:
            data = json.load(fh)
        grids.add((data["n_time"], data["n_samples"], data["vehicles"]))
        runs += data["runs"]
        rules += [r for r in data["rules"] if r not in rules]
    if len(grids) != 1:
        raise SystemExit(f"--merge: the files ran different grids {sorted(grids)}; merge runs of one grid")
    seen = set()
    for r in runs:
        if (r["rule"], r["seed"]) in seen:
            raise SystemExit(f"--merge: rule {r['rule']} seed {r['seed']} is in two files")
        seen.add((r["rule"], r["seed"]))
    n_time, n_samples, vehicles = grids.pop()
    grid = "default grid" if n_time is None else f"{n_time} elements"
    print(f"case 1, {vehicles} vehicle(s), {grid}, {n_samples} samples; "
          f"{len(runs)} runs from {', '.join(paths)}")
    tables(runs, rules)
    return 0


def tables(runs, rules):
    runs = sorted(runs, key=lambda r: (rules.index(r["rule"]), r["seed"]))
    print(RUN_HEAD)
    for r in runs:
        print(run_row(r))
    print(f"\nper rule (mean and sd over the seeds, ddof=1; 'met': validated upper 95 % bound "
          f"<= {RISK}):")
    print(SUM_HEAD)
    for s in summary(runs, rules):
        print(sum_row(s))


if __name__ == "__main__":
    sys.exit(main())
