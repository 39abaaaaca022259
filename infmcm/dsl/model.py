"""The model: a named collection of parameters, variables, constraints and one objective.

Components are declared by assignment, as in Pyomo::

    m = InfiniteModel("min-time")
    m.tau = InfiniteParameter(Interval(0, 1))
    m.x = InfiniteVar(m.tau)

or with :meth:`InfiniteModel.add` when the name is computed (``m.add("x_2", ...)``).
The model is a plain description: :meth:`InfiniteModel.solve` transcribes it afresh each
time, so the same model can be solved on other grids, sample rules or parameter values.
"""

from __future__ import annotations

from ..errors import ModelError
from .components import Component
from .constraints import Constraint, Objective
from .expressions import walk
from .measures import Measure
from .parameters import InfiniteParameter, Parameter, RandomComponent, RandomParameter
from .variables import Deriv, InfiniteVar, PointEval, Var


class InfiniteModel:
    """An infinite-dimensional (stochastic) optimisation model."""

    def __init__(self, name: str = "model"):
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "_components", {})

    # ----------------------------------------------------------------- declaration
    def __setattr__(self, name, value):
        if isinstance(value, Component):
            self.add(name, value)
        elif name in self._components:
            raise ModelError(
                f"'{name}' is a {self._components[name].kind} of model '{self.name}'; "
                "it cannot be replaced by a non-component (delete it first)"
            )
        else:
            object.__setattr__(self, name, value)

    def __getattr__(self, name):
        comps = object.__getattribute__(self, "_components")
        if name in comps:
            return comps[name]
        raise AttributeError(f"model '{self.name}' has no component '{name}'")

    def __delattr__(self, name):
        comp = self._components.pop(name, None)
        if comp is None:
            object.__delattr__(self, name)
        else:
            comp.model = None

    def add(self, name: str, component: Component) -> Component:
        """Declare ``component`` under ``name`` and return it."""
        if not isinstance(component, Component):
            raise ModelError(f"'{name}': {component!r} is not a model component")
        if not isinstance(name, str) or not name.replace("_", "a").replace("[", "").replace(
            "]", ""
        ).replace(",", "").isalnum():
            raise ModelError(f"component name {name!r} must be letters, digits, _ and [,]")
        if name in self._components and self._components[name] is not component:
            raise ModelError(
                f"model '{self.name}' already has a {self._components[name].kind} named "
                f"'{name}'; choose another name or delete the old one"
            )
        if isinstance(component, Objective) and any(
            isinstance(c, Objective) and c is not component for c in self._components.values()
        ):
            other = next(n for n, c in self._components.items() if isinstance(c, Objective))
            raise ModelError(
                f"model '{self.name}' already has the objective '{other}'; a model has "
                f"one objective (delete '{other}' first to replace it)"
            )
        component._attach(self, name)
        self._components[name] = component
        return component

    def component(self, name: str) -> Component:
        try:
            return self._components[name]
        except KeyError:
            raise ModelError(f"model '{self.name}' has no component '{name}'") from None

    # ----------------------------------------------------------------- collections
    def _of(self, cls):
        return [c for c in self._components.values() if isinstance(c, cls)]

    @property
    def infinite_parameters(self) -> list[InfiniteParameter]:
        return self._of(InfiniteParameter)

    @property
    def random_parameters(self) -> list[RandomParameter]:
        return self._of(RandomParameter)

    @property
    def parameters(self) -> list[Parameter]:
        return self._of(Parameter)

    @property
    def variables(self) -> list[Var]:
        return self._of(Var)

    @property
    def infinite_variables(self) -> list[InfiniteVar]:
        return self._of(InfiniteVar)

    @property
    def constraints(self) -> list[Constraint]:
        return self._of(Constraint)

    @property
    def objective(self) -> Objective:
        objs = self._of(Objective)
        if not objs:
            raise ModelError(
                f"model '{self.name}' has no objective; declare one, e.g. "
                "m.obj = Objective(m.tf, sense='min')"
            )
        return objs[0]

    # ----------------------------------------------------------------- checks
    def expressions(self):
        """(label, expression) for every constraint body and bound and the objective."""
        for c in self.constraints:
            yield c.name, c.body
            for b in (c.lb, c.ub):
                if b is not None:
                    yield c.name, b
        for o in self._of(Objective):
            yield o.name, o.expr

    def validate(self):
        """Check that the model is complete and refers only to its own components."""
        self.objective  # raises when missing
        for label, expr in self.expressions():
            for node in walk(expr):
                owner = None
                if isinstance(node, (InfiniteParameter, RandomParameter, Parameter, Var, InfiniteVar)):
                    owner = node
                elif isinstance(node, RandomComponent):
                    owner = node.parameter
                elif isinstance(node, Measure):
                    owner = node.parameter
                    if owner.model is not self:
                        raise ModelError(
                            f"'{label}': {node.symbol} over '{owner.label}', a parameter "
                            f"that model '{self.name}' does not own; declare it on the "
                            "model (m.name = ...) before using it"
                        )
                if owner is not None and owner.model is not self:
                    raise ModelError(
                        f"'{label}' uses the {owner.kind} '{owner.label}', which model "
                        f"'{self.name}' does not own; declare it on the model "
                        f"(m.name = ...) before using it"
                    )
        return self

    def derivatives(self) -> list[Deriv]:
        """Every distinct derivative used in the model (one per variable and order)."""
        seen, out = set(), []
        for _, expr in self.expressions():
            for node in walk(expr):
                if isinstance(node, Deriv):
                    key = (id(node.variable), tuple(id(p) for p in node.wrt))
                    if key not in seen:
                        seen.add(key)
                        out.append(node)
        return out

    def point_evaluations(self) -> list[PointEval]:
        return [n for _, e in self.expressions() for n in walk(e) if isinstance(n, PointEval)]

    # ----------------------------------------------------------------- solving
    def solve(self, **options):
        """Transcribe and solve; see :func:`infmcm.solve.solve` for the options."""
        from ..solve import solve  # the façade; the DSL itself stays backend-free

        return solve(self, **options)

    def __str__(self):
        from .printing import model_to_text

        return model_to_text(self)

    def __repr__(self):
        return f"<InfiniteModel '{self.name}' with {len(self._components)} components>"
