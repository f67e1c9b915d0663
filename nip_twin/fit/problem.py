"""The fit's least-squares problem over runs of the records (docs/calibration.md section 2):
the whitened output error of runs (segments) of the records, each from the record's own past
and its own state, the states solved inside (variable projection: Gauss–Newton on their
four columns per run, to convergence at each evaluation), the parameter Jacobian by forward
differences with the state columns projected out (Kaufman's form); the stages' layouts of
runs (:meth:`Problem.set_stage`). :mod:`.solver` drives it through the stages and gives the
verdicts.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg

from ..integrator import DEFAULT_DT_S
from ..params import ParameterError
from . import coordinates
from .dataset import out_of_band_std
from .identifiability import project_out
from .outputs import rest_value, segment_response

__all__ = ["Problem", "residual_floors"]

#: A record's tail counts as its noise alone where each signal's RMS is within this multiple
#: of its floor (the last stages then take the rest value there, as a single run does).
QUIET_RATIO = 1.2
_FD_STEP = 1e-6
_Z_STEP = 1e-6
_STATE_MAX_ITER = 12
#: the states' convergence: a step predicted to lower the cost (½ χ²) by less than this
#: ends the solve (one standard error of a parameter moves the cost by 0.5)
_STATE_TOL = 1e-3
_DECAYED = 0.02           # model deviation below this fraction of σ counts as rest
_TAIL_S = 0.5
_PENALTY = 1e3


class _Segment:
    """Samples [a, a + n) of record r, run from the state z with the record's measured past
    before it (``past``: a callable) or the state held over the past (``past`` "constant")."""

    def __init__(self, r, a, n, past, z, zscale):
        self.r, self.a, self.n, self.past = r, a, n, past
        self.z = np.asarray(z, dtype=float).copy()
        self.zscale = zscale
        self.n_sim = n
        self.jz = None          # whitened residual columns of the state (4), last computed
        self.jz_pinv = None     # their pseudo-inverse (the chord steps reuse it)
        self.res = None
        self.out = None         # the model's run at the solved state
        #: the rest of a record whose response has decayed for good: the model is the rest
        #: value there, with no state and nothing simulated
        self.rest = False


class _MemoPast:
    """A record's past that keeps its values on the last grid asked for: every run of a
    segment (each residual, each state and parameter column) builds its integrator on the
    same grid, and evaluating the history there was a fifth of a long record's fit."""

    def __init__(self, past):
        self.past, self.theta, self.value = past, None, None

    def __call__(self, theta):
        theta = np.asarray(theta, dtype=float)
        if self.theta is None or self.theta.shape != theta.shape or not np.array_equal(self.theta, theta):
            self.value = tuple(np.array(a, dtype=float) for a in self.past(theta))
            self.theta = theta.copy()
        return self.value


