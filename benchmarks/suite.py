"""The planner on the scenario suite (``scenarios/suite.py``): every mission planned with
the default options, beside its lawnmower baseline, as tasks on the sweep engine
(dask.distributed; ``infmcm.sweep``).

    .venv/bin/python benchmarks/suite.py [--cases l_basin,channel,...] [--workers 1] [--flags "..."]
                                         [--out DIR] [--resume] [--scheduler tcp://HOST:PORT]

Per mission: status, mission time, validated risk with its 95 % interval, the gap
between the requested risk and the validated upper bound (points; a large gap is a plan
far safer than asked, i.e. a mission longer than needed), the time bracket's width,
compute, IPOPT iterations, the lawnmower baseline's time and the plan's time over it,
and each vehicle's share of the detections and time outside the area. Each mission is
one task (``infmcm run ... --baseline lawnmower`` in a child process, one thread);
``--workers 2`` runs two at a time on a local cluster, ``--scheduler`` on a running
one. ``--flags`` are planner flags for every run (a quick check: ``--flags
"--n-elements 8 --n-samples 32 --max-steps 2"``). The rows stay in
``DIR/results.parquet`` (``--resume`` runs only the missing ones).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SUITE = os.path.join(ROOT, "scenarios", "suite.py")


def options_of(flags):
    """The PlanOptions that ``infmcm run`` reads from the planner ``flags`` (the same
    flags, made from the options by ``add_arguments``)."""
    from infmcm.mcm.plan.options import add_arguments, from_arguments

    parser = argparse.ArgumentParser(prog="suite.py --flags")
    add_arguments(parser)
    return from_arguments(parser.parse_args(flags))


def _value(row, name):
    v = row.get(name)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    return json.loads(v) if isinstance(v, str) and v[:1] == "[" else v


def pct(v):
    return "-" if v is None else f"{100 * v:.2f}"


def table(rows) -> str:
    head = (f"{'mission':>16} {'status':>9} {'R %':>5} {'mission s':>10} {'risk %':>7} {'95 % CI':>13} "
            f"{'gap pts':>7} {'bracket %':>9} {'compute s':>9} {'its':>5} {'lawnmower s':>11} {'ratio':>6}"
            f"  shares % / outside s")
    lines = [head]
    for r in rows:
        get = lambda k: _value(r, k)
        R, low, high = get("requested_risk"), get("risk_validated_low"), get("risk_validated_high")
        gap = None if R is None or high is None else 100 * (R - high)
        lo, hi = get("time_bracket_s") or (None, None)
        width = None if lo is None or hi is None else 100 * (hi - lo) / hi
        status = get("status") or r.get("task_status")  # the planner's, where the run wrote its record
        shares = " ".join(pct(v) for v in get("vehicles_detection_share") or [])
        outside = " ".join(f"{v:.0f}" for v in get("vehicles_time_outside_s") or [])
        mt, comp, lm, ratio, its = (get(k) for k in ("mission_time_s", "compute_time_s", "baseline_mission_time_s",
                                                     "mission_time_ratio_to_baseline", "iterations"))
        num = lambda v, w, d: "-".rjust(w) if v is None else f"{v:{w}.{d}f}"
        lines.append(
            f"{r['case']:>16} {str(status)[:9]:>9} {pct(R):>5} {num(mt, 10, 2)} {pct(get('risk_validated')):>7} "
            f"{pct(low) + '-' + pct(high):>13} {num(gap, 7, 2)} {num(width, 9, 2)} {num(comp, 9, 1)} "
            f"{'-' if its is None else int(its):>5} {num(lm, 11, 2)} {num(ratio, 6, 3)}  {shares} / {outside}")
    return "\n".join(lines)


def main(argv=None):
    sys.path.insert(0, os.path.join(ROOT, "scenarios"))
    import suite

    from infmcm.sweep.driver import run_tasks
    from infmcm.sweep.tasks import Task

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(suite.CASES))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--flags", default="")
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "suite"))
    ap.add_argument("--resume", action="store_true")
    args = ap.parse_args(argv)
    cases = args.cases.split(",")
    unknown = [c for c in cases if c not in suite.CASES]
    if unknown:
        ap.error(f"unknown cases {unknown}; the suite's: {', '.join(suite.CASES)}")
    options = options_of(shlex.split(args.flags)).to_dict()
    tasks = [Task(SUITE, c, None, None, options, baseline="lawnmower") for c in cases]
    df = run_tasks(tasks, args.out, resume=args.resume, scheduler=args.scheduler,
                   workers=None if args.scheduler else args.workers)
    print(table(df.to_dict("records")))
    print(f"\nrows: {os.path.join(args.out, 'results.parquet')}")


if __name__ == "__main__":
    main()
