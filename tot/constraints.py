"""Path-acceleration constraints in canonical form (Sec. 5, notes/algorithms.md).

At each s every second-order constraint is affine in (a, b) = (sddot, sdot^2):

    A_i(s) a + B_i(s) b + C_i(s) <= 0,      0 <= b <= b_max(s)

Tendon rows, by allocation mode (tension box [lo, hi] already shrunk by the margin delta):
  least_squares  t = G_pinv tau + G_perp G_perp^T t_d (Corollary 2): 2m rows lo <= t <= hi.
  free / minmax  tau in the zonotope Z = G [lo, hi]: one row per facet, normal nu orthogonal to
                 n-1 columns of G, nu . tau <= nu . G t_c + sum_j |nu . G_j| r_j (up to 2 C(m, n-1)).
                 minmax is feasible exactly where free is (every t with G t = tau is
                 G_pinv tau + G_perp eta), so both modes share these rows.
Joint limits: |q' a + q'' b| <= qddot_max, |m_s a + c_s b + g_s| <= tau_max, and
b <= (qdot_max / |q'|)^2 into b_max.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from math import comb

import numpy as np

from .errors import InfeasibleError, TotError
from .problem import PathCoeffs, Problem

FACET_LIMIT = 20000
RANK_TOL = 1e-9  # relative singular-value tolerance for rank(G)


class FacetLimitError(TotError):
    """The zonotope of free allocation has too many facets for an explicit H-representation."""


@dataclass(frozen=True)
class Canonical:
    """Rows A a + B b + C <= 0 (each (N, r)) and b <= b_max (N,) on the s values ``s``."""

    s: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    b_max: np.ndarray
    labels: tuple[str, ...]  # what each row is, for error messages

    def take(self, idx: np.ndarray) -> "Canonical":
        return Canonical(self.s[idx], self.A[idx], self.B[idx], self.C[idx], self.b_max[idx], self.labels)


def segment_points(s: np.ndarray):
    """Start, midpoint and end of every segment: the 2N+1 distinct points (nodes and midpoints)
    and, for the 3N evaluation points (segment k: 3k, 3k+1, 3k+2), their index into them, the
    segment and the position w = 0, 1/2, 1 within it."""
    N = len(s) - 1
    fine = np.empty(2 * N + 1)
    fine[0::2], fine[1::2] = s, 0.5 * (s[:-1] + s[1:])
    seg = np.repeat(np.arange(N), 3)
    w = np.tile([0.0, 0.5, 1.0], N)
    return fine, (2 * seg + 2 * w).astype(int), seg, w


def facet_count(m: int, n: int) -> int:
    return 2 * comb(m, n - 1) if n >= 1 else 0


def check_rank(c: PathCoeffs, sv=None) -> None:
    """Raise InfeasibleError at the first s where G(q(s)) drops row rank (sv: singular values)."""
    if c.G.shape[2] == 0:
        return
    sv = np.linalg.svd(c.G, compute_uv=False) if sv is None else sv
    bad = sv[:, -1] <= RANK_TOL * np.maximum(sv[:, 0], 1e-300)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InfeasibleError(f"G drops rank at s = {c.s[k]:.6g} (rank {int(np.sum(sv[k] > RANK_TOL * sv[k, 0]))} "
                              f"< n = {c.G.shape[1]}): the tendons cannot produce every torque there", s=float(c.s[k]))


def least_squares_tau_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Corollary 2 as rows F tau <= h: t = P tau + t_0 with P = G_pinv, t_0 = G_perp G_perp^T t_d,
    lo <= t <= hi. F (N, 2m, n), h (N, 2m). G has full row rank here (check_rank), so
    G_pinv = G^T (G G^T)^-1."""
    t_d = 0.5 * (lo + hi)
    try:
        P = np.swapaxes(np.linalg.solve(G @ np.swapaxes(G, 1, 2), G), 1, 2)  # (N, m, n)
    except np.linalg.LinAlgError:  # rank-deficient somewhere (callers off the checked path)
        P = np.linalg.pinv(G)
    t0 = t_d - (P @ (G @ t_d)[:, :, None])[:, :, 0]  # (I - G_pinv G) t_d
    return np.concatenate([P, -P], axis=1), np.concatenate([hi - t0, t0 - lo], axis=1)


