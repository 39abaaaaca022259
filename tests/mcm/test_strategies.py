"""The planner's pieces (infmcm.mcm.plan): cutting a track, its cumulative risk, the
'shorten' search on a small mission, the rules applied within a pass (retarget,
abandon, the secant finish), the meeting rounds, cases and continuations."""

import dataclasses
import re

import numpy as np
import pytest

import infmcm.mcm.plan.checks
import infmcm.mcm.plan.planner
import infmcm.mcm.plan.strategies
import infmcm.mcm.validation
from infmcm.errors import ModelError
from infmcm.mcm import BoxArea, ForwardLookingSonar, NomotoVehicle, PlanOptions, SearchMission, SeaFloor, Track
from infmcm.mcm.guess import CONTINUATION_MARGIN
from infmcm.mcm.plan.checks import abandon_rule, secant_time
from infmcm.mcm.plan.context import PassContext
from infmcm.mcm.plan.cuts import cumulative_risk, cut_time
from infmcm.mcm.plan.meeting import RoundState
from infmcm.mcm.plan.options import IPOPT_OPTIONS, STRATEGIES
from infmcm.mcm.plan.planner import run_pass
from infmcm.sampling import Sobol


def small_mission(**kw):
    """A 10 x 10 hm area, one vehicle in its middle, requested risk 0.2."""
    return SearchMission(area=BoxArea((10.0, 10.0), (20.0, 20.0)),
                         vehicles=[NomotoVehicle(x0=15.0, y0=15.0, turn_rate_max_deg_s=3.0)],
                         sensor=ForwardLookingSonar(), seafloor=SeaFloor.flat(), risk=0.2, **kw)


def circle_track(mission, T=600.0, n=241, rate=0.01):
    """A constant-rudder circle, simulated, so the dynamics hold exactly."""
    v = mission.vehicles[0]
    t = np.linspace(0.0, T, n)
    u = rate / v.K
    y = v.simulate(t, lambda s: u, mission.length_unit_m)
    st = {"x": y[0], "y": y[1], "psi": y[2], "r": y[3], "u": np.full(n, u)}
    return Track(t, [st], T)


def one_pass(mission, options, plans=(), retarget=None, log=None):
    """One pass of the planner (no validation, no meeting rounds) on ``options``'
    samples and time grid, as :func:`infmcm.mcm.plan.planner.plan` runs its first."""
    rule = options.sample_rule()
    state = RoundState(rule=rule, n_elements=options.n_elements, element_s=options.element_s,
                       first_n_elements=options.n_elements, first_element_s=options.element_s,
                       max_samples=4 * rule.n)
    return run_pass(mission, options, state, None, list(plans), retarget, False, log)


#: the small grid of a pass run directly: 8 elements, 32 samples, kernel measures, no
#: abandon rule
PASS = PlanOptions(n_elements=8, n_samples=32, seed=0, validate=False, measure_form="kernel",
                   ipopt={"max_iter": 400}, abandon=None)


def test_truncated_track_is_the_start_of_the_track():
    mission = small_mission()
    tr = circle_track(mission)
    cut = tr.truncated(437.3)
    assert cut.mission_time_s == 437.3 and cut.times_s[-1] == 437.3
    assert np.all(np.diff(cut.times_s) > 0) and cut.times_s[0] == 0.0
    keep = tr.times_s < 437.3
    np.testing.assert_array_equal(cut.states[0]["x"][:-1], tr.states[0]["x"][keep])
    # the cut point is interpolated on the circle: within the chord error of the grid
    v = mission.vehicles[0]
    ref = v.simulate(np.array([0.0, 437.3]), lambda s: tr.states[0]["u"][0], mission.length_unit_m)
    assert cut.states[0]["x"][-1] == pytest.approx(ref[0, -1], abs=1e-4)
    assert cut.states[0]["y"][-1] == pytest.approx(ref[1, -1], abs=1e-4)
    with pytest.raises(ModelError, match="outside"):
        tr.truncated(700.0)
    with pytest.raises(ModelError, match="outside"):
        tr.truncated(0.0)


