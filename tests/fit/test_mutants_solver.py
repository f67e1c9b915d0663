"""The fit's driver (nip_twin/fit/solver.py) on the smallest problem that runs every stage:
the tests behind its mutation score (docs/RELIABILITY.md "Mutation testing").

A record of 0.3 s (750 samples at 2.5 kHz, x1 and x2, the initial state given) is the twin's
own response at k1 = 3.5e8 N/m from a chosen state, noise-free with a declared noise of
1 nm; one free parameter (k1) from a start 5 % off. The fit runs its three stages (first
stage runs of 0.1 s over 0.2 s, the whole record on the coarse step, the fine step) and must
land on the truth (the model is exact at the fine step: to 1e-6 in ln k1), its state on the
chosen one, with a determined verdict, a cost ~0 and a decrement ~0. The refusals, the
free list's checks, the contact-loss mask and |y|/δ0 are checked against the docstrings'
rules, the "unexplained" path on the same record with noise twice the declared level.
No fixture (each fit ~1 s; the file a few seconds).
"""
import inspect
import math
import time

import numpy as np
import pytest

from nip_twin.fit import solver as S
from nip_twin.fit.dataset import Dataset, FitError
from nip_twin.fit.outputs import segment_response
from nip_twin.params import NipParameters

TS = 4e-4
BASE = NipParameters.default()
K1 = 3.5e8
TRUTH = BASE.replace(stiffness1_N_per_m=K1)
Z0 = (2e-6, 0.0, -1e-6, 1e-4)
SIGMA = 1e-9
FAST = dict(segment_s=0.1, shooting_horizon_s=0.2, max_nfev=8, start={"stiffness1_N_per_m": 1.05 * K1})


def record(n=750, noise=0.0, seed=0, params=TRUTH, **kw):
    out = segment_response(params, Z0, "constant", n, TS, ("x1", "x2"))
    rng = np.random.default_rng(seed)
    sig = {q: out[q] + noise * rng.normal(size=n) for q in ("x1", "x2")}
    kw.setdefault("initial", Z0)
    return Dataset(np.arange(n) * TS, sig, BASE.speed_mps, noise={q: SIGMA for q in sig}, name="rec", **kw)


def test_constants():
    assert (S.EXPLAINED_RATIO, S.STOPPED_SHORT, S.REFLOOR, S.CONTACT_LOSS_STEP_FACTOR) == (1.05, 0.5, 0.05, 4)
    assert (S.LARGE_AMPLITUDE, S.NO_SCALE) == (0.3, 0.02)


def test_a_fit_lands_on_the_truth():
    r = S.fit([record()], BASE, ["stiffness1_N_per_m"], **FAST)
    assert r.free == ("stiffness1_N_per_m",)
    assert r.u[0] == pytest.approx(math.log(K1), abs=1e-6)
    assert r.values["stiffness1_N_per_m"] == pytest.approx(K1, rel=1e-6)
    assert r.params.stiffness1_N_per_m == pytest.approx(K1, rel=1e-6)
    assert r.params.nominal_penetration_m == pytest.approx(TRUTH.penetration_m, rel=1e-6)   # consistent()
    assert np.allclose(r.initial_states[0], Z0, rtol=0, atol=1e-4 * np.array([2e-6, 1e-3, 2e-6, 1e-3]))
    assert r.start_u[0] == pytest.approx(math.log(1.05 * K1), rel=1e-14)
    assert r.start_samples == [0]
    assert r.verdicts["stiffness1_N_per_m"].status == "determined"
    assert r.cost < 1e-3 and r.decrement < 1e-3
    assert r.n_residuals == 1500
    assert r.residual_rms[0]["x1"] < 0.05 * SIGMA and r.noise == [{"x1": SIGMA, "x2": SIGMA}]
    assert r.unexplained == [] and r.warnings == [] and r.combinations == []
    # the stages: the starts, the first stage's runs, the whole record, the fine step
    assert [s["segments"] for s in r.stages] == ["starts", "0.1 s over 0.2 s", "1 s over the whole record", "refine"]
    assert [s.get("step_s") for s in r.stages[1:]] == [4e-4, 4e-4, 1e-4]
    assert r.nfev >= 3 and r.njev >= 2
    assert r.equation_error.notes == ["start given"]
    assert r.modal_start["chosen"] == "given" and list(r.modal_start["starts"]) == ["given"]
    assert r.modal_start["modes"] == [] and math.isnan(r.modal_start["cost"])
    # the covariance: the parameter's variance 1/|J|² of the whitened Jacobian (> 0, tiny)
    assert 0 < r.covariance[0, 0] < 1e-8
    assert r.singular_values[0] == pytest.approx(1 / math.sqrt(r.covariance[0, 0]), rel=1e-9)


def test_trf_and_one_run():
    """method "trf" (bounded) and final_segment_s None (one run per record): the same answer."""
    r = S.fit([record()], BASE, ["stiffness1_N_per_m"], method="trf", final_segment_s=None, **FAST)
    assert r.u[0] == pytest.approx(math.log(K1), abs=1e-6)
    assert r.stages[2]["segments"] == "whole"


