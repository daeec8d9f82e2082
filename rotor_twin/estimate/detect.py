"""The fault detector: both tests on one false-alarm budget, and the rule that names the cause.

Two tests watch the filter (issue 17, item 5):

- :class:`~.residual.ResidualTest` on the NIS: a change the model cannot explain (a bearing's
  stiffness or damping) keeps the innovations too large;
- one :class:`~.tracked.TrackedTest` per identified source on its amplitude factor: a change the
  filter follows (excitation growth) moves the amplitude off its baseline.

**Budget.**  ``alarms_per_day`` (and ``warn_per_day``) is the detector's: ``residual_share`` of it
goes to the residual test (which splits it between its window and CUSUM), the rest is split evenly
between the sources' amplitude tests, so the union keeps the budget (Bonferroni).

**Naming the cause (the attribution rule).**  An excitation step also trips the residual test: for
about a second after it, until the filter has re-identified the amplitude, the prediction misses
the new force and the NIS spikes (10 MW shaft, cm 40, 8 m/s turbulence: the NIS mean over the first
0.5 s after a x1.2 step is 11 against 3.85, back at the baseline 1.5 s later; a bearing-3 stiffness
step x0.8 instead leaves it raised by 5-12 % for good).  So the rule:

1. an amplitude alarm (onset t_o, raised at t_a) names the excitation; it opens the interval
   [t_o - ``decorrelation_s``, t_a + ``attribution_s``] (the onset is late by up to one judgement
   spacing), and its test learns its baseline again from the new level once the interval has closed
   (``relearn_after_alarm``, ``relearn_delay_s`` = ``attribution_s``: the filter has re-tracked),
   so it does not alarm again for the same change and blind the residual test with new intervals;
2. a residual alarm inside such an interval is the excitation's too (the re-tracking transient);
3. when an interval closes the residual test restarts (:meth:`~.residual.ResidualTest.restart`):
   what the NIS shows after the filter has re-tracked is judged afresh;
4. any other residual alarm names a model change, once ``attribution_s`` has passed without an
   amplitude alarm claiming it (the amplitude test judges every ``decorrelation_s`` and the filter
   needs about a second to track a step, so its alarm may come some seconds after the residual's).

A model change that also moves an amplitude (an amplitude alarm with the residual spike) is named
the excitation first, then a model change by the residual alarm after the restart if the NIS stays
raised.  Measured by ``tools/bench/fault_detection.py`` (docs/validation.md).

**A lasting fault** makes the tests alarm again and again (each statistic restarts after an alarm).
:attr:`FaultDetector.alarms` is an :class:`~.thresholds.AlarmLog` of *episodes*: an alarm within
``merge_s`` of the latest alarm of the latest episode of its test, kind, cause and source extends
that episode (``count``, ``last_ns``) instead of adding one, and the log keeps the first
and the latest :data:`~.thresholds.ALARMS_KEPT` episodes, so a node's memory and its diagnostic stay
bounded however long the fault lasts.  :meth:`FaultDetector.run` still returns every alarm it named.

:meth:`FaultDetector.run` takes the NIS stream and the amplitude stream of the same stretch of time
(each in time order; state carries over between calls).  The amplitude test runs first over its
samples in the call, so the residual restarts of step 3 are known when the NIS is judged; a
residual alarm is named once time (the NIS stream) has passed its deadline, or at :meth:`flush`.
"""
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .residual import ResidualSettings, ResidualTest
from .thresholds import ERROR, OK, WARN, AlarmLog, Detection, check_budgets, check_positive
from .tracked import DIRECTIONS, TrackedSettings, TrackedTest

__all__ = ["DetectorSettings", "FaultDetector", "FaultAlarm", "CAUSES"]

CAUSES = ("model", "excitation")


