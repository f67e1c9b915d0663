"""simulate_ensemble(initial=...): any initial state held over the past, as NipIntegrator's
past="constant" (the fit's nuisance initial states run through the ensemble path). The
delayed lookups differ in rounding (arc length against a fixed offset): agreement to 1e-9 of
the amplitude over 0.5 s."""

import numpy as np
import pytest

from nip_twin.integrator import NipIntegrator, simulate_ensemble
from nip_twin.synthetic_plant import far_parameters


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_initial_state_matches_the_streaming_integrator(backend):
    p = far_parameters(speed_mpm=480.0)
    states = [(1e-5, 3e-3, -4e-6, -1e-3), (-2e-5, 0.0, 5e-6, 2e-3)]
    runs = simulate_ensemble([p, p], 0.5, dt_s=1e-4, record_every=4, initial=states, backend=backend)
    for i, z in enumerate(states):
        integ = NipIntegrator(p, 1e-4, initial=z, record_every=4)
        first, rest = integ.current_sample(), integ.advance(0.5)
        assert runs.x1[i, 0] == first.x1[0] and runs.v2[i, 0] == first.v2[0]
        assert np.allclose(runs.x1[i, 1:], rest.x1, rtol=0, atol=1e-9 * 2e-5)
        assert np.allclose(runs.x2[i, 1:], rest.x2, rtol=0, atol=1e-9 * 2e-5)
        assert np.allclose(runs.force[i, 1:], rest.force, rtol=1e-10, atol=0)


def test_initial_replaces_the_kick_and_is_checked():
    p = far_parameters()
    a = simulate_ensemble([p], 0.05, kick_m=3e-6)
    b = simulate_ensemble([p], 0.05, kick_m=1.0, initial=(3e-6, 0.0, 0.0, 0.0))
    assert np.array_equal(a.x1, b.x1)
    with pytest.raises(ValueError, match="finite"):
        simulate_ensemble([p], 0.05, initial=(np.nan, 0, 0, 0))
