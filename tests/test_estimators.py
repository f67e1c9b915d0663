"""Tests of nip_twin.estimators as a whole (the online estimator end to end) on synthetic
signals with known amplitude, frequency, growth rate and noise, on the twin's own output, and
on bad input (each stage on its own, and the sample vs block paths: tests/estimators/). Every
accuracy assertion is a worst case over *all* samples at which the estimate is flagged valid
(not just the final value), and every test first checks that the estimate did become valid
(so it cannot pass vacuously).

Stated accuracy (default EstimatorConfig, 3 s records, DC offset 50 x amplitude):
  noise-free, fs 1 and 10 kHz, f 40/80/200 Hz, sigma -1/0/+1 1/s, amplitude 1e-9 and 1e4:
      amplitude within 1 %, frequency within 0.1 Hz, growth rate within 0.05 1/s;
  white noise, SNR >= 20 dB throughout the record:
      amplitude within 4 %, frequency within 0.4 Hz, growth rate within 0.05 1/s;
  the twin's own output (480/490 m/min, 10 and 1 kHz): growth rate within 0.01 1/s of
      Re(lambda), frequency within 0.05 Hz of Im(lambda)/2pi, amplitude within 1 % of the
      Hilbert envelope.
Bad samples, gaps, floors, resets are tested here; that the block and sample paths agree to
1e-12 relative in tests/estimators/test_online_paths.py.
"""

import math

import numpy as np
import pytest
from scipy.signal import hilbert

from nip_twin.analysis.roots import rightmost_roots
from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator, VibrationEstimate
from nip_twin.integrator import simulate
from nip_twin.model import first_order_system
from nip_twin.params import NipParameters


def make_signal(fs, f, sigma, amp, duration=3.0, dc=0.0, snr_db=None, seed=0, t0=100.0,
                phase=0.3):
    """x = amp e^(sigma t') sin(2 pi f t' + phase) + dc (+ white noise with SNR >= snr_db
    relative to the smallest true amplitude of the record). Independent of the module's own
    generator on purpose."""
    n = int(round(duration * fs))
    tp = np.arange(n) / fs
    env = amp * np.exp(sigma * tp)
    x = env * np.sin(2 * np.pi * f * tp + phase) + dc
    if snr_db is not None:
        std = env.min() * math.sqrt(0.5 / 10 ** (snr_db / 10))
        x = x + std * np.random.default_rng(seed).standard_normal(n)
    return t0 + tp, x, env


def run(fs, t, x, **cfg):
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs, **cfg))
    return est, est.update_block(t, x, trace=True)


def worst_errors(tr, env, f, sigma):
    for ok in (tr.amplitude_valid, tr.frequency_valid, tr.growth_rate_valid):
        assert ok.any(), "estimate never became valid"
        # once valid, stays valid on a clean continuous record
        first = np.argmax(ok)
        assert ok[first:].all()
    ea = np.max(np.abs(tr.amplitude / env - 1)[tr.amplitude_valid])
    ef = np.max(np.abs(tr.frequency_Hz - f)[tr.frequency_valid])
    eg = np.max(np.abs(tr.growth_rate_per_s - sigma)[tr.growth_rate_valid])
    return ea, ef, eg


# ------------------------------------------------------------------------ accuracy
def test_pure_sinusoid_80Hz_1kHz():
    """80 Hz, 1 kHz, constant amplitude 2.5: amplitude 1 %, frequency 0.1 Hz, sigma 0.05."""
    t, x, env = make_signal(1000.0, 80.0, 0.0, 2.5)
    est, tr = run(1000.0, t, x)
    ea, ef, eg = worst_errors(tr, env, 80.0, 0.0)
    assert ea < 0.01
    assert ef < 0.1
    assert eg < 0.05
    e = est.estimate()
    assert isinstance(e, VibrationEstimate) and e.valid and not e.below_floor
    assert abs(e.amplitude / 2.5 - 1) < 0.01
    # validity times as documented: amplitude with the growth rate, T_bp+6tau_A+2tau_s;
    # each of the (up to 3) chained thresholds rounds up to the next sample: < 3 samples late
    el = tr.t - t[0]
    t_growth = est.t_bp + 6 * 0.05 + 2 * 0.5
    t_amp = t_growth
    assert t_amp <= el[tr.amplitude_valid][0] < t_amp + 3e-3
    assert t_growth <= el[tr.growth_rate_valid][0] < t_growth + 3e-3
    assert el[tr.frequency_valid][0] < 0.7


