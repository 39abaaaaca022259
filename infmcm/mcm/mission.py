"""Search missions: minimum mission time subject to a residual-risk bound.

    min T_f   subject to   E_w[ exp(-T_f * integral_0^1 sum_v gamma_v(tau, w) dtau) ] <= R

with, for each vehicle v, the Nomoto dynamics in normalised time tau = t / T_f
(d/dtau = T_f d/dt), gamma_v = sonar rate x Dom(w, psi_v) (sea floor), and w the mine
position, uniform on the search area. The model is written with the public DSL only.

:meth:`SearchMission.solve` optimises; :meth:`SearchMission.evaluate` computes the
residual risk of a given track on a given sea floor without optimising (the paper's
case 2), with numpy, on its own time grid and samples, after simulating the vehicles
under the track's rudder. Every solved plan is validated that way
(:meth:`SearchMission.validate`): a fresh sample set at least 20 times larger and a
time grid at least 5 times finer than the optimiser's.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..dsl import (Constraint, InfiniteModel, InfiniteParameter, InfiniteVar, Interval,
                   Objective, Parameter, RandomParameter, Uniform, Var, deriv, exp, expect,
                   integral)
from ..errors import ModelError
from ..sampling import MonteCarlo, SampleRule, Sobol
from ..transcribe.options import Collocation
from .seafloor import SeaFloor
from .sensor import ForwardLookingSonar
from .vehicle import NomotoVehicle


@dataclass(frozen=True)
class BoxArea:
    """The rectangle low[0] <= x <= high[0], low[1] <= y <= high[1], in length units."""

    low: tuple = (5.0, 5.0)
    high: tuple = (25.0, 25.0)

    def __post_init__(self):
        Uniform(self.low, self.high)  # validates finiteness and ordering, names the fault
        if len(self.low) != 2:
            raise ModelError("BoxArea: low and high are (x, y) pairs")

    def distribution(self):
        return Uniform(self.low, self.high)

    @property
    def size(self) -> float:
        return float((self.high[0] - self.low[0]) * (self.high[1] - self.low[1]))

    def outline(self):
        (x0, y0), (x1, y1) = self.low, self.high
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


@dataclass
class Track:
    """Vehicle tracks on a time grid: ``times_s`` (N,), and per vehicle arrays (N,) of
    x, y (length units), psi (rad), r (rad/s), u (rad). ``rudder_hold`` says how the
    rudder is read between grid points when the track is simulated: 'linear' or
    'right' (held constant on (t_k-1, t_k], as backward differences assume)."""

    times_s: np.ndarray
    states: list  #: per vehicle: dict with x, y, psi, r, u
    mission_time_s: float
    rudder_hold: str = "linear"

    def rudder(self, v: int):
        t = self.times_s
        u = np.asarray(self.states[v]["u"])
        mask = np.isfinite(u)
        t, u = t[mask], u[mask]
        if self.rudder_hold == "right":
            def f(s):
                k = min(int(np.searchsorted(t, s, side="left")), len(t) - 1)
                return u[k]
            return f
        return lambda s: float(np.interp(s, t, u))


@dataclass
class Evaluation:
    """A residual-risk estimate: ``risk`` = mean over samples of exp(-exposure), its
    standard error and 95 % interval, on ``n_samples`` fresh samples and ``n_time`` time
    points; ``per_sample`` holds each sample's point, exposure and non-detection."""

    risk: float
    stderr: float
    ci95: tuple
    n_samples: int
    n_time: int
    seed: int
    seconds: float
    per_sample: object = None


@dataclass
class MissionResult:
    """A solved (or evaluated) mission: the solver's results, the track, the in-sample
    risk and the validation."""

    mission: "SearchMission"
    results: object
    track: Track
    risk_in_sample: float
    validation: Evaluation | None = None
    seconds: dict = field(default_factory=dict)

    @property
    def mission_time_s(self) -> float:
        return self.track.mission_time_s


