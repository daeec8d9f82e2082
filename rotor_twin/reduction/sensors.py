"""Sensor output maps of every shaft model: y_sensor = Cs(Omega) x + Ds(Omega) u (issue 17, item 2).

A sensor (:class:`~rotor_twin.config.sensors.SensorSpec`) reads one physical DOF of the lumped-mass
mesh: the x or y translation of the node nearest its z.  Each method reconstructs the physical
coordinates from its own states through its basis (:func:`physical_basis`):

- second-order methods, x = [q, q']: q_phys = R(Omega) q with R = I (lumped), the frozen modes
  (static), the speed-interpolated tracked modes (SDE) or the Craig-Bampton basis T;
  displacement = s R q, velocity = s R q', acceleration = s R q'' with q'' from the equation of
  motion, q'' = A21 q + A22 q' + B2 u (the rows of :meth:`ReducedModel.first_order` for q''), so
  the acceleration carries the excitation at that instant (the feed-through Ds = s R M^-1 F);
- ``cm``: the physical state [q; q'] ~ P(Omega) z, so displacement d = s P_q z + R u, the kept
  modes plus the truncated modes' quasi-static residual R (as the bearing forces' D: s K^-1 F
  minus the kept modes' static part).  Velocity and acceleration are the exact time derivatives
  of that displacement at a held speed: z' = Lam z + Bz u, u' = Ju u (:func:`input_rotation`), so
  d' = s P_q (Lam z + Bz u) + R Ju u and d'' likewise.  (Reading them from the velocity half
  P_v of the basis instead misses the input's projection P_q Bz u and, at 8.6 rpm on cm 40, was
  6 % off the lumped-mass acceleration at bearing 3 where this form is within 1 %.)

s selects the sensor's DOF.  The maps are evaluated at a speed, like
:meth:`ReducedModel.state_space`; :func:`sensor_tables` tabulates them on a discretised model's
speed grid for the time-domain runs.
"""
from dataclasses import dataclass

import numpy as np

from ..model import build_rotor
from .base import ReducedModel, interp_weights

__all__ = ["SensorMap", "sensor_map", "sensor_map_of", "physical_basis", "sensor_tables", "input_rotation"]

_AXIS = {"x": 0, "y": 1}


@dataclass(frozen=True)
class SensorMap:
    """Which physical DOF each sensor reads, and the model whose states it reads them from.

    Attributes
    ----------
    sensors : tuple of SensorSpec
    dofs : tuple of int
        Physical DOF index (4 node + axis) of each sensor.
    nodes_z_m : tuple of float
        Position [m] of the node each sensor reads (the node nearest its z).
    model : ReducedModel
    rotor : RotorModel
        The lumped-mass mesh the model was built on.
    """

    sensors: tuple
    dofs: tuple
    nodes_z_m: tuple
    model: ReducedModel
    rotor: object

    @property
    def n_sensors(self):
        return len(self.sensors)

    @property
    def labels(self):
        return tuple(s.name for s in self.sensors)

    def selection(self):
        """(n_sensors, n_dof) 0/1 matrix picking each sensor's DOF."""
        S = np.zeros((len(self.dofs), self.rotor.n_dof))
        S[np.arange(len(self.dofs)), list(self.dofs)] = 1.0
        return S

    def at(self, omega_rad_s):
        """(Cs, Ds), shapes (n_sensors, N) and (n_sensors, 2 S): the sensors' readings [SI] of (x, u)."""
        model, rotor = self.model, self.rotor
        w = float(omega_rad_s)
        S = self.selection()
        ss = model.state_space(w)
        N = ss.A.shape[0]
        Cs = np.zeros((len(self.dofs), N))
        Ds = np.zeros((len(self.dofs), ss.B.shape[1]))
        nd = rotor.n_dof
        if model.method == "cm":
            Pq = S @ physical_basis(model, w)[:nd]
            L, Bz = ss.A, ss.B
            z_static = -np.linalg.solve(L, Bz)
            static_full = S @ np.linalg.solve(rotor.stiffness(w), rotor.force_map)
            res = static_full - Pq @ z_static            # the truncated modes' displacement per unit u
            Ju = input_rotation(model, w)                # u' = Ju u at a held speed
            rows = {"displacement": (Pq, res),
                    "velocity": (Pq @ L, Pq @ Bz + res @ Ju),
                    "acceleration": (Pq @ L @ L, Pq @ (L @ Bz + Bz @ Ju) + res @ Ju @ Ju)}
        else:
            SR = S @ physical_basis(model, w)
            n = model.n
            A, B = model.first_order(w)
            zero = np.zeros_like(SR)
            rows = {"displacement": (np.hstack([SR, zero]), np.zeros_like(Ds)),
                    "velocity": (np.hstack([zero, SR]), np.zeros_like(Ds)),
                    "acceleration": (SR @ A[n:], SR @ B[n:])}
        for i, s in enumerate(self.sensors):
            Cs[i], Ds[i] = rows[s.quantity][0][i], rows[s.quantity][1][i]
        return Cs, Ds


