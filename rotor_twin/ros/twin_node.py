"""twin_node: the digital twin as a ROS 2 node (a thin adapter over :mod:`rotor_twin.twin`).

Each tick integrates every step due up to "now" and publishes.  With wall time a fixed-rate
timer ticks and "now" is a steady clock started with the node (a wall-clock adjustment never
stalls or rewinds the twin); stamps are ROS time.  With ``use_sim_time`` every /clock message
is a tick: the twin integrates up to its stamp, publishes the outputs when a publish period has
passed, and acknowledges the stamp on ``twin/status`` (replay_node's lock-step waits for that).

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
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64, Float64MultiArray

from ..config import ConfigError, load_model
from ..resources import config_path
from ..twin.assemble import assemble_twin
from ..twin.settings import PARAMS, validate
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
        self.t0_ns = 0 if self.sim_time else self.get_clock().now().nanoseconds
        self.steady0_ns = self.steady.now().nanoseconds
        self.ticks = self.late = self.inputs = 0
        self.period = 1.0 / s.publish_rate_hz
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
        if s.mode == "follow":
            sub = self.create_subscription(Float64, s.shaft_speed_topic, self._on_speed, INPUT_QOS)
            self.sub_topics["speed"] = sub.topic_name
        sub = self.create_subscription(Float64, s.wind_speed_topic, self._on_wind, INPUT_QOS)
        self.sub_topics["wind"] = sub.topic_name
        if s.mode == "plant" and s.controller != "builtin":
            self.create_subscription(Float64, s.generator_torque_cmd_topic, lambda m: self._on_cmd("torque", m),
                                     INPUT_QOS)
            self.create_subscription(Float64, s.pitch_cmd_topic, lambda m: self._on_cmd("pitch", m), INPUT_QOS)
        self.recorder = None
        if s.record_file:
            from .recorder import Recorder
            self.recorder = Recorder(s.record_file, s.record_flush_period_s, serialize_message)
        self.next_publish_s = 0.0
        if self.sim_time:
            self.create_subscription(ClockMsg, "/clock", self._on_clock, CLOCK_QOS)
        else:
            self.timer = self.create_timer(self.period, self._tick)
        self.diag_timer = self.create_timer(1.0 / s.diagnostics_rate_hz, self._publish_diagnostics)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.first_output_logged = False
        self.get_logger().info(
            f"{s.mode} mode, {self.twin.model.method} model with {self.twin.model.dof_count} DOF, dt "
            f"{s.dt_s * 1e3:g} ms, {s.publish_rate_hz:g} Hz, {'sim' if self.sim_time else 'wall'} time; "
            f"ready in {time.perf_counter() - t_start:.2f} s ({self.twin.cache_note})")

    def _make_publishers(self, s):
        self.pub_force = [self.create_publisher(WrenchStamped, f"{s.bearing_forces_topic}/{n}", OUTPUT_QOS)
                          for n in self.names]
        self.pub_peak = [self.create_publisher(WrenchStamped, f"{s.bearing_peaks_topic}/{n}", OUTPUT_QOS)
                         for n in self.names]
        self.pub_modal = self.create_publisher(Float64MultiArray, s.modal_states_topic, OUTPUT_QOS)
        self.pub_status = self.create_publisher(Float64MultiArray, s.status_topic, STATUS_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.force_out, self.peak_out = WrenchOut(self.names), WrenchOut(self.names)
        self.modal_msg = self.status_m = None
        self.plant_pubs = None
        if s.mode == "plant":
            self.plant_pubs = {k: self.create_publisher(Float64, t, OUTPUT_QOS) for k, t in (
                ("speed", s.shaft_speed_topic), ("pitch", "driveline/pitch"),
                ("torque", "driveline/generator_torque"), ("power", "driveline/power"))}

    # -- inputs ----------------------------------------------------------------------------
    def _now_s(self):
        """The twin's time base [s]: sim time, or steady time since start."""
        if self.sim_time:
            return self.get_clock().now().nanoseconds * 1e-9
        return (self.steady.now().nanoseconds - self.steady0_ns) * 1e-9

    def _record(self, topic, msg, t_ns=None):
        if self.recorder is not None:
            self.recorder.write(topic, msg, self.get_clock().now().nanoseconds if t_ns is None else t_ns)

    def _on_speed(self, msg):
        self.inputs += 1
        v = self.health.offer("speed", self._now_s(), msg.data)
        if v is not None:
            self.speed = v
        self._record(self.sub_topics["speed"], msg)

    def _on_wind(self, msg):
        self.inputs += 1
        if "wind" in self.health.inputs:
            v = self.health.offer("wind", self._now_s(), msg.data)
            if v is not None:
                self.wind = v
        self._record(self.sub_topics["wind"], msg)

    def _on_cmd(self, key, msg):
        self.inputs += 1
        now = self._now_s()
        v = self.health.offer(key, now, msg.data)
        if v is not None:
            self.cmd[key], self.cmd_t[key] = v, now

    def _commands(self, now_s):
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
    def _on_clock(self, msg):
        """Sim time: every /clock message is a tick up to its stamp."""
        self._tick(msg.clock.sec + msg.clock.nanosec * 1e-9)

    def _tick(self, target=None):
        wall0 = time.perf_counter()
        target = self._now_s() if target is None else target
        action = self.health.clock_action(target, self.core.t_s)
        if action == "skip":
            self._acknowledge()
            return
        if action == "restart":
            self.core.reset(target, self.core.omega_rad_s)
            self.health.reset_signals()
            self.next_publish_s = target
        late = (not self.sim_time and self.last_wall is not None and wall0 - self.last_wall > 1.5 * self.period)
        self.last_wall = wall0
        if self.settings.mode == "follow":
            out = self.core.advance(target, omega_rad_s=self.speed if self.speed is not None else 0.0)
        else:
            torque, pitch = self._commands(target)
            out = self.core.advance(target, wind_m_s=self.wind, gen_torque_cmd_n_m=torque, pitch_cmd_rad=pitch)
        if not (np.all(np.isfinite(out.forces_n)) and np.all(np.isfinite(out.q)) and np.all(np.isfinite(out.qdot))):
            self.health.report_fault(target, "non-finite model state: the twin restarted from rest, nothing published")
            self.core.reset(target, 0.0)
            self._acknowledge()
            return
        peaks = self.health.after_tick(out)
        if self.fatigue is not None:
            self._publish_damage(self.fatigue.after_tick(out), out.t_s)
        if out.t_s >= self.next_publish_s - 1e-9 or not self.sim_time:
            self.next_publish_s = out.t_s + self.period
            self.ticks += 1
            self.late += int(late)
            self._publish(out, peaks, self.t0_ns + int(round(out.t_s * 1e9)))
            self.health.loop_tick(time.monotonic(), out.t_s, time.perf_counter() - wall0, out.steps, late)
        self._acknowledge()

    def _acknowledge(self):
        t_ns = self.t0_ns + int(round(self.core.t_s * 1e9))
        self.status_m = status_msg((t_ns * 1e-9, self.ticks, self.late, self.inputs), self.status_m)
        self.pub_status.publish(self.status_m)

    def _publish(self, out, peaks, t_ns):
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
            self.get_logger().info(f"first output published (sim time {out.t_s:.3f} s)")

    def _publish_damage(self, report, t_s):
        if report is None:
            return
        from .fatigue_msg import damage_msg
        self.damage_m = damage_msg(report, self.fatigue.channels, self.damage_m)
        self.pub_damage.publish(self.damage_m)
        self._record(self.pub_damage.topic_name, self.damage_m, self.t0_ns + int(round(t_s * 1e9)))

    def _publish_diagnostics(self):
        t_ns = self.get_clock().now().nanoseconds
        statuses = self.health.statuses(self._now_s()) + (self.fatigue.statuses() if self.fatigue else [])
        arr = diagnostic_array(t_ns, statuses)
        self.pub_diag.publish(arr)
        self._record("/diagnostics", arr, t_ns)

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


def main(args=None):
    """Entry point of ``twin_node`` (``ros2 run rotor_twin twin_node``)."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = TwinNode()
        rclpy.spin(node)
    except ConfigError as exc:
        print(f"twin_node: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
