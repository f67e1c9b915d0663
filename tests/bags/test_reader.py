"""The bounded reader (nip_twin/bags/reader.py) on bad bags: truncated at random offsets,
random bytes and byte flips, a fuzz of the whole read path, huge length fields, bad
metadata. Every outcome is a clear BagError naming the file or a (prefix) read, never
another exception and never a hang."""
from __future__ import annotations

import random
import struct

import pytest

from nip_twin import bags
from nip_twin.bags import BagError, BagReader

from bag_helpers import no_hang, write_bag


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
    f = tmp_path / "huge.mcap"
    # magic, then a Header record (opcode 1) claiming 2^60 bytes
    f.write_bytes(bags.MCAP_MAGIC + struct.pack("<BQ", 1, 2**60) + b"x" * 100)
    r = BagReader(f)
    assert list(r.iter_messages()) == []
    assert r.problems and "huge.mcap" in r.problems[0]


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


