"""Plan and pace the replay of a bag, without ROS: what ``replay_node`` publishes, and when.

:func:`open_plan` checks a bag once, front to back, before anything is published (a damaged bag is
refused instead of failing half-way through a twin run), and returns a :class:`ReplayPlan` whose
:meth:`~ReplayPlan.groups` yields the selected messages grouped by identical log time.
:class:`Pacer` turns bag times into wall-clock deadlines at a speed-up, all measured from one
origin so that sleeping never accumulates drift.  :class:`AckTracker` holds the latest sim time a
lock-step partner acknowledged and lets the replay wait for it.
"""
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

from .reader import BagError, BagReader, RawMessage

__all__ = ["CLOCK_TOPIC", "MEMORY_BUDGET_BYTES", "AckTracker", "Pacer", "ReplayPlan", "describe_plan", "group_by_time",
           "open_plan"]

CLOCK_TOPIC = "/clock"
MEMORY_BUDGET_BYTES = 64 * 1024 * 1024
"""Selected payloads up to this size are kept in memory after the check; larger bags are read twice."""


def group_by_time(messages: Iterable[RawMessage]) -> Iterator[tuple[int, list[RawMessage]]]:
    """Group consecutive messages with the same log time: yields ``(log_time_ns, [messages])``."""
    group: list[RawMessage] = []
    for message in messages:
        if group and message.log_time_ns != group[0].log_time_ns:
            yield group[0].log_time_ns, group
            group = []
        group.append(message)
    if group:
        yield group[0].log_time_ns, group


@dataclass(frozen=True, eq=False)
class ReplayPlan:
    """The messages of one bag selected for replay.

    Attributes
    ----------
    path : str
        The bag.
    topics : dict
        ``{topic: schema name}`` of the replayed topics, in the bag's spelling.
    bag_start_ns : int
        Log time of the bag's first message (any topic) [ns]; offsets are measured from it.
    start_ns, end_ns : int
        Log times of the first and last selected message [ns].
    message_count, group_count : int
        Selected messages, and distinct log times among them.
    recovery_note : str or None
        What ``recover=True`` read from a damaged bag (see :class:`BagReader`).
    """

    path: str
    topics: dict
    bag_start_ns: int
    start_ns: int
    end_ns: int
    message_count: int
    group_count: int
    recovery_note: str | None
    recover: bool
    window_ns: tuple
    _cached: tuple | None

    @property
    def duration_s(self) -> float:
        """Bag time from the first to the last selected message [s]."""
        return (self.end_ns - self.start_ns) * 1e-9

    def groups(self) -> Iterator[tuple[int, list[RawMessage]]]:
        """Yield ``(log_time_ns, [RawMessage, ...])`` in log-time order, file order within a group."""
        if self._cached is not None:
            yield from group_by_time(self._cached)
            return
        with BagReader(self.path, recover=self.recover, hint="") as bag:
            yield from group_by_time(_window(bag.raw_messages(list(self.topics)), *self.window_ns))


def _window(messages: Iterable[RawMessage], lo_ns: int, hi_ns: int | None) -> Iterator[RawMessage]:
    for message in messages:
        if message.log_time_ns < lo_ns:
            continue
        if hi_ns is not None and message.log_time_ns > hi_ns:
            return
        yield message


def _seconds(x_s: float, name: str) -> int:
    if not (math.isfinite(x_s) and x_s >= 0.0):
        raise BagError(f"{name}: must be a finite number >= 0 [s], not {x_s!r}")
    return round(x_s * 1e9)


def open_plan(path: str | os.PathLike, topics: Iterable[str] = (), *, start_offset_s: float = 0.0,
              duration_s: float = 0.0, recover: bool = False,
              memory_budget_bytes: int = MEMORY_BUDGET_BYTES, hint: str = "replay it with recover true") -> ReplayPlan:
    """Open and check a bag, and select what to replay.

    Parameters
    ----------
    path : str or os.PathLike
        A rosbag2 bag directory, or one ``.mcap`` or ``.db3`` file.
    topics : iterable of str
        Topics to replay; empty: every topic of the bag except ``/clock``.
    start_offset_s : float
        Skip messages logged earlier than this after the bag's first message [s].
    duration_s : float
        Replay this much bag time from the offset, both ends included [s]; 0: to the end.
    recover : bool
        Replay what can be read from a truncated or damaged bag instead of refusing it.
    memory_budget_bytes : int
        Keep the selected payloads in memory when they fit (a loop then reads the file once).
    hint : str
        How the tool's user replays a damaged bag anyway (ends the message for one).

    Returns
    -------
    ReplayPlan

    Raises
    ------
    BagError
        One line: the bag is missing, not a bag, corrupt or truncated (without ``recover``), a
        topic is not in it (the message lists the available ones), a payload does not match its
        schema (every selected message is decoded once), or nothing is selected.
    """
    path = os.fspath(path)
    lo_ns, span_ns = _seconds(start_offset_s, "start_offset_s"), _seconds(duration_s, "duration_s")
    with BagReader(path, recover=recover, hint=hint) as bag:
        available = bag.topics()
        wanted = list(dict.fromkeys(topics)) or [t for t in available if t != CLOCK_TOPIC]
        if not wanted:
            if recover and bag.recovery_note:
                raise BagError(f"nothing to replay: {bag.recovery_note}")
            raise BagError(f"{path} has no topics to replay besides {CLOCK_TOPIC}")
        raw = bag.raw_messages(wanted)       # BagError for a topic not in the bag
        if bag.start_ns is None:
            raise BagError(f"{path} holds no messages")
        bag_start_ns = bag.start_ns
        window = (bag_start_ns + lo_ns, None if span_ns == 0 else bag_start_ns + lo_ns + span_ns)
        cached: list[RawMessage] | None = []
        count = groups = size = 0
        first = last = None
        for message in _window(raw, *window):   # the check: read and decode every selected message once
            bag.check(message)
            count += 1
            if message.log_time_ns != last:
                groups += 1
            first = message.log_time_ns if first is None else first
            last = message.log_time_ns
            size += len(message.data)
            if cached is not None:
                if size > memory_budget_bytes:
                    cached = None
                else:
                    cached.append(message)
        if count == 0:
            end_s = (bag.end_ns - bag_start_ns) * 1e-9
            raise BagError(f"no messages on {', '.join(wanted)} from {start_offset_s:g} s"
                           + (f" to {start_offset_s + duration_s:g} s" if span_ns else "")
                           + f" after the start of {path} (it spans {end_s:.3f} s)")
        note = bag.recovery_note
    return ReplayPlan(path=path, topics={t: available[t] for t in wanted}, bag_start_ns=bag_start_ns,
                      start_ns=first, end_ns=last, message_count=count, group_count=groups, recovery_note=note,
                      recover=recover, window_ns=window, _cached=None if cached is None else tuple(cached))


