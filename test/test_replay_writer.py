"""Tests for rotor_twin.replay.writer and .schemas: rosbag2-compatible MCAP written without ROS.

Compatibility is checked against real ROS 2 (the Kilted wheels that the test set-up installs): the
schema texts are the packages' own .msg files, mcap_ros2 decodes CDR bytes that rclpy serialised,
and rclpy deserialises the CDR bytes our writer stored.  Durability is checked by SIGKILL-ing a
writer process in the middle of a 1 kHz stream.
"""
import array
import io
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from rotor_twin.replay import BagError, BagReader, BagWriter, schemas

REPO = Path(__file__).resolve().parents[1]


def _share_dirs():
    """Where installed ROS packages keep share/<pkg>/msg: AMENT_PREFIX_PATH entries, then this venv."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    return [Path(p) / "share" for p in prefixes]


def _installed_msg(type_name):
    pkg, _, name = type_name.split("/")
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise AssertionError(f"{type_name}.msg not found under {_share_dirs()} - are the ROS wheels installed?")


def _plain(value):
    """A decoded (SimpleNamespace) or rclpy message as nested dicts/lists, for comparisons."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: _plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if hasattr(value, "__slots__") and not isinstance(value, (bytes, str)):
        return {name: _plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, bytes) and len(value) == 1:   # rclpy 'byte' fields
        return value[0]
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        return [_plain(v) for v in value]
    return value


_EXAMPLE_TYPES = sorted([schemas.FLOAT64, schemas.FLOAT64_MULTI_ARRAY, schemas.WRENCH_STAMPED,
                         schemas.DIAGNOSTIC_ARRAY, schemas.CLOCK])   # a constant: no msg import at collection


def _ros_examples():
    """One real rclpy message of each recorded type, with non-default values everywhere."""
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout

    header = Header(stamp=Time(sec=12, nanosec=345_000_000), frame_id="bearing_2")
    layout = MultiArrayLayout(dim=[MultiArrayDimension(label="q_qdot", size=2, stride=6),
                                   MultiArrayDimension(label="mode", size=3, stride=3)], data_offset=0)
    status = DiagnosticStatus(level=DiagnosticStatus.WARN, name="rotor_twin: loop", message="late",
                              hardware_id="twin", values=[KeyValue(key="step_us", value="41.5"),
                                                          KeyValue(key="overruns", value="2")])
    return {
        schemas.FLOAT64: Float64(data=-3.25),
        schemas.FLOAT64_MULTI_ARRAY: Float64MultiArray(layout=layout, data=[1e-5, -2e-5, 3.5, 0.0, 1.0, -1.0]),
        schemas.WRENCH_STAMPED: WrenchStamped(header=header, wrench=Wrench(force=Vector3(x=1.5e4, y=-3.2e5, z=0.0),
                                                                           torque=Vector3(x=0.0, y=2.0, z=-7.0))),
        schemas.DIAGNOSTIC_ARRAY: DiagnosticArray(header=header, status=[status]),
        schemas.CLOCK: Clock(clock=Time(sec=-2, nanosec=999_999_999)),
    }


# ------------------------------------------------------------------------- schema texts
@pytest.mark.parametrize("type_name", sorted(schemas.MSG_DEFINITIONS))
def test_schema_texts_are_the_installed_msg_files(type_name):
    assert schemas.MSG_DEFINITIONS[type_name] == _installed_msg(type_name)