@pytest.mark.parametrize("amp", [1e-9, 1e4])
@pytest.mark.parametrize("sigma", [-1.0, 0.0, 1.0])
@pytest.mark.parametrize("f", [40.0, 80.0, 200.0])
@pytest.mark.parametrize("fs", [1000.0, 10000.0])
def test_accuracy_noise_free(fs, f, sigma, amp):
    """Noise-free grid with DC offset 50 x amp: amplitude 1 %, frequency 0.1 Hz, sigma 0.05."""
    t, x, env = make_signal(fs, f, sigma, amp, dc=50 * amp)
    _, tr = run(fs, t, x)
    ea, ef, eg = worst_errors(tr, env, f, sigma)
    assert ea < 0.01, ea
    assert ef < 0.1, ef
    assert eg < 0.05, eg


@pytest.mark.parametrize("sigma", [-1.0, 0.0, 1.0])
@pytest.mark.parametrize("f", [40.0, 80.0, 200.0])
@pytest.mark.parametrize("fs", [1000.0, 10000.0])
def test_accuracy_snr_20dB(fs, f, sigma):
    """White noise, SNR >= 20 dB: amplitude 4 %, frequency 0.4 Hz, sigma 0.05 1/s."""
    t, x, env = make_signal(fs, f, sigma, 3.0e-6, dc=1e-4, snr_db=20.0, seed=int(f + fs))
    _, tr = run(fs, t, x)
    ea, ef, eg = worst_errors(tr, env, f, sigma)
    assert ea < 0.04, ea
    assert ef < 0.4, ef
    assert eg < 0.05, eg


def test_hysteresis_rejects_noise_crossings_10dB():
    """SNR 10 dB at 1 kHz, 80 Hz: with the default hysteresis (0.3 x envelope) the frequency
    stays within 1 Hz; without hysteresis noise-induced crossings bias it by more than 1 Hz
    (the control shows the test can fail)."""
    t, x, env = make_signal(1000.0, 80.0, 0.0, 1.0, snr_db=10.0, seed=11)
    _, tr = run(1000.0, t, x)
    _, tr0 = run(1000.0, t, x, hysteresis=0.0)
    assert tr.frequency_valid.any() and tr0.frequency_valid.any()
    assert np.max(np.abs(tr.frequency_Hz - 80.0)[tr.frequency_valid]) < 1.0
    assert np.max(np.abs(tr0.frequency_Hz - 80.0)[tr0.frequency_valid]) > 1.0


def test_large_static_force_offset():
    """Contact force: 60 kN static + 150 N at 80 Hz growing at 0.5 1/s: amplitude 1 %."""
    t, x, env = make_signal(1000.0, 80.0, 0.5, 150.0, dc=60e3)
    _, tr = run(1000.0, t, x)
    ea, ef, eg = worst_errors(tr, env, 80.0, 0.5)
    assert ea < 0.01 and ef < 0.1 and eg < 0.05


def test_growth_correction_matters():
    """Without the exponential-growth correction the RMS envelope of sigma = +1 lags by a
    factor ~1/(1 + 2 sigma tau_A) = 0.91; the corrected amplitude is within 1 %. Checks the
    correction is what makes the 1 % (the raw value is recomputed from the filter state)."""
    t, x, env = make_signal(1000.0, 80.0, 1.0, 1.0)
    est, _ = run(1000.0, t, x)
    raw = math.sqrt(2 * est.envelope.m / est.envelope.g)
    assert abs(raw / env[-1] - 1) > 0.05
    assert abs(est.estimate().amplitude / env[-1] - 1) < 0.01


