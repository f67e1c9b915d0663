"""nip_twin/estimators/accounting.py at the edges of its module docstring's rules, counted by
hand: the tests behind its mutation score (docs/RELIABILITY.md "Mutation testing").

The rules: a step of round(dt·fs) = k > 1 sample periods counts k − 1 missing, less the
samples received inside it (finite stamp strictly after the last accepted one) but skipped as
non-finite; a step longer than max_gap_s restarts the stream (equal is bridged); |value| >
1e150 is non-finite (equal is a value); the sample path (admit) and the block path
(admit_block) count alike. Edges are exact in binary (fs = 2 Hz, steps of 0.25 s multiples).

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math

import numpy as np
import pytest

from nip_twin.estimators.accounting import CONTINUE, SKIP, START, InputAccounting

NAN = math.nan


def _counts(acc):
    return dict(seen=acc.samples_seen, nonfinite=acc.samples_nonfinite, out_of_order=acc.samples_out_of_order,
                missing=acc.samples_missing, resets=acc.resets, missing_in_run=acc.missing_in_run,
                skipped_in_run=acc.skipped_in_run, holes_in_run=acc.holes_in_run)


def _both(fs, max_gap, t, x):
    """The counts after the samples one by one, and after them as one block (they must agree)."""
    a = InputAccounting(fs, max_gap)
    verdicts = [a.admit(float(ti), float(xi)) for ti, xi in zip(t, x)]
    b = InputAccounting(fs, max_gap)
    accepted, starts = b.admit_block(np.asarray(t, float), np.asarray(x, float))
    assert _counts(a) == _counts(b)
    assert accepted.tolist() == [v != SKIP for v in verdicts]
    assert starts == [i for i, v in enumerate(verdicts) if v == START]
    return _counts(a), verdicts


def test_a_step_of_one_and_a_half_periods_is_two():
    """dt·fs = 1.5 exactly: round(1.5) = 2 periods, one sample missing (not ordinary)."""
    c, v = _both(2.0, 10.0, [0.0, 0.75], [1.0, 1.0])
    assert c["missing"] == 1 and c["holes_in_run"] == 1 and v == [START, CONTINUE]
    c, _ = _both(2.0, 10.0, [0.0, 0.5, 0.75 + 0.5 - 1e-9], [1.0, 1.0, 1.0])   # just under 1.5: ordinary
    assert c["missing"] == 0


def test_a_step_equal_to_the_gap_is_bridged():
    """dt = max_gap_s: bridged (CONTINUE, its missing sample counted in the run); longer: restart."""
    c, v = _both(2.0, 1.0, [0.0, 1.0], [1.0, 1.0])
    assert v == [START, CONTINUE] and c["resets"] == 0 and c["missing"] == 1 and c["missing_in_run"] == 1
    c, v = _both(2.0, 1.0, [0.0, 1.5], [1.0, 1.0])
    assert v == [START, START] and c["resets"] == 1 and c["missing"] == 2 and c["missing_in_run"] == 0


def test_the_largest_value_is_a_value():
    """|x| = 1e150 is accepted; the next float above is not."""
    big = InputAccounting.MAX_ABS_VALUE
    c, v = _both(2.0, 10.0, [0.0, 0.5, 1.0], [big, -big, np.nextafter(big, math.inf)])
    assert v == [START, CONTINUE, SKIP] and c["nonfinite"] == 1 and c["seen"] == 2


def test_steps_across_zero_time():
    """Stamps from −0.5 s: a step of 1.0004 s at 1 kHz (max_gap 0.01 s) is a restart with
    round(1000.4) − 1 = 999 missing, wherever zero lies; a step of one period across zero is
    ordinary."""
    c, v = _both(1000.0, 0.01, [-0.5, 0.5004], [1.0, 1.0])
    assert v == [START, START] and c["resets"] == 1 and c["missing"] == 999
    c, v = _both(1000.0, 0.01, [-0.001, 0.0, 0.001], [1.0, 1.0, 1.0])
    assert v == [START, CONTINUE, CONTINUE] and c["missing"] == 0


def test_skipped_samples_inside_a_step():
    """Two NaN values with stamps inside a 4-period step: 3 − 2 = 1 missing, 2 skipped in the
    run; a NaN at the last accepted stamp is not inside the coming step (3 − 0 = 3 missing)."""
    c, _ = _both(1000.0, 1.0, [0.0, 0.001, 0.002, 0.004], [1.0, NAN, NAN, 1.0])
    assert c["missing"] == 1 and c["skipped_in_run"] == 2 and c["nonfinite"] == 2 and c["holes_in_run"] == 1
    c, _ = _both(1000.0, 1.0, [0.0, 0.0, 0.004], [1.0, NAN, 1.0])
    assert c["missing"] == 3 and c["skipped_in_run"] == 0 and c["nonfinite"] == 1


def test_skipped_in_run_adds_up_over_the_run():
    """Two steps with one NaN inside each (k = 2: 1 − 1 = 0 missing; k = 3: 2 − 1 = 1): 2 skipped in the run."""
    c, _ = _both(1000.0, 1.0, [0.0, 0.001, 0.002, 0.003, 0.004, 0.006], [1.0, NAN, 1.0, 1.0, NAN, 1.0])
    assert c["skipped_in_run"] == 2 and c["nonfinite"] == 2 and c["missing"] == 1


def test_a_skipped_sample_between_ordinary_steps():
    """A NaN stamped between two samples one period apart: the second is not ordinary (one
    skipped in between), whether it comes by admit or opens a block."""
    a = InputAccounting(1000.0, 1.0)
    a.admit(0.0, 1.0)
    assert a.admit(0.0005, NAN) == SKIP
    accepted, starts = a.admit_block(np.array([0.001, 0.002]), np.array([1.0, 1.0]))
    assert accepted.tolist() == [True, True] and starts == []
    assert a.skipped_in_run == 1 and a.samples_missing == 0 and a.samples_seen == 3
    # and an empty block in that state changes nothing
    b = InputAccounting(1000.0, 1.0)
    b.admit(0.0, 1.0)
    b.admit(0.0005, NAN)
    accepted, starts = b.admit_block(np.zeros(0), np.zeros(0))
    assert accepted.size == 0 and starts == []
    assert b.admit(0.001, 1.0) == CONTINUE and b.skipped_in_run == 1


def test_a_first_sample_without_a_value():
    """Before any accepted sample, a NaN value with a finite stamp is counted non-finite; the
    next sample starts the stream."""
    a = InputAccounting(1000.0, 1.0)
    assert a.admit(0.0, NAN) == SKIP
    assert a.admit(0.001, 1.0) == START
    assert a.samples_nonfinite == 1 and a.samples_missing == 0 and a.samples_seen == 1
    c, v = _both(1000.0, 1.0, [0.0, 0.001, 0.002], [NAN, 1.0, 1.0])
    assert v == [SKIP, START, CONTINUE] and c["nonfinite"] == 1 and c["seen"] == 2
