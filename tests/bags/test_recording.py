"""Loading a recording's nip signals (nip_twin/bags/recording.py, schema decoding in
nip_twin/bags/schema.py): foreign topics, unknown encodings, wrong schemas, missing topics;
the sample bags are small and complete."""
from __future__ import annotations

import pytest

from nip_twin import bags
from nip_twin.bags import BagError, BagReader

from bag_helpers import QOS, STABLE, UNSTABLE, find_msg, needs_samples, state_bytes, typestore, write_bag


def _mcap(path, schema: str, schema_encoding: str, schema_data: bytes, topic: str, encoding: str,
          messages) -> None:
    """A bare MCAP file written by the mcap library: one schema, one channel, ``messages``."""
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel(topic, encoding, w.register_schema(schema, schema_encoding, schema_data))
        for k, data in enumerate(messages):
            w.add_message(cid, log_time=k + 1, publish_time=k + 1, data=data)
        w.finish()


def test_foreign_topics_unknown_encoding_and_wrong_schema(tmp_path):
    # a valid MCAP with a JSON topic only
    f = tmp_path / "foreign.mcap"
    _mcap(f, "Foo", "jsonschema", b"{}", "/foo", "json", [b"{}"] * 20)
    with pytest.raises(BagError, match=r"foreign\.mcap: has no nip signal.*'/foo'"):
        bags.load_recording(f)
    # a NipState topic whose schema is not ros2msg
    f2 = tmp_path / "unknown_enc.mcap"
    _mcap(f2, "nip_twin_msgs/msg/NipState", "protobuf", b"\x00", "/nip/state", "cdr", [b"\x00" * 8])
    with pytest.raises(BagError, match=r"unknown_enc\.mcap: topic '/nip/state'.*schema encoding 'protobuf'"):
        bags.load_recording(f2)
    # a NipState channel whose schema is another message's: data do not match it
    ts = typestore()
    d, _ = ts.generate_msgdef("geometry_msgs/msg/WrenchStamped", ros_version=2)
    f3 = tmp_path / "wrong_schema.mcap"
    _mcap(f3, "nip_twin_msgs/msg/NipState", "ros2msg", d.encode(), "/nip/state", "cdr",
          [state_bytes(ts, k) for k in range(20)])
    with pytest.raises(BagError, match=r"wrong_schema\.mcap: topic '/nip/state'"):
        bags.load_recording(f3)
    # missing topic asked for
    _, _ = write_bag(tmp_path / "ok", 50)
    with pytest.raises(BagError, match=r"has no topic\(s\) \['/nip/contact_force'\]"):
        bags.load_recording(tmp_path / "ok", topics=["/nip/contact_force"])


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




@pytest.mark.parametrize("what", ["state", "force"])
def test_a_constant_signal_gets_the_live_verdict_and_text(tmp_path, what):
    """One home for the input checks (issue 20 item 5): the choice by type refuses a constant
    analysed signal with the live monitor's text for the same samples (one 1 s window of
    nip_twin.signal_checks.StreamChecks), then the fields that vary."""
    import numpy as np

    from nip_twin.signal_checks import StreamChecks

    if what == "state":             # x1 = x2 = 0 over 1001 samples at 1 kHz: zero x1 - x2
        ts = typestore()
        w = bags.BagWriter(tmp_path / "b", fsync=False)
        d, h = bags.msgdef_for("nip_twin_msgs/msg/NipState", find_msg)
        w.add_topic("/nip/state", "nip_twin_msgs/msg/NipState", d, h, QOS)
        for k in range(1001):
            w.write("/nip/state", 100_000_000_000 + k * 1_000_000, state_bytes(ts, k, x1=0.0))
        w.close()
        name, n, fs, unit = "topic '/nip/state' fields 'x1' - 'x2'", 1001, 1000.0, "m"
        varying = "contact_force"
    else:                           # a load cell with its force in z: x (the automatic choice) reads 0
        from tests.bags.plant_helpers import Channel, plant_bag

        plant_bag(tmp_path / "b", duration_s=1.0, channels=[
            Channel("/plant/nip/force", "geometry_msgs/msg/WrenchStamped", {"wrench.force.z": "force"}, "kN",
                    noise=0.05)])
        name, n, fs, unit = "topic '/plant/nip/force' field 'wrench.force.x'", 2501, 2500.0, "N"
        varying = "wrench.force.z"
    live = StreamChecks(name, unit, sample_rate_Hz=fs)
    live.add_block(np.arange(n) / fs, np.zeros(n))
    assert live.windows == 1 and len(live.problems()) == 1, live.problems()
    with pytest.raises(BagError) as e:
        bags.load_recording(tmp_path / "b")
    text = str(e.value)
    assert live.problems()[0] in text and f"zero over {n} samples" in text, (live.problems(), text)
    assert "not a vibration signal; fields of " in text and varying in text, text
