"""Cost of the pandemic example (examples/pandemic.py) against its number of samples, both paths.

    .venv/bin/python benchmarks/sample_scaling.py [--samples 6,12,24,48,96,192] [--nfe 50]
        [--paths structured,default] [--default-time-limit 120] [--wall-limit 900] [--seed 42]
        [--sample-threads 1] [--json OUT]

For every sample count S and both solve paths, ``solve(linear_solver=...)``: "structured"
(one sample transcribed, infmcm's interior point with a Schur complement over the
samples, docs/structured-solve.md) and "default" (the whole transcription, IPOPT with
MUMPS), on 50 Radau elements x 3 points, u piecewise constant, MonteCarlo(S, seed). Each
run is its own subprocess with one BLAS thread (``--one PATH S`` prints one JSON line).
The default path's iterations stop after ``--default-time-limit`` seconds (status
time_limit; its per-iteration time is still measured). IPOPT checks that limit only
between iterations, and one iteration of the default path at 96 samples takes minutes,
so every run is also killed after ``--wall-limit`` seconds (default 900; status
"wall limit", no times). ``--sample-threads N`` runs the structured path with its samples
in N groups, each on a thread (``options={"sample_threads": N}``).

Per run: status, objective, iterations, seconds per iteration (all iterations, and the
first 15), transcription, set-up (IPOPT's before its first iteration; the structured
path's blocks and patterns), iterations' seconds, total (wall, the whole ``solve`` call),
and for the structured path its split: factorisations, back-solves, function
evaluations. Then, per path, the per-iteration time over S relative to the smallest S:
linear scaling makes that ratio S / S_min; the goal is within 2.5x of it.
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt, run_marked  # noqa: E402

MARK = "SAMPLE_SCALING "
HERE = os.path.dirname(os.path.abspath(__file__))


def one(path, n, nfe, seed, limit, threads=1):
    sys.path.insert(0, os.path.join(HERE, "..", "examples"))
    import infmcm as im
    from pandemic import pandemic_model

    m = pandemic_model()
    t0 = time.perf_counter()
    res = m.solve(time=im.Collocation(nfe=nfe, ncp=3), samples=im.MonteCarlo(n, seed=seed),
                  linear_solver=path, progress=False, check=False,
                  time_limit=(limit if path == "default" else None),
                  options=({"sample_threads": threads} if path == "structured" and threads > 1 else None))
    wall = time.perf_counter() - t0
    s = res.seconds
    it = max(res.iterations, 1)
    log = res.log.seconds
    k = min(15, len(log) - 1)
    first15 = (log[k] - log[0]) / k if k > 0 else float("nan")
    rec = {
        "path": path, "samples": n, "status": res.status.value, "objective": res.objective,
        "iterations": res.iterations, "per_iter_s": s["ipopt_iterations"] / it, "first15_s": first15,
        "transcribe_s": s["transcribe"],
        "setup_s": s.get("structured.setup", s.get("ipopt_setup", float("nan"))),
        "iterations_s": s["ipopt_iterations"], "total_s": wall,
        "factorise_s": s.get("structured.factorise"), "backsolve_s": s.get("structured.backsolve"),
        "evaluate_s": s.get("structured.evaluate"), "factorisations": s.get("structured.factorisations"),
    }
    print(MARK + json.dumps(rec), flush=True)


COLS = [("path", "10s"), ("samples", "7d"), ("status", "12s"), ("objective", "12.6f"),
        ("iterations", "5d"), ("per_iter_s", "8.4f"), ("first15_s", "8.4f"), ("transcribe_s", "7.2f"),
        ("setup_s", "7.2f"), ("iterations_s", "8.2f"), ("total_s", "8.2f"), ("factorise_s", "7.2f"),
        ("backsolve_s", "7.2f"), ("evaluate_s", "7.2f")]


def table(rows):
    head = "| " + " | ".join(c for c, _ in COLS) + " |"
    lines = [head, "|" + "---|" * len(COLS)]
    for r in rows:
        lines.append("| " + " | ".join(fmt(r.get(c), f).strip() for c, f in COLS) + " |")
    out = "\n".join(lines)
    for path in sorted({r["path"] for r in rows}):
        rs = sorted((r for r in rows if r["path"] == path and r.get("per_iter_s")), key=lambda r: r["samples"])
        if len(rs) < 2:
            continue
        base = rs[0]
        parts = []
        for r in rs:
            ratio = r["per_iter_s"] / base["per_iter_s"]
            lin = r["samples"] / base["samples"]
            parts.append(f"{r['samples']}: x{ratio:.2f} (linear x{lin:.0f}, {ratio / lin:.2f} of linear)")
        out += f"\n\n{path}: per-iteration time relative to {base['samples']} samples: " + "; ".join(parts)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", default="6,12,24,48,96,192")
    ap.add_argument("--nfe", type=int, default=50)
    ap.add_argument("--paths", default="structured,default")
    ap.add_argument("--default-time-limit", type=float, default=120.0)
    ap.add_argument("--wall-limit", type=float, default=900.0,
                    help="seconds after which a run (any path) is killed and recorded as 'wall limit'")
    ap.add_argument("--seed", type=int, default=42)
    ap.add_argument("--json", default=None)
    ap.add_argument("--sample-threads", type=int, default=1,
                    help="the structured path's sample_threads (groups of samples on threads of their own)")
    ap.add_argument("--one", nargs=2, metavar=("PATH", "SAMPLES"))
    args = ap.parse_args()
    if args.one:
        return one(args.one[0], int(args.one[1]), args.nfe, args.seed, args.default_time_limit,
                   args.sample_threads)
    rows = []
    for n in [int(x) for x in args.samples.split(",")]:
        for path in args.paths.split(","):
            cmd = [sys.executable, os.path.abspath(__file__), "--one", path, str(n), "--nfe", str(args.nfe),
                   "--seed", str(args.seed), "--default-time-limit", str(args.default_time_limit),
                   "--sample-threads", str(args.sample_threads)]
            rec, err, tail = run_marked(cmd, MARK, timeout=args.wall_limit)
            if rec is None:
                rec = {"path": path, "samples": n, "status": err}
                print(f"{path} {n}: {err}: {tail}", file=sys.stderr)
            rows.append(rec)
            print(json.dumps(rec), flush=True)
            if args.json:
                with open(args.json, "w") as fh:
                    json.dump(rows, fh, indent=1)
    print()
    print(table(rows))


if __name__ == "__main__":
    main()
