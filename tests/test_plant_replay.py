"""The replay (nip_twin/replay/) on foreign plant records (issue 20 "Done when", issue 26 items
1-4): written with rosbags under a mill's names, axes and units (tests/foreign/rigs.py), a rig
drawn far from the defaults (rolls not identical), noise on every signal (0.2 µm, 50 N,
0.02 g), the trajectory from jitcdde (not the project's integrator), each record starting
mid-vibration after a discarded warm-up. Truth comes from the generator, never from the code
under test: the true envelope per cycle of the noise-free jitcdde run (truth.json
``envelope_end``: half peak-to-peak of x1 − x2 over the last cycle, which ends within one
period of the record's end), the rightmost root at the point (truth.json, the writer's), the
noise levels the generator added.

Bounds (issue 26 item 2: a small stated factor above the error measured on these records,
rig 1, by ``python docs/scripts/replay_foreign.py``; intervals at 95 %): amplitude within 1 %
of the true envelope at the end (measured +0.25 % growing, +0.13 % settled; 0.1-0.6 % over
rigs, issue 20); growth rate within 0.02 1/s growing (2x the measured −0.0098: a bias of 2.8
standard errors, the nonlinear record's growth over the window is below the linear root's as
the saturation nears, so no 95 % interval is asserted there) and within 0.05 1/s and 1.96 of
its standard errors on the decay into the noise (measured −0.011, se 0.038); frequency within
0.006 Hz (2x the docs' ≤ 0.003 Hz; measured 1.7e-5 growing, 0.0026 decaying) and 1.96 of its
standard errors; the regime right (truth: the noise-free envelope's slope over the last
second, or the envelope under the noise); the twin at the generator's parameters: free-run
residual x1 ≤ 1.1x the sensor noise (measured 0.99-1.003x) and an innovation ≤ 1.1x the
sensor noise of x1 − x2 (measured 0.99-1.007x); at the default parameters "model mismatch"
(innovation 330x the floor, > 10x asserted).
The measured figures: ``python docs/scripts/replay_foreign.py`` (the same records and replays).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from nip_twin import cli
from nip_twin.bags import BagError
from nip_twin.bags.selection import Selection, load_selection
from nip_twin.params import NipParameters
from nip_twin.replay import format_report, replay_plant, replay_signals
from tests.foreign.fixtures import foreign_jitcdde_module, foreign_record  # noqa: F401

SEED = 1          # rig 1: a growing point at 534 m/min (+0.733 1/s), a decaying one at 484 (−1.477)


def _selection(rec, **kw) -> Selection:
    from tests.foreign.rigs import mill_layout

    ch = {c.topic.rsplit("/", 1)[-1]: c.topic for c in mill_layout(rec.seed)}
    base = dict(x1=f"{ch['probes']}:vector.y", x2=f"{ch['probes']}:vector.z", unit="um",
                force=f"{ch['load_cell']}:wrench.force.x", force_unit="kN",
                speed=f"{ch['line_speed']}:data", speed_unit="m/min")
    base.update(kw)
    return Selection(**base)


def _true_regime(rec) -> str:
    """From the noise-free envelope: its slope over the last second, or under the noise."""
    t, a = rec.clean["envelope_y_t"], rec.clean["envelope_y_half_peak_to_peak"]
    if a[-1] < 5 * rec.noise["displacement_m"]:
        return "STABLE"
    last = t >= t[-1] - 1.0
    slope = np.polyfit(t[last], np.log(a[last]), 1)[0]
    return "GROWING" if slope > 0.02 else ("STABLE" if slope < -0.02 else "LIMIT_CYCLE")


@pytest.fixture(scope="module")
def replays(foreign_record):  # noqa: F811
    """Each kind replayed at the generator's parameters (and the growing one at the defaults):
    the selection is read once per record."""
    out = {}
    for kind in ("growing", "decaying", "settled"):
        rec = foreign_record(kind=kind, seed=SEED)
        ps = load_selection(rec.path, _selection(rec))
        out[kind] = (rec, replay_signals(ps, rec.params))
        if kind == "growing":
            out["default"] = (rec, replay_signals(ps, NipParameters.default()))
    return out


@pytest.mark.parametrize("kind", ["growing", "decaying", "settled"])
def test_measured_from_the_data_and_the_true_twin_follows(replays, kind):
    rec, r = replays[kind]
    text = format_report(r)
    root = rec.truth["operating_points"][0]
    noise = rec.noise["displacement_m"]
    assert not rec.params.identical_rolls and r.signal == "y"
    assert r.measured_regime == _true_regime(rec), text
    true_end = rec.truth["envelope_end"]["y"]["half_peak_to_peak"]
    if kind == "decaying":
        # decayed into the noise: the amplitude is said absent, not printed as a number
        assert math.isnan(r.measured_amplitude) and "measured amplitude of x1 − x2: absent" in text, text
        assert r.measured_regime_reason.startswith("at the noise floor")
    else:
        assert r.measured_amplitude == pytest.approx(true_end, rel=0.01), text
    if kind == "settled":
        # a settled cycle has no linear phase: growth and frequency of it are absent
        assert r.linear_phase_s is None and math.isnan(r.measured_growth_rate_per_s), text
        assert "measured growth rate and frequency of the linear phase: absent" in text
    else:
        bound = 0.02 if kind == "growing" else 0.05
        g_err = r.measured_growth_rate_per_s - root["growth_rate_per_s"]
        f_err = r.measured_frequency_Hz - root["frequency_Hz"]
        assert abs(g_err) < bound, text
        if kind == "decaying":       # noise-dominated: the 95 % interval holds the root
            assert abs(g_err) <= 1.96 * r.measured_growth_rate_se_per_s, text
        assert abs(f_err) < 0.006 and abs(f_err) <= 1.96 * r.measured_frequency_se_Hz, text
        assert 0 < r.measured_growth_rate_se_per_s < bound and r.measured_frequency_se_Hz > 0
    # the twin at the generator's parameters, from the recorded history, kept synchronised
    assert r.rms_x1_residual_m <= 1.1 * noise, text
    assert r.innovation_rms <= 1.1 * math.sqrt(2.0) * noise and not r.model_mismatch, text
    assert r.regime_agreement, text
    assert "± n/a" not in text and "n/a" not in text


def test_the_default_twin_is_a_model_mismatch(replays):
    rec, r = replays["default"]
    _, right = replays["growing"]
    text = format_report(r)
    assert r.model_mismatch and r.innovation_ratio > 10, text
    assert "MODEL MISMATCH" in text
    # what is measured does not depend on the twin
    for k in ("measured_amplitude", "measured_growth_rate_per_s", "measured_frequency_Hz", "measured_regime"):
        assert getattr(r, k) == getattr(right, k)
    assert r.rms_x1_residual_m > 50 * rec.noise["displacement_m"]


def test_accelerometers_give_a_displacement_amplitude(foreign_record):  # noqa: F811
    """Bearing accelerometers only, on two topics (g, roll 2 upside down): the amplitude of
    x1 − x2 from a1 − a2 divided by |λ|²; the twin started from the accelerations integrated
    in the band (nip_twin/history.py) keeps the cycle's amplitude (measured +0.18 % of the
    true envelope, asserted within 1 %; the measured first harmonic −0.24 %, within 1 %); kept synchronised from them (restarted every revolution, its state refined against
    the accelerations), its innovation of a1 − a2 is at the noise floor (≤ 1.5×, the issue's
    bound; measured 1.41×, docs/scripts/replay_foreign.py), and the default twin's is a model
    mismatch (measured 101×)."""
    from tests.foreign.rigs import mill_layout

    rec = foreign_record(kind="settled", seed=SEED)
    ch = {c.topic.split("/")[-2] if c.topic.endswith("imu") else c.topic.rsplit("/", 1)[-1]: c.topic
          for c in mill_layout(rec.seed)}
    sel = Selection(x1=f"{ch['bearing_ds']}:linear_acceleration.x", x2=f"{ch['bearing_ts']}:-linear_acceleration.x",
                    unit="g", speed=f"{ch['line_speed']}:data", speed_unit="m/min")
    ps = load_selection(rec.path, sel)
    assert ps.accel1 is not None and ps.accel2 is not None and ps.x1 is None
    assert np.std(ps.accel1 - rec.clean["a1"]) == pytest.approx(rec.noise["acceleration_m_per_s2"], rel=0.05)
    r = replay_signals(ps, rec.params)
    text = format_report(r)
    true_end = rec.truth["envelope_end"]["y"]["first_harmonic"]
    # |λ|² converts the fundamental; the harmonics of a²-weighted acceleration do not follow
    assert r.measured_amplitude == pytest.approx(true_end, rel=0.01), text
    assert "divided by |λ|^2" in text and "(accelerations;" in r.twin_start, text
    assert r.twin_amplitude == pytest.approx(rec.truth["envelope_end"]["y"]["half_peak_to_peak"], rel=0.01), text
    assert r.measured_regime == "LIMIT_CYCLE"
    # the synchronised twin from the accelerations: at the noise floor of a1 − a2 (the ratio
    # is scale-free: the same in m/s² and in displacement terms)
    assert r.innovation_revolutions >= 10, text
    assert r.innovation_ratio <= 1.5 and not r.model_mismatch, text
    assert "innovation from the bearing accelerations" in " ".join(r.notes), r.notes
    wrong = replay_signals(ps, NipParameters.default())
    assert wrong.model_mismatch and wrong.innovation_ratio > 10, format_report(wrong)


def test_force_only_cli(foreign_record, tmp_path, capsys):  # noqa: F811
    """The force alone (kN): the twin's history from the force; growth and frequency of the
    decay measured on the force, each within 1.96 of its standard errors of the root (95 %;
    measured 0.0026 ± 0.0022 Hz, −0.019 ± 0.014 1/s), the frequency within 0.006 Hz and the
    growth rate within 0.05 1/s."""
    rec = foreign_record(kind="decaying", seed=SEED)
    cfg = tmp_path / "rig.yaml"
    rec.params.to_yaml(cfg)
    sel = _selection(rec)
    argv = ["replay", str(rec.path), "--force", sel.force, "--force-unit", "kN", "--speed", sel.speed,
            "--speed-unit", "m/min", "--config", str(cfg), "--json"]
    assert cli.main(argv) == 0
    rep = json.loads(capsys.readouterr().out)
    root = rec.truth["operating_points"][0]
    assert rep["signal"] == "force" and rep["measured_regime"] == "STABLE"
    f_err = rep["measured_frequency_Hz"] - root["frequency_Hz"]
    g_err = rep["measured_growth_rate_per_s"] - root["growth_rate_per_s"]
    assert abs(f_err) < 0.006 and abs(f_err) <= 1.96 * rep["measured_frequency_se_Hz"], rep
    assert abs(g_err) < 0.05 and abs(g_err) <= 1.96 * rep["measured_growth_rate_se_per_s"], rep
    assert "force" in rep["twin_start"] and rep["innovation_rms"] is None
    assert rep["absent"]["innovation"].startswith("needs both displacements")


def test_a_force_in_kN_read_as_N_is_refused(foreign_record):  # noqa: F811
    """The recorded force's mean against the twin's static force (the live monitor's check,
    nip_twin.signal_checks.force_unit_problem): 60 kN read as 60 N is named, with the unit."""
    rec = foreign_record(kind="decaying", seed=SEED)
    with pytest.raises(BagError) as e:
        replay_plant(rec.path, _selection(rec, force_unit="N"), base_params=rec.params)
    assert "field 'wrench.force.x'" in str(e.value) and "is the unit kN?" in str(e.value), str(e.value)
