"""The structured solve path: samples coupled only through shared variables.

``solve(linear_solver="structured")`` (chosen by ``"auto"`` when the structure is there)
transcribes one sample (:mod:`.template`), evaluates it at every sample
(:mod:`.blocks`) and runs an interior-point method (:mod:`.ipm`) whose linear systems are
solved by a Schur complement over the samples (:mod:`.kkt`), summed over groups of
samples (:mod:`.group`, one a thread), with every sample's dc/dy solved at once
(:mod:`.triangular`): its cost per iteration is linear in the samples. See
docs/structured-solve.md.
"""

from .template import structure_problem

#: the choices of ``solve(linear_solver=...)``
LINEAR_SOLVERS = ("auto", "structured", "default")

__all__ = ["LINEAR_SOLVERS", "structure_problem"]
