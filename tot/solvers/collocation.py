"""Direct transcription in s with b = sdot^2, a = sddot (CasADi + IPOPT).

Grid s_0 < ... < s_N; the discrete problem of the grid schemes (tot.constraints.discretization),
the same one reachability solves exactly.

scheme "linear" (default, second order): variables b_k (nodes), a+_k (segments: a at the start,
a linear on the segment, a- = (b_k+1 - b_k) / ds - a+ at its end), tension variables by mode:

    duration = sum_k ds_k int_0^1 dw / sqrt(b(w))      b(w) = (1 - w^2) b_k + w^2 b_k+1 + 2 ds w (1 - w) a+
             (Gauss-Legendre in w, tot.constraints.discretization.time_nodes; convex: b(w) is
             linear in the variables and 1 / sqrt is convex)
    at the start, midpoint and end of every segment the rows below with a(w), b(w) of the scheme
    (linear in b_k, b_k+1, a+_k), b(w) <= b_max(s) and b(1/2) >= 0.

scheme "constant" (first order): variables b_k, a_k, v_k = sdot_k and the tension variables:

    b_{k+1} - b_k = 2 a_k ds_k                      (constant a on each segment)
    duration = sum_k 2 ds_k / (v_k + v_{k+1}),       v_k^2 <= b_k, v_k >= 0   (convex)
    at the start, midpoint and end of every segment k (b there is linear in b_k, b_k+1):
      free           G_j t = m_j a_k + c_j b_j + g_j,     lo <= t <= hi        (t variables)
      minmax         lo <= G_pinv_j tau + G_perp_j eta <= hi                 (eta variables;
                     where G_j drops rank: U_0^T tau = U_0^T G t_c and the facets of the flat
                     zonotope in the range instead, tot.constraints.rows.flat_zonotope)
      least_squares  A_j a_k + B_j b_j + C_j <= 0                           (Corollary 2 rows)
    joint limits as canonical rows, b_j <= b_max(s_j).

Enforcing three points per segment makes the returned trajectory feasible at every node from both
sides and between nodes up to O(ds^2 / 32). The NLP is convex; IPOPT solves it from a small
positive b or from a warm start (reachability's solution of the same discrete problem).
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ..constraints import canonical, check_rank, check_rest, mvc, segment_points, three_point
from ..constraints.rows import deficient, flat_zonotope
from ..feasibility import rank_scale
from ..constraints.discretization import ORDER, check_scheme, grid_nodes, linear_point, time_nodes
from ..errors import InfeasibleError, TotError
from ..problem import Problem
from .base import Profile, Solver, end_sets, register

MAX_ITER = 1000  # IPOPT iterations over all lazy rounds (the shipped problems need < 100)
MAX_TIME = 300.0  # s of IPOPT wall time over all rounds
# scheme "linear": IPOPT's objective scaling; measured on the shipped problems at N = 1000 it puts
# the duration within 2e-10 of the discrete optimum (1e-7 .. 4e-6 above it unscaled, at tol 1e-9)
OBJ_SCALING = 1e3
# A warm start (reachability's optimum of the same discrete problem) lies on many rows at once
# (about three per segment). IPOPT's default start pushes it into the interior by 1e-2
# (bound_push, slack_bound_push) with bound multipliers 1: far from feasible and far from
# central, it then needs ~30 iterations, the count jumping with N (28, 32, 46, 31, 30 at
# N = 1000 .. 20000 on robot6). Instead the warm start is shrunk towards rest,
# (b, a) -> (1 - WARM_SHRINK) (b, a): strictly inside every row whose bound is not 0 (the rows are
# linear in (a, b) and hold at rest); IPOPT keeps it where it is and starts its multipliers
# central for a small barrier parameter (WARM_IPOPT). Measured at N = 1000 on every shipped problem:
# the same or fewer iterations except allocation "minmax" (its eta variables start at 0, not at
# the warm start: 53 -> 93 .. 194 -> 211 iterations), which keeps IPOPT's default start, as does
# scheme "constant" (mixed there: 22 -> 19, 15 -> 28, 18 -> 10, 29 -> 30 iterations).
WARM_SHRINK = 1e-4
WARM_IPOPT = {"bound_push": 1e-8, "bound_frac": 1e-8, "slack_bound_push": 1e-8, "slack_bound_frac": 1e-8,
              "bound_mult_init_method": "mu-based", "mu_init": 1e-4}


class _Rows:
    """Accumulates sparse linear rows lb <= A x <= ub (avoids hand-kept parallel lists)."""

    def __init__(self, nx: int):
        self.nx = nx
        self.blocks: list[tuple[sp.spmatrix, np.ndarray, np.ndarray]] = []

    def add(self, terms, nrows, lb, ub):
        """terms: (rows, cols, vals) triples that together form one block of ``nrows`` rows."""
        rows = np.concatenate([np.ravel(t[0]) for t in terms])
        cols = np.concatenate([np.ravel(t[1]) for t in terms])
        vals = np.concatenate([np.ravel(t[2]) for t in terms])
        A = sp.coo_matrix((vals, (rows, cols)), shape=(nrows, self.nx))
        self.blocks.append((A, np.broadcast_to(lb, (nrows,)).astype(float), np.broadcast_to(ub, (nrows,)).astype(float)))

    def stack(self):
        A = sp.vstack([b[0] for b in self.blocks]).tocsc()
        return A, np.concatenate([b[1] for b in self.blocks]), np.concatenate([b[2] for b in self.blocks])


def _ab_term(rr, a_col, b0_col, b1_col, w, A, B, ds=None):
    """Entries of A a + B b(w) on rows rr (E, R) in the columns (a_k, b_k, b_k+1) (each (E,));
    scheme "linear" (``ds`` (E,) given): a_col is a+_k and a(w), b(w) those of linear_point."""
    col = [np.broadcast_to(x[:, None], rr.shape) for x in (a_col, b0_col, b1_col)]
    if ds is None:
        vals = three_point(A, B, w)
    else:
        ca_, cb_ = linear_point(w[:, None], ds[:, None])  # on (b_k, b_k+1, a+)
        vals = (A * ca_[2] + B * cb_[2], A * ca_[0] + B * cb_[0], A * ca_[1] + B * cb_[1])
    return np.stack([rr, rr, rr], -1), np.stack(col, -1), np.stack(np.broadcast_arrays(*vals), -1)


def _dm(A: sp.csc_matrix) -> ca.DM:
    A = A.tocsc()
    A.sort_indices()
    return ca.DM(ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist()), A.data.tolist())


@register
class CollocationSolver(Solver):
    name = "collocation"
    backoff = True  # enforces its rows at three points per segment: tot.solvers.base back-off

    def profile(self, problem: Problem, grid: int, warm_start: Profile | str | None = "auto",
                tol: float = 1e-9, print_level: int = 0, max_iter: int = MAX_ITER,
                max_time: float = MAX_TIME, scheme: str = "linear", ipopt_options: dict | None = None, **_):
        """The discrete optimum of ``scheme`` ("linear", second order, default; "constant").
        ``ipopt_options``: further IPOPT options by name (they override tot's, e.g.
        {"obj_scaling_factor": 1e4})."""
        problem.require_path()
        linear = check_scheme(scheme) == "linear"
        N = int(grid)
        s = grid_nodes(problem, N)
        ds = np.diff(s)
        mode = problem.allocation
        n, m = problem.model.n, problem.model.m
        tendon_vars = problem.has_tendons and mode in ("free", "minmax")
        flat = np.zeros(0, dtype=int)  # minmax: evaluation points where G drops rank
        # evaluation points: start, midpoint and end of every segment, all with the segment's a;
        # b there is w0 b_k + w1 b_{k+1} (exact: b is linear in s when a is constant)
        K, E = N + 1, 3 * N
        fine, idx, seg, w1 = segment_points(s)
        c_fine = problem.coeffs(fine)
        can_fine = canonical(problem, c_fine, tendons=not tendon_vars)  # rows in (a, b)
        nodes = np.arange(0, 2 * N + 1, 2)
        c, can = c_fine.take(nodes), can_fine.take(nodes)
        if tendon_vars:
            check_rank(c_fine)
        else:
            check_rest(can)
        ce, ca_e = c_fine.take(idx), can_fine.take(idx)
        # columns: b (K), then v (K, constant scheme only), a (N: a_k, or a+_k), tensions
        ib = 0
        iv = K
        ia = K if linear else 2 * K
        it = ia + N
        if tendon_vars:
            lo, hi = problem.tension_box_at(ce.s)  # (E, m): the box, locally backed off
            if mode == "free":
                p = m
            else:
                P = np.linalg.pinv(ce.G)  # (E, m, n)
                _, _, Vt = np.linalg.svd(ce.G)  # null-space basis: rows n.. of Vt
                G_perp = np.transpose(Vt[:, n:, :], (0, 2, 1))  # (E, m, m-n)
                p = m - n
                # where G drops rank (null space wider than m - n) these rows are inert and the
                # flat zonotope's rows (tot.constraints.rows) bound tau instead
                rank_sc = rank_scale(problem)  # None: full row rank on the whole path
                if rank_sc is not None:
                    flat = np.flatnonzero(deficient(ce.G, rank_sc))
                    P[flat], G_perp[flat] = 0.0, 0.0
        else:
            p = 0
        nx = it + E * p
        rows = _Rows(nx)
        e = np.arange(E)

        def ab(rr, A, B):
            return _ab_term(rr, ia + seg, ib + seg, ib + seg + 1, w1, A, B, ds[seg] if linear else None)

        r = np.arange(N)
        if not linear:  # dynamics of b: b_{k+1} - b_k - 2 ds a_k = 0
            rows.add([(np.repeat(r, 3), np.stack([ib + r + 1, ib + r, ia + r], 1),
                       np.stack([np.ones(N), -np.ones(N), -2 * ds], 1))], N, 0.0, 0.0)
        else:  # b(1/2) >= 0 (as reachability)
            cb = np.broadcast_arrays(*linear_point(0.5, ds)[1])
            rows.add([(np.repeat(r, 3), np.stack([ib + r, ib + r + 1, ia + r], 1), np.stack(cb, 1))],
                     N, 0.0, np.inf)
        vel = np.isfinite(ca_e.b_max)
        if np.any(vel):  # b <= b_max between the nodes too (the nodes are variable bounds)
            ev = e[vel]
            rr = np.arange(len(ev))
            if linear:
                cb = np.broadcast_arrays(*linear_point(w1[ev], ds[seg[ev]])[1])
                rows.add([(np.stack([rr, rr, rr], -1), np.stack([ib + seg[ev], ib + seg[ev] + 1, ia + seg[ev]], -1),
                           np.stack(cb, -1))], len(ev), -np.inf, ca_e.b_max[ev])
            else:
                rows.add([(np.stack([rr, rr], -1), np.stack([ib + seg[ev], ib + seg[ev] + 1], -1),
                           np.stack([1.0 - w1[ev], w1[ev]], -1))], len(ev), -np.inf, ca_e.b_max[ev])
        if ca_e.A.shape[1]:  # canonical rows A a + B b <= -C
            R = ca_e.A.shape[1]
            rows.add([ab(e[:, None] * R + np.arange(R)[None, :], ca_e.A, ca_e.B)], E * R, -np.inf, -ca_e.C.ravel())
        if tendon_vars and mode == "free":
            # G_e t_e - m_e a - c_e b = g_e   (n rows per e)
            rr = e[:, None] * n + np.arange(n)[None, :]  # (E, n)
            tcols = it + e[:, None] * m + np.arange(m)[None, :]  # (E, m)
            rows.add([(np.broadcast_to(rr[:, :, None], (E, n, m)), np.broadcast_to(tcols[:, None, :], (E, n, m)),
                       ce.G), ab(rr, -ce.m_s, -ce.c_s)], E * n, ce.g_s.ravel(), ce.g_s.ravel())
        elif tendon_vars:
            # lo - P g <= P m a + P c b + G_perp eta <= hi - P g   (m rows per e)
            Pm = np.einsum("kmn,kn->km", P, ce.m_s)
            Pc = np.einsum("kmn,kn->km", P, ce.c_s)
            Pg = np.einsum("kmn,kn->km", P, ce.g_s)
            rr = e[:, None] * m + np.arange(m)[None, :]
            terms = [ab(rr, Pm, Pc)]
            if p:
                ecols = it + e[:, None] * p + np.arange(p)[None, :]
                terms.append((np.broadcast_to(rr[:, :, None], (E, m, p)),
                              np.broadcast_to(ecols[:, None, :], (E, m, p)), G_perp))
            lb, ub = lo - Pg, hi - Pg
            lb[flat], ub[flat] = -np.inf, np.inf
            rows.add(terms, E * m, lb.ravel(), ub.ravel())
            if len(flat):  # the flat zonotope: U_0^T tau = e as equality rows, W tau <= h
                for k in flat:
                    U0t, ev, W, hw = flat_zonotope(ce.G[k], lo[k], hi[k], scale=rank_sc)
                    X = np.concatenate([U0t, W]) @ np.stack([ce.m_s[k], ce.c_s[k], ce.g_s[k]], axis=1)  # (R, 3)
                    R, q = len(X), len(ev)
                    sk = np.full(1, seg[k])
                    rows.add([_ab_term(np.arange(R)[None, :], ia + sk, ib + sk, ib + sk + 1, w1[[k]],
                                       X[None, :, 0], X[None, :, 1], ds[sk] if linear else None)], R,
                             np.r_[ev - X[:q, 2], np.full(R - q, -np.inf)], np.r_[ev, hw] - X[:, 2])

        Alin, lbg_lin, ubg_lin = rows.stack()

        lbx = np.full(nx, -np.inf)
        ubx = np.full(nx, np.inf)
        lbx[ib:ib + K] = 0.0
        ubx[ib:ib + K] = np.where(np.isfinite(can.b_max), can.b_max, np.inf)
        (b0, b0_hi), (b1, b1_hi) = end_sets(problem)  # b free in [0, b_max] at an end at rest
        lbx[ib], ubx[ib] = b0, min(b0_hi, ubx[ib])
        lbx[ib + N], ubx[ib + N] = b1, min(b1_hi, ubx[ib + N])
        if not linear:
            lbx[iv:iv + K] = 0.0
            lbx[iv], ubx[iv] = np.sqrt(lbx[ib]), np.sqrt(ubx[ib])
            lbx[iv + N], ubx[iv + N] = np.sqrt(lbx[ib + N]), np.sqrt(ubx[ib + N])
        if tendon_vars and mode == "free":
            lbx[it:] = lo.ravel()
            ubx[it:] = hi.ravel()
        elif tendon_vars and p and len(flat):  # eta of the points with flat rows: in no row, fixed
            cols = (it + flat[:, None] * p + np.arange(p)[None, :]).ravel()
            lbx[cols], ubx[cols] = 0.0, 0.0

        if warm_start == "auto":
            warm_start = _fast_start(problem, N, scheme)
        x0 = np.zeros(nx)
        if warm_start is not None:
            bw = np.interp(s, warm_start.s, warm_start.b)
        else:
            bw = np.full(K, 1e-2)
            cap = ubx[ib:ib + K]
            bw = np.minimum(bw, 0.5 * np.where(np.isfinite(cap), cap, 1.0))
        bw[0] = b0 if b0_hi == b0 else min(bw[1], ubx[ib])
        bw[-1] = b1 if b1_hi == b1 else min(bw[-2], ubx[ib + N])
        x0[ib:ib + K] = bw
        x0[ia:ia + N] = np.diff(bw) / (2 * ds)
        same_grid = warm_start is not None and len(warm_start.s) == K and np.allclose(warm_start.s, s)
        if linear and same_grid:
            x0[ia:ia + N] = warm_start.a  # a+ of the same grid
        if not linear:
            x0[iv:iv + K] = np.sqrt(np.maximum(bw, 1e-8))
            x0[iv], x0[iv + N] = np.sqrt(bw[0]), np.sqrt(bw[-1])
        objective = _objective_linear(s, b0_hi, b1_hi, ib, ia, nx) if linear else _objective_constant(ds, ib, iv, K, nx)
        if tendon_vars and mode == "free":
            x0[it:] = (0.5 * (lo + hi)).ravel()

        # Inequality rows enter lazily when a warm start is known: first those near-active there,
        # then any the solution violates, until none does (the optimum of the relaxed convex NLP
        # that satisfies every row is the optimum of the full NLP).
        lazy = lbg_lin < ubg_lin
        active = ~lazy | _near_active(Alin, lbg_lin, ubg_lin, x0, by_value=linear) if warm_start is not None else np.ones_like(lazy)
        if len(flat):  # minmax through a rank drop: the relaxed NLP ran off (T -> 0) in tests; all rows
            active[:] = True
        interior = same_grid and linear and not (tendon_vars and mode == "minmax")
        if interior:  # strictly inside: see WARM_SHRINK (fixed end values kept)
            x0[:it] *= 1.0 - WARM_SHRINK
            x0[ib] = b0 if b0_hi == b0 else x0[ib]  # fixed end values kept
            x0[ib + N] = b1 if b1_hi == b1 else x0[ib + N]
        opts = {"ipopt.print_level": print_level, "print_time": False, "ipopt.sb": "yes",
                "ipopt.tol": tol, "ipopt.max_iter": int(max_iter), "ipopt.mu_strategy": "adaptive",
                "ipopt.constr_viol_tol": 1e-9, "ipopt.bound_relax_factor": 1e-10}
        if linear:  # T in seconds is small against the rows' scale: without this IPOPT stops
            opts["ipopt.obj_scaling_factor"] = OBJ_SCALING  # 1e-7 .. 4e-6 above the optimum
        if interior:  # start at the (shrunk, strictly interior) warm start, central
            opts.update({f"ipopt.{k}": v for k, v in WARM_IPOPT.items()})
        opts.update({f"ipopt.{k}": v for k, v in (ipopt_options or {}).items()})
        iters, rounds = 0, 0
        t_start = time.perf_counter()
        while True:
            rounds += 1
            opts["ipopt.max_iter"] = max(int(max_iter) - iters, 1)  # caps for all rounds together
            opts["ipopt.max_wall_time"] = max(float(max_time) - (time.perf_counter() - t_start), 1e-3)
            xs, stats = _ipopt(Alin[active], lbg_lin[active], ubg_lin[active], objective, nx,
                               x0, lbx, ubx, opts)
            it_k = int(stats.get("iter_count", 0) or 0)
            iters += it_k if 0 <= it_k < 10**6 else 0  # undefined when IPOPT stops before iterating
            status = stats.get("return_status", "")
            if not stats.get("success", False):
                break
            r = Alin @ xs
            scale = 1e-8 * (1.0 + np.abs(np.where(np.isfinite(ubg_lin), ubg_lin, 0.0)))
            viol = (r - ubg_lin > scale) | (lbg_lin - r > scale)
            if not np.any(viol & ~active) or rounds >= 8:
                break
            active |= viol | _near_active(Alin, lbg_lin, ubg_lin, xs, by_value=linear)
            x0 = xs
        if not stats.get("success", False):
            if status in ("Maximum_Iterations_Exceeded", "Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded"):
                cap = (f"iteration cap ({int(max_iter)} iterations)" if "Iterations" in status
                       else f"time cap ({float(max_time):g} s)")
                raise TotError(f"collocation: IPOPT stopped at its {cap} without converging ({status}, "
                               f"{iters} iterations, {time.perf_counter() - t_start:.3g} s); raise max_iter / "
                               "max_time or use the reachability solver")
            if "Infeasible" in status:
                from .stages import first_infeasible

                where = first_infeasible(problem, N)
                if where is not None:
                    raise InfeasibleError(f"collocation: IPOPT reports the problem infeasible ({status}); "
                                          f"{where[1]}", s=where[0])
                s_bad = _locate_infeasible(problem, c, can, tendon_vars)
                raise InfeasibleError(f"collocation: IPOPT reports the problem infeasible ({status})"
                                      + (f"; no admissible tensions at rest at s = {s_bad:.6g}" if s_bad is not None else ""),
                                      s=s_bad)
            raise TotError(f"collocation: IPOPT failed ({status}) after {iters} iterations")
        bs = xs[ib:ib + K]
        a = xs[ia:ia + N]
        mvc_b = mvc(can) if not tendon_vars else None
        diag = dict(mvc_b=mvc_b, ipopt_iterations=iters, ipopt_status=status, ipopt_rounds=rounds,
                    rows_used=int(np.sum(active)), rows_total=int(active.size),
                    warm_started=warm_start is not None, scheme=scheme)
        if linear:
            from .stages import linear_profile

            prof = linear_profile(s, bs, a, (bs[1:] - bs[:-1]) / ds - a, **diag)
        else:
            prof = Profile(s, bs, a=a, **diag)
        # error estimate from N/2: the same discrete problem, solved fast by reachability where it
        # can pose it (explicit rows)
        coarse = _fast_start(problem, N // 2, scheme) if N >= 4 else None
        if coarse is not None:
            from .stages import add_error_estimate

            add_error_estimate(prof, coarse.duration, N // 2, N, ORDER[scheme])
        return prof


def _objective_constant(ds, ib, iv, K, nx):
    """Scheme "constant": J(x) = sum 2 ds / (v_k + v_k+1) and the rows v^2 - b <= 0 (convex)."""
    def build(x):
        b, v = x[ib:ib + K], x[iv:iv + K]
        return ca.sum1(2 * ca.DM(ds) / (v[:-1] + v[1:])), v**2 - b, np.full(K, -np.inf), np.zeros(K)

    return build


def _objective_linear(s, b0, b1, ib, ia, nx):
    """Scheme "linear": J(x) = sum_k ds_k sum_j W_j / sqrt(b_k(w_j)), b_k(w) linear in x (a sparse
    matrix L of the quadrature points' b), nodes by time_nodes (from the rest end on a first /
    last segment that starts / ends at rest)."""
    N = len(s) - 1
    ds = np.diff(s)
    nodes = time_nodes()
    case = ["inner"] * N
    if b0 <= 0:
        case[0] = "rest_start"
    if b1 <= 0:
        case[-1] = "rest_end"
    w = np.stack([nodes[c][0] for c in case])  # (N, n)
    W = np.stack([nodes[c][1] for c in case]) * ds[:, None]
    n = w.shape[1]
    cb = np.broadcast_arrays(*linear_point(w, ds[:, None])[1])
    k = np.arange(N)[:, None] + np.zeros((1, n), dtype=int)
    rows = np.arange(N * n).reshape(N, n)
    L = sp.coo_matrix((np.concatenate([c.ravel() for c in cb]),
                       (np.tile(rows.ravel(), 3), np.concatenate([(ib + k).ravel(), (ib + k + 1).ravel(), (ia + k).ravel()]))),
                      shape=(N * n, nx))
    Ldm, Wdm = _dm(L), ca.DM(W.ravel())

    def build(x):
        return ca.dot(Wdm, 1 / ca.sqrt(Ldm @ x)), ca.MX(0, 1), np.zeros(0), np.zeros(0)

    return build


def _ipopt(A, lbg_lin, ubg_lin, objective, nx, x0, lbx, ubx, opts):
    """One IPOPT solve of: min J(x)  s.t.  lbg <= A x <= ubg, the objective's own rows, bounds.
    MX keeps the sparse constant matrix as one node: its Jacobian is the matrix itself."""
    x = ca.MX.sym("x", nx)
    J, g_obj, lb_obj, ub_obj = objective(x)
    Adm = _dm(A)
    g = ca.vertcat(Adm @ x, g_obj)
    lbg = np.concatenate([lbg_lin, lb_obj])
    ubg = np.concatenate([ubg_lin, ub_obj])
    if g_obj.numel() == 0:  # the Jacobian is the constant matrix itself: handed over, not derived
        p = ca.MX.sym("p", 0)
        opts = dict(opts, jac_g=ca.Function("nlp_jac_g", [x, p], [g, Adm], ["x", "p"], ["g", "jac_g_x"]))
    solver = ca.nlpsol("collocation", "ipopt", {"x": x, "f": J, "g": g}, opts)
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    return np.asarray(sol["x"]).ravel(), solver.stats()


def _near_active(A, lbg, ubg, x, frac: float = 0.05, by_value: bool = False) -> np.ndarray:
    """Rows whose slack at x is within ``frac`` of their size |A| |x| + |bound| (``by_value``:
    |A x| + |bound|, for scheme "linear", whose rows hold a = (b_k+1 - b_k) / ds: |A| |x| is
    then ~ b / ds, far larger than the row's value)."""
    r = A @ x
    size = np.abs(r) if by_value else abs(A) @ np.abs(x)
    up = np.where(np.isfinite(ubg), ubg, np.inf)
    lo = np.where(np.isfinite(lbg), lbg, -np.inf)
    slack = np.minimum(up - r, r - lo)
    return slack <= frac * (size + np.abs(np.where(np.isfinite(up), up, 0.0))) + 1e-9


def _fast_start(problem: Problem, N: int, scheme: str = "linear") -> Profile | None:
    """The sweeps' solution of the same discrete problem (tot.solvers.stages), if it can be had
    (explicit rows)."""
    from importlib.util import find_spec

    if find_spec("numba") is None:
        return None
    from .stages import sweep_profile

    try:
        return sweep_profile(problem, N, error_estimate=False, scheme=scheme)
    except TotError:  # infeasible or not representable: collocation diagnoses on its own
        return None


def _locate_infeasible(problem, c, can, tendon_vars) -> float | None:
    """First grid s where no admissible tensions hold the path at rest (b = 0, a = 0)."""
    if not tendon_vars:
        b = mvc(can)
        return float(can.s[int(np.argmax(b < 0))]) if np.any(b < 0) else None
    from scipy.optimize import linprog

    lo, hi = problem.tension_box()
    for k in range(len(c.s)):
        res = linprog(np.zeros(problem.model.m), A_eq=c.G[k], b_eq=c.g_s[k], bounds=list(zip(lo, hi)),
                      method="highs")
        if res.status != 0:
            return float(c.s[k])
    return None
