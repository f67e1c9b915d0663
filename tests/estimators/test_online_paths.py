"""nip_twin.estimators.online: the sample path (update) and the block path (update_block) are
one arithmetic -- they agree to 1e-12 relative, flags and counters identical, for any split
into blocks, on records with bad samples, holes, gaps, floors and restarts."""

import math

import numpy as np
import pytest

from nip_twin.estimators import (
    EstimateTrace,
    EstimatorConfig,
    OnlineVibrationEstimator,
    synthetic_signal,
)


def sample_path(cfg, t, x):
    """update() per sample; returns the estimator and estimate() after each accepted one."""
    one = OnlineVibrationEstimator(cfg)
    rows = []
    for ti, xi in zip(t.tolist(), x.tolist()):
        k = one.samples_seen
        one.update(ti, xi)
        if one.samples_seen > k:
            rows.append(one.estimate())
    return one, rows


def _assert_trace_matches_estimates(tr, rows):
    assert len(rows) == tr.t.size
    for name, field in (("amplitude", "amplitude"), ("frequency_Hz", "frequency_Hz"),
                        ("growth_rate_per_s", "growth_rate_per_s")):
        got = np.array([getattr(r, field) for r in rows])
        ref = getattr(tr, name)
        assert np.array_equal(np.isnan(got), np.isnan(ref)), name
        m = ~np.isnan(ref)
        scale = {"amplitude": np.abs(ref[m]), "frequency_Hz": np.abs(ref[m]),
                 "growth_rate_per_s": np.maximum(np.abs(ref[m]), 1.0)}[name]
        assert np.all(np.abs(got[m] - ref[m]) <= 1e-12 * scale), name
    for name in ("amplitude_valid", "frequency_valid", "growth_rate_valid", "below_floor"):
        assert np.array_equal([getattr(r, name) for r in rows], getattr(tr, name)), name
    # the noise floor, SNR and standard errors (issue 14) agree likewise
    for name in ("noise_floor", "snr_dB", "amplitude_se", "frequency_se_Hz", "growth_rate_se_per_s"):
        got = np.array([getattr(r, name) for r in rows])
        np.testing.assert_allclose(got, getattr(tr, name), rtol=1e-9, atol=1e-9 if name == "snr_dB" else 0,
                                   err_msg=name)


def _dirty_record():
    """80 Hz growing signal with noise, NaN/inf values and times, duplicates, out-of-order
    samples and one long gap (restart)."""
    t, x, _ = synthetic_signal(1000.0, 80.0, 1.0, 1e4, duration_s=2.5, dc=6e4, snr_dB=25, seed=1)
    t, x = t.copy(), x.copy()
    x[[100, 700, 1500]] = [np.nan, np.inf, -np.inf]
    t[[300, 1200]] = np.nan
    t[[900, 901]] = t[899]  # duplicates
    t[1300] = t[1290]  # out of order
    t[1800:] += 0.5  # gap -> restart
    return t, x


