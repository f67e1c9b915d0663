"""Plant selection (nip_twin.bags.selection): what is read from a foreign recording, and a
clear message naming topic and field for each bad selection (issue 13, item 4)."""

from __future__ import annotations

import numpy as np
import pytest

from nip_twin import cli
from nip_twin.bags import BagError, load_recording
from nip_twin.bags.selection import Selection, load_selection
from nip_twin.signals import SignalError

from tests.bags.plant_helpers import plant_bag, write_vector_bag

F = "/plant/nip/force:wrench.force.z"
X1, X2 = "/plant/nip/displacement:vector.x", "/plant/nip/displacement:vector.y"


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    path = tmp_path_factory.mktemp("sel") / "rig"
    truth = plant_bag(path, 480.0, 1.0, schedule=[(0.5, {"speed_mpm": 490.0})])
    return path, truth


def test_reads_fields_units_signs_and_operating_point(rig):
    path, truth = rig
    clean = np.load(path / "truth.npz")
    s = load_selection(path, Selection(x1=X1, x2=X2, unit="um", force=F, force_unit="kN",
                                       speed="/plant/nip/speed:data", speed_unit="m/min", sample_rate_Hz=2500.0))
    assert s.signal == "x1_minus_x2" and s.derivative == 0 and s.sample_rate_Hz == pytest.approx(2500.0)
    assert np.std(s.value - clean["y"]) == pytest.approx(0.2e-6 * np.sqrt(2), rel=0.1)   # µm -> m, noise
    assert np.std(s.force - clean["force"]) == pytest.approx(50.0, rel=0.1)             # kN -> N
    assert s.t_s[0] == 0.0 and np.allclose(np.diff(s.t_s), 4e-4)                          # header stamps
    assert [c.time_source for c in s.channels] == ["header stamp"] * 3 + ["log time"]
    assert s.op_changes[0] == (0.0, {"speed_mpm": pytest.approx(480.0)})
    # the change at 0.5 s is first seen in the 1 Hz speed message at 1 s (+ its latency)
    assert s.op_changes[1][0] == pytest.approx(1.0, abs=3e-3) and s.op_changes[1][1]["speed_mpm"] == pytest.approx(490.0)
    # accelerometers: roll 2 upside down, negated in its selection; acceleration is derivative 2
    a = load_selection(path, Selection(x1="/plant/nip/roll1/imu:linear_acceleration.z",
                                       x2="/plant/nip/roll2/imu:-linear_acceleration.z", unit="g"))
    assert a.derivative == 2 and a.x1 is None
    assert np.std(a.value - (clean["a1"] - clean["a2"])) == pytest.approx(0.02 * 9.80665 * np.sqrt(2), rel=0.1)
    assert any("acceleration" in c for c in a.chosen)


def _err(path, **kw) -> str:
    with pytest.raises((BagError, SignalError)) as e:
        load_selection(path, Selection(**kw))
    return str(e.value)


def test_missing_topic_lists_the_topics(rig):
    msg = _err(rig[0], x1="/plant/nip/disp:vector.x", unit="um")
    assert "/plant/nip/disp" in msg and "/plant/nip/displacement (geometry_msgs/msg/Vector3Stamped)" in msg


def test_missing_field_lists_the_numeric_fields(rig):
    msg = _err(rig[0], x1="/plant/nip/displacement:vector.w", unit="um")
    assert "'/plant/nip/displacement'" in msg and "vector.w" in msg
    assert "vector.x, vector.y, vector.z" in msg


def test_constant_zero_names_the_fields_that_vary(rig):
    msg = _err(rig[0], force="/plant/nip/force:wrench.force.x", force_unit="kN")
    assert "wrench.force.x" in msg and "zero over" in msg
    assert msg.endswith("wrench.force.z")


def test_automatic_choice_refuses_a_zero_force_axis(rig):
    """The issue's first try: no selection, a WrenchStamped with the force in z."""
    with pytest.raises(BagError) as e:
        load_recording(rig[0])
    assert "wrench.force.x" in str(e.value) and "wrench.force.z" in str(e.value) and "--force" in str(e.value)


