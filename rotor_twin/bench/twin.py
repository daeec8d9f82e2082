"""Real-time benchmark of twin_node on wall time, measured from outside the twin processes.

Starts ``twins`` twins (separate ``twin_node`` processes, each in its own namespace
``/turbine_01`` ...; or one ``twin_farm`` process hosting them all), feeds each a shaft speed at
100 Hz from this process (follow mode), optionally with another process keeping one core busy, or
with the twins pinned to one core (``pin_core``: how many twins one core sustains), and measures
over ``duration_s``:

- start-up: launch to the first bearing-force message (model build and JIT included);
- the output rate: bearing_2 force messages received per second, per twin;
- late ticks and ticks from each twin's ``twin/status``, over the window;
- tick work p50 / p99 / max from each twin's own loop diagnostics (its last report);
- CPU of each twin process: user + system time from ``/proc/<pid>/stat`` over the window, in % of
  one core (a farm process's CPU divided by its twins);
- the work done, per twin: the output instants its ``twin/status`` counts between the window's first
  and last status (``outputs``) and the bearing_2 force messages received stamped in that span
  (``messages``); they are equal when every output was delivered; and the steps it integrated
  between them (the span of their stamps, which lie on the step grid, over the step).  For the floor: the ticks it
  published (its own count, printed when it stops) and the force messages received from it.

``estimator=True`` (``--estimator``): two twin_node processes side by side in one run, ``/without``
(the twin alone) and ``/with_estimator`` (``estimator.enabled``, the sensors of
``config/sensors_bearings_2_3.yaml``: four accelerometers at 2 kHz), fed the same speed; the second
also gets, every :data:`BATCH_S`, one trajectory_msgs/JointTrajectory batch per sensor (noise of
the sensor's std, stamped on one 2 kHz sample grid of ROS time, published when its last sample is
due, as a live sensor driver would: the feeder wakes for it).  Reported beside the rows: the CPU
ratio with / without, and the work the estimator did (estimates received on ``estimator/status`` in
the window, its own counts of samples used, late and rejected, and of steps filtered).
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64, Float64MultiArray

from ..ros.qos import INPUT_QOS, PROBE_QOS
from ..twin.sink import STATUS_FIELDS
from ..units import RPM_TO_RAD_S

__all__ = ["run_bench", "cpu_seconds", "check_twin_params", "BATCH_S"]

_FIELD = {name: i for i, name in enumerate(STATUS_FIELDS)}
BATCH_S = 0.05
"""``estimator``: each sensor batch carries this long a stretch of samples [s] (as ``simulate --sensors`` writes)."""
ESTIMATOR_NS = ("/without", "/with_estimator")


def cpu_seconds(pid):
    """User + system CPU time of a process [s], from /proc/<pid>/stat (all its threads)."""
    with open(f"/proc/{pid}/stat") as f:
        parts = f.read().rsplit(")", 1)[1].split()
    return (int(parts[11]) + int(parts[12])) / os.sysconf("SC_CLK_TCK")


class _Twin:
    """What the bench sees of one twin."""

    def __init__(self, node, ns, lock, status=True):
        self.ns, self.lock = ns, lock
        self.forces, self.status, self.loop = [], [], None
        node.create_subscription(WrenchStamped, f"{ns}/bearing_forces/bearing_2", self._on_force, PROBE_QOS)
        if status:
            node.create_subscription(Float64MultiArray, f"{ns}/twin/status", self._on_status, PROBE_QOS)
        self.pub = node.create_publisher(Float64, f"{ns}/shaft_speed", INPUT_QOS)

    def _on_force(self, m):
        with self.lock:
            self.forces.append((time.monotonic(), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec))

    def _on_status(self, m):
        d = m.data
        stamp_ns = int(d[_FIELD["sim_time_sec"]]) * 1_000_000_000 + int(d[_FIELD["sim_time_nanosec"]])
        with self.lock:               # (received, wall, sim time, ticks, late ticks, stamp [ns], outputs)
            self.status.append((time.monotonic(), time.time(), d[_FIELD["sim_time_s"]], d[_FIELD["ticks"]],
                                d[_FIELD["late_ticks"]], stamp_ns, d[_FIELD["outputs"]]))


def check_twin_params(params):
    """Raise ConfigError unless every extra twin parameter is written NAME:=VALUE."""
    from ..config import ConfigError
    for p in params:
        if ":=" not in p:
            raise ConfigError(f"--param: {p!r} is not NAME:=VALUE (a twin_node parameter, e.g. fatigue.enabled:=false)")


def _busy_loop():
    """A process keeping one core busy (started with ``busy=True``)."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


