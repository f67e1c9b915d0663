"""nip_twin/estimators/noise.py against closed forms and sums written out here: the tests behind
its mutation score (docs/RELIABILITY.md "Mutation testing").

References: the order-6 Butterworth high-pass's |H(f)|² = 1/(1 + (tan(πf_n/fs)/tan(πf/fs))¹²)
(bilinear transform; integrated on a fine grid by numpy's trapezoid: ~1e-7 relative here, asserted
at 1e-5 — the module's own 2^15-point midpoint sum differs from the integral by less);
the band-pass's |H|² from scipy's sosfreqz on that grid (another grid and rule than the module's);
the normalised exponential mean square r/g = Σ λ^{n−k} v_k² / Σ λ^{n−k} summed directly; the
relative variance of floor² as fs Σ w_k² / B_dof over the normalised weights w_k = λ^k / Σ λ^j.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import math

import numpy as np
import pytest
from scipy import signal

from nip_twin.estimators import noise as N

FS, EDGE, TAU = 2500.0, 500.0, 0.2
BP = signal.butter(2, [30.0, 200.0], "bandpass", fs=FS, output="sos")
GRID = np.linspace(1e-6, FS / 2, 400001)


def _floor():
    return N.NoiseFloor(FS, EDGE, TAU, BP)


def _hp2():
    r = np.tan(np.pi * EDGE / FS) / np.tan(np.pi * GRID / FS)
    return 1.0 / (1.0 + r ** 12)


def test_noise_bandwidths():
    nf = _floor()
    hp2 = _hp2()
    bp2 = np.abs(signal.sosfreqz(BP, worN=GRID, fs=FS)[1]) ** 2
    b_hp = np.trapezoid(hp2, GRID)
    b_bp = np.trapezoid(bp2, GRID)
    assert nf.bandwidth_hp_Hz == pytest.approx(b_hp, rel=1e-5)
    assert nf.bandwidth_bp_Hz == pytest.approx(b_bp, rel=1e-5)
    assert nf.bp_fourth_ratio == pytest.approx(np.trapezoid(bp2 ** 2, GRID) / b_bp, rel=1e-5)
    assert nf.dof_bandwidth_Hz == pytest.approx(b_hp ** 2 / np.trapezoid(hp2 ** 2, GRID), rel=1e-5)
    assert nf.scale == pytest.approx(2 * b_bp / b_hp, rel=1e-5)


def test_highpass_is_an_order_6_butterworth_at_the_edge():
    nf = _floor()
    f = np.array([100.0, 400.0, EDGE, 800.0, 1200.0])
    got = np.abs(signal.sosfreqz(nf.highpass.sos, worN=f, fs=FS)[1]) ** 2
    r = np.tan(np.pi * EDGE / FS) / np.tan(np.pi * f / FS)
    assert got == pytest.approx(1.0 / (1.0 + r ** 12), rel=1e-9, abs=1e-15)
    assert nf.highpass.sos.shape == (3, 6)


def test_forgetting_constants():
    nf = _floor()
    assert nf.lam == pytest.approx(math.exp(-1 / (FS * TAU)), rel=1e-15)
    assert nf.b == pytest.approx(1 - nf.lam, rel=1e-12)
    assert nf.tau_s == TAU and nf.fs == FS


def _direct(v, lam):
    """r/g after each sample: Σ λ^{n−k} v_k² / Σ λ^{n−k}."""
    out = []
    for n in range(v.size):
        w = lam ** np.arange(n, -1, -1.0)
        out.append(np.sum(w * v[:n + 1] ** 2) / np.sum(w))
    return np.array(out)


def test_step_and_block_are_the_normalised_mean_square():
    v = np.random.default_rng(3).standard_normal(300)
    nf = _floor()
    assert nf.floor2 == 0.0                                    # before the first sample
    ref = nf.scale * _direct(v, nf.lam)
    got = [nf.step(x) for x in v[:100]]
    assert got == pytest.approx(ref[:100], rel=1e-12)
    assert nf.floor2 == pytest.approx(ref[99], rel=1e-12)
    blk = nf.block(v[100:])                                     # continues where step stopped
    assert blk == pytest.approx(ref[100:], rel=1e-12)
    assert nf.floor2 == pytest.approx(ref[-1], rel=1e-12)
    nf.step(v[0])                                               # and step after a block
    assert nf.floor2 == pytest.approx(nf.scale * _direct(np.r_[v, v[0]], nf.lam)[-1], rel=1e-12)
    nf.reset()
    assert nf.floor2 == 0.0
    assert nf.block(v[:50]) == pytest.approx(ref[:50], rel=1e-12)


def test_floor_of_white_noise():
    """White noise s: floor² → 2 s² B_bp / (fs/2) (the module docstring), within the estimate's
    own relative standard deviation sqrt(relative_variance) (~0.1 here): asserted at 4 of them,
    averaged over the last tau_n of a 3 s record."""
    s = 0.3
    nf = _floor()
    x = s * np.random.default_rng(8).standard_normal(int(3 * FS))
    nf.start(float(x[0]))
    f2 = nf.block(nf.highpass.block(x))
    expect = 2 * s * s * nf.bandwidth_bp_Hz / (FS / 2)
    tol = 4 * math.sqrt(nf.relative_variance)
    assert 0.05 < math.sqrt(nf.relative_variance) < 0.2
    assert f2[-1] == pytest.approx(expect, rel=tol)


def test_relative_variance_at_an_age():
    nf = _floor()
    hp2 = _hp2()
    b_dof = np.trapezoid(hp2, GRID) ** 2 / np.trapezoid(hp2 ** 2, GRID)
    for age in (0.0, 0.01, 0.1, 0.5):
        k = int(round(age * FS)) + 1                       # samples since the start
        w = nf.lam ** np.arange(k)
        w = w / w.sum()
        assert float(nf.relative_variance_at(age)) == pytest.approx(FS * np.sum(w * w) / b_dof, rel=1e-5), age
    # the steady state: fs b / (2 (1 + λ)) ... ~ 1/(4 τ) over B_dof, and arrays in, arrays out
    assert nf.relative_variance == pytest.approx(FS * nf.b / (1 + nf.lam) / b_dof, rel=1e-5)
    assert nf.relative_variance == pytest.approx(float(nf.relative_variance_at(1e3)), rel=1e-12)
    assert nf.relative_variance_at(np.array([0.0, 0.5])).shape == (2,)


def test_start_sets_the_highpass_at_rest_on_a_constant():
    nf = _floor()
    nf.start(3.0)
    out = nf.highpass.block(np.full(200, 3.0))
    assert np.max(np.abs(out)) < 1e-12
