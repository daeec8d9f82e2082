"""Alarm thresholds from one false-alarm budget, and the result type of every detector.

One parameter sets every threshold: ``alarms_per_day``, the expected number of false alarms per day
of healthy operation.  A test that judges ``n`` statistics per second has a per-judgement false-alarm
probability ``alarms_per_day / (86400 n)`` (a fixed-window test), or an in-control average run length
ARL_0 = ``86400 n / alarms_per_day`` judgements (a CUSUM, restarted after each alarm), and the
threshold is the statistic's quantile (or the CUSUM height) under the healthy hypothesis.  A detector
that runs several tests splits the budget between them, so the union keeps it (Bonferroni).

CUSUM heights (Page 1954): the CUSUM g_k = max(0, g_{k-1} + s_k) of the log-likelihood ratio s_k
alarms at g_k >= h.  :func:`cusum_arl` gives its ARL for any increment distribution by the Markov
chain of Brook and Evans (Biometrika 59 (1972) 539); :func:`siegmund_arl` is Siegmund's closed form
for Gaussian increments (D. Siegmund, *Sequential Analysis*, Springer 1985, eq. (2.56); Basseville
and Nikiforov, *Detection of Abrupt Changes*, 1993, eq. (5.2.44)):

    ARL(h) = (exp(-2 mu b / sigma^2) + 2 mu b / sigma^2 - 1) / (2 mu^2 / sigma^2),  b = h + 1.166 sigma,

with mu, sigma the mean and std of s_k; it is exact for the Gaussian mean-shift CUSUM up to the
overshoot correction 1.166 sigma, and is the threshold of :mod:`.tracked`.  For the NIS CUSUM the
increments are an affine map of a chi-square variable (skewed): there Siegmund's form, with the
increments' exact mean and std, over-states the ARL by more than 2 (1184 against 494 measured at
m = 4, shift 1.5, h = 3.63), so that height is solved with the Markov chain, which a Monte-Carlo run
length matches to its 1.6 % sampling error (test/test_estimate_residual.py).

The levels are those of ``diagnostic_msgs/DiagnosticStatus`` and of :mod:`rotor_twin.monitor.levels`
(OK = 0, WARN = 1, ERROR = 2, STALE = 3), and :class:`Detection` has the fields of its ``Status``
(level, message, values), so the node copies either into a DiagnosticStatus the same way.
"""
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

__all__ = ["OK", "WARN", "ERROR", "STALE", "SECONDS_PER_DAY", "Detection", "check_positive", "judgements_per_alarm",
           "window_threshold", "cusum_arl", "siegmund_arl", "cusum_height", "chi2_llr", "gaussian_cusum_height",
           "AlarmLog", "ALARMS_KEPT"]

OK, WARN, ERROR, STALE = 0, 1, 2, 3
SECONDS_PER_DAY = 86400.0
ALARMS_KEPT = 50
"""How many alarms an :class:`AlarmLog` keeps at each end of a long run (the first and the latest)."""


