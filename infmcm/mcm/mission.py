"""Search missions: minimum mission time subject to a residual-risk bound.

    min T_f   subject to   E_w[ exp(-T_f * integral_0^1 sum_v gamma_v(tau, w) dtau) ] <= R

with, for each vehicle v, the Nomoto dynamics in normalised time tau = t / T_f
(d/dtau = T_f d/dt), gamma_v = sonar rate x Dom(w, psi_v) (sea floor), and w the mine
position, uniform on the search area. The model is written with the public DSL only
(``docs/missions.md`` gives the equations).

:meth:`SearchMission.solve` plans (:mod:`infmcm.mcm.plan`); :meth:`SearchMission.evaluate`
computes the residual risk of a given track on a given sea floor without optimising
(:mod:`infmcm.mcm.validation`).
"""

from __future__ import annotations

import math

import numpy as np

from ..dsl import (Constraint, InfiniteModel, InfiniteParameter, InfiniteVar, Interval,
                   Objective, Parameter, RandomParameter, Var, deriv, exp, expect, integral)
from ..errors import ModelError
from . import guess as _guess
from . import partition as _partition
from . import validation as _validation
from .area import BoxArea
from .plan.options import PlanOptions
from .result import Evaluation, MissionResult
from .seafloor import SeaFloor
from .sensor import ForwardLookingSonar
from .track import Track
from .vehicle import NomotoVehicle

#: How the model holds each vehicle's ripple factor Ripple_z(psi), see :class:`SearchMission`.
RIPPLES = ("inline", "lifted")