def input_rotation(model: ReducedModel, omega_rad_s):
    """Ju (2 S, 2 S) = blockdiag(p_s Omega J), J = [[0, -1], [1, 0]]: u' = Ju u at a held speed [rad/s]."""
    S = model.n_sources
    Ju = np.zeros((2 * S, 2 * S))
    for s, e in enumerate(model.excitation):
        r = e.pole_multiple * float(omega_rad_s)
        Ju[2 * s + 1, 2 * s] = r
        Ju[2 * s, 2 * s + 1] = -r
    return Ju


def physical_basis(model: ReducedModel, omega_rad_s):
    """The basis from the model's coordinates to the physical mesh at a speed [rad/s].

    R (n_dof, n) with q_phys = R q for the second-order methods; P (2 n_dof, N) with
    [q; q']_phys ~ P z for ``cm``.  Speed-dependent bases (SDE, cm) are interpolated linearly
    between the table speeds and held outside, as the model's tables are.
    """
    method = model.method
    if method == "lumped":
        return np.eye(model.n)
    if method == "cb":
        return model.info["T"]
    if method == "static":
        return model.info["R"]
    table = model.eig_tables.P if method == "cm" else model.info["R"]
    if table.ndim == 2:
        return table
    i, t = interp_weights(model.speeds_rad_s, float(omega_rad_s))
    if table.shape[0] == 1:
        return table[0]
    return table[i] if t == 0.0 else (1.0 - t) * table[i] + t * table[i + 1]


def sensor_map(model: ReducedModel, rotor, sensors) -> SensorMap:
    """The :class:`SensorMap` of ``sensors`` (SensorSpec) on ``model``, built on the mesh of ``rotor``."""
    z = np.asarray(rotor.z_m)
    nodes = [int(np.argmin(np.abs(z - s.z_m))) for s in sensors]
    dofs = tuple(4 * i + _AXIS[s.axis] for i, s in zip(nodes, sensors))
    return SensorMap(tuple(sensors), dofs, tuple(float(z[i]) for i in nodes), model, rotor)


def sensor_map_of(spec, model: ReducedModel, sensors=None) -> SensorMap:
    """The sensor map of a model built by :func:`~rotor_twin.reduction.build_reduced` from ``spec``
    (its own mesh: the lumped model's element count, the model file's otherwise); ``sensors``
    default: the model file's ``sensors`` section."""
    n_el = model.info.get("n_elements") if model.method == "lumped" else None
    return sensor_map(model, build_rotor(spec, n_el), spec.sensors if sensors is None else sensors)


def sensor_tables(smap: SensorMap, speeds_rad_s):
    """(Cs, Ds) at each speed, shapes (g, n_sensors, N) and (g, n_sensors, 2 S)."""
    tabs = [smap.at(w) for w in np.asarray(speeds_rad_s, dtype=float)]
    return np.array([t[0] for t in tabs]), np.array([t[1] for t in tabs])
