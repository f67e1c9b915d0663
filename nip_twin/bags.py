"""Recordings (rosbag2 + MCAP): writing, robust reading, recovery, replay against the twin.

No rclpy here: the ``recorder`` and ``replay`` nodes are thin adapters over this module, and
the offline replay (``nip-twin replay PATH``) runs anywhere numpy/scipy/rosbags/mcap do.

Format written (:class:`BagWriter`): a rosbag2 bag directory, version 9, MCAP storage, by
rosbags' ``rosbag2.Writer``: ``metadata.yaml`` + ``<name>.mcap`` with one ``ros2msg`` schema
per type (with its dependencies after ``====`` / ``MSG: pkg/Type`` lines), ``cdr`` channels
carrying their offered QoS profiles and RIHS01 type hashes, messages stored as the CDR bytes
received (no decode/encode), ``log_time`` = ``publish_time`` = receive time [ns].
Durability: :meth:`BagWriter.flush` closes the pending MCAP chunk and hands it to the OS
(``write`` + ``fsync``); the recorder calls it every ``flush_interval_s``, so a process killed
with SIGKILL loses at most the messages received since the last flush (plus the chunk being
written at that instant, milliseconds). ``metadata.yaml`` and the MCAP summary are written by
:meth:`BagWriter.close` only; a bag without them (killed recorder) is still read by
:class:`BagReader` (record by record, up to the last complete chunk) and can be made complete
with ``python -m nip_twin.bags recover DIR``.

Reading (:class:`BagReader`) uses the ``mcap`` library's record stream reader (not the summary
section: a truncated or unfinished file has none) with hard bounds checked before anything
is allocated: a record longer than the bytes left in the file, a chunk whose declared
uncompressed size exceeds :data:`MAX_CHUNK_BYTES`, a ``metadata.yaml`` larger than
:data:`MAX_METADATA_BYTES`. The data are parsed as data only (YAML ``safe_load``, CDR by
rosbags' deserializer from the schema stored in the bag; no pickle, no eval). Every problem is
a :class:`BagError` naming the file and what is wrong; a truncated file yields the messages it
holds and records the problem in :attr:`BagReader.problems`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import struct
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Iterator, Optional

import numpy as np

__all__ = [
    "BagError", "BagWriter", "BagReader", "ChannelInfo", "RawMessage", "Recording",
    "msgdef_for", "qos_from_dict", "recover", "load_recording", "replay_against_twin",
    "ReplayReport", "format_report", "plot_replay", "make_samples", "residuals_table",
    "MAX_RECORD_BYTES", "MAX_CHUNK_BYTES", "MAX_METADATA_BYTES",
]

#: Largest MCAP record accepted (bytes; also never more than the bytes left in the file).
MAX_RECORD_BYTES = 256 * 2**20
#: Largest declared uncompressed size of one MCAP chunk (bytes).
MAX_CHUNK_BYTES = 256 * 2**20
#: Largest metadata.yaml accepted (bytes).
MAX_METADATA_BYTES = 4 * 2**20
MCAP_MAGIC = b"\x89MCAP0\r\n"

NIP_TOPICS = ("state", "contact_force", "operating_point", "state_batch", "vibration_status", "status")
STATE_TYPE = "nip_twin_msgs/msg/NipState"
BATCH_TYPE = "nip_twin_msgs/msg/NipStateBatch"
OP_TYPE = "nip_twin_msgs/msg/OperatingPoint"
STATUS_TYPE = "nip_twin_msgs/msg/VibrationStatus"
FORCE_TYPE = "geometry_msgs/msg/WrenchStamped"


class BagError(Exception):
    """A recording that cannot be read as asked: names the file and the problem."""

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


# ============================================================================ writing
def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def msgdef_for(msgtype: str, find_msg_file: Optional[Callable[[str], Optional[str]]] = None,
               typestore=None) -> tuple[str, str]:
    """``(ros2msg definition with dependencies, RIHS01 hash)`` of ``pkg/msg/Type``.

    Types of ROS 2 Jazzy's standard packages come from rosbags' Jazzy typestore; others (e.g.
    ``nip_twin_msgs``) from their ``.msg`` files: ``find_msg_file("pkg/msg/Type")`` returns
    the file's path (the recorder looks them up in the ament index), recursively for
    dependencies. Raises :class:`KeyError` naming the type if it cannot be resolved."""
    from rosbags.typesys import get_types_from_msg

    ts = typestore or _typestore()
    pending = [msgtype]
    seen = set()
    while pending:
        name = pending.pop()
        if name in seen or name in ts.fielddefs:
            continue
        seen.add(name)
        path = find_msg_file(name) if find_msg_file else None
        if not path:
            raise KeyError(f"message type {name!r}: no definition (not a ROS 2 Jazzy standard "
                           f"type and no .msg file found)")
        text = Path(path).read_text(encoding="utf-8")
        types = get_types_from_msg(text, name)
        for _, fields in types[name][1]:
            for ref in _referenced_types(fields):
                pending.append(ref)
        ts.register(types)
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    return text, ts.hash_rihs01(msgtype)


def _referenced_types(fielddesc) -> list[str]:
    """Message type names referenced by one rosbags field description."""
    from rosbags.interfaces import Nodetype

    kind, detail = fielddesc
    out = []
    if kind == Nodetype.NAME:
        out.append(detail)
    elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        sub = detail[0]
        if sub[0] == Nodetype.NAME:
            out.append(sub[1])
    return out


def qos_from_dict(d: dict):
    """rosbags ``Qos`` from a plain dict (history, depth, reliability, durability names;
    deadline/lifespan/liveliness_lease_duration as ``(sec, nsec)``; missing = default)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    inf = (9223372036, 854775807)  # what rosbag2 writes for "infinite"

    def t(key):
        v = d.get(key, inf)
        if isinstance(v, dict):   # rosbag2 metadata form {sec: .., nsec: ..}
            v = (v.get("sec", inf[0]), v.get("nsec", inf[1]))
        return QosTime(int(v[0]), int(v[1]))

    return Qos(history=QosHistory[str(d.get("history", "keep_last")).upper()],
               depth=int(d.get("depth", 10)),
               reliability=QosReliability[str(d.get("reliability", "reliable")).upper()],
               durability=QosDurability[str(d.get("durability", "volatile")).upper()],
               deadline=t("deadline"), lifespan=t("lifespan"),
               liveliness=QosLiveliness[str(d.get("liveliness", "automatic")).upper()],
               liveliness_lease_duration=t("liveliness_lease_duration"),
               avoid_ros_namespace_conventions=bool(d.get("avoid_ros_namespace_conventions", False)))


@dataclass
class _Topic:
    name: str
    msgtype: str
    msgdef: str
    rihs01: str
    qos: list


