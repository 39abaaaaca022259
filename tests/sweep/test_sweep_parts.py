"""The sweep's parts without an engine: task keys, the run arguments a task hands to
``infmcm run``, the start variants, Case.with_risk, and the analysis of a table."""

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import infmcm
from infmcm.cli import _parser, load_scenario
from infmcm.errors import InfmcmError, ModelError
from infmcm.mcm import PlanOptions
from infmcm.mcm.plan.options import from_arguments
from infmcm.sweep import best_start, fleet_sizing, grid, pareto_front, parse_list, start_tasks
from infmcm.sweep.runner import flatten, run_arguments
from infmcm.sweep.tasks import options_from_dict

HERE = Path(__file__).resolve().parent
TINY = str(HERE / "tiny_scenario.py")
PAPER = str(HERE.parents[1] / "scenarios" / "paper_sand_ripples.py")


def test_lists_and_ranges_read_as_given():
    assert parse_list("0-3", int, "--seeds") == [0, 1, 2, 3]
    assert parse_list("1,2,5-6", int, "--vehicles") == [1, 2, 5, 6]
    assert parse_list("0.05,0.1", float, "--risk") == [0.05, 0.1]
    with pytest.raises(InfmcmError, match="--seeds"):
        parse_list("3-1", int, "--seeds")
    with pytest.raises(InfmcmError, match="--risk"):
        parse_list("a", float, "--risk")


def test_the_package_is_callable_as_sweep():
    assert callable(infmcm.sweep) and infmcm.sweep.grid is grid


def test_keys_are_readable_unique_and_follow_the_options():
    opts = PlanOptions(n_elements=6)
    tasks = grid(TINY, ["1"], [1, 2], [0.05, 0.2], [0, 1], opts)
    keys = [t.key for t in tasks]
    assert len(set(keys)) == 8 and keys[0].startswith("c1_v1_r0.05_s0_k0_")
    again = grid(TINY, ["1"], [1, 2], [0.05, 0.2], [0, 1], opts)
    assert [t.key for t in again] == keys
    other = grid(TINY, ["1"], [1], [0.05], [0], opts.replace(n_samples=64))
    assert other[0].key != keys[0]
    with pytest.raises(InfmcmError, match="twice"):
        grid(TINY, ["1"], [1, 1], [0.05], [0], opts)


def test_a_tasks_arguments_give_back_its_options():
    """What a task hands to `infmcm run` reads back to the task's own options."""
    opts = PlanOptions(n_elements=6, n_samples=16, validate=False, meet=None, abandon=None,
                       validation_factor=(2, 3), ipopt={"max_iter": 7, "tol": 1e-7},
                       retarget=None, start_time_s=123.5)
    for task in start_tasks(TINY, "1", 2, 0.15, opts, 4):
        args = _parser().parse_args(run_arguments(task, "/tmp/x"))
        assert args.vehicles == 2 and args.risk == 0.15 and args.case == "1"
        assert from_arguments(args) == task.plan_options()
        assert options_from_dict(task.options) == task.plan_options()


def test_a_task_with_a_baseline_asks_run_for_it_and_has_its_own_key():
    import dataclasses

    (task,) = grid(TINY, ["1"], options=PlanOptions(n_elements=6))
    with_base = dataclasses.replace(task, baseline="lawnmower")
    args = _parser().parse_args(run_arguments(with_base, "/tmp/x"))
    assert args.baseline == "lawnmower" and _parser().parse_args(run_arguments(task, "/tmp/x")).baseline is None
    assert with_base.key != task.key and with_base.key.startswith("c1_v-_r-_s0_k0_")


def test_start_variants_differ_and_start_zero_is_the_default():
    opts = PlanOptions()
    tasks = start_tasks(PAPER, "1", 1, None, opts, 8)
    variants = {(t.options["seed"], t.options["spiral_turn"], t.options["spiral_phase_rad"]) for t in tasks}
    assert len(variants) == 8
    assert tasks[0].plan_options() == opts
    assert {t.options["spiral_turn"] for t in tasks} == {1, -1}
    assert {round(math.degrees(t.options["spiral_phase_rad"])) for t in tasks} == {0, 90, 180, 270}


def test_spiral_variants_and_their_checks():
    mission = load_scenario(PAPER).build("1").mission
    base = mission.initial_track(mission_time_s=1000.0)
    same = mission.initial_track(mission_time_s=1000.0, turn=1, phase_rad=0.0)
    for a, b in zip(base.states[0].values(), same.states[0].values()):
        assert np.array_equal(a, b)
    mirror = mission.initial_track(mission_time_s=1000.0, turn=-1)
    v = mission.vehicles[0]
    # the mirror image about the start heading (heading 0: y mirrored about y0)
    assert np.allclose(mirror.states[0]["y"] - v.y0, -(base.states[0]["y"] - v.y0))
    assert np.allclose(mirror.states[0]["x"], base.states[0]["x"])
    turned = mission.initial_track(mission_time_s=1000.0, phase_rad=math.pi / 2)
    assert np.allclose(turned.states[0]["psi"], base.states[0]["psi"] + math.pi / 2)
    with pytest.raises(ModelError, match="spiral_turn"):
        PlanOptions(spiral_turn=0)
    with pytest.raises(ModelError, match="spiral_phase_rad"):
        PlanOptions(spiral_phase_rad=float("nan"))


def test_with_risk_sets_every_stage_and_the_evaluated_case():
    scen = load_scenario(PAPER)
    c3 = scen.build("3").with_risk(0.05)
    assert [m.risk for m in c3.stages] == [0.05] * len(c3.stages)
    assert c3.stage_options == scen.build("3").stage_options
    c2 = scen.build("2").with_risk(0.2)
    assert c2.mission.risk == 0.2 and c2.track_of.mission.risk == 0.2
    assert scen.build("1").mission.risk == 0.1  # the scenario's own is untouched
    with pytest.raises(ModelError, match="probability"):
        scen.build("1").with_risk(1.5)


def test_a_record_flattens_to_columns():
    row = flatten({"risk_validated_ci95": [0.08, 0.09], "options": {"seed": 0}, "meet_rounds": [],
                   "mission_time_s": 10.0})
    assert row == {"risk_validated_low": 0.08, "risk_validated_high": 0.09,
                   "options": '{"seed": 0}', "meet_rounds": "[]", "mission_time_s": 10.0}


def _table():
    rows = []
    # (vehicles, risk, seed, time, validated, upper)
    for v, r, s, T, val, hi in [(1, 0.1, 0, 2300, 0.095, 0.099), (1, 0.1, 1, 2250, 0.097, 0.101),
                                (2, 0.1, 0, 1200, 0.090, 0.095), (1, 0.05, 0, 3000, 0.052, 0.055),
                                (2, 0.05, 0, 1600, 0.046, 0.049), (3, 0.05, 0, 1100, 0.047, 0.049),
                                (1, 0.2, 0, 1800, 0.19, 0.195), (1, 0.2, 1, 1700, 0.18, 0.19)]:
        rows.append({"key": f"k{v}{r}{s}", "task_status": "done", "case": "1", "vehicles": v,
                     "requested_risk": r, "seed": s, "start": s, "mission_time_s": float(T),
                     "risk_validated": val, "risk_validated_low": val - 0.004, "risk_validated_high": hi})
    rows.append({"key": "bad", "task_status": "failed", "case": "1", "vehicles": 1, "requested_risk": 0.01,
                 "seed": 0, "start": 0, "mission_time_s": None, "risk_validated": None,
                 "risk_validated_low": None, "risk_validated_high": None})
    return pd.DataFrame(rows)


def test_fleet_sizing_takes_the_fewest_vehicles_that_meet_each_risk():
    t = fleet_sizing(_table()).set_index("requested_risk")
    assert t.loc[0.05, "vehicles"] == 2 and t.loc[0.05, "mission_time_s"] == 1600
    assert t.loc[0.1, "vehicles"] == 1 and t.loc[0.1, "mission_time_s"] == 2300  # 2250 misses
    assert t.loc[0.2, "vehicles"] == 1 and t.loc[0.2, "mission_time_s"] == 1700
    assert pd.isna(t.loc[0.01, "vehicles"]) and "no fleet size" in t.loc[0.01, "note"]
    within = fleet_sizing(_table(), within_s=1500).set_index("requested_risk")
    assert within.loc[0.05, "vehicles"] == 3 and within.loc[0.1, "vehicles"] == 2
    assert pd.isna(within.loc[0.2, "vehicles"]) and "within 1500 s" in within.loc[0.2, "note"]


def test_a_table_without_a_plan_has_no_front_and_says_so(tmp_path):
    from infmcm.sweep import pareto_figure, write_analysis

    df = pd.DataFrame([{"key": "a", "task_status": "time_limit", "case": "1", "vehicles": 1,
                        "requested_risk": 0.05, "seed": 0, "start": 0}])
    t = fleet_sizing(df)
    assert len(t) == 1 and pd.isna(t.loc[0, "vehicles"]) and "no fleet size" in t.loc[0, "note"]
    assert pareto_front(df).empty and pareto_figure(df, str(tmp_path / "p.png")) is None
    assert best_start(df) is None
    assert set(write_analysis(df, str(tmp_path))) == {"fleet_sizing"}


def test_the_pareto_front_keeps_the_plans_nothing_beats():
    front = pareto_front(_table())
    one = front[front["vehicles"] == 1].sort_values("risk_validated")
    # (0.052, 3000), (0.095, 2300), (0.097, 2250), (0.18, 1700); (0.19, 1800) is beaten
    assert one["mission_time_s"].tolist() == [3000, 2300, 2250, 1700]


def test_the_best_start_is_the_shortest_that_meets_its_risk():
    df = _table()
    df = df[df["requested_risk"] == 0.1]
    assert best_start(df)["mission_time_s"] == 1200
    assert best_start(df[df["vehicles"] == 1])["mission_time_s"] == 2300
    assert best_start(df[df["key"] == "k10.11"]) is None


def test_run_risk_reaches_every_stage_and_bad_input_stops_first(monkeypatch, capsys, tmp_path):
    from infmcm.cli import main
    from infmcm.mcm import Case

    seen = []

    class Stop(Exception):
        pass

    def run(self, options=None, progress=True, log=print, halt=None):
        seen.append([m.risk for m in self.stages])
        raise Stop

    monkeypatch.setattr(Case, "run", run)
    with pytest.raises(Stop):
        main(["run", PAPER, "--case", "3", "--risk", "0.05", "--quiet"])
    assert seen == [[0.05] * 5]
    assert main(["run", PAPER, "--risk", "1.5", "--quiet"]) == 2
    assert "probability" in capsys.readouterr().err
    out = str(tmp_path / "sw")
    for bad, words in ((["--case", "9"], "no case '9'"), (["--case", "1", "--risk", "0.05,2"], "--risk"),
                       (["--case", "1", "--seeds", "3-1"], "--seeds"),
                       (["--case", "1", "--vehicles", "0"], "--vehicles"),
                       (["--case", "1", "--n-samples", "0"], "--n-samples 0")):
        assert main(["sweep", PAPER, *bad, "--out", out]) == 2
        assert words in capsys.readouterr().err
    assert not os.path.exists(out)  # refused before anything was written
