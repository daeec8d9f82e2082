"""controller_node: the built-in turbine controllers as a separate node (controller in the loop).

Subscribes ``shaft_speed`` [rad/s] (published by twin_node in plant mode) and ``wind_speed``
[m/s]; on every speed message it advances the generator-torque and pitch controllers by the
time since the previous one (node clock: wall or /clock) and publishes ``generator_torque_cmd``
[N m] and ``pitch_cmd`` [rad] (std_msgs/Float64).  It stands in for a controller under test.
"""
import sys

import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

from ..config import ConfigError, load_model
from ..driveline.controller import BuiltinController
from ..resources import config_path
from ..twin.settings import ParamDef
from .params import declare_checked
from .qos import INPUT_QOS, OUTPUT_QOS

__all__ = ["ControllerNode", "main", "PARAMS"]

PARAMS = (
    ParamDef("model_file", "string", "", "model file with the driveline section (empty: the packaged 10 MW model)"),
    ParamDef("wind_filter_time_constant_s", "double", 5.0, "rotor-effective wind filter the controllers see [s]",
             0.0, 600.0),
    ParamDef("max_step_s", "double", 0.1, "longest controller step; longer gaps are split [s]", 1e-4, 10.0),
)
"""controller_node's parameters, validated like twin_node's (:func:`rotor_twin.twin.settings.check_overrides`)."""


class ControllerNode(Node):
    def __init__(self):
        super().__init__("controller_node")
        declare_checked(self, PARAMS)
        path = self.get_parameter("model_file").value or str(config_path("turbine_10mw.yaml"))
        spec = load_model(path)
        if spec.driveline is None:
            raise ConfigError(f"{path}: has no driveline section")
        self.ctrl = BuiltinController(spec, self.get_parameter("wind_filter_time_constant_s").value)
        self.max_step = self.get_parameter("max_step_s").value
        self.wind = 0.0
        self.t_last = None
        self.pub_torque = self.create_publisher(Float64, "generator_torque_cmd", OUTPUT_QOS)
        self.pub_pitch = self.create_publisher(Float64, "pitch_cmd", OUTPUT_QOS)
        self.create_subscription(Float64, "wind_speed", self._on_wind, INPUT_QOS)
        self.create_subscription(Float64, "shaft_speed", self._on_speed, INPUT_QOS)
        self.steps = 0
        self.get_logger().info("controller_node: built-in torque and pitch controllers, waiting for shaft_speed")

    def _on_wind(self, msg):
        if msg.data == msg.data and 0.0 <= msg.data < 100.0:      # finite and plausible; else hold
            self.wind = msg.data

    def _on_speed(self, msg):
        omega = msg.data
        if not (omega == omega and abs(omega) < 1e3):
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        if self.t_last is None:
            self.t_last = now
            self.ctrl.reset(omega, self.wind)
            torque, pitch = self.ctrl.torque, self.ctrl.pitch
        else:
            dt = now - self.t_last
            if dt <= 0.0:
                return
            self.t_last = now
            while dt > 1e-12:
                h = min(dt, self.max_step)
                torque, pitch = self.ctrl.step(omega, self.wind, h)
                dt -= h
            self.steps += 1
        self.pub_torque.publish(Float64(data=float(torque)))
        self.pub_pitch.publish(Float64(data=float(pitch)))


def main(args=None):
    """Entry point of ``controller_node``; SIGINT/SIGTERM stop it between callbacks with status 0."""
    import signal
    import threading

    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    node = executor = None
    try:
        node = ControllerNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    except ConfigError as exc:
        print(f"controller_node: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