class BagWriter:
    """A rosbag2 (v9, MCAP) bag written by rosbags' Writer, flushable, optionally split.

    ``split_bytes`` / ``split_duration_s`` > 0 start a new bag when the current one reaches
    that size (bytes written to its .mcap) or span of receive times: the parts are complete
    bags ``PATH``, ``PATH_1``, ``PATH_2``, ... (each with its own metadata.yaml), so each opens
    on its own in ``ros2 bag play``, Foxglove or :class:`BagReader`.

    Not thread-safe: call from one thread (the recorder's executor thread)."""

    def __init__(self, path, split_bytes: int = 0, split_duration_s: float = 0.0,
                 fsync: bool = True, compress: bool = False):
        self.base = Path(path)
        if self.base.exists():
            raise BagError(self.base, "exists already; refusing to overwrite a recording")
        if not (split_bytes >= 0 and split_duration_s >= 0 and math.isfinite(split_duration_s)):
            raise ValueError(f"split_bytes = {split_bytes!r}, split_duration_s = {split_duration_s!r}: "
                             "must be >= 0 (0 = no split)")
        self.split_bytes = int(split_bytes)
        self.split_ns = int(split_duration_s * 1e9)
        self.fsync = fsync
        self.compress = compress
        self.parts: list[Path] = []
        self.topics: dict[str, _Topic] = {}
        self.counts: dict[str, int] = {}
        self.messages_written = 0
        self._writer = None
        self._conns: dict[str, object] = {}
        self._part_start_ns: Optional[int] = None
        self._open_part()

    # ---------------------------------------------------------------- parts
    def _open_part(self) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        n = len(self.parts)
        path = self.base if n == 0 else self.base.with_name(f"{self.base.name}_{n}")
        w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        if self.compress:
            from rosbags.rosbag2 import CompressionFormat, CompressionMode

            w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        w.open()
        storage = getattr(w, "storage", None)
        if not (hasattr(storage, "close_chunk") and hasattr(storage, "bio")):
            w.close()
            raise RuntimeError("this rosbags version's MCAP writer has no close_chunk()/bio: "
                               "the bounded flush interval cannot be provided (rosbags 0.11.x "
                               "is pinned for this)")
        self._writer = w
        self.parts.append(path)
        self._conns = {}
        self._part_start_ns = None
        for t in self.topics.values():
            self._add_conn(t)

    def _add_conn(self, t: _Topic) -> None:
        self._conns[t.name] = self._writer.add_connection(
            t.name, t.msgtype, msgdef=t.msgdef, rihs01=t.rihs01, serialization_format="cdr",
            offered_qos_profiles=t.qos)

    @property
    def path(self) -> Path:
        """The part being written."""
        return self.parts[-1]

    # ---------------------------------------------------------------- api
    def add_topic(self, name: str, msgtype: str, msgdef: str, rihs01: str, qos=()) -> None:
        """Register a topic (once): its ros2msg definition, RIHS01 hash, offered QoS (rosbags
        ``Qos`` objects or dicts for :func:`qos_from_dict`)."""
        if name in self.topics:
            raise BagError(self.path, f"topic {name!r} added twice")
        qos = [q if not isinstance(q, dict) else qos_from_dict(q) for q in qos]
        if not rihs01:
            rihs01 = _rihs01_from_schema(ChannelInfo(0, name, msgtype, "ros2msg", msgdef, "cdr"))
        if not rihs01:
            raise BagError(self.path, f"topic {name!r}: no RIHS01 hash given and the definition of "
                           f"{msgtype!r} cannot be parsed to compute one")
        t = _Topic(name, msgtype, msgdef, rihs01, list(qos))
        self.topics[name] = t
        self.counts[name] = 0
        self._add_conn(t)

    def write(self, topic: str, time_ns: int, data: bytes) -> None:
        """Store one serialized (CDR) message received at ``time_ns``."""
        if self._writer is None:
            raise BagError(self.base, "write after close")
        if self._part_start_ns is None:
            self._part_start_ns = time_ns
        elif ((self.split_ns and time_ns - self._part_start_ns >= self.split_ns)
              or (self.split_bytes and self._bytes_in_part() >= self.split_bytes)):
            self._writer.close()
            self._open_part()
            self._part_start_ns = time_ns
        self._writer.write(self._conns[topic], int(time_ns), data)
        self.counts[topic] += 1
        self.messages_written += 1

    def _bytes_in_part(self) -> int:
        st = self._writer.storage
        return st.bio.tell() + st.chunk.bio.tell()

    def flush(self) -> None:
        """Make everything written so far survive a kill of this process: close the pending
        MCAP chunk (if it holds messages) and write it to the file (+ fsync if enabled)."""
        if self._writer is None:
            return
        st = self._writer.storage
        if st.chunk.msgs:
            st.close_chunk()
        st.bio.flush()
        if self.fsync:
            os.fsync(st.bio.fileno())

    def close(self) -> None:
        """Finish the bag: last chunk, MCAP summary and footer, metadata.yaml."""
        if self._writer is not None:
            w, self._writer = self._writer, None
            w.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ============================================================================ reading
class _Truncated(Exception):
    def __init__(self, offset: int, wanted: int, have: int):
        self.offset, self.wanted, self.have = offset, wanted, have
        super().__init__(f"needs {wanted} bytes at offset {offset}, only {have} left")


class _StrictFile:
    """A read-only view of a byte source that refuses reads past its end *before* reading
    (so a length field from a damaged file cannot make anyone allocate more than exists)."""

    def __init__(self, f, size: int, base_offset: int = 0):
        self._f = f
        self.size = size
        self.pos = 0
        self.base_offset = base_offset

    def read(self, n: int = -1) -> bytes:
        left = self.size - self.pos
        if n is None or n < 0:
            n = left
        if n > left:
            if left == 0:
                return b""  # clean end: the mcap reader raises EndOfFile
            raise _Truncated(self.base_offset + self.pos, n, left)
        data = self._f.read(n)
        if len(data) != n:
            raise _Truncated(self.base_offset + self.pos, n, len(data))
        self.pos += n
        return data


@dataclass
class ChannelInfo:
    """One channel (topic) of a recording."""

    id: int
    topic: str
    msgtype: str
    schema_encoding: str        # 'ros2msg' expected
    msgdef: str                 # schema text
    message_encoding: str       # 'cdr' expected
    offered_qos: list = field(default_factory=list)   # list of dicts (history, depth, ...)
    count: int = 0

    def as_dict(self) -> dict:
        d = asdict(self)
        d.pop("msgdef")
        return d


@dataclass
class RawMessage:
    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


def _parse_qos_yaml(text: str, where) -> list:
    import yaml

    if not text:
        return []
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(where, f"offered_qos_profiles is not valid YAML: {exc}") from None
    if doc is None:
        return []
    if not isinstance(doc, list) or not all(isinstance(q, dict) for q in doc):
        raise BagError(where, f"offered_qos_profiles must be a list of mappings, got {type(doc).__name__}")
    return doc


