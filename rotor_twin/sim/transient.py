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
import time
from dataclasses import dataclass, field

import numpy as np

from ..config import ModelSpec
from ..driveline import WindSeries
from ..reduction import ReducedModel
from ..units import RAD_S_TO_RPM
from .discrete import DiscreteShaft
from .stepper import ShaftStepper, excitation_phases

__all__ = ["TransientResult", "ShaftRun", "run_shaft", "simulate", "warm_up"]


@dataclass(frozen=True, eq=False)
class ShaftRun:
    """Output of the shaft kernel along a trajectory.

    Attributes
    ----------
    forces_n : ndarray, shape (k_out, m)
        Bearing forces every ``decimate`` steps (rows b1 fx, b1 fy, ...).
    states : ndarray, shape (k_q, 2 n)
        [q, q'] every ``decimate_states`` steps (0 rows if not kept).
    peak_max_n, peak_min_n, peak_abs_n : ndarray, shape (m,)
        Maximum, minimum and largest magnitude of each force over every step.
    wall_s : float
        Kernel wall time.
    """

    forces_n: np.ndarray
    states: np.ndarray
    peak_max_n: np.ndarray
    peak_min_n: np.ndarray
    peak_abs_n: np.ndarray
    final_state: np.ndarray
    wall_s: float


