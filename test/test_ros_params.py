"""ros/params.py: every node's parameters are declared from its generated table with honest descriptors.

In-process rclpy (its own context and domain): declaring needs a node, not another process.
"""
import pytest
from ros_util import fresh_domain_id


@pytest.fixture
def node():
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain_id())
    nodes = []

    def make(name="params_probe"):
        nodes.append(rclpy.create_node(name, context=ctx))
        return nodes[-1]
    try:
        yield make
    finally:
        for n in nodes:
            n.destroy_node()
        ctx.try_shutdown()


def test_twin_descriptors_state_unit_range_and_start_up_only(node):
    from rotor_twin.ros.params import START_UP_ONLY, declare_twin_parameters
    from rotor_twin.twin.settings import PARAMS
    n = node()
    values = declare_twin_parameters(n)
    assert set(values) == {p.name for p in PARAMS} and values["peaks_rate_hz"] == 10.0
    for p in PARAMS:
        d = n.describe_parameter(p.name)
        assert d.description.startswith(p.description), p.name
        assert d.description.endswith(START_UP_ONLY) == p.read_only, p.name
        assert not d.read_only, p.name          # twin_node refuses a change itself, saying to restart
        if p.read_only and p.kind == "double" and p.lo is not None:
            (r,) = d.floating_point_range
            assert (r.from_value, r.to_value) == (p.lo, p.hi), p.name
    dt = n.describe_parameter("dt_s")
    assert "integration step [s]" in dt.description and "read-only: takes effect at start-up" in dt.description
    live = n.describe_parameter("alarm.hysteresis")
    assert "may change while running" in live.description and "allowed range [0, 0.9]" in live.description


def test_ros_read_only_marks_start_up_parameters_for_rclpy(node):
    from rclpy.parameter import Parameter

    from rotor_twin.ros.params import declare_twin_parameters
    n = node()
    declare_twin_parameters(n, ros_read_only=True)
    assert n.describe_parameter("dt_s").read_only and not n.describe_parameter("alarm.hysteresis").read_only
    (res,) = n.set_parameters([Parameter("dt_s", value=1e-4)])
    assert not res.successful and "read-only" in res.reason
    (ok,) = n.set_parameters([Parameter("alarm.hysteresis", value=0.2)])
    assert ok.successful


def test_controller_parameters_are_read_only_after_start_up(node):
    from rotor_twin.ros.params import declare_checked
    from rotor_twin.twin.controller_loop import PARAMS
    n = node("controller_node")
    values = declare_checked(n, PARAMS, ros_read_only=True)
    assert values == {"model_file": "", "wind_filter_time_constant_s": 5.0, "max_step_s": 0.1}
    d = n.describe_parameter("max_step_s")
    assert d.read_only and "[s]" in d.description and d.floating_point_range[0].from_value == 1e-4
