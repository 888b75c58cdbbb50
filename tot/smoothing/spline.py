"""After Constantinescu & Croft 2000 (the paper's [3], which splines sdot(s)): b(s) = sdot^2 as a
C2 cubic spline (why b and not sdot: docs/smoothing.md).

Decision variables: the K + 2 coefficients c of a clamped cubic B-spline beta on K knots, and
for free allocation the coefficients of z(s) (m of them per basis function, a plain cubic
spline in s). The phase-plane curve is

    b(s) = w(s) beta(sigma(s)),    w(s) = s^p0 (1 - s)^p1,    s = I_sigma(q0, q1)       (*)

with a fixed weight w that carries the behaviour at the ends and the spline variable sigma
(``EndMap``: the inverse of the regularized incomplete beta function, q = 2 / (2 - p), so that
s ~ sigma^q near an end, as s ~ t^q in time; see below). Then a = b'/2, j = sdot a' =
sqrt(b) b''/2 and every tension and rate of eq. 9 (tot.smoothing.rates) is a smooth function
of c (the basis derivatives in s by the chain rule, ``beta_basis``). Objective: the traversal time

    duration = int_0^1 ds / sqrt(b) = int_0^1 w^-1/2 beta^-1/2 ds,

by the product midpoint rule on the evaluation grid (the singular factor w^-1/2 integrated
exactly per cell by Gauss-Legendre after the substitution s = v^q that removes it; beta^-1/2
at the cell midpoint); the reported duration is Gauss-Legendre per cell of the returned spline.
Constraints on the evaluation grid, ``POINTS`` = 8 midpoints per knot interval (never only at
the knots) and both end points: tension box (with margin), |tdot_j| <= R_j,
|taudot_i| <= tau_rate_i, and the ordinary qdot, qddot, tau limits (least squares: the rows of
a tendon that mirror another's, t_k - mid = -(t_j - mid), are left out). IPOPT through CasADi
(nlpsol, MX with a sparse B-spline basis; MUMPS with AMD ordering).

Knots and continuation (default K = 80). The rate-bounded optimum alternates between rate
arcs (|tdot_j| = R_j) and box arcs (tdot_j = 0); at every switch tdot jumps, so b'' jumps,
which a C2 spline resolves only over a knot interval: the duration error is O(h^2) per switch
(measured: 0.35 % at K = 40 -> 80 with knots uniform in time). So K > 2 ``COARSE_KNOTS`` is
solved twice: a coarse solution at K/2 (one IPOPT solve, warm started from the bang-bang
profile, knots uniform in its time blended with ends-graded ones: ``time_knots``) places the K
knots by equidistributing time and the variation of the rates (``monitor_knots``): they gather
at the switches; the fine solve starts from the coarse solution. Where the certificate's 10x
resampling exceeds a rate bound (or the box) between evaluation points, the bounds there are
tightened and the NLP re-solved from the previous primal-dual point (``IPOPT_WARM``).

The curve (*), its end weight and the spline variable sigma: tot.smoothing.profile.
"""
from __future__ import annotations

import time as _time

import casadi as ca
import numpy as np

from ..result import Result, Status
from .common import (MAX_WALL_S, IPOPT_WARM, MUMPS_UNSCALED, RESAMPLE, ConstraintList, Setup, SmoothState, add_limit_rows, build_result,
                     evaluate, failed, limit_excess, limit_rows, worst_point)
from .profile import (POINTS, EndMap, SplineProfile, basis, beta_basis, cell_edges, cell_weights, end_exponents, eval_grid,
                      knots, monitor_knots, time_knots, weight)
from .rates import rate_coeffs

DEFAULT_KNOTS = 80
COARSE_KNOTS = 20  # K > 2 COARSE_KNOTS: continued from the solution at K // 2
WARM_MU = 1e-3  # IPOPT's mu_init when warm started from a smooth (coarser) solution


# ----------------------------------------------------------------------------- the NLP

