"""The two ways of meeting the requested risk on fresh samples, compared on the paper's cases.

    .venv/bin/python benchmarks/meet_strategies.py [--cases 1,3] [--vehicles 1,2]
        [--meet tighten,relax] [--out DIR] [--jobs 1] [--n-time N --n-samples M] [--element-s S]

For every case x vehicles x meet it runs

    infmcm run scenarios/paper_sand_ripples.py --case C --vehicles V --meet M --json DIR/...

(the scenario's defaults otherwise: the default grid, 512 scrambled Sobol' samples,
``shorten``), each in its own process with one BLAS and one numba thread unless the
environment says otherwise, and prints one row per run from its JSON: final mission time, in-sample
risk, validated risk with its 95 % interval, whether the upper bound meets the
requested risk, the meeting rounds (asked risk / mission time / upper bound of each),
compute time and IPOPT iterations. ``tighten`` asks the next pass for the requested risk
minus the measured gap (doubling the samples or refining the grid, whichever part of
the gap is larger); ``relax`` (the follow-up paper's relaxation) optimises on the
search area enlarged by 5 % more each round. A JSON already in DIR is read, not run
again, so an interrupted benchmark resumes. Not part of the test run: case 1 takes
minutes, case 3 most of an hour. A check that it works (a minute; coarse grid):

    .venv/bin/python benchmarks/meet_strategies.py --cases 1 --n-time 6 --n-samples 32 --out /tmp/meet
"""

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from _common import add_element_s, element_s_of, one_thread_env  # noqa: E402
SCENARIO = os.path.join(HERE, "..", "scenarios", "paper_sand_ripples.py")


def run(case, vehicles, meet, out, grid=()):
    tag = "".join(f"-{k.strip('-')}{v}" for k, v in zip(grid[::2], grid[1::2]))
    path = os.path.join(out, f"case{case}-v{vehicles}-{meet}{tag}.json")
    if not os.path.exists(path):
        cmd = [sys.executable, "-m", "infmcm.cli", "run", SCENARIO, "--case", case,
               "--vehicles", str(vehicles), "--meet", meet, "--quiet", "--json", path, *grid]
        proc = subprocess.run(cmd, capture_output=True, text=True, env=one_thread_env())
        if not os.path.exists(path):
            tail = (proc.stderr.strip() or proc.stdout.strip()).splitlines()[-2:]
            return {"case": case, "vehicles": vehicles, "meet": meet,
                    "error": f"exit {proc.returncode}: {' | '.join(tail)}"}
    with open(path) as fh:
        rec = json.load(fh)
    rec["meet"] = meet
    return rec


def row(r):
    head = f"{r['case']:>4} {r['vehicles']:>2} {r['meet']:>8}"
    if "error" in r:
        return f"{head}  {r['error']}"
    lo, hi = r["risk_validated_ci95"]
    rounds = " -> ".join(f"{rd['asked_risk']:.4f}/{rd['mission_time_s']:.0f}s/{rd['validated_upper']:.4f}"
                         for rd in r.get("meet_rounds") or [])
    return (f"{head} {r['solver_status']:>16} {r['mission_time_s']:9.2f} {r['risk_in_sample']:9.4f} "
            f"{r['risk_validated']:9.4f} ({lo:.4f}-{hi:.4f}) {str(hi <= r['requested_risk']):>5} "
            f"{r['compute_time_s']:9.1f} {r['iterations']:6d}  {rounds}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="1,3")
    ap.add_argument("--vehicles", default="1")
    ap.add_argument("--meet", default="tighten,relax")
    ap.add_argument("--out", default="results/meet_strategies")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--n-time", type=int, default=None, help="default: the scenario's grid")
    ap.add_argument("--n-samples", type=int, default=None, help="default: the scenario's 512")
    add_element_s(ap)  # passed on as infmcm run --element-s
    args = ap.parse_args(argv)
    element_s_of(ap, args)
    grid = []
    for flag, v in (("--n-time", args.n_time), ("--n-samples", args.n_samples), ("--element-s", args.element_s)):
        if v is not None:
            grid += [flag, str(v)]
    meets = args.meet.split(",")
    bad = [m for m in meets if m not in ("tighten", "relax")]
    if bad:
        ap.error(f"--meet: {', '.join(bad)}; choose tighten and/or relax")
    os.makedirs(args.out, exist_ok=True)
    todo = [(c, int(v), m) for c in args.cases.split(",") for v in args.vehicles.split(",") for m in meets]
    print(f"{'case':>4} {'V':>2} {'meet':>8} {'status':>16} {'T s':>9} {'in-sample':>9} "
          f"{'validated (95 % CI)':>27} {'met':>5} {'compute s':>9} {'iters':>6}  "
          f"rounds (asked / T / upper)", flush=True)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for rec in pool.map(lambda t: run(*t, args.out, tuple(grid)), todo):
            print(row(rec), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
