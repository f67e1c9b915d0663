"""Signals: from one message to one sample ``(t, value, contact_lost)`` in SI units.

The one place that knows which field of a message is the measured signal, in which unit,
with which time stamp, and when a sample means the contact is lost. No ROS import: it works
on any object with attributes — rclpy messages, rosbags-decoded messages (dataclasses,
numpy arrays for sequences), ``types.SimpleNamespace``.

Signal kinds (:data:`SIGNALS`) and their SI units (:data:`SIGNAL_UNITS`):

=================  ====  ==========================================  =============================
signal             unit  what                                        contact lost when
=================  ====  ==========================================  =============================
``x1``             m     displacement of roll 1                      never (x1 alone cannot tell)
``x1_minus_x2``    m     relative displacement x1 − x2               x1 − x2 ≤ −δ0 (δ = δ0 + x1 − x2 ≤ 0)
``force``          N     contact force                               force ≤ 0 (a contact cannot pull)
=================  ====  ==========================================  =============================

A message's own contact flag (``NipState.contact_lost``) replaces the rule where it exists
(``SignalSpec.lost_field``).

Pieces:

* :class:`FieldPath` — a dotted field path with optional ``[i]`` indices
  (``wrench.force.x``, ``x[3]``, ``points[0].x``), compiled once; a path that does not fit
  the message raises :class:`SignalError` listing the numeric fields it does have
  (:func:`numeric_fields`);
* :data:`UNIT_SCALE` / :func:`unit_scale` — factors to SI (N, kN; m, mm, um; m/s, mm/s,
  m/min; m/s^2, g). A displacement signal may be measured by its velocity or acceleration
  (an accelerometer on a bearing housing): :func:`derivative_of` says which, and
  :func:`displacement_amplitude` turns the estimated amplitude back into a displacement with
  the tracked frequency and growth rate;
* :func:`stamp_ns` / :func:`stamp_s` — ``builtin_interfaces/Time`` (``sec``, ``nanosec``) to
  integer ns (exact) and to float s (resolves ~0.2 µs at epoch times); :func:`time_ns` — a
  message's time by a time source (below), :func:`has_stamp`;
* :func:`contact_lost` — the rule of each signal (table above);
* :class:`SignalSpec` — what to read: signal kind, field path (and a path to subtract:
  ``x1`` minus ``x2`` of one message), unit, sign (±1), time source, topic;
  :func:`input_spec` gives the monitor's standard inputs (:data:`STANDARD_INPUTS`);
* :class:`SignalSelector` — a compiled spec: ``sample(msg)`` → ``(t [s], value [SI], lost)``,
  ``sample_ns(msg)`` → ``(t [ns], value, lost)``.

Time sources (``SignalSpec.time``): ``header`` — ``msg.header.stamp`` (default);
``receive`` — the receive time the caller passes (``receive_ns``: the node clock at the
callback, or a recording's log time); ``auto`` — ``header.stamp`` when the message has a
header with a non-zero stamp, else the receive time.

A node (one selector, called per sample; the path is compiled once, the first message is
checked in full)::

    sel = SignalSelector(input_spec("force", "force"))
    def on_msg(msg):
        core.add_sample(*sel.sample(msg))

A loader of recorded messages (rosbags-decoded; log time where a stamp is missing)::

    sel = SignalSelector(SignalSpec("force", "wrench.force.z", unit="kN", sign=-1.0,
                                    time="auto", topic="/plant/nip/force"))
    for raw in reader.iter_messages([sel.spec.topic]):
        t_ns, force_N, lost = sel.sample_ns(decode(raw), receive_ns=raw.log_time_ns)

or from a user's text: ``SignalSpec.parse("/plant/nip/force:wrench.force.z", "force", unit="kN")``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import operator
import re
from dataclasses import dataclass
from typing import NamedTuple, Optional

__all__ = ["SIGNALS", "SIGNAL_UNITS", "SIGNAL_TEXT", "UNIT_SCALE", "G0", "TIME_SOURCES", "STANDARD_INPUTS",
           "derivative_of", "displacement_amplitude",
           "SignalError", "FieldPath", "numeric_fields", "unit_scale", "stamp_ns", "stamp_s", "has_stamp", "time_ns",
           "contact_lost", "SignalSpec", "InputKind", "input_spec", "SignalSelector"]

#: Measured quantities the monitor understands, and their SI units.
SIGNALS = ("x1", "x1_minus_x2", "force")
SIGNAL_UNITS = {"x1": "m", "x1_minus_x2": "m", "force": "N"}
SIGNAL_TEXT = {"x1": "x1", "x1_minus_x2": "x1 - x2", "force": "contact force"}

#: Standard gravity [m/s²]: an accelerometer's "g".
G0 = 9.80665
#: unit -> (factor to SI, SI unit).
UNIT_SCALE = {"N": (1.0, "N"), "kN": (1.0e3, "N"),
              "m": (1.0, "m"), "mm": (1.0e-3, "m"), "um": (1.0e-6, "m"), "µm": (1.0e-6, "m"),
              "m/s": (1.0, "m/s"), "mm/s": (1.0e-3, "m/s"), "m/min": (1.0 / 60.0, "m/s"),
              "m/s^2": (1.0, "m/s^2"), "g": (G0, "m/s^2")}
#: Time derivative of the displacement a unit measures (a velocity or an accelerometer on
#: a roll's bearing housing measures x' or x'' of that roll).
DERIVATIVE_OF_UNIT = {"m": 0, "m/s": 1, "m/s^2": 2}
TIME_SOURCES = ("header", "receive", "auto")


class SignalError(ValueError):
    """A signal selection that does not fit (bad path, unit, message)."""


def unit_scale(unit: str, signal: Optional[str] = None) -> float:
    """Factor that turns a value in ``unit`` into SI; with ``signal``, the unit must be one of
    that signal's (``mm`` for a displacement, not for a force)."""
    if unit not in UNIT_SCALE:
        raise SignalError(f"unit {unit!r} is not allowed: one of {', '.join(UNIT_SCALE)}")
    factor, si = UNIT_SCALE[unit]
    if signal is not None and si not in _SI_OF_SIGNAL[signal]:
        fits = [u for u, (_, s) in UNIT_SCALE.items() if s in _SI_OF_SIGNAL[signal]]
        raise SignalError(f"unit {unit!r} does not fit signal {signal!r} [{SIGNAL_UNITS[signal]}]: "
                          f"one of {', '.join(fits)}")
    return factor