class BagReader:
    """Reads a recording: a rosbag2 directory (with or without metadata.yaml) or a bare
    ``.mcap`` file. ``problems`` lists what was wrong but survivable (no metadata.yaml,
    truncated file: messages up to the damage are returned). Fatal problems raise
    :class:`BagError` naming the file."""

    def __init__(self, path):
        self.path = Path(path)
        self.problems: list[str] = []
        self.metadata: Optional[dict] = None
        self.complete = False
        if not self.path.exists():
            raise BagError(self.path, "no such file or directory")
        if self.path.is_dir():
            meta = self.path / "metadata.yaml"
            if meta.exists():
                self.metadata = self._read_metadata(meta)
                info = self.metadata.get("rosbag2_bagfile_information", {})
                storage = info.get("storage_identifier")
                if storage != "mcap":
                    raise BagError(meta, f"storage_identifier {storage!r} is not supported: only "
                                   "'mcap' bags are read here")
                rel = info.get("relative_file_paths") or []
                if not isinstance(rel, list) or not all(isinstance(r, str) for r in rel) or not rel:
                    raise BagError(meta, "relative_file_paths must be a non-empty list of file names")
                self.files = []
                for r in rel:
                    p = (self.path / r)
                    if Path(r).is_absolute() or ".." in Path(r).parts:
                        raise BagError(meta, f"relative_file_paths entry {r!r} points outside the bag")
                    if not p.exists():
                        raise BagError(p, "listed in metadata.yaml but missing")
                    self.files.append(p)
                self.complete = True
            else:
                self.files = sorted(self.path.glob("*.mcap"))
                if not self.files:
                    raise BagError(self.path, "is neither a rosbag2 bag (no metadata.yaml) nor holds "
                                   "any .mcap file")
                self.problems.append(f"{self.path}: no metadata.yaml (the recording was not closed, "
                                     f"e.g. recorder killed); reading the .mcap file(s) record by "
                                     f"record; `python -m nip_twin.bags recover {self.path}` makes "
                                     f"it a complete bag")
        else:
            self.files = [self.path]
        self.channels: dict[str, ChannelInfo] = {}
        self._scanned = False

    @staticmethod
    def _read_metadata(meta: Path) -> dict:
        import yaml

        size = meta.stat().st_size
        if size > MAX_METADATA_BYTES:
            raise BagError(meta, f"is {size} bytes, more than the {MAX_METADATA_BYTES} accepted")
        try:
            doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise BagError(meta, f"is not valid YAML: {exc}") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("rosbag2_bagfile_information"), dict):
            raise BagError(meta, "has no 'rosbag2_bagfile_information' mapping: not a rosbag2 metadata file")
        return doc

    # ------------------------------------------------------------------ records
    def _records(self, path: Path) -> Iterator[tuple]:
        """Yield ('schema'|'channel'|'message', record) from one MCAP file; damage ends the
        iteration with a problem noted (or BagError if the file is not MCAP at all)."""
        from mcap.exceptions import EndOfFile, McapError
        from mcap.records import Channel, Chunk, Footer, Message, Schema
        from mcap.stream_reader import StreamReader

        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
            if head != MCAP_MAGIC:
                what = "is empty" if not head else f"starts with {head[:8]!r}"
                raise BagError(path, f"is not an MCAP file ({what}; expected the MCAP magic "
                               f"{MCAP_MAGIC!r})")
            f.seek(0)
            strict = _StrictFile(f, size)
            reader = StreamReader(strict, skip_magic=False, emit_chunks=True,
                                  record_size_limit=min(MAX_RECORD_BYTES, size))
            try:
                for rec in reader.records:
                    if isinstance(rec, Chunk):
                        yield from self._chunk_records(path, rec, strict.pos)
                    elif isinstance(rec, (Schema, Channel, Message)):
                        yield rec
                    elif isinstance(rec, Footer):
                        pass  # the reader then checks the closing magic
            except EndOfFile:
                self.problems.append(f"{path}: ends at byte {strict.pos} without an MCAP footer "
                                     f"(unfinished or truncated); read what it holds")
            except _Truncated as exc:
                self.problems.append(f"{path}: truncated: a record at byte {exc.offset} {exc}; read "
                                     f"the messages before it")
            except (McapError, struct.error, UnicodeDecodeError, ValueError) as exc:
                self.problems.append(f"{path}: damaged near byte {strict.pos}: "
                                     f"{type(exc).__name__}: {exc}; read the messages before it")

    def _chunk_records(self, path: Path, chunk, end_offset: int):
        from io import BytesIO

        from mcap.exceptions import EndOfFile
        from mcap.records import Channel, Message, Schema
        from mcap.stream_reader import StreamReader

        if chunk.compression not in ("", "zstd", "lz4"):
            raise ValueError(f"chunk compression {chunk.compression!r} is not supported")
        if chunk.uncompressed_size > MAX_CHUNK_BYTES:
            raise ValueError(f"chunk declares {chunk.uncompressed_size} uncompressed bytes, more "
                             f"than the {MAX_CHUNK_BYTES} accepted")
        if chunk.compression == "":
            data = chunk.data
        elif chunk.compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=chunk.uncompressed_size)
        else:
            import lz4.frame

            d = lz4.frame.LZ4FrameDecompressor()
            data = d.decompress(chunk.data, max_length=chunk.uncompressed_size)
        if len(data) != chunk.uncompressed_size:
            raise ValueError(f"chunk decompressed to {len(data)} bytes, declared {chunk.uncompressed_size}")
        if chunk.uncompressed_crc:
            import zlib

            if zlib.crc32(data) != chunk.uncompressed_crc:
                raise ValueError("chunk CRC mismatch")
        inner = _StrictFile(BytesIO(data), len(data), base_offset=end_offset)
        reader = StreamReader(inner, skip_magic=True, emit_chunks=True,
                              record_size_limit=len(data))
        try:
            for rec in reader.records:
                if isinstance(rec, (Schema, Channel, Message)):
                    yield rec
        except EndOfFile:
            if inner.pos != inner.size:
                raise ValueError("chunk ends inside a record") from None

    def iter_messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[RawMessage]:
        """Messages in file order (time order for bags written by :class:`BagWriter`)."""
        want = set(topics) if topics is not None else None
        from mcap.records import Channel, Message, Schema

        for path in self.files:
            schemas: dict[int, Schema] = {}
            chans: dict[int, ChannelInfo] = {}
            for rec in self._records(path):
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    sch = schemas.get(rec.schema_id)
                    if sch is None and rec.schema_id != 0:
                        self.problems.append(f"{path}: channel {rec.topic!r} refers to unknown "
                                             f"schema id {rec.schema_id}; its messages are skipped")
                        continue
                    info = ChannelInfo(
                        id=rec.id, topic=rec.topic, msgtype=sch.name if sch else "",
                        schema_encoding=sch.encoding if sch else "",
                        msgdef=sch.data.decode("utf-8", "replace") if sch else "",
                        message_encoding=rec.message_encoding,
                        offered_qos=_parse_qos_yaml(rec.metadata.get("offered_qos_profiles", ""),
                                                    f"{path} (channel {rec.topic!r})"))
                    chans[rec.id] = info
                    known = self.channels.get(rec.topic)
                    if known is None:
                        self.channels[rec.topic] = info
                    elif known.msgtype != info.msgtype:
                        raise BagError(path, f"topic {rec.topic!r} has two types: {known.msgtype!r} "
                                       f"and {info.msgtype!r}")
                elif isinstance(rec, Message):
                    ch = chans.get(rec.channel_id)
                    if ch is None:
                        self.problems.append(f"{path}: message on unknown channel id {rec.channel_id} "
                                             "skipped")
                        continue
                    if not self._scanned:
                        self.channels[ch.topic].count += 1
                    if want is None or ch.topic in want:
                        yield RawMessage(ch.topic, ch.msgtype, rec.log_time, rec.publish_time,
                                         rec.data)
        self._scanned = True

    def scan(self) -> dict[str, ChannelInfo]:
        """Read everything once: channels with message counts (and problems)."""
        if not self._scanned:
            for _ in self.iter_messages():
                pass
        return self.channels

    def info(self) -> dict:
        chans = self.scan()
        return {"path": str(self.path), "files": [str(f) for f in self.files],
                "complete": self.complete, "problems": list(dict.fromkeys(self.problems)),
                "topics": {k: v.as_dict() for k, v in chans.items()}}


