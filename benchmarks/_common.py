"""Helpers shared by the benchmark scripts that run each case in its own subprocess."""

import json
import math
import os
import subprocess


def one_thread_env():
    """The environment for a child run: one BLAS/OpenMP thread, and one numba thread for
    the measure kernels, unless already set (so that two runs at a time share the two
    cores one each)."""
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.setdefault(var, "1")
    return env


def run_marked(cmd, mark, timeout=None):
    """Run ``cmd`` with :func:`one_thread_env`; the JSON record its last stdout line
    starting with ``mark`` carries, or None and a one-line error (exit status and the
    last lines of its output; "wall limit" when it ran past ``timeout`` seconds and was
    killed)."""
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, env=one_thread_env(), timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, "wall limit", f"killed after {timeout:g} s"
    lines = [ln[len(mark):] for ln in out.stdout.splitlines() if ln.startswith(mark)]
    if out.returncode != 0 or not lines:
        tail = (out.stderr.strip() or out.stdout.strip()).splitlines()[-3:]
        return None, f"error (exit {out.returncode})", " | ".join(tail)
    return json.loads(lines[-1]), None, None


def width(spec):
    """The field width of a format spec such as '9.2f' or '14s' (0 if none)."""
    return int(spec.split(".")[0].rstrip("dfs") or 0)


def fmt(v, spec):
    """``format(v, spec)``, or a dash as wide as the spec for None and non-finite values."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-".rjust(width(spec))
    return format(v, spec)
