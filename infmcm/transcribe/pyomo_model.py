"""DSL model -> one Pyomo ``ConcreteModel``, in named steps.

:func:`transcribe` runs, in order:

1. :func:`build_supports`     interval parameters -> ``ContinuousSet``; random
                                parameters -> a sample index set with points, weights
2. :func:`build_variables`    ``Var``, indexed ``Var`` over the supports, mutable ``Param``
3. :func:`build_derivatives`  ``DerivativeVar`` for each derivative the model uses
4. :func:`discretise`         Pyomo.DAE's transformation per interval parameter; the grid
                                and its quadrature weights are read off the result
5. :func:`initialise`         start values (or a previous result) at every support point
6. :func:`build_measures`     each measure's form; lifted measures get auxiliary
                                variables and their defining equalities
7. :func:`build_constraints`  one Pyomo constraint per support combination
8. :func:`build_objective`
9. :func:`eliminate_derivatives_of`  each derivative value that a Pyomo.DAE equation
                                defines is substituted by that equation's linear form in
                                the states wherever it is used; the equation and the
                                value leave the NLP (``transcribe(eliminate_derivatives=False)``
                                keeps them)

Discretisation comes before the measures (InfiniteOpt.jl discretises last) because the
quadrature weights of an integral are those of the discretised grid.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
import pyomo.environ as pyo
from pyomo.dae import ContinuousSet, DerivativeVar

from ..dsl.expressions import Add, Call, Const, Div, Expr, Mul, Neg, Pow, walk
from ..dsl.measures import Integral, Measure, MeasureForm
from ..dsl.model import InfiniteModel
from ..dsl.parameters import InfiniteParameter, Parameter, RandomComponent, RandomParameter
from ..dsl.variables import Deriv, InfiniteVar, PointEval, Var
from ..errors import ModelError, TranscriptionError
from ..sampling import SampleRule
from . import kernels, quadrature
from .measures import FormPlanner
from .options import Collocation, FiniteDifference


#: the choices of ``transcribe(kernel_states=...)``
KERNEL_STATES = ("integrated", "driven", "inputs")


@dataclass
class Transcription:
    """The Pyomo model and the maps from DSL components to its parts."""

    model: InfiniteModel
    pyomo: pyo.ConcreteModel
    time_options: dict = field(default_factory=dict)  #: InfiniteParameter -> scheme option
    rules: dict = field(default_factory=dict)  #: RandomParameter -> SampleRule
    sets: dict = field(default_factory=dict)  #: parameter -> Pyomo set
    grid: dict = field(default_factory=dict)  #: InfiniteParameter -> sorted points (Pyomo's)
    points: dict = field(default_factory=dict)  #: InfiniteParameter -> exact positions of grid
    quad: dict = field(default_factory=dict)  #: InfiniteParameter -> quadrature weights
    quad_ends: dict = field(default_factory=dict)  #: InfiniteParameter -> trapezoid on element ends
    elements: dict = field(default_factory=dict)  #: InfiniteParameter -> element boundaries
    #: "integrated": measure kernels form the states the scheme integrates explicitly from
    #: the others (kernels.IntegratedStatesKernel); "driven": also the states of linear
    #: ODEs from their controls (kernels.DrivenStatesKernel); "inputs": every state an input
    kernel_states: str = "integrated"
    #: the Hessian each measure kernel hands IPOPT: "exact", or "saddle_free" (its
    #: eigenvalues' absolute values, kernels.saddle_free)
    kernel_hessian: str = "exact"
    samples: dict = field(default_factory=dict)  #: RandomParameter -> Samples
    vars: dict = field(default_factory=dict)  #: Var / InfiniteVar / Parameter -> Pyomo
    derivs: dict = field(default_factory=dict)  #: (var, wrt) key -> DerivativeVar
    lifted: dict = field(default_factory=dict)  #: id(measure) -> (measure, aux var)
    kernels: dict = field(default_factory=dict)  #: id(measure) -> (measure, output var, kernel)
    forms: dict = field(default_factory=dict)  #: id(measure) -> (measure, MeasureForm)
    constraints: dict = field(default_factory=dict)  #: Constraint -> Pyomo constraint
    #: id of the kernel measure that is the whole objective and IPOPT's objective itself
    #: (:func:`build_measures`), or None: the objective is then a Pyomo objective
    objective_kernel: int | None = None
    #: id(derivative value) -> (its Pyomo var, the linear expression in the states that
    #: replaced it, its deactivated discretisation equation) (:func:`eliminate_derivatives_of`)
    eliminated: dict = field(default_factory=dict)
    #: (equations, variables) of the states measure kernels form inside themselves that
    #: left the NLP (:func:`drop_formed_states`): the equations deactivated during the
    #: solve, the variables set from them after it (:meth:`refresh_formed_states`)
    formed: tuple = ((), ())
    seconds: dict = field(default_factory=dict)  #: step name -> seconds
    _positions: dict = field(default_factory=dict)  #: InfiniteParameter -> {grid point: exact}

    # --------------------------------------------------------------- helpers
    def integral_weights(self, integ):
        """The quadrature weights of the Integral ``integ`` on its parameter's grid."""
        p = integ.parameter
        return self.quad_ends[p] if integ.nodes == "ends" else self.quad[p]

    def cumulative_matrix(self, p):
        """The time scheme's integration map on ``p``'s grid
        (:func:`quadrature.cumulative_matrix`), or None where it has none."""
        return quadrature.cumulative_matrix(self.points[p], self.elements[p], self.time_options[p])

    def support_values(self, p):
        """The support values of ``p``: grid points, or sample indices."""
        if isinstance(p, InfiniteParameter):
            return self.grid[p]
        return list(range(self.samples[p].n))

    def index_tuples(self, params):
        """All support combinations of ``params`` (a list of tuples)."""
        combos = [()]
        for p in params:
            vals = self.support_values(p)
            combos = [c + (v,) for c in combos for v in vals]
        return combos

    def position(self, p: InfiniteParameter, key) -> float:
        """The exact position of the grid point ``key`` (Pyomo stores it rounded)."""
        return self._positions[p][key]

    def snap(self, p: InfiniteParameter, value: float) -> float:
        pts = np.asarray(self.grid[p])
        i = int(np.argmin(np.abs(pts - value)))
        if abs(pts[i] - value) > 1e-9 * (p.domain.ub - p.domain.lb):
            raise TranscriptionError(
                f"{p.label} = {value} is not a point of the transcription grid; declare it "
                f"with InfiniteParameter(..., supports=[{value}])"
            )
        return self.grid[p][i]

    def measure_forms(self):
        """[(measure, form)] for every measure in the model."""
        return list(self.forms.values())

    def refresh_kernel_values(self):
        """Set the variable of an objective kernel (no equation holds it) to R at its
        inputs' current values (after a solve has loaded them)."""
        if self.objective_kernel is None:
            return
        _, out, kernel = self.kernels[self.objective_kernel]
        v = np.array([np.nan if x.value is None else float(x.value)
                      for x in out.parent_block().inputs.values()])
        out.set_value(float(kernel.value(v)) if np.all(np.isfinite(v)) else None, skip_validation=True)

    def refresh_formed_states(self):
        """Set the values of the formed states that left the NLP (:func:`drop_formed_states`)
        by solving their equations, linear in them, at the other variables' current
        values, and activate the equations again."""
        cons, dvars = self.formed
        if not cons:
            return
        got = _formed_system(cons, dvars)
        if got is not None:  # else a value is missing: the states keep theirs
            for v, x in zip(dvars, np.linalg.solve(*got)):
                v.set_value(float(x), skip_validation=True)
        for con in cons:
            con.activate()

    def refresh_derivative_values(self):
        """Set each eliminated derivative value to its expression at the states' current
        values (after a solve has loaded them), so that results and warm starts read the
        derivatives the discretisation gives."""
        for var, expr, _ in self.eliminated.values():
            val = pyo.value(expr, exception=False)
            var.set_value(None if val is None else float(val), skip_validation=True)

    def objective_value(self):
        """The objective at the Pyomo model's current values (nan where undefined)."""
        if self.objective_kernel is not None:
            out = self.kernels[self.objective_kernel][1]
            return np.nan if out.value is None else float(out.value)
        obj = next(self.pyomo.component_data_objects(pyo.Objective, active=True))
        return float(pyo.value(obj, exception=False))