class SearchMission:
    """A search mission: area, vehicles, sensor, sea floor, requested residual risk.

    ``risk`` is the requested residual risk R in (0, 1): the probability that a mine
    uniform on the area survives the mission undetected. ``length_unit_m`` is the length
    unit of the area, the starts and the sensor (100 m: hectometres). ``heading_bound``
    (rad) bounds each heading to heading0 +- heading_bound (the wrapped-Gaussian ripple
    function's number of terms follows from it). ``tf_bounds`` bounds the mission time
    in seconds.

    ``ripples`` says how a rippled floor's heading factor Ripple_z(psi) enters the model.
    'inline' (default): as an expression of the heading inside the exposure's integrand;
    the measure kernel evaluates it once per time point (it does not depend on the
    sample) and adds no kernel input. 'lifted': one variable per vehicle, zone and time
    point, defined by its own equation: cheaper for the Pyomo forms of the measure
    (``measure_form`` 'lift' or 'expand', which would repeat the sum for every sample),
    but each variable is one more input of the kernel.
    """

    def __init__(self, area=None, vehicles=None, sensor=None, seafloor=None, risk=0.1,
                 length_unit_m=100.0, heading_bound=6 * math.pi, tf_bounds=(60.0, 36000.0),
                 name="search-mission", ripples="inline"):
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
        if ripples not in RIPPLES:
            raise ModelError(f"SearchMission ripples = {ripples!r}: choose one of "
                             f"{', '.join(map(repr, RIPPLES))}")
        self.ripples = ripples
        #: a label for logs (a continuation's stage says what it is)
        self.stage_label = ""

    def copy(self, **changes) -> "SearchMission":
        """This mission with ``changes`` to its constructor's arguments (e.g. risk=0.05,
        seafloor=...)."""
        args = dict(area=self.area, vehicles=self.vehicles, sensor=self.sensor,
                    seafloor=self.seafloor, risk=self.risk, length_unit_m=self.length_unit_m,
                    heading_bound=self.heading_bound, tf_bounds=self.tf_bounds, name=self.name,
                    ripples=self.ripples)
        args.update(changes)
        out = SearchMission(**args)
        out.stage_label = self.stage_label
        return out

    def with_seafloor(self, seafloor) -> "SearchMission":
        return self.copy(seafloor=seafloor)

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
        risk = expect(exp(-integral(m.tf * gamma, m.tau, name="exposure")),
                      m.w, name="risk")
        m.risk_expr = risk
        if mode == "min_time":
            m.risk = Constraint(risk <= self.risk)
            m.obj = Objective(m.tf, sense="min")
        else:
            m.obj = Objective(risk, sense="min")
        return m


    def track_from(self, res, model) -> Track:
        """The plan of a solve of :meth:`build`'s model on a collocation grid: the states
        and rudder at the grid's points, in seconds. The rudder is held on each element
        (on (t_k-1, t_k] it takes the value at t_k: ``rudder_hold='right'``); its value at
        tau = 0 enters no collocation equation and is NaN."""
        tf = float(res.value(model.tf))
        tau = res.supports(model.tau)
        states = []
        for k in range(1, len(self.vehicles) + 1):
            st = {key: res.value(model.component(f"{key}{k}")).astype(float)
                  for key in ("x", "y", "psi", "r", "u")}
            st["u"][0] = np.nan
            states.append(st)
        return Track(tau * tf, states, tf, rudder_hold="right")

    # ------------------------------------------------------------------ the start
    def sweep_width(self) -> float:
        """Effective sweep width W (length units) of the sensor on a flat floor
        (:func:`infmcm.mcm.guess.sweep_width`)."""
        return _guess.sweep_width(self.sensor, self.vehicles[0].speed(self.length_unit_m))

    def sweep_time(self) -> float:
        """(1 - R) A / (W V n): the time in which n vehicles at speed V sweep the fraction
        1 - R of the area A with the flat-floor sweep width W (s)."""
        V = self.vehicles[0].speed(self.length_unit_m)
        return (1.0 - self.risk) * self.area.size / (self.sweep_width() * V * len(self.vehicles))

    def initial_mission_time(self, margin=None) -> float:
        """``margin`` (default :data:`infmcm.mcm.guess.START_MARGIN`) x :meth:`sweep_time`,
        within ``tf_bounds``: the first solve's mission time."""
        margin = _guess.START_MARGIN if margin is None else margin
        if not (isinstance(margin, (int, float)) and margin > 0):
            raise ModelError(f"initial_mission_time margin = {margin!r}; give a positive factor, e.g. 1.1")
        return float(np.clip(margin * self.sweep_time(), *self.tf_bounds))

    def initial_track(self, n=400, mission_time_s=None, turn=1, phase_rad=0.0, start="spiral") -> Track:
        """The starting track for ``mission_time_s`` (default :meth:`initial_mission_time`).
        ``start`` 'spiral': an Archimedean spiral from each vehicle's start, arm spacing
        n_vehicles x W (:func:`infmcm.mcm.guess.spiral`); it follows the vehicle
        kinematics. ``turn`` (1 anticlockwise, -1 clockwise) and ``phase_rad`` (a
        rotation about the start) give the start variants of a multi-start
        (``PlanOptions.spiral_turn``, ``spiral_phase_rad``). 'split': the area split
        into equal parts, each vehicle sent to its own and laying lanes over it
        (:func:`infmcm.mcm.partition.split_track`; ``turn`` and ``phase_rad`` vary only
        the spiral). 'auto': the one :func:`infmcm.mcm.partition.start_kind` picks
        (``PlanOptions.start``)."""
        tf = self.initial_mission_time() if mission_time_s is None else mission_time_s
        if _partition.start_kind(self, start) == "split":
            return _partition.split_track(self, tf, n=n)
        return _guess.spiral(self.vehicles, self.sweep_width(), tf, self.length_unit_m, n=n,
                             turn=turn, phase_rad=phase_rad)

    # ------------------------------------------------------------------ plan, judge
    def solve(self, options: PlanOptions | None = None, *, warm_start=None, progress=True,
              log=None, halt=None, **changes) -> MissionResult:
        """Plan the mission: the shortest mission time whose plan meets the requested
        risk on fresh samples (:func:`infmcm.mcm.plan.planner.plan`, ``docs/planner.md``).

        ``options`` (a :class:`~infmcm.mcm.PlanOptions`, default ``PlanOptions()``) says
        how; ``**changes`` are changes to it (``mission.solve(n_samples=256)``).
        ``warm_start``: an earlier :class:`MissionResult` (its track and mission time
        start the search) or solver Results. ``progress`` prints IPOPT's iterations;
        ``log`` (e.g. ``print``) receives one line per fixed-time solve and decision.
        ``halt`` (:class:`~infmcm.mcm.plan.halt.Halt`) may end the search early: the
        result is then the best plan accepted so far, ``stopped`` saying why."""
        from .plan.planner import plan

        if options is None:
            options = PlanOptions()
        elif not isinstance(options, PlanOptions):
            raise ModelError(f"SearchMission.solve: options must be a PlanOptions, got {options!r}; "
                             "give infmcm.mcm.PlanOptions(...) or keyword changes")
        if changes:
            options = options.replace(**changes)
        return plan(self, options, warm_start=warm_start, progress=progress, log=log, halt=halt)

    def simulate(self, track: Track, n_time: int) -> Track:
        """Every vehicle re-integrated under ``track``'s rudder on ``n_time`` time points
        (:meth:`NomotoVehicle.simulate_held <infmcm.mcm.NomotoVehicle.simulate_held>`: the
        steering in closed form piece by piece, the positions by Gauss-Legendre)."""
        return _validation.simulate(self, track, n_time)

    def evaluate(self, track: Track, seafloor=None, n_samples=4000, n_time=1000, seed=1,
                 rule=None, replicates=None, simulate=True, chunk=2000, threads=None,
                 backend=None) -> Evaluation:
        """Residual risk of ``track`` on ``seafloor`` (default: the mission's): the
        vehicles are re-simulated under the track's rudder on ``n_time`` time points
        (``simulate``), the exposure integrated by the trapezoidal rule, the risk averaged
        over fresh samples.

        ``backend``: 'compiled' (the default where numba imports) evaluates the exposure
        rate, the same expression the optimiser's model holds, compiled
        (:class:`infmcm.GridValues`); 'numpy' evaluates :meth:`exposure_rate` on numpy
        arrays. Both give the same risk up to rounding.

        The samples, by default: ``replicates`` (8) independent scrambles of a Sobol'
        rule of 2^k points each, at least ``n_samples`` in all. A given ``rule`` is used
        as it is (``replicates`` 1) or replicated ``replicates`` times. The standard
        error is the spread of the replicate means over sqrt(replicates) and the 95 %
        interval Student's t on it (valid for randomised QMC, where the i.i.d. formula
        is not). ``replicates=1`` with a Monte Carlo rule gives the i.i.d. error
        instead; a non-random rule (FixedSamples) gets no error. The samples are
        evaluated in chunks of ``chunk`` on ``threads`` threads (default: the machine's
        cores), each chunk the same arithmetic whatever the threads."""
        return _validation.evaluate(self, track, seafloor=seafloor, n_samples=n_samples,
                                    n_time=n_time, seed=seed, rule=rule, replicates=replicates,
                                    simulate_track=simulate, chunk=chunk, threads=threads,
                                    backend=backend)


__all__ = ["RIPPLES", "SearchMission"]
