"""The live loop without ROS (rotor_twin.twin.loop): inputs, silence, fallback, late ticks, clocks, recovery.

Everything a running twin_node decides is decided here, with time passed in, so these tests drive
it tick by tick with made-up clocks; the ROS tests only show what needs DDS.
"""
import dataclasses

import numpy as np
import pytest

from rotor_twin.config.params import defaults
from rotor_twin.monitor.levels import OK, STALE, WARN
from rotor_twin.twin.build import build_twin
from rotor_twin.twin.core import TwinCore
from rotor_twin.twin.health import TwinHealth
from rotor_twin.twin.loop import LiveLoop
from rotor_twin.twin.settings import PARAMS, validate

MS = 1_000_000                  # ns
RPM = np.pi / 30
STAMP0 = 1_700_000_000_000_000_000


class Sink:
    """Records what the loop hands over (a rotor_twin.twin.sink.LoopSink)."""

    def __init__(self):
        self.outputs, self.damage, self.inputs, self.clocks, self.acks, self.warnings = [], [], [], [], [], []

    def output(self, t_ns, out, peaks):
        assert np.isfinite(out.forces_n).all() and (peaks is None or np.isfinite(peaks).all())
        self.outputs.append((t_ns, out.forces_n.copy(), None if peaks is None else peaks.copy(), out.steps))

    def damage(self, t_ns, report, channels):
        self.damage.append(t_ns)

    def input(self, item, t_ns):
        self.inputs.append((item, t_ns))

    def clock(self, item, t_ns):
        self.clocks.append(t_ns)

    def status(self, t_ns, values, record):
        self.acks.append((t_ns, record))
        self.status_values = tuple(values)

    def warn(self, message):
        self.warnings.append(message)


@pytest.fixture(scope="module")
def twin(spec, tmp_path_factory):
    s = validate({**defaults(PARAMS), "cache_dir": str(tmp_path_factory.mktemp("cache")), "fatigue.enabled": False})
    return s, build_twin(spec, s)


def follow(twin, sim_time=False, **changes):
    s, tw = twin
    s = dataclasses.replace(s, **changes)
    core = TwinCore(tw.model, s.dt_s, s.max_speed_rpm * RPM)
    health = TwinHealth(s, tw.bearing_names, tw.forecast_speeds_rad_s, tw.forecast_amplitude_n, sim_time=sim_time)
    sink = Sink()
    return LiveLoop(core, health, s, sink, sim_time=sim_time, stamp0_ns=STAMP0), sink


def plant(spec, twin, controller, sim_time=False):
    s, tw = twin
    s = dataclasses.replace(s, mode="plant", controller=controller)
    core = TwinCore(tw.model, s.dt_s, s.max_speed_rpm * RPM, driveline=spec, mode="plant")
    health = TwinHealth(s, tw.bearing_names, tw.forecast_speeds_rad_s, tw.forecast_amplitude_n, sim_time=sim_time)
    sink = Sink()
    return LiveLoop(core, health, s, sink, sim_time=sim_time, stamp0_ns=STAMP0), sink


def status(loop, name, wall_ns):
    return next(st for st in loop.statuses(wall_ns) if st[0].endswith(name))


def wall_ticks(loop, k0, k1, period_ns=10 * MS):
    for k in range(k0, k1):
        loop.tick(k * period_ns, k * period_ns)
        loop.finish(k * period_ns + 100_000)


def test_wall_time_ticks_integrate_what_is_due_and_stamp_ros_time(twin):
    loop, sink = follow(twin)
    loop.offer("speed", 8.6 * RPM, now_ns=0, item="speed msg")
    assert sink.inputs == [("speed msg", STAMP0)]               # recorded with its ROS-time stamp
    wall_ticks(loop, 1, 101)
    assert [o[0] for o in sink.outputs] == [STAMP0 + k * 10 * MS for k in range(1, 101)]
    assert {o[3] for o in sink.outputs} == {20}                   # 0.5 ms steps, 100 Hz
    assert np.abs(sink.outputs[-1][1]).max() > 0
    # peaks and (on wall time) the status at peaks_rate_hz: every 10th output
    assert [i for i, o in enumerate(sink.outputs) if o[2] is not None] == list(range(0, 100, 10))
    assert [a[0] for a in sink.acks] == [STAMP0 + k * 10 * MS for k in range(1, 101, 10)]
    assert loop.ticks == 100 and loop.outputs == 100 and loop.late == 0
    assert loop.status_values(sink.acks[-1][0], 1)[1:4] == (100, 0, 1)


