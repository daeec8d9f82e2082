"""Write ROS 2 MCAP bags (rosbag2 conventions) from plain dicts, with no ROS install.

Files follow rosbag2's MCAP layout: profile ``ros2``, schema encoding ``ros2msg`` (the schema texts
of :mod:`rotor_twin.replay.schemas`), message encoding ``cdr``, channels registered on first use.

Durability: the mcap writer keeps the open chunk in memory, so a :class:`BagWriter` closes the
chunk and flushes the file to the operating system from a background thread every
``flush_period_s / 2``.  A process killed with SIGKILL therefore leaves a file from which every
message older than ``flush_period_s`` can be read with ``BagReader(path, recover=True)``.
"""
import array
import io
import os
import threading
import weakref
from collections.abc import Mapping
from typing import IO, Any, Union

import numpy as np
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from mcap_ros2._dynamic import serialize_dynamic  # the encoder behind mcap_ros2.writer.Writer

from .. import __version__
from .reader import BagError
from .schemas import message_fields, normalize_type_name, schema_text

__all__ = ["COMPRESSIONS", "BagWriter"]

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
"""Chunk compression names accepted by :class:`BagWriter`."""


def _normalize(type_name: str, value: Any, where: str) -> Any:
    """Check a message given as a dict against its definition and make it encodable.

    Unknown keys raise ValueError naming the field (mcap's encoder would silently ignore them);
    missing keys keep the ROS default (0, "", empty).  numpy arrays and tuples become lists.
    Message objects (attribute access, e.g. a decoded message or an rclpy message) pass through.
    """
    if not isinstance(value, Mapping):
        return value
    fields = {f.name: f for f in message_fields(type_name)}
    unknown = sorted(set(value) - set(fields))
    if unknown:
        raise ValueError(f"{where}: unknown field {unknown[0]!r} for {type_name} "
                         f"(fields: {', '.join(fields)})")
    out = {}
    for key, item in value.items():
        field = fields[key]
        if field.is_array:
            if isinstance(item, np.ndarray):
                item = item.tolist()
            elif isinstance(item, (tuple, array.array)):
                item = list(item)
            elif not isinstance(item, (list, bytes)):
                raise ValueError(f"{where}.{key}: expected a sequence for {field.type_name}[], "
                                 f"got {type(item).__name__}")
            if not field.is_primitive:
                item = [_normalize(field.type_name, v, f"{where}.{key}[{i}]") for i, v in enumerate(item)]
        elif not field.is_primitive:
            item = _normalize(field.type_name, item, f"{where}.{key}")
        elif isinstance(item, (np.generic,)):
            item = item.item()
        out[key] = item
    return out


