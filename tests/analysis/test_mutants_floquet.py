"""nip_twin/analysis/floquet.py's helpers against their definitions: the tests behind its mutation
score beside the orbit tests (docs/RELIABILITY.md "Mutation testing").

Lagrange interpolation on q nodes is exact for polynomials of degree < q; the two-sided Fourier
coefficients of a trigonometric polynomial sampled on a grid are its coefficients; the
multipliers e^{λT} are listed once each with their conjugates, largest first.

Function-scoped (no fixtures): mutmut maps a test to the functions called while it runs.
"""
import cmath
import math

import numpy as np
import pytest

from nip_twin.analysis import floquet as FQ


@pytest.mark.parametrize("q", [2, 4, 6])
@pytest.mark.parametrize("frac", [0.0, 0.3, 0.99])
def test_lagrange_weights_interpolate_polynomials_exactly(q, frac):
    nodes, w = FQ._lagrange_weights(frac, q)
    assert nodes.dtype.kind == "i" and nodes.tolist() == list(range(-q // 2 + 1, q // 2 + 1))
    for deg in range(q):
        coef = np.random.default_rng(deg).standard_normal(deg + 1)
        assert np.dot(w, np.polyval(coef, nodes)) == pytest.approx(np.polyval(coef, frac), rel=1e-12, abs=1e-12)
    # degree q is not exact (unless at a node): the weights are the q-point ones
    if frac not in nodes:
        assert abs(np.dot(w, nodes.astype(float) ** q) - frac ** q) > 1e-6


def test_toeplitz_coefficients_of_a_trigonometric_polynomial():
    n_grid, n = 32, 4
    theta = 2 * np.pi * np.arange(n_grid) / n_grid
    g = {-3: 0.5 - 0.2j, -1: 1.5j, 0: 2.0, 2: -0.7 + 0.1j, 4: 0.25}
    values = sum(c * np.exp(1j * m * theta) for m, c in g.items())
    got = FQ._toeplitz_coeffs(values, n)
    assert got.shape == (2 * n + 1,)
    for m in range(-n, n + 1):
        assert got[m + n] == pytest.approx(g.get(m, 0.0), abs=1e-14)


def test_collect_lists_each_multiplier_once_largest_first():
    T = 0.01
    lams = [complex(-5.0, 300.0),            # a complex pair: μ and its conjugate
            complex(-20.0, 0.0),             # real
            complex(-5.0, 300.0) + 1e-9,     # the same as the first within 1e-7: dropped
            complex("nan"),                  # Newton did not converge: skipped
            complex(1.0, 0.0)]               # |μ| > 1
    out = FQ._collect(lams, T)
    mu = cmath.exp(complex(-5.0, 300.0) * T)
    expect = [cmath.exp(1.0 * T), mu, mu.conjugate(), math.exp(-20.0 * T)]
    assert len(out) == 4
    assert np.abs(out).tolist() == pytest.approx(sorted(np.abs(expect), reverse=True), rel=1e-12)
    for e in expect:
        assert np.min(np.abs(out - e)) < 1e-12
    # a root whose multiplier is real to 1e-9 is listed once
    out2 = FQ._collect([complex(-3.0, 1e-12)], T)
    assert len(out2) == 1
    # two multipliers 2e-7 apart are two
    out3 = FQ._collect([complex(-3.0, 0.0), complex(-3.0 + 2e-5, 0.0)], T)
    assert len(out3) == 2