#: SI units a signal may be measured in: a displacement also by its velocity or acceleration.
_SI_OF_SIGNAL = {"x1": ("m", "m/s", "m/s^2"), "x1_minus_x2": ("m", "m/s", "m/s^2"), "force": ("N",)}


def derivative_of(unit: str) -> int:
    """How many times the displacement is differentiated in what ``unit`` measures: 0 (m,
    mm, µm; or a force), 1 (m/s, mm/s), 2 (m/s², g)."""
    if unit not in UNIT_SCALE:
        raise SignalError(f"unit {unit!r} is not allowed: one of {', '.join(UNIT_SCALE)}")
    return DERIVATIVE_OF_UNIT.get(UNIT_SCALE[unit][1], 0)


def displacement_amplitude(amplitude: float, frequency_Hz: float, growth_rate_per_s: float,
                           derivative: int) -> float:
    """Amplitude of x from the amplitude of its ``derivative``-th time derivative.

    For x = A e^(σt) cos(ωt + φ), x^(n) = A |λ|^n e^(σt) cos(ωt + φ + n arg λ) with
    λ = σ + iω: the n-th derivative's amplitude is A |λ|^n, so A = amplitude / |λ|^n, with
    the tracked frequency ω = 2π f and growth rate σ (NaN where the frequency is not known).
    Frequency and growth rate are the same for x and its derivatives."""
    if derivative == 0:
        return amplitude
    lam2 = growth_rate_per_s ** 2 + (2.0 * math.pi * frequency_Hz) ** 2
    if not (math.isfinite(lam2) and lam2 > 0):
        return math.nan
    return amplitude / lam2 ** (0.5 * derivative)