def test_cumulative_risk_and_cut_time_agree_with_evaluate():
    mission = small_mission()
    tr = circle_track(mission, T=900.0, rate=0.004)
    s = Sobol(256, seed=3).samples(mission.area.distribution())
    R = cumulative_risk(mission, tr, s)
    assert R[0] == pytest.approx(1.0) and np.all(np.diff(R) <= 1e-15)
    ev = mission.evaluate(tr, rule=Sobol(256, seed=3), simulate=False)
    assert R[-1] == pytest.approx(ev.risk, rel=1e-12)
    target = 0.5 * (R[-1] + 1.0)
    cut = cut_time(mission, tr, target, s)
    assert 0 < cut < tr.mission_time_s
    at_cut = mission.evaluate(tr.truncated(cut), rule=Sobol(256, seed=3), simulate=False).risk
    assert at_cut == pytest.approx(target, rel=2e-3)
    # never reached: the whole mission
    assert cut_time(mission, tr, 0.5 * R[-1], s) == tr.mission_time_s


def test_shorten_descends_in_time_and_meets_the_risk(capsys):
    mission = small_mission()
    lines = []
    # plans judged in sample (retarget=None; with retarget they are judged on fresh samples)
    r = mission.solve(n_elements=12, n_samples=64, strategy="shorten", progress=False, log=lines.append,
                      max_steps=4, ipopt={"max_iter": 800}, measure_form="kernel", meet=None,
                      retarget=None)
    assert r.results.success and r.converged
    assert r.risk_in_sample <= mission.risk + 1e-9
    times = [t for t, risk, status, _ in r.history]
    met = [t for t, risk, status, _ in r.history if status == "Solve_Succeeded" and risk <= mission.risk]
    assert met and r.mission_time_s == pytest.approx(min(met))
    # every step after the first plan that met the risk starts from a cut of the best
    # plan so far (a cut, the secant's step, halfway to a miss, a probe time_tol
    # shorter): shorter than that plan by at least time_tol
    first = times.index(met[0])
    best = times[first]
    for (t, risk, status, _) in r.history[first + 1:]:
        assert t <= best * (1 - 0.01) * (1 + 1e-12)
        if status == "Solve_Succeeded" and risk <= mission.risk:
            best = t
    # the pass's first line says how the risk is evaluated, then one line per step
    assert lines[0].startswith("  risk kernel: 26 inputs (psi1 at 24 time points, x1, y1 at the start;")
    steps = [s for s in lines[1:] if "shorten step" in s]
    assert len(steps) == len(times)
    assert all("(" in ln.split(":")[0] for ln in steps[1:])  # each later step says how its time was chosen
    assert r.iterations_total == sum(x[3] for x in r.history)


def test_strategies_are_validated():
    assert STRATEGIES == ("shorten", "time_search")
    for bad in ("bisect", "direct"):  # 'direct' lost its comparison and was removed
        with pytest.raises(ModelError, match=f"strategy = '{bad}'.*'shorten', 'time_search'"):
            small_mission().solve(strategy=bad)


