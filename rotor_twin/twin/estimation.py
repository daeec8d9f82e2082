"""Live estimation without ROS: sensor batches in, the Kalman filter a fixed lag behind the twin, estimates out.

**Fixed lag, not state history and replay.**  The filter
(:class:`~rotor_twin.estimate.filter.KalmanEstimator`) runs ``estimator.delay_s`` behind the twin's
time: at each tick it filters the sample steps up to ``now - delay`` once, with every sample that
has arrived for them by then (NaN, i.e. absent, where none did), and never again.  Each published
estimate is therefore final and is stamped with the instant it refers to (``now - delay``).  A
sample up to ``delay`` late, or out of order within it, is used exactly as if it had come on time;
a later one is counted and dropped.  Against robot_localization's history and replay (keep
snapshots, rewind on a late sample, re-filter up to now, publish at now) this gives: (1) the
estimates of a run depend only on which samples arrived within the delay, not on when, so a
lock-step replay of a bag through the node filters exactly the steps and samples ``rotor-twin
estimate`` filters, by construction; (2) a bounded cost: every step is filtered once (replay
re-filters up to ``delay / dt`` steps per late sample, 120 steps at 60 ms and 2 kHz, so a burst of
late batches multiplies the cost unboundedly); (3) no snapshot memory.  The price is the lag: the
estimates are ``delay`` old when published (60 ms by default, against time constants of seconds
for the alarms, the forecast and fatigue, which all run on them).

**Samples.**  A batch is (sensor name, first stamp [ns], offsets [ns] from it, values [SI]).  Per
sample, in this order, it is rejected and counted per sensor with a reason (:data:`REASONS`): an
unknown sensor, a batch whose offsets and values differ in length or that is empty or longer than
:data:`MAX_BATCH`, a NaN or inf value, a value beyond the physical limit of its quantity
(:data:`QUANTITY_LIMITS`), a stamp more than :data:`GRID_TOL` of a period off the sample grid, a
second sample for one grid step, a stamp more than ``future_tolerance_s`` ahead of the twin's time,
and one for a step already filtered (late; before the filter starts, the steps up to ``delay`` before
the first accepted sample are open, so a sensor whose first batch comes after another's earlier one
loses nothing, and the filter starts at the earliest step with a sample).  A batch with samples in
time for the filter but older than the newest sample already taken from its sensor counts as out of
order (and is used).  The sample grid is the
first accepted sample's stamp plus whole periods (the sensors share one sample clock); it is set
again by the first sample after every sensor has gone STALE (a sensor restarted on another phase).
A sensor without a sample for ``sensor_timeout_s`` is STALE; the filter then runs on the others (a
NaN element is absent).  The sensors' sample rate must be the twin's step rate (``1 / dt_s``): the
filter steps once per twin step, and the speed and shaft angle of each filter step are the twin's
own (:class:`~rotor_twin.twin.core.StepHistory`), so the estimator sees exactly the speed the
twin integrates.

**Fault detection** (issue 17, item 5), fed from the end of the filter's settling on:
:class:`~rotor_twin.estimate.residual.ResidualTest` on the NIS (``model fit``, half the false-alarm
budget ``alarms_per_day``), a :class:`~rotor_twin.estimate.tracked.TrackedTest` on each source's
identified amplitude factor (the other half, shared between the sources) and a
:class:`~rotor_twin.estimate.iso20816.BandRms` over the accelerometers.
"""
import copy
import math
from dataclasses import dataclass

import numpy as np

from ..estimate import (
    BandRms,
    BandRmsSettings,
    KalmanEstimator,
    ResidualSettings,
    ResidualTest,
    TrackedSettings,
    TrackedTest,
)
from ..estimate.thresholds import OK, STALE, WARN
from ._samples import place, screen, steps_at

__all__ = ["LiveEstimation", "EstimateReport", "StepEstimates", "QUANTITY_LIMITS", "REASONS", "GRID_TOL",
           "MAX_BATCH", "ESTIMATOR_STATUS_FIELDS", "IDENTIFIED_FIELDS"]

