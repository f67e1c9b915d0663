"""The equation-error start (nip_twin/fit/equation_error.py) against closed forms: the tests
behind its mutation score (docs/RELIABILITY.md "Mutation testing").

* the band mask against its raised-cosine formula (0 at DC, 1 from 2·BAND_HZ[0] to the upper
  edge, 0 beyond 1.25 of it), and the filtered derivatives of a Gaussian-windowed tone (its
  spectrum inside the flat band) against the tone's analytic derivatives;
* the noise Gram matrix against the covariance per sample of the filter's middle outputs,
  from the filter's matrix built column by column (white noise of unit variance);
* ``_solve_log`` on a power law, ``_regularised`` against the normal equations of its
  docstring's objective solved here;
* ``equation_error_start`` on steady-state records of three tones built from the equations
  of motion (11)-(12) of docs/model.md with chosen m, c, k per roll (roll 2 through its
  transfer function 1/(k − mω² + icω)): with the force every m, c, k is recovered, without it
  every one but the mass scale (mass1 held at its true value); a roll recorded with the
  wrong sign is reported; records too short or without x2 give notes;
* ``start_vector``: the estimates where valid, the base where not;
* the noise compensation of the contact's regression over 10 seeds against the truth of a
  free vibration (with and without the force), ``noise_gram`` by Parseval on the filter's
  grid, ``_solve_log``'s step budget worked by hand, records that make the contact's solve
  fail or its c_e fall just inside or outside (0, 1), two records without the force.
No fixture (records of 1.5 s, two of 4.4 s).
"""
import math

import numpy as np
import pytest

from nip_twin.fit import equation_error as E
from nip_twin.fit.dataset import Dataset
from nip_twin.params import NipParameters

FS = 2500.0
TS = 1 / FS
BASE = NipParameters.default()


def test_constants():
    assert E.BAND_HZ == (10.0, 250.0) and E.WINDOW_S == 4.0 and E._EDGE_S == 0.1


@pytest.mark.parametrize("ts", [TS, 1 / 500.0])
def test_mask_is_the_raised_cosine(ts):
    f = np.linspace(0.0, 0.5 / ts, 2001)
    hi = min(250.0, 0.4 / ts)
    want = np.where(f < 20.0, 0.5 - 0.5 * np.cos(np.pi * f / 20.0), 1.0)
    fall = (f > hi) & (f <= 1.25 * hi)
    want[fall] = 0.5 + 0.5 * np.cos(np.pi * (f[fall] - hi) / (0.25 * hi))
    want[f > 1.25 * hi] = 0.0
    assert np.allclose(E._mask(f, ts), want, rtol=0, atol=1e-15)
    assert E._mask(np.array([0.0, 10.0, 20.0, hi, 1.125 * hi, 1.25 * hi, 1.3 * hi]), ts).tolist() == pytest.approx(
        [0.0, 0.5, 1.0, 1.0, 0.5, 0.0, 0.0], abs=1e-15)


def test_filtered_derivatives_of_a_windowed_tone():
    """x = e^{−((t − t0)/w)²} cos(ω t), 100 Hz, w = 0.1 s: its spectrum lies in 100 ± 10 Hz,
    inside the flat band, so B x = x and the derivatives are the analytic ones (to 1e-9 of
    each one's peak; the Gaussian's tails at the ends are e^{−56})."""
    t = np.arange(3000) * TS
    t0, w, om = t[-1] / 2, 0.08, 2 * np.pi * 100.0
    g = np.exp(-((t - t0) / w) ** 2)
    gp = -2 * (t - t0) / w ** 2 * g
    gpp = (4 * (t - t0) ** 2 / w ** 4 - 2 / w ** 2) * g
    x = g * np.cos(om * t)
    xp = gp * np.cos(om * t) - om * g * np.sin(om * t)
    xpp = gpp * np.cos(om * t) - 2 * om * gp * np.sin(om * t) - om ** 2 * g * np.cos(om * t)
    b0, b1, b2 = E.filtered_derivatives(x + 3.0, TS)       # a constant: removed (the mask is 0 at DC)
    for got, want in ((b0, x), (b1, xp), (b2, xpp)):
        assert got.shape == x.shape
        assert np.max(np.abs(got - want)) < 1e-9 * np.max(np.abs(want))


def test_filtered_derivatives_cut_outside_the_band():
    """A 400 Hz windowed tone (above 1.25 × 250 Hz: mask 0) is removed; a 5 Hz one (mask
    0.15 at 5 Hz, 0.35 at 8 Hz) is reduced to a third."""
    t = np.arange(3000) * TS
    g = np.exp(-((t - t[-1] / 2) / 0.15) ** 2)              # e^-16 at the ends
    b0 = E.filtered_derivatives(g * np.cos(2 * np.pi * 400.0 * t), TS)[0]
    assert np.max(np.abs(b0)) < 1e-6
    b0 = E.filtered_derivatives(g * np.cos(2 * np.pi * 5.0 * t), TS)[0]
    assert np.max(np.abs(b0)) < 0.35


