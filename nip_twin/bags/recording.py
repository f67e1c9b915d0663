"""A recording's nip signals as arrays (SI): :func:`load_recording` decodes the nip topics,
found by message type so any namespace works."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Optional

import numpy as np

from .errors import BagError
from .reader import BagReader
from .schema import Decoder
from .topics import BATCH_TYPE, FORCE_TYPE, OP_TYPE, STATE_TYPE, STATUS_TYPE

__all__ = ["OperatingPointRecord", "Recording", "load_recording"]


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

