"""Splitting the search area among the vehicles: parts of equal area, one a vehicle, and
the start track that sends each vehicle to its part and covers it.

The planner's fixed-time solves are local searches: from the interleaved spiral
(:func:`infmcm.mcm.guess.spiral`) a fleet that starts side by side, outside the area or
with the same heading keeps the vehicles on top of one another, and the optimiser parks
some of them in open water. The split start gives each vehicle its own share instead:

1. **Parts** (:func:`equal_parts`): the area cut into n parts of equal area by recursive
   bisection with straight cuts. A piece meant for k vehicles is cut into pieces for
   k // 2 and k - k // 2 of them, at the offset (found by root search on the cut
   position) where the first has the fraction (k // 2) / k of the piece's area. The cut's
   direction is chosen among the directions of the piece's edges, across them and every
   7.5 degrees: cuts that leave a side in several pieces lose; of the rest, those whose
   vehicles (sorted along the cut's normal) are nearest their sides (the total distance
   within one turning radius of the least), and of those the most compact (the
   shortest perimeters). Works for any simple polygon, convex or not.
2. **Assignment** (:func:`assign`): vehicles to parts by the least total transit cost
   (``scipy.optimize.linear_sum_assignment``), the cost of a part the distance to it
   from the vehicle's start plus that from one turning radius ahead of it (so that
   vehicles starting at one point go where they head).
3. **Start track** (:func:`split_track`): each vehicle flies, at its speed, the shortest
   turns of radius V / (0.9 r_max) and straights (:mod:`infmcm.mcm.dubins`) to the
   nearest lane end of its part, then the lanes of its part boustrophedon
   (:func:`infmcm.mcm.lawnmower.vehicle_path`), along the part's long axis at the
   regular spacing of the fewest lanes that fill the mission time; a pattern that ends
   before the mission time is flown again from where it ended, one that is longer is cut.
   The heading is sampled on the track's times and the turn rate, rudder (within 0.9 x
   the rudder bound) and positions follow from it as in :func:`~infmcm.mcm.guess.spiral`.

:func:`start_kind` says which start ``PlanOptions.start = 'auto'`` takes
(``docs/decisions.md``: the start).
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from scipy.optimize import brentq, linear_sum_assignment

from ..errors import ModelError
from . import dubins
from .lawnmower import lanes, turn_rate, vehicle_path
from .guess import states_from_headings
from .track import Track

#: ``PlanOptions.start`` values: 'spiral' (the interleaved spiral of
#: :func:`infmcm.mcm.guess.spiral`), 'split' (:func:`split_track`), 'auto' (:func:`start_kind`).
STARTS = ("auto", "spiral", "split")
#: The fraction of the turn-rate bound the start's turns use: inside the bound, so that
#: the solver's start is not on it.
TURN_SHARE = 0.9
#: Headings within this (rad) of evenly spread count as evenly spread (:func:`start_kind`).
HEADING_TOL = math.radians(1.0)
#: The least :func:`spiral_fit` at which several vehicles keep the spiral (the paper's
#: square 0.91, the suite's u_shape 0.54: ``docs/decisions.md``, the start).
SPIRAL_FIT = 0.75


def polygon_of(area) -> shapely.Polygon:
    """The shapely polygon of a search area (anything with ``outline()``)."""
    return shapely.Polygon(np.asarray(area.outline(), dtype=float))


def _half_planes(poly, normal, c):
    """The parts of ``poly`` with p . normal <= c and >= c (shapely geometries)."""
    nx, ny = normal
    x0, y0, x1, y1 = poly.bounds
    big = 4.0 * (math.hypot(x1 - x0, y1 - y0) + abs(c) + 1.0)
    n = np.array([nx, ny])
    t = np.array([-ny, nx])
    o = c * n
    low = shapely.Polygon([o + big * t, o - big * t, o - big * t - big * n, o + big * t - big * n])
    high = shapely.Polygon([o + big * t, o - big * t, o - big * t + big * n, o + big * t + big * n])
    return shapely.intersection(poly, low), shapely.intersection(poly, high)


def cut(poly, angle_rad: float, fraction: float):
    """``poly`` cut by a line whose normal has direction ``angle_rad`` into (low, high),
    low (the side the normal points away from) holding ``fraction`` of the area: the
    line's offset by Brent's root search on the low side's area, to 1e-12 of the
    polygon's extent."""
    normal = (math.cos(angle_rad), math.sin(angle_rad))
    proj = np.asarray(poly.exterior.coords) @ np.asarray(normal)
    lo, hi = float(proj.min()), float(proj.max())
    target = fraction * poly.area

    def excess(c):
        return _half_planes(poly, normal, c)[0].area - target

    c = brentq(excess, lo, hi, xtol=1e-12 * max(1.0, hi - lo), rtol=4 * np.finfo(float).eps)
    return _half_planes(poly, normal, c)


def _pieces(geom) -> int:
    return len(getattr(geom, "geoms", [geom])) if not geom.is_empty else 0


