"""The monitor node's gathering of samples into blocks (nip_twin/nodes/_feed.py): what the
core reports is identical to the last bit to a message-by-message feed, on a fixed 10 kHz
input with the irregular samples a plant sends (a gap, NaN values, a duplicated stamp, stamps
that jump back: the core's out-of-order restart), in one-sample and 100-sample messages; the
live innovation still gets every message. (bench/bench_monitor_ingest.py: the same over 10 s
and its cost.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from nip_twin.monitor import VibrationMonitor
from nip_twin.nodes._feed import CoalescedFeed

FS = 10000.0


@pytest.fixture(scope="module")
def stream():
    n = 15000
    k = np.arange(n, dtype=float)
    x = 1e-5 * np.exp(0.3 * k / FS) * np.sin(2 * math.pi * 80.0 * k / FS)
    x += 1e-7 * np.random.default_rng(5).standard_normal(n)
    t = 1.7e9 + k / FS
    keep = np.ones(n, dtype=bool)
    keep[4000:4037] = False               # lost in transport
    x[6000:6005] = np.nan
    t[7001] = t[7000]                     # duplicated stamp
    t[11000:12500] -= 0.2                 # a restarted logger: out of order, then the core restarts
    return t[keep], x[keep]


class _Clock:
    now = 0.0

    def __call__(self):
        return self.now


class _Recorder:
    """Stands in for the live innovation: what it is fed, message by message."""

    def __init__(self):
        self.calls = []

    def add_sample(self, t, y):
        self.calls.append((t, y))

    def add_block(self, t, y):
        self.calls.append((t.tolist(), y.tolist()))


def _statuses(t, x, per_msg, block_samples):
    clock = _Clock()
    core = VibrationMonitor("x1", FS, clock=clock, worker_mode="thread")
    rec = _Recorder()
    feed = CoalescedFeed(core, block_samples, also=rec, clock=clock)
    out, due = [], t[0] + 0.1
    for i in range(0, t.size, per_msg):
        clock.now = float(t[i])
        if per_msg == 1:
            feed.add_sample(float(t[i]), float(x[i]), bool(i % 500 == 3))
        else:
            feed.add_block(t[i:i + per_msg], x[i:i + per_msg], (np.arange(per_msg) % 500 == 3)[:t[i:i + per_msg].size])
        if t[min(i + per_msg, t.size) - 1] >= due:
            due += 0.1
            feed.flush()
            assert feed.held == 0
            out.append(repr(core.status(now=clock.now)))
    core.close()
    return out, rec.calls, core


@pytest.mark.parametrize("per_msg", [1, 100])
def test_gathered_feed_reports_what_the_message_by_message_feed_does(stream, per_msg):
    t, x = stream
    ref, ref_calls, ref_core = _statuses(t, x, per_msg, 0)
    got, calls, core = _statuses(t, x, per_msg, 4096)
    assert len(got) == len(ref) >= 14
    assert got == ref                                  # every float of every status, to the last bit
    assert repr(calls) == repr(ref_calls)              # the innovation's feed unchanged (NaN too)
    e = core.estimator
    # 37 lost, and the 0.2 s the stamps jump forward again after the restarted stretch
    assert e.samples_missing == ref_core.estimator.samples_missing >= 37 + 2000
    assert e.samples_nonfinite == 5 and e.samples_out_of_order >= 1
    assert core.restarts == ref_core.restarts >= 1     # the out-of-order run restarted the core alike
