"""What the signals determine (nip_twin/fit/identifiability.py) on Jacobians built by hand:
the tests behind its mutation score (docs/RELIABILITY.md "Mutation testing").

A Jacobian J = Q S Vᵀ is assembled from chosen singular values S and right singular vectors
V (Q orthonormal), so its covariance V S⁻² Vᵀ, each parameter's 95 % half-width
1.96 √(Σ_i V_ji²/s_i²), the direction that carries it and the ratio s_i/s_max are known
before the module sees J; the verdicts are checked at their thresholds (0.1 and 1 in fit
coordinates, just inside and just outside), the nuisance projection against numpy's least
squares, the reasons' degeneracies (mass scale, roll 2 unseen, damping split) on directions
chosen inside and outside their tests, and the structural rules against the docstrings.
No fixture (each test builds its matrices; the file runs in well under a second).
"""
import math

import numpy as np
import pytest

from nip_twin.fit import identifiability as I
from nip_twin.params import NipParameters

Z95 = 1.959963984540054


def jacobian(s, v, n=40, seed=0, nuisance=0):
    """(J, Q_z): J = Q diag(s) Vᵀ with Q orthonormal (n × p), orthogonal to ``nuisance``
    further orthonormal columns Q_z (returned, so J + Q_z A has the same projection)."""
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(n, len(s) + nuisance)))
    return q[:, :len(s)] @ np.diag(s) @ np.asarray(v).T, q[:, len(s):]


def rotation(d, seed=1):
    """An orthogonal matrix whose first column is the unit vector along d."""
    d = np.asarray(d, dtype=float) / np.linalg.norm(d)
    a = np.column_stack([d, np.random.default_rng(seed).normal(size=(d.size, d.size - 1))])
    q, _ = np.linalg.qr(a)
    return q * (1.0 if q[:, 0] @ d > 0 else -1.0)


def test_constants():
    assert (I.DETERMINED_HALF_WIDTH, I.WEAK_HALF_WIDTH) == (0.1, 1.0)
    assert I.ROLL2_SIGNALS == ("x2", "y", "a2", "v2")


def test_verdict_as_dict():
    assert I.Verdict("weakly determined", 0.5, "why").as_dict() == {
        "status": "weakly determined", "half_width": 0.5, "reason": "why"}
    assert I.Verdict("determined", 0.01).reason == ""


def test_project_out_against_least_squares():
    rng = np.random.default_rng(7)
    jp, jz = rng.normal(size=(30, 3)), rng.normal(size=(30, 2))
    coef, *_ = np.linalg.lstsq(jz, jp, rcond=None)
    out = I.project_out(jp, jz)
    assert np.allclose(out, jp - jz @ coef, rtol=0, atol=1e-12)
    assert np.max(np.abs(jz.T @ out)) < 1e-12
    # a repeated nuisance column (rank 2 of 3) and a zero one: the same projection
    assert np.allclose(I.project_out(jp, np.column_stack([jz, jz[:, :1], np.zeros(30)])), out, atol=1e-12)
    # no nuisance: J_p itself
    assert I.project_out(jp, np.zeros((30, 0))) is jp


def test_project_out_keeps_a_tiny_but_real_column():
    """A nuisance column 1e-9 of the largest is kept (the cut is 1e-10 of the largest |R_ii|)."""
    rng = np.random.default_rng(8)
    jz = np.column_stack([rng.normal(size=20), 1e-9 * rng.normal(size=20)])
    jp = jz[:, 1:] * 1e9
    assert np.max(np.abs(I.project_out(jp, jz))) < 1e-6
    jz[:, 1] *= 1e-3                                   # 1e-12 of the largest: dropped
    assert np.max(np.abs(I.project_out(jp, jz))) > 0.1


def test_covariance_and_verdicts_at_their_thresholds():
    """Diagonal directions: parameter j's half-width is 1.96/s_j; s chosen for h = 0.099,
    0.101, 0.99 and 1.01."""
    halves = np.array([0.099, 0.101, 0.99, 1.01])
    s = Z95 / halves
    names = ["a", "b", "c", "d"]
    j, _ = jacobian(s, np.eye(4))
    cov, sv, v, ver = I.analyse(j, np.zeros((40, 0)), names, ("x1",))
    assert np.allclose(cov, np.diag(1 / s ** 2), rtol=1e-10, atol=1e-13)
    assert np.allclose(sv, np.sort(s)[::-1], rtol=1e-12)
    assert [ver[n].status for n in names] == ["determined", "weakly determined", "weakly determined",
                                              "not determined"]
    assert [ver[n].half_width for n in names] == pytest.approx(list(halves), rel=1e-10)
    assert ver["a"].reason == ""
    # b's variance is carried by its own direction, singular value s_b / s_max
    assert ver["b"].reason == f"the data do not fix the combination 1.00·ln b (singular value {s[1] / s[0]:.2g} " \
                              "of the largest)"
    assert "singular value 0.098 of the largest" in ver["d"].reason


