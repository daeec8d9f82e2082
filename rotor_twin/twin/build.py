"""Build everything a live twin needs from a model spec and its settings (once, at start-up).

:func:`build_loop` is the one call that makes a running twin without ROS: the model (from the
cache when possible), forecast table, core, health monitors and fatigue counter, and the
:class:`~rotor_twin.twin.loop.LiveLoop` over them with its sink.  :func:`build_twin` is its first
half (everything but the loop and the fatigue counter), for benchmarks and tests.

(Not to be confused with :mod:`rotor_twin.model.assembly`, which assembles the rotor's matrices.)
"""
import time
from dataclasses import dataclass

import numpy as np

from ..analysis.harmonic import harmonic_response
from ..config import ConfigError, ModelSpec
from ..reduction import ReducedModel, build_reduced
from ..units import RPM_TO_RAD_S
from .cache import ModelCache
from .core import TwinCore
from .modes import Mode
from .settings import TwinSettings

__all__ = ["Twin", "build_twin", "build_loop", "check_twin", "forecast_table", "forecast_sources", "build_estimation",
           "estimator_sensors"]


@dataclass
class Twin:
    """The built twin: model, core, health monitor and what start-up cost."""

    spec: ModelSpec
    model: ReducedModel
    core: TwinCore
    health: object
    bearing_names: tuple
    forecast_speeds_rad_s: np.ndarray
    forecast_amplitude_n: np.ndarray
    build_s: float
    cache_note: str
    estimation: object = None


FORECAST_STEP_RPM = 0.05
"""Speed step of the forecast's steady-state table [rpm]."""


def forecast_table(model: ReducedModel, max_speed_rad_s, step_rpm=FORECAST_STEP_RPM):
    """Steady-state bearing-force amplitude over speed: (speeds (s,), amplitude (s, m)) [rad/s, N]."""
    speeds = np.arange(0.0, max_speed_rad_s + 1e-12, step_rpm * RPM_TO_RAD_S)
    return speeds, harmonic_response(model, speeds).amplitude_n


def forecast_sources(model: ReducedModel, max_speed_rad_s, step_rpm=FORECAST_STEP_RPM):
    """Each excitation order's share of :func:`forecast_table`'s amplitude, and whose it is.

    Returns (moduli (s, P, m) of each distinct order's force phasors [N], whose sum over the orders is
    the table; source (P,) int: the one source of each order, or -1 where several sources share it).
    An order's share is linear in its source's force, which the estimator identifies."""
    speeds = np.arange(0.0, max_speed_rad_s + 1e-12, step_rpm * RPM_TO_RAD_S)
    return order_shares(model, harmonic_response(model, speeds))


def order_shares(model, h):
    """:func:`forecast_sources` of a harmonic response ``h`` already solved."""
    src = []
    for p in h.orders:
        of = [s for s, e in enumerate(model.excitation) if e.pole_multiple == p]
        src.append(of[0] if len(of) == 1 else -1)
    return np.abs(h.phasors_n), np.array(src, dtype=np.int64)


def check_twin(spec: ModelSpec, settings: TwinSettings):
    """Refuse settings the model cannot serve before anything is built; returns the DOF asked (None: default).

    Raises ConfigError (one line): plant mode without a driveline section, or a DOF the model or
    the machine cannot give (:func:`rotor_twin.limits.check_dof`).
    """
    if settings.mode == Mode.PLANT and spec.driveline is None:
        raise ConfigError(f"{spec.source}: mode plant needs a driveline section in the model file")
    from ..limits import check_dof
    dof = check_dof(spec, settings.method, settings.dof or None, key="dof", discretize=True)
    if settings.estimator_enabled:
        estimator_sensors(spec, settings)
    return dof


def estimator_sensors(spec: ModelSpec, settings: TwinSettings):
    """The estimator's sensors (``estimator.sensors_file`` or the model file's), each sampling at 1 / dt_s.

    Raises ConfigError (one line) naming ``estimator.sensors_file`` otherwise."""
    from ..config.sensor_file import load_sensors
    sensors = load_sensors(settings.estimator_sensors_file, spec, key="estimator.sensors_file")
    for s in sensors:
        if int(round(1e9 / s.sample_rate_hz)) != settings.dt_ns:
            raise ConfigError(f"estimator.sensors_file: sensor {s.name} samples at {s.sample_rate_hz:g} Hz; the "
                              f"estimator steps with the twin, so allowed only 1 / dt_s = {1.0 / settings.dt_s:g} Hz")
    return sensors


