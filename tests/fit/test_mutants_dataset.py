"""The fit's datasets (nip_twin/fit/dataset.py) against independent references: the tests
behind its mutation score (docs/RELIABILITY.md "Mutation testing").

The noise floor ``out_of_band_std`` is checked against the Welch periodogram written out
again here with numpy alone (Hann segments of a power of two near 0.4 s, half overlap, mean
removed, one-sided density; the median over 0.6–0.95 of Nyquist; the χ² median bias of the
docstring's degrees of freedom 2K/(1 + 2·0.167²)), against white noise of known σ (the
statistical error of a median over ~180 bins: a few per cent), a strong tone inside the band
(a median does not move) and the short-record and constant-record rules. The validation
is checked at its edges (16 samples, steps uniform within 1e-3) with the whole messages.
No fixture: each test builds its few arrays (the file runs in well under a second).
"""
import math

import numpy as np
import pytest
from scipy import stats

from nip_twin.fit import dataset as D
from nip_twin.fit.dataset import Dataset, FitError, out_of_band_std
from nip_twin.params import NipParameters, ParameterError


def welch_floor(x, fs):
    """The docstring's estimator written out with numpy (independent of scipy.signal.welch)."""
    x = np.asarray(x, dtype=float)
    nper = min(x.size, 2 ** max(6, round(math.log2(0.4 * fs))))
    step = nper - nper // 2
    k = 1 + (x.size - nper) // step
    w = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(nper) / nper)       # periodic Hann
    acc = np.zeros(nper // 2 + 1)
    for j in range(k):
        seg = x[j * step: j * step + nper]
        acc += np.abs(np.fft.rfft((seg - seg.mean()) * w)) ** 2
    pxx = acc / k / (fs * np.sum(w ** 2))
    pxx[1:-1] *= 2.0                                 # nper is even: the last bin is Nyquist's
    f = np.fft.rfftfreq(nper, 1.0 / fs)              # (a bin exactly on an edge: scipy's rounding)
    band = (f >= 0.6 * fs / 2) & (f <= 0.95 * fs / 2)
    dof = 2.0 * k / (1.0 + 2 * 0.167 ** 2) if k > 1 else 2.0
    return math.sqrt(np.median(pxx[band]) * fs / 2 / (stats.chi2.median(dof) / dof))


def test_constants_as_documented():
    assert (D.NOISE_EDGE, D.NOISE_TOP, D.NOISE_SEGMENT_S) == (0.6, 0.95, 0.4)
    assert D.QUANTITIES == ("x1", "x2", "y", "v1", "v2", "a1", "a2", "force")
    assert D.DISPLACEMENTS == ("x1", "x2", "y")


@pytest.mark.parametrize("fs, n", [(2500.0, 25000), (1000.0, 3000), (1000.0, 768), (200.0, 200)])
def test_floor_is_the_welch_median_written_out(fs, n):
    """The estimate equals the estimator the docstring describes, to rounding (768 samples at
    1 kHz: exactly two segments of 512, the first K > 1)."""
    x = np.random.default_rng(3).normal(0.0, 2e-6, n) + 1e-4       # an offset: removed per segment
    assert out_of_band_std(x, fs) == pytest.approx(welch_floor(x, fs), rel=1e-9)


def test_floor_of_one_segment():
    """A record shorter than the segment: one segment of the whole record, ν = 2 (K = 1).
    400 samples at 1 kHz put a bin exactly on each edge of the band, in floating point too
    (bins of 2.5 Hz: 120 at 0.6·500 Hz, 190 at 0.95·500 Hz; both edges are in the band, 71
    bins)."""
    x = np.random.default_rng(5).normal(0.0, 1.0, 300)
    assert out_of_band_std(x, 2500.0) == pytest.approx(welch_floor(x, 2500.0), rel=1e-9)
    f = np.fft.rfftfreq(400, 1e-3)
    assert f[120] == 0.6 * 1000.0 / 2 and f[190] == 0.95 * 1000.0 / 2
    for seed in range(3):
        x = np.random.default_rng(seed).normal(0.0, 1.0, 400)
        assert out_of_band_std(x, 1000.0) == pytest.approx(welch_floor(x, 1000.0), rel=1e-9)


def test_a_large_offset_is_removed_per_segment():
    """An offset 1e9 σ (the mean of each segment removed before its window): the floor is still
    the noise's, within the 5 % of the white-noise test (without the detrend the offset's
    Hann leakage would be tens of σ in the band)."""
    x = np.random.default_rng(11).normal(0.0, 1.0, 25000)
    assert out_of_band_std(x + 1e9, 2500.0) == pytest.approx(out_of_band_std(x, 2500.0), rel=0.05)


def test_white_noise_of_known_sigma():
    """σ = 3e-6 m white at 2.5 kHz, 10 s: the median over ~180 bins of ν ≈ 93 has a relative
    error of about 1.25/√(180·ν/2) ≈ 1.4 % (std of σ); asserted within 5 %, 3.5 such errors."""
    sigma = 3e-6
    x = np.random.default_rng(11).normal(0.0, sigma, 25000)
    assert out_of_band_std(x, 2500.0) == pytest.approx(sigma, rel=0.05)


def test_a_tone_in_the_band_does_not_move_the_median():
    """A tone 100× the noise at 0.8 of Nyquist covers a few bins of the ~180: the floor stays
    within 2 % of the noise-only floor (a mean square would be 70× the noise)."""
    rng = np.random.default_rng(2)
    t = np.arange(25000) / 2500.0
    noise = rng.normal(0.0, 1.0, t.size)
    tone = 100.0 * np.sin(2 * np.pi * 1000.0 * t)
    assert out_of_band_std(noise + tone, 2500.0) == pytest.approx(out_of_band_std(noise, 2500.0), rel=0.02)
    # a tone below the band's edge (0.6 Nyquist = 750 Hz) moves it even less
    low = 100.0 * np.sin(2 * np.pi * 100.0 * t)
    assert out_of_band_std(noise + low, 2500.0) == pytest.approx(out_of_band_std(noise, 2500.0), rel=1e-3)


def test_short_record_uses_the_sample_differences():
    """Below 64 samples: sqrt(var(diff x)/2), white noise's std (diff doubles the variance)."""
    x = np.random.default_rng(1).normal(0.0, 1.0, 63)
    d = np.diff(x)
    assert out_of_band_std(x, 1000.0) == pytest.approx(math.sqrt(np.mean((d - d.mean()) ** 2) / 2), rel=1e-12)
    x64 = np.random.default_rng(1).normal(0.0, 1.0, 64)
    assert out_of_band_std(x64, 1000.0) == pytest.approx(welch_floor(x64, 1000.0), rel=1e-9)


def test_a_constant_record_has_the_floor():
    """No noise at all: 1e-12 of the largest |x| (not zero: the residuals are divided by it)."""
    assert out_of_band_std(np.full(30, -5.0), 1000.0) == pytest.approx(5e-12, rel=1e-12, abs=0)
    assert out_of_band_std(np.full(500, 2.0), 1000.0) == pytest.approx(2e-12, rel=1e-12, abs=0)
    assert out_of_band_std(np.zeros(30), 1000.0) == pytest.approx(1e-312, rel=1e-9, abs=0)
    assert out_of_band_std(np.zeros(500), 1000.0) == pytest.approx(1e-312, rel=1e-9, abs=0)


def data(n=100, ts=1e-3, **kw):
    t = np.arange(n) * ts
    kw.setdefault("signals", {"x1": np.sin(t)})
    kw.setdefault("speed_mps", 8.0)
    return Dataset(t, **kw)


def test_properties():
    d = data(n=101, ts=2e-3, signals={"x1": np.zeros(101), "force": np.ones(101)}, name="r")
    assert d.sample_period_s == pytest.approx(2e-3, rel=1e-12)
    assert d.duration_s == pytest.approx(0.2, rel=1e-12)
    assert d.quantities == ("x1", "force")
    assert isinstance(d.t_s, np.ndarray) and d.t_s.dtype == float
    assert d.signals["force"].dtype == float and d.fit_initial is True and d.initial is None


def test_inputs_become_float_arrays():
    """Lists and integers in, float arrays stored (the dataset is read as SI floats)."""
    d = Dataset(list(range(20)), {"x1": list(range(20)), "force": np.arange(20)}, 8.0)
    assert isinstance(d.t_s, np.ndarray) and d.t_s.dtype == np.float64
    assert all(isinstance(v, np.ndarray) and v.dtype == np.float64 for v in d.signals.values())
    assert d.sample_period_s == 1.0 and isinstance(d.sample_period_s, float)


def test_noise_given_or_estimated():
    rng = np.random.default_rng(4)
    x = rng.normal(0.0, 1.0, 4000)
    d = data(n=4000, ts=4e-4, signals={"x1": x, "x2": 2 * x}, noise={"x1": 0.25})
    assert d.noise_estimate("x1") == 0.25 and isinstance(d.noise_estimate("x1"), float)
    assert d.noise_estimate("x2") == pytest.approx(welch_floor(2 * x, 2500.0), rel=1e-9)
    # the given dict is copied: changing it later changes nothing
    given = {"x1": 0.5}
    d = data(signals={"x1": np.zeros(100)}, noise=given)
    given["x1"] = 9.0
    assert d.noise == {"x1": 0.5}


def test_operating_point_changes_only_what_is_given():
    base = NipParameters.default()
    p = data(speed_mps=7).operating_point(base)
    assert p.speed_mps == 7.0 and isinstance(p.speed_mps, float)
    assert (p.thickness_m, p.hold, p.nominal_force_N, p.nominal_penetration_m) == (
        base.thickness_m, base.hold, base.nominal_force_N, base.nominal_penetration_m)
    q = data(thickness_m=1.2e-3, hold="penetration", nominal_penetration_m=2e-4,
             nominal_force_N=5e4).operating_point(base)
    assert (q.thickness_m, q.hold, q.nominal_penetration_m, q.nominal_force_N) == (1.2e-3, "penetration", 2e-4, 5e4)
    with pytest.raises(FitError, match=r"^dataset 'r': operating point not valid: ") as exc:
        data(name="r", hold="sideways").operating_point(base)
    assert isinstance(exc.value.__cause__, ParameterError)


def test_sixteen_samples_and_uniform_steps():
    data(n=16)                                           # the least accepted
    with pytest.raises(FitError, match=r"^dataset 'a': t_s must be a 1-d array of at least 16 samples, "
                                       r"got shape \(15,\)$"):
        data(n=15, name="a", signals={"x1": np.zeros(15)})
    with pytest.raises(FitError, match=r"got shape \(2, 20\)$"):
        Dataset(np.zeros((2, 20)), {"x1": np.zeros(20)}, 8.0)
    t = np.arange(40) * 1e-3
    jitter = t.copy()
    jitter[20] += 0.9e-3 * 1e-3                          # a step 0.09 % off: uniform
    Dataset(jitter, {"x1": np.zeros(40)}, 8.0)
    bad = t.copy()
    bad[20] += 1.1e-3 * 1e-3                             # 0.11 % off: refused
    with pytest.raises(FitError, match=r"^dataset 'b': t_s must be finite, increasing and uniformly sampled "
                                       r"\(steps 0\.0009989 \.\. 0\.0010011 s\); resample the record first$"):
        Dataset(bad, {"x1": np.zeros(40)}, 8.0, name="b")
    for tt in (t[::-1].copy(), np.where(np.arange(40) == 5, np.nan, t), np.zeros(40)):
        with pytest.raises(FitError, match="uniformly sampled"):
            Dataset(tt, {"x1": np.zeros(40)}, 8.0)


def test_signal_refusals():
    with pytest.raises(FitError, match=r"^dataset 'c': no signals; give at least one of x1, x2, y, v1, v2, a1, "
                                       r"a2, force$"):
        data(name="c", signals={})
    with pytest.raises(FitError, match=r"^dataset 'c': unknown quantity 'x3'; known: x1, x2, y, v1, v2, a1, a2, "
                                       r"force$"):
        data(name="c", signals={"x3": np.zeros(100)})
    with pytest.raises(FitError, match=r"^dataset 'c': signal 'y' must be 100 finite samples, got shape \(99,\)$"):
        data(name="c", signals={"y": np.zeros(99)})
    x = np.zeros(100)
    x[7] = np.inf
    with pytest.raises(FitError, match=r"signal 'y' must be 100 finite samples, got shape \(100,\)$"):
        data(signals={"y": x})


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan, "1"])
def test_noise_refusals(bad):
    with pytest.raises(FitError, match=r"^dataset 'n': noise\['force'\] = .* must be a positive std in N$"):
        data(name="n", signals={"force": np.zeros(100)}, noise={"force": bad})