QUANTITY_LIMITS = {"displacement": 0.01, "velocity": 10.0, "acceleration": 500.0}
"""Largest |value| a sample may have [m, m/s, m/s^2]: beyond it the reading is absurd (a 10 mm journal
orbit is beyond every bearing clearance of a 10 MW shaft, 500 m/s^2 = 50 g beyond the range of a
seismic accelerometer; the healthy shaft shows micrometres and mm/s^2)."""

GRID_TOL = 0.01
"""A sample may lie this share of a sample period off the sample grid."""

DETECT_S = 0.1
"""The detectors are fed in chunks of this much filtered time [s] (their Python and scipy overhead per
call, not per step, is then small; their statuses are at most this much behind the estimate)."""

MAX_BATCH = 100_000
"""Most samples one batch may carry (50 s at 2 kHz)."""

REASONS = ("size", "non_finite", "absurd", "off_grid", "duplicate", "future", "late")
"""Why a sample is rejected (counted per sensor; ``late`` and ``future`` are dropped, never used)."""

ESTIMATOR_STATUS_FIELDS = ("estimate_time_s", "steps", "steps_missing_samples", "samples_used", "samples_rejected",
                           "samples_late", "sensors_stale", "nis")
"""The estimator's numbers in :meth:`LiveEstimation.status_values`, in this order: the time of the last
estimate [s] (-1: none yet), steps filtered, steps with some sample missing, samples used, samples
rejected (every reason), samples dropped late, sensors STALE, the last step's NIS (-1: no sample used)."""

IDENTIFIED_FIELDS = ("amplitude_n", "amplitude_std_n", "phase_rad", "phase_std_rad")
"""Each source's identified numbers as published (rows of ``<estimator.excitation_topic>_identified``,
one column per source): the :class:`EstimateReport` fields of those names."""


@dataclass(frozen=True, eq=False)
class EstimateReport:
    """The estimate at one instant ``t_ns`` (the twin's time it refers to, ``delay`` before the tick) [SI].

    ``forces_n``, ``force_std_n`` (mf,) [N]; ``amplitude_n``, ``amplitude_std_n``, ``phase_rad``,
    ``phase_std_rad`` (S,) each source's identified amplitude [N] and phase xi + delta [rad];
    ``excitation_n`` (S, 2) each source's force F_x, F_y [N] at ``t_ns`` (as ``/truth/excitation``
    has it); ``nis`` the normalised innovation squared of the step (NaN: no sample used);
    ``amplitude_factor`` (S,) each source's identified amplitude relative to the model file's law [-].
    """

    t_ns: int
    omega_rad_s: float
    theta_rad: float
    forces_n: np.ndarray
    force_std_n: np.ndarray
    amplitude_n: np.ndarray
    amplitude_std_n: np.ndarray
    phase_rad: np.ndarray
    phase_std_rad: np.ndarray
    excitation_n: np.ndarray
    nis: float
    amplitude_factor: np.ndarray = None


@dataclass(frozen=True, eq=False)
class StepEstimates:
    """The steps one :meth:`LiveEstimation.advance` filtered: times (K,) [ns], forces (K, mf) [N], the last report."""

    t_ns: np.ndarray
    forces_n: np.ndarray
    last: EstimateReport


class _Sensor:
    """One sensor's health: counts per reason, samples used, the newest sample taken."""

    def __init__(self, spec):
        self.name, self.quantity = spec.name, spec.quantity
        self.limit = QUANTITY_LIMITS[spec.quantity]
        self.counts = dict.fromkeys(REASONS, 0)
        self.used = self.batches = self.out_of_order = self.gate_rejected = 0
        self.newest_ns = None

    def stale(self, now_ns, timeout_ns):
        return self.newest_ns is None or now_ns - self.newest_ns > timeout_ns


