"""The monitor node end to end with real processes: simulator + monitor started like
`ros2 run nip_twin ...` in a private namespace, checked by an rclpy node in this process
over DDS (Fast DDS, isolated discovery by ./dev test).

What is compared, and the tolerances (docs/monitor.md, "End-to-end results"):

* regime and diagnostic level at a stable (490 m/min, 1.0 mm) and an unstable (480 m/min,
  1.0 mm) operating point of the default parameters;
* measured amplitude vs the simulator's true amplitude, computed here from the simulator's
  own samples (its ``state_batch`` messages, the same samples as ``state``, one message per
  10 ms block; Hilbert envelope of x1 − x2, exponential trend divided out, at the
  stamp of the last sample the status includes): within 2 %. The estimator's accuracy on the twin's output is 1 % of
  the Hilbert envelope (tests/test_estimators.py, offline, same 1 kHz samples); DDS delivers
  the same samples (reliable), so the only extra error is the Hilbert transform's own end
  and edge error on a finite record, kept small by evaluating ≥ 0.5 s inside the record;
* measured growth rate vs the predicted Re λ (the monitor's own prediction, which is also
  checked against the analysis here): within 0.01 1/s, the estimator's tested accuracy on
  the twin's output (the simulator starts from 1e-8 m so the run stays linear: the normal
  form's cubic term changes the growth by < 1e-6 relative at that amplitude);
* a run-time speed change on the simulator moves the monitor's prediction (it follows the
  ``operating_point`` topic), and the regime follows;
* STALE when the input stops; NaN samples are skipped, counted and reported (WARN); a bad
  parameter update is refused with the library's message and the node keeps running.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from scipy.signal import hilbert  # noqa: E402

from nip_twin_msgs.msg import NipStateBatch, VibrationStatus  # noqa: E402

from ros_helpers import REPO_ROOT, set_parameters, unique_namespace  # noqa: E402

CONFIG = os.path.join(REPO_ROOT, "config", "nip.yaml")
AMPLITUDE_REL_TOL = 0.02
GROWTH_ABS_TOL = 0.01     # 1/s
# The two tolerances: docs/monitor.md "Asserted tolerances" (the estimator's tested accuracy on
# the twin's output; measured 1.4e-3 1/s and 0.41 % in the table above them).
#: Re λ of the rightmost root at the default parameters, 1 mm [1/s]: regression values of
#: ``nip-twin predict --speed-mpm 490 --json`` / ``--speed-mpm 480 --json`` (growth_rate_per_s
#: −1.32163, +0.59315; docs/parameters.md's calibration table; the roots themselves are
#: checked against Lambert W in tests/analysis/test_roots.py), asserted to ±2e-4.
RE_LAMBDA_490_PER_S = -1.3216
RE_LAMBDA_480_PER_S = 0.5931


def start_pair(launch, chk, ns, speed_mpm, *monitor_args, x1_0="1e-8"):
    """Monitor + simulator in ``ns``. The first prediction of a fresh monitor takes seconds
    (worker process start-up and the stability assessment; 5-15 s on a loaded 2-core
    machine), during which the simulated nip would decay into rounding noise (490 m/min)
    or grow out of the linear range (480 m/min). So a first simulator publishes only the
    operating point until the prediction is ready, and is replaced by a fresh one at the
    same operating point: the prediction comes from the monitor's cache at once, and the
    estimators start on the fresh simulator's first sample."""
    name = ns.strip("/")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", f"nip_name:={name}",
                 *monitor_args, name="mon_" + name)
    sim_args = ("--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", f"speed_mpm:={speed_mpm}",
                "-p", f"initial_x1_m:={x1_0}")
    sim0 = launch("simulator", *sim_args, "-p", "publish_samples:=false", name="sim0_" + name)
    chk.wait_for(lambda s: s.prediction_state == "ready", 120.0, "the first prediction")
    assert sim0.stop() == 0, sim0.output()
    n0 = len(chk.statuses)
    sim = launch("simulator", *sim_args, "-p", "publish_batch:=true", name="sim_" + name)
    return sim, mon, n0


class Checker:
    """Collects the simulator's states (raw ``state_batch`` messages: one per 10 ms block, so
    this process keeps up with 1 kHz on a loaded machine), the monitor's statuses and
    diagnostics."""

    def __init__(self, probe, ns, states=True):
        self.probe, self.ns, self.name = probe, ns, ns.strip("/")
        self.raw_batches, self.statuses, self.diags = [], [], []
        node = probe.node
        self.subs = [node.create_subscription(VibrationStatus, f"{ns}/vibration_status",
                                              self.statuses.append, 100),
                     node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100)]
        if states:
            self.subs.append(node.create_subscription(NipStateBatch, f"{ns}/state_batch", self.raw_batches.append,
                                                      1000, raw=True))

    def _on_diag(self, msg):
        self.diags.extend(s for s in msg.status if s.hardware_id == self.name)

    def wait_for(self, pred, timeout, what):
        self.probe.spin_until(lambda: bool(self.statuses) and pred(self.statuses[-1]), timeout, what)
        return self.statuses[-1]

    def true_segments(self, quantity="x1_minus_x2", min_s=1.5):
        """[(t [s], x1 − x2 [m] or contact force − its mean [N]), ...] for each gap-free run
        of received samples at least ``min_s`` long (DDS keeps the last 100 blocks for a slow
        reader; a longer stall leaves a hole), longest first."""
        ts, ys = [], []
        for raw in self.raw_batches:
            msg = deserialize_message(raw, NipStateBatch)
            t0 = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            ts.append(t0 + np.round(np.arange(len(msg.x1)) * msg.sample_period * 1e9).astype(np.int64))
            ys.append(np.asarray(msg.contact_force) if quantity == "force"
                      else np.asarray(msg.x1) - np.asarray(msg.x2))
        if not ts:
            return []
        t_ns, y = np.concatenate(ts), np.concatenate(ys)
        breaks = np.flatnonzero(np.diff(t_ns) != 1_000_000) + 1
        bounds = np.concatenate([[0], breaks, [t_ns.size]])
        runs = sorted(zip(bounds[:-1], bounds[1:]), key=lambda r: r[0] - r[1])
        out = []
        for a, b in runs:
            if (b - a) * 1e-3 >= min_s:
                yy = y[a:b]
                out.append((t_ns[a:b] * 1e-9, yy - np.mean(yy) if quantity == "force" else yy))
        return out


