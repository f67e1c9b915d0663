"""The fit's covariance holds the noise of the records' pasts (nip_twin/fit/history_noise.py).

A 1.5 s record at 480 m/min of the far nip (jitcdde, begun 0.3 s after a kick: its first
revolution, the run's history, is the vibration before it), c_e and the contact coefficient
free. Measured (``PYTHONPATH=. python tests/fit/test_history_noise.py``): the Gauss–Newton variances
alone are 1.23 and 1.27 times too small against 200 refits of new noise draws; with the
pasts' part (400 draws) the refits' variances are 0.95 and 0.98 of the reported ones.
"""

import numpy as np
import pytest

import nip_twin.fit.history_noise as history_noise
from nip_twin.fit import Dataset, fit
from nip_twin.fit.coordinates import to_fit

from fit_records import NOISE, TRUTH, clean
from tests.foreign.fixtures import foreign_jitcdde_module  # noqa: F401  (fixture)

FREE = ["relaxation_fraction", "contact_coefficient_N_per_m3"]
QUANTITIES = ("x1", "x2", "force")
SPEED_MPM = 480.0
DRAWS = history_noise.DRAWS


def _record(module, duration_s=1.5, warmup_s=0.3):
    p = TRUTH.with_values(speed_mpm=SPEED_MPM)
    return p, clean(p, duration_s, module=module, warmup_s=warmup_s)


def _noisy(p, s, seed, initial=None):
    rng = np.random.default_rng(seed)
    sig = {q: s[q] + rng.normal(0.0, NOISE[q], s[q].size) for q in QUANTITIES}
    init = None if initial is None else tuple(float(s[k][0]) for k in ("x1", "v1", "x2", "v2"))
    return Dataset(s["t"], sig, speed_mps=p.speed_mps, noise={q: NOISE[q] for q in QUANTITIES}, initial=init)


def _fit(ds, draws, monkeypatch):
    monkeypatch.setattr(history_noise, "DRAWS", draws)
    return fit([ds], TRUTH, free=FREE, start={n: getattr(TRUTH, n) for n in FREE}, undetermined="warn")


@pytest.fixture(scope="module")
def record(foreign_jitcdde_module):
    return _record(foreign_jitcdde_module)


def test_the_pasts_widen_the_intervals(record, monkeypatch):
    """From the record's own past the variances grow by the pasts' part (measured ×1.34 and
    ×1.28 with the default 30 draws, ×1.30 and ×1.29 with 400); the values do not move."""
    p, s = record
    ds = _noisy(p, s, 0)
    gn = _fit(ds, 0, monkeypatch)
    both = _fit(ds, DRAWS, monkeypatch)
    np.testing.assert_allclose(both.u, gn.u, rtol=0, atol=1e-12)
    ratio = np.diag(both.covariance) / np.diag(gn.covariance)
    assert np.all((ratio > 1.1) & (ratio < 1.6)), ratio
    assert np.all(np.linalg.eigvalsh(both.covariance) > 0)


def test_a_state_held_over_the_past_adds_nothing(record, monkeypatch):
    """With the initial state given (held over the past revolution, no measured past) there is
    no pasts' part: the covariance is the Gauss–Newton one."""
    p, s = record
    ds = _noisy(p, s, 0, initial=True)
    gn = _fit(ds, 0, monkeypatch)
    both = _fit(ds, DRAWS, monkeypatch)
    np.testing.assert_array_equal(both.covariance, gn.covariance)


def _refits(module, n):
    p, s = _record(module)
    ut = np.array([to_fit(q, getattr(TRUTH, q)) for q in FREE])
    mp = pytest.MonkeyPatch()
    try:
        reported = _fit(_noisy(p, s, 0), 400, mp).covariance
        gn = _fit(_noisy(p, s, 0), 0, mp).covariance
        us = np.array([_fit(_noisy(p, s, 1000 + k), 0, mp).u - ut for k in range(n)])
    finally:
        mp.undo()
    return reported, gn, us


@pytest.mark.slow
def test_the_reported_variances_are_those_of_refits(foreign_jitcdde_module):
    """200 refits of new noise draws (noise on every sample, the pasts' included): their
    variances within the sampling error of 200 draws (±25 %, 2.5 standard errors) of the
    reported ones."""
    reported, _, us = _refits(foreign_jitcdde_module, 200)
    ratio = us.var(axis=0) / np.diag(reported)
    assert np.all(np.abs(ratio - 1.0) < 0.25), ratio


if __name__ == "__main__":        # PYTHONPATH=. python tests/fit/test_history_noise.py: the docstring's numbers
    import os
    import tempfile
    from pathlib import Path

    from tests.foreign import jitc

    module = jitc.compiled_module(Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE") or tempfile.mkdtemp()))
    reported, gn, us = _refits(module, 200)
    v = us.var(axis=0)
    print(f"refits' variance / Gauss–Newton {np.round(v / np.diag(gn), 3)}, / reported {np.round(v / np.diag(reported), 3)}")
