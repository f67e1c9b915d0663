"""NipParameters: validation, YAML round trip, derived quantities (docs/model.md sections 2-5)."""

import math
from pathlib import Path

import pytest
import yaml

from nip_twin.params import SPECS, NipParameters, ParameterError


@pytest.fixture(scope="module")
def p():
    return NipParameters.default()


def test_default_static_force_is_60_kN(p):
    assert p.static_force_N == pytest.approx(60_000.0, rel=1e-12)
    assert p.delay_s == pytest.approx(1.728 / (490 / 60), rel=1e-15)


@pytest.mark.parametrize("speed_mpm,tau", [(480, 0.2160), (490, 0.2116), (510, 0.2033), (520, 0.1994), (540, 0.1920)])
def test_paper_delays(p, speed_mpm, tau):
    # The paper's printed delays (4 digits) follow from C = 1.728 m.
    assert p.with_values(speed_mpm=speed_mpm).delay_s == pytest.approx(tau, abs=6e-5)


def test_hold_load_keeps_force_and_moves_penetration(p):
    thin = p.with_values(thickness_mm=0.8)
    assert thin.static_force_N == pytest.approx(p.static_force_N, rel=1e-12)
    # N0 ∝ h δ0^(3/2) fixed  =>  δ0 ∝ h^(-2/3)
    assert thin.penetration_m == pytest.approx(p.penetration_m * (1 / 0.8) ** (-2 / 3), rel=1e-12)


def test_hold_penetration_scales_force_with_h(p):
    q = p.with_values(hold="penetration", nominal_penetration_m=p.penetration_m)
    assert q.static_force_N == pytest.approx(p.static_force_N, rel=1e-12)
    thin = q.with_values(thickness_mm=0.8)
    assert thin.penetration_m == q.penetration_m
    assert thin.static_force_N == pytest.approx(q.static_force_N / 0.8, rel=1e-12)


def test_nip_stiffness_is_derivative_of_static_force(p):
    # k_c = dN/dδ of the elastic force L h F_U (2Rδ)^(3/2) at δ0 (undelayed part only).
    f = lambda d: p.force_scale_N_per_m3 * (2 * p.equivalent_radius_m * d) ** 1.5
    d0, h = p.penetration_m, p.penetration_m * 1e-5
    assert p.nip_stiffness_N_per_m == pytest.approx((f(d0 + h) - f(d0 - h)) / (2 * h), rel=1e-8)


def test_viscoelastic_law_matches_integrated_pressure(p):
    # F_U from E, β, t_relax must equal the integral of p(z) over −a..a divided by h a³.
    q = p.with_values(contact_law="viscoelastic", elastic_modulus_Pa=5e6, viscoelastic_beta=0.3,
                      relaxation_time_s=2e-3, reference_speed_mpm=500.0)
    from scipy.integrate import quad

    a, R, s = q.half_width_m, q.equivalent_radius_m, q.thickness_m
    n = q.reference_speed_mps * q.relaxation_time_s / a
    beta, E = 0.3, 5e6

    def pressure(z):
        return E * a * a / (R * s) * (0.5 * (1 - z * z / a / a) - beta * n * (1 + z / a)
                                       + beta * n * (1 + n) * (1 - math.exp(-(1 + z / a) / n)))

    per_width, _ = quad(pressure, -a, a, epsabs=0, epsrel=1e-13)
    assert q.contact_coefficient == pytest.approx(per_width * s / a**3, rel=1e-10)
    assert q.static_force_N == pytest.approx(60_000.0, rel=1e-10)  # load held, self-consistent δ0


def test_yaml_round_trip(tmp_path, p):
    q = p.with_values(speed_mpm=512.5, thickness_mm=0.93, hold="penetration")
    f = tmp_path / "x.yaml"
    q.to_yaml(f)
    assert NipParameters.from_yaml(f) == q
    doc = yaml.safe_load(f.read_text())
    assert doc["/**"]["ros__parameters"]["speed_mpm"] == 512.5


BAD = [(-1.0, "out of range"), (0.0, "out of range"), (float("nan"), "out of range"),
       (float("inf"), "out of range"), (-float("inf"), "out of range"), ("1.0", "has type str"),
       (True, "has type bool"), (None, "has type NoneType")]


