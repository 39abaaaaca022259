"""One task, run: ``infmcm run`` in a child process, under a wall-clock limit, as a row.

The row is the run's JSON record (the fields of ``infmcm run --json``; the 95 % interval
as ``risk_validated_low`` / ``risk_validated_high``, nested values as JSON text) with
the task's own fields: ``key``, ``task_status``, ``message``, ``worker``, ``wall_s``,
``task_dir`` and the inputs (``scenario_path``, ``seed``, ``start``, the start variant).
``task_status`` is

* ``done``: the case was planned (or evaluated), the run's exit status 0 (optimal) or 3
  (feasible; the row's ``status`` says which);
* ``failed``: a solve or the mission-time search failed (exit status 1): the row holds
  the failed run's record and the message;
* ``error``: bad input or a crash (no record; the message says what);
* ``time_limit``: the run passed the task's wall-clock limit and was stopped.

The tracks, tables and figures go to ``OUT/tasks/KEY/`` (written under a temporary name,
renamed when the run ends), with the run's log.
"""

from __future__ import annotations

import dataclasses
import glob
import json
import os
import shutil
import socket
import subprocess
import sys
import time

from ..cli import EXIT_FEASIBLE
from ..mcm.plan.options import PlanOptions
from .tasks import Task

#: One core per task: a worker runs one task at a time on one thread.
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}
#: Task statuses (see the module docstring).
STATUSES = ("done", "failed", "error", "time_limit")


def flag_text(value) -> str:
    """A PlanOptions value as its command-line text (what ``from_arguments`` reads back)."""
    if value is None:
        return "none"
    if isinstance(value, (list, tuple)):
        return ",".join(map(str, value))
    if isinstance(value, dict):
        return ",".join(f"{k}={v}" for k, v in value.items())
    return str(value)


def run_arguments(task: Task, out_dir: str) -> list[str]:
    """The ``infmcm run`` arguments of ``task`` (options that differ from the defaults)."""
    args = ["run", os.path.abspath(task.scenario), "--case", task.case, "--out", out_dir,
            "--json", os.path.join(out_dir, "run.json")]
    if task.vehicles is not None:
        args += ["--vehicles", str(task.vehicles)]
    if task.risk is not None:
        args += ["--risk", repr(task.risk)]
    if task.baseline is not None:
        args += ["--baseline", task.baseline]
    default = PlanOptions().to_dict()
    for f in dataclasses.fields(PlanOptions):
        value = task.options[f.name]
        if value == default[f.name]:
            continue
        if isinstance(value, bool):
            if value:  # no boolean option defaults to False: --no-x is the only flag
                raise ValueError(f"PlanOptions.{f.name} = True has no flag")
            args.append("--no-" + f.name.replace("_", "-"))
        else:
            args += ["--" + f.name.replace("_", "-"), flag_text(value)]
    return args


def worker_name() -> str:
    """The dask worker running this task, else host:pid."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def flatten(record: dict) -> dict:
    """A run record as flat table columns: the interval as two numbers, nested values as
    JSON text."""
    out = {}
    for name, value in record.items():
        if name == "risk_validated_ci95":
            low, high = value if value else (None, None)
            out["risk_validated_low"], out["risk_validated_high"] = low, high
        elif isinstance(value, (dict, list)):
            out[name] = json.dumps(value, sort_keys=True)
        else:
            out[name] = value
    return out


def run_task(task: Task, out_root: str, time_limit_s: float | None = None) -> dict:
    """Run ``task`` in a child process (``python -m infmcm.sweep.child``), at most
    ``time_limit_s`` seconds of wall clock (None: no limit); its row."""
    key = task.key
    final = os.path.join(out_root, "tasks", key)
    partial = f"{final}.partial-{os.getpid()}"
    shutil.rmtree(partial, ignore_errors=True)
    os.makedirs(partial)
    env = {**os.environ, **{k: v for k, v in ONE_THREAD.items() if k not in os.environ}}
    cmd = [sys.executable, "-m", "infmcm.sweep.child", str(os.getpid()), *run_arguments(task, partial)]
    t0 = time.perf_counter()
    with open(os.path.join(partial, "log.txt"), "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                stdin=subprocess.DEVNULL)
        try:
            code = proc.wait(timeout=time_limit_s)
            timed_out = False
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
            timed_out = True
    wall = time.perf_counter() - t0
    record = None
    path = os.path.join(partial, "run.json")
    if not timed_out and os.path.exists(path):
        with open(path) as fh:
            record = json.load(fh)
    if timed_out:
        status, message = "time_limit", f"stopped at the task's wall-clock limit of {time_limit_s:g} s"
    elif code in (0, EXIT_FEASIBLE) and record is not None:
        status, message = "done", ""
    elif code == 1 and record is not None:
        status, message = "failed", _last_message(partial)
    else:
        status, message = "error", _last_message(partial) or f"the run ended with exit status {code}"
    if record is not None and record.get("options") != task.options:
        status, message = "error", "the run's options differ from the task's (a flag did not reach it)"
    shutil.rmtree(final, ignore_errors=True)
    os.replace(partial, final)
    for stale in glob.glob(glob.escape(final) + ".partial-*"):  # a dead worker's attempt
        shutil.rmtree(stale, ignore_errors=True)
    row = {"key": key, "task_status": status, "message": message, "worker": worker_name(),
           "wall_s": wall, "task_dir": final, "scenario_path": os.path.abspath(task.scenario),
           "case": task.case, "vehicles": task.vehicles, "requested_risk": task.risk,
           "seed": task.options["seed"], "start": task.start,
           "spiral_turn": task.options["spiral_turn"],
           "spiral_phase_rad": task.options["spiral_phase_rad"]}
    if record is not None:
        row.update(flatten(record))
    return row


def _last_message(folder) -> str:
    """The run's own error lines (``infmcm: ...``), else its log's last line."""
    try:
        with open(os.path.join(folder, "log.txt")) as fh:
            lines = [s.rstrip() for s in fh if s.strip()]
    except OSError:
        return ""
    ours = [s for s in lines if s.startswith("infmcm:")]
    return " ".join(ours) if ours else (lines[-1] if lines else "")


__all__ = ["ONE_THREAD", "STATUSES", "flag_text", "flatten", "run_arguments", "run_task", "worker_name"]