def test_block_equals_sample_by_sample():
    """Sample path vs one block vs random blocks: estimates and traces agree to 1e-12
    relative (growth rate: 1e-12 x max(|sigma|, 1 1/s)); flags and counters identical."""
    t, x = _dirty_record()
    fs = 1000.0
    cfg = EstimatorConfig(sample_rate_Hz=fs)
    ref = OnlineVibrationEstimator(cfg)
    tr = ref.update_block(t, x, trace=True)
    one, rows = sample_path(cfg, t, x)
    _assert_trace_matches_estimates(tr, rows)
    rng = np.random.default_rng(5)
    cuts = np.sort(rng.choice(np.arange(1, t.size), size=40, replace=False))
    chunked = OnlineVibrationEstimator(cfg)
    parts = [chunked.update_block(a, b, trace=True)
             for a, b in zip(np.split(t, cuts), np.split(x, cuts))]
    tr2 = EstimateTrace.concatenate(parts)
    for name in ("amplitude", "frequency_Hz", "growth_rate_per_s"):
        np.testing.assert_allclose(getattr(tr2, name), getattr(tr, name), rtol=1e-12,
                                   atol=1e-12 if name == "growth_rate_per_s" else 0)
    # without trace: small blocks take the sample path, large ones the vectorised path
    mixed = OnlineVibrationEstimator(cfg)
    for a, b in zip(np.split(t, cuts[::4]), np.split(x, cuts[::4])):
        mixed.update_block(a, b)
    for e in (one.estimate(), chunked.estimate(), mixed.estimate()):
        r = ref.estimate()
        assert e.amplitude == pytest.approx(r.amplitude, rel=1e-12)
        assert e.frequency_Hz == pytest.approx(r.frequency_Hz, rel=1e-12)
        assert e.growth_rate_per_s == pytest.approx(r.growth_rate_per_s, abs=1e-12)
        assert (e.samples_seen, e.samples_nonfinite, e.samples_out_of_order, e.samples_missing, e.resets,
                e.last_time, e.time_since_start_s, e.mean_sample_rate_Hz) == (
            r.samples_seen, r.samples_nonfinite, r.samples_out_of_order, r.samples_missing, r.resets,
            r.last_time, r.time_since_start_s, r.mean_sample_rate_Hz)
        assert (e.amplitude_valid, e.frequency_valid, e.growth_rate_valid) == (
            r.amplitude_valid, r.frequency_valid, r.growth_rate_valid)


@pytest.mark.parametrize("seed", range(4))
def test_block_equals_samples_fuzz(seed):
    """Random records (frequency, growth, DC, scale, noise) with random bad samples,
    duplicates, backward steps, short and long gaps, stretches of zeros and an envelope floor
    near the amplitude (regression cleared and restarted), cut into random blocks: the block
    path (with and without trace) equals the sample path to 1e-12, counters identical."""
    rng = np.random.default_rng(100 + seed)
    fs = float(rng.choice([1000.0, 2000.0, 5000.0]))
    n = int(3.0 * fs)
    tp = np.arange(n) / fs
    amp = 10 ** rng.uniform(-9, 4)
    sigma = rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 1.0)
    x = (amp * np.exp(sigma * tp) * np.sin(2 * np.pi * rng.uniform(40, 200) * tp)
         + rng.uniform(-50, 50) * amp + 0.01 * amp * rng.standard_normal(n))
    t = 10.0 + tp + rng.uniform(-0.02, 0.02, n) / fs
    for _ in range(3):  # stretches of zeros
        i = int(rng.integers(0, n - 400))
        x[i:i + int(rng.integers(50, 400))] = 0.0
    bad = rng.choice(n, size=20, replace=False)
    x[bad[:10]] = rng.choice([np.nan, np.inf, -np.inf], size=10)
    t[bad[10:13]] = np.nan
    for i in bad[13:17]:
        t[i] = t[i - 1]  # duplicate (or NaN neighbour)
    for i in bad[17:]:
        t[i] = t[i - 1] - 1e-3  # backward
    g1, g2 = sorted(rng.integers(100, n, size=2))
    t[g1:] += 3.0 / fs  # short gap, bridged
    t[g2:] += 0.5  # long gap, restart
    # seeds 1-3: a floor at the mid-record envelope, which the envelope crosses (regression
    # cleared or restarted there)
    floor = 0.0 if seed == 0 else amp * math.exp(sigma * 1.5)
    cfg = EstimatorConfig(sample_rate_Hz=fs, amplitude_floor=floor)
    one, rows = sample_path(cfg, t, x)
    cuts = np.sort(rng.choice(np.arange(1, n), size=25, replace=False))
    blk, blk_nt = OnlineVibrationEstimator(cfg), OnlineVibrationEstimator(cfg)
    tr = EstimateTrace.concatenate([blk.update_block(a, b, trace=True)
                                    for a, b in zip(np.split(t, cuts), np.split(x, cuts))])
    for a, b in zip(np.split(t, cuts[::3]), np.split(x, cuts[::3])):
        blk_nt.update_block(a, b)
    _assert_trace_matches_estimates(tr, rows)
    r = one.estimate()
    for e in (blk.estimate(), blk_nt.estimate()):
        for name in ("amplitude", "frequency_Hz"):
            a_, b_ = getattr(e, name), getattr(r, name)
            assert (math.isnan(a_) and math.isnan(b_)) or a_ == pytest.approx(b_, rel=1e-12)
        a_, b_ = e.growth_rate_per_s, r.growth_rate_per_s
        assert (math.isnan(a_) and math.isnan(b_)) or abs(a_ - b_) <= 1e-12 * max(1, abs(b_))
        for name in ("amplitude_valid", "frequency_valid", "growth_rate_valid", "samples_seen",
                     "samples_nonfinite", "samples_out_of_order", "samples_missing", "resets", "last_time"):
            assert getattr(e, name) == getattr(r, name), name
    assert r.resets >= 1 and r.samples_nonfinite >= 10 and r.samples_out_of_order >= 1


