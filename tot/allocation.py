"""Tendon allocation: admissible tensions for tau = G t (paper Sec. 2-4).

Notation (paper Sec. 2-4, generalised to per-tendon bounds t_min,i <= t_i <= f_y,i):

    A     = {t : t_min <= t <= f_y}                  admissible set (Definition 1: t_min = 0)
    D     = diag(2 / (f_y - t_min))                  scaling of Theorem 1
    t_d   = (t_min + f_y) / 2                        mid-range tensions (50 % yield)
    e     = [1 ... 1]^T
    S(t)  = ||D (t - t_d)||_inf                      percent saturation (eq. 3), as a fraction:
                                                     S = 1 means a tendon at slack or at yield
    t in A  <=>  S(t) <= 1;  robust margin delta:  S(t) <= delta   (Theorem 1 (ii))
    gamma = min_i min(t_i - t_min,i, f_y,i - t_i)  (Corollary 1: f_y/2 - ||t - t_d||_inf)

With t_min = 0 these are the paper's D = diag(2/f_y), ||D t - e||_inf and t_d = D^{-1} e.

Solutions of G t = tau (Sec. 3), from the SVD G = U Sigma V^T with rank r:

    exists     <=>  G_L tau = 0,  G_L = U[:, r:]^T          (rank-revealing)
    t(eta)      =   G_pinv tau + G_perp eta                  (eq. 2, G_perp = V[:, r:] orthonormal)
    rho(G)      =   m - r                                    null-space dimension
    eta_2       =   G_perp^T t_d                             argmin ||t(eta) - t_d||_2 (closed form)
    eta_inf     =   argmin_eta ||D (t(eta) - t_d)||_inf      linear program (HiGHS)

Tolerances (stated once, used everywhere):
  * rank: singular values sigma_i <= tol count as zero, tol = max(n, m) * eps * sigma_1
    (the numpy.linalg.matrix_rank convention) unless given.
  * existence: ||G_L tau||_2 <= EXIST_RTOL * max(||tau||_2, TINY)   with EXIST_RTOL = 1e-9.
  * admissibility: S <= delta + FEAS_TOL with FEAS_TOL = 1e-9 (the closed set; the paper's
    Definition 1 is the open set, S < 1).

Sign convention (see tot.model.build): G = -dL/dq, t >= 0 pulls.

For eta_2 with non-uniform bounds note that G_perp^T t_d minimises the unscaled distance
||t - t_d||_2 (the paper's formula); eta_inf minimises the scaled distance S.
"""
from __future__ import annotations

import enum
from bisect import bisect_left, bisect_right
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.linalg.lapack import dgecon as _gecon, dgetrf as _getrf, dgetrs as _getrs
from scipy.optimize import linprog

EXIST_RTOL = 1e-9
FEAS_TOL = 1e-9
KKT_RCOND = 1e-10   # basis reuse is refused when the KKT matrix has 1-norm rcond below this
_TINY = 1e-300
_SLOPE_RTOL = 1e-13   # minmax_1d: slopes this close (relative) are merged as parallel

__all__ = [
    "EXIST_RTOL", "FEAS_TOL", "Status", "Allocation", "scaling", "decompose", "rho", "exists",
    "eta_2", "eta_inf", "tensions", "saturation", "gamma", "allocate", "least_squares_batch",
    "minmax_1d", "MinMaxAllocator", "pulley_bound", "leverage_k", "tensegrity_bound",
]


class Status(enum.Enum):
    """Outcome of an allocation."""

    ADMISSIBLE = "admissible"      # S <= delta: t in A (with margin delta)
    SATURATED = "saturated"        # G t = tau solvable, but every solution has S > delta
    NO_SOLUTION = "no_solution"    # G t = tau has no solution (G_L tau != 0)


@dataclass(frozen=True)
class Allocation:
    """Tensions for one (G, tau).

    t: (m,) tensions (NaN if no solution); S: saturation ||D (t - t_d)||_inf (inf if no
    solution); eta: free parameters in the G_perp basis (None where not computed);
    feasible: S <= delta; status: a :class:`Status`; message: one line for humans.
    """

    t: np.ndarray
    S: float
    eta: np.ndarray | None
    feasible: bool
    status: Status
    message: str


# ----------------------------------------------------------------------------- scaling

