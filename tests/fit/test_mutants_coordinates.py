"""The fit's coordinates (nip_twin/fit/coordinates.py) against their closed forms: the tests
behind its mutation score (docs/RELIABILITY.md "Mutation testing").

Positive parameters are fitted as u = ln v, the relaxation fraction as u = logit c_e =
ln(c_e/(1 − c_e)); the inverse maps, the derivative dv/du (v, resp. v(1 − v)), the bounds
(the parameter's range and at most e^12 from the start) are checked against those formulas
evaluated here, and the refusals against the ranges the module docstring states.
"""
import math

import numpy as np
import pytest

from nip_twin.fit import coordinates as C
from nip_twin.fit.dataset import FitError
from nip_twin.params import SPECS, NipParameters

HIGH = {s.name: s.high for s in SPECS}


def test_every_fittable_has_its_coordinate():
    assert C.COORDINATE["relaxation_fraction"] == "logit"
    assert all(C.COORDINATE[n] == "log" for n in C.FITTABLE if n != "relaxation_fraction")
    assert len(C.FITTABLE) == 13 and len(set(C.FITTABLE)) == 13
    # a tied name has its first member's coordinate; an unknown name is an error
    assert C.COORDINATE["mass1_kg=mass2_kg"] == "log"
    assert C.COORDINATE["relaxation_fraction=mass1_kg"] == "logit"
    with pytest.raises(KeyError, match="radius1_m"):
        C.COORDINATE["radius1_m"]
    with pytest.raises(KeyError):
        C.COORDINATE[3]


def test_tie_and_members():
    assert C.tie("mass1_kg", "mass2_kg") == "mass1_kg=mass2_kg"
    assert C.members("mass1_kg=mass2_kg") == ("mass1_kg", "mass2_kg")
    assert C.members("mass1_kg") == ("mass1_kg",)


@pytest.mark.parametrize("value", [1e-6, 0.5, 2.0, 7.3e4])
def test_log_coordinate(value):
    assert C.to_fit("mass1_kg", value) == pytest.approx(math.log(value), rel=1e-15, abs=1e-15)
    u = math.log(value)
    assert C.from_fit("mass1_kg", u) == pytest.approx(value, rel=1e-14)
    assert isinstance(C.from_fit("mass1_kg", u), float)
    assert C.derivative_of_value("mass1_kg", u) == pytest.approx(value, rel=1e-14)


@pytest.mark.parametrize("value", [1e-4, 0.3, 0.5, 0.9])
def test_logit_coordinate(value):
    u = math.log(value / (1 - value))
    assert C.to_fit("relaxation_fraction", value) == pytest.approx(u, rel=1e-14, abs=1e-15)
    assert C.from_fit("relaxation_fraction", u) == pytest.approx(value, rel=1e-14)
    assert C.derivative_of_value("relaxation_fraction", u) == pytest.approx(value * (1 - value), rel=1e-13)
    # the derivative is the slope of the inverse map (central difference, h = 1e-6)
    h = 1e-6
    fd = (C.from_fit("relaxation_fraction", u + h) - C.from_fit("relaxation_fraction", u - h)) / (2 * h)
    assert C.derivative_of_value("relaxation_fraction", u) == pytest.approx(fd, rel=1e-8)


def test_from_fit_of_arrays():
    u = np.array([-1.0, 0.0, 2.0])
    assert np.allclose(C.from_fit("stiffness1_N_per_m", u), np.exp(u), rtol=1e-15)
    assert np.allclose(C.from_fit("relaxation_fraction", u), 1 / (1 + np.exp(-u)), rtol=1e-15)
    assert isinstance(C.from_fit("relaxation_fraction", u), np.ndarray)


@pytest.mark.parametrize("value", [0.0, -1.0, 1.0, 1.5])
def test_logit_refuses_outside_the_open_interval(value):
    with pytest.raises(FitError, match=r"^cannot free 'relaxation_fraction' = .*: the fit needs a start in "
                                       r"\(0, 0\.999\) \(it fits logit\(c_e\)\); give a positive start value$"):
        C.to_fit("relaxation_fraction", value)


@pytest.mark.parametrize("value", [0.0, -2.0, math.nan])
def test_log_refuses_non_positive(value):
    with pytest.raises(FitError, match=r"^cannot free 'damping1_Ns_per_m' = .*: the fit needs a positive start "
                                       r"value \(it fits the logarithm\)$"):
        C.to_fit("damping1_Ns_per_m", value)


def test_bounds_are_the_range_and_e12_from_the_start():
    """Open below (every fittable's low is 0): start − 12; above: the range's high, or start + 12."""
    u = math.log(1e3)                                  # 1e3 e^12 = 1.6e8 < the high 1e12
    assert C.bounds("stiffness1_N_per_m", u) == (u - 12.0, u + 12.0)
    # a start close to the high bound: the high wins
    u = math.log(0.5 * HIGH["mass1_kg"])
    lo, hi = C.bounds("mass1_kg", u)
    assert hi == pytest.approx(math.log(HIGH["mass1_kg"]), rel=1e-15) and lo == u - 12.0
    # the logit coordinate's high is logit(0.999)
    u = 0.0
    lo, hi = C.bounds("relaxation_fraction", u)
    assert lo == -12.0 and hi == pytest.approx(math.log(0.999 / 0.001), rel=1e-12)
    # a tied name takes its first member's range
    assert C.bounds("mass1_kg=mass2_kg", math.log(0.5 * HIGH["mass1_kg"]))[1] == pytest.approx(
        math.log(HIGH["mass1_kg"]), rel=1e-15)


def test_apply_sets_every_member():
    p = NipParameters.default()
    q = C.apply(p, ["mass1_kg=mass2_kg", "relaxation_fraction"], [math.log(123.0), 0.0])
    assert q.mass1_kg == pytest.approx(123.0, rel=1e-14) and q.mass2_kg == pytest.approx(123.0, rel=1e-14)
    assert q.relaxation_fraction == pytest.approx(0.5, rel=1e-15)
    assert q.stiffness1_N_per_m == p.stiffness1_N_per_m
