"""Floquet multipliers of the nip's periodic orbits (docs/analysis.md "Periodic orbits").

Two methods on the same orbit (:class:`.orbits.Orbit`):

* :class:`Hill` / :func:`floquet_multipliers` — the Hill matrix of the delayed variational
  equation, with the delay exact (e^{−σ_j τ}), roots by Newton tracked from guesses (the
  equilibrium's roots at the Hopf point, then the previous point of a branch). Fast (a few ms).
* :func:`monodromy_multipliers` — the monodromy operator of the 4-dimensional variational
  equation w' = A(t) w + b(t) e_v η(t − τ), w = (ξ1, ν1, ξ2, ν2), η = ξ1 − ξ2, discretised on
  M RK4 steps per period (delayed values by Lagrange interpolation on the history grid, as
  :mod:`nip_twin.integrator` does for the model), dominant eigenvalues by ARPACK
  (scipy.sparse.linalg.eigs). Global (sees every dominant multiplier); slower (≈ 0.1–0.2 s).

The multiplier of the phase (μ = 1) is the trivial one; the orbit is stable when every other
|μ| < 1.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse.linalg import LinearOperator, eigs

from ..model import contact_force, pack
from ..params import NipParameters
from .harmonic_balance import Balance, Orbit, _force_partials, _roll_polys

__all__ = ["HILL_HARMONICS", "Hill", "hopf_guesses", "floquet_exponents", "floquet_multipliers",
           "monodromy_multipliers"]

#: Harmonics of the perturbation in the Hill matrix (docs/analysis.md: multipliers converge
#: to 1e-6 at 16 in contact; with contact loss the AFT grid limits them, not this).
HILL_HARMONICS = 16


def hopf_guesses(pc: NipParameters, hopf, amplitude_x1_m: float, count: int = 6) -> list[complex]:
    """Floquet-exponent guesses for a small orbit born at ``hopf``: the rightmost characteristic
    roots of the equilibrium at the Hopf point (the orbit's exponents at zero amplitude, mod iω),
    with the critical pair replaced by the normal form's nontrivial exponent 2 g2 r²."""
    from ..model import first_order_system
    from .roots import rightmost_roots

    a0, a1 = first_order_system(pc)
    omega_c = 2 * math.pi * hopf.chatter_frequency_Hz
    roots = [r.value for r in rightmost_roots(a0, a1, pc.delay_s, count=count)]
    return [2 * hopf.g2 * amplitude_x1_m**2] + [r for r in roots if abs(r - 1j * omega_c) > 1e-6 * omega_c]


def _lagrange_weights(frac: float, q: int) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (−q/2+1 … q/2) and weights of q-point Lagrange interpolation at ``frac`` ∈ [0, 1)."""
    nodes = np.arange(-q // 2 + 1, q // 2 + 1, dtype=float)
    w = np.ones(q)
    for j in range(q):
        for m in range(q):
            if m != j:
                w[j] *= (frac - nodes[m]) / (nodes[j] - nodes[m])
    return nodes.astype(int), w


def _toeplitz_coeffs(values, n):
    """Two-sided Fourier coefficients g(m), m = −n … n (index m + n), of samples on the grid."""
    f = np.fft.fft(values) / len(values)
    return np.r_[f[-n:], f[:n + 1]]


class Hill:
    """Floquet exponents of an orbit from its Hill matrix (the harmonic form of the
    variational equation): with z(t) = e^{λt} p(t), p T-periodic with harmonics p_k (k = −K … K),
    σ_k = λ + i k ω, and the force's partials a, b, c on the orbit (Fourier coefficients â, b̂, ĉ)::

        T(λ) = diag(P1 P2)(σ_k) + diag(P1 + P2)(σ_k) Q(λ),
        Q_kj = â(k − j) + b̂(k − j) e^{−σ_j τ} + ĉ(k − j) σ_j

    det T(λ) = 0 are the exponents of the full 4-dimensional problem (the 2-DOF Hill matrix
    reduced by its Schur complement: no root is lost, for identical rolls the symmetric mode is
    the factor P). μ = e^{λT}; λ is defined mod iω. Newton on det T: λ ← λ − 1/tr(T⁻¹T′),
    deflated by the roots already found and their images ± iω."""

    def __init__(self, orbit: Orbit, harmonics: int | None = None):
        p = orbit.params
        bal = Balance(p, orbit.parameter, orbit.harmonics, orbit.y_ref_m, 1.0, 1.0, orbit.grid)
        value = getattr(p, bal.attr)
        _, pv, _, _, tau, polys = bal.constants(value)
        delta, delta_tau, rate, force = bal.samples(orbit.coefficients, orbit.omega, value)
        ga, gb, gc = _force_partials(delta, delta_tau, pv, force > 0.0)
        k = min(orbit.harmonics, HILL_HARMONICS) if harmonics is None else int(harmonics)
        idx = np.subtract.outer(np.arange(2 * k + 1), np.arange(2 * k + 1)) + 2 * k
        self.qa, self.qb, self.qc = (_toeplitz_coeffs(g, 2 * k)[idx] for g in (ga, gb, gc))
        self.kw = 1j * orbit.omega * np.arange(-k, k + 1)
        self.tau, self.polys, self.omega, self.period = tau, polys, orbit.omega, orbit.period_s

    def matrices(self, lam):
        sig = lam + self.kw
        (m1, c1, k1), (m2, c2, k2) = self.polys
        p1, p2 = m1 * sig**2 + c1 * sig + k1, m2 * sig**2 + c2 * sig + k2
        d1, d2 = 2 * m1 * sig + c1, 2 * m2 * sig + c2
        ed = np.exp(-sig * self.tau)
        q = self.qa + self.qb * ed + self.qc * sig
        dq = self.qb * (-self.tau * ed) + self.qc
        s, ds = p1 + p2, d1 + d2
        t = np.diag(p1 * p2) + s[:, None] * q
        dt = np.diag(d1 * p2 + p1 * d2) + ds[:, None] * q + s[:, None] * dq
        return t, dt

    def newton(self, lam0, deflate=(), tol=1e-10, maxiter=40, images=3):
        """Root of det T near ``lam0`` (Im in (−ω/2, ω/2]) by Newton, λ ← λ − 1/(tr(T⁻¹T′) −
        Σ 1/(λ − d)), deflated by ``deflate`` and their images ± j iω (j ≤ ``images``); NaN if
        it does not converge."""
        lam = complex(lam0)
        shifts = 1j * self.omega * np.arange(-images, images + 1)
        poles = np.array([d + s for d in deflate for s in shifts], dtype=complex)
        for _ in range(maxiter):
            t, dt = self.matrices(lam)
            try:
                g = np.trace(np.linalg.solve(t, dt))
            except np.linalg.LinAlgError:
                break
            with np.errstate(divide="ignore", invalid="ignore"):
                if len(poles):
                    g -= np.sum(1.0 / (lam - poles))
                step = 1.0 / g
            if not np.isfinite(step):
                break
            lam -= step
            if abs(step) <= tol * (1.0 + abs(lam)):
                n = math.floor(lam.imag / self.omega + 0.5)
                return lam - 1j * n * self.omega
        return complex("nan")


def _collect(lams, period):
    """Multipliers e^{λT} of the exponents and their conjugates, largest |μ| first, deduplicated."""
    out = []
    for lam in lams:
        if not np.isfinite(lam):
            continue
        mu = np.exp(lam * period)
        cands = [mu] if abs(mu.imag) <= 1e-9 * abs(mu) else [mu, np.conj(mu)]
        for c in cands:
            if all(abs(c - o) > 1e-7 * max(1.0, abs(c)) for o in out):
                out.append(c)
    out = np.array(out, dtype=complex)
    return out[np.argsort(-np.abs(out))]


def floquet_exponents(orbit: Orbit, guesses) -> tuple[np.ndarray, complex]:
    """(nontrivial exponents λ [1/s] found by Newton from ``guesses``, trivial exponent ≈ 0).

    Each guess is polished on the Hill matrix (:class:`Hill`), deflated by the trivial root and
    those already found, so two guesses cannot land on one root."""
    hill = Hill(orbit)
    trivial = hill.newton(0.0)
    found: list[complex] = []
    same = 1e-8 * (1.0 + orbit.omega)
    for g in guesses:
        known = [trivial] + found + [np.conj(f) for f in found]
        lam = hill.newton(g, deflate=known)
        if np.isfinite(lam) and min(abs(lam - k) for k in known) > same:
            found.append(lam)
    return np.array(found, dtype=complex), trivial


def floquet_multipliers(orbit: Orbit, guesses=None, count: int = 8) -> tuple[np.ndarray, complex, np.ndarray]:
    """(nontrivial multipliers, largest |μ| first; trivial multiplier; exponents λ [1/s]).

    ``guesses``: exponents to start Newton from (e.g. the previous point of a branch); default
    the ``count`` rightmost characteristic roots of the equilibrium at the same parameters
    (exact at the Hopf point, where the orbit's exponents are those roots mod iω). Tracking
    from the equilibrium cannot see a multiplier that overtakes from the bulk (|μ| ≲ 0.85 here):
    :func:`monodromy_multipliers` computes the dominant ones globally (slower), and the tests
    compare the two along branches."""
    if guesses is None:
        from ..model import first_order_system
        from .roots import rightmost_roots

        a0, a1 = first_order_system(orbit.params)
        guesses = [r.value for r in rightmost_roots(a0, a1, orbit.params.delay_s, count=count)]
        guesses += [-0.01 / orbit.period_s, 0.01 / orbit.period_s]   # a real exponent near the trivial one
    lams, trivial = floquet_exponents(orbit, guesses)
    if not np.isfinite(trivial) or len(lams) == 0:
        # degenerate Hill problem (at a fold the trivial root is double): the global method
        mult, triv = monodromy_multipliers(orbit)
        lams = np.log(mult.astype(complex)) / orbit.period_s
        return mult, triv, lams
    return _collect(lams, orbit.period_s), complex(np.exp(trivial * orbit.period_s)), lams


def monodromy_multipliers(orbit: Orbit, steps: int | None = None, count: int = 12, stencil: int = 6
                          ) -> tuple[np.ndarray, complex]:
    """(nontrivial multipliers sorted by |μ| descending, trivial multiplier) of ``orbit``.

    The variational equation (4-dimensional, only η = ξ1 − ξ2 delayed) is integrated over one
    period with ``steps`` RK4 steps (default 96) from the initial data Z = (w(0), η on the
    history grid t_j = j T/steps, j = −L … −1, covering [−τ, 0]); η(t − τ) at the stage times by
    ``stencil``-point Lagrange interpolation. The monodromy U maps Z to Z(T) (the history shifts
    by one period, the newest period comes from the integration) — a sparse operator of size
    4 + L whose ``count`` largest eigenvalues ARPACK finds. Requires τ > T (always the case for
    the nip: τ ≈ 17 T).
    """
    m_steps = 96 if steps is None else int(steps)
    p = orbit.params
    tau, period = p.delay_s, orbit.period_s
    dt = period / m_steps
    q = stencil
    shift = tau / dt                               # τ in steps
    # coefficients at t_i and t_i + dt/2 (i = 0 … M): a = ∂N/∂δ, b = ∂N/∂δ_τ, c = ∂N/∂δ'
    ts = np.arange(2 * m_steps + 1) * dt / 2
    now, past = orbit.evaluate(ts), orbit.evaluate(ts - tau)
    d0 = p.penetration_m
    pv = pack(p)
    force = contact_force(d0 + now["y"], d0 + past["y"], now["y_rate"], pv)
    ga, gb, gc = _force_partials(d0 + now["y"], d0 + past["y"], pv, force > 0.0)
    # delayed-value rows: stage offsets 0, 1/2, 1 (in steps) minus τ
    bases, weights = [], []
    for cst in (0.0, 0.5, 1.0):
        x = cst - shift
        base = math.floor(x)
        offs, w = _lagrange_weights(x - base, q)
        bases.append(base + offs)
        weights.append(w)
    jmin = min(int(b[0]) for b in bases)
    jmax = m_steps - 1 + max(int(b[-1]) for b in bases)
    if jmax > 0:
        raise ValueError(f"delay τ = {tau:g} s must exceed the period T = {period:g} s plus the stencil")
    n_hist = -jmin                                  # history η_j, j = −L … −1
    n_win = 4 + n_hist
    # column of η_j in Z: j <= −1 -> 4 + (j + L); η_0 = w(0)[0] − w(0)[2]
    delayed = np.zeros((3, m_steps, n_win))
    for s, (bj, w) in enumerate(zip(bases, weights)):
        for i in range(m_steps):
            for jj, ww in zip(bj + i, w):
                if jj == 0:
                    delayed[s, i, 0] += ww
                    delayed[s, i, 2] -= ww
                else:
                    delayed[s, i, 4 + jj + n_hist] += ww
    # the window actually touched (the rest of the history only shifts)
    used = np.flatnonzero(np.any(delayed != 0, axis=(0, 1)))
    cols = np.union1d(np.arange(4), used)
    dl = delayed[:, :, cols]
    (m1, c1, k1), (m2, c2, k2) = _roll_polys(p)

    def deriv(w, a, b, cc, dly):
        eta, etad = w[0] - w[2], w[1] - w[3]
        dn = a * eta + b * dly + cc * etad
        return np.array([w[1], (-c1 * w[1] - k1 * w[0] - dn) / m1, w[3], (-c2 * w[3] - k2 * w[2] + dn) / m2])

    w = np.zeros((4, len(cols)))
    w[:, :4] = np.eye(4)
    eta_rows = np.empty((m_steps, len(cols)))
    for i in range(m_steps):
        j0, jh, j1 = 2 * i, 2 * i + 1, 2 * i + 2
        k1_ = deriv(w, ga[j0], gb[j0], gc[j0], dl[0, i])
        k2_ = deriv(w + 0.5 * dt * k1_, ga[jh], gb[jh], gc[jh], dl[1, i])
        k3_ = deriv(w + 0.5 * dt * k2_, ga[jh], gb[jh], gc[jh], dl[1, i])
        k4_ = deriv(w + dt * k3_, ga[j1], gb[j1], gc[j1], dl[2, i])
        w = w + dt / 6 * (k1_ + 2 * k2_ + 2 * k3_ + k4_)
        eta_rows[i] = w[0] - w[2]
    n = n_win

    def matvec(z):
        z = np.asarray(z).ravel()
        zc = z[cols]
        out = np.empty(n, dtype=z.dtype)
        out[:4] = w @ zc
        hist = z[4:]
        # new η'_j = η(T + j dt): old η_{j+M} (j + M ≤ −1), η_0 (j = −M), new (j + M ≥ 1)
        out[4:4 + n_hist - m_steps] = hist[m_steps:]
        out[4 + n_hist - m_steps] = z[0] - z[2]
        out[4 + n_hist - m_steps + 1:] = eta_rows[:-1] @ zc
        return out

    op = LinearOperator((n, n), matvec=matvec, dtype=float)
    k = min(count + 1, n - 2)
    vals = eigs(op, k=k, which="LM", v0=np.ones(n), return_eigenvectors=False, tol=1e-12, maxiter=20 * n)
    vals = vals[np.argsort(-np.abs(vals))]
    it = int(np.argmin(np.abs(vals - 1.0)))
    return np.delete(vals, it), complex(vals[it])