def test_noise_above_the_declared_level_is_unexplained():
    """White noise of 2σ against a declared σ: the residual RMS ≈ 2σ > 1.05σ — no verdict."""
    r = S.fit([record(noise=2 * SIGMA)], BASE, ["stiffness1_N_per_m"], **FAST)
    assert {(n, q) for n, q, _, _ in r.unexplained} == {("rec", "x1"), ("rec", "x2")}
    for name, q, rms, s in r.unexplained:
        assert rms == pytest.approx(2 * SIGMA, rel=0.1) and s == SIGMA
    assert r.verdicts["stiffness1_N_per_m"].status == "no verdict"
    assert r.verdicts["stiffness1_N_per_m"].reason == "the fit does not explain the data"
    assert r.warnings[-1] == "the fit does not explain the data, so no parameter verdict is given: " + "; ".join(
        f"rec: {q} residual RMS {v:.3g} is {v / SIGMA:.3g}× its measured noise floor {SIGMA:.3g} (out-of-band)"
        for _, q, v, _ in r.unexplained)
    assert r.verdicts["stiffness1_N_per_m"].half_width == pytest.approx(
        1.959963984540054 * math.sqrt(r.covariance[0, 0]), rel=1e-12)
    # noise at the declared level: explained (RMS ≈ σ, within 1.05σ for 750 samples: ±2.6 %)
    r = S.fit([record(noise=SIGMA, seed=3)], BASE, ["stiffness1_N_per_m"], **FAST)
    assert r.unexplained == [] and r.verdicts["stiffness1_N_per_m"].status == "determined"
    assert r.residual_rms[0]["x1"] == pytest.approx(SIGMA, rel=0.08)


def test_refusals():
    d = record()
    with pytest.raises(FitError, match=r"^datasets must be a non-empty list of nip_twin\.fit\.Dataset$"):
        S.fit([], BASE, ["stiffness1_N_per_m"])
    with pytest.raises(FitError, match=r"^datasets must be a non-empty list"):
        S.fit([d, "x"], BASE, ["stiffness1_N_per_m"])
    with pytest.raises(FitError, match=r"^method = 'bfgs' must be 'lm' or 'trf'$"):
        S.fit([d], BASE, ["stiffness1_N_per_m"], method="bfgs")
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(FitError, match=r"^final_segment_s = .* must be > 0 s \(or None: one run per record\)$"):
            S.fit([d], BASE, ["stiffness1_N_per_m"], final_segment_s=bad)
    with pytest.raises(FitError, match=r"^undetermined = 'ignore' must be 'raise' or 'warn'$"):
        S.fit([d], BASE, ["stiffness1_N_per_m"], undetermined="ignore")


def test_check_free():
    d = record()
    with pytest.raises(FitError, match=r"^cannot free 'radius1_m', 'speed_mpm': fittable parameters are mass1_kg, "):
        S._check_free([d], BASE, ["radius1_m", "speed_mpm", "mass1_kg"], ["x1"])
    with pytest.raises(FitError, match=r"^cannot free 'mass1_kg=radius1_m'"):
        S._check_free([d], BASE, ["mass1_kg=radius1_m"], ["x1"])
    with pytest.raises(FitError, match=r"^free = \['mass1_kg', 'mass1_kg=mass2_kg'\] names a parameter twice$"):
        S._check_free([d], BASE, ["mass1_kg", "mass1_kg=mass2_kg"], ["x1"])
    with pytest.raises(FitError, match=r"^not determined by any record: 'elastic_modulus_Pa' has no effect with "
                                       r"contact_law='coefficient'"):
        S._check_free([d], BASE, ["elastic_modulus_Pa"], ["x1"])
    S._check_free([d], BASE, ["mass1_kg", "stiffness1_N_per_m"], ["x1", "x2"])       # not every scale member


SCALE_FREE = ["mass1_kg", "mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "damping1_Ns_per_m",
              "damping2_Ns_per_m", "contact_coefficient_N_per_m3"]


def test_the_mass_scale_needs_the_force_or_a_limit_cycle():
    """Every scale member free, no force: refused below |y|/δ0 = 0.02, accepted at it."""
    delta0 = BASE.penetration_m
    t = np.arange(100) * TS
    for ratio, refused in ((0.0199, True), (0.0201, False)):
        y = ratio * delta0 * np.sin(2 * np.pi * 50 * t) / np.abs(np.sin(2 * np.pi * 50 * t)).max()
        d = Dataset(t, {"y": y}, BASE.speed_mps)
        if refused:
            with pytest.raises(FitError, match=r"^not determined: the mass scale — without a force signal .* \(the "
                                               r"records reach \|y\|/δ0 = 0\.02, no limit cycle\); hold one of "
                                               r"mass1_kg, mass2_kg, stiffness1_N_per_m, stiffness2_N_per_m, "
                                               r"damping1_Ns_per_m, damping2_Ns_per_m, contact_coefficient_N_per_m3 "
                                               r"fixed \(leave it out of free\) or add the force signal$"):
                S._check_free([d], BASE, SCALE_FREE, ["y"])
        else:
            S._check_free([d], BASE, SCALE_FREE, ["y"])
    # with the force: no such refusal; one member held: none either
    d = Dataset(t, {"y": np.zeros(100), "force": np.full(100, BASE.static_force_N)}, BASE.speed_mps)
    S._check_free([d], BASE, SCALE_FREE, ["force", "y"])
    S._check_free([Dataset(t, {"y": np.zeros(100)}, BASE.speed_mps)], BASE, SCALE_FREE[1:], ["y"])


def test_max_y_over_delta0():
    t = np.arange(50) * TS
    d0 = BASE.penetration_m
    ops = [BASE]
    x = np.linspace(-1.0, 2.0, 50) * 1e-6
    for sig, want in (({"y": x}, 2e-6), ({"x1": x, "x2": -x}, 4e-6), ({"x1": x}, 1.5 * 2e-6), ({"x2": x}, 3 * 2e-6),
                      ({"force": x}, 0.0)):
        d = Dataset(t, sig, BASE.speed_mps)
        assert S._max_y_over_delta0([d], ops) == pytest.approx(want / d0, rel=1e-12)
    # the largest over the records, each at its own operating point
    a, b = Dataset(t, {"y": x}, BASE.speed_mps), Dataset(t, {"y": 3 * x}, BASE.speed_mps)
    other = BASE.replace(nominal_force_N=30e3)
    assert S._max_y_over_delta0([a, b], [BASE, other]) == pytest.approx(6e-6 / other.penetration_m, rel=1e-12)


