"""twin_lifecycle_node, the managed twin_node, driven by a plain rclpy lifecycle client (issue 18).

A Peer calls ``/twin_node/change_state`` and ``/twin_node/get_state`` (lifecycle_msgs) as
``ros2 lifecycle set`` does, and watches every output topic: nothing before activate (the output
publishers exist but are silent, twin/status is absent), outputs after, none while deactivated,
outputs again after a second activate; cleanup removes the twin's topics and shutdown ends the
process with status 0 and no traceback.  Silence is checked over an observation window of the
steady clock (as the full-disk test of test_twin_node does), with the subscriptions matched first,
and against the output stamps (ROS time).  On sim time, a lock-step replay_node started beside the
inactive twin waits for it (twin/status appears only on activate), then replays.
"""
import time

from ros_util import Peer, fresh_domain_id, wait_until
from twin_util import TwinProbe, start_entry, stop

WINDOW_S = 1.0          # silence observed for this long (100 ticks at 100 Hz, 10 diagnostics)
TOPICS = ("/bearing_forces/bearing_2", "/bearing_force_peaks/bearing_2", "/modal_states", "/diagnostics",
          "/bearing_damage")


class Lifecycle:
    """A plain lifecycle client: ChangeState and GetState of one node."""

    def __init__(self, node, name="/twin_node"):
        from lifecycle_msgs.srv import ChangeState, GetState
        self.ChangeState, self.GetState = ChangeState, GetState
        self.change = node.create_client(ChangeState, f"{name}/change_state")
        self.get = node.create_client(GetState, f"{name}/get_state")

    def wait_for_services(self, timeout_s=60.0):
        wait_until(lambda: self.change.service_is_ready() and self.get.service_is_ready(), timeout_s,
                   "the lifecycle services")

    def _call(self, client, request, timeout_s, what):
        fut = client.call_async(request)
        wait_until(fut.done, timeout_s, what)
        return fut.result()

    def state(self):
        return self._call(self.get, self.GetState.Request(), 10.0, "get_state").current_state.label

    def transition(self, transition_id, timeout_s=30.0):
        from lifecycle_msgs.msg import Transition
        req = self.ChangeState.Request(transition=Transition(id=transition_id))
        return self._call(self.change, req, timeout_s, f"transition {transition_id}").success


class Counter:
    """Counts the messages arriving on each topic, with their arrival times (steady clock)."""

    def __init__(self, node):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        types = {"/diagnostics": DiagnosticArray, "/modal_states": Float64MultiArray,
                 "/bearing_damage": Float64MultiArray}
        self.arrivals = {t: [] for t in TOPICS}
        self.subs = {t: node.create_subscription(types.get(t, WrenchStamped), t,
                                                 lambda m, t=t: self.arrivals[t].append(time.monotonic()), qos)
                     for t in TOPICS}

    def counts(self):
        return {t: len(v) for t, v in self.arrivals.items()}

    def matched(self):
        return all(sub.get_publisher_count() > 0 for sub in self.subs.values())


def observe_silence(counter, probe, node, what):
    """Over WINDOW_S: no message on any output topic, and twin/status has no publisher."""
    before = counter.counts()
    n_status = len(probe.status)
    t0 = time.monotonic()
    wait_until(lambda: time.monotonic() - t0 >= WINDOW_S, WINDOW_S + 5.0, f"{WINDOW_S} s {what}")
    assert counter.counts() == before, (what, before, counter.counts())
    assert len(probe.status) == n_status and node.count_publishers("/twin/status") == 0, what


