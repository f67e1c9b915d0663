"""Bifurcation diagram: simulation against the normal form, and the figures."""

import json

import numpy as np
import pytest

from nip_twin.analysis.bifurcation import bifurcation_diagram, settled_amplitude
from nip_twin.params import NipParameters

P480 = NipParameters.default().with_values(speed_mpm=480.0)


def test_diagram_hysteresis_and_supercritical_branch():
    # Inside the 480 m/min stripe (1.0 mm) both starts settle on the same cycle; on the thin
    # side of the subcritical edge s_c = 0.950 mm (0.94 mm) the small start decays while the
    # large one stays on a large cycle (hysteresis); thicker than the supercritical edge
    # (1.06 mm) everything decays.
    s = np.array([0.94e-3, 1.0e-3, 1.06e-3])
    d = bifurcation_diagram(P480, s, duration_s=60.0)
    small, large = d.amplitude_small_start_m, d.amplitude_large_start_m
    assert small[0] < 1e-9 and large[0] > 5e-5
    assert small[1] == pytest.approx(large[1], rel=1e-3) and small[1] > 5e-5
    assert small[2] < 1e-9 and large[2] < 1e-9
    kinds = sorted((round(h.critical_thickness_m * 1e3, 3), h.kind) for h in d.hopf)
    assert kinds == [(0.95, "subcritical"), (1.051, "supercritical")]
    # the supercritical branch predicts the settled amplitude at 1.0 mm (μ = 5.1 % from h_c;
    # measured −9.8 %) within the O(μ) bound of tests/analysis/test_normal_form.py: 3 μ
    sup = [h for h in d.hopf if h.kind == "supercritical"][0]
    mu = 1e3 / sup.critical_inverse_thickness_per_m - 1
    assert float(sup.amplitude_x1_m(1.0e-3)) == pytest.approx(small[1], rel=3 * mu)
    # the exact branch (periodic orbits) beside them: at 1.0 mm the stable orbit of the
    # supercritical branch is the settled simulation (docs/analysis.md "Periodic orbits"),
    # and the subcritical branch leaves its Hopf point unstable
    by_kind = dict(zip((h.kind for h in d.hopf), d.orbits))
    rows = by_kind["supercritical"]
    s_b = np.array([r["thickness_m"] for r in rows])
    a_b = np.array([r["amplitude_x1_m"] for r in rows])
    assert np.all(np.diff(s_b) < 0) and all(r["stable"] for r in rows if r["thickness_m"] > 0.99e-3)
    assert float(np.interp(1.0e-3, s_b[::-1], a_b[::-1])) == pytest.approx(small[1], rel=5e-3)
    assert not by_kind["subcritical"][0]["stable"]
    json.dumps(d.as_dict())


def test_settled_amplitude_of_stable_point_decays():
    q = P480.with_values(speed_mpm=490.0)
    amp, lost = settled_amplitude(q, 1e-6, duration_s=10.0)
    assert amp < 1e-9 and lost == 0.0