def scaling(t_min, t_max) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Theorem 1 scaling for bounds t_min <= t <= t_max: return (D, e, t_d).

    D = diag(2 / (t_max - t_min)) as an (m, m) array, e = ones(m), t_d = (t_min + t_max) / 2.
    """
    t_min, t_max = _bounds(t_min, t_max)
    return np.diag(2.0 / (t_max - t_min)), np.ones(t_min.size), 0.5 * (t_min + t_max)


def _bounds(t_min, t_max) -> tuple[np.ndarray, np.ndarray]:
    t_min = np.atleast_1d(np.asarray(t_min, dtype=float))
    t_max = np.atleast_1d(np.asarray(t_max, dtype=float))
    t_min, t_max = np.broadcast_arrays(t_min, t_max)
    if np.any(~(t_max > t_min)):
        k = int(np.flatnonzero(~(t_max > t_min))[0])
        raise ValueError(f"tension bounds: t_max[{k}] = {t_max[k]} must exceed t_min[{k}] = {t_min[k]}")
    return t_min.astype(float), t_max.astype(float)


def _d_td(t_min, t_max) -> tuple[np.ndarray, np.ndarray]:
    """The diagonal of D and t_d as vectors."""
    t_min, t_max = _bounds(t_min, t_max)
    return 2.0 / (t_max - t_min), 0.5 * (t_min + t_max)


def saturation(t, t_min, t_max) -> float:
    """Percent saturation S = ||D (t - t_d)||_inf as a fraction (eq. 3); inf for NaN tensions."""
    d, t_d = _d_td(t_min, t_max)
    t = np.asarray(t, dtype=float)
    if np.any(~np.isfinite(t)):
        return float("inf")
    return float(np.max(np.abs(d * (t - t_d)))) if t.size else 0.0


def gamma(t, t_min, t_max) -> float:
    """Saturation margin (Corollary 1): the smallest ||d||_inf with t + d on the boundary of A.

    gamma = min_i min(t_i - t_min,i, t_max,i - t_i); for uniform bounds f_y/2 - ||t - t_d||_inf.
    Negative when t is outside A.
    """
    t_min, t_max = _bounds(t_min, t_max)
    t = np.asarray(t, dtype=float)
    return float(np.min(np.minimum(t - t_min, t_max - t)))


# ----------------------------------------------------------------------------- G = U S V^T

def decompose(G, tol: float | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """SVD of G (n x m): return (G_pinv (m x n), G_perp (m x rho) orthonormal, rank).

    Singular values <= tol count as zero; default tol = max(n, m) * eps * sigma_1.
    G G_pinv G = G, G G_perp = 0, G_perp^T G_perp = I, rho(G) = m - rank.
    """
    G = np.atleast_2d(np.asarray(G, dtype=float))
    n, m = G.shape
    U, sv, Vt = np.linalg.svd(G)
    r = _rank(sv, n, m, tol)
    G_pinv = (Vt[:r].T / sv[:r]) @ U[:, :r].T
    return G_pinv, Vt[r:].T.copy(), r


def _rank(sv, n, m, tol) -> int:
    if sv.size == 0:
        return 0
    if tol is None:
        tol = max(n, m) * np.finfo(float).eps * sv[0]
    return int(np.sum(sv > tol))


def rho(G, tol: float | None = None) -> int:
    """Null-space dimension rho(G) = m - rank(G) (Sec. 3)."""
    return decompose(G, tol)[1].shape[1]


def exists(G, tau, tol: float | None = None, rank_tol: float | None = None) -> bool:
    """Is G t = tau solvable?  ||G_L tau||_2 <= tol * ||tau||_2 with G_L = U[:, rank:]^T.

    tol defaults to EXIST_RTOL = 1e-9 (relative to ||tau||_2); rank_tol as in :func:`decompose`.
    tau = 0 always has a solution.
    """
    G = np.atleast_2d(np.asarray(G, dtype=float))
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    n, m = G.shape
    U, sv, _ = np.linalg.svd(G)
    r = _rank(sv, n, m, rank_tol)
    return _exists_from_u(U, r, tau, tol)


def _exists_from_u(U, r, tau, tol) -> bool:
    tol = EXIST_RTOL if tol is None else tol
    if r == U.shape[0]:
        return True
    res = np.linalg.norm(U[:, r:].T @ tau)
    return bool(res <= tol * max(np.linalg.norm(tau), _TINY))


# ----------------------------------------------------------------------------- eta

def eta_2(G_perp, t_d) -> np.ndarray:
    """Least-squares free parameters eta_2 = G_perp^T t_d (argmin ||t(eta) - t_d||_2).

    Exact because G_pinv tau lies in range(G^T), orthogonal to null(G) = range(G_perp).
    """
    return np.asarray(G_perp).T @ np.asarray(t_d, dtype=float)


def eta_inf(G_pinv, G_perp, tau, t_min, t_max) -> np.ndarray:
    """Min-max free parameters: argmin_eta ||D (G_perp eta + G_pinv tau - t_d)||_inf.

    The linear program in (eta, theta) of Sec. 4, solved by HiGHS (scipy.optimize.linprog):
        min theta   s.t.   -theta e <= A eta + b <= theta e,   A = D G_perp, b = D (G_pinv tau - t_d)
    """
    d, t_d = _d_td(t_min, t_max)
    G_perp = np.asarray(G_perp, dtype=float)
    rho_ = G_perp.shape[1]
    if rho_ == 0:
        return np.zeros(0)
    A = d[:, None] * G_perp
    b = d * (np.asarray(G_pinv) @ np.atleast_1d(np.asarray(tau, dtype=float)) - t_d)
    m = A.shape[0]
    c = np.r_[np.zeros(rho_), 1.0]
    ones = np.ones((m, 1))
    A_ub = np.block([[A, -ones], [-A, -ones]])
    b_ub = np.r_[-b, b]
    bounds = [(None, None)] * rho_ + [(0, None)]
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:  # cannot happen for a bounded, always-feasible LP; say so if it does
        raise RuntimeError(f"eta_inf: HiGHS returned status {res.status}: {res.message}")
    return res.x[:rho_]


def tensions(G_pinv, G_perp, tau, eta) -> np.ndarray:
    """t(eta) = G_pinv tau + G_perp eta (eq. 2)."""
    return np.asarray(G_pinv) @ np.atleast_1d(np.asarray(tau, dtype=float)) + np.asarray(G_perp) @ np.asarray(eta)


# ----------------------------------------------------------------------------- allocate

_MSG = {
    Status.ADMISSIBLE: "admissible tensions",
    Status.SATURATED: "G t = tau is solvable but no admissible tensions exist (S > delta)",
    Status.NO_SOLUTION: "G t = tau has no solution (tau not in range(G))",
}


def _result(t, S, eta, delta) -> Allocation:
    status = Status.ADMISSIBLE if S <= delta + FEAS_TOL else Status.SATURATED
    return Allocation(t, S, eta, status is Status.ADMISSIBLE, status, _MSG[status])


def _no_solution(m) -> Allocation:
    return Allocation(np.full(m, np.nan), float("inf"), None, False, Status.NO_SOLUTION,
                      _MSG[Status.NO_SOLUTION])


def allocate(G, tau, t_min, t_max, mode: str = "minmax", delta: float = 1.0,
             tol: float | None = None) -> Allocation:
    """Tensions for tau = G t with eta_inf (mode="minmax") or eta_2 (mode="least_squares").

    feasible is S <= delta (Theorem 1 with margin delta; delta = 1 is t in A).
    If G t = tau has no solution (see :func:`exists`), status is NO_SOLUTION, t is NaN, S inf.
    tol is the rank tolerance of :func:`decompose`.
    """
    if mode not in ("minmax", "least_squares"):
        raise ValueError(f"allocate: mode must be 'minmax' or 'least_squares', got {mode!r}")
    G = np.atleast_2d(np.asarray(G, dtype=float))
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    n, m = G.shape
    if tau.shape != (n,):
        raise ValueError(f"allocate: tau has shape {tau.shape}, G is {n} x {m}")
    t_min, t_max = _bounds(t_min, t_max)
    if t_min.size != m:
        raise ValueError(f"allocate: {t_min.size} tension bounds for {m} tendons")
    U, sv, Vt = np.linalg.svd(G)
    r = _rank(sv, n, m, tol)
    if not _exists_from_u(U, r, tau, None):
        return _no_solution(m)
    G_pinv = (Vt[:r].T / sv[:r]) @ U[:, :r].T
    G_perp = Vt[r:].T
    _, t_d = _d_td(t_min, t_max)
    if mode == "least_squares":
        eta = eta_2(G_perp, t_d)
    else:
        eta = eta_inf(G_pinv, G_perp, tau, t_min, t_max)
    t = tensions(G_pinv, G_perp, tau, eta)
    return _result(t, saturation(t, t_min, t_max), eta, delta)


def least_squares_batch(G, tau, t_min, t_max, tol: float | None = None) -> np.ndarray:
    """Vectorised least-squares allocation over a grid: G (N, n, m), tau (N, n) -> t (N, m).

    t = G_pinv tau + G_perp G_perp^T t_d = t_d + G_pinv (tau - G t_d), one batched SVD.
    Rows where G t = tau has no solution (same test as :func:`exists`) are NaN.
    """
    G = np.asarray(G, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if G.ndim != 3 or tau.shape != G.shape[:2]:
        raise ValueError(f"least_squares_batch: need G (N, n, m) and tau (N, n), got {G.shape}, {tau.shape}")
    N, n, m = G.shape
    _, t_d = _d_td(t_min, t_max)
    U, sv, Vt = np.linalg.svd(G)                        # (N,n,n), (N,k), (N,m,m)
    k = sv.shape[1]
    thr = (max(n, m) * np.finfo(float).eps * sv[:, :1]) if tol is None else np.full((N, 1), tol)
    keep = sv > thr                                     # (N, k)
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    rhs = tau - G @ t_d                                 # (N, n)
    Ut_rhs = np.einsum("nij,ni->nj", U[:, :, :k], rhs)  # U^T rhs, (N, k)
    t = t_d + np.einsum("nji,nj->ni", Vt[:, :k, :], inv * Ut_rhs)
    # existence: the part of tau outside range(G): components of U^T tau on dropped directions
    Ut_tau = np.einsum("nij,ni->nj", U, tau)            # (N, n)
    drop = np.ones((N, n), dtype=bool)
    drop[:, :k] = ~keep
    res = np.sqrt(np.sum(np.where(drop, Ut_tau, 0.0) ** 2, axis=1))
    ok = res <= EXIST_RTOL * np.maximum(np.linalg.norm(tau, axis=1), _TINY)
    t[~ok] = np.nan
    return t


# ----------------------------------------------------------------------------- rho = 1

def _envelope(p, c):
    """Upper envelope of lines y = p_k x + c_k with p_k > 0: (slopes, intercepts, breakpoints).

    Convex-hull trick after sorting by slope: O(m log m). Line j is the maximum on
    [X[j-1], X[j]] (X[-1] = -inf, X[len] = +inf).
    """
    order = np.lexsort((c, p))
    P: list[float] = []
    C: list[float] = []
    for k in order:
        pk, ck = float(p[k]), float(c[k])
        if P and pk - P[-1] <= _SLOPE_RTOL * pk:   # equal slope (to rounding): the higher one wins
            if ck <= C[-1]:
                continue
            P.pop(); C.pop()
        while len(P) >= 2 and (ck - C[-2]) * (P[-1] - P[-2]) >= (C[-1] - C[-2]) * (pk - P[-2]):
            P.pop(); C.pop()
        P.append(pk); C.append(ck)
    X = [(C[j] - C[j + 1]) / (P[j + 1] - P[j]) for j in range(len(P) - 1)]
    return P, C, X


def _env_line(env, x):
    P, C, X = env
    j = bisect_left(X, x)
    return P[j], C[j]


def minmax_1d(a, b) -> tuple[float, float]:
    """Exact argmin_x max_k |a_k x + b_k| for a null space of dimension 1: return (x, value).

    f(x) = max(U_plus(x), U_minus(x), C0) with U_plus = max_k(|a_k| x + sgn(a_k) b_k)
    increasing, U_minus = max_k(-|a_k| x - sgn(a_k) b_k) decreasing, C0 = max |b_k| over a_k = 0.
    The minimum of max(U_plus, U_minus) is their unique crossing, found by bisection over the
    merged breakpoints of the two envelopes: O(m log m), no iteration tolerance.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    nz = a != 0.0
    C0 = float(np.max(np.abs(b[~nz]))) if np.any(~nz) else 0.0
    if not np.any(nz):
        return 0.0, C0
    p = np.abs(a[nz])
    c = np.sign(a[nz]) * b[nz]
    up = _envelope(p, c)        # U_plus(x)
    um = _envelope(p, -c)       # U_minus(x) = V(-x), V(u) = max_k(p_k u - c_k)

    def h(x):
        pp, cp = _env_line(up, x)
        pm, cm = _env_line(um, -x)
        return (pp * x + cp) - (-pm * x + cm)

    B = sorted(up[2] + [-x for x in um[2]])
    lo, hi = 0, len(B)          # first breakpoint index with h >= 0
    while lo < hi:
        mid = (lo + hi) // 2
        if h(B[mid]) >= 0:
            hi = mid
        else:
            lo = mid + 1
    # on the interval (B[lo-1], B[lo]) both envelopes are single lines; pick them by counting
    # breakpoints (no arithmetic on the interval ends, which may be huge for near-parallel lines)
    j_up = bisect_right(up[2], B[lo - 1]) if lo > 0 else 0
    j_um = bisect_right(um[2], -B[lo]) if lo < len(B) else 0
    pp, cp = up[0][j_up], up[1][j_up]
    pm, cm = um[0][j_um], um[1][j_um]
    x = (cm - cp) / (pp + pm)
    return x, max(pp * x + cp, C0)