def _mirrored_tendons(setup: Setup, rc) -> dict[int, int]:
    """{k: j} for tendons k > j whose box and rate rows are tendon j's with the opposite sign
    (least squares, e.g. t2 = f_y - t1 when the rows of G sum to zero): t_k - mid_k = -(t_j - mid_j)
    and tdot_k = -tdot_j at every point, with the same box half-width and rate bound. Their
    rows are left out of the NLP (duplicate active constraints only slow IPOPT down)."""
    m = setup.m
    half, mid = 0.5 * (setup.hi - setup.lo), 0.5 * (setup.hi + setup.lo)
    Pz = np.einsum("kij,j->ki", rc.P, setup.t_d)
    dPz = np.einsum("kij,j->ki", rc.dP, setup.t_d)
    cols = [np.c_[rc.Ta[:, j], rc.Tb[:, j], rc.Tg[:, j] + Pz[:, j] - mid[j], rc.dTa[:, j], rc.dTb[:, j],
                  rc.dTg[:, j] + dPz[:, j]] for j in range(m)]
    out = {}
    for k in range(m):
        for j in range(k):
            if j in out:
                continue
            same_bounds = abs(half[k] - half[j]) <= 1e-12 * half[j] and (
                setup.rate is None or abs(setup.rate[k] - setup.rate[j]) <= 1e-12 * setup.rate[j])
            scale = max(float(np.max(np.abs(cols[j]))), 1e-300)
            if same_bounds and np.max(np.abs(cols[k] + cols[j])) <= 1e-10 * scale:
                out[k] = j
                break
    return out


