"""Re-seating an idle vehicle (infmcm.mcm.plan.reseat): the busiest vehicle's track
turned and moved to the idle vehicle's start, a re-seated plan kept only when it meets
the risk, is no longer than the tolerance allows and shares the work better."""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from infmcm.errors import ModelError
from infmcm.mcm import NomotoVehicle, PlanOptions
from infmcm.mcm.fleet import FleetReport
from infmcm.mcm.plan.reseat import better, reseat, reseated_track
from infmcm.mcm.track import Track


def _track(n=5):
    t = np.linspace(0.0, 100.0, n)
    busy = {"x": 2.0 + 0.1 * t, "y": 3.0 + 0.01 * t ** 1.5, "psi": 0.2 + 0.001 * t,
            "r": np.full(n, 0.001), "u": np.linspace(0.0, 0.1, n)}
    idle = {k: np.zeros(n) for k in ("x", "y", "psi", "r", "u")}
    return Track(t, [busy, idle], 100.0)


def _mission(heading1=0.0):
    return SimpleNamespace(risk=0.1, vehicles=[NomotoVehicle(x0=2.0, y0=3.0, heading0=0.0),
                                               NomotoVehicle(x0=-1.0, y0=5.0, heading0=heading1)])


def test_idle_vehicles_are_those_under_the_fraction_of_an_equal_share():
    def report(shares):
        return FleetReport(tuple(shares), (0.0,) * len(shares), 64, 10)

    assert report((0.5, 0.1, 0.4)).under(0.5) == [1]
    assert report((0.5, float("nan"))).under(0.5) == [1]
    assert report((0.5, float("nan"))).smallest_share() == 0.0
    assert report((0.5, 0.5)).under(0.5) == [] and report((0.5, 0.5)).under(1.0) == []
    assert report((0.55, 0.45)).under(1.0) == [1]


def test_the_idle_vehicle_flies_the_busiest_track_moved_to_its_start():
    tr = _track()
    got = reseated_track(_mission(), tr, (0.9, 0.1), [1])
    busy, moved = tr.states[0], got.states[1]
    np.testing.assert_allclose(moved["x"], busy["x"] - 2.0 - 1.0)
    np.testing.assert_allclose(moved["y"], busy["y"] - 3.0 + 5.0)
    np.testing.assert_allclose(moved["psi"], busy["psi"])
    np.testing.assert_allclose(moved["u"], busy["u"])
    assert got.states[0] is not busy and np.array_equal(got.states[0]["x"], busy["x"])
    assert got.mission_time_s == 100.0 and np.array_equal(got.times_s, tr.times_s)


def test_the_copy_is_turned_by_the_difference_of_the_initial_headings():
    tr = _track()
    got = reseated_track(_mission(heading1=math.pi / 2), tr, (0.9, 0.1), [1]).states[1]
    busy = tr.states[0]
    # a quarter turn anticlockwise about the start: (dx, dy) -> (-dy, dx)
    np.testing.assert_allclose(got["x"], -1.0 - (busy["y"] - 3.0), atol=1e-12)
    np.testing.assert_allclose(got["y"], 5.0 + (busy["x"] - 2.0), atol=1e-12)
    np.testing.assert_allclose(got["psi"], busy["psi"] + math.pi / 2)
    # the copied track's steps are as long as the busiest vehicle's
    step = np.hypot(np.diff(got["x"]), np.diff(got["y"]))
    np.testing.assert_allclose(step, np.hypot(np.diff(busy["x"]), np.diff(busy["y"])))


def test_no_reseat_without_an_idle_vehicle():
    assert reseated_track(_mission(), _track(), (0.5, 0.5), []) is None
    assert reseated_track(_mission(), _track(), (0.1, 0.9), [1]) is None  # the busiest is idle itself


@dataclasses.dataclass
class _Plan:
    """What reseat reads of a MissionResult."""

    mission: object
    results: object
    converged: bool
    validation: object
    mission_time_s: float
    fleet: FleetReport
    track: Track


def _plan(T, upper, shares, success=True):
    fleet = FleetReport(tuple(shares), (0.0,) * len(shares), 64, 10)
    return _Plan(_mission(), SimpleNamespace(success=success), success,
                 SimpleNamespace(ci95=(upper - 0.002, upper)), T, fleet, _track())


