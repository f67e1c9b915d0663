"""The integrator's code paths agree with each other.

* ``simulate_ensemble`` back ends: "numpy" (vectorised over members, Python loop over steps),
  "numba" (compiled loop over members and steps) and "numba-parallel" (members over cores).
  Stated tolerance: numba vs numpy within 1e-12 of the kick in displacement and 1e-12
  relative in force (the same operations in the same order; measured identical to the bit on
  the development machine, the margin is for compilers that reorder floating point);
  "numba-parallel" equals "numba" exactly (the same compiled member loop).
* the pure-Python run of the numba kernels (``NUMBA_DISABLE_JIT=1``) against the compiled run.
* the streaming kernel computes δ, a and N of each recorded sample itself; they equal the
  values :meth:`NipIntegrator.current_sample` computes from the state and the history (N to
  1e-12 relative: the delayed arc length is rounded differently).
* recording every n-th step is on the absolute step grid however the run is cut into calls.
"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from nip_twin._jit import HAVE_NUMBA
from nip_twin.integrator import ENSEMBLE_BACKENDS, NipIntegrator, Samples, simulate_ensemble
from nip_twin.params import NipParameters

P0 = NipParameters.default()
KICK = 1e-6
FIELDS = list(Samples.__dataclass_fields__)


def _grid():
    pts = [P0.with_values(speed_mpm=v, thickness_mm=s) for v in (480.0, 505.0, 540.0) for s in (0.9, 1.1)]
    kicks = np.full(len(pts), KICK)
    kicks[2] = -5 * P0.penetration_m      # separates the rolls: clipping and re-contact
    return pts, kicks


def _assert_close(a: Samples, b: Samples, kick_scale=KICK):
    assert a.t.shape == b.t.shape
    assert np.array_equal(a.t, b.t)
    for f in ("x1", "x2", "delta"):
        assert np.allclose(getattr(a, f), getattr(b, f), rtol=0, atol=1e-12 * kick_scale), f
    for f in ("force", "half_width"):
        assert np.allclose(getattr(a, f), getattr(b, f), rtol=1e-12, atol=1e-12 * np.abs(getattr(b, f)).max()), f
    assert np.array_equal(a.contact_lost, b.contact_lost)


def test_ensemble_numba_matches_numpy():
    pts, kicks = _grid()
    ref = simulate_ensemble(pts, 0.6, kick_m=kicks, record_every=5, backend="numpy")
    fast = simulate_ensemble(pts, 0.6, kick_m=kicks, record_every=5, backend="numba")
    for f in FIELDS:
        assert np.all(np.isfinite(getattr(fast, f))), f
    assert fast.contact_lost[2].any() and not fast.contact_lost[0].any()
    _assert_close(fast, ref, kick_scale=5 * P0.penetration_m)


def test_ensemble_parallel_equals_serial():
    pts, kicks = _grid()
    serial = simulate_ensemble(pts, 0.3, kick_m=kicks, record_every=3, backend="numba")
    par = simulate_ensemble(pts, 0.3, kick_m=kicks, record_every=3, backend="numba-parallel")
    for f in FIELDS:
        assert np.array_equal(getattr(serial, f), getattr(par, f)), f


def test_ensemble_auto_backend_and_bad_backend():
    pts, _ = _grid()
    auto = simulate_ensemble(pts[:2], 0.05, backend="auto")
    other = simulate_ensemble(pts[:2], 0.05, backend="numba" if HAVE_NUMBA else "numpy")
    for f in FIELDS:
        assert np.array_equal(getattr(auto, f), getattr(other, f)), f
    assert set(ENSEMBLE_BACKENDS) == {"auto", "numpy", "numba", "numba-parallel"}
    with pytest.raises(ValueError, match="backend"):
        simulate_ensemble(pts[:2], 0.05, backend="fortran")


def test_pure_python_ensemble_paths_match_compiled():
    # With NUMBA_DISABLE_JIT=1 the "numba" back end runs as plain Python (the fallback).
    code = ("import sys, numpy as np; from nip_twin.params import NipParameters as P;"
            "from nip_twin.integrator import simulate_ensemble;"
            "pts = [P.default().with_values(speed_mpm=v) for v in (480.0, 510.0)];"
            "a = simulate_ensemble(pts, 0.05, record_every=2, backend='numba').x1;"
            "b = simulate_ensemble(pts, 0.05, record_every=2, backend='numpy').x1;"
            "sys.stdout.buffer.write(np.concatenate([a.ravel(), b.ravel()]).tobytes())")
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, check=True).stdout
    pure = np.frombuffer(out, dtype=float).reshape(2, 2, -1)
    pts = [P0.with_values(speed_mpm=v) for v in (480.0, 510.0)]
    compiled = simulate_ensemble(pts, 0.05, record_every=2, backend="numba").x1
    for p in pure:
        assert np.allclose(p, compiled, rtol=0, atol=1e-12 * KICK)


def test_streaming_samples_equal_current_sample():
    # Derived fields written by the kernel (δ, a, N with the delayed value of that step) equal
    # what current_sample() computes from the state and the history, through a separation.
    integ = NipIntegrator(P0.with_values(speed_mpm=510.0), initial=(KICK, 0, 0, 0), record_every=1)
    integ.advance_steps(2500)          # past one delay, so the history is the solution
    integ.kick(dx1_m=-3 * P0.penetration_m)
    lost = 0
    for _ in range(400):
        s = integ.advance_steps(1)
        c = integ.current_sample()
        for f in ("t", "x1", "v1", "x2", "v2", "delta", "half_width", "contact_lost"):
            assert np.array_equal(getattr(s, f), getattr(c, f)), f
        # N uses y(t − τ) at an arc length computed as (s − C) + v dt in the step and as
        # (s + v dt) − C here: equal to rounding.
        assert s.force[0] == pytest.approx(c.force[0], rel=1e-12, abs=1e-9)
        lost += int(s.contact_lost[0])
    assert lost > 0


@pytest.mark.parametrize("record_every", [1, 7, 10])
def test_recording_grid_independent_of_call_sizes(record_every):
    p = P0.with_values(speed_mpm=490.0)
    chunks = [0, 3, 4, 10, 1, 50, 13, 0, 29, 6]
    one = NipIntegrator(p, initial=(KICK, 0, 0, 0), record_every=record_every).advance_steps(sum(chunks))
    integ = NipIntegrator(p, initial=(KICK, 0, 0, 0), record_every=record_every)
    parts = [integ.advance_steps(n) for n in chunks]
    for f in FIELDS:
        assert np.array_equal(np.concatenate([getattr(q, f) for q in parts]), getattr(one, f)), f
    assert len(one) == sum(chunks) // record_every
    steps = np.rint(one.t / integ.dt).astype(int)
    assert np.all(steps % record_every == 0) and np.allclose(one.t, steps * integ.dt, rtol=0, atol=0)
    assert all(math.isfinite(x) for x in one.force)
