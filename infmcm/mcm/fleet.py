"""What each vehicle of a plan contributes: its share of the detections and the time it
spends outside the search area.

A plan whose vehicles do not all work is not a good plan, whatever its mission time: a
vehicle that loops in open water adds nothing. With E_v(w) the exposure vehicle v gives
a mine at w over the mission and E = sum_v E_v, the probability that the mine is
detected is 1 - exp(-E); vehicle v's share of it is

    share_v = E_w[(1 - exp(-E)) E_v / E] / E_w[1 - exp(-E)],

the detections split in proportion to the exposures (the shares add up to 1). Both are
computed on the track re-simulated under its rudder, as a validation does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sampling import Sobol


@dataclass(frozen=True)
class FleetReport:
    """Per vehicle, in the fleet's order: ``detection_share`` (fractions adding up to 1;
    NaN when nothing is detected) and ``time_outside_s`` (seconds outside the area), on
    ``n_samples`` samples and ``n_time`` time points."""

    detection_share: tuple
    time_outside_s: tuple
    n_samples: int
    n_time: int

    def smallest_share(self) -> float:
        """The least vehicle share (a NaN share counts as 0)."""
        return float(min(s if np.isfinite(s) else 0.0 for s in self.detection_share))

    def under(self, fraction) -> list:
        """The vehicles (indices) finding less than ``fraction`` x an equal share (1 / n)
        of the detections; a NaN share counts as under."""
        least = fraction / len(self.detection_share)
        return [k for k, s in enumerate(self.detection_share) if not s >= least]


def fleet_report(mission, track, n_samples=4096, n_time=None, seed=20_011) -> FleetReport:
    """The :class:`FleetReport` of ``track`` for ``mission`` (``n_time`` default: 5 x the
    track's time points; the samples a scrambled Sobol' rule of its own seed)."""
    n_time = 5 * len(track.times_s) if n_time is None else int(n_time)
    fine = mission.simulate(track, n_time)
    pts = Sobol(n_samples, seed=seed).samples(mission.area.distribution())
    wx, wy = pts.points[:, 0][None, :], pts.points[:, 1][None, :]
    t = fine.times_s
    exposures, outside = [], []
    for v, st in zip(mission.vehicles, fine.states):
        one = mission.copy(vehicles=[v])
        g = one.exposure_rate([(st["x"][:, None], st["y"][:, None], st["psi"][:, None], None)], wx, wy)
        exposures.append(np.trapezoid(np.broadcast_to(g, (len(t), pts.n)), t, axis=0))
        out = ~mission.area.distribution().contains(np.column_stack((st["x"], st["y"])))
        outside.append(float(np.trapezoid(out.astype(float), t)))
    E = np.sum(exposures, axis=0)
    detected = -np.expm1(-E)
    total = float(pts.weights @ detected)
    with np.errstate(invalid="ignore", divide="ignore"):
        shares = [float(pts.weights @ np.where(E > 0, detected * Ev / E, 0.0)) / total if total > 0
                  else float("nan") for Ev in exposures]
    return FleetReport(tuple(shares), tuple(outside), pts.n, n_time)


__all__ = ["FleetReport", "fleet_report"]