class Decoder:
    """CDR decoding by rosbags' deserializer, with the types taken from the schemas stored in
    the recording (so a bag decodes without the message packages installed)."""

    def __init__(self, path, channels: dict[str, ChannelInfo]):
        from rosbags.typesys import Stores, get_typestore

        self.path = path
        self.ts = get_typestore(Stores.EMPTY)
        self.channels = channels
        self._ok: dict[str, str] = {}

    def check(self, topic: str) -> ChannelInfo:
        """The channel of ``topic`` if it can be decoded; BagError naming the problem."""
        from rosbags.typesys import get_types_from_msg

        ch = self.channels.get(topic)
        if ch is None:
            raise BagError(self.path, f"has no topic {topic!r} (topics: {sorted(self.channels) or 'none'})")
        if topic in self._ok:
            return ch
        if ch.message_encoding != "cdr":
            raise BagError(self.path, f"topic {topic!r}: message encoding {ch.message_encoding!r} "
                           "is not supported (only 'cdr')")
        if ch.schema_encoding != "ros2msg":
            raise BagError(self.path, f"topic {topic!r} ({ch.msgtype or 'no type'}): schema encoding "
                           f"{ch.schema_encoding or 'none'!r} is not supported (only 'ros2msg')")
        try:
            types = get_types_from_msg(ch.msgdef, ch.msgtype)
            self.ts.register(types)
        except Exception as exc:  # rosbags raises several parser/typesys errors
            raise BagError(self.path, f"topic {topic!r}: schema of {ch.msgtype!r} cannot be parsed: "
                           f"{type(exc).__name__}: {exc}") from None
        self._ok[topic] = ch.msgtype
        return ch

    def decode(self, msg: RawMessage):
        try:
            return self.ts.deserialize_cdr(msg.data, msg.msgtype)
        except Exception as exc:
            raise BagError(self.path, f"topic {msg.topic!r}: message at {msg.log_time_ns} ns does not "
                           f"match its schema {msg.msgtype!r}: {type(exc).__name__}: {exc}") from None


def recover(src, dst=None) -> tuple[Path, int, list[str]]:
    """Rewrite an unfinished/truncated recording as a complete bag (metadata.yaml, MCAP summary)
    with every message that can be read; returns ``(dst, messages, problems)``. ``dst``
    defaults to ``SRC-recovered``. The source is not modified."""
    src = Path(src)
    reader = BagReader(src)
    dst = Path(dst) if dst else src.with_name(src.name.rstrip("/") + "-recovered")
    w = BagWriter(dst, fsync=False)
    n = 0
    try:
        for m in reader.iter_messages():
            if m.topic not in w.topics:
                ch = reader.channels[m.topic]
                rihs = _rihs01_from_schema(ch)
                w.add_topic(m.topic, ch.msgtype, ch.msgdef, rihs, ch.offered_qos)
            w.write(m.topic, m.log_time_ns, m.data)
            n += 1
    finally:
        w.close()
    return dst, n, list(dict.fromkeys(reader.problems))


def _rihs01_from_schema(ch: ChannelInfo) -> str:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.EMPTY)
    try:
        ts.register(get_types_from_msg(ch.msgdef, ch.msgtype))
        return ts.hash_rihs01(ch.msgtype)
    except Exception:
        return ""


# ============================================================================ recording -> arrays
@dataclass
class OperatingPointRecord:
    t_s: float
    speed_mps: float
    thickness_m: float
    nominal_force_N: float
    delay_s: float
    held: str


@dataclass
class Recording:
    """The nip signals of a recording as arrays (SI; t from header stamps [s])."""

    path: str
    t_state: np.ndarray        # [s] from stamp_origin_ns; stamps of state samples (NipState or expanded NipStateBatch)
    x1: np.ndarray
    v1: np.ndarray
    x2: np.ndarray
    v2: np.ndarray
    force_state: np.ndarray    # NipState.contact_force
    t_force: np.ndarray        # stamps of contact_force (WrenchStamped)
    force: np.ndarray
    operating_points: list
    status: list               # (t, regime, measured_amplitude, ...) of the monitor, if recorded
    stamp_origin_ns: int       # header stamp [ns] that all t above count from
    topics: dict
    problems: list


def _stamp(h) -> int:
    """Header stamp in integer ns (a float of epoch seconds resolves only ~0.2 us)."""
    return int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)


def _require_fields(path, topic, msg, names):
    missing = [n for n in names if not hasattr(msg, n)]
    if missing:
        raise BagError(path, f"topic {topic!r}: schema lacks field(s) {', '.join(missing)} "
                       "(wrong schema for this type)")


def load_recording(path, topics: Optional[Iterable[str]] = None) -> Recording:
    """Decode the nip topics of a recording (found by type, so namespaced topics work).
    ``topics``: restrict to these topic names (e.g. only a force topic)."""
    reader = BagReader(path)
    chans = reader.scan()
    if topics is not None:
        topics = set(topics)
        missing = topics - set(chans)
        if missing:
            raise BagError(path, f"has no topic(s) {sorted(missing)} (topics: {sorted(chans)})")
        chans = {k: v for k, v in chans.items() if k in topics}
    dec = Decoder(path, reader.channels)
    by_type: dict[str, list[str]] = {}
    for name, ch in chans.items():
        by_type.setdefault(ch.msgtype, []).append(name)
    for typ, names in by_type.items():
        if typ in (STATE_TYPE, BATCH_TYPE, OP_TYPE, FORCE_TYPE, STATUS_TYPE) and len(names) > 1:
            raise BagError(path, f"holds {len(names)} topics of type {typ} ({', '.join(sorted(names))}): "
                           "choose one nip with --topics")
    use = {}
    for typ in (STATE_TYPE, BATCH_TYPE, OP_TYPE, FORCE_TYPE, STATUS_TYPE):
        if typ in by_type:
            use[by_type[typ][0]] = typ
    if not any(t in use.values() for t in (STATE_TYPE, BATCH_TYPE, FORCE_TYPE)):
        raise BagError(path, f"has no nip signal: none of the topics {sorted(chans) or '(none)'} is of "
                       f"type {STATE_TYPE}, {BATCH_TYPE} or {FORCE_TYPE}")
    for name in use:
        dec.check(name)
    st = {k: [] for k in ("t", "x1", "v1", "x2", "v2", "f")}
    ft, fv, ops, status = [], [], [], []
    checked = set()
    have_state = STATE_TYPE in use.values()
    for m in reader.iter_messages(use.keys()):
        typ = use[m.topic]
        msg = dec.decode(m)
        if m.topic not in checked:
            need = {STATE_TYPE: ("header", "x1", "v1", "x2", "v2", "contact_force"),
                    BATCH_TYPE: ("header", "sample_period", "x1", "v1", "x2", "v2", "contact_force"),
                    OP_TYPE: ("header", "speed", "thickness", "nominal_force", "delay", "held"),
                    FORCE_TYPE: ("header", "wrench"), STATUS_TYPE: ("header", "regime")}[typ]
            _require_fields(path, m.topic, msg, need)
            checked.add(m.topic)
        if typ == STATE_TYPE:
            st["t"].append(_stamp(msg.header))
            st["x1"].append(msg.x1)
            st["v1"].append(msg.v1)
            st["x2"].append(msg.x2)
            st["v2"].append(msg.v2)
            st["f"].append(msg.contact_force)
        elif typ == BATCH_TYPE and not have_state:
            n = len(msg.x1)
            if not all(len(getattr(msg, k)) == n for k in ("v1", "x2", "v2", "contact_force")):
                raise BagError(path, f"topic {m.topic!r}: batch arrays differ in length")
            t0 = _stamp(msg.header)
            st["t"].extend((t0 + np.rint(np.arange(n) * float(msg.sample_period) * 1e9)).astype(np.int64).tolist())
            for k, a in (("x1", "x1"), ("v1", "v1"), ("x2", "x2"), ("v2", "v2"), ("f", "contact_force")):
                st[k].extend(np.asarray(getattr(msg, a), dtype=float).tolist())
        elif typ == FORCE_TYPE:
            ft.append(_stamp(msg.header))
            fv.append(msg.wrench.force.x)
        elif typ == OP_TYPE:
            ops.append(OperatingPointRecord(_stamp(msg.header), msg.speed, msg.thickness,
                                            msg.nominal_force, msg.delay, msg.held))
        elif typ == STATUS_TYPE:
            status.append({"t": _stamp(msg.header), "regime": int(msg.regime),
                           "measured_amplitude": getattr(msg, "measured_amplitude", math.nan),
                           "measured_frequency": getattr(msg, "measured_frequency", math.nan),
                           "measured_growth_rate": getattr(msg, "measured_growth_rate", math.nan)})
    a = {k: np.asarray(v, dtype=float) for k, v in st.items() if k != "t"}
    # times in s from the earliest stamp of any nip signal (exact: integer ns first)
    ts_ns = np.asarray(st["t"], dtype=np.int64)
    tf_ns = np.asarray(ft, dtype=np.int64)
    firsts = [int(x.min()) for x in (ts_ns, tf_ns) if x.size]
    origin = min(firsts) if firsts else 0
    for o in ops:
        o.t_s = (o.t_s - origin) * 1e-9
    for s_ in status:
        s_["t"] = (s_["t"] - origin) * 1e-9
    return Recording(str(path), (ts_ns - origin) * 1e-9, a["x1"], a["v1"], a["x2"], a["v2"], a["f"],
                     (tf_ns - origin) * 1e-9, np.asarray(fv, dtype=float), ops, status, origin,
                     {k: v.as_dict() for k, v in reader.channels.items()},
                     list(dict.fromkeys(reader.problems)))


