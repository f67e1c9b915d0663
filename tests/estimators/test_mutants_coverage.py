"""nip_twin/estimators/coverage.py: the counting against a stand-in estimator whose errors are
chosen here, the noise level against a band-passed white noise's measured power: the tests
behind its mutation score (docs/RELIABILITY.md "Mutation testing").

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal

from nip_twin.estimators import coverage as CV
from nip_twin.estimators.config import EstimatorConfig
from nip_twin.estimators.online import OnlineVibrationEstimator


def test_fraction_and_worst():
    valid = np.array([[10, 0, 1], [8, 4, 0], [10, 10, 0]])
    covered = np.array([[9, 0, 1], [8, 3, 0], [7, 10, 0]])
    c = CV.Coverage((1.0, 2.0, 3.0), 10, valid, covered)
    frac = c.fraction()
    assert frac[0, 0] == 0.9 and frac[1, 1] == 0.75 and frac[2, 0] == 0.7 and frac[0, 2] == 1.0
    assert math.isnan(frac[0, 1]) and math.isnan(frac[1, 2])
    # worst over the rows valid in >= 10 % of the seeds (1 of 10 counts, 0 does not)
    w = c.worst()
    assert w[0] == 0.7 and w[1] == 0.75 and w[2] == 1.0
    c2 = CV.Coverage((1.0,), 20, np.array([[1, 2, 0]]), np.array([[1, 1, 0]]))
    w2 = c2.worst()
    assert math.isnan(w2[0]) and w2[1] == 0.5 and math.isnan(w2[2])
    assert CV.QUANTITIES == ("amplitude", "frequency", "growth rate")


def test_noise_std_for_an_inband_snr():
    """White noise of that std through the estimator's band-pass: A² / (2 mean y²) is the SNR
    asked. 2^17 samples at 2.5 kHz through a ~600 Hz band: mean y² to ~0.6 % (one standard
    deviation); asserted at 3 %."""
    fs, amp, snr = 2500.0, 2.0, 15.0
    cfg = EstimatorConfig(sample_rate_Hz=fs)
    s = CV.noise_std_for_inband_snr(fs, amp, snr)
    assert s == CV.noise_std_for_inband_snr(fs, amp, snr, cfg)
    sos = OnlineVibrationEstimator(cfg).bandpass.sos
    y = signal.sosfilt(sos, s * np.random.default_rng(1).standard_normal(2 ** 17))[5000:]
    assert 10 * math.log10(amp ** 2 / (2 * np.mean(y * y))) == pytest.approx(snr, abs=10 * math.log10(1.03))
    # another config: its own band-pass (a narrower band passes less noise: a larger std)
    narrow = EstimatorConfig(sample_rate_Hz=fs, freq_max_Hz=100.0)
    assert CV.noise_std_for_inband_snr(fs, amp, snr, narrow) > 1.5 * s


FS, SIGMA, F0, DUR = 1000.0, -0.7, 83.0, 2.0


def _stand_in(monkeypatch, errors):
    """An estimator per seed (the k-th made gets errors[k] × se on every quantity); amplitude
    always valid, frequency from the second checkpoint, growth at the last. Records the blocks."""
    made, blocks = [], []

    class Fake:
        def __init__(self, cfg):
            self.noise = OnlineVibrationEstimator(cfg).noise      # the real one: the noise level
            self.cfg, self.k, self.t_last = cfg, None, None

        def update_block(self, t, x):
            if self.k is None:                                     # one per seed, in order
                self.k = len(made)
                made.append(self.cfg)
            blocks.append((self.k, t[0], t[-1], t.size))
            self.t_last = t[-1]

        def estimate(self):
            truth = math.exp(SIGMA * (self.t_last - (DUR * FS - 1) / FS))
            e = errors[self.k]
            late = self.t_last > 1.0
            return SimpleNamespace(amplitude=truth + e * 0.01, amplitude_se=0.01, amplitude_valid=True,
                                   frequency_Hz=F0 - e * 0.1, frequency_se_Hz=0.1, frequency_valid=late,
                                   growth_rate_per_s=SIGMA + e * 0.2, growth_rate_se_per_s=0.2,
                                   growth_rate_valid=self.t_last > 1.9)

    monkeypatch.setattr(CV, "OnlineVibrationEstimator", Fake)
    return made, blocks


def test_interval_coverage_counts(monkeypatch):
    """Errors of 1.0, 2.5, 1.9, 1.97 se with z = 1.96: seeds 0 and 2 covered. The checkpoints
    0.5, 1.5 s and one beyond the record (its end); the blocks tile the record."""
    made, blocks = _stand_in(monkeypatch, [1.0, 2.5, 1.9, 1.97])
    c = CV.interval_coverage(FS, 20.0, sigma_per_s=SIGMA, f_Hz=F0, seeds=range(4), duration_s=DUR,
                             checks_s=(0.5, 1.5, 9.0))
    assert c.checks_s == (0.5, 1.5, 9.0) and c.seeds == 4 and len(made) == 4
    assert c.valid.tolist() == [[4, 0, 0], [4, 4, 0], [4, 4, 4]]
    assert c.covered.tolist() == [[2, 0, 0], [2, 2, 0], [2, 2, 2]]
    assert c.valid.dtype.kind == "i" and c.covered.dtype.kind == "i"          # counts
    assert blocks[:3] == [(0, 0.0, 0.499, 500), (0, 0.5, 1.499, 1000), (0, 1.5, 1.999, 500)]
    assert made[0] == EstimatorConfig(sample_rate_Hz=FS)
    # z widens the interval: at z = 3 every seed is covered
    made, blocks = _stand_in(monkeypatch, [1.0, 2.5, 1.9, 1.97])
    c3 = CV.interval_coverage(FS, 20.0, sigma_per_s=SIGMA, f_Hz=F0, seeds=range(4), duration_s=DUR,
                              checks_s=(0.5, 1.5, 9.0), z=3.0)
    assert c3.covered.tolist() == [[4, 0, 0], [4, 4, 0], [4, 4, 4]]


def _recorder(monkeypatch, valid):
    """Replace the estimator by one that records the blocks it is given (a list of (t, x)) and
    reports the truth of a steady 83 Hz tone, every estimate ``valid`` or none."""
    got = []

    class Fake:
        def __init__(self, cfg):
            self.noise = OnlineVibrationEstimator(cfg).noise      # the real one: the noise level

        def update_block(self, t, x):
            got.append((t.copy(), x.copy()))

        def estimate(self):
            return SimpleNamespace(amplitude=1.0, amplitude_se=1.0, amplitude_valid=valid, frequency_Hz=83.0,
                                   frequency_se_Hz=1.0, frequency_valid=valid, growth_rate_per_s=0.0,
                                   growth_rate_se_per_s=1.0, growth_rate_valid=valid)

    monkeypatch.setattr(CV, "OnlineVibrationEstimator", Fake)
    return got


def test_interval_coverage_signal(monkeypatch):
    """The record: e^{σ(t − t_end)} sin(2πft + 0.3) + 3 + noise of the in-band SNR's std, the
    seed's default_rng draw."""
    cfg = EstimatorConfig(sample_rate_Hz=FS, freq_max_Hz=150.0)
    std = CV.noise_std_for_inband_snr(FS, 1.0, 15.0, cfg)
    got = _recorder(monkeypatch, valid=False)
    CV.interval_coverage(FS, 15.0, sigma_per_s=SIGMA, f_Hz=F0, seeds=[7], duration_s=DUR, checks_s=(2.0,),
                         config=cfg)
    (t, x), = got
    n = int(DUR * FS)
    assert t == pytest.approx(np.arange(n) / FS, rel=1e-15)
    clean = np.exp(SIGMA * (t - t[-1])) * np.sin(2 * np.pi * F0 * t + 0.3) + 3.0
    assert x == pytest.approx(clean + std * np.random.default_rng(7).standard_normal(n), rel=1e-14)


