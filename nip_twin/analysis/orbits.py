"""Periodic orbits of the delayed nip (harmonic balance) and their Floquet multipliers.

The full nonlinear model (docs/model.md, :mod:`nip_twin.model`): the contact force depends
on the state only through y = x1 − x2 (δ = δ0 + y), so with P_i(σ) = m_i σ² + c_i σ + k_i the
two roll equations m_i x_i'' + c_i x_i' + k_i x_i = ∓(N − N0) give, harmonic by harmonic
(σ_k = i k ω, ω = 2π/T)::

    X1_k = −F_k / P1(σ_k),   X2_k = F_k / P2(σ_k),   F_k = harmonic k of N(t) − N0
    R_k := D(σ_k) Y_k + F_k = 0,          D = P1 P2 / (P1 + P2)           k = 0 … K

with N(t) = contact_force(δ0 + y(t), δ0 + y(t − τ), y'(t)) the project's force law (δ^(3/2),
delayed term, nip damping, contact loss δ ≤ 0 and the clip N ≥ 0). For a T-periodic orbit the
delayed state is the orbit itself shifted: harmonic k of y(t − τ) is Y_k e^{−ikωτ}, exactly.

Harmonic balance with alternating frequency–time (AFT): y = y_ref u, u(θ) = c_0 + Σ_k
(a_k cos kθ + b_k sin kθ), θ = ωt; u, u(θ − ωτ) and u_θ are sampled on M_t equidistant points,
the force is evaluated there and projected back (numpy.fft.rfft). Phase condition b_1 = 0
(y's fundamental is a cosine, a_1 ≥ 0 its amplitude). Unknowns (c without b_1, ω, parameter),
equations R/N_ref = 0 (2K + 1 real); the Jacobian is analytic (the force's partial
derivatives, zero where contact is lost) except the parameter column (central difference).
Convergence in K is geometric while the contact holds and algebraic once it is lost (the
force then has kinks): docs/analysis.md "Periodic orbits".

Floquet multipliers of an orbit: :mod:`.floquet` (Hill matrix; monodromy check).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import root

from ..params import NipParameters
from .floquet import floquet_multipliers, hopf_guesses
from .harmonic_balance import DEFAULT_HARMONICS, PARAMETER_WEIGHT, PARAMETERS, Balance, Orbit

__all__ = ["PARAMETERS", "Orbit", "Balance", "periodic_orbit", "orbit_at_amplitude", "orbit_start",
           "DEFAULT_HARMONICS"]



def _make_orbit(bal: Balance, c, omega, value, res, floquet: bool, guesses=None) -> Orbit:
    orb = Orbit(bal.constants(value)[0], bal.parameter, np.array(c, dtype=float), bal.y_ref, float(omega),
                float(res), bal.K, bal.nt)
    orb.measure()
    if floquet:
        mult, triv, lams = floquet_multipliers(orb, guesses)
        orb.multipliers, orb.trivial_multiplier, orb.exponents = mult, triv, lams
    return orb


def _resize(c, harmonics):
    out = np.zeros(2 * harmonics + 1)
    n = min(len(c), len(out))
    out[:n] = c[:n]
    return out


#: A solution of :func:`periodic_orbit` whose fundamental is below this fraction of its
#: guess's is the equilibrium, not an orbit.
EQUILIBRIUM_FRACTION = 1e-6


def periodic_orbit(params: NipParameters, guess: Orbit, *, harmonics: int | None = None, floquet: bool = True,
                   tol: float = 1e-12) -> Orbit:
    """The periodic orbit at fixed ``params`` nearest ``guess`` (an Orbit, e.g. of a nearby
    parameter), solving R(c, ω) = 0 (module docstring) with scipy.optimize.root. ``harmonics``:
    K (default: the guess's); ``floquet``: also the Floquet multipliers (Newton from the guess's
    exponents, :func:`.floquet.floquet_multipliers`).
    Raises RuntimeError if Newton does not converge, or converges onto the equilibrium (the
    balance holds at c = 0 for any ω: a fundamental below ``EQUILIBRIUM_FRACTION`` of the
    guess's is no orbit)."""
    k = guess.harmonics if harmonics is None else harmonics
    bal = Balance(params, guess.parameter, k, guess.y_ref_m, params.static_force_N,
                  getattr(params, PARAMETERS[guess.parameter]), grid=None if harmonics else guess.grid)
    value = getattr(params, bal.attr)
    omega_ref = guess.omega
    x0 = np.r_[np.delete(_resize(guess.coefficients, k), 2), 1.0]

    def fun(x):
        c = np.insert(x[:-1], 2, 0.0)
        r, jc, jw = bal.residual(c, x[-1] * omega_ref, value, jacobian=True)
        return r, np.column_stack([np.delete(jc, 2, axis=1), jw * omega_ref])

    sol = root(fun, x0, jac=True, method="hybr", options={"xtol": tol})
    res = float(np.max(np.abs(fun(sol.x)[0])))
    if not (sol.success or res < 1e-10):
        raise RuntimeError(f"periodic orbit did not converge at {bal.attr} = {value:g}: {sol.message}")
    a1, a1_guess = abs(sol.x[1]), abs(x0[1])
    if a1 < EQUILIBRIUM_FRACTION * a1_guess:
        raise RuntimeError(f"no periodic orbit near the guess at {bal.attr} = {value:g}: Newton converged onto "
                           f"the equilibrium (fundamental {a1:.3g} of the guess's {a1_guess:.3g}, in δ0)")
    guesses = guess.exponents if len(guess.exponents) else None
    return _make_orbit(bal, np.insert(sol.x[:-1], 2, 0.0), sol.x[-1] * omega_ref, value, res, floquet, guesses)


def orbit_at_amplitude(params: NipParameters, hopf, amplitude_y_ref: float, parameter: str = "thickness",
                       harmonics: int = DEFAULT_HARMONICS, floquet: bool = True, tol: float = 1e-12,
                       grid: int | None = None) -> tuple[Orbit, Balance]:
    """The orbit of the branch born at ``hopf`` (a :class:`~.normal_form.HopfPoint`) whose
    fundamental of y has amplitude ``amplitude_y_ref`` × δ0(h_c), solving for ω and the free
    parameter (start: the normal form, r = a/ratio_y_to_x1, h from r² = −g1 (h − h_c)/g2, or
    for speed the same distance in τ-phase). Returns (orbit, the Balance used)."""
    pc = params.replace(thickness_m=hopf.critical_thickness_m, speed_mps=hopf.speed_mps)
    y_ref, n_ref = pc.penetration_m, pc.static_force_N
    attr = PARAMETERS.get(parameter)
    if attr is None:
        raise ValueError(f"parameter = {parameter!r} must be one of {', '.join(PARAMETERS)}")
    p_ref = PARAMETER_WEIGHT * getattr(pc, attr)
    bal = Balance(pc, parameter, harmonics, y_ref, n_ref, p_ref, grid)
    omega_c = 2 * math.pi * hopf.chatter_frequency_Hz
    r = amplitude_y_ref * y_ref / hopf.ratio_y_to_x1
    dh = -hopf.g2 * r**2 / hopf.g1                   # h − h_c on the normal-form branch
    h = hopf.critical_inverse_thickness_per_m + dh
    value0 = 1.0 / h if parameter == "thickness" else getattr(pc, attr)
    omega0 = omega_c + hopf.g4 * r**2
    c0 = np.zeros(2 * harmonics + 1)
    c0[1] = amplitude_y_ref

    def fun(z):                                      # z = [c without b_1 and a_1, ω/ω_c, value/p_ref]
        c = np.insert(np.insert(z[:-2], 1, amplitude_y_ref), 2, 0.0)
        r_, jc, jw = bal.residual(c, z[-2] * omega_c, z[-1] * p_ref, jacobian=True)
        jp = bal.residual_dp(c, z[-2] * omega_c, z[-1] * p_ref)
        return r_, np.column_stack([np.delete(jc, [1, 2], axis=1), jw * omega_c, jp])

    z0 = np.r_[np.delete(c0, [1, 2]), omega0 / omega_c, value0 / p_ref]
    # (speed: no closed form for the distance; Newton starts from the Hopf speed)
    sol = root(fun, z0, jac=True, method="hybr", options={"xtol": tol})
    res = float(np.max(np.abs(fun(sol.x)[0])))
    if not (sol.success or res < 1e-10):
        raise RuntimeError(f"no orbit of amplitude {amplitude_y_ref:g} δ0 near the Hopf point: {sol.message}")
    c = np.insert(np.insert(sol.x[:-2], 1, amplitude_y_ref), 2, 0.0)
    if floquet:
        guesses = hopf_guesses(pc, hopf, r)
    else:
        guesses = None
    return _make_orbit(bal, c, sol.x[-2] * omega_c, sol.x[-1] * p_ref, res, floquet, guesses), bal


def orbit_start(orbit: Orbit, scale: float = 1.0):
    """(initial state, past function) for :class:`nip_twin.integrator.NipIntegrator` that puts
    the nip on ``scale`` × the orbit (deviation from the equilibrium scaled): 1 starts on the
    orbit, 0.9 just inside it, 1.1 just outside."""
    s0 = orbit.evaluate(np.array([0.0]))
    initial = tuple(scale * float(s0[k][0]) for k in ("x1", "v1", "x2", "v2"))

    def past(theta):
        v = orbit.evaluate(theta)
        return scale * v["y"], scale * v["y_rate"]

    return initial, past