def _facet_normals(G: np.ndarray) -> np.ndarray:
    """Unit normals of the zonotope G [-1, 1]^m: for each (n-1)-subset of columns the
    generalized cross product (cofactors). Returns (N, F, n) with F = C(m, n-1); degenerate
    subsets give zero rows."""
    N, n, m = G.shape
    if n == 1:
        return np.ones((N, 1, 1))
    subsets = list(combinations(range(m), n - 1))
    out = np.empty((N, len(subsets), n))
    for f, S in enumerate(subsets):
        cols = G[:, :, S]  # (N, n, n-1)
        for i in range(n):
            minor = np.delete(cols, i, axis=1)
            out[:, f, i] = (-1) ** i * np.linalg.det(minor)
    norm = np.linalg.norm(out, axis=2, keepdims=True)
    scale = np.max(norm, axis=1, keepdims=True)
    ok = norm > 1e-12 * np.maximum(scale, 1e-300)
    return np.where(ok, out / np.where(ok, norm, 1.0), 0.0)


def zonotope_tau_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """tau = G t with lo <= t <= hi as facet rows nu . tau <= h(nu) = nu . G t_c + |nu . G| r.
    F (N, 2 C(m, n-1), n), h (N, 2 C(m, n-1)); rows of degenerate subsets are zero."""
    N, n, m = G.shape
    F = facet_count(m, n)
    if F > FACET_LIMIT:
        raise FacetLimitError(f"free allocation: the tension zonotope has up to {F} facets "
                              f"(2 C({m}, {n - 1})), more than the explicit limit {FACET_LIMIT}")
    nu = _facet_normals(G)  # (N, F/2, n)
    nu = np.concatenate([nu, -nu], axis=1)
    t_c, r = 0.5 * (lo + hi), 0.5 * (hi - lo)
    NG = np.einsum("kfn,knm->kfm", nu, G)
    return nu, NG @ t_c + np.abs(NG) @ r


def tension_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, mode: str):
    """Rows F tau <= h of the tension constraint for an allocation mode (free and minmax share
    the zonotope: minmax is feasible exactly where free is)."""
    return least_squares_tau_rows(G, lo, hi) if mode == "least_squares" else zonotope_tau_rows(G, lo, hi)


def _ab_rows(c: PathCoeffs, F: np.ndarray, h: np.ndarray):
    """F tau <= h with tau = m_s a + c_s b + g_s  ->  A a + B b + C <= 0."""
    X = F @ np.stack([c.m_s, c.c_s, c.g_s], axis=2)  # (N, r, 3)
    return X[:, :, 0], X[:, :, 1], X[:, :, 2] - h


def least_squares_rows(c: PathCoeffs, lo: np.ndarray, hi: np.ndarray):
    """Corollary 2 rows in (a, b): t - hi <= 0 and lo - t <= 0 for every tendon."""
    m = len(lo)
    labels = tuple(f"tendon {j} upper" for j in range(m)) + tuple(f"tendon {j} lower" for j in range(m))
    return (*_ab_rows(c, *least_squares_tau_rows(c.G, lo, hi)), labels)


def zonotope_rows(c: PathCoeffs, lo: np.ndarray, hi: np.ndarray):
    """Free / minmax rows in (a, b): the zonotope facets, degenerate subsets dropped."""
    nu, h = zonotope_tau_rows(c.G, lo, hi)
    A, B, C = _ab_rows(c, nu, h)
    keep = np.any(np.abs(nu) > 0, axis=(0, 2))
    labels = tuple(f"facet {f}" for f in range(nu.shape[1]))
    return A[:, keep], B[:, keep], C[:, keep], tuple(l for l, k in zip(labels, keep) if k)


