"""The fit on ten foreign random rigs (issue 21 "Done when"): jitcdde truth (not the
project's integrator), rigs drawn wide (masses and stiffnesses ±40 %, damping ×0.3–×4, c_e
×0.5–2, rolls never identical), noise on every signal, each rig's records (a growing and a
decaying point) beginning mid-vibration, read from rosbags through the plant selection; the
fit starts from the packaged defaults with the default free list (eight parameters).

The ten rigs (foreign_fits.TEN_RIGS: the first ten seeds with both points) are fitted once
per module, two at a time in worker processes (the fits are independent), rigs 1 and 3 from
their rosbags recordings through the plant selection, the other eight from jitcdde's arrays
with their noise. The numbers of docs/calibration.md section 5:
``python tests/fit/foreign_coverage.py --rigs 10 --bagged 1,3``; the 100-rig table:
``python tests/fit/foreign_coverage.py --rigs 100 --bagged none``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("jitcdde")

from nip_twin.fit.equation_error import equation_error_start  # noqa: E402
from nip_twin.fit import coordinates, fit  # noqa: E402
from nip_twin.fit.solver import STOPPED_SHORT  # noqa: E402
from nip_twin.params import NipParameters  # noqa: E402

from tests.foreign.fixtures import foreign_jitcdde_module, foreign_record  # noqa: E402,F401
from foreign_fits import TEN_RIGS, coverage_table, fit_rig, fit_rigs, flipped_x2, rig_seeds  # noqa: E402

#: docs/calibration.md: every signal's residual within 1.5× its noise (issue 21)
RESIDUAL_FACTOR = 1.5
#: issue 21: the determined 95 % intervals hold the truth in at least this share of the pairs
COVERAGE = 0.9
#: the rigs read as rosbags recordings through the plant selection; the other eight are
#: jitcdde's arrays with their noise (the rosbags round trip is half a growing record's cost)
BAGGED = (1, 3)


@pytest.fixture(scope="module")
def fits(foreign_jitcdde_module, tmp_path_factory):  # noqa: F811
    # the directory the foreign_record fixture writes to: the records are made once a session
    records = tmp_path_factory.getbasetemp() / "foreign" / "records"
    return fit_rigs(TEN_RIGS, foreign_jitcdde_module, records, workers=min(2, os.cpu_count() or 1), bagged=BAGGED)


def test_every_signal_is_explained(fits):
    for f in fits:
        assert max(f["ratios"]) <= RESIDUAL_FACTOR, (f["seed"], f["ratios"])


def test_the_determined_intervals_hold_the_truth(fits):
    """At least 90 % of the (rig, parameter) pairs called determined hold the truth in their
    95 % interval (measured: 71 of 72 with rig 20 given no verdict, docs/calibration.md
    section 5), and most pairs are determined at all (not a vacuous count: a fit that gave no
    verdict anywhere would pass the share)."""
    t = coverage_table(fits)
    assert t["determined_pairs"] >= 0.75 * 8 * len(fits), t
    assert t["inside"] >= COVERAGE * t["determined_pairs"], (t, [(f["seed"], f["pairs"]) for f in fits])


def test_a_verdict_only_from_a_converged_fit_that_explains_the_data(fits):
    """Where the fit stopped short of its minimum (decrement above STOPPED_SHORT) or leaves a
    signal unexplained, no parameter is called determined and the warning says why."""
    for f in fits:
        r = f["result"]
        determined = [n for n in r.free if r.verdicts[n].status == "determined"]
        if r.decrement > STOPPED_SHORT:
            assert not determined and any("did not converge" in w for w in r.warnings), f["seed"]
        if r.unexplained:
            assert not determined and any("does not explain" in w for w in r.warnings), f["seed"]


def test_the_truth_is_inside_each_rigs_joint_confidence_region(fits):
    """Per rig that has verdicts, the truth's Mahalanobis distance in the fit's coordinates,
    du' C⁻¹ du, is χ² with len(free) degrees of freedom where the covariance is right: below
    its 99.9 % quantile (26.1 on 8) on every such rig (measured: 3.2 to 11.9, session 7). A covariance
    too small by a factor of 3 puts rigs 1 and 8 above it."""
    from scipy.stats import chi2

    for f in fits:
        r, truth = f["result"], f["truths"][0]
        if not any(v.status == "determined" for v in r.verdicts.values()):
            continue
        du = r.u - np.array([coordinates.to_fit(n, getattr(truth, n)) for n in r.free])
        d2 = float(du @ np.linalg.solve(r.covariance, du))
        assert d2 < chi2.ppf(0.999, len(r.free)), (f["seed"], d2)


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
def test_the_ten_rigs_are_the_first_ten_with_both_points():
    assert tuple(rig_seeds(10)) == TEN_RIGS


@pytest.mark.slow
def test_a_fit_of_a_wrong_sign_x2_gives_no_verdict(fits):
    f = fits[0]
    r = fit([flipped_x2(d) for d in f["datasets"]], NipParameters.default(), undetermined="warn")
    assert any("x2" in w and "wrong sign" in w for w in r.warnings)
    assert {v.status for v in r.verdicts.values()} == {"no verdict"}


@pytest.mark.slow
def test_in_process_and_worker_fits_agree(fits, foreign_record):  # noqa: F811
    """The worker processes compute what fit_rig computes here."""
    here = fit_rig(foreign_record, TEN_RIGS[0])
    assert np.array_equal(here["result"].u, fits[0]["result"].u)


def test_a_disturbance_the_model_lacks_gives_no_verdict(fits):
    """A model mismatch (issue 26 Found 2): rig 1's records with a 50 Hz hum of 1 µm on x1
    (mains pick-up on a probe: nothing in the twin makes it; 5× the probe noise). The fit must
    say the data are not explained and determine nothing. On the decaying record the residual
    of x1 is the hum and the noise in quadrature, √(σ² + A²/2) = 0.735 µm."""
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


def test_a_contact_that_opens_gives_no_verdict_and_its_floor_from_the_residual(fits):
    """Rig 20's growing record saturates with 7 % of the contact lost (docs/calibration.md
    sections 2 and 3): the force's floor of the record reads about twice the sensor's 50 N
    (aliased harmonic lines of the clipped force fill the band), the residual's floor gives it
    within 5 %; and the fit calls nothing determined, saying why (its intervals had the
    contact coefficient 7.3 standard errors off)."""
    f = next(f for f in fits if f["seed"] == 20)
    r = f["result"]
    assert r.noise[0]["force"] == pytest.approx(50.0, rel=0.05)
    assert any("noise floors from the residual" in s["segments"] for s in r.stages)
    assert any("the contact opens" in w for w in r.warnings)
    assert not any(v.status == "determined" for v in r.verdicts.values())
