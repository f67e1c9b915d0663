"""nip_twin/estimators/bandpass.py's section cascade before start(): the tests behind its
mutation score (docs/RELIABILITY.md "Mutation testing"). A new cascade is at rest (zero
state), like scipy's sosfilt without zi."""
import numpy as np
from scipy import signal

from nip_twin.estimators.bandpass import BandPass, Sections


def test_a_new_cascade_is_at_rest():
    sos = signal.butter(2, [10.0, 300.0], btype="bandpass", fs=2000.0, output="sos")
    x = np.sin(2 * np.pi * 80.0 * np.arange(400) / 2000.0)
    np.testing.assert_allclose(Sections(sos).block(x), signal.sosfilt(sos, x), rtol=0, atol=1e-12)
    one = Sections(sos)
    np.testing.assert_allclose([one.step(v) for v in x.tolist()], signal.sosfilt(sos, x), rtol=0, atol=1e-12)
    bp = BandPass(2000.0, 10.0, 300.0, 2)
    assert bp.step(0.0) == 0.0
