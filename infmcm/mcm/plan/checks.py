"""The rules a 'shorten' pass applies to its plans: judge a plan on fresh samples
(retarget), give up a re-optimisation that lost its plan (abandon), step past a cut that
no longer gains (the secant). ``docs/decisions.md`` has the evidence for each
default."""

from __future__ import annotations

import math

from ..validation import validate


class RetargetCheck:
    """Judge a converged plan on fresh samples (``PlanOptions.retarget``).

    Called on every converged plan of a pass with its in-sample risk r and the risk
    asked now: a plan with ``at`` x asked <= r <= R is validated as the pass's
    validation would be (round ``k``'s seed); it is accepted when the validation's upper
    bound u meets R, and the pass asks R r / u in sample from then on (within
    [R / 4, R]): the gap between in-sample and fresh risk, measured on the pass's own
    plans, as a ratio. The evaluations are kept (``checked``) so that the pass's own
    validation of the plan it keeps is not computed again."""

    def __init__(self, mission, k, rule, seed, factor, at):
        self.mission, self.k, self.rule, self.seed, self.factor, self.at = mission, k, rule, seed, factor, at
        self.checked = []  #: (solver results, Evaluation) of every plan validated

    def __call__(self, track, r, results, now):
        """None (the plan is judged in sample), or (evaluation, the in-sample risk to
        ask from then on, whether u <= R)."""
        R = self.mission.risk
        if not self.at * now <= r <= R:
            return None
        ev = validate(self.mission, track, self.rule.n, self.seed, self.factor, self.k)
        self.checked.append((results, ev))
        u = ev.ci95[1]
        new = R if not u > 0 else R * r / u
        return ev, float(min(R, max(0.25 * R, new))), bool(u <= R)

    def evaluation_of(self, results):
        """The evaluation already made of the plan solved as ``results``, or None."""
        for done, ev in self.checked:
            if done is results:
                return ev
        return None


def abandon_rule(abandon, asked):
    """The ``stop`` rule of a cut plan's re-optimisation (``PlanOptions.abandon`` (k, f)):
    stop once, after k IPOPT iterations or more, the iterate's in-sample risk (the
    objective) is above f x the ``asked`` risk."""
    k, f = abandon
    limit = float(f) * asked

    def stop(iteration, objective, inf_pr):
        if iteration >= k and objective > limit:
            return (f"after {iteration} iterations the in-sample risk {objective:.4f} is above "
                    f"{f:g} x the {asked:.4f} asked: the re-optimisation lost the cut plan")
        return None

    return stop


def secant_time(accepted, target):
    """The mission time at which the line through the last two accepted plans'
    (T, log risk) reaches log ``target``; None when the last two plans do not show the
    risk rising as the time shrinks (the caller bounds the step)."""
    if len(accepted) < 2:
        return None
    (T1, r1), (T2, r2) = accepted[-2], accepted[-1]
    if not (T2 < T1 and 0 < r1 < r2 < target):
        return None
    slope = (math.log(r2) - math.log(r1)) / (T2 - T1)  # < 0
    return float(T2 + (math.log(target) - math.log(r2)) / slope)


__all__ = ["RetargetCheck", "abandon_rule", "secant_time"]