class _Sensors:
    """``estimator``: the sensor batches of one twin, and what its ``estimator/status`` says."""

    def __init__(self, node, ns, lock, dt_s):
        from trajectory_msgs.msg import JointTrajectory

        from ..config import load_model
        from ..config.sensor_file import load_sensors
        from ..resources import config_path, default_model_path
        self.lock, self.dt_ns = lock, int(round(dt_s * 1e9))
        spec = load_model(default_model_path())
        self.sensors = load_sensors(str(config_path("sensors_bearings_2_3.yaml")), spec)
        for s in self.sensors:
            if int(round(1e9 / s.sample_rate_hz)) != self.dt_ns:
                raise ValueError(f"--estimator: the sensors sample at {s.sample_rate_hz:g} Hz; run with --dt "
                                 f"{1.0 / s.sample_rate_hz:g}")
        self.file = str(config_path("sensors_bearings_2_3.yaml"))
        self.n = max(1, int(round(BATCH_S / dt_s)))
        self.pubs = [node.create_publisher(JointTrajectory, f"{ns}/sensors/{s.name}", INPUT_QOS) for s in self.sensors]
        self.status = []                          # (received [monotonic s], data)
        node.create_subscription(Float64MultiArray, f"{ns}/estimator/status", self._on_status, PROBE_QOS)
        self.rng = np.random.default_rng(1)
        self.grid0_ns = None
        self.sent = 0

    def _on_status(self, m):
        with self.lock:
            self.status.append((time.monotonic(), tuple(m.data)))

    def start(self, ros_now_ns):
        self.grid0_ns = int(ros_now_ns)
        self._clocks = (time.monotonic(), int(ros_now_ns))     # to wake when a batch completes

    def next_due_monotonic(self):
        """When the next batch's last sample is due, on the monotonic clock [s]."""
        mono0, ros0 = self._clocks
        return mono0 + (self.grid0_ns + ((self.sent + 1) * self.n - 1) * self.dt_ns - ros0) * 1e-9

    def due(self, ros_now_ns):
        """Publish every batch whose last sample is due by ROS time ``ros_now_ns`` [ns]."""
        from builtin_interfaces.msg import Duration, Time
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        while self.grid0_ns + ((self.sent + 1) * self.n - 1) * self.dt_ns <= ros_now_ns:
            t0 = self.grid0_ns + self.sent * self.n * self.dt_ns
            offsets = [Duration(sec=0, nanosec=i * self.dt_ns) for i in range(self.n)]
            for s, pub in zip(self.sensors, self.pubs):
                msg = JointTrajectory(joint_names=[s.name])
                msg.header.stamp = Time(sec=t0 // 1_000_000_000, nanosec=t0 % 1_000_000_000)
                msg.header.frame_id = s.name
                values = s.noise_std * self.rng.standard_normal(self.n)
                msg.points = [JointTrajectoryPoint(positions=[float(v)], time_from_start=d)
                              for v, d in zip(values, offsets)]
                pub.publish(msg)
            self.sent += 1

    def work(self, t0, t1):
        """Estimates received in [t0, t1) (monotonic s) and the estimator's own counts at the last one."""
        from ..twin.estimation import ESTIMATOR_STATUS_FIELDS
        with self.lock:
            inside = [d for x, d in self.status if t0 <= x < t1]
            received = len(self.status)
        out = {"estimates_received": len(inside), "estimates_received_total": received,
               "batches_sent_per_sensor": self.sent}
        if inside:
            out.update({k: v for k, v in zip(ESTIMATOR_STATUS_FIELDS, inside[-1])})
            first = dict(zip(ESTIMATOR_STATUS_FIELDS, inside[0]))
            out["steps_in_window"] = out["steps"] - first["steps"]
        return out


def run_bench(duration_s=60.0, dt_s=5e-4, rate_hz=100.0, method="sde", dof=0, speed_rpm=8.6, twins=1,
              one_process=False, busy=False, pin_core=None, with_floor=False, progress=True, twin_params=(),
              estimator=False):
    """Run the benchmark; ``twin_params``: extra ``name:=value`` ROS parameters for the twins; ``estimator``:
    a twin without and one with the estimator side by side (module docstring)."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")})
    if pin_core is not None:       # the twins on one core, this process (the feeder) on the others
        others = set(range(os.cpu_count() or 1)) - {pin_core}
        if others:
            os.sched_setaffinity(0, others)
    width = max(2, len(str(twins)))
    names = [f"/turbine_{k:0{width}d}" for k in range(1, twins + 1)] if twins > 1 or one_process else [""]
    if estimator:
        if twins != 1 or one_process or with_floor:
            raise ValueError("--estimator: runs its own two twins (without and with the estimator); not with "
                             "--twins, --one-process or --with-floor")
        names = list(ESTIMATOR_NS)
    rclpy.init()
    node = rclpy.create_node("bench_twin")
    lock = threading.Lock()
    seen = [_Twin(node, ns, lock) for ns in names]
    by_id = {f"{ns}/twin_node": t for ns, t in zip(names, seen)}

    def on_diag(m):
        for s in m.status:
            if s.name == "rotor_twin: loop" and s.hardware_id in by_id:
                with lock:
                    by_id[s.hardware_id].loop = ({kv.key: kv.value for kv in s.values}, s.message)

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, PROBE_QOS)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    spin = threading.Thread(target=ex.spin, daemon=True)
    spin.start()
    feeds = _Sensors(node, ESTIMATOR_NS[1], lock, dt_s) if estimator else None
    params = ["-p", f"dt_s:={dt_s!r}", "-p", f"publish_rate_hz:={float(rate_hz)!r}", "-p", f"method:={method}",
              "-p", f"dof:={int(dof)}", "-p", "diagnostics_rate_hz:=1.0"]
    for p in twin_params:
        params += ["-p", p]
    pin = (lambda: os.sched_setaffinity(0, {pin_core})) if pin_core is not None else None
    entry = [sys.executable, "-m", "rotor_twin.entry"]
    if one_process:
        cmds = [[*entry, "twin_farm", "--count", str(twins), "--ros-args", *params]]
    else:
        cmds = [[*entry, "twin_node", "--ros-args", *(["-r", f"__ns:={ns}"] if ns else []), *params] for ns in names]
    if estimator:
        cmds[1] += ["-p", "estimator.enabled:=true", "-p", f"estimator.sensors_file:={feeds.file}"]
    floor = None
    if with_floor:                  # the limit: the same model and publishing, nothing else (rotor_twin/bench/floor.py)
        floor = _Twin(node, "/floor", lock, status=False)
        cmds.append([sys.executable, "-m", "rotor_twin.bench.floor", "--namespace", "/floor", "--dt", repr(dt_s),
                     "--rate", repr(float(rate_hz)), "--method", method])
    t_launch = time.monotonic()
    logs = [tempfile.TemporaryFile("w+") for _ in cmds]     # not a pipe: a full pipe would block a twin
    procs = [subprocess.Popen(c, env=env, stdout=subprocess.DEVNULL, stderr=log, text=True, preexec_fn=pin)
             for c, log in zip(cmds, logs)]
    fed = seen + ([floor] if floor is not None else [])
    load = None
    def ros_now():
        return node.get_clock().now().nanoseconds
    if feeds is not None:
        feeds.start(ros_now())
    try:
        while not all(t.forces for t in fed):
            for p, log in zip(procs, logs):
                if p.poll() is not None or time.monotonic() - t_launch > 120 + 10 * twins:
                    log.seek(0)
                    raise RuntimeError(f"{' '.join(p.args[2:4])} did not start: "
                                       + (log.read()[-2000:] if p.poll() is not None else "no output in time"))
            for t in fed:
                t.pub.publish(Float64(data=speed_rpm * RPM_TO_RAD_S))
            if feeds is not None:
                feeds.due(ros_now())
            time.sleep(0.01)
        startup_s = max(t.forces[0][0] for t in seen) - t_launch
        if busy:
            load = _busy_loop()
        time.sleep(2.0)                                      # settle (first diagnostics, caches warm)
        cpu0, t0 = [cpu_seconds(p.pid) for p in procs], time.monotonic()
        with lock:
            st0 = [t.status[-1] for t in seen]
        k = 0
        while time.monotonic() - t0 < duration_s:
            t = time.monotonic() - t0
            w = (speed_rpm + (2.0 * math.sin(2 * math.pi * t / 20.0) if speed_rpm > 0 else 0.0)) * RPM_TO_RAD_S
            msg = Float64(data=w)
            for tw in fed:
                tw.pub.publish(msg)
            k += 1
            while True:                 # the sensor batches as each completes, until the next speed is due
                if feeds is not None:
                    feeds.due(ros_now())
                wake = t0 + k / 100.0
                if feeds is not None:
                    wake = min(wake, feeds.next_due_monotonic())
                time.sleep(max(0.0, wake - time.monotonic()))
                if time.monotonic() >= t0 + k / 100.0:
                    break
            if progress and k % 500 == 0:
                sys.stderr.write(f"\rbench: {t:5.1f} / {duration_s:g} s")
                sys.stderr.flush()
        cpu1, t1 = [cpu_seconds(p.pid) for p in procs], time.monotonic()
        with lock:
            st1 = [t.status[-1] for t in seen]
        time.sleep(1.5)                                      # the last diagnostics
    finally:
        if load is not None:
            load.kill()
            load.wait()
        for p in procs:
            p.send_signal(2)
        for p in procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()
        _drain(seen + ([floor] if floor is not None else []), lock)
        ex.shutdown()
        spin.join(5.0)
        node.destroy_node()
        rclpy.shutdown()
    if progress:
        sys.stderr.write("\n")
    window = t1 - t0
    per_proc_cpu = [100.0 * (b - a) / window for a, b in zip(cpu0, cpu1)]
    floor_row = None
    if floor is not None:
        with lock:
            n = sum(1 for x, _ in floor.forces if t0 <= x < t1)
            received = len(floor.forces)
        floor_row = {"rate_hz": n / window, "cpu_pct_of_one_core": per_proc_cpu.pop(),
                     "messages_received": received, **_floor_work(logs[-1])}
    cpu = per_proc_cpu * twins if one_process else per_proc_cpu
    rows = []
    for i, tw in enumerate(seen):
        with lock:
            n = sum(1 for x, _ in tw.forces if t0 <= x < t1)
            messages = sum(1 for _, s in tw.forces if st0[i][5] < s <= st1[i][5])
            loop = tw.loop
            lag_ms = [1e3 * (st[1] - st[2]) for st in tw.status if t1 - 1.0 <= st[0] < t1]
        ticks, late = st1[i][3] - st0[i][3], st1[i][4] - st0[i][4]
        row = {"twin": tw.ns or "/", "rate_hz": n / window, "ticks": ticks, "late_ticks": late,
               "outputs": int(st1[i][6] - st0[i][6]), "messages": messages,
               "steps": (st1[i][5] - st0[i][5]) / round(dt_s * 1e9),
               "late_pct": 100.0 * late / max(ticks, 1),
               "cpu_pct_of_one_core": cpu[0] / twins if one_process else cpu[i]}
        if lag_ms:
            row["sim_lag_ms_last_second"] = {"median": sorted(lag_ms)[len(lag_ms) // 2], "max": max(lag_ms)}
        if loop is not None:
            v = loop[0]
            row["tick_work_us"] = {q: float(v.get(f"work_{q}_us", "nan")) for q in ("p50", "p99", "max")}
            row["loop_message"] = loop[1]
        rows.append(row)
    out = {"duration_s": duration_s, "dt_s": dt_s, "publish_rate_hz": rate_hz, "speed_rpm": speed_rpm,
           "method": method, "twins": twins, "one_process": one_process, "busy_core": busy, "pinned_core": pin_core,
           "twin_params": list(twin_params), "startup_s": startup_s, "load_average": os.getloadavg(),
           "cpu_model": _cpu_model(),
           "min_rate_hz": min(r["rate_hz"] for r in rows), "max_late_pct": max(r["late_pct"] for r in rows),
           "total_cpu_pct": sum(per_proc_cpu), "twins_detail": rows}
    if feeds is not None:
        out["estimator"] = {"cpu_ratio_with_to_without": rows[1]["cpu_pct_of_one_core"]
                            / max(rows[0]["cpu_pct_of_one_core"], 1e-9), **feeds.work(t0, t1)}
    if floor_row is not None:
        out["floor"] = floor_row
        out["cpu_ratio_to_floor"] = rows[0]["cpu_pct_of_one_core"] / max(floor_row["cpu_pct_of_one_core"], 1e-9)
    return out


def _drain(watched, lock, quiet_s=0.5, limit_s=5.0):
    """Let the executor take the messages still queued: until no count changed for ``quiet_s`` [s]."""
    def counts():
        with lock:
            return [len(t.forces) for t in watched]
    last, t_end, quiet = counts(), time.monotonic() + limit_s, time.monotonic()
    while time.monotonic() < t_end and time.monotonic() - quiet < quiet_s:
        time.sleep(0.05)
        now = counts()
        if now != last:
            last, quiet = now, time.monotonic()


def _floor_work(log):
    """The floor's own counts from its last line (``bench_floor: published N ticks, integrated K steps to T ns
    (dt D ns)``): ticks_published, steps_integrated, target_ns, dt_ns (None each when it printed none)."""
    log.seek(0)
    for line in reversed(log.read().splitlines()):
        if line.startswith("bench_floor: published "):
            w = line.replace("(", " ").split()
            return {"ticks_published": int(w[2]), "steps_integrated": int(w[5]), "target_ns": int(w[8]),
                    "dt_ns": int(w[11])}
    return dict.fromkeys(("ticks_published", "steps_integrated", "target_ns", "dt_ns"))


def _cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        return "unknown"


def main(argv=None):
    import argparse
    ap = argparse.ArgumentParser(prog="rotor-twin bench-twin", description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="measured window [s] (default 60)")
    ap.add_argument("--dt", type=float, default=5e-4, help="integration step [s] (default 0.0005)")
    ap.add_argument("--rate", type=float, default=100.0, help="tick / publish rate [Hz] (default 100)")
    ap.add_argument("--speed-rpm", type=float, default=8.6,
                    help="mean shaft speed fed to the twins [rpm] (default 8.6; 0: at rest)")
    ap.add_argument("--method", default="sde", help="reduction method (default sde)")
    ap.add_argument("--twins", type=int, default=1, help="number of twins, each in its own namespace (default 1)")
    ap.add_argument("--one-process", action="store_true", help="host the twins in one twin_farm process")
    ap.add_argument("--busy", action="store_true", help="keep one core busy with another process meanwhile")
    ap.add_argument("--pin-core", type=int, default=None,
                    help="run the twins on this core only (this process on the others): what one core sustains")
    ap.add_argument("--with-floor", action="store_true",
                    help="run the minimal same-work process (bench.floor) beside the twin: CPU as a ratio to it")
    ap.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                    help="another twin_node parameter (repeatable), e.g. fatigue.enabled:=false")
    ap.add_argument("--estimator", action="store_true",
                    help="a twin without and one with the estimator side by side, fed sensor batches: CPU ratio")
    ap.add_argument("--json", action="store_true", help="JSON only (no progress)")
    a = ap.parse_args(argv)
    try:
        check_twin_params(a.param)
    except ValueError as exc:               # ConfigError
        ap.error(str(exc))
    out = run_bench(a.duration, a.dt, a.rate, a.method, 0, a.speed_rpm, a.twins, a.one_process, a.busy, a.pin_core,
                    a.with_floor, progress=not a.json, twin_params=a.param, estimator=a.estimator)
    print(json.dumps(out, indent=1))
    return 0
