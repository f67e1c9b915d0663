"""Monitor logic (nip_twin/monitor.py): prediction at an operating point, the worker and its
cache (nip_twin/prediction_worker.py), regime classification, diagnostic levels, staleness
and bad input. No ROS here; the node with real processes is tested in
tests/ros/test_monitor_node.py.

Accuracy claims checked here: on the twin's own output (default parameters, y = x1 − x2,
1 kHz) the monitor's growth rate is within 0.01 1/s of the predicted Re λ (the estimator's
tested accuracy on simulator output, docs/monitor.md); the predicted limit cycle is the
model's periodic orbit (nip_twin/prediction.py): the settled simulation to 0.2 % at
480 m/min 1-10 % from the 1.0338 mm edge, both coexisting orbits at the default point; at
480 m/min, 1 mm the integrator alone (a sinusoidal start 5 % above, 20 s) settles on the
predicted cycle to 1e-4 (x1, x1 − x2, force) and 1e-5 Hz, and at 490 m/min the threshold
orbit separates decay from growth within ±0.5 % of its amplitude. The orbits are never
checked against the continuation that computed them (that comparison is labelled plumbing).
"""
from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import replace

import numpy as np
import pytest

from nip_twin.estimators import EstimatorConfig, VibrationEstimate
from nip_twin.integrator import NipIntegrator
from nip_twin.monitor import (Level, Prediction, PredictionWorker, Regime, Thresholds, VibrationMonitor,
                              classify, cycle_extrapolation, format_summary, limit_cycle_at, predict)
from nip_twin import prediction
from nip_twin.analysis.bifurcation import settled_amplitude
from nip_twin.analysis.continuation import continue_branch
from nip_twin.analysis.normal_form import normal_form
from nip_twin.analysis.orbits import orbit_start, periodic_orbit
from nip_twin.params import NipParameters

BASE = NipParameters.default()
P480 = BASE.with_values(speed_mpm=480.0, thickness_mm=1.0)
P490 = BASE.with_values(speed_mpm=490.0, thickness_mm=1.0)
#: Regression values of ``nip-twin predict --speed-mpm 480 --json`` and ``--speed-mpm 490
#: --json`` (docs/monitor.md's prediction table, docs/parameters.md's Re λ table): Re λ of the
#: rightmost root [1/s] (itself checked against Lambert W, tests/analysis/test_roots.py); the
#: crossings [m] the cycles' branches start from (docs/analysis.md's Hopf table: 1.05134 mm at
#: 480 m/min); the normal form's extrapolated x1 at 490 m/min [m] (docs/monitor.md "normal
#: form (before)": 144.2 µm) and at 480 m/min (89.7 µm); likewise the 82.18 Hz, the relative
#: distance 0.0488 and the 0.9636 mm crossing below (at 490 m/min). The orbits themselves are checked
#: against the integrator (_settled_cycle, _end_ratio), not against these numbers.
RE_480_PER_S = 0.5931
RE_490_PER_S = -1.3216
CROSSING_480_M = 1.0513e-3         # supercritical, x1 81.03 µm at 1 mm
CROSSING_490_M = 1.1171e-3         # subcritical: the threshold orbit's branch
STABLE_CROSSING_490_M = 1.2378e-3  # supercritical: the coexisting 132.86 µm cycle's branch
NORMAL_FORM_490_X1_M = 1.442e-4
NORMAL_FORM_480_X1_M = 8.97e-5


@pytest.fixture(scope="module")
def pred480():
    return predict(P480)


@pytest.fixture(scope="module")
def pred490():
    return predict(P490)


def fake_prediction(stable=True, re=-1.3, kind="subcritical", cycle_x1=1e-4, **kw) -> Prediction:
    d = dict(speed_mps=8.0, thickness_m=1e-3, hold="load", stable=stable, growth_rate_per_s=re,
             angular_frequency_rad_per_s=2 * math.pi * 82.0, critical_thickness_m=1.1e-3,
             chatter_frequency_Hz=82.0, nearest_stable_speed_mps=8.0, cycle_kind=kind,
             cycle_meaning="test", cycle_crossing_m=1.1e-3, cycle_relative_distance=0.1,
             cycle_amplitude_x1_m=cycle_x1, ratio_y_to_x1=2.0, force_per_x1_N_per_m=7e8)
    d.update(kw)
    return Prediction(**d)


def estimate(amp=1e-5, sigma=0.0, amp_ok=True, sig_ok=True, f=82.0, f_ok=True, **kw) -> VibrationEstimate:
    d = dict(amplitude=amp, amplitude_valid=amp_ok, frequency_Hz=f, frequency_valid=f_ok,
             growth_rate_per_s=sigma, growth_rate_valid=sig_ok, samples_seen=1000, samples_nonfinite=0,
             samples_out_of_order=0, resets=0, last_time=2.0, time_since_start_s=2.0,
             mean_sample_rate_Hz=1000.0)
    d.update(kw)
    return VibrationEstimate(**d)


# ---------------------------------------------------------------------- prediction
def _exact_orbit(params, crossing_m):
    """The orbit at params' thickness on the branch of the Hopf point near ``crossing_m``, by
    the analysis' continuation (K = 32, its default branch settings): the same code the
    monitor's prediction calls, so comparing the two is plumbing; the accuracy checks are
    :func:`_settled_cycle` and :func:`_end_ratio` (the integrator)."""
    hp = normal_form(params, crossing_m)
    s, sc = params.thickness_m, hp.critical_thickness_m
    br = continue_branch(params, hp, "thickness", (min(s, sc) * 0.9, max(s, sc) * 1.1), max_points=80)
    i = int(np.argmin(np.abs(br.thickness_m - s)))
    return periodic_orbit(params, br.orbits[i])


def _settled_cycle(params, start_x1_m, frequency_Hz, duration_s=20.0, dt_s=1e-4, tail_s=1.0):
    """The settled cycle by the integrator alone (no orbit code): started on the antisymmetric
    mode x1 = −x2 at ``start_x1_m`` and ``frequency_Hz`` (the past that sinusoid), run
    ``duration_s``; over the last ``tail_s``: half ranges of x1, x1 − x2 and the force, the
    frequency from the upward zero crossings of x1 − x2, the fraction with contact lost."""
    w = 2 * math.pi * frequency_Hz
    a = start_x1_m

    def past(theta):
        return 2 * a * np.cos(w * theta), -2 * a * w * np.sin(w * theta)

    s = NipIntegrator(params, dt_s, initial=(a, 0.0, -a, 0.0), past=past).advance(duration_s)
    k = s.t > duration_s - tail_s
    t, y = s.t[k], s.x1[k] - s.x2[k]
    yc = y - y.mean()
    up = np.flatnonzero((yc[:-1] < 0) & (yc[1:] >= 0))
    tz = t[up] - yc[up] * (t[up + 1] - t[up]) / (yc[up + 1] - yc[up])

    def half(x):
        return 0.5 * float(x.max() - x.min())

    return half(s.x1[k]), half(y), half(s.force[k]), (tz.size - 1) / (tz[-1] - tz[0]), float(np.mean(s.contact_lost))