def stamp_ns(stamp) -> int:
    """``builtin_interfaces/Time`` in integer ns (exact)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_s(stamp) -> float:
    """``builtin_interfaces/Time`` in s (float: ~0.2 µs resolution at epoch times)."""
    return stamp.sec + stamp.nanosec * 1e-9


def has_stamp(msg) -> bool:
    """The message has a ``header.stamp`` that is not zero (what time source ``auto`` uses)."""
    h = getattr(msg, "header", None)
    s = getattr(h, "stamp", None)
    return s is not None and bool(s.sec or s.nanosec)


def time_ns(msg, time: str, receive_ns: Optional[int] = None) -> int:
    """The time [ns] of ``msg`` by time source ``time`` (:data:`TIME_SOURCES`): its
    ``header.stamp``, the ``receive_ns`` given (a node's receive time, a recording's log
    time), or (``auto``) the stamp where it is non-zero, else ``receive_ns``."""
    if time == "header":
        return stamp_ns(msg.header.stamp)
    if time == "auto" and has_stamp(msg):
        return stamp_ns(msg.header.stamp)
    if receive_ns is None:
        raise SignalError(f"a {_type_name(msg)} message without a header stamp needs the receive "
                          "time (receive_ns)")
    return int(receive_ns)


def contact_lost(signal: str, value: float, penetration_m: Optional[float] = None) -> bool:
    """The contact-lost rule of ``signal`` for one SI value (or elementwise for an array of
    them): force ≤ 0; x1 − x2 ≤ −δ0 (``penetration_m`` = δ0; unknown δ0: not lost); x1: never."""
    if signal == "force":
        return value <= 0.0
    if signal == "x1_minus_x2":
        return penetration_m is not None and value <= -penetration_m
    return False


# ============================================================================ field paths
_PATH = re.compile(r"[A-Za-z_]\w*(\[-?\d+\])*(\.[A-Za-z_]\w*(\[-?\d+\])*)*")
_STEP = re.compile(r"([A-Za-z_]\w*)|\[(-?\d+)\]")


def _type_name(msg) -> str:
    t = getattr(msg, "__msgtype__", None)          # rosbags-decoded messages
    if t:
        return t
    cls = type(msg)
    if hasattr(cls, "get_fields_and_field_types"):  # rclpy messages: pkg.msg._module.Name
        return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
    return cls.__name__


def _fields(obj):
    cls = type(obj)
    if hasattr(cls, "get_fields_and_field_types"):
        return list(cls.get_fields_and_field_types())
    if dataclasses.is_dataclass(obj):
        return [f.name for f in dataclasses.fields(obj)]
    return [k for k in getattr(obj, "__dict__", {}) if not k.startswith("_")]


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def numeric_fields(msg, prefix: str = "", depth: int = 8) -> list[str]:
    """Paths of the numeric fields of ``msg`` in declaration order (a numeric sequence as
    ``name[0..n-1]``; a sequence of messages through its first element)."""
    out = []
    for name in _fields(msg):
        v, path = getattr(msg, name, None), prefix + name
        if _is_number(v):
            out.append(path)
        elif isinstance(v, (str, bytes, bool)) or v is None:
            continue
        elif hasattr(v, "__len__") and hasattr(v, "__getitem__"):
            if len(v) and _is_number(v[0]):
                out.append(f"{path}[0..{len(v) - 1}]")
            elif len(v) and depth > 0 and _fields(v[0]):
                out += numeric_fields(v[0], f"{path}[0].", depth - 1)
        elif depth > 0:
            out += numeric_fields(v, path + ".", depth - 1)
    return out


class FieldPath:
    """A dotted field path with optional indices, compiled once: ``FieldPath("wrench.force.x")(msg)``.
    A path without indices is one ``operator.attrgetter`` (C)."""

    __slots__ = ("path", "_get")

    def __init__(self, path: str) -> None:
        if not isinstance(path, str) or not _PATH.fullmatch(path):
            raise SignalError(f"field path {path!r} is not allowed: names joined by '.', each "
                              "optionally indexed [i], e.g. 'wrench.force.x' or 'x[3]'")
        self.path = path
        if "[" not in path:
            self._get = operator.attrgetter(path)
        else:
            steps = [(name, None if idx is None else int(idx)) for name, idx in
                     ((m.group(1), m.group(2)) for m in _STEP.finditer(path))]

            def get(obj, steps=tuple(steps)):
                for name, idx in steps:
                    obj = getattr(obj, name) if name else obj[idx]
                return obj
            self._get = get

    def __call__(self, msg):
        return self._get(msg)

    def __repr__(self) -> str:
        return f"FieldPath({self.path!r})"

    def error(self, msg, what: str = "") -> SignalError:
        """The error for a path that does not fit ``msg``, listing its numeric fields."""
        fields = numeric_fields(msg)
        return SignalError(f"field path {self.path!r} {what or 'not found'} in a {_type_name(msg)} "
                           f"message; its numeric fields: {', '.join(fields) or '(none)'}")

    def number(self, msg) -> float:
        """The value at the path, checked to be a real number (else :class:`SignalError`)."""
        try:
            v = self._get(msg)
        except (AttributeError, IndexError, TypeError, KeyError) as exc:
            raise self.error(msg) from exc
        if not _is_number(v):
            raise self.error(msg, f"is {type(v).__name__} {v!r}, not a number,")
        return v


# ============================================================================ specs
@dataclass(frozen=True)
class SignalSpec:
    """What to read from a message: ``signal`` (one of :data:`SIGNALS`) is ``sign`` ·
    scale(``unit``) · (``field`` − ``minus``) [SI]; ``unit`` None: the signal's SI unit;
    ``time``: one of :data:`TIME_SOURCES`; ``lost_field``: a boolean field that says the
    contact is lost (instead of the signal's rule); ``topic``: where the messages come from
    (informative here: a node subscribes, a loader filters by it)."""

    signal: str
    field: str
    minus: Optional[str] = None
    unit: Optional[str] = None
    sign: float = 1.0
    time: str = "header"
    lost_field: Optional[str] = None
    topic: str = ""

    def __post_init__(self) -> None:
        if self.signal not in SIGNALS:
            raise SignalError(f"signal {self.signal!r} is not allowed: one of {', '.join(SIGNALS)}")
        if self.sign not in (1.0, -1.0):
            raise SignalError(f"sign {self.sign!r} is not allowed: +1 or -1")
        if self.time not in TIME_SOURCES:
            raise SignalError(f"time source {self.time!r} is not allowed: one of {', '.join(TIME_SOURCES)}")
        unit_scale(self.unit or SIGNAL_UNITS[self.signal], self.signal)
        for p in (self.field, self.minus, self.lost_field):
            if p is not None:
                FieldPath(p)

    @property
    def scale(self) -> float:
        """sign × unit factor: SI value = scale · (field − minus)."""
        return self.sign * unit_scale(self.unit or SIGNAL_UNITS[self.signal], self.signal)

    @classmethod
    def parse(cls, text: str, signal: str, **kw) -> "SignalSpec":
        """``"TOPIC:FIELD.PATH"`` (e.g. ``/plant/nip/force:wrench.force.z``) as a spec;
        ``kw``: the other fields (unit, sign, time, ...)."""
        topic, sep, field = str(text).partition(":")
        if not (sep and topic and field):
            raise SignalError(f"signal selection {text!r} is not allowed: TOPIC:FIELD, e.g. "
                              "'/plant/nip/force:wrench.force.z'")
        return cls(signal, field, topic=topic, **kw)


class InputKind(NamedTuple):
    """A standard input: message type, default topic, field paths per signal
    (signal -> (field, minus)), the message's contact flag (or None: the rule)."""

    msgtype: str
    topic: str
    fields: dict
    lost_field: Optional[str]


#: The monitor's inputs (``input`` parameter) and how each signal is read from them.
STANDARD_INPUTS = {
    "state": InputKind("nip_twin_msgs/msg/NipState", "state",
                       {"x1": ("x1", None), "x1_minus_x2": ("x1", "x2")}, "contact_lost"),
    "displacement": InputKind("geometry_msgs/msg/PointStamped", "displacement",
                              {"x1": ("point.x", None), "x1_minus_x2": ("point.x", None)}, None),
    "force": InputKind("geometry_msgs/msg/WrenchStamped", "contact_force",
                       {"force": ("wrench.force.x", None)}, None),
}


def input_spec(kind: str, signal: str, topic: str = "") -> SignalSpec:
    """The spec of standard input ``kind`` (:data:`STANDARD_INPUTS`) for ``signal``;
    ``topic`` empty: the input's default topic."""
    if kind not in STANDARD_INPUTS:
        raise SignalError(f"input {kind!r} is not allowed: one of {', '.join(STANDARD_INPUTS)}")
    k = STANDARD_INPUTS[kind]
    if signal not in k.fields:
        raise SignalError(f"signal {signal!r} is not allowed with input {kind!r}: one of {', '.join(k.fields)}")
    field, minus = k.fields[signal]
    return SignalSpec(signal, field, minus, lost_field=k.lost_field, topic=topic or k.topic)


# ============================================================================ selector
_LOST_FIELD, _LOST_FORCE, _LOST_DELTA, _LOST_NEVER = range(4)


class SignalSelector:
    """A compiled :class:`SignalSpec`. The first message is checked in full (paths, numbers,
    stamp): a selection that does not fit raises :class:`SignalError` naming the path and
    listing the message's numeric fields; later messages take the compiled path only.

    ``needs_penetration``: the contact-lost rule needs δ0 (pass ``penetration_m``)."""

    def __init__(self, spec: SignalSpec) -> None:
        self.spec = spec
        self._paths = [FieldPath(p) for p in (spec.field, spec.minus) if p is not None]
        get = self._paths[0]._get
        k = spec.scale
        if spec.minus is None:
            self._value = get if k == 1.0 else (lambda m: get(m) * k)
        else:
            get2 = self._paths[1]._get
            self._value = (lambda m: get(m) - get2(m)) if k == 1.0 else (lambda m: (get(m) - get2(m)) * k)
        self._lost_path = FieldPath(spec.lost_field) if spec.lost_field else None
        self._lost = (_LOST_FIELD if self._lost_path else _LOST_FORCE if spec.signal == "force"
                      else _LOST_DELTA if spec.signal == "x1_minus_x2" else _LOST_NEVER)
        self.needs_penetration = self._lost == _LOST_DELTA
        self._time = spec.time
        self._checked = False

    def check(self, msg, receive_ns: Optional[int] = None) -> None:
        """Raise :class:`SignalError` unless ``msg`` has every field of the spec (numbers; the
        contact flag) and the time source can stamp it."""
        self._check_fields(msg)
        if self._time == "header":
            try:
                stamp_ns(msg.header.stamp)
            except (AttributeError, TypeError, ValueError) as exc:
                raise SignalError(f"a {_type_name(msg)} message has no header.stamp: use time 'receive' "
                                  "or 'auto'") from exc
        elif self._time == "receive" and receive_ns is None:
            raise SignalError("time 'receive' needs the receive time (receive_ns)")
        self._checked = True

    def _check_fields(self, msg) -> None:
        for p in self._paths:
            p.number(msg)
        if self._lost_path is not None:
            try:
                self._lost_path(msg)
            except (AttributeError, IndexError, TypeError, KeyError) as exc:
                raise self._lost_path.error(msg) from exc

    def value(self, msg) -> float:
        """The SI value of ``msg``."""
        if not self._checked:
            self._check_fields(msg)
        return self._value(msg)

    def _lost_of(self, msg, v, penetration_m) -> bool:
        kind = self._lost
        if kind == _LOST_FIELD:
            return bool(self._lost_path._get(msg))
        if kind == _LOST_FORCE:
            return v <= 0.0
        if kind == _LOST_DELTA:
            return penetration_m is not None and v <= -penetration_m
        return False

    def _stamp_ns(self, msg, receive_ns) -> int:
        return time_ns(msg, self._time, receive_ns)

    def sample(self, msg, receive_ns: Optional[int] = None,
               penetration_m: Optional[float] = None) -> tuple[float, float, bool]:
        """``(t [s], value [SI], contact_lost)`` of ``msg``; ``receive_ns``: its receive/log
        time [ns] (time sources ``receive``/``auto``); ``penetration_m``: δ0 for the
        x1 − x2 rule (None: unknown, not lost)."""
        if not self._checked:
            self.check(msg, receive_ns)
        v = self._value(msg)
        if self._time == "header":
            s = msg.header.stamp
            t = s.sec + s.nanosec * 1e-9
        else:
            t = self._stamp_ns(msg, receive_ns) * 1e-9
        return t, v, self._lost_of(msg, v, penetration_m)

    def sample_ns(self, msg, receive_ns: Optional[int] = None,
                  penetration_m: Optional[float] = None) -> tuple[int, float, bool]:
        """As :meth:`sample` with the time in integer ns (exact: for recordings)."""
        if not self._checked:
            self.check(msg, receive_ns)
        v = self._value(msg)
        return self._stamp_ns(msg, receive_ns), v, self._lost_of(msg, v, penetration_m)
