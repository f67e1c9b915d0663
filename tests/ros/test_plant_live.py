"""Plant data in, live (issue 13): a recording with a mill's standard types, topics, fields and
units (nip_twin.synthetic_plant: force in kN on wrench.force.z, both displacements in µm in
one Vector3Stamped, two bearing accelerometers in g as sensor_msgs/Imu, roll 2 upside down,
the speed as a bare Float64 in m/min; white noise on every signal) is played by the replay
node (a real process) into monitor processes configured only by parameters (topics, fields,
units, the speed topic; the nip's own parameters from a YAML file, as a mill would write it).

What is compared, and the tolerances:

* against the generator's truth (truth.json, truth.npz) at a growing (480 m/min, Re λ =
  +0.887 1/s) and a decaying (486 m/min, −0.626 1/s) point of ``far_parameters()``, for
  three selections (x1 − x2 from the displacement probes; the force; x1 − x2 from the two
  accelerometers on two topics, the displacement amplitude from the acceleration): each
  status with all estimates valid whose last sample lies from 2 s (``T_FROM_S``) to 0.5 s
  before the end of the record and where the true amplitude is at least 20 × the signal's
  noise (in the signal's displacement terms): amplitude within 2 % of the Hilbert envelope
  of the noise-free signal band-limited to [f/2, 3f/2] (:func:`band_envelope`), frequency
  within 0.1 Hz and growth rate within 0.1 1/s of the linearised root (the issue's figures);
* against the offline estimator over the same decoded samples (rosbags' reader, the same
  stamps and SI arithmetic; ``OnlineVibrationEstimator.update_block``, trace): each status whose
  accepted-sample count equals the samples up to its last stamp agrees within 1e-9 relative
  in amplitude, frequency and growth rate (the block and sample paths agree to ~1e-12); a
  monitor that lost samples in transport (counted in samples_missing and said in its status)
  is not compared, since which samples it lacks is unknown; at least one monitor must be
  (once in a clean-clone run no status of the displacement monitor had every sample: the
  counts were not printed then, they are now);
* the synchronised twin (nip_twin/replay/live.py) in the x1 − x2 and the accelerometer
  monitors' statuses (the latter from a1 and a2 apart, in displacement terms): at the
  record's parameters an innovation within 1.5× the sensor noise of x1 − x2 and no model
  mismatch; the force monitor says it is not computed; a fourth monitor on the same samples with the default parameters reports the
  mismatch (innovation ratio > 10; status and /diagnostics). The growing point with every
  selection; the decaying point (a 50 µm kick: the rolls' 48 Hz mode and the delay modes
  in the first revolutions, which the restart state now fits, nip_twin/replay/sync.py:
  innovation 1.00× the floor, was 1.24e-7 m = 1.75× the 7.07e-8 m noise) with the
  displacement probes alone, for its cost (one monitor at replay rate 0.5; it was 118 s with
  three monitors at 0.25);
* a foreign record (jitcdde, not the project's integrator; settled in a cycle from its first
  sample, a mill's names and axes) into one monitor: amplitude within 2 % of the true
  envelope at the end, LIMIT_CYCLE, the rig's twin at the noise floor (measured 1.01×);
* each bad selection of issue 13 item 4 gives its message naming topic and field, in the
  status (level ≥ WARN) and on /diagnostics: a field that does not exist (with the numeric
  fields listed), a zero signal, displacement µm read as m, a force in kN read as N, a
  speed in m/min read as m/s, a measured rate far from sample_rate_Hz; and, from a
  publisher in this process, non-finite values, duplicated and out-of-order stamps.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.signal import butter, sosfiltfilt

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402

from nip_twin.params import NipParameters  # noqa: E402
from nip_twin_msgs.msg import VibrationStatus  # noqa: E402

from ros_helpers import unique_namespace  # noqa: E402
from test_monitor_node import true_envelope  # noqa: E402
from tests.foreign.fixtures import foreign_jitcdde_module, foreign_record  # noqa: E402,F401

FS = 2500.0
NOISE = dict(noise_um=0.05, noise_kN=0.01, noise_g=0.002)
#: point -> (speed [m/min], initial x1 [m], duration [s])
POINTS = {"growing": (480.0, 1e-6, 5.0), "decaying": (486.0, 5e-5, 5.0)}
AMPLITUDE_REL_TOL, FREQUENCY_ABS_TOL, GROWTH_ABS_TOL = 0.02, 0.1, 0.1
OFFLINE_REL_TOL = 1e-9
SNR_MIN = 20.0
#: statuses compared with the truth from this time into the record on: the constant initial
#: history excites every characteristic root (77 ± k/τ Hz); the ones beside the rightmost
#: beat in the envelope (±2.5 % at 1.5 s, ±1 % at 2 s in the noise-free force), and decay
T_FROM_S = 2.0
G0 = 9.80665
P = "/plant/nip"

#: selection -> (monitor parameters, truth quantity, noise std of the signal [SI of the quantity])
SELECTIONS = {
    "displacement": (["input_topic:=" + P + "/displacement", "signal_field:=vector.x", "x2_field:=vector.y",
                      "signal_unit:=um"], "y", math.sqrt(2) * NOISE["noise_um"] * 1e-6),
    "force": (["input_topic:=" + P + "/force", "signal_field:=wrench.force.z", "signal_unit:=kN",
               "signal:=force"], "force", NOISE["noise_kN"] * 1e3),
    "accelerometers": (["input_topic:=" + P + "/roll1/imu", "signal_field:=linear_acceleration.z",
                        "x2_topic:=" + P + "/roll2/imu", "x2_field:=linear_acceleration.z", "x2_sign:=-1",
                        "signal_unit:=g"], "y", math.sqrt(2) * NOISE["noise_g"] * G0),
}


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    """Both recordings and the nip's parameter file (and one of the default parameters)."""
    from nip_twin.synthetic_plant import far_parameters, standard_layout, write_plant_recording

    root = tmp_path_factory.mktemp("plant")
    out = {}
    for name, (speed, x0, dur) in POINTS.items():
        truth = write_plant_recording(root / name, far_parameters(speed_mpm=speed), standard_layout(**NOISE),
                                      dur, FS, initial=(x0, 0.0, 0.0, 0.0), seed=11)
        out[name] = (root / name, truth)
    params = root / "nip.yaml"
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": far_parameters().to_mapping()}}))
    default = root / "default.yaml"
    default.write_text(yaml.safe_dump({"/**": {"ros__parameters": NipParameters.default().to_mapping()}}))
    out["default_params"] = str(default)
    return out, str(params)