def test_noise_gram_against_the_filter_matrix():
    """g[j, k] against (1/m) Σ_i Σ_l A_j[i, l] A_k[i, l] over the middle m outputs i (the
    filter's matrix A_j built from unit inputs): the covariance per sample for unit white
    noise. The middle outputs see the whole impulse response (it decays within ~0.1 s), so
    the two agree to 5.1e-8 of g's diagonal (measured; asserted at 5e-7: a filter or a Gram
    on another grid, 3·size points, is 3.7e-6 off)."""
    size = 800
    a = np.zeros((3, size, size))
    for l in range(size):
        e = np.zeros(size)
        e[l] = 1.0
        for j, col in enumerate(E.filtered_derivatives(e + 0.0, TS)):
            a[j][:, l] = col
    # mean removal makes each column's input e_l − 1/size: a tiny common part, as for noise
    mid = slice(300, 500)
    want = np.einsum("jil,kil->jk", a[:, mid, :], a[:, mid, :]) / 200
    g = E.noise_gram(size, TS)
    assert g.shape == (3, 3) and np.allclose(g, g.T, rtol=1e-12)
    for j in range(3):
        for k in range(3):
            assert abs(g[j, k] - want[j, k]) < 5e-7 * math.sqrt(g[j, j] * g[k, k]), (j, k)
    # the derivative's cross term with the value is zero (an odd factor iω): Re(H0 conj H1) = 0
    assert abs(g[0, 1]) < 1e-12 * math.sqrt(g[0, 0] * g[1, 1])
    # and (x, x'') is −(x', x'): Re(H0 conj(−ω² H0)) = −|ω H0|²
    assert g[0, 2] == pytest.approx(-g[1, 1], rel=1e-12)


def test_solve_log_on_a_power_law():
    """value_of(p) = 3 m1² (a power law in mass1): the m1 with 3 m1² = 1.2e8 is √4e7."""
    v = E._solve_log(BASE, "mass1_kg", 1.2e8, lambda q: 3.0 * q.mass1_kg ** 2)
    assert v == pytest.approx(math.sqrt(4e7), rel=1e-9)
    # a target e^10 times away (a step of 5 in ln m1): clipped at a factor e³, there in two more
    v = E._solve_log(BASE, "mass1_kg", 3.0 * (BASE.mass1_kg * math.exp(5)) ** 2, lambda q: 3.0 * q.mass1_kg ** 2)
    assert v == pytest.approx(BASE.mass1_kg * math.exp(5), rel=1e-9)
    # a law of power −0.5: a decreasing value
    v = E._solve_log(BASE, "stiffness1_N_per_m", 1e-4, lambda q: q.stiffness1_N_per_m ** -0.5)
    assert v == pytest.approx(1e8, rel=1e-9)


def test_regularised_is_its_objective_s_minimum():
    rng = np.random.default_rng(2)
    a = rng.normal(size=(50, 3)) * np.array([1.0, 1.0, 1e-2])
    g = a.T @ a
    theta_true = np.array([2.0, -3.0, 500.0])
    h = g @ theta_true
    theta_b = np.array([1.0, -1.0, 100.0])
    got = E._regularised(g, h, theta_b)
    sc = np.abs(theta_b)
    lam = 1e-4 * np.max(np.linalg.eigvalsh(g * np.outer(sc, sc)))
    # gradient of θᵀGθ − 2hᵀθ + λ Σ((θ − θ_b)/θ_b)² is zero
    want = np.linalg.solve(g + lam * np.diag(1 / theta_b ** 2), h + lam / theta_b)
    assert np.allclose(got, want, rtol=1e-9)
    # where G fixes every direction alike (scaled by θ_b), λ = 1e-4 of it: θ_true to ~1e-4
    a = rng.normal(size=(50, 3)) / np.abs(theta_b)
    g = a.T @ a
    assert np.allclose(E._regularised(g, g @ theta_true, theta_b), theta_true, rtol=1e-3)
    # and a direction G does not fix stays at the base: G = diag(1, 0) (scaled)
    got = E._regularised(np.diag([1.0, 0.0]), np.array([5.0, 0.0]), np.array([1.0, 7.0]))
    assert got == pytest.approx([5.0 / (1 + 1e-4) + 1e-4 / (1 + 1e-4), 7.0], rel=1e-12)


M1, C1, K1 = 4500.0, 2.5e4, 3.0e8
M2, C2, K2 = 5000.0, 1.0e4, 4.0e8
TONES = ((40.0, 2e-6, 0.3), (90.0, 1e-6, 1.1), (160.0, 0.5e-6, -0.4))


def analytic(n=3750):
    """{x1, x2, f: (x, x', x'')}: x1 = Σ A cos(ωt + φ); f = N − N0 = −(m1 x1'' + c1 x1' + k1 x1);
    x2 the steady state of m2 x2'' + c2 x2' + k2 x2 = f (per tone, 1/(k2 − m2ω² + i c2 ω))."""
    t = np.arange(n) * TS
    out = {q: np.zeros((3, n)) for q in ("x1", "x2", "f")}
    for hz, a, ph in TONES:
        w = 2 * np.pi * hz
        z1 = a * np.exp(1j * ph)
        zf = -(K1 - M1 * w ** 2 + 1j * C1 * w) * z1
        z2 = zf / (K2 - M2 * w ** 2 + 1j * C2 * w)
        e = np.exp(1j * w * t)
        for q, z in (("x1", z1), ("x2", z2), ("f", zf)):
            for k in range(3):
                out[q][k] += np.real(z * (1j * w) ** k * e)
    return t, out


