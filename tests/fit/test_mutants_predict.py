"""The fitted plant's stability with uncertainty (nip_twin/fit/predict.py): the tests behind
its mutation score (docs/RELIABILITY.md "Mutation testing").

The helpers against their docstrings' rules worked by hand (central quantile intervals,
matching a draw's crossing to the nominal one of the same direction within half the gap,
the nearest stable speed 10 % of a window inside it); the prediction of a fit whose
covariance is negligible (1e-16 in fit coordinates: every draw is the fitted plant to
1e-8) against nip_twin.analysis.stability run here on the fitted parameters (rightmost,
thickness_crossings, speed_crossings, stability_chart): every interval collapses onto the
value, every crossing is found in every draw. Narrow search ranges (one thickness crossing,
two speed crossings, n_grid 20) keep each evaluation ~0.2 s. No fixture.
"""
import math
import types

import numpy as np
import pytest

from nip_twin.analysis.stability import rightmost, speed_crossings, stability_chart, thickness_crossings
from nip_twin.fit import predict as Pr
from nip_twin.fit.identifiability import Verdict
from nip_twin.fit.result import FitResult
from nip_twin.params import NipParameters

BASE = NipParameters.default()
S_RANGE = (0.93e-3, 1.05e-3)
V_RANGE = (8.0, 8.45)


def fitted(cov=1e-16, params=BASE):
    free = ("stiffness1_N_per_m",)
    u = np.array([math.log(params.stiffness1_N_per_m)])
    return FitResult(free=free, u=u, covariance=np.array([[cov]]), base=params, params=params, operating_points=[],
                     initial_states=[], residual_rms=[], noise=[], singular_values=np.ones(1),
                     singular_vectors=np.eye(1), verdicts={"stiffness1_N_per_m": Verdict("determined", 0.0)},
                     cost=0.0, n_residuals=10, nfev=1, njev=1, time_s=0.0, stages=[], modal_start={}, start_u=u)


def test_interval():
    d = np.arange(101, dtype=float)
    assert Pr._interval(3.0, d, 0.9) == pytest.approx({"value": 3.0, "low": 5.0, "high": 95.0}, rel=1e-12)
    assert Pr._interval(3.0, list(d) + [math.nan, math.inf], 0.5) == pytest.approx(
        {"value": 3.0, "low": 25.0, "high": 75.0}, rel=1e-12)
    out = Pr._interval(2, [math.nan], 0.95)
    assert out["value"] == 2.0 and math.isnan(out["low"]) and math.isnan(out["high"])


def crossing(value, direction, f=80.0):
    return types.SimpleNamespace(value=value, direction=direction, frequency_Hz=f)


def test_match():
    nominal = [crossing(1.0, 1), crossing(2.0, -1), crossing(3.0, 1)]
    found = [crossing(1.3, 1, 81.0), crossing(1.2, -1), crossing(0.9, 1, 79.0), crossing(2.6, -1),
             crossing(3.49, 1, 90.0)]
    out = Pr._match(nominal, found)
    # 1.0: the nearest same-direction is 0.9 (1.3 is further); 2.0: 2.6 is beyond half the gap
    # (0.5) and 1.2 too; 3.0: 3.49 within 0.5
    assert out[0] == (0.9, 79.0) and out[2] == (3.49, 90.0)
    assert all(math.isnan(x) for x in out[1])
    # a lone nominal crossing: any same-direction draw crossing matches (infinite gap)
    assert Pr._match([crossing(5.0, -1)], [crossing(50.0, -1, 7.0)]) == [(50.0, 7.0)]
    assert all(math.isnan(x) for x in Pr._match([crossing(5.0, -1)], [crossing(5.0, 1)])[0])


def test_nearest_speed():
    assert Pr._nearest_speed(3.0, True, []) == 3.0
    assert math.isnan(Pr._nearest_speed(3.0, False, []))
    # windows (1, 2) and (5, 6): candidates 1.9 and 5.1, the nearer to 3 is 1.9
    assert Pr._nearest_speed(3.0, False, [[1.0, 2.0], [5.0, 6.0]]) == pytest.approx(1.9, rel=1e-15)
    assert Pr._nearest_speed(4.0, False, [[1.0, 2.0], [5.0, 6.0]]) == pytest.approx(5.1, rel=1e-15)
    # inside a window but unstable (a window's edge): moved 10 % inside
    assert Pr._nearest_speed(5.05, False, [[5.0, 6.0]]) == pytest.approx(5.1, rel=1e-15)
    assert Pr._nearest_speed(5.95, False, [[5.0, 6.0]]) == pytest.approx(5.9, rel=1e-15)


def test_windows_against_the_chart():
    cross, windows = Pr._windows(BASE, *V_RANGE, 20)
    ref = speed_crossings(BASE, *V_RANGE, 20)
    assert [c.value for c in cross] == [c.value for c in ref]
    edges = [V_RANGE[0]] + [c.value for c in ref] + [V_RANGE[1]]
    counts = stability_chart(BASE, [0.5 * (a + b) for a, b in zip(edges[:-1], edges[1:])], [BASE.thickness_m])[0]
    want = [[a, b] for a, b, n in zip(edges[:-1], edges[1:], counts) if n == 0]
    assert windows == want and len(want) == 1


