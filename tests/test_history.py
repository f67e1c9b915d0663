"""The record as the twin's history (nip_twin.history).

The target (issue 20 item 1): the true twin, started from a noisy record's first revolution
with the project's integrator and its ``past`` argument, stays at the sensor noise for 20 s:
residual RMS <= 1.5x the noise (0.2 µm). The record begins mid-vibration: it is cut from a run
whose own past is the vibration before it, not a state held constant. A linear interpolation
of the same history is visibly worse (measured: 2.4x the noise against 1.05x on the settled
cycle below), which shows that the Hermite interpolation matters.
"""

from __future__ import annotations

import numpy as np
import pytest

from nip_twin.history import history_from_record, twin_from_history
from nip_twin.integrator import NipIntegrator, Samples
from nip_twin.synthetic_plant import far_parameters

FS = 2500.0
NOISE_M = 2e-7
RUN_S = 20.0


def _record(speed_mpm, warm_s, then_mpm=None):
    """A run of the project's integrator (step 1e-4 s, samples at 2.5 kHz) cut after
    ``warm_s`` of vibration; with ``then_mpm`` the speed changes 0.1 s into the record."""
    p = far_parameters(speed_mpm=speed_mpm)
    integ = NipIntegrator(p, dt_s=1e-4, initial=(1e-6, 0.0, 0.0, 0.0), record_every=4)
    integ.advance(warm_s)
    if then_mpm is None:
        return p, integ.advance(RUN_S + 0.5), None
    a = integ.advance(0.1)
    integ.set_parameters(p.with_values(speed_mpm=then_mpm))
    b = integ.advance(RUN_S + 0.4)
    rec = Samples(*(np.concatenate([getattr(a, f), getattr(b, f)]) for f in Samples.__dataclass_fields__))
    speed = np.where(np.arange(rec.t.size) < a.t.size, speed_mpm / 60.0, then_mpm / 60.0)
    return p.with_values(speed_mpm=then_mpm), rec, speed


@pytest.fixture(scope="module")
def settled():
    """500 m/min: a settled cycle of x1 ≈ 180 µm with 18 % contact loss."""
    p, rec, _ = _record(500.0, 6.0)
    rng = np.random.default_rng(1)
    return p, rec, rec.x1 + rng.normal(0, NOISE_M, rec.t.size), rec.x2 + rng.normal(0, NOISE_M, rec.t.size)


def _residual(p, rec, x1n, x2n, hist):
    twin = twin_from_history(hist, p, FS)
    n = int(RUN_S * FS)
    out = twin.advance_steps(n * twin.record_every)
    k = hist.start_index + 1
    assert np.allclose(out.t + hist.start_s, rec.t[k:k + n] - rec.t[0], atol=1e-9)
    return (np.sqrt(np.mean((out.x1 - x1n[k:k + n]) ** 2)) / NOISE_M,
            np.sqrt(np.mean((out.x2 - x2n[k:k + n]) ** 2)) / NOISE_M)


def test_settled_cycle_from_both_displacements_stays_at_the_noise(settled):
    p, rec, x1n, x2n = settled
    assert rec.contact_lost.mean() > 0.1                   # the non-smooth regime
    t = rec.t - rec.t[0]
    hist = history_from_record(t, p, x1=x1n, x2=x2n)
    assert hist.source == "displacements"
    assert hist.delay_s == pytest.approx(p.delay_s, rel=1e-9)
    assert hist.start_s >= p.delay_s
    r1, r2 = _residual(p, rec, x1n, x2n, hist)
    assert r1 <= 1.5 and r2 <= 1.5, (r1, r2)
    lin = history_from_record(t, p, x1=x1n, x2=x2n, interpolation="linear")
    l1, l2 = _residual(p, rec, x1n, x2n, lin)
    assert l1 > 1.5 and l1 > 1.5 * r1, (l1, r1)            # the Hermite matters


def test_difference_only_assumes_the_split_and_says_so(settled):
    p, rec, x1n, x2n = settled
    hist = history_from_record(rec.t - rec.t[0], p, y=x1n - x2n)
    assert hist.source == "difference"
    assert any("split from x1 − x2" in a for a in hist.assumed)
    r1, r2 = _residual(p, rec, x1n, x2n, hist)
    assert r1 <= 1.5 and r2 <= 1.5, (r1, r2)