def records(n=3750, sign1=1.0, with_force=True, noise=1e-13, sign2=1.0):
    t, a = analytic(n)
    sig = {"x1": sign1 * a["x1"][0], "x2": sign2 * a["x2"][0]}
    if with_force:
        sig["force"] = BASE.static_force_N + a["f"][0]
    return Dataset(t, sig, BASE.speed_mps, noise={q: noise * (1e9 if q == "force" else 1.0) for q in sig})


def regularised_minimum(cols, rhs, theta_b):
    """argmin |A θ − r|² + λ Σ((θ − θ_b)/θ_b)², λ = 1e-4 of the largest eigenvalue of AᵀA
    scaled by θ_b (the module docstring's objective), from the analytic signals."""
    a = np.column_stack(cols)
    g = a.T @ a
    sc = np.abs(theta_b)
    lam = 1e-4 * np.max(np.linalg.eigvalsh(g * np.outer(sc, sc)))
    return np.linalg.solve(g + lam * np.diag(1 / theta_b ** 2), a.T @ rhs + lam / theta_b)


def window(n=3750):
    """The samples the start uses: from one delay and the 0.1 s edge, to 0.1 s before the end."""
    e = int(round(0.1 / TS))
    return slice(e + int(math.ceil(BASE.delay_s / TS)) + 1, n - e)


SIX = ["mass1_kg", "damping1_Ns_per_m", "stiffness1_N_per_m", "mass2_kg", "damping2_Ns_per_m", "stiffness2_N_per_m"]


def test_the_equations_of_motion_with_the_force():
    """Each roll's (m, c, k): the regularised least squares of its equation of motion on the
    analytic signals (the band mask leaves these in-band tones unchanged in the window). The
    damping's column, c ω x ≪ k x, is weak beside m's and k's, so the start's regularisation
    pulls it towards the base's (a start, not the result); m and k are the truth's."""
    out = E.equation_error_start([records()], BASE, SIX)
    assert out.sign_problems == {} and out.notes == []
    assert set(out.values) == set(SIX)
    _, a = analytic()
    sl = window()
    for i, x, sign in (("1", a["x1"], -1.0), ("2", a["x2"], 1.0)):
        base = np.array([getattr(BASE, f"mass{i}_kg"), getattr(BASE, f"damping{i}_Ns_per_m"),
                         getattr(BASE, f"stiffness{i}_N_per_m")])
        want = regularised_minimum([x[2][sl], x[1][sl], x[0][sl]], sign * a["f"][0][sl], base)
        got = [out.values[f"mass{i}_kg"], out.values[f"damping{i}_Ns_per_m"], out.values[f"stiffness{i}_N_per_m"]]
        assert got == pytest.approx(list(want), rel=1e-3), i
    # and near the truth: the regularisation's bias on k2, 0.26 % measured, within 1 %
    assert out.values["mass1_kg"] == pytest.approx(M1, rel=1e-2)
    assert out.values["stiffness2_N_per_m"] == pytest.approx(K2, rel=1e-2)
    # names not free are dropped
    out = E.equation_error_start([records()], BASE, ["stiffness2_N_per_m"])
    assert list(out.values) == ["stiffness2_N_per_m"]


def test_the_equations_without_the_force():
    """The sum of the two equations, homogeneous, with mass1 at the base (here the truth's):
    the others recovered, mass1 not among the values."""
    base = BASE.replace(mass1_kg=M1)
    out = E.equation_error_start([records(with_force=False)], base, SIX)
    assert "mass1_kg" not in out.values
    _, a = analytic()
    sl = window()
    x1, x2 = a["x1"], a["x2"]
    theta_b = np.array([base.damping1_Ns_per_m, base.stiffness1_N_per_m, base.mass2_kg, base.damping2_Ns_per_m,
                        base.stiffness2_N_per_m])
    want = regularised_minimum([x1[1][sl], x1[0][sl], x2[2][sl], x2[1][sl], x2[0][sl]], -M1 * x1[2][sl], theta_b)
    assert [out.values[n] for n in SIX[1:]] == pytest.approx(list(want), rel=1e-3)
    assert out.values["stiffness1_N_per_m"] == pytest.approx(K1, rel=1e-2)         # 0.33 % measured


def test_a_roll_recorded_with_the_wrong_sign():
    out = E.equation_error_start([records(sign1=-1.0)], BASE, SIX)
    assert list(out.sign_problems) == ["x1"]
    text = out.sign_problems["x1"]
    assert text.startswith("the equation of motion of roll 1 needs a negative mass, damping or stiffness (m = ")
    assert text.endswith("to fit: x1 appears recorded with the wrong sign (a sensor mounted the other way; select "
                         "it as TOPIC:-FIELD)")
    assert "relaxation_fraction" not in out.values