def test_prediction_of_a_sharp_fit():
    r = fitted()
    pr = Pr.predict_with_uncertainty(r, speed_range_mps=V_RANGE, thickness_range_m=S_RANGE, n_samples=2, n_grid=20)
    assert (pr.speed_mps, pr.thickness_m, pr.level, pr.n_samples) == (BASE.speed_mps, BASE.thickness_m, 0.95, 2)
    assert pr.probability_stable == 1.0
    lam = rightmost(BASE, 1)[0]
    assert pr.rightmost_root_real_per_s["value"] == pytest.approx(lam.real, rel=1e-12)
    assert pr.rightmost_root_frequency_Hz["value"] == pytest.approx(abs(lam.imag) / (2 * math.pi), rel=1e-12)
    for iv in (pr.rightmost_root_real_per_s, pr.rightmost_root_frequency_Hz):
        assert iv["low"] == pytest.approx(iv["value"], rel=1e-6) and iv["high"] == pytest.approx(iv["value"], rel=1e-6)
    tc = thickness_crossings(BASE, *S_RANGE, 20)
    assert len(pr.critical_thicknesses) == len(tc) == 1
    c = pr.critical_thicknesses[0]
    assert c["value_m"] == pytest.approx(tc[0].value, rel=1e-9) and c["direction"] == tc[0].direction
    assert c["frequency_Hz"] == pytest.approx(tc[0].frequency_Hz, rel=1e-9)
    assert c["low_m"] == pytest.approx(c["value_m"], rel=1e-6) and c["high_m"] == pytest.approx(c["value_m"], rel=1e-6)
    assert c["frequency_low_Hz"] == pytest.approx(c["frequency_Hz"], rel=1e-6)
    assert c["frequency_high_Hz"] == pytest.approx(c["frequency_Hz"], rel=1e-6)
    assert c["found_fraction"] == 1.0
    assert pr.critical_thickness_m == {"value": c["value_m"], "low": c["low_m"], "high": c["high_m"]}
    assert pr.chatter_frequency_Hz == {"value": c["frequency_Hz"], "low": c["frequency_low_Hz"],
                                       "high": c["frequency_high_Hz"]}
    sc = speed_crossings(BASE, *V_RANGE, 20)
    (w,) = pr.stable_speed_windows_mps
    assert w["low"]["value"] == pytest.approx(sc[0].value, rel=1e-12)
    assert w["high"]["value"] == pytest.approx(sc[1].value, rel=1e-12)
    assert w["low"]["low"] == pytest.approx(sc[0].value, rel=1e-6) and w["high"]["high"] == pytest.approx(
        sc[1].value, rel=1e-6)
    assert pr.speed_search_range_mps == list(V_RANGE) and pr.thickness_search_range_m == list(S_RANGE)
    assert pr.nearest_stable_speed_mps == {"value": BASE.speed_mps, "low": BASE.speed_mps, "high": BASE.speed_mps}
    assert pr.as_dict()["probability_stable"] == 1.0


def test_prediction_at_another_operating_point_and_a_bound_edge():
    """at: an unstable speed (8.05 m/s, below the window that starts at the 8.095 crossing):
    probability 0, the nearest stable speed 10 % of the window inside it; a window ending at
    the search bound has value = low = high = the bound."""
    r = fitted()
    at = BASE.replace(speed_mps=8.05)
    pr = Pr.predict_with_uncertainty(r, speed_range_mps=(8.0, 8.3), thickness_range_m=S_RANGE, n_samples=2,
                                     n_grid=20, at=at, level=0.5)
    assert pr.speed_mps == 8.05 and pr.probability_stable == 0.0 and pr.level == 0.5
    sc = speed_crossings(at, 8.0, 8.3, 20)
    (w,) = pr.stable_speed_windows_mps
    assert w["high"] == {"value": 8.3, "low": 8.3, "high": 8.3}
    a = sc[0].value
    assert pr.nearest_stable_speed_mps["value"] == pytest.approx(a + 0.1 * (8.3 - a), rel=1e-12)


def test_no_thickness_crossing():
    pr = Pr.predict_with_uncertainty(fitted(), speed_range_mps=V_RANGE, thickness_range_m=(0.99e-3, 1.01e-3),
                                     n_samples=2, n_grid=20)
    assert pr.critical_thicknesses == []
    assert all(math.isnan(x) for x in pr.critical_thickness_m.values())
    assert all(math.isnan(x) for x in pr.chatter_frequency_Hz.values())


@pytest.mark.parametrize("n", [1, 0, 2.0, "3", None])
def test_bad_sample_counts(n):
    with pytest.raises(ValueError, match=rf"^n_samples = {n!r} must be an integer >= 2$"):
        Pr.predict_with_uncertainty(fitted(), n_samples=n)


@pytest.mark.parametrize("level", [0.0, 1.0, -0.1, 2.0])
def test_bad_levels(level):
    with pytest.raises(ValueError, match=rf"^level = {level!r} must be in \(0, 1\)$"):
        Pr.predict_with_uncertainty(fitted(), level=level)


def test_unstable_fraction():
    """Two parameter sets, one stable at the grid point and one not: 0.5 where they differ."""
    speeds, thick = [8.05, 8.2], [BASE.thickness_m]
    a, b = BASE, BASE.replace(relaxation_fraction=0.3)
    ca = np.asarray(stability_chart(a, speeds, thick)) > 0
    cb = np.asarray(stability_chart(b, speeds, thick)) > 0
    out = Pr.unstable_fraction([a, b], speeds, thick)
    assert out.shape == (1, 2)
    assert np.array_equal(out, (ca.astype(float) + cb) / 2)
    assert not np.array_equal(ca, cb)
    # the fit's draws (negligible spread): the fitted plant's chart, at its operating point or another
    p = Pr.unstable_probability(fitted(), speeds, thick, n_samples=3)
    assert np.array_equal(p, ca.astype(float))
    at = BASE.replace(thickness_m=1.1e-3)
    p = Pr.unstable_probability(fitted(), speeds, [1.1e-3], n_samples=2, at=at)
    assert np.array_equal(p, (np.asarray(stability_chart(at, speeds, [1.1e-3])) > 0).astype(float))
