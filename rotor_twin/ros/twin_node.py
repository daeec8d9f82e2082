"""twin_node: the digital twin as a ROS 2 node, a thin adapter over :class:`rotor_twin.twin.loop.LiveLoop`.

The node subscribes, converts messages to numbers, passes them with the time to the live loop, and
publishes what the loop hands to its sink (:class:`rotor_twin.ros.twin_io.TwinPublishers`); every
policy (input checks, command fallback, clock restarts, recovery, lateness, output instants) is in
the loop.  With wall time the node ticks at a fixed rate of the steady clock (``run_nodes``'
deadlines, or an rclpy timer when the node is spun by someone else's executor), and the twin's
time is that steady clock since start (a wall-clock adjustment never stalls or rewinds the twin;
stamps are ROS time).  With
``use_sim_time`` every /clock message is a tick up to its stamp, with an output at every
``publish_rate_hz`` instant of sim time on the way, and the stamp acknowledged on ``twin/status``
(replay_node's lock-step).  Time is integer nanoseconds.

Publishes (SI units): ``bearing_forces/<bearing>`` (geometry_msgs/WrenchStamped, frame
``<bearing>``, force x, y [N]) at ``publish_rate_hz``; ``bearing_force_peaks/<bearing>`` (moving-
window peak |fx|, |fy| [N]) at ``peaks_rate_hz``; ``modal_states`` (Float64MultiArray 2 x n: q then
qdot); ``twin/status`` (Float64MultiArray, fields in :data:`rotor_twin.ros.convert.STATUS_FIELDS`);
plant mode: ``shaft_speed`` [rad/s], ``driveline/pitch`` [rad], ``driveline/generator_torque``
[N m], ``driveline/power`` [W]; ``bearing_damage`` (fatigue); ``/diagnostics``.  Subscribes
``shaft_speed`` (follow mode) [rad/s], ``wind_speed`` [m/s] and, with an external controller,
``generator_torque_cmd`` [N m] and ``pitch_cmd`` [rad].  Parameters: ``config/twin_node.yaml``.
"""
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64

from ..config import load_model
from ..resources import default_model_path
from ..twin.build import build_twin, check_twin
from ..twin.loop import LiveLoop
from ..twin.settings import PARAMS
from ..twin.sim_inputs import NEVER_NS
from .convert import diagnostic_array
from .params import declare_twin_parameters, live_changes, read_twin_parameters, start_values, twin_settings
from .qos import CLOCK_QOS, DIAGNOSTICS_QOS, INPUT_QOS
from .spin import run_nodes
from .startup import start_overrides
from .twin_io import TwinPublishers, drain

__all__ = ["TwinNode", "main", "check_start"]


