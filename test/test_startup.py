"""Issue 18: a node refuses bad start-up input before it joins DDS (no participant is ever created).

Three things are checked against real rclpy and real processes:

* the premise: rmw_fastrtps creates the participant with the first node, not in ``rclpy.init``
  (seen through Fast DDS's shared-memory port files, :class:`startup_storm.ShmWatch`);
* :func:`rotor_twin.ros.startup.start_overrides` gives exactly the overrides (and the name) rclpy
  gives a real node, for ``-p`` values, parameter files with wildcard and node sections, and remaps;
* a storm of bad start-ups, 8 at once, mixed nodes: every one a single line and exit 2, none hung
  or crashed, and no port file of their domain created or opened, while the control participant
  started on the same domain is seen (``tools/startup_storm.py``).
"""
import gc
import math
import subprocess
import sys
from pathlib import Path

import pytest
from ros_util import fresh_domain_id, ros_env

from rotor_twin.ros.startup import start_overrides

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import startup_storm  # noqa: E402

PARAMS_FILE = """\
/**:
  ros__parameters:
    dt_s: 0.001
    alarm:
      warn_force_n: [1.0, 2.0]
/twin_node:
  ros__parameters:
    dt_s: 0.002
    mode: plant
/ns1/*:
  ros__parameters:
    dof: 12
/other:
  ros__parameters:
    dof: 99
twin_node:
  ros__parameters:
    names: [a, b]
    flags: [true, false]
    ints: [1, 2]
"""


def _args(f):
    return [
        ["prog", "--ros-args", "-p", "dt_s:=1e6", "-p", "dof:=abc", "-p", "x:=nan", "-p", "y:=[1,2]", "-p", "z:=yes",
         "-p", "s:='1'", "-p", "e:=[]"],
        ["prog", "--ros-args", "--params-file", f],
        ["prog", "--ros-args", "--params-file", f, "-p", "dt_s:=0.5", "-r", "__ns:=/ns1"],
        ["prog", "--ros-args", "--params-file", f, "-r", "__node:=other"],
        ["prog", "--ros-args", "--params-file", f, "-r", "twin_node:__node:=other", "-r", "foo:__ns:=/ns1"],
        ["prog", "--ros-args", "-r", "twin_node:__ns:=/ns1", "--params-file", f, "-p", "dof:=5"],
        ["prog", "--ros-args", "-p", "dof:=5", "--params-file", f],
        ["prog", "--ros-args", "-p", "twin_node:dof:=5", "-p", "other:dof:=6"],
        ["prog", "unrelated", "--ros-args", "-p", "dof:=7", "--", "more"],
        ["prog"],
    ]


def _same(a, b):
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


@pytest.mark.parametrize("namespace", ["", "/turbine_01"])
def test_start_overrides_are_what_rclpy_gives_the_node(tmp_path, namespace):
    import rclpy
    from rclpy.node import Node

    f = tmp_path / "p.yaml"
    f.write_text(PARAMS_FILE)
    domain = fresh_domain_id()
    for argv in _args(str(f)):
        ctx = rclpy.Context()
        rclpy.init(args=argv, context=ctx, domain_id=domain)
        try:
            node = Node("twin_node", namespace=namespace, context=ctx)
            want = {k: list(p.value) if isinstance(p.value, (list, tuple)) else p.value
                    for k, p in node._parameter_overrides.items()}
            got = start_overrides(argv, "twin_node", namespace)
            assert (got.name, got.fqn) == (node.get_name(), node.get_fully_qualified_name()), argv
            assert got.overrides.keys() == want.keys(), (argv, got.overrides, want)
            assert all(_same(got.overrides[k], want[k]) for k in want), (argv, got.overrides, want)
            node.destroy_node()
        finally:
            ctx.try_shutdown()
    assert start_overrides(_args(str(f))[0], "twin_node").overrides["dt_s"] == 1e6      # rcl's typing, not YAML 1.1's


