"""The ``infmcm`` command line.

    infmcm list [SCENARIO.py]
    infmcm run SCENARIO.py [--case NAME] [--vehicles N] [planner flags] [--time-limit S]
               [--out DIR] [--json FILE] [--quiet]
    infmcm evaluate SCENARIO.py [--case NAME] [--vehicles N] --track FILE [--simulate]
               [--n-samples N] [--seed S] [--json FILE]
    infmcm sweep SCENARIO.py --case C [--vehicles 1,2,3] [--risk 0.05,0.1] [--seeds 0-3] [...]

``run`` plans (or evaluates) one case, prints a results table like the paper's, writes
the trajectory, per-sample and summary tables (CSV) and the figures (PNG) to DIR, and
optionally one JSON object. Without ``--case`` it runs the scenario's ``DEFAULT_CASE``
(or its only case; ``infmcm list`` marks the default; ``infmcm list`` alone lists the
bundled scenarios). The scenario's
``build(case, vehicles=N)`` describes the missions; the planner flags (one per field of
:class:`~infmcm.mcm.PlanOptions`, ``infmcm run --help``) say how they are planned. Ctrl-C (or ``--time-limit``) ends the
planning within an IPOPT iteration and writes the best plan found so far, marked
'interrupted' (or 'time_limit'); a second Ctrl-C aborts at once. Every output file is
written under a temporary name and renamed, so none is ever half-written. DIR holds
tracks.csv (the plan, tidy) and, for an area read from GeoJSON, tracks.geojson and
tracks.gpx in longitude/latitude. ``evaluate`` validates a given track file's risk on
fresh samples, as the planner validates its plans.

Exit status: 0 an optimal plan (status 'optimal': the time search bracketed the shortest
mission, the validated risk meets the request, every vehicle works) or an evaluation, 3 a
feasible plan that is not optimal (the search ran out of budget or time, or a vehicle
contributes too little: the status line says which), 1 the requested risk is not met,
2 bad input (one line naming the input and the fix, before any solve starts), 130
interrupted.
"""

from __future__ import annotations

import argparse
import importlib.util
import inspect
import math
import os
import signal
import subprocess
import sys
import threading

from .errors import InfmcmError
from .files import check_directory, check_file, staged_directory, write_json

#: The exit status of an interrupted run (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 130
#: The exit status of a plan that meets the risk but is not optimal (``status`` 'feasible').
EXIT_FEASIBLE = 3

def load_scenario(path: str):
    if not os.path.isfile(path):
        raise InfmcmError(f"scenario file '{path}' does not exist")
    name = "infmcm_scenario_" + os.path.splitext(os.path.basename(path))[0]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise InfmcmError(f"scenario '{path}' is not a Python module: give a .py file")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except SyntaxError as err:
        raise InfmcmError(f"scenario '{path}' does not import: SyntaxError at line {err.lineno}: "
                          f"{err.msg}; fix the module") from None
    except Exception as err:  # any error of the user's module, named with its kind
        raise InfmcmError(f"scenario '{path}' does not import: {type(err).__name__}: {err}; "
                          "fix the module (run it with python to see where)") from None
    for attr in ("CASES", "build"):
        if not hasattr(module, attr):
            raise InfmcmError(
                f"scenario '{path}' defines no {attr}: a scenario module exposes CASES "
                "(name -> description) and build(case, vehicles=1)"
            )
    return module


def default_case(scenario, path):
    """The case ``infmcm run`` runs without ``--case``: the module's ``DEFAULT_CASE``, or
    its only case; None when it has several and names none."""
    name = getattr(scenario, "DEFAULT_CASE", None)
    if name is None:
        return next(iter(scenario.CASES)) if len(scenario.CASES) == 1 else None
    if name not in scenario.CASES:
        raise InfmcmError(f"scenario '{path}': DEFAULT_CASE {name!r} is not one of its cases "
                          f"({', '.join(scenario.CASES)}); name one of them")
    return name