def test_interval_coverage_defaults(monkeypatch):
    """The signature's defaults: σ = 0, f = 83 Hz, 3 s, checks at 1, 2, 3 s, 200 seeds (here
    2, the defaults otherwise): the record is a steady 83 Hz tone of amplitude 1 plus 3."""
    std = CV.noise_std_for_inband_snr(FS, 1.0, 20.0)
    got = _recorder(monkeypatch, valid=True)
    c = CV.interval_coverage(FS, 20.0, seeds=range(2))
    assert c.checks_s == (1.0, 2.0, 3.0) and c.covered.tolist() == [[2, 2, 2]] * 3
    t = np.concatenate([g[0] for g in got[:3]])
    x = np.concatenate([g[1] for g in got[:3]])
    assert t.size == 3000 and [g[0].size for g in got[:3]] == [1000, 1000, 1000]
    clean = np.sin(2 * np.pi * 83.0 * t + 0.3) + 3.0
    assert x == pytest.approx(clean + std * np.random.default_rng(0).standard_normal(3000), rel=1e-14)


def test_interval_coverage_default_duration_with_growth(monkeypatch):
    """With σ given and the default 3 s, the amplitude is 1 at t = 2.999 s (the record's end)."""
    std = CV.noise_std_for_inband_snr(FS, 1.0, 20.0)
    got = _recorder(monkeypatch, valid=False)
    CV.interval_coverage(FS, 20.0, sigma_per_s=-0.5, seeds=[1], checks_s=(1.0,))
    (t, x), = got
    clean = np.exp(-0.5 * (t - 2.999)) * np.sin(2 * np.pi * 83.0 * t + 0.3) + 3.0
    assert x == pytest.approx(clean + std * np.random.default_rng(1).standard_normal(3000)[:1000], rel=1e-13)
