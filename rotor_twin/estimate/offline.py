"""The estimator over a recorded run, and its score against a known truth (issue 17, item 7).

What ``rotor-twin estimate`` runs after reading a bag: the samples on the filter's step grid (one
step per sample period, NaN where a sample is missing: that step only predicts), the shaft speed
at the steps and the shaft angle integrated from it as the driveline integrates its own
(:func:`shaft_angle`: trapezoidal, theta(t0) = 0 at the first speed sample), then

- the estimate: :class:`~.filter.KalmanEstimator` on :func:`~.tables.build_tables` of the plant on
  a speed grid covering the run;
- the open-loop twin: the same plant and one-step maps run without any sample (every step a
  prediction), from x = 0 and the nominal excitation, i.e. the nominal model driven by the model
  file's excitation, as the twin runs without the estimator.

:func:`nrmse` and :func:`source_errors` compare both with a truth (``/truth/*`` topics of a
``simulate --sensors`` run).
"""
from dataclasses import dataclass

import numpy as np

from .filter import FIELDS, EstimateBatch, KalmanEstimator
from .tables import NoiseSettings, build_tables, speed_grid

__all__ = ["shaft_angle", "OfflineRun", "run_offline", "nrmse", "source_errors", "CHUNK_STEPS"]

CHUNK_STEPS = 20000
"""Filter steps per call (progress is reported between calls)."""


def shaft_angle(t_ns, omega_rad_s, at_ns):
    """Shaft angle [rad] at times ``at_ns`` from speed samples (``t_ns`` int64 increasing, ``omega_rad_s``).

    theta_{j+1} = theta_j + dt (Omega_j + Omega_{j+1}) / 2 between speed samples (the driveline's
    own rule, exact for its piecewise-linear speed) with theta = 0 at ``t_ns[0]``; between samples
    the integral of the linear interpolation.  Times outside the samples: ValueError.
    """
    t = np.asarray(t_ns, dtype=np.int64)
    w = np.asarray(omega_rad_s, dtype=float)
    at = np.asarray(at_ns, dtype=np.int64)
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("/shaft_speed: needs at least 2 samples with increasing times")
    if at.size and (at.min() < t[0] or at.max() > t[-1]):
        raise ValueError(f"/shaft_speed: covers {t[0]} to {t[-1]} ns, samples asked from {at.min()} to {at.max()} ns")
    dt = np.diff(t - t[0]).astype(float) * 1e-9
    theta = np.concatenate([[0.0], np.cumsum(dt * 0.5 * (w[:-1] + w[1:]))])
    j = np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 2)
    h = (at - t[j]).astype(float) * 1e-9
    w_at = w[j] + (w[j + 1] - w[j]) * h / dt[j]
    return theta[j] + h * 0.5 * (w[j] + w_at), w_at


@dataclass(frozen=True)
class OfflineRun:
    """The estimate and the open-loop twin over K steps (:class:`~.filter.EstimateBatch` each), and the tables."""

    estimate: EstimateBatch
    open_loop: EstimateBatch
    tables: object


def _run(est, omega, theta, y, progress, done, total):
    parts = []
    for a in range(0, len(omega), CHUNK_STEPS):
        b = min(a + CHUNK_STEPS, len(omega))
        parts.append(est.run(omega[a:b], theta[a:b], y[a:b]))
        if progress is not None:
            progress.update(done + b, "")
    return EstimateBatch(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))


def run_offline(plant, dt_s, omega_rad_s, theta_rad, y, noise=None, variant="steady", settle_steps=0,
                grid_step_rad_s=0.25 * np.pi / 30, progress=None, gate_sigma=None) -> OfflineRun:
    """Estimate and open loop over K steps of ``dt_s`` [s].

    Parameters
    ----------
    plant : Plant
    omega_rad_s, theta_rad : (K,)
        Speed [rad/s] and shaft angle [rad] at the steps.
    y : (K, m)
        Samples [SI], NaN where a sensor has none (the step updates with the others).
    noise : NoiseSettings, optional
        Default ``NoiseSettings()``.
    grid_step_rad_s : float
        Spacing of the speed grid of the tables [rad/s] (covering the run's speeds).
    progress : Progress, optional
        Updated with the steps done of ``2 K`` (estimate, then open loop).
    gate_sigma : float, optional
        The estimate's per-sample gate (:class:`~.filter.KalmanEstimator`).
    """
    omega = np.ascontiguousarray(omega_rad_s, dtype=float)
    theta = np.ascontiguousarray(theta_rad, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    noise = NoiseSettings() if noise is None else noise
    tb = build_tables(plant, dt_s, speed_grid(float(omega.min()), float(omega.max()), grid_step_rad_s), noise)
    k = len(omega)
    est = _run(KalmanEstimator(tb, variant, omega[0], theta[0], settle_steps=settle_steps, gate_sigma=gate_sigma),
               omega, theta, y, progress, 0, 2 * k)
    loop = _run(KalmanEstimator(tb, "steady", omega[0], theta[0]), omega, theta, np.full_like(y, np.nan),
                progress, k, 2 * k)
    return OfflineRun(est, loop, tb)


def nrmse(estimate, truth):
    """RMS(estimate - truth) / RMS(truth) per column of (n, c) arrays [-] (NaN where the truth is all 0)."""
    e, t = np.asarray(estimate, dtype=float), np.asarray(truth, dtype=float)
    den = np.sqrt(np.mean(t ** 2, axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, np.sqrt(np.mean((e - t) ** 2, axis=0)) / den, np.nan)


def source_errors(batch: EstimateBatch, rows, excitation_n, theta_rad, orders):
    """Identified against true amplitude and phase of each source at the truth rows.

    Parameters
    ----------
    batch : EstimateBatch
    rows : (n,) int
        Filter steps of the truth rows.
    excitation_n : (n, 2 S)
        True F_x, F_y of each source [N] (F_s [cos phi_s, sin phi_s], phi_s = p_s theta + xi_s).
    theta_rad : (n,)
        Shaft angle at the rows [rad].
    orders : sequence of int

    Returns
    -------
    list of dict, one per source: the last row's ``amplitude_n``, ``amplitude_true_n``,
    ``amplitude_error`` (relative), ``amplitude_std_rel``, ``phase_rad``, ``phase_true_rad``,
    ``phase_error_rad`` (wrapped to (-pi, pi]) and ``phase_std_rad``.
    """
    out = []
    for s, p in enumerate(orders):
        fx, fy = excitation_n[-1, 2 * s], excitation_n[-1, 2 * s + 1]
        amp_true = float(np.hypot(fx, fy))
        xi_true = float(np.arctan2(fy, fx) - p * theta_rad[-1])
        k = int(rows[-1])
        amp, ph = float(batch.amplitude_n[k, s]), float(batch.phase_rad[k, s])
        err = float(np.angle(np.exp(1j * (ph - xi_true))))
        out.append({"amplitude_n": amp, "amplitude_true_n": amp_true,
                    "amplitude_error": amp / amp_true - 1.0 if amp_true > 0 else float("nan"),
                    "amplitude_std_rel": float(batch.amplitude_std_n[k, s]) / amp if amp > 0 else float("nan"),
                    "phase_rad": ph, "phase_true_rad": float(np.angle(np.exp(1j * xi_true))),
                    "phase_error_rad": err, "phase_std_rad": float(batch.phase_std_rad[k, s])})
    return out
