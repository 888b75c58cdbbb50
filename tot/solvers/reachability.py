"""Reachability solver: the collocation discretization solved exactly in O(N) (TOPP-RA style).

Same discrete problem as ``collocation`` (constant a_k on segment k, rows enforced at the
start, midpoint and end of every segment, b there = b_k + 2 w ds a_k with w = 0, 1/2, 1):

    stage k:  alpha_i a_k + beta_i b_k + gamma_i <= 0,   lo_{k+1} <= b_k + 2 ds a_k <= hi_{k+1}

1. backward pass: the controllable sets [lo_k, hi_k] (the b_k from which the end is reachable),
   each a 1-D projection (Fourier-Motzkin over a) of the stage's 2-D polygon;
2. forward pass: from b_0 take the largest a_k that keeps b_{k+1} controllable.

Greedy maximal acceleration inside the controllable sets is optimal for the discrete problem
(Pham & Pham, TOPP-RA, 2018), so the duration equals the collocation NLP's optimum. The two
passes are compiled with numba; the rows for the whole grid are built in one vectorized call.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..constraints import Canonical, FacetLimitError, canonical, check_rest, segment_points, three_point
from ..errors import InfeasibleError, TotError
from ..problem import Problem
from .base import Profile, Solver, register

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
def _backward(alpha, beta, gamma, ds, b_end):
    N = alpha.shape[0]
    lo = np.empty(N + 1)
    hi = np.empty(N + 1)
    lo[N] = hi[N] = b_end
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
def _forward_sets(alpha, beta, gamma, ds, b0):
    """The reachable sets [lo_k, hi_k] of b_k from b_0 (the end ignored), and the first stage k
    from which no admissible motion reaches s_k+1 (-1 if none)."""
    N, R = alpha.shape
    lo = np.empty(N + 1)
    hi = np.empty(N + 1)
    lo[0] = hi[0] = b0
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


def first_infeasible(problem: Problem, grid: int, rows=None) -> tuple[float, str] | None:
    """Where a motion from the start state first fails, on the grid of the discrete problem
    (the reachable sets swept forward from s = 0): (s, why), or None if the end state is
    reachable (or the rows cannot be listed)."""
    s = np.linspace(0.0, 1.0, int(grid) + 1)
    try:
        alpha, beta, gamma, ds, _ = rows if rows is not None else stage_rows(problem, s)
    except FacetLimitError:
        return None
    b0, b1 = problem.sdot_start ** 2, problem.sdot_end ** 2
    lo, hi, k = _forward_sets(alpha, beta, gamma, ds, b0)
    if k >= 0:
        return float(s[k]), (f"from sdot_start = {problem.sdot_start:g} no admissible motion gets past "
                             f"s = {s[k]:.6g} (reachable sdot there [{np.sqrt(lo[k]):.6g}, {np.sqrt(hi[k]):.6g}]; "
                             "the tendons / limits cannot keep the path moving)")
    if b1 > hi[-1] * (1 + 1e-9) + 1e-14:
        return 1.0, (f"sdot_end = {problem.sdot_end:g} cannot be reached: from the start the path speed "
                     f"at s = 1 is at most {np.sqrt(hi[-1]):.6g}")
    if b1 < lo[-1] * (1 - 1e-9) - 1e-14:
        return 1.0, (f"sdot_end = {problem.sdot_end:g} cannot be reached: the path cannot slow down to it, "
                     f"the path speed at s = 1 is at least {np.sqrt(lo[-1]):.6g}")
    return None


@register
class ReachabilitySolver(Solver):
    name = "reachability"

    def profile(self, problem: Problem, grid: int, error_estimate: bool = True, **_):
        """The discrete optimum on N = grid segments; with ``error_estimate`` also on N/2, for
        duration_error_estimate = T(N/2) - T(N) (the scheme is first order: T(N) - T* ~ c/N)."""
        prof = self._solve(problem, int(grid))
        if error_estimate and grid >= 4:
            try:
                coarse = self._solve(problem, int(grid) // 2)
            except TotError:
                return prof
            add_error_estimate(prof, coarse.duration, int(grid) // 2, int(grid))
        return prof

    def _solve(self, problem: Problem, N: int) -> Profile:
        problem.require_path()
        s = np.linspace(0.0, 1.0, N + 1)
        alpha, beta, gamma, ds, (An, Bn, Cn, bmax_n) = stage_rows(problem, s)
        b0, b1 = problem.sdot_start**2, problem.sdot_end**2
        mvc_b = check_rest(Canonical(s, An, Bn, Cn, bmax_n, ()))
        lo, hi, k_fail = _backward(alpha, beta, gamma, ds, b1)
        if k_fail >= 0 or not (lo[0] - 1e-12 <= b0 <= hi[0] * (1 + 1e-12) + 1e-14):
            where = first_infeasible(problem, N, (alpha, beta, gamma, ds, None))
            if where is not None:  # the first s, not the last stage the backward sweep reached
                raise InfeasibleError(f"reachability: {where[1]}", s=where[0])
        if k_fail >= 0:
            raise InfeasibleError(f"no admissible motion reaches the end from s = {s[k_fail]:.6g} "
                                  "(controllable set empty)", s=float(s[k_fail]))
        if not (lo[0] - 1e-12 <= b0 <= hi[0] * (1 + 1e-12) + 1e-14):
            raise InfeasibleError(f"start speed sdot = {np.sqrt(b0):.6g} is outside the controllable "
                                  f"set [{np.sqrt(lo[0]):.6g}, {np.sqrt(hi[0]):.6g}] at s = 0", s=0.0)
        b, a = _forward(alpha, beta, gamma, ds, lo, hi, min(max(b0, lo[0]), hi[0]))
        return Profile(s, b, a=a, mvc_b=mvc_b)


def add_error_estimate(prof: Profile, coarse_duration: float, n_coarse: int, n_fine: int) -> None:
    """duration_error_estimate (the fine duration's excess over the continuous optimum, from a
    first-order fit T(N) = T* + c/N through N_coarse and N_fine) and duration_extrapolated (T*)."""
    T = prof.duration
    est = (coarse_duration - T) * n_coarse / (n_fine - n_coarse)
    prof.extra["duration_error_estimate"] = float(est)
    prof.extra["duration_extrapolated"] = float(T - est)
