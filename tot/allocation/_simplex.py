"""Compiled kernels of the min-max allocation LP (numba): Chebyshev problem in a QR null space,
solved by the dual simplex (Stiefel's exchange method), and the exact 1-D minimum of a null space of
one column. Used by :class:`tot.allocation.minmax.MinMaxAllocator`; the QR kernels are in
:mod:`tot.allocation._qr`.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ._qr import _null_qr, _null_qr_into

## In scaled deviations u = D (t - t_d) the allocation LP is  min ||u||_inf  s.t.  (G D^-1) u = r,
# r = tau - G t_d. With u = u_p + Z eta (Z a basis of null(G D^-1), rho columns) it is the discrete
# Chebyshev problem  min_eta max_k |u_p,k + z_k . eta|:
#
#     (P)  min s   s.t.   s - sigma z_k . eta >= sigma u_p,k      for all k, sigma = +-1
#     (D)  max sum_j y_j sigma_j u_p,kj   s.t.   sum_j y_j sigma_j z_kj = 0,  sum_j y_j = 1,  y >= 0
#
# A basis is rho + 1 rows (k_j, sigma_j); M has rows [-sigma_j z_kj, 1], the basic point
# (eta, s) = M^-1 b with b_j = sigma_j u_p,kj, the multipliers y = M^-T e (the last row of M^-1).
# The dual simplex (Stiefel's exchange method) keeps y >= 0 and brings in the most violated row
# (|u_k| > s) until none is: then (eta, s) is optimal, certified by y >= 0 and max_k |u_k| <= s.

_FAST_OK, _FAST_ILLCOND, _FAST_FAIL = 0, 1, 2
_PIVOT_RTOL = 1e-11    # Gauss-Jordan: pivots below this (relative to max |M|) count as singular
_PRIMAL_TOL = 1e-12    # a row is violated if |u_k| - s > _PRIMAL_TOL * max(1, s)
_DUAL_TOL = 1e-11      # certificate: y_j >= -_DUAL_TOL
_HARRIS = 1e-13        # Harris ratio test relaxation (absolute, y is normalised to sum 1)
_REFACTOR = 40         # fresh M^-1 every so many pivots
_EPS = float(np.finfo(float).eps)
_NO_BASIS = (np.empty(0, dtype=np.int64), np.empty(0))


@njit(cache=True)
def _pivot(A, c) -> int:
    """Partial pivoting: the row r >= c with the largest |A[r, c]| (the first of equals)."""
    piv = c
    best = abs(A[c, c])
    for r in range(c + 1, A.shape[0]):
        if abs(A[r, c]) > best:
            best = abs(A[r, c])
            piv = r
    return piv


@njit(cache=True)
def _gj_inverse(M, Minv) -> bool:
    """Minv = M^-1 by Gauss-Jordan with partial pivoting; False if a pivot is tiny."""
    p = M.shape[0]
    A = M.copy()
    scale = 0.0
    for i in range(p):
        for j in range(p):
            Minv[i, j] = 0.0
            scale = max(scale, abs(A[i, j]))
        Minv[i, i] = 1.0
    if scale == 0.0:
        return False
    for c in range(p):
        piv = _pivot(A, c)
        if abs(A[piv, c]) <= _PIVOT_RTOL * scale:
            return False
        if piv != c:
            for j in range(p):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
                Minv[c, j], Minv[piv, j] = Minv[piv, j], Minv[c, j]
        inv = 1.0 / A[c, c]
        for j in range(p):
            A[c, j] *= inv
            Minv[c, j] *= inv
        for r in range(p):
            if r != c:
                f = A[r, c]
                if f != 0.0:
                    for j in range(p):
                        A[r, j] -= f * A[c, j]
                        Minv[r, j] -= f * Minv[c, j]
    return True


@njit(cache=True)
def _dual_feasible(M) -> bool:
    """Is M nonsingular with y = M^-T e >= -_DUAL_TOL?  (LU of M^T, partial pivoting: p^3 / 3.)"""
    p = M.shape[0]
    A = M.T.copy()
    y = np.zeros(p)
    y[p - 1] = 1.0
    scale = 0.0
    for i in range(p):
        for j in range(p):
            scale = max(scale, abs(A[i, j]))
    for c in range(p):
        piv = _pivot(A, c)
        if abs(A[piv, c]) <= _PIVOT_RTOL * scale:
            return False
        if piv != c:
            for j in range(c, p):
                A[c, j], A[piv, j] = A[piv, j], A[c, j]
            y[c], y[piv] = y[piv], y[c]
        for r in range(c + 1, p):
            f = A[r, c] / A[c, c]
            if f != 0.0:
                for j in range(c + 1, p):
                    A[r, j] -= f * A[c, j]
                y[r] -= f * y[c]
    for i in range(p - 1, -1, -1):
        acc = y[i]
        for j in range(i + 1, p):
            acc -= A[i, j] * y[j]
        y[i] = acc / A[i, i]
        if y[i] < -_DUAL_TOL:
            return False
    return True


@njit(cache=True)
def _basis_matrix(Z, bk, bs, M):
    p = bk.size
    rho = p - 1
    for j in range(p):
        for c in range(rho):
            M[j, c] = -bs[j] * Z[bk[j], c]
        M[j, rho] = 1.0


@njit(cache=True)
def _cold_basis(Z, up, bk, bs, M, Minv) -> bool:
    """A dual-feasible starting basis on the largest |u_p,k| (u_p is the least-squares deviation
    when Z is orthonormal): rho rows z_k taken greedily if linearly independent (Gram-Schmidt,
    z_kj = sum_i L_ji q_i), one more row z_e, then the null vector mu = (mu', 1) of their z_k
    from L^T mu' = -Q z_e, and signs sigma_j = g sign(mu_j) (y_j = |mu_j| / ||mu||_1), with g = +-1
    making the dual objective g sum_j mu_j u_p,kj nonnegative. M is then nonsingular."""
    m, rho = Z.shape
    p = rho + 1
    order = np.argsort(-np.abs(up))
    used = np.zeros(m, dtype=np.bool_)
    Qs = np.empty((rho, rho))
    L = np.zeros((rho, rho))
    rv = np.empty(rho)
    coef = np.empty(rho)
    zmax = 0.0
    for k in range(m):
        nz = 0.0
        for c in range(rho):
            nz += Z[k, c] * Z[k, c]
        zmax = max(zmax, nz)
    nsel = 0
    for thr in (1e-3, 1e-8):
        for k in order:
            if used[k]:
                continue
            for c in range(rho):
                rv[c] = Z[k, c]
            for i in range(nsel):
                coef[i] = 0.0
            for _ in range(2):                       # Gram-Schmidt, twice is enough
                for i in range(nsel):
                    dot = 0.0
                    for c in range(rho):
                        dot += Qs[i, c] * rv[c]
                    coef[i] += dot
                    for c in range(rho):
                        rv[c] -= dot * Qs[i, c]
            nr = 0.0
            for c in range(rho):
                nr += rv[c] * rv[c]
            if nr > thr * thr * zmax:
                nr = np.sqrt(nr)
                for c in range(rho):
                    Qs[nsel, c] = rv[c] / nr
                for i in range(nsel):
                    L[nsel, i] = coef[i]
                L[nsel, nsel] = nr
                bk[nsel] = k
                used[k] = True
                nsel += 1
                if nsel == rho:
                    break
        if nsel == rho:
            break
    if nsel < rho:
        return False
    e = -1
    for k in order:
        if not used[k]:
            e = k
            break
    if e < 0:
        return False
    bk[rho] = e
    mu = np.empty(p)
    mu[rho] = 1.0
    for i in range(rho - 1, -1, -1):
        acc = 0.0
        for c in range(rho):
            acc -= Qs[i, c] * Z[e, c]
        for j in range(i + 1, rho):
            acc -= L[j, i] * mu[j]
        mu[i] = acc / L[i, i]
    obj = 0.0
    mmax = 0.0
    for j in range(p):
        obj += mu[j] * up[bk[j]]
        mmax = max(mmax, abs(mu[j]))
    g = 1.0 if obj >= 0.0 else -1.0
    for j in range(p):
        if abs(mu[j]) <= 1e-14 * mmax:               # y_j = 0: either sign, take the residual's
            bs[j] = 1.0 if up[bk[j]] >= 0.0 else -1.0
        else:
            bs[j] = g if mu[j] > 0.0 else -g
    _basis_matrix(Z, bk, bs, M)
    return _gj_inverse(M, Minv)


@njit(cache=True)
def _cheb(Z, up, ks0, sg0, max_iter):
    """Dual simplex for min_eta max_k |up_k + Z_k eta|: (code, u, bk, bs, pivots, warm).

    ks0, sg0: a previous optimal basis (tendon indices and signs), tried first if it has rho + 1
    rows, is nonsingular and dual feasible. code is _FAST_OK or _FAST_FAIL (iteration cap,
    singular basis, failed certificate).
    """
    m, rho = Z.shape
    p = rho + 1
    bk = np.empty(p, dtype=np.int64)
    bs = np.empty(p)
    M = np.empty((p, p))
    Minv = np.empty((p, p))
    u = np.empty(m)
    warm = False
    if ks0.size == p:
        ok = True
        for j in range(p):
            if ks0[j] < 0 or ks0[j] >= m:
                ok = False
            bk[j] = ks0[j]
            bs[j] = sg0[j]
        if ok:
            _basis_matrix(Z, bk, bs, M)
            warm = _dual_feasible(M) and _gj_inverse(M, Minv)
    if not warm:
        if not _cold_basis(Z, up, bk, bs, M, Minv):
            return _FAST_FAIL, u, bk, bs, 0, warm
    b = np.empty(p)
    for j in range(p):
        b[j] = bs[j] * up[bk[j]]
    x = np.empty(p)
    w = np.empty(p)
    pivots = 0
    since = 0            # pivots since the last fresh inverse
    ndeg = 0             # consecutive degenerate pivots
    bland = False
    for it in range(max_iter):
        for i in range(p):
            acc = 0.0
            for j in range(p):
                acc += Minv[i, j] * b[j]
            x[i] = acc
        s = x[rho]
        tol = _PRIMAL_TOL * max(1.0, abs(s))
        q = -1
        worst = tol
        for k in range(m):
            acc = up[k]
            for c in range(rho):
                acc += Z[k, c] * x[c]
            u[k] = acc
            e = abs(acc) - s
            if e > worst:
                q = k
                if bland:
                    break
                worst = e
        if q < 0:
            if since == 0:           # certificate on a fresh inverse: y >= 0, max |u| <= s
                good = True
                for j in range(p):
                    if Minv[rho, j] < -_DUAL_TOL:
                        good = False
                if good:
                    return _FAST_OK, u, bk, bs, pivots, warm
                return _FAST_FAIL, u, bk, bs, pivots, warm
            _basis_matrix(Z, bk, bs, M)
            if not _gj_inverse(M, Minv):
                return _FAST_FAIL, u, bk, bs, pivots, warm
            since = 0
            continue
        sq = 1.0 if u[q] >= 0.0 else -1.0
        # w = M^-T a, a = [-sq z_q, 1]
        for j in range(p):
            w[j] = Minv[rho, j]
        for i in range(rho):
            ai = -sq * Z[q, i]
            for j in range(p):
                w[j] += Minv[i, j] * ai
        wmax = 0.0
        for j in range(p):
            wmax = max(wmax, abs(w[j]))
        wtol = 1e-9 * wmax
        # Harris ratio test: bound with relaxed y, then the largest w among ratios below it
        theta = np.inf
        for j in range(p):
            if w[j] > wtol:
                theta = min(theta, (max(Minv[rho, j], 0.0) + _HARRIS) / w[j])
        jl = -1
        for j in range(p):
            if w[j] > wtol and max(Minv[rho, j], 0.0) / w[j] <= theta:
                if jl < 0:
                    jl = j
                elif bland:
                    if bk[j] < bk[jl]:
                        jl = j
                elif w[j] > w[jl]:
                    jl = j
        if jl < 0:
            return _FAST_FAIL, u, bk, bs, pivots, warm
        if max(Minv[rho, jl], 0.0) <= _HARRIS:
            ndeg += 1
            if ndeg > p:
                bland = True
        else:
            ndeg = 0
        # M^-1 update for row jl of M replaced by a: column jl / w_jl, others minus its multiples
        inv = 1.0 / w[jl]
        for i in range(p):
            cj = Minv[i, jl] * inv
            if cj != 0.0:
                for l in range(p):
                    Minv[i, l] -= cj * w[l]
            Minv[i, jl] = cj
        bk[jl] = q
        bs[jl] = sq
        b[jl] = sq * up[q]
        pivots += 1
        since += 1
        if since >= _REFACTOR:
            _basis_matrix(Z, bk, bs, M)
            if not _gj_inverse(M, Minv):
                return _FAST_FAIL, u, bk, bs, pivots, warm
            since = 0
    return _FAST_FAIL, u, bk, bs, pivots, warm


@njit(cache=True)
def _fast_minmax(G, tau, d, t_d, ks0, sg0, cond_max, max_iter):
    """QR null space + dual simplex: (code, t, S, bk, bs, pivots, warm), t = t_d + u / d,
    S = max_k |d_k (t_k - t_d,k)| (as :func:`saturation`). code is _FAST_FAIL also when the
    residual of G t = tau exceeds 1e-9 max(1, |tau|, |G| |t|) (the test of the KKT polish)."""
    n, m = G.shape
    ok, Z, up = _null_qr(G, tau, d, t_d, cond_max)
    if not ok:
        return _FAST_ILLCOND, up, np.inf, np.empty(0, dtype=np.int64), np.empty(0), 0, False
    code, u, bk, bs, pivots, warm = _cheb(Z, up, ks0, sg0, max_iter)
    t = t_d + u / d
    S = 0.0
    tmax = 0.0
    for k in range(m):
        S = max(S, abs(d[k] * (t[k] - t_d[k])))
        tmax = max(tmax, abs(t[k]))
    res = 0.0
    gmax = 0.0
    taumax = 0.0
    for i in range(n):
        acc = -tau[i]
        for k in range(m):
            acc += G[i, k] * t[k]
            gmax = max(gmax, abs(G[i, k]))
        res = max(res, abs(acc))
        taumax = max(taumax, abs(tau[i]))
    if code == _FAST_OK and not (res <= 1e-9 * max(1.0, taumax, gmax * tmax)):
        code = _FAST_FAIL
    return code, t, S, bk, bs, pivots, warm


@njit(cache=True)
def _minmax_1d_batch(A, B):
    """argmin_x max_k |A_k x + B_k| over the k with A_k != 0, at every row of A, B (K, m): the
    crossing x = -(c_i + c_j) / (p_i + p_j) of an increasing line p_i x + c_i and a decreasing
    line -p_j x - c_j (p = |A|, c = sign(A) B) with the least maximum (the formula of
    :func:`tot.allocation.minmax.minmax_1d` at its crossing). x = 0 where every A_k = 0."""
    K, m = A.shape
    out = np.zeros(K)
    for k in range(K):
        out[k] = _minmax_1d_row(A[k], B[k])
    return out


@njit(cache=True, inline="always")  # inlined: no call (and array refcounts) per point
def _minmax_1d_row(a, b):
    """One row of :func:`_minmax_1d_batch`: argmin_x max_k |a_k x + b_k| over a_k != 0."""
    m = a.shape[0]
    best = np.inf
    xb = 0.0
    for i in range(m):
        if a[i] == 0.0:
            continue
        pi = abs(a[i])
        ci = b[i] if a[i] > 0 else -b[i]
        for j in range(m):
            if a[j] == 0.0:
                continue
            pj = abs(a[j])
            cj = b[j] if a[j] > 0 else -b[j]
            x = (-cj - ci) / (pi + pj)
            f = 0.0
            for l in range(m):
                if a[l] != 0.0:
                    f = max(f, abs(a[l] * x + b[l]))
            if f < best:
                best = f
                xb = x
    return xb


@njit(cache=True)
def _minmax_rho1_batch(G, tau, d, t_d, cond_max):
    """Min-max tensions for a null space of dimension 1 at every point of G (K, n, m = n + 1),
    tau (K, n): the QR null space of :func:`_null_qr` (u = u_p + z x in scaled deviations) and
    the exact 1-D minimum of :func:`_minmax_1d_batch`. (t (K, m), ok (K,)); ok is False where
    rank n is not certain (cond_1(R) > cond_max): the caller allocates those points itself."""
    K, n, m = G.shape
    t = np.empty((K, m))
    ok = np.zeros(K, dtype=np.bool_)
    a = np.empty(m)
    Z, up = np.empty((m, 1)), np.empty(m)
    W1, W2, Rinv, Y = np.empty((m, n)), np.empty((m, n)), np.empty((n, n)), np.empty((m, 2))
    r, beta, dots = np.empty(n), np.empty(n), np.empty(max(n, 2))
    if n == 1:  # m = 2: the same operations as _null_qr_into on scalars (no work-array traffic)
        for k in range(K):
            a0 = G[k, 0, 0] / d[0]
            a1 = G[k, 0, 1] / d[1]
            r0 = tau[k, 0]
            r0 -= G[k, 0, 0] * t_d[0]
            r0 -= G[k, 0, 1] * t_d[1]
            nrm = np.sqrt(0.0 + a0 * a0 + a1 * a1)
            if nrm == 0.0:
                continue
            alpha = -nrm if a0 >= 0.0 else nrm
            v0 = a0 - alpha
            beta0 = 2.0 / (0.0 + v0 * v0 + a1 * a1)
            if not (max(0.0, abs(alpha)) * max(0.0, abs(1.0 / alpha)) <= cond_max):
                continue
            w = r0 / alpha  # Y[:, 0] = (w, 0), Y[:, 1] = (0, 1), then the reflector
            d0 = 0.0 + v0 * w + a1 * 0.0
            d1 = 0.0 + v0 * 0.0 + a1 * 1.0
            f0 = beta0 * v0
            f1 = beta0 * a1
            up[0] = w - f0 * d0
            up[1] = 0.0 - f1 * d0
            a[0] = 0.0 - f0 * d1
            a[1] = 1.0 - f1 * d1
            x = _minmax_1d_row(a, up)
            for j in range(2):
                t[k, j] = t_d[j] + (up[j] + a[j] * x) / d[j]
            ok[k] = True
        return t, ok
    for k in range(K):  # work arrays allocated once for all points (the same operations)
        if not _null_qr_into(G[k], tau[k], d, t_d, cond_max, W1, r, W2, beta, dots, Z, up, Rinv, Y):
            continue
        for j in range(m):
            a[j] = Z[j, 0]
        x = _minmax_1d_row(a, up)
        for j in range(m):
            t[k, j] = t_d[j] + (up[j] + Z[j, 0] * x) / d[j]
        ok[k] = True
    return t, ok
