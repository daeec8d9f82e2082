"""Scores of an exceedance forecast against what then happened, as forecasters score.

A run gives, per channel, the alarm's state at every output instant (``truth``: at or above WARN)
and the forecast at its own instants: a probability of exceedance within the horizon (the
look-ahead ensemble), or 0/1 (a deterministic forecast).  Definitions (:func:`score_run`):

- a *warning* is the rising edge of "p >= threshold" on a channel not in alarm at that instant;
  it is *true* when the channel's alarm is on at some instant in (t, t + horizon], else a *false
  alarm*; **precision** = true warnings / warnings; **false alarms per hour** over the time the
  forecasts cover;
- an *exceedance episode* starts at a rising edge of the alarm (OK -> WARN or above) more than
  ``min_lead_s`` after the alarm on that channel last cleared (a sooner one continues the episode
  before: no forecast made while the alarm was off could have led it by ``min_lead_s``); it was
  *forecast* when the warning was on at every forecast instant from some time at least
  ``min_lead_s`` before the onset up to the onset; its **lead time** is the onset minus the
  start of that unbroken stretch; **recall** = forecast episodes / episodes (those whose
  horizon before the onset lies inside the run);
- **Brier score** = mean (p - o)^2 over every forecast instant and channel not in alarm at the
  instant whose horizon ends inside the run, o = 1 when the alarm is on in (t, t + horizon]; the
  **reliability diagram** bins those pairs by p (ten bins of 0.1) and compares each bin's mean p
  with its observed frequency (Wilks, *Statistical Methods in the Atmospheric Sciences*, 3rd ed.,
  sec. 8.4).

Times are seconds; arrays are numpy.  :func:`combine` adds the counts of several runs.
"""
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RunScore", "score_run", "combine", "reliability", "BINS"]

BINS = np.linspace(0.0, 1.0, 11)
"""Edges of the reliability diagram's probability bins (the last bin includes 1)."""


@dataclass
class RunScore:
    """Counts and samples of one or more runs (add them with :func:`combine`)."""

    warnings: int = 0
    true_warnings: int = 0
    episodes: int = 0
    forecast_episodes: int = 0
    lead_times_s: list = field(default_factory=list)
    covered_s: float = 0.0
    p: list = field(default_factory=list)            # Brier pairs: forecast probabilities
    o: list = field(default_factory=list)            # and outcomes (0/1)
    missed: list = field(default_factory=list)       # (run, channel, onset_s) of episodes not forecast
    false: list = field(default_factory=list)        # (run, channel, t_s) of false warnings

    def summary(self):
        """The scores as a dict of plain numbers (NaN where undefined)."""
        p, o = np.asarray(self.p, dtype=float), np.asarray(self.o, dtype=float)
        n = p.size
        brier = float(np.mean((p - o) ** 2)) if n else float("nan")
        clim = float(o.mean()) if n else float("nan")
        ref = clim * (1.0 - clim)
        rel = reliability(p, o)
        populated = [b for b in rel if b["count"] >= 10]
        return {
            "warnings": self.warnings, "true_warnings": self.true_warnings,
            "precision": self.true_warnings / self.warnings if self.warnings else float("nan"),
            "episodes": self.episodes, "forecast_episodes": self.forecast_episodes,
            "recall": self.forecast_episodes / self.episodes if self.episodes else float("nan"),
            "median_lead_s": float(np.median(self.lead_times_s)) if self.lead_times_s else float("nan"),
            "false_alarms": self.warnings - self.true_warnings,
            "false_alarms_per_h": (self.warnings - self.true_warnings) / (self.covered_s / 3600.0)
            if self.covered_s > 0 else float("nan"),
            "covered_h": self.covered_s / 3600.0,
            "brier": brier, "brier_climatology": ref,
            "brier_skill": 1.0 - brier / ref if n and ref > 0 else float("nan"),
            "pairs": int(n), "base_rate": clim,
            "reliability": rel,
            "reliability_max_gap": max((abs(b["observed"] - b["mean_p"]) for b in populated), default=float("nan")),
        }


def _wilson(k, n, z=1.96):
    """95 % Wilson score interval of a frequency k / n."""
    if n == 0:
        return float("nan"), float("nan")
    f = k / n
    d = 1.0 + z * z / n
    c = (f + z * z / (2 * n)) / d
    h = z * np.sqrt(f * (1 - f) / n + z * z / (4 * n * n)) / d
    return float(c - h), float(c + h)