class _NLP:
    """min duration over the spline coefficients, built once in CasADi MX (sparse B-spline
    basis) with the tightening factors as parameters; bounds scaled to O(1).

    Constraint points: the cell midpoints of the evaluation grid and both end points, whose
    kinematics come from the end behaviour of (*) (limits, not 0 * inf forms)."""

    def __init__(self, setup: Setup, K: int, points: int):
        self.setup, self.K = setup, K
        problem = setup.problem
        self.p0, self.p1 = end_exponents(setup)
        s = eval_grid(K, points)
        self.s = s
        self.Wq = cell_weights(cell_edges(K, points), self.p0, self.p1)
        self.emap = EndMap(self.p0, self.p1)
        self.B = beta_basis(K, self.emap, s)
        self.Bz = basis(K, s)  # z(s) (free allocation): a plain cubic spline in s
        self.w = weight(s, self.p0, self.p1)
        self.rc = rate_coeffs(problem, np.r_[s, 0.0, 1.0])
        self.limits = limit_rows(problem, self.rc)  # the registry's limits at the constraint points
        self.nb = len(knots(K)) + 2
        self.beta_scale = 1.0
        self._solver = None

    def _ends(self, beta, s_end: float, p: float):
        """(b, sdot, a, j) at s = 0 or 1 as SX scalars from beta's coefficients."""
        sign = 1.0 if s_end == 0.0 else -1.0
        if p == 0:
            se = np.array([1e-12 if s_end == 0.0 else 1 - 1e-12])
            w, w1, w2 = (float(x[0]) for x in weight(se, self.p0, self.p1))
            Bk = [X[0] for X in beta_basis(self.K, self.emap, se)]
            be, be1, be2 = (ca.dot(ca.DM(Bk[k]), beta) for k in range(3))
            b = w * be
            sdot = ca.sqrt(b)
            return b, sdot, 0.5 * (w1 * be + w * be1), 0.5 * sdot * (w2 * be + 2 * w1 * be1 + w * be2)
        be = beta[0] if s_end == 0.0 else beta[-1]
        zero = 0 * be
        if p == 1:
            return zero, zero, 0.5 * sign * be, zero
        return zero, zero, zero, (2.0 / 9.0) * be ** 1.5

    def build(self, beta_scale: float, mu_init: float | None = None):
        """The NLP; ``mu_init``: IPOPT's initial barrier parameter for a start close to the
        optimum (a coarser smooth solution)."""
        import scipy.sparse as sp

        setup, rc, problem = self.setup, self.rc, self.setup.problem
        m, n, nb = setup.m, problem.model.n, self.nb
        self.beta_scale = beta_scale
        c = ca.MX.sym("c", nb)
        zc = ca.MX.sym("zc", nb, m) if (m and setup.free_allocation) else None
        x = c if zc is None else ca.vertcat(c, ca.vec(zc))
        Nc = len(self.s) + 2
        n_rates = (m if setup.rate is not None else 0) + (n if setup.tau_rate is not None else 0)
        rate_factor = ca.MX.sym("rate_factor", Nc, max(n_rates, 1))  # per point and bound: local tightening
        self.n_rates = n_rates
        col_r = iter(range(n_rates))
        shrink = ca.MX.sym("shrink", Nc, m)  # per point and tendon [N]: local tightening of the box
        margin = ca.MX.sym("margin", Nc, max(len(self.limits[3]), 1))  # per point and limit row: the same
        B0, B1, B2 = (ca.DM(sp.csc_matrix(np.where(np.abs(X) > 1e-300, X, 0.0))) for X in self.B)
        w, w1, w2 = (ca.DM(X) for X in self.w)
        coef = beta_scale * c
        beta, beta1, beta2 = B0 @ coef, B1 @ coef, B2 @ coef
        b = w * beta
        b1 = w1 * beta + w * beta1
        b2 = w2 * beta + 2 * w1 * beta1 + w * beta2
        sdot = ca.sqrt(b)
        a, j = 0.5 * b1, 0.5 * sdot * b2
        e0, e1 = self._ends(coef, 0.0, self.p0), self._ends(coef, 1.0, self.p1)
        b, sdot, a, j = (ca.vertcat(mid, x0, x1) for mid, x0, x1 in zip((b, sdot, a, j), e0, e1))
        g = ConstraintList()
        f = ca.dot(ca.DM(self.Wq), beta ** -0.5)
        # beta > 0 by positive B-spline coefficients (convex hull), as bounds on x: IPOPT keeps
        # them strictly feasible, so sqrt(b) is never evaluated at a negative b
        if problem.sdot_start > 0:
            g.add(coef[0], problem.sdot_start ** 2, problem.sdot_start ** 2)
        if problem.sdot_end > 0:
            g.add(coef[-1], problem.sdot_end ** 2, problem.sdot_end ** 2)
        if m:
            if zc is not None:
                self.z_scale = z_scale = float(np.max(setup.t_d))
                Bz0, Bz1 = (ca.DM(sp.csc_matrix(np.where(np.abs(X) > 1e-300, X, 0.0)))
                            for X in (basis(self.K, np.r_[self.s, 0.0, 1.0], k) for k in (0, 1)))  # sparse
                z, zs = z_scale * (Bz0 @ zc), z_scale * (Bz1 @ zc)
                if setup.fixed_start:
                    g.add(z_scale * zc[0, :].T, setup.t_start, setup.t_start)
                if setup.fixed_end:
                    g.add(z_scale * zc[-1, :].T, setup.t_end, setup.t_end)
            half = 0.5 * (setup.hi - setup.lo)
            mid = 0.5 * (setup.hi + setup.lo)
            mirror = _mirrored_tendons(setup, rc) if zc is None else {}
            for jj in range(m):
                col = lambda X: ca.DM(X[:, jj])  # noqa: E731
                if jj in mirror:  # the rows of tendon mirror[jj] with the opposite sign: the same constraints
                    next(col_r) if setup.rate is not None else None
                    continue
                kk = [k for k, v in mirror.items() if v == jj]  # tendons whose rows these rows also are
                sh = shrink[:, jj]
                rf = rate_factor[:, jj] if setup.rate is not None else None
                for k in kk:
                    sh = ca.fmax(sh, shrink[:, k])
                    if rf is not None:
                        rf = ca.fmin(rf, rate_factor[:, k])
                if zc is not None:
                    Pz = sum(ca.DM(rc.P[:, jj, i]) * z[:, i] for i in range(m))
                    dPz = sum(ca.DM(rc.dP[:, jj, i]) * z[:, i] for i in range(m))
                    Pzs = sum(ca.DM(rc.P[:, jj, i]) * zs[:, i] for i in range(m))
                else:
                    Pz = ca.DM(rc.P[:, jj, :] @ setup.t_d)
                    dPz = ca.DM(rc.dP[:, jj, :] @ setup.t_d)
                    Pzs = 0
                t = col(rc.Ta) * a + col(rc.Tb) * b + col(rc.Tg) + Pz
                g.add((t - mid[jj]) / (half[jj] - sh), -1, 1)
                if setup.rate is not None:
                    tdot = (col(rc.Ta) * j + sdot * (col(rc.dTa) * a + col(rc.dTb) * b + col(rc.dTg) + dPz + Pzs)
                            + 2 * sdot * a * col(rc.Tb))
                    next(col_r)
                    g.add(tdot / (rf * setup.rate[jj]), -1, 1)
        for i in range(n):
            col = lambda X: ca.DM(X[:, i])  # noqa: E731
            if setup.tau_rate is not None:
                taudot = col(rc.m_s) * j + sdot * (col(rc.dm_s) * a + col(rc.dc_s) * b + col(rc.dg_s)) \
                    + 2 * sdot * a * col(rc.c_s)
                g.add(taudot / (rate_factor[:, next(col_r)] * setup.tau_rate[i]), -1, 1)
        add_limit_rows(g, self.limits, a, b, lambda k: margin[:, k])
        pars = ca.vertcat(ca.vec(rate_factor), ca.vec(shrink), ca.vec(margin))
        self._solver = g.solver("smooth_spline", x, pars, f,
                                MUMPS_UNSCALED if mu_init is None else {**MUMPS_UNSCALED, "ipopt.mu_init": mu_init})
        self._solver_warm = None
        self._make_warm = lambda: g.solver("smooth_spline_warm", x, pars, f, {**MUMPS_UNSCALED, **IPOPT_WARM})  # on first re-solve
        self._lbg, self._ubg = g.bounds()
        self._has_z = zc is not None

    def solve(self, c0, zc0, rate_factor: float, shrink, margin, lam=None):
        """One IPOPT solve; ``lam`` (lam_x, lam_g) of a previous solve warm starts the duals."""
        x0 = c0 if not self._has_z else np.r_[c0, (zc0 / self.z_scale).ravel(order="F")]
        lbx = np.full(len(x0), -np.inf)
        lbx[:self.nb] = 1e-9
        args = dict(x0=np.maximum(x0, np.where(np.isfinite(lbx), 2e-9, -np.inf)), lbx=lbx,
                    p=np.r_[np.asarray(rate_factor).ravel(order="F"), np.asarray(shrink).ravel(order="F"),
                            np.asarray(margin).ravel(order="F")],
                    lbg=self._lbg, ubg=self._ubg)
        solver = self._solver
        if lam is not None:
            if self._solver_warm is None:
                self._solver_warm = self._make_warm()
            solver = self._solver_warm
            args.update(lam_x0=lam[0], lam_g0=lam[1])
        out = solver(**args)
        st = solver.stats()
        xv = np.asarray(out["x"]).ravel()
        c = xv[:self.nb]
        zc = None if not self._has_z else xv[self.nb:].reshape(self.nb, self.setup.m, order="F") * self.z_scale
        self.lam = (np.asarray(out["lam_x"]).ravel(), np.asarray(out["lam_g"]).ravel())
        return c, zc, st


