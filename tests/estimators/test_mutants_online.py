"""nip_twin/estimators/online.py against independent references: the tests behind its mutation
score (docs/RELIABILITY.md "Mutation testing", group ``est_online``).

The references: signals written out here with numpy (known amplitude, growth rate and
frequency, a seeded noise), on a dyadic time grid (fs = 1024 Hz, t = k/fs, time constants of
1/16 and 1/4 s) so that every warm-up threshold of the module docstring falls exactly on a
sample and is checked to the sample (the band-pass's settling time from scipy's Butterworth
poles); the band-pass gain from scipy's transfer-function polynomials; the SNR margins at
1 dB either side; the deferral at DEFER_MAX and one short of it against a block that runs at
once (the docstring: the same floats); gaps against the 1.5-period rule. Function-scoped
(mutmut maps a test to the functions called while it runs).
"""
import math

import numpy as np
import pytest
from scipy import signal

from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator

FS = 1024.0
TAU_A, TAU_S = 0.0625, 0.25          # envelope and growth time constants (s), dyadic


def dyadic(**kw):
    return EstimatorConfig(sample_rate_Hz=FS, envelope_tau_s=TAU_A, growth_tau_s=TAU_S, **kw)


def tone(n, fs=FS, amp=1.0, sigma=0.0, f=97.0, dc=5.0, noise=1e-4, seed=1, t0=0.0):
    """(t, x, true envelope): amp e^(sigma t') sin(2 pi f t' + 0.3) + dc + white noise."""
    tp = np.arange(n) / fs
    env = amp * np.exp(sigma * tp)
    x = env * np.sin(2 * math.pi * f * tp + 0.3) + dc
    return t0 + tp, x + noise * np.random.default_rng(seed).standard_normal(n), env


def settle_s(cfg):
    """T_bp: ln(1e3) over the slowest decay rate of the band-pass's poles (scipy's Butterworth)."""
    fs = cfg.sample_rate_Hz
    p = np.r_[signal.butter(cfg.filter_order, cfg.highpass_hz_eff, "highpass", fs=fs, output="zpk")[1],
              signal.butter(cfg.filter_order, cfg.lowpass_hz_eff, "lowpass", fs=fs, output="zpk")[1]]
    return math.log(1e3) / (-math.log(np.max(np.abs(p))) * fs)


def gain_tf(cfg, f, sigma=0.0):
    """|H_BP(e^((sigma + j 2 pi f) h))| from the band-pass's transfer-function polynomials."""
    fs = cfg.sample_rate_Hz
    b1, a1 = signal.butter(cfg.filter_order, cfg.highpass_hz_eff, "highpass", fs=fs)
    b2, a2 = signal.butter(cfg.filter_order, cfg.lowpass_hz_eff, "lowpass", fs=fs)
    z = np.exp(complex(sigma, 2 * math.pi * f) / fs)
    return abs(np.polyval(b1, z) / np.polyval(a1, z) * np.polyval(b2, z) / np.polyval(a2, z))


def first(mask):
    return int(np.argmax(mask)) if mask.any() else None


# measured worst errors where valid (t < 3 s, noise 1e-4), the bounds asserted twice them
@pytest.mark.parametrize("sigma, amp_err, growth_err, f_err", [
    (0.0, 1.2e-4, 8.8e-5, 3.2e-3), (2.0, 6.9e-4, 5.6e-3, 3.4e-3), (-1.5, 2.4e-3, 1.5e-2, 1.3e-2)])