def canonical(problem: Problem, c: PathCoeffs, allocation: str | None = None,
              tendons: bool = True) -> Canonical:
    """All rows of the problem at the s values of ``c`` (``tendons=False``: joint limits only)."""
    mode = allocation or problem.allocation
    N, n = c.q.shape
    rows: list[tuple] = []
    if problem.has_tendons and tendons:
        check_rank(c)
        lo, hi = problem.tension_box()
        rows.append(least_squares_rows(c, lo, hi) if mode == "least_squares" else zonotope_rows(c, lo, hi))
    if problem.qddot_max is not None:
        lim = problem.qddot_max
        rows.append((np.hstack([c.qs, -c.qs]), np.hstack([c.qss, -c.qss]),
                     -np.tile(lim, (N, 2)), tuple(f"qddot {i}{sg}" for sg in "+-" for i in range(n))))
    if problem.tau_max is not None:
        lim = problem.tau_max
        rows.append((np.hstack([c.m_s, -c.m_s]), np.hstack([c.c_s, -c.c_s]),
                     np.hstack([c.g_s - lim, -c.g_s - lim]), tuple(f"tau {i}{sg}" for sg in "+-" for i in range(n))))
    if not rows and tendons:
        raise TotError(f"{problem.name}: no constraints (no tendons and no limits): the minimum time is zero")
    empty = np.zeros((N, 0))
    A = np.hstack([empty] + [r[0] for r in rows])
    B = np.hstack([empty] + [r[1] for r in rows])
    C = np.hstack([empty] + [r[2] for r in rows])
    labels = sum((r[3] for r in rows), ())
    b_max = np.full(N, np.inf)
    if problem.qdot_max is not None:
        with np.errstate(divide="ignore"):
            b_max = np.min((problem.qdot_max / np.abs(c.qs)) ** 2, axis=1)
    return Canonical(c.s, A, B, C, b_max, labels)


def accel_bounds(can: Canonical, b: np.ndarray, k: slice | np.ndarray | None = None):
    """f(s, b) <= a <= g(s, b) from the rows (eq. after Theorem 1). Rows with A = 0 that are
    violated make the point infeasible (returned as f > g)."""
    A, B, C = (can.A, can.B, can.C) if k is None else (can.A[k], can.B[k], can.C[k])
    rhs = -(B * b[:, None] + C)  # A a <= rhs
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = rhs / A
    up = np.where(A > 0, ratio, np.inf).min(axis=1)
    dn = np.where(A < 0, ratio, -np.inf).max(axis=1)
    bad = np.any((A == 0) & (rhs < 0), axis=1)
    return np.where(bad, np.inf, dn), np.where(bad, -np.inf, up)


def mvc(can: Canonical) -> np.ndarray:
    """Maximum-velocity curve b_MVC(s): the largest b with f(s, b) <= g(s, b) (and b <= b_max).

    For each pair of rows with A_k > 0 > A_l the interval closes at
    b_kl = (A_k C_l - A_l C_k) / (A_l B_k - A_k B_l) when it shrinks as b grows; the MVC is the
    smallest such bound. Returns -1 where even b = 0 is infeasible."""
    A, B, C = can.A, can.B, can.C
    N = A.shape[0]
    # normalise rows by |A| where A != 0: a <= -(B b + C)/A (upper) or a >= ... (lower)
    with np.errstate(divide="ignore", invalid="ignore"):
        Bn = B / np.abs(A)
        Cn = C / np.abs(A)
    up = A > 0
    dn = A < 0
    zero = A == 0
    out = np.empty(N)
    for k in range(N):
        # upper bound on a: a <= -Bn b - Cn (rows up); lower bound a >= Bn b + Cn (rows dn)
        bu, cu = -Bn[k, up[k]], -Cn[k, up[k]]
        bl, cl = Bn[k, dn[k]], Cn[k, dn[k]]
        bmax = can.b_max[k]
        # rows with A = 0: B b + C <= 0
        bz, cz = B[k, zero[k]], C[k, zero[k]]
        lo_b = 0.0
        for bb, cc in zip(bz, cz):
            if bb > 0:
                bmax = min(bmax, -cc / bb)
            elif bb < 0:
                lo_b = max(lo_b, -cc / bb)
            elif cc > 0:
                bmax = -1.0
        if len(bu) and len(bl):
            # feasible iff for all pairs: bl b + cl <= bu b + cu  <=>  (bl - bu) b <= cu - cl
            d = bl[None, :] - bu[:, None]
            r = cu[:, None] - cl[None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                lim = r / d
            if np.any((d == 0) & (r < 0)):
                bmax = -1.0
            pos = d > 0
            if np.any(pos):
                bmax = min(bmax, float(np.min(lim[pos])))
            neg = d < 0
            if np.any(neg):
                lo_b = max(lo_b, float(np.max(lim[neg])))
        out[k] = bmax if bmax >= lo_b else -1.0
    return out
