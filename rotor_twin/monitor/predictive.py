"""Look-ahead warning: forecast a bearing-force exceedance from the speed and its trend.

The twin knows the model's steady-state force amplitude per channel as a function of speed (a
table from the harmonic response).  :class:`SpeedTrend` fits a least-squares line to the speed over
a sliding window; :class:`ExceedanceForecast` extrapolates the speed linearly,
``omega(tau) = omega + rate * tau``, clamped to [0, max table speed].

The amplitude is the table interpolated linearly in speed (held constant outside it), and it is
not monotonic: a resonance peak may lie between the current and the extrapolated speed while both
ends are below the limit.  So the whole table is scanned once, at construction, into the speed
intervals where each channel's amplitude is at or above its warn limit, with exact crossing
speeds (:func:`reach_intervals`); each forecast then finds the first interval the path enters
(:func:`first_reach`).  The path is followed in either direction, so a falling speed about to pass
a resonance below is forecast too; a falling speed whose path only lowers the amplitude forecasts
nothing.
"""
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..units import RAD_S_TO_RPM
from .levels import OK, WARN, fmt_force, fmt_num, fmt_value

__all__ = ["SpeedTrend", "Forecast", "ExceedanceForecast", "reach_intervals", "first_reach"]


class SpeedTrend:
    """Least-squares slope of the speed over a sliding time window.

    Running sums over the samples in (t - window_s, t] give an O(1) update; they are rebuilt from
    the kept samples, relative to the oldest one, once per window turnover so that rounding does
    not accumulate.

    Parameters
    ----------
    window_s : float
        Window length [s], > 0.
    min_samples : int
        Samples needed before the trend is ready, >= 2.
    min_span_fraction : float
        Fraction of the window the samples must span before the trend is ready, in [0, 1].
    """

    def __init__(self, window_s, min_samples=5, min_span_fraction=0.5):
        if not (math.isfinite(window_s) and window_s > 0.0):
            raise ValueError(f"window_s: {window_s} s must be finite and > 0")
        if int(min_samples) < 2:
            raise ValueError(f"min_samples: {min_samples} must be >= 2")
        if not 0.0 <= min_span_fraction <= 1.0:
            raise ValueError(f"min_span_fraction: {min_span_fraction} must lie in [0, 1]")
        self.window_s = float(window_s)
        self.min_samples = int(min_samples)
        self.min_span_fraction = float(min_span_fraction)
        self.ignored = 0
        """Number of non-finite speeds ignored."""
        self.reset()

    def reset(self):
        """Forget every sample."""
        self._buf = deque()
        self._evicted = 0
        self._t_ref = self._w_ref = 0.0
        self._s = [0.0] * 5              # sums of 1, u, w, u^2, u w with u = t - t_ref, w = omega - w_ref

    @property
    def n_samples(self):
        """Number of samples in the window."""
        return len(self._buf)

    @property
    def span_s(self):
        """Time between the oldest and the newest sample in the window [s]."""
        return self._buf[-1][0] - self._buf[0][0] if self._buf else 0.0

    @property
    def ready(self):
        """Whether there are enough samples, spanning enough of the window, to trust :meth:`rate`."""
        return len(self._buf) >= self.min_samples and self.span_s >= self.min_span_fraction * self.window_s

    def update(self, t_s, omega_rad_s):
        """Add a speed sample [rad/s] at time ``t_s`` [s]; non-finite speeds are ignored (counted)."""
        t, w = float(t_s), float(omega_rad_s)
        if not math.isfinite(w) or not math.isfinite(t):
            self.ignored += 1
            return
        if self._buf and t < self._buf[-1][0]:
            self.reset()
        if not self._buf:
            self._t_ref, self._w_ref = t, w
        self._buf.append((t, w))
        self._add(t, w, 1.0)
        cutoff = t - self.window_s
        while self._buf[0][0] <= cutoff:
            self._add(*self._buf.popleft(), -1.0)
            self._evicted += 1
        if self._evicted >= len(self._buf):
            self._rebuild()

    def rate(self):
        """Least-squares slope d(omega)/dt over the window [rad/s^2]; NaN with fewer than 2 distinct times."""
        n, su, sw, suu, suw = self._s
        den = n * suu - su * su
        if n < 2 or not den > 1e-12 * max(suu * n, 1e-300):
            return math.nan
        return (n * suw - su * sw) / den

    def _add(self, t, w, sign):
        u, v = t - self._t_ref, w - self._w_ref
        s = self._s
        s[0] += sign
        s[1] += sign * u
        s[2] += sign * v
        s[3] += sign * u * u
        s[4] += sign * u * v

    def _rebuild(self):
        self._t_ref, self._w_ref = self._buf[0]
        self._s = [0.0] * 5
        for t, w in self._buf:
            self._add(t, w, 1.0)
        self._evicted = 0