@pytest.mark.parametrize("spec", [s for s in SPECS if not s.choices], ids=lambda s: s.name)
@pytest.mark.parametrize("value,what", BAD, ids=[repr(b[0]) for b in BAD])
def test_every_numeric_parameter_rejects_bad_values(p, spec, value, what):
    if value == 0.0 and not spec.low_open and spec.low == 0.0:
        # zero is inside the closed range [0, ...]: accepted (the case is then "zero allowed")
        assert p.with_values(**{spec.name: 0.0}).to_mapping()[spec.name] == 0.0
        return
    if value == 0.0 and spec.low is not None and spec.low > 0:
        what = "out of range"
    with pytest.raises(ParameterError) as err:
        p.with_values(**{spec.name: value})
    msg = str(err.value)
    assert spec.name in msg and what in msg and spec.range_text() in msg


@pytest.mark.parametrize("name", ["hold", "contact_law"])
def test_choice_parameters_reject_unknown(p, name):
    with pytest.raises(ParameterError, match=f"'{name}' = 'bogus' is not allowed"):
        p.with_values(**{name: "bogus"})


def test_unknown_parameter_is_named(p):
    with pytest.raises(ParameterError, match="unknown parameter.*'speed_mps'"):
        p.with_values(speed_mps=8.0)


def test_yaml_errors_name_the_file(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("/**:\n  ros__parameters:\n    thickness_mm: -1.0\n")
    with pytest.raises(ParameterError, match="thickness_mm"):
        NipParameters.from_yaml(f)
    f.write_text("not: [valid")
    with pytest.raises(ParameterError, match="bad.yaml"):
        NipParameters.from_yaml(f)
    f.write_text("- a list\n")
    with pytest.raises(ParameterError, match="not a ROS 2 parameter file"):
        NipParameters.from_yaml(f)


def test_load_too_high_for_cover_is_refused(p):
    with pytest.raises(ParameterError, match="not inside the cover") as err:
        p.with_values(nominal_force_N=1e7, thickness_mm=0.1)
    assert "nominal_force_N = 1e+07" in str(err.value) and "allowed (0, 0.0001) m" in str(err.value)


@pytest.mark.parametrize("delta0_m", [5e-3, 1e-3])
def test_held_penetration_outside_the_cover_is_refused(p, delta0_m):
    # 5 mm (or exactly 1 mm) pressed into a 1 mm cover: docs/model.md eq. (15), 0 < δ0 < s.
    with pytest.raises(ParameterError) as err:
        p.with_values(hold="penetration", nominal_penetration_m=delta0_m, thickness_mm=1.0)
    msg = str(err.value)
    assert f"'nominal_penetration_m' = {delta0_m:g}" in msg and "allowed (0, 0.001) m" in msg
    assert "hold='penetration'" in msg


def test_held_penetration_limits_a_thickness_change(p):
    q = p.with_values(hold="penetration", nominal_penetration_m=2.5e-4)
    assert q.with_values(thickness_mm=0.26).penetration_m == 2.5e-4   # just inside: accepted
    with pytest.raises(ParameterError, match=r"'nominal_penetration_m' = 0.00025 .*allowed \(0, 0.0002\) m"):
        q.with_values(thickness_mm=0.2)
    # the unused penetration of hold='load' is not checked against the cover
    assert p.with_values(nominal_penetration_m=5e-3).hold == "load"


SHIPPED_CONFIGS = sorted((Path(__file__).resolve().parents[1] / "config").glob("*.yaml"))


def test_the_shipped_configs_are_found():
    assert "nip.yaml" in [f.name for f in SHIPPED_CONFIGS]


@pytest.mark.parametrize("path", SHIPPED_CONFIGS, ids=lambda f: f.name)
@pytest.mark.parametrize("hold", ["load", "penetration"])
def test_every_shipped_config_is_accepted_under_both_holds(path, hold):
    q = NipParameters.from_yaml(path).with_values(hold=hold)
    assert 0 < q.penetration_m < q.thickness_m
    assert q.static_force_N > 0


def test_deborah_number_is_that_of_the_contact_law(p):
    # Coefficient law: no relaxation time enters (F_U constant: the n -> 0 form), so n = 0.
    assert p.contact_law == "coefficient" and p.relaxation_time_s > 0
    assert p.deborah_number == 0.0 and p.derived()["deborah_number"] == 0.0
    q = p.with_values(contact_law="viscoelastic", speed_mpm=510.0, relaxation_time_s=2e-3)
    n = (510.0 / 60) * 2e-3 / math.sqrt(2 * q.equivalent_radius_m * q.penetration_m)
    assert q.deborah_number == pytest.approx(n, rel=1e-14)
    assert q.derived()["deborah_number"] == q.deborah_number


def test_immutable(p):
    with pytest.raises(Exception):
        p.speed_mps = 1.0  # type: ignore[misc]