NODE_CASES = [
    ("twin_node", ["-p", "dt_s:=1"]), ("twin_node", ["-p", "publsh_rate_hz:=50.0"]),
    ("twin_node", ["-p", "record_file:=/nonexistent_dir_rotor_twin/rec.mcap"]), ("twin_node", ["-p", "dof:=300"]),
    ("twin_node", ["-p", "model_file:=/nonexistent_model.yaml"]), ("twin_node", ["-r", "__node:=t7", "-p", "x:=1"]),
    ("controller_node", ["-p", "max_step_s:=0.0"]), ("controller_node", ["-p", "model_file:=/nonexistent.yaml"]),
    ("replay_node", ["-p", "bag:=/nonexistent.mcap"]), ("replay_node", ["-p", "rate:=2"]),
    ("replay_node", ["-p", "topics:=[/clock]"]),
]


def _nodes():
    from rotor_twin.ros import controller_node, replay_node, twin_node
    return {"twin_node": (twin_node.check_start, twin_node.TwinNode),
            "controller_node": (controller_node.check_start, controller_node.ControllerNode),
            "replay_node": (replay_node.check_start, replay_node.ReplayNode)}


def _refusal(fn, *args, **kwargs):
    try:
        fn(*args, **kwargs)
    except Exception as exc:      # the message is what is compared
        return str(exc)
    return None


def test_the_check_before_joining_dds_is_the_nodes_own(tmp_path):
    """The same line whether main refuses the overrides before the node exists or the node's constructor does."""
    import rclpy
    domain = fresh_domain_id()
    for node, args in NODE_CASES:
        check, cls = _nodes()[node]
        argv = ["prog", "--ros-args", *args]
        before = _refusal(check, argv)
        ctx = rclpy.Context()
        rclpy.init(args=argv, context=ctx, domain_id=domain)
        try:
            inside = _refusal(cls, context=ctx)
            gc.collect()                  # the half-built node goes while its context is alive
        finally:
            ctx.try_shutdown()
        assert before is not None and before == inside, (node, args, before, inside)


def test_unparsable_ros_arguments_are_refused():
    with pytest.raises(ValueError, match="cannot parse the ROS arguments"):
        start_overrides(["prog", "--ros-args", "-p", "dt_s"], "twin_node")


def test_rclpy_init_creates_no_participant_the_first_node_does():
    import rclpy
    domain = fresh_domain_id()
    with startup_storm.ShmWatch(domain) as watch:
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            watch.drain()                                # inotify queued every event before this
            after_init = list(watch.events)
            node = rclpy.create_node("premise", context=ctx)
            watch.drain()
            after_node = len(watch.events)
            node.destroy_node()
        finally:
            ctx.try_shutdown()
    assert not watch.overflow
    assert after_init == [] and after_node >= 1, (after_init, watch.events)


def test_a_farm_refuses_a_bad_section_of_one_turbine_before_joining_dds(tmp_path):
    f = tmp_path / "farm.yaml"
    f.write_text("/**:\n  ros__parameters:\n    dt_s: 0.001\n/turbine_02/twin_node:\n  ros__parameters:\n"
                 "    publish_rate_hz: 5000.0\n")
    domain = fresh_domain_id()
    with startup_storm.ShmWatch(domain) as watch:
        r = subprocess.run([sys.executable, "-m", "rotor_twin.entry", "twin_farm", "--count", "3", "--ros-args",
                            "--params-file", str(f)], capture_output=True, text=True, timeout=120,
                           env=ros_env(domain))
    assert r.returncode == 2, r.stderr
    assert r.stderr.splitlines() == ["twin_farm: error: publish_rate_hz: 5000 is outside the allowed range "
                                     "[1, 1000] Hz"], r.stderr
    assert watch.events == [] and not watch.overflow


def test_a_storm_of_bad_start_ups_is_one_line_each_and_creates_no_participant():
    r = startup_storm.storm(count=16, parallel=8, domain=fresh_domain_id())
    assert r["bad"] == [], r["bad"]
    assert (r["one_line_errors"], r["exit_2"], r["hangs"], r["crashes"]) == (16, 16, 0, 0), r
    assert all(r["nodes"][n] > 0 for n in ("twin_node", "replay_node", "controller_node")), r["nodes"]
    assert r["control_events"] >= 1, r                  # the watch sees a participant on that domain
    assert not r["watch_overflow"], r
    assert r["participants"] == 0 and r["port_file_events"] == 0, r
