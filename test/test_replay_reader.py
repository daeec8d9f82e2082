"""Tests for rotor_twin.replay.reader: bags from other writers, every storage form, one-line BagErrors.

Bags are written by third-party writers (``rosbags``' rosbag2 Writer with MCAP and sqlite3 storage,
the official ``mcap_ros2`` writer) as well as our own, with wall-clock stamps (1.7e18 ns).
Damaged files are made by cutting or overwriting bytes of a good bag at known places.
"""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from rotor_twin.replay import BagError, BagReader, BagWriter, read_float64_series, types

WALL_NS = 1_700_000_000_123_456_789          # a wall-clock start, as every recorded bag has
STORE = get_typestore(Stores.ROS2_HUMBLE)    # a Humble-era writer
FLOAT64 = STORE.types["std_msgs/msg/Float64"]


def _rosbags_bag(path, storage, n=200, start_ns=WALL_NS, rate_hz=20, payload=None, max_bag_files=None):
    """/wind_speed = i at ``rate_hz`` from ``start_ns``, written by rosbags (MCAP or sqlite3)."""
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=8, storage_plugin=plugin) as w:
        conn = w.add_connection("/wind_speed", "std_msgs/msg/Float64", typestore=STORE)
        for i in range(n):
            data = payload if payload is not None else STORE.serialize_cdr(FLOAT64(data=float(i)), FLOAT64.__msgtype__)
            w.write(conn, start_ns + i * (1_000_000_000 // rate_hz), data)
    return path


def _one_line(excinfo):
    assert "\n" not in str(excinfo.value)
    return str(excinfo.value)


# --------------------------------------------------------------------------- foreign bags
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_reads_rosbags_bag_directories_with_wall_clock_stamps(storage, tmp_path):
    path = _rosbags_bag(tmp_path / "bag", storage)
    with BagReader(path) as bag:
        assert bag.topics() == {"/wind_speed": "std_msgs/msg/Float64"}
        assert bag.message_counts() == {"/wind_speed": 200}
        assert (bag.start_ns, bag.end_ns) == (WALL_NS, WALL_NS + 199 * 50_000_000)
        t_ns, values = bag.float64_series("/wind_speed")
    assert t_ns.dtype == np.int64 and t_ns[0] == WALL_NS and t_ns[-1] == WALL_NS + 199 * 50_000_000
    np.testing.assert_array_equal(values, np.arange(200.0))
    t_s, _ = read_float64_series(path, "/wind_speed")
    np.testing.assert_array_equal(t_s, np.arange(200) * 50_000_000 / 1e9)    # exact: int ns first, then seconds


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_reads_a_bare_storage_file(storage, tmp_path):
    path = _rosbags_bag(tmp_path / "bag", storage)
    (file,) = [p for p in path.iterdir() if p.suffix in (".mcap", ".db3")]
    with BagReader(file) as bag:
        assert bag.message_count == 200 and bag.start_ns == WALL_NS


def test_reads_a_split_bag_in_order(tmp_path):
    """A directory of several .mcap files (as ``ros2 bag record --max-bag-size`` leaves), without metadata.yaml."""
    path = tmp_path / "split"
    path.mkdir()
    for k in range(3):     # names sort wrongly as strings: x_10 would come before x_2
        with BagWriter(path / f"split_{10 * k}.mcap") as bag:
            for i in range(100):
                bag.write("/wind_speed", types.FLOAT64, {"data": float(100 * k + i)}, WALL_NS + (100 * k + i) * 10**7)
    with BagReader(path) as bag:
        t_ns, values = bag.float64_series("/wind_speed")
    np.testing.assert_array_equal(values, np.arange(300.0))
    assert np.all(np.diff(t_ns) == 10**7)


def test_reads_the_official_mcap_ros2_writer(tmp_path):
    path = tmp_path / "official.mcap"
    with open(path, "wb") as f:
        writer = McapRos2Writer(f)
        schema = writer.register_msgdef("std_msgs/msg/Float64", "float64 data")
        for i in range(50):
            writer.write_message("/wind_speed", schema, {"data": 0.5 * i}, log_time=WALL_NS + i * 10**7,
                                 publish_time=WALL_NS + i * 10**7)
        writer.finish()
    with BagReader(path) as bag:
        _, values = bag.float64_series("/wind_speed")
    np.testing.assert_array_equal(values, 0.5 * np.arange(50))


def test_round_trip_decodes_nested_types(tmp_path):
    header = {"stamp": {"sec": 12, "nanosec": 500_000_000}, "frame_id": "bearing_2"}
    with BagWriter(tmp_path / "b") as bag:
        bag.write("/f", types.WRENCH_STAMPED, {"header": header, "wrench": {"force": {"x": 1.5e4}}}, 5)
        bag.write("/d", types.DIAGNOSTIC_ARRAY, {"status": [{"level": 1, "name": "loop", "values": [
            {"key": "k", "value": "v"}]}]}, 6)
    with BagReader(tmp_path / "b") as bag:
        f, d = list(bag.messages())
    assert f.message.header.frame_id == "bearing_2" and f.message.wrench.force.x == 1.5e4
    assert d.message.status[0].name == "loop" and d.message.status[0].values[0].value == "v"


# ------------------------------------------------------------------------------ errors
def test_unknown_topic_lists_available_ones_and_wrong_type_is_refused(tmp_path):
    path = _rosbags_bag(tmp_path / "bag", "mcap")
    with pytest.raises(BagError) as err:
        BagReader(path).raw_messages("/nope")
    assert _one_line(err) == f"topic '/nope' is not in {path}; available topics: /wind_speed"
    with pytest.raises(BagError, match="has type std_msgs/msg/Float64, expected rosgraph_msgs/msg/Clock"):
        BagReader(path).expect_type("/wind_speed", types.CLOCK)


def test_payload_that_does_not_match_its_schema_is_named(tmp_path):
    """Issue 8: 2-byte CDR payloads must be refused with a word, not replayed."""
    path = _rosbags_bag(tmp_path / "bag", "mcap", n=5, payload=b"\x00\x01")
    with BagReader(path) as bag, pytest.raises(BagError) as err:
        bag.float64_series("/wind_speed")
    assert "the message on '/wind_speed' at log time 1700000000123456789 ns does not match its schema: a 2-byte" \
           in _one_line(err)


def test_missing_empty_and_foreign_files(tmp_path):
    with pytest.raises(BagError, match="bag not found: "):
        BagReader(tmp_path / "nope.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(BagError, match=r"empty \(0 bytes\)"):
        BagReader(tmp_path / "empty.mcap")
    (tmp_path / "x.mcap").write_text("time_s,wind\n")
    with pytest.raises(BagError, match="is not a rosbag2 bag"):
        BagReader(tmp_path / "x.mcap")
    (tmp_path / "d").mkdir()
    with pytest.raises(BagError, match="a directory without metadata.yaml or .mcap/.db3 files"):
        BagReader(tmp_path / "d")


def _wind_mcap(path, n=1000, chunk_size=4096):
    with BagWriter(path, chunk_size=chunk_size) as bag:
        for i in range(n):
            bag.write("/wind_speed", types.FLOAT64, {"data": float(i)}, WALL_NS + i * 10**7)
    return path.read_bytes()


def test_truncated_bag_is_told_apart_refused_then_recovered(tmp_path):
    data = _wind_mcap(tmp_path / "good.mcap")
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError) as err:
        BagReader(path, hint="replay it with -p recover:=true")
    message = _one_line(err)
    assert message.startswith(f"{path} is truncated (its writer did not close it): the file ends")
    assert message.endswith(" - replay it with -p recover:=true")
    with BagReader(path, recover=True) as bag:
        n = bag.message_count
        assert bag.truncated and f"recovered {n} messages" in bag.recovery_note
        _, values = bag.float64_series("/wind_speed")
    assert 300 < n < 700 and f"{n} messages before it are readable" in message
    np.testing.assert_array_equal(values, np.arange(n, dtype=float))   # a gap-free prefix


def test_bag_cut_in_its_first_chunk_says_nothing_is_readable(tmp_path):
    data = _wind_mcap(tmp_path / "good.mcap", chunk_size=1 << 20)    # one chunk
    path = tmp_path / "cut10.mcap"
    path.write_bytes(data[: len(data) // 10])
    with pytest.raises(BagError, match=r"is truncated .*; 0 messages before it are readable"):
        BagReader(path)


def test_garbage_in_a_chunk_is_corrupt_not_truncated(tmp_path):
    data = bytearray(_wind_mcap(tmp_path / "good.mcap"))
    with open(tmp_path / "good.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    middle = chunks[len(chunks) // 2]
    start = middle.chunk_start_offset + 9 + 60   # inside the compressed records of that chunk
    data[start:start + 32] = b"\xff" * 32
    path = tmp_path / "bad.mcap"
    path.write_bytes(bytes(data))
    with BagReader(path) as bag, pytest.raises(BagError) as err:   # the index is fine...
        list(bag.raw_messages())                                     # ...reading meets the damage
    assert _one_line(err).startswith(f"{path} is corrupt: ") and "truncated" not in str(err.value)
    cut = tmp_path / "bad_cut.mcap"
    cut.write_bytes(bytes(data[: len(data) - 100]))
    with pytest.raises(BagError) as err:
        BagReader(cut)
    assert "is corrupt:" in _one_line(err) and "truncated" not in str(err.value)
    with BagReader(cut, recover=True) as bag:
        assert 0 < bag.message_count < 1000 and "is corrupt" in bag.recovery_note


_NO_ROS = """
import importlib.abc, sys, tempfile, pathlib
class _BlockRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        top = name.split(".")[0]
        if top in ("rclpy", "rosidl_parser", "rosidl_runtime_py", "builtin_interfaces") or top.endswith("_msgs"):
            raise ImportError("ROS is not installed here: " + name)
sys.meta_path.insert(0, _BlockRos())
from rotor_twin.replay import BagReader, BagWriter, read_float64_series
bag_dir = pathlib.Path(tempfile.mkdtemp()) / "bag"
with BagWriter(bag_dir) as bag:
    bag.write("/bearing_force", "geometry_msgs/msg/WrenchStamped", {"header": {"frame_id": "bearing_2"}}, 1)
    bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 12.0}, 2)
assert next(BagReader(bag_dir).messages("/bearing_force")).message.header.frame_id == "bearing_2"
assert read_float64_series(bag_dir, "/wind_speed")[1].tolist() == [12.0]
loaded = sorted(m for m in sys.modules if m.split(".")[0] == "rclpy" or m.split(".")[0].endswith("_msgs"))
assert not loaded, loaded
print("ok")
"""


def test_replay_needs_no_ros_install():
    """The replay package must work on a machine without ROS: block rclpy and *_msgs, round-trip."""
    root = Path(__file__).resolve().parents[1]
    result = subprocess.run([sys.executable, "-c", _NO_ROS], cwd=root, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr


def test_simulate_scenario_reads_bags_and_its_hint_names_no_option_it_lacks(tmp_path):
    """Issue 8: ``simulate --scenario`` has no recover option, so its hint must not offer one."""
    from rotor_twin.config import ConfigError
    from rotor_twin.sim.io import load_wind_source
    for storage in ("mcap", "sqlite3"):
        wind, t_end = load_wind_source(_rosbags_bag(tmp_path / f"bag_{storage}", storage))
        assert t_end == pytest.approx(199 * 0.05) and wind.at(0.05) == 1.0
    data = _wind_mcap(tmp_path / "good.mcap")
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(ConfigError) as err:
        load_wind_source(tmp_path / "cut.mcap")
    message = _one_line(err)
    assert "is truncated" in message and "mcap recover" in message and "recover=True" not in message
    with pytest.raises(ConfigError, match="does not match its schema"):
        load_wind_source(_rosbags_bag(tmp_path / "short", "mcap", n=3, payload=b"\x00\x01"))