def test_contact_lost():
    t = np.arange(20) * TS
    d0 = BASE.penetration_m
    force = np.full(20, 5e4)
    force[3] = 30.0                         # ≤ 3σ = 30 N: lost
    force[4] = 30.1
    y = np.zeros(20)
    y[7] = -d0 + 3e-9                       # ≤ −δ0 + 3σ_y: lost
    y[8] = -d0 + 3.1e-9
    d = Dataset(t, {"force": force, "y": y}, BASE.speed_mps)
    lost = S._contact_lost(d, BASE, {"force": 10.0, "y": 1e-9})
    assert np.flatnonzero(lost).tolist() == [3, 7]
    # from x1 and x2: σ_y = hypot(σ1, σ2)
    x1 = np.zeros(20)
    x2 = np.zeros(20)
    x2[5] = d0 - 3 * 5e-9 + 1e-15           # y = −δ0 + 3·5e-9 − 1e-15
    x2[6] = d0 - 3 * 5e-9 - 1e-13
    d = Dataset(t, {"x1": x1, "x2": x2}, BASE.speed_mps)
    assert np.flatnonzero(S._contact_lost(d, BASE, {"x1": 3e-9, "x2": 4e-9})).tolist() == [5]
    d = Dataset(t, {"x1": x1}, BASE.speed_mps)
    assert not S._contact_lost(d, BASE, {"x1": 1e-9}).any()


def test_record_past_of_a_given_initial_state():
    d = record()
    past = S._RecordPast(d, BASE)
    assert past.reason == "its initial state is given (held over the past revolution)"
    assert past.first == 0 and past.assumed == []
    kind, z = past.at(100)
    assert kind == "constant" and np.array_equal(z, np.array(Z0))
    assert set(past.signals) == {"x1", "x2"}


def test_the_default_starts():
    """start None: the equation-error start (x1 and x2 recorded), the base, each then moved by
    the measured modes (over modal_window_s); the least first-stage cost wins (its cost the
    least of the listed)."""
    # 0.48 s: long enough for the equation-error start (one delay, 0.1 s edges, 64 samples)
    from nip_twin.fit import coordinates
    from nip_twin.fit.equation_error import start_vector
    from nip_twin.fit.start import modal_start
    d = record(n=1200)
    r = S.fit([d], BASE, ["stiffness1_N_per_m"], segment_s=0.1, shooting_horizon_s=0.2, max_nfev=8, modal_window_s=0.3)
    starts = r.modal_start["starts"]
    assert list(starts) == ["equation error", "base", "equation error, then modes", "base, then modes"]
    assert "stiffness1_N_per_m" in r.equation_error.values
    assert starts[r.modal_start["chosen"]] == min(starts.values())
    # the base (the defaults' k1, far from 3.5e8) costs far more than the chosen start
    assert starts["base"] > 10 * starts[r.modal_start["chosen"]]
    # the modal start with the window given (start.modal_start from the equation-error start)
    u_ee = start_vector(BASE, ["stiffness1_N_per_m"], r.equation_error)
    _, want = modal_start([d], coordinates.apply(BASE, ["stiffness1_N_per_m"], u_ee), ["stiffness1_N_per_m"],
                          window_s=0.3)
    assert r.modal_start["modes"] == want["modes"] and r.modal_start["cost"] == want["cost"]
    assert r.u[0] == pytest.approx(math.log(K1), abs=1e-6)
    assert r.equation_error.notes != ["start given"]


def test_a_record_s_own_past():
    """No initial state: the runs start one delay in, from the record's own past (no warning)."""
    r = S.fit([record(initial=None)], BASE, ["stiffness1_N_per_m"], **FAST)
    assert r.start_samples[0] >= BASE.delay_s / TS
    assert r.warnings == []
    assert r.u[0] == pytest.approx(math.log(K1), abs=1e-5)


LOUD = 1e-6        # a declared noise of 1 µm: the 0.3 s record fixes c_e only weakly, the nip damping not


def loud_record():
    d = record()
    return Dataset(d.t_s, d.signals, d.speed_mps, noise={"x1": LOUD, "x2": LOUD}, initial=Z0, name="rec")


def test_undetermined_raise_and_warn():
    free = ["relaxation_fraction", "nip_damping_Ns_per_m"]
    start = {"relaxation_fraction": BASE.relaxation_fraction, "nip_damping_Ns_per_m": BASE.nip_damping_Ns_per_m}
    kw = dict(segment_s=0.1, shooting_horizon_s=0.2, max_nfev=4, start=start)
    with pytest.raises(FitError) as exc:
        S.fit([loud_record()], TRUTH, free, **kw)
    msg = str(exc.value)
    assert msg.startswith("not determined by the records: 'nip_damping_Ns_per_m' (95 % half-width ")
    assert msg.endswith(" — leave these out of free, or add signals / records")
    r = exc.value.result
    assert r.verdicts["nip_damping_Ns_per_m"].status == "not determined"
    assert r.verdicts["relaxation_fraction"].status == "weakly determined"
    w = S.fit([loud_record()], TRUTH, free, undetermined="warn", **kw)
    assert w.warnings[0].startswith("'relaxation_fraction' is only weakly determined (95 % half-width ")
    assert w.warnings[1] == msg[: -len(" — leave these out of free, or add signals / records")]
    assert len(w.warnings) == 2
    h = w.verdicts["relaxation_fraction"].half_width
    assert 0.1 < h <= 1.0 and w.warnings[0].startswith(f"'relaxation_fraction' is only weakly determined (95 % "
                                                        f"half-width {h:.2g} in ln): ")