def test_bad_inputs_are_rejected_and_the_last_good_one_held(twin):
    loop, sink = follow(twin)
    loop.offer("speed", 8.0 * RPM, now_ns=0)
    for bad in (float("nan"), -1.0, 1e3, float("inf")):
        loop.offer("speed", bad, now_ns=5 * MS)
        assert loop.speed == pytest.approx(8.0 * RPM)
    wall_ticks(loop, 1, 11)
    name, level, message, values = status(loop, "input shaft_speed", 100 * MS)
    assert level == WARN and "rejected" in message and values["rejected_nan"] == "2"
    assert values["rejected_below"] == "1" and values["rejected_above"] == "1"
    assert all(np.isfinite(o[1]).all() for o in sink.outputs)


def test_silence_goes_stale_and_the_twin_keeps_running(twin):
    loop, sink = follow(twin)
    assert status(loop, "input shaft_speed", 0)[1] == STALE            # nothing received yet
    wall_ticks(loop, 1, 11)
    assert loop.speed is None and len(sink.outputs) == 10              # runs at rest meanwhile
    loop.offer("speed", 5.0 * RPM, now_ns=100 * MS)
    wall_ticks(loop, 11, 21)
    assert status(loop, "input shaft_speed", 200 * MS)[1] == OK
    wall_ticks(loop, 21, 200)                                          # 1.8 s of silence > 0.5 s timeout
    name, level, message, _ = status(loop, "input shaft_speed", 2_000 * MS)
    assert level == STALE and "holding" in message
    assert loop.core.omega_rad_s == pytest.approx(5.0 * RPM) and len(sink.outputs) == 199


def test_late_ticks_are_counted_and_lose_no_simulated_time(twin):
    loop, sink = follow(twin)
    loop.offer("speed", 8.6 * RPM, now_ns=0)
    wall_ticks(loop, 1, 51)
    loop.tick(537 * MS, 537 * MS)           # 37 ms after the previous tick: late (> 1.5 periods)
    loop.finish(538 * MS)
    assert loop.late == 1 and sink.outputs[-1][3] == 74 and loop.core.t_ns == 537 * MS
    loop.tick(547 * MS, 547 * MS)
    assert loop.late == 1 and sink.outputs[-1][3] == 20
    name, level, message, values = status(loop, "loop", 548 * MS)
    assert values["late"] == "1" and values["ticks"] == "51" and "1 late" in message   # (the last not finished)


@pytest.mark.parametrize("controller", ["external", "external_with_fallback"])
def test_external_commands_and_the_fallback(spec, twin, controller):
    loop, sink = plant(spec, twin, controller)
    assert loop.commands(0) == (None, None)                          # built-in until a command came
    loop.offer("torque", 4e6, now_ns=0)
    loop.offer("pitch", 0.05, now_ns=0)
    assert loop.commands(100 * MS) == (4e6, 0.05)
    loop.offer("torque", -1.0, now_ns=200 * MS)                      # rejected: the last good one held
    assert loop.commands(300 * MS) == (4e6, 0.05)
    stale = loop.commands(600 * MS)                                  # 0.6 s > command_timeout_s 0.5 s
    assert stale == ((None, None) if controller == "external_with_fallback" else (4e6, 0.05))
    wall_ticks(loop, 1, 101)
    assert len(sink.outputs) == 100 and all(np.isfinite(o[1]).all() for o in sink.outputs)


def test_builtin_controller_ignores_commands(spec, twin):
    loop, _ = plant(spec, twin, "builtin")
    loop.offer("torque", 4e6, now_ns=0)
    assert loop.commands(10 * MS) == (None, None)


