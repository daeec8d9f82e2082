"""The augmented system on a speed grid, and its steady-state Kalman gains (discrete Riccati equation).

The states are z = [x, b] with b = [b_1; ...; b_S], b_s = R(phi_s) a_s: each source's unknown
cos/sin amplitude factors a_s = alpha_s [cos delta_s, sin delta_s] (alpha the amplitude factor, delta
the phase error against the model's xi_s; nominal a = [1, 0]) seen in the stationary frame, so that
u_s = F_s(Omega) b_s.  The a_s are random walks; with an isotropic walk (covariance q I_2) the
rotated walk of b is the same, so::

    z_{k+1} = [[Phi, Gamma diag(F_s)], [0, blockdiag R(p_s Omega dt)]] z_k + w_k,   y_k = [Cs, Ds diag(F_s)] z_k + v_k

is time-invariant at a constant speed, while the same filter written on a (the excitation's own
frame) would carry R(p theta_k) in its maps and never reach a steady state.  So the steady-state
gain of each grid speed is the optimal gain at that constant speed, and a = R(-phi) b is read out
exactly.  This is the choice documented in the issue (item 4): the rotation is put in the
transition, the phase is not scheduled.

Noise (the tuning rule, :class:`NoiseSettings`):

- R = diag(sensor_noise_std^2) from the sensors.
- Q_b = (amplitude_walk_per_sqrt_s^2 dt) I per source: the amplitude factor's random-walk rate
  [1/sqrt(s)], i.e. amplitude_walk x F_s(Omega) [N/sqrt(s)] in force.  It sets how fast the
  identification follows a change and how much it trusts the model: a walk of sigma lets the
  factor move by sigma sqrt(T) in T seconds.
- Q_x = model_error^2 sum_s F_s^2 Gamma_s Gamma_s^T + a floor: the one-step prediction error of the
  reduction, taken as an unmodelled force of relative size ``model_error`` entering where the
  excitation enters, white from step to step.  Rule: on healthy data of the twin the estimator is
  meant for, take the value at which the mean NIS is the number of sensors m (Bar-Shalom's
  consistency condition) -- the NIS falls as model_error grows (the filter trusts the model
  less) -- and check that the 10 s window means stay inside their 95 % chi-square band (about
  +-1 % of m at 2 kHz): a spread larger than the band says the model error is not white at
  that size, which no single value fixes.  Measured (``rotor-twin benchmark-estimator``; cm 40
  twin with the model file's sensor maps, lumped-mass 200-DOF truth on a 0.05 rpm table grid,
  case A, accelerometers x, y at bearings 2 and 3, 1e-4 m/s^2): mean NIS of 4 at constant 8.6 rpm
  3.44 (0.003), 3.87 (0.001), 3.99 (2e-4), 3.995 (0) (truth on the 0.25 rpm grid there); at 2e-4 on
  the 0.05 rpm truth 3.992 at 8.6 rpm, 4.007 / 4.008 / 4.005 in 600 s / 60 s / 600 s of turbulence at
  8 / 11 / 14 m/s, 93-100 % of the 10 s windows in band.  The default 2e-4 is that value for cm 40.
  An SDE 20 twin has a larger error of its own (a force bias at the excitation frequency, not white): its mean NIS
  stays at 4.3 however small model_error is, 4.08 at 0.001, 3.24 at 0.003 (8.6 rpm); its
  window means spread beyond the band at any value.  (The earlier default 0.003 was tuned with a
  cm sensor map up to 12 % off, test/estimate_util.accelerometer_map.)
- The truth's table grid matters as much: a lumped-mass truth on the kernel's default 0.25 rpm
  grid blends its tables linearly between grid speeds, and in turbulence that shows in the NIS
  (4.33 of 4 at 2e-4) while a finer grid for the filter changes nothing.

Identifiability (:mod:`.observability`): where the noise-limited standard deviation of an amplitude
factor after ``identify_horizon_s`` exceeds ``identify_max_std`` (near 0 rpm, where the harmonic
force gives no acceleration), the source is not identified at that grid speed: its walk is off
(Q_b = 0), its gain rows are zero (steady-state variant: the Riccati equation of x alone), and its
estimate is held.
"""
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from .observability import amplitude_std_after
from .plant import Plant, rotation

