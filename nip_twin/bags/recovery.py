"""Recovery: an unfinished or truncated recording rewritten as a complete bag
(``nip-twin bag recover SRC [DST]``)."""

from __future__ import annotations

from pathlib import Path

from ..atomic import output_folder
from .errors import BagError
from .reader import BagReader
from .schema import rihs01_from_schema
from .writer import BagWriter

__all__ = ["recover"]


def recover(src, dst=None) -> tuple[Path, int, list[str]]:
    """Rewrite an unfinished/truncated recording as a complete bag (metadata.yaml, MCAP summary)
    with every message that can be read; returns ``(dst, messages, problems)``. ``dst``
    defaults to ``SRC-recovered``. The source is not modified.

    The bag is written into a temporary folder beside ``dst`` and renamed when complete
    (nip_twin.atomic): a failed write (disk full, file-size limit) or a recording without a
    single readable message (:class:`BagError`) leaves nothing at ``dst``. ``dst`` inside
    the source folder (or the source inside ``dst``) is refused."""
    src = Path(src)
    reader = BagReader(src)
    dst = Path(dst) if dst else src.with_name(src.name.rstrip("/") + "-recovered")
    a, b = src.resolve(), dst.resolve()
    if a == b or (src.is_dir() and a in b.parents) or b in a.parents:
        raise BagError(dst, f"is {'the source' if a == b else 'inside the source' if a in b.parents else 'a folder holding the source'} "
                       f"{src}: recover into a new folder beside it (default {src.name}-recovered)")
    if dst.exists():
        raise BagError(dst, "exists already; refusing to overwrite a recording")
    n = 0
    with output_folder(dst, create=False) as tmp:
        w = BagWriter(tmp, fsync=False)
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
        if n == 0:
            raise BagError(src, "holds no readable message: nothing to recover"
                           + "".join(f"; {p}" for p in dict.fromkeys(reader.problems)))
    return dst, n, list(dict.fromkeys(reader.problems))
