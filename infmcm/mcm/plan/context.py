"""What the fixed-time solves of one pass share, and the fixed-time solve itself."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ... import Collocation
from ..partition import start_kind
from .halt import Halt
from .options import MIN_ELEMENTS, PlanOptions


def default_grid(mission_time_s: float, element_s: float) -> Collocation:
    """The default time grid of a fixed-time solve: Radau collocation with 2 points per
    element, max(MIN_ELEMENTS, ceil(T / element_s)) elements, so that none is longer than
    ``element_s`` seconds."""
    return Collocation(nfe=max(MIN_ELEMENTS, int(math.ceil(mission_time_s / element_s - 1e-9))), ncp=2)


@dataclass
class PassContext:
    """One pass of the planner: the ``mission`` it optimises (the one asked, or a meeting
    round's copy), its ``options``, its sample rule and time grid (``n_elements`` fixed,
    else elements of at most ``element_s``: a meeting round may refine either), how it
    reports, the ``halt`` that may stop it early, the IPOPT iterations it may spend
    (``budget``, None: no limit), and the ``history`` of its fixed-time solves:
    (T s, in-sample risk, results)."""

    mission: object
    options: PlanOptions
    samples: object
    element_s: float
    n_elements: int | None
    progress: bool = True
    log: object = None
    halt: Halt = field(default_factory=Halt)
    budget: int | None = None
    history: list = field(default_factory=list)

    def iterations(self) -> int:
        """IPOPT iterations of the pass's solves so far."""
        return sum(res.iterations for _, _, res in self.history)

    def budget_left(self) -> float:
        """IPOPT iterations the pass may still start solves with (inf: no budget)."""
        return math.inf if self.budget is None else self.budget - self.iterations()

    def halted(self) -> bool:
        """Whether the run was asked to stop (an interrupt, its deadline)."""
        return self.halt.reason() is not None

    def grid(self, tf: float) -> Collocation:
        """The time grid of a solve at mission time ``tf``."""
        if self.n_elements is not None:
            return Collocation(nfe=self.n_elements, ncp=2)
        return default_grid(tf, self.element_s)

    def solve_at(self, tf, guess, warm, label, stop=None, from_cut=False):
        """Minimise the risk at mission time ``tf`` from ``guess`` (a Track, or without
        one the start ``options.start`` names laid for ``tf``) or the ``warm`` solver
        results (``from_cut``: ``guess`` is an accepted plan cut at ``tf``, solved with
        ``options.warm_ipopt`` added); record and log it. IPOPT
        stops within an iteration when the halt fires, else at ``stop``'s word.
        Returns (model, results, in-sample risk)."""
        o = self.options
        start = guess
        if guess is None:
            kind = start_kind(self.mission, o.start)
            if kind == "split" or o.spiral_turn != 1 or o.spiral_phase_rad != 0:
                # the split start, or a start variant: the spiral laid for tf, turned or
                # rotated (else build lays the default spiral itself)
                start = self.mission.initial_track(n=400, mission_time_s=tf, turn=o.spiral_turn,
                                                   phase_rad=o.spiral_phase_rad, start=kind)
        model = self.mission.build("min_risk", mission_time_s=tf, guess=start)
        kw = dict(time=self.grid(tf), samples=self.samples,
                  options=o.ipopt_options(from_cut=from_cut), progress=self.progress,
                  time_limit=o.solve_time_limit, check=False, measure_form=o.measure_form,
                  blas_threads=o.blas_threads, stop=self.halt.stop_rule(stop))
        res = model.solve(warm_start=warm, **kw)
        R = risk_of(res, model)
        self.history.append((tf, R, res))
        if self.log:
            if len(self.history) == 1:  # the first solve of the pass says how the risk is evaluated
                for text in res.kernels.values():
                    self.log(f"  risk kernel: {text}")
            self.log(f"  {label}: T = {tf:.2f} s, minimised risk {R:.4f} "
                     f"({res.ipopt_status}, {res.iterations} iterations)")
        return model, res, R


def risk_of(res, model) -> float:
    """The in-sample risk of a solve's point (NaN where it has no finite point)."""
    try:
        return float(res.value(model.risk_expr))
    except Exception:  # no finite point to evaluate at
        return float("nan")


__all__ = ["PassContext", "default_grid", "risk_of"]