def _level(b):
    return b[0] if isinstance(b, (bytes, bytearray)) else int(b)


OK, WARN, ERROR, STALE = (_level(DiagnosticStatus.OK), _level(DiagnosticStatus.WARN),
                          _level(DiagnosticStatus.ERROR), _level(DiagnosticStatus.STALE))


def true_envelope(t, y):
    """Amplitude of y(t) from the simulator's samples alone: the Hilbert envelope of y with its
    exponential trend divided out (fitted to the log-envelope of the middle of the record), so
    the periodic extension that the FFT assumes has no jump between a large start and a small
    end of a decaying record (or the reverse when growing), then multiplied back."""
    tm = t - t[len(t) // 2]
    mid = slice(len(t) // 10, len(t) - len(t) // 10)
    sigma = 0.0
    for _ in range(3):
        w = np.exp(-sigma * tm)
        env = np.abs(hilbert(y * w)) / w
        sigma = np.polyfit(tm[mid], np.log(env[mid]), 1)[0]
    w = np.exp(-sigma * tm)
    return np.abs(hilbert(y * w)) / w


def _segment_of(segments, status):
    """The (t, ...) run whose inside (≥ 0.5 s from either end) holds the status's last sample."""
    for seg in segments:
        t = seg[0]
        if status.amplitude_valid and t[0] + 0.5 <= status.last_sample_time <= t[-1] - 0.5:
            return seg
    return None


def check_amplitude_against_truth(checker, statuses, quantity="x1_minus_x2"):
    """Each status with a valid amplitude whose last sample lies ≥ 0.5 s inside a gap-free
    run of received samples, against the Hilbert envelope of that run there. Returns the
    relative errors."""
    segments = [(t, true_envelope(t, y)) for t, y in checker.true_segments(quantity)]
    errs = []
    for s in statuses:
        seg = _segment_of(segments, s)
        if seg is not None:
            t, env = seg
            i = int(round((s.last_sample_time - t[0]) * 1000.0))
            assert abs(t[i] - s.last_sample_time) < 1e-6
            errs.append(s.measured_amplitude / env[i] - 1.0)
    spans = ", ".join(f"{t[0]:.2f}..{t[-1]:.2f}" for t, _ in segments)
    assert len(errs) >= 3, f"too few statuses inside the received record ({len(errs)}; runs {spans} s)"
    return np.array(errs)


def collect_window(chk, n0, quantity="x1_minus_x2", min_s=2.0, max_s=10.0, need=5):
    """The ready statuses from status n0 - 1 on, after spinning ``min_s`` and then on (up to
    ``max_s``) until ``need`` of them lie inside a received run: this process may match the
    fresh simulator's ``state_batch`` a second or more after the monitor did (DDS discovery
    on a loaded machine), so its record can start after the monitor's first valid status."""
    chk.probe.spin_for(min_s)
    end = time.monotonic() + max_s - min_s
    while True:
        window = [s for s in chk.statuses[n0 - 1:] if ready(s)]
        segments = chk.true_segments(quantity)
        if sum(_segment_of(segments, s) is not None for s in window) >= need or time.monotonic() > end:
            return window
        chk.probe.spin_for(0.5)


def ready(s):
    return s.prediction_state == "ready" and s.amplitude_valid and s.growth_rate_valid


@pytest.mark.parametrize("speed_mpm,stable,regime,level,re_lambda", [
    (490.0, True, VibrationStatus.REGIME_STABLE, OK, RE_LAMBDA_490_PER_S),
    (480.0, False, VibrationStatus.REGIME_GROWING, ERROR, RE_LAMBDA_480_PER_S),
])
def test_regime_amplitude_and_growth_end_to_end(launch, probe, speed_mpm, stable, regime, level, re_lambda):
    ns = unique_namespace("mon")
    chk = Checker(probe, ns)
    x1_0 = "1e-6" if stable else "1e-8"
    sim, mon, _ = start_pair(launch, chk, ns, speed_mpm, x1_0=x1_0)
    first = chk.wait_for(ready, 60.0, "a valid status with the prediction ready")
    n0 = len(chk.statuses)
    window = collect_window(chk, n0)
    assert sim.alive(), sim.output()
    assert mon.alive(), mon.output()
    assert len(window) >= 10, mon.output()
    last = window[-1]

    # prediction: the monitor's, against the analysis (docs/parameters.md calibration table)
    assert last.predicted_stable is stable
    assert last.rightmost_root_real == pytest.approx(re_lambda, abs=2e-4)
    assert last.operating_speed == pytest.approx(speed_mpm / 60.0)
    assert last.stability_margin == pytest.approx(-last.rightmost_root_real)
    assert last.signal == "x1_minus_x2" and last.signal_unit == "m"

    # regime and level, in the status and on /diagnostics (hardware id = nip name)
    assert {s.regime for s in window} == {regime}, [s.message for s in window]
    assert {s.level for s in window} == {level}, [s.message for s in window]
    assert chk.diags, "no /diagnostics from the monitor"
    assert _level(chk.diags[-1].level) == level, chk.diags[-1].message
    values = {kv.key: kv.value for kv in chk.diags[-1].values}
    assert values["regime"] == ("STABLE" if stable else "GROWING")

    # growth rate vs predicted Re λ
    growth_err = np.array([s.measured_growth_rate - s.rightmost_root_real for s in window])
    assert np.max(np.abs(growth_err)) < GROWTH_ABS_TOL, growth_err
    assert all(s.growth_rate_error == pytest.approx(e) for s, e in zip(window, growth_err))
    assert np.all(np.abs([s.measured_frequency - s.rightmost_root_imag / (2 * math.pi) for s in window]) < 0.05)

    # amplitude vs the simulator's true amplitude
    errs = check_amplitude_against_truth(chk, window)
    assert np.max(np.abs(errs)) < AMPLITUDE_REL_TOL, errs
    # margins: measured as a fraction of the predicted cycle (subcritical at 490, supercritical at 480)
    assert last.limit_cycle_kind == (VibrationStatus.CYCLE_SUBCRITICAL if stable else VibrationStatus.CYCLE_SUPERCRITICAL)
    assert last.amplitude_ratio == pytest.approx(last.measured_amplitude / last.limit_cycle_amplitude)
    assert last.limit_cycle_amplitude == pytest.approx(2.0 * last.limit_cycle_amplitude_x1, rel=1e-6)
    # both the model's periodic orbits (nip_twin/prediction.py): not extrapolated
    assert not last.limit_cycle_extrapolated
    assert "EXTRAPOLATED" not in last.limit_cycle_meaning
    t_rec, _ = chk.true_segments()[0]
    print(f"\n{speed_mpm:g} m/min: first valid status {first.last_sample_time - t_rec[0]:.2f} s into the "
          f"received record; {len(window)} statuses; max |growth - Re λ| {np.max(np.abs(growth_err)):.2e} 1/s; "
          f"amplitude vs Hilbert: max |err| {np.max(np.abs(errs)) * 100:.3f} % over {len(errs)}; "
          f"regime {last.regime}, level {last.level}; {last.message}")

    # shutdown prints the comparison line
    rc = mon.stop()
    with open(mon.log_path) as f:
        out = f.read()
    assert rc == 0, out[-3000:]
    assert "monitor: nip " in out and "measured amplitude" in out and " vs predicted " in out, out[-2000:]


def test_runtime_speed_change_moves_the_prediction(launch, probe):
    ns = unique_namespace("spd")
    chk = Checker(probe, ns, states=False)
    sim, mon, _ = start_pair(launch, chk, ns, 490.0, x1_0="1e-6")
    before = chk.wait_for(ready, 60.0, "valid estimates at 490 m/min")
    assert before.predicted_stable and before.regime == VibrationStatus.REGIME_STABLE
    assert before.operating_speed == pytest.approx(490.0 / 60.0)
    n0 = len(chk.statuses)
    res = set_parameters(probe, f"{ns}/simulator", speed_mpm=480.0)
    assert res[0].successful, res[0].reason
    after = chk.wait_for(lambda s: s.prediction_state == "ready" and s.operating_speed == pytest.approx(8.0),
                         60.0, "the prediction at 480 m/min")
    # in between the status said the prediction was being recomputed
    states = [s.prediction_state for s in chk.statuses[n0:]]
    assert "pending" in states, states
    assert not after.predicted_stable
    assert after.rightmost_root_real == pytest.approx(RE_LAMBDA_480_PER_S, abs=2e-4)
    assert after.chatter_frequency > 0 and after.critical_thickness != before.critical_thickness
    assert after.limit_cycle_kind == VibrationStatus.CYCLE_SUPERCRITICAL
    # the measurement follows: the nip now grows at the new Re λ
    grown = chk.wait_for(lambda s: s.regime == VibrationStatus.REGIME_GROWING, 30.0, "regime GROWING at 480 m/min")
    assert grown.level == ERROR
    assert sim.alive() and mon.alive(), mon.output()


def test_stale_nan_samples_and_bad_parameters(launch, probe):
    """A displacement topic fed from this process: NaN samples are skipped and reported,
    the estimate stays right, the node goes STALE when the input stops, refuses a bad
    parameter with the library's message and keeps running."""
    ns = unique_namespace("stl")
    name = ns.strip("/")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", f"nip_name:={name}",
                 "-p", "input:=displacement", "-p", "signal:=x1", "-p", "operating_point_source:=parameters",
                 "-p", "stale_timeout_s:=1.0", name="mon_" + name)
    chk = Checker(probe, ns, states=False)
    pub = probe.node.create_publisher(PointStamped, f"{ns}/displacement", 1000)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 30.0, "the monitor's subscription")
    chk.wait_for(lambda s: s.prediction_state == "ready", 60.0, "the prediction from the node's parameters")
    stale = chk.wait_for(lambda s: s.level == STALE, 10.0, "STALE before any input")
    assert "no input yet" in stale.message

    amp, f = 1e-5, 80.0
    msg = PointStamped()
    n_nan = 0
    t0 = 1000.0
    for k in range(3000):
        t = t0 + k * 1e-3
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
        bad = k % 20 == 7
        n_nan += bad
        msg.point.x = float("nan") if bad else amp * math.sin(2 * math.pi * f * (t - t0))
        pub.publish(msg)
        if k % 100 == 99:
            probe.spin_for(0.05)        # 2 kHz of stamps per wall second: paced, nothing dropped
    st = chk.wait_for(lambda s: s.samples_accepted + s.samples_nonfinite >= 3000, 10.0, "all samples counted")
    assert st.samples_nonfinite == n_nan and st.samples_accepted == 3000 - n_nan
    assert st.amplitude_valid and st.measured_amplitude == pytest.approx(amp, rel=AMPLITUDE_REL_TOL)
    assert st.measured_frequency == pytest.approx(f, abs=0.1)
    assert any("non-finite samples skipped" in s.message and s.level == WARN
               for s in chk.statuses), [s.message for s in chk.statuses[-40:]]
    # input stops: STALE within stale_timeout_s (+ one status period + transport)
    t_stop = time.monotonic()
    st = chk.wait_for(lambda s: s.level == STALE, 5.0, "STALE after the input stopped")
    assert 0.6 <= time.monotonic() - t_stop <= 2.5
    assert st.input_age >= 1.0 and "no input for" in st.message
    probe.spin_until(lambda: chk.diags and _level(chk.diags[-1].level) == STALE, 5.0,
                     "STALE on /diagnostics")

    # bad parameter: refused with the library's message; the node runs on with the old value
    res = set_parameters(probe, f"{ns}/monitor", speed_mpm=float("nan"))
    assert not res[0].successful
    assert "speed_mpm" in res[0].reason and "out of range" in res[0].reason, res[0].reason
    res = set_parameters(probe, f"{ns}/monitor", growth_threshold_per_s=-1.0)
    assert not res[0].successful and "growth_threshold_per_s" in res[0].reason, res[0].reason
    assert mon.alive(), mon.output()
    # a good one moves the prediction (operating point from parameters)
    before = chk.statuses[-1]
    assert before.predicted_stable
    res = set_parameters(probe, f"{ns}/monitor", speed_mpm=480.0)
    assert res[0].successful, res[0].reason
    after = chk.wait_for(lambda s: s.prediction_state == "ready" and not s.predicted_stable, 60.0,
                         "the prediction at 480 m/min")
    assert after.operating_speed == pytest.approx(8.0)
    assert after.rightmost_root_real == pytest.approx(RE_LAMBDA_480_PER_S, abs=2e-4)
    assert mon.alive()


