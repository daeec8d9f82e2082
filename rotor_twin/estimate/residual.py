"""The residual test: a change the model cannot explain (a bearing's stiffness or damping) in the NIS.

Two statistics run on the filter's NIS stream, each with half the false-alarm budget
(:mod:`.thresholds`), so together they keep ``alarms_per_day``:

- the **window sum** of the NIS over non-overlapping windows of W samples, chi-square with m W
  degrees of freedom for a consistent filter (Bar-Shalom et al. 2001, section 5.4), judged once per
  window against its upper quantile (:func:`.thresholds.window_threshold`); onset: the window's start;
- a **CUSUM** of the log-likelihood ratio of a NIS scaled by ``shift`` (a chi-square scale change,
  :func:`.thresholds.chi2_llr`), with the height that gives ARL_0 = 86400 rate / (budget / 2)
  samples (:func:`.thresholds.cusum_height`, Brook-Evans Markov chain); onset: the sample after its
  last reset (Page's estimate of the change time).  It reacts to small lasting shifts the window
  misses; the window reacts to short large ones.

**Baseline (model error).**  A reduced model's NIS is biased: its mean is mu_0 > m (SDE 20's 3.7 %
model error shows there).  With ``settle_s`` > 0 the test learns mu_0 as the mean NIS of the
samples in the first ``settle_s`` (or takes ``baseline_nis_mean``) and judges q = m NIS / mu_0,
i.e. it takes the healthy NIS as the scaled chi-square mu_0 / m chi2_m (the mean-matching
approximation of Satterthwaite 1946 / Box 1954).  The thresholds are those of chi2_m applied to q,
so a fault must raise the NIS mean by the design ``shift`` over the healthy one, not over m.  What
the scaling does not cover: model error also colours the innovations (correlated NIS samples), which
shortens the true ARL; check it on the healthy data of the case at hand (the 6 h test).

**The learned baseline's own error.**  mu_0 learned from D degrees of freedom (the settling samples)
is itself a chi-square mean, so a window's sum of q is W m times an F(W m, D) variable, not a
chi-square one: its spread is sqrt(1 + W / N) times larger (N settling samples).  For a 10 s window
against 60 s of learning that is 1.08, enough to raise the window alarms 2 to 4 times over the budget
on healthy data whose NIS is otherwise exactly chi-square (the 10 MW shaft with cm 40 on the 0.05
rpm truth grid: mean 4.002, variance 8.01, P(NIS > chi2_4 quantiles 0.01, 0.001) = 0.0100, 0.00099).
Once learned, the window limits are the F quantiles (:func:`.thresholds.window_threshold` with
``baseline_dof``; :attr:`ResidualTest.baseline_dof` = D).  The CUSUM keeps its chi-square height: a
baseline off by its 0.2 % sampling error moves its increments by 0.2 % of a design shift of 50 %.

**Speed (a baseline shape).**  The model error, and so mu_0, depends on the speed: on the 10 MW
shaft with a cm 40 twin in turbulence the healthy mean NIS falls from 3.87 below 6.75 rpm to 3.56 at
9.25 rpm (of m = 4), the same in every wind and seed, while a 10 s window's mean has a chi-square
spread of 0.5 % (tools/bench/fault_detection.py).  A constant baseline then raises window alarms
whenever the speed leaves the range it was learned at.  With ``baseline_shape`` (relative mean NIS
at ``baseline_shape_speeds_rad_s``, linear between, held at the ends; :func:`nis_speed_profile`
makes it from a healthy record) the baseline is mu_0(Omega) = c shape(Omega), and the level c is
learned over the settling period (sum of NIS / sum of shape) or given (``baseline_nis_mean``): the
shape is the twin's (model and filter tuning, the same on every machine of the type), the level the
machine's.  :meth:`ResidualTest.run` then needs the speed of each sample.

A NaN NIS (a step without a sample) is skipped: it does not count in a window nor move the CUSUM.

**Partial rows** (``dof``: the filter's ``nis_dof``, d samples used of m).  Each NIS sample is then
taken as mu_0 / m chi2_d (the bias per sample as learned), so q = m NIS / mu_0 as before, the CUSUM
increment is the exact log-likelihood ratio of chi2_d, slope q - (d / m) offset, and a window sum is
judged against the chi-square quantile of its own degrees of freedom (the sum of d).  The height stays
that of m: with fewer dof the in-control ARL is longer, so the budget is kept (Brook-Evans chain,
m = 4, shift 1.5, 0.5 alarms a day at 2 kHz: ARL_0 x 1.22, 1.71, 2.92 for d = 3, 2, 1), at the price
of a slower detection while sensors are missing.  A sample with d = 0 is skipped.  Without ``dof``
every finite sample counts as m.
Alarms latch the level at ERROR until :meth:`ResidualTest.reset`; after an alarm each statistic
restarts (so the alarm count of a long healthy run is the false-alarm count the budget is about).
WARN: a statistic at or above its height for the warn budget ``warn_per_day``.
"""
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .thresholds import (
    ERROR,
    OK,
    WARN,
    AlarmLog,
    Detection,
    check_budgets,
    check_positive,
    chi2_llr,
    cusum_height,
    judgements_per_alarm,
    window_threshold,
)