def _pyomo_name(pm, name):
    base = name.replace("[", "_").replace("]", "").replace(",", "_")
    out = base
    while hasattr(pm, out):
        out += "_"
    return out


def _key(p):
    return id(p)


def _deriv_key(d: Deriv):
    return (id(d.variable), tuple(id(p) for p in d.wrt))


# ====================================================================== steps
def build_supports(t: Transcription):
    pm = t.pyomo
    extra = {}
    for pe in t.model.point_evaluations():
        for p, v in pe.point.items():
            extra.setdefault(id(p), set()).add(v)
    for p in t.model.infinite_parameters:
        pts = {p.domain.lb, p.domain.ub, *p.supports, *extra.get(id(p), ())}
        cset = ContinuousSet(initialize=sorted(pts), bounds=(p.domain.lb, p.domain.ub))
        pm.add_component(_pyomo_name(pm, p.name), cset)
        t.sets[p] = cset
    for p in t.model.random_parameters:
        rule = t.rules.get(p)
        if rule is None:
            raise TranscriptionError(
                f"random parameter '{p.label}' has no sample rule; pass samples=MonteCarlo(n) "
                f"or samples={{m.{p.label}: ...}} to solve()"
            )
        s = rule.samples(p.distribution)
        t.samples[p] = s
        idx = pyo.RangeSet(0, s.n - 1)
        pm.add_component(_pyomo_name(pm, p.name + "_samples"), idx)
        t.sets[p] = idx


