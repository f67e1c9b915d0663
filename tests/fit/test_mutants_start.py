"""The modal start (nip_twin/fit/start.py) against independent references: the tests behind
its mutation score (docs/RELIABILITY.md "Mutation testing").

``root_distance`` against Jacobi's formula tr(D⁻¹D') = (det D)'/det D, with det D of
D(λ) = λ²M + λC + K − K_τ e^{−λτ} (docs/model.md eq. (20)) differentiated by a complex
central difference here, and its zero at the characteristic roots of
nip_twin.analysis.stability.rightmost (another algorithm: the roots' own solver);
``measured_modes`` on records of damped cosines of known λ (the matrix pencil's error
at a signal-to-noise of 10⁴ over 0.4 s, asserted at 0.05 1/s and 0.05 rad/s);
``modal_start`` on a record whose modes are the twin's roots at k1 × 1.1 (rightmost's), from
the base: it moves k1 there. No fixture (each test builds its records; ~1 s in all).
"""
import cmath
import math

import numpy as np
import pytest

from nip_twin.analysis.stability import rightmost
from nip_twin.fit import start as S
from nip_twin.fit.dataset import Dataset
from nip_twin.model import linear_system
from nip_twin.params import NipParameters

BASE = NipParameters.default()
FS = 2500.0


def jacobi_step(lam, p, h=1e-3):
    m, c, k, kt = linear_system(p)

    def det(z):
        return np.linalg.det(z * z * m + z * c + k - kt * cmath.exp(-z * p.delay_s))

    ddet = (det(lam + h) - det(lam - h)) / (2 * h)
    return det(lam) / ddet


@pytest.mark.parametrize("lam", [-2 + 280j, -1.0 + 521.0j, 0.5 + 100j, -30 + 700j])
def test_root_distance_is_the_newton_step(lam):
    assert S.root_distance(lam, BASE) == pytest.approx(jacobi_step(lam, BASE), rel=1e-6)
    q = BASE.replace(relaxation_fraction=0.3, speed_mps=6.0, nip_damping_Ns_per_m=5.0)
    assert S.root_distance(lam, q) == pytest.approx(jacobi_step(lam, q), rel=1e-6)


def test_root_distance_vanishes_at_the_roots():
    for r in rightmost(BASE, 3):
        lam = complex(r.value)
        d = S.root_distance(lam, BASE)
        assert abs(d) < 1e-9
        # near a simple root: λ − root to first order
        assert S.root_distance(lam + 0.01 + 0.02j, BASE) == pytest.approx(0.01 + 0.02j, rel=2e-2)
    assert isinstance(S.root_distance(-1 + 300j, BASE), complex)


def record(modes, n=1000, noise=1e-10, quantity="x1", seed=0, fs=FS, **kw):
    t = np.arange(n) / fs
    x = sum(a * np.exp(lam.real * t) * np.cos(lam.imag * t + ph) for lam, a, ph in modes)
    x = x + noise * np.random.default_rng(seed).normal(size=n) + 1e-6      # an offset: removed
    sig = {quantity: x}
    sig.update(kw.pop("signals", {}))
    return Dataset(t, sig, BASE.speed_mps, noise={q: noise for q in sig}, **kw)


def test_measured_modes_of_two_damped_cosines():
    true = [complex(-2.0, 2 * math.pi * 45.0), complex(-5.0, 2 * math.pi * 130.0)]
    ds = record([(true[0], 1e-6, 0.3), (true[1], 0.25e-6, 1.0)])
    modes = S.measured_modes(ds)                        # the whole 0.4 s (shorter than window_s)
    assert len(modes) == 2
    (l0, wr0, wi0, q0), (l1, wr1, wi1, q1) = modes
    assert q0 == q1 == "x1"
    assert abs(l0.real - true[0].real) < 0.05 and abs(l0.imag - true[0].imag) < 0.05
    assert abs(l1.real - true[1].real) < 0.05 and abs(l1.imag - true[1].imag) < 0.05
    # weights 0.05 1/s and 2π·0.01 rad/s for the strongest, × √(A_max/A) for the other (A ratio 4)
    assert (wr0, wi0) == pytest.approx((0.05, 2 * math.pi * 0.01), rel=1e-12)
    # the amplitude ratio is measured over the window (the 130 Hz mode's decay: fitted amplitude)
    assert wr1 / 0.05 == pytest.approx(wi1 / (2 * math.pi * 0.01), rel=1e-12)
    assert wr1 / 0.05 == pytest.approx(2.0, rel=0.02)