# ----------------------------------------------------------------------------- compiled min-max LP
#
# In scaled deviations u = D (t - t_d) the allocation LP is  min ||u||_inf  s.t.  (G D^-1) u = r,
# r = tau - G t_d. With u = u_p + Z eta (Z a basis of null(G D^-1), rho columns) it is the discrete
# Chebyshev problem  min_eta max_k |u_p,k + z_k . eta|:
#
#     (P)  min s   s.t.   s - sigma z_k . eta >= sigma u_p,k      for all k, sigma = +-1
#     (D)  max sum_j y_j sigma_j u_p,kj   s.t.   sum_j y_j sigma_j z_kj = 0,  sum_j y_j = 1,  y >= 0
#
# A basis is rho + 1 rows (k_j, sigma_j); M has rows [-sigma_j z_kj, 1], the basic point
# (eta, s) = M^-1 b with b_j = sigma_j u_p,kj, the multipliers y = M^-T e (the last row of M^-1).
# The dual simplex (Stiefel's exchange method) keeps y >= 0 and brings in the most violated row
# (|u_k| > s) until none is: then (eta, s) is optimal, certified by y >= 0 and max_k |u_k| <= s.

_FAST_OK, _FAST_ILLCOND, _FAST_FAIL = 0, 1, 2
_PIVOT_RTOL = 1e-11    # Gauss-Jordan: pivots below this (relative to max |M|) count as singular
_PRIMAL_TOL = 1e-12    # a row is violated if |u_k| - s > _PRIMAL_TOL * max(1, s)
_DUAL_TOL = 1e-11      # certificate: y_j >= -_DUAL_TOL
_HARRIS = 1e-13        # Harris ratio test relaxation (absolute, y is normalised to sum 1)
_REFACTOR = 40         # fresh M^-1 every so many pivots
_EPS = float(np.finfo(float).eps)
_NO_BASIS = (np.empty(0, dtype=np.int64), np.empty(0))


