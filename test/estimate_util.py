"""Small plants for the estimator tests: a two-DOF oscillator with a closed-form discretisation."""
from dataclasses import dataclass

import numpy as np


def sdof_phi(w, zeta, h):
    """Closed-form one-step map of q'' + 2 zeta w q' + w^2 q = f over h (underdamped)."""
    s = zeta * w
    wd = w * np.sqrt(1 - zeta ** 2)
    c, sn, e = np.cos(wd * h), np.sin(wd * h), np.exp(-s * h)
    return e * np.array([[c + s / wd * sn, sn / wd], [-w ** 2 / wd * sn, c - s / wd * sn]])


def rotating_gamma(A, Phi, B, nu, h):
    """Gamma of a rotating input u(s) = R(nu s) u_k: 2 Re[(i nu I - A)^-1 (e^{i nu h} I - Phi) B M], M = (I - iJ)/2."""
    n = A.shape[0]
    M = 0.5 * np.array([[1.0, 1.0j], [-1.0j, 1.0]])
    return 2.0 * np.real(np.linalg.solve(1j * nu * np.eye(n) - A, (np.exp(1j * nu * h) * np.eye(n) - Phi) @ B @ M))


@dataclass(frozen=True)
class TwoDofPlant:
    """A point mass m on springs kx, ky with dampers (damping ratio zeta), a rotating force F [cos, sin] of order p.

    x = [qx, qx', qy, qy'] (each axis an SDOF, closed form); sensors: accelerations x, y [m/s^2];
    "bearing" forces: k q + c q' per axis [N].
    """

    m: float = 100.0
    fx_hz: float = 3.0
    fy_hz: float = 4.5
    zeta: float = 0.03
    F: float = 50.0
    p: int = 1
    phase: float = 0.3
    noise: tuple = (1e-2, 2e-2)

    n_states = 4

    @property
    def orders(self):
        return (self.p,)

    @property
    def phases_rad(self):
        return (self.phase,)

    @property
    def sensor_labels(self):
        return ("ax", "ay")

    @property
    def sensor_noise_std(self):
        return np.array(self.noise)

    @property
    def force_labels(self):
        return ("b.fx", "b.fy")

    def _axes(self):
        return [(2 * np.pi * f, self.zeta) for f in (self.fx_hz, self.fy_hz)]

    def continuous(self):
        A = np.zeros((4, 4))
        B = np.zeros((4, 2))
        for i, (w, z) in enumerate(self._axes()):
            A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[0, 1], [-w ** 2, -2 * z * w]]
            B[2 * i + 1, i] = 1.0 / self.m
        return A, B

    def step_maps(self, omega, dt):
        A, B = self.continuous()
        Phi = np.zeros((4, 4))
        for i, (w, z) in enumerate(self._axes()):
            Phi[2 * i:2 * i + 2, 2 * i:2 * i + 2] = sdof_phi(w, z, dt)
        return Phi, rotating_gamma(A, Phi, B, self.p * omega, dt)

    def source_amplitudes(self, omega):
        return np.array([self.F])

    def sensor_maps(self, omega):
        A, B = self.continuous()
        return A[[1, 3]], B[[1, 3]]

    def force_maps(self, omega):
        Cf = np.zeros((2, 4))
        for i, (w, z) in enumerate(self._axes()):
            Cf[i, 2 * i:2 * i + 2] = [self.m * w ** 2, 2 * z * w * self.m]
        return Cf, np.zeros((2, 2))


