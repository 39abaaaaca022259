"""The minimum-time search of one pass: a :class:`Strategy` turns fixed-time solves
(minimise the risk at mission time T) into the shortest plan that meets the risk.

The protocol: ``Strategy.search(ctx, warm_start, plans, first_tf, retarget)`` runs its
fixed-time solves through ``ctx.solve_at`` (:class:`~.context.PassContext`) and returns
a :class:`SearchOutcome`. ``warm_start`` is an earlier MissionResult or solver Results
(or None); ``plans`` (T, track) are the accepted plans of earlier passes; ``first_tf``
the first mission time; ``retarget`` a :class:`~.checks.RetargetCheck` or None.
A new strategy is a class with that method, registered in :data:`STRATEGY_CLASSES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..result import MissionResult
from .checks import abandon_rule, secant_time
from .cuts import cut_time


#: How far one step of the 'shorten' search may shorten the best plan (relative).
LONGEST_STEP = 0.25
#: How far a secant step may shorten it (relative): the risk of the plans that local
#: searches find is not smooth in T, so a long extrapolation tends to miss.
SECANT_STEP = 0.05
#: Inside a bracket, a cut within this fraction of the bracket's width above the miss
#: gives way to halving the bracket.
NEAR_MISS = 0.2


@dataclass
class SearchOutcome:
    """A pass's search: the (model, results) of the plan it keeps, whether it reached the
    risk (``met``), the (T, track) of every plan it accepted, the ``bracket`` (longest
    mission time found to miss the risk or None, shortest found to meet it or None), and
    why it ended (``ended``): 'bracketed' (the two ends within ``time_tol``: converged),
    'budget' (``max_iterations`` spent), 'max_steps', 'halted', 'tf_bound' (the longest
    allowed time misses the risk) or 'in_band' (time_search's risk band)."""

    model: object
    results: object
    met: bool
    found: list = field(default_factory=list)
    bracket: tuple = (None, None)
    ended: str = "max_steps"


class Strategy(Protocol):
    name: str

    def search(self, ctx, warm_start, plans, first_tf, retarget) -> SearchOutcome: ...


def _stop_before_solve(ctx, step):
    """Why the search must not start another solve, or None."""
    o = ctx.options
    if step > 0 and ctx.halted():
        return "halted"
    if o.max_steps is not None and step >= o.max_steps:
        return "max_steps"
    if ctx.budget_left() <= 0:
        return "budget"
    return None


def _search_step(ctx, step, tf, guess, warm, label, stop=None, from_cut=False):
    """The next step of a search after ``step`` solves: (why the search ends or None,
    the step's (T, model, results, in-sample risk) or None). No solve starts past the
    budget, ``max_steps`` or a halt; otherwise the fixed-time solve at ``tf`` within the
    mission's tf_bounds (``from_cut``: ``guess`` is an accepted plan cut at ``tf``), which
    ends the search ('halted') when a halt cut it short."""
    ended = _stop_before_solve(ctx, step)
    if ended:
        return ended, None
    tf = float(np.clip(tf, *ctx.mission.tf_bounds))
    model, res, R = ctx.solve_at(tf, guess, warm, label, stop=stop, from_cut=from_cut)
    return ("halted" if ctx.halted() else None), (tf, model, res, R)


class Shorten:
    """A bracketing search on the mission time T, each step a fixed-time solve
    (min risk at T) started from the best plan so far cut at T.

    Before a first plan meets the requested risk R the time grows by the exponential
    model risk = exp(-c T) (by 1.1-1.5 x), from the warm start's track or the spiral laid
    for it; every time that misses is the bracket's lower end. Once a plan meets R (the
    bracket's upper end, the best plan), the next time is where that plan's own
    in-sample risk reaches (1 - band/2) x the asked risk (a cut: the plan stopped there
    is a plan for the shorter time, same dynamics up to the cut), at most
    :data:`LONGEST_STEP` shorter; when the cut gains under ``time_tol``, the secant of
    the last two accepted plans' (T, log risk), at most :data:`SECANT_STEP` shorter (a
    re-optimised plan is safer than its cut, so cuts alone creep). A time that misses,
    re-optimised from the best plan, becomes the lower end; inside the bracket the next
    time is the cut, or halfway to the miss when the cut falls within
    :data:`NEAR_MISS` of the bracket above it. Every step
    shortens the best plan by at least ``time_tol`` (a probe exactly ``time_tol``
    shorter where it would gain less): the search ends when the bracket is within
    ``time_tol`` (``ended`` 'bracketed', the minimum time found to that tolerance),
    when the budget (``max_iterations``, ``max_steps``) is spent, or when halted.

    ``plans`` of earlier passes: the shortest whose in-sample risk here reaches the
    target is cut there and starts the search; should its re-optimisation miss R, that
    plan is cut half as far, once, before the time grows. With a ``retarget`` check a
    plan it validates is accepted on its fresh-sample bound, and the asked in-sample
    risk follows the measured gap. With ``abandon`` a cut plan's re-optimisation that
    has lost it is stopped early: a miss of unknown risk (the bracket is halved)."""

    name = "shorten"

    def search(self, ctx, warm_start, plans, first_tf, retarget) -> SearchOutcome:
        mission, o, log, history = ctx.mission, ctx.options, ctx.log, ctx.history
        risk_band, tol = o.risk_band, o.time_tol
        asked = mission.risk
        target = asked * (1.0 - risk_band / 2)
        pts = ctx.samples.samples(mission.area.distribution())
        if isinstance(warm_start, MissionResult):
            tf, guess, start = warm_start.mission_time_s, warm_start.track, None
        else:
            tf, guess, start = first_tf, None, warm_start
        base_guess = guess
        cuts = [(cut_time(mission, tr, target, pts), T, tr) for T, tr in plans]
        cuts = [c for c in cuts if c[0] < c[1]]  # the target is reached before the end
        origin = None  # (T, track) of the earlier plan the search starts from
        from_cut = False  # guess is an accepted plan cut where it reaches the target
        if cuts:
            cut, T_o, tr = min(cuts, key=lambda c: c[0])
            tf, guess, start, origin = cut, tr.truncated(cut), None, (T_o, tr)
            from_cut = True
            if log:
                log(f"  shorten: starting from an earlier plan cut at T = {cut:.2f} s")
        found = []
        accepted = []  # (T, in-sample risk) of this pass's accepted plans
        best = None  # (model, results, T, track, in-sample risk): the shortest accepted plan
        # (T, in-sample risk or NaN, the accepted plan it started from (-1: none)): the
        # longest time found to miss, below the best plan's
        lo = None
        ended, step, how = None, 0, None
        while True:
            stop = abandon_rule(o.abandon, asked) if (o.abandon is not None and from_cut) else None
            label = f"shorten step {step + 1}" + (f" ({how})" if how else "")
            ended, got = _search_step(ctx, step, tf, guess, start, label, stop, from_cut)
            if got is not None:
                step += 1
                tf, model, res, R = got
            if ended:
                break  # a halted solve's point is no plan
            if log and stop is not None and "stop rule" in str(getattr(res, "message", "")):
                log(f"  shorten: {res.message}")
            start = None
            ok = res.success and np.isfinite(R) and R <= asked
            track = None
            if retarget is not None and res.success and np.isfinite(R):
                track = mission.track_from(res, model)
                got = retarget(track, R, res, asked)
                if got is not None:
                    # validated: met on fresh samples is the test, and the ask follows the gap
                    ev, asked_now, ok = got
                    if log:
                        log(f"  shorten: T = {tf:.2f} s validated at {ev.ci95[1]:.4f} (upper bound; "
                            f"{'meets' if ok else 'misses'} the risk) for {R:.4f} in sample; "
                            f"asking {asked_now:.4f} in sample from here")
                    asked = asked_now
                    target = asked * (1.0 - risk_band / 2)
            if not ok and best is None and origin is not None:
                # the re-optimised cut of an earlier plan missed R: cut that plan half as
                # far, once, before growing the time from the plan laid for it
                T_o, tr = origin
                origin = None
                tf = T_o - 0.5 * (T_o - tf)
                guess, from_cut, how = tr.truncated(tf), True, "the earlier plan cut half as far"
                if log:
                    log(f"  shorten: the re-optimised cut missed the risk ({R:.4f}); the earlier "
                        f"plan cut half as far, at T = {tf:.2f} s")
                continue
            r_miss = R if (res.success and np.isfinite(R) and 0 < R < 1) else float("nan")
            if not ok and best is None:
                lo = (tf, r_miss, -1) if lo is None or tf > lo[0] else lo
                if tf >= mission.tf_bounds[1]:
                    ended = "tf_bound"
                    break
                if np.isfinite(r_miss):
                    grow = math.log(target) / math.log(min(max(R, 1e-12), 0.999))
                    tf *= min(1.5, max(1.1, grow))
                else:
                    tf *= 1.2
                guess, from_cut, how = base_guess, False, "the time grown: no plan meets the risk yet"
                continue
            if ok:
                track = track or mission.track_from(res, model)
                best = (model, res, tf, track, R)
                found.append((tf, track))
                accepted.append((tf, R))
                if lo is not None and lo[0] >= tf:
                    lo = None  # a shorter plan met the risk after all: no bracket below it
            elif lo is None or tf >= lo[0] or lo[2] != len(found) - 1:
                # a miss below the best plan, re-optimised from it: the bracket's lower end
                lo = (tf, r_miss, len(found) - 1)
            T_hi = best[2]
            if lo is not None and lo[2] == len(found) - 1 and T_hi - lo[0] <= tol * T_hi * (1 + 1e-9):
                ended = "bracketed"
                break
            tf, how = self._next_time(mission, best, lo, accepted, target, tol, pts)
            guess, from_cut = best[3].truncated(tf), True
        bracket = (None if lo is None else lo[0], None if best is None else best[2])
        if best is None:
            return SearchOutcome(model, history[-1][2], False, found, bracket, ended)
        if log and not ctx.halted():
            width = "" if lo is None else f", {100 * (best[2] - lo[0]) / best[2]:.2f} % above a miss"
            log(f"  shorten: kept T = {best[2]:.2f} s (the shortest plan meeting the risk{width}; "
                f"the search {_ENDED[ended]})")
        return SearchOutcome(best[0], best[1], True, found, bracket, ended)

    @staticmethod
    def _next_time(mission, best, lo, accepted, target, tol, pts):
        """(the next mission time below the best plan's, how it was chosen): see the
        class docstring."""
        T_hi = best[2]
        probe = T_hi * (1.0 - tol)
        cut = cut_time(mission, best[3], target, pts)
        nxt, how = cut, "the cut where the best plan reaches the target"
        if lo is None:
            if cut >= probe:
                sec = secant_time(accepted, target)
                if sec is not None and sec < probe:
                    nxt, how = max(sec, T_hi * (1.0 - SECANT_STEP)), "the secant of the accepted plans' log risks"
            nxt = max(nxt, T_hi * (1.0 - LONGEST_STEP))
        elif T_hi - lo[0] <= tol * T_hi * (1 + 1e-9):
            # the longest miss is within the tolerance but was re-optimised from an
            # earlier plan: the bracket holds once the best plan itself misses there
            nxt = probe
        else:
            # inside a bracket: the cut, unless it falls near the miss (where a cut has
            # already failed once): then halfway
            width = T_hi - lo[0]
            if not cut > lo[0] + NEAR_MISS * width:
                nxt, how = T_hi - 0.5 * width, "halfway to the longest miss"
        if nxt >= probe:
            nxt, how = probe, f"a probe {100 * tol:g} % shorter (the bracket's tolerance)"
        return float(nxt), how


_ENDED = {"bracketed": "bracketed the minimum to its tolerance", "budget": "spent its budget",
          "max_steps": "ran its max_steps", "halted": "was halted",
          "tf_bound": "reached the longest mission time allowed", "in_band": "reached the risk band"}


class TimeSearch:
    """Minimise the risk at a fixed mission time T and search T until the minimised
    in-sample risk lies in [(1 - risk_band) R, R], or until the smallest T meeting R and
    the largest T missing it are within ``time_tol`` (relative) of each other; the
    result is the plan of the smallest T found that meets R. Each T starts from the
    spiral laid for it (warm starts from other times trapped IPOPT in worse local minima,
    the risk not falling with the time). Plans of earlier passes are not used."""

    name = "time_search"

    def search(self, ctx, warm_start, plans, first_tf, retarget) -> SearchOutcome:
        mission, o, history = ctx.mission, ctx.options, ctx.history
        tf = warm_start.mission_time_s if isinstance(warm_start, MissionResult) else first_tf
        ws = warm_start.results if isinstance(warm_start, MissionResult) else warm_start
        target = mission.risk * (1.0 - o.risk_band / 2)
        chosen, met, first, step, ended = None, False, True, 0, None
        while True:
            ended, got = _search_step(ctx, step, tf, None, ws if first else None,
                                      f"time search step {step + 1}")
            if got is not None:
                step += 1
                tf, model, res, R = got
            first = False
            if ended:
                break  # a halted solve's point is no plan
            if res.success and R <= mission.risk and (chosen is None or tf < chosen[2]):
                chosen = (model, res, tf)
            if res.success and (1.0 - o.risk_band) * mission.risk <= R <= mission.risk:
                chosen, met, ended = (model, res, tf), True, "in_band"
                break
            lo = [t for t, r, x in history if x.success and r > mission.risk and chosen and t < chosen[2]]
            if chosen is not None and lo and chosen[2] - max(lo) <= o.time_tol * chosen[2]:
                met, ended = True, "bracketed"  # the minimum time is bracketed to within time_tol
                break
            tf = next_time(mission.risk, history, target)
        misses = [t for t, r, x in history if x.success and r > mission.risk
                  and (chosen is None or t < chosen[2])]
        bracket = (max(misses) if misses else None, None if chosen is None else chosen[2])
        if chosen is None:
            return SearchOutcome(model, history[-1][2], False, [], bracket, ended)
        return SearchOutcome(chosen[0], chosen[1], chosen is not None, [], bracket, ended)


def next_time(risk, history, target):
    """The next mission time of :class:`TimeSearch`: regula falsi on log(risk) inside
    the bracket of the smallest time meeting ``risk`` and the largest missing it; before
    a bracket exists, the exponential model risk = exp(-c T) through the last point."""
    pts = [(t, r) for t, r, res in history if res.success and np.isfinite(r) and 0 < r < 1]
    t_last = history[-1][0]
    if not pts:
        return 1.2 * t_last
    above = [p for p in pts if p[1] > risk]
    below = [p for p in pts if p[1] <= risk]
    if above and below:
        lo = max(above)  # largest time still missing the risk
        hi = min(below)  # smallest time meeting it
        if lo[0] < hi[0]:
            f = (math.log(target) - math.log(lo[1])) / (math.log(hi[1]) - math.log(lo[1]))
            f = float(np.clip(f, 0.1, 0.9))
            return lo[0] + f * (hi[0] - lo[0])
    t2, r2 = pts[-1]
    new = t2 * math.log(target) / math.log(r2)
    return float(np.clip(new, 0.75 * t2, 1.35 * t2))


#: name -> strategy class (``PlanOptions.strategy``)
STRATEGY_CLASSES = {"shorten": Shorten, "time_search": TimeSearch}

__all__ = ["LONGEST_STEP", "NEAR_MISS", "SECANT_STEP", "STRATEGY_CLASSES", "SearchOutcome", "Shorten", "Strategy",
           "TimeSearch", "next_time"]
