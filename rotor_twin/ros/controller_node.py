"""controller_node: the built-in turbine controllers as a separate node (controller in the loop).

Subscribes ``shaft_speed`` [rad/s] (published by twin_node in plant mode) and ``wind_speed``
[m/s]; on every speed message it advances the generator-torque and pitch controllers by the
time since the previous one (node clock: wall or /clock) and publishes ``generator_torque_cmd``
[N m] and ``pitch_cmd`` [rad] (std_msgs/Float64).  It stands in for a controller under test.
The node converts and publishes; the loop is :class:`rotor_twin.twin.controller_loop.ControllerLoop`.
"""
from rclpy.node import Node
from std_msgs.msg import Float64

from ..config import ConfigError, load_model
from ..driveline.controller import BuiltinController
from ..resources import default_model_path
from ..twin.controller_loop import PARAMS, ControllerLoop
from .params import declare_checked, start_values
from .qos import INPUT_QOS, OUTPUT_QOS
from .spin import run_nodes
from .startup import start_overrides

__all__ = ["ControllerNode", "main", "PARAMS", "controller_spec", "check_start"]


def controller_spec(values):
    """The model spec of controller_node's declared ``values``; ConfigError when it has no driveline section."""
    path = values["model_file"] or str(default_model_path())
    spec = load_model(path)
    if spec.driveline is None:
        raise ConfigError(f"{path}: has no driveline section")
    return spec


class ControllerNode(Node):
    def __init__(self, **kwargs):
        super().__init__("controller_node", **kwargs)
        s = declare_checked(self, PARAMS, ros_read_only=True)
        spec = controller_spec(s)
        self.loop = ControllerLoop(BuiltinController(spec, s["wind_filter_time_constant_s"]), s["max_step_s"])
        self.pub_torque = self.create_publisher(Float64, "generator_torque_cmd", OUTPUT_QOS)
        self.pub_pitch = self.create_publisher(Float64, "pitch_cmd", OUTPUT_QOS)
        self.create_subscription(Float64, "wind_speed", lambda m: self.loop.offer_wind(m.data), INPUT_QOS)
        self.create_subscription(Float64, "shaft_speed", self._on_speed, INPUT_QOS)
        self.get_logger().info("controller_node: built-in torque and pitch controllers, waiting for shaft_speed")

    def _on_speed(self, msg):
        commands = self.loop.on_speed(self.get_clock().now().nanoseconds, msg.data)
        if commands is not None:
            self.pub_torque.publish(Float64(data=commands[0]))
            self.pub_pitch.publish(Float64(data=commands[1]))


def check_start(argv):
    """controller_node's start-up checks before the node exists (no DDS participant yet): parameters, model file."""
    controller_spec(start_values(start_overrides(argv, "controller_node"), PARAMS))


def main(args=None):
    """Entry point of ``controller_node``; SIGINT/SIGTERM stop it between callbacks with status 0."""
    return run_nodes("controller_node", lambda nodes: nodes.append(ControllerNode()), args, check=check_start)
