"""The split start: the area in parts of equal area, the vehicles assigned to them by the
least transit, the start track that reaches and covers each part, and the planner option
that picks it (``PlanOptions.start``)."""

import itertools
import math

import numpy as np
import pytest
import shapely

from infmcm.errors import ModelError
from infmcm.mcm import BoxArea, NomotoVehicle, PlanOptions, PolygonArea, SearchMission
from infmcm.mcm import guess, partition
from infmcm.mcm.plan.context import PassContext

SQUARE = BoxArea((5.0, 5.0), (25.0, 25.0))
L_BASIN = PolygonArea(((0, 0), (16, 0), (16, 6), (6, 6), (6, 16), (0, 16)))
U_SHAPE = PolygonArea(((0, 0), (18, 0), (18, 14), (12, 14), (12, 5), (6, 5), (6, 14), (0, 14)))
CHANNEL = PolygonArea(((0, 0), (20, 2), (34, 0), (34, 4), (20, 6), (0, 4)))
NONAGON = PolygonArea(tuple((9 + 9 * math.cos(2 * math.pi * k / 9 + 0.3 * math.sin(3 * k)),
                             9 + 9 * math.sin(2 * math.pi * k / 9 + 0.3 * math.sin(3 * k))) for k in range(9)))
AREAS = {"square": SQUARE, "l_basin": L_BASIN, "u_shape": U_SHAPE, "channel": CHANNEL, "nonagon": NONAGON}


def vehicle(x, y, heading_deg=0.0):
    return NomotoVehicle(x0=x, y0=y, heading0=math.radians(heading_deg), turn_rate_max_deg_s=3.0)


def mission(area, starts, risk=0.1):
    return SearchMission(area=area, vehicles=[vehicle(*s) for s in starts], risk=risk)


@pytest.mark.parametrize("name", list(AREAS))
@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_the_parts_have_equal_areas_and_cover_the_polygon(name, n):
    poly = partition.polygon_of(AREAS[name])
    rng = np.random.default_rng(n)
    x0, y0, x1, y1 = poly.bounds
    points = np.column_stack((rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)))
    parts = partition.equal_parts(poly, n, points, tol=0.5)
    assert len(parts) == n
    np.testing.assert_allclose([p.area for p in parts], poly.area / n, rtol=1e-6)
    union = shapely.union_all(parts)
    assert shapely.symmetric_difference(union, poly).area <= 1e-9 * poly.area
    for a, b in itertools.combinations(parts, 2):  # they do not overlap
        assert shapely.intersection(a, b).area <= 1e-9 * poly.area


@pytest.mark.parametrize("name", ["l_basin", "u_shape"])
def test_non_convex_areas_split_into_connected_parts(name):
    m = mission(AREAS[name], [(3, 3, 0), (3, 3, 90), (9, 2.5, 240)])
    parts = partition.split_area(m)
    poly = partition.polygon_of(m.area)
    for p in parts:
        assert p.geom_type == "Polygon" and p.is_valid
        assert shapely.difference(p, poly).area <= 1e-9 * poly.area


def test_the_assignment_has_the_least_total_transit():
    rng = np.random.default_rng(7)
    for n in (2, 3, 4, 5):
        starts = [(rng.uniform(-5, 40), rng.uniform(-5, 10), rng.uniform(0, 360)) for _ in range(n)]
        m = mission(CHANNEL, starts)
        parts = partition.equal_parts(partition.polygon_of(CHANNEL), n)
        cost = partition.transit_costs(m.vehicles, parts, m.length_unit_m)
        got = partition.assign(m.vehicles, parts, m.length_unit_m)
        total = sum(cost[i, [p is q for q in parts].index(True)] for i, p in enumerate(got))
        best = min(sum(cost[i, j] for i, j in enumerate(perm)) for perm in itertools.permutations(range(n)))
        assert total == pytest.approx(best, rel=1e-12, abs=1e-12)


def test_the_assignment_sends_vehicles_from_one_point_where_they_head():
    m = mission(SQUARE, [(15, 15, 180), (15, 15, 0)])
    left, right = partition.split_area(m)
    assert left.centroid.x < 15 < right.centroid.x


