"""The planner's options (infmcm.mcm.PlanOptions): every value checked, copies checked,
JSON-able values, and the command line's flags read into them (no solve here)."""

import argparse
import dataclasses
import json
import types

import pytest

from infmcm.errors import ModelError
from infmcm.mcm import Case, PlanOptions, SearchMission
from infmcm.mcm.plan.options import (IPOPT_OPTIONS, WARM_IPOPT_OPTIONS, add_arguments, fields_by_group,
                                     from_arguments)
from infmcm.sampling import Halton, Lattice, Sobol

NAN, INF = float("nan"), float("inf")

#: bad values of every field
BAD = {
    "n_samples": [0, -1, 1.5, True, "64", None],
    "seed": [-1, 0.5, True, None, "0"],
    "rule": ["qmc", "Sobol", None, 3],
    "n_elements": [0, -3, 2.5, True, "8"],
    "element_s": [0, -5.0, NAN, INF, "40", None, True],
    "validate": [1, 0, "yes", None],
    "meet": ["tight", "none", "None", 1],
    "strategy": ["direct", "bisect", None],
    "max_iterations": [0, -5, 1.5, None, True],
    "max_steps": [0, 1.5, True],
    "risk_band": [0, 1, -0.1, 1.5, NAN, None, "0.03"],
    "time_tol": [0, 1, -0.01, NAN, None],
    "fair_share": [-0.1, 1.5, NAN, None, "0.5"],
    "reseat": [0, 1.5, NAN, "0.75", True],
    "start_time_s": [0, -10.0, INF, NAN, "100"],
    "retarget": [0, 1.5, -0.5, NAN, "0.5"],
    "abandon": [(0, 3.0), (40, 1.0), (40, 0.5), (40.5, 3.0), (True, 3.0), 3.0, ("a", "b"), (40,),
                (40, 3.0, 1)],
    "meet_rounds": [-1, 1.5, None, True],
    "relax_step": [0, 1, -0.05, NAN, None],
    "meet_max_samples": [0, 1.5, True, "64"],
    "validation_factor": [(0, 5), (20, 0), (20,), (20, 5.5), (True, 5), 20, None, (20, 5, 1)],
    "ipopt": [["max_iter", 3], {1: 2}, None, "max_iter=3"],
    "warm_ipopt": [["mu_init", 1e-4], {2.0: 1}, None],
    "measure_form": ["fast", None, "KERNEL"],
    "blas_threads": [0, -1, 1.5, True],
    "solve_time_limit": [0, -1.0, NAN, INF, "30"],
    "spiral_turn": [0, 2, -2, 1.0, True, "1", None],
    "spiral_phase_rad": [NAN, INF, "0", None, True],
    "start": ["lanes", "Spiral", None, 1],
}


def test_every_field_has_bad_values_here():
    assert set(BAD) == {f.name for f in dataclasses.fields(PlanOptions)}


@pytest.mark.parametrize("name, value", [(n, v) for n, vs in BAD.items() for v in vs],
                         ids=lambda x: repr(x)[:20])
def test_a_bad_value_raises_a_model_error_naming_the_option_and_the_fix(name, value):
    with pytest.raises(ModelError) as err:
        PlanOptions(**{name: value})
    text = str(err.value)
    assert text.startswith(f"PlanOptions.{name} = ")
    assert "give" in text or "choose" in text
    # and a checked copy refuses it the same way
    with pytest.raises(ModelError, match=f"PlanOptions.{name} = "):
        PlanOptions().replace(**{name: value})


