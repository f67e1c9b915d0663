"""The fit's least-squares problem (nip_twin/fit/problem.py) on a tiny record: the tests behind
its mutation score (docs/RELIABILITY.md "Mutation testing").

A record of 0.2 s (500 samples at 2.5 kHz, x1 and x2) is the twin's own response at chosen
parameters from a chosen state with the state held over the past (the model is exact there,
so the residual at the truth is 0 and the states solve to the chosen one). Checked against
independent references:
* the residual's whitening and layout against the data and a NipIntegrator-free closed form
  (a record of zeros: the residual is −model/σ), the penalty outside the parameters' range;
* the state solve (variable projection) from a wrong guess back to the chosen state;
* the Jacobian (Kaufman's form: parameter columns with the state columns projected out)
  against central differences of the reduced residual u ↦ r(u, z*(u)) computed here with
  the states re-solved at each point (at a zero residual the two agree to first order; 1e-3
  of the column's norm asserted, the differences' truncation and the state tolerance);
* the stages' layouts (runs of a segment length over a horizon, a remainder under half a
  run dropped; "whole"; "cover" one run below ``cover_from_s``, consecutive runs and the
  quiet tail above it) against the docstring's rules, counted by hand;
* ``residual_floors`` against white noise of known σ added to the record.
No fixture (each test builds its ~1 ms problem; the file runs in a few seconds).
"""
import math

import numpy as np
import pytest

from nip_twin.fit import coordinates as C
from nip_twin.fit import problem as P
from nip_twin.fit.dataset import Dataset
from nip_twin.fit.outputs import segment_response
from nip_twin.params import NipParameters

TS = 4e-4
BASE = NipParameters.default()
TRUTH = BASE.replace(stiffness1_N_per_m=3.5e8, damping1_Ns_per_m=2.0e4)
Z0 = np.array([2e-6, 0.0, -1e-6, 1e-4])
FREE = ("stiffness1_N_per_m", "damping1_Ns_per_m")
U_TRUE = np.array([math.log(3.5e8), math.log(2.0e4)])
SIGMA = 1e-9


class HeldPast:
    """A record's past as the solver's _RecordPast gives it where the initial state is known
    (asked at a sample index); ``callable_past``: the same held state as a function of θ."""

    def __init__(self, z, callable_past=False):
        self.z = np.asarray(z, dtype=float)
        self.callable_past = callable_past
        self.asked = []

    def at(self, a):
        assert isinstance(a, (int, np.integer)) and a >= 0, a
        self.asked.append(int(a))
        if self.callable_past:
            y, yp = self.z[0] - self.z[2], self.z[1] - self.z[3]
            return (lambda theta: (y + 0.0 * theta, yp + 0.0 * theta)), self.z.copy()
        return "constant", self.z.copy()


def record(n=500, params=TRUTH, z=Z0, noise=None, seed=0, noise_given=True):
    out = segment_response(params, z, "constant", n, TS, ("x1", "x2"))
    sig = {q: out[q].copy() for q in ("x1", "x2")}
    if noise is not None:
        rng = np.random.default_rng(seed)
        for q in sig:
            sig[q] += noise * rng.normal(size=n)
    return Dataset(np.arange(n) * TS, sig, BASE.speed_mps, noise={q: SIGMA for q in sig} if noise_given else {})


def problem(ds, guess=Z0, fixed=False, free=FREE, noise=SIGMA, layout="whole", u=U_TRUE, base=BASE, start=0,
            callable_past=False, step=1e-4):
    prob = P.Problem([ds], base, free, [{q: noise for q in ds.quantities}], [fixed])
    prob.pasts = [HeldPast(guess, callable_past)]
    prob.starts = [start]
    prob.zscale = [np.array([2e-6, 2e-6 * 500, 2e-6, 2e-6 * 500])]
    prob.cover_from_s = 0.3
    prob.set_stage(layout, step, u)
    return prob


def test_constants():
    assert (P.QUIET_RATIO, P._FD_STEP, P._Z_STEP, P._STATE_TOL, P._DECAYED, P._TAIL_S, P._PENALTY) == (
        1.2, 1e-6, 1e-6, 1e-3, 0.02, 0.5, 1e3)