# ============================================================================ replay vs twin
REGIME_NAMES = {0: "unknown", 1: "stable", 2: "stable_near_cycle", 3: "growing", 4: "limit_cycle",
                5: "contact_lost"}


@dataclass
class ReplayReport:
    """Offline replay of a recording against the twin (SI units; see docs/bags.md)."""

    path: str
    signal: str                       # estimators' input: 'y' (= x1 - x2, m) or 'force' (N)
    samples: int
    duration_s: float
    sample_rate_Hz: float
    speed_mpm: float
    thickness_mm: float
    operating_points: int
    operating_point_source: str       # 'recording' or 'parameters'
    twin_start: str                   # how the twin was started / aligned
    rms_x1_residual_m: float          # RMS of x1 (recorded) - x1 (twin); NaN without x1
    rms_x1_m: float                   # RMS of the recorded x1
    rms_force_residual_N: float       # RMS of force (recorded) - force (twin); NaN without force
    rms_force_dev_N: float            # RMS of the recorded force minus its mean
    max_abs_x1_residual_m: float
    max_abs_force_residual_N: float
    measured_amplitude: float         # final valid online amplitude of the signal (m or N)
    twin_amplitude: float
    measured_frequency_Hz: float      # final valid online frequency
    twin_frequency_Hz: float
    measured_frequency_linear_Hz: float   # median valid frequency in the linear phase
    measured_growth_rate_per_s: float  # median valid growth rate in the linear phase
    twin_growth_rate_per_s: float
    predicted_growth_rate_per_s: float   # Re λ
    predicted_frequency_Hz: float        # Im λ / 2π
    predicted_limit_cycle_amplitude: float   # in signal units; NaN where no cycle
    limit_cycle: str                  # 'stable cycle (attractor)', 'unstable cycle (threshold)' or 'none'
    predicted_regime: str             # 'stable' / 'unstable'
    measured_regime: str              # 'decaying' / 'growing' / 'limit_cycle' / 'still' / 'unknown'
    regime_agreement: bool
    monitor_regime: str               # last regime the recorded monitor reported, '' if none
    estimator_seconds: float          # wall time of the estimator pass
    notes: list

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def _rms(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a))) if a.size else math.nan


def _params_for(op: OperatingPointRecord, base):
    p = base.with_values(speed_mpm=op.speed_mps * 60.0, thickness_mm=op.thickness_m * 1e3,
                         hold=op.held if op.held in ("load", "penetration") else base.hold)
    return p


def _kick_from_force(params, force0_N: float, dt: float, every: int) -> float:
    """x1 at rest (constant past) whose contact force equals ``force0_N`` (secant steps from
    the linear estimate; bounded to |x1| < half the static penetration)."""
    from .integrator import NipIntegrator

    n0 = params.static_force_N
    lim = 0.5 * params.penetration_m

    def f(k):
        return float(NipIntegrator(params, dt_s=dt, initial=(k, 0.0, 0.0, 0.0),
                                   record_every=every).current_sample().force[0]) - force0_N

    k0, k1 = 0.0, 1e-7
    f0, f1 = n0 - force0_N, f(k1)
    for _ in range(8):
        if f1 == f0:
            break
        k2 = min(max(k1 - f1 * (k1 - k0) / (f1 - f0), -lim), lim)
        k0, f0, k1 = k1, f1, k2
        f1 = f(k1)
        if abs(f1) <= 1e-9 * max(abs(force0_N), 1.0):
            break
    return k1