@njit(cache=True)
def _gj_inverse(M, Minv) -> bool:
    """Minv = M^-1 by Gauss-Jordan with partial pivoting; False if a pivot is tiny."""
    p = M.shape[0]
    A = M.copy()
    scale = 0.0
    for i in range(p):
        for j in range(p):
            Minv[i, j] = 0.0
            scale = max(scale, abs(A[i, j]))
        Minv[i, i] = 1.0
    if scale == 0.0:
        return False
    for c in range(p):
        piv = c
        best = abs(A[c, c])
        for r in range(c + 1, p):
            if abs(A[r, c]) > best:
                best = abs(A[r, c])
                piv = r
        if best <= _PIVOT_RTOL * scale:
            return False
        if piv != c:
            for j in range(p):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
                Minv[c, j], Minv[piv, j] = Minv[piv, j], Minv[c, j]
        inv = 1.0 / A[c, c]
        for j in range(p):
            A[c, j] *= inv
            Minv[c, j] *= inv
        for r in range(p):
            if r != c:
                f = A[r, c]
                if f != 0.0:
                    for j in range(p):
                        A[r, j] -= f * A[c, j]
                        Minv[r, j] -= f * Minv[c, j]
    return True


@njit(cache=True)
def _dual_feasible(M) -> bool:
    """Is M nonsingular with y = M^-T e >= -_DUAL_TOL?  (LU of M^T, partial pivoting: p^3 / 3.)"""
    p = M.shape[0]
    A = M.T.copy()
    y = np.zeros(p)
    y[p - 1] = 1.0
    scale = 0.0
    for i in range(p):
        for j in range(p):
            scale = max(scale, abs(A[i, j]))
    for c in range(p):
        piv = c
        best = abs(A[c, c])
        for r in range(c + 1, p):
            if abs(A[r, c]) > best:
                best = abs(A[r, c])
                piv = r
        if best <= _PIVOT_RTOL * scale:
            return False
        if piv != c:
            for j in range(c, p):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            y[c], y[piv] = y[piv], y[c]
        for r in range(c + 1, p):
            f = A[r, c] / A[c, c]
            if f != 0.0:
                for j in range(c + 1, p):
                    A[r, j] -= f * A[c, j]
                y[r] -= f * y[c]
    for i in range(p - 1, -1, -1):
        acc = y[i]
        for j in range(i + 1, p):
            acc -= A[i, j] * y[j]
        y[i] = acc / A[i, i]
        if y[i] < -_DUAL_TOL:
            return False
    return True


@njit(cache=True)
def _basis_matrix(Z, bk, bs, M):
    p = bk.size
    rho = p - 1
    for j in range(p):
        for c in range(rho):
            M[j, c] = -bs[j] * Z[bk[j], c]
        M[j, rho] = 1.0


@njit(cache=True)
def _cold_basis(Z, up, bk, bs, M, Minv) -> bool:
    """A dual-feasible starting basis on the largest |u_p,k| (u_p is the least-squares deviation
    when Z is orthonormal): rho rows z_k taken greedily if linearly independent (Gram-Schmidt,
    z_kj = sum_i L_ji q_i), one more row z_e, then the null vector mu = (mu', 1) of their z_k
    from L^T mu' = -Q z_e, and signs sigma_j = g sign(mu_j) (y_j = |mu_j| / ||mu||_1), with g = +-1
    making the dual objective g sum_j mu_j u_p,kj nonnegative. M is then nonsingular."""
    m, rho = Z.shape
    p = rho + 1
    order = np.argsort(-np.abs(up))
    used = np.zeros(m, dtype=np.bool_)
    Qs = np.empty((rho, rho))
    L = np.zeros((rho, rho))
    rv = np.empty(rho)
    coef = np.empty(rho)
    zmax = 0.0
    for k in range(m):
        nz = 0.0
        for c in range(rho):
            nz += Z[k, c] * Z[k, c]
        zmax = max(zmax, nz)
    nsel = 0
    for thr in (1e-3, 1e-8):
        for k in order:
            if used[k]:
                continue
            for c in range(rho):
                rv[c] = Z[k, c]
            for i in range(nsel):
                coef[i] = 0.0
            for _ in range(2):                       # Gram-Schmidt, twice is enough
                for i in range(nsel):
                    dot = 0.0
                    for c in range(rho):
                        dot += Qs[i, c] * rv[c]
                    coef[i] += dot
                    for c in range(rho):
                        rv[c] -= dot * Qs[i, c]
            nr = 0.0
            for c in range(rho):
                nr += rv[c] * rv[c]
            if nr > thr * thr * zmax:
                nr = np.sqrt(nr)
                for c in range(rho):
                    Qs[nsel, c] = rv[c] / nr
                for i in range(nsel):
                    L[nsel, i] = coef[i]
                L[nsel, nsel] = nr
                bk[nsel] = k
                used[k] = True
                nsel += 1
                if nsel == rho:
                    break
        if nsel == rho:
            break
    if nsel < rho:
        return False
    e = -1
    for k in order:
        if not used[k]:
            e = k
            break
    if e < 0:
        return False
    bk[rho] = e
    mu = np.empty(p)
    mu[rho] = 1.0
    for i in range(rho - 1, -1, -1):
        acc = 0.0
        for c in range(rho):
            acc -= Qs[i, c] * Z[e, c]
        for j in range(i + 1, rho):
            acc -= L[j, i] * mu[j]
        mu[i] = acc / L[i, i]
    obj = 0.0
    mmax = 0.0
    for j in range(p):
        obj += mu[j] * up[bk[j]]
        mmax = max(mmax, abs(mu[j]))
    g = 1.0 if obj >= 0.0 else -1.0
    for j in range(p):
        if abs(mu[j]) <= 1e-14 * mmax:               # y_j = 0: either sign, take the residual's
            bs[j] = 1.0 if up[bk[j]] >= 0.0 else -1.0
        else:
            bs[j] = g if mu[j] > 0.0 else -g
    _basis_matrix(Z, bk, bs, M)
    return _gj_inverse(M, Minv)