def reach_intervals(speeds_rad_s, amplitude_n, limit_n):
    """Speed intervals where a channel's amplitude is at or above its limit.

    The amplitude is the table interpolated linearly in speed and held constant outside it, so the
    set where it reaches the limit is a union of closed intervals whose ends are exact crossings
    inside table intervals (or +-inf where the table edge is above the limit).  Scanning every
    table speed once here means that a forecast finds a resonance peak between the current and the
    extrapolated speed, and not only at the path's ends.

    Parameters
    ----------
    speeds_rad_s : ndarray, shape (s,)
        Table speeds [rad/s], strictly increasing.
    amplitude_n : ndarray, shape (s,)
        One channel's steady-state amplitude at those speeds [N].
    limit_n : float
        The limit [N]; reached when amplitude >= limit.

    Returns
    -------
    list of (float, float)
        Disjoint intervals [lo, hi] [rad/s] in increasing order.
    """
    s, a = speeds_rad_s, amplitude_n
    out = []
    lo = None
    for i in range(len(s)):
        up = a[i] >= limit_n
        if up and lo is None:
            lo = -math.inf if i == 0 else float(s[i - 1] + (limit_n - a[i - 1]) / (a[i] - a[i - 1]) * (s[i] - s[i - 1]))
        elif not up and lo is not None:
            out.append((lo, float(s[i - 1] + (limit_n - a[i - 1]) / (a[i] - a[i - 1]) * (s[i] - s[i - 1]))))
            lo = None
    if lo is not None:
        out.append((lo, math.inf))
    return out


def first_reach(intervals, w_from, w_to):
    """First speed in ``intervals`` met going from ``w_from`` to ``w_to`` [rad/s] (either way), or None.

    Returns ``w_from`` itself when it already lies in an interval.
    """
    if w_to >= w_from:
        for lo, hi in intervals:
            if hi >= w_from:
                return w_from if lo <= w_from else (lo if lo <= w_to else None)
    else:
        for lo, hi in reversed(intervals):
            if lo <= w_from:
                return w_from if hi >= w_from else (hi if hi >= w_to else None)
    return None


@dataclass(frozen=True, eq=False)
class Forecast:
    """The result of one forecast.

    Attributes
    ----------
    level : int
        WARN when some channel is forecast to reach its warn limit within (0, horizon], else OK.
    message : str
        One line, e.g. 'bearing_2.fy forecast to exceed 30.0 kN in 4.2 s (speed rising 0.21 rpm/s,
        reaches 6.4 rpm)'.
    values : dict of str to str
        speed_rad_s, rate_rad_s2, horizon_s, time_to_exceed_s, channel, speed_at_exceedance_rad_s,
        already_above (comma-separated channel names).
    time_to_exceed_s : float
        Smallest time to reach a warn limit over the channels not already above it [s]; inf if none.
    channel : str or None
        The channel that reaches its limit first.
    speed_at_exceedance_rad_s : float
        The extrapolated speed at that time [rad/s]; NaN if none.
    channel_time_to_exceed_s : ndarray, shape (n,)
        Per channel: 0 if the amplitude at the current speed is already at or above the limit, the
        time to reach it within the horizon [s], or inf.
    speed_rad_s, rate_rad_s2 : float
        The speed used [rad/s] and its trend [rad/s^2] (NaN until the trend is ready).
    """
    level: int
    message: str
    values: dict
    time_to_exceed_s: float
    channel: object
    speed_at_exceedance_rad_s: float
    channel_time_to_exceed_s: np.ndarray = field(repr=False)
    speed_rad_s: float
    rate_rad_s2: float


