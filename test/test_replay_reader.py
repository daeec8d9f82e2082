"""Tests for rotor_twin.replay.reader: round trips (in memory and on disk) and one-line BagErrors.

Round trips follow foxglove/mcap's python tests: write to an ``io.BytesIO`` and read it back.
Damaged files are made by cutting or overwriting bytes of a good bag at known places.
"""
import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
from mcap_ros2.writer import Writer as McapRos2Writer

from rotor_twin.replay import BagError, BagReader, BagWriter, read_float64_series, schemas

HEADER = {"stamp": {"sec": 12, "nanosec": 500_000_000}, "frame_id": "bearing_2"}
EXAMPLES = {   # topic -> (type, message as written)
    "/wind_speed": (schemas.FLOAT64, {"data": 12.0}),
    "/modal_states": (schemas.FLOAT64_MULTI_ARRAY, {
        "layout": {"dim": [{"label": "q_qdot", "size": 2, "stride": 4}, {"label": "mode", "size": 2, "stride": 2}],
                   "data_offset": 0},
        "data": [1e-5, -2e-5, 3e-4, -4e-4]}),
    "/bearing_force": (schemas.WRENCH_STAMPED, {
        "header": HEADER,
        "wrench": {"force": {"x": 1.5e4, "y": -3.2e5, "z": 0.0}, "torque": {"x": 0.0, "y": 0.0, "z": 1.0}}}),
    "/diagnostics": (schemas.DIAGNOSTIC_ARRAY, {
        "header": HEADER, "status": [{"level": 1, "name": "rotor_twin: loop", "message": "late", "hardware_id": "twin",
                                      "values": [{"key": "step_us", "value": "41.5"}]}]}),
    "/clock": (schemas.CLOCK, {"clock": {"sec": 12, "nanosec": 500_000_000}}),
}


def _as_dict(msg):
    """A decoded message as nested dicts/lists."""
    if hasattr(msg, "__slots__") and not isinstance(msg, (str, bytes)):
        return {name: _as_dict(getattr(msg, name)) for name in msg.__slots__}
    if isinstance(msg, list):
        return [_as_dict(v) for v in msg]
    return msg


def _wind_bag(target, n=1000, **kwargs):
    """/wind_speed = i (i = 0..n-1) and /clock at 100 Hz starting at 1 s; returns target."""
    with BagWriter(target, **kwargs) as bag:
        for i in range(n):
            t_ns = 1_000_000_000 + i * 10_000_000
            bag.write("/wind_speed", schemas.FLOAT64, {"data": float(i)}, log_time_ns=t_ns)
            bag.write("/clock", schemas.CLOCK, {"clock": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}}, t_ns)
    return target


def _one_line(excinfo):
    assert "\n" not in str(excinfo.value)
    return str(excinfo.value)


# ------------------------------------------------------------------------------ round trips
@pytest.mark.parametrize("where", ["memory", "file"])
def test_round_trip_every_recorded_type(where, tmp_path):
    target = io.BytesIO() if where == "memory" else tmp_path / "all.mcap"
    with BagWriter(target) as bag:
        for k, (topic, (type_name, msg)) in enumerate(EXAMPLES.items()):
            bag.write(topic, type_name, msg, log_time_ns=100 + k)
    with BagReader(target) as bag:
        assert bag.topics() == {topic: type_name for topic, (type_name, _) in EXAMPLES.items()}
        assert (bag.start_ns, bag.end_ns, bag.message_count) == (100, 104, 5)
        assert not bag.truncated and bag.recovery_note is None
        decoded = {m.topic: m.message for m in bag.messages()}
    for topic, (_, msg) in EXAMPLES.items():
        got = _as_dict(decoded[topic])
        if topic == "/modal_states":
            got["data"] = list(got["data"])
        assert got == msg, topic
    assert decoded["/bearing_force"].header.frame_id == "bearing_2"        # attribute access
    assert decoded["/modal_states"].layout.dim[1].label == "mode"
    assert decoded["/diagnostics"].status[0].values[0].value == "41.5"


def test_float64_series_relative_and_absolute(tmp_path):
    path = _wind_bag(tmp_path / "wind.mcap")
    t_s, values = read_float64_series(path, "/wind_speed")
    assert t_s.dtype == np.float64 and values.shape == (1000,)
    np.testing.assert_allclose(t_s, 0.01 * np.arange(1000), rtol=0, atol=1e-12)   # from the bag's first message
    np.testing.assert_array_equal(values, np.arange(1000.0))
    with BagReader(path) as bag:
        log_time_ns, values_again = bag.float64_series("/wind_speed")
        assert bag.message_counts() == {"/wind_speed": 1000, "/clock": 1000}
    assert log_time_ns.dtype == np.int64 and log_time_ns[0] == 1_000_000_000
    np.testing.assert_array_equal(values_again, values)