def test_growing_record_from_the_force_only():
    """482 m/min, growing from 8 µm to 80 µm (no contact loss): the penetration from the force."""
    p, rec, _ = _record(482.0, 6.0)
    rng = np.random.default_rng(2)
    x1n = rec.x1 + rng.normal(0, NOISE_M, rec.t.size)
    x2n = rec.x2 + rng.normal(0, NOISE_M, rec.t.size)
    force = rec.force + rng.normal(0, 50.0, rec.t.size)
    assert not rec.contact_lost.any()
    assert np.abs(rec.x1[-2500:]).max() > 5 * np.abs(rec.x1[:2500]).max()
    hist = history_from_record(rec.t - rec.t[0], p, force_N=force)
    assert hist.source == "force" and hist.start_s > 2 * p.delay_s   # the second revolution
    assert any("inverting the contact law" in a for a in hist.assumed)
    r1, r2 = _residual(p, rec, x1n, x2n, hist)
    assert r1 <= 1.5 and r2 <= 1.5, (r1, r2)


def test_start_during_a_speed_change():
    """500 -> 510 m/min 0.1 s into the record: the delay at the start is between C/v_old and
    C/v_new, as the integrator's own (docs/model.md eq. (10)), and the twin follows."""
    p, rec, speed = _record(500.0, 6.0, then_mpm=510.0)
    rng = np.random.default_rng(3)
    x1n = rec.x1 + rng.normal(0, NOISE_M, rec.t.size)
    x2n = rec.x2 + rng.normal(0, NOISE_M, rec.t.size)
    hist = history_from_record(rec.t - rec.t[0], p, x1=x1n, x2=x2n, speed_mps=speed)
    c = p.cover_circumference_m
    # the delayed time solves σ(t_d) = σ(t_s) − C with σ' = 500 m/min before 0.1 s, 510 after
    t_s = hist.start_s
    expected = t_s - (0.1 - (c - (t_s - 0.1) * 510.0 / 60.0) / (500.0 / 60.0))
    assert hist.delay_s == pytest.approx(expected, abs=2e-4)
    assert c / (510.0 / 60.0) < hist.delay_s < c / (500.0 / 60.0)
    assert any("speed changed" in a for a in hist.assumed)
    r1, r2 = _residual(p, rec, x1n, x2n, hist)
    assert r1 <= 1.5 and r2 <= 1.5, (r1, r2)


def test_accelerometers_only_give_a_history():
    """Bearing accelerometers only (0.2 m/s² noise): the displacements integrated in the band.
    The mean displacement and the motion below the band are not observable, so this is not
    held to the noise: on the growing record (no contact loss, no mean shift) the residual
    was measured at 3.0x (x1) and 1.8x (x2) the displacement noise; held at 5x."""
    p, rec, _ = _record(482.0, 6.0)
    dn = rec.force - p.static_force_N
    a1 = (-p.damping1_Ns_per_m * rec.v1 - p.stiffness1_N_per_m * rec.x1 - dn) / p.mass1_kg
    a2 = (-p.damping2_Ns_per_m * rec.v2 - p.stiffness2_N_per_m * rec.x2 + dn) / p.mass2_kg
    rng = np.random.default_rng(4)
    hist = history_from_record(rec.t - rec.t[0], p, accel1=a1 + rng.normal(0, 0.2, a1.size),
                               accel2=a2 + rng.normal(0, 0.2, a2.size))
    assert hist.source == "accelerations"
    assert any("not observable" in a for a in hist.assumed)
    x1n = rec.x1 + rng.normal(0, NOISE_M, rec.t.size)
    x2n = rec.x2 + rng.normal(0, NOISE_M, rec.t.size)
    r1, r2 = _residual(p, rec, x1n, x2n, hist)
    assert r1 <= 5.0 and r2 <= 5.0, (r1, r2)


def test_bad_records_are_refused():
    p = far_parameters(speed_mpm=500.0)
    t = np.arange(400) / FS                      # 0.16 s: less than one delay (0.207 s)
    with pytest.raises(ValueError, match="shorter than the history"):
        history_from_record(t, p, x1=np.zeros(400), x2=np.zeros(400))
    t = np.arange(2000) / FS
    x = np.zeros(2000)
    x[7] = np.nan
    with pytest.raises(ValueError, match="x1 has 1 non-finite value"):
        history_from_record(t, p, x1=x, x2=np.zeros(2000))
    with pytest.raises(ValueError, match="no usable signal .*given: x1"):
        history_from_record(t, p, x1=np.zeros(2000))
    with pytest.raises(ValueError, match="not uniform"):
        history_from_record(np.concatenate([t[:1000], t[1001:]]), p, y=np.zeros(1999))
    with pytest.raises(ValueError, match="start_s = 0.1 s leaves"):
        history_from_record(t, p, y=np.zeros(2000), start_s=0.1)
    with pytest.raises(ValueError, match="shape"):
        history_from_record(t, p, y=np.zeros(5))
