"""Measurements with a known truth (issue 17, item 3): a truth run that samples sensors, with faults.

:func:`measure` runs the driveline over a wind series, integrates a shaft model (the truth: lumped
mass in the tests) with the kernel, and hands a consumer, chunk by chunk, the true bearing forces
and excitation at every ``decimate``-th step and each sensor's samples: the reading of the
model's sensor map (:mod:`rotor_twin.reduction.sensors`) at the sample steps, with white Gaussian
noise of the sensor's standard deviation from ``numpy.random.default_rng([noise_seed, index])``
(one independent stream per sensor).  Sample k of a sensor of rate f is taken at step k P, P =
1 / (f dt) a whole number (else ConfigError), so its stamp is exactly k P dt_ns.

Faults (:mod:`rotor_twin.config.faults`): an excitation fault changes the amplitude or phase of
its source at every step from its onset, exactly.  Bearing faults change the truth model: a second
model is built with the faulty bearing tables and discretised on the same speed grid, and the
run switches from the healthy tables to the faulty ones at the onset (a step), or blends them
linearly over the ramp in pieces of :data:`RAMP_PIECE_S` (the kernel stays as fast: one table per
piece, blended once).  Blending one-step maps is exact only at the ends; over a ramp of seconds
the state changes far more slowly than a step.  This needs coordinates that do not depend on the
bearings: the lumped-mass model (physical DOFs) or Craig-Bampton (its basis is built from the
shaft without bearings), so the state carries over unchanged.
"""
import hashlib
import math
from dataclasses import dataclass, replace

import numpy as np

from ..config import ConfigError
from ..config.rotor import TABLE_KEYS
from ..reduction import build_reduced
from ..reduction.sensors import sensor_map_of, sensor_tables
from .discrete import discretize
from .kernel import locate, shaft_steps
from .stepper import excitation_phases

__all__ = ["MeasureChunk", "measure", "faulty_spec", "sample_periods", "RAMP_PIECE_S", "CHUNK_STEPS"]

RAMP_PIECE_S = 0.05
"""Length of the pieces of a ramped bearing fault, each run with one blended table [s]."""

CHUNK_STEPS = 20000
"""Steps per kernel call (bounds the states kept for sampling: 65 MB for lumped mass 200 DOF)."""


@dataclass
class MeasureChunk:
    """What one chunk of a truth run gives its consumer.

    Attributes
    ----------
    t_ns : ndarray (k,) int64
        Times of the truth rows [ns].
    omega_rad_s : ndarray (k,)
    forces_n : ndarray (k, 2 n_bearings)
        True bearing forces (b1 fx, b1 fy, ...) [N].
    excitation_n : ndarray (k, 2 S)
        True excitation forces (F_x, F_y of each source) [N].
    samples : list of (t_ns (n_s,) int64, value (n_s,), truth (n_s,))
        Each sensor's samples in this chunk: stamp [ns], measured (with noise) and noiseless [SI].
    """

    t_ns: np.ndarray
    omega_rad_s: np.ndarray
    forces_n: np.ndarray
    excitation_n: np.ndarray
    samples: list


def faulty_spec(spec, faults):
    """The model spec with every bearing fault applied (factors on the tables), or None if none.

    Its ``sha256`` is the file's with the faults hashed in, so a model cache (keyed on it) never
    hands the healthy model for the faulty spec or the other way round."""
    bf = [f for f in faults if f.kind.startswith("bearing")]
    if not bf:
        return None
    bearings = list(spec.bearings)
    for f in bf:
        i = [b.name for b in bearings].index(f.target)
        t = bearings[i].table
        keys = [k for k in TABLE_KEYS if k[0] == ("k" if f.kind == "bearing_stiffness" else "d")]
        t = replace(t, **{k: tuple(f.factor * v for v in getattr(t, k)) for k in keys})
        bearings[i] = replace(bearings[i], table=t)
    digest = hashlib.sha256((spec.sha256 + repr(tuple(bf))).encode()).hexdigest()
    return replace(spec, bearings=tuple(bearings), sha256=digest)


