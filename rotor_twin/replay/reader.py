"""Read ROS 2 MCAP bags (rosbag2 ``ros2`` profile, CDR messages) without a ROS install.

Every failure a user can meet (missing file, not an MCAP file, corrupt or truncated file, wrong
profile or encoding, unknown topic, unexpected type) raises :class:`BagError` with a one-line
message.  A file whose writer was killed (no summary or footer) is refused unless it is opened
with ``recover=True``; it is then read front to back without the index, up to the first record
that cannot be read, and :attr:`BagReader.recovery_note` says what was recovered.

Times are integer nanoseconds (``log_time_ns``) as stored in the bag; :func:`read_float64_series`
also gives seconds relative to the bag's first message.
"""
import contextlib
import io
import os
import struct
from collections.abc import Iterable, Iterator
from typing import IO, NamedTuple, Union

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Header, Message, Schema, Statistics
from mcap.stream_reader import breakup_chunk
from mcap_ros2.decoder import DecoderFactory

from .schemas import FLOAT64, normalize_type_name

__all__ = ["MCAP_MAGIC", "BagError", "BagMessage", "BagReader", "RawMessage", "read_float64_series"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_SIZE = 1 + 8 + 20                      # opcode, length, summary_start, summary_offset_start, crc
_KNOWN_OPCODES = {int(op) for op in Opcode}
Source = Union[str, "os.PathLike[str]", IO[bytes]]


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


def _opcode_name(opcode: int) -> str:
    return Opcode(opcode).name.lower() if opcode in _KNOWN_OPCODES else f"private (0x{opcode:02x})"


@contextlib.contextmanager
def _damage(message: str) -> Iterator[None]:
    """Turn a failure inside mcap / mcap_ros2 into ``BagError(f"{message} ({detail})")``.

    On bad bytes those libraries raise many types (McapError, struct.error, CRC ValueError, zstd
    and lz4 errors, KeyError, UnicodeDecodeError), so all of them mean "this data is damaged".
    """
    try:
        yield
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - see the docstring
        raise BagError(f"{message} ({exc})") from None


class BagReader:
    """Read a ROS 2 MCAP bag: topics, time span and messages in log-time order.

    Parameters
    ----------
    source : str, os.PathLike or binary file object
        Path of an ``.mcap`` file, or a seekable binary stream (e.g. ``io.BytesIO``); a stream
        is not closed by :meth:`close`.
    recover : bool
        Read a damaged bag front to back without its index, up to the first unreadable record,
        instead of refusing it.  Messages are then held in memory if they are out of order.

    Attributes
    ----------
    name : str
        The path (or ``"<stream>"``), used in messages.
    truncated : bool
        True when the bag has no footer (its writer did not close it) or was cut at damage.
    recovery_note : str or None
        One line saying what ``recover=True`` read and why it stopped; None for a sound bag.

    Raises
    ------
    BagError
        For a missing, empty, non-MCAP, non-ROS 2, corrupt or (without ``recover``) truncated bag.
    """

    def __init__(self, source: Source, *, recover: bool = False):
        if isinstance(source, (str, os.PathLike)):
            self.name = os.fspath(source)
            if not os.path.exists(self.name):
                raise BagError(f"bag file not found: {self.name}")
            if os.path.isdir(self.name):
                raise BagError(f"{self.name} is a directory; pass the .mcap file inside it")
            self._stream: IO[bytes] = open(self.name, "rb")  # noqa: SIM115 - closed by close()
            self._owns_stream = True
        else:
            self.name, self._stream, self._owns_stream = "<stream>", source, False
            if not source.seekable():
                raise BagError("the bag stream is not seekable; read it into io.BytesIO first")
        try:
            self._open(recover)
        except BaseException:
            self.close()
            raise

    # ----------------------------------------------------------------- opening
    def _open(self, recover: bool) -> None:
        self._size = self._stream.seek(0, io.SEEK_END)
        if self._size == 0:
            raise BagError(f"{self.name} is empty (0 bytes), not an MCAP bag")
        self._stream.seek(0)
        if self._stream.read(8) != MCAP_MAGIC:
            raise BagError(f"{self.name} is not an MCAP file (bad magic bytes)")
        head = self._stream.read(9)
        if len(head) < 9 or head[0] != Opcode.HEADER:
            raise BagError(f"{self.name} is truncated or corrupt: no MCAP header record after the magic")
        length = struct.unpack("<Q", head[1:])[0]
        if 17 + length > self._size:
            raise BagError(f"{self.name} is truncated: the file ends inside the MCAP header record")
        with _damage(f"{self.name} is corrupt: unreadable MCAP header record"):
            header = Header.read(ReadDataStream(io.BytesIO(self._stream.read(length))))
        if header.profile != "ros2":
            raise BagError(f"{self.name} has MCAP profile {header.profile!r}, expected 'ros2' (a ROS 2 bag)")
        self.truncated, self.recovery_note, self._summary = False, None, None
        if not recover and self._has_footer():
            self._summary = self._read_summary()
        if self._summary is not None:
            stats: Statistics = self._summary.statistics
            self._schemas, self._channels = self._summary.schemas, self._summary.channels
            self._counts = dict(stats.channel_message_counts)
            self._start_ns = stats.message_start_time if stats.message_count else None
            self._end_ns = stats.message_end_time if stats.message_count else None
            return
        problem, corrupt = self._scan()
        if problem is None:
            return
        n = sum(self._counts.values())
        span = f" ({(self._end_ns - self._start_ns) * 1e-9:.3f} s from the first)" if n else ""
        what = "is corrupt" if corrupt else "is truncated (no footer: its writer did not close it)"
        if not recover:
            raise BagError(f"{self.name} {what}: {problem}; {n} messages before it are readable{span}"
                           " - open it with recover=True to read them")
        self.truncated = True
        self.recovery_note = f"{self.name} {what}: {problem}; recovered {n} messages{span}"

    def _has_footer(self) -> bool:
        if self._size < 8 + _FOOTER_SIZE + 8:
            return False
        self._stream.seek(-(_FOOTER_SIZE + 8), io.SEEK_END)
        tail = self._stream.read(_FOOTER_SIZE + 8)
        return tail[-8:] == MCAP_MAGIC and tail[0] == Opcode.FOOTER

    def _read_summary(self):
        """Return the summary (None if the file has none or it lacks statistics); BagError if unreadable."""
        self._stream.seek(0)
        with _damage(f"{self.name} is corrupt: unreadable summary section"):
            self._indexed = SeekingReader(self._stream, validate_crcs=True)
            summary = self._indexed.get_summary()
        if summary is None or summary.statistics is None:
            return None
        return summary

    def _records(self, state: dict) -> Iterator[object]:
        """Yield the records of the file in order, parsing chunks; stop (never raise) at the first bad one.

        ``state`` receives ``problem`` (None when the footer was reached) and ``corrupt``.
        """
        state.update(problem=None, corrupt=False)
        offset = 8
        self._stream.seek(offset)
        while True:
            head = self._stream.read(9)
            if len(head) < 9:
                state["problem"] = ("the file ends without a footer" if not head
                                    else f"the file ends inside a record header at byte {offset}")
                return
            opcode, length = struct.unpack("<BQ", head)
            if (opcode not in _KNOWN_OPCODES and opcode < 0x80) or length > self._size:   # 0x80+: private records
                state.update(problem=f"invalid record (opcode 0x{opcode:02x}, length {length}) at byte {offset}",
                             corrupt=True)
                return
            if offset + 9 + length > self._size:
                state["problem"] = (f"the file ends inside a record at byte {offset} "
                                    f"({self._size - offset - 9} of {length} bytes present)")
                return
            body = self._stream.read(length)
            try:
                with _damage(f"unreadable {_opcode_name(opcode)} record at byte {offset}"):
                    records = self._parse(opcode, body)
            except BagError as exc:
                state.update(problem=str(exc), corrupt=True)
                return
            yield from records
            if opcode == Opcode.FOOTER:
                return
            offset += 9 + length

    @staticmethod
    def _parse(opcode: int, body: bytes) -> list[object]:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.CHUNK:
            return breakup_chunk(Chunk.read(stream), validate_crc=True)
        if opcode == Opcode.MESSAGE:
            return [Message.read(stream, len(body))]
        reader = {Opcode.SCHEMA: Schema.read, Opcode.CHANNEL: Channel.read, Opcode.FOOTER: Footer.read}.get(opcode)
        return [reader(stream)] if reader else []   # indexes, statistics, attachments, metadata: skipped

    def _scan(self) -> tuple[str | None, bool]:
        """Collect schemas, channels, counts and time span in one pass; return (problem, corrupt)."""
        self._schemas, self._channels, self._counts = {}, {}, {}
        self._start_ns = self._end_ns = last = None
        self._in_order = True   # log times never decrease in file order: stream without sorting
        state: dict = {}
        for record in self._records(state):
            if isinstance(record, Schema):
                self._schemas[record.id] = record
            elif isinstance(record, Channel):
                self._channels[record.id] = record
            elif isinstance(record, Message) and record.channel_id in self._channels:
                self._counts[record.channel_id] = self._counts.get(record.channel_id, 0) + 1
                t = record.log_time
                self._start_ns = t if self._start_ns is None else min(self._start_ns, t)
                self._end_ns = t if self._end_ns is None else max(self._end_ns, t)
                self._in_order = self._in_order and (last is None or t >= last)
                last = t
        return state["problem"], state["corrupt"]

    # ------------------------------------------------------------------ queries
    def topics(self) -> dict[str, str]:
        """Return ``{topic: schema name}``, e.g. ``{"/wind_speed": "std_msgs/msg/Float64"}``."""
        return {ch.topic: self._schema_name(ch) for ch in self._channels.values()}

    def message_counts(self) -> dict[str, int]:
        """Return ``{topic: number of messages}`` (recovered ones only, for a truncated bag)."""
        return {ch.topic: self._counts.get(cid, 0) for cid, ch in self._channels.items()}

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

    def _schema_name(self, channel: Channel) -> str:
        schema = self._schemas.get(channel.schema_id)
        return schema.name if schema is not None else ""

    def expect_type(self, topic: str, schema_name: str) -> None:
        """Raise BagError unless ``topic`` is in the bag with type ``schema_name`` (``pkg/msg/Type``)."""
        self._select([topic])
        found, wanted = self.topics()[topic], normalize_type_name(schema_name)
        try:
            same = normalize_type_name(found) == wanted
        except ValueError:
            same = False
        if not same:
            raise BagError(f"topic {topic!r} in {self.name} has type {found or '(no schema)'}, expected {wanted}")

    def _select(self, topics: str | Iterable[str] | None) -> dict[int, Channel]:
        """Channels of the requested topics; BagError for unknown topics or non-ROS 2 encodings."""
        if isinstance(topics, str):
            topics = [topics]
        available = self.topics()
        if topics is not None:
            topics = list(topics)
            for topic in topics:
                if topic not in available:
                    listed = ", ".join(sorted(available)) or "(none)"
                    raise BagError(f"topic {topic!r} is not in {self.name}; available topics: {listed}")
        chosen = {cid: ch for cid, ch in self._channels.items() if topics is None or ch.topic in topics}
        for ch in chosen.values():
            schema = self._schemas.get(ch.schema_id)
            encoding = schema.encoding if schema is not None else "(no schema)"
            if ch.message_encoding != "cdr" or encoding != "ros2msg":
                raise BagError(f"topic {ch.topic!r} in {self.name} uses message encoding {ch.message_encoding!r}"
                               f" and schema encoding {encoding!r}; only ROS 2 'cdr' + 'ros2msg' is supported")
        return chosen

    def raw_messages(self, topics: str | Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Yield :class:`RawMessage` (topic, log_time_ns, CDR bytes) in log-time order.

        Parameters
        ----------
        topics : str or iterable of str, optional
            Topics to read; all when None.
        """
        return self._raw(self._select(topics))   # validate now, iterate lazily

    def _raw(self, chosen: dict[int, Channel]) -> Iterator[RawMessage]:
        if self._summary is not None:
            with _damage(f"{self.name} is corrupt"):
                for _, channel, message in self._indexed.iter_messages(topics=[ch.topic for ch in chosen.values()]):
                    yield RawMessage(channel.topic, message.log_time, message.data)
            return
        selected = (r for r in self._records({}) if isinstance(r, Message) and r.channel_id in chosen)
        if not self._in_order:
            selected = iter(sorted(selected, key=lambda m: m.log_time))
        for message in selected:
            yield RawMessage(chosen[message.channel_id].topic, message.log_time, message.data)

    def messages(self, topics: str | Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Yield :class:`BagMessage` (topic, log_time_ns, decoded message) in log-time order.

        Parameters
        ----------
        topics : str or iterable of str, optional
            Topics to read; all when None.
        """
        chosen = self._select(topics)
        return self._decoded(chosen, self._raw(chosen))

    def _decoded(self, chosen: dict[int, Channel], raw: Iterator[RawMessage]) -> Iterator[BagMessage]:
        factory = DecoderFactory()
        decoders = {}
        schema_of = {ch.topic: self._schemas.get(ch.schema_id) for ch in chosen.values()}
        for topic, log_time_ns, data in raw:
            with _damage(f"cannot decode a message on {topic!r} in {self.name} at log time {log_time_ns} ns"):
                decoder = decoders.get(topic)
                if decoder is None:
                    decoder = decoders[topic] = factory.decoder_for("cdr", schema_of[topic])
                message = decoder(data)
            yield BagMessage(topic, log_time_ns, message)

    def float64_series(self, topic: str) -> tuple[np.ndarray, np.ndarray]:
        """Read a ``std_msgs/msg/Float64`` topic as arrays.

        Returns
        -------
        log_time_ns : ndarray of int64, shape (n,)
            Absolute log times [ns].
        values : ndarray of float64, shape (n,)
            The ``data`` field of each message.
        """
        self.expect_type(topic, FLOAT64)
        times, values = [], []
        for _, t, data in self.raw_messages(topic):
            times.append(t)
            # Fast path, 10x quicker than the generic decoder: a 4-byte CDR encapsulation header
            # (byte 1: 0x00/0x01 = CDR big/little endian, 0x06/0x07 = plain CDR2) then the float64.
            if len(data) == 12 and data[0] == 0 and data[1] in (0, 1, 6, 7):
                values.append(struct.unpack("<d" if data[1] & 1 else ">d", data[4:])[0])
            else:
                values.append(None)
        if None in values:   # anything unusual: let the generic decoder read (or reject) the topic
            values = [m.data for _, _, m in self.messages(topic)]
        return np.array(times, dtype=np.int64), np.array(values, dtype=np.float64)

    # ---------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Close the file (a stream passed in stays open)."""
        if self._owns_stream and not self._stream.closed:
            self._stream.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def read_float64_series(path: Source, topic: str, *, recover: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Read a ``std_msgs/msg/Float64`` topic of a bag as (time, value) arrays.

    Parameters
    ----------
    path : str, os.PathLike or binary stream
        The bag.
    topic : str
        E.g. ``"/wind_speed"``.
    recover : bool
        See :class:`BagReader`.

    Returns
    -------
    t_s : ndarray of float64, shape (n,)
        Log time [s] relative to the bag's first message (of any topic), so topics of one bag
        share a time axis.  For absolute times use :meth:`BagReader.float64_series`.
    values : ndarray of float64, shape (n,)
        The ``data`` of each message, in the topic's units.
    """
    with BagReader(path, recover=recover) as bag:
        log_time_ns, values = bag.float64_series(topic)
        start = bag.start_ns if bag.start_ns is not None else 0
    return (log_time_ns - start) / 1e9, values   # division: 15e9 ns -> exactly 15.0