def test_the_stage_log_and_the_counts():
    """Each stage's log: its evaluations add up to the result's nfev, its cost is ½|r|² of
    its own runs, its runs' simulated lengths are listed; the result's residual RMS is the
    whitened residual's RMS times σ, per signal."""
    r = S.fit([record(noise=SIGMA, seed=5)], BASE, ["stiffness1_N_per_m"], **FAST)
    stages = r.stages[1:]
    assert sum(s["nfev"] for s in stages) == r.nfev
    assert all(isinstance(s["status"], int) and s["time_s"] >= 0 for s in stages)
    assert stages[-1]["cost"] == pytest.approx(r.cost, rel=1e-6)
    assert stages[0]["simulated_samples"] == [250, 250] and stages[1]["simulated_samples"] == [750]
    assert r.time_s >= sum(s["time_s"] for s in r.stages)
    assert r.cost == pytest.approx(0.5 * r.n_residuals * np.mean([(v / SIGMA) ** 2 for v in r.residual_rms[0].values()]),
                                   rel=1e-9)


def test_contact_open_before_a_run():
    """A record whose force reads 0 at its first sample (the contact open, within 3σ of 0):
    the last stage's step is a quarter of max_step_s, and since a run starts there from the
    record's past, no parameter is called determined (and the misfit leaves it unexplained)."""
    out = segment_response(TRUTH, Z0, "constant", 750, TS, ("x1", "x2", "force"))
    force = out["force"].copy()
    force[0] = 0.0
    d = Dataset(np.arange(750) * TS, {"x1": out["x1"], "x2": out["x2"], "force": force}, BASE.speed_mps,
                noise={"x1": SIGMA, "x2": SIGMA, "force": 1.0}, initial=Z0, name="open")
    r = S.fit([d], BASE, ["stiffness1_N_per_m"], **FAST)
    assert r.stages[-1]["step_s"] == pytest.approx(1e-4 / 4, rel=1e-12)
    assert ("the contact opens in open within a delay before a run of the fit starts from the record's own past: "
            "the intervals are not trusted there, so no parameter is called determined") in r.warnings
    assert r.verdicts["stiffness1_N_per_m"].status == "no verdict"


# ---------------------------------------------------------------- session 7: the survivors of session 6's run
def noisy_record(sigma, noise, seed, n=750, z=Z0, quantities=("x1", "x2"), declared=None, **kw):
    """The twin's response at TRUTH from z (held past), white noise of ``noise[q]`` added,
    the level ``declared`` (default: sigma for every signal) given to the fit."""
    out = segment_response(TRUTH, z, "constant", n, TS, quantities)
    rng = np.random.default_rng(seed)
    sig = {q: out[q] + noise.get(q, 0.0) * rng.normal(size=n) for q in quantities}
    kw.setdefault("initial", z)
    return Dataset(np.arange(n) * TS, sig, BASE.speed_mps,
                   noise={q: sigma for q in quantities} if declared is None else declared, name="rec", **kw)


def test_the_result_s_fields():
    """The fields the fit copies into its result: the base, each record's operating point at
    the fitted values, the singular vector of one parameter (±1), the wall time (at most the
    call's, measured around it)."""
    t0 = time.perf_counter()
    r = S.fit([record()], BASE, ["stiffness1_N_per_m"], **FAST)
    wall = time.perf_counter() - t0
    assert r.base is BASE
    assert len(r.operating_points) == 1
    assert r.operating_points[0].stiffness1_N_per_m == pytest.approx(K1, rel=1e-6)
    assert r.operating_points[0].speed_mps == BASE.speed_mps
    assert r.singular_vectors.shape == (1, 1) and abs(r.singular_vectors[0, 0]) == pytest.approx(1.0, rel=1e-12)
    assert 0 < r.time_s <= wall


def test_a_fit_stopped_short(monkeypatch):
    """The last stage given one evaluation (trust-region reflective: it stays where the coarse
    stage left it): the coarse minimum lies a few standard errors from the fine one, so the
    Gauss–Newton decrement there is the cost still to go — the cost the converged fit of the
    same record reaches below it (the cost is quadratic there) — above STOPPED_SHORT: no
    parameter is called determined, the residuals still explain the data (3 nm of noise)."""
    d = noisy_record(3 * SIGMA, {"x1": 3 * SIGMA, "x2": 3 * SIGMA}, 3)
    done = S.fit([d], BASE, ["stiffness1_N_per_m"], method="trf", **FAST)
    assert done.decrement < 1e-3 and done.verdicts["stiffness1_N_per_m"].status == "determined"
    monkeypatch.setattr(S, "_FINE_NFEV", 1)
    r = S.fit([d], BASE, ["stiffness1_N_per_m"], method="trf", **FAST)
    assert r.stages[-1]["nfev"] == 1
    dec = r.decrement
    assert dec > 5 * S.STOPPED_SHORT
    assert dec == pytest.approx(r.cost - done.cost, rel=0.05)
    assert r.unexplained == []
    assert r.warnings == [f"the fit did not converge (its Gauss–Newton step would still lower the cost by {dec:.3g}, "
                          f"a step of {math.sqrt(2 * dec):.3g} standard errors), so no parameter is called determined"]
    v = r.verdicts["stiffness1_N_per_m"]
    assert (v.status, v.reason) == ("no verdict", "the fit did not converge")
    assert v.half_width == pytest.approx(1.959963984540054 * math.sqrt(r.covariance[0, 0]), rel=1e-12)