def test_warm_up_thresholds_fall_on_their_samples(sigma, amp_err, growth_err, f_err):
    """The module docstring's warm-up on a live signal (window fit off: the recursive values),
    to the sample, in the trace and in estimate() after single updates: the envelope starts
    at the first sample with t - t0 >= T_bp (the noise floor NaN before); the regression 6
    tau_A later (the signal above the floor from the start); the growth rate and the
    amplitude valid 2 tau_s after that; sigma corrects the amplitude 4 tau_A after the
    regression started (the error drops from ~20 % to 0.2 % there with sigma = 2 or -1.5);
    below_floor never (the regression's first point at
    that sample: a slope from the next). Then amplitude, growth rate and frequency where valid within twice
    their measured worst errors of the true envelope, sigma and f."""
    cfg = dyadic(window_s=0.0)
    n = int(3 * FS)
    t, x, env = tone(n, sigma=sigma)
    est = OnlineVibrationEstimator(cfg)
    tr = est.update_block(t, x, trace=True)
    i_env = math.ceil(settle_s(cfg) * FS)
    assert est.t_bp == pytest.approx(settle_s(cfg), rel=1e-12)
    i_reg = i_env + int(6 * TAU_A * FS)
    i_valid = i_reg + int(2 * TAU_S * FS)
    i_corr = i_reg + int(4 * TAU_A * FS)
    assert first(np.isfinite(tr.noise_floor)) == i_env
    assert np.isnan(tr.noise_floor[:i_env]).all() and np.isfinite(tr.noise_floor[i_env:]).all()
    assert (tr.snr_dB[i_env:] >= 6.0).all() and not tr.below_floor.any()
    assert first(tr.growth_rate_valid) == i_valid and tr.growth_rate_valid[i_valid:].all()
    assert first(tr.amplitude_valid) == i_valid and tr.amplitude_valid[i_valid:].all()
    # the regression's first point at i_reg (a slope from the second on)
    assert first(np.isfinite(tr.growth_rate_per_s)) == i_reg + 1
    err = np.abs(tr.amplitude / env - 1)
    if sigma:
        assert err[i_corr - 1] > 0.1 and err[i_corr] < 0.01
    assert err[i_valid:].max() <= 2 * amp_err
    assert np.abs(tr.growth_rate_per_s[i_valid:] - sigma).max() <= 2 * growth_err
    fv = tr.frequency_valid
    assert fv[-1] and np.abs(tr.frequency_Hz[fv] - 97.0).max() <= 2 * f_err
    # the sample path, read around each threshold
    one = OnlineVibrationEstimator(cfg)
    reads = {i_env - 1, i_env, i_reg - 1, i_reg, i_reg + 1, i_corr - 1, i_corr, i_valid - 1, i_valid, n - 1}
    for i in range(n):
        one.update(float(t[i]), float(x[i]))
        if i in reads:
            e = one.estimate()
            assert math.isnan(e.noise_floor) == (i < i_env), i
            assert e.growth_rate_valid == e.amplitude_valid == (i >= i_valid), i
            assert math.isnan(e.growth_rate_per_s) == (i <= i_reg), i
            assert e.amplitude == pytest.approx(tr.amplitude[i], rel=1e-12, nan_ok=True), i
            assert not e.below_floor
    assert e.time_since_start_s == t[-1] - t[0] and e.last_time == t[-1]
    assert e.mean_sample_rate_Hz == FS                   # (n - 1) / (t[-1] - t[0]), exact
    assert e.samples_seen == n


def test_below_the_floor_after_the_envelope_warm_up():
    """Noise only, under a fixed floor (amplitude_floor): below_floor from the first sample
    with t - t0 >= T_bp + 4 tau_A (the envelope warmed up), nothing valid, the noise floor the
    fixed one exactly, the SNR -inf where A_raw^2 <= F^2."""
    cfg = dyadic(window_s=0.0, amplitude_floor=0.5)
    n = int(1.5 * FS)
    t, x, _ = tone(n, amp=0.0, noise=0.01)
    est = OnlineVibrationEstimator(cfg)
    tr = est.update_block(t, x, trace=True)
    i_env = math.ceil(settle_s(cfg) * FS)
    i_warm = int(np.argmax(t - t[0] >= settle_s(cfg) + 4 * TAU_A))
    assert first(tr.below_floor) == i_warm and tr.below_floor[i_warm:].all()
    assert not (tr.amplitude_valid.any() or tr.frequency_valid.any() or tr.growth_rate_valid.any())
    assert (tr.noise_floor[i_env:] == 0.5).all()
    assert (tr.snr_dB[i_env:] == -math.inf).all()
    e = est.estimate()
    assert e.below_floor and e.noise_floor == 0.5 and e.snr_dB == -math.inf
    assert not (e.amplitude_valid or e.frequency_valid or e.growth_rate_valid)