def sample_periods(sensors, dt_s):
    """Steps between samples of each sensor; ConfigError unless 1 / (rate dt) is a whole number."""
    out = []
    for i, s in enumerate(sensors):
        p = 1.0 / (s.sample_rate_hz * dt_s)
        n = int(round(p))
        if n < 1 or abs(p - n) > 1e-9 * p:
            raise ConfigError(f"sensors[{i}].sample_rate_hz: {s.sample_rate_hz:g} Hz is not a whole number of steps "
                              f"of dt = {dt_s:g} s; allowed rates 1 / (n dt), at most {1.0 / dt_s:g} Hz")
        out.append(n)
    return out


def _excitation(model, faults, t_s, theta_rad, omega_rad_s):
    """(phases (k, S), amplitudes (k, S)) with the excitation faults applied."""
    ph = excitation_phases(model.excitation, theta_rad)
    amp = np.ascontiguousarray(model.excitation_amplitude(omega_rad_s), dtype=float)
    names = [e.name for e in model.excitation]
    for f in faults:
        if not f.kind.startswith("excitation"):
            continue
        s = names.index(f.target)
        a = f.fraction(t_s)
        if f.kind == "excitation_amplitude":
            amp[:, s] *= 1.0 + (f.factor - 1.0) * a
        else:
            ph[:, s] = np.mod(ph[:, s] + f.offset_rad * a, 2 * math.pi)
    return np.ascontiguousarray(ph), amp


def _segments(n_steps, dt_s, faults):
    """[(k0, k1, blend)]: step ranges run with tables blended ``blend`` of the way to the faulty ones."""
    bf = [f for f in faults if f.kind.startswith("bearing")]
    if not bf:
        return [(0, n_steps, 0.0)]
    f = bf[0]
    k_on = min(int(math.ceil(f.time_s / dt_s - 1e-9)), n_steps)
    k_end = min(int(math.ceil((f.time_s + f.ramp_s) / dt_s - 1e-9)), n_steps)
    out = [(0, k_on, 0.0)]
    piece = max(int(round(RAMP_PIECE_S / dt_s)), 1)
    for a in range(k_on, k_end, piece):
        b = min(a + piece, k_end)
        out.append((a, b, float(f.fraction((0.5 * (a + b)) * dt_s))))
    out.append((k_end, n_steps, 1.0))
    return [s for s in out if s[1] > s[0]]