def test_a_reseated_plan_must_meet_the_risk_stay_within_the_tolerance_and_share_better():
    kept = _plan(1000.0, 0.095, (0.9, 0.1))
    assert better(_plan(1000.0, 0.09, (0.6, 0.4)), kept, 0.01)
    assert better(_plan(1009.0, 0.09, (0.6, 0.4)), kept, 0.01)
    assert not better(_plan(1011.0, 0.09, (0.6, 0.4)), kept, 0.01)  # longer than the tolerance
    assert not better(_plan(990.0, 0.101, (0.6, 0.4)), kept, 0.01)  # misses the risk
    assert not better(_plan(990.0, 0.09, (0.95, 0.05)), kept, 0.01)  # shares no better
    assert not better(_plan(990.0, 0.09, (0.6, 0.4), success=False), kept, 0.01)


class _Runs:
    """A fake pass runner: hands out the given plans in turn and spends ``its`` each."""

    def __init__(self, plans, its=100):
        self.plans, self.its, self.warm, self.spent = list(plans), its, [], 0

    def __call__(self, warm):
        self.warm.append(warm)
        self.spent += self.its
        return self.plans.pop(0)


def _reseat(kept, runs, budget=6000, options=PlanOptions(reseat=0.5)):
    return reseat(kept, runs, options, lambda: budget - runs.spent, lambda: False)


def test_reseat_keeps_a_better_plan_and_starts_it_from_the_reseated_track():
    kept = _plan(1000.0, 0.095, (0.9, 0.1))
    new = _plan(995.0, 0.094, (0.55, 0.45))
    runs = _Runs([new])
    got, tried = _reseat(kept, runs)
    assert got is new and tried == [new]
    # the pass started from the kept plan's time with vehicle 2 re-seated
    assert len(runs.warm) == 1 and runs.warm[0].mission_time_s == 1000.0
    np.testing.assert_allclose(runs.warm[0].track.states[1]["x"], kept.track.states[0]["x"] - 3.0)


def test_reseat_keeps_the_plan_before_when_the_reseated_one_is_not_better():
    kept = _plan(1000.0, 0.095, (0.9, 0.1))
    got, tried = _reseat(kept, _Runs([_plan(1050.0, 0.09, (0.5, 0.5))]))
    assert got is kept and len(tried) == 1


def test_reseat_runs_nothing_without_an_idle_vehicle_or_a_budget():
    runs = _Runs([])
    assert _reseat(_plan(1000.0, 0.095, (0.5, 0.5)), runs)[1] == []
    runs = _Runs([_plan(990.0, 0.09, (0.5, 0.5))])
    got, tried = _reseat(_plan(1000.0, 0.095, (0.9, 0.1)), runs, budget=0)
    assert tried == [] and runs.warm == []


def test_reseat_is_an_option():
    assert PlanOptions().reseat == 0.75 and PlanOptions(reseat=None).reseat is None
    for bad in ("yes", 0.0, 1.5, True):
        with pytest.raises(ModelError, match="reseat"):
            PlanOptions(reseat=bad)


def test_the_planner_reseats_an_idle_vehicle_and_counts_the_pass():
    """Two vehicles side by side outside a small box, re-seated under a whole equal share
    (so that the smaller share always counts as idle): the planner runs a re-seated pass
    after its search, counts its iterations, and keeps it only with a larger least share;
    with ``reseat=None`` it runs none."""
    from infmcm.mcm import BoxArea, ForwardLookingSonar, SearchMission, SeaFloor

    mission = SearchMission(area=BoxArea((10.0, 10.0), (20.0, 20.0)),
                            vehicles=[NomotoVehicle(x0=8.0, y0=12.0, turn_rate_max_deg_s=3.0),
                                      NomotoVehicle(x0=8.0, y0=18.0, turn_rate_max_deg_s=3.0)],
                            sensor=ForwardLookingSonar(), seafloor=SeaFloor.flat(), risk=0.3)
    opts = PlanOptions(n_elements=8, n_samples=32, meet=None, ipopt={"max_iter": 400}, reseat=1.0,
                       validation_factor=(8, 2))
    before_log, after_log = [], []
    before = mission.solve(opts.replace(reseat=None), progress=False, log=before_log.append)
    after = mission.solve(opts, progress=False, log=after_log.append)
    assert not any("reseat" in line for line in before_log) and len(before.rounds) == 1
    assert any("reseat: vehicle(s)" in line for line in after_log)
    assert len(after.rounds) == 1 and len(after.reseats) == 1 and before.reseats == []
    T, upper, least, its, kept = after.reseats[0]
    assert its > 0
    assert after.iterations_total == sum(h[3] for h in after.history) == before.iterations_total + its
    # here the re-seated plan is kept: it is the result, meets the risk, shares the work better
    assert kept and after.mission_time_s == T and min(after.fleet.detection_share) == least
    assert upper <= mission.risk and after.risk_met
    assert least > min(before.fleet.detection_share)
    assert T <= before.mission_time_s * (1 + opts.time_tol)