class TwinNode(Node):
    """One twin: subscriptions and timers around a :class:`LiveLoop`."""

    def __init__(self, external_ticks=False, **kwargs):
        """``external_ticks``: on wall time, no rclpy timer: the caller calls :meth:`on_tick` every
        ``tick_period_ns`` (:func:`rotor_twin.ros.spin.run_nodes` does, at less cost)."""
        super().__init__(kwargs.pop("node_name", "twin_node"), **kwargs)
        t_start = time.perf_counter()
        declare_twin_parameters(self)
        self.settings = s = read_twin_parameters(self)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.tick_period_ns = None                    # wall time with external_ticks: the tick period [ns]
        self.needs_message_info = self.sim_time      # source timestamps (see rotor_twin.ros.spin)
        spec = load_model(s.model_file or default_model_path())
        twin = build_twin(spec, s, log=self.get_logger().info, sim_time=self.sim_time)
        fatigue = None
        if s.fatigue_enabled:                       # online rainflow of every step (rotor_twin.fatigue)
            from ..twin.fatigue_hook import TwinFatigue
            fatigue = TwinFatigue(spec, s, twin.bearing_names, s.dt_s)
        recorder = None
        if s.record_file:
            from .recorder import Recorder
            recorder = Recorder(s.record_file, s.record_flush_period_s, serialize_message)
        self.pubs = TwinPublishers(self, s, twin.bearing_names, twin.core.n, recorder)
        self.mono0_ns = time.monotonic_ns()          # the one clock the node reads (besides ROS time)
        stamp0 = 0 if self.sim_time else self.get_clock().now().nanoseconds
        self.loop = self.pubs.loop = LiveLoop(twin.core, twin.health, s, self.pubs, self.sim_time, fatigue, stamp0)
        if fatigue is not None:
            self.pubs.make_damage_publisher(s.fatigue_topic)
        inputs = [("speed", s.shaft_speed_topic, True)] if s.mode == "follow" else []
        inputs.append(("wind", s.wind_speed_topic, True))
        if s.mode == "plant" and s.controller != "builtin":
            inputs += [("torque", s.generator_torque_cmd_topic, False), ("pitch", s.pitch_cmd_topic, False)]
        for key, topic, recorded in inputs:
            name = self.resolve_topic_name(topic) if recorded and recorder is not None else None   # None: not kept
            if self.sim_time:   # the source timestamp tells which /clock an input belongs to
                def cb(m, info, k=key, t=name):
                    self.loop.offer(k, m.data, source_ns=_source_ns(info, NEVER_NS), item=t and (t, m))
            else:               # wall time: no MessageInfo (it costs per message in a burst)
                def cb(m, k=key, t=name):
                    self.loop.offer(k, m.data, self._now_ns(), item=t and (t, m))
            self.pubs.input_subs.append(self.create_subscription(Float64, topic, cb, INPUT_QOS))
        try:
            self.get_logger().info("compiling the tick kernels (from cold about 10-30 s; then cached)")
            t0 = time.perf_counter()
            self.loop.warm_up()
            self.get_logger().info(f"kernels ready in {time.perf_counter() - t0:.2f} s")
        except BaseException:     # interrupted while compiling: leave a complete (empty) recording
            self.close()
            raise
        self.pubs.make_status_publisher()           # = ready
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.sim_time:
            self.create_subscription(ClockMsg, "/clock", self._on_clock, CLOCK_QOS)
            self.idle_timer = self.create_timer(0.1, self._idle_status, clock=steady)
        else:
            self.tick_period_ns = self.loop.period_ns if external_ticks else None
            if not external_ticks:
                self.create_timer(1.0 / s.publish_rate_hz, self.on_tick, clock=steady)
        self.create_timer(1.0 / s.diagnostics_rate_hz, self._publish_diagnostics)   # on ROS time (sim time: /clock)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.get_logger().info(
            f"ready in {time.perf_counter() - t_start:.2f} s: {s.mode} mode, {twin.model.method} model with "
            f"{twin.model.dof_count} DOF, dt {s.dt_s * 1e3:g} ms, {s.publish_rate_hz:g} Hz, "
            f"{'sim' if self.sim_time else 'wall'} time ({twin.cache_note}); "
            f"publishing {self.pubs.status_pub.topic_name}")

    def _now_ns(self):
        """Wall time: the twin's time, steady nanoseconds since the node started."""
        return time.monotonic_ns() - self.mono0_ns

    def on_tick(self):
        """Wall time: one tick at the steady clock's now."""
        wall = time.monotonic_ns()
        self.loop.tick(wall - self.mono0_ns, wall)
        self.loop.finish(time.monotonic_ns())

    def _on_clock(self, msg, info):
        """Sim time: every /clock message is a tick up to its stamp."""
        wall = time.monotonic_ns()
        drain(self.pubs.input_subs)       # the inputs already received belong before this /clock
        if self.idle_timer is not None:           # the first /clock: no more idle status
            self.idle_timer.cancel()
            self.idle_timer = None
        self.pubs.clock_msg = msg
        self.loop.tick(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec, wall, _source_ns(info, NEVER_NS))
        self.loop.finish(time.monotonic_ns())

    def _idle_status(self):
        """Before the first /clock: status with sim time -1 s, so a replay sees which inputs are matched."""
        if not self.loop.anchored:
            self.pubs.status(0, idle=True)

    def _publish_diagnostics(self):
        t_ns = self.get_clock().now().nanoseconds
        statuses = self.loop.statuses(time.monotonic_ns())
        if self.pubs.recorder is not None:
            statuses.append(("rotor_twin: recording", *self.pubs.recorder.status()))
        arr = diagnostic_array(t_ns, statuses, hardware_id=self.get_fully_qualified_name())
        self.pubs.diag.publish(arr)
        self.pubs.record("/diagnostics", arr, t_ns, DIAGNOSTICS_QOS)

    def _on_parameters(self, params):
        return live_changes(params, self.settings, self._apply_settings)

    def _apply_settings(self, new):
        self.loop.update_settings(new)
        self.settings = new

    def close(self):
        """Save the fatigue state and close the recording (on shutdown)."""
        loop = getattr(self, "loop", None)
        if loop is not None and loop.fatigue is not None:
            loop.fatigue.close()
        pubs = getattr(self, "pubs", None)
        if pubs is not None and pubs.recorder is not None:
            pubs.recorder.close()
            pubs.recorder = None


def _source_ns(info, default=0):
    """The publisher's source timestamp [ns] of a received message (``default`` without one)."""
    try:
        return int(info["source_timestamp"])
    except (TypeError, KeyError):
        return default


def check_start(argv, namespace="", models=None):
    """twin_node's start-up checks before the node exists (no DDS participant yet, see :mod:`rotor_twin.ros.startup`).

    The node's own checks on the overrides ``argv`` gives ``namespace/twin_node``: the parameters
    (:func:`~rotor_twin.ros.params.start_values`, :func:`~rotor_twin.ros.params.twin_settings`),
    the model file and what the model can serve (:func:`~rotor_twin.twin.build.check_twin`).
    ``models``: a dict that keeps each model file loaded once (twin_farm).  Raises ConfigError.
    """
    start = start_overrides(argv, "twin_node", namespace)
    s = twin_settings(start_values(start, PARAMS))
    path = s.model_file or default_model_path()
    models = {} if models is None else models
    if path not in models:
        models[path] = load_model(path)
    check_twin(models[path], s)


def main(args=None):
    """Entry point of ``twin_node`` (``ros2 run rotor_twin twin_node``); returns the exit status."""
    return run_nodes("twin_node", lambda nodes: nodes.append(TwinNode(external_ticks=True)), args,
                     check=check_start)


if __name__ == "__main__":
    sys.exit(main())
