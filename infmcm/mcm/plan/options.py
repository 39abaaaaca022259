"""The planner's settings: one validated, frozen object.

:class:`PlanOptions` holds everything :meth:`SearchMission.solve
<infmcm.mcm.SearchMission.solve>` and :meth:`Case.run <infmcm.mcm.Case.run>` need to know
about *how* a mission is planned (a scenario says *what* the mission is). The command
line builds its planner flags from these fields (:func:`add_arguments`,
:func:`from_arguments`), so a new option is declared once, here. The reason for each
default is in ``docs/decisions.md``.
"""

from __future__ import annotations

import dataclasses
import math
import types
from dataclasses import dataclass, field

from ...errors import ModelError
from ...sampling import RULES, rule_named
from ..partition import STARTS
from .meeting import MEETING_RULES
from .strategies import STRATEGY_CLASSES

#: IPOPT options of every fixed-time solve (``PlanOptions.ipopt`` adds to them).
IPOPT_OPTIONS = types.MappingProxyType({"max_iter": 1500, "mu_strategy": "adaptive", "tol": 1e-6})
#: IPOPT options added for a solve from an accepted plan cut at its mission time
#: (``PlanOptions.warm_ipopt``): the start is close to a solution, so a small, monotone
#: barrier parameter keeps IPOPT near it (``docs/decisions.md``).
WARM_IPOPT_OPTIONS = types.MappingProxyType({"mu_strategy": "monotone", "mu_init": 1e-4})
#: The fewest finite elements of the default time grid, whatever the mission time.
MIN_ELEMENTS = 40
#: Strategies of the minimum-time search: the names of
#: :data:`infmcm.mcm.plan.strategies.STRATEGY_CLASSES`.
STRATEGIES = tuple(STRATEGY_CLASSES)
#: How a plan is made to meet the risk on fresh samples: the names of
#: :data:`infmcm.mcm.plan.meeting.MEETING_RULES`, or None (one pass).
MEET = tuple(MEETING_RULES) + (None,)
#: ``PlanOptions.measure_form`` values (:func:`infmcm.solve.solve`).
MEASURE_FORMS = ("auto", "kernel", "lift", "expand")


def _opt(default, help, group="user", flag=None, **kw):
    """A field with its command-line help; ``group`` 'user' or 'advanced'; ``flag`` how
    the command line reads it (a function of the text, default from the default's type)."""
    meta = {"help": help, "group": group, "flag": flag}
    if isinstance(default, dict):
        return field(default_factory=lambda: dict(default), metadata=meta, **kw)
    return field(default=default, metadata=meta, **kw)


def _none_or(parse):
    def read(text):
        return None if text.strip().lower() == "none" else parse(text)
    read.__name__ = f"{getattr(parse, '__name__', 'value')} or none"
    return read


def _pair(first, second):
    def read(text):
        parts = text.split(",")
        if len(parts) != 2:
            raise ValueError(f"{text!r} is not two values separated by a comma")
        return first(parts[0]), second(parts[1])
    read.__name__ = "pair"
    return read


def _ipopt_dict(text):
    """'key=value,key=value' -> dict, numbers read as numbers."""
    out = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{item!r} is not key=value")
        for conv in (int, float):
            try:
                out[key.strip()] = conv(value)
                break
            except ValueError:
                continue
        else:
            out[key.strip()] = value.strip()
    return out


def _power_of_two(n):
    return n >= 1 and n & (n - 1) == 0


