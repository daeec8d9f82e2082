"""The replay loop without ROS: what is published when, lock-step acknowledgements, loop, progress.

:class:`Player` runs a :class:`~rotor_twin.replay.playback.ReplayPlan`: for each log time it hands
the time's messages to ``publish``, then the time to ``publish_clock``; at a rate > 0 it first waits
for the time's wall-clock deadline (:class:`~rotor_twin.replay.playback.Pacer`), in lock-step
(rate 0) it then waits for the partner's acknowledgement (:class:`~rotor_twin.replay.playback.AckTracker`),
re-sending the clock while it waits and moving on after a timeout (warned once).  With ``loop``
it starts again at the end.  The clock, the sleep and ``alive`` are passed in, so plain tests run
it on a fake clock with lists for publishers; ``replay_node`` passes the monotonic clock and its
publishers.

:class:`StatusReader` reads the partner's status (``twin/status``, a Float64MultiArray whose
first dimension's label names the fields) into an exact acknowledged time in ns and the number of
matched inputs; :func:`poll` is the wait-with-deadline the node's discovery waits share.
"""
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .playback import AckTracker, Pacer, ReplayPlan, describe_plan
from .settings import ReplaySettings

__all__ = ["Player", "ReplayStats", "ReplayStopped", "StatusReader", "Progress", "poll", "sliced_sleep",
           "CLOCK_RESEND_S", "PROGRESS_STEP_PCT", "SLEEP_SLICE_S"]

CLOCK_RESEND_S = 0.5
"""Lock-step: re-send the clock this often while waiting for an acknowledgement [s]."""
PROGRESS_STEP_PCT = 10
"""A progress line every this many percent of the bag's time [%]."""
SLEEP_SLICE_S = 0.1
"""Sleeps are cut into slices of at most this, so a shutdown is seen at once [s]."""


class ReplayStopped(Exception):
    """The replay was stopped from outside (SIGINT/SIGTERM, the node's context shut down)."""


def sliced_sleep(seconds, *, clock: Callable[[], float], sleep: Callable[[float], None],
                 alive: Callable[[], bool] = lambda: True, slice_s=SLEEP_SLICE_S):
    """Sleep ``seconds`` [s] to an absolute deadline in slices of at most ``slice_s``.

    Raises ReplayStopped as soon as ``alive()`` is False.
    """
    end = clock() + seconds
    while (left := end - clock()) > 0.0:
        if not alive():
            raise ReplayStopped()
        sleep(min(left, slice_s))


def poll(done: Callable[[float], bool], timeout_s, *, clock: Callable[[], float], sleep: Callable[[float], None],
         alive: Callable[[], bool] = lambda: True, period_s=0.01, report: Callable[[float], None] | None = None,
         report_every_s=math.inf):
    """Wait until ``done(elapsed_s)`` is true; returns the seconds waited, or None on timeout or when not alive.

    ``report(elapsed_s)`` is called every ``report_every_s`` while waiting (a progress line).
    """
    start = clock()
    next_report = report_every_s
    while True:
        elapsed = clock() - start
        if done(elapsed):
            return elapsed
        if elapsed >= timeout_s or not alive():
            return None
        if report is not None and elapsed >= next_report:
            next_report += report_every_s
            report(elapsed)
        sleep(period_s)