class Problem:
    """Whitened output error over segments, the segment states solved inside (variable
    projection): the cost of u is min_z of every segment's cost, its Jacobian the parameter
    columns with the state columns projected out (Kaufman's form)."""

    def __init__(self, datasets, base, free, noise, fixed_state):
        self.ds = list(datasets)
        self.free = tuple(free)
        self.ops = [d.operating_point(base) for d in self.ds]
        self.noise = noise
        self.fixed_state = fixed_state
        self.p = len(self.free)
        self.max_step = DEFAULT_DT_S
        self.segments = []
        self._cache = None
        self._quiet_end = {}

    def params(self, r, u):
        return coordinates.apply(self.ops[r], self.free, u)

    # -------------------------------------------------------------- one segment
    def _model(self, seg, p, z):
        d = self.ds[seg.r]
        if seg.n_sim == 0:
            return {q: np.empty(0) for q in d.quantities}
        return segment_response(p, z, seg.past, seg.n_sim, d.sample_period_s, d.quantities, self.max_step)

    def _res(self, seg, out):
        d = self.ds[seg.r]
        parts = []
        for q in d.quantities:
            model = np.full(seg.n, rest_value(q, self.ops[seg.r]))
            model[:seg.n_sim] = out[q]
            parts.append((d.signals[q][seg.a:seg.a + seg.n] - model) / self.noise[seg.r][q])
        return np.concatenate(parts)

    def _state_columns(self, seg, p, r0):
        cols = np.empty((r0.size, 4))
        for k in range(4):
            h = _Z_STEP * seg.zscale[k]
            dz = np.zeros(4)
            dz[k] = h
            cols[:, k] = (self._res(seg, self._model(seg, p, seg.z + dz)) - r0) / h
        return cols

    def _solve_state(self, seg, p):
        """The segment's state at p by Gauss–Newton on its four columns, to convergence: until
        the step's predicted decrease of the cost is below ``_STATE_TOL`` (a chord method: the
        columns of the last Jacobian are reused, and computed afresh at p where a step fails)."""
        out = self._model(seg, p, seg.z)
        r = self._res(seg, out)
        seg.out = out
        if self.fixed_state[seg.r] or seg.rest or not np.all(np.isfinite(r)):
            return r
        fresh = seg.jz is None
        if fresh:
            _set_columns(seg, self._state_columns(seg, p, r))
        for _ in range(_STATE_MAX_ITER):
            step = -(seg.jz_pinv @ r)
            lin = seg.jz @ step
            if 0.5 * float(lin @ lin) <= _STATE_TOL:
                break
            z_new = seg.z + step
            out_new = self._model(seg, p, z_new)
            r_new = self._res(seg, out_new)
            if not r_new @ r_new < r @ r:
                cols = None if fresh else self._state_columns(seg, p, r)
                if cols is None or not np.all(np.isfinite(cols)):   # overflowing parameters: no refresh
                    break
                _set_columns(seg, cols)
                fresh = True
                continue
            seg.z, r, seg.out = z_new, r_new, out_new
        return r

    def _sweep(self, ps):
        """Every segment's state solved at ps."""
        for seg in self.segments:
            seg.res = self._solve_state(seg, ps[seg.r])

    # -------------------------------------------------------------- u only
    def fun(self, u):
        u = np.asarray(u, dtype=float)
        try:
            ps = [self.params(r, u) for r in range(len(self.ds))]
        except ParameterError:
            self._cache = None
            return np.full(self.size, _PENALTY)
        self._sweep(ps)
        res = np.concatenate([seg.res for seg in self.segments])
        if not np.all(np.isfinite(res)):          # the model overflows at u: a step too far
            self._cache = None
            return np.full(self.size, _PENALTY)
        self._cache = (u.copy(), res)
        return res

    @property
    def size(self):
        return sum(seg.n * len(self.ds[seg.r].quantities) for seg in self.segments)

    def jac(self, u):
        """Parameter columns at the solved states, the state columns (computed afresh at u)
        projected out."""
        u = np.asarray(u, dtype=float)
        if self._cache is None or not np.array_equal(self._cache[0], u):
            self.fun(u)
        cols = np.zeros((self.size, self.p), order="F")
        row = 0
        steps = []
        for j in range(self.p):
            h = _FD_STEP
            try:
                pj = [self.params(r, u + h * np.eye(self.p)[j]) for r in range(len(self.ds))]
            except ParameterError:
                h = -h
                pj = [self.params(r, u + h * np.eye(self.p)[j]) for r in range(len(self.ds))]
            steps.append((h, pj))
        for seg in self.segments:
            r0 = seg.res
            p0 = self.params(seg.r, u)
            blk = np.empty((r0.size, self.p))
            for j, (h, pj) in enumerate(steps):
                blk[:, j] = (self._res(seg, self._model(seg, pj[seg.r], seg.z)) - r0) / h
            if not (self.fixed_state[seg.r] or seg.rest):
                # fresh at every Jacobian: the chord solve of the states converges to r ⊥ these
                # columns, so stale ones would bias the states (and through them u)
                _set_columns(seg, self._state_columns(seg, p0, r0))
                blk = project_out(blk, seg.jz)
            cols[row:row + r0.size] = blk
            row += r0.size
        return cols

    # -------------------------------------------------------------- stages
    def _quiet_from(self, r, u, a0, z):
        """The sample from which record r is noise alone and the single run of it from a0 (at
        u, from z) stays below 2 % of the noise for good, plus 0.5 s (the record's size if
        there is none): the last stages cut runs only before it and take the rest value after."""
        d = self.ds[r]
        size = d.t_s.size
        self._quiet_end[r] = end = self._quiet_end_of(r, u, a0, z, size)
        return end

    def _quiet_end_of(self, r, u, a0, z, size):
        d = self.ds[r]
        try:
            p = self.params(r, u)
        except ParameterError:
            return size
        past, _ = self.pasts[r].at(a0)
        out = segment_response(p, z, past, size - a0, d.sample_period_s, d.quantities, self.max_step)
        live = np.zeros(size - a0, dtype=bool)
        for q in d.quantities:
            if not np.all(np.isfinite(out[q])):
                return size
            live |= np.abs(out[q] - rest_value(q, self.ops[r])) > _DECAYED * self.noise[r][q]
        idx = np.flatnonzero(live)
        end = a0 + (int(idx[-1]) if idx.size else 0) + 1 + int(round(_TAIL_S / d.sample_period_s))
        if end >= size:
            return size
        for q in d.quantities:             # and the record itself is its noise there
            tail = d.signals[q][end:] - rest_value(q, self.ops[r])
            if math.sqrt(float(np.mean(tail ** 2))) > QUIET_RATIO * self.noise[r][q]:
                return size
        return end

    def set_stage(self, layout, max_step_s, u):
        """layout: "whole" (one segment per record) or (segment_s, horizon_s); "refine": the
        segments kept (states, state columns, simulated lengths), only the step changed."""
        self.max_step = max_step_s
        self._cache = None
        if layout == "refine":
            return
        old = {seg.r: seg for seg in self.segments if seg.a == self.starts[seg.r]}
        self._quiet_end = {}
        segs = []
        for r, d in enumerate(self.ds):
            a0, size = self.starts[r], d.t_s.size
            if layout == "whole" or (layout[0] == "cover" and (size - a0) * d.sample_period_s <= self.cover_from_s):
                bounds = [(a0, size - a0)]
            elif layout[0] == "cover":
                # segments of layout[1] s over the whole record; a remainder shorter than half
                # a segment joins the last one (no sample is left out)
                length = max(16, int(round(layout[1] / d.sample_period_s)))
                end = self._quiet_from(r, u, a0, old[r].z if r in old else self.pasts[r].at(a0)[1])
                cuts = list(range(a0, end, length))
                if len(cuts) > 1 and end - cuts[-1] < length // 2:
                    cuts.pop()
                bounds = [(a, (cuts[i + 1] if i + 1 < len(cuts) else end) - a) for i, a in enumerate(cuts)]
                if end < size:
                    bounds.append((end, size - end))
            else:
                length = max(16, int(round(layout[0] / d.sample_period_s)))
                end = min(size, a0 + int(round(layout[1] / d.sample_period_s)))
                bounds = [(a, min(length, end - a)) for a in range(a0, end, length) if end - a >= length // 2]
            for a, n in bounds:
                quiet = isinstance(layout, tuple) and layout[0] == "cover" and a != a0 and a == self._quiet_end.get(r)
                past, z = ("constant", np.zeros(4)) if quiet else self.pasts[r].at(a)
                past = _MemoPast(past) if callable(past) else past
                if r in old and a == a0:
                    z = old[r].z
                segs.append(_Segment(r, a, n, past, z, self.zscale[r]))
                if quiet:
                    segs[-1].rest, segs[-1].n_sim = True, 0
        self.segments = segs
        try:
            ps = [self.params(r, u) for r in range(len(self.ds))]
        except ParameterError:
            return
        self._sweep(ps)
        for seg in self.segments:
            if seg.rest:
                continue
            out = seg.out
            d = self.ds[seg.r]
            live = np.zeros(seg.n, dtype=bool)
            for q in d.quantities:
                live |= np.abs(out[q] - rest_value(q, self.ops[seg.r])) > _DECAYED * self.noise[seg.r][q]
            idx = np.flatnonzero(live)
            last = idx[-1] if idx.size else 0
            seg.n_sim = int(min(seg.n, last + 1 + round(_TAIL_S / d.sample_period_s)))
            seg.jz = None


def _set_columns(seg, cols):
    seg.jz = cols
    seg.jz_pinv = linalg.pinv(cols)


def residual_floors(prob, noise, u, refloor) -> dict:
    """(record, quantity) -> the out-of-band noise floor of the residual (data − model) at u,
    where it is below (1 − refloor) times the floor the fit whitened by."""
    res = prob.fun(u)
    if not np.all(res != _PENALTY):
        return {}
    parts, row = {}, 0
    for seg in prob.segments:
        d = prob.ds[seg.r]
        for q in d.quantities:
            parts.setdefault((seg.r, q), []).append(res[row:row + seg.n] * noise[seg.r][q])
            row += seg.n
    out = {}
    for (r, q), chunks in parts.items():
        if prob.ds[r].noise.get(q) is not None:          # a level given is kept
            continue
        v = out_of_band_std(np.concatenate(chunks), 1.0 / prob.ds[r].sample_period_s)
        if v < (1.0 - refloor) * noise[r][q]:
            out[(r, q)] = v
    return out