def test_schema_text_follows_rosbag2_layout():
    text = schemas.schema_text(schemas.WRENCH_STAMPED)
    assert text.startswith(schemas.WRENCH_STAMPED_MSG)
    sections = text.split("\n" + "=" * 80 + "\n")
    # rosbag2: dependencies sorted by name, depth first, each once
    assert [s.splitlines()[0] for s in sections[1:]] == [
        "MSG: geometry_msgs/Wrench", "MSG: geometry_msgs/Vector3",
        "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert sections[2] == "MSG: geometry_msgs/Vector3\n" + schemas.VECTOR3_MSG   # Vector3 only once
    assert schemas.schema_text(schemas.FLOAT64) == schemas.FLOAT64_MSG
    assert schemas.schema_text("std_msgs/Float64MultiArray").count("MSG: ") == 2


def test_schema_helpers_reject_unknown_types():
    with pytest.raises(ValueError, match="no built-in schema for 'sensor_msgs/msg/Imu'"):
        schemas.schema_text("sensor_msgs/msg/Imu")
    with pytest.raises(ValueError, match="not a ROS 2 message type name"):
        schemas.normalize_type_name("Float64")
    assert schemas.normalize_type_name("std_msgs/Float64") == schemas.FLOAT64
    assert [f.name for f in schemas.message_fields(schemas.DIAGNOSTIC_STATUS)] == [
        "level", "name", "message", "hardware_id", "values"]   # constants OK/WARN/... are skipped


@pytest.mark.parametrize("type_name", _EXAMPLE_TYPES)
def test_mcap_ros2_decodes_rclpy_cdr_with_our_schema_texts(type_name):
    from rclpy.serialization import serialize_message
    msg = _ros_examples()[type_name]
    schema = Schema(id=1, name=type_name, encoding="ros2msg", data=schemas.schema_text(type_name).encode())
    decoded = DecoderFactory().decoder_for("cdr", schema)(serialize_message(msg))
    assert _plain(decoded) == _plain(msg)


# ------------------------------------------------------------------------- writer output
@pytest.mark.parametrize("type_name", _EXAMPLE_TYPES)
def test_rclpy_deserializes_what_the_writer_stored(type_name):
    from rclpy.serialization import deserialize_message
    msg = _ros_examples()[type_name]
    buf = io.BytesIO()
    with BagWriter(buf) as bag:
        bag.write("/topic", type_name, _plain(msg), log_time_ns=5)   # written from plain dicts
    with BagReader(buf) as bag:
        (raw,) = list(bag.raw_messages())
    assert raw.log_time_ns == 5
    assert _plain(deserialize_message(raw.data, type(msg))) == _plain(msg)


def test_rclpy_reads_float64_from_a_bag_file(tmp_path):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64
    path = tmp_path / "f.mcap"
    with BagWriter(path) as bag:
        for i in range(5):
            bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 2.5 * i}, log_time_ns=i * 10_000_000)
    with BagReader(path) as bag:
        values = [deserialize_message(r.data, Float64).data for r in bag.raw_messages("/wind_speed")]
    assert values == [0.0, 2.5, 5.0, 7.5, 10.0]


def test_file_uses_rosbag2_conventions():
    buf = io.BytesIO()
    with BagWriter(buf) as bag:
        bag.write("/wind_speed", "std_msgs/Float64", {"data": 1.0}, log_time_ns=10, publish_time_ns=7)
        bag.write("/bearing_force", schemas.WRENCH_STAMPED, {"header": {"frame_id": "bearing_2"}}, log_time_ns=20)
        bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 2.0}, log_time_ns=30)
    buf.seek(0)
    reader = make_reader(buf)   # mcap's own reader, as an independent check
    assert reader.get_header().profile == "ros2"
    summary = reader.get_summary()
    assert {ch.topic: ch.message_encoding for ch in summary.channels.values()} == {
        "/wind_speed": "cdr", "/bearing_force": "cdr"}
    assert {s.name: (s.encoding, s.data.decode()) for s in summary.schemas.values()} == {
        name: ("ros2msg", schemas.schema_text(name)) for name in (schemas.FLOAT64, schemas.WRENCH_STAMPED)}
    messages = [m for _, _, m in reader.iter_messages()]
    assert [(m.log_time, m.publish_time, m.sequence) for m in messages] == [(10, 7, 1), (20, 20, 1), (30, 30, 2)]


def test_writer_accepts_numpy_and_message_objects():
    buf = io.BytesIO()
    with BagWriter(buf) as bag:
        bag.write("/modal_states", schemas.FLOAT64_MULTI_ARRAY,
                  {"layout": {"dim": ({"label": "q", "size": np.uint32(3), "stride": 3},)},
                   "data": np.array([1.0, 2.0, 3.0])}, log_time_ns=np.int64(1))
        bag.write("/wind_speed", schemas.FLOAT64, {"data": np.float64(4.0)}, log_time_ns=2)
    with BagReader(buf) as bag:
        (first, second) = list(bag.messages())
        assert list(first.message.data) == [1.0, 2.0, 3.0] and first.message.layout.dim[0].label == "q"
        out = io.BytesIO()
        with BagWriter(out) as copy:   # decoded messages can be written back as they are
            copy.write(first.topic, schemas.FLOAT64_MULTI_ARRAY, first.message, first.log_time_ns)
    assert _plain(next(BagReader(out).messages()).message) == _plain(first.message)
    assert second.message.data == 4.0