class Statuses:
    """The vibration_status and /diagnostics of one monitor namespace."""

    def __init__(self, probe, ns):
        self.ns, self.name, self.statuses, self.diags = ns, ns.strip("/"), [], []
        probe.node.create_subscription(VibrationStatus, f"{ns}/vibration_status", self.statuses.append, 1000)
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 1000)

    def _on_diag(self, msg):
        self.diags.extend(s for s in msg.status if s.hardware_id == self.name)

    def diag_values(self):
        return {kv.key: kv.value for kv in self.diags[-1].values} if self.diags else {}


def start_monitor(launch, probe, params_file, tag, args, extra=(), speed_topic=True, worker="process"):
    ns = unique_namespace(tag)
    col = Statuses(probe, ns)
    proc = launch("monitor", "--params-file", params_file, "-r", f"__ns:={ns}", "-p", f"nip_name:={ns.strip('/')}",
                  "-p", "input:=generic", "-p", f"sample_rate_Hz:={FS}", "-p", "operating_point_source:=parameters",
                  *(("-p", f"speed_topic:={P}/speed") if speed_topic else ()), "-p", "queue_depth:=20000",
                  "-p", "status_rate_Hz:=20.0", "-p", f"prediction_worker:={worker}",
                  *(a for arg in (*args, *extra) for a in ("-p", arg)), name=f"mon_{tag}")
    return proc, col


def play(launch, bag, topics, name="replay", rate=0.25, subscribers=1):
    return launch("replay", "-p", f"bag:={bag}", "-p", f"rate:={rate}", "-p", f"wait_for_subscribers:={subscribers}",
                  "-p", "wait_timeout_s:=120.0", "-p", "topics:=[" + ",".join(topics) + "]", name=name)


