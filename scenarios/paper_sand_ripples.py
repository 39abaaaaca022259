"""The paper's cases (Blondeel, Van Utterbeeck, Lauwens, ECCOMAS 2024), as a scenario module.

Copy this file to write your own scenario: a scenario module exposes ``CASES`` (case
name -> one-line description) and ``build(case, **options) -> infmcm.mcm.Case``; the
``infmcm`` command line passes ``vehicles``, ``n_time``, ``n_samples``, ``seed``,
``strategy``, ``meet``, ``retarget``, ``abandon`` (see :meth:`infmcm.mcm.SearchMission.solve`) and ``rule`` (the
sample rule, a name in :data:`infmcm.sampling.RULES`), each only when it is given.

    infmcm list scenarios/paper_sand_ripples.py
    infmcm run scenarios/paper_sand_ripples.py --case 1 --vehicles 1

Area [5, 25]^2 in hectometres, requested residual risk 10 %, the paper's sonar and
vehicles (MODEL_NOTES.md: L1 range as typeset, smoothed; hectometre units), both vehicles
starting at (14.5, 15.0), the second with heading pi. Ripples at 135 degrees in the
upper-left triangle (y > x).
"""

import math

from infmcm.mcm import (BoxArea, Case, ForwardLookingSonar, NomotoVehicle, SearchMission,
                        SeaFloor, continuation_case, paper_seafloor)
from infmcm.sampling import rule_named

CASES = {
    "1": "no ripples: optimise the track (paper: 10.00 %, 2088.00 s one vehicle; 1303.88 s two)",
    "2": "the case-1 track evaluated with ripples present (paper: 55.75 % one vehicle; 57.18 % two)",
    "3": "ripples present: re-optimise (paper: 10.00 %, 2778.85 s one vehicle; 1548.00 s two)",
}
#: the case `infmcm run scenarios/paper_sand_ripples.py` runs without --case
DEFAULT_CASE = "1"

PAPER = {
    1: {"1": {"risk": "10.00 %", "mission time": "2088.00 s", "computation": "20.67 s"},
        "2": {"risk": "55.75 %", "mission time": "2088.00 s"},
        "3": {"risk": "10.00 %", "mission time": "2778.85 s", "computation": "93.18 s"}},
    2: {"1": {"risk": "10.00 %", "mission time": "1303.88 s", "computation": "64.22 s"},
        "2": {"risk": "57.18 %", "mission time": "1303.88 s"},
        "3": {"risk": "10.00 %", "mission time": "1548.00 s", "computation": "118.25 s"}},
}

#: Ripple windows (rad) of the continuation used for case 3: wide first, the paper's 0.1 last.
CONTINUATION = (0.8, 0.4, 0.2, 0.14, 0.1)
#: Case 3's continuation runs at this multiple of the flat-floor estimate of the mission
#: time (SearchMission.initial_mission_time): long enough that the narrow window's risk
#: is met with room to spare, so that the last stage's 'shorten' cuts it down. 1.1
#: since 2026-12-18 (1.5 before): one vehicle, four seeds, missions 2904.54 s (sd 41.95)
#: against 2981.27 s (sd 273.22) at 1.5 and 2916.23 s at 1.25, in 85.4 s of compute
#: against 170.0-174.4 and 116.0 s; two vehicles, two seeds, 1530.70 s against 1623.50
#: and 1592.79 s in 108.1 s against 157.8 and 157.9 s (README, case 3;
#: benchmarks/solve_options.py --sets tf110,tf125,tf150).
CONTINUATION_TIME_FACTOR = 1.1


#: Turn-rate bound (deg/s). The paper gives none; without one the optimiser spins a
#: vehicle on the spot between grid points and sweeps its sonar round like a radar (seen
#: on coarse grids: a short "mission" whose risk, re-simulated on a fine grid, was far
#: above the in-sample one).
#: 3 deg/s is a 48 m turning radius at 2.5 m/s.
TURN_RATE_MAX_DEG_S = 3.0


def fleet(n):
    """n vehicles at (14.5, 15.0); headings spread evenly (0 and pi for two)."""
    return [NomotoVehicle(x0=14.5, y0=15.0, heading0=2 * math.pi * k / n,
                          turn_rate_max_deg_s=TURN_RATE_MAX_DEG_S) for k in range(n)]


def mission(vehicles=1, seafloor=None, label="", exposure_nodes="scheme"):
    out = SearchMission(area=BoxArea((5.0, 5.0), (25.0, 25.0)), vehicles=fleet(vehicles),
                        sensor=ForwardLookingSonar(), seafloor=seafloor or SeaFloor.flat(),
                        risk=0.10, name=f"paper-{vehicles}v", exposure_nodes=exposure_nodes)
    out.stage_label = label
    return out


def build(case, vehicles=1, n_time=None, n_samples=512, seed=0, strategy="shorten",
          max_steps=8, meet="tighten", rule="sobol", element_s=None, exposure_nodes=None,
          kernel_states=None, kernel_hessian=None, windows=None, time_factor=None, retarget="default", abandon="default"):
    # case 3's continuation: ripple ``windows`` (rad, wide to narrow) and ``time_factor``
    # (x the flat-floor time), default CONTINUATION and CONTINUATION_TIME_FACTOR
    # the optimisation's samples: rule (infmcm.sampling.RULES) with n_samples points and
    # seed; n_samples and seed stay in the options for reporting and the validation seeds
    options = {"n_time": n_time, "n_samples": n_samples, "seed": seed, "strategy": strategy,
               "max_steps": max_steps, "meet": meet,
               "samples": rule_named(rule, n_samples, seed=seed)}
    if element_s is not None:  # else SearchMission.solve's default (mission.ELEMENT_S)
        options["element_s"] = float(element_s)
    if kernel_states is not None:  # else SearchMission.solve's default ('integrated')
        options["kernel_states"] = kernel_states
    if kernel_hessian is not None:  # else SearchMission.solve's default (mission.KERNEL_HESSIAN)
        options["kernel_hessian"] = kernel_hessian
    if retarget != "default":  # else SearchMission.solve's default (mission.RETARGET)
        options["retarget"] = retarget
    if abandon != "default":  # else SearchMission.solve's default (mission.ABANDON)
        options["abandon"] = abandon
    ref = PAPER.get(vehicles, {}).get(case, {})
    nodes = {} if exposure_nodes is None else {"exposure_nodes": exposure_nodes}
    case1 = Case("1", CASES["1"], stages=[mission(vehicles, label="flat floor", **nodes)],
                 solve_options=options, reference=PAPER.get(vehicles, {}).get("1", {}))
    if case == "1":
        return case1
    if case == "2":
        return Case("2", CASES["2"], track_of=case1, evaluate_on=paper_seafloor(),
                    solve_options=options, reference=ref)
    if case == "3":
        # the widest window from the spiral at a long mission time, one warm-started
        # solve per narrower window at that time, the paper's 0.1 rad searching the time
        stages = [mission(vehicles, paper_seafloor(window_rad=w), label=f"ripple window {w} rad", **nodes)
                  for w in (CONTINUATION if windows is None else windows)]
        factor = CONTINUATION_TIME_FACTOR if time_factor is None else time_factor
        return continuation_case("3", CASES["3"], stages, options, factor, ref)
    raise KeyError(case)
