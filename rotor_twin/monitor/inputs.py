"""Input health: range checks with hold-last-good, rejection counts and staleness.

Every input the twin takes (shaft speed, wind, generator torque and pitch commands, sim time) is
offered here before use.  A rejected value is not used: the last accepted one is held.  Each input
counts its rejections by reason and reports WARN while it has rejected something within the last
``recent_s`` seconds, and STALE when nothing was accepted within ``timeout_s`` (or ever).

Time going backwards (a restarted simulation) restarts the clocks: the held value is treated as
received at the new time, and the recent-rejection log is emptied (the counts are kept).
"""
import math
from collections import Counter, deque
from dataclasses import dataclass
from typing import NamedTuple

from ..config.scenario import MAX_WIND_M_S
from ..units import DEG_TO_RAD, RAD_S_TO_RPM, RAD_TO_DEG
from .levels import OK, STALE, WARN, Status, fmt_num, fmt_value

__all__ = ["Verdict", "ScalarInputSpec", "ScalarInput", "SpeedInput", "ClockInput", "wind_input",
           "torque_command_input", "pitch_command_input", "sim_clock_input", "MAX_WIND_SPEED_M_S",
           "MIN_WIND_TIMEOUT_S", "MAX_TORQUE_COMMAND_N_M", "MIN_PITCH_COMMAND_RAD", "MAX_PITCH_COMMAND_RAD",
           "ABSURD_SPEED_RAD_S", "RECENT_S", "CLOCK_MAX_JUMP_S", "CLOCK_TIMEOUT_S", "CLOCK_TIMEOUT_TICKS"]

# The input limits, named once (the twin and controller_node use these; the wind limit is the scenario
# files' own, defined in the config layer below).
MAX_WIND_SPEED_M_S = MAX_WIND_M_S
"""Largest believable wind speed [m/s] (:data:`rotor_twin.config.scenario.MAX_WIND_M_S`): above the IEC
61400-1 class I 50-year extreme gust (70 m/s)."""
MIN_WIND_TIMEOUT_S = 5.0
"""The wind input is STALE after at least this long without a value [s] (wind topics are slow)."""
MAX_TORQUE_COMMAND_N_M = 5e7
"""Largest believable generator torque command [N m] (about 4 x the 10 MW turbine's rated 11.8 MN m)."""
MIN_PITCH_COMMAND_RAD = -5.0 * DEG_TO_RAD
"""Smallest believable collective pitch command [rad] (-5 deg)."""
MAX_PITCH_COMMAND_RAD = 95.0 * DEG_TO_RAD
"""Largest believable collective pitch command [rad] (95 deg: past feather)."""
ABSURD_SPEED_RAD_S = 1e3
"""A shaft speed this large (about 9500 rpm) is garbage or a unit error, whatever the turbine [rad/s]."""
RECENT_S = 5.0
"""An input reports WARN while it rejected something within this window [s]."""
CLOCK_MAX_JUMP_S = 1.0
"""A forward step of the sim-time stamps larger than this is reported [s]."""
CLOCK_TIMEOUT_S = 5.0
"""The sim clock is STALE after no stamp for this long [s] ..."""
CLOCK_TIMEOUT_TICKS = 10
"""... or for this many tick periods, whichever is longer."""


class Verdict(NamedTuple):
    """What happened to one offered value.

    Attributes
    ----------
    accepted : bool
        Whether the value was taken.
    value_used : float
        The value to use now: the offered one if accepted, else the last accepted (NaN if none).
    reason : str
        Why it was rejected or reported, one line; '' for a plain accept.
    code : str
        Short reason key: '' or, for scalars, 'nan', 'below', 'above'; for the clock 'nan',
        'repeat', 'backwards', and for accepted-but-reported stamps 'jump', 'restart'.
    """
    accepted: bool
    value_used: float
    reason: str
    code: str = ""