def test_messages_come_in_log_time_order_and_filter_by_topic():
    buf = io.BytesIO()
    with BagWriter(buf, chunk_size=64) as bag:   # tiny chunks whose time ranges overlap
        for t in (50, 10, 40, 20, 30):
            bag.write("/a", schemas.FLOAT64, {"data": float(t)}, log_time_ns=t)
            bag.write("/b", schemas.FLOAT64, {"data": -float(t)}, log_time_ns=t + 1)
    for recover in (False, True):
        with BagReader(buf, recover=recover) as bag:
            assert [m.log_time_ns for m in bag.messages()] == [10, 11, 20, 21, 30, 31, 40, 41, 50, 51]
            assert [m.message.data for m in bag.messages("/b")] == [-10.0, -20.0, -30.0, -40.0, -50.0]
            assert [m.topic for m in bag.messages(["/a"])] == ["/a"] * 5


def test_reads_bags_of_other_ros2_writers():
    buf = io.BytesIO()   # mcap_ros2's own writer, as a stand-in for a bag from another tool
    writer = McapRos2Writer(buf)
    schema = writer.register_msgdef(schemas.FLOAT64, schemas.schema_text(schemas.FLOAT64))
    for i in range(3):
        writer.write_message("/shaft_speed", schema, {"data": 0.9 + i}, log_time=i, publish_time=i)
    writer.finish()
    assert list(read_float64_series(buf, "/shaft_speed")[1]) == [0.9, 1.9, 2.9]


def test_empty_bag_has_no_times():
    buf = io.BytesIO()
    BagWriter(buf).close()
    with BagReader(buf) as bag:
        assert bag.topics() == {} and bag.message_count == 0
        assert bag.start_ns is None and bag.end_ns is None
        assert list(bag.messages()) == []


# ---------------------------------------------------------------------------- user errors
def test_unknown_topic_lists_available_ones():
    buf = _wind_bag(io.BytesIO(), n=3)
    with BagReader(buf) as bag, pytest.raises(BagError) as err:
        bag.messages("/wind")
    assert _one_line(err) == "topic '/wind' is not in <stream>; available topics: /clock, /wind_speed"


def test_topic_of_another_type_is_refused(tmp_path):
    path = _wind_bag(tmp_path / "w.mcap", n=3)
    with pytest.raises(BagError) as err:
        read_float64_series(path, "/clock")
    assert _one_line(err) == (f"topic '/clock' in {path} has type rosgraph_msgs/msg/Clock, "
                              "expected std_msgs/msg/Float64")


def test_missing_directory_empty_and_non_mcap_files(tmp_path):
    cases = {
        tmp_path / "nope.mcap": "bag file not found: ",
        tmp_path: "is a directory; pass the .mcap file inside it",
    }
    (tmp_path / "empty.mcap").write_bytes(b"")
    cases[tmp_path / "empty.mcap"] = "is empty (0 bytes), not an MCAP bag"
    (tmp_path / "notes.yaml").write_text("data: 12.0\n" * 10)
    cases[tmp_path / "notes.yaml"] = "is not an MCAP file (bad magic bytes)"
    (tmp_path / "tiny.mcap").write_bytes(b"\x89MC")
    cases[tmp_path / "tiny.mcap"] = "is not an MCAP file (bad magic bytes)"
    for path, expected in cases.items():
        with pytest.raises(BagError) as err:
            BagReader(path)
        assert expected in _one_line(err), path


def test_wrong_profile_and_wrong_encoding():
    buf = io.BytesIO()
    writer = McapWriter(buf)
    writer.start(profile="ros1", library="test")
    writer.finish()
    with pytest.raises(BagError) as err:
        BagReader(buf)
    assert "has MCAP profile 'ros1', expected 'ros2'" in _one_line(err)

    buf = io.BytesIO()
    writer = McapWriter(buf)
    writer.start(profile="ros2", library="test")
    ok = writer.register_channel("/wind_speed", "cdr", writer.register_schema(
        schemas.FLOAT64, "ros2msg", schemas.schema_text(schemas.FLOAT64).encode()))
    json = writer.register_channel("/status", "json", writer.register_schema("Status", "jsonschema", b"{}"))
    writer.add_message(ok, log_time=1, publish_time=1, data=b"\x00\x01\x00\x00" + np.float64(7.0).tobytes())
    writer.add_message(json, log_time=2, publish_time=2, data=b"{}")
    writer.finish()
    with BagReader(buf) as bag:
        assert [m.message.data for m in bag.messages("/wind_speed")] == [7.0]   # the ROS 2 topic still reads
        with pytest.raises(BagError) as err:
            bag.messages()
    assert _one_line(err) == ("topic '/status' in <stream> uses message encoding 'json' and schema encoding "
                              "'jsonschema'; only ROS 2 'cdr' + 'ros2msg' is supported")


