"""Tendon allocation, the paper's formulas: admissible tensions for tau = G t (Sec. 2-4).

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
  * existence: ||G_L tau||_2 <= EXIST_RTOL * ||tau||_2 + EXIST_ATOL   with EXIST_RTOL = 1e-9 and
    EXIST_ATOL = 1e-9 N m (where G drops rank, G = 0 say, the part of tau outside its range that
    a solver leaves, 1e-14 (reachability) .. 2e-12 N m (IPOPT), is no force to produce; the
    certificate bounds the residual |G t - tau| itself, by 1e-6 max(1, |tau|)).
  * admissibility: S <= delta + FEAS_TOL with FEAS_TOL = 1e-9 (the closed set; the paper's
    Definition 1 is the open set, S < 1).

Sign convention (see tot.model.build): G = -dL/dq, t >= 0 pulls.

For eta_2 with non-uniform bounds note that G_perp^T t_d minimises the unscaled distance
||t - t_d||_2 (the paper's formula); eta_inf minimises the scaled distance S.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .box import TensionBox, check_bounds

EXIST_RTOL = 1e-9
EXIST_ATOL = 1e-9  # N m
FEAS_TOL = 1e-9

__all__ = [
    "EXIST_RTOL", "FEAS_TOL", "AllocationStatus", "Allocation", "decompose", "rank", "rho", "exists",
    "eta_2", "eta_inf", "tensions", "allocate", "least_squares_batch",
    "pulley_bound", "leverage_k", "tensegrity_bound",
]


class AllocationStatus(enum.Enum):
    """Outcome of an allocation."""

    ADMISSIBLE = "admissible"      # S <= delta: t in A (with margin delta)
    SATURATED = "saturated"        # G t = tau solvable, but every solution has S > delta
    NO_SOLUTION = "no_solution"    # G t = tau has no solution (G_L tau != 0)


@dataclass(frozen=True)
class Allocation:
    """Tensions for one (G, tau).

    t: (m,) tensions (NaN if no solution); S: saturation ||D (t - t_d)||_inf (inf if no
    solution); eta: free parameters in the G_perp basis (None where not computed);
    feasible: S <= delta; status: a :class:`AllocationStatus`; message: one line for humans.
    """

    t: np.ndarray
    S: float
    eta: np.ndarray | None
    feasible: bool
    status: AllocationStatus
    message: str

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


def rank(G=None, tol: float | None = None, *, sv=None, shape=None, rtol: float | None = None) -> int:
    """Numerical rank of G (n x m), the one rank test of tot: singular values sigma_i > tol count,
    tol = rtol * sigma_1 with rtol = max(n, m) * eps unless given (the numpy.linalg.matrix_rank
    convention; an absolute ``tol`` overrides). Pass ``sv`` (singular values, descending) and
    ``shape`` = (n, m) to reuse an SVD."""
    if sv is None:
        G = np.atleast_2d(np.asarray(G, dtype=float))
        shape = G.shape
        sv = np.linalg.svd(G, compute_uv=False) if G.size else np.zeros(0)
    if sv.size == 0:
        return 0
    if tol is None:
        tol = (max(shape) * np.finfo(float).eps if rtol is None else rtol) * sv[0]
    return int(np.sum(sv > tol))


def _rank(sv, n, m, tol) -> int:
    return rank(tol=tol, sv=sv, shape=(n, m))


def rho(G, tol: float | None = None) -> int:
    """Null-space dimension rho(G) = m - rank(G) (Sec. 3)."""
    return decompose(G, tol)[1].shape[1]


def exists(G, tau, tol: float | None = None, rank_tol: float | None = None) -> bool:
    """Is G t = tau solvable?  ||G_L tau||_2 <= tol * ||tau||_2 + EXIST_ATOL with G_L = U[:, rank:]^T.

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
    return bool(res <= tol * np.linalg.norm(tau) + EXIST_ATOL)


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
    box = TensionBox(t_min, t_max)
    d, t_d = box.d, box.t_d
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
    from scipy.optimize import linprog

    res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:  # cannot happen for a bounded, always-feasible LP; say so if it does
        raise RuntimeError(f"eta_inf: HiGHS returned status {res.status}: {res.message}")
    return res.x[:rho_]