__all__ = ["ResidualSettings", "ResidualThresholds", "ResidualTest", "ResidualRun", "Alarm", "nis_speed_profile"]


@dataclass(frozen=True)
class ResidualSettings:
    """Settings of :class:`ResidualTest`.

    Attributes
    ----------
    n_sensors : int
        m, the degrees of freedom of one NIS sample, >= 1.
    rate_hz : float
        NIS samples per second (the filter's step rate) [Hz], > 0.
    alarms_per_day : float
        False-alarm budget of the whole test [1/day], > 0.
    warn_per_day : float
        Budget of the WARN level [1/day], >= alarms_per_day.
    window_s : float
        Length of the window sum [s] (rounded to whole samples, >= 1).
    shift : float
        Design ratio of the faulty to the healthy NIS mean of the CUSUM, > 1.
    settle_s : float
        Baseline learning time from the first sample [s], >= 0 (0: no learning).
    baseline_nis_mean : float or None
        mu_0, the healthy mean NIS, > 0; None: m, or learned when ``settle_s`` > 0.  With a shape, the
        level c of mu_0(Omega) = c shape(Omega).
    baseline_shape_speeds_rad_s : tuple of float
        Speeds of the baseline shape [rad/s], increasing; () for a constant baseline.
    baseline_shape : tuple of float
        The healthy mean NIS at those speeds, relative (any scale) [-], each > 0.
    """
    n_sensors: int
    rate_hz: float
    alarms_per_day: float = 1.0
    warn_per_day: float = 24.0
    window_s: float = 1.0
    shift: float = 1.5
    settle_s: float = 60.0
    baseline_nis_mean: float = None
    baseline_shape_speeds_rad_s: tuple = ()
    baseline_shape: tuple = ()

    def __post_init__(self):
        if not (isinstance(self.n_sensors, (int, np.integer)) and self.n_sensors >= 1):
            raise ValueError(f"n_sensors: {self.n_sensors!r} must be an integer >= 1")
        check_positive("rate_hz", self.rate_hz)
        check_budgets(self.alarms_per_day, self.warn_per_day)
        check_positive("window_s", self.window_s)
        check_positive("settle_s", self.settle_s, strict=False)
        if not (np.isfinite(float(self.shift)) and self.shift > 1.0):
            raise ValueError(f"shift: {self.shift!r} must be finite and > 1")
        if self.baseline_nis_mean is not None:
            check_positive("baseline_nis_mean", self.baseline_nis_mean)
        w, v = np.asarray(self.baseline_shape_speeds_rad_s, float), np.asarray(self.baseline_shape, float)
        if w.ndim != 1 or w.shape != v.shape:
            raise ValueError(f"baseline_shape: {v.size} values for {w.size} speeds; give one per speed")
        if w.size and not (np.all(np.isfinite(w)) and np.all(np.diff(w) > 0)):
            raise ValueError("baseline_shape_speeds_rad_s: must be finite and increasing")
        if w.size and not (np.all(np.isfinite(v)) and np.all(v > 0)):
            raise ValueError("baseline_shape: every value must be finite and > 0")

    def shape_at(self, omega_rad_s):
        """shape(Omega) [-]: 1 without a shape, else linear in the table, held at its ends."""
        if not len(self.baseline_shape):
            return np.ones(np.shape(omega_rad_s))
        return np.interp(omega_rad_s, self.baseline_shape_speeds_rad_s, self.baseline_shape)

    @property
    def window_steps(self):
        """W, samples per window (>= 1)."""
        return max(1, int(round(self.window_s * self.rate_hz)))


