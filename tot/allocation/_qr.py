"""Householder QR kernels (numba) of the allocation: the null space of G D^-1 with the
least-squares deviation (:func:`_null_qr`, the min-max LP's coordinates), the QR of G^T one
point at a time with cond_1(R) (:func:`_householder`, :func:`_cond1`: least squares and the
rank test of tot.constraints.rows)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _reflector(A, j, m):
    """The Householder reflector of column j below the diagonal: (|A[j:, j]|, A[j, j], alpha)
    with alpha = -sign(A[j, j]) |A[j:, j]| (|.| = 0: a vanishing column)."""
    nrm = 0.0
    for i in range(j, m):
        nrm += A[i, j] * A[i, j]
    nrm = np.sqrt(nrm)
    a0 = A[j, j]
    return nrm, a0, -nrm if a0 >= 0.0 else nrm


@njit(cache=True)
def _null_qr(G, tau, d, t_d, cond_max):
    """Householder QR of (G D^-1)^T = Q R: (ok, Z, u_p) with Z = Q[:, n:] (orthonormal basis of
    null(G D^-1)) and u_p = Q[:, :n] R^-T (tau - G t_d) (the least-squares deviation).
    ok is False if cond_1(R) > cond_max (then the caller decides rank and existence by SVD)."""
    n, m = G.shape
    rho = m - n
    Z = np.empty((m, rho))
    up = np.empty(m)
    ok = _null_qr_into(G, tau, d, t_d, cond_max, np.empty((m, n)), np.empty(n), np.empty((m, n)), np.empty(n),
                       np.empty(max(n, rho + 1)), Z, up, np.empty((n, n)), np.empty((m, rho + 1)))
    return ok, Z, up


@njit(cache=True, inline="always")  # inlined: no call (and array refcounts) per point
def _null_qr_into(G, tau, d, t_d, cond_max, A, r, V, beta, dots, Z, up, Rinv, Y):
    """:func:`_null_qr` into work arrays (A, V (m, n), r, beta (n,), dots (max(n, rho+1),),
    Rinv (n, n), Y (m, rho+1)) and the outputs Z (m, rho), up (m,): the same operations, no
    allocation (a batch over many points reuses them). Returns ok."""
    n, m = G.shape
    rho = m - n
    for k in range(m):
        for i in range(n):
            A[k, i] = G[i, k] / d[k]
    for i in range(n):
        acc = tau[i]
        for k in range(m):
            acc -= G[i, k] * t_d[k]
        r[i] = acc
    for i in range(m):  # (a loop: numba's slice fill is slower)
        for j in range(n):
            V[i, j] = 0.0
    for j in range(n):
        nrm, a0, alpha = _reflector(A, j, m)
        if nrm == 0.0:
            return False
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
    for i in range(n):  # (a loop: numba's slice fill is slower)
        for j in range(n):
            Rinv[i, j] = 0.0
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
        return False
    # Y = Q [[w, 0], [0, I]],  w = R^-T r
    p = rho + 1
    for i in range(m):  # (a loop: numba's slice fill is slower)
        for j in range(p):
            Y[i, j] = 0.0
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
    return True


@njit(cache=True)
def _householder(G, k, A, beta, w):
    """Householder QR of G[k]^T = Q R (m, n) in place: reflector v_j in A[j:, j] (v_j[0] =
    a_jj - alpha_j), beta_j = 2 / |v_j|^2, R's diagonal in w, its strict upper part in A.
    False where a column vanishes (A, beta, w then partial)."""
    n, m = G.shape[1], G.shape[2]
    for i in range(m):
        for j in range(n):
            A[i, j] = G[k, j, i]
    for j in range(n):
        nrm, a0, alpha = _reflector(A, j, m)
        if nrm == 0.0:
            return False
        A[j, j] = a0 - alpha  # v = A[j:, j] with this first entry
        vv = 0.0
        for i in range(j, m):
            vv += A[i, j] * A[i, j]
        beta[j] = 2.0 / vv
        for c in range(j + 1, n):
            dot = 0.0
            for i in range(j, m):
                dot += A[i, j] * A[i, c]
            f = beta[j] * dot
            for i in range(j, m):
                A[i, c] -= f * A[i, j]
        w[j] = alpha  # R[j, j]
    return True


@njit(cache=True)
def _cond1(A, w, Rinv):
    """cond_1(R) of :func:`_householder`'s R (diagonal w, strict upper part in A), R^-1 into Rinv."""
    n = w.shape[0]
    for c in range(n):
        Rinv[c, c] = 1.0 / w[c]
        for i in range(c - 1, -1, -1):
            acc = 0.0
            for l in range(i + 1, c + 1):
                acc += A[i, l] * Rinv[l, c]
            Rinv[i, c] = -acc / w[i]
    n1 = 0.0
    n1i = 0.0
    for c in range(n):
        sa = abs(w[c])
        si = 0.0
        for i in range(c):
            sa += abs(A[i, c])
        for i in range(c + 1):
            si += abs(Rinv[i, c])
        n1 = max(n1, sa)
        n1i = max(n1i, si)
    return n1 * n1i


@njit(cache=True)
def _cond1_R(G):
    """cond_1(R) of the Householder QR G^T = Q R at every point of G (K, n, m), m >= n (inf
    where a column vanishes): n cond_1(R) bounds cond_2(G) from above."""
    K, n, m = G.shape
    out = np.empty(K)
    A = np.empty((m, n))
    beta = np.empty(n)
    w = np.empty(n)
    Rinv = np.empty((n, n))
    for k in range(K):
        out[k] = _cond1(A, w, Rinv) if _householder(G, k, A, beta, w) else np.inf
    return out
