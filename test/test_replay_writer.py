"""Tests for rotor_twin.replay.writer and .types: rosbag2 bags written without ROS.

Compatibility is checked against real ROS 2 (the Kilted wheels that the test set-up installs) and
third-party readers: the schema texts carry the packages' own .msg fields, mcap_ros2 decodes CDR
bytes that rclpy serialised, rclpy deserialises the CDR bytes our writer stored, and ``rosbags``
and the official ``mcap`` reader read every message with the rosbag2 metadata (metadata.yaml, the
``rosbag2`` metadata record, QoS profiles, indexes, statistics).  Durability is checked by SIGKILL-ing a
writer process in the middle of a 1 kHz stream.
"""
import array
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

from rotor_twin.replay import BagError, BagReader, BagWriter, types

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


_EXAMPLE_TYPES = sorted([types.FLOAT64, types.FLOAT64_MULTI_ARRAY, types.WRENCH_STAMPED,
                         types.DIAGNOSTIC_ARRAY, types.CLOCK])   # a constant: no msg import at collection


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
        types.FLOAT64: Float64(data=-3.25),
        types.FLOAT64_MULTI_ARRAY: Float64MultiArray(layout=layout, data=[1e-5, -2e-5, 3.5, 0.0, 1.0, -1.0]),
        types.WRENCH_STAMPED: WrenchStamped(header=header, wrench=Wrench(force=Vector3(x=1.5e4, y=-3.2e5, z=0.0),
                                                                           torque=Vector3(x=0.0, y=2.0, z=-7.0))),
        types.DIAGNOSTIC_ARRAY: DiagnosticArray(header=header, status=[status]),
        types.CLOCK: Clock(clock=Time(sec=-2, nanosec=999_999_999)),
    }


# ------------------------------------------------------------------------- schema texts
@pytest.mark.parametrize("type_name", sorted([types.FLOAT64, types.WRENCH_STAMPED, types.DIAGNOSTIC_ARRAY]))
def test_schema_texts_hold_the_installed_msg_fields(type_name):
    """The rosbags typestore's texts (no comments) have the fields of the installed .msg files, in order."""
    def fields(text):
        lines = [ln.split("#")[0].split() for ln in text.split("=" * 80)[0].splitlines()]
        return [ln[1] for ln in lines if len(ln) >= 2 and "=" not in ln[1] and "=" not in ln[2:3]]
    assert fields(types.schema_text(type_name)) == fields(_installed_msg(type_name))


def test_schema_text_lists_each_dependency_once_and_rejects_unknown_types():
    text = types.schema_text(types.WRENCH_STAMPED)
    assert text.count("MSG: geometry_msgs/Vector3") == 1 and "MSG: builtin_interfaces/Time" in text
    with pytest.raises(ValueError, match="no message definition for 'my_msgs/msg/Thing'"):
        types.schema_text("my_msgs/msg/Thing")
    with pytest.raises(ValueError, match="not a ROS 2 message type name"):
        types.normalize_type_name("Float64")
    assert types.normalize_type_name("std_msgs/Float64") == types.FLOAT64


@pytest.mark.parametrize("type_name", _EXAMPLE_TYPES)
def test_mcap_ros2_decodes_rclpy_cdr_with_our_schema_texts(type_name):
    from rclpy.serialization import serialize_message
    msg = _ros_examples()[type_name]
    schema = Schema(id=1, name=type_name, encoding="ros2msg", data=types.schema_text(type_name).encode())
    decoded = DecoderFactory().decoder_for("cdr", schema)(serialize_message(msg))
    assert _plain(decoded) == _plain(msg)


# ------------------------------------------------------------------------- writer output
@pytest.mark.parametrize("type_name", _EXAMPLE_TYPES)
def test_rclpy_deserializes_what_the_writer_stored(type_name, tmp_path):
    from rclpy.serialization import deserialize_message
    msg = _ros_examples()[type_name]
    with BagWriter(tmp_path / "bag") as bag:
        bag.write("/topic", type_name, _plain(msg), log_time_ns=5)   # written from plain dicts
    with BagReader(tmp_path / "bag") as bag:
        (raw,) = list(bag.raw_messages())
    assert raw.log_time_ns == 5
    assert _plain(deserialize_message(raw.data, type(msg))) == _plain(msg)


