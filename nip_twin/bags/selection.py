"""Plant data in: a recording's nip signals chosen by topic and field, any message type.

A :class:`Selection` names what to read (``TOPIC:FIELD``, ``TOPIC:-FIELD`` for a sensor
mounted the other way round) and in which unit; :func:`load_selection` reads it through
:mod:`nip_twin.signals` (field paths, units to SI, stamps) and returns the arrays the replay
needs (:class:`PlantSignals`). Roles:

==========  ================================================  ===================================
role        what                                              units (``unit`` / ``*_unit``)
==========  ================================================  ===================================
signal      one signal: a force, or roll 1's displacement     N, kN; m, mm, um, µm, m/s, mm/s,
            (or its velocity / acceleration)                  m/s^2, g
x1, x2      the two rolls' displacements (velocities,         as ``signal`` but no force unit
            accelerations), one or two topics: x1 − x2        (one unit for both)
force       the contact force                                 N, kN
speed       the surface speed                                 m/s, m/min
load        the nominal nip force N0                          N, kN
==========  ================================================  ===================================

Time (``time``): ``header`` (``header.stamp``), ``log`` (the recording's log time), ``auto``
(the stamp where the first message has a non-zero one, else the log time); what was used is
said per channel. Operating point: the speed and load channels, else the recording's
``OperatingPoint`` topic (by type), else none (the caller's parameters); a change applies
from its stamp.

Never a silent wrong number: each of these raises :class:`~nip_twin.bags.BagError` naming
topic and field — a missing topic (lists the topics), a field that does not exist (lists the
message's numeric fields), a constant or zero signal (lists the fields that vary), non-finite
values (more than :data:`~nip_twin.signal_checks.MAX_NON_FINITE` of them; fewer are dropped
with a note), stamps out of order or repeated, a rate of the stamps off the configured one by
more than :data:`~nip_twin.signal_checks.RATE_TOLERANCE` (samples lost in gaps are a note), a
magnitude implausible for the stated unit ("is the unit mm or um?"): the checks, thresholds
and texts of :mod:`nip_twin.signal_checks`, the live monitor's, here on the whole record. A force unit for x1/x2 is
refused (SignalError). x1 and x2 moving in phase (where the nip mode is antiphase: x1 − x2
would cancel it) give a note naming both and the selection with x2 negated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..signal_checks import (MAX_NON_FINITE, RATE_TOLERANCE, constant_problem, load_unit_problem, loss_problem,
                             lost_and_holes, non_finite_problem, phase_correlation, phase_problem, rate_problem,
                             speed_unit_problem, stamp_counts, stamp_problems, value_problems)
from ..signals import (DERIVATIVE_OF_UNIT, UNIT_SCALE, FieldPath, SignalError, has_stamp, stamp_ns)
from .errors import BagError
from .fields import collect, varying_fields
from .reader import BagReader
from .schema import Decoder
from .topics import OP_TYPE

__all__ = ["ROLE_UNITS", "TIME_CHOICES", "OPERATING_ROLES", "constant_refusal",
           "FieldRef", "Selection", "Channel", "PlantSignals", "load_selection", "read_channel"]

#: Units allowed per role (factors in nip_twin.signals.UNIT_SCALE).
DISPLACEMENT_UNITS = ("m", "mm", "um", "µm", "m/s", "mm/s", "m/s^2", "g")
ROLE_UNITS = {"signal": DISPLACEMENT_UNITS + ("N", "kN"), "x1": DISPLACEMENT_UNITS, "x2": DISPLACEMENT_UNITS,
              "force": ("N", "kN"), "speed": ("m/s", "m/min"), "load": ("N", "kN")}
TIME_CHOICES = ("auto", "header", "log")
# MAX_NON_FINITE, RATE_TOLERANCE: the live monitor's, from nip_twin.signal_checks (one set).


@dataclass(frozen=True)
class FieldRef:
    """``TOPIC:FIELD`` (``TOPIC:-FIELD``: the field negated)."""

    topic: str
    field: str
    sign: float = 1.0

    @classmethod
    def parse(cls, text: str, role: str = "signal") -> "FieldRef":
        topic, sep, path = str(text).partition(":")
        sign = 1.0
        if path.startswith("-"):
            sign, path = -1.0, path[1:]
        if not (sep and topic and path):
            raise SignalError(f"{role} selection {text!r} is not allowed: TOPIC:FIELD (TOPIC:-FIELD "
                              "negates), e.g. '/plant/nip/force:wrench.force.z'")
        FieldPath(path)
        return cls(topic, path, sign)

    def __str__(self) -> str:
        return f"{self.topic}:{'-' if self.sign < 0 else ''}{self.field}"


@dataclass(frozen=True)
class Selection:
    """What to read from a plant recording (module docstring). ``signal`` is a force when
    ``unit`` is a force unit, else roll 1's displacement (or derivative); ``sign`` multiplies
    ``signal``/``x1``/``x2``, ``force_sign`` the force; ``sample_rate_Hz``: the configured
    rate the measured one is checked against (None: not checked)."""

    signal: Optional[str] = None
    x1: Optional[str] = None
    x2: Optional[str] = None
    force: Optional[str] = None
    unit: Optional[str] = None
    sign: float = 1.0
    force_unit: str = "N"
    force_sign: float = 1.0
    speed: Optional[str] = None
    speed_unit: str = "m/s"
    load: Optional[str] = None
    load_unit: str = "N"
    time: str = "auto"
    sample_rate_Hz: Optional[float] = None

    def __post_init__(self) -> None:
        if self.signal and (self.x1 or self.x2):
            raise SignalError("--signal and --x1/--x2 both given: --signal is roll 1's displacement "
                              "(or a force); give either")
        if self.x2 and not self.x1:
            raise SignalError("--x2 needs --x1 (the analysed signal is x1 - x2)")
        for role, unit in (("signal", self.unit), ("force", self.force_unit), ("speed", self.speed_unit),
                           ("load", self.load_unit)):
            if unit is not None and unit not in ROLE_UNITS[role]:
                raise SignalError(f"unit {unit!r} is not allowed for {role}: one of {', '.join(ROLE_UNITS[role])}")
        if (self.x1 or self.x2) and self.unit in ("N", "kN"):
            raise SignalError(f"unit {self.unit!r} is a force unit, but --x1/--x2 are the rolls' displacements "
                              f"(or their velocities or accelerations): one of {', '.join(DISPLACEMENT_UNITS)}; "
                              "a force is selected with --force (or --signal with --unit N or kN)")
        if self.time not in TIME_CHOICES:
            raise SignalError(f"time {self.time!r} is not allowed: one of {', '.join(TIME_CHOICES)}")
        for s in (self.sign, self.force_sign):
            if s not in (1.0, -1.0):
                raise SignalError(f"sign {s!r} is not allowed: +1 or -1")
        for role in ("signal", "x1", "x2", "force", "speed", "load"):
            if getattr(self, role):
                FieldRef.parse(getattr(self, role), role)

    def given(self) -> bool:
        """Any measured channel chosen (else: the automatic choice by type)."""
        return bool(self.signal or self.x1 or self.force)

    def signal_is_force(self, msgtype: str = "") -> bool:
        """``signal`` is a force: its unit is N or kN, or (no unit given) its field or type
        says force (``wrench.force.z``, ``geometry_msgs/msg/WrenchStamped``)."""
        if not self.signal:
            return False
        if self.unit is not None:
            return self.unit in ("N", "kN")
        ref = FieldRef.parse(self.signal)
        return "force" in ref.field.lower() or "wrench" in msgtype.lower()


@dataclass
class Channel:
    """One read channel: raw stamps [ns], SI values, and how they were read."""

    role: str
    ref: FieldRef
    msgtype: str
    unit: str
    time_source: str            # 'header stamp' or 'log time'
    t_ns: np.ndarray
    value: np.ndarray           # SI (sign and unit applied)

    @property
    def rate_Hz(self) -> float:
        d = np.diff(self.t_ns)
        d = d[d > 0]
        return float(1e9 / np.median(d)) if d.size else math.nan

    def describe(self) -> str:
        return (f"{self.role} from {self.ref} ({self.msgtype}, {self.unit}), {self.t_ns.size} messages, "
                f"{self.time_source}s, {self.rate_Hz:.6g} Hz")


@dataclass
class PlantSignals:
    """The arrays the replay needs from a plant recording (SI; t from ``origin_ns`` [s]).

    ``signal``: ``x1_minus_x2``, ``x1`` or ``force``; ``derivative``: 0 (displacement / force),
    1 (velocity), 2 (acceleration) of it; ``x1``/``x2``: the displacements on ``t_s`` where
    both are displacements (for the twin's start and residuals), else None; ``force_t_s``,
    ``force``: the force channel (None without); ``op_changes``: ``(t_s, {ROS name: value})``
    operating-point changes in stamp order; ``chosen``: sentences saying what was read;
    ``accel1``/``accel2``: both bearing accelerations [m/s²] on ``t_s`` (paired by stamp, one
    topic or two) where x1 and x2 are accelerations, else None (the twin's history and
    state integrated from them, :func:`nip_twin.history.history_from_record`)."""

    path: str
    signal: str
    derivative: int
    t_s: np.ndarray
    value: np.ndarray
    x1: Optional[np.ndarray]
    x2: Optional[np.ndarray]
    force_t_s: Optional[np.ndarray]
    force: Optional[np.ndarray]
    op_changes: list
    op_source: str
    sample_rate_Hz: float
    origin_ns: int
    channels: list
    chosen: list
    notes: list = field(default_factory=list)
    accel1: Optional[np.ndarray] = None
    accel2: Optional[np.ndarray] = None


def _fail(path, ref: FieldRef, problem: str) -> BagError:
    return BagError(path, f"topic {ref.topic!r} field {ref.field!r}: {problem}")


def read_channel(reader: BagReader, decoder: Decoder, path, ref: FieldRef, role: str, unit: str,
                 sign: float = 1.0, time: str = "auto", messages: Optional[list] = None) -> Channel:
    """Read one field of one topic as SI values with stamps (module docstring for the checks
    done here: topic, field, time source; :func:`check_channel` for the values).
    ``messages``: the topic's raw messages (:func:`collect`), else read from ``reader``."""
    if messages is None:
        messages = collect(reader, [ref.topic])[ref.topic]
    chans = reader.channels
    if ref.topic not in chans:
        raise BagError(path, f"has no topic {ref.topic!r} for {role}; its topics: "
                       + ", ".join(f"{k} ({v.msgtype})" for k, v in sorted(chans.items())))
    ch = decoder.check(ref.topic)
    fp = FieldPath(ref.field)
    ts, vs, source = [], [], None
    get = fp._get
    for m in messages:
        msg = decoder.decode(m)
        if source is None:
            try:
                fp.number(msg)
            except SignalError as exc:
                raise BagError(path, f"topic {ref.topic!r} ({ch.msgtype}) for {role}: {exc}") from None
            if time == "header" and not has_stamp(msg):
                raise _fail(path, ref, f"{ch.msgtype} has no (non-zero) header.stamp: use --time log or auto")
            source = "header stamp" if time == "header" or (time == "auto" and has_stamp(msg)) else "log time"
        try:
            vs.append(get(msg))
        except (AttributeError, IndexError, TypeError) as exc:
            raise _fail(path, ref, f"missing in the message at log time {m.log_time_ns} ns ({exc})") from None
        ts.append(stamp_ns(msg.header.stamp) if source == "header stamp" else m.log_time_ns)
    if source is None:
        raise _fail(path, ref, f"the topic has no messages ({role})")
    k = sign * ref.sign * UNIT_SCALE[unit][0]
    return Channel(role, ref, ch.msgtype, unit, source, np.asarray(ts, dtype=np.int64),
                   np.asarray(vs, dtype=float) * k)


#: Roles read as operating-point values (checked against the parameters' ranges), not as a
#: vibration signal (checked for constancy, rate and magnitude).
OPERATING_ROLES = ("speed", "load")


def constant_refusal(name: str, n: int, value: float, si: str, topic: str, varying) -> str:
    """Why a constant signal of ``n`` samples (all ``value`` [SI, dimension ``si``]) read from
    ``name`` is refused: the live monitor's text (:func:`nip_twin.signal_checks.constant_problem`)
    and the fields of ``topic`` that vary (``varying``: their paths), for every offline reader
    (:func:`check_channel`, the choice by type of :func:`nip_twin.bags.load_recording`)."""
    return (constant_problem(name, n, value, si) + f": not a vibration signal; fields of {topic!r} that vary: "
            + (", ".join(varying) if varying else "none"))


def check_channel(path, c: Channel, sample_rate_Hz: Optional[float] = None, varying=lambda: [],
                  has_load: bool = False) -> list[str]:
    """The checks of the module docstring on one channel (by its role: a nip signal, or a
    speed or load, :data:`OPERATING_ROLES`); returns notes (values dropped), raises
    BagError for the rest. ``varying()``: the fields that vary, for the message;
    ``has_load``: a load channel is selected (a force's mean is then compared with it by the
    replay; without one it must be plausible as a nip's load itself)."""
    notes = []
    ref, n = c.ref, c.value.size
    name = f"topic {ref.topic!r} field {ref.field!r}"
    t_s = (c.t_ns - c.t_ns[0]) * 1e-9 if n else c.t_ns * 1e-9
    bad = ~np.isfinite(c.value)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        problem = non_finite_problem(name, int(bad.sum()), n)
        if problem:
            raise BagError(path, f"{problem} (first: message {i}, {c.value[i]}): not analysed")
        notes.append(f"{name}: {int(bad.sum())} non-finite values (NaN/inf) of {n} (first: message {i}, "
                     f"{c.value[i]}), at most {MAX_NON_FINITE:.0%}: dropped")
    dup, ooo = stamp_counts(t_s)
    if dup or ooo:
        d = np.diff(c.t_ns)
        i = int(np.flatnonzero(d <= 0)[0]) + 1
        hint = " (--time log uses the recording's log times)" if c.time_source == "header stamp" else ""
        raise BagError(path, "; ".join(stamp_problems(name, dup, ooo)) + f" ({c.time_source}s; first: message "
                       f"{i} at {c.t_ns[i]} ns after {c.t_ns[i - 1]} ns){hint}")
    # the stamps' rate from all stamps (non-finite values included, as live)
    if sample_rate_Hz is not None and c.role not in OPERATING_ROLES and n >= 2:
        got, span = n - 1, float(t_s[-1])
        lost, holes = lost_and_holes(np.diff(t_s), sample_rate_Hz)
        problem = rate_problem(name, got, lost, holes, span, sample_rate_Hz)
        if problem:
            raise BagError(path, f"{problem} ({c.time_source}s, tolerance {RATE_TOLERANCE:.0%})")
        loss = loss_problem(name, got, lost, holes, span, sample_rate_Hz)
        if loss:
            notes.append(loss)
    if bad.any():
        c.t_ns, c.value = c.t_ns[~bad], c.value[~bad]
        n = c.value.size
    if c.role == "speed":
        problem = speed_unit_problem(name, float(np.mean(c.value)), c.unit)
    elif c.role == "load":
        problem = load_unit_problem(name, float(np.mean(c.value)), c.unit)
    else:
        si, mean = UNIT_SCALE[c.unit][1], float(np.mean(c.value))
        if np.ptp(c.value) == 0:
            raise BagError(path, constant_refusal(name, n, float(c.value[0]), si, ref.topic, varying()))
        # a force whose load channel is selected: its mean is compared with it by the replay
        texts = value_problems(name, float(np.ptp(c.value)), mean, c.unit, force_mean=not has_load)
        problem = texts[0] if texts else ""
    if problem:
        raise BagError(path, problem)
    return notes


def _pair(a: Channel, b: Channel):
    """Indices (ia, ib) of the samples of b nearest to those of a within half a period."""
    j = np.clip(np.searchsorted(b.t_ns, a.t_ns), 1, b.t_ns.size - 1) if b.t_ns.size > 1 else np.zeros(a.t_ns.size, int)
    if b.t_ns.size > 1:
        left = np.abs(a.t_ns - b.t_ns[j - 1]) <= np.abs(b.t_ns[j] - a.t_ns)
        j = np.where(left, j - 1, j)
    tol = 0.5e9 / a.rate_Hz
    ok = np.abs(b.t_ns[j] - a.t_ns) <= tol
    return np.flatnonzero(ok), j[ok]


def _op_changes(chs: list[Channel], origin: int) -> list:
    """(t_s, {name: value}) at each change of the speed / load values (relative > 1e-6)."""
    events = []
    for c in chs:
        name, k = ("speed_mpm", 60.0) if c.role == "speed" else ("nominal_force_N", 1.0)
        last = None
        for t, v in zip(c.t_ns, c.value):
            if last is None or abs(v - last) > 1e-6 * abs(last):
                events.append((int(t), name, float(v * k)))
                last = v
    out, seen = [], set()
    for t, name, v in sorted(events):
        # a quantity's first value holds from the start (nothing earlier is known)
        ts = 0.0 if name not in seen else max(0.0, (t - origin) * 1e-9)
        seen.add(name)
        if out and abs(out[-1][0] - ts) < 1e-9:
            out[-1][1][name] = v
        else:
            out.append((ts, {name: v}))
    return out


def load_selection(path, sel: Selection) -> PlantSignals:
    """Read the channels of ``sel`` from the recording at ``path`` (module docstring)."""
    if not sel.given():
        raise SignalError("no signal selected: give --signal, --x1 (and --x2) or --force")
    reader = BagReader(path)
    refs = {r: FieldRef.parse(getattr(sel, r), r) for r in ("signal", "x1", "x2", "force", "speed", "load")
            if getattr(sel, r)}
    raw = collect(reader, {r.topic for r in refs.values()}, (OP_TYPE,))
    dec = Decoder(path, reader.channels)
    notes = list(dict.fromkeys(reader.problems))
    sig_ch = reader.channels.get(refs["signal"].topic) if sel.signal else None
    is_force = sel.signal_is_force(sig_ch.msgtype if sig_ch else "")
    if is_force and sel.force:
        raise SignalError(f"--signal {sel.signal} is a force and --force is given: give one")
    disp_unit = sel.unit or ("N" if is_force else "m")
    if sel.signal and sel.unit is None:
        notes.append(f"--signal {sel.signal}: no --unit given, read as {'a force' if is_force else 'x1'} in "
                     f"{disp_unit} (from its {'field/type' if is_force else 'default'})")

    def read(role, text, unit, sign):
        ref = FieldRef.parse(text, role)
        c = read_channel(reader, dec, path, ref, role, unit, sign, sel.time, raw[ref.topic])
        rate = None if role in OPERATING_ROLES else sel.sample_rate_Hz
        notes.extend(check_channel(path, c, rate, lambda: varying_fields(reader, dec, ref.topic),
                                   has_load=bool(sel.load)))
        return c

    force = None
    if is_force:
        force = read("force", sel.signal, disp_unit, sel.sign)
    elif sel.force:
        force = read("force", sel.force, sel.force_unit, sel.force_sign)
    x1 = read("x1", sel.signal or sel.x1, disp_unit, sel.sign) if (sel.signal and not is_force) \
        or sel.x1 else None
    x2 = read("x2", sel.x2, disp_unit, sel.sign) if sel.x2 else None
    derivative = DERIVATIVE_OF_UNIT.get(UNIT_SCALE[disp_unit][1], 0) if x1 is not None else 0
    chosen = [c.describe() for c in (x1, x2, force) if c is not None]
    xa = xb = None
    if x1 is not None and x2 is not None:
        if x1.ref.topic == x2.ref.topic and np.array_equal(x1.t_ns, x2.t_ns):
            ia = ib = np.arange(x1.t_ns.size)
        else:
            ia, ib = _pair(x1, x2)
            miss = x1.t_ns.size - ia.size
            if ia.size < 10:
                raise BagError(path, f"x1 ({x1.ref}) and x2 ({x2.ref}) have {ia.size} samples with matching "
                               "stamps (within half a sample period): too few for x1 - x2")
            if miss:
                notes.append(f"x1 - x2: {miss} samples of {x1.ref} have no sample of {x2.ref} within half "
                             "a period: left out")
        t_ns, xa, xb = x1.t_ns[ia], x1.value[ia], x2.value[ib]
        value, signal = xa - xb, "x1_minus_x2"
        in_phase = phase_problem(str(x1.ref), str(x2.ref), phase_correlation(t_ns * 1e-9, xa, t_ns * 1e-9, xb))
        if in_phase:
            notes.append(in_phase)
        chosen.append("analysed: x1 - x2" + ("" if x1.ref.topic == x2.ref.topic else
                                            " (samples paired by nearest stamp)"))
    elif x1 is not None:
        t_ns, value, signal = x1.t_ns, x1.value, "x1"
        chosen.append("analysed: x1")
    else:
        t_ns, value, signal = force.t_ns, force.value, "force"
        chosen.append("analysed: the force")
    if derivative:
        chosen.append(f"the {('velocity', 'acceleration')[derivative - 1]} ({disp_unit}) is analysed; its "
                      f"amplitude is turned into a displacement with the measured frequency and growth rate "
                      f"(A_x = A / |λ|^{derivative})")
        accel = (xa, xb) if derivative == 2 and xa is not None else (None, None)
        xa = xb = None
    else:
        accel = (None, None)
    if t_ns.size < 10:
        raise BagError(path, f"only {t_ns.size} samples of the analysed signal: too few")
    origin = int(t_ns[0])
    ops = [read(r, getattr(sel, r), getattr(sel, f"{r}_unit"), 1.0) for r in ("speed", "load")
           if getattr(sel, r)]
    if ops:
        changes, op_source = _op_changes(ops, origin), "; ".join(c.describe() for c in ops)
    else:
        changes, op_source = _op_topic(reader, dec, path, sel.time, origin, raw), ""
        op_topics = [k for k, v in reader.channels.items() if v.msgtype == OP_TYPE]
        if changes:
            op_source = f"{op_topics[0]} ({OP_TYPE}, {len(changes)} message(s))"
    chosen.append(f"operating point: {op_source or 'none recorded (the given parameters)'}")
    fs = 1e9 / float(np.median(np.diff(t_ns)))
    return PlantSignals(str(path), signal, derivative, (t_ns - origin) * 1e-9, value,
                        None if xa is None else xa, None if xb is None else xb,
                        None if force is None else (force.t_ns - origin) * 1e-9,
                        None if force is None else force.value, changes, op_source, fs, origin,
                        [c for c in (x1, x2, force, *ops) if c is not None], chosen, notes, *accel)


def _op_topic(reader, dec, path, time, origin, raw) -> list:
    """Changes from the recording's OperatingPoint topic (by type; one topic only)."""
    topics = sorted(k for k, v in reader.channels.items() if v.msgtype == OP_TYPE)
    if not topics:
        return []
    if len(topics) > 1:
        raise BagError(path, f"holds {len(topics)} {OP_TYPE} topics ({', '.join(topics)}): give the "
                       "speed with --speed")
    dec.check(topics[0])
    out = []
    for m in raw[topics[0]]:
        msg = dec.decode(m)
        t = stamp_ns(msg.header.stamp) if time != "log" and has_stamp(msg) else m.log_time_ns
        c = {"speed_mpm": float(msg.speed) * 60.0, "thickness_mm": float(msg.thickness) * 1e3}
        if msg.held in ("load", "penetration"):
            c["hold"] = msg.held
        out.append(((t - origin) * 1e-9, c))
    return sorted(out, key=lambda e: e[0])
