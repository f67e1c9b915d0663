"""Recovery: an unfinished or truncated recording rewritten as a complete bag
(``nip-twin bag recover SRC [DST]``)."""

from __future__ import annotations

from pathlib import Path

from .reader import BagReader
from .schema import rihs01_from_schema
from .writer import BagWriter

__all__ = ["recover"]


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
                rihs = rihs01_from_schema(ch)
                w.add_topic(m.topic, ch.msgtype, ch.msgdef, rihs, ch.offered_qos)
            w.write(m.topic, m.log_time_ns, m.data)
            n += 1
    finally:
        w.close()
    return dst, n, list(dict.fromkeys(reader.problems))

