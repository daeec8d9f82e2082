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

Data topics are reliable with keep-last 100 (``qos.REPLAY_DATA_QOS``): at high rates (measured:
100x on the 100 Hz example bag) a subscriber that falls more than 100 messages behind loses the
oldest; lock-step never has more than one message per topic in flight.

The node is the ROS side only (parameters, publishers, the status subscription, discovery); the
replay loop itself, with its pacing, lock-step waits, loop and progress, is the ROS-free
:class:`rotor_twin.replay.player.Player`.

Every problem with the bag or the parameters prints one line ``replay_node: error: ...`` on
stderr and exits with status 2, before the process joins DDS (:func:`check_start`, run by
:func:`rotor_twin.ros.spin.run_nodes` before the node exists).  Usage::

    replay_node --ros-args -p bag:=run.mcap -p rate:=0.0 -p topics:="[/wind_speed]"
"""
import sys
import time
from dataclasses import dataclass

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node

from ..config import ConfigError
from ..replay.playback import CLOCK_TOPIC, AckTracker, ReplayPlan, open_plan
from ..replay.player import Player, ReplayStopped, StatusReader, poll
from ..replay.reader import BagError
from ..replay.settings import DISCOVERY_GRACE_S, PARAMS, READY_REPORT_S, TWIN_INPUTS_TIMEOUT_S, check_combination
from ..resources import example_path
from .convert import stamp
from .params import declare_checked, start_values
from .qos import CLOCK_QOS, REPLAY_DATA_QOS, STATUS_SUBSCRIPTION_QOS
from .spin import run_nodes
from .startup import start_overrides
from .yaml_msg import MessageFieldError, message_class

__all__ = ["PARAMS", "ReplayNode", "ReplayError", "Prepared", "prepare", "check_start", "main"]


class ReplayError(ValueError):
    """A setting or the bag prevents the replay; the text is one line for the user."""


@dataclass(frozen=True)
class Prepared:
    """What replay_node checks before it joins DDS: its settings, the opened plan, a message class per topic."""

    settings: dict
    plan: ReplayPlan
    classes: dict


def prepare(values) -> Prepared:
    """Check the declared parameter ``values`` and the bag; raises ReplayError (one line) on any problem.

    The same checks whether called by the node's constructor or by ``main`` before the node exists.
    """
    s = dict(values)
    s["topics"] = list(s["topics"] or [])
    s["bag"] = s["bag"] or str(example_path("paper_wind.mcap"))
    if (problem := check_combination(s)) is not None:
        raise ReplayError(problem)
    try:
        plan = open_plan(s["bag"], s["topics"], start_offset_s=s["start_offset_s"], duration_s=s["duration_s"],
                         recover=s["recover"], hint="replay what is readable with -p recover:=true")
    except BagError as exc:
        raise ReplayError(str(exc)) from None
    classes = {}
    for topic, type_name in plan.topics.items():
        try:
            classes[topic] = message_class(type_name)
        except MessageFieldError as exc:
            raise ReplayError(f"topic {topic!r} in {plan.path}: {exc}") from None
    return Prepared(s, plan, classes)


class ReplayNode(Node):
    """Declares the parameters, checks the bag and creates the publishers; :meth:`run` replays it.

    The constructor runs :func:`prepare` on its declared values, the same checks ``main`` ran before
    the node existed (see ``main`` for why the bag is opened again here).

    Raises
    ------
    ReplayError
        From the constructor, before anything is published or logged.
    """

    def __init__(self, **kwargs):
        super().__init__("replay_node", **kwargs)
        try:
            values = declare_checked(self, PARAMS, ros_read_only=True)   # one line per bad value
        except ConfigError as exc:
            raise ReplayError(str(exc)) from None
        prepared = prepare(values)
        s = self.settings = prepared.settings
        self.plan = prepared.plan
        self._publishers_by_topic = {topic: self.create_publisher(cls, topic, REPLAY_DATA_QOS)
                                     for topic, cls in prepared.classes.items()}
        self._clock_pub = None
        if s["publish_clock"]:
            from rosgraph_msgs.msg import Clock
            self._clock_cls = Clock
            self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
        self.acks = AckTracker()
        self.status = StatusReader()
        from std_msgs.msg import Float64MultiArray  # lock-step: the acks; any rate: which inputs the twin matched
        self._status_sub = self.create_subscription(Float64MultiArray, s["lockstep_status_topic"],
                                                    self._on_status, STATUS_SUBSCRIPTION_QOS)

    @property
    def twin_matched(self):
        return self.status.matched

    # ------------------------------------------------------------------ conversion
    def _on_status(self, msg):
        ack_ns, warning = self.status.read(msg.layout.dim[0].label if msg.layout.dim else "", msg.data)
        if warning:
            self.get_logger().warning(f"{self._status_sub.topic_name}: {warning}")
        if ack_ns is not None:
            self.acks.update(ack_ns)

    def _publish(self, message):
        try:
            self._publishers_by_topic[message.topic].publish(message.data)     # the bag's CDR bytes as they are
        except Exception:
            if self.context.ok():
                raise
            raise ReplayStopped() from None           # SIGINT/SIGTERM shut the context down

    def _publish_clock(self, t_ns):
        try:
            self._clock_pub.publish(self._clock_cls(clock=stamp(t_ns)))
        except Exception:
            if self.context.ok():
                raise
            raise ReplayStopped() from None

    # ------------------------------------------------------------------ discovery
    def _poll(self, done, timeout_s, **kwargs):
        return poll(done, timeout_s, clock=time.monotonic, sleep=time.sleep, alive=self.context.ok, **kwargs)

    def wait_for_twin(self):
        """Lock-step: wait until the twin's status publisher is matched; returns the seconds waited, or None.

        twin_node creates that publisher once its model is built and its kernels are compiled, so
        this is the wait for the twin to be ready; a line every ``READY_REPORT_S`` says so.
        """
        topic, wait_s = self._status_sub.topic_name, self.settings["wait_for_twin_s"]
        log = self.get_logger()
        waited = self._poll(lambda _: self.count_publishers(topic) > 0 and self._status_sub.get_publisher_count() > 0,
                            wait_s, period_s=0.02, report_every_s=READY_REPORT_S, report=lambda t: log.info(
                                f"waiting for the twin to be ready: no publisher on {topic} yet (twin_node creates "
                                f"it once its model is built and its kernels are compiled) - {t:.0f} s of at most "
                                f"{wait_s:g} s"))
        if waited is not None:
            log.info(f"the twin is ready (a publisher on {topic}) after {waited:.1f} s")
        return waited

    def wait_for_twin_inputs(self, timeout_s=TWIN_INPUTS_TIMEOUT_S):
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

        def done(elapsed):
            st = self.status
            return ((st.matched is not None and st.matched >= wanted)
                    or st.reports_matched is False                             # a partner that does not report it
                    or (not st.label_checked and elapsed >= DISCOVERY_GRACE_S))  # one that reports only on /clock
        return self._poll(done, timeout_s) is not None or not self.context.ok()

    def wait_for_peers(self):
        """Wait (``wait_for_subscribers_s`` at most) until every subscriber seen is matched.

        Topics nobody subscribes to are waited for only ``DISCOVERY_GRACE_S``.  Returns the list
        of what was still missing at the deadline (empty when everything matched).
        """
        wait_s = self.settings["wait_for_subscribers_s"]
        if wait_s <= 0.0:
            return []
        pubs = self._all_publishers()
        missing, announced = [], [False]

        def done(elapsed):
            missing.clear()
            unseen = []
            for pub in pubs:
                seen = self.count_subscribers(pub.topic_name)
                if pub.get_subscription_count() < seen:
                    missing.append(f"{pub.topic_name} ({pub.get_subscription_count()} of {seen} subscribers matched)")
                elif seen == 0:
                    unseen.append(pub.topic_name)
            if not announced[0] and elapsed >= DISCOVERY_GRACE_S and missing:
                announced[0] = True
                self.get_logger().info(f"waiting up to {wait_s:g} s for {', '.join(missing)}")
            return not missing and (not unseen or elapsed >= min(wait_s, DISCOVERY_GRACE_S))
        return [] if self._poll(done, wait_s) is not None else missing

    def _all_publishers(self):
        return list(self._publishers_by_topic.values()) + ([self._clock_pub] if self._clock_pub else [])

    # ------------------------------------------------------------------ replay
    def run(self):
        """Replay the plan (forever with ``loop``); returns a dict of what was done."""
        s, log = self.settings, self.get_logger()
        player = Player(self.plan, self._publish, self._publish_clock if self._clock_pub else None, rate=s["rate"],
                        loop=s["loop"], acks=self.acks, lockstep_timeout_s=s["lockstep_timeout_s"],
                        status_topic=self._status_sub.topic_name, alive=self.context.ok, info=log.info,
                        warning=log.warning)
        stats = player.run()
        self._flush()
        log.info(player.summary())
        return stats.as_dict()

    def _flush(self):
        """Give reliable subscribers up to 1 s to acknowledge the last messages before the process exits."""
        if self.context.ok():
            for pub in self._all_publishers():
                pub.wait_for_all_acked(Duration(seconds=1.0))


def _usage():
    lines = ["usage: replay_node [--ros-args -p NAME:=VALUE ... -r FROM:=TO ...]", "", __doc__.split("\n")[0],
             "", "parameters:"]
    for p in PARAMS:
        shown = "<packaged paper_wind.mcap>" if p.name == "bag" else repr(list(p.default) if p.kind.endswith(
            "_array") else p.default)
        lines.append(f"  {p.name} (default {shown}): {p.description}")
    return "\n".join(lines)


def check_start(argv):
    """replay_node's start-up checks before the node exists (no DDS participant yet): parameters, bag, types."""
    return prepare(start_values(start_overrides(argv, "replay_node"), PARAMS))


