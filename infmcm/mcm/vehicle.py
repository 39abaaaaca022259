"""Autonomous underwater vehicles with first-order Nomoto steering dynamics.

    dx/dt = V cos(psi),  dy/dt = V sin(psi),  dpsi/dt = r,  dr/dt = (K u - r) / T

x, y in length units (default 100 m), V in length units per second (the speed in m/s
divided by the unit), psi the heading from the x axis and r the turn rate (rad, rad/s),
u the rudder angle (rad), the control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError


def _finite(owner, name, v, positive=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{owner}.{name} = {v!r} must be a finite number")
    if positive and not v > 0:
        raise ModelError(f"{owner}.{name} = {v!r} must be positive")


@dataclass(frozen=True)
class NomotoVehicle:
    """A vehicle: speed V (m/s), Nomoto gain K (1/s) and time constant T (s), rudder bound
    |u| <= rudder_max_deg, optional turn-rate bound |r| <= turn_rate_max_deg_s, start state
    (x0, y0) in length units, heading0 and turn_rate0 in rad and rad/s.

    Defaults are the paper's: V = 2.5 m/s, K = 5 1/s, T = 0.5 s; the rudder bound (30 deg)
    is ours, the paper gives none. With K = 5 a 30 deg rudder allows turn rates near
    2.6 rad/s; ``turn_rate_max_deg_s`` bounds that where a coarse grid would otherwise let a
    vehicle spin between two grid points.
    """

    speed_mps: float = 2.5
    K: float = 5.0
    T: float = 0.5
    rudder_max_deg: float = 30.0
    turn_rate_max_deg_s: float | None = None
    x0: float = 14.5
    y0: float = 15.0
    heading0: float = 0.0
    turn_rate0: float = 0.0

    def __post_init__(self):
        for name in ("speed_mps", "K", "T", "rudder_max_deg"):
            _finite("NomotoVehicle", name, getattr(self, name), positive=True)
        for name in ("x0", "y0", "heading0", "turn_rate0"):
            _finite("NomotoVehicle", name, getattr(self, name))
        if self.turn_rate_max_deg_s is not None:
            _finite("NomotoVehicle", "turn_rate_max_deg_s", self.turn_rate_max_deg_s, positive=True)

    @property
    def rudder_max(self) -> float:
        return math.radians(self.rudder_max_deg)

    @property
    def turn_rate_max(self) -> float | None:
        return None if self.turn_rate_max_deg_s is None else math.radians(self.turn_rate_max_deg_s)

    def speed(self, length_unit_m: float) -> float:
        """V in length units per second."""
        return self.speed_mps / length_unit_m

    def rhs(self, state, u, length_unit_m):
        """d(x, y, psi, r)/dt; works on DSL expressions and numpy arrays alike."""
        from ..dsl import cos, sin

        x, y, psi, r = state
        V = self.speed(length_unit_m)
        return (V * cos(psi), V * sin(psi), r, (self.K * u - r) / self.T)

    def simulate(self, times_s, rudder, length_unit_m, rtol=1e-9, atol=1e-10):
        """Integrate the dynamics under ``rudder(t)`` (a callable of seconds, in rad) and
        return the states (4, len(times_s)) at ``times_s``."""
        from scipy.integrate import solve_ivp

        V = self.speed(length_unit_m)

        def f(t, s):
            u = float(rudder(t))
            return [V * math.cos(s[2]), V * math.sin(s[2]), s[3], (self.K * u - s[3]) / self.T]

        times_s = np.asarray(times_s, dtype=float)
        sol = solve_ivp(
            f, (times_s[0], times_s[-1]),
            [self.x0, self.y0, self.heading0, self.turn_rate0],
            t_eval=times_s, rtol=rtol, atol=atol, method="DOP853",
            max_step=max((times_s[-1] - times_s[0]) / 2000, 1e-3),
        )
        if not sol.success:
            raise ModelError(f"simulating the vehicle failed: {sol.message}")
        return sol.y

    def simulate_held(self, times_s, knot_t, knot_u, hold, length_unit_m, piece_s=1.0, nodes=10):
        """:meth:`simulate` for a rudder given by knots (``knot_t`` s, ``knot_u`` rad):
        ``hold`` 'right', u_k on (t_k-1, t_k] (u_0 before the first knot, the last
        after), or 'linear', interpolated (constant beyond the ends), as
        :meth:`Track.rudder <infmcm.mcm.mission.Track.rudder>` reads them. On each piece
        between the output times and the knots (cut to at most ``piece_s`` seconds) the
        rudder is affine, so the turn rate and the heading are closed-form
        (r' = (K u - r) / T); x and y integrate V cos(psi), V sin(psi) by
        Gauss-Legendre with ``nodes`` points a piece. Agrees with :meth:`simulate` to
        its tolerance (tests) at a fraction of its cost; returns (4, len(times_s))."""
        times = np.asarray(times_s, dtype=float)
        kt = np.asarray(knot_t, dtype=float)
        ku = np.asarray(knot_u, dtype=float)
        if hold not in ("right", "linear"):
            raise ModelError(f"simulate_held hold = {hold!r}: choose 'right' or 'linear'")
        if kt.ndim != 1 or kt.shape != ku.shape or kt.size == 0 or not np.all(np.isfinite(ku)):
            raise ModelError("simulate_held: give the rudder as matching, finite knot arrays")
        if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
            raise ModelError("simulate_held: times_s must increase strictly, at least two of them")
        B = np.union1d(times, kt[(kt > times[0]) & (kt < times[-1])])
        steps = np.maximum(1, np.ceil(np.diff(B) / piece_s).astype(int))
        if np.any(steps > 1):  # split long pieces evenly
            B = np.concatenate([np.linspace(a, b, s, endpoint=False) for a, b, s
                                in zip(B[:-1], B[1:], steps)] + [B[-1:]])
        a, b = B[:-1], B[1:]
        h = b - a
        if hold == "right":
            k = np.minimum(np.searchsorted(kt, 0.5 * (a + b), side="left"), kt.size - 1)
            c0, c1 = ku[k], np.zeros_like(h)
        else:
            c0 = np.interp(a, kt, ku)
            c1 = (np.interp(b, kt, ku) - c0) / h
        K, T = self.K, self.T
        # on a piece, sigma from its start: r = K c0 - K c1 T + K c1 sigma + D exp(-sigma / T),
        # D = r_a - K c0 + K c1 T; psi = psi_a + (K c0 - K c1 T) sigma + K c1 sigma^2 / 2
        # + D T (1 - exp(-sigma / T))
        e = np.exp(-h / T)
        lin, quad = K * (c0 - c1 * T), 0.5 * K * c1
        n = h.size
        D = np.empty(n)
        r = float(self.turn_rate0)
        for i in range(n):  # the turn rate's linear recursion, piece by piece
            D[i] = r - lin[i]
            r = lin[i] + K * c1[i] * h[i] + D[i] * e[i]
        dpsi = lin * h + quad * h * h + D * T * (1.0 - e)
        psi_a = self.heading0 + np.concatenate(([0.0], np.cumsum(dpsi)))
        xg, wg = np.polynomial.legendre.leggauss(nodes)
        sg = 0.5 * h[:, None] * (xg[None, :] + 1.0)  # (n, nodes)
        psi_g = (psi_a[:-1, None] + lin[:, None] * sg + quad[:, None] * sg * sg
                 + (D * T)[:, None] * (1.0 - np.exp(-sg / T)))
        V = self.speed(length_unit_m)
        half = 0.5 * V * h
        x = self.x0 + np.concatenate(([0.0], np.cumsum(half * (np.cos(psi_g) @ wg))))
        y = self.y0 + np.concatenate(([0.0], np.cumsum(half * (np.sin(psi_g) @ wg))))
        r_b = np.concatenate(([self.turn_rate0], lin + K * c1 * h + D * e))
        idx = np.searchsorted(B, times)
        return np.vstack([x[idx], y[idx], psi_a[idx], r_b[idx]])
