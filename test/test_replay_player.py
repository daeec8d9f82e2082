"""rotor_twin.replay.player: the replay loop of replay_node without ROS (fake clock, lists for publishers).

What is published when at a rate, lock-step with acknowledgements and timeouts, slices, loops,
progress, a stop from outside, and reading the partner's status; the ROS tests in
test_replay_node.py keep what only ROS can show (discovery, QoS, remapping, signals).
"""
import pytest

from rotor_twin.replay import BagWriter
from rotor_twin.replay.playback import AckTracker, open_plan
from rotor_twin.replay.player import Player, Progress, ReplayStopped, StatusReader, poll, sliced_sleep

F64 = "std_msgs/msg/Float64"
MS = 1_000_000


class FakeClock:
    """Monotonic seconds that move only when slept (plus ``tick_s`` per reading)."""

    def __init__(self, now=100.0, tick_s=0.0):
        self.now, self.tick_s, self.sleeps = now, tick_s, []

    def __call__(self):
        self.now += self.tick_s
        return self.now

    def sleep(self, s):
        self.sleeps.append(s)
        self.now += s


def _bag(path, times_ms=(0, 10, 10, 20, 30, 40), topics=("/a", "/b", "/a", "/a", "/b", "/a")):
    with BagWriter(path, flush_period_s=None) as bag:
        for i, (t, topic) in enumerate(zip(times_ms, topics)):
            bag.write(topic, F64, {"data": float(i)}, log_time_ns=1_000 * MS + t * MS)   # starts at t = 1 s
    return open_plan(path)


class Log:
    def __init__(self):
        self.info, self.warning = [], []


def _player(plan, clock, events, log, acks=None, ack=True, **kwargs):
    def publish(m):
        events.append(("msg", m.topic, m.log_time_ns, clock.now))

    def publish_clock(t_ns):
        events.append(("clock", t_ns, clock.now))
        if acks is not None and ack:
            acks.update(t_ns)                             # a partner that acknowledges at once
    return Player(plan, publish, publish_clock, acks=acks, clock=clock, sleep=clock.sleep,
                  info=log.info.append, warning=log.warning.append, status_topic="/twin/status", **kwargs)


def test_at_a_rate_each_time_is_published_at_its_deadline_data_before_clock(tmp_path):
    plan, clock, events, log = _bag(tmp_path / "b.mcap"), FakeClock(), [], Log()
    stats = _player(plan, clock, events, log, rate=2.0).run()
    assert [e[0] for e in events[:4]] == ["msg", "clock", "msg", "msg"]
    clocks = [(t, now) for kind, t, now in (e for e in events if e[0] == "clock")]
    assert [t for t, _ in clocks] == [1_000 * MS + k * 10 * MS for k in (0, 1, 2, 3, 4)]
    for t_ns, now in clocks:                              # wall = start + (t - t0) / rate
        assert now == pytest.approx(100.0 + (t_ns - 1_000 * MS) * 1e-9 / 2.0, abs=1e-12)
    assert events[2][1:3] == ("/b", 1_010 * MS) and events[3][1:3] == ("/a", 1_010 * MS)   # file order in a time
    assert (stats.messages, stats.clocks, stats.passes, stats.timeouts, stats.late) == (6, 5, 1, 0, 0)
    assert stats.wall_s == pytest.approx(0.02) and stats.bag_s == pytest.approx(0.04)
    assert not stats.interrupted and log.warning == []
    assert "rate 2x" in log.info[0] and "6 messages at 5 times" in log.info[0]


def test_sleeps_are_sliced_and_a_stop_from_outside_ends_the_replay(tmp_path):
    with BagWriter(tmp_path / "slow.mcap", flush_period_s=None) as bag:
        for k in range(5):
            bag.write("/a", F64, {"data": float(k)}, log_time_ns=k * 1_000 * MS)        # 1 s apart
    plan, clock, events, log = open_plan(tmp_path / "slow.mcap"), FakeClock(), [], Log()
    player = _player(plan, clock, events, log, rate=1.0, alive=lambda: clock.now < 102.45)
    stats = player.run()
    assert max(clock.sleeps) <= 0.1 + 1e-12                        # slices of 0.1 s
    assert stats.interrupted and stats.clocks == 3 and stats.bag_s == pytest.approx(2.0)
    assert player.summary().startswith("interrupted: published 3 messages and 3 clocks")
    with pytest.raises(ReplayStopped):
        sliced_sleep(1.0, clock=clock, sleep=clock.sleep, alive=lambda: False)


def test_lockstep_waits_for_each_acknowledgement(tmp_path):
    plan, clock, events, log = _bag(tmp_path / "b.mcap"), FakeClock(), [], Log()
    acks = AckTracker(clock=clock)
    stats = _player(plan, clock, events, log, acks=acks, rate=0.0).run()
    assert clock.sleeps == [] and stats.timeouts == 0 and stats.clocks == 5
    assert acks.latest_ns == 1_040 * MS and "lock-step on /twin/status" in log.info[0]
    assert stats.messages == 6 and stats.passes == 1 and not stats.interrupted


