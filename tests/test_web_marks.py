"""Barring on the web (nip_twin/web_marks.py) against a hand computation (docs/monitor.md,
"Barring on the web": λ = v / f, m = C / λ = f / f_rot)."""

import json
import math

import pytest

from nip_twin import web_marks as wm
from nip_twin.params import NipParameters

from tests.bags.bag_helpers import UNSTABLE, needs_samples

# Hand computation: v = 600 m/min = 10 m/s, f = 115.75 Hz ± 0.5 Hz,
# C1 = 1.728 m (cover), C2 = 2π · 0.3 m = 1.884955592 m (steel)
#   λ    = 10 / 115.75                = 0.0863930886 m = 86.3930886 mm
#   σ_λ  = 10 · 0.5 / 115.75²          = 5 / 13398.0625 = 3.7318e-4 m
#   m1   = 1.728 · 115.75 / 10          = 20.0016  -> nearest 20, closeness 0.0016 (close)
#   m2   = 1.884955592 · 11.575         = 21.818361 -> nearest 22, closeness 0.181639 (not close)
#   σ_m1 = 1.728 · 0.5 / 10 = 0.0864;   σ_m2 = 1.884955592 · 0.05 = 0.0942478
#   f_rot1 = 10 / 1.728 = 5.787037 Hz;  f_rot2 = 10 / 1.884955592 = 5.305164 Hz
V, F, FSE = 10.0, 115.75, 0.5
C = (1.728, 2.0 * math.pi * 0.3)


def test_hand_computation():
    m = wm.web_marks(V, F, C, FSE)
    assert m.mark_spacing_m == pytest.approx(0.0863930886, rel=1e-9)
    assert m.mark_spacing_se_m == pytest.approx(3.7318e-4, rel=1e-4)
    r1, r2 = m.rolls
    assert (r1.key, r2.key) == ("roll1", "roll2")
    assert r1.marks_per_rev == pytest.approx(20.0016, rel=1e-12)
    assert r1.nearest == 20 and r1.closeness == pytest.approx(0.0016, abs=1e-10) and r1.close
    assert r2.marks_per_rev == pytest.approx(21.818361, rel=1e-7)
    assert r2.nearest == 22 and r2.closeness == pytest.approx(0.181639, abs=1e-6) and not r2.close
    assert r1.marks_per_rev_se == pytest.approx(0.0864, rel=1e-12)
    assert r2.marks_per_rev_se == pytest.approx(0.0942478, rel=1e-6)
    assert r1.rotation_Hz == pytest.approx(5.787037, rel=1e-6)
    assert r2.rotation_Hz == pytest.approx(5.305164, rel=1e-6)
    # m = f / f_rot: the two forms of the formula agree
    assert r2.marks_per_rev == pytest.approx(F / r2.rotation_Hz, rel=1e-12)
    assert m.close_rolls == ["roll1"]
    text = m.describe()
    assert "86.39 ± 0.37 mm" in text and "roll 1 (covered): 20.00 ± 0.086 marks/rev, 0.00 from 20" in text
    assert "may take the pattern" in text and "roll 2 (steel): 21.82 ± 0.094 marks/rev, 0.18 from 22" in text


def test_threshold_is_the_stated_one():
    # m1 = 1.728 f / 10: f = 20.04 · 10 / 1.728 gives closeness 0.04 (close), 20.06 gives 0.06 (not)
    assert wm.CLOSE_THRESHOLD == 0.05
    near = wm.web_marks(V, 20.04 * V / C[0], C).rolls[0]
    far = wm.web_marks(V, 20.06 * V / C[0], C).rolls[0]
    assert near.close and near.closeness == pytest.approx(0.04, abs=1e-12)
    assert not far.close and far.closeness == pytest.approx(0.06, abs=1e-12)
    below = wm.web_marks(V, 19.97 * V / C[0], C).rolls[0]       # from below: nearest 20, 0.03
    assert below.nearest == 20 and below.close and below.closeness == pytest.approx(0.03, abs=1e-12)


