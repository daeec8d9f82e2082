"""Steady-state response to the rotating excitation at fixed speeds (frequency-domain solve).

At constant speed Omega the force F_x = F cos(p Omega t + xi), F_y = F sin(p Omega t + xi) is the
real part of ``F e^{i xi} [1, -i] e^{i w t}`` with w = p Omega, so the steady state of any
:class:`~rotor_twin.reduction.ReducedModel`, in its first-order form x' = A x + B u, is
``x = (i w I - A)^-1 B u`` and the bearing force phasors are ``C x + D u`` (for a second-order
model this is ``q = (K - w^2 M + i w (C + Omega G))^-1 F u`` and ``(Yq + i w Yv) q``).  Their
moduli are the amplitudes (peak values over a cycle) that a transient run at that speed settles to.
"""
from dataclasses import dataclass

import numpy as np

from ..reduction import ReducedModel
from ..units import RAD_S_TO_RPM

__all__ = ["HarmonicResult", "harmonic_response"]


@dataclass(frozen=True)
class HarmonicResult:
    """Bearing-force amplitudes over speed.

    Attributes
    ----------
    speeds_rad_s : ndarray, shape (s,)
    amplitude_n : ndarray, shape (s, 2 n_bearings)
        Total transmitted force amplitude |K x + (D + beta K) x'| [N]; columns b1 fx, b1 fy, b2 fx, ...
    elastic_amplitude_n : ndarray, shape (s, 2 n_bearings)
        Amplitude of the elastic part |K x| alone [N].
    """

    speeds_rad_s: np.ndarray
    amplitude_n: np.ndarray
    elastic_amplitude_n: np.ndarray
    bearing_labels: tuple
    bearing_z_m: tuple

    def bearing(self, index):
        """(fx, fy) amplitude arrays of bearing ``index`` (0-based, z order), each shape (s,)."""
        return self.amplitude_n[:, 2 * index], self.amplitude_n[:, 2 * index + 1]

    def to_json(self):
        out = {"speeds_rpm": (self.speeds_rad_s * RAD_S_TO_RPM).tolist(), "bearings": []}
        for b, z in enumerate(self.bearing_z_m):
            out["bearings"].append({
                "name": self.bearing_labels[2 * b].split(".")[0], "z_m": z,
                "fx_amplitude_n": self.amplitude_n[:, 2 * b].tolist(),
                "fy_amplitude_n": self.amplitude_n[:, 2 * b + 1].tolist(),
                "fx_elastic_amplitude_n": self.elastic_amplitude_n[:, 2 * b].tolist(),
                "fy_elastic_amplitude_n": self.elastic_amplitude_n[:, 2 * b + 1].tolist()})
        return out


def harmonic_response(model: ReducedModel, speeds_rad_s) -> HarmonicResult:
    """Steady-state bearing-force amplitudes of ``model`` at each speed [rad/s]."""
    speeds = np.atleast_1d(np.asarray(speeds_rad_s, dtype=float))
    p = model.excitation.pole_multiple
    xi = model.excitation.phase_rad
    amp, ela = [], []
    for w in speeds:
        ss = model.state_space(w)
        om = p * w
        u = model.excitation_amplitude(w) * np.exp(1j * xi) * np.array([1.0, -1.0j])
        x = np.linalg.solve(1j * om * np.eye(ss.A.shape[0]) - ss.A, ss.B @ u)
        amp.append(np.abs(ss.C @ x + ss.D @ u))
        ela.append(np.abs(ss.Ce @ x + ss.De @ u))
    return HarmonicResult(speeds, np.array(amp), np.array(ela), model.bearing_labels, model.bearing_z_m)
