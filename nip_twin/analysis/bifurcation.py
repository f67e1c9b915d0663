"""Bifurcation diagrams (amplitude vs cover thickness) by simulation and by the normal form.

The paper's Figs. 3–4 plot the normal-form amplitude against s. Here each thickness is also
simulated twice with the core integrator: from a small perturbation (1 µm, constant past) and
from a large one (the critical mode at a third of δ0), so coexisting states (the hysteresis
of a subcritical Hopf point) show as two different settled amplitudes. The settled amplitude
is half the peak-to-peak range of x1 over the last ``tail_s`` seconds (the cycle has a
small mean shift of order r², from the quadratic term, which max |x1| would include).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..integrator import NipIntegrator
from ..params import NipParameters
from .normal_form import normal_form
from .stability import thickness_crossings

__all__ = ["settled_amplitude", "Diagram", "bifurcation_diagram", "unstable_cycle_amplitude", "check_normal_form"]


def settled_amplitude(params: NipParameters, start_amplitude_m: float, duration_s: float = 60.0,
                      tail_s: float = 2.0, dt_s: float = 2e-4, omega: float | None = None) -> tuple[float, float]:
    """(half peak-to-peak of x1 over the last ``tail_s`` [m], fraction of samples with contact
    lost), starting on the antisymmetric mode x1 = −x2 with x1 amplitude ``start_amplitude_m``
    at ω [rad/s] (default: the nip-mode frequency); the past is that oscillation. Sampled at
    1 kHz whatever the step."""
    if omega is None:
        omega = 2 * math.pi * params.nip_mode_frequency_Hz
    a = start_amplitude_m

    def past(theta):
        return 2 * a * np.cos(omega * theta), -2 * a * omega * np.sin(omega * theta)

    every = max(1, int(round(1e-3 / dt_s)))
    integ = NipIntegrator(params, dt_s, initial=(a, 0.0, -a, 0.0), past=past, record_every=every)
    s = integ.advance(duration_s)
    tail = s.t > duration_s - tail_s
    return _half_range(s.x1[tail]), float(np.mean(s.contact_lost))


def _half_range(x: np.ndarray) -> float:
    return float(0.5 * (np.max(x) - np.min(x)))


@dataclass
class Diagram:
    """Bifurcation diagram at one speed (SI): simulated amplitudes from a small and a large
    start, and the normal-form branches of every Hopf point in the thickness range."""

    speed_mps: float
    delay_s: float
    hold: str
    thickness_m: np.ndarray
    amplitude_small_start_m: np.ndarray
    amplitude_large_start_m: np.ndarray
    contact_lost_fraction: np.ndarray
    hopf: list            # HopfPoint per crossing
    branches: list        # (thickness array, amplitude array) per Hopf point: the normal form
    orbits: list = None   # per Hopf point: the exact branch (continuation.Branch.table() rows), or []

    def as_dict(self) -> dict:
        return {
            "speed_mps": self.speed_mps, "speed_mpm": self.speed_mps * 60, "delay_s": self.delay_s,
            "hold": self.hold,
            "thickness_m": self.thickness_m.tolist(),
            "amplitude_small_start_m": self.amplitude_small_start_m.tolist(),
            "amplitude_large_start_m": self.amplitude_large_start_m.tolist(),
            "contact_lost_fraction": self.contact_lost_fraction.tolist(),
            "hopf_points": [h.as_dict() for h in self.hopf],
            "branches": [{"thickness_m": s.tolist(), "amplitude_x1_m": a.tolist()} for s, a in self.branches],
            "orbits": [{"points": rows} for rows in (self.orbits or [])],
        }


def bifurcation_diagram(params: NipParameters, thicknesses_m, duration_s: float = 60.0,
                        progress=None, exact: bool = True) -> Diagram:
    """Simulated and normal-form amplitude of x1 vs thickness at ``params``' speed, and
    (``exact``) the exact branch of periodic orbits from each Hopf point, stable and
    unstable (:func:`.continuation.continue_branch` over the thickness range).

    progress: optional callable advanced once per simulated thickness (e.g. tqdm.update).
    """
    s_arr = np.asarray(thicknesses_m, dtype=float)
    small = np.empty_like(s_arr)
    large = np.empty_like(s_arr)
    lost = np.empty_like(s_arr)
    for i, s in enumerate(s_arr):
        q = params.replace(thickness_m=float(s))
        small[i], _ = settled_amplitude(q, 1e-6, duration_s)
        large[i], lost[i] = settled_amplitude(q, q.penetration_m / 3, duration_s)
        if progress:
            progress(1)
    lo, hi = float(s_arr.min()), float(s_arr.max())
    cross = thickness_crossings(params, lo, hi)
    hopf, branches = [], []
    edges = [lo] + [c.value for c in cross] + [hi]
    for k, c in enumerate(cross):
        hp = normal_form(params, c.value)
        hopf.append(hp)
        # the branch lives on one side, up to the neighbouring crossing
        if (hp.g1 / hp.g2) < 0:      # cycle where h > h_c, i.e. thinner than s_c
            a_, b_ = edges[k], c.value
        else:
            a_, b_ = c.value, edges[k + 2]
        ss = np.linspace(a_, b_, 80)
        amp = hp.amplitude_x1_m(ss)
        branches.append((ss, amp))
    orbits = [_exact_branch(params, hp, lo, hi) for hp in hopf] if exact else []
    return Diagram(params.speed_mps, params.delay_s, params.hold, s_arr, small, large, lost, hopf, branches,
                   orbits)


def _exact_branch(params: NipParameters, hp, lo: float, hi: float) -> list:
    """The exact branch from ``hp`` inside [lo, hi] as table rows ([] where the start fails)."""
    from .continuation import continue_branch

    if not lo < hp.critical_thickness_m < hi:
        return []
    try:
        return continue_branch(params, hp, parameter="thickness", range_=(lo, hi), max_points=80).table()
    except (ValueError, RuntimeError, np.linalg.LinAlgError):
        return []


def _mode_start(params: NipParameters, amplitude: float, omega: float, duration_s: float) -> float:
    """Settled amplitude over the last second from the critical mode at ω (step 1e-4 s)."""
    return settled_amplitude(params, amplitude, duration_s, tail_s=1.0, dt_s=1e-4, omega=omega)[0]


def unstable_cycle_amplitude(params: NipParameters, omega: float, guess_m: float, bracket=(0.5, 1.5),
                             iterations: int = 8, duration_s: float = 60.0) -> float:
    """Amplitude of x1 separating decay from escape (the unstable cycle of a subcritical Hopf
    point), by bisection on the initial amplitude of the critical mode. A start "decays" if
    after ``duration_s`` its amplitude is below a tenth of the start (below the unstable cycle
    it leaves slowly, then decays at |Re λ|; above it, it settles on a larger cycle). NaN if
    the bracket ``guess × bracket`` does not separate the two (e.g. no cycle)."""
    lo, hi = guess_m * bracket[0], guess_m * bracket[1]

    def escapes(a):
        return _mode_start(params, a, omega, duration_s) > 0.1 * a

    if escapes(lo) or not escapes(hi):
        return float("nan")
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        if escapes(mid):
            hi = mid
        else:
            lo = mid
    return math.sqrt(lo * hi)


def check_normal_form(params: NipParameters, near_thickness_m: float, distances=(0.01, 0.02, 0.05),
                      duration_s: float = 80.0, progress=None) -> dict:
    """Normal-form amplitude vs direct simulation at relative distances μ = (h − h_c)/h_c on the
    side where the cycle exists: supercritical — the settled amplitude from a start at the
    prediction; subcritical — the unstable cycle by bisection (NaN: none found)."""
    hp = normal_form(params, near_thickness_m)
    sign = 1.0 if hp.g1 / hp.g2 < 0 else -1.0        # side of h where the cycle lives
    omega = 2 * math.pi * hp.chatter_frequency_Hz
    rows = []
    for mu in distances:
        s = 1.0 / (hp.critical_inverse_thickness_per_m * (1 + sign * mu))
        q = params.replace(thickness_m=s)
        pred = float(hp.amplitude_x1_m(s))
        if hp.kind == "supercritical":
            sim = _mode_start(q, pred, omega, duration_s)
        else:
            sim = unstable_cycle_amplitude(q, omega, pred, duration_s=min(duration_s, 60.0))
        rows.append({"distance": mu, "thickness_m": s, "predicted_x1_m": pred, "simulated_x1_m": sim,
                     "relative_error": sim / pred - 1 if math.isfinite(sim) else float("nan")})
        if progress:
            progress(1)
    return {"hopf_point": hp.as_dict(), "rows": rows}
