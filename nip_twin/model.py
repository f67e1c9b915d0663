"""The delayed nip model: contact force, equations of motion, linearisation.

State ``(x1, v1, x2, v2)`` measured from the static equilibrium (docs/model.md eqs.
(11)-(12))::

    m1 x1'' + c1 x1' + k1 x1 = −(N(t) − N0)
    m2 x2'' + c2 x2' + k2 x2 = +(N(t) − N0)

with the contact force (docs/model.md eqs. (2), (7), (8); totalled over the face width L)::

    δ = δ0 + x1 − x2,   a³ = (2 R max(δ, 0))^(3/2)
    N = L h [F_U (a³(t) − c_e a³(t − τ)) + c_nip δ'],   N := 0 if δ ≤ 0,   N := max(N, 0)

The kernels take the parameters as a packed vector ``pv`` (see :func:`pack`): a float array
of shape (NPARAM,) for one nip or (NPARAM, n) for an ensemble, so the same source serves the
scalar streaming loop (compiled by numba) and the vectorised ensemble path (numpy).
"""

from __future__ import annotations

import numpy as np

from ._jit import jit
from .params import NipParameters

__all__ = ["pack", "NPARAM", "contact_force", "rhs", "rk4_step", "linear_system", "first_order_system",
           "FLUSH_TO_ZERO"]

# Index of each entry of the packed parameter vector.
M1, M2, K1, K2, C1, C2, D0, TWO_R, FSCALE, CE, DAMP, N0 = range(12)
NPARAM = 12


def pack(params: NipParameters) -> np.ndarray:
    """Packed parameter vector for the kernels (all SI; forces totalled over the face width)."""
    p = params
    pv = np.empty(NPARAM)
    pv[M1], pv[M2] = p.mass1_kg, p.mass2_kg
    pv[K1], pv[K2] = p.stiffness1_N_per_m, p.stiffness2_N_per_m
    pv[C1], pv[C2] = p.damping1_Ns_per_m, p.damping2_Ns_per_m
    pv[D0] = p.penetration_m
    pv[TWO_R] = 2.0 * p.equivalent_radius_m
    pv[FSCALE] = p.force_scale_N_per_m3          # L h F_U
    pv[CE] = p.relaxation_fraction
    pv[DAMP] = p.nip_damping_total_Ns_per_m      # L h c_nip
    pv[N0] = p.static_force_N
    return pv


@jit
def contact_force(delta, delta_delayed, delta_rate, pv):
    """Contact force N [N] for penetration δ [m], delayed penetration δ(t−τ) [m] and rate δ' [m/s].

    Works elementwise on floats or arrays. No fractional power of a negative number is ever
    taken (``max(δ, 0)``); without contact (δ ≤ 0) the force is 0; a contact cannot pull, so
    the total is clipped at N ≥ 0 (docs/model.md eq. (8)). ``N == 0`` means contact lost.
    """
    # a³ = u^(3/2) as u·sqrt(u): the same value to rounding (≤ 1 ulp apart), and about twice
    # as fast as pow() in the compiled step loop (docs/BENCHMARKS.md).
    u = pv[TWO_R] * np.maximum(delta, 0.0)
    u_delayed = pv[TWO_R] * np.maximum(delta_delayed, 0.0)
    a3 = u * np.sqrt(u)
    a3_delayed = u_delayed * np.sqrt(u_delayed)
    force = pv[FSCALE] * (a3 - pv[CE] * a3_delayed) + pv[DAMP] * delta_rate
    return np.maximum(force, 0.0) * (delta > 0.0)


@jit
def rhs(x1, v1, x2, v2, y_delayed, pv):
    """Time derivatives (x1', v1', x2', v2') given y(t − τ) = x1(t − τ) − x2(t − τ) [m]."""
    d0 = pv[D0]
    dn = contact_force(d0 + x1 - x2, d0 + y_delayed, v1 - v2, pv) - pv[N0]
    a1 = (-pv[C1] * v1 - pv[K1] * x1 - dn) / pv[M1]
    a2 = (-pv[C2] * v2 - pv[K2] * x2 + dn) / pv[M2]
    return v1, a1, v2, a2


