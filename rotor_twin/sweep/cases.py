"""One load case: NTM wind -> driveline -> shaft -> peak forces, DELs and damage per bearing.

:func:`run_case` is what a Dask task runs.  The shaft model, its discretisation and the compiled
kernels are built once per process (:func:`prepared`) and reused by every later case in that
process; they are tabulated over a fixed speed range (not the case's own), so a case gives the
same bits whichever process runs it and whatever ran there before.  A sweep on Dask prepares them
once in the client and installs that object in every worker (``prepared(settings, given)``), so no
worker builds a model and every worker, on any machine, steps with the same tables.  The run is integrated in
chunks and its forces feed a streaming rainflow counter, so a 600 s case keeps no full series.

A design-load-case run (:class:`CaseRun`, from ``sweep --dlc``) sets the case's own kind and
timing: production and idling in NTM wind, start-up from parked and shutdown on a commanded stop
in steady wind; it also returns the case's load spectra (:mod:`.spectra`).
"""
import os
import resource
import time
from dataclasses import dataclass

import numpy as np

from ..config import ModelSpec
from ..config.fatigue import default_fatigue
from ..config.scenario import WIND_FILTER_TIME_CONSTANT_S
from ..driveline import DrivelineParams
from ..driveline.layout import FLAG_RESTART, FLAG_SHUTDOWN, Y_FLAGS, Y_OMEGA, Y_POWER, Y_THETA
from ..driveline.plant import run_driveline
from ..fatigue import SNCurve, StreamingRainflow, damage_equivalent_load, miner_damage
from ..reduction import build_reduced
from ..sim.discrete import discretize
from ..sim.kernel import shaft_steps
from ..sim.shaft import warm_up
from ..sim.stepper import excitation_phases
from ..twin.cache import ModelCache
from ..units import RAD_S_TO_RPM
from .spectra import LoadSpectra, range_mean_counts
from .wind import ntm_wind

__all__ = ["SweepSettings", "CaseRun", "run_case", "prepared"]

CHUNK_S = 30.0          # integrate and count in chunks of this much simulated time


@dataclass(frozen=True)
class SweepSettings:
    """What every case of a sweep shares.

    Attributes
    ----------
    spec : ModelSpec
    method, dof : str, int or None
        Shaft model (see :func:`rotor_twin.reduction.build_reduced`).
    duration_s : float
        Analysed time per case [s] (the DELs, damage and peaks cover it).
    lead_in_s : float
        Simulated before it and discarded (start-up transient of driveline and shaft) [s].
    dt_s : float
        Integration step [s].
    turbulence_class : str
        IEC 61400-1 class A+, A, B or C.
    hub_height_m : float
    wind_dt_s : float
        Sampling of the synthesised wind (linear in between) [s].
    wind_filter_s : float
        Rotor-effective wind filter 1/(tau s + 1) [s].
    max_speed_rpm : float
        Top of the speed grid the shaft maps are tabulated on (held constant above) [rpm].
    cache_dir : str
        Disk cache of built shaft models shared with the twin ('' default place, 'off' none).
    """

    spec: ModelSpec
    method: str = "sde"
    dof: int | None = 20
    duration_s: float = 600.0
    lead_in_s: float = 60.0
    dt_s: float = 1e-3
    turbulence_class: str = "A"
    hub_height_m: float = 119.0
    wind_dt_s: float = 0.05
    wind_filter_s: float = WIND_FILTER_TIME_CONSTANT_S
    max_speed_rpm: float = 20.0
    cache_dir: str = ""

    def key(self):
        return (self.spec.sha256, self.method, self.dof, self.dt_s, self.max_speed_rpm, self.wind_filter_s)


@dataclass(frozen=True)
class CaseRun:
    """What a design load case sets for its own run (``sweep --dlc``), on top of :class:`SweepSettings`.

    Attributes
    ----------
    kind : str
        ``production``, ``idling`` (NTM wind), ``start-up`` (from parked, steady wind) or
        ``shutdown`` (steady operation, then a commanded stop) (:data:`rotor_twin.config.dlc.DLC_KINDS`).
    lead_in_s, duration_s : float
        Discarded and analysed time [s] (replace the settings' values).
    stop_after_s : float
        Shutdown: the stop command this long into the analysed window [s].
    force_bin_n, range_bin_n, mean_bin_n : float
        Widths of the load-duration force bins and the rainflow range and mean bins [N].
    name, group : str
        The case and its DLC group (passed through to the result).
    """

    kind: str
    lead_in_s: float
    duration_s: float
    stop_after_s: float = 0.0
    force_bin_n: float = 1000.0
    range_bin_n: float = 1000.0
    mean_bin_n: float = 1000.0
    name: str = ""
    group: str = ""


@dataclass
class _Prepared:
    model: object
    disc: object
    params: DrivelineParams
    exponents: np.ndarray
    build_s: float
    key: tuple = ()
    sources: str = ""         # rotor_twin's source hash where it was built (a worker must match it)


_CACHE = {}


