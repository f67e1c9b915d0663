"""The replay (nip_twin/replay/) on the project's own sample bags of bags/ (recorded by the
project's recorder from the simulator node, ``python docs/scripts/make_samples.py``; signals
chosen by type). These records are noise-free runs of the project's own integrator, so they
check the plumbing and the twin's consistency with itself; the accuracy claims against an
outside reference are tests/test_plant_replay.py's (jitcdde records). Asserted here:

* the measurement from the data alone finds the regime (490 m/min decays: STABLE; 480 m/min
  grows into its cycle: LIMIT_CYCLE) and, in the linear phase, Re λ and Im λ/2π of the twin
  that made the record (the rightmost root, nip_twin.analysis.stability: another computation
  than the integrator's) within about 2x the measured errors (regression values of ``python
  -m tests.test_twin_replay``, which prints them): growth rate 6.4e-5 1/s and frequency
  1.4e-5 Hz at 490 m/min (asserted 1.3e-4, 3e-5), 0.016 1/s and 8.2e-4 Hz at 480 m/min where
  the window reaches into the growth's slowing (asserted 0.02, the issue-20 bound, and 2e-3);
  at 480 m/min the envelope at the end is the twin's continued orbit (harmonic balance, not
  the integrator) within a relative 2e-7 (measured 5.5e-8);
* the twin from the recorded first revolution follows its own record: free-run residual
  ≤ 4e-5 of the recorded x1 RMS (measured 1.9e-5 at 490, 4.4e-7 at 480 m/min; 4.4e-7 from
  the displacements alone, asserted 1e-6; the force residual from the force alone 5.3e-6 of
  its RMS, asserted 1.1e-5); the synchronised twin's innovation is no model mismatch;
* the prediction is the monitor's (nip_twin.monitor.predict at the recorded point).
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
from nip_twin.replay import format_report, replay_recording, signals_from_recording
from nip_twin.replay.sync import MISMATCH_RATIO

from tests.bags.bag_helpers import REPO, STABLE, UNSTABLE, needs_samples

POINTS = {"stable": (STABLE, 490.0), "unstable": (UNSTABLE, 480.0)}
#: Bounds per regime (module docstring): growth rate [1/s], frequency [Hz].
GROWTH_ERROR = {"stable": 1.3e-4, "unstable": 0.02}
FREQUENCY_ERROR_HZ = {"stable": 3e-5, "unstable": 2e-3}
#: Free-run residual / recorded RMS (x1; the force from the force alone).
X1_RESIDUAL = 4e-5
X1_RESIDUAL_DISPLACEMENT_ONLY = 1e-6
FORCE_RESIDUAL_FORCE_ONLY = 1.1e-5


@pytest.fixture(scope="module")
def replays():
    """One replay per sample bag (each costs ~10 s, most of it reading the bag)."""
    return {k: replay_recording(b) for k, (b, _) in POINTS.items()}


@needs_samples
@pytest.mark.parametrize("regime", ["stable", "unstable"])
def test_sample_replay(replays, regime):
    r = replays[regime]
    speed = POINTS[regime][1]
    text = format_report(r)
    assert r.operating_point_source == "recording" and r.speed_mpm == pytest.approx(speed)
    # the report says what the automatic choice read (issue 13: never a silent choice)
    assert any("x1 - x2 from /nip/state" in n and "chosen by type" in n for n in r.notes), r.notes
    assert r.sample_rate_Hz == 1000.0 and r.signal == "y"
    p = predict(NipParameters.default().with_values(speed_mpm=speed, thickness_mm=1.0))
    assert r.predicted_growth_rate_per_s == p.growth_rate_per_s and r.predicted_frequency_Hz == p.frequency_Hz
    assert r.predicted_limit_cycle_amplitude == p.cycle_amplitude("x1_minus_x2")
    assert r.predicted_regime == regime and r.regime_agreement, text
    # measured from the data alone, in the linear phase
    assert r.linear_phase_s is not None
    assert abs(r.measured_growth_rate_per_s - p.growth_rate_per_s) < GROWTH_ERROR[regime], text
    assert abs(r.measured_frequency_Hz - p.frequency_Hz) < FREQUENCY_ERROR_HZ[regime], text
    assert 0 < r.measured_growth_rate_se_per_s < 0.01 and 0 < r.measured_frequency_se_Hz < 0.01
    if regime == "unstable":
        assert r.measured_regime == "LIMIT_CYCLE", text
        # the linear phase ends before the saturation: the growth has not slowed there
        assert r.linear_phase_s[1] < 0.5 * r.duration_s
        # at the end the envelope is the cycle the twin predicts (the twin made the record)
        assert r.measured_amplitude == pytest.approx(p.cycle_amplitude("x1_minus_x2"), rel=2e-7), text
    else:
        assert r.measured_regime == "STABLE" and r.measured_regime_reason == "decaying", text
    # the twin from the recorded first revolution follows the record it made
    assert r.rms_x1_residual_m <= X1_RESIDUAL * r.rms_x1_m, text
    assert r.innovation_revolutions > 10 and not r.model_mismatch and r.innovation_ratio <= MISMATCH_RATIO, text
    # one line per quantity, units the user reads, nothing printed as n/a
    assert "n/a" not in text and "± n/a" not in text
    assert "measured amplitude of x1 − x2 (half peak-to-peak" in text and " µm" in text
    assert sum(line.startswith("measured growth rate") for line in text.splitlines()) == 1


def _only(kind: str, folder):
    """The 480 m/min sample with only its force (or only its state) and operating point."""
    src = BagReader(UNSTABLE)
    chans = src.scan()
    keep = {bags.OP_TYPE, bags.FORCE_TYPE if kind == "force" else bags.STATE_TYPE}
    w = BagWriter(folder / kind, fsync=False)
    for m in src.iter_messages():
        ch = chans[m.topic]
        if ch.msgtype not in keep:
            continue
        if m.topic not in w.topics:
            w.add_topic(m.topic, ch.msgtype, ch.msgdef, "", ch.offered_qos)
        w.write(m.topic, m.log_time_ns, m.data)
    w.close()
    return folder / kind


@needs_samples
@pytest.mark.parametrize("kind", ["force", "displacement"])
def test_force_only_and_displacement_only(tmp_path, kind):
    r = replay_recording(_only(kind, tmp_path))
    text = format_report(r)
    assert r.signal == ("force" if kind == "force" else "y")
    assert r.predicted_regime == "unstable" and r.regime_agreement, text
    if kind == "force":
        assert math.isnan(r.rms_x1_residual_m) and math.isnan(r.innovation_rms)
        assert "innovation: absent (needs both displacements" in text
        # the history from the force alone (the penetration by inverting the contact law)
        assert "force" in r.twin_start and r.rms_force_residual_N <= FORCE_RESIDUAL_FORCE_ONLY * r.rms_force_dev_N, text
        assert " kN" in text
    else:
        assert r.rms_x1_residual_m <= X1_RESIDUAL_DISPLACEMENT_ONLY * r.rms_x1_m


@needs_samples
def test_cli_replay_json_plot_and_errors(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    png = tmp_path / "r.png"
    out = subprocess.run([sys.executable, "-m", "nip_twin.cli", "replay", str(STABLE), "--json",
                          "--plot", str(png)], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["regime_agreement"] is True and d["predicted_regime"] == "stable"
    assert d["measured_regime"] == "STABLE" and d["model_mismatch"] is False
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
    as the live monitor): a twin on another cover circumference says so. The delays are
    τ = C/v (nip_twin/params.py delay_s): the recording's default cover, 1.728 m (config/nip.yaml)
    / (490/60 m/s) = 0.211592 s, the twin's 1.8 m / (490/60 m/s) = 0.220408 s."""
    other = NipParameters.default().with_values(cover_circumference_m=1.8)
    ps, _ = signals_from_recording(STABLE, base_params=other)
    note = [n for n in ps.notes if "does not match the twin's parameters" in n]
    assert note and "delay 0.211592 s received vs 0.220408 s" in note[0] and "--config" in note[0], ps.notes
    assert not any("does not match" in n for n in signals_from_recording(STABLE)[0].notes)


if __name__ == "__main__":      # python -m tests.test_twin_replay: the measured errors of the docstring
    import tempfile
    from pathlib import Path

    for regime, (bag, speed) in POINTS.items():
        r = replay_recording(bag)
        p = predict(NipParameters.default().with_values(speed_mpm=speed, thickness_mm=1.0))
        print(f"{speed:g} m/min: growth rate error {r.measured_growth_rate_per_s - p.growth_rate_per_s:+.2e} 1/s, "
              f"frequency error {r.measured_frequency_Hz - p.frequency_Hz:+.2e} Hz, envelope at the end / cycle "
              f"{r.measured_amplitude / p.cycle_amplitude('x1_minus_x2') - 1:+.2e}, x1 residual / RMS "
              f"{r.rms_x1_residual_m / r.rms_x1_m:.2e}")
    with tempfile.TemporaryDirectory() as d:
        for kind in ("force", "displacement"):
            r = replay_recording(_only(kind, Path(d)))
            print(f"480 m/min, {kind} only: x1 residual / RMS {r.rms_x1_residual_m / r.rms_x1_m:.2e}, "
                  f"force residual / RMS {r.rms_force_residual_N / r.rms_force_dev_N:.2e}")