def _end_ratio(orbit, scale, duration_s=30.0):
    """x1's half range over the last second of a run started on scale × the orbit, / the orbit's."""
    initial, past = orbit_start(orbit, scale)
    s = NipIntegrator(orbit.params, 1e-4, initial=initial, past=past).advance(duration_s)
    tail = s.t > duration_s - 1.0
    return 0.5 * (s.x1[tail].max() - s.x1[tail].min()) / orbit.amplitude_x1_m


def test_prediction_at_the_unstable_point(pred480):
    p = pred480
    assert not p.stable
    assert p.growth_rate_per_s == pytest.approx(RE_480_PER_S, abs=2e-4)
    assert p.frequency_Hz == pytest.approx(82.18, abs=0.01)
    # s = 1.0 mm lies between the 0.9500 mm (subcritical) and 1.0513 mm (supercritical)
    # crossings; the subcritical branch lives on the thinner side, so the cycle is the
    # supercritical branch's stable orbit: the expected settled amplitude.
    assert p.cycle_kind == "supercritical" and p.cycle_source == "orbit" and p.cycle_orbit_stable
    assert p.cycle_crossing_m == pytest.approx(CROSSING_480_M, rel=1e-4)
    assert "settled" in p.cycle_meaning
    assert p.cycle_relative_distance == pytest.approx(0.0488, abs=2e-4)
    assert not p.cycle_extrapolated and "EXTRAPOLATED" not in p.cycle_meaning and p.cycle_extrapolation == ""
    # the independent check: the integrator alone, started 5 % above the cycle on a sinusoidal
    # past (not on the orbit), settles on it after 20 s (dt 1e-4 s): measured relative errors
    # −3.3e-5 (x1, x1 − x2), −2.1e-5 (force), frequency +1.4e-7 Hz; asserted 1e-4 and 1e-5 Hz
    x1, y, force, f, lost = _settled_cycle(P480, 1.05 * p.cycle_amplitude_x1_m, p.cycle_frequency_Hz)
    assert p.cycle_amplitude_x1_m == pytest.approx(x1, rel=1e-4)
    assert p.cycle_amplitude("x1_minus_x2") == pytest.approx(y, rel=1e-4)
    assert p.cycle_amplitude("force") == pytest.approx(force, rel=1e-4)
    assert p.cycle_frequency_Hz == pytest.approx(f, abs=1e-5)
    assert p.cycle_contact_loss_fraction == lost == 0.0
    # plumbing: the prediction carries the analysis' orbit (the same continuation code)
    orb = _exact_orbit(P480, CROSSING_480_M)
    assert p.cycle_amplitude_x1_m == pytest.approx(orb.amplitude_x1_m, rel=1e-5)
    assert p.cycle_max_multiplier == pytest.approx(orb.max_multiplier, abs=1e-4) and p.cycle_max_multiplier < 1
    # the stable cycle it grows to is the cycle itself; the old normal form said 8.97e-5 m
    assert p.stable_cycle_amplitude_x1_m == p.cycle_amplitude_x1_m
    assert p.stable_cycle_amplitude("force") == p.cycle_amplitude("force")
    assert abs(p.cycle_amplitude_x1_m / NORMAL_FORM_480_X1_M - 1) > 0.05
    assert p.nearest_stable_speed_mps != p.speed_mps


@pytest.mark.parametrize("mu", [0.01, 0.02, 0.05, 0.10])
def test_predicted_amplitude_is_the_settled_simulation(mu):
    """480 m/min, hold penetration, μ = 1-10 % thinner than the supercritical edge 1.0338 mm:
    the nip (started at the normal form's amplitude) settles on the predicted stable cycle to
    0.2 %, where the normal form is 2-27 % off. At 10 % the point is already beyond the
    subcritical edge 0.9662 mm: a stable equilibrium, and the settled cycle is the coexisting
    stable one (the threshold orbit between is reported as the cycle)."""
    base = BASE.with_values(speed_mpm=480.0, hold="penetration")
    hp = normal_form(base, 1.0338e-3)
    params = base.replace(thickness_m=1.0 / (hp.critical_inverse_thickness_per_m * (1 + mu)))
    p = predict(params)
    assert not p.cycle_extrapolated and p.cycle_source == "orbit"
    nf = float(hp.amplitude_x1_m(params.thickness_m))
    sim, lost = settled_amplitude(params, nf, 60.0, tail_s=2.0, dt_s=1e-4, omega=2 * math.pi * hp.chatter_frequency_Hz)
    assert p.stable_cycle_amplitude_x1_m == pytest.approx(sim, rel=2e-3)
    assert abs(nf / sim - 1) > 0.015                 # the normal form misses by 2-27 %
    assert p.stable_cycle_crossing_m == pytest.approx(hp.critical_thickness_m, rel=1e-9)
    if mu < 0.1:
        assert not p.stable and p.cycle_amplitude_x1_m == p.stable_cycle_amplitude_x1_m and p.cycle_orbit_stable
    else:
        assert p.stable and p.cycle_is_threshold and p.cycle_amplitude_x1_m < p.stable_cycle_amplitude_x1_m
        assert p.stable_cycle_contact_loss_fraction > 0.1 and lost > 0.0