@pytest.mark.parametrize("meet", ["tighten", "relax"])
def test_meeting_rounds_follow_the_validated_gap(meet):
    """One meeting round on the small mission: 'tighten' asks the next pass for R minus
    the measured gap, 'relax' plans on a 5 % larger area; every round is validated on the
    real area with its own samples, and the kept plan is the shortest meeting R there."""
    mission = small_mission()
    lines = []
    r = mission.solve(n_elements=12, n_samples=64, progress=False, max_steps=3, measure_form="kernel",
                      ipopt={"max_iter": 800}, meet=meet, meet_rounds=1, log=lines.append)
    rounds = r.rounds
    assert 1 <= len(rounds) <= 2 and r.iterations_total == sum(x[4] for x in rounds)
    asked0, T0, ins0, up0, _, n0, nt0 = rounds[0]
    assert asked0 == mission.risk and n0 == 64
    if up0 <= mission.risk:
        assert len(rounds) == 1  # met at once: no second round
    else:
        asked1 = rounds[1][0]
        if meet == "tighten":
            # doubled samples when the gap is mostly the samples', else a finer time grid
            assert (rounds[1][5], rounds[1][6]) in ((128, nt0), (64, 1 + 2 * 18))
            line, = [ln for ln in lines if "meet (tighten) round 2" in ln]
            gap, grid, samples = map(float, re.search(
                r"gap ([\d.]+): time grid (-?[\d.]+), samples (-?[\d.]+)", line).groups())
            assert gap == pytest.approx(up0 - ins0, abs=1e-4)
            # with doubled samples the samples' part is expected halved, else the whole gap
            expected = grid + samples / 2 if rounds[1][5] == 128 else up0 - ins0
            assert asked1 == pytest.approx(max(mission.risk - expected, 0.25 * mission.risk), abs=2e-4)
            assert ("expected" in line) == (rounds[1][5] == 128)
        else:
            assert asked1 == mission.risk and rounds[1][5] == 64
    assert r.mission is mission
    assert r.risk_met == (r.validation.ci95[1] <= mission.risk)
    meeting = [x for x in rounds if x[3] <= mission.risk]
    if meeting:  # the shortest round that meets R on fresh samples
        assert r.risk_met and r.mission_time_s == pytest.approx(min(x[1] for x in meeting))
    else:  # none does: the one closest to it, reported as not met
        assert not r.risk_met and r.validation.ci95[1] == pytest.approx(min(x[3] for x in rounds))


@pytest.mark.parametrize("room", [True, False])
def test_a_gap_too_large_to_tighten_by_refines_or_stops(monkeypatch, room):
    """A validated bound far above the in-sample risk (made so here: every validation
    is shifted up by 0.3) leaves no in-sample target above R / 4: with room to refine,
    the next round asks R / 4 on twice the samples; with the samples at their limit and a
    gap that is mostly the samples' (the shift is), the rounds stop, logged, and the
    plan is reported as not met."""
    mission = small_mission()
    original = infmcm.mcm.plan.planner._validation

    def shifted(*a):
        v = original(*a)
        return dataclasses.replace(v, ci95=(v.ci95[0] + 0.3, v.ci95[1] + 0.3))

    monkeypatch.setattr(infmcm.mcm.plan.planner, "_validation", shifted)
    lines = []
    kw = dict(n_samples=32, n_elements=8, progress=False, max_steps=2, measure_form="kernel",
              ipopt={"max_iter": 400}, meet="tighten", meet_rounds=1, log=lines.append)
    if room:
        r = mission.solve(**kw)
    else:
        r = mission.solve(meet_max_samples=32, **kw)
    assert r.results.success and r.rounds[0][3] >= 0.3  # the shifted bound, missing R
    assert not r.risk_met
    if room:
        assert len(r.rounds) == 2
        assert r.rounds[1][0] == pytest.approx(0.25 * mission.risk)
        assert any("floor 0.25 R" in ln for ln in lines)
        assert r.rounds[1][5] == 64 or r.rounds[1][6] > r.rounds[0][6]
    else:
        assert len(r.rounds) == 1
        assert any("at their limits; stopping" in ln for ln in lines)


def test_enlarged_areas_keep_their_centre():
    box = BoxArea((10.0, 10.0), (20.0, 20.0)).enlarged(1.1)
    assert box.low == pytest.approx((9.5, 9.5)) and box.high == pytest.approx((20.5, 20.5))
    from infmcm.mcm import PolygonArea

    quad = PolygonArea(((4.0, 6.0), (26.0, 3.0), (23.0, 25.0), (7.0, 22.0)))
    big = quad.enlarged(1.2)
    assert big.size == pytest.approx(1.44 * quad.size)
    np.testing.assert_allclose(big.distribution().mean(), quad.distribution().mean(), atol=1e-12)
    with pytest.raises(ModelError, match="positive"):
        quad.enlarged(0.0)