@pytest.mark.parametrize("path, window_s", [("block", 0.0), ("block", 1.5), ("sample", 0.0)])
@pytest.mark.parametrize("snr_dB, above, f_valid", [
    (5.0, False, False), (7.0, True, False), (11.0, True, False), (13.0, True, True)])
def test_the_snr_margins_set_the_flags(path, window_s, snr_dB, above, f_valid):
    """A steady 1.0 tone at 97 Hz under a fixed floor F (amplitude_floor) chosen so that
    (through the block path, and through the sample path read every 150 samples, window off)
    A_y^2/F^2 = (|H_BP|^2 - F^2)/F^2 is 1 dB on either side of snr_margin_dB (6) and
    frequency_snr_dB (12): below_floor and frequency_valid switch there; the reported SNR
    within 0.05 dB of that (the envelope's ripple); the floor F exactly; above the floor the
    amplitude sqrt(A_raw^2 - F^2)/|H_BP| to 1e-3 of sqrt(|H|^2 - F^2)/|H| (window off) or 1.0
    to 1e-3 (the window fit, its residual at the floor's power)."""
    hr = gain_tf(dyadic(), 97.0)
    floor = hr / math.sqrt(1 + 10 ** (snr_dB / 10))
    cfg = dyadic(window_s=window_s, amplitude_floor=floor)
    t, x, _ = tone(int(2.5 * FS))
    est = OnlineVibrationEstimator(cfg)
    if path == "block":
        est.update_block(t, x)
    else:                  # read every 150 samples: the stages one sample at a time
        for i, (ti, xi) in enumerate(zip(t.tolist(), x.tolist())):
            est.update(ti, xi)
            if i % 150 == 0:
                est.estimate()
    e = est.estimate()
    assert e.noise_floor == floor
    assert e.snr_dB == pytest.approx(snr_dB, abs=0.05)
    assert e.below_floor == (not above)
    assert e.frequency_valid == f_valid
    assert e.growth_rate_valid == above and e.amplitude_valid == above
    if above:
        ref = 1.0 if window_s and est.window.result is not None else math.sqrt(hr * hr - floor * floor) / hr
        assert e.amplitude == pytest.approx(ref, rel=1e-3)
        assert e.frequency_Hz == pytest.approx(97.0, abs=0.02)


@pytest.mark.parametrize("dc, rel, floor", [(1e6, 1e-12, 1e-6), (-2e3, 1e-9, 2e-6), (0.0, 1e-12, 1e-150)])
def test_a_constant_signal_has_the_relative_floor(dc, rel, floor):
    """A constant: the floor is relative_floor |x[0]| (at least 1e-150), nothing above it."""
    cfg = EstimatorConfig(sample_rate_Hz=1000.0, relative_floor=rel)
    est = OnlineVibrationEstimator(cfg)
    t = np.arange(800) / 1000.0
    est.update_block(t, np.full(800, dc))
    e = est.estimate()
    assert e.noise_floor == pytest.approx(floor, rel=1e-9)
    assert e.below_floor and not e.amplitude_valid and math.isnan(e.growth_rate_per_s)