def tensions(G_pinv, G_perp, tau, eta) -> np.ndarray:
    """t(eta) = G_pinv tau + G_perp eta (eq. 2)."""
    return np.asarray(G_pinv) @ np.atleast_1d(np.asarray(tau, dtype=float)) + np.asarray(G_perp) @ np.asarray(eta)


# ----------------------------------------------------------------------------- allocate

_MSG = {
    AllocationStatus.ADMISSIBLE: "admissible tensions",
    AllocationStatus.SATURATED: "G t = tau is solvable but no admissible tensions exist (S > delta)",
    AllocationStatus.NO_SOLUTION: "G t = tau has no solution (tau not in range(G))",
}


def _result(t, S, eta, delta) -> Allocation:
    status = AllocationStatus.ADMISSIBLE if S <= delta + FEAS_TOL else AllocationStatus.SATURATED
    return Allocation(t, S, eta, status is AllocationStatus.ADMISSIBLE, status, _MSG[status])


def _no_solution(m) -> Allocation:
    return Allocation(np.full(m, np.nan), float("inf"), None, False, AllocationStatus.NO_SOLUTION,
                      _MSG[AllocationStatus.NO_SOLUTION])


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
    t_min, t_max = check_bounds(t_min, t_max)
    if t_min.size != m:
        raise ValueError(f"allocate: {t_min.size} tension bounds for {m} tendons")
    U, sv, Vt = np.linalg.svd(G)
    r = _rank(sv, n, m, tol)
    if not _exists_from_u(U, r, tau, None):
        return _no_solution(m)
    G_pinv = (Vt[:r].T / sv[:r]) @ U[:, :r].T
    G_perp = Vt[r:].T
    t_d = TensionBox(t_min, t_max).t_d
    if mode == "least_squares":
        eta = eta_2(G_perp, t_d)
    else:
        eta = eta_inf(G_pinv, G_perp, tau, t_min, t_max)
    t = tensions(G_pinv, G_perp, tau, eta)
    return _result(t, TensionBox(t_min, t_max).saturation(t), eta, delta)


def least_squares_batch(G, tau, t_min, t_max, tol: float | None = None) -> np.ndarray:
    """Vectorised least-squares allocation over a grid: G (N, n, m), tau (N, n) -> t (N, m).

    t = G_pinv tau + G_perp G_perp^T t_d = t_d + G_pinv (tau - G t_d): a compiled Householder QR
    of G^T per point where rank(G) = n is certain, a batched SVD elsewhere (the same rank rule).
    Rows where G t = tau has no solution (same test as :func:`exists`) are NaN.
    """
    G = np.asarray(G, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if G.ndim != 3 or tau.shape != G.shape[:2]:
        raise ValueError(f"least_squares_batch: need G (N, n, m) and tau (N, n), got {G.shape}, {tau.shape}")
    N, n, m = G.shape
    t_d = TensionBox(t_min, t_max).t_d
    if tol is None and 0 < n <= m and N:
        # compiled QR of G^T where rank n is certain (cond_2(G) <= n cond_1(R) far below the SVD
        # threshold 1 / (max(n, m) eps)); the SVD below only for the other points
        from ._least_squares import _least_squares_batch

        cond_max = 1.0 / (100.0 * max(n, m) * np.finfo(float).eps * n)
        t, ok = _least_squares_batch(np.ascontiguousarray(G), np.ascontiguousarray(tau), t_d, cond_max)
        if not np.all(ok):
            t[~ok] = _least_squares_svd(G[~ok], tau[~ok], t_d, tol)
        return t
    return _least_squares_svd(G, tau, t_d, tol)


def _least_squares_svd(G, tau, t_d, tol):
    N, n, m = G.shape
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
    ok = res <= EXIST_RTOL * np.linalg.norm(tau, axis=1) + EXIST_ATOL
    t[~ok] = np.nan
    return t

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
    t_d = TensionBox(t_min, t_max).t_d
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
    box = TensionBox(t_min, t_max)
    d, t_d = box.d, box.t_d
    G = np.atleast_2d(np.asarray(G, dtype=float))
    DGp = d[:, None] * G_pinv
    return float(np.max(np.abs(DGp @ (G @ t_d)))
                 + np.max(np.sum(np.abs(DGp), axis=1)) * np.max(np.abs(np.atleast_1d(tau))))
