"""The outcome of a solve: status, numbers, and tidy pandas tables.

Fields of :class:`Results`:

``status``           :class:`~infmcm.status.SolveStatus` (``success`` only when OPTIMAL)
``ipopt_status``     IPOPT's own return status name, e.g. ``Solve_Succeeded``
``message``          IPOPT's message
``objective``        objective value at the returned point
``iterations``       IPOPT iterations
``seconds``          dict: ``transcribe`` (with ``transcribe.<step>``), ``solve`` (all of
                     the cyipopt call), ``ipopt_setup`` (NL writing and set-up before the
                     first iteration), ``ipopt_iterations``; on the structured path
                     (docs/structured-solve.md) also ``structured.factorise``,
                     ``structured.backsolve``, ``structured.evaluate`` (the seconds of the
                     KKT factorisations, back-solves and function evaluations),
                     ``structured.setup``, ``structured.results``, and the counts
                     ``structured.factorisations``, ``structured.sample_passes`` and
                     ``structured.soft_restoration_steps``
``grid``             the supports: time points with quadrature weights, samples with
                     their weights (a :class:`~infmcm.transcribe.numpy_eval.Grid`)
``log``              per-iteration IPOPT log (objective, infeasibilities, mu, seconds)

Tables (pandas, long form, one row per support point):

``trajectories()``   per time point: the interval parameter, each variable over it alone
                     and its derivatives
``per_sample()``     per sample: index, weight, point components, variables over the
                     random parameter alone, and every measure that still depends on it
                     (e.g. each sample's exposure inside an expectation)
``summary()``        one row: status, objective, iterations, seconds, grid sizes, finite
                     variables
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .dsl.expressions import Expr
from .dsl.parameters import InfiniteParameter, Parameter
from .dsl.variables import InfiniteVar, Var
from .errors import ModelError
from .status import SolveStatus
from .transcribe.numpy_eval import Grid, NumpyEvaluator, deriv_key


def _array_of(tr, pyomo_var, params):
    shape = [len(tr.support_values(p)) for p in params]
    out = np.full(shape, np.nan)
    for pos in np.ndindex(*shape):
        idx = tuple(tr.support_values(p)[i] for p, i in zip(params, pos))
        try:
            v = pyomo_var[idx[0] if len(idx) == 1 else idx].value
        except KeyError:
            v = None
        out[pos] = np.nan if v is None else v
    return out


@dataclass
class Results:
    """What a solve returns; see the module docstring for the fields."""

    model: object
    status: SolveStatus
    ipopt_status: str
    message: str
    objective: float
    iterations: int
    seconds: dict
    grid: Grid
    values: dict  #: Var/Parameter -> float, InfiniteVar -> array (in its parameter order)
    derivs: dict  #: deriv key -> array
    measures: list  #: [(measure, form)]
    options: dict = field(default_factory=dict)
    log: object = None
    scheme: dict = field(default_factory=dict)  #: parameter name -> description
    rules: dict = field(default_factory=dict)  #: random parameter name -> description
    extra: dict = field(default_factory=dict)  #: user or library additions to summary()
    kernels: dict = field(default_factory=dict)  #: kernel measure text -> its inputs, in words

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_transcription(cls, tr, *, status, ipopt_status, message, iterations, seconds,
                           log, options, loaded=True):
        import pyomo.environ as pyo

        m = tr.model
        params = m.infinite_parameters + m.random_parameters
        points = {p: tr.points[p] for p in m.infinite_parameters}
        weights = {p: tr.quad[p] for p in m.infinite_parameters}
        for p in m.random_parameters:
            points[p] = tr.samples[p].points
            weights[p] = tr.samples[p].weights
        grid = Grid(params, points, weights, {p: tr.quad_ends[p] for p in m.infinite_parameters})
        values, derivs = {}, {}
        for comp, pv in tr.vars.items():
            if isinstance(comp, Parameter):
                values[comp] = float(pyo.value(pv))
            elif isinstance(comp, Var):
                values[comp] = np.nan if pv.value is None else float(pv.value)
            else:
                values[comp] = _array_of(tr, pv, comp.parameters)
        for d in m.derivatives():
            derivs[deriv_key(d)] = _array_of(tr, tr.derivs[deriv_key(d)], d.variable.parameters)
        try:
            objective = tr.objective_value() if loaded else np.nan
        except (TypeError, ValueError, ZeroDivisionError, OverflowError):
            objective = np.nan
        return cls(
            model=m,
            status=status,
            ipopt_status=ipopt_status,
            message=message,
            objective=objective,
            iterations=iterations,
            seconds=seconds,
            grid=grid,
            values=values,
            derivs=derivs,
            measures=tr.measure_forms(),
            options=dict(options),
            log=log,
            scheme={p.name: tr.time_options[p].describe() for p in m.infinite_parameters},
            rules={p.name: tr.rules[p].describe() for p in m.random_parameters},
            kernels={_measure_label(meas): kern.describe()
                     + ("; IPOPT's objective itself" if key == tr.objective_kernel else "")
                     + ("; saddle-free Hessian" if tr.kernel_hessian == "saddle_free" else "")
                     for key, (meas, _, kern) in tr.kernels.items()},
        )

    # ---------------------------------------------------------------- access
    @property
    def success(self) -> bool:
        return self.status.success

    def supports(self, p) -> np.ndarray:
        """Time points (N,) of an interval parameter, or sample points (M, d)."""
        return self.grid.points[id(p)].copy()

    def weights(self, p) -> np.ndarray:
        return self.grid.weights[id(p)].copy()

    def evaluator(self) -> NumpyEvaluator:
        return NumpyEvaluator(self.grid, self.values, self.derivs)

    def value(self, item):
        """A finite variable's number, an infinite variable's array over its supports
        (axes in its parameter order), or any expression evaluated on the solution grid
        (axes in the order of ``expr.params``)."""
        if isinstance(item, (Var, Parameter)):
            return self.values[item]  # a Parameter's value at solve time, not its current one
        if isinstance(item, InfiniteVar):
            return self.values[item].copy()
        if isinstance(item, Expr):
            ev = self.evaluator()
            out = ev.squeeze(item, ev(item))
            return float(out) if out.ndim == 0 else out
        raise ModelError(f"Results.value takes a variable or an expression, got {item!r}")

    def __infmcm_start__(self, var, missing_ok=False):
        """A start function for ``var`` (matched by name) interpolating this result."""
        match = next((v for v in self.values if getattr(v, "name", None) == var.name
                      and type(v) is type(var)), None)
        if match is None:
            if missing_ok:
                return None
            raise ModelError(f"these results have no variable named '{var.name}'")
        if isinstance(var, Var):
            return self.values[match]
        if [type(p) for p in match.parameters] != [type(p) for p in var.parameters]:
            if missing_ok:
                return None
            raise ModelError(f"'{var.name}' depends on other parameters than in these results")
        data = self.values[match]
        sup = [self.grid.points[id(p)] for p in match.parameters]

        def start(*args):
            idx = []
            arr = data
            for k, (p, a) in enumerate(zip(match.parameters, args)):
                if isinstance(p, InfiniteParameter):
                    idx.append(("interp", a))
                else:
                    d = np.sum((sup[k] - np.asarray(a)) ** 2, axis=1)
                    idx.append(("take", int(np.argmin(d))))
            # take the random axes first, then interpolate along the (single) time axis
            for k in reversed(range(len(idx))):
                kind, a = idx[k]
                if kind == "take":
                    arr = np.take(arr, a, axis=k)
            rest = [(k, a) for k, (kind, a) in enumerate(idx) if kind == "interp"]
            if len(rest) == 1:
                k = rest[0][0]
                return float(np.interp(rest[0][1], sup[k], arr))
            if not rest:
                return float(arr)
            raise ModelError("warm start over several interval parameters is not supported")

        return start

    # ---------------------------------------------------------------- tables
    def _columns_for(self, params):
        cols = {}
        ev = None
        for v, arr in self.values.items():
            if isinstance(v, InfiniteVar) and {id(p) for p in v.parameters} == {id(p) for p in params}:
                cols[v.name] = self.grid.place(v.parameters, arr)
        for d in self.model.derivatives():
            if {id(p) for p in d.variable.parameters} == {id(p) for p in params}:
                cols[str(d)] = self.grid.place(d.variable.parameters, self.derivs[deriv_key(d)])
        seen = set()
        for m, form in self.measures:
            if {id(p) for p in m.params} == {id(p) for p in params} and id(m) not in seen:
                seen.add(id(m))
                ev = ev or self.evaluator()
                label = _measure_label(m)
                cols[label] = ev(m)
        return cols

    def table(self, *params) -> pd.DataFrame:
        """Long-form table over the supports of ``params``: one row per combination."""
        if not params:
            raise ModelError("Results.table needs at least one parameter")
        shape = [self.grid.size(p) for p in self.grid.parameters]
        keep = [p for p in self.grid.parameters if any(p is q for q in params)]
        data = {}
        sizes = [self.grid.size(p) for p in keep]
        mesh = np.meshgrid(*[np.arange(n) for n in sizes], indexing="ij")
        for p, ix in zip(keep, mesh):
            pts = self.grid.points[id(p)]
            if isinstance(p, InfiniteParameter):
                data[p.name] = pts[ix.ravel()]
            else:
                data[f"{p.name}_sample"] = ix.ravel()
                data[f"{p.name}_weight"] = self.grid.weights[id(p)][ix.ravel()]
                for i in range(pts.shape[1]):
                    data[f"{p.name}[{i}]"] = pts[ix.ravel(), i]
        for name, arr in self._columns_for(keep).items():
            full = np.broadcast_to(arr, [s if any(p is q for q in keep) else 1
                                         for p, s in zip(self.grid.parameters, shape)])
            axes = tuple(i for i, p in enumerate(self.grid.parameters) if not any(p is q for q in keep))
            data[name] = np.squeeze(full, axis=axes).ravel() if axes else full.ravel()
        return pd.DataFrame(data)

    def trajectories(self) -> pd.DataFrame:
        """Per time point (the model's first interval parameter)."""
        ps = self.model.infinite_parameters
        if not ps:
            return pd.DataFrame()
        return self.table(ps[0])

    def per_sample(self) -> pd.DataFrame:
        """Per sample of the model's first random parameter."""
        ps = self.model.random_parameters
        if not ps:
            return pd.DataFrame()
        return self.table(ps[0])

    def summary(self) -> pd.DataFrame:
        row = {
            "model": self.model.name,
            "status": self.status.value,
            "ipopt_status": self.ipopt_status,
            "objective": self.objective,
            "iterations": self.iterations,
        }
        for k in ("transcribe", "ipopt_setup", "ipopt_iterations", "solve"):
            row[f"{k}_s"] = self.seconds.get(k, np.nan)
        for p in self.model.infinite_parameters:
            row[f"n_{p.name}"] = self.grid.size(p)
        for p in self.model.random_parameters:
            row[f"n_{p.name}"] = self.grid.size(p)
        for v in self.model.variables:
            row[v.name] = self.values.get(v, np.nan)
        row.update(self.extra)
        return pd.DataFrame([row])

    def measure_forms(self) -> dict:
        """{measure text: form} as the transcription chose them."""
        return {_measure_label(m): f.value for m, f in self.measures}

    # ---------------------------------------------------------------- files
    def to_csv(self, directory: str) -> dict:
        """Write trajectories.csv, samples.csv (if any), summary.csv; return the paths."""
        os.makedirs(directory, exist_ok=True)
        paths = {}
        for name, df in (("trajectories", self.trajectories()), ("samples", self.per_sample()),
                         ("summary", self.summary())):
            if df.empty:
                continue
            path = os.path.join(directory, f"{name}.csv")
            df.to_csv(path, index=False)
            paths[name] = path
        return paths

    def to_dict(self) -> dict:
        summary = self.summary().iloc[0].to_dict()
        return {
            "summary": {k: _plain(v) for k, v in summary.items()},
            "seconds": {k: float(v) for k, v in self.seconds.items()},
            "message": self.message,
            "schemes": self.scheme,
            "sample_rules": self.rules,
            "measure_forms": self.measure_forms(),
            "kernels": dict(self.kernels),
            "trajectories": self.trajectories().to_dict(orient="list"),
            "samples": self.per_sample().to_dict(orient="list"),
        }

    def to_json(self, path: str):
        with open(path, "w") as fh:
            json.dump(self.to_dict(), fh, indent=1, default=_plain)

    def __repr__(self):
        return (f"<Results '{self.model.name}': {self.status.value} ({self.ipopt_status}), "
                f"objective {self.objective:.6g}, {self.iterations} iterations>")


def _measure_label(m) -> str:
    """A measure's name, or its text: two measures over one parameter stay apart."""
    return m.name or f"{m.symbol}[{m.parameter.label}]({m.body})"


def _plain(v):
    if isinstance(v, (np.floating, float)):
        return None if not np.isfinite(v) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


__all__ = ["Results"]