class LiveEstimation:
    """The live estimator of one twin: sample buffer, filter, detectors and per-sensor health.

    Parameters
    ----------
    tables : FilterTables
        The filter's tables (:func:`~rotor_twin.estimate.tables.build_tables` at the twin's step).
    sensors : sequence of SensorSpec
        In the order of ``tables.sensor_labels``.
    settings : TwinSettings
        The ``estimator.*`` fields.
    dt_ns : int
        The twin's step [ns] (the sensors' sample period).
    source_names : sequence of str
        The excitation sources, as the tables order them.
    """

    def __init__(self, tables, sensors, settings, dt_ns, source_names):
        self.tables, self.settings = tables, settings
        self.sensors = [_Sensor(s) for s in sensors]
        self.index = {s.name: i for i, s in enumerate(self.sensors)}
        if tuple(self.index) != tuple(tables.sensor_labels):
            raise ValueError(f"sensors: {tuple(self.index)} are not the tables' {tables.sensor_labels}")
        for s in sensors:
            if int(round(1e9 / s.sample_rate_hz)) != int(dt_ns):
                raise ValueError(f"sensors: {s.name} samples at {s.sample_rate_hz:g} Hz; the estimator steps with "
                                 f"the twin, so every sensor must sample at 1 / dt_s = {1e9 / dt_ns:g} Hz")
        self.dt_ns, self.m = int(dt_ns), len(self.sensors)
        self.source_names = tuple(source_names)
        s = settings
        self.delay_ns = int(round(s.estimator_delay_s * 1e9))
        self.future_ns = int(round(s.estimator_future_tolerance_s * 1e9))
        self.timeout_ns = int(round(s.estimator_sensor_timeout_s * 1e9))
        self.tol_ns = GRID_TOL * self.dt_ns
        self.L = (self.delay_ns + self.future_ns) // self.dt_ns + int(1e9 // self.dt_ns) + 2
        self.settle_steps = int(round(s.estimator_settle_s * 1e9 / self.dt_ns))
        self.accelerometers = [i for i, x in enumerate(self.sensors) if x.quantity == "acceleration"]
        self.unknown = {}                          # unknown sensor name -> samples (at most 16 names kept)
        self._orders = np.array(tables.orders, dtype=float)
        self.recorder = None                       # recorder(t_ns, omega, theta, y, batch) of every filtered run
        self.restarts = 0
        self.reset()

    @property
    def history_steps(self):
        """Steps of speed and angle the twin must keep for the filter (:meth:`TwinCore.keep_history`)."""
        return self.L

    def reset(self, reason=None):
        """Start again (the twin restarted): no grid, no filter, detectors forgotten; counts kept."""
        if reason is not None:
            self.restarts += 1
            self.last_restart = reason
        self.grid0_ns = None
        self.next_k = 0                              # the next grid step to filter
        self.ybuf = np.full((self.L, self.m), np.nan)
        self._seen = np.zeros(self.L, dtype=np.int64)    # the batch that last took each ring row (place)
        self._batch_id = 0
        self.filter = None
        self.last = None
        self.steps = self.steps_missing = 0
        self.start_ns = None
        s, rate = self.settings, 1e9 / self.dt_ns
        budget = s.estimator_alarms_per_day
        self.residual = ResidualTest(ResidualSettings(self.m, rate, 0.5 * budget, 12.0 * budget,
                                                      settle_s=s.estimator_baseline_s))
        share = 0.5 * budget / max(len(self.source_names), 1)
        self.tracked = [TrackedTest(TrackedSettings(share, 24.0 * share, settle_s=s.estimator_baseline_s), n)
                        for n in self.source_names]
        self.band = None
        if self.accelerometers:
            self.band = BandRms(BandRmsSettings(rate), [self.sensors[i].name for i in self.accelerometers])
        self._rate = (None, 0)                       # (twin time, steps) at the last statuses()
        self._pending = []                           # filtered steps not yet judged by the detectors
        self._pending_n = 0

    def warm_up(self):
        """Compile (or load from numba's cache) the filter's kernels on a throwaway filter: a step with
        samples and one without, in the variant's update and, when settling, the full one; and the
        detectors' and the sample checks' loops on throwaway copies."""
        for variant in {self.settings.estimator_variant, "full" if self.settle_steps else "steady"}:
            f = KalmanEstimator(self.tables, variant, 0.0, 0.0, **self._gate())
            y = np.zeros((2, self.m))
            y[1] = np.nan
            f.run(np.zeros(2), np.zeros(2), y)
        t, x = np.array([0, self.dt_ns]), np.array([1.0, np.nan])       # the detectors' loops, on copies
        copy.deepcopy(self.residual).run(t, x)
        for test in self.tracked:
            copy.deepcopy(test).run(t, x, x)
        if self.band is not None:
            copy.deepcopy(self.band).update(0, np.zeros((2, len(self.accelerometers))))
        ok, ring = np.empty(2, dtype=np.bool_), np.full((4, self.m), np.nan)
        screen(x, 1.0, ok)
        place(t, x, ok, 0, self.dt_ns, self.tol_ns, 1 << 62, 0, 4, ring, 0, np.zeros(4, dtype=np.int64), 1)
        steps_at(t, x, x, 2, self.dt_ns, t, np.empty(2), np.empty(2))

    # -- samples -------------------------------------------------------------------------------
    def offer(self, name, first_ns, offsets_ns, values, now_ns):
        """A batch of samples of sensor ``name``: stamps ``first_ns + offsets_ns`` [ns, twin time], values [SI].

        ``now_ns``: the twin's time [ns].  Returns the number of samples taken (the rest are counted
        by reason, :data:`REASONS`)."""
        i = self.index.get(name)
        v = np.ascontiguousarray(values, dtype=float).reshape(-1)
        if i is None:
            if name in self.unknown or len(self.unknown) < 16:
                self.unknown[name] = self.unknown.get(name, 0) + max(len(v), 1)
            return 0
        sen = self.sensors[i]
        sen.batches += 1
        off = np.asarray(offsets_ns, dtype=np.int64).reshape(-1)
        if len(off) != len(v) or not 0 < len(v) <= MAX_BATCH:
            sen.counts["size"] += max(len(v), 1)
            return 0
        t = int(first_ns) + off
        ok = np.empty(len(v), dtype=np.bool_)
        nonfinite, absurd, first = screen(v, sen.limit, ok)
        sen.counts["non_finite"] += nonfinite
        sen.counts["absurd"] += absurd
        if first < 0:
            return 0
        if self.grid0_ns is None or (not self._on_grid(t[first:first + 1]).all() and self._all_stale(now_ns)):
            self._lock(int(t[first]))
        self._batch_id += 1
        off_grid, future, late, dup, n, newest, oldest = place(
            t, v, ok, self.grid0_ns, self.dt_ns, self.tol_ns, now_ns + self.future_ns, self.next_k, self.L,
            self.ybuf, i, self._seen, self._batch_id)
        c = sen.counts
        c["off_grid"] += off_grid
        c["future"] += future
        c["late"] += late
        c["duplicate"] += dup
        if oldest >= 0 and sen.newest_ns is not None and oldest < sen.newest_ns:
            sen.out_of_order += 1                    # within the delay: used
        if n:
            sen.used += n
            sen.newest_ns = newest if sen.newest_ns is None else max(sen.newest_ns, newest)
        return n

    def _on_grid(self, t):
        r = (t - self.grid0_ns) % self.dt_ns
        return np.minimum(r, self.dt_ns - r) <= self.tol_ns

    def _all_stale(self, now_ns):
        return all(s.stale(now_ns, self.timeout_ns) for s in self.sensors)

    def _lock(self, t_ns):
        """Put the sample grid through ``t_ns``: the first sample, or the first after every sensor went STALE."""
        if self.grid0_ns is None:                  # the first sample's grace: steps up to delay before it are open
            self.grid0_ns, self.next_k = t_ns, -(self.delay_ns // self.dt_ns)
            return
        t_next = self.grid0_ns + self.next_k * self.dt_ns      # the next step to filter, on the new phase
        self.grid0_ns = t_ns
        self.next_k = -((t_ns - t_next) // self.dt_ns)
        self.ybuf.fill(np.nan)

    # -- the filter ----------------------------------------------------------------------------
    def advance(self, history, now_ns):
        """Filter every grid step up to ``now_ns - delay`` [ns] the twin has taken (``history``: its
        :class:`~rotor_twin.twin.core.StepHistory`); the steps filtered, or None (none due yet)."""
        if self.grid0_ns is None or history.n == 0:
            return None
        k_end = min((now_ns - self.delay_ns - self.grid0_ns) // self.dt_ns,
                    (history.end_ns - 1 - self.grid0_ns) // self.dt_ns)
        if self.filter is None and not self._first_step(history, k_end):
            return None
        if k_end < self.next_k:
            return None
        if self.grid0_ns + self.next_k * self.dt_ns < history.first_ns:
            self.reset("the twin's time jumped past the steps the filter had not taken")
            return None
        k = np.arange(self.next_k, k_end + 1)
        t = self.grid0_ns + self.dt_ns * k
        try:
            omega, theta = history.at(t)
        except ValueError:
            self.reset("a gap in the twin's steps")
            return None
        rows = k % self.L
        r0 = int(rows[0])
        if r0 + len(k) <= self.L:                     # one stretch of the ring (as a rule)
            y = self.ybuf[r0:r0 + len(k)].copy()
            self.ybuf[r0:r0 + len(k)] = np.nan
        else:
            y = self.ybuf[rows]
            self.ybuf[rows] = np.nan
        if self.filter is None:
            self.filter = KalmanEstimator(self.tables, self.settings.estimator_variant, float(omega[0]),
                                          float(theta[0]), settle_steps=self.settle_steps, **self._gate())
            self.start_ns = int(t[0])
        b = self.filter.run(omega, theta, y)
        if self.recorder is not None:
            self.recorder(t, omega, theta, y, b)
        self.next_k = k_end + 1
        self.steps += len(k)
        self.steps_missing += int(np.count_nonzero(np.isnan(y).any(axis=1)))
        self._count_gate(b, rows)
        self._detect(t, y, b)
        j = len(k) - 1
        phi = self._orders * theta[j] + b.phase_rad[j]
        exc = b.amplitude_n[j, :, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
        self.last = EstimateReport(int(t[j]), float(omega[j]), float(theta[j]), b.forces_n[j], b.force_std_n[j],
                                   b.amplitude_n[j], b.amplitude_std_n[j], b.phase_rad[j], b.phase_std_rad[j], exc,
                                   float(b.nis[j]), b.amplitude_factor[j])   # rows of this run's own arrays
        return StepEstimates(t, b.forces_n, self.last)

    def _first_step(self, history, k_end):
        """Before the filter starts: move ``next_k`` to the earliest step up to ``k_end`` with a sample (the
        steps before it carry nothing), not before the twin's first kept step; False while there is none."""
        lo = max(self.next_k, -((self.grid0_ns - history.first_ns) // self.dt_ns))
        if k_end < lo:
            return False
        k = np.arange(lo, k_end + 1)
        have = np.flatnonzero(~np.isnan(self.ybuf[k % self.L]).all(axis=1))
        if not len(have):
            return False
        first = int(k[have[0]])
        self.ybuf[np.arange(self.next_k, first) % self.L] = np.nan    # before the twin's first step (none, as a rule)
        self.next_k = first
        return True

    def _gate(self):
        g = self.settings.estimator_gate_sigma
        return {"gate_sigma": g} if g > 0 else {}

    def _count_gate(self, b, rows):
        rejected = getattr(b, "rejected", None)            # the gated estimator's per-sample verdicts
        if rejected is not None:
            for i, n in enumerate(np.asarray(rejected).sum(axis=0)):
                self.sensors[i].gate_rejected += int(n)

    def _detect(self, t, y, b):
        """Feed the detectors the steps after the filter's settling (its first covariances are not converged),
        in chunks of :data:`DETECT_S`."""
        settled = self.start_ns + self.settle_steps * self.dt_ns
        if t[-1] < settled:
            return
        if t[0] >= settled:                            # as a rule: all of them (views, no copies)
            amp, a_std, alpha, nis = b.amplitude_n, b.amplitude_std_n, b.amplitude_factor, b.nis
        else:
            keep = t >= settled
            t, y = t[keep], y[keep]
            amp, a_std, alpha, nis = b.amplitude_n[keep], b.amplitude_std_n[keep], b.amplitude_factor[keep], b.nis[keep]
        std = np.divide(a_std * alpha, amp, out=np.full(amp.shape, np.nan), where=amp > 0)
        self._pending.append((t, y, nis, alpha, std))
        self._pending_n += len(t)
        if self._pending_n * self.dt_ns >= DETECT_S * 1e9:
            self._judge()

    def _judge(self):
        t, y, nis, alpha, std = (np.concatenate(a) for a in zip(*self._pending))
        self._pending, self._pending_n = [], 0
        self.residual.run(t, nis)
        for s, test in enumerate(self.tracked):
            test.run(t, alpha[:, s], std[:, s])
        if self.band is not None:
            a = y[:, self.accelerometers]
            full = np.isfinite(a).all(axis=1)
            if full.any():
                self.band.update(int(t[full][-1]), a[full])

    # -- reports -------------------------------------------------------------------------------
    def status_values(self, now_ns):
        """The numbers of :data:`ESTIMATOR_STATUS_FIELDS` at the twin's time ``now_ns`` [ns]."""
        last = self.last
        return ((last.t_ns * 1e-9 if last else -1.0), self.steps, self.steps_missing,
                sum(s.used for s in self.sensors), sum(sum(s.counts.values()) for s in self.sensors),
                sum(s.counts["late"] for s in self.sensors),
                sum(s.stale(now_ns, self.timeout_ns) for s in self.sensors),
                (last.nis if last is not None and math.isfinite(last.nis) else -1.0))

    def statuses(self, now_ns, prefix=""):
        """Diagnostics at the twin's time ``now_ns`` [ns]: (name, level, message, values) tuples."""
        out = [(prefix + "estimator", *self._estimator_status(now_ns))]
        if self.filter is None:
            out.append((prefix + "model fit", OK, "model fit: waiting for the first sensor samples", {}))
        else:
            d = self.residual.status()
            out.append((prefix + "model fit", d.level, d.message, d.values))
            for n, test in zip(self.source_names, self.tracked):
                d = test.status()
                out.append((f"{prefix}excitation {n}", d.level, d.message, d.values))
        for s in self.sensors:
            stale = s.stale(now_ns, self.timeout_ns)
            values = {"samples_used": str(s.used), "batches": str(s.batches), "out_of_order": str(s.out_of_order),
                      "rejected_by_gate": str(s.gate_rejected), **{k: str(v) for k, v in s.counts.items()}}
            age = "never" if s.newest_ns is None else f"{(now_ns - s.newest_ns) * 1e-9:.3g} s ago"
            bad = sum(s.counts.values())
            msg = (f"{s.name}: {'STALE, the filter runs without it' if stale else 'OK'}; newest sample {age}; "
                   f"{s.used} used, {bad} rejected ({s.counts['late']} late, {s.counts['non_finite']} non-finite, "
                   f"{s.counts['absurd']} absurd, {s.counts['size']} in bad batches), {s.out_of_order} batches "
                   "out of order")
            out.append((f"{prefix}sensor {s.name}", STALE if stale else OK, msg, values))
        if self.band is not None:
            for name, d in zip(self.band.names, self.band.status()):
                out.append((f"{prefix}vibration {name}", d.level, d.message, d.values))
        return out

    def _estimator_status(self, now_ns):
        t_prev, n_prev = self._rate
        rate = (self.steps - n_prev) / ((now_ns - t_prev) * 1e-9) if t_prev is not None and now_ns > t_prev else 0.0
        self._rate = (now_ns, self.steps)
        values = {"rate_hz": f"{rate:.6g}", "steps": str(self.steps), "steps_missing_samples": str(self.steps_missing),
                  "delay_s": f"{self.delay_ns * 1e-9:.6g}", "restarts": str(self.restarts),
                  "unknown_sensors": ", ".join(f"{k} ({v})" for k, v in self.unknown.items())}
        if self.last is not None:
            values["estimate_time_s"] = f"{self.last.t_ns * 1e-9:.9f}"
        if self.filter is None:
            return WARN, "estimator: waiting for the first sensor sample; no bearing force is published yet", values
        if self._all_stale(now_ns):
            return WARN, ("estimator: every sensor is STALE; the estimates are the model's prediction from the last "
                          "identified excitation"), values
        return OK, (f"estimator: {rate:.4g} steps/s, {self.delay_ns * 1e-6:g} ms behind the twin"
                    + (f"; unknown sensors: {values['unknown_sensors']}" if self.unknown else "")), values