def run_shaft(disc: DiscreteShaft, omega_rad_s, theta_rad, x0=None, decimate=1, decimate_states=0,
              levels=128, progress=None, stepper: ShaftStepper = None) -> ShaftRun:
    """Integrate a discretised shaft model along (omega_k, theta_k) samples on its time step.

    ``theta_rad`` is the absolute shaft angle (each source's phase is p_s theta + xi_s,
    :func:`~rotor_twin.sim.stepper.excitation_phases`).  ``progress`` (a
    :class:`~rotor_twin.progress.Progress` over 100) runs the kernel in 50 chunks and reports
    between them; the result is the same (the chunks hand over the state).  A ``stepper``
    continues from its state (give no ``x0``) and keeps its running peaks, so a run in
    chunks hands it from one to the next.
    """
    om = np.ascontiguousarray(omega_rad_s, dtype=float)
    ph = excitation_phases(disc.model.excitation, theta_rad)
    k = om.shape[0]
    if stepper is None:
        stepper = ShaftStepper(disc)
        if x0 is not None:
            stepper.reset(np.array(x0, dtype=float))
    elif x0 is not None:
        raise ValueError("run_shaft: give x0 or a stepper, not both")
    y = np.zeros(((k + decimate - 1) // decimate if decimate else 0, disc.m))
    q = np.zeros(((k + decimate_states - 1) // decimate_states, 2 * disc.n) if decimate_states else (0, 2 * disc.n))
    dy, dq = max(decimate, 1), max(decimate_states, 1)
    t0 = time.perf_counter()
    if progress is None:
        stepper.integrate(om, ph, y, q, dy, dq, levels)
    else:
        step = -(-k // 50)
        step = -(-step // (dy * dq)) * dy * dq          # chunk boundaries on both output grids
        for a in range(0, k, step):
            b = min(a + step, k)
            stepper.integrate(om[a:b], ph[a:b], y[a // dy:] if y.shape[0] else y, q[a // dq:] if q.shape[0] else q,
                              dy, dq, levels)
            progress.update(int(100 * b / k))
    wall = time.perf_counter() - t0
    return ShaftRun(y, q, stepper.peak_max_n, stepper.peak_min_n, stepper.peak_abs_n, stepper.x, wall)


def warm_up(disc: DiscreteShaft):
    """Compile (or load from cache) the shaft kernel with this model's array types."""
    run_shaft(disc, np.zeros(3), np.zeros(3), decimate=1, decimate_states=1)


@dataclass(frozen=True, eq=False)
class TransientResult:
    """A transient run of the driveline and one shaft model.

    Attributes
    ----------
    t_s : ndarray, shape (k,)
        Output times (every ``decimate`` steps).
    omega_rad_s, pitch_rad, gen_torque_n_m, power_w, wind_m_s : ndarray, shape (k,)
        Driveline outputs at ``t_s`` (power is electric).
    forces_n : ndarray, shape (k, 2 n_bearings)
        Total bearing forces K x + (D + beta K) x' (b1 fx, b1 fy, b2 fx, ...) at ``t_s``.
    peak_max_n : ndarray, shape (2 n_bearings,)
        Maximum of each total force over every step of the run (the paper's metric).
    elastic_peak_max_n : ndarray, shape (2 n_bearings,)
        Maximum of the elastic part K x alone (kept to test the case study's hypothesis about
        which force the paper plots).
    states_t_s, states : ndarray, shapes (k_q,), (k_q, 2 n)
        Modal (or physical) coordinates [q, q'].
    timing : dict
        ``build_s`` (model build, reduction, discretisation and JIT), ``wall_s`` (driveline +
        shaft integration), ``driveline_s``, ``shaft_s``, ``sim_s``.
    """

    method: str
    dof: int
    dt_s: float
    t_s: np.ndarray
    omega_rad_s: np.ndarray
    theta_rad: np.ndarray
    pitch_rad: np.ndarray
    gen_torque_n_m: np.ndarray
    power_w: np.ndarray
    wind_m_s: np.ndarray
    forces_n: np.ndarray
    peak_max_n: np.ndarray
    peak_min_n: np.ndarray
    elastic_peak_max_n: np.ndarray
    states_t_s: np.ndarray
    states: np.ndarray
    bearing_labels: tuple
    bearing_z_m: tuple
    dof_labels: tuple
    timing: dict = field(default_factory=dict)

    @property
    def run_sim_ratio(self):
        return self.timing["wall_s"] / self.timing["sim_s"]

    def bearing_peaks(self):
        """Per bearing (z order): dicts with z_m, fx_peak_n, fy_peak_n (maximum over the run)."""
        return [{"name": self.bearing_labels[2 * b].split(".")[0], "z_m": z,
                 "fx_peak_n": float(self.peak_max_n[2 * b]), "fy_peak_n": float(self.peak_max_n[2 * b + 1]),
                 **({"fx_elastic_peak_n": float(self.elastic_peak_max_n[2 * b]),
                     "fy_elastic_peak_n": float(self.elastic_peak_max_n[2 * b + 1])}
                    if np.isfinite(self.elastic_peak_max_n[2 * b]) else {})}
                for b, z in enumerate(self.bearing_z_m)]

    def summary(self):
        """The JSON summary of ``rotor-twin simulate``."""
        return {"method": self.method, "dof": self.dof, "dt_s": self.dt_s, "sim_s": self.timing["sim_s"],
                "build_s": self.timing["build_s"], "wall_s": self.timing["wall_s"],
                "driveline_wall_s": self.timing["driveline_s"], "shaft_wall_s": self.timing["shaft_s"],
                "run_sim_ratio": self.run_sim_ratio, "peak_speed_rpm": float(self.omega_rad_s.max() * RAD_S_TO_RPM),
                "bearings": self.bearing_peaks()}


def simulate(spec: ModelSpec, method: str, dof=None, wind: WindSeries = None, t_end_s=None, dt_s=1e-3,
             decimate=1, decimate_states=10, model: ReducedModel = None, grid_step_rad_s=None,
             t0_s=0.0, elastic=True, progress=None) -> TransientResult:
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

    Returns
    -------
    TransientResult
    """
    from .stream import run_transient
    keep = _Collect()
    stats = run_transient(spec, method, dof, wind, t_end_s=t_end_s, dt_s=dt_s, consumers=[keep], decimate=decimate,
                          decimate_states=decimate_states, model=model, grid_step_rad_s=grid_step_rad_s, t0_s=t0_s,
                          elastic=elastic, progress=progress)
    cols = keep.arrays(len(stats.bearing_labels), 2 * len(stats.dof_labels) if model is None else 2 * model.n)
    return TransientResult(
        method=stats.method, dof=stats.dof, dt_s=stats.dt_s, **cols, peak_max_n=stats.peak_max_n,
        peak_min_n=stats.peak_min_n, elastic_peak_max_n=stats.elastic_peak_max_n, bearing_labels=stats.bearing_labels,
        bearing_z_m=stats.bearing_z_m, dof_labels=stats.dof_labels, timing=stats.timing)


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