def test_covariance_of_a_rotated_jacobian():
    v = rotation([1.0, -2.0, 0.5])
    s = np.array([0.3, 8.0, 50.0])                 # the weakest along v's first column
    j, qz = jacobian(s, v, nuisance=2)
    # nuisance columns that overlap the parameters' span: projected out, the same covariance
    jz = qz @ np.array([[1.0, 2.0], [0.0, 1.0]])
    cov, sv, vv, ver = I.analyse(j + qz @ np.ones((2, 3)), jz, ["a", "b", "c"], ("x1", "x2"))
    assert np.allclose(cov, v @ np.diag(1 / s ** 2) @ v.T, rtol=1e-9, atol=1e-14)
    assert np.allclose(np.linalg.inv(j.T @ j), cov, rtol=1e-9, atol=1e-14)
    assert np.allclose(sv, s[::-1], rtol=1e-12)
    assert np.allclose(np.abs(vv), np.abs(v[:, ::-1]), atol=1e-10)
    for k, n in enumerate("abc"):
        assert ver[n].half_width == pytest.approx(Z95 * math.sqrt(cov[k, k]), rel=1e-10)
    # every parameter's variance is carried by the weakest direction ±(1, −2, 0.5)/√5.25 =
    # ±(0.436, −0.873, 0.218), signed so that its largest component is positive
    text = "the data do not fix the combination 0.87·ln b −0.44·ln a −0.22·ln c"
    assert ver["b"].reason == text + " (singular value 0.006 of the largest)"
    assert ver["a"].reason == ver["b"].reason == ver["c"].reason


def test_a_null_direction_is_not_determined():
    """Columns b = 2a: the direction (2, −1)/√5 is null; both are not determined, with an
    infinite half-width, and c (orthogonal, well fixed) is determined."""
    rng = np.random.default_rng(3)
    a, c = rng.normal(size=30), rng.normal(size=30)
    c -= a * (a @ c) / (a @ a)
    j = np.column_stack([a * 100, a * 200, c * 1000])
    cov, sv, v, ver = I.analyse(j, np.zeros((30, 0)), ["a", "b", "c"], ("x1",))
    assert ver["a"].status == ver["b"].status == "not determined"
    assert ver["a"].half_width == ver["b"].half_width == math.inf
    assert ver["a"].reason.startswith("the data do not fix the combination 0.89·ln a −0.45·ln b (singular value ")
    # the covariance leaves the null direction out: finite, c's variance exact
    assert np.all(np.isfinite(cov)) and cov[2, 2] == pytest.approx(1 / (1000 * np.linalg.norm(c)) ** 2, rel=1e-10)
    assert sv[-1] <= 1e-10 * sv[0]


def test_a_parameter_orthogonal_to_the_null_direction_is_determined():
    """A rounding-level component (v² ~ 1e-35) in a null direction takes no variance from it
    (found by this file; mended in identifiability._ROUNDING)."""
    rng = np.random.default_rng(3)
    a, c = rng.normal(size=30), rng.normal(size=30)
    c -= a * (a @ c) / (a @ a)
    j = np.column_stack([a * 100, a * 200, c * 1000])
    ver = I.analyse(j, np.zeros((30, 0)), ["a", "b", "c"], ("x1",))[3]
    assert ver["c"].status == "determined"
    assert ver["c"].half_width == pytest.approx(Z95 / (1000 * np.linalg.norm(c)), rel=1e-10)


def test_nothing_free_and_a_zero_jacobian():
    cov, sv, v, ver = I.analyse(np.zeros((5, 0)), np.zeros((5, 0)), [], ("x1",))
    assert cov.shape == (0, 0) and sv.size == 0 and v.shape == (0, 0) and ver == {}
    cov, sv, v, ver = I.analyse(np.zeros((5, 2)), np.zeros((5, 0)), ["a", "b"], ("x1",))
    assert all(x.status == "not determined" and x.half_width == math.inf for x in ver.values())
    assert "(singular value 0 of the largest)" in ver["a"].reason
    assert np.all(cov == 0)


