"""twin_node with real rclpy across processes (issue 4).

Every test has its own ROS_DOMAIN_ID; discovery stays on loopback; the twin runs as a child
process (``python -m rotor_twin.entry twin_node``) and the test talks to it from a Peer node.
"""
import math
import os
import signal
import time

import numpy as np
import pytest
from ros_util import Peer, fresh_domain_id, wait_until
from twin_util import TwinProbe, start_entry, stop

from rotor_twin.config import load_model
from rotor_twin.driveline import simulate_driveline
from rotor_twin.replay import BagReader
from rotor_twin.resources import config_path, example_path
from rotor_twin.sim.io import load_wind_source
from rotor_twin.sim.transient import simulate

RPM = math.pi / 30
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@pytest.fixture
def domain_id():
    return fresh_domain_id()


def _qos():
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class Driver:
    """Publishes /clock and shaft speed in lock-step with the twin (waits for its acknowledgement)."""

    def __init__(self, peer, probe, clock=True):
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64
        self.speed_pub = peer.node.create_publisher(Float64, "/shaft_speed", _qos())
        self.clock_pub = peer.node.create_publisher(Clock, "/clock", _qos()) if clock else None
        self.probe, self.Float64, self.Clock = probe, Float64, Clock

    def wait_matched(self, timeout_s=30.0):
        wait_until(lambda: self.speed_pub.get_subscription_count() > 0 and
                   (self.clock_pub is None or self.clock_pub.get_subscription_count() > 0), timeout_s,
                   "twin subscribed")

    def speed(self, value):
        self.speed_pub.publish(self.Float64(data=float(value)))

    def clock(self, t_s, wait=True):
        """Publish /clock(t); with ``wait``, re-send it every 0.5 s until the twin acknowledges it
        (the first stamps can reach rclpy's TimeSource subscription before the twin's tick
        subscription is matched, as replay_node also allows for)."""
        from builtin_interfaces.msg import Time
        ns = int(round(t_s * 1e9))
        msg = self.Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
        self.clock_pub.publish(msg)
        if wait:
            last = [time.monotonic()]

            def acked():
                if (self.probe.sim_time() or -1.0) >= t_s - 1e-9:
                    return True
                if time.monotonic() - last[0] > 0.5:
                    self.clock_pub.publish(msg)
                    last[0] = time.monotonic()
                return False

            wait_until(acked, 10.0, f"twin acknowledged t = {t_s}")


def start_twin(domain_id, tmp_path, **params):
    base = {"dof": 20, "diagnostics_rate_hz": 10.0}
    base.update(params)
    return start_entry("twin_node", domain_id, base, log_path=tmp_path / "twin.log")


def peak_abs(res):
    return np.maximum(res.peak_max_n, -res.peak_min_n)


@pytest.mark.parametrize("method,dof", [("sde", 20), ("cm", 40)])
def test_lockstep_replay_matches_simulate(domain_id, tmp_path, method, dof):
    """Offline validation: paper scenario bag -> replay_node (lock-step) -> twin_node (plant mode,
    SDE 20 modes or 40 complex-mode states, sim time) gives the bearing-2 peak forces of
    `simulate --method <method> --dof <dof>`."""
    from fatigue_util import check_online_fatigue, fatigue_params
    rec = tmp_path / "twin.mcap"
    twin = start_twin(domain_id, tmp_path, use_sim_time=True, mode="plant", dt_s=1e-3, record_file=str(rec),
                      method=method, dof=dof, **fatigue_params(tmp_path))
    # a twin building its model from a cold cache (cm: a few eigen-solves of the full model) takes
    # longer than replay_node's default 10 s wait for its status publisher on a busy machine
    replay = start_entry("replay_node", domain_id, {"rate": 0.0, "topics": ["/wind_speed"],
                                                    "wait_for_subscribers_s": 120.0},
                         log_path=tmp_path / "replay.log")
    try:
        assert replay.wait(360) == 0, (tmp_path / "replay.log").read_text()
    finally:
        stop(replay)
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()
    spec = load_model(config_path("turbine_10mw.yaml"))
    wind, t_end = load_wind_source(example_path("paper_wind.mcap"))
    ref = simulate(spec, method, dof, wind, t_end_s=t_end, dt_s=1e-3, elastic=False)
    bag = BagReader(rec)
    peaks = np.array([(m.message.wrench.force.x, m.message.wrench.force.y)
                      for m in bag.messages(["/bearing_force_peaks/bearing_2"])])
    np.testing.assert_allclose(peaks.max(axis=0), peak_abs(ref)[2:4], rtol=0.005)
    speed = np.array([m.message.data for m in bag.messages(["/shaft_speed"])])
    assert abs(speed.max() - ref.omega_rad_s.max()) < 0.001 * ref.omega_rad_s.max()
    assert "0 ack timeouts" in (tmp_path / "replay.log").read_text()
    check_online_fatigue(rec, ref, spec, tmp_path, t_end)     # issue 11: online DEL = simulate's, within 0.5 %