def build_estimation(spec: ModelSpec, model: ReducedModel, settings: TwinSettings, cache: ModelCache, dof=None):
    """The :class:`~rotor_twin.twin.estimation.LiveEstimation` of a twin: plant, tables (from the cache
    when possible) on a speed grid from 0 to ``max_speed_rpm``; ``dof`` the model's (a cache key)."""
    from ..estimate import NoiseSettings, build_tables, plant_from_spec, speed_grid
    from .estimation import LiveEstimation
    sensors = estimator_sensors(spec, settings)
    s = settings
    noise = NoiseSettings(model_error=s.estimator_model_error,
                          amplitude_walk_per_sqrt_s=s.estimator_amplitude_walk)
    grid = speed_grid(0.0, s.max_speed_rpm * RPM_TO_RAD_S, s.estimator_grid_step_rpm * RPM_TO_RAD_S)
    try:
        plant = plant_from_spec(model, spec, sensors)
    except ValueError as exc:
        raise ConfigError(f"estimator.sensors_file: {exc}") from None
    key = ("estimator", spec.sha256, s.method, dof, tuple(sensors), noise, s.dt_ns, tuple(grid.tolist()))
    tables = cache.get_or_build(key, lambda: build_tables(plant, s.dt_s, grid, noise))
    return LiveEstimation(tables, sensors, s, s.dt_ns, [e.name for e in spec.excitation])


def build_twin(spec: ModelSpec, settings: TwinSettings, log=None, sim_time=False) -> Twin:
    """Model (from the cache when possible), forecast table, core and health monitor."""
    from .health import TwinHealth
    t0 = time.perf_counter()
    dof = check_twin(spec, settings)
    if log:                                  # after the checks: a refused request logs nothing
        log(f"building the {settings.method} model ({settings.dof or 'default'} DOF) of {spec.source} "
            "(from cold 10-40 s on 2 cores; then loaded from the model cache)")
    cache = ModelCache(settings.cache_dir or None)
    max_speed = settings.max_speed_rpm * RPM_TO_RAD_S
    model = cache.get_or_build(("model", spec.sha256, settings.method, dof),
                               lambda: build_reduced(spec, settings.method, dof))
    if settings.estimator_enabled:          # the forecast then follows the identified excitation: each order's share
        def forecast():
            speeds = np.arange(0.0, max_speed + 1e-12, FORECAST_STEP_RPM * RPM_TO_RAD_S)
            h = harmonic_response(model, speeds)          # one solve for the table and its shares
            return speeds, h.amplitude_n, order_shares(model, h)
        speeds, amp, sources = cache.get_or_build(("forecast+orders", spec.sha256, settings.method, dof,
                                                   settings.max_speed_rpm), forecast)
    else:
        sources = None
        speeds, amp = cache.get_or_build(("forecast", spec.sha256, settings.method, dof, settings.max_speed_rpm),
                                         lambda: forecast_table(model, max_speed))
    core = TwinCore(model, settings.dt_s, max_speed, driveline=spec if settings.mode == Mode.PLANT else None,
                    mode=settings.mode, wind_filter_time_constant_s=settings.wind_filter_time_constant_s,
                    initial_speed_rad_s=settings.initial_speed_rpm * RPM_TO_RAD_S)
    names = tuple(model.bearing_labels[2 * b].split(".")[0] for b in range(len(model.bearing_z_m)))
    health = TwinHealth(settings, names, speeds, amp, sim_time=sim_time, forecast_orders=sources)
    estimation = None
    if settings.estimator_enabled:
        if log:
            log("building the estimator's tables (from cold a few seconds; then from the model cache)")
        estimation = build_estimation(spec, model, settings, cache, dof)
        core.keep_history(estimation.history_steps)
    note = f"model cache: {cache.hits} hit(s), {cache.misses} build(s)" if cache.dir else "model cache off"
    if cache.write_error:
        note += f"; {cache.write_error}"
    if log:
        log(f"twin built in {time.perf_counter() - t0:.2f} s; {note}")
    return Twin(spec, model, core, health, names, speeds, amp, time.perf_counter() - t0, note, estimation)


def build_loop(spec: ModelSpec, settings: TwinSettings, make_sink, sim_time=False, log=None):
    """A running twin without ROS: :func:`build_twin`, the fatigue counter (``fatigue.enabled``) and
    the :class:`~rotor_twin.twin.loop.LiveLoop` over them.

    Parameters
    ----------
    spec : ModelSpec
    settings : TwinSettings
    make_sink : callable
        ``make_sink(twin) -> LoopSink``, called once the model is built (the sink's messages are
        sized from ``twin.bearing_names``, ``twin.core.n`` and the fatigue channels).
    sim_time : bool
        Ticks come from /clock (else: wall time, anchored to ROS time by :meth:`LiveLoop.start`).
    log : callable, optional
        ``log(str)`` for the build's progress.

    Returns
    -------
    LiveLoop
        With ``core``, ``health``, ``fatigue`` (or None) and ``twin`` (the :class:`Twin`); the
        kernels are not compiled yet (:meth:`LiveLoop.warm_up`).
    """
    from .loop import LiveLoop
    twin = build_twin(spec, settings, log=log, sim_time=sim_time)
    fatigue = None
    if settings.fatigue_enabled:                    # online rainflow of every step (rotor_twin.fatigue)
        from .fatigue_hook import TwinFatigue
        fatigue = TwinFatigue(spec, settings, twin.bearing_names, settings.dt_s)
    return LiveLoop(twin.core, twin.health, settings, make_sink(twin), sim_time, fatigue, twin=twin,
                    estimation=twin.estimation)