#: Magnitude [m, m/s] below which a state component is set to 0 after each step. A decaying
#: run otherwise ends in subnormal numbers (below 2.2e-308), each step about 30x slower
#: (measured: 10 ms -> 320 ms per 10 s simulated after ~400 s at the default point); 1e-200 m
#: is far below anything physical, and far above where products of the state turn subnormal.
FLUSH_TO_ZERO = 1e-200


@jit
def _flush(v):
    return v * (np.abs(v) >= FLUSH_TO_ZERO)


@jit
def rk4_step(x1, v1, x2, v2, yd0, ydh, yd1, dt, pv):
    """One classical RK4 step of length dt [s]; yd0, ydh, yd1 are y(t − τ) at the stage
    times t, t + dt/2, t + dt (interpolated from the history by the caller). Components
    below :data:`FLUSH_TO_ZERO` in magnitude come out as 0."""
    a1, b1, c1, e1 = rhs(x1, v1, x2, v2, yd0, pv)
    h2 = 0.5 * dt
    a2, b2, c2, e2 = rhs(x1 + h2 * a1, v1 + h2 * b1, x2 + h2 * c1, v2 + h2 * e1, ydh, pv)
    a3, b3, c3, e3 = rhs(x1 + h2 * a2, v1 + h2 * b2, x2 + h2 * c2, v2 + h2 * e2, ydh, pv)
    a4, b4, c4, e4 = rhs(x1 + dt * a3, v1 + dt * b3, x2 + dt * c3, v2 + dt * e3, yd1, pv)
    s = dt / 6.0
    return (_flush(x1 + s * (a1 + 2.0 * a2 + 2.0 * a3 + a4)),
            _flush(v1 + s * (b1 + 2.0 * b2 + 2.0 * b3 + b4)),
            _flush(x2 + s * (c1 + 2.0 * c2 + 2.0 * c3 + c4)),
            _flush(v2 + s * (e1 + 2.0 * e2 + 2.0 * e3 + e4)))


def linear_system(params: NipParameters) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Second-order linearisation ``M q'' + C q' + K q = K_tau q(t − τ)``, q = (x1, x2).

    From N − N0 ≈ k_c (y − c_e y(t−τ)) + L h c_nip y', y = x1 − x2 (docs/model.md eqs.
    (16)-(18)), with e = (1, −1): C = diag(c) + L h c_nip e eᵀ, K = diag(k) + k_c e eᵀ,
    K_tau = c_e k_c e eᵀ. Returns (M, C, K, K_tau) in SI units.
    """
    p = params
    e = np.array([1.0, -1.0])
    ee = np.outer(e, e)
    kc = p.nip_stiffness_N_per_m
    mass = np.diag([p.mass1_kg, p.mass2_kg])
    damp = np.diag([p.damping1_Ns_per_m, p.damping2_Ns_per_m]) + p.nip_damping_total_Ns_per_m * ee
    stiff = np.diag([p.stiffness1_N_per_m, p.stiffness2_N_per_m]) + kc * ee
    stiff_tau = p.relaxation_fraction * kc * ee
    return mass, damp, stiff, stiff_tau


def first_order_system(params: NipParameters) -> tuple[np.ndarray, np.ndarray]:
    """(A0, A1) of ``z' = A0 z + A1 z(t − τ)`` for z = (x1, x2, v1, v2) (docs/model.md eq. (19))."""
    mass, damp, stiff, stiff_tau = linear_system(params)
    minv = np.linalg.inv(mass)
    a0 = np.zeros((4, 4))
    a0[:2, 2:] = np.eye(2)
    a0[2:, :2] = -minv @ stiff
    a0[2:, 2:] = -minv @ damp
    a1 = np.zeros((4, 4))
    a1[2:, :2] = minv @ stiff_tau
    return a0, a1