def test_prediction_at_the_stable_point(pred490):
    """The default point (490 m/min, 1 mm, hold load) is bistable: the threshold orbit of the
    1.1171 mm subcritical branch and the stable large cycle of the 1.2378 mm supercritical
    branch coexist with the stable equilibrium; both are the model's orbits (not extrapolated)."""
    p = pred490
    assert p.stable
    assert p.growth_rate_per_s == pytest.approx(RE_490_PER_S, abs=2e-4)
    assert p.cycle_kind == "subcritical" and p.cycle_source == "orbit"
    assert p.cycle_crossing_m == pytest.approx(CROSSING_490_M, rel=1e-4)
    assert p.cycle_orbit_stable is False and p.cycle_is_threshold and p.cycle_max_multiplier > 1
    assert "absorbs" in p.cycle_meaning and "bistable" in p.cycle_meaning
    assert not p.cycle_extrapolated and "EXTRAPOLATED" not in p.cycle_meaning
    thr = _exact_orbit(P490, CROSSING_490_M)
    assert thr.stable is False
    # plumbing: the prediction carries the analysis' orbit (the same continuation code)
    assert p.cycle_amplitude_x1_m == pytest.approx(thr.amplitude_x1_m, rel=1e-5)
    assert p.cycle_amplitude("force") == pytest.approx(thr.amplitude_force_N, rel=1e-5)
    # the independent check, by the integrator: started 0.5 % inside the threshold the nip
    # decays (measured to 3e-17 of it in 30 s), 0.5 % outside it grows (to the large cycle,
    # 1.167x): the threshold amplitude is right to 0.5 %
    assert _end_ratio(thr, 0.995) < 0.995 and _end_ratio(thr, 1.005) > 1.005
    # the coexisting large cycle: the simulation started 5 % above it settles on it
    assert p.stable_cycle_crossing_m == pytest.approx(STABLE_CROSSING_490_M, rel=1e-4)
    sim, lost = settled_amplitude(P490, 1.05 * p.stable_cycle_amplitude_x1_m, 40.0, tail_s=2.0, dt_s=1e-4,
                                  omega=2 * math.pi * p.stable_cycle_frequency_Hz)
    assert p.stable_cycle_amplitude_x1_m == pytest.approx(sim, rel=2e-3)
    assert p.stable_cycle_amplitude_x1_m > p.cycle_amplitude_x1_m and p.stable_cycle_contact_loss_fraction > 0.1
    assert [o["stable"] for o in p.orbits] == [False, True] and len(p.branches) == 2
    assert p.nearest_stable_speed_mps == p.speed_mps
    with pytest.raises(ValueError, match="signal = 'y' is not allowed"):
        p.cycle_amplitude("y")


def test_beyond_the_computed_branch_is_extrapolated(monkeypatch):
    # branches capped at 3 orbits do not reach s: the normal form answers, flagged, with why
    monkeypatch.setattr(prediction, "BRANCH_MAX_POINTS", 3)
    p = predict(P490)
    assert p.cycle_extrapolated and p.cycle_source == "normal form" and not p.orbits
    assert p.cycle_kind == "subcritical" and p.cycle_crossing_m == pytest.approx(CROSSING_490_M, rel=1e-4)
    assert p.cycle_amplitude_x1_m == pytest.approx(NORMAL_FORM_490_X1_M, rel=2e-3)         # the normal form's
    assert "no computed branch reaches this thickness" in p.cycle_extrapolation
    assert "before reaching 1.0000 mm (3 points)" in p.cycle_extrapolation
    assert "10.5 % from the crossing" in p.cycle_extrapolation and "EXTRAPOLATED" in p.cycle_meaning
    assert math.isnan(p.stable_cycle_amplitude_x1_m) and p.cycle_is_threshold


@pytest.mark.parametrize("dist,amp,expect", [
    (0.049, 1e-4, ()), (0.051, 1e-4, ("5.1 % from the crossing",)),
    (0.01, 1.3e-4, ("contact would be lost first",)),      # 2.6e-4 m of x1 - x2 >= 2.5e-4 m
    (0.2, 2e-4, ("20.0 %", "contact")), (math.nan, math.nan, ())])
def test_cycle_extrapolation_limits(dist, amp, expect):
    why = cycle_extrapolation(dist, amp, 2.0, 2.5e-4)
    assert bool(why) == bool(expect) and all(w in why for w in expect), why


def test_no_crossing_with_a_cycle_at_s_is_no_cycle():
    found = limit_cycle_at(P490, [], True)
    assert found.orbits == [] and found.normal_form is None and found.branches == []
    # only the 0.9636 mm crossing: its branch lives on the thinner side, none reaches 1 mm
    found = limit_cycle_at(P490, [0.9636e-3], True)
    assert found.orbits == [] and found.normal_form is None


def test_the_threshold_is_the_unstable_orbit_whatever_its_branch():
    est = estimate(amp=1.5e-4, sigma=0.0)
    th = Thresholds()
    # an unstable orbit from a supercritical branch (past a fold) is the threshold
    pred = fake_prediction(kind="supercritical", cycle_orbit_stable=False)
    assert classify(est, pred, "x1", False, th)[0] == Regime.LIMIT_CYCLE
    # a stable orbit at a stable point is no threshold, whatever the Hopf point's kind
    pred = fake_prediction(kind="subcritical", cycle_orbit_stable=True)
    assert classify(est, pred, "x1", False, th)[0] == Regime.STABLE


# ---------------------------------------------------------------------- worker
def test_worker_inline_caches_and_reports_failures():
    calls = []

    def fn(params):
        calls.append(params.speed_mps)
        if params.speed_mps > 9.0:
            raise RuntimeError("no root")
        return fake_prediction(speed_mps=params.speed_mps)

    w = PredictionWorker("inline", predict_fn=fn)
    assert w.lookup() == (None, "none", None)
    w.request(P480)
    pred, state, err = w.lookup()
    assert state == "ready" and pred.speed_mps == P480.speed_mps and err is None
    w.request(P490)
    w.request(P480)          # cached: not recomputed
    assert calls == [P480.speed_mps, P490.speed_mps]
    bad = BASE.with_values(speed_mpm=600.0)
    w.request(bad)
    pred, state, err = w.lookup()
    assert pred is None and state == "failed" and "RuntimeError: no root" in err
    assert w.lookup(P490)[1] == "ready"


def test_worker_cache_evicts_the_least_recently_used():
    calls = []

    def fn(params):
        calls.append(round(params.speed_mps * 60))
        return fake_prediction(speed_mps=params.speed_mps)

    w = PredictionWorker("inline", predict_fn=fn, cache_size=2)
    a, b, c = (BASE.with_values(speed_mpm=v) for v in (480.0, 490.0, 500.0))
    w.request(a)
    w.request(b)
    assert w.lookup(a)[1] == "ready"     # a use: a is now more recent than b
    w.request(c)                         # evicts b, the least recently used (not a, the oldest)
    assert w.lookup(a)[1] == "ready" and w.lookup(c)[1] == "ready"
    assert w.lookup(b)[1] == "pending"
    w.request(a)
    assert calls == [480, 490, 500]      # a still cached
    w.request(b)
    assert calls == [480, 490, 500, 490]
    with pytest.raises(ValueError, match="cache_size = 0 is out of range"):
        PredictionWorker("inline", predict_fn=fn, cache_size=0)


