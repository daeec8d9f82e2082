"""``replay_node``: replay a rosbag2 bag (MCAP or sqlite3) onto ROS 2 topics, in real time or in lock-step.

The bag is a rosbag2 directory (``metadata.yaml`` and its ``.mcap`` or ``.db3`` files; split bags
in order), or one ``.mcap`` or ``.db3`` file; every selected message is checked against its
schema before anything is published.

The bag's CDR bytes are published as they are, under the bag's topic names (ROS remapping
applies: ``-r /wind_speed:=/other``), each publisher created with the message class named by the
bag's schema.  ``/clock`` (rosgraph_msgs/Clock) carries the bag's log time at every message time,
after that time's data messages.

Timing:

* ``rate > 0``: the message logged at t is published at wall time start + (t - t_0) / rate.
* ``rate == 0``, lock-step: for each log time t, publish its data messages, then /clock(t), then
  wait until the twin reports on ``lockstep_status_topic`` (std_msgs/Float64MultiArray; the
  label of dim 0 names the fields: ``sim_time_sec`` + ``sim_time_nanosec`` give the sim time
  exactly, else ``data[0]`` is taken as seconds) a sim time >= t, compared in integer ns.  Before
  the first message it waits (``wait_for_twin_s``, with a progress line every 5 s) for the twin's
  status publisher, which twin_node creates only when it is ready.  While waiting for an
  acknowledgement, /clock(t) is re-sent every 0.5 s (the twin's TimeSource subscribes
  best-effort); after ``lockstep_timeout_s`` a warning is logged (once) and the replay
  moves on.  A 100 s bag then runs as fast as the twin integrates, and deterministically.

Data topics are reliable with keep-last 100: at high rates (measured: 100x on the 100 Hz
example bag) a subscriber that falls more than 100 messages behind loses the oldest; lock-step
never has more than one message per topic in flight.

Every problem with the bag or the parameters prints one line ``replay_node: error: ...`` on
stderr and exits with status 2.  Usage::

    replay_node --ros-args -p bag:=run.mcap -p rate:=0.0 -p topics:="[/wind_speed]"
"""
import signal
import sys
import threading
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from ..replay.playback import CLOCK_TOPIC, AckTracker, Pacer, describe_plan, open_plan
from ..replay.reader import BagError
from ..resources import example_path
from ..twin.settings import ParamDef
from .yaml_msg import MessageFieldError, message_class

__all__ = ["PARAMS", "DATA_QOS", "CLOCK_QOS", "STATUS_QOS", "ReplayNode", "ReplayError", "main"]

DATA_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
"""Reliable: matches rclpy's and rclcpp's TimeSource (best effort, depth 1) and reliable readers alike; a
history of 100 so that a subscriber lagging for a moment behind a fast replay loses no stamp."""
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
"""Best effort: matches the twin's status publisher whichever reliability it offers."""

DISCOVERY_GRACE_S = 3.0     # topics nobody subscribes to yet: wait this long for discovery (slow when loaded)
CLOCK_RESEND_S = 0.5        # lock-step: re-send /clock(t) this often while waiting for the ack
_BIG = 1e9


