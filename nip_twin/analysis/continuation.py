"""Branches of periodic orbits by pseudo-arclength continuation (docs/analysis.md "Periodic orbits").

Unknowns x = (c without b_1, ω/ω_c, p/p_c) of the harmonic balance R(x) = 0 of
:mod:`.orbits` (2K + 1 equations, 2K + 2 unknowns; p the thickness [m] or the speed [m/s]).
From a point x_i with unit tangent t_i (J(x_i) t_i = 0, J = ∂R/∂x)::

    predictor   x̃ = x_i + Δs t_i
    corrector   R(x) = 0,   t_i · (x − x̃) = 0              (scipy.optimize.root, analytic J)
    tangent     [J(x_{i+1}); t_iᵀ] t_{i+1} = (0, …, 0, 1),  normalised

so the branch passes folds (where dp/ds = 0 the bordered matrix stays regular). Δs adapts to
the corrector's work. A fold of cycles is a sign change of the tangent's p-component between
two points; it is located by a bracketing root finder (scipy.optimize.brentq) on the step
length from the earlier point: p-component of the tangent = 0 to 1e-12 in Δs, so the fold's
parameter is exact to the corrector's tolerance (its error in the number of harmonics is
shown in docs/analysis.md).

The branch starts from the Hopf normal form: the first orbit has a small fixed amplitude of
y's fundamental (:func:`.orbits.orbit_at_amplitude`), the first tangent points to growing
amplitude. A branch that returns to zero amplitude ends there (it joins two Hopf points). Floquet exponents are tracked point to point (Newton on the Hill matrix from the
previous point's exponents, :func:`.orbits.floquet_exponents`), which makes every point's
stability cost a few milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq, root

from ..params import NipParameters
from .orbits import DEFAULT_HARMONICS, PARAMETERS, Balance, Orbit, _make_orbit, orbit_at_amplitude

__all__ = ["Fold", "Branch", "continue_branch"]


@dataclass
class Fold:
    """A fold (turning point) of the branch: the parameter is extreme there and a real Floquet
    multiplier passes +1 (stable and unstable orbits meet). ``value`` in SI (m or m/s)."""

    parameter: str
    value: float
    orbit: Orbit
    tangent_component: float          # p-component of the unit tangent at the located point

    def as_dict(self) -> dict:
        return {"parameter": self.parameter, "value": self.value, **self.orbit.as_dict()}


@dataclass
class Branch:
    """Orbits along one branch, in continuation order from the Hopf point (SI units).

    Per point: thickness_m [m], speed_mps [m/s], amplitude_x1_m / amplitude_y_m [m] and
    amplitude_force_N [N] (half peak-to-peak over the period), frequency_Hz, contact-loss
    fraction of the period, max_multiplier (largest nontrivial |μ|) and stable."""

    parameter: str
    hopf: object                       # HopfPoint the branch starts from
    orbits: list = field(default_factory=list)
    folds: list = field(default_factory=list)
    stop_reason: str = ""

    def _arr(self, name):
        return np.array([getattr(o, name) for o in self.orbits], dtype=float)

    @property
    def values(self) -> np.ndarray:
        """The continuation parameter at each point [m or m/s]."""
        return self._arr(PARAMETERS[self.parameter])

    thickness_m = property(lambda self: self._arr("thickness_m"))
    speed_mps = property(lambda self: self._arr("speed_mps"))
    amplitude_x1_m = property(lambda self: self._arr("amplitude_x1_m"))
    amplitude_y_m = property(lambda self: self._arr("amplitude_y_m"))
    amplitude_force_N = property(lambda self: self._arr("amplitude_force_N"))
    frequency_Hz = property(lambda self: self._arr("frequency_Hz"))
    contact_loss_fraction = property(lambda self: self._arr("contact_loss_fraction"))
    max_multiplier = property(lambda self: self._arr("max_multiplier"))

    @property
    def stable(self) -> np.ndarray:
        return np.array([bool(o.stable) for o in self.orbits])

    def at(self, value: float) -> list[dict]:
        """Linear interpolation of the branch at parameter ``value`` [m or m/s]: one dict per
        branch segment that passes it (several past a fold), smallest amplitude first, each with
        the keys of :meth:`table` rows; [] if the branch does not reach ``value``."""
        v = self.values
        out = []
        keys = ("thickness_m", "speed_mps", "amplitude_x1_m", "amplitude_y_m", "amplitude_force_N",
                "frequency_Hz", "contact_loss_fraction", "max_multiplier")
        cols = {k: getattr(self, k) for k in keys}
        st = self.stable
        for i in range(len(v) - 1):
            lo, hi = sorted((v[i], v[i + 1]))
            if lo <= value <= hi and hi > lo:
                w = (value - v[i]) / (v[i + 1] - v[i])
                row = {k: float((1 - w) * cols[k][i] + w * cols[k][i + 1]) for k in keys}
                row["stable"] = bool(st[i] if w < 0.5 else st[i + 1])
                out.append(row)
        return sorted(out, key=lambda r: r["amplitude_x1_m"])

    def table(self) -> list[dict]:
        """One row per orbit: thickness_m, speed_mps, amplitude_x1_m, amplitude_y_m,
        amplitude_force_N, frequency_Hz, contact_loss_fraction, max_multiplier, stable."""
        return [{"thickness_m": o.thickness_m, "speed_mps": o.speed_mps, "amplitude_x1_m": o.amplitude_x1_m,
                 "amplitude_y_m": o.amplitude_y_m, "amplitude_force_N": o.amplitude_force_N,
                 "frequency_Hz": o.frequency_Hz, "contact_loss_fraction": o.contact_loss_fraction,
                 "max_multiplier": o.max_multiplier, "stable": o.stable} for o in self.orbits]

    def as_dict(self) -> dict:
        return {"parameter": self.parameter, "hopf_point": self.hopf.as_dict(), "stop_reason": self.stop_reason,
                "points": self.table(), "folds": [f.as_dict() for f in self.folds]}


def _tangent(jac, prev):
    """Unit null vector of jac (n × (n+1)) with prev · t > 0."""
    a = np.vstack([jac, prev])
    rhs = np.zeros(a.shape[0])
    rhs[-1] = 1.0
    t = np.linalg.solve(a, rhs)
    t /= np.linalg.norm(t)
    return t if t @ prev > 0 else -t


class _Stepper:
    def __init__(self, bal: Balance, omega_ref: float, tol: float):
        self.bal, self.omega_ref, self.tol = bal, omega_ref, tol

    def correct(self, x, t, ds):
        """Corrected point from x along t by ds; (x_new, J(x_new), nfev, max |R|) or None."""
        pred = x + ds * t
        bal, om = self.bal, self.omega_ref

        def fun(z):
            c, omega, value = bal.unpack(z, om)
            return np.r_[bal.residual(c, omega, value), t @ (z - pred)]

        def jac(z):
            return np.vstack([bal.full(z, om)[1], t])

        try:
            sol = root(fun, pred, jac=jac, method="hybr", options={"xtol": self.tol})
        except (ValueError, FloatingPointError, np.linalg.LinAlgError):
            return None
        if not np.all(np.isfinite(sol.x)):
            return None
        r, j = bal.full(sol.x, om)
        if np.max(np.abs(r)) > 1e-9:
            return None
        return sol.x, j, sol.nfev, float(np.max(np.abs(r)))


def continue_branch(params: NipParameters, hopf, parameter: str = "thickness", range_=None, max_points: int = 50,
                    harmonics: int = DEFAULT_HARMONICS, step: float = 0.05, max_step: float = 0.15,
                    start_amplitude: float = 0.05, max_amplitude: float = 3.0, floquet: bool = True,
                    tol: float = 1e-12, locate_folds: bool = True, grid: int | None = None) -> Branch:
    """The branch of periodic orbits born at ``hopf`` (a :class:`~.normal_form.HopfPoint` of
    ``params``' speed and hold), continued in ``parameter`` ("thickness" at the Hopf point's
    speed, or "speed" at its critical thickness).

    range_: (lo, hi) of the parameter [m or m/s] (default ± 30 % of the Hopf value); the branch
    stops when it leaves it, after ``max_points`` orbits, or when y's amplitude exceeds
    ``max_amplitude`` × δ0. step / max_step: arclength steps (the amplitude of y is in units of
    δ0, ω relative to its Hopf value, p relative to 10 % of its Hopf value); start_amplitude: the first orbit's fundamental
    of y [δ0]; grid: AFT points per period (:class:`.orbits.Balance`). Folds are located to the
    corrector tolerance (``locate_folds``)."""
    if parameter not in PARAMETERS:
        raise ValueError(f"parameter = {parameter!r} must be one of {', '.join(PARAMETERS)}")
    if not (isinstance(max_points, int) and max_points >= 1):
        raise ValueError(f"max_points = {max_points!r} must be an integer >= 1")
    first, bal = orbit_at_amplitude(params, hopf, start_amplitude, parameter, harmonics, floquet=floquet, tol=tol,
                                    grid=grid)
    p_ref = bal.p_ref
    p_hopf = getattr(bal.base, bal.attr)
    lo, hi = (0.7 * p_hopf, 1.3 * p_hopf) if range_ is None else (float(range_[0]), float(range_[1]))
    if not lo < hi:
        raise ValueError(f"range_ = {range_!r} must be (lo, hi) with lo < hi")
    branch = Branch(parameter, hopf, [first])
    omega_ref = 2 * math.pi * hopf.chatter_frequency_Hz
    stepper = _Stepper(bal, omega_ref, tol)
    x = bal.pack_x(first.coefficients, first.omega, getattr(first.params, bal.attr), omega_ref)
    _, jac = bal.full(x, omega_ref)
    up = np.zeros(len(x))
    up[1] = 1.0                                   # growing amplitude of y's fundamental
    t = _tangent(jac, up)
    ds = step
    prev_orbit = first

    def orbit_of(z, res, guess_orbit):
        c, om, val = bal.unpack(z, omega_ref)
        guesses = guess_orbit.exponents if len(guess_orbit.exponents) else None
        return _make_orbit(bal, c, om, val, res, floquet, guesses)

    while len(branch.orbits) < max_points:
        step_out = stepper.correct(x, t, ds)
        if step_out is None or np.linalg.norm(step_out[0] - x) > 2.5 * ds:
            ds *= 0.5
            if ds < 1e-4 * step:
                branch.stop_reason = "corrector failed (step below 1e-4 of the initial step)"
                break
            continue
        x_new, jac_new, nfev, res = step_out
        t_new = _tangent(jac_new, t)
        value = x_new[-1] * p_ref
        if x_new[1] <= 0.0:
            # the fundamental passed through zero: the branch ended on another Hopf point
            branch.stop_reason = f"reached a Hopf point (zero amplitude) near {parameter} = {value:.6g}"
            break
        if not lo <= value <= hi:
            branch.stop_reason = f"left the range at {parameter} = {value:.6g}"
            break
        if locate_folds and np.sign(t_new[-1]) != np.sign(t[-1]) and t[-1] != 0:
            fold = _locate_fold(stepper, x, t, ds, orbit_of, prev_orbit, p_ref, parameter)
            if fold is not None:
                branch.folds.append(fold)
        orb = orbit_of(x_new, res, prev_orbit)
        branch.orbits.append(orb)
        prev_orbit = orb
        if orb.amplitude_y_m > max_amplitude * bal.y_ref:
            branch.stop_reason = f"amplitude of y above {max_amplitude:g} δ0"
            break
        x, t = x_new, t_new
        ds = min(max_step, ds * (1.4 if nfev <= 8 else 1.15 if nfev <= 14 else 0.7))
    else:
        branch.stop_reason = f"{max_points} points"
    return branch


def _locate_fold(stepper: _Stepper, x, t, ds, orbit_of, prev_orbit, p_ref, parameter) -> Fold | None:
    """Brent on σ ∈ (0, ds): p-component of the tangent at the point corrected from x along t."""
    cache = {}

    def g(sigma):
        out = stepper.correct(x, t, sigma)
        if out is None:
            raise RuntimeError("corrector failed inside the fold bracket")
        cache[sigma] = out
        return _tangent(out[1], t)[-1]

    try:
        g0, g1 = t[-1], g(ds)
        if np.sign(g0) == np.sign(g1):
            return None
        sigma = brentq(lambda s: t[-1] if s == 0.0 else g(s), 0.0, ds, xtol=1e-12 * ds, rtol=1e-14)
        out = cache.get(sigma) or stepper.correct(x, t, sigma)
    except RuntimeError:
        return None
    z, jac, _, res = out
    orb = orbit_of(z, res, prev_orbit)
    return Fold(parameter, float(z[-1] * p_ref), orb, float(_tangent(jac, t)[-1]))
