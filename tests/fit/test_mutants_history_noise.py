"""The pasts' part of the fit's covariance (nip_twin/fit/history_noise.py) against its closed
form on a linear stand-in problem: the tests behind its mutation score (docs/RELIABILITY.md
"Mutation testing").

The stand-in has the attributes of nip_twin.fit.problem.Problem that past_noise_covariance
reads (ds, ops, segments with r, a, n, past, z; fun) and a model linear in u whose runs
each add β times the record's x1 one sample before the run (its "past"): m_k = Σ_i u_i
G_i[k] + β x1[a − 1] on every signal. With data x = m + σ ε the whitened residual of run s
changes by ε_q − β (σ_x1/σ_q) ε_x1[a_s − 1] on signal q, so (module docstring)
h(ε) = β Σ_s ε_x1[a_s − 1] J⁺w_s (w_s: σ_x1/σ_q on the rows of run s, else 0), its cross
term with d = −J⁺ε is X = −β Σ_s (J⁺w_s)(J⁺[:, row_s])ᵀ (row_s: the residual row of sample
a_s − 1 of x1 where a run fits it, else no term), and E[hhᵀ] over the module's own draws
(default_rng(seed), one standard normal per sample of each record's each signal, in order)
is the mean of h hᵀ over the same ε. Like the fit's state solve, the stand-in's fun writes
each run's state z, so a copy that is not one shows on the problem.
No fixture; the file runs in well under a second.
"""
import numpy as np
import pytest

from nip_twin.fit import history_noise as H
from nip_twin.fit.dataset import Dataset

TS = 4e-4
N = 40
SIGMA = {"x1": 2e-9, "x2": 5e-9}
BETA = 0.7


class _Past:
    """make_past's product: at(a) -> (past callable, state guess); the past gives x1[a − 1]."""

    def __init__(self, d, op):
        self.d, self.op = d, op

    def at(self, a):
        v = float(self.d.signals["x1"][a - 1])
        return (lambda theta, v=v: (np.full(np.shape(theta), v),)), np.zeros(4)


class _Seg:
    def __init__(self, r, a, n, past):
        self.r, self.a, self.n, self.past = r, a, n, past
        self.z = np.zeros(4)


class _Toy:
    """Problem's interface for past_noise_covariance (module docstring)."""

    def __init__(self, ds, runs, g, held=()):
        self.ds, self.ops, self.g = ds, [f"operating point {r}" for r in range(len(ds))], g
        self.pasts = [_Past(d, op) for d, op in zip(ds, self.ops)]
        self.segments = []
        for r, a, n in runs:
            past = "constant" if (r, a) in held else self.pasts[r].at(a)[0]
            self.segments.append(_Seg(r, a, n, past))
        self._cache = None

    def rows(self):
        out, row = {}, 0
        for seg in self.segments:
            for q in self.ds[seg.r].quantities:
                for k in range(seg.n):
                    out[(seg.r, q, seg.a + k)] = row + k
                row += seg.n
        return out, row

    def fun(self, u):
        parts = []
        for seg in self.segments:
            d = self.ds[seg.r]
            hist = float(seg.past(np.zeros(1))[0][0]) if callable(seg.past) else 0.0
            for q in d.quantities:
                k = slice(seg.a, seg.a + seg.n)
                model = np.asarray(u) @ self.g[seg.r][q][:, k] + BETA * hist
                parts.append((d.signals[q][k] - model) / SIGMA[q])
            seg.z = seg.z + 1.0               # the fit's state solve writes the run's state
        return np.concatenate(parts)

    def jac(self):
        _, size = self.rows()
        j = np.zeros((size, len(self.g[0]["x1"])))
        row = 0
        for seg in self.segments:
            for q in self.ds[seg.r].quantities:
                j[row:row + seg.n] = -self.g[seg.r][q][:, seg.a:seg.a + seg.n].T / SIGMA[q]
                row += seg.n
        return j