SCALE_NAMES = ["mass1_kg", "mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "contact_coefficient_N_per_m3"]


def weak_along(d, names, s_weak=0.5):
    """A Jacobian whose weakest direction (s = s_weak, the others 1000) is d."""
    v = rotation(d)
    s = np.full(len(names), 1000.0)
    s[0] = s_weak
    return jacobian(s, v)[0]


MASS_SCALE_NO_FORCE = ("without a force signal only ratios of masses, stiffnesses and damping are fixed: scaling all "
                       "of them (and the contact coefficient by the power 3/2) leaves the linear response unchanged; "
                       "only the contact nonlinearity fixes the scale, the better the larger |y|/δ0 (a limit cycle; "
                       "the records reach |y|/δ0 = 0.12)")
MASS_SCALE_FORCE = ("the mass scale (all masses, stiffnesses and damping together) is fixed only by the force signal, "
                    "which here carries too little of it")


def test_the_mass_scale_direction():
    d = np.array([1.0, 1.0, 1.0, 1.0, 1.5])
    j = weak_along(d, SCALE_NAMES)
    ver = I.analyse(j, np.zeros((40, 0)), SCALE_NAMES, ("x1", "x2"), max_y_over_delta0=0.123)[3]
    r = ver["mass1_kg"].reason
    # d/|d| = (0.4, 0.4, 0.4, 0.4, 0.6)
    assert r.startswith(MASS_SCALE_NO_FORCE + "; the data do not fix the combination 0.60·ln contact_coefficient_N_per_m3 "
                        "+0.40·ln ")
    assert r.endswith(f"(singular value {0.5 / 1000:.2g} of the largest)")
    ver = I.analyse(j, np.zeros((40, 0)), SCALE_NAMES, ("x1", "force"))[3]
    assert ver["mass1_kg"].reason.startswith(MASS_SCALE_FORCE + "; the data do not fix")


def test_the_mass_scale_test_at_its_edges():
    """cos(d, scale) > 0.9 on the core (masses, stiffnesses, modulus), |d_core|² ≥ 0.3."""
    s = np.array([1.0, 1.0, 1.0, 1.0, 1.5])
    s /= np.linalg.norm(s)
    perp = np.array([1.0, -1.0, 0.0, 0.0, 0.0]) / math.sqrt(2)

    def reason(cos):
        d = cos * s + math.sqrt(1 - cos ** 2) * perp
        return I._reason(SCALE_NAMES, d, 0.01, ("x1",), 0.1)

    assert reason(0.91).startswith("without a force signal")
    assert reason(0.89).startswith("the data do not fix")
    # the core's weight: the rest of d on the nip damping (not in the core)
    names = SCALE_NAMES + ["nip_damping_Ns_per_m", "relaxation_fraction"]
    for w, says in ((0.31, True), (0.29, False)):
        d = np.concatenate([math.sqrt(w) * s, [math.sqrt(1 - w), 0.0]])
        assert I._reason(names, d, 0.01, ("x1", "x2"), 0.1).startswith("without a force") is says
    # the damping is not in the core: a d along the dampings only is no mass scale
    dn = ["damping1_Ns_per_m", "damping2_Ns_per_m", "nip_damping_Ns_per_m"]
    assert "mass scale" not in I._reason(dn, np.ones(3) / math.sqrt(3), 0.01, ("force",), 0.1)
    # nothing of the scale among the names
    assert I._reason(["relaxation_fraction"], np.ones(1), 0.01, ("x1",), 0.1).startswith("the data do not fix")


ROLL2 = ("without a roll-2 signal (x2, y or a2) the roll mode and the nip mode mix in x1: roll 2's mass, stiffness "
         "and damping show only through the modes' frequencies and damping")
SPLIT = "the records fix the damping of each mode, not how it splits between the roll supports and the nip"


def test_roll2_unseen_at_its_edge():
    names = ["mass2_kg", "relaxation_fraction"]
    for w, says in ((0.51, True), (0.49, False)):
        d = np.array([math.sqrt(w), math.sqrt(1 - w)])
        assert (ROLL2 in I._reason(names, d, 0.01, ("x1", "force"), 0.1)) is says
    d = np.array([math.sqrt(0.51), math.sqrt(0.49)])
    for q in ("x2", "y", "a2", "v2"):
        assert ROLL2 not in I._reason(names, d, 0.01, ("x1", q), 0.1)
    # the three of roll 2 count together
    names = ["mass2_kg", "stiffness2_N_per_m", "damping2_Ns_per_m", "mass1_kg"]
    d = np.array([0.42, 0.42, 0.42, math.sqrt(1 - 3 * 0.42 ** 2)])        # roll 2's weight 0.53
    assert ROLL2 in I._reason(names, d, 0.01, ("force",), 0.1)
    d = np.array([0.4, 0.4, 0.4, math.sqrt(1 - 3 * 0.4 ** 2)])            # 0.48
    assert ROLL2 not in I._reason(names, d, 0.01, ("force",), 0.1)


def test_damping_split_at_its_edge():
    names = ["damping1_Ns_per_m", "nip_damping_Ns_per_m", "relaxation_fraction"]
    for w, says in ((0.81, True), (0.79, False)):
        d = np.array([math.sqrt(w / 2), math.sqrt(w / 2), math.sqrt(1 - w)])
        assert (SPLIT in I._reason(names, d, 0.01, ("x1", "x2"), 0.1)) is says
    # several degeneracies: joined by "; ", the combination last
    names = ["damping2_Ns_per_m", "relaxation_fraction"]
    r = I._reason(names, np.array([0.95, math.sqrt(1 - 0.95 ** 2)]), 0.0123, ("x1",), 0.1)
    assert r == ROLL2 + "; " + SPLIT + "; the data do not fix the combination 0.95·ln damping2_Ns_per_m " \
                                       "+0.31·ln relaxation_fraction (singular value 0.012 of the largest)"


def test_direction_text():
    assert I._direction_text(["a", "b", "c"], np.array([-0.2, 0.95, 0.099])) == "0.95·ln b −0.20·ln a"
    assert I._direction_text(["a", "b"], np.array([0.1, -0.7])) == "−0.70·ln b +0.10·ln a"


def test_determined_combinations():
    """Half-width 1.96/s ≤ 0.1 kept (s = 19.6 and 20), a single parameter left out."""
    v = np.column_stack([rotation([1.0, -0.9, 0.0])[:, 0], [0.0, 0.0, 1.0], rotation([1.0, 1.0, 0.04])[:, 0]])
    sv = np.array([Z95 / 0.0999, 100.0, Z95 / 0.1001])
    u = np.array([1.0, 3.0, -2.0])
    out = I.determined_combinations(sv, v, ["a", "b", "c"], u)
    assert len(out) == 1
    c = out[0]
    # (1, −0.9, 0)/1.345 = (0.743, −0.669, 0)
    assert c["text"] == "0.74·ln a − 0.67·ln b"
    d = np.array([c["coefficients"][n] for n in "abc"])
    assert np.allclose(d, np.array([1.0, -0.9, 0.0]) / math.sqrt(1.81), atol=1e-12)
    assert c["value"] == pytest.approx(d @ u, rel=1e-12)
    assert c["half_width"] == pytest.approx(0.0999, rel=1e-12)
    # a zero or negative singular value is skipped; a coefficient below 0.05 stays in the
    # value, not in the text: (1, 0.7, 0.07)/1.2227 = (0.818, 0.573, 0.057) and
    # (1, 0.7, 0.04)/1.2213 = (0.819, 0.573, 0.033)
    v2 = np.column_stack([rotation([1.0, 0.7, 0.07])[:, 0], rotation([1.0, 0.7, 0.04])[:, 0], [0, 0, 1.0]])
    out = I.determined_combinations(np.array([50.0, 50.0, 0.0]), v2, ["a", "b", "c"], u)
    assert [o["text"] for o in out] == ["0.82·ln a + 0.57·ln b + 0.06·ln c", "0.82·ln a + 0.57·ln b"]
    assert out[1]["coefficients"]["c"] == pytest.approx(0.04 / math.sqrt(1 + 0.49 + 0.0016), rel=1e-9)
    assert out[1]["value"] == pytest.approx((1.0 + 0.7 * 3.0 - 0.04 * 2.0) / math.sqrt(1.4916), rel=1e-9)
    assert I.determined_combinations(np.array([-5.0]), np.ones((1, 1)), ["a"], [0.0]) == []


def test_determined_combinations_single_parameter_edge():
    """max |d| > 0.995 counts as a single parameter (its own verdict says it)."""
    for big, kept in ((0.996, 0), (0.994, 1)):
        d = np.array([big, math.sqrt(1 - big ** 2)])
        v = np.column_stack([d, [-d[1], d[0]]])
        assert len(I.determined_combinations(np.array([100.0, 0.0]), v, ["a", "b"], [0.0, 0.0])) == kept


def test_structural_problems():
    base = NipParameters.default()                     # contact_law coefficient, hold load
    free = ["elastic_modulus_Pa", "viscoelastic_beta", "relaxation_time_s", "contact_coefficient_N_per_m3",
            "nominal_force_N", "nominal_penetration_m", "mass1_kg"]
    out = I.structural_problems(free, base, ("x1",))
    coeff = "has no effect with contact_law='coefficient' (the contact coefficient is given)"
    assert out == {"elastic_modulus_Pa": coeff, "viscoelastic_beta": coeff, "relaxation_time_s": coeff,
                   "nominal_penetration_m": "is not a fittable parameter"}
    visco = base.replace(contact_law="viscoelastic", hold="penetration")
    out = I.structural_problems(free, visco, ("x1",))
    assert out == {"contact_coefficient_N_per_m3": "has no effect with contact_law='viscoelastic' (F_U follows "
                                                   "from E, β, t_relax)",
                   "nominal_force_N": "has no effect with hold='penetration' (the load follows from the penetration)",
                   "nominal_penetration_m": "is not a fittable parameter"}


def test_default_free():
    seven = ["mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "damping1_Ns_per_m", "damping2_Ns_per_m",
             "relaxation_fraction", "contact_coefficient_N_per_m3"]
    assert I.default_free(("x1", "x2")) == seven
    assert I.default_free(["x1", "force"]) == ["mass1_kg"] + seven
    assert I.default_free(("x1",), large_amplitude=True) == ["mass1_kg"] + seven
    assert I.default_free(("y",), contact_law="viscoelastic") == seven[:-1] + ["elastic_modulus_Pa"]


def test_a_single_free_parameter():
    """One free parameter: its verdict from its one column (se = 1/|column|)."""
    col = np.zeros((10, 1))
    col[3, 0] = 4.0
    cov, sv, v, ver = I.analyse(col, np.zeros((10, 0)), ["mass1_kg"], ("x1",))
    assert cov[0, 0] == pytest.approx(1 / 16, rel=1e-14) and sv.tolist() == [4.0]
    assert ver["mass1_kg"].status == "weakly determined"                 # 1.96/4 = 0.49
    assert ver["mass1_kg"].half_width == pytest.approx(Z95 / 4, rel=1e-14)


def test_all_singular_values_below_one():
    """Scale matters only relative to the largest: s = (0.5, 0.05) gives finite half-widths
    1.96/s and the ratio 0.1 in the reason."""
    j = np.zeros((6, 2))
    j[0, 0], j[1, 1] = 0.5, 0.05
    cov, sv, v, ver = I.analyse(j, np.zeros((6, 0)), ["a", "b"], ("x1",))
    assert [ver[n].half_width for n in "ab"] == pytest.approx([Z95 / 0.5, Z95 / 0.05], rel=1e-14)
    assert ver["b"].reason.endswith("(singular value 0.1 of the largest)")
    assert np.allclose(cov, np.diag([4.0, 400.0]), rtol=1e-14)


def test_fewer_residuals_than_parameters():
    """2 residuals, 3 parameters: one direction is null (not among the 2 singular values):
    the parameter no residual sees is not determined (found by this file; mended)."""
    j = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]) * 100
    cov, sv, v, ver = I.analyse(j, np.zeros((2, 0)), ["a", "b", "c"], ("x1",))
    assert sv.tolist() == pytest.approx([200.0, 100.0], rel=1e-14) and v.shape == (3, 2)
    assert ver["c"].status == "not determined" and ver["c"].half_width == math.inf
    assert ver["a"].half_width == pytest.approx(Z95 / 100, rel=1e-14)


