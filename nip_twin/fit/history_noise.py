"""The part of the fit's covariance that the record's own past brings (docs/calibration.md
sections 2 and 8).

Each run of a record starts from the record's past: the samples over the delay before the
run are the model's history (nip_twin.history), and their noise enters the delayed force
as an unmodelled input. The Gauss–Newton covariance (JᵀJ)⁻¹ holds only the noise of the
samples fitted, so on short records (one run whose history is the first delay) and on runs
whose history is the run before it the intervals were too narrow (a 2 s record of
tests/fit/test_plant_bags.py: 3.5 standard errors for damping1).

To first order the fitted u moves by Δu(ε) = −J⁺ Δr(ε) when the noise of every sample
changes by σ ε, where Δr is the change of the whitened residual with the histories rebuilt
from the changed samples and the run states solved again. Δu(ε) = d(ε) + h(ε): d(ε) = −J⁺ ε
is the part the Gauss–Newton covariance J⁺J⁺ᵀ already holds, h(ε) (linear in ε) what the
pasts bring. For white ε

    Cov Δu = J⁺J⁺ᵀ + E[h hᵀ] + X + Xᵀ,   X = E[h dᵀ],   X[:, i] = −h(w_i),

w_i the i-th row of J⁺ (a sample fitted in one run is the history of the next, so the cross
term is not zero). X is computed exactly, one rebuilt residual per free parameter; E[h hᵀ]
from DRAWS draws of ε (positive semi-definite; its relative sampling error √(2/DRAWS) on
each variance). The draws are reproducible (fixed seed). C_past = E[h hᵀ] + X + Xᵀ.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from scipy import linalg

from .problem import _MemoPast

__all__ = ["DRAWS", "past_noise_covariance"]

#: Number of noise draws: the added variances to a relative ≈ 0.26 (√(2/30)).
DRAWS = 30


def past_noise_covariance(prob, u, jac, noise, make_past, draws=None, seed: int = 0) -> np.ndarray:
    """C_past (module docstring) at u in fit coordinates (p, p).

    prob: the fit's :class:`~nip_twin.fit.problem.Problem` at its last stage (left as it is:
    each draw runs on a copy of its segments); jac: its whitened parameter Jacobian at u, the state
    columns projected out; noise: record -> quantity -> the std the residual is whitened by;
    make_past: (dataset, operating point) -> the record's past (the solver's ``_RecordPast``).
    draws: the number of draws (default :data:`DRAWS`). Zero where no run starts from a
    measured past."""
    draws = DRAWS if draws is None else int(draws)
    p = jac.shape[1]
    if p == 0 or draws <= 0 or not any(callable(seg.past) for seg in prob.segments):
        return np.zeros((p, p))
    r0 = prob.fun(u)
    jpinv = linalg.pinv(jac)

    def h(eps):
        """h(ε) (module docstring): eps per record and quantity, white in σ units."""
        r1 = _perturbed(prob, eps, noise, make_past).fun(u)
        return -(jpinv @ (r1 - r0)) + jpinv @ _stacked(prob, eps)

    cross = np.empty((p, p))
    for i in range(p):
        # w_i at about one σ per sample (the response is linear; noise-sized keeps it clean)
        w = _unstacked(prob, jpinv[i])
        scale = 1.0 / max(float(np.sqrt(np.mean(jpinv[i] ** 2))), 1e-300)
        cross[:, i] = -h([{q: scale * x for q, x in e.items()} for e in w]) / scale
    rng = np.random.default_rng(seed)
    acc = np.zeros((p, p))
    for _ in range(draws):
        hv = h([{q: rng.standard_normal(d.t_s.size) for q in d.quantities} for d in prob.ds])
        acc += np.outer(hv, hv)
    c = acc / draws + cross + cross.T
    return 0.5 * (c + c.T)


def _stacked(prob, eps):
    """eps (record -> quantity -> samples) in the residual's order (segments, quantities)."""
    return np.concatenate([eps[seg.r][q][seg.a:seg.a + seg.n]
                           for seg in prob.segments for q in prob.ds[seg.r].quantities])


def _unstacked(prob, vec):
    """A vector in the residual's order as record -> quantity -> samples (zero where unfitted)."""
    out = [{q: np.zeros(d.t_s.size) for q in d.quantities} for d in prob.ds]
    row = 0
    for seg in prob.segments:
        for q in prob.ds[seg.r].quantities:
            out[seg.r][q][seg.a:seg.a + seg.n] = vec[row:row + seg.n]
            row += seg.n
    return out


def _perturbed(prob, eps, noise, make_past):
    """A copy of prob on the records with noise[r][q]·eps[r][q] added to every signal: the
    same runs, each from the changed record's past, its state starting at the solved one."""
    clone = copy.copy(prob)
    clone.ds = [dataclasses.replace(d, signals={q: (x + noise[r][q] * eps[r][q] if q in eps[r] else x)
                                                for q, x in d.signals.items()})
                for r, d in enumerate(prob.ds)]
    clone.pasts = [make_past(d, op) for d, op in zip(clone.ds, prob.ops)]
    segs = []
    for seg in prob.segments:
        s = copy.copy(seg)
        s.z = seg.z.copy()
        if callable(seg.past):
            s.past = _MemoPast(clone.pasts[seg.r].at(seg.a)[0])
        segs.append(s)
    clone.segments = segs
    clone._cache = None
    return clone