def _candidate_angles(poly):
    """Normal directions (rad, in [0, pi)) of the cuts tried on ``poly``: along and across
    each edge, and every 7.5 degrees."""
    v = np.asarray(poly.exterior.coords)
    e = np.diff(v, axis=0)
    edge = np.arctan2(e[:, 1], e[:, 0])
    out = np.concatenate([edge, edge + math.pi / 2, np.arange(24) * math.pi / 24]) % math.pi
    out = np.round(out, 9) % math.pi
    return sorted(set(out.tolist()))


def equal_parts(poly, n: int, points=None, tol: float = 0.0) -> list:
    """``poly`` (a shapely polygon) cut into ``n`` parts of equal area by recursive
    bisection (the module's docstring). ``points`` (n (x, y), default the centroid n
    times) are the vehicles' reference points that steer the cuts; cuts whose transit
    sum (each point's distance to its side) is within ``tol`` of the least are equally
    good, and the most compact of them is taken. Returns n shapely geometries, in no
    vehicle's order (:func:`assign` gives that)."""
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise ModelError(f"equal_parts: n = {n!r}; give a whole number of parts >= 1")
    pts = (np.tile(np.asarray(poly.centroid.coords[0]), (n, 1)) if points is None
           else np.asarray(points, dtype=float).reshape(n, 2))
    return _bisect(poly, pts, n, tol)


def _bisect(poly, pts, k, tol):
    if k == 1:
        return [poly]
    k1 = k // 2
    cands = []
    for ang in _candidate_angles(poly if poly.geom_type == "Polygon" else poly.convex_hull):
        low, high = cut(poly, ang, k1 / k)
        order = np.argsort(pts @ np.array([math.cos(ang), math.sin(ang)]), kind="stable")
        lo_pts, hi_pts = pts[order[:k1]], pts[order[k1:]]
        transit = (sum(low.distance(shapely.Point(p)) for p in lo_pts)
                   + sum(high.distance(shapely.Point(p)) for p in hi_pts))
        split_up = _pieces(low) + _pieces(high) > 2
        cands.append((split_up, transit, low.length + high.length, low, high, lo_pts, hi_pts))
    whole = [c for c in cands if not c[0]] or cands
    least = min(c[1] for c in whole)
    _, _, _, low, high, lo_pts, hi_pts = min((c for c in whole if c[1] <= least + tol), key=lambda c: c[2])
    return _bisect(low, lo_pts, k1, tol) + _bisect(high, hi_pts, k - k1, tol)


def reference_points(vehicles, length_unit_m):
    """Per vehicle, its start and the point one turning radius ahead of it on its
    heading (the radius of the start's turns)."""
    out = []
    for v in vehicles:
        rho = _radius(v, length_unit_m)
        out.append(((v.x0, v.y0), (v.x0 + rho * math.cos(v.heading0), v.y0 + rho * math.sin(v.heading0))))
    return out


def _radius(v, length_unit_m):
    return v.speed(length_unit_m) / (TURN_SHARE * turn_rate(v))


def transit_costs(vehicles, parts, length_unit_m) -> np.ndarray:
    """(vehicles x parts) transit costs: the distance from a vehicle's start to the part
    plus that from one turning radius ahead of it."""
    refs = reference_points(vehicles, length_unit_m)
    return np.array([[sum(p.distance(shapely.Point(q)) for q in pair) for p in parts] for pair in refs])


def assign(vehicles, parts, length_unit_m) -> list:
    """The part of each vehicle (a list in the vehicles' order): the assignment of least
    total :func:`transit_costs`."""
    rows, cols = linear_sum_assignment(transit_costs(vehicles, parts, length_unit_m))
    return [parts[c] for _, c in sorted(zip(rows, cols))]


def split_area(mission) -> list:
    """The part of ``mission``'s area of each of its vehicles (shapely geometries, in
    the vehicles' order): :func:`equal_parts` steered by the points one turning radius
    ahead of the starts, cuts within one turning radius of transit counted equal, then
    :func:`assign`."""
    vs, unit = mission.vehicles, mission.length_unit_m
    ahead = [q for _, q in reference_points(vs, unit)]
    tol = max(_radius(v, unit) for v in vs)
    parts = equal_parts(polygon_of(mission.area), len(vs), ahead, tol)
    return assign(vs, parts, unit)


class _Outline:
    """A shapely polygon as :func:`~infmcm.mcm.lawnmower.lanes` reads an area."""

    def __init__(self, poly):
        self.poly = poly

    def outline(self):
        return np.asarray(self.poly.exterior.coords)[:-1]


def _main_piece(part):
    """The largest polygon of a part (a cut of a non-convex area may leave several)."""
    pieces = list(getattr(part, "geoms", [part]))
    return max(pieces, key=lambda g: g.area)