def test_a_zero_column_leaves_the_others_determined():
    """A column of zeros (a parameter the data do not see): exactly orthogonal columns give
    a null direction with exact zeros for the others, whose contributions are then 0."""
    j = np.zeros((5, 3))
    j[0, 0], j[2, 2] = 100.0, 300.0
    cov, sv, v, ver = I.analyse(j, np.zeros((5, 0)), ["a", "b", "c"], ("x1",))
    assert ver["b"].status == "not determined" and ver["b"].half_width == math.inf
    assert ver["a"].status == ver["c"].status == "determined"
    assert ver["a"].half_width == pytest.approx(Z95 / 100, rel=1e-14)


def test_determined_at_exactly_the_threshold():
    """h = 1.96/s = 0.1 exactly (s = 1.96/0.1 in floating point): determined (h ≤ 0.1)."""
    j = np.zeros((4, 2))
    j[0, 0], j[1, 1] = Z95 / 0.1, 1.0
    ver = I.analyse(j, np.zeros((4, 0)), ["a", "b"], ("x1",))[3]
    assert ver["a"].half_width == 0.1 and ver["a"].status == "determined"
    out = I.determined_combinations(np.array([Z95 / 0.1]), np.array([[0.8], [0.6]]), ["a", "b"], [0.0, 0.0])
    assert len(out) == 1 and out[0]["half_width"] == 0.1


