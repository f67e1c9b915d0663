"""What the signals determine, said (issue 15 item 2): the verdicts and their reasons.

* both rolls and the force: everything determined (tests/fit/test_fit.py);
* x1 alone: roll 2 only weakly, "without a roll-2 signal ... mix in x1" (x2 beside it
  narrows roll 2's intervals several-fold);
* no force and only a small decay: the mass scale is free — refused before fitting, or,
  just above the refusal threshold, "not determined" after it (FitError with the result);
* no force, a decay of 7 % of δ0: the scale only weakly, by the contact nonlinearity; the
  combinations the record fixes are reported and hold the truth;
* the default free list per signal set.
"""

import warnings

import pytest

from nip_twin.fit import FitError, coordinates, default_free, fit
from nip_twin.fit.solver import NO_SCALE

from fit_records import SCALE8, STABLE_MPM, TRUTH, dataset, pair

PERTURBED = TRUTH.replace(**{n: getattr(TRUTH, n) * 1.05 for n in SCALE8 if n != "relaxation_fraction"})


def test_default_free_lists():
    with_force = default_free(["x1", "x2", "force"])
    assert "mass1_kg" in with_force and len(with_force) == 8
    no_force = default_free(["x1", "x2"])
    assert "mass1_kg" not in no_force and "mass2_kg" in no_force
    assert "mass1_kg" in default_free(["x1", "x2"], large_amplitude=True)
    assert "elastic_modulus_Pa" in default_free(["x1"], contact_law="viscoelastic")
    assert "nip_damping_Ns_per_m" not in with_force


def test_x1_alone_leaves_roll_two_weak():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = fit(pair(2.0, ("x1",), seed=5), PERTURBED, free=list(SCALE8), undetermined="warn")
    # A long, curved valley: the fit ends somewhere along it (at the noise level), so only
    # the verdicts are asserted here, not the values.
    assert r.cost < 0.52 * r.n_residuals
    weak = [n for n in ("mass2_kg", "stiffness2_N_per_m", "damping2_Ns_per_m") if r.verdicts[n].status != "determined"]
    assert weak, r.verdicts
    assert any("without a roll-2 signal" in r.verdicts[n].reason and "mix in x1" in r.verdicts[n].reason
               for n in weak)
    assert any("weakly determined" in w for w in r.warnings)
    assert not caught                               # said in r.warnings, no Python warning
    assert len(r.warnings) == len(set(r.warnings))  # each once
    both = fit(pair(2.0, ("x1", "x2"), seed=5), PERTURBED, free=list(SCALE8), undetermined="warn")
    for n in ("mass2_kg", "stiffness2_N_per_m"):
        assert both.verdicts[n].half_width < r.verdicts[n].half_width / 3, n


def test_no_force_small_decay_refuses_the_mass_scale():
    ds = [dataset(STABLE_MPM, 1.0, ("x1", "x2"), seed=1, initial=(3e-6, 0.0, 0.0, 0.0))]
    with pytest.raises(FitError, match="without a force signal only ratios of masses") as err:
        fit(ds, PERTURBED, free=list(SCALE8))
    assert f"|y|/δ0 = " in str(err.value) and "add the force signal" in str(err.value)
    assert 3e-6 / TRUTH.penetration_m < NO_SCALE


def test_no_force_decay_fixes_the_scale_only_weakly():
    ds = [dataset(STABLE_MPM, 2.0, ("x1", "x2"), seed=2)]
    r = fit(ds, PERTURBED, free=list(SCALE8), undetermined="warn")
    assert any("only weakly determined" in w for w in r.warnings)
    v = r.verdicts["mass1_kg"]
    assert v.status != "determined"
    assert "without a force signal only ratios of masses" in v.reason
    assert r.verdicts["relaxation_fraction"].status == "determined"
    # the combinations the record fixes are reported, each within ±10 % (95 %), and each
    # holds the truth within 1.5 of its 95 % half-widths (≈ 3 standard errors)
    assert len(r.combinations) >= 4 and all(c["half_width"] <= 0.1 for c in r.combinations)
    for c in r.combinations:
        true = sum(d * coordinates.to_fit(n, getattr(TRUTH, n)) for n, d in c["coefficients"].items())
        assert abs(c["value"] - true) <= 1.5 * c["half_width"], c["text"]


def test_not_determined_raises_with_the_result():
    ds = [dataset(STABLE_MPM, 1.0, ("x1", "x2"), seed=4, initial=(6e-6, 0.0, 0.0, 0.0))]
    assert 6e-6 / TRUTH.penetration_m > NO_SCALE          # past the refusal before the fit
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FitError, match="not determined by the records") as err:
            fit(ds, PERTURBED, free=list(SCALE8))
    r = err.value.result
    assert r.verdicts["contact_coefficient_N_per_m3"].status == "not determined"
    assert r.verdicts["mass1_kg"].status != "determined"
    assert "'contact_coefficient_N_per_m3'" in str(err.value) and "without a force signal" in str(err.value)
    assert r.verdicts["relaxation_fraction"].status == "determined"
