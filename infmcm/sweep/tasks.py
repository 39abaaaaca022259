"""Tasks of a sweep: one whole planning run each, pure in its inputs, named by its key.

A :class:`Task` is a scenario module (by path), a case, a fleet size, a requested risk
and the planner's options as a dict (:meth:`PlanOptions.to_dict
<infmcm.mcm.PlanOptions.to_dict>`, its seed and start variant among them). Its key names
it in the results table and on the engine: readable (case, vehicles, risk, seed, start)
plus a hash of everything, so that a sweep with other options never mistakes another's
rows for its own (``--resume``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import os

from ..errors import InfmcmError
from ..mcm.plan.options import PlanOptions


@dataclasses.dataclass(frozen=True)
class Task:
    """One planning run. ``vehicles`` and ``risk`` None keep the scenario's own;
    ``options`` are a full :meth:`PlanOptions.to_dict`; ``start`` numbers the start
    variant of a multi-start (0: the default start); ``baseline`` (e.g. 'lawnmower')
    also plans that baseline beside the plan (``infmcm run --baseline``)."""

    scenario: str
    case: str
    vehicles: int | None
    risk: float | None
    options: dict
    start: int = 0
    baseline: str | None = None

    @property
    def key(self) -> str:
        """``c<case>_v<vehicles>_r<risk>_s<seed>_k<start>_<hash>``: readable and unique."""
        named = {"scenario": os.path.abspath(self.scenario), "case": self.case,
                 "vehicles": self.vehicles, "risk": self.risk, "options": self.options,
                 "start": self.start}
        if self.baseline is not None:  # the keys of tasks without one stay as they were
            named["baseline"] = self.baseline
        blob = json.dumps(named, sort_keys=True)
        digest = hashlib.sha256(blob.encode()).hexdigest()[:8]
        v = "-" if self.vehicles is None else self.vehicles
        r = "-" if self.risk is None else f"{self.risk:g}"
        return f"c{self.case}_v{v}_r{r}_s{self.options['seed']}_k{self.start}_{digest}"

    def plan_options(self) -> PlanOptions:
        """The task's options as a checked :class:`PlanOptions`."""
        return options_from_dict(self.options)


def options_from_dict(d: dict) -> PlanOptions:
    """:class:`PlanOptions` from :meth:`PlanOptions.to_dict`'s values (lists back to tuples)."""
    fields = {f.name: f for f in dataclasses.fields(PlanOptions)}
    changes = {}
    for name, value in d.items():
        if name not in fields:
            raise InfmcmError(f"task options: PlanOptions has no option {name!r}")
        changes[name] = tuple(value) if isinstance(value, list) else value
    return PlanOptions().replace(**changes)


def parse_list(text, read, what):
    """'1,2,3' -> [1, 2, 3]; a whole-number range 'a-b' (inclusive) where ``read`` is int.
    A bad item raises InfmcmError naming ``what``."""
    out = []
    for item in filter(None, (s.strip() for s in str(text).split(","))):
        try:
            if read is int and "-" in item[1:]:
                lo, hi = item.split("-", 1) if not item.startswith("-") else (item, item)
                lo, hi = int(lo), int(hi)
                if hi < lo:
                    raise ValueError(f"the range {item} runs backwards")
                out.extend(range(lo, hi + 1))
            else:
                out.append(read(item))
        except ValueError as err:
            raise InfmcmError(f"{what} {text!r}: {err}; give a comma-separated list"
                              + (" or a range such as 0-3" if read is int else "")) from None
    if not out:
        raise InfmcmError(f"{what} {text!r}: give at least one value")
    return out


def grid(scenario, cases, vehicles=(None,), risks=(None,), seeds=(None,), options=None):
    """The tasks of every combination of ``cases`` x ``vehicles`` x ``risks`` x ``seeds``
    under ``options`` (a PlanOptions; a seed None keeps its seed), in that order."""
    options = PlanOptions() if options is None else options
    out = []
    for case, v, r, s in itertools.product(cases, vehicles, risks, seeds):
        o = options if s is None else options.replace(seed=int(s))
        out.append(Task(scenario, str(case), None if v is None else int(v),
                        None if r is None else float(r), o.to_dict()))
    keys = [t.key for t in out]
    if len(set(keys)) != len(keys):
        raise InfmcmError("the sweep names a combination twice (a value repeated in --vehicles, "
                          "--risk or --seeds); give each value once")
    return out


__all__ = ["Task", "grid", "options_from_dict", "parse_list"]
