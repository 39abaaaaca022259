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

import functools
import math
import os
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..dsl import (Constraint, InfiniteModel, InfiniteParameter, InfiniteVar, Interval,
                   Objective, Parameter, RandomParameter, Uniform, Var, cos, deriv, exp, expect,
                   integral, sin)
from ..dsl.measures import INTEGRAL_NODES
from ..errors import ModelError
from ..sampling import MonteCarlo, SampleRule, Sobol
from ..transcribe.kernels import KERNEL_HESSIANS
from ..transcribe.options import Collocation
from ..transcribe.quadrature import cumulative_matrix
from .seafloor import SeaFloor
from .sensor import ForwardLookingSonar
from .patterns import racetrack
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

    def enlarged(self, factor: float) -> "BoxArea":
        """The box scaled by ``factor`` about its centre (the relaxation strategy)."""
        if not factor > 0:
            raise ModelError(f"BoxArea.enlarged: factor {factor!r} must be positive")
        c = 0.5 * (np.asarray(self.low, float) + np.asarray(self.high, float))
        h = 0.5 * factor * (np.asarray(self.high, float) - np.asarray(self.low, float))
        return BoxArea(tuple(c - h), tuple(c + h))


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

    def rudder_knots(self, v: int):
        """(times s, rudder rad) of vehicle v's rudder where it is given (finite)."""
        u = np.asarray(self.states[v]["u"], dtype=float)
        mask = np.isfinite(u)
        return np.asarray(self.times_s, dtype=float)[mask], u[mask]

    def rudder_at(self, v: int, times_s) -> np.ndarray:
        """Vehicle v's rudder at ``times_s`` as :meth:`rudder` reads it, vectorised."""
        return self.rudder(v)(np.asarray(times_s, dtype=float))

    def rudder(self, v: int):
        """Vehicle v's rudder as a function of seconds (a float, or an array of them)
        under ``rudder_hold``: 'right', u_k on (t_k-1, t_k] (the first value before the
        first point, the last after the last); 'linear', interpolated."""
        t, u = self.rudder_knots(v)
        if self.rudder_hold == "right":
            last = len(t) - 1
            return lambda s: u[np.minimum(np.searchsorted(t, s, side="left"), last)]
        return lambda s: np.interp(s, t, u)

    def truncated(self, end_s: float) -> "Track":
        """The first ``end_s`` seconds of this track (states interpolated at the cut;
        the rudder read as the track holds it): a plan that ends earlier, with the same
        dynamics up to the cut."""
        end_s = float(end_s)
        if not 0.0 < end_s <= self.mission_time_s:
            raise ModelError(f"Track.truncated: end {end_s} s is outside (0, {self.mission_time_s}] s")
        t = self.times_s
        keep = t < end_s
        times = np.concatenate((t[keep], [end_s]))
        states = []
        for k, st in enumerate(self.states):
            out = {key: np.interp(times, t, np.asarray(st[key], dtype=float))
                   for key in ("x", "y", "psi", "r")}
            out["u"] = self.rudder_at(k, times)
            states.append(out)
        return Track(times, states, end_s, rudder_hold="linear")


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
    rule: str = ""  #: the sample rule and its replicates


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


#: Strategies of :meth:`SearchMission.solve` for the minimum mission time.
STRATEGIES = ("shorten", "time_search", "direct")
#: How the optimisation model steers: 'nomoto' (states x, y, psi, r; dr/dt = (K u - r)/T)
#: or 'quasi_steady' (r = K u; states x, y, psi), see :class:`SearchMission`.
STEERING = ("quasi_steady", "nomoto")
#: starting-track patterns of :meth:`SearchMission.initial_track`
GUESSES = ("spiral", "racetrack")
#: How the model holds each vehicle's ripple factor Ripple_z(psi), see :class:`SearchMission`.
RIPPLES = ("inline", "lifted")
#: How :meth:`SearchMission.solve` makes a plan meet the risk on fresh samples.
MEET = ("tighten", "relax", None)
#: How a solve that starts from a plan (a cut, a stretched warm start) is started, see
#: :meth:`SearchMission.solve`.
PLAN_STARTS = ("interpolated", "collocated")

#: How a 'shorten' search ends (SearchMission.solve's ``finish``).
FINISHES = ("cut", "secant")

#: SearchMission.solve's default ``retarget``: plans from half the asked in-sample risk
#: up are validated within a pass and judged on fresh samples. Since 2026-12-18 (None,
#: no checks, before): on the paper's four optimised cases 20-46 % less compute for
#: missions 0.6-3.9 % longer (README, *Search missions*).
RETARGET = 0.5

#: (iterations, factor): a re-optimisation of a cut plan stops once, after at least that
#: many IPOPT iterations, its in-sample risk is above factor x the risk asked: it has
#: lost the plan it started from (:meth:`SearchMission.solve`'s ``abandon``).
ABANDON = (40, 3.0)


#: IPOPT options of every fixed-time solve of :meth:`SearchMission.solve`, under its
#: ``options`` (which override them).
IPOPT_OPTIONS = {"max_iter": 1500, "mu_strategy": "adaptive", "tol": 1e-6}

#: The Hessian the risk kernel hands IPOPT in the solves of :meth:`SearchMission.solve`
#: (``kernel_hessian``: one for every solve, or (solves from the spiral, solves from a
#: plan); :func:`infmcm.solve.solve`). 'exact': ('saddle_free', 'exact') took 16-59 %
#: less compute over seeds of the paper's cases but gave two vehicles 5 % longer
#: missions (README, *Transcription*, "The saddle-free Hessian and the formed states
#: out of the NLP").
KERNEL_HESSIAN = "exact"

#: The first solve's mission time (:meth:`SearchMission.initial_mission_time`) over the
#: sweep-width time (1 - R) A / (W V n) (:meth:`SearchMission.sweep_time`). 0.95 since
#: 2026-12-18 (1.1 before): the paper's case 1 ends near 0.87-0.90 x the sweep-width
#: time, and a first plan nearer to it leaves fewer cuts (README, *Search missions*).
START_MARGIN = 0.95

#: The long start of a continuation (:func:`~infmcm.mcm.cases.continuation_case`):
#: its time factor x this x the sweep-width time (the first solve's margin before
#: 2026-12-18, so that the continuations' starts did not move with it).
CONTINUATION_MARGIN = 1.1

#: The default time grid's fewest elements, whatever the mission time.
MIN_ELEMENTS = 40

#: The default time grid's longest element (s): 100 m of track at 2.5 m/s, a 120-degree
#: turn at 3 deg/s. On the paper's cases 1 and 3 (one vehicle) 40 s elements gave shorter
#: missions in fewer IPOPT iterations than 60 s ones (README, ``benchmarks/solve_options.py
#: --sets e60,default``).
ELEMENT_S = 40.0


def default_grid(mission_time_s: float, element_s: float = ELEMENT_S) -> Collocation:
    """The default time grid of a fixed-time solve: Radau collocation with 2 points per
    element, max(MIN_ELEMENTS, ceil(T / element_s)) elements, so that none is longer than
    ``element_s`` seconds."""
    return Collocation(nfe=max(MIN_ELEMENTS, int(math.ceil(mission_time_s / element_s - 1e-9))), ncp=2)


