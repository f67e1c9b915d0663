"""Message definitions: the ``ros2msg`` text and RIHS01 hash written with each topic, and CDR
decoding with the definitions stored in a recording (rosbags' type system and deserializer;
no pickle, no eval)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

from .errors import BagError

__all__ = ["msgdef_for", "Decoder", "rihs01_from_schema"]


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



def rihs01_from_schema(ch) -> str:
    """RIHS01 hash of a channel's stored schema (a :class:`.reader.ChannelInfo`), "" if it
    cannot be parsed."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.EMPTY)
    try:
        ts.register(get_types_from_msg(ch.msgdef, ch.msgtype))
        return ts.hash_rihs01(ch.msgtype)
    except Exception:
        return ""



class Decoder:
    """CDR decoding by rosbags' deserializer, with the types taken from the schemas stored in
    the recording (so a bag decodes without the message packages installed)."""

    def __init__(self, path, channels: dict):
        from rosbags.typesys import Stores, get_typestore

        self.path = path
        self.ts = get_typestore(Stores.EMPTY)
        self.channels = channels
        self._ok: dict[str, str] = {}

    def check(self, topic: str):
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

    def decode(self, msg):
        try:
            return self.ts.deserialize_cdr(msg.data, msg.msgtype)
        except Exception as exc:
            raise BagError(self.path, f"topic {msg.topic!r}: message at {msg.log_time_ns} ns does not "
                           f"match its schema {msg.msgtype!r}: {type(exc).__name__}: {exc}") from None

