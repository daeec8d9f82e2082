"""Loop health: achieved rate, late ticks, work-time percentiles and sim-time lag of the twin loop.

The twin's fixed-rate loop calls :meth:`LoopHealth.tick` once per tick with the wall time, the sim
time reached, the time spent working and how many model steps it took.  :meth:`LoopHealth.status`
summarises the ticks of the last ``window_s`` seconds of wall time.

Sim-time lag is how far sim time has fallen behind wall time (scaled by ``real_time_factor``)
since the best alignment seen: ``lag = o - min(o)``, with ``o = rtf (wall - wall_0) - (sim - sim_0)``
over the ticks since the last :meth:`resync`.  A loop that keeps up, or catches up with extra
steps, or skips ahead, has a lag near zero; one that cannot keep up has a growing lag.  It is
meaningful only when the loop itself paces sim time against the wall clock: pass
``real_time_factor=None`` when sim time comes from elsewhere (a /clock publisher, a bag), and call
:meth:`resync` after a deliberate pause.
"""
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .levels import ERROR, OK, STALE, WARN, Status, fmt_num, fmt_value

__all__ = ["LoopHealthSpec", "LoopHealth", "LOOP_WINDOW_S"]


LOOP_WINDOW_S = 5.0
"""Default wall-time window of the loop statistics [s]."""


@dataclass(frozen=True)
class LoopHealthSpec:
    """Settings of :class:`LoopHealth`.

    Attributes
    ----------
    rate_hz : float
        Target tick rate [Hz], > 0; the period is 1 / rate_hz.
    window_s : float
        Wall-time window of the statistics [s], > 0.
    real_time_factor : float or None
        Sim seconds per wall second the loop aims at; None when sim time is not paced by this loop.
    late_warn_pct : float
        WARN when more than this percentage of ticks in the window were late [%].
    lag_error_periods : float
        ERROR when sim time lags wall time by more than this many periods.
    stall_periods : float
        ERROR when :meth:`LoopHealth.status` is asked this many periods after the last tick.
    """
    rate_hz: float
    window_s: float = LOOP_WINDOW_S
    real_time_factor: object = 1.0
    late_warn_pct: float = 1.0
    lag_error_periods: float = 10.0
    stall_periods: float = 10.0

    def __post_init__(self):
        for key in ("rate_hz", "window_s", "lag_error_periods", "stall_periods"):
            x = getattr(self, key)
            if not (math.isfinite(x) and x > 0.0):
                raise ValueError(f"loop health: {key} {x} must be finite and > 0")
        if not (math.isfinite(self.late_warn_pct) and self.late_warn_pct >= 0.0):
            raise ValueError(f"loop health: late_warn_pct {self.late_warn_pct} % must be finite and >= 0")
        rtf = self.real_time_factor
        if rtf is not None and not (math.isfinite(rtf) and rtf > 0.0):
            raise ValueError(f"loop health: real_time_factor {rtf} must be finite and > 0, or None")

    @property
    def period_s(self):
        """Target period [s]."""
        return 1.0 / self.rate_hz