class SearchMission:
    """A search mission: area, vehicles, sensor, sea floor, requested residual risk.

    ``heading_bound`` (rad) bounds each heading to heading0 +- heading_bound (needed for
    the wrapped-Gaussian ripple function, whose number of terms follows from it).
    ``tf_bounds`` bounds the mission time in seconds.

    ``steering`` says how the optimisation model turns a vehicle. 'nomoto' (default): the
    paper's dpsi/dt = r, dr/dt = (K u - r) / T with the rudder u held on each element.
    'quasi_steady': r = K u, the Nomoto lag dropped, the turn-rate bound
    |r| <= r_max read as |u| <= r_max / K. The lag (T = 0.5 s) is far below an element
    (a minute on the default grids) and makes the transcribed dynamics stiff (T_f / T in
    the Jacobian, near 5000); plans are validated by re-simulating the full Nomoto model
    under their rudder either way, so the lag's effect is in every validated risk.

    ``ripples`` says how a rippled floor's heading factor Ripple_z(psi) enters the model.
    'inline' (default): as an expression of the heading inside the exposure's integrand;
    the measure kernel evaluates it once per time point (it does not depend on the
    sample), and adds no kernel input (per vehicle and time point: the heading with
    ``solve(kernel_states="integrated")``, the default; x, y, psi with "inputs").
    'lifted': one variable per vehicle, zone and time point, defined by its own
    equation: cheaper for the Pyomo forms of the measure (``measure_form="lift"`` or
    ``"expand"``, which would repeat the sum for every sample), but each variable is one
    more input of the kernel (with two zones 3 instead of 1, or 5 instead of 3 with
    "inputs"; the dense Hessian block grows with the square).

    ``exposure_nodes`` says where the exposure integral is summed (``integral(...,
    nodes=...)``): 'scheme' (default), at every Radau point with the collocation weights;
    'ends', by the trapezoid on the element ends, half the kernel's time points (the
    dynamics keep their collocation): an iteration costs well under half, the
    in-sample risk is a coarser estimate, and the validation, on its own finer grid,
    says by how much (README, Exposure quadrature).
    """

    def __init__(self, area=None, vehicles=None, sensor=None, seafloor=None, risk=0.1,
                 length_unit_m=100.0, heading_bound=6 * math.pi, tf_bounds=(60.0, 36000.0),
                 name="search-mission", steering="nomoto", guess="spiral", ripples="inline",
                 exposure_nodes="scheme"):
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
        if steering not in STEERING:
            raise ModelError(f"SearchMission steering = {steering!r}: choose one of "
                             f"{', '.join(map(repr, STEERING))}")
        self.steering = steering
        if guess not in GUESSES:
            raise ModelError(f"SearchMission guess = {guess!r}: choose one of {', '.join(map(repr, GUESSES))}")
        self.guess = guess
        if ripples not in RIPPLES:
            raise ModelError(f"SearchMission ripples = {ripples!r}: choose one of "
                             f"{', '.join(map(repr, RIPPLES))}")
        self.ripples = ripples
        if exposure_nodes not in INTEGRAL_NODES:
            raise ModelError(f"SearchMission exposure_nodes = {exposure_nodes!r}: choose one of "
                             f"{', '.join(map(repr, INTEGRAL_NODES))}")
        self.exposure_nodes = exposure_nodes

    # ------------------------------------------------------------------ the model
    def heading_bounds(self, v: NomotoVehicle):
        return (v.heading0 - self.heading_bound, v.heading0 + self.heading_bound)

    def exposure_rate(self, states, wx, wy, seafloor=None, heading_bounds=None):
        """sum_v gamma_v: DSL expressions or numpy arrays alike. ``states`` is a list
        of (x, y, psi, ripple_terms) per vehicle, ripple_terms the lifted ripple factors
        of that vehicle, one per zone, or None to compute them from psi.
        ``heading_bounds``: (psi_min, psi_max) per vehicle for the ripple's terms
        (default :meth:`heading_bounds`; numeric headings extend them to their values)."""
        floor = self.seafloor if seafloor is None else seafloor
        if heading_bounds is None:
            heading_bounds = [self.heading_bounds(v) for v in self.vehicles]
        total = 0.0
        for v, (x, y, psi, ripple_terms), hb in zip(self.vehicles, states, heading_bounds):
            g = self.sensor.rate(x, y, psi, wx, wy)
            if floor.zones:
                g = g * floor.dom(wx, wy, psi, hb, ripples=ripple_terms)
            total = total + g
        return total

    def build(self, mode="min_time", mission_time_s=None, guess=None) -> InfiniteModel:
        """The InfiniteModel of this mission, one state set per vehicle.

        ``mode="min_time"``: min T_f subject to risk <= requested (T_f a variable).
        ``mode="min_risk"``: min risk at the fixed mission time ``mission_time_s``
        (T_f a Parameter: change ``m.tf.value`` and solve again).
        The risk expression is ``m.risk_expr`` in both. ``guess`` (a :class:`Track`)
        gives the start values, read on its own time fraction t / T; by default the
        spiral of :meth:`initial_track` laid for the mission time.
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
        if guess is None:
            guess = self.initial_track(n=400, mission_time_s=tf0)
        elif not isinstance(guess, Track) or len(guess.states) != len(self.vehicles):
            raise ModelError(f"SearchMission.build guess must be a Track of {len(self.vehicles)} vehicle(s)")
        states = []
        unit = self.length_unit_m
        for k, v in enumerate(self.vehicles, start=1):
            g = guess.states[k - 1]
            ts = guess.times_s / guess.mission_time_s

            def start_of(key, ts=ts, g=g):
                vals = np.asarray(g[key], dtype=float)
                ok = np.isfinite(vals)  # a collocated rudder has no value at tau = 0
                return lambda tau: float(np.interp(tau, ts[ok], vals[ok]))

            lo, hi = self.heading_bounds(v)
            x = m.add(f"x{k}", InfiniteVar(m.tau, start=start_of("x")))
            y = m.add(f"y{k}", InfiniteVar(m.tau, start=start_of("y")))
            psi = m.add(f"psi{k}", InfiniteVar(m.tau, bounds=(lo, hi), start=start_of("psi")))
            rmax = v.turn_rate_max
            # The rudder is held constant on each element: a rudder free at every
            # collocation point lets the optimiser exploit the stiff Nomoto dynamics
            # (T = 0.5 s against elements of tens of seconds) between grid points.
            if self.steering == "quasi_steady":
                # r = K u: the turn rate follows the rudder at once (the lag T is far
                # below an element); the turn-rate bound becomes a rudder bound
                umax = v.rudder_max if rmax is None else min(v.rudder_max, rmax / v.K)
                u = m.add(f"u{k}", InfiniteVar(m.tau, bounds=(-umax, umax), start=start_of("u"),
                                               piecewise="constant"))
                dyn = ((("x", x, v.x0), v.speed(unit) * cos(psi)),
                       (("y", y, v.y0), v.speed(unit) * sin(psi)),
                       (("psi", psi, v.heading0), v.K * u))
            else:
                r = m.add(f"r{k}", InfiniteVar(m.tau, bounds=None if rmax is None else (-rmax, rmax),
                                               start=start_of("r")))
                u = m.add(f"u{k}", InfiniteVar(m.tau, bounds=(-v.rudder_max, v.rudder_max),
                                               start=start_of("u"), piecewise="constant"))
                rhs = v.rhs((x, y, psi, r), u, unit)
                dyn = tuple(zip((("x", x, v.x0), ("y", y, v.y0), ("psi", psi, v.heading0),
                                 ("r", r, v.turn_rate0)), rhs))
            for (name, var, val), f in dyn:
                m.add(f"d{name}{k}", Constraint(deriv(var, m.tau) == m.tf * f))
                m.add(f"{name}{k}_0", Constraint(var(0.0) == val))
            ripple_terms = None
            if self.seafloor.zones and self.ripples == "lifted":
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
        risk = expect(exp(-integral(m.tf * gamma, m.tau, name="exposure", nodes=self.exposure_nodes)),
                      m.w, name="risk")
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
        V = self.vehicles[0].speed(self.length_unit_m)
        if type(self.sensor).__hash__ in (None, object.__hash__):
            return _sweep_width.__wrapped__(self.sensor, V)  # no value hash: not kept
        return _sweep_width(self.sensor, V)

    def sweep_time(self) -> float:
        """(1 - R) A / (W V n): the time in which n vehicles at speed V sweep the fraction
        1 - R of the area A with the flat-floor sweep width W (s)."""
        V = self.vehicles[0].speed(self.length_unit_m)
        return (1.0 - self.risk) * self.area.size / (self.sweep_width() * V * len(self.vehicles))

    def initial_mission_time(self, margin=None) -> float:
        """``margin`` (default :data:`START_MARGIN`) x :meth:`sweep_time`, within
        ``tf_bounds``: the first solve's mission time."""
        margin = START_MARGIN if margin is None else margin
        if not (isinstance(margin, (int, float)) and margin > 0):
            raise ModelError(f"initial_mission_time margin = {margin!r}; give a positive factor, e.g. 1.1")
        return float(np.clip(margin * self.sweep_time(), *self.tf_bounds))

    def initial_track(self, n=400, mission_time_s=None, pattern=None) -> Track:
        """The starting track for ``mission_time_s``: ``pattern`` 'spiral' (an n-arm
        Archimedean spiral from each vehicle's start, arm spacing n x W) or 'racetrack'
        (:func:`~infmcm.mcm.patterns.racetrack`, legs perpendicular to the first ripple
        zone's crests, or along the first vehicle's heading on a flat floor, spaced W);
        default the mission's ``guess``. Both follow the vehicle kinematics, so the guess
        satisfies the dynamics. On the paper's case 3 the spiral was the better start
        (``benchmarks/case3_starts.py``, README), so it stays the default."""
        tf = self.initial_mission_time() if mission_time_s is None else mission_time_s
        pattern = self.guess if pattern is None else pattern
        if pattern not in GUESSES:
            raise ModelError(f"initial_track pattern {pattern!r}: choose 'spiral' or 'racetrack'")
        W = self.sweep_width()
        nveh = len(self.vehicles)
        if pattern == "racetrack":
            zones = self.seafloor.zones
            heading = (zones[0].crest_angle_rad + math.pi / 2) if zones else self.vehicles[0].heading0
            states, t = [], None
            for k, v in enumerate(self.vehicles):
                t, st = racetrack(v, self.area.outline(), heading, W, tf, self.length_unit_m,
                                  n=n, index=k, fleet=nveh)
                states.append(st)
            return Track(t, states, tf)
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
              strategy="shorten", risk_band=0.03, time_tol=0.005, max_steps=8, log=None,
              measure_form="auto", meet="tighten", meet_rounds=3, relax_step=0.05,
              meet_max_samples=None, start_time_s=None, element_s=ELEMENT_S, warm_options=None,
              early_stop=None, kernel_states="integrated", blas_threads=1, plan_start="interpolated",
              eliminate_derivatives=True, retarget=RETARGET, finish="secant", abandon=ABANDON,
              kernel_hessian=KERNEL_HESSIAN):
        """Plan the mission; returns a :class:`MissionResult`.

        ``meet`` says how the plan is made to meet the requested risk R on fresh samples,
        not only on the ones it was fitted to (validation on, see below): after a pass,
        while the validated upper 95 % bound exceeds R, up to ``meet_rounds`` more passes
        are made. 'tighten' (default): the next pass asks for the in-sample risk
        R - gap, the gap being the last pass's validated upper bound minus its in-sample
        risk, starting from the plans found so far. The gap is split in two: the plan
        re-evaluated on its own samples but on the validation's finer, re-simulated time
        grid gives the part due to the time grid; the rest is due to the samples (the
        plan fitted to its sample set, and the validation's own error). When the sample
        part is the larger, the next pass also doubles the samples (up to
        ``meet_max_samples``, default 4 x the first pass's), since more samples is what
        shrinks that part, and asks R - (time-grid part + sample part / 2) instead: the
        plan's fit to its samples shrinks as 1 / n (on the paper's cases the whole gap
        went from 0.029-0.047 on 512 samples to 0.013-0.021 on 1024, README); should the
        next pass miss R all the same, the round after measures its gap again. Otherwise
        it refines the time grid 1.5 x (``element_s`` / 1.5,
        or ``n_time`` x 1.5; at most 4 x the first pass's elements; not a given ``time``).
        A gap that leaves no target above R / 4 gets the target R / 4 with that
        refinement (the next round measures the gap again); when neither the samples nor
        the grid can be refined any more, the rounds stop there, reported as not met.
        'relax' (the follow-up paper's relaxation): the next pass optimises
        on the search area enlarged by ``relax_step`` more (about its centre, k x
        relax_step after k rounds), validated on the real area. None: one pass. Each
        round is validated on its own fresh samples (seeds differ), so the reported
        validation is independent of the choice it ends; ``result.risk_met`` says
        whether the bound is at or below R, ``result.rounds`` lists the rounds as
        (asked risk, T, in-sample risk, validated upper bound, iterations, samples,
        time points).

        ``strategy="shorten"`` (default): see :meth:`_shorten`; solve at one time, cut
        the plan where its risk is met, re-optimise the cut plan, repeat (the strategies
        are compared on the paper's case 1 by ``benchmarks/mission_strategies.py``).
        ``strategy="time_search"``: minimise the risk at a fixed mission time
        T, and search T until the minimised in-sample risk lies in [(1 - risk_band) R, R]
        for the requested R, or until the smallest T meeting R and the largest T missing
        it are within ``time_tol`` (relative) of each other; the result is the plan of
        the smallest T found that meets R. Each T starts from the spiral laid for it.
        ``strategy="direct"``: one solve of min T s.t. risk <= R. On the paper's case 1
        the direct form led IPOPT into infeasible iterates with T far below any
        feasible time in every trial, from the spiral and from a converged fixed-time
        plan; the fixed-time problems converged (compare with
        ``benchmarks/mission_strategies.py``).

        The time grid: Radau collocation with 2 points per element; ``n_time`` elements
        when given, else each fixed-time solve at mission time T gets
        max(MIN_ELEMENTS, ceil(T / element_s)) elements (MIN_ELEMENTS = 40), so that an
        element stays shorter than ``element_s`` seconds (default ``ELEMENT_S`` = 40 s:
        100 m at 2.5 m/s, a 120-degree turn at 3 deg/s) as the strategy changes T; a given ``time`` is used as it is. The samples: a
        scrambled Sobol' rule of ``n_samples`` points, or the rule ``samples``.

        ``warm_options``: IPOPT options added to ``options`` for the solves that start
        from a plan rather than from the spiral (the cut re-optimisations of 'shorten'),
        e.g. a monotone barrier from a small mu_init; default none (the same options for
        every solve). ``benchmarks/solve_options.py`` compares some.

        ``start_time_s``: the mission time of the first solve when there is no warm
        start (default :meth:`initial_mission_time`, from the flat-floor sweep width);
        with 'shorten', a long start time that meets the risk easily is cut down.

        ``kernel_states`` (:func:`infmcm.solve.solve`): 'integrated' (default), the risk
        kernel forms x and y from the headings (one input per vehicle and time point);
        'driven', the headings too, from the rudders (one input per vehicle and element,
        through the steering's linear ODEs); 'inputs', x, y and the heading are all
        inputs (the path before 2026-12-17). The log's first line of each pass says which
        inputs the kernel got.
        ``eliminate_derivatives`` (:func:`infmcm.solve.solve`): True (default), the
        derivative values leave the NLP, substituted by their discretisation equations;
        False keeps them as IPOPT variables (the form before 2026-12-18).
        ``blas_threads``: the BLAS threads while IPOPT runs (:func:`infmcm.solve.solve`,
        default 1; None leaves them).
        ``kernel_hessian`` (:func:`infmcm.solve.solve`): the Hessian the risk kernel hands
        IPOPT, 'exact' (the kernel's own) or 'saddle_free' (its dense Hessian with the
        eigenvalues' absolute values), one for every solve or a pair (the solves from
        the spiral, the solves from a plan: a cut, a stretched warm start, a
        continuation's earlier stage). Default ``KERNEL_HESSIAN`` = 'exact'.
        ('saddle_free', 'exact') took 16-59 % less compute over seeds of the paper's
        four optimised cases, with missions 0.6-1.9 % shorter on one vehicle and 5 %
        longer on two (README, *Transcription*, "The saddle-free Hessian and the formed
        states out of the NLP").

        ``plan_start``: how a solve that starts from a plan (a cut, or a stretched warm
        start) gets its start values on its own time grid. 'interpolated' (default): the
        plan's states and rudder interpolated at the grid's points, which violates the
        grid's collocation equations where the grids differ; 'collocated': one rudder
        per element of the grid, the one that ends the element on the plan's heading,
        and the states solved from the grid's discretised dynamics under it
        (:meth:`collocated_track`; Radau grids, others keep 'interpolated'), so that the
        start violates no equation (the derivatives at tau = 0 aside, which no
        collocation equation ties). Not the default: over eight seeds of the paper's case
        1 its missions came out 0.4 % longer, in 10 % more iterations (README).

        ``early_stop`` (with 'shorten', validation and meeting rounds left): in each pass
        that another round may follow, every accepted plan whose in-sample risk is at
        least ``early_stop`` x the pass's asked risk is validated at once (as the pass's
        validation would be, the same seed) until one misses: the first whose upper
        bound misses R stops the pass there and the next round starts, instead of
        shortening plans that the next round's lower target would lengthen again; while
        they meet R, the pass goes on. The validation of the plan it stops at is the
        pass's own, so only the checks of plans that met R cost an evaluation each
        (before 2026-12-18 only the first such plan was checked). None (default): every
        pass runs to the end (``benchmarks/solve_options.py --sets noretarget,early``
        compares them; ``early_stop`` needs ``retarget=None``).

        ``retarget`` (default ``RETARGET`` = 0.5; with 'shorten' and validation on,
        whatever ``meet``):
        in every pass, each converged plan whose in-sample risk r lies between
        ``retarget`` x the in-sample risk asked at that point and R is validated at once
        (as the pass's validation would be, the same seed), accepted when the
        validation's upper bound u meets R (not by r), and the pass asks R r / u in
        sample from then on (within [R / 4, R]): the gap between the in-sample and the
        fresh risk, measured on the pass's own plans, as a ratio; on the paper's case 1
        (one vehicle, seed 0) log(u / r) stayed within 0.27-0.33 from the pass's second
        plan on. So a pass ends at a plan that meets R on fresh samples, and the meeting
        rounds (which also double the samples) are seldom needed; the plan kept is one
        the validation accepted, whose evaluation is the pass's validation. The
        missions come out a little longer than with more samples' rounds: on the
        paper's four optimised cases 20-46 % less compute for missions 0.6-3.9 % longer
        (README, *Search missions*, "Judging plans on fresh samples within a pass",
        ``benchmarks/pass_gaps.py`` for the gaps). None: plans are judged by their in-sample risk
        and validated at the pass's end (the default before 2026-12-18). Not with
        ``early_stop`` (give ``retarget=None`` with it).

        ``finish`` (with 'shorten'): 'secant' (default): when the cut of the last plan
        would shorten it by under ``time_tol`` while its in-sample risk is below
        (1 - ``risk_band``) x the asked risk, the next time is where the line through
        the last two accepted plans' (T, log risk) reaches the target (at most 5 %
        shorter), instead of stopping there: a re-optimised plan's risk at a shorter time
        is lower than the cut plan's, so cuts stop with room to spare. 'cut': stop
        there (the default before 2026-12-18).

        ``abandon`` (with 'shorten'; default ``ABANDON`` = (40, 3.0)): (k, f): a
        re-optimisation that starts from a cut plan (whose in-sample risk is at the
        target) is stopped once, after k or more IPOPT iterations, its iterate's in-sample
        risk is above f x the risk asked, and counts as a plan that missed: on the
        paper's case 1 every such solve of 24 runs went on for 155-425 iterations and
        ended above the asked risk (README, *Search missions*). None never stops one.
        """
        if start_time_s is not None and not (isinstance(start_time_s, (int, float))
                                             and self.tf_bounds[0] <= start_time_s <= self.tf_bounds[1]):
            raise ModelError(f"start_time_s = {start_time_s!r}: give seconds within the mission's "
                             f"tf_bounds {self.tf_bounds}")
        if strategy not in STRATEGIES:
            raise ModelError(f"strategy {strategy!r}: choose one of {', '.join(map(repr, STRATEGIES))}")
        if meet not in MEET:
            raise ModelError(f"meet {meet!r}: choose one of {', '.join(map(repr, MEET))}")
        if not (isinstance(meet_rounds, int) and meet_rounds >= 0):
            raise ModelError(f"meet_rounds = {meet_rounds!r}: give a whole number >= 0")
        if not 0 < relax_step < 1:
            raise ModelError(f"relax_step = {relax_step!r}: give a fraction in (0, 1), e.g. 0.05")
        if warm_options is not None and not isinstance(warm_options, dict):
            raise ModelError(f"warm_options = {warm_options!r}: give a dict of IPOPT options, "
                             "e.g. {'mu_strategy': 'monotone', 'mu_init': 1e-4}")
        if not (isinstance(element_s, (int, float)) and element_s > 0):
            raise ModelError(f"element_s = {element_s!r}: give the longest element in seconds, e.g. 40")
        if plan_start not in PLAN_STARTS:
            raise ModelError(f"plan_start {plan_start!r}: choose one of {', '.join(map(repr, PLAN_STARTS))}")
        if early_stop is not None and not (isinstance(early_stop, (int, float)) and 0 < early_stop <= 1):
            raise ModelError(f"early_stop = {early_stop!r}: give a fraction of the asked risk in (0, 1], "
                             "e.g. 0.85, or None")
        if retarget is not None and not (isinstance(retarget, (int, float)) and 0 < retarget <= 1):
            raise ModelError(f"retarget = {retarget!r}: give a fraction of the asked risk in (0, 1], "
                             "e.g. 0.5, or None")
        kernel_hessian = self._hessian_pair(kernel_hessian)
        if finish not in FINISHES:
            raise ModelError(f"finish {finish!r}: choose one of {', '.join(map(repr, FINISHES))}")
        if abandon is not None:
            try:
                k_ab, f_ab = abandon
                ok_ab = isinstance(k_ab, int) and k_ab >= 1 and float(f_ab) > 1.0
            except (TypeError, ValueError):
                ok_ab = False
            if not ok_ab:
                raise ModelError(f"abandon = {abandon!r}: give (iterations >= 1, factor > 1), e.g. "
                                 f"{ABANDON}, or None")
        if retarget is not None and early_stop is not None:
            raise ModelError(f"retarget = {retarget!r} and early_stop = {early_stop!r}: choose one, "
                             "e.g. retarget=None with early_stop (both validate plans within a pass; "
                             "early_stop ends the pass at a miss, retarget judges plans on fresh "
                             "samples and lowers the pass's in-sample target; retarget is the default)")
        kw = dict(element_s=float(element_s), n_time=n_time, n_samples=n_samples, seed=seed,
                  time=time, samples=samples, options=options, progress=progress,
                  validation_factor=validation_factor, time_limit=time_limit, check=check,
                  strategy=strategy, risk_band=risk_band, time_tol=time_tol, max_steps=max_steps,
                  log=log, measure_form=measure_form, start_time_s=start_time_s,
                  warm_options=warm_options, kernel_states=kernel_states, blas_threads=blas_threads,
                  plan_start=plan_start, eliminate_derivatives=eliminate_derivatives, finish=finish,
                  abandon=abandon, kernel_hessian=kernel_hessian)
        rule = samples if samples is not None else Sobol(n_samples, seed=seed)
        if not isinstance(rule, SampleRule):
            raise ModelError("samples must be a SampleRule")
        max_n = 4 * rule.n if meet_max_samples is None else int(meet_max_samples)
        kw["samples"] = rule
        t0 = _time.perf_counter()

        def early(k, pass_rule, asked):
            if not (validate and strategy == "shorten"):
                return {}
            if retarget is not None:
                check, box = self._retarget_check(k, pass_rule, asked, seed, validation_factor, retarget)
                return {"retarget_check": check, "early": box}
            if not (meet is not None and k < meet_rounds and early_stop is not None):
                return {}
            check, box = self._early_check(k, pass_rule, asked, seed, validation_factor, early_stop)
            return {"early_check": check, "early": box}

        first = early(0, rule, self.risk)
        out = self._solve_pass(warm_start=warm_start, validate=validate, validation_seed=0, **first, **kw)
        out.samples = rule
        rounds = [out]
        plans = list(out.plans)
        if validate and meet is not None:
            for k in range(1, meet_rounds + 1):
                last = rounds[-1]
                if not (last.results.success and last.converged) or last.validation.ci95[1] <= self.risk:
                    break  # met, or the pass did not reach the risk in sample: nothing to meet
                if meet == "tighten":
                    gap = last.validation.ci95[1] - last.risk_in_sample
                    asked = self.risk - gap
                    # the gap's time-grid part: the same samples on the validation's grid
                    fine = self.evaluate(last.track, rule=rule, replicates=1,
                                         n_time=validation_factor[1] * len(last.track.times_s)).risk
                    grid_part, sample_part = fine - last.risk_in_sample, last.validation.ci95[1] - fine
                    more, scaled = "", ""
                    if sample_part > grid_part:
                        if 2 * rule.n <= max_n:
                            n_was = rule.n
                            rule = rule.with_n(2 * rule.n)
                            more = f"; {rule.n} samples"
                            # the optimiser's fit to its samples shrinks as 1 / n: the
                            # next pass's gap is expected at grid + samples x n / 2n
                            expected = grid_part + max(sample_part, 0.0) * n_was / rule.n
                            asked = self.risk - expected
                            scaled = f", expected {expected:.4f} on {rule.n} samples"
                    elif time is None and kw["n_time"] is not None:
                        if 1.5 * kw["n_time"] <= 4 * n_time:
                            kw["n_time"] = int(math.ceil(1.5 * kw["n_time"]))
                            more = f"; {kw['n_time']} elements"
                    elif time is None and kw["element_s"] / 1.5 >= element_s / 4:
                        kw["element_s"] = kw["element_s"] / 1.5
                        more = f"; elements of at most {kw['element_s']:.1f} s"
                    floor = ""
                    if not asked > 0.25 * self.risk:
                        if not more:
                            if log:
                                log(f"  meet: the gap {gap:.4f} leaves no in-sample target above "
                                    f"{0.25 * self.risk:.4f} and the samples and the time grid are at "
                                    f"their limits; stopping")
                            break
                        # a gap this large is mostly what the refinement removes: ask the
                        # floor; the next round measures the gap again on the finer pass
                        asked, floor = 0.25 * self.risk, " (the floor 0.25 R: the gap leaves less)"
                    kw["samples"] = rule
                    sub = self._copy(risk=asked)
                    what = (f"in-sample target {asked:.4f}{floor} (gap {gap:.4f}: time grid "
                            f"{grid_part:.4f}, samples {sample_part:.4f}{scaled}){more}")
                else:
                    sub = self._copy(area=self.area.enlarged(1.0 + k * relax_step))
                    what = f"optimisation area enlarged by {100 * k * relax_step:.0f} %"
                if log:
                    log(f"  meet ({meet}) round {k + 1}: validated upper bound "
                        f"{last.validation.ci95[1]:.4f} > {self.risk:.4f}; {what}")
                more_early = early(k, rule, sub.risk)
                nxt = sub._solve_pass(warm_start=last if meet == "relax" else None, plans=plans,
                                      validate=False, validation_seed=k, **more_early, **kw)
                nxt.samples = rule
                if nxt.results.success:
                    nxt = self._revalidate(nxt, rule, rule.n, seed, validation_factor, k,
                                           more_early.get("early"))
                nxt.planned_on, nxt.mission = sub, self
                plans += nxt.plans
                rounds.append(nxt)
            good = [r for r in rounds if r.results.success and r.converged and r.validation is not None]
            ok = [r for r in good if r.validation.ci95[1] <= self.risk]
            if ok:
                out = min(ok, key=lambda r: r.mission_time_s)  # the shortest that meets R
            elif good:
                out = min(good, key=lambda r: r.validation.ci95[1])  # the closest to R
            else:
                out = rounds[0]
        if validate and out.validation is not None:
            out.risk_met = bool(out.validation.ci95[1] <= self.risk)
        out.rounds = [(getattr(r, "planned_on", r.mission).risk, r.mission_time_s, r.risk_in_sample,
                       r.validation.ci95[1] if r.validation else float("nan"),
                       r.iterations_total, r.samples.n, len(r.track.times_s)) for r in rounds]
        out.iterations_total = sum(r.iterations_total for r in rounds)
        out.history = [h for r in rounds for h in r.history]
        out.seconds["solve_total"] = _time.perf_counter() - t0
        return out

    def _revalidate(self, res, samples, n_samples, seed, validation_factor, k, early=None):
        """``res`` (planned on a copy of this mission) as a result of this mission,
        validated on this mission's area and floor with the validation seed of round k
        (or the validation ``early`` already holds for the same solve's results)."""
        for done, ev in (early or {}).get("checked", []):
            if done is res.results:
                res.validation = ev
                return res
        res.validation = self._validation(res.track, samples.n if samples is not None else n_samples,
                                          seed, validation_factor, k)
        return res

    def _validation(self, track, n, seed, validation_factor, k):
        """The validation of round k of a plan optimised on n samples."""
        return self.evaluate(track, n_samples=validation_factor[0] * n,
                             n_time=validation_factor[1] * len(track.times_s),
                             seed=seed + 10_000_019 + 7919 * k)

    def _early_check(self, k, rule, asked, seed, validation_factor, early_at):
        """The early check of round k (see :meth:`_shorten`): validate an accepted plan
        whose in-sample risk is at least ``early_at`` x the asked risk, as round k's
        validation would; the last evaluation lands in the returned dict."""
        box = {}

        def check(track, R, results):
            if not R >= early_at * asked:
                return None
            ev = self._validation(track, rule.n, seed, validation_factor, k)
            box.setdefault("checked", []).append((results, ev))
            return ev, bool(ev.ci95[1] <= self.risk)

        return check, box

    def _retarget_check(self, k, rule, asked, seed, validation_factor, at):
        """The retarget check of round k (see :meth:`solve`, ``retarget``): validate a
        converged plan whose in-sample risk r is at least ``at`` x the risk asked now and
        at most R, as round k's validation would, and return (validation, the in-sample
        risk to ask from then on: R r / u, u the validation's upper bound, within
        [R / 4, R]; whether u <= R). The evaluations land in the returned dict, for the
        pass's validation."""
        box = {}

        def check(track, r, results, now):
            if not at * now <= r <= self.risk:
                return None
            ev = self._validation(track, rule.n, seed, validation_factor, k)
            box.setdefault("checked", []).append((results, ev))
            u = ev.ci95[1]
            new = self.risk if not u > 0 else self.risk * r / u
            return ev, float(min(self.risk, max(0.25 * self.risk, new))), bool(u <= self.risk)

        return check, box

    def _copy(self, **changes):
        args = dict(area=self.area, vehicles=self.vehicles, sensor=self.sensor,
                    seafloor=self.seafloor, risk=self.risk, length_unit_m=self.length_unit_m,
                    heading_bound=self.heading_bound, tf_bounds=self.tf_bounds, name=self.name,
                    steering=self.steering, guess=self.guess, ripples=self.ripples,
                    exposure_nodes=self.exposure_nodes)
        args.update(changes)
        out = SearchMission(**args)
        out.__dict__.update({k: v for k, v in self.__dict__.items() if k not in out.__dict__})
        return out

    def _solve_pass(self, n_time=None, n_samples=512, seed=0, time=None, samples=None,
                    element_s=ELEMENT_S, options=None, warm_start=None, progress=True, validate=True,
                    validation_factor=(20, 5), time_limit=None, check=False,
                    strategy="shorten", risk_band=0.03, time_tol=0.005, max_steps=8, log=None,
                    measure_form="auto", plans=(), validation_seed=0, start_time_s=None,
                    warm_options=None, early_check=None, early=None, retarget_check=None,
                    finish="secant", kernel_states="integrated",
                    blas_threads=1, plan_start="interpolated", eliminate_derivatives=True,
                    abandon=None, kernel_hessian=KERNEL_HESSIAN):
        """One pass of :meth:`solve` (no meeting rounds). ``early_check``,
        ``retarget_check``, ``finish``: see :meth:`_shorten`; ``early`` the dict they
        fill ('checked': (results, validation) pairs), so that the pass's validation is
        not computed twice."""
        first_tf = self.initial_mission_time() if start_time_s is None else float(start_time_s)
        kernel_hessian = self._hessian_pair(kernel_hessian)
        grid_for = None
        if time is None and n_time is None:
            def grid_for(tf):
                return default_grid(tf, element_s)
            time = grid_for(first_tf)
        elif time is None:
            time = Collocation(nfe=n_time, ncp=2)
        if samples is None:
            samples = Sobol(n_samples, seed=seed)
        if not isinstance(samples, SampleRule):
            raise ModelError("samples must be a SampleRule")
        opts = {**IPOPT_OPTIONS, **(options or {})}
        t0 = _time.perf_counter()
        ws = warm_start.results if isinstance(warm_start, MissionResult) else warm_start
        kw = dict(time=time, samples=samples, options=opts, progress=progress,
                  time_limit=time_limit, check=check, measure_form=measure_form,
                  kernel_states=kernel_states, eliminate_derivatives=eliminate_derivatives,
                  kernel_hessian=kernel_hessian, grid_for=grid_for,
                  warm_options=warm_options, blas_threads=blas_threads, plan_start=plan_start)
        history = []
        if strategy == "direct":
            model = self.build("min_time", mission_time_s=first_tf)
            res = model.solve(warm_start=ws, **{k: v for k, v in kw.items()
                                                if k not in ("grid_for", "warm_options", "plan_start",
                                                             "kernel_hessian")},
                              kernel_hessian=kernel_hessian[0 if ws is None else 1])
            chosen = (model, res)
            history.append((float(res.value(model.tf)), self._risk_of(res, model), res))
            met = res.success
        elif strategy == "shorten":
            chosen, met, found = self._shorten(kw, samples, warm_start, ws, risk_band, time_tol,
                                               max_steps, history, log, time, plans, first_tf,
                                               early_check, retarget_check, finish, abandon)
        else:
            tf = first_tf
            if isinstance(warm_start, MissionResult):
                tf = warm_start.mission_time_s
            target = self.risk * (1.0 - risk_band / 2)
            chosen, met, first = None, False, True
            for step in range(max_steps):
                tf = float(np.clip(tf, *self.tf_bounds))
                # Each mission time starts from the spiral laid for that time (or, first,
                # from the given warm start): warm starts from other times were measured
                # to trap IPOPT in worse local minima (risk not decreasing with time).
                model, res, R = self._fixed_time_solve(tf, None, ws if first else None, kw,
                                                       history, log, f"time search step {step + 1}")
                first = False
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
        out.plans = found if strategy == "shorten" else []
        if validate:
            out = self._revalidate(out, samples, n_samples, seed, validation_factor, validation_seed, early)
        return out

    def _shorten(self, kw, samples, warm_start, ws, risk_band, time_tol, max_steps,
                 history, log, time, plans=(), first_tf=None, early_check=None,
                 retarget_check=None, finish="secant", abandon=None):
        """Strategy 'shorten': solve min risk at a mission time T whose plan meets the
        requested risk R; cut that plan where its in-sample risk reaches (1 - band/2) R,
        which is a plan for the shorter time with the same dynamics up to the cut;
        re-optimise at the cut time starting from it; repeat until a cut shortens the
        mission by less than ``time_tol`` (relative), or until the re-optimised cut no
        longer meets R twice running (the second try halves the cut). Every accepted plan
        meets R and each starts where the one before ended, so the search descends in
        time; the result is the shortest accepted plan. Before a first plan meets R the
        time grows by the exponential model risk = exp(-c T), from the warm start's
        track (stretched to the new time) or the spiral laid for it. ``plans`` are
        (T, track) of earlier passes: the shortest whose in-sample risk here reaches the
        target is cut there and starts the search; should its re-optimisation miss R, the
        plan is cut half as far, once, before the time grows.

        ``early_check(track, R, results)``: None, or (validation, met); a plan that
        misses on fresh samples ends the pass. ``retarget_check(track, R, results,
        asked)``, called on every converged plan: None (the plan is judged by its
        in-sample risk), or (validation, asked', met): the plan is accepted when
        ``met`` (on fresh samples), and the in-sample risk asked from then on is asked'
        (the cuts at (1 - band/2) asked'); a plan that missed on fresh samples only (its
        in-sample risk met the ask before) does not count towards the two misses that
        end the search. ``abandon`` (k, f) or None: a re-optimisation of a cut plan stops
        once, after k iterations or more, its in-sample risk is above f x the asked risk.
        Returns (chosen, met, plans found)."""
        asked = self.risk
        target = asked * (1.0 - risk_band / 2)
        pts = samples.samples(self.area.distribution())
        if isinstance(warm_start, MissionResult):
            tf, guess, start = warm_start.mission_time_s, warm_start.track, None
        else:
            tf, guess, start = (self.initial_mission_time() if first_tf is None else first_tf), None, ws
        base_guess = guess
        cuts = [(self.cut_time(tr, target, pts), T, tr) for T, tr in plans]
        cuts = [c for c in cuts if c[0] < c[1]]  # the target is reached before the end
        origin = None  # (T, track) of the earlier plan the search starts from
        from_cut = False  # guess is an accepted plan cut where it reaches the target
        if cuts:
            cut, T_o, tr = min(cuts, key=lambda c: c[0])
            tf, guess, start, origin = cut, tr.truncated(cut), None, (T_o, tr)
            from_cut = True
            if log:
                log(f"  shorten: starting from an earlier plan cut at T = {cut:.2f} s")
        found = []
        accepted = []  # (T, in-sample risk) of this pass's accepted plans
        chosen, best_track, best_tf, settled, failed = None, None, None, False, 0
        for step in range(max_steps):
            tf = float(np.clip(tf, *self.tf_bounds))
            step_kw = kw
            if abandon is not None and from_cut:
                step_kw = dict(kw, stop=self._abandon_rule(abandon, asked))
            model, res, R = self._fixed_time_solve(tf, guess, start, step_kw, history, log,
                                                   f"shorten step {step + 1}")
            if log and step_kw is not kw and "stop rule" in str(getattr(res, "message", "")):
                log(f"  shorten: {res.message}")
            start = None
            ok = res.success and np.isfinite(R) and R <= asked
            track, got = None, None
            if retarget_check is not None and res.success and np.isfinite(R):
                track = self.track_from(res, model, time)
                got = retarget_check(track, R, res, asked)
                if got is not None:
                    # validated: met on fresh samples is the test, and the ask follows the gap
                    ev, asked_now, ok = got
                    in_sample_ok = R <= asked
                    if log:
                        log(f"  shorten: T = {tf:.2f} s validated at {ev.ci95[1]:.4f} (upper bound; "
                            f"{'meets' if ok else 'misses'} the risk) for {R:.4f} in sample; "
                            f"asking {asked_now:.4f} in sample from here")
                    asked = asked_now
                    target = asked * (1.0 - risk_band / 2)
            if not ok and chosen is None and origin is not None:
                # the re-optimised cut of an earlier plan missed R: cut that plan half as
                # far (as a missed cut within a search is retried), once, before growing
                # the time from the plan laid for it
                T_o, tr = origin
                origin = None
                tf = T_o - 0.5 * (T_o - tf)
                guess, from_cut = tr.truncated(tf), True
                if log:
                    log(f"  shorten: the re-optimised cut missed the risk ({R:.4f}); the earlier "
                        f"plan cut half as far, at T = {tf:.2f} s")
                continue
            if not ok and chosen is None:
                if res.success and np.isfinite(R):
                    grow = math.log(target) / math.log(min(max(R, 1e-12), 0.999))
                    tf *= min(1.5, max(1.1, grow))
                else:
                    tf *= 1.2
                guess, from_cut = base_guess, False
                continue
            if not ok:
                # a plan that met the ask in sample but missed on fresh samples showed the
                # ask too high, not the cut too long: it does not count towards stopping
                if not (got is not None and in_sample_ok):
                    failed += 1
                if failed >= 2:
                    break
                # halve the cut: from the best plan, cut half as far
                tf = best_tf - 0.5 * (best_tf - tf)
                guess, from_cut = best_track.truncated(tf), True
                continue
            failed = 0
            chosen = (model, res)
            best_track, best_tf = (track or self.track_from(res, model, time)), tf
            found.append((tf, best_track))
            accepted.append((tf, R))
            early_got = early_check(best_track, R, res) if early_check is not None else None
            if early_got is not None:
                ev, met_fresh = early_got
                if not met_fresh:
                    if log:
                        log(f"  shorten: T = {tf:.2f} s validated at {ev.ci95[1]:.4f} (upper bound) "
                            f"above the requested risk; a meeting round follows, stopping here")
                    settled = True
                    break
            cut = self.cut_time(best_track, target, pts)
            if cut >= tf * (1.0 - time_tol) and finish == "secant" and R < (1.0 - risk_band) * asked:
                step_to = self._secant_time(accepted, target, time_tol)
                if step_to is not None:
                    if log:
                        log(f"  shorten: the cut gains under {100 * time_tol:g} % with the risk "
                            f"{R:.4f} below {(1.0 - risk_band) * asked:.4f}; the secant of the "
                            f"accepted plans' log risks over T gives T = {step_to:.2f} s")
                    cut = step_to
            if cut >= tf * (1.0 - time_tol):
                settled = True
                break
            guess, tf, from_cut = best_track.truncated(cut), cut, True
        if chosen is None:
            return (model, history[-1][2]), False, found
        if log and not settled:
            log(f"  shorten: kept T = {best_tf:.2f} s (the shortest plan meeting the risk)")
        return chosen, True, found

    @staticmethod
    def _hessian_pair(kernel_hessian):
        """``kernel_hessian`` of :meth:`solve` as (from the spiral, from a plan)."""
        pair = (kernel_hessian, kernel_hessian) if isinstance(kernel_hessian, str) else kernel_hessian
        try:
            ok = len(pair) == 2 and all(isinstance(h, str) and h in KERNEL_HESSIANS for h in pair)
        except TypeError:
            ok = False
        if not ok:
            raise ModelError(f"kernel_hessian {kernel_hessian!r}: choose one of "
                             f"{', '.join(map(repr, KERNEL_HESSIANS))}, or a pair of them (the solves "
                             f"from the spiral, the solves from a plan), e.g. {KERNEL_HESSIAN}")
        return tuple(pair)

    @staticmethod
    def _abandon_rule(abandon, asked):
        """The ``stop`` rule of a cut plan's re-optimisation (see :meth:`solve`'s
        ``abandon``)."""
        k, f = abandon
        limit = float(f) * asked

        def stop(iteration, objective, inf_pr):
            if iteration >= k and objective > limit:
                return (f"after {iteration} iterations the in-sample risk {objective:.4f} is above "
                        f"{f:g} x the {asked:.4f} asked: the re-optimisation lost the cut plan")
            return None

        return stop

    @staticmethod
    def _secant_time(accepted, target, time_tol, longest_step=0.05):
        """The mission time at which the line through the last two accepted plans'
        (T, log risk) reaches log ``target`` (the finish 'secant' of :meth:`_shorten`),
        at most ``longest_step`` (relative) and at least ``time_tol`` shorter than the
        last plan's; None when the last two plans do not show the risk rising as the
        time shrinks."""
        if len(accepted) < 2:
            return None
        (T1, r1), (T2, r2) = accepted[-2], accepted[-1]
        if not (T2 < T1 and 0 < r1 < r2 < target):
            return None
        slope = (math.log(r2) - math.log(r1)) / (T2 - T1)  # < 0
        new = T2 + (math.log(target) - math.log(r2)) / slope
        return float(min(T2 * (1.0 - time_tol), max(T2 * (1.0 - longest_step), new)))

    def _fixed_time_solve(self, tf, guess, warm, kw, history, log, label):
        """One step of a time strategy: minimise the risk at mission time ``tf`` from
        ``guess`` (a Track, or the spiral) or the ``warm`` results; record and log it."""
        kw = dict(kw)
        spiral, plan = self._hessian_pair(kw.pop("kernel_hessian", "exact"))
        kw["kernel_hessian"] = spiral if guess is None and warm is None else plan
        grid_for = kw.pop("grid_for", None)
        warm_options = kw.pop("warm_options", None)
        plan_start = kw.pop("plan_start", "interpolated")
        if guess is not None and warm_options:
            kw["options"] = {**kw["options"], **warm_options}
        if grid_for is not None:
            kw["time"] = grid_for(tf)
        grid = kw["time"]
        if (guess is not None and plan_start == "collocated" and isinstance(grid, Collocation)
                and grid.scheme == "radau"):
            guess = self.collocated_track(guess, tf, grid)
        model = self.build("min_risk", mission_time_s=tf, guess=guess)
        res = model.solve(warm_start=warm, **kw)
        R = self._risk_of(res, model)
        history.append((tf, R, res))
        if log:
            if len(history) == 1:  # the first solve of the pass says how the risk is evaluated
                for text in res.kernels.values():
                    log(f"  risk kernel: {text}")
            log(f"  {label}: T = {tf:.2f} s, minimised risk {R:.4f} "
                f"({res.ipopt_status}, {res.iterations} iterations)")
        return model, res, R

    def cumulative_risk(self, track: Track, samples) -> np.ndarray:
        """In-sample risk of the plan stopped at each of the track's times: (N,)."""
        t = track.times_s
        wx = samples.points[:, 0][None, :]
        wy = samples.points[:, 1][None, :]
        states = [(st["x"][:, None], st["y"][:, None], st["psi"][:, None], None) for st in track.states]
        g = np.broadcast_to(self.exposure_rate(states, wx, wy), (len(t), samples.n))
        dt = np.diff(t)[:, None]
        E = np.vstack([np.zeros((1, samples.n)), np.cumsum(0.5 * (g[1:] + g[:-1]) * dt, axis=0)])
        return np.exp(-E) @ samples.weights

    def cut_time(self, track: Track, target: float, samples) -> float:
        """The earliest time at which the track's in-sample risk is down to ``target``
        (log-linear between grid points); the mission time if it never is."""
        R = self.cumulative_risk(track, samples)
        t = track.times_s
        below = np.nonzero(R <= target)[0]
        if below.size == 0:
            return float(track.mission_time_s)
        k = int(below[0])
        if k == 0:
            return float(t[0])
        a, b = math.log(R[k - 1]), math.log(R[k])
        f = (math.log(target) - a) / (b - a) if b != a else 1.0
        return float(t[k - 1] + f * (t[k] - t[k - 1]))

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
            keys = ("x", "y", "psi", "u") if self.steering == "quasi_steady" else ("x", "y", "psi", "r", "u")
            st = {key: res.value(model.component(f"{key}{k}")).astype(float) for key in keys}
            if "r" not in st:
                v = self.vehicles[k - 1]
                st["r"] = v.K * st["u"]  # the turn rate the held rudder gives
                if isinstance(time, Collocation):
                    st["r"][0] = st["r"][1]
            # the rudder at tau = 0 enters no collocation equation: it carries no information
            if isinstance(time, Collocation):
                st["u"][0] = np.nan
            states.append(st)
        # piecewise-constant rudder: on (t_k-1, t_k] it takes the value at t_k
        hold = "right" if (isinstance(time, Collocation) or time.scheme == "backward") else "linear"
        return Track(tau * tf, states, tf, rudder_hold=hold)

    def collocated_track(self, track: Track, mission_time_s: float, grid: Collocation,
                         rudder="heading") -> Track:
        """A start for a solve at ``mission_time_s`` on ``grid`` (Radau collocation) that
        satisfies that grid's discretised dynamics exactly: one rudder per element, and
        the states the collocation equations' own solution under it, element after
        element from the vehicle's start (linear in the turn rate and heading given the
        rudder; x, y then explicit). The element's rudder: ``rudder`` 'heading' (default),
        the one that ends the element on ``track``'s heading at that time (within the
        rudder bounds), so that the start follows the plan's headings and with them its
        positions; 'mean', the mean of the track's held rudder (``Track.rudder``) over the
        element's time span, read through the rudder only (the headings then drift from
        the plan's as the grids' quadratures differ). Returns a Track at the grid's points."""
        if not (isinstance(grid, Collocation) and grid.scheme == "radau"):
            raise ModelError(f"collocated_track needs a Radau Collocation grid, got {grid!r}")
        if rudder not in ("heading", "mean"):
            raise ModelError(f"collocated_track rudder = {rudder!r}: choose 'heading' or 'mean'")
        from ..transcribe.pyomo_model import scheme_grid

        T = float(mission_time_s)
        stored, exact, tau_ends = scheme_grid(grid)
        # z(points) = z(start) + C z'(points), element by element (tau units)
        C = cumulative_matrix(exact, tau_ends, grid)
        pos = {p: i for i, p in enumerate(exact.tolist())}
        elements = [(pos[a], np.nonzero((exact > a) & (exact <= b))[0])
                    for a, b in zip(tau_ends[:-1].tolist(), tau_ends[1:].tolist())]
        times = T * stored  # start values are read at the points as Pyomo stores them
        frac = (np.arange(32) + 0.5) / 32  # the element mean of the rudder, midpoint rule
        states = []
        for k, v in enumerate(self.vehicles):
            hold = track.rudder(k)
            V = v.speed(self.length_unit_m)
            span = track.mission_time_s
            if rudder == "mean":
                u_el = np.array([np.mean([hold(min(t, span)) for t in T * (a + (b - a) * frac)])
                                 for a, b in zip(tau_ends[:-1], tau_ends[1:])])
            else:
                heading = np.interp(np.minimum(T * tau_ends[1:], span), track.times_s,
                                    np.asarray(track.states[k]["psi"], dtype=float))
            umax = v.rudder_max
            if v.turn_rate_max is not None:
                umax = min(umax, v.turn_rate_max / v.K)
            n = len(times)
            x, y, psi, r, u = (np.empty(n) for _ in range(5))
            x[0], y[0], psi[0], r[0], u[0] = v.x0, v.y0, v.heading0, v.turn_rate0, np.nan
            for e, (i0, sel) in enumerate(elements):
                one = np.ones(len(sel))
                A = T * C[np.ix_(sel, sel)]  # z(sel) = z(i0) + A z'(sel) on the element, seconds
                if self.steering == "quasi_steady":
                    # psi_c = psi_0 + (A 1) K u
                    free, per_u = np.zeros(len(sel)), (A @ one) * v.K
                else:
                    # r' = (K u - r) / T_n: (I + A / T_n) r = r_0 + A 1 K u / T_n, psi = psi_0 + A r
                    M = np.eye(len(sel)) + A / v.T
                    r_free, r_per_u = np.linalg.solve(M, np.column_stack((r[i0] * one, (A @ one) * v.K / v.T))).T
                    free, per_u = A @ r_free, A @ r_per_u
                if rudder == "mean":
                    ue = u_el[e]
                else:  # the element ends on the plan's heading
                    ue = float(np.clip((heading[e] - psi[i0] - free[-1]) / per_u[-1], -umax, umax))
                psi_c = psi[i0] + free + per_u * ue
                r_c = v.K * ue * one if self.steering == "quasi_steady" else r_free + r_per_u * ue
                r[sel], psi[sel], u[sel] = r_c, psi_c, ue
                x[sel] = x[i0] + A @ (V * np.cos(psi_c))
                y[sel] = y[i0] + A @ (V * np.sin(psi_c))
            states.append({"x": x, "y": y, "psi": psi, "r": r, "u": u})
        return Track(times, states, T, rudder_hold="right")

    # ------------------------------------------------------------------ evaluate
    def simulate(self, track: Track, n_time: int) -> Track:
        """Re-integrate every vehicle under the track's rudder on a grid of n_time points
        (:meth:`NomotoVehicle.simulate_held <infmcm.mcm.vehicle.NomotoVehicle.simulate_held>`:
        the steering in closed form piece by piece, the positions by Gauss-Legendre)."""
        t = np.linspace(0.0, track.mission_time_s, n_time)
        states = []
        for k, v in enumerate(self.vehicles):
            kt, ku = track.rudder_knots(k)
            y = v.simulate_held(t, kt, ku, track.rudder_hold, self.length_unit_m)
            states.append({"x": y[0], "y": y[1], "psi": y[2], "r": y[3], "u": track.rudder_at(k, t)})
        return Track(t, states, track.mission_time_s, rudder_hold="linear")

    def evaluate(self, track: Track, seafloor=None, n_samples=4000, n_time=1000, seed=1,
                 rule=None, replicates=None, simulate=True, chunk=2000, threads=None,
                 backend=None) -> Evaluation:
        """Residual risk of ``track`` on ``seafloor`` (default: the mission's): the
        vehicles are re-simulated under the track's rudder on ``n_time`` points, the
        exposure integrated by the trapezoidal rule, the risk averaged over fresh samples.

        ``backend``: 'compiled' (the default where numba imports) evaluates the exposure
        rate, the same expression the optimiser's model holds, compiled by
        :class:`~infmcm.transcribe.grid_values.GridValues` (the paper's case 1, 585 time
        points x 16384 samples: see ``benchmarks/validation_cost.py``); 'numpy' evaluates
        :meth:`exposure_rate` on numpy arrays. Both give the same risk up to rounding.

        The samples, by default: ``replicates`` (8) independent scrambles of a Sobol'
        rule of 2^k points each, at least ``n_samples`` in all. A given ``rule`` is used
        as it is (``replicates`` 1) or replicated ``replicates`` times. The standard error is the spread of the replicate means over
        sqrt(replicates) and the 95 % interval Student's t on it (valid for randomised
        QMC, where the i.i.d. formula is not). ``replicates=1`` with a Monte Carlo rule
        gives the i.i.d. error instead; a non-random rule (FixedSamples) gets no error.
        The samples are evaluated in chunks of ``chunk`` on ``threads`` threads (default:
        the machine's cores; numpy releases the GIL in its array operations; the compiled
        backend runs its loop over the time points on as many of numba's threads), each
        chunk the same arithmetic whatever the threads."""
        t0 = _time.perf_counter()
        from ..transcribe.grid_values import GridValues

        if backend is None:
            backend = "compiled" if GridValues.available() else "numpy"
        if backend not in ("compiled", "numpy"):
            raise ModelError(f"evaluate: backend = {backend!r}; choose 'compiled' or 'numpy'")
        fine = self.simulate(track, n_time) if simulate else track
        k = (8 if rule is None else 1) if replicates is None else int(replicates)
        if k < 1:
            raise ModelError(f"evaluate: replicates = {replicates!r}; give 1 or more")
        if rule is None:
            per_rep = 1 << max(0, int(math.ceil(math.log2(max(1, n_samples) / k))))
            rule = Sobol(per_rep, seed=seed)
        rules = rule.replicate(k) if k > 1 else [rule]
        floor = self.seafloor if seafloor is None else seafloor
        t = fine.times_s
        states = [(st["x"][:, None], st["y"][:, None], st["psi"][:, None], None) for st in fine.states]
        dist = self.area.distribution()
        frames, means = [], []
        if threads is None:
            threads = os.cpu_count() or 1
        if not (isinstance(threads, int) and threads >= 1):
            raise ModelError(f"evaluate: threads = {threads!r}; give a whole number >= 1")
        sets = [r.samples(dist) for r in rules]
        parts = [(i, a) for i, s in enumerate(sets) for a in range(0, s.n, chunk)]

        def part(job):
            i, a = job
            pts = sets[i].points[a:a + chunk]
            g = self.exposure_rate(states, pts[:, 0][None, :], pts[:, 1][None, :], seafloor=floor)
            return np.trapezoid(g, t, axis=0)

        if backend == "compiled":
            values, Z = self._exposure_values(floor, fine)
            dt = np.diff(t)
            q = np.zeros(len(t))  # the trapezoidal rule's weights on the fine grid
            q[:-1] += 0.5 * dt
            q[1:] += 0.5 * dt
            done = [values.integrals(Z, sets[i].points[a:a + chunk], q, chunk=chunk, threads=threads)
                    for i, a in parts]
        elif threads > 1 and len(parts) > 1:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=min(threads, len(parts))) as pool:
                done = list(pool.map(part, parts))
        else:
            done = [part(j) for j in parts]
        exposures = [np.empty(s.n) for s in sets]
        for (i, a), e in zip(parts, done):
            exposures[i][a:a + chunk] = e
        for rep, (s, exposure) in enumerate(zip(sets, exposures)):
            q = np.exp(-exposure)
            means.append(float(s.weights @ q))
            frames.append((rep, s, exposure, q))
        import pandas as pd
        from scipy import stats

        risk = float(np.mean(means))
        n_all = sum(f[1].n for f in frames)
        if k > 1:
            stderr = float(np.std(means, ddof=1) / math.sqrt(k))
            half = float(stats.t.ppf(0.975, k - 1)) * stderr
        elif isinstance(rule, MonteCarlo) and n_all > 1:
            q = frames[0][3]
            stderr = float(np.std(q, ddof=1) / math.sqrt(n_all))
            half = 1.96 * stderr
        else:
            stderr = half = float("nan")
        per = pd.concat([pd.DataFrame({"replicate": rep, "wx": s.points[:, 0], "wy": s.points[:, 1],
                                       "weight": s.weights / len(frames), "exposure": e,
                                       "non_detection": q})
                         for rep, s, e, q in frames], ignore_index=True)
        return Evaluation(risk, stderr, (risk - half, risk + half), n_all, len(t),
                          getattr(rule, "seed", -1), _time.perf_counter() - t0, per,
                          f"{len(rules)} x {rule.describe()}")

    def _exposure_values(self, floor, track):
        """(GridValues of the fleet's exposure rate on ``floor``, the track's states as its
        Z: columns x, y, psi of each vehicle in turn)."""
        from ..transcribe.grid_values import GridValues

        m = InfiniteModel("exposure")
        m.tau = InfiniteParameter(Interval(0.0, 1.0))
        m.w = RandomParameter(self.area.distribution())
        z, states, bounds = [], [], []
        for k, (v, st) in enumerate(zip(self.vehicles, track.states), start=1):
            x, y, psi = (m.add(f"{s}{k}", InfiniteVar(m.tau)) for s in ("x", "y", "psi"))
            z += [x, y, psi]
            states.append((x, y, psi, None))
            # the ripple's terms cover the track's own headings too, as numpy's do
            lo, hi = self.heading_bounds(v)
            bounds.append((min(lo, float(np.min(st["psi"]))), max(hi, float(np.max(st["psi"])))))
        rate = self.exposure_rate(states, m.w[0], m.w[1], seafloor=floor, heading_bounds=bounds)
        Z = np.column_stack([st[key] for st in track.states for key in ("x", "y", "psi")])
        return GridValues(rate, z, m.w), Z

    def with_seafloor(self, seafloor) -> "SearchMission":
        return self._copy(seafloor=seafloor)


@functools.lru_cache(maxsize=64)
def _sweep_width(sensor, V):
    """:meth:`SearchMission.sweep_width` of a sensor at speed V: 801 x 801 sensor
    evaluations (about 0.16 s), asked for by every solve's start time and start track,
    so kept per (sensor, speed) for sensors hashed by value (frozen dataclasses such as
    :class:`ForwardLookingSonar`)."""
    reach = 10.0  # length units, far beyond the sonar's range
    xs = np.linspace(-reach, reach, 801)
    lat = np.linspace(-reach, reach, 801)
    X, L = np.meshgrid(xs, lat, indexing="ij")
    rate = sensor.rate(X, np.zeros_like(X), np.zeros_like(X), np.zeros_like(X), L)
    dt = (xs[1] - xs[0]) / V
    exposure = np.trapezoid(rate, dx=dt, axis=0)
    return float(np.trapezoid(1.0 - np.exp(-exposure), lat))


__all__ = ["ABANDON", "BoxArea", "CONTINUATION_MARGIN", "Evaluation", "IPOPT_OPTIONS", "KERNEL_HESSIAN",
           "MissionResult", "SearchMission", "START_MARGIN", "Track", "default_grid", "ELEMENT_S", "MIN_ELEMENTS"]
