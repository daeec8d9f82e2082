"""replay_node against real ROS 2: a child process replays MCAP files, this process subscribes.

Each test has its own ROS_DOMAIN_ID.  The replay waits until the subscribers of this process are
matched (``wait_for_subscribers_s``), so no test sleeps; lock-step is checked against a fake twin
that acknowledges every /clock after a delay.
"""
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from mcap.writer import Writer as McapWriter
from ros_util import Peer, fresh_domain_id, ros_env, start_replay, wait_until

from rotor_twin.replay import BagWriter, read_float64_series
from rotor_twin.resources import example_path

PAPER_WIND = example_path("paper_wind.mcap")


def _qos():
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _wind_m_s(t_s):
    return np.interp(t_s, (0.0, 30.0, 60.0, 90.0, 100.0), (0.0, 20.0, 20.0, 0.0, 0.0))


@pytest.fixture
def domain_id():
    return fresh_domain_id()


class Recorder:
    """Subscribes to Float64 topics and /clock; records (wall time, value) per topic."""

    def __init__(self, peer, float_topics=("/wind_speed",), clock=True):
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64
        self.lock = threading.Lock()
        self.got = {t: [] for t in float_topics}
        self.clock = []
        for topic in float_topics:
            peer.node.create_subscription(Float64, topic, lambda m, t=topic: self._add(t, m.data), _qos())
        if clock:
            peer.node.create_subscription(Clock, "/clock", self._on_clock, _qos())

    def _add(self, topic, value):
        with self.lock:
            self.got[topic].append((time.monotonic(), value))

    def _on_clock(self, msg):
        with self.lock:
            self.clock.append((time.monotonic(), msg.clock.sec + msg.clock.nanosec * 1e-9))

    def wait_for(self, clock=0, timeout_s=10.0, **topics):
        """Until ``clock`` /clock messages and ``<topic>=count`` (topic without its slash) have come.

        The replay's process has ended when this is called: what it published is still on its way
        to this process's executor (a loaded machine delays the callbacks, never a fixed time)."""
        def done():
            with self.lock:
                return len(self.clock) >= clock and all(len(self.got["/" + t]) >= n for t, n in topics.items())
        wait_until(done, timeout_s, f"{clock} clocks and {topics} received")


def _finish(proc, timeout_s=30.0):
    out, err = proc.communicate(timeout=timeout_s)
    return proc.returncode, out, err


# ------------------------------------------------------------------------------ (a) rate > 0
def test_replays_a_slice_at_rate_with_clock(domain_id):
    """Every topic but /clock by default; the bag's /clock is replaced by one from the log times."""
    with Peer(domain_id) as peer:
        rec = Recorder(peer, float_topics=("/wind_speed", "/shaft_speed"))
        t_start = time.monotonic()
        proc = start_replay(domain_id, {"rate": 10.0, "start_offset_s": 10.0, "duration_s": 2.0})
        rc, _, err = _finish(proc)
        assert rc == 0, err
        rec.wait_for(clock=201, wind_speed=201, shaft_speed=201)
        with rec.lock:
            wind, speed, clock = list(rec.got["/wind_speed"]), list(rec.got["/shaft_speed"]), list(rec.clock)
    t_s = 10.0 + np.arange(201) / 100.0
    assert len(wind) == len(speed) == len(clock) == 201
    np.testing.assert_allclose([v for _, v in wind], _wind_m_s(t_s), rtol=0, atol=1e-12)
    t_bag, omega_bag = read_float64_series(PAPER_WIND, "/shaft_speed")
    assert [v for _, v in speed] == omega_bag[(t_bag >= 10.0) & (t_bag <= 12.0 + 1e-9)].tolist()
    np.testing.assert_allclose([c for _, c in clock], t_s, rtol=0, atol=1e-9)
    span = clock[-1][0] - clock[0][0]
    assert 0.9 * 0.2 <= span <= 0.2 + 0.15, span          # 2 s of bag at 10x: 0.2 s of wall time
    assert "published 402 messages and 201 clocks" in err and "Traceback" not in err
    assert time.monotonic() - t_start < 20.0