def test_bad_inputs_are_rejected_reported_and_never_published(domain_id, tmp_path):
    """NaN, inf, negative and > 3x rated speeds, a burst of 10 000 messages, and silence."""
    twin = start_twin(domain_id, tmp_path, speed_timeout_s=0.3)
    try:
        with Peer(domain_id) as peer:
            probe = TwinProbe(peer)
            drv = Driver(peer, probe, clock=False)
            drv.wait_matched()
            name = "rotor_twin: input shaft_speed"
            probe.wait_diag(name, lambda r: r[0] == STALE, 20.0, "STALE before any speed")
            for _ in range(20):
                drv.speed(0.9)
                time.sleep(0.01)
            probe.wait_diag(name, lambda r: r[0] == OK, 5.0, "speed accepted")
            cases = [(float("nan"), "rejected_nan"), (float("inf"), "rejected_nan"), (-1.0, "rejected_below"),
                     (3.2 * 8.566 * RPM, "rejected_above")]    # > 3 x rated (8.566 rpm)
            for value, key in cases:
                before = int((probe.last_diag(name)[2].get(key)) or 0)
                drv.speed(value)
                drv.speed(0.9)
                r = probe.wait_diag(name, lambda r, k=key, b=before: int(r[2].get(k, 0)) > b, 5.0, f"{key} counted")
                assert r[0] == WARN and "rejected" in r[1], r
            assert "absurd" in probe.last_diag(name)[1]
            # a burst: the twin keeps publishing (its rate under load is measured by bench-twin, not here)
            ticks0 = probe.ticks()
            for _ in range(10000):
                drv.speed(0.9)
            wait_until(lambda: probe.ticks() > ticks0 + 20, 10.0, "ticks continue through the burst")
            # silence -> STALE, outputs continue
            probe.wait_diag(name, lambda r: r[0] == STALE, 5.0, "STALE after silence")
            ticks1 = probe.ticks()
            wait_until(lambda: probe.ticks() > ticks1 + 20, 5.0, "ticks continue while stale")
            for b in probe.forces:
                f = probe.force_array(b)
                assert len(f) > 100 and np.all(np.isfinite(f)), b
            loop = probe.last_diag("rotor_twin: loop")
            assert loop is not None and float(loop[2]["rate_hz"]) > 80.0, loop
    finally:
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()


def test_out_of_order_clock_is_reported_and_survived(domain_id, tmp_path):
    twin = start_twin(domain_id, tmp_path, use_sim_time=True)
    try:
        with Peer(domain_id) as peer:
            probe = TwinProbe(peer)
            drv = Driver(peer, probe)
            drv.wait_matched()
            for k in range(1, 101):
                drv.speed(0.9)
                drv.clock(0.01 * k)
            drv.clock(0.5, wait=False)                     # out of order: 0.5 s after 1.0 s
            for k in range(101, 161):                      # time moves on (diagnostics run on sim time)
                drv.speed(0.9)
                drv.clock(0.01 * k)
            r = probe.wait_diag("rotor_twin: sim clock", lambda r: int(r[2].get("backwards", 0)) >= 1, 10.0,
                                "backwards stamp reported")
            assert r[0] == WARN and "backwards" in r[1]
            assert all(s[1] >= prev[1] - 1e-9 for prev, s in zip(probe.status, probe.status[1:]))
            assert np.all(np.isfinite(probe.force_array("bearing_2")))
    finally:
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()