__all__ = ["NoiseSettings", "FilterTables", "build_tables", "subset_tables", "speed_grid", "steady_state_gain"]


@dataclass(frozen=True)
class NoiseSettings:
    """Process-noise tuning and the identification rule (module docstring).

    Attributes
    ----------
    model_error : float
        Relative one-step model error, >= 0 [-].
    amplitude_walk_per_sqrt_s : float
        Random-walk rate of each amplitude factor, > 0 [1/sqrt(s)].
    initial_amplitude_std : float
        Standard deviation of the initial amplitude factors (nominal a = [1, 0]), > 0 [-].
    identify_horizon_s, identify_max_std : float
        A source is identified at a speed if its noise-limited amplitude-factor std after this many
        seconds is below ``identify_max_std`` [s, -].
    """

    model_error: float = 2e-4
    amplitude_walk_per_sqrt_s: float = 0.002
    initial_amplitude_std: float = 0.5
    identify_horizon_s: float = 10.0
    identify_max_std: float = 0.01

    def __post_init__(self):
        for key, lo, strict in (("model_error", 0.0, False), ("amplitude_walk_per_sqrt_s", 0.0, True),
                                ("initial_amplitude_std", 0.0, True), ("identify_horizon_s", 0.0, True),
                                ("identify_max_std", 0.0, True)):
            v = getattr(self, key)
            if not (np.isfinite(v) and (v > lo if strict else v >= lo)):
                raise ValueError(f"{key}: must be finite and {'>' if strict else '>='} {lo}, got {v}")


@dataclass(frozen=True)
class FilterTables:
    """The augmented system and its steady-state filter at grid speeds ``start + j step``.

    n = N + 2S augmented states, m sensors, mf force rows, G grid speeds.

    Attributes
    ----------
    F : (G, n, n)        transition of z
    H : (G, m, n)        sensor map of z
    Hf : (G, mf, n)      force map of z [N]
    Q : (G, n, n)        process noise; R : (m, m) measurement noise
    K : (G, n, m)        steady-state (filter-form) gain: z+ = z- + K (y - H z-)
    P_prior, P_post : (G, n, n)   steady-state covariances before and after the update
    S_inv : (G, m, m)    inverse steady-state innovation covariance
    identified : (G, S) bool   sources identified at each grid speed
    amplitudes_n : (G, S)      F_s(Omega) [N]
    """

    dt_s: float
    grid_start_rad_s: float
    grid_step_rad_s: float
    n_x: int
    orders: tuple
    phases_rad: tuple
    F: np.ndarray
    H: np.ndarray
    Hf: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    K: np.ndarray
    P_prior: np.ndarray
    P_post: np.ndarray
    S_inv: np.ndarray
    identified: np.ndarray
    amplitudes_n: np.ndarray
    sensor_labels: tuple
    force_labels: tuple
    noise: NoiseSettings

    @property
    def n_grid(self):
        return self.F.shape[0]

    @property
    def n_aug(self):
        return self.F.shape[1]

    @property
    def n_sources(self):
        return len(self.orders)

    @property
    def speeds_rad_s(self):
        return self.grid_start_rad_s + self.grid_step_rad_s * np.arange(self.n_grid)

    def weights(self, omega_rad_s):
        """(j, t): blend (1 - t) table[j] + t table[j + 1]; clamped at the grid ends."""
        g = (float(omega_rad_s) - self.grid_start_rad_s) / self.grid_step_rad_s
        if self.n_grid == 1 or g <= 0.0:
            return 0, 0.0
        if g >= self.n_grid - 1:
            return self.n_grid - 2, 1.0
        j = int(g)
        return j, g - j


