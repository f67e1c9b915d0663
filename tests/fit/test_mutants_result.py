"""The fit's result (nip_twin/fit/result.py) on a result built by hand: the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing").

A FitResult with chosen coordinates u and covariance is checked against the closed forms
its docstrings state: values e^u and 1/(1 + e^−u), standard errors by the delta method
(v·se, c(1 − c)·se), normal intervals in fit coordinates mapped back (z = 1.959964 at 95 %,
0.674490 at 50 %), the correlation matrix, the singular values relative to the largest;
the normal draws against their moments (20000 draws: the sample covariance's error is
about √(2/20000) = 1 % of a variance; asserted at 5 %), a rank-one covariance (every draw on
its line), draws outside the parameters' range redrawn; the parameter file read back by
NipParameters.from_yaml. No fixture: each test builds its result (well under a second).
"""
import math

import numpy as np
import pytest

from nip_twin.fit import result as R
from nip_twin.fit.identifiability import Verdict
from nip_twin.fit.result import FitResult
from nip_twin.params import NipParameters

FREE = ("mass1_kg", "relaxation_fraction", "stiffness1_N_per_m")
U = np.array([math.log(4200.0), math.log(0.03 / 0.97), math.log(3e8)])
COV = np.array([[0.01, 0.002, -0.001], [0.002, 0.04, 0.0], [-0.001, 0.0, 0.0025]])


def make(free=FREE, u=U, cov=COV, sv=(10.0, 2.0, 0.5), **kw):
    base = NipParameters.default()
    from nip_twin.fit.coordinates import apply

    params = apply(base, free, u)
    fields = dict(free=tuple(free), u=np.asarray(u, dtype=float), covariance=np.asarray(cov, dtype=float),
                  base=base, params=params, operating_points=[params], initial_states=[np.array([1e-6, 0, 0, 0])],
                  residual_rms=[{"x1": 1e-7}], noise=[{"x1": 1e-7}], singular_values=np.asarray(sv, dtype=float),
                  singular_vectors=np.eye(len(free)),
                  verdicts={n: Verdict("determined", 0.05) for n in free}, cost=12.5, n_residuals=100, nfev=7,
                  njev=3, time_s=1.5, stages=[{"horizon_s": 0.5}], modal_start={}, start_u=np.asarray(u) * 0.9,
                  start_samples=[3])
    fields.update(kw)
    return FitResult(**fields)


def test_values_and_standard_errors():
    r = make()
    v = r.values
    assert v["mass1_kg"] == pytest.approx(4200.0, rel=1e-14)
    assert v["relaxation_fraction"] == pytest.approx(0.03, rel=1e-13)
    assert v["stiffness1_N_per_m"] == pytest.approx(3e8, rel=1e-14)
    fse = r.fit_standard_errors
    assert [fse[n] for n in FREE] == pytest.approx([0.1, 0.2, 0.05], rel=1e-14)
    se = r.standard_errors
    assert se["mass1_kg"] == pytest.approx(4200.0 * 0.1, rel=1e-13)
    assert se["relaxation_fraction"] == pytest.approx(0.03 * 0.97 * 0.2, rel=1e-12)
    assert se["stiffness1_N_per_m"] == pytest.approx(3e8 * 0.05, rel=1e-13)
    # a negative variance (rounding) reads as zero
    r = make(cov=np.diag([-1e-20, 0.04, 0.0025]))
    assert r.fit_standard_errors["mass1_kg"] == 0.0


def test_intervals():
    r = make()
    iv = r.intervals()
    z = 1.959963984540054
    assert iv["mass1_kg"] == pytest.approx((4200.0 * math.exp(-z * 0.1), 4200.0 * math.exp(z * 0.1)), rel=1e-13)
    lo, hi = iv["relaxation_fraction"]
    logit = math.log(0.03 / 0.97)
    assert lo == pytest.approx(1 / (1 + math.exp(-(logit - z * 0.2))), rel=1e-12)
    assert hi == pytest.approx(1 / (1 + math.exp(-(logit + z * 0.2))), rel=1e-12)
    iv50 = r.intervals(0.5)
    assert iv50["stiffness1_N_per_m"] == pytest.approx(
        (3e8 * math.exp(-0.6744897501960817 * 0.05), 3e8 * math.exp(0.6744897501960817 * 0.05)), rel=1e-13)
    for bad in (0.0, 1.0, -0.5, 1.5):
        with pytest.raises(ValueError, match=rf"^level = {bad!r} must be in \(0, 1\)$"):
            r.intervals(bad)
    assert r.intervals(1e-9)["mass1_kg"][0] == pytest.approx(4200.0, rel=1e-9)


