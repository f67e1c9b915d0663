"""nip_twin/estimators/regression.py on a log-envelope that is not a line: the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing").

An exact exponential gives the exact slope whatever the weights (the module docstring), so the
forgetting factor is checked here on a broken line: the estimate is the weighted least-squares
slope with weights e^(−age/tau_s), computed independently with numpy's weighted polyfit.
"""
import math

import numpy as np
import pytest

from nip_twin.estimators.regression import LogEnvelopeRegression

FS, TAU = 1000.0, 0.5


def _broken_line():
    t = 2.0 + np.arange(2500) / FS
    L = np.where(t < 3.0, 0.7 * (t - 2.0), 0.7 + (-1.2) * (t - 3.0)) + math.log(3e-6)
    return t, L


def _weighted_slope(t, L, n):
    """Slope of the line through the first n points, weights (1 − λ) λ^(n−1−i), λ = e^(−h/τ)."""
    lam = math.exp(-1.0 / (FS * TAU))
    w = lam ** np.arange(n - 1, -1, -1.0)
    return np.polyfit(t[:n], L[:n], 1, w=np.sqrt(w))[0]


@pytest.mark.parametrize("n", [300, 1000, 1200, 1700, 2500])
def test_slope_is_the_exponentially_weighted_least_squares_line(n):
    t, L = _broken_line()
    reg = LogEnvelopeRegression(FS, TAU)
    for ti, Li in zip(t[:n].tolist(), L[:n].tolist()):
        reg.step(ti, Li)
    assert reg.sigma() == pytest.approx(_weighted_slope(t, L, n), rel=1e-7, abs=1e-9)
    blk = LogEnvelopeRegression(FS, TAU)
    out = blk.block(t[:n], L[:n], trace=True)
    assert out.dtype == np.float64 and math.isnan(out[0])
    assert out[-1] == pytest.approx(reg.sigma(), rel=1e-9, abs=1e-12)


def test_block_without_trace_returns_nothing():
    t, L = _broken_line()
    reg = LogEnvelopeRegression(FS, TAU)
    assert reg.block(t, L, trace=False) is None
    assert reg.sigma() == pytest.approx(_weighted_slope(t, L, t.size), rel=1e-7, abs=1e-9)


def test_a_first_block_of_one_sample():
    """The sums may start with a block of a single point (a monitor's first message can hold
    one sample): no error, and the slope after the rest is the weighted least-squares line's."""
    t, L = _broken_line()
    reg = LogEnvelopeRegression(FS, TAU)
    first = reg.block(t[:1], L[:1], trace=True)
    assert first.shape == (1,) and math.isnan(first[0])
    reg.block(t[1:1200], L[1:1200], trace=False)
    assert reg.sigma() == pytest.approx(_weighted_slope(t, L, 1200), rel=1e-7, abs=1e-9)
