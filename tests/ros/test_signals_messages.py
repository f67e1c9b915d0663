"""nip_twin.signals on real rclpy messages (the monitor node's inputs): the same selectors as
tests/test_signals.py, the type named and the numeric fields listed from the message class."""
from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import PointStamped, WrenchStamped  # noqa: E402

from nip_twin.signals import (FieldPath, SignalError, SignalSelector, SignalSpec, input_spec,  # noqa: E402
                              numeric_fields)
from nip_twin_msgs.msg import NipState, NipStateBatch  # noqa: E402


def _stamped(msg, sec=1_700_000_000, nanosec=123_456_789):
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


def test_the_monitor_inputs_from_rclpy_messages():
    t_ns = 1_700_000_000_123_456_789
    w = _stamped(WrenchStamped())
    w.wrench.force.x = 6.0e4
    force = SignalSelector(input_spec("force", "force"))
    assert force.sample_ns(w) == (t_ns, 6.0e4, False)
    assert force.sample(w) == (1_700_000_000 + 123_456_789 * 1e-9, 6.0e4, False)
    w.wrench.force.x = -1.0
    assert force.sample(w)[2] is True

    s = _stamped(NipState(x1=3e-6, x2=1e-6, contact_lost=True))
    assert SignalSelector(input_spec("state", "x1_minus_x2")).sample_ns(s) == (t_ns, 3e-6 - 1e-6, True)
    assert SignalSelector(input_spec("state", "x1")).sample_ns(s) == (t_ns, 3e-6, True)

    p = _stamped(PointStamped())
    p.point.x = -6e-4
    d = SignalSelector(input_spec("displacement", "x1_minus_x2"))
    assert d.sample_ns(p, penetration_m=5e-4) == (t_ns, -6e-4, True)
    assert d.sample_ns(p, penetration_m=7e-4)[2] is False


def test_other_fields_units_and_sequences():
    w = _stamped(WrenchStamped())
    w.wrench.force.z = -60.0
    sel = SignalSelector(SignalSpec.parse("/plant/nip/force:wrench.force.z", "force", unit="kN", sign=-1.0))
    assert sel.value(w) == pytest.approx(6.0e4)
    b = NipStateBatch(x1=[0.0, 1e-6, 2e-6])
    assert FieldPath("x1[2]")(b) == 2e-6 and FieldPath("x1[-1]").number(b) == 2e-6
    assert "x1[0..2]" in numeric_fields(b) and "sample_period" in numeric_fields(b)


def test_a_wrong_path_names_the_type_and_its_numeric_fields():
    with pytest.raises(SignalError) as e:
        SignalSelector(SignalSpec("force", "wrench.force.w")).sample(WrenchStamped())
    text = str(e.value)
    assert "'wrench.force.w' not found in a geometry_msgs/msg/WrenchStamped message" in text
    assert ("its numeric fields: header.stamp.sec, header.stamp.nanosec, wrench.force.x, wrench.force.y, "
            "wrench.force.z, wrench.torque.x, wrench.torque.y, wrench.torque.z") in text
    with pytest.raises(SignalError, match="nip_twin_msgs/msg/NipState message; its numeric fields: "
                                          "header.stamp.sec, header.stamp.nanosec, x1, x2, v1, v2"):
        SignalSelector(SignalSpec("x1", "x3")).sample(NipState())


def test_the_monitor_node_subscribes_the_standard_input_types():
    from nip_twin.nodes.monitor import _MSG_CLASSES
    from nip_twin.signals import STANDARD_INPUTS

    assert set(_MSG_CLASSES) == set(STANDARD_INPUTS)
    for kind, cls in _MSG_CLASSES.items():
        assert f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}" == STANDARD_INPUTS[kind].msgtype