class _EventLog:
    """Cumulative counts per code and the events of the last ``recent_s`` seconds."""

    def __init__(self, recent_s):
        self.recent_s = recent_s
        self.counts = Counter()
        self._recent = deque()                   # (t_s, code, reason)

    def add(self, t_s, code, reason):
        self.counts[code] += 1
        self._recent.append((t_s, code, reason))
        self.trim(t_s)

    def trim(self, t_s):
        cutoff = t_s - self.recent_s
        while self._recent and self._recent[0][0] <= cutoff:
            self._recent.popleft()

    def clear_recent(self):
        self._recent.clear()

    def recent(self, t_s):
        """(number, 'k code, k code', last reason) of the events in (t_s - recent_s, t_s]."""
        self.trim(t_s)
        if not self._recent:
            return 0, "", ""
        c = Counter(code for _, code, _ in self._recent)
        return len(self._recent), ", ".join(f"{k} {code}" for code, k in c.items()), self._recent[-1][2]


@dataclass(frozen=True)
class ScalarInputSpec:
    """Settings of a scalar input.

    Attributes
    ----------
    name, unit : str
        For messages, e.g. 'speed', 'rad/s'.
    lo, hi : float
        Accepted range, inclusive [unit].
    timeout_s : float
        STALE when nothing was accepted for longer than this [s], > 0.
    recent_s : float
        WARN while something was rejected within this many seconds [s], > 0.
    alt_unit : str or None
        A second unit shown in parentheses after limits, e.g. 'rpm'.
    alt_scale : float
        Factor from ``unit`` to ``alt_unit``.
    """
    name: str
    unit: str
    lo: float
    hi: float
    timeout_s: float
    recent_s: float = RECENT_S
    alt_unit: object = None
    alt_scale: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and self.lo <= self.hi):
            raise ValueError(f"{self.name}: range [{self.lo}, {self.hi}] {self.unit} must be finite with lo <= hi")
        for key in ("timeout_s", "recent_s"):
            x = getattr(self, key)
            if not (math.isfinite(x) and x > 0.0):
                raise ValueError(f"{self.name}: {key} {x} s must be finite and > 0")

    def show(self, x):
        """``x`` with its unit, plus the second unit if there is one: '2.69 rad/s (25.7 rpm)'."""
        s = f"{fmt_num(x)} {self.unit}"
        return s if self.alt_unit is None else f"{s} ({fmt_num(x * self.alt_scale)} {self.alt_unit})"


class ScalarInput:
    """Range check, hold-last-good and health of one scalar input.

    Parameters
    ----------
    name, unit, lo, hi, timeout_s, recent_s, alt_unit, alt_scale
        See :class:`ScalarInputSpec`.
    """

    def __init__(self, name, unit, lo, hi, timeout_s, recent_s=RECENT_S, alt_unit=None, alt_scale=1.0):
        self.spec = ScalarInputSpec(name, unit, float(lo), float(hi), float(timeout_s), float(recent_s), alt_unit,
                                    float(alt_scale))
        self.log = _EventLog(self.spec.recent_s)
        self.accepted = 0
        """Number of values accepted."""
        self._value = math.nan
        self._t_good = None
        self._t_last = None

    @property
    def value(self):
        """The last accepted value [unit]; NaN if none."""
        return self._value

    @property
    def counts(self):
        """Rejections so far per code ('nan', 'below', 'above')."""
        return dict(self.log.counts)

    def _clock(self, t_s):
        if self._t_last is not None and t_s < self._t_last:
            self.log.clear_recent()
            if self._t_good is not None:
                self._t_good = t_s
        self._t_last = t_s

    def offer(self, t_s, value):
        """Check a value received at ``t_s`` [s]; returns a :class:`Verdict`."""
        t_s = float(t_s)
        self._clock(t_s)
        sp = self.spec
        v = float(value)
        if not math.isfinite(v):
            code, reason = "nan", f"{sp.name} not a number ({v})"
        elif v < sp.lo:
            code = "below"
            reason = (f"negative {sp.name} {fmt_num(v)} {sp.unit}" if sp.lo == 0.0 else
                      f"{sp.name} {fmt_num(v)} {sp.unit} < min {sp.show(sp.lo)}")
        elif v > sp.hi:
            code, reason = "above", f"absurd {sp.name} {fmt_num(v)} {sp.unit} > max {sp.show(sp.hi)}"
        else:
            self._value, self._t_good = v, t_s
            self.accepted += 1
            return Verdict(True, v, "", "")
        self.log.add(t_s, code, reason)
        return Verdict(False, self._value, reason, code)

    def status(self, t_s):
        """Health at time ``t_s`` [s]: STALE, WARN (recent rejections) or OK, as a :class:`Status`."""
        t_s = float(t_s)
        sp = self.spec
        k, what, last = self.log.recent(t_s)
        age = math.inf if self._t_good is None else max(t_s - self._t_good, 0.0)
        unit_key = sp.unit.lower().replace("/", "_").replace(" ", "_")
        values = {f"value_{unit_key}": fmt_value(self._value), "age_s": fmt_value(age),
                  "accepted": str(self.accepted), "rejected_recent": str(k)}
        values.update({f"rejected_{c}": str(self.log.counts[c]) for c in ("nan", "below", "above")})
        rejected = f"; {k} rejected in the last {fmt_num(sp.recent_s)} s ({what}), last: {last}" if k else ""
        if self._t_good is None:
            return Status(STALE, f"{sp.name}: no valid value received{rejected}", values)
        if age > sp.timeout_s:
            return Status(STALE, f"{sp.name}: no valid value for {age:.1f} s (timeout {fmt_num(sp.timeout_s)} s), "
                                 f"holding {sp.show(self._value)}{rejected}", values)
        if k:
            return Status(WARN, f"{sp.name}: {k} rejected in the last {fmt_num(sp.recent_s)} s ({what}), "
                                f"last: {last}; holding {sp.show(self._value)}", values)
        return Status(OK, f"{sp.name} {sp.show(self._value)}", values)