def test_scale_free():
    """Amplitudes 1e-9 and 1e4 (DC scaled alike): amplitude scales exactly, frequency and
    growth rate identical, to 1e-9 relative."""
    res = []
    for amp in (1e-9, 1e4):
        t, x, env = make_signal(10000.0, 80.0, 1.0, amp, dc=20 * amp, snr_db=30, seed=3)
        est, _ = run(10000.0, t, x)
        res.append(est.estimate())
    a, b = res
    assert a.valid and b.valid
    assert b.amplitude / a.amplitude == pytest.approx(1e13, rel=1e-9)
    assert b.frequency_Hz == pytest.approx(a.frequency_Hz, rel=1e-9)
    assert b.growth_rate_per_s == pytest.approx(a.growth_rate_per_s, rel=1e-9)


def test_frequency_step_is_tracked():
    """A jump 80 -> 100 Hz (continuous phase) at t = 2 s: the period average relaxes with
    tau_f = 0.2 s, so 2 tau_f after the step f = 100 - 20 e^-2 = 97.3 Hz (+-0.7 Hz, the
    update is per crossing) and after 6 tau_f it is within 0.1 Hz (20 e^-6 = 0.05 Hz)."""
    fs = 1000.0
    tp = np.arange(int(4 * fs)) / fs
    freq = np.where(tp < 2.0, 80.0, 100.0)
    phase = 2 * np.pi * np.cumsum(freq) / fs
    est, tr = run(fs, tp, np.sin(phase))
    before = tr.frequency_valid & (tp > 1.0) & (tp < 2.0)
    after = tr.frequency_valid & (tp > 2.0 + 6 * 0.2)
    assert before.any() and after.any()
    assert np.max(np.abs(tr.frequency_Hz[before] - 80.0)) < 0.1
    assert tr.frequency_Hz[int(2.4 * fs)] == pytest.approx(100 - 20 * math.exp(-2), abs=0.7)
    assert np.max(np.abs(tr.frequency_Hz[after] - 100.0)) < 0.1


def test_jittered_timestamps():
    """Timestamps with +-5 % uniform jitter of the 1 kHz period (signal evaluated at the true
    times): frequency within 0.1 Hz, amplitude within 2 %, growth within 0.05 1/s."""
    fs = 1000.0
    rng = np.random.default_rng(7)
    tp = np.arange(3000) / fs + rng.uniform(-0.05, 0.05, 3000) / fs
    env = 1e-6 * np.exp(0.5 * tp)
    x = env * np.sin(2 * np.pi * 80.0 * tp)
    _, tr = run(fs, tp + 5.0, x)
    ea, ef, eg = worst_errors(tr, env, 80.0, 0.5)
    assert ea < 0.02 and ef < 0.1 and eg < 0.05


@pytest.mark.parametrize("record_every", [1, 10])  # 10 kHz and 1 kHz
@pytest.mark.parametrize("speed_mpm", [480.0, 490.0])  # unstable / stable (default params)
def test_on_simulator_output(speed_mpm, record_every):
    """The twin's own output, y = x1 - x2 after a 1e-10 m kick (linear regime), 6 s: from
    t = 3 s the growth rate is within 0.01 1/s of Re(lambda) of the rightmost root and the
    frequency within 0.05 Hz of Im(lambda)/2pi; at t = 5 s the amplitude is within 1 % of the
    Hilbert envelope of the record (scipy.signal.hilbert, offline, away from the edges)."""
    p = NipParameters.default().with_values(speed_mpm=speed_mpm)
    A0, A1 = first_order_system(p)
    lam = rightmost_roots(A0, A1, p.delay_s, count=1)[0].value
    s = simulate(p, 6.0, kick_m=1e-10, record_every=record_every, include_initial=False)
    y = s.x1 - s.x2
    fs = round(1.0 / float(np.median(np.diff(s.t))))
    _, tr = run(float(fs), s.t, y)
    late = s.t > 3.0
    assert tr.growth_rate_valid[late].all() and tr.frequency_valid[late].all()
    assert np.max(np.abs(tr.growth_rate_per_s[late] - lam.real)) < 0.01
    assert np.max(np.abs(tr.frequency_Hz[late] - lam.imag / (2 * np.pi))) < 0.05
    seg = s.t >= 4.0
    env = np.abs(hilbert(y[seg]))
    i, j = np.searchsorted(s.t[seg], 5.0), np.searchsorted(s.t, 5.0)
    assert tr.amplitude_valid[j]
    assert abs(tr.amplitude[j] / env[i] - 1) < 0.01