def replay_against_twin(path, base_params=None, topics: Optional[Iterable[str]] = None,
                        kick_m: Optional[float] = None, sigma_threshold: float = 0.1,
                        keep_traces: bool = False):
    """Run the online estimators over a recording (block path, as fast as possible),
    re-simulate the twin at the recorded operating point(s) and compare.

    Alignment: the twin's t = 0 is the first recorded sample (its header stamp); the twin is
    sampled at the recording's rate and recorded sample i is compared with twin sample
    round((t_i - t_0) fs). With a displacement recording the twin starts from the first
    recorded state (x1, v1, x2, v2) held constant over the past revolution (exactly the
    simulator's own start when the recording begins with its first sample); with a force-only
    recording from x1 = ``kick_m`` at rest, by default the x1 whose contact force equals the
    first recorded force (again exact for a recording of the simulator from its start).
    Operating points: every OperatingPoint message applies from its stamp on
    (``NipIntegrator.set_parameters``); without any, ``base_params`` (default parameters).

    Returns a :class:`ReplayReport` (and the traces for plotting if ``keep_traces``)."""
    import time

    from .analysis.normal_form import normal_form
    from .analysis.stability import rightmost
    from .estimators import EstimatorConfig, OnlineVibrationEstimator
    from .integrator import DEFAULT_DT_S, NipIntegrator
    from .params import NipParameters

    rec = load_recording(path, topics)
    base = base_params or NipParameters.default()
    notes = list(rec.problems)
    has_x = rec.t_state.size > 0
    if has_x:
        t_meas = rec.t_state
        sig_name = "y"   # x1 - x2: the nip (antisymmetric) mode, decoupled for identical rolls
    else:
        t_meas = rec.t_force
        sig_name = "force"
    if t_meas.size < 10:
        raise BagError(path, f"holds only {t_meas.size} nip samples: too few to replay")
    order = np.argsort(t_meas, kind="stable")
    if np.any(order != np.arange(order.size)):
        notes.append("samples were not in stamp order: sorted by stamp")
    dts = np.diff(t_meas[order])
    pos = dts[dts > 0]
    if pos.size == 0:
        raise BagError(path, "all sample stamps are equal: no sample rate")
    fs = float(1.0 / np.median(pos))
    fs = float(round(fs)) if abs(fs - round(fs)) < 1e-6 * fs else fs
    t0 = float(t_meas[order[0]])
    dur = float(t_meas[order[-1]] - t0)

    # operating points
    ops = sorted(rec.operating_points, key=lambda o: o.t_s)
    if ops:
        src = "recording"
        params0 = _params_for(ops[0], base)
        for o in ops[:1]:
            if abs(params0.static_force_N - o.nominal_force_N) > 1e-6 * abs(o.nominal_force_N) + 1e-9 \
                    or abs(params0.delay_s - o.delay_s) > 1e-9 * o.delay_s + 1e-12:
                notes.append(f"the recorded operating point states N0 = {o.nominal_force_N:.6g} N, "
                             f"tau = {o.delay_s:.6g} s but the twin's parameters give "
                             f"{params0.static_force_N:.6g} N, {params0.delay_s:.6g} s: pass the "
                             f"plant's parameters (--config)")
    else:
        src = "parameters"
        params0 = base
        notes.append("no operating_point messages: the twin runs at the given parameters "
                     f"({base.speed_mps * 60:g} m/min, {base.thickness_m * 1e3:g} mm)")

    # twin
    every = max(1, int(round(1.0 / (fs * DEFAULT_DT_S))))
    dt = 1.0 / (fs * every)
    if has_x:
        i0 = order[0]
        initial = (float(rec.x1[i0]), float(rec.v1[i0]), float(rec.x2[i0]), float(rec.v2[i0]))
        start = ("twin from the first recorded state (x1, v1, x2, v2) with that state held over "
                 "the past revolution; t = 0 at the first sample's stamp")
    else:
        if kick_m is None:
            k = _kick_from_force(params0, float(rec.force[order[0]]), dt, every)
            how = "fitted to the first recorded force"
        else:
            k, how = float(kick_m), "given"
        initial = (k, 0.0, 0.0, 0.0)
        start = (f"force-only recording: twin from x1 = {k:.4g} m ({how}) at rest with that state "
                 "held over the past revolution; t = 0 at the first sample's stamp")
    integ = NipIntegrator(params0, dt_s=dt, initial=initial, record_every=every)
    n_twin = int(round(dur * fs)) + 1
    parts = [integ.current_sample()]
    done = 1
    changes = [(int(round((o.t_s - t0) * fs)), o) for o in ops[1:]]
    for k_change, o in changes + [(n_twin, None)]:
        k_change = min(max(k_change, done), n_twin)
        if k_change > done:
            parts.append(integ.advance_steps((k_change - done) * every))
            done = k_change
        if o is not None:
            try:
                integ.set_parameters(_params_for(o, base))
            except ValueError as exc:
                notes.append(f"operating point at t = {o.t_s - t0:.3f} s not applied: {exc}")
    tw = {f: np.concatenate([getattr(p, f) for p in parts]) for f in ("t", "x1", "x2", "force")}
    n_twin = tw["t"].size

    def twin_at(t):
        idx = np.rint((t - t0) * fs).astype(np.int64)
        ok = (idx >= 0) & (idx < n_twin)
        return idx, ok

    x_res = f_res = np.zeros(0)
    if has_x:
        idx, ok = twin_at(rec.t_state)
        x_res = rec.x1[ok] - tw["x1"][idx[ok]]
        f_res = rec.force_state[ok] - tw["force"][idx[ok]]
        rms_x = _rms(rec.x1)
        f_rec = rec.force_state
    else:
        rms_x = math.nan
        f_rec = rec.force
    if not has_x or rec.t_force.size:
        if rec.t_force.size and not has_x:
            idx, ok = twin_at(rec.t_force)
            f_res = rec.force[ok] - tw["force"][idx[ok]]
    rms_fdev = _rms(f_rec - np.mean(f_rec)) if f_rec.size else math.nan

    # estimators (block path), on the recording and on the twin
    cfg = EstimatorConfig(sample_rate_Hz=fs)
    meas_sig = (rec.x1 - rec.x2)[order] if has_x else rec.force[order]
    twin_sig = (tw["x1"] - tw["x2"]) if has_x else tw["force"]
    t_sorted = t_meas[order]
    c0 = time.perf_counter()
    tr_m = OnlineVibrationEstimator(cfg).update_block(t_sorted - t0, meas_sig, trace=True)
    est_s = time.perf_counter() - c0
    tr_t = OnlineVibrationEstimator(cfg).update_block(tw["t"], twin_sig, trace=True)

    # prediction at the (last) operating point
    p_last = integ.params
    lam = rightmost(p_last, 1)[0]
    re_l, f_l = float(lam.real), abs(float(lam.imag)) / (2 * math.pi)
    cyc_amp, cyc_kind = math.nan, "none"
    try:
        hp = normal_form(p_last)
        a = float(hp.amplitude_x1_m(p_last.thickness_m))
        if math.isfinite(a):
            stable_cycle = hp.kind == "supercritical"
            cyc_kind = "stable cycle (attractor)" if stable_cycle else "unstable cycle (threshold)"
            cyc_amp = a * hp.ratio_y_to_x1 if has_x else a * hp.force_per_x1_N_per_m
    except Exception as exc:  # no Hopf point nearby: say so, keep the rest
        notes.append(f"normal form not available at this operating point: {exc}")

    def final(tr, attr, valid):
        v = getattr(tr, attr)[getattr(tr, valid)]
        return float(v[-1]) if v.size else math.nan

    def linear_phase(tr, valid):
        """Samples where the estimate is valid and the vibration still small (below 30 % of
        a predicted stable cycle): where the linearisation (λ) applies."""
        ok = valid & tr.amplitude_valid
        if math.isfinite(cyc_amp) and cyc_kind.startswith("stable"):
            ok &= tr.amplitude < 0.3 * cyc_amp
        return ok

    def linear_growth(tr):
        v = tr.growth_rate_per_s[linear_phase(tr, tr.growth_rate_valid)]
        return float(np.median(v)) if v.size else math.nan

    def linear_freq(tr):
        v = tr.frequency_Hz[linear_phase(tr, tr.frequency_valid)]
        return float(np.median(v)) if v.size else math.nan

    m_amp, m_f = final(tr_m, "amplitude", "amplitude_valid"), final(tr_m, "frequency_Hz", "frequency_valid")
    m_sig_end = final(tr_m, "growth_rate_per_s", "growth_rate_valid")
    m_lin = linear_growth(tr_m)
    if not math.isfinite(m_sig_end):
        m_regime = "unknown"
        notes.append("the growth rate never became valid (recording shorter than the estimator's "
                     "warm-up, about 1.5 s?)")
    elif m_sig_end > sigma_threshold:
        m_regime = "growing"
    elif m_sig_end < -sigma_threshold:
        m_regime = "decaying"
    elif math.isfinite(m_lin) and m_lin > sigma_threshold:
        m_regime = "limit_cycle"
    else:
        m_regime = "still"
    pred = "stable" if re_l < 0 else "unstable"
    agree = (pred == "stable" and m_regime in ("decaying", "still")) or \
            (pred == "unstable" and m_regime in ("growing", "limit_cycle"))
    mon = REGIME_NAMES.get(rec.status[-1]["regime"], str(rec.status[-1]["regime"])) if rec.status else ""
    rep = ReplayReport(
        path=str(path), signal=sig_name, samples=int(t_meas.size), duration_s=dur,
        sample_rate_Hz=fs, speed_mpm=p_last.speed_mps * 60.0, thickness_mm=p_last.thickness_m * 1e3,
        operating_points=len(ops), operating_point_source=src, twin_start=start,
        rms_x1_residual_m=_rms(x_res) if has_x else math.nan, rms_x1_m=rms_x,
        rms_force_residual_N=_rms(f_res) if f_res.size else math.nan, rms_force_dev_N=rms_fdev,
        max_abs_x1_residual_m=float(np.max(np.abs(x_res))) if x_res.size else math.nan,
        max_abs_force_residual_N=float(np.max(np.abs(f_res))) if f_res.size else math.nan,
        measured_amplitude=m_amp, twin_amplitude=final(tr_t, "amplitude", "amplitude_valid"),
        measured_frequency_Hz=m_f, twin_frequency_Hz=final(tr_t, "frequency_Hz", "frequency_valid"),
        measured_frequency_linear_Hz=linear_freq(tr_m),
        measured_growth_rate_per_s=m_lin, twin_growth_rate_per_s=linear_growth(tr_t),
        predicted_growth_rate_per_s=re_l, predicted_frequency_Hz=f_l,
        predicted_limit_cycle_amplitude=cyc_amp, limit_cycle=cyc_kind,
        predicted_regime=pred, measured_regime=m_regime, regime_agreement=bool(agree),
        monitor_regime=mon, estimator_seconds=est_s, notes=notes)
    if keep_traces:
        traces = {"t": t_sorted - t0, "meas": meas_sig, "t_twin": tw["t"], "twin": twin_sig,
                  "trace_meas": tr_m, "trace_twin": tr_t,
                  "force_t": (rec.t_state - t0) if has_x else (rec.t_force - t0),
                  "force_meas": f_rec, "force_twin_t": tw["t"], "force_twin": tw["force"]}
        return rep, traces
    return rep