def test_residual_at_the_truth_is_zero_and_its_layout():
    ds = record()
    prob = problem(ds)
    assert prob.p == 2 and prob.size == 1000 and len(prob.segments) == 1
    r = prob.fun(U_TRUE)
    assert r.shape == (1000,)
    assert np.max(np.abs(r)) < 1e-6                       # in units of σ
    assert np.allclose(prob.segments[0].z, Z0, rtol=0, atol=1e-12)
    # a record of zeros: the residual is −model/σ, x1's samples first, then x2's
    zero = Dataset(ds.t_s, {"x1": np.zeros(500), "x2": np.zeros(500)}, BASE.speed_mps)
    prob = problem(zero, fixed=True, noise=2 * SIGMA)
    r = prob.fun(U_TRUE)
    assert np.allclose(r[:500], -ds.signals["x1"] / (2 * SIGMA), rtol=1e-9, atol=1e-9)
    assert np.allclose(r[500:], -ds.signals["x2"] / (2 * SIGMA), rtol=1e-9, atol=1e-9)


def test_params_at_the_record_s_operating_point():
    ds = Dataset(np.arange(100) * TS, {"x1": np.zeros(100)}, 7.0)
    prob = P.Problem([ds], BASE, FREE, [{"x1": 1.0}], [True])
    p = prob.params(0, U_TRUE)
    assert p.speed_mps == 7.0 and p.stiffness1_N_per_m == pytest.approx(3.5e8, rel=1e-14)
    assert p.damping1_Ns_per_m == pytest.approx(2e4, rel=1e-14) and p.mass1_kg == BASE.mass1_kg


def test_penalty_outside_the_range():
    ds = record()
    prob = problem(ds)
    from nip_twin.params import SPECS

    high = next(s.high for s in SPECS if s.name == "stiffness1_N_per_m")
    r = prob.fun(np.array([math.log(high) + 1.0, U_TRUE[1]]))
    assert r.shape == (1000,) and np.all(r == 1e3)
    # and back inside, the residual again
    assert np.max(np.abs(prob.fun(U_TRUE))) < 1e-6


def test_the_states_solve_to_the_record_s_state():
    """From a guess 30 % off in every state component, the solve reaches the chosen state
    (the residual at the truth ~0), unless the state is held fixed."""
    ds = record()
    prob = problem(ds, guess=Z0 * 1.3 + np.array([0, 1e-4, 0, 0]))
    r = prob.fun(U_TRUE)
    assert np.max(np.abs(r)) < 0.05
    assert np.allclose(prob.segments[0].z, Z0, rtol=0, atol=1e-3 * np.abs(Z0).max() + 1e-9 * np.array([1, 500, 1, 500]))
    held = problem(ds, guess=Z0 * 1.3, fixed=True)
    assert np.max(np.abs(held.fun(U_TRUE))) > 100
    assert np.array_equal(held.segments[0].z, Z0 * 1.3)


def reduced(prob, u):
    return prob.fun(u).copy()


def central_columns(prob, u, h=1e-4):
    """The reduced residual's central differences in each fit coordinate at u, columns."""
    cols = []
    for k in range(u.size):
        e = np.zeros(u.size)
        e[k] = h
        cols.append((reduced(prob, u + e) - reduced(prob, u - e)) / (2 * h))
    return np.column_stack(cols)


def test_jacobian_is_the_reduced_residual_s_derivative():
    """Kaufman's form against central differences of the reduced residual (states re-solved)."""
    ds = record()
    prob = problem(ds)
    j = prob.jac(U_TRUE)
    assert j.shape == (1000, 2)
    fd = central_columns(prob, U_TRUE)
    for k in range(2):
        assert np.linalg.norm(j[:, k] - fd[:, k]) < 1e-3 * np.linalg.norm(fd[:, k]), k
    # the columns are orthogonal to the state columns (projected out)
    jz = prob.segments[0].jz
    assert np.max(np.abs(jz.T @ j)) < 1e-8 * np.linalg.norm(jz) * np.linalg.norm(j)
    # evaluated elsewhere last: the Jacobian at u solves the states at u first
    # (from the other point's states, the solve stops within its tolerance: 1e-5 measured)
    prob.fun(U_TRUE + np.array([0.02, -0.05]))
    j2 = prob.jac(U_TRUE)
    for k in range(2):
        assert np.linalg.norm(j2[:, k] - j[:, k]) < 1e-3 * np.linalg.norm(j[:, k])


def test_jacobian_with_the_state_held():
    """A held state: the plain parameter columns, ∂r/∂u, equal to the differences of fun."""
    ds = record()
    prob = problem(ds, fixed=True)
    j = prob.jac(U_TRUE)
    fd = central_columns(prob, U_TRUE)
    for k in range(2):
        assert np.linalg.norm(j[:, k] - fd[:, k]) < 1e-3 * np.linalg.norm(fd[:, k]), k


