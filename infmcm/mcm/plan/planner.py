"""The planner: passes of a minimum-time search, validated, and meeting rounds after them.

:func:`plan` is what :meth:`SearchMission.solve <infmcm.mcm.SearchMission.solve>` runs:

1. a first pass: the strategy's fixed-time solves on ``options.n_samples`` samples,
   from the spiral at 0.95 x the sweep-width time (or a warm start), its kept plan
   validated on fresh samples (``options.validate``);
2. while that validated upper bound misses the requested risk R, up to
   ``options.meet_rounds`` more passes, each set up by the meeting rule
   (:mod:`.meeting`) and started from the plans found so far;
3. the result: the shortest validated pass that meets R, else the one closest to it;
4. when it leaves a vehicle under ``options.reseat`` x an equal share of the
   detections, passes from it with that vehicle re-seated on the busiest vehicle's
   track (:mod:`.reseat`), each kept when better;
5. its verdict (:mod:`.status`): 'optimal', 'feasible' or 'not_met'.

The budget ``options.max_iterations`` counts the IPOPT iterations of every pass: no
solve starts once it is spent.

A :class:`~.halt.Halt` (an interrupt, a deadline) ends the search early: no further
solve or round starts, the kept plan is the best accepted so far, validated as usual,
and ``MissionResult.stopped`` says why.

``docs/planner.md`` walks through it with a figure.
"""

from __future__ import annotations

import itertools
import time as _time

from ...errors import ModelError
from ..fleet import fleet_report
from ..result import MissionResult
from ..validation import validate
from .checks import RetargetCheck
from .context import PassContext, risk_of
from .halt import Halt
from .meeting import MEETING_RULES, RoundState
from .options import PlanOptions
from .reseat import reseat
from .status import judge
from .strategies import STRATEGY_CLASSES

#: Samples of the fleet report that judges each vehicle's share of the detections.
FLEET_SAMPLES = 2048


def plan(mission, options: PlanOptions, warm_start=None, progress=True, log=None, halt=None) -> MissionResult:
    """Plan ``mission`` under ``options``; see :mod:`infmcm.mcm.plan.planner`."""
    o = options
    halt = Halt() if halt is None else halt
    if o.start_time_s is not None and not mission.tf_bounds[0] <= o.start_time_s <= mission.tf_bounds[1]:
        raise ModelError(f"PlanOptions.start_time_s = {o.start_time_s!r}: give seconds within the "
                         f"mission's tf_bounds {mission.tf_bounds}")
    rule = o.sample_rule()
    state = RoundState(rule=rule, n_elements=o.n_elements, element_s=float(o.element_s),
                       first_n_elements=o.n_elements, first_element_s=float(o.element_s),
                       max_samples=4 * rule.n if o.meet_max_samples is None else int(o.meet_max_samples))
    t0 = _time.perf_counter()
    checks_on = o.validate and o.strategy == "shorten" and o.retarget is not None

    def retarget_for(k):
        return RetargetCheck(mission, k, state.rule, o.seed, o.validation_factor, o.retarget) if checks_on else None

    check = retarget_for(0)
    spent = 0  # IPOPT iterations of the passes so far (PlanOptions.max_iterations)

    def later_pass(sub, warm, earlier, k):
        """Pass ``k`` after the first (a meeting round or a re-seated pass) on ``sub`` from
        ``warm`` and the ``earlier`` plans, within the budget left, validated on the
        mission asked on seeds of its own."""
        nonlocal spent
        check = retarget_for(k)
        nxt = run_pass(sub, o, state, warm, earlier, check, progress, log, halt, o.max_iterations - spent)
        spent += nxt.iterations_total
        if nxt.results.success:
            nxt.validation = _validation(mission, nxt, state.rule, o, k, check)
        nxt.mission = mission
        return nxt

    out = run_pass(mission, o, state, warm_start, (), check, progress, log, halt, o.max_iterations)
    spent += out.iterations_total
    if o.validate:
        out.validation = _validation(mission, out, state.rule, o, 0, check)
    rounds = [out]
    plans = list(out.plans)
    if o.validate and o.meet is not None:
        rule_obj = MEETING_RULES[o.meet](mission, o)
        for k in range(1, o.meet_rounds + 1):
            last = rounds[-1]
            if halt.reason() is not None or spent >= o.max_iterations:
                break
            if not (last.results.success and last.converged) or last.validation.ci95[1] <= mission.risk:
                break  # met, or the pass did not reach the risk in sample: nothing to meet
            sub, what, warm = rule_obj.next_round(k, last, state)
            if sub is None:
                if log:
                    log(f"  meet: {what}")
                break
            if log:
                log(f"  meet ({o.meet}) round {k + 1}: validated upper bound "
                    f"{last.validation.ci95[1]:.4f} > {mission.risk:.4f}; {what}")
            nxt = later_pass(sub, warm, plans, k)
            plans += nxt.plans
            rounds.append(nxt)
        good = [r for r in rounds if r.results.success and r.converged and r.validation is not None]
        ok = [r for r in good if r.validation.ci95[1] <= mission.risk]
        if ok:
            out = min(ok, key=lambda r: r.mission_time_s)  # the shortest that meets R
        elif good:
            out = min(good, key=lambda r: r.validation.ci95[1])  # the closest to R
        else:
            out = rounds[0]
    if o.validate and out.validation is not None:
        out.risk_met = bool(out.validation.ci95[1] <= mission.risk)
    out.fleet = _fleet(mission, out, o)
    reseated = []
    if o.reseat is not None and out.fleet is not None and out.risk_met:
        seeds = itertools.count(len(rounds))  # the passes' numbers go on after the rounds'

        def run(warm):
            nxt = later_pass(warm.planned_on, warm, (), next(seeds))
            nxt.fleet = _fleet(mission, nxt, o)
            return nxt

        out, reseated = reseat(out, run, o, lambda: o.max_iterations - spent,
                               lambda: halt.reason() is not None, log)
        out.risk_met = bool(out.validation.ci95[1] <= mission.risk)
    out.rounds = [(r.planned_on.risk, r.mission_time_s, r.risk_in_sample,
                   r.validation.ci95[1] if r.validation else float("nan"),
                   r.iterations_total, r.samples.n, len(r.track.times_s)) for r in rounds]
    out.reseats = [(r.mission_time_s, r.validation.ci95[1] if r.validation else float("nan"),
                    r.fleet.smallest_share() if r.fleet is not None else float("nan"), r.iterations_total, r is out)
                   for r in reseated]
    passes = rounds + reseated
    out.iterations_total = sum(r.iterations_total for r in passes)
    out.history = [h for r in passes for h in r.history]
    out.seconds["solve_total"] = _time.perf_counter() - t0
    out.stopped = halt.reason()
    if out.stopped and log:
        log(f"  planner: {out.stopped.replace('_', ' ')}; kept the plan at T = {out.mission_time_s:.2f} s")
    out.status, out.status_reason = judge(out, o)
    if log:
        log(f"  planner: {out.status}: {out.status_reason}")
    return out


