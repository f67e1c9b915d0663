"""nip_twin/estimators/synthetic.py: the test signal against its docstring's definition, and the
accuracy bookkeeping against a stand-in estimator whose trace is chosen here: the tests behind
its mutation score (docs/RELIABILITY.md "Mutation testing").

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math

import numpy as np
import pytest

from nip_twin.estimators import synthetic as S
from nip_twin.estimators.config import EstimatorConfig


def test_signal_without_noise_is_its_definition():
    t, x, env = S.synthetic_signal(1000.0, 83.0, -1.5, 2.0, duration_s=0.5004, dc=0.25)
    n = 500                                         # round(0.5004 * 1000)
    tp = np.arange(n) / 1000.0
    assert t.size == n and x.size == n and env.size == n
    assert t == pytest.approx(100.0 + tp, rel=1e-15)          # t_start 100 s by default
    assert env == pytest.approx(2.0 * np.exp(-1.5 * tp), rel=1e-14)
    assert x == pytest.approx(env * np.sin(2 * np.pi * 83.0 * tp + 0.3) + 0.25, rel=1e-13, abs=1e-14)
    t2, x2, _ = S.synthetic_signal(1000.0, 83.0, 0.0, 1.0, duration_s=0.1, t_start=5.0, phase=1.1)
    assert t2[0] == 5.0 and x2[0] == pytest.approx(math.sin(1.1), rel=1e-15)


def test_noise_sets_the_snr_at_the_smallest_amplitude():
    """std = A_min sqrt(0.5 / 10^(SNR/10)), A_min the smallest true amplitude (a decaying
    record's last one); the noise is the seed's default_rng standard normal draw."""
    fs, n = 2000.0, 1000
    t, x, env = S.synthetic_signal(fs, 97.0, -2.0, 1.0, duration_s=n / fs, snr_dB=10.0, seed=4)
    clean = S.synthetic_signal(fs, 97.0, -2.0, 1.0, duration_s=n / fs)[1]
    std = env[-1] * math.sqrt(0.5 / 10.0)
    assert env[-1] == pytest.approx(math.exp(-2.0 * (n - 1) / fs), rel=1e-14)
    w = np.random.default_rng(4).standard_normal(n)
    assert x - clean == pytest.approx(std * w, rel=1e-9, abs=1e-15)
    # a growing record: its first amplitude
    _, xg, eg = S.synthetic_signal(fs, 97.0, 2.0, 1.0, duration_s=n / fs, snr_dB=20.0, seed=4)
    cg = S.synthetic_signal(fs, 97.0, 2.0, 1.0, duration_s=n / fs)[1]
    assert xg - cg == pytest.approx(eg[0] * math.sqrt(0.5 / 100.0) * w, rel=1e-9, abs=1e-15)


class _Trace:
    def __init__(self, n, a, f, g, valid):
        self.amplitude, self.frequency_Hz, self.growth_rate_per_s = a, f, g
        self.amplitude_valid, self.frequency_valid, self.growth_rate_valid = valid


def _stand_in(monkeypatch, make):
    """Replace the estimator measure_accuracy runs by one whose trace ``make(t, x)`` returns."""
    seen = {}

    class Fake:
        def __init__(self, cfg):
            seen["cfg"] = cfg

        def update_block(self, t, x, trace=False):
            seen["t"], seen["x"], seen["trace"] = t, x, trace
            return make(t, x)

    monkeypatch.setattr(S, "OnlineVibrationEstimator", Fake)
    return seen


def test_measure_accuracy_takes_the_worst_valid_error(monkeypatch):
    """Worst |A/env − 1|, |f − f0|, |σ − σ0| over the samples flagged valid, on the signal of
    synthetic_signal with DC = dc_factor × A and the config for fs."""
    fs, f0, s0, amp = 1000.0, 83.0, 0.5, 2.0

    def make(t, x):
        n = t.size
        env = amp * np.exp(s0 * (t - t[0]))
        a = env * (1 + np.linspace(0.0, 0.1, n))            # worst 10 % (last sample) ...
        f = np.full(n, f0) + np.r_[5.0, np.zeros(n - 1)]      # a 5 Hz error, at a sample not valid
        g = np.full(n, s0) - 0.02
        va = np.ones(n, bool)
        va[-1] = False                                        # ... but the last is not valid
        vf = np.r_[False, np.ones(n - 1, bool)]
        return _Trace(n, a, f, g, (va, vf, np.ones(n, bool)))

    seen = _stand_in(monkeypatch, make)
    amp_rel, f_abs, g_abs = S.measure_accuracy(fs, f0, s0, amplitude=amp, duration_s=0.5, dc_factor=7.0)
    n = 500
    assert amp_rel == pytest.approx(0.1 * (n - 2) / (n - 1), rel=1e-9)
    assert f_abs == pytest.approx(0.0, abs=1e-12)
    assert g_abs == pytest.approx(0.02, rel=1e-9)
    assert seen["trace"] is True and seen["cfg"] == EstimatorConfig(sample_rate_Hz=fs)
    ref = S.synthetic_signal(fs, f0, s0, amp, 0.5, dc=7.0 * amp)
    assert seen["x"] == pytest.approx(ref[1], rel=1e-15) and seen["t"] == pytest.approx(ref[0], rel=1e-15)
    # a config given is used as given
    cfg = EstimatorConfig(sample_rate_Hz=fs, growth_tau_s=0.3)
    S.measure_accuracy(fs, f0, s0, amplitude=amp, duration_s=0.5, config=cfg)
    assert seen["cfg"] is cfg


@pytest.mark.parametrize("never", [0, 1, 2])
def test_measure_accuracy_refuses_an_estimate_never_valid(monkeypatch, never):
    def make(t, x):
        n = t.size
        valid = [np.ones(n, bool) for _ in range(3)]
        valid[never] = np.zeros(n, bool)
        return _Trace(n, np.ones(n), np.full(n, 83.0), np.zeros(n), valid)

    _stand_in(monkeypatch, make)
    with pytest.raises(RuntimeError, match="^estimate never became valid$"):
        S.measure_accuracy(1000.0, 83.0, 0.0, duration_s=0.2)


def test_measure_accuracy_noise_and_seed(monkeypatch):
    """snr_dB and seed reach the signal (the same draw as synthetic_signal's)."""
    seen = _stand_in(monkeypatch, lambda t, x: _Trace(t.size, np.ones(t.size), np.zeros(t.size),
                                                      np.zeros(t.size), [np.ones(t.size, bool)] * 3))
    S.measure_accuracy(1000.0, 83.0, 0.0, amplitude=1.0, snr_dB=15.0, seed=9, duration_s=0.2)
    ref = S.synthetic_signal(1000.0, 83.0, 0.0, 1.0, 0.2, dc=50.0, snr_dB=15.0, seed=9)[1]
    assert seen["x"] == pytest.approx(ref, rel=1e-15)


def test_defaults(monkeypatch):
    """The docstrings' defaults: 3 s, seed 0, t_start 100 s, phase 0.3; measure_accuracy's unit
    amplitude and DC 50 × A."""
    t, x, env = S.synthetic_signal(1000.0, 83.0, 0.0, 1.0, snr_dB=10.0)
    assert t.size == 3000 and t[0] == 100.0
    clean = np.sin(2 * np.pi * 83.0 * (np.arange(3000) / 1000.0) + 0.3)
    assert x - clean == pytest.approx(math.sqrt(0.05) * np.random.default_rng(0).standard_normal(3000), abs=1e-12)
    seen = _stand_in(monkeypatch, lambda t, x: _Trace(t.size, np.ones(t.size), np.zeros(t.size),
                                                      np.zeros(t.size), [np.ones(t.size, bool)] * 3))
    S.measure_accuracy(1000.0, 83.0, 0.0, snr_dB=10.0)
    assert seen["x"] == pytest.approx(x + 50.0, rel=0, abs=1e-12)
