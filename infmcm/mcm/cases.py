"""Cases of a scenario: what to optimise or evaluate, and how to report it.

A scenario module (see ``scenarios/paper_sand_ripples.py``) exposes ``CASES`` (name ->
one-line description) and ``build(case, **options) -> Case``. A :class:`Case` either
optimises a mission (through a sequence of warm-started stages: a continuation) or
evaluates the track of another case on a (different) sea floor.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

from ..errors import ModelError
from ..sampling import Sobol
from .mission import CONTINUATION_MARGIN, MissionResult, SearchMission


@dataclass
class Case:
    """One case. ``stages`` are missions solved in turn, each warm-started from the one
    before; the last is the case's mission. With ``evaluate_on`` set, the case solves
    ``track_of`` and evaluates its track on that sea floor instead (no optimisation)."""

    name: str
    description: str
    stages: list = field(default_factory=list)
    solve_options: dict = field(default_factory=dict)
    track_of: "Case | None" = None
    evaluate_on: object = None
    reference: dict = field(default_factory=dict)  #: published values, for the table
    #: per-stage overrides of ``solve_options`` (one dict per stage, or empty)
    stage_options: list = field(default_factory=list)

    @property
    def mission(self) -> SearchMission:
        if self.stages:
            return self.stages[-1]
        return self.track_of.mission.with_seafloor(self.evaluate_on)

    @property
    def evaluation_only(self) -> bool:
        return self.evaluate_on is not None

    def run(self, progress=True, log=print) -> "CaseOutcome":
        t0 = _time.perf_counter()
        if self.evaluation_only:
            if self.track_of is None:
                raise ModelError(f"case '{self.name}' evaluates a track but names no case to take it from")
            base = self.track_of.run(progress=progress, log=log)
            mission = self.mission
            opts = self.solve_options
            # the rule the track was optimised on (its last round's: meeting rounds may
            # have doubled the samples), else solve_options' samples, else what
            # SearchMission.solve builds from n_samples and seed
            rule = getattr(base.result, "samples", None) or opts.get("samples")
            if rule is None:
                rule = Sobol(opts.get("n_samples", 512), seed=opts.get("seed", 0))
            n_val = 20 * rule.n
            ev = mission.evaluate(base.result.track, seafloor=self.evaluate_on, n_samples=n_val,
                                  n_time=5 * len(base.result.track.times_s),
                                  seed=opts.get("seed", 0) + 10_000_019)
            # in-sample: the optimisation's own samples and time grid
            ins = mission.evaluate(base.result.track, seafloor=self.evaluate_on, rule=rule,
                                   simulate=False)
            result = MissionResult(mission, base.result.results, base.result.track, ins.risk,
                                   validation=ev, seconds={"evaluate": ev.seconds})
            return CaseOutcome(self, result, "evaluated", base.compute_s, _time.perf_counter() - t0,
                               iterations=0, base=base)
        result, iterations = None, 0
        for i, mission in enumerate(self.stages):
            last = i == len(self.stages) - 1
            if log and len(self.stages) > 1:
                log(f"case {self.name}: stage {i + 1}/{len(self.stages)} {getattr(mission, 'stage_label', '')}")
            opts = dict(self.solve_options)
            if i < len(self.stage_options):
                opts.update(self.stage_options[i])
            result = mission.solve(warm_start=result, progress=progress, validate=last,
                                   log=log, **opts)
            iterations += getattr(result, "iterations_total", result.results.iterations)
            if not result.results.success and not last:
                if log:
                    log(f"case {self.name}: stage {i + 1} ended {result.results.ipopt_status}; continuing from its point")
        compute = _time.perf_counter() - t0
        if result.results.success and getattr(result, "converged", True):
            status = "optimal"
        elif result.results.success:
            status = "risk_not_reached"  # every solve converged, the time search did not
        else:
            status = result.results.ipopt_status
        return CaseOutcome(self, result, status, compute, compute, iterations=iterations)


def continuation_case(name, description, missions, solve_options, time_factor=1.5,
                      reference=None) -> Case:
    """A case solved by continuation over ``missions`` (for example one sea floor per
    ripple window, wide to narrow, the last the real one): the first is solved from the
    starting track at a long mission time, ``time_factor`` x its flat-floor estimate
    :data:`~infmcm.mcm.mission.CONTINUATION_MARGIN` (1.1) x
    :meth:`~infmcm.mcm.SearchMission.sweep_time` (the first solve's time before
    2026-12-18),
    each next one warm-started from the one before with one solve at that time, and
    the last searches the time from there (the 'shorten' strategy cuts the long mission
    down). On the paper's case 3 this reached the requested risk where a continuation at
    the flat-floor mission time did not (README, case 3; benchmarks/case3_starts.py)."""
    if not missions:
        raise ModelError(f"case '{name}': a continuation needs at least one mission")
    if not time_factor > 0:
        raise ModelError(f"case '{name}': time_factor {time_factor!r} must be positive, e.g. 1.5")
    long = time_factor * missions[0].initial_mission_time(margin=CONTINUATION_MARGIN)
    stage_options = [{"max_steps": 1} for _ in missions[:-1]] + [{}]
    stage_options[0]["start_time_s"] = long
    return Case(name, description, stages=list(missions), solve_options=solve_options,
                reference=reference or {}, stage_options=stage_options)


@dataclass
class CaseOutcome:
    case: Case
    result: MissionResult
    solver_status: str  #: 'optimal', IPOPT's status name, or 'evaluated'
    compute_s: float  #: optimisation time (for an evaluation: that of the track's case)
    wall_s: float
    iterations: int
    base: "CaseOutcome | None" = None

    @property
    def success(self) -> bool:
        return self.solver_status in ("optimal", "evaluated") and (self.base is None or self.base.success)
