"""Figures (matplotlib): coverage maps with tracks, the ripple function, risk sweeps.

The backend is the caller's choice (the command line uses Agg; a notebook its inline
backend); functions given a ``path`` save the figure there and close it.
"""

from __future__ import annotations

import math
import os

import matplotlib.pyplot as plt
from matplotlib import patheffects
import numpy as np


def detection_map(mission, track, seafloor=None, n=120, n_time=None):
    """(X, Y, P): probability of detection of a mine at each point of an n x n grid over
    the area's bounding box, for the track re-simulated under its rudder."""
    lo, hi = mission.area.distribution().bounding_box()
    xs = np.linspace(lo[0], hi[0], n)
    ys = np.linspace(lo[1], hi[1], n)
    X, Y = np.meshgrid(xs, ys)
    fine = mission.simulate(track, n_time or max(5 * len(track.times_s), 400))
    wx, wy = X.ravel(), Y.ravel()
    exposure = np.empty(wx.size)
    states = [(s["x"][:, None], s["y"][:, None], s["psi"][:, None], None) for s in fine.states]
    for a in range(0, wx.size, 2000):
        g = mission.exposure_rate(states, wx[None, a:a + 2000], wy[None, a:a + 2000], seafloor=seafloor)
        exposure[a:a + 2000] = np.trapezoid(g, fine.times_s, axis=0)
    return X, Y, (1.0 - np.exp(-exposure)).reshape(X.shape), fine


#: Line colours of the ripple zones' outlines and of the vehicles' tracks, in turn.
ZONE_COLOURS = ("gold", "magenta", "cyan", "lime", "orange")
TRACK_COLOURS = ("k", "darkgreen", "indigo", "saddlebrown", "navy")