def test_notes():
    d = records()
    one = Dataset(d.t_s, {"x1": d.signals["x1"]}, d.speed_mps)
    assert E.equation_error_start([one], BASE, SIX).notes == ["no record has both x1 and x2: no equation-error start"]
    # shorter than one delay + the edges + 64 samples
    lag = BASE.delay_s / TS
    n = int(round(0.1 / TS)) * 2 + int(math.ceil(lag)) + 1 + 63
    assert E.equation_error_start([records(n=n)], BASE, SIX).notes == ["records too short for the equation-error start"]
    assert E.equation_error_start([records(n=n + 1)], BASE, SIX).notes != ["records too short for the "
                                                                          "equation-error start"]


def test_start_vector():
    free = ["mass1_kg", "relaxation_fraction", "stiffness1_N_per_m"]
    light = BASE.replace(nominal_force_N=60.0)          # a load at which c_e = 0.998 is a valid nip
    ee = E.EquationErrorStart(values={"mass1_kg": 5000.0, "relaxation_fraction": 0.9995})
    u = E.start_vector(light, free, ee)
    assert u == pytest.approx([math.log(5000.0), math.log(0.998 / 0.002), math.log(BASE.stiffness1_N_per_m)],
                              rel=1e-12)
    ee = E.EquationErrorStart(values={"relaxation_fraction": 0.3})
    assert E.start_vector(BASE, free, ee)[1] == pytest.approx(math.log(0.3 / 0.7), rel=1e-12)
    # a value the parameters refuse (mass above its range): the base's start for all
    from nip_twin.params import SPECS

    high = next(s.high for s in SPECS if s.name == "mass1_kg")
    ee = E.EquationErrorStart(values={"mass1_kg": 10 * high, "stiffness1_N_per_m": 1e9})
    assert E.start_vector(BASE, free, ee) == pytest.approx(
        [math.log(BASE.mass1_kg), math.log(0.02 / 0.98), math.log(BASE.stiffness1_N_per_m)], rel=1e-12)


def modes(truth, amps):
    """[(λ, q)] of the linearised twin's len(amps) rightmost roots λ
    (nip_twin.analysis.stability.rightmost, docs/model.md eq. (20)), q the null vector of
    D(λ) = λ²M + λC + K − K_τ e^{−λτ} scaled to x1's amplitude amp."""
    from nip_twin.analysis.stability import rightmost
    from nip_twin.model import linear_system

    m, c, k, kt = linear_system(truth)
    out = []
    for r, amp in zip(rightmost(truth, len(amps)), amps):
        lam = complex(r.value)
        d = lam * lam * m + lam * c + k - kt * np.exp(-lam * truth.delay_s)
        q = np.linalg.svd(d)[2][-1].conj()
        assert np.abs(d @ q).max() < 1e-12 * np.abs(d).max()
        out.append((lam, q / q[0] * amp))
    return out


def free_vibration(truth, n=3750, amps=(1e-6, 0.7e-6)):
    """A free vibration of the linearised twin: the sum over its modes (λ, q) of Re(q e^{λt});
    the force from roll 1's equation of motion. Every equation the start uses holds exactly
    (the contact's eq. (17) included)."""
    t = np.arange(n) * TS
    x = np.zeros((3, 2, n))
    for lam, q in modes(truth, amps):
        for j in range(3):
            x[j] += np.real(np.outer(q * lam ** j, np.exp(lam * t)))
    f = -(truth.mass1_kg * x[2][0] + truth.damping1_Ns_per_m * x[1][0] + truth.stiffness1_N_per_m * x[0][0])
    return t, x[0], f


CONTACT = ["relaxation_fraction", "contact_coefficient_N_per_m3"]


def test_the_contact_from_a_free_vibration():
    """c_e and the contact coefficient of a twin at c_e = 0.05, 3e7 N/m³ from the base's 0.02,
    2.5e7: the contact's regression f = k_c (y − c_e y_τ) + D y' gives them (measured 4.7e-4
    and 1e-5 relative: the delayed y interpolated linearly between samples; asserted at 5e-3
    and 1e-3)."""
    truth = BASE.replace(relaxation_fraction=0.05, contact_coefficient_N_per_m3=3e7)
    t, x, f = free_vibration(truth)
    ds = Dataset(t, {"x1": x[0], "x2": x[1], "force": truth.static_force_N + f}, truth.speed_mps,
                 noise={"x1": 1e-13, "x2": 1e-13, "force": 1e-4})
    out = E.equation_error_start([ds], BASE, CONTACT)
    assert out.values["relaxation_fraction"] == pytest.approx(0.05, rel=5e-3)
    assert out.values["contact_coefficient_N_per_m3"] == pytest.approx(3e7, rel=1e-3)
    # without the force: the nip force from roll 1's equation (m1 held at the truth's)
    ds = Dataset(t, {"x1": x[0], "x2": x[1]}, truth.speed_mps, noise={"x1": 1e-13, "x2": 1e-13})
    out = E.equation_error_start([ds], BASE.replace(mass1_kg=truth.mass1_kg), CONTACT)
    assert out.values["relaxation_fraction"] == pytest.approx(0.05, rel=5e-3)          # 4.7e-4 measured
    assert out.values["contact_coefficient_N_per_m3"] == pytest.approx(3e7, rel=1e-3)  # 1.1e-5


