"""The ``infmcm`` command line: listing, input errors, the results record and table.

No optimisation runs here. Where a case has to "run", IPOPT is replaced by a stand-in
that returns at once with a chosen return code and leaves every variable at its start
value (the initial spiral): everything else (the paper scenario, transcription, results,
track, validation by simulation, the record, the table, the files) is the real code.
"""

import json
import os
from pathlib import Path
from types import SimpleNamespace

import pytest

import infmcm.solve
import infmcm.cli
from infmcm.cli import _parser, format_table, load_scenario, main, outcome_record
from infmcm.errors import InfmcmError, ModelError
from infmcm.sampling import RULES, Lattice, Sobol

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "scenarios" / "paper_sand_ripples.py")
QUADRILATERAL = str(ROOT / "scenarios" / "quadrilateral_area.py")

RECORD_KEYS = {
    "scenario", "case", "vehicles", "requested_risk", "risk_in_sample", "risk_validated",
    "mission_time_s", "compute_time_s", "solver_status", "iterations", "n_time", "n_samples",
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


TINY = dict(n_time=3, n_samples=5, seed=0, strategy="direct", meet=None)  # 3 Radau elements (7 points), 5 samples, one pass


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
    with pytest.raises(InfmcmError, match=f"defines no {missing}"):
        load_scenario(str(path))


def test_bad_numbers_are_rejected_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", SCENARIO, "--case", "1", "--n-samples", "0"])
    assert exc.value.code == 2
    assert "not a positive integer" in capsys.readouterr().err


# ---------------------------------------------------------------------- the table
def _record(**over):
    rec = {
        "scenario": "paper_sand_ripples", "case": "1", "vehicles": 1, "requested_risk": 0.1,
        "risk_in_sample": 0.1, "risk_validated": 0.1012, "risk_validated_stderr": 0.003,
        "risk_validated_ci95": [0.09532, 0.10708], "validation_n_samples": 4000,
        "validation_n_time": 1005, "mission_time_s": 2150.25, "compute_time_s": 31.5,
        "solver_status": "optimal", "ipopt_status": "Solve_Succeeded", "iterations": 87,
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
    text = format_table(_record(mission_time_s=None, risk_in_sample=None, solver_status="iteration_limit"))
    assert "iteration_limit" in text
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
        case = load_scenario(SCENARIO).build("2", vehicles=1, **TINY)
        outcome = case.run(progress=False, log=None)
    assert solver.calls == 1  # only the track's case is "solved"
    return outcome


def test_outcome_record_of_a_case_1_outcome(case2_outcome):
    outcome = case2_outcome.base
    assert outcome.case.name == "1" and not outcome.case.evaluation_only
    rec = outcome_record(SCENARIO, outcome, {"n_time": 3})
    assert RECORD_KEYS <= set(rec)
    mission = outcome.case.mission
    assert not mission.seafloor.zones
    assert rec["scenario"] == "paper_sand_ripples" and rec["case"] == "1"
    assert rec["vehicles"] == 1 and rec["requested_risk"] == 0.1
    assert rec["solver_status"] == "optimal" and rec["ipopt_status"] == "Solve_Succeeded"
    assert rec["iterations"] == 0  # the stand-in iterates not at all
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
    assert rec["options"] == {"n_time": 3}
    json.dumps(rec)  # serialisable as it stands


def test_outcome_record_of_an_evaluation_only_case(case2_outcome):
    outcome = case2_outcome
    assert outcome.case.evaluation_only and outcome.case.mission.seafloor.zones
    assert outcome.solver_status == "evaluated" and outcome.success
    rec = outcome_record(SCENARIO, outcome, {})
    assert RECORD_KEYS <= set(rec)
    assert rec["case"] == "2" and rec["vehicles"] == 1 and rec["solver_status"] == "evaluated"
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
    """``run`` end to end from the case's outcome (the fixture's, not run again)."""
    from infmcm.mcm.cases import Case

    built = {}

    def run(self, progress=True, log=print):
        built.update(name=self.name, options=self.solve_options)
        return case2_outcome

    monkeypatch.setattr(Case, "run", run)
    out, js = tmp_path / "out", tmp_path / "case2.json"
    argv = ["run", SCENARIO, "--case", "2", "--n-time", "3", "--n-samples", "5", "--quiet",
            "--out", str(out), "--json", str(js)]
    assert main(argv) == 0
    assert built == {"name": "2", "options": {"n_time": 3, "n_samples": 5, "seed": 0, "strategy": "shorten",
                                                 "max_steps": 8, "meet": "tighten",
                                                 "samples": Sobol(5, seed=0)}}
    text = capsys.readouterr().out
    assert "residual risk, validated" in text and "paper" in text and "55.75 %" in text
    rec = json.loads(js.read_text())
    assert RECORD_KEYS <= set(rec)
    assert rec["options"] == {"n_time": 3, "n_samples": 5}
    # the evaluated track's own case (1, flat floor) comes along
    base = rec["track_case"]
    assert base["case"] == "1" and base["solver_status"] == case2_outcome.base.solver_status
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
    assert main(["run", SCENARIO, "--case", "1", "--n-time", "3", "--n-samples", "5",
                 "--strategy", "direct", "--quiet"]) == 1
    cap = capsys.readouterr()
    # the table still prints, with IPOPT's status
    assert "Maximum_Iterations_Exceeded" in cap.out and "mission time" in cap.out
    assert "Maximum_Iterations_Exceeded" in cap.err and "the solve failed" in cap.err
    # the initial guess is far from the 10 % risk: the note says so
    assert "NOT met" in cap.out


def test_cli_strategies_are_the_missions():
    from infmcm.mcm.mission import STRATEGIES

    assert infmcm.cli.STRATEGIES == STRATEGIES


# ---------------------------------------------------------------------- the sample rule
@pytest.mark.parametrize("name", sorted(RULES))
@pytest.mark.parametrize("path", [SCENARIO, QUADRILATERAL], ids=["paper", "quadrilateral"])
def test_scenario_build_puts_the_chosen_rule_in_the_solve_options(path, name):
    sc = load_scenario(path)
    for case_name in sc.CASES:
        case = sc.build(case_name, n_samples=16, seed=3, rule=name)
        opts = case.solve_options
        assert type(opts["samples"]) is RULES[name]
        assert opts["samples"] == RULES[name](16, seed=3)
        assert (opts["n_samples"], opts["seed"]) == (16, 3)  # kept for reporting
        assert "rule" not in opts  # SearchMission.solve takes samples=, not rule=
        if case.track_of is not None:
            assert case.track_of.solve_options["samples"] == RULES[name](16, seed=3)


@pytest.mark.parametrize("path", [SCENARIO, QUADRILATERAL], ids=["paper", "quadrilateral"])
def test_scenario_default_rule_is_the_sobol_rule_solve_would_build(path):
    sc = load_scenario(path)
    assert sc.build("1").solve_options["samples"] == Sobol(512, seed=0)
    assert sc.build("1", n_samples=64, seed=5).solve_options["samples"] == Sobol(64, seed=5)
    with pytest.raises(ModelError, match="sample rule 'qmc': choose one of 'sobol', 'halton', 'lattice', 'mc'"):
        sc.build("1", rule="qmc")
    with pytest.raises(ModelError, match=r"Lattice\(n=100\).*power of two.*use n=128"):
        sc.build("1", n_samples=100, rule="lattice")


def test_parser_accepts_the_rules_and_exposure_nodes():
    parse = _parser().parse_args
    for name in ("sobol", "halton", "lattice", "mc"):
        assert parse(["run", SCENARIO, "--case", "1", "--rule", name]).rule == name
    assert parse(["run", SCENARIO, "--case", "1"]).rule is None
    for name in ("scheme", "ends"):
        assert parse(["run", SCENARIO, "--case", "1", "--exposure-nodes", name]).exposure_nodes == name
    assert parse(["run", SCENARIO, "--case", "1"]).exposure_nodes is None
    for name in ("integrated", "driven", "inputs"):
        assert parse(["run", SCENARIO, "--case", "1", "--kernel-states", name]).kernel_states == name
    assert parse(["run", SCENARIO, "--case", "1"]).kernel_states is None
    for name in ("exact", "saddle_free"):
        assert parse(["run", SCENARIO, "--case", "1", "--kernel-hessian", name]).kernel_hessian == name
    assert parse(["run", SCENARIO, "--case", "1", "--kernel-hessian", "exact,saddle_free"]
                 ).kernel_hessian == ("exact", "saddle_free")
    assert parse(["run", SCENARIO, "--case", "1"]).kernel_hessian is None
    assert parse(["run", SCENARIO, "--case", "1", "--retarget", "0.7"]).retarget == 0.7
    assert parse(["run", SCENARIO, "--case", "1", "--retarget", "none"]).retarget == "none"
    assert parse(["run", SCENARIO, "--case", "1"]).retarget is None
    assert parse(["run", SCENARIO, "--case", "1", "--abandon", "60,2.5"]).abandon == (60, 2.5)
    assert parse(["run", SCENARIO, "--case", "1", "--abandon", "none"]).abandon == "none"
    assert parse(["run", SCENARIO, "--case", "1"]).abandon is None


@pytest.mark.parametrize("flag, bad, choices", [
    ("--rule", "qmc", ("sobol", "lattice")),
    ("--exposure-nodes", "mid", ("'scheme'", "'ends'")),
    ("--kernel-states", "states", ("'integrated'", "'inputs'")),
])
def test_a_bad_choice_exits_2_naming_the_flag_and_the_choices(flag, bad, choices, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", SCENARIO, "--case", "1", flag, bad])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and f"invalid choice: '{bad}'" in err and all(c in err for c in choices)


@pytest.mark.parametrize("argv, options", [
    (["--rule", "mc"], {"rule": "mc"}),
    (["--rule", "lattice", "--n-samples", "64", "--seed", "4"], {"rule": "lattice", "n_samples": 64, "seed": 4}),
    (["--element-s", "60"], {"element_s": 60.0}),
    (["--exposure-nodes", "ends"], {"exposure_nodes": "ends"}),
    (["--kernel-states", "inputs"], {"kernel_states": "inputs"}),
    (["--kernel-hessian", "exact"], {"kernel_hessian": "exact"}),
    (["--retarget", "none"], {"retarget": None}),
    (["--retarget", "0.7"], {"retarget": 0.7}),
    (["--abandon", "none"], {"abandon": None}),
    (["--abandon", "60,2.5"], {"abandon": (60, 2.5)}),
    ([], {}),  # not given: not passed, the scenario's default holds
])
def test_cli_passes_the_rule_to_build_only_when_given(argv, options, monkeypatch, capsys):
    seen = {}

    def build_case(scenario, path, case, opts):
        seen.update(opts)
        raise InfmcmError("stop here")

    monkeypatch.setattr(infmcm.cli, "build_case", build_case)
    assert main(["run", SCENARIO, "--case", "1", "--quiet", *argv]) == 2
    assert seen == options
    assert "stop here" in capsys.readouterr().err


def test_lattice_with_a_bad_sample_count_exits_2_before_solving(capsys, ipopt):
    assert main(["run", SCENARIO, "--case", "1", "--rule", "lattice", "--n-samples", "100", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "infmcm: error: Lattice(n=100)" in err and "power of two" in err and "n=128" in err
    assert ipopt.calls == 0


def test_scenario_whose_build_takes_no_rule_exits_2_naming_the_flag(capsys, tmp_path):
    path = tmp_path / "norule.py"
    path.write_text("CASES = {'a': 'one case'}\n"
                    "def build(case, n_time=None, seed=0):\n"
                    "    raise AssertionError('build must not be called')\n")
    assert main(["run", str(path), "--case", "a", "--rule", "halton", "--seed", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "infmcm: error:" in err and "does not take --rule" in err and "norule.py" in err
    assert "(it takes n_time, seed)" in err
    # the same for the other options
    assert main(["run", str(path), "--case", "a", "--vehicles", "2", "--n-samples", "8", "--quiet"]) == 2
    assert "does not take --vehicles, --n-samples" in capsys.readouterr().err


def test_scenario_whose_build_takes_any_options_gets_the_rule(capsys, tmp_path):
    path = tmp_path / "anything.py"
    path.write_text("from infmcm.errors import InfmcmError\n"
                    "CASES = {'a': 'one case'}\n"
                    "def build(case, **options):\n"
                    "    raise InfmcmError(f'got {sorted(options.items())}')\n")
    assert main(["run", str(path), "--case", "a", "--rule", "mc", "--quiet"]) == 2
    assert "got [('rule', 'mc')]" in capsys.readouterr().err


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
    assert main(["run", SCENARIO, "--case", "2", "--n-time", "3", "--n-samples", "8", "--seed", "2",
                 "--strategy", "direct", "--meet", "none", "--rule", "lattice", "--quiet",
                 "--json", str(js)]) == 0
    assert ipopt.calls == 1
    rec = json.loads(js.read_text())
    assert rec["options"] == {"n_time": 3, "n_samples": 8, "seed": 2, "strategy": "direct",
                              "meet": None, "rule": "lattice"}
    assert rec["sample_rule"] == "Lattice(n=8, seed=2)"
    assert rec["n_samples"] == 8
    assert rec["validation_n_samples"] == 256  # >= 20 x 8 in 8 Sobol replicates of 2^5
    out = capsys.readouterr().out
    assert "sample rule" in out and "Lattice(n=8, seed=2)" in out


def test_case_2_in_sample_risk_uses_the_chosen_rule():
    solver = StandInIpopt()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(infmcm.solve, "_check_cyipopt", lambda: solver)
        case = load_scenario(SCENARIO).build("2", vehicles=1, n_time=3, n_samples=8, seed=2,
                                             strategy="direct", meet=None, rule="lattice")
        outcome = case.run(progress=False, log=None)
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
def test_parser_rejects_an_element_length_that_is_not_positive_seconds(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", SCENARIO, "--case", "1", "--element-s", bad])
    assert exc.value.code == 2
    assert "--element-s" in capsys.readouterr().err


def test_element_s_with_n_time_exits_2_naming_both(capsys):
    assert main(["run", SCENARIO, "--case", "1", "--element-s", "60", "--n-time", "4", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--n-time" in err and "--element-s" in err and "not both" in err


@pytest.mark.parametrize("path", [SCENARIO, QUADRILATERAL], ids=["paper", "quadrilateral"])
def test_scenario_build_sets_exposure_nodes_on_every_stage(path):
    sc = load_scenario(path)
    for case_name in sc.CASES:
        for given, expect in ((None, "scheme"), ("ends", "ends")):
            case = sc.build(case_name, **({} if given is None else {"exposure_nodes": given}))
            solved = case.track_of if case.track_of is not None else case
            assert [st.exposure_nodes for st in solved.stages] == [expect] * len(solved.stages)


@pytest.mark.parametrize("path", [SCENARIO, QUADRILATERAL], ids=["paper", "quadrilateral"])
@pytest.mark.parametrize("key, given", [("kernel_states", "inputs"), ("kernel_hessian", "exact"),
                                        ("retarget", None), ("retarget", 0.7),
                                        ("abandon", None), ("abandon", (60, 2.5))])
def test_scenario_build_passes_solve_options_to_every_solve_only_when_given(path, key, given):
    sc = load_scenario(path)
    for case_name in sc.CASES:
        default, passed = sc.build(case_name), sc.build(case_name, **{key: given})
        for case, present in ((default, False), (passed, True)):
            solved = case.track_of if case.track_of is not None else case
            assert (key in solved.solve_options) == present
            if present:
                assert solved.solve_options[key] == given


@pytest.mark.parametrize("flag, bad, says", [
    *(("--retarget", bad, ("(0, 1]", "'none'")) for bad in ("0", "1.5", "half")),
    *(("--abandon", bad, ("K,F", "'none'")) for bad in ("40", "0,3", "40,1", "40,3,1", "x,3")),
    *(("--kernel-hessian", bad, ("'exact', 'saddle_free'", "a pair")) for bad in ("convex", "exact,",
                                                                               "exact,exact,exact")),
])
def test_a_bad_retarget_abandon_or_kernel_hessian_exits_2_naming_the_flag(flag, bad, says, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", SCENARIO, "--case", "1", flag, bad])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and all(text in err for text in says)


def test_paper_scenario_case_3_continuation_windows_and_time_factor():
    """Case 3's continuation: the scenario's windows at its time factor by default, or
    the ones given to build."""
    sc = load_scenario(SCENARIO)
    default, given = sc.build("3"), sc.build("3", windows=(0.4, 0.1), time_factor=1.5)
    flat = 1.1 * default.stages[0].sweep_time()  # the continuation's margin
    assert [st.stage_label for st in default.stages] == [f"ripple window {w} rad" for w in sc.CONTINUATION]
    assert default.stage_options[0]["start_time_s"] == pytest.approx(sc.CONTINUATION_TIME_FACTOR * flat)
    assert [st.stage_label for st in given.stages] == ["ripple window 0.4 rad", "ripple window 0.1 rad"]
    assert given.stage_options[0]["start_time_s"] == pytest.approx(1.5 * flat)
    assert sc.CONTINUATION_TIME_FACTOR == 1.1


@pytest.mark.parametrize("path", [SCENARIO, QUADRILATERAL], ids=["paper", "quadrilateral"])
def test_scenario_build_puts_element_s_in_every_solve_option_only_when_given(path):
    sc = load_scenario(path)
    for case_name in sc.CASES:
        assert "element_s" not in sc.build(case_name).solve_options  # the mission's default
        case = sc.build(case_name, element_s=60)
        assert case.solve_options["element_s"] == 60.0
        if case.track_of is not None:
            assert case.track_of.solve_options["element_s"] == 60.0
