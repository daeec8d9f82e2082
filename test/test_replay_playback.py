"""rotor_twin.replay.playback: the ROS-free planning, pacing and lock-step bookkeeping of replay_node."""
import threading
import time

import pytest

from rotor_twin.replay import BagError, BagWriter, RawMessage
from rotor_twin.replay.playback import AckTracker, Pacer, group_by_time, open_plan
from rotor_twin.resources import example_path

F64 = "std_msgs/msg/Float64"


def _bag(path, times_ns=(0, 10, 10, 20, 30), topics=("/a", "/b", "/a", "/a", "/b")):
    with BagWriter(path, flush_period_s=None) as bag:
        bag.write("/clock", "rosgraph_msgs/msg/Clock", {}, log_time_ns=0)
        for i, (t, topic) in enumerate(zip(times_ns, topics)):
            bag.write(topic, F64, {"data": float(i)}, log_time_ns=t)
    return path


def test_group_by_time_keeps_file_order_within_a_time():
    msgs = [RawMessage("/a", 0, b"1"), RawMessage("/b", 0, b"2"), RawMessage("/a", 5, b"3"), RawMessage("/b", 7, b"4")]
    assert [(t, [m.data for m in g]) for t, g in group_by_time(msgs)] == [(0, [b"1", b"2"]), (5, [b"3"]), (7, [b"4"])]
    assert list(group_by_time([])) == []


def test_plan_selects_every_topic_but_clock_and_counts_groups(tmp_path):
    plan = open_plan(_bag(tmp_path / "b.mcap"))
    assert plan.topics == {"/a": F64, "/b": F64}
    assert (plan.message_count, plan.group_count, plan.start_ns, plan.end_ns) == (5, 4, 0, 30)
    assert [(t, [m.topic for m in g]) for t, g in plan.groups()] == [(0, ["/a"]), (10, ["/b", "/a"]), (20, ["/a"]),
                                                                     (30, ["/b"])]


def test_plan_window_is_inclusive_and_measured_from_the_bag_start(tmp_path):
    path = _bag(tmp_path / "b.mcap")
    plan = open_plan(path, ["/a"], start_offset_s=10e-9, duration_s=10e-9)
    assert [t for t, _ in plan.groups()] == [10, 20] and plan.message_count == 2
    assert plan.duration_s == pytest.approx(10e-9)


def test_plan_streams_when_over_the_memory_budget(tmp_path):
    path = _bag(tmp_path / "b.mcap")
    cached, streamed = open_plan(path), open_plan(path, memory_budget_bytes=0)
    assert streamed._cached is None and cached._cached is not None
    assert list(streamed.groups()) == list(cached.groups())
    assert list(streamed.groups()) == list(cached.groups())   # a loop reads it again


@pytest.mark.parametrize("kwargs, message", [
    ({"topics": ["/nope"]}, "topic '/nope' is not in {}; available topics: /a, /b, /clock"),
    ({"start_offset_s": 1.0}, "no messages on /a, /b from 1 s after the start of {} (it spans 0.000 s)"),
    ({"start_offset_s": -1.0}, "start_offset_s: must be a finite number >= 0 [s], not -1.0"),
    ({"duration_s": float("nan")}, "duration_s: must be a finite number >= 0 [s], not nan"),
])
def test_plan_errors_are_one_line(tmp_path, kwargs, message):
    path = _bag(tmp_path / "b.mcap")
    with pytest.raises(BagError) as err:
        open_plan(path, **kwargs)
    assert str(err.value) == message.format(path)


def test_plan_of_a_bag_with_only_clock_is_refused(tmp_path):
    with BagWriter(tmp_path / "c.mcap") as bag:
        bag.write("/clock", "rosgraph_msgs/msg/Clock", {}, log_time_ns=0)
    with pytest.raises(BagError, match="has no topics to replay besides /clock"):
        open_plan(tmp_path / "c.mcap")


def test_plan_of_the_packaged_bag():
    plan = open_plan(example_path("paper_wind.mcap"))
    assert list(plan.topics) == ["/wind_speed", "/shaft_speed"]
    assert (plan.message_count, plan.group_count, plan.duration_s) == (20002, 10001, 100.0)


class FakeClock:
    """A clock whose sleep overshoots by a fixed amount, like a real one but exactly."""

    def __init__(self, overshoot_s=2e-4):
        self.now, self.overshoot_s, self.sleeps = 100.0, overshoot_s, []

    def __call__(self):
        return self.now

    def sleep(self, s):
        self.sleeps.append(s)
        self.now += s + self.overshoot_s


def test_pacer_deadlines_do_not_drift_with_sleep_overshoot():
    clock = FakeClock()
    pacer = Pacer(2.0, clock=clock, sleep=clock.sleep)
    pacer.start(1_000_000_000)
    for k in range(1, 1001):                    # 1000 messages, 10 ms of bag apart, at 2x
        lateness = pacer.wait(1_000_000_000 + k * 10_000_000)
        assert lateness == pytest.approx(2e-4)  # each one only one overshoot late, never more
    assert clock.now == pytest.approx(100.0 + 1000 * 0.005 + 2e-4)
    assert pacer.late_count == 0 and pacer.max_lateness_s == pytest.approx(2e-4)


def test_pacer_releases_late_messages_at_once_and_counts_them():
    clock = FakeClock(overshoot_s=0.0)
    pacer = Pacer(1.0, clock=clock, sleep=clock.sleep)
    pacer.start(0)
    clock.now += 0.5                            # the process stalled for 0.5 s
    assert pacer.wait(100_000_000) == pytest.approx(0.4) and clock.sleeps == []
    assert pacer.late_count == 1
    with pytest.raises(ValueError, match="rate must be > 0"):
        Pacer(0.0)


def test_ack_tracker_waits_for_a_later_report_and_times_out():
    t = 1_700_000_000_050_000_000                    # wall-clock ROS time: integer ns, exact
    acks = AckTracker()
    assert not acks.wait_for(0, 0.01)                # nothing reported yet
    timer = threading.Timer(0.05, acks.update, args=(t,))
    timer.start()
    t0 = time.monotonic()
    assert acks.wait_for(t, 5.0) and 0.04 < time.monotonic() - t0 < 2.0
    timer.join()
    assert not acks.wait_for(t + 1, 0.01)            # one ns short is not acknowledged
    assert acks.wait_for(t - 500_000, 0.0)           # a report past t counts
    acks.update(t - 500_000)                         # the latest report counts, not the largest
    assert not acks.wait_for(t, 0.01)
    acks.reset()
    assert acks.latest_ns is None and acks.reports == 2


def test_ack_tracker_pokes_while_waiting_and_stops_when_not_alive():
    acks, pokes = AckTracker(), []
    assert not acks.wait_for(10**9, 0.25, poke=lambda: pokes.append(time.monotonic()), poke_period_s=0.05)
    assert 3 <= len(pokes) <= 5
    t0 = time.monotonic()
    assert not acks.wait_for(10**9, 10.0, alive=lambda: time.monotonic() - t0 < 0.05)
    assert time.monotonic() - t0 < 1.0
