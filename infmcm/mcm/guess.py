"""The planner's starting point: the flat-floor sweep width, the first mission time and the
spiral every first solve starts from.

The sweep width W of the sensor (the lateral width a straight pass clears, counting
partial detections) gives the sweep-width time (1 - R) A / (W V n) in which n vehicles
at speed V clear the fraction 1 - R of the area A; the first solve runs at
:data:`START_MARGIN` x that time, from an Archimedean spiral per vehicle whose arms are
n x W apart (``docs/decisions.md``: the spiral start, the start margin).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .track import Track

#: The first solve's mission time over the sweep-width time.
START_MARGIN = 0.95
#: The long start of a continuation (:func:`~infmcm.mcm.continuation_case`): its time
#: factor x this x the sweep-width time.
CONTINUATION_MARGIN = 1.1


def sweep_width(sensor, speed) -> float:
    """Effective sweep width W (length units) of ``sensor`` at ``speed`` (length units
    a second) on a flat floor: the integral over the lateral offset of
    1 - exp(-exposure of a straight pass). Kept per (sensor, speed) for sensors hashed by
    value (frozen dataclasses such as :class:`~infmcm.mcm.ForwardLookingSonar`)."""
    if type(sensor).__hash__ in (None, object.__hash__):
        return _sweep_width.__wrapped__(sensor, speed)  # no value hash: not kept
    return _sweep_width(sensor, speed)


@functools.lru_cache(maxsize=64)
def _sweep_width(sensor, V):
    # 801 x 801 sensor evaluations (about 0.16 s), asked for by every solve's start time
    # and start track, hence the cache
    reach = 10.0  # length units, far beyond the sonar's range
    xs = np.linspace(-reach, reach, 801)
    lat = np.linspace(-reach, reach, 801)
    X, L = np.meshgrid(xs, lat, indexing="ij")
    rate = sensor.rate(X, np.zeros_like(X), np.zeros_like(X), np.zeros_like(X), L)
    dt = (xs[1] - xs[0]) / V
    exposure = np.trapezoid(rate, dx=dt, axis=0)
    return float(np.trapezoid(1.0 - np.exp(-exposure), lat))


def spiral(vehicles, width, mission_time_s, length_unit_m, n=400, turn=1, phase_rad=0.0) -> Track:
    """An Archimedean spiral from each vehicle's start, ``n`` points over
    ``mission_time_s``: arm spacing len(vehicles) x ``width``, the heading turning as the
    arc length grows at the vehicle's speed, the rudder that Nomoto steering needs for
    it (within 0.9 x the rudder bound), positions by the trapezoid on the headings.

    Start variants (multi-start): ``turn`` 1 turns anticlockwise, -1 clockwise (the
    mirror image about the start heading); ``phase_rad`` rotates the spiral about the
    vehicle's start, psi(t) = heading0 + phase_rad + turn * theta(t), so the guess's
    first heading is off the vehicle's by ``phase_rad`` and the first element's rudder
    turns it (the solve enforces psi(0) = heading0). turn=1, phase_rad=0 is the default
    spiral, unchanged to the last bit."""
    if turn not in (1, -1):
        raise ValueError(f"spiral turn = {turn!r}: give 1 (anticlockwise) or -1 (clockwise)")
    tf = mission_time_s
    b = len(vehicles) * width / (2 * math.pi)
    t = np.linspace(0.0, tf, n)
    states = []
    for v in vehicles:
        V = v.speed(length_unit_m)
        s0 = (width / 2) ** 2 / (2 * b)
        theta = np.sqrt(2 * (s0 + V * t) / b) - math.sqrt(2 * s0 / b)
        psi = v.heading0 + phase_rad + turn * theta  # the defaults add 0.0 and multiply by 1: exact
        states.append(states_from_headings(v, t, psi, V))
    return Track(t, states, tf)


def states_from_headings(v, t, psi, V) -> dict:
    """A starting track's states for vehicle ``v`` flying headings ``psi`` at times
    ``t`` at speed ``V``: the turn rate their derivative, the rudder the one Nomoto
    steering needs for it (within 0.9 x the rudder bound), the positions the trapezoid
    on the headings from the vehicle's start."""
    r = np.gradient(psi, t)
    u = (v.T * np.gradient(r, t) + r) / v.K
    u = np.clip(u, -0.9 * v.rudder_max, 0.9 * v.rudder_max)
    dt = np.diff(t)
    x = v.x0 + np.concatenate(([0.0], np.cumsum(V * 0.5 * (np.cos(psi[1:]) + np.cos(psi[:-1])) * dt)))
    y = v.y0 + np.concatenate(([0.0], np.cumsum(V * 0.5 * (np.sin(psi[1:]) + np.sin(psi[:-1])) * dt)))
    return {"x": x, "y": y, "psi": psi, "r": r, "u": u}


__all__ = ["CONTINUATION_MARGIN", "START_MARGIN", "spiral", "states_from_headings", "sweep_width"]
