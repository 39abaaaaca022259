"""The ``infmcm`` command line: listing, input errors, the planner flags, the results
record and table.

One case is planned for real, on a tiny grid, end to end (:func:`tiny_run`). Elsewhere,
where a case has to "run", IPOPT is replaced by a stand-in that returns at once with a
chosen return code and leaves every variable at its start value (the initial spiral):
everything else (the paper scenario, transcription, results, track, validation by
simulation, the record, the table, the files) is the real code; or ``Case.run`` is
replaced by one that records the options it is given.
"""

import contextlib
import dataclasses
import inspect
import io
import json
import os
from pathlib import Path
from types import MappingProxyType, SimpleNamespace

import pytest

import infmcm.solve
import infmcm.cli
from infmcm.cli import _parser, format_table, load_scenario, main, outcome_record
from infmcm.errors import InfmcmError
from infmcm.mcm import Case, PlanOptions
from infmcm.mcm.plan.options import fields_by_group
from infmcm.sampling import Lattice, Sobol

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "scenarios" / "paper_sand_ripples.py")
QUADRILATERAL = str(ROOT / "scenarios" / "quadrilateral_area.py")

RECORD_KEYS = {
    "scenario", "case", "vehicles", "requested_risk", "risk_in_sample", "risk_validated",
    "mission_time_s", "compute_time_s", "status", "status_reason", "stopped", "time_bracket_s", "iterations", "n_time", "n_samples",
}


class StandInIpopt:
    """Returns IPOPT's return ``code`` without iterating (``calls`` counts the solves)."""

    def __init__(self, code=0):
        self.code = code
        self.calls = 0

    def solve(self, model, tee=False, options=None, intermediate_callback=None):
        self.calls += 1
        return SimpleNamespace(solver=SimpleNamespace(return_code=self.code, message="stand-in: no optimisation"))


@pytest.fixture
def ipopt(monkeypatch):
    solver = StandInIpopt()
    monkeypatch.setattr(infmcm.solve, "_check_cyipopt", lambda: solver)
    return solver


#: 3 Radau elements (7 points), 5 samples, one solve, one pass
TINY = PlanOptions(n_elements=3, n_samples=5, seed=0, max_steps=1, meet=None)

#: A scenario of the tests' own: a 10 x 10 hm square, a 20 % risk, ``vehicles`` vehicles.
SMALL_SCENARIO = '''"""A small scenario: a 10 x 10 hm square, a 20 % risk."""
import math

from infmcm.mcm import BoxArea, Case, NomotoVehicle, SearchMission, paper_seafloor

CASES = {"a": "flat floor: optimise the track", "b": "the case-a track on the paper's ripples"}
DEFAULT_CASE = "a"


def build(case, vehicles=1):
    fleet = [NomotoVehicle(x0=15.0, y0=15.0, heading0=2 * math.pi * k / vehicles,
                           turn_rate_max_deg_s=3.0) for k in range(vehicles)]
    mission = SearchMission(area=BoxArea((10.0, 10.0), (20.0, 20.0)), vehicles=fleet, risk=0.2)
    a = Case("a", CASES["a"], stages=[mission])
    if case == "a":
        return a
    return Case("b", CASES["b"], track_of=a, evaluate_on=paper_seafloor())
'''