def test_the_contact_from_the_mean_force_under_hold_penetration():
    """hold: penetration: the contact coefficient is the one whose static force N0 at the
    given δ0 is the recorded mean force (eq. (13)); under the viscoelastic law the modulus
    is the contact's parameter."""
    truth = BASE.replace(relaxation_fraction=0.05, contact_coefficient_N_per_m3=3e7)
    pen = dict(hold="penetration", nominal_penetration_m=truth.penetration_m)
    truth_pen = truth.replace(**pen)
    t, x, f = free_vibration(truth_pen)
    ds = Dataset(t, {"x1": x[0], "x2": x[1], "force": truth_pen.static_force_N + f}, truth.speed_mps,
                 noise={"x1": 1e-13, "x2": 1e-13, "force": 1e-4})
    base = BASE.replace(**pen)
    out = E.equation_error_start([ds], base, CONTACT)
    # (the mean force is N0 plus the vibration's mean, and N0 is taken at the estimated c_e:
    # 6.7e-5 off measured, 1e-3 asserted)
    assert out.values["contact_coefficient_N_per_m3"] == pytest.approx(3e7, rel=1e-3)
    visco = BASE.replace(contact_law="viscoelastic")
    t, x, f = free_vibration(visco.replace(elastic_modulus_Pa=6e6))
    ds = Dataset(t, {"x1": x[0], "x2": x[1], "force": visco.static_force_N + f}, visco.speed_mps,
                 noise={"x1": 1e-13, "x2": 1e-13, "force": 1e-4})
    out = E.equation_error_start([ds], visco, ["elastic_modulus_Pa"])
    # (its value is not asserted: this record's two rightmost roots fix c_e poorly under the
    # viscoelastic law, 4.7e-4 for 0.02, and the modulus with it, 3.8 % off)
    assert list(out.values) == ["elastic_modulus_Pa"]


def noisy_means(sigma, with_force, base, seeds=20):
    """(mean, standard error of the mean) over seeds of the estimates from the steady-state
    record with white noise σ added to x1 and x2 (declared), and the noise-free estimate."""
    free = SIX if with_force else SIX[1:]
    clean = E.equation_error_start([records(with_force=with_force)], base, free).values
    vals = []
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        d = records(with_force=with_force)
        sig = {q: v + (sigma * rng.normal(size=v.size) if q != "force" else 0.0) for q, v in d.signals.items()}
        noise = {q: (sigma if q != "force" else 1e-4) for q in sig}
        out = E.equation_error_start([Dataset(d.t_s, sig, d.speed_mps, noise=noise)], base, free).values
        vals.append([out[n] for n in free])
    vals = np.array(vals)
    return vals.mean(axis=0), vals.std(axis=0, ddof=1) / math.sqrt(seeds), np.array([clean[n] for n in free])


@pytest.mark.parametrize("with_force", [True, False])
def test_the_noise_in_the_regressors_is_compensated(with_force):
    """Noise of 0.1 µm on displacements of ~1 µm biases plain least squares (errors in
    variables: with the force, m and k 24–33 standard errors of the mean off over 20 seeds,
    measured with the compensation off, 26–33 the other way with it 1.5× too strong; without
    the force m2 and k2 13–15 off); compensated by the noise Gram (E[nᵀn] = n σ² g), every
    mean is the noise-free estimate within 5 of its standard errors (measured at most 2.6)."""
    base = BASE if with_force else BASE.replace(mass1_kg=M1)
    mean, se, clean = noisy_means(1e-7, with_force, base)
    assert np.all(np.abs(mean - clean) < 5 * se), (mean - clean) / se


def test_roll_2_recorded_with_the_wrong_sign():
    out = E.equation_error_start([records(sign2=-1.0)], BASE, SIX)
    assert list(out.sign_problems) == ["x2"]
    assert out.sign_problems["x2"].startswith("the equation of motion of roll 2 needs a negative mass")


def test_a_roll_whose_stiffness_comes_out_negative():
    """Records built with k2 < 0 (one negative of m, c, k: not a sign problem): roll 2's values
    are not used and a note says so; roll 1's are. Without the force the same for roll 1
    (mass1 held), and mass1 is never among the values."""
    global K2
    k2 = K2
    try:
        K2 = -4.0e8
        out = E.equation_error_start([records()], BASE, SIX)
        assert out.sign_problems == {}
        assert not {"mass2_kg", "stiffness2_N_per_m", "damping2_Ns_per_m"} & set(out.values)
        assert {"mass1_kg", "stiffness1_N_per_m", "damping1_Ns_per_m"} <= set(out.values)
        (note,) = [n for n in out.notes if n.startswith("roll 2")]
        assert note.startswith("roll 2: the equations gave m = ") and note.endswith(" N/m: not used")
    finally:
        K2 = k2


