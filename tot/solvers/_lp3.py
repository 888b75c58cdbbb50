"""A compiled dual simplex for the tiny LPs of reachability's second-order scheme (numba):

    maximize c . v   over v in R^3   s.t.   g_i . v <= h_i (i < n),   lo <= v <= hi.

A basis is three constraints (rows of G or box bounds) with c = M^T lam, lam >= 0 (dual
feasible): its vertex v = M^-1 h_B bounds the optimum from above. The most violated constraint
enters, the ratio test keeps lam >= 0; when no constraint is violated v is optimal. No entering
candidate with a positive coefficient proves infeasibility (-g_r is in the cone of the basis).
Box bounds at +-BIG stand for unbounded variables (a vertex on them: unbounded in that
direction). A warm basis (a previous stage's) is used when it is dual feasible here.
"""
from __future__ import annotations

import numpy as np
from numba import njit

OPTIMAL, INFEASIBLE, NO_CONVERGENCE = 0, 1, 2
BIG = 1e15
MAX_ITER = 60  # after half of them: Bland's rule (smallest index), which cannot cycle


@njit(cache=True)
def _normal(G, h, lo, hi, n, i, out):
    """Normal and right-hand side of constraint i (rows of G; then v_j <= hi_j, -v_j <= -lo_j)."""
    if i < n:
        out[0], out[1], out[2] = G[i, 0], G[i, 1], G[i, 2]
        return h[i]
    j = (i - n) // 2
    out[0] = out[1] = out[2] = 0.0
    if (i - n) % 2 == 0:
        out[j] = 1.0
        return hi[j]
    out[j] = -1.0
    return -lo[j]


@njit(cache=True)
def _inv3(M, Minv) -> bool:
    """Minv = M^-1 by cofactors; False if M is (numerically) singular."""
    c00 = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
    c01 = M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]
    c02 = M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]
    det = M[0, 0] * c00 + M[0, 1] * c01 + M[0, 2] * c02
    scale = 1.0
    for r in range(3):
        nr = abs(M[r, 0]) + abs(M[r, 1]) + abs(M[r, 2])
        scale *= nr
    if not (abs(det) > 1e-13 * scale):
        return False
    d = 1.0 / det
    Minv[0, 0] = c00 * d
    Minv[1, 0] = c01 * d
    Minv[2, 0] = c02 * d
    Minv[0, 1] = (M[0, 2] * M[2, 1] - M[0, 1] * M[2, 2]) * d
    Minv[1, 1] = (M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]) * d
    Minv[2, 1] = (M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]) * d
    Minv[0, 2] = (M[0, 1] * M[1, 2] - M[0, 2] * M[1, 1]) * d
    Minv[1, 2] = (M[0, 2] * M[1, 0] - M[0, 0] * M[1, 2]) * d
    Minv[2, 2] = (M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]) * d
    return True


@njit(cache=True)
def lp3(G, h, n, c, lo, hi, basis, v, tol):
    """Solve the LP (see the module docstring) on rows G[:n], h[:n] (rows scaled to unit size).
    ``basis`` (3,) int64: in, a warm basis to try (entries < 0: none); out, the final basis.
    ``v`` (3,): out, the optimal vertex. A row counts as satisfied within
    tol * (1 + |h_i| + sum_j |g_ij v_j|). Returns OPTIMAL, INFEASIBLE or NO_CONVERGENCE."""
    M = np.empty((3, 3))
    Minv = np.empty((3, 3))
    rhs = np.empty(3)
    g = np.empty(3)
    lam = np.empty(3)
    d = np.empty(3)
    ok = basis[0] >= 0
    if ok:  # warm basis: usable if nonsingular and dual feasible for this c
        for r in range(3):
            rhs[r] = _normal(G, h, lo, hi, n, basis[r], g)
            M[r, 0], M[r, 1], M[r, 2] = g[0], g[1], g[2]
        ok = _inv3(M, Minv)
        if ok:
            for r in range(3):  # lam = M^-T c
                lam[r] = Minv[0, r] * c[0] + Minv[1, r] * c[1] + Minv[2, r] * c[2]
                if lam[r] < -1e-12:
                    ok = False
    if not ok:  # cold: the box vertex that maximizes c
        for j in range(3):
            basis[j] = n + 2 * j if c[j] >= 0 else n + 2 * j + 1
            rhs[j] = _normal(G, h, lo, hi, n, basis[j], g)
            M[j, 0], M[j, 1], M[j, 2] = g[0], g[1], g[2]
            lam[j] = abs(c[j])
        _inv3(M, Minv)
    ntot = n + 6
    viol = np.empty(ntot)
    for it in range(MAX_ITER):
        for j in range(3):
            v[j] = Minv[j, 0] * rhs[0] + Minv[j, 1] * rhs[1] + Minv[j, 2] * rhs[2]
        # entering: the most violated constraint (Bland: the first violated one)
        enter = -1
        worst = 0.0
        bland = it >= MAX_ITER // 2
        v0, v1, v2 = v[0], v[1], v[2]
        for i in range(n):
            p0 = G[i, 0] * v0
            p1 = G[i, 1] * v1
            p2 = G[i, 2] * v2
            r = p0 + p1 + p2 - h[i]
            viol[i] = r if r > tol * (1.0 + abs(h[i]) + abs(p0) + abs(p1) + abs(p2)) else -1.0
        for i in range(n, ntot):
            hi_ = _normal(G, h, lo, hi, n, i, g)
            p0, p1, p2 = g[0] * v0, g[1] * v1, g[2] * v2
            r = p0 + p1 + p2 - hi_
            viol[i] = r if r > tol * (1.0 + abs(hi_) + abs(p0) + abs(p1) + abs(p2)) else -1.0
        viol[basis[0]] = -1.0
        viol[basis[1]] = -1.0
        viol[basis[2]] = -1.0
        for i in range(ntot):
            if viol[i] > worst:
                enter = i
                worst = viol[i]
                if bland:
                    break
        if enter < 0:
            return OPTIMAL
        h_in = _normal(G, h, lo, hi, n, enter, g)
        # g = M^T d: d = M^-T g
        for r in range(3):
            d[r] = Minv[0, r] * g[0] + Minv[1, r] * g[1] + Minv[2, r] * g[2]
        leave = -1
        t_best = np.inf
        for r in range(3):
            if d[r] > 1e-12:
                t = lam[r] / d[r]
                if t < t_best - 1e-15 or (leave >= 0 and t <= t_best + 1e-15 and
                                          (basis[r] < basis[leave] if bland else d[r] > d[leave])):
                    t_best = t
                    leave = r
        if leave < 0:
            return INFEASIBLE
        for r in range(3):
            lam[r] -= t_best * d[r]
        lam[leave] = t_best
        basis[leave] = enter
        rhs[leave] = h_in
        M[leave, 0], M[leave, 1], M[leave, 2] = g[0], g[1], g[2]
        if not _inv3(M, Minv):
            return NO_CONVERGENCE
        for r in range(3):  # fresh multipliers (no drift): lam = M^-T c
            lam[r] = max(Minv[0, r] * c[0] + Minv[1, r] * c[1] + Minv[2, r] * c[2], 0.0)
    return NO_CONVERGENCE
