"""The equation-error start: each roll's equation of motion is linear in its m, c, k.

With both displacements measured (and the force, where recorded), every record (its first
``WINDOW_S`` after one delay) gives, after
one band mask ``B`` (``BAND_HZ``: the modes of a nip, no DC, little noise) applied alike to
every signal, and the derivatives as exact factors of the same mask (:func:`filtered_derivatives`):

    m1 x1'' + c1 x1' + k1 x1 = −(N − N0)        m2 x2'' + c2 x2' + k2 x2 = +(N − N0)

(docs/model.md eqs. (11)-(12); a linear filter commutes with the linear left sides, and the
band-pass removes N0 and the static offsets). With the force these are two linear least-
squares problems (absolute m, c, k of each roll); without it their sum is homogeneous and is
solved with mass1 held at the base (the mass scale is then not fixed, docs/calibration.md).
The nip force f = N − N0 (measured, or −(m1 x1'' + c1 x1' + k1 x1)) then gives the contact
by eq. (17), f = k_c (y − c_e y(t − τ)) + D y', linear in (k_c, k_c c_e, D); k_c gives the
contact coefficient (or modulus) through eq. (16), and under ``hold: penetration`` the
recorded mean force gives it more precisely through N0 (eq. (13)).

No simulation and no valley: one linear solve. The regressors carry band-limited noise, so
the estimates are biased by the noise (errors in variables) — a start, not the result; the
output-error fit (solver.py) removes the bias. A roll whose equation needs two of its mass,
damping and stiffness negative (one frequency fixes k − mω² and cω: the damping's sign is
the robust one) has its displacement recorded with the wrong sign: that is reported
(:attr:`EquationErrorStart.sign_problems`) and the start falls back to the base for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from ..params import ParameterError
from . import coordinates

__all__ = ["BAND_HZ", "EquationErrorStart", "equation_error_start", "filtered_derivatives", "start_vector"]

BAND_HZ = (10.0, 250.0)
#: Record used per record [s] (after its first delay): a start needs no more.
WINDOW_S = 4.0
_EDGE_S = 0.1
_MODULUS = ("contact_coefficient_N_per_m3", "elastic_modulus_Pa")


@dataclass
class EquationErrorStart:
    """values: parameter -> estimate [SI] (what the equations gave); sign_problems: signal ->
    text; notes: what was not estimated and why."""

    values: dict = field(default_factory=dict)
    sign_problems: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


def _mask(f: np.ndarray, ts: float) -> np.ndarray:
    lo, hi = BAND_HZ[0], min(BAND_HZ[1], 0.4 / ts)
    mask = np.ones_like(f)
    rise = f < 2 * lo
    mask[rise] = 0.5 - 0.5 * np.cos(np.pi * np.clip(f[rise] / (2 * lo), 0, 1))
    fall = f > hi
    mask[fall] = 0.5 + 0.5 * np.cos(np.pi * np.clip((f[fall] - hi) / (0.25 * hi), 0, 1))
    mask[f > 1.25 * hi] = 0.0
    return mask


def filtered_derivatives(x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(B x, (B x)', (B x)'') of a signal sampled at period ts [s]: one band mask B applied in
    the frequency domain (raised-cosine edges: from 0 at DC up to ``BAND_HZ[0]``·2, and over a
    quarter of the upper edge), the derivatives as the exact factors iω, −ω² of the same mask
    (no stencil error at any frequency in the band; the circular wrap reaches only the
    trimmed ends)."""
    x = np.asarray(x, dtype=float)
    n = 2 * x.size
    f = np.fft.rfftfreq(n, ts)
    spec = np.fft.rfft(x - x.mean(), n) * _mask(f, ts)
    w = 2j * np.pi * f
    return tuple(np.fft.irfft(spec * w**k, n)[:x.size] for k in range(3))


def noise_gram(size: int, ts: float) -> np.ndarray:
    """g[j, k]: covariance per sample of outputs j and k of :func:`filtered_derivatives` for
    white noise of unit variance (Σ over both sides of Re(H_j conj H_k), / n)."""
    n = 2 * size
    f = np.fft.rfftfreq(n, ts)
    w = 2j * np.pi * f
    h = np.array([_mask(f, ts) * w**k for k in range(3)])
    weight = np.full(f.size, 2.0)
    weight[0] = 1.0
    weight[-1] = 1.0
    return np.real(np.einsum("jf,kf,f->jk", h, np.conj(h), weight)) / n