def test_forecast_fires_before_the_exceedance_and_the_alarm_clears(domain_id, tmp_path):
    """Scripted run-up 3 -> 7 rpm at 0.5 rpm/s, hold, run-down: with a 20 kN warn limit the
    forecast (from the steady-state response over speed and the speed trend) warns first, the
    exceedance alarm raises later, and it clears with its hysteresis after the run-down."""
    twin = start_twin(domain_id, tmp_path, use_sim_time=True, **{
        "alarm.warn_force_n": [20000.0], "alarm.error_force_n": [60000.0], "alarm.on_delay_s": 0.1,
        "alarm.off_delay_s": 0.5, "alarm.hysteresis": 0.1, "predict.horizon_s": 20.0})
    profile = [(0.0, 3.0), (8.0, 7.0), (10.0, 7.0), (16.0, 4.0), (22.0, 4.0)]
    try:
        with Peer(domain_id) as peer:
            probe = TwinProbe(peer)
            drv = Driver(peer, probe)
            drv.wait_matched()
            for k in range(1, 2201):
                t = 0.01 * k
                drv.speed(np.interp(t, *zip(*profile)) * RPM)
                drv.clock(t)
            time.sleep(0.2)
    finally:
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()

    def first(pred):
        for _, stamp, rows in probe.diag:
            if pred(rows):
                return stamp
        return None

    def exceeded(rows):
        return any(rows[n][0] >= WARN for n in rows if n.startswith("rotor_twin: exceedance"))

    t_forecast = first(lambda rows: rows.get("rotor_twin: forecast", (0,))[0] == WARN)
    t_exceed = first(exceeded)
    assert t_forecast is not None and t_exceed is not None, probe.diag[-1]
    assert t_forecast < t_exceed - 1.0, (t_forecast, t_exceed)
    msg = next(rows["rotor_twin: forecast"][1] for _, s, rows in probe.diag if s == t_forecast)
    assert "forecast to exceed" in msg
    last = probe.diag[-1][2]
    assert not exceeded(last), {n: last[n] for n in last if "exceedance" in n}    # cleared after the run-down


def test_sigkill_while_recording_keeps_all_but_the_last_second(domain_id, tmp_path):
    rec = tmp_path / "killed.mcap"
    twin = start_twin(domain_id, tmp_path, record_file=str(rec), **{"record_flush_period_s": 1.0})
    with Peer(domain_id) as peer:
        probe = TwinProbe(peer)
        drv = Driver(peer, probe, clock=False)
        drv.wait_matched()
        wait_until(lambda: len(probe.force_array("bearing_2")) > 250, 20.0, "2.5 s of output")
        for _ in range(50):
            drv.speed(0.9)
        last_stamp = probe.force_array("bearing_2")[-1, 0]
        os.kill(twin.pid, signal.SIGKILL)
        twin.wait(10)
    bag = BagReader(rec, recover=True)
    stamps = [m.log_time_ns * 1e-9 for m in bag.messages(["/bearing_forces/bearing_2"])]
    assert bag.truncated and stamps
    assert stamps[-1] >= last_stamp - 1.0, (stamps[-1], last_stamp)
    assert np.all(np.diff(stamps) > 0)