def test_worker_retries_a_failure_after_retry_after_s():
    now = [0.0]
    fails = [True]
    calls = []

    def fn(params):
        calls.append(params.speed_mps)
        if fails[0]:
            raise RuntimeError("solver did not converge")
        return fake_prediction(speed_mps=params.speed_mps)

    w = PredictionWorker("inline", predict_fn=fn, retry_after_s=10.0, clock=lambda: now[0])
    w.request(P480)
    assert w.lookup()[1] == "failed" and "solver did not converge" in w.lookup()[2]
    now[0] = 9.0
    w.request(P480)                      # too soon: the failure stands, not recomputed
    assert len(calls) == 1 and w.lookup()[1] == "failed"
    fails[0] = False
    now[0] = 10.5
    w.request(P480)                      # retried
    assert len(calls) == 2 and w.lookup()[1] == "ready"
    # the monitor re-requests a failed current point at each status: no new operating point needed
    fails[0] = True
    w2 = PredictionWorker("inline", predict_fn=fn, retry_after_s=10.0, clock=lambda: now[0])
    mon = VibrationMonitor("x1", 1000.0, worker=w2, clock=lambda: now[0])
    mon.set_operating_point(P490)
    assert mon.status().prediction_state == "failed"
    fails[0] = False
    mon.status()                         # 0 s after the failure: not yet
    assert mon.status().prediction_state == "failed"
    now[0] += 11.0
    mon.status()                         # retried here
    assert mon.status().prediction_state == "ready"
    # retry_after_s = 0: every request retries; a failure does not loop on itself
    fails[0] = True
    n = len(calls)
    w3 = PredictionWorker("inline", predict_fn=fn, retry_after_s=0.0)
    w3.request(P480)
    w3.request(P480)
    assert len(calls) == n + 2 and w3.lookup()[1] == "failed"
    with pytest.raises(ValueError, match="retry_after_s = -1.0 is out of range"):
        PredictionWorker("inline", predict_fn=fn, retry_after_s=-1.0)


def test_worker_thread_latest_request_wins():
    gate = threading.Event()
    calls = []

    def fn(params):
        calls.append(params.speed_mps)
        gate.wait(5)
        return fake_prediction(speed_mps=params.speed_mps)

    w = PredictionWorker("thread", predict_fn=fn)
    try:
        speeds = [BASE.with_values(speed_mpm=v) for v in (480.0, 490.0, 500.0, 510.0)]
        for p in speeds:
            w.request(p)     # returns at once: the first is running, the rest replace each other
        # no wall clock: a request that waited for its computation would find the gate shut
        # until its 5 s timeout and leave the state "ready"; here nothing has finished
        assert w.lookup()[1] == "pending" and len(calls) <= 1
        gate.set()
        assert w.wait(10)
        pred, state, _ = w.lookup()
        assert state == "ready" and pred.speed_mps == speeds[-1].speed_mps
        # only the running one and the last request were computed
        assert calls == [speeds[0].speed_mps, speeds[-1].speed_mps]
    finally:
        w.close()


def test_worker_process_runs_predict(pred490):
    w = PredictionWorker("process")
    try:
        w.request(P490)
        assert w.lookup()[1] == "pending"
        assert w.wait(120)
        pred, state, err = w.lookup()
        assert state == "ready", err
        assert pred.stable and pred.growth_rate_per_s == pytest.approx(RE_490_PER_S, abs=2e-4)
        # the same Prediction as in this process, orbits and all (only the compute time differs)
        assert replace(pred, compute_time_s=0.0) == replace(pred490, compute_time_s=0.0)
        assert pred.cycle_source == "orbit" and math.isfinite(pred.stable_cycle_amplitude_x1_m)
    finally:
        w.close()
    with pytest.raises(ValueError, match="mode = 'fork' is not allowed"):
        PredictionWorker("fork")


def _kill_workers() -> int:
    import multiprocessing
    import signal

    kids = multiprocessing.active_children()
    for k in kids:
        os.kill(k.pid, signal.SIGKILL)
    for k in kids:
        k.join(10)
    return len(kids)


def test_worker_process_killed_is_replaced_and_the_prediction_still_comes():
    """The prediction worker killed (as the OOM killer would), idle and in the middle of a
    prediction: a fresh worker takes over, the predictions come, nothing hangs."""
    w = PredictionWorker("process")
    try:
        w.request(P490)
        assert w.wait(120) and w.lookup()[1] == "ready"
        assert _kill_workers() == 1                       # idle
        w.request(P480)
        assert w.wait(120)
        pred, state, err = w.lookup()
        assert state == "ready", err
        assert pred.growth_rate_per_s == pytest.approx(RE_480_PER_S, abs=2e-4)
        p500 = P490.with_values(speed_mpm=500.0)
        w.request(p500)
        time.sleep(0.2)
        assert _kill_workers() == 1                       # computing
        assert w.wait(120)
        pred, state, err = w.lookup()
        assert state == "ready", err
        assert pred.speed_mps == pytest.approx(500.0 / 60.0)
        assert w.worker_restarts == 2
        assert w.lookup(P490)[1] == "ready"               # the cache survives
    finally:
        w.close()


# ---------------------------------------------------------------------- classification
TH = Thresholds()


