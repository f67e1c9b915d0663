"""Exact D-subdivision of the scalar regenerative chatter equation

    m y'' + c y' + k y - K y(t - tau) = 0,     m [kg], c [N s/m], k, K [N/m], tau [s],
    m, c, k > 0, K >= 0 (K is the delayed stiffness).

Characteristic function  f(lambda) = m lambda^2 + c lambda + k - K exp(-lambda tau).

Boundary (lambda = i omega, omega > 0):  P(omega) := k - m omega^2 + i c omega = K exp(-i omega tau)
    K(omega)    = |P(omega)| = sqrt((k - m omega^2)^2 + c^2 omega^2)
    phi(omega)  = arg P(omega) = atan2(c omega, k - m omega^2)  in (0, pi), increasing
    tau_j(omega) = (2 pi j - phi(omega)) / omega,   lobe j = 1, 2, ...
Boundary lambda = 0: K = k (any tau).

For fixed tau, g(omega) = omega tau + phi(omega) increases from 0 to infinity, so lobe j
meets the line tau = const at exactly one omega_j(tau), in ((2 pi j - pi)/tau, 2 pi j / tau),
with boundary stiffness K_j(tau) = K(omega_j(tau)).

Crossing direction in K: d lambda / dK = exp(-lambda tau) / f'(lambda), and at lambda = i omega
    Re(d lambda/dK) has the sign of  c (k + m omega^2) / K + K tau > 0,
so every boundary is crossed left-to-right as K grows (and lambda = 0 for K > k).
Continuation from K = 0 (roots of m l^2 + c l + k, all in Re < 0; a retarded equation
has no roots coming from Re = +infinity) gives the number of roots in Re lambda > 0:

    N_unstable(K, tau) = 2 #{ j >= 1 : K_j(tau) < K } + [K > k].

Everything is vectorised: m, c, k, K, tau broadcast against each other (numpy rules).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import elementwise

__all__ = [
    "boundary_stiffness",
    "boundary_phase",
    "boundary_delay",
    "lobe_curves",
    "min_unstable_stiffness",
    "max_lobe",
    "lobe_frequency",
    "lobe_stiffness",
    "sublevel_interval",
    "critical_stiffness",
    "CriticalStiffness",
    "unstable_root_count",
    "characteristic_function",
    "root_velocity",
    "Crossing",
    "crossings",
]

TWO_PI = 2.0 * np.pi


def _pos(name, x, allow_zero=False):
    x = np.asarray(x, dtype=float)
    bad = (x < 0) if allow_zero else (x <= 0)
    if np.any(bad) or not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite")
    return x


# ----------------------------------------------------------------------------
# boundary curves
# ----------------------------------------------------------------------------
def boundary_stiffness(omega, m, c, k):
    """K(omega) = |k - m omega^2 + i c omega| [N/m]; omega [rad/s]."""
    omega = np.asarray(omega, dtype=float)
    return np.hypot(k - m * omega**2, c * omega)


def boundary_phase(omega, m, c, k):
    """phi(omega) = atan2(c omega, k - m omega^2) [rad], in [0, pi) for omega >= 0."""
    omega = np.asarray(omega, dtype=float)
    return np.arctan2(c * omega, k - m * omega**2)


def boundary_delay(omega, lobe, m, c, k):
    """tau_j(omega) = (2 pi j - phi(omega)) / omega [s] for lobe j >= 1, omega > 0."""
    omega = np.asarray(omega, dtype=float)
    return (TWO_PI * np.asarray(lobe) - boundary_phase(omega, m, c, k)) / omega


def lobe_curves(m, c, k, omega, lobes):
    """Boundary curves parametrised by omega [rad/s] for lobes j in ``lobes``.

    Returns (K, tau): K has the shape of omega [N/m], tau has shape
    (len(lobes),) + omega.shape [s]; lobe j is the curve (tau[j_index], K).
    """
    omega = np.asarray(omega, dtype=float)
    lobes = np.asarray(list(lobes), dtype=float)
    K = boundary_stiffness(omega, m, c, k)
    tau = boundary_delay(omega[None, ...], lobes.reshape((-1,) + (1,) * omega.ndim), m, c, k)
    return K, tau


def min_unstable_stiffness(m, c, k):
    """Smallest K for which instability is possible at some tau, and its omega.

    zeta = c / (2 sqrt(k m)), omega_n = sqrt(k/m):
      zeta < 1/sqrt(2):  K_min = 2 zeta k sqrt(1 - zeta^2) at omega = omega_n sqrt(1 - 2 zeta^2)
                         (minimum of K(omega); every lobe j touches it);
      otherwise:         K_min = k at omega = 0 (static divergence; K(omega) increasing).
    For K < K_min the equation is stable for every tau >= 0. Returns (K_min [N/m], omega [rad/s]).
    """
    m, c, k = (np.asarray(a, dtype=float) for a in (m, c, k))
    zeta = c / (2.0 * np.sqrt(k * m))
    under = zeta < 1.0 / np.sqrt(2.0)
    zs = np.where(under, zeta, 0.0)
    Kmin = np.where(under, 2.0 * zs * k * np.sqrt(1.0 - zs**2), k)
    wmin = np.where(under, np.sqrt(k / m) * np.sqrt(np.clip(1.0 - 2.0 * zs**2, 0.0, None)), 0.0)
    if Kmin.ndim == 0:
        return float(Kmin), float(wmin)
    return Kmin, wmin


def max_lobe(tau, m, c, k, K_max):
    """Largest lobe index j whose K_j(tau) can be <= K_max.

    Since K(omega) >= m omega^2 - k and omega_j > (2 pi j - pi)/tau, lobes with
    (2 pi j - pi)/tau > sqrt((k + K_max)/m) have K_j > K_max.
    """
    w_lim = np.sqrt((np.asarray(k, float) + np.asarray(K_max, float)) / np.asarray(m, float))
    return int(np.max(np.ceil((w_lim * np.asarray(tau, float) + np.pi) / TWO_PI)))


def lobe_frequency(tau, lobe, m, c, k, *, xtol=1e-13):
    """omega_j(tau) [rad/s]: the root of omega tau + phi(omega) = 2 pi j, lobe j >= 1.

    Vectorised (broadcast over tau, lobe, m, c, k); bracketing root finder
    (scipy.optimize.elementwise.find_root) on ((2 pi j - pi)/tau, 2 pi j / tau).
    """
    tau = _pos("tau", tau)
    j = np.asarray(lobe, dtype=float)
    if np.any(j < 1):
        raise ValueError("lobe index must be >= 1")
    tau, j, m, c, k = np.broadcast_arrays(tau, j, *(np.asarray(a, float) for a in (m, c, k)))

    def g(w, tau, j, m, c, k):
        return w * tau + np.arctan2(c * w, k - m * w * w) - TWO_PI * j

    lo = (TWO_PI * j - np.pi) / tau
    hi = TWO_PI * j / tau
    res = elementwise.find_root(g, (lo, hi), args=(tau, j, m, c, k),
                                tolerances=dict(xrtol=xtol, xatol=0.0))
    if not np.all(res.success):
        raise RuntimeError("lobe_frequency: root finding failed")
    return res.x


def lobe_stiffness(tau, lobe, m, c, k):
    """(K_j(tau) [N/m], omega_j(tau) [rad/s]) where lobe j meets the given delay."""
    w = lobe_frequency(tau, lobe, m, c, k)
    return boundary_stiffness(w, m, c, k), w


def sublevel_interval(K, m, c, k):
    """(omega_a, omega_b) [rad/s] with K(omega) < K exactly for omega_a < omega < omega_b.

    K(omega)^2 = m^2 u^2 + (c^2 - 2 k m) u + k^2, u = omega^2, is convex in u, so the
    sublevel set is an interval: u_{a,b} = [(2km - c^2) -+ sqrt((2km - c^2)^2 - 4 m^2 (k^2 - K^2))] / (2 m^2),
    u_a clipped at 0. Empty sets are returned as omega_a = omega_b = nan.
    """
    K, m, c, k = np.broadcast_arrays(*(np.asarray(a, float) for a in (K, m, c, k)))
    b = 2 * k * m - c * c
    disc = b * b - 4 * m * m * (k * k - K * K)
    sq = np.sqrt(np.clip(disc, 0.0, None))
    ub = (b + sq) / (2 * m * m)
    ua = np.clip((b - sq) / (2 * m * m), 0.0, None)
    ua = np.where(K > k, 0.0, ua)
    empty = (disc <= 0) | (ub <= 0)
    wa = np.where(empty, np.nan, np.sqrt(np.clip(ua, 0, None)))
    wb = np.where(empty, np.nan, np.sqrt(np.clip(ub, 0, None)))
    return wa, wb


@dataclass(frozen=True)
class CriticalStiffness:
    """K [N/m]: K_crit, the smallest K >= 0 on the stability boundary at this tau;
    omega [rad/s]: chatter frequency there (0 for static divergence);
    lobe: j (>= 1) of the critical lobe, 0 for the divergence boundary K = k."""

    K: np.ndarray
    omega: np.ndarray
    lobe: np.ndarray


def critical_stiffness(m, c, k, tau):
    """K_crit(tau) = min(k, min_j K_j(tau)); the equation is stable iff K < K_crit.

    K(omega) is unimodal with minimum at omega* (see min_unstable_stiffness) and the
    omega_j(tau) increase with j, so min_j K_j is attained at one of the two lobes whose
    omega_j bracket omega*: j+ = floor(g(omega*) / 2 pi) + 1 and j+ - 1, with
    g(omega) = omega tau + phi(omega). Two root solves per point. Broadcast over all inputs.
    """
    m, c, k = _pos("m", m), _pos("c", c), _pos("k", k)
    tau = _pos("tau", tau)
    m, c, k, tau = np.broadcast_arrays(m, c, k, tau)
    _, ws = min_unstable_stiffness(m, c, k)
    ws = np.asarray(ws, float)
    g = ws * tau + boundary_phase(ws, m, c, k)
    jp = np.floor(g / TWO_PI) + 1.0
    jm = np.maximum(jp - 1.0, 1.0)
    Kp, wp = lobe_stiffness(tau, jp, m, c, k)
    Km, wm = lobe_stiffness(tau, jm, m, c, k)
    use_m = Km < Kp
    Kl = np.where(use_m, Km, Kp)
    wl = np.where(use_m, wm, wp)
    jl = np.where(use_m, jm, jp).astype(int)
    div = k <= Kl
    return CriticalStiffness(np.where(div, k, Kl), np.where(div, 0.0, wl), np.where(div, 0, jl))


def unstable_root_count(m, c, k, K, tau):
    """Number of characteristic roots with Re lambda > 0 (with multiplicity, conjugates
    counted), by continuation from K = 0:  2 #{j >= 1: K_j(tau) < K} + [K > k].

    Closed form: K_j < K iff omega_j lies in the sublevel interval (omega_a, omega_b),
    iff g(omega_a) < 2 pi j < g(omega_b) (g increasing), so the lobe count is
    max(0, ceil(g(omega_b)/2pi) - floor(g(omega_a)/2pi) - 1). No root finding; broadcast.
    Points exactly on a boundary are measure-zero and may fall either way.
    """
    m, c, k = _pos("m", m), _pos("c", c), _pos("k", k)
    K, tau = _pos("K", K, allow_zero=True), _pos("tau", tau)
    m, c, k, K, tau = np.broadcast_arrays(m, c, k, K, tau)
    wa, wb = sublevel_interval(K, m, c, k)
    empty = np.isnan(wa)
    wa, wb = np.where(empty, 0.0, wa), np.where(empty, 0.0, wb)
    A = (wa * tau + boundary_phase(wa, m, c, k)) / TWO_PI
    B = (wb * tau + boundary_phase(wb, m, c, k)) / TWO_PI
    nl = np.where(empty, 0, np.maximum(0, np.ceil(B) - np.floor(A) - 1)).astype(int)
    return 2 * nl + (K > k).astype(int)


# ----------------------------------------------------------------------------
# crossings as a coefficient varies
# ----------------------------------------------------------------------------
def characteristic_function(lam, m, c, k, K, tau):
    """f(lambda) = m lambda^2 + c lambda + k - K exp(-lambda tau)."""
    lam = np.asarray(lam, dtype=complex)
    return m * lam**2 + c * lam + k - K * np.exp(-lam * tau)


def root_velocity(lam, coeffs, dcoeffs):
    """d lambda / dp at a root lambda of f, by implicit differentiation:

        d lambda/dp = - f_p / f_lambda,
        f_lambda = 2 m lambda + c + K tau exp(-lambda tau),
        f_p = m' lambda^2 + c' lambda + k' - K' exp(-lambda tau) + K tau' lambda exp(-lambda tau).

    coeffs, dcoeffs: tuples (m, c, k, K, tau) and their p-derivatives (arrays broadcast).
    """
    m, c, k, K, tau = coeffs
    dm, dc, dk, dK, dtau = dcoeffs
    lam = np.asarray(lam, dtype=complex)
    e = np.exp(-lam * tau)
    f_lam = 2 * m * lam + c + K * tau * e
    f_p = dm * lam**2 + dc * lam + dk - dK * e + K * dtau * lam * e
    return -f_p / f_lam


@dataclass(frozen=True)
class Crossing:
    """A stability-boundary crossing as the parameter p increases.

    p:         parameter value at the crossing.
    omega:     crossing frequency [rad/s] (0: real root through lambda = 0).
    lobe:      lobe j (0 for lambda = 0).
    direction: sign of Re(d lambda/dp) (implicit differentiation): +1 the roots i omega
               (and its conjugate) enter Re > 0 as p increases, -1 they leave.
    dre_dp:    Re(d lambda / dp) [1/s per unit p].
    count_before, count_after: roots in Re > 0 just below / above p, from the margins
               (count_after - count_before = 2 direction, 1 direction for lobe 0, for a
               transversal crossing; the tests check this agreement).
    """

    p: float
    omega: float
    lobe: int
    direction: int
    dre_dp: float
    count_before: int
    count_after: int


def _margins(p, coeffs, J):
    """e_j(p) = K_j(p) - K(p), j = 0..J (e_0 = k - K); shape (len(p), J+1)."""
    m, c, k, K, tau = (np.broadcast_to(np.asarray(a, float), p.shape) for a in coeffs(p))
    _pos("m", m), _pos("c", c), _pos("k", k), _pos("K", K, True), _pos("tau", tau)
    js = np.arange(1, J + 1, dtype=float)
    Kj = boundary_stiffness(lobe_frequency(tau[:, None], js, m[:, None], c[:, None], k[:, None]),
                            m[:, None], c[:, None], k[:, None])
    return np.concatenate([(k - K)[:, None], Kj - K[:, None]], axis=1)


def crossings(coeffs, p_lo, p_hi, *, n_grid=400, dcoeffs=None, rel_step=1e-6):
    """All stability-boundary crossings of f(lambda; p) = 0 for p in [p_lo, p_hi].

    coeffs(p) -> (m, c, k, K, tau), vectorised over a 1-D array p (entries may be scalars).
    dcoeffs(p) -> their derivatives; if None, central differences with step
    rel_step * (p_hi - p_lo).

    Method: for each lobe j the margin e_j(p) = K_j(tau(p); m, c, k) - K(p) (e_0 = k - K)
    is sampled on n_grid points, each sign change is refined by a bracketing root finder,
    and the direction from Re(d lambda/dp) (implicit differentiation). Two crossings of
    one lobe closer than the grid spacing are missed: choose n_grid accordingly.
    Returns (list[Crossing] sorted by p, count at p_lo).
    """
    p_lo, p_hi = float(p_lo), float(p_hi)
    if not p_hi > p_lo:
        raise ValueError("need p_hi > p_lo")
    grid = np.linspace(p_lo, p_hi, int(n_grid))
    m, c, k, K, tau = (np.broadcast_to(np.asarray(a, float), grid.shape) for a in coeffs(grid))
    J = max(1, max_lobe(tau, m, c, k, np.max(K)))
    E = _margins(grid, coeffs, J)
    s = np.sign(E)
    ii, jj = np.nonzero(s[:-1] * s[1:] < 0)
    count0 = int(2 * np.sum(E[0, 1:] < 0) + (E[0, 0] < 0))
    if ii.size == 0:
        return [], count0

    def e_of(p, j):
        p = np.asarray(p, float)
        out = np.empty(p.shape)
        for jv in np.unique(j):
            sel = j == jv
            mm, cc, kk, KK, tt = (np.broadcast_to(np.asarray(a, float), p[sel].shape)
                                  for a in coeffs(p[sel]))
            if jv == 0:
                out[sel] = kk - KK
            else:
                out[sel] = boundary_stiffness(lobe_frequency(tt, jv, mm, cc, kk), mm, cc, kk) - KK
        return out

    res = elementwise.find_root(e_of, (grid[ii], grid[ii + 1]), args=(jj,),
                                tolerances=dict(xatol=1e-14 * (p_hi - p_lo), xrtol=1e-14))
    pc = res.x
    cf = tuple(np.broadcast_to(np.asarray(a, float), pc.shape) for a in coeffs(pc))
    mm, cc, kk, KK, tt = cf
    w = np.zeros(pc.shape)
    lob = jj > 0
    if np.any(lob):
        w[lob] = lobe_frequency(tt[lob], jj[lob], mm[lob], cc[lob], kk[lob])
    if dcoeffs is None:
        hstep = rel_step * (p_hi - p_lo)
        up = [np.broadcast_to(np.asarray(a, float), pc.shape) for a in coeffs(pc + hstep)]
        dn = [np.broadcast_to(np.asarray(a, float), pc.shape) for a in coeffs(pc - hstep)]
        dcf = tuple((u - d) / (2 * hstep) for u, d in zip(up, dn))
    else:
        dcf = tuple(np.broadcast_to(np.asarray(a, float), pc.shape) for a in dcoeffs(pc))
    dre = root_velocity(1j * w, cf, dcf).real
    order = np.argsort(pc, kind="stable")
    out = []
    count = count0
    for i in order:
        step = 2 if jj[i] > 0 else 1
        entered = 1 if E[ii[i] + 1, jj[i]] < 0 else -1   # margin became negative: roots entered
        after = count + entered * step
        # direction from implicit differentiation; the margin's sign change decides only
        # for a non-transversal crossing (dre = 0)
        d = int(np.sign(dre[i])) if dre[i] != 0 else entered
        out.append(Crossing(float(pc[i]), float(w[i]), int(jj[i]), d, float(dre[i]),
                            count, after))
        count = after
    return out, count0
