"""What the signals determine: the scaled Jacobian, its singular values, a verdict per
parameter with the reason in words, and the default free list.

**Scaled Jacobian.** The fit's residuals are whitened (each divided by its signal's noise
std) and its coordinates are logarithms (coordinates.py), so a column of the Jacobian J is
the change of the whitened residuals per relative change of a parameter. The initial states
are nuisance parameters: their columns J_z are projected out, J_p⊥ = (I − Q Qᵀ) J_p with Q
an orthonormal basis of J_z. Then the covariance of the parameters (the parameter block of
(JᵀJ)⁻¹) is V S⁻² Vᵀ for the SVD J_p⊥ = U S Vᵀ: a small singular value is a direction in
parameter space the records do not fix, its right singular vector the combination.

**Verdict** per parameter from its 95 % half-width h = 1.96 se in fit coordinates (a
relative half-width): *determined* if h ≤ 0.1 (the interval within about ±10 %), *weakly
determined* if h ≤ 1 (within about a factor e), *not determined* beyond (or when the
direction lies in the numerical null space). The reason names the combination that carries
the parameter's variance and, where it is one of the model's known degeneracies, says which:

* **mass scale**: scaling every mass, stiffness and damping by α and the contact
  coefficient by α^{3/2} scales k_c (docs/model.md eq. (16), k_c ∝ (L h F_U)^{2/3} N0^{1/3}
  under ``hold: load``) and D by α as well: the linear response of x1, x2 is unchanged. Only
  the force signal (N − N0 = k_c (y − c_e y_τ) + D y', eq. (17), in newtons) or the
  nonlinearity (δ0 ∝ α⁻¹, seen when |y| is a fair part of δ0: a limit cycle) fixes α. The
  stability chart does not depend on α (every k_c(h) scales alike), so a fit without force
  still predicts the critical thicknesses and speed windows.
* **roll 2 unseen**: without x2, y or a2, roll 2 enters x1 only through the frequencies and
  damping of the modes, which mix the roll mode and the nip mode.
* **damping split**: the records fix each mode's damping, not how it splits between the
  roll supports (c1, c2) and the nip (c_nip).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

__all__ = ["Verdict", "determined_combinations", "DETERMINED_HALF_WIDTH", "WEAK_HALF_WIDTH", "project_out", "analyse",
           "structural_problems", "default_free", "ROLL2_SIGNALS"]

DETERMINED_HALF_WIDTH = 0.1
WEAK_HALF_WIDTH = 1.0
_Z95 = 1.959963984540054
_RCOND = 1e-10
#: A parameter's component in a right singular vector at or below this is rounding (the
#: SVD's components are accurate to a few eps): it takes no variance from that direction.
_ROUNDING = 1e-10
ROLL2_SIGNALS = ("x2", "y", "a2", "v2")
_ROLL2 = ("mass2_kg", "stiffness2_N_per_m", "damping2_Ns_per_m")
_DAMPING = ("damping1_Ns_per_m", "damping2_Ns_per_m", "nip_damping_Ns_per_m")
#: d ln(parameter) along the mass-scale direction (module docstring).
_SCALE = {"mass1_kg": 1.0, "mass2_kg": 1.0, "stiffness1_N_per_m": 1.0, "stiffness2_N_per_m": 1.0,
          "damping1_Ns_per_m": 1.0, "damping2_Ns_per_m": 1.0, "nip_damping_Ns_per_m": 1.0,
          "contact_coefficient_N_per_m3": 1.5, "elastic_modulus_Pa": 1.5}


@dataclass(frozen=True)
class Verdict:
    """status: "determined", "weakly determined" or "not determined"; half_width: 95 %
    half-width in fit coordinates (≈ relative); reason: why, in words (empty if determined)."""

    status: str
    half_width: float
    reason: str = ""

    def as_dict(self) -> dict:
        return {"status": self.status, "half_width": self.half_width, "reason": self.reason}


def project_out(jp: np.ndarray, jz: np.ndarray) -> np.ndarray:
    """J_p with the span of the nuisance columns J_z removed."""
    if jz.size == 0:
        return jp
    q, r = linalg.qr(jz, mode="economic")
    keep = np.abs(np.diag(r)) > _RCOND * max(np.abs(np.diag(r)).max(), 1e-300)
    q = q[:, keep]
    return jp - q @ (q.T @ jp)


def _direction_text(names, d) -> str:
    order = np.argsort(-np.abs(d))
    terms = [f"{'+' if d[i] >= 0 else '−'}{abs(d[i]):.2f}·ln {names[i]}" for i in order if abs(d[i]) >= 0.1]
    return " ".join(terms).lstrip("+")


def _reason(names, d, ratio, signals, max_y_over_delta0) -> str:
    names = list(names)
    known = []
    # The scale direction, compared on the masses, stiffnesses and modulus only: with the nip
    # damping held, the roll damping absorbs part of the scaling (the damping split).
    core = np.array([n in _SCALE and n not in _DAMPING for n in names])
    s = np.array([_SCALE.get(n, 0.0) for n in names]) * core
    dc = d * core
    if (np.linalg.norm(s) > 0 and np.linalg.norm(dc) ** 2 >= 0.3
            and abs(dc @ s) / (np.linalg.norm(s) * np.linalg.norm(dc)) > 0.9):
        if "force" not in signals:
            known.append("without a force signal only ratios of masses, stiffnesses and damping are fixed: "
                         "scaling all of them (and the contact coefficient by the power 3/2) leaves the linear "
                         "response unchanged; only the contact nonlinearity fixes the scale, the better the larger "
                         f"|y|/δ0 (a limit cycle; the records reach |y|/δ0 = {max_y_over_delta0:.2g})")
        else:
            known.append("the mass scale (all masses, stiffnesses and damping together) is fixed only by the "
                         "force signal, which here carries too little of it")
    w2 = d**2
    roll2 = sum(w2[i] for i, n in enumerate(names) if n in _ROLL2)
    if not any(q in signals for q in ROLL2_SIGNALS) and roll2 >= 0.5:
        known.append("without a roll-2 signal (x2, y or a2) the roll mode and the nip mode mix in x1: roll 2's "
                     "mass, stiffness and damping show only through the modes' frequencies and damping")
    if sum(w2[i] for i, n in enumerate(names) if n in _DAMPING) >= 0.8:
        known.append("the records fix the damping of each mode, not how it splits between the roll supports "
                     "and the nip")
    combo = (f"the data do not fix the combination {_direction_text(names, d)} "
             f"(singular value {ratio:.2g} of the largest)")
    return "; ".join(known + [combo])


def analyse(jp: np.ndarray, jz: np.ndarray, names, signals, max_y_over_delta0: float = 0.0, extra=None):
    """(covariance in fit coordinates, singular values, right singular vectors (columns),
    {name: Verdict}) of the whitened Jacobian columns jp (parameters) and jz (nuisance);
    ``extra``: a covariance (p, p) added to the Gauss–Newton one where every direction is
    fixed (the records' pasts, :mod:`.history_noise`; elsewhere some variance is infinite
    anyway), in the variances the verdicts read too."""
    names = list(names)
    p = len(names)
    if p == 0:
        return np.zeros((0, 0)), np.zeros(0), np.zeros((0, 0)), {}
    jpp = project_out(jp, jz)
    _, sv, vt = linalg.svd(jpp, full_matrices=False)
    v = vt.T
    smax = sv.max() if sv.size else 0.0
    ok = sv > _RCOND * smax if smax > 0 else np.zeros_like(sv, dtype=bool)
    inv2 = np.where(ok, 1.0 / np.where(ok, sv, 1.0) ** 2, np.inf)
    with np.errstate(invalid="ignore"):
        contrib = v**2 * inv2[None, :]                       # (p, p): parameter j, direction i
        contrib = np.where(np.abs(v) <= _ROUNDING, 0.0, contrib)
    var = contrib.sum(axis=1)
    # fewer residuals than parameters: the thin SVD leaves out directions no residual sees
    # (a share of the unseen space above 1e-6 of the parameter's square: far above the
    # rounding of 1 − Σ v², about eps)
    unseen = (1.0 - np.sum(v**2, axis=1) > 1e-6) if v.shape[1] < p else np.zeros(p, dtype=bool)
    var = np.where(unseen, np.inf, var)
    cov = (v[:, ok] * inv2[ok]) @ v[:, ok].T
    if extra is not None:
        extra = np.asarray(extra, dtype=float)
        if ok.all():
            cov = cov + extra
            var = np.diag(cov).copy()
    verdicts = {}
    for j, name in enumerate(names):
        half = _Z95 * math.sqrt(var[j]) if math.isfinite(var[j]) else math.inf
        if half <= DETERMINED_HALF_WIDTH:
            verdicts[name] = Verdict("determined", half)
            continue
        status = "weakly determined" if half <= WEAK_HALF_WIDTH else "not determined"
        if unseen[j]:
            # the parameter's part that no residual sees: e_j less its projection on v
            d = -(v @ v[j])
            d[j] += 1.0
            d /= np.linalg.norm(d)
            ratio = 0.0
        else:
            i = int(np.argmax(np.where(np.isfinite(contrib[j]), contrib[j], 1e300)))
            d = v[:, i]
            ratio = sv[i] / smax if smax > 0 else 0.0
        d = d * (1.0 if d[np.argmax(np.abs(d))] >= 0 else -1.0)
        verdicts[name] = Verdict(status, half, _reason(names, d, ratio, signals, max_y_over_delta0))
    return cov, sv, v, verdicts


def determined_combinations(sv, v, names, u) -> list[dict]:
    """The combinations Σ d_i ln p_i (right singular vectors of the scaled Jacobian, in fit
    coordinates) whose 95 % half-width 1.96/s_i is at most DETERMINED_HALF_WIDTH: what the
    records fix when single parameters are not (one frequency fixes k − mω² and cω of a roll,
    not m and k: a combination of ln m, ln k). Coefficients below 0.05 are dropped from the
    text, not from the value."""
    out = []
    names = list(names)
    for i, s in enumerate(np.asarray(sv)):
        if not s > 0:
            continue
        half = _Z95 / s
        if half > DETERMINED_HALF_WIDTH:
            continue
        d = v[:, i] * (1.0 if v[np.argmax(np.abs(v[:, i])), i] >= 0 else -1.0)
        if np.max(np.abs(d)) > 0.995:          # a single parameter: its own verdict says it
            continue
        terms = [f"{'+' if d[j] >= 0 else '−'} {abs(d[j]):.2f}·ln {names[j]}" for j in np.argsort(-np.abs(d))
                 if abs(d[j]) >= 0.05]
        out.append({"coefficients": {n: float(c) for n, c in zip(names, d)}, "value": float(d @ np.asarray(u)),
                    "half_width": float(half), "text": " ".join(terms).lstrip("+ ")})
    return out


def structural_problems(free, base, signals) -> dict:
    """{name: reason} for free parameters the model cannot determine from any record."""
    out = {}
    law = base.contact_law
    for n in free:
        if law == "coefficient" and n in ("elastic_modulus_Pa", "viscoelastic_beta", "relaxation_time_s"):
            out[n] = "has no effect with contact_law='coefficient' (the contact coefficient is given)"
        if law == "viscoelastic" and n == "contact_coefficient_N_per_m3":
            out[n] = "has no effect with contact_law='viscoelastic' (F_U follows from E, β, t_relax)"
        if n == "nominal_force_N" and base.hold == "penetration":
            out[n] = "has no effect with hold='penetration' (the load follows from the penetration)"
        if n == "nominal_penetration_m":
            out[n] = "is not a fittable parameter"
    return out


def default_free(signals, contact_law: str = "coefficient", large_amplitude: bool = False) -> list[str]:
    """The free parameters the given signals can determine (the union over the records).

    Any displacement, acceleration or force signal fixes the masses' ratio, the stiffnesses,
    the roll damping, c_e and the contact law's modulus relative to one mass (with x1 alone
    some only weakly: the verdicts say which); the absolute scale (mass1) needs the force, or
    a record whose vibration is a fair part of δ0 (``large_amplitude``: |y|/δ0 ≥ 0.3, a limit
    cycle), module docstring. The nip damping is left at its start value: it shifts the
    damping of the nip mode, which the roll damping also does (the damping split)."""
    signals = set(signals)
    modulus = "contact_coefficient_N_per_m3" if contact_law == "coefficient" else "elastic_modulus_Pa"
    free = ["mass2_kg", "stiffness1_N_per_m", "stiffness2_N_per_m", "damping1_Ns_per_m", "damping2_Ns_per_m",
            "relaxation_fraction", modulus]
    if "force" in signals or large_amplitude:
        free.insert(0, "mass1_kg")
    return free