class ResidualThresholds(NamedTuple):
    """The thresholds of a :class:`ResidualSettings` (:func:`ResidualThresholds.of`).

    window_error, window_warn : float
        Limits of the window sum of q [-] (chi2 with m W dof, upper quantiles).
    cusum_error, cusum_warn : float
        CUSUM heights [-].
    slope, offset : float
        The CUSUM increment s = slope q - offset.
    """
    window_error: float
    window_warn: float
    cusum_error: float
    cusum_warn: float
    slope: float
    offset: float

    @classmethod
    def of(cls, s: ResidualSettings):
        m, W, r = int(s.n_sensors), s.window_steps, float(s.rate_hz)
        half_e, half_w = 0.5 * float(s.alarms_per_day), 0.5 * float(s.warn_per_day)
        slope, offset = chi2_llr(m, float(s.shift))
        return cls(window_threshold(half_e, r, W, m), window_threshold(half_w, r, W, m),
                   cusum_height(judgements_per_alarm(half_e, r), m, float(s.shift)),
                   cusum_height(judgements_per_alarm(half_w, r), m, float(s.shift)), slope, offset)


class Alarm(NamedTuple):
    """One alarm: ``kind`` 'window' or 'cusum', raised at ``t_ns``, estimated onset ``onset_ns`` [ns]."""
    kind: str
    t_ns: int
    onset_ns: int
    value: float


class ResidualRun(NamedTuple):
    """Per-sample statistics of :meth:`ResidualTest.run` over K samples.

    q : (K,) the normalised NIS m NIS / mu_0(Omega) (NaN while settling or skipped) [-].
    cusum : (K,) the CUSUM after the sample [-].
    window_sum : (K,) the window sum of q at a window's last sample, NaN elsewhere [-].
    alarms : list of Alarm raised in these samples.
    """
    q: np.ndarray
    cusum: np.ndarray
    window_sum: np.ndarray
    alarms: list