def build_variables(t: Transcription):
    pm = t.pyomo
    for v in t.model.variables:
        lb, ub = v.bounds
        pv = pyo.Var(bounds=(lb, ub))
        pm.add_component(_pyomo_name(pm, v.name), pv)
        t.vars[v] = pv
    for v in t.model.infinite_variables:
        lb, ub = v.bounds
        pv = pyo.Var(*[t.sets[p] for p in v.parameters], bounds=(lb, ub))
        pm.add_component(_pyomo_name(pm, v.name), pv)
        t.vars[v] = pv
    for p in t.model.parameters:
        pp = pyo.Param(initialize=p.value, mutable=True)
        pm.add_component(_pyomo_name(pm, p.name), pp)
        t.vars[p] = pp


def build_derivatives(t: Transcription):
    pm = t.pyomo
    for d in t.model.derivatives():
        key = _deriv_key(d)
        if key in t.derivs:
            continue
        var = d.variable
        if len(d.wrt) > 1 and any(isinstance(t.time_options[p], Collocation) for p in d.wrt):
            raise TranscriptionError(
                f"'{d}': derivatives of order 2 or mixed derivatives are not transcribed "
                "correctly by Pyomo.DAE's collocation; write the model as a first-order "
                f"system (a new InfiniteVar v with deriv({var.label}, ...) == v)"
            )
        wrt = tuple(t.sets[p] for p in d.wrt)
        dv = DerivativeVar(t.vars[var], wrt=wrt if len(wrt) > 1 else wrt[0])
        name = "d" + var.name + "_d" + "".join(p.name for p in d.wrt)
        pm.add_component(_pyomo_name(pm, name), dv)
        t.derivs[key] = dv


def discretise(t: Transcription):
    for p in t.model.infinite_parameters:
        opt = t.time_options[p]
        cset = t.sets[p]
        transformation = pyo.TransformationFactory(opt.pyomo_transformation)
        transformation.apply_to(t.pyomo, wrt=cset, **opt.pyomo_arguments())
        if isinstance(opt, Collocation) and opt.ncp > 1:
            for v in t.model.infinite_variables:
                if v.piecewise == "constant" and any(q is p for q in v.parameters):
                    transformation.reduce_collocation_points(
                        t.pyomo, var=t.vars[v], ncp=1, contset=cset
                    )
        pts = list(cset.ordered_data())
        elements = cset.get_finite_elements()
        exact = quadrature.scheme_points(
            pts, elements, cset.get_discretization_info().get("tau_points")
        )
        t.grid[p] = pts
        t.points[p] = exact
        t._positions[p] = dict(zip(pts, exact.tolist()))
        t.quad[p] = quadrature.weights(exact, elements, opt)
        t.quad_ends[p] = quadrature.end_weights(exact, elements)
        t.elements[p] = list(elements)


def eliminate_derivatives_of(t: Transcription):
    """Take the derivative values out of the NLP: Pyomo.DAE's discretisation equation
    at a point, dv[i] = (a linear form in the state's values), defines dv[i]; that form
    replaces dv[i] in every other active constraint and in the objective, and the
    equation is deactivated, so IPOPT sees neither. The discretised problem is the same;
    its KKT system loses a row and a column per value (on the paper's case 1, 1305
    variables and 1232 equations become 729 and 656). A value with bounds, fixed, a
    grey-box input, or at a point without an equation (the first point of collocation
    and backward schemes) stays a variable. After a solve,
    :meth:`Transcription.refresh_derivative_values` gives the values back."""
    from pyomo.core.expr.visitor import identify_variables, replace_expressions
    from pyomo.repn import generate_standard_repn

    pm = t.pyomo
    held = _grey_box_inputs(pm)
    sub = {}
    for dv in t.derivs.values():
        disc = pm.component(dv.local_name + "_disc_eq")
        if disc is None:
            continue
        for idx in disc:
            con, var = disc[idx], dv[idx]
            if (not con.active or not con.equality or var.fixed or var.has_lb() or var.has_ub()
                    or id(var) in held):
                continue
            repn = generate_standard_repn(con.body, compute_values=True)
            if not repn.is_linear():
                continue
            terms = [(v, c) for v, c in zip(repn.linear_vars, repn.linear_coefs)]
            mine = [c for v, c in terms if v is var]
            if len(mine) != 1 or mine[0] == 0 or any(id(v) in sub for v, _ in terms):
                continue
            rest = [(v, c) for v, c in terms if v is not var]
            expr = (pyo.value(con.upper) - repn.constant - sum(c * v for v, c in rest)) / mine[0]
            sub[id(var)] = expr
            t.eliminated[id(var)] = (var, expr, con)
    if not sub:
        return
    discs = {id(con) for _, _, con in t.eliminated.values()}
    for con in list(pm.component_data_objects(pyo.Constraint, active=True, descend_into=True)):
        if id(con) in discs or not any(id(v) in sub for v in identify_variables(con.body)):
            continue
        body = replace_expressions(con.body, sub, remove_named_expressions=False)
        if con.equality:
            con.set_value(body == pyo.value(con.upper))
        else:
            con.set_value((con.lower, body, con.upper))
    for obj in pm.component_data_objects(pyo.Objective, active=True, descend_into=True):
        if any(id(v) in sub for v in identify_variables(obj.expr)):
            obj.set_value(replace_expressions(obj.expr, sub, remove_named_expressions=False))
    for _, _, con in t.eliminated.values():
        con.deactivate()