def test_jacobian_steps_back_at_the_range_edge():
    """A parameter at its range's high: the forward step is refused, the column is taken
    backwards (the same column to first order)."""
    from nip_twin.params import SPECS

    high = next(s.high for s in SPECS if s.name == "mass2_kg")
    p = TRUTH.replace(mass2_kg=high)
    ds = record(params=p)
    u = np.array([C.to_fit("mass2_kg", high)])
    prob = problem(ds, fixed=True, free=("mass2_kg",), u=u)
    j = prob.jac(u)
    fd = (reduced(prob, u) - reduced(prob, u - 1e-4)) / 1e-4
    assert np.all(np.isfinite(j)) and np.linalg.norm(j[:, 0] - fd) < 1e-2 * np.linalg.norm(fd)


def test_stage_layouts():
    ds = record(n=1000)                                   # 0.4 s
    prob = problem(ds, layout=(0.1, 0.3))
    # runs of 250 samples over the first 750: 0, 250, 500
    assert [(s.a, s.n) for s in prob.segments] == [(0, 250), (250, 250), (500, 250)]
    prob.set_stage((0.1, 0.35), 1e-4, U_TRUE)            # 875: a remainder of 125 = half a run: kept
    assert [(s.a, s.n) for s in prob.segments][-1] == (750, 125)
    prob.set_stage((0.1, 0.34), 1e-4, U_TRUE)            # 850: a remainder of 100 < 125: dropped
    assert [(s.a, s.n) for s in prob.segments][-1] == (500, 250)
    prob.set_stage((0.1, 9.0), 1e-4, U_TRUE)             # a horizon past the end: the record's end
    assert [(s.a, s.n) for s in prob.segments] == [(0, 250), (250, 250), (500, 250), (750, 250)]
    prob.set_stage("whole", 2e-4, U_TRUE)
    assert [(s.a, s.n) for s in prob.segments] == [(0, 1000)] and prob.max_step == 2e-4
    # a run starts from the record's past at its first sample (here the held state)
    assert all(s.past == "constant" for s in prob.segments)
    # "refine": the segments kept, only the step changed
    before = prob.segments
    prob.set_stage("refine", 5e-5, U_TRUE)
    assert prob.segments is before and prob.max_step == 5e-5


def test_cover_layouts():
    ds = record(n=1000)                                   # 0.4 s, above cover_from_s = 0.3 s
    prob = problem(ds, layout=("cover", 0.15))
    # runs of 375 over the whole record: 0, 375, 750 — the last 250 ≥ 187: its own run
    assert [(s.a, s.n) for s in prob.segments] == [(0, 375), (375, 375), (750, 250)]
    prob.set_stage(("cover", 0.17), 1e-4, U_TRUE)        # 425: 0, 425, 850 — 150 < 212: joins
    assert [(s.a, s.n) for s in prob.segments] == [(0, 425), (425, 575)]
    short = problem(record(n=700), layout=("cover", 0.1))  # 0.28 s ≤ 0.3 s: one run
    assert [(s.a, s.n) for s in short.segments] == [(0, 700)]


def test_simulated_length_after_the_response_decays():
    """A heavily damped response (c 100× the default's) decays below 2 % of σ within the
    record: the run is simulated only up to there plus 0.5 s, the model's rest value after.
    With 3000 samples (1.2 s) the tail is 0.5 s = 1250 samples past the last live sample."""
    heavy = BASE.replace(damping1_Ns_per_m=2e6, damping2_Ns_per_m=2e6)
    u = np.array([math.log(heavy.stiffness1_N_per_m), math.log(2e6)])
    ds = record(n=3000, params=heavy, z=np.array([1e-8, 0.0, 0.0, 0.0]))
    prob = problem(ds, guess=np.array([1e-8, 0.0, 0.0, 0.0]), fixed=True, u=u, base=heavy)
    seg = prob.segments[0]
    full = segment_response(heavy, [1e-8, 0, 0, 0], "constant", 3000, TS, ("x1", "x2"))
    live = (np.abs(full["x1"]) > 0.02 * SIGMA) | (np.abs(full["x2"]) > 0.02 * SIGMA)
    last = int(np.flatnonzero(live)[-1])
    assert last < 1500
    assert seg.n_sim == last + 1 + 1250
    r = prob.fun(u)
    assert np.max(np.abs(r)) < 1e-6                      # the rest value is the record there


