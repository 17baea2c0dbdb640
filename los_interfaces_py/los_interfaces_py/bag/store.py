"""rosbag2 bags on disk: write, read, describe and recover them. Pure: no rclpy.

A bag is what rosbag2 (Jazzy) writes with the MCAP storage plugin: a folder with
``metadata.yaml`` (version 9) and one ``.mcap`` file (profile ``ros2``, ``ros2msg`` schemas,
``cdr`` channels carrying their offered QoS profiles). Writing goes through the rosbags
library's rosbag2 writer, reading through rosbags' reader; recovery of a file cut short (the
recorder was killed) reads it record by record with the ``mcap`` library and writes it anew.
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.interfaces import Qos
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosbags.rosbag2 import ReaderError, StoragePlugin, Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore

METADATA_FILE = "metadata.yaml"
COMPRESSIONS = ("none", "zstd")
_TYPE_NAME = re.compile(r"^[A-Za-z][\w]*/msg/[A-Za-z][\w]*$")


class BagError(RuntimeError):
    """A bag cannot be written, read or recovered; the message says which file and why."""


# ------------------------------------------------------------------------------ definitions


class MessageDefinitions:
    """Message definitions (ros2msg text) and RIHS01 type hashes, as rosbag2 stores them.

    The standard Jazzy messages come from rosbags' typestore; any other type is looked up as
    ``share/<package>/msg/<Type>.msg`` under the ament prefixes (AMENT_PREFIX_PATH).
    """

    def __init__(self, ament_prefixes: Sequence[str | Path] = ()) -> None:
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self.prefixes = [Path(p) for p in ament_prefixes]

    def definition(self, msgtype: str) -> tuple[str, str]:
        """(ros2msg definition text, RIHS01 hash) of ``pkg/msg/Type``. Raises BagError if
        unknown."""
        if not _TYPE_NAME.match(msgtype):
            raise BagError(
                f"message type {msgtype!r}: not a pkg/msg/Type name "
                f"(services and actions are not recorded)"
            )
        for _ in range(64):  # each round registers one missing (nested) type
            try:
                text, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
                return text, self.typestore.hash_rihs01(msgtype)
            except (KeyError, TypesysError) as error:
                missing = _missing_type(error, msgtype)
                self._register_from_share(missing)
        raise BagError(f"message type {msgtype}: too many nested types to resolve")

    def _register_from_share(self, msgtype: str) -> None:
        package, _, name = msgtype.split("/")
        for prefix in self.prefixes:
            path = prefix / "share" / package / "msg" / f"{name}.msg"
            if path.is_file():
                self.typestore.register(get_types_from_msg(path.read_text(), msgtype))
                return
        raise BagError(
            f"message type {msgtype}: no definition in rosbags' Jazzy types nor in "
            f"share/{package}/msg/{name}.msg of the ament prefixes"
        )


def _missing_type(error: Exception, fallback: str) -> str:
    found = re.search(r"[A-Za-z]\w*/msg/[A-Za-z]\w*", str(error))
    return found.group(0) if found else fallback


def qos_from_mapping(profile: Mapping[str, object]) -> Qos:
    """A rosbags Qos from rosbag2's v9 mapping (names such as 'reliable', durations in
    sec/nsec)."""
    return parse_qos([dict(profile)])[0]


# ---------------------------------------------------------------------------------- writing


@dataclass
class _Topic:
    connection: object
    count: int = 0


class BagWriter:
    """Writes serialized messages into a new rosbag2 MCAP bag.

    ``flush()`` closes the pending MCAP chunk and hands it to the OS: after a SIGKILL, what
    was flushed is recoverable with ``reindex``. Chunks are closed only between timestamps, so
    that messages with equal timestamps never straddle two chunks (readers merge chunks by
    timestamp, and the order within one timestamp must survive).
    """

    def __init__(
        self,
        path: str | Path,
        compression: str = "none",
        custom_data: Mapping[str, str] | None = None,
        definitions: MessageDefinitions | None = None,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(
                f"compression {compression!r}: must be one of {', '.join(COMPRESSIONS)}"
            )
        self.path = Path(path)
        self.definitions = definitions or MessageDefinitions()
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            if (
                compression == "zstd"
            ):  # zstd inside the MCAP chunks, as rosbag2's storage presets do
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            for key, value in (custom_data or {}).items():
                self._writer.set_custom_data(str(key), str(value))
            self._writer.open()
        except (WriterError, OSError) as error:
            raise BagError(f"bag {self.path}: cannot create: {error}") from None
        self.topics: dict[str, _Topic] = {}
        self._last_timestamp = -1
        self._flush_pending = False
        self.closed = False

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        offered_qos: Sequence[Qos] = (),
        type_hash: str | None = None,
    ) -> None:
        """Register a topic. ``type_hash`` (RIHS01 of the publisher) overrides the computed one."""
        if topic in self.topics:
            raise BagError(f"topic {topic}: already in the bag")
        text, computed_hash = self.definitions.definition(msgtype)
        connection = self._writer.add_connection(
            topic,
            msgtype,
            msgdef=text,
            rihs01=type_hash or computed_hash,
            offered_qos_profiles=list(offered_qos),
        )
        self.topics[topic] = _Topic(connection)

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized message received at ``timestamp_ns``."""
        entry = self.topics.get(topic)
        if entry is None:
            raise BagError(f"topic {topic}: not added to the bag")
        if self._flush_pending and timestamp_ns > self._last_timestamp:
            self._close_chunk()
        self._writer.write(entry.connection, int(timestamp_ns), bytes(data))
        entry.count += 1
        self._last_timestamp = max(self._last_timestamp, int(timestamp_ns))

    def flush(self, now_ns: int | None = None) -> None:
        """Put what was written into a closed chunk on disk.

        If ``now_ns`` (the recorder's clock) is past the last timestamp, the chunk closes now;
        otherwise it closes before the next message with a later timestamp.
        """
        if now_ns is not None and now_ns > self._last_timestamp:
            self._close_chunk()
        else:
            self._flush_pending = True

    def _close_chunk(self) -> None:
        # rosbags closes a chunk only at 1 MiB; a recorder needs it on disk sooner.
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()
        self._flush_pending = False

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def close(self) -> None:
        """Finish the MCAP summary and write metadata.yaml."""
        if not self.closed:
            self.closed = True
            self._writer.close()


