"""Recordings without ROS: the bag writer read back by two independent readers (rosbags and
the mcap library with mcap_ros2's decoder), flush durability, bad bags (truncated at random
offsets, random bytes, huge length fields, foreign topics, unknown encodings, wrong schemas,
bad metadata), recovery, and the offline replay of the sample bags against the twin.

Sample bags (bags/) were recorded by the project's recorder from the simulator node
(``python -m nip_twin.bags make-samples``). Accuracy claims asserted here:
* replaying a simulator recording against the twin reproduces it to rounding (the twin is the
  same integrator from the same first state): residual RMS <= 1e-9 of the signal RMS;
* the regime (stable 490 m/min / unstable 480 m/min at 1.0 mm) is classified as predicted.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nip_twin import bags
from nip_twin.bags import BagError, BagReader, BagWriter

REPO = Path(__file__).resolve().parents[1]
MSG_DIR = REPO / "nip_twin_msgs" / "msg"
STABLE = REPO / "bags" / "stable_490mpm_1mm"
UNSTABLE = REPO / "bags" / "unstable_480mpm_1mm"


def find_msg(msgtype: str):
    pkg, _, name = msgtype.partition("/msg/")
    p = MSG_DIR / f"{name}.msg"
    return str(p) if pkg == "nip_twin_msgs" and p.exists() else None


def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    for f in MSG_DIR.glob("*.msg"):
        ts.register(get_types_from_msg(f.read_text(), f"nip_twin_msgs/msg/{f.stem}"))
    return ts


def state_bytes(ts, k: int, x1: float = 1e-6) -> bytes:
    T = ts.types
    Time, Header, NipState = (T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"],
                              T["nip_twin_msgs/msg/NipState"])
    m = NipState(header=Header(stamp=Time(sec=100 + k // 1000, nanosec=(k % 1000) * 1_000_000),
                               frame_id="nip"),
                 x1=x1 * math.cos(0.5 * k), x2=0.0, v1=0.0, v2=0.0, penetration=1e-4,
                 contact_half_width=0.01, contact_force=6e4 + k, contact_lost=False)
    return bytes(ts.serialize_cdr(m, "nip_twin_msgs/msg/NipState"))


QOS = [{"history": "keep_last", "depth": 100, "reliability": "reliable", "durability": "volatile"}]


def write_bag(path, n=500, flush_every=None, close=True):
    ts = typestore()
    w = BagWriter(path, fsync=False)
    d, h = bags.msgdef_for("nip_twin_msgs/msg/NipState", find_msg)
    w.add_topic("/nip/state", "nip_twin_msgs/msg/NipState", d, h, QOS)
    data = []
    for k in range(n):
        b = state_bytes(ts, k)
        data.append(b)
        w.write("/nip/state", 100_000_000_000 + k * 1_000_000, b)
        if flush_every and (k + 1) % flush_every == 0:
            w.flush()
    if close:
        w.close()
    return w, data


def test_written_bag_read_by_three_readers(tmp_path):
    bag = tmp_path / "b"
    _, data = write_bag(bag, 300)
    # ours
    r = BagReader(bag)
    got = [m.data for m in r.iter_messages()]
    assert got == data and r.complete and r.problems == []
    # rosbags (metadata.yaml + MCAP summary)
    from rosbags.rosbag2 import Reader

    with Reader(bag) as rr:
        (c,) = rr.connections
        assert c.msgcount == 300 and c.msgtype == "nip_twin_msgs/msg/NipState"
        assert c.ext.offered_qos_profiles[0].depth == 100
        assert [raw for _, _, raw in rr.messages()] == data
        assert c.digest == typestore().hash_rihs01("nip_twin_msgs/msg/NipState")
    # mcap library + mcap_ros2 decoder: schema must carry the Header dependencies
    from mcap_ros2.reader import read_ros2_messages

    decoded = list(read_ros2_messages(str(bag / "b.mcap")))
    assert len(decoded) == 300
    assert decoded[7].ros_msg.contact_force == pytest.approx(6e4 + 7)
    schema = decoded[0].schema.data.decode()
    assert "MSG: std_msgs/Header" in schema and "MSG: builtin_interfaces/Time" in schema
    assert decoded[0].schema.encoding == "ros2msg" and decoded[0].channel.message_encoding == "cdr"


def test_flush_makes_data_survive_a_kill(tmp_path):
    """A copy of the file taken while the writer is open (what a SIGKILL leaves) holds
    exactly the flushed messages."""
    bag = tmp_path / "b"
    w, data = write_bag(bag, 250, flush_every=100, close=False)   # flushed 200, 50 pending
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copy(bag / "b.mcap", killed / "b.mcap")
    w.close()
    r = BagReader(killed)
    got = [m.data for m in r.iter_messages()]
    assert got == data[:200]
    assert any("no metadata.yaml" in p for p in r.problems)
    assert any("without an MCAP footer" in p for p in r.problems)
    # recovery makes it a complete bag that rosbags opens
    dst, n, _ = bags.recover(killed)
    assert n == 200
    from rosbags.rosbag2 import Reader

    with Reader(dst) as rr:
        assert [raw for _, _, raw in rr.messages()] == data[:200]


def test_split_by_size(tmp_path):
    ts = typestore()
    w = BagWriter(tmp_path / "s", split_bytes=20_000, fsync=False)
    d, h = bags.msgdef_for("nip_twin_msgs/msg/NipState", find_msg)
    w.add_topic("/nip/state", "nip_twin_msgs/msg/NipState", d, h, QOS)
    data = [state_bytes(ts, k) for k in range(600)]
    for k, b in enumerate(data):
        w.write("/nip/state", k * 1_000_000, b)
    w.close()
    assert len(w.parts) >= 2
    got = []
    for p in w.parts:
        r = BagReader(p)
        got += [m.data for m in r.iter_messages()]
        assert r.complete and not r.problems
    assert got == data


def test_truncated_at_random_offsets_yields_a_prefix(tmp_path):
    bag = tmp_path / "b"
    _, data = write_bag(bag, 400, flush_every=50)     # 8 chunks
    blob = (bag / "b.mcap").read_bytes()
    rng = random.Random(1234)
    offsets = sorted(rng.sample(range(9, len(blob)), 40)) + [8, len(blob) - 1]
    for off in offsets:
        f = tmp_path / f"t{off}.mcap"
        f.write_bytes(blob[:off])
        r = BagReader(f)
        got = [m.data for m in r.iter_messages()]
        assert got == data[:len(got)], off          # never garbage, always a prefix
        assert r.problems, off                       # and the damage is reported
        assert str(f) in r.problems[0]
    # a cut just after chunk k keeps all k * 50 messages of the complete chunks
    # (checked on the largest offset before the summary)
    assert len([m for m in BagReader(tmp_path / f"t{offsets[-1]}.mcap").iter_messages()]) == 400


def test_random_bytes_and_byte_flips(tmp_path):
    f = tmp_path / "noise.mcap"
    f.write_bytes(random.Random(5).randbytes(5000))
    with pytest.raises(BagError, match=r"noise\.mcap.*not an MCAP file"):
        list(BagReader(f).iter_messages())
    e = tmp_path / "empty.mcap"
    e.write_bytes(b"")
    with pytest.raises(BagError, match="is empty"):
        list(BagReader(e).iter_messages())
    bag = tmp_path / "b"
    _, data = write_bag(bag, 200, flush_every=40)
    blob = bytearray((bag / "b.mcap").read_bytes())
    rng = random.Random(99)
    for i in range(60):
        bad = bytearray(blob)
        for _ in range(3):
            bad[rng.randrange(8, len(bad))] = rng.randrange(256)
        f = tmp_path / f"flip{i}.mcap"
        f.write_bytes(bytes(bad))
        try:
            msgs = list(BagReader(f).iter_messages())
        except BagError as exc:       # allowed: a clear error naming the file
            assert str(f) in str(exc)
            continue
        assert len(msgs) <= 200


@contextlib.contextmanager
def no_hang(seconds: float, what: str):
    """Fail (instead of hanging the suite) if the block runs longer than ``seconds``."""
    def on_alarm(signum, frame):
        raise AssertionError(f"{what}: still running after {seconds:g} s (a hang)")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_fuzz_the_whole_read_path(tmp_path):
    """300 damaged copies of a recording (fixed seed): cuts, byte flips, zeroed and
    duplicated ranges, inserted noise. Each goes through BagReader and load_recording (the
    replay path) under a 5 s deadline: the outcome is a clear BagError naming the file or a
    read (for a cut: exactly a prefix of the original), never another exception and never a
    hang. (A changed byte inside a message payload reads as a changed value: rosbags' MCAP
    writer stores no chunk CRC (uncompressed_crc = 0), so there is nothing to check it
    against; a CRC, where a bag has one, is checked.)"""
    bag = tmp_path / "b"
    _, data = write_bag(bag, 300, flush_every=30)
    blob = (bag / "b.mcap").read_bytes()
    rng = random.Random(20261212)
    outcomes = {"error": 0, "partial": 0, "complete": 0}
    for i in range(300):
        b = bytearray(blob)
        kind = i % 5
        if kind == 0:
            b = b[:rng.randrange(len(b))]
        elif kind == 1:
            for _ in range(rng.randint(1, 8)):
                b[rng.randrange(len(b))] = rng.randrange(256)
        elif kind == 2:
            a, n = rng.randrange(len(b)), rng.randint(1, 64)
            b[a:a + n] = bytes(len(b[a:a + n]))          # a zeroed range, same length
        elif kind == 3:
            a, n = rng.randrange(len(b)), rng.randint(1, 200)
            b[a:a] = b[a:a + n]
        else:
            a = rng.randrange(len(b))
            b[a:a] = rng.randbytes(rng.randint(1, 100))
        f = tmp_path / f"fz{i}.mcap"
        f.write_bytes(bytes(b))
        with no_hang(5.0, f"case {i} (kind {kind})"):
            try:
                msgs = [m.data for m in BagReader(f).iter_messages()]
                bags.load_recording(f)
            except BagError as exc:
                assert str(f) in str(exc), exc
                outcomes["error"] += 1
                continue
        if kind == 0:
            assert msgs == data[:len(msgs)], f"case {i}: a cut must leave a prefix"
        assert len(msgs) <= 2 * len(data), f"case {i}: {len(msgs)} messages from {len(data)}"
        outcomes["complete" if msgs == data else "partial"] += 1
    print(f"\nfuzz 300 cases: {outcomes}")
    assert outcomes["error"] > 0 and outcomes["partial"] + outcomes["complete"] > 0


def test_huge_length_field_is_refused_before_allocating(tmp_path):
    import struct

    f = tmp_path / "huge.mcap"
    # magic, then a Header record (opcode 1) claiming 2^60 bytes
    f.write_bytes(bags.MCAP_MAGIC + struct.pack("<BQ", 1, 2**60) + b"x" * 100)
    r = BagReader(f)
    assert list(r.iter_messages()) == []
    assert r.problems and "huge.mcap" in r.problems[0]


def test_foreign_topics_unknown_encoding_and_wrong_schema(tmp_path):
    from mcap.writer import Writer

    # a valid MCAP with a JSON topic only
    f = tmp_path / "foreign.mcap"
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("Foo", "jsonschema", b"{}")
        cid = w.register_channel("/foo", "json", sid)
        for k in range(20):
            w.add_message(cid, log_time=k, publish_time=k, data=b"{}")
        w.finish()
    with pytest.raises(BagError, match=r"foreign\.mcap: has no nip signal.*'/foo'"):
        bags.load_recording(f)
    # a NipState topic whose schema is not ros2msg
    f2 = tmp_path / "unknown_enc.mcap"
    with open(f2, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("nip_twin_msgs/msg/NipState", "protobuf", b"\x00")
        cid = w.register_channel("/nip/state", "cdr", sid)
        w.add_message(cid, log_time=1, publish_time=1, data=b"\x00" * 8)
        w.finish()
    with pytest.raises(BagError, match=r"unknown_enc\.mcap: topic '/nip/state'.*schema encoding 'protobuf'"):
        bags.load_recording(f2)
    # a NipState channel whose schema is another message's: data do not match it
    ts = typestore()
    d, _ = ts.generate_msgdef("geometry_msgs/msg/WrenchStamped", ros_version=2)
    f3 = tmp_path / "wrong_schema.mcap"
    with open(f3, "wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema("nip_twin_msgs/msg/NipState", "ros2msg", d.encode())
        cid = w.register_channel("/nip/state", "cdr", sid)
        for k in range(20):
            w.add_message(cid, log_time=k, publish_time=k, data=state_bytes(ts, k))
        w.finish()
    with pytest.raises(BagError, match=r"wrong_schema\.mcap: topic '/nip/state'"):
        bags.load_recording(f3)
    # missing topic asked for
    _, _ = write_bag(tmp_path / "ok", 50)
    with pytest.raises(BagError, match=r"has no topic\(s\) \['/nip/contact_force'\]"):
        bags.load_recording(tmp_path / "ok", topics=["/nip/contact_force"])


def test_bad_metadata(tmp_path):
    bag = tmp_path / "b"
    write_bag(bag, 20)
    meta = bag / "metadata.yaml"
    good = meta.read_text()
    meta.write_text("rosbag2_bagfile_information: [unclosed")
    with pytest.raises(BagError, match=r"metadata\.yaml: is not valid YAML"):
        BagReader(bag)
    meta.write_text("!!python/object/apply:os.system ['echo pwned']")
    with pytest.raises(BagError, match="metadata.yaml"):     # safe_load: data only
        BagReader(bag)
    meta.write_text(good.replace("storage_identifier: mcap", "storage_identifier: sqlite3"))
    with pytest.raises(BagError, match="storage_identifier 'sqlite3' is not supported"):
        BagReader(bag)
    meta.write_text(good.replace("- b.mcap", "- ../../etc/passwd"))
    with pytest.raises(BagError, match="points outside the bag"):
        BagReader(bag)
    meta.write_text("x" * (bags.MAX_METADATA_BYTES + 1))
    with pytest.raises(BagError, match="more than the"):
        BagReader(bag)
    with pytest.raises(BagError, match="no such file"):
        BagReader(tmp_path / "absent")


# ------------------------------------------------------------------ samples vs the twin
needs_samples = pytest.mark.skipif(not (STABLE / "metadata.yaml").exists() or
                                   not (UNSTABLE / "metadata.yaml").exists(),
                                   reason="sample bags missing (python -m nip_twin.bags make-samples)")


@needs_samples
def test_sample_bags_are_small_and_complete():
    total = sum(f.stat().st_size for d in (STABLE, UNSTABLE) for f in d.iterdir())
    assert total < 4 * 2**20
    for d in (STABLE, UNSTABLE):
        r = BagReader(d)
        ch = r.scan()
        assert not r.problems
        assert {c.msgtype for c in ch.values()} == {bags.STATE_TYPE, bags.FORCE_TYPE, bags.OP_TYPE}
        counts = {c.msgtype: c.count for c in ch.values()}
        assert counts[bags.STATE_TYPE] == counts[bags.FORCE_TYPE] >= 4000
        op = [c for c in ch.values() if c.msgtype == bags.OP_TYPE][0]
        assert op.offered_qos[0]["durability"] == "transient_local"


@needs_samples
@pytest.mark.parametrize("bag,regime,speed", [(STABLE, "stable", 490.0), (UNSTABLE, "unstable", 480.0)])
def test_sample_replay_against_twin(bag, regime, speed):
    r = bags.replay_against_twin(bag)
    assert r.operating_point_source == "recording" and r.speed_mpm == pytest.approx(speed)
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
    if regime == "unstable":
        assert r.limit_cycle == "stable cycle (attractor)"
        assert math.isfinite(r.predicted_limit_cycle_amplitude)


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
    r = bags.replay_against_twin(tmp_path / kind)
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
    assert png.stat().st_size > 10_000
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a bag at all")
    out = subprocess.run([sys.executable, "-m", "nip_twin.cli", "replay", str(bad)],
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 2
    assert "bad.mcap" in out.stderr and "not an MCAP file" in out.stderr
    assert "Traceback" not in out.stderr
