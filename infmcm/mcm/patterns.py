"""Starting tracks laid as search patterns (initial guesses for the optimiser).

:func:`racetrack` lays an expanding racetrack: straight legs along one heading (and its
reverse), at offsets growing alternately on both sides of the vehicle's start, joined by
turns; the vehicle follows the legs by line-of-sight guidance under its turn-rate bound,
so the guess obeys the kinematics. Laid at the heading perpendicular to a ripple field's
crests, every leg inside the field is flown at a heading where the sonar sees.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ModelError


def _chord(outline, origin, d, n, offset):
    """Parameters (t0, t1) along d of the line origin + offset n + t d inside the
    polygon ``outline`` (closed or not; the extreme crossings), or None."""
    P = np.asarray(outline, dtype=float)
    if np.allclose(P[0], P[-1]):
        P = P[:-1]
    base = origin + offset * n
    ts = []
    for a, b in zip(P, np.roll(P, -1, axis=0)):
        e = b - a
        den = d[0] * (-e[1]) - d[1] * (-e[0])
        if abs(den) < 1e-14:
            continue
        rhs = a - base
        t = (rhs[0] * (-e[1]) - rhs[1] * (-e[0])) / den
        s = (d[0] * rhs[1] - d[1] * rhs[0]) / den
        if -1e-12 <= s <= 1 + 1e-12:
            ts.append(t)
    if len(ts) < 2:
        return None
    return min(ts), max(ts)


class _Path:
    """A planar path of straight segments and circular arcs at constant speed."""

    def __init__(self, x, y, psi):
        self.x, self.y, self.psi = float(x), float(y), float(psi)
        self.pieces = []  # (x0, y0, psi0, length, curvature)

    def straight(self, length):
        if length > 1e-12:
            self._add(length, 0.0)

    def turn(self, angle, radius):
        """Turn by ``angle`` (rad, + left) on a circle of ``radius``."""
        if abs(angle) > 1e-12:
            self._add(abs(angle) * radius, math.copysign(1.0 / radius, angle))

    def _add(self, length, kappa):
        self.pieces.append((self.x, self.y, self.psi, length, kappa))
        self.x, self.y, self.psi = self._at(self.pieces[-1], length)

    @staticmethod
    def _at(piece, s):
        x0, y0, p0, _, k = piece
        if k == 0.0:
            return x0 + s * math.cos(p0), y0 + s * math.sin(p0), p0
        p = p0 + k * s
        return x0 + (math.sin(p) - math.sin(p0)) / k, y0 - (math.cos(p) - math.cos(p0)) / k, p

    def sample(self, s):
        """(x, y, psi, curvature) at arc lengths ``s`` (beyond the end: straight on)."""
        ends = np.cumsum([pc[3] for pc in self.pieces])
        out = np.empty((len(s), 4))
        for i, si in enumerate(s):
            j = int(np.searchsorted(ends, si, side="right"))
            if j >= len(self.pieces):
                x0, y0, p0 = self.x, self.y, self.psi
                d = si - (ends[-1] if len(ends) else 0.0)
                out[i] = (x0 + d * math.cos(p0), y0 + d * math.sin(p0), p0, 0.0)
                continue
            pc = self.pieces[j]
            out[i] = (*self._at(pc, si - (ends[j] - pc[3])), pc[4])
        return out

    @property
    def length(self):
        return float(sum(pc[3] for pc in self.pieces))


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def racetrack(vehicle, outline, heading_rad, spacing, mission_time_s, length_unit_m,
              n=400, index=0, fleet=1, margin=None):
    """States (dict of x, y, psi, r, u on ``n`` times over [0, mission_time_s]) of one
    vehicle flying an expanding racetrack in the polygon ``outline``.

    Leg i is a straight line at the heading ``heading_rad`` or its reverse, at offset
    sigma (-1)^i (fleet spacing (i + 1) / 2 + phase) from the line through the start;
    vehicle ``index`` of ``fleet`` has sigma = +-1 alternately (two vehicles interleave
    their legs at ``spacing``). Legs stop ``margin`` (default spacing / 4) short of the
    boundary; consecutive legs are joined by a quarter turn, a straight transit across
    and a quarter turn, on circles of the vehicle's smallest turning radius (at 90 % of
    its turn-rate bound, or of K x rudder bound); once the offsets leave the area the
    pattern runs back inwards. The rudder is u = r / K (steady turn).
    """
    if not (spacing > 0 and mission_time_s > 0 and n >= 2):
        raise ModelError(f"racetrack: spacing {spacing!r}, mission time {mission_time_s!r} and "
                         f"n {n!r} must be positive (n >= 2)")
    margin = spacing / 4 if margin is None else float(margin)
    d = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    nrm = np.array([-d[1], d[0]])
    origin = np.array([vehicle.x0, vehicle.y0], dtype=float)
    sigma = 1.0 if index % 2 == 0 else -1.0
    phase = (index // 2) * spacing / max(1, fleet)
    heading0 = np.array([math.cos(vehicle.heading0), math.sin(vehicle.heading0)])
    first_dir = 1.0 if d @ heading0 >= 0 else -1.0
    legs = []  # (offset, along-start, along-end, direction)
    for i in range(200):
        off = sigma * (-1) ** i * (fleet * spacing * (i + 1) / 2 + phase)
        ch = _chord(outline, origin, d, nrm, off)
        if ch is None or ch[1] - ch[0] <= 2 * margin:
            break
        legs.append([off, ch[0] + margin, ch[1] - margin, first_dir * (-1) ** i])
    if not legs:
        raise ModelError("racetrack: no leg fits in the area; reduce the spacing")
    back = [[o, a, b, -s] for o, a, b, s in reversed(legs[:-1])]
    legs = legs + back
    V = vehicle.speed(length_unit_m)
    rmax = vehicle.turn_rate_max if vehicle.turn_rate_max is not None else vehicle.K * vehicle.rudder_max
    rho = V / (0.9 * rmax)
    # turn positions: a leg ends where the next one can start (the nearer chord end)
    for k in range(len(legs) - 1):
        o, a, b, s = legs[k]
        o2, a2, b2, _ = legs[k + 1]
        if s > 0:
            legs[k][2] = legs[k + 1][2] = min(b, b2)
        else:
            legs[k][1] = legs[k + 1][1] = max(a, a2)
    path = _Path(origin[0], origin[1], vehicle.heading0)
    # onto the first leg: turn square to it, run across, turn onto it
    o, a, b, s = legs[0]
    across = math.atan2(*(np.sign(o) * nrm)[::-1])
    path.turn(_wrap(across - path.psi), rho)
    lateral = (np.array([path.x, path.y]) - origin) @ nrm
    path.straight(max(0.0, abs(o - lateral) - rho))
    want = math.atan2(s * d[1], s * d[0])
    path.turn(_wrap(want - path.psi), rho)
    for k, (o, a, b, s) in enumerate(legs):
        here = (np.array([path.x, path.y]) - origin) @ d
        end = b if s > 0 else a
        path.straight(max(0.0, s * (end - here)))
        if k + 1 == len(legs) or path.length > V * mission_time_s:
            break
        o2 = legs[k + 1][0]
        side = math.copysign(1.0, o2 - o)
        turn = _wrap(math.atan2(*(side * nrm)[::-1]) - path.psi)
        path.turn(turn, rho)
        path.straight(max(0.0, abs(o2 - o) - 2 * rho))
        path.turn(turn, rho)
    t = np.linspace(0.0, mission_time_s, n)
    pts = path.sample(V * t)
    st = {"x": pts[:, 0], "y": pts[:, 1], "psi": pts[:, 2], "r": V * pts[:, 3]}
    st["u"] = st["r"] / vehicle.K
    return t, st


__all__ = ["racetrack"]
