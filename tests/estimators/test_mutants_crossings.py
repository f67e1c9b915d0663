"""nip_twin/estimators/crossings.py against its documented recursion and its own two paths:
the tests behind its mutation score (docs/RELIABILITY.md "Mutation testing").

The reference here is the module docstring's period average, written out again from the
formulas (beta_k = 1 − exp(−Pbar_(k−1)/tau_f), num, den, num2, and Q with the chain of shared
crossings broken by a rejected period), fed with exact crossing times; and the stated
equality of the sample path and the block path, here with blocks of 1 to 7 samples (every
block boundary a place where the detector's carried state matters).
"""
import math

import numpy as np
import pytest

from nip_twin.estimators.crossings import CrossingFrequency

TAU = 0.2


def make():
    return CrossingFrequency(0.3, 20.0, 300.0, TAU, 0.3)


def reference(times):
    """(frequency, variance, Q/den², nper, settled) of the docstring's recursion on crossing
    times (periods outside [0.5/300, 2/20] s rejected: they break the chain, w = 0)."""
    num = den = num2 = q = w = acc = 0.0
    n = 0
    for a, b in zip(times[:-1], times[1:]):
        p = b - a
        if not (0.5 / 300 <= p <= 2 / 20):
            w = 0.0
            continue
        beta = 1 - math.exp(-(num / den if n else p) / TAU)
        num, den, num2 = (1 - beta) * num + beta * p, (1 - beta) * den + beta, (1 - beta) * num2 + beta * p * p
        c = (1 - beta) * w - beta
        q = (1 - beta) ** 2 * (q - w * w) + c * c + beta * beta
        w = beta
        acc += p
        n += 1
    mean = num / den
    return den / num, max(num2 / den - mean * mean, 0.0), q / den ** 2, n, n >= 3 and acc >= 2 * TAU


def _times():
    """Crossing times: periods 1/50 s ± a deterministic wobble, a rejected 0.2 s gap in the
    middle, then periods of 1/80 s."""
    p = [0.02 * (1 + 0.05 * math.sin(1.3 * k)) for k in range(40)] + [0.2] + [1 / 80.0] * 40
    return np.cumsum([1.0] + p).tolist()


def test_period_average_follows_the_documented_recursion():
    times = _times()
    cf = make()
    for k, tc in enumerate(times):
        cf.commit(tc)
        if k >= 2:
            f, var, q, n, settled = reference(times[:k + 1])
            assert cf.frequency_Hz == pytest.approx(f, rel=1e-12)
            v, qq = cf.spread()
            assert v == pytest.approx(var, rel=1e-9, abs=1e-18)
            assert qq == pytest.approx(q, rel=1e-12)
            assert cf.nper == n and cf.settled is settled


def test_settled_after_two_time_constants():
    """Periods of 1/64 s (exact in binary): settled at the 26th (2 tau_f = 0.4 s of periods:
    26/64 = 0.406 s), not the 25th (0.391 s)."""
    cf = make()
    for k in range(30):
        cf.commit(1.0 + k / 64.0)
        assert cf.settled is (k >= 26), k


def test_period_window_edges():
    """Inside [0.5/f_max, 2/f_min] = [1/600, 1/10] s a period counts, outside not."""
    for p, counts in ((0.6 / 300, True), (0.45 / 300, False), (0.095, True), (0.12, False)):
        cf = make()
        cf.commit(1.0)
        cf.commit(1.0 + p)
        assert (cf.nper == 1) is counts, p


def test_not_above_the_noise_clears_the_average():
    """A crossing committed below the noise floor forgets the average; averaging again starts
    from scratch (the same as a fresh detector on the later crossings)."""
    times = _times()[:30]
    cf = make()
    for tc in times[:15]:
        cf.commit(tc)
    cf.commit(times[15], above=False)
    assert cf.nper == 0 and math.isnan(cf.frequency_Hz) and math.isnan(cf.spread()[0])
    for tc in times[16:]:
        cf.commit(tc)
    fresh = make()
    for tc in times[15:]:
        fresh.commit(tc)
    assert cf.frequency_Hz == pytest.approx(fresh.frequency_Hz, rel=1e-12)
    assert cf.spread() == pytest.approx(fresh.spread(), rel=1e-12)


def _signal():
    fs = 2000.0
    t = 3.0 + np.arange(int(1.6 * fs)) / fs
    y = np.sin(2 * np.pi * 63.0 * t + 0.4) + 0.1 * np.random.default_rng(8).standard_normal(t.size)
    a_raw = 0.8 + 0.2 * np.sin(t)
    above = ~((t > 3.5) & (t < 3.6))
    return t, y, a_raw, above


def test_step_path_below_the_noise():
    """step(..., above=False) at a commit clears the average too: at the end of the 0.1 s
    stretch below the floor (6 crossings at 63 Hz) nothing is averaged."""
    t, y, a_raw, above = _signal()
    cf = make()
    last_below = int(np.flatnonzero(~above)[-1])
    for i, (ti, yi, ai, ab) in enumerate(zip(t.tolist(), y.tolist(), a_raw.tolist(), above.tolist())):
        cf.step(ti, yi, ai, ab)
        if i == last_below:
            assert cf.nper == 0
    assert cf.nper > 20


def test_block_equals_step_with_tiny_blocks():
    """Blocks of 1 to 7 samples and a stretch below the noise floor: per sample the same
    frequency, validity, period variance and Q/den² as the sample path (1e-12)."""
    t, y, a_raw, above = _signal()
    one = make()
    ref = []
    for ti, yi, ai, ab in zip(t.tolist(), y.tolist(), a_raw.tolist(), above.tolist()):
        one.step(ti, yi, ai, ab)
        ref.append((one.frequency_Hz, one.valid_at(ti)) + one.spread())
    ref = np.array(ref, dtype=float)
    sizes = np.random.default_rng(1).integers(1, 8, size=t.size)
    cuts = np.cumsum(sizes)
    cuts = cuts[cuts < t.size]
    blk = make()
    parts = [blk.block(a, b, c, trace=True, above=d) for a, b, c, d in
             zip(np.split(t, cuts), np.split(y, cuts), np.split(a_raw, cuts), np.split(above, cuts))]
    got = np.column_stack([np.concatenate([p[k] for p in parts]).astype(float) for k in range(4)])
    assert one.nper > 20
    for k in range(4):
        assert np.allclose(got[:, k], ref[:, k], rtol=1e-12, atol=0, equal_nan=True), k
    assert blk.armed == one.armed and blk.pending == one.pending
