"""What planning or evaluating a mission returns: :class:`Evaluation`, :class:`MissionResult`."""

from __future__ import annotations

from dataclasses import dataclass, field

from .track import Track


@dataclass
class Evaluation:
    """A residual-risk estimate: ``risk`` = mean over samples of exp(-exposure), its
    standard error and 95 % interval, on ``n_samples`` fresh samples and ``n_time`` time
    points; ``per_sample`` holds each sample's point, exposure and non-detection."""

    risk: float  #: the estimate (probability)
    stderr: float  #: its standard error (NaN for a rule with no error estimate)
    ci95: tuple  #: (lower, upper) 95 % interval
    n_samples: int  #: samples evaluated, all replicates together
    n_time: int  #: time points of the (re-simulated) track
    seed: int  #: the sample rule's seed (-1 when it has none)
    seconds: float  #: wall time of the evaluation
    per_sample: object = None  #: pandas DataFrame: replicate, wx, wy, weight, exposure, non_detection
    rule: str = ""  #: the sample rule and its replicates


@dataclass
class MissionResult:
    """A planned (or evaluated) mission.

    The plan is ``track``; ``results`` are the solver's :class:`~infmcm.Results` of the
    fixed-time solve that made it, on ``model``. ``risk_in_sample`` is its risk on the
    optimisation's own samples and grid; ``validation`` its risk on fresh samples and a
    finer, re-simulated grid (None when not validated); ``risk_met`` whether the
    validation's upper 95 % bound is at or below the requested risk.

    The search: ``history`` one (mission time s, in-sample risk, IPOPT status,
    iterations) per fixed-time solve of every pass; ``iterations_total`` their IPOPT
    iterations; ``converged`` whether the last pass's time search reached the risk;
    ``plans`` (mission time s, track) of the accepted plans of the pass; ``rounds`` one
    (asked in-sample risk, mission time s, in-sample risk, validated upper bound,
    iterations, samples, time points) per pass (the first and the meeting rounds);
    ``reseats`` one (mission time s, validated upper bound, least share of the
    detections, iterations, kept) per re-seated pass (:mod:`infmcm.mcm.plan.reseat`);
    ``samples`` the sample rule of the pass kept; ``planned_on`` the mission the pass
    optimised (a meeting round's copy with a lower target or a larger area), ``mission``
    the one asked; ``stopped`` None, or why the search was ended early ('interrupted',
    'time_limit': the plan is the best accepted before that).

    The verdict (:mod:`infmcm.mcm.plan.status`): ``status`` 'optimal' (the time search
    converged: its ``bracket_s`` (longest mission time found to miss the risk, shortest
    found to meet it) within ``PlanOptions.time_tol``, the validated bound meets the
    risk, every vehicle finds a fair share of the detections), 'feasible' (a plan meets
    the risk but one of those does not hold) or 'not_met' (no plan meets the risk), and
    ``status_reason`` saying why in words; ``search_ended`` how the kept pass's time
    search ended ('bracketed', 'budget', ...: :class:`~infmcm.mcm.plan.strategies.SearchOutcome`);
    ``fleet`` the plan's :class:`~infmcm.mcm.fleet.FleetReport` (validated plans).
    """

    mission: object  #: the SearchMission asked
    results: object  #: infmcm.Results of the kept plan's solve
    track: Track
    risk_in_sample: float
    validation: Evaluation | None = None
    seconds: dict = field(default_factory=dict)  #: wall times by part, e.g. 'solve_total'
    model: object = None  #: the InfiniteModel of the kept plan's solve
    history: list = field(default_factory=list)
    iterations_total: int = 0
    converged: bool = False
    plans: list = field(default_factory=list)
    rounds: list = field(default_factory=list)
    reseats: list = field(default_factory=list)
    samples: object = None  #: the SampleRule of the kept pass
    planned_on: object = None  #: the SearchMission the kept pass optimised
    risk_met: bool | None = None
    stopped: str | None = None
    bracket_s: tuple = (None, None)
    search_ended: str | None = None
    status: str = ""
    status_reason: str = ""
    fleet: object = None

    @property
    def mission_time_s(self) -> float:
        return self.track.mission_time_s


__all__ = ["Evaluation", "MissionResult"]
