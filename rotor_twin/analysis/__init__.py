"""Analyses of a shaft model: Campbell diagram, mode shapes, harmonic response, bearing report.

Plotting lives in :mod:`rotor_twin.analysis.plots` and imports matplotlib only when called.
"""
from .campbell import CampbellResult, campbell, damped_modes
from .harmonic import HarmonicResult, harmonic_response
from .modes import ModeShapes, bearing_report, mode_shapes

__all__ = ["CampbellResult", "campbell", "damped_modes", "HarmonicResult", "harmonic_response", "ModeShapes",
           "bearing_report", "mode_shapes"]
