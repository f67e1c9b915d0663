"""``nip-twin fit`` on plant recordings written with rosbags (nip_twin.synthetic_plant: standard
types, a mill's names and units, noise on every signal, the twin far from the defaults), and
``nip-twin chart --fit``: the fitted plant's uncertain boundary.

The trajectories are jitcdde's (tests/foreign/jitc.py, not the project's integrator), each
begun 0.3 s after a kick held over the past: the record's first revolution, the fit's
history, is the vibration before it, not a constant (issue 26 item 1).

Bounds (issue 26 item 2): a factor of about 2 above the errors measured on these records by
``python -m tests.fit.test_fit_cli`` (which prints them): critical thickness at 480 / 486 m/min
within a relative 6e-5 of the generator's (measured 1.0e-6, 2.9e-5), chatter frequency within
7e-5 Hz (measured 1.5e-5, 3.4e-5 Hz); the replay against the fitted twin leaves 0.106 of the
default twin's x1 residual and 0.066 of its force residual (asserted < 0.21 and < 0.13) and
predicts the generator's growth rate within 5e-4 1/s (measured 2.3e-4; the default twin is
0.50 1/s off); under hold: penetration the fitted nip's N0 within 3 of its standard errors
(measured −1.37e-5, 1.05 of its standard error 1.30e-5); each of the eight truths inside its 95 % interval (the largest at
0.83 of the half-width).
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from nip_twin.analysis.normal_form import normal_form
from nip_twin.params import NipParameters
from nip_twin.synthetic_plant import far_parameters, standard_layout
from tests.foreign.fixtures import foreign_jitcdde_module  # noqa: F401  (fixture)
from tests.foreign.rigs import write_jitcdde_plant

SPEEDS = (480.0, 486.0)          # unstable and stable for far_parameters() (rightmost root +0.89 / -0.63 1/s)
SELECTION = ["--x1", "/plant/nip/displacement:vector.x", "--x2", "/plant/nip/displacement:vector.y",
             "--unit", "um", "--force", "/plant/nip/force:wrench.force.z", "--force-unit", "kN",
             "--speed", "/plant/nip/speed:data", "--speed-unit", "m/min"]
LOAD = ["--load", "/plant/nip/load:data", "--load-unit", "kN"]
#: The module docstring's bounds (about 2x the errors ``python -m tests.fit.test_fit_cli`` prints).
THICKNESS_ERROR = 6e-5
FREQUENCY_ERROR_HZ = 7e-5
X1_RESIDUAL_RATIO = 0.21
FORCE_RESIDUAL_RATIO = 0.13
GROWTH_ERROR_PER_S = 5e-4


def run(*args, check=True):
    r = subprocess.run([sys.executable, "-m", "nip_twin.cli", *args], capture_output=True, text=True, timeout=600)
    if check and r.returncode != 0:
        raise AssertionError(r.stderr)
    return r


def _make_rig(root, module):
    bags = [root / f"rig_{v:g}" for v in SPEEDS]
    for v, b in zip(SPEEDS, bags):
        write_jitcdde_plant(module, b, far_parameters(speed_mpm=v), standard_layout(), 3.0, seed=int(v))
    out = root / "fitted.yaml"
    r = run("fit", *map(str, bags), *SELECTION, *LOAD, "--out", str(out))
    return root, bags, out, r.stdout, r.stderr


@pytest.fixture(scope="module")
def rig(tmp_path_factory, foreign_jitcdde_module):
    return _make_rig(tmp_path_factory.mktemp("rig"), foreign_jitcdde_module)


def test_fit_is_quiet_and_says_each_thing_once(rig):
    """No numpy/scipy/Python warning reaches the terminal (issue 21 item 4, issue 23 item 10)."""
    *_, text, err = rig
    assert err == "", err
    assert "Warning" not in text and "warnings.warn" not in text
    lines = [ln for ln in text.splitlines() if ln.startswith(("warning:", "note:"))]
    assert len(lines) == len(set(lines)), lines


def test_fitted_file_holds_the_fitted_penetration(rig):
    """The file's nominal_penetration_m is the fitted δ0: read with hold: penetration it is the
    same nip (issue 23 item 3)."""
    _, _, out, *_ = rig
    fitted = NipParameters.from_yaml(out)
    assert fitted.hold == "load"
    assert fitted.nominal_penetration_m == pytest.approx(fitted.penetration_m, rel=1e-12)
    held = fitted.with_values(hold="penetration")
    assert held.static_force_N == pytest.approx(fitted.nominal_force_N, rel=1e-9)


def test_operating_point_after_at_replaces_the_recordings(rig):
    """``BAG@speed_mpm=...`` and ``@nominal_force_N=...`` change the fitted record's point
    (issue 23 item 2): they replace the recorded speed and load, with a note."""
    from nip_twin.bags.selection import Selection
    from nip_twin.fit.records import dataset_from_recording

    _, bags, *_ = rig
    sel = Selection(x1="/plant/nip/displacement:vector.x", x2="/plant/nip/displacement:vector.y", unit="um",
                    force="/plant/nip/force:wrench.force.z", force_unit="kN", speed="/plant/nip/speed:data",
                    speed_unit="m/min", load="/plant/nip/load:data", load_unit="kN")
    base = NipParameters.default()
    plain, _ = dataset_from_recording(bags[0], base, sel)
    over, notes = dataset_from_recording(bags[0], base, sel, overrides={"speed_mpm": 300.0, "nominal_force_N": 45500.0})
    assert plain.speed_mps * 60 == pytest.approx(SPEEDS[0]) and over.speed_mps * 60 == pytest.approx(300.0)
    assert over.nominal_force_N == 45500.0 != plain.nominal_force_N
    assert any("speed_mpm = 300 (given after '@') replaces the recorded 480" in n for n in notes), notes


def _penetration_fit(bag, cfg, out):
    truth = far_parameters()
    return run("fit", str(bag), *SELECTION, "--config", str(cfg), "--hold", "penetration",
               "--set", f"nominal_penetration_m={truth.penetration_m!r}", "--set", "contact_coefficient_N_per_m3=2.5e7",
               "--free", "contact_coefficient_N_per_m3", "relaxation_fraction", "--out", str(out))


def _n0_error(out):
    """(ln of the fitted N0 over the truth's, its standard error) of the saved fit ``out``:
    N0 = S a0³ (1 − c_e) (docs/model.md eq. (13)), the delta method from the fit's covariance
    (d ln N0 = d k_c / k_c − d c_e / (1 − c_e))."""
    saved = json.loads(out.with_suffix(".fit.json").read_text())
    v, se, corr = saved["values"], saved["standard_errors"], np.array(saved["correlation"])
    g = {"contact_coefficient_N_per_m3": 1.0 / v["contact_coefficient_N_per_m3"],
         "relaxation_fraction": -1.0 / (1.0 - v["relaxation_fraction"])}
    gs = np.array([g[n] * se[n] for n in saved["free"]])
    return (math.log(NipParameters.from_yaml(out).nominal_force_N / far_parameters().nominal_force_N),
            float(np.sqrt(gs @ corr @ gs)))


def test_penetration_held_with_the_contact_coefficient_free(rig, tmp_path):
    """The rig's convention (hold: penetration, no load topic): the recorded mean force is N0,
    the contact coefficient is fitted (issue 21 item 3: the former refusal is a fit)."""
    _, bags, *_ = rig
    truth = far_parameters()
    cfg = tmp_path / "rig.yaml"
    truth.to_yaml(cfg)
    out = tmp_path / "pen.yaml"
    r = _penetration_fit(bags[1], cfg, out)
    saved = json.loads(out.with_suffix(".fit.json").read_text())
    lo, hi = saved["intervals_95"]["contact_coefficient_N_per_m3"]
    assert lo <= truth.contact_coefficient_N_per_m3 <= hi, (lo, hi)
    fitted = NipParameters.from_yaml(out)
    assert fitted.hold == "penetration"
    error, se_ln_n0 = _n0_error(out)
    assert abs(error) <= 3.0 * se_ln_n0, (error, se_ln_n0)
    assert se_ln_n0 < 1e-4                      # and the record fixes it (measured 1.30e-5)
    assert r.stderr == ""


def test_fit_recovers_the_plant_within_its_intervals(rig):
    root, _, out, text, _ = rig
    saved = json.loads(out.with_suffix(".fit.json").read_text())
    truth = far_parameters().to_mapping()
    assert set(saved["free"]) == {"mass1_kg", "mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m",
                                  "damping1_Ns_per_m", "damping2_Ns_per_m", "relaxation_fraction",
                                  "contact_coefficient_N_per_m3"}   # the default free set with a force
    for name in saved["free"]:
        lo, hi = saved["intervals_95"][name]
        assert lo <= truth[name] <= hi, (name, truth[name], lo, hi)
        assert saved["verdicts"][name]["status"] == "determined"
    assert "| mass1_kg |" in text and "wrote" in text
    # the parameter file: read back as it is written (a ROS 2 parameter file), the fitted values in it
    fitted = NipParameters.from_yaml(out)
    doc = yaml.safe_load(out.read_text())
    assert list(doc) == ["/**"] and set(doc["/**"]["ros__parameters"]) == set(truth)
    for name in saved["free"]:
        assert getattr(fitted, name) == pytest.approx(saved["values"][name], rel=1e-12)


def test_fitted_twin_predicts_the_generators_stability(rig):
    """The fitted twin's critical thickness at the recordings' speeds within a relative 6e-5 of
    the generator's, its chatter frequency within 7e-5 Hz (issue 15, item 7; the module
    docstring's measured errors)."""
    _, _, out, *_ = rig
    fitted = NipParameters.from_yaml(out)
    assert fitted.nominal_force_N == pytest.approx(far_parameters().nominal_force_N, rel=1e-9)   # the load topic
    assert fitted.speed_mps * 60 == pytest.approx(SPEEDS[0])                  # the first record's speed
    for v in SPEEDS:
        true = normal_form(far_parameters(speed_mpm=v), 1.05e-3)
        got = normal_form(fitted.with_values(speed_mpm=v), 1.05e-3)
        assert got.critical_thickness_m == pytest.approx(true.critical_thickness_m, rel=THICKNESS_ERROR)
        assert abs(got.chatter_frequency_Hz - true.chatter_frequency_Hz) < FREQUENCY_ERROR_HZ


def test_a_load_the_recording_does_not_carry_is_refused(rig):
    """Without the load topic the fit would run at the default N0 (60 kN, the plant has 45 kN)
    and bias every parameter: refused, naming the recorded mean and the fix."""
    _, bags, out, *_ = rig
    r = run("fit", str(bags[0]), *SELECTION, "--out", str(out.with_name("x.yaml")), check=False)
    # the record's mean force (45 kN static, more where the growing vibration is nonlinear)
    assert r.returncode == 2 and re.search(r"averages 45\.\d+ kN but .* N0 is 60 kN", r.stderr), r.stderr
    assert "--load" in r.stderr, r.stderr
    assert not out.with_name("x.yaml").exists()


def test_chart_draws_the_fitted_uncertain_boundary(rig):
    root, _, out, *_ = rig
    png = root / "chart.png"
    run("chart", "--fit", str(out.with_suffix(".fit.json")), "--out", str(png), "--n", "40",
        "--fit-samples", "20")
    data = json.loads(png.with_suffix(".json").read_text())
    p = np.array(data["unstable_probability"])
    counts = np.array(data["unstable_roots"])
    assert p.shape == counts.shape == (40, 40) and data["draws"] == 20
    assert np.all((p >= 0) & (p <= 1))
    # far from the boundary the draws agree with the fitted chart; near it some do not
    assert np.mean((p == 0) == (counts == 0)) > 0.9 and np.mean((p == 1) == (counts > 0)) > 0.9
    assert 0 < np.count_nonzero((p > 0) & (p < 1)) < 0.2 * p.size
    r = run("chart", "--fit", str(out), "--out", str(png), check=False)    # the yaml, not the fit
    assert r.returncode == 2 and "not a saved fit" in r.stderr


def test_replay_reports_the_fitted_twin_beside_the_default_twin(rig):
    """The twin follows the plant: replayed against the fitted file, the residuals are a
    fraction of the default twin's (issue 15, item 6; measured 0.106 for x1, 0.066 for the
    force, asserted with a factor 2) and the growth rate is the generator's root's."""
    _, bags, out, *_ = rig
    r = run("replay", str(bags[1]), *SELECTION, *LOAD, "--config", str(out), "--compare", "default", "--json")
    rep = json.loads(r.stdout)
    other = rep["compared_with"]
    assert other["parameters"] == "the default parameters"
    assert rep["rms_x1_residual_m"] < X1_RESIDUAL_RATIO * other["rms_x1_residual_m"]
    assert rep["rms_force_residual_N"] < FORCE_RESIDUAL_RATIO * other["rms_force_residual_N"]
    truth = json.loads((bags[1] / "truth.json").read_text())["operating_points"][0]["growth_rate_per_s"]
    assert abs(rep["predicted_growth_rate_per_s"] - truth) < GROWTH_ERROR_PER_S
    assert abs(other["predicted_growth_rate_per_s"] - truth) > 0.05
    text = run("replay", str(bags[1]), *SELECTION, *LOAD, "--config", str(out), "--compare", "default").stdout
    assert "beside the twin of the default parameters:" in text


def _print_measured(folder) -> None:
    """The errors the bounds above come from, on the same records and fit."""
    import os
    from pathlib import Path

    from tests.foreign import jitc

    module = jitc.compiled_module(Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE") or Path(folder) / "jitcdde"))
    root, bags, out, *_ = _make_rig(Path(folder), module)
    saved = json.loads(out.with_suffix(".fit.json").read_text())
    truth = far_parameters().to_mapping()
    for name in saved["free"]:
        lo, hi = saved["intervals_95"][name]
        print(f"{name}: relative error {saved['values'][name] / truth[name] - 1:+.2e}, truth at "
              f"{(truth[name] - (lo + hi) / 2) / ((hi - lo) / 2):+.2f} of the 95 % half-width")
    fitted = NipParameters.from_yaml(out)
    for v in SPEEDS:
        true = normal_form(far_parameters(speed_mpm=v), 1.05e-3)
        got = normal_form(fitted.with_values(speed_mpm=v), 1.05e-3)
        print(f"{v:g} m/min: critical thickness relative error {got.critical_thickness_m / true.critical_thickness_m - 1:+.2e}, "
              f"chatter frequency error {got.chatter_frequency_Hz - true.chatter_frequency_Hz:+.2e} Hz")
    rep = json.loads(run("replay", str(bags[1]), *SELECTION, *LOAD, "--config", str(out), "--compare", "default",
                         "--json").stdout)
    other = rep["compared_with"]
    growth = json.loads((bags[1] / "truth.json").read_text())["operating_points"][0]["growth_rate_per_s"]
    print(f"replay at {SPEEDS[1]:g} m/min: fitted / default x1 residual {rep['rms_x1_residual_m'] / other['rms_x1_residual_m']:.3f}, "
          f"force residual {rep['rms_force_residual_N'] / other['rms_force_residual_N']:.3f}; growth rate error "
          f"fitted {rep['predicted_growth_rate_per_s'] - growth:+.2e}, default {other['predicted_growth_rate_per_s'] - growth:+.2e} 1/s")
    cfg, pen = Path(folder) / "rig.yaml", Path(folder) / "pen.yaml"
    far_parameters().to_yaml(cfg)
    _penetration_fit(bags[1], cfg, pen)
    error, se = _n0_error(pen)
    print(f"hold penetration: N0 of the fitted nip, ln error {error:+.2e}, its standard error {se:.2e}")


if __name__ == "__main__":      # python -m tests.fit.test_fit_cli (from the repository root)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        _print_measured(d)