def test_stored_samples_run_at_defer_max():
    """update() stores samples until DEFER_MAX are pending, then runs them (one short: all
    stored); a block shorter than DEFER_MAX is stored, one of DEFER_MAX runs at once; stored
    blocks run when DEFER_MAX are pending. Each read gives the floats of one block run at once."""
    dm = OnlineVibrationEstimator.DEFER_MAX
    assert dm == 4096 and OnlineVibrationEstimator.SMALL_BLOCK == 200
    cfg = EstimatorConfig(sample_rate_Hz=2000.0)
    t, x, _ = tone(2 * dm + 10, fs=2000.0, sigma=0.3, noise=1e-3)
    one = OnlineVibrationEstimator(cfg)
    for i in range(dm - 1):
        one.update(t[i], x[i])
    assert one._pending == dm - 1 and one.n_run == 0 and one.samples_seen == dm - 1
    one.update(t[dm - 1], x[dm - 1])
    assert one._pending == 0 and one.n_run == dm
    ref = OnlineVibrationEstimator(cfg)
    ref.update_block(t[:dm], x[:dm])                   # DEFER_MAX: runs at once
    assert ref._pending == 0 and ref.n_run == dm
    assert repr(one.estimate()) == repr(ref.estimate())
    blk = OnlineVibrationEstimator(cfg)
    blk.update_block(t[:dm - 1], x[:dm - 1])          # one short: stored
    assert blk._pending == dm - 1 and blk.n_run == 0
    blk.update(t[dm - 1], x[dm - 1])                  # the DEFER_MAX-th: all run
    assert blk._pending == 0 and blk.n_run == dm
    two = OnlineVibrationEstimator(cfg)
    two.update_block(t[:3000], x[:3000])
    two.update_block(t[3000:dm - 1], x[3000:dm - 1])
    assert two._pending == dm - 1
    two.update_block(t[dm - 1:dm + 5], x[dm - 1:dm + 5])   # stored, then DEFER_MAX pending: run
    assert two._pending == 0 and two.n_run == dm + 5
    three = OnlineVibrationEstimator(cfg)                # blocks adding up to DEFER_MAX exactly
    assert three.update_block(t[:3000], x[:3000]) is None
    three.update_block(t[3000:dm], x[3000:dm])
    assert three._pending == 0 and three.n_run == dm
    for i in range(150):                               # a few stored: run one at a time
        two.update(t[dm + 5 + i], x[dm + 5 + i])
    ref.update_block(t[dm:dm + 155], x[dm:dm + 155])
    assert repr(two.estimate()) == repr(ref.estimate())
    assert two.estimate().valid


@pytest.mark.parametrize("path", ["update", "block", "trace"])
@pytest.mark.parametrize("step_periods, kept", [(1.4, True), (1.5, True), (1.6, False), (2.0, False)])
def test_a_step_over_one_and_a_half_periods_breaks_the_window(path, step_periods, kept):
    """A step of more than 1.5 sample periods (samples missing) empties the window and drops
    its fit (as a sample below the floor); a jittered step of 1.4 periods does not, nor one of
    exactly 1.5 (fs = 1024 Hz, dyadic stamps: the step is 1.5 periods exactly)."""
    fs = 1024.0
    cfg = EstimatorConfig(sample_rate_Hz=fs)
    t, x, _ = tone(int(2.2 * fs), fs=fs, noise=1e-3)
    t = t.copy()
    k = 2048
    t[k:] += (step_periods - 1) / fs
    est = OnlineVibrationEstimator(cfg)
    est.update_block(t[:k], x[:k])
    est.estimate()
    assert est.window.result is not None
    if path == "update":
        est.update(t[k], x[k])
    else:
        est.update_block(t[k:k + 1], x[k:k + 1], trace=path == "trace")
    est.estimate()
    assert (est.window.result is not None) == kept
    if not kept:
        assert est.window.fill == 0


def test_a_long_gap_restarts_the_run():
    """A step longer than max_gap_s: a new run from that sample (resets 1, time since start
    0, no envelope yet: the floor NaN, no sample rate), then the same estimates as a fresh
    estimator fed the samples after the gap."""
    t, x, _ = tone(3000, sigma=0.5)
    t = t.copy()
    t[1500:] += 0.5
    est = OnlineVibrationEstimator(dyadic())
    est.update_block(t[:1501], x[:1501])
    e = est.estimate()
    assert e.resets == 1 and e.time_since_start_s == 0.0 and e.last_time == t[1500]
    assert math.isnan(e.noise_floor) and math.isnan(e.mean_sample_rate_Hz)
    est.update_block(t[1501:], x[1501:])
    fresh = OnlineVibrationEstimator(dyadic())
    fresh.update_block(t[1500:], x[1500:])
    a, b = est.estimate(), fresh.estimate()
    for name in ("amplitude", "frequency_Hz", "growth_rate_per_s", "noise_floor", "snr_dB",
                 "amplitude_se", "time_since_start_s", "mean_sample_rate_Hz"):
        assert getattr(a, name) == getattr(b, name), name
    assert a.valid and a.mean_sample_rate_Hz == FS


