"""A/B (or A/B/C...) comparison of planner options over sample seeds, on any scenario case.

    .venv/bin/python benchmarks/planner_options.py SCENARIO [--case 1] [--vehicles 1]
        [--set NAME=FLAGS ...] [--seeds 4] [--first-seed 0] [--jobs 1] [--json OUT]

Each ``--set`` is a name and the ``infmcm run`` planner flags that define it, e.g.
``--set default=`` ``--set tol1pct="--time-tol 0.01"`` ``--set halton="--rule halton"``;
without any, the default options alone. Every (set, seed) pair is one ``infmcm run``
subprocess with ``--seed S --quiet --json``, so the runs are independent; ``--jobs 2``
runs two at a time, each child with one BLAS/OpenMP and one numba thread unless the
environment says otherwise (so that two share the two cores one each). The seed moves
the optimisation's samples and, with them, the validation's seeds: at one seed every set
meets the same fresh samples (a paired comparison).

Per run: set, seed, status, mission time, validated risk and its upper 95 % bound,
compute, IPOPT iterations. Per set: runs, runs whose bound meets the requested risk, the
mean and standard deviation (ddof=1) of the mission time, the mean bound, the median
compute and iterations, and against the first set the mean ratio of mission times and
of compute (per seed, then averaged). Timings from one machine are comparable only
within one call (the machines are shared and noisy): compare the ratios.

A check that it works end to end (about a minute):

    .venv/bin/python benchmarks/planner_options.py scenarios/paper_sand_ripples.py --seeds 1 \\
        --set a="--n-elements 6 --n-samples 16 --max-steps 2" --set b="--n-elements 6 --n-samples 16 --max-steps 3"
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def child_env():
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.setdefault(var, "1")
    return env


def run_one(scenario, case, vehicles, flags, seed):
    """One ``infmcm run``; its JSON record, or a row saying how it failed."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "run.json")
        cmd = [sys.executable, "-m", "infmcm.cli", "run", scenario, "--case", case, "--vehicles",
               str(vehicles), "--seed", str(seed), "--quiet", "--json", out] + flags
        done = subprocess.run(cmd, capture_output=True, text=True, env=child_env(), cwd=ROOT)
        if not os.path.exists(out):
            tail = (done.stderr.strip() or done.stdout.strip()).splitlines()[-2:]
            return {"status": f"error (exit {done.returncode}): {' | '.join(tail)}"}
        with open(out) as fh:
            return json.load(fh)


def _f(v, spec):
    return "-" if v is None else format(v, spec)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--case", default="1")
    ap.add_argument("--vehicles", type=int, default=1)
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=FLAGS")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", default=None, help="write every run's record here")
    args = ap.parse_args(argv)
    sets = []
    for text in args.sets or ["default="]:
        name, sep, flags = text.partition("=")
        if not sep or not name:
            ap.error(f"--set {text!r}: give NAME=FLAGS, e.g. tol1pct='--time-tol 0.01'")
        sets.append((name, shlex.split(flags)))
    if args.seeds < 1 or args.jobs < 1:
        ap.error("--seeds and --jobs must be >= 1")
    jobs = [(name, flags, s) for s in range(args.first_seed, args.first_seed + args.seeds)
            for name, flags in sets]
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        recs = list(pool.map(lambda j: run_one(args.scenario, args.case, args.vehicles, j[1], j[2]), jobs))
    rows = [dict(set=name, seed=s, **rec) for (name, _, s), rec in zip(jobs, recs)]
    print(f"{args.scenario} case {args.case}, {args.vehicles} vehicle(s), seeds "
          f"{args.first_seed}-{args.first_seed + args.seeds - 1}, {args.jobs} at a time")
    print(f"{'set':>12} {'seed':>4} {'status':>18} {'mission s':>10} {'risk %':>7} {'upper %':>7} "
          f"{'compute s':>9} {'its':>5}")
    for r in rows:
        ci = r.get("risk_validated_ci95") or [None, None]
        print(f"{r['set']:>12} {r['seed']:>4} {str(r.get('status'))[:18]:>18} "
              f"{_f(r.get('mission_time_s'), '10.2f')} "
              f"{_f(None if r.get('risk_validated') is None else 100 * r['risk_validated'], '7.2f')} "
              f"{_f(None if ci[1] is None else 100 * ci[1], '7.2f')} {_f(r.get('compute_time_s'), '9.2f')} "
              f"{_f(r.get('iterations'), '5d')}")
    print()
    print(f"{'set':>12} {'runs':>4} {'met':>4} {'mission mean':>12} {'sd':>7} {'upper %':>7} "
          f"{'compute med':>11} {'its med':>7} {'T / first':>9} {'compute / first':>15}")
    by_seed = {(r["set"], r["seed"]): r for r in rows}
    first = sets[0][0]
    for name, _ in sets:
        mine = [r for r in rows if r["set"] == name and r.get("mission_time_s") is not None]
        T = [r["mission_time_s"] for r in mine]
        met = sum(1 for r in mine if r.get("risk_met"))
        up = [100 * r["risk_validated_ci95"][1] for r in mine if r.get("risk_validated_ci95")]
        comp = [r["compute_time_s"] for r in mine]
        its = [r["iterations"] for r in mine]
        pairs = [(r, by_seed.get((first, r["seed"]))) for r in mine]
        pairs = [(a, b) for a, b in pairs if b is not None and b.get("mission_time_s")]
        rt = statistics.mean(a["mission_time_s"] / b["mission_time_s"] for a, b in pairs) if pairs else None
        rc = statistics.mean(a["compute_time_s"] / b["compute_time_s"] for a, b in pairs) if pairs else None
        print(f"{name:>12} {len(mine):>4} {met:>4} {_f(statistics.mean(T) if T else None, '12.2f')} "
              f"{_f(statistics.stdev(T) if len(T) > 1 else None, '7.2f')} "
              f"{_f(statistics.mean(up) if up else None, '7.2f')} "
              f"{_f(statistics.median(comp) if comp else None, '11.2f')} "
              f"{_f(statistics.median(its) if its else None, '7.0f')} {_f(rt, '9.4f')} {_f(rc, '15.4f')}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
