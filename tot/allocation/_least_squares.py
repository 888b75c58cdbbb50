"""Least-squares tensions by Corollary 2 in one compiled batch (numba): t = t_d + G^+ (tau -
G t_d) by the Householder QR of G^T (tot.allocation._qr), for tot.allocation.least_squares_batch."""
from __future__ import annotations

import numpy as np
from numba import njit

from ._qr import _cond1, _householder


@njit(cache=True)
def _least_squares_batch(G, tau, t_d, cond_max):
    """Least-squares allocation t = t_d + G_pinv (tau - G t_d) at every point of G (K, n, m),
    tau (K, n), m >= n: Householder QR G^T = Q R, t = t_d + Q R^-T r with r = tau - G t_d.
    (t (K, m), ok (K,)); ok is False (t NaN) where cond_1(R) > cond_max or R is singular (rank n
    not certain): there the caller decides rank and existence by the SVD."""
    K, n, m = G.shape
    t = np.full((K, m), np.nan)
    ok = np.zeros(K, dtype=np.bool_)
    A = np.empty((m, n))
    beta = np.empty(n)
    r = np.empty(n)
    w = np.empty(n)
    y = np.empty(m)
    Rinv = np.empty((n, n))
    held = 0  # what A, beta, w hold: 0 nothing, 1 the factors of G[k - 1], 2 G[k - 1] was not factored (ok False)
    for k in range(K):
        # G[k] equal to G[k - 1] entry by entry (signed zeros too): the same factors, not computed
        # again (a node and a sample at it with another acceleration: the same q, the same G)
        same = held != 0
        if same:
            for i in range(n):
                for j in range(m):
                    g, g0 = G[k, i, j], G[k - 1, i, j]
                    if g != g0 or (g == 0.0 and np.copysign(1.0, g) != np.copysign(1.0, g0)):
                        same = False
                        break
                if not same:
                    break
        for i in range(n):
            acc = tau[k, i]
            for j in range(m):
                acc -= G[k, i, j] * t_d[j]
            r[i] = acc
        if same:
            if held == 2:
                continue
        else:
            if not _householder(G, k, A, beta, w) or not (_cond1(A, w, Rinv) <= cond_max):
                held = 2
                continue
            held = 1
        # z = R^-T r (forward substitution), y = Q [z; 0] (reflectors in reverse)
        for i in range(n):
            acc = r[i]
            for l in range(i):
                acc -= A[l, i] * y[l]
            y[i] = acc / w[i]
        for i in range(n, m):
            y[i] = 0.0
        for j in range(n - 1, -1, -1):
            dot = 0.0
            for i in range(j, m):
                dot += A[i, j] * y[i]
            f = beta[j] * dot
            for i in range(j, m):
                y[i] -= f * A[i, j]
        for j in range(m):
            t[k, j] = t_d[j] + y[j]
        ok[k] = True
    return t, ok