class _Calls:
    """scipy's least_squares, recording each call's options (scipy's defaults filled in)."""

    def __init__(self, real):
        self.real, self.calls, self.inside = real, [], False
        self.defaults = {k: p.default for k, p in inspect.signature(real).parameters.items()
                         if p.default is not inspect.Parameter.empty}

    def __call__(self, fun, x0, **kw):
        opts = dict(self.defaults, **kw)
        if opts["x_scale"] is None:          # scipy >= 1.16: 'jac' for lm, 1 for trf
            opts["x_scale"] = "jac" if opts["method"] == "lm" else 1.0
        self.calls.append(opts)
        self.inside = True
        try:
            sol = self.real(fun, x0, **kw)
        finally:
            self.inside = False
        opts["sol_njev"] = sol.njev
        return sol


def test_the_stages_solver_calls(monkeypatch):
    """Each stage is one least_squares run (module docstring, docs/calibration.md section 2):
    Levenberg–Marquardt, or trust-region reflective with the parameters' ranges as bounds,
    x_scale "jac", max_nfev per stage and 10 on the fine step, a tolerance of 1e-5 before
    the last stage and 1e-8 on it (xtol 1e-10 throughout); the first two stages with the
    problem's Jacobian, the fine step with the coarse one held (a chord method: the same
    matrix at any u), and one more Jacobian at the minimum for the covariance (section 2).
    njev counts scipy's Jacobian evaluations of the first two stages and the two the solver
    computes itself."""
    from scipy import optimize

    from nip_twin.fit import coordinates
    from nip_twin.fit.problem import Problem
    real_jac, outside = Problem.jac, []

    def counted(self, u):
        outside.append(not spy.inside)
        if not spy.inside:
            at.append((np.array(u, dtype=float), self.max_step))
        return real_jac(self, u)

    monkeypatch.setattr(Problem, "jac", counted)
    for method in ("lm", "trf"):
        spy = _Calls(optimize.least_squares)
        monkeypatch.setattr(optimize, "least_squares", spy)
        outside.clear()
        at = []
        r = S.fit([record()], BASE, ["stiffness1_N_per_m"], method=method, **FAST)
        monkeypatch.setattr(optimize, "least_squares", spy.real)
        assert sum(outside) == 2
        assert r.njev == spy.calls[0]["sol_njev"] + spy.calls[1]["sol_njev"] + 2
        # the chord's on the coarse step where the fine stage starts, the covariance's on the
        # fine step at the minimum
        steps = inspect.signature(S.fit).parameters        # FAST leaves both steps at their defaults
        assert at[0][1] == steps["coarse_step_s"].default and at[1][1] == steps["max_step_s"].default
        assert np.array_equal(at[1][0], r.u) and not np.array_equal(at[0][0], r.u)
        assert [c["method"] for c in spy.calls] == [method] * 3
        assert all(c["x_scale"] == "jac" for c in spy.calls)
        assert [c["max_nfev"] for c in spy.calls] == [8, 8, 10]
        assert [c["ftol"] for c in spy.calls] == [1e-5, 1e-5, 1e-8]
        assert [c["xtol"] for c in spy.calls] == [1e-10] * 3
        assert all(s["nfev"] <= b for s, b in zip(r.stages[1:], (8, 8, 10)))
        first, fine = spy.calls[0]["jac"], spy.calls[2]["jac"]
        assert callable(first) and getattr(first, "__name__", "") == "counted"
        assert fine(r.u) is fine(r.u + 1.0)
        lo, hi = coordinates.bounds("stiffness1_N_per_m", math.log(1.05 * K1))
        for c in spy.calls:
            want = ([lo], [hi]) if method == "trf" else (-np.inf, np.inf)
            assert np.array_equal(np.asarray(c["bounds"], dtype=float), np.asarray(want, dtype=float))


def test_the_default_arguments(monkeypatch):
    """fit()'s defaults (docs/calibration.md section 2: 1 s segments over the first 2 s, runs
    of 1 s, the coarse step 0.4 ms, the fine 1e-4 s, 40 evaluations a stage, the modes of the
    first second) and the default free list: default_free of the signals, with the mass
    scale from |y|/δ0 = LARGE_AMPLITUDE on (at exactly 0.3 included)."""
    from nip_twin.fit import identifiability
    from nip_twin.integrator import DEFAULT_DT_S
    seen = []
    monkeypatch.setattr(S, "_fit", lambda *a: seen.append(a))
    S.fit([record()], BASE)
    (datasets, base, free, signals, ops, noise, _, *rest), = seen
    assert rest == [1.0, 2.0, DEFAULT_DT_S, 4e-4, "raise", 1.0, 40, "lm", None, 1.0]
    assert signals == ["x1", "x2"] and noise == [{"x1": SIGMA, "x2": SIGMA}]
    assert free == identifiability.default_free(["x1", "x2"], "coefficient", False)
    t = np.arange(100) * TS
    d0 = BASE.penetration_m
    for ratio, large in ((S.LARGE_AMPLITUDE, True), (np.nextafter(S.LARGE_AMPLITUDE, 0.0), False)):
        y = np.zeros(100)
        y[10] = ratio * d0
        assert float(y[10]) / d0 == ratio             # exactly at (or just below) the edge
        seen.clear()
        S.fit([Dataset(t, {"y": y}, BASE.speed_mps)], BASE)
        assert seen[0][2] == identifiability.default_free(["y"], "coefficient", large)
    assert identifiability.default_free(["y"], "coefficient", True) != \
        identifiability.default_free(["y"], "coefficient", False)
    # the scale refusal through fit() itself (its records reach the check)
    y = 0.01 * d0 * np.sin(2 * np.pi * 50 * t)
    with pytest.raises(FitError, match=r"^not determined: the mass scale"):
        S.fit([Dataset(t, {"y": y}, BASE.speed_mps)], BASE, SCALE_FREE)