def simulate_linear(tables, omega_rad_s, n_steps, z0, rng):
    """Samples of the augmented linear model itself at one speed, with its own Q and R (the filter's
    assumptions exactly).  Returns the true states z_k (K, n) at the sample times and the samples y_k (K, m)."""
    n = tables.n_aug
    j, t = tables.weights(omega_rad_s)
    F, H, Q = ((1 - t) * a[j] + t * a[j + 1] for a in (tables.F, tables.H, tables.Q))
    w, V = np.linalg.eigh(Q)
    Lq = V * np.sqrt(np.maximum(w, 0.0))
    Lr = np.linalg.cholesky(tables.R)
    W = rng.standard_normal((n_steps, n)) @ Lq.T
    zs = np.empty((n_steps, n))
    z = np.array(z0, dtype=float)
    for k in range(n_steps):
        zs[k] = z
        z = F @ z + W[k]
    Y = zs @ H.T + rng.standard_normal((n_steps, H.shape[0])) @ Lr.T
    return zs, Y


def accelerometer_map(rotor, bearings=(1, 2), axes=("x", "y")):
    """Sensor maps of accelerometers at bearing nodes, built from a model's own state space.

    An interim stand-in for the model file's ``sensors`` section (another branch adds it): the
    physical acceleration of a DOF d is the row of the physical coordinates' second derivative,
    q_d'' = r_d (A x + B u)[velocity rows], with r_d the model's map from its states to physical
    DOF d: the identity row (lumped mass), the right-vector table R(Omega) interpolated as the other
    tables (SDE), or the velocity rows of the state basis P(Omega) (cm, where z' = Lam z + Bz u).

    Returns
    -------
    sensors : callable ``(model, omega) -> (Cs (ms, N), Ds (ms, 2))``
    labels : tuple of str
    """
    from rotor_twin.reduction import interp_weights

    names = [rotor.bearings[b].name for b in bearings]
    dofs = [rotor.dof(rotor.bearing_nodes[b], a) for b in bearings for a in axes]
    labels = tuple(f"{nm}.a{a}" for nm in names for a in axes)
    nd = rotor.n_dof

    def lerp(tab, speeds, w):
        i, t = interp_weights(speeds, w)
        return tab[i] if len(tab) == 1 or t == 0 else (1 - t) * tab[i] + t * tab[i + 1]

    def sensors(model, w):
        ss = model.state_space(w)
        if model.method == "cm":
            Pv = lerp(model.eig_tables.P, model.speeds_rad_s, w)[nd:][dofs]
            return Pv @ ss.A, Pv @ ss.B
        n = model.n
        if model.method == "lumped":
            r = np.eye(n)[dofs]
        elif model.method == "sde":
            r = lerp(model.info["R"], model.speeds_rad_s, w)[dofs]
        else:
            raise ValueError(f"accelerometer_map: no physical map for method {model.method!r}")
        return r @ ss.A[n:], r @ ss.B[n:]

    return sensors, labels


def bearing_accelerometers(rotor, bearings=(1, 2), noise_std=1e-4):
    """SensorSpecs of x and y accelerometers at bearing nodes, named as accelerometer_map labels them."""
    from rotor_twin.config.sensors import SensorSpec
    return tuple(SensorSpec(f"{rotor.bearings[b].name}.a{a}", float(rotor.z_m[rotor.bearing_nodes[b]]), a,
                            "acceleration", noise_std, 2000.0) for b in bearings for a in ("x", "y"))


def harmonic_truth(model, sensors, omega, factor, phase_shift_rad):
    """Steady-state sensor and bearing-force phasors of ``model`` at ``omega`` [rad/s] with its excitation
    scaled by ``factor`` and turned by ``phase_shift_rad`` (signals are Re(phasor e^{i p theta}))."""
    (ex,) = model.excitation               # the one source of the shipped model
    ss = model.state_space(omega)
    U = factor * ex.amplitude_at(omega) * np.exp(1j * (ex.phase_rad + phase_shift_rad)) * np.array([1.0, -1.0j])
    X = np.linalg.solve(1j * ex.pole_multiple * omega * np.eye(ss.A.shape[0]) - ss.A, ss.B @ U)
    Cs, Ds = sensors(model, omega)
    return Cs @ X + Ds @ U, ss.C @ X + ss.D @ U
