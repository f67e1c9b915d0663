"""nip_twin.estimators.accounting on its own: the verdicts and counts of admit() (non-finite,
out of order, missing, restarts), admit_block() equal to admit() per sample, and the
'ordinary' test that lets the block path skip admit() only where it would count nothing."""

import math

import numpy as np
import pytest

from nip_twin.estimators.accounting import CONTINUE, SKIP, START, InputAccounting

FS = 1000.0
COUNTERS = ("samples_seen", "samples_nonfinite", "samples_out_of_order", "samples_missing",
            "resets")


def state(a):
    return tuple(getattr(a, n) for n in COUNTERS) + (a.t_last, a._skipped_inside, a._started)


def test_verdicts_and_counts():
    """One sequence through every rule: start, NaN/inf values and stamps, |x| > 1e150, a
    duplicate, a backward stamp, a hole of 3 periods (2 missing), a hole of 4 periods with a
    NaN received inside (2 missing, not 3), a gap > max_gap_s (a restart, nothing missing)."""
    a = InputAccounting(FS, 10.0 / FS)
    h = 1.0 / FS
    seq = [(1.0, 0.0, START), (1.0 + h, math.nan, SKIP), (1.0 + h, 1.0, CONTINUE),
           (math.nan, 1.0, SKIP), (math.inf, 1.0, SKIP), (1.0 + 2 * h, -1e151, SKIP),
           (1.0 + 2 * h, 1.0, CONTINUE), (1.0 + 2 * h, 1.0, SKIP), (1.0 + h, 1.0, SKIP),
           (1.0 + 5 * h, 1.0, CONTINUE),                    # 2 missing
           (1.0 + 7 * h, math.inf, SKIP), (1.0 + 9 * h, 1.0, CONTINUE),  # 3 - 1 = 2 missing
           (1.0 + 30 * h, 1.0, START)]                      # > max_gap: restart, 20 missing
    assert [a.admit(t, x) for t, x, _ in seq] == [v for _, _, v in seq]
    assert (a.samples_seen, a.samples_nonfinite, a.samples_out_of_order, a.samples_missing,
            a.resets) == (6, 5, 2, 24, 1)
    assert a.missing_in_run == 0                             # the run started after the gap
    assert a.t_last == 1.0 + 30 * h
    a.forget_stream()
    assert a.admit(0.5, 1.0) == START and a.resets == 1  # a new stream, any stamp, no reset


def test_rounding_decides_what_is_missing():
    """A step of 1.49 periods (or 0.6) is the next sample; 1.5 periods (round half to even:
    2) counts one missing, 2.49 periods one, 2.51 two."""
    a = InputAccounting(FS, 10.0 / FS)
    t = 0.0
    a.admit(t, 0.0)
    for periods, missing in ((1.0, 0), (1.49, 0), (0.6, 0), (1.5, 1), (2.49, 2), (2.51, 4)):
        t += periods / FS
        assert a.admit(t, 0.0) == CONTINUE
        assert a.samples_missing == missing, periods


def dirty_stream(rng, n=3000):
    """Jittered 1 kHz stamps with holes (up to 9 periods), NaN/inf values and stamps,
    duplicates, backward steps and two long gaps."""
    t = 10.0 + np.arange(n) / FS + rng.uniform(-0.3, 0.3, n) / FS
    x = rng.standard_normal(n)
    keep = np.ones(n, bool)
    for s in rng.choice(np.arange(5, n - 10, 20), 60, replace=False):
        keep[s:s + int(rng.integers(1, 9))] = False
    t[1000:] += 0.05
    t[2200:] += 0.02
    t, x = t[keep], x[keep]
    m = t.size
    bad = rng.choice(np.arange(1, m), 120, replace=False)
    x[bad[:40]] = rng.choice([np.nan, np.inf, -np.inf, 1e200], 40)
    t[bad[40:55]] = rng.choice([np.nan, np.inf, -np.inf], 15)
    for i in bad[55:90]:
        t[i] = t[i - 1]
    for i in bad[90:]:
        t[i] = t[i - 1] - rng.uniform(0, 3) / FS
    return t, x