def test_several_records_add_their_equations():
    """Two records (the second with the tones' amplitudes doubled and the first 0.2 s
    dropped): the regularised least squares of both records' equations stacked; a record too
    short before them is skipped, not the end."""
    a_rec, b_rec = records(), records()
    _, a = analytic()
    n = 3750
    sl = window()
    b = Dataset(b_rec.t_s[:3250], {q: 2 * v[500:] for q, v in b_rec.signals.items()}, b_rec.speed_mps,
                noise=b_rec.noise)
    b.signals["force"][:] = BASE.static_force_N + 2 * a["f"][0][500:]
    short = records(n=600)
    out = E.equation_error_start([short, a_rec, b], BASE, SIX)
    sl_b = slice(sl.start, 3250 - (n - sl.stop))
    for i, x, sign in (("1", a["x1"], -1.0), ("2", a["x2"], 1.0)):
        base = np.array([getattr(BASE, f"mass{i}_kg"), getattr(BASE, f"damping{i}_Ns_per_m"),
                         getattr(BASE, f"stiffness{i}_N_per_m")])
        cols = [np.concatenate([x[k][sl], 2 * x[k][500:][sl_b]]) for k in (2, 1, 0)]
        rhs = sign * np.concatenate([a["f"][0][sl], 2 * a["f"][0][500:][sl_b]])
        want = regularised_minimum(cols, rhs, base)
        got = [out.values[f"mass{i}_kg"], out.values[f"damping{i}_Ns_per_m"], out.values[f"stiffness{i}_N_per_m"]]
        assert got == pytest.approx(list(want), rel=1e-3), i


def test_only_the_first_window_of_a_long_record():
    """A record longer than one delay + 0.1 s + WINDOW_S (4 s) + 0.1 s: only those samples
    are used (the same estimates as from the record cut there)."""
    n = 12000
    k0 = int(round(0.1 / TS)) + int(math.ceil(BASE.delay_s / TS)) + 1
    size = k0 + int(round(0.1 / TS)) + int(round(4.0 / TS))
    long = records(n=n)
    cut = Dataset(long.t_s[:size], {q: v[:size] for q, v in long.signals.items()}, long.speed_mps, noise=long.noise)
    a = E.equation_error_start([long], BASE, SIX).values
    b = E.equation_error_start([cut], BASE, SIX).values
    assert a == pytest.approx(b, rel=1e-12)
    c = Dataset(long.t_s[:size - 1], {q: v[:size - 1] for q, v in long.signals.items()}, long.speed_mps,
                noise=long.noise)
    assert E.equation_error_start([c], BASE, SIX).values != pytest.approx(a, rel=1e-12)


def test_solve_log_on_a_law_that_is_not_a_power():
    """value_of = m1² + 1e7 m1 (its log-slope varies): Newton in ln m1 needs several steps;
    the solution of m1² + 1e7 m1 = 1e11 is (−1e7 + √(1e14 + 4e11))/2."""
    want = (-1e7 + math.sqrt(1e14 + 4e11)) / 2
    v = E._solve_log(BASE, "mass1_kg", 1e11, lambda q: q.mass1_kg ** 2 + 1e7 * q.mass1_kg)
    assert v == pytest.approx(want, rel=1e-9)


def test_noise_gram_is_parseval_on_the_filter_s_grid():
    """g[j, k] = (1/N) Σ over the N = 2·size bins of the two-sided DFT (np.fft.fftfreq, every
    bin once, the mask at |f|) of Re(H_j conj H_k), H_k = B(|f|) (2πi f)^k: the per-sample
    variance of the circular filter filtered_derivatives applies on its 2·size grid (Parseval).
    At size 100 the first bin is 12.5 Hz, where the mask is 0.69: its weight counts."""
    for size in (100, 801):
        n = 2 * size
        f = np.fft.fftfreq(n, TS)
        h = np.array([E._mask(np.abs(f), TS) * (2j * np.pi * f) ** k for k in range(3)])
        want = np.array([[np.sum(np.real(h[j] * np.conj(h[k]))) / n for k in range(3)] for j in range(3)])
        g = E.noise_gram(size, TS)
        scale = np.sqrt(np.outer(np.diag(want), np.diag(want)))
        assert np.abs(g - want).max() < 1e-12 * scale.max()
        assert np.all(np.abs(g - want) <= 1e-12 * scale), size


def test_solve_log_s_budget():
    """Six Newton steps in ln v, each clipped at a factor e^±3: a target that needs a step of
    20 in ln m1 (value_of = 3 m1²) ends at e^18 of the start, not e^20 (the rule worked by
    hand: 6 × 3); downwards the same."""
    p = BASE.replace(mass1_kg=1e-3)
    v = E._solve_log(p, "mass1_kg", 3.0 * (1e-3 * math.exp(20)) ** 2, lambda q: 3.0 * q.mass1_kg ** 2)
    assert v == pytest.approx(1e-3 * math.exp(18), rel=1e-9)
    p = BASE.replace(mass1_kg=1e5)
    v = E._solve_log(p, "mass1_kg", 3.0 * (1e5 * math.exp(-20)) ** 2, lambda q: 3.0 * q.mass1_kg ** 2)
    assert v == pytest.approx(1e5 * math.exp(-18), rel=1e-9)