def test_writer_errors_name_the_problem(tmp_path):
    bag = BagWriter(io.BytesIO())
    with pytest.raises(ValueError, match=r"/wind_speed: unknown field 'dta' for std_msgs/msg/Float64 \(fields: data\)"):
        bag.write("/wind_speed", schemas.FLOAT64, {"dta": 1.0}, log_time_ns=0)
    with pytest.raises(ValueError, match=r"/d.status\[0\]: unknown field 'lvl' for diagnostic_msgs/msg/Diag"):
        bag.write("/d", schemas.DIAGNOSTIC_ARRAY, {"status": [{"lvl": 1}]}, log_time_ns=0)
    with pytest.raises(ValueError, match="no built-in schema for 'sensor_msgs/msg/Imu'"):
        bag.write("/imu", "sensor_msgs/msg/Imu", {}, log_time_ns=0)
    with pytest.raises(ValueError, match="cannot encode the message as std_msgs/msg/Float64"):
        bag.write("/wind_speed", schemas.FLOAT64, {"data": "fast"}, log_time_ns=0)
    bag.write("/wind_speed", schemas.FLOAT64, {"data": 1.0}, log_time_ns=0)
    with pytest.raises(ValueError, match="was first written as std_msgs/msg/Float64, not rosgraph_msgs/msg/Clock"):
        bag.write("/wind_speed", schemas.CLOCK, {}, log_time_ns=1)
    bag.close()
    bag.close()   # twice is fine
    with pytest.raises(BagError, match="is closed"):
        bag.write("/wind_speed", schemas.FLOAT64, {"data": 1.0}, log_time_ns=2)
    with pytest.raises(BagError, match="cannot create bag .*no_such_dir"):
        BagWriter(tmp_path / "no_such_dir" / "x.mcap")
    with pytest.raises(ValueError, match="compression must be one of"):
        BagWriter(io.BytesIO(), compression="gzip")


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_compressions_and_no_message_index_round_trip(compression):
    buf = io.BytesIO()
    with BagWriter(buf, compression=compression, message_index=False, chunk_size=1024) as bag:
        for i in range(500):
            bag.write("/wind_speed", schemas.FLOAT64, {"data": float(i)}, log_time_ns=i)
    with BagReader(buf) as bag:
        assert list(bag.float64_series("/wind_speed")[1]) == [float(i) for i in range(500)]


def test_timed_flush_puts_data_on_disk_before_close(tmp_path):
    path = tmp_path / "open.mcap"
    bag = BagWriter(path, flush_period_s=0.2)
    try:
        bag.write("/wind_speed", schemas.FLOAT64, {"data": 1.0}, log_time_ns=0)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:   # the flush thread runs every 0.1 s
            time.sleep(0.05)
            try:
                recovered = BagReader(path, recover=True)
            except BagError:
                continue
            if recovered.message_count == 1:
                break
        assert recovered.truncated and recovered.message_count == 1
        assert "recovered 1 messages" in recovered.recovery_note
    finally:
        bag.close()
    assert not BagReader(path).truncated


_CHILD = textwrap.dedent("""
    import sys, time
    from rotor_twin.replay import BagWriter
    bag = BagWriter(sys.argv[1])            # defaults: flush_period_s=1.0
    start_ns, t0, i = time.time_ns(), time.monotonic(), 0
    print("ready", flush=True)
    while True:                             # 1 kHz in log time, paced in real time
        delay = t0 + i * 1e-3 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": float(i)}, log_time_ns=start_ns + i * 1_000_000)
        i += 1
""")


def test_sigkill_loses_at_most_the_last_flush_period(tmp_path):
    """Durability: kill -9 a 1 kHz writer after ~3 s; everything older than 1 s must be readable."""
    path = tmp_path / "killed.mcap"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(path)], stdout=subprocess.PIPE, env=env, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        time.sleep(3.0)
        kill_ns = time.time_ns()
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.wait()
    with pytest.raises(BagError, match="is truncated .* - open it with recover=True"):
        BagReader(path)
    with BagReader(path, recover=True) as bag:
        assert bag.truncated
        log_time_ns, values = bag.float64_series("/wind_speed")
    assert values.size > 1500
    assert np.array_equal(values, np.arange(values.size, dtype=float)), "recovered messages must have no gaps"
    lost_s = (kill_ns - log_time_ns[-1]) * 1e-9
    print(f"\nSIGKILL durability: {values.size} messages recovered, last {lost_s:.3f} s before the kill lost")
    assert lost_s <= 1.0