@pytest.mark.parametrize("fs", [1000.0, 10000.0])
def test_epoch_timestamps(fs):
    """Wall-clock (epoch) timestamps ~1.7e9 s, quantised by float64 to 0.24 us: still
    amplitude 1 %, frequency 0.1 Hz, growth rate 0.05 1/s (80 Hz, sigma = +1)."""
    t, x, env = make_signal(fs, 80.0, 1.0, 1e-9, t0=1.7e9)
    _, tr = run(fs, t, x)
    ea, ef, eg = worst_errors(tr, env, 80.0, 1.0)
    assert ea < 0.01 and ef < 0.1 and eg < 0.05


# ------------------------------------------------------------------------ bad input
def test_nonfinite_samples_skipped_and_counted():
    """NaN/inf values or timestamps are skipped: the result equals that of the clean record
    with those samples removed, and they are counted."""
    t, x, env = make_signal(1000.0, 80.0, 0.0, 1.0, duration=2.0)
    bad_x = np.array([50, 51, 400, 1999])
    bad_t = np.array([10, 800])
    x2, t2 = x.copy(), t.copy()
    x2[bad_x] = [np.nan, np.inf, -np.inf, -1e200]  # 1e200: its square would overflow
    t2[bad_t] = [np.inf, np.nan]
    keep = np.ones(t.size, bool)
    keep[bad_x] = keep[bad_t] = False
    est_clean, _ = run(1000.0, t[keep], x[keep])
    est, _ = run(1000.0, t2, x2)
    e, c = est.estimate(), est_clean.estimate()
    assert e.samples_nonfinite == 6
    assert e.samples_seen == keep.sum() == c.samples_seen
    assert e.amplitude == c.amplitude and e.frequency_Hz == c.frequency_Hz
    assert e.growth_rate_per_s == c.growth_rate_per_s
    assert e.valid and abs(e.amplitude - 1.0) < 0.01


def test_out_of_order_and_duplicates_skipped_and_counted():
    """Duplicate and backward timestamps are skipped and counted, in both paths."""
    fs = 1000.0
    t, x, _ = make_signal(fs, 80.0, 0.0, 1.0, duration=1.0)
    t_ins = np.concatenate([t[:500], [t[499], t[200], t[499] - 1e-9], t[500:]])
    x_ins = np.concatenate([x[:500], [5.0, -5.0, 7.0], x[500:]])
    est, _ = run(fs, t_ins, x_ins)
    one = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    for ti, xi in zip(t_ins, x_ins):
        one.update(ti, xi)
    clean, _ = run(fs, t, x)
    for e in (est.estimate(), one.estimate()):
        assert e.samples_out_of_order == 3
        assert e.samples_seen == t.size
        assert e.amplitude == pytest.approx(clean.estimate().amplitude, rel=1e-12)


def test_gap_restarts_and_revalidates():
    """A step longer than max_gap_s restarts: all flags false right after, a reset is
    counted, and estimates are valid and accurate again after the warm-up."""
    fs = 1000.0
    t, x, env = make_signal(fs, 80.0, 0.0, 1.0, duration=5.0)
    t = t.copy()
    t[2500:] += 0.2  # 0.2 s gap > default 10 ms
    est, tr = run(fs, t, x)
    assert est.estimate().resets == 1 and est.estimate().samples_missing == 200  # a restart; 0.2 s lost
    assert tr.amplitude_valid[2499] and tr.frequency_valid[2499] and tr.growth_rate_valid[2499]
    assert not (tr.amplitude_valid[2500] or tr.frequency_valid[2500]
                or tr.growth_rate_valid[2500])
    assert not np.isfinite(tr.amplitude[2500])  # envelope not started yet
    e = est.estimate()
    assert e.valid and abs(e.amplitude - 1) < 0.01 and abs(e.frequency_Hz - 80) < 0.1
    assert e.time_since_start_s == pytest.approx(2.499, abs=1e-9)
    # a short gap (5 ms < max_gap_s) is bridged: no reset
    t2 = make_signal(fs, 80.0, 0.0, 1.0, duration=2.0)[0].copy()
    t2[1000:] += 0.005
    est2, _ = run(fs, t2, x[:2000])
    assert est2.estimate().resets == 0 and est2.estimate().samples_missing == 5
    # configurable
    est3, _ = run(fs, t2, x[:2000], max_gap_s=0.004)
    assert est3.estimate().resets == 1 and est3.estimate().samples_missing == 5   # lost either way