class SpeedInput(ScalarInput):
    """The shaft speed [rad/s], accepted in [0, max_speed_rad_s], with rpm in the messages.

    Parameters
    ----------
    max_speed_rad_s : float
        Highest believable speed [rad/s].
    timeout_s : float
        STALE after this long without an accepted speed [s].
    recent_s : float
        WARN while a speed was rejected within this many seconds [s].
    """

    def __init__(self, max_speed_rad_s, timeout_s, recent_s=RECENT_S):
        super().__init__("speed", "rad/s", 0.0, max_speed_rad_s, timeout_s, recent_s, "rpm", RAD_S_TO_RPM)


def wind_input(timeout_s, max_m_s=MAX_WIND_SPEED_M_S, recent_s=RECENT_S):
    """The wind speed [m/s], accepted in [0, max_m_s]."""
    return ScalarInput("wind speed", "m/s", 0.0, max_m_s, timeout_s, recent_s)


def torque_command_input(max_n_m, timeout_s, min_n_m=0.0, recent_s=RECENT_S):
    """The generator torque command [N m], accepted in [min_n_m, max_n_m], with kN m in the messages."""
    return ScalarInput("generator torque command", "N m", min_n_m, max_n_m, timeout_s, recent_s, "kN m", 1e-3)


def pitch_command_input(min_rad, max_rad, timeout_s, recent_s=RECENT_S):
    """The blade pitch command [rad], accepted in [min_rad, max_rad], with degrees in the messages."""
    return ScalarInput("pitch command", "rad", min_rad, max_rad, timeout_s, recent_s, "deg", RAD_TO_DEG)


def sim_clock_input(tick_rate_hz):
    """The sim-clock check of a twin ticking at ``tick_rate_hz`` [Hz]: jumps over
    :data:`CLOCK_MAX_JUMP_S` reported, STALE after :data:`CLOCK_TIMEOUT_S` or
    :data:`CLOCK_TIMEOUT_TICKS` periods, whichever is longer."""
    return ClockInput(max_jump_s=CLOCK_MAX_JUMP_S, timeout_s=max(CLOCK_TIMEOUT_S, CLOCK_TIMEOUT_TICKS / tick_rate_hz))