def test_lockstep_timeout_warns_once_resends_the_clock_and_moves_on(tmp_path):
    plan, clock, events, log = _bag(tmp_path / "b.mcap", (0, 10), ("/a", "/a")), FakeClock(tick_s=0.1), [], Log()
    acks = AckTracker(clock=clock)
    player = _player(plan, clock, events, log, acks=acks, rate=0.0, ack=False, lockstep_timeout_s=1.0)
    stats = player.run()
    assert stats.timeouts == 2 and len(log.warning) == 1
    assert log.warning[0].startswith("lock-step: no acknowledgement of t = 1.000000 s on /twin/status within 1 s "
                                     "(last reported: none)")
    clocks = [e[1] for e in events if e[0] == "clock"]
    assert clocks.count(1_000 * MS) >= 2 and clocks.count(1_010 * MS) >= 2     # re-sent every 0.5 s while waiting
    assert stats.clocks == 2 and player.summary().endswith(", 2 ack timeouts")


def test_lockstep_needs_the_clock(tmp_path):
    plan = _bag(tmp_path / "b.mcap")
    with pytest.raises(ValueError, match="lock-step"):
        Player(plan, lambda m: None, None, rate=0.0)


def test_loop_starts_again_and_forgets_old_acknowledgements(tmp_path):
    plan, clock, events, log = _bag(tmp_path / "b.mcap"), FakeClock(), [], Log()
    acks = AckTracker(clock=clock)
    passes = []
    player = _player(plan, clock, events, log, acks=acks, rate=0.0, loop=True,
                     alive=lambda: len([e for e in events if e[0] == "clock"]) < 12)
    orig_reset = acks.reset
    acks.reset = lambda: (passes.append(acks.latest_ns), orig_reset())
    stats = player.run()
    assert passes == [None, 1_040 * MS, 1_040 * MS]            # each pass starts with no acknowledgement
    assert stats.passes == 2 and stats.interrupted and stats.clocks == 12
    assert stats.bag_s == pytest.approx(2 * 0.04 + 0.01)
    assert "looping" in log.info[0]


def test_a_slice_of_the_bag(tmp_path):
    _bag(tmp_path / "b.mcap")
    plan = open_plan(tmp_path / "b.mcap", start_offset_s=0.01, duration_s=0.02)
    clock, events, log = FakeClock(), [], Log()
    stats = _player(plan, clock, events, log, rate=1.0).run()
    assert [e[1] for e in events if e[0] == "clock"] == [1_010 * MS, 1_020 * MS, 1_030 * MS]
    assert stats.messages == 4 and clock.now == pytest.approx(100.02)


def test_progress_every_ten_percent():
    class Plan:
        start_ns, end_ns, bag_start_ns = 5_000 * MS, 105_000 * MS, 0
    p = Progress(Plan())
    lines = [line for t in range(5_000, 105_001, 250) if (line := p.update(t * MS))]
    assert len(lines) == 10 and lines[0] == "progress 10% (t = 15.0 s)" and lines[-1].startswith("progress 100%")


def test_status_reader_exact_stamp_and_matched_inputs():
    label = "sim_time_s, ticks, late_ticks, inputs_received, sim_time_sec, sim_time_nanosec, matched_inputs"
    r = StatusReader()
    assert r.reports_matched is None
    t_ns = 1_700_000_000_123_456_789                  # wall-clock stamp: data[0] in float s is not exact
    ack, warning = r.read(label, [t_ns * 1e-9, 5, 0, 3, 1_700_000_000, 123_456_789, 2])
    assert ack == t_ns and warning is None and r.matched == 2 and r.reports_matched
    assert r.read(label, [-1.0, 0, 0, 0, 0, 0, 3])[0] == 0 and r.matched == 3
    assert r.read(label, []) == (None, None)


def test_status_reader_falls_back_to_data0_and_warns_once_on_an_odd_label():
    r = StatusReader()
    ack, warning = r.read("time, x", [1.25, 7.0])
    assert ack == 1_250_000_000 and "does not start with 'sim_time_s'" in warning
    assert r.read("time, x", [1.5])[1] is None and r.reports_matched is False and r.matched is None


def test_poll_reports_and_times_out():
    clock, reports = FakeClock(now=0.0), []                 # binary-exact steps: elapsed times compare exactly
    assert poll(lambda t: t >= 0.5, 10.0, clock=clock, sleep=clock.sleep, period_s=0.125) == 0.5
    assert poll(lambda t: False, 1.0, clock=clock, sleep=clock.sleep, period_s=0.125, report=reports.append,
                report_every_s=0.25) is None
    assert reports == [0.25, 0.5, 0.75]
    assert poll(lambda t: False, 10.0, clock=clock, sleep=clock.sleep, alive=lambda: False) is None