@njit(cache=True)
def _cheb(Z, up, ks0, sg0, max_iter):
    """Dual simplex for min_eta max_k |up_k + Z_k eta|: (code, u, bk, bs, pivots, warm).

    ks0, sg0: a previous optimal basis (tendon indices and signs), tried first if it has rho + 1
    rows, is nonsingular and dual feasible. code is _FAST_OK or _FAST_FAIL (iteration cap,
    singular basis, failed certificate).
    """
    m, rho = Z.shape
    p = rho + 1
    bk = np.empty(p, dtype=np.int64)
    bs = np.empty(p)
    M = np.empty((p, p))
    Minv = np.empty((p, p))
    u = np.empty(m)
    warm = False
    if ks0.size == p:
        ok = True
        for j in range(p):
            if ks0[j] < 0 or ks0[j] >= m:
                ok = False
            bk[j] = ks0[j]
            bs[j] = sg0[j]
        if ok:
            _basis_matrix(Z, bk, bs, M)
            warm = _dual_feasible(M) and _gj_inverse(M, Minv)
    if not warm:
        if not _cold_basis(Z, up, bk, bs, M, Minv):
            return _FAST_FAIL, u, bk, bs, 0, warm
    b = np.empty(p)
    for j in range(p):
        b[j] = bs[j] * up[bk[j]]
    x = np.empty(p)
    w = np.empty(p)
    pivots = 0
    since = 0            # pivots since the last fresh inverse
    ndeg = 0             # consecutive degenerate pivots
    bland = False
    for it in range(max_iter):
        for i in range(p):
            acc = 0.0
            for j in range(p):
                acc += Minv[i, j] * b[j]
            x[i] = acc
        s = x[rho]
        tol = _PRIMAL_TOL * max(1.0, abs(s))
        q = -1
        worst = tol
        for k in range(m):
            acc = up[k]
            for c in range(rho):
                acc += Z[k, c] * x[c]
            u[k] = acc
            e = abs(acc) - s
            if e > worst:
                q = k
                if bland:
                    break
                worst = e
        if q < 0:
            if since == 0:           # certificate on a fresh inverse: y >= 0, max |u| <= s
                good = True
                for j in range(p):
                    if Minv[rho, j] < -_DUAL_TOL:
                        good = False
                if good:
                    return _FAST_OK, u, bk, bs, pivots, warm
                return _FAST_FAIL, u, bk, bs, pivots, warm
            _basis_matrix(Z, bk, bs, M)
            if not _gj_inverse(M, Minv):
                return _FAST_FAIL, u, bk, bs, pivots, warm
            since = 0
            continue
        sq = 1.0 if u[q] >= 0.0 else -1.0
        # w = M^-T a, a = [-sq z_q, 1]
        for j in range(p):
            w[j] = Minv[rho, j]
        for i in range(rho):
            ai = -sq * Z[q, i]
            for j in range(p):
                w[j] += Minv[i, j] * ai
        wmax = 0.0
        for j in range(p):
            wmax = max(wmax, abs(w[j]))
        wtol = 1e-9 * wmax
        # Harris ratio test: bound with relaxed y, then the largest w among ratios below it
        theta = np.inf
        for j in range(p):
            if w[j] > wtol:
                theta = min(theta, (max(Minv[rho, j], 0.0) + _HARRIS) / w[j])
        jl = -1
        for j in range(p):
            if w[j] > wtol and max(Minv[rho, j], 0.0) / w[j] <= theta:
                if jl < 0:
                    jl = j
                elif bland:
                    if bk[j] < bk[jl]:
                        jl = j
                elif w[j] > w[jl]:
                    jl = j
        if jl < 0:
            return _FAST_FAIL, u, bk, bs, pivots, warm
        if max(Minv[rho, jl], 0.0) <= _HARRIS:
            ndeg += 1
            if ndeg > p:
                bland = True
        else:
            ndeg = 0
        # M^-1 update for row jl of M replaced by a: column jl / w_jl, others minus its multiples
        inv = 1.0 / w[jl]
        for i in range(p):
            cj = Minv[i, jl] * inv
            if cj != 0.0:
                for l in range(p):
                    Minv[i, l] -= cj * w[l]
            Minv[i, jl] = cj
        bk[jl] = q
        bs[jl] = sq
        b[jl] = sq * up[q]
        pivots += 1
        since += 1
        if since >= _REFACTOR:
            _basis_matrix(Z, bk, bs, M)
            if not _gj_inverse(M, Minv):
                return _FAST_FAIL, u, bk, bs, pivots, warm
            since = 0
    return _FAST_FAIL, u, bk, bs, pivots, warm


