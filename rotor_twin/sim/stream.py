"""Transient runs in chunks: memory bounded by the chunk, not by the simulated time.

:func:`run_transient` runs the driveline and the shaft model over the same fixed grid as
:func:`rotor_twin.sim.transient.simulate`, ``chunk_steps`` steps at a time, and hands each chunk's
rows (at the output decimation) to a list of consumers: callables ``consumer(chunk)`` taking a
:class:`Chunk`.  A file writer (:mod:`rotor_twin.sim.writers`), a collector for an in-memory
:class:`~rotor_twin.sim.transient.TransientResult`, or a running fatigue counter plug in the
same way.  What the JSON summary needs (peaks over every step, the peak speed, timing) is kept
running in :class:`RunStats`; nothing per step outlives its chunk.

Two passes over the driveline: the first keeps only the speed range, which the shaft model's
speed grid must cover before the first shaft step (:func:`~rotor_twin.sim.discrete.discretize`);
the second feeds the shaft kernel chunk by chunk (the driveline costs a few percent of a run).
A run that fits in one chunk runs the driveline once.  In follow mode (``speed``: a recorded
shaft speed, :mod:`rotor_twin.sim.follow`) the recorded speed takes the driveline's place in both
passes.  Chunking does not change a number: the driveline and shaft states are handed over
between chunks, and the chunk length is a multiple of both output decimations.
"""
import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..config import ConfigError, ModelSpec
from ..driveline import DrivelineBatch, WindSeries, simulate_driveline
from ..driveline.params import DrivelineParams
from ..reduction import ReducedModel, build_reduced
from ..units import RAD_S_TO_RPM
from .discrete import discretize
from .follow import HeldSpeed, follow_chunks
from .shaft import run_shaft, warm_up
from .stepper import ShaftStepper

__all__ = ["Chunk", "RunStats", "run_transient", "check_end_time", "CHUNK_STEPS", "MAX_T_END_S"]

CHUNK_STEPS = 1 << 16
"""Steps per chunk (65.5 s at 1 ms): about 20 MB of working arrays for the default model."""

MAX_T_END_S = 1e7
"""Longest run [s] (116 days; the scenario files' limit too)."""


@dataclass(frozen=True, eq=False)
class Chunk:
    """One chunk of a run at the output decimation; arrays have shape (k,) unless stated.

    Attributes
    ----------
    t_s, omega_rad_s, theta_rad, pitch_rad, gen_torque_n_m, power_w, wind_m_s : ndarray
        Driveline outputs [s, rad/s, rad, rad, N m, W (electric), m/s].
    forces_n : ndarray, shape (k, 2 n_bearings)
        Total bearing forces (b1 fx, b1 fy, b2 fx, ...) [N].
    states_t_s, states : ndarray, shapes (k_q,), (k_q, 2 n)
        [q, q'] every ``decimate_states`` steps (0 rows when not kept).
    first_step : int
        Global step index of the chunk's first step.
    """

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
    first_step: int


@dataclass(eq=False)
class RunStats:
    """Everything a run keeps besides its chunks: model facts, running peaks and timing.

    Attributes
    ----------
    method, dof, dt_s, n_steps
        The shaft model (as :func:`rotor_twin.reduction.build_reduced` names and counts it), the
        step [s] and the number of steps.
    bearing_labels, bearing_z_m, dof_labels : tuple
        Output labels (b1 fx, b1 fy, b2 fx, ...), bearing positions [m], state labels.
    peak_max_n, peak_min_n : ndarray, shape (2 n_bearings,)
        Maximum and minimum of each total bearing force over every step of the run (the paper's
        metric) [N].
    elastic_peak_max_n : ndarray, shape (2 n_bearings,)
        Maximum of the elastic part K x alone (NaN when not tracked; kept to test the case
        study's hypothesis about which force the paper plots) [N].
    peak_speed_rad_s : float
        Highest shaft speed over every step [rad/s].
    timing : dict
        ``build_s`` (model build, reduction, discretisation and JIT), ``wall_s`` (driveline +
        shaft integration), ``driveline_s``, ``shaft_s``, ``sim_s``, ``speed_range_s``, and
        ``table_bytes``, ``grid_step_rad_s``, ``chunk_steps``.
    """

    method: str
    dof: int
    dt_s: float
    n_steps: int
    bearing_labels: tuple
    bearing_z_m: tuple
    dof_labels: tuple
    peak_max_n: np.ndarray
    peak_min_n: np.ndarray
    elastic_peak_max_n: np.ndarray
    peak_speed_rad_s: float = -math.inf
    timing: dict = field(default_factory=dict)

    @property
    def run_sim_ratio(self):
        return self.timing["wall_s"] / self.timing["sim_s"]

    def bearing_peaks(self):
        """Per bearing (z order): dicts with z_m, fx_peak_n, fy_peak_n (maximum over every step)."""
        out = []
        for b, z in enumerate(self.bearing_z_m):
            d = {"name": self.bearing_labels[2 * b].split(".")[0], "z_m": z,
                 "fx_peak_n": float(self.peak_max_n[2 * b]), "fy_peak_n": float(self.peak_max_n[2 * b + 1])}
            if np.isfinite(self.elastic_peak_max_n[2 * b]):
                d["fx_elastic_peak_n"] = float(self.elastic_peak_max_n[2 * b])
                d["fy_elastic_peak_n"] = float(self.elastic_peak_max_n[2 * b + 1])
            out.append(d)
        return out

    def summary(self):
        """The JSON summary of ``rotor-twin simulate``."""
        t = self.timing
        return {"method": self.method, "dof": self.dof, "dt_s": self.dt_s, "sim_s": t["sim_s"],
                "build_s": t["build_s"], "wall_s": t["wall_s"], "driveline_wall_s": t["driveline_s"],
                "shaft_wall_s": t["shaft_s"], "speed_range_pass_s": t["speed_range_s"],
                "run_sim_ratio": self.run_sim_ratio, "peak_speed_rpm": float(self.peak_speed_rad_s * RAD_S_TO_RPM),
                "bearings": self.bearing_peaks()}