def test_a_full_disk_stops_the_recording_not_the_twin(domain_id, tmp_path):
    """issue 8: record_file on a full device (a .mcap link to /dev/full: every write fails with
    ENOSPC).  The recording stops with ERROR on /diagnostics, naming the reason, and one ERROR line
    in the node's log (issue 18); the twin keeps publishing for 10 s, and exits 0 on SIGINT with no
    traceback."""
    rec = tmp_path / "full.mcap"
    rec.symlink_to("/dev/full")
    twin = start_twin(domain_id, tmp_path, record_file=str(rec), **{"record_flush_period_s": 0.2})
    name = "rotor_twin: recording"
    try:
        with Peer(domain_id) as peer:
            probe = TwinProbe(peer)
            drv = Driver(peer, probe, clock=False)
            drv.wait_matched()
            drv.speed(0.9)
            level, message, values = probe.wait_diag(name, lambda r: r[0] == ERROR, 30.0, "recording ERROR")
            assert "No space left on device" in message and "the twin runs on" in message, message
            n0, t0 = len(probe.force_array("bearing_2")), time.monotonic()
            wait_until(lambda: time.monotonic() - t0 >= 10.0, 15.0, "10 s after the recording failed")
            n1, t1 = len(probe.force_array("bearing_2")), time.monotonic()
            forces = probe.force_array("bearing_2")
            print(f"\nafter the recording failed: {(n1 - n0) / (t1 - t0):.1f} Hz of bearing forces over "
                  f"{t1 - t0:.1f} s; diagnostics: {message}")
            assert n1 - n0 > 100 and np.all(np.isfinite(forces[:, 1:]))    # still publishing, never NaN
            assert probe.last_diag(name)[0] == ERROR
            assert twin.poll() is None
    finally:
        code = stop(twin)
    log = (tmp_path / "twin.log").read_text()
    assert code == 0 and "Traceback" not in log, log
    stopped = [line for line in log.splitlines() if "recording stopped" in line]     # issue 18: said once
    assert len(stopped) == 1 and stopped[0].startswith("[ERROR]") and "No space left on device" in stopped[0], log


def test_controller_in_the_loop_reproduces_the_builtin_closed_loop(domain_id, tmp_path):
    """The built-in controllers in a separate process close the loop through twin_node (plant
    mode, external controller) on the paper scenario: the speed trace stays within 1 %."""
    rec = tmp_path / "cil.mcap"
    twin = start_twin(domain_id, tmp_path, use_sim_time=True, mode="plant", controller="external", dt_s=1e-3,
                      record_file=str(rec))
    ctrl = start_entry("controller_node", domain_id, {"use_sim_time": True}, log_path=tmp_path / "ctrl.log")
    replay = start_entry("replay_node", domain_id, {"rate": 0.0, "topics": ["/wind_speed"]},
                         log_path=tmp_path / "replay.log")
    try:
        assert replay.wait(300) == 0, (tmp_path / "replay.log").read_text()
    finally:
        stop(replay)
        stop(ctrl)
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()
    bag = BagReader(rec)
    got = [(m.log_time_ns * 1e-9, m.message.data) for m in bag.messages(["/shaft_speed"])]
    t, omega = np.array(got).T
    spec = load_model(config_path("turbine_10mw.yaml"))
    wind, _ = load_wind_source(example_path("paper_wind.mcap"))
    ref = simulate_driveline(spec, wind, 1e-3, 100.0)
    ref_omega = np.interp(t, ref.t_s, ref.omega_rad_s)
    assert np.abs(omega - ref_omega).max() < 0.01 * ref.omega_rad_s.max(), np.abs(omega - ref_omega).max()
    assert omega.max() > 10.5 * RPM


def test_parameters_are_checked_live(domain_id, tmp_path):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    twin = start_twin(domain_id, tmp_path)
    try:
        with Peer(domain_id) as peer:
            client = AsyncParameterClient(peer.node, "/twin_node")
            assert client.wait_for_services(timeout_sec=20.0)

            def set_(name, value):
                fut = client.set_parameters([Parameter(name, value=value)])
                wait_until(fut.done, 10.0, f"set {name}")
                return fut.result().results[0]

            bad = set_("alarm.hysteresis", 5.0)           # rejected by the descriptor's range
            assert not bad.successful and "alarm.hysteresis" in bad.reason and "0.9" in bad.reason
            odd = set_("alarm.warn_force_n", [1000.0, 2000.0, 3000.0])    # rejected by our validation
            assert not odd.successful and "give 1 value or 4 (one per bearing)" in odd.reason
            ro = set_("dt_s", 1e-4)
            assert not ro.successful and "restart" in ro.reason
            good = set_("alarm.warn_force_n", [1000.0])
            assert good.successful
            probe = TwinProbe(peer)
            drv = Driver(peer, probe, clock=False)
            drv.wait_matched()
            for _ in range(200):
                drv.speed(0.9)
                time.sleep(0.005)
            probe.wait_diag("rotor_twin: exceedance bearing_2", lambda r: r[0] >= WARN, 10.0, "the new limit applies")
    finally:
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()