def test_a_lifecycle_client_drives_the_twin_through_its_states(tmp_path):
    from lifecycle_msgs.msg import Transition
    domain_id = fresh_domain_id()
    log_path = tmp_path / "twin.log"
    twin = start_entry("twin_lifecycle_node", domain_id, {"dof": 20, "diagnostics_rate_hz": 10.0,
                                                          "fatigue.state_file": str(tmp_path / "fatigue.json")},
                       log_path=log_path)
    try:
        with Peer(domain_id) as peer:
            node = peer.node
            probe = TwinProbe(peer)
            counter = Counter(node)
            from std_msgs.msg import Float64
            speed = node.create_publisher(Float64, "/shaft_speed", 10)
            life = Lifecycle(node)
            life.wait_for_services()
            assert life.state() == "unconfigured"
            assert node.count_publishers("/bearing_forces/bearing_2") == 0        # no model, no twin topics

            assert life.transition(Transition.TRANSITION_CONFIGURE, timeout_s=300.0)     # a cold cache: minutes
            assert life.state() == "inactive"
            wait_until(counter.matched, 30.0, "the inactive twin's output publishers matched")
            wait_until(lambda: speed.get_subscription_count() > 0, 30.0, "the twin subscribed to shaft_speed")
            speed.publish(Float64(data=0.9))
            observe_silence(counter, probe, node, "configured, before activate")

            t_activate = time.time()
            assert life.transition(Transition.TRANSITION_ACTIVATE)
            assert life.state() == "active"
            wait_until(lambda: node.count_publishers("/twin/status") > 0, 30.0, "twin/status (ready) after activate")
            for _ in range(3):
                speed.publish(Float64(data=0.9))
            wait_until(lambda: all(n > 20 for t, n in counter.counts().items() if t not in (
                "/diagnostics", "/bearing_damage")) and counter.counts()["/diagnostics"] > 2 and len(probe.status) > 2,
                30.0, "outputs, diagnostics and status after activate")
            first = probe.force_array("bearing_2")[:, 0]
            assert first.min() >= t_activate, (first.min(), t_activate)            # nothing stamped before

            assert life.transition(Transition.TRANSITION_DEACTIVATE)
            t_deactivated = time.time()
            assert life.state() == "inactive"
            wait_until(lambda: node.count_publishers("/twin/status") == 0, 30.0, "twin/status withdrawn")
            for _ in range(3):
                speed.publish(Float64(data=0.9))
            observe_silence(counter, probe, node, "deactivated")

            n_forces = len(probe.force_array("bearing_2"))
            t_reactivate = time.time()
            assert life.transition(Transition.TRANSITION_ACTIVATE)
            assert life.state() == "active"
            wait_until(lambda: len(probe.force_array("bearing_2")) > n_forces + 20, 30.0, "outputs again")
            stamps = probe.force_array("bearing_2")[:, 0]
            assert not ((stamps > t_deactivated) & (stamps < t_reactivate)).any()  # none stamped while inactive
            assert stamps[n_forces:].min() >= t_reactivate

            assert life.transition(Transition.TRANSITION_DEACTIVATE)
            assert life.transition(Transition.TRANSITION_CLEANUP)
            assert life.state() == "unconfigured"
            wait_until(lambda: node.count_publishers("/bearing_forces/bearing_2") == 0, 30.0,
                       "the twin's publishers destroyed by cleanup")
            assert (tmp_path / "fatigue.json").exists()                               # saved by cleanup

            assert life.transition(Transition.TRANSITION_UNCONFIGURED_SHUTDOWN)
        assert twin.wait(30) == 0
    finally:
        code = stop(twin)
    log = log_path.read_text()
    assert code == 0 and "Traceback" not in log and "[ERROR]" not in log, log
    assert log.count("publishing /twin/status") == 2, log                             # one per activation


def test_the_plain_twin_node_is_ready_on_its_own(tmp_path):
    """The plain node is unchanged: no lifecycle services, twin/status and outputs without any transition."""
    domain_id = fresh_domain_id()
    twin = start_entry("twin_node", domain_id, {"dof": 20}, log_path=tmp_path / "twin.log")
    try:
        with Peer(domain_id) as peer:
            probe = TwinProbe(peer)
            wait_until(lambda: len(probe.status) > 2 and len(probe.force_array("bearing_2")) > 20, 300.0,
                       "status and outputs")
            services = wait_until(lambda: (lambda names: names if "/twin_node/get_parameters" in names else None)(
                {n for n, _ in peer.node.get_service_names_and_types()}), 30.0, "the node's services")
            assert not any("change_state" in n or "get_state" in n for n in services), services
    finally:
        assert stop(twin) == 0, (tmp_path / "twin.log").read_text()


def test_a_lock_step_replay_waits_for_the_active_state(tmp_path):
    """Readiness on sim time: replay_node (lock-step) started beside a configured, inactive twin waits
    (twin/status does not exist yet); after activate it replays 2 s of the wind bag (100 Hz) with every
    /clock acknowledged."""
    from lifecycle_msgs.msg import Transition
    domain_id = fresh_domain_id()
    twin = start_entry("twin_lifecycle_node", domain_id, {"use_sim_time": True, "mode": "plant", "dt_s": 1e-3,
                                                          "dof": 20, "fatigue.enabled": False},
                       log_path=tmp_path / "twin.log")
    replay = None
    try:
        with Peer(domain_id) as peer:
            node = peer.node
            life = Lifecycle(node)
            life.wait_for_services()
            assert life.transition(Transition.TRANSITION_CONFIGURE, timeout_s=300.0)
            replay = start_entry("replay_node", domain_id, {"rate": 0.0, "topics": ["/wind_speed"], "duration_s": 2.0,
                                                            "wait_for_subscribers_s": 60.0},
                                 log_path=tmp_path / "replay.log")
            wait_until(lambda: node.count_publishers("/wind_speed") > 0 and node.count_subscribers("/twin/status") > 0,
                       60.0, "replay_node up beside the inactive twin")
            t0 = time.monotonic()
            wait_until(lambda: time.monotonic() - t0 >= WINDOW_S, WINDOW_S + 5.0, "a while inactive")
            assert replay.poll() is None and node.count_publishers("/twin/status") == 0    # waiting, not replaying
            assert life.transition(Transition.TRANSITION_ACTIVATE)
            assert replay.wait(300) == 0, (tmp_path / "replay.log").read_text()
            assert life.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        assert twin.wait(30) == 0
    finally:
        if replay is not None:
            stop(replay)
        code = stop(twin)
    log = (tmp_path / "twin.log").read_text()
    assert code == 0 and "Traceback" not in log, log
    assert "201 clocks" in (tmp_path / "replay.log").read_text() and "0 ack timeouts" in (
        tmp_path / "replay.log").read_text()