def test_long_record_block_equals_samples_10kHz():
    """10 kHz, 3 s (several regression re-centrings): sample path and block path agree to
    1e-12 at the end."""
    t, x, _ = synthetic_signal(10000.0, 200.0, -0.5, 1e-9, duration_s=3.0, dc=3e-9, snr_dB=30)
    cfg = EstimatorConfig(sample_rate_Hz=10000.0)
    a, b = OnlineVibrationEstimator(cfg), OnlineVibrationEstimator(cfg)
    a.update_block(t, x)
    for ti, xi in zip(t.tolist(), x.tolist()):
        b.update(ti, xi)
    ea, eb = a.estimate(), b.estimate()
    assert ea.valid and eb.valid
    assert eb.amplitude == pytest.approx(ea.amplitude, rel=1e-12)
    assert eb.frequency_Hz == pytest.approx(ea.frequency_Hz, rel=1e-12)
    assert eb.growth_rate_per_s == pytest.approx(ea.growth_rate_per_s, abs=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_block_equals_samples_with_holes_at_block_edges(seed):
    """Samples lost in transport (holes of 1-8 periods, some followed by a received NaN),
    stamps jittered up to +-0.45 periods (steps near the 1.5-period rounding edge), blocks cut
    right at holes, right after a NaN and at random, large (vectorised) and small (sample
    path): the traces agree to 1e-12 and every counter equals the sample path's, including
    samples_missing."""
    rng = np.random.default_rng(40 + seed)
    fs = 1000.0
    t, x, _ = synthetic_signal(fs, 80.0, 0.5, 2e-6, duration_s=3.0, dc=1e-5, snr_dB=30,
                               seed=seed)
    t = t + rng.uniform(-0.45, 0.45, t.size) / fs
    keep = np.ones(t.size, bool)
    holes = rng.choice(np.arange(10, t.size - 10, 25), 50, replace=False)
    for s in holes:
        keep[s:s + int(rng.integers(1, 9))] = False
    x = x.copy()
    x[holes[:20] + 8] = np.nan       # received right after (or inside) a hole
    t, x = t[keep], x[keep]
    cfg = EstimatorConfig(sample_rate_Hz=fs)
    one, rows = sample_path(cfg, t, x)
    nan_at = np.flatnonzero(np.isnan(x))
    gap_at = np.flatnonzero(np.diff(t) > 1.5 / fs) + 1
    cuts = np.unique(np.concatenate([gap_at[::2], nan_at[::2] + 1,
                                     rng.choice(np.arange(1, t.size), 10, replace=False)]))
    blk, blk_nt = OnlineVibrationEstimator(cfg), OnlineVibrationEstimator(cfg)
    tr = EstimateTrace.concatenate([blk.update_block(a, b, trace=True)
                                    for a, b in zip(np.split(t, cuts), np.split(x, cuts))])
    big = cuts[::15]  # blocks > SMALL_BLOCK go through the vectorised path, others not
    assert np.max(np.diff(np.r_[0, big, t.size])) > OnlineVibrationEstimator.SMALL_BLOCK
    for a, b in zip(np.split(t, big), np.split(x, big)):
        blk_nt.update_block(a, b)
    _assert_trace_matches_estimates(tr, rows)
    r = one.estimate()
    assert r.samples_missing > 100 and r.samples_nonfinite == nan_at.size > 10
    for e in (blk.estimate(), blk_nt.estimate()):
        for name in ("samples_seen", "samples_nonfinite", "samples_out_of_order",
                     "samples_missing", "resets", "last_time", "amplitude_valid",
                     "frequency_valid", "growth_rate_valid"):
            assert getattr(e, name) == getattr(r, name), name
        for name in ("amplitude", "frequency_Hz", "growth_rate_per_s"):
            a_, b_ = getattr(e, name), getattr(r, name)
            assert (math.isnan(a_) and math.isnan(b_)) or abs(a_ - b_) <= 1e-12 * max(1, abs(b_))


def test_stored_samples_give_the_floats_of_one_at_a_time():
    """update() stores admitted samples and runs their stages when read (or every DEFER_MAX,
    through the block path); blocks shorter than DEFER_MAX are stored alike. Read after every
    sample (each sample through the scalar stages) or only at samples 1500 and the last (the
    stored samples through the block path: 1500 after a restart, then a run crossing
    DEFER_MAX), through two restarts (a gap, 11 stamps lost), a bridged hole and bad values:
    every field of estimate() identical to the last bit, and the counters up to date after
    each update()."""
    t, x, _ = synthetic_signal(2000.0, 80.0, 1.0, 1e4, duration_s=3.0, dc=6e4, snr_dB=25, seed=2)
    t, x = t.copy(), x.copy()
    x[[300, 2000, 4500]] = [np.nan, np.inf, np.nan]
    t[[2600, 2601]] = t[2599]              # duplicates
    t[1000:1010] = np.nan                  # 11 periods to the next stamp: a restart
    t[800:] += 0.5                         # gap -> restart
    t[5200:] += 0.004                      # a hole of 7 samples, bridged
    n = t.size
    cfg = EstimatorConfig(sample_rate_Hz=2000.0)
    each, stored, blocks = (OnlineVibrationEstimator(cfg) for _ in range(3))
    assert n - 1500 > OnlineVibrationEstimator.DEFER_MAX
    for i, (ti, xi) in enumerate(zip(t.tolist(), x.tolist())):
        each.update(ti, xi)
        ref = each.estimate()
        stored.update(ti, xi)
        assert (stored.samples_seen, stored.samples_nonfinite, stored.samples_out_of_order,
                stored.samples_missing, stored.resets, stored.t_last) == (
            ref.samples_seen, ref.samples_nonfinite, ref.samples_out_of_order,
            ref.samples_missing, ref.resets, each.t_last)
        if i == n - 2:                     # DEFER_MAX of them ran without a read
            assert stored._pending == (stored.samples_seen - seen_at_read
                                       - OnlineVibrationEstimator.DEFER_MAX) > 0
        if i in (1500, n - 1):
            assert repr(stored.estimate()) == repr(ref), i
            seen_at_read = stored.samples_seen
    assert ref.resets == 2 and ref.samples_missing >= 7 and ref.samples_nonfinite == 13
    for i in range(0, n, 700):             # blocks shorter than DEFER_MAX: stored
        blocks.update_block(t[i:i + 700], x[i:i + 700])
    assert blocks._pending > 0
    assert repr(blocks.estimate()) == repr(each.estimate())
