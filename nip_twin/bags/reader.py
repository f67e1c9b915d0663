"""Reading a recording with hard bounds: a rosbag2 directory (with or without
``metadata.yaml``) or a bare ``.mcap`` file.

:class:`BagReader` uses the ``mcap`` library's record stream reader (not the summary section:
a truncated or unfinished file has none) with bounds checked before anything is allocated: a
record longer than the bytes left in the file, a chunk whose declared uncompressed size
exceeds :data:`MAX_CHUNK_BYTES`, a ``metadata.yaml`` larger than :data:`MAX_METADATA_BYTES`.
YAML is read with ``safe_load`` (data only). Every problem is a :class:`.errors.BagError`
naming the file and what is wrong; a truncated file yields the messages it holds and records
the problem in :attr:`BagReader.problems`.
"""

from __future__ import annotations

import struct
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Iterable, Iterator, Optional

from .errors import BagError

__all__ = ["BagReader", "ChannelInfo", "RawMessage", "MAX_RECORD_BYTES", "MAX_CHUNK_BYTES",
           "MAX_METADATA_BYTES", "MCAP_MAGIC"]

#: Largest MCAP record accepted (bytes; also never more than the bytes left in the file).
MAX_RECORD_BYTES = 256 * 2**20
#: Largest declared uncompressed size of one MCAP chunk (bytes).
MAX_CHUNK_BYTES = 256 * 2**20
#: Largest metadata.yaml accepted (bytes).
MAX_METADATA_BYTES = 4 * 2**20
MCAP_MAGIC = b"\x89MCAP0\r\n"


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
                                     f"record; `nip-twin bag recover {self.path}` makes "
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

