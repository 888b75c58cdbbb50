"""Real-time min-max allocation (eta_inf, Sec. 4): exact for a null space of dimension 1
(:func:`minmax_1d`), a compiled dual simplex otherwise (tot.allocation._simplex), HiGHS as the
fallback (tot.allocation.highs).
"""
from __future__ import annotations

from bisect import bisect_left, bisect_right

import numpy as np
from scipy.linalg.lapack import dgecon as _gecon, dgetrf as _getrf, dgetrs as _getrs

from ._simplex import _EPS, _FAST_ILLCOND, _FAST_OK, _NO_BASIS, _cheb, _fast_minmax
from .box import TensionBox
from .formulas import Allocation, _exists_from_u, _no_solution, _rank, _result, allocate
from .highs import HighsMinMax

KKT_RCOND = 1e-10   # basis reuse is refused when the KKT matrix has 1-norm rcond below this
_SLOPE_RTOL = 1e-13   # minmax_1d: slopes this close (relative) are merged as parallel

__all__ = ["MinMaxAllocator", "minmax_1d", "KKT_RCOND"]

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


def _unshrunk(box: TensionBox) -> TensionBox:
    """TensionBox(box.t_min, box.t_max) without validating the bounds again."""
    if box.delta == 1.0:
        return box
    out = object.__new__(TensionBox)
    for name, value in (("t_min", box.t_min), ("t_max", box.t_max), ("delta", 1.0)):
        object.__setattr__(out, name, value)
    return out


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

    def __init__(self, t_min, t_max, delta: float = 1.0, warm_start: bool = True, box: TensionBox | None = None,
                 rank_tol: float | None = None):
        # box: a TensionBox with these bounds (validated already: its t_min, t_max are taken as they are)
        # rank_tol: singular values of G at or below it are 0 (an absolute threshold: a path where G
        # drops rank, tot.rank.rank_scale); None: the relative test of decompose()
        self.rank_tol = rank_tol
        self.box = TensionBox(t_min, t_max) if box is None else _unshrunk(box)
        self.t_min, self.t_max = self.box.t_min, self.box.t_max
        self.m = self.box.m
        self.d, self.t_d = self.box.d, self.box.t_d
        self.delta = float(delta)
        self.warm_start = bool(warm_start)
        self._active: tuple[np.ndarray, np.ndarray] | None = None   # (k indices, signs)
        self._highs: HighsMinMax | None = None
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
        if self.rank_tol is not None:
            U, sv, Vt = np.linalg.svd(G)
            if sv.size and sv[-1] <= self.rank_tol:  # rank-deficient: the reduced range (Sec. 3)
                return self._solve_svd(G, tau, U, sv, Vt)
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

    def batch(self, G, tau) -> np.ndarray:
        """Tensions (K, m) for every row of G (K, n, m), tau (K, n), in order, as K calls would
        give them. rho = 1: one compiled loop (QR null space, exact 1-D minimum) over all points
        where rank n is certain (the others go through the call); otherwise one call per point."""
        G = np.asarray(G, dtype=float)
        tau = np.asarray(tau, dtype=float)
        K, n, m = G.shape
        if K == 0:
            return np.zeros((0, m))
        if m - n != 1 or m != self.m:
            return np.array([self(Gk, tk).t for Gk, tk in zip(G, tau)])
        from ._simplex import _minmax_rho1_batch

        # rank n is certain if cond_2(G) <= n cond_1(R) d_max/d_min stays 100x below the SVD
        # rank threshold (as in __call__); the other points go through the call
        cond_max = 1.0 / (100.0 * m * _EPS * n * self._d_ratio)
        t, ok = _minmax_rho1_batch(np.ascontiguousarray(G), np.ascontiguousarray(tau), self.d, self.t_d, cond_max)
        self.stats["1d"] += int(np.sum(ok))
        if self.rank_tol is not None:
            ok &= np.linalg.svd(G, compute_uv=False)[:, -1] > self.rank_tol
        for k in np.flatnonzero(~ok):
            t[k] = self(G[k], tau[k]).t
        return t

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
        r = _rank(sv, n, m, self.rank_tol)
        if not _exists_from_u(U, r, tau, None):
            self._active = None
            return _no_solution(m)
        t_p = Vt[:r].T @ ((U[:, :r].T @ tau) / sv[:r])
        if r == m:
            return _result(t_p, self.box.saturation(t_p), np.zeros(0),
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
                return _result(t, self.box.saturation(t), None, self.delta)
        return self._fallback(G, tau, piv)

    # -- rho = 1
    def _one_dim(self, U, sv, Vt, tau) -> Allocation:
        n = sv.size
        t_p = Vt[:n].T @ ((U.T @ tau) / sv)
        g_perp = Vt[n]
        x, _ = minmax_1d(self.d * g_perp, self.d * (t_p - self.t_d))
        t = t_p + g_perp * x
        return _result(t, self.box.saturation(t), np.array([x]), self.delta)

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
        S = self.box.saturation(t)
        if not (np.isfinite(S) and np.isfinite(s) and np.isfinite(w).all()):
            return None
        if s < -tol or S > s + tol * max(1.0, abs(s)) or y.min() < -tol:
            return None
        res = float(np.abs(G @ t - tau).max())
        if res > 1e-9 * max(1.0, float(np.abs(tau).max()), float(np.abs(G).max() * np.abs(t).max())):
            return None
        return _result(t, S, None, self.delta)

    # -- HiGHS, persistent and warm-started, its active set polished by the KKT solve
    def _solve_highs(self, G, tau) -> Allocation:
        if self._highs is None:
            self._highs = HighsMinMax(self.d, self.t_d, self.warm_start)
        status, t, active = self._highs.solve(G, tau)
        self._active = active
        if status == "infeasible":
            return _no_solution(G.shape[1])
        if status != "optimal":   # numerical trouble in the warm start: the reference LP
            return allocate(G, tau, self.t_min, self.t_max, "minmax", self.delta)
        out = self._kkt(G, tau, *active)
        if out is not None:
            return out
        self._active = None
        return _result(t, self.box.saturation(t), None, self.delta)
