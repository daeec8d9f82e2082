"""twin_node: the digital twin as a ROS 2 node (a thin adapter over :mod:`rotor_twin.twin`).

Each tick integrates every step due up to "now" and publishes.  With wall time a fixed-rate
timer ticks and "now" is a steady clock started with the node (a wall-clock adjustment never
stalls or rewinds the twin); stamps are ROS time.  With ``use_sim_time`` every /clock message
is a tick: the twin integrates up to its stamp, stopping at every output instant on the way
(``publish_rate_hz`` of sim time, on its step grid, stamped with that sim time), so the outputs
do not depend on how often /clock comes; then it acknowledges the stamp on ``twin/status``
(replay_node's lock-step waits for that).  Time is integer nanoseconds throughout.  On sim time an
input takes effect at the next /clock (a bag's data at t come before /clock(t)) and is recorded
with that stamp.

The twin announces it is ready (a log line, then the ``twin/status`` publisher appears) only
after the model is built and its kernels are compiled; SIGINT and SIGTERM stop it between
callbacks with status 0, the recording closed.

Publishes (SI units):

- ``bearing_forces/<bearing>``: geometry_msgs/WrenchStamped, frame ``<bearing>``, force x, y [N];
- ``bearing_force_peaks/<bearing>``: WrenchStamped, moving-window peak |fx|, |fy| [N];
- ``modal_states``: std_msgs/Float64MultiArray, 2 x n (dims ``q_qdot`` x ``mode``): q then qdot;
- ``twin/status``: Float64MultiArray [sim_time_s, ticks, late_ticks, inputs_received] per tick;
- plant mode: ``shaft_speed`` [rad/s], ``driveline/pitch`` [rad], ``driveline/generator_torque``
  [N m], ``driveline/power`` [W], all std_msgs/Float64;
- ``/diagnostics``: diagnostic_msgs/DiagnosticArray: exceedance per bearing, forecast, loop, inputs.

Subscribes ``shaft_speed`` (follow mode) [rad/s], ``wind_speed`` [m/s] and, in plant mode with
an external controller, ``generator_torque_cmd`` [N m] and ``pitch_cmd`` [rad].  Parameters:
``config/twin_node.yaml`` (see :mod:`rotor_twin.twin.settings`).
"""
import signal
import sys
import threading
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64, Float64MultiArray

from ..config import ConfigError, load_model
from ..replay import BagError
from ..resources import config_path
from ..twin.build import build_twin as assemble_twin
from ..twin.settings import PARAMS, validate
from ..twin.sim_inputs import NEVER_NS, SimTimeInputs, wind_ramp
from .convert import WrenchOut, diagnostic_array, float64, modal_states_msg, status_msg
from .params import declare_twin_parameters, read_twin_parameters
from .qos import CLOCK_QOS, DIAGNOSTICS_QOS, INPUT_QOS, OUTPUT_QOS, STATUS_QOS

__all__ = ["TwinNode", "main"]

_BY_NAME = {p.name: p for p in PARAMS}


