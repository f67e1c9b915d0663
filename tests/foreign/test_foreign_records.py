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