class ResidualTest:
    """Windowed chi-square and CUSUM tests of the NIS; streaming (:meth:`update`) or batch (:meth:`run`), same result.

    Parameters
    ----------
    settings : ResidualSettings
    """

    def __init__(self, settings: ResidualSettings):
        self.settings = settings
        self.thresholds = ResidualThresholds.of(settings)
        self.reset()

    def reset(self):
        """Forget everything: the baseline (unless given), the statistics, the alarms."""
        s = self.settings
        self.t0_ns = None
        self._settle_sum, self._settle_n, self._settle_dof, self._settle_partial = 0.0, 0, 0, False
        self._settle_d = 0                               # degrees of freedom learned from (the F law's D)
        self.baseline_dof = None                         # D once learned; None: a given baseline
        self._limits = {}
        self.last_window_error, self.last_window_warn = self.thresholds.window_error, self.thresholds.window_warn
        if s.baseline_nis_mean is not None:
            self.baseline = float(s.baseline_nis_mean)
        elif s.settle_s > 0.0:
            self.baseline = None
        else:
            self.baseline = float(s.n_sensors)
        self.alarms = AlarmLog()
        self.t_ns = None
        self.restart()

    def restart(self):
        """Start the statistics afresh (CUSUM 0, an empty window), keeping the baseline and the alarms.

        A detector that knows the NIS is disturbed for a while (the filter re-tracking an excitation
        step, :mod:`.detect`) restarts the test when that is over, so only what persists is judged.
        """
        self.g, self.g_onset_ns = 0.0, None
        self.w_sum, self.w_n, self.w_start_ns, self.w_dof = 0.0, 0, None, 0
        self.last_window_sum = np.nan

    def _window_limits(self, dof):
        """(error, warn) limits of a window sum with ``dof`` degrees of freedom in all (F law once learned)."""
        s, th = self.settings, self.thresholds
        W = s.window_steps
        if dof == W * int(s.n_sensors) and self.baseline_dof is None:
            return th.window_error, th.window_warn
        if dof not in self._limits:
            r, D = float(s.rate_hz), self.baseline_dof
            self._limits[dof] = (window_threshold(0.5 * float(s.alarms_per_day), r, W, dof / W, D),
                                 window_threshold(0.5 * float(s.warn_per_day), r, W, dof / W, D))
        return self._limits[dof]

    @property
    def window_limit(self):
        """The alarm limit of a full window's sum of q [-] (:attr:`thresholds` until a baseline is learned)."""
        return self._window_limits(self.settings.window_steps * int(self.settings.n_sensors))[0]

    def run(self, t_ns, nis, omega_rad_s=None, dof=None) -> ResidualRun:
        """Judge K samples: stamps (K,) [ns, int], NIS (K,) [-], with a baseline shape the speeds (K,)
        [rad/s], and optionally the samples each used (K,) int (module docstring: partial rows); the
        test's state carries over between calls."""
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        x = np.asarray(nis, dtype=float).reshape(-1)
        if t.shape != x.shape:
            raise ValueError(f"nis: {x.shape} samples for {t.shape} stamps")
        if len(self.settings.baseline_shape):
            if omega_rad_s is None or np.shape(omega_rad_s) != t.shape:
                raise ValueError(f"omega_rad_s: the baseline shape needs the speed of each of the {len(t)} samples")
            shl = self.settings.shape_at(np.asarray(omega_rad_s, dtype=float)).tolist()
        else:
            shl = None
        s, th = self.settings, self.thresholds
        mi = int(s.n_sensors)
        if dof is None:
            dl = [mi] * len(x)
        else:
            d = np.asarray(dof).reshape(-1)
            if d.shape != x.shape or np.any(d < 0) or np.any(d > mi):
                raise ValueError(f"dof: expected {x.shape[0]} integers in [0, {mi}], got shape {d.shape}")
            dl = d.astype(np.int64).tolist()
        m, W, settle_ns = float(s.n_sensors), s.window_steps, int(round(s.settle_s * 1e9))
        slope, offset, h = th.slope, th.offset, th.cusum_error
        K = len(x)
        q_out, g_out, w_out = np.full(K, np.nan), np.empty(K), np.full(K, np.nan)
        new = []
        tl, xl = t.tolist(), x.tolist()
        g, g_on = self.g, self.g_onset_ns
        ws, wn, w0, wd = self.w_sum, self.w_n, self.w_start_ns, self.w_dof
        for k in range(K):
            tk, v, dk = tl[k], xl[k], dl[k]
            if dk == 0:
                v = np.nan
            if self.t0_ns is None:
                self.t0_ns = tk
            sh = 1.0 if shl is None else shl[k]
            if self.baseline is None:                      # learning mu_0 (the level c of c shape)
                if tk - self.t0_ns < settle_ns:
                    if v - v == 0.0:
                        self._settle_sum += v
                        self._settle_n += sh
                        self._settle_dof += dk * sh
                        self._settle_d += dk
                        self._settle_partial |= dk != mi
                    g_out[k] = g
                    continue
                if not self._settle_partial:
                    self.baseline = self._settle_sum / self._settle_n if self._settle_n else m
                else:                                      # partial rows: per degree of freedom, times m
                    self.baseline = m * self._settle_sum / self._settle_dof
                if self._settle_d:
                    self.baseline_dof = self._settle_d
                    self._limits = {}
                    self.last_window_error, self.last_window_warn = self._window_limits(W * mi)
            if v - v != 0.0:                             # NaN or inf: skipped
                g_out[k] = g
                continue
            q = m * v / (self.baseline * sh)
            q_out[k] = q
            g_new = g + slope * q - (offset if dk == mi else offset * dk / m)
            if g_new <= 0.0:
                g, g_on = 0.0, None
            else:
                if g == 0.0:
                    g_on = tk                              # first sample after the last reset
                g = g_new
                if g >= h:
                    new.append(Alarm("cusum", tk, g_on, g))
                    g, g_on = 0.0, None
            g_out[k] = g
            if wn == 0:
                w0 = tk
            ws += q
            wn += 1
            wd += dk
            if wn == W:
                w_out[k] = ws
                self.last_window_sum = ws
                self.last_window_error, self.last_window_warn = self._window_limits(wd)
                if ws >= self.last_window_error:
                    new.append(Alarm("window", tk, w0, ws))
                ws, wn, wd = 0.0, 0, 0
        self.g, self.g_onset_ns = g, g_on
        self.w_sum, self.w_n, self.w_start_ns, self.w_dof = ws, wn, w0, wd
        if K:
            self.t_ns = tl[-1]
        self.alarms.extend(new)
        return ResidualRun(q_out, g_out, w_out, new)

    def update(self, t_ns, nis, omega_rad_s=None, dof=None) -> Detection:
        """Judge one sample (stamp [ns], NIS [-], speed [rad/s] with a baseline shape, optionally its
        samples used) and return :meth:`status`."""
        self.run([t_ns], [nis], None if omega_rad_s is None else [omega_rad_s], None if dof is None else [dof])
        return self.status()

    @property
    def level(self):
        """ERROR after any alarm (latched), WARN with a statistic at its warn height, else OK."""
        if self.alarms:
            return ERROR
        th = self.thresholds
        if self.g >= th.cusum_warn or self.last_window_sum >= self.last_window_warn:
            return WARN
        return OK

    def status(self) -> Detection:
        """The test's state as a diagnostic: level, one line, and the statistics against their limits."""
        th, W = self.thresholds, self.settings.window_steps
        lvl = self.level
        values = {"cusum": f"{self.g:.6g}", "cusum_limit": f"{th.cusum_error:.6g}",
                  "window_nis_mean": f"{self.last_window_sum / W:.6g}",
                  "window_nis_limit": f"{self.last_window_error / W:.6g}", "alarms": str(self.alarms.count),
                  "baseline_nis_mean": f"{self.baseline if self.baseline is not None else np.nan:.6g}"}
        if self.baseline is None:
            return Detection(OK, "model fit: learning the healthy NIS baseline", values)
        if self.alarms:
            a = self.alarms[0]
            values["onset_s"] = f"{a.onset_ns * 1e-9:.6g}"
            values["alarm_s"] = f"{a.t_ns * 1e-9:.6g}"
            return Detection(lvl, f"model fit: NIS {a.kind} alarm at {a.t_ns * 1e-9:.1f} s, change since about "
                             f"{a.onset_ns * 1e-9:.1f} s ({self.alarms.count} alarms)", values)
        msg = (f"model fit: CUSUM {self.g:.3g} of {th.cusum_error:.3g}, window NIS mean "
               f"{self.last_window_sum / W:.3g} of {self.last_window_error / W:.3g}")
        return Detection(lvl, msg + (" (near the limit)" if lvl == WARN else ""), values)


