"""IEC 61400-1 normal turbulence (NTM) at hub height, and the Rayleigh wind-speed distribution.

The turbulence formulas live in :mod:`rotor_twin.driveline.turbulence` (the twin's look-ahead draws
its wind futures from them too) and are re-exported here.  Formulas (IEC 61400-1 ed. 3, 2005 = ed. 4,
2019, where they agree):

- NTM standard deviation (sec. 6.3.1.3, eq. 11): sigma_1 = I_ref (0.75 V_hub + b), b = 5.6 m/s,
  with I_ref = 0.16 (class A), 0.14 (B), 0.12 (C); ed. 4 adds A+ = 0.18;
- longitudinal turbulence scale parameter (sec. 6.3.1, eq. 5): Lambda_1 = 0.7 z for z <= 60 m,
  42 m above;
- Kaimal spectrum of the longitudinal component (Annex C, eq. C.2 and Table C.1):
  f S_1(f) / sigma_1^2 = 4 f L_1 / V_hub / (1 + 6 f L_1 / V_hub)^(5/3), L_1 = 8.1 Lambda_1;
- Rayleigh distribution of the 10-min mean at hub height (sec. 6.3.1.1, eq. 8):
  P_R(V < v) = 1 - exp(-pi (v / (2 V_ave))^2), V_ave = 10, 8.5, 7.5 m/s for wind classes I, II, III.

The hub-height series is synthesised by the spectral (random-phase) method, as Veers' method
reduces to for one point: u(t) = V_hub + sum_j sqrt(2 S_1(f_j) df) cos(2 pi f_j t + phi_j),
f_j = j / T, phi_j uniform, by an inverse real FFT.  The fluctuation is then scaled so that its
standard deviation is sigma_1 exactly (the standard gives sigma_1 as the standard deviation of
the series; the discrete sum alone misses the spectrum below 1/T).  One point stands in for the
rotor-effective wind, which the driveline then low-passes (the rotor filter, 5 s by default).
A seed gives the same series on any machine (numpy's PCG64 and pocketfft are deterministic).
"""
import math

import numpy as np

from ..config import ConfigError
from ..driveline.turbulence import TURBULENCE_I_REF, kaimal_length_scale_m, kaimal_psd, ntm_sigma_m_s

__all__ = ["TURBULENCE_I_REF", "WIND_CLASS_V_AVE_M_S", "ntm_sigma_m_s", "kaimal_length_scale_m", "kaimal_psd",
           "ntm_wind", "rayleigh_cdf", "rayleigh_bin_probabilities"]

WIND_CLASS_V_AVE_M_S = {"I": 10.0, "II": 8.5, "III": 7.5}


def ntm_wind(v_hub_m_s, duration_s, dt_s, seed, turbulence_class="A", hub_height_m=119.0):
    """Hub-height longitudinal wind [m/s] on t_k = k dt, k = 0 .. n-1, n = ceil(T / dt) + 1.

    Returns
    -------
    t_s, wind_m_s : ndarray, shape (n,)
        Times [s] and wind speed, clipped at 0 [m/s].
    """
    if not (v_hub_m_s > 0.0 and duration_s > 0.0 and dt_s > 0.0):
        raise ConfigError("wind: V_hub, duration and dt must be > 0")
    n = int(math.ceil(duration_s / dt_s)) + 1
    n_fft = n if n % 2 == 0 else n + 1
    sigma = ntm_sigma_m_s(v_hub_m_s, turbulence_class)
    length = kaimal_length_scale_m(hub_height_m)
    df = 1.0 / (n_fft * dt_s)
    f = np.arange(n_fft // 2 + 1) * df
    amp = np.sqrt(2.0 * kaimal_psd(f, v_hub_m_s, sigma, length) * df)
    amp[0] = 0.0
    amp[-1] = 0.0
    rng = np.random.default_rng([int(seed), int(round(v_hub_m_s * 1000))])
    phase = rng.uniform(0.0, 2.0 * np.pi, f.size)
    u = np.fft.irfft(amp * np.exp(1j * phase) * (n_fft / 2.0), n_fft)[:n]
    u = u - u.mean()
    u *= sigma / u.std()
    return np.arange(n) * dt_s, np.maximum(v_hub_m_s + u, 0.0)


def rayleigh_cdf(v_m_s, v_ave_m_s):
    """P(V < v) = 1 - exp(-pi (v / (2 V_ave))^2) (IEC 61400-1 eq. 8)."""
    v = np.asarray(v_m_s, dtype=float)
    return 1.0 - np.exp(-np.pi * (v / (2.0 * v_ave_m_s)) ** 2)


def rayleigh_bin_probabilities(centres_m_s, v_ave_m_s):
    """Probability of each wind-speed bin: edges halfway between the centres, the outer bins as
    wide as their neighbours (a single bin: +-1 m/s).  Time outside the bins is not counted."""
    c = np.asarray(centres_m_s, dtype=float)
    if c.size == 1:
        edges = np.array([c[0] - 1.0, c[0] + 1.0])
    else:
        mid = 0.5 * (c[1:] + c[:-1])
        edges = np.concatenate(([c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]))
    edges = np.maximum(edges, 0.0)
    return np.diff(rayleigh_cdf(edges, v_ave_m_s))
