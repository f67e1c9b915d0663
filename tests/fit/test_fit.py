"""The calibration core recovers a nip far from the defaults from noisy records.

Two records (490 m/min: stable, decays; 480 m/min: unstable, grows into a limit cycle) of
x1, x2 and the force with white noise, integrated by jitcdde (tests/foreign/jitc.py, not
the project's integrator) and begun 0.3 s after a kick held over the past (the fit's
history, the record's first revolution, is its own vibration; fit_records.py); the fit
starts from the packaged defaults (only the load, 45 kN, is the plant's) and frees the
default list for these signals (eight parameters). Checked: every parameter inside its
reported 95 % interval, every verdict "determined", residuals at the noise level, the fitted
twin's critical thickness and chatter frequency at the records' speeds (bounds below, from
the measured errors), the predicted intervals, and the parameter file round trip.
"""

import math

import numpy as np
import pytest
import yaml

from nip_twin.analysis.stability import assess, rightmost
from nip_twin.fit import FitError, fit, predict_with_uncertainty, unstable_probability
from nip_twin.params import DEFAULT_CONFIG, NipParameters

from fit_records import NOISE, SCALE8, STABLE_MPM, TRUTH, UNSTABLE_MPM, pair
from tests.foreign.fixtures import foreign_jitcdde_module  # noqa: F401  (fixture)

BASE = NipParameters.default().with_values(nominal_force_N=TRUTH.nominal_force_N)
#: docs/calibration.md section 5 (python tests/fit/fit_numbers.py), each asserted with a factor 2:
#: largest relative error 0.86 %, residual / noise within 1.2 %, critical thickness 1.4e-5
#: (relative), chatter frequency 3.1e-5 Hz.
MAX_RELATIVE_ERROR = 0.0086
RESIDUAL_SPREAD = 0.012
THICKNESS_ERROR = 1.4e-5
FREQUENCY_ERROR_HZ = 3.1e-5
#: test_prediction_with_uncertainty, measured on this fit (the regression values of
#: ``PYTHONPATH=. python tests/fit/test_fit.py``): the predicted critical thickness's interval from 10 draws
#: 1.73e-4 wide (relative), the stable speed windows' edges within a relative 4.1e-6; each
#: asserted with a factor 2.
PREDICTED_WIDTH = 1.73e-4
WINDOW_ERROR = 4.1e-6


#: the records' warm-up [s], discarded (fit_records.clean)
WARMUP_S = 0.3


def records(module, duration_s=3.0, seed=0):
    """The two records of this module's fit (module docstring)."""
    return pair(duration_s, ("x1", "x2", "force"), seed=seed, module=module, warmup_s=WARMUP_S)


@pytest.fixture(scope="module")
def fitted(foreign_jitcdde_module):
    return fit(records(foreign_jitcdde_module), BASE)


def test_operating_points_are_one_stable_one_unstable():
    assert rightmost(TRUTH.with_values(speed_mpm=STABLE_MPM), 1)[0].real < -1.0
    assert rightmost(TRUTH.with_values(speed_mpm=UNSTABLE_MPM), 1)[0].real > 0.5


def test_recovers_every_parameter_within_its_interval(fitted):
    assert set(fitted.free) == set(SCALE8)          # the default list with a force signal
    iv = fitted.intervals()
    for name in fitted.free:
        true = getattr(TRUTH, name)
        start = getattr(BASE, name)
        assert iv[name][0] <= true <= iv[name][1], (name, fitted.values[name], true, iv[name])
        assert abs(fitted.values[name] / true - 1) < 2 * MAX_RELATIVE_ERROR, name
        assert abs(start / true - 1) > 0.09 or name == "contact_coefficient_N_per_m3", name  # far start
        assert fitted.verdicts[name].status == "determined", (name, fitted.verdicts[name])
    assert fitted.correlation.shape == (8, 8)
    assert np.allclose(np.diag(fitted.correlation), 1.0)
    assert np.all(np.abs(fitted.correlation) <= 1 + 1e-9)
    assert fitted.singular_values.shape == (8,) and fitted.relative_singular_values[0] == 1.0


def test_residuals_at_the_noise_level(fitted):
    for rms in fitted.residual_rms:
        for q, value in rms.items():
            assert value == pytest.approx(NOISE[q], rel=2 * RESIDUAL_SPREAD), q