# ---------------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    count: int
    offered_qos: tuple[Qos, ...]
    type_hash: str
    serialization_format: str = "cdr"


@dataclass(frozen=True)
class BagInfo:
    path: Path
    storage_identifier: str
    files: tuple[str, ...]
    size_bytes: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    compression: str
    custom_data: Mapping[str, str] = field(default_factory=dict)

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns) if self.message_count else 0


@dataclass(frozen=True)
class BagMessage:
    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


def _open_reader(path: str | Path) -> Rosbag2Reader:
    path = Path(path)
    if path.is_file() and path.suffix == ".mcap":
        path = path.parent
    if not path.is_dir():
        raise BagError(f"bag {path}: no such folder")
    if not (path / METADATA_FILE).is_file():
        hint = (
            (
                " (an .mcap without metadata: the recorder did not finish; recover it with "
                f"'los_bag reindex {path}')"
            )
            if list(path.glob("*.mcap"))
            else ""
        )
        raise BagError(f"bag {path}: no {METADATA_FILE}{hint}")
    reader = Rosbag2Reader(path)
    try:
        reader.open()
    except (ReaderError, OSError, ValueError, KeyError, TypeError) as error:
        raise BagError(f"bag {path}: cannot be read: {error}") from None
    return reader


def info(path: str | Path) -> BagInfo:
    """What ``ros2 bag info`` shows: files, duration, start and end, per-topic type and count."""
    reader = _open_reader(path)
    try:
        folder = Path(path) if Path(path).is_dir() else Path(path).parent
        meta = _metadata(folder)
        topics = []
        for connection in reader.connections:
            ext = connection.ext
            topics.append(
                TopicInfo(
                    connection.topic,
                    connection.msgtype,
                    connection.msgcount,
                    tuple(getattr(ext, "offered_qos_profiles", ())),
                    connection.digest,
                    getattr(ext, "serialization_format", "cdr"),
                )
            )
        files = tuple(str(p) for p in meta.get("relative_file_paths", []))
        size = sum((folder / p).stat().st_size for p in files if (folder / p).exists())
        compression = " ".join(
            str(meta.get(k) or "") for k in ("compression_format", "compression_mode")
        ).strip()
        return BagInfo(
            path=folder,
            storage_identifier=str(meta.get("storage_identifier", "")),
            files=files,
            size_bytes=size,
            start_ns=reader.start_time,
            end_ns=reader.end_time - 1
            if reader.message_count
            else reader.start_time,  # rosbags: last + 1
            message_count=reader.message_count,
            topics=tuple(topics),
            compression=compression or _chunk_compression(folder / p for p in files),
            custom_data={str(k): str(v) for k, v in (meta.get("custom_data") or {}).items()},
        )
    finally:
        reader.close()