def test_case_stage_options_override_the_solve_options_per_stage(monkeypatch):
    from infmcm.mcm import Case

    seen, iterations = [], []
    original = SearchMission.solve

    def recording(self, options=None, **kw):
        seen.append((options.max_steps, options.validate, kw["warm_start"] is None))
        out = original(self, options, **kw)
        iterations.append(out.iterations_total)
        return out

    monkeypatch.setattr(SearchMission, "solve", recording)
    case = Case("x", "two stages", stages=[small_mission(), small_mission()],
                stage_options=[{"max_steps": 1}])
    options = PlanOptions(n_elements=12, n_samples=64, measure_form="kernel", meet=None,
                          max_steps=3, ipopt={"max_iter": 800})
    out = case.run(options, progress=False, log=None)
    # the first stage's own max_steps, unvalidated, from the spiral; the last validated,
    # warm-started from the first
    assert seen == [(1, False, True), (3, True, False)]
    assert out.result.results.success and out.result.validation is not None
    assert out.iterations == sum(iterations) and len(iterations) == 2
    with pytest.raises(ModelError, match="PlanOptions"):
        case.run({"n_samples": 64}, progress=False, log=None)


@pytest.mark.parametrize("strategy", ["shorten", "time_search"])
def test_start_time_sets_the_first_solve(strategy):
    mission = small_mission()
    r = mission.solve(n_elements=6, n_samples=16, progress=False, max_steps=1, strategy=strategy,
                      meet=None, validate=False, start_time_s=777.0, ipopt={"max_iter": 50},
                      measure_form="kernel")
    assert r.history[0][0] == 777.0
    with pytest.raises(ModelError, match="start_time_s"):
        mission.solve(start_time_s=1e9)


def test_continuation_case_starts_long_and_searches_the_time_last():
    from infmcm.mcm import continuation_case

    ms = [small_mission(), small_mission(), small_mission()]
    case = continuation_case("c", "three stages", ms, time_factor=2.0, reference={"risk": "10 %"})
    long = 2.0 * ms[0].initial_mission_time(margin=CONTINUATION_MARGIN)
    assert case.stages == ms and case.reference == {"risk": "10 %"}
    assert case.stage_options == [{"max_steps": 1, "start_time_s": long}, {"max_steps": 1}, {}]
    one = continuation_case("d", "one stage", ms[:1])
    assert one.stage_options == [{"start_time_s": 1.5 * ms[0].initial_mission_time(margin=CONTINUATION_MARGIN)}]
    # the continuation starts at 1.1 x the sweep-width time whatever the first solve's margin
    assert long == pytest.approx(2.0 * 1.1 * ms[0].sweep_time(), rel=1e-12)
    with pytest.raises(ModelError, match="at least one mission"):
        continuation_case("e", "none", [])
    with pytest.raises(ModelError, match="time_factor"):
        continuation_case("f", "bad", ms, time_factor=0.0)


def test_warm_ipopt_reaches_the_solves_that_start_from_a_plan():
    """warm_ipopt is added for the cut re-optimisations only: with max_iter 3 there,
    the first solve (from the spiral) runs to convergence and every later one stops at 3."""
    mission = small_mission()
    r = mission.solve(n_elements=12, n_samples=64, progress=False, max_steps=3, validate=False,
                      measure_form="kernel", meet=None, ipopt={"max_iter": 800},
                      warm_ipopt={"max_iter": 3})
    hist = r.history
    assert hist[0][1] <= mission.risk and hist[0][3] > 3  # the spiral's solve met R, unhindered
    assert len(hist) >= 2 and all(h[3] <= 3 for h in hist[1:])
    assert r.mission_time_s == hist[0][0]  # the capped re-optimisations did not converge
    # the solve's IPOPT options under the given ones
    assert r.results.options["max_iter"] == 800 and IPOPT_OPTIONS["max_iter"] == 1500
    assert {k: r.results.options[k] for k in ("mu_strategy", "tol")} == {
        k: IPOPT_OPTIONS[k] for k in ("mu_strategy", "tol")}
    # infmcm.solve's default for a kernel that is IPOPT's objective, not the planner's
    assert r.results.options["max_soc"] == 0 and "max_soc" not in IPOPT_OPTIONS
    with pytest.raises(ModelError, match="warm_ipopt"):
        mission.solve(warm_ipopt=["mu_init", 1e-4])


