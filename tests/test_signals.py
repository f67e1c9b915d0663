"""nip_twin.signals without ROS: field paths, units, stamps, contact-lost rules, selectors
(plain objects, SimpleNamespace, rosbags-decoded messages). The same on rclpy messages:
tests/ros/test_signals_messages.py."""
from __future__ import annotations

import array
import math
import time
from dataclasses import dataclass
from types import SimpleNamespace as NS

import numpy as np
import pytest

from nip_twin import signals
from nip_twin.signals import (SIGNAL_UNITS, SIGNALS, FieldPath, SignalError, SignalSelector, SignalSpec,
                              contact_lost, input_spec, numeric_fields, stamp_ns, stamp_s, unit_scale)


def stamp(sec, nanosec):
    return NS(sec=sec, nanosec=nanosec)


def wrench(fx, fy=0.0, fz=0.0, sec=12, nanosec=345_678_901):
    v = lambda x, y, z: NS(x=x, y=y, z=z)  # noqa: E731
    return NS(header=NS(stamp=stamp(sec, nanosec), frame_id="nip"),
              wrench=NS(force=v(fx, fy, fz), torque=v(0.0, 0.0, 0.0)))


def state(x1, x2, lost=False, sec=5, nanosec=0):
    return NS(header=NS(stamp=stamp(sec, nanosec), frame_id="nip"), x1=x1, x2=x2, v1=0.0, v2=0.0,
              contact_force=6e4, contact_lost=lost)


def test_the_monitor_keeps_its_names_from_here():
    import nip_twin.monitor as core

    assert core.SIGNALS is SIGNALS and core.SIGNAL_UNITS is SIGNAL_UNITS
    assert core.SIGNAL_TEXT is signals.SIGNAL_TEXT
    assert SIGNALS == ("x1", "x1_minus_x2", "force")
    assert SIGNAL_UNITS == {"x1": "m", "x1_minus_x2": "m", "force": "N"}


# ---------------------------------------------------------------------------- field paths
def test_field_path_dotted_and_indexed():
    assert FieldPath("wrench.force.z")(wrench(1.0, 2.0, 3.0)) == 3.0
    msg = NS(data=[10.0, 11.0, 12.0], points=[NS(x=1.5), NS(x=2.5)], arr=np.array([4.0, 5.0]))
    assert FieldPath("data[2]")(msg) == 12.0
    assert FieldPath("data[-1]")(msg) == 12.0
    assert FieldPath("points[1].x")(msg) == 2.5
    assert FieldPath("arr[0]")(msg) == 4.0
    nested = NS(m=[[1.0, 2.0], [3.0, 4.0]])
    assert FieldPath("m[1][0]")(nested) == 3.0


@pytest.mark.parametrize("bad", ["", "wrench..force", ".x", "x.", "x[", "x[a]", "1x", "x y", "x[1].", None, 3])
def test_field_path_syntax_is_checked_when_compiled(bad):
    with pytest.raises(SignalError, match="field path .* is not allowed"):
        FieldPath(bad)


def test_a_wrong_path_lists_the_numeric_fields_the_message_has():
    p = FieldPath("wrench.force.q")
    with pytest.raises(SignalError) as e:
        p.number(wrench(1.0))
    text = str(e.value)
    assert "'wrench.force.q' not found" in text
    for f in ("header.stamp.sec", "header.stamp.nanosec", "wrench.force.x", "wrench.force.y", "wrench.force.z",
              "wrench.torque.z"):
        assert f in text
    assert "frame_id" not in text           # a string is not a numeric field
    with pytest.raises(SignalError, match=r"not found .*numeric fields: data\[0\.\.2\]"):
        FieldPath("data[3]").number(NS(data=[1.0, 2.0, 3.0]))
    with pytest.raises(SignalError, match="is str 'nip', not a number"):
        FieldPath("header.frame_id").number(wrench(1.0))
    with pytest.raises(SignalError, match="is bool True, not a number"):
        FieldPath("contact_lost").number(state(0.0, 0.0, lost=True))