# ---------------------------------------------------------------------- list and errors
def test_list_prints_the_three_cases(capsys):
    assert main(["list", SCENARIO]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 4 and "the default case" in out[3]
    for name, line in zip(("1", "2", "3"), out):
        assert line.split()[0] == name
    assert line_marks_default(out[0]) and not any(map(line_marks_default, out[1:3]))
    assert "no ripples" in out[0] and "2088.00 s" in out[0]
    assert "case-1 track" in out[1] and "55.75 %" in out[1]
    assert "re-optimise" in out[2]


def line_marks_default(line):
    return line.split()[1] == "*"


@pytest.mark.parametrize("body, expect", [
    ("CASES = {'a': 'x', 'b': 'y'}\nDEFAULT_CASE = 'b'\n", "built b"),
    ("CASES = {'a': 'x'}\n", "built a"),  # the only case
    ("CASES = {'a': 'x', 'b': 'y'}\n", "names no DEFAULT_CASE: give --case, one of a, b"),
    ("CASES = {'a': 'x', 'b': 'y'}\nDEFAULT_CASE = 'c'\n", "DEFAULT_CASE 'c' is not one of its cases"),
])
def test_run_without_case_runs_the_default_case(body, expect, capsys, tmp_path):
    path = tmp_path / "scen.py"
    path.write_text("from infmcm.errors import InfmcmError\n" + body +
                    "def build(case, **options):\n    raise InfmcmError(f'built {case}')\n")
    assert main(["run", str(path), "--quiet"]) == 2
    assert expect in capsys.readouterr().err


def test_unknown_case_exits_2_naming_it_and_the_known_ones(capsys, ipopt):
    assert main(["run", SCENARIO, "--case", "7", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "no case '7'" in err and "1, 2, 3" in err
    assert ipopt.calls == 0


@pytest.mark.parametrize("command", [["list"], ["run", "--case", "1"]])
def test_missing_scenario_file_exits_2(command, capsys, tmp_path):
    path = str(tmp_path / "nowhere.py")
    argv = [command[0], path, *command[1:]]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "infmcm: error:" in err and "nowhere.py" in err and "does not exist" in err


@pytest.mark.parametrize("body, missing", [
    ("def build(case, **options):\n    return None\n", "CASES"),
    ("CASES = {'a': 'one case'}\n", "build"),
])
def test_scenario_without_cases_or_build_exits_2(body, missing, capsys, tmp_path):
    path = tmp_path / "incomplete.py"
    path.write_text(body)
    assert main(["list", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"defines no {missing}" in err and "incomplete.py" in err
    assert "build(case, vehicles=1)" in err  # what a scenario exposes
    with pytest.raises(InfmcmError, match=f"defines no {missing}"):
        load_scenario(str(path))


def test_bad_numbers_are_rejected_before_any_solve(capsys, ipopt):
    assert main(["run", SCENARIO, "--case", "1", "--n-samples", "0"]) == 2
    assert "infmcm: error: --n-samples 0: give a whole number >= 1" in capsys.readouterr().err
    assert main(["run", SCENARIO, "--case", "1", "--vehicles", "0"]) == 2
    assert "not a positive integer" in capsys.readouterr().err
    assert ipopt.calls == 0


# ---------------------------------------------------------------------- the table
def _record(**over):
    rec = {
        "scenario": "paper_sand_ripples", "case": "1", "vehicles": 1, "requested_risk": 0.1,
        "risk_in_sample": 0.1, "risk_validated": 0.1012, "risk_validated_stderr": 0.003,
        "risk_validated_ci95": [0.09532, 0.10708], "validation_n_samples": 4000,
        "validation_n_time": 1005, "mission_time_s": 2150.25, "compute_time_s": 31.5,
        "status": "optimal", "status_reason": "", "time_bracket_s": [2128.0, 2150.25], "ipopt_status": "Solve_Succeeded", "iterations": 87,
        "n_time": 201, "n_samples": 200, "options": {},
        "reference": {"risk": "10.00 %", "mission time": "2088.00 s", "computation": "20.67 s"},
    }
    rec.update(over)
    return rec


def test_format_table_shows_the_validated_interval_and_the_paper():
    text = format_table(_record())
    lines = {line.split("  ")[1].strip(): line for line in text.splitlines()}
    assert "10.12 %  (95 % CI 9.53 % - 10.71 %, 4000 fresh samples, 1005 time points)" in lines[
        "residual risk, validated"]
    assert "10.00 %" in lines["residual risk, in sample"]
    assert "10.00 %" in lines["requested risk"]
    assert "2150.25 s" in lines["mission time"]
    assert "31.50 s" in lines["computation time"]
    assert lines["IPOPT iterations"].endswith("87")
    assert "201 time points x 200 samples" in lines["grid"]
    assert "risk 10.00 %, mission time 2088.00 s, computation 20.67 s" in lines["paper"]


def test_format_table_without_validation_or_reference():
    text = format_table(_record(risk_validated=None, risk_validated_ci95=None, reference={}))
    assert "residual risk, validated" in text and "CI" not in text
    assert "paper" not in text


def test_format_table_of_a_failed_solve_without_a_mission_time():
    """outcome_record turns non-finite numbers into None; the table must still print."""
    text = format_table(_record(mission_time_s=None, risk_in_sample=None, status="not_met",
                                     time_bracket_s=[None, None]))
    assert "not_met" in text
    mission_line = next(line for line in text.splitlines() if "mission time" in line)
    assert mission_line.split()[-1] == "-"


# ---------------------------------------------------------------------- real outcomes
@pytest.fixture(scope="module")
def case2_outcome():
    """Case 2 of the paper with one vehicle, on the stand-in: it runs case 1 (one
    "solve") and evaluates that track on the rippled floor; ``.base`` is case 1's outcome."""
    solver = StandInIpopt()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(infmcm.solve, "_check_cyipopt", lambda: solver)
        case = load_scenario(SCENARIO).build("2", vehicles=1)
        outcome = case.run(TINY, progress=False, log=None)
    assert solver.calls == 1  # only the track's case is "solved"
    return outcome


def test_outcome_record_of_a_case_1_outcome(case2_outcome):
    outcome = case2_outcome.base
    assert outcome.case.name == "1" and not outcome.case.evaluation_only
    rec = outcome_record(SCENARIO, outcome, {"n_elements": 3})
    assert RECORD_KEYS <= set(rec)
    mission = outcome.case.mission
    assert not mission.seafloor.zones
    assert rec["scenario"] == "paper_sand_ripples" and rec["case"] == "1"
    assert rec["vehicles"] == 1 and rec["requested_risk"] == 0.1
    # the spiral (the stand-in's point) is far from the 10 % risk: every solve "converged",
    # the time search did not reach the risk in its one step
    assert rec["status"] == "not_met" and rec["ipopt_status"] == "Solve_Succeeded"
    assert rec["status_reason"] == "no plan met the requested risk in sample" and rec["stopped"] is None
    assert not outcome.success and not outcome.result.converged
    assert rec["iterations"] == 0  # the stand-in iterates not at all
    assert rec["meet_rounds"] == [{"asked_risk": 0.1, "mission_time_s": pytest.approx(rec["mission_time_s"]),
                                   "risk_in_sample": pytest.approx(rec["risk_in_sample"]),
                                   "validated_upper": pytest.approx(rec["risk_validated_ci95"][1]),
                                   "iterations": 0, "n_samples": 5, "n_time": 7}]
    assert rec["n_time"] == 7 and rec["n_samples"] == 5
    # the point is the initial guess: its mission time, its risks
    assert rec["mission_time_s"] == pytest.approx(mission.initial_mission_time())
    assert rec["risk_in_sample"] == pytest.approx(outcome.result.risk_in_sample)
    assert 0.0 < rec["risk_in_sample"] < 1.0
    val = outcome.result.validation
    assert rec["risk_validated"] == pytest.approx(val.risk)
    assert rec["risk_validated_stderr"] == pytest.approx(val.stderr)
    assert rec["risk_validated_ci95"] == pytest.approx(list(val.ci95))
    # validation: 20x the samples, 5x the time points
    assert rec["validation_n_samples"] == 128 and rec["validation_n_time"] == 35  # >= 20 x 5 in 8 Sobol replicates of 2^4
    assert rec["compute_time_s"] == pytest.approx(outcome.compute_s) and rec["compute_time_s"] > 0
    assert rec["reference"]["mission time"] == "2088.00 s"
    assert rec["options"] == {"n_elements": 3}
    json.dumps(rec)  # serialisable as it stands


def test_outcome_record_of_an_evaluation_only_case(case2_outcome):
    outcome = case2_outcome
    assert outcome.case.evaluation_only and outcome.case.mission.seafloor.zones
    # evaluated, but not a success: the track's case did not reach its risk
    assert outcome.status == "evaluated" and not outcome.success and not outcome.base.success
    rec = outcome_record(SCENARIO, outcome, {})
    assert RECORD_KEYS <= set(rec)
    assert rec["case"] == "2" and rec["vehicles"] == 1 and rec["status"] == "evaluated"
    assert rec["iterations"] == outcome.base.iterations == 0
    assert rec["compute_time_s"] == pytest.approx(outcome.base.compute_s)
    assert rec["mission_time_s"] == pytest.approx(outcome.base.result.mission_time_s)
    assert rec["n_time"] == 7 and rec["n_samples"] == 5
    assert rec["validation_n_samples"] == 128 and rec["validation_n_time"] == 35  # >= 20 x 5 in 8 Sobol replicates of 2^4
    assert rec["reference"] == {"risk": "55.75 %", "mission time": "2088.00 s"}
    # the same track on the same fresh samples, with ripples: Dom = Ripple U + L <= 1,
    # so no mine is more exposed than on the flat floor
    base_val = outcome.base.result.validation
    assert outcome.result.validation.seed == base_val.seed
    assert rec["risk_validated"] >= base_val.risk - 1e-12
    # in-sample: the optimisation's samples on its own time points, flat floor vs ripples
    flat = outcome.base.result.mission.evaluate(outcome.base.result.track, rule=Sobol(5, seed=0),
                                                simulate=False)
    assert rec["risk_in_sample"] >= flat.risk - 1e-12
    text = format_table(rec)
    assert "evaluated" in text and "55.75 %" in text


def test_run_prints_the_table_and_writes_json_and_files(case2_outcome, monkeypatch, capsys, tmp_path):
    """``run`` end to end from the case's outcome (the fixture's, not run again): the
    table, the JSON and the files are written, and the exit status is 1 with the
    search's steps on stderr, since the track's case did not reach its risk."""
    built = {}

    def run(self, options=None, progress=True, log=print, halt=None):
        built.update(name=self.name, options=options, progress=progress, log=log)
        return case2_outcome

    monkeypatch.setattr(Case, "run", run)
    out, js = tmp_path / "out", tmp_path / "case2.json"
    argv = ["run", SCENARIO, "--case", "2", "--n-elements", "3", "--n-samples", "5", "--quiet",
            "--out", str(out), "--json", str(js)]
    assert main(argv) == 1
    assert built == {"name": "2", "options": PlanOptions(n_elements=3, n_samples=5), "progress": False,
                     "log": None}
    cap = capsys.readouterr()
    text = cap.out
    assert "residual risk, validated" in text and "paper" in text and "55.75 %" in text
    assert ("the requested risk is not met: no plan met the requested risk in sample. Its last solves: T "
            in cap.err)
    rec = json.loads(js.read_text())
    assert RECORD_KEYS <= set(rec)
    assert rec["options"] == PlanOptions(n_elements=3, n_samples=5).to_dict()
    # the evaluated track's own case (1, flat floor) comes along
    base = rec["track_case"]
    assert base["case"] == "1" and base["status"] == case2_outcome.base.status
    assert base["mission_time_s"] == rec["mission_time_s"]
    assert base["risk_validated"] == pytest.approx(case2_outcome.base.result.validation.risk)
    names = set(os.listdir(out))
    assert {"trajectories.csv", "samples.csv", "summary.csv", "validation_samples.csv", "result.json",
            "coverage.png", "ripple_1.png"} <= names
    assert "search.png" not in names  # an evaluation searches no mission time
    assert json.loads((out / "result.json").read_text()) == rec
    for png in ("coverage.png", "ripple_1.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_reports_a_failed_solve_with_exit_1(monkeypatch, capsys):
    solver = StandInIpopt(code=-1)  # Maximum_Iterations_Exceeded
    monkeypatch.setattr(infmcm.solve, "_check_cyipopt", lambda: solver)
    assert main(["run", SCENARIO, "--case", "1", "--n-elements", "3", "--n-samples", "5",
                 "--max-steps", "1", "--quiet"]) == 1
    assert solver.calls == 1
    cap = capsys.readouterr()
    # the table still prints, with IPOPT's status
    assert "Maximum_Iterations_Exceeded" in cap.out and "mission time" in cap.out
    assert "Maximum_Iterations_Exceeded" in cap.err and "the requested risk is not met" in cap.err
    assert "(the last solve: IPOPT Maximum_Iterations_Exceeded)" in cap.err
    # the initial guess is far from the 10 % risk: the note says so
    assert "NOT met" in cap.out


def test_the_planner_flags_are_the_plan_options_fields():
    """The command line has one flag per PlanOptions field, made from the field, and no
    planner setting of its own."""
    run = next(a for a in _parser()._subparsers._group_actions[0].choices.values()
               if "--vehicles" in a._option_string_actions)
    dests = {a.dest for a in run._actions} - {"help", "scenario", "case", "vehicles", "time_limit", "baseline", "out",
                                              "json", "quiet",
                                              # the mission's risk; multi-start on the engine
                                              "risk", "starts", "scheduler", "workers", "task_time_limit"}
    assert dests == {f.name for f in dataclasses.fields(PlanOptions)}
    for f in dataclasses.fields(PlanOptions):
        flag = ("--no-" if f.name == "validate" else "--") + f.name.replace("_", "-")
        assert flag in run._option_string_actions, flag
    assert not hasattr(infmcm.cli, "STRATEGIES")


@pytest.mark.parametrize("path", [SCENARIO, QUADRILATERAL], ids=["paper", "quadrilateral"])
def test_scenarios_describe_missions_only(path):
    """A scenario's build takes the case and the fleet size, nothing of the planner's;
    its cases hold missions and published values, no solve options."""
    sc = load_scenario(path)
    assert list(inspect.signature(sc.build).parameters) == ["case", "vehicles"]
    for case_name in sc.CASES:
        case = sc.build(case_name)
        assert isinstance(case, Case) and not hasattr(case, "solve_options")
        solved = case.track_of if case.track_of is not None else case
        assert solved.stages and all(len(st.vehicles) >= 1 for st in solved.stages)
        with pytest.raises(TypeError):
            sc.build(case_name, n_samples=16)
    two = sc.build(next(iter(sc.CASES)), vehicles=2)
    assert len(two.mission.vehicles) == 2


@pytest.mark.parametrize("flag, bad, says", [
    ("--rule", "qmc", ("--rule", "'sobol'", "'lattice'")),
    ("--meet", "loosen", ("--meet", "'tighten'", "'relax'", "None")),
    ("--strategy", "direct", ("--strategy", "'shorten'", "'time_search'")),
    ("--measure-form", "fast", ("--measure-form", "'kernel'", "'lift'")),
])
def test_a_bad_choice_exits_2_naming_the_option_and_the_choices(flag, bad, says, capsys, ipopt):
    assert main(["run", SCENARIO, "--case", "1", flag, bad]) == 2
    err = capsys.readouterr().err
    assert err.startswith("infmcm: error: ") and f" '{bad}': choose one of" in err
    assert all(c in err for c in says)
    assert ipopt.calls == 0


@pytest.mark.parametrize("flag, bad, says", [
    *(("--retarget", bad, "--retarget " + str(float(bad)) + ": ") for bad in ("0", "1.5")),
    ("--retarget", "half", "--retarget half: "),
    *(("--abandon", bad, "--abandon " + bad + ": ") for bad in ("40", "40,3,1", "x,3")),
    *(("--abandon", bad, "--abandon (") for bad in ("0,3", "40,1")),
    ("--validation-factor", "20", "--validation-factor 20: "),
    ("--ipopt", "max_iter", "--ipopt max_iter: "),
])
def test_a_bad_retarget_abandon_or_pair_exits_2_naming_the_flag_or_option(flag, bad, says, capsys, ipopt):
    assert main(["run", SCENARIO, "--case", "1", flag, bad]) == 2
    err = capsys.readouterr().err
    assert err.startswith("infmcm: error: " + says) and ("give" in err or "expected" in err)
    assert ipopt.calls == 0


@pytest.mark.parametrize("flag", ["--kernel-states", "--kernel-hessian", "--exposure-nodes", "--early-stop",
                                  "--finish", "--plan-start", "--n-time", "--steering", "--guess"])
def test_retired_flags_are_refused(flag, capsys):
    assert main(["run", SCENARIO, "--case", "1", flag, "x"]) == 2
    assert f"unrecognized arguments: {flag} x" in capsys.readouterr().err


def test_lattice_with_a_bad_sample_count_exits_2_before_solving(capsys, ipopt):
    assert main(["run", SCENARIO, "--case", "1", "--rule", "lattice", "--n-samples", "100", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "infmcm: error: PlanOptions: the lattice rule needs n_samples a power of two, got 100" in err
    assert ipopt.calls == 0


def test_scenario_whose_build_takes_no_vehicles_refuses_the_flag(capsys, tmp_path, monkeypatch):
    path = tmp_path / "novehicles.py"
    path.write_text("from infmcm.errors import InfmcmError\n"
                    "CASES = {'a': 'one case'}\n"
                    "def build(case):\n"
                    "    raise InfmcmError(f'built {case}')\n")
    assert main(["run", str(path), "--case", "a", "--vehicles", "2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "infmcm: error:" in err and "does not take --vehicles" in err and "novehicles.py" in err
    # without --vehicles it is built, with the case alone, whatever the planner flags
    assert main(["run", str(path), "--case", "a", "--rule", "halton", "--seed", "1", "--quiet"]) == 2
    assert "built a" in capsys.readouterr().err


def test_scenario_whose_build_takes_any_options_gets_the_vehicles_only(capsys, tmp_path):
    path = tmp_path / "anything.py"
    path.write_text("from infmcm.errors import InfmcmError\n"
                    "CASES = {'a': 'one case'}\n"
                    "def build(case, **options):\n"
                    "    raise InfmcmError(f'got {sorted(options.items())}')\n")
    assert main(["run", str(path), "--case", "a", "--rule", "mc", "--quiet"]) == 2
    assert "got []" in capsys.readouterr().err
    assert main(["run", str(path), "--case", "a", "--vehicles", "3", "--n-samples", "8", "--quiet"]) == 2
    assert "got [('vehicles', 3)]" in capsys.readouterr().err


def test_outcome_record_names_the_sample_rule(case2_outcome):
    assert outcome_record(SCENARIO, case2_outcome, {})["sample_rule"] == "Sobol(n=5, seed=0)"
    assert outcome_record(SCENARIO, case2_outcome.base, {})["sample_rule"] == "Sobol(n=5, seed=0)"
    # a meeting round that doubled the samples: the rule of the returned plan
    base = case2_outcome.base.result
    old = getattr(base, "samples", None)
    base.samples = Sobol(10, seed=0)
    try:
        assert outcome_record(SCENARIO, case2_outcome, {})["sample_rule"] == "Sobol(n=10, seed=0)"
        assert outcome_record(SCENARIO, case2_outcome.base, {})["sample_rule"] == "Sobol(n=10, seed=0)"
    finally:
        base.samples = old


def test_run_with_the_lattice_rule_end_to_end(ipopt, capsys, tmp_path):
    """Case 2 on the stand-in with --rule lattice: case 1's optimisation grid is the
    lattice's points, case 2's in-sample risk is on them, the JSON and the table say so."""
    js = tmp_path / "lattice.json"
    assert main(["run", SCENARIO, "--case", "2", "--n-elements", "3", "--n-samples", "8", "--seed", "2",
                 "--max-steps", "1", "--meet", "none", "--rule", "lattice", "--quiet",
                 "--json", str(js)]) == 1  # the spiral does not reach the risk
    assert ipopt.calls == 1
    rec = json.loads(js.read_text())
    assert rec["options"] == PlanOptions(n_elements=3, n_samples=8, seed=2, max_steps=1, meet=None,
                                         rule="lattice").to_dict()
    assert rec["sample_rule"] == "Lattice(n=8, seed=2)"
    assert rec["n_samples"] == 8
    assert rec["validation_n_samples"] == 256  # >= 20 x 8 in 8 Sobol replicates of 2^5
    out = capsys.readouterr().out
    assert "sample rule" in out and "Lattice(n=8, seed=2)" in out


def test_case_2_in_sample_risk_uses_the_chosen_rule():
    solver = StandInIpopt()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(infmcm.solve, "_check_cyipopt", lambda: solver)
        case = load_scenario(SCENARIO).build("2", vehicles=1)
        outcome = case.run(PlanOptions(n_elements=3, n_samples=8, seed=2, max_steps=1, meet=None,
                                       rule="lattice"), progress=False, log=None)
    rule = Lattice(8, seed=2)
    base = outcome.base.result
    # the optimisation's samples are the lattice's points
    mission = outcome.base.case.mission
    pts = base.results.supports(base.results.model.random_parameters[0])
    assert pts == pytest.approx(rule.samples(mission.area.distribution()).points, abs=1e-12)
    # case 2's in-sample risk is on the same points (not Sobol' ones of the same seed)
    ins = outcome.case.mission.evaluate(base.track, seafloor=outcome.case.evaluate_on, rule=rule,
                                        simulate=False)
    assert outcome.result.risk_in_sample == pytest.approx(ins.risk, rel=1e-12)
    sob = outcome.case.mission.evaluate(base.track, seafloor=outcome.case.evaluate_on,
                                        rule=Sobol(8, seed=2), simulate=False)
    assert abs(sob.risk - ins.risk) > 1e-9
    assert outcome.result.validation.n_samples == 256  # 20 x the rule's 8, as case 1's


# ---------------------------------------------------------------------- the time grid
@pytest.mark.parametrize("bad", ["0", "-5", "nan", "inf", "long"])
def test_an_element_length_that_is_not_positive_seconds_exits_2(bad, capsys, ipopt):
    assert main(["run", SCENARIO, "--case", "1", "--element-s", bad]) == 2
    err = capsys.readouterr().err
    assert ("--element-s long: " in err) if bad == "long" else (f"--element-s {float(bad)}: " in err)
    assert ipopt.calls == 0


def test_element_s_with_n_elements_exits_2_naming_both(capsys, monkeypatch):
    monkeypatch.setattr(Case, "run", lambda *a, **k: pytest.fail("no case may run"))
    assert main(["run", SCENARIO, "--case", "1", "--element-s", "60", "--n-elements", "4", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--n-elements" in err and "--element-s" in err and "not both" in err


def test_paper_scenario_case_3_continuation_windows_and_time_factor():
    """Case 3's continuation: the scenario's windows, wide to narrow, from a long start
    at its time factor, one solve each but the last."""
    sc = load_scenario(SCENARIO)
    case = sc.build("3")
    flat = 1.1 * case.stages[0].sweep_time()  # the continuation's margin
    assert [st.stage_label for st in case.stages] == [f"ripple window {w} rad" for w in sc.CONTINUATION]
    assert [st.seafloor.zones[0].window_rad for st in case.stages] == list(sc.CONTINUATION)
    assert case.stage_options[0]["start_time_s"] == pytest.approx(sc.CONTINUATION_TIME_FACTOR * flat)
    assert [o.get("max_steps") for o in case.stage_options] == [1] * (len(sc.CONTINUATION) - 1) + [None]
    assert sc.CONTINUATION_TIME_FACTOR == 1.1
    assert case.reference == sc.PAPER[1]["3"]


# ---------------------------------------------------------------------- a scenario of the tests' own
@pytest.fixture(scope="module")
def small_scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenario") / "small.py"
    path.write_text(SMALL_SCENARIO)
    return str(path)


def test_the_small_scenario_is_short_and_forwards_no_solver_option(small_scenario):
    text = Path(small_scenario).read_text()
    assert len(text.splitlines()) <= 25
    sc = load_scenario(small_scenario)
    assert list(inspect.signature(sc.build).parameters) == ["case", "vehicles"]
    assert "PlanOptions" not in text and "solve" not in text


@pytest.fixture(scope="module")
def tiny_run(small_scenario, tmp_path_factory):
    """``infmcm run`` of the small scenario's case a, planned for real on a tiny grid:
    (exit status, the outcome Case.run returned, the JSON record, the output directory,
    the printed text)."""
    got = {}
    real = Case.run

    def keeping(self, *a, **kw):
        got["outcome"] = real(self, *a, **kw)
        return got["outcome"]

    where = tmp_path_factory.mktemp("tiny")
    js, out = where / "tiny.json", where / "out"
    argv = ["run", small_scenario, "--measure-form", "kernel", "--n-elements", "8", "--n-samples", "32",
            "--max-steps", "2", "--quiet", "--json", str(js), "--out", str(out)]
    text = io.StringIO()  # capsys is function-scoped; this run is the module's
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(text):
        mp.setattr(Case, "run", keeping)
        code = main(argv)
    return code, got["outcome"], json.loads(js.read_text()), out, text.getvalue()


def test_a_real_run_on_a_tiny_grid_end_to_end(tiny_run):
    code, outcome, rec, out, text = tiny_run
    # two solves a pass do not bracket the minimum: the plan meets the risk, but is
    # 'feasible', not 'optimal', and the exit status says so
    assert code == 3 and not outcome.success and outcome.status == "feasible"
    assert rec["status"] == "feasible" and "the time search ran its max_steps (2)" in rec["status_reason"]
    assert rec["search_ended"] == "max_steps" and rec["time_bracket_s"][1] == rec["mission_time_s"]
    r = outcome.result
    assert r.risk_met
    assert r.results.success and r.converged and r.iterations_total > 0
    # the grid asked for: 8 Radau elements of 2 points, 32 samples, at most 2 solves a pass
    assert rec["n_time"] == 17 and rec["n_samples"] == 32 and len(r.track.times_s) == 17
    assert rec["meet_rounds"][0]["n_time"] == 17 and rec["meet_rounds"][0]["n_samples"] == 32
    assert len(r.history) <= 2 * len(r.rounds)
    assert rec["options"] == PlanOptions(measure_form="kernel", n_elements=8, n_samples=32,
                                         max_steps=2).to_dict()
    assert rec["case"] == "a" and rec["vehicles"] == 1 and rec["requested_risk"] == 0.2
    assert rec["risk_in_sample"] == pytest.approx(r.risk_in_sample) and 0 < r.risk_in_sample <= 0.2 + 1e-9
    assert rec["risk_met"] == r.risk_met == (r.validation.ci95[1] <= 0.2)
    assert rec["validation_n_time"] == 5 * 17
    assert rec["iterations"] == outcome.iterations == r.iterations_total
    assert "risk kernel" not in text  # --quiet: no log
    assert "residual risk, validated" in text and "mission time" in text
    assert {"trajectories.csv", "summary.csv", "validation_samples.csv", "result.json",
            "coverage.png"} <= set(os.listdir(out))
    assert json.loads((out / "result.json").read_text()) == rec


#: a valid value other than the default of every planner option: its flag and the value
FLAG_VALUES = {
    "n_samples": (["--n-samples", "64"], 64),
    "seed": (["--seed", "3"], 3),
    "rule": (["--rule", "halton"], "halton"),
    "n_elements": (["--n-elements", "8"], 8),
    "element_s": (["--element-s", "60"], 60.0),
    "validate": (["--no-validate"], False),
    "meet": (["--meet", "none"], None),
    "strategy": (["--strategy", "time_search"], "time_search"),
    "max_iterations": (["--max-iterations", "900"], 900),
    "max_steps": (["--max-steps", "3"], 3),
    "risk_band": (["--risk-band", "0.05"], 0.05),
    "time_tol": (["--time-tol", "0.02"], 0.02),
    "fair_share": (["--fair-share", "0.25"], 0.25),
    "reseat": (["--reseat", "0.5"], 0.5),
    "start_time_s": (["--start-time-s", "1500"], 1500.0),
    "retarget": (["--retarget", "none"], None),
    "abandon": (["--abandon", "60,2.5"], (60, 2.5)),
    "meet_rounds": (["--meet-rounds", "1"], 1),
    "relax_step": (["--relax-step", "0.1"], 0.1),
    "meet_max_samples": (["--meet-max-samples", "1024"], 1024),
    "validation_factor": (["--validation-factor", "10,4"], (10, 4)),
    "ipopt": (["--ipopt", "max_iter=50,mu_strategy=monotone"], {"max_iter": 50, "mu_strategy": "monotone"}),
    "warm_ipopt": (["--warm-ipopt", "mu_init=1e-4"], {"mu_init": 1e-4}),
    "measure_form": (["--measure-form", "expand"], "expand"),
    "blas_threads": (["--blas-threads", "none"], None),
    "solve_time_limit": (["--solve-time-limit", "30"], 30.0),
    "spiral_turn": (["--spiral-turn", "-1"], -1),
    "spiral_phase_rad": (["--spiral-phase-rad", "3.14"], 3.14),
    "start": (["--start", "split"], "split"),
}


def test_every_planner_option_has_a_flag_value_here():
    user, advanced = fields_by_group()
    assert list(FLAG_VALUES) == [f.name for f in user + advanced]


@pytest.fixture
def recording_run(tiny_run, monkeypatch):
    """Case.run replaced by one that records (case name, fleet size, options) and returns
    the tiny run's outcome."""
    seen = []

    def run(self, options=None, progress=True, log=print, halt=None):
        seen.append((self.name, len(self.mission.vehicles), options))
        return tiny_run[1]

    monkeypatch.setattr(Case, "run", run)
    return seen


@pytest.mark.parametrize("name", [f.name for group in fields_by_group() for f in group])
def test_every_planner_flag_reaches_the_options_of_case_run(name, small_scenario, recording_run, capsys):
    argv, want = FLAG_VALUES[name]
    assert want != getattr(PlanOptions(), name)
    assert main(["run", small_scenario, "--quiet", *argv]) == 3  # the tiny run's outcome: feasible
    ((case, vehicles, options),) = recording_run
    assert (case, vehicles) == ("a", 1)
    got = getattr(options, name)
    assert (dict(got) if isinstance(got, MappingProxyType) else got) == want
    assert options == PlanOptions().replace(**{name: want})  # and nothing else changed


def test_vehicles_reach_build_and_no_flags_give_the_default_options(small_scenario, recording_run, capsys):
    assert main(["run", small_scenario, "--case", "b", "--vehicles", "2", "--quiet"]) == 3
    assert main(["run", small_scenario, "--quiet"]) == 3
    assert recording_run == [("b", 2, PlanOptions()), ("a", 1, PlanOptions())]
