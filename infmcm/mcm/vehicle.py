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
