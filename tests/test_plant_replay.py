"""Replay of foreign (plant-like) recordings against the twin (nip_twin.plant_replay, issue 13).

The recordings are written with rosbags (nip_twin.synthetic_plant), not the project's
recorder: standard types only, other names and axes, white noise on every signal, the twin
at far_parameters() (non-identical rolls, other supports, damping, contact law). Truth: the
rightmost root of the generator (growth rate, frequency) from truth.json, the amplitude from
the clean signal in truth.npz fitted over the same window and taken at the same time.

Points (rightmost roots of far_parameters, checked here): 480 m/min grows (+0.887 1/s,
77.10 Hz); 486 m/min decays (-0.626 1/s, 77.61 Hz; at 490 m/min three roots lie within
0.5 1/s of each other, which a short record cannot separate cheaply). Done when amplitude
within 2 %, frequency within 0.1 Hz, growth rate within 0.1 1/s.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from nip_twin import cli
from nip_twin.analysis.stability import rightmost
from nip_twin.bags import BagError
from nip_twin.bags.selection import Selection
from nip_twin.plant_replay import measure, replay_plant
from nip_twin.twin_replay import format_report
from tests.bags.plant_helpers import far_parameters, plant_bag, two_topic_layout

GROW, DECAY = 480.0, 486.0
STD = dict(x1="/plant/nip/displacement:vector.x", x2="/plant/nip/displacement:vector.y", unit="um")


@pytest.fixture(scope="module")
def growing(tmp_path_factory):
    path = tmp_path_factory.mktemp("plant") / "grow480"
    truth = plant_bag(path, GROW, 5.0, initial=(5e-7, 0.0, 0.0, 0.0), seed=11)
    return path, truth


@pytest.fixture(scope="module")
def decaying(tmp_path_factory):
    path = tmp_path_factory.mktemp("plant") / "decay486"
    truth = plant_bag(path, DECAY, 5.0, channels=two_topic_layout(), seed=12)
    return path, truth


def test_points_grow_and_decay():
    g = rightmost(far_parameters(speed_mpm=GROW), count=1)[0].value
    d = rightmost(far_parameters(speed_mpm=DECAY), count=3)
    assert g.real > 0.5 and d[0].value.real < -0.5
    assert d[1].value.real < d[0].value.real - 1.0       # the next root decays much faster


def _check(rep, traces, truth, clean_key, path, derivative_clean=None):
    root = truth["operating_points"][0]
    m = traces["measurement"]
    clean = np.load(path / "truth.npz")
    t = clean["t"]
    w = m["window_s"]
    keep = (t >= w[0]) & (t <= w[1])
    true_amp = measure(t[keep], clean[clean_key][keep], truth["fs_Hz"])["amplitude"]
    assert rep.measured_amplitude == pytest.approx(true_amp, rel=0.02), format_report(rep)
    assert abs(rep.measured_frequency_Hz - root["frequency_Hz"]) < 0.1, format_report(rep)
    assert abs(rep.measured_growth_rate_per_s - root["growth_rate_per_s"]) < 0.1, format_report(rep)
    return true_amp


def test_growing_displacements_one_topic(growing):
    path, truth = growing
    rep, tr = replay_plant(path, Selection(**STD, force="/plant/nip/force:wrench.force.z", force_unit="kN",
                                           speed="/plant/nip/speed:data", speed_unit="m/min",
                                           sample_rate_Hz=2500.0),
                           base_params=far_parameters(), keep_traces=True)
    _check(rep, tr, truth, "y", path)
    assert rep.signal == "y" and rep.operating_point_source == "recording" and rep.speed_mpm == pytest.approx(GROW)
    assert rep.predicted_regime == "unstable" and rep.regime_agreement
    assert rep.rms_x1_residual_m < 0.3 * rep.rms_x1_m and rep.rms_force_residual_N < 0.3 * rep.rms_force_dev_N
    text = format_report(rep)
    assert "x1 from /plant/nip/displacement:vector.x" in text and "header stamps" in text
    assert "speed from /plant/nip/speed:data" in text and "log times" in text


def test_growing_accelerometers(growing):
    """Accelerometers only (g; roll 2 upside down): the amplitude is a displacement."""
    path, truth = growing
    rep, tr = replay_plant(path, Selection(x1="/plant/nip/roll1/imu:linear_acceleration.z",
                                           x2="/plant/nip/roll2/imu:-linear_acceleration.z", unit="g",
                                           speed="/plant/nip/speed:data", speed_unit="m/min"),
                           base_params=far_parameters(), keep_traces=True)
    _check(rep, tr, truth, "y", path)
    text = format_report(rep)
    assert "divided by |λ|^2" in text and "residuals not compared" in text


def test_decaying_two_topics_other_axes(decaying):
    path, truth = decaying
    sel = Selection(x1="/rig/roll_a/position:point.y", x2="/rig/roll_b/position:point.y", unit="mm",
                    force="/rig/load_cell:wrench.force.y", force_sign=-1.0,
                    speed="/rig/line_speed:data", speed_unit="m/s")
    rep, tr = replay_plant(path, sel, base_params=far_parameters(), keep_traces=True)
    _check(rep, tr, truth, "y", path)
    assert rep.predicted_regime == "stable" and rep.speed_mpm == pytest.approx(DECAY)
    assert "samples paired by nearest stamp" in format_report(rep)
    # the twin from the recorded state tracks the recording to within a small part of it
    assert rep.rms_x1_residual_m < 0.3 * rep.rms_x1_m


def test_decaying_force_only_cli(decaying, capsys):
    path, truth = decaying
    argv = ["replay", str(path), "--force", "/rig/load_cell:-wrench.force.y", "--speed", "/rig/line_speed:data",
            "--speed-unit", "m/s", "--config", str(_far_yaml(path.parent)), "--json"]
    assert cli.main(argv) == 0
    rep = json.loads(capsys.readouterr().out)
    root = truth["operating_points"][0]
    assert rep["signal"] == "force"
    assert abs(rep["measured_frequency_Hz"] - root["frequency_Hz"]) < 0.1
    assert abs(rep["measured_growth_rate_per_s"] - root["growth_rate_per_s"]) < 0.1
    assert any("force from /rig/load_cell:-wrench.force.y" in n for n in rep["notes"])


def _far_yaml(folder):
    p = folder / "far.yaml"
    if not p.exists():
        far_parameters().to_yaml(p)
    return p


def test_a_force_in_kN_read_as_N_is_refused(growing):
    """The recorded force's mean against the twin's static force (the live monitor's check,
    nip_twin.signal_checks.force_unit_problem): 45 kN read as 45 N is named, with the unit."""
    path, _ = growing
    with pytest.raises(BagError) as e:
        replay_plant(path, Selection(**STD, force="/plant/nip/force:wrench.force.z", force_unit="N",
                                     speed="/plant/nip/speed:data", speed_unit="m/min"),
                     base_params=far_parameters())
    msg = str(e.value)
    assert "'/plant/nip/force' field 'wrench.force.z'" in msg and "is the unit kN?" in msg, msg
