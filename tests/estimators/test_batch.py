"""Batch estimator of damped sinusoids (nip_twin.estimators.batch): accuracy against the
Cramér–Rao bound, interval coverage, detection against the noise, the simulator's own decay."""

import numpy as np
import pytest

from nip_twin.analysis.stability import rightmost
from nip_twin.estimators.batch import estimate_modes, matrix_pencil
from nip_twin.estimators.crb import model, rms_over_crb, synthetic_record
from nip_twin.integrator import simulate
from nip_twin.params import NipParameters


def _dominant(t, x):
    m = estimate_modes(t, x).dominant_mode
    return None if m is None else (m.amplitude, m.growth_rate_per_s, m.frequency_Hz)


def test_matrix_pencil_finds_exact_poles():
    n = np.arange(300)
    z_true = np.exp(np.array([-0.002 + 0.5j, -0.01 + 1.1j]))
    x = sum((a * z**n).real for a, z in zip((1.0, 0.4 - 0.2j), z_true))
    z = matrix_pencil(x, rank=4)
    for zt in z_true:
        assert np.min(np.abs(z - zt)) < 1e-9


# (fs [Hz], duration [s], modes (A, σ, f, φ), SNR [dB]); one mode dominates in each.
GRID = [
    (1000.0, 1.0, [(1.0, -2.0, 40.0, 0.3)], 20.0),
    (2500.0, 0.5, [(1.0, 0.0, 200.0, 1.0)], 10.0),
    (10000.0, 0.5, [(1.0, 0.5, 120.0, -0.5)], 40.0),
    (2500.0, 2.0, [(1.0, -1.0, 83.0, 0.3), (0.5, -2.0, 45.0, 1.0)], 20.0),
]


@pytest.mark.parametrize("fs, dur, modes, snr", GRID)
def test_rms_error_within_one_and_a_half_crb(fs, dur, modes, snr):
    r = rms_over_crb(_dominant, fs, dur, modes, snr, range(30))
    assert r["missed"] == 0
    for key in ("amplitude", "growth_rate_per_s", "frequency_Hz"):
        assert r[key] <= 1.5, (key, r)


def test_95_percent_intervals_hold_in_90_to_99_percent_of_200_seeds():
    truth = {"frequency_Hz": 80.0, "growth_rate_per_s": -1.0, "amplitude": 1.0, "phase_rad": 0.3}
    hits = dict.fromkeys(truth, 0)
    for seed in range(200):
        t, x, _ = synthetic_record(1000.0, 0.5, [(1.0, -1.0, 80.0, 0.3)], 20.0, seed)
        m = estimate_modes(t, x).dominant_mode
        for k, v in truth.items():
            lo, hi = m.interval(k, 0.95)
            hits[k] += lo <= v <= hi
    for k, n in hits.items():
        assert 180 <= n <= 198, (k, n)


@pytest.mark.parametrize("fs", [1000.0, 2500.0, 10000.0])
def test_pure_noise_gives_no_mode(fs):
    for seed in range(15):
        x = 3e-7 * np.random.default_rng(seed).standard_normal(int(fs))
        e = estimate_modes(np.arange(x.size) / fs, x + 1e-5)
        assert not e.valid and e.modes == () and e.dominant_mode is None
        assert e.snr_dB == -np.inf
        assert e.noise_std == pytest.approx(3e-7, rel=0.15)


def test_false_alarm_rate_is_at_most_the_stated_one():
    # p_fa = 0.05 per record: the test's threshold (a χ²₂ tail over ~4N cells) is conservative.
    n = 0
    for seed in range(200):
        x = np.random.default_rng(seed).standard_normal(500)
        n += estimate_modes(np.arange(500) / 1000.0, x, false_alarm=0.05).valid
    assert n <= 14