def test_timed_run_prints_the_comparison_and_exits(launch, probe):
    """``duration_s``: the node stops by itself after that much input time, prints the
    summary line (measured vs predicted) and exits 0 (the README's main job uses this)."""
    ns = unique_namespace("dur")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", "input:=displacement",
                 "-p", "operating_point_source:=parameters", "-p", "duration_s:=2.0", name="mon_dur")   # the amplitude is valid from ~1.5 s (docs/monitor.md)
    pub = probe.node.create_publisher(PointStamped, f"{ns}/displacement", 1000)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 30.0, "the monitor's subscription")
    msg = PointStamped()
    k = 0
    end = time.monotonic() + 60.0
    while mon.alive() and time.monotonic() < end:
        for _ in range(100):               # 100 samples (0.1 s of stamps) per 0.05 s
            t = 50.0 + k * 1e-3
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
            msg.point.x = 2e-5 * math.sin(2 * math.pi * 80.0 * (t - 50.0))
            pub.publish(msg)
            k += 1
        probe.spin_for(0.05)
    assert not mon.alive(), "the monitor did not stop after duration_s"
    assert mon.proc.returncode == 0
    with open(mon.log_path) as f:
        out = f.read()
    line = [ln for ln in out.splitlines() if ln.startswith("monitor: nip ")]
    assert line, out[-2000:]
    assert "at 490 m/min, 1 mm" in line[0] and "measured amplitude 2.0" in line[0], line[0]
    assert "vs predicted 2.278e-04 m" in line[0], line[0]     # the threshold orbit's x1 - x2


