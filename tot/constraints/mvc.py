"""The phase plane at fixed s: acceleration bounds f(s, b) <= a <= g(s, b) from the rows, and the
maximum-velocity curve b_MVC(s) (Sec. 5, eq. after Theorem 1; exact, vectorized over s).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import InfeasibleError
from .rows import Canonical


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
    never closes). Then Newton from the right: b <- root of the active (upper, lower) pair
    (compiled, point by point: :func:`_mvc_points`)."""
    A, B, C = (np.ascontiguousarray(x, dtype=float) for x in (A, B, C))
    K = A.shape[0]
    cap = np.ascontiguousarray(np.broadcast_to(np.asarray(cap, dtype=float), (K,)))
    return _mvc_points(A.reshape(K, -1), B.reshape(K, -1), C.reshape(K, -1), cap)


@njit(cache=True)
def _first_min(x, keep, tie):
    """Index of the smallest x[i] among keep[i] (NaN counts as smallest, first wins; ties of x:
    the smallest tie[i] if tie is given, first wins), -1 if none."""
    best = -1
    for i in range(x.shape[0]):
        if not keep[i]:
            continue
        if best < 0:
            best = i
            continue
        xi, xb = x[i], x[best]
        if np.isnan(xb):
            continue
        if np.isnan(xi) or xi < xb or (tie is not None and xi == xb and tie[i] < tie[best]):
            best = i
    return best


@njit(cache=True)
def _mvc_points(A, B, C, cap):
    K, r = A.shape
    out = np.empty(K)
    P = np.empty(r)
    Q = np.empty(r)
    up = np.empty(r, dtype=np.bool_)
    dn = np.empty(r, dtype=np.bool_)
    neg = np.empty(r)
    lu = np.empty(r)
    nll = np.empty(r)
    for k in range(K):
        hi, lo = cap[k], 0.0
        zhi, zlo = np.inf, -np.inf
        dead = False
        has_up, has_dn = False, False
        for i in range(r):
            a = A[k, i]
            up[i], dn[i] = a > 0, a < 0
            if up[i] or dn[i]:
                P[i], Q[i] = -B[k, i] / a, -C[k, i] / a
                has_up |= up[i]
                has_dn |= dn[i]
            else:
                P[i], Q[i] = 0.0, 0.0
                zb = -C[k, i] / B[k, i] if B[k, i] != 0 else np.nan
                if B[k, i] > 0:
                    zhi = min(zhi, zb)
                elif B[k, i] < 0:
                    zlo = max(zlo, zb)
                elif C[k, i] > 0:
                    dead = True
        hi = min(hi, zhi)
        lo = max(lo, zlo)
        b = hi
        if has_up and has_dn and not np.isfinite(b):
            # upper line with the smallest slope (ties: smallest offset), lower with the largest
            for i in range(r):
                neg[i] = -P[i]
                nll[i] = -Q[i]
            iu = _first_min(P, up, Q)
            il = _first_min(neg, dn, nll)
            slope = P[iu] - P[il]
            num = Q[il] - Q[iu]
            if slope != 0:
                root = num / slope
            else:  # IEEE x / (+-0), as numpy (numba would raise)
                root = (np.inf if num > 0 else (-np.inf if num < 0 else np.nan)) * np.copysign(1.0, slope)
            if slope > 0 or (slope == 0 and Q[iu] >= Q[il]):
                b = np.inf
            else:
                b = root
        if has_up and has_dn and np.isfinite(b):
            for _ in range(r + 8):
                for i in range(r):
                    val = P[i] * b + Q[i]
                    lu[i] = val
                    nll[i] = -val
                iu = _first_min(lu, up, None)
                il = _first_min(nll, dn, None)
                gv, fv = lu[iu], lu[il]
                if gv - fv >= -1e-12 * (abs(gv) + abs(fv) + 1e-300):
                    break
                slope = P[iu] - P[il]
                if slope >= 0:  # h < 0 and not decreasing to the right: no root left of b
                    b = -1.0
                    break
                root = (Q[il] - Q[iu]) / slope
                if not (root < b):  # a Newton step must move left; if rounding stalls, accept
                    break
                b = root
        out[k] = -1.0 if (dead or b < lo or b < 0) else b
    return out