def _topics_of(args):
    return [a.split(":=", 1)[1] for a in args if a.startswith(("input_topic:=", "x2_topic:="))]


def band_envelope(t, y, f0):
    """The true amplitude of the vibration in ``y`` (noise-free): the Hilbert envelope
    (exponential trend divided out, tests/ros/test_monitor_node.py) of ``y`` band-limited
    without phase shift to [f0/2, 3 f0/2] — without the mean and the harmonics of the contact
    law's nonlinearity (2 f0, ...), which the estimator's band-pass also removes."""
    sos = butter(4, [0.5 * f0, 1.5 * f0], btype="band", fs=FS, output="sos")
    return true_envelope(t, sosfiltfilt(sos, y - np.mean(y)))


# ---------------------------------------------------------------------------- offline twin
def offline_samples(bag, selection):
    """(t [s], value [SI]) of a selection from the recording, decoded with rosbags' reader, with
    the monitor's stamps (sec + nanosec·1e-9) and arithmetic (nip_twin.signals.SignalSelector)."""
    from rosbags.highlevel import AnyReader

    streams = {}
    with AnyReader([Path(bag)]) as r:
        for c, _, raw in r.messages([c for c in r.connections if c.topic.startswith(P)]):
            m = r.deserialize(raw, c.msgtype)
            streams.setdefault(c.topic, []).append(m)
    stamp = lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # noqa: E731
    if selection == "displacement":
        ms = streams[P + "/displacement"]
        return np.array([stamp(m) for m in ms]), np.array([(m.vector.x - m.vector.y) * 1e-6 for m in ms])
    if selection == "force":
        ms = streams[P + "/force"]
        return np.array([stamp(m) for m in ms]), np.array([m.wrench.force.z * 1e3 for m in ms])
    m1, m2 = streams[P + "/roll1/imu"], streams[P + "/roll2/imu"]
    assert [stamp(a) for a in m1] == [stamp(b) for b in m2]
    return (np.array([stamp(m) for m in m1]),
            np.array([a.linear_acceleration.z * G0 - b.linear_acceleration.z * -G0 for a, b in zip(m1, m2)]))


def offline_trace(t, v, selection):
    from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator
    from nip_twin.plant_inputs import DerivativeEstimator

    cfg = EstimatorConfig(sample_rate_Hz=FS)
    est = DerivativeEstimator(cfg, 2) if selection == "accelerometers" else OnlineVibrationEstimator(cfg)
    if selection != "accelerometers":
        return est.update_block(t, v, trace=True), None
    # the displacement amplitude after each sample: the estimator's own conversion, sample by sample
    out = []
    for ti, vi in zip(t.tolist(), v.tolist()):
        est.update(ti, vi)
        e = est.estimate()
        out.append((e.amplitude, e.frequency_Hz, e.growth_rate_per_s))
    return None, np.array(out)


# ---------------------------------------------------------------------------- the live path
#: point -> (selections monitored, replay rate): the growing point takes every selection and
#: the default twin's monitor; the decaying one (the kick's transients: what the restart state
#: must fit) the displacement probes alone, so one monitor plays it at twice the rate
LIVE_POINTS = {"growing": (tuple(SELECTIONS), 0.25), "decaying": (("displacement",), 0.5)}


