"""Tests for msg_examples/: every YAML message builds the real ROS 2 message, paper_wind.mcap is right.

The YAML files are checked twice: built into real rclpy messages by rotor_twin.ros.yaml_msg, and
written from the same dicts by the ROS-free BagWriter; rclpy must read both the same.  The bag is
checked against the scenario's definition (rate x duration, the wind at 15 s and 45 s) and against
a fresh run of msg_examples/make_examples.py, so a stale committed file fails.
"""
# ruff: noqa: E402 - the environment must be set before the imports below
import os

os.environ["ROS_PYTHON_CHECK_FIELDS"] = "1"   # before any message module is imported: typos raise

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml

from rotor_twin.replay import BagReader, BagWriter, read_float64_series
from rotor_twin.ros.yaml_msg import MessageFieldError, load_yaml_message, message_from_yaml

EXAMPLES = Path(__file__).resolve().parents[1] / "msg_examples"
CONFIG = EXAMPLES.parent / "config"
YAML_FILES = sorted(EXAMPLES.glob("*.yaml"))
EXPECTED_TYPES = {
    "wind_speed": "std_msgs/msg/Float64", "shaft_speed": "std_msgs/msg/Float64",
    "generator_torque_cmd": "std_msgs/msg/Float64", "pitch_cmd": "std_msgs/msg/Float64",
    "bearing_force": "geometry_msgs/msg/WrenchStamped", "modal_states": "std_msgs/msg/Float64MultiArray",
    "diagnostics": "diagnostic_msgs/msg/DiagnosticArray", "clock": "rosgraph_msgs/msg/Clock",
    "bearing_force_peak": "geometry_msgs/msg/WrenchStamped", "twin_status": "std_msgs/msg/Float64MultiArray",
    "driveline_power": "std_msgs/msg/Float64",
}


def _make_examples():
    spec = importlib.util.spec_from_file_location("make_examples", EXAMPLES / "make_examples.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_expected_example_exists_with_its_type_line():
    assert {p.stem for p in YAML_FILES} == set(EXPECTED_TYPES)
    for path in YAML_FILES:
        assert path.read_text().splitlines()[0] == f"# type: {EXPECTED_TYPES[path.stem]}", path.name


@pytest.mark.parametrize("path", YAML_FILES, ids=lambda p: p.stem)
def test_yaml_builds_the_real_message_and_matches_the_bag_writer(path, tmp_path):
    from rclpy.serialization import deserialize_message, serialize_message
    type_name, msg = load_yaml_message(path)
    cls = type(msg)
    assert f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}" == type_name
    assert deserialize_message(serialize_message(msg), cls) == msg
    with BagWriter(tmp_path / "bag") as bag:   # the same YAML dict through the ROS-free writer
        bag.write("/example", type_name, yaml.safe_load(path.read_text()), log_time_ns=0)
    (raw,) = list(BagReader(tmp_path / "bag").raw_messages())
    assert deserialize_message(raw.data, cls) == msg


def test_rclpy_checks_field_names_in_this_process():
    from std_msgs.msg import Float64
    with pytest.raises(AssertionError, match="dta"):
        Float64(dta=1.0)


def test_example_contents():
    msgs = {p.stem: load_yaml_message(p)[1] for p in YAML_FILES}
    assert msgs["wind_speed"].data == 12.0
    assert msgs["bearing_force"].header.frame_id == "bearing_2"
    layout = msgs["modal_states"].layout
    assert [(d.label, d.size, d.stride) for d in layout.dim] == [("q_qdot", 2, 8), ("mode", 4, 4)]
    assert len(msgs["modal_states"].data) == layout.dim[0].stride
    (status,) = msgs["diagnostics"].status
    assert status.level == b"\x00" and {kv.key: kv.value for kv in status.values}["deadline_misses"] == "0"
    assert (msgs["clock"].clock.sec, msgs["clock"].clock.nanosec) == (45, 250_000_000)


