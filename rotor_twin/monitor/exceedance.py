"""The exceedance alarm: a warn and an error limit per channel, with hysteresis and delays.

Each channel (one bearing axis) holds two debounced comparators, one per limit.  A comparator
switches on when the value has stayed at or above its limit for ``on_delay_s``, and off when the
value has stayed below ``limit * (1 - hysteresis)`` for ``off_delay_s``.  The channel's level is
ERROR when the error comparator is on, else WARN when the warn one is, else OK.  Both comparators
run at once, so a jump from far below warn to above error raises OK -> ERROR directly after one
on-delay, and a drop from ERROR to zero clears ERROR -> OK after one off-delay.

"Stayed" is judged at the updates: a condition that holds at two successive updates is taken to
have held in between.  A value exactly at a limit counts as reaching it; a value exactly at a
clear threshold does not clear.  A NaN value never changes the level: it is reported, and it
interrupts every pending rise or clear, whose timers start again at the next valid value.  Time
going backwards restarts the pending timers too, keeping the levels.
"""
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .levels import ERROR, OK, STALE, WARN, Status, fmt_force, fmt_value, level_name, worst

__all__ = ["ExceedanceSettings", "ChannelAlarm", "ExceedanceAlarm"]


@dataclass(frozen=True, eq=False)
class ExceedanceSettings:
    """Limits and timing of the exceedance alarm.

    Attributes
    ----------
    warn_n, error_n : float or array_like, shape (n,)
        Warn and error limits [N] (scalars apply to every channel); 0 < warn_n <= error_n.
    hysteresis : float
        Fraction in [0, 1): a level clears only below ``limit * (1 - hysteresis)``.
    on_delay_s : float
        Time the value must stay at or above a limit before the level rises [s], >= 0.
    off_delay_s : float
        Time the value must stay below the clear threshold before the level falls [s], >= 0.
    """
    warn_n: object
    error_n: object
    hysteresis: float = 0.1
    on_delay_s: float = 0.0
    off_delay_s: float = 0.0

    def __post_init__(self):
        if not 0.0 <= self.hysteresis < 1.0:
            raise ValueError(f"hysteresis: {self.hysteresis} must lie in [0, 1)")
        for key in ("on_delay_s", "off_delay_s"):
            x = getattr(self, key)
            if not (math.isfinite(x) and x >= 0.0):
                raise ValueError(f"{key}: {x} s must be finite and >= 0")
        warn, err = np.broadcast_arrays(np.asarray(self.warn_n, float), np.asarray(self.error_n, float))
        if warn.ndim > 1:
            raise ValueError(f"warn_n, error_n: must be scalars or 1-D, got shape {warn.shape}")
        if not (np.all(np.isfinite(warn)) and np.all(warn > 0.0)):
            raise ValueError(f"warn_n: {self.warn_n} N must be finite and > 0")
        if not (np.all(np.isfinite(err)) and np.all(err >= warn)):
            raise ValueError(f"error_n: {self.error_n} N must be finite and >= warn_n")

    def limits(self, n_channels):
        """Warn and error limits broadcast to ``n_channels``: two float arrays [N], shape (n,)."""
        try:
            warn = np.broadcast_to(np.asarray(self.warn_n, float), (n_channels,)).copy()
            err = np.broadcast_to(np.asarray(self.error_n, float), (n_channels,)).copy()
        except ValueError:
            raise ValueError(f"warn_n, error_n: shapes {np.shape(self.warn_n)}, {np.shape(self.error_n)} do not fit "
                             f"{n_channels} channels") from None
        return warn, err