class BagWriter:
    """Write a ROS 2 MCAP bag, one message at a time.

    Parameters
    ----------
    target : str, os.PathLike or binary file object
        Path of the ``.mcap`` file to create (overwritten), or a writable binary stream such as
        ``io.BytesIO`` (left open by :meth:`close`).
    chunk_size : int
        Uncompressed chunk size [bytes] at which a chunk is closed and written.
    flush_period_s : float or None
        Messages older than this [s] are on the OS (chunk closed, file flushed) even if the
        process is then killed; a background thread flushes every ``flush_period_s / 2``.
        None: no timed flushes (smaller, reproducible files for offline generation).
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    fsync : bool
        Also ``os.fsync`` at each timed flush of a file the writer opened (survives power loss,
        costs disk latency); SIGKILL durability does not need it.
    message_index : bool
        Write per-chunk message indexes (rosbag2 does; about 16 bytes per message).  Without
        them readers find messages through the chunk index alone: the file is ~3x smaller.

    Examples
    --------
    >>> import io
    >>> buf = io.BytesIO()
    >>> with BagWriter(buf) as bag:
    ...     bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 12.0}, log_time_ns=0)
    """

    def __init__(self, target: Union[str, "os.PathLike[str]", IO[bytes]], chunk_size: int = 256 * 1024,
                 flush_period_s: float | None = 1.0, compression: str = "zstd", fsync: bool = False,
                 message_index: bool = True):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, not {compression!r}")
        if flush_period_s is not None and not flush_period_s > 0.0:
            raise ValueError(f"flush_period_s must be > 0 or None, not {flush_period_s!r}")
        if isinstance(target, (str, os.PathLike)):
            self.name = os.fspath(target)
            try:
                self._file: IO[bytes] = open(self.name, "wb")  # noqa: SIM115 - closed by close()
            except OSError as exc:
                raise BagError(f"cannot create bag {self.name}: {exc.strerror}") from None
            self._owns_file = True
        else:
            self.name, self._file, self._owns_file = "<stream>", target, False
        self._fsync = fsync and self._owns_file
        indexes = IndexType.ALL if message_index else IndexType.ALL & ~IndexType.MESSAGE
        self._writer = McapWriter(self._file, chunk_size=chunk_size, compression=COMPRESSIONS[compression],
                                  index_types=indexes)
        self._writer.start(profile="ros2", library=f"rotor_twin/{__version__}")
        self._lock = threading.Lock()
        self._schemas: dict[str, int] = {}       # schema name -> schema id
        self._channels: dict[str, tuple] = {}    # topic -> (channel id, schema name, encoder)
        self._sequence: dict[str, int] = {}
        self._dirty = False
        self._closed = False
        self._count = 0
        self._stop = threading.Event()
        self._flusher = None
        if flush_period_s is not None:
            self._flusher = threading.Thread(target=_flush_loop, args=(weakref.ref(self), self._stop,
                                                                       0.5 * flush_period_s),
                                             name="rotor_twin-bag-flush", daemon=True)
            self._flusher.start()

    def write(self, topic: str, schema_name: str, message: Any, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one message; the topic's channel (and schema) is registered on first use.

        Parameters
        ----------
        topic : str
            E.g. ``"/wind_speed"``.
        schema_name : str
            A type known to :mod:`rotor_twin.replay.schemas`, e.g. ``"std_msgs/msg/Float64"``.
        message : dict or object
            Field values as (nested) dicts, e.g. ``{"data": 3.0}`` or
            ``{"header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "bearing_2"}, ...}``;
            missing fields take the ROS default, unknown ones raise ValueError.
        log_time_ns : int
            Record time [ns] (rosbag2: receive time); the reader orders messages by it.
        publish_time_ns : int, optional
            Publish time [ns]; defaults to ``log_time_ns``.
        """
        full = normalize_type_name(schema_name)
        payload = _normalize(full, message, topic)      # validate before taking the lock

        def encode(encoder):
            try:
                return encoder(payload)
            except Exception as exc:  # noqa: BLE001 - struct.error, float("x"), ... from the CDR encoder
                raise ValueError(f"{topic}: cannot encode the message as {full}: {exc}") from None

        self._append(topic, full, encode, log_time_ns, publish_time_ns)

    def write_serialized(self, topic: str, schema_name: str, data: bytes, log_time_ns: int,
                         publish_time_ns: int | None = None) -> None:
        """Append one already CDR-serialised message (e.g. ``rclpy.serialization.serialize_message``).

        The fast path for recording live ROS messages: no Python-side encoding.
        """
        self._append(topic, normalize_type_name(schema_name), lambda _encoder: bytes(data), log_time_ns,
                     publish_time_ns)

    def _append(self, topic, full, encode, log_time_ns, publish_time_ns):
        """Register the channel on first use and add one message; ``encode(encoder) -> bytes``."""
        with self._lock:
            if self._closed:
                raise BagError(f"bag {self.name} is closed; cannot write to {topic!r}")
            entry = self._channels.get(topic)
            if entry is None:
                entry = self._register(topic, full)
            channel_id, registered, encoder = entry
            if registered != full:
                raise ValueError(f"topic {topic!r} was first written as {registered}, not {full}")
            data = encode(encoder)
            seq = self._sequence[topic] = self._sequence[topic] + 1
            log_time_ns = int(log_time_ns)
            self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                                     publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
                                     sequence=seq)
            self._dirty = True
            self._count += 1

    @property
    def message_count(self) -> int:
        """Number of messages written so far."""
        return self._count

    def _register(self, topic: str, full: str) -> tuple:
        text = schema_text(full)
        schema_id = self._schemas.get(full)
        if schema_id is None:
            schema_id = self._schemas[full] = self._writer.register_schema(full, "ros2msg", text.encode())
        channel_id = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema_id)
        entry = self._channels[topic] = (channel_id, full, serialize_dynamic(full, text)[full])
        self._sequence[topic] = 0
        return entry

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the operating system."""
        with self._lock:
            if self._closed or not self._dirty:
                return
            self._writer.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
            self._dirty = False

    def close(self) -> None:
        """Write the summary and footer and close the file; safe to call twice."""
        self._stop.set()
        if self._flusher is not None and self._flusher is not threading.current_thread():
            self._flusher.join()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            if self._owns_file:
                self._file.close()
            elif isinstance(self._file, io.IOBase):
                self._file.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def _flush_loop(writer_ref: "weakref.ref[BagWriter]", stop: threading.Event, period_s: float) -> None:
    """Flush the writer every ``period_s`` until it is closed or garbage-collected."""
    while not stop.wait(period_s):
        writer = writer_ref()
        if writer is None:
            return
        writer.flush()
        del writer
