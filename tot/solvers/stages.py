"""The reachable-set sweeps of the discrete problem, shared by every back-end (issue 23): the stage
rows, the backward / forward passes, :func:`first_infeasible`, the error estimate. The
reachability back-end (tot.solvers.reachability) is these sweeps; collocation takes its warm
start and error estimate from here, toppra and the integrator their diagnosis.

The collocation discretization solved in O(N) (TOPP-RA style).

Same discrete problem as ``collocation`` (tot.constraints.discretization): rows enforced at the
start, midpoint and end of every segment, in one of two schemes (option ``scheme``).

scheme "linear" (default, second order): a linear on segment k from a+_k to a-_k, b quadratic;
stage k in (b_k, b_k+1, a+_k) (a- = (b_k+1 - b_k) / ds - a+ eliminated):

    stage k:  G_k (b_k, b_k+1, a+_k) <= h_k   (rows at w = 0, 1/2, 1; b(w) <= b_max; b(1/2) >= 0)

1. backward pass: the controllable sets [lo_k, hi_k] = the projection on b_k of the stage
   polytope with b_k+1 in [lo_k+1, hi_k+1]: two 3-variable LPs per stage (compiled dual simplex,
   tot.solvers._lp3, warm-started from the previous stage's bases);
2. forward pass: from b_k the largest b_k+1 in the next controllable set (one LP), then the
   largest a+ for that pair (b(w) grows with a+ between the nodes).

scheme "constant" (first order, the former default and toppra's): constant a_k on segment k,
b there = b_k + 2 w ds a_k:

    stage k:  alpha_i a_k + beta_i b_k + gamma_i <= 0,   lo_{k+1} <= b_k + 2 ds a_k <= hi_{k+1}

1. backward pass: each set a 1-D projection (Fourier-Motzkin over a) of the stage's polygon;
2. forward pass: from b_0 take the largest a_k that keeps b_{k+1} controllable.

Greedy maximal b_k+1 inside the controllable sets is the discrete optimum where the largest
reachable b_k+1 grows with b_k (Pham & Pham, TOPP-RA, 2018); rows whose a-coefficient nearly
vanishes at a segment midpoint (a b-cap there) break that slightly, in both schemes: measured
against IPOPT on the same discrete problem, at most 2e-6 relative above its optimum at N = 200
(robot6_vel_acc) and 4.5e-9 at N = 1000. The passes are compiled with numba; the rows for the
whole grid are built in one vectorized (constant) or compiled (linear) call.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..constraints import Canonical, FacetLimitError, canonical, check_rest
from ..constraints.discretization import ORDER, check_scheme, error_estimate, grid_nodes
from ..constraints.limits import LIMITS
from ..errors import InfeasibleError, TotError
from ..problem import Problem
from ..result import Profile
from ._lp3 import BIG, INFEASIBLE, OPTIMAL, lp3
from .constant import _backward, _forward, _forward_sets, stage_rows
from .base import end_sets
from .workspace import path_coeffs, workspace

# -- scheme "linear" (second order) ---------------------------------------------------------------
# Stage k in v = (x, y, z) = (b_k, b_k+1, a+_k) (tot.constraints.discretization.linear_point):
# at w = 0, 1/2, 1 every row A a(w) + B b(w) + C <= 0, b(w) <= b_max, and b(1/2) >= 0, as
# G v <= h (rows scaled to unit size). Backward: K_k = [min x, max x] over the stage polytope with
# y in K_k+1 (two LPs, tot.solvers._lp3); forward: from x = b_k the largest y in K_k+1 (one LP),
# then the largest a+ for that (x, y) (the profile b(w) grows with a+ between the nodes).

def linear_canonical(problem: Problem, s: np.ndarray):
    """The canonical rows at the 2N+1 distinct points of scheme "linear" (nodes and midpoints,
    in order: point 2k is node k)."""
    key = ("canonical", len(s), float(s[0]), float(s[-1]))  # the problem's own rows (no back-off),
    lims = tuple(LIMITS)  # kept while the registry holds the same limits
    ws = workspace(problem) if problem.backoff is None else {}
    hit = ws.get(key)
    if (hit is not None and len(hit[0]) == len(lims) and all(a is b for a, b in zip(hit[0], lims))
            and np.array_equal(hit[1].s[::2], s)):
        return hit[1]
    try:
        can = canonical(problem, path_coeffs(problem, s))
        ws[key] = (lims, can)
        return can
    except FacetLimitError as err:
        raise FacetLimitError(f"reachability: {err}; use the collocation or integrator solver for "
                              "free allocation here") from None


def stage_rows_linear(problem: Problem, s: np.ndarray, can=None):
    """Rows G (N, R, 3), h (N, R) of every stage in (b_k, b_k+1, a+_k), and the node rows
    (``can``: the rows of :func:`linear_canonical`, if already evaluated)."""
    fine = 2 * len(s) - 1
    if can is None:
        can = linear_canonical(problem, s)
    N, nr = len(s) - 1, 3 * (can.A.shape[1] + 1) + 1
    ws = workspace(problem)  # the stage rows' arrays, overwritten by every solve on this grid
    G, h = ws.get(("stage_rows", N, nr)) or (np.empty((N, nr, 3)), np.empty((N, nr)))
    ws[("stage_rows", N, nr)] = (G, h)
    _linear_rows(np.ascontiguousarray(can.A), np.ascontiguousarray(can.B), np.ascontiguousarray(can.C),
                 np.ascontiguousarray(can.b_max), np.diff(s), G, h)
    node = slice(0, fine, 2)  # (views)
    return G, h, np.diff(s), (can.A[node], can.B[node], can.C[node], can.b_max[node])


@njit(cache=True)
def _linear_rows(A, B, C, b_max, ds, G, h):
    """The stage rows G (N, nr, 3), h (N, nr) (written in place) from the canonical rows at the
    2N+1 points (nodes and midpoints): for every segment its rows at w = 0, 1/2, 1, then
    b(w) <= b_max there (inert where unlimited), then b(1/2) >= 0; each scaled to max
    |coefficient| = 1."""
    N = ds.shape[0]
    R = A.shape[1]
    nr = 3 * (R + 1) + 1
    G[:] = 0.0
    for k in range(N):
        d = ds[k]
        for p in range(3):
            w = 0.5 * p
            e = 2 * k + p  # index into the fine points
            ca0, ca1, ca2 = -w / d, w / d, 1.0 - 2.0 * w
            cb0, cb1, cb2 = 1.0 - w * w, w * w, 2.0 * d * w * (1.0 - w)
            base = p * (R + 1)
            for i in range(R):
                g0 = A[e, i] * ca0 + B[e, i] * cb0
                g1 = A[e, i] * ca1 + B[e, i] * cb1
                g2 = A[e, i] * ca2 + B[e, i] * cb2
                sc = max(abs(g0), abs(g1), abs(g2))
                sc = 1.0 / sc if sc > 0 else 1.0
                G[k, base + i, 0], G[k, base + i, 1], G[k, base + i, 2] = g0 * sc, g1 * sc, g2 * sc
                h[k, base + i] = -C[e, i] * sc
            r = base + R
            if np.isfinite(b_max[e]):
                sc = 1.0 / max(cb0, cb1, cb2)
                G[k, r, 0], G[k, r, 1], G[k, r, 2] = cb0 * sc, cb1 * sc, cb2 * sc
                h[k, r] = b_max[e] * sc
            else:
                h[k, r] = 1.0
        sc = 1.0 / 0.75
        G[k, nr - 1, 0], G[k, nr - 1, 1], G[k, nr - 1, 2] = -0.75 * sc, -0.25 * sc, -0.5 * d * sc
        h[k, nr - 1] = 0.0


_TOL = 1e-11  # LP feasibility tolerance (relative, rows of unit size)


@njit(cache=True)
def _fin(x):
    return x if x < 0.5 * BIG else np.inf


@njit(cache=True)
def _rest_ok(h, R):
    """v = (0, 0, 0) satisfies the stage rows G v <= h (the LP's own tolerance: a row is violated
    where -h_i > tol (1 + |h_i|))."""
    for i in range(R):
        if -h[i] > _TOL * (1.0 + abs(h[i])):
            return False
    return True


@njit(cache=True)
def _backward_linear(G, h, x_cap, lo, hi, Bmax, Bmin, k_start, k_first):
    """Controllable sets [lo_k, hi_k] (hi = inf: unbounded) into lo, hi (N + 1,), from stage
    k_start down, and the stage at which one is empty (-1 if none). x_cap (N + 1,): b_max at the
    nodes (inf: none). Bmax, Bmin (N + 1, 3): the LP bases entering each stage, read at k_start
    and written. A re-solve (:class:`_Passes`) enters at the last stage whose rows moved, with the
    previous solve's arrays, and stops below k_first (the first moved stage) where the sets and
    bases are those of the previous solve: below, every stage repeats it. Returns (stage, status,
    k_same: the highest index where the previous sets hold from there down; -1 if none)."""
    N, R = h.shape[0], h.shape[1]
    bmax = Bmax[k_start].copy()
    bmin = Bmin[k_start].copy()
    v = np.empty(3)
    vlo = np.empty(3)
    vhi = np.empty(3)
    cmax = np.array([1.0, 0.0, 0.0])
    cmin = np.array([-1.0, 0.0, 0.0])
    same = False  # K_k+1 is the previous solve's
    for k in range(k_start, -1, -1):
        if (same and k < k_first and bmax[0] == Bmax[k, 0] and bmax[1] == Bmax[k, 1] and bmax[2] == Bmax[k, 2]
                and bmin[0] == Bmin[k, 0] and bmin[1] == Bmin[k, 1] and bmin[2] == Bmin[k, 2]):
            return -1, OPTIMAL, k + 1
        Bmax[k, :] = bmax
        Bmin[k, :] = bmin
        vlo[0], vhi[0] = 0.0, min(x_cap[k], BIG)
        vlo[1], vhi[1] = lo[k + 1], min(hi[k + 1], BIG)
        vlo[2], vhi[2] = -BIG, BIG
        st = lp3(G[k], h[k], R, cmax, vlo, vhi, bmax, v, _TOL)
        if st != OPTIMAL:
            return k, st, -1
        x_hi = _fin(v[0])
        if vlo[1] <= 0.0 and _rest_ok(h[k], R):  # v = 0 (rest through the stage) is admissible:
            new_lo, new_hi = 0.0, x_hi  # min x = 0, its lower bound (no LP needed)
        else:
            st = lp3(G[k], h[k], R, cmin, vlo, vhi, bmin, v, _TOL)
            if st != OPTIMAL:
                return k, st, -1
            new_lo, new_hi = max(v[0], 0.0), max(x_hi, v[0])
        same = new_lo == lo[k] and new_hi == hi[k]
        lo[k], hi[k] = new_lo, new_hi
    return -1, OPTIMAL, -1


@njit(cache=True)
def _forward_linear(G, h, ds, lo, hi, b, ap, am, Fb, k_start, k_last):
    """The greedy profile into b (N + 1,; b_0 set), a+ and a- (N,) from stage k_start on, and
    the stage at which the LP failed (-1 if none). Fb (N + 1, 3): the LP basis entering each
    stage, read at k_start and written; past k_last (the last moved stage) it stops where b_k and
    the basis are the previous solve's (see :func:`_backward_linear`)."""
    N, R = h.shape[0], h.shape[1]
    basis = Fb[k_start].copy()
    v = np.empty(3)
    vlo = np.empty(3)
    vhi = np.empty(3)
    c = np.array([0.0, 1.0, 0.0])
    same = False  # b_k is the previous solve's
    for k in range(k_start, N):
        if same and k > k_last and basis[0] == Fb[k, 0] and basis[1] == Fb[k, 1] and basis[2] == Fb[k, 2]:
            return -1
        Fb[k, :] = basis
        x = b[k]
        vlo[0], vhi[0] = x, x
        vlo[1], vhi[1] = lo[k + 1], min(hi[k + 1], BIG)
        vlo[2], vhi[2] = -BIG, BIG
        st = lp3(G[k], h[k], R, c, vlo, vhi, basis, v, _TOL)
        if st != OPTIMAL:  # x is in K_k up to rounding: accept a little more
            basis[0] = -1
            st = lp3(G[k], h[k], R, c, vlo, vhi, basis, v, 1e3 * _TOL)
            if st != OPTIMAL:
                return k
        y = min(max(v[1], lo[k + 1]), hi[k + 1])
        z_hi, z_lo = np.inf, -np.inf  # a+ for (x, y): the largest the rows allow
        for i in range(R):
            p = G[k, i, 2]
            rest = h[k, i] - G[k, i, 0] * x - G[k, i, 1] * y
            if p > 1e-13:
                z_hi = min(z_hi, rest / p)
            elif p < -1e-13:
                z_lo = max(z_lo, rest / p)
        z = z_hi if (z_hi >= z_lo and z_hi < np.inf) else v[2]
        same = y == b[k + 1]
        b[k + 1] = y
        ap[k] = z
        am[k] = (y - x) / ds[k] - z
    return -1


