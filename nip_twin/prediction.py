"""The twin's prediction at one operating point: stability and the limit cycles there.

:func:`predict` (about 1-2 s) -> :class:`Prediction`: the stability of the equilibrium
(:func:`.analysis.stability.assess`) and the periodic orbits of the full model at the
current thickness s (:func:`limit_cycle_at`). The monitor (:mod:`nip_twin.monitor`) compares
the measured vibration with it; docs/monitor.md ("Prediction") explains what is reported.

The orbits come from the exact branches (:func:`.analysis.continuation.continue_branch`,
harmonic balance, docs/analysis.md "Periodic orbits"): the branch of a Hopf point in
thickness at the current speed starts on the side where its normal form puts the cycle
(r² = −g1 (h − h_c)/g2 ≥ 0, h = 1/s) and is continued towards s; the orbits where it passes
s are solved again at s itself (:func:`.analysis.orbits.periodic_orbit`, Newton at fixed s,
with their Floquet multipliers). A branch is not bounded by the neighbouring crossing (at
490 m/min, 1 mm the stable large cycle comes from the branch of the 1.238 mm Hopf point,
beyond the 1.117 mm one), so the crossings are tried nearest first, up to
:data:`MAX_BRANCHES`, until the orbits the monitor needs are found. The normal form is the
branch's start only; it is the answer only when no computed branch reaches s, and then the
number is flagged extrapolated with the reason.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Optional

from .params import NipParameters
from .signals import SIGNALS

__all__ = ["Prediction", "CycleOrbit", "CycleSearch", "predict", "limit_cycle_at", "cycle_extrapolation",
           "CHECKED_RELATIVE_DISTANCE", "MAX_BRANCHES", "BRANCH_MAX_POINTS", "BRANCH_HARMONICS"]

#: Largest |s − s_c|/s_c at which the normal form's amplitude was checked against simulation
#: (docs/analysis.md: errors −9.5 % / −12.1 % there); beyond it its number is extrapolated.
CHECKED_RELATIVE_DISTANCE = 0.05
#: Hopf points whose branches are continued to s, nearest first (each costs 0.2-0.5 s).
MAX_BRANCHES = 3
#: Orbits per branch at most; a branch that needs more has not reached s (extrapolated).
BRANCH_MAX_POINTS = 40
#: Harmonics K of the monitor's branches: the amplitude agrees with K = 32 to 3e-8 (in
#: contact) and 1e-6 (40 % contact loss), docs/analysis.md, at half the cost.
BRANCH_HARMONICS = 16
#: Largest arclength step of the monitor's branches (continuation units: δ0, 10 % of s_c).
BRANCH_MAX_STEP = 0.3


@dataclass(frozen=True)
class CycleOrbit:
    """One periodic orbit at the current point (SI): the Hopf point of its branch
    (``crossing_m``, ``kind``), amplitudes (half peak-to-peak over the period) of x1, y = x1 − x2
    and the contact force, its frequency, the fraction of the period without contact, the
    largest nontrivial Floquet multiplier |μ| and stability (all |μ| < 1)."""

    crossing_m: float
    kind: str
    amplitude_x1_m: float
    amplitude_y_m: float
    amplitude_force_N: float
    frequency_Hz: float
    contact_loss_fraction: float
    max_multiplier: float
    stable: bool

    @classmethod
    def of(cls, orbit, hopf) -> "CycleOrbit":
        return cls(hopf.critical_thickness_m, hopf.kind, float(orbit.amplitude_x1_m), float(orbit.amplitude_y_m),
                   float(orbit.amplitude_force_N), float(orbit.frequency_Hz), float(orbit.contact_loss_fraction),
                   float(orbit.max_multiplier), bool(orbit.stable))

    def same_as(self, other: "CycleOrbit") -> bool:
        return (abs(self.amplitude_x1_m / other.amplitude_x1_m - 1) < 1e-5
                and abs(self.frequency_Hz / other.frequency_Hz - 1) < 1e-6)


@dataclass
class CycleSearch:
    """What :func:`limit_cycle_at` found at s: ``orbits`` (every distinct orbit of the
    continued branches at s, smallest x1 first), ``branches`` (one line per continued branch:
    where it started, how far it got), ``normal_form`` (the nearest HopfPoint whose normal
    form has a cycle at s, and that amplitude of x1 [m]; None if none has)."""

    orbits: list = field(default_factory=list)
    branches: list = field(default_factory=list)
    normal_form: Optional[tuple] = None

    @property
    def unstable(self) -> list:
        return [o for o in self.orbits if not o.stable]

    @property
    def stable(self) -> list:
        return [o for o in self.orbits if o.stable]


def _orbits_through(params: NipParameters, branch, hopf) -> list:
    """The branch's orbits at s = params.thickness_m, solved at s from the nearer end of each
    segment that passes s (the other end if Newton fails there)."""
    from .analysis.orbits import periodic_orbit

    s, v, out = params.thickness_m, branch.values, []
    for i in range(len(v) - 1):
        if not (min(v[i], v[i + 1]) <= s <= max(v[i], v[i + 1]) and v[i] != v[i + 1]):
            continue
        a, b = branch.orbits[i], branch.orbits[i + 1]
        w = (s - v[i]) / (v[i + 1] - v[i])
        near = (1 - w) * a.amplitude_x1_m + w * b.amplitude_x1_m
        for guess in ((a, b) if w < 0.5 else (b, a)):
            try:
                orb = periodic_orbit(params, guess)
            except RuntimeError:
                continue
            # Newton at fixed s may converge to another orbit: keep it only on this segment
            if orb.stable is not None and abs(orb.amplitude_x1_m / near - 1) < 0.05:
                out.append(CycleOrbit.of(orb, hopf))
                break
    return out


def limit_cycle_at(params: NipParameters, crossings, stable: bool) -> CycleSearch:
    """The periodic orbits at the current thickness s = ``params.thickness_m`` (module docstring).

    ``crossings``: thickness values [m] of the stability-boundary crossings at this speed
    (e.g. ``[c["value"] for c in assess(params).thickness_crossings]``); ``stable``: whether
    the equilibrium is. Crossings are taken nearest first; a crossing's branch is continued
    (at most :data:`BRANCH_MAX_POINTS` orbits, range from s_c to s plus a margin of one step)
    only if its normal form has a cycle at s. The search stops when the monitor's orbits are
    found: at a stable equilibrium an unstable orbit (the threshold) and a larger stable one,
    at an unstable equilibrium a stable one; or after :data:`MAX_BRANCHES` branches.
    """
    from .analysis.continuation import continue_branch
    from .analysis.normal_form import normal_form
    from .analysis.orbits import PARAMETER_WEIGHT

    s = params.thickness_m
    found = CycleSearch()
    tried = 0
    for c in sorted((float(c) for c in crossings), key=lambda c: abs(c - s)):
        if tried >= MAX_BRANCHES:
            break
        hp = normal_form(params, c)
        amp = float(hp.amplitude_x1_m(s))
        if not math.isfinite(amp):
            continue                        # its branch starts away from s
        if found.normal_form is None:
            found.normal_form = (hp, amp)
        tried += 1
        sc = hp.critical_thickness_m
        margin = 1.5 * BRANCH_MAX_STEP * PARAMETER_WEIGHT * sc      # more than one step in s
        lo, hi = min(s, sc) - margin, max(s, sc) + margin
        where = f"branch from {sc * 1e3:.4f} mm ({hp.kind})"
        try:
            br = continue_branch(params, hp, "thickness", (lo, hi), max_points=BRANCH_MAX_POINTS,
                                 harmonics=BRANCH_HARMONICS, step=0.1, max_step=BRANCH_MAX_STEP,
                                 locate_folds=False)
        except (RuntimeError, ValueError, ArithmeticError) as exc:
            found.branches.append(f"{where}: failed to start ({exc})")
            continue
        at_s = _orbits_through(params, br, hp)
        if at_s:
            found.branches.append(f"{where}: {len(at_s)} orbit(s) at s")
        else:
            v = br.values
            found.branches.append(f"{where}: stopped at {v[-1] * 1e3:.4f} mm before reaching "
                                  f"{s * 1e3:.4f} mm ({br.stop_reason})")
        for o in at_s:
            if not any(o.same_as(q) for q in found.orbits):
                found.orbits.append(o)
        found.orbits.sort(key=lambda o: o.amplitude_x1_m)
        if stable and found.unstable and any(o.amplitude_x1_m > found.unstable[0].amplitude_x1_m
                                             for o in found.stable):
            break
        if not stable and found.stable:
            break
    return found


def cycle_extrapolation(relative_distance: float, amplitude_x1_m: float, ratio_y_to_x1: float,
                        penetration_m: float) -> str:
    """Why a normal-form cycle amplitude is an extrapolation, or "" if it is not.

    Two limits: the distance from the crossing beyond :data:`CHECKED_RELATIVE_DISTANCE`
    (the truncated normal form's error grows linearly with it), and a penetration amplitude
    |x1 − x2| (docs/model.md eq. (2): δ = δ0 + x1 − x2) at or above the static penetration δ0, where the
    rolls would separate: the Taylor expansion of (1 + u)^{3/2}, u = (x1 − x2)/δ0, behind the
    normal form only holds for |u| < 1, and the real motion loses contact first.
    """
    why = []
    if math.isfinite(relative_distance) and relative_distance > CHECKED_RELATIVE_DISTANCE:
        why.append(f"{100 * relative_distance:.1f} % from the crossing, beyond the "
                   f"{100 * CHECKED_RELATIVE_DISTANCE:g} % checked by simulation")
    y = abs(amplitude_x1_m * ratio_y_to_x1)
    if math.isfinite(y) and y >= penetration_m:
        why.append(f"x1 - x2 amplitude {y:.3e} m >= static penetration {penetration_m:.3e} m: "
                   f"contact would be lost first")
    return "; ".join(why)


@dataclass(frozen=True)
class Prediction:
    """What the twin predicts at one operating point (SI).

    cycle_*: the limit cycle that matters to the monitor at the current thickness (see
    :func:`limit_cycle_at` and docs/monitor.md "Prediction"): at a stable equilibrium the
    smallest unstable orbit (the disturbance amplitude the nip absorbs before it jumps to
    large vibration), at an unstable one the smallest stable orbit (the expected settled
    amplitude). ``cycle_kind``: "subcritical" or "supercritical", the Hopf point the orbit's
    branch starts from (at ``cycle_crossing_m``, |s − s_c|/s_c = ``cycle_relative_distance``),
    or "none"; ``cycle_amplitude_x1_m`` NaN when there is none. ``ratio_y_to_x1`` and
    ``force_per_x1_N_per_m``: the orbit's amplitudes of x1 − x2 and of the force per amplitude
    of x1 (so :meth:`cycle_amplitude` gives each signal's). ``cycle_source``: "orbit" (an exact
    periodic orbit), "normal form" (no computed branch reaches s: then
    ``cycle_extrapolated`` and the reason in ``cycle_extrapolation`` and ``cycle_meaning``) or
    "none". ``cycle_orbit_stable``: the orbit's stability (None without one);
    ``cycle_max_multiplier`` its largest nontrivial |μ|.

    stable_cycle_*: the stable cycle the nip settles on after a disturbance beyond the
    threshold (stable equilibrium: the coexisting large cycle, bistability) or grows to
    (unstable equilibrium: the cycle itself); NaN when the computed branches hold none.
    ``orbits``: every orbit found at s (:class:`CycleOrbit` as dicts, smallest first);
    ``branches``: how far each continued branch got.
    """

    speed_mps: float
    thickness_m: float
    hold: str
    stable: bool
    growth_rate_per_s: float          # Re λ of the rightmost root
    angular_frequency_rad_per_s: float  # Im λ (≥ 0)
    critical_thickness_m: float       # nearest crossing in thickness (NaN if none in range)
    chatter_frequency_Hz: float       # at that crossing
    nearest_stable_speed_mps: float
    cycle_kind: str
    cycle_meaning: str
    cycle_crossing_m: float
    cycle_relative_distance: float
    cycle_amplitude_x1_m: float
    ratio_y_to_x1: float
    force_per_x1_N_per_m: float
    compute_time_s: float = math.nan
    cycle_extrapolated: bool = False
    cycle_source: str = "normal form"
    cycle_extrapolation: str = ""
    cycle_orbit_stable: Optional[bool] = None
    cycle_max_multiplier: float = math.nan
    cycle_frequency_Hz: float = math.nan
    cycle_contact_loss_fraction: float = math.nan
    stable_cycle_amplitude_x1_m: float = math.nan
    stable_cycle_amplitude_y_m: float = math.nan
    stable_cycle_amplitude_force_N: float = math.nan
    stable_cycle_frequency_Hz: float = math.nan
    stable_cycle_contact_loss_fraction: float = math.nan
    stable_cycle_crossing_m: float = math.nan
    orbits: tuple = ()
    branches: tuple = ()

    @property
    def frequency_Hz(self) -> float:
        return self.angular_frequency_rad_per_s / (2.0 * math.pi)

    @property
    def cycle_is_threshold(self) -> bool:
        """The cycle is an unstable one at a stable equilibrium: the disturbance it absorbs."""
        if not (self.stable and math.isfinite(self.cycle_amplitude_x1_m)):
            return False
        if self.cycle_orbit_stable is not None:
            return not self.cycle_orbit_stable
        return self.cycle_kind == "subcritical"

    def signal_per_x1(self, signal: str) -> float:
        """Factor from an x1 amplitude to the amplitude of ``signal`` on the cycle."""
        if signal == "x1":
            return 1.0
        if signal == "x1_minus_x2":
            return self.ratio_y_to_x1
        if signal == "force":
            return self.force_per_x1_N_per_m
        raise ValueError(f"signal = {signal!r} is not allowed: one of {', '.join(SIGNALS)}")

    def cycle_amplitude(self, signal: str) -> float:
        """Predicted limit-cycle amplitude in the units of ``signal`` (NaN if none)."""
        return self.cycle_amplitude_x1_m * self.signal_per_x1(signal)

    def stable_cycle_amplitude(self, signal: str) -> float:
        """The stable cycle's amplitude in the units of ``signal`` (NaN if none)."""
        self.signal_per_x1(signal)
        return {"x1": self.stable_cycle_amplitude_x1_m, "x1_minus_x2": self.stable_cycle_amplitude_y_m,
                "force": self.stable_cycle_amplitude_force_N}[signal]

    def as_dict(self) -> dict:
        return asdict(self)


def _um(o: CycleOrbit) -> str:
    return f"x1 {o.amplitude_x1_m * 1e6:.1f} µm"


def _cycle_fields(params: NipParameters, stable: bool, found: CycleSearch) -> dict:
    """The cycle_* and stable_cycle_* fields of :class:`Prediction` from the search."""
    nan = math.nan
    thr = found.unstable[0] if (stable and found.unstable) else None
    big = [o for o in found.stable if thr is None or o.amplitude_x1_m > thr.amplitude_x1_m]
    big = big[0] if big else None
    main = thr or big or (found.orbits[0] if found.orbits else None)
    out = {"orbits": tuple(asdict(o) for o in found.orbits), "branches": tuple(found.branches)}
    if big is not None:
        out.update(stable_cycle_amplitude_x1_m=big.amplitude_x1_m, stable_cycle_amplitude_y_m=big.amplitude_y_m,
                   stable_cycle_amplitude_force_N=big.amplitude_force_N, stable_cycle_frequency_Hz=big.frequency_Hz,
                   stable_cycle_contact_loss_fraction=big.contact_loss_fraction,
                   stable_cycle_crossing_m=big.crossing_m)
    if main is not None:
        if main is thr:
            meaning = ("unstable cycle: the disturbance amplitude the stable nip absorbs before jumping to "
                       "large vibration")
            meaning += (f"; a stable cycle of {_um(big)} coexists (bistable)" if big is not None else
                        "; no stable cycle on the computed branches")
        elif main.stable and not stable:
            meaning = "stable cycle: the expected settled vibration amplitude"
        elif main.stable:
            meaning = ("stable cycle coexisting with the stable equilibrium; no unstable (threshold) orbit "
                       "on the computed branches")
        else:
            meaning = "unstable cycle; no stable cycle on the computed branches"
        meaning += f" (orbit of the branch from {main.crossing_m * 1e3:.4f} mm)"
        out.update(cycle_kind=main.kind, cycle_meaning=meaning, cycle_crossing_m=main.crossing_m,
                   cycle_amplitude_x1_m=main.amplitude_x1_m, ratio_y_to_x1=main.amplitude_y_m / main.amplitude_x1_m,
                   force_per_x1_N_per_m=main.amplitude_force_N / main.amplitude_x1_m, cycle_source="orbit",
                   cycle_orbit_stable=main.stable, cycle_max_multiplier=main.max_multiplier,
                   cycle_frequency_Hz=main.frequency_Hz, cycle_contact_loss_fraction=main.contact_loss_fraction)
        return out
    if found.normal_form is None:
        out.update(cycle_kind="none", cycle_meaning="no limit-cycle branch at this thickness", cycle_crossing_m=nan,
                   cycle_amplitude_x1_m=nan, ratio_y_to_x1=nan, force_per_x1_N_per_m=nan, cycle_source="none")
        return out
    hp, amp = found.normal_form
    sc = hp.critical_thickness_m
    why = "no computed branch reaches this thickness: " + "; ".join(found.branches)
    nf_why = cycle_extrapolation(abs(params.thickness_m - sc) / sc, amp, hp.ratio_y_to_x1, params.penetration_m)
    if nf_why:
        why += "; normal form " + nf_why
    out.update(cycle_kind=hp.kind, cycle_crossing_m=sc, cycle_amplitude_x1_m=amp, ratio_y_to_x1=hp.ratio_y_to_x1,
               force_per_x1_N_per_m=hp.force_per_x1_N_per_m, cycle_source="normal form",
               cycle_orbit_stable=hp.kind == "supercritical", cycle_extrapolated=True, cycle_extrapolation=why,
               cycle_meaning=f"normal-form {hp.kind} cycle of the crossing at {sc * 1e3:.4f} mm "
                             f"(EXTRAPOLATED: {why})")
    return out


def predict(params: NipParameters) -> Prediction:
    """Prediction at ``params`` (about 1-2 s: the stability assessment and one to three branches)."""
    from .analysis.stability import assess

    t0 = time.perf_counter()
    a = assess(params)
    found = limit_cycle_at(params, [c["value"] for c in a.thickness_crossings], a.stable)
    cyc = _cycle_fields(params, a.stable, found)
    sc = cyc["cycle_crossing_m"]
    dist = abs(params.thickness_m - sc) / sc if math.isfinite(sc) else math.nan
    return Prediction(
        speed_mps=params.speed_mps, thickness_m=params.thickness_m, hold=params.hold,
        stable=a.stable, growth_rate_per_s=a.rightmost_root_real_per_s,
        angular_frequency_rad_per_s=a.rightmost_root_imag_rad_per_s,
        critical_thickness_m=a.critical_thickness_m, chatter_frequency_Hz=a.chatter_frequency_Hz,
        nearest_stable_speed_mps=a.nearest_stable_speed_mps, cycle_relative_distance=dist,
        compute_time_s=time.perf_counter() - t0, **cyc)
