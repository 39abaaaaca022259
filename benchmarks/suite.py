"""The planner on the scenario suite (``scenarios/suite.py``): every mission planned with
the default options through ``infmcm run``, beside its lawnmower baseline.

    .venv/bin/python benchmarks/suite.py [--cases l_basin,channel,...] [--jobs 1] [--flags "..."] [--json OUT]

Per mission: status, mission time, validated risk with its 95 % interval, the gap
between the requested risk and the validated upper bound (points; a large gap is a plan
far safer than asked, i.e. a mission longer than needed), compute, IPOPT iterations,
the lawnmower baseline's time and the plan's time over it, and each vehicle's share of
the detections and time outside the area. Each mission is its own subprocess, with one
BLAS/OpenMP and one numba thread unless the environment says otherwise; ``--jobs 2``
runs two at a time. ``--flags`` are planner flags for every run (a quick check:
``--flags "--n-elements 8 --n-samples 32 --max-steps 2"``).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SUITE = os.path.join(ROOT, "scenarios", "suite.py")


def run(case, flags):
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.setdefault(var, "1")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "r.json")
        cmd = [sys.executable, "-m", "infmcm.cli", "run", SUITE, "--case", case, "--quiet",
               "--baseline", "lawnmower", "--json", out] + flags
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
        if not os.path.exists(out):
            tail = (done.stderr.strip() or done.stdout.strip()).splitlines()[-1:]
            return {"case": case, "status": f"error (exit {done.returncode}): {' '.join(tail)}"}
        with open(out) as fh:
            return json.load(fh)


def pct(v):
    return "-" if v is None else f"{100 * v:.2f}"


def main(argv=None):
    sys.path.insert(0, os.path.join(ROOT, "scenarios"))
    import suite

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(suite.CASES))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--flags", default="")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    cases = args.cases.split(",")
    unknown = [c for c in cases if c not in suite.CASES]
    if unknown:
        ap.error(f"unknown cases {unknown}; the suite's: {', '.join(suite.CASES)}")
    flags = shlex.split(args.flags)
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        recs = list(pool.map(lambda c: run(c, flags), cases))
    print(f"{'mission':>16} {'status':>18} {'R %':>5} {'mission s':>10} {'risk %':>7} {'95 % CI':>13} "
          f"{'gap pts':>7} {'compute s':>9} {'its':>5} {'lawnmower s':>11} {'ratio':>6}  shares / outside s")
    for r in recs:
        ci = r.get("risk_validated_ci95") or [None, None]
        R = r.get("requested_risk")
        gap = None if R is None or ci[1] is None else 100 * (R - ci[1])
        shares = " ".join(pct(v) for v in r.get("vehicles_detection_share") or [])
        outside = " ".join(f"{v:.0f}" for v in r.get("vehicles_time_outside_s") or [])
        mt, comp, lm, ratio = (r.get(k) for k in ("mission_time_s", "compute_time_s", "baseline_mission_time_s",
                                                  "mission_time_ratio_to_baseline"))
        print(f"{r['case']:>16} {str(r.get('status'))[:18]:>18} {pct(R):>5} "
              f"{'-' if mt is None else f'{mt:10.2f}':>10} {pct(r.get('risk_validated')):>7} "
              f"{pct(ci[0]) + '-' + pct(ci[1]):>13} {'-' if gap is None else f'{gap:7.2f}':>7} "
              f"{'-' if comp is None else f'{comp:9.1f}':>9} {r.get('iterations', '-'):>5} "
              f"{'-' if lm is None else f'{lm:11.2f}':>11} {'-' if ratio is None else f'{ratio:6.3f}':>6}  "
              f"{shares} / {outside}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(recs, fh, indent=1)


if __name__ == "__main__":
    main()