def run_pass(mission, options, state, warm_start, plans, retarget, progress, log, halt=None,
             budget=None) -> MissionResult:
    """One pass on ``mission`` (the one asked, or a meeting round's copy) with the
    strategy of ``options``, on ``state``'s samples and grid, starting no solve once it
    has spent ``budget`` IPOPT iterations (None: no limit). Not validated."""
    first_tf = mission.initial_mission_time() if options.start_time_s is None else float(options.start_time_s)
    ctx = PassContext(mission, options, state.rule, state.element_s, state.n_elements, progress, log,
                      Halt() if halt is None else halt, budget)
    t0 = _time.perf_counter()
    strategy = STRATEGY_CLASSES[options.strategy]()
    got = strategy.search(ctx, warm_start, plans, first_tf, retarget)
    model, res = got.model, got.results
    track = mission.track_from(res, model)

    history = ctx.history
    return MissionResult(mission, res, track, risk_of(res, model),
                         seconds={"solve_total": _time.perf_counter() - t0}, model=model,
                         history=[(t, r, x.ipopt_status, x.iterations) for t, r, x in history],
                         iterations_total=sum(x.iterations for _, _, x in history),
                         converged=bool(got.met) and res.success, plans=list(got.found),
                         samples=state.rule, planned_on=mission, bracket_s=tuple(got.bracket),
                         search_ended=got.ended)


def _fleet(mission, result, options):
    """The fleet report of a validated, successful plan of several vehicles, else None."""
    if options.validate and result.results.success and len(mission.vehicles) > 1:
        return fleet_report(mission, result.track, n_samples=FLEET_SAMPLES)
    return None


def _validation(mission, result, rule, options, k, check):
    """Round ``k``'s validation of ``result`` on the mission asked: the one its retarget
    check already made of the same solve, else a new one."""
    if check is not None:
        ev = check.evaluation_of(result.results)
        if ev is not None:
            return ev
    return validate(mission, result.track, rule.n, options.seed, options.validation_factor, k)


__all__ = ["plan", "run_pass"]
