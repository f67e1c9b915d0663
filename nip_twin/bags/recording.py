"""A recording's nip signals as arrays (SI): :func:`load_recording` decodes the nip topics,
found by message type so any namespace works."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from ..signals import FieldPath, SignalError, SignalSelector, input_spec, stamp_ns
from .errors import BagError
from .fields import varying_fields
from .reader import BagReader
from .schema import Decoder
from .selection import constant_refusal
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
    chosen: list = field(default_factory=list)   # what the choice by type read, in sentences


#: The state's other fields, read by path (x1 and its stamp by the selector).
_STATE_FIELDS = [FieldPath(p) for p in ("v1", "x2", "v2", "contact_force")]
#: The field the automatic choice reads the force from (the monitor's standard input).
_FORCE_FIELD = input_spec("force", "force").field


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
    # every sample through nip_twin.signals: the monitor's standard inputs
    state_sel = SignalSelector(input_spec("state", "x1"))
    force_sel = SignalSelector(input_spec("force", "force"))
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
            t_ns, x1, _ = _sample(path, m.topic, state_sel, msg)
            st["t"].append(t_ns)
            st["x1"].append(x1)
            for k, fp in zip(("v1", "x2", "v2", "f"), _STATE_FIELDS):
                st[k].append(fp(msg))
        elif typ == BATCH_TYPE and not have_state:
            n = len(msg.x1)
            if not all(len(getattr(msg, k)) == n for k in ("v1", "x2", "v2", "contact_force")):
                raise BagError(path, f"topic {m.topic!r}: batch arrays differ in length")
            t0 = stamp_ns(msg.header.stamp)
            st["t"].extend((t0 + np.rint(np.arange(n) * float(msg.sample_period) * 1e9)).astype(np.int64).tolist())
            for k, a in (("x1", "x1"), ("v1", "v1"), ("x2", "x2"), ("v2", "v2"), ("f", "contact_force")):
                st[k].extend(np.asarray(getattr(msg, a), dtype=float).tolist())
        elif typ == FORCE_TYPE:
            t_ns, f, _ = _sample(path, m.topic, force_sel, msg)
            ft.append(t_ns)
            fv.append(f)
        elif typ == OP_TYPE:
            ops.append(OperatingPointRecord(stamp_ns(msg.header.stamp), msg.speed, msg.thickness,
                                            msg.nominal_force, msg.delay, msg.held))
        elif typ == STATUS_TYPE:
            status.append({"t": stamp_ns(msg.header.stamp), "regime": int(msg.regime),
                           "measured_amplitude": getattr(msg, "measured_amplitude", math.nan),
                           "measured_frequency": getattr(msg, "measured_frequency", math.nan),
                           "measured_growth_rate": getattr(msg, "measured_growth_rate", math.nan)})
    a = {k: np.asarray(v, dtype=float) for k, v in st.items() if k != "t"}
    chosen = _check_chosen(path, reader, dec, use, a, np.asarray(fv, dtype=float))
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
                     list(dict.fromkeys(reader.problems)), chosen)


def _sample(path, topic, sel: SignalSelector, msg):
    try:
        return sel.sample_ns(msg)
    except SignalError as exc:
        raise BagError(path, f"topic {topic!r}: {exc}") from None


def _check_chosen(path, reader, dec, use: dict, state: dict, force: np.ndarray) -> list[str]:
    """What the automatic choice (by type) read, in sentences; a constant analysed signal
    (x1 - x2 of the state, else the force) is refused naming topic, field and the fields
    that vary (a plant's WrenchStamped with its force in another axis reads 0 here): the live
    monitor's verdict and text (:func:`nip_twin.signal_checks.constant_problem`, through
    :func:`nip_twin.bags.selection.constant_refusal`, as a plant selection's)."""
    by_type = {typ: name for name, typ in use.items()}
    out = []
    if STATE_TYPE in by_type or BATCH_TYPE in by_type:
        topic = by_type.get(STATE_TYPE) or by_type[BATCH_TYPE]
        out.append(f"signal x1 - x2 from {topic} ({use[topic]}: fields x1, x2), header stamps (chosen by type)")
        y = state["x1"] - state["x2"]
        if y.size and np.ptp(y) == 0:
            v = [p for p in varying_fields(reader, dec, topic) if p not in ("x1", "x2")]
            raise BagError(path, constant_refusal(f"topic {topic!r} fields 'x1' - 'x2'", y.size, float(y[0]), "m",
                                                  topic, v))
    if FORCE_TYPE in by_type:
        topic = by_type[FORCE_TYPE]
        field = _FORCE_FIELD
        out.append(f"force from {topic} ({FORCE_TYPE}: field {field}), header stamps (chosen by type)")
        if not out[:-1] and force.size and np.ptp(force) == 0:
            v = [p for p in varying_fields(reader, dec, topic) if p != field]
            raise BagError(path, constant_refusal(f"topic {topic!r} field {field!r}", force.size, float(force[0]),
                                                  "N", topic, v)
                           + f"; choose one with --force {topic}:FIELD (nip-twin inspect {path} shows the fields)")
    op = by_type.get(OP_TYPE)
    out.append(f"operating point from {op} ({OP_TYPE})" if op else "operating point: no OperatingPoint topic")
    return out