def test_defaults():
    o = PlanOptions()
    assert (o.n_samples, o.seed, o.rule, o.n_elements, o.element_s, o.validate, o.meet) == (
        512, 0, "sobol", None, 40.0, True, "tighten")
    assert (o.strategy, o.max_iterations, o.max_steps, o.risk_band, o.time_tol, o.fair_share,
            o.start_time_s, o.retarget, o.abandon) == ("shorten", 6000, None, 0.03, 0.01, 0.5, None, 0.5,
                                                       (40, 3.0))
    assert (o.meet_rounds, o.relax_step, o.meet_max_samples, o.validation_factor) == (3, 0.05, None, (20, 5))
    assert dict(o.ipopt) == {} and dict(o.warm_ipopt) == {"mu_strategy": "monotone", "mu_init": 1e-4}
    assert dict(o.warm_ipopt) == dict(WARM_IPOPT_OPTIONS)
    assert (o.blas_threads, o.solve_time_limit) == (1, None)
    assert dict(IPOPT_OPTIONS) == {"max_iter": 1500, "mu_strategy": "adaptive", "tol": 1e-6}
    assert o.ipopt_options() == dict(IPOPT_OPTIONS)
    assert o.ipopt_options(from_cut=True) == {**IPOPT_OPTIONS, **WARM_IPOPT_OPTIONS}
    # the user-facing options first, then the advanced ones
    user, advanced = fields_by_group()
    assert [f.name for f in user] == ["n_samples", "seed", "rule", "n_elements", "element_s",
                                      "validate", "meet"]
    assert [f.name for f in user + advanced] == [f.name for f in dataclasses.fields(PlanOptions)]
    assert all(f.metadata["help"] for f in user + advanced)


def test_options_are_frozen_and_keep_no_reference_to_given_dicts():
    given = {"max_iter": 50}
    o = PlanOptions(ipopt=given)
    given["max_iter"] = 7
    assert o.ipopt["max_iter"] == 50
    with pytest.raises(TypeError):
        o.ipopt["tol"] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.n_samples = 3
    # the IPOPT options of a solve: the planner's, the given ones over them, the warm ones
    # over both for a solve from a plan
    w = PlanOptions(ipopt={"max_iter": 50, "print_level": 0}, warm_ipopt={"max_iter": 9})
    assert w.ipopt_options() == {**IPOPT_OPTIONS, "max_iter": 50, "print_level": 0}
    assert w.ipopt_options(from_cut=True) == {**IPOPT_OPTIONS, "max_iter": 9, "print_level": 0}


def test_pairs_are_kept_as_tuples_of_their_types():
    o = PlanOptions(abandon=[60, 2], validation_factor=[10, 4])
    assert o.abandon == (60, 2.0) and type(o.abandon[1]) is float
    assert o.validation_factor == (10, 4)


def test_replace_returns_a_checked_copy_and_names_the_options_for_an_unknown_name():
    o = PlanOptions(n_samples=64)
    p = o.replace(seed=3, meet=None)
    assert (p.n_samples, p.seed, p.meet) == (64, 3, None) and (o.seed, o.meet) == (0, "tighten")
    assert o.replace() == o
    with pytest.raises(ModelError) as err:
        o.replace(n_time=12, seed=1)
    text = str(err.value)
    assert "no option 'n_time'" in text
    assert all(f.name in text for f in dataclasses.fields(PlanOptions))  # the options it has
    # retired options are unknown names
    for retired in ("early_stop", "finish", "plan_start", "kernel_states", "kernel_hessian",
                    "eliminate_derivatives", "options", "warm_options", "time_limit"):
        with pytest.raises(ModelError, match=f"no option '{retired}'"):
            o.replace(**{retired: None})


def test_to_dict_is_json_able_and_gives_the_options_back():
    o = PlanOptions(n_samples=64, rule="halton", n_elements=12, meet=None, abandon=(60, 2.5),
                    validation_factor=(10, 4), ipopt={"max_iter": 50, "mu_strategy": "monotone"},
                    warm_ipopt={"mu_init": 1e-4}, start_time_s=1500.0, solve_time_limit=30.0)
    d = o.to_dict()
    assert list(d) == [f.name for f in dataclasses.fields(PlanOptions)]
    back = json.loads(json.dumps(d))
    assert back == d
    assert d["abandon"] == [60, 2.5] and d["ipopt"] == {"max_iter": 50, "mu_strategy": "monotone"}
    assert type(d["ipopt"]) is dict and not isinstance(d["ipopt"], types.MappingProxyType)
    assert PlanOptions(**back) == o
    assert json.loads(json.dumps(PlanOptions().to_dict()))["retarget"] == 0.5


def test_the_sample_rule_by_name_and_the_lattice_needs_a_power_of_two():
    assert PlanOptions().sample_rule() == Sobol(512, seed=0)
    assert PlanOptions(n_samples=64, seed=5).sample_rule() == Sobol(64, seed=5)
    assert PlanOptions(n_samples=16, seed=3, rule="halton").sample_rule() == Halton(16, seed=3)
    assert PlanOptions(n_samples=64, rule="lattice").sample_rule() == Lattice(64, seed=0)
    for n in (100, 3, 48):
        with pytest.raises(ModelError, match=f"lattice rule needs n_samples a power of two, got {n}"):
            PlanOptions(n_samples=n, rule="lattice")
        with pytest.raises(ModelError, match="power of two"):
            PlanOptions(n_samples=n).replace(rule="lattice")
    with pytest.raises(ModelError, match="PlanOptions.rule = 'qmc': choose one of 'sobol', 'halton', "
                                         "'lattice', 'mc'"):
        PlanOptions(rule="qmc")