def test_the_default_amplitude_in_the_text():
    d = np.array([1.0, 1.0, 1.0, 1.0, 1.5])
    ver = I.analyse(weak_along(d, SCALE_NAMES), np.zeros((40, 0)), SCALE_NAMES, ("x1", "x2"))[3]
    assert "(a limit cycle; the records reach |y|/δ0 = 0);" in ver["mass1_kg"].reason


def test_the_scale_on_one_parameter_and_exact_edges():
    """One core parameter (|s| = 1) along d is the mass scale; the weights at exactly their
    bounds (cos = 0.9 is not > 0.9; the damping weight 0.8 and the roll-2 weight 0.5 are ≥)."""
    d = np.array([0.8, 0.6])
    assert I._reason(["mass1_kg", "relaxation_fraction"], d, 0.01, ("force",), 0.1).startswith(MASS_SCALE_FORCE)
    d = np.array([0.28839159240666984, 0.8301034802432418])   # cos to (1, 1) is 0.9 in floating point
    s = np.ones(2)
    assert abs(d @ s) / (np.linalg.norm(s) * np.linalg.norm(d)) == 0.9
    assert I._reason(["mass1_kg", "mass2_kg"], d, 0.01, ("x2",), 0.1).startswith("the data do not fix")
    d = np.array([0.6184808436607272, 0.6461280415093553, math.sqrt(0.2)])      # d1² + d2² == 0.8
    assert d[0] ** 2 + d[1] ** 2 == 0.8
    assert I._reason(["damping1_Ns_per_m", "nip_damping_Ns_per_m", "relaxation_fraction"], d, 0.01, ("x2",),
                     0.1).startswith(SPLIT)
    d = np.array([0.5, 0.5, 0.5, 0.5])                                             # roll 2: 0.25 + 0.25
    assert ROLL2 in I._reason(["mass2_kg", "stiffness2_N_per_m", "relaxation_fraction", "viscoelastic_beta"], d,
                              0.01, ("x1",), 0.1)


