"""The structured path of :func:`infmcm.solve.solve`: template, blocks, interior point, Results."""

from __future__ import annotations

import time as _time

import numpy as np

from ..dsl.parameters import Parameter
from ..dsl.variables import InfiniteVar, Var
from ..errors import ModelError
from ..status import SolveStatus
from ..transcribe.pipeline import sample_rules
from ..transcribe.numpy_eval import Grid, deriv_key
from .blocks import SampleBlocks
from .ipm import check_options, solve_ipm
from .template import build_template

_STATUS = {
    "optimal": SolveStatus.OPTIMAL,
    "max_iter": SolveStatus.ITERATION_LIMIT,
    "restoration needed": SolveStatus.RESTORATION_FAILED,
    "user stop": SolveStatus.USER_STOP,
    "error": SolveStatus.ERROR,
}


def prepare(model, time, samples, measure_form, options):
    """Template and blocks for ``model``, or a ModelError saying why the structure is not
    there (a sample's equations not as many as its variables, measure kernels, options
    only IPOPT takes)."""
    opts = check_options(options)
    rp = model.random_parameters[0]
    rules = sample_rules(model, samples)
    if rp not in rules:
        raise ModelError(f"random parameter '{rp.label}' has no sample rule; pass samples=MonteCarlo(n)")
    t0 = _time.perf_counter()
    points = rules[rp].samples(rp.distribution)
    tr, rp, rv, steps = build_template(model, time, measure_form)
    t1 = _time.perf_counter()
    blocks = SampleBlocks(tr, rp, rv, points.points, threads=int(opts["sample_threads"]))
    seconds = {"transcribe": t1 - t0, **{f"transcribe.{k}": v for k, v in steps.items()},
               "structured.setup": _time.perf_counter() - t1}
    return tr, rp, points, blocks, opts, seconds, rules[rp]


def select(model, linear_solver, time, samples, measure_form, warm_start, options):
    """The prepared structured solve, or None for the default path: ``linear_solver``
    "auto" takes the structured path where the structure is there, "structured" insists
    (a ModelError saying why not), "default" never takes it."""
    from . import LINEAR_SOLVERS
    from .template import structure_problem

    if linear_solver not in LINEAR_SOLVERS:
        raise ModelError(f"linear_solver = {linear_solver!r}: choose 'auto' (the structured path where the "
                         "samples are coupled only through shared variables, else IPOPT), 'structured' or "
                         "'default' (IPOPT with MUMPS on the whole transcription)")
    if linear_solver == "default":
        return None
    model.validate()
    why = structure_problem(model, samples, warm_start)
    if why is None:
        try:
            return prepare(model, time, samples, measure_form, options)
        except ModelError as exc:
            why = str(exc)
    if linear_solver == "structured":
        raise ModelError(f"model '{model.name}': linear_solver='structured' needs samples coupled only "
                         f"through variables that do not depend on the random parameter, but {why}; "
                         "solve with linear_solver='default' (or 'auto')")
    return None


def solve_structured(prepared, callback, log):
    """Run the interior-point method on the prepared blocks (``callback(it, f, inf_pr,
    inf_du, mu)`` each iteration, False stops); the Results, with ``log`` as its log."""
    from ..results import Results

    tr, rp, points, b, opts, seconds, rule = prepared
    try:
        r = solve_ipm(b, opts, callback)
    finally:
        b.close()
    status = _STATUS[r.status]
    message = r.message
    t_res = _time.perf_counter()
    values, derivs = _values(tr, rp, b, r.u, r.Y)
    seconds.update({
        "solve": r.seconds["total"],
        "ipopt_setup": 0.0,
        "ipopt_iterations": r.seconds["total"],
        "structured.factorise": r.seconds["factorise"],
        "structured.backsolve": r.seconds["backsolve"],
        "structured.evaluate": r.seconds["evaluate"],
        "structured.factorisations": float(r.factorisations),
        "structured.sample_passes": float(r.passes),
        "structured.soft_restoration_steps": float(r.soft_steps),
        "structured.results": _time.perf_counter() - t_res,
    })
    m = tr.model
    tp = m.infinite_parameters
    points_ = {p: tr.points[p] for p in tp}
    weights = {p: tr.quad[p] for p in tp}
    points_[rp] = points.points
    weights[rp] = points.weights
    grid = Grid(tp + [rp], points_, weights, {p: tr.quad_ends[p] for p in tp})
    return Results(
        model=m, status=status, ipopt_status=f"structured: {r.status}", message=message,
        objective=r.objective, iterations=r.iterations, seconds=seconds, grid=grid,
        values=values, derivs=derivs, measures=tr.measure_forms(), options=dict(opts), log=log,
        scheme={p.name: tr.time_options[p].describe() for p in tp},
        rules={rp.name: rule.describe()},
        extra={"linear_solver": "structured", "factorisations": r.factorisations},
    )


def _values(tr, rp, b, u, Y):
    """DSL component -> value or array over all samples: the shared ones from the
    template loaded with the first sample, each sample's from the solution's arrays (a
    derivative value that left the NLP from its linear form in the states)."""
    from pyomo.repn import generate_standard_repn

    from ..results import _array_of

    m = tr.model
    values, derivs = {}, {}
    per = [v for v in m.infinite_variables if any(p is rp for p in v.parameters)]
    per_ids = {id(v) for v in per}
    dper = [d for d in m.derivatives() if any(p is rp for p in d.variable.parameters)]
    dper_ids = {id(d) for d in dper}
    b.load(u, Y, 0)
    for comp, pv in tr.vars.items():
        if isinstance(comp, Parameter):
            values[comp] = float(pv.value)
        elif isinstance(comp, Var):
            values[comp] = np.nan if pv.value is None else float(pv.value)
        elif id(comp) not in per_ids:
            values[comp] = _array_of(tr, pv, comp.parameters)
    for d in m.derivatives():
        if id(d) not in dper_ids:
            derivs[deriv_key(d)] = _array_of(tr, tr.derivs[deriv_key(d)], d.variable.parameters)
    X = np.tile(b.x_template, (b.S, 1))
    X[:, b.iu] = u
    X[:, b.iy] = Y
    for i, j in b.ixi:
        X[:, i] = b.xi[:, j]
    col = {id(v): i for i, v in enumerate(b.pvars)}

    def column(var):
        if id(var) in col:
            return X[:, col[id(var)]]
        hit = tr.eliminated.get(id(var))
        if hit is None:
            return np.full(b.S, np.nan)
        repn = generate_standard_repn(hit[1], compute_values=True)
        out = np.full(b.S, float(repn.constant))
        for v, c in zip(repn.linear_vars, repn.linear_coefs):
            if id(v) not in col:
                return np.full(b.S, np.nan)
            out += float(c) * X[:, col[id(v)]]
        return out

    def array(pv, params):
        ax = [p is rp for p in params].index(True)
        rest = [p for p in params if p is not rp]
        shape = [len(tr.support_values(p)) for p in rest]
        out = np.full(shape + [b.S], np.nan)
        for pos in np.ndindex(*shape):
            idx = [tr.support_values(p)[i] for p, i in zip(rest, pos)]
            idx.insert(ax, 0)
            key = idx[0] if len(idx) == 1 else tuple(idx)
            if key in pv:
                out[pos] = column(pv[key])
        return np.moveaxis(out, -1, ax)

    for v in per:
        values[v] = array(tr.vars[v], v.parameters)
    for d in dper:
        derivs[deriv_key(d)] = array(tr.derivs[deriv_key(d)], d.variable.parameters)
    return values, derivs
