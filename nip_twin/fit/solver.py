"""Output-error least-squares fit of the twin to records: :func:`fit`.

The cost is the sum of squared whitened residuals of every signal of every record,

    C(u, z) = Σ_records Σ_signals Σ_k ((d_k − m_k(u, z_r)) / σ)²,

m the twin's simulated signal (outputs.py) from the record's initial state z_r at the
record's operating point, u the free parameters in fit coordinates (coordinates.py), σ each
signal's white-noise std. Minimised by ``scipy.optimize.least_squares`` (Levenberg–Marquardt, or
trust-region reflective with the parameters' ranges as bounds) with the Jacobian by forward
differences:
all perturbed candidates of a record (one per free parameter and per component of its own
initial state) run as one :func:`nip_twin.integrator.simulate_ensemble` call.

Stages (why: docs/calibration.md). A record of a lightly damped oscillation makes the
output-error cost many-valleyed in the frequencies once the record is long: the fit starts
from the modal estimate (start.py) on the first ``horizons[0]`` seconds and extends the
horizon stage by stage, each stage starting where the last ended, on a coarse step
(``coarse_step_s``) and finally on the fine step (``max_step_s``, the generator's 1e-4 s
by default) over the whole records. Where a record's simulated response has decayed below
2 % of the noise for good, its model is taken as the rest value from there on (the residual
is then the data alone, independent of the parameters); that point is found at the start of
each stage and half a second is added.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
from scipy import optimize

from ..integrator import DEFAULT_DT_S
from ..params import NipParameters, ParameterError
from . import coordinates
from .dataset import DISPLACEMENTS, Dataset, FitError
from .identifiability import _SCALE, analyse, default_free, structural_problems
from .outputs import responses, rest_value
from .result import FitResult
from .start import estimate_initial_state, modal_start

__all__ = ["fit", "DEFAULT_HORIZONS_S"]

DEFAULT_HORIZONS_S = (1.0, 4.0)
_FD_STEP = 1e-6
_DECAYED = 0.02           # model deviation below this fraction of σ counts as rest
_TAIL_S = 0.5
_PENALTY = 1e3
#: |y|/δ0 from which a record shows the contact nonlinearity well (the default free list
#: then includes the mass scale); below NO_SCALE a fit without force refuses the scale.
LARGE_AMPLITUDE = 0.3
NO_SCALE = 0.02


class _Problem:
    """Residuals and finite-difference Jacobian of the whitened output error."""

    def __init__(self, datasets, base, free, noise, backend):
        self.ds = list(datasets)
        self.free = tuple(free)
        self.ops = [d.operating_point(base) for d in self.ds]
        self.noise = noise
        self.backend = backend
        self.p = len(self.free)
        self.nz = [4 if d.fit_initial else 0 for d in self.ds]
        self.offsets = np.concatenate([[0], np.cumsum(self.nz)]).astype(int) + self.p
        self.zscale = [np.ones(4) for _ in self.ds]
        self.fixed_z = [np.asarray(d.initial, dtype=float) if d.initial is not None else np.zeros(4)
                        for d in self.ds]
        self.n_use = [d.t_s.size for d in self.ds]
        self.n_sim = list(self.n_use)
        self.max_step = DEFAULT_DT_S
        self._cache = None

    # -------------------------------------------------------------- packing
    def state(self, x, r):
        if not self.nz[r]:
            return self.fixed_z[r]
        o = self.offsets[r]
        return x[o:o + 4] * self.zscale[r]

    def pack(self, u, zs):
        parts = [np.asarray(u, dtype=float)]
        for r, z in enumerate(zs):
            if self.nz[r]:
                parts.append(np.asarray(z, dtype=float) / self.zscale[r])
        return np.concatenate(parts)

    def params(self, r, u):
        return coordinates.apply(self.ops[r], self.free, u)

    # -------------------------------------------------------------- residuals
    def _residual(self, r, out, k):
        d = self.ds[r]
        n, m = self.n_use[r], self.n_sim[r]
        parts = []
        for q in d.quantities:
            model = np.full(n, rest_value(q, self.ops[r]))
            model[:m] = out[q][k, :m]
            parts.append((d.signals[q][:n] - model) / self.noise[r][q])
        return np.concatenate(parts)

    def _run(self, r, plist, zlist):
        return responses(plist, np.array(zlist), self.n_sim[r], self.ds[r].sample_period_s,
                         self.ds[r].quantities, self.max_step, self.backend)

    def _size(self, r):
        return self.n_use[r] * len(self.ds[r].quantities)

    def fun(self, x):
        u = x[:self.p]
        parts, outs = [], []
        for r in range(len(self.ds)):
            try:
                p = self.params(r, u)
            except ParameterError:
                self._cache = None
                return np.full(sum(self._size(i) for i in range(len(self.ds))), _PENALTY)
            out = self._run(r, [p], [self.state(x, r)])
            outs.append(out)
            parts.append(self._residual(r, out, 0))
        res = np.concatenate(parts)
        self._cache = (x.copy(), res)
        return res

    def jac(self, x):
        u = x[:self.p]
        base = self.fun(x) if self._cache is None or not np.array_equal(self._cache[0], x) else self._cache[1]
        cols = np.zeros((base.size, x.size), order="F")       # column writes are contiguous
        row = 0
        for r in range(len(self.ds)):
            size = self._size(r)
            r0 = base[row:row + size]
            z = self.state(x, r)
            p0 = self.params(r, u)
            plist, zlist, steps, which = [], [], [], []
            for j in range(self.p):
                h = _FD_STEP
                try:
                    pj = self.params(r, u + h * np.eye(self.p)[j])
                except ParameterError:
                    h = -h
                    pj = self.params(r, u + h * np.eye(self.p)[j])
                plist.append(pj)
                zlist.append(z)
                steps.append(h)
                which.append(j)
            o = self.offsets[r]
            for k in range(self.nz[r]):
                h = _FD_STEP * max(1.0, abs(x[o + k]))
                dz = np.zeros(4)
                dz[k] = h * self.zscale[r][k]
                plist.append(p0)
                zlist.append(z + dz)
                steps.append(h)
                which.append(o + k)
            if plist:
                out = self._run(r, plist, zlist)
                for i, (h, col) in enumerate(zip(steps, which)):
                    cols[row:row + size, col] = (self._residual(r, out, i) - r0) / h
            row += size
        return cols

    # -------------------------------------------------------------- stages
    def set_stage(self, horizon_s, max_step_s, x):
        self.max_step = max_step_s
        self.n_use = [d.t_s.size if horizon_s is None else min(d.t_s.size, int(round(horizon_s / d.sample_period_s)) + 1)
                      for d in self.ds]
        self.n_sim = list(self.n_use)
        self._cache = None
        u = x[:self.p]
        for r, d in enumerate(self.ds):
            try:
                out = self._run(r, [self.params(r, u)], [self.state(x, r)])
            except ParameterError:
                continue
            live = np.zeros(self.n_use[r], dtype=bool)
            for q in d.quantities:
                live |= np.abs(out[q][0] - rest_value(q, self.ops[r])) > _DECAYED * self.noise[r][q]
            idx = np.flatnonzero(live)
            last = idx[-1] if idx.size else 0
            self.n_sim[r] = int(min(self.n_use[r], last + 1 + round(_TAIL_S / d.sample_period_s)))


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
    unknown = [n for n in free if n not in coordinates.FITTABLE]
    if unknown:
        raise FitError(f"cannot free {', '.join(repr(n) for n in unknown)}: fittable parameters are "
                       f"{', '.join(coordinates.FITTABLE)}")
    if len(set(free)) != len(free):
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


def fit(datasets, base: NipParameters, free=None, *, horizons_s=DEFAULT_HORIZONS_S, max_step_s: float = DEFAULT_DT_S,
        coarse_step_s: float = 4e-4, undetermined: str = "raise", modal_window_s: float = 1.0,
        max_nfev: int = 40, method: str = "lm", backend: str = "auto") -> FitResult:
    """Estimate the ``free`` parameters (parameter-file names) from records.

    datasets: :class:`Dataset` s (each at its own operating point); base: the parameters
    held fixed and the start of the free ones (a plant's data sheet, or the defaults);
    free: names from :data:`coordinates.FITTABLE` (None: :func:`default_free` of the
    signals). horizons_s: the stages' horizons [s] (None: the whole record; module
    docstring); max_step_s: the model step of the last stage (at most this, a divisor of
    the sample period); coarse_step_s: that of the earlier stages. undetermined: "raise"
    (default: a :class:`FitError` naming each parameter the records do not determine and
    why, with the result as its ``result`` attribute), or "warn". Weakly determined
    parameters give a warning either way. method: "lm" (default; Levenberg–Marquardt,
    MINPACK through ``least_squares``: a QR of the Jacobian per iteration) or "trf"
    (trust-region reflective with the parameters' ranges as bounds: an SVD per iteration,
    about 15 % slower on the benchmark); max_nfev: residual evaluations per stage;
    backend: of :func:`simulate_ensemble`.
    """
    t_start = time.perf_counter()
    datasets = list(datasets)
    if not datasets or not all(isinstance(d, Dataset) for d in datasets):
        raise FitError("datasets must be a non-empty list of nip_twin.fit.Dataset")
    if method not in ("lm", "trf"):
        raise FitError(f"method = {method!r} must be 'lm' or 'trf'")
    if undetermined not in ("raise", "warn"):
        raise FitError(f"undetermined = {undetermined!r} must be 'raise' or 'warn'")
    signals = sorted({q for d in datasets for q in d.quantities})
    if free is None:
        large = _max_y_over_delta0(datasets, [d.operating_point(base) for d in datasets]) >= LARGE_AMPLITUDE
        free = default_free(signals, base.contact_law, large)
    free = list(free)
    _check_free(datasets, base, free, signals)
    noise = [{q: d.noise_estimate(q) for q in d.quantities} for d in datasets]
    noise_given = [set(d.noise) for d in datasets]

    u0, modal = modal_start(datasets, base, free, window_s=modal_window_s)
    prob = _Problem(datasets, base, free, noise, backend)
    zs = []
    for r, d in enumerate(datasets):
        if d.initial is not None:
            z = np.asarray(d.initial, dtype=float)
        else:
            z = estimate_initial_state(d, prob.params(r, u0), noise[r], max_step_s=coarse_step_s)
        omega = 2 * math.pi * prob.params(r, u0).nip_mode_frequency_Hz
        a = max(abs(z[0]), abs(z[2]), abs(z[1]) / omega, abs(z[3]) / omega, 1e-9)
        prob.zscale[r] = np.array([a, a * omega, a, a * omega])
        zs.append(z)
    x = prob.pack(u0, zs)
    lo = [coordinates.bounds(n, u)[0] for n, u in zip(free, u0)] + [-np.inf] * (x.size - len(free))
    hi = [coordinates.bounds(n, u)[1] for n, u in zip(free, u0)] + [np.inf] * (x.size - len(free))
    stages = [(h, coarse_step_s) for h in horizons_s] + [(None, max_step_s)]
    nfev = njev = 0
    log = []
    for horizon, step in stages:
        prob.set_stage(horizon, step, x)
        if method == "lm":
            sol = optimize.least_squares(prob.fun, x, jac=prob.jac, method="lm", x_scale="jac", max_nfev=max_nfev)
        else:
            sol = optimize.least_squares(prob.fun, x, jac=prob.jac, bounds=(lo, hi), method="trf",
                                         x_scale="jac", max_nfev=max_nfev)
        x = sol.x
        nfev += sol.nfev
        njev += sol.njev or 0
        log.append({"horizon_s": horizon, "step_s": step, "cost": float(sol.cost), "nfev": int(sol.nfev),
                    "status": int(sol.status), "simulated_samples": list(prob.n_sim)})

    res = prob.fun(x)
    jac = prob.jac(x)
    # Noise levels not given: from the residuals, and the whitening rescaled accordingly.
    row = 0
    rms = []
    for r, d in enumerate(datasets):
        per = {}
        n = prob.n_use[r]
        for q in d.quantities:
            seg = slice(row, row + n)
            s_rel = float(np.sqrt(np.mean(res[seg] ** 2)))
            per[q] = s_rel * noise[r][q]
            if q not in noise_given[r]:
                res[seg] /= s_rel
                jac[seg] /= s_rel
                noise[r][q] = per[q]
            row += n
        rms.append(per)
    jz = jac[:, prob.p:]
    jp = jac[:, :prob.p]
    ops = [d.operating_point(base) for d in datasets]
    cov, sv, vecs, verdicts = analyse(jp, jz, free, signals, _max_y_over_delta0(datasets, ops))
    u = x[:prob.p]
    fitted = coordinates.apply(base, free, u)
    result = FitResult(
        free=tuple(free), u=u.copy(), covariance=cov, base=base, params=fitted,
        operating_points=[prob.params(r, u) for r in range(len(datasets))],
        initial_states=[prob.state(x, r).copy() for r in range(len(datasets))],
        residual_rms=rms, noise=noise, singular_values=sv, singular_vectors=vecs, verdicts=verdicts,
        cost=float(0.5 * res @ res), n_residuals=int(res.size), nfev=nfev, njev=njev,
        time_s=time.perf_counter() - t_start, stages=log, modal_start=modal, start_u=u0.copy(),
        warnings=[])
    bad = {n: v for n, v in verdicts.items() if v.status == "not determined"}
    weak = {n: v for n, v in verdicts.items() if v.status == "weakly determined"}
    for n, v in weak.items():
        msg = f"'{n}' is only weakly determined (95 % half-width {v.half_width:.2g} in ln): {v.reason}"
        result.warnings.append(msg)
        warnings.warn(msg, stacklevel=2)
    if bad:
        msg = "not determined by the records: " + "; ".join(
            f"'{n}' (95 % half-width {v.half_width:.2g} in ln): {v.reason}" for n, v in bad.items())
        if undetermined == "raise":
            err = FitError(msg + " — leave these out of free, or add signals / records")
            err.result = result
            raise err
        result.warnings.append(msg)
        warnings.warn(msg, stacklevel=2)
    return result
