"""Write rosbag2 bags (MCAP storage) from plain dicts or CDR bytes, with no ROS install.

A :class:`BagWriter` writes what ``ros2 bag record`` writes, so ROS tools and third-party readers
(``ros2 bag info``, ``rosbags``, Foxglove) open the result:

- a bag directory ``<name>/`` holding ``<name>_0.mcap`` and, when closed, ``metadata.yaml``
  (rosbag2 format version 9); a target ending in ``.mcap`` writes that single file instead;
- MCAP profile ``ros2``, schema encoding ``ros2msg`` (texts from the ``rosbags`` typestore),
  message encoding ``cdr``; each channel's metadata holds its ``offered_qos_profiles``;
- message indexes, chunk indexes and statistics in the summary, and the ``rosbag2`` metadata
  record (the same YAML as ``metadata.yaml``).

The file is written by the official ``mcap`` writer.  It keeps the open chunk in memory, so a
background thread closes the chunk and flushes the file every ``flush_period_s / 2``: a process
killed with SIGKILL leaves a file from which every message older than ``flush_period_s`` can be
read with ``BagReader(path, recover=True)`` (the directory then has no ``metadata.yaml``, as after
a killed ``ros2 bag record``).
"""
import os
import threading
import weakref
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from mcap_ros2._dynamic import serialize_dynamic  # the encoder behind mcap_ros2.writer.Writer

from .. import __version__
from .reader import BagError
from .types import base_typestore, normalize_type_name, schema_text

__all__ = ["COMPRESSIONS", "DEFAULT_QOS", "BagWriter", "qos_yaml"]

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
"""Chunk compression names accepted by :class:`BagWriter`."""

ROS_DISTRO = "kilted"
_NEVER = {"sec": 9223372036, "nsec": 854775807}     # rosbag2's "infinite" duration
DEFAULT_QOS = {"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile"}
"""The offered QoS of a topic whose publisher did not say (rclpy's default profile)."""


def qos_yaml(profile: Mapping | None = None) -> str:
    """The ``offered_qos_profiles`` string of rosbag2 (format 9) for one publisher's QoS.

    ``profile`` holds ``history``, ``depth``, ``reliability``, ``durability`` (lower-case rosbag2
    names such as ``keep_last``, ``best_effort``, ``transient_local``); the rest is rosbag2's
    default (no deadline, lifespan or lease; automatic liveliness).
    """
    p = {**DEFAULT_QOS, **(profile or {})}
    entry = {"history": p["history"], "depth": int(p["depth"]), "reliability": p["reliability"],
             "durability": p["durability"], "deadline": dict(_NEVER), "lifespan": dict(_NEVER),
             "liveliness": "automatic", "liveliness_lease_duration": dict(_NEVER),
             "avoid_ros_namespace_conventions": False}
    return yaml.safe_dump([entry], sort_keys=False)


def _check_fields(type_name: str, value: Any, where: str) -> Any:
    """Check a message given as (nested) dicts against its type and make it encodable.

    Unknown keys raise ValueError naming the field (the CDR encoder would silently drop them);
    missing keys keep the ROS default.  numpy arrays and tuples become lists.
    """
    if not isinstance(value, Mapping):
        return value
    fields = dict(base_typestore().fielddefs[type_name][1])
    unknown = sorted(set(value) - set(fields))
    if unknown:
        raise ValueError(f"{where}: unknown field {unknown[0]!r} for {type_name} (fields: {', '.join(fields)})")
    out = {}
    for key, item in value.items():
        kind, spec = fields[key]
        if kind.name in ("ARRAY", "SEQUENCE"):
            if isinstance(item, np.ndarray):
                item = item.tolist()
            elif isinstance(item, tuple):
                item = list(item)
            elif not isinstance(item, (list, bytes)):
                raise ValueError(f"{where}.{key}: expected a sequence, got {type(item).__name__}")
            elem_kind, elem = spec[0]
            if elem_kind.name == "NAME":
                item = [_check_fields(elem, v, f"{where}.{key}[{i}]") for i, v in enumerate(item)]
        elif kind.name == "NAME":
            item = _check_fields(spec, item, f"{where}.{key}")
        elif isinstance(item, np.generic):
            item = item.item()
        out[key] = item
    return out