@pytest.mark.parametrize("args,text", [
    (("input:=bogus",), "parameter 'input' = 'bogus' is not allowed"),
    (("sample_rate_Hz:=0.5",), "sample_rate_Hz out of range"),
    # the estimators' limits, in node-parameter terms
    (("freq_max_Hz:=600.0",), "parameter 'sample_rate_Hz' = 1000 is too low for freq_max_Hz = 600: need "
                              "sample_rate_Hz > 1333 Hz, or freq_max_Hz < 450 Hz"),
    (("sample_rate_Hz:=500.0",), "parameter 'sample_rate_Hz' = 500 is too low for freq_max_Hz = 300: need "
                                 "sample_rate_Hz > 666.7 Hz, or freq_max_Hz < 225 Hz"),
    (("freq_min_Hz:=400.0",), "parameter 'freq_min_Hz' = 400 is not allowed with freq_max_Hz = 300: "
                              "freq_min_Hz must be below freq_max_Hz"),
    # issue 22 item 6: a load cell's field selected without signal:=force is refused, not read
    # as a displacement ("3.6e+07 mm ... is the unit mm or um?")
    (("input:=generic", "input_topic:=/plant/nip/force", "signal_field:=wrench.force.z"),
     "parameter 'signal_field' = 'wrench.force.z' on '/plant/nip/force' is a force, but signal = "
     "'x1_minus_x2' is a displacement: set signal:=force")])
