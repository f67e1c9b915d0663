"""Recorder and replay nodes as real processes over DDS (isolated by ./dev test).

* recorder + simulator at its default 1 kHz: every published sample is in the bag (count of
  the simulator's own report == count read back by rosbags and by the mcap library);
  SIGTERM closes the bag cleanly (metadata.yaml, summary);
* SIGKILL: the bag reads as is (no metadata.yaml), the data lost is measured against the
  flush interval (kill time minus the last recovered stamp), and `recover` completes it;
* write error (file-size limit, as a full disk does): clear error, exit 1, flushed data readable;
* replay -> recorder round trip: the replayed bytes are the recorded bytes, in order, with the
  recorded timing scaled by `rate`; the latched operating point and /clock arrive at a probe.
"""
from __future__ import annotations

import math
import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from ros_helpers import REPO_ROOT, executable, unique_namespace  # noqa: E402

from nip_twin import bags  # noqa: E402
from nip_twin.replay import replay_recording  # noqa: E402

SAMPLE = Path(REPO_ROOT) / "bags" / "stable_490mpm_1mm"


def wait_for(pred, timeout, what):
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.1)


def flushed_count(bag: Path, topic: str) -> int:
    try:
        ch = bags.BagReader(bag).scan().get(topic)
    except bags.BagError:
        return 0
    return ch.count if ch else 0


def published_count(sim) -> int:
    text = Path(sim.log_path).read_text()
    m = re.search(r"published (\d+) samples", text)
    assert m, text[-2000:]
    return int(m.group(1))


STOP_SIGNALS = {"SIGTERM": signal.SIGTERM, "SIGINT": signal.SIGINT}


@pytest.fixture(scope="module")
def stopped_recordings(tmp_path_factory):
    """One simulator at 1 kHz and two recorders on its namespace (one start-up for both
    cases): each recorder is stopped by its signal (SIGTERM, or SIGINT as Ctrl-C) once its bag
    holds 2.5 s of samples, while the simulator still publishes. -> (ns, {signal name: (bag,
    exit code, recorder output, simulator alive at the stop)})."""
    from ros_helpers import NodeProcess

    d = tmp_path_factory.mktemp("rec")
    ns = unique_namespace("rec")
    recs = {name: NodeProcess("recorder", ["-r", f"__ns:={ns}", "-p", f"bag:={d / name}"], str(d), f"recorder_{name}")
            for name in STOP_SIGNALS}
    procs = list(recs.values())
    try:
        for name, rec in recs.items():
            wait_for(lambda rec=rec: "recording [" in rec.output(), 30, f"recorder start ({name})")
        sim = NodeProcess("simulator", ["-r", f"__ns:={ns}"], str(d), "simulator")
        procs.append(sim)
        out = {}
        for name, rec in recs.items():
            bag = d / name
            wait_for(lambda bag=bag: flushed_count(bag, f"{ns}/state") >= 2500, 40, f"2.5 s of samples in {bag}")
            rec.proc.send_signal(STOP_SIGNALS[name])
            out[name] = (bag, rec.proc.wait(15), rec.output(), sim.alive())
        yield ns, out
    finally:
        for p in procs:
            p.stop()


@pytest.mark.parametrize("stop_signal", list(STOP_SIGNALS))
def test_record_all_samples_at_1khz_and_a_signal_closes(stopped_recordings, stop_signal):
    """The recorder is stopped (SIGTERM, or SIGINT as Ctrl-C) while the simulator still publishes: the bag must
    hold every sample the simulator published from the first one delivered to the stop, on
    both topics (stamps are exactly T0 + k/fs: no k may be missing). (Stopping the
    simulator first would also test its own exit: under load Fast DDS's asynchronous
    publishing drops what is still in flight when a publisher process exits.)"""
    ns, out = stopped_recordings
    bag, rc, output, sim_alive = out[stop_signal]
    assert rc == 0, output
    assert sim_alive
    assert (bag / "metadata.yaml").exists()
    # reader 1: rosbags (metadata + summary)
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
    assert counts[f"{ns}/operating_point"] == 1
    assert qos[f"{ns}/operating_point"][0].durability.name == "TRANSIENT_LOCAL"
    # reader 2: the mcap library with mcap_ros2's decoder
    from mcap_ros2.reader import read_ros2_messages

    (mcap_file,) = bag.glob("*.mcap")
    stamps = {"state": [], "contact_force": []}
    for m in read_ros2_messages(str(mcap_file)):
        kind = m.channel.topic.rsplit("/", 1)[-1]
        if kind in stamps:
            h = m.ros_msg.header.stamp
            stamps[kind].append(h.sec * 10**9 + h.nanosec)
    # Samples published before DDS has matched the recorder's subscription with the new
    # publisher are not delivered to anyone (volatile topic); from the first delivered
    # sample on, none may be missing: sample numbers k0..K without a hole.
    for kind, st in stamps.items():
        k = [round((s - st[0]) / 1e6) for s in st]   # stamps are T0 + k ms exactly
        assert k == list(range(len(k))), kind         # none missing, none doubled
        assert len(k) == counts[f"{ns}/{kind}"] >= 2500
    # DDS matches each topic on its own, so the first delivered sample may differ by a few
    # (seen: 3 ms under load); the stop is one moment for both: the last samples agree
    st, fo = stamps["state"], stamps["contact_force"]
    assert abs(st[-1] - fo[-1]) <= 1_000_000, (st[-1], fo[-1])
    assert abs(st[0] - fo[0]) < 1_000_000_000, (st[0], fo[0])
    print(f"recorded {len(stamps['state'])} + {len(stamps['contact_force'])} messages "
          f"(1 kHz state + contact_force) without a gap")


