"""Transient runs: the driveline's speed drives a shaft model, exactly as in the paper's case study.

The shaft bending does not feed back on the rotation (paper section 3), so a run is two passes
over the same fixed time grid: the driveline kernel produces speed and shaft angle, then the
shaft kernel (:mod:`rotor_twin.sim.kernel`) integrates the chosen model along them.  Both are
numba loops; compilation happens during the build and is excluded from ``wall_s``, as the
paper's TExec excludes Simscape's compilation.

Integrator: exact discretisation for a speed held over each step (zero-order hold), with the
200x excitation advanced exactly within the step (:mod:`rotor_twin.sim.discrete`), the one-step
maps tabulated on a speed grid and interpolated linearly.  It is unconditionally stable, so the
step is set by output resolution, not by the stiff bearing modes.
"""
from dataclasses import dataclass

import numpy as np

from ..config import ModelSpec
from ..driveline import WindSeries
from ..reduction import ReducedModel
from .stream import RunStats, run_transient

__all__ = ["TransientResult", "simulate"]


class _FromStats:
    """An attribute of the run's :class:`~rotor_twin.sim.stream.RunStats`, read through the result."""

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, result, owner=None):
        return self if result is None else getattr(result.stats, self.name)


@dataclass(frozen=True, eq=False)
class TransientResult:
    """A transient run of the driveline and one shaft model: its rows, and its :class:`RunStats`.

    The run's facts, peaks over every step and timing are those of ``stats`` (what a streamed
    run returns, :func:`rotor_twin.sim.stream.run_transient`), read through the result as well:
    ``method``, ``dof``, ``dt_s``, ``n_steps``, ``peak_max_n``, ``peak_min_n``,
    ``elastic_peak_max_n``, ``peak_speed_rad_s``, ``bearing_labels``, ``bearing_z_m``,
    ``dof_labels``, ``timing``, ``run_sim_ratio``, :meth:`bearing_peaks` and :meth:`summary`.

    Attributes
    ----------
    stats : RunStats
    t_s : ndarray, shape (k,)
        Output times (every ``decimate`` steps) [s].
    omega_rad_s, theta_rad, pitch_rad, gen_torque_n_m, power_w, wind_m_s : ndarray, shape (k,)
        Driveline outputs at ``t_s`` [rad/s, rad, rad, N m, W (electric), m/s].
    forces_n : ndarray, shape (k, 2 n_bearings)
        Total bearing forces K x + (D + beta K) x' (b1 fx, b1 fy, b2 fx, ...) at ``t_s`` [N].
    states_t_s, states : ndarray, shapes (k_q,), (k_q, 2 n)
        Modal (or physical) coordinates [q, q'] every ``decimate_states`` steps.
    """

    stats: RunStats
    t_s: np.ndarray
    omega_rad_s: np.ndarray
    theta_rad: np.ndarray
    pitch_rad: np.ndarray
    gen_torque_n_m: np.ndarray
    power_w: np.ndarray
    wind_m_s: np.ndarray
    forces_n: np.ndarray
    states_t_s: np.ndarray
    states: np.ndarray

    method = _FromStats()
    dof = _FromStats()
    dt_s = _FromStats()
    n_steps = _FromStats()
    peak_max_n = _FromStats()
    peak_min_n = _FromStats()
    elastic_peak_max_n = _FromStats()
    peak_speed_rad_s = _FromStats()
    bearing_labels = _FromStats()
    bearing_z_m = _FromStats()
    dof_labels = _FromStats()
    timing = _FromStats()
    run_sim_ratio = _FromStats()

    def bearing_peaks(self):
        """Per bearing (z order): dicts with z_m, fx_peak_n, fy_peak_n (:meth:`RunStats.bearing_peaks`)."""
        return self.stats.bearing_peaks()

    def summary(self):
        """The JSON summary of ``rotor-twin simulate`` (:meth:`RunStats.summary`)."""
        return self.stats.summary()


def simulate(spec: ModelSpec, method: str, dof=None, wind: WindSeries = None, t_end_s=None, dt_s=1e-3,
             decimate=1, decimate_states=10, model: ReducedModel = None, grid_step_rad_s=None,
             t0_s=0.0, elastic=True, progress=None, speed=None) -> TransientResult:
    """Run the driveline over ``wind`` and integrate the chosen shaft model along its speed.

    Parameters
    ----------
    spec : ModelSpec
        Needs a ``driveline`` section.
    method, dof
        See :func:`rotor_twin.reduction.build_reduced` (ignored when ``model`` is given).
    wind : WindSeries
    t_end_s : float
        End of the run [s] (default: the wind series' last sample).
    dt_s : float
        Fixed step of both passes [s].
    decimate, decimate_states : int
        Keep forces every ``decimate`` steps and states every ``decimate_states`` (0: none).
    elastic : bool
        Also track the elastic part K x of the bearing forces (17 % more work per step for SDE-20).
    progress : Progress, optional
        Report the shaft integration's progress (for a terminal).
    speed : HeldSpeed, optional
        Follow mode: integrate the shaft along this recorded speed instead of the driveline's
        (:mod:`rotor_twin.sim.follow`; ``wind`` may then be None).

    Returns
    -------
    TransientResult
    """
    keep = _Collect()
    stats = run_transient(spec, method, dof, wind, t_end_s=t_end_s, dt_s=dt_s, consumers=[keep], decimate=decimate,
                          decimate_states=decimate_states, model=model, grid_step_rad_s=grid_step_rad_s, t0_s=t0_s,
                          elastic=elastic, progress=progress, speed=speed)
    cols = keep.arrays(len(stats.bearing_labels), 2 * len(stats.dof_labels) if model is None else 2 * model.n)
    return TransientResult(stats=stats, **cols)


class _Collect:
    """A chunk consumer that keeps every row (what :func:`simulate` returns in memory)."""

    FIELDS = ("t_s", "omega_rad_s", "theta_rad", "pitch_rad", "gen_torque_n_m", "power_w", "wind_m_s", "forces_n",
              "states_t_s", "states")

    def __init__(self):
        self.parts = {k: [] for k in self.FIELDS}

    def __call__(self, chunk):
        for k in self.FIELDS:
            self.parts[k].append(np.array(getattr(chunk, k)))     # a compact copy, not a view of the chunk

    def arrays(self, m, n_state):
        empty = {"forces_n": np.zeros((0, m)), "states": np.zeros((0, n_state))}
        return {k: np.concatenate(v) if v else empty.get(k, np.zeros(0)) for k, v in self.parts.items()}