def nis_speed_profile(omega_rad_s, nis, step_rad_s, min_samples=1000):
    """The mean NIS of a healthy record in speed bins: a baseline shape for :class:`ResidualSettings`.

    Parameters
    ----------
    omega_rad_s, nis : (K,)
        Speed [rad/s] and NIS [-] of each sample (NaN NIS skipped).
    step_rad_s : float
        Bin width [rad/s]; bins are centred on multiples of it.
    min_samples : int
        Bins with fewer samples are left out.

    Returns
    -------
    speeds_rad_s, mean_nis, counts : ndarray
        Bin centres with enough samples, their mean NIS [-] and sample counts.
    """
    w = np.asarray(omega_rad_s, dtype=float).reshape(-1)
    x = np.asarray(nis, dtype=float).reshape(-1)
    if w.shape != x.shape:
        raise ValueError(f"nis: {x.shape} samples for {w.shape} speeds")
    check_positive("step_rad_s", step_rad_s)
    ok = np.isfinite(x) & np.isfinite(w)
    b = np.rint(w[ok] / step_rad_s).astype(np.int64)
    if not b.size:
        raise ValueError("nis: no finite sample to profile")
    b0 = b.min()
    n = np.bincount(b - b0)
    tot = np.bincount(b - b0, weights=x[ok])
    keep = n >= min_samples
    return (b0 + np.flatnonzero(keep)) * step_rad_s, tot[keep] / n[keep], n[keep]