def test_critical_thickness_and_chatter_frequency_at_the_records_speeds(fitted):
    for r, v in enumerate((STABLE_MPM, UNSTABLE_MPM)):
        true = assess(TRUTH.with_values(speed_mpm=v))
        got = assess(fitted.operating_points[r])
        assert math.isfinite(true.critical_thickness_m)
        assert got.critical_thickness_m == pytest.approx(true.critical_thickness_m, rel=2 * THICKNESS_ERROR)
        assert abs(got.chatter_frequency_Hz - true.chatter_frequency_Hz) < 2 * FREQUENCY_ERROR_HZ
        assert got.stable == true.stable


def test_prediction_with_uncertainty(fitted):
    at = fitted.operating_points[0]
    pr = predict_with_uncertainty(fitted, n_samples=10, at=at)
    true = assess(TRUTH.with_values(speed_mpm=STABLE_MPM))
    sc = pr.critical_thickness_m
    assert sc["low"] <= sc["value"] <= sc["high"]
    # the nominal prediction is the fitted twin's (section 5's errors); the draws' interval of
    # the critical thickness (10 draws) holds the truth (measured: error 1.4e-5, half-width
    # 8.7e-5; the same records from the project's integrator, whose covariance lacked the
    # records' pasts, missed it: error 7.7e-5, half-width 6.2e-5)
    assert sc["value"] == pytest.approx(true.critical_thickness_m, rel=2 * THICKNESS_ERROR)
    assert sc["low"] <= true.critical_thickness_m <= sc["high"]
    assert 0 < sc["high"] - sc["low"] < 2 * PREDICTED_WIDTH * sc["value"]
    assert abs(pr.chatter_frequency_Hz["value"] - true.chatter_frequency_Hz) < 2 * FREQUENCY_ERROR_HZ
    assert len(pr.critical_thicknesses) == len(true.thickness_crossings)
    assert all(c["found_fraction"] == 1.0 for c in pr.critical_thicknesses)
    assert pr.probability_stable == 1.0
    assert pr.rightmost_root_real_per_s["high"] < 0
    assert pr.nearest_stable_speed_mps["value"] == at.speed_mps
    assert len(pr.stable_speed_windows_mps) == len(true.stable_speed_windows_mps)
    for w, (a, b) in zip(pr.stable_speed_windows_mps, true.stable_speed_windows_mps):
        assert w["low"]["value"] == pytest.approx(a, rel=2 * WINDOW_ERROR)
        assert w["high"]["value"] == pytest.approx(b, rel=2 * WINDOW_ERROR)
        assert w["low"]["low"] <= w["low"]["value"] <= w["low"]["high"]
    unstable = predict_with_uncertainty(fitted, n_samples=4, at=fitted.operating_points[1])
    assert unstable.probability_stable == 0.0
    assert unstable.nearest_stable_speed_mps["value"] != unstable.speed_mps


def test_unstable_probability_grid(fitted):
    speeds = np.array([STABLE_MPM, UNSTABLE_MPM]) / 60.0
    prob = unstable_probability(fitted, speeds, [TRUTH.thickness_m, 0.7e-3], n_samples=10,
                                at=fitted.operating_points[0])
    assert prob.shape == (2, 2)
    assert prob[0, 0] == 0.0 and prob[0, 1] == 1.0


def test_parameter_file_round_trip(fitted, tmp_path):
    path = fitted.to_parameter_file(tmp_path / "fitted.yaml")
    back = NipParameters.from_yaml(path)
    assert back.to_mapping() == fitted.params.to_mapping()
    for name, value in fitted.values.items():
        assert getattr(back, name) == pytest.approx(value, rel=1e-12)
    doc = yaml.safe_load(path.read_text())
    names = set(doc["/**"]["ros__parameters"])
    packaged = set(yaml.safe_load(DEFAULT_CONFIG.read_text())["/**"]["ros__parameters"])
    assert names == packaged
    assert "95 % interval" in path.read_text()
    at = fitted.operating_points[1]
    other = NipParameters.from_yaml(fitted.to_parameter_file(tmp_path / "at480.yaml", at=at))
    assert other.speed_mps == at.speed_mps


def test_summary_is_json_able(fitted):
    import json

    s = json.loads(json.dumps(fitted.summary()))
    assert set(s["values"]) == set(fitted.free)
    assert all(v["status"] == "determined" for v in s["verdicts"].values())