def prepared(settings: SweepSettings, given=None, warm=True):
    """(model, discretisation, driveline parameters) for ``settings``: (prep, built_now).

    ``warm``: load (or compile) the kernels now; False leaves that to their first call (a client
    that only hands the model to workers elsewhere).

    Built on the first call in this process and kept; ``given`` (a prep built elsewhere, e.g. by
    the client of a Dask sweep) replaces what is kept, after checking that it was built for these
    settings by the same rotor_twin sources as this process runs.
    """
    from .._jit import _source_hash
    key = settings.key()
    if given is not None:
        if given.key != key:
            raise ValueError("run_case: the prepared model was built for other settings")
        if given.sources != _source_hash():
            from ..config import ConfigError
            raise ConfigError(f"sweep worker (pid {os.getpid()}): runs rotor_twin sources {_source_hash()}, the "
                              f"client {given.sources}; install the same rotor_twin on every worker")
        _CACHE.clear()
        _CACHE[key] = given
        return given, False
    if key in _CACHE:
        return _CACHE[key], False
    t0 = time.perf_counter()
    spec = settings.spec
    cache = ModelCache(settings.cache_dir or None)
    model_key = ("model", spec.sha256, settings.method, settings.dof)

    def tables():
        model = cache.get_or_build(model_key, lambda: build_reduced(spec, settings.method, settings.dof))
        return discretize(model, settings.dt_s, settings.max_speed_rpm / RAD_S_TO_RPM, 0.0)
    # the tables (with the model they were made from) are cached too: their exponentials cost more than the rest
    disc = cache.get_or_build(("sweep-tables", *model_key[1:], settings.dt_s, settings.max_speed_rpm), tables)
    model = disc.model
    params = DrivelineParams.from_spec(spec.driveline, settings.wind_filter_s)
    if warm:
        warm_up(disc)
        none = np.empty(0)
        run_driveline(params.initial_state(0.0, 0.0, 0.0, 0.0), np.zeros(2), settings.dt_s, params.p,
                      params.tables, none, none)
    fat = spec.fatigue or default_fatigue(len(spec.bearings))
    exps = np.repeat([fat.curve(b).wohler_m for b in range(len(spec.bearings))], 2)
    _CACHE.clear()
    _CACHE[key] = _Prepared(model, disc, params, exps, time.perf_counter() - t0, key, _source_hash())
    return _CACHE[key], True


def _initial_speed(spec, v):
    r = spec.driveline.rating
    rated = r.optimal_tsr * r.rated_wind_m_s / spec.driveline.aero.radius_m
    return min(r.optimal_tsr * v / spec.driveline.aero.radius_m, rated)


def _start(params, spec, kind, v):
    """Initial driveline state of a case of ``kind`` at mean wind ``v`` [m/s]: parked for a start-up
    and for idling above cut-out wind, else steady at the speed for ``v``."""
    if kind == "start-up" or (kind == "idling" and v > spec.driveline.rating.cut_out_wind_m_s):
        return params.parked_state(v)
    return params.initial_state(_initial_speed(spec, v), v, 0.0, 0.0)