class StatusReader:
    """Reads a lock-step partner's status messages (``twin/status``, Float64MultiArray).

    The first message's layout label (dim 0, comma-separated field names) decides how to read all:
    ``sim_time_sec`` + ``sim_time_nanosec`` give the acknowledged time exactly in integer ns, else
    ``data[0]`` is taken as seconds; ``matched_inputs`` is how many of the replayed topics the
    partner has matched (twin_node reports it before its first /clock).
    """

    def __init__(self):
        self.label_checked = False
        self.exact = None                    # (index of sec, index of nanosec) or None
        self.matched_index = None
        self.matched = None
        """Latest ``matched_inputs`` reported (None: not reported yet)."""

    def read(self, label: str, data: Sequence[float]):
        """One status message: returns ``(ack_ns or None, warning or None)`` and updates :attr:`matched`.

        The warning (once, for the first message) says that the label does not start with
        ``sim_time_s``.
        """
        if not len(data):
            return None, None
        warning = None
        if not self.label_checked:
            self.label_checked = True
            fields = [f.strip() for f in label.split(",")]
            self.exact = ((fields.index("sim_time_sec"), fields.index("sim_time_nanosec"))
                          if "sim_time_sec" in fields and "sim_time_nanosec" in fields else None)
            self.matched_index = fields.index("matched_inputs") if "matched_inputs" in fields else None
            if label and fields[0] != "sim_time_s":
                warning = (f"layout label {label!r} does not start with 'sim_time_s'; taking data[0] as the sim "
                           "time anyway")
        if self.matched_index is not None and len(data) > self.matched_index:
            self.matched = int(data[self.matched_index])
        if self.exact is not None and len(data) > max(self.exact):
            return int(data[self.exact[0]]) * 1_000_000_000 + int(data[self.exact[1]]), warning
        return round(data[0] * 1e9), warning

    @property
    def reports_matched(self):
        """False once the partner's label is known not to carry ``matched_inputs``; None before."""
        return None if not self.label_checked else self.matched_index is not None


