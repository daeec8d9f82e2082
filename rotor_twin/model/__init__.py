"""The lumped-mass shaft model: elements, bearings and global assembly (paper section 2.1)."""
from .assembly import DOF_NAMES, RotorModel, build_rotor, node_positions, static_bearing_loads
from .bearings import (
           BearingCoefficients,
           ShortBearingPoint,
           bearing_coefficients,
           short_bearing_point,
           solve_eccentricity,
)

__all__ = ["DOF_NAMES", "RotorModel", "build_rotor", "node_positions", "static_bearing_loads", "BearingCoefficients",
           "ShortBearingPoint", "bearing_coefficients", "short_bearing_point", "solve_eccentricity"]