def _replay(nodes):
    """The replay in the main thread (the executor spins the node in the background); returns the exit status."""
    node = nodes[0]
    lockstep = node.settings["rate"] == 0.0
    if lockstep and node.wait_for_twin() is None:
        raise ReplayError(f"lock-step (rate 0): the twin was not ready within {node.settings['wait_for_twin_s']:g} s "
                          f"(no publisher on {node._status_sub.topic_name}); start twin_node with use_sim_time true "
                          "first, or replay with rate > 0")
    missing = node.wait_for_peers()
    if missing:
        node.get_logger().warning(f"starting without {', '.join(missing)}")
    twin_seen = lockstep or node.count_publishers(node._status_sub.topic_name) > 0
    if twin_seen and not node.wait_for_twin_inputs():
        node.get_logger().warning(f"the twin did not report every replayed topic matched within "
                                  f"{TWIN_INPUTS_TIMEOUT_S:g} s; its first messages may be lost")
    node.run()
    return 0


def main(argv=None):
    """Entry point of ``replay_node``; returns the exit status (0 done, 2 error).

    SIGINT/SIGTERM raise KeyboardInterrupt in the replay (rclpy's handlers would shut the context
    down under it): it logs its summary and shuts down itself (:func:`rotor_twin.ros.spin.run_nodes`).
    """
    argv = list(sys.argv if argv is None else argv)
    extra = rclpy.utilities.remove_ros_args(argv)[1:]
    if extra in (["-h"], ["--help"]):
        print(_usage())
        return 0
    if extra:
        print(f"replay_node: error: unexpected argument {extra[0]!r}; set parameters with "
              "--ros-args -p name:=value (see --help)", file=sys.stderr)
        return 2
    # The node prepares again (opens the bag a second time) rather than taking check_start's result:
    # handing it over made the node publish that much sooner after joining DDS, and under load
    # test_replay_node lost messages to subscribers not yet discovered (failures in 3 of 4 runs with one
    # core busy, none in 3 this way); DISCOVERY_GRACE_S counts from wait_for_peers, not from joining.
    return run_nodes("replay_node", lambda nodes: nodes.append(ReplayNode()), argv, check=check_start,
                     work=_replay)


if __name__ == "__main__":
    sys.exit(main())