def format_report(r: ReplayReport) -> str:
    u = "N" if r.signal == "force" else "m"
    g = lambda v, f=".4g": "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, f)  # noqa: E731
    lines = [
        f"recording {r.path}: {r.samples} samples over {r.duration_s:.3f} s at {r.sample_rate_Hz:g} Hz "
        f"(signal {r.signal})",
        f"operating point ({r.operating_point_source}, {r.operating_points} message(s)): "
        f"{r.speed_mpm:g} m/min, {r.thickness_mm:g} mm",
        f"alignment: {r.twin_start}",
        f"residual RMS x1: {g(r.rms_x1_residual_m)} m (recorded x1 RMS {g(r.rms_x1_m)} m; "
        f"max |res| {g(r.max_abs_x1_residual_m)} m)",
        f"residual RMS force: {g(r.rms_force_residual_N)} N (recorded force deviation RMS "
        f"{g(r.rms_force_dev_N)} N; max |res| {g(r.max_abs_force_residual_N)} N)",
        f"amplitude ({u}): measured {g(r.measured_amplitude)}, twin {g(r.twin_amplitude)}, "
        f"normal form {g(r.predicted_limit_cycle_amplitude)} ({r.limit_cycle})",
        f"frequency (Hz): measured {g(r.measured_frequency_Hz, '.3f')} at the end, "
        f"{g(r.measured_frequency_linear_Hz, '.3f')} in the linear phase; twin {g(r.twin_frequency_Hz, '.3f')} "
        f"at the end; Im λ/2π {g(r.predicted_frequency_Hz, '.3f')}",
        f"growth rate (1/s, linear phase): measured {g(r.measured_growth_rate_per_s, '+.4f')}, twin "
        f"{g(r.twin_growth_rate_per_s, '+.4f')}, Re λ {g(r.predicted_growth_rate_per_s, '+.4f')}",
        f"regime: predicted {r.predicted_regime}, measured {r.measured_regime} -> "
        f"{'agree' if r.regime_agreement else 'DISAGREE'}"
        + (f"; recorded monitor said {r.monitor_regime}" if r.monitor_regime else ""),
        f"estimators: {r.samples} samples in {r.estimator_seconds * 1e3:.1f} ms "
        f"({r.samples / max(r.estimator_seconds, 1e-9) / 1e6:.2f} M samples/s)",
    ]
    lines += [f"note: {n}" for n in r.notes]
    return "\n".join(lines)