def test_quiet_tail_is_the_rest_value():
    """In a "cover" stage the samples after the response has decayed for good (and 0.5 s
    more), where the record is its noise alone (RMS within 1.2 σ), are one run at rest."""
    heavy = BASE.replace(damping1_Ns_per_m=2e6, damping2_Ns_per_m=2e6)
    u = np.array([math.log(heavy.stiffness1_N_per_m), math.log(2e6)])
    z = np.array([1e-8, 0.0, 0.0, 0.0])
    ds = record(n=3000, params=heavy, z=z, noise=SIGMA)
    prob = problem(ds, guess=z, fixed=True, u=u, layout=("cover", 0.2), base=heavy)
    full = segment_response(heavy, z, "constant", 3000, TS, ("x1", "x2"))
    live = (np.abs(full["x1"]) > 0.02 * SIGMA) | (np.abs(full["x2"]) > 0.02 * SIGMA)
    end = int(np.flatnonzero(live)[-1]) + 1 + 1250
    segs = [(s.a, s.n, s.rest) for s in prob.segments]
    assert segs[-1] == (end, 3000 - end, True)
    assert prob.segments[-1].n_sim == 0
    cuts = list(range(0, end, 500))
    if end - cuts[-1] < 250:
        cuts.pop()
    assert [a for a, _, _ in segs[:-1]] == cuts
    # a record louder than 1.2 σ in its tail has no quiet tail
    loud = record(n=3000, params=heavy, z=z, noise=1.5 * SIGMA)
    prob = problem(loud, guess=z, fixed=True, u=u, layout=("cover", 0.2), base=heavy)
    assert not any(s.rest for s in prob.segments)
    assert prob.segments[-1].a + prob.segments[-1].n == 3000


def test_residual_floors():
    """Data = model + white noise σ, whitened by 2σ: the residual's floor σ (within 5 %) is
    returned, being below (1 − 0.05)·2σ; whitened by σ it is not; a given noise is kept."""
    ds = record(n=2500, noise=SIGMA, noise_given=False)
    prob = problem(ds, fixed=True, noise=2 * SIGMA)
    noise = [{"x1": 2 * SIGMA, "x2": 2 * SIGMA}]
    out = P.residual_floors(prob, noise, U_TRUE, 0.05)
    assert set(out) == {(0, "x1"), (0, "x2")}
    assert all(v == pytest.approx(SIGMA, rel=0.05) for v in out.values())
    # the residual is the noise added (the model is exact): its floor at the record's rate
    from nip_twin.fit.dataset import out_of_band_std

    clean = record(n=2500)
    for q in ("x1", "x2"):
        want = out_of_band_std(ds.signals[q] - clean.signals[q], 1 / TS)
        assert out[(0, q)] == pytest.approx(want, rel=1e-6)
    assert P.residual_floors(problem(ds, fixed=True, noise=SIGMA), [{"x1": SIGMA, "x2": SIGMA}], U_TRUE, 0.05) == {}
    given = record(n=2500, noise=SIGMA, noise_given=True)
    assert P.residual_floors(problem(given, fixed=True, noise=2 * SIGMA), noise, U_TRUE, 0.05) == {}
    # at the penalty: nothing
    bad = np.array([100.0, U_TRUE[1]])
    assert P.residual_floors(prob, noise, bad, 0.05) == {}


def test_memo_past_evaluates_once_per_grid():
    calls = []

    def past(theta):
        calls.append(theta.copy())
        return theta * 2.0, theta * 3.0

    m = P._MemoPast(past)
    th = np.linspace(-1.0, 0.0, 5)
    a = m(th)
    b = m(th.copy())
    assert len(calls) == 1 and np.array_equal(a[0], th * 2) and np.array_equal(b[1], th * 3)
    c = m(th + 1e-3)                                     # the same shape, other values
    assert len(calls) == 2 and np.array_equal(c[0], (th + 1e-3) * 2)
    m(np.linspace(-1.0, 0.0, 6))                         # another shape
    assert len(calls) == 3


def test_stale_state_columns_are_refreshed():
    """The states' columns are reused between evaluations (a chord method); where a step
    with them fails to lower the cost (the parameters moved far), they are computed afresh:
    the states then reach the same minimum as a solve that starts with fresh columns."""
    ds = record()
    far = U_TRUE + np.array([0.3, 0.5])
    prob = problem(ds)
    prob.fun(U_TRUE)
    r1 = prob.fun(far)
    fresh = problem(ds, u=far)
    r2 = fresh.fun(far)
    c1, c2 = 0.5 * r1 @ r1, 0.5 * r2 @ r2
    assert c1 == pytest.approx(c2, rel=1e-6)
    # the states within the solve's tolerance of each other (8e-4 relative measured)
    assert np.allclose(prob.segments[0].z, fresh.segments[0].z, rtol=5e-3, atol=1e-12)


