"""What the estimator needs from a shaft model, per speed: the one-step maps and the output maps.

The contract (:class:`Plant`) is written once here; the estimator never asks which reduction it
holds.  With S excitation sources, source s an order p_s, amplitude law F_s(Omega) and phase xi_s,
over one step of length dt at a held speed Omega::

    x_{k+1} = Phi(Omega) x_k + Gamma(Omega) u_k,      u_k = [u_1; ...; u_S],  u_s = F_s(Omega) [cos phi_s, sin phi_s]
    y_k     = Cs(Omega) x_k + Ds(Omega) u_k           (sensors, SI: m, m/s or m/s^2)
    f_k     = Cf(Omega) x_k + Df(Omega) u_k           (bearing forces [N], rows b1 fx, b1 fy, b2 fx, ...)

with phi_s = p_s theta_k + xi_s at the start of the step and each source's rotation kept exact
within the step (the augmented-matrix exponential of :mod:`rotor_twin.sim.discrete`, one 2 x 2
rotation block per source).  :class:`ReducedPlant` implements it for any
:class:`~rotor_twin.reduction.ReducedModel` (the sources of the model file's ``excitation``) with a
sensor map passed in; :func:`plant_from_spec` builds it from the model file's ``sensors`` section
(or any list of :class:`~rotor_twin.config.sensors.SensorSpec`) through
:class:`~rotor_twin.reduction.sensors.SensorMap`: labels the sensor names, noise their ``noise_std``.
"""
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.linalg as sla

from ..reduction import ReducedModel
from ..reduction.sensors import SensorMap, sensor_map_of

__all__ = ["Plant", "ReducedPlant", "exact_step_maps", "rotation", "plant_from_spec", "SpecSensors"]

J = np.array([[0.0, -1.0], [1.0, 0.0]])