def test_bad_free_names_are_refused():
    ds = pair(0.5, ("x1",), seed=3)
    with pytest.raises(FitError, match="cannot free 'speed_mpm'"):
        fit(ds, TRUTH, free=["speed_mpm"])
    with pytest.raises(FitError, match="elastic_modulus_Pa.*no effect"):
        fit(ds, TRUTH, free=["elastic_modulus_Pa"])
    with pytest.raises(FitError, match="twice"):
        fit(ds, TRUTH, free=["mass1_kg", "mass1_kg"])
    with pytest.raises(FitError, match="undetermined"):
        fit(ds, TRUTH, free=["mass1_kg"], undetermined="ignore")
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(FitError, match=r"final_segment_s = .* must be > 0 s"):
            fit(ds, TRUTH, free=["mass1_kg"], final_segment_s=bad)


def test_the_fit_stops_at_its_minimum(fitted, foreign_jitcdde_module):
    """The Gauss–Newton decrement at the end (half the squared length, in standard errors, of
    the step still to go) is near 0; a fit cut short (two evaluations a stage) is named and
    calls no parameter determined (issue 21: foreign rig 21 stalled with residuals at 1.03× the noise and
    every interval 8–50 standard errors off)."""
    from nip_twin.fit.solver import STOPPED_SHORT

    assert fitted.decrement < 0.1 * STOPPED_SHORT
    short = fit(records(foreign_jitcdde_module, 1.5), BASE, max_nfev=2, undetermined="warn")
    assert short.decrement > STOPPED_SHORT
    statuses = {v.status for v in short.verdicts.values()}
    assert "no verdict" in statuses and "determined" not in statuses
    assert any("did not converge" in w for w in short.warnings)


if __name__ == "__main__":    # PYTHONPATH=. python tests/fit/test_fit.py: the measured values of the prediction test
    import os
    import tempfile
    from pathlib import Path

    from tests.foreign import jitc

    module_ = jitc.compiled_module(Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE") or tempfile.mkdtemp()))
    fitted_ = fit(records(module_), BASE)
    pr_ = predict_with_uncertainty(fitted_, n_samples=10, at=fitted_.operating_points[0])
    true_ = assess(TRUTH.with_values(speed_mpm=STABLE_MPM))
    sc_ = pr_.critical_thickness_m
    print(f"critical thickness: relative error {sc_['value'] / true_.critical_thickness_m - 1:+.3e}, interval width "
          f"{(sc_['high'] - sc_['low']) / sc_['value']:.3e} (relative), holds the truth: "
          f"{sc_['low'] <= true_.critical_thickness_m <= sc_['high']}")
    print(f"chatter frequency error {pr_.chatter_frequency_Hz['value'] - true_.chatter_frequency_Hz:+.3e} Hz")
    print("stable speed windows, largest relative edge error "
          f"{max(max(abs(w['low']['value'] / a - 1), abs(w['high']['value'] / b - 1)) for w, (a, b) in zip(pr_.stable_speed_windows_mps, true_.stable_speed_windows_mps)):.2e}")


def test_a_long_decay_is_cut_into_runs_and_its_tail_is_the_rest(foreign_jitcdde_module):
    """A record longer than twice the first stage's horizon (6 s, the far rig's decay at
    490 m/min, −1.66 1/s, into the noise after ≈ 3 s) is fitted as runs of 1 s up to where it
    is noise alone, and as the rest value after (docs/calibration.md section 2, step 3): the
    last stage simulates whole runs, then none; the truth inside the 95 % intervals of the two
    free parameters; with ``final_segment_s=None`` one run."""
    from fit_records import dataset

    ds = [dataset(STABLE_MPM, 6.0, ("x1", "x2", "force"), 11, module=foreign_jitcdde_module, warmup_s=WARMUP_S)]
    free = ["relaxation_fraction", "contact_coefficient_N_per_m3"]
    start = {n: 1.02 * getattr(TRUTH, n) for n in free}
    r = fit(ds, TRUTH, free=free, start=start, undetermined="warn")
    sims = r.stages[-1]["simulated_samples"]
    assert len(sims) >= 3 and sims[0] == 2500 and sims[-1] == 0, sims
    assert not r.unexplained and r.decrement < 0.5
    iv = r.intervals()
    for n in free:
        assert iv[n][0] <= getattr(TRUTH, n) <= iv[n][1], (n, iv[n])
    one = fit(ds, TRUTH, free=free, start=start, undetermined="warn", final_segment_s=None)
    assert len(one.stages[-1]["simulated_samples"]) == 1