@pytest.mark.parametrize("type_name, data, expected", [
    ("std_msgs/msg/Float64", {"dta": 1.0}, "std_msgs/msg/Float64: unknown field 'dta' (fields: data)"),
    ("std_msgs/msg/Float64", {"data": "12"}, "std_msgs/msg/Float64.data: expected a number (float64), got str '12'"),
    ("std_msgs/msg/Float64", "data: [1", "std_msgs/msg/Float64: not valid YAML"),
    ("std_msgs/msg/Float64", [1.0], "std_msgs/msg/Float64: expected a mapping of fields (data), got list"),
    ("geometry_msgs/msg/WrenchStamped", {"header": {"frame": "b"}},
     "geometry_msgs/msg/WrenchStamped.header: unknown field 'frame' for std_msgs/msg/Header (fields: stamp, frame_id)"),
    ("diagnostic_msgs/msg/DiagnosticArray", {"status": [{"values": [{"key": "n", "value": 0}]}]},
     "DiagnosticArray.status[0].values[0].value: expected a string, got int 0 (quote it in YAML)"),
    ("diagnostic_msgs/msg/DiagnosticArray", {"status": [{"level": 256}]},
     "DiagnosticArray.status[0].level: expected a byte (an integer 0..255), got int 256"),
    ("std_msgs/msg/Float64MultiArray", {"layout": {"dim": [{"size": -1}]}},
     "Float64MultiArray.layout.dim[0].size: -1 is out of range for uint32"),
    ("std_msgs/msg/Float64MultiArray", {"data": 3.0}, "Float64MultiArray.data: expected a list, got float 3.0"),
    ("rosgraph_msgs/msg/Clock", {"clock": {"sec": 1.5}}, "Clock.clock.sec: expected an integer (int32), got float"),
    ("foo_msgs/msg/Bar", {}, "unknown message type 'foo_msgs/msg/Bar': package 'foo_msgs' is not installed"),
    ("std_msgs/msg/Flaot64", {}, "unknown message type 'std_msgs/msg/Flaot64': std_msgs.msg has no message"),
    ("Float64", {}, "not a ROS 2 message type name: 'Float64'"),
])
def test_yaml_errors_name_the_field(type_name, data, expected):
    with pytest.raises(MessageFieldError) as err:
        message_from_yaml(type_name, data)
    assert expected in str(err.value) and "\n" not in str(err.value)


def test_yaml_accepts_ints_for_floats_and_fills_defaults():
    msg = message_from_yaml("geometry_msgs/msg/WrenchStamped", "wrench: {force: {x: 3}}")
    assert msg.wrench.force.x == 3.0 and isinstance(msg.wrench.force.x, float)
    assert msg.header.frame_id == "" and msg.wrench.torque.z == 0.0
    assert message_from_yaml("std_msgs/Float64", None).data == 0.0


def test_yaml_file_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("# type: std_msgs/msg/Float64\ndta: 1.0\n")
    with pytest.raises(MessageFieldError, match=r"bad.yaml: std_msgs/msg/Float64: unknown field 'dta'"):
        load_yaml_message(path)
    path.write_text("data: 1.0\n")
    with pytest.raises(MessageFieldError, match="the first line must be '# type: pkg/msg/Type'"):
        load_yaml_message(path)


# ---------------------------------------------------------------------------- paper_wind.mcap
def test_paper_wind_bag_holds_the_scenario():
    make = _make_examples()
    assert make.N_SAMPLES == make.RATE_HZ * make.DURATION_S + 1 == 10001
    path = EXAMPLES / "paper_wind.mcap"
    assert path.stat().st_size < 1_000_000
    with BagReader(path) as bag:
        assert bag.topics() == {"/wind_speed": "std_msgs/msg/Float64", "/clock": "rosgraph_msgs/msg/Clock",
                                "/shaft_speed": "std_msgs/msg/Float64"}
        assert bag.message_counts() == {"/wind_speed": 10001, "/clock": 10001, "/shaft_speed": 10001}
        assert (bag.start_ns, bag.end_ns) == (0, 100_000_000_000)
        clock = [(m.log_time_ns, m.message.clock.sec * 10**9 + m.message.clock.nanosec) for m in bag.messages("/clock")]
    assert all(log == stamp for log, stamp in clock)
    t_s, wind = read_float64_series(path, "/wind_speed")
    np.testing.assert_array_equal(t_s, np.arange(10001) / 100.0)
    assert wind[t_s == 15.0].tolist() == [10.0] and wind[t_s == 45.0].tolist() == [20.0]
    assert wind[t_s == 30.0].tolist() == [20.0] and wind[t_s == 75.0].tolist() == [10.0]
    assert wind[0] == 0.0 and np.all(wind[t_s >= 90.0] == 0.0) and wind.max() == 20.0


