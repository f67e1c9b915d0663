"""The foreign records themselves: read back with rosbags' AnyReader (not the project's
reader), noise on every signal at the stated level, truth beside them, and jitcdde's
trajectory growing/decaying at the rate the project's linear analysis gives (an outside
check of both: the envelope of the noise-free jitcdde run against the rightmost root)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

rosbags = pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader  # noqa: E402

from .rigs import draw_rig  # noqa: E402


def _read(path):
    out = {}
    with AnyReader([Path(path)]) as r:
        for c, t, raw in r.messages():
            out.setdefault(c.topic, []).append(r.deserialize(raw, c.msgtype))
    return out


def test_rigs_are_drawn_wide_and_not_identical():
    from nip_twin.params import NipParameters

    b = NipParameters.default()
    rigs = [draw_rig(s) for s in range(10)]
    assert all(not r.identical_rolls for r in rigs)
    m = np.array([r.mass1_kg / b.mass1_kg for r in rigs])
    c = np.array([r.damping2_Ns_per_m / b.damping2_Ns_per_m for r in rigs])
    assert m.min() >= 0.6 and m.max() <= 1.4 and np.ptp(m) > 0.3
    assert c.min() >= 0.3 and c.max() <= 4.0
    assert draw_rig(3) == draw_rig(3)


def test_decaying_record_noise_truth_and_rate(foreign_record):
    rec = foreign_record(kind="decaying", seed=1)
    truth = json.loads((rec.path / "truth.json").read_text())
    assert truth["generator"] == "jitcdde" and truth["kind"] == "decaying"
    msgs = _read(rec.path)
    probes = next(v for k, v in msgs.items() if k.endswith("/probes"))
    x1 = np.array([m.vector.y for m in probes]) * 1e-6
    assert len(x1) == truth["samples"]
    assert np.std(x1 - rec.clean["x1"]) == pytest.approx(rec.noise["displacement_m"], rel=0.05)
    cell = next(v for k, v in msgs.items() if k.endswith("/load_cell"))
    f = np.array([m.wrench.force.x for m in cell]) * 1e3
    assert np.std(f - rec.clean["force"]) == pytest.approx(rec.noise["force_N"], rel=0.05)
    # mid-vibration at the start (not a state held over a constant past)
    assert abs(rec.clean["v1"][0]) > 1e-4
    # the true envelope decays at the rightmost root's rate (linear phase, above 1 µm)
    t, a = rec.clean["envelope_y_t"], rec.clean["envelope_y_first_harmonic"]
    keep = (a > 1e-7) & (a < 1e-5) & (t > 0.5)
    slope = np.polyfit(t[keep], np.log(a[keep]), 1)[0]
    op = truth["operating_points"][0]
    assert slope == pytest.approx(op["growth_rate_per_s"], abs=0.02), (slope, op)


def test_growing_record_grows_at_the_root_saturates_and_the_true_twin_follows(foreign_record):
    """Rig 1 at its growing point (+0.73 1/s): jitcdde's envelope grows at the rightmost
    root's rate and saturates; the project's twin at the rig's parameters, started from the
    record's first revolution (nip_twin.history, from the noisy probes read back), stays at
    the sensor noise: residual RMS <= 1.5x the noise (issue 20's target)."""
    rec = foreign_record(kind="growing", seed=1)
    op = rec.truth["operating_points"][0]
    t, a = rec.clean["envelope_y_t"], rec.clean["envelope_y_first_harmonic"]
    keep = a < 2e-5                                       # linear phase (y below 2e-5 m)
    assert keep.sum() > 50
    slope = np.polyfit(t[keep], np.log(a[keep]), 1)[0]
    assert slope == pytest.approx(op["growth_rate_per_s"], abs=0.02), (slope, op)
    last = t > t[-1] - 1.0
    end_slope = np.polyfit(t[last], np.log(a[last]), 1)[0]
    assert abs(end_slope) < 0.1 * op["growth_rate_per_s"], end_slope          # saturated
    assert a[-1] > 5 * a[0]

    r1, r2 = _twin_residuals(rec)
    assert r1 <= 1.5 and r2 <= 1.5, (r1, r2)


def _twin_residuals(rec):
    """Residual RMS per noise of x1 and x2: the project's twin at the rig's parameters from
    the record's first revolution (nip_twin.history) against the clean signals plus the
    recorded noise (the probes read back)."""
    from nip_twin.history import history_from_record, twin_from_history

    probes = next(v for k, v in _read(rec.path).items() if k.endswith("/probes"))
    x1 = np.array([m.vector.y for m in probes]) * 1e-6
    x2 = np.array([m.vector.z for m in probes]) * 1e-6
    hist = history_from_record(rec.clean["t"], rec.params, x1=x1, x2=x2)
    twin = twin_from_history(hist, rec.params, 2500.0)
    n = x1.size - hist.start_index - 1
    out = twin.advance_steps(n * twin.record_every)
    k = hist.start_index + 1
    noise = rec.noise["displacement_m"]
    return [float(np.sqrt(np.mean((g - m[k:]) ** 2)) / noise) for g, m in ((out.x1, x1), (out.x2, x2))]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))
def test_every_kind_of_the_rigs(foreign_record, seed):
    """Slow tier: every kind each of rigs 0..11 has (tests/foreign/rigs.kinds_available):
    jitcdde's envelope in its linear phase at the rightmost root's rate (0.02 1/s growing,
    0.05 1/s decaying, issue 20's bounds), and the twin from the record's first revolution
    at the noise (<= 1.5x). Run here: all 11 rigs that have points pass (rig 9 skipped),
    ≈ 8 min wall on the shared 2-core machine."""
    from .rigs import kinds_available

    if not kinds_available(seed):
        pytest.skip(f"rig {seed} has no operating point of any kind (tests/foreign/rigs.py)")
    for kind in kinds_available(seed):
        rec = foreign_record(kind=kind, seed=seed)
        op = rec.truth["operating_points"][0]
        t, a = rec.clean["envelope_y_t"], rec.clean["envelope_y_first_harmonic"]
        if kind != "settled":
            keep = (a < 2e-5) & (a > 2e-7) & (t > 0.3)
            slope = np.polyfit(t[keep], np.log(a[keep]), 1)[0]
            tol = 0.02 if kind == "growing" else 0.05
            assert slope == pytest.approx(op["growth_rate_per_s"], abs=tol), (kind, slope, op)
        else:
            assert np.ptp(a) < 0.01 * a.mean(), kind           # settled: the envelope is flat
        r1, r2 = _twin_residuals(rec)
        assert r1 <= 1.5 and r2 <= 1.5, (kind, r1, r2)