def test_the_noise_floor_from_the_residual():
    """A force recorded without a noise level: its out-of-band floor holds the contact's
    harmonics (a vibration of ~50 µm), which the model makes; the residual's floor is the
    sensor's 0.5 N, lower by more than REFLOOR, so the force is whitened by it and the
    whole-record stages run again (the log says so). The new level is the floor of the
    residual data − model, the model run here from the result's state at its operating point."""
    from nip_twin.fit.dataset import out_of_band_std
    z = (0.0, 0.0, 0.0, 0.05)
    d = noisy_record(SIGMA, {"x1": SIGMA, "x2": SIGMA, "force": 0.5}, 1, z=z, quantities=("x1", "x2", "force"),
                     declared={"x1": SIGMA, "x2": SIGMA})
    recorded = d.noise_estimate("force")
    assert recorded > 3 * 0.5                           # the harmonics: 2.0 N against 0.5 N
    r = S.fit([d], BASE, ["stiffness1_N_per_m"], **FAST)
    assert [s["segments"] for s in r.stages] == ["starts", "0.1 s over 0.2 s", "1 s over the whole record", "refine",
                                                 "noise floors from the residual: rec force",
                                                 "1 s over the whole record", "refine"]
    assert r.stages[4] == {"segments": "noise floors from the residual: rec force", "time_s": 0.0}
    model = segment_response(r.operating_points[0], r.initial_states[0], "constant", 750, TS, ("force",))
    floor = out_of_band_std(d.signals["force"] - model["force"], 1 / TS)
    assert r.noise[0]["force"] == pytest.approx(floor, rel=1e-3)
    assert r.noise[0]["force"] == pytest.approx(0.5, rel=0.2) and r.noise[0]["force"] < 0.95 * recorded
    assert (r.noise[0]["x1"], r.noise[0]["x2"]) == (SIGMA, SIGMA)          # the levels given are kept
    assert r.unexplained == [] and r.verdicts["stiffness1_N_per_m"].status == "determined"
    assert r.residual_rms[0]["force"] == pytest.approx(0.5, rel=0.2)


def own_past_records(lost_at):
    """Noise-free records of x1, x2 and force without an initial state (the runs start from
    their own past, at the history's start sample); the force reads 0 at the sample of each
    record's lost_at (name -> sample), before any fitted sample (the history is built from
    the displacements, the force there is only the contact-open mask)."""
    n = 800
    out = segment_response(TRUTH, Z0, "constant", n, TS, ("x1", "x2", "force"))
    ds = []
    for name, k in lost_at.items():
        f = out["force"].copy()
        f[k] = 0.0
        ds.append(Dataset(np.arange(n) * TS, {"x1": out["x1"], "x2": out["x2"], "force": f}, BASE.speed_mps,
                          noise={"x1": SIGMA, "x2": SIGMA, "force": 1.0}, name=name))
    return ds, out


def test_contact_open_within_a_delay_before_a_run():
    """The contact-open check's window: a delay (ceil(τ/Ts) samples) before a run's first
    sample up to it. Record "one" opens at the window's first sample, "two" one sample before
    the run: both named, no parameter determined, the data explained (noise-free, exact
    model) and the covariance the Gauss–Newton one plus the pasts' part (history_noise.py:
    it widens it). One sample before the window: determined."""
    from nip_twin.history import history_from_record
    _, out = own_past_records({})
    t = np.arange(800) * TS
    a = history_from_record(t, BASE, refine_s=0.0, x1=out["x1"], x2=out["x2"]).start_index
    lo = a - math.ceil(BASE.delay_s / TS)
    assert lo > 1
    ds, _ = own_past_records({"one": lo, "two": a - 1})
    r = S.fit(ds, BASE, ["stiffness1_N_per_m"], **FAST)
    assert r.start_samples == [a, a]
    assert r.stages[-1]["step_s"] == pytest.approx(1e-4 / 4, rel=1e-12)
    assert r.unexplained == []
    assert r.warnings == ["the contact opens in one, two within a delay before a run of the fit starts from the "
                          "record's own past: the intervals are not trusted there, so no parameter is called determined"]
    v = r.verdicts["stiffness1_N_per_m"]
    assert (v.status, v.reason) == ("no verdict", "the contact opens before a run starts")
    assert v.half_width == pytest.approx(1.959963984540054 * math.sqrt(r.covariance[0, 0]), rel=1e-12)
    assert r.covariance[0, 0] > 1.003 / r.singular_values[0] ** 2          # measured: 1.007
    ds, _ = own_past_records({"one": lo - 1})
    r = S.fit(ds, BASE, ["stiffness1_N_per_m"], **FAST)
    assert r.warnings == [] and r.verdicts["stiffness1_N_per_m"].status == "determined"


