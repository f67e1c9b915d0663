"""The bag writer (nip_twin/bags/writer.py) read back by three readers (ours, rosbags, and
the mcap library with mcap_ros2's decoder); splitting by size."""
from __future__ import annotations

import pytest

from nip_twin import bags
from nip_twin.bags import BagReader, BagWriter

from bag_helpers import QOS, find_msg, state_bytes, typestore, write_bag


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