def _warm_start(nlp: _NLP, setup: Setup, reference: Result | None):
    """beta from the reference profile (b_ref / w away from the ends, constant near them), then
    scaled down until the warm start's rates and tensions are inside the bounds."""
    s = nlp.s
    smooth_ref = reference is not None and "jerk" in reference.extra and reference.status == Status.OPTIMAL
    if smooth_ref:  # a coarser smooth solution with the same end weight: b / w is regular
        beta_t = np.interp(s, reference.s[1:-1], reference.sdot[1:-1] ** 2 / weight(reference.s[1:-1], nlp.p0, nlp.p1)[0])
    elif reference is not None and reference.s.size and reference.status == Status.OPTIMAL:
        b_ref = np.interp(s, reference.s, reference.sdot ** 2)
        ss = np.clip(s, 0.1, 0.9)
        beta_t = np.interp(ss, s, b_ref) / weight(ss, nlp.p0, nlp.p1)[0]
        beta_t = np.maximum(beta_t, 0.05 * np.median(beta_t) + 1e-12)
    else:
        beta_t = np.ones_like(s)
    if setup.problem.sdot_start > 0:
        beta_t[s < 0.1] = setup.problem.sdot_start ** 2
    if setup.problem.sdot_end > 0:
        beta_t[s > 0.9] = setup.problem.sdot_end ** 2
    c = np.linalg.lstsq(nlp.B[0], beta_t, rcond=None)[0]
    c = np.maximum(c, 1e-3 * np.max(c))
    zc = None
    if smooth_ref and setup.m and setup.free_allocation:
        zr = reference.extra["z_nodes"]
        zc = np.linalg.lstsq(nlp.Bz, np.array([np.interp(s, reference.s, zr[:, i]) for i in range(setup.m)]).T,
                             rcond=None)[0]
    elif setup.m and setup.free_allocation:
        zc = np.tile(setup.t_d, (nlp.nb, 1))
        if setup.fixed_start:
            zc[0] = setup.t_start
        if setup.fixed_end:
            zc[-1] = setup.t_end
    for _ in range(0 if smooth_ref else 80):
        # slow down (b -> 0.85 b) until the rates are inside and the box nearly (a smooth
        # reference is nearly feasible already: IPOPT starts from it as it is)
        prof = SplineProfile(nlp.K, c, nlp.p0, nlp.p1, zc)
        tr = prof.trajectory(s, setup)
        if _inside(setup, tr, 0.98):
            break
        c = 0.85 * c
    return c, zc