def test_the_force_rests_at_n0():
    """A decayed run with the force among the signals: its rest value is N0 (the residual
    after the simulated samples is the record's own deviation from N0, here 0)."""
    heavy = BASE.replace(damping1_Ns_per_m=2e6, damping2_Ns_per_m=2e6)
    u = np.array([math.log(heavy.stiffness1_N_per_m), math.log(2e6)])
    z = np.array([1e-8, 0.0, 0.0, 0.0])
    out = segment_response(heavy, z, "constant", 3000, TS, ("x1", "x2", "force"))
    ds = Dataset(np.arange(3000) * TS, out, BASE.speed_mps, noise={"x1": SIGMA, "x2": SIGMA, "force": 1e-3})
    prob = P.Problem([ds], heavy, FREE, [{"x1": SIGMA, "x2": SIGMA, "force": 1e-3}], [True])
    prob.pasts, prob.starts, prob.cover_from_s = [HeldPast(z)], [0], 0.3
    prob.zscale = [np.array([1e-8, 5e-6, 1e-8, 5e-6])]
    prob.set_stage("whole", 1e-4, u)
    live = np.zeros(3000, dtype=bool)
    for q, s in (("x1", SIGMA), ("x2", SIGMA), ("force", 1e-3)):
        rest = heavy.static_force_N if q == "force" else 0.0
        live |= np.abs(out[q] - rest) > 0.02 * s
    last = int(np.flatnonzero(live)[-1])
    assert prob.segments[0].n_sim == last + 1 + 1250 < 3000
    r = prob.fun(u)
    assert np.max(np.abs(r)) < 1e-4


def test_cover_remainders_at_their_edges():
    """The last run joins the one before where it is shorter than half a run (length // 2):
    exactly half is kept; with odd runs (401 samples) 200 is half; one cut longer than the
    record is the whole record."""
    cases = [
        (1000, 400, [(0, 400), (400, 400), (800, 200)]),       # 200 = 400 // 2: kept
        (1002, 401, [(0, 401), (401, 401), (802, 200)]),       # 200 = 401 // 2: kept
        (1000, 700, [(0, 1000)]),                               # 300 < 350: joins (two cuts)
        (1000, 2500, [(0, 1000)]),                              # one cut
    ]
    for n, length, want in cases:
        prob = problem(record(n=n), fixed=True, layout=("cover", length * TS))
        assert [(s.a, s.n) for s in prob.segments] == want, (n, length)


def test_runs_over_a_horizon_at_their_edges():
    """Runs of 401 over 1002 samples: the remainder 200 = 401 // 2 is kept; runs of at least
    16 samples however short the run asked."""
    prob = problem(record(n=1100), fixed=True, layout=(401 * TS, 1002 * TS))
    assert [(s.a, s.n) for s in prob.segments] == [(0, 401), (401, 401), (802, 200)]
    prob.set_stage((0.001, 0.02), 1e-4, U_TRUE)
    assert [(s.a, s.n) for s in prob.segments][:2] == [(0, 16), (16, 16)]
    prob.set_stage(("cover", 0.001), 1e-4, U_TRUE)
    assert [(s.a, s.n) for s in prob.segments][:2] == [(0, 16), (16, 16)]


def test_a_later_first_sample():
    """Runs start at the record's first usable sample (one delay in, where its own past is the
    history): "whole" is one run from there; "cover" cuts from there and finds the quiet tail."""
    ds = record(n=1000)
    prob = problem(ds, fixed=True, start=100)
    assert [(s.a, s.n) for s in prob.segments] == [(100, 900)]
    assert prob.pasts[0].asked == [100]
    prob.set_stage(("cover", 0.15), 1e-4, U_TRUE)
    assert [(s.a, s.n) for s in prob.segments] == [(100, 375), (475, 525)]
    heavy = BASE.replace(damping1_Ns_per_m=2e6, damping2_Ns_per_m=2e6)
    u = np.array([math.log(heavy.stiffness1_N_per_m), math.log(2e6)])
    z = np.array([1e-8, 0.0, 0.0, 0.0])
    d = record(n=3100, params=heavy, z=z, noise=SIGMA)
    prob = problem(d, guess=z, fixed=True, u=u, layout=("cover", 0.2), base=heavy, start=100)
    full = segment_response(heavy, z, "constant", 3000, TS, ("x1", "x2"))
    live = (np.abs(full["x1"]) > 0.02 * SIGMA) | (np.abs(full["x2"]) > 0.02 * SIGMA)
    end = 100 + int(np.flatnonzero(live)[-1]) + 1 + 1250
    assert [(s.a, s.n, s.rest) for s in prob.segments][-1] == (end, 3100 - end, True)


