"""The open-loop twin beside an estimate, and the scores of both against a known truth (issue 17, item 7).

``rotor-twin estimate`` runs the live estimator itself over a bag (the code twin_node runs,
:mod:`rotor_twin.twin.lockstep`); beside it, :func:`open_loop` runs the same tables without any
sample (every step a prediction) from x = 0 and the nominal excitation, over the speeds and shaft
angles the estimator filtered: the nominal model driven by the model file's excitation, as the twin
runs without the estimator.  :func:`nrmse` and :func:`source_errors` compare both with a truth
(``/truth/*`` topics of a ``simulate --sensors`` run).
"""
import numpy as np

from .filter import FIELDS, EstimateBatch, KalmanEstimator

__all__ = ["open_loop", "concat_batches", "nrmse", "source_errors", "CHUNK_STEPS"]

CHUNK_STEPS = 20000
"""Filter steps per call of the open loop."""


def concat_batches(parts):
    """One :class:`~.filter.EstimateBatch` of consecutive batches."""
    return EstimateBatch(*(np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS))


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