def _grey_box_inputs(pm):
    """ids of the variables that a grey-box block of ``pm`` takes as inputs."""
    from pyomo.contrib.pynumero.interfaces.external_grey_box import ExternalGreyBoxBlock

    return {id(v) for blk in pm.component_data_objects(ExternalGreyBoxBlock, descend_into=True)
            for v in blk.inputs.values()}


def _formed_system(cons, dvars):
    """(A, b) with A dvars = b the equations ``cons`` at the other variables' current
    values, or None where one is not linear in ``dvars`` or a value is missing."""
    from pyomo.core.expr.visitor import identify_variables
    from pyomo.repn import generate_standard_repn

    index = {id(v): j for j, v in enumerate(dvars)}
    others = {id(v): v for con in cons for v in identify_variables(con.body, include_fixed=False)
              if id(v) not in index}
    if any(v.value is None for v in others.values()):
        return None
    for v in others.values():
        v.fix()
    try:
        A, b = np.zeros((len(cons), len(dvars))), np.zeros(len(cons))
        for i, con in enumerate(cons):
            repn = generate_standard_repn(con.body, compute_values=True)
            if not repn.is_linear():
                return None
            for v, c in zip(repn.linear_vars, repn.linear_coefs):
                A[i, index[id(v)]] += c
            b[i] = pyo.value(con.upper) - repn.constant
    finally:
        for v in others.values():
            v.unfix()
    return A, b


def drop_formed_states(t: Transcription):
    """Take out of the NLP the states that measure kernels form inside themselves and
    nothing else uses: an :class:`~infmcm.transcribe.kernels.IntegratedStatesKernel`
    integrates such a state (a vehicle's x and y from its heading) by the time scheme
    from its other inputs, so the state's variables after its first point, held by its
    own discretised ODE alone (no bound, no objective, no grey-box input, no other
    equation), decide nothing the kernel reads. Their equations are deactivated for the
    solve (on the paper's case 1: 250 of 566 equations, the only nonlinear ones, and 250
    of 629 variables) and the values are solved from them afterwards
    (:meth:`Transcription.refresh_formed_states`), so the results hold the same discrete
    solution. Taken out only when those equations are as many as those variables,
    linear in them, and determine them (a nonsingular system)."""
    from pyomo.core.expr.visitor import identify_variables

    formed = []
    for _, _, kern in t.kernels.values():
        base = kern.base if isinstance(kern, kernels.DrivenStatesKernel) else kern
        if isinstance(base, kernels.IntegratedStatesKernel):
            formed += [base.inner.z[k] for k in base.elim]
    if not formed:
        return
    pm = t.pyomo
    held = _grey_box_inputs(pm)
    held |= {id(v) for obj in pm.component_data_objects(pyo.Objective, active=True, descend_into=True)
             for v in identify_variables(obj.expr)}
    cand = {}
    for s in formed:
        pvars = [t.vars[s]] + [dv for key, dv in t.derivs.items() if key[0] == id(s)]
        for pv in pvars:
            for v in pv.values():
                if not (id(v) in held or v.fixed or v.has_lb() or v.has_ub()):
                    cand[id(v)] = v
    cons, used = [], {}
    for con in pm.component_data_objects(pyo.Constraint, active=True, descend_into=True):
        mine = [v for v in identify_variables(con.body, include_fixed=False) if id(v) in cand]
        if mine:
            cons.append(con)
            used.update((id(v), v) for v in mine)
    dvars = list(used.values())
    if not cons or len(cons) != len(dvars) or not all(con.equality for con in cons):
        return
    got = _formed_system(cons, dvars)
    if got is None or not np.linalg.cond(got[0]) < 1e12:
        return
    for con in cons:
        con.deactivate()
    t.formed = (tuple(cons), tuple(dvars))