def speed_grid(min_speed_rad_s, max_speed_rad_s, step_rad_s):
    """Uniform grid from a multiple of ``step`` at or below min to one at or above max [rad/s] (>= 2 points)."""
    if not step_rad_s > 0:
        raise ValueError(f"grid step: must be > 0 rad/s, got {step_rad_s}")
    j0 = int(np.floor(max(min_speed_rad_s, 0.0) / step_rad_s + 1e-9))
    j1 = max(int(np.ceil(max_speed_rad_s / step_rad_s - 1e-9)), j0 + 1)
    return step_rad_s * np.arange(j0, j1 + 1)


def steady_state_gain(F, H, Q, R):
    """(K, P_prior, P_post, S) of the steady-state filter: P = F (P - P H^T S^-1 H P) F^T + Q, S = H P H^T + R."""
    P = sla.solve_discrete_are(F.T, H.T, Q, R)
    P = 0.5 * (P + P.T)
    S = H @ P @ H.T + R
    K = np.linalg.solve(S, H @ P).T
    Pp = P - K @ S @ K.T
    return K, P, 0.5 * (Pp + Pp.T), S


def _augment(plant: Plant, omega, dt_s, noise: NoiseSettings, identified):
    Phi, Gam = plant.step_maps(omega, dt_s)
    amp = np.asarray(plant.source_amplitudes(omega), dtype=float)
    Cs, Ds = plant.sensor_maps(omega)
    Cf, Df = plant.force_maps(omega)
    N, S = Phi.shape[0], len(plant.orders)
    scale = np.repeat(amp, 2)
    n = N + 2 * S
    F = np.zeros((n, n))
    F[:N, :N] = Phi
    F[:N, N:] = Gam * scale
    Q = np.zeros((n, n))
    for s, p in enumerate(plant.orders):
        F[N + 2 * s:N + 2 * s + 2, N + 2 * s:N + 2 * s + 2] = rotation(p * omega * dt_s)
        g = Gam[:, 2 * s:2 * s + 2] * amp[s]
        Q[:N, :N] += noise.model_error ** 2 * g @ g.T
        if identified[s]:
            sl = slice(N + 2 * s, N + 2 * s + 2)
            Q[sl, sl] = noise.amplitude_walk_per_sqrt_s ** 2 * dt_s * np.eye(2)
    floor = 1e-12 * max(float(np.max(np.diag(Q[:N, :N]))), 1e-300)
    Q[:N, :N] += floor * np.eye(N)
    H = np.hstack([Cs, Ds * scale])
    Hf = np.hstack([Cf, Df * scale])
    return F, H, Hf, Q, amp


def build_tables(plant: Plant, dt_s, speeds_rad_s, noise: NoiseSettings = NoiseSettings()) -> FilterTables:
    """Tabulate the augmented system and its steady-state filter at uniform ``speeds_rad_s`` [rad/s].

    Parameters
    ----------
    plant : Plant
    dt_s : float
        Filter step [s] (one sensor sample per step).
    speeds_rad_s : array-like
        Uniform grid (see :func:`speed_grid`), at least 2 points.
    noise : NoiseSettings
    """
    speeds = np.asarray(speeds_rad_s, dtype=float)
    if len(speeds) < 2 or not np.allclose(np.diff(speeds), speeds[1] - speeds[0], rtol=1e-9, atol=1e-12):
        raise ValueError("speeds_rad_s: must be a uniform grid of at least 2 speeds (see speed_grid)")
    R = np.diag(plant.sensor_noise_std ** 2)
    N, S = plant.n_states, len(plant.orders)
    rows = []
    ident = np.zeros((len(speeds), S), dtype=bool)
    for g, w in enumerate(speeds):
        std = amplitude_std_after(plant, w, dt_s, noise.identify_horizon_s)
        ident[g] = std < noise.identify_max_std
        F, H, Hf, Q, amp = _augment(plant, w, dt_s, noise, ident[g])
        rows.append((F, H, Hf, Q, *_steady_at(F, H, Q, R, ident[g], N), amp))
    F, H, Hf, Q, K, Pm, Pp, amp = (np.array(t) for t in zip(*rows))
    _fill_held(Pm, Pp, ident, N, noise.initial_amplitude_std)
    S_mat = np.einsum("gij,gjk,glk->gil", H, Pm, H) + R
    return FilterTables(dt_s=float(dt_s), grid_start_rad_s=float(speeds[0]),
                        grid_step_rad_s=float(speeds[1] - speeds[0]),
                        n_x=N, orders=tuple(plant.orders), phases_rad=tuple(plant.phases_rad), F=F, H=H, Hf=Hf, Q=Q,
                        R=R, K=K, P_prior=Pm, P_post=Pp, S_inv=np.linalg.inv(S_mat), identified=ident,
                        amplitudes_n=amp, sensor_labels=tuple(plant.sensor_labels),
                        force_labels=tuple(plant.force_labels), noise=noise)