class BagWriter:
    """Write a rosbag2 bag (MCAP storage), one message at a time.

    Parameters
    ----------
    target : str or os.PathLike
        The bag directory to create (it must not exist, or be empty), or a path ending in
        ``.mcap`` for a single MCAP file (overwritten).
    chunk_size : int
        Uncompressed chunk size [bytes] at which a chunk is closed and written.
    flush_period_s : float or None
        Messages older than this [s] are on the OS even if the process is then killed; None: no
        timed flushes (smaller, reproducible files for offline generation).
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    fsync : bool
        Also ``os.fsync`` at each timed flush (survives power loss, costs disk latency).

    Examples
    --------
    >>> with BagWriter(tmp / "run") as bag:                                   # doctest: +SKIP
    ...     bag.write("/wind_speed", "std_msgs/msg/Float64", {"data": 12.0}, log_time_ns=0)
    """

    def __init__(self, target, chunk_size: int = 256 * 1024, flush_period_s: float | None = 1.0,
                 compression: str = "zstd", fsync: bool = False):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, not {compression!r}")
        if flush_period_s is not None and not flush_period_s > 0.0:
            raise ValueError(f"flush_period_s must be > 0 or None, not {flush_period_s!r}")
        path = Path(os.fspath(target))
        self.name = str(path)
        self.directory = None if path.suffix == ".mcap" else path
        if self.directory is not None:
            if path.exists() and (not path.is_dir() or any(path.iterdir())):
                raise BagError(f"cannot create bag {path}: it exists and is not an empty directory")
            self.mcap_path = path / f"{path.name}_0.mcap"
        else:
            self.mcap_path = path
        try:
            if self.directory is not None:
                path.mkdir(exist_ok=True)
            self._file = open(self.mcap_path, "wb")  # noqa: SIM115 - closed by close()
        except OSError as exc:
            raise BagError(f"cannot create bag {path}: {exc.strerror}") from None
        self._fsync = fsync
        self._writer = McapWriter(self._file, chunk_size=chunk_size, compression=COMPRESSIONS[compression],
                                  index_types=IndexType.ALL)
        self._writer.start(profile="ros2", library=f"rotor_twin/{__version__}")
        self._lock = threading.Lock()
        self._schemas: dict[str, int] = {}       # type name -> schema id
        self._channels: dict[str, tuple] = {}    # topic -> (channel id, type name, encoder, qos)
        self._counts: dict[str, int] = {}
        self._start_ns = self._end_ns = None
        self._dirty = self._closed = False
        self._stop = threading.Event()
        self._flusher = None
        if flush_period_s is not None:
            self._flusher = threading.Thread(target=_flush_loop, args=(weakref.ref(self), self._stop,
                                                                       0.5 * flush_period_s),
                                             name="rotor_twin-bag-flush", daemon=True)
            self._flusher.start()

    # ------------------------------------------------------------------ writing
    def add_topic(self, topic: str, type_name: str, qos: Mapping | None = None) -> None:
        """Register a topic with its publisher's QoS (else it is registered on first write)."""
        with self._lock:
            if topic not in self._channels:
                self._register(topic, normalize_type_name(type_name), qos)

    def write(self, topic: str, type_name: str, message: Any, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one message given as (nested) dicts, e.g. ``{"data": 3.0}``.

        Parameters
        ----------
        topic, type_name : str
            E.g. ``"/wind_speed"``, ``"std_msgs/msg/Float64"`` (any standard ROS 2 type).
        message : dict
            Field values; missing fields take the ROS default, unknown ones raise ValueError.
        log_time_ns, publish_time_ns : int
            Receive and publish times [ns]; the publish time defaults to the log time.
        """
        full = normalize_type_name(type_name)
        payload = _check_fields(full, message, topic)

        def encode(encoder):
            try:
                return encoder(payload)
            except Exception as exc:  # noqa: BLE001 - struct.error, float("x"), ... from the CDR encoder
                raise ValueError(f"{topic}: cannot encode the message as {full}: {exc}") from None

        self._append(topic, full, encode, log_time_ns, publish_time_ns)

    def write_serialized(self, topic: str, type_name: str, data: bytes, log_time_ns: int,
                         publish_time_ns: int | None = None) -> None:
        """Append one CDR-serialised message (e.g. ``rclpy.serialization.serialize_message``)."""
        self._append(topic, normalize_type_name(type_name), lambda _encoder: bytes(data), log_time_ns,
                     publish_time_ns)

    def _append(self, topic, full, encode, log_time_ns, publish_time_ns):
        with self._lock:
            if self._closed:
                raise BagError(f"bag {self.name} is closed; cannot write to {topic!r}")
            entry = self._channels.get(topic) or self._register(topic, full, None)
            channel_id, registered, encoder, _ = entry
            if registered != full:
                raise ValueError(f"topic {topic!r} was first written as {registered}, not {full}")
            data = encode(encoder)
            seq = self._counts[topic] = self._counts[topic] + 1
            t = int(log_time_ns)
            self._writer.add_message(channel_id=channel_id, log_time=t, data=data, sequence=seq,
                                     publish_time=t if publish_time_ns is None else int(publish_time_ns))
            self._start_ns = t if self._start_ns is None else min(self._start_ns, t)
            self._end_ns = t if self._end_ns is None else max(self._end_ns, t)
            self._dirty = True

    def _register(self, topic: str, full: str, qos: Mapping | None) -> tuple:
        text = schema_text(full)
        schema_id = self._schemas.get(full)
        if schema_id is None:
            schema_id = self._schemas[full] = self._writer.register_schema(full, "ros2msg", text.encode())
        qos_text = qos_yaml(qos)
        channel_id = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema_id,
                                                   metadata={"offered_qos_profiles": qos_text})
        entry = self._channels[topic] = (channel_id, full, serialize_dynamic(full, text)[full], qos_text)
        self._counts[topic] = 0
        return entry

    @property
    def message_count(self) -> int:
        """Number of messages written so far."""
        return sum(self._counts.values())

    # ------------------------------------------------------------------ metadata
    def bagfile_information(self) -> dict:
        """The ``rosbag2_bagfile_information`` mapping of ``metadata.yaml`` for what is written."""
        start = self._start_ns or 0
        duration = (self._end_ns - start) if self._end_ns is not None else 0
        rel = self.mcap_path.name
        count = self.message_count
        return {
            "version": 9, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": full, "serialization_format": "cdr",
                                    "offered_qos_profiles": qos_text, "type_description_hash": ""},
                 "message_count": self._counts[topic]}
                for topic, (_, full, _, qos_text) in self._channels.items()],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [rel],
            "files": [{"path": rel, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": {"writer": f"rotor_twin/{__version__}"}, "ros_distro": ROS_DISTRO,
        }

    # ------------------------------------------------------------------ lifetime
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
        """Write the rosbag2 metadata record, summary and footer, then ``metadata.yaml``; idempotent."""
        self._stop.set()
        if self._flusher is not None and self._flusher is not threading.current_thread():
            self._flusher.join()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            info = self.bagfile_information()
            text = yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False)
            self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False),
                                                  "ROS_DISTRO": ROS_DISTRO})
            self._writer.finish()
            self._file.close()
            if self.directory is not None:
                tmp = self.directory / "metadata.yaml.tmp"
                tmp.write_text(text)
                os.replace(tmp, self.directory / "metadata.yaml")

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