def test_bad_start_parameters_are_refused_with_a_message(launch, args, text):
    mon = launch("monitor", *(a for arg in args for a in ("-p", arg)), name="mon_bad")
    assert mon.proc.wait(60) == 2
    with open(mon.log_path) as f:
        out = f.read()
    assert text in out and "Traceback" not in out, out
    assert "EstimatorConfig" not in out and "lowpass_Hz" not in out, out     # not node parameters


def test_force_input_end_to_end(launch, probe):
    """input:=force (WrenchStamped force.x) at the unstable point: the same regime, growth
    and amplitude tolerances, in newtons (the truth: the contact force of the simulator's
    states minus its mean, the static 60 kN)."""
    ns = unique_namespace("frc")
    chk = Checker(probe, ns)
    sim, mon, _ = start_pair(launch, chk, ns, 480.0, "-p", "input:=force", x1_0="1e-8")
    chk.wait_for(ready, 60.0, "a valid status with the prediction ready")
    n0 = len(chk.statuses)
    window = collect_window(chk, n0, "force")
    assert len(window) >= 10
    assert all(s.signal == "force" and s.signal_unit == "N" for s in window)
    assert {s.regime for s in window} == {VibrationStatus.REGIME_GROWING}
    assert {s.level for s in window} == {ERROR}
    growth_err = np.array([s.measured_growth_rate - s.rightmost_root_real for s in window])
    assert np.max(np.abs(growth_err)) < GROWTH_ABS_TOL, growth_err
    errs = check_amplitude_against_truth(chk, window, "force")
    assert np.max(np.abs(errs)) < AMPLITUDE_REL_TOL, errs
    last = window[-1]
    assert last.limit_cycle_amplitude == pytest.approx(last.limit_cycle_amplitude_x1 * 7.32e8, rel=0.01)
    print(f"\nforce input, 480 m/min: max |growth - Re λ| {np.max(np.abs(growth_err)):.2e} 1/s; amplitude vs "
          f"Hilbert: max |err| {np.max(np.abs(errs)) * 100:.3f} % over {len(errs)}; A = {last.measured_amplitude:.4g} N")
    assert sim.alive() and mon.alive()


