"""Output-error least-squares fit of the twin to records: :func:`fit` (docs/calibration.md).

The cost is the sum of squared whitened residuals of every signal of every record,

    C(u) = Σ_runs min_z Σ_signals Σ_k ((d_k − m_k(u, z)) / σ)²,

m the twin's simulated signal (outputs.py) of a run that starts at a record's sample from
the state z with the record's own past before it (nip_twin/history.py), at the record's
operating point; u the free parameters in fit coordinates (coordinates.py); σ each signal's
measured noise floor (dataset.py). The states z are solved inside (variable projection:
Gauss–Newton on their four columns per run, to convergence at each evaluation, so that the
cost is a function of u and not of the path; the parameter Jacobian with the state columns
projected out), so ``scipy.optimize.least_squares`` (Levenberg–Marquardt, or trust-region
reflective with the parameters' ranges as bounds) works on u alone, with the Jacobian by
forward differences, step 1e-6 in u and in z/zscale. The state step matters (issue 21): a
growing record's response is curved in its state (a step of 1e-2 of zscale changes a column
by 6–10 %) and its state columns are ill conditioned (one growing mode dominates), so with
a step of 1e-3 the state gradient along a well-fixed direction had the wrong sign, the
states stopped short of their minimum and the fit 6 units above the minimum (foreign rig 3).

Why it reaches the global minimum (docs/calibration.md section 2): the start is the best
(least first-stage cost) of the equation-error start (equation_error.py), the base, and
each refined by the measured modes (start.py); the first stage is multiple shooting over
1 s segments of each record's first ``shooting_horizon_s`` (a smooth cost: valleys 1 Hz
apart); then the whole records on the coarse step — one run each where a record is at most
twice that horizon long, consecutive runs of ``final_segment_s`` from the record's own past
where it is longer (a single run of a long growing record amplifies any error along the
growing mode and has side minima in its state) — and last on the fine step with the coarse
Jacobian (a chord method; the fine step changes the model by the coarse step's truncation
error only; a quarter of ``max_step_s`` where a record shows the contact open). A run whose
simulated response has decayed below 2 % of the noise for good is simulated only up to
there plus 0.5 s; after it the model is the rest value. Each signal is whitened by its
measured out-of-band floor (dataset.py), lowered to the residual's floor in the same band
where that is lower (the harmonics of a contact that opens are in the model, not noise).
The residual check afterwards (``EXPLAINED_RATIO``) says whether the minimum explains the
data, the Gauss–Newton decrement (``STOPPED_SHORT``) whether the fit reached it; where the
contact opens before a run starts from the record's past, no parameter is called
determined (docs/calibration.md section 3).
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy import optimize

from ..history import history_from_record
from ..integrator import DEFAULT_DT_S
from ..params import NipParameters
from . import coordinates
from .dataset import Dataset, FitError
from .equation_error import EquationErrorStart, equation_error_start, start_vector
from .identifiability import (_SCALE, _Z95, WEAK_HALF_WIDTH, Verdict, analyse, default_free, determined_combinations,
                             structural_problems)
from .history_noise import past_noise_covariance
from .problem import Problem, residual_floors
from .result import FitResult, consistent
from .start import modal_start

__all__ = ["fit", "EXPLAINED_RATIO", "STOPPED_SHORT"]

#: A signal whose residual RMS exceeds this multiple of its measured noise floor is not
#: explained by the fit (no verdict is then given). Explained fits measured 0.99–1.01
#: (docs/calibration.md section 5); a foreign rig left at 1.10 had 1 of 8 intervals right.
EXPLAINED_RATIO = 1.05
#: A fit whose Gauss–Newton decrement (½ the squared length of its next step in standard
#: errors, in the directions the records fix) exceeds this has not reached its minimum: no
#: parameter is then called determined (docs/calibration.md section 3).
STOPPED_SHORT = 0.5
#: The residual's out-of-band floor replaces a record's where it is lower by this fraction
#: (the floor's own spread is ~1-2 % on seconds of record at 2.5 kHz).
REFLOOR = 0.05
#: Where a record shows the contact open, the last stage's step is max_step_s over this.
CONTACT_LOSS_STEP_FACTOR = 4
_FINE_NFEV = 10
_STAGE_TOL = 1e-5
#: |y|/δ0 from which a record shows the contact nonlinearity well (the default free list
#: then includes the mass scale); below NO_SCALE a fit without force refuses the scale.
LARGE_AMPLITUDE = 0.3
NO_SCALE = 0.02


def _contact_lost(d, op, noise) -> np.ndarray:
    """Samples where the record shows the contact open: the force within 3 σ of zero, or
    x1 − x2 below −δ0 by 3 σ of the displacements (bool, per sample)."""
    lost = np.zeros(d.t_s.size, dtype=bool)
    if "force" in d.signals:
        lost |= d.signals["force"] <= 3.0 * noise["force"]
    y = d.signals.get("y")
    if y is None and "x1" in d.signals and "x2" in d.signals:
        y, sy = d.signals["x1"] - d.signals["x2"], math.hypot(noise["x1"], noise["x2"])
    elif y is not None:
        sy = noise["y"]
    if y is not None:
        lost |= y <= -op.penetration_m + 3.0 * sy
    return lost


def _max_y_over_delta0(datasets, ops) -> float:
    best = 0.0
    for d, p in zip(datasets, ops):
        s = d.signals
        if "y" in s:
            y = np.abs(s["y"]).max()
        elif "x1" in s and "x2" in s:
            y = np.abs(s["x1"] - s["x2"]).max()
        elif "x1" in s:
            y = 1.5 * np.abs(s["x1"]).max()
        elif "x2" in s:
            y = 3.0 * np.abs(s["x2"]).max()
        else:
            y = 0.0
        best = max(best, float(y) / p.penetration_m)
    return best


def _check_free(datasets, base, free, signals):
    unknown = [n for n in free if any(m not in coordinates.FITTABLE for m in coordinates.members(n))]
    if unknown:
        raise FitError(f"cannot free {', '.join(repr(n) for n in unknown)}: fittable parameters are "
                       f"{', '.join(coordinates.FITTABLE)}")
    if len({m for n in free for m in coordinates.members(n)}) != sum(len(coordinates.members(n)) for n in free):
        raise FitError(f"free = {list(free)!r} names a parameter twice")
    problems = structural_problems(free, base, signals)
    if problems:
        raise FitError("not determined by any record: " + "; ".join(f"'{n}' {w}" for n, w in problems.items()))
    # The nip damping, held, pins the scale only through its small share of the damping: it
    # does not count as fixing the scale.
    unused = ("elastic_modulus_Pa" if base.contact_law == "coefficient" else "contact_coefficient_N_per_m3",
              "nip_damping_Ns_per_m")
    scale = [n for n in _SCALE if n not in unused and getattr(base, n) > 0]
    if "force" not in signals and all(n in free for n in scale):
        ratio = _max_y_over_delta0(datasets, [d.operating_point(base) for d in datasets])
        if ratio < NO_SCALE:
            raise FitError(
                "not determined: the mass scale — without a force signal only ratios of masses, stiffnesses and "
                "damping are fixed, and the contact nonlinearity that would fix the scale does not show (the "
                f"records reach |y|/δ0 = {ratio:.2g}, no limit cycle); hold one of {', '.join(scale)} fixed "
                "(leave it out of free) or add the force signal")


_HISTORY_SIGNALS = {"x1": "x1", "x2": "x2", "y": "y", "force": "force_N", "a1": "accel1", "a2": "accel2"}


class _RecordPast:
    """A record's own past as the model's history at any sample (nip_twin.history: the one
    home of that), or, where the record cannot give it (``reason``), the state held over the
    past revolution from sample 0 (the generator's start; then an assumption)."""

    def __init__(self, d, op):
        self.d, self.op = d, op
        self.signals = {_HISTORY_SIGNALS[q]: x for q, x in d.signals.items() if q in _HISTORY_SIGNALS}
        self.reason = None
        self.assumed = []
        if d.initial is not None:
            self.reason = "its initial state is given (held over the past revolution)"
            self.first = 0
            return
        try:
            h = history_from_record(d.t_s, op, refine_s=0.0, **self.signals)
        except ValueError as exc:
            self.reason = str(exc)
            self.first = 0
            return
        self.first = h.start_index
        self.assumed = list(h.assumed)
        self._cache = {self.first: h}

    def at(self, a: int):
        """(past for NipIntegrator, state guess (x1, v1, x2, v2)) for a run from sample a."""
        if self.reason is not None:
            z = np.asarray(self.d.initial, dtype=float) if self.d.initial is not None else np.zeros(4)
            return "constant", z
        h = self._cache.get(a)
        if h is None:
            h = history_from_record(self.d.t_s, self.op, start_s=float(self.d.t_s[a]), refine_s=0.0, **self.signals)
            self._cache[a] = h
        return h.past, np.asarray(h.initial, dtype=float)


def fit(datasets, base: NipParameters, free=None, *, segment_s: float = 1.0, shooting_horizon_s: float = 2.0,
        max_step_s: float = DEFAULT_DT_S, coarse_step_s: float = 4e-4, undetermined: str = "raise",
        modal_window_s: float = 1.0, max_nfev: int = 40, method: str = "lm", start=None,
        final_segment_s: float = 1.0) -> FitResult:
    """Estimate the ``free`` parameters (parameter-file names) from records.

    datasets: :class:`Dataset` s (each at its own operating point); base: the parameters
    held fixed and the start of the free ones (a plant's data sheet, or the defaults);
    free: names from :data:`coordinates.FITTABLE` (None: :func:`default_free` of the
    signals). segment_s, shooting_horizon_s: the first stage's segments [s] over the first
    horizon of each record (module docstring); max_step_s: the model step of the last stage
    (at most this, a divisor of the sample period); coarse_step_s: that of the earlier
    stages. undetermined: "raise" (default: a :class:`FitError` naming each parameter the
    records do not determine and why, with the result as its ``result`` attribute), or
    "warn". Weakly determined parameters are noted in ``result.warnings`` either way (no
    Python warning is issued). method: "lm" (default; Levenberg–Marquardt) or "trf" (with the
    parameters' ranges as bounds); max_nfev: residual evaluations per stage; start: name ->
    start value [SI] of every free parameter (None: the equation-error and modal starts);
    final_segment_s: the length of the runs [s] a record longer than twice
    ``shooting_horizon_s`` is cut into in the last stages (None: one run per record).
    """
    t_start = time.perf_counter()
    datasets = list(datasets)
    if not datasets or not all(isinstance(d, Dataset) for d in datasets):
        raise FitError("datasets must be a non-empty list of nip_twin.fit.Dataset")
    if method not in ("lm", "trf"):
        raise FitError(f"method = {method!r} must be 'lm' or 'trf'")
    if final_segment_s is not None and not (math.isfinite(final_segment_s) and final_segment_s > 0):
        raise FitError(f"final_segment_s = {final_segment_s!r} must be > 0 s (or None: one run per record)")
    if undetermined not in ("raise", "warn"):
        raise FitError(f"undetermined = {undetermined!r} must be 'raise' or 'warn'")
    signals = sorted({q for d in datasets for q in d.quantities})
    ops = [d.operating_point(base) for d in datasets]
    if free is None:
        large = _max_y_over_delta0(datasets, ops) >= LARGE_AMPLITUDE
        free = default_free(signals, base.contact_law, large)
    free = list(free)
    _check_free(datasets, base, free, signals)
    noise = [{q: d.noise_estimate(q) for q in d.quantities} for d in datasets]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _fit(datasets, base, free, signals, ops, noise, t_start, segment_s, shooting_horizon_s,
                    max_step_s, coarse_step_s, undetermined, modal_window_s, max_nfev, method, start, final_segment_s)


def _fit(datasets, base, free, signals, ops, noise, t_start, segment_s, shooting_horizon_s, max_step_s,
         coarse_step_s, undetermined, modal_window_s, max_nfev, method, start, final_segment_s):
    if start is None:
        ee = equation_error_start(datasets, base, free)
        u_base = np.array([coordinates.to_fit(n, getattr(base, n)) for n in free])
        u_ee = start_vector(base, free, ee)
        candidates = [("equation error", u_ee), ("base", u_base)]
        u_m, modal = modal_start(datasets, coordinates.apply(base, free, u_ee), free, window_s=modal_window_s)
        candidates.append(("equation error, then modes", u_m))
        if not np.array_equal(u_ee, u_base):
            candidates.append(("base, then modes",
                               modal_start(datasets, base, free, window_s=modal_window_s)[0]))
    else:
        ee, modal = EquationErrorStart(notes=["start given"]), {"modes": [], "cost": float("nan")}
        candidates = [("given", np.array([coordinates.to_fit(n, start[n]) for n in free]))]
    prob = Problem(datasets, base, free, noise, [not d.fit_initial for d in datasets])
    prob.pasts = [_RecordPast(d, op) for d, op in zip(datasets, ops)]
    prob.starts = [p.first for p in prob.pasts]
    # the last stages cut a record into runs of final_segment_s only where it is longer than
    # twice the first stage's horizon (foreign rigs: single runs of 6-10 s growing records
    # stalled or diverged, rigs 21 and 27, or stopped 36 Mahalanobis units from the truth,
    # rig 17); shorter records stay one run, which the first stage has led into its valley
    prob.cover_from_s = 2.0 * shooting_horizon_s
    prob.lost = [_contact_lost(d, op, nz) for d, op, nz in zip(datasets, ops, noise)]
    if any(m.any() for m in prob.lost):
        # RK4 with the force's kinks is of order ≈ 1.4 there (rig 20, the model from the true
        # state and past: 5.2 N rms of force error at 1e-4 s, 0.77 N at 2.5e-5 s)
        max_step_s = max_step_s / CONTACT_LOSS_STEP_FACTOR
    prob.zscale = []
    for r, d in enumerate(datasets):
        disp = [d.signals[q] for q in ("x1", "x2", "y") if q in d.signals]
        amp = max([float(np.std(x)) for x in disp] + [1e-9])
        omega = 2 * math.pi * ops[r].nip_mode_frequency_Hz
        prob.zscale.append(np.array([amp, amp * omega, amp, amp * omega]))
    # Several starts: the one with the least cost over the first stage's segments wins.
    first = ((segment_s, shooting_horizon_s), coarse_step_s)
    costs = []
    for name, uc in candidates:
        prob.set_stage(first[0], first[1], uc)
        rc = prob.fun(uc)
        costs.append(float(0.5 * rc @ rc))
    best = int(np.argmin(costs))
    u0 = candidates[best][1]
    modal = dict(modal, starts={name: c for (name, _), c in zip(candidates, costs)}, chosen=candidates[best][0])
    lo = [coordinates.bounds(n, u)[0] for n, u in zip(free, u0)]
    hi = [coordinates.bounds(n, u)[1] for n, u in zip(free, u0)]
    final = "whole" if final_segment_s is None else ("cover", float(final_segment_s))
    stages = [((segment_s, shooting_horizon_s), coarse_step_s, max_nfev), (final, coarse_step_s, max_nfev),
              ("refine", max_step_s, _FINE_NFEV)]
    u = u0.copy()
    nfev = njev = 0
    log = []
    log.append({"segments": "starts", "time_s": time.perf_counter() - t_start})

    def run(stage_list, u):
        nonlocal nfev, njev
        jac_coarse = None
        for layout, step, budget in stage_list:
            t_stage = time.perf_counter()
            if layout == "refine":
                # The fine step changes the model by the coarse step's truncation error only:
                # the coarse Jacobian (sensitivities) serves the last steps (a chord method:
                # its fixed point is the fine step's minimum, J_fine^T r = 0 there too).
                jac_coarse = prob.jac(u)
                njev += 1
            prob.set_stage(layout, step, u)
            jac = prob.jac if jac_coarse is None else (lambda x, j=jac_coarse: j)
            # The earlier stages only lead into the last one's valley: a looser tolerance there.
            tol = 1e-8 if layout == "refine" else _STAGE_TOL
            if method == "lm":
                sol = optimize.least_squares(prob.fun, u, jac=jac, method="lm", x_scale="jac", max_nfev=budget,
                                             ftol=tol, xtol=min(tol, 1e-10))
            else:
                sol = optimize.least_squares(prob.fun, u, jac=jac, bounds=(lo, hi), method="trf",
                                             x_scale="jac", max_nfev=budget, ftol=tol, xtol=min(tol, 1e-10))
            u = sol.x
            nfev += sol.nfev
            njev += (sol.njev or 0) if jac_coarse is None else 0
            log.append({"segments": (f"{layout[1]:g} s over the whole record" if layout[0] == "cover" else
                                     f"{layout[0]:g} s over {layout[1]:g} s") if isinstance(layout, tuple) else layout,
                        "step_s": step, "cost": float(sol.cost), "nfev": int(sol.nfev), "status": int(sol.status),
                        "time_s": time.perf_counter() - t_stage,
                        "simulated_samples": [seg.n_sim for seg in prob.segments]})
        return u

    u = run(stages, u)
    # A record's out-of-band band holds, besides the noise, the high harmonics of a contact
    # that opens; the model makes them too, so the residual's floor is the noise where the
    # record's was not. Where it is lower by more than REFLOOR the records are whitened by it
    # and the whole-record stages run again from here (once).
    lowered = residual_floors(prob, noise, u, REFLOOR)
    if lowered:
        for (r, q), v in lowered.items():
            noise[r][q] = v
        log.append({"segments": "noise floors from the residual: " + ", ".join(
            f"{datasets[r].name or f'record {r}'} {q}" for r, q in lowered), "time_s": 0.0})
        u = run(stages[1:], u)

    res = prob.fun(u)
    # The covariance, the decrement and the pasts' part from a Jacobian on the fine step at
    # the minimum, not the chord's: along the narrow direction of a strongly correlated pair
    # the Jacobian changes over the chord's last steps (test_fit's dampings, correlation
    # -0.9988: 40 refits' mean distance² 4.93 with the chord's, 2.91 with this one, 2 expected;
    # the marginal variances move by 2-6 % only; docs/calibration.md section 2).
    jac = prob.jac(u)
    njev += 1
    row = 0
    rms = []
    sums = [{q: 0.0 for q in d.quantities} for d in datasets]
    counts = [0] * len(datasets)
    for seg in prob.segments:
        d = datasets[seg.r]
        for q in d.quantities:
            sums[seg.r][q] += float(res[row:row + seg.n] @ res[row:row + seg.n])
            row += seg.n
        counts[seg.r] += seg.n
    for r, d in enumerate(datasets):
        rms.append({q: math.sqrt(sums[r][q] / counts[r]) * noise[r][q] for q in d.quantities})
    c_past = past_noise_covariance(prob, u, jac, noise, _RecordPast)
    cov, sv, vecs, verdicts = analyse(jac, np.zeros((jac.shape[0], 0)), free, signals,
                                      _max_y_over_delta0(datasets, ops), extra=c_past)
    fitted = coordinates.apply(base, free, u)
    unexplained = [(d.name or f"record {r}", q, rms[r][q], noise[r][q]) for r, d in enumerate(datasets)
                   for q in d.quantities if rms[r][q] > EXPLAINED_RATIO * noise[r][q]]
    result = FitResult(
        free=tuple(free), u=u.copy(), covariance=cov, base=base, params=consistent(fitted),
        operating_points=[consistent(prob.params(r, u)) for r in range(len(datasets))],
        initial_states=[next(s for s in prob.segments if s.r == r).z.copy() for r in range(len(datasets))],
        start_samples=list(prob.starts),
        residual_rms=rms, noise=noise, singular_values=sv, singular_vectors=vecs, verdicts=verdicts,
        cost=float(0.5 * res @ res), n_residuals=int(res.size), nfev=nfev, njev=njev,
        time_s=time.perf_counter() - t_start, stages=log, modal_start=modal, start_u=u0.copy(),
        equation_error=ee, unexplained=unexplained, warnings=[],
        combinations=determined_combinations(sv, vecs, free, u) if any(
            v.status != "determined" for v in verdicts.values()) else [])
    for sig, text in ee.sign_problems.items():
        result.warnings.append(text)
    for d, pr in zip(datasets, prob.pasts):
        if pr.reason is not None and d.initial is None:
            result.warnings.append(f"{d.name or 'a record'}: its own past cannot be the model's history ({pr.reason}): "
                                   "the fit assumes it starts from a state held over the past revolution")
    # The Gauss–Newton decrement ½ Σ (u_iᵀ r)² over the Jacobian's singular directions that
    # the records fix (95 % half-width 1.96/s_i at most WEAK_HALF_WIDTH, the directions a
    # verdict rests on; along a loosely fixed one a long curved valley makes the linear step
    # meaningless): half the squared length of the step still to go there, in standard
    # errors. At a minimum it is ~0; above STOPPED_SHORT the fit did not converge (foreign
    # rig 21: the chord steps on the fine step stalled 441 above the coarse minimum, every
    # interval 8-50 standard errors off, residuals 1.03x the noise).
    fixed = (sv > 0) & (_Z95 / np.where(sv > 0, sv, 1.0) <= WEAK_HALF_WIDTH)
    along = (vecs.T @ (jac.T @ res))[fixed] / sv[fixed]
    decrement = 0.5 * float(along @ along)
    result.decrement = decrement
    if decrement > STOPPED_SHORT:
        # "determined" says the data fix a parameter at the found minimum: not without one.
        # The weak and undetermined verdicts rest on the Jacobian's structure and stay.
        result.warnings.append(
            f"the fit did not converge (its Gauss–Newton step would still lower the cost by {decrement:.3g}, "
            f"a step of {math.sqrt(2 * decrement):.3g} standard errors), so no parameter is called determined")
        verdicts = {n: Verdict("no verdict", v.half_width, "the fit did not converge") if v.status == "determined"
                    else v for n, v in verdicts.items()}
        result.verdicts = verdicts
    opened = sorted({datasets[seg.r].name or f"record {seg.r}" for seg in prob.segments
                     if not seg.rest and prob.lost[seg.r][max(0, seg.a - int(math.ceil(ops[seg.r].delay_s / datasets[seg.r].sample_period_s))):
                                         seg.a + 1].any()})
    if opened:
        # A run that starts from the record's own past where the contact opened within the
        # delay before it is set off by that past's noise through the contact's edge (foreign
        # rig 20 at the true parameters and true state: up to 9 N rms of force error over the
        # next second, against 2 N where the contact holds): a misfit the residual check
        # cannot tell from noise (the force left at 1.008x), that biased the "determined"
        # intervals by up to 7 standard errors (docs/calibration.md section 8).
        result.warnings.append(
            "the contact opens in " + ", ".join(opened) + " within a delay before a run of the fit starts from the "
            "record's own past: the intervals are not trusted there, so no parameter is called determined")
        result.verdicts = {n: Verdict("no verdict", v.half_width, "the contact opens before a run starts")
                           if v.status == "determined" else v for n, v in result.verdicts.items()}
    if unexplained:
        result.warnings.append(
            "the fit does not explain the data, so no parameter verdict is given: " + "; ".join(
                f"{name}: {q} residual RMS {v:.3g} is {v / s:.3g}× its measured noise floor {s:.3g} (out-of-band)"
                for name, q, v, s in unexplained))
        result.verdicts = {n: Verdict("no verdict", v.half_width, "the fit does not explain the data")
                           for n, v in verdicts.items()}
        return result
    bad = {n: v for n, v in verdicts.items() if v.status == "not determined"}
    weak = {n: v for n, v in verdicts.items() if v.status == "weakly determined"}
    for n, v in weak.items():
        result.warnings.append(f"'{n}' is only weakly determined (95 % half-width {v.half_width:.2g} in ln): "
                               f"{v.reason}")
    if bad:
        msg = "not determined by the records: " + "; ".join(
            f"'{n}' (95 % half-width {v.half_width:.2g} in ln): {v.reason}" for n, v in bad.items())
        if undetermined == "raise":
            err = FitError(msg + " — leave these out of free, or add signals / records")
            err.result = result
            raise err
        result.warnings.append(msg)
    return result