@pytest.mark.parametrize("point", list(LIVE_POINTS))
def test_live_estimates_match_the_truth_and_the_offline_estimator(point, plant, launch, probe):
    recordings, params_file = plant
    bag, truth = recordings[point]
    op = truth["operating_points"][0]
    chosen, rate = LIVE_POINTS[point]
    mons = {sel: start_monitor(launch, probe, params_file, sel[:4], SELECTIONS[sel][0]) for sel in chosen}
    if point == "growing":     # the same x1 − x2 into a monitor of the default twin: a model mismatch
        mons["mismatch"] = start_monitor(launch, probe, recordings["default_params"], "mism",
                                         SELECTIONS["displacement"][0])
    # the speed alone first: each monitor's prediction (worker start-up, numba, the stability
    # assessment: tens of seconds of CPU for three monitors on a loaded 2-core machine) is
    # ready and cached before the samples come, so no monitor starves while they stream
    prime = play(launch, bag, [P + "/speed"], name=f"prime_{point}", rate=100.0, subscribers=len(mons))
    for sel, (_, col) in mons.items():
        probe.spin_until(lambda: col.statuses and col.statuses[-1].prediction_state == "ready", 240.0,
                         f"{sel}: the prediction at the recorded speed")
    assert prime.proc.wait(60) == 0, prime.output()
    topics = sorted({t for sel in chosen for t in _topics_of(SELECTIONS[sel][0])} | {P + "/speed"})
    mismatch = mons.pop("mismatch", None)
    rep = play(launch, bag, topics, name=f"replay_{point}", rate=rate)
    t_end = truth["epoch_s"] + truth["duration_s"]

    def done():
        return all(c.statuses and c.statuses[-1].last_sample_time >= t_end - 1e-6 for _, c in mons.values())

    probe.spin_until(lambda: done() or not rep.alive(), 300.0, "the whole record played")
    if mismatch is not None:
        _, mcol = mismatch
        probe.spin_until(lambda: mcol.statuses and mcol.statuses[-1].last_sample_time >= t_end - 1e-6, 60.0,
                         "the default twin's monitor at the end of the record")
    try:
        probe.spin_until(done, 30.0, "every monitor at the end of the record")
    except AssertionError:
        where = {sel: (c.statuses[-1].last_sample_time - truth["epoch_s"], c.statuses[-1].samples_accepted,
                       c.statuses[-1].message) if c.statuses else None for sel, (_, c) in mons.items()}
        raise AssertionError(f"not every monitor reached the end: {where}; {rep.output()[-2000:]}") from None
    assert rep.proc.wait(60) == 0, rep.output()

    clean = np.load(Path(bag) / "truth.npz")
    t_rel = clean["t"]
    report, lossy = [], []
    for sel, (proc, col) in mons.items():
        assert proc.alive(), proc.output()
        _, quantity, noise = SELECTIONS[sel]
        env = band_envelope(t_rel, clean[quantity], op["frequency_Hz"])
        if sel == "accelerometers":   # the noise in displacement terms: / |λ|²
            noise /= (op["growth_rate_per_s"] ** 2 + (2 * math.pi * op["frequency_Hz"]) ** 2)
        checked = []
        for s in col.statuses:
            tr = s.last_sample_time - truth["epoch_s"]
            if not (s.amplitude_valid and s.frequency_valid and s.growth_rate_valid
                    and T_FROM_S <= tr <= truth["duration_s"] - 0.5):
                continue
            i = int(round(tr * FS))
            assert abs(t_rel[i] - tr) < 1e-6
            if env[i] < SNR_MIN * noise:
                continue
            checked.append((s.measured_amplitude / env[i] - 1.0, s.measured_frequency - op["frequency_Hz"],
                            s.measured_growth_rate - op["growth_rate_per_s"]))
        assert len(checked) >= 5, (sel, len(checked), [
            (round(s.last_sample_time - truth["epoch_s"], 2), s.amplitude_valid, s.frequency_valid, s.growth_rate_valid)
            for s in col.statuses][::5], noise)
        err = np.array(checked)
        worst = np.max(np.abs(err), axis=0)
        assert worst[0] < AMPLITUDE_REL_TOL, (sel, err[:, 0])
        assert worst[1] < FREQUENCY_ABS_TOL, (sel, err[:, 1])
        assert worst[2] < GROWTH_ABS_TOL, (sel, err[:, 2])
        last = col.statuses[-1]
        assert last.signal == ("force" if sel == "force" else "x1_minus_x2")
        values = col.diag_values()
        assert values["time_source"] == "auto: header.stamp", values
        assert ("acceleration" in values["amplitude_conversion"]) == (sel == "accelerometers"), values
        if sel == "accelerometers":
            assert "displacement amplitude from acceleration" in last.message, last.message
        if sel != "force":   # the synchronised twin at the record's parameters follows the plant
            # (accelerometers: from a1 and a2 apart, in displacement terms; in-process on these
            # records 1.00× and 1.01× the floor, the default twin 126× and 37×)
            assert last.innovation_rms <= 1.5 * noise and not last.model_mismatch, (last.innovation_rms, noise)
            assert "the twin follows the plant" in values["innovation"], values["innovation"]
            assert ("from the bearing accelerations" in values["innovation"]) == (sel == "accelerometers")
            report.append(f"{sel} innovation {last.innovation_ratio:.3g} × the floor")
        else:                       # the twin's state needs the displacements (or both accelerations)
            assert math.isnan(last.innovation_rms) and not last.model_mismatch
            assert values["innovation"].startswith("not computed"), values["innovation"]
        # plumbing, not accuracy: the operating point came from the speed topic (m/min) and the
        # monitor's prediction is at it (the truth's root is the same rightmost() on the same
        # parameters, so this shows the point and the parameter file arrived; the estimates'
        # accuracy is the truth comparison above)
        ready = [s for s in col.statuses if s.prediction_state == "ready"]
        assert ready and ready[-1].operating_speed == pytest.approx(op["speed_mpm"] / 60.0)
        assert ready[-1].rightmost_root_real == pytest.approx(op["growth_rate_per_s"], abs=1e-3)

        # the offline estimator over the same samples: from the first one the monitor got (where
        # its subscription matched after the replay's first samples went out, every status is
        # short by the same count and none is missing after it: the offline run starts there)
        t, v = offline_samples(bag, sel)
        first = 0
        if col.statuses[-1].samples_missing == 0:
            short = {int(np.searchsorted(t, s.last_sample_time)) + 1 - s.samples_accepted
                     for s in col.statuses if s.samples_accepted}
            if len(short) == 1 and 0 < min(short) < t.size // 10:
                first = short.pop()
                report.append(f"{sel}: the first {first} samples were published before it received any")
        trace, conv = offline_trace(t[first:], v[first:], sel)
        same, dev = 0, 0.0
        for s in col.statuses:
            k = int(np.searchsorted(t, s.last_sample_time))
            if not (s.amplitude_valid and s.growth_rate_valid and k < t.size and t[k] == s.last_sample_time
                    and s.samples_accepted == k + 1 - first):
                continue
            k -= first
            off = (trace.amplitude[k], trace.frequency_Hz[k], trace.growth_rate_per_s[k]) if conv is None else conv[k]
            live = (s.measured_amplitude, s.measured_frequency, s.measured_growth_rate)
            rel = max(abs(a - b) / abs(b) for a, b in zip(live, off))
            dev = max(dev, rel)
            same += 1
        end = col.statuses[-1]
        if same < 5 and end.samples_missing > 0:
            # a transport loss (counted, and said): which samples are missing the test cannot
            # know, so the sample-exact comparison is not possible for this monitor in this run
            assert "samples missing" in " ".join(s.message for s in col.statuses), [s.message for s in col.statuses][-3:]
            report.append(f"{sel}: {end.samples_missing} samples lost in transport, offline comparison not possible")
            lossy.append(sel)
            continue
        assert same >= 5, (sel, same, "statuses with every sample delivered",
                           (end.samples_accepted, t.size, end.samples_out_of_order, end.samples_missing), [
            (s.samples_accepted, int(np.searchsorted(t, s.last_sample_time)) + 1, s.samples_out_of_order,
             s.samples_missing) for s in col.statuses if s.samples_accepted][::10])
        assert dev < OFFLINE_REL_TOL, (sel, dev)
        report.append(f"{sel}: {len(checked)} statuses vs truth, max |amp err| {worst[0] * 100:.2f} %, "
                      f"|f err| {worst[1]:.3f} Hz, |σ err| {worst[2]:.3f} 1/s; {same} vs offline, max rel {dev:.1e}")
    assert len(lossy) < len(mons), ("every monitor lost samples: no offline comparison", report)
    if mismatch is not None:
        mproc, mcol = mismatch
        assert mproc.alive(), mproc.output()
        last = mcol.statuses[-1]
        assert last.model_mismatch and last.innovation_ratio > 10, (last.innovation_ratio, last.innovation_rms)
        assert "MODEL MISMATCH" in mcol.diag_values()["innovation"]
        report.append(f"default twin: innovation {last.innovation_ratio:.3g} × the floor (mismatch)")
    print(f"\n{point} ({op['speed_mpm']:g} m/min, Re λ {op['growth_rate_per_s']:+.3f} 1/s): " + "; ".join(report))