@dataclass(frozen=True)
class PlanOptions:
    """How a search mission is planned.

    The planner minimises the mission time T subject to the residual risk
    E_w[exp(-exposure)] <= R on fresh samples: a sequence of fixed-time solves
    (min risk at T) on ``n_samples`` samples of the mine position and a time grid of
    finite elements, each plan validated on ``validation_factor[0]`` x as many fresh
    samples and ``validation_factor[1]`` x as many time points (``docs/planner.md``).

    User-facing options come first; the advanced ones (the time search, the meeting
    rounds, the solver) after them. Every value is checked here; a bad one raises
    :class:`~infmcm.errors.ModelError` naming the option and what to give instead.
    ``replace(**changes)`` returns a checked copy; ``to_dict()`` JSON-able values.
    """

    # ---------------------------------------------------------------- user-facing
    n_samples: int = _opt(512, "samples of the mine position in each optimisation")
    seed: int = _opt(0, "seed of the sample rule (the validations' seeds follow from it)")
    rule: str = _opt("sobol", "sample rule of the optimisation: " + ", ".join(RULES)
                     + " (lattice: n_samples a power of two)")
    n_elements: int | None = _opt(None, "a fixed number of finite elements of the time grid; "
                                  "none: the grid follows the mission time (element_s)",
                                  flag=_none_or(int))
    element_s: float = _opt(40.0, "without n_elements: the longest finite element, seconds; "
                            f"a solve at mission time T gets max({MIN_ELEMENTS}, ceil(T / element_s))")
    validate: bool = _opt(True, "validate each plan on fresh samples and a finer, re-simulated time grid")
    meet: str | None = _opt("tighten", "how a plan that misses the risk on fresh samples is "
                            "re-planned: tighten (a lower in-sample target), relax (a larger "
                            "optimisation area) or none", flag=_none_or(str))
    # ---------------------------------------------------------------- advanced
    strategy: str = _opt("shorten", "the minimum-time search: shorten (cut a plan where its "
                         "risk is met, re-optimise) or time_search (a root search on T)", "advanced")
    max_iterations: int = _opt(6000, "the planning's budget: IPOPT iterations of all the fixed-time "
                               "solves of one mission's planning (each stage of a continuation its "
                               "own); no solve starts past it, and a search it stops is 'feasible', "
                               "not 'optimal'", "advanced")
    max_steps: int | None = _opt(None, "fixed-time solves per pass at most (none: until the time "
                                 "search brackets the minimum or the budget runs out)", "advanced",
                                 flag=_none_or(int))
    risk_band: float = _opt(0.03, "cuts aim at (1 - risk_band / 2) x the asked risk; time_search "
                            "stops inside [(1 - risk_band) R, R]", "advanced")
    time_tol: float = _opt(0.01, "the time search has converged when the shortest mission time "
                           "meeting the risk and the longest found to miss it are within this "
                           "fraction of the first", "advanced")
    fair_share: float = _opt(0.5, "a plan is 'optimal' only if every vehicle finds at least this "
                             "fraction of an equal share (1 / vehicles) of the detections", "advanced")
    reseat: float | None = _opt(0.75, "when the plan leaves a vehicle under this fraction of an "
                                "equal share of the detections, plan again from it with that "
                                "vehicle flying the busiest vehicle's track from its own start, and "
                                "keep that plan when it is better; none: never", "advanced",
                                flag=_none_or(float))
    start_time_s: float | None = _opt(None, "the first solve's mission time, seconds (none: "
                                      "0.95 x the flat-floor sweep-width time)", "advanced",
                                      flag=_none_or(float))
    retarget: float | None = _opt(0.5, "plans from this fraction of the asked in-sample risk up "
                                  "are validated within a pass and accepted on fresh samples; none: "
                                  "judged in sample, validated at the pass's end", "advanced",
                                  flag=_none_or(float))
    abandon: tuple | None = _opt((40, 3.0), "K,F: stop a cut plan's re-optimisation once, after K "
                                 "IPOPT iterations, its in-sample risk is above F x the asked "
                                 "risk; none: never", "advanced", flag=_none_or(_pair(int, float)))
    meet_rounds: int = _opt(3, "meeting rounds after the first pass at most", "advanced")
    relax_step: float = _opt(0.05, "meet relax: the area grows by this fraction a round", "advanced")
    meet_max_samples: int | None = _opt(None, "meet tighten: the most samples a round may "
                                        "double to (none: 4 x n_samples)", "advanced",
                                        flag=_none_or(int))
    validation_factor: tuple = _opt((20, 5), "S,P: a validation's fresh samples and time points "
                                    "as multiples of the optimisation's", "advanced",
                                    flag=_pair(int, int))
    ipopt: dict = _opt({}, "IPOPT options added to those of every fixed-time solve "
                       "(key=value,key=value)", "advanced", flag=_ipopt_dict)
    warm_ipopt: dict = _opt(dict(WARM_IPOPT_OPTIONS), "IPOPT options added for the solves that "
                            "start from an accepted plan cut at their mission time, in place of "
                            "the default mu_strategy=monotone,mu_init=1e-4 (key=value,...)",
                            "advanced", flag=_ipopt_dict)
    measure_form: str = _opt("kernel", "how the risk measure is transcribed: "
                             + ", ".join(MEASURE_FORMS) + " (infmcm.solve.solve's measure_form)",
                             "advanced")
    blas_threads: int | None = _opt(1, "BLAS threads while IPOPT runs (none: leave them)",
                                    "advanced", flag=_none_or(int))
    solve_time_limit: float | None = _opt(None, "wall-clock limit of each IPOPT solve, seconds "
                                          "(none: no limit)", "advanced", flag=_none_or(float))
    spiral_turn: int = _opt(1, "the starting spiral's sense of turning: 1 anticlockwise, -1 "
                            "clockwise (a start variant for multi-start)", "advanced")
    spiral_phase_rad: float = _opt(0.0, "the starting spiral rotated by this angle about each "
                                   "vehicle's start, radians (a start variant for multi-start)",
                                   "advanced")
    start: str = _opt("auto", "what a fixed-time solve without a plan starts from: spiral (an "
                      "interleaved spiral from each vehicle's start), split (the area split into "
                      "equal parts, one a vehicle, each reached and covered by lanes) or auto "
                      "(the spiral where the vehicles start inside the area at one point with "
                      "headings spread evenly and their spirals fit the area, else split)",
                      "advanced")

    def __post_init__(self):
        def bad(name, fix):
            raise ModelError(f"PlanOptions.{name} = {getattr(self, name)!r}: {fix}")

        def whole(name, least, allow_none=False):
            v = getattr(self, name)
            if v is None and allow_none:
                return
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= least):
                bad(name, f"give a whole number >= {least}" + (", or None" if allow_none else ""))

        def number(name, ok, fix, allow_none=False):
            v = getattr(self, name)
            if v is None and allow_none:
                return
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and ok(v)):
                bad(name, fix)

        whole("n_samples", 1)
        whole("seed", 0)
        if self.rule not in RULES:
            bad("rule", f"choose one of {', '.join(map(repr, RULES))}")
        if self.rule == "lattice" and not _power_of_two(self.n_samples):
            raise ModelError(f"PlanOptions: the lattice rule needs n_samples a power of two, got "
                             f"{self.n_samples}; give e.g. {1 << max(0, self.n_samples.bit_length() - 1)}")
        whole("n_elements", 1, allow_none=True)
        number("element_s", lambda v: v > 0, "give the longest element in seconds, e.g. 40")
        if not isinstance(self.validate, bool):
            bad("validate", "give True or False")
        if self.meet not in MEET:
            bad("meet", f"choose one of {', '.join(map(repr, MEET))}")
        if self.strategy not in STRATEGIES:
            bad("strategy", f"choose one of {', '.join(map(repr, STRATEGIES))}")
        whole("max_iterations", 1)
        whole("max_steps", 1, allow_none=True)
        number("fair_share", lambda v: 0 <= v <= 1, "give a fraction of an equal share in [0, 1], e.g. 0.5")
        number("reseat", lambda v: 0 < v <= 1, "give a fraction of an equal share in (0, 1], e.g. "
               "0.75, or None", allow_none=True)
        number("risk_band", lambda v: 0 < v < 1, "give a fraction in (0, 1), e.g. 0.03")
        number("time_tol", lambda v: 0 < v < 1, "give a fraction in (0, 1), e.g. 0.01")
        number("start_time_s", lambda v: v > 0, "give seconds > 0, or None", allow_none=True)
        number("retarget", lambda v: 0 < v <= 1, "give a fraction of the asked risk in (0, 1], "
               "e.g. 0.5, or None", allow_none=True)
        if self.abandon is not None:
            try:
                k, f = self.abandon
                ok = (isinstance(k, int) and not isinstance(k, bool) and k >= 1
                      and isinstance(f, (int, float)) and f > 1)
            except (TypeError, ValueError):
                ok = False
            if not ok:
                bad("abandon", "give (iterations >= 1, factor > 1), e.g. (40, 3.0), or None")
            object.__setattr__(self, "abandon", (int(k), float(f)))
        whole("meet_rounds", 0)
        number("relax_step", lambda v: 0 < v < 1, "give a fraction in (0, 1), e.g. 0.05")
        whole("meet_max_samples", 1, allow_none=True)
        try:
            s, p = self.validation_factor
            ok = all(isinstance(x, int) and not isinstance(x, bool) and x >= 1 for x in (s, p))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            bad("validation_factor", "give (samples factor >= 1, time factor >= 1), e.g. (20, 5)")
        object.__setattr__(self, "validation_factor", (int(s), int(p)))
        for name in ("ipopt", "warm_ipopt"):
            v = getattr(self, name)
            if not isinstance(v, (dict, types.MappingProxyType)) or not all(isinstance(k, str) for k in v):
                bad(name, "give a dict of IPOPT options, e.g. {'mu_strategy': 'monotone'}")
            object.__setattr__(self, name, types.MappingProxyType(dict(v)))
        if self.measure_form not in MEASURE_FORMS:
            bad("measure_form", f"choose one of {', '.join(map(repr, MEASURE_FORMS))}")
        whole("blas_threads", 1, allow_none=True)
        number("solve_time_limit", lambda v: v > 0, "give seconds > 0, or None", allow_none=True)
        if not (isinstance(self.spiral_turn, int) and not isinstance(self.spiral_turn, bool)
                and self.spiral_turn in (1, -1)):
            bad("spiral_turn", "give 1 (anticlockwise) or -1 (clockwise)")
        number("spiral_phase_rad", lambda v: True, "give an angle in radians, e.g. 1.5708")
        if not (isinstance(self.start, str) and self.start in STARTS):
            bad("start", f"choose one of {', '.join(map(repr, STARTS))}")

    # ---------------------------------------------------------------- derived
    def replace(self, **changes) -> "PlanOptions":
        """A checked copy with ``changes``; an unknown name is a ModelError listing the options."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ModelError(f"PlanOptions has no option {', '.join(map(repr, unknown))}; its options "
                             f"are {', '.join(f.name for f in dataclasses.fields(self))}")
        return dataclasses.replace(self, **changes)

    def sample_rule(self):
        """The optimisation's sample rule: ``rule`` with ``n_samples`` points and ``seed``."""
        return rule_named(self.rule, self.n_samples, seed=self.seed)

    def ipopt_options(self, from_cut=False) -> dict:
        """IPOPT's options for a fixed-time solve (``from_cut``: one started from an
        accepted plan cut at its mission time)."""
        out = {**IPOPT_OPTIONS, **self.ipopt}
        if from_cut:
            out.update(self.warm_ipopt)
        return out

    def to_dict(self) -> dict:
        """Every option as JSON-able values (tuples as lists, mappings as dicts)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, types.MappingProxyType):
                v = dict(v)
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out


def fields_by_group():
    """(user-facing fields, advanced fields) of :class:`PlanOptions`, in declaration order."""
    fs = dataclasses.fields(PlanOptions)
    return ([f for f in fs if f.metadata["group"] == "user"],
            [f for f in fs if f.metadata["group"] == "advanced"])


def _reader(f):
    """How the command line reads field ``f``'s text."""
    if f.metadata.get("flag") is not None:
        return f.metadata["flag"]
    default = f.default
    return type(default) if default is not dataclasses.MISSING else str