def test_several_records_without_the_force():
    """Without the force, two records' homogeneous equations are stacked (both records as in
    test_several_records_add_their_equations): the regularised least squares of the stack,
    mass1 held at the truth's."""
    base = BASE.replace(mass1_kg=M1)
    a_rec, b_rec = records(with_force=False), records(with_force=False)
    _, a = analytic()
    n, sl = 3750, window()
    b = Dataset(b_rec.t_s[:3250], {q: 2 * v[500:] for q, v in b_rec.signals.items()}, b_rec.speed_mps,
                noise=b_rec.noise)
    out = E.equation_error_start([a_rec, b], base, SIX)
    sl_b = slice(sl.start, 3250 - (n - sl.stop))
    x1, x2 = a["x1"], a["x2"]
    cols = [np.concatenate([x[k][sl], 2 * x[k][500:][sl_b]]) for x, k in ((x1, 1), (x1, 0), (x2, 2), (x2, 1), (x2, 0))]
    rhs = -M1 * np.concatenate([x1[2][sl], 2 * x1[2][500:][sl_b]])
    theta_b = np.array([base.damping1_Ns_per_m, base.stiffness1_N_per_m, base.mass2_kg, base.damping2_Ns_per_m,
                        base.stiffness2_N_per_m])
    want = regularised_minimum(cols, rhs, theta_b)
    assert [out.values[n] for n in SIX[1:]] == pytest.approx(list(want), rel=1e-3)


def test_roll_1_not_used_without_the_force():
    """Records built with k1 < 0 and no force: roll 1's (c, k) are not used (a note), mass1
    (held, never estimated without the force) is not among the values, roll 2's are."""
    global K1
    k1 = K1
    try:
        K1 = -3.0e8
        out = E.equation_error_start([records(with_force=False)], BASE.replace(mass1_kg=M1), SIX)
        assert out.sign_problems == {}
        assert not {"mass1_kg", "stiffness1_N_per_m", "damping1_Ns_per_m"} & set(out.values)
        assert {"mass2_kg", "stiffness2_N_per_m"} <= set(out.values)
        (note,) = [n for n in out.notes if n.startswith("roll 1")]
        assert note.startswith("roll 1: the equations gave m = 4.5e+03 kg, c = ") and note.endswith(" N/m: not used")
    finally:
        K1 = k1


def rigid_record(force, base, amp=1e-6):
    """x1 = x2 (a 90 Hz tone): no indentation, y = 0, and a noise of 1e-200 m (its variance
    0): the contact's regression is singular; the force constant (N − N0 = 0)."""
    t = np.arange(3750) * TS
    x = amp * np.cos(2 * np.pi * 90.0 * t)
    return Dataset(t, {"x1": x, "x2": x.copy(), "force": np.full(t.size, force)}, base.speed_mps,
                   noise={"x1": 1e-200, "x2": 1e-200, "force": 1e-4})


PEN = BASE.replace(hold="penetration", nominal_penetration_m=BASE.penetration_m)


def test_the_contact_where_its_regression_fails():
    """A record whose contact regression is singular gives no c_e; under hold: penetration
    the mean force still gives the contact coefficient (eq. (13)) at the base's c_e: the
    base's own coefficient for the base's N0; a mean force of −1 N (no N0 > 0 reaches it) is a
    note; and a failed record before a good one leaves the good one's c_e."""
    out = E.equation_error_start([rigid_record(PEN.static_force_N, PEN)], PEN, CONTACT)
    assert out.sign_problems == {} and out.notes == []
    assert out.values == {"contact_coefficient_N_per_m3": pytest.approx(PEN.contact_coefficient_N_per_m3, rel=1e-9)}
    out = E.equation_error_start([rigid_record(-1.0, PEN)], PEN, CONTACT)
    assert out.values == {}
    assert out.notes == ["contact: not estimated (math domain error)"]
    truth = BASE.replace(relaxation_fraction=0.05, contact_coefficient_N_per_m3=3e7)
    t, x, f = free_vibration(truth)
    good = Dataset(t, {"x1": x[0], "x2": x[1], "force": truth.static_force_N + f}, truth.speed_mps,
                   noise={"x1": 1e-13, "x2": 1e-13, "force": 1e-4})
    out = E.equation_error_start([rigid_record(truth.static_force_N, BASE, amp=1e-12), good], BASE, CONTACT)
    assert out.values["relaxation_fraction"] == pytest.approx(0.05, rel=5e-3)


