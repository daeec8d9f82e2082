"""Load spectra of one case: load-duration and load-revolution distributions, rainflow range-mean counts.

What a drivetrain load specification (IEC 61400-4 practice) reports per bearing and axis besides
DELs:

- **load-duration distribution (LDD)**: the time spent in each force bin [s];
- **load-revolution distribution (LRD)**: the shaft revolutions made in each force bin [-], so
  revolutions / time in a bin is the mean shaft speed there;
- **rainflow range-mean matrix**: counted cycles in each (range, mean) bin.

Bins have fixed widths anchored at 0 (force bin j covers [j w, (j + 1) w), j may be negative), so
the spectra of any cases add bin by bin without agreeing on a range first.  They are kept sparse
(only bins that occur).  Step k holds the force at t_k over [t_k, t_k + dt) with the speed
Omega_k: its time is dt and its revolutions Omega_k dt / (2 pi), so the times of a case sum to its
analysed duration and its revolutions to the rectangle-rule integral of the speed.
"""
import math

import numpy as np

__all__ = ["LoadSpectra", "range_mean_counts", "merge_weighted"]


class LoadSpectra:
    """Load-duration and load-revolution accumulators for ``n_channels`` force channels.

    Parameters
    ----------
    n_channels : int
        Force channels (b1 fx, b1 fy, b2 fx, ...).
    force_bin_n : float
        Width of the force bins [N].
    """

    def __init__(self, n_channels, force_bin_n):
        self.c = int(n_channels)
        self.w = float(force_bin_n)
        self.time_s = [dict() for _ in range(self.c)]
        self.revs = [dict() for _ in range(self.c)]

    def feed(self, forces_n, omega_rad_s, dt_s):
        """Add steps: ``forces_n`` (k, n_channels) [N], ``omega_rad_s`` (k,) [rad/s], step ``dt_s`` [s]."""
        f = np.asarray(forces_n, dtype=float)
        rev = np.asarray(omega_rad_s, dtype=float) * (dt_s / (2.0 * math.pi))
        idx = np.floor(f / self.w).astype(np.int64)
        for c in range(self.c):
            bins, inv = np.unique(idx[:, c], return_inverse=True)
            t = np.bincount(inv, minlength=bins.size) * dt_s
            r = np.bincount(inv, weights=rev, minlength=bins.size)
            tc, rc = self.time_s[c], self.revs[c]
            for j, b in enumerate(bins.tolist()):
                tc[b] = tc.get(b, 0.0) + float(t[j])
                rc[b] = rc.get(b, 0.0) + float(r[j])

    def as_dict(self):
        """Plain lists per channel: ``[{"bin": [...], "time_s": [...], "revs": [...]}]`` (bins ascending)."""
        out = []
        for c in range(self.c):
            keys = sorted(self.time_s[c])
            out.append({"bin": keys, "time_s": [self.time_s[c][k] for k in keys],
                        "revs": [self.revs[c][k] for k in keys]})
        return out


def range_mean_counts(cycles, range_bin_n, mean_bin_n):
    """Counted cycles per (range bin, mean bin) of one channel's :class:`~rotor_twin.fatigue.rainflow.Cycles`.

    Range bin i covers [i w_r, (i + 1) w_r), mean bin j [j w_m, (j + 1) w_m) [N].  Returns
    ``{"range_bin": [...], "mean_bin": [...], "cycles": [...]}`` (sparse, sorted), half cycles as 0.5.
    """
    ri = np.floor(np.asarray(cycles.ranges) / range_bin_n).astype(np.int64)
    mi = np.floor(np.asarray(cycles.means) / mean_bin_n).astype(np.int64)
    if ri.size == 0:
        return {"range_bin": [], "mean_bin": [], "cycles": []}
    pairs, inv = np.unique(np.stack([ri, mi], axis=1), axis=0, return_inverse=True)
    n = np.bincount(inv.reshape(-1), weights=np.asarray(cycles.counts, dtype=float), minlength=pairs.shape[0])
    return {"range_bin": pairs[:, 0].tolist(), "mean_bin": pairs[:, 1].tolist(), "cycles": n.tolist()}


def merge_weighted(items, keys, value_names):
    """Sum sparse spectra with weights: ``items`` [(weight, {key lists..., value lists...})].

    ``keys`` names the bin lists (e.g. ``("bin",)`` or ``("range_bin", "mean_bin")``) and
    ``value_names`` the lists to add, times the weight.  Returns the same form, sorted by bin.
    """
    acc = {}
    for weight, d in items:
        for row in zip(*(d[k] for k in keys), *(d[v] for v in value_names)):
            key, vals = row[:len(keys)], row[len(keys):]
            cur = acc.setdefault(key, [0.0] * len(value_names))
            for i, v in enumerate(vals):
                cur[i] += weight * v
    order = sorted(acc)
    out = {k: [key[i] for key in order] for i, k in enumerate(keys)}
    out.update({v: [acc[key][i] for key in order] for i, v in enumerate(value_names)})
    return out