class AlarmLog:
    """The alarms of a test, bounded for a node that runs for months: the first ``keep`` and the latest ``keep``.

    A lasting fault makes a test alarm again after each restart, so a plain list grows without end.
    The log keeps the first ``keep`` alarms (the onset: what the diagnostic names) and a ring of the
    latest ``keep``, and counts every alarm (:attr:`count`).  Iterating, indexing and ``len`` see the
    kept alarms in time order; a log equals a list of the same alarms when none were dropped.

    Parameters
    ----------
    keep : int
        Alarms kept at each end, >= 1.
    """

    def __init__(self, keep=ALARMS_KEPT):
        if not (isinstance(keep, (int, np.integer)) and keep >= 1):
            raise ValueError(f"keep: {keep!r} must be an integer >= 1")
        self.keep = int(keep)
        self.first, self.latest, self.count = [], deque(maxlen=self.keep), 0

    def append(self, alarm):
        """Log one alarm."""
        self.count += 1
        (self.first if len(self.first) < self.keep else self.latest).append(alarm)

    def extend(self, alarms):
        """Log alarms in time order."""
        for a in alarms:
            self.append(a)

    @property
    def last(self):
        """The latest logged alarm, or None."""
        return self.latest[-1] if self.latest else (self.first[-1] if self.first else None)

    def merge(self, alarm, key, extend):
        """Fold ``alarm`` into the latest kept entry with its ``key(entry)`` as ``extend(entry, alarm)``, which
        returns the grown entry or None (not the same episode: ``alarm`` is appended).  Not a new count."""
        k = key(alarm)
        for part in (self.latest, self.first):
            for i in range(len(part) - 1, -1, -1):
                if key(part[i]) == k:
                    grown = extend(part[i], alarm)
                    if grown is None:
                        break
                    part[i] = grown
                    return
            else:
                continue
            break
        self.append(alarm)

    @property
    def dropped(self):
        """Alarms counted but no longer kept (between the first and the latest)."""
        return self.count - len(self)

    def __len__(self):
        return len(self.first) + len(self.latest)

    def __iter__(self):
        yield from self.first
        yield from self.latest

    def __getitem__(self, i):
        return list(self)[i]

    def __bool__(self):
        return self.count > 0

    def __eq__(self, other):
        if isinstance(other, AlarmLog):
            return self.count == other.count and list(self) == list(other)
        if isinstance(other, (list, tuple)):
            return self.dropped == 0 and list(self) == list(other)
        return NotImplemented

    def __repr__(self):
        return f"AlarmLog({list(self)!r}, count={self.count})"


@dataclass(frozen=True)
class Detection:
    """One detector's result, shaped as :class:`rotor_twin.monitor.levels.Status`.

    Attributes
    ----------
    level : int
        OK, WARN, ERROR or STALE.
    message : str
        One line.
    values : dict of str to str
        Machine-readable key/value pairs (6 significant digits).
    """
    level: int
    message: str
    values: dict = field(default_factory=dict)


def check_budgets(alarms_per_day, warn_per_day):
    """The false-alarm budgets [1/day]: each > 0, the WARN budget at least the alarm budget (one-line ValueError)."""
    check_positive("alarms_per_day", alarms_per_day)
    check_positive("warn_per_day", warn_per_day)
    if not float(warn_per_day) >= float(alarms_per_day):
        raise ValueError(f"warn_per_day: {warn_per_day!r} must be >= alarms_per_day ({alarms_per_day})")