def test_measured_modes_band_and_signal_order():
    """Only 20–200 Hz: a 10 Hz and a 230 Hz mode are left out; y is read before x1; at most 4."""
    modes = [(complex(-1.0, 2 * math.pi * f), 1e-6, 0.0) for f in (10.0, 230.0, 50.0, 70.0, 90.0, 110.0, 150.0)]
    ds = record(modes, quantity="y", signals={"x1": np.zeros(1000)})
    got = S.measured_modes(ds, rank=16)
    assert [m[3] for m in got] == ["y"] * 4
    f = sorted(m[0].imag / (2 * math.pi) for m in got)
    assert all(40 < x < 160 for x in f) and len(f) == 4
    # the band's edges are parameters
    for f, kw in ((230.0, {"freq_max_Hz": 240.0}), (15.0, {"freq_min_Hz": 10.0})):
        one = record([(complex(-1.0, 2 * math.pi * f), 1e-6, 0.0)])
        assert S.measured_modes(one) == []
        (lam, *_), = S.measured_modes(one, **kw)
        assert abs(lam - complex(-1.0, 2 * math.pi * f)) < 0.05
    order = S.MODE_SIGNAL_ORDER
    assert order == ("y", "x1", "x2", "force", "a1", "a2", "v1", "v2")


def test_measured_modes_window_and_noise():
    """The window is the record's first window_s: a mode that starts after it is not seen.
    A pole is kept where its amplitude A stands 5σ above the noise, A √(n/2) > 5σ: a pure
    100 Hz cosine of 1 µm over n = 1000 samples at 1 kHz is kept at σ 2 % below 1 µm·√500/5,
    not 2 % above (a pure tone: the fitted amplitude is 1 µm exactly)."""
    lam = complex(-1.0, 2 * math.pi * 60.0)
    t = np.arange(1300) / 1000.0                        # 1 kHz: no decimation
    x = np.where(t > 1.05, 1e-6 * np.cos(lam.imag * t), 0.0) + 1e-10 * np.random.default_rng(1).normal(size=t.size)
    ds = Dataset(t, {"x1": x}, BASE.speed_mps, noise={"x1": 1e-10})
    assert S.measured_modes(ds) == []                   # the default window, 1 s
    assert len(S.measured_modes(ds, window_s=1.29)) >= 1
    t = np.arange(1000) / 1000.0
    x = 1e-6 * np.cos(2 * math.pi * 100.0 * t + 0.3)
    edge = 1e-6 * math.sqrt(500) / 5
    assert len(S.measured_modes(Dataset(t, {"x1": x}, 8.0, noise={"x1": 0.98 * edge}))) == 1
    assert S.measured_modes(Dataset(t, {"x1": x}, 8.0, noise={"x1": 1.02 * edge})) == []


def test_measured_modes_short_and_decimated():
    """A record at 10 kHz is decimated to ~1 kHz (factor 10) and still finds its mode; a
    window of fewer than 48 samples after decimation gives none."""
    lam = complex(-3.0, 2 * math.pi * 80.0)
    ds = record([(lam, 1e-6, 0.2)], n=4000, fs=10000.0)
    (l0, *_), = S.measured_modes(ds)
    assert abs(l0 - lam) < 0.1
    short = record([(lam, 1e-6, 0.2)], n=470, fs=10000.0)       # 47 samples after decimation by 10
    assert S.measured_modes(short) == []
    ok = record([(lam, 1e-6, 0.2)], n=480, fs=10000.0)
    assert len(S.measured_modes(ok)) == 1


def test_modal_start_moves_to_the_measured_roots():
    """A record whose two modes (45 Hz roll, 83 Hz nip) are the twin's roots at k1 × 1.1:
    from the base, k1 comes within 1 % of 1.1 × base (the prior pulls towards the base by
    ~(0.1/0.5)² against modes weighted at 0.05 1/s)."""
    truth = BASE.replace(stiffness1_N_per_m=1.1 * BASE.stiffness1_N_per_m)
    roots = [complex(r.value) for r in rightmost(truth, 2)]
    ds = record([(roots[0], 1e-6, 0.0), (roots[1], 1e-6, 0.5)])
    u, info = S.modal_start([ds], BASE, ["stiffness1_N_per_m"])
    assert math.exp(u[0]) == pytest.approx(truth.stiffness1_N_per_m, rel=1e-2)
    assert len(info["modes"]) == 2 and info["cost"] >= 0
    for r, lam, before, after in info["modes"]:
        assert r == 0 and abs(after) < abs(before)
        assert before == pytest.approx(S.root_distance(lam, BASE), rel=1e-12)


def test_modal_start_without_modes():
    t = np.arange(1000) / 1000.0
    ds = Dataset(t, {"x1": 1e-6 * np.cos(2 * math.pi * 100.0 * t)}, 8.0, noise={"x1": 1e-5})   # below 5σ
    u, info = S.modal_start([ds], BASE, ["mass1_kg", "relaxation_fraction"])
    assert u == pytest.approx([math.log(BASE.mass1_kg), math.log(0.02 / 0.98)], rel=1e-14)
    assert info["modes"] == [] and math.isnan(info["cost"])
    u, info = S.modal_start([record([(complex(-2, 300), 1e-6, 0.0)])], BASE, [])
    assert u.size == 0 and info["modes"] == []