class Pacer:
    """Wall-clock deadlines for bag times at a speed-up ``rate``: t_wall = origin + (t - t0) / rate.

    Every deadline is computed from the same origin, so sleep overshoot does not accumulate; a
    message that is already late is released at once and counted.

    Parameters
    ----------
    rate : float
        Speed-up (> 0): 1 is recorded timing, 10 ten times faster.
    clock, sleep : callables
        Monotonic clock [s] and sleep [s]; the defaults are :func:`time.monotonic` and
        :func:`time.sleep` (which share CLOCK_MONOTONIC on Linux).
    """

    LATE_S = 1e-3
    """A message released more than this after its deadline counts as late [s]."""

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not rate > 0.0:
            raise ValueError(f"rate must be > 0, not {rate!r}")
        self.rate, self._clock, self._sleep = float(rate), clock, sleep
        self.origin_s, self.t0_ns = None, 0
        self.late_count, self.max_lateness_s = 0, 0.0

    def start(self, t0_ns: int) -> None:
        """Set the origin: bag time ``t0_ns`` [ns] is now."""
        self.origin_s, self.t0_ns = self._clock(), int(t0_ns)

    def deadline_s(self, t_ns: int) -> float:
        """Wall time [s, on ``clock``] at which bag time ``t_ns`` is due."""
        return self.origin_s + (int(t_ns) - self.t0_ns) * 1e-9 / self.rate

    def wait(self, t_ns: int) -> float:
        """Sleep until bag time ``t_ns`` is due; return the lateness [s] (<= 0: on time)."""
        due = self.deadline_s(t_ns)
        ahead = due - self._clock()
        if ahead > 0.0:
            self._sleep(ahead)
        lateness = self._clock() - due
        if lateness > self.LATE_S:
            self.late_count += 1
        self.max_lateness_s = max(self.max_lateness_s, lateness)
        return lateness


class AckTracker:
    """The latest sim time [ns] a lock-step partner reported; thread-safe.

    The subscription callback calls :meth:`update`; the replay calls :meth:`wait_for`, which
    measures its timeout on ``clock`` [s] (default :func:`time.monotonic`).  The latest
    report counts, not the largest, so :meth:`reset` (at a loop restart) forgets stale acks.
    Times are integer nanoseconds: at wall-clock stamps (1.7e18 ns) a float in seconds cannot tell
    one 0.5 ms step from the next to within a nanosecond.
    """

    def __init__(self, clock: Callable[[], float] = time.monotonic):
        self._cond = threading.Condition()
        self._clock = clock
        self.latest_ns: int | None = None
        self.reports = 0

    def update(self, sim_time_ns: int) -> None:
        with self._cond:
            self.latest_ns = int(sim_time_ns)
            self.reports += 1
            self._cond.notify_all()

    def reset(self) -> None:
        with self._cond:
            self.latest_ns = None

    def acked(self, t_ns: int) -> bool:
        """Whether the latest report is at or past ``t_ns``."""
        return self.latest_ns is not None and self.latest_ns >= t_ns

    def wait_for(self, t_ns: int, timeout_s: float, *, poke: Callable[[], None] | None = None,
                 poke_period_s: float = 0.5, alive: Callable[[], bool] = lambda: True) -> bool:
        """Wait until the partner reports ``t_ns`` or later; False on timeout (or when ``alive()`` turns False).

        ``poke`` is called every ``poke_period_s`` while waiting (the replay re-sends /clock).
        """
        end = self._clock() + timeout_s
        next_poke = self._clock() + poke_period_s
        with self._cond:
            while not self.acked(t_ns):
                now = self._clock()
                if now >= end or not alive():
                    return False
                if poke is not None and now >= next_poke:
                    self._cond.release()
                    try:
                        poke()
                    finally:
                        self._cond.acquire()
                    next_poke = now + poke_period_s
                self._cond.wait(min(end, next_poke if poke is not None else end, now + 0.1) - now)
        return True


def describe_plan(plan: ReplayPlan) -> str:
    """One line for the log: bag, topics with counts, time span."""
    return (f"{plan.path}: {', '.join(plan.topics)}, {plan.message_count} messages at {plan.group_count} times, "
            f"{plan.duration_s:.3f} s from {(plan.start_ns - plan.bag_start_ns) * 1e-9:g} s")