def reliability(p, o, edges=BINS):
    """Per probability bin: its edges, the pairs in it, their mean p, the observed frequency and its 95 %
    (Wilson) interval ``ci95`` (list of dicts)."""
    p, o = np.asarray(p, dtype=float), np.asarray(o, dtype=float)
    idx = np.clip(np.searchsorted(edges, p, side="right") - 1, 0, len(edges) - 2)
    out = []
    for b in range(len(edges) - 1):
        sel = idx == b
        k = int(sel.sum())
        out.append({"lo": float(edges[b]), "hi": float(edges[b + 1]), "count": k,
                    "mean_p": float(p[sel].mean()) if k else float("nan"),
                    "observed": float(o[sel].mean()) if k else float("nan"),
                    "ci95": _wilson(float(o[sel].sum()), k)})
    return out


def _rising(on):
    """Indices where a boolean series turns on (index 0 counts when on)."""
    on = np.asarray(on, dtype=bool)
    return np.flatnonzero(on & ~np.concatenate(([False], on[:-1])))


def score_run(truth_t_s, truth_on, fc_t_s, fc_p, horizon_s, threshold=0.5, min_lead_s=10.0, run="", names=None):
    """Score one run's forecasts (see the module docstring).

    Parameters
    ----------
    truth_t_s : ndarray, shape (T,)
        Output instants [s], increasing.
    truth_on : ndarray of bool, shape (T, m)
        The alarm at or above WARN per channel at those instants.
    fc_t_s : ndarray, shape (F,)
        Forecast instants [s], increasing.
    fc_p : ndarray, shape (F, m)
        Probability of exceedance within the horizon per channel (0/1 for a deterministic forecast).
    horizon_s, threshold, min_lead_s : float
        Horizon [s], warning threshold [-], least lead for a forecast episode [s].
    run : str
        The run's name, for the lists of misses and false alarms.
    names : sequence of str, optional
        Channel names for those lists.

    Returns
    -------
    RunScore
    """
    tt = np.asarray(truth_t_s, dtype=float)
    on = np.asarray(truth_on, dtype=bool)
    ft = np.asarray(fc_t_s, dtype=float)
    fp = np.asarray(fc_p, dtype=float)
    m = on.shape[1]
    names = [f"ch{c}" for c in range(m)] if names is None else list(names)
    t_end = tt[-1]
    sc = RunScore()
    resolvable = ft + horizon_s <= t_end + 1e-9
    if resolvable.any():
        sc.covered_s = float(ft[resolvable][-1] - ft[0]) + (ft[1] - ft[0] if ft.size > 1 else 0.0)
    # the alarm at each forecast instant, and whether it is on within (t, t + H]
    i_now = np.clip(np.searchsorted(tt, ft, side="right") - 1, 0, tt.size - 1)
    cum = np.concatenate((np.zeros((1, m), dtype=np.int64), np.cumsum(on, axis=0)))
    lo = np.searchsorted(tt, ft, side="right")
    hi = np.searchsorted(tt, ft + horizon_s, side="right")
    ahead = (cum[hi] - cum[lo]) > 0                         # (F, m)
    now = on[i_now]                                         # (F, m)
    warn = (fp >= threshold) & ~now
    for c in range(m):
        for i in _rising(warn[:, c]):
            if not resolvable[i]:
                continue
            sc.warnings += 1
            if ahead[i, c]:
                sc.true_warnings += 1
            else:
                sc.false.append((run, names[c], float(ft[i])))
        offs = tt[np.flatnonzero(~on[1:, c] & on[:-1, c]) + 1]          # the alarm's falling edges
        for j in _rising(on[:, c]):
            onset = tt[j]
            if j == 0 or onset - horizon_s < ft[0] - 1e-9:
                continue                                    # no forecast could have seen it coming
            prev = offs[offs < onset]
            if prev.size and onset - prev[-1] <= min_lead_s:
                continue                                    # continues the episode before
            sc.episodes += 1
            before = np.flatnonzero(ft < onset)
            k = before[-1] if before.size else -1
            start = None
            while k >= 0 and warn[k, c]:
                start = ft[k]
                k -= 1
            if start is not None and onset - start >= min_lead_s:
                sc.forecast_episodes += 1
                sc.lead_times_s.append(float(onset - start))
            else:
                sc.missed.append((run, names[c], float(onset)))
    pair = resolvable[:, None] & ~now
    sc.p.extend(fp[pair].tolist())
    sc.o.extend(ahead[pair].astype(float).tolist())
    return sc


def combine(scores):
    """The counts of several :class:`RunScore` added up."""
    out = RunScore()
    for s in scores:
        out.warnings += s.warnings
        out.true_warnings += s.true_warnings
        out.episodes += s.episodes
        out.forecast_episodes += s.forecast_episodes
        out.lead_times_s += s.lead_times_s
        out.covered_s += s.covered_s
        out.p += s.p
        out.o += s.o
        out.missed += s.missed
        out.false += s.false
    return out