# ---------------------------------------------------------------------------- a foreign record
def test_a_foreign_record_mid_vibration_live(foreign_record, tmp_path, launch, probe):  # noqa: F811
    """A record not from the project's integrator (jitcdde, tests/foreign: rig 1 far from the
    defaults, settled in a 123 µm RMS cycle from the logger's first sample, 0.2 µm and 50 N
    noise, a mill's topic names and axes) played by the replay node into one monitor configured
    by parameters: amplitude within 2 % of the true first-harmonic envelope at the record's end
    (the issue's bound), regime LIMIT_CYCLE (a settled vibration whatever the twin predicts),
    and the synchronised twin at the rig's parameters at the noise floor (≤ 1.5× the sensor
    noise of x1 − x2, as offline: 1.00× there)."""
    from tests.foreign.rigs import mill_layout

    rec = foreign_record(kind="settled", seed=1)
    ch = {c.topic.rsplit("/", 1)[-1]: c.topic for c in mill_layout(rec.seed)}
    params_file = tmp_path / "rig.yaml"
    params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": rec.params.to_mapping()}}))
    ns = unique_namespace("frgn")
    col = Statuses(probe, ns)
    mon = launch("monitor", "--params-file", str(params_file), "-r", f"__ns:={ns}", "-p", f"nip_name:={ns.strip('/')}",
                 "-p", "input:=generic", "-p", f"sample_rate_Hz:={FS}", "-p", "operating_point_source:=parameters",
                 "-p", f"speed_topic:={ch['line_speed']}", "-p", "queue_depth:=20000", "-p", "status_rate_Hz:=20.0",
                 "-p", f"input_topic:={ch['probes']}", "-p", "signal_field:=vector.y", "-p", "x2_field:=vector.z",
                 "-p", "signal_unit:=um", name="mon_foreign")
    prime = play(launch, rec.path, [ch["line_speed"]], name="prime_foreign", rate=100.0)
    probe.spin_until(lambda: col.statuses and col.statuses[-1].prediction_state == "ready", 240.0,
                     "the prediction at the recorded speed")
    assert prime.proc.wait(60) == 0, prime.output()
    rep = play(launch, rec.path, [ch["probes"], ch["line_speed"]], name="replay_foreign", rate=0.5)
    t_end = rec.truth["epoch_s"] + rec.truth["duration_s"]
    probe.spin_until(lambda: col.statuses and col.statuses[-1].last_sample_time >= t_end - 1e-6, 240.0,
                     "the whole record played")
    assert rep.proc.wait(60) == 0, rep.output()
    assert mon.alive(), mon.output()
    last = col.statuses[-1]
    true_end = rec.truth["envelope_end"]["y"]["first_harmonic"]
    assert last.amplitude_valid and last.measured_amplitude == pytest.approx(true_end, rel=0.02), (
        last.measured_amplitude, true_end)
    assert last.regime == VibrationStatus.REGIME_LIMIT_CYCLE, (last.regime, last.message)
    noise = math.sqrt(2.0) * rec.noise["displacement_m"]
    assert last.innovation_rms <= 1.5 * noise and not last.model_mismatch, (last.innovation_rms, noise)
    print(f"\nforeign settled record live: amplitude {last.measured_amplitude:.4g} m vs true {true_end:.4g} m, "
          f"regime {col.diag_values().get('regime')}, innovation {last.innovation_ratio:.3g} × the floor")