def test_input_faults_no_operating_point_duplicates_burst_and_restart(launch, probe):
    """Monitor input faults over DDS (displacement input fed from this process): before any
    operating point the estimates run and the status says so (WARN); duplicate and inf
    samples are skipped and counted; a burst of 5000 samples published at once is taken
    (reliable, queue_depth 2000 + DDS history) or dropped without a crash, the drop
    visible as input gaps (WARN); a publisher that
    restarts at earlier stamps restarts the estimator; the estimate recovers each time; bad
    operating points are ignored with a message naming the value."""
    ns = unique_namespace("flt")
    name = ns.strip("/")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", f"nip_name:={name}",
                 "-p", "input:=displacement", "-p", "signal:=x1", "-p", "stale_timeout_s:=2.0",
                 name="mon_" + name)
    chk = Checker(probe, ns, states=False)
    msg = PointStamped()

    def new_publisher():
        # a history deeper than any stream sent: a reliable writer keeps every sample until the
        # monitor has it, also when the monitor is slow on a loaded machine (with 1000, once in
        # a clean-clone CI run under load, the paced first stream never counted 3000 +
        # duplicates within 20 s; overwritten samples are the likely cause, the counts were not
        # printed then: they are now); the burst's drops are the reader's history
        pub = probe.node.create_publisher(PointStamped, f"{ns}/displacement", 10000)
        probe.spin_until(lambda: pub.get_subscription_count() > 0, 30.0, "the monitor's subscription")
        return pub

    def send(pub, t0, n, amp, dup_every=0, inf_every=0, pace=True):
        dups = infs = 0
        for k in range(n):
            t = t0 + k * 1e-3
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
            bad = inf_every and k % inf_every == 3
            infs += bool(bad)
            msg.point.x = math.inf if bad else amp * math.sin(2 * math.pi * 80.0 * (t - t0))
            pub.publish(msg)
            if dup_every and k % dup_every == 5:
                pub.publish(msg)                  # the same stamp again
                dups += 1
            if pace and k % 100 == 99:
                probe.spin_for(0.05)
        return dups, infs

    pub = new_publisher()
    dups, infs = send(pub, 100.0, 3000, 1e-5, dup_every=50, inf_every=100)  # disjoint sets
    try:
        st = chk.wait_for(lambda s: s.samples_accepted + s.samples_nonfinite + s.samples_out_of_order >= 3000 + dups,
                          20.0, "the first stream counted")
    except AssertionError as exc:
        last = chk.statuses[-1] if chk.statuses else None
        raise AssertionError(f"{exc}: {3000 + dups} sent; last status " + (
            "none" if last is None else
            f"accepted {last.samples_accepted}, non-finite {last.samples_nonfinite}, out of order "
            f"{last.samples_out_of_order}, missing {last.samples_missing}, input resets {last.input_resets}, "
            f"last stamp {last.last_sample_time}")) from None
    assert st.prediction_state == "none" and "no operating point yet" in st.message and st.level == WARN
    assert st.samples_out_of_order == dups and st.samples_nonfinite == infs, (dups, infs, st)
    assert st.samples_missing == 0           # the inf samples arrived: bad values, not lost
    assert st.measured_amplitude == pytest.approx(1e-5, rel=AMPLITUDE_REL_TOL)
    assert any("duplicate samples skipped" in s.message for s in chk.statuses), [s.message for s in chk.statuses]

    # a burst: 5 s of stamps published as fast as possible, nothing spun meanwhile
    before = chk.statuses[-1]
    assert before.last_sample_time == pytest.approx(102.999, abs=1e-6)
    i_burst = len(chk.statuses)
    send(pub, 103.0, 5000, 2e-5, pace=False)
    st = chk.wait_for(lambda s: s.samples_accepted > before.samples_accepted + 1000 and s.last_sample_time > 107.5,
                      20.0, "the burst taken")
    got = st.samples_accepted - before.samples_accepted
    missing = st.samples_missing - before.samples_missing
    restarts = st.input_resets - before.input_resets
    reported = [m.message for m in chk.statuses[i_burst:] if "input gaps" in m.message or "samples missing" in m.message]
    print(f"\nburst: {got} of 5000 samples accepted, {missing} counted missing in bridged gaps, "
          f"{restarts} restarts after longer gaps; reported: {reported[:4]}")
    # every stamp up to the last one taken is accounted for: accepted, or missing in a gap of
    # the stamps (bridged, or longer: a restart, WARN "input gaps" besides) -- issue 22 item 5
    span = int(round((st.last_sample_time - before.last_sample_time) * 1000.0))
    assert got + missing == span, (got, missing, span)
    if restarts:
        assert any("input gaps" in m for m in reported)
    if missing:
        assert any("samples missing (gaps in the stamps: transport loss" in m.message and m.level >= WARN
                   for m in chk.statuses[i_burst:]), reported
        assert not any("from the stamps, configured" in m.message for m in chk.statuses[i_burst:])
    assert mon.alive(), mon.output()
    # then the stream goes on, paced (nothing lost): the amplitude is the burst's once the
    # estimator has warmed up again. Not asserted on the burst's own last status: where a long
    # gap restarted the estimator late in the burst (the loss pattern depends on the machine's
    # load), too few samples follow it for a valid amplitude, which is the right answer there.
    send(pub, 108.0, 3000, 2e-5)          # 400 periods after 103.0: the same phase
    st = chk.wait_for(lambda s: s.last_sample_time > 110.99 and s.amplitude_valid
                      and s.measured_amplitude == pytest.approx(2e-5, rel=0.05), 20.0,
                      "the amplitude on the stream after the burst")

    # the publisher restarts (new participant) with earlier stamps, as a restarted plant logger
    probe.node.destroy_publisher(pub)
    pub = new_publisher()
    resets = chk.statuses[-1].input_resets
    send(pub, 10.0, 3000, 3e-5)
    st = chk.wait_for(lambda s: s.input_resets > resets and s.amplitude_valid
                      and s.measured_amplitude == pytest.approx(3e-5, rel=AMPLITUDE_REL_TOL), 20.0,
                      "the estimate on the restarted stream")
    assert any("restarts" in s.message and s.level == WARN for s in chk.statuses[-40:])

    # bad operating points (NaN speed, negative thickness, unknown hold) are ignored with
    # the library's message; a good one then gives the prediction
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from nip_twin_msgs.msg import OperatingPoint

    op_pub = probe.node.create_publisher(OperatingPoint, f"{ns}/operating_point", QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    probe.spin_until(lambda: op_pub.get_subscription_count() > 0, 30.0, "the monitor's operating_point subscription")
    good = dict(speed=490.0 / 60.0, thickness=1.0e-3, held="load", nominal_force=60000.0)
    for bad, words in ((dict(good, speed=math.nan), ("'speed_mpm' = nan", "allowed [10, 3000]")),
                       (dict(good, thickness=-1.0e-3), ("'thickness_mm' = -1.0", "allowed [0.05, 50]")),
                       (dict(good, held="both"), ("'hold' = 'both'", "'load', 'penetration'"))):
        op_pub.publish(OperatingPoint(**bad))
        probe.spin_until(lambda: all(w in mon.output() for w in words), 10.0, f"the warning naming {words}")
    assert mon.output().count("ignored operating point") == 3
    assert chk.statuses[-1].prediction_state == "none" and mon.alive()
    op_pub.publish(OperatingPoint(**good))
    st = chk.wait_for(lambda s: s.prediction_state == "ready", 120.0, "the prediction from the good operating point")
    assert st.predicted_stable and st.operating_speed == pytest.approx(490.0 / 60.0)

    # and STALE once it stops, then still alive
    chk.wait_for(lambda s: s.level == STALE, 10.0, "STALE after the input stopped")
    assert mon.alive(), mon.output()


def test_an_operating_point_from_other_parameters_is_warned_about(launch, probe):
    """An operating point whose delay (another cover circumference) or nominal penetration
    (another contact law) is not what this monitor's parameters give there: one WARN log line
    per change, the status message and level (OK raised to WARN) and the diagnostics say so; a
    matching one clears it. The samples come from a simulator at the stable 490 m/min (level
    OK); the wrong operating points are published from this process on the same topic."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from nip_twin.params import NipParameters
    from nip_twin_msgs.msg import OperatingPoint

    ns = unique_namespace("opm")
    name = ns.strip("/")
    chk = Checker(probe, ns, states=False)
    sim, mon, _ = start_pair(launch, chk, ns, 490.0, x1_0="1e-6")
    chk.wait_for(lambda s: ready(s) and s.level == OK, 60.0, "level OK at 490 m/min")
    assert "does not match this node's parameters" not in mon.output()
    op_pub = probe.node.create_publisher(OperatingPoint, f"{ns}/operating_point", QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    probe.spin_until(lambda: op_pub.get_subscription_count() > 0, 30.0, "the monitor's operating_point subscription")
    p = NipParameters.from_yaml(CONFIG).with_values(speed_mpm=490.0)

    def op(**changes):
        m = OperatingPoint(speed=p.speed_mps, speed_mpm=p.speed_mps * 60.0, thickness=p.thickness_m,
                           thickness_mm=p.thickness_m * 1e3, nominal_force=p.static_force_N,
                           nominal_penetration=p.penetration_m, delay=p.delay_s, held=p.hold)
        for k, v in changes.items():
            setattr(m, k, v)
        return m

    def warnings():
        return mon.output().count("does not match this node's parameters")

    # another cover circumference: the delay differs
    wrong_delay = p.delay_s * 1.1
    op_pub.publish(op(delay=wrong_delay))
    st = chk.wait_for(lambda s: "does not match this node's parameters" in s.message, 10.0, "the mismatch in the status")
    assert st.level == WARN and st.prediction_state == "ready" and st.regime == VibrationStatus.REGIME_STABLE, st
    assert f"delay {wrong_delay:.6g} s received vs {p.delay_s:.6g} s" in st.message, st.message
    probe.spin_until(lambda: any(d.hardware_id == name and _level(d.level) == WARN and any(
        kv.key == "operating_point_mismatch" and "delay" in kv.value for kv in d.values) for d in chk.diags[-5:]),
        10.0, "the mismatch on /diagnostics")
    probe.spin_until(lambda: warnings() == 1, 10.0, "the WARN log line")
    op_pub.publish(op(delay=wrong_delay))           # the same again: no second log line
    probe.spin_for(1.0)
    assert warnings() == 1, mon.output()[-3000:]

    # another contact law: the nominal penetration at this load differs (held: load)
    op_pub.publish(op(nominal_penetration=p.penetration_m * 1.2))
    st = chk.wait_for(lambda s: "nominal_penetration" in s.message and "delay" not in s.message, 10.0,
                      "the penetration mismatch")
    assert st.level == WARN
    probe.spin_until(lambda: warnings() == 2, 10.0, "a second WARN line for the change")

    # matching again: cleared, level OK
    op_pub.publish(op())
    chk.wait_for(lambda s: "does not match" not in s.message and s.level == OK, 10.0, "the mismatch cleared")
    probe.spin_until(lambda: "matches this node's parameters again" in mon.output(), 10.0, "the log line")
    probe.spin_until(lambda: any(d.hardware_id == name and {kv.key: kv.value for kv in d.values}.get(
        "operating_point_mismatch") == "none" for d in chk.diags[-5:]), 10.0, "the diagnostics cleared")
    assert sim.alive() and mon.alive(), mon.output()


def test_noise_alone_gives_no_valid_estimate_and_the_status_carries_the_floor(launch, probe):
    """White sensor noise only (0.2 µm at 1 kHz), over DDS: no valid frequency or growth rate
    in any status, and VibrationStatus / /diagnostics carry the noise floor, the SNR and the
    standard errors (issue 14)."""
    ns = unique_namespace("noise")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", "input:=displacement",
                 "-p", "signal:=x1", "-p", "operating_point_source:=parameters", name="mon_noise")
    got, diags = [], []
    probe.node.create_subscription(VibrationStatus, f"{ns}/vibration_status", got.append, 100)
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 100)
    pub = probe.node.create_publisher(PointStamped, f"{ns}/displacement", 1000)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 30.0, "the monitor's subscription")
    rng = np.random.default_rng(7)
    msg, k, sigma = PointStamped(), 0, 2e-7
    while k < 6000 and mon.alive():
        for _ in range(100):
            t = 100.0 + k * 1e-3
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
            msg.point.x = float(rng.normal(0.0, sigma))
            pub.publish(msg)
            k += 1
        probe.spin_for(0.1)
    probe.spin_for(0.3)
    late = [s for s in got if s.last_sample_time > 102.0]
    assert len(late) >= 5, (len(got), mon.output()[-2000:])
    assert not any(s.frequency_valid or s.growth_rate_valid for s in late)
    fed = [s for s in late if "no input" not in s.message]     # before the stream ends (STALE after 1 s)
    assert fed, [s.message for s in late]
    last = fed[-1]
    assert 0.3 * sigma < last.noise_floor < 3 * sigma and last.snr_db < 6.0, (last.noise_floor, last.snr_db)
    assert "noise floor" in last.message, last.message
    mine = [kv for a in diags for st in a.status if st.hardware_id == "nip" and ns in st.name for kv in st.values]
    keys = {kv.key for kv in mine}
    assert {"noise_floor", "snr_dB", "amplitude_se", "frequency_se_Hz", "growth_rate_se_per_s"} <= keys, keys


def test_sigint_ends_cleanly(launch, probe):
    """Issue 22 item 5: a clean shutdown on SIGINT every time. The race that printed
    ``[FATAL] Exception in 'timers' callback: ... publisher's context is invalid`` one run in
    nine: SIGINT shuts the context down, then the status timer fires and publishes. Here it is
    made to happen 50 times in this process (the node's context shut down, then its timer
    callback run: nothing raised), and two real processes get SIGINT
    while publishing status at 200 Hz: exit 0, no FATAL, no traceback."""
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from nip_twin.nodes.monitor import MonitorNode

    def shut_then(ctx, then):
        def publish(msg):
            rclpy.shutdown(context=ctx)               # SIGINT lands inside the callback ...
            then(msg)
        return publish

    def interrupt(msg):
        raise KeyboardInterrupt                       # ... or Python's handler raises there

    for k in range(50):
        ctx = Context()
        rclpy.init(context=ctx)
        node = MonitorNode(context=ctx, parameter_overrides=[
            Parameter("prediction_worker", value="thread"), Parameter("status_rate_Hz", value=200.0)])
        try:
            node._on_timer()                          # alive: publishes
            assert node._last_status is not None
            if k % 3 == 0:
                rclpy.shutdown(context=ctx)           # before the timer fires
            elif k % 3 == 1:                          # while it publishes: RCLError
                node.status_pub.publish = shut_then(ctx, type(node.status_pub).publish.__get__(node.status_pub))
            else:                                     # KeyboardInterrupt before the shutdown
                node.status_pub.publish = interrupt
            node._on_timer()                          # nothing raised
            assert not ctx.ok() or node.done          # KeyboardInterrupt: the main loop ends
        finally:
            node.close()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)

    for k in range(2):
        ns = unique_namespace("sigint")
        mon = launch("monitor", "-r", f"__ns:={ns}", "-p", "status_rate_Hz:=200.0",
                     "-p", "prediction_worker:=thread", name=f"mon_sigint{k}")
        got = []
        sub = probe.node.create_subscription(VibrationStatus, f"{ns}/vibration_status", got.append, 10)
        probe.spin_until(lambda: len(got) >= 5, 30.0, "the monitor's status")
        rc = mon.stop(timeout=20.0)
        probe.node.destroy_subscription(sub)
        out = mon.output()
        assert rc == 0 and "FATAL" not in out and "Traceback" not in out, out[-2000:]


def test_a_loss_at_10kHz_is_counted_as_a_transport_loss(launch, probe):
    """Issue 22 item 3: at 10 kHz with one message per sample every sample is accepted or
    its loss counted in ``samples_missing`` and named a transport loss, never a wrong rate
    of the stamps. (1) 2 s of stamps paced at about real time, one sample in 40 never sent:
    the holes a lost message leaves, known here (any real loss on a loaded machine adds to
    them: counted the same way); (2) 1 s of stamps published at once into ``queue_depth``
    2000: whatever the queue drops. Each time accepted + missing = the samples of the span
    after a first 0.2 s (messages sent before the reader matched are not the monitor's).
    The samples reach the estimator gathered into blocks (nip_twin/nodes/_feed.py)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    ns = unique_namespace("loss")
    name = ns.strip("/")
    mon = launch("monitor", "--params-file", CONFIG, "-r", f"__ns:={ns}", "-p", f"nip_name:={name}",
                 "-p", "input:=displacement", "-p", "signal:=x1", "-p", "sample_rate_Hz:=10000.0",
                 "-p", "queue_depth:=2000", "-p", "prediction_worker:=thread", name="mon_" + name)
    chk = Checker(probe, ns, states=False)
    pub = probe.node.create_publisher(PointStamped, f"{ns}/displacement",
                                      QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE))
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 30.0, "the monitor's subscription")
    msg = PointStamped()
    t0_ns = 200 * 1_000_000_000

    def send(k0, n, hole_every=0, pace=True):
        sent = 0
        for k in range(k0, k0 + n):
            if hole_every and k % hole_every == 17:
                continue
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t0_ns + k * 100_000, 1_000_000_000)
            msg.point.x = 1e-5 * math.sin(2 * math.pi * 80.0 * k * 1e-4)
            pub.publish(msg)
            sent += 1
            if pace and k % 100 == 99:
                probe.spin_for(0.01)
        return sent, (t0_ns + (k0 + n - 1) * 100_000) * 1e-9

    # a first 0.2 s (the first messages may go before the reader has matched): the reference
    _, t_end = send(0, 2000)
    first = chk.wait_for(lambda s: abs(s.last_sample_time - t_end) < 1e-6, 30.0, "the first 0.2 s")
    sent, t_end = send(2000, 20000, hole_every=40)
    st = chk.wait_for(lambda s: abs(s.last_sample_time - t_end) < 1e-6, 30.0, "the last sample of the holed stream")
    holes = 20000 - sent
    got, missing = st.samples_accepted - first.samples_accepted, st.samples_missing - first.samples_missing
    print(f"\n10 kHz, {holes} holes in 20000 stamps: {got} accepted, {missing} counted missing")
    assert holes == 500
    assert got + missing == 20000, (got, missing)
    assert missing >= holes and st.samples_out_of_order == 0 and st.samples_nonfinite == 0
    assert any("samples missing (gaps in the stamps: transport loss" in s.message and s.level >= WARN
               for s in chk.statuses), [s.message for s in chk.statuses[-3:]]
    assert not any("from the stamps, configured" in s.message for s in chk.statuses), \
        [s.message for s in chk.statuses if "from the stamps" in s.message][:2]

    before = st
    _, t_end = send(22000, 10000, pace=False)
    st = chk.wait_for(lambda s: abs(s.last_sample_time - t_end) < 1e-6, 30.0, "the last sample of the burst")
    got = st.samples_accepted - before.samples_accepted
    missing = st.samples_missing - before.samples_missing
    print(f"\n10 kHz burst into queue_depth 2000: {got} of 10000 accepted, {missing} counted missing")
    assert got + missing == 10000, (got, missing)
    assert mon.alive(), mon.output()