def plot_replay(report: ReplayReport, traces: dict, path) -> None:
    """Figure: recorded vs twin signal, their difference, and the online amplitude of both
    beside the prediction ``A e^(Re λ t)`` and the normal-form cycle amplitude."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u = "N" if report.signal == "force" else "m"
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    ax[0].plot(traces["t"], traces["meas"], lw=0.6, label=f"recorded {report.signal}")
    ax[0].plot(traces["t_twin"], traces["twin"], lw=0.6, ls="--", label=f"twin {report.signal}")
    ax[0].set_ylabel(f"{report.signal} ({u})")
    ax[0].legend(loc="upper left", fontsize=8)
    ax[0].set_title(f"{Path(report.path).name}: {report.speed_mpm:g} m/min, {report.thickness_mm:g} mm; "
                    f"regime predicted {report.predicted_regime}, measured {report.measured_regime}")
    tt = traces["t_twin"]
    idx = np.clip(np.rint(traces["t"] * report.sample_rate_Hz).astype(int), 0, tt.size - 1)
    ax[1].plot(traces["t"], traces["meas"] - traces["twin"][idx], lw=0.6, color="C3")
    ax[1].set_ylabel(f"recorded − twin ({u})")
    for tr, lab, c in ((traces["trace_meas"], "recorded", "C0"), (traces["trace_twin"], "twin", "C1")):
        ok = tr.amplitude_valid
        ax[2].semilogy(tr.t[ok], tr.amplitude[ok], color=c, label=f"online amplitude, {lab}")
    ok = traces["trace_meas"].amplitude_valid
    if ok.any():
        i = int(np.flatnonzero(ok)[0])
        t_a, a0 = traces["trace_meas"].t[i], traces["trace_meas"].amplitude[i]
        tgrid = traces["trace_meas"].t[ok]
        ax[2].semilogy(tgrid, a0 * np.exp(report.predicted_growth_rate_per_s * (tgrid - t_a)), "k:",
                       label=f"e^(Re λ t), Re λ = {report.predicted_growth_rate_per_s:+.3f} 1/s")
    if math.isfinite(report.predicted_limit_cycle_amplitude):
        ax[2].axhline(report.predicted_limit_cycle_amplitude, color="C2", ls="--",
                      label=f"normal form: {report.limit_cycle}")
    tops = [np.nanmax(tr.amplitude[tr.amplitude_valid]) for tr in (traces["trace_meas"], traces["trace_twin"])
            if tr.amplitude_valid.any()]
    if math.isfinite(report.predicted_limit_cycle_amplitude):
        tops.append(report.predicted_limit_cycle_amplitude)
    if tops:
        ax[2].set_ylim(top=3 * max(tops))
    ax[2].set_ylabel(f"amplitude ({u})")
    ax[2].set_xlabel("t from the first sample (s)")
    ax[2].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ============================================================================ samples
SAMPLES = (
    # (bag name, speed m/min, thickness mm, initial x1 m, duration s)
    ("stable_490mpm_1mm", 490.0, 1.0, 2.0e-5, 5.0),
    ("unstable_480mpm_1mm", 480.0, 1.0, 1.0e-5, 10.0),
)


def _record_sample(bag, node, env, v, s_mm, x0, dur):
    import signal
    import subprocess
    import tempfile
    import time

    ns = "/nip"
    logs = tempfile.mkdtemp(prefix="nip_twin_samples_")
    rec_log = open(os.path.join(logs, "recorder.log"), "w")
    sim_log = open(os.path.join(logs, "simulator.log"), "w")
    rec = subprocess.Popen(node("recorder") + ["-r", f"__ns:={ns}", "-p", f"bag:={bag}",
                           "-p", "topics:=[state, contact_force, operating_point]",
                           "-p", "compression:=zstd"],
                           stdout=rec_log, stderr=subprocess.STDOUT, env=env)
    time.sleep(1.5)
    sim = subprocess.Popen(node("simulator") + ["-r", f"__ns:={ns}", "-p", f"speed_mpm:={v}",
                           "-p", f"thickness_mm:={s_mm}", "-p", f"initial_x1_m:={x0}"],
                           stdout=sim_log, stderr=subprocess.STDOUT, env=env)
    # wait until the flushed part of the bag holds about `dur` s of state samples
    end = time.monotonic() + dur + 60.0
    while time.monotonic() < end:
        time.sleep(0.5)
        try:
            n = BagReader(bag).scan().get(f"{ns}/state")
        except BagError:
            continue
        if n is not None and n.count >= dur * 1000.0 - 1100:
            break
    time.sleep(1.1)
    sim.send_signal(signal.SIGINT)
    sim.wait(10)
    time.sleep(0.5)
    rec.send_signal(signal.SIGINT)
    rc = rec.wait(10)
    rec_log.close()
    sim_log.close()
    if rc != 0 or not (Path(bag) / "metadata.yaml").exists():
        raise RuntimeError(f"recorder failed for {bag} (exit {rc}); logs in {logs}")
    return logs


def make_samples(out_dir="bags", samples=SAMPLES, log=print) -> list[Path]:
    """Record the sample bags with the project's own nodes: for each sample a ``recorder``
    process (topics state, contact_force, operating_point) and a ``simulator`` process at
    the given speed/thickness/initial displacement, real time at 1 kHz, in a private
    namespace; the simulator is stopped after ``duration`` s, then the recorder (SIGINT: a
    complete bag). Needs the ROS environment (``./dev shell``)."""
    import shutil

    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
    node = lambda n: [sys.executable, "-m", f"nip_twin.nodes.{n}", "--ros-args"]  # noqa: E731
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    made = []
    for name, v, s_mm, x0, dur in samples:
        bag = out / name
        if bag.exists():
            raise BagError(bag, "exists already: remove it to re-make the sample")
        for attempt in range(1, 4):
            logs = _record_sample(bag, node, env, v, s_mm, x0, dur)
            # a sample must start with the simulator's first sample on every topic (DDS
            # discovery may match one subscription later than another): check, else redo
            rec = load_recording(bag)
            ok = (rec.t_state.size >= dur * 1000 - 1100 and abs(rec.t_state.size - rec.t_force.size) <= 1
                  and rec.x1[0] == x0 and rec.t_state[0] == rec.t_force[0] == 0.0)
            if ok:
                break
            log(f"{bag}: attempt {attempt} missed the first samples (state {rec.t_state.size}, "
                f"force {rec.t_force.size}, first x1 {rec.x1[0]:g}); recording again")
            shutil.rmtree(bag)
        else:
            raise RuntimeError(f"could not record {bag} from the simulator's first sample; logs in {logs}")
        made.append(bag)
        log(f"made {bag} ({sum(f.stat().st_size for f in bag.iterdir())} bytes); logs {logs}")
    return made


def residuals_table(paths) -> str:
    """Markdown table of :func:`replay_against_twin` on the given bags (docs/bags.md)."""
    rows = ["| bag | signal | samples | RMS x1 res. (m) | RMS x1 (m) | RMS force res. (N) | "
            "amplitude meas./twin/normal form | f meas. end/linear, Im λ/2π (Hz) | σ meas./twin/Re λ (1/s) | "
            "regime pred./meas. |",
            "|---|---|---:|---:|---:|---:|---|---|---|---|"]
    for p in paths:
        for topics, label in ((None, "y"), ("force", "force")):
            sel = None
            if topics == "force":
                chans = BagReader(p).scan()
                sel = [k for k, c in chans.items() if c.msgtype in (FORCE_TYPE, OP_TYPE)]
            r = replay_against_twin(p, topics=sel)
            f = lambda v, s=".3g": "n/a" if not math.isfinite(v) else format(v, s)  # noqa: E731
            rows.append(
                f"| {Path(p).name} | {r.signal} | {r.samples} | {f(r.rms_x1_residual_m)} | {f(r.rms_x1_m)} | "
                f"{f(r.rms_force_residual_N)} | {f(r.measured_amplitude)} / {f(r.twin_amplitude)} / "
                f"{f(r.predicted_limit_cycle_amplitude)} | {f(r.measured_frequency_Hz, '.2f')} / "
                f"{f(r.measured_frequency_linear_Hz, '.2f')}, "
                f"{f(r.predicted_frequency_Hz, '.2f')} | {f(r.measured_growth_rate_per_s, '+.3f')} / "
                f"{f(r.twin_growth_rate_per_s, '+.3f')} / {f(r.predicted_growth_rate_per_s, '+.3f')} | "
                f"{r.predicted_regime} / {r.measured_regime} |")
    return "\n".join(rows)


def _main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nip_twin.bags",
                                 description="nip_twin recordings: samples, info, recovery, residuals")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sp = sub.add_parser("make-samples", help="record the sample bags with the simulator and recorder nodes")
    sp.add_argument("--out", default="bags")
    sp.add_argument("--only", nargs="+", help="sample names (default all: "
                    + ", ".join(x[0] for x in SAMPLES) + ")")
    sp = sub.add_parser("info", help="topics, types, counts, QoS and problems of a recording")
    sp.add_argument("path")
    sp = sub.add_parser("recover", help="rewrite an unfinished/truncated recording as a complete bag")
    sp.add_argument("src")
    sp.add_argument("dst", nargs="?")
    sp = sub.add_parser("residuals-table", help="markdown table of the replay residuals of bags")
    sp.add_argument("paths", nargs="+")
    a = ap.parse_args(argv)
    try:
        if a.cmd == "make-samples":
            chosen = [x for x in SAMPLES if not a.only or x[0] in a.only]
            make_samples(a.out, chosen)
        elif a.cmd == "info":
            print(json.dumps(BagReader(a.path).info(), indent=2))
        elif a.cmd == "recover":
            dst, n, problems = recover(a.src, a.dst)
            for p in problems:
                print(f"note: {p}", file=sys.stderr)
            print(f"recovered {n} messages into {dst}")
        elif a.cmd == "residuals-table":
            print(residuals_table(a.paths))
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