def test_solve_and_case_run_take_plan_options_or_changes_only():
    mission = SearchMission()
    with pytest.raises(ModelError, match="options must be a PlanOptions"):
        mission.solve({"n_samples": 64})
    with pytest.raises(ModelError, match="no option 'n_time'"):
        mission.solve(PlanOptions(), n_time=8)
    with pytest.raises(ModelError, match="PlanOptions.n_samples = 0"):
        mission.solve(n_samples=0)
    case = Case("x", "one stage", stages=[mission])
    with pytest.raises(ModelError, match="Case.run: options must be a PlanOptions"):
        case.run({"n_samples": 64}, progress=False, log=None)


# ---------------------------------------------------------------------- the flags
def parse(*argv):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(list(argv))


#: a flag of every option, its text (a value other than the default) and what it reads as
FLAGS = {
    "n_samples": (["--n-samples", "64"], 64),
    "seed": (["--seed", "3"], 3),
    "rule": (["--rule", "halton"], "halton"),
    "n_elements": (["--n-elements", "8"], 8),
    "element_s": (["--element-s", "60"], 60.0),
    "validate": (["--no-validate"], False),
    "meet": (["--meet", "relax"], "relax"),
    "strategy": (["--strategy", "time_search"], "time_search"),
    "max_iterations": (["--max-iterations", "900"], 900),
    "max_steps": (["--max-steps", "3"], 3),
    "risk_band": (["--risk-band", "0.05"], 0.05),
    "time_tol": (["--time-tol", "0.02"], 0.02),
    "fair_share": (["--fair-share", "0.25"], 0.25),
    "reseat": (["--reseat", "none"], None),
    "start_time_s": (["--start-time-s", "1500"], 1500.0),
    "retarget": (["--retarget", "0.7"], 0.7),
    "abandon": (["--abandon", "60,2.5"], (60, 2.5)),
    "meet_rounds": (["--meet-rounds", "1"], 1),
    "relax_step": (["--relax-step", "0.1"], 0.1),
    "meet_max_samples": (["--meet-max-samples", "1024"], 1024),
    "validation_factor": (["--validation-factor", "10,4"], (10, 4)),
    "ipopt": (["--ipopt", "max_iter=50,mu_strategy=monotone,tol=1e-5"],
              {"max_iter": 50, "mu_strategy": "monotone", "tol": 1e-5}),
    "warm_ipopt": (["--warm-ipopt", "mu_init=1e-4"], {"mu_init": 1e-4}),
    "measure_form": (["--measure-form", "expand"], "expand"),
    "blas_threads": (["--blas-threads", "2"], 2),
    "solve_time_limit": (["--solve-time-limit", "30"], 30.0),
    "spiral_turn": (["--spiral-turn", "-1"], -1),
    "spiral_phase_rad": (["--spiral-phase-rad", "1.5"], 1.5),
    "start": (["--start", "spiral"], "spiral"),
}


def test_every_option_has_a_flag_here():
    assert set(FLAGS) == {f.name for f in dataclasses.fields(PlanOptions)}


@pytest.mark.parametrize("name", list(FLAGS))
def test_from_arguments_reads_each_flag(name):
    argv, want = FLAGS[name]
    default = getattr(PlanOptions(), name)
    assert want != default  # the flag changes something
    got = from_arguments(parse(*argv))
    value = getattr(got, name)
    assert (dict(value) if isinstance(value, types.MappingProxyType) else value) == want
    assert type(value if not isinstance(value, types.MappingProxyType) else dict(value)) is type(want)
    # and nothing else
    assert got == PlanOptions().replace(**{name: want})


