"""Path-acceleration constraints in canonical form (Sec. 5, notes/algorithms.md).

At each s every second-order constraint is affine in (a, b) = (sddot, sdot^2):

    A_i(s) a + B_i(s) b + C_i(s) <= 0,      0 <= b <= b_max(s)

Tendon rows, by allocation mode (tension box [lo, hi] already shrunk by the margin delta):
  least_squares  t = G_pinv tau + G_perp G_perp^T t_d (Corollary 2): 2m rows lo <= t <= hi.
  free / minmax  tau in the zonotope Z = G [lo, hi]: one row per facet, normal nu orthogonal to
                 n-1 columns of G, nu . tau <= nu . G t_c + sum_j |nu . G_j| r_j (up to 2 C(m, n-1)).
                 minmax is feasible exactly where free is (every t with G t = tau is
                 G_pinv tau + G_perp eta), so both modes share these rows.
Joint limits come from the row builders in tot.constraints.limits (LIMITS): |q' a + q'' b| <=
qddot_max, |m_s a + c_s b + g_s| <= tau_max, and b <= (qdot_max / |q'|)^2 into b_max.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..allocation.formulas import rank
from ..errors import InfeasibleError, TotError
from ..problem import PathCoeffs, Problem
from .facets import facet_count, facet_normals, support
from .limits import LIMITS

FACET_LIMIT = 20000
RANK_TOL = 1e-9  # G counts as rank-deficient on the path where sigma_min <= RANK_TOL sigma_max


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


def check_rank(c: PathCoeffs, who: str = "") -> None:
    """Raise InfeasibleError at the first s where G(q(s)) drops row rank."""
    check_rank_G(c.G, c.s, who)


def check_rank_G(G: np.ndarray, s: np.ndarray, who: str = "") -> None:
    """The same for G (N, n, m) given at the points s (N,)."""
    if G.shape[2] == 0:
        return
    N, n, m = G.shape
    if 0 < n <= m and N:  # compiled QR: rank n is certain where n cond_1(R) < 1 / RANK_TOL
        from ..allocation._simplex import _cond1_R

        unsure = ~(n * _cond1_R(np.ascontiguousarray(G)) < 0.01 / RANK_TOL)
        if not np.any(unsure):
            return
        G, s = G[unsure], np.asarray(s)[unsure]
    sv = np.linalg.svd(G, compute_uv=False)
    bad = sv[:, -1] <= RANK_TOL * np.maximum(sv[:, 0], 1e-300)  # rank(G, rtol=RANK_TOL) < n, vectorized
    if np.any(bad):
        k = int(np.argmax(bad))
        r = rank(sv=sv[k], shape=G.shape[1:], rtol=RANK_TOL)
        raise InfeasibleError(f"{who}G drops rank at s = {s[k]:.6g} (rank {r} "
                              f"< n = {G.shape[1]}): the tendons cannot produce every torque there", s=float(s[k]))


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


def zonotope_tau_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """tau = G t with lo <= t <= hi as facet rows nu . tau <= h(nu) = nu . G t_c + |nu . G| r.
    F (N, 2 C(m, n-1), n), h (N, 2 C(m, n-1)); rows of degenerate subsets are zero."""
    N, n, m = G.shape
    F = facet_count(m, n)
    if F > FACET_LIMIT:
        raise FacetLimitError(f"free allocation: the tension zonotope has up to {F} facets "
                              f"(2 C({m}, {n - 1})), more than the explicit limit {FACET_LIMIT}")
    nu = facet_normals(G)  # (N, F/2, n)
    nu = np.concatenate([nu, -nu], axis=1)
    return nu, support(nu, G, lo, hi)


def tension_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, mode: str):
    """Rows F tau <= h of the tension constraint for an allocation mode (free and minmax share
    the zonotope: minmax is feasible exactly where free is)."""
    return least_squares_tau_rows(G, lo, hi) if mode == "least_squares" else zonotope_tau_rows(G, lo, hi)


def _ab_rows(c: PathCoeffs, F: np.ndarray, h: np.ndarray):
    """F tau <= h with tau = m_s a + c_s b + g_s  ->  A a + B b + C <= 0."""
    X = F @ np.stack([c.m_s, c.c_s, c.g_s], axis=2)  # (N, r, 3)
    return X[:, :, 0], X[:, :, 1], X[:, :, 2] - h


CHUNK = 4096  # points per block of tendon rows (bounded memory: F is (points, 2m, n))


def least_squares_rows(c: PathCoeffs, lo: np.ndarray, hi: np.ndarray):
    """Corollary 2 rows in (a, b): t - hi <= 0 and lo - t <= 0 for every tendon."""
    m = len(lo)
    labels = tuple(f"tendon {j} upper" for j in range(m)) + tuple(f"tendon {j} lower" for j in range(m))
    N = len(c.s)
    if N <= CHUNK:
        return (*_ab_rows(c, *least_squares_tau_rows(c.G, lo, hi)), labels)
    A, B, C = (np.empty((N, 2 * m)) for _ in range(3))
    for i in range(0, N, CHUNK):
        part = c.take(slice(i, i + CHUNK))
        A[i:i + CHUNK], B[i:i + CHUNK], C[i:i + CHUNK] = _ab_rows(part, *least_squares_tau_rows(part.G, lo, hi))
    return A, B, C, labels


def zonotope_rows(c: PathCoeffs, lo: np.ndarray, hi: np.ndarray):
    """Free / minmax rows in (a, b): the zonotope facets, degenerate subsets dropped."""
    nu, h = zonotope_tau_rows(c.G, lo, hi)
    A, B, C = _ab_rows(c, nu, h)
    keep = np.any(np.abs(nu) > 0, axis=(0, 2))
    labels = tuple(f"facet {f}" for f in range(nu.shape[1]))
    return A[:, keep], B[:, keep], C[:, keep], tuple(l for l, k in zip(labels, keep) if k)


def canonical(problem: Problem, c: PathCoeffs, allocation: str | None = None,
              tendons: bool = True) -> Canonical:
    """All rows of the problem at the s values of ``c``: the tendon rows (``tendons=False``: left
    out), then every active limit of tot.constraints.limits.LIMITS, in that order."""
    mode = allocation or problem.allocation
    N, n = c.q.shape
    rows: list[tuple] = []
    if problem.has_tendons and tendons:
        check_rank(c)
        box = problem.box
        rows.append(least_squares_rows(c, box.lo, box.hi) if mode == "least_squares"
                    else zonotope_rows(c, box.lo, box.hi))
    b_max = np.full(N, np.inf)
    for limit in LIMITS:
        r = limit.rows(problem, c)
        if r is not None:
            rows.append(r)
        cap = limit.b_max(problem, c)
        if cap is not None:
            b_max = np.minimum(b_max, cap)
    if not rows and tendons:
        raise TotError(f"{problem.name}: no constraints (no tendons and no limits): the minimum time is zero")
    empty = np.zeros((N, 0))
    A = np.hstack([empty] + [r[0] for r in rows])
    B = np.hstack([empty] + [r[1] for r in rows])
    C = np.hstack([empty] + [r[2] for r in rows])
    labels = sum((r[3] for r in rows), ())
    return Canonical(c.s, A, B, C, b_max, labels)
