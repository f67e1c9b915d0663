"""Writing: a rosbag2 bag directory (version 9, MCAP storage) by rosbags' ``rosbag2.Writer``.

``metadata.yaml`` + ``<name>.mcap`` with one ``ros2msg`` schema per type (with its
dependencies after ``====`` / ``MSG: pkg/Type`` lines), ``cdr`` channels carrying their
offered QoS profiles and RIHS01 type hashes, messages stored as the CDR bytes received (no
decode/encode), ``log_time`` = ``publish_time`` = receive time [ns].

Durability: :meth:`BagWriter.flush` closes the pending MCAP chunk and hands it to the OS
(``write`` + ``fsync``); the recorder calls it every ``flush_interval_s``, so a process killed
with SIGKILL loses at most the messages received since the last flush (plus the chunk being
written at that instant, milliseconds). ``metadata.yaml`` and the MCAP summary are written by
:meth:`BagWriter.close` only; a bag without them (killed recorder) is still read by
:class:`.reader.BagReader` and made complete by :func:`.recovery.recover`
(``nip-twin bag recover DIR``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from .errors import BagError
from .reader import ChannelInfo
from .schema import rihs01_from_schema

__all__ = ["BagWriter", "qos_from_dict"]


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
            rihs01 = rihs01_from_schema(ChannelInfo(0, name, msgtype, "ros2msg", msgdef, "cdr"))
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