def scheme_grid(option, bounds=(0.0, 1.0)):
    """The grid Pyomo.DAE makes of ``bounds`` under ``option``, as :func:`discretise`
    reads it: (the points as Pyomo stores them, their exact positions in the scheme,
    the element ends), from the transformation applied to a model holding only the
    interval."""
    m = pyo.ConcreteModel()
    m.t = ContinuousSet(bounds=bounds)
    pyo.TransformationFactory(option.pyomo_transformation).apply_to(m, wrt=m.t, **option.pyomo_arguments())
    pts = list(m.t.ordered_data())
    elements = m.t.get_finite_elements()
    exact = quadrature.scheme_points(pts, elements, m.t.get_discretization_info().get("tau_points"))
    return np.asarray(pts, dtype=float), exact, np.asarray(elements, dtype=float)


def _start_function(start, var):
    if start is None:
        return None
    if hasattr(start, "__infmcm_start__"):
        return start.__infmcm_start__(var)
    return start


def initialise(t: Transcription, warm_start=None):
    """Set every variable's value from its start (or from ``warm_start`` results)."""
    for v, pv in t.vars.items():
        if isinstance(v, Parameter):
            continue
        start = v.start
        if warm_start is not None:
            f = warm_start.__infmcm_start__(v, missing_ok=True)
            if f is not None:
                start = f
        start = _start_function(start, v)
        if start is None:
            continue
        lb, ub = v.bounds
        if isinstance(v, Var):
            val = start() if callable(start) else start
            pv.set_value(_clip_start(v, val, lb, ub), skip_validation=True)
            continue
        for idx in pv:
            tup = idx if isinstance(idx, tuple) else (idx,)
            if callable(start):
                args = [
                    a if isinstance(p, InfiniteParameter) else t.samples[p].points[a]
                    for p, a in zip(v.parameters, tup)
                ]
                val = start(*args)
            else:
                val = start
            pv[idx].set_value(_clip_start(v, val, lb, ub), skip_validation=True)
    _initialise_derivatives(t)


def _clip_start(v, val, lb, ub):
    val = float(val)
    if not np.isfinite(val):
        raise ModelError(f"start value of '{v.label}' is {val}; starts must be finite")
    # A start outside the bounds is moved inside by IPOPT anyway (bound_push); doing it
    # here keeps lifted measures, computed from the starts, consistent with what IPOPT sees.
    if lb is not None and val < lb:
        val = lb
    if ub is not None and val > ub:
        val = ub
    return val


def _initialise_derivatives(t: Transcription):
    """Derivatives start where Pyomo.DAE's discretisation equations put them.

    Each discretisation equation is linear in one derivative value (coefficient c): with
    the states at their starts, that value is solved for exactly, so the starting point
    satisfies every discretisation equation.
    """
    pm = t.pyomo
    for dv in t.derivs.values():
        disc = pm.component(dv.local_name + "_disc_eq")
        if disc is None:
            continue
        for idx in disc:
            con = disc[idx]
            var = dv[idx]
            saved = var.value
            var.set_value(0.0, skip_validation=True)
            b0 = pyo.value(con.body, exception=False)
            var.set_value(1.0, skip_validation=True)
            b1 = pyo.value(con.body, exception=False)
            target = pyo.value(con.upper) if con.upper is not None else 0.0
            if b0 is None or b1 is None or b1 == b0:
                var.set_value(saved, skip_validation=True)
                continue
            var.set_value((target - b0) / (b1 - b0), skip_validation=True)
        # Points without a discretisation equation (the first point of backward and
        # collocation schemes) take their neighbour's value.
        last = None
        for idx in sorted(dv, key=lambda i: i if isinstance(i, tuple) else (i,)):
            if dv[idx].value is None and last is not None:
                dv[idx].set_value(last, skip_validation=True)
            last = dv[idx].value
        for idx in sorted(dv, key=lambda i: i if isinstance(i, tuple) else (i,), reverse=True):
            if dv[idx].value is None and last is not None:
                dv[idx].set_value(last, skip_validation=True)
            last = dv[idx].value