class _Passes:
    """The arrays of the last stage passes on a grid (kept in the workspace), for a re-solve
    whose rows moved on some stages only (the predicted back-off, tot.solvers.predict): the
    stage rows, the sets, the profile and the LP bases entering every stage. The passes run from
    the last moved stage down and from the first changed set on, each until it meets the
    previous solve again; every number is what the full passes give (the same LPs from the
    same bases)."""

    def __init__(self, G, h):
        N = h.shape[0]
        self.G, self.h = np.empty_like(G), np.empty_like(h)
        self.ends = None  # (ds, x_cap, b1, b1_hi, mvc_b0) of the kept passes; None: none kept
        self.lo, self.hi, self.b = np.empty(N + 1), np.empty(N + 1), np.empty(N + 1)
        self.ap, self.am = np.empty(N), np.empty(N)
        self.Bmax, self.Bmin, self.Fb = (np.empty((N + 1, 3), dtype=np.int64) for _ in range(3))

    def _window(self, G, h, ends):
        """(last, first) moved stage, (-1, N) if none, None if the kept passes do not apply."""
        old = self.ends
        if (old is None or old[2:] != ends[2:] or not np.array_equal(old[0], ends[0])
                or not np.array_equal(G, self.G)):
            return None
        moved = np.nonzero(np.any(h != self.h, axis=1) | (ends[1][:-1] != old[1][:-1]))[0]
        return (int(moved[-1]), int(moved[0])) if moved.size else (-1, h.shape[0])

    def backward(self, G, h, ds, x_cap, b1, b1_hi, mvc_b0):
        """(lo, hi, k_fail, status) of the backward pass (then :meth:`forward`)."""
        N = h.shape[0]
        ends = (ds, x_cap, b1, b1_hi, mvc_b0)
        window = self._window(G, h, ends)
        self.ends = None  # kept again once both passes succeed
        k_fail, status, k_same = -1, OPTIMAL, -1
        if window is not None and window[0] >= 0:
            k_fail, status, k_same = _backward_linear(G, h, x_cap, self.lo, self.hi, self.Bmax, self.Bmin, *window)
            if k_fail >= 0 or status != OPTIMAL:
                window = None
        if window is None:  # the full pass
            self.Bmax[:] = -1
            self.Bmin[:] = -1
            self.lo[N], self.hi[N] = b1, b1_hi
            window = (N - 1, -1)
            k_fail, status, k_same = _backward_linear(G, h, x_cap, self.lo, self.hi, self.Bmax, self.Bmin, *window)
        self._next = (ends, window, k_same)
        return self.lo, self.hi, k_fail, status

    def forward(self, G, h, ds, b0):
        """b (N + 1,), a+, a- (N,) of the greedy profile from b0, and the failed stage (-1)."""
        ends, (k_last, _), k_same = self._next
        N = h.shape[0]
        if k_last >= 0 or b0 != self.b[0]:  # (else nothing moved: the kept profile)
            if k_same < 0 or b0 != self.b[0]:  # from the start
                self.Fb[:] = -1
                self.b[0] = b0
                k_same, k_last = 0, N
            k_bad = _forward_linear(G, h, ds, self.lo, self.hi, self.b, self.ap, self.am, self.Fb, k_same, k_last)
            if k_bad >= 0:
                return self.b, self.ap, self.am, k_bad
        self.G[:] = G
        self.h[:] = h
        self.ends = (ds.copy(), ends[1].copy(), *ends[2:])
        return self.b.copy(), self.ap.copy(), self.am.copy(), -1


