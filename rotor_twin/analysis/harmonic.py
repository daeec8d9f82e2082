"""Steady-state response to the rotating excitation at fixed speeds (frequency-domain solve).

At constant speed Omega the force of source s, F_x = F_s cos(p_s Omega t + xi_s),
F_y = F_s sin(p_s Omega t + xi_s), is the real part of ``F_s e^{i xi_s} [1, -i] e^{i w t}`` with
w = p_s Omega, so the steady state of any :class:`~rotor_twin.reduction.ReducedModel`, in its
first-order form x' = A x + B u, is ``x_s = (i w I - A)^-1 B_s u_s`` (B_s: the source's two input
columns) and the bearing force phasors are ``C x_s + D_s u_s`` (for a second-order model this is
``q = (K - w^2 M + i w (C + Omega G))^-1 F_s u_s`` and ``(Yq + i w Yv) q``).  With one order their
moduli are the amplitudes (peak values over a cycle) that a transient run at that speed settles
to.  The system is linear, so sources of one order add as phasors; sources of different orders
add in time, and :attr:`HarmonicResult.amplitude_n` then sums the orders' moduli (the peak
a long run reaches when the orders' phases line up, an upper bound otherwise).
"""
from dataclasses import dataclass

import numpy as np

from ..reduction import ReducedModel
from ..units import RAD_S_TO_RPM

__all__ = ["HarmonicResult", "harmonic_response", "state_phasors", "source_input", "SensorHarmonic", "sensor_response"]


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
    orders : tuple of int
        The distinct source orders p, in first-appearance order.
    phasors_n : ndarray, shape (s, n_orders, 2 n_bearings), complex
        Total bearing force phasor of each order [N]: the force is Re(phasor e^{i p Omega t}).
    """

    speeds_rad_s: np.ndarray
    amplitude_n: np.ndarray
    elastic_amplitude_n: np.ndarray
    bearing_labels: tuple
    bearing_z_m: tuple
    orders: tuple = (1,)
    phasors_n: np.ndarray | None = None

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


def source_input(source, omega_rad_s):
    """Input phasor u_s = F_s(Omega) e^{i xi_s} [1, -i] of one source at a speed [rad/s], shape (2,)."""
    return source.amplitude_at(omega_rad_s) * np.exp(1j * source.phase_rad) * np.array([1.0, -1.0j])


def state_phasors(model: ReducedModel, omega_rad_s, ss=None):
    """Steady-state phasors of each order at one speed [rad/s].

    Returns (orders, x, u): the distinct orders (tuple), the state phasors x (n_orders, N) and the
    input phasors u (n_orders, 2 S) (each order's sources only, zero elsewhere), so that the
    state is Re(x e^{i p Omega t}) and any output map ``C x + D u`` gives an output's phasors.
    """
    ss = model.state_space(omega_rad_s) if ss is None else ss
    orders = tuple(dict.fromkeys(e.pole_multiple for e in model.excitation))
    xs = np.zeros((len(orders), ss.A.shape[0]), dtype=complex)
    us = np.zeros((len(orders), ss.B.shape[1]), dtype=complex)
    for j, p in enumerate(orders):
        lhs = 1j * (p * omega_rad_s) * np.eye(ss.A.shape[0]) - ss.A
        for s, e in enumerate(model.excitation):
            if e.pole_multiple != p:
                continue
            cols = slice(2 * s, 2 * s + 2)
            u = source_input(e, omega_rad_s)
            xs[j] += np.linalg.solve(lhs, ss.B[:, cols] @ u)
            us[j, cols] = u
    return orders, xs, us


def harmonic_response(model: ReducedModel, speeds_rad_s) -> HarmonicResult:
    """Steady-state bearing-force amplitudes of ``model`` at each speed [rad/s], every source."""
    speeds = np.atleast_1d(np.asarray(speeds_rad_s, dtype=float))
    amp, ela, pha = [], [], []
    orders = ()
    for w in speeds:
        ss = model.state_space(w)
        orders, xs, us = state_phasors(model, w, ss)
        y = np.array([ss.C @ x + ss.D @ u for x, u in zip(xs, us)])
        ye = np.array([ss.Ce @ x + ss.De @ u for x, u in zip(xs, us)])
        pha.append(y)
        amp.append(np.abs(y).sum(axis=0))
        ela.append(np.abs(ye).sum(axis=0))
    return HarmonicResult(speeds, np.array(amp), np.array(ela), model.bearing_labels, model.bearing_z_m,
                          orders=orders, phasors_n=np.array(pha))


@dataclass(frozen=True)
class SensorHarmonic:
    """Steady-state sensor readings over speed (see :func:`sensor_response`).

    Attributes
    ----------
    speeds_rad_s : ndarray, shape (s,)
    orders : tuple of int
    phasors : ndarray, shape (s, n_orders, n_sensors), complex
        Reading of each sensor per order [m, m/s or m/s^2]: Re(phasor e^{i p Omega t}).
    amplitude : ndarray, shape (s, n_sensors)
        Sum over the orders of the moduli (peak over a cycle for one order).
    labels : tuple of str
    """

    speeds_rad_s: np.ndarray
    orders: tuple
    phasors: np.ndarray
    amplitude: np.ndarray
    labels: tuple

    def rms(self):
        """RMS of each sensor's steady reading, shape (s, n_sensors): sqrt(sum |phasor|^2 / 2) over orders."""
        return np.sqrt(0.5 * (np.abs(self.phasors) ** 2).sum(axis=1))


def sensor_response(smap, speeds_rad_s) -> SensorHarmonic:
    """Steady-state readings of the sensors of ``smap`` (a :class:`~rotor_twin.reduction.sensors.SensorMap`)
    at each speed [rad/s]: y = Cs x + Ds u with the phasors of :func:`state_phasors`."""
    speeds = np.atleast_1d(np.asarray(speeds_rad_s, dtype=float))
    out, orders = [], ()
    for w in speeds:
        orders, xs, us = state_phasors(smap.model, w)
        Cs, Ds = smap.at(w)
        out.append(np.array([Cs @ x + Ds @ u for x, u in zip(xs, us)]))
    ph = np.array(out)
    return SensorHarmonic(speeds, orders, ph, np.abs(ph).sum(axis=1), smap.labels)
