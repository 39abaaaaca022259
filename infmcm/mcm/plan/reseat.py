"""Re-seating an idle vehicle: a plan in which a vehicle finds less than
``PlanOptions.reseat`` x an equal share of the detections is planned once more with that
vehicle flying the busiest vehicle's manoeuvres from its own start.

The fixed-time solves are local searches. Once the other vehicles cover what an idle
vehicle would have covered, its own exposure no longer lowers the risk and nothing
pulls it back: it may wander out of the area while the plan still meets the risk.
Where the fleet's starts are alike (side by side, one heading), the busiest vehicle's
track copied to the idle one's start is a track that does work: a parallel lane beside
the busiest one. The copy is the busiest vehicle's track turned about its start by the
difference of the two initial headings and moved to the idle vehicle's start (the
dynamics do not depend on where a vehicle is or which way it points, so the copy obeys
them, given the same vehicle); it only starts the re-planning, whose solves correct
it for the rest of the fleet and the floor.

The re-planned pass starts from the kept plan with the idle vehicles re-seated, at the
kept plan's mission time, and searches the time as every pass does. Its plan replaces
the kept one when it meets the risk, is no longer than the kept plan by more than the
time search's tolerance, and its least share is larger (:func:`better`); it is tried
again while a vehicle is still under that share and the budget lasts, at most n - 1
times for n vehicles. ``PlanOptions(reseat=None)`` turns it off.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..track import Track


def reseated_track(mission, track, shares, idle) -> Track | None:
    """``track`` with every vehicle of ``idle`` (indices) flying the track of the vehicle
    of the largest of ``shares`` turned and moved to its own start (module docstring);
    None when there is no idle vehicle or the busiest is idle itself."""
    finite = [s if np.isfinite(s) else -math.inf for s in shares]
    busy = int(np.argmax(finite))
    if not idle or not np.isfinite(shares[busy]) or busy in idle:
        return None
    vb = mission.vehicles[busy]
    sb = track.states[busy]
    dx = np.asarray(sb["x"], dtype=float) - vb.x0
    dy = np.asarray(sb["y"], dtype=float) - vb.y0
    states = [dict(s) for s in track.states]
    for k in idle:
        v = mission.vehicles[k]
        turn = v.heading0 - vb.heading0
        c, s = math.cos(turn), math.sin(turn)
        states[k] = {"x": v.x0 + c * dx - s * dy, "y": v.y0 + s * dx + c * dy,
                     "psi": np.asarray(sb["psi"], dtype=float) + turn,
                     "r": np.array(sb["r"], dtype=float), "u": np.array(sb["u"], dtype=float)}
    return Track(track.times_s, states, track.mission_time_s, track.rudder_hold)


def better(new, kept, time_tol) -> bool:
    """Whether the re-seated pass ``new`` replaces ``kept``: its validated upper bound
    meets the risk, its mission time is at most (1 + ``time_tol``) x the kept one's, and
    its least share of the detections is larger."""
    R = kept.mission.risk
    if not (new.results.success and new.converged and new.validation is not None and new.fleet is not None):
        return False
    return (new.validation.ci95[1] <= R and new.mission_time_s <= kept.mission_time_s * (1 + time_tol)
            and new.fleet.smallest_share() > kept.fleet.smallest_share())


def reseat(kept, run, options, budget_left, halted, log=None):
    """The plan kept after re-seating idle vehicles: ``kept`` (a validated MissionResult
    with its fleet report) or a re-seated pass that is :func:`better`. ``run(warm)``
    runs and validates one pass from the MissionResult ``warm`` (with its fleet report),
    ``budget_left()`` the IPOPT iterations left, ``halted()`` whether to stop. Returns
    (the plan, the re-seated passes run)."""
    mission = kept.mission
    n = len(mission.vehicles)
    least = options.reseat / n
    tried = []
    for _ in range(n - 1):
        if kept.fleet is None or halted() or budget_left() <= 0:
            break
        idle = kept.fleet.under(options.reseat)
        guess = reseated_track(mission, kept.track, kept.fleet.detection_share, idle)
        if guess is None:
            break
        if log:
            names = ", ".join(str(k + 1) for k in idle)
            log(f"  reseat: vehicle(s) {names} under {100 * least:.1f} % of the detections; planning "
                f"again from T = {kept.mission_time_s:.2f} s with them flying the busiest vehicle's track")
        new = run(dataclasses.replace(kept, track=guess))
        tried.append(new)
        if not better(new, kept, options.time_tol):
            if log:
                log("  reseat: the re-seated plan is not better; keeping the plan before it")
            break
        if log:
            log(f"  reseat: kept the re-seated plan, T = {new.mission_time_s:.2f} s, least share "
                f"{100 * new.fleet.smallest_share():.1f} %")
        kept = new
    return kept, tried


__all__ = ["better", "reseat", "reseated_track"]
