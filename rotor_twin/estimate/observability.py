"""Can the sensors see each source's amplitude?  The harmonic (PBH) test and its noise-limited std.

The amplitude states b_s rotate at the source's frequency nu = p_s Omega, eigenvalues
lambda = exp(+-i nu dt) on the unit circle, so they must be observable for the filter to exist
(the x states are damped, hence detectable).  By the PBH test they are observable iff the sensors'
steady-state response to the source at nu is not zero::

    g_s = Cs X + Ds U,   X = (lambda I - Phi)^-1 Gamma U,   U = F_s(Omega) [1, -i] on source s's columns

(u_s = Re(U e^{i phi}); y_k = Re(g_s (a_c + i a_s) e^{i phi_k})).  Over K = T / dt samples of
white noise R, the Fisher information of (a_c, a_s) is (K / 2) g^H R^-1 g I_2, so the Cramer-Rao
standard deviation of an amplitude factor after T seconds is sqrt(2 / (K g^H R^-1 g)).  This is
zero information at 0 rpm: a static force gives no acceleration.  Lourens et al. (2012) found the
drift of an unknown *arbitrary* input from accelerations alone for this reason (its zero-frequency
part is unobservable); a harmonic input of known frequency nu > 0 has none.
"""
import numpy as np

__all__ = ["harmonic_sensor_response", "amplitude_std_after"]


def harmonic_sensor_response(plant, omega_rad_s, dt_s):
    """g, shape (S, ms) complex: each sensor's steady-state phasor per unit amplitude factor of each source."""
    Phi, Gam = plant.step_maps(omega_rad_s, dt_s)
    Cs, Ds = plant.sensor_maps(omega_rad_s)
    amp = np.asarray(plant.source_amplitudes(omega_rad_s), dtype=float)
    N = Phi.shape[0]
    out = np.zeros((len(plant.orders), Cs.shape[0]), dtype=complex)
    for s, p in enumerate(plant.orders):
        U = amp[s] * np.array([1.0, -1.0j])
        lam = np.exp(1j * p * omega_rad_s * dt_s)
        X = np.linalg.solve(lam * np.eye(N) - Phi, Gam[:, 2 * s:2 * s + 2] @ U)
        out[s] = Cs @ X + Ds[:, 2 * s:2 * s + 2] @ U
    return out


def amplitude_std_after(plant, omega_rad_s, dt_s, horizon_s):
    """Cramer-Rao std of each source's amplitude factor after ``horizon_s`` [s] of samples.

    Returns
    -------
    ndarray, shape (S,)
        [-]; inf where the source is unobservable.
    """
    g = harmonic_sensor_response(plant, omega_rad_s, dt_s)
    w = 1.0 / np.asarray(plant.sensor_noise_std, dtype=float) ** 2
    info = 0.5 * (horizon_s / dt_s) * np.einsum("sm,m->s", np.abs(g) ** 2, w)
    with np.errstate(divide="ignore"):
        return np.where(info > 0, 1.0 / np.sqrt(np.maximum(info, 1e-300)), np.inf)