def test_whole_bag_at_high_rate_keeps_count_and_order(domain_id):
    with Peer(domain_id) as peer:
        rec = Recorder(peer)
        rc, _, err = _finish(start_replay(domain_id, {"rate": 25.0, "start_offset_s": 40.0, "duration_s": 20.0,
                                                      "topics": ["/wind_speed"]}))
        assert rc == 0, err
        rec.wait_for(clock=2001, wind_speed=2001)
        with rec.lock:
            values = [v for _, v in rec.got["/wind_speed"]]
            stamps = [c for _, c in rec.clock]
    assert len(values) == 2001 and values == [20.0] * 2001
    assert np.all(np.diff(stamps) > 0) and stamps[0] == 40.0 and abs(stamps[-1] - 60.0) < 1e-9


def test_loop_restarts_the_bag_and_sigint_ends_with_a_summary(domain_id):
    import signal
    with Peer(domain_id) as peer:
        rec = Recorder(peer)
        proc = start_replay(domain_id, {"rate": 1.0, "duration_s": 0.05, "loop": True, "topics": ["/wind_speed"]})
        try:
            wait_until(lambda: len(rec.clock) >= 15, 20.0, "three passes of the loop")
        finally:
            proc.send_signal(signal.SIGINT)
        rc, _, err = _finish(proc)
        with rec.lock:
            stamps = [round(c * 100) for _, c in rec.clock]
    assert rc == 0 and "Traceback" not in err, err
    assert stamps[:15] == [0, 1, 2, 3, 4, 5] * 2 + [0, 1, 2]
    assert "looping" in err and "interrupted: published" in err


# ------------------------------------------------------------------------------ (d) remapping
def test_remapping_moves_a_topic(domain_id):
    with Peer(domain_id) as peer:
        rec = Recorder(peer, float_topics=("/other_wind",), clock=False)
        proc = start_replay(domain_id, {"rate": 20.0, "start_offset_s": 45.0, "duration_s": 1.0,
                                        "publish_clock": False, "topics": ["/wind_speed"]},
                            remaps={"/wind_speed": "/other_wind"})
        rc, _, err = _finish(proc)
        assert rc == 0, err
        rec.wait_for(other_wind=101)
        assert [v for _, v in rec.got["/other_wind"]] == [20.0] * 101
        assert peer.node.count_publishers("/wind_speed") == 0


# ------------------------------------------------------------------------------ (b) lock-step
class FakeTwin:
    """Acknowledges each /clock on /twin/status after ``delay_s``, like the twin's status after a tick."""

    def __init__(self, peer, delay_s, ack=True):
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension
        self.delay_s, self.ack = delay_s, ack
        self.events = []   # (wall, "clock" | "ack", t_s)
        self.lock = threading.Lock()
        self._msg = Float64MultiArray()
        self._msg.layout.dim = [MultiArrayDimension(label="sim_time_s,ticks,late_ticks,inputs_received", size=4,
                                                    stride=4)]
        self.pub = peer.node.create_publisher(Float64MultiArray, "/twin/status", 10)
        peer.node.create_subscription(Clock, "/clock", self._on_clock, _qos())

    def _on_clock(self, msg):
        t_s = msg.clock.sec + msg.clock.nanosec * 1e-9
        with self.lock:
            self.events.append((time.monotonic(), "clock", t_s))
        if not self.ack:
            return
        time.sleep(self.delay_s)               # "integrating"
        with self.lock:
            self.events.append((time.monotonic(), "ack", t_s))
        self._msg.data = [t_s, 0.0, 0.0, 0.0]
        self.pub.publish(self._msg)


def test_lockstep_waits_for_each_acknowledgement(domain_id):
    delay_s, n = 0.01, 51
    with Peer(domain_id) as peer:
        twin = FakeTwin(peer, delay_s)
        rec = Recorder(peer, clock=False)
        t0 = time.monotonic()
        rc, _, err = _finish(start_replay(domain_id, {"rate": 0.0, "start_offset_s": 10.0, "duration_s": 0.5,
                                                          "topics": ["/wind_speed"]}))
        wall = time.monotonic() - t0
        assert rc == 0, err
        rec.wait_for(wind_speed=n)
        wait_until(lambda: len(twin.events) >= 2 * n, 10.0, "every clock and ack")
        with twin.lock:
            events = list(twin.events)
        wind = [v for _, v in rec.got["/wind_speed"]]
    clocks = [(w, t) for w, kind, t in events if kind == "clock"]
    acks = [(w, t) for w, kind, t in events if kind == "ack"]
    expected = 10.0 + np.arange(n) / 100.0
    assert len(clocks) == n, [t for _, t in clocks]          # no re-sent clock: every ack came in time
    np.testing.assert_allclose([t for _, t in clocks], expected, atol=1e-9)
    for k in range(n - 1):                                    # no clock k+1 before ack k was published
        assert clocks[k + 1][0] > acks[k][0], k
    kinds = [kind for _, kind, _ in events]
    assert kinds == ["clock", "ack"] * n
    np.testing.assert_allclose(wind, _wind_m_s(expected), atol=1e-12)
    assert wall > n * delay_s
    assert "lock-step on /twin/status" in err and "0 ack timeouts" in err and "WARN" not in err