def test_numeric_fields_of_nested_sequences_and_dataclasses():
    @dataclass
    class Point:
        x: float
        y: float

    @dataclass
    class Cloud:
        name: str
        points: list
        values: np.ndarray
        flags: list

    msg = Cloud("c", [Point(1.0, 2.0)], np.arange(4.0), [True])
    assert numeric_fields(msg) == ["points[0].x", "points[0].y", "values[0..3]"]
    assert numeric_fields(NS(a=array.array("d", [1.0, 2.0]), b=[], c=NS(d=1))) == ["a[0..1]", "c.d"]


# ---------------------------------------------------------------------------- units, stamps, rules
def test_unit_scales_to_si():
    assert unit_scale("N") == 1.0 and unit_scale("kN") == 1e3
    assert unit_scale("m") == 1.0 and unit_scale("mm") == 1e-3
    assert unit_scale("um") == 1e-6 and unit_scale("µm") == 1e-6
    assert unit_scale("mm", "x1") == 1e-3
    with pytest.raises(SignalError, match="unit 'mm' does not fit signal 'force' \\[N\\]: one of N, kN"):
        unit_scale("mm", "force")
    with pytest.raises(SignalError, match="unit 'lbf' is not allowed: one of N, kN, m, mm, um"):
        unit_scale("lbf")


def test_stamps_in_integer_ns_and_in_s():
    s = stamp(1_700_000_000, 123_456_789)
    assert stamp_ns(s) == 1_700_000_000_123_456_789          # exact
    assert stamp_s(s) == 1_700_000_000 + 123_456_789 * 1e-9
    assert stamp_ns(stamp(np.int32(3), np.uint32(5))) == 3_000_000_005
    assert isinstance(stamp_ns(stamp(np.int32(3), np.uint32(5))), int)


def test_contact_lost_rules():
    assert contact_lost("force", 0.0) and contact_lost("force", -1.0) and not contact_lost("force", 1e-9)
    assert not contact_lost("force", math.nan)
    d0 = 5e-4
    assert contact_lost("x1_minus_x2", -d0, d0) and contact_lost("x1_minus_x2", -2 * d0, d0)
    assert not contact_lost("x1_minus_x2", -0.999 * d0, d0)
    assert not contact_lost("x1_minus_x2", -1.0)              # δ0 unknown: not lost
    assert not contact_lost("x1", -1.0, d0)                    # x1 alone cannot tell


# ---------------------------------------------------------------------------- specs
def test_spec_checks_its_fields():
    with pytest.raises(SignalError, match="signal 'speed' is not allowed: one of x1, x1_minus_x2, force"):
        SignalSpec("speed", "x")
    with pytest.raises(SignalError, match="sign 2.0 is not allowed"):
        SignalSpec("force", "x", sign=2.0)
    with pytest.raises(SignalError, match="time source 'wall' is not allowed: one of header, receive, auto"):
        SignalSpec("force", "x", time="wall")
    with pytest.raises(SignalError, match="unit 'm' does not fit signal 'force'"):
        SignalSpec("force", "x", unit="m")
    with pytest.raises(SignalError, match="field path 'a..b'"):
        SignalSpec("force", "a..b")
    assert SignalSpec("force", "x", unit="kN", sign=-1.0).scale == -1e3


def test_spec_parse_topic_and_field():
    s = SignalSpec.parse("/plant/nip/force:wrench.force.z", "force", unit="kN")
    assert (s.topic, s.field, s.unit) == ("/plant/nip/force", "wrench.force.z", "kN")
    for bad in ("/plant/nip/force", ":wrench.force.z", "/plant/nip/force:"):
        with pytest.raises(SignalError, match="TOPIC:FIELD"):
            SignalSpec.parse(bad, "force")


def test_standard_inputs_are_the_monitors():
    assert input_spec("force", "force") == SignalSpec("force", "wrench.force.x", topic="contact_force")
    assert input_spec("state", "x1_minus_x2") == SignalSpec("x1_minus_x2", "x1", "x2", lost_field="contact_lost",
                                                            topic="state")
    assert input_spec("displacement", "x1", "/plant/x").topic == "/plant/x"
    with pytest.raises(SignalError, match="signal 'force' is not allowed with input 'state'"):
        input_spec("state", "force")
    with pytest.raises(SignalError, match="input 'accel' is not allowed: one of state, displacement, force"):
        input_spec("accel", "x1")


