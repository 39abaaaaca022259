"""What every named model component shares: a name given by the model, an order."""

from __future__ import annotations

import itertools

from ..errors import ModelError

_creation = itertools.count()


class Component:
    """A named part of an :class:`~infmcm.dsl.model.InfiniteModel`.

    The name is given when the component is assigned to the model (``m.x = ...``);
    ``_order`` records creation order so that printing and indexing are stable.
    """

    kind = "component"

    def __init__(self):
        self.name = None
        self.model = None
        self._order = next(_creation)

    def _attach(self, model, name: str):
        if self.model is not None and self.model is not model:
            raise ModelError(
                f"{self.kind} '{self.name}' already belongs to model '{self.model.name}'; "
                "declare a new component for each model"
            )
        if self.model is model and self.name != name:
            raise ModelError(
                f"{self.kind} '{self.name}' is already in the model; it cannot also be "
                f"named '{name}'"
            )
        self.model = model
        self.name = name

    @property
    def label(self) -> str:
        return self.name if self.name is not None else f"<unnamed {self.kind}>"
