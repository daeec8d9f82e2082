"""Start many nodes with bad parameters or bad bags at once; count one-line errors, hangs, crashes and DDS participants.

    python tools/startup_storm.py [--count 40] [--parallel 8] [--domain D] [--pythonpath CHECKOUT]

Each start-up is a real process (``python -m rotor_twin.entry twin_node|replay_node|controller_node
--ros-args ...``), all on one ROS_DOMAIN_ID, ``--parallel`` at a time; the cases cycle through
:func:`cases` (twin_node, controller_node and replay_node mixed: values out of range, wrong types,
unknown names, a parameter file, missing model files, missing, foreign and truncated bags).  A
start-up is *good* when it exits with status 2 after exactly one stderr line
``<node>: error: <key>...`` and no traceback; *hung* when it has not exited after ``--timeout``
(it is then killed); *crashed* when it died of a signal.

**How it knows whether a DDS participant was created.**  Every Fast DDS participant opens a
shared-memory port for its unicast locator: ``/dev/shm/fastdds_port<P>`` (with ``_el`` and
``sem.fastdds_port<P>_mutex``), P = 7400 + 250 x domain + 11 + 2 x participant id, so a port file
names its domain.  :class:`ShmWatch` watches ``/dev/shm`` with inotify (the kernel reports every
creation and every open of a file there, however short-lived, without polling) and keeps the
events of port files in the domain's range [7400 + 250 d, 7400 + 250 (d + 1)).  Before the storm
it starts one participant of its own on the domain (``--no-control`` skips it) and requires the
watch to see it: a watch that sees nothing proves nothing.  ``--pythonpath`` runs another
checkout's code with the same cases (e.g. main, for "before").  Linux only; needs nothing
installed beyond the venv.
"""
import argparse
import ctypes
import os
import re
import select
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BAG = ROOT / "msg_examples" / "paper_wind.mcap"
SHM = "/dev/shm"
_IN_OPEN, _IN_CREATE, _IN_Q_OVERFLOW = 0x20, 0x100, 0x4000
_PORT_FILE = re.compile(r"^(?:sem\.)?(?:fastdds|fastrtps)_port(\d+)")


def domain_ports(domain):
    """The UDP/SHM ports of a ROS domain: [7400 + 250 d, 7400 + 250 (d + 1)) (the RTPS port mapping)."""
    return range(7400 + 250 * domain, 7400 + 250 * (domain + 1))


