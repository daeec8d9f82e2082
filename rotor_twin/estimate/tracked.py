"""The tracked-change test: a change the filter follows (excitation growth) in an identified amplitude.

The filter identifies each source's amplitude factor alpha_k with a standard deviation sigma_k.  A
healthy machine keeps alpha at its baseline alpha_0 (learned over a settling period, or given); the
test judges the standardised deviation

    z = (alpha_k - alpha_0) / sqrt(sigma_k^2 + sigma_0^2),

sigma_0 being the std of a learned baseline (the mean of n judged samples: sigma_0^2 = mean sigma^2 / n;
0 for a given one), N(0, 1) under the healthy hypothesis, with a Gaussian mean-shift CUSUM
s = d z - d^2 / 2 (``shift_sigma`` = d, the design shift in stds; and s = -d z - d^2 / 2 for a
decrease when ``direction`` is 'both').  Its height comes from Siegmund's approximation of the ARL
(:func:`.thresholds.gaussian_cusum_height`) for the budget.

**Correlation.**  alpha_k is a filtered random walk, so successive samples are correlated: for a
scalar random walk of rate w [1/sqrt(s)] identified to a steady std sigma, the error is an AR(1)
process with time constant tau = sigma^2 / w^2 (:func:`amplitude_correlation_s`; the steady-state
Kalman filter of a random walk, P^2 = q R in continuous time).  The test judges one sample every
``decorrelation_s`` (take about 3 tau: correlation e^-3 = 0.05 between judgements), so the
judgements are nearly independent, and the budget counts 86400 / decorrelation_s judgements a day.
The onset is the stamp of the last judged sample at which the CUSUM was 0 (the change happened after
it), late by up to about tau, the filter's lag.  A NaN sample or std is skipped.  Alarms latch
ERROR until :meth:`TrackedTest.reset`; the CUSUM restarts after each.

**Scale (model error).**  The filter's std is that of its own model; against a different machine
(the lumped-mass truth) in turbulence the amplitude factor wanders more, with the speed: on the
10 MW shaft with a cm 40 twin the deviations from a learned baseline are 1.3 of the filter's std
(tools/bench/fault_detection.py), so z is not N(0, 1) and the budget is not kept.  With
``learn_scale`` the test learns c^2 = var(alpha) / mean(sigma^2) over every sample of the settling
period (not only the judged ones: more samples, correlated but unbiased) and judges
z = (alpha - alpha_0) / (c sqrt(sigma^2 + sigma_0^2)), with c >= 1 (never more confident than the
filter).  The wander does not shrink where the filter's std does (at speeds where the excitation is
better observed): on the 10 MW shaft the std went from 0.0028 to 0.0015 with the speed while the
deviations stayed about 0.002, and a scale learned at the larger std raised a growth alarm there.  So
the denominator is also at least the deviations' own learned std, sqrt(var(alpha) + sigma_0^2).
"""
from dataclasses import dataclass

import numpy as np

from .residual import Alarm
from .thresholds import (
    ERROR,
    OK,
    WARN,
    AlarmLog,
    Detection,
    check_budgets,
    check_positive,
    gaussian_cusum_height,
    judgements_per_alarm,
)

__all__ = ["TrackedSettings", "TrackedTest", "amplitude_correlation_s", "DIRECTIONS"]

DIRECTIONS = ("up", "both")


def amplitude_correlation_s(std, walk_per_sqrt_s):
    """tau = sigma^2 / w^2: correlation time of an identified amplitude factor's error [s].

    Parameters
    ----------
    std : float
        The filter's steady std of the amplitude factor [-].
    walk_per_sqrt_s : float
        Its random-walk rate (``NoiseSettings.amplitude_walk_per_sqrt_s``) [1/sqrt(s)].
    """
    return float(std) ** 2 / float(walk_per_sqrt_s) ** 2


