"""Running nodes until SIGINT/SIGTERM: one executor, clean shutdown, one-line errors.

``run_nodes(prog, make_nodes, args, check=...)`` initialises rclpy without its signal handlers,
runs the nodes' start-up checks on their parameter overrides (:mod:`rotor_twin.ros.startup`)
before any node exists, so that bad start-up input is refused before the process joins DDS,
builds the nodes (a signal while building raises KeyboardInterrupt, so a half-built node is
closed), then spins them in one executor until a signal sets the stop flag, which the loop checks
between callbacks: no callback is cut off and nothing is published on a context being shut down.
A node that does its work in the main thread (replay_node) passes ``work``: the executor then
spins in a background thread.

The executor is rclpy's ``EventsExecutor`` (``rclpy.experimental``): it is driven by the
middleware's events instead of rebuilding a wait set of every entity on each spin, which was
most of twin_node's CPU time (see docs/performance.md).  It cannot hand a callback the
message's MessageInfo (rclpy 9.x raises SystemError), which a twin on sim time needs (the source
timestamps decide which /clock an input belongs to), so nodes with ``needs_message_info`` set run
in the ``SingleThreadedExecutor``; so does everything with ``ROTOR_TWIN_EXECUTOR=single`` or an
rclpy without the events executor.
"""
import os
import signal
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ..config import ConfigError
from ..replay import BagError

__all__ = ["run_nodes", "make_executor", "spin_until"]

EXECUTOR_ENV = "ROTOR_TWIN_EXECUTOR"


def make_executor(nodes=()):
    """The events executor, or the single-threaded one (see the module docstring)."""
    if os.environ.get(EXECUTOR_ENV, "events") != "single" and not any(
            getattr(n, "needs_message_info", False) for n in nodes):
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass
    return SingleThreadedExecutor()


def spin_until(executor, tickers, stop):
    """Spin until ``stop``; call each ticker's ``on_tick()`` every ``tick_period_ns`` of the steady clock.

    The fixed-rate ticks of twins on wall time are kept here rather than in rclpy timers: the
    executor then only waits for messages until the next deadline (an rclpy timer costs about as
    much again per tick as the wait, measured in docs/performance.md).  A tick that
    comes late is not repeated: the next deadline is the next period boundary after now (the twin
    integrates whatever is due, so no simulated time is lost).
    """
    now = time.monotonic_ns()
    due = [now + t.tick_period_ns + i * t.tick_period_ns // len(tickers) for i, t in enumerate(tickers)]  # staggered
    while not stop.is_set():
        if tickers:
            now = time.monotonic_ns()
            for i, t in enumerate(tickers):
                if now >= due[i]:
                    t.on_tick()
                    period = t.tick_period_ns
                    due[i] += period
                    if due[i] <= now:                       # late: skip to the next boundary
                        due[i] += ((now - due[i]) // period + 1) * period
            wait_ns = min(due) - time.monotonic_ns()
            if wait_ns <= 0:
                continue
            executor.spin_once(timeout_sec=min(wait_ns * 1e-9, 0.1))
        else:
            executor.spin_once(timeout_sec=0.1)


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def run_nodes(prog, make_nodes, args=None, check=None, work=None):
    """Check the start-up input, build the nodes (``make_nodes(nodes)`` appends each to ``nodes``), run them.

    Returns the exit status.

    Parameters
    ----------
    prog : str
        The program's name, first on an error line.
    make_nodes : callable
        ``make_nodes(nodes)`` builds the nodes and appends each to ``nodes``.
    args : list of str, optional
        The process arguments (program name first; default ``sys.argv``).
    check : callable, optional
        ``check(argv)``, after ``rclpy.init`` and before the first node: the nodes' start-up checks
        (read the overrides with :func:`rotor_twin.ros.startup.start_overrides`).  rmw_fastrtps
        creates the DDS participant with the first node, so input refused here never joins DDS.
    work : callable, optional
        ``work(nodes)`` runs in this thread while a ``SingleThreadedExecutor`` spins the nodes in a
        background thread (replay_node); its return value is the exit status, and SIGINT/SIGTERM
        raise KeyboardInterrupt in it.  Without it the nodes are spun here until SIGINT/SIGTERM.

    A ConfigError, BagError or ValueError from ``check``, ``make_nodes`` or ``work`` is one line
    ``<prog>: error: ...`` and status 2.  Every node's ``close()`` (if it has one) runs before the
    node is destroyed.
    """
    argv = list(sys.argv if args is None else args)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):     # while building: stop building
        signal.signal(signum, _interrupt)
    nodes, executor, thread, code = [], None, None, 0
    try:
        if check is not None:
            check(argv)                                # no node, no participant yet
        make_nodes(nodes)                              # a partial build is cleaned up too
        if work is not None:                           # signals keep raising KeyboardInterrupt in work
            executor = SingleThreadedExecutor()
            for node in nodes:
                executor.add_node(node)
            thread = threading.Thread(target=_spin, args=(executor,), name=f"{prog}-spin", daemon=True)
            thread.start()
            code = work(nodes)
        else:
            for signum in (signal.SIGINT, signal.SIGTERM):  # while running: stop between callbacks
                signal.signal(signum, lambda *_: stop.set())
            executor = make_executor(nodes)
            for node in nodes:
                executor.add_node(node)
            spin_until(executor, [n for n in nodes if getattr(n, "tick_period_ns", None)], stop)
    except (ConfigError, BagError, ValueError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    finally:
        for node in nodes:
            if hasattr(node, "close"):
                node.close()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if thread is not None:
            thread.join(timeout=2.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def _spin(executor):
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