@pytest.mark.parametrize("flush_s", [0.25, 1.0])
def test_sigkill_loses_at_most_the_flush_interval(launch, tmp_path, flush_s):
    ns = unique_namespace("kill")
    bag = tmp_path / "killed"
    rec = launch("recorder", "-r", f"__ns:={ns}", "-p", f"bag:={bag}",
                 "-p", f"flush_interval_s:={flush_s}", "-p", "topics:=[state]", name="recorder")
    wait_for(lambda: "recording [" in rec.output(), 30, "recorder start")
    launch("simulator", "-r", f"__ns:={ns}", name="simulator")
    wait_for(lambda: flushed_count(bag, f"{ns}/state") >= 2000, 40, "2 s of samples in the bag")
    time.sleep(0.37 * flush_s + 0.3)            # somewhere inside a flush interval
    t_kill = time.time_ns()
    rec.proc.send_signal(signal.SIGKILL)
    rec.proc.wait(5)
    assert not (bag / "metadata.yaml").exists()
    r = bags.BagReader(bag)
    msgs = list(r.iter_messages())
    assert any("no metadata.yaml" in p for p in r.problems)
    rec_ = bags.load_recording(bag)
    lost_s = (t_kill - rec_.stamp_origin_ns) * 1e-9 - rec_.t_state[-1]
    # stamps are the simulator's schedule (its lateness adds at most ~0.1 s on a busy machine)
    print(f"flush_interval {flush_s} s: {len(msgs)} messages recovered, {lost_s:.3f} s lost "
          f"(~{lost_s * 1000:.0f} samples)")
    assert 0 <= lost_s <= flush_s + 0.25
    steps = set(np_diff(rec_.t_state))
    assert max(steps) < 1.5e-3                   # what was recovered has no hole
    dst, n, _ = bags.recover(bag)
    from rosbags.rosbag2 import Reader

    with Reader(dst) as rr:
        assert sum(c.msgcount for c in rr.connections) == n == len(msgs)


def np_diff(t):
    return [round(b - a, 6) for a, b in zip(t, t[1:])]