# ---------------------------------------------------------------------------- selectors
def test_force_selector_value_stamp_and_rule():
    sel = SignalSelector(input_spec("force", "force"))
    t, f, lost = sel.sample(wrench(6.0e4))
    assert t == 12 + 345_678_901 * 1e-9 and f == 6.0e4 and lost is False
    assert sel.sample(wrench(0.0))[2] is True
    assert sel.sample(wrench(-3.0))[2] is True
    assert sel.sample_ns(wrench(1.0)) == (12_345_678_901, 1.0, False)
    assert not sel.needs_penetration


def test_state_selector_takes_the_message_flag_not_the_rule():
    sel = SignalSelector(input_spec("state", "x1_minus_x2"))
    t, y, lost = sel.sample(state(3e-6, 1e-6, lost=False))
    assert y == 3e-6 - 1e-6 and lost is False and t == 5.0
    assert sel.sample(state(-1.0, 0.0, lost=False))[2] is False      # far below −δ0: the flag decides
    assert sel.sample(state(0.0, 0.0, lost=True))[2] is True
    x1 = SignalSelector(input_spec("state", "x1"))
    assert x1.sample(state(3e-6, 1e-6))[1] == 3e-6
    assert not sel.needs_penetration and not x1.needs_penetration


def test_displacement_selector_applies_delta0():
    sel = SignalSelector(input_spec("displacement", "x1_minus_x2"))
    assert sel.needs_penetration
    msg = NS(header=NS(stamp=stamp(1, 0)), point=NS(x=-6e-4, y=0.0, z=0.0))
    assert sel.sample(msg, penetration_m=5e-4) == (1.0, -6e-4, True)
    assert sel.sample(msg, penetration_m=7e-4)[2] is False
    assert sel.sample(msg)[2] is False                               # no operating point yet
    x1 = SignalSelector(input_spec("displacement", "x1"))
    assert not x1.needs_penetration and x1.sample(msg, penetration_m=5e-4)[2] is False


def test_unit_and_sign_give_si():
    sel = SignalSelector(SignalSpec("force", "wrench.force.z", unit="kN", sign=-1.0))
    _, f, lost = sel.sample(wrench(0.0, 0.0, -60.0))
    assert f == pytest.approx(6.0e4) and lost is False
    assert sel.sample(wrench(0.0, 0.0, 1.0))[2] is True            # −1 kN: pulling
    um = SignalSelector(SignalSpec("x1_minus_x2", "a", "b", unit="um"))
    assert um.value(NS(a=5.0, b=2.0)) == pytest.approx(3e-6)
    assert um.sample(NS(header=NS(stamp=stamp(0, 0)), a=0.0, b=600.0), penetration_m=5e-4)[2] is True


def test_time_sources_header_receive_auto():
    rx = 7_000_000_123
    hdr = SignalSelector(SignalSpec("force", "f"))
    with pytest.raises(SignalError, match="has no header.stamp: use time 'receive' or 'auto'"):
        hdr.sample(NS(f=1.0))
    recv = SignalSelector(SignalSpec("force", "f", time="receive"))
    with pytest.raises(SignalError, match="needs the receive time"):
        recv.sample(NS(f=1.0))
    assert recv.sample_ns(NS(f=1.0), receive_ns=rx) == (rx, 1.0, False)
    assert recv.sample(NS(f=2.0, header=NS(stamp=stamp(1, 0))), receive_ns=rx)[0] == rx * 1e-9   # header ignored
    auto = SignalSelector(SignalSpec("force", "f", time="auto"))
    assert auto.sample_ns(NS(f=1.0), receive_ns=rx)[0] == rx                      # no header
    assert auto.sample_ns(NS(f=1.0, header=NS(stamp=stamp(0, 0))), receive_ns=rx)[0] == rx   # unset stamp
    assert auto.sample_ns(NS(f=1.0, header=NS(stamp=stamp(2, 5))), receive_ns=rx)[0] == 2_000_000_005
    with pytest.raises(SignalError, match="without a header stamp needs the receive time"):
        auto.sample_ns(NS(f=1.0, header=NS(stamp=stamp(0, 0))))


