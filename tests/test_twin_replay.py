"""The offline replay of a recording against the twin (nip_twin/twin_replay.py) on the sample
bags of bags/ (recorded by the project's recorder from the simulator node,
``python docs/scripts/make_samples.py``). Accuracy claims asserted here:
* replaying a simulator recording against the twin reproduces it to rounding (the twin is the
  same integrator from the same first state): residual RMS <= 1e-9 of the signal RMS;
* the regime (stable 490 m/min / unstable 480 m/min at 1.0 mm) is classified as predicted;
* the prediction and the regime are the monitor's: at the same point the replay reports what
  nip_twin.monitor.predict and classify give.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

from nip_twin import bags
from nip_twin.bags import BagReader, BagWriter
from nip_twin.monitor import predict
from nip_twin.params import NipParameters
from nip_twin.twin_replay import replay_against_twin

from tests.bags.bag_helpers import REPO, STABLE, UNSTABLE, needs_samples


@needs_samples
@pytest.mark.parametrize("bag,regime,speed", [(STABLE, "stable", 490.0), (UNSTABLE, "unstable", 480.0)])
def test_sample_replay_against_twin(bag, regime, speed):
    r = replay_against_twin(bag)
    assert r.operating_point_source == "recording" and r.speed_mpm == pytest.approx(speed)
    # the report says what the automatic choice read (issue 13: never a silent choice)
    assert any("x1 - x2 from /nip/state" in n and "chosen by type" in n for n in r.notes), r.notes
    assert any("force from /nip/contact_force" in n for n in r.notes), r.notes
    assert r.sample_rate_Hz == 1000.0
    # the recording starts with the simulator's first sample: the twin reproduces it
    assert r.rms_x1_residual_m <= 1e-9 * r.rms_x1_m
    assert r.rms_force_residual_N <= 1e-9 * r.rms_force_dev_N
    assert r.predicted_regime == regime and r.regime_agreement
    assert r.measured_growth_rate_per_s == pytest.approx(r.twin_growth_rate_per_s, rel=1e-6)
    # the linear phase vibrates at Im λ/2π (the estimators' frequency error on the twin's
    # output is below 0.1 Hz, docs/monitor.md); at the limit cycle the frequency shifts
    assert r.measured_frequency_linear_Hz == pytest.approx(r.predicted_frequency_Hz, abs=0.1)
    assert r.measured_frequency_Hz == pytest.approx(r.twin_frequency_Hz, rel=1e-9)
    assert math.copysign(1, r.measured_growth_rate_per_s) == math.copysign(1, r.predicted_growth_rate_per_s)
    # the measured growth rate and frequency are the batch fit's, with standard errors, and
    # the report names the mode it followed: the twin's nip mode (issue 14)
    m = r.mode
    assert m["nip_mode"] is True and m["modes_found"] >= 1
    assert m["frequency_Hz"] == r.measured_frequency_linear_Hz and m["growth_rate_per_s"] == r.measured_growth_rate_per_s
    assert abs(m["frequency_Hz"] - r.predicted_frequency_Hz) < 0.01
    assert 0 < r.measured_growth_rate_se_per_s < 0.01 and 0 < r.measured_frequency_se_Hz < 0.01
    assert m["snr_dB"] > 20 and m["amplitude"] > 0 and m["amplitude_se"] > 0
    assert "the twin's nip mode" in m["text"]
    if regime == "unstable":
        # the fit ends before the saturation (10 % of the stable cycle)
        assert m["window_s"][1] < 0.5 * r.duration_s
        assert r.limit_cycle == "stable cycle (attractor)"
        assert math.isfinite(r.predicted_limit_cycle_amplitude)
        assert r.measured_regime in ("LIMIT_CYCLE", "CONTACT_LOST")
    else:
        assert r.measured_regime == "STABLE" and r.measured_regime_reason == "decaying"


@needs_samples
@pytest.mark.parametrize("bag,speed", [(STABLE, 490.0), (UNSTABLE, 480.0)])
def test_the_replay_predicts_what_the_monitor_predicts(bag, speed):
    """One prediction: the replay's Re λ, Im λ and limit cycle are monitor.predict's at the
    recorded point (at 490 m/min: the threshold orbit of the 1.117 mm crossing's branch, x1 =
    1.139e-4 m, beside the coexisting stable cycle of the 1.238 mm one, 1.329e-4 m; both the
    model's orbits, not extrapolated (the normal form's 1.44e-4 m was))."""
    r = replay_against_twin(bag)
    p = predict(NipParameters.default().with_values(speed_mpm=speed, thickness_mm=1.0))
    assert r.predicted_growth_rate_per_s == p.growth_rate_per_s
    assert r.predicted_frequency_Hz == p.frequency_Hz
    assert r.limit_cycle_x1_m == p.cycle_amplitude_x1_m
    assert r.predicted_limit_cycle_amplitude == p.cycle_amplitude("x1_minus_x2")
    assert r.limit_cycle_extrapolated == p.cycle_extrapolated
    assert r.limit_cycle_source == p.cycle_source == "orbit"
    assert r.stable_limit_cycle_amplitude == p.stable_cycle_amplitude("x1_minus_x2")
    assert r.predicted_regime == ("stable" if p.stable else "unstable")
    if speed == 490.0:
        assert p.cycle_kind == "subcritical" and r.limit_cycle == "unstable cycle (threshold)"
        assert r.limit_cycle_x1_m == pytest.approx(1.1389e-4, rel=1e-3) and not r.limit_cycle_extrapolated
        assert p.stable_cycle_amplitude_x1_m == pytest.approx(1.3286e-4, rel=1e-3)
        # a threshold cycle does not bound the linear phase: the growth rate is the median
        # over the whole decay, as before
        assert r.measured_growth_rate_per_s == pytest.approx(p.growth_rate_per_s, abs=0.002)
    else:
        assert p.cycle_kind == "supercritical" and not r.limit_cycle_extrapolated
        assert r.limit_cycle == "stable cycle (attractor)"
        assert r.stable_limit_cycle_amplitude == r.predicted_limit_cycle_amplitude


@needs_samples
@pytest.mark.parametrize("kind", ["force", "displacement"])
def test_force_only_and_displacement_only(tmp_path, kind):
    src = BagReader(UNSTABLE)
    chans = src.scan()
    keep = {bags.OP_TYPE, bags.FORCE_TYPE if kind == "force" else bags.STATE_TYPE}
    w = BagWriter(tmp_path / kind, fsync=False)
    for m in src.iter_messages():
        ch = chans[m.topic]
        if ch.msgtype not in keep:
            continue
        if m.topic not in w.topics:
            w.add_topic(m.topic, ch.msgtype, ch.msgdef, "", ch.offered_qos)
        w.write(m.topic, m.log_time_ns, m.data)
    w.close()
    r = replay_against_twin(tmp_path / kind)
    assert r.signal == ("force" if kind == "force" else "y")
    assert r.predicted_regime == "unstable" and r.regime_agreement
    if kind == "force":
        assert math.isnan(r.rms_x1_residual_m)
        # the twin starts from the x1 whose force is the first recorded force: for a recording
        # of the simulator from its first sample that is its own start (up to the fit, 1e-9)
        assert r.rms_force_residual_N <= 1e-6 * r.rms_force_dev_N
        assert r.measured_growth_rate_per_s == pytest.approx(r.predicted_growth_rate_per_s, abs=0.02)
    else:
        assert r.rms_x1_residual_m <= 1e-9 * r.rms_x1_m


@needs_samples
def test_cli_replay_json_plot_and_errors(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    png = tmp_path / "r.png"
    out = subprocess.run([sys.executable, "-m", "nip_twin.cli", "replay", str(STABLE), "--json",
                          "--plot", str(png)], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["regime_agreement"] is True and d["predicted_regime"] == "stable"
    assert d["measured_regime"] == "STABLE" and d["limit_cycle_extrapolated"] is False
    assert d["limit_cycle_source"] == "orbit" and d["stable_limit_cycle_amplitude"] > d["predicted_limit_cycle_amplitude"]
    assert png.stat().st_size > 10_000
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a bag at all")
    out = subprocess.run([sys.executable, "-m", "nip_twin.cli", "replay", str(bad)],
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 2
    assert "bad.mcap" in out.stderr and "not an MCAP file" in out.stderr
    assert "Traceback" not in out.stderr


@needs_samples
def test_a_recording_from_other_parameters_is_said():
    """The recorded OperatingPoint's delay against the twin's (nip_twin.monitor.operating_point_mismatch,
    as the live monitor): a twin on another cover circumference says so."""
    other = NipParameters.default().with_values(cover_circumference_m=1.8)
    r = replay_against_twin(STABLE, base_params=other)
    note = [n for n in r.notes if "does not match the twin's parameters" in n]
    assert note and "delay 0.211592 s received vs 0.220408 s" in note[0] and "--config" in note[0], r.notes
    assert not any("does not match" in n for n in replay_against_twin(STABLE).notes)
