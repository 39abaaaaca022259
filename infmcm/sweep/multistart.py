"""Multi-start: K planning runs of one case from starts that differ in their own right,
the shortest plan that meets the risk on fresh samples kept.

Start k (k = 0 .. K-1) takes the sample seed ``seed + k``, the spiral's sense of turning
``+1`` for even k and ``-1`` for odd k, and the spiral rotated by (k // 2) x 90 degrees
about each vehicle's start (``PlanOptions.spiral_turn``, ``spiral_phase_rad``): start 0
is the single default run. The starts run as tasks on the engine (:mod:`.driver`); the
kept plan is the one of shortest mission time among the finished starts whose validated
upper 95 % bound is at most the requested risk. Spirals centred elsewhere than the
vehicle's start (a transit first) are not among the variants.
"""

from __future__ import annotations

import math

import pandas as pd

from ..errors import InfmcmError
from .analysis import meets, planned
from .tasks import Task

#: The rotation between successive pairs of starts, radians.
PHASE_STEP_RAD = math.pi / 2


def start_variant(k: int, options):
    """The options of start ``k`` from ``options`` (a PlanOptions)."""
    return options.replace(seed=options.seed + k, spiral_turn=1 if k % 2 == 0 else -1,
                           spiral_phase_rad=((k // 2) * PHASE_STEP_RAD) % (2 * math.pi))


def start_tasks(scenario, case, vehicles, risk, options, starts: int) -> list[Task]:
    """The ``starts`` tasks of one case's multi-start."""
    if not (isinstance(starts, int) and starts >= 1):
        raise InfmcmError(f"--starts {starts!r}: give a whole number of starts >= 1")
    return [Task(scenario, str(case), vehicles, risk, start_variant(k, options).to_dict(), start=k)
            for k in range(starts)]


def best_start(df: pd.DataFrame):
    """The kept start's row: the shortest mission among the finished starts whose
    validated upper bound meets the requested risk; None when none does."""
    good = planned(df)
    good = good[meets(good)]
    if good.empty:
        return None
    return good.sort_values(["mission_time_s", "start"]).iloc[0]


def format_starts(df: pd.DataFrame, best=None) -> str:
    """One line per start: seed, spiral, status, mission time, validated risk, compute."""
    pct = lambda v: "-" if v is None or pd.isna(v) else f"{100 * v:.2f} %"
    sec = lambda v: "-" if v is None or pd.isna(v) else f"{v:.2f} s"
    head = (f"  {'start':>5}  {'seed':>4}  {'turn':>4}  {'phase':>6}  {'status':<10}  {'mission time':>12}  "
            f"{'validated':>9}  {'upper 95 %':>10}  {'compute':>9}")
    lines = [head]
    for _, r in df.sort_values("start").iterrows():
        mark = " *" if best is not None and r["key"] == best["key"] else ""
        status = r.get("status") if r["task_status"] == "done" and isinstance(r.get("status"), str) \
            else r["task_status"]
        lines.append(f"  {int(r['start']):>5}  {int(r['seed']):>4}  {int(r['spiral_turn']):>+4d}  "
                     f"{math.degrees(r['spiral_phase_rad']):5.0f}d  {status:<10}  "
                     f"{sec(r.get('mission_time_s')):>12}  {pct(r.get('risk_validated')):>9}  "
                     f"{pct(r.get('risk_validated_high')):>10}  {sec(r.get('compute_time_s')):>9}{mark}")
    return "\n".join(lines)


__all__ = ["PHASE_STEP_RAD", "best_start", "format_starts", "start_tasks", "start_variant"]
