"""Wind futures from the IEC Kaimal model (rotor_twin.driveline.turbulence), against the spectrum's own integrals."""
import numpy as np
from scipy.integrate import quad

from rotor_twin.driveline.turbulence import kaimal_futures, kaimal_length_scale_m, kaimal_psd

L = kaimal_length_scale_m(119.0)


def _rho(tau_s, v, period_s=600.0):
    """Autocorrelation of the Kaimal spectrum above 1 / period by quadrature (Wiener-Khinchin), per unit
    variance: a series of one period has no slower content, as IEC's sigma is a 10-minute statistic."""
    f = lambda x: kaimal_psd(x, v, 1.0, L)  # noqa: E731
    lo = 0.5 / period_s                          # the synthesis's lowest bin, at 1 / period, spans from here
    var = quad(f, lo, np.inf, limit=400)[0]
    return quad(f, lo, 200.0, weight="cos", wvar=2 * np.pi * tau_s, limit=800)[0] / var


def test_futures_start_at_the_wind_now_and_relax_to_the_mean_as_the_spectrum_says():
    """Gaussian conditioning: E[u(tau)] = V + rho(tau) (u0 - V), sd = sigma sqrt(1 - rho^2); rho by quadrature
    of eq. C.2 above 1 / (600 s); tolerance 0.03 in rho: 4 standard errors of 4000 members, and the quadrature
    against the discrete spectrum)."""
    v, sigma, u0 = 10.0, 1.8, 14.0
    u = kaimal_futures(u0, v, sigma, 121, 0.25, 4000, np.random.default_rng(7), period_s=600.0)
    np.testing.assert_allclose(u[:, 0], u0, atol=1e-6)
    for k in (20, 40, 120):                               # 5, 10, 30 s ahead
        rho = _rho(k * 0.25, v)
        assert abs((u[:, k].mean() - v) / (u0 - v) - rho) < 0.03
        assert abs(u[:, k].std() / sigma - np.sqrt(1 - rho ** 2)) < 0.03


def test_futures_are_deterministic_per_seed_and_condition_on_a_history():
    a = kaimal_futures(8.0, 9.0, 1.5, 50, 0.25, 4, np.random.default_rng([1, 2]))
    b = kaimal_futures(8.0, 9.0, 1.5, 50, 0.25, 4, np.random.default_rng([1, 2]))
    np.testing.assert_array_equal(a, b)
    hist_t = -np.arange(1.0, 11.0)
    h = kaimal_futures(8.0, 9.0, 1.5, 50, 0.25, 2000, np.random.default_rng(3), history_s=hist_t,
                       history_m_s=np.full(10, 8.0))
    p = kaimal_futures(8.0, 9.0, 1.5, 50, 0.25, 2000, np.random.default_rng(3))
    assert np.allclose(h[:, 0], 8.0, atol=1e-6)
    assert h[:, 20].std() < p[:, 20].std()                # more conditioning, less spread
