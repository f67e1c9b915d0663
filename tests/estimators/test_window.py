"""nip_twin.estimators.window: the sliding-window damped-sinusoid fit of the online estimator
(issue 22 item 2; docs/monitor.md, "Near the bound: the window fit")."""

import math

import numpy as np
import pytest

from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator
from nip_twin.estimators.crb import rms_over_crb, synthetic_record

KEYS = ("amplitude", "growth_rate_per_s", "frequency_Hz")


class _Online:
    """The online estimator's last estimate if valid and from the window fit (None otherwise);
    records the raw-sample span of that fit's window."""

    def __init__(self):
        self.span = None

    def __call__(self, t, x):
        est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=round(1.0 / (t[1] - t[0]))))
        est.update_block(t, x)
        e = est.estimate()
        res = est.window.result
        if not e.valid or res is None:
            return None
        self.span = est.window.span(res[0])
        return e.amplitude, e.growth_rate_per_s, e.frequency_Hz


# (fs, record [s], mode (A, σ, f, φ), SNR [dB] at t = 0; the whole-record ratios stated in
# docs/monitor.md's online table for this row, rounded up)
ROWS = [
    (1000.0, 2.5, (1.0, 0.5, 120.0, 0.3), 10.0, (1.6, 1.7, 2.3)),
    (2500.0, 2.5, (1.0, 0.0, 200.0, 0.3), 10.0, (1.7, 2.2, 2.2)),
    (10000.0, 2.5, (1.0, -1.0, 83.0, 0.3), 40.0, (1.8, 2.8, 2.7)),
]


@pytest.mark.parametrize("fs, dur, mode, snr, record_ratio", ROWS)
def test_rms_within_twice_the_bound_of_its_window(fs, dur, mode, snr, record_ratio):
    """RMS error over 20 fixed seeds <= 2x the Cramér–Rao bound of the estimator's own window
    (the raw samples of its last fit, 1.5 s; amplitude at the record's end); against the whole
    record, the ratio docs/monitor.md states (the window forgets the rest)."""
    end = (int(round(dur * fs)) - 1) / fs
    probe = _Online()
    probe(*synthetic_record(fs, dur, [mode], snr, 0)[:2])
    assert probe.span is not None
    assert probe.span[1] - probe.span[0] == pytest.approx(1.5, abs=1.5 / fs)
    fit = _Online()
    r = rms_over_crb(fit, fs, dur, [mode], snr, range(20), amplitude_at_s=end, window_s=probe.span)
    assert r["missed"] == 0 and fit.span == probe.span
    for key, stated in zip(KEYS, record_ratio):
        assert r["window_" + key] <= 2.0, (key, r)
        assert r[key] <= stated, (key, r)


@pytest.mark.parametrize("fs", [1000.0, 10000.0])
def test_noiseless_damped_sinusoid_is_fitted_exactly(fs):
    """Without noise the fit returns the record's σ, f and amplitude "now" (band-pass gain
    divided out), both right after a fit and carried to a later sample."""
    sig, f = -0.7, 97.0
    t = np.arange(int(2.0 * fs)) / fs
    x = 2.0 * np.exp(sig * t) * np.sin(2 * np.pi * f * t + 0.4) + 5.0
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    est.update_block(t, x)
    e = est.estimate()
    assert est.window.result is not None and e.valid
    assert e.frequency_Hz == pytest.approx(f, rel=1e-7)
    assert e.growth_rate_per_s == pytest.approx(sig, abs=1e-5)
    assert e.amplitude == pytest.approx(2.0 * math.exp(sig * t[-1]), rel=1e-5)


def test_window_off_gives_the_recursive_estimates():
    """window_s = 0 is the estimator without the fit (the bench's baseline): no window, and
    its frequency is the zero-crossing average, not the fit's."""
    t, x, _ = synthetic_record(2500.0, 2.5, [(1.0, 0.0, 200.0, 0.3)], 20.0, 1)
    on = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=2500.0))
    off = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=2500.0, window_s=0.0))
    on.update_block(t, x)
    off.update_block(t, x)
    assert off.window is None
    a, b = on.estimate(), off.estimate()
    assert a.valid and b.valid
    assert a.frequency_Hz != b.frequency_Hz
    assert abs(a.frequency_Hz - 200.0) < abs(b.frequency_Hz - 200.0)
    assert a.frequency_se_Hz < b.frequency_se_Hz


def test_a_sample_below_the_floor_empties_the_window():
    """A signal that stops: below the floor the fit is cleared (no stale window values)."""
    fs = 2500.0
    t = np.arange(int(3.0 * fs)) / fs
    x = np.sin(2 * np.pi * 83.0 * t) * (t < 2.0) + 1e-3 * np.random.default_rng(0).standard_normal(t.size)
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    n = int(1.9 * fs)
    est.update_block(t[:n], x[:n])
    assert est.window.result is not None
    est.update_block(t[n:], x[n:])
    assert est.estimate().below_floor and est.window.result is None


@pytest.mark.parametrize("kw, text", [
    ({"window_s": -1.0}, "window_s = -1.0 out of range: must be >= 0 s (0: off)"),
    ({"window_s": math.nan}, "window_s = nan out of range"),
    ({"window_hop_s": 0.0}, "window_hop_s = 0.0 out of range: must be > 0 s"),
    ({"window_hop_s": math.inf}, "window_hop_s = inf out of range"),
])
def test_bad_window_settings_are_named(kw, text):
    with pytest.raises(ValueError, match=text.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]").replace("+", r"\+")):
        EstimatorConfig(sample_rate_Hz=1000.0, **kw)


def test_a_window_too_short_for_the_band_turns_the_stage_off():
    """Fewer than 3 periods of freq_min_Hz (or a hop under 8 samples): off, not an error --
    the monitor node derives its parameters' ranges from what EstimatorConfig accepts (a band
    down to 0.1 Hz)."""
    for cfg in (EstimatorConfig(sample_rate_Hz=1000.0, window_s=0.1),
                EstimatorConfig(sample_rate_Hz=1000.0, freq_min_Hz=0.1, freq_max_Hz=0.2),
                EstimatorConfig(sample_rate_Hz=100.0, freq_min_Hz=2.0, freq_max_Hz=5.0, window_hop_s=0.05)):
        assert not cfg.window_active
        assert OnlineVibrationEstimator(cfg).window is None
    assert EstimatorConfig(sample_rate_Hz=1000.0).window_active