def first_infeasible(problem: Problem, grid: int, rows=None) -> tuple[float, str] | None:
    """Where a motion from the start state first fails, on the grid of the discrete problem
    (the reachable sets swept forward from s = 0): (s, why), or None if the end state is
    reachable (or the rows cannot be listed)."""
    s = grid_nodes(problem, int(grid))
    try:
        alpha, beta, gamma, ds, _ = rows if rows is not None else stage_rows(problem, s)
    except FacetLimitError:
        return None
    (b0, b0_hi), (b1, b1_hi) = end_sets(problem)
    lo, hi, k = _forward_sets(alpha, beta, gamma, ds, b0, min(b0_hi, BIG))
    if k >= 0:
        return float(s[k]), (f"from sdot_start = {problem.sdot_start:g} no admissible motion gets past "
                             f"s = {s[k]:.6g} (reachable sdot there [{np.sqrt(lo[k]):.6g}, {np.sqrt(hi[k]):.6g}]; "
                             "the tendons / limits cannot keep the path moving)")
    if b1_hi > b1:  # an end at rest: any b reached there will do
        return None
    if b1 > hi[-1] * (1 + 1e-9) + 1e-14:
        return 1.0, (f"sdot_end = {problem.sdot_end:g} cannot be reached: from the start the path speed "
                     f"at s = 1 is at most {np.sqrt(hi[-1]):.6g}")
    if b1 < lo[-1] * (1 - 1e-9) - 1e-14:
        return 1.0, (f"sdot_end = {problem.sdot_end:g} cannot be reached: the path cannot slow down to it, "
                     f"the path speed at s = 1 is at least {np.sqrt(lo[-1]):.6g}")
    return None