@pytest.mark.parametrize("est,pred,lost,regime,why", [
    (estimate(), fake_prediction(), True, Regime.CONTACT_LOST, "contact lost (rolls separated)"),
    (estimate(amp_ok=False), fake_prediction(), False, Regime.UNKNOWN, "estimates warming up"),
    (estimate(sig_ok=False), fake_prediction(), False, Regime.UNKNOWN, "growth rate warming up"),
    # at the noise floor (issue 14): a statement, not "warming up", whatever the validity flags
    (estimate(amp=1e-18, amp_ok=False, sig_ok=False, f_ok=False, below_floor=True, noise_floor=1.94e-7),
     fake_prediction(), False, Regime.STABLE, "at the noise floor (≈ 1.9e-07 m)"),
    (estimate(amp=1e-18, amp_ok=False, sig_ok=False, below_floor=True, noise_floor=1.94e-7),
     fake_prediction(stable=False), False, Regime.UNKNOWN, "at the noise floor (≈ 1.9e-07 m); predicted unstable"),
    (estimate(amp=1e-18, amp_ok=False, sig_ok=False, below_floor=True, noise_floor=1.94e-7), None, False,
     Regime.UNKNOWN, "at the noise floor (≈ 1.9e-07 m); no prediction"),
    (estimate(amp=1e-18, below_floor=True, noise_floor=1.94e-7), fake_prediction(), True, Regime.CONTACT_LOST,
     "contact lost (rolls separated)"),
    (estimate(sigma=0.5), None, False, Regime.GROWING, "growing at +0.500 1/s"),   # needs no prediction
    (estimate(sigma=0.0), None, False, Regime.UNKNOWN, "no prediction"),
    (estimate(sigma=0.5), fake_prediction(), False, Regime.GROWING, "growing at +0.500 1/s"),  # at a stable point
    (estimate(amp=1e-5, sigma=-1.3), fake_prediction(), False, Regime.STABLE, "decaying"),
    (estimate(amp=1e-5, sigma=0.0), fake_prediction(), False, Regime.STABLE, "steady small vibration"),
    # subcritical cycle 1e-4 m of x1 = 2e-4 m of y
    (estimate(amp=1.2e-4, sigma=0.0), fake_prediction(), False, Regime.STABLE_NEAR_CYCLE,
     "amplitude 0.60 of the subcritical cycle (warn at 0.5)"),
    (estimate(amp=0.9e-4, sigma=0.0), fake_prediction(), False, Regime.STABLE, "steady small vibration"),
    (estimate(amp=1.9e-4, sigma=-1.0), fake_prediction(), False, Regime.STABLE_NEAR_CYCLE,
     "amplitude 0.95 of the subcritical cycle (warn at 0.5)"),
    (estimate(amp=2.1e-4, sigma=0.0), fake_prediction(), False, Regime.LIMIT_CYCLE,        # jumped
     "amplitude above the subcritical cycle: jumped to large vibration"),
    (estimate(amp=1.6e-4, sigma=0.01), fake_prediction(False, 0.59, "supercritical"), False,
     Regime.LIMIT_CYCLE, "settled vibration at a predicted-unstable point"),
    (estimate(amp=1e-6, sigma=-1.0), fake_prediction(False, 0.59, "supercritical"), False, Regime.UNKNOWN,
     "decaying at -1.000 1/s although predicted unstable"),
    (estimate(amp=0.0, sig_ok=False), fake_prediction(), False, Regime.STABLE,             # still nip
     "no vibration above min_amplitude"),
    (estimate(amp=0.0, sig_ok=False), fake_prediction(False, 0.59), False, Regime.UNKNOWN,
     "no vibration above min_amplitude; predicted unstable"),
])
def test_classify(est, pred, lost, regime, why):
    got, reason = classify(est, pred, "x1_minus_x2", lost, TH)
    assert got == regime, reason
    assert reason == why


def test_classify_uses_the_signal_units_and_min_amplitude():
    pred = fake_prediction()      # cycle: 1e-4 m of x1, 7e4 N of force
    assert classify(estimate(amp=6e4, sigma=0.0), pred, "force", False, TH)[0] == Regime.STABLE_NEAR_CYCLE
    assert classify(estimate(amp=6e4, sigma=0.0), pred, "x1", False, TH)[0] == Regime.LIMIT_CYCLE
    th = Thresholds(min_amplitude=1e-6)
    assert classify(estimate(amp=5e-7, sigma=0.5), pred, "x1", False, th)[0] == Regime.STABLE


@pytest.mark.parametrize("name,value", [("growth_threshold_per_s", 0.0), ("growth_threshold_per_s", -1.0),
                                        ("near_cycle_fraction", 1.5), ("stale_timeout_s", math.nan),
                                        ("min_amplitude", -1.0), ("rate_tolerance", math.inf),
                                        ("settle_s", "1")])
def test_thresholds_refuse_bad_values(name, value):
    with pytest.raises(ValueError, match=f"threshold '{name}' = .* is out of range: allowed"):
        Thresholds(**{name: value})


# ---------------------------------------------------------------------- monitor on the twin's output
class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def run_twin(params, seconds, mon, clock, signal="x1_minus_x2", x1_0=1e-8, block_s=0.1):
    """Feed ``seconds`` of the twin's 1 kHz output into ``mon`` in blocks (the wall clock
    advances with the signal); returns the last samples for checks."""
    integ = NipIntegrator(params, dt_s=1e-4, initial=(x1_0, 0.0, 0.0, 0.0), record_every=10)
    for _ in range(int(round(seconds / block_s))):
        b = integ.advance_steps(int(round(block_s * 1e4)))
        vals = {"x1": b.x1, "x1_minus_x2": b.x1 - b.x2, "force": b.force}[signal]
        clock.t += block_s
        mon.add_block(b.t, vals, b.contact_lost)
    return integ


def test_a_decay_into_the_estimators_floor_stays_stable(pred490):
    """The soak's finding: at the stable point the 1 µm start decays below the estimator's
    relative floor (1e-12 of the first sample) after ~35 s; that is 'no vibration' (at the
    noise floor), so the regime stays STABLE (it read UNKNOWN "growth rate warming up" for the
    rest of the run)."""
    clock = FakeClock()
    mon = VibrationMonitor("x1_minus_x2", 1000.0, worker=PredictionWorker("inline", predict_fn=lambda p: pred490),
                           clock=clock)
    mon.set_operating_point(P490)
    regimes = []
    integ = NipIntegrator(P490, dt_s=1e-4, initial=(1e-6, 0.0, 0.0, 0.0), record_every=10)
    for k in range(500):                                  # 50 s in 0.1 s blocks
        b = integ.advance_steps(1000)
        clock.t += 0.1
        mon.add_block(b.t, b.x1 - b.x2, b.contact_lost)
        if k >= 20:                                       # after the 2 s warm-up
            st = mon.status()
            regimes.append((round(b.t[-1], 1), st.regime, st.estimate.below_floor))
    assert {r for _, r, _ in regimes} == {Regime.STABLE}, [x for x in regimes if x[1] != Regime.STABLE][:5]
    assert regimes[0][2] is False and regimes[-1][2] is True
    assert "at the noise floor (≈ " in mon.status().regime_reason