def _inside(setup: Setup, tr: SmoothState, frac: float) -> bool:
    ev = evaluate(setup, tr)
    ok = True
    if setup.m:
        half = 0.5 * (setup.hi - setup.lo)
        ok &= bool(np.all(np.abs(ev["t"] - 0.5 * (setup.hi + setup.lo)) <= (1 + 1e-3) * half))
        if setup.rate is not None:
            ok &= bool(np.all(np.abs(ev["t_rate"]) <= frac * setup.rate))
    if setup.tau_rate is not None:
        ok &= bool(np.all(np.abs(ev["tau_rate"]) <= frac * setup.tau_rate))
    return ok


def _per_point(excess: np.ndarray, N: int) -> np.ndarray:
    """Dense excess (ends first and last, RESAMPLE per cell between) -> per constraint point
    (the N cell midpoints, then s = 0, 1): the worst in its cell and its neighbours'."""
    ex_ends, excess = excess[[0, -1]], excess[1:-1]
    ex_cell = excess.reshape(N, RESAMPLE, -1).max(axis=1)
    ex_cell = np.maximum(ex_cell, np.maximum(np.r_[ex_cell[1:], ex_cell[-1:]], np.r_[ex_cell[:1], ex_cell[:-1]]))
    return np.vstack([ex_cell, np.maximum(ex_cell[0], ex_ends[0]), np.maximum(ex_cell[-1], ex_ends[1])])


