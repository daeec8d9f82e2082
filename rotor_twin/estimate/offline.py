"""The open-loop twin beside an estimate, and the scores of both against a known truth (issue 17, item 7).

``rotor-twin estimate`` runs the live estimator itself over a bag (the code twin_node runs,
:mod:`rotor_twin.twin.lockstep`); beside it, :func:`open_loop` runs the same tables without any
sample (every step a prediction) from x = 0 and the nominal excitation, over the speeds and shaft
angles the estimator filtered: the nominal model driven by the model file's excitation, as the twin
runs without the estimator.  :func:`nrmse` and :func:`source_errors` compare both with a truth
(``/truth/*`` topics of a ``simulate --sensors`` run).
"""
from dataclasses import dataclass

import numpy as np

from .filter import FIELDS, EstimateBatch, KalmanEstimator
from .tables import NoiseSettings, build_tables, speed_grid

__all__ = ["open_loop", "concat_batches", "run_offline", "OfflineRun", "nrmse", "source_errors", "CHUNK_STEPS"]

CHUNK_STEPS = 20000
"""Filter steps per call of the open loop."""


def concat_batches(parts):
    """One :class:`~.filter.EstimateBatch` of consecutive batches."""
    return EstimateBatch(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))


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
    return concat_batches(parts)


def run_offline(plant, dt_s, omega_rad_s, theta_rad, y, noise=None, variant="steady", settle_steps=0,
                grid_step_rad_s=0.25 * np.pi / 30, progress=None, gate_sigma=None) -> OfflineRun:
    """Estimate and open loop over K steps of ``dt_s`` [s], from given speeds and angles.

    The benchmarks' path (a truth run in memory, its own speeds and angles); ``rotor-twin estimate``
    instead runs twin_node's estimator over a bag (:mod:`rotor_twin.twin.lockstep`).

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


def open_loop(tables, omega_rad_s, theta_rad) -> EstimateBatch:
    """The open-loop twin over K steps: ``tables`` without a sample, speeds (K,) [rad/s] and angles (K,) [rad]."""
    omega = np.ascontiguousarray(omega_rad_s, dtype=float)
    theta = np.ascontiguousarray(theta_rad, dtype=float)
    est = KalmanEstimator(tables, "steady", omega[0], theta[0])
    parts = []
    for a in range(0, len(omega), CHUNK_STEPS):
        w, th = omega[a:a + CHUNK_STEPS], theta[a:a + CHUNK_STEPS]
        parts.append(est.run(w, th, np.full((len(w), len(tables.sensor_labels)), np.nan)))
    return concat_batches(parts)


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