def shift_validations(monkeypatch, shift):
    """Make the k-th validation's 95 % interval shift(k) higher; returns the list of the
    validated plans' mission times, in call order. Both users of
    :func:`infmcm.mcm.validation.validate` see the shifted one: the retarget check
    within a pass and the planner's validation of a pass."""
    original = infmcm.mcm.validation.validate
    calls = []

    def shifted(mission, track, *a):
        v = original(mission, track, *a)
        d = shift(len(calls))
        calls.append(track.mission_time_s)
        return dataclasses.replace(v, ci95=(v.ci95[0] + d, v.ci95[1] + d))

    monkeypatch.setattr(infmcm.mcm.plan.checks, "validate", shifted)
    monkeypatch.setattr(infmcm.mcm.plan.planner, "validate", shifted)
    return calls


ASK = re.compile(r"T = ([0-9.]+) s validated at ([0-9.]+) \(upper bound; (meets|misses) the risk\) "
                 r"for ([0-9.]+) in sample; asking ([0-9.]+) in sample from here")


def _asks(lines):
    return [(float(m[1]), float(m[2]), m[3] == "meets", float(m[4]), float(m[5]))
            for m in map(ASK.search, lines) if m]


def test_retarget_judges_plans_on_fresh_samples_and_follows_the_gap(monkeypatch):
    """retarget: a converged plan with an in-sample risk r from retarget x the risk asked
    now up to R is validated (every validation shifted up by 0.05 here); it is accepted
    when its upper bound u meets R, and the pass asks R r / u in sample from then on; the
    plan kept is the shortest accepted, its validation the pass's own (not computed
    twice)."""
    mission = small_mission()
    calls = shift_validations(monkeypatch, lambda k: 0.05)
    lines = []
    r = mission.solve(n_elements=8, n_samples=32, progress=False, max_steps=6, measure_form="kernel",
                      ipopt={"max_iter": 400}, meet="tighten", meet_rounds=1, log=lines.append,
                      retarget=0.5)
    asks = _asks(lines)
    R = mission.risk
    assert len(asks) >= 2 and any(not a[2] for a in asks) and any(a[2] for a in asks)
    for T, u, met, rin, new in asks:
        assert met == (u <= R + 5e-5)
        assert new == pytest.approx(min(R, max(0.25 * R, R * rin / u)), abs=2e-4)
        assert 0.5 * 0.25 * R <= rin <= R + 5e-5  # validated only from retarget x the ask up to R
    # a plan that misses is not kept: the pass's plan is one that met on fresh samples
    assert r.risk_met and r.validation.ci95[1] <= R
    kept = [a for a in asks if abs(a[0] - r.mission_time_s) < 0.006]
    assert kept and kept[-1][2]
    assert calls.count(r.mission_time_s) == 1
    # every shorter plan validated missed, or was cut shorter than the kept one and missed
    assert all(not met for T, _, met, _, _ in asks if T < r.mission_time_s - 0.006)
    # without meeting rounds too: the one pass judges its plans on fresh samples
    lines = []
    one = mission.solve(n_elements=8, n_samples=32, progress=False, max_steps=6, measure_form="kernel",
                        ipopt={"max_iter": 400}, meet=None, log=lines.append, retarget=0.5)
    assert _asks(lines) and len(one.rounds) == 1 and "meet (" not in "".join(lines)
    assert one.validation.ci95[1] <= R or not any(a[2] for a in _asks(lines))
    with pytest.raises(ModelError, match="retarget = 2"):
        mission.solve(retarget=2)
    # early_stop, the other way of validating within a pass, lost its comparison: gone
    with pytest.raises(ModelError, match="no option 'early_stop'"):
        mission.solve(retarget=0.5, early_stop=0.7)


