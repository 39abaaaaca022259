"""Figures: coverage map, ripple function, risk sweep, and the detection map behind them.

Tracks are made by hand (straight runs, zero rudder), so nothing is optimised.
"""

import math

import matplotlib
import numpy as np
import pytest

from infmcm import plot
from infmcm.mcm import NomotoVehicle, SearchMission, Track, paper_seafloor
from infmcm.sampling import FixedSamples

PNG = b"\x89PNG\r\n\x1a\n"
V = 0.025  # 2.5 m/s in hectometres per second


def straight_run(start, heading_deg, T=560.0, n=81, seafloor=None):
    """The mission of one vehicle starting at ``start`` and its straight track (u = 0)."""
    h = math.radians(heading_deg)
    mission = SearchMission(vehicles=[NomotoVehicle(x0=start[0], y0=start[1], heading0=h)], seafloor=seafloor)
    t = np.linspace(0.0, T, n)
    st = {"x": start[0] + V * t * math.cos(h), "y": start[1] + V * t * math.sin(h),
          "psi": np.full(n, h), "r": np.zeros(n), "u": np.zeros(n)}
    return mission, Track(t, [st], T)


def assert_png(path, min_bytes=2000):
    data = path.read_bytes()
    assert data[:8] == PNG
    assert len(data) > min_bytes


def test_backend_is_agg():
    assert matplotlib.get_backend().lower() == "agg"


def test_coverage_figure_writes_a_png(tmp_path):
    mission, track = straight_run((6.0, 10.0), 45.0, seafloor=paper_seafloor())
    path = tmp_path / "coverage.png"
    fig = plot.coverage_figure(mission, track, "a straight run", path=str(path), n=40)
    assert_png(path)
    ax = fig.axes[0]
    assert ax.get_title() == "a straight run"
    assert ax.get_xlabel() == "x [100 m]"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["ripples, crests 135 deg"]
    # the re-simulated track is drawn: from the start to V T further along 45 deg
    xy = max((ln.get_xydata() for ln in ax.lines), key=len)
    assert xy[0] == pytest.approx((6.0, 10.0))
    assert xy[-1] == pytest.approx((6.0 + 14.0 / math.sqrt(2), 10.0 + 14.0 / math.sqrt(2)), abs=1e-6)


def test_coverage_figure_on_the_flat_floor_has_no_zone_legend(tmp_path):
    mission, track = straight_run((6.0, 15.0), 0.0)
    fig = plot.coverage_figure(mission, track, "flat", n=30)
    try:
        assert fig.axes[0].get_legend() is None
    finally:
        matplotlib.pyplot.close(fig)


def test_ripple_figure_writes_a_png_and_peaks_across_the_crests(tmp_path):
    zone = paper_seafloor().zones[0]
    path = tmp_path / "ripple.png"
    fig = plot.ripple_figure(zone, path=str(path))
    assert_png(path)
    deg, val = fig.axes[0].lines[0].get_xydata().T
    assert deg.min() == pytest.approx(0.0) and deg.max() == pytest.approx(360.0)
    at = lambda d: val[np.argmin(np.abs(deg - d))]
    assert at(45.0) == pytest.approx(1.0, abs=1e-3) and at(225.0) == pytest.approx(1.0, abs=1e-3)
    assert at(135.0) < 1e-12 and at(315.0) < 1e-12 and at(0.0) < 1e-6
    assert val.min() >= 0.0 and val.max() <= 1.0 + 1e-9


def _records():
    # deliberately out of order in mission time
    return [
        {"mission_time_s": 2400.0, "risk_validated": 0.08, "risk_validated_ci95": [0.07, 0.09], "risk_in_sample": 0.07},
        {"mission_time_s": 1800.0, "risk_validated": 0.16, "risk_validated_ci95": [0.14, 0.18], "risk_in_sample": 0.15},
        {"mission_time_s": 2100.0, "risk_validated": 0.11, "risk_validated_ci95": [0.10, 0.12], "risk_in_sample": 0.10},
    ]


def test_risk_sweep_figure_on_three_records(tmp_path):
    path = tmp_path / "sweep.png"
    fig = plot.risk_sweep_figure(_records(), path=str(path))
    assert_png(path)
    ax = fig.axes[0]
    lines = {ln.get_label(): ln.get_xydata() for ln in ax.lines}
    assert set(lines) == {"in sample", "validated"}
    np.testing.assert_allclose(lines["validated"], [[1800, 0.16], [2100, 0.11], [2400, 0.08]])
    np.testing.assert_allclose(lines["in sample"][:, 1], [0.15, 0.10, 0.07])
    assert "validated 95 % CI" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_risk_sweep_figure_without_intervals_or_in_sample_risks(tmp_path):
    recs = [{"mission_time_s": t, "risk_validated": r} for t, r in ((1.0, 0.3), (3.0, 0.1), (2.0, 0.2))]
    path = tmp_path / "sweep.png"
    fig = plot.risk_sweep_figure(recs, path=str(path))
    assert_png(path)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["validated"]