def linear_profile(s, b, a_plus, a_minus, **extra) -> Profile:
    """The Profile of scheme "linear" (a from a+ to a- on each segment)."""
    return Profile(s, b, a=a_plus, a_end=a_minus, **extra)


def add_error_estimate(prof: Profile, coarse_duration: float, n_coarse: int, n_fine: int, order: int = 1) -> None:
    """duration_error_estimate (the fine duration's excess over the continuous optimum, from the
    fit T(N) = T* + c / N^order through N_coarse and N_fine) and duration_extrapolated (T*)."""
    prof.extra.update(_estimate_keys(prof, coarse_duration, n_coarse, n_fine, order))


def _estimate_keys(prof: Profile, coarse_duration: float, n_coarse: int, n_fine: int, order: int) -> dict:
    T = float(prof.time[-1]) if prof.time is not None else prof.duration
    est = error_estimate(T, coarse_duration, n_coarse, n_fine, order)
    return {"duration_error_estimate": float(est), "duration_extrapolated": float(T - est)}


def sweep_profile(problem: Problem, grid: int, error_estimate: bool = True, scheme: str = "linear",
                  predict: bool = False) -> Profile:
    """The discrete optimum on N = grid segments by ``scheme`` ("linear": a linear on each
    segment, second order, the default; "constant": constant a, first order, the scheme of
    toppra and of earlier versions); with ``error_estimate`` also on N/2, for
    duration_error_estimate (Richardson with the scheme's order: T(N) - T* ~ c / N^order);
    ``predict`` (scheme "linear"): the rows moved in where the certificate's excess between the
    nodes is predicted (tot.solvers.predict)."""
    check_scheme(scheme)
    grid = int(grid)
    if scheme == "linear":
        problem.require_path()
        s = grid_nodes(problem, grid)
        can = linear_canonical(problem, s)
        if predict:
            from .predict import tightened

            prof, can, info = tightened(problem, can, s, lambda c: solve_linear(problem, s, c), workspace(problem))
            prof.extra.update(info)
        else:
            prof = solve_linear(problem, s, can)
        prof.time = prof.times()  # the representation's own times, once (finish reuses them)
        prof.rows = can  # for estimate() (not part of the Result)
    else:
        prof = solve_grid(problem, grid, scheme)
    if error_estimate:
        prof.extra.update(estimate(problem, grid, prof, scheme))
    return prof