@pytest.mark.parametrize("argv, name", [
    (["--n-elements", "none"], "n_elements"), (["--meet", "none"], "meet"),
    (["--meet", "None"], "meet"), (["--start-time-s", "none"], "start_time_s"),
    (["--retarget", "none"], "retarget"), (["--abandon", "none"], "abandon"),
    (["--meet-max-samples", " NONE "], "meet_max_samples"), (["--blas-threads", "none"], "blas_threads"),
    (["--solve-time-limit", "none"], "solve_time_limit"),
])
def test_none_reads_as_none(argv, name):
    assert getattr(from_arguments(parse(*argv)), name) is None


def test_flags_not_given_leave_the_base_options():
    assert from_arguments(parse()) == PlanOptions()
    base = PlanOptions(n_samples=64, seed=9)
    assert from_arguments(parse(), base=base) == base
    assert from_arguments(parse("--seed", "2"), base=base) == base.replace(seed=2)
    # the key=value dicts: numbers as numbers, the rest as text, empty items skipped
    assert dict(from_arguments(parse("--ipopt", "print_level=0, linear_solver=mumps,,")).ipopt) == {
        "print_level": 0, "linear_solver": "mumps"}
    assert from_arguments(parse("--ipopt", "")).ipopt == {}
    # --no-validate is the only way to turn validation off; there is no --validate
    assert parse().validate is None and parse("--no-validate").validate is False
    with pytest.raises(SystemExit):
        parse("--validate")


@pytest.mark.parametrize("argv, flag", [
    (["--n-samples", "abc"], "--n-samples"), (["--n-samples", "1.5"], "--n-samples"),
    (["--seed", "x"], "--seed"), (["--n-elements", "eight"], "--n-elements"),
    (["--element-s", "long"], "--element-s"), (["--max-steps", "2.0"], "--max-steps"),
    (["--risk-band", "small"], "--risk-band"), (["--start-time-s", "soon"], "--start-time-s"),
    (["--retarget", "half"], "--retarget"), (["--abandon", "40"], "--abandon"),
    (["--abandon", "40,3,1"], "--abandon"), (["--abandon", "x,3"], "--abandon"),
    (["--abandon", "40,y"], "--abandon"), (["--validation-factor", "20"], "--validation-factor"),
    (["--validation-factor", "20,5.5"], "--validation-factor"), (["--ipopt", "max_iter"], "--ipopt"),
    (["--warm-ipopt", "=3"], "--warm-ipopt"), (["--meet-max-samples", "many"], "--meet-max-samples"),
    (["--blas-threads", "two"], "--blas-threads"), (["--solve-time-limit", "1m"], "--solve-time-limit"),
    (["--meet-rounds", "1.5"], "--meet-rounds"), (["--relax-step", "5%"], "--relax-step"),
    (["--time-tol", "tiny"], "--time-tol"),
])
def test_a_flag_value_that_does_not_read_names_the_flag(argv, flag):
    with pytest.raises(ModelError) as err:
        from_arguments(parse(*argv))
    text = str(err.value)
    assert text.startswith(f"{flag} {argv[1]}: ") and "expected" in text


@pytest.mark.parametrize("argv, name", [
    (["--n-samples", "0"], "n_samples"), (["--rule", "qmc"], "rule"), (["--meet", "loosen"], "meet"),
    (["--strategy", "direct"], "strategy"), (["--retarget", "0"], "retarget"),
    (["--abandon", "0,3"], "abandon"), (["--abandon", "40,1"], "abandon"),
    (["--element-s", "nan"], "element_s"), (["--element-s", "-5"], "element_s"),
    (["--measure-form", "fast"], "measure_form"), (["--validation-factor", "0,5"], "validation_factor"),
])
def test_a_flag_value_that_reads_but_is_bad_names_the_flag(argv, name):
    """Read, then refused by PlanOptions: the message names the flag the user typed."""
    with pytest.raises(ModelError) as err:
        from_arguments(parse(*argv))
    flag = "--" + name.replace("_", "-")
    assert str(err.value).startswith(f"{flag} ") and "PlanOptions." not in str(err.value)


def test_every_flag_defaults_to_not_given_and_its_help_shows_the_default(monkeypatch):
    monkeypatch.setenv("COLUMNS", "2000")  # one line a flag: the help is not wrapped
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert all(v is None for v in vars(parser.parse_args([])).values())
    text = parser.format_help()
    assert "planner options" in text and "advanced planner options" in text
    assert "(default: 512)" in text and "(default: 40,3.0)" in text and "(default: none)" in text
    for name, (argv, _) in FLAGS.items():
        assert argv[0] in text