class LoopHealth:
    """Statistics of the twin loop over a sliding wall-time window.

    Parameters
    ----------
    rate_hz, window_s, real_time_factor, **kwargs
        See :class:`LoopHealthSpec`.
    """

    def __init__(self, rate_hz, window_s=LOOP_WINDOW_S, real_time_factor=1.0, **kwargs):
        self.spec = LoopHealthSpec(float(rate_hz), float(window_s), real_time_factor, **kwargs)
        self.reset()

    def reset(self):
        """Forget every tick."""
        self._ticks = deque()                    # (wall_t_s, work_s, steps, late)
        self.total_ticks = 0
        self.total_late = 0
        self._wall_last = None
        self.resync()

    def resync(self):
        """Restart the lag measurement at the next tick (after a pause, a restart or a time jump)."""
        self._wall0 = self._sim0 = None
        self._sim_last = None
        self._offset = self._min_offset = 0.0

    def tick(self, wall_t_s, sim_t_s, work_s, steps, late):
        """Record one tick.

        Parameters
        ----------
        wall_t_s : float
            Wall (steady) time at the tick [s].
        sim_t_s : float or None
            Sim time reached at the end of the tick [s]; None or NaN if unknown.
        work_s : float
            Time spent working in the tick [s].
        steps : int
            Model steps taken in the tick.
        late : bool
            Whether the tick started late (missed its slot).
        """
        wall = float(wall_t_s)
        if self._wall_last is not None and wall < self._wall_last:
            self.reset()
        self._wall_last = wall
        late = bool(late)
        self._ticks.append((wall, float(work_s), int(steps), late))
        self.total_ticks += 1
        self.total_late += late
        self._evict(wall)
        if sim_t_s is None or self.spec.real_time_factor is None or not math.isfinite(sim_t_s):
            return
        sim = float(sim_t_s)
        if self._sim_last is not None and sim < self._sim_last:
            self.resync()
        self._sim_last = sim
        if self._wall0 is None:
            self._wall0, self._sim0 = wall, sim
        self._offset = self.spec.real_time_factor * (wall - self._wall0) - (sim - self._sim0)
        self._min_offset = min(self._min_offset, self._offset)

    def _evict(self, wall):
        cutoff = wall - self.spec.window_s
        q = self._ticks
        while q and q[0][0] <= cutoff:
            q.popleft()

    @property
    def lag_s(self):
        """Sim-time lag behind wall time [s]; NaN when not measured."""
        return math.nan if self._wall0 is None else self._offset - self._min_offset

    def status(self, wall_t_s=None):
        """Health over the window ending at ``wall_t_s`` [s] (default: the last tick), as a :class:`Status`.

        Values: rate_hz, target_hz, ticks, late, late_pct, work_p50_us, work_p99_us, work_max_us
        (percentiles interpolate linearly between order statistics), steps_max, lag_s (NaN when
        not measured).  Level: ERROR when the lag exceeds ``lag_error_periods`` periods or no tick
        came for ``stall_periods`` periods; WARN when late ticks exceed ``late_warn_pct`` % or p99
        work exceeds the period; STALE before the first tick; else OK.
        """
        sp = self.spec
        period = sp.period_s
        if self._wall_last is None:
            return Status(STALE, "loop: no tick yet", {"target_hz": fmt_value(sp.rate_hz)})
        now = self._wall_last if wall_t_s is None else max(float(wall_t_s), self._wall_last)
        lag = self.lag_s
        since = now - self._wall_last
        rows = [r for r in self._ticks if r[0] > now - sp.window_s]      # leaves the window itself alone
        n = len(rows)
        n_late = sum(r[3] for r in rows)
        if n:
            wall = np.array([r[0] for r in rows])
            work_us = 1e6 * np.array([r[1] for r in rows])
            p50, p99 = np.percentile(work_us, [50.0, 99.0])
            wmax = float(work_us.max())
            steps_max = max(r[2] for r in rows)
            span = wall[-1] - wall[0]
            rate = (n - 1) / span if n >= 2 and span > 0.0 else math.nan
        else:
            p50 = p99 = wmax = rate = math.nan
            steps_max = 0
        late_pct = 100.0 * n_late / n if n else 0.0
        values = {"rate_hz": fmt_value(rate), "target_hz": fmt_value(sp.rate_hz), "ticks": str(n),
                  "late": str(n_late), "late_pct": fmt_value(late_pct), "work_p50_us": fmt_value(p50),
                  "work_p99_us": fmt_value(p99), "work_max_us": fmt_value(wmax), "steps_max": str(steps_max),
                  "lag_s": fmt_value(lag)}
        text = (f"{rate:.1f} Hz (target {fmt_num(sp.rate_hz)} Hz), {n_late} late ({late_pct:.1f} %), "
                f"work p50 {p50:.0f} us, p99 {p99:.0f} us, max {wmax:.0f} us")
        if math.isfinite(lag):
            text += f", sim lag {1e3 * lag:.1f} ms"
        if since >= sp.stall_periods * period:
            return Status(ERROR, f"loop stalled: no tick for {since:.2f} s ({since / period:.1f} periods); {text}",
                          values)
        if lag > sp.lag_error_periods * period:
            return Status(ERROR, f"loop cannot keep up: sim time {lag:.3f} s ({lag / period:.1f} periods) behind "
                                 f"wall time; {text}", values)
        reasons = []
        if late_pct > sp.late_warn_pct:
            reasons.append(f"{late_pct:.1f} % late ticks > {fmt_num(sp.late_warn_pct)} %")
        if p99 > 1e6 * period:
            reasons.append(f"p99 work {p99:.0f} us > period {1e6 * period:.0f} us")
        if reasons:
            return Status(WARN, "; ".join(reasons) + f"; {text}", values)
        return Status(OK, text, values)
