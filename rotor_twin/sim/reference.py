"""Reference transient solution with scipy's implicit solvers (Radau or BDF, tight tolerances).

Used to validate the fast exact-discretisation integrator.  It integrates the same reduced model
through the same interface, with the full continuous equation including the angular-acceleration
term Omega' G q, the speed and angle taken from a given trajectory (linear interpolation of the
driveline's samples) and the exact analytic Jacobian.
"""
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..reduction import ReducedModel

__all__ = ["ReferenceResult", "reference_transient"]


@dataclass(frozen=True)
class ReferenceResult:
    """Bearing forces on a time grid.

    Attributes
    ----------
    t_s : ndarray, shape (k,)
    forces_n : ndarray, shape (k, m)
        Bearing forces (b1 fx, b1 fy, b2 fx, ...) at ``t_s``.
    peak_max_n : ndarray, shape (m,)
        Maximum of each force over ``t_s``.
    wall_s : float
        Wall time of the integration.
    nfev, njev : int
    """

    t_s: np.ndarray
    forces_n: np.ndarray
    peak_max_n: np.ndarray
    wall_s: float
    nfev: int
    njev: int


def reference_transient(model: ReducedModel, t_s, omega_rad_s, theta_rad, t_window=None, method="Radau",
                        rtol=1e-6, atol=None, include_angular_acceleration=True, x0=None) -> ReferenceResult:
    """Integrate ``model`` along a speed trajectory with :func:`scipy.integrate.solve_ivp`.

    Parameters
    ----------
    model : ReducedModel
    t_s, omega_rad_s, theta_rad : ndarray, shape (k,)
        The speed trajectory: time [s], speed [rad/s] and shaft angle [rad] samples.
    t_window : (float, float), optional
        Integrate only this time window (default: the whole trajectory), starting from ``x0``
        (default: rest).
    method, rtol, atol
        Passed to solve_ivp; ``atol`` defaults to rtol times a displacement scale of 1e-9 m.
    include_angular_acceleration : bool
        Keep the Omega' G q term of paper eq. (2).

    Returns
    -------
    ReferenceResult
        Forces sampled at the trajectory's own times inside the window.
    """
    t_s = np.asarray(t_s, dtype=float)
    om = np.asarray(omega_rad_s, dtype=float)
    th = np.asarray(theta_rad, dtype=float)
    alpha = np.gradient(om, t_s) if include_angular_acceleration else np.zeros_like(om)
    t0, t1 = (t_s[0], t_s[-1]) if t_window is None else t_window
    p = model.pole_multiples
    xi = np.array([e.phase_rad for e in model.excitation])
    n2 = model.n_states
    cache = {}

    def matrices(t):
        w = float(np.interp(t, t_s, om))
        a = float(np.interp(t, t_s, alpha))
        key = (w, a)
        if key not in cache:
            if len(cache) > 8:
                cache.clear()
            cache[key] = model.first_order(w, a) + (w,)
        return cache[key]

    def inputs(t, w):
        """u = [F_s cos phi_s, F_s sin phi_s for each source s] at time t and speed w."""
        phi = p * float(np.interp(t, t_s, th)) + xi
        amp = model.excitation_amplitude(w)
        return np.column_stack([amp * np.cos(phi), amp * np.sin(phi)]).ravel()

    def rhs(t, x):
        A, B, w = matrices(t)
        return A @ x + B @ inputs(t, w)

    def jac(t, x):
        return matrices(t)[0]

    if atol is None:
        atol = rtol * 1e-9
    x0 = np.zeros(n2) if x0 is None else np.asarray(x0, dtype=float)
    keep = (t_s >= t0) & (t_s <= t1)
    t_eval = t_s[keep]
    t_start = time.perf_counter()
    sol = solve_ivp(rhs, (t0, t1), x0, method=method, t_eval=t_eval, rtol=rtol, atol=atol, jac=jac,
                    max_step=1.0 / (4.0 * max(p.max() * om.max() / (2 * np.pi), 1.0)))
    wall = time.perf_counter() - t_start
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    forces = np.empty((len(sol.t), model.n_outputs))
    for k, (t, x) in enumerate(zip(sol.t, sol.y.T)):
        w = float(np.interp(t, t_s, om))
        ss = model.state_space(w)
        forces[k] = ss.C @ x + ss.D @ inputs(t, w)
    return ReferenceResult(sol.t, forces, forces.max(axis=0), wall, sol.nfev, sol.njev)