class ShmWatch:
    """Fast DDS port files of one domain created or opened in /dev/shm while the watch runs (inotify).

    Use as a context manager; :attr:`events` holds ``(name, "create" | "open")`` in order and
    :attr:`overflow` is True if the kernel dropped events (then nothing can be concluded).
    """

    def __init__(self, domain, directory=SHM):
        self.ports = domain_ports(domain)
        self.events, self.overflow = [], False
        self._libc = ctypes.CDLL(None, use_errno=True)
        self._fd = self._libc.inotify_init1(os.O_NONBLOCK | os.O_CLOEXEC)
        if self._fd < 0 or self._libc.inotify_add_watch(self._fd, os.fsencode(directory), _IN_CREATE | _IN_OPEN) < 0:
            raise OSError(ctypes.get_errno(), f"inotify on {directory}: {os.strerror(ctypes.get_errno())}")
        self._stop, self._lock = threading.Event(), threading.Lock()
        self._thread = threading.Thread(target=self._run, name="shm-watch", daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.is_set():
            if select.select([self._fd], [], [], 0.05)[0]:
                self.drain()

    def drain(self):
        """Read every event queued so far: all file operations that returned before this call are in :attr:`events`."""
        with self._lock:
            while True:
                try:
                    data = os.read(self._fd, 1 << 16)
                except BlockingIOError:
                    return
                self._parse(data)

    def _parse(self, data):
        i = 0
        while i + 16 <= len(data):
            _, mask, _, length = (int.from_bytes(data[i + k:i + k + 4], sys.byteorder) for k in (0, 4, 8, 12))
            name = data[i + 16:i + 16 + length].split(b"\0", 1)[0].decode(errors="replace")
            i += 16 + length
            if mask & _IN_Q_OVERFLOW:
                self.overflow = True
            m = _PORT_FILE.match(name)
            if m and int(m.group(1)) in self.ports:
                self.events.append((name, "create" if mask & _IN_CREATE else "open"))

    def participants(self):
        """Port files created: about one per new participant (a stale file left by a killed one is only opened)."""
        return sum(1 for name, kind in self.events if kind == "create" and _PORT_FILE.fullmatch(name))

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.drain()
        os.close(self._fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def _truncated_bag(d):
    data = BAG.read_bytes()
    p = d / "truncated.mcap"
    p.write_bytes(data[: len(data) // 2])
    return p


def cases(d):
    """[(node, ROS arguments, key the one line must name)]: 20 bad start-ups; their files are made in ``d``."""
    d = Path(d)
    (d / "text.mcap").write_text("not a bag\n")
    (d / "empty_dir").mkdir(exist_ok=True)
    (d / "bad.yaml").write_text("/**:\n  ros__parameters:\n    dt_s: 0.5\n")
    truncated = _truncated_bag(d)
    p = "-p"
    return [
        ("twin_node", [p, "dt_s:=1"], "dt_s"),
        ("replay_node", [p, f"bag:={d / 'nope.mcap'}"], "bag not found"),
        ("controller_node", [p, "max_step_s:=0.0"], "max_step_s"),
        ("twin_node", [p, "publish_rate_hz:=1e6"], "publish_rate_hz"),
        ("replay_node", [p, f"bag:={d / 'text.mcap'}"], "is not a rosbag2 bag"),
        ("controller_node", [p, "wind_filter_time_constant_s:=5"], "wind_filter_time_constant_s"),
        ("twin_node", [p, "dof:=abc"], "dof"),
        ("replay_node", [p, f"bag:={truncated}"], "is truncated"),
        ("controller_node", [p, "max_stp_s:=0.1"], "max_stp_s"),
        ("twin_node", ["--params-file", str(d / "bad.yaml")], "dt_s"),
        ("replay_node", [p, "rate:=-1.0"], "rate"),
        ("controller_node", [p, "model_file:=/nonexistent_rotor_twin_model.yaml"], "file not found"),
        ("twin_node", [p, "mode:=drive"], "mode"),
        ("replay_node", [p, "topics:=[/nope]"], "topic '/nope' is not in"),
        ("twin_node", [p, "model_file:=/nonexistent_rotor_twin_model.yaml"], "file not found"),
        ("replay_node", [p, "rtae:=2.0"], "rtae"),
        ("twin_node", [p, "dof:=300"], "dof"),
        ("replay_node", [p, f"bag:={d / 'empty_dir'}"], "empty_dir"),
        ("twin_node", [p, "record_file:=/nonexistent_dir_rotor_twin/rec.mcap"], "record_file"),
        ("twin_node", [p, "alarm.error_force_n:=[10.0]"], "alarm.error_force_n"),
    ]


def verdict(node, key, rc, stderr):
    """'' for a good start-up, else what is wrong (``rc`` None: hung)."""
    if rc is None:
        return "hang"
    if rc < 0:
        return f"crash (signal {-rc})"
    lines = stderr.splitlines()
    if rc != 2:
        return f"exit {rc}: {lines[-1][:200] if lines else ''}"
    if len(lines) != 1 or "Traceback" in stderr:
        return f"{len(lines)} stderr lines: {stderr[-300:]}"
    if not lines[0].startswith(f"{node}: error: ") or key not in lines[0]:
        return f"does not name {key!r}: {lines[0][:200]}"
    return ""


def start_up(node, args, env, timeout_s, cwd):
    """Run one start-up; returns (exit status or None when hung, stderr, wall seconds)."""
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "rotor_twin.entry", node, "--ros-args", *args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=cwd)
    try:
        _, err = proc.communicate(timeout=timeout_s)
        return proc.returncode, err, time.monotonic() - t0
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        return None, err, time.monotonic() - t0


def package_dir(env, cwd):
    """Where the start-ups import rotor_twin from (``python -m`` puts the working directory first)."""
    code = "import rotor_twin, os; print(os.path.dirname(rotor_twin.__file__))"
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, check=True, capture_output=True,
                          text=True, timeout=60).stdout.strip()


def control(env):
    """One participant of our own on the domain (a plain rclpy node), to show that the watch sees one."""
    code = "import rclpy; rclpy.init(); n = rclpy.create_node('storm_control'); n.destroy_node(); rclpy.shutdown()"
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=120, capture_output=True)


def storm(count=40, parallel=8, domain=None, pythonpath=None, timeout_s=120.0, with_control=True):
    """Run the storm; returns a dict of counts (see the module docstring) and the bad start-ups."""
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0") if domain is None else domain)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    for var in ("FASTDDS_BUILTIN_TRANSPORTS", "FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE",
                "RMW_FASTRTPS_USE_QOS_FROM_XML", "ROTOR_TWIN_TRACEBACK"):
        env.pop(var, None)          # Fast DDS's default transports (UDP and shared memory), one-line errors
    if pythonpath:
        env["PYTHONPATH"] = str(pythonpath)
    with tempfile.TemporaryDirectory() as tmp:
        table = cases(tmp)
        package = package_dir(env, tmp)          # a neutral working directory: PYTHONPATH decides
        jobs = [table[i % len(table)] for i in range(count)]
        with ShmWatch(domain) as watch:
            seen_control = None
            if with_control:
                control(env)                          # it has exited: its events are queued
                watch.drain()
                seen_control = len(watch.events)           # created, or opened if a stale one was left
                watch.events.clear()
            t0 = time.monotonic()
            with ThreadPoolExecutor(parallel) as pool:
                results = list(pool.map(lambda j: start_up(j[0], j[1], env, timeout_s, tmp), jobs))
            wall_s = time.monotonic() - t0
    bad = [(j[0], " ".join(j[1]), v) for j, r in zip(jobs, results) if (v := verdict(j[0], j[2], r[0], r[1]))]
    return {"package": package, "domain": domain, "start_ups": count, "parallel": parallel,
            "one_line_errors": sum(1 for j, r in zip(jobs, results) if not verdict(j[0], j[2], r[0], r[1])),
            "exit_2": sum(1 for r in results if r[0] == 2), "hangs": sum(1 for r in results if r[0] is None),
            "crashes": sum(1 for r in results if r[0] is not None and r[0] < 0),
            "port_file_events": len(watch.events), "participants": watch.participants(),
            "watch_overflow": watch.overflow, "control_events": seen_control,
            "nodes": {n: sum(1 for j in jobs if j[0] == n) for n in ("twin_node", "replay_node", "controller_node")},
            "wall_s": wall_s, "slowest_s": max(r[2] for r in results), "bad": bad}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--parallel", type=int, default=8)
    ap.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's)")
    ap.add_argument("--pythonpath", default=None, help="run this checkout's rotor_twin instead")
    ap.add_argument("--timeout", type=float, default=120.0, help="a start-up running longer is a hang [s]")
    ap.add_argument("--no-control", action="store_true", help="skip the control participant")
    a = ap.parse_args(argv)
    r = storm(a.count, a.parallel, a.domain, a.pythonpath, a.timeout, not a.no_control)
    for name, node, why in r["bad"]:
        print(f"BAD {name} {node}: {why}")
    print(f"rotor_twin from {r['package']}")
    print(f"domain {r['domain']}: {r['start_ups']} start-ups ({', '.join(f'{v} {k}' for k, v in r['nodes'].items())}),"
          f" {r['parallel']} at once, {r['wall_s']:.1f} s (slowest {r['slowest_s']:.1f} s)")
    print(f"one-line errors {r['one_line_errors']}, exit 2 {r['exit_2']}, hangs {r['hangs']}, crashes {r['crashes']}")
    seen = r["control_events"]
    control_text = "not run" if seen is None else f"seen ({seen} port-file events)"
    overflow = ", inotify OVERFLOW: inconclusive" if r["watch_overflow"] else ""
    print(f"DDS participants created {r['participants']} (port-file events in the domain: "
          f"{r['port_file_events']}{overflow}); the control participant was {control_text}")
    blind = seen == 0 or r["watch_overflow"]
    return 0 if not r["bad"] and r["participants"] == 0 and not r["port_file_events"] and not blind else 1


if __name__ == "__main__":
    sys.exit(main())