def test_rosbags_reads_every_message_of_paper_wind_as_the_summary_counts():
    """Issue 7: rosbags once read zero messages from this file (written without message indexes)."""
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader
    path = EXAMPLES / "paper_wind.mcap"
    with open(path, "rb") as f:
        stats = make_reader(f).get_summary().statistics
    with Reader(path) as bag:
        per_topic = {}
        for conn, _, _ in bag.messages():
            per_topic[conn.topic] = per_topic.get(conn.topic, 0) + 1
        channels = {c.topic: c.id for c in bag.connections}
    assert sum(per_topic.values()) == stats.message_count == 30003
    assert per_topic == {topic: stats.channel_message_counts[cid] for topic, cid in channels.items()}


def test_paper_wind_bag_is_what_make_examples_writes(tmp_path):
    make = _make_examples()
    assert make.main(["--out", str(tmp_path)]) == 0
    with BagReader(EXAMPLES / "paper_wind.mcap") as old, BagReader(tmp_path / "paper_wind.mcap") as new:
        assert old.topics() == new.topics()
        exact = ["/clock", "/wind_speed"]
        assert list(old.raw_messages(exact)) == list(new.raw_messages(exact))
        # the simulated speed may differ in the last bits with another libm or without numba
        (t_old, w_old), (t_new, w_new) = old.float64_series("/shaft_speed"), new.float64_series("/shaft_speed")
    np.testing.assert_array_equal(t_old, t_new)
    np.testing.assert_allclose(w_old, w_new, rtol=1e-9, atol=1e-12)


def test_paper_wind_shaft_speed_is_the_driveline_run():
    """/shaft_speed peaks where a fresh driveline run of the default model peaks."""
    from rotor_twin.config import load_model
    from rotor_twin.driveline import load_wind_scenario, simulate_driveline
    _, wind = load_wind_scenario(CONFIG / "scenarios" / "paper_ramp.yaml")
    run = simulate_driveline(load_model(CONFIG / "turbine_10mw.yaml"), wind, 1e-3, 100.0)
    t_s, omega = read_float64_series(EXAMPLES / "paper_wind.mcap", "/shaft_speed")
    k_run, k_bag = int(np.argmax(run.omega_rad_s)), int(np.argmax(omega))
    # 100 Hz samples of a smooth peak: within 1e-5 of the 1 kHz run's maximum, and 10 ms of its time
    assert omega[k_bag] <= run.omega_rad_s[k_run] + 1e-12
    assert omega[k_bag] == pytest.approx(run.omega_rad_s[k_run], rel=1e-5)
    assert abs(t_s[k_bag] - run.t_s[k_run]) <= 0.01
    np.testing.assert_allclose(omega, run.omega_rad_s[::10], rtol=1e-9, atol=1e-12)
    assert omega[0] == 0.0 and np.all(omega >= 0.0)


def test_shaft_speed_hook_adds_a_topic(tmp_path):
    make = _make_examples()
    count = make.make_paper_wind(tmp_path / "w.mcap", shaft_speed=lambda t_s: 0.9 * np.ones_like(t_s))
    assert count == 3 * 10001
    t_s, omega = read_float64_series(tmp_path / "w.mcap", "/shaft_speed")
    assert t_s.size == 10001 and np.all(omega == 0.9)