def test_the_first_message_is_checked_in_full():
    sel = SignalSelector(SignalSpec("force", "wrench.force.w"))
    with pytest.raises(SignalError, match="'wrench.force.w' not found in a SimpleNamespace message; its "
                                          "numeric fields: header.stamp.sec"):
        sel.sample(wrench(1.0))
    lost = SignalSelector(SignalSpec("x1", "x1", lost_field="lost"))
    with pytest.raises(SignalError, match="'lost' not found"):
        lost.sample(state(1.0, 0.0))
    with pytest.raises(SignalError, match="'x3' not found"):
        SignalSelector(SignalSpec("x1_minus_x2", "x1", "x3")).value(state(1.0, 0.0))


def test_rosbags_decoded_messages():
    """The loader's case: messages decoded by rosbags (dataclasses, numpy scalars), log time
    where the stamp is unset."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    W, P = ts.types["geometry_msgs/msg/WrenchStamped"], ts.types["geometry_msgs/msg/PointStamped"]
    T, H = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    V, Pt = ts.types["geometry_msgs/msg/Vector3"], ts.types["geometry_msgs/msg/Point"]
    Wr = ts.types["geometry_msgs/msg/Wrench"]
    w = W(H(T(3, 250_000_000), "nip"), Wr(V(1.0, 2.0, -40.0), V(0.0, 0.0, 0.0)))
    w = ts.deserialize_cdr(ts.serialize_cdr(w, W.__msgtype__), W.__msgtype__)
    sel = SignalSelector(SignalSpec.parse("/plant/nip/force:wrench.force.z", "force", unit="kN", sign=-1.0,
                                          time="auto"))
    assert sel.sample_ns(w, receive_ns=99) == (3_250_000_000, 4.0e4, False)
    p = P(H(T(0, 0), ""), Pt(2.0, 0.0, 0.0))
    assert SignalSelector(SignalSpec("x1", "point.x", unit="mm", time="auto")).sample_ns(p, receive_ns=99) == (
        99, 2e-3, False)
    with pytest.raises(SignalError, match=r"'wrench.force.w' not found in a geometry_msgs/msg/WrenchStamped "
                                          r"message; its numeric fields: header.stamp.sec, .*wrench.force.z"):
        SignalSelector(SignalSpec("force", "wrench.force.w")).sample(w)


def test_the_sample_path_stays_cheap():
    """The node's 1 kHz path: a compiled selector costs about as much as the attribute
    accesses it replaces (generous bound: a loaded 2-core machine)."""
    sel = SignalSelector(input_spec("force", "force"))
    msg = wrench(6e4)
    sel.sample(msg)

    def direct(m):
        f = m.wrench.force.x
        s = m.header.stamp
        return s.sec + s.nanosec * 1e-9, f, f <= 0.0

    def best(fn, n=20000):
        out = math.inf
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                fn(msg)
            out = min(out, (time.perf_counter() - t0) / n)
        return out

    t_sel, t_direct = best(sel.sample), best(direct)
    print(f"\nselector {t_sel * 1e9:.0f} ns per sample, direct {t_direct * 1e9:.0f} ns")
    assert t_sel < 5e-6 and t_sel < 4 * t_direct + 5e-7, (t_sel, t_direct)


def test_acceleration_and_velocity_units_measure_a_displacement():
    """An accelerometer (g, m/s²) or a velocity probe measures a displacement signal's
    derivative: the unit says which, and the amplitude converts back exactly for
    x = A e^(σt) cos(ωt): |x''| = A |λ|², |x'| = A |λ|, λ = σ + iω."""
    import math

    from nip_twin.signals import G0, derivative_of, displacement_amplitude, unit_scale

    assert unit_scale("g", "x1") == G0 and unit_scale("m/s^2", "x1_minus_x2") == 1.0
    assert unit_scale("mm/s", "x1") == 1e-3
    with pytest.raises(SignalError, match="does not fit signal 'force'"):
        unit_scale("g", "force")
    assert [derivative_of(u) for u in ("um", "mm/s", "g", "m/s^2", "kN")] == [0, 1, 2, 2, 0]
    A, sigma, f = 2.0e-5, -1.5, 82.0
    lam = complex(sigma, 2 * math.pi * f)
    assert displacement_amplitude(A * abs(lam) ** 2, f, sigma, 2) == pytest.approx(A, rel=1e-14)
    assert displacement_amplitude(A * abs(lam), f, sigma, 1) == pytest.approx(A, rel=1e-14)
    assert displacement_amplitude(A, f, sigma, 0) == A
    assert math.isnan(displacement_amplitude(1.0, math.nan, sigma, 2))