@pytest.mark.parametrize("path", ["sample", "block", "blocks"])
def test_dropped_samples_are_counted_exactly(path):
    """Samples lost in transport (isolated and in runs of up to 8, inside max_gap_s) are
    bridged and counted exactly in samples_missing, on the sample path, one block and random
    blocks, with ±5 % stamp jitter (which alone counts nothing); NaN values received beside
    the holes are skipped as non-finite, not missing; a 20-sample hole is a restart
    instead, and its 20 samples are counted missing too (a transport loss whatever its length)."""
    fs = 1000.0
    t, x, _ = make_signal(fs, 80.0, 0.0, 1.0, duration=4.0)
    rng = np.random.default_rng(11)
    t = t + rng.uniform(-0.05, 0.05, t.size) / fs
    keep = np.ones(t.size, bool)
    dropped, nan_at = 0, []
    for start in rng.choice(np.arange(10, 2900, 30), size=40, replace=False):
        run_len = int(rng.integers(1, 9))   # a step of <= 9.1 periods stays inside max_gap_s
        keep[start:start + run_len] = False
        dropped += run_len
        if run_len <= 7 and start % 60 == 10:   # a NaN received right after the hole
            nan_at.append(start + run_len)
    keep[3200:3220] = False          # > max_gap_s (10 samples): a restart
    x = x.copy()
    nan_at = np.array(nan_at)
    x[nan_at] = np.nan
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    tk, xk = t[keep], x[keep]
    if path == "sample":
        for ti, xi in zip(tk.tolist(), xk.tolist()):
            est.update(ti, xi)
    elif path == "block":
        est.update_block(tk, xk)
    else:
        cuts = np.sort(rng.choice(np.arange(1, tk.size), size=60, replace=False))
        for a, b in zip(np.split(tk, cuts), np.split(xk, cuts)):
            est.update_block(a, b)
    e = est.estimate()
    assert e.samples_nonfinite == nan_at.size > 10
    assert e.samples_missing == dropped + 20 and e.resets == 1
    assert e.samples_seen == int(keep.sum()) - nan_at.size
    jitter_only = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    jitter_only.update_block(t, x)
    assert jitter_only.estimate().samples_missing == 0


def test_frequency_goes_stale_when_signal_vanishes():
    """If crossings stop (signal becomes exactly zero), the frequency flag drops after
    3/f_hp = 0.3 s; the amplitude decays towards 0."""
    fs = 1000.0
    t, x, _ = make_signal(fs, 80.0, 0.0, 1.0, duration=3.0)
    x = x.copy()
    x[1500:] = 0.0
    _, tr = run(fs, t, x)
    assert tr.frequency_valid[1490]
    assert not tr.frequency_valid[-1]
    assert tr.amplitude[-1] < 1e-3


def test_empty_and_zero_input():
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=1000.0))
    e = est.estimate()
    assert not (e.amplitude_valid or e.frequency_valid or e.growth_rate_valid)
    assert math.isnan(e.amplitude) and math.isnan(e.last_time) and e.samples_seen == 0
    assert est.update_block([], [], trace=True).t.size == 0
    t = 1.0 + np.arange(3000) / 1000.0
    est.update_block(t, np.full(t.size, 42.0))
    e = est.estimate()
    # a constant is removed to the rounding level of the DC value (eps x 42 ~ 1e-14), below
    # the relative floor 1e-12 x 42: "no vibration above the noise" -- below_floor, and no
    # estimate valid (issue 14: valid only above the floor)
    assert not e.amplitude_valid and e.amplitude < 1e-12 * 42.0 and e.below_floor
    assert e.noise_floor == pytest.approx(1e-12 * 42.0) and e.snr_dB == -math.inf
    assert not e.frequency_valid
    assert not e.growth_rate_valid and math.isnan(e.growth_rate_per_s)
    z = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=1000.0))
    z.update_block(t, np.zeros(t.size))
    e = z.estimate()
    assert e.amplitude == 0.0 and not e.amplitude_valid and not e.growth_rate_valid and e.below_floor


