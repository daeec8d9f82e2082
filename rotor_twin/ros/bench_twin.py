"""Real-time benchmark of twin_node: wall-clock mode, measured from outside the process.

Starts ``twin_node`` (follow mode, wall time; 0.5 ms steps, 100 Hz by default) as a child
process, feeds it a shaft speed at 100 Hz from this process, and measures over ``duration_s``:

- start-up: launch to the first bearing-force message (model build and JIT included);
- sim-time tracking: wall time minus the twin's sim time in its last status messages;
- late ticks and tick work time (p50 / p99 / max) from the twin's own loop diagnostics;
- CPU use of the twin process (user + system time from /proc over the window), in % of a core.
"""
import json
import math
import os
import subprocess
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64, Float64MultiArray

from ..units import RPM_TO_RAD_S
from .qos import PROBE_QOS

__all__ = ["run_bench"]


def _cpu_s(pid):
    with open(f"/proc/{pid}/stat") as f:
        parts = f.read().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    return (int(parts[11]) + int(parts[12])) / tick


def run_bench(duration_s=60.0, dt_s=5e-4, rate_hz=100.0, method="sde", dof=0, progress=True):
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    rclpy.init()
    node = rclpy.create_node("bench_twin")
    qos = PROBE_QOS
    lock = threading.Lock()
    first = {}
    status, diag = [], []

    def on_force(m):
        first.setdefault("t", time.monotonic())

    def on_status(m):
        with lock:
            status.append((time.time(), m.data[0], m.data[1], m.data[2]))

    def on_diag(m):
        for s in m.status:
            if s.name == "rotor_twin: loop":
                with lock:
                    diag.append((time.monotonic(), {kv.key: kv.value for kv in s.values}, s.message))

    node.create_subscription(WrenchStamped, "/bearing_forces/bearing_2", on_force, qos)
    node.create_subscription(Float64MultiArray, "/twin/status", on_status, qos)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos)
    pub = node.create_publisher(Float64, "/shaft_speed", qos)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    args = ["-p", f"dt_s:={dt_s!r}", "-p", f"publish_rate_hz:={float(rate_hz)!r}", "-p", f"method:={method}",
            "-p", f"dof:={int(dof)}", "-p", "diagnostics_rate_hz:=1.0"]
    t_launch = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "rotor_twin.entry", "twin_node", "--ros-args", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        while "t" not in first:
            if proc.poll() is not None or time.monotonic() - t_launch > 60:
                log = proc.stdout.read() if proc.poll() is not None else ""
                raise RuntimeError("twin_node did not start: " + log)
            time.sleep(0.01)
        startup_s = first["t"] - t_launch
        time.sleep(2.0)                                      # settle (first diagnostics, caches warm)
        cpu0, t0 = _cpu_s(proc.pid), time.monotonic()
        k = 0
        while time.monotonic() - t0 < duration_s:
            t = time.monotonic() - t0
            pub.publish(Float64(data=(8.6 + 2.0 * math.sin(2 * math.pi * t / 20.0)) * RPM_TO_RAD_S))
            k += 1
            time.sleep(max(0.0, t0 + k / 100.0 - time.monotonic()))
            if progress and k % 500 == 0:
                sys.stderr.write(f"\rbench: {t:5.1f} / {duration_s:g} s")
                sys.stderr.flush()
        cpu1, t1 = _cpu_s(proc.pid), time.monotonic()
        time.sleep(1.5)
    finally:
        proc.send_signal(2)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    if progress:
        sys.stderr.write("\n")
    with lock:
        st = list(status)
        loop = diag[-1] if diag else None
    window = [s for s in st if s[0] >= st[-1][0] - 1.0]
    lag_ms = [1e3 * (recv - sim) for recv, sim, _, _ in window]
    ticks = st[-1][2] - next(s for s in st if s[0] >= st[0][0] + 2.0)[2]
    late = st[-1][3]
    out = {"duration_s": duration_s, "dt_s": dt_s, "publish_rate_hz": rate_hz, "startup_s": startup_s,
           "sim_lag_ms_last_second": {"median": sorted(lag_ms)[len(lag_ms) // 2], "max": max(lag_ms)},
           "ticks": st[-1][2], "late_ticks": late, "late_pct": 100.0 * late / max(st[-1][2], 1),
           "achieved_rate_hz": ticks / (st[-1][0] - next(s for s in st if s[0] >= st[0][0] + 2.0)[0]),
           "cpu_pct_of_one_core": 100.0 * (cpu1 - cpu0) / (t1 - t0)}
    if loop is not None:
        v = loop[1]
        out["tick_work_us"] = {"p50": float(v.get("work_p50_us", "nan")), "p99": float(v.get("work_p99_us", "nan")),
                               "max": float(v.get("work_max_us", "nan"))}
        out["loop_message"] = loop[2]
    return out


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(prog="rotor-twin bench-twin", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="measured window [s] (default 60)")
    ap.add_argument("--dt", type=float, default=5e-4, help="integration step [s] (default 0.0005)")
    ap.add_argument("--rate", type=float, default=100.0, help="tick / publish rate [Hz] (default 100)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = run_bench(a.duration, a.dt, a.rate, progress=not a.json)
    print(json.dumps(out, indent=1))
    return 0
