"""How interval parameters are discretised: Pyomo.DAE's schemes as frozen options.

Each option also fixes the quadrature used for integrals over that parameter, chosen to
be consistent with the scheme: integrating ``z' = g`` with the scheme gives the same
number as the quadrature of ``g`` (see :mod:`infmcm.transcribe.quadrature`).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

from ..errors import ModelError


def _positive_int(owner, name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ModelError(f"{owner}: {name} must be a positive integer, got {value!r}")


@dataclass(frozen=True)
class FiniteDifference:
    """Finite differences on ``nfe`` uniform elements (``dae.finite_difference``).

    scheme ``backward`` (implicit Euler, order 1; integrals by the right-endpoint rule),
    ``forward`` (explicit Euler, order 1; left-endpoint rule) or ``central`` (Pyomo.DAE's
    leapfrog x'(t_k) = (x_k+1 - x_k-1) / 2h, order 2, which leaves one end free: fix both ends;
    integrals by the trapezoidal rule, not derived from the scheme).
    """

    nfe: int
    scheme: str = "backward"

    def __post_init__(self):
        _positive_int("FiniteDifference", "nfe", self.nfe)
        if self.scheme not in ("backward", "forward", "central"):
            raise ModelError(
                f"FiniteDifference scheme {self.scheme!r} is unknown; choose 'backward', "
                "'forward' or 'central'"
            )

    @property
    def pyomo_transformation(self):
        return "dae.finite_difference"

    def pyomo_arguments(self):
        return {"nfe": self.nfe, "scheme": self.scheme.upper()}

    def describe(self):
        return f"{self.scheme} finite differences, {self.nfe} elements"


@dataclass(frozen=True)
class Collocation:
    """Orthogonal collocation on ``nfe`` elements with ``ncp`` points each (``dae.collocation``).

    scheme ``radau`` (Radau IIA: order 2 ncp - 1 at element ends, stiffly accurate;
    integrals by the Radau quadrature on the same points) or ``legendre`` (Gauss-Legendre
    points; integrals by the Gauss quadrature on them; order 2 ncp at element ends).
    Under ``legendre`` an algebraic variable (a control) at an element end enters no
    equation, so its value there is its start value: read controls at the collocation
    points. Under both, the value of a control at the first point is likewise free.
    """

    nfe: int
    ncp: int = 3
    scheme: str = "radau"

    def __post_init__(self):
        _positive_int("Collocation", "nfe", self.nfe)
        _positive_int("Collocation", "ncp", self.ncp)
        if self.scheme not in ("radau", "legendre"):
            raise ModelError(
                f"Collocation scheme {self.scheme!r} is unknown; choose 'radau' or 'legendre'"
            )
        if self.ncp > 10:
            raise ModelError("Collocation: Pyomo.DAE supports at most 10 collocation points")

    @property
    def pyomo_transformation(self):
        return "dae.collocation"

    def pyomo_arguments(self):
        return {"nfe": self.nfe, "ncp": self.ncp, "scheme": f"LAGRANGE-{self.scheme.upper()}"}

    def describe(self):
        return f"{self.scheme} collocation, {self.nfe} elements x {self.ncp} points"