def test_bag_directory_is_what_ros2_bag_record_writes(tmp_path):
    """metadata.yaml, the rosbag2 metadata record, QoS in the channel metadata, indexes and statistics."""
    import yaml
    from rosbags.rosbag2 import Reader
    path = tmp_path / "run"
    with BagWriter(path) as bag:
        bag.add_topic("/bearing_force", types.WRENCH_STAMPED, {"reliability": "best_effort", "depth": 5})
        bag.write("/wind_speed", "std_msgs/Float64", {"data": 1.0}, log_time_ns=10, publish_time_ns=7)
        bag.write("/bearing_force", types.WRENCH_STAMPED, {"header": {"frame_id": "bearing_2"}}, log_time_ns=20)
        bag.write("/wind_speed", types.FLOAT64, {"data": 2.0}, log_time_ns=30)
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert (info["version"], info["storage_identifier"], info["message_count"]) == (9, "mcap", 3)
    assert info["starting_time"]["nanoseconds_since_epoch"] == 10 and info["duration"]["nanoseconds"] == 20
    assert info["relative_file_paths"] == ["run_0.mcap"]
    with open(path / "run_0.mcap", "rb") as f:
        reader = make_reader(f)      # mcap's own reader, as an independent check
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == 3 and summary.chunk_indexes
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)       # message indexes written
        (meta,) = list(reader.iter_metadata())
        assert meta.name == "rosbag2" and yaml.safe_load(meta.metadata["serialized_metadata"]) == info
        qos = {ch.topic: yaml.safe_load(ch.metadata["offered_qos_profiles"])[0] for ch in summary.channels.values()}
        messages = [m for _, _, m in reader.iter_messages()]
    assert qos["/bearing_force"]["reliability"] == "best_effort" and qos["/bearing_force"]["depth"] == 5
    assert qos["/wind_speed"]["reliability"] == "reliable"
    assert [(m.log_time, m.publish_time, m.sequence) for m in messages] == [(10, 7, 1), (20, 20, 1), (30, 30, 2)]
    with Reader(path) as bag:    # rosbags: the metadata, the QoS and every message
        assert bag.message_count == 3 and len(list(bag.messages())) == 3
        by_topic = {c.topic: c for c in bag.connections}
        assert by_topic["/bearing_force"].ext.offered_qos_profiles[0].depth == 5
    with pytest.raises(BagError, match="exists and is not an empty directory"):
        BagWriter(path)


def test_writer_accepts_numpy(tmp_path):
    with BagWriter(tmp_path / "b.mcap") as bag:
        bag.write("/modal_states", types.FLOAT64_MULTI_ARRAY,
                  {"layout": {"dim": ({"label": "q", "size": np.uint32(3), "stride": 3},)},
                   "data": np.array([1.0, 2.0, 3.0])}, log_time_ns=np.int64(1))
        bag.write("/wind_speed", types.FLOAT64, {"data": np.float64(4.0)}, log_time_ns=2)
    with BagReader(tmp_path / "b.mcap") as bag:
        (first, second) = list(bag.messages())
    assert list(first.message.data) == [1.0, 2.0, 3.0] and first.message.layout.dim[0].label == "q"
    assert second.message.data == 4.0


def test_writer_errors_name_the_problem(tmp_path):
    bag = BagWriter(tmp_path / "e")
    with pytest.raises(ValueError, match=r"/wind_speed: unknown field 'dta' for std_msgs/msg/Float64 \(fields: data\)"):
        bag.write("/wind_speed", types.FLOAT64, {"dta": 1.0}, log_time_ns=0)
    with pytest.raises(ValueError, match=r"/d.status\[0\]: unknown field 'lvl' for diagnostic_msgs/msg/Diag"):
        bag.write("/d", types.DIAGNOSTIC_ARRAY, {"status": [{"lvl": 1}]}, log_time_ns=0)
    with pytest.raises(ValueError, match="cannot encode the message as std_msgs/msg/Float64"):
        bag.write("/wind_speed", types.FLOAT64, {"data": "fast"}, log_time_ns=0)
    bag.write("/wind_speed", types.FLOAT64, {"data": 1.0}, log_time_ns=0)
    with pytest.raises(ValueError, match="was first written as std_msgs/msg/Float64, not rosgraph_msgs/msg/Clock"):
        bag.write("/wind_speed", types.CLOCK, {}, log_time_ns=1)
    bag.close()
    bag.close()   # twice is fine
    with pytest.raises(BagError, match="is closed"):
        bag.write("/wind_speed", types.FLOAT64, {"data": 1.0}, log_time_ns=2)
    with pytest.raises(BagError, match="cannot create bag .*no_such_dir"):
        BagWriter(tmp_path / "no_such_dir" / "x.mcap")
    with pytest.raises(ValueError, match="compression must be one of"):
        BagWriter(tmp_path / "c", compression="gzip")


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_compressions_round_trip(compression, tmp_path):
    with BagWriter(tmp_path / "c.mcap", compression=compression, chunk_size=1024) as bag:
        for i in range(500):
            bag.write("/wind_speed", types.FLOAT64, {"data": float(i)}, log_time_ns=i)
    with BagReader(tmp_path / "c.mcap") as bag:
        assert list(bag.float64_series("/wind_speed")[1]) == [float(i) for i in range(500)]


def test_timed_flush_puts_data_on_disk_before_close(tmp_path):
    path = tmp_path / "open.mcap"
    bag = BagWriter(path, flush_period_s=0.2)
    try:
        bag.write("/wind_speed", types.FLOAT64, {"data": 1.0}, log_time_ns=0)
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
    assert BagReader(tmp_path / "open.mcap").message_count == 1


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
    assert "is truncated" in BagReader(path, recover=True).recovery_note
    with BagReader(path, recover=True) as bag:
        assert bag.truncated
        log_time_ns, values = bag.float64_series("/wind_speed")
    assert values.size > 1500
    assert np.array_equal(values, np.arange(values.size, dtype=float)), "recovered messages must have no gaps"
    lost_s = (kill_ns - log_time_ns[-1]) * 1e-9
    print(f"\nSIGKILL durability: {values.size} messages recovered, last {lost_s:.3f} s before the kill lost")
    assert lost_s <= 1.0
