"""Exact D-subdivision of two rolls coupled through the linearised nip (any rolls)

    m1 x1'' + c1 x1' + k1 x1 = -n,   m2 x2'' + c2 x2' + k2 x2 = +n,   y = x1 - x2,
    n(t) = kc (y - ce y(t - tau)) + d y'    (nip force about N0: docs/model.md eq. (17), D = d)

with P_i(lambda) = m_i lambda^2 + c_i lambda + k_i [N/m], all m_i, c_i, k_i > 0, kc, d >= 0,
kd = ce kc >= 0 the delayed stiffness [N/m], tau > 0 [s]. x_i = -/+ n/P_i gives
y (1 + n H) = 0 with H = 1/P1 + 1/P2 (the rolls' receptances in series), so the roots are those of

    F(lambda) = P1 P2 + (kc (1 - ce e^{-lambda tau}) + d lambda)(P1 + P2)
              = A(lambda) - kd e^{-lambda tau} S(lambda),
    A = P1 P2 + (kc + d lambda) S   (degree 4, the undelayed system: Hurwitz),
    S = P1 + P2                     (degree 2, Hurwitz),
    R(omega) := A(i omega)/S(i omega) = P1 P2/(P1 + P2) + kc + i d omega.

Boundary lambda = i omega:  R(omega) = kd e^{-i omega tau}, i.e.
    |R(omega)| = kd   and   G(omega) := (omega tau + phi(omega)) / 2 pi  is an integer,
phi(omega) = arg R(omega), continuous from phi(0) = 0: the sum of the phases of the factors
(i omega - r) over the roots r of A minus those over the roots of S (each in (-pi/2, pi/2)).
lambda = 0 is never a root: F(0) = k1 k2 + kc (1 - ce)(k1 + k2) > 0 for ce < 1
(kd < R(0) = k1 k2/(k1 + k2) + kc is required).

Continuation in kd at fixed (tau, kc, d): at kd = 0 every root is in Re < 0 (A Hurwitz; a
retarded equation has no roots from Re = +inf), and a root i omega crosses when kd passes
|R(omega)|, with  d lambda/d kd = 1 / (kd (R'/R + tau)),  Re(R'/R + tau) = dG/d omega * 2 pi:
it enters Re > 0 where G increases and leaves where G decreases. Summing over the crossings
with |R| < kd, i.e. over the sublevel set {omega > 0 : |R(omega)| < kd} = U_i (a_i, b_i)
(at most two intervals: |A|^2 - kd^2 |S|^2 is a quartic in omega^2), the signed count of
integer levels of G on each interval is floor(G(b_i)) - floor(G(a_i)), whether or not G is
monotone there:

    N_unstable = 2 sum_i ( floor G(b_i) - floor G(a_i) ).

The endpoints depend on (kc, d, kd) only (the thickness), G is linear in tau (the speed).
The identical-roll equation of lobes.py is the special case P1 = P2 (A = P (P + 2 kc + 2 d
lambda), S = 2 P: the factor P cancels in R).

Everything is vectorised (numpy broadcasting); root finding by scipy.optimize.elementwise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import elementwise

__all__ = ["receptance_ratio", "polynomials", "sublevel_endpoints", "boundary_phase",
           "endpoint_levels", "unstable_root_count", "Crossing", "crossings"]

TWO_PI = 2.0 * np.pi
#: Largest number of endpoints of the sublevel set (a quartic in omega^2).
SLOTS = 4


def _arrays(coeffs):
    arrs = [np.asarray(a, dtype=float) for a in coeffs]
    names = ("m1", "c1", "k1", "m2", "c2", "k2", "kc", "d", "kd")
    for name, a in zip(names, arrs):
        bad = (a < 0) if name in ("kc", "d", "kd") else (a <= 0)
        if np.any(bad) or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be {'>= 0' if name in ('kc', 'd', 'kd') else '> 0'} "
                             f"and finite, got {a}")
    return np.broadcast_arrays(*arrs)


def receptance_ratio(omega, m1, c1, k1, m2, c2, k2, kc, d):
    """R(omega) = P1 P2/(P1 + P2) + kc + i d omega at lambda = i omega [N/m] (complex)."""
    w = np.asarray(omega, dtype=float)
    p1 = k1 - m1 * w * w + 1j * c1 * w
    p2 = k2 - m2 * w * w + 1j * c2 * w
    return p1 * p2 / (p1 + p2) + kc + 1j * d * w


def polynomials(m1, c1, k1, m2, c2, k2, kc, d):
    """Coefficients of A (..., 5) and S (..., 3), highest power first, in lambda / w0 with
    w0 = (a0/a4)^(1/4) [rad/s] (so A is monic with A(0) = 1); returns (A, S, w0)."""
    s2, s1, s0 = m1 + m2, c1 + c2, k1 + k2
    a4 = m1 * m2
    a3 = m1 * c2 + m2 * c1 + d * s2
    a2 = m1 * k2 + m2 * k1 + c1 * c2 + d * s1 + kc * s2
    a1 = c1 * k2 + c2 * k1 + d * s0 + kc * s1
    a0 = k1 * k2 + kc * s0
    w0 = (a0 / a4) ** 0.25
    scale = a4 * w0**4
    A = np.stack([a4 * w0**4, a3 * w0**3, a2 * w0**2, a1 * w0, a0], axis=-1) / scale[..., None]
    S = np.stack([s2 * w0**2, s1 * w0, s0], axis=-1) / scale[..., None]
    return A, S, w0


def _roots(poly):
    """Roots of stacked polynomials (..., n+1), highest power first (companion eigenvalues)."""
    n = poly.shape[-1] - 1
    comp = np.zeros(poly.shape[:-1] + (n, n))
    comp[..., 0, :] = -poly[..., 1:] / poly[..., :1]
    comp[..., np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.linalg.eigvals(comp)


def _log_margin(w, m1, c1, k1, m2, c2, k2, kc, d, kd):
    return np.log(np.abs(receptance_ratio(w, m1, c1, k1, m2, c2, k2, kc, d))) - np.log(kd)


def _brackets(m1, c1, k1, m2, c2, k2, kc, d, kd):
    """(has, lo, hi, args): up to 4 brackets [rad/s] of the endpoints of the sublevel set,
    shape (..., 4) (has: bracket present), and the coefficients broadcast for the polish."""
    m1, c1, k1, m2, c2, k2, kc, d, kd = _arrays((m1, c1, k1, m2, c2, k2, kc, d, kd))
    r0 = k1 * k2 / (k1 + k2) + kc
    if np.any(kd >= r0):
        raise ValueError(f"kd = {kd} must be < R(0) = k1 k2/(k1 + k2) + kc = {r0} (no static "
                         "divergence; c_e < 1 for the nip)")
    A, S, w0 = polynomials(m1, c1, k1, m2, c2, k2, kc, d)
    # |A(i w)|^2 = (a4 v^2 - a2 v + a0)^2 + v (a1 - a3 v)^2,  v = (w / w0)^2; likewise kd S
    a4, a3, a2, a1, a0 = (A[..., i] for i in range(5))
    s2, s1, s0 = (kd * S[..., i] for i in range(3))
    q = np.stack([a4 * a4,
                  a3 * a3 - 2 * a4 * a2,
                  a2 * a2 + 2 * a4 * a0 - 2 * a1 * a3 - s2 * s2,
                  a1 * a1 - 2 * a2 * a0 - (s1 * s1 - 2 * s0 * s2),
                  a0 * a0 - s0 * s0], axis=-1)
    v = _roots(q)
    cand = np.sort(np.where(v.real > 0, v.real, np.nan), axis=-1)
    top = np.nanmax(np.where(np.isnan(cand), -np.inf, cand), axis=-1, keepdims=True)
    cand = np.where(np.isnan(cand), np.where(np.isfinite(top), top, 1.0), cand)
    # test points c1/2, c1, (c1+c2)/2, c2, ..., c4, 2 c4 (in v; NaN candidates repeat the top)
    mids = 0.5 * (cand[..., 1:] + cand[..., :-1])
    tv = np.concatenate([0.5 * cand[..., :1],
                         np.stack([cand[..., :-1], mids], -1).reshape(cand.shape[:-1] + (-1,)),
                         cand[..., -1:], 2.0 * cand[..., -1:]], axis=-1)
    tw = np.sqrt(tv) * w0[..., None]
    ex = tuple(a[..., None] for a in (m1, c1, k1, m2, c2, k2, kc, d, kd))
    below = _log_margin(tw, *ex) < 0
    change = below[..., 1:] != below[..., :-1]
    order = np.argsort(~change, axis=-1, kind="stable")[..., :SLOTS]   # first four changes
    has = np.take_along_axis(change, order, -1)
    lo = np.take_along_axis(tw[..., :-1], order, -1)
    hi = np.take_along_axis(tw[..., 1:], order, -1)
    return has, lo, hi, ex


def sublevel_endpoints(m1, c1, k1, m2, c2, k2, kc, d, kd):
    """Endpoints [rad/s] of {omega > 0 : |R(omega)| < kd}, shape (..., 4), ascending, NaN-padded:
    the intervals are (e[..., 0], e[..., 1]) and (e[..., 2], e[..., 3]).

    The candidates are the roots of the quartic |A(i w)|^2 - kd^2 |S(i w)|^2 in u = w^2
    (companion eigenvalues, Re u > 0); the sign of |R| - kd at each candidate and between
    neighbours gives brackets, each refined on log|R(w)| - log kd (elementwise.find_root).
    A sublevel interval narrower than the eigenvalues' error (near a tangency |R| = kd,
    ~1e-8 relative) may be missed.
    """
    has, lo, hi, ex = _brackets(m1, c1, k1, m2, c2, k2, kc, d, kd)
    out = np.full(has.shape, np.nan)
    if np.any(has):
        args = tuple(np.broadcast_to(a, has.shape)[has] for a in ex)
        res = elementwise.find_root(_log_margin, (lo[has], hi[has]), args=args,
                                    tolerances=dict(xrtol=4 * np.finfo(float).eps, xatol=0.0))
        out[has] = res.x
    return out


def _phase(w, poly_roots, w0, r_value):
    """phi(w) = arg R(w), continuous from phi(0) = 0: the branch of the factor phases
    (sum over A's roots minus S's), the value of angle(R) (accurate to rounding)."""
    ra, rs = poly_roots
    if np.any(ra.real >= 0) or np.any(rs.real >= 0):
        raise RuntimeError("the undelayed two-roll system is not asymptotically stable")
    ws = w / w0

    def arg_sum(r):
        return np.sum(np.arctan2(ws[..., None] - r.imag[..., None, :], -r.real[..., None, :]), -1)

    branch = arg_sum(ra) - arg_sum(rs)
    principal = np.angle(r_value)
    return principal + TWO_PI * np.round((branch - principal) / TWO_PI)


def boundary_phase(omega, m1, c1, k1, m2, c2, k2, kc, d):
    """phi(omega) = arg R(omega) [rad], continuous in omega >= 0 from phi(0) = 0.

    omega has shape coefficients.shape + (n,) (or broadcasts to it)."""
    m1, c1, k1, m2, c2, k2, kc, d = _arrays((m1, c1, k1, m2, c2, k2, kc, d, 1.0))[:8]
    A, S, w0 = polynomials(m1, c1, k1, m2, c2, k2, kc, d)
    w = np.asarray(omega, dtype=float)
    ex = tuple(a[..., None] for a in (m1, c1, k1, m2, c2, k2, kc, d))
    return _phase(w, (_roots(A), _roots(S)), w0[..., None], receptance_ratio(w, *ex))


def endpoint_levels(m1, c1, k1, m2, c2, k2, kc, d, kd):
    """(omega_e, phi_e): the sublevel endpoints [rad/s] (see :func:`sublevel_endpoints`) and
    phi there [rad], shape (..., 4), NaN-padded. G at delay tau is (omega_e tau + phi_e)/2 pi."""
    e = sublevel_endpoints(m1, c1, k1, m2, c2, k2, kc, d, kd)
    ok = np.isfinite(e)
    phi = np.full(e.shape, np.nan)
    if np.any(ok):
        m1, c1, k1, m2, c2, k2, kc, d, kd = _arrays((m1, c1, k1, m2, c2, k2, kc, d, kd))
        phi = boundary_phase(np.where(ok, e, 0.0), m1, c1, k1, m2, c2, k2, kc, d)
        phi = np.where(ok, phi, np.nan)
    return e, phi


def _count(levels):
    """2 sum_i (floor G(b_i) - floor G(a_i)) over the last axis (NaN slots count 0)."""
    f = np.floor(np.nan_to_num(levels, nan=0.0))
    return (2 * (f[..., 1] - f[..., 0] + f[..., 3] - f[..., 2])).astype(int)


def unstable_root_count(m1, c1, k1, m2, c2, k2, kc, d, kd, tau):
    """Number of characteristic roots with Re lambda > 0 (conjugates counted):
    2 sum_i (floor G(b_i) - floor G(a_i)) (module docstring). No root finding in tau: the
    endpoints are computed once for the broadcast shape of the other coefficients, then
    broadcast against tau (so a (rows, 1) thickness column against a (1, cols) delay row costs
    one endpoint solve per row). Points exactly on a boundary may fall either way."""
    tau = np.asarray(tau, dtype=float)
    if np.any(tau <= 0) or not np.all(np.isfinite(tau)):
        raise ValueError(f"tau must be > 0 and finite, got {tau}")
    e, phi = endpoint_levels(m1, c1, k1, m2, c2, k2, kc, d, kd)
    return _count((e * tau[..., None] + phi) / TWO_PI)


@dataclass(frozen=True)
class Crossing:
    """A stability-boundary crossing as the parameter p increases.

    p: parameter value; omega: crossing frequency [rad/s]; edge: 0 where the level G of the
    lower end a_i of a sublevel interval passes an integer, 1 at an upper end b_i;
    direction: +1 a pair of roots enters Re > 0 as p increases, -1 it leaves;
    count_before, count_after: roots in Re > 0 just below / above p."""

    p: float
    omega: float
    edge: int
    direction: int
    count_before: int
    count_after: int


def _levels_at(p, coeffs):
    c = [np.broadcast_to(np.asarray(a, dtype=float), p.shape) for a in coeffs(p)]
    e, phi = endpoint_levels(*c[:9])
    return e, (e * c[9][..., None] + phi) / TWO_PI


def _drop_pairs(e, n_keep):
    """Indices of the valid slots of e kept after removing adjacent pairs of smallest gap
    (an interval born, vanished, split or merged) until n_keep remain."""
    idx = list(np.flatnonzero(np.isfinite(e)))
    while len(idx) > n_keep:
        gaps = [e[idx[k + 1]] - e[idx[k]] for k in range(len(idx) - 1)]
        k = int(np.argmin(gaps))
        del idx[k:k + 2]
    return idx


def crossings(coeffs, p_lo, p_hi, *, n_grid=400, event_rtol=1e-13):
    """All stability-boundary crossings for p in [p_lo, p_hi].

    coeffs(p) -> (m1, c1, k1, m2, c2, k2, kc, d, kd, tau), vectorised over a 1-D array p.

    Method: on an n_grid sampling, the endpoints of the sublevel set and their levels G are
    tracked slot by slot; every integer between floor G at the two ends of a cell is a
    crossing of that endpoint (however many fall in one cell, so the two edges of a stripe
    thinner than the sampling step are both found: they lie on different endpoints), refined
    by a bracketing root finder on G(p) - j. Cells where the number of endpoints changes (an
    interval born, vanished, split or merged) are bisected to event_rtol (p_hi - p_lo) and
    the new pair of endpoints matched out. Missed: an interval born and vanished again within
    one cell, or one endpoint's G turning back across an integer within one cell.
    Returns (list[Crossing] sorted by p, count at p_lo).
    """
    p_lo, p_hi = float(p_lo), float(p_hi)
    if not p_hi > p_lo:
        raise ValueError(f"need p_hi > p_lo, got [{p_lo}, {p_hi}]")
    p = np.linspace(p_lo, p_hi, int(n_grid))
    e, lev = _levels_at(p, coeffs)
    tol = event_rtol * (p_hi - p_lo)
    nv = np.sum(np.isfinite(e), axis=-1)
    new = []
    while True:   # bisect the cells where the number of endpoints changes (no polish needed)
        split = np.flatnonzero((nv[1:] != nv[:-1]) & (np.diff(p) > tol))
        if split.size == 0:
            break
        pm = 0.5 * (p[split] + p[split + 1])
        c = [np.broadcast_to(np.asarray(a, dtype=float), pm.shape) for a in coeffs(pm)]
        p = np.insert(p, split + 1, pm)
        nv = np.insert(nv, split + 1, np.sum(_brackets(*c[:9])[0], axis=-1))
        new.append(pm)
    if new:
        keep = ~np.isin(p, np.concatenate(new))
        e_all = np.full((p.size, SLOTS), np.nan)
        lev_all = np.full((p.size, SLOTS), np.nan)
        e_all[keep], lev_all[keep] = e, lev
        e_all[~keep], lev_all[~keep] = _levels_at(p[~keep], coeffs)
        e, lev = e_all, lev_all
    count0 = int(_count(lev[0]))
    found = []    # (cell, slot_left, slot_right, level j, rising)
    for i in np.flatnonzero(np.any(np.floor(np.nan_to_num(lev[1:], nan=-1))
                                   != np.floor(np.nan_to_num(lev[:-1], nan=-1)), axis=-1)
                            | (nv[1:] != nv[:-1])):
        n = min(nv[i], nv[i + 1])
        left, right = _drop_pairs(e[i], n), _drop_pairs(e[i + 1], n)
        for sl, sr in zip(left, right):
            f0, f1 = np.floor(lev[i, sl]), np.floor(lev[i + 1, sr])
            for j in np.arange(min(f0, f1) + 1, max(f0, f1) + 1):
                found.append((i, sl, sr, j, f1 > f0))
    if not found:
        return [], count0
    cell, sl, sr, jj, rising = (np.array(x) for x in zip(*found))
    pc = 0.5 * (p[cell] + p[cell + 1])
    same = (sl == sr) & (nv[cell] == nv[cell + 1])

    def g_minus_j(q, slot, j):
        return np.take_along_axis(_levels_at(q, coeffs)[1], slot[:, None], -1)[:, 0] - j

    if np.any(same):
        res = elementwise.find_root(g_minus_j, (p[cell[same]], p[cell[same] + 1]),
                                    args=(sl[same], jj[same]),
                                    tolerances=dict(xrtol=4 * np.finfo(float).eps,
                                                    xatol=1e-15 * (p_hi - p_lo)))
        pc[same] = np.where(res.success, res.x, pc[same])
    e_c, _ = _levels_at(pc, coeffs)
    omega = np.take_along_axis(e_c, sr[:, None], -1)[:, 0]
    edge = sr % 2
    delta = np.where(rising == (edge == 1), 2, -2)
    out, count = [], count0
    for k in np.argsort(pc, kind="stable"):
        out.append(Crossing(float(pc[k]), float(omega[k]), int(edge[k]), int(np.sign(delta[k])),
                            count, count + int(delta[k])))
        count += int(delta[k])
    return out, count0