def _positive(text):
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text} is not a positive integer")
    return v


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line naming the input and where the options are."""

    def error(self, message):
        sys.stderr.write(f"infmcm: error: {message} (`{self.prog} --help` lists the options)\n")
        raise SystemExit(2)


def _parser():
    from .mcm.plan.options import add_arguments

    p = _Parser(prog="infmcm", description="Plan mine-countermeasure search missions.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    ls = sub.add_parser("list", help="list the bundled scenarios, or the cases of one scenario module")
    ls.add_argument("scenario", nargs="?")
    run = sub.add_parser("run", help="plan or evaluate one case of a scenario module")
    run.add_argument("scenario")
    run.add_argument("--case", help="the case to run (default: the scenario's DEFAULT_CASE)")
    run.add_argument("--vehicles", type=_positive, help="the fleet size (the scenario's build(vehicles=N))")
    run.add_argument("--time-limit", type=_seconds, metavar="SECONDS",
                     help="end the planning after this wall-clock time with the best plan so far")
    run.add_argument("--out", default=None, help="directory for CSV tables and PNG figures")
    run.add_argument("--json", default=None, help="write one JSON object with the results")
    run.add_argument("--quiet", action="store_true", help="no per-iteration progress")
    run.add_argument("--baseline", choices=("lawnmower",), default=None,
                     help="also lay a lawnmower pattern for the case's mission, its lane spacing "
                          "searched to the requested risk, and report it beside the plan")
    add_arguments(run)
    _evaluate_parser(sub)
    from .cli_sweep import _add_starts_arguments, _add_sweep_parser

    _add_starts_arguments(run)
    _add_sweep_parser(sub)
    return p


def _seconds(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text} is not a number of seconds") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"{text} is not a positive number of seconds")
    return v


def bundled_scenarios():
    """The scenario modules shipped beside the package (the repository's scenarios/)."""
    here = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scenarios")
    if not os.path.isdir(here):
        return []
    return sorted(os.path.join(here, f) for f in os.listdir(here) if f.endswith(".py") and not f.startswith("_"))


def provenance(options, argv) -> dict:
    """What reproduces a run: infmcm's version and commit, the command line, the
    options and seeds, and the versions of the numerical stack."""
    import numpy
    import pyomo

    from . import __version__

    try:
        import cyipopt
        ipopt = ".".join(map(str, getattr(cyipopt, "IPOPT_VERSION", ()))) or None
    except ImportError:
        ipopt = None
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        commit = subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True,
                                text=True, timeout=10).stdout.strip() or None
        dirty = bool(subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                                    capture_output=True, text=True, timeout=10).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        commit, dirty = None, None
    from .mcm.validation import validation_seed

    return {
        "infmcm_version": __version__, "commit": commit, "uncommitted_changes": dirty,
        "command": ["infmcm"] + list(argv),
        "options": options.to_dict(),
        "seeds": {"optimisation": options.seed,
                  "validation_rounds": [validation_seed(options.seed, k) for k in range(options.meet_rounds + 1)]},
        "versions": {"python": sys.version.split()[0], "numpy": numpy.__version__,
                     "pyomo": pyomo.version.version, "ipopt": ipopt},
    }


