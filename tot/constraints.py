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


def check_rank(c: PathCoeffs, who: str = "") -> None:
    """Raise InfeasibleError at the first s where G(q(s)) drops row rank."""
    check_rank_G(c.G, c.s, who)


def check_rank_G(G: np.ndarray, s: np.ndarray, who: str = "") -> None:
    """The same for G (N, n, m) given at the points s (N,)."""
    if G.shape[2] == 0:
        return
    sv = np.linalg.svd(G, compute_uv=False)
    bad = sv[:, -1] <= RANK_TOL * np.maximum(sv[:, 0], 1e-300)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InfeasibleError(f"{who}G drops rank at s = {s[k]:.6g} (rank {int(np.sum(sv[k] > RANK_TOL * sv[k, 0]))} "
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
    f, g = bounds(A, B, C, b)
    bad = np.any((A == 0) & (B * b[:, None] + C > 0), axis=1)
    return np.where(bad, np.inf, f), np.where(bad, -np.inf, g)


def check_rest(can: Canonical) -> np.ndarray:
    """The MVC, after raising InfeasibleError at the first s where even rest (b = 0) is not admissible."""
    b = mvc(can)
    if np.any(b < 0):
        k = int(np.argmax(b < 0))
        raise InfeasibleError(f"the path cannot even be held at rest at s = {can.s[k]:.6g}: "
                              "no admissible tensions / limits there", s=float(can.s[k]))
    return b


def mvc(can: Canonical) -> np.ndarray:
    """Maximum-velocity curve b_MVC(s): the largest b with f(s, b) <= g(s, b) and b <= b_max,
    -1 where even b = 0 is infeasible (exact, vectorized over s: ``mvc_rows``)."""
    return mvc_rows(can.A, can.B, can.C, can.b_max)


def bounds(A: np.ndarray, B: np.ndarray, C: np.ndarray, b: np.ndarray):
    """(f, g) for rows (K, r) at b (K,). Rows with A = 0 do not bound a (they bound b)."""
    rhs = -(B * b[:, None] + C)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = rhs / A
    g = np.where(A > 0, ratio, np.inf).min(axis=1)
    f = np.where(A < 0, ratio, -np.inf).max(axis=1)
    return f, g


def mvc_rows(A: np.ndarray, B: np.ndarray, C: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """Largest b in [0, cap] with f(b) <= g(b) for each of K rows sets (K, r); -1 if none.

    Lines a = P b + Q with P = -B/A, Q = -C/A. Rows with A = 0 shrink [lo, cap]. Where the cap
    is infinite the start is the root of the pair active as b -> inf (or +inf if the interval
    never closes). Then Newton from the right: b <- root of the active (upper, lower) pair."""
    K, r = A.shape
    up, dn = A > 0, A < 0
    zr = ~(up | dn)
    with np.errstate(divide="ignore", invalid="ignore"):
        P = np.where(zr, 0.0, -B / A)
        Q = np.where(zr, 0.0, -C / A)
        zb = -C / B
    hi = np.asarray(cap, dtype=float).copy()
    lo = np.zeros(K)
    hi = np.minimum(hi, np.where(zr & (B > 0), zb, np.inf).min(axis=1, initial=np.inf))
    lo = np.maximum(lo, np.where(zr & (B < 0), zb, -np.inf).max(axis=1, initial=-np.inf))
    dead = np.any(zr & (B == 0) & (C > 0), axis=1)
    has_up, has_dn = up.any(axis=1), dn.any(axis=1)
    both = has_up & has_dn
    b = hi.copy()
    rows = np.arange(K)
    # asymptotic start where the cap is infinite
    inf = both & ~np.isfinite(b)
    if np.any(inf):
        # upper line with the smallest slope (ties: smallest offset), lower with the largest
        keyu = np.where(up, P, np.inf)
        iu = _argbest(keyu, np.where(up, Q, np.inf), min)
        keyl = np.where(dn, P, -np.inf)
        il = _argbest(keyl, np.where(dn, Q, -np.inf), max)
        Pu, Qu, Pl, Ql = P[rows, iu], Q[rows, iu], P[rows, il], Q[rows, il]
        slope = Pu - Pl
        with np.errstate(divide="ignore", invalid="ignore"):
            root = (Ql - Qu) / slope
        open_ = (slope > 0) | ((slope == 0) & (Qu >= Ql))
        b = np.where(inf & ~open_, root, b)
        b = np.where(inf & open_, np.inf, b)
    active = both & np.isfinite(b)
    for _ in range(r + 8):
        if not np.any(active):
            break
        bb = np.where(active, b, 0.0)
        lu = np.where(up, P * bb[:, None] + Q, np.inf)
        ll = np.where(dn, P * bb[:, None] + Q, -np.inf)
        iu, il = lu.argmin(axis=1), ll.argmax(axis=1)
        gv, fv = lu[rows, iu], ll[rows, il]
        ok = gv - fv >= -1e-12 * (np.abs(gv) + np.abs(fv) + 1e-300)
        slope = P[rows, iu] - P[rows, il]
        step = active & ~ok
        bad = step & (slope >= 0)  # h < 0 and not decreasing to the right: no root left of b
        with np.errstate(divide="ignore", invalid="ignore"):
            root = (Q[rows, il] - Q[rows, iu]) / slope
        # a Newton step must move left; if rounding makes it stall, accept the point
        stall = step & ~bad & ~(root < b)
        b = np.where(step & ~bad & ~stall, root, b)
        b = np.where(bad, -1.0, b)
        active = step & ~bad & ~stall
    out = np.where(dead | (b < lo) | (b < 0), -1.0, b)
    return out


def _argbest(key: np.ndarray, tie: np.ndarray, how) -> np.ndarray:
    """Row-wise argmin (how=min) or argmax of key, ties broken by tie in the same sense."""
    if how is min:
        best = key.min(axis=1, keepdims=True)
        return np.where(key == best, tie, np.inf).argmin(axis=1)
    best = key.max(axis=1, keepdims=True)
    return np.where(key == best, tie, -np.inf).argmax(axis=1)
