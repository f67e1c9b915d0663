"""nip_twin/signals.py against its docstrings, beside tests/test_signals.py: the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing", group ``signals``).

Whole refusal messages (test_signals.py matches their start); the message introspection on
stand-ins of the three kinds the module docstring names (a class with rclpy's
``get_fields_and_field_types`` and its ``pkg.msg._module`` name, a rosbags dataclass with
``__msgtype__``, a SimpleNamespace); the field walk's depth and sequences; the time sources
``receive`` and ``auto`` on the first (checked) sample of each path; the amplitude of a
derivative |λ|ⁿ at low frequency and at λ = 0.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from types import SimpleNamespace as NS

import pytest

from nip_twin import signals as S
from nip_twin.signals import FieldPath, SignalError, SignalSelector, SignalSpec


def _raises(text, fn, *args, **kw):
    with pytest.raises(SignalError, match="^" + re.escape(text) + "$"):
        fn(*args, **kw)


def _wrench(fx, sec=3, nanosec=0):
    return NS(header=NS(stamp=NS(sec=sec, nanosec=nanosec)), wrench=NS(force=NS(x=fx, y=0.0, z=0.0)))


class WrenchStamped:
    """A stand-in of an rclpy message class (geometry_msgs.msg._wrench_stamped.WrenchStamped)."""

    __module__ = "geometry_msgs.msg._wrench_stamped"

    @classmethod
    def get_fields_and_field_types(cls):
        return {"wrench": "geometry_msgs/Wrench", "scale": "double", "_hidden": "double", "unset": "double"}

    def __init__(self):
        self.wrench = NS(force=NS(x=1.0))
        self.scale = 2.0
        self._hidden = 3.0
        self.extra = 4.0                     # not a declared field


@dataclass
class Point:
    x: float
    label: str = "p"
    __msgtype__ = "geometry_msgs/msg/Point"


@dataclass(slots=True)
class Slotted:
    x: float
    _y: float


def test_whole_refusal_messages():
    _raises("unit 'lbf' is not allowed: one of N, kN, m, mm, um, µm, m/s, mm/s, m/min, m/s^2, g",
            S.derivative_of, "lbf")
    _raises("unit 'lbf' is not allowed: one of N, kN, m, mm, um, µm, m/s, mm/s, m/min, m/s^2, g",
            S.unit_scale, "lbf")
    _raises("unit 'g' does not fit signal 'force' [N]: one of N, kN", S.unit_scale, "g", "force")
    _raises("a SimpleNamespace message without a header stamp needs the receive time (receive_ns)",
            S.time_ns, NS(x=1.0), "auto")
    _raises("field path 'a..b' is not allowed: names joined by '.', each optionally indexed [i], "
            "e.g. 'wrench.force.x' or 'x[3]'", FieldPath, "a..b")
    msg = NS(header=NS(frame_id="nip"), data=[1.0, 2.0], name="nip")
    _raises("field path 'y' not found in a SimpleNamespace message; its numeric fields: data[0..1]",
            FieldPath("y").number, msg)
    _raises("field path 'name' is str 'nip', not a number, in a SimpleNamespace message; its numeric "
            "fields: data[0..1]", FieldPath("name").number, msg)
    _raises("field path 'y' not found in a SimpleNamespace message; its numeric fields: (none)",
            FieldPath("y").number, NS(name="nip"))
    _raises("signal selection '/a' is not allowed: TOPIC:FIELD, e.g. '/plant/nip/force:wrench.force.z'",
            SignalSpec.parse, "/a", "force")
    _raises("signal 'force' is not allowed with input 'state': one of x1, x1_minus_x2",
            S.input_spec, "state", "force")
    _raises("sign 2.0 is not allowed: +1 or -1", SignalSpec, "force", "x", sign=2.0)
    sel = SignalSelector(SignalSpec("force", "wrench.force.x"))
    _raises("a SimpleNamespace message has no header.stamp: use time 'receive' or 'auto'",
            sel.sample, NS(wrench=NS(force=NS(x=1.0))))
    sel = SignalSelector(SignalSpec("force", "wrench.force.x", time="receive"))
    _raises("time 'receive' needs the receive time (receive_ns)", sel.sample, _wrench(1.0))
    sel = SignalSelector(SignalSpec("force", "wrench.force.x", lost_field="lost"))
    _raises("field path 'lost' not found in a SimpleNamespace message; its numeric fields: header.stamp.sec, "
            "header.stamp.nanosec, wrench.force.x, wrench.force.y, wrench.force.z", sel.sample, _wrench(1.0))


def test_spec_parse_splits_at_the_first_colon():
    spec = SignalSpec.parse("/plant/nip/force:wrench.force.z", "force", unit="kN")
    assert (spec.topic, spec.field, spec.unit) == ("/plant/nip/force", "wrench.force.z", "kN")
    # a ROS topic name has no ':': the field after the first one is refused
    with pytest.raises(SignalError, match=r"^field path 'b:c' is not allowed"):
        SignalSpec.parse("/a:b:c", "force")


def test_type_names_and_fields_of_the_three_message_kinds():
    msg = WrenchStamped()
    assert S._type_name(msg) == "geometry_msgs/msg/WrenchStamped"
    assert S._fields(msg) == ["wrench", "scale", "_hidden", "unset"]       # "unset": declared, not set
    assert S.numeric_fields(msg) == ["wrench.force.x", "scale", "_hidden"]
    assert S._type_name(Point(1.0)) == "geometry_msgs/msg/Point"
    assert S._fields(Point(1.0)) == ["x", "label"]
    assert S._fields(Slotted(1.0, 2.0)) == ["x", "_y"]                  # a dataclass's own fields
    assert S.numeric_fields(Slotted(1.0, 2.0)) == ["x", "_y"]
    ns = NS(a=1.0, _b=2.0, c="s")
    assert S._type_name(ns) == "SimpleNamespace" and S._fields(ns) == ["a", "c"]
    assert S._fields(3.0) == []
    _raises("field path 'y' not found in a geometry_msgs/msg/WrenchStamped message; its numeric fields: "
            "wrench.force.x, scale, _hidden", FieldPath("y").number, msg)


def _chain(levels):
    """levels nested objects, a number at each: v0, n.v1, n.n.v2, ..."""
    obj = NS(v=float(levels))
    for i in range(levels - 1, -1, -1):
        obj = NS(v=float(i), n=obj)
    return obj


def test_field_walk_depth_and_sequences():
    names = S.numeric_fields(_chain(12))
    assert names == ["v"] + ["n." * i + "v" for i in range(1, 9)]           # 8 levels below the message
    assert S.numeric_fields(_chain(12), depth=2) == ["v", "n.v", "n.n.v"]
    assert S.numeric_fields(_chain(12), depth=0) == ["v"]
    assert S.numeric_fields(_chain(12), prefix="m.", depth=1) == ["m.v", "m.n.v"]
    msg = NS(first=0.5, points=[NS(x=1.0, q=NS(w=2.0)), NS(x=3.0, q=NS(w=4.0))], data=(5.0, 6.0, 7.0),
             empty=[], words=["a"], flag=True, raw=b"xy", none=None, text="t", tags={1.0}, n=3)
    assert S.numeric_fields(msg) == ["first", "points[0].x", "points[0].q.w", "data[0..2]", "n"]
    assert S.numeric_fields(msg, depth=1) == ["first", "points[0].x", "data[0..2]", "n"]
    assert S.numeric_fields(msg, depth=0) == ["first", "data[0..2]", "n"]
    deep = NS(seq=[_chain(3)])
    assert S.numeric_fields(deep, depth=2) == ["seq[0].v", "seq[0].n.v"]


def test_has_stamp_with_one_part_non_zero():
    assert S.has_stamp(_wrench(1.0, sec=0, nanosec=5))
    assert S.has_stamp(_wrench(1.0, sec=5, nanosec=0))
    assert not S.has_stamp(_wrench(1.0, sec=0, nanosec=0))
    assert not S.has_stamp(NS(header=NS()))
    assert S.time_ns(_wrench(1.0, sec=0, nanosec=5), "auto", 99) == 5
    assert S.time_ns(_wrench(1.0, sec=0, nanosec=0), "auto", 99) == 99
    assert S.time_ns(_wrench(1.0, sec=2, nanosec=5), "receive", 99) == 99
    assert S.time_ns(_wrench(1.0, sec=2, nanosec=5), "header") == 2_000_000_005
    assert isinstance(S.time_ns(NS(), "receive", 7.0), int)


@pytest.mark.parametrize("method", ["sample", "sample_ns"])
def test_receive_and_auto_times_on_the_first_sample(method):
    """The first sample is checked with the receive time it comes with."""
    for time, msg, want_ns in (("receive", _wrench(2.0, sec=1), 7_000_000_000),
                               ("auto", NS(wrench=NS(force=NS(x=2.0))), 7_000_000_000),
                               ("auto", _wrench(2.0, sec=1, nanosec=5), 1_000_000_005)):
        sel = SignalSelector(SignalSpec("force", "wrench.force.x", time=time))
        t, v, lost = getattr(sel, method)(msg, 7_000_000_000)
        assert v == 2.0 and lost is False
        if method == "sample":
            assert t == pytest.approx(want_ns * 1e-9, abs=1e-12)
        else:
            assert t == want_ns
        t2, _, _ = getattr(sel, method)(msg, receive_ns=8_000_000_000)
        if time == "receive" or not S.has_stamp(msg):
            assert t2 == (pytest.approx(8.0) if method == "sample" else 8_000_000_000)


def test_sample_ns_checks_the_first_message_and_applies_the_rules():
    sel = SignalSelector(SignalSpec("force", "wrench.force.x"))
    with pytest.raises(SignalError, match=r"^field path 'wrench.force.x' not found"):
        sel.sample_ns(NS(header=NS(stamp=NS(sec=1, nanosec=0)), other=1.0))
    sel = SignalSelector(SignalSpec("force", "wrench.force.x", lost_field="lost"))
    msg = _wrench(5.0)
    msg.lost = True
    assert sel.sample_ns(msg) == (3_000_000_000, 5.0, True)
    sel = SignalSelector(SignalSpec("x1_minus_x2", "a", "b"))
    msg = NS(header=NS(stamp=NS(sec=1, nanosec=0)), a=1e-3, b=3e-3)
    assert sel.sample_ns(msg, penetration_m=2e-3) == (1_000_000_000, pytest.approx(-2e-3), True)
    assert sel.sample_ns(msg)[2] is False


def test_selector_keeps_its_spec_and_the_delta_rule():
    spec = SignalSpec("x1_minus_x2", "a", "b", unit="mm")
    sel = SignalSelector(spec)
    assert sel.spec is spec and sel.needs_penetration
    msg = NS(header=NS(stamp=NS(sec=1, nanosec=0)), a=1.0, b=3.0)           # −2 mm
    assert sel.sample(msg, penetration_m=2e-3)[1:] == (pytest.approx(-2e-3), True)
    assert sel.sample(msg, penetration_m=2.0001e-3)[2] is False
    assert sel.sample(msg)[2] is False


def test_displacement_amplitude_of_slow_and_still_modes():
    """A / |λ|ⁿ with λ = σ + 2πif: at 0.1 Hz |λ| = 0.628 < 1; at λ = 0 no amplitude (NaN)."""
    lam = math.hypot(0.3, 2 * math.pi * 0.1)
    assert S.displacement_amplitude(1.0, 0.1, 0.3, 1) == pytest.approx(1.0 / lam, rel=1e-14)
    assert S.displacement_amplitude(1.0, 0.1, 0.0, 2) == pytest.approx(1.0 / (2 * math.pi * 0.1) ** 2, rel=1e-14)
    assert math.isnan(S.displacement_amplitude(1.0, 0.0, 0.0, 1))
    assert math.isnan(S.displacement_amplitude(1.0, math.nan, 0.0, 1))
    assert S.displacement_amplitude(2.5, math.nan, 0.0, 0) == 2.5