class ClockInput:
    """Checks of the sim-time stamps (e.g. /clock): out-of-order, repeated and jumping stamps.

    A stamp that repeats the last accepted one, or lies before it, is rejected and reported.  A
    forward step larger than ``max_jump_s`` is accepted and reported.  ``resync_after`` successive
    rejected-backwards stamps that increase among themselves are taken as a restarted clock (a
    looped bag, a reset simulation): the latest is accepted and the restart reported.

    Parameters
    ----------
    max_jump_s : float
        Largest unremarkable forward step of the stamps [s], > 0.
    timeout_s : float
        STALE when no stamp was accepted for this long, in the receiving time base [s], > 0.
    recent_s : float
        WARN while a problem was reported within this many seconds [s], > 0.
    resync_after : int or None
        Successive increasing backward stamps that mean a restart; None never accepts one.
    """

    def __init__(self, max_jump_s, timeout_s, recent_s=RECENT_S, resync_after=10):
        for key, x in (("max_jump_s", max_jump_s), ("timeout_s", timeout_s), ("recent_s", recent_s)):
            if not (math.isfinite(x) and x > 0.0):
                raise ValueError(f"clock: {key} {x} s must be finite and > 0")
        if resync_after is not None and int(resync_after) < 1:
            raise ValueError(f"clock: resync_after {resync_after} must be >= 1 or None")
        self.max_jump_s, self.timeout_s = float(max_jump_s), float(timeout_s)
        self.resync_after = None if resync_after is None else int(resync_after)
        self.log = _EventLog(float(recent_s))
        self.accepted = 0
        self._stamp = math.nan
        self._t_good = None
        self._back_run, self._back_last = 0, math.nan

    @property
    def stamp_s(self):
        """The last accepted stamp [s]; NaN if none."""
        return self._stamp

    @property
    def counts(self):
        """Events so far per code ('nan', 'repeat', 'backwards', 'jump', 'restart')."""
        return dict(self.log.counts)

    def offer(self, t_s, stamp_s):
        """Check a stamp [s] received at ``t_s`` [s] (a wall or steady clock); returns a :class:`Verdict`."""
        t_s, s = float(t_s), float(stamp_s)
        last = self._stamp
        if not math.isfinite(s):
            return self._reject(t_s, "nan", f"sim time not a number ({s})")
        if self._t_good is None:
            return self._accept(t_s, s, "", "")
        if s == last:
            self._back_run = 0
            return self._reject(t_s, "repeat", f"sim time repeated {s:.3f} s")
        if s < last:
            self._back_run = self._back_run + 1 if self._back_run and s > self._back_last else 1
            self._back_last = s
            if self.resync_after is not None and self._back_run >= self.resync_after:
                return self._accept(t_s, s, "restart", f"sim time restarted at {s:.3f} s (was {last:.3f} s)")
            return self._reject(t_s, "backwards", f"sim time went backwards {last - s:.3f} s ({last:.3f} -> {s:.3f} s)")
        if s - last > self.max_jump_s:
            return self._accept(t_s, s, "jump",
                                f"sim time jumped forward {s - last:.3f} s (> {fmt_num(self.max_jump_s)} s)")
        return self._accept(t_s, s, "", "")

    def _accept(self, t_s, s, code, reason):
        self._stamp, self._t_good = s, t_s
        self._back_run = 0
        self.accepted += 1
        if code:
            self.log.add(t_s, code, reason)
        return Verdict(True, s, reason, code)

    def _reject(self, t_s, code, reason):
        self.log.add(t_s, code, reason)
        return Verdict(False, self._stamp, reason, code)

    def status(self, t_s):
        """Health at receive time ``t_s`` [s]: STALE, WARN (recent problems) or OK, as a :class:`Status`."""
        t_s = float(t_s)
        k, what, last = self.log.recent(t_s)
        age = math.inf if self._t_good is None else max(t_s - self._t_good, 0.0)
        values = {"sim_time_s": fmt_value(self._stamp), "age_s": fmt_value(age), "accepted": str(self.accepted)}
        values.update({c: str(self.log.counts[c]) for c in ("nan", "repeat", "backwards", "jump", "restart")})
        recent = f"; {k} problems in the last {fmt_num(self.log.recent_s)} s ({what}), last: {last}" if k else ""
        if self._t_good is None:
            return Status(STALE, f"sim time: no stamp received{recent}", values)
        if age > self.timeout_s:
            return Status(STALE, f"sim time: no new stamp for {age:.1f} s (timeout {fmt_num(self.timeout_s)} s), "
                                 f"last {self._stamp:.3f} s{recent}", values)
        if k:
            return Status(WARN, f"sim time {self._stamp:.3f} s{recent}", values)
        return Status(OK, f"sim time {self._stamp:.3f} s", values)
