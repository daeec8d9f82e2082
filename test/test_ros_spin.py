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


@pytest.mark.parametrize("override, message", [
    (("rate", -1.0), "rate: -1 is outside the allowed range"),                        # a bad value
    (("topics", ["/clock"]), "topics: /clock is published from the bag's log time"),   # a bad combination
])
def test_a_replay_node_that_fails_to_build_is_destroyed(context, override, message):
    from rclpy.parameter import Parameter

    from rotor_twin.ros.replay_node import ReplayError, ReplayNode
    with pytest.raises(ReplayError, match=message) as info:
        ReplayNode(context=context, parameter_overrides=[Parameter(override[0], value=override[1])])
    node = next(f.frame.f_locals["self"] for f in info.traceback
                if isinstance(f.frame.f_locals.get("self"), ReplayNode))
    assert destroyed(node)
