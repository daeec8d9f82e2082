"""twin_node: the digital twin as a ROS 2 node, a thin adapter over :class:`rotor_twin.twin.loop.LiveLoop`.

The node builds the loop with one call (:func:`rotor_twin.twin.build.build_loop`), subscribes,
converts messages to numbers and passes them with the time to the live loop, with what only the
middleware knows (how many inputs have a matched publisher; /clock messages as items to record);
the loop hands what it reports to its sink (:class:`rotor_twin.ros.twin_io.TwinPublishers`), which
publishes it.  Every policy (input checks, command fallback, clock restarts, recovery, lateness,
output instants) is in the loop.  :class:`TwinWiring` is the wiring in steps (build, start, stop,
drop), shared with the managed node (:mod:`rotor_twin.ros.twin_lifecycle_node`).

With wall time the node ticks at a fixed rate of the steady clock (``run_nodes``' deadlines, or an
rclpy timer when the node is spun by someone else's executor), every ``tick_period_ns`` of the
settings, and the twin's time is that steady clock since it started ticking (a wall-clock
adjustment never stalls or rewinds the twin; stamps are ROS time).  With ``use_sim_time`` every
/clock message is a tick up to its stamp, with an output at every ``publish_rate_hz`` instant of
sim time on the way, and the stamp acknowledged on ``twin/status`` (replay_node's lock-step).
Time is integer nanoseconds.

Publishes (SI units): ``bearing_forces/<bearing>`` (geometry_msgs/WrenchStamped, frame
``<bearing>``, force x, y [N]) at ``publish_rate_hz``; ``bearing_force_peaks/<bearing>`` (moving-
window peak |fx|, |fy| [N]) at ``peaks_rate_hz``; ``modal_states`` (Float64MultiArray 2 x n: q then
qdot); ``twin/status`` (Float64MultiArray, fields in :data:`rotor_twin.twin.sink.STATUS_FIELDS`);
plant mode: ``shaft_speed`` [rad/s], ``driveline/pitch`` [rad], ``driveline/generator_torque``
[N m], ``driveline/power`` [W]; ``bearing_damage`` (fatigue); ``/diagnostics``.  Subscribes
``shaft_speed`` (follow mode) [rad/s], ``wind_speed`` [m/s] and, with an external controller,
``generator_torque_cmd`` [N m] and ``pitch_cmd`` [rad].  Parameters: ``config/twin_node.yaml``.
"""
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64

from ..config import load_model
from ..resources import default_model_path
from ..twin.batch_cdr import batch_numbers
from ..twin.build import build_loop, check_twin
from ..twin.modes import Controller, Mode
from ..twin.settings import PARAMS
from ..twin.sim_inputs import NEVER_NS
from .convert import diagnostic_array
from .params import declare_twin_parameters, live_changes, read_twin_parameters, start_values, twin_settings
from .qos import CLOCK_QOS, INPUT_QOS
from .spin import run_nodes
from .startup import start_overrides
from .twin_io import TwinPublishers

__all__ = ["TwinNode", "TwinWiring", "drain", "main", "check_start"]


def drain(subscriptions):
    """Deliver the messages the subscriptions' readers already hold, now (sim time, before a /clock).

    A replay publishes a time's data, then its /clock; both can be waiting when the executor
    wakes, and it may hand over the /clock first.  Taking what the input readers hold makes
    every input belong to its own /clock, so a lock-step run is the same on every try.
    """
    for sub in subscriptions:
        try:
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    sub.callback(*taken)
        except Exception:  # noqa: BLE001 - rclpy internals moved: the executor delivers them instead
            return