def test_reset_forgets_the_signal_keeps_the_counters():
    t, x, _ = tone(1500)
    est = OnlineVibrationEstimator(dyadic())
    est.update_block(t[:1000], x[:1000])
    est.reset()
    e = est.estimate()
    assert e.samples_seen == 1000 and math.isnan(e.amplitude) and math.isnan(e.time_since_start_s)
    assert math.isnan(e.last_time) and math.isnan(e.noise_floor)
    est.update_block(t[1000:], x[1000:])
    fresh = OnlineVibrationEstimator(dyadic())
    fresh.update_block(t[1000:], x[1000:])
    assert est.estimate().amplitude == fresh.estimate().amplitude
    assert est.estimate().time_since_start_s == t[-1] - t[1000]


def test_the_stages_get_the_configs_parameters():
    """The constructor's wiring, against the docstrings: the crossing detector's hysteresis,
    period limits, time constant and staleness 3/f_hp; the envelope's and the regression's
    forgetting e^(-h/tau); the SNR thresholds 10^(dB/10) (frequency_snr_dB at least the
    margin); the delays 4, 6 tau_A and 2 tau_s; the clip of sigma 0.4/tau_A."""
    cfg = EstimatorConfig(sample_rate_Hz=2000.0, freq_min_Hz=30.0, freq_max_Hz=250.0,
                          hysteresis=0.25, frequency_tau_s=0.3, envelope_tau_s=0.04,
                          growth_tau_s=0.6, snr_margin_dB=8.0, frequency_snr_dB=5.0)
    est = OnlineVibrationEstimator(cfg)
    fr = est.frequency
    assert (fr.kappa, fr.p_min, fr.p_max, fr.tau_s) == (0.25, 0.5 / 250.0, 2.0 / 30.0, 0.3)
    assert fr.stale_s == pytest.approx(3.0 / 15.0, rel=1e-15)
    assert est.envelope.lam == pytest.approx(math.exp(-1 / (2000.0 * 0.04)), rel=1e-15)
    assert est.regression.lam == pytest.approx(math.exp(-1 / (2000.0 * 0.6)), rel=1e-15)
    assert est.noise.tau_s == cfg.noise_tau_s
    assert est.snr_min == pytest.approx(10 ** 0.8) and est.snr_min_f == pytest.approx(10 ** 0.8)
    est2 = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=2000.0))
    assert est2.snr_min == pytest.approx(10 ** 0.6) and est2.snr_min_f == pytest.approx(10 ** 1.2)
    assert (est.t_env_warm - est.t_bp, est.reg_delay, est.corr_delay, est.growth_delay) == \
        pytest.approx((0.16, 0.24, 0.16, 1.2), rel=1e-14)
    assert est.t_env == est.t_bp == pytest.approx(settle_s(cfg), rel=1e-12)
    assert est.sigma_clip == pytest.approx(10.0, rel=1e-15)
    w = est.window
    assert (w.decimation, w.n, w.hop) == (int(2000 // (4 * cfg.lowpass_hz_eff)) or 1, 3000, 400)
    assert w.f_band == (30.0, 250.0)
    assert w.noise_scale == pytest.approx(0.5 * 2000.0 / est.noise.bandwidth_bp_Hz, rel=1e-15)
    assert est.override2 == 0.0
    assert OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=2000.0, amplitude_floor=0.3)).override2 \
        == pytest.approx(0.09, rel=1e-15)