@njit(cache=True)
def _null_qr(G, tau, d, t_d, cond_max):
    """Householder QR of (G D^-1)^T = Q R: (ok, Z, u_p) with Z = Q[:, n:] (orthonormal basis of
    null(G D^-1)) and u_p = Q[:, :n] R^-T (tau - G t_d) (the least-squares deviation).
    ok is False if cond_1(R) > cond_max (then the caller decides rank and existence by SVD)."""
    n, m = G.shape
    rho = m - n
    A = np.empty((m, n))
    for k in range(m):
        for i in range(n):
            A[k, i] = G[i, k] / d[k]
    r = np.empty(n)
    for i in range(n):
        acc = tau[i]
        for k in range(m):
            acc -= G[i, k] * t_d[k]
        r[i] = acc
    V = np.zeros((m, n))
    beta = np.empty(n)
    dots = np.empty(max(n, rho + 1))
    Z = np.empty((m, rho))
    up = np.empty(m)
    for j in range(n):
        nrm = 0.0
        for i in range(j, m):
            nrm += A[i, j] * A[i, j]
        nrm = np.sqrt(nrm)
        if nrm == 0.0:
            return False, Z, up
        a0 = A[j, j]
        alpha = -nrm if a0 >= 0.0 else nrm
        vv = 0.0
        for i in range(j, m):
            V[i, j] = A[i, j]
        V[j, j] = a0 - alpha
        for i in range(j, m):
            vv += V[i, j] * V[i, j]
        beta[j] = 2.0 / vv
        A[j, j] = alpha
        for i in range(j + 1, m):
            A[i, j] = 0.0
        for c in range(j + 1, n):
            dots[c] = 0.0
        for i in range(j, m):
            vi = V[i, j]
            for c in range(j + 1, n):
                dots[c] += vi * A[i, c]
        for i in range(j, m):
            f = beta[j] * V[i, j]
            for c in range(j + 1, n):
                A[i, c] -= f * dots[c]
    # cond_1(R) = ||R||_1 ||R^-1||_1, R^-1 by back substitution
    Rinv = np.zeros((n, n))
    for c in range(n):
        Rinv[c, c] = 1.0 / A[c, c]
        for i in range(c - 1, -1, -1):
            acc = 0.0
            for k in range(i + 1, c + 1):
                acc += A[i, k] * Rinv[k, c]
            Rinv[i, c] = -acc / A[i, i]
    n1 = 0.0
    n1i = 0.0
    for c in range(n):
        sa = 0.0
        si = 0.0
        for i in range(c + 1):
            sa += abs(A[i, c])
            si += abs(Rinv[i, c])
        n1 = max(n1, sa)
        n1i = max(n1i, si)
    if not (n1 * n1i <= cond_max):
        return False, Z, up
    # Y = Q [[w, 0], [0, I]],  w = R^-T r
    p = rho + 1
    Y = np.zeros((m, p))
    for i in range(n):
        acc = r[i]
        for k in range(i):
            acc -= A[k, i] * Y[k, 0]
        Y[i, 0] = acc / A[i, i]
    for c in range(rho):
        Y[n + c, 1 + c] = 1.0
    for j in range(n - 1, -1, -1):
        for c in range(p):
            dots[c] = 0.0
        for i in range(j, m):
            vi = V[i, j]
            for c in range(p):
                dots[c] += vi * Y[i, c]
        for i in range(j, m):
            f = beta[j] * V[i, j]
            for c in range(p):
                Y[i, c] -= f * dots[c]
    for k in range(m):
        up[k] = Y[k, 0]
        for c in range(rho):
            Z[k, c] = Y[k, 1 + c]
    return True, Z, up


@njit(cache=True)
def _fast_minmax(G, tau, d, t_d, ks0, sg0, cond_max, max_iter):
    """QR null space + dual simplex: (code, t, S, bk, bs, pivots, warm), t = t_d + u / d,
    S = max_k |d_k (t_k - t_d,k)| (as :func:`saturation`). code is _FAST_FAIL also when the
    residual of G t = tau exceeds 1e-9 max(1, |tau|, |G| |t|) (the test of the KKT polish)."""
    n, m = G.shape
    ok, Z, up = _null_qr(G, tau, d, t_d, cond_max)
    if not ok:
        return _FAST_ILLCOND, up, np.inf, np.empty(0, dtype=np.int64), np.empty(0), 0, False
    code, u, bk, bs, pivots, warm = _cheb(Z, up, ks0, sg0, max_iter)
    t = t_d + u / d
    S = 0.0
    tmax = 0.0
    for k in range(m):
        S = max(S, abs(d[k] * (t[k] - t_d[k])))
        tmax = max(tmax, abs(t[k]))
    res = 0.0
    gmax = 0.0
    taumax = 0.0
    for i in range(n):
        acc = -tau[i]
        for k in range(m):
            acc += G[i, k] * t[k]
            gmax = max(gmax, abs(G[i, k]))
        res = max(res, abs(acc))
        taumax = max(taumax, abs(tau[i]))
    if code == _FAST_OK and not (res <= 1e-9 * max(1.0, taumax, gmax * tmax)):
        code = _FAST_FAIL
    return code, t, S, bk, bs, pivots, warm

# ----------------------------------------------------------------------------- real time

def quiet_highs(highspy):
    """A silent Highs object: its constructor prints a banner on the C-level stdout."""
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.silent()
    return h


