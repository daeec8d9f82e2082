"""Lumped-mass model without reduction (paper section 2.1), tabulated at the bearing-table speeds.

Because the bearing coefficients are linear in speed between their table rows and constant
outside, tabulating K(Omega), B(Omega) and the bearing-force maps at those rows and interpolating
linearly reproduces the full model exactly at every speed.
"""
import numpy as np

from ..model import RotorModel
from .base import ReducedModel, project

__all__ = ["lumped_model", "tabulate_physical"]


def tabulate_physical(rotor: RotorModel, T=None, speeds_rad_s=None):
    """Tables (C, K, G, F, Yq, Yv) of the physical model projected on a constant basis T (n, m).

    With ``T`` = None the physical coordinates are kept.  The same left and right basis is used
    (a Galerkin projection), as in Craig-Bampton.
    """
    speeds = rotor.speed_knots_rad_s() if speeds_rad_s is None else np.asarray(speeds_rad_s, dtype=float)
    if T is None:
        T = np.eye(rotor.n_dof)
    C, K, G, F, Yq, Yv = (np.array(t) for t in zip(*(project(rotor, w, T, T) for w in speeds)))
    return speeds, T.T @ rotor.M @ T, C, K, G, F, Yq, Yv


def lumped_model(rotor: RotorModel) -> ReducedModel:
    """The unreduced lumped-mass model through the ReducedModel interface."""
    speeds, M, C, K, G, F, Yq, Yv = tabulate_physical(rotor)
    labels = tuple(f"node_{i}.{d}" for i in range(len(rotor.z_m)) for d in ("x", "y", "theta", "phi"))
    return ReducedModel.from_rotor(
        rotor, method="lumped", speeds_rad_s=speeds, M=M, C=C, K=K, G=G, F=F, Yq=Yq, Yv=Yv, dof_labels=labels,
        dof_count=4 * rotor.n_elements, info={"n_elements": rotor.n_elements, "n_physical_dof": rotor.n_dof})