def test_offset_and_scale():
    # A static force of 60 kN with a 50 N oscillation, and the same shape at 1e-9 scale.
    fs = 2500.0
    t = np.arange(int(fs)) / fs
    osc = model(t, [(50.0, -0.5, 83.0, 0.2)])
    noise = np.random.default_rng(3).standard_normal(t.size)
    ref = None
    for scale, dc in ((1.0, 60e3), (1e-11, 1e-6), (200.0, 0.0)):
        e = estimate_modes(t, scale * (osc + 0.5 * noise) + dc)
        m = e.dominant_mode
        assert abs(m.frequency_Hz - 83.0) < 4 * m.frequency_se_Hz
        assert abs(m.growth_rate_per_s + 0.5) < 4 * m.growth_rate_se_per_s
        assert m.amplitude / scale == pytest.approx(50.0, rel=4 * m.amplitude_se / m.amplitude)
        assert e.offset == pytest.approx(dc, abs=scale * 0.1)
        assert e.noise_std / scale == pytest.approx(0.5, rel=0.05)
        if ref is None:
            ref = m
        assert m.frequency_Hz == pytest.approx(ref.frequency_Hz, abs=1e-7)
        assert m.growth_rate_per_s == pytest.approx(ref.growth_rate_per_s, abs=1e-6)


def test_long_record_is_decimated_without_loss():
    fs = 10000.0
    t, x, s = synthetic_record(fs, 5.0, [(1.0, -0.3, 83.0, 0.3)], 10.0, 7, dc=5.0)
    e = estimate_modes(t, x)
    assert e.decimation > 1 and e.sample_rate_Hz == pytest.approx(fs)
    m = e.dominant_mode
    assert e.noise_std == pytest.approx(s, rel=0.05)
    assert abs(m.frequency_Hz - 83.0) < 4 * m.frequency_se_Hz
    assert abs(m.growth_rate_per_s + 0.3) < 4 * m.growth_rate_se_per_s


def test_bad_input():
    t = np.arange(1000) / 1000.0
    x = np.sin(2 * np.pi * 80 * t)
    with pytest.raises(ValueError, match="nearly uniform"):
        estimate_modes(np.concatenate([t[:500], t[500:] + 0.1]), x)
    with pytest.raises(ValueError, match="finite"):
        estimate_modes(t, np.where(t > 0.5, np.nan, x))
    with pytest.raises(ValueError, match="freq_max_Hz"):
        estimate_modes(t, x, freq_max_Hz=450.0)
    with pytest.raises(ValueError, match="too few"):
        estimate_modes(t[:10], x[:10])
    with pytest.raises(ValueError, match="false_alarm"):
        estimate_modes(t, x, false_alarm=0.0)


@pytest.fixture(scope="module")
def decay_490():
    """The issue's record: default nip at 490 m/min, x1 displaced 20 µm, 6 s at 2.5 kHz."""
    p = NipParameters.default().with_values(speed_mpm=490.0)
    s = simulate(p, 6.0, kick_m=20e-6, record_every=4)
    root = rightmost(p, 1)[0]
    return s, root


@pytest.mark.parametrize("signal", ["x1", "x1_minus_x2"])
def test_simulator_decay_into_noise(decay_490, signal):
    s, root = decay_490
    clean = s.x1 if signal == "x1" else s.x1 - s.x2
    x = clean + 0.2e-6 * np.random.default_rng(11).standard_normal(clean.size)
    e = estimate_modes(s.t, x)
    m = e.dominant_mode
    assert abs(m.growth_rate_per_s - root.real) < 0.1
    assert abs(m.frequency_Hz - root.imag / (2 * np.pi)) < 0.1
    # It stands above the noise for the first ~2–3 s only; the noise level is the sensor's.
    assert 1.5 < m.above_noise_s[1] < 3.5
    assert e.noise_std == pytest.approx(0.2e-6, rel=0.1)
    # The last second, where the vibration lies under the noise, holds no mode.
    tail = s.t >= 5.0
    assert not estimate_modes(s.t[tail], x[tail]).valid