class PyomoWriter:
    """Turns DSL expressions into Pyomo expressions at given support values."""

    def __init__(self, t: Transcription):
        self.t = t
        self.cache = {}
        self.ext = {}

    def function(self, name):
        pm = self.t.pyomo
        simple = {
            "exp": pyo.exp, "log": pyo.log, "log10": pyo.log10, "sqrt": pyo.sqrt,
            "sin": pyo.sin, "cos": pyo.cos, "tan": pyo.tan, "atan": pyo.atan,
            "tanh": pyo.tanh,
        }
        if name in simple:
            return simple[name]
        if name == "sigmoid":
            # 1/(1+e^-x) == (1 + tanh(x/2))/2 exactly, without overflow for large |x|.
            return lambda x: 0.5 + 0.5 * pyo.tanh(0.5 * x)
        if name in ("atan2", "erf", "normal_cdf"):
            if name not in self.ext:
                from ..native import FUNCTIONS, library_path

                ef = pyo.ExternalFunction(library=library_path(), function=FUNCTIONS[name])
                pm.add_component(_pyomo_name(pm, "ext_" + name), ef)
                self.ext[name] = ef
            return self.ext[name]
        raise TranscriptionError(f"function '{name}' has no Pyomo form")

    def expr(self, node: Expr, env: dict):
        key = (id(node), tuple(env.get(id(p)) for p in node.params))
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        out = self._expr(node, env)
        self.cache[key] = out
        return out

    def _expr(self, node, env):
        t = self.t
        if isinstance(node, Const):
            return node.value
        if isinstance(node, Add):
            return pyo.quicksum((self.expr(c, env) for c in node.terms))
        if isinstance(node, Mul):
            return self.expr(node.left, env) * self.expr(node.right, env)
        if isinstance(node, Div):
            return self.expr(node.left, env) / self.expr(node.right, env)
        if isinstance(node, Pow):
            return self.expr(node.left, env) ** self.expr(node.right, env)
        if isinstance(node, Neg):
            return -self.expr(node.arg, env)
        if isinstance(node, Call):
            return self.function(node.function.name)(*(self.expr(a, env) for a in node.args))
        if isinstance(node, InfiniteParameter):
            return t.position(node, env[id(node)])
        if isinstance(node, RandomComponent):
            return float(t.samples[node.parameter].points[env[id(node.parameter)], node.index])
        if isinstance(node, RandomParameter):
            if node.dim != 1:
                raise TranscriptionError(
                    f"the {node.dim}-dimensional random parameter '{node.label}' is used as "
                    f"a number; use its components {node.label}[0], {node.label}[1], ..."
                )
            return float(t.samples[node].points[env[id(node)], 0])
        if isinstance(node, (Var, Parameter)):
            return t.vars[node]
        if isinstance(node, InfiniteVar):
            return t.vars[node][self._index(node.parameters, env)]
        if isinstance(node, Deriv):
            return t.derivs[_deriv_key(node)][self._index(node.variable.parameters, env)]
        if isinstance(node, PointEval):
            inner = dict(env)
            for p, v in node.point.items():
                inner[id(p)] = t.snap(p, v)
            if isinstance(node.target, Deriv):
                self._check_defined(node, inner)
            return self.expr(node.target, inner)
        if isinstance(node, Measure):
            kern = t.kernels.get(id(node))
            if kern is not None:
                return kern[1]
            lift = t.lifted.get(id(node))
            if lift is not None:
                aux = lift[1]
                return aux[self._index(node.params, env)] if node.params else aux
            return self.expand(node, env)
        raise TranscriptionError(f"cannot transcribe {type(node).__name__} '{node}'")

    def _check_defined(self, node, env):
        """A derivative value that no discretisation equation ties to its state (the
        first point of backward and collocation schemes, the last of forward ones) is a
        free variable: a condition on it would be silently void."""
        d = node.target
        dv = self.t.derivs[_deriv_key(d)]
        disc = self.t.pyomo.component(dv.local_name + "_disc_eq")
        idx = self._index(d.variable.parameters, env)
        if disc is None or idx not in disc:
            raise TranscriptionError(
                f"'{node}': with this time scheme no discretisation equation defines "
                f"{d} at that point, so a condition on it would have no effect; state it "
                "through the state (e.g. an ODE constraint) or use a point the scheme defines"
            )

    def _index(self, params, env):
        idx = tuple(env[id(p)] for p in params)
        return idx[0] if len(idx) == 1 else idx

    def expand(self, node: Measure, env: dict):
        p = node.parameter
        if isinstance(node, Integral):
            pairs = [(w, x) for w, x in zip(self.t.integral_weights(node), self.t.grid[p]) if w != 0.0]
        else:
            pairs = list(zip(self.t.samples[p].weights, range(self.t.samples[p].n)))
        terms = []
        for w, s in pairs:
            inner = dict(env)
            inner[id(p)] = s
            terms.append(float(w) * self.expr(node.body, inner))
        return pyo.quicksum(terms)


