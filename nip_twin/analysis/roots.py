"""Characteristic roots of a linear DDE with one constant delay.

    x'(t) = A0 x(t) + A1 x(t - tau),      A0, A1 real (n, n),  tau > 0 [s]

Characteristic matrix (lambda in 1/s, complex):

    Delta(lambda)  = lambda I - A0 - A1 exp(-lambda tau)
    Delta'(lambda) = I + tau A1 exp(-lambda tau)

Method (see docs/analysis.md, "Methods"):

1. Spectral collocation of the infinitesimal generator (Breda, Maset & Vermiglio):
   Chebyshev nodes theta_j = tau (cos(j pi / N) - 1) / 2, j = 0..N, on [-tau, 0];
   the (n (N+1))-square matrix A_N has block row 0 = [A0, 0, ..., 0, A1] and block
   rows j >= 1 = (2/tau) (D_N kron I_n)_j (Chebyshev differentiation). Its eigenvalues
   approximate the characteristic roots with |lambda| tau / 2 well below N.
   Used in the exactly reduced form of size n + rank(A1) N (collocation_matrix,
   reduced=True): only P u_j (A1 = B P) enters the delayed term.
2. Newton polishing on det Delta(lambda) = 0:
   lambda <- lambda - 1 / trace(Delta(lambda)^{-1} Delta'(lambda)).
   Right/left null vectors from the SVD of Delta at the polished root.
3. Resolution and verification. Every root with Re lambda >= sigma satisfies
   |lambda| <= rho(sigma) = max_{|z| = exp(-sigma tau)} spectral radius(A0 + z A1)
   (lambda is an eigenvalue of A0 + z A1 with z = exp(-lambda tau); the spectral
   radius is subharmonic in z, so its maximum over the disc is on the circle).
   N starts at ceil(NODES_PER_HALF_RADIAN * rho(0) tau / 2 + NODES_MARGIN), and the
   roots reported are verified by the argument principle: the winding number of
   det Delta around the rectangle (sigma_cut, rho] x [-rho, rho] must equal the
   number of polished roots (with conjugates) inside it. If not, N is increased
   toward the N required by rho(sigma_cut), by a factor in [1.25, 2], up to
   ``max_nodes``; failing that,
   :class:`NotConvergedError` is raised. Optional second check (verify="refine"):
   agreement of the polished roots at N and 1.25 N + 4.

Performance: the eigenproblem dominates; for the nip (n = 4, rank A1 = 1, omega tau
~ 110) N ~ 70, a 75 x 75 dense eig, ~15 ms per call.

Only numpy/scipy; no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

__all__ = [
    "Root",
    "RootsResult",
    "NotConvergedError",
    "characteristic_matrix",
    "characteristic_matrix_derivative",
    "collocation_matrix",
    "collocation_eigenvalues",
    "spectral_bound",
    "nodes_required",
    "newton_polish",
    "winding_count",
    "rightmost_roots",
    "rightmost_roots_result",
    "root_derivative",
    "second_order_to_first_order",
]

#: Chebyshev nodes per unit of |lambda| tau / 2 needed to resolve exp(lambda theta)
#: on [-tau, 0] (Chebyshev coefficients of exp(i M x) are Bessel J_k(M), negligible
#: for k well above M). Checked empirically in tests/analysis/test_roots.py.
NODES_PER_HALF_RADIAN = 1.0
NODES_MARGIN = 10


class NotConvergedError(RuntimeError):
    """The rightmost roots could not be verified with the allowed number of nodes."""


@dataclass(frozen=True)
class Root:
    """One polished characteristic root.

    value:    lambda [1/s]; Im >= 0 (the conjugate root is implied for Im > 0).
    residual: sigma_min(Delta(lambda)) / (|lambda| + ||A0||_2 + ||A1||_2 |exp(-lambda tau)|)
              (dimensionless; ~1e-16 for a root exact to rounding).
    right:    v, unit 2-norm, Delta(lambda) v ~ 0.
    left:     w, unit 2-norm, w^H Delta(lambda) ~ 0.
    raw:      the collocation eigenvalue Newton started from (nan if none).
    """

    value: complex
    residual: float
    right: np.ndarray = field(repr=False)
    left: np.ndarray = field(repr=False)
    raw: complex = complex("nan")

    @property
    def real(self) -> float:
        return self.value.real

    @property
    def imag(self) -> float:
        return self.value.imag

    @property
    def multiplicity_with_conjugate(self) -> int:
        """2 for a complex pair, 1 for a real root."""
        return 1 if self.value.imag == 0.0 else 2


@dataclass(frozen=True)
class RootsResult:
    """Roots plus diagnostics of :func:`rightmost_roots_result`.

    roots:        verified roots (Im >= 0), sorted by real part descending.
    n_nodes:      Chebyshev N used (matrix size n (N+1)).
    sigma_cut:    all roots with Re lambda > sigma_cut are in ``roots`` (verified).
    rho:          radius bound for roots with Re >= sigma_cut [1/s].
    winding:      argument-principle count of roots (with conjugates) right of sigma_cut.
    history:      list of (N, winding count, roots found with conjugates) per attempt.
    """

    roots: list
    n_nodes: int
    sigma_cut: float
    rho: float
    winding: int
    history: list


# ----------------------------------------------------------------------------
# characteristic matrix
# ----------------------------------------------------------------------------
def _check(A0, A1, tau):
    A0 = np.atleast_2d(np.asarray(A0, dtype=float))
    A1 = np.atleast_2d(np.asarray(A1, dtype=float))
    if A0.ndim != 2 or A0.shape[0] != A0.shape[1] or A0.shape != A1.shape:
        raise ValueError(f"A0 and A1 must be square and of equal shape, got {A0.shape}, {A1.shape}")
    if not np.all(np.isfinite(A0)) or not np.all(np.isfinite(A1)):
        raise ValueError("A0 and A1 must be finite")
    tau = float(tau)
    if not (tau > 0.0 and np.isfinite(tau)):
        raise ValueError(f"tau must be positive and finite, got {tau}")
    return A0, A1, tau


def characteristic_matrix(lam, A0, A1, tau):
    """Delta(lambda) = lambda I - A0 - A1 exp(-lambda tau).

    lam: complex scalar or array of shape S; returns complex array of shape S + (n, n).
    """
    A0, A1, tau = _check(A0, A1, tau)
    lam = np.asarray(lam, dtype=complex)
    n = A0.shape[0]
    e = np.exp(-lam * tau)[..., None, None]
    return lam[..., None, None] * np.eye(n) - A0 - A1 * e


def characteristic_matrix_derivative(lam, A0, A1, tau):
    """d Delta / d lambda = I + tau A1 exp(-lambda tau) (shape as characteristic_matrix)."""
    A0, A1, tau = _check(A0, A1, tau)
    lam = np.asarray(lam, dtype=complex)
    n = A0.shape[0]
    e = np.exp(-lam * tau)[..., None, None]
    return np.broadcast_to(np.eye(n), lam.shape + (n, n)) + tau * A1 * e


# ----------------------------------------------------------------------------
# spectral collocation
# ----------------------------------------------------------------------------
def _cheb(N):
    """Chebyshev points x_j = cos(j pi / N) and differentiation matrix on [-1, 1]
    (Trefethen, Spectral Methods in MATLAB, ch. 6; diagonal by negative row sums)."""
    j = np.arange(N + 1)
    x = np.cos(np.pi * j / N)
    c = np.where((j == 0) | (j == N), 2.0, 1.0) * (-1.0) ** j
    X = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (X + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    return x, D


def _low_rank(A1):
    """A1 = B P with B (n, r), P (r, n), r = numerical rank (SVD, matrix_rank tolerance)."""
    U, sv, Vt = np.linalg.svd(A1)
    tol = sv.max(initial=0.0) * max(A1.shape) * np.finfo(float).eps
    r = int(np.sum(sv > tol))
    return U[:, :r] * sv[:r], Vt[:r, :]


def collocation_matrix(A0, A1, tau, n_nodes, *, reduced=False):
    """Real matrix discretising the infinitesimal generator on N+1 Chebyshev nodes.

    reduced=False: the standard A_N of size n (N+1). Block j (rows j n .. j n + n - 1) is
    the value at theta_j = tau (cos(j pi / N) - 1) / 2 (block 0: theta = 0, block N:
    theta = -tau); block row 0 = [A0, 0, ..., 0, A1], block rows j >= 1 = (2/tau) D_j kron I_n.

    reduced=True: the same discretisation restricted to what the delay sees. With
    A1 = B P (rank r), unknowns [u_0 (n); q_1 .. q_N (r each)], q_j = P u_j:
        lambda u_0 = A0 u_0 + B q_N,
        lambda q_j = (2/tau) (D_j0 P u_0 + sum_{k>=1} D_jk q_k),  j = 1..N.
    Size n + r N. Its eigenvalues are those of A_N except the n - r copies of the
    eigenvalues of (2/tau) D[1:, 1:] (derivative with a zero condition at theta = 0),
    which approximate no characteristic root.
    """
    A0, A1, tau = _check(A0, A1, tau)
    N = int(n_nodes)
    if N < 2:
        raise ValueError(f"n_nodes must be >= 2, got {n_nodes}")
    n = A0.shape[0]
    _, D = _cheb(N)
    D = D * (2.0 / tau)
    if not reduced:
        A = np.kron(D, np.eye(n))
        A[:n, :] = 0.0
        A[:n, :n] = A0
        A[:n, N * n:] += A1
        return A
    B, P = _low_rank(A1)
    r = B.shape[1]
    A = np.zeros((n + r * N, n + r * N))
    A[:n, :n] = A0
    if r:
        A[:n, n + (N - 1) * r:] = B
        A[n:, :n] = np.kron(D[1:, :1], P)
        A[n:, n:] = np.kron(D[1:, 1:], np.eye(r))
    return A


def collocation_eigenvalues(A0, A1, tau, n_nodes, *, reduced=True):
    """Eigenvalues (unpolished, complex array) of :func:`collocation_matrix`."""
    A = collocation_matrix(A0, A1, tau, n_nodes, reduced=reduced)
    return scipy.linalg.eigvals(A, overwrite_a=True, check_finite=False)


def spectral_bound(A0, A1, tau, sigma, samples=96):
    """rho(sigma) [1/s]: every root with Re lambda >= sigma has |lambda| <= rho(sigma).

    rho = max over |z| = exp(-sigma tau) of the spectral radius of A0 + z A1, sampled at
    ``samples`` points of the circle and enlarged by 5 % for the sampling.
    """
    A0, A1, tau = _check(A0, A1, tau)
    r = np.exp(-float(sigma) * tau)
    z = r * np.exp(2j * np.pi * np.arange(samples) / samples)
    mats = A0[None, :, :] + z[:, None, None] * A1[None, :, :]
    ev = np.linalg.eigvals(mats)
    return 1.05 * float(np.max(np.abs(ev)))


def nodes_required(rho, tau):
    """Chebyshev N resolving exp(lambda theta) on [-tau, 0] for |lambda| <= rho."""
    return int(np.ceil(NODES_PER_HALF_RADIAN * rho * tau / 2.0 + NODES_MARGIN))


# ----------------------------------------------------------------------------
# Newton polish
# ----------------------------------------------------------------------------
def _term_scale(lam, A0, A1, tau):
    return (np.abs(lam) + np.linalg.norm(A0, 2)
            + np.linalg.norm(A1, 2) * np.abs(np.exp(-lam * tau)))


def _newton_vectorised(lam0, A0, A1, tau, tol, maxiter):
    """Newton on det Delta for an array of starts. Returns (lam, converged)."""
    lam = np.array(lam0, dtype=complex).ravel()
    active = np.ones(lam.shape, dtype=bool)
    converged = np.zeros(lam.shape, dtype=bool)
    last = np.full(lam.shape, np.inf)
    eps = np.finfo(float).eps
    for _ in range(maxiter):
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            break
        L = lam[idx]
        Dm = characteristic_matrix(L, A0, A1, tau)
        Dp = characteristic_matrix_derivative(L, A0, A1, tau)
        try:
            X = np.linalg.solve(Dm, Dp)
            tr = np.trace(X, axis1=-2, axis2=-1)
        except np.linalg.LinAlgError:  # a start exactly on a root
            tr = np.empty(idx.size, dtype=complex)
            for i in range(idx.size):
                try:
                    tr[i] = np.trace(np.linalg.solve(Dm[i], Dp[i]))
                except np.linalg.LinAlgError:
                    tr[i] = np.inf
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(np.isfinite(tr) & (tr != 0), 1.0 / tr, 0.0)
        step = np.where(np.isfinite(step), step, 0.0)
        lam[idx] = L - step
        a = np.abs(step)
        scale = 1.0 + np.abs(lam[idx])
        conv = a <= tol * scale
        converged[idx] |= conv
        # stop when at rounding level, or when the step stops shrinking after convergence
        stop = (a <= 8 * eps * scale) | (conv & (a >= 0.5 * last[idx])) | ~np.isfinite(lam[idx])
        last[idx] = a
        active[idx[stop]] = False
    converged &= np.isfinite(lam)
    return lam, converged


def _null_vectors(lam, A0, A1, tau):
    Dm = characteristic_matrix(lam, A0, A1, tau)
    U, s, Vh = np.linalg.svd(Dm)
    right = Vh[..., -1, :].conj()
    left = U[..., :, -1]
    return s[..., -1], right, left


def _make_roots(lam, raw, A0, A1, tau):
    lam = np.asarray(lam, dtype=complex)
    if lam.size == 0:
        return []
    smin, right, left = _null_vectors(lam, A0, A1, tau)
    res = smin / _term_scale(lam, A0, A1, tau)
    return [Root(complex(l), float(r), right[i].copy(), left[i].copy(), complex(rw))
            for i, (l, r, rw) in enumerate(zip(lam, res, raw))]


def newton_polish(lam0, A0, A1, tau, *, tol=1e-12, maxiter=50):
    """Polish one start value lam0 [1/s] to a root of det Delta(lambda) = 0.

    Newton step for nonlinear eigenproblems:
        lambda <- lambda - 1 / trace(Delta(lambda)^{-1} Delta'(lambda))
    (= Newton on det Delta, since (det Delta)' / det Delta = trace(Delta^{-1} Delta')).
    Converged when the last step is <= tol (1 + |lambda|). Returns a :class:`Root`
    (null vectors from the SVD of Delta); raises NotConvergedError otherwise.
    The returned value is not conjugated: Im may be negative here.
    """
    A0, A1, tau = _check(A0, A1, tau)
    lam, ok = _newton_vectorised([lam0], A0, A1, tau, tol, maxiter)
    if not ok[0]:
        raise NotConvergedError(f"Newton from {lam0} did not converge (last {lam[0]})")
    return _make_roots(lam, [lam0], A0, A1, tau)[0]


# ----------------------------------------------------------------------------
# argument principle
# ----------------------------------------------------------------------------
def _det_delta(lam, A0, A1, tau):
    return np.linalg.det(characteristic_matrix(lam, A0, A1, tau))


def winding_count(A0, A1, tau, sigma, rho, *, min_distance=None, max_refine=12,
                  max_points=400_000):
    """Number of zeros (with multiplicity) of det Delta inside the rectangle
    sigma < Re lambda < rho_r, |Im lambda| < rho_t, rho_t = 1.1 rho + 1/tau, rho_r = max(rho_t, sigma + 1/tau),
    by the argument principle (winding number of det Delta along the boundary).

    The boundary is sampled with spacing <= min(0.25/(n tau), 0.25 min_distance) and
    refined where the phase of det Delta jumps by more than pi/4 between samples.
    r = rank(A1) (det Delta is a quasi-polynomial in exp(-lambda tau) of degree <= r).
    Only the upper half of the contour is evaluated: det Delta(conj z) = conj det Delta(z)
    for real A0, A1.
    Raises NotConvergedError if the sampling cannot be resolved (a zero on or too near
    the contour, or more than max_points samples needed).
    """
    A0, A1, tau = _check(A0, A1, tau)
    r = max(1, int(np.linalg.matrix_rank(A1)))
    sigma = float(sigma)
    top = 1.1 * float(rho) + 1.0 / tau   # 10 % beyond the bound: the bound is sampled
    right = max(top, sigma + 1.0 / tau)
    h = 0.25 / (r * tau)
    if min_distance is not None:
        h = min(h, 0.25 * float(min_distance))
    if not (h > 0) or (2 * top + (right - sigma)) / h > max_points:
        raise NotConvergedError("argument principle: contour needs too many samples")
    # upper half: (right, 0) -> (right, top) -> (sigma, top) -> (sigma, 0)
    corners = np.array([right + 0j, right + 1j * top, sigma + 1j * top, sigma + 0j])
    pts = []
    for a, b in zip(corners[:-1], corners[1:]):
        m = max(8, int(np.ceil(abs(b - a) / h)))
        pts.append(a + (b - a) * np.arange(m) / m)
    z = np.concatenate(pts + [corners[-1:]])
    f = _det_delta(z, A0, A1, tau)
    for _ in range(max_refine):
        dphi = np.angle(f[1:] / f[:-1])
        bad = np.nonzero(np.abs(dphi) > np.pi / 4)[0]
        if bad.size == 0:
            break
        mid = 0.5 * (z[bad] + z[bad + 1])
        fm = _det_delta(mid, A0, A1, tau)
        z = np.insert(z, bad + 1, mid)
        f = np.insert(f, bad + 1, fm)
    else:
        raise NotConvergedError("argument principle: phase of det Delta not resolved on the contour")
    if np.any(f == 0) or not np.all(np.isfinite(f)):
        raise NotConvergedError("argument principle: det Delta zero or non-finite on the contour")
    # the lower half contributes the same phase change (conjugate symmetry); the two
    # real-axis end points close the contour (det Delta is real there).
    total = 2.0 * np.sum(np.angle(f[1:] / f[:-1]))
    return int(np.rint(total / (2 * np.pi)))


# ----------------------------------------------------------------------------
# rightmost roots
# ----------------------------------------------------------------------------
def _dedupe(lam, raw, tol):
    """Sort by real part descending and merge values within tol (1 + |lambda|)."""
    order = np.argsort(-lam.real, kind="stable")
    out, outraw = [], []
    for l, r in zip(lam[order], raw[order]):
        if any(abs(l - o) <= tol * (1 + abs(o)) for o in out):
            continue
        out.append(l)
        outraw.append(r)
    return np.array(out, dtype=complex), np.array(outraw, dtype=complex)


def _attempt(A0, A1, tau, N, count, tol):
    raw_all = collocation_eigenvalues(A0, A1, tau, N)
    # candidates: upper half plane, resolved part of the spectrum, rightmost first
    resolved = np.abs(raw_all) * tau / 2.0 <= N
    cand = raw_all[(raw_all.imag >= -1e-9 * (1 + np.abs(raw_all))) & resolved]
    cand = cand[np.argsort(-cand.real)][: max(3 * count + 12, 2 * count + 2 * A0.shape[0] + 12)]
    lam, ok = _newton_vectorised(cand, A0, A1, tau, tol, 50)
    lam, raw = lam[ok], cand[ok]
    # real matrices: fold to Im >= 0, snap real roots
    lam = np.where(lam.imag < 0, lam.conj(), lam)
    near_real = np.abs(lam.imag) <= 1e3 * tol * (1 + np.abs(lam))
    if np.any(near_real):
        lr, okr = _newton_vectorised(lam[near_real].real + 0j, A0, A1, tau, tol, 50)
        keep = okr & (np.abs(lr - lam[near_real]) <= 1e3 * tol * (1 + np.abs(lr)))
        fixed = lam[near_real]
        fixed[keep] = lr[keep].real
        lam[near_real] = fixed
    lam, raw = _dedupe(lam, raw, 1e3 * tol)
    return lam, raw


def _winding_check(A0, A1, tau, lam, count):
    """Cut between root ``count`` and a later one (widest of the next gaps; below all
    roots if fewer were found) and compare the argument-principle count with the roots
    found right of the cut. Returns (ok, n_inside, sigma_cut, rho, winding, expected)."""
    re = lam.real
    if lam.size > count:
        hi = min(lam.size - 1, count + 3)
        gaps = re[count - 1:hi] - re[count:hi + 1]
        i = count - 1 + int(np.argmax(gaps))
        sigma_cut = 0.5 * (re[i] + re[i + 1])
        gap = re[i] - re[i + 1]
    else:  # fewer roots than asked for: cut below all of them
        i = lam.size - 1
        gap = 2.0 / tau
        sigma_cut = (re[-1] if lam.size else 0.0) - 0.5 * gap
    inside = lam[: i + 1]
    rho = spectral_bound(A0, A1, tau, sigma_cut)
    if inside.size:
        rho = max(rho, float(np.max(np.abs(inside))))
    expected = int(np.sum(np.where(inside.imag == 0.0, 1, 2)))
    try:
        w = winding_count(A0, A1, tau, sigma_cut, rho, min_distance=0.5 * gap)
    except NotConvergedError:
        w = -1
    return w == expected, i + 1, float(sigma_cut), float(rho), w, expected


def _agree(a, b, count, tol):
    if a.size < min(count, b.size) or b.size < min(count, a.size):
        return False
    m = min(count, a.size)
    return bool(np.all(np.abs(a[:m] - b[:m]) <= tol * (1 + np.abs(b[:m]))))


def rightmost_roots_result(A0, A1, tau, count=6, *, n_nodes=None, max_nodes=None,
                           tol=1e-10, verify="winding"):
    """Rightmost characteristic roots with diagnostics (see :func:`rightmost_roots`)."""
    A0, A1, tau = _check(A0, A1, tau)
    count = int(count)
    if count < 1:
        raise ValueError("count must be >= 1")
    if verify not in ("winding", "refine", "both"):
        raise ValueError(f"verify must be 'winding', 'refine' or 'both', got {verify!r}")
    if n_nodes is None:
        N = nodes_required(spectral_bound(A0, A1, tau, 0.0), tau)
        max_nodes = 1200 if max_nodes is None else int(max_nodes)
    else:
        N = int(n_nodes)
        max_nodes = N if max_nodes is None else int(max_nodes)
    history = []
    sigma_cut, rho, w = float("nan"), float("nan"), -1
    prev = None
    while True:
        lam, raw = _attempt(A0, A1, tau, N, count, tol)
        ok, n_in = True, min(count, lam.size)
        need = N + 1
        if verify in ("winding", "both"):
            okw, n_in, sigma_cut, rho, w, expected = _winding_check(A0, A1, tau, lam, count)
            history.append((N, w, expected))
            ok &= okw
            need = nodes_required(rho, tau)
        if verify in ("refine", "both") and ok:
            # agreement with a finer discretisation, and N resolving |lambda| tau / 2
            N2 = int(np.ceil(1.25 * N)) + 4
            lam2, _ = _attempt(A0, A1, tau, N2, count, tol)
            top = lam[:count]
            okr = (_agree(lam, lam2, count, 1e3 * tol)
                   and (top.size == 0 or N >= nodes_required(float(np.max(np.abs(top))), tau)))
            history.append((N, "agree" if okr else "differ", N2))
            if not okr:
                need = max(need, N2)
            ok &= okr
        if ok and lam.size:
            keep = max(min(count, lam.size), n_in)
            roots = _make_roots(lam[:keep], raw[:keep], A0, A1, tau)
            return RootsResult(roots[:count], N, sigma_cut, rho, w, history)
        # stall: the same roots and the same (too large) winding count at N well above
        # the resolution requirement -> refining will not help (typically a multiple
        # root, counted with its multiplicity by the winding number, once by Newton).
        if verify in ("winding", "both") and len(history) >= 4 and N >= need:
            last = history[-4:]
            if (all(h[1] == last[0][1] and h[2] == last[0][2] for h in last)
                    and last[0][1] > last[0][2] and prev is not None
                    and _agree(lam, prev, n_in, 1e3 * tol)):
                raise NotConvergedError(
                    f"winding count {last[0][1]} exceeds the {last[0][2]} roots found at "
                    f"every N in {[h[0] for h in last]}: a multiple root? (multiple roots "
                    "are not supported)")
        prev = lam
        # grow by 1.25x..2x: toward the resolution need, but not trusting a need computed
        # from a failed attempt (its cut may be far too deep) for more than a doubling
        newN = int(np.clip(need, np.ceil(1.25 * N), 2 * N))
        if newN > max_nodes:
            if N >= max_nodes:
                raise NotConvergedError(
                    f"rightmost roots not verified with N <= {max_nodes} Chebyshev nodes "
                    f"(attempts: {history}); pass a larger max_nodes")
            newN = max_nodes
        N = newN


def rightmost_roots(A0, A1, tau, count=6, *, n_nodes=None, max_nodes=None, tol=1e-10,
                    verify="winding"):
    """The ``count`` rightmost characteristic roots of x' = A0 x + A1 x(t - tau).

    A0, A1: real (n, n) [1/s]; tau: delay [s].
    Returns list[Root] with Im >= 0 only (a root with Im > 0 stands for the conjugate
    pair), sorted by real part descending; each polished by Newton to relative step
    <= tol and verified by the argument principle (all roots right of the last
    reported one, up to a gap, are found).

    n_nodes=None: N chosen from the spectral bound (module docstring) and increased
    (x1.25 to x2) until verified, at most max_nodes (default 1200).
    n_nodes=N: start at N; with max_nodes=None the discretisation is fixed at N and
    NotConvergedError is raised if the verification fails.

    verify="winding" (default): argument principle around all roots right of a cut
    below the reported ones (module docstring). verify="refine": the ``count`` polished
    roots at N and at ceil(1.25 N) + 4 agree to 1e3 tol (relative) and
    N >= nodes_required(max |lambda|). verify="both": both.
    Fewer than ``count`` roots are returned only if the winding check proves there are
    no more right of the cut (e.g. A1 = 0: the n eigenvalues of A0).
    """
    return rightmost_roots_result(A0, A1, tau, count, n_nodes=n_nodes,
                                  max_nodes=max_nodes, tol=tol, verify=verify).roots


# ----------------------------------------------------------------------------
# sensitivity and second-order systems
# ----------------------------------------------------------------------------
def root_derivative(root, A1, tau, dA0=None, dA1=None, dtau=0.0):
    """d lambda / d p for a simple root, from implicit differentiation:

        d lambda/dp = - w^H (dDelta/dp) v / (w^H Delta'(lambda) v),
        dDelta/dp = -dA0 - dA1 e^{-lambda tau} + lambda A1 e^{-lambda tau} dtau.

    root: a :class:`Root`; A1, tau of the system; dA0, dA1, dtau: derivatives of
    A0, A1, tau with respect to the parameter p. Units: [1/s per unit p].
    """
    A1 = np.atleast_2d(np.asarray(A1, dtype=float))
    lam = root.value
    v, w = root.right, root.left
    e = np.exp(-lam * tau)
    n = A1.shape[0]
    dD = np.zeros((n, n), dtype=complex)
    if dA0 is not None:
        dD -= np.asarray(dA0, dtype=float)
    if dA1 is not None:
        dD -= np.asarray(dA1, dtype=float) * e
    if dtau:
        dD += lam * A1 * e * float(dtau)
    Dp = np.eye(n) + tau * A1 * e
    return complex(-(w.conj() @ dD @ v) / (w.conj() @ Dp @ v))


def second_order_to_first_order(M, C, K, K_tau):
    """M q'' + C q' + K q = K_tau q(t - tau)  ->  x' = A0 x + A1 x(t - tau).

    State x = [q; q'] (all positions first, then all velocities):
        A0 = [[0, I], [-M^{-1} K, -M^{-1} C]],   A1 = [[0, 0], [M^{-1} K_tau, 0]].
    M [kg], C [N s/m], K, K_tau [N/m]; scalars are accepted for one degree of freedom.
    """
    M, C, K, K_tau = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (M, C, K, K_tau))
    m = M.shape[0]
    Minv_K = np.linalg.solve(M, K)
    Minv_C = np.linalg.solve(M, C)
    Minv_Kt = np.linalg.solve(M, K_tau)
    Z, I = np.zeros((m, m)), np.eye(m)
    A0 = np.block([[Z, I], [-Minv_K, -Minv_C]])
    A1 = np.block([[Z, Z], [Minv_Kt, Z]])
    return A0, A1
