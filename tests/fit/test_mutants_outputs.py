"""The twin's response at a record's samples (nip_twin/fit/outputs.py) against the integrator
run directly and against finite differences: the tests behind its mutation score
(docs/RELIABILITY.md "Mutation testing").

``segment_response`` at a 2.5 kHz record (sample period 0.4 ms, steps of 0.1 ms: four per
sample) is compared with a NipIntegrator run of its own at the same step recording every
step, read at every fourth (the state and force to 1e-12: the same arithmetic), and its
accelerations with central differences of that run's velocity over one step (error
ω²dt²/6 ≈ 7e-4 of the amplitude at ~100 Hz, 4.3e-4 measured; asserted at 3e-3), so the equations of motion
(11)-(12) of docs/model.md and their signs are checked without writing them again. A record
of 60 samples (24 ms) from a displaced state; no fixture (each test runs ~0.05 s of model).
"""
import numpy as np
import pytest

from nip_twin.fit import outputs as O
from nip_twin.integrator import NipIntegrator
from nip_twin.params import NipParameters

TS = 4e-4
N = 60
Z0 = (3e-6, 0.0, -2e-6, 1e-4)
ALL = ("x1", "x2", "y", "v1", "v2", "a1", "a2", "force")


def reference(params, n=N, dt=1e-4, every=4):
    integ = NipIntegrator(params, dt, initial=Z0, past="constant", record_every=1)
    first = integ.current_sample()
    run = integ.advance_steps((n - 1) * every + 1)           # one step more, for the last difference
    fine = {f: np.concatenate([getattr(first, f), getattr(run, f)]) for f in ("x1", "v1", "x2", "v2", "force")}
    return fine


def test_rest_value():
    p = NipParameters.default()
    assert O.rest_value("force", p) == p.static_force_N
    assert all(O.rest_value(q, p) == 0.0 for q in ("x1", "x2", "y", "v1", "v2", "a1", "a2"))


def test_response_against_the_integrator():
    p = NipParameters.default()
    out = O.segment_response(p, Z0, "constant", N, TS, ALL)
    assert list(out) == list(ALL)
    fine = reference(p)
    for q in ("x1", "x2", "v1", "v2", "force"):
        assert out[q].shape == (N,)
        assert np.allclose(out[q], fine[q][:4 * N:4], rtol=1e-12, atol=1e-12 * np.max(np.abs(fine[q])))
    assert np.allclose(out["y"], fine["x1"][:4 * N:4] - fine["x2"][:4 * N:4], rtol=1e-12, atol=1e-18)
    assert out["x1"][0] == Z0[0] and out["v2"][0] == Z0[3]
    assert out["force"][0] > p.static_force_N                # the nip squeezed at the start
    for i in ("1", "2"):
        v = fine["v" + i]
        dv = (v[5::4][:N - 1] - v[3::4][:N - 1]) / 2e-4      # central difference at samples 1 .. N−1
        a = out["a" + i][1:]
        assert np.max(np.abs(a - dv)) < 3e-3 * np.max(np.abs(a))


def test_only_what_is_asked_and_a_coarser_step():
    """Two quantities asked, two returned; max_step_s 2e-4 gives two steps a sample, checked
    against a reference run at that step (the difference's error 4× the finer one's: 1e-2)."""
    p = NipParameters.default().replace(mass2_kg=3000.0, damping1_Ns_per_m=2e4)
    out = O.segment_response(p, Z0, "constant", 30, TS, ("a2", "y"), max_step_s=2e-4)
    assert list(out) == ["a2", "y"]
    fine = reference(p, n=30, dt=2e-4, every=2)
    assert np.allclose(out["y"], (fine["x1"] - fine["x2"])[:60:2], rtol=1e-12, atol=1e-18)
    dv = (fine["v2"][3::2][:29] - fine["v2"][1::2][:29]) / 4e-4
    assert np.max(np.abs(out["a2"][1:] - dv)) < 1e-2 * np.max(np.abs(out["a2"]))


def test_a_past_callable():
    """A past given as a callable is the DDE's history: a past equal to the constant state
    gives the constant past's response."""
    p = NipParameters.default()
    const = O.segment_response(p, Z0, "constant", 20, TS, ("x1", "force"))
    held = O.segment_response(p, Z0, lambda theta: (Z0[0] - Z0[2], Z0[1] - Z0[3]), 20, TS, ("x1", "force"))
    assert np.allclose(held["x1"], const["x1"], rtol=1e-9, atol=1e-18)
    assert np.allclose(held["force"], const["force"], rtol=1e-9)


def test_quantities_per_candidate():
    """_quantities on two candidates at once: each row is that candidate's own response."""
    ps = [NipParameters.default(), NipParameters.default().replace(mass1_kg=5000.0, stiffness2_N_per_m=2e8,
                                                                   damping2_Ns_per_m=2e4)]
    singles = [O.segment_response(p, Z0, "constant", N, TS, ALL) for p in ps]

    class Stack:
        pass

    s = Stack()
    for f in ("x1", "v1", "x2", "v2", "force"):
        setattr(s, f, np.vstack([np.concatenate([r[f], [np.nan]]) for r in singles]))   # one sample more
    out = O._quantities(s, ps, ALL, N)
    for q in ALL:
        assert out[q].shape == (2, N)
        for k in range(2):
            assert np.allclose(out[q][k], singles[k][q], rtol=1e-13, atol=0), q


def test_a_past_that_is_not_the_held_state():
    """A past at rest (y = y' = 0 before the start) against NipIntegrator given the same past:
    the same response, and not the held state's (the delayed term differs for one delay)."""
    p = NipParameters.default()

    def rest(theta):
        return 0.0 * theta, 0.0 * theta

    out = O.segment_response(p, Z0, rest, 20, TS, ("x1", "force"))
    integ = NipIntegrator(p, 1e-4, initial=Z0, past=rest, record_every=4)
    first = integ.current_sample()
    run = integ.advance_steps(19 * 4)
    assert np.allclose(out["x1"], np.concatenate([first.x1, run.x1]), rtol=1e-12, atol=1e-20)
    assert np.allclose(out["force"], np.concatenate([first.force, run.force]), rtol=1e-12)
    held = O.segment_response(p, Z0, "constant", 20, TS, ("force",))
    assert np.max(np.abs(held["force"] - out["force"])) > 1e-3 * np.max(np.abs(out["force"] - p.static_force_N))