# ---------------------------------------------------------------------------- bad selections
BAD_SELECTIONS = {
    # name -> (monitor parameters, words the status and the diagnostics must hold)
    "missing": (["input_topic:=" + P + "/force", "signal_field:=wrench.force.w", "signal:=force", "signal_unit:=kN"],
                (P + "/force:wrench.force.w", "not found in a geometry_msgs/msg/WrenchStamped message",
                 "its numeric fields:", "wrench.force.z")),
    "zero": (["input_topic:=" + P + "/force", "signal_field:=wrench.force.x", "signal:=force", "signal_unit:=kN"],
             (P + "/force:wrench.force.x", "zero over")),
    "um_as_m": (["input_topic:=" + P + "/displacement", "signal_field:=vector.x", "signal:=x1", "signal_unit:=m"],
                (P + "/displacement:vector.x", "implausibly large", "is the unit mm or um?")),
    # 'N' quoted: unquoted, ROS reads N as YAML's boolean false
    "kN_as_N": (["input_topic:=" + P + "/force", "signal_field:=wrench.force.z", "signal:=force", "signal_unit:='N'"],
                (P + "/force:wrench.force.z", "mean force", "is the unit kN?")),
    "rate": (["input_topic:=" + P + "/force", "signal_field:=wrench.force.z", "signal:=force", "signal_unit:=kN",
              "sample_rate_Hz:=5000.0"], (P + "/force:wrench.force.z", "measured rate 2500 Hz from the stamps",
                                          "configured sample_rate_Hz 5000 Hz")),
}