@pytest.mark.parametrize("sigma, f_ok", [(3.0, True), (25.0, True), (-25.0, True), (3.0, False)])
def test_the_amplitude_correction_divides_out_both_gains(sigma, f_ok):
    """A = sqrt(A_y^2 / H_A(e^(2 s h))) / |H_BP(e^((s + j 2 pi f) h))|, s = sigma clipped to
    +-0.4/tau_A, |H_BP| from the transfer function (1 where f is not valid); sigma not used:
    s = 0. The scalar and the array form alike."""
    cfg = dyadic()
    est = OnlineVibrationEstimator(cfg)
    clip = 0.4 / TAU_A
    for use in (True, False):
        s = min(max(sigma, -clip), clip) if use else 0.0
        lam = math.exp(-1 / (FS * TAU_A))
        h_a = ((1 - lam) / (1 - lam * math.exp(-2 * s / FS))) ** 2
        g = gain_tf(cfg, 97.0, s) if f_ok else 1.0
        ref = math.sqrt(0.8 / h_a) / g
        assert est._correct_scalar(0.8, sigma, use, 97.0, f_ok) == pytest.approx(ref, rel=1e-12)
        arr = est._correct(np.array([0.8, -0.1]), np.array([sigma, sigma]), np.array([use, use]),
                           np.array([97.0, 97.0]), np.array([f_ok, f_ok]))
        assert arr[0] == pytest.approx(ref, rel=1e-12) and arr[1] == 0.0


def test_snr_db_of_the_trace():
    ay2 = np.array([1.0, 0.0, -1.0, np.nan, 10.0])
    f2 = np.array([0.1, 1.0, 1.0, 1.0, 10.0])
    out = OnlineVibrationEstimator._snr_dB(ay2, f2)
    assert out[0] == pytest.approx(10.0, rel=1e-14) and out[1] == out[2] == -math.inf
    assert math.isnan(out[3]) and out[4] == 0.0


def test_the_trace_where_the_window_fit_is_in_effect():
    """A trace through the window fit's stretches (a 0.3 s window, a hop of 50 ms, tau_A =
    20 ms: fits from 0.45 s): one sample missing at 0.56 s (a step of 2 periods) clears the
    fit, which returns 0.35 s later; a fixed floor of 0.05 and a 0.2 s drop of the tone to
    0.02 (crossings committed below the floor: they clear the period average) clear it again
    until 0.3 s after the tone is back. Cut into blocks at random, at a hop and at the
    missing sample, and in one block: every sample's row equals estimate() after that
    sample in the sample path (estimates to 1e-12, standard errors to 1e-9; flags
    identical), and where the fit is in effect the amplitude, growth rate and frequency are
    the tone's within 4.4e-3, 0.03 1/s and 1e-3 Hz (twice the measured 2.2e-3, 0.015, 5e-4:
    noise 1e-3 of the amplitude); the frequency valid again only 2 tau_f after the tone is
    back above the floor."""
    fs = 1000.0
    cfg = EstimatorConfig(sample_rate_Hz=fs, amplitude_floor=0.05, window_s=0.3,
                          window_hop_s=0.05, envelope_tau_s=0.02)
    t, x, env = tone(2000, fs=fs, f=83.0, noise=1e-3, dc=0.0)
    x = x.copy()
    x[1100:1300] *= 0.02
    keep = np.ones(t.size, bool)
    keep[560] = False
    t, x = t[keep], x[keep]
    n = t.size
    one = OnlineVibrationEstimator(cfg)
    rows, win = [], []
    for ti, xi in zip(t.tolist(), x.tolist()):
        one.update(ti, xi)
        rows.append(one.estimate())
        win.append(one.window.result is not None)
    win = np.array(win)
    # in effect before the missing sample, gone at it, back; gone through the drop; back
    assert win[460:560].all() and not win[560:900].any() and win[910:1100].all()
    assert not win[1110:1600].any() and win[1610:].all() and not win[:450].any()
    below = np.array([r.below_floor for r in rows])
    fv = np.array([r.frequency_valid for r in rows])
    up = int(np.flatnonzero(below)[-1]) + 1            # back above the floor
    assert below[1230:1300].all() and not fv[1230:up + int(2 * cfg.frequency_tau_s * fs) - 10].any()
    rng = np.random.default_rng(9)
    cuts = np.unique(np.r_[rng.choice(np.arange(1, n), 12, replace=False), 556, 560])
    est = OnlineVibrationEstimator(cfg)
    parts = [est.update_block(a, b, trace=True) for a, b in zip(np.split(t, cuts), np.split(x, cuts))]
    # and in one block: the fit's stretches before the drop and at the end in one trace
    for tr in (parts[0].concatenate(parts), OnlineVibrationEstimator(cfg).update_block(t, x, trace=True)):
        _assert_rows(tr, rows)
    assert np.abs(tr.amplitude[win] - 1.0).max() < 4.4e-3
    assert np.abs(tr.growth_rate_per_s[win]).max() < 0.03
    assert np.abs(tr.frequency_Hz[win] - 83.0).max() < 1e-3