class TwinWiring:
    """The ROS side of one twin, in the steps a managed node takes them (mixed into an rclpy Node).

    :meth:`_init_twin` declares and reads the parameters; :meth:`_build` builds the loop and its
    publishers, subscribes and compiles the kernels; :meth:`_start` starts ticking and announces
    readiness (twin/status appears); :meth:`_stop` withdraws it and stops ticking; :meth:`_drop`
    destroys the entities and closes the recording.  :class:`TwinNode` takes the first three at
    construction.  Every callback here converts and hands over; none holds a policy.
    """

    def _init_twin(self, external_ticks):
        declare_twin_parameters(self)
        self.settings = s = read_twin_parameters(self)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.needs_message_info = self.sim_time      # source timestamps (see rotor_twin.ros.spin)
        self.external_ticks = bool(external_ticks)
        # wall time with external_ticks: the tick period [ns] run_nodes keeps (read once, when it starts)
        self.tick_period_ns = s.tick_period_ns if self.external_ticks and not self.sim_time else None
        self.loop = self.pubs = None
        self.active = False
        self.input_subs, self._subs, self._timers = [], [], []
        self.idle_timer = None
        self.mono0_ns = None                          # steady clock at the twin's time 0 (the first start)
        self.add_on_set_parameters_callback(self._on_parameters)

    def _build(self, create_publisher=None):
        """Build the model, loop and publishers, subscribe and compile the kernels (not yet ticking)."""
        s, log = self.settings, self.get_logger()
        t_start = time.perf_counter()
        spec = load_model(s.model_file or default_model_path())

        def make_sink(twin):                          # once the model is built (it sizes the messages)
            recorder = None
            if s.record_file:
                from .recorder import Recorder
                recorder = Recorder(s.record_file, s.record_flush_period_s, serialize_message, on_error=log.error)
            return TwinPublishers(self, s, twin.bearing_names, twin.core.n, recorder, create_publisher,
                                  [e.name for e in twin.spec.excitation])

        self.loop = build_loop(spec, s, make_sink, self.sim_time, log=log.info)
        self.pubs = self.loop.sink
        recorder = self.pubs.recorder
        inputs = [("speed", s.shaft_speed_topic, True)] if s.mode == Mode.FOLLOW else []
        inputs.append(("wind", s.wind_speed_topic, True))
        if s.mode == Mode.PLANT and s.controller != Controller.BUILTIN:
            inputs += [("torque", s.generator_torque_cmd_topic, False), ("pitch", s.pitch_cmd_topic, False)]
        events = SubscriptionEventCallbacks(matched=lambda _info: self._count_matched())
        for key, topic, recorded in inputs:
            name = self.resolve_topic_name(topic) if recorded and recorder is not None else None   # None: not kept
            if self.sim_time:   # the source timestamp tells which /clock an input belongs to
                def cb(m, info, k=key, t=name):
                    if self.active:
                        self.loop.offer(k, m.data, source_ns=_source_ns(info, NEVER_NS), item=t and (t, m))
            else:               # wall time: no MessageInfo (it costs per message in a burst)
                def cb(m, k=key, t=name):
                    if self.active:
                        self.loop.offer(k, m.data, self._now_ns(), item=t and (t, m))
            self.input_subs.append(self.create_subscription(Float64, topic, cb, INPUT_QOS, event_callbacks=events))
        if self.loop.estimation is not None:        # sensor batches, drained and counted as the inputs are
            from rclpy.serialization import deserialize_message
            from trajectory_msgs.msg import JointTrajectory

            def message(data):
                return deserialize_message(data, JointTrajectory)
            for sensor in self.loop.estimation.sensors:   # raw: the numbers read from the bytes (twin/batch_cdr.py)
                def on_batch(data, *_info, name=sensor.name):
                    if self.active:
                        self.loop.offer_samples(name, *batch_numbers(data, message),
                                                now_ns=0 if self.sim_time else self._now_ns())
                self.input_subs.append(self.create_subscription(
                    JointTrajectory, f"{s.estimator_sensors_topic}/{sensor.name}", on_batch, INPUT_QOS,
                    event_callbacks=events, raw=True))
        if self.sim_time:
            self._subs.append(self.create_subscription(ClockMsg, "/clock", self._on_clock, CLOCK_QOS))
        try:
            log.info("compiling the tick kernels (from cold about 10-30 s; then cached)")
            t0 = time.perf_counter()
            self.loop.warm_up()
            log.info(f"kernels ready in {time.perf_counter() - t0:.2f} s")
        except BaseException:     # interrupted while compiling: leave a complete (empty) recording
            self.close()
            raise
        self.build_s = time.perf_counter() - t_start

    def _start(self):
        """Start ticking and publishing; twin/status appears last (= ready)."""
        s, loop = self.settings, self.loop
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        first = self.mono0_ns is None
        if first:                                    # the twin's time 0: now (steady and ROS time)
            self.mono0_ns = time.monotonic_ns()
            loop.start(self.get_clock().now().nanoseconds)
        else:                                        # again after a pause
            loop.resume(self._now_ns())
        self._count_matched()
        self.active = True
        if self.sim_time:
            if not loop.anchored:
                self.idle_timer = self.create_timer(0.1, self._idle_status, clock=steady)
        elif not self.external_ticks:
            self._timers.append(self.create_timer(loop.period_ns * 1e-9, self.on_tick, clock=steady))
        self._timers.append(self.create_timer(1.0 / s.diagnostics_rate_hz, self._publish_diagnostics))  # ROS time
        self.pubs.make_status_publisher()           # = ready
        if not first:
            self.get_logger().info(f"active again; publishing {self.pubs.status_pub.topic_name}")
            return
        twin = loop.twin
        self.get_logger().info(
            f"ready in {self.build_s:.2f} s: {s.mode} mode, {twin.model.method} model with "
            f"{twin.model.dof_count} DOF, dt {s.dt_s * 1e3:g} ms, {s.publish_rate_hz:g} Hz, "
            f"{'sim' if self.sim_time else 'wall'} time ({twin.cache_note}); "
            f"publishing {self.pubs.status_pub.topic_name}")

    def _stop(self):
        """Withdraw twin/status (no longer ready) and stop ticking and publishing."""
        self.pubs.destroy_status_publisher()
        self.active = False
        self._cancel_idle()
        for timer in self._timers:
            self.destroy_timer(timer)
        self._timers = []

    def _drop(self):
        """Destroy the subscriptions and publishers, save the fatigue state, close the recording, drop the model."""
        if self.active:
            self._stop()
        for sub in [*self.input_subs, *self._subs]:
            self.destroy_subscription(sub)
        self.input_subs, self._subs = [], []
        if self.pubs is not None:
            self.pubs.destroy()
        self.close()
        self.loop = self.pubs = None
        self.mono0_ns = None                          # a new build starts its own time

    # -- callbacks ---------------------------------------------------------------------------
    def _now_ns(self):
        """Wall time: the twin's time, steady nanoseconds since the twin started."""
        return time.monotonic_ns() - self.mono0_ns

    def _count_matched(self):
        """The input topics with a matched publisher, handed to the loop (on matched events)."""
        if self.loop is not None:
            self.loop.set_matched_inputs(sum(1 for sub in self.input_subs if sub.get_publisher_count() > 0))

    def on_tick(self):
        """Wall time: one tick at the steady clock's now."""
        if not self.active:
            return
        wall = time.monotonic_ns()
        self.loop.tick(wall - self.mono0_ns, wall)
        self.loop.finish(time.monotonic_ns())

    def _on_clock(self, msg, info):
        """Sim time: every /clock message is a tick up to its stamp."""
        if not self.active:
            return
        wall = time.monotonic_ns()
        drain(self.input_subs)       # the inputs already received belong before this /clock
        self._cancel_idle()          # the first /clock: no more idle status
        self.loop.tick(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec, wall, _source_ns(info, NEVER_NS),
                       item=msg if self.pubs.recorder is not None else None)
        self.loop.finish(time.monotonic_ns())

    def _cancel_idle(self):
        if self.idle_timer is not None:
            self.destroy_timer(self.idle_timer)
            self.idle_timer = None

    def _idle_status(self):
        """Before the first /clock: status with sim time -1 s, so a replay sees which inputs are matched."""
        if not self.loop.idle_status():
            self._cancel_idle()

    def _publish_diagnostics(self):
        t_ns = self.get_clock().now().nanoseconds
        statuses = self.loop.statuses(time.monotonic_ns())
        if self.pubs.recorder is not None:
            statuses.append(("rotor_twin: recording", *self.pubs.recorder.status()))
        self.pubs.diagnostics(t_ns, diagnostic_array(t_ns, statuses, hardware_id=self.get_fully_qualified_name()))

    def _on_parameters(self, params):
        return live_changes(params, self.settings, self._apply_settings)

    def _apply_settings(self, new):
        if self.loop is not None:
            self.loop.update_settings(new)
        self.settings = new

    def close(self):
        """Save the fatigue state and close the recording (on shutdown; again: nothing)."""
        loop = getattr(self, "loop", None)
        if loop is not None and loop.fatigue is not None:
            loop.fatigue.close()
        pubs = getattr(self, "pubs", None)
        if pubs is not None and pubs.recorder is not None:
            pubs.recorder.close()
            pubs.recorder = None


class TwinNode(TwinWiring, Node):
    """One twin: subscriptions and timers around a :class:`LiveLoop`, ready when constructed."""

    def __init__(self, external_ticks=False, **kwargs):
        """``external_ticks``: on wall time, no rclpy timer: the caller calls :meth:`on_tick` every
        ``tick_period_ns`` (:func:`rotor_twin.ros.spin.run_nodes` does, at less cost)."""
        super().__init__(kwargs.pop("node_name", "twin_node"), **kwargs)
        self._init_twin(external_ticks)
        self._build()
        self._start()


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
