"""nip_twin.bags.gaps: gaps in the state stamps (step > k x median period) and their listing
by `nip-twin bag info`."""
from __future__ import annotations

import pytest

from nip_twin import bags
from nip_twin.bags.gaps import GAP_FACTOR, find_gaps, format_gaps, state_gaps

from bag_helpers import QOS, STABLE, find_msg, needs_samples, state_bytes, typestore

MS = 1_000_000


def test_find_gaps_counts_the_missing_samples_and_ignores_jitter_and_repeats():
    k = [*range(0, 100), *range(103, 200), *range(1200, 1300)]   # 100..102 and 200..1199 missing
    t = [100 * 10**9 + i * MS for i in k]
    t[50] += MS // 4                       # jitter of a quarter period: no gap
    t.insert(10, t[10])                    # a repeated stamp: not a gap, not in the period
    period, gaps = find_gaps(t)
    assert period == pytest.approx(1e-3)
    assert [g.missing for g in gaps] == [3, 1000]     # steps of 4 and 1001 periods
    assert gaps[0].start_s == pytest.approx(0.099) and gaps[0].end_s == pytest.approx(0.103)
    assert gaps[1].duration_s == pytest.approx(1.001)
    # one missing sample is a gap (step 2 periods > 1.5), 1.4 periods is not
    assert [g.missing for g in find_gaps([0, MS, 2 * MS, 4 * MS, 5 * MS])[1]] == [1]
    assert find_gaps([0, MS, 2 * MS, 3.4 * MS, 4.4 * MS])[1] == []
    assert find_gaps([0, MS]) != (1e-3, [])           # too short to tell: period NaN
    with pytest.raises(ValueError, match="gap factor 1.0 is out of range"):
        find_gaps(t, 1.0)
    assert GAP_FACTOR == 1.5


def _bag_with_hole(path, keep):
    ts = typestore()
    w = bags.BagWriter(path, fsync=False)
    d, h = bags.msgdef_for("nip_twin_msgs/msg/NipState", find_msg)
    w.add_topic("/nip/state", "nip_twin_msgs/msg/NipState", d, h, QOS)
    for k in keep:
        w.write("/nip/state", 100_000_000_000 + k * MS, state_bytes(ts, k))
    w.close()


def test_state_gaps_of_a_bag_and_the_bag_info_lines(tmp_path, capsys):
    bag = tmp_path / "hole"
    _bag_with_hole(bag, [*range(0, 300), *range(2300, 2600)])     # samples 300..2299 (2 s) missing
    ((topic, (period, gaps)),) = state_gaps(bag).items()
    assert topic == "/nip/state" and period == pytest.approx(1e-3)
    assert len(gaps) == 1 and gaps[0].missing == 2000
    assert gaps[0].start_s == pytest.approx(0.299) and gaps[0].end_s == pytest.approx(2.3)
    from nip_twin.cli import main

    assert main(["bag", "info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "gaps: 1 in /nip/state" in out and "2000 samples missing" in out, out
    assert "gap 0.299000 s .. 2.300000 s" in out, out


@needs_samples
def test_the_sample_recording_has_no_gap():
    (line,) = format_gaps(STABLE)
    assert line.startswith("gaps: none in ") and "1 ms" in line, line