def toy(p=2, runs=((0, 5, 12), (0, 17, 12), (0, 29, 11), (1, 3, 20)), held=(), seed=1, sign=1.0):
    """Two records of N samples (x1, x2); the runs (record, first sample, length)."""
    rng = np.random.default_rng(seed)
    g = [{q: sign * 1e-7 * rng.normal(size=(p, N)) for q in SIGMA} for _ in range(2)]
    ds = [Dataset(np.arange(N) * TS, {q: 1e-7 * rng.normal(size=N) for q in SIGMA}, 10.0, name=f"r{i}")
          for i in range(2)]
    return _Toy(ds, runs, g, held)


def closed_form(prob, draws, seed):
    """C_past from h(ε) = β Σ_s ε_x1[a_s − 1] J⁺w_s (module docstring of this file)."""
    jp = np.linalg.pinv(prob.jac())
    rows, size = prob.rows()
    live = [s for s in prob.segments if callable(s.past)]
    v = []
    for s in live:
        w = np.zeros(size)
        for q in prob.ds[s.r].quantities:
            for k in range(s.n):
                w[rows[(s.r, q, s.a + k)]] = SIGMA["x1"] / SIGMA[q]
        v.append(jp @ w)
    x = np.zeros((jp.shape[0], jp.shape[0]))
    for s, vs in zip(live, v):
        row = rows.get((s.r, "x1", s.a - 1))
        if row is not None:
            x -= BETA * np.outer(vs, jp[:, row])
    rng = np.random.default_rng(seed)
    acc = np.zeros_like(x)
    for _ in range(draws):
        eps = [{q: rng.standard_normal(d.t_s.size) for q in d.quantities} for d in prob.ds]
        h = BETA * sum(eps[s.r]["x1"][s.a - 1] * vs for s, vs in zip(live, v))
        acc += np.outer(h, h)
    return acc / draws + x + x.T, x


def run(prob, u, **kw):
    noise = [dict(SIGMA) for _ in prob.ds]
    return H.past_noise_covariance(prob, u, prob.jac(), noise, _Past, **kw)