class TwinNode(Node):
    """The twin node; all numerics live in :class:`rotor_twin.twin.core.TwinCore`."""

    def __init__(self, **kwargs):
        super().__init__("twin_node", **kwargs)
        t_start = time.perf_counter()
        declare_twin_parameters(self)
        self.settings = s = read_twin_parameters(self)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        spec = load_model(s.model_file or config_path("turbine_10mw.yaml"))
        self.twin = assemble_twin(spec, s, log=self.get_logger().info, sim_time=self.sim_time)
        self.core, self.health, self.names = self.twin.core, self.twin.health, self.twin.bearing_names
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.stamp0_ns = 0 if self.sim_time else self.get_clock().now().nanoseconds   # ROS time of core time 0
        self.steady0_ns = self.steady.now().nanoseconds
        self.ticks = self.late = self.inputs = 0
        self.period = 1.0 / s.publish_rate_hz
        dt_ns = self.core.dt_ns             # output instants lie on the step grid
        self.period_ns = max(dt_ns, int(round(1e9 / s.publish_rate_hz / dt_ns)) * dt_ns)
        self.anchored = not self.sim_time   # sim time: the first /clock starts the twin's time
        self.pending = SimTimeInputs()      # sim time: inputs not yet taken by a /clock
        self.clock_source_ns = NEVER_NS     # source timestamp of the /clock being processed
        self.acked_ns = 0
        self.last_wall = None
        self.speed = None
        self.wind = 0.0
        self.cmd = {"torque": None, "pitch": None}
        self.cmd_t = {"torque": -np.inf, "pitch": -np.inf}
        self._make_publishers(s)
        self.fatigue = self.damage_m = None
        if s.fatigue_enabled:                         # online rainflow of every step (rotor_twin.fatigue)
            from ..twin.fatigue_hook import TwinFatigue
            self.fatigue = TwinFatigue(spec, s, self.names, s.dt_s)
            self.core.record_steps = True
            self.pub_damage = self.create_publisher(Float64MultiArray, s.fatigue_topic, OUTPUT_QOS)
        self.sub_topics = {}
        inputs = [("speed", s.shaft_speed_topic, True)] if s.mode == "follow" else []
        inputs.append(("wind", s.wind_speed_topic, True))
        if s.mode == "plant" and s.controller != "builtin":
            inputs += [("torque", s.generator_torque_cmd_topic, False), ("pitch", s.pitch_cmd_topic, False)]
        self.input_subs = []
        for key, topic, recorded in inputs:
            name = self.resolve_topic_name(topic)
            self.sub_topics[key] = name
            t = name if recorded else None
            if self.sim_time:     # the source timestamp tells which /clock an input belongs to
                callback = lambda m, i, k=key, t=t: self._on_input(k, t, m, i)  # noqa: E731
            else:                 # wall time: no MessageInfo (it costs per message in a burst)
                callback = lambda m, k=key, t=t: self._on_input(k, t, m)  # noqa: E731
            self.input_subs.append(self.create_subscription(Float64, topic, callback, INPUT_QOS))
        self.recorder = None
        if s.record_file:
            from .recorder import Recorder
            self.recorder = Recorder(s.record_file, s.record_flush_period_s, serialize_message)
        self.next_publish_ns = 0
        try:
            self._compile_kernels()
        except BaseException:     # interrupted while compiling: leave a complete (empty) recording
            self.close()
            raise
        self.pub_status = self.create_publisher(Float64MultiArray, s.status_topic, STATUS_QOS)   # = ready
        self.idle_timer = None
        if self.sim_time:
            self.create_subscription(ClockMsg, "/clock", self._on_clock, CLOCK_QOS)
            self.idle_timer = self.create_timer(0.1, self._idle_status, clock=self.steady)
        else:
            self.timer = self.create_timer(self.period, self._tick)
        self.diag_timer = self.create_timer(1.0 / s.diagnostics_rate_hz, self._publish_diagnostics)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.first_output_logged = False
        self.get_logger().info(
            f"ready in {time.perf_counter() - t_start:.2f} s: {s.mode} mode, {self.twin.model.method} model with "
            f"{self.twin.model.dof_count} DOF, dt {s.dt_s * 1e3:g} ms, {s.publish_rate_hz:g} Hz, "
            f"{'sim' if self.sim_time else 'wall'} time ({self.twin.cache_note}); publishing "
            f"{self.pub_status.topic_name}")

    def _compile_kernels(self):
        """Run the tick path once (compiling, or loading from numba's cache, every kernel), then rewind."""
        t0 = time.perf_counter()
        self.get_logger().info("compiling the tick kernels (from cold about 10-30 s; then cached)")
        core = self.core
        omega = core.omega_rad_s
        if self.settings.mode == "follow":
            core.advance(3 * core.dt_ns, omega_rad_s=omega)
        else:
            core.advance(3 * core.dt_ns, wind_m_s=10.0, gen_torque_cmd_n_m=None, pitch_cmd_rad=None)
            core.advance(6 * core.dt_ns, wind_m_s=10.0, gen_torque_cmd_n_m=1e6, pitch_cmd_rad=0.0)
        core.anchor(0, omega)
        self.get_logger().info(f"kernels ready in {time.perf_counter() - t0:.2f} s")

    def _make_publishers(self, s):
        self.pub_force = [self.create_publisher(WrenchStamped, f"{s.bearing_forces_topic}/{n}", OUTPUT_QOS)
                          for n in self.names]
        self.pub_peak = [self.create_publisher(WrenchStamped, f"{s.bearing_peaks_topic}/{n}", OUTPUT_QOS)
                         for n in self.names]
        self.pub_modal = self.create_publisher(Float64MultiArray, s.modal_states_topic, OUTPUT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.force_out, self.peak_out = WrenchOut(self.names), WrenchOut(self.names)
        self.modal_msg = self.status_m = None
        self.plant_pubs = None
        if s.mode == "plant":
            self.plant_pubs = {k: self.create_publisher(Float64, t, OUTPUT_QOS) for k, t in (
                ("speed", s.shaft_speed_topic), ("pitch", "driveline/pitch"),
                ("torque", "driveline/generator_torque"), ("power", "driveline/power"))}

    # -- inputs ----------------------------------------------------------------------------
    def _now_ns(self):
        """The twin's time base [ns]: sim time, or steady time since start."""
        if self.sim_time:
            return self.get_clock().now().nanoseconds
        return self.steady.now().nanoseconds - self.steady0_ns

    def _record(self, topic, msg, t_ns, qos=OUTPUT_QOS):
        if self.recorder is not None:
            self.recorder.write(topic, msg, t_ns, qos)

    def _on_input(self, key, topic, msg, info=None):
        """Sim time: held until the /clock it belongs to (the first one published after it); wall time: used now."""
        self.inputs += 1
        if self.sim_time:
            self.pending.add(key, (topic, msg), _source_ns(info))
        else:
            t_ns = self._now_ns()
            self._apply_input(key, msg, t_ns)
            self._record(topic, msg, self.stamp0_ns + t_ns, INPUT_QOS)

    def _apply_input(self, key, msg, t_ns):
        self._use(key, self._check_input(key, msg, t_ns), t_ns)

    def _check_input(self, key, msg, t_ns):
        """The value to use (input health: range checks, hold-last-good), or None when rejected."""
        return self.health.offer(key, self.core.seconds(t_ns), msg.data) if key in self.health.inputs else None

    def _use(self, key, value, t_ns):
        if value is None:
            return
        if key == "speed":
            self.speed = value
        elif key == "wind":
            self.wind = value
        else:
            self.cmd[key], self.cmd_t[key] = value, self.core.seconds(t_ns)

    def _take_pending(self, t_ns):
        """Check and record the inputs that came with /clock(t_ns); returns {key: last accepted value}.

        An input belongs to the first /clock published after it (source timestamps of the
        publishers, one machine's clock), so a twin that lags behind a replay at a real-time
        factor still gives each input its own stamp.
        """
        accepted = {}
        late = self.pending.late
        for key, (topic, msg), stamp_ns in self.pending.due(self.clock_source_ns, t_ns):
            value = self._check_input(key, msg, t_ns)
            if value is not None:
                accepted[key] = value
            if topic is not None:
                self._record(topic, msg, stamp_ns, INPUT_QOS)     # its original stamp
        if self.pending.late > late and late == 0:
            self.get_logger().warning("an input arrived after the /clock it belongs to (delayed in transport); it "
                                      "is recorded with its own stamp and used from the next /clock on (warned once)")
        return accepted

    def _commands(self, now_s):
        now_s = self.core.seconds(now_s)
        s = self.settings
        out = []
        for key in ("torque", "pitch"):
            stale = now_s - self.cmd_t[key] > s.command_timeout_s
            if s.controller == "builtin" or (s.controller == "external_with_fallback" and stale):
                out.append(None)
            else:
                out.append(self.cmd[key])            # external: hold the last command (built-in until one came)
        return out

    # -- the tick ------------------------------------------------------------------------------
    def _on_clock(self, msg, info):
        """Sim time: every /clock message is a tick up to its stamp."""
        t_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        self._drain_inputs()
        self.clock_source_ns = _source_ns(info, default=NEVER_NS)
        if self.anchored and t_ns == self.acked_ns:
            self._acknowledge(t_ns, record=False)   # a re-sent stamp: the inputs since belong to the next one
            return
        self._record("/clock", msg, t_ns, CLOCK_QOS)
        self._tick(t_ns)

    def _drain_inputs(self):
        """Take the input messages already received before this /clock is processed.

        A replay publishes a time's data, then its /clock; both can be waiting when the executor
        wakes, and it may hand over the /clock first.  Taking what the input readers hold makes
        every input belong to its own /clock, so a lock-step run is the same on every try.
        """
        for sub in self.input_subs:
            try:
                with sub.handle:
                    while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                        sub.callback(*taken)
            except Exception:  # noqa: BLE001 - rclpy internals moved: the executor delivers them instead
                return

    def _tick(self, target_ns=None):
        wall0 = time.perf_counter()
        target_ns = self._now_ns() if target_ns is None else int(target_ns)
        core = self.core
        if not self.anchored:                 # the first /clock: the twin's time starts here
            self.destroy_timer(self.idle_timer)
            wind = [m.data for _, m in self.pending.peek("wind", self.clock_source_ns)]
            core.anchor(target_ns, core.omega_rad_s, wind[0] if wind and 0.0 <= wind[0] < 100.0 else 0.0)
            self.anchored, self.next_publish_ns, self.acked_ns = True, target_ns, target_ns
        action = self.health.clock_action(core.seconds(target_ns), core.t_s)
        if action == "skip":
            for key, value in self._take_pending(core.t_ns).items():
                self._use(key, value, core.t_ns)
            self._acknowledge(self.acked_ns)
            return
        if action == "restart":
            core.reset(target_ns, core.omega_rad_s)
            self.health.reset_signals()
            self.next_publish_ns = target_ns
        late = (not self.sim_time and self.last_wall is not None and wall0 - self.last_wall > 1.5 * self.period)
        self.last_wall = wall0
        steps = 0
        if self.sim_time:
            behind = target_ns - self.next_publish_ns
            if behind > core.max_steps * core.dt_ns:          # a jump: publish on from near the target
                self.next_publish_ns = target_ns - behind % self.period_ns
            new = self._take_pending(target_ns)
            ramp = wind_ramp(self.wind, self.acked_ns, target_ns, new.get("wind"))
            while self.next_publish_ns <= target_ns:
                out = self._advance(self.next_publish_ns, ramp)
                if out is None:
                    break
                steps += out[0].steps
                self._publish(*out, out[0].t_ns)
                self.next_publish_ns += self.period_ns
            if core.steps_due(target_ns) > 0 and (out := self._advance(target_ns, ramp)) is not None:
                steps += out[0].steps
            for key, value in new.items():       # from now on (the wind: reached by the ramp)
                self._use(key, value, target_ns)
        else:
            out = self._advance(target_ns)
            if out is not None:
                steps = out[0].steps
                self._publish(*out, self.stamp0_ns + out[0].t_ns)
        self.late += int(late)
        self.health.loop_tick(time.monotonic(), core.t_s, time.perf_counter() - wall0, steps, late)
        self._acknowledge(target_ns if self.sim_time else self.stamp0_ns + core.t_ns)

    def _advance(self, t_ns, wind=None):
        """Integrate to ``t_ns``; (outputs, peaks), or None after a non-finite state (the twin restarts).

        ``wind(t_ns)`` (plant mode, sim time) gives the wind at each step's start; default: held.
        """
        core = self.core
        if self.settings.mode == "follow":
            out = core.advance(t_ns, omega_rad_s=self.speed if self.speed is not None else 0.0)
        else:
            torque, pitch = self._commands(t_ns)
            w = self.wind if wind is None else (wind(core.t_ns), wind(max(core.t_ns, t_ns)))
            out = core.advance(t_ns, wind_m_s=w, gen_torque_cmd_n_m=torque, pitch_cmd_rad=pitch)
        if not (np.all(np.isfinite(out.forces_n)) and np.all(np.isfinite(out.q)) and np.all(np.isfinite(out.qdot))):
            self.health.report_fault(out.t_s, "non-finite model state: the twin restarted from rest, nothing published")
            core.reset(t_ns, 0.0)
            return None
        if self.fatigue is not None:
            self._publish_damage(self.fatigue.after_tick(out), out.t_ns if self.sim_time else self.stamp0_ns + out.t_ns)
        return out, self.health.after_tick(out)

    def _idle_status(self):
        """Before the first /clock: status with sim time -1 s, so a replay sees which inputs are matched."""
        if not self.anchored:
            self.status_m = status_msg((-1.0, 0, 0, self.inputs, -1, 0, self._matched_inputs()), self.status_m)
            self.pub_status.publish(self.status_m)

    def _matched_inputs(self):
        return sum(1 for sub in self.input_subs if sub.get_publisher_count() > 0)

    def _acknowledge(self, t_ns, record=True):
        """twin/status: the sim time processed [s] (and exactly, as sec + nanosec), ticks, late ticks, inputs."""
        self.acked_ns = t_ns
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        self.status_m = status_msg((t_ns * 1e-9, self.ticks, self.late, self.inputs, sec, nsec,
                                    self._matched_inputs()), self.status_m)
        self.pub_status.publish(self.status_m)
        if self.sim_time and record:
            self._record(self.pub_status.topic_name, self.status_m, t_ns, STATUS_QOS)

    def _publish(self, out, peaks, t_ns):
        self.ticks += 1
        for pub, m in zip(self.pub_force, self.force_out.fill(t_ns, out.forces_n)):
            pub.publish(m)
            self._record(pub.topic_name, m, t_ns)
        for pub, m in zip(self.pub_peak, self.peak_out.fill(t_ns, peaks)):
            pub.publish(m)
            self._record(pub.topic_name, m, t_ns)
        self.modal_msg = modal_states_msg(out.q, out.qdot, self.modal_msg)
        self.pub_modal.publish(self.modal_msg)
        self._record(self.pub_modal.topic_name, self.modal_msg, t_ns)
        if self.plant_pubs is not None and out.plant is not None:
            for key, value in (("speed", out.omega_rad_s), ("pitch", out.plant["pitch_rad"]),
                               ("torque", out.plant["gen_torque_n_m"]), ("power", out.plant["power_w"])):
                m = float64(value)
                self.plant_pubs[key].publish(m)
                self._record(self.plant_pubs[key].topic_name, m, t_ns)
        if not self.first_output_logged:
            self.first_output_logged = True
            self.get_logger().info(f"first output published (sim time {t_ns * 1e-9:.9f} s)")

    def _publish_damage(self, report, t_ns):
        if report is None:
            return
        from .fatigue_msg import damage_msg
        self.damage_m = damage_msg(report, self.fatigue.channels, self.damage_m)
        self.pub_damage.publish(self.damage_m)
        self._record(self.pub_damage.topic_name, self.damage_m, t_ns)

    def _publish_diagnostics(self):
        t_ns = self.get_clock().now().nanoseconds
        statuses = self.health.statuses(self.core.t_s) + (self.fatigue.statuses() if self.fatigue else [])
        if self.recorder is not None:
            statuses.append(("rotor_twin: recording", *self.recorder.status()))
        arr = diagnostic_array(t_ns, statuses)
        self.pub_diag.publish(arr)
        self._record("/diagnostics", arr, t_ns, DIAGNOSTICS_QOS)

    # -- parameters ----------------------------------------------------------------------------
    def _on_parameters(self, params):
        changes = {}
        for p in params:
            d = _BY_NAME.get(p.name)
            if d is None:
                continue
            if d.read_only:
                return SetParametersResult(successful=False, reason=f"{p.name} takes effect at start-up: restart "
                                                                    "the node to change it")
            changes[p.name] = list(p.value) if d.kind == "double_array" else p.value
        if not changes:
            return SetParametersResult(successful=True)
        try:
            new = validate(changes, base=self.settings)
            self.health.update_settings(new)
            if self.fatigue is not None:
                self.fatigue.update_settings(new)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.settings = new
        return SetParametersResult(successful=True)

    def close(self):
        if getattr(self, "fatigue", None) is not None:
            self.fatigue.close()
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def _source_ns(info, default=0):
    """The publisher's source timestamp [ns] of a received message (``default`` without one)."""
    try:
        return int(info["source_timestamp"])
    except (TypeError, KeyError):
        return default


def main(args=None):
    """Entry point of ``twin_node`` (``ros2 run rotor_twin twin_node``); returns the exit status.

    SIGINT and SIGTERM set a flag that the spin loop checks between callbacks, so no callback is
    cut off and nothing is published on a context that is being shut down.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):     # while building: stop building
        signal.signal(signum, _interrupt)
    node = executor = None
    code = 0
    try:
        node = TwinNode()
        for signum in (signal.SIGINT, signal.SIGTERM):  # while running: stop between callbacks
            signal.signal(signum, lambda *_: stop.set())
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    except (ConfigError, BagError, ValueError) as exc:
        print(f"twin_node: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