def _has(col, words):
    ok = [s for s in col.statuses if s.level >= 1 and all(w in s.message for w in words)]
    diag = [d for d in col.diags if all(w in {kv.key: kv.value for kv in d.values}.get("input_problems", "")
                                        for w in words)]
    return bool(ok) and bool(diag)


def test_each_bad_selection_gives_its_message(plant, launch, probe):
    recordings, params_file = plant
    bag, _ = recordings["decaying"]
    mons = {name: start_monitor(launch, probe, params_file, "bad" + name[:3], args, worker="thread",
                                extra=["speed_unit:=m/s"] if name == "rate" else ())
            for name, (args, _) in BAD_SELECTIONS.items()}
    rep = play(launch, bag, [P + "/force", P + "/displacement", P + "/speed"], name="replay_bad")
    for name, (proc, col) in mons.items():
        words = BAD_SELECTIONS[name][1]
        probe.spin_until(lambda: _has(col, words) or not proc.alive(), 300.0, f"the message of '{name}': {words}")
        assert proc.alive(), proc.output()
        assert _has(col, words), (name, [s.message for s in col.statuses[-3:]])
        assert f"input: {words[0]}" in proc.output(), proc.output()[-3000:]    # logged (once per change)
    # the speed in m/min read as m/s: named, and no operating point from it
    _, col = mons["rate"]
    words = (P + "/speed:data", "(read as m/s) is outside the nip's 10 .. 3000 m/min: is the unit m/min?")
    probe.spin_until(lambda: _has(col, words), 60.0, "the speed unit message")
    assert col.statuses[-1].prediction_state == "none"
    # one log line per change, not per status
    out = mons["zero"][0].output()
    assert out.count("input: " + P + "/force:wrench.force.x: zero over") <= 2, out[-3000:]
    rep.stop()


def test_nonfinite_duplicated_and_out_of_order_stamps_are_named(launch, probe, plant):
    _, params_file = plant
    topic = unique_namespace("raw") + "/load_cell"
    proc, col = start_monitor(launch, probe, params_file, "raw", [f"input_topic:={topic}", "signal_field:=wrench.force.z",
                                                                 "signal:=force", "signal_unit:=kN"],
                              speed_topic=False, worker="thread")
    pub = probe.node.create_publisher(WrenchStamped, topic, 1000)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 60.0, "the monitor's subscription (from the graph)")
    msg = WrenchStamped()
    t0, n = 2000.0, 7500
    for k in range(n):
        kk = k - 1 if k % 100 == 50 else (k - 3 if k % 150 == 75 else k)    # duplicate / out of order
        t = t0 + kk / FS
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
        msg.wrench.force.z = math.nan if k % 50 == 20 else 45.0 + 0.5 * math.sin(2 * math.pi * 77.0 * (t - t0))
        pub.publish(msg)
        if k % 100 == 99:
            probe.spin_for(0.04)
    name = f"{topic}:wrench.force.z"
    for words in ((name, "non-finite values (NaN/inf)"), (name, "duplicated stamps"), (name, "stamps out of order")):
        probe.spin_until(lambda: _has(col, words), 30.0, f"the message {words}")
    st = col.statuses[-1]
    assert st.samples_nonfinite > 0 and st.samples_out_of_order > 0
    assert proc.alive(), proc.output()
    assert os.path.exists(proc.log_path)