@pytest.mark.parametrize("dc", [0.0, 60e3])
def test_onset_after_still_signal(dc):
    """1 s of a perfectly still signal (exact zero, or a constant 60 kN whose removal leaves a
    ~1e-11 N rounding residue), then 100 N at 80 Hz growing at sigma = +1 1/s (a kick of a
    nip at equilibrium). The envelope below the floor is 'no vibration', so the regression
    restarts after the onset: growth valid 6 tau_A + 2 tau_s = 1.3 s after it (not before)
    and then within 0.05 1/s; amplitude (valid with the growth rate) within 1 % and frequency
    within 0.1 Hz once valid."""
    fs = 1000.0
    tp = np.arange(int(4 * fs)) / fs
    on = tp >= 1.0
    env = np.where(on, 100.0 * np.exp(tp - 1.0), 0.0)
    x = dc + env * np.sin(2 * np.pi * 80.0 * (tp - 1.0))
    _, tr = run(fs, tp, x)
    on = tp > 1.0  # the sample at t = 1 s is still 0 (sin 0): "still" is right there
    assert not tr.growth_rate_valid[tp < 1.0 + 1.3].any()
    late = on & tr.growth_rate_valid
    assert late[tp > 1.0 + 1.3 + 3e-3].all()
    assert np.max(np.abs(tr.growth_rate_per_s[late] - 1.0)) < 0.05
    amp_ok = on & tr.amplitude_valid
    assert amp_ok[tp > 1.0 + 1.3 + 3e-3].all()                      # with the growth rate
    assert np.max(np.abs(tr.amplitude[amp_ok] / env[amp_ok] - 1)) < 0.01
    f_ok = on & tr.frequency_valid
    assert f_ok[tp > 2.0].all()
    assert np.max(np.abs(tr.frequency_Hz[f_ok] - 80.0)) < 0.1


def test_mean_sample_rate_reveals_misconfiguration():
    """Data at 10 kHz given to an estimator configured for 1 kHz: the reported mean sample
    rate is 10 kHz (1e-9 relative), so the node can flag the mismatch; resets restart it."""
    t, x, _ = make_signal(10000.0, 80.0, 0.0, 1.0, duration=0.5)
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=1000.0))
    assert math.isnan(est.estimate().mean_sample_rate_Hz)
    est.update_block(t, x)
    assert est.estimate().mean_sample_rate_Hz == pytest.approx(10000.0, rel=1e-9)
    est.update(t[-1] + 1.0, 0.0)  # gap -> restart: one sample, rate unknown
    assert math.isnan(est.estimate().mean_sample_rate_Hz)


def test_reset_forgets_signal_keeps_counters():
    """reset(): flags false, NaN estimates, counters kept, earlier timestamps accepted again;
    the same record afterwards gives the same estimates as a fresh estimator."""
    t, x, _ = make_signal(1000.0, 80.0, 0.0, 1.0, duration=2.0)
    est, _ = run(1000.0, t, x)
    est.update(np.nan, 1.0)
    before = est.estimate()
    est.reset()
    e = est.estimate()
    assert not (e.amplitude_valid or e.frequency_valid or e.growth_rate_valid)
    assert math.isnan(e.amplitude) and math.isnan(e.last_time)
    assert (e.samples_seen, e.samples_nonfinite) == (before.samples_seen, 1)
    est.update_block(t, x, trace=True)     # read alike: the window is fitted when read
    fresh, _ = run(1000.0, t, x)
    assert est.estimate().amplitude == fresh.estimate().amplitude
    assert est.estimate().samples_seen == 2 * t.size and est.estimate().samples_out_of_order == 0


def test_config_validation_names_field():
    with pytest.raises(ValueError, match="sample_rate_Hz"):
        EstimatorConfig(sample_rate_Hz=-1.0)
    with pytest.raises(ValueError, match="freq_min_Hz"):
        EstimatorConfig(sample_rate_Hz=500.0, freq_max_Hz=300.0)
    with pytest.raises(ValueError, match="envelope_tau_s"):
        EstimatorConfig(sample_rate_Hz=1000.0, envelope_tau_s=0.0)
    with pytest.raises(ValueError, match="length"):
        OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=1e3)).update_block([0.0], [])
