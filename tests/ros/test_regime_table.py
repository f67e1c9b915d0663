"""One table of regimes: the REGIME_* constants of nip_twin_msgs/msg/VibrationStatus.msg are
nip_twin.monitor.Regime (values and names), and the diagnostic levels the monitor uses are
diagnostic_msgs/DiagnosticStatus's."""
import pytest

pytest.importorskip("rclpy")

from nip_twin.monitor import Level, Regime  # noqa: E402


def test_vibration_status_constants_are_the_monitors_regimes():
    from nip_twin_msgs.msg import VibrationStatus

    msg = {name[len("REGIME_"):]: getattr(VibrationStatus, name)
           for name in dir(VibrationStatus) if name.startswith("REGIME_")}
    assert msg == {name: value for value, name in Regime.NAMES.items()}
    assert all(getattr(Regime, name) == value for name, value in msg.items())


def test_levels_are_diagnostic_status_levels():
    from diagnostic_msgs.msg import DiagnosticStatus

    for value, name in Level.NAMES.items():
        assert getattr(Level, name) == value == int.from_bytes(getattr(DiagnosticStatus, name), "little")