def test_rate_far_from_configured(rig):
    msg = _err(rig[0], force=F, force_unit="kN", sample_rate_Hz=1000.0)
    assert "wrench.force.z" in msg and "measured rate 2500 Hz from the stamps, configured sample_rate_Hz 1000 Hz" in msg


def test_magnitude_implausible_for_the_unit(rig):
    msg = _err(rig[0], x1=X1)                                  # µm read as m
    # the same checks and texts as the live monitor (nip_twin.signal_checks)
    assert "vector.x" in msg and "implausibly large" in msg and "is the unit mm or um?" in msg
    msg = _err(rig[0], x1=X1, unit="um", speed="/plant/nip/speed:data")   # m/min read as m/s
    assert "/plant/nip/speed" in msg and "(read as m/s) is outside the nip's 10 .. 3000 m/min: is the unit m/min?" in msg


def test_bad_selections_are_refused_before_reading():
    with pytest.raises(SignalError, match="TOPIC:FIELD"):
        Selection(x1="/plant/nip/displacement")
    with pytest.raises(SignalError, match="--x2 needs --x1"):
        Selection(x2=X2)
    with pytest.raises(SignalError, match="unit 'kN' is not allowed for signal|not allowed for force"):
        Selection(force=F, force_unit="um")
    # issue 23 item 1: --unit N for displacement fields was accepted ("residual RMS x1: 42.5 m")
    for unit in ("N", "kN"):
        with pytest.raises(SignalError, match=f"unit '{unit}' is a force unit, but --x1/--x2 are the rolls' "
                                              "displacements .*a force is selected with --force"):
            Selection(x1=X1, x2=X2, unit=unit)


@pytest.fixture
def stamps():
    return 1_765_000_000_000_000_000 + np.arange(400, dtype=np.int64) * 400_000


def _wave(n):
    return 5.0 * np.sin(2 * np.pi * 77.0 * np.arange(n) / 2500.0)


def test_non_finite_values(tmp_path, stamps):
    x = _wave(stamps.size)
    x[::10] = np.nan                                           # 10 %: refused
    write_vector_bag(tmp_path / "nan", stamps, x)
    msg = _err(tmp_path / "nan", x1="/rig/disp:vector.x", unit="um")
    assert "/rig/disp" in msg and "vector.x" in msg and "40 non-finite values (NaN/inf) of 400, more than 1%" in msg
    y = _wave(stamps.size)
    y[7] = np.inf                                              # 1 of 400: dropped, said
    write_vector_bag(tmp_path / "inf", stamps, y)
    s = load_selection(tmp_path / "inf", Selection(x1="/rig/disp:vector.x", unit="um"))
    assert s.t_s.size == 399 and any("1 non-finite values (NaN/inf) of 400" in n and "dropped" in n for n in s.notes)


def test_stamps_out_of_order_or_repeated(tmp_path, stamps):
    x = _wave(stamps.size)
    bad = stamps.copy()
    bad[[100, 101]] = bad[[101, 100]]
    write_vector_bag(tmp_path / "order", bad, x)
    msg = _err(tmp_path / "order", x1="/rig/disp:vector.x", unit="um")
    assert "/rig/disp" in msg and "vector.x" in msg and "out of order" in msg and "--time log" in msg
    s = load_selection(tmp_path / "order", Selection(x1="/rig/disp:vector.x", unit="um", time="log"))
    assert all(c.time_source == "log time" for c in s.channels)
    rep = stamps.copy()
    rep[200] = rep[199]
    write_vector_bag(tmp_path / "dup", rep, x)
    msg = _err(tmp_path / "dup", x1="/rig/disp:vector.x", unit="um")
    assert "1 duplicated stamps" in msg and "header stamps" in msg and "message 200" in msg


def test_cli_bad_selection_is_one_line_exit_2(rig, capsys):
    rc = cli.main(["replay", str(rig[0]), "--force", "/plant/nip/force:wrench.force.x", "--force-unit", "kN"])
    out, err = capsys.readouterr()
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "wrench.force.x" in err and "wrench.force.z" in err
    rc = cli.main(["replay", str(rig[0]), "--speed", "/plant/nip/speed:data"])
    out, err = capsys.readouterr()
    assert rc == 2 and "--speed" in err and "without a signal" in err