def coverage_figure(mission, track, title, seafloor=None, path=None, n=120, baseline=None,
                    baseline_label="baseline"):
    """Probability of detection over the area's bounding box (grey outside the area), the
    area's outline (black), each ripple zone's outline (dashed, when its region has an
    ``outline()``), and every vehicle's re-simulated track (start o, end square); a
    ``baseline`` track (another plan of the same fleet, e.g. a lawnmower pattern) is
    drawn dashed over it, labelled ``baseline_label``."""
    floor = mission.seafloor if seafloor is None else seafloor
    X, Y, P, fine = detection_map(mission, track, seafloor=floor, n=n)
    inside = mission.area.distribution().contains(np.stack([X, Y], axis=-1))
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    ax.set_facecolor("0.85")
    mesh = ax.pcolormesh(X, Y, np.ma.masked_where(~inside, P), cmap="coolwarm", vmin=0, vmax=1,
                         shading="auto")
    fig.colorbar(mesh, ax=ax, label="probability of detection")
    outline = mission.area.outline()
    ax.plot(*np.vstack([outline, outline[:1]]).T, color="k", lw=1)
    for j, z in enumerate(floor.zones):
        region_outline = getattr(z.region, "outline", None)
        if not callable(region_outline):
            continue
        poly = np.asarray(region_outline(), dtype=float)
        ax.plot(*np.vstack([poly, poly[:1]]).T, color=ZONE_COLOURS[j % len(ZONE_COLOURS)], lw=1.5,
                ls="--", label=f"ripples, crests {getattr(z, 'crest_angle_deg', float('nan')):.0f} deg")
    halo = [patheffects.withStroke(linewidth=2.6, foreground="white")]  # readable on any shade
    for k, st in enumerate(fine.states):
        colour = TRACK_COLOURS[k % len(TRACK_COLOURS)]
        ax.plot(st["x"], st["y"], color=colour, lw=1.0, path_effects=halo,
                label=f"vehicle {k + 1}" if len(fine.states) > 1 else None)
        ax.plot(st["x"][0], st["y"][0], "o", color="lime", ms=5)
        ax.plot(st["x"][-1], st["y"][-1], "s", color=colour, ms=4)
    if baseline is not None:
        for k, st in enumerate(baseline.states):
            ax.plot(st["x"], st["y"], color="0.25", lw=0.8, ls="--", label=None if k else baseline_label)
    ax.set_aspect("equal")
    unit = mission.length_unit_m
    ax.set_xlabel(f"x [{unit:g} m]")
    ax.set_ylabel(f"y [{unit:g} m]")
    ax.set_title(title, fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def ripple_figure(zone, bounds=(-2 * math.pi, 2 * math.pi), path=None):
    psi = np.linspace(0.0, 2 * math.pi, 2001)
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    ax.plot(np.degrees(psi), zone.ripple(psi, bounds))
    ax.set_xlabel("heading [deg]")
    ax.set_ylabel("Ripple(heading)")
    ax.set_title(f"ripple function, crests at {zone.crest_angle_deg:g} deg, window {zone.window_rad:g} rad",
                 fontsize=10)
    ax.set_xticks(range(0, 361, 45))
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def risk_sweep_figure(records, path=None):
    """Residual risk against mission time for records with mission_time_s, risk_validated
    (and optional risk_validated_ci95, risk_in_sample)."""
    recs = sorted(records, key=lambda r: r["mission_time_s"])
    t = [r["mission_time_s"] for r in recs]
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    if all(r.get("risk_in_sample") is not None for r in recs):
        ax.plot(t, [r["risk_in_sample"] for r in recs], "o--", label="in sample")
    val = [r["risk_validated"] for r in recs]
    if all(r.get("risk_validated_ci95") for r in recs):
        lo = [r["risk_validated_ci95"][0] for r in recs]
        hi = [r["risk_validated_ci95"][1] for r in recs]
        ax.fill_between(t, lo, hi, alpha=0.3, label="validated 95 % CI")
    ax.plot(t, val, "s-", label="validated")
    ax.set_xlabel("mission time [s]")
    ax.set_ylabel("residual risk")
    ax.legend()
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def search_figure(history, rounds, requested, title="", path=None):
    """Residual risk against mission time along a solve's mission-time search.

    ``history``: the fixed-time solves, (T, minimised in-sample risk, IPOPT status,
    iterations) as ``MissionResult.history`` lists them; ``rounds``: the passes,
    (asked risk, T, in-sample risk, validated upper bound, ...) as
    ``MissionResult.rounds``; ``requested``: the requested risk (a horizontal line).
    Solves that did not converge are drawn hollow; each pass's kept plan is marked with
    its validated upper 95 % bound."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ok = [(t, r) for t, r, status, _ in history if math.isfinite(r) and status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")]
    bad = [(t, r) for t, r, status, _ in history if math.isfinite(r) and (t, r) not in ok]
    if ok:
        ax.plot(*zip(*ok), "o", color="C0", label="fixed-time solves (in sample)")
    if bad:
        ax.plot(*zip(*bad), "o", mfc="none", color="C0", label="not converged")
    for k, rd in enumerate(rounds):
        asked, T, ins, upper = rd[:4]
        ax.plot([T], [upper], "s", color="C3", label="kept plan: validated upper bound" if k == 0 else None)
        ax.plot([T, T], [ins, upper], "-", color="C3", lw=1)
        ax.annotate(f"pass {k + 1}", (T, upper), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.axhline(requested, color="k", ls="--", lw=1, label=f"requested {requested:g}")
    ax.set_yscale("log")
    ax.set_xlabel("mission time [s]")
    ax.set_ylabel("residual risk")
    ax.set_title(title or "mission-time search")
    ax.legend(fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def case_figures(outcome, outdir, baseline=None) -> dict:
    """The paper's figure of a case (coverage, tracks, zones, risk in the title; a
    :class:`~infmcm.mcm.baseline.Baseline`'s track dashed over it when given), the
    risk against mission time along the solve's search (``search.png``, when it made
    two or more fixed-time solves) and, when the sea floor has ripples, the ripple
    function."""
    from .mcm.plan.status import short_status

    r = outcome.result
    mission = outcome.case.mission
    val = r.validation
    risk = f"{100 * val.risk:.2f} % (95 % CI {100 * val.ci95[0]:.2f}-{100 * val.ci95[1]:.2f} %)" if val else "-"
    title = (f"case {outcome.case.name}, {len(mission.vehicles)} vehicle(s): residual risk {risk}\n"
             f"mission time {r.mission_time_s:.1f} s, {short_status(outcome.status, r)}")
    paths = {}
    p = os.path.join(outdir, "coverage.png")
    extra = {} if baseline is None else dict(
        baseline=baseline.track, baseline_label=f"lawnmower {baseline.mission_time_s:.1f} s, "
        f"risk {100 * baseline.evaluation.risk:.3g} %")
    coverage_figure(mission, r.track, title, seafloor=mission.seafloor, path=p, **extra)
    paths["coverage"] = p
    history = getattr(r, "history", None) or []
    rounds = getattr(r, "rounds", None) or []
    if not outcome.case.evaluation_only and len(history) >= 2 and rounds:
        p = os.path.join(outdir, "search.png")
        search_figure(history, rounds, mission.risk,
                      title=f"case {outcome.case.name}: mission-time search", path=p)
        paths["search"] = p
    for j, z in enumerate(mission.seafloor.zones, start=1):
        p = os.path.join(outdir, f"ripple_{j}.png")
        ripple_figure(z, mission.heading_bounds(mission.vehicles[0]), path=p)
        paths[f"ripple_{j}"] = p
    return paths