def test_runs_over_a_longer_record(monkeypatch):
    """A record longer than twice the first stage's horizon after its first delay (375
    samples, 0.15 s, against 2 × 0.06 s) is cut into runs of final_segment_s (0.05 s: three
    runs of 125 samples), each from the record's own past; the first stage into 0.03 s runs
    over 0.06 s. The residual RMS per signal adds up every run: white noise of σ on x1 and
    2σ on x2 (declared σ) reads σ and 2σ (±15 %, 4 standard errors of an RMS of 375
    samples), x2 unexplained. (Two draws for the pasts' covariance, not checked here: they
    were three quarters of the time.)"""
    from nip_twin.fit import history_noise
    monkeypatch.setattr(history_noise, "DRAWS", 2)
    d = noisy_record(SIGMA, {"x1": SIGMA, "x2": 2 * SIGMA}, 7, n=564 + 375, initial=None)
    r = S.fit([d], BASE, ["stiffness1_N_per_m"], segment_s=0.03, shooting_horizon_s=0.06, final_segment_s=0.05,
              max_nfev=8, start={"stiffness1_N_per_m": 1.05 * K1})
    assert r.start_samples == [564]
    assert [s["segments"] for s in r.stages] == ["starts", "0.03 s over 0.06 s", "0.05 s over the whole record",
                                                 "refine"]
    assert r.stages[1]["simulated_samples"] == [75, 75]
    assert r.stages[2]["simulated_samples"] == r.stages[3]["simulated_samples"] == [125, 125, 125]
    assert r.residual_rms[0]["x1"] == pytest.approx(SIGMA, rel=0.15)
    assert r.residual_rms[0]["x2"] == pytest.approx(2 * SIGMA, rel=0.15)
    assert [(n, q) for n, q, _, _ in r.unexplained] == [("rec", "x2")]
    assert r.cost == pytest.approx(0.5 * 375 * sum((v / SIGMA) ** 2 for v in r.residual_rms[0].values()), rel=1e-9)
    assert r.u[0] == pytest.approx(math.log(K1), abs=1e-3)


def test_the_first_stage_cost_of_a_start():
    """The first stage's cost of a start is ½ χ² over its runs: started at the truth on the
    generator's step, from the generator's state, the residual is the noise (σ, declared σ),
    so ½ χ² ≈ ½ (1000 − 4 states) = 498 ± 4 × √498 (one run of 500 samples, 2 signals)."""
    d = noisy_record(SIGMA, {"x1": SIGMA, "x2": SIGMA}, 11)
    r = S.fit([d], BASE, ["stiffness1_N_per_m"], segment_s=0.2, shooting_horizon_s=0.2, max_nfev=2,
              coarse_step_s=1e-4, start={"stiffness1_N_per_m": K1})
    cost = r.modal_start["starts"]["given"]
    assert abs(cost - 498) < 4 * math.sqrt(498)


def test_record_past_at_a_later_sample(monkeypatch):
    """The record's own past at any sample is nip_twin.history's, unrefined (refine_s 0: the
    fit solves the state itself), built once per start sample; its state guess is the
    history's start state."""
    from nip_twin import history
    _, out = own_past_records({})
    t = np.arange(800) * TS
    sig = {"x1": out["x1"], "x2": out["x2"]}
    d = Dataset(t, sig, BASE.speed_mps, noise={"x1": SIGMA, "x2": SIGMA})
    calls = []
    real = S.history_from_record
    monkeypatch.setattr(S, "history_from_record", lambda *a, **k: calls.append(k) or real(*a, **k))
    past = S._RecordPast(d, BASE)
    h0 = history.history_from_record(t, BASE, refine_s=0.0, **sig)
    assert past.reason is None and past.first == h0.start_index
    assert past.assumed == list(h0.assumed)
    theta = -np.linspace(0.0, BASE.delay_s, 7)
    for a, h in ((past.first, h0),
                 (past.first + 100, history.history_from_record(t, BASE, start_s=float(t[past.first + 100]),
                                                                 refine_s=0.0, **sig))):
        fn, z = past.at(a)
        assert z.dtype == np.float64 and np.array_equal(z, np.asarray(h.initial, dtype=float))
        for got, want in zip(fn(theta), h.past(theta)):
            assert np.array_equal(np.asarray(got), np.asarray(want))
        assert past.at(a)[0] is fn                                          # built once
    assert len(calls) == 2 and all(k["refine_s"] == 0.0 for k in calls)
    assert "start_s" not in calls[0] and calls[1]["start_s"] == float(t[past.first + 100])


def test_record_past_that_the_record_cannot_give():
    """A record shorter than its first delay and without an initial state: the reason is
    nip_twin.history's refusal, the runs start at sample 0 from rest (a float state of 4
    zeros); an integer initial state comes back as floats."""
    from nip_twin.history import history_from_record
    d = record(n=300, initial=None)
    with pytest.raises(ValueError) as exc:
        history_from_record(d.t_s, BASE, refine_s=0.0, x1=d.signals["x1"], x2=d.signals["x2"])
    past = S._RecordPast(d, BASE)
    assert past.reason == str(exc.value) and past.first == 0 and past.assumed == []
    kind, z = past.at(0)
    assert kind == "constant" and z.dtype == np.float64 and np.array_equal(z, np.zeros(4))
    d = record(n=300, initial=(0, 0, 0, 0))
    kind, z = S._RecordPast(d, BASE).at(5)
    assert kind == "constant" and z.dtype == np.float64 and np.array_equal(z, np.zeros(4))


def test_a_fit_on_a_record_too_short_for_its_past():
    """The same short record fitted: started at sample 0 from a held state (the states
    solved), with the warning naming history's reason; the equation-error start gives no
    value on 0.12 s, so it is the base and the base's modal start is not listed twice."""
    from nip_twin.history import history_from_record
    d = record(n=300, initial=None)
    with pytest.raises(ValueError) as exc:
        history_from_record(d.t_s, BASE, refine_s=0.0, x1=d.signals["x1"], x2=d.signals["x2"])
    r = S.fit([d], BASE, ["stiffness1_N_per_m"], segment_s=0.06, shooting_horizon_s=0.12, max_nfev=8)
    assert r.start_samples == [0]
    assert (f"rec: its own past cannot be the model's history ({exc.value}): the fit assumes it starts from a state "
            "held over the past revolution") in r.warnings
    assert "stiffness1_N_per_m" not in r.equation_error.values
    assert list(r.modal_start["starts"]) == ["equation error", "base", "equation error, then modes"]