PARAMS = (
    ParamDef("bag", "string", "", "rosbag2 bag to replay: a bag directory, an .mcap or a .db3 file; empty: the "
             "packaged msg_examples/paper_wind.mcap"),
    ParamDef("rate", "double", 1.0, "speed-up: 1 = recorded timing, 10 = ten times faster; 0 = lock-step with the "
             "twin", 0.0, 1e6),
    ParamDef("topics", "string_array", (), "topics to replay (string array); empty: every topic of the bag except "
             "/clock"),
    ParamDef("loop", "bool", False, "start again at the end of the bag (the clock jumps back)"),
    ParamDef("publish_clock", "bool", True, "publish /clock (rosgraph_msgs/Clock) with the bag's log time at every "
             "message time"),
    ParamDef("start_offset_s", "double", 0.0, "skip messages logged earlier than this after the bag's first "
             "message [s]", 0.0, _BIG),
    ParamDef("duration_s", "double", 0.0, "replay this much bag time from the offset, both ends included; 0: to "
             "the end [s]", 0.0, _BIG),
    ParamDef("recover", "bool", False, "replay what can be read from a truncated or damaged bag instead of "
             "refusing it"),
    ParamDef("lockstep_status_topic", "string", "/twin/status", "lock-step: the twin's Float64MultiArray status, "
             "data[0] = sim time [s]"),
    ParamDef("lockstep_timeout_s", "double", 10.0, "lock-step: give up waiting for one acknowledgement after this "
             "long [s]", 1e-3, _BIG),
    ParamDef("wait_for_subscribers_s", "double", 10.0, "before starting, wait up to this long until every replayed "
             "topic with a subscriber is matched; 0: start at once [s]", 0.0, 3600.0),
    ParamDef("wait_for_twin_s", "double", 600.0, "lock-step: wait up to this long for the twin to be ready (its "
             "status publisher; a cold twin_node builds its model and compiles its kernels first) [s]", 0.0, 86400.0),
)
"""The parameter table (one validation path with twin_node: :func:`rotor_twin.ros.params.declare_checked`)."""
READY_REPORT_S = 5.0        # lock-step: log the wait for the twin this often


class ReplayError(ValueError):
    """A setting or the bag prevents the replay; the text is one line for the user."""


