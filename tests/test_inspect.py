"""nip-twin inspect (nip_twin.bags.inspect) on a foreign recording: topics, types, counts,
rates, numeric fields with range and nip-band share, the suggested selection, JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nip_twin import cli
from nip_twin.bags.fields import band_share
from nip_twin.bags.inspect import inspect_recording
from tests.bags.plant_helpers import plant_bag, two_topic_layout


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    path = tmp_path_factory.mktemp("insp") / "rig"
    plant_bag(path, 480.0, 1.0)
    return path


def test_topics_fields_and_suggestion(rig):
    info = inspect_recording(rig)
    assert set(info) == {"path", "band_Hz", "topics", "problems", "suggestion"}
    f = info["topics"]["/plant/nip/force"]
    assert f["type"] == "geometry_msgs/msg/WrenchStamped" and f["count"] == 2501
    assert f["rate_Hz"] == pytest.approx(2500.0) and f["time_source"] == "header"
    z = f["fields"]["wrench.force.z"]
    assert set(z) == {"min", "max", "mean", "std", "non_finite", "band_share", "oscillates"}
    assert z["oscillates"] and z["mean"] == pytest.approx(45.0, rel=0.01)        # kN
    assert not f["fields"]["wrench.force.x"]["oscillates"] and f["fields"]["wrench.force.x"]["std"] == 0
    sp = info["topics"]["/plant/nip/speed"]
    assert sp["time_source"] == "log" and sp["rate_Hz"] == pytest.approx(1.0, rel=0.01)
    assert "orientation_covariance[0..8]" in info["topics"]["/plant/nip/roll1/imu"]["fields"]
    flags = info["suggestion"]["flags"]
    assert flags["--x1"] == "/plant/nip/displacement:vector.x" and flags["--x2"] == "/plant/nip/displacement:vector.y"
    assert flags["--unit"] == "um" and flags["--force"] == "/plant/nip/force:wrench.force.z"
    assert flags["--force-unit"] == "kN" and flags["--speed"] == "/plant/nip/speed:data"
    assert flags["--speed-unit"] == "m/min" and flags["--load-unit"] == "kN"


def test_other_layout_suggestion(tmp_path):
    plant_bag(tmp_path / "b", 486.0, 1.0, channels=two_topic_layout())
    flags = inspect_recording(tmp_path / "b")["suggestion"]["flags"]
    assert flags["--x1"] == "/rig/roll_a/position:point.y" and flags["--x2"] == "/rig/roll_b/position:point.y"
    assert flags["--unit"] == "mm" and flags["--force"] == "/rig/load_cell:wrench.force.y"
    assert flags["--force-unit"] == "N" and flags["--speed-unit"] == "m/s"


def test_band_share():
    t = (np.arange(5000) * 4e5).astype(np.int64)
    s = np.sin(2 * np.pi * 77 * t * 1e-9)
    assert band_share(t, s) > 0.95
    assert band_share(t, np.sin(2 * np.pi * 2 * t * 1e-9)) < 0.05
    assert band_share(t, np.ones(t.size)) is None


def test_cli_json_and_text(rig, capsys):
    assert cli.main(["inspect", str(rig), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["suggestion"]["command"].startswith(f"nip-twin replay {rig} --x1 ")
    assert cli.main(["inspect", str(rig)]) == 0
    out = capsys.readouterr().out
    assert "wrench.force.z" in out and "OSCILLATES" in out and "suggestion" in out


def test_accelerometers_in_phase_are_suggested_with_x2_negated(tmp_path):
    """Issue 23 item 1: two bearing accelerometers (Imu, g), roll 2's mounted the other way
    round (the mill layout's): its signal is in phase with roll 1's where the nip mode is
    antiphase, so x1 − x2 as found would cancel the mode; the suggestion negates x2
    (TOPIC:-FIELD) and says why. The same selection read offline gives the note."""
    from nip_twin.synthetic_plant import standard_layout
    from nip_twin.bags.selection import Selection, load_selection
    imus = [c for c in standard_layout() if "imu" in c.topic]
    plant_bag(tmp_path / "imu", 480.0, 1.0, channels=imus)
    sug = inspect_recording(tmp_path / "imu")["suggestion"]
    assert sug["flags"]["--x1"] == "/plant/nip/roll1/imu:linear_acceleration.z"
    assert sug["flags"]["--x2"] == "/plant/nip/roll2/imu:-linear_acceleration.z", sug
    assert any("move in phase" in w and "/plant/nip/roll2/imu:-linear_acceleration.z" in w for w in sug["why"])
    assert "--x2 /plant/nip/roll2/imu:-linear_acceleration.z" in sug["command"]
    as_found = load_selection(tmp_path / "imu", Selection(x1="/plant/nip/roll1/imu:linear_acceleration.z",
                                                          x2="/plant/nip/roll2/imu:linear_acceleration.z",
                                                          unit="g"))
    assert any("move in phase" in n and "select it as /plant/nip/roll2/imu:-linear_acceleration.z" in n
               for n in as_found.notes), as_found.notes