@pytest.mark.parametrize("seed", range(5))
def test_admit_block_equals_admit_per_sample(seed):
    """Random dirty streams cut into random blocks (so that skipped samples straddle block
    edges): the accepted mask, the START indices, every counter and the carried state equal
    admit() sample by sample."""
    rng = np.random.default_rng(seed)
    t, x = dirty_stream(rng)
    one = InputAccounting(FS, 10.0 / FS)
    verdicts = np.array([one.admit(ti, xi) for ti, xi in zip(t.tolist(), x.tolist())])
    blk = InputAccounting(FS, 10.0 / FS)
    cuts = np.sort(rng.choice(np.arange(1, t.size), 40, replace=False))
    acc, starts, off = [], [], 0
    for tb, xb in zip(np.split(t, cuts), np.split(x, cuts)):
        a, s = blk.admit_block(tb, xb)
        acc.append(a)
        starts += [off + i for i in s]
        off += tb.size
    assert np.array_equal(np.concatenate(acc), verdicts != SKIP)
    assert starts == np.flatnonzero(verdicts == START).tolist()
    assert state(blk) == state(one)
    assert one.samples_missing > 50 and one.resets >= 2 and one.samples_out_of_order > 30


def test_ordinary_means_nothing_to_count():
    """Wherever ordinary(dt, x) holds (scalar and array forms agree), admit() after an
    accepted sample returns CONTINUE and changes only samples_seen and t_last."""
    dts = np.array([-1e-3, 0.0, 5e-324, 1e-16, 1e-4, 0.999e-3, 1e-3, 1.4999e-3, 1.5e-3, 1.5001e-3,
                    2e-3, 9.9e-3, 1e-2, 1.01e-2, math.inf, math.nan])
    xs = np.array([0.0, -3.0, 1e150, -1e150, 1.0000001e150, math.nan, math.inf])
    a = InputAccounting(FS, 10.0 / FS)
    for t in 1.0 + dts:
        dt = t - 1.0
        for x in xs:
            vec = bool(a.ordinary(np.array([dt]), np.array([x]))[0])
            scal = bool(a.ordinary(float(dt), float(x)))
            assert vec == scal, (dt, x)
            b = InputAccounting(FS, 10.0 / FS)
            b.admit(1.0, 0.0)
            before = state(b)
            verdict = b.admit(float(t), float(x))
            if scal:
                assert verdict == CONTINUE, (dt, x)
                after = state(b)
                assert after[0] == before[0] + 1 and after[1:5] == before[1:5]
                assert after[6:] == before[6:]
    # a tight max_gap_s (1.2 periods) is part of the test
    c = InputAccounting(FS, 1.2 / FS)
    assert c.ordinary(1.1e-3, 0.0) and not c.ordinary(1.3e-3, 0.0)


def test_per_run_counters_by_hand():
    """``missing_in_run`` / ``skipped_in_run`` / ``holes_in_run`` (the monitor's rate from the
    stamps and its loss-or-rate rule read them, nip_twin/monitor.py): counted by hand on one stream. Samples 0..4, 2 lost, 7, a NaN
    at 8's stamp, 9, then a gap longer than max_gap (10 samples): a new run, its counts 0;
    in it one more lost."""
    a = InputAccounting(FS, 10.0 / FS)
    h = 1.0 / FS
    for k in range(5):
        a.admit(k * h, 1.0)
    assert (a.missing_in_run, a.skipped_in_run) == (0, 0)
    a.admit(7 * h, 1.0)                    # 5 and 6 lost
    assert (a.missing_in_run, a.skipped_in_run) == (2, 0)
    assert a.admit(8 * h, math.nan) == SKIP
    a.admit(9 * h, 1.0)                    # 8 arrived (non-finite): skipped, not missing
    assert (a.missing_in_run, a.skipped_in_run, a.samples_missing) == (2, 1, 2)
    assert a.holes_in_run == 1                 # the step 4 -> 7; 7 -> 9 held the NaN, no hole
    assert a.admit(30 * h, 1.0) == START   # 20 samples late: a new run
    assert (a.missing_in_run, a.skipped_in_run) == (0, 0) and a.samples_missing == 2 + 20
    a.admit(32 * h, 1.0)                   # 31 lost
    assert (a.missing_in_run, a.skipped_in_run, a.samples_missing) == (1, 0, 23) and a.holes_in_run == 1
    a.forget_stream()
    assert (a.missing_in_run, a.skipped_in_run, a.holes_in_run) == (0, 0, 0) and a.samples_missing == 23