def test_check_free_edges():
    """The scale check's edges: |y|/δ0 exactly NO_SCALE is accepted; a member held at 0 is
    not part of the scale, one at 0.5 is; with contact_law 'viscoelastic' the modulus is a
    scale member and the coefficient not; several structural problems are listed with '; '."""
    t = np.arange(100) * TS
    d0 = BASE.penetration_m
    y = np.zeros(100)
    y[5] = S.NO_SCALE * d0
    assert float(y[5]) / d0 == S.NO_SCALE
    S._check_free([Dataset(t, {"y": y}, BASE.speed_mps)], BASE, SCALE_FREE, ["y"])
    small = [Dataset(t, {"y": 0.01 * d0 * np.sin(2 * np.pi * 50 * t)}, BASE.speed_mps)]
    refused = r"^not determined: the mass scale"
    no_c2 = BASE.replace(damping2_Ns_per_m=0.0)
    with pytest.raises(FitError, match=refused):
        S._check_free(small, no_c2, [n for n in SCALE_FREE if n != "damping2_Ns_per_m"], ["y"])
    weak_c1 = BASE.replace(damping1_Ns_per_m=0.5)
    S._check_free(small, weak_c1, [n for n in SCALE_FREE if n != "damping1_Ns_per_m"], ["y"])
    visco = BASE.replace(contact_law="viscoelastic")
    free_v = SCALE_FREE[:-1] + ["elastic_modulus_Pa"]
    with pytest.raises(FitError, match=refused + r".*hold one of mass1_kg, mass2_kg, stiffness1_N_per_m, "
                                       r"stiffness2_N_per_m, damping1_Ns_per_m, damping2_Ns_per_m, elastic_modulus_Pa "
                                       r"fixed"):
        S._check_free(small, visco, free_v, ["y"])
    with pytest.raises(FitError) as exc:
        S._check_free(small, BASE, ["elastic_modulus_Pa", "relaxation_time_s"], ["y"])
    assert str(exc.value) == ("not determined by any record: 'elastic_modulus_Pa' has no effect with "
                              "contact_law='coefficient' (the contact coefficient is given); "
                              "'relaxation_time_s' has no effect with contact_law='coefficient' (the contact "
                              "coefficient is given)")



def test_determined_combinations_where_a_parameter_is_not():
    """k1 and m1 from x1, x2: at a declared noise of 30 nm both are determined and the result
    lists no combination (though the Jacobian's leading direction mixes them); at 10 µm each
    is only weakly determined and the result lists the combinations identifiability finds
    from its singular values and vectors (one: 0.94 ln m1 − 0.33 ln k1)."""
    from nip_twin.fit.identifiability import determined_combinations
    free = ["stiffness1_N_per_m", "mass1_kg"]
    start = {"stiffness1_N_per_m": K1, "mass1_kg": BASE.mass1_kg}
    for level, weak in ((3e-8, False), (1e-5, True)):
        d = record()
        d = Dataset(d.t_s, d.signals, d.speed_mps, noise={"x1": level, "x2": level}, initial=Z0, name="rec")
        r = S.fit([d], BASE, free, undetermined="warn", segment_s=0.1, shooting_horizon_s=0.2, max_nfev=4,
                  start=start)
        combos = determined_combinations(r.singular_values, r.singular_vectors, free, r.u)
        assert len(combos) == (1 if weak else 2)
        if weak:
            assert {v.status for v in r.verdicts.values()} == {"weakly determined"}
            assert r.combinations == combos
            assert combos[0]["coefficients"]["mass1_kg"] == pytest.approx(0.94, abs=0.01)
        else:
            assert {v.status for v in r.verdicts.values()} == {"determined"}
            assert r.combinations == []


def test_the_mass_scale_left_open():
    """Every scale member free, no force, |y|/δ0 = 0.06 (above NO_SCALE) and 1 µm of declared
    noise: the scale is left open — the reason names the records' |y|/δ0 (max |x1 − x2|/δ0,
    computed here) — and the message lists every undetermined parameter with its half-width
    and reason, joined by '; '."""
    z = tuple(5 * np.array(Z0))
    out = segment_response(TRUTH, z, "constant", 750, TS, ("x1", "x2"))
    d = Dataset(np.arange(750) * TS, out, BASE.speed_mps, noise={"x1": 1e-6, "x2": 1e-6}, initial=z, name="rec")
    ratio = float(np.abs(out["x1"] - out["x2"]).max()) / BASE.penetration_m
    assert S.NO_SCALE < ratio < S.LARGE_AMPLITUDE
    w = S.fit([d], TRUTH, SCALE_FREE, undetermined="warn", segment_s=0.1, shooting_horizon_s=0.2, max_nfev=2,
              start={n: getattr(TRUTH, n) for n in SCALE_FREE})
    assert f"(a limit cycle; the records reach |y|/δ0 = {ratio:.2g});" in w.verdicts["mass1_kg"].reason
    bad = {n: v for n, v in w.verdicts.items() if v.status == "not determined"}
    assert len(bad) >= 2
    assert ("not determined by the records: " + "; ".join(
        f"'{n}' (95 % half-width {v.half_width:.2g} in ln): {v.reason}" for n, v in bad.items())) in w.warnings
