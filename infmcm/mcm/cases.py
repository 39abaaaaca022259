"""Cases of a scenario: what to optimise or evaluate, and how to report it.

A scenario module (``docs/scenarios.md``) exposes ``CASES`` (name -> one-line
description) and ``build(case, vehicles=1) -> Case``: it describes missions only. How a
case is planned is a :class:`~infmcm.mcm.PlanOptions` given to :meth:`Case.run`. A
:class:`Case` either optimises a mission (through a sequence of warm-started stages: a
continuation) or evaluates the track of another case on a (different) sea floor.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

from ..errors import ModelError
from .guess import CONTINUATION_MARGIN
from .mission import SearchMission
from .plan.options import PlanOptions
from .result import MissionResult
from .validation import validation_seed


@dataclass
class Case:
    """One case. ``stages`` are missions solved in turn, each warm-started from the one
    before; the last is the case's mission. With ``evaluate_on`` set, the case plans
    ``track_of`` and evaluates its track on that sea floor instead (no optimisation).
    ``reference`` holds published values for the results table; ``stage_options`` one
    dict of :class:`PlanOptions` changes per stage (a continuation's earlier stages make
    one solve each, its first at a long mission time)."""

    name: str
    description: str
    stages: list = field(default_factory=list)
    track_of: "Case | None" = None
    evaluate_on: object = None
    reference: dict = field(default_factory=dict)
    stage_options: list = field(default_factory=list)

    def __post_init__(self):
        if not self.stages and self.evaluate_on is None:
            raise ModelError(f"case '{self.name}': give stages (missions to plan) or evaluate_on "
                             "with track_of (a sea floor to evaluate another case's track on)")
        if self.evaluate_on is not None and self.track_of is None:
            raise ModelError(f"case '{self.name}' evaluates a track but names no case to take it "
                             "from: give track_of")
        for m in self.stages:
            if not isinstance(m, SearchMission):
                raise ModelError(f"case '{self.name}': stages must be SearchMissions, got {m!r}")

    @property
    def mission(self) -> SearchMission:
        if self.stages:
            return self.stages[-1]
        return self.track_of.mission.with_seafloor(self.evaluate_on)

    def with_risk(self, risk) -> "Case":
        """This case with the requested residual risk ``risk`` on every stage (a
        continuation's stages and, for an evaluation, the case whose track it evaluates);
        the name, description, reference and stage options are kept. A sweep over the
        requested risk builds its cases this way."""
        if not (isinstance(risk, (int, float)) and not isinstance(risk, bool) and 0 < risk < 1):
            raise ModelError(f"case '{self.name}': requested risk {risk!r} must be a probability "
                             "in (0, 1), e.g. 0.05")
        return Case(self.name, self.description, stages=[m.copy(risk=float(risk)) for m in self.stages],
                    track_of=None if self.track_of is None else self.track_of.with_risk(risk),
                    evaluate_on=self.evaluate_on, reference=dict(self.reference),
                    stage_options=[dict(o) for o in self.stage_options])

    @property
    def evaluation_only(self) -> bool:
        return self.evaluate_on is not None

    def run(self, options: PlanOptions | None = None, progress=True, log=print, halt=None) -> "CaseOutcome":
        """Plan (or evaluate) the case under ``options`` (default ``PlanOptions()``).
        ``halt`` (:class:`~infmcm.mcm.plan.halt.Halt`) may end it early: no later stage
        starts, ``stopped`` says why ('interrupted', 'time_limit'), and the status is
        'feasible' at best."""
        options = PlanOptions() if options is None else options
        if not isinstance(options, PlanOptions):
            raise ModelError(f"Case.run: options must be a PlanOptions, got {options!r}")
        t0 = _time.perf_counter()
        if self.evaluation_only:
            base = self.track_of.run(options, progress=progress, log=log, halt=halt)
            if base.result.stopped:  # not evaluated: the track is not the case's plan
                return CaseOutcome(self, base.result, base.status, base.compute_s,
                                   _time.perf_counter() - t0, iterations=0, base=base,
                                   status_reason=base.status_reason, stopped=base.stopped)
            mission = self.mission
            # the rule the track was optimised on (its last round's: meeting rounds may
            # have doubled the samples)
            rule = base.result.samples or options.sample_rule()
            ns, nt = options.validation_factor
            ev = mission.evaluate(base.result.track, seafloor=self.evaluate_on, n_samples=ns * rule.n,
                                  n_time=nt * len(base.result.track.times_s),
                                  seed=validation_seed(options.seed, 0))
            # in-sample: the optimisation's own samples and time grid
            ins = mission.evaluate(base.result.track, seafloor=self.evaluate_on, rule=rule,
                                   simulate=False)
            result = MissionResult(mission, base.result.results, base.result.track, ins.risk,
                                   validation=ev, seconds={"evaluate": ev.seconds},
                                   samples=rule, planned_on=base.result.planned_on)
            return CaseOutcome(self, result, "evaluated", base.compute_s, _time.perf_counter() - t0,
                               iterations=0, base=base,
                               status_reason=f"the track of case {self.track_of.name}, evaluated",
                               stopped=None)
        result, iterations = None, 0
        for i, mission in enumerate(self.stages):
            last = i == len(self.stages) - 1
            if log and len(self.stages) > 1:
                log(f"case {self.name}: stage {i + 1}/{len(self.stages)} {mission.stage_label}")
            opts = options.replace(validate=options.validate and last)
            if i < len(self.stage_options):
                opts = opts.replace(**self.stage_options[i])
            result = mission.solve(opts, warm_start=result, progress=progress, log=log, halt=halt)
            iterations += result.iterations_total
            if result.stopped:
                break
            if not result.results.success and not last:
                if log:
                    log(f"case {self.name}: stage {i + 1} ended {result.results.ipopt_status}; continuing from its point")
        compute = _time.perf_counter() - t0
        if i == len(self.stages) - 1:
            status, reason = result.status, result.status_reason
        else:  # an early stage stopped before the last: the case has no plan of its own
            status, reason = "not_met", f"stopped ({result.stopped}) at stage {i + 1} of {len(self.stages)}"
        if not result.results.success and status == "not_met":
            reason += f" (the last solve: IPOPT {result.results.ipopt_status})"
        return CaseOutcome(self, result, status, compute, compute, iterations=iterations,
                           status_reason=reason, stopped=result.stopped)


def continuation_case(name, description, missions, time_factor=1.5, reference=None) -> Case:
    """A case solved by continuation over ``missions`` (for example one sea floor per
    ripple window, wide to narrow, the last the real one): the first is solved from the
    starting track at a long mission time, ``time_factor`` x
    :data:`~infmcm.mcm.guess.CONTINUATION_MARGIN` x its
    :meth:`~infmcm.mcm.SearchMission.sweep_time`, each next one warm-started from the one
    before with one solve at that time, and the last searches the time from there (the
    'shorten' strategy cuts the long mission down). ``docs/decisions.md`` (the
    continuation) has the evidence."""
    if not missions:
        raise ModelError(f"case '{name}': a continuation needs at least one mission")
    if not (isinstance(time_factor, (int, float)) and time_factor > 0):
        raise ModelError(f"case '{name}': time_factor {time_factor!r} must be positive, e.g. 1.5")
    long = time_factor * missions[0].initial_mission_time(margin=CONTINUATION_MARGIN)
    stage_options = [{"max_steps": 1} for _ in missions[:-1]] + [{}]
    stage_options[0]["start_time_s"] = long
    return Case(name, description, stages=list(missions), reference=reference or {},
                stage_options=stage_options)


@dataclass
class CaseOutcome:
    """What :meth:`Case.run` returns: the case, its :class:`MissionResult`, the
    ``status`` ('optimal', 'feasible', 'not_met': :mod:`infmcm.mcm.plan.status`; or
    'evaluated') and ``status_reason`` in words, the optimisation's compute time (for an
    evaluation: that of the track's case) and wall time (s), the IPOPT iterations of
    every stage, ``stopped`` (None, 'interrupted', 'time_limit': a halt ended it early),
    and for an evaluation the outcome of the case whose track it evaluates (``base``)."""

    case: Case
    result: MissionResult
    status: str
    compute_s: float
    wall_s: float
    iterations: int
    base: "CaseOutcome | None" = None
    status_reason: str = ""
    stopped: str | None = None

    @property
    def success(self) -> bool:
        """Optimal (or evaluated, the evaluated case's plan optimal)."""
        return self.status in ("optimal", "evaluated") and (self.base is None or self.base.success)


__all__ = ["Case", "CaseOutcome", "continuation_case"]