class ChannelAlarm(NamedTuple):
    """The state of one channel after an update; ``message`` and ``values`` are built on access.

    Attributes
    ----------
    channel : str
        Channel name, e.g. 'bearing_2.fy'.
    level : int
        OK, WARN or ERROR.
    value_n : float
        The value judged [N] (NaN if it was not a number).
    warn_n, error_n : float
        The limits [N].
    hysteresis : float
        The clear fraction (clear threshold = limit * (1 - hysteresis)).
    """
    channel: str
    level: int
    value_n: float
    warn_n: float
    error_n: float
    hysteresis: float

    @property
    def limit_n(self):
        """The next limit up from the current level [N]: warn when OK, error when WARN or ERROR."""
        return self.warn_n if self.level == OK else self.error_n

    @property
    def margin_n(self):
        """``limit_n - value_n`` [N] (negative above the limit; NaN for a NaN value)."""
        return self.limit_n - self.value_n

    @property
    def margin_pct(self):
        """The margin as a percentage of ``limit_n``."""
        return 100.0 * self.margin_n / self.limit_n

    @property
    def values(self):
        """Key/value pairs: value_n, warn_n, error_n, margin_n, margin_pct."""
        return {"value_n": fmt_value(self.value_n), "warn_n": fmt_value(self.warn_n),
                "error_n": fmt_value(self.error_n), "margin_n": fmt_value(self.margin_n),
                "margin_pct": fmt_value(self.margin_pct)}

    @property
    def message(self):
        """One line saying where the value stands against the limits."""
        ch, v, w, e, keep = self.channel, self.value_n, self.warn_n, self.error_n, 1.0 - self.hysteresis
        if math.isnan(v):
            return f"{ch} value is not a number; level held at {level_name(self.level)}"
        if self.level == ERROR:
            if v >= e:
                return f"{ch} {fmt_force(v)} at or above error limit {fmt_force(e)}"
            return f"{ch} {fmt_force(v)}, ERROR held until below {fmt_force(e * keep)}"
        if self.level == WARN:
            if v >= e:
                return f"{ch} {fmt_force(v)} at or above error limit {fmt_force(e)} (ERROR after on-delay)"
            if v >= w:
                return f"{ch} {fmt_force(v)} at or above warn limit {fmt_force(w)}, {fmt_force(e - v)} below error"
            return f"{ch} {fmt_force(v)}, WARN held until below {fmt_force(w * keep)}"
        if v >= w:
            return f"{ch} {fmt_force(v)} at or above warn limit {fmt_force(w)} (WARN after on-delay)"
        return f"{ch} {fmt_force(v)}, {fmt_force(w - v)} ({self.margin_pct:.0f} %) below warn limit {fmt_force(w)}"