def _metadata(folder: Path) -> dict:
    try:
        raw = yaml.safe_load((folder / METADATA_FILE).read_text())
        return dict(raw["rosbag2_bagfile_information"])
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as error:
        raise BagError(f"bag {folder}: {METADATA_FILE} cannot be read: {error}") from None


def _chunk_compression(paths: Iterable[Path]) -> str:
    from mcap.reader import make_reader

    kinds: set[str] = set()
    for path in paths:
        try:
            with open(path, "rb") as stream:
                summary = make_reader(stream).get_summary()
            kinds.update(
                c.compression or "none" for c in (summary.chunk_indexes if summary else [])
            )
        except Exception:  # noqa: BLE001 (only a label: the reader above already validated the file)
            return "unknown"
    return ", ".join(sorted(kinds)) + " (mcap chunks)" if kinds else "none"


def custom_data(path: str | Path) -> dict[str, str]:
    """The bag's metadata custom_data ({} when it has none)."""
    return dict(info(path).custom_data)


def read_messages(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Every message (or those of ``topics``) in timestamp order, file order within a timestamp."""
    reader = _open_reader(path)
    try:
        wanted = set(topics) if topics is not None else None
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if wanted is not None and not connections:
            return
        for connection, timestamp, data in reader.messages(connections=connections):
            yield BagMessage(connection.topic, connection.msgtype, timestamp, bytes(data))
    except (ReaderError, OSError, ValueError) as error:
        raise BagError(f"bag {reader.path}: cannot be read: {error}") from None
    finally:
        reader.close()


def format_info(bag: BagInfo) -> str:
    """``ros2 bag info``-style text."""

    def stamp(ns: int) -> str:
        seconds = ns / 1e9
        wall = (
            time.strftime("%b %d %Y %H:%M:%S", time.gmtime(seconds))
            if seconds > 1e8
            else "sim time"
        )
        return f"{wall} ({seconds:.9f})"

    width = max([len(t.name) for t in bag.topics] + [5])
    lines = [
        f"Files:             {', '.join(bag.files)}",
        f"Bag size:          {_human_size(bag.size_bytes)}",
        f"Storage id:        {bag.storage_identifier}",
        f"Compression:       {bag.compression}",
        f"Duration:          {bag.duration_ns / 1e9:.9f}s",
        f"Start:             {stamp(bag.start_ns) if bag.message_count else '-'}",
        f"End:               {stamp(bag.end_ns) if bag.message_count else '-'}",
        f"Messages:          {bag.message_count}",
    ]
    if not bag.topics:
        lines.append("Topic information: none")
    for i, topic in enumerate(bag.topics):
        qos = topic.offered_qos[0] if topic.offered_qos else None
        qos_text = (
            f"{qos.reliability.name.lower()}, {qos.durability.name.lower()}, depth {qos.depth}"
            if qos
            else "no QoS recorded"
        )
        lines.append(
            f"{'Topic information: ' if i == 0 else ' ' * 19}Topic: {topic.name:<{width}} | "
            f"Type: {topic.msgtype} | "
            f"Count: {topic.count} | Serialization Format: {topic.serialization_format} | "
            f"QoS: {qos_text}"
        )
    if bag.custom_data:
        lines.append(
            "Custom data:       "
            + ", ".join(f"{k} ({len(v)} chars)" for k, v in bag.custom_data.items())
        )
    return "\n".join(lines)


def _human_size(size: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.1f} {unit}" if unit != "B" else f"{size} B"
        size /= 1024
    return f"{size} B"


# --------------------------------------------------------------------------------- recovery


@dataclass
class RecoveryReport:
    path: Path
    messages: int
    topics: dict[str, int]
    damaged_file: Path | None
    stopped_at: str  # why reading stopped: "end of file" or the error at the cut


def reindex(path: str | Path) -> RecoveryReport:
    """Recover a bag whose recorder died (SIGKILL, power loss): no metadata.yaml, no MCAP summary.

    Every complete record of the .mcap (schemas, channels, messages of each complete chunk) is
    written into a new, finished bag in the same folder (metadata.yaml and an indexed .mcap);
    the original file is kept beside it as ``<name>.mcap.damaged``. Custom data is lost (it is
    written only at close). Chunks compressed with zstd stay compressed with zstd.
    """
    folder, source = _recovery_source(path)
    records = _read_complete_records(source)
    if not records.channels:
        raise BagError(
            f"bag {folder}: nothing recoverable in {source.name} ({records.stopped_at})"
        )
    scratch = folder.with_name(folder.name + ".reindex-tmp")
    if scratch.exists():
        raise BagError(
            f"bag {folder}: {scratch} exists (a previous reindex was interrupted); remove it"
        )
    counts = _write_recovered(scratch, _recorded_compression(source), records)
    damaged = source.with_name(source.name + ".damaged")
    source.rename(damaged)
    for produced in scratch.iterdir():
        target_name = source.name if produced.suffix == ".mcap" else produced.name
        produced.rename(folder / target_name)
    scratch.rmdir()
    _point_metadata_at(folder / METADATA_FILE, f"{scratch.name}.mcap", source.name)
    return RecoveryReport(folder, sum(counts.values()), counts, damaged, records.stopped_at)


def _recovery_source(path: str | Path) -> tuple[Path, Path]:
    """(the bag folder, its single .mcap file); BagError when there is none or several."""
    folder = Path(path)
    if folder.is_file():
        folder = folder.parent
    if not folder.exists():
        raise BagError(f"bag {folder}: no such folder")
    sources = sorted(folder.glob("*.mcap")) if folder.is_dir() else []
    if not sources:
        raise BagError(f"bag {folder}: no .mcap file to recover")
    if len(sources) > 1:
        raise BagError(
            f"bag {folder}: {len(sources)} .mcap files; reindex recovers a single-file bag"
        )
    return folder, sources[0]


@dataclass
class _Records:
    """The complete records read from a cut .mcap, and why reading stopped."""

    schemas: dict[int, Any]  # mcap.records.Schema by id
    channels: dict[int, Any]  # mcap.records.Channel by id
    messages: list[Any]  # mcap.records.Message, in file order
    stopped_at: str


def _read_complete_records(source: Path) -> _Records:
    """Every schema, channel and message of the file up to the first damaged record."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    records = _Records({}, {}, [], "end of file")
    try:
        with open(source, "rb") as stream:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    records.schemas[record.id] = record
                elif isinstance(record, Channel):
                    records.channels[record.id] = record
                elif isinstance(record, Message):
                    records.messages.append(record)
    except (McapError, EOFError, ValueError, OSError, KeyError) as error:
        records.stopped_at = (
            f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
        )
    except Exception as error:  # noqa: BLE001 (a cut file can fail inside the parser in many ways)
        records.stopped_at = f"{type(error).__name__}: {error}"
    return records


def _recorded_compression(source: Path) -> str:
    """zstd or none: how the recorder compressed (its first chunk tells)."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    compression = "none"
    try:
        with open(source, "rb") as stream:
            for record in StreamReader(stream, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    compression = "zstd" if record.compression == "zstd" else "none"
                    break
    except Exception:  # noqa: BLE001 (the cut was found above; this pass only reads a label)
        pass
    return compression


def _write_recovered(scratch: Path, compression: str, records: _Records) -> dict[str, int]:
    """A finished bag in ``scratch`` of every channel with a schema and its messages; the
    message count per topic. The writer is aborted on any error."""
    definitions = MessageDefinitions()
    writer = Writer(scratch, version=9, storage_plugin=StoragePlugin.MCAP)
    if compression == "zstd":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    connections = {}
    counts: dict[str, int] = {}
    try:
        for channel_id, channel in sorted(records.channels.items()):
            schema = records.schemas.get(channel.schema_id)
            if schema is None:
                continue
            msgtype, text = schema.name, schema.data.decode()
            try:
                definitions.typestore.register(get_types_from_msg(text, msgtype))
                rihs01 = definitions.typestore.hash_rihs01(msgtype)
            except (TypesysError, KeyError, ValueError):
                rihs01 = definitions.definition(msgtype)[1]
            qos_text = channel.metadata.get("offered_qos_profiles", "")
            connections[channel_id] = writer.add_connection(
                channel.topic,
                msgtype,
                msgdef=text,
                rihs01=rihs01,
                serialization_format=channel.message_encoding,
                offered_qos_profiles=parse_qos(qos_text),
            )
            counts[channel.topic] = 0
        for message in records.messages:
            connection = connections.get(message.channel_id)
            if connection is not None:
                writer.write(connection, message.log_time, message.data)
                counts[connection.topic] += 1
        writer.close()
    except BaseException:
        writer.abort()
        raise
    return counts


def _point_metadata_at(metadata: Path, old_name: str, new_name: str) -> None:
    metadata.write_text(metadata.read_text().replace(old_name, new_name))