def test_correlation():
    corr = make().correlation
    d = np.sqrt(np.diag(COV))
    assert np.allclose(corr, COV / np.outer(d, d), rtol=1e-14, atol=0)
    assert np.allclose(np.diag(corr), 1.0, rtol=1e-15)
    assert corr[0, 1] == pytest.approx(0.002 / (0.1 * 0.2), rel=1e-14)
    # a zero variance does not divide by zero: 1e-300 in its place
    corr = make(cov=np.diag([0.0, 0.04, 0.0025])).correlation
    assert corr[0, 0] == 0.0 and corr[1, 1] == pytest.approx(1.0, rel=1e-15)


def test_relative_singular_values():
    assert make().relative_singular_values.tolist() == pytest.approx([1.0, 0.2, 0.05], rel=1e-15)
    assert make(sv=np.zeros(3)).relative_singular_values.tolist() == [0.0, 0.0, 0.0]
    assert make(sv=np.zeros(0)).relative_singular_values.size == 0


def test_sample_u_has_the_moments():
    draws = R.sample_u(U, COV, 20000, seed=4)
    assert draws.shape == (20000, 3)
    se = np.sqrt(np.diag(COV))
    assert np.all(np.abs(draws.mean(axis=0) - U) < 4 * se / math.sqrt(20000))
    assert np.allclose(np.cov(draws.T), COV, rtol=0, atol=0.05 * np.sqrt(np.outer(np.diag(COV), np.diag(COV))))
    # the method, the same draws
    assert np.array_equal(make().sample_u(50, seed=9), R.sample_u(U, COV, 50, seed=9))
    # seeds: reproducible, different seeds different draws
    assert np.array_equal(R.sample_u(U, COV, 5, seed=1), R.sample_u(U, COV, 5, seed=1))
    assert not np.allclose(R.sample_u(U, COV, 5, seed=1), R.sample_u(U, COV, 5, seed=2))
    assert np.array_equal(R.sample_u(U, COV, 5), R.sample_u(U, COV, 5, seed=0))
    assert np.array_equal(make().sample_u(5), R.sample_u(U, COV, 5, seed=0))


def test_sample_u_of_a_degenerate_covariance():
    """cov = σ² (1, 2)(1, 2)ᵀ (rank one; a rounding-negative eigenvalue clipped): every draw
    on the line u + t (1, 2); an unsymmetric matrix is read by its symmetric part."""
    cov = 0.01 * np.outer([1.0, 2.0], [1.0, 2.0])
    cov[0, 0] -= 1e-18
    u = np.array([1.0, -1.0])
    d = R.sample_u(u, cov, 4000, seed=3) - u
    assert np.all(np.isfinite(d))
    assert np.max(np.abs(d[:, 1] - 2 * d[:, 0])) < 1e-7
    assert np.std(d[:, 0]) == pytest.approx(0.1, rel=0.05)
    skew = np.array([[1.0, 0.8], [0.0, 1.0]])
    sym = np.array([[1.0, 0.4], [0.4, 1.0]])
    assert np.allclose(R.sample_u(u, skew, 20, seed=5), R.sample_u(u, sym, 20, seed=5), rtol=0, atol=1e-14)


def test_sample_params_redraws_outside_the_range():
    """mass1 drawn around 0.7 of its range's high with se 1 (≈ 36 % of the draws above the
    high): every one of the n parameter sets is inside, and they are n distinct draws."""
    from nip_twin.params import SPECS

    high = next(s.high for s in SPECS if s.name == "mass1_kg")
    at = NipParameters.default()
    u = np.array([math.log(0.7 * high)])
    out = R.sample_params(["mass1_kg"], u, np.array([[1.0]]), at, 40, seed=2)
    assert len(out) == 40
    m = np.array([p.mass1_kg for p in out])
    assert np.all(m <= high) and np.unique(m).size == 40
    assert all(p.stiffness1_N_per_m == at.stiffness1_N_per_m for p in out)
    # the redrawn ones are missing from the first batch's order, not repeated
    first = np.exp(R.sample_u(u, np.array([[1.0]]), 2 * 40 + 4, seed=2)[:, 0])
    assert np.array_equal(m[:10], first[first <= high][:10])
    # the method samples at the fit's params (the default) or at another operating point
    r = make()
    a = r.sample_params(3, seed=1)
    assert len(a) == 3 and all(p.speed_mps == r.params.speed_mps for p in a)
    b = r.sample_params(3, seed=1, at=at.replace(speed_mps=7.0))
    assert all(p.speed_mps == 7.0 for p in b)
    assert [p.mass1_kg for p in a] == [p.mass1_kg for p in b]
    # the seed reaches the draws; the default seed is 0
    c = r.sample_params(3, seed=5)
    assert [p.mass1_kg for p in c] == [p.mass1_kg for p in R.sample_params(FREE, U, COV, r.params, 3, seed=5)]
    assert [p.mass1_kg for p in r.sample_params(3)] == [p.mass1_kg for p in r.sample_params(3, seed=0)]
    assert [p.mass1_kg for p in R.sample_params(FREE, U, COV, at, 3)] == [
        p.mass1_kg for p in R.sample_params(FREE, U, COV, at, 3, seed=0)]


