"""Mine countermeasures on the modelling language: the sensor and the sea floor.

The formulas are written once with :mod:`infmcm.dsl`'s intrinsic functions, so each one
builds model expressions from model components and evaluates on floats and numpy arrays.
"""

from .seafloor import (
    Line,
    Region,
    RippleZone,
    SeaFloor,
    SoftBand,
    SoftRectangle,
    SoftTriangle,
    paper_seafloor,
    ripple,
    soft_box,
)
from .sensor import ForwardLookingSonar, smooth_window

__all__ = [
    "ForwardLookingSonar",
    "Line",
    "Region",
    "RippleZone",
    "SeaFloor",
    "SoftBand",
    "SoftRectangle",
    "SoftTriangle",
    "paper_seafloor",
    "ripple",
    "smooth_window",
    "soft_box",
]
