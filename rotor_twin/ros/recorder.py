"""Record the twin's topics to a rosbag2 bag (MCAP storage) without ever stopping the twin.

Messages are serialised by rclpy's C serialiser in the caller's thread (the node reuses its
message objects) and handed as raw CDR to a bounded queue; one background thread appends them to
the bag, each topic registered with the QoS it is offered with (publishers) or subscribed with
(inputs), as ``ros2 bag record`` stores it.  The same thread closes the open chunk and flushes the
file every ``flush_period_s / 2``, so a SIGKILL loses at most about that much data.

Faults stay here: a write error (disk full, file removed, permission) stops the recording, keeps
the reason and what had been written, :meth:`Recorder.status` reports it as ERROR and the
``on_error`` callback (twin_node: its logger's ``error``) gets the same line, once; a full queue
(a disk slower than the twin) drops messages and reports WARN.  ``write`` never raises
and never blocks, so the twin keeps integrating and publishing whatever the disk does.
"""
import queue
import threading
import time

from ..monitor import ERROR, OK, WARN
from ..replay import BagWriter

__all__ = ["Recorder", "qos_dict", "type_name", "QUEUE_MESSAGES"]

QUEUE_MESSAGES = 20000
"""Messages the queue holds (about 2 s of the twin's output at the defaults) before it drops."""

_STOP = object()


def type_name(msg):
    """'pkg/msg/Type' of a ROS message instance."""
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def qos_dict(profile):
    """An rclpy QoSProfile in rosbag2's terms: history, depth, reliability, durability."""
    return {"history": profile.history.name.lower(), "depth": int(profile.depth),
            "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower()}


class Recorder:
    """``write(topic, msg, t_ns, qos)``: one message at ROS time ``t_ns`` [ns]; ``close()`` completes the bag.

    Parameters
    ----------
    path : str or os.PathLike
        Bag directory, or a path ending in ``.mcap`` (see :class:`~rotor_twin.replay.BagWriter`).
    flush_period_s : float
        Data older than this [s] is on the operating system.
    serialize : callable
        ``serialize(msg) -> bytes`` (rclpy.serialization.serialize_message).
    queue_messages : int
        Bound of the queue between the twin and the writer thread.
    on_error : callable, optional
        ``on_error(message)``, called once when the recording stops (from the writer thread, or
        from :meth:`close`), with the message :meth:`status` reports.
    """

    def __init__(self, path, flush_period_s, serialize, queue_messages=QUEUE_MESSAGES, on_error=None):
        self.path = str(path)
        self.writer = BagWriter(path, chunk_size=64 * 1024, flush_period_s=None)
        self.serialize = serialize
        self._types = {}
        self._queue = queue.Queue(maxsize=int(queue_messages))
        self._period_s = 0.5 * float(flush_period_s)
        self.error = None           # why the recording stopped (str), or None
        self.on_error = on_error
        self._fail_lock = threading.Lock()
        self.written = 0            # messages handed to the bag writer
        self.dropped = 0            # messages not recorded because the queue was full
        self.last_ns = None         # log time of the last message written
        self._thread = threading.Thread(target=self._run, name="rotor_twin-recorder", daemon=True)
        self._thread.start()

    # -- the twin's side -------------------------------------------------------------------
    def write(self, topic, msg, t_ns, qos=None):
        """Queue one message; never raises, never blocks (a full queue drops and counts it)."""
        if self.error is None:
            self.write_serialized(topic, type_name(msg), self.serialize(msg), t_ns, qos)

    def write_serialized(self, topic, msg_type, data, t_ns, qos=None):
        """Queue one serialized message (CDR bytes) of type ``msg_type`` ('pkg/msg/Type'), as :meth:`write`."""
        if self.error is not None:
            return
        kind = self._types.get(topic)
        if kind is None:
            kind = self._types[topic] = (msg_type, qos_dict(qos) if qos is not None else None)
        try:
            self._queue.put_nowait((topic, kind, data, int(t_ns)))
        except queue.Full:
            self.dropped += 1

    def status(self):
        """(level, message, values) for /diagnostics."""
        values = {"file": self.path, "messages": str(self.written), "dropped": str(self.dropped),
                  "last_log_time_s": "" if self.last_ns is None else f"{self.last_ns * 1e-9:.9f}"}
        if self.error is not None:
            return ERROR, self._stopped_message(), values
        if self.dropped:
            return WARN, f"recording to {self.path}: {self.dropped} messages dropped (the disk is too slow)", values
        return OK, f"recording to {self.path}: {self.written} messages", values

    def close(self, timeout_s=30.0):
        """Write what is queued, complete the bag (metadata, summary) and stop the thread."""
        if self._thread.is_alive():
            try:
                self._queue.put(_STOP, timeout=timeout_s)
            except queue.Full:
                self._fail("the queue did not drain at shutdown")
            self._thread.join(timeout_s)

    # -- the writer thread -----------------------------------------------------------------
    def _run(self):
        registered = set()
        next_flush = time.monotonic() + self._period_s
        try:
            while True:
                try:
                    item = self._queue.get(timeout=max(0.0, next_flush - time.monotonic()))
                except queue.Empty:
                    item = None
                if item is _STOP:
                    break
                if item is not None:
                    topic, (name, qos), data, t_ns = item
                    if topic not in registered:
                        self.writer.add_topic(topic, name, qos)
                        registered.add(topic)
                    self.writer.write_serialized(topic, name, data, t_ns)
                    self.written += 1
                    self.last_ns = t_ns
                if time.monotonic() >= next_flush:
                    self.writer.flush()
                    next_flush = time.monotonic() + self._period_s
            self.writer.close()
        except Exception as exc:  # noqa: BLE001 - any failure of the side output stops it, never the twin
            self._fail(f"{type(exc).__name__}: {exc}")

    def _stopped_message(self):
        upto = "" if self.last_ns is None else f", the last at {self.last_ns * 1e-9:.3f} s"
        return (f"recording stopped: {self.error}; {self.written} messages were written to {self.path} "
                f"before it{upto}; the twin runs on")

    def _fail(self, reason):
        with self._fail_lock:
            first = self.error is None
            if first:
                self.error = reason
        if first and self.on_error is not None:
            try:
                self.on_error(self._stopped_message())
            except Exception:  # noqa: BLE001, S110 - a logger that fails must not stop the twin either
                pass
        try:
            self.writer.close()
        except Exception:  # noqa: BLE001, S110 - the bag is already lost; the reason above says why
            pass
        while True:                  # let go of what is queued
            try:
                self._queue.get_nowait()
            except queue.Empty:
                return