def check_positive(key, value, strict=True, upper=np.inf):
    """Raise a one-line ValueError naming ``key`` unless ``value`` is finite and > 0 (>= 0 if not strict), < upper."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: {value!r} is not a number") from None
    if not (np.isfinite(v) and (v > 0.0 if strict else v >= 0.0) and v < upper):
        rng = f"{'>' if strict else '>='} 0" + ("" if upper == np.inf else f" and < {upper}")
        raise ValueError(f"{key}: {value!r} must be finite and {rng}")
    return v


def judgements_per_alarm(alarms_per_day, judgements_per_s):
    """ARL_0: the number of judgements between false alarms that keeps the budget [-]."""
    return SECONDS_PER_DAY * judgements_per_s / alarms_per_day


def window_threshold(alarms_per_day, rate_hz, window_steps, dof_per_sample, baseline_dof=None):
    """Upper quantile of a sum of ``window_steps`` NIS samples judged once per window.

    Non-overlapping windows of W samples at ``rate_hz`` give 86400 rate / W judgements a day, each a
    chi-square variable with W m degrees of freedom under the healthy hypothesis; the threshold is
    its upper quantile of probability ``alarms_per_day W / (86400 rate)`` [-].

    With ``baseline_dof`` D the sum is of q = m NIS / mu_0 with mu_0 itself a healthy NIS mean learned
    from samples of D degrees of freedom in all (:mod:`.residual`): then sum / (W m) is the ratio of two
    independent chi-square means, F(W m, D) distributed, and the threshold is W m times its quantile.
    The learned baseline's own sampling error is in it: a 10 s window at 2 kHz against 60 s of
    learning has a spread sqrt(1 + 1/6) = 1.08 times the chi-square one, which with the chi-square
    quantile raised window alarms 2 to 4 times the budget on the 10 MW shaft (docs/validation.md).
    """
    alpha = alarms_per_day * window_steps / (SECONDS_PER_DAY * rate_hz)
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alarms_per_day: {alarms_per_day} gives a per-window probability {alpha:.3g} outside (0, 1)")
    dof = window_steps * dof_per_sample
    if baseline_dof is None:
        return float(stats.chi2.isf(alpha, dof))
    return float(dof * stats.f.isf(alpha, dof, float(baseline_dof)))


def chi2_llr(dof, shift):
    """(slope, offset) of the log-likelihood ratio s = slope q - offset of q ~ shift chi2_dof against chi2_dof.

    The density of shift chi2_dof at q is f(q / shift) / shift, so
    s = (1 - 1/shift) q / 2 - (dof / 2) ln(shift).
    """
    return 0.5 * (1.0 - 1.0 / shift), 0.5 * dof * np.log(shift)


def cusum_arl(h, cdf, bins=300):
    """Average run length of the CUSUM max(0, g + s) to g >= h, started at 0 (Brook and Evans 1972).

    Parameters
    ----------
    h : float
        Height, > 0.
    cdf : callable
        P(s <= x) of one increment, vectorised over x.
    bins : int
        Cells of [0, h): state 0 is g in [0, w/2), state i is ((i - 1/2) w, (i + 1/2) w], w = h / (bins - 1/2).

    Returns
    -------
    float
        ARL [judgements] (discretisation error O(1/bins^2); the tests check it against 2 bins).
    """
    w = h / (bins - 0.5)
    c = np.arange(bins) * w                                 # each cell's representative g
    edges = (np.arange(bins) + 0.5) * w                     # upper edges of the cells
    C = cdf(edges[None, :] - c[:, None])                    # P(g' <= edge_j | g = c_i)
    R = np.diff(np.hstack([np.zeros((bins, 1)), C]), axis=1)
    return float(np.linalg.solve(np.eye(bins) - R, np.ones(bins))[0])


def siegmund_arl(h, mu, sigma):
    """Siegmund's approximation of the ARL of a CUSUM with increments of mean ``mu`` (!= 0) and std ``sigma``."""
    b = h + 1.166 * sigma
    r = 2.0 * mu * b / sigma ** 2
    return float((np.exp(-r) + r - 1.0) / (2.0 * mu ** 2 / sigma ** 2))


def _solve_height(arl_of_h, target):
    """The height h with arl_of_h(h) = target (ARL increases with h)."""
    lo, hi = 1e-3, 1.0
    while arl_of_h(hi) < target:
        lo, hi = hi, 2.0 * hi
        if hi > 1e4:
            raise ValueError(f"alarms_per_day: no CUSUM height reaches an ARL of {target:.3g}")
    return float(optimize.brentq(lambda h: np.log(arl_of_h(h)) - np.log(target), lo, hi, xtol=1e-6))


def cusum_height(arl_target, dof, shift, bins=300):
    """CUSUM height h of the NIS chi-square scale test with in-control ARL ``arl_target`` (Markov chain).

    Parameters
    ----------
    arl_target : float
        ARL_0 [judgements].
    dof : int
        Degrees of freedom of one NIS sample (the number of sensors m).
    shift : float
        Design ratio of the faulty NIS mean to the healthy one, > 1.
    """
    slope, offset = chi2_llr(dof, shift)
    return _solve_height(lambda h: cusum_arl(h, lambda x: stats.chi2.cdf((x + offset) / slope, dof), bins),
                         arl_target)


def gaussian_cusum_height(arl_target, shift_sigma):
    """Height of the CUSUM of s = d z - d^2/2 (z ~ N(0, 1) healthy, N(d, 1) faulty) for ARL_0 (Siegmund)."""
    d = shift_sigma
    return _solve_height(lambda h: siegmund_arl(h, -0.5 * d * d, d), arl_target)