def test_misses_on_fresh_samples_bracket_the_search():
    """Under retarget, a plan that meets the ask in sample but misses on fresh samples
    (a stand-in check says so for every plan after the first) is a miss: it bounds the
    bracket from below. The search halves towards the first plan, which it keeps, and
    ends 'bracketed' once a miss lies within time_tol of it, every step at least
    time_tol shorter than the plan kept."""
    from types import SimpleNamespace

    mission = small_mission()
    seen = []

    def check(track, r, results, now):
        seen.append(r)
        if len(seen) == 1:
            return None  # the first plan is judged in sample, and kept
        return SimpleNamespace(ci95=(0.9, 0.95)), mission.risk, False

    lines = []
    opts = PASS.replace(time_tol=0.05)
    r = one_pass(mission, opts, retarget=check, log=lines.append)
    T0 = r.history[0][0]
    assert r.mission_time_s == T0 and r.search_ended == "bracketed"  # the only plan accepted
    assert all(h[2] == "Solve_Succeeded" for h in r.history)  # misses by the check alone
    lo, hi = r.bracket_s
    assert hi == T0 and T0 - lo <= 0.05 * T0 * (1 + 1e-9)
    assert all(t <= T0 * 0.95 * (1 + 1e-12) for t, *_ in r.history[1:])
    assert sum("misses the risk" in ln for ln in lines) == len(r.history) - 1 >= 2
    # the same pass stopped by a step limit first has not converged
    seen.clear()
    r2 = one_pass(mission, opts.replace(max_steps=2), retarget=check)
    assert r2.search_ended == "max_steps" and r2.mission_time_s == T0


def test_secant_time_follows_the_log_risk_line():
    f = secant_time
    # log risk falls by log(2) over 100 s: from 0.05 at T = 900 to the target 0.1 is 100 s
    assert f([(1000.0, 0.025), (900.0, 0.05)], 0.1) == pytest.approx(800.0)
    # no line to follow: one plan, a risk not rising as T shrinks, or at the target already
    assert f([(900.0, 0.05)], 0.1) is None
    assert f([(1000.0, 0.06), (900.0, 0.05)], 0.1) is None
    assert f([(1000.0, 0.05), (900.0, 0.12)], 0.1) is None


def test_a_cut_that_gains_too_little_gives_way_to_the_secant_or_a_probe(monkeypatch):
    """When the cut of the best plan gains under time_tol (made so: every cut returns the
    plan's own time after the first), the next time is the secant of the accepted plans
    (at most SECANT_STEP shorter), or, without one, a probe exactly time_tol shorter."""
    from infmcm.mcm.plan.strategies import SECANT_STEP

    mission = small_mission()
    real_cut = infmcm.mcm.plan.strategies.cut_time
    cuts = []

    def stingy(mission, track, target, samples):
        cuts.append(track.mission_time_s)
        return real_cut(mission, track, target, samples) if len(cuts) == 1 else track.mission_time_s

    monkeypatch.setattr(infmcm.mcm.plan.strategies, "cut_time", stingy)
    lines = []
    r = one_pass(mission, PASS.replace(max_steps=3), log=lines.append)
    h = r.history
    target = mission.risk * (1.0 - 0.03 / 2)
    assert len(h) == 3 and h[0][1] <= mission.risk and h[1][1] <= mission.risk
    want = secant_time([(h[0][0], h[0][1]), (h[1][0], h[1][1])], target)
    if want is not None and want < h[1][0] * (1 - PASS.time_tol):
        want = max(want, h[1][0] * (1 - SECANT_STEP))
        assert any("the secant" in ln for ln in lines)
    else:
        want = h[1][0] * (1 - PASS.time_tol)
        assert any("a probe 1 % shorter" in ln for ln in lines)
    assert h[2][0] == pytest.approx(want)
    assert any(f"T = {want:.2f} s" in ln and "shorten step 3 (" in ln for ln in lines)
    # the secant is the only finish: the option that chose it is gone
    with pytest.raises(ModelError, match="no option 'finish'"):
        mission.solve(finish="cut")