def measure(spec, method, dof, dl, sensors, consumer, noise_seed=0, faults=(), decimate=1, levels=128,
            grid_step_rad_s=None):
    """Run a truth model along a driveline run ``dl`` and hand each chunk to ``consumer(MeasureChunk)``.

    Parameters
    ----------
    spec : ModelSpec
    method, dof
        The truth model (:func:`~rotor_twin.reduction.build_reduced`).
    dl : driveline result with ``t_s``, ``omega_rad_s``, ``theta_rad`` on a uniform step
    sensors : sequence of SensorSpec
    noise_seed : int
    faults : sequence of FaultSpec
    decimate : int
        Truth rows (forces, excitation) every ``decimate`` steps.
    grid_step_rad_s : float, optional
        Speed grid of the truth's one-step tables [rad/s] (default: :func:`~.discrete.default_grid_step`).
        The kernel blends neighbouring tables linearly, which is exact only at the grid speeds; a
        finer grid makes a truth whose speed varies closer to the exact model.

    Returns
    -------
    dict
        ``steps``, ``samples`` (per sensor), ``truth_rows``, ``dt_ns``, ``sensor_nodes_z_m``.
    """
    t = np.asarray(dl.t_s, dtype=float)
    dt = float(t[1] - t[0])
    dt_ns = int(round(dt * 1e9))
    if abs(dt_ns - dt * 1e9) > 1e-3:
        raise ConfigError(f"--dt: {dt:g} s is not a whole number of nanoseconds")
    om = np.ascontiguousarray(dl.omega_rad_s, dtype=float)
    k = om.shape[0]
    periods = sample_periods(sensors, dt)
    bad = faulty_spec(spec, faults)
    if bad is not None and method not in ("lumped", "cb"):
        raise ConfigError(f"faults: bearing faults need a truth model whose coordinates do not depend on the "
                          f"bearings: --method lumped or cb, got {method}")
    lo_w, hi_w = float(om.min()), float(om.max())
    specs = [spec] if bad is None else [spec, bad]
    models = [build_reduced(s, method, dof) for s in specs]
    discs = [discretize(m, dt, hi_w, lo_w, grid_step_rad_s=grid_step_rad_s) for m in models]
    grid = (discs[0].grid_start_rad_s, discs[0].grid_step_rad_s, discs[0].n_grid)
    speeds = grid[0] + grid[1] * np.arange(grid[2])
    smaps = [sensor_map_of(s, m, sensors) for s, m in zip(specs, models)]
    stabs = [sensor_tables(sm, speeds) for sm in smaps]
    if len(discs) > 1 and (discs[1].Wc.shape != discs[0].Wc.shape or discs[1].grid_start_rad_s != grid[0]):
        raise ConfigError("faults: the faulty model's tables do not match the healthy ones (another grid)")
    ph, amp = _excitation(models[0], faults, t, dl.theta_rad, om)
    rngs = [np.random.default_rng([int(noise_seed), i]) for i in range(len(sensors))]
    m, n2, ns = discs[0].m, discs[0].n_state, models[0].n_sources
    x = np.zeros(n2)
    mx, mn, ab = np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m)
    counts = [0] * len(sensors)
    rows = 0
    cache = {}

    def tables(blend):
        if blend not in cache:
            cache.clear()
            if blend == 0.0 or len(discs) == 1:
                cache[blend] = (discs[0].W, stabs[0])
            elif blend == 1.0:
                cache[blend] = (discs[1].W, stabs[1])
            else:
                W = np.ascontiguousarray((1 - blend) * discs[0].Wc + blend * discs[1].Wc).transpose(0, 2, 1)
                st = tuple((1 - blend) * a + blend * b for a, b in zip(stabs[0], stabs[1]))
                cache[blend] = (W, st)
        return cache[blend]

    for k0, k1, blend in _segments(k, dt, faults):
        W, (Cs, Ds) = tables(blend)
        for a in range(k0, k1, CHUNK_STEPS):
            b = min(a + CHUNK_STEPS, k1)
            n = b - a
            y, q = np.zeros((n, m)), np.zeros((n, n2))
            shaft_steps(W, grid[0], grid[1], x, om[a:b], ph[a:b], amp[a:b], y, q, 1, 1, mx, mn, ab, levels,
                        discs[0].band)
            u = np.empty((n, 2 * ns))
            u[:, 0::2] = amp[a:b] * np.cos(ph[a:b])
            u[:, 1::2] = amp[a:b] * np.sin(ph[a:b])
            keep = np.arange(a + (-a) % decimate, b, decimate)
            samples = []
            for s, (sen, per) in enumerate(zip(sensors, periods)):
                idx = np.arange(a + (-a) % per, b, per)
                loc = [locate(w, grid[0], grid[1], grid[2]) for w in om[idx]]
                gi = np.array([c[0] for c in loc], dtype=np.int64)
                gt = np.array([c[1] for c in loc])
                xs, us = q[idx - a], u[idx - a]
                va = np.einsum("kn,kn->k", xs, Cs[gi, s]) + np.einsum("kn,kn->k", us, Ds[gi, s])
                vb = np.einsum("kn,kn->k", xs, Cs[gi + 1, s]) + np.einsum("kn,kn->k", us, Ds[gi + 1, s])
                truth = (1.0 - gt) * va + gt * vb
                noisy = truth + sen.noise_std * rngs[s].standard_normal(len(idx))
                samples.append((idx.astype(np.int64) * dt_ns, noisy, truth))
                counts[s] += len(idx)
            consumer(MeasureChunk(t_ns=keep.astype(np.int64) * dt_ns, omega_rad_s=om[keep],
                                  forces_n=y[keep - a, :models[0].n_outputs], excitation_n=u[keep - a],
                                  samples=samples))
            rows += len(keep)
    return {"steps": k, "samples": counts, "truth_rows": rows, "dt_ns": dt_ns,
            "sensor_nodes_z_m": list(smaps[0].nodes_z_m), "peak_abs_n": ab[:models[0].n_outputs].tolist()}