def _assert_rows(tr, rows):
    """The trace against estimate() after each sample: the estimates to 1e-12, the floor,
    SNR and standard errors to 1e-9 (as test_online_paths.py's; the growth rate's where it
    is valid: from the regression's second point, a slope of two points 1 ms apart, its se
    ~190 1/s, rounds 2e-8 apart in the two paths), flags identical."""
    for name, tol in (("amplitude", 1e-12), ("frequency_Hz", 1e-12), ("growth_rate_per_s", 1e-12),
                      ("amplitude_se", 1e-9), ("frequency_se_Hz", 1e-9),
                      ("growth_rate_se_per_s", 1e-9), ("noise_floor", 1e-9), ("snr_dB", 1e-9)):
        got = np.array([getattr(r, name) for r in rows])
        ref = getattr(tr, name)
        assert np.array_equal(np.isnan(got), np.isnan(ref)), name
        m = np.isfinite(ref) & (tr.growth_rate_valid if name == "growth_rate_se_per_s" else True)
        assert np.all(np.abs(got[m] - ref[m]) <= tol * np.maximum(np.abs(ref[m]), 1.0)), name
    for name in ("amplitude_valid", "frequency_valid", "growth_rate_valid", "below_floor"):
        assert np.array_equal([getattr(r, name) for r in rows], getattr(tr, name)), name


def test_samples_of_update_before_a_short_block_keep_their_order():
    """update()'s stored samples, then a short (stored) block, then update() again: the
    floats of one block of them all."""
    cfg = dyadic()
    t, x, _ = tone(1500, sigma=0.4)
    a = OnlineVibrationEstimator(cfg)
    for i in range(250):
        a.update(t[i], x[i])
    a.update_block(t[250:900], x[250:900])
    for i in range(900, 1000):
        a.update(t[i], x[i])
    a.update_block(t[1000:], x[1000:])
    assert a._pending == 1500
    b = OnlineVibrationEstimator(cfg)
    b.update_block(t, x)
    assert repr(a.estimate()) == repr(b.estimate())


def test_the_amplitude_se_is_uncertaintys_at_the_floors_age():
    """The amplitude's standard error is :mod:`.uncertainty`'s for the reported amplitude,
    A_y^2 and F^2 at the floor's age t - t0 - T_bp (its forgetting starts with the envelope),
    with the growth correction's share added once sigma corrects the amplitude (clipped to
    0.4/tau_A); in the trace and in estimate()."""
    cfg = dyadic(window_s=0.0)
    t, x, _ = tone(1200, sigma=2.0)
    est = OnlineVibrationEstimator(cfg)
    tr = est.update_block(t, x, trace=True)
    f2 = tr.noise_floor ** 2
    ay2 = f2 * 10 ** (tr.snr_dB / 10)
    age = t - t[0] - settle_s(cfg)
    se = est.errors.amplitude(tr.amplitude, ay2, f2, age)
    i_env = math.ceil(settle_s(cfg) * FS)
    i_corr = i_env + int(10 * TAU_A * FS)
    m = slice(i_env, i_corr)
    np.testing.assert_allclose(tr.amplitude_se[m], se[m], rtol=1e-9)
    m = slice(i_corr, None)
    with_g = est.errors.amplitude_with_growth(se[m], tr.amplitude[m], tr.growth_rate_per_s[m],
                                              tr.growth_rate_se_per_s[m])
    np.testing.assert_allclose(tr.amplitude_se[m], with_g, rtol=1e-9)
    assert (tr.amplitude_se[m] > se[m]).all()
    # the growth share with sigma beyond the clip: that of sigma at the clip
    clip = 0.4 / TAU_A
    args = (np.array([1.0]), np.array([1.0]), np.array([1e-4]), np.array([1.0]), np.array([97.0]),
            np.array([0.0]), np.array([1.0]))
    for sg in (25.0, -25.0):
        got = est._errors(args[0], args[1], args[2], args[3], args[4], args[5], args[6],
                          np.array([sg]), np.array([1.0]), np.array([True]))
        se0 = est.errors.amplitude(args[0], args[1], args[2], args[3] - est.t_env)
        se_g = est.errors.growth(args[1], args[2], np.array([sg]), np.array([1.0]))
        ref = est.errors.amplitude_with_growth(se0, args[0], np.array([math.copysign(clip, sg)]), se_g)
        assert got[0] == pytest.approx(ref, rel=1e-12)