@dataclass(frozen=True)
class DetectorSettings:
    """Settings of :class:`FaultDetector`.

    Attributes
    ----------
    alarms_per_day, warn_per_day : float
        False-alarm budgets of the whole detector [1/day], 0 < alarms_per_day <= warn_per_day.
    residual_share : float
        Share of each budget for the residual test, in (0, 1); the rest goes to the amplitude tests.
    window_s, shift, settle_s : float
        The residual test's window [s], CUSUM design ratio [-] and baseline learning time [s]
        (:class:`~.residual.ResidualSettings`).
    decorrelation_s, shift_sigma, amplitude_settle_s : float
        The amplitude tests' judgement spacing [s], design shift [std] and baseline learning time [s]
        (:class:`~.tracked.TrackedSettings`).
    direction : {'up', 'both'}
        Amplitude growth only, or growth and decrease.
    learn_scale : bool
        The amplitude tests learn the scale of the filter's std (:mod:`.tracked`).
    baseline_shape_speeds_rad_s, baseline_shape : tuple of float
        The residual test's baseline shape over speed [rad/s], [-] (:mod:`.residual`); () for none.
    attribution_s : float
        How long after an amplitude alarm a residual alarm is still the excitation's, and how long a
        residual alarm waits for an amplitude alarm to claim it [s], > 0.
    start_s : float
        Samples in the first ``start_s`` after the first one are not judged (the filter locking on:
        its first amplitude estimates are the initial guess) [s], >= 0.
    merge_s : float
        An alarm within this long of the latest alarm of the same test, kind, cause and source
        extends that episode (module docstring) [s], >= 0 (0: only alarms at the same stamp merge).
    """
    alarms_per_day: float = 1.0
    warn_per_day: float = 24.0
    residual_share: float = 0.5
    window_s: float = 1.0
    shift: float = 1.5
    settle_s: float = 60.0
    decorrelation_s: float = 5.0
    shift_sigma: float = 3.0
    amplitude_settle_s: float = 120.0
    direction: str = "up"
    learn_scale: bool = True
    baseline_shape_speeds_rad_s: tuple = ()
    baseline_shape: tuple = ()
    attribution_s: float = 10.0
    start_s: float = 10.0
    merge_s: float = 60.0

    def __post_init__(self):
        check_budgets(self.alarms_per_day, self.warn_per_day)
        check_positive("residual_share", self.residual_share, upper=1.0)
        check_positive("attribution_s", self.attribution_s)
        check_positive("start_s", self.start_s, strict=False)
        check_positive("merge_s", self.merge_s, strict=False)
        if self.direction not in DIRECTIONS:
            raise ValueError(f"direction: {self.direction!r} is not one of {', '.join(DIRECTIONS)}")
        self.residual(1, 1.0)                          # the parts check their own keys
        self.tracked(1)

    def residual(self, n_sensors, rate_hz) -> ResidualSettings:
        """The residual test's settings with its share of the budgets."""
        r = float(self.residual_share)
        return ResidualSettings(n_sensors, rate_hz, r * self.alarms_per_day, r * self.warn_per_day, self.window_s,
                                self.shift, self.settle_s, None, tuple(self.baseline_shape_speeds_rad_s),
                                tuple(self.baseline_shape))

    def tracked(self, n_sources) -> TrackedSettings:
        """Each amplitude test's settings with its share of the budgets."""
        r = (1.0 - float(self.residual_share)) / int(n_sources)
        return TrackedSettings(r * self.alarms_per_day, r * self.warn_per_day, self.decorrelation_s,
                               self.shift_sigma, self.amplitude_settle_s, None, self.direction, self.learn_scale,
                               True, self.attribution_s)


class FaultAlarm(NamedTuple):
    """One alarm and its cause.

    t_ns, onset_ns : int
        When the test raised it and its estimated change time [ns].
    named_ns : int
        When the rule named its cause [ns] (>= t_ns for a residual alarm waiting for the amplitude test).
    test : str
        'residual' or 'amplitude'.
    kind : str
        'cusum' or 'window' (residual), 'growth' or 'decrease' (amplitude).
    cause : str
        'model' or 'excitation'.
    source : str
        The source whose amplitude alarm named the excitation ('' for a model change).
    value : float
        The statistic at the alarm [-].
    count : int
        Alarms in this episode (1 for one alarm; :attr:`FaultDetector.alarms` merges repeats).
    last_ns : int
        The episode's latest alarm [ns] (``t_ns`` for one alarm).
    """
    t_ns: int
    onset_ns: int
    named_ns: int
    test: str
    kind: str
    cause: str
    source: str
    value: float
    count: int = 1
    last_ns: int = None

    @classmethod
    def of(cls, t_ns, onset_ns, named_ns, test, kind, cause, source, value):
        """One alarm (an episode of one)."""
        return cls(int(t_ns), int(onset_ns), int(named_ns), test, kind, cause, source, float(value), 1, int(t_ns))

    def episode_key(self):
        """What an alarm shares with the others of its episode: test, kind, cause, source."""
        return self.test, self.kind, self.cause, self.source

    def extended(self, other):
        """This episode with ``other`` added: its count and latest stamp, the larger statistic."""
        return self._replace(count=self.count + other.count, last_ns=max(self.last_ns, other.last_ns),
                             value=max(self.value, other.value))