def long_axis(poly) -> float:
    """The direction (rad) of the longer side of ``poly``'s minimum rotated rectangle."""
    v = np.asarray(shapely.minimum_rotated_rectangle(poly).exterior.coords)
    e = np.diff(v[:3], axis=0)
    k = int(np.argmax(np.hypot(e[:, 0], e[:, 1])))
    return float(math.atan2(e[k, 1], e[k, 0]))


def part_path(vehicle, part, length_s: float, length_unit_m: float, min_spacing: float) -> list:
    """The pieces (kappa, length) of ``vehicle``'s start path over ``part``: the lanes
    along the part's long axis at the regular spacing H / m of the fewest lanes m (at
    most those of ``min_spacing``) whose path, transit included, is at least
    ``length_s`` long; flown again from its end while it is shorter."""
    poly = _main_piece(part)
    angle = long_axis(poly)
    along = np.array([math.cos(angle), math.sin(angle)])
    across = np.array([-along[1], along[0]])
    w = np.asarray(poly.exterior.coords) @ across
    H = float(w.max() - w.min())
    rho = _radius(vehicle, length_unit_m)
    pose = (vehicle.x0, vehicle.y0, vehicle.heading0)
    area = _Outline(poly)
    most = max(1, int(math.ceil(H / min_spacing - 1e-9)))
    for m in range(1, most + 1):
        block = lanes(area, H / m, angle)
        pieces = vehicle_path(pose, block, along, across, rho)
        if sum(p[1] for p in pieces) >= length_s:
            return pieces
    while sum(p[1] for p in pieces) < length_s:  # the densest pattern again, from its end
        pieces = pieces + vehicle_path(dubins.end_pose(pose, pieces), block, along, across, rho)
    return pieces


def split_track(mission, mission_time_s: float, n: int = 400) -> Track:
    """The split start of ``mission`` for ``mission_time_s``: each vehicle's
    :func:`part_path` over its part of :func:`split_area`, sampled at ``n`` times; the
    lanes are at most the sweep width apart. The heading is read along the path at the
    vehicle's speed; the turn rate is its derivative, the rudder the one Nomoto steering
    needs for it (within 0.9 x the rudder bound), the positions the trapezoid on the
    headings from the start, as :func:`infmcm.mcm.guess.spiral` builds its tracks."""
    tf = float(mission_time_s)
    t = np.linspace(0.0, tf, n)
    unit = mission.length_unit_m
    W = mission.sweep_width()
    states = []
    for v, part in zip(mission.vehicles, split_area(mission)):
        V = v.speed(unit)
        pieces = part_path(v, part, V * tf, unit, W)
        psi = dubins.poses((v.x0, v.y0, v.heading0), pieces, V * t)[2]
        states.append(states_from_headings(v, t, psi, V))
    return Track(t, states, tf)


def spiral_shares(mission) -> bool:
    """Whether the interleaved spiral already gives every vehicle its share: all start
    inside the area, at one point, with headings spread evenly (2 pi / n apart, within
    :data:`HEADING_TOL`), so that their spirals, arms n W apart, interleave, and the
    spirals fit the area (:func:`spiral_fit` at least :data:`SPIRAL_FIT`). One vehicle
    inside the area always does: it has the whole area to itself."""
    vs = mission.vehicles
    law = mission.area.distribution()
    if not np.all(law.contains(np.array([[v.x0, v.y0] for v in vs]))):
        return False
    if len(vs) == 1:
        return True
    if any(math.hypot(v.x0 - vs[0].x0, v.y0 - vs[0].y0) > 1e-9 for v in vs):
        return False
    h = np.sort(np.mod([v.heading0 for v in vs], 2 * math.pi))
    gaps = np.diff(np.concatenate((h, [h[0] + 2 * math.pi])))
    if not np.all(np.abs(gaps - 2 * math.pi / len(vs)) <= HEADING_TOL):
        return False
    return spiral_fit(mission) >= SPIRAL_FIT


def spiral_fit(mission) -> float:
    """The fraction of the disc of the area's size about the first vehicle's start that
    lies in the area: about the share of the fleet's spirals (which sweep such a disc
    before they sweep the area) that is search, not open water."""
    poly = polygon_of(mission.area)
    v = mission.vehicles[0]
    disc = shapely.Point(v.x0, v.y0).buffer(math.sqrt(poly.area / math.pi), 256)
    return float(shapely.intersection(disc, poly).area / disc.area)


def start_kind(mission, start: str) -> str:
    """The start a fixed-time solve without a plan takes: ``start`` ('spiral' or
    'split'), or for 'auto' the spiral where :func:`spiral_shares`, else the split."""
    if start not in STARTS:
        raise ModelError(f"start {start!r}: choose one of {', '.join(map(repr, STARTS))}")
    if start != "auto":
        return start
    return "spiral" if spiral_shares(mission) else "split"


__all__ = ["HEADING_TOL", "SPIRAL_FIT", "STARTS", "TURN_SHARE", "assign", "cut", "equal_parts", "long_axis",
           "part_path", "polygon_of", "reference_points", "split_area", "split_track",
           "spiral_fit", "spiral_shares", "start_kind", "transit_costs"]