@dataclass(frozen=True)
class TrackedSettings:
    """Settings of :class:`TrackedTest`.

    Attributes
    ----------
    alarms_per_day, warn_per_day : float
        False-alarm budgets of ERROR and WARN [1/day], 0 < alarms_per_day <= warn_per_day.
    decorrelation_s : float
        Time between judged samples [s], > 0 (about 3 :func:`amplitude_correlation_s`).
    shift_sigma : float
        Design shift d of the CUSUM in stds, > 0.
    settle_s : float
        Baseline learning time from the first sample [s], > 0 unless ``baseline`` is given.
    baseline : float or None
        alpha_0, the healthy amplitude factor, > 0; None: learned.
    direction : {'up', 'both'}
        Growth only, or growth and decrease (each with half the budget).
    learn_scale : bool
        Learn the scale c of the filter's std over the settling period (module docstring); needs
        ``baseline`` None.
    relearn_after_alarm : bool
        After an alarm, learn the baseline (and scale) again over ``settle_s`` from the next sample, so
        the test then judges changes from the new level (the alarm stays latched); needs ``baseline``
        None.  Else the CUSUM restarts against the old baseline and alarms again while the change lasts.
    relearn_delay_s : float
        With ``relearn_after_alarm``, samples in this long after the alarm are skipped before learning
        starts [s], >= 0: an alarm comes while the filter is still tracking the step, and a baseline
        learned from that tail is biased low (on the 10 MW shaft, an excitation step x1.2 relearned at
        once raised a second growth alarm 140 s later).
    """
    alarms_per_day: float = 1.0
    warn_per_day: float = 24.0
    decorrelation_s: float = 5.0
    shift_sigma: float = 3.0
    settle_s: float = 120.0
    baseline: float = None
    direction: str = "up"
    learn_scale: bool = False
    relearn_after_alarm: bool = False
    relearn_delay_s: float = 0.0

    def __post_init__(self):
        check_budgets(self.alarms_per_day, self.warn_per_day)
        check_positive("decorrelation_s", self.decorrelation_s)
        check_positive("shift_sigma", self.shift_sigma)
        check_positive("relearn_delay_s", self.relearn_delay_s, strict=False)
        if self.baseline is None:
            check_positive("settle_s", self.settle_s)
        else:
            check_positive("baseline", self.baseline)
        if self.direction not in DIRECTIONS:
            raise ValueError(f"direction: {self.direction!r} is not one of {', '.join(DIRECTIONS)}")
        if self.learn_scale and self.baseline is not None:
            raise ValueError("learn_scale: the scale is learned with the baseline; give no baseline")
        if self.relearn_after_alarm and self.baseline is not None:
            raise ValueError("relearn_after_alarm: needs a learned baseline; give no baseline")

    def heights(self):
        """(error, warn) CUSUM heights [-] for the budgets, split between the directions."""
        share = 1.0 if self.direction == "up" else 0.5
        rate = 1.0 / float(self.decorrelation_s)
        return tuple(gaussian_cusum_height(judgements_per_alarm(share * b, rate), float(self.shift_sigma))
                     for b in (self.alarms_per_day, self.warn_per_day))


