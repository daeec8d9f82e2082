"""Helpers for tests that run real ROS 2 processes: a fresh domain per test and an in-process peer.

Isolation: each test gets its own ROS_DOMAIN_ID (from ``ROTOR_TWIN_TEST_DOMAINS``, default
10..99, never reused in a run, never the run's own), discovery stays on loopback and rclpy
checks message fields; child processes get the same environment through :func:`ros_env`.
Waits poll the graph or a condition, never a fixed sleep.
"""
import os
import random
import subprocess
import sys
import threading
import time

__all__ = ["domain_range", "fresh_domain_id", "ros_env", "wait_until", "Peer", "ros_args", "start_replay"]

_USED: list[int] = []          # in the order handed out: when all are used, the oldest is reused first


def domain_range() -> range:
    """The ROS_DOMAIN_IDs tests may use: ``ROTOR_TWIN_TEST_DOMAINS=LO:HI`` (HI excluded), default 10:100.

    Concurrent test runs on one machine (several checkouts, CI beside a developer) give each run its
    own disjoint range so that no two tests ever share a domain; the workers of one ``pytest -n N``
    run (pytest-xdist) split the range between them.
    """
    text = os.environ.get("ROTOR_TWIN_TEST_DOMAINS", "10:100")
    lo, hi = (int(v) for v in text.split(":"))
    if not 0 <= lo < hi <= 233:
        raise ValueError(f"ROTOR_TWIN_TEST_DOMAINS: {text!r} is not LO:HI with 0 <= LO < HI <= 233")
    worker, count = _xdist_worker()
    if count > 1:                       # pytest-xdist: each worker takes its own slice of the range
        size = (hi - lo) // count
        if size < 1:
            raise ValueError(f"ROTOR_TWIN_TEST_DOMAINS: {text!r} has fewer IDs than the {count} pytest-xdist workers")
        lo, hi = lo + worker * size, lo + (worker + 1) * size
    return range(lo, hi)


def _xdist_worker() -> tuple[int, int]:
    """(this worker's index, the number of workers) under pytest-xdist (``gw3`` of 4: (3, 4)); else (0, 1)."""
    name = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    return (int(name[2:]), count) if name.startswith("gw") else (0, 1)


def fresh_domain_id() -> int:
    """A ROS_DOMAIN_ID from :func:`domain_range` not yet used by this test run.

    When every ID of the range has been handed out, the least recently used one is reused, so
    the longest possible time lies between two tests on one domain (a node of the earlier test
    may still be shutting down).
    """
    run_id = int(os.environ.get("ROS_DOMAIN_ID", "-1"))
    free = [d for d in domain_range() if d not in _USED and d != run_id]
    if free:
        domain = random.SystemRandom().choice(free)
    else:
        domain = _USED.pop(0)
    _USED.append(domain)
    return domain


def ros_env(domain_id: int, **extra: str) -> dict:
    """The environment for a ROS child process on ``domain_id`` (loopback discovery, checked fields)."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_PYTHON_CHECK_FIELDS="1",
               PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    env.update(extra)
    return env


def wait_until(predicate, timeout_s: float, what: str, period_s: float = 0.005):
    """Poll ``predicate()`` until it is truthy; AssertionError naming ``what`` after ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(period_s)


class Peer:
    """An rclpy node in the test process on its own context and domain, spun in a background thread.

    Use as a context manager; ``peer.node`` creates subscriptions and publishers as usual (their
    callbacks run in the spin thread).
    """

    def __init__(self, domain_id: int, name: str = "test_peer"):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        from rclpy.executors import ExternalShutdownException
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()


def ros_args(params: dict | None = None, remaps: dict | None = None) -> list:
    """``--ros-args -p name:=value ... -r from:=to ...`` (values as ROS parameter YAML; [] if none)."""
    args = []
    for name, value in (params or {}).items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, float):
            text = repr(value)
        elif isinstance(value, (list, tuple)):
            text = "[" + ",".join(repr(float(v)) if isinstance(v, (int, float)) else str(v) for v in value) + "]"
        else:
            text = str(value)
        args += ["-p", f"{name}:={text}"]
    for src, dst in (remaps or {}).items():
        args += ["-r", f"{src}:={dst}"]
    return ["--ros-args", *args] if args else []


def start_replay(domain_id: int, params: dict | None = None, remaps: dict | None = None, exe=None, env=None):
    """Start ``replay_node`` (``python -m rotor_twin.ros.replay_node`` unless ``exe`` is given) as a child process.

    ``params`` values are written as ROS parameter YAML values (floats with a decimal point).
    """
    args = ros_args(params, remaps)
    cmd = ([str(exe)] if exe else [sys.executable, "-m", "rotor_twin.ros.replay_node"])
    cmd += args
    return subprocess.Popen(cmd, env=env or ros_env(domain_id), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