class MinMaxAllocator:
    """Real-time min-max allocation: ``alloc(G, tau) -> Allocation`` (eta_inf tensions).

    Bounds are fixed at construction; G (n x m) and tau change every call. Per call:

    * rho = 1 (m = n + 1, full rank): exact 1-D convex piecewise-linear minimum
      (:func:`minmax_1d`), O(m log m).
    * m <= n: :func:`allocate` (at most one solution).
    * otherwise the Chebyshev LP in the null space (compiled, see ``_cheb``): in scaled deviations
      u = D (t - t_d), t = t_d + D^-1 (u_p + Z eta) with Z an orthonormal basis of null(G D^-1)
      from a Householder QR of (G D^-1)^T, and eta minimising max_k |u_p,k + z_k . eta| by the
      dual simplex (exchange method) on rho + 1 active rows (k, sigma_k):
      1. basis reuse: the previous optimal active set, if it is dual feasible for the new (G, tau),
         is the starting basis (optimal without pivots along smooth trajectories);
      2. otherwise a dual-feasible basis on the largest least-squares deviations |u_p,k|.
      The result is returned only with an LP optimality certificate on a fresh basis inverse:
      multipliers y >= 0 and max_k |u_k| <= s. If cond_1(R) is too large for rank(G) = n to be
      certain, rank and existence are decided by the SVD as in :func:`allocate` and the same dual
      simplex runs on Z = D G_perp.
    * fallback (iteration cap, singular basis, failed certificate): a persistent HiGHS object,
      warm-started from the previous basis, with only the n rows G t = tau replaced; its active set
      is then polished by a KKT solve  [G 0; E -1] [t; s] = [tau; E t_d],  E_k = sigma_k D_k e_k^T.

    The active set is stored as tendon indices and signs, so it does not depend on the (non-unique)
    basis of null(G). eta is not computed (None) except for rho = 1.

    ``stats`` counts the paths: "1d", "rank0", "reuse" (warm basis optimal, no pivot), "fast"
    (dual simplex with pivots), "svd" (ill-conditioned or rank-deficient G, decided by SVD),
    "highs" (HiGHS solves), "fallback" (dual simplex gave up, HiGHS used), "pivots" (total).
    """

    def __init__(self, t_min, t_max, delta: float = 1.0, warm_start: bool = True):
        t_min, t_max = _bounds(t_min, t_max)
        self.t_min, self.t_max = t_min, t_max
        self.m = t_min.size
        self.d, self.t_d = _d_td(t_min, t_max)
        self.delta = float(delta)
        self.warm_start = bool(warm_start)
        self._active: tuple[np.ndarray, np.ndarray] | None = None   # (k indices, signs)
        self._highs = None
        self._n = None
        self._basis = None
        self._d_ratio = float(self.d.max() / self.d.min())
        self.stats = {"1d": 0, "reuse": 0, "fast": 0, "svd": 0, "highs": 0, "fallback": 0,
                      "rank0": 0, "pivots": 0}

    # -- public
    def __call__(self, G, tau) -> Allocation:
        G = np.ascontiguousarray(G, dtype=float)
        tau = np.ascontiguousarray(tau, dtype=float)
        n, m = G.shape
        if m != self.m:
            raise ValueError(f"MinMaxAllocator: G has {m} columns, bounds are for {self.m} tendons")
        if tau.shape != (n,):
            raise ValueError(f"MinMaxAllocator: tau has shape {tau.shape}, G is {n} x {m}")
        if m - n == 1:
            U, sv, Vt = np.linalg.svd(G)
            r = _rank(sv, n, m, None)
            if r == n:
                self.stats["1d"] += 1
                return self._one_dim(U, sv, Vt, tau)
            return self._solve_svd(G, tau, U, sv, Vt)
        if m <= n:
            self.stats["rank0"] += 1
            return allocate(G, tau, self.t_min, self.t_max, "minmax", self.delta)
        # rank(G) = n is certain if cond_2(G) <= n cond_1(R) d_max/d_min stays 100x below the
        # SVD rank threshold 1 / (max(n, m) eps) of decompose()
        cond_max = 1.0 / (100.0 * m * _EPS * n * self._d_ratio)
        ks0, sg0 = self._active if self._active is not None else _NO_BASIS
        code, t, S, bk, bs, piv, warm = _fast_minmax(G, tau, self.d, self.t_d, ks0, sg0, cond_max,
                                                     20 * (m - n + 1) + 50)
        if code == _FAST_OK:
            self._active = (bk, bs)
            self.stats["pivots"] += piv
            self.stats["reuse" if warm and piv == 0 else "fast"] += 1
            return _result(t, S, None, self.delta)
        if code == _FAST_ILLCOND:
            return self._solve_svd(G, tau, *np.linalg.svd(G))
        return self._fallback(G, tau, piv)

    # -- the dual simplex gave up: HiGHS
    def _fallback(self, G, tau, piv) -> Allocation:
        self.stats["pivots"] += piv
        self.stats["fallback"] += 1
        self.stats["highs"] += 1
        self._active = None
        return self._solve_highs(G, tau)

    def _solve_svd(self, G, tau, U, sv, Vt) -> Allocation:
        """Rank and existence as in :func:`allocate`, then the dual simplex on Z = D G_perp."""
        self.stats["svd"] += 1
        n, m = G.shape
        r = _rank(sv, n, m, None)
        if not _exists_from_u(U, r, tau, None):
            self._active = None
            return _no_solution(m)
        t_p = Vt[:r].T @ ((U[:, :r].T @ tau) / sv[:r])
        if r == m:
            return _result(t_p, float(np.max(np.abs(self.d * (t_p - self.t_d)))), np.zeros(0),
                           self.delta)
        Z = np.ascontiguousarray(self.d[:, None] * Vt[r:].T)
        ks0, sg0 = self._active if self._active is not None else _NO_BASIS
        code, u, bk, bs, piv, warm = _cheb(Z, self.d * (t_p - self.t_d), ks0, sg0,
                                           20 * (m - r + 1) + 50)
        t = self.t_d + u / self.d
        if code == _FAST_OK:
            res = float(np.abs(G @ t - tau).max())
            if res <= 1e-9 * max(1.0, float(np.abs(tau).max()), float(np.abs(G).max() * np.abs(t).max())):
                self._active = (bk, bs)
                self.stats["pivots"] += piv
                return _result(t, float(np.max(np.abs(self.d * (t - self.t_d)))), None, self.delta)
        return self._fallback(G, tau, piv)

    # -- rho = 1
    def _one_dim(self, U, sv, Vt, tau) -> Allocation:
        n = sv.size
        t_p = Vt[:n].T @ ((U.T @ tau) / sv)
        g_perp = Vt[n]
        x, _ = minmax_1d(self.d * g_perp, self.d * (t_p - self.t_d))
        t = t_p + g_perp * x
        return _result(t, float(np.max(np.abs(self.d * (t - self.t_d)))), np.array([x]), self.delta)

    # -- basis reuse / polishing
    def _kkt(self, G, tau, ks, sg, tol: float = 1e-10) -> Allocation | None:
        n, m = G.shape
        p = ks.size
        if n + p != m + 1:
            return None
        K = np.zeros((m + 1, m + 1))
        K[:n, :m] = G
        dk = sg * self.d[ks]
        K[n + np.arange(p), ks] = dk
        K[n:, m] = -1.0
        rhs = np.empty(m + 1)
        rhs[:n] = tau
        rhs[n:] = dk * self.t_d[ks]
        c = np.zeros(m + 1)
        c[m] = -1.0
        lu, piv, info = _getrf(K)                    # one LU for K and K^T (LAPACK, no checks)
        if info != 0:
            return None
        rcond, _ = _gecon(lu, np.abs(K).sum(axis=0).max())
        if rcond < KKT_RCOND:                        # (near-)singular: G rank-deficient or bad guess
            return None
        z, info1 = _getrs(lu, piv, rhs)
        w, info2 = _getrs(lu, piv, c, trans=1)
        t, s = z[:m], z[m]
        y = w[n:]
        dev = np.abs(self.d * (t - self.t_d))
        S = float(dev.max())
        if not (np.isfinite(S) and np.isfinite(s) and np.isfinite(w).all()):
            return None
        if s < -tol or S > s + tol * max(1.0, abs(s)) or y.min() < -tol:
            return None
        res = float(np.abs(G @ t - tau).max())
        if res > 1e-9 * max(1.0, float(np.abs(tau).max()), float(np.abs(G).max() * np.abs(t).max())):
            return None
        return _result(t, S, None, self.delta)

    # -- HiGHS, persistent and warm-started
    def _setup_highs(self, n: int) -> None:
        import highspy

        m, inf = self.m, highspy.kHighsInf
        h = quiet_highs(highspy)
        h.setOptionValue("presolve", "off")
        d, td = self.d, self.t_d
        lp = highspy.HighsLp()
        lp.num_col_ = m + 1
        lp.num_row_ = 2 * m
        lp.col_cost_ = np.r_[np.zeros(m), 1.0]
        lp.col_lower_ = np.r_[np.full(m, -inf), 0.0]
        lp.col_upper_ = np.full(m + 1, inf)
        # rows 0..m-1:  d_k t_k - s <= d_k td_k;  rows m..2m-1:  d_k t_k + s >= d_k td_k
        lp.row_lower_ = np.r_[np.full(m, -inf), d * td]
        lp.row_upper_ = np.r_[d * td, np.full(m, inf)]
        start = np.r_[np.arange(0, 2 * m + 1, 2), 4 * m].astype(np.int32)
        index = np.r_[np.c_[np.arange(m), np.arange(m) + m].ravel(), np.arange(2 * m)].astype(np.int32)
        value = np.r_[np.repeat(d, 2), -np.ones(m), np.ones(m)]
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = start
        lp.a_matrix_.index_ = index
        lp.a_matrix_.value_ = value
        h.passModel(lp)
        # placeholder equality rows G t = tau, replaced on every call
        self._row_start = (np.arange(n) * m).astype(np.int32)
        self._row_index = np.tile(np.arange(m, dtype=np.int32), n)
        h.addRows(n, np.zeros(n), np.zeros(n), n * m, self._row_start, self._row_index,
                  np.ones(n * m))
        self._eq_rows = np.arange(2 * m, 2 * m + n, dtype=np.int32)
        self._highs, self._n, self._basis = h, n, None
        self._hs = highspy

    def _solve_highs(self, G, tau) -> Allocation:
        n, m = G.shape
        if self._highs is None or self._n != n:
            self._setup_highs(n)
        h, hs = self._highs, self._hs
        h.deleteRows(n, self._eq_rows)
        h.addRows(n, tau, tau, n * m, self._row_start, self._row_index, G.ravel())
        if self._basis is not None:
            h.setBasis(self._basis)
        h.run()
        st = h.getModelStatus()
        if st == hs.HighsModelStatus.kInfeasible:
            self._basis = None
            self._active = None
            return _no_solution(m)
        if st != hs.HighsModelStatus.kOptimal:
            # fall back to the reference LP (rare: numerical trouble in the warm start)
            self._basis = None
            self._active = None
            return allocate(G, tau, self.t_min, self.t_max, "minmax", self.delta)
        self._basis = h.getBasis() if self.warm_start else None
        sol = h.getSolution()
        ks = np.flatnonzero(np.abs(np.asarray(sol.row_dual[:2 * m])) > 1e-12)   # active rows
        if ks.size != m + 1 - n:   # degenerate vertex: take the nonbasic rows instead
            rs = self._basis.row_status if self._basis is not None else h.getBasis().row_status
            kb = hs.HighsBasisStatus.kBasic
            ks = np.array([k for k in range(2 * m) if rs[k] != kb], dtype=int)
        self._active = (ks % m, np.where(ks < m, 1.0, -1.0))
        out = self._kkt(G, tau, *self._active)
        if out is not None:
            return out
        self._active = None
        t = np.asarray(sol.col_value[:m])
        return _result(t, float(np.max(np.abs(self.d * (t - self.t_d)))), None, self.delta)