class ExceedanceAlarm:
    """Warn/error state machines for n channels.

    Parameters
    ----------
    settings : ExceedanceSettings
        Limits, hysteresis and delays.
    channel_names : sequence of str
        One name per channel, e.g. ``RotorModel.bearing_labels()``: 'bearing_1.fx', 'bearing_1.fy', ...
    """

    def __init__(self, settings: ExceedanceSettings, channel_names):
        self.settings = settings
        self.channel_names = tuple(str(c) for c in channel_names)
        n = len(self.channel_names)
        if n < 1:
            raise ValueError("channel_names: at least one channel is needed")
        warn, err = settings.limits(n)
        self._warn = warn.tolist()
        self._err = err.tolist()
        keep = 1.0 - settings.hysteresis
        self._clear_warn = (warn * keep).tolist()
        self._clear_err = (err * keep).tolist()
        self._levels = [OK] * n
        self.nan_count = [0] * n
        """Number of NaN values seen per channel."""
        self._alarms = None
        self._vals = None
        self._t_last = None
        self._restart_timers()

    @property
    def n_channels(self):
        """Number of channels n."""
        return len(self.channel_names)

    @property
    def levels(self):
        """Current level per channel, int array, shape (n,)."""
        return np.array(self._levels)

    @property
    def alarms(self):
        """The results of the latest update (list of ChannelAlarm), or None before the first."""
        if self._alarms is None and self._vals is not None:
            h = self.settings.hysteresis
            self._alarms = [ChannelAlarm(c, lv, v, w, e, h) for c, lv, v, w, e in
                            zip(self.channel_names, self._levels, self._vals, self._warn, self._err)]
        return self._alarms

    def _restart_timers(self):
        n = self.n_channels
        # start time of each pending condition, None when it does not hold
        self._up_w, self._up_e, self._dn_w, self._dn_e = [None] * n, [None] * n, [None] * n, [None] * n

    def reset(self):
        """Return every channel to OK with no pending timers and no history."""
        self._levels = [OK] * self.n_channels
        self.nan_count = [0] * self.n_channels
        self._alarms = self._vals = None
        self._t_last = None
        self._restart_timers()

    def update(self, t_s, values_n):
        """Judge one set of values (:meth:`observe`) and return the results (:attr:`alarms`).

        Parameters
        ----------
        t_s : float
            Time [s].
        values_n : array_like, shape (n,)
            The value per channel [N], typically the moving-window peak of |force|.

        Returns
        -------
        list of ChannelAlarm
            One per channel, in channel order.
        """
        self.observe(t_s, values_n)
        return self.alarms

    def observe(self, t_s, values_n):
        """Judge one set of values, as :meth:`update`, without building the results (the live twin's
        per-tick path: :attr:`alarms` and :meth:`summary` build them when asked)."""
        vals = np.asarray(values_n, dtype=float)
        if vals.shape != (self.n_channels,):
            raise ValueError(f"values_n: shape {vals.shape}, expected ({self.n_channels},)")
        t = float(t_s)
        restart = self._t_last is not None and t < self._t_last
        if restart:
            self._restart_timers()
        self._t_last = t
        up_w, up_e, dn_w, dn_e = self._up_w, self._up_e, self._dn_w, self._dn_e
        vl = vals.tolist()
        n = len(vl)
        if not restart and vl == self._vals and up_w.count(None) == n and up_e.count(None) == n \
                and dn_w.count(None) == n and dn_e.count(None) == n:
            # The same values as last time with no delay running: every level and timer stays as it
            # is (a level that changed, or is about to, always leaves a timer set), so skip the loop.
            return
        on, off = self.settings.on_delay_s, self.settings.off_delay_s
        levels = self._levels
        for i, v in enumerate(vl):
            if v != v:                                   # NaN: hold the level, interrupt the timers
                up_w[i] = up_e[i] = dn_w[i] = dn_e[i] = None
                self.nan_count[i] += 1
                continue
            lvl = levels[i]
            err_on = lvl == ERROR
            warn_on = lvl >= WARN
            if err_on:
                up_e[i] = None
                if v < self._clear_err[i]:
                    if dn_e[i] is None:
                        dn_e[i] = t
                    err_on = t - dn_e[i] < off
                else:
                    dn_e[i] = None
            else:
                dn_e[i] = None
                if v >= self._err[i]:
                    if up_e[i] is None:
                        up_e[i] = t
                    err_on = t - up_e[i] >= on
                else:
                    up_e[i] = None
            if warn_on:
                up_w[i] = None
                if v < self._clear_warn[i]:
                    if dn_w[i] is None:
                        dn_w[i] = t
                    warn_on = t - dn_w[i] < off
                else:
                    dn_w[i] = None
            else:
                dn_w[i] = None
                if v >= self._warn[i]:
                    if up_w[i] is None:
                        up_w[i] = t
                    warn_on = t - up_w[i] >= on
                else:
                    up_w[i] = None
            levels[i] = ERROR if err_on else (WARN if warn_on else OK)
        self._vals = vl
        self._alarms = None

    def summary(self, names=None):
        """One result per bearing, from the latest update; channels pair up as (x, y) in order.

        Parameters
        ----------
        names : sequence of str, optional
            Bearing names, n/2 of them (e.g. 'bearing_2'); by default the channel names up to the
            first '.'.

        Returns
        -------
        list of Status
            Level: the worse of the two channels (STALE before the first update).  Message: the
            worse channel's line, prefixed by the bearing name unless the channel name starts with
            it.  Values: each channel's values, keyed '<axis>.<key>' (e.g. 'fy.margin_n'), the axis
            being the channel name after its '.'.
        """
        n = self.n_channels
        if n % 2:
            raise ValueError(f"summary: {n} channels do not pair up into bearings")
        if names is None:
            names = [c.split(".")[0] for c in self.channel_names[::2]]
        names = list(names)
        if len(names) != n // 2:
            raise ValueError(f"names: {len(names)} bearing names for {n} channels, expected {n // 2}")
        if self.alarms is None:
            return [Status(STALE, f"{b}: no force values yet", {}) for b in names]
        out = []
        for b, (ax, ay) in zip(names, zip(self._alarms[::2], self._alarms[1::2])):
            pair = (ax, ay)
            # worse = higher level, then smaller margin; a NaN margin ranks as closest to the limit
            key = [(a.level, -a.margin_pct if not math.isnan(a.margin_pct) else math.inf) for a in pair]
            bad = pair[0] if key[0] >= key[1] else pair[1]
            values = {}
            for a in pair:
                axis = a.channel.split(".", 1)[1] if "." in a.channel else a.channel
                values.update({f"{axis}.{k}": s for k, s in a.values.items()})
            msg = bad.message if bad.message.startswith(f"{b}.") else f"{b}: {bad.message}"
            out.append(Status(worst(a.level for a in pair), msg, values))
        return out