def objective(u, datasets, base, free, w_u=0.5, f=3.0):
    """The start's cost as least_squares minimises it: every residual (each mode's Re δ/w_σ
    and Im δ/w_ω, each prior term (u − u0)/w_u) through the Cauchy loss f² ln(1 + (r/f)²),
    f = 3 — written out here from root_distance (checked above) and the measured modes.
    (The module docstring writes ρ over a mode's two terms together and the prior outside
    the loss; the code applies the loss to each residual, the prior's included.)"""
    from nip_twin.fit import coordinates as C

    modes = [(r, m) for r, d in enumerate(datasets) for m in S.measured_modes(d)]
    u0 = np.array([C.to_fit(n, getattr(base, n)) for n in free])
    res = []
    for r, (lam, wr, wi, _) in modes:
        d = S.root_distance(lam, C.apply(datasets[r].operating_point(base), free, u))
        res += [d.real / wr, d.imag / wi]
    res = np.concatenate([res, (np.asarray(u) - u0) / w_u])
    return float(np.sum(f * f * np.log1p((res / f) ** 2)))


def test_modal_start_is_the_objective_s_minimum():
    """c_e fitted to the nip mode (and a delay root) of c_e = 0.06 from the base's 0.02: the
    prior and the modes pull apart, and the start is where the written-out objective is
    stationary: its slope there below 1e-4 of the slope 0.01 away (measured 4e-10; a prior
    width of 1.5 instead of 0.5 leaves 2.6e-2)."""
    truth = BASE.replace(relaxation_fraction=0.06)
    roots = [complex(r.value) for r in rightmost(truth, 2)]
    ds = record([(roots[0], 1e-6, 0.0), (roots[1], 1e-6, 0.5)])
    u, info = S.modal_start([ds], BASE, ["relaxation_fraction"])
    args = ([ds], BASE, ["relaxation_fraction"])

    def slope(x, h=1e-5):
        return (objective(x + h, *args) - objective(x - h, *args)) / (2 * h)

    assert abs(slope(u)) < 1e-4 * min(abs(slope(u + 0.01)), abs(slope(u - 0.01)))
    assert info["cost"] == pytest.approx(0.5 * objective(u, *args), rel=1e-9)


def test_measured_modes_edges():
    """A 20.5 Hz mode is in the band (from 20 Hz); a decay rate of 99.5 1/s is kept, 100.5 not."""
    t = np.arange(1000) / 1000.0
    ds = Dataset(t, {"x1": 1e-6 * np.exp(-0.5 * t) * np.cos(2 * math.pi * 20.5 * t)}, 8.0, noise={"x1": 1e-12})
    (lam, *_), = S.measured_modes(ds)
    assert abs(lam.imag / (2 * math.pi) - 20.5) < 0.01
    for rate, kept in ((99.5, True), (100.5, False)):
        x = 1e-6 * np.exp(-rate * t) * np.cos(2 * math.pi * 60.0 * t)
        got = S.measured_modes(Dataset(t, {"x1": x}, 8.0, noise={"x1": 1e-13}))
        assert (len(got) == 1 and abs(got[0][0].real + rate) < 0.5) is kept


def test_the_noise_test_after_decimation():
    """At 2.5 kHz the window is decimated by 2 (to 1250 Hz ≥ 5 × 200 Hz); the noise level is
    taken √2 larger (the decimated noise is no larger per sample): a pure 100 Hz tone of
    1 µm over 500 decimated samples is kept below σ = 1 µm·√250/(5√2), not above (±2 %)."""
    t = np.arange(1000) / FS
    x = 1e-6 * np.cos(2 * math.pi * 100.0 * t + 0.3)
    edge = 1e-6 * math.sqrt(250) / (5 * math.sqrt(2))
    assert len(S.measured_modes(Dataset(t, {"x1": x}, 8.0, noise={"x1": 0.98 * edge}))) == 1
    assert S.measured_modes(Dataset(t, {"x1": x}, 8.0, noise={"x1": 1.02 * edge})) == []


def test_modal_start_s_window():
    """A mode that starts after 1.05 s: the default window (1 s) does not see it, a window of
    1.29 s does (with spurious poles of the onset beside it) — modal_start passes its window on."""
    t = np.arange(1300) / 1000.0
    lam = complex(-1.0, 2 * math.pi * 60.0)
    x = np.where(t > 1.05, 1e-6 * np.cos(lam.imag * t), 0.0) + 1e-6 * np.exp(-2 * t) * np.cos(2 * math.pi * 45 * t)
    ds = Dataset(t, {"x1": x}, BASE.speed_mps, noise={"x1": 1e-12})
    assert len(S.modal_start([ds], BASE, ["stiffness1_N_per_m"])[1]["modes"]) == 1
    assert len(S.modal_start([ds], BASE, ["stiffness1_N_per_m"], window_s=1.29)[1]["modes"]) > 1