class FaultDetector:
    """The residual test, the amplitude tests and the attribution rule (module docstring).

    Parameters
    ----------
    settings : DetectorSettings
    n_sensors : int
        Degrees of freedom of one NIS sample.
    rate_hz : float
        NIS samples per second [Hz].
    sources : sequence of str
        Names of the identified sources (one amplitude test each).
    keep_window_ratios : bool
        Keep every judged window sum over its threshold in :attr:`window_ratios` (an offline tail
        study; a node leaves it off: the list grows with time).

    Attributes
    ----------
    tails : dict of str to float
        The largest value each statistic reached since :meth:`reset`, on a scale where its alarm
        threshold is 1 and 0 is where it starts or its healthy mean: ``cusum`` and ``amplitude``
        the CUSUM over its height, ``window`` the excess of a window sum over its healthy mean m W
        against the threshold's excess (a plain ratio sum / threshold would sit near 1 for any
        window: the threshold of 10 s at 2 kHz is only 2 % above the mean).
    """

    def __init__(self, settings: DetectorSettings, n_sensors, rate_hz, sources=("excitation",),
                 keep_window_ratios=False):
        self.settings = settings
        self.keep_window_ratios = bool(keep_window_ratios)
        self.residual = ResidualTest(settings.residual(n_sensors, rate_hz))
        ts = settings.tracked(len(sources))
        self.tracked = [TrackedTest(ts, name) for name in sources]
        self.sources = tuple(str(s) for s in sources)
        self.reset()

    def reset(self):
        """Forget the baselines, the statistics, the alarms and the tails."""
        self.residual.reset()
        for t in self.tracked:
            t.reset()
        self.alarms = AlarmLog()         # named episodes (FaultAlarm), in the order named
        self.alarm_count = 0             # every named alarm
        self._intervals = []             # (start_ns, end_ns, source) of the excitation's
        self._restarts = []              # pending residual restarts [ns], sorted
        self._pending = []               # residual Alarms waiting for a name
        self.t_ns = self.t0_ns = None
        self.tails = {"cusum": 0.0, "window": 0.0, "amplitude": 0.0}   # the class docstring's tails
        self.window_ratios = []          # judged window sums / their threshold (keep_window_ratios)

    def run(self, t_ns, nis, amp_t_ns, amplitude_factor, amplitude_std, omega_rad_s=None, nis_dof=None):
        """Judge a stretch: NIS stamps (K,) [ns] and samples (K,) [-]; amplitude stamps (J,) [ns], factors
        and stds (J, S) or (J,) for one source [-]; with a baseline shape, the speed at the NIS stamps (K,)
        [rad/s]; optionally each NIS sample's degrees of freedom (K,) (the filter's ``nis_dof``, partial
        rows: :mod:`.residual`).  Returns the alarms named in this call (each one, not merged)."""
        s = self.settings
        att_ns, dec_ns = int(round(s.attribution_s * 1e9)), int(round(s.decorrelation_s * 1e9))
        at = np.asarray(amp_t_ns, dtype=np.int64).reshape(-1)
        af = np.asarray(amplitude_factor, dtype=float).reshape(len(at), -1)
        sd = np.asarray(amplitude_std, dtype=float).reshape(len(at), -1)
        if af.shape[1] != len(self.tracked) or sd.shape != af.shape:
            raise ValueError(f"amplitude_factor, amplitude_std: shapes {af.shape}, {sd.shape}; expected "
                             f"({len(at)}, {len(self.tracked)}) for the sources {', '.join(self.sources)}")
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        x = np.asarray(nis, dtype=float).reshape(-1)
        if t.shape != x.shape:
            raise ValueError(f"nis: {x.shape} samples for {t.shape} stamps")
        w = None if omega_rad_s is None else np.asarray(omega_rad_s, dtype=float).reshape(-1)
        d = None if nis_dof is None else np.asarray(nis_dof).reshape(-1)
        if d is not None and d.shape != t.shape:
            raise ValueError(f"nis_dof: {d.shape} values for {t.shape} stamps")
        if self.t0_ns is None and (len(t) or len(at)):
            self.t0_ns = int(min(t[:1].tolist() + at[:1].tolist()))
        if self.t0_ns is not None:
            start = self.t0_ns + int(round(s.start_s * 1e9))
            ka, kn = int(np.searchsorted(at, start)), int(np.searchsorted(t, start))
            at, af, sd, t, x = at[ka:], af[ka:], sd[ka:], t[kn:], x[kn:]
            w = None if w is None else w[kn:]
            d = None if d is None else d[kn:]
        named = []
        for j, test in enumerate(self.tracked):
            _, g, new = test.run(at, af[:, j], sd[:, j])
            if len(g):
                self.tails["amplitude"] = max(self.tails["amplitude"], float(np.max(g)) / test.height)
            for a in new:
                self.tails["amplitude"] = max(self.tails["amplitude"], a.value / test.height)
                fa = FaultAlarm.of(a.t_ns, a.onset_ns, a.t_ns, "amplitude", a.kind, "excitation", test.name, a.value)
                named.append(fa)
                self._intervals.append((a.onset_ns - dec_ns, a.t_ns + att_ns, test.name))
                self._restarts.append(a.t_ns + att_ns)
        self._restarts.sort()
        a = 0
        while a < len(t):
            cut = len(t)
            while self._restarts and self._restarts[0] <= t[a]:
                self._restarts.pop(0)
                self.residual.restart()
            if self._restarts:
                cut = int(np.searchsorted(t, self._restarts[0], side="left"))
            self._judge(t[a:cut], x[a:cut], None if w is None else w[a:cut], None if d is None else d[a:cut])
            a = cut
        if len(t):
            self.t_ns = int(t[-1])
        named.extend(self._name(self.t_ns))
        named.sort(key=lambda f: f.named_ns)
        self._log(named)
        return named

    def _log(self, named):
        """Add named alarms to the log of episodes (module docstring: a lasting fault)."""
        merge_ns = int(round(self.settings.merge_s * 1e9))
        for fa in named:
            self.alarm_count += 1
            self.alarms.merge(fa, FaultAlarm.episode_key,
                              lambda e, a: e.extended(a) if a.t_ns - e.last_ns <= merge_ns else None)

    def _judge(self, t, x, w, d):
        if not len(t):
            return
        th = self.residual.thresholds
        r = self.residual.run(t, x, w, d)
        self.tails["cusum"] = max(self.tails["cusum"], float(np.max(r.cusum)) / th.cusum_error)
        ws = r.window_sum[np.isfinite(r.window_sum)]
        if len(ws):
            mean = float(self.residual.settings.n_sensors * self.residual.settings.window_steps)
            self.tails["window"] = max(self.tails["window"],
                                       (float(np.max(ws)) - mean) / (self.residual.window_limit - mean))
            if self.keep_window_ratios:
                self.window_ratios.extend((ws / self.residual.window_limit).tolist())
        for al in r.alarms:
            if al.kind == "cusum":
                self.tails["cusum"] = max(self.tails["cusum"], al.value / th.cusum_error)
        self._pending.extend(r.alarms)

    def _name(self, now_ns):
        """Name the pending residual alarms that an interval claims or whose wait is over at ``now_ns``."""
        att_ns = int(round(self.settings.attribution_s * 1e9))
        out, keep = [], []
        for al in self._pending:
            src = next((s for lo, hi, s in self._intervals if lo <= al.t_ns <= hi), None)
            if src is not None:
                named_ns = max(al.t_ns, min(hi for lo, hi, s in self._intervals if lo <= al.t_ns <= hi) - att_ns)
                out.append(FaultAlarm.of(al.t_ns, al.onset_ns, named_ns, "residual", al.kind, "excitation", src,
                                         al.value))
            elif now_ns is not None and now_ns >= al.t_ns + att_ns:
                out.append(FaultAlarm.of(al.t_ns, al.onset_ns, al.t_ns + att_ns, "residual", al.kind, "model", "",
                                         al.value))
            else:
                keep.append(al)
        self._pending = keep
        return out

    def flush(self):
        """Name every pending residual alarm now (the end of a record): unclaimed ones are model changes."""
        now = None if self.t_ns is None else self.t_ns + int(round(self.settings.attribution_s * 1e9))
        named = self._name(now)
        self._log(named)
        return named

    @property
    def baselines(self):
        """The learned baselines: the residual's mean NIS and each source's amplitude factor (NaN while learning)."""
        out = {"nis_mean": np.nan if self.residual.baseline is None else float(self.residual.baseline)}
        for t in self.tracked:
            out[f"{t.name}.amplitude_factor"] = np.nan if t.baseline is None else float(t.baseline)
        return out

    def status(self) -> Detection:
        """The ``model fit`` diagnostic: ERROR with the first named alarm's cause, WARN from either test, else OK."""
        parts = [self.residual.status()] + [t.status() for t in self.tracked]
        values = {"alarms": str(self.alarm_count), "episodes": str(self.alarms.count),
                  "pending": str(len(self._pending))}
        for p, d in zip(["residual"] + [f"amplitude.{n}" for n in self.sources], parts):
            values.update({f"{p}.{k}": v for k, v in d.values.items()})
        if self.alarms:
            a = self.alarms[0]
            what = "a model change (bearing stiffness or damping?)" if a.cause == "model" else \
                f"an excitation change ({a.source} amplitude)"
            last = self.alarms.last
            values["last_alarm_s"] = f"{last.last_ns * 1e-9:.6g}"
            return Detection(ERROR, f"model fit: {what} at {a.t_ns * 1e-9:.1f} s, since about "
                             f"{a.onset_ns * 1e-9:.1f} s ({self.alarm_count} alarms, the latest at "
                             f"{last.last_ns * 1e-9:.1f} s)", values)
        level = max(p.level for p in parts)
        level = WARN if level >= WARN else OK
        return Detection(level, "; ".join(p.message for p in parts), values)