class ExceedanceForecast:
    """Forecast, from the speed trend, that a channel's steady-state amplitude will reach its warn limit.

    Parameters
    ----------
    speeds_rad_s : array_like, shape (s,)
        Table speeds [rad/s], strictly increasing and >= 0.
    amplitude_n : array_like, shape (s, n)
        Steady-state force amplitude per speed and channel [N], finite and >= 0.
    warn_n : float or array_like, shape (n,)
        Warn limit per channel [N], > 0.
    horizon_s : float
        How far ahead to look [s], > 0.
    min_rate_rad_s2 : float
        Speed rates with a smaller magnitude count as steady: no forecast [rad/s^2], >= 0.
    trend_window_s : float
        Window of the speed trend [s] (see :class:`SpeedTrend`).
    channel_names : sequence of str, optional
        One name per channel; default 'ch0', 'ch1', ...
    """

    def __init__(self, speeds_rad_s, amplitude_n, warn_n, horizon_s, min_rate_rad_s2, trend_window_s=2.0,
                 channel_names=None):
        speeds = np.array(speeds_rad_s, dtype=float)
        amp = np.array(amplitude_n, dtype=float)
        if speeds.ndim != 1 or speeds.size < 1 or amp.ndim != 2 or amp.shape[0] != speeds.size:
            raise ValueError(f"speeds_rad_s, amplitude_n: shapes {speeds.shape}, {amp.shape}; expected (s,), (s, n)")
        if not (np.all(np.isfinite(speeds)) and speeds[0] >= 0.0 and np.all(np.diff(speeds) > 0.0)):
            raise ValueError("speeds_rad_s: must be finite, >= 0 and strictly increasing")
        if not (np.all(np.isfinite(amp)) and np.all(amp >= 0.0)):
            raise ValueError("amplitude_n: must be finite and >= 0")
        n = amp.shape[1]
        try:
            warn = np.broadcast_to(np.asarray(warn_n, dtype=float), (n,)).copy()
        except ValueError:
            raise ValueError(f"warn_n: shape {np.shape(warn_n)} does not fit {n} channels") from None
        if not (np.all(np.isfinite(warn)) and np.all(warn > 0.0)):
            raise ValueError(f"warn_n: {warn_n} N must be finite and > 0")
        if not (math.isfinite(horizon_s) and horizon_s > 0.0):
            raise ValueError(f"horizon_s: {horizon_s} s must be finite and > 0")
        if not (math.isfinite(min_rate_rad_s2) and min_rate_rad_s2 >= 0.0):
            raise ValueError(f"min_rate_rad_s2: {min_rate_rad_s2} rad/s^2 must be finite and >= 0")
        names = [f"ch{i}" for i in range(n)] if channel_names is None else [str(c) for c in channel_names]
        if len(names) != n:
            raise ValueError(f"channel_names: {len(names)} names for {n} channels")
        for a in (speeds, amp, warn):
            a.flags.writeable = False
        self.speeds_rad_s, self.amplitude_n, self.warn_n = speeds, amp, warn
        self.horizon_s = float(horizon_s)
        self.min_rate_rad_s2 = float(min_rate_rad_s2)
        self.channel_names = tuple(names)
        self.trend = SpeedTrend(trend_window_s)
        self._intervals = [reach_intervals(speeds, amp[:, c], warn[c]) for c in range(n)]

    @property
    def max_speed_rad_s(self):
        """Highest table speed [rad/s]; extrapolated speeds are clamped to [0, this]."""
        return float(self.speeds_rad_s[-1])

    def update(self, t_s, omega_rad_s):
        """Add a speed sample and forecast.

        Parameters
        ----------
        t_s : float
            Time [s].
        omega_rad_s : float
            Current shaft speed [rad/s] (a validated value, see ``inputs.SpeedInput``).

        Returns
        -------
        Forecast
        """
        self.trend.update(t_s, omega_rad_s)
        w0 = float(omega_rad_s)
        if not math.isfinite(w0):
            n = len(self.channel_names)
            values = {"speed_rad_s": "nan", "rate_rad_s2": "nan", "horizon_s": fmt_value(self.horizon_s),
                      "time_to_exceed_s": "inf", "channel": "", "speed_at_exceedance_rad_s": "nan", "already_above": ""}
            return Forecast(OK, f"no forecast: speed not a number ({w0})", values, math.inf, None, math.nan,
                            np.full(n, math.inf), w0, math.nan)
        w0 = min(max(w0, 0.0), self.max_speed_rad_s)
        rate = self.trend.rate() if self.trend.ready else math.nan
        moving = math.isfinite(rate) and rate != 0.0 and abs(rate) >= self.min_rate_rad_s2
        w1 = min(max(w0 + rate * self.horizon_s, 0.0), self.max_speed_rad_s) if moving else w0
        taus, w_hit = [], []
        for iv in self._intervals:
            w = first_reach(iv, w0, w1)
            w_hit.append(math.nan if w is None else w)
            taus.append(math.inf if w is None else (0.0 if w == w0 else min((w - w0) / rate, self.horizon_s)))
        return self._result(w0, w1, rate, moving, taus, w_hit)

    def _result(self, w0, w1, rate, moving, taus, w_hit):
        names = self.channel_names
        now = [c for c, tau in zip(names, taus) if tau == 0.0]
        ahead = [tau if tau > 0.0 else math.inf for tau in taus]
        tte = min(ahead)
        fires = tte < math.inf
        i = ahead.index(tte)
        rpm = RAD_S_TO_RPM
        if fires:
            w_at = w_hit[i]
            sense = "rising" if rate > 0 else "falling"
            msg = (f"{names[i]} forecast to exceed {fmt_force(self.warn_n[i])} in {tte:.1f} s "
                   f"(speed {sense} {abs(rate) * rpm:.2f} rpm/s, reaches {w_at * rpm:.1f} rpm)")
        else:
            w_at = math.nan
            if not self.trend.ready:
                msg = (f"no forecast: speed trend not ready ({self.trend.span_s:.1f} s of data, "
                       f"{self.trend.min_span_fraction * self.trend.window_s:.1f} s needed)")
            elif not moving:
                msg = f"no forecast: speed steady at {w0 * rpm:.1f} rpm ({rate * rpm:+.3f} rpm/s)"
            else:
                msg = (f"no exceedance forecast within {fmt_num(self.horizon_s)} s "
                       f"(speed {w0 * rpm:.1f} -> {w1 * rpm:.1f} rpm at {rate * rpm:+.2f} rpm/s)")
        if now:
            more = f" and {len(now) - 1} more" if len(now) > 1 else ""
            msg += f"; steady-state amplitude at {w0 * rpm:.1f} rpm already at or above warn: {now[0]}{more}"
        values = {"speed_rad_s": fmt_value(w0), "rate_rad_s2": fmt_value(rate), "horizon_s": fmt_value(self.horizon_s),
                  "time_to_exceed_s": fmt_value(tte), "channel": names[i] if fires else "",
                  "speed_at_exceedance_rad_s": fmt_value(w_at), "already_above": ",".join(now)}
        return Forecast(WARN if fires else OK, msg, values, tte, names[i] if fires else None, w_at, np.array(taus),
                        w0, rate)
