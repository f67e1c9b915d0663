"""nip_twin/estimators/config.py: every range of EstimatorConfig's docstring and __post_init__ at
its edges (a value just inside accepted, just outside refused with the one-line error naming
the value and the range), the derived edges by their documented rules, and the outputs'
helpers: the tests behind its mutation score (docs/RELIABILITY.md "Mutation testing").

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math
import re

import numpy as np
import pytest

from nip_twin.estimators.config import EstimateTrace, EstimatorConfig, VibrationEstimate

FS = 1000.0
EPS = 1e-9


def _cfg(**kw):
    return EstimatorConfig(sample_rate_Hz=kw.pop("sample_rate_Hz", FS), **kw)


# (keyword arguments just inside the range, just outside, the message's name and range)
EDGES = [
    (dict(sample_rate_Hz=700.0), dict(sample_rate_Hz=0.0), "sample_rate_Hz", "> 0"),
    # a rate under 1 Hz is a rate (its band, filters and times scaled to it)
    (dict(sample_rate_Hz=0.5, freq_min_Hz=0.01, freq_max_Hz=0.1, envelope_tau_s=5.0, frequency_tau_s=5.0,
          growth_tau_s=5.0, noise_tau_s=5.0), None, "sample_rate_Hz", "> 0"),
    (None, dict(sample_rate_Hz=math.inf), "sample_rate_Hz", "> 0"),
    (dict(freq_min_Hz=EPS, highpass_Hz=EPS / 2), dict(freq_min_Hz=0.0), "freq_min_Hz/freq_max_Hz",
     "0 < freq_min_Hz < freq_max_Hz < fs/2 = 500.0"),
    (dict(freq_min_Hz=299.0), dict(freq_min_Hz=300.0), "freq_min_Hz/freq_max_Hz",
     "0 < freq_min_Hz < freq_max_Hz < fs/2 = 500.0"),
    (dict(freq_max_Hz=499.0, lowpass_Hz=499.5), dict(freq_max_Hz=500.0), "freq_min_Hz/freq_max_Hz",
     "0 < freq_min_Hz < freq_max_Hz < fs/2 = 500.0"),
    (dict(highpass_Hz=19.9), dict(highpass_Hz=20.0), "highpass_Hz", "0 < highpass_Hz < freq_min_Hz = 20.0"),
    (dict(highpass_Hz=EPS), dict(highpass_Hz=0.0), "highpass_Hz", "0 < highpass_Hz < freq_min_Hz = 20.0"),
    (dict(lowpass_Hz=300.1), dict(lowpass_Hz=300.0), "lowpass_Hz", "freq_max_Hz = 300.0 < lowpass_Hz < fs/2"),
    (dict(lowpass_Hz=499.9), dict(lowpass_Hz=500.0), "lowpass_Hz", "freq_max_Hz = 300.0 < lowpass_Hz < fs/2"),
    (dict(filter_order=1), dict(filter_order=0), "filter_order", "1..4"),
    (dict(filter_order=3), None, "filter_order", "1..4"),
    (dict(filter_order=4), dict(filter_order=5), "filter_order", "1..4"),
    (dict(envelope_tau_s=2.0 / FS + EPS), dict(envelope_tau_s=2.0 / FS), "envelope_tau_s", "> 2 sample periods (0.002 s)"),
    (dict(frequency_tau_s=2.0 / FS + EPS), dict(frequency_tau_s=2.0 / FS), "frequency_tau_s", "> 2 sample periods (0.002 s)"),
    (dict(growth_tau_s=2.0 / FS + EPS), dict(growth_tau_s=2.0 / FS), "growth_tau_s", "> 2 sample periods (0.002 s)"),
    (dict(noise_tau_s=2.0 / FS + EPS), dict(noise_tau_s=2.0 / FS), "noise_tau_s", "> 2 sample periods (0.002 s)"),
    (None, dict(noise_tau_s=math.inf), "noise_tau_s", "> 2 sample periods (0.002 s)"),
    (dict(hysteresis=0.0), dict(hysteresis=-EPS), "hysteresis", "in [0, 1)"),
    (dict(hysteresis=1 - EPS), dict(hysteresis=1.0), "hysteresis", "in [0, 1)"),
    (dict(max_gap_s=1.0 / FS + EPS), dict(max_gap_s=1.0 / FS), "max_gap_s", "> one sample period (0.001 s)"),
    (dict(amplitude_floor=0.0), dict(amplitude_floor=-EPS), "amplitude_floor", ">= 0"),
    (None, dict(amplitude_floor=math.inf), "amplitude_floor", ">= 0"),
    (dict(relative_floor=0.0), dict(relative_floor=-EPS), "relative_floor", "in [0, 1e-3)"),
    (dict(relative_floor=1e-3 - EPS), dict(relative_floor=1e-3), "relative_floor", "in [0, 1e-3)"),
    (dict(snr_margin_dB=0.0), dict(snr_margin_dB=-EPS), "snr_margin_dB", "in [0, 40] dB"),
    (dict(snr_margin_dB=40.0), dict(snr_margin_dB=40.0 + 1e-6), "snr_margin_dB", "in [0, 40] dB"),
    (None, dict(snr_margin_dB=math.nan), "snr_margin_dB", "in [0, 40] dB"),
    (dict(frequency_snr_dB=0.0), dict(frequency_snr_dB=-EPS), "frequency_snr_dB", "in [0, 40] dB"),
    (dict(frequency_snr_dB=40.0), dict(frequency_snr_dB=40.0 + 1e-6), "frequency_snr_dB", "in [0, 40] dB"),
    (None, dict(frequency_snr_dB=math.nan), "frequency_snr_dB", "in [0, 40] dB"),
    (dict(window_s=0.0), dict(window_s=-EPS), "window_s", ">= 0 s (0: off)"),
    (None, dict(window_s=math.inf), "window_s", ">= 0 s (0: off)"),
    (dict(window_hop_s=EPS), dict(window_hop_s=0.0), "window_hop_s", "> 0 s"),
    (None, dict(window_hop_s=math.inf), "window_hop_s", "> 0 s"),
]


@pytest.mark.parametrize("inside, outside, name, rng", EDGES, ids=[f"{e[2]}-{i}" for i, e in enumerate(EDGES)])
def test_range_edges(inside, outside, name, rng):
    if inside is not None:
        _cfg(**inside)
    if outside is None:
        return
    (key, value), = [(k, v) for k, v in outside.items()]
    shown = (outside.get("freq_min_Hz", 20.0), outside.get("freq_max_Hz", 300.0)) if "/" in name else value
    with pytest.raises(ValueError) as err:
        _cfg(**outside)
    msg = str(err.value)
    assert msg == f"EstimatorConfig.{name} = {shown!r} out of range: must be {rng}", msg


def test_the_lowpass_default_checked_against_the_band():
    """The default low-pass edge, min(2 f_max, 0.45 fs), must lie above f_max: at fs = 1 kHz
    the edge is 0.45 fs = 450 Hz: above f_max = 449 Hz (accepted), not above 450 Hz (refused)."""
    assert _cfg(freq_max_Hz=449.0).lowpass_hz_eff == 450.0
    with pytest.raises(ValueError, match=re.escape("EstimatorConfig.lowpass_Hz = 450.0 out of range")):
        _cfg(freq_max_Hz=450.0)


def test_derived_edges():
    c = _cfg()
    assert c.highpass_hz_eff == 10.0                          # freq_min / 2
    assert c.lowpass_hz_eff == 450.0                          # min(2 f_max, 0.45 fs)
    assert _cfg(sample_rate_Hz=5000.0).lowpass_hz_eff == 600.0
    assert _cfg(highpass_Hz=12, lowpass_Hz=400).highpass_hz_eff == 12.0
    assert isinstance(_cfg(highpass_Hz=12).highpass_hz_eff, float)
    assert _cfg(lowpass_Hz=400).lowpass_hz_eff == 400.0 and isinstance(_cfg(lowpass_Hz=400).lowpass_hz_eff, float)
    # the noise high-pass: the band-pass's upper edge, at least min(2 f_max, 0.45 fs)
    assert _cfg(sample_rate_Hz=5000.0).noise_highpass_hz_eff == 600.0
    assert _cfg(sample_rate_Hz=5000.0, lowpass_Hz=900.0).noise_highpass_hz_eff == 900.0
    assert _cfg(sample_rate_Hz=5000.0, lowpass_Hz=350.0).noise_highpass_hz_eff == 600.0
    assert _cfg(lowpass_Hz=350.0).noise_highpass_hz_eff == 450.0
    # the gap: 10 sample periods by default
    assert c.max_gap_s_eff == pytest.approx(0.01, rel=1e-15)
    assert _cfg(max_gap_s=0.5).max_gap_s_eff == 0.5 and isinstance(_cfg(max_gap_s=1).max_gap_s_eff, float)


def test_window_active_edges():
    """window_s >= 3/freq_min_Hz (> 0) and window_hop_s >= 8/fs (the docstring)."""
    assert _cfg().window_active
    assert _cfg(window_s=0.15).window_active                      # exactly 3 / 20 Hz
    assert not _cfg(window_s=0.15 - EPS).window_active
    assert not _cfg(window_s=0.0).window_active
    assert _cfg(window_hop_s=0.008).window_active                 # exactly 8 / 1 kHz
    assert not _cfg(window_hop_s=0.008 - EPS).window_active


def test_estimate_valid_needs_all_three():
    base = dict(amplitude=1.0, frequency_Hz=80.0, growth_rate_per_s=0.0, samples_seen=10, samples_nonfinite=0,
                samples_out_of_order=0, resets=0, last_time=1.0, time_since_start_s=1.0, mean_sample_rate_Hz=FS)
    flags = ("amplitude_valid", "frequency_valid", "growth_rate_valid")
    assert VibrationEstimate(**base, **{f: True for f in flags}).valid
    for off in flags:
        assert not VibrationEstimate(**base, **{f: f != off for f in flags}).valid
    e = VibrationEstimate(**base, **{f: True for f in flags})
    assert e.below_floor is False and e.samples_missing == 0
    assert math.isnan(e.noise_floor) and math.isnan(e.snr_dB) and math.isnan(e.amplitude_se)
    assert math.isnan(e.frequency_se_Hz) and math.isnan(e.growth_rate_se_per_s)


def _trace(n, start):
    vals = {name: (np.arange(n) % 2 == 0) if name in EstimateTrace.FLAGS else start + np.arange(n, dtype=float)
            for name in EstimateTrace.NAMES}
    return EstimateTrace(**vals)


def test_trace_concatenate():
    empty = EstimateTrace.concatenate([])
    for name in EstimateTrace.NAMES:
        arr = getattr(empty, name)
        assert arr.size == 0 and arr.dtype == (bool if name in EstimateTrace.FLAGS else float), name
    both = EstimateTrace.concatenate([_trace(3, 0.0), _trace(2, 10.0)])
    assert both.t.tolist() == [0.0, 1.0, 2.0, 10.0, 11.0]
    assert both.growth_rate_se_per_s.tolist() == [0.0, 1.0, 2.0, 10.0, 11.0]
    assert both.below_floor.tolist() == [True, False, True, True, False]
    assert len(EstimateTrace.NAMES) == 13 and set(EstimateTrace.FLAGS) <= set(EstimateTrace.NAMES)
