"""Hopf points and the Hopf normal form of the nip (docs/model.md section 7, eqs. (24)-(31)).

First-order form z = (x1, x2, v1, v2): z' = A0 z + A1 z(t − τ) + b G(y, y_τ), y = x1 − x2,
b = (0, 0, −1/m1, 1/m2), with the nonlinear part of the contact force (Taylor series of
(1 + u)^(3/2) = 1 + 3u/2 + 3u²/8 − u³/16 + …, u = y/δ0, A = L h F_U (2Rδ0)^(3/2))::

    G = a2 (y² − c_e y_τ²) + a3 (y³ − c_e y_τ³),   a2 = 3A/(8δ0²),   a3 = −A/(16δ0³)

Hopf point (h_c, ω_c): det Δ(iω; h) = 0, Δ(λ) = λI − A0 − A1 e^{−λτ}. With Δ(iω)q = 0,
pᵀΔ(iω) = 0, pᵀΔ'(iω)q = 1 and q_x1 = 1/2 (so that x1 ≈ z q + c.c. = r cos(ωt + φ)), the
critical amplitude obeys ż = λ(h) z + c1 z|z|², i.e. r' = g1 (h − h_c) r + g2 r³ with

    g1 = Re dλ/dh = −Re pᵀ(∂Δ/∂h)q,          g2 = Re c1,
    c1 = ½ pᵀ[C(φ,φ,φ̄) + B(φ̄,h20) + 2B(φ,h11)],
    h20(θ) = e^{2iωθ} Δ(2iω)⁻¹ B(φ,φ),   h11 = Δ(0)⁻¹ B(φ,φ̄),   φ(θ) = q e^{iωθ}

(the DDE form of Kuznetsov's first Lyapunov coefficient; B, C are the second and third
derivatives of b G at the equilibrium). r is the amplitude of x1 [m]; g1 in (1/s)/(1/m),
g2 in 1/(s m²). g2 > 0: subcritical (an unstable cycle of amplitude r on the stable side);
g2 < 0: supercritical.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import root

from ..model import first_order_system
from ..params import NipParameters, ParameterError
from .roots import characteristic_matrix, rightmost_roots

__all__ = ["HopfPoint", "HopfPointNotFound", "hopf_point", "normal_form"]


class HopfPointNotFound(RuntimeError):
    """No crossing of the imaginary axis near the given thickness."""


def _at_h(params: NipParameters, h: float) -> NipParameters:
    return params.replace(thickness_m=1.0 / h)


def _delta(params: NipParameters, lam: complex) -> np.ndarray:
    a0, a1 = first_order_system(params)
    return characteristic_matrix(lam, a0, a1, params.delay_s)


def _null(mat: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    u, s, vh = np.linalg.svd(mat)
    return vh[-1].conj(), u[:, -1].conj(), s[-1] / s[0]   # right q, left p (pᵀ M = 0), residual


@dataclass(frozen=True)
class HopfPoint:
    """A Hopf point and its normal form (SI; see the module docstring)."""

    speed_mps: float
    hold: str
    critical_inverse_thickness_per_m: float   # h_c
    critical_thickness_m: float               # s_c = 1/h_c
    chatter_frequency_Hz: float               # ω_c / 2π
    residual: float                           # σ_min/σ_max of Δ(iω_c; h_c)
    g1: float                                 # Re dλ/dh [(1/s) m]
    g2: float                                 # Re c1 [1/(s m²)]
    g4: float                                 # Im c1: frequency shift with amplitude [1/(s m²)]
    kind: str                                 # "subcritical" or "supercritical"
    unstable_side: str                        # "thinner" (h > h_c unstable) or "thicker"
    ratio_y_to_x1: float                      # |x1 − x2| amplitude / |x1| amplitude
    ratio_x2_to_x1: float
    force_per_x1_N_per_m: float               # first-harmonic force amplitude / x1 amplitude

    def amplitude_x1_m(self, thickness_m) -> np.ndarray:
        """Predicted cycle amplitude of x1 [m] at thickness s (NaN where no cycle exists)."""
        h = 1.0 / np.asarray(thickness_m, dtype=float)
        r2 = -self.g1 * (h - self.critical_inverse_thickness_per_m) / self.g2
        with np.errstate(invalid="ignore"):
            return np.where(r2 >= 0, np.sqrt(np.maximum(r2, 0.0)), np.nan)

    def as_dict(self) -> dict:
        return asdict(self)


def hopf_point(params: NipParameters, thickness_guess_m: float | None = None,
               omega_guess: float | None = None) -> tuple[float, float, float]:
    """(h_c [1/m], ω_c [rad/s], residual) of the crossing nearest the guess.

    Newton (scipy.optimize.root, hybr) on det Δ(iω; h) = 0, started from the rightmost root
    at the guess thickness, extrapolated to Re λ = 0 by the root's derivative in h.
    """
    s0 = params.thickness_m if thickness_guess_m is None else thickness_guess_m
    h0 = 1.0 / s0
    if omega_guess is None:
        q = _at_h(params, h0)
        a0, a1 = first_order_system(q)
        roots = [r for r in rightmost_roots(a0, a1, q.delay_s, count=4) if r.imag > 1.0]
        lam0 = roots[0].value
        # d lam / d h by finite difference, to step to the axis
        dh = 1e-6 * h0
        try:
            q2 = _at_h(params, h0 + dh)
        except ParameterError:          # the guess at the thinnest cover allowed: step the other way
            dh = -dh
            q2 = _at_h(params, h0 + dh)
        a0b, a1b = first_order_system(q2)
        from .roots import newton_polish

        lam1 = newton_polish(lam0, a0b, a1b, q2.delay_s).value
        dlam = (lam1 - lam0) / dh
        h_start = h0 - lam0.real / dlam.real if dlam.real != 0 else h0
        if not (0.5 * h0 < h_start < 2.0 * h0):
            h_start = h0
        omega_guess = (lam0 + dlam * (h_start - h0)).imag
        h0 = h_start

    def f(v):
        omega, h = v[0], v[1] * h0
        d = np.linalg.det(_delta(_at_h(params, h), 1j * omega))
        return [d.real / scale, d.imag / scale]

    try:
        scale = abs(np.linalg.det(_delta(_at_h(params, h0), 1j * omega_guess * 1.01))) or 1.0
        sol = root(f, [omega_guess, 1.0], method="hybr", options={"xtol": 1e-14})
        omega, h = float(sol.x[0]), float(sol.x[1] * h0)
        _, _, res = _null(_delta(_at_h(params, h), 1j * omega))
    except ParameterError:
        # the Newton iterate left the allowed thickness range: no crossing near the guess
        raise HopfPointNotFound(f"no crossing (Hopf point) found near s = {s0 * 1e3:g} mm: the search "
                                "left the allowed thickness range; search a range instead") from None
    if not sol.success and res > 1e-10:
        raise HopfPointNotFound(f"no crossing (Hopf point) found near s = {s0 * 1e3:g} mm: {sol.message}")
    return h, omega, res


def normal_form(params: NipParameters, thickness_guess_m: float | None = None) -> HopfPoint:
    """Hopf point nearest ``thickness_guess_m`` (default: the current thickness) and its
    normal-form coefficients, under the parameters' ``hold`` convention."""
    h_c, omega, res = hopf_point(params, thickness_guess_m)
    pc = _at_h(params, h_c)
    tau = pc.delay_s
    a0, a1 = first_order_system(pc)
    lam = 1j * omega
    d = characteristic_matrix(lam, a0, a1, tau)
    q, p, _ = _null(d)
    q = q / (2.0 * q[0])                              # x1 component 1/2
    dprime = np.eye(4) + tau * a1 * np.exp(-lam * tau)
    p = p / (p @ dprime @ q)                          # pᵀ Δ' q = 1

    # dΔ/dh by central differences of the linearisation (A0, A1 depend on h through k_c, c_nip)
    dh = 1e-5 * h_c
    a0p, a1p = first_order_system(_at_h(params, h_c + dh))
    a0m, a1m = first_order_system(_at_h(params, h_c - dh))
    d_delta_dh = -((a0p - a0m) + (a1p - a1m) * np.exp(-lam * tau)) / (2 * dh)
    dlam_dh = -(p @ d_delta_dh @ q)

    # Nonlinear force coefficients at the critical point
    d0 = pc.penetration_m
    big_a = pc.force_scale_N_per_m3 * (2 * pc.equivalent_radius_m * d0) ** 1.5
    a2 = 3.0 * big_a / (8.0 * d0**2)
    a3 = -big_a / (16.0 * d0**3)
    ce = pc.relaxation_fraction
    b = np.array([0.0, 0.0, -1.0 / pc.mass1_kg, 1.0 / pc.mass2_kg])
    e1 = np.exp(-lam * tau)                          # φ_y(−τ) = q_y e1
    qy = q[0] - q[1]

    def y_of(v):
        return v[0] - v[1]

    b20 = b * 2 * a2 * qy**2 * (1 - ce * e1**2)
    b11 = b * 2 * a2 * abs(qy) ** 2 * (1 - ce)
    w20 = np.linalg.solve(characteristic_matrix(2 * lam, a0, a1, tau), b20)
    w11 = np.linalg.solve(characteristic_matrix(0.0, a0, a1, tau), b11)
    c3 = b * 6 * a3 * abs(qy) ** 2 * qy * (1 - ce * e1)
    bh20 = b * 2 * a2 * np.conj(qy) * y_of(w20) * (1 - ce * e1)
    bh11 = b * 2 * a2 * qy * y_of(w11) * (1 - ce * e1)
    c1 = 0.5 * (p @ (c3 + bh20 + 2 * bh11))

    g1, g2 = float(dlam_dh.real), float(c1.real)
    kc = pc.nip_stiffness_N_per_m
    force_per_y = abs(kc * (1 - ce * e1) + lam * pc.nip_damping_total_Ns_per_m)
    amp_x1 = abs(2 * q[0])
    return HopfPoint(
        speed_mps=pc.speed_mps, hold=pc.hold,
        critical_inverse_thickness_per_m=h_c, critical_thickness_m=1.0 / h_c,
        chatter_frequency_Hz=omega / (2 * math.pi), residual=res,
        g1=g1, g2=g2, g4=float(c1.imag),
        kind="subcritical" if g2 > 0 else "supercritical",
        unstable_side="thinner" if g1 > 0 else "thicker",
        ratio_y_to_x1=abs(2 * qy) / amp_x1, ratio_x2_to_x1=abs(2 * q[1]) / amp_x1,
        force_per_x1_N_per_m=force_per_y * abs(2 * qy) / amp_x1,
    )