class _Interrupts:
    """SIGINT during a run: the first sets ``halt.event`` (the planner stops within an
    IPOPT iteration with the best plan so far), a second raises KeyboardInterrupt."""

    def __init__(self, event):
        self.event = event
        self.previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.event.is_set():
            raise KeyboardInterrupt
        self.event.set()
        print("\ninfmcm: interrupted: finishing with the best plan so far (Ctrl-C again to abort)",
              file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
        return False


def outcome_record(scenario_path, outcome, options) -> dict:
    r = outcome.result
    res = r.results
    val = r.validation
    mission = outcome.case.mission
    rec = {
        "scenario": os.path.splitext(os.path.basename(scenario_path))[0],
        "case": outcome.case.name,
        "vehicles": len(mission.vehicles),
        "requested_risk": mission.risk,
        "risk_in_sample": _num(r.risk_in_sample),
        "risk_validated": _num(val.risk) if val else None,
        "risk_validated_stderr": _num(val.stderr) if val else None,
        "risk_validated_ci95": [_num(val.ci95[0]), _num(val.ci95[1])] if val else None,
        "risk_met": bool(val.ci95[1] <= mission.risk) if val else None,
        "meet_rounds": [dict(zip(("asked_risk", "mission_time_s", "risk_in_sample", "validated_upper"),
                                 map(_num, rd[:4])), iterations=int(rd[4]), n_samples=int(rd[5]),
                             n_time=int(rd[6]))
                        for rd in r.rounds],
        "reseat_passes": [dict(zip(("mission_time_s", "validated_upper", "least_share"), map(_num, rs[:3])),
                               iterations=int(rs[3]), kept=bool(rs[4])) for rs in r.reseats],
        "validation_n_samples": val.n_samples if val else None,
        "validation_n_time": val.n_time if val else None,
        "mission_time_s": _num(r.mission_time_s),
        "compute_time_s": _num(outcome.compute_s),
        "status": outcome.status,
        "status_reason": outcome.status_reason,
        "stopped": outcome.stopped,
        "time_bracket_s": [_num(v) if v is not None else None for v in r.bracket_s],
        "search_ended": r.search_ended,
        "ipopt_status": res.ipopt_status,
        "iterations": outcome.iterations if not outcome.case.evaluation_only else outcome.base.iterations,
        "n_time": len(r.track.times_s),
        "n_samples": int(res.grid.size(res.model.random_parameters[0])),
        "sample_rule": sample_rule(outcome),
        "options": options,
        "reference": outcome.case.reference,
    }
    if outcome.base is None:
        from .mcm.fleet import fleet_report
        from .mcm.plan.planner import FLEET_SAMPLES

        fleet = r.fleet if r.fleet is not None else fleet_report(mission, r.track, n_samples=FLEET_SAMPLES)
        rec["vehicles_detection_share"] = [_num(v) for v in fleet.detection_share]
        rec["vehicles_time_outside_s"] = [_num(v) for v in fleet.time_outside_s]
    if outcome.base is not None:
        # an evaluation-only case: the record of the case whose track it evaluates
        rec["track_case"] = outcome_record(scenario_path, outcome.base, options)
    return rec


def sample_rule(outcome) -> str:
    """describe() of the rule the returned plan was optimised on (a meeting round may
    have doubled the samples; for an evaluation, the evaluated track's)."""
    src = outcome.base if outcome.base is not None else outcome
    return src.result.samples.describe()


def case_name(scenario, path, case):
    """``case`` checked against the scenario's CASES, or its default case when None."""
    if case is None:
        case = default_case(scenario, path)
        if case is None:
            raise InfmcmError(f"scenario '{path}' names no DEFAULT_CASE: give --case, one of "
                              f"{', '.join(scenario.CASES)}")
    if case not in scenario.CASES:
        raise InfmcmError(f"scenario '{path}' has no case '{case}'; its cases are "
                          f"{', '.join(scenario.CASES)}")
    return case


def build_case(scenario, path, case, vehicles=None):
    """``scenario.build(case)`` or ``scenario.build(case, vehicles=N)``, refusing a
    ``--vehicles`` that its build does not take rather than failing inside it."""
    if vehicles is None:
        return _call_build(scenario, path, case)
    try:
        params = inspect.signature(scenario.build).parameters
    except (TypeError, ValueError):  # no signature to read: let build() decide
        params = None
    if params is not None and "vehicles" not in params and not any(
            p.kind is p.VAR_KEYWORD for p in params.values()):
        raise InfmcmError(f"scenario '{path}' does not take --vehicles: its build() has no vehicles "
                          "option (give build(case, vehicles=1) one, or leave the flag out)")
    return _call_build(scenario, path, case, vehicles=vehicles)


def _call_build(scenario, path, case, **kw):
    """The scenario's build(), its errors named as the scenario's."""
    from .mcm import Case

    try:
        out = scenario.build(case, **kw)
    except InfmcmError:
        raise
    except Exception as err:  # an error of the user's module, named with its kind
        args = ", ".join([repr(case)] + [f"{k}={v!r}" for k, v in kw.items()])
        raise InfmcmError(f"scenario '{path}': build({args}) raised {type(err).__name__}: {err}; "
                          "fix the scenario's build()") from None
    if not isinstance(out, Case):
        raise InfmcmError(f"scenario '{path}': build({case!r}) returned {type(out).__name__}, not an "
                          "infmcm.mcm.Case; return Case(...) or continuation_case(...)")
    return out


def _num(v):
    return None if v is None or not math.isfinite(v) else float(v)


def _bracket_text(bracket) -> str:
    """'longest miss - shortest plan (width %)' of a record's time bracket."""
    lo, hi = bracket if bracket else (None, None)
    if hi is None:
        return "-"
    if lo is None:
        return f"no shorter time found to miss the risk than {hi:.2f} s"
    return f"{lo:.2f} s misses - {hi:.2f} s meets ({100 * (hi - lo) / hi:.2f} %)"


def _exit_status(outcome, args) -> int:
    """The run's exit status, its reason said on stderr (the module docstring lists them)."""
    if outcome.stopped:
        why = "interrupted" if outcome.stopped == "interrupted" else \
            f"stopped at the time limit of {args.time_limit:g} s"
        print(f"\ninfmcm: {why}: the plan is the best found so far ({outcome.status})", file=sys.stderr)
        if outcome.stopped == "interrupted":
            return EXIT_INTERRUPTED
    if outcome.success:
        return 0
    base = outcome if outcome.base is None else outcome.base
    if base.status == "feasible":
        print(f"\ninfmcm: feasible, not optimal: {base.status_reason}", file=sys.stderr)
        return EXIT_FEASIBLE
    hist = base.result.history
    steps = "; ".join(f"T {t:.1f} s: risk {r:.4f} ({st})" for t, r, st, _ in hist[-8:])
    print(f"\ninfmcm: the requested risk is not met: {base.status_reason}. Its last solves: {steps}",
          file=sys.stderr)
    return 1


def format_table(rec) -> str:
    pct = lambda v: "-" if v is None else f"{100 * v:.2f} %"
    sec = lambda v: "-" if v is None else f"{v:.2f} s"
    ci = rec["risk_validated_ci95"]
    ref = rec.get("reference") or {}
    rows = [
        ("case", rec["case"]),
        ("vehicles", rec["vehicles"]),
        ("status", rec["status"] + (f" ({rec['status_reason']})" if rec.get("status_reason") else "")),
        ("requested risk", pct(rec["requested_risk"])),
        ("residual risk, in sample", pct(rec["risk_in_sample"])),
        ("residual risk, validated", f"{pct(rec['risk_validated'])}  (95 % CI {pct(ci[0])} - {pct(ci[1])}, "
                                     f"{rec['validation_n_samples']} fresh samples, {rec['validation_n_time']} time points)"
         if ci else "-"),
        ("mission time", sec(rec["mission_time_s"])),
        ("time bracket", _bracket_text(rec.get("time_bracket_s"))),
        ("computation time", sec(rec["compute_time_s"])),
        ("IPOPT iterations", rec["iterations"]),
        ("grid", f"{rec['n_time']} time points x {rec['n_samples']} samples"),
    ]
    if rec.get("vehicles_detection_share"):
        rows.append(("vehicles: detections", " / ".join(pct(v) for v in rec["vehicles_detection_share"])))
        rows.append(("vehicles: outside the area", " / ".join(sec(v) for v in rec["vehicles_time_outside_s"])))
    if rec.get("sample_rule"):
        rows.append(("sample rule", rec["sample_rule"]))
    if ref:
        rows.append(("paper", ", ".join(f"{k} {v}" for k, v in ref.items())))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def baseline_record(baseline, mission_time_s) -> dict:
    """The JSON keys of a :class:`~infmcm.mcm.baseline.Baseline` beside a plan of
    ``mission_time_s``."""
    ev = baseline.evaluation
    return {"baseline_mission_time_s": _num(baseline.mission_time_s),
            "baseline_risk_validated": _num(ev.risk),
            "baseline_risk_validated_ci95": [_num(ev.ci95[0]), _num(ev.ci95[1])],
            "baseline_spacing": _num(baseline.spacing), "baseline_lanes": baseline.lanes,
            "baseline_pattern_time_s": _num(baseline.pattern_time_s),
            "mission_time_ratio_to_baseline": None if mission_time_s is None
            else _num(mission_time_s / baseline.mission_time_s)}


def _write_outputs(outdir, outcome, rec, baseline=None):
    """The tables, figures and result.json of ``outcome`` in ``outdir``, each file renamed
    into place once whole."""
    import matplotlib

    matplotlib.use("Agg")  # files only: no display needed or wanted
    from . import plot

    with staged_directory(outdir) as stage:
        paths = outcome.result.results.to_csv(stage)
        val = outcome.result.validation
        if val is not None and val.per_sample is not None:
            p = os.path.join(stage, "validation_samples.csv")
            val.per_sample.to_csv(p, index=False)
            paths["validation_samples"] = p
        write_json(os.path.join(stage, "result.json"), rec)
        paths["result"] = os.path.join(stage, "result.json")
        paths.update(plot.case_figures(outcome, stage, baseline=baseline))
        paths.update(_write_track_files(stage, outcome))
    return {k: os.path.join(outdir, os.path.basename(v)) for k, v in paths.items()}


def _write_track_files(stage, outcome):
    """tracks.csv (tidy, in length units and metres) and, for an area read from
    longitude/latitude, tracks.geojson and tracks.gpx, in ``stage``: the plan
    re-simulated under its rudder on the validation's time points (what the vehicles
    sail and what the validation judged), or the plan's own points when not validated."""
    from .files import write_text
    from .mcm import geo

    track, mission = outcome.result.track, outcome.case.mission
    val = outcome.result.validation
    if val is not None:
        track = mission.simulate(track, val.n_time)
    paths = {"tracks": os.path.join(stage, "tracks.csv")}
    geo.track_table(track, mission.length_unit_m).to_csv(paths["tracks"], index=False)
    frame = getattr(mission.area, "frame", None)
    if frame is not None:
        paths["tracks_geojson"] = os.path.join(stage, "tracks.geojson")
        write_json(paths["tracks_geojson"], geo.track_to_geojson(track, frame))
        paths["tracks_gpx"] = os.path.join(stage, "tracks.gpx")
        write_text(paths["tracks_gpx"], geo.track_to_gpx(track, frame, name=mission.name))
    return paths


def _evaluate_parser(sub):
    ev = sub.add_parser("evaluate", help="validate the risk of a given track (CSV or GeoJSON) "
                                         "for one case of a scenario module")
    ev.add_argument("scenario")
    ev.add_argument("--case", help="the case whose mission judges the track (default: DEFAULT_CASE)")
    ev.add_argument("--vehicles", type=_positive, help="the fleet size (the scenario's build(vehicles=N))")
    ev.add_argument("--track", required=True, metavar="FILE",
                    help="CSV with columns time_s, vehicle, x, y (length units), optional psi (rad); "
                         "or GeoJSON LineStrings in lon/lat with times_s or coordTimes")
    ev.add_argument("--simulate", action="store_true",
                    help="re-simulate the vehicles under the track's rudder (derived from its "
                         "headings) before judging it; default: the track as given")
    ev.add_argument("--n-samples", type=_positive, default=None,
                    help="the optimisation's sample count the validation is a multiple of "
                         "(PlanOptions.n_samples; the validation uses validation_factor x as many)")
    ev.add_argument("--seed", type=int, default=None, help="the seed the validation's seed follows from")
    ev.add_argument("--json", default=None, help="write one JSON object with the evaluation")


def _evaluate(args, argv):
    """``infmcm evaluate``: the residual risk of a track file on fresh samples."""
    from .mcm import PlanOptions
    from .mcm.track_file import read_track
    from .mcm.validation import validation_seed

    scenario = load_scenario(args.scenario)
    name = case_name(scenario, args.scenario, args.case)
    changes = {k: getattr(args, k) for k in ("n_samples", "seed") if getattr(args, k) is not None}
    options = PlanOptions(**changes)
    if args.json:
        check_file(args.json, "--json")
    mission = build_case(scenario, args.scenario, name, args.vehicles).mission
    track = read_track(args.track, mission, getattr(mission.area, "frame", None))
    ns, nt = options.validation_factor
    if args.simulate:  # from the track's own start: judge the track, not the scenario's start
        import dataclasses

        mission = mission.copy(vehicles=[dataclasses.replace(
            v, x0=float(st["x"][0]), y0=float(st["y"][0]), heading0=float(st["psi"][0]),
            turn_rate0=float(st["r"][0])) for v, st in zip(mission.vehicles, track.states)])
    else:  # the track as given, read linearly between its points on the finer grid
        track = _refined(track, nt * len(track.times_s))
    seed = validation_seed(options.seed, 0)
    ev = mission.evaluate(track, n_samples=ns * options.n_samples, n_time=nt * len(track.times_s),
                          seed=seed, simulate=args.simulate)
    rec = {"scenario": os.path.splitext(os.path.basename(args.scenario))[0], "case": name,
           "track": args.track, "vehicles": len(mission.vehicles), "simulated": bool(args.simulate),
           "requested_risk": mission.risk, "mission_time_s": _num(track.mission_time_s),
           "risk_validated": _num(ev.risk), "risk_validated_stderr": _num(ev.stderr),
           "risk_validated_ci95": [_num(ev.ci95[0]), _num(ev.ci95[1])],
           "risk_met": bool(ev.ci95[1] <= mission.risk),
           "validation_n_samples": ev.n_samples, "validation_n_time": ev.n_time,
           "validation_seed": seed, "validation_rule": ev.rule,
           "reproduce": provenance(options, argv)}
    print(f"  track {args.track}: {len(mission.vehicles)} vehicle(s), {track.mission_time_s:.2f} s"
          f"{', re-simulated' if args.simulate else ''}")
    print(f"  residual risk, validated  {100 * ev.risk:.2f} %  (95 % CI {100 * ev.ci95[0]:.2f} % - "
          f"{100 * ev.ci95[1]:.2f} %, {ev.n_samples} fresh samples, {ev.n_time} time points)")
    print(f"  the requested risk {mission.risk:.3f} is {'' if rec['risk_met'] else 'NOT '}met by the "
          f"validated estimate (upper 95 % bound {ev.ci95[1]:.4f})")
    if args.json:
        write_json(args.json, rec)
    return 0


def _refined(track, n_time):
    """``track`` read linearly between its points on ``n_time`` evenly spaced times."""
    import numpy as np

    from .mcm import Track

    t = np.linspace(0.0, track.mission_time_s, n_time)
    states = [{k: np.interp(t, track.times_s, np.asarray(st[k], dtype=float))
               for k in ("x", "y", "psi", "r", "u")} for st in track.states]
    return Track(t, states, track.mission_time_s, rudder_hold="linear")


def _list(path):
    """``infmcm list``: the cases of one scenario, or of every bundled one."""
    paths = [path] if path is not None else bundled_scenarios()
    if not paths:
        raise InfmcmError("no bundled scenarios found beside the package; give a scenario file: "
                          "infmcm list SCENARIO.py")
    for k, one in enumerate(paths):
        scenario = load_scenario(one)
        default = default_case(scenario, one)
        if path is None:
            print(("\n" if k else "") + os.path.relpath(one))
        width = max(6, *(len(n) for n in scenario.CASES))
        for name, text in scenario.CASES.items():
            print(f"{name:>{width}}{' *' if name == default else '  '} {text}")
    print("(* the default case: `infmcm run` without --case)")
    return 0


def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as done:  # --help (0), or a flag argparse refused (2, one line said)
        return int(done.code or 0)
    try:
        if args.command == "list":
            return _list(args.scenario)
        if args.command == "evaluate":
            return _evaluate(args, sys.argv[1:] if argv is None else argv)
        if args.command == "sweep":
            from .cli_sweep import sweep_main

            return sweep_main(args)
        scenario = load_scenario(args.scenario)
        args.case = case_name(scenario, args.scenario, args.case)
        from .mcm import Halt
        from .mcm.plan.options import from_arguments

        options = from_arguments(args)
        if args.n_elements is not None and args.element_s is not None:
            raise InfmcmError("give --n-elements (a fixed number of elements) or --element-s (the "
                              "longest element, the number following the mission time), not both")
        if args.starts is not None:
            from .cli_sweep import starts_main

            return starts_main(args, options)
        if args.out:
            check_directory(args.out, "--out")
        if args.json:
            check_file(args.json, "--json")
        case = build_case(scenario, args.scenario, args.case, args.vehicles)
        if args.risk is not None:
            case = case.with_risk(args.risk)
        halt = Halt.after(args.time_limit)
        with _Interrupts(halt.event):
            outcome = case.run(options, progress=not args.quiet, log=None if args.quiet else print,
                               halt=halt)
        rec = outcome_record(args.scenario, outcome, options.to_dict())
        rec["reproduce"] = provenance(options, sys.argv[1:] if argv is None else argv)
        print()
        print(format_table(rec))
        val = outcome.result.validation
        if val is not None and outcome.status != "evaluated":
            if val.ci95[1] > rec["requested_risk"]:
                print(f"\n  NOTE: the requested risk {rec['requested_risk']:.3f} is NOT met by the "
                      f"validated estimate (upper 95 % bound {val.ci95[1]:.4f}).")
            else:
                print(f"\n  The requested risk {rec['requested_risk']:.3f} is met by the validated "
                      f"estimate (upper 95 % bound {val.ci95[1]:.4f}).")
        baseline = None
        if args.baseline and outcome.stopped is None:
            from .mcm.baseline import lawnmower_baseline

            try:
                baseline = lawnmower_baseline(outcome.case.mission, options, log=None if args.quiet else print)
            except InfmcmError as err:  # the plan stands; the record says why there is no baseline
                rec["baseline_error"] = str(err)
                print(f"\n  NOTE: no lawnmower baseline: {err}")
        if baseline is not None:
            rec.update(baseline_record(baseline, rec["mission_time_s"]))
            lo, hi = rec["baseline_risk_validated_ci95"]
            ratio = rec["mission_time_ratio_to_baseline"]
            whole = (f", cut from {baseline.pattern_time_s:.2f} s"
                     if baseline.pattern_time_s > baseline.mission_time_s else "")
            print(f"\n  lawnmower baseline: {baseline.mission_time_s:.2f} s ({baseline.lanes} lanes "
                  f"{baseline.spacing:.3f} apart{whole}), validated risk {100 * baseline.evaluation.risk:.3g} % "
                  f"(95 % CI {100 * lo:.3g} - {100 * hi:.3g} %); optimised / baseline mission time "
                  f"{'-' if ratio is None else f'{ratio:.3f}'}")
        if args.out:
            paths = _write_outputs(args.out, outcome, rec, baseline)
            print(f"\n  wrote {', '.join(sorted(os.path.basename(p) for p in paths.values()))} to {args.out}")
        if args.json:
            write_json(args.json, rec)
        return _exit_status(outcome, args)
    except InfmcmError as err:
        print(f"infmcm: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninfmcm: aborted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (`infmcm list | head`): nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
