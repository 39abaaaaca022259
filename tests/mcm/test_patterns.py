"""Starting tracks: the expanding racetrack (straight legs at one heading, turns at the
vehicle's turning radius) and the mission's choice of pattern."""

import math

import numpy as np
import pytest

from infmcm.errors import ModelError
from infmcm.geometry import contains
from infmcm.mcm import BoxArea, NomotoVehicle, SearchMission, SeaFloor, paper_seafloor
from infmcm.mcm.patterns import racetrack


def paper(seafloor=None, n=1, **kw):
    vs = [NomotoVehicle(x0=14.5, y0=15.0, heading0=2 * math.pi * k / n, turn_rate_max_deg_s=3.0)
          for k in range(n)]
    return SearchMission(area=BoxArea((5.0, 5.0), (25.0, 25.0)), vehicles=vs,
                         seafloor=seafloor or SeaFloor.flat(), **kw)


def test_racetrack_flies_straight_legs_at_the_heading_within_the_turn_rate():
    m = paper()
    v = m.vehicles[0]
    T, h = 2800.0, math.radians(45.0)
    t, st = racetrack(v, m.area.outline(), h, 5.5, T, m.length_unit_m, n=4001)
    V = v.speed(m.length_unit_m)
    # kinematics: the positions integrate V (cos psi, sin psi)
    dx = np.diff(st["x"]) / np.diff(t)
    mid = 0.5 * (st["psi"][1:] + st["psi"][:-1])
    assert np.max(np.abs(dx - V * np.cos(mid))) < 1e-2 * V  # midpoint rule across arc ends
    # turn rate within 90 % of the bound (plus the sampling of the arcs' ends)
    assert np.max(np.abs(st["r"])) <= 0.9 * v.turn_rate_max + 1e-12
    assert np.max(np.abs(np.diff(st["psi"]) / np.diff(t))) <= 0.9 * v.turn_rate_max + 1e-9
    # every point is on a leg (along +-45 degrees), on a transit (square to the legs) or
    # in a turn at 90 % of the turn-rate bound; a good part of the time on the legs
    off = np.abs(((st["psi"] - h + math.pi / 2) % math.pi) - math.pi / 2)
    leg, transit = off < 1e-9, np.abs(off - math.pi / 2) < 1e-9
    turning = np.isclose(np.abs(st["r"]), 0.9 * v.turn_rate_max, rtol=1e-12)
    assert np.all(leg | transit | turning)
    assert np.all(st["r"][leg | transit] == 0.0)
    assert np.mean(leg) > 0.3
    # starts at the vehicle's start, stays in the area
    assert (st["x"][0], st["y"][0], st["psi"][0]) == (v.x0, v.y0, v.heading0)
    assert contains(m.area.outline(), np.column_stack((st["x"], st["y"]))).all()


def test_two_vehicles_interleave_their_legs():
    m = paper(n=2)
    h = math.radians(45.0)
    d = np.array([math.cos(h), math.sin(h)])
    nrm = np.array([-d[1], d[0]])
    offsets = []
    for k, v in enumerate(m.vehicles):
        t, st = racetrack(v, m.area.outline(), h, 5.0, 1400.0, m.length_unit_m, n=2001, index=k, fleet=2)
        on_leg = np.abs(((st["psi"] - h + math.pi / 2) % math.pi) - math.pi / 2) < 1e-9
        o = (np.column_stack((st["x"], st["y"]))[on_leg] - [14.5, 15.0]) @ nrm
        offsets.append(np.unique(np.round(o, 6)))
    # vehicle 0 flies +5, -10, ...; vehicle 1 the mirror: -5, +10, ...
    assert offsets[0][np.argmin(np.abs(offsets[0] - 5.0))] == pytest.approx(5.0, abs=1e-6)
    assert offsets[1][np.argmin(np.abs(offsets[1] + 5.0))] == pytest.approx(-5.0, abs=1e-6)
    assert not set(np.round(offsets[0], 3)) & set(np.round(offsets[1], 3))


def test_racetrack_pattern_is_laid_across_the_crests_and_checked():
    assert paper().guess == "spiral"
    rippled = paper(paper_seafloor(), guess="racetrack")
    tr = rippled.initial_track(n=800, mission_time_s=2800.0)
    psi = tr.states[0]["psi"]
    # legs perpendicular to the 135-degree crests: along 45 / 225 degrees
    off = np.abs(((psi - math.radians(45.0) + math.pi / 2) % math.pi) - math.pi / 2)
    assert np.mean(off < 1e-9) > 0.3
    spiral = paper(paper_seafloor()).initial_track(n=800, mission_time_s=2800.0)
    assert not np.allclose(spiral.states[0]["psi"], psi)
    with pytest.raises(ModelError, match="guess"):
        paper(guess="zigzag")
    with pytest.raises(ModelError, match="pattern"):
        paper().initial_track(pattern="zigzag")
    with pytest.raises(ModelError, match="spacing"):
        racetrack(NomotoVehicle(), BoxArea().outline(), 0.0, -1.0, 100.0, 100.0)
