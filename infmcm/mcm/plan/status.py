"""The planner's verdict on its plan: 'optimal', 'feasible' or 'not_met', and why.

* ``optimal``: the plan meets the requested risk R (its validated upper 95 % bound, or
  its in-sample risk when it is not validated), the time search converged (its bracket,
  the longest mission time found to miss R and the shortest found to meet it, is within
  ``PlanOptions.time_tol``), it was not stopped early, and every vehicle finds at least
  ``PlanOptions.fair_share`` x 1 / n of the detections.
* ``feasible``: the plan meets R, but the search did not converge (its budget ran out,
  it was stopped, no miss was found below the plan) or a vehicle contributes too little.
* ``not_met``: no plan meets R.

A plan is never called optimal on the strength of a step count: the bracket is the
evidence that no shorter mission was found to within the tolerance. The tolerance is
relative to the mission time, and the minimum is the planner's: other local optima may
be shorter (``docs/planner.md``).
"""

from __future__ import annotations

#: The statuses, best first.
STATUSES = ("optimal", "feasible", "not_met")
#: How a time search may end and count as converged.
CONVERGED = ("bracketed", "in_band")


def bracket_width(result) -> float | None:
    """The bracket's width over its upper end (None without both ends)."""
    lo, hi = result.bracket_s
    if lo is None or hi is None:
        return None
    return (hi - lo) / hi


def short_status(status, result) -> str:
    """``status`` with the bracket's width, for a figure's title or a table cell."""
    width = bracket_width(result)
    if status not in ("optimal", "feasible") or width is None:
        return status.replace("_", " ")
    return f"{status}, bracket {100 * width:.2f} %"


def judge(result, options) -> tuple[str, str]:
    """(status, reason) of a planner's ``result`` (a MissionResult) under ``options``."""
    mission = result.mission
    R = mission.risk
    val = result.validation
    if not (result.results.success and result.converged):
        return "not_met", "no plan met the requested risk in sample"
    if val is not None and not val.ci95[1] <= R:
        return "not_met", (f"the validated upper bound {val.ci95[1]:.4f} is above the requested "
                           f"risk {R:.4f}")
    why = []
    if result.stopped:
        why.append(f"the search was stopped ({result.stopped.replace('_', ' ')})")
    width = bracket_width(result)
    if result.search_ended not in CONVERGED:
        ended = {"budget": f"the planning's budget of {options.max_iterations} IPOPT iterations ran out",
                 "max_steps": f"the time search ran its max_steps ({options.max_steps})",
                 "halted": None, "tf_bound": "the search reached the longest mission time allowed"}
        text = ended.get(result.search_ended, f"the time search ended ({result.search_ended})")
        if text:
            why.append(text)
        why.append("no shorter mission time was found to miss the risk" if width is None else
                   f"its bracket is {100 * width:.2f} % wide (tolerance {100 * options.time_tol:g} %)")
    fleet = result.fleet
    n = len(mission.vehicles)
    if fleet is not None and n > 1 and options.fair_share > 0:
        least = options.fair_share / n
        for k in fleet.under(options.fair_share):
            why.append(f"vehicle {k + 1} finds {100 * fleet.detection_share[k]:.1f} % of the detections, "
                       f"under {100 * options.fair_share:g} % of an equal share ({100 * least:.1f} %)")
    if why:
        return "feasible", "; ".join(why)
    tail = "" if width is None else f" to {100 * width:.2f} % of the mission time"
    return "optimal", f"the time search bracketed the shortest mission{tail}"


__all__ = ["CONVERGED", "STATUSES", "bracket_width", "judge", "short_status"]