def _kernel_size(t):
    def size(measure):
        found = kernels.match(measure)
        if found is None:
            return None
        integ = found[0]
        n_t = int(np.count_nonzero(t.integral_weights(integ)))
        return n_t * t.samples[measure.parameter].n
    return size


def build_measures(t: Transcription, writer: PyomoWriter, default_form: MeasureForm):
    planner = FormPlanner(default_form, _kernel_size(t))
    for _, expr in t.model.expressions():
        planner.visit(expr)
    for key, form in planner.forms.items():
        t.forms[key] = (planner.measures[key], form)
    pm = t.pyomo
    objective = _objective_kernel(t, planner)
    for k, m in enumerate(planner.kernels()):
        name = _pyomo_name(pm, (m.name or f"{m.symbol}_{k}") + "_kernel")
        sign = None
        if id(m) == objective:
            sign = 1.0 if t.model.objective.sense == "min" else -1.0
        out, kernel = kernels.build_kernel_block(t, m, name, objective=sign)
        t.kernels[id(m)] = (m, out, kernel)
    t.objective_kernel = objective
    lifted = planner.lifted()
    for k, m in enumerate(lifted):
        name = m.name or f"{m.symbol}_{k}"
        sets = [t.sets[p] for p in m.params]
        aux = pyo.Var(*sets) if sets else pyo.Var()
        pm.add_component(_pyomo_name(pm, name), aux)
        t.lifted[id(m)] = (m, aux)
    for m in lifted:
        aux = t.lifted[id(m)][1]
        con = pyo.Constraint(*[t.sets[p] for p in m.params]) if m.params else None
        cons = []
        for idx in t.index_tuples(m.params):
            env = {id(p): v for p, v in zip(m.params, idx)}
            rhs = writer.expand(m, env)
            a = aux[idx[0] if len(idx) == 1 else idx] if idx else aux
            a.set_value(_safe_value(rhs), skip_validation=True)
            cons.append((idx, a, rhs))
        if con is None:
            _, a, rhs = cons[0]
            con = pyo.Constraint(expr=a - rhs == 0)
            pm.add_component(_pyomo_name(pm, (m.name or f"{m.symbol}") + "_def"), con)
        else:
            pm.add_component(_pyomo_name(pm, (m.name or f"{m.symbol}") + "_def"), con)
            for idx, a, rhs in cons:
                con[idx[0] if len(idx) == 1 else idx] = a - rhs == 0


def _objective_kernel(t, planner):
    """id of the kernel measure that is the whole objective and appears in no
    constraint, else None. Such a measure is given to IPOPT as the NLP's objective
    (:func:`kernels.build_kernel_block`), not as an output variable minimised under the
    equation ``output == R``: with the output form IPOPT's filter line search treats R
    as a constraint and accepts steps that raise it while they lower the output; on
    the paper's case 1 (one vehicle, seed 0) that made the re-optimisations of cut
    plans wander for hundreds of iterations (README *Transcription*)."""
    expr = t.model.objective.expr
    if not isinstance(expr, Measure) or id(expr) not in {id(m) for m in planner.kernels()}:
        return None
    for c in t.model.constraints:
        for e in (c.body, c.lb, c.ub):
            if isinstance(e, Expr) and any(n is expr for n in walk(e)):
                return None
    return id(expr)


def _safe_value(e):
    try:
        v = pyo.value(e, exception=False)
    except (ValueError, ZeroDivisionError, OverflowError):
        return None
    return None if v is None or not np.isfinite(v) else float(v)


def build_constraints(t: Transcription, writer: PyomoWriter):
    from pyomo.core.expr.numvalue import is_fixed

    pm = t.pyomo
    for c in t.model.constraints:
        lb = None if c.lb is None else writer.expr(c.lb, {})
        ub = None if c.ub is None else writer.expr(c.ub, {})
        sets = [t.sets[p] for p in c.params]
        con = pyo.Constraint(*sets) if sets else None
        items = []
        for idx in t.index_tuples(c.params):
            env = {id(p): v for p, v in zip(c.params, idx)}
            body = writer.expr(c.body, env)
            if is_fixed(body):
                val = pyo.value(body)
                ok = (lb is None or val >= pyo.value(lb) - 1e-9) and (
                    ub is None or val <= pyo.value(ub) + 1e-9
                )
                if not ok:
                    raise TranscriptionError(
                        f"constraint '{c.name}' at {dict(zip([p.label for p in c.params], idx))} "
                        f"reduces to the fixed value {val}, which violates its bounds"
                    )
                continue
            if c.is_equality:
                rel = body == ub
            elif lb is not None and ub is not None:
                rel = pyo.inequality(lb, body, ub)
            elif ub is not None:
                rel = body <= ub
            else:
                rel = body >= lb
            items.append((idx, rel))
        name = _pyomo_name(pm, c.name)
        if con is None:
            if items:
                con = pyo.Constraint(expr=items[0][1])
                pm.add_component(name, con)
        else:
            pm.add_component(name, con)
            for idx, rel in items:
                con[idx[0] if len(idx) == 1 else idx] = rel
        t.constraints[c] = con


