"""Critical thicknesses and stable speeds of the nip (nip_twin.analysis.stability)."""

import numpy as np
import pytest

from nip_twin.analysis.stability import (assess, rightmost, speed_crossings, stability_chart,
                                         stable_intervals, thickness_crossings)
from nip_twin.params import NipParameters

P0 = NipParameters.default()


@pytest.mark.parametrize("hold", ["load", "penetration"])
def test_lobes_and_spectral_give_the_same_crossings(hold):
    p = P0.with_values(speed_mpm=480.0, hold=hold)
    exact = thickness_crossings(p, 0.7e-3, 1.4e-3, method="lobes")
    scan = thickness_crossings(p, 0.7e-3, 1.4e-3, n_grid=300, method="spectral")
    assert len(exact) == len(scan) >= 4
    for a, b in zip(exact, scan):
        assert a.value == pytest.approx(b.value, rel=1e-9)
        assert a.frequency_Hz == pytest.approx(b.frequency_Hz, rel=1e-9)
        assert a.direction == b.direction


def assert_on_the_axis_and_flipping(p, cross):
    """Each thickness crossing is a root on the imaginary axis at its frequency, and the
    rightmost root changes sign across it in the crossing's direction."""
    for c in cross:
        lam = rightmost(p.replace(thickness_m=c.value), 1)[0]
        assert abs(lam.real) < 1e-8 and lam.imag / (2 * np.pi) == pytest.approx(c.frequency_Hz, rel=1e-8)
        below = rightmost(p.replace(thickness_m=c.value * (1 - 1e-4)), 1)[0].real
        above = rightmost(p.replace(thickness_m=c.value * (1 + 1e-4)), 1)[0].real
        assert np.sign(above - below) == c.direction and below * above < 0


def test_every_crossing_is_on_the_axis_and_flips_stability():
    p = P0.with_values(speed_mpm=510.0)
    cross = thickness_crossings(p, 0.7e-3, 1.4e-3)
    assert len(cross) >= 4
    dirs = [c.direction for c in cross]
    assert all(a == -b for a, b in zip(dirs[:-1], dirs[1:]))   # stripes: in, out, in, ...
    assert_on_the_axis_and_flipping(p, cross)


def test_paper_pattern_at_1mm_and_stable_intervals():
    for v, stable in [(480, False), (490, True), (510, False), (520, True), (540, False)]:
        a = assess(P0.with_values(speed_mpm=float(v)))
        assert a.stable is stable
        assert 0.9e-3 < a.critical_thickness_m < 1.1e-3
    p = P0.with_values(speed_mpm=480.0)
    for lo, hi in stable_intervals(p, "thickness_m", 0.7e-3, 1.4e-3):
        assert rightmost(p.replace(thickness_m=0.5 * (lo + hi)), 1)[0].real < 0


def test_nearest_stable_speed_is_stable_and_near():
    p = P0.with_values(speed_mpm=480.0)
    a = assess(p)
    v = a.nearest_stable_speed_mps
    assert rightmost(p.replace(speed_mps=v), 1)[0].real < 0
    # no stable speed strictly closer: the speed crossings bracket the current speed
    cross = [c.value for c in speed_crossings(p, 0.85 * p.speed_mps, 1.15 * p.speed_mps)]
    below = max(c for c in cross if c < p.speed_mps)
    above = min(c for c in cross if c > p.speed_mps)
    assert min(abs(below - p.speed_mps), abs(above - p.speed_mps)) <= abs(v - p.speed_mps)
    assert abs(v - p.speed_mps) < 0.03 * p.speed_mps


def test_general_rolls_spectral_path():
    p = P0.with_values(speed_mpm=480.0, mass2_kg=4400.0)
    assert not p.identical_rolls
    cross = thickness_crossings(p, 0.9e-3, 1.1e-3, n_grid=120, method="spectral")
    assert len(cross) >= 1
    for c in cross:
        assert abs(rightmost(p.replace(thickness_m=c.value), 1)[0].real) < 1e-8


def test_general_rolls_use_the_exact_two_roll_path():
    # auto = "general" (lobes_general) for non-identical rolls; every crossing on the axis,
    # stability flipping across it as its direction says
    p = P0.with_values(speed_mpm=480.0, mass2_kg=4400.0)
    cross = thickness_crossings(p, 0.7e-3, 1.4e-3)
    assert cross == thickness_crossings(p, 0.7e-3, 1.4e-3, method="general")
    assert len(cross) >= 4
    assert_on_the_axis_and_flipping(p, cross)
    windows = stable_intervals(p, "speed_mps", 0.85 * p.speed_mps, 1.15 * p.speed_mps)
    assert windows
    for lo, hi in windows:
        assert rightmost(p.replace(speed_mps=0.5 * (lo + hi)), 1)[0].real < 0


def test_chart_methods_agree_for_general_rolls():
    p = P0.with_values(mass2_kg=4400.0)
    v = np.linspace(480.0, 540.0, 6) / 60
    s = np.linspace(0.8e-3, 1.2e-3, 5)
    auto = stability_chart(p, v, s)
    assert np.array_equal(auto, stability_chart(p, v, s, method="general"))
    spectral = stability_chart(p, v, s, method="spectral")   # counts up to 4 (two roots)
    assert np.count_nonzero(auto) > 0
    assert np.array_equal(np.minimum(auto, 4), spectral)
