"""Start rotor_twin nodes as processes and talk to them from an in-process peer (tests of issue 4)."""
import subprocess
import sys
import threading
import time

import numpy as np
from ros_util import ros_args, ros_env, wait_until

__all__ = ["start_entry", "TwinProbe", "stop"]


def start_entry(name, domain_id, params=None, remaps=None, log_path=None):
    """Start ``python -m rotor_twin.entry <name>`` (twin_node, replay_node, controller_node)."""
    cmd = [sys.executable, "-m", "rotor_twin.entry", name, *ros_args(params, remaps)]
    out = open(log_path, "w") if log_path else subprocess.DEVNULL     # noqa: SIM115 - closed with the process
    return subprocess.Popen(cmd, env=ros_env(domain_id, OPENBLAS_NUM_THREADS="1"), stdout=out,
                            stderr=subprocess.STDOUT if log_path else subprocess.PIPE, text=True)


def stop(proc, timeout_s=10.0):
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


class TwinProbe:
    """Subscribes to a twin's outputs (forces, peaks, status, diagnostics) from a test Peer."""

    def __init__(self, peer, bearings=("bearing_1", "bearing_2", "bearing_3", "bearing_4")):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import Float64MultiArray
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.lock = threading.Lock()
        self.forces = {b: [] for b in bearings}
        self.peaks = {b: [] for b in bearings}
        self.status = []
        self.diag = []          # (wall time, stamp s, {name: (level, message, values)})
        node = peer.node
        for b in bearings:
            node.create_subscription(WrenchStamped, f"/bearing_forces/{b}",
                                     lambda m, b=b: self._w(self.forces, b, m), qos)
            node.create_subscription(WrenchStamped, f"/bearing_force_peaks/{b}",
                                     lambda m, b=b: self._w(self.peaks, b, m), qos)
        node.create_subscription(Float64MultiArray, "/twin/status", self._on_status, qos)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos)
        self.node = node

    def _w(self, store, b, m):
        with self.lock:
            store[b].append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.wrench.force.x, m.wrench.force.y))

    def _on_status(self, m):
        with self.lock:
            self.status.append((time.monotonic(), *m.data))

    def _on_diag(self, m):
        rows = {s.name: (s.level[0] if isinstance(s.level, bytes) else int(s.level), s.message,
                         {kv.key: kv.value for kv in s.values}) for s in m.status}
        with self.lock:
            self.diag.append((time.monotonic(), m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, rows))

    def sim_time(self):
        with self.lock:
            return self.status[-1][1] if self.status else None

    def ticks(self):
        with self.lock:
            return self.status[-1][2] if self.status else 0

    def last_diag(self, name):
        with self.lock:
            for _, _, rows in reversed(self.diag):
                if name in rows:
                    return rows[name]
        return None

    def wait_diag(self, name, predicate, timeout_s, what):
        return wait_until(lambda: (lambda r: r if r is not None and predicate(r) else None)(self.last_diag(name)),
                          timeout_s, what)

    def force_array(self, bearing, peaks=False):
        with self.lock:
            return np.array((self.peaks if peaks else self.forces)[bearing])