def run_case(settings: SweepSettings, wind_m_s, seed, wind_series=None, run: CaseRun | None = None):
    """Run one case; returns a dict of plain numbers.

    The wind is IEC normal turbulence about ``wind_m_s`` from ``seed``, or ``wind_series``
    ``(t_s, wind_m_s)`` (arrays, shape (n,); a TurbSim or OpenFAST file's wind, linear in between and
    covering ``lead_in_s + duration_s``), whose mean is then ``wind_m_s``.

    Keys: ``wind_m_s``, ``seed``, statistics of the analysed window (``mean_wind_m_s``,
    ``sigma_wind_m_s``, ``max_speed_rpm``, ``mean_power_w``, ``cut_out``: the controller shut the
    turbine down at some point) and ``bearings``: per bearing ``z_m``, ``fx_peak_n``, ``fy_peak_n``
    (largest |force|), ``del_fx_n``, ``del_fy_n`` (DEL at f_eq over ``duration_s``), the rainflow
    sums ``sum_f?_n_m`` [N^m] and the case's Miner damage ``damage_f?``.  Then what ran it:
    ``worker_pid``, ``model_built`` (this case built the model), ``build_s``, ``wall_s``,
    ``peak_rss_mb`` (of the process so far).  Also ``restarts`` (cut-back-ins in the analysed window)
    and ``stopped_fraction`` (of its steps, the supervisor kept the turbine stopped).

    With ``run`` (a design load case), its kind and timing apply (steady wind ``wind_m_s`` for
    start-up and shutdown), and the result also holds ``kind``, ``name``, ``group`` and ``spectra``:
    per channel (``channels``) the load-duration and load-revolution distribution (``duration``) and the
    rainflow range-mean counts (``range_mean``) of the analysed window (:mod:`.spectra`).
    """
    t_wall = time.perf_counter()
    prep, built = prepared(settings)
    spec, s = settings.spec, settings
    fat = spec.fatigue or default_fatigue(len(spec.bearings))
    lead_s, dur_s = (s.lead_in_s, s.duration_s) if run is None else (run.lead_in_s, run.duration_s)
    total_s = lead_s + dur_s
    if run is not None and run.kind in ("start-up", "shutdown"):
        t_w, u = np.array([0.0, total_s + 1.0]), np.full(2, float(wind_m_s))
    elif wind_series is None:
        t_w, u = ntm_wind(wind_m_s, total_s, s.wind_dt_s, seed, s.turbulence_class, s.hub_height_m)
    else:
        t_w, u = (np.asarray(a, dtype=float) for a in wind_series)
    n_total = int(round(total_s / s.dt_s)) + 1
    k_lead = int(round(lead_s / s.dt_s))
    disc, model, params = prep.disc, prep.model, prep.params
    m = disc.m
    nb2 = model.n_outputs
    if run is None:
        xd = params.initial_state(_initial_speed(spec, wind_m_s), float(u[0]), 0.0, 0.0)
    else:
        xd = _start(params, spec, run.kind, float(u[0]))
        if run.kind == "shutdown":
            params = params.with_stop_time(lead_s + run.stop_after_s)
    spectra = None if run is None else LoadSpectra(nb2, run.force_bin_n)
    xs = np.zeros(2 * disc.n)
    counter = StreamingRainflow(nb2, prep.exponents, keep_cycles=run is not None)
    peaks = np.zeros(nb2)
    none = np.empty(0)
    q0 = np.zeros((0, 2 * disc.n))
    mx, mn, ab = np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)
    speed_max, power_sum, shutdown, stats_n, restarts, stopped_n = 0.0, 0.0, False, 0, 0, 0
    wind_kept = []
    chunk = int(round(CHUNK_S / s.dt_s))
    for a in range(0, n_total, chunk):
        n = min(chunk, n_total - a)
        t = (a + np.arange(n)) * s.dt_s
        raw = np.interp(t, t_w, u)
        out, xd = run_driveline(xd, raw, s.dt_s, params.p, params.tables, none, none)
        om = np.ascontiguousarray(out[Y_OMEGA])
        ph = excitation_phases(model.excitation, out[Y_THETA])
        amp = np.ascontiguousarray(model.excitation_amplitude(om), dtype=float)
        y = np.empty((n, m))
        shaft_steps(disc.W, disc.grid_start_rad_s, disc.grid_step_rad_s, xs, om, ph, amp, y, q0, 1, 1, mx, mn, ab)
        keep = slice(max(k_lead - a, 0), n)
        yk = y[keep, :nb2]
        if yk.shape[0]:
            counter.feed(yk)
            np.maximum(peaks, np.abs(yk).max(axis=0), out=peaks)
            speed_max = max(speed_max, float(om[keep].max()))
            power_sum += float(out[Y_POWER][keep].sum())
            flags = out[Y_FLAGS][keep].astype(np.int64)
            shutdown = shutdown or bool(np.any(flags & FLAG_SHUTDOWN))
            restarts += int(np.count_nonzero(flags & FLAG_RESTART))
            stopped_n += int(np.count_nonzero(flags & FLAG_SHUTDOWN))
            stats_n += yk.shape[0]
            if spectra is not None:
                spectra.feed(yk, om[keep], s.dt_s)
            wind_kept.append(raw[keep])
    sums = counter.finish_sums()
    dels = damage_equivalent_load(sums, prep.exponents, dur_s, fat.f_eq_hz)
    wk = np.concatenate(wind_kept)
    bearings = []
    for b in range(nb2 // 2):
        c = fat.curve(b)
        curve = SNCurve(c.wohler_m, c.s_ref_n, c.n_ref_cycles)
        bearings.append({"name": model.bearing_labels[2 * b].split(".")[0], "z_m": float(model.bearing_z_m[b]),
                         "fx_peak_n": float(peaks[2 * b]), "fy_peak_n": float(peaks[2 * b + 1]),
                         "del_fx_n": float(dels[2 * b]), "del_fy_n": float(dels[2 * b + 1]),
                         "sum_fx_n_m": float(sums[2 * b]), "sum_fy_n_m": float(sums[2 * b + 1]),
                         "damage_fx": float(miner_damage(sums[2 * b], curve)),
                         "damage_fy": float(miner_damage(sums[2 * b + 1], curve))})
    result = {"wind_m_s": float(wind_m_s), "seed": int(seed), "mean_wind_m_s": float(wk.mean()),
              "sigma_wind_m_s": float(wk.std()), "max_speed_rpm": speed_max * RAD_S_TO_RPM,
              "mean_power_w": power_sum / max(stats_n, 1), "cut_out": shutdown, "restarts": restarts,
              "stopped_fraction": stopped_n / max(stats_n, 1), "bearings": bearings}
    if run is not None:
        result.update({"kind": run.kind, "name": run.name, "group": run.group, "duration_s": dur_s,
                       "spectra": {"channels": list(model.bearing_labels[:nb2]), "duration": spectra.as_dict(),
                                   "range_mean": [range_mean_counts(counter.cycles(c), run.range_bin_n,
                                                                    run.mean_bin_n) for c in range(nb2)]}})
    result.update({"worker_pid": os.getpid(), "model_built": built, "build_s": prep.build_s if built else 0.0,
                   "wall_s": time.perf_counter() - t_wall,
                   "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0})
    return result