class Progress:
    """A line every :data:`PROGRESS_STEP_PCT` percent of a pass through the plan."""

    def __init__(self, plan: ReplayPlan, step_pct=PROGRESS_STEP_PCT):
        self.start_ns, self.bag_start_ns, self.step = plan.start_ns, plan.bag_start_ns, int(step_pct)
        self.span_ns = max(plan.end_ns - plan.start_ns, 1)
        self.next_pct = self.step

    def update(self, t_ns):
        """The line due at log time ``t_ns`` [ns], or None."""
        done = 100 * (t_ns - self.start_ns) // self.span_ns
        if done < self.next_pct:
            return None
        self.next_pct = self.step * (done // self.step + 1)
        return f"progress {int(done)}% (t = {(t_ns - self.bag_start_ns) * 1e-9:.1f} s)"


@dataclass
class ReplayStats:
    """What a replay did.

    ``bag_s`` counts the bag time replayed over all passes [s] (an interrupted pass up to its last
    time); ``wall_s`` the wall time [s, on the player's clock].
    """

    messages: int = 0
    clocks: int = 0
    passes: int = 0
    timeouts: int = 0
    wall_s: float = 0.0
    bag_s: float = 0.0
    interrupted: bool = False
    late: int = 0
    max_lateness_s: float = 0.0

    def as_dict(self):
        return dict(self.__dict__)


def _shown(t_ns):
    return "none" if t_ns is None else f"{t_ns * 1e-9:.9f} s"


class Player:
    """Replays a plan through the callables it is given.

    Parameters
    ----------
    plan : ReplayPlan
    publish : callable(RawMessage)
        Publish one message of the bag.
    publish_clock : callable(int) or None
        Publish the clock at a log time [ns]; None: no clock (not with lock-step).
    rate : float
        Speed-up > 0, or 0 for lock-step.
    loop : bool
        Start again at the end.
    acks : AckTracker, optional
        Lock-step: the partner's acknowledgements (the status subscription updates it).
    lockstep_timeout_s : float
        Lock-step: move on after this long without the acknowledgement of one time [s].
    status_topic : str
        For the log lines.
    clock, sleep, alive : callables
        Monotonic clock [s], sleep [s], and whether to go on (False: stop as if interrupted).
    info, warning : callables(str)
        Log lines.
    """

    def __init__(self, plan: ReplayPlan, publish, publish_clock, *, rate=1.0, loop=False, acks: AckTracker = None,
                 lockstep_timeout_s=ReplaySettings.lockstep_timeout_s, status_topic="", clock=time.monotonic,
                 sleep=time.sleep, alive=lambda: True, info=print, warning=print):
        self.lockstep = rate == 0.0
        if self.lockstep and publish_clock is None:
            raise ValueError("lock-step (rate 0) needs the clock: the partner steps on it")
        self.plan, self.publish, self.publish_clock = plan, publish, publish_clock
        self.rate, self.loop, self.timeout_s, self.status_topic = rate, loop, lockstep_timeout_s, status_topic
        self.clock, self.alive, self.info, self.warning = clock, alive, info, warning
        self._sleep = sleep
        self.acks = acks if acks is not None else AckTracker(clock=clock)
        self.pacer = None if self.lockstep else Pacer(rate, clock=clock, sleep=self.sleep)
        self.stats = ReplayStats()

    def sleep(self, seconds):
        sliced_sleep(seconds, clock=self.clock, sleep=self._sleep, alive=self.alive)

    def describe(self):
        """The opening log line."""
        return (f"replaying {describe_plan(self.plan)}; "
                + (f"lock-step on {self.status_topic}" if self.lockstep else f"rate {self.rate:g}x")
                + (", looping" if self.loop else "") + ("" if self.publish_clock is not None else ", no /clock"))

    def run(self) -> ReplayStats:
        """Replay (forever with ``loop``, until stopped); returns the statistics."""
        plan, st = self.plan, self.stats
        if plan.recovery_note:
            self.warning(plan.recovery_note)
        self.info(self.describe())
        wall0 = self.clock()
        last_ns = None
        try:
            while True:
                if self.pacer is not None:
                    self.pacer.start(plan.start_ns)
                self.acks.reset()
                progress = Progress(plan)
                for t_ns, group in plan.groups():
                    self._one_time(t_ns, group, progress)
                    last_ns = t_ns
                st.passes += 1
                st.bag_s += plan.duration_s
                last_ns = None
                if not self.loop:
                    break
        except (KeyboardInterrupt, ReplayStopped):
            st.interrupted = True
            if last_ns is not None:
                st.bag_s += (last_ns - plan.start_ns) * 1e-9
        st.wall_s = self.clock() - wall0
        if self.pacer is not None:
            st.late, st.max_lateness_s = self.pacer.late_count, self.pacer.max_lateness_s
        return st

    def _one_time(self, t_ns, group, progress):
        st = self.stats
        if not self.alive():
            raise ReplayStopped()
        if self.pacer is not None:
            self.pacer.wait(t_ns)
        line = progress.update(t_ns)
        if line:
            self.info(line)
        for message in group:
            self.publish(message)
        st.messages += len(group)
        if self.publish_clock is not None:
            self.publish_clock(t_ns)
            st.clocks += 1
        if self.lockstep and not self.acks.wait_for(t_ns, self.timeout_s, poke=lambda: self.publish_clock(t_ns),
                                                    poke_period_s=CLOCK_RESEND_S, alive=self.alive):
            if not self.alive():
                raise ReplayStopped()
            if st.timeouts == 0:
                self.warning(f"lock-step: no acknowledgement of t = {t_ns * 1e-9:.6f} s on {self.status_topic} "
                             f"within {self.timeout_s:g} s (last reported: {_shown(self.acks.latest_ns)}); "
                             "continuing (warned once)")
            st.timeouts += 1

    def summary(self):
        """The closing log line."""
        st = self.stats
        speed = st.bag_s / st.wall_s if st.wall_s > 0 else float("inf")
        late = (f", {st.late} released > 1 ms late (max {st.max_lateness_s * 1e3:.1f} ms)"
                if self.pacer is not None else f", {st.timeouts} ack timeouts")
        return (f"{'interrupted: ' if st.interrupted else ''}published {st.messages} messages and {st.clocks} clocks "
                f"in {st.wall_s:.3f} s wall: {speed:.2f}x real time{late}")
