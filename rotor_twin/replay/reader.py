"""Read rosbag2 bags without a ROS install: directories, split bags, bare ``.mcap`` and ``.db3`` files.

Sound bags are read with ``rosbags`` (both rosbag2 storages, its indexes, CDR through its
typestore).  A file whose writer was killed (an MCAP without footer or summary, a bag directory
without ``metadata.yaml``) is read only with ``recover=True``: the official ``mcap`` stream reader
then reads it front to back, up to the first record that cannot be read, and
:attr:`BagReader.recovery_note` says what was recovered.  Every failure a user can meet raises
:class:`BagError` with one line that tells a truncated bag (the file ends early) from a corrupt one
(bad bytes) and names the option that reads what is left (``hint``).

Times are integer nanoseconds (``log_time_ns``) as stored in the bag.
"""
import contextlib
import os
import re
import struct
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .types import FLOAT64, bag_typestore, check_payload, normalize_type_name

__all__ = ["MCAP_MAGIC", "BagError", "BagMessage", "BagReader", "RawMessage", "read_float64_series",
           "storage_files"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
_FOOTER_SIZE = 1 + 8 + 20
DEFAULT_HINT = "open it with recover=True to read them"


class BagError(Exception):
    """A bag cannot be read or written; ``str(error)`` is one line meant for the user."""


class BagMessage(NamedTuple):
    """A decoded message: ``message`` has attribute access (``msg.data``, ``msg.header.stamp.sec``)."""

    topic: str
    log_time_ns: int
    message: object


class RawMessage(NamedTuple):
    """A message as stored: ``data`` is the CDR payload (what ``rclpy.serialization`` reads)."""

    topic: str
    log_time_ns: int
    data: bytes


class _Float64(NamedTuple):
    data: float


class _Topic(NamedTuple):
    type_name: str
    msgdef: str
    count: int


@contextlib.contextmanager
def _damage(message: str) -> Iterator[None]:
    """Turn any failure inside rosbags / mcap on bad bytes into ``BagError(f"{message} ({detail})")``."""
    try:
        yield
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - those libraries raise many types on damaged data
        raise BagError(f"{message} ({' '.join(str(exc).split()) or type(exc).__name__})") from None


def _natural(path: Path):
    return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", path.name)]


def storage_files(path: Path) -> tuple[list[Path], bool]:
    """The storage files of a bag in replay order, and whether it has ``metadata.yaml``.

    A directory lists the files its ``metadata.yaml`` names (split bags: in order), or without it
    every ``.mcap``/``.db3`` inside, in natural order (``x_2`` before ``x_10``).
    """
    if not path.is_dir():
        return [path], False
    meta = path / "metadata.yaml"
    if meta.is_file():
        import yaml
        with _damage(f"{path}: unreadable metadata.yaml"):
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            files = [path / f for f in info["relative_file_paths"]]
        return files, True
    files = sorted((p for p in path.iterdir() if p.suffix in (".mcap", ".db3")), key=_natural)
    if not files:
        raise BagError(f"{path} is a directory without metadata.yaml or .mcap/.db3 files: not a rosbag2 bag")
    return files, False


def _sound_mcap(path: Path) -> bool:
    """Whether an MCAP file ends with a footer and the closing magic (its writer closed it)."""
    size = path.stat().st_size
    if size < 2 * len(MCAP_MAGIC) + _FOOTER_SIZE:
        return False
    with open(path, "rb") as f:
        f.seek(-(_FOOTER_SIZE + 8), os.SEEK_END)
        tail = f.read()
    return tail[-8:] == MCAP_MAGIC and tail[0] == 0x02


def _scan_mcap(path: Path) -> tuple[dict, list, str | None, bool]:
    """Read an MCAP front to back with the official stream reader, stopping at the first bad record.

    Returns (topics {topic: _Topic}, messages [(topic, log_time, data)] in log-time order,
    problem or None, corrupt).
    """
    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    size = path.stat().st_size
    schemas, channels, rows, counts = {}, {}, [], {}
    problem, corrupt = None, False
    with open(path, "rb") as f:
        # a record longer than 4 GiB is garbage (corrupt); one that runs past the end was cut (truncated)
        reader = StreamReader(f, validate_crcs=True, record_size_limit=1 << 32)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in channels:
                    topic = channels[record.channel_id].topic
                    rows.append((topic, record.log_time, record.data))
                    counts[topic] = counts.get(topic, 0) + 1
        except (EndOfFile, struct.error):
            problem = f"the file ends at byte {size} inside a record or before its footer"
        except Exception as exc:  # noqa: BLE001 - CRC, record length, decompression, parse errors
            problem, corrupt = f"{' '.join(str(exc).split()) or type(exc).__name__} near byte {f.tell()}", True
    topics = {}
    for ch in channels.values():
        schema = schemas.get(ch.schema_id)
        name = schema.name if schema is not None else ""
        topics[ch.topic] = _Topic(name, schema.data.decode() if schema is not None else "", counts.get(ch.topic, 0))
    rows.sort(key=lambda r: r[1])          # stable: file order within one log time
    return topics, rows, problem, corrupt


class BagReader:
    """Read a rosbag2 bag: topics, time span and messages in log-time order.

    Parameters
    ----------
    source : str or os.PathLike
        A bag directory (``metadata.yaml`` and its ``.mcap`` or ``.db3`` files, split bags in
        order), or one ``.mcap`` or ``.db3`` file.
    recover : bool
        Read a truncated or damaged MCAP front to back, up to the first unreadable record,
        instead of refusing it.
    hint : str
        How the user of the tool that was run reads a damaged bag anyway; it ends the message
        for a truncated or corrupt bag (e.g. ``"replay it with -p recover:=true"``).

    Attributes
    ----------
    name : str
        The path, used in messages.
    truncated : bool
        True when something was cut off (the bag was read with ``recover``).
    recovery_note : str or None
        One line saying what ``recover=True`` read and why it stopped; None for a sound bag.
    """

    def __init__(self, source, *, recover: bool = False, hint: str = DEFAULT_HINT):
        path = Path(os.fspath(source))
        self.name = str(path)
        self.truncated, self.recovery_note = False, None
        self._readers, self._rows = [], None
        if not path.exists():
            raise BagError(f"bag not found: {self.name}")
        files, has_meta = storage_files(path)
        for f in files:
            if not f.is_file():
                raise BagError(f"{self.name}: {f.name}, named in metadata.yaml, is missing")
            if f.stat().st_size == 0:
                raise BagError(f"{f} is empty (0 bytes), not a bag")
            with open(f, "rb") as fh:
                head = fh.read(16)
            if not (head.startswith(MCAP_MAGIC) or head == SQLITE_MAGIC):
                raise BagError(f"{f} is not a rosbag2 bag (neither MCAP nor sqlite3)")
            if head.startswith(MCAP_MAGIC) and f.suffix != ".mcap":
                raise BagError(f"{f} is an MCAP file: name it *.mcap")
            if head == SQLITE_MAGIC and f.suffix != ".db3":
                raise BagError(f"{f} is an sqlite3 file: name it *.db3")
        damaged = [f for f in files if f.suffix == ".mcap" and not _sound_mcap(f)]
        try:
            if damaged:
                self._open_stream(files, damaged, recover, hint)
            else:
                self._open_rosbags(path if has_meta else None, files, recover, hint)
        except BaseException:
            self.close()
            raise

    # ----------------------------------------------------------------- opening
    def _open_rosbags(self, directory, files, recover, hint):
        from rosbags.rosbag2 import Reader
        self._topics: dict[str, _Topic] = {}
        self._start_ns = self._end_ns = None
        for target in ([directory] if directory is not None else files):
            try:
                with _damage(f"{target} is corrupt"):
                    reader = Reader(target)
                    reader.open()
            except BagError as exc:
                if recover and all(f.suffix == ".mcap" for f in files):
                    self._open_stream(files, files, recover, hint)
                    return
                raise BagError(f"{exc} - {hint}") from None
            self._readers.append(reader)
            for conn in reader.connections:
                old = self._topics.get(conn.topic)
                msgdef = conn.msgdef.data if conn.msgdef is not None else ""
                self._topics[conn.topic] = _Topic(conn.msgtype, msgdef or (old.msgdef if old else ""),
                                                  conn.msgcount + (old.count if old else 0))
            if reader.message_count:
                start, end = reader.start_time, reader.end_time - 1
                self._start_ns = start if self._start_ns is None else min(self._start_ns, start)
                self._end_ns = end if self._end_ns is None else max(self._end_ns, end)
        self._hint = hint

    def _open_stream(self, files, damaged, recover, hint):
        self._topics, rows = {}, []
        notes = []
        for f in files:
            topics, file_rows, problem, corrupt = _scan_mcap(f)
            for topic, t in topics.items():
                old = self._topics.get(topic)
                self._topics[topic] = t._replace(count=t.count + (old.count if old else 0))
            rows += file_rows
            if problem is None:
                continue
            what = "is corrupt" if corrupt else "is truncated (its writer did not close it)"
            span = (f" ({(file_rows[-1][1] - file_rows[0][1]) * 1e-9:.3f} s from the first)" if file_rows else "")
            if not recover:
                raise BagError(f"{f} {what}: {problem}; {len(file_rows)} messages before it are readable{span}"
                               f" - {hint}")
            notes.append(f"{f} {what}: {problem}; recovered {len(file_rows)} messages{span}")
        self._rows = rows
        self._start_ns = min((r[1] for r in rows), default=None)
        self._end_ns = max((r[1] for r in rows), default=None)
        self.truncated = True
        self.recovery_note = "; ".join(notes) or None
        self._hint = hint
        del damaged

    # ------------------------------------------------------------------ queries
    def topics(self) -> dict[str, str]:
        """Return ``{topic: type name}``, e.g. ``{"/wind_speed": "std_msgs/msg/Float64"}``."""
        return {topic: t.type_name for topic, t in self._topics.items()}

    def message_counts(self) -> dict[str, int]:
        """Return ``{topic: number of messages}`` (recovered ones only, for a damaged bag)."""
        return {topic: t.count for topic, t in self._topics.items()}

    @property
    def message_count(self) -> int:
        """Total number of messages in the bag."""
        return sum(self.message_counts().values())

    @property
    def start_ns(self) -> int | None:
        """Log time of the first message [ns], None for a bag without messages."""
        return self._start_ns

    @property
    def end_ns(self) -> int | None:
        """Log time of the last message [ns], None for a bag without messages."""
        return self._end_ns

    def expect_type(self, topic: str, type_name: str) -> None:
        """Raise BagError unless ``topic`` is in the bag with type ``type_name`` (``pkg/msg/Type``)."""
        self._select([topic])
        found, wanted = self._topics[topic].type_name, normalize_type_name(type_name)
        if found != wanted:
            raise BagError(f"topic {topic!r} in {self.name} has type {found or '(no schema)'}, expected {wanted}")

    def _select(self, topics: str | Iterable[str] | None) -> list[str]:
        if isinstance(topics, str):
            topics = [topics]
        if topics is None:
            return list(self._topics)
        topics = list(topics)
        for topic in topics:
            if topic not in self._topics:
                listed = ", ".join(sorted(self._topics)) or "(none)"
                raise BagError(f"topic {topic!r} is not in {self.name}; available topics: {listed}")
        return topics

    def raw_messages(self, topics: str | Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Yield :class:`RawMessage` (topic, log_time_ns, CDR bytes) in log-time order."""
        return self._raw(set(self._select(topics)))      # validate now, iterate lazily

    def _raw(self, chosen: set) -> Iterator[RawMessage]:
        if self._rows is not None:
            for topic, t, data in self._rows:
                if topic in chosen:
                    yield RawMessage(topic, t, data)
            return
        got = dict.fromkeys(chosen, 0)
        try:
            for reader in self._readers:
                conns = [c for c in reader.connections if c.topic in chosen]
                if conns:
                    for conn, t, data in reader.messages(connections=conns):
                        got[conn.topic] += 1
                        yield RawMessage(conn.topic, t, bytes(data))
        except Exception as exc:  # noqa: BLE001 - rosbags raises many types on damaged data
            detail = " ".join(str(exc).split()) or type(exc).__name__
            raise BagError(f"{self.name} is corrupt: {detail} (after {sum(got.values())} readable messages)"
                           f" - {self._hint}") from None
        short = {t: n for t, n in got.items() if n != self._topics[t].count}
        if short:      # a damaged index makes readers skip messages without a word
            topic = next(iter(short))
            raise BagError(f"{self.name} is corrupt: its index promises {self._topics[topic].count} messages on "
                           f"{topic!r}, {short[topic]} could be read - {self._hint}")

    def typestore(self):
        """A ``rosbags`` typestore that knows every type of this bag."""
        if not hasattr(self, "_store"):
            self._store = bag_typestore((t.type_name, t.msgdef) for t in self._topics.values())
        return self._store

    def check(self, message: RawMessage) -> object:
        """Decode one raw message against its topic's type; BagError naming topic and time if it does not fit."""
        type_name, data = self._topics[message.topic].type_name, message.data
        if type_name == FLOAT64 and len(data) == 12 and data[0] == 0 and data[1] in (0, 1):
            return _Float64(struct.unpack("<d" if data[1] & 1 else ">d", data[4:])[0])   # the fast path
        try:
            return check_payload(self.typestore(), type_name, data)
        except ValueError as exc:
            raise BagError(f"{self.name}: the message on {message.topic!r} at log time {message.log_time_ns} ns "
                           f"does not match its schema: {exc}") from None

    def messages(self, topics: str | Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Yield :class:`BagMessage` (topic, log_time_ns, decoded message) in log-time order."""
        raw = self.raw_messages(topics)
        return (BagMessage(m.topic, m.log_time_ns, self.check(m)) for m in raw)

    def float64_series(self, topic: str) -> tuple[np.ndarray, np.ndarray]:
        """Read a ``std_msgs/msg/Float64`` topic: (log_time_ns int64 (n,), values float64 (n,)).

        Every payload is checked: a message that is not a CDR float64 raises BagError.
        """
        self.expect_type(topic, FLOAT64)
        times, values = [], []
        for message in self.raw_messages(topic):
            data = message.data
            times.append(message.log_time_ns)
            # Fast path, 10x quicker than the generic decoder: a 4-byte CDR encapsulation header
            # (byte 1: 0x00/0x01 = CDR big/little endian) then the float64, nothing else.
            if len(data) == 12 and data[0] == 0 and data[1] in (0, 1):
                values.append(struct.unpack("<d" if data[1] & 1 else ">d", data[4:])[0])
            else:
                values.append(self.check(message).data)
        return np.array(times, dtype=np.int64), np.array(values, dtype=np.float64)

    # ---------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Close the storage files."""
        for reader in self._readers:
            with contextlib.suppress(Exception):
                reader.close()
        self._readers = []

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def read_float64_series(path, topic: str, *, recover: bool = False,
                        hint: str = DEFAULT_HINT) -> tuple[np.ndarray, np.ndarray]:
    """Read a ``std_msgs/msg/Float64`` topic of a bag as (time, value) arrays.

    Returns
    -------
    t_s : ndarray of float64, shape (n,)
        Log time [s] relative to the bag's first message (of any topic), computed from integer
        nanoseconds, so a bag stamped with wall-clock time gives the same axis as one from 0.
    values : ndarray of float64, shape (n,)
        The ``data`` of each message, in the topic's units.
    """
    with BagReader(path, recover=recover, hint=hint) as bag:
        log_time_ns, values = bag.float64_series(topic)
        start = bag.start_ns if bag.start_ns is not None else 0
    return (log_time_ns - start) / 1e9, values   # int64 difference first: exact at 1.7e18 ns