def test_noise_units_and_missing_signal():
    with pytest.raises(FitError, match=r"noise\['a2'\] = 0 must be a positive std in m/s\^2$"):
        data(signals={"a2": np.zeros(100)}, noise={"a2": 0})
    with pytest.raises(FitError, match=r"noise\['v1'\] = -1 must be a positive std in m/s$"):
        data(signals={"v1": np.zeros(100)}, noise={"v1": -1})
    with pytest.raises(FitError, match=r"^dataset 'm': noise given for 'x2', which is not among the signals$"):
        data(name="m", signals={"x1": np.zeros(100)}, noise={"x2": 1.0})
    d = data(signals={"x1": np.zeros(100)}, noise={"x1": 1})      # an int std is accepted
    assert d.noise_estimate("x1") == 1.0


@pytest.mark.parametrize("bad", [0.0, -8.0, math.inf, math.nan, "8", None])
def test_speed_refusals(bad):
    with pytest.raises(FitError, match=r"^dataset 's': speed_mps = .* must be > 0 \[m/s\]$"):
        data(name="s", speed_mps=bad)


def test_initial_state():
    d = data(initial=(1e-6, 0.0, -1e-6, 0.0), fit_initial=False)
    assert d.initial == (1e-6, 0.0, -1e-6, 0.0) and d.fit_initial is False
    data(speed_mps=1)                                     # an int speed is accepted
    for bad in ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, math.nan), (0.0,) * 5):
        with pytest.raises(FitError, match=r"^dataset 'i': initial = .* must be 4 finite numbers "
                                           r"\(x1 \[m\], v1 \[m/s\], x2 \[m\], v2 \[m/s\]\)$"):
            data(name="i", initial=bad)
    with pytest.raises(FitError, match=r"^dataset 'i': fit_initial=False needs the initial state \(initial=\.\.\.\)$"):
        data(name="i", fit_initial=False)