def add_arguments(parser):
    """Add one ``--name`` flag per option to ``parser`` (argparse), in two groups; a
    boolean option ``x`` that defaults to True gets ``--no-x``. Every flag defaults to
    None (not given), so :func:`from_arguments` changes only what was given."""
    user, advanced = fields_by_group()
    for title, group in (("planner options", user), ("advanced planner options", advanced)):
        g = parser.add_argument_group(title)
        for f in group:
            flag = "--" + f.name.replace("_", "-")
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            shown = "none" if default is None else (",".join(map(str, default)) if isinstance(default, tuple)
                                                     else default)
            if isinstance(default, bool):
                g.add_argument("--no-" + f.name.replace("_", "-"), dest=f.name, action="store_const",
                               const=not default, default=None,
                               help=f"{f.metadata['help']} (default: on; this flag turns it off)")
                continue
            g.add_argument(flag, dest=f.name, default=None, metavar=f.name.upper(),
                           help=f"{f.metadata['help']} (default: {shown})")


def from_arguments(args, base=None) -> PlanOptions:
    """The :class:`PlanOptions` of parsed ``args`` (flags added by :func:`add_arguments`):
    ``base`` (default PlanOptions()) with every given flag read and checked. A value that
    does not read raises ModelError naming the flag."""
    base = PlanOptions() if base is None else base
    changes = {}
    for f in dataclasses.fields(PlanOptions):
        text = getattr(args, f.name, None)
        if text is None:
            continue
        if isinstance(text, bool):
            changes[f.name] = text
            continue
        try:
            changes[f.name] = _reader(f)(text)
        except (TypeError, ValueError) as err:
            raise ModelError(f"--{f.name.replace('_', '-')} {text}: {err}; "
                             f"expected {f.metadata['help']}") from None
    try:
        return base.replace(**changes)
    except ModelError as err:  # named by its flag: the command line's user gave that
        text = str(err)
        for name in changes:
            text = text.replace(f"PlanOptions.{name} =", f"--{name.replace('_', '-')}")
        raise ModelError(text) from None


__all__ = ["IPOPT_OPTIONS", "MEET", "MIN_ELEMENTS", "PlanOptions", "STARTS", "STRATEGIES", "add_arguments",
           "fields_by_group", "from_arguments"]