def test_the_closed_form():
    """Four runs over two records, each from its past (the first three of record 0 one after
    another: the last sample of one run is the past of the next), the module's 30 draws:
    C_past equal to the closed form to rounding, for the model and its negative (the rows of
    J⁺ change sign); the cross term alone (the part that does not depend on the draws) is
    not zero."""
    u = np.array([0.3, -1.2])
    for sign in (1.0, -1.0):                 # the model's sign: J⁺'s rows of either sign
        prob = toy(sign=sign)
        c = run(prob, u)
        want, x = closed_form(prob, H.DRAWS, 0)
        assert H.DRAWS == 30
        assert np.abs(x).max() > 0.05 * np.abs(want).max()
        assert np.allclose(c, want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
        assert np.array_equal(c, c.T)


def test_draws_and_seed():
    """draws and seed choose the draws (the default_rng(seed) stream); the same seed gives the
    same matrix, another seed another; at u away from the data the result is the same (the
    model is linear: h does not depend on u)."""
    prob = toy(p=3)
    u = np.array([0.1, 0.2, -0.4])
    for draws, seed in ((3, 7), (1, 0), (5, 2)):
        c = run(prob, u, draws=draws, seed=seed)
        assert np.allclose(c, closed_form(prob, draws, seed)[0], rtol=1e-9, atol=1e-12 * np.abs(c).max())
    assert np.array_equal(run(prob, u, draws=4, seed=3), run(prob, u, draws=4, seed=3))
    assert not np.allclose(run(prob, u, draws=4, seed=3), run(prob, u, draws=4, seed=4))
    assert np.allclose(run(prob, u + 5.0, draws=4, seed=3), run(prob, u, draws=4, seed=3), rtol=1e-6)


def test_nothing_from_a_held_past():
    """Zero where no run starts from a measured past, with no parameter, or with no draws;
    a run with a held past adds nothing of its own (the closed form without it)."""
    u = np.array([0.3, -1.2])
    every = [(0, 5, 12), (0, 17, 12), (0, 29, 11), (1, 3, 20)]
    prob = toy(held={(r, a) for r, a, _ in every})
    assert np.array_equal(run(prob, u), np.zeros((2, 2)))
    prob = toy()
    assert np.array_equal(run(prob, u, draws=0), np.zeros((2, 2)))
    c = H.past_noise_covariance(prob, np.zeros(0), np.zeros((prob.rows()[1], 0)), [dict(SIGMA)] * 2, _Past)
    assert c.shape == (0, 0)
    prob = toy(held={(1, 3)})
    c = run(prob, u, draws=6, seed=5)
    assert np.allclose(c, closed_form(prob, 6, 5)[0], rtol=1e-9, atol=1e-12 * np.abs(c).max())


def test_the_problem_is_left_as_it_is():
    """Each draw runs on copies: the problem's records, pasts, runs and states are the same
    objects with the same values afterwards (one fun call at u writes its states once)."""
    prob = toy()
    u = np.array([0.3, -1.2])
    ds, pasts, segs = list(prob.ds), list(prob.pasts), list(prob.segments)
    signals = [{q: x.copy() for q, x in d.signals.items()} for d in prob.ds]
    past_fns = [s.past for s in segs]
    run(prob, u, draws=3)
    assert prob.ds == ds and all(a is b for a, b in zip(prob.ds, ds))
    assert all(a is b for a, b in zip(prob.pasts, pasts)) and all(a is b for a, b in zip(prob.segments, segs))
    for d, sig in zip(prob.ds, signals):
        assert all(np.array_equal(d.signals[q], sig[q]) for q in sig)
    assert [s.past for s in prob.segments] == past_fns
    assert all(np.array_equal(s.z, np.ones(4)) for s in prob.segments)       # r0 = fun(u): once


def test_stacking():
    """_stacked and _unstacked: the residual's order (runs, then each record's signals), zero
    where no run fits a sample; one the inverse of the other on the fitted samples."""
    prob = toy()
    rows, size = prob.rows()
    vec = np.arange(size, dtype=float) + 1.0
    out = H._unstacked(prob, vec)
    for (r, q, k), row in rows.items():
        assert out[r][q][k] == vec[row]
    fitted = {(r, q, k) for r, q, k in rows}
    for r, d in enumerate(prob.ds):
        for q in d.quantities:
            for k in range(N):
                if (r, q, k) not in fitted:
                    assert out[r][q][k] == 0.0
    assert np.array_equal(H._stacked(prob, out), vec)


def test_perturbed_copy():
    """_perturbed: the records with noise·ε added to each signal (a signal ε does not name
    kept), the pasts rebuilt from the changed records at their operating points, each run a copy with a copied state and
    the changed record's past; the original untouched."""
    prob = toy()
    rng = np.random.default_rng(4)
    eps = [{"x1": rng.normal(size=N)}, {"x1": rng.normal(size=N), "x2": rng.normal(size=N)}]
    noise = [{"x1": 3.0, "x2": 4.0}, {"x1": 5.0, "x2": 6.0}]
    clone = H._perturbed(prob, eps, noise, _Past)
    assert clone is not prob and clone.segments is not prob.segments
    for r, d in enumerate(clone.ds):
        for q in d.quantities:
            want = prob.ds[r].signals[q] + (noise[r][q] * eps[r][q] if q in eps[r] else 0.0)
            assert np.array_equal(d.signals[q], want)
        assert d.name == prob.ds[r].name
    for s, o in zip(clone.segments, prob.segments):
        assert s is not o and (s.r, s.a, s.n) == (o.r, o.a, o.n)
        assert s.z is not o.z and np.array_equal(s.z, o.z)
        want = clone.ds[s.r].signals["x1"][s.a - 1]
        assert s.past(np.zeros(2))[0].tolist() == [want, want]
    assert clone._cache is None
    assert [p.op for p in clone.pasts] == prob.ops and all(p.d is d for p, d in zip(clone.pasts, clone.ds))
    prob.segments[1].past = "constant"
    clone = H._perturbed(prob, eps, noise, _Past)
    assert clone.segments[1].past == "constant"