def test_combination_signs_and_a_single_parameter_first():
    """Singular values in SVD order (descending): a single-parameter direction before a
    combination is skipped, the combination after it still reported; a column whose largest
    component is negative (and whose first is positive) is flipped."""
    v = np.column_stack([[0.0, 0.0, 1.0], [0.3, -0.9, 0.0] / np.linalg.norm([0.3, -0.9]), [1.0, 0.0, 0.0]])
    out = I.determined_combinations(np.array([200.0, 100.0, 50.0]), v, ["a", "b", "c"], [1.0, 2.0, 0.0])
    assert len(out) == 1
    c = out[0]
    assert c["text"] == "0.95·ln b − 0.32·ln a"
    assert c["coefficients"]["b"] == pytest.approx(0.9 / math.sqrt(0.9), rel=1e-12)
    assert c["coefficients"]["a"] == pytest.approx(-0.3 / math.sqrt(0.9), rel=1e-12)
    assert c["value"] == pytest.approx((-0.3 + 1.8) / math.sqrt(0.9), rel=1e-12)


def test_project_out_cut_is_relative():
    """The cut 1e-10 · max |R_ii|: a column 1e-11 of the largest (norm 1e4) is dropped, and a
    basis of tiny (norm ~1e-12) but independent columns is kept whole."""
    rng = np.random.default_rng(9)
    a, b = rng.normal(size=20), rng.normal(size=20)
    b -= a * (a @ b) / (a @ a)
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    jz = np.column_stack([1e4 * a, 1e-7 * b])
    assert np.allclose(I.project_out(b[:, None], jz), b[:, None], atol=1e-9)     # b not removed
    tiny = np.column_stack([1e-12 * a, 1e-12 * b])
    out = I.project_out(np.column_stack([a + b, a - b]), tiny)
    assert np.max(np.abs(out)) < 1e-9
