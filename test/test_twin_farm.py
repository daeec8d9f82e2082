"""Several twins on one computer (issue 9): twin_farm, namespaces, an embedded TwinNode.

Real processes and topics: the twins run as child processes, the test talks to them from a Peer.
Rates are measured by ``rotor-twin bench-twin``, not asserted here (its smoke test, a farm and the
floor, is in test_bench.py); these tests check that every twin runs, on its own topics, and stops cleanly.
"""
import subprocess
import sys
import threading

import pytest
from ros_util import Peer, fresh_domain_id, ros_args, ros_env, wait_until
from twin_util import stop

RPM = 3.141592653589793 / 30


@pytest.fixture()
def domain_id():
    return fresh_domain_id()


def _feed_and_count(peer, namespaces, seconds_of_output=50):
    """Publish a speed to each namespace until each twin has published ``seconds_of_output`` forces."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from std_msgs.msg import Float64
    lock = threading.Lock()
    got = {ns: [] for ns in namespaces}
    hw = set()

    def on_diag(m):
        with lock:
            hw.update(s.hardware_id for s in m.status if s.name == "rotor_twin: loop")

    pubs = {}
    for ns in namespaces:
        peer.node.create_subscription(WrenchStamped, f"{ns}/bearing_forces/bearing_2",
                                      lambda m, ns=ns: got[ns].append(m.wrench.force.y), 1000)
        pubs[ns] = peer.node.create_publisher(Float64, f"{ns}/shaft_speed", 100)
    peer.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)

    def enough():
        for ns in namespaces:
            pubs[ns].publish(Float64(data=8.6 * RPM))
        with lock:
            return all(len(v) >= seconds_of_output for v in got.values()) and len(hw) >= len(namespaces)

    wait_until(enough, 180.0, f"forces and diagnostics from {namespaces}", period_s=0.01)
    return got, hw


def test_twin_farm_hosts_twins_in_their_own_namespaces(domain_id, tmp_path):
    log = open(tmp_path / "farm.log", "w")          # noqa: SIM115 - closed below
    proc = subprocess.Popen([sys.executable, "-m", "rotor_twin.entry", "twin_farm", "--count", "3",
                             *ros_args({"dof": 20, "diagnostics_rate_hz": 10.0})],
                            env=ros_env(domain_id, OPENBLAS_NUM_THREADS="1"), stdout=log, stderr=subprocess.STDOUT)
    try:
        with Peer(domain_id) as peer:
            got, hw = _feed_and_count(peer, ["/turbine_01", "/turbine_02", "/turbine_03"])
    finally:
        code = stop(proc)
        log.close()
    text = (tmp_path / "farm.log").read_text()
    assert code == 0, text
    assert {"/turbine_01/twin_node", "/turbine_02/twin_node", "/turbine_03/twin_node"} <= hw
    for ns, fy in got.items():
        assert max(abs(v) for v in fy) > 0, ns                # each twin integrates its own shaft
    assert "Traceback" not in text


def test_twin_farm_refuses_a_bad_count():
    r = subprocess.run([sys.executable, "-m", "rotor_twin.entry", "twin_farm", "--count", "0"],
                       capture_output=True, text=True, env=ros_env(fresh_domain_id()))
    assert r.returncode == 2 and "--count: 0 is outside [1, 999]" in r.stderr


def test_an_embedded_twin_node_ticks_in_someone_elses_executor(domain_id, tmp_path):
    """TwinNode() spun by plain rclpy.spin (its own rclpy timer, not run_nodes' deadlines)."""
    script = ("import rclpy, signal, sys\n"
              "from rotor_twin.ros.twin_node import TwinNode\n"
              "rclpy.init()\n"
              "node = TwinNode(namespace='/embedded')\n"
              "try:\n"
              "    rclpy.spin(node)\n"
              "except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):\n"
              "    pass\n"
              "node.close()\n")
    log = open(tmp_path / "embedded.log", "w")      # noqa: SIM115 - closed below
    proc = subprocess.Popen([sys.executable, "-c", script, *ros_args({"dof": 20})],
                            env=ros_env(domain_id, OPENBLAS_NUM_THREADS="1"), stdout=log, stderr=subprocess.STDOUT)
    try:
        with Peer(domain_id) as peer:
            got, _ = _feed_and_count(peer, ["/embedded"])
    finally:
        stop(proc)
        log.close()
    assert len(got["/embedded"]) >= 50