def test_detection_map_is_a_probability_high_along_the_lane_low_elsewhere():
    # along y = 15 from x = 8 to x = 22 (14 units in 560 s)
    mission, track = straight_run((8.0, 15.0), 0.0)
    X, Y, P, fine = plot.detection_map(mission, track, n=81)  # 0.25 unit spacing
    assert X.shape == Y.shape == P.shape == (81, 81)
    assert X[0, 0] == 5.0 and X[0, -1] == 25.0 and Y[-1, 0] == 25.0
    assert np.all((P >= 0.0) & (P <= 1.0))
    lane = (np.abs(Y - 15.0) <= 1.0) & (X >= 10.0) & (X <= 22.0)
    assert P[lane].min() > 0.999
    far = np.abs(Y - 15.0) >= 5.0
    assert P[far].max() < 1e-3
    # a forward-looking sonar never sees what lies behind its start
    behind = (X <= 7.0) & (np.abs(Y - 15.0) <= 1.0)
    assert P[behind].max() < 1e-3
    # the map re-simulates the track under its rudder
    assert fine.states[0]["x"][-1] == pytest.approx(22.0, abs=1e-8)


def test_detection_map_agrees_with_evaluate_and_sees_no_ripples_along_the_crests():
    """Along the crests (135 deg) nothing in the ripple zone (y > x) is detected; the
    map is 1 - exp(-exposure) of the mission's own risk evaluation on the same points."""
    floor = paper_seafloor()
    mission, track = straight_run((17.0, 11.0), 135.0, seafloor=floor)
    X, Y, P, _ = plot.detection_map(mission, track, n=41, n_time=400)
    ev = mission.evaluate(track, rule=FixedSamples(points=np.c_[X.ravel(), Y.ravel()]), n_time=400)
    np.testing.assert_allclose(P.ravel(), 1.0 - ev.per_sample["non_detection"].to_numpy(), atol=1e-12)
    ripples = Y > X + 0.5
    assert P[ripples].max() < 1e-6
    # in the free zone, within 1 unit of the track and more than 1 unit past its start
    along = (-(X - 17.0) + (Y - 11.0)) / math.sqrt(2)
    across = ((X - 17.0) + (Y - 11.0)) / math.sqrt(2)
    free = (Y < X - 0.5) & (np.abs(across) < 1.0) & (along > 1.0)
    assert free.sum() >= 10 and P[free].min() > 0.99
    # but a mine ahead of the start closer than the vertical window's 134 m minimum range
    # (the L1 range of (16.5, 11.5) is 100 m) is never seen: the vehicle only closes in
    i, j = np.argmin(np.abs(Y[:, 0] - 11.5)), np.argmin(np.abs(X[0] - 16.5))
    assert (X[i, j], Y[i, j]) == (16.5, 11.5) and P[i, j] < 1e-6


def test_search_figure_draws_the_solves_the_kept_plans_and_the_requested_risk(tmp_path):
    history = [(2841.9, 0.0281, "Solve_Succeeded", 223), (2558.65, 0.0651, "Solve_Succeeded", 134),
               (2254.63, 0.2245, "Maximum_Iterations_Exceeded", 1500), (2266.67, 0.0940, "Solve_Succeeded", 50)]
    rounds = [(0.1, 2266.67, 0.0940, 0.1229, 1440, 512, 91), (0.0711, 2411.44, 0.0683, 0.0841, 121, 1024, 83)]
    path = tmp_path / "search.png"
    fig = plot.search_figure(history, rounds, 0.1, path=str(path))
    assert_png(path)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log" and ax.get_xlabel() == "mission time [s]"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "not converged" in labels and "requested 0.1" in labels
    assert "kept plan: validated upper bound" in labels
    # the converged solves, in the order given; the hollow one apart
    solid = [ln for ln in ax.lines if ln.get_label() == "fixed-time solves (in sample)"][0]
    np.testing.assert_allclose(solid.get_xdata(), [2841.9, 2558.65, 2266.67])
    hollow = [ln for ln in ax.lines if ln.get_label() == "not converged"][0]
    assert hollow.get_mfc() == "none" and list(hollow.get_ydata()) == [0.2245]
    assert [t.get_text() for t in ax.texts] == ["pass 1", "pass 2"]