def test_a_non_finite_state_restarts_the_twin_and_publishes_nothing(twin):
    loop, sink = follow(twin)
    loop.offer("speed", 8.6 * RPM, now_ns=0)
    wall_ticks(loop, 1, 11)
    loop.core.shaft.x[0] = np.nan
    wall_ticks(loop, 11, 12)
    assert len(sink.outputs) == 10                                   # the NaN tick emitted nothing
    name, level, message, _ = status(loop, "model", 111 * MS)
    assert level != OK and "non-finite" in message
    wall_ticks(loop, 12, 21)
    assert len(sink.outputs) == 19 and np.isfinite(loop.core.shaft.x).all()


def test_resume_holds_the_state_and_skips_the_pause(twin):
    """A managed node activated again: the pause is not integrated and the next tick is not late."""
    loop, sink = follow(twin)
    loop.offer("speed", 8.6 * RPM, now_ns=0)
    wall_ticks(loop, 1, 51)
    x = loop.core.shaft.x.copy()
    loop.resume(4_503 * MS)                                           # 4 s of pause
    assert loop.core.t_ns == 4_503 * MS - 4_503 * MS % loop.core.dt_ns
    np.testing.assert_array_equal(loop.core.shaft.x, x)
    loop.tick(4_510 * MS, 4_510 * MS)
    assert sink.outputs[-1][3] == 7 * MS // loop.core.dt_ns and loop.late == 0


def test_the_status_reports_the_matched_inputs_the_node_gives(twin):
    loop, sink = follow(twin, sim_time=True)
    loop.set_matched_inputs(2)
    assert loop.idle_status() and sink.acks[-1] == (0, False)         # before the first /clock: -1 s
    assert sink.status_values == (-1.0, 0, 0, 0, -1, 0, 2, 0)
    sim_tick(loop, 2_500 * MS, 1)
    assert not loop.idle_status() and sink.acks[-1] == (2_500 * MS, True)
    assert sink.status_values == (2.5, 1, 0, 0, 2, 500_000_000, 2, 1)


def sim_tick(loop, t_ns, source_ns, wall_ns=None):
    r = loop.tick(t_ns, source_ns if wall_ns is None else wall_ns, source_ns)
    loop.finish(source_ns + 1000)
    return r


def test_sim_time_outputs_fall_on_the_publish_grid_whatever_the_clock_rate(twin):
    """/clock every 50 ms: an output at every 10 ms instant of sim time, each stamped with its own time."""
    loop, sink = follow(twin, sim_time=True)
    t0 = 5_000 * MS
    loop.offer("speed", 8.6 * RPM, source_ns=1, item="s0")
    sim_tick(loop, t0, 2)
    for k in range(1, 21):
        sim_tick(loop, t0 + k * 50 * MS, 2 + k)
    stamps = [o[0] for o in sink.outputs]
    assert stamps == [t0 + k * 10 * MS for k in range(0, 101)]
    assert [a[0] for a in sink.acks] == [t0 + k * 50 * MS for k in range(21)] and all(r for _, r in sink.acks)
    assert sink.clocks == [a[0] for a in sink.acks]
    assert sink.inputs == [("s0", t0)]                               # recorded with its /clock's stamp


def test_sim_time_inputs_belong_to_the_clock_published_after_them(twin):
    loop, sink = follow(twin, sim_time=True)
    sim_tick(loop, 0, 10)
    loop.offer("speed", 3.0 * RPM, source_ns=15, item="a")            # published before /clock(10 ms) ...
    loop.offer("speed", 6.0 * RPM, source_ns=25, item="b")            # ... and before /clock(20 ms)
    sim_tick(loop, 10 * MS, 20)
    assert loop.speed == pytest.approx(3.0 * RPM)
    sim_tick(loop, 20 * MS, 30)
    assert loop.speed == pytest.approx(6.0 * RPM)
    assert sink.inputs == [("a", 10 * MS), ("b", 20 * MS)]