def test_from_parameters_cover_marks_are_f_tau():
    p = NipParameters.default().with_values(speed_mpm=600.0, radius2_m=0.3)
    m = wm.for_params(p, F, FSE)
    assert wm.roll_circumferences_m(p) == (p.cover_circumference_m, pytest.approx(C[1], rel=1e-15))
    # m1 = C1 f / v = f τ (τ = C1 / v, docs/model.md)
    assert m.rolls[0].marks_per_rev == pytest.approx(F * p.delay_s, rel=1e-12)
    assert m.rolls[0].marks_per_rev == pytest.approx(1.728 * F / 10.0, rel=1e-12)


def test_unknown_frequency_and_bad_input():
    for f in (math.nan, 0.0, -3.0, math.inf):
        m = wm.web_marks(V, f, C)
        assert not m.known and math.isnan(m.mark_spacing_m)
        assert all(math.isnan(r.marks_per_rev) and r.nearest == 0 and not r.close for r in m.rolls)
        assert m.describe() == "marks on the web: n/a (no frequency)"
    st = wm.unknown().status_fields()
    assert math.isnan(st["mark_spacing"]) and st["marks_nearest_roll1"] == 0 and st["marks_close_roll"] == ""
    with pytest.raises(ValueError, match=r"speed_mps = -1\.0 is out of range"):
        wm.web_marks(-1.0, F, C)
    with pytest.raises(ValueError, match=r"circumference of roll 2 \(steel\) = 0\.0"):
        wm.web_marks(V, F, (1.7, 0.0))
    # no standard error: the values stand, their errors are NaN
    m = wm.web_marks(V, F, C)
    assert math.isnan(m.mark_spacing_se_m) and math.isnan(m.rolls[0].marks_per_rev_se)


def test_outputs_are_strict_json_and_carry_the_values():
    d = wm.web_marks(V, F, C, FSE).as_dict()
    back = json.loads(json.dumps(d, allow_nan=False))
    assert back["rolls"]["roll1"]["nearest"] == 20 and back["close_rolls"] == ["roll1"]
    assert back["mark_spacing_m"] == pytest.approx(0.0863930886, rel=1e-9)
    json.dumps(wm.web_marks(V, math.nan, C).as_dict(), allow_nan=False)   # NaN -> null
    kv = dict(wm.web_marks(V, F, C, FSE).key_values())
    assert kv["mark_spacing_mm"] == "86.39" and kv["marks_close_roll"] == "roll1"
    assert kv["marks_closeness_roll2"] == "0.182"
    st = wm.web_marks(V, F, C, FSE).status_fields()
    assert st["marks_nearest_roll2"] == 22 and st["marks_close_roll"] == "roll1"


@pytest.mark.slow   # one replay with its prediction: ~20 s of CPU
@needs_samples
def test_replay_report_says_the_marks():
    """The replay's marks are the formula at the report's own speed and batch-fit frequency."""
    from nip_twin.replay import format_report, replay_recording

    r = replay_recording(UNSTABLE)
    v, f, fse = r.speed_mpm / 60.0, r.measured_frequency_Hz, r.measured_frequency_se_Hz
    assert math.isfinite(f) and math.isfinite(fse)
    d = r.web_marks
    assert d["mark_spacing_m"] == pytest.approx(v / f, rel=1e-12)
    assert d["mark_spacing_se_m"] == pytest.approx(v * fse / f ** 2, rel=1e-12)
    c1 = NipParameters.default().cover_circumference_m
    assert d["rolls"]["roll1"]["marks_per_rev"] == pytest.approx(c1 * f / v, rel=1e-12)
    assert d["text"] in format_report(r).splitlines()
    assert json.loads(json.dumps(r.as_dict(), allow_nan=False))["web_marks"]["rolls"]["roll2"]["nearest"] >= 1


@pytest.mark.slow   # one prediction: ~6 s of CPU
def test_predict_says_the_marks_at_the_chatter_frequency(capsys):
    from nip_twin import cli

    assert cli.main(["predict", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    d = out["web_marks_at_chatter"]
    f = out["chatter_frequency_Hz"]
    assert d["frequency_Hz"] == f and d["mark_spacing_m"] == pytest.approx(490.0 / 60.0 / f, rel=1e-12)
    assert d["rolls"]["roll1"]["marks_per_rev"] == pytest.approx(1.728 * f / (490.0 / 60.0), rel=1e-12)
    assert d["mark_spacing_se_m"] is None          # a predicted frequency has no standard error