def test_a_record_at_rest():
    """A run from rest: nothing is live, it is simulated for the 0.5 s tail only (1 + 1250)."""
    z = np.zeros(4)
    prob = problem(record(n=2000, z=z), guess=z, fixed=True)
    assert prob.segments[0].n_sim == 1251
    assert np.max(np.abs(prob.fun(U_TRUE))) == 0.0


def test_a_callable_past_is_memoised():
    ds = record()
    prob = problem(ds, callable_past=True, fixed=True)
    assert isinstance(prob.segments[0].past, P._MemoPast)
    assert np.max(np.abs(prob.fun(U_TRUE))) < 1e-6


def test_the_model_s_step_is_the_stage_s():
    """A stage's step is the model's: at 2e-4 s the residual is the data against a run at that
    step (segment_response written with it), not at the default 1e-4 s."""
    ds = record()
    prob = problem(ds, fixed=True, step=2e-4)
    r = prob.fun(U_TRUE)
    coarse = segment_response(TRUTH, Z0, "constant", 500, TS, ("x1", "x2"), max_step_s=2e-4)
    want = np.concatenate([(ds.signals[q] - coarse[q]) / SIGMA for q in ("x1", "x2")])
    assert np.max(np.abs(want)) > 1e-3
    assert np.allclose(r, want, rtol=1e-6, atol=1e-6)


def test_jacobian_over_several_runs_and_after_a_penalty():
    """Three runs of 0.06 s: each run's block of the Jacobian in its rows (against the central
    differences of the reduced residual); a penalised evaluation before it changes nothing."""
    ds = record()
    prob = problem(ds, layout=(0.06, 0.2))
    assert [(g.a, g.n) for g in prob.segments] == [(0, 150), (150, 150), (300, 150)]   # 50 < 75: dropped
    bad = np.array([100.0, U_TRUE[1]])
    assert np.all(prob.fun(bad) == 1e3)
    j = prob.jac(U_TRUE)
    fd = central_columns(prob, U_TRUE)
    for k in range(2):
        for rows in (slice(0, 150), slice(150, 300), slice(300, 450), slice(450, 600), slice(600, 750),
                     slice(750, 900)):
            assert np.linalg.norm(j[rows, k] - fd[rows, k]) < 1e-3 * np.linalg.norm(fd[rows, k]), k


def test_quiet_tail_with_the_force():
    """The quiet tail's test with the force among the signals: the force rests at N0, its
    deviation from N0 decides (as the displacements' from 0)."""
    heavy = BASE.replace(damping1_Ns_per_m=2e6, damping2_Ns_per_m=2e6)
    u = np.array([math.log(heavy.stiffness1_N_per_m), math.log(2e6)])
    z = np.array([1e-8, 0.0, 0.0, 0.0])
    qs = ("x1", "x2", "force")
    out = segment_response(heavy, z, "constant", 3000, TS, qs)
    rng = np.random.default_rng(4)
    noise = {"x1": SIGMA, "x2": SIGMA, "force": 1e-3}
    sig = {q: out[q] + noise[q] * rng.normal(size=3000) for q in qs}
    ds = Dataset(np.arange(3000) * TS, sig, BASE.speed_mps, noise=noise)
    prob = P.Problem([ds], heavy, FREE, [dict(noise)], [True])
    prob.pasts, prob.starts, prob.cover_from_s = [HeldPast(z)], [0], 0.3
    prob.zscale = [np.array([1e-8, 5e-6, 1e-8, 5e-6])]
    prob.set_stage(("cover", 0.2), 1e-4, u)
    live = np.zeros(3000, dtype=bool)
    for q in qs:
        live |= np.abs(out[q] - (heavy.static_force_N if q == "force" else 0.0)) > 0.02 * noise[q]
    end = int(np.flatnonzero(live)[-1]) + 1 + 1250
    assert [(g.a, g.rest) for g in prob.segments][-1] == (end, True)