def _solve_log(p, name, target, value_of):
    """The value of parameter ``name`` at which value_of(p) = target (a power law in it)."""
    v = getattr(p, name)
    for _ in range(6):
        f0 = value_of(p.replace(**{name: v}))
        f1 = value_of(p.replace(**{name: v * 1.01}))
        slope = math.log(f1 / f0) / math.log(1.01)
        step = math.log(target / f0) / slope
        v *= math.exp(max(-3.0, min(3.0, step)))
        if abs(step) < 1e-10:
            break
    return v


def _regularised(g, h, theta_b):
    """argmin θᵀGθ − 2hᵀθ + λ Σ((θ − θ_b)/θ_b)²: λ = 1e-4 of G's largest scaled eigenvalue, so
    the combinations the data fix are theirs and the rest stay at the base."""
    sc = np.abs(theta_b)
    gs = g * np.outer(sc, sc)
    lam = 1e-4 * float(np.max(np.abs(np.linalg.eigvalsh(0.5 * (gs + gs.T)))))
    d = linalg.solve(gs + lam * np.eye(sc.size), sc * h - gs @ np.sign(theta_b), assume_a="sym")
    return theta_b + sc * d


def equation_error_start(datasets, base, free) -> EquationErrorStart:
    """Start values from the equations of motion (module docstring) for records with x1 and
    x2; parameters not estimated keep the base's. The normal equations are compensated for the
    noise in the regressors (E[nᵀn] from each signal's noise level and :func:`noise_gram`:
    bias-compensated least squares) and regularised towards the base in the directions the
    records do not fix (one frequency fixes k − mω² and cω, not m and k)."""
    out = EquationErrorStart()
    recs = [d for d in datasets if "x1" in d.signals and "x2" in d.signals]
    if not recs:
        out.notes.append("no record has both x1 and x2: no equation-error start")
        return out
    with_force = all("force" in d.signals for d in recs)
    dim = 3 if with_force else 5
    gram = {i: np.zeros((dim, dim)) for i in "12"}
    rhs = {i: np.zeros(dim) for i in "12"}
    per = []
    i2, i1 = [2, 1, 0], [1, 0]
    for d in recs:
        ts = d.sample_period_s
        e = int(round(_EDGE_S / ts))
        op = d.operating_point(base)
        lag = op.delay_s / ts
        k0 = e + int(math.ceil(lag)) + 1
        if d.t_s.size < k0 + e + 64:
            continue
        size = min(d.t_s.size, k0 + e + int(round(WINDOW_S / ts)))
        sl = slice(k0, size - e)
        n = sl.stop - sl.start
        g = noise_gram(size, ts)
        s1, s2 = d.noise_estimate("x1") ** 2, d.noise_estimate("x2") ** 2
        full1 = filtered_derivatives(d.signals["x1"][:size], ts)
        full2 = filtered_derivatives(d.signals["x2"][:size], ts)
        x1 = [c[sl] for c in full1]
        x2 = [c[sl] for c in full2]
        f = filtered_derivatives(d.signals["force"][:size], ts)[0][sl] if with_force else None
        per.append((d, op, ts, lag, sl, n, g, s1, s2, full1, full2, f))
        if with_force:
            for i, x, sv, sign in (("1", x1, s1, -1.0), ("2", x2, s2, 1.0)):
                a = np.column_stack([x[2], x[1], x[0]])
                gram[i] += a.T @ a - n * sv * g[np.ix_(i2, i2)]
                rhs[i] += a.T @ (sign * f)
        else:
            a = np.column_stack([x1[1], x1[0], x2[2], x2[1], x2[0]])
            cov = np.zeros((5, 5))
            cov[:2, :2] = s1 * g[np.ix_(i1, i1)]
            cov[2:, 2:] = s2 * g[np.ix_(i2, i2)]
            gram["1"] += a.T @ a - n * cov
            rhs["1"] += a.T @ (-base.mass1_kg * x1[2]) + n * base.mass1_kg * s1 * np.array(
                [g[1, 2], g[0, 2], 0.0, 0.0, 0.0])
    if not per:
        out.notes.append("records too short for the equation-error start")
        return out
    mck_b = {i: np.array([getattr(base, f"mass{i}_kg"), getattr(base, f"damping{i}_Ns_per_m"),
                          getattr(base, f"stiffness{i}_N_per_m")]) for i in "12"}
    if with_force:
        mck = {i: _regularised(gram[i], rhs[i], mck_b[i]) for i in "12"}
    else:
        th = _regularised(gram["1"], rhs["1"], np.concatenate([mck_b["1"][1:], mck_b["2"]]))
        mck = {"1": np.array([base.mass1_kg, th[0], th[1]]), "2": th[2:]}
    for i, sig in (("1", "x1"), ("2", "x2")):
        m, c, k = (float(v) for v in mck[i])
        if sum(v < 0 for v in (m, c, k)) >= 2 and with_force:
            out.sign_problems[sig] = (
                f"the equation of motion of roll {i} needs a negative mass, damping or stiffness (m = {m:.3g} kg, "
                f"c = {c:.3g} N s/m, k = {k:.3g} N/m) to fit: {sig} appears recorded with the wrong sign (a sensor "
                f"mounted the other way; select it as TOPIC:-FIELD)")
        elif m > 0 and k > 0:
            out.values[f"mass{i}_kg"] = m
            out.values[f"stiffness{i}_N_per_m"] = k
            if c > 0:
                out.values[f"damping{i}_Ns_per_m"] = c
        else:
            out.notes.append(f"roll {i}: the equations gave m = {m:.3g} kg, c = {c:.3g} N s/m, k = {k:.3g} N/m: not used")
    if not with_force:
        out.values.pop("mass1_kg", None)
    if out.sign_problems:
        return out
    # The contact, eq. (17), from the nip force f = N − N0 (measured or from roll 1).
    kcs, ces = [], []
    m1, c1, k1 = mck["1"]
    for d, op, ts, lag, sl, n, g, s1, s2, x1, x2, f in per:
        y, yp = x1[0] - x2[0], x1[1] - x2[1]
        idx = np.arange(y.size, dtype=float)
        yt = np.interp(idx - lag, idx, y)[sl]
        a = np.column_stack([y[sl], yt, yp[sl]])
        sy = s1 + s2
        cov = sy * np.array([[g[0, 0], 0.0, g[0, 1]], [0.0, g[0, 0], 0.0], [g[1, 0], 0.0, g[1, 1]]])
        if f is None:
            f = -(m1 * x1[2] + c1 * x1[1] + k1 * x1[0])[sl]
            cxf = -s1 * np.array([m1 * g[0, 2] + c1 * g[0, 1] + k1 * g[0, 0], 0.0,
                                  m1 * g[1, 2] + c1 * g[1, 1] + k1 * g[1, 0]])
        else:
            cxf = np.zeros(3)
        gm = a.T @ a - n * cov
        try:
            kc, beta, _ = linalg.solve(gm, a.T @ f - n * cxf, assume_a="sym")
        except (linalg.LinAlgError, ValueError):
            continue
        if kc > 0 and 0 < -beta / kc < 1:
            kcs.append((op, kc))
            ces.append(-beta / kc)
    if ces:
        out.values["relaxation_fraction"] = float(np.median(ces))
    law = "contact_coefficient_N_per_m3" if base.contact_law == "coefficient" else "elastic_modulus_Pa"
    try:
        ce = out.values.get("relaxation_fraction", base.relaxation_fraction)
        if with_force and base.hold == "penetration":
            n0 = float(np.median([np.mean(p[0].signals["force"]) for p in per]))
            out.values[law] = _solve_log(per[0][1].replace(relaxation_fraction=ce), law, n0,
                                         lambda q: q.static_force_N)
        elif kcs:
            vals = [_solve_log(op.replace(relaxation_fraction=ce), law, kc, lambda q: q.nip_stiffness_N_per_m)
                    for op, kc in kcs]
            out.values[law] = float(np.exp(np.mean(np.log(vals))))
    except (ParameterError, ValueError, ZeroDivisionError, OverflowError) as exc:
        out.notes.append(f"contact: not estimated ({exc})")
    free = set(free)
    out.values = {n: v for n, v in out.values.items() if n in free}
    return out


def start_vector(base, free, ee: EquationErrorStart) -> np.ndarray:
    """Fit coordinates of the start: the equation-error values where valid, else the base's."""
    u = np.array([coordinates.to_fit(n, getattr(base, n)) for n in free])
    trial = u.copy()
    for i, n in enumerate(free):
        if n in ee.values:
            trial[i] = coordinates.to_fit(n, min(ee.values[n], 0.998) if n == "relaxation_fraction" else ee.values[n])
    try:
        coordinates.apply(base, free, trial)
    except ParameterError:
        return u
    return trial