def test_lockstep_timeout_warns_once_and_continues(domain_id):
    with Peer(domain_id) as peer:
        twin = FakeTwin(peer, 0.0, ack=False)    # a status publisher that never reports
        rc, _, err = _finish(start_replay(domain_id, {"rate": 0.0, "lockstep_timeout_s": 0.1, "duration_s": 0.04,
                                                      "topics": ["/wind_speed"]}))
        assert rc == 0, err
        wait_until(lambda: len(twin.events) >= 5, 10.0, "five clocks")
        with twin.lock:
            clocks = [t for _, kind, t in twin.events if kind == "clock"]
    assert clocks == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04], abs=1e-9)
    assert err.count("no acknowledgement of t = 0.000000 s on /twin/status within 0.1 s") == 1
    assert err.count("WARN") == 1 and "5 ack timeouts" in err


def test_lockstep_without_a_twin_is_an_error(domain_id):
    rc, _, err = _finish(start_replay(domain_id, {"rate": 0.0, "wait_for_twin_s": 0.3}))
    assert rc == 2 and err.strip().splitlines() == [
        "replay_node: error: lock-step (rate 0): the twin was not ready within 0.3 s (no publisher on /twin/status); "
        "start twin_node with use_sim_time true first, or replay with rate > 0"]


# ------------------------------------------------------------------------------ (c) errors
def _unknown_type_bag(path):
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("foo_msgs/msg/Bar", "ros2msg", b"float64 x\n")
        cid = w.register_channel("/bar", "cdr", sid)
        w.add_message(cid, log_time=0, data=b"\x00\x01\x00\x00" + bytes(8), publish_time=0)
        w.finish()