@pytest.mark.parametrize("signal", ["x1", "x1_minus_x2"])
def test_the_issues_decay_into_sensor_noise_is_stable_at_the_noise_floor(signal, pred490):
    """Issue 14: the stable nip at 490 m/min from a 20 µm displacement, 6 s at 2.5 kHz, 0.2 µm
    white noise on the displacements. Before the fix every estimate stayed valid after the
    vibration fell under the noise (~2.5 s): a steady 2e-7 m at ~190 Hz. Now from 3 s on no
    estimate is valid, the regime is STABLE "at the noise floor (≈ 1.9e-07 m)" (OK), and the
    floor is the in-band noise 0.2 µm · sqrt(2 B_bp / 1250 Hz) = 1.94e-7 m within 10 %."""
    from nip_twin.integrator import simulate

    s = simulate(P490, 6.0, kick_m=20e-6, record_every=4)
    rng = np.random.default_rng(4)
    x1 = s.x1 + 0.2e-6 * rng.standard_normal(s.t.size)
    x2 = s.x2 + 0.2e-6 * rng.standard_normal(s.t.size)
    vals = x1 if signal == "x1" else x1 - x2
    floor_true = 0.2e-6 * (1.0 if signal == "x1" else math.sqrt(2.0))
    clock = FakeClock()
    mon = VibrationMonitor(signal, 2500.0, worker=PredictionWorker("inline", predict_fn=lambda p: pred490),
                           clock=clock)
    mon.set_operating_point(P490)
    bp = mon.estimator.noise.bandwidth_bp_Hz
    late = []
    for i in range(0, s.t.size, 250):                     # 0.1 s blocks, a status after each
        clock.t += 0.1
        mon.add_block(s.t[i:i + 250], vals[i:i + 250])
        st = mon.status()
        if s.t[i] >= 3.0:
            late.append(st)
        elif 1.5 <= s.t[i] < 2.0:                         # warmed up, still above the noise
            e = st.estimate
            assert st.regime == Regime.STABLE and e.amplitude_valid and e.growth_rate_valid, (s.t[i], st.message)
            # the frequency only from 12 dB (issue 22: 77-80 Hz with se ~1 Hz was valid here)
            assert e.frequency_valid == (e.snr_dB >= 12.0), (s.t[i], e)
    assert late
    for st in late:
        e = st.estimate
        assert not (e.amplitude_valid or e.frequency_valid or e.growth_rate_valid), e
        assert e.below_floor and e.snr_dB < 6.0
        assert e.noise_floor == pytest.approx(floor_true * math.sqrt(2 * bp / 1250.0), rel=0.1)
        assert st.regime == Regime.STABLE and st.level == Level.OK, st.message
        assert st.regime_reason == f"at the noise floor (≈ {e.noise_floor:.2g} m)"
    assert "at the noise floor (≈ " in format_summary(late[-1], P490)


@pytest.mark.parametrize("params,regime,level", [(P480, Regime.GROWING, Level.ERROR),
                                                 (P490, Regime.STABLE, Level.OK)])
def test_monitor_on_the_twin(params, regime, level, pred480, pred490):
    pred = pred480 if params is P480 else pred490
    clock = FakeClock()
    w = PredictionWorker("inline", predict_fn=lambda p: pred)
    mon = VibrationMonitor("x1_minus_x2", 1000.0, worker=w, clock=clock)
    st = mon.status()
    assert st.level == Level.WARN and "waiting for input" in st.message and "no operating point" in st.message
    mon.set_operating_point(params)
    run_twin(params, 3.0, mon, clock)
    st = mon.status()
    assert st.regime == regime, st.message
    assert st.level == level, st.message
    assert abs(st.estimate.growth_rate_per_s - pred.growth_rate_per_s) < 0.01
    assert st.growth_rate_error_per_s == pytest.approx(st.estimate.growth_rate_per_s - pred.growth_rate_per_s)
    assert st.stability_margin_per_s == -pred.growth_rate_per_s
    assert st.amplitude_ratio == pytest.approx(st.estimate.amplitude / pred.cycle_amplitude("x1_minus_x2"))
    assert st.prediction_state == "ready"
    if params is P480:
        assert "predicted unstable" in st.message
    summary = format_summary(st, params)
    assert f"at {params.speed_mps * 60:g} m/min, 1 mm" in summary
    assert f"measured amplitude {st.estimate.amplitude:.3e} m vs predicted " \
           f"{pred.cycle_amplitude('x1_minus_x2'):.3e} m" in summary


def test_monitor_force_input_at_the_unstable_point(pred480):
    clock = FakeClock()
    mon = VibrationMonitor("force", 1000.0, worker=PredictionWorker("inline", predict_fn=lambda p: pred480),
                           clock=clock)
    mon.set_operating_point(P480)
    run_twin(P480, 3.0, mon, clock, signal="force", x1_0=1e-7)
    st = mon.status()
    assert st.signal_unit == "N"
    assert st.regime == Regime.GROWING
    assert abs(st.estimate.growth_rate_per_s - pred480.growth_rate_per_s) < 0.01


def test_limit_cycle_reached_is_error_and_near_the_prediction(pred480):
    """From 1e-5 m the 480 m/min nip settles on its supercritical cycle within ~10 s; the
    monitor reports LIMIT_CYCLE with the amplitude within 1 % of the predicted orbit's
    (measured 1.0005; the normal form's cycle was 10 % off here)."""
    clock = FakeClock()
    mon = VibrationMonitor("x1_minus_x2", 1000.0, worker=PredictionWorker("inline", predict_fn=lambda p: pred480),
                           clock=clock)
    mon.set_operating_point(P480)
    run_twin(P480, 14.0, mon, clock, x1_0=1e-5)
    st = mon.status()
    assert st.regime == Regime.LIMIT_CYCLE, st.message
    assert st.level == Level.ERROR
    assert st.amplitude_ratio == pytest.approx(1.0, abs=0.01)


