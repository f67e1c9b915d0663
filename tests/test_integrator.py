"""The RK4/Hermite DDE integrator against independent references.

References: jitcdde (an independent adaptive DDE solver, compiled) at tight tolerance; the
rightmost root of the closed-form characteristic equation of the antisymmetric mode
(docs/model.md eqs. (21)-(22)), found by Newton here and independently by spectral collocation.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from nip_twin.integrator import NipIntegrator, simulate, simulate_ensemble
from nip_twin.model import pack
from nip_twin.params import NipParameters
from tests.foreign.fixtures import foreign_jitcdde_module  # noqa: F401  (the fixture)

P0 = NipParameters.default()
KICK = 1e-6


def jitcdde_reference(module, p, duration, dt_out, kick=KICK):
    """x1 from jitcdde at atol 1e-15, rtol 1e-11 on the same model (tests/foreign/jitc.py,
    compiled once per session; in the smooth regime its contact switch and clip are inactive)."""
    import tests.foreign.jitc as jitc

    times = np.arange(1, int(round(duration / dt_out)) + 1) * dt_out
    states = jitc.states_at(module, p, times, kick=(kick, 0.0, 0.0, 0.0), atol=1e-15, rtol=1e-11)
    return times, states[:, 0]


@pytest.mark.parametrize("speed_mpm", [480.0, 490.0])
def test_against_jitcdde(speed_mpm, foreign_jitcdde_module):
    # Default step 1e-4 s: max error over 2 s below 1e-4 of the kick (measured: 3.6e-11 m at
    # 480 m/min for a 1e-6 m kick); the step halving must cut it by about 2^4.
    p = P0.with_values(speed_mpm=speed_mpm)
    t_ref, x_ref = jitcdde_reference(foreign_jitcdde_module, p, 2.0, 1e-3)
    errors = []
    for dt in (2e-4, 1e-4):
        s = simulate(p, 2.0, kick_m=KICK, dt_s=dt, record_every=int(round(1e-3 / dt)), include_initial=False)
        assert np.allclose(s.t, t_ref, atol=1e-12)
        assert np.all(s.force > 0)  # smooth regime, where the reference's unclipped law is the same
        errors.append(np.max(np.abs(s.x1 - x_ref)))
    assert errors[1] < 1e-4 * KICK
    assert 12 < errors[0] / errors[1] < 20   # fourth order: ratio 16


def test_observed_order_is_four():
    # Self-convergence at 510 m/min over 1 s (includes the delayed values from t = τ on).
    p = P0.with_values(speed_mpm=510.0)
    dts = [4e-4, 2e-4, 1e-4, 5e-5]
    finals = [simulate(p, 1.0, dt_s=dt, include_initial=False).x1[-1] for dt in dts]
    ref = simulate(p, 1.0, dt_s=1.25e-5, include_initial=False).x1[-1]
    err = np.abs(np.array(finals) - ref)
    orders = np.log2(err[:-1] / err[1:])
    assert np.all(np.abs(orders - 4.0) < 0.3), orders


def test_equilibrium_stays_at_rest_and_force_is_static_force():
    for hold in ("load", "penetration"):
        p = P0.with_values(hold=hold, thickness_mm=0.9)
        s = simulate(p, 1.0, kick_m=0.0)
        assert np.max(np.abs(s.x1)) == 0.0 and np.max(np.abs(s.x2)) == 0.0
        assert np.allclose(s.force, p.static_force_N, rtol=1e-14)


def _rightmost_newton(p):
    """Rightmost root of m λ² + c'λ + k' − K e^{−λτ} (identical rolls), Newton from a grid."""
    m = p.mass1_kg
    cp = p.damping1_Ns_per_m + 2 * p.nip_damping_total_Ns_per_m
    kp = p.stiffness1_N_per_m + 2 * p.nip_stiffness_N_per_m
    K = 2 * p.relaxation_fraction * p.nip_stiffness_N_per_m
    tau = p.delay_s
    wn = np.sqrt(kp / m)
    best = None
    for w0 in np.arange(0.7 * wn, 1.3 * wn, 2.0):
        lam = 1j * w0
        for _ in range(100):
            if lam.real * tau < -300:   # diverged to a far-left region: not the rightmost root
                break
            e = np.exp(-lam * tau)
            step = (m * lam**2 + cp * lam + kp - K * e) / (2 * m * lam + cp + K * tau * e)
            lam -= step
            if abs(step) < 1e-14 * abs(lam):
                break
        if abs(step) < 1e-10 * abs(lam) and lam.imag > 0 and (best is None or lam.real > best.real):
            best = lam
    return best


@pytest.mark.parametrize("speed_mpm", [480.0, 490.0])
def test_linear_growth_rate_matches_rightmost_root(speed_mpm):
    # Tiny kick (1e-10 m, 4e-7 of δ0): the solution is linear; after the other roots have
    # decayed, the log of the oscillation peaks of y = x1 − x2 grows at Re λ and the
    # oscillation has frequency Im λ.
    p = P0.with_values(speed_mpm=speed_mpm)
    lam = _rightmost_newton(p)
    from nip_twin.analysis.roots import rightmost_roots
    from nip_twin.model import first_order_system

    A0, A1 = first_order_system(p)
    spectral = rightmost_roots(A0, A1, p.delay_s, count=2)[0].value
    assert abs(spectral - lam) < 1e-8 * abs(lam)

    s = simulate(p, 12.0, kick_m=1e-10, include_initial=False)
    y = s.x1 - s.x2
    keep = s.t > 6.0
    t, y = s.t[keep], y[keep]
    peaks = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    slope = np.polyfit(t[peaks], np.log(y[peaks]), 1)[0]
    freq = 2 * np.pi * (len(peaks) - 1) / (t[peaks[-1]] - t[peaks[0]])
    assert slope == pytest.approx(lam.real, abs=0.02)
    assert freq == pytest.approx(lam.imag, rel=1e-3)


def test_streaming_in_chunks_equals_one_run():
    p = P0.with_values(speed_mpm=510.0)
    one = NipIntegrator(p, initial=(KICK, 0, 0, 0), record_every=10).advance(1.0)
    integ = NipIntegrator(p, initial=(KICK, 0, 0, 0), record_every=10)
    parts = [integ.advance(d) for d in (0.0123, 0.3, 0.0007, 0.687)]
    t = np.concatenate([q.t for q in parts])
    x = np.concatenate([q.x1 for q in parts])
    assert integ.time_s == pytest.approx(1.0, abs=1e-12)
    assert np.array_equal(t, one.t[: len(t)]) and np.array_equal(x, one.x1[: len(x)])
    assert len(t) == len(one.t) == 1000


def test_constant_memory():
    integ = NipIntegrator(P0, initial=(KICK, 0, 0, 0))
    cap = integ.history_capacity
    for _ in range(5):
        integ.advance(1.0)
    assert integ.history_capacity == cap
    assert cap <= P0.delay_s / integ.dt + 10


def test_ensemble_matches_streaming():
    pts = [P0.with_values(speed_mpm=v, thickness_mm=s) for v in (480.0, 515.0) for s in (0.9, 1.1)]
    ens = simulate_ensemble(pts, 0.5, kick_m=KICK, record_every=5)
    for i, p in enumerate(pts):
        one = simulate(p, 0.5, kick_m=KICK, record_every=5)
        # Same kernels; only the interpolation weight is computed differently (fixed offset vs
        # arc length), so they agree to rounding: 1e-11 of the kick over 5000 steps.
        assert np.allclose(ens.x1[i], one.x1, rtol=0, atol=1e-11 * KICK)
        assert np.allclose(ens.force[i], one.force, rtol=1e-13)


def test_speed_change_delay_moves_over_one_revolution():
    # After a speed change at t_s the delayed time t_d solves s(t_d) = s(t) − C: for one
    # revolution at the new speed the cover point in the nip was imprinted at the old speed,
    # so the delay is (t − t_s)(1 − v1/v0) + C/v0 until that reaches C/v1 (after C/v1 s), then
    # C/v1 (exact up to rounding).
    C = 1.728
    v0, v1 = 480.0 / 60, 540.0 / 60
    p0 = P0.with_values(speed_mpm=480.0)
    integ = NipIntegrator(p0, initial=(KICK, 0, 0, 0))
    integ.advance(0.5)
    assert integ.current_delay_s() == pytest.approx(C / v0, abs=1e-12)
    t_s = integ.time_s
    integ.set_parameters(p0.with_values(speed_mpm=540.0))
    for _ in range(6):
        integ.advance(0.037)
        dt = integ.time_s - t_s
        expected = max(dt * (1 - v1 / v0) + C / v0, C / v1)
        assert integ.current_delay_s() == pytest.approx(expected, abs=1e-12)
        # while t_d is before the change, the value is the imprint the old-speed run wrote
        t_d = integ.time_s - integ.current_delay_s()
        if t_d >= t_s:
            continue
        ref = NipIntegrator(p0, initial=(KICK, 0, 0, 0), record_every=1).advance(0.5)
        assert integ.delayed_displacement_m() == pytest.approx(
            np.interp(t_d, ref.t, ref.x1 - ref.x2), abs=2e-3 * KICK)   # linear interp. of a 10 kHz record
    integ.advance(C / v1)
    assert integ.current_delay_s() == pytest.approx(C / v1, abs=1e-12)


def test_speed_decrease_grows_history_and_runs():
    integ = NipIntegrator(P0.with_values(speed_mpm=540.0), initial=(KICK, 0, 0, 0))
    integ.advance(0.3)
    cap = integ.history_capacity
    integ.set_parameters(P0.with_values(speed_mpm=100.0))
    s = integ.advance(2.0)
    assert integ.history_capacity > cap and np.all(np.isfinite(s.x1))


def _force_law(p, delta, delta_delayed, rate):
    """docs/model.md eqs. (7)-(8) from the SI parameters (not the kernels' packed vector):
    (N unclipped, N)."""
    scale = p.face_width_m / p.thickness_m
    two_r = 2 * p.equivalent_radius_m
    a3 = (two_r * np.maximum(delta, 0.0)) ** 1.5
    a3_delayed = (two_r * np.maximum(delta_delayed, 0.0)) ** 1.5
    raw = scale * (p.contact_coefficient * (a3 - p.relaxation_fraction * a3_delayed)
                   + p.nip_damping_Ns_per_m * rate)
    return raw, np.where(delta > 0, np.maximum(raw, 0.0), 0.0)


def test_kick_is_exact_jump_and_separation_runs_without_nan():
    # A kick far larger than δ0 separates the rolls: no NaN, contact returns. The recorded
    # penetration, half-width, force and contact_lost are checked against the state itself
    # and the force law evaluated independently. At 480 m/min τ = 1.728/8 s = 2160 steps, so
    # y(t − τ) is the recorded y 2160 steps earlier (0 before t = 0: the past is the rest state).
    p = P0.with_values(speed_mpm=480.0)
    d0 = p.penetration_m
    lag = 2160
    assert p.delay_s == pytest.approx(lag * 1e-4, rel=1e-14)
    integ = NipIntegrator(p, dt_s=1e-4, record_every=1)
    before = integ.advance(0.01)
    integ.kick(dx1_m=-5 * d0, dx2_m=0.0)
    assert integ.state[0] == -5 * d0 and integ.state[2] == 0.0     # at rest before: exact jump
    s = integ.advance(1.0)
    for f in ("x1", "v1", "x2", "v2", "force", "delta", "half_width"):
        assert np.all(np.isfinite(getattr(s, f))), f

    delta = d0 + s.x1 - s.x2
    assert np.array_equal(s.delta, delta)
    assert np.allclose(s.half_width, np.sqrt(2 * p.equivalent_radius_m * np.maximum(delta, 0)),
                       rtol=1e-15, atol=0)
    y_all = np.concatenate([[0.0], before.x1 - before.x2, s.x1 - s.x2])   # y at steps 0, 1, ...
    steps = np.rint(s.t / 1e-4).astype(int)
    assert np.array_equal(steps, np.arange(101, 101 + len(s)))
    y_delayed = np.where(steps >= lag, y_all[np.maximum(steps - lag, 0)], 0.0)
    # The delayed lookup at the kick's step itself may take either side of the jump: skip it.
    keep = steps - lag != 100
    raw, expected = _force_law(p, delta, d0 + y_delayed, s.v1 - s.v2)
    tol = 1e-9 * p.static_force_N
    assert np.all(np.abs(s.force - expected)[keep] <= tol)
    clear = keep & (np.abs(raw) > tol)      # away from the clip threshold N = 0
    assert np.array_equal(s.contact_lost[clear], (expected == 0.0)[clear])
    # Both kinds of contact loss happen in this run, and contact returns.
    assert np.any(s.contact_lost & (delta <= 0))           # rolls apart
    assert np.any(s.contact_lost & (delta > 0))            # touching, but the law would pull
    assert np.all(s.contact_lost[delta <= 0])
    assert (~s.contact_lost).any()


def test_a_long_decay_ends_in_zeros_not_subnormal_numbers():
    """420 s at the stable default point from 1 µm: the motion decays through 1e-300 m. Each
    state component is 0 or at least FLUSH_TO_ZERO (never subnormal: that would make each
    step about 30x slower, docs/RELIABILITY.md), and the run ends exactly at rest."""
    from nip_twin.model import FLUSH_TO_ZERO

    integ = NipIntegrator(P0, initial=(KICK, 0.0, 0.0, 0.0), record_every=10)
    for _ in range(42):
        s = integ.advance_steps(100_000)
        for f in ("x1", "v1", "x2", "v2"):
            a = np.abs(getattr(s, f))
            assert np.all((a == 0.0) | (a >= FLUSH_TO_ZERO)), f
    assert np.all(integ.state == 0.0)
    assert np.all(s.force == pytest.approx(P0.static_force_N, rel=1e-12))


def test_bad_arguments():
    with pytest.raises(ValueError, match="dt_s"):
        NipIntegrator(P0, dt_s=float("nan"))
    with pytest.raises(ValueError, match="too coarse"):
        NipIntegrator(P0, dt_s=0.1)
    with pytest.raises(ValueError, match="finite"):
        NipIntegrator(P0).kick(dx1_m=float("inf"))
    with pytest.raises(ValueError, match="cover_circumference"):
        NipIntegrator(P0).set_parameters(P0.with_values(cover_circumference_m=2.0))


def test_pure_python_path_matches_compiled():
    # NUMBA_DISABLE_JIT=1 runs the same kernels as plain Python/numpy (the fallback path).
    code = ("import numpy as np; from nip_twin.params import NipParameters as P;"
            "from nip_twin.integrator import simulate;"
            "s = simulate(P.default().with_values(speed_mpm=510.0), 0.25, kick_m=1e-6);"
            "import sys; sys.stdout.buffer.write(s.x1.tobytes())")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, check=True).stdout
    pure = np.frombuffer(out, dtype=float)
    from nip_twin._jit import HAVE_NUMBA

    compiled = simulate(P0.with_values(speed_mpm=510.0), 0.25, kick_m=1e-6).x1
    if not HAVE_NUMBA:
        pytest.skip("numba not installed: only the pure path exists")
    # Same operations in the same order; LLVM may fuse or reorder floating point slightly.
    assert len(pure) == len(compiled)
    assert np.allclose(pure, compiled, rtol=0, atol=1e-12 * 1e-6)


def test_simulate_sampled_is_the_streaming_run_with_its_changes():
    """simulate_sampled (the twin run of the replays and of the recording generator): sample 0
    is the start state, samples fall on the step grid, a change applies from its sample on,
    and a change that cannot be applied is reported and skipped."""
    from nip_twin.integrator import NipIntegrator, sample_step, simulate_sampled

    p = NipParameters.default()
    q = p.with_values(speed_mpm=480.0)
    assert sample_step(1 / 2500.0) == (pytest.approx(1e-4), 4)
    assert sample_step(1 / 3000.0)[1] == 4                      # never coarser than the default step
    start = (2e-5, 0.0, 0.0, 0.0)
    run, p_end, notes = simulate_sampled(p, 2500.0, 2501, start, [(1000, q)])
    integ = NipIntegrator(p, 1e-4, initial=start, record_every=4)
    first, a = integ.current_sample(), integ.advance_steps(999 * 4)
    integ.set_parameters(q)
    b = integ.advance_steps(1501 * 4)
    for f in ("t", "x1", "v1", "x2", "v2", "force"):
        ref = np.concatenate([getattr(first, f), getattr(a, f), getattr(b, f)])
        assert np.array_equal(getattr(run, f), ref), f
    assert run.t[0] == 0.0 and run.x1[0] == 2e-5 and p_end == q and notes == []
    bad = p.with_values(cover_circumference_m=2.0)
    run2, p_end2, notes2 = simulate_sampled(p, 2500.0, 100, start, [(50, bad)])
    assert len(run2.t) == 100 and p_end2 == p
    assert len(notes2) == 1 and "t = 0.020 s not applied" in notes2[0] and "cover_circumference_m" in notes2[0]


def test_contact_loss_orbit_against_jitcdde(foreign_jitcdde_module):
    """The contact-loss regime against jitcdde (tests/foreign/jitc.py: the force (8) with
    jitcdde's ``conditional`` and exact kinks, adaptive steps at atol 1e-12 m, rtol 1e-9).

    Default point (490 m/min, 1 mm): from a sinusoidal past of x1 − x2 = 270 µm at 78.8 Hz
    (above the 228 µm threshold orbit) both settle on the stable cycle of x1 ≈ 132.86 µm with
    24 % contact loss (README). The force is not smooth where contact is lost and regained
    (kinks in N and its delayed copy), so RK4 + Hermite is no longer fourth order: the
    observed order is about 2 (measured over the first second: errors 6.3e-8, 2.3e-8,
    6.2e-9, 1.7e-9 m at dt = 2e-4 ... 2.5e-5 s; ratio 3.7 per halving at the default step).
    Measured at the default step 1e-4 s: max |x1 error| 2.3e-8 m over 1 s (1.7e-4 of the
    amplitude), 2.6e-8 m over 6 s (the cycle's phase is neutral, so phase error accumulates
    slowly); settled amplitude of x1 (first harmonic per cycle, mean over the last second,
    tests/foreign/rigs.true_envelope) 133.0340 µm, jitcdde's the same to 1.0e-7 relative.
    Bounds: 3x those measured errors. Cost: jitcdde 2.5 s CPU (the module compiled once per
    session by the fixture)."""
    import tests.foreign.jitc as jitc

    p = P0.with_values(speed_mpm=490.0)
    w, Y = 2 * np.pi * 78.8, 2.7e-4
    th = np.linspace(-1.05 * p.delay_s, 0.0, 2000)
    c, s_ = np.cos(w * th), np.sin(w * th)
    states = np.stack([Y / 2 * c, -w * Y / 2 * s_, -Y / 2 * c, w * Y / 2 * s_], axis=1)
    rates = np.stack([states[:, 1], -w * w * Y / 2 * c, states[:, 3], w * w * Y / 2 * c], axis=1)
    duration = 6.0
    ref = jitc.integrate(foreign_jitcdde_module, p, 1000.0, duration, past=(th, states, rates))
    k0 = int(round(ref["t0_s"] * 1000.0))
    n = ref["t"].size

    def run(dt):
        integ = NipIntegrator(p, dt, initial=(Y / 2, 0.0, -Y / 2, 0.0),
                              past=lambda t: (Y * np.cos(w * t), -w * Y * np.sin(w * t)),
                              record_every=int(round(1e-3 / dt)))
        out = integ.advance(ref["t0_s"] + duration + 5e-4)
        sl = slice(k0 - 1, k0 - 1 + n)
        assert np.allclose(out.t[sl], ref["t"] + ref["t0_s"], atol=1e-9)
        return out.x1[sl], out.contact_lost[sl]

    x_def, lost = run(1e-4)
    x_half, _ = run(5e-5)
    amp = 0.5 * np.ptp(ref["x1"][-1000:])
    assert amp == pytest.approx(132.86e-6, rel=1e-4)                     # the README's orbit
    lost_ref = np.mean(ref["force"][-1000:] == 0.0)
    assert lost_ref >= 0.20 and abs(np.mean(lost[-1000:]) - lost_ref) <= 0.002
    e_def = np.abs(x_def - ref["x1"])
    e_half = np.abs(x_half - ref["x1"])
    assert e_def[:1000].max() < 3 * 2.3e-8
    assert e_def.max() < 3 * 2.6e-8
    assert 2.5 < e_def[:1000].max() / e_half[:1000].max() < 8.0    # order ≈ 2 (1.3 .. 3)
    from tests.foreign.rigs import true_envelope

    t_last = ref["t"][-1000:]
    h1_ref = true_envelope(t_last, ref["x1"][-1000:])["first_harmonic"].mean()
    h1 = true_envelope(t_last, x_def[-1000:])["first_harmonic"].mean()
    assert abs(h1 / h1_ref - 1) < 3 * 1.0e-7
