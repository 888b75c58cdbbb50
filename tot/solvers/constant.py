"""The reachable-set sweeps of scheme "constant" (first order, toppra's): constant a_k on segment
k, the stage rows in (a_k, b_k) and each set a 1-D projection (Fourier-Motzkin over a) of the
stage's polygon (tot.solvers.stages describes both schemes)."""
from __future__ import annotations

import numpy as np
from numba import njit

from ..constraints import FacetLimitError, canonical, segment_points, three_point
from ..problem import Problem


def stage_rows(problem: Problem, s: np.ndarray):
    """Rows (alpha, beta, gamma), each (N, R), of every stage in (a_k, b_k), and the node rows."""
    N = len(s) - 1
    ds = np.diff(s)
    fine, idx, seg, w = segment_points(s)
    try:
        can = canonical(problem, problem.coeffs(fine)).take(idx)
    except FacetLimitError as err:
        raise FacetLimitError(f"reachability: {err}; use the collocation or integrator solver for "
                              "free allocation here") from None
    two_w_ds = (2 * w * ds[seg])[:, None]
    Aa, Bk, Bk1 = three_point(can.A, can.B, w)  # eliminate b_k+1 = b_k + 2 ds a_k
    alpha = Aa + 2 * ds[seg][:, None] * Bk1
    beta, gamma = Bk + Bk1, can.C
    # velocity limits b + 2 w ds a <= b_max (inert where unlimited)
    fin = np.isfinite(can.b_max)
    v_alpha = np.where(fin, two_w_ds[:, 0], 0.0)[:, None]
    v_beta = np.where(fin, 1.0, 0.0)[:, None]
    v_gamma = np.where(fin, -np.where(fin, can.b_max, 0.0), -1.0)[:, None]
    alpha = np.hstack([alpha, v_alpha])
    beta = np.hstack([beta, v_beta])
    gamma = np.hstack([gamma, v_gamma])
    R = alpha.shape[1]
    shape = (N, 3 * R)
    node = np.r_[np.arange(0, 3 * N, 3), 3 * N - 1]
    return (alpha.reshape(shape), beta.reshape(shape), gamma.reshape(shape), ds,
            (can.A[node], can.B[node], can.C[node], can.b_max[node]))


@njit(cache=True)
def _interval(al, be, ga, lo_next, hi_next, two_ds):
    """[b_lo, b_hi] of {b >= 0: exists a, rows al a + be b + ga <= 0, lo_next <= b + two_ds a <= hi_next}
    (empty: b_lo > b_hi): the stage rows and the two rows of the next set, projected by :func:`_project`."""
    R = al.shape[0]
    A = np.empty(R + 2)
    B = np.empty(R + 2)
    C = np.empty(R + 2)
    A[:R], B[:R], C[:R] = al, be, ga
    A[R], B[R], C[R] = two_ds, 1.0, -hi_next
    A[R + 1], B[R + 1], C[R + 1] = -two_ds, -1.0, lo_next
    return _project(A, B, C)


@njit(cache=True)
def _backward(alpha, beta, gamma, ds, b_end, b_end_hi):
    N = alpha.shape[0]
    lo = np.empty(N + 1)
    hi = np.empty(N + 1)
    lo[N], hi[N] = b_end, b_end_hi  # the end set: one b, or [0, b_max] at an end at rest
    for k in range(N - 1, -1, -1):
        l, h = _interval(alpha[k], beta[k], gamma[k], lo[k + 1], hi[k + 1], 2 * ds[k])
        if l > h * (1 + 1e-12) + 1e-14:
            return lo, hi, k
        lo[k], hi[k] = l, max(h, l)
    return lo, hi, -1


@njit(cache=True)
def _forward(alpha, beta, gamma, ds, lo, hi, b0):
    N = alpha.shape[0]
    b = np.empty(N + 1)
    a = np.empty(N)
    b[0] = b0
    for k in range(N):
        two_ds = 2 * ds[k]
        bk = b[k]
        a_hi = (hi[k + 1] - bk) / two_ds
        a_lo = (lo[k + 1] - bk) / two_ds
        for i in range(alpha.shape[1]):
            A = alpha[k, i]
            if A == 0.0:
                continue
            x = -(beta[k, i] * bk + gamma[k, i]) / A
            if A > 0:
                a_hi = min(a_hi, x)
            else:
                a_lo = max(a_lo, x)
        ak = max(a_hi, a_lo)  # a_lo > a_hi only by rounding inside a controllable set
        bn = min(max(bk + two_ds * ak, lo[k + 1]), hi[k + 1])
        a[k] = (bn - bk) / two_ds
        b[k + 1] = bn
    return b, a


@njit(cache=True)
def _project(A, B, C):
    """[x_lo, x_hi] of {x >= 0: exists y with A y + B x + C <= 0} (Fourier-Motzkin over y;
    empty: x_lo > x_hi)."""
    R = A.shape[0]
    P = np.empty(R)
    Q = np.empty(R)
    kind = np.zeros(R, dtype=np.int8)
    x_lo, x_hi = 0.0, np.inf
    nrow = 0
    for i in range(R):
        scale = abs(B[i]) + abs(C[i]) + 1e-300
        if abs(A[i]) <= 1e-13 * scale:
            if B[i] > 0:
                x_hi = min(x_hi, -C[i] / B[i])
            elif B[i] < 0:
                x_lo = max(x_lo, -C[i] / B[i])
            elif C[i] > 1e-12:
                return 1.0, -1.0
            continue
        P[nrow] = -B[i] / A[i]
        Q[nrow] = -C[i] / A[i]
        kind[nrow] = 1 if A[i] > 0 else -1
        nrow += 1
    for u in range(nrow):
        if kind[u] != 1:
            continue
        for l in range(nrow):
            if kind[l] != -1:
                continue
            d = P[l] - P[u]
            r = Q[u] - Q[l]
            if d > 0:
                x_hi = min(x_hi, r / d)
            elif d < 0:
                x_lo = max(x_lo, r / d)
            elif r < -1e-12 * (abs(Q[u]) + abs(Q[l]) + 1.0):
                return 1.0, -1.0
    return x_lo, x_hi


@njit(cache=True)
def _forward_sets(alpha, beta, gamma, ds, b0, b0_hi):
    """The reachable sets [lo_k, hi_k] of b_k from b_0 (the end ignored), and the first stage k
    from which no admissible motion reaches s_k+1 (-1 if none)."""
    N, R = alpha.shape
    lo = np.empty(N + 1)
    hi = np.empty(N + 1)
    lo[0], hi[0] = b0, b0_hi
    A = np.empty(R + 2)
    B = np.empty(R + 2)
    C = np.empty(R + 2)
    for k in range(N):
        t = 2 * ds[k]
        for i in range(R):  # b_k+1 = b_k + 2 ds a_k: eliminate b_k, keep x = b_k+1
            A[i] = beta[k, i] - alpha[k, i] / t
            B[i] = alpha[k, i] / t
            C[i] = gamma[k, i]
        A[R], B[R], C[R] = 1.0, 0.0, -hi[k]
        A[R + 1], B[R + 1], C[R + 1] = -1.0, 0.0, lo[k]
        l, h = _project(A, B, C)
        if l > h * (1 + 1e-12) + 1e-14:
            return lo, hi, k
        lo[k + 1], hi[k + 1] = l, max(h, l)
    return lo, hi, -1