def test_a_missed_cut_of_an_earlier_plan_is_cut_half_as_far(monkeypatch):
    """A pass that starts from an earlier plan cut where its risk reaches the target,
    and whose re-optimisation of that cut misses R (made so), cuts the same plan half as
    far next, instead of growing the time from the spiral."""
    base = small_mission()
    tr = circle_track(base, T=900.0, rate=0.004)
    rule = Sobol(64, seed=0)
    pts = rule.samples(base.area.distribution())
    R_t = cumulative_risk(base, tr, pts)
    at = int(np.searchsorted(tr.times_s, 600.0))
    mission = base.copy(risk=R_t[at] / (1.0 - 0.03 / 2))  # the target reached at 600 s
    cut = cut_time(mission, tr, mission.risk * (1.0 - 0.03 / 2), pts)
    assert cut == pytest.approx(600.0, abs=5.0) and mission.tf_bounds[0] < cut
    calls = []
    real = PassContext.solve_at

    def missing_first(self, tf, guess, warm, label, stop=None, from_cut=False):
        model, res, R = real(self, tf, guess, warm, label, stop=stop, from_cut=from_cut)
        calls.append((tf, guess))
        return model, res, (0.9 if len(calls) == 1 else R)

    monkeypatch.setattr(PassContext, "solve_at", missing_first)
    lines = []
    one_pass(mission, PASS.replace(n_elements=12, n_samples=64, max_steps=2), plans=[(900.0, tr)],
             log=lines.append)
    assert len(calls) == 2 and calls[0][0] == pytest.approx(cut)
    half = 900.0 - 0.5 * (900.0 - cut)
    assert calls[1][0] == pytest.approx(half)
    again = tr.truncated(half)
    assert calls[1][1].mission_time_s == pytest.approx(half)
    np.testing.assert_allclose(calls[1][1].states[0]["x"], again.states[0]["x"])
    assert any(f"the earlier plan cut half as far, at T = {half:.2f} s" in ln for ln in lines)


def test_abandon_rule_stops_only_past_its_iterations_and_factor():
    stop = abandon_rule((40, 3.0), 0.07)
    assert stop(39, 0.5, 1.0) is None  # too early, however high
    assert stop(40, 0.21, 0.0) is None  # exactly 3 x the ask is not above it
    why = stop(40, 0.2101, 0.0)
    assert "after 40 iterations" in why and "3 x the 0.0700 asked" in why
    mission = small_mission()
    for bad in ((0, 3.0), (40, 1.0), (40.5, 3.0), 3.0, ("a", "b")):
        with pytest.raises(ModelError, match="abandon"):
            mission.solve(abandon=bad)


def test_abandon_reaches_the_cut_re_optimisations_only(monkeypatch):
    """The stop rule goes to the solves that start from a cut plan, not to the first
    solve from the spiral; a cut solve it stops counts as a miss (the time is not
    grown and the shortest plan is kept), and the log says why; abandon=None passes no
    rule."""
    seen = []
    real = PassContext.solve_at

    def recording(self, tf, guess, warm, label, stop=None, from_cut=False):
        seen.append((guess is not None, stop))
        if stop is not None:
            stop = lambda it, obj, inf: "made to stop" if it >= 2 else None  # noqa: E731
        return real(self, tf, guess, warm, label, stop=stop, from_cut=from_cut)

    monkeypatch.setattr(PassContext, "solve_at", recording)
    mission = small_mission()
    lines = []
    r = mission.solve(n_elements=12, n_samples=64, progress=False, max_steps=3, validate=False,
                      measure_form="kernel", meet=None, log=lines.append)
    assert seen[0] == (False, None)  # the spiral's solve
    assert len(seen) >= 2 and all(g and callable(s) for g, s in seen[1:])
    assert all(h[2] == "User_Requested_Stop" for h in r.history[1:])
    assert r.mission_time_s == r.history[0][0]  # the stopped cuts missed: the first plan kept
    assert any("stopped by the stop rule: made to stop" in ln for ln in lines)
    seen.clear()
    mission.solve(n_elements=12, n_samples=64, progress=False, max_steps=2, validate=False,
                  measure_form="kernel", meet=None, abandon=None)
    assert len(seen) == 2 and all(s is None for _, s in seen)


