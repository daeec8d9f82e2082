"""Static (frozen) eigenmode reduction at one nominal speed (paper section 2.2, eqs. (11)-(18)).

Everything, including the bearing coefficients inside K_modal and B_modal, is frozen at the
nominal speed; only the gyroscopic term Omega G follows the running speed.  This is the method
the paper shows failing when the speed moves away from the nominal one.
"""
import numpy as np

from ..modal import undamped_modes
from ..model import RotorModel
from .base import ReducedModel, project

__all__ = ["static_modes_model"]


def static_modes_model(rotor: RotorModel, n_modes, nominal_speed_rad_s) -> ReducedModel:
    """Reduce onto the ``n_modes`` lowest undamped modes at ``nominal_speed_rad_s`` (left and right)."""
    w = float(nominal_speed_rad_s)
    modes = undamped_modes(rotor.stiffness(w), rotor.M, n_modes)
    n = modes.R.shape[1]
    C, K, G, F, Yq, Yv = project(rotor, w, modes.R, modes.L)
    return ReducedModel.from_rotor(
        rotor, method="static", speeds_rad_s=np.array([w]), M=np.eye(n), C=C[None], K=K[None], G=G[None],
        F=F[None], Yq=Yq[None], Yv=Yv[None], dof_labels=[f"mode_{i + 1}" for i in range(n)],
        info={"nominal_speed_rad_s": w, "frequencies_hz": modes.frequencies_hz, "R": modes.R, "L": modes.L})