def estimate(problem: Problem, grid: int, prof: Profile, scheme: str = "linear") -> dict:
    """duration_error_estimate and duration_extrapolated of the fine profile ``prof`` of
    :func:`sweep_profile` from the same discrete problem on N/2 ({} below N = 4 or if N/2
    fails): scheme "linear" with N even takes every other node (the coarse grid's nodes and
    midpoints are the fine nodes, whose rows and MVC are known)."""
    if grid < 4:
        return {}
    try:
        can = getattr(prof, "rows", None)
        if scheme == "linear" and grid % 2 == 0 and can is not None:
            ws = workspace(problem)
            if ws.get(("coarse", grid), (None,))[0] is not can:  # (the problem's own rows: kept)
                half = can.take(slice(None, None, 2))
                ws[("coarse", grid)] = (can, Canonical(*(np.ascontiguousarray(x) for x in
                                                         (half.s, half.A, half.B, half.C, half.b_max)), half.labels))
            coarse = solve_linear(problem, prof.s[::2], ws[("coarse", grid)][1], prof.mvc_b[::2])
        else:
            coarse = solve_grid(problem, grid // 2, scheme)
    except TotError:
        return {}
    return _estimate_keys(prof, coarse.duration, grid // 2, grid, ORDER[scheme])


def solve_grid(problem: Problem, N: int, scheme: str = "linear") -> Profile:
    """The discrete optimum on N uniform segments by ``scheme``."""
    problem.require_path()
    s = grid_nodes(problem, N)
    if scheme == "linear":
        return solve_linear(problem, s)
    alpha, beta, gamma, ds, (An, Bn, Cn, bmax_n) = stage_rows(problem, s)
    (b0, b0_hi), (b1, b1_hi) = end_sets(problem)
    mvc_b = check_rest(Canonical(s, An, Bn, Cn, bmax_n, ()))
    lo, hi, k_fail = _backward(alpha, beta, gamma, ds, b1, min(b1_hi, mvc_b[-1], BIG))
    b0 = min(hi[0], mvc_b[0]) if b0_hi > b0 and k_fail < 0 else b0  # free at an end at rest: the largest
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
    return Profile(s, b, a=a, mvc_b=mvc_b, scheme="constant")

def solve_linear(problem: Problem, s: np.ndarray, can=None, mvc_b=None) -> Profile:
    """Scheme "linear" on the nodes s (``can``: their rows by :func:`linear_canonical`,
    ``mvc_b``: the MVC at the nodes, if known)."""
    N = len(s) - 1
    G, h, ds, (An, Bn, Cn, bmax_n) = stage_rows_linear(problem, s, can)
    (b0, b0_hi), (b1, b1_hi) = end_sets(problem)
    ws = workspace(problem)
    if mvc_b is None:
        if ws.get(("mvc", N), (None,))[0] is not can or can is None:  # (kept for the problem's own rows)
            ws[("mvc", N)] = (can, check_rest(Canonical(s, An, Bn, Cn, bmax_n, ())))
        mvc_b = ws[("mvc", N)][1].copy()  # (N + 1,): the Profile owns its array
    x_cap = np.where(np.isfinite(bmax_n), bmax_n, np.inf)
    b_end_hi = min(b1_hi, mvc_b[-1], BIG)
    own = ws.get(("canonical", N + 1, float(s[0]), float(s[-1])), (None, None))[1] is can  # the problem's own
    passes = ws.get(("passes", N, G.shape[1], own))  # rows and moved rows kept apart: a repeated solve()
    if passes is None:  # re-runs no pass for the former, and only the last moves for the latter
        passes = ws[("passes", N, G.shape[1], own)] = _Passes(G, h)
    lo, hi, k_fail, status = passes.backward(G, h, ds, x_cap, b1, b_end_hi, mvc_b[0])
    b0 = min(hi[0], mvc_b[0], BIG) if b0_hi > b0 and k_fail < 0 else b0  # free at an end at rest: the largest
    if status not in (OPTIMAL, INFEASIBLE):
        raise TotError(f"reachability: the stage LP at s = {s[k_fail]:.6g} did not converge")
    inside = k_fail < 0 and lo[0] - 1e-12 <= b0 <= hi[0] * (1 + 1e-12) + 1e-14
    if not inside:
        where = first_infeasible(problem, N)  # diagnosis on the constant scheme's grid
        if where is not None:
            raise InfeasibleError(f"reachability: {where[1]}", s=where[0])
    if k_fail >= 0:
        raise InfeasibleError(f"no admissible motion reaches the end from s = {s[k_fail]:.6g} "
                              "(controllable set empty)", s=float(s[k_fail]))
    if not inside:
        raise InfeasibleError(f"start speed sdot = {np.sqrt(b0):.6g} is outside the controllable "
                              f"set [{np.sqrt(lo[0]):.6g}, {np.sqrt(hi[0]):.6g}] at s = 0", s=0.0)
    b, ap, am, k_bad = passes.forward(G, h, ds, min(max(b0, lo[0]), hi[0]))
    if k_bad >= 0:
        raise TotError(f"reachability: the forward pass found no admissible step at s = {s[k_bad]:.6g} "
                       "(rounding inside a controllable set)")
    return linear_profile(s, b, ap, am, mvc_b=mvc_b, scheme="linear")

