"""Filter consistency: windowed NIS against chi-square bounds, and the NEES.

For a consistent filter the innovations are white with covariance S, so the sum of the NIS over a
window of w steps with m sensors is chi-square with w m degrees of freedom (Bar-Shalom, Li and
Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001, section 5.4); with
partial rows (d_k samples used at step k) it is chi-square with sum d_k.
"""
import numpy as np
from scipy import stats

__all__ = ["nis_bounds", "window_nis_fraction", "nees"]


def nis_bounds(window_steps, n_sensors, confidence=0.95):
    """(lo, hi) two-sided bounds of the *mean* NIS over a window of ``window_steps`` samples [-]."""
    dof = int(window_steps) * int(n_sensors)
    a = 0.5 * (1.0 - confidence)
    return float(stats.chi2.ppf(a, dof) / window_steps), float(stats.chi2.ppf(1.0 - a, dof) / window_steps)


def window_nis_fraction(nis, window_steps, n_sensors, confidence=0.95, dof=None):
    """Fraction of whole windows whose mean NIS lies inside :func:`nis_bounds`, and the window means.

    Without ``dof`` every used sample has ``n_sensors`` degrees of freedom and windows with any
    unused sample (NaN) are left out.  With ``dof`` (K,) int (``EstimateBatch.nis_dof``: partial
    rows), a window's NIS sum is chi-square with the sum D of its samples' dof (NaN samples have 0),
    judged against its own two-sided bounds; the means are then per degree of freedom (sum / D, 1 for
    a consistent filter), and windows with D = 0 are left out.

    Returns
    -------
    fraction : float
    means : ndarray, shape (n_windows,)
    """
    nis = np.asarray(nis, dtype=float)
    w = int(window_steps)
    k = len(nis) // w
    if dof is not None:
        d = np.asarray(dof, dtype=np.int64).reshape(-1)
        if d.shape != nis.shape:
            raise ValueError(f"dof: {d.shape} values for {nis.shape} NIS samples")
        sums = np.where(d > 0, nis, 0.0)[:k * w].reshape(k, w).sum(axis=1)
        D = d[:k * w].reshape(k, w).sum(axis=1)
        ok = D > 0
        if not ok.any():
            return float("nan"), np.empty(0)
        a = 0.5 * (1.0 - confidence)
        inside = (sums[ok] >= stats.chi2.ppf(a, D[ok])) & (sums[ok] <= stats.chi2.ppf(1.0 - a, D[ok]))
        return float(np.mean(inside)), sums[ok] / D[ok]
    means = nis[:k * w].reshape(k, w).mean(axis=1)
    means = means[np.isfinite(means)]
    lo, hi = nis_bounds(w, n_sensors, confidence)
    if len(means) == 0:
        return float("nan"), means
    return float(np.mean((means >= lo) & (means <= hi))), means


def nees(errors, covariances):
    """Normalised estimation-error squared e^T P^-1 e per step: errors (K, n), covariances (K, n, n) or (n, n)."""
    e = np.asarray(errors, dtype=float)
    P = np.asarray(covariances, dtype=float)
    if P.ndim == 2:
        return np.einsum("ki,ki->k", e, np.linalg.solve(P, e.T).T)
    return np.einsum("ki,ki->k", e, np.linalg.solve(P, e[:, :, None])[:, :, 0])
