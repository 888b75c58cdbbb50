"""The phase plane at fixed s: acceleration bounds f(s, b) <= a <= g(s, b) from the rows, and the
maximum-velocity curve b_MVC(s) (Sec. 5, eq. after Theorem 1; exact, vectorized over s).
"""
from __future__ import annotations

import numpy as np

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
    act = np.nonzero(both & np.isfinite(b))[0]  # the rows still iterating (only these are evaluated)
    for _ in range(r + 8):
        if not act.size:
            break
        Pa, Qa, ba, upa, dna = P[act], Q[act], b[act], up[act], dn[act]
        ra = np.arange(len(act))
        lu = np.where(upa, Pa * ba[:, None] + Qa, np.inf)
        ll = np.where(dna, Pa * ba[:, None] + Qa, -np.inf)
        iu, il = lu.argmin(axis=1), ll.argmax(axis=1)
        gv, fv = lu[ra, iu], ll[ra, il]
        ok = gv - fv >= -1e-12 * (np.abs(gv) + np.abs(fv) + 1e-300)
        slope = Pa[ra, iu] - Pa[ra, il]
        step = ~ok
        bad = step & (slope >= 0)  # h < 0 and not decreasing to the right: no root left of b
        with np.errstate(divide="ignore", invalid="ignore"):
            root = (Qa[ra, il] - Qa[ra, iu]) / slope
        # a Newton step must move left; if rounding makes it stall, accept the point
        stall = step & ~bad & ~(root < ba)
        move = step & ~bad & ~stall
        b[act[move]] = root[move]
        b[act[bad]] = -1.0
        act = act[move]
    out = np.where(dead | (b < lo) | (b < 0), -1.0, b)
    return out


def _argbest(key: np.ndarray, tie: np.ndarray, how) -> np.ndarray:
    """Row-wise argmin (how=min) or argmax of key, ties broken by tie in the same sense."""
    if how is min:
        best = key.min(axis=1, keepdims=True)
        return np.where(key == best, tie, np.inf).argmin(axis=1)
    best = key.max(axis=1, keepdims=True)
    return np.where(key == best, tie, -np.inf).argmax(axis=1)
