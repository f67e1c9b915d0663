"""Recovery (nip_twin/bags/recovery.py) and flush durability: what a SIGKILL leaves is read
as it is and rewritten whole."""
from __future__ import annotations

import shutil

from nip_twin import bags
from nip_twin.bags import BagReader

from bag_helpers import write_bag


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

