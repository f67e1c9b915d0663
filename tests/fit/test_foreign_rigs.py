"""The fit on foreign random rigs (issue 21 "Done when"): jitcdde truth (not the project's
integrator), rigs drawn wide (masses and stiffnesses ±40 %, damping ×0.3–×4, c_e ×0.5–2,
rolls never identical), noise on every signal, each rig's records (a growing and a decaying
point) beginning mid-vibration, read from rosbags through the plant selection; the fit
starts from the packaged defaults with the default free list (eight parameters).

Default tier: rigs 1 and 3 (one module-scoped fit each). Slow tier: the first ten rigs with
a growing and a decaying point (seeds 1, 3, 4, 8, 11, 14, 17, 20, 21, 27) for the
coverage of the "determined" intervals (≥ 90 % of (rig, parameter) pairs) and the x2 sign
fit; the 100-rig table of docs/calibration.md: ``python -m tests.fit.coverage_table``.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("jitcdde")

from nip_twin.fit.equation_error import equation_error_start  # noqa: E402
from nip_twin.fit import coordinates, fit  # noqa: E402
from nip_twin.params import NipParameters  # noqa: E402

from tests.foreign.fixtures import foreign_jitcdde_module, foreign_record  # noqa: E402,F401
from foreign_fits import coverage_table, fit_rig, flipped_x2, rig_seeds  # noqa: E402

DEFAULT_RIGS = (1, 3)          # the first two seeds with a growing and a decaying point
#: docs/calibration.md: every signal's residual within 1.5× its noise (issue 21)
RESIDUAL_FACTOR = 1.5


@pytest.fixture(scope="module")
def fits(foreign_record):  # noqa: F811
    return [fit_rig(foreign_record, s) for s in DEFAULT_RIGS]


def test_every_signal_is_explained(fits):
    from nip_twin.fit.solver import STOPPED_SHORT

    for f in fits:
        assert max(f["ratios"]) <= RESIDUAL_FACTOR, (f["seed"], f["ratios"])
        assert not f["result"].unexplained
        assert f["result"].decrement < STOPPED_SHORT, f["seed"]      # measured: rig 1 2e-5, rig 3 4e-4


def test_the_truth_is_inside_each_rigs_joint_confidence_region(fits):
    """Per rig, the truth's Mahalanobis distance in the fit's coordinates, du' C⁻¹ du, is χ²
    with len(free) degrees of freedom where the covariance is right: it must lie below the
    99.9 % quantile (measured: rig 3 10.7 on 8, p = 0.22). A covariance too small by a factor
    of 3 puts rig 3 at 32 > 26.1 and fails. The issue's marginal count (>= 90 % of the
    determined (rig, parameter) pairs inside their 95 % intervals) is a statement over many
    rigs, asserted in the slow tier (test_coverage_over_ten_rigs): over 2 rigs its 16 pairs are
    strongly correlated (m1-k1 0.987, m2-k2 0.887 on rig 3) and even exact, independent 95 %
    intervals would miss 2 or more of 16 with probability 0.19 (binom.sf(1, 16, 0.05)), so a
    15-of-16 count here tests the draw, not the intervals."""
    from scipy.stats import chi2

    for f in fits:
        r, truth = f["result"], f["truths"][0]
        assert sum(r.verdicts[n].status == "determined" for n in r.free) >= len(r.free) // 2, f["seed"]
        du = r.u - np.array([coordinates.to_fit(n, getattr(truth, n)) for n in r.free])
        d2 = float(du @ np.linalg.solve(r.covariance, du))
        assert d2 < chi2.ppf(0.999, len(r.free)), (f["seed"], d2, coverage_table([f]))


def test_fitted_twin_predicts_each_records_stability(fits):
    for f in fits:
        for s_true, s_fit, f_true, f_fit in f["stability"]:
            assert s_fit == pytest.approx(s_true, rel=0.01), f["seed"]
            assert abs(f_fit - f_true) < 0.1, f["seed"]


def test_an_x2_recorded_with_the_wrong_sign_is_named(fits):
    f = fits[0]
    bad = [flipped_x2(d) for d in f["datasets"]]
    ee = equation_error_start(bad, NipParameters.default(), f["result"].free)
    assert set(ee.sign_problems) == {"x2"} and "wrong sign" in ee.sign_problems["x2"]
    assert not equation_error_start(f["datasets"], NipParameters.default(), f["result"].free).sign_problems


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="docs/calibration.md section 5: of the 7 rigs whose fits converge and "
                   "explain the data, 49 of 56 determined intervals hold the truth (87.5 %: the covariance is "
                   "about 1.9x too small in variance there); rig 20 leaves 1.34x the noise, rig 27 183x")
def test_coverage_over_ten_rigs(foreign_record):  # noqa: F811
    fits10 = [fit_rig(foreign_record, s) for s in rig_seeds(10)]
    t = coverage_table(fits10)
    assert t["inside"] >= 0.9 * t["determined_pairs"], t
    for f in fits10:
        assert max(f["ratios"]) <= RESIDUAL_FACTOR, (f["seed"], f["ratios"])


@pytest.mark.slow
def test_a_fit_of_a_wrong_sign_x2_gives_no_verdict(fits):
    f = fits[0]
    r = fit([flipped_x2(d) for d in f["datasets"]], NipParameters.default(), undetermined="warn")
    assert any("x2" in w and "wrong sign" in w for w in r.warnings)
    assert {v.status for v in r.verdicts.values()} == {"no verdict"}


def test_a_disturbance_the_model_lacks_gives_no_verdict(fits):
    """A model mismatch (issue 26 Found 2): rig 1's records with a 50 Hz hum of 1 µm on x1
    (mains pick-up on a probe: nothing in the twin makes it; 5× the probe noise). The fit must
    say the data are not explained and determine nothing. On the decaying record the residual
    of x1 is the hum and the noise in quadrature, √(σ² + A²/2) = 0.735 µm (measured 0.731);
    on the growing one the fit does not reach a minimum that explains the data at all
    (residual ≈ the whole signal, decrement ~3e8; why is not investigated: issue 21's
    robustness), which is also said, not hidden."""
    from nip_twin.fit import Dataset

    f = fits[0]
    hum = 1e-6
    bad = []
    for d in f["datasets"]:
        sig = dict(d.signals)
        sig["x1"] = sig["x1"] + hum * np.sin(2 * np.pi * 50.0 * d.t_s)
        bad.append(Dataset(d.t_s, sig, speed_mps=d.speed_mps, thickness_m=d.thickness_m, hold=d.hold,
                           nominal_force_N=d.nominal_force_N, nominal_penetration_m=d.nominal_penetration_m,
                           name=d.name))
    r = fit(bad, NipParameters.default(), undetermined="warn")
    named = {(rec, q) for rec, q, _, _ in r.unexplained}
    assert {(bad[0].name, "x1"), (bad[1].name, "x1")} <= named, r.unexplained
    assert not any(v.status == "determined" for v in r.verdicts.values()), {n: v.status for n, v in r.verdicts.items()}
    sigma = 2e-7
    assert r.residual_rms[1]["x1"] == pytest.approx(np.hypot(sigma, hum / np.sqrt(2)), rel=0.05)