@pytest.mark.parametrize("area, starts", [
    (CHANNEL, [(-2, 1, 0), (-2, 2, 0), (-2, 3, 0)]),
    (L_BASIN, [(3, 3, 0), (3, 3, 90)]),
    (NONAGON, [(17.5, 9.5, 90)] * 4),
    (U_SHAPE, [(9, 2.5, 0), (9, 2.5, 120), (9, 2.5, 240)]),
])
def test_the_split_track_starts_at_the_starts_and_follows_the_vehicle(area, starts):
    m = mission(area, starts)
    tf = m.initial_mission_time()
    tr = m.initial_track(n=400, mission_time_s=tf, start="split")
    t = tr.times_s
    assert tr.mission_time_s == tf and len(t) == 400 and t[0] == 0.0 and t[-1] == pytest.approx(tf)
    for v, st in zip(m.vehicles, tr.states):
        assert (st["x"][0], st["y"][0], st["psi"][0]) == pytest.approx((v.x0, v.y0, v.heading0), abs=1e-12)
        assert np.abs(st["u"]).max() <= 0.9 * v.rudder_max + 1e-15
        assert np.abs(st["r"]).max() <= v.turn_rate_max * (1 + 1e-9)
        lo, hi = m.heading_bounds(v)
        assert lo <= st["psi"].min() and st["psi"].max() <= hi
        np.testing.assert_allclose(np.gradient(st["psi"], t), st["r"], atol=1e-12)
        seg = np.hypot(np.diff(st["x"]), np.diff(st["y"]))  # at the vehicle's speed
        assert seg.sum() == pytest.approx(v.speed(100.0) * tf, rel=1e-3)
    # vehicles that start inside the area work in their own parts: a third of the second
    # half of each track at least inside its part, turns outside it included (the
    # channel's fleet is still on its way)
    if np.all(m.area.distribution().contains(np.array([s[:2] for s in starts]))):
        for st, part in zip(tr.states, partition.split_area(m)):
            inside = shapely.contains_xy(part.buffer(1e-6), st["x"], st["y"])
            assert inside[len(t) // 2:].mean() > 0.3


def test_a_short_mission_is_cut_and_a_long_one_goes_on():
    m = mission(L_BASIN, [(3, 3, 0), (3, 3, 90)])
    for tf in (100.0, 20 * m.initial_mission_time()):
        tr = m.initial_track(n=2000, mission_time_s=tf, start="split")
        for v, st in zip(m.vehicles, tr.states):
            seg = np.hypot(np.diff(st["x"]), np.diff(st["y"]))
            assert seg.sum() == pytest.approx(v.speed(100.0) * tf, rel=2e-3)
            x0, y0, x1, y1 = partition.polygon_of(m.area).buffer(1.0).bounds
            assert x0 <= st["x"].min() and st["x"].max() <= x1 and y0 <= st["y"].min() and st["y"].max() <= y1


def test_spiral_is_todays_start_to_the_bit():
    m = mission(SQUARE, [(14.5, 15, 0), (14.5, 15, 180)])
    today = guess.spiral(m.vehicles, m.sweep_width(), 1000.0, m.length_unit_m, n=400)
    for start in ("spiral", "auto"):  # auto keeps the spiral for this fleet
        got = m.initial_track(n=400, mission_time_s=1000.0, start=start)
        for a, b in zip(today.states, got.states):
            for key in ("x", "y", "psi", "r", "u"):
                assert np.array_equal(a[key], b[key])


@pytest.mark.parametrize("start, built_from", [("spiral", None), ("auto", None), ("split", "track")])
def test_a_fixed_time_solve_without_a_plan_starts_as_the_option_says(start, built_from, monkeypatch):
    m = mission(SQUARE, [(14.5, 15, 0)])
    seen = []

    def build(self, mode, mission_time_s=None, guess=None):
        seen.append(guess)
        raise RuntimeError("stop here")

    monkeypatch.setattr(SearchMission, "build", build)
    ctx = PassContext(m, PlanOptions(start=start), None, 40.0, None)
    with pytest.raises(RuntimeError, match="stop here"):
        ctx.solve_at(1000.0, None, None, "first")
    assert (seen[0] is None) == (built_from is None)  # None: build lays today's spiral itself


def test_auto_keeps_the_spiral_only_where_the_spirals_interleave_inside_the_area():
    kind = partition.start_kind
    assert kind(mission(SQUARE, [(14.5, 15, 0)]), "auto") == "spiral"
    assert kind(mission(SQUARE, [(14.5, 15, 0), (14.5, 15, 180)]), "auto") == "spiral"
    # spread evenly from one point, but the spirals would sweep the notch and the open water
    assert kind(mission(U_SHAPE, [(9, 2.5, 0), (9, 2.5, 120), (9, 2.5, 240)]), "auto") == "split"
    assert kind(mission(SQUARE, [(15.5, 15, 0), (15.5, 15, 120), (15.5, 15, 240)]), "auto") == "spiral"
    assert kind(mission(SQUARE, [(6, 6, 0), (6, 6, 180)]), "auto") == "split"  # near a corner
    assert kind(mission(CHANNEL, [(1, 2, 0)]), "auto") == "spiral"  # one vehicle inside: its own area
    assert kind(mission(L_BASIN, [(3, 3, 0), (3, 3, 90)]), "auto") == "split"  # not spread evenly
    assert kind(mission(NONAGON, [(17.5, 9.5, 90)] * 4), "auto") == "split"  # one heading
    assert kind(mission(CHANNEL, [(-2, 1, 0), (-2, 2, 0), (-2, 3, 0)]), "auto") == "split"  # outside
    assert kind(mission(SQUARE, [(2, 15, 0)]), "auto") == "split"  # one vehicle outside
    assert kind(mission(SQUARE, [(10, 15, 0), (20, 15, 180)]), "auto") == "split"  # two points
    assert kind(mission(SQUARE, [(2, 15, 0)]), "spiral") == "spiral"


@pytest.mark.parametrize("bad", ["lanes", "Split", None, 1])
def test_a_bad_start_is_a_model_error_naming_the_option(bad):
    with pytest.raises(ModelError, match=r"PlanOptions\.start = "):
        PlanOptions(start=bad)
