"""ros/spin.py: a node whose set-up fails is destroyed before the error leaves its constructor.

In-process rclpy (its own context and domain).  A half-built node the caller never receives would
otherwise live until the garbage collector, after rclpy's shutdown, which can hang the process at
exit (ros2/launch#124).
"""
import pytest
from ros_util import fresh_domain_id


def destroyed(node):
    """Whether ``node`` was destroyed (rclpy then refuses to use its handle)."""
    try:
        node.get_name()
    except RuntimeError as exc:             # rclpy's InvalidHandle
        return "destruction was requested" in str(exc)
    return False


@pytest.fixture
def context():
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain_id())
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


def test_destroyed_on_error_destroys_the_node_and_reraises(context):
    import rclpy
    from std_msgs.msg import Float64

    from rotor_twin.ros.spin import destroyed_on_error
    node = rclpy.create_node("spin_probe", context=context)
    node.create_publisher(Float64, "probe", 1)
    with pytest.raises(ValueError, match="bad"):
        with destroyed_on_error(node):
            raise ValueError("bad")
    assert destroyed(node)
    ok = rclpy.create_node("spin_probe_ok", context=context)
    with destroyed_on_error(ok):                       # no error: the node lives on
        pass
    assert not destroyed(ok) and ok.get_name() == "spin_probe_ok"
    ok.destroy_node()


def test_a_replay_node_with_a_bad_parameter_leaves_no_node(context):
    from rclpy.parameter import Parameter

    from rotor_twin.ros.replay_node import ReplayError, ReplayNode
    with pytest.raises(ReplayError, match="rate: -1 is outside the allowed range") as info:
        ReplayNode(context=context, parameter_overrides=[Parameter("rate", value=-1.0)])
    frames = info.traceback
    node = next(f.frame.f_locals["self"] for f in frames if isinstance(f.frame.f_locals.get("self"), ReplayNode))
    assert destroyed(node)
