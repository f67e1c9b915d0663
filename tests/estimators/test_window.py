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


@pytest.mark.parametrize("fs", [1000.0, 10000.0])
def test_block_path_fits_what_the_sample_path_fits(fs):
    """WindowFit.block on blocks of random sizes (1 to 1200 samples) and on the whole record
    in one block does what step() does sample by sample, read the same way: with ``read``
    (a trace) the same fits at the same samples as step() with the fit read after every
    sample; without, the fit read at the block's end equals step()'s read there (the window
    of the last hop, fitted when read). To the last bit (the same arithmetic on the same
    windows from the same start), with the same ring (in order) and counters, through
    stretches below the floor (which empty the window) at the kept rate D = 1 and 4."""
    from nip_twin.estimators.window import WindowFit

    rng = np.random.default_rng(7)
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    c = est.config
    args = (fs, 0.3, 0.05, c.lowpass_hz_eff, c.freq_min_Hz, c.freq_max_Hz, est.bandpass,
            est.noise.bandwidth_bp_Hz)
    n = int(4.0 * fs)
    t = 1.7e9 + np.arange(n) / fs
    y = np.exp(0.3 * (t - t[0])) * np.sin(2 * np.pi * 83.0 * (t - t[0])) + 0.05 * rng.standard_normal(n)
    ref = WindowFit(*args)
    d, hop, size = ref.decimation, ref.hop, ref.n
    above = np.ones(n, dtype=bool)
    above[int(1.2 * fs):int(1.25 * fs)] = False             # a stretch below the floor
    above[int(2.5 * fs) + rng.choice(n - int(2.5 * fs), 6, replace=False)] = False   # singles
    # one below the floor at kept sample k so that the fill at the hop 40 hops in is one short
    # of the window's size (no fit there; an off-by-one would fit)
    k = 40 * hop - 1 - (size - 1)
    above[k * d + d - 1] = False
    floor2 = np.full(n, 0.01)
    ref_fits = []
    for i in range(n):
        ref.step(float(t[i]), float(y[i]), bool(above[i]), float(floor2[i]))
        due = ref._due is not None
        res = ref.result                       # read: the due hop's window fitted now
        if due:
            ref_fits.append((i, res))
    assert d == (1 if fs == 1000.0 else 4)
    assert (40 * hop - 1) * d + d - 1 not in [i for i, _ in ref_fits]
    assert len(ref_fits) >= 20 and sum(r is not None for _, r in ref_fits) >= 10
    splits = {"one block": [0, n]}
    cuts = np.cumsum(rng.integers(1, 1200, size=n))
    splits["random"] = [0] + cuts[cuts < n].tolist() + [n]
    for name, bounds in splits.items():
        got, got_fits = WindowFit(*args), []
        for i0, i1 in zip(bounds[:-1], bounds[1:]):
            got_fits += [(i0 + i, r) for i, r in got.block(t[i0:i1], y[i0:i1], above[i0:i1],
                                                            floor2[i0:i1], read=True)]
        assert [i for i, _ in got_fits] == [i for i, _ in ref_fits], name
        assert [r for _, r in got_fits] == [r for _, r in ref_fits], name
        assert (got.phase, got.kept, got.fill) == (ref.phase, ref.kept, ref.fill)
        for w in ("buf", "tbuf"):                 # the rings in order, oldest first
            a, b = getattr(got, w), getattr(ref, w)
            assert np.roll(a, -got.pos).tolist() == np.roll(b, -ref.pos).tolist()
        assert (got._yy, got._ty) == (ref._yy, ref._ty)   # the kept samples since the hop
        assert got.result == ref.result
        # without read: the fit read at each block's end, against step() read there alike
        lazy, one, reads = WindowFit(*args), WindowFit(*args), 0
        for i0, i1 in zip(bounds[:-1], bounds[1:]):
            lazy.block(t[i0:i1], y[i0:i1], above[i0:i1], floor2[i0:i1])
            for i in range(i0, i1):
                one.step(float(t[i]), float(y[i]), bool(above[i]), float(floor2[i]))
            due = one._due is not None
            assert lazy._due == one._due and lazy.result == one.result, (name, i1)
            reads += due and one.result is not None
            assert (lazy.phase, lazy.kept, lazy.fill) == (one.phase, one.kept, one.fill)
        assert reads >= (0 if name == "one block" else 2), reads   # fits compared (measured: 2)


@pytest.mark.parametrize("fs, snr_dB", [(1000.0, 10.0), (10000.0, 40.0)])
def test_the_fit_is_the_least_squares_of_all_the_windows_samples(fs, snr_dB):
    """WindowFit.fit (sums over 20 ms blocks) reaches the optimum that scipy's least_squares
    finds on the window's samples themselves, y_k = e^(σ u_k)(a cos ω u_k + b sin ω u_k):
    σ and f within 1e-3 of their standard errors (measured: 2e-5 se or less), and the same
    standard errors as C = s_e² (JᵀJ)⁻¹ of the samples' Jacobian at that optimum to 1e-4
    (measured 3e-5: the fit takes N⁻¹ at its last step's start, within STEP_TOL se of it)."""
    from scipy.optimize import least_squares

    from nip_twin.estimators.window import WindowFit

    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs))
    c = est.config
    wf = WindowFit(fs, 1.5, 0.2, c.lowpass_hz_eff, c.freq_min_Hz, c.freq_max_Hz, est.bandpass,
                   est.noise.bandwidth_bp_Hz)
    n = wf.nb * wf.m
    h = wf.h
    u = (np.arange(n) - (n - 1)) * h
    rng = np.random.default_rng(3)
    sig, f = 0.4, 83.0
    y = np.exp(sig * u) * np.cos(2 * np.pi * f * u + 0.7)
    y += math.sqrt(0.5 / 10 ** (snr_dB / 10)) * rng.standard_normal(n)
    tw = 10.0 + u           # stamps exact to 1e-15 (at 1.7e9 s their rounding scales f by 4e-8)
    wf.fit(tw, y, 1.0)
    assert wf.result is not None
    _, _, sg, fq, _, _, c_ss, c_ff = wf.result
    a, b = wf.params[:2]

    def resid(p):
        return np.exp(p[2] * u) * (p[0] * np.cos(p[3] * u) + p[1] * np.sin(p[3] * u)) - y

    ref = least_squares(resid, [a, b, sg, 2 * np.pi * fq], x_scale="jac", xtol=1e-15,
                        ftol=1e-15, gtol=1e-15)
    jac = ref.jac
    s2 = float(ref.fun @ ref.fun) / (n - 4)
    cov = s2 * np.linalg.inv(jac.T @ jac)
    g = est.bandpass.gain(ref.x[2], ref.x[3] / (2 * np.pi))
    scale = g * g * wf.noise_scale              # the band-pass correction of s_e² (module doc)
    se_s, se_f = math.sqrt(cov[2, 2] * scale), math.sqrt(cov[3, 3] * scale) / (2 * np.pi)
    assert abs(sg - ref.x[2]) <= 1e-3 * se_s
    assert abs(fq - ref.x[3] / (2 * np.pi)) <= 1e-3 * se_f
    assert math.sqrt(c_ss) == pytest.approx(se_s, rel=1e-4)
    assert math.sqrt(c_ff) == pytest.approx(se_f, rel=1e-4)