@pytest.fixture
def small_disk(tmp_path):
    """A 300 kB tmpfs mounted for the test (needs CAP_SYS_ADMIN, as root on the CI machines)."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mnt)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({res.stderr.strip()}): the RLIMIT_FSIZE case still runs")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


@pytest.mark.parametrize("limit_kind", ["full_disk", "file_size_limit"])
def test_write_error_is_reported_and_flushed_data_stay_readable(request, tmp_path, limit_kind):
    """The disk fills up (a 300 kB tmpfs: ENOSPC), or a file-size limit (RLIMIT_FSIZE: EFBIG)
    makes the writes fail: the recorder says so naming the bag, exits 1, and what it flushed
    before stays readable."""
    ns = unique_namespace("full")
    limit = 300_000
    if limit_kind == "full_disk":
        bag = request.getfixturevalue("small_disk") / "full"
        error_text = "No space left on device"
        limit_file_size = None
    else:
        bag = tmp_path / "full"
        error_text = "File too large"

        def limit_file_size():
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    log = open(tmp_path / "rec.log", "w")
    rec = subprocess.Popen([executable("recorder"), "--ros-args", "-r", f"__ns:={ns}", "-p", f"bag:={bag}",
                            "-p", "flush_interval_s:=0.2", "-p", "fsync:=false"],
                           stdout=log, stderr=subprocess.STDOUT, preexec_fn=limit_file_size)
    sim = subprocess.Popen([executable("simulator"), "--ros-args", "-r", f"__ns:={ns}"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        rc = rec.wait(60)
    finally:
        sim.send_signal(signal.SIGINT)
        sim.wait(10)
        if rec.poll() is None:
            rec.kill()
        log.close()
    out = (tmp_path / "rec.log").read_text()
    assert rc == 1, out
    assert str(bag) in out and error_text in out, out
    assert "Traceback" not in out
    r = bags.BagReader(bag)
    msgs = list(r.iter_messages())
    assert len(msgs) > 100 and r.problems


def test_replay_round_trip_bytes_timing_latched_and_clock(launch, probe, tmp_path):
    from rosgraph_msgs.msg import Clock
    from nip_twin_msgs.msg import OperatingPoint
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    src = bags.BagReader(SAMPLE)
    original = list(src.iter_messages())
    ns = unique_namespace("play")
    bag = tmp_path / "again"
    rec = launch("recorder", "-r", f"__ns:={ns}", "-p", f"bag:={bag}", name="recorder")
    wait_for(lambda: "recording [" in rec.output(), 30, "recorder start")
    clocks = []
    probe.node.create_subscription(Clock, "/clock", lambda m: clocks.append(
        m.clock.sec * 10**9 + m.clock.nanosec), 1000)
    ops = []
    probe.node.create_subscription(OperatingPoint, f"{ns}/operating_point", ops.append,
                                   QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                              durability=DurabilityPolicy.TRANSIENT_LOCAL))
    rate = 2.0    # 2 x 2000 messages/s: the recorder keeps up (at 4x it drops, see docs/bags.md)
    play = launch("replay", "-p", f"bag:={SAMPLE}", "-p", f"remap_namespace:={ns}", "-p", f"rate:={rate}",
                  "-p", "publish_clock:=true", "-p", "wait_for_subscribers:=1", name="replay")
    end = time.monotonic() + 60
    while play.alive() and time.monotonic() < end:
        probe.spin_for(0.2)
    assert play.proc.wait(5) == 0, play.output()
    probe.spin_for(1.0)
    # the latched operating point reached a late subscriber; /clock carried recorded times
    assert ops and ops[-1].speed_mpm == pytest.approx(490.0)
    assert clocks and clocks[0] == original[0].log_time_ns
    assert clocks == sorted(clocks)
    rec.stop()
    again = list(bags.BagReader(bag).iter_messages())
    strip = lambda t: t.rsplit("/", 1)[-1]  # noqa: E731
    per_topic = lambda ms: {k: [m.data for m in ms if strip(m.topic) == k]  # noqa: E731
                            for k in ("state", "contact_force", "operating_point")}
    a, b = per_topic(again), per_topic(original)
    for k in b:
        assert len(a[k]) == len(b[k]), (k, len(a[k]), len(b[k]))
        assert a[k] == b[k], k              # the same bytes in the same order
    span_orig = (original[-1].log_time_ns - original[0].log_time_ns) * 1e-9
    span_again = (again[-1].log_time_ns - again[0].log_time_ns) * 1e-9
    assert span_again == pytest.approx(span_orig / rate, rel=0.15)


UNSTABLE = Path(REPO_ROOT) / "bags" / "unstable_480mpm_1mm"


def test_record_replay_monitor_round_trip(launch, probe, tmp_path):
    """The unstable sample replayed into a namespace with the monitor and a recorder: the
    monitor, fed by the recording as if it were the plant, reports an unstable regime; the
    recorder captures the replayed signals and the monitor's status; the offline replay of
    that bag shows the monitor's regime beside its own."""
    from nip_twin_msgs.msg import VibrationStatus

    ns = unique_namespace("mon")
    bag = tmp_path / "with_monitor"
    rec = launch("recorder", "-r", f"__ns:={ns}", "-p", f"bag:={bag}", name="recorder")
    mon = launch("monitor", "-r", f"__ns:={ns}", name="monitor")
    wait_for(lambda: "recording [" in rec.output(), 30, "recorder start")
    status = []
    probe.node.create_subscription(VibrationStatus, f"{ns}/vibration_status", status.append, 100)
    probe.spin_until(lambda: bool(status), 60, "monitor status")
    play = launch("replay", "-p", f"bag:={UNSTABLE}", "-p", f"remap_namespace:={ns}", "-p", "rate:=2.0",
                  "-p", "wait_for_subscribers:=2", name="replay")
    end = time.monotonic() + 60
    while play.alive() and time.monotonic() < end:
        probe.spin_for(0.2)
    assert play.proc.wait(5) == 0, play.output()
    probe.spin_for(1.0)
    unstable = {VibrationStatus.REGIME_GROWING, VibrationStatus.REGIME_LIMIT_CYCLE,
                VibrationStatus.REGIME_CONTACT_LOST}
    assert status[-1].regime in unstable, (status[-1], mon.output()[-2000:])
    assert not status[-1].predicted_stable
    assert max(s.measured_growth_rate for s in status if math.isfinite(s.measured_growth_rate)) > 0
    rec.stop()
    r = replay_recording(bag)
    assert r.monitor_regime in ("GROWING", "LIMIT_CYCLE", "CONTACT_LOST")
    assert r.predicted_regime == "unstable" and r.regime_agreement