class TrackedTest:
    """CUSUM of one identified amplitude factor against its baseline; streaming or batch, same result.

    Parameters
    ----------
    settings : TrackedSettings
    name : str
        The source's name, for the message.
    """

    def __init__(self, settings: TrackedSettings, name="excitation"):
        self.settings = settings
        self.name = str(name)
        self.height, self.warn_height = settings.heights()
        self.reset()

    def reset(self):
        """Forget the learned baseline, the CUSUMs and the alarms."""
        self.alarms = AlarmLog()
        self._relearn()

    def _relearn(self, hold_until_ns=None):
        self.hold_until_ns = hold_until_ns               # samples before it are skipped (relearn_delay_s)
        s = self.settings
        self.baseline = None if s.baseline is None else float(s.baseline)
        self.baseline_std = 0.0
        self.scale = 1.0
        self.floor = 0.0                                 # the learned deviations' std (learn_scale) [-]
        self._acc = [0.0, 0.0, 0]                        # sum alpha, sum sigma^2, n judged while settling
        self._all = [0.0, 0.0, 0.0, 0]                   # sum alpha, alpha^2, sigma^2, n of every settling sample
        self.t0_ns = self.next_ns = None
        self.g_up = self.g_dn = 0.0
        self.zero_up_ns = self.zero_dn_ns = None         # last judged stamp with the CUSUM at 0
        self.z = np.nan

    def run(self, t_ns, amplitude_factor, std):
        """Judge K samples: stamps (K,) [ns], amplitude factors (K,) [-] and their stds (K,) [-].

        Returns
        -------
        z : ndarray, shape (K,)
            The standardised deviation at judged samples, NaN elsewhere [-].
        g : ndarray, shape (K,)
            The growth CUSUM after each sample [-].
        alarms : list of Alarm
            Alarms raised in these samples (kind 'growth' or 'decrease').
        """
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        a = np.asarray(amplitude_factor, dtype=float).reshape(-1)
        sd = np.asarray(std, dtype=float).reshape(-1)
        if not (t.shape == a.shape == sd.shape):
            raise ValueError(f"amplitude_factor, std: shapes {a.shape}, {sd.shape} for {t.shape} stamps")
        s = self.settings
        d, both = float(s.shift_sigma), s.direction == "both"
        half_d2 = 0.5 * d * d
        step_ns, settle_ns = int(round(s.decorrelation_s * 1e9)), int(round(s.settle_s * 1e9))
        K = len(t)
        z_out, g_out, new = np.full(K, np.nan), np.empty(K), []
        for k, (tk, ak, sk) in enumerate(zip(t.tolist(), a.tolist(), sd.tolist())):
            if not (ak - ak == 0.0 and sk - sk == 0.0 and sk > 0.0):      # NaN, inf or std <= 0
                g_out[k] = self.g_up
                continue
            if self.hold_until_ns is not None:
                if tk < self.hold_until_ns:
                    g_out[k] = self.g_up
                    continue
                self.hold_until_ns = None
            if self.t0_ns is None:
                self.t0_ns, self.next_ns = tk, tk
                self.zero_up_ns = self.zero_dn_ns = tk
            if tk < self.next_ns:
                if self.baseline is None and tk - self.t0_ns < settle_ns:
                    self._learn_all(ak, sk)
                g_out[k] = self.g_up
                continue
            self.next_ns = tk + step_ns
            if self.baseline is None:
                if tk - self.t0_ns < settle_ns:
                    acc = self._acc
                    acc[0] += ak
                    acc[1] += sk * sk
                    acc[2] += 1
                    self._learn_all(ak, sk)
                    g_out[k] = self.g_up
                    self.zero_up_ns = self.zero_dn_ns = tk
                    continue
                n = self._acc[2]
                self.baseline = self._acc[0] / n
                self.baseline_std = (self._acc[1] / n / n) ** 0.5
                if s.learn_scale:
                    sa, saa, sss, na = self._all
                    var = max(saa / na - (sa / na) ** 2, 0.0)
                    self.scale = max(1.0, (var / (sss / na)) ** 0.5)
                    self.floor = (var + self.baseline_std ** 2) ** 0.5
            z = (ak - self.baseline) / max(self.scale * (sk * sk + self.baseline_std ** 2) ** 0.5, self.floor)
            self.z = z_out[k] = z
            self.g_up = max(0.0, self.g_up + d * z - half_d2)
            if self.g_up == 0.0:
                self.zero_up_ns = tk
            elif self.g_up >= self.height:
                new.append(Alarm("growth", tk, self.zero_up_ns, self.g_up))
                self.g_up, self.zero_up_ns = 0.0, tk
            if both:
                self.g_dn = max(0.0, self.g_dn - d * z - half_d2)
                if self.g_dn == 0.0:
                    self.zero_dn_ns = tk
                elif self.g_dn >= self.height:
                    new.append(Alarm("decrease", tk, self.zero_dn_ns, self.g_dn))
                    self.g_dn, self.zero_dn_ns = 0.0, tk
            g_out[k] = self.g_up
            if s.relearn_after_alarm and new and new[-1].t_ns == tk:
                self._relearn(tk + int(round(s.relearn_delay_s * 1e9)))
        self.alarms.extend(new)
        return z_out, g_out, new

    def _learn_all(self, ak, sk):
        acc = self._all
        acc[0] += ak
        acc[1] += ak * ak
        acc[2] += sk * sk
        acc[3] += 1

    def update(self, t_ns, amplitude_factor, std) -> Detection:
        """Judge one sample (stamp [ns], amplitude factor [-], its std [-]) and return :meth:`status`."""
        self.run([t_ns], [amplitude_factor], [std])
        return self.status()

    @property
    def level(self):
        """ERROR after any alarm (latched), WARN with a CUSUM at its warn height, else OK."""
        if self.alarms:
            return ERROR
        return WARN if max(self.g_up, self.g_dn) >= self.warn_height else OK

    def status(self) -> Detection:
        """The test's state as a diagnostic: level, one line, the statistics and the baseline."""
        n = self.name
        base = np.nan if self.baseline is None else self.baseline
        values = {"amplitude_baseline": f"{base:.6g}", "baseline_std": f"{self.baseline_std:.6g}",
                  "std_scale": f"{self.scale:.6g}",
                  "z": f"{self.z:.6g}", "cusum_growth": f"{self.g_up:.6g}", "cusum_decrease": f"{self.g_dn:.6g}",
                  "cusum_limit": f"{self.height:.6g}", "alarms": str(self.alarms.count)}
        if self.baseline is None:
            return Detection(OK, f"{n}: learning the amplitude baseline", values)
        if self.alarms:
            a = self.alarms[0]
            values["onset_s"] = f"{a.onset_ns * 1e-9:.6g}"
            values["alarm_s"] = f"{a.t_ns * 1e-9:.6g}"
            return Detection(ERROR, f"{n}: amplitude {a.kind} at {a.t_ns * 1e-9:.1f} s, change since about "
                             f"{a.onset_ns * 1e-9:.1f} s ({self.alarms.count} alarms)", values)
        lvl = self.level
        return Detection(lvl, f"{n}: amplitude {self.z:+.2f} std from its baseline {base:.4g}, CUSUM "
                         f"{max(self.g_up, self.g_dn):.3g} of {self.height:.3g}", values)