def rotation(angle_rad):
    """R(angle) = [[cos, -sin], [sin, cos]] (2, 2)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


@runtime_checkable
class Plant(Protocol):
    """Per speed: the one-step maps and the sensor and force output maps (module docstring).

    Attributes
    ----------
    n_states : int
        N, the size of x.
    orders : tuple of int
        p_s of each of the S sources.
    phases_rad : tuple of float
        xi_s of each source [rad] (the model's nominal phase).
    sensor_labels : tuple of str
        ms labels, one per row of Cs.
    sensor_noise_std : ndarray, shape (ms,)
        White measurement-noise standard deviation per sample [SI units of the sensor].
    force_labels : tuple of str
        mf labels, one per row of Cf (``b1.fx``, ``b1.fy``, ...).
    """

    n_states: int
    orders: tuple
    phases_rad: tuple
    sensor_labels: tuple
    sensor_noise_std: np.ndarray
    force_labels: tuple

    def step_maps(self, omega_rad_s: float, dt_s: float) -> tuple:
        """(Phi (N, N), Gamma (N, 2S)) of one step of ``dt_s`` [s] at ``omega_rad_s`` [rad/s]."""

    def source_amplitudes(self, omega_rad_s: float) -> np.ndarray:
        """F_s(Omega) of each source, shape (S,) [N]."""

    def sensor_maps(self, omega_rad_s: float) -> tuple:
        """(Cs (ms, N), Ds (ms, 2S)): sensor outputs of x_k and u_k [SI per state unit, per N]."""

    def force_maps(self, omega_rad_s: float) -> tuple:
        """(Cf (mf, N), Df (mf, 2S)): bearing forces of x_k and u_k [N per state unit, N/N]."""


def exact_step_maps(A, B, orders, omega_rad_s, dt_s):
    """(Phi, Gamma) of x' = A x + B u over ``dt_s`` with each source's u_s rotating at p_s Omega.

    ``expm`` of [[A, B], [0, blockdiag(p_s Omega J)]] dt (as :func:`rotor_twin.sim.discrete.discretize`
    does for one source): exact for a speed held over the step.

    Parameters
    ----------
    A : (N, N), B : (N, 2S)
    orders : sequence of int, length S
    """
    n = A.shape[0]
    s2 = B.shape[1]
    if s2 != 2 * len(orders):
        raise ValueError(f"B has {s2} columns, expected 2 per source ({len(orders)} sources)")
    aug = np.zeros((n + s2, n + s2))
    aug[:n, :n] = A
    aug[:n, n:] = B
    for s, p in enumerate(orders):
        aug[n + 2 * s:n + 2 * s + 2, n + 2 * s:n + 2 * s + 2] = p * omega_rad_s * J
    E = sla.expm(aug * dt_s)
    return E[:n, :n], E[:n, n:]


@dataclass(frozen=True)
class ReducedPlant:
    """A :class:`Plant` from a reduced model and a sensor map.

    Parameters
    ----------
    model : ReducedModel
        Any method; its ``state_space`` gives A, B, C, D (bearing forces) and its ``excitation``
        the sources (two input columns each).
    sensors : callable
        ``sensors(model, omega_rad_s) -> (Cs (ms, N), Ds (ms, 2 S))``, the sensor outputs of the
        model's states and input [SI].
    sensor_labels : tuple of str
    sensor_noise_std : array-like, shape (ms,)
        [SI units of each sensor], positive.
    """

    model: ReducedModel
    sensors: Callable
    sensor_labels: tuple
    sensor_noise_std: np.ndarray

    def __post_init__(self):
        std = np.asarray(self.sensor_noise_std, dtype=float).reshape(-1)
        if len(std) != len(self.sensor_labels):
            raise ValueError(f"sensor_noise_std: {len(std)} values for {len(self.sensor_labels)} sensors")
        if not np.all(std > 0) or not np.all(np.isfinite(std)):
            raise ValueError(f"sensor_noise_std: must be finite and > 0, got {std.tolist()}")
        object.__setattr__(self, "sensor_noise_std", std)
        object.__setattr__(self, "sensor_labels", tuple(self.sensor_labels))

    @property
    def n_states(self):
        return self.model.n_states

    @property
    def orders(self):
        return tuple(int(e.pole_multiple) for e in self.model.excitation)

    @property
    def phases_rad(self):
        return tuple(float(e.phase_rad) for e in self.model.excitation)

    @property
    def force_labels(self):
        return self.model.bearing_labels

    def step_maps(self, omega_rad_s, dt_s):
        """Exact one-step maps; for a block-diagonal model (``cm``) Phi exactly zero outside the blocks."""
        ss = self.model.state_space(omega_rad_s)
        Phi, Gam = exact_step_maps(ss.A, ss.B, self.orders, omega_rad_s, dt_s)
        blocks = self.model.state_blocks
        if blocks is not None:              # expm rounding outside the blocks, as sim.discrete removes it
            mask = np.zeros(Phi.shape, dtype=bool)
            for a, d in blocks:
                mask[a:a + d, a:a + d] = True
            Phi = np.where(mask, Phi, 0.0)
        return Phi, Gam

    def source_amplitudes(self, omega_rad_s):
        return np.asarray(self.model.excitation_amplitude(float(omega_rad_s)), dtype=float).reshape(-1)

    def sensor_maps(self, omega_rad_s):
        Cs, Ds = self.sensors(self.model, omega_rad_s)
        return np.asarray(Cs, dtype=float), np.asarray(Ds, dtype=float)

    def force_maps(self, omega_rad_s):
        ss = self.model.state_space(omega_rad_s)
        return ss.C, ss.D


@dataclass(frozen=True)
class SpecSensors:
    """The ``sensors`` callable of :class:`ReducedPlant` from a :class:`SensorMap` (its own model)."""

    smap: SensorMap

    def __call__(self, model, omega_rad_s):
        if model is not self.smap.model:
            raise ValueError("sensors: the sensor map was built for another model")
        return self.smap.at(omega_rad_s)


def plant_from_spec(model: ReducedModel, spec, sensors=None) -> ReducedPlant:
    """The :class:`ReducedPlant` of ``model`` (built from ``spec`` by ``build_reduced``) and its sensors.

    Parameters
    ----------
    model : ReducedModel
    spec : ModelSpec
        The model file the model was built from (its mesh places the sensors).
    sensors : sequence of SensorSpec, optional
        Default: the model file's ``sensors`` section.  Labels are the sensor names, the noise their
        ``noise_std`` [SI]; ValueError ``sensors: ...`` if there are none or a noise std is not > 0.
    """
    smap = sensor_map_of(spec, model, sensors)
    if smap.n_sensors == 0:
        raise ValueError("sensors: none given and the model file has no sensors section")
    std = [s.noise_std for s in smap.sensors]
    bad = [s.name for s in smap.sensors if not s.noise_std > 0]
    if bad:
        raise ValueError(f"sensors: noise_std of {', '.join(bad)} must be > 0 for the estimator (its measurement "
                         "noise covariance)")
    return ReducedPlant(model, SpecSensors(smap), smap.labels, std)