def test_stale_and_bad_samples():
    clock = FakeClock()
    th = Thresholds(stale_timeout_s=1.0)
    mon = VibrationMonitor("x1", 1000.0, th, worker=PredictionWorker("inline", predict_fn=lambda p: fake_prediction()),
                           clock=clock)
    clock.t += 1.5
    st = mon.status()
    assert st.level == Level.STALE and "no input yet" in st.message
    mon.set_operating_point(P490)
    t = np.arange(3000) / 1000.0
    x = 1e-5 * np.sin(2 * np.pi * 80.0 * t)
    x[::20] = np.nan                       # 5 % NaN: gaps of 2 ms, bridged
    x[5] = np.inf
    for i in range(0, 3000, 100):
        clock.t += 0.1
        mon.add_block(t[i:i + 100], x[i:i + 100])
    mon.add_sample(1.0, 1e-5)             # out of order
    mon.add_sample(float("nan"), 1e-5)
    st = mon.status()
    assert st.estimate.samples_nonfinite == 150 + 1 + 1     # NaN values, the inf, the NaN stamp
    assert st.new_nonfinite == 152 and st.new_out_of_order == 1
    assert st.level == Level.WARN and "non-finite samples skipped" in st.message
    # the NaN/inf samples arrived (finite stamps): skipped, not missing
    assert st.new_missing == st.estimate.samples_missing == 0 and "missing" not in st.message
    assert st.estimate.amplitude_valid and st.estimate.amplitude == pytest.approx(1e-5, rel=0.02)
    st = mon.status()          # counters are per report: the next report is clean again
    assert st.new_nonfinite == 0 and "non-finite" not in st.message
    assert st.new_missing == 0 and "missing" not in st.message
    assert st.level == Level.OK, st.message
    # NaN only: not an input; the monitor goes STALE after the timeout
    for k in range(12):
        clock.t += 0.1
        mon.add_sample(3.0 + k, float("nan"))
    st = mon.status()
    assert st.level == Level.STALE and st.input_age_s == pytest.approx(1.2)
    # input returns after a gap: estimator restarts (WARN: gap), then OK once warmed up
    t2 = 10.0 + np.arange(2000) / 1000.0
    clock.t += 0.1
    mon.add_block(t2, 1e-5 * np.sin(2 * np.pi * 80.0 * t2))
    st = mon.status()
    assert st.level == Level.WARN and "input gaps" in st.message
    assert st.estimate.amplitude == pytest.approx(1e-5, rel=0.02)


def test_publisher_restart_with_earlier_stamps_recovers():
    """A stream that starts again at earlier stamps (simulator restarted with /clock from 0):
    after 0.1 s of refused samples the estimator restarts on the new stream."""
    clock = FakeClock()
    mon = VibrationMonitor("x1", 1000.0, worker=PredictionWorker("inline", predict_fn=lambda p: fake_prediction()),
                           clock=clock)
    mon.set_operating_point(P490)
    t = np.arange(3000) / 1000.0
    mon.add_block(t, 1e-5 * np.sin(2 * np.pi * 80.0 * t))
    mon.status()
    x2 = 3e-5 * np.sin(2 * np.pi * 80.0 * t)          # the new stream: same stamps again
    for i in range(0, 50):
        mon.add_sample(t[i], x2[i])                     # refused, not yet restarted
    assert mon.restarts == 0 and mon.estimator.samples_out_of_order == 50
    for i in range(50, 3000):
        mon.add_sample(t[i], x2[i])
    assert mon.restarts == 1
    st = mon.status()
    assert st.new_resets == 1 and "restarts" in st.message and st.level == Level.WARN
    assert st.estimate.amplitude == pytest.approx(3e-5, rel=0.02)
    # the same through the block path
    mon.add_block(t, 2e-5 * np.sin(2 * np.pi * 80.0 * t))
    assert mon.restarts == 2
    assert mon.status().estimate.amplitude == pytest.approx(2e-5, rel=0.02)


def test_growth_mismatch_warns_after_settling():
    pred = fake_prediction(re=-1.3)
    clock = FakeClock()
    mon = VibrationMonitor("x1", 1000.0, worker=PredictionWorker("inline", predict_fn=lambda p: pred), clock=clock)
    mon.set_operating_point(P490)
    t = np.arange(3000) / 1000.0
    x = 1e-6 * np.exp(-0.5 * t) * np.sin(2 * np.pi * 82.0 * t)      # decays at 0.5, not 1.3
    mon.status()                                                    # prediction seen at t = NaN
    for i in range(0, 3000, 100):
        clock.t += 0.1
        mon.add_block(t[i:i + 100], x[i:i + 100])
    st = mon.status()
    assert st.regime == Regime.STABLE
    assert st.growth_rate_error_per_s == pytest.approx(0.8, abs=0.02)
    assert st.level == Level.WARN and "differs from predicted" in st.message


def test_contact_lost_is_held(pred480):
    clock = FakeClock()
    mon = VibrationMonitor("x1_minus_x2", 1000.0, worker=PredictionWorker("inline", predict_fn=lambda p: pred480),
                           clock=clock)
    mon.set_operating_point(P480)
    t = np.arange(2000) / 1000.0
    lost = np.zeros(2000, bool)
    lost[1500] = True
    mon.add_block(t, 1e-4 * np.sin(2 * np.pi * 82 * t), lost)
    st = mon.status(now=clock.t)
    assert st.regime == Regime.CONTACT_LOST and st.level == Level.ERROR and st.contact_lost
    t2 = 2.0 + np.arange(1, 1000) / 1000.0
    mon.add_block(t2, 1e-4 * np.sin(2 * np.pi * 82 * t2))          # 1.5 s after the loss
    assert mon.status(now=clock.t).regime != Regime.CONTACT_LOST


def test_config_errors_name_the_value():
    with pytest.raises(ValueError, match="signal = 'y' is not allowed"):
        VibrationMonitor("y", 1000.0, worker_mode="inline")
    with pytest.raises(ValueError, match="sample_rate_Hz"):
        VibrationMonitor("x1", -1.0, worker_mode="inline")
    # a dataclass replace keeps validation
    with pytest.raises(ValueError, match="near_cycle_fraction"):
        replace(Thresholds(), near_cycle_fraction=0.0)
    assert EstimatorConfig(sample_rate_Hz=1000.0)


def test_operating_point_mismatch_names_each_derived_value():
    """A received operating point from a sender on other parameters (the monitor node and the
    offline replay ask the same function)."""
    from nip_twin.monitor import operating_point_mismatch

    p = NipParameters.default()
    assert operating_point_mismatch(p, p.delay_s, p.static_force_N, p.penetration_m) == []
    other = p.with_values(cover_circumference_m=1.8, contact_coefficient_N_per_m3=3.0e7)
    bad = operating_point_mismatch(p, other.delay_s, other.static_force_N, other.penetration_m)
    assert [b.split()[0] for b in bad] == ["delay", "nominal_penetration"]      # N0 is held (hold: load)
    assert f"delay {other.delay_s:.6g} s received vs {p.delay_s:.6g} s" in bad[0]
    assert operating_point_mismatch(p, p.delay_s * (1 + 1e-7)) == []           # rounding of a message