def check_end_time(t_end_s, t0_s=0.0, key="--t-end"):
    """``t_end_s`` as float if it is finite, after ``t0_s`` and within :data:`MAX_T_END_S`; else ConfigError."""
    t_end = float(t_end_s)
    if not (math.isfinite(t_end) and t_end > t0_s):
        raise ConfigError(f"{key}: must be finite and after the start ({t0_s:g} s), got {t_end:g}")
    if t_end - t0_s > MAX_T_END_S:
        raise ConfigError(f"{key}: a run of {t_end - t0_s:g} s is longer than allowed; allowed range "
                          f"({t0_s:g}, {t0_s + MAX_T_END_S:g}] s")
    return t_end


def _chunk_length(chunk_steps, decimate, decimate_states):
    step = math.lcm(max(decimate, 1), max(decimate_states, 1))
    return max(-(-int(chunk_steps) // step), 1) * step


def _driveline_chunks(params, wind, dt_s, t0_s, n, length):
    """Yield (a, b, run) for consecutive chunks [a, b) of the driveline run (run: a DrivelineResult)."""
    batch = DrivelineBatch(params, dt_s)
    batch.reset(0.0, wind.at(t0_s), 0.0, t0_s)
    for a in range(0, n, length):
        b = min(a + length, n)
        t = t0_s + dt_s * np.arange(a, b)
        raw = np.ascontiguousarray(wind.at(t), dtype=float).reshape(-1)
        batch.time_s = t0_s + a * dt_s
        run = batch.run(raw)
        run.t_s[:] = t                              # the grid's own times, as one whole run has them
        yield a, b, run


def run_transient(spec: ModelSpec, method: str, dof=None, wind: WindSeries = None, t_end_s=None, dt_s=1e-3,
                  consumers=(), decimate=1, decimate_states=0, model: ReducedModel = None, grid_step_rad_s=None,
                  t0_s=0.0, elastic=True, progress=None, chunk_steps=CHUNK_STEPS, t_end_key="--t-end",
                  step_force_consumers=(), speed: HeldSpeed = None) -> RunStats:
    """Run the driveline and a shaft model over ``wind`` in chunks; feed each chunk to ``consumers``.

    Parameters
    ----------
    spec, method, dof, wind, t_end_s, dt_s, decimate, decimate_states, model, grid_step_rad_s, t0_s, elastic
        As :func:`rotor_twin.sim.transient.simulate` (``decimate`` 0: no rows at all).
    consumers : sequence of callables
        Each is called with every :class:`Chunk`, in time order.
    progress : Progress, optional
        Updated to 100 x (steps done / steps) after each chunk.
    chunk_steps : int
        Steps per chunk (rounded up to a multiple of both decimations).
    t_end_key : str
        Name of the end time in error messages (``--t-end`` or the scenario's).
    step_force_consumers : sequence of callables
        Each is called with the bearing forces of every step of a chunk, shape (k, 2 n_bearings)
        [N], whatever ``decimate`` is (a rainflow counter needs every step).
    speed : HeldSpeed, optional
        Follow mode: the shaft runs at this recorded speed, held as twin_node holds it
        (:mod:`rotor_twin.sim.follow`), instead of the driveline's; ``wind`` is then not needed.

    Returns
    -------
    RunStats
    """
    if spec.driveline is None:
        raise ConfigError(f"{spec.source or 'model'}: has no driveline section; a transient run needs one")
    if wind is None and speed is None:
        raise ConfigError("a wind scenario is required")
    end = (wind.times_s[-1] if speed is None else speed.end_s) if t_end_s is None else t_end_s
    t_end = check_end_time(end, t0_s, t_end_key)
    dt_s = float(dt_s)
    n = int(round((t_end - t0_s) / dt_s)) + 1
    dy, dq = int(decimate), int(decimate_states)
    length = _chunk_length(chunk_steps, dy, dq)

    tb = time.perf_counter()
    if speed is None:
        params = DrivelineParams.from_spec(spec.driveline, wind.filter_time_constant_s)
        simulate_driveline(spec, wind, dt_s, min(t0_s + 10 * dt_s, t_end), t0_s=t0_s)       # JIT warm-up
        source = functools.partial(_driveline_chunks, params, wind, dt_s, t0_s, n, length)
    else:
        source = functools.partial(follow_chunks, speed, dt_s, t0_s, n, length)
    t_pass = time.perf_counter()
    lo, hi, only = math.inf, -math.inf, None
    for a, b, out in source():
        lo, hi = min(lo, float(out.omega_rad_s.min())), max(hi, float(out.omega_rad_s.max()))
        only = out if (a == 0 and b == n) else None
    range_s = time.perf_counter() - t_pass
    model = model if model is not None else build_reduced(spec, method, dof)
    disc = discretize(model, dt_s, hi, lo, grid_step_rad_s=grid_step_rad_s, elastic=elastic)
    warm_up(disc)
    build_s = time.perf_counter() - tb - range_s
    nb2 = model.n_outputs
    stats = RunStats(method=model.method, dof=model.dof_count, dt_s=dt_s, n_steps=n,
                     bearing_labels=model.bearing_labels, bearing_z_m=model.bearing_z_m, dof_labels=model.dof_labels,
                     peak_max_n=np.full(disc.m, -np.inf), peak_min_n=np.full(disc.m, np.inf),
                     elastic_peak_max_n=np.full(nb2, np.nan), peak_speed_rad_s=hi)
    for consume in consumers:
        start = getattr(consume, "start", None)
        if start is not None:
            start(stats)
    stepper = ShaftStepper(disc)
    driveline_s = shaft_s = 0.0
    single = only is not None
    chunks = iter([(0, n, only)]) if single else source()
    while True:
        t_dl = time.perf_counter()
        item = next(chunks, None)
        driveline_s += time.perf_counter() - t_dl
        if item is None:
            break
        a, b, out = item
        every = bool(step_force_consumers)
        run = run_shaft(disc, out.omega_rad_s, out.theta_rad, decimate=1 if every else dy, decimate_states=dq,
                        progress=progress if single else None, stepper=stepper)
        shaft_s += run.wall_s
        np.maximum(stats.peak_max_n, run.peak_max_n, out=stats.peak_max_n)
        np.minimum(stats.peak_min_n, run.peak_min_n, out=stats.peak_min_n)
        forces = run.forces_n[:, :nb2]
        if every:
            for consume in step_force_consumers:
                consume(forces)
            forces = forces[::dy] if dy else forces[:0]
        if consumers:
            sel = slice(None, None, dy) if dy else slice(0, 0)
            qsel = slice(None, None, dq) if dq else slice(0, 0)
            chunk = Chunk(t_s=out.t_s[sel], omega_rad_s=out.omega_rad_s[sel], theta_rad=out.theta_rad[sel],
                          pitch_rad=out.pitch_rad[sel], gen_torque_n_m=out.gen_torque_n_m[sel],
                          power_w=out.power_w[sel], wind_m_s=out.wind_m_s[sel], forces_n=forces,
                          states_t_s=out.t_s[qsel], states=run.states, first_step=a)
            for consume in consumers:
                consume(chunk)
        if progress is not None and not single:
            progress.update(int(100 * b / n))
    if single:
        driveline_s = range_s
    if elastic:
        stats.elastic_peak_max_n = stats.peak_max_n[nb2:].copy()
    stats.peak_max_n, stats.peak_min_n = stats.peak_max_n[:nb2].copy(), stats.peak_min_n[:nb2].copy()
    stats.timing = {"build_s": build_s, "driveline_s": driveline_s, "shaft_s": shaft_s,
                    "wall_s": driveline_s + shaft_s, "sim_s": t_end - t0_s, "table_bytes": disc.nbytes,
                    "grid_step_rad_s": disc.grid_step_rad_s, "speed_range_s": 0.0 if single else range_s,
                    "chunk_steps": length}
    return stats
