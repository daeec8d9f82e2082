"""Speed-dependent eigenmode (SDE) reduction (paper section 2.3, eqs. (19)-(30)).

At each reference speed the undamped modes of K(Omega_i), M are computed with left and right
vectors from one decomposition and bi-orthonormalised (L^T M R = I, so the modal mass is the
identity and the paper's M^-1-normalised properties of eq. (29) are the modal matrices
themselves).  Modes are followed across the reference speeds by MAC with a global assignment
(robust to frequency crossings); signs are aligned; where a kept mode's MAC to its predecessor
falls below the threshold an intermediate speed is inserted.  The modal damping, stiffness,
gyroscopic and force matrices and the bearing-force maps are stored as 3-D tables (speed x n x n)
and interpolated linearly at the running speed, clamped outside (eq. (30)).
"""
import numpy as np

from ..modal import track_modes, undamped_modes
from ..model import RotorModel
from .base import ReducedModel, project

__all__ = ["sde_model"]


def sde_model(rotor: RotorModel, n_modes, reference_speeds_rad_s, mac_threshold=0.9, max_inserted=32,
              n_buffer=None) -> ReducedModel:
    """Build the SDE model with ``n_modes`` tracked modes over ``reference_speeds_rad_s`` [rad/s].

    Returns
    -------
    ReducedModel
        ``info`` holds ``frequencies_hz`` (s, n) of the tracked modes at the table speeds,
        ``mac_min`` (s-1,), ``inserted_rad_s`` and the right-vector tables ``R`` (s, n_dof, n).
    """
    speeds = np.unique(np.asarray(reference_speeds_rad_s, dtype=float))
    n_keep = min(int(n_modes), rotor.n_dof)

    def solve(w, n):
        return undamped_modes(rotor.stiffness(w), rotor.M, min(n, rotor.n_dof))

    tracked = track_modes(solve, speeds, n_keep, n_buffer=n_buffer, mac_threshold=mac_threshold,
                          max_inserted=max_inserted, M=rotor.M)
    tabs = [project(rotor, w, m.R, m.L) for w, m in zip(tracked.speeds_rad_s, tracked.modes)]
    C, K, G, F, Yq, Yv = (np.array(t) for t in zip(*tabs))
    n = K.shape[1]
    return ReducedModel.from_rotor(
        rotor, method="sde", speeds_rad_s=tracked.speeds_rad_s, M=np.eye(n), C=C, K=K, G=G, F=F, Yq=Yq, Yv=Yv,
        dof_labels=[f"mode_{i + 1}" for i in range(n)],
        info={"frequencies_hz": tracked.frequencies_hz, "mac_min": tracked.mac_min,
              "inserted_rad_s": tracked.inserted_rad_s, "R": np.array([m.R for m in tracked.modes])})