def test_blocks_of_different_lengths_are_refused():
    est = OnlineVibrationEstimator(dyadic())
    with pytest.raises(ValueError, match=r"^t and values differ in length: 3 vs 2$"):
        est.update_block(np.arange(3.0), np.zeros(2))


@pytest.mark.parametrize("path", ["update", "block"])
def test_the_estimate_reports_the_inputs_counters(path):
    """Two non-finite values, one stamp backwards, a hole of three samples: estimate() gives
    the counts (nonfinite 2, out of order 1, missing the hole's 3 and the backward sample's 1
    step; seen 94: the 97 delivered but the 3 skipped), as accounting holds
    them; two samples give the mean rate 1/step, one sample none."""
    t = np.arange(100) / FS
    x = np.sin(2 * math.pi * 97.0 * t)
    x[10], x[20] = np.nan, np.inf
    t[30] = t[29] - 1e-3
    t, x = np.r_[t[:50], t[53:]], np.r_[x[:50], x[53:]]
    est = OnlineVibrationEstimator(dyadic())
    if path == "update":
        for ti, xi in zip(t.tolist(), x.tolist()):
            est.update(ti, xi)
    else:
        est.update_block(t, x)
    e = est.estimate()
    assert (e.samples_seen, e.samples_nonfinite, e.samples_out_of_order, e.samples_missing,
            e.resets) == (94, 2, 1, 4, 0)
    assert (e.samples_nonfinite, e.samples_out_of_order, e.samples_missing) == (
        est.samples_nonfinite, est.samples_out_of_order, est.samples_missing)
    two = OnlineVibrationEstimator(dyadic())
    two.update(0.0, 1.0)
    assert math.isnan(two.estimate().mean_sample_rate_Hz)
    two.update(1.0 / FS, 2.0)
    assert two.estimate().mean_sample_rate_Hz == FS


def test_a_short_rise_above_the_floor_inside_a_block():
    """Above a fixed floor, below, a burst above shorter than the regression's delay (6
    tau_A), below, above again, all in one block: the regression runs in the first and the
    last stretch only, as in the sample path read every 150
    samples; the growth rate of the steady tone valid at the end, the same floats."""
    fs = 1024.0
    cfg = EstimatorConfig(sample_rate_Hz=fs, amplitude_floor=0.05, envelope_tau_s=0.02,
                          growth_tau_s=0.25, window_s=0.0)
    n = 2048
    t, x, _ = tone(n, fs=fs, noise=1e-3, dc=0.0)
    g = np.full(n, 0.02)
    g[:512], g[922:973], g[1331:] = 1.0, 0.2, 1.0      # the burst: 50 ms at 12 dB
    x = x * g
    one = OnlineVibrationEstimator(cfg)
    started = []
    for i, (ti, xi) in enumerate(zip(t.tolist(), x.tolist())):
        one.update(ti, xi)
        if i % 150 == 0 or 900 <= i < 1100:
            e = one.estimate()
            started.append((i, one.regression.started, e.below_floor))
    assert any(s for i, s, _ in started if i < 642) and not any(s for i, s, _ in started if 650 <= i < 1400)
    assert any(not b for i, _, b in started if 950 <= i < 1010)      # the burst is above
    blk = OnlineVibrationEstimator(cfg)
    blk.update_block(t, x)
    a, b = blk.estimate(), one.estimate()
    assert a.growth_rate_valid and b.growth_rate_valid and abs(b.growth_rate_per_s) < 0.05
    assert repr(a) == repr(b)