class SearchMission:
    """A search mission: area, vehicles, sensor, sea floor, requested residual risk.

    ``heading_bound`` (rad) bounds each heading to heading0 +- heading_bound (needed for
    the wrapped-Gaussian ripple function, whose number of terms follows from it).
    ``tf_bounds`` bounds the mission time in seconds.
    """

    def __init__(self, area=None, vehicles=None, sensor=None, seafloor=None, risk=0.1,
                 length_unit_m=100.0, heading_bound=6 * math.pi, tf_bounds=(60.0, 36000.0),
                 name="search-mission"):
        self.area = area if area is not None else BoxArea()
        self.vehicles = tuple(vehicles) if vehicles is not None else (NomotoVehicle(),)
        if not self.vehicles:
            raise ModelError("SearchMission needs at least one vehicle")
        for v in self.vehicles:
            if not isinstance(v, NomotoVehicle):
                raise ModelError(f"SearchMission vehicles must be NomotoVehicle, got {v!r}")
        self.sensor = sensor if sensor is not None else ForwardLookingSonar(length_unit_m=length_unit_m)
        if not math.isclose(self.sensor.length_unit_m, length_unit_m):
            raise ModelError(
                f"the sensor's length unit ({self.sensor.length_unit_m} m) differs from the "
                f"mission's ({length_unit_m} m); give both the same"
            )
        self.seafloor = seafloor if seafloor is not None else SeaFloor.flat()
        if not (isinstance(risk, (int, float)) and 0 < risk < 1):
            raise ModelError(f"requested risk must be a probability in (0, 1), got {risk!r}")
        self.risk = float(risk)
        self.length_unit_m = float(length_unit_m)
        if not heading_bound > 0:
            raise ModelError("heading_bound must be positive (radians)")
        self.heading_bound = float(heading_bound)
        try:
            lo, hi = (float(b) for b in tf_bounds)
        except (TypeError, ValueError):
            raise ModelError(f"tf_bounds {tf_bounds!r} must be a pair (lower, upper) of seconds") from None
        if not 0 < lo < hi:
            raise ModelError(f"tf_bounds {tf_bounds} must satisfy 0 < lower < upper")
        self.tf_bounds = (float(lo), float(hi))
        self.name = name

    # ------------------------------------------------------------------ the model
    def heading_bounds(self, v: NomotoVehicle):
        return (v.heading0 - self.heading_bound, v.heading0 + self.heading_bound)

    def exposure_rate(self, states, wx, wy, seafloor=None):
        """sum_v gamma_v: DSL expressions or numpy arrays alike. ``states`` is a list
        of (x, y, psi) per vehicle; ripple factors are lifted per vehicle when given."""
        floor = self.seafloor if seafloor is None else seafloor
        total = 0.0
        for v, (x, y, psi, ripple_terms) in zip(self.vehicles, states):
            g = self.sensor.rate(x, y, psi, wx, wy)
            if floor.zones:
                g = g * floor.dom(wx, wy, psi, self.heading_bounds(v), ripples=ripple_terms)
            total = total + g
        return total

    def build(self, mode="min_time", mission_time_s=None) -> InfiniteModel:
        """The InfiniteModel of this mission, one state set per vehicle.

        ``mode="min_time"``: min T_f subject to risk <= requested (T_f a variable).
        ``mode="min_risk"``: min risk at the fixed mission time ``mission_time_s``
        (T_f a Parameter: change ``m.tf.value`` and solve again).
        The risk expression is ``m.risk_expr`` in both.
        """
        if mode not in ("min_time", "min_risk"):
            raise ModelError(f"SearchMission.build mode {mode!r}: choose 'min_time' or 'min_risk'")
        m = InfiniteModel(self.name)
        m.tau = InfiniteParameter(Interval(0.0, 1.0))
        m.w = RandomParameter(self.area.distribution())
        tf0 = self.initial_mission_time() if mission_time_s is None else float(mission_time_s)
        if mode == "min_time":
            m.tf = Var(bounds=self.tf_bounds, start=tf0)
        else:
            m.tf = Parameter(tf0)
        guess = self.initial_track(n=400, mission_time_s=tf0)
        states = []
        unit = self.length_unit_m
        for k, v in enumerate(self.vehicles, start=1):
            g = guess.states[k - 1]
            ts = guess.times_s / guess.mission_time_s

            def start_of(key, ts=ts, g=g):
                return lambda tau: float(np.interp(tau, ts, g[key]))

            lo, hi = self.heading_bounds(v)
            x = m.add(f"x{k}", InfiniteVar(m.tau, start=start_of("x")))
            y = m.add(f"y{k}", InfiniteVar(m.tau, start=start_of("y")))
            psi = m.add(f"psi{k}", InfiniteVar(m.tau, bounds=(lo, hi), start=start_of("psi")))
            rmax = v.turn_rate_max
            r = m.add(f"r{k}", InfiniteVar(m.tau, bounds=None if rmax is None else (-rmax, rmax),
                                           start=start_of("r")))
            # The rudder is held constant on each element: a rudder free at every
            # collocation point lets the optimiser exploit the stiff Nomoto dynamics
            # (T = 0.5 s against elements of tens of seconds) between grid points.
            u = m.add(f"u{k}", InfiniteVar(m.tau, bounds=(-v.rudder_max, v.rudder_max),
                                           start=start_of("u"), piecewise="constant"))
            rhs = v.rhs((x, y, psi, r), u, unit)
            for name, var, f in (("x", x, rhs[0]), ("y", y, rhs[1]), ("psi", psi, rhs[2]), ("r", r, rhs[3])):
                m.add(f"d{name}{k}", Constraint(deriv(var, m.tau) == m.tf * f))
            for name, var, val in (("x", x, v.x0), ("y", y, v.y0), ("psi", psi, v.heading0), ("r", r, v.turn_rate0)):
                m.add(f"{name}{k}_0", Constraint(var(0.0) == val))
            ripple_terms = None
            if self.seafloor.zones:
                ripple_terms = []
                for j, z in enumerate(self.seafloor.zones, start=1):
                    rv = m.add(f"ripple{k}_{j}", InfiniteVar(
                        m.tau, start=lambda tau, z=z, s=start_of("psi"), b=(lo, hi): float(z.ripple(s(tau), b))))
                    m.add(f"ripple{k}_{j}_def", Constraint(rv == z.ripple(psi, (lo, hi))))
                    ripple_terms.append(rv)
            states.append((x, y, psi, ripple_terms))
        gamma = self.exposure_rate(states, m.w[0], m.w[1])
        # The exposure (expected number of detections) is integral_0^T gamma dt =
        # integral_0^1 T gamma dtau; keeping T inside the integral gives the lifted
        # exposures their natural scale and keeps d exp(-E)/dE in [-1, 0].
        risk = expect(exp(-integral(m.tf * gamma, m.tau, name="exposure")), m.w, name="risk")
        m.risk_expr = risk
        if mode == "min_time":
            m.risk = Constraint(risk <= self.risk)
            m.obj = Objective(m.tf, sense="min")
        else:
            m.obj = Objective(risk, sense="min")
        return m

    # ------------------------------------------------------------------ initial guess
    def sweep_width(self) -> float:
        """Effective sweep width W (length units) of the sensor on a flat floor:
        W = integral over lateral offset of (1 - exp(-exposure of a straight pass))."""
        v = self.vehicles[0]
        V = v.speed(self.length_unit_m)
        reach = 10.0  # length units, far beyond the sonar's range
        xs = np.linspace(-reach, reach, 801)
        lat = np.linspace(-reach, reach, 801)
        X, L = np.meshgrid(xs, lat, indexing="ij")
        rate = self.sensor.rate(X, np.zeros_like(X), np.zeros_like(X), np.zeros_like(X), L)
        dt = (xs[1] - xs[0]) / V
        exposure = np.trapezoid(rate, dx=dt, axis=0)
        return float(np.trapezoid(1.0 - np.exp(-exposure), lat))

    def initial_mission_time(self) -> float:
        V = self.vehicles[0].speed(self.length_unit_m)
        t = (1.0 - self.risk) * self.area.size / (self.sweep_width() * V * len(self.vehicles))
        return float(np.clip(1.1 * t, *self.tf_bounds))

    def initial_track(self, n=400, mission_time_s=None) -> Track:
        """An n-arm Archimedean spiral from each vehicle's start, arm spacing n x W, laid
        out by integrating the Nomoto kinematics (so the guess satisfies the dynamics)."""
        tf = self.initial_mission_time() if mission_time_s is None else mission_time_s
        W = self.sweep_width()
        nveh = len(self.vehicles)
        b = nveh * W / (2 * math.pi)
        t = np.linspace(0.0, tf, n)
        states = []
        for v in self.vehicles:
            V = v.speed(self.length_unit_m)
            s0 = (W / 2) ** 2 / (2 * b)
            theta = np.sqrt(2 * (s0 + V * t) / b) - math.sqrt(2 * s0 / b)
            psi = v.heading0 + theta
            r = np.gradient(psi, t)
            u = (v.T * np.gradient(r, t) + r) / v.K
            u = np.clip(u, -0.9 * v.rudder_max, 0.9 * v.rudder_max)
            dt = np.diff(t)
            x = v.x0 + np.concatenate(([0.0], np.cumsum(V * 0.5 * (np.cos(psi[1:]) + np.cos(psi[:-1])) * dt)))
            y = v.y0 + np.concatenate(([0.0], np.cumsum(V * 0.5 * (np.sin(psi[1:]) + np.sin(psi[:-1])) * dt)))
            states.append({"x": x, "y": y, "psi": psi, "r": r, "u": u})
        return Track(t, states, tf)

    # ------------------------------------------------------------------ solve
    def solve(self, n_time=None, n_samples=512, seed=0, time=None, samples=None,
              options=None, warm_start=None, progress=True, validate=True,
              validation_factor=(20, 5), time_limit=None, check=False,
              strategy="time_search", risk_band=0.03, time_tol=0.005, max_steps=8, log=None):
        """Plan the mission; returns a :class:`MissionResult`.

        ``strategy="time_search"`` (default): minimise the risk at a fixed mission time
        T, and search T until the minimised in-sample risk lies in [(1 - risk_band) R, R]
        for the requested R, or until the smallest T meeting R and the largest T missing
        it are within ``time_tol`` (relative) of each other; the result is the plan of
        the smallest T found that meets R. Each T starts from the spiral laid for it.
        ``strategy="direct"``: one solve of min T s.t. risk <= R. On the paper's case 1
        the direct form led IPOPT into infeasible iterates with T far below any
        feasible time in every trial, from the spiral and from a converged fixed-time
        plan; the fixed-time problems converged (compare with
        ``benchmarks/mission_strategies.py``).

        The time grid defaults to Radau collocation with ``n_time`` elements (2 points
        each); the samples to a scrambled Sobol' rule of ``n_samples`` points.
        """
        if strategy not in ("time_search", "direct"):
            raise ModelError(f"strategy {strategy!r}: choose 'time_search' or 'direct'")
        if time is None:
            time = Collocation(nfe=n_time or 40, ncp=2)
        if samples is None:
            samples = Sobol(n_samples, seed=seed)
        if not isinstance(samples, SampleRule):
            raise ModelError("samples must be a SampleRule")
        opts = {"max_iter": 1500, "mu_strategy": "adaptive", "tol": 1e-6}
        opts.update(options or {})
        t0 = _time.perf_counter()
        ws = warm_start.results if isinstance(warm_start, MissionResult) else warm_start
        kw = dict(time=time, samples=samples, options=opts, progress=progress,
                  time_limit=time_limit, check=check)
        history = []
        if strategy == "direct":
            model = self.build("min_time")
            res = model.solve(warm_start=ws, **kw)
            chosen = (model, res)
            history.append((float(res.value(model.tf)), self._risk_of(res, model), res))
            met = res.success
        else:
            tf = self.initial_mission_time()
            if isinstance(warm_start, MissionResult):
                tf = warm_start.mission_time_s
            target = self.risk * (1.0 - risk_band / 2)
            chosen, met, first = None, False, True
            for step in range(max_steps):
                tf = float(np.clip(tf, *self.tf_bounds))
                # Each mission time starts from the spiral laid for that time (or, first,
                # from the given warm start): warm starts from other times were measured
                # to trap IPOPT in worse local minima (risk not decreasing with time).
                model = self.build("min_risk", mission_time_s=tf)
                res = model.solve(warm_start=ws if first else None, **kw)
                first = False
                R = self._risk_of(res, model)
                history.append((tf, R, res))
                if log:
                    log(f"  time search step {step + 1}: T = {tf:.2f} s, minimised risk "
                        f"{R:.4f} ({res.ipopt_status}, {res.iterations} iterations)")
                if res.success and R <= self.risk and (chosen is None or tf < chosen[2]):
                    chosen = (model, res, tf)
                if res.success and (1.0 - risk_band) * self.risk <= R <= self.risk:
                    chosen, met = (model, res, tf), True
                    break
                lo = [t for t, r, x in history if x.success and r > self.risk and chosen and t < chosen[2]]
                if chosen is not None and lo and chosen[2] - max(lo) <= time_tol * chosen[2]:
                    met = True  # the minimum time is bracketed to within time_tol
                    break
                tf = self._next_time(history, target)
            if chosen is None:
                chosen = (model, history[-1][2], tf)
            chosen = chosen[:2]
        model, res = chosen
        seconds = {"solve_total": _time.perf_counter() - t0}
        track = self.track_from(res, model, time)
        out = MissionResult(self, res, track, self._risk_of(res, model), seconds=seconds)
        out.model = model
        out.history = [(t, r, x.ipopt_status, x.iterations) for t, r, x in history]
        out.iterations_total = sum(x.iterations for _, _, x in history)
        out.converged = bool(met) and res.success
        if validate:
            n_val = validation_factor[0] * samples.n
            n_t = validation_factor[1] * len(track.times_s)
            out.validation = self.evaluate(track, n_samples=n_val, n_time=n_t, seed=seed + 10_000_019)
        return out

    @staticmethod
    def _risk_of(res, model):
        try:
            return float(res.value(model.risk_expr))
        except Exception:  # no finite point to evaluate at
            return float("nan")

    def _next_time(self, history, target):
        """Next mission time: regula falsi on log(risk) inside the bracket of the smallest
        time meeting the risk and the largest missing it; before a bracket exists, the
        exponential model risk = exp(-c T) through the last point."""
        pts = [(t, r) for t, r, res in history if res.success and np.isfinite(r) and 0 < r < 1]
        t_last = history[-1][0]
        if not pts:
            return 1.2 * t_last
        above = [p for p in pts if p[1] > self.risk]
        below = [p for p in pts if p[1] <= self.risk]
        if above and below:
            lo = max(above)  # largest time still missing the risk
            hi = min(below)  # smallest time meeting it
            if lo[0] < hi[0]:
                f = (math.log(target) - math.log(lo[1])) / (math.log(hi[1]) - math.log(lo[1]))
                f = float(np.clip(f, 0.1, 0.9))
                return lo[0] + f * (hi[0] - lo[0])
        t2, r2 = pts[-1]
        new = t2 * math.log(target) / math.log(r2)
        return float(np.clip(new, 0.75 * t2, 1.35 * t2))

    def track_from(self, res, model, time) -> Track:
        tf = float(res.value(model.tf))
        tau = res.supports(model.tau)
        states = []
        for k in range(1, len(self.vehicles) + 1):
            st = {key: res.value(model.component(f"{key}{k}")).astype(float) for key in ("x", "y", "psi", "r", "u")}
            # the rudder at tau = 0 enters no collocation equation: it carries no information
            if isinstance(time, Collocation):
                st["u"][0] = np.nan
            states.append(st)
        # piecewise-constant rudder: on (t_k-1, t_k] it takes the value at t_k
        hold = "right" if (isinstance(time, Collocation) or time.scheme == "backward") else "linear"
        return Track(tau * tf, states, tf, rudder_hold=hold)

    # ------------------------------------------------------------------ evaluate
    def simulate(self, track: Track, n_time: int) -> Track:
        """Re-integrate every vehicle under the track's rudder on a grid of n_time points."""
        t = np.linspace(0.0, track.mission_time_s, n_time)
        states = []
        for k, v in enumerate(self.vehicles):
            y = v.simulate(t, track.rudder(k), self.length_unit_m)
            u = np.array([track.rudder(k)(s) for s in t])
            states.append({"x": y[0], "y": y[1], "psi": y[2], "r": y[3], "u": u})
        return Track(t, states, track.mission_time_s, rudder_hold="linear")

    def evaluate(self, track: Track, seafloor=None, n_samples=4000, n_time=1000, seed=1,
                 rule=None, simulate=True, chunk=2000) -> Evaluation:
        """Residual risk of ``track`` on ``seafloor`` (default: the mission's), by numpy:
        the vehicles are re-simulated under the track's rudder on ``n_time`` points, the
        exposure integrated by the trapezoidal rule, the risk averaged over fresh samples."""
        t0 = _time.perf_counter()
        fine = self.simulate(track, n_time) if simulate else track
        rule = rule if rule is not None else MonteCarlo(n_samples, seed=seed)
        s = rule.samples(self.area.distribution())
        floor = self.seafloor if seafloor is None else seafloor
        t = fine.times_s
        exposure = np.empty(s.n)
        for a in range(0, s.n, chunk):
            wx = s.points[a:a + chunk, 0][None, :]
            wy = s.points[a:a + chunk, 1][None, :]
            states = [(st["x"][:, None], st["y"][:, None], st["psi"][:, None], None) for st in fine.states]
            g = self.exposure_rate(states, wx, wy, seafloor=floor)
            exposure[a:a + chunk] = np.trapezoid(g, t, axis=0)
        q = np.exp(-exposure)
        risk = float(np.sum(s.weights * q))
        # i.i.d. sampling error; for randomised QMC use independent replicates instead
        stderr = float(np.std(q, ddof=1) / math.sqrt(s.n)) if s.n > 1 else float("nan")
        import pandas as pd

        per = pd.DataFrame({"wx": s.points[:, 0], "wy": s.points[:, 1], "weight": s.weights,
                            "exposure": exposure, "non_detection": q})
        return Evaluation(risk, stderr, (risk - 1.96 * stderr, risk + 1.96 * stderr), s.n,
                          len(t), getattr(rule, "seed", -1), _time.perf_counter() - t0, per)

    def with_seafloor(self, seafloor) -> "SearchMission":
        out = SearchMission(self.area, self.vehicles, self.sensor, seafloor, self.risk,
                            self.length_unit_m, self.heading_bound, self.tf_bounds, self.name)
        return out


__all__ = ["BoxArea", "Evaluation", "MissionResult", "SearchMission", "Track"]