def build_objective(t: Transcription, writer: PyomoWriter):
    o = t.model.objective
    if t.objective_kernel is not None:
        return  # the kernel's grey box is the NLP's objective
    expr = writer.expr(o.expr, {})
    sense = pyo.minimize if o.sense == "min" else pyo.maximize
    t.pyomo.add_component(_pyomo_name(t.pyomo, o.name), pyo.Objective(expr=expr, sense=sense))


# ====================================================================== driver
def _time_options(model, time):
    params = model.infinite_parameters
    if isinstance(time, (FiniteDifference, Collocation)):
        return {p: time for p in params}
    if isinstance(time, dict):
        out = {}
        for p in params:
            opt = time.get(p)
            if opt is None:
                raise ModelError(
                    f"solve(time=...) gives no discretisation for '{p.label}'; add it to the dict"
                )
            if not isinstance(opt, (FiniteDifference, Collocation)):
                raise ModelError(f"time option for '{p.label}' must be FiniteDifference or Collocation")
            out[p] = opt
        return out
    if time is None and not params:
        return {}
    if time is None:
        names = ", ".join(f"'{p.label}'" for p in params)
        raise ModelError(
            f"model '{model.name}' has the interval parameter(s) {names} but solve() got no "
            "time=...; pass time=FiniteDifference(nfe) or Collocation(nfe, ncp), or a dict "
            "{parameter: option}"
        )
    raise ModelError(
        "solve(time=...) must be FiniteDifference(nfe) or Collocation(nfe, ncp), or a dict "
        "{parameter: option}"
    )


def _sample_rules(model, samples):
    params = model.random_parameters
    if isinstance(samples, SampleRule):
        return {p: samples for p in params}
    if isinstance(samples, dict):
        for k, v in samples.items():
            if not isinstance(v, SampleRule):
                raise ModelError(f"sample rule for '{getattr(k, 'label', k)}' must be a SampleRule")
        return {p: samples[p] for p in params if p in samples}
    if samples is None:
        return {}
    raise ModelError("solve(samples=...) must be a SampleRule (e.g. MonteCarlo(256)) or a dict")


def transcribe(
    model: InfiniteModel, time=None, samples=None, measure_form="auto", warm_start=None,
    kernel_states="integrated", eliminate_derivatives=True, kernel_hessian="exact",
) -> Transcription:
    """Build the Pyomo model of ``model`` on the given grid and sample rule
    (``kernel_states``, ``eliminate_derivatives``, ``kernel_hessian``: see
    :func:`infmcm.solve.solve`)."""
    model.validate()
    if kernel_hessian not in kernels.KERNEL_HESSIANS:
        raise ModelError(f"kernel_hessian = {kernel_hessian!r}: choose 'exact' (the measure kernels' "
                         "Hessians as they are, the default) or 'saddle_free' (each kernel's dense "
                         "Hessian with its eigenvalues' absolute values)")
    if kernel_states not in KERNEL_STATES:
        raise ModelError(f"kernel_states = {kernel_states!r}: choose 'integrated' (kernels form "
                         "the states the time scheme integrates, the default), 'driven' (and the "
                         "states of linear ODEs from their controls) or 'inputs' (every state a "
                         "kernel input)")
    t = Transcription(
        model=model,
        pyomo=pyo.ConcreteModel(name=model.name),
        time_options=_time_options(model, time),
        rules=_sample_rules(model, samples),
        kernel_states=kernel_states,
        kernel_hessian=kernel_hessian,
    )
    writer = PyomoWriter(t)
    steps = [
        ("supports", lambda: build_supports(t)),
        ("variables", lambda: build_variables(t)),
        ("derivatives", lambda: build_derivatives(t)),
        ("discretisation", lambda: discretise(t)),
        ("initialisation", lambda: initialise(t, warm_start)),
        ("measures", lambda: build_measures(t, writer, MeasureForm.parse(measure_form))),
        ("constraints", lambda: build_constraints(t, writer)),
        ("objective", lambda: build_objective(t, writer)),
    ]
    if eliminate_derivatives:
        steps.append(("elimination", lambda: eliminate_derivatives_of(t)))
    steps.append(("formed states", lambda: drop_formed_states(t)))
    for name, step in steps:
        t0 = _time.perf_counter()
        step()
        t.seconds[name] = _time.perf_counter() - t0
    return t
