"""The input checks shared by the live monitor and the recording loader (nip_twin/signal_checks.py),
on arrays, without ROS: each problem named once per window, the sample and block paths alike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nip_twin.signal_checks import (StreamChecks, force_unit_problem, load_unit_problem, magnitude_problem,
                                    speed_unit_problem)

FS = 2500.0
T = np.arange(int(1.2 * FS)) / FS                       # one window of 1 s closes, with margin
GOOD = 2e-5 * np.sin(2 * np.pi * 80.0 * T)             # a 20 µm vibration [m]


def _verdict(t, v, unit="um", fs=FS, block=False):
    c = StreamChecks("/rig:vector.x", unit, sample_rate_Hz=fs)
    if block:
        for i in range(0, t.size, 250):
            c.add_block(t[i:i + 250], v[i:i + 250])
    else:
        for ti, vi in zip(t.tolist(), v.tolist()):
            c.add(ti, vi)
    return c.problems()


def _ten_bursts(size, length):
    """The samples kept where ten bursts of ``length`` samples, every 250 from sample 100, are lost."""
    keep = np.ones(size, bool)
    for i in range(100, 2500, 250):
        keep[i:i + length] = False
    return keep


@pytest.mark.parametrize("block", [False, True])
def test_a_good_stream_has_no_problem(block):
    assert _verdict(T, GOOD, block=block) == []


@pytest.mark.parametrize("block", [False, True])
@pytest.mark.parametrize("case,words", [
    ("zero", ("zero over",)),
    ("constant", ("constant at 3 µm",)),
    # one threshold with the offline loader: more than MAX_NON_FINITE (1 %) is named
    ("nonfinite", ("60 non-finite values", "more than 1%")),
    ("duplicate", ("3 duplicated stamps",)),
    ("order", ("stamps out of order",)),
    ("rate", ("measured rate 2500 Hz", "configured sample_rate_Hz 5000 Hz")),
    # issue 22 item 5: a transport loss is named as such, not as a wrong rate of the stamps
    ("lost", ("535 of 2500 samples lost in transport", "the stamps' rate is right")),
    # 45 % lost in ten bursts: still a loss (few holes), not "stamps at another rate"
    ("lost45", ("1130 of 2500 samples lost in transport", "the stamps' rate is right")),
    # every other stamp: a hole at every step, the stamps are at half the rate
    ("half", ("measured rate 1250 Hz", "configured sample_rate_Hz 2500 Hz")),
    ("large", ("implausibly large", "is the unit mm or um?")),
])
def test_each_problem_is_named_with_the_stream(block, case, words):
    t, v, fs = T.copy(), GOOD.copy(), FS
    if case == "zero":
        v[:] = 0.0
    elif case == "constant":
        v[:] = 3e-6
    elif case == "nonfinite":
        v[100:160] = np.nan                          # 2.4 % of the window
    elif case == "duplicate":
        t = np.insert(t, [10, 20, 30], t[[9, 19, 29]])
        v = np.insert(v, [10, 20, 30], v[[9, 19, 29]])
    elif case == "order":
        t[50], t[51] = t[51], t[50]
    elif case == "rate":
        fs = 5000.0
    elif case == "lost":                             # 21 % lost in bursts (queue overflows)
        keep = np.ones(t.size, bool)
        for i in range(100, 2500, 250):
            keep[i:i + 53] = False
        keep[2450:2455] = False
        t, v = t[keep], v[keep]
    elif case == "lost45":
        keep = _ten_bursts(t.size, 113)
        t, v = t[keep], v[keep]
    elif case == "half":
        t, v = t[::2], v[::2]
    elif case == "large":
        v = v * 1e3                                  # µm values read as m: 4 cm peak to peak
    out = _verdict(t, v, unit="m" if case == "large" else "um", fs=fs, block=block)
    assert len(out) == 1, out
    assert out[0].startswith("/rig:vector.x: ") and all(w in out[0] for w in words), out


def test_the_shared_one_line_checks():
    assert magnitude_problem("a", 4e-5, "um") == ""
    assert "implausibly small" in magnitude_problem("a", 4e-12, "um") and "is the unit m or mm?" in \
        magnitude_problem("a", 4e-12, "um")
    assert speed_unit_problem("s", 8.0, "m/s") == ""
    assert "is the unit m/min?" in speed_unit_problem("s", 480.0, "m/s")          # m/min read as m/s
    assert load_unit_problem("l", 45e3, "N") == "" and "is the unit N?" in load_unit_problem("l", 4.5e10, "kN")
    assert "not finite" in load_unit_problem("l", math.nan, "N")
    assert force_unit_problem("f", 45e3, "N", 45e3) == ""
    assert "is the unit kN?" in force_unit_problem("f", 45.0, "N", 45e3)         # kN read as N
    assert "is the unit N?" in force_unit_problem("f", 45e6, "kN", 45e3)


@pytest.mark.parametrize("block", [False, True])
@pytest.mark.parametrize("unit,raw_mean,scale,words", [
    # issue 22 item 6: an Imu's z axis carries gravity: 1 g read as m/s^2, 9.81 m/s^2 read as g,
    # 9807 mm/s^2 read as m/s^2
    ("m/s^2", 1.0, 1.0, "is gravity (9.80665 m/s^2) in another unit: is the unit g?"),
    ("g", 9.80665, 9.80665, "in another unit: is the unit m/s^2?"),
    ("m/s^2", 9806.65, 1.0, "in another unit: is the unit mm/s^2?"),
    # a load cell in kN read as N, no load to compare: 45 N is no calender nip's load
    ("N", 45.0, 1.0, "mean force 45 N (read as N) is outside a calender nip's 500 .. 2e+07 N: is the unit kN?"),
])
def test_unit_slips_without_a_reference_are_named(block, unit, raw_mean, scale, words):
    v = scale * (raw_mean + 0.01 * raw_mean * np.sin(2 * np.pi * 80.0 * T))   # SI values
    c = StreamChecks("/rig/imu:linear_acceleration.z", unit, sample_rate_Hz=FS)
    if block:
        c.add_block(T, v)
    else:
        for ti, vi in zip(T.tolist(), v.tolist()):
            c.add(ti, vi)
    out = c.problems()
    assert len(out) == 1 and out[0].startswith("/rig/imu:linear_acceleration.z: ") and words in out[0], out


def test_right_units_pass_the_reference_free_checks():
    from nip_twin.signal_checks import gravity_unit_problem, mean_force_problem
    assert gravity_unit_problem("a", 9.80665, "m/s^2") == "" and gravity_unit_problem("a", 9.80665, "g") == ""
    assert gravity_unit_problem("a", 0.0, "m/s^2") == ""          # an axis without gravity: no verdict
    assert mean_force_problem("f", 45e3, "kN") == "" and mean_force_problem("f", 60e3, "N") == ""


# ---------------------------------------------------------------- one verdict live and offline
ONE = np.arange(int(FS) + 1)                            # exactly one 1 s window of stamps
NAME = "topic '/rig/disp' field 'vector.x'"             # how the offline loader names a stream


def _offline(k, v, unit, fs):
    """The whole-record path (nip_twin.bags.selection.check_channel): (refused, texts)."""
    from nip_twin.bags import BagError
    from nip_twin.bags.selection import Channel, FieldRef, check_channel

    c = Channel("x1", FieldRef("/rig/disp", "vector.x"), "geometry_msgs/msg/Vector3Stamped", unit, "header stamp",
                1_765_000_000_000_000_000 + np.asarray(k, dtype=np.int64) * int(1e9 / FS), np.array(v, dtype=float))
    try:
        return False, check_channel("rig.mcap", c, fs)
    except BagError as exc:
        return True, [str(exc)]


@pytest.mark.parametrize("case,refused,words", [
    ("right", False, ()),
    ("rate", True, ("measured rate 2500 Hz", "sample_rate_Hz 2625 Hz")),   # 4.8 % off: over RATE_TOLERANCE
    ("lost", False, ("lost in transport",)),
    ("lost45", False, ("1130 of 2500 samples lost in transport",)),
    ("half", True, ("measured rate 1250 Hz", "sample_rate_Hz 2500 Hz")),
    ("nonfinite", True, ("60 non-finite values (NaN/inf) of 2501, more than 1%",)),
    ("duplicate", True, ("3 duplicated stamps",)),
    ("zero", True, ("zero over 2501 samples",)),
    ("large", True, ("implausibly large", "is the unit mm or um?")),
])
def test_the_same_samples_get_the_same_verdict_live_and_offline(case, refused, words):
    """Issue 20 item 5: one set of thresholds, one check per problem. The same samples through
    the monitor's 1 s window (StreamChecks) and the loader's whole record (check_channel):
    the same problems, each with the same text (offline a refusal adds where it starts)."""
    k, unit, fs = ONE.copy(), "um", FS
    v = 2e-5 * np.sin(2 * np.pi * 80.0 * k / FS)
    if case == "rate":
        fs = 1.05 * FS
    elif case == "lost":
        keep = np.ones(k.size, bool)
        keep[500:520] = keep[1500:1510] = False
        k, v = k[keep], v[keep]
    elif case == "lost45":
        keep = _ten_bursts(k.size, 113)
        k, v = k[keep], v[keep]
    elif case == "half":
        k, v = k[::2], v[::2]
    elif case == "nonfinite":
        v[100:160] = np.nan
    elif case == "duplicate":
        k, v = np.insert(k, [10, 20, 30], k[[9, 19, 29]]), np.insert(v, [10, 20, 30], v[[9, 19, 29]])
    elif case == "zero":
        v[:] = 0.0
    elif case == "large":
        unit, v = "m", v * 1e3
    live = StreamChecks(NAME, unit, sample_rate_Hz=fs)
    live.add_block(k / FS, v)
    got_refused, offline = _offline(k, v, unit, fs)
    assert live.windows == 1
    assert len(live.problems()) == len(offline) == (1 if words else 0), (live.problems(), offline)
    assert got_refused == refused
    for text, off in zip(live.problems(), offline):
        assert text.startswith(NAME + ": ") and all(w in text for w in words), text
        assert text in off, (text, off)


def test_the_monitor_default_is_the_shared_rate_tolerance():
    from nip_twin.monitor import Thresholds
    from nip_twin.signal_checks import RATE_TOLERANCE

    assert Thresholds().rate_tolerance == RATE_TOLERANCE == StreamChecks("s", "m").rate_tolerance