def test_sim_time_resent_backwards_and_restarted_clocks(twin):
    loop, sink = follow(twin, sim_time=True)
    for k in range(0, 11):
        sim_tick(loop, k * 10 * MS, 100 + k)
    n_out = len(sink.outputs)
    sim_tick(loop, 100 * MS, 200)                                     # re-sent stamp: acknowledged, not recorded
    assert sink.acks[-1] == (100 * MS, False) and len(sink.outputs) == n_out
    sim_tick(loop, 50 * MS, 201)                                      # backwards once: skipped
    assert loop.core.t_ns == 100 * MS and sink.acks[-1][0] == 100 * MS and len(sink.outputs) == n_out
    for k in range(1, 12):                                            # a restarted clock (a looped bag)
        sim_tick(loop, k * 5 * MS, 300 + k)
    assert loop.core.t_ns < 100 * MS and sink.outputs[-1][0] < 100 * MS
    name, level, message, _ = status(loop, "sim clock", 400)
    assert level == WARN and "restart" in message


def test_sim_time_jump_beyond_catch_up_publishes_on_from_the_target(twin):
    loop, sink = follow(twin, sim_time=True)
    sim_tick(loop, 0, 1)
    sim_tick(loop, 3_600_000 * MS, 2)                                 # an hour ahead
    assert loop.core.resets == 1 and loop.core.t_ns == 3_600_000 * MS
    assert sink.outputs[-1][0] == 3_600_000 * MS
    assert len(sink.outputs) <= 2 + loop.core.max_steps * loop.core.dt_ns // loop.period_ns


class RecordingSink(Sink):
    """Also keeps the peaks, modal states and fatigue reports."""

    def __init__(self):
        super().__init__()
        del self.damage                          # the method below, not Sink's list
        self.states, self.reports = [], []

    def output(self, t_ns, out, peaks):
        super().output(t_ns, out, peaks)
        self.states.append(np.concatenate([out.q, out.qdot]))

    def damage(self, t_ns, report, channels):
        self.reports.append((report.t_s, report.values.copy(), report.run_s, report.window_covered_s))


def test_a_twin_at_rest_publishes_what_integrating_every_step_would(spec, twin):
    """At rest the twin holds a proven fixed point without the kernel, the envelope and the fatigue
    counter skip repeats: forces, peaks, modal states, damage and diagnostics are unchanged, bit for
    bit, against a twin that forgets the proof before every tick (so integrates every step)."""
    from rotor_twin.twin.fatigue_hook import TwinFatigue
    s, tw = twin
    s = dataclasses.replace(s, fatigue_enabled=True, fatigue_window_s=4.0, fatigue_window_blocks=4)
    loops = []
    for _ in range(2):
        core = TwinCore(tw.model, s.dt_s, s.max_speed_rpm * RPM)
        health = TwinHealth(s, tw.bearing_names, tw.forecast_speeds_rad_s, tw.forecast_amplitude_n)
        fatigue = TwinFatigue(spec, s, tw.bearing_names, s.dt_s)
        loops.append(LiveLoop(core, health, s, RecordingSink(), fatigue=fatigue, stamp0_ns=STAMP0))
    fast, ref = loops
    plan = [0.0] * 100 + [8.6 * RPM] * 300 + [0.0] * 2000 + [3.0 * RPM] * 100 + [0.0] * 50   # 100 Hz ticks
    at_rest = 0
    for k, w in enumerate(plan, start=1):
        for loop in loops:
            if loop is ref:
                loop.core.shaft._rest = None
            loop.offer("speed", w, k * 10 * MS - 5 * MS)
            loop.tick(k * 10 * MS, k * 10 * MS)
            loop.finish(k * 10 * MS + MS)
        at_rest += fast.core.shaft.at_rest
    a, b = fast.sink, ref.sink
    assert len(a.outputs) == len(b.outputs) == len(plan) and len(a.reports) == len(b.reports) > 20
    for (ta, fa, pa, na), (tb, fb, pb, nb) in zip(a.outputs, b.outputs):
        assert (ta, na) == (tb, nb)
        np.testing.assert_array_equal(fa, fb)
        np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(np.array(a.states), np.array(b.states))
    for ra, rb in zip(a.reports, b.reports):
        assert (ra[0], ra[2], ra[3]) == (rb[0], rb[2], rb[3])
        np.testing.assert_array_equal(ra[1], rb[1])
    assert [x[:3] for x in fast.statuses(0)] == [x[:3] for x in ref.statuses(0)]
    assert at_rest > 100 + 500 and ref.core.shaft.rest_steps == 0     # held about 12 s after the stop