def _steady_at(F, H, Q, R, ident, N):
    """(K, P_prior, P_post) of one grid speed: the Riccati equation of x and the identified sources' b
    (the held sources' rows and columns zero, filled by :func:`_fill_held`)."""
    n = F.shape[0]
    keep = np.r_[np.arange(N), N + np.flatnonzero(np.repeat(ident, 2))]
    K = np.zeros((n, H.shape[0]))
    Pm = np.zeros((n, n))
    Pp = np.zeros((n, n))
    sub = np.ix_(keep, keep)
    k, pm, pp, _ = steady_state_gain(F[sub], H[:, keep], Q[sub], R)
    K[keep] = k
    Pm[sub] = pm
    Pp[sub] = pp
    return K, Pm, Pp


def subset_tables(tables: FilterTables, mask) -> FilterTables:
    """The steady-state filter of the same system seen by a subset of its sensors (``mask`` (m,) bool).

    The maps, noise and identification are those of ``tables``; H, R and the sensor labels keep the
    sensors in ``mask``, and K, P_prior, P_post, S_inv solve the Riccati equation of that subset at
    every grid speed (what a stale sensor leaves: the steady state the exact filter reaches without it).
    """
    mask = np.asarray(mask, dtype=bool).reshape(-1)
    m = tables.H.shape[1]
    if mask.shape != (m,) or not mask.any():
        raise ValueError(f"mask: expected {m} booleans with at least one True, got {mask.tolist()}")
    rows = np.flatnonzero(mask)
    H, R = np.ascontiguousarray(tables.H[:, rows]), tables.R[np.ix_(rows, rows)]
    N = tables.n_x
    K, Pm, Pp = (np.array(t) for t in zip(*(_steady_at(tables.F[g], H[g], tables.Q[g], R, tables.identified[g], N)
                                            for g in range(tables.n_grid))))
    _fill_held(Pm, Pp, tables.identified, N, tables.noise.initial_amplitude_std)
    S_mat = np.einsum("gij,gjk,glk->gil", H, Pm, H) + R
    return replace(tables, H=H, R=R, K=K, P_prior=Pm, P_post=Pp, S_inv=np.linalg.inv(S_mat),
                   sensor_labels=tuple(tables.sensor_labels[i] for i in rows))


def _fill_held(Pm, Pp, ident, N, initial_std):
    """A source held at a grid speed keeps the b-covariance of the nearest grid speed where it is
    identified (the initial one if none): its estimate is no better than when last identified."""
    for s in range(ident.shape[1]):
        sl = slice(N + 2 * s, N + 2 * s + 2)
        good = np.flatnonzero(ident[:, s])
        for g in np.flatnonzero(~ident[:, s]):
            if len(good):
                src = good[np.argmin(np.abs(good - g))]
                Pm[g, sl, sl], Pp[g, sl, sl] = Pm[src, sl, sl], Pp[src, sl, sl]
            else:
                Pm[g, sl, sl] = Pp[g, sl, sl] = initial_std ** 2 * np.eye(2)
