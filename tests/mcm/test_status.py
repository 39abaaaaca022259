"""The planner's verdict (infmcm.mcm.plan.status): 'optimal' only for a converged time
search whose plan meets the risk with every vehicle working; a search stopped by its
budget, its step limit or a halt is at best 'feasible'; no plan meeting the risk is
'not_met'."""

from types import SimpleNamespace

import pytest

from infmcm.errors import ModelError
from infmcm.mcm import BoxArea, ForwardLookingSonar, NomotoVehicle, PlanOptions, SearchMission, SeaFloor
from infmcm.mcm.fleet import FleetReport
from infmcm.mcm.plan.status import STATUSES, bracket_width, judge, short_status


def _result(n_vehicles=1, success=True, met=True, upper=0.095, ended="bracketed", bracket=(990.0, 1000.0),
            stopped=None, shares=None):
    mission = SimpleNamespace(risk=0.1, vehicles=[None] * n_vehicles)
    fleet = None if shares is None else FleetReport(tuple(shares), (0.0,) * n_vehicles, 64, 10)
    return SimpleNamespace(mission=mission, results=SimpleNamespace(success=success), converged=met,
                           validation=SimpleNamespace(ci95=(upper - 0.002, upper)), search_ended=ended,
                           bracket_s=bracket, stopped=stopped, fleet=fleet)


O = PlanOptions()


def test_statuses_and_their_order():
    assert STATUSES == ("optimal", "feasible", "not_met")


def test_a_converged_search_meeting_the_risk_is_optimal():
    status, why = judge(_result(), O)
    assert status == "optimal" and "1.00 %" in why
    assert bracket_width(_result()) == pytest.approx(0.01)
    assert short_status("optimal", _result()) == "optimal, bracket 1.00 %"


@pytest.mark.parametrize("ended, words", [("budget", "budget of 6000 IPOPT iterations ran out"),
                                          ("max_steps", "max_steps"),
                                          ("tf_bound", "longest mission time allowed")])
def test_a_search_that_did_not_converge_is_feasible_never_optimal(ended, words):
    status, why = judge(_result(ended=ended, bracket=(900.0, 1000.0)), O)
    assert status == "feasible" and words in why and "bracket is 10.00 % wide (tolerance 1 %)" in why
    status, why = judge(_result(ended=ended, bracket=(None, 1000.0)), O)
    assert status == "feasible" and "no shorter mission time was found to miss the risk" in why


def test_a_halted_search_is_feasible_at_best():
    status, why = judge(_result(ended="halted", bracket=(950.0, 1000.0), stopped="time_limit"), O)
    assert status == "feasible" and "stopped (time limit)" in why
    # even one whose bracket had closed: a stopped run is not called optimal
    status, _ = judge(_result(stopped="interrupted"), O)
    assert status == "feasible"


def test_a_plan_that_misses_the_risk_is_not_met():
    assert judge(_result(upper=0.1001), O)[0] == "not_met"
    assert "0.1001 is above the requested risk 0.1000" in judge(_result(upper=0.1001), O)[1]
    assert judge(_result(met=False), O)[0] == "not_met"
    assert judge(_result(success=False), O)[0] == "not_met"


def test_a_vehicle_with_less_than_its_fair_share_makes_the_plan_feasible():
    ok = _result(n_vehicles=3, shares=(0.4, 0.4, 0.2))  # 0.2 >= 0.5 / 3
    assert judge(ok, O)[0] == "optimal"
    idle = _result(n_vehicles=3, shares=(0.74, 0.17, 0.09))
    status, why = judge(idle, O)
    assert status == "feasible" and "vehicle 3 finds 9.0 % of the detections" in why
    assert "vehicle 2" not in why
    assert judge(idle, O.replace(fair_share=0.2))[0] == "optimal"
    with pytest.raises(ModelError, match="fair_share"):
        PlanOptions(fair_share=1.5)


def small_mission():
    return SearchMission(area=BoxArea((10.0, 10.0), (20.0, 20.0)),
                         vehicles=[NomotoVehicle(x0=15.0, y0=15.0, turn_rate_max_deg_s=3.0)],
                         sensor=ForwardLookingSonar(), seafloor=SeaFloor.flat(), risk=0.2)


#: a grid this small misses on fresh samples: judged in sample (validate=False)
SMALL = PlanOptions(n_elements=8, n_samples=32, measure_form="kernel", meet=None,
                    ipopt={"max_iter": 400}, validate=False)


def test_a_planning_stopped_by_its_iteration_budget_is_feasible_not_optimal():
    """The same small mission: planned to convergence it is optimal; with a budget that
    runs out after its first plan (the first solve's iterations) it is feasible, with
    no solve started past the budget."""
    mission = small_mission()
    full = mission.solve(SMALL, progress=False)
    assert full.status == "optimal" and full.search_ended == "bracketed"
    lo, hi = full.bracket_s
    assert hi == full.mission_time_s and (hi - lo) <= SMALL.time_tol * hi * (1 + 1e-9)
    first = full.history[0][3]
    cut = mission.solve(SMALL.replace(max_iterations=first), progress=False)
    assert len(cut.history) == 1 and cut.search_ended == "budget"
    assert cut.status == "feasible" and "budget of" in cut.status_reason
    assert cut.converged and cut.risk_in_sample <= mission.risk  # it meets the risk: feasible
    with pytest.raises(ModelError, match="max_iterations"):
        PlanOptions(max_iterations=0)