# ---------------------------------------------------------------------- damaged files
def _bag_bytes(**kwargs):
    return _wind_bag(io.BytesIO(), **kwargs).getvalue()


def test_truncated_bag_is_refused_then_recovered(tmp_path):
    data = _bag_bytes(chunk_size=4096)
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as err:
        BagReader(path)
    message = _one_line(err)
    assert message.startswith(f"{path} is truncated (no footer: its writer did not close it): the file ends inside")
    assert message.endswith("- open it with recover=True to read them")
    with BagReader(path, recover=True) as bag:
        n = bag.message_count
        assert bag.truncated and f"recovered {n} messages" in bag.recovery_note
        t_s, values = read_float64_series(path, "/wind_speed", recover=True)
    assert 300 < values.size < 700 and n in (2 * values.size, 2 * values.size + 1)
    np.testing.assert_array_equal(values, np.arange(values.size, dtype=float))   # a gap-free prefix
    assert f"{n} messages before it are readable" in message


def test_bag_cut_at_a_record_boundary_is_truncated():
    data = _bag_bytes()
    with pytest.raises(BagError, match="is truncated: the file ends inside the MCAP header record"):
        BagReader(io.BytesIO(data[:20]))
    with pytest.raises(BagError, match="is truncated .*the file ends without a footer; 0 messages"):
        BagReader(io.BytesIO(data[:8 + 9 + int.from_bytes(data[9:17], "little")]))   # magic + header only


def test_garbage_in_a_chunk_of_a_complete_bag_is_corrupt():
    data = bytearray(_bag_bytes(chunk_size=4096))
    chunks = make_reader(io.BytesIO(bytes(data))).get_summary().chunk_indexes
    middle = chunks[len(chunks) // 2]
    start = middle.chunk_start_offset + 9 + 60   # inside the compressed records of that chunk
    data[start:start + 32] = b"\xff" * 32
    with BagReader(io.BytesIO(bytes(data))) as bag:   # opening reads only the index...
        assert bag.message_count == 2000
        with pytest.raises(BagError) as err:          # ...reading meets the damage
            list(bag.messages())
    assert _one_line(err).startswith("<stream> is corrupt (")
    with BagReader(io.BytesIO(bytes(data)), recover=True) as bag:
        assert bag.truncated and "unreadable chunk record at byte" in bag.recovery_note
        assert 0 < bag.message_count < 2000
        assert len(list(bag.messages())) == bag.message_count


def test_garbage_between_records_of_a_truncated_bag_is_corrupt():
    data = bytearray(_bag_bytes(chunk_size=4096))
    chunks = make_reader(io.BytesIO(bytes(data))).get_summary().chunk_indexes
    start = chunks[3].chunk_start_offset            # overwrite a record header
    data[start:start + 16] = bytes(range(0x20, 0x30))
    with pytest.raises(BagError) as err:
        BagReader(io.BytesIO(bytes(data[: len(data) - 100])))
    length = int.from_bytes(bytes(range(0x21, 0x29)), "little")   # more than the file holds
    assert f"is corrupt: invalid record (opcode 0x20, length {length}) at byte {start}; " in _one_line(err)


_NO_ROS = """
import importlib.abc, sys
class _BlockRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top in ("rclpy", "rosidl_parser", "rosidl_runtime_py", "builtin_interfaces") or top.endswith("_msgs"):
            raise ImportError("ROS is not installed here: " + name)
sys.meta_path.insert(0, _BlockRos())
import io
from rotor_twin.replay import BagReader, BagWriter, read_float64_series
buf = io.BytesIO()
with BagWriter(buf) as bag:
    bag.write("/bearing_force", "geometry_msgs/msg/WrenchStamped", {"header": {"frame_id": "bearing_2"}}, 1)
    bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 12.0}, 2)
assert next(BagReader(buf).messages("/bearing_force")).message.header.frame_id == "bearing_2"
assert read_float64_series(buf, "/wind_speed")[1].tolist() == [12.0]
loaded = sorted(m for m in sys.modules if m.split(".")[0] == "rclpy" or m.split(".")[0].endswith("_msgs"))
assert not loaded, loaded
print("ok")
"""


def test_replay_needs_no_ros_install():
    """The replay package must work on a machine without ROS: block rclpy and *_msgs, round-trip."""
    root = Path(__file__).resolve().parents[1]
    result = subprocess.run([sys.executable, "-c", _NO_ROS], cwd=root, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr
