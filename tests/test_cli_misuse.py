"""The command line under misuse: every bad input ends with exit status 2 and one line
naming the input and the fix, before any solve starts and without a traceback; Ctrl-C
and --time-limit end a run with the best plan so far; files are never half-written;
every JSON says what reproduces it."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import infmcm.cli
from infmcm.cli import main
from infmcm.files import staged_directory, write_json
from infmcm.mcm import Case

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "scenarios" / "paper_sand_ripples.py")
#: a tiny grid: a whole run in seconds
TINY = ["--n-elements", "6", "--n-samples", "16", "--max-steps", "2", "--quiet"]


@pytest.fixture
def no_solve(monkeypatch):
    """Case.run fails the test: no bad input may reach a solve."""
    def refuse(*a, **k):
        raise AssertionError("a solve started")
    monkeypatch.setattr(Case, "run", refuse)


def one_line_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("infmcm: error: ") and "Traceback" not in err[0], err
    return err[0]


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


GOOD = 'from infmcm.mcm import Case, SearchMission\nCASES = {"1": "one"}\n' \
       'def build(case, vehicles=1):\n    return Case("1", "one", stages=[SearchMission()])\n'


@pytest.mark.parametrize("text, expect", [
    (None, "does not exist"),
    ("import no_such_module_anywhere\n", "does not import: ModuleNotFoundError"),
    ("x = (\n", "does not import: SyntaxError at line 1"),
    ("raise RuntimeError('boom')\n", "does not import: RuntimeError: boom"),
    ("def build(case): pass\n", "defines no CASES"),
    ("CASES = {'1': 'x'}\n", "defines no build"),
])
def test_a_bad_scenario_file_is_one_line_and_exit_2(tmp_path, capsys, no_solve, text, expect):
    path = str(tmp_path / "missing.py") if text is None else write(tmp_path, "s.py", text)
    line = one_line_error(capsys, ["run", path])
    assert expect in line and path in line


def test_an_unknown_case_lists_the_cases(capsys, no_solve):
    line = one_line_error(capsys, ["run", SCENARIO, "--case", "9"])
    assert "no case '9'" in line and "1, 2, 3" in line


def test_a_build_that_fails_or_returns_no_case_is_named(tmp_path, capsys, no_solve):
    bad = write(tmp_path, "b.py", 'CASES = {"1": "x"}\ndef build(case, vehicles=1):\n    raise ValueError("no fleet")\n')
    line = one_line_error(capsys, ["run", bad])
    assert "build('1') raised ValueError: no fleet" in line
    odd = write(tmp_path, "o.py", 'CASES = {"1": "x"}\ndef build(case, vehicles=1):\n    return 3\n')
    assert "returned int, not an infmcm.mcm.Case" in one_line_error(capsys, ["run", odd])


@pytest.mark.parametrize("flags, expect", [
    (["--vehicles", "0"], "--vehicles: 0 is not a positive integer"),
    (["--vehicles", "two"], "--vehicles"),
    (["--n-samples", "0"], "--n-samples 0: give a whole number >= 1"),
    (["--n-samples", "-4"], "--n-samples -4: give a whole number >= 1"),
    (["--rule", "lattice", "--n-samples", "500"], "power of two, got 500"),
    (["--time-limit", "0"], "--time-limit: 0 is not a positive number of seconds"),
    (["--element-s", "abc"], "--element-s abc"),
    (["--no-such-flag"], "unrecognized arguments: --no-such-flag"),
])
def test_bad_flags_are_one_line_and_exit_2(capsys, no_solve, flags, expect):
    assert expect in one_line_error(capsys, ["run", SCENARIO] + flags)


def test_outputs_that_cannot_be_written_are_refused_before_the_solve(tmp_path, capsys, no_solve):
    plain = tmp_path / "a_file"
    plain.write_text("x")
    line = one_line_error(capsys, ["run", SCENARIO, "--out", str(plain / "below")])
    assert "--out" in line and "cannot write there" in line
    line = one_line_error(capsys, ["run", SCENARIO, "--json", str(tmp_path)])
    assert "--json" in line and "is a directory" in line
    line = one_line_error(capsys, ["run", SCENARIO, "--json", str(plain / "r.json")])
    assert "--json" in line and "cannot write there" in line


def test_list_alone_lists_the_bundled_scenarios_with_their_cases(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("paper_sand_ripples.py", "quadrilateral_area.py"):
        assert name in out
    assert "ripples present: re-optimise" in out and "two ripple zones" in out


def test_write_json_and_staged_directory_leave_no_partial_file(tmp_path):
    target = tmp_path / "r.json"
    write_json(str(target), {"a": 1})
    with pytest.raises(TypeError):
        write_json(str(target), {"a": object()})  # fails half-way through
    assert json.loads(target.read_text()) == {"a": 1}
    assert sorted(os.listdir(tmp_path)) == ["r.json"]
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with staged_directory(str(out)) as stage:
            Path(stage, "t.csv").write_text("1,2\n")
            raise RuntimeError("stopped while writing")
    assert os.listdir(out) == []
    with staged_directory(str(out)) as stage:
        Path(stage, "t.csv").write_text("1,2\n")
    assert os.listdir(out) == ["t.csv"]


def test_time_limit_ends_the_run_with_the_best_plan_so_far(tmp_path, capsys):
    js = tmp_path / "r.json"
    code = main(["run", SCENARIO, "--time-limit", "0.01", "--json", str(js)] + TINY)
    rec = json.loads(js.read_text())
    assert code == (3 if rec["status"] == "feasible" else 1)  # never 0: a stopped run is not optimal
    assert rec["stopped"] == "time_limit" and rec["status"] in ("feasible", "not_met") and rec["mission_time_s"] > 0
    assert "time limit" in capsys.readouterr().err


def test_the_json_says_what_reproduces_the_run(tmp_path):
    js = tmp_path / "r.json"
    main(["run", SCENARIO, "--json", str(js), "--seed", "3"] + TINY)
    rep = json.loads(js.read_text())["reproduce"]
    assert rep["infmcm_version"] and rep["options"]["seed"] == 3 and rep["options"]["n_samples"] == 16
    assert rep["seeds"]["optimisation"] == 3 and len(rep["seeds"]["validation_rounds"]) == 4
    assert set(rep["versions"]) >= {"python", "numpy", "pyomo", "ipopt"}
    assert "--seed" in rep["command"]


def test_ctrl_c_during_a_solve_writes_the_best_plan_marked_interrupted(tmp_path):
    """A real SIGINT once IPOPT iterates: exit 130, a valid JSON saying 'interrupted',
    the output folder holding whole files only."""
    js, out = tmp_path / "r.json", tmp_path / "out"
    cmd = [sys.executable, "-u", "-m", "infmcm.cli", "run", SCENARIO, "--n-elements", "30",
           "--n-samples", "256", "--json", str(js), "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t0 = time.monotonic()
    lines = []
    for line in proc.stdout:  # IPOPT's iteration lines: the first solve is under way
        lines.append(line)
        if line.split()[:1] == ["5"]:
            proc.send_signal(signal.SIGINT)
            sent = time.monotonic()
            break
        assert time.monotonic() - t0 < 240, "".join(lines[-20:])
    rest = proc.communicate(timeout=120)[0]
    assert proc.returncode == 130, rest[-2000:]
    assert time.monotonic() - sent < 60  # stopped within an iteration; the validation and the files follow
    rec = json.loads(js.read_text())
    assert rec["stopped"] == "interrupted" and rec["status"] in ("feasible", "not_met") and rec["mission_time_s"] > 0
    assert sorted(os.listdir(out)) == sorted(n for n in os.listdir(out) if not n.startswith("."))
    assert "result.json" in os.listdir(out) and json.loads((out / "result.json").read_text())["case"] == "1"