# ---------------------------------------------------------------------- regime by evidence
def _saturating_growth(fs, seconds, sigma0=0.10, ratio=10.0, p=8.0, snr_dB=30.0, seed=3):
    """A 82 Hz vibration whose envelope grows at sigma0 and saturates at ``ratio`` × its start:
    A(t) = A_s (1 + ((A_s/A_0)^p − 1) e^(−sigma0 p t))^(−1/p), i.e. d ln A/dt =
    sigma0 (1 − (A/A_s)^p) (a generalised logistic: +0.10 1/s until A nears A_s), with white
    noise at ``snr_dB`` below the start amplitude (in-band: the noise is white up to fs/2)."""
    t = np.arange(int(seconds * fs)) / fs
    a0, a_s = 1e-5, 1e-5 * ratio
    env = a_s * (1.0 + ((a_s / a0) ** p - 1.0) * np.exp(-sigma0 * p * t)) ** (-1.0 / p)
    rate = sigma0 * (1.0 - (env / a_s) ** p)
    rng = np.random.default_rng(seed)
    noise = a0 / math.sqrt(2) * 10 ** (-snr_dB / 20) * rng.standard_normal(t.size)
    return t, env * np.sin(2 * np.pi * 82.0 * t) + noise, rate


@pytest.mark.parametrize("fs", [2500.0])                # the rig's rate
def test_growth_at_the_old_threshold_stays_growing_until_it_saturates(fs):
    """Issue 22 item 4: a rig growing at +0.10 1/s (the old fixed threshold) is GROWING from the
    first valid growth rate until its envelope saturates, then LIMIT_CYCLE, with no flicker:
    the regime changes at most twice (UNKNOWN warm-up -> GROWING -> LIMIT_CYCLE), GROWING holds
    while the true growth rate is >= 0.05 1/s, and LIMIT_CYCLE comes only once it is below
    g = growth_threshold_per_s (the envelope has stopped growing)."""
    pred = fake_prediction(False, 0.10, "supercritical", cycle_x1=5e-5)
    clock = FakeClock()
    mon = VibrationMonitor("x1", fs, worker=PredictionWorker("inline", predict_fn=lambda p: pred), clock=clock)
    mon.set_operating_point(P480)
    t, x, rate = _saturating_growth(fs, 34.0)
    n = int(0.1 * fs)
    seq = []
    for i in range(0, t.size, n):
        clock.t += 0.1
        mon.add_block(t[i:i + n], x[i:i + n])
        st = mon.status()
        seq.append((st.regime, rate[min(i + n, t.size) - 1]))
    regimes = [r for r, _ in seq]
    changes = [regimes[0]] + [b for a, b in zip(regimes[:-1], regimes[1:]) if a != b]
    assert changes == [Regime.UNKNOWN, Regime.GROWING, Regime.LIMIT_CYCLE], changes
    first = regimes.index(Regime.GROWING)
    assert first * 0.1 < 2.0                                    # the warm-up (1.66 s)
    assert all(r == Regime.GROWING for r, g in seq[first:] if g >= 0.05)
    assert all(g < mon.thresholds.growth_threshold_per_s for r, g in seq if r == Regime.LIMIT_CYCLE)
    assert regimes[-1] == Regime.LIMIT_CYCLE


@pytest.mark.parametrize("sigma,se,was,trend", [
    (0.10, 0.01, False, "growing"), (0.03, 0.01, False, "undetermined"), (0.03, 0.01, True, "growing"),
    (0.0, 0.005, True, "steady"), (0.025, 0.005, True, "growing"), (-0.5, 0.01, False, "decaying"),
    (0.10, math.nan, False, "growing"), (0.01, math.nan, True, "steady"),
])
def test_growth_evidence_and_its_hysteresis(sigma, se, was, trend):
    """growing once σ̂ − 1.96 se > 0.02, held until σ̂ + 1.96 se < 0.02 (monitor.Thresholds)."""
    from nip_twin.monitor import growth_evidence
    assert growth_evidence(estimate(sigma=sigma, growth_rate_se_per_s=se), TH, was) == trend


def test_a_transport_loss_is_counted_and_named_not_a_wrong_rate():
    """Issue 22 item 5: 2.5 kHz, 15 % of the samples lost in bursts of 60 (a queue overflow,
    each longer than max_gap_s: restarts): every lost sample is in samples_missing and the
    status names the loss; the rate of the stamps is not blamed. Stamps at half the rate
    (a misconfiguration) are the rate message."""
    fs, clock = 2500.0, FakeClock()
    mon = VibrationMonitor("x1", fs, worker=PredictionWorker("inline", predict_fn=lambda p: fake_prediction()),
                           clock=clock)
    t = np.arange(int(4 * fs)) / fs
    x = 1e-5 * np.sin(2 * np.pi * 82.0 * t)
    keep = np.ones(t.size, bool)
    for i in range(0, t.size, 400):
        keep[i + 200:i + 260] = False
    msgs = []
    for i in range(0, t.size, 250):
        k = keep[i:i + 250]
        clock.t += 0.1
        mon.add_block(t[i:i + 250][k], x[i:i + 250][k])
        msgs.append(mon.status().message)
    e = mon.status().estimate
    assert e.samples_seen + e.samples_missing == t.size             # every stamp accounted for
    assert e.samples_missing == int((~keep).sum()) and e.resets > 0
    assert any("samples missing (gaps in the stamps: transport loss" in m for m in msgs)
    assert not any("from the stamps, configured" in m for m in msgs)
    half = VibrationMonitor("x1", fs, worker=PredictionWorker("inline", predict_fn=lambda p: fake_prediction()),
                            clock=clock)
    half.add_block(t[:5000] * 2.0, x[:5000])                             # 1250 Hz stamps
    st = half.status()
    assert "input rate 1250.0 Hz from the stamps, configured 2500 Hz" in st.message and "missing" not in st.message
    assert st.contact_lost is False                                      # not the count (a bug once)
    # more than a third lost, but in a few long holes within one run (a burst overflowing the
    # queue: over DDS 1036 of 5000 lost with 5 restarts, and a run read as "input rate ... from
    # the stamps"): a transport loss, not the rate (holes at a third of the steps or more are)
    few = VibrationMonitor("x1", fs, worker=PredictionWorker("inline", predict_fn=lambda p: fake_prediction()),
                           clock=clock)
    keep = np.arange(t.size) % 18 < 10              # 8 of every 18 stamps lost: holes under max_gap_s
    clock.t += 0.1
    few.add_block(t[keep], x[keep])
    st = few.status()
    e = st.estimate
    assert few.estimator.resets == 0 and 2 * few.estimator.missing_in_run > e.samples_seen   # > 1/3 in one run
    assert "samples missing (gaps in the stamps: transport loss" in st.message, st.message
    assert "from the stamps, configured" not in st.message, st.message