def test_sample_params_gives_up_after_twenty_batches():
    """A distribution wholly outside the range: no set after 20 batches, an empty list."""
    from nip_twin.params import SPECS

    high = next(s.high for s in SPECS if s.name == "mass1_kg")
    out = R.sample_params(["mass1_kg"], np.array([math.log(high) + 50]), np.array([[1e-4]]),
                          NipParameters.default(), 3)
    assert out == []


def test_summary():
    r = make(unexplained=[("rec", "x1", 3e-7, 1e-7)], warnings=["w"], combinations=[{"text": "c"}], decrement=0.25)
    s = r.summary()
    assert s["free"] == list(FREE)
    assert s["values"] == r.values and s["standard_errors"] == r.standard_errors
    assert s["intervals_95"] == {n: list(v) for n, v in r.intervals(0.95).items()}
    assert s["correlation"] == r.correlation.tolist()
    assert s["verdicts"]["mass1_kg"] == {"status": "determined", "half_width": 0.05, "reason": ""}
    assert s["relative_singular_values"] == [1.0, 0.2, 0.05]
    assert s["residual_rms"] == [{"x1": 1e-7}] and s["noise"] == [{"x1": 1e-7}]
    assert s["initial_states"] == [[1e-6, 0.0, 0.0, 0.0]]
    assert s["start_samples"] == [3]
    assert s["unexplained"] == [{"record": "rec", "signal": "x1", "residual_rms": 3e-7, "noise": 1e-7}]
    assert (s["cost"], s["n_residuals"], s["nfev"], s["njev"], s["time_s"]) == (12.5, 100, 7, 3, 1.5)
    assert s["stages"] == [{"horizon_s": 0.5}] and s["warnings"] == ["w"]
    assert s["determined_combinations"] == [{"text": "c"}] and s["decrement"] == 0.25
    import json

    json.dumps(s)                                      # JSON-able


def test_consistent():
    p = NipParameters.default()                        # hold: load
    q = R.consistent(p)
    assert q.nominal_penetration_m == p.penetration_m and q.nominal_force_N == p.nominal_force_N
    pen = p.replace(hold="penetration", nominal_penetration_m=2e-4)
    q = R.consistent(pen)
    assert q.nominal_force_N == pen.static_force_N and q.nominal_penetration_m == 2e-4
    # read with the other hold, the same nip
    assert q.replace(hold="load").penetration_m == pytest.approx(2e-4, rel=1e-9)


def test_parameter_file(tmp_path):
    r = make(verdicts={"mass1_kg": Verdict("weakly determined", 0.3)})
    path = r.to_parameter_file(tmp_path / "fit.yaml")
    assert path == tmp_path / "fit.yaml"
    text = path.read_text()
    lines = text.splitlines()
    assert lines[0] == "# nip_twin fitted parameters (nip_twin.fit; method: docs/calibration.md)"
    iv = r.intervals()
    lo, hi = iv["mass1_kg"]
    assert lines[1] == f"#   mass1_kg = 4200  95 % interval [{lo:.6g}, {hi:.6g}]  weakly determined"
    lo, hi = iv["relaxation_fraction"]
    assert lines[2] == f"#   relaxation_fraction = 0.03  95 % interval [{lo:.6g}, {hi:.6g}]"
    assert lines[4] == "/**:"
    # the names in config/nip.yaml's order
    import yaml

    from nip_twin.params import DEFAULT_CONFIG

    packaged = list(next(iter(yaml.safe_load(DEFAULT_CONFIG.read_text()).values()))["ros__parameters"])
    written = list(yaml.safe_load(text)["/**"]["ros__parameters"])
    assert written == packaged
    back = NipParameters.from_yaml(path)
    assert back.mass1_kg == pytest.approx(4200.0, rel=1e-12)
    assert back.relaxation_fraction == pytest.approx(0.03, rel=1e-12)
    assert back.nominal_penetration_m == pytest.approx(r.params.penetration_m, rel=1e-12)
    # another node name, and another operating point with the fitted values put in
    at = NipParameters.default().replace(speed_mps=7.5)
    path = r.to_parameter_file(str(tmp_path / "b.yaml"), node_name="monitor", at=at)
    back = NipParameters.from_yaml(path, node_name="monitor")
    assert back.speed_mps == pytest.approx(7.5, rel=1e-12) and back.mass1_kg == pytest.approx(4200.0, rel=1e-12)
    assert "\nmonitor:\n" in path.read_text()