def _ros_time(t_ns):
    from builtin_interfaces.msg import Time
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class ReplayNode(Node):
    """Declares the parameters, checks the bag and creates the publishers; :meth:`run` replays it.

    Raises
    ------
    ReplayError
        From the constructor, before anything is published or logged.
    """

    def __init__(self, **kwargs):
        super().__init__("replay_node", **kwargs)
        self.settings = self._declare_parameters()
        s = self.settings
        if s["rate"] == 0.0 and not s["publish_clock"]:
            raise ReplayError("rate 0 (lock-step) needs publish_clock true: the twin steps on /clock")
        if s["publish_clock"] and CLOCK_TOPIC in s["topics"]:
            raise ReplayError(f"topics: {CLOCK_TOPIC} is published from the bag's log time while publish_clock is "
                              f"true; drop it from topics, or set publish_clock false to replay the bag's own")
        try:
            self.plan = open_plan(s["bag"], s["topics"], start_offset_s=s["start_offset_s"],
                                  duration_s=s["duration_s"], recover=s["recover"],
                                  hint="replay what is readable with -p recover:=true")
        except BagError as exc:
            raise ReplayError(str(exc)) from None
        self._publishers_by_topic = {}
        for topic, type_name in self.plan.topics.items():
            try:
                cls = message_class(type_name)
            except MessageFieldError as exc:
                raise ReplayError(f"topic {topic!r} in {self.plan.path}: {exc}") from None
            self._publishers_by_topic[topic] = self.create_publisher(cls, topic, DATA_QOS)
        self._clock_pub = None
        if s["publish_clock"]:
            from rosgraph_msgs.msg import Clock
            self._clock_cls = Clock
            self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
        self.acks = AckTracker()
        self._status_sub = None
        self._label_checked = False
        self._exact = self._matched_index = None
        self.twin_matched = None
        from std_msgs.msg import Float64MultiArray  # lock-step: the acks; any rate: which inputs the twin matched
        self._status_sub = self.create_subscription(Float64MultiArray, s["lockstep_status_topic"],
                                                    self._on_status, STATUS_QOS)

    # ------------------------------------------------------------------ parameters
    def _declare_parameters(self):
        from ..config import ConfigError
        from .params import declare_checked
        try:
            values = declare_checked(self, PARAMS, ros_read_only=True)     # names, ROS types and ranges, one line each
        except ConfigError as exc:
            raise ReplayError(str(exc)) from None
        values["topics"] = list(values["topics"] or [])
        values["bag"] = values["bag"] or str(example_path("paper_wind.mcap"))
        return values

    # ------------------------------------------------------------------ lock-step
    def _on_status(self, msg):
        if not msg.data:
            return
        if not self._label_checked:
            self._label_checked = True
            label = msg.layout.dim[0].label if msg.layout.dim else ""
            fields = [f.strip() for f in label.split(",")]
            self._exact = ((fields.index("sim_time_sec"), fields.index("sim_time_nanosec"))
                           if "sim_time_sec" in fields and "sim_time_nanosec" in fields else None)
            self._matched_index = fields.index("matched_inputs") if "matched_inputs" in fields else None
            if label and fields[0] != "sim_time_s":
                self.get_logger().warning(f"{self._status_sub.topic_name}: layout label {label!r} does not start "
                                          "with 'sim_time_s'; taking data[0] as the sim time anyway")
        if self._matched_index is not None and len(msg.data) > self._matched_index:
            self.twin_matched = int(msg.data[self._matched_index])
        if self._exact is not None and len(msg.data) > max(self._exact):
            self.acks.update(int(msg.data[self._exact[0]]) * 1_000_000_000 + int(msg.data[self._exact[1]]))
        else:
            self.acks.update(round(msg.data[0] * 1e9))

    @staticmethod
    def _shown(t_ns):
        return "none" if t_ns is None else f"{t_ns * 1e-9:.9f} s"

    def _publish_clock(self, t_ns):
        self._clock_pub.publish(self._clock_cls(clock=_ros_time(t_ns)))

    # ------------------------------------------------------------------ discovery
    def wait_for_twin(self):
        """Lock-step: wait until the twin's status publisher is matched; returns the seconds waited, or None.

        twin_node creates that publisher once its model is built and its kernels are compiled, so
        this is the wait for the twin to be ready; a line every ``READY_REPORT_S`` says so.
        """
        topic, wait_s = self._status_sub.topic_name, self.settings["wait_for_twin_s"]
        start = time.monotonic()
        next_report = start + READY_REPORT_S
        while not (self.count_publishers(topic) > 0 and self._status_sub.get_publisher_count() > 0):
            now = time.monotonic()
            if now - start >= wait_s or not self.context.ok():
                return None
            if now >= next_report:
                next_report += READY_REPORT_S
                self.get_logger().info(f"waiting for the twin to be ready: no publisher on {topic} yet (twin_node "
                                       f"creates it once its model is built and its kernels are compiled) - "
                                       f"{now - start:.0f} s of at most {wait_s:g} s")
            time.sleep(0.02)
        waited = time.monotonic() - start
        self.get_logger().info(f"the twin is ready (a publisher on {topic}) after {waited:.1f} s")
        return waited

    def wait_for_twin_inputs(self, timeout_s=10.0):
        """Lock-step: wait until the twin reports a matched publisher on every replayed topic it subscribes to.

        Discovery is not symmetric: this process can see the twin's subscription before the twin
        has matched this process's publisher, and a reliable, volatile reader drops what comes
        before.  twin_node reports ``matched_inputs`` on its status before its first /clock.
        Returns True when matched (or the twin does not report it), False on timeout.
        """
        twin = [(i.node_namespace, i.node_name)
                for i in self.get_publishers_info_by_topic(self._status_sub.topic_name)]
        wanted = sum(1 for pub in self._publishers_by_topic.values()
                     if any((i.node_namespace, i.node_name) in twin
                            for i in self.get_subscriptions_info_by_topic(pub.topic_name)))
        start = time.monotonic()
        while self.twin_matched is None or self.twin_matched < wanted:
            elapsed = time.monotonic() - start
            if not self.context.ok() or (self._label_checked and self._matched_index is None):
                return True           # a partner that does not report it
            if not self._label_checked and elapsed >= DISCOVERY_GRACE_S:
                return True           # a partner that reports only on /clock (not twin_node)
            if elapsed >= timeout_s:
                return False
            time.sleep(0.01)
        return True

    def wait_for_peers(self):
        """Wait (``wait_for_subscribers_s`` at most) until every subscriber seen is matched.

        Topics nobody subscribes to are waited for only ``DISCOVERY_GRACE_S``.  Returns the list
        of what was still missing at the deadline (empty when everything matched).
        """
        wait_s = self.settings["wait_for_subscribers_s"]
        if wait_s <= 0.0:
            return []
        pubs = list(self._publishers_by_topic.values()) + ([self._clock_pub] if self._clock_pub else [])
        start = time.monotonic()
        announced = False
        while True:
            missing, unseen = [], []
            for pub in pubs:
                seen = self.count_subscribers(pub.topic_name)
                if pub.get_subscription_count() < seen:
                    missing.append(f"{pub.topic_name} ({pub.get_subscription_count()} of {seen} subscribers matched)")
                elif seen == 0:
                    unseen.append(pub.topic_name)
            elapsed = time.monotonic() - start
            if not missing and (not unseen or elapsed >= min(wait_s, DISCOVERY_GRACE_S)):
                return []
            if elapsed >= wait_s or not self.context.ok():
                return missing
            if not announced and elapsed >= DISCOVERY_GRACE_S and missing:
                announced = True
                self.get_logger().info(f"waiting up to {wait_s:g} s for {', '.join(missing)}")
            time.sleep(0.01)

    # ------------------------------------------------------------------ replay
    def _sleep(self, seconds):
        """Sleep to an absolute deadline in slices of at most 0.1 s, stopping on shutdown."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0.0:
            if not self.context.ok():
                raise ExternalShutdownException()
            time.sleep(min(left, 0.1))

    def run(self):
        """Replay the plan (forever with ``loop``); returns a dict of what was done."""
        s, plan, log = self.settings, self.plan, self.get_logger()
        lockstep = s["rate"] == 0.0
        pacer = None if lockstep else Pacer(s["rate"], sleep=self._sleep)
        status = self._status_sub.topic_name if lockstep else ""
        if plan.recovery_note:
            log.warning(plan.recovery_note)
        log.info(f"replaying {describe_plan(plan)}; "
                 + (f"lock-step on {status}" if lockstep else f"rate {s['rate']:g}x")
                 + (", looping" if s["loop"] else "") + ("" if self._clock_pub else ", no /clock"))
        stats = {"messages": 0, "clocks": 0, "passes": 0, "timeouts": 0, "wall_s": 0.0, "bag_s": 0.0}
        wall0 = time.monotonic()
        last_ns = None
        try:
            while True:
                if pacer is not None:
                    pacer.start(plan.start_ns)
                self.acks.reset()
                next_report = 10
                span_ns = max(plan.end_ns - plan.start_ns, 1)
                for t_ns, group in plan.groups():
                    if pacer is not None:
                        pacer.wait(t_ns)
                    last_ns = t_ns
                    done = 100 * (t_ns - plan.start_ns) // span_ns
                    if done >= next_report:
                        log.info(f"progress {int(done)}% (t = {(t_ns - plan.bag_start_ns) * 1e-9:.1f} s)")
                        next_report = 10 * (done // 10 + 1)
                    try:
                        for message in group:
                            self._publishers_by_topic[message.topic].publish(message.data)
                        stats["messages"] += len(group)
                        if self._clock_pub is not None:
                            self._publish_clock(t_ns)
                            stats["clocks"] += 1
                    except Exception:
                        if self.context.ok():
                            raise
                        raise ExternalShutdownException() from None   # SIGINT/SIGTERM shut the context down
                    if lockstep and not self.acks.wait_for(t_ns, s["lockstep_timeout_s"],
                                                           poke=lambda t=t_ns: self._publish_clock(t),
                                                           poke_period_s=CLOCK_RESEND_S, alive=self.context.ok):
                        if not self.context.ok():
                            raise ExternalShutdownException()
                        if stats["timeouts"] == 0:
                            log.warning(f"lock-step: no acknowledgement of t = {t_ns * 1e-9:.6f} s on {status} "
                                        f"within {s['lockstep_timeout_s']:g} s (last reported: "
                                        f"{self._shown(self.acks.latest_ns)});"
                                        " continuing (warned once)")
                        stats["timeouts"] += 1
                stats["passes"] += 1
                stats["bag_s"] += plan.duration_s
                last_ns = None
                if not s["loop"]:
                    break
        except (KeyboardInterrupt, ExternalShutdownException):
            stats["interrupted"] = True
            if last_ns is not None:
                stats["bag_s"] += (last_ns - plan.start_ns) * 1e-9
        stats["wall_s"] = time.monotonic() - wall0
        self._flush()
        speed = stats["bag_s"] / stats["wall_s"] if stats["wall_s"] > 0 else float("inf")
        late = (f", {pacer.late_count} released > 1 ms late (max {pacer.max_lateness_s * 1e3:.1f} ms)"
                if pacer is not None else f", {stats['timeouts']} ack timeouts")
        log.info(f"{'interrupted: ' if stats.get('interrupted') else ''}published {stats['messages']} messages "
                 f"and {stats['clocks']} clocks in {stats['wall_s']:.3f} s wall: {speed:.2f}x real time{late}")
        return stats


    def _flush(self):
        """Give reliable subscribers up to 1 s to acknowledge the last messages before the process exits."""
        if not self.context.ok():
            return
        for pub in list(self._publishers_by_topic.values()) + ([self._clock_pub] if self._clock_pub else []):
            pub.wait_for_all_acked(Duration(seconds=1.0))


def _usage():
    lines = ["usage: replay_node [--ros-args -p NAME:=VALUE ... -r FROM:=TO ...]", "", __doc__.split("\n")[0],
             "", "parameters:"]
    for p in PARAMS:
        shown = "<packaged paper_wind.mcap>" if p.name == "bag" else repr(list(p.default) if p.kind.endswith(
            "_array") else p.default)
        lines.append(f"  {p.name} (default {shown}): {p.description}")
    return "\n".join(lines)


def main(argv=None):
    """Entry point of ``replay_node``; returns the exit status (0 done, 2 error)."""
    argv = list(sys.argv if argv is None else argv)
    extra = rclpy.utilities.remove_ros_args(argv)[1:]
    if extra in (["-h"], ["--help"]):
        print(_usage())
        return 0
    if extra:
        print(f"replay_node: error: unexpected argument {extra[0]!r}; set parameters with "
              "--ros-args -p name:=value (see --help)", file=sys.stderr)
        return 2
    # Our own handlers: rclpy's would shut the context down under the running replay; this way
    # SIGINT/SIGTERM raise KeyboardInterrupt, the replay logs its summary and shuts down itself.
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    for signum in (signal.SIGINT, signal.SIGTERM):   # also when started with SIGINT ignored (a shell's '&')
        signal.signal(signum, _interrupt)
    node = executor = thread = None
    try:
        try:
            node = ReplayNode()
        except ReplayError as exc:
            print(f"replay_node: error: {exc}", file=sys.stderr)
            return 2
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        thread = threading.Thread(target=_spin, args=(executor,), name="replay_node-spin", daemon=True)
        thread.start()
        lockstep = node.settings["rate"] == 0.0
        if lockstep and node.wait_for_twin() is None:
            print(f"replay_node: error: lock-step (rate 0): the twin was not ready within "
                  f"{node.settings['wait_for_twin_s']:g} s (no publisher on {node._status_sub.topic_name}); start "
                  "twin_node with use_sim_time true first, or replay with rate > 0", file=sys.stderr)
            return 2
        missing = node.wait_for_peers()
        if missing:
            node.get_logger().warning(f"starting without {', '.join(missing)}")
        twin_seen = lockstep or node.count_publishers(node._status_sub.topic_name) > 0
        if twin_seen and not node.wait_for_twin_inputs():
            node.get_logger().warning("the twin did not report every replayed topic matched within 10 s; its "
                                      "first messages may be lost")
        node.run()
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if thread is not None:
            thread.join(timeout=2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _spin(executor):
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    sys.exit(main())