def solve_spline(setup: Setup, n_knots: int | None, reference: Result | None, points: int = POINTS,
                 warm: Result | None = None, polish: bool = True) -> Result:
    """``reference``: the bang-bang result (reported, and the warm start unless ``warm``, a
    smooth result, e.g. the solution for a smaller rate bound in a sweep, is given).

    Without ``warm``, K > 2 COARSE_KNOTS is continued from a coarse solution at K // 2 (one
    IPOPT solve, ``polish=False``: no re-tightening), whose rate switches place the knots
    (``monitor_knots``) and which warm starts the fine solve."""
    K = int(n_knots or DEFAULT_KNOTS)
    t0 = _time.perf_counter()
    problem = setup.problem
    if K < 4:
        from ..errors import SpecError

        raise SpecError(f"--knots: need at least 4 knots, got {K}")
    bang = reference
    if warm is not None and warm.status == Status.OPTIMAL and "jerk" in warm.extra:
        reference = warm
    if K > 2 * COARSE_KNOTS and (reference is None or "jerk" not in reference.extra):
        # continuation: a coarse solution (warm started from the bang-bang profile) warm starts
        # the fine one; IPOPT otherwise settles in poorer local optima at large K
        coarse = solve_spline(setup, max(COARSE_KNOTS, K // 2), reference, points, polish=False)
        if coarse.status == Status.OPTIMAL:
            reference = coarse
    if reference is not None and reference.status == Status.OPTIMAL and "jerk" in reference.extra:
        kn = monitor_knots(K, reference)
    elif reference is not None and reference.status == Status.OPTIMAL and reference.time.size > 1:
        kn = time_knots(K, reference.time, reference.s)
    else:
        kn = knots(K)
    nlp = _NLP(setup, kn, points)
    c, zc = _warm_start(nlp, setup, reference)
    beta_scale = float(np.max(np.abs(c))) or 1.0
    c = c / beta_scale
    iters, status_msg = 0, ""
    dense_s = eval_grid(kn, points * RESAMPLE)
    nlp.build(beta_scale, WARM_MU if (reference is not None and "jerk" in reference.extra) else None)
    rate_factor = np.ones((len(nlp.s) + 2, max(nlp.n_rates, 1)))
    shrink = np.zeros((len(nlp.s) + 2, setup.m))
    margin = np.zeros((len(nlp.s) + 2, max(len(nlp.limits[3]), 1)))
    for attempt in range(6 if polish else 1):
        c_new, z_new, stats = nlp.solve(c, zc, rate_factor, shrink, margin, lam=nlp.lam if attempt else None)
        iters += int(stats.get("iter_count", 0))
        if not stats.get("success", False):
            tr = SplineProfile(kn, c_new * beta_scale, nlp.p0, nlp.p1, z_new).trajectory(nlp.s, setup)
            name, s_bad, what = worst_point(setup, tr)
            ret = stats.get("return_status", "failed")
            return failed(problem, "smooth-spline", K, Status.INFEASIBLE if "nfeasible" in ret else Status.FAILED,
                          f"smooth-spline: IPOPT {ret}: " + (f"stopped after {MAX_WALL_S:g} s; the iterate is worst at the {what} of {name} near s = {s_bad:.4g}" if "WallTime" in ret else f"the {what} of {name} cannot be met near s = {s_bad:.4g}"),
                          _time.perf_counter() - t0, s_bad)
        c, zc = c_new, z_new
        prof = SplineProfile(kn, c * beta_scale, nlp.p0, nlp.p1, zc)
        if not polish:  # a coarse stage: no dense resampling (its certificate uses the output grid)
            dense_full = None
            break
        dense_full = prof.trajectory(np.r_[0.0, dense_s, 1.0], setup)  # the certificate's samples
        dense = dense_full
        # tighten where the dense resampling exceeds what the grid enforced, and re-solve
        ev = evaluate(setup, dense)
        ratios = []  # (dense points, bounds): |rate| / bound, in the NLP's column order
        if setup.rate is not None:
            ratios.append(np.abs(ev["t_rate"]) / setup.rate)
        if setup.tau_rate is not None:
            ratios.append(np.abs(ev["tau_rate"]) / setup.tau_rate)
        ratio = np.hstack(ratios)
        worst_rate = float(np.max(ratio))
        excess = np.zeros((len(dense.s), setup.m))
        if setup.m:
            excess = np.maximum(np.maximum(ev["t"] - setup.hi, setup.lo - ev["t"]), 0.0)
        lim_excess = limit_excess(limit_rows(problem, ev["rc"]), dense.a, dense.sdot ** 2)
        if worst_rate <= 1 + 1e-7 and np.all(excess <= 1e-7 * np.max(problem.model.t_max)) \
                and np.all(lim_excess <= 1e-7):
            break
        # tighten the bound at each evaluation point by the worst ratio in its cell (local)
        # (and its neighbours), over-correcting by half the excess so that few re-solves suffice
        ends_ratio, ratio = ratio[[0, -1]], ratio[1:-1]
        per_cell = ratio.reshape(len(nlp.s), RESAMPLE, -1).max(axis=1)
        per_cell = np.maximum(per_cell, np.maximum(np.r_[per_cell[1:], per_cell[-1:]], np.r_[per_cell[:1], per_cell[:-1]]))
        over = per_cell > 1 + 1e-7
        rate_factor[:-2][over] /= per_cell[over] * (1 + 0.5 * (per_cell[over] - 1)) * (1 + 1e-7)
        for row, cell in ((-2, np.maximum(per_cell[0], ends_ratio[0])), (-1, np.maximum(per_cell[-1], ends_ratio[1]))):
            # the end rows s = 0, 1
            o = cell > 1 + 1e-7
            rate_factor[row][o] /= cell[o] * (1 + 0.5 * (cell[o] - 1)) * (1 + 1e-7)
        if setup.m:  # the box likewise: shrink it at the points whose cell exceeds it
            shrink += 1.5 * _per_point(excess, len(nlp.s))
        if lim_excess.size:  # and the limits
            margin += 1.5 * _per_point(np.maximum(lim_excess, 0.0), len(nlp.s))
        status_msg = f"re-solved {attempt + 1}x with bounds tightened by the dense resampling"
    elapsed = _time.perf_counter() - t0
    s_out = cell_edges(kn, 2 * points)
    out = prof.trajectory(s_out, setup)
    if dense_full is None:
        dense_full, status_msg = out, "coarse stage: certified on the output grid only, not re-tightened"
    res = build_result(setup, "smooth-spline", K, out, dense_full, bang, elapsed,
                       {"method": "spline", "knots": K, "points_per_interval": points, "ipopt_iterations": iters,
                        "rate_factor": float(np.min(rate_factor)), "note": status_msg, "knot_s": np.asarray(kn)})
    res.duration = float(out.time[-1])
    from .motion import SplineMotion

    res.extra["motion"] = SplineMotion(setup, prof, out)  # what trajectory() and the exports evaluate
    return res