# ----------------------------------------------------------------------------- Sec. 4 bounds

def pulley_bound(tau, r: float, f_y: float) -> float:
    """Leverage bound for pulley robots (Sec. 4): S_1 <= (||tau||_inf / r) (2 / f_y)."""
    return float(np.max(np.abs(np.atleast_1d(tau)))) / r * 2.0 / f_y


def leverage_k(G, t_min, t_max, a: float, tol: float | None = None) -> tuple[float, float]:
    """The constants of the tensegrity bound S_2 <= (k_1 + k_2 ||tau||_inf / a) 2 / f_y (Sec. 4).

    From the triangle inequality at eta = eta_2 (S(eta_inf) <= S(eta_2)):
      k_1 = ||t_d - G_perp G_perp^T t_d||_inf = ||G_pinv G t_d||_inf    (force units)
      k_2 = a ||G_pinv||_inf                                            (induced inf-norm)
    Uniform bounds are assumed for the 2/f_y factor (f_y - t_min = f_y).
    """
    G_pinv, _, _ = decompose(G, tol)
    _, t_d = _d_td(t_min, t_max)
    G = np.atleast_2d(np.asarray(G, dtype=float))
    k_1 = float(np.max(np.abs(G_pinv @ (G @ t_d))))
    k_2 = a * float(np.max(np.sum(np.abs(G_pinv), axis=1)))
    return k_1, k_2


def tensegrity_bound(G, tau, t_min, t_max, tol: float | None = None) -> float:
    """The Sec. 4 bound on S(eta_inf), generalised to non-uniform bounds (D scaling):

        S(eta_inf) <= S(eta_2) <= ||D G_pinv G t_d||_inf + ||D G_pinv||_inf ||tau||_inf

    which for uniform bounds is (k_1 + k_2 ||tau||_inf / a) 2 / f_y with k_1, k_2 of leverage_k.
    """
    G_pinv, _, _ = decompose(G, tol)
    d, t_d = _d_td(t_min, t_max)
    G = np.atleast_2d(np.asarray(G, dtype=float))
    DGp = d[:, None] * G_pinv
    return float(np.max(np.abs(DGp @ (G @ t_d)))
                 + np.max(np.sum(np.abs(DGp), axis=1)) * np.max(np.abs(np.atleast_1d(tau))))