def contact_record(gain, ce):
    """x1, x2: the free vibration of test_the_contact_from_a_free_vibration's twin; the force
    N0 + gain (y − ce y(t − τ)), y and y(t − τ) from its two modes analytically: a contact of
    stiffness ``gain`` [N/m] and fraction ``ce`` (no damping), whatever the rolls say."""
    truth = BASE.replace(relaxation_fraction=0.05, contact_coefficient_N_per_m3=3e7)
    t, x, _ = free_vibration(truth)
    y = np.zeros((2, t.size))
    for lam, q in modes(truth, (1e-6, 0.7e-6)):
        for i, s in enumerate((t, t - truth.delay_s)):
            y[i] += np.real((q[0] - q[1]) * np.exp(lam * s))
    assert np.abs(y[0] - (x[0] - x[1])).max() < 1e-9 * np.abs(y[0]).max()
    return Dataset(t, {"x1": x[0], "x2": x[1], "force": 1e4 + gain * (y[0] - ce * y[1])}, truth.speed_mps,
                   noise={"x1": 1e-13, "x2": 1e-13, "force": 1e-4})


@pytest.mark.parametrize("gain, ce, accepted", [(1e3, 0.95, True), (1e3, 1.05, False), (1e3, -0.05, False),
                                                (0.5, 0.95, True)])
def test_c_e_accepted_in_0_1_at_any_stiffness(gain, ce, accepted):
    """c_e = −β/k_c is kept where 0 < c_e < 1 and k_c > 0, whatever k_c's size: 0.95 is (to
    the linear interpolation of y(t − τ), 4.5e-4 measured, 1e-3 asserted), 1.05 and −0.05 are
    not, at a contact of 1e3 N/m and of 0.5 N/m."""
    out = E.equation_error_start([contact_record(gain, ce)], BASE, ["relaxation_fraction"])
    assert out.sign_problems == {}
    if accepted:
        assert out.values["relaxation_fraction"] == pytest.approx(ce, rel=1e-3)
    else:
        assert out.values == {}


def contact_noise_offsets(with_force, seeds):
    """(mean − truth) / standard error of the mean of the start's c_e and contact coefficient
    over ``seeds`` noisy copies of a free vibration of three roots (the noise test below)."""
    truth = BASE.replace(relaxation_fraction=0.05, contact_coefficient_N_per_m3=3e7)
    n, s1, s2 = (3750, 2e-7, 2e-7) if with_force else (11000, 1.5e-7, 0.0)
    t, x, f = free_vibration(truth, n=n, amps=(1e-6, 0.7e-6, 1e-6))
    base = BASE if with_force else BASE.replace(mass1_kg=truth.mass1_kg)
    vals = []
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        sig = {"x1": x[0] + s1 * rng.normal(size=n), "x2": x[1] + s2 * rng.normal(size=n)}
        noise = {"x1": s1, "x2": s2 or 1e-13}
        if with_force:
            sig["force"], noise["force"] = truth.static_force_N + f, 1e-4
        out = E.equation_error_start([Dataset(t, sig, truth.speed_mps, noise=noise)], base, CONTACT)
        assert set(out.values) == set(CONTACT), (seed, out.notes, out.sign_problems)
        vals.append([out.values[q] for q in CONTACT])
    vals = np.array(vals)
    mean, se = vals.mean(axis=0), vals.std(axis=0, ddof=1) / math.sqrt(seeds)
    return (mean - [truth.relaxation_fraction, truth.contact_coefficient_N_per_m3]) / se


@pytest.mark.parametrize("with_force", [True, False])
def test_the_noise_in_the_contact_s_regressors_is_compensated(with_force):
    """The contact's regressors y, y(t − τ), y' carry the displacements' noise (y = x1 − x2:
    variance (s1 + s2)·g), and without the force the nip force from roll 1's equation carries
    x1's (cross terms −s1 (m1 g[0, 2] + c1 g[0, 1] + k1 g[0, 0]), ...): compensated, the mean
    c_e and contact coefficient over 10 seeds are the truth's within 4 standard errors of the
    mean (measured: with the force, records of 1.5 s with σ = 0.2 µm on x1 and x2, −0.12 and
    0.002; without it, 4.4 s with 0.15 µm on x1 alone, −1.39 and 0.40). Uncompensated they are
    biased (errors in variables; measured by hand with the compensation changed): with the
    force the Gram's y term dropped puts c_e 6.3 standard errors low, the Gram's sign reversed
    13.5; without the force the cross term's sign reversed 49 high, its k1 g[0, 0] term
    reversed 5.7 low, c1 g[0, 2] for c1 g[0, 1] 115 low. The twin's third root (45 Hz, the
    rolls in phase: y = 0, no contact force) makes the rolls' equations fix m and k apart, so
    the noisy records keep their signs."""
    offset = contact_noise_offsets(with_force, 10)
    assert np.all(np.abs(offset) < 4), offset


@pytest.mark.slow
def test_the_contact_s_noise_compensation_over_120_seeds():
    """The same without the force over 120 seeds (2 s): within 4 standard errors (measured
    −0.94 and 0.57). It shows the cross term's smaller part, k1 g[0, 0] (~8 % of the y cross
    term): with it dropped c_e is 5.6 standard errors low (measured by hand), 2 in 10 seeds."""
    offset = contact_noise_offsets(False, 120)
    assert np.all(np.abs(offset) < 4), offset