def _error_cases(tmp_path):
    from mcap.reader import make_reader
    data = PAPER_WIND.read_bytes()
    corrupt = bytearray(data)
    with open(PAPER_WIND, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[2]
    mid = chunk.chunk_start_offset + 9 + 80
    corrupt[mid:mid + 64] = bytes(64)                         # inside a zstd chunk: CRC / decompression fails
    bad_payload = tmp_path / "short_payloads"
    with BagWriter(bad_payload) as bag:                       # issue 8: 2-byte CDR payloads
        for i in range(3):
            bag.write_serialized("/wind_speed", "std_msgs/msg/Float64", b"\x00\x01", i * 10**7)
    (tmp_path / "corrupt.mcap").write_bytes(bytes(corrupt))
    (tmp_path / "truncated.mcap").write_bytes(data[: len(data) // 2])
    (tmp_path / "text.mcap").write_text("not a bag\n")
    _unknown_type_bag(tmp_path / "unknown_type.mcap")
    return {
        "corrupt": ({"bag": str(tmp_path / "corrupt.mcap")}, "is corrupt"),
        "truncated": ({"bag": str(tmp_path / "truncated.mcap")}, "is truncated (its writer did not close it)"),
        "missing": ({"bag": str(tmp_path / "nope.mcap")}, f"bag not found: {tmp_path / 'nope.mcap'}"),
        "not_mcap": ({"bag": str(tmp_path / "text.mcap")}, "is not a rosbag2 bag"),
        "short_payload": ({"bag": str(bad_payload)}, "does not match its schema: a 2-byte payload"),
        "unknown_topic": ({"topics": ["/wind_speed", "/nope"]},
                          f"topic '/nope' is not in {PAPER_WIND}; available topics: /clock, /shaft_speed, /wind_speed"),
        "unknown_type": ({"bag": str(tmp_path / "unknown_type.mcap")},
                         "topic '/bar' in {}: unknown message type 'foo_msgs/msg/Bar': package 'foo_msgs' is not "
                         "installed".format(tmp_path / "unknown_type.mcap")),
        "int_for_double": ({"rate": 2}, "rate: expected a floating-point number (write 2.0, not 2), got the "
                           "integer 2; allowed range [0, 1e+06]"),
        "negative_rate": ({"rate": -1.0}, "rate: -1 is outside the allowed range [0, 1e+06]"),
        "unknown_name": ({"rtae": 2.0}, "rtae: not a parameter of replay_node; did you mean rate?"),
        "offset_past_end": ({"start_offset_s": 200.0},
                            "no messages on /wind_speed, /shaft_speed from 200 s after the start of"),
        "clock_twice": ({"topics": ["/clock"]}, "topics: /clock is published from the bag's log time"),
    }


def test_bad_bags_and_settings_give_one_line_and_status_2(tmp_path, domain_id):
    """8 at once: the bag and the settings are checked before the node joins DDS (issue 18), so no
    participant is torn down young (that once deadlocked Fast DDS 3.2 when thirteen started and
    exited together)."""
    cases = _error_cases(tmp_path)
    with ThreadPoolExecutor(8) as pool:
        results = dict(zip(cases, pool.map(lambda c: _finish(start_replay(domain_id, c[0]), timeout_s=120.0),
                                           cases.values())))
    for name, (rc, out, err) in results.items():
        lines = err.strip().splitlines()
        assert rc == 2, (name, err)
        assert len(lines) == 1 and "Traceback" not in err, (name, err)
        assert lines[0].startswith("replay_node: error: ") and cases[name][1] in lines[0], (name, lines[0])
        assert out == "", name
        if name in ("corrupt", "truncated"):     # issue 8: the hint names replay_node's own option
            assert lines[0].endswith("replay what is readable with -p recover:=true"), lines[0]
            assert ("truncated" in lines[0]) == (name == "truncated"), lines[0]


def test_truncated_bag_replays_with_recover(tmp_path, domain_id):
    data = PAPER_WIND.read_bytes()
    (tmp_path / "truncated.mcap").write_bytes(data[: len(data) // 2])
    with Peer(domain_id) as peer:
        rec = Recorder(peer)
        rc, _, err = _finish(start_replay(domain_id, {"bag": str(tmp_path / "truncated.mcap"), "recover": True,
                                                      "topics": ["/wind_speed"], "start_offset_s": 40.0,
                                                      "duration_s": 5.0, "rate": 5.0}))
        assert rc == 0, err
        rec.wait_for(wind_speed=501)
        n = len(rec.got["/wind_speed"])
    assert n == 501 and f"published {n} messages" in err
    assert "WARN" in err and "recovered" in err


# ------------------------------------------------------------------------------ the node in-process
def test_parameters_are_declared_with_descriptions_and_ranges(domain_id, tmp_path):
    import rclpy
    from rclpy.parameter import Parameter

    from rotor_twin.ros.replay_node import PARAMS, ReplayNode

    bag = tmp_path / "one.mcap"
    with BagWriter(bag) as w:
        w.write("/wind_speed", "std_msgs/msg/Float64", {"data": 1.0}, log_time_ns=0)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = ReplayNode(context=ctx, parameter_overrides=[Parameter("bag", value=str(bag))])
        names = [p.name for p in PARAMS]
        assert set(names) <= set(node._parameters)
        for p in PARAMS:
            d = node.describe_parameter(p.name)
            assert d.description and d.read_only, p.name
            if p.kind == "double":
                (r,) = d.floating_point_range
                assert (r.from_value, r.to_value) == (p.lo, p.hi), p.name
        assert node.settings["topics"] == [] and node.plan.topics == {"/wind_speed": "std_msgs/msg/Float64"}
        assert ReplayNode.__module__ == "rotor_twin.ros.replay_node"
        node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_help_lists_every_parameter():
    import subprocess
    import sys

    from rotor_twin.ros.replay_node import PARAMS
    r = subprocess.run([sys.executable, "-m", "rotor_twin.ros.replay_node", "--help"], capture_output=True, text=True,
                       env=ros_env(fresh_domain_id()), timeout=30)
    assert r.returncode == 0 and all(f"  {p.name} (default" in r.stdout for p in PARAMS)
