"""IEC 61400-1 normal turbulence at hub height: its intensity, the Kaimal spectrum, and wind futures.

Formulas (IEC 61400-1 ed. 3, 2005 = ed. 4, 2019, where they agree):

- NTM standard deviation (sec. 6.3.1.3, eq. 11): sigma_1 = I_ref (0.75 V_hub + b), b = 5.6 m/s,
  with I_ref = 0.16 (class A), 0.14 (B), 0.12 (C); ed. 4 adds A+ = 0.18;
- longitudinal turbulence scale parameter (sec. 6.3.1, eq. 5): Lambda_1 = 0.7 z for z <= 60 m,
  42 m above;
- Kaimal spectrum of the longitudinal component (Annex C, eq. C.2 and Table C.1):
  f S_1(f) / sigma_1^2 = 4 f L_1 / V_hub / (1 + 6 f L_1 / V_hub)^(5/3), L_1 = 8.1 Lambda_1.

The load-case sweep synthesises whole series from them (:func:`rotor_twin.sweep.wind.ntm_wind`);
the twin's look-ahead draws *futures* that start at the wind measured now
(:func:`kaimal_futures`): for a stationary Gaussian process u with mean V and autocorrelation
rho, the process conditioned on u(0) = u_0 is V + rho(tau) (u_0 - V) + (xi(tau) - rho(tau) xi(0))
with xi an unconditioned realisation (the conditional mean plus a draw of the conditional
fluctuation; Gaussian conditioning, e.g. Rasmussen & Williams 2006, eq. A.6).
"""
import math

import numpy as np

from ..config import ConfigError

__all__ = ["TURBULENCE_I_REF", "NTM_B_M_S", "ntm_sigma_m_s", "kaimal_length_scale_m", "kaimal_psd",
           "kaimal_futures"]

TURBULENCE_I_REF = {"A+": 0.18, "A": 0.16, "B": 0.14, "C": 0.12}
NTM_B_M_S = 5.6


def _i_ref(turbulence_class):
    try:
        return TURBULENCE_I_REF[turbulence_class]
    except KeyError:
        raise ConfigError(f"--turbulence-class: {turbulence_class!r} is not one of "
                          f"{', '.join(TURBULENCE_I_REF)}") from None


def ntm_sigma_m_s(v_hub_m_s, turbulence_class="A"):
    """sigma_1 = I_ref (0.75 V_hub + 5.6 m/s) [m/s] (IEC 61400-1 eq. 11)."""
    return _i_ref(turbulence_class) * (0.75 * float(v_hub_m_s) + NTM_B_M_S)


def kaimal_length_scale_m(hub_height_m):
    """L_1 = 8.1 Lambda_1, Lambda_1 = 0.7 min(z, 60 m) [m] (IEC 61400-1 eq. 5, Table C.1)."""
    return 8.1 * 0.7 * min(float(hub_height_m), 60.0)


def kaimal_psd(f_hz, v_hub_m_s, sigma_m_s, length_m):
    """One-sided Kaimal spectrum S_1(f) [m^2/s^2/Hz] (IEC 61400-1 eq. C.2)."""
    f = np.asarray(f_hz, dtype=float)
    lv = length_m / v_hub_m_s
    return 4.0 * sigma_m_s ** 2 * lv / (1.0 + 6.0 * f * lv) ** (5.0 / 3.0)


def kaimal_futures(u0_m_s, mean_m_s, sigma_m_s, n_steps, dt_s, n_members, rng, length_m=None, period_s=None,
                   history_s=None, history_m_s=None):
    """Wind futures [m/s] that start at ``u0_m_s``: Kaimal turbulence about ``mean_m_s``, conditioned on now.

    Parameters
    ----------
    u0_m_s : float
        The wind now [m/s].
    mean_m_s, sigma_m_s : float
        Mean wind and the standard deviation of its turbulence [m/s] (mean >= 0.1 m/s is used).
    n_steps : int
        Samples of each future, at tau_k = k dt, k = 0 .. n_steps - 1 (tau_0 = 0: u0 itself).
    dt_s : float
        Their spacing [s].
    n_members : int
        Futures to draw.
    rng : numpy.random.Generator
        The draws' source (a seeded generator gives the same futures on any machine).
    length_m : float, optional
        Kaimal length scale L_1 [m] (default: a hub above 60 m, 340 m).
    period_s : float, optional
        Period of the spectral synthesis [s] (default: 20 times the futures' and the history's
        length, at least 600 s).  The draws have no content below 1 / period, as IEC's sigma_1 is a
        10-minute statistic (the sweep's series are scaled to it the same way).
    history_s, history_m_s : array_like, shape (h,), optional
        Earlier measurements to condition on as well: times before now (< 0) [s], rounded to the
        grid of ``dt_s``, and the wind then [m/s].

    Returns
    -------
    ndarray, shape (n_members, n_steps)
        Wind speeds, clipped at 0 [m/s].
    """
    if not (n_steps >= 1 and dt_s > 0.0 and n_members >= 1):
        raise ValueError("kaimal_futures: n_steps, dt_s and n_members must be positive")
    v = max(float(mean_m_s), 0.1)
    sigma = max(float(sigma_m_s), 0.0)
    length_m = kaimal_length_scale_m(119.0) if length_m is None else float(length_m)
    lag = np.zeros(1, dtype=np.int64)                      # conditioning points, in steps before now
    u_c = np.array([float(u0_m_s)])
    if history_s is not None and len(history_s):
        k = np.rint(-np.asarray(history_s, dtype=float) / dt_s).astype(np.int64)
        keep = k > 0
        k, uh = np.unique(k[keep], return_index=True)
        lag = np.concatenate((lag, k))
        u_c = np.concatenate((u_c, np.asarray(history_m_s, dtype=float)[keep][uh]))
    n_back = int(lag.max())
    span = n_back + n_steps
    T = max(20.0 * span * dt_s, 600.0) if period_s is None else float(period_s)
    n_fft = 2 * int(math.ceil(max(T / dt_s, 2.0 * span) / 2.0))
    df = 1.0 / (n_fft * dt_s)
    f = np.arange(n_fft // 2 + 1) * df
    psd = kaimal_psd(f, v, 1.0, length_m)
    psd[0] = psd[-1] = 0.0
    var = psd.sum() * df                               # the discrete spectrum's variance (per unit sigma^2)
    rho = np.fft.irfft(psd * df, n_fft)[:span + 1] * (n_fft / 2.0) / var   # its autocorrelation by lag
    amp = np.sqrt(2.0 * psd * df / var)
    phase = rng.uniform(0.0, 2.0 * np.pi, (n_members, f.size))
    xi = np.fft.irfft(amp * np.exp(1j * phase) * (n_fft / 2.0), n_fft, axis=1)[:, :span]
    # grid index n_back is now; the future is n_back .. n_back + n_steps - 1, the history before it
    pos = n_back - lag
    K_cc = rho[np.abs(lag[:, None] - lag[None, :])] + 1e-9 * np.eye(lag.size)
    K_fc = rho[np.abs(np.arange(n_steps)[:, None] + lag[None, :])]
    W = np.linalg.solve(K_cc, K_fc.T).T                 # (n_steps, c): the kriging weights
    mean_f = v + W @ (u_c - v)
    fluct = xi[:, n_back:n_back + n_steps] - xi[:, pos] @ W.T
    return np.maximum(mean_f + sigma * fluct, 0.0)
