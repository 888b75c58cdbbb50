"""The cross-check: direct transcription in time with free final time (CasADi, IPOPT).

N intervals of equal length h = T / N, T free (the objective). States at the nodes: s, sdot,
a = sddot; the control j = sdddot is a first-order hold (linear on every interval, continuous),
so that the tension rates (eq. 9, which contain j) are continuous in time. On an interval,
with j(tau) = j_k + (j_k+1 - j_k) tau / h, the integration is exact:

    a_k+1    = a_k + h (j_k + j_k+1) / 2
    sdot_k+1 = sdot_k + h a_k + h^2 (2 j_k + j_k+1) / 6
    s_k+1    = s_k + h sdot_k + h^2 a_k / 2 + h^3 (3 j_k + j_k+1) / 24

For free allocation the null-space function z(t) (t = G_pinv tau + P z) is a state with its
rate zdot as a further first-order-hold control. The tension box, |tdot_j| <= R_j, the torque
rates and the ordinary limits are enforced at every node and interval midpoint; the path
coefficients of eq. 9 enter as cubic B-spline interpolants in s of the exact (AD) values on a
table of ``TABLE`` points (the certificate re-evaluates them exactly).

Ends: s = 0, 1 and sdot = sdot_start, sdot_end; with tensions held at the static allocation,
a = 0 at rest ends (and z = the static tensions for free allocation). Here sdot ~ t^2 needs no
care: time, not s, is the independent variable. Warm start: the spline method's solution at a
coarse K (itself warm started from the bang-bang profile), or a smooth ``reference``.
"""
from __future__ import annotations

import time as _time

import casadi as ca
import numpy as np

from ..result import Result, Status
from .common import (MAX_WALL_S, RESAMPLE, ConstraintList, Setup, SmoothState, add_limit_rows, build_result, evaluate, failed,
                     limit_excess, limit_rows, worst_point)
from .motion import TimeGridMotion, hold
from .rates import rate_coeffs

DEFAULT_INTERVALS = 100
# Resolution rule (issue 27): a full-range tension swing at the bound R takes T_bb R_0 / R
# (tot.smoothing.common.rate_scale); the duration error on fig2_system1 is first order in h,
# +0.12 % at 25 intervals per swing (R = 1000, N = 100), +0.06 % at 50, +0.01-0.02 % at 50-100
# at R = 2000, 5000 (measured against the closed form). N >= PER_SWING R / R_0 keeps it below
# 0.1 % with a margin; the default N is that (at least DEFAULT_INTERVALS), and a bound needing
# more than MAX_INTERVALS, or more than the N given, is declined with a message.
PER_SWING = 80
MAX_INTERVALS = 800
TABLE = 1001
WARM_KNOTS = 12


def _table(setup: Setup):
    """Stacked coefficient table on s and its names -> slices."""
    rc = rate_coeffs(setup.problem, np.linspace(0.0, 1.0, TABLE))
    cols, names = [], {}
    keys = ["m_s", "c_s", "g_s", "dm_s", "dc_s", "dg_s", "qs", "qss"]
    if setup.m:
        keys += ["Ta", "Tb", "Tg", "dTa", "dTb", "dTg"]
    data = {k: getattr(rc, k) for k in keys}
    if setup.m:
        if setup.free_allocation:
            data["P"] = rc.P.reshape(TABLE, -1)
            data["dP"] = rc.dP.reshape(TABLE, -1)
        else:
            data["Pz"] = np.einsum("kij,j->ki", rc.P, setup.t_d)
            data["dPz"] = np.einsum("kij,j->ki", rc.dP, setup.t_d)
    limits = limit_rows(setup.problem, rc)  # the registry's limits: their P, Q, R interpolated
    data.update(zip(("limit_P", "limit_Q", "limit_R"), limits[:3]))
    i = 0
    for k, v in data.items():
        names[k] = slice(i, i + v.shape[1])
        cols.append(v)
        i += v.shape[1]
    D = np.hstack(cols)  # (TABLE, n_out)
    interp = ca.interpolant("coeffs", "bspline", [np.linspace(0.0, 1.0, TABLE)], D.T.ravel(order="F"))
    return interp, names, limits


class _NLP:
    def __init__(self, setup: Setup, N: int):
        self.setup, self.N = setup, N
        self.interp, self.names, self.limits = _table(setup)
        self._build()

    def _build(self):
        setup, problem, N = self.setup, self.setup.problem, self.N
        m, n = setup.m, problem.model.n
        MX = ca.MX
        T_scale = MX.sym("T_scale")  # parameter: the nominal duration, for scaling
        rate_factor = MX.sym("rate_factor")
        shrink = MX.sym("shrink", m)
        margin = MX.sym("margin", max(len(self.limits[3]), 1))  # tightening of the limit rows
        Tn = MX.sym("Tn")  # T / T_scale
        s = MX.sym("s", N + 1)
        vn, an, jn = MX.sym("vn", N + 1), MX.sym("an", N + 1), MX.sym("jn", N + 1)  # scaled by T_scale powers
        T = Tn * T_scale
        v, a, j = vn / T_scale, an / T_scale ** 2, jn / T_scale ** 3
        h = T / N
        xs = [Tn, s, vn, an, jn]
        free = bool(m and setup.free_allocation)
        if free:
            zscale = float(np.max(setup.t_d))
            zn, zdn = MX.sym("zn", N + 1, m), MX.sym("zdn", N + 1, m)
            z, zd = zn * zscale, zdn * zscale / T_scale
            xs += [ca.vec(zn), ca.vec(zdn)]
        g = ConstraintList()
        # exact first-order-hold integration
        s1, v1, a1, _ = hold(h, s[:-1], v[:-1], a[:-1], j[:-1], j[1:], h)
        g.add(s[1:] - s1, 0, 0)
        g.add((v[1:] - v1) * T_scale, 0, 0)
        g.add((a[1:] - a1) * T_scale ** 2, 0, 0)
        if free:
            g.add((z[1:, :] - z[:-1, :] - h * (zd[:-1, :] + zd[1:, :]) / 2) / zscale, 0, 0)
        # ends
        g.add(s[0], 0, 0)
        g.add(s[-1], 1, 1)
        g.add(v[0], problem.sdot_start, problem.sdot_start)
        g.add(v[-1], problem.sdot_end, problem.sdot_end)
        if setup.fixed_start:
            g.add(an[0], 0, 0)
            if free:
                g.add(z[0, :].T, setup.t_start, setup.t_start)
        if setup.fixed_end:
            g.add(an[-1], 0, 0)
            if free:
                g.add(z[-1, :].T, setup.t_end, setup.t_end)
        g.add(v, 0, np.inf)
        g.add(s, 0, 1)
        # constraint points: nodes and midpoints
        sm, vm, am, jm = hold(h, s[:-1], v[:-1], a[:-1], j[:-1], j[1:], h / 2)
        S, V, A, J = (ca.vertcat(x, y) for x, y in zip((s, v, a, j), (sm, vm, am, jm)))
        if free:
            zm = z[:-1, :] + h / 2 * zd[:-1, :] + h / 8 * (zd[1:, :] - zd[:-1, :])
            Z = ca.vertcat(z, zm)
            ZD = ca.vertcat(zd, 0.5 * (zd[:-1, :] + zd[1:, :]))
        K = 2 * N + 1
        C = self.interp.map(K)(ca.fmin(ca.fmax(S, 0), 1).T).T  # (K, n_out)
        nm = self.names

        def col(key, i):
            return C[:, nm[key].start + i]

        B = V ** 2
        if m:
            half = 0.5 * (setup.hi - setup.lo)
            mid = 0.5 * (setup.hi + setup.lo)
            for jj in range(m):
                if free:
                    Pz = sum(C[:, nm["P"].start + jj * m + i] * Z[:, i] for i in range(m))
                    dPz = sum(C[:, nm["dP"].start + jj * m + i] * Z[:, i] for i in range(m))
                    Pzd = sum(C[:, nm["P"].start + jj * m + i] * ZD[:, i] for i in range(m))
                else:
                    Pz, dPz, Pzd = col("Pz", jj), col("dPz", jj), 0
                t = col("Ta", jj) * A + col("Tb", jj) * B + col("Tg", jj) + Pz
                g.add((t - mid[jj]) / (half[jj] - shrink[jj]), -1, 1)
                if setup.rate is not None:
                    tdot = (col("Ta", jj) * J + V * (col("dTa", jj) * A + col("dTb", jj) * B + col("dTg", jj) + dPz)
                            + Pzd + 2 * V * A * col("Tb", jj))
                    g.add(tdot / (rate_factor * setup.rate[jj]), -1, 1)
        for i in range(n):
            if setup.tau_rate is not None:
                taudot = col("m_s", i) * J + V * (col("dm_s", i) * A + col("dc_s", i) * B + col("dg_s", i)) \
                    + 2 * V * A * col("c_s", i)
                g.add(taudot / (rate_factor * setup.tau_rate[i]), -1, 1)
        add_limit_rows(g, self.limits, A, B, lambda k: margin[k],
                       tuple(C[:, nm[key]] for key in ("limit_P", "limit_Q", "limit_R")))
        g.add(Tn, 1e-3, np.inf)
        x = ca.vertcat(*xs)
        self.free = free
        self.zscale = zscale if free else 1.0
        self._solver = g.solver("smooth_time", x, ca.vertcat(T_scale, rate_factor, shrink, margin), Tn)
        self._lbg, self._ubg = g.bounds()

    def pack(self, T, s, v, a, j, z=None, zd=None, T_scale=1.0):
        parts = [[T / T_scale], s, v * T_scale, a * T_scale ** 2, j * T_scale ** 3]
        if self.free:
            parts += [(z / self.zscale).ravel(order="F"), (zd * T_scale / self.zscale).ravel(order="F")]
        return np.concatenate([np.atleast_1d(np.asarray(x, float)) for x in parts])

    def unpack(self, x, T_scale):
        N, m = self.N, self.setup.m
        T = float(x[0]) * T_scale
        s, v, a, j = (x[1 + k * (N + 1): 1 + (k + 1) * (N + 1)] for k in range(4))
        v, a, j = v / T_scale, a / T_scale ** 2, j / T_scale ** 3
        z = zd = None
        if self.free:
            o = 1 + 4 * (N + 1)
            z = x[o:o + (N + 1) * m].reshape(N + 1, m, order="F") * self.zscale
            zd = x[o + (N + 1) * m:].reshape(N + 1, m, order="F") * self.zscale / T_scale
        return T, s, v, a, j, z, zd

    def solve(self, x0, T_scale, rate_factor, shrink, margin):
        out = self._solver(x0=x0, p=np.r_[T_scale, rate_factor, shrink, margin], lbg=self._lbg, ubg=self._ubg)
        return np.asarray(out["x"]).ravel(), self._solver.stats()


def _samples(setup: Setup, T, s, v, a, j, z, zd, per_interval: int, include_end: bool = True) -> SmoothState:
    """Exact samples of the first-order-hold trajectory, per_interval points per interval."""
    N = len(s) - 1
    h = T / N
    tau = np.arange(per_interval) / per_interval * h
    S, V, A, J = (np.asarray(x).ravel() for x in hold(h, s[:-1, None], v[:-1, None], a[:-1, None],
                                                         j[:-1, None], j[1:, None], tau[None, :]))
    time = (np.arange(N)[:, None] * h + tau[None, :]).ravel()
    m = setup.m
    if z is not None:
        dzd = (zd[1:] - zd[:-1]) / h
        Z = (z[:-1, None, :] + zd[:-1, None, :] * tau[None, :, None] + dzd[:, None, :] * tau[None, :, None] ** 2 / 2)
        ZD = zd[:-1, None, :] + dzd[:, None, :] * tau[None, :, None]
        Z, ZD = Z.reshape(-1, m), ZD.reshape(-1, m)
    else:
        Z = np.broadcast_to(setup.t_d, (len(S), m)).copy()
        ZD = np.zeros((len(S), m))
    if include_end:
        S, V, A, J, time = (np.r_[x, y] for x, y in zip((S, V, A, J, time), (s[-1], v[-1], a[-1], j[-1], T)))
        Z = np.vstack([Z, z[-1:] if z is not None else setup.t_d[None, :]])
        ZD = np.vstack([ZD, zd[-1:] if zd is not None else np.zeros((1, m))])
    S = np.clip(S, 0.0, 1.0)
    return SmoothState(time, S, np.maximum(V, 0.0), A, J, Z, ZD)


def _warm(setup: Setup, N: int, reference: Result | None):
    """T, node values from a smooth reference (or a coarse spline solution)."""
    from .spline import solve_spline

    ref = reference
    if ref is None or "jerk" not in ref.extra or ref.status != Status.OPTIMAL:
        ref = solve_spline(setup, WARM_KNOTS, reference)
        if ref.status != Status.OPTIMAL:
            return None, ref
    T = float(ref.duration)
    tk = np.linspace(0.0, T, N + 1)
    tref = ref.time
    s = np.interp(tk, tref, ref.s)
    v = np.interp(tk, tref, ref.sdot)
    a = np.interp(tk, tref, ref.extra["sddot_nodes"])
    j = np.interp(tk, tref, ref.extra["jerk"])
    z = zd = None
    if setup.m and setup.free_allocation:
        zr = ref.extra.get("z_nodes")
        if zr is None:
            z = np.tile(setup.t_d, (N + 1, 1))
        else:
            z = np.array([np.interp(tk, tref, zr[:, i]) for i in range(setup.m)]).T
        zd = np.gradient(z, tk, axis=0)
    return (T, s, v, a, j, z, zd), ref


def intervals_needed(setup: Setup, T_ref: float) -> int:
    """PER_SWING R / R_0 intervals (see PER_SWING), R the smallest tension-rate bound; 0 without one."""
    from .common import rate_scale

    if setup.rate is None or not setup.m:
        return 0
    R0 = rate_scale(setup, T_ref)
    return int(np.ceil(PER_SWING * float(np.min(setup.rate)) / R0)) if np.isfinite(R0) and R0 > 0 else 0


def solve_time(setup: Setup, intervals: int | None, reference: Result | None, warm: Result | None = None) -> Result:
    from ..errors import SpecError

    t0 = _time.perf_counter()
    problem = setup.problem
    if intervals is not None and int(intervals) < 4:
        raise SpecError(f"--knots: the time grid needs at least 4 intervals, got {intervals}")
    bang = reference if (reference is not None and "jerk" not in reference.extra) else None
    T_ref = bang.duration if bang is not None and bang.status == Status.OPTIMAL else float("nan")
    need = intervals_needed(setup, T_ref)
    R = float(np.min(setup.rate)) if setup.rate is not None else float("nan")
    if need > (int(intervals) if intervals else MAX_INTERVALS):
        have = f"--knots {int(intervals)}" if intervals else f"at most {MAX_INTERVALS}"
        raise SpecError(f"--method time: R = {R:g} N/s needs {need} intervals ({PER_SWING} per full tension swing), "
                        f"{have}; give --knots >= {need} (up to {MAX_INTERVALS} by default) or use --method spline")
    N = int(intervals) if intervals else max(DEFAULT_INTERVALS, need)
    warm, wref = _warm(setup, N, warm if (warm is not None and warm.status == Status.OPTIMAL) else reference)
    if warm is None:
        return failed(problem, "smooth-time", N, wref.status, f"smooth-time: warm start failed: {wref.message}",
                      _time.perf_counter() - t0, wref.fail_s)
    T_scale = warm[0]
    nlp = _NLP(setup, N)
    x = nlp.pack(*warm, T_scale=T_scale)
    rate_factor, shrink, iters, note = 1.0, np.zeros(setup.m), 0, ""
    margin = np.zeros(max(len(nlp.limits[3]), 1))
    for attempt in range(4):
        x_new, stats = nlp.solve(x, T_scale, rate_factor, shrink, margin)
        iters += int(stats.get("iter_count", 0))
        if not stats.get("success", False):
            tr = _samples(setup, *nlp.unpack(x_new, T_scale), per_interval=2)
            name, s_bad, what = worst_point(setup, tr)
            ret = stats.get("return_status", "failed")
            return failed(problem, "smooth-time", N, Status.INFEASIBLE if "nfeasible" in ret else Status.FAILED,
                          f"smooth-time: IPOPT {ret}: " + (f"stopped after {MAX_WALL_S:g} s; the iterate is worst at the {what} of {name} near s = {s_bad:.4g}" if "WallTime" in ret else f"the {what} of {name} cannot be met near s = {s_bad:.4g}"),
                          _time.perf_counter() - t0, s_bad)
        x = x_new
        sol = nlp.unpack(x, T_scale)
        dense = _samples(setup, *sol, per_interval=2 * RESAMPLE)
        ev = evaluate(setup, dense)
        worst_rate = 0.0
        if setup.rate is not None:
            worst_rate = max(worst_rate, float(np.max(np.abs(ev["t_rate"]) / setup.rate)))
        if setup.tau_rate is not None:
            worst_rate = max(worst_rate, float(np.max(np.abs(ev["tau_rate"]) / setup.tau_rate)))
        excess = np.zeros(setup.m)
        if setup.m:
            excess = np.maximum(np.max(np.maximum(ev["t"] - setup.hi, setup.lo - ev["t"]), axis=0), 0.0)
        lim_excess = np.max(limit_excess(limit_rows(problem, ev["rc"]), dense.a, dense.sdot ** 2), axis=0,
                            initial=0.0)
        if worst_rate <= 1 + 1e-7 and np.all(excess <= 1e-7 * np.max(problem.model.t_max)) \
                and np.all(lim_excess <= 1e-7):
            break
        if worst_rate > 1 + 1e-7:
            rate_factor /= worst_rate * (1 + 1e-7)
        shrink = shrink + 1.05 * excess
        if lim_excess.size:
            margin = margin + 1.05 * np.maximum(lim_excess, 0.0)
        note = f"re-solved {attempt + 1}x with bounds tightened by the dense resampling"
    elapsed = _time.perf_counter() - t0
    out = _samples(setup, *sol, per_interval=RESAMPLE)
    res = build_result(setup, "smooth-time", N, out, dense, bang, elapsed,
                       {"method": "time", "knots": N, "intervals": N, "ipopt_iterations": iters,
                        "rate_factor": rate_factor, "note": note,
                        "warm_start_duration": float(wref.duration)})
    res.duration = float(sol[0])

    res.extra["motion"] = TimeGridMotion(setup, *sol)  # what trajectory() and the exports evaluate
    if bang is not None:
        res.extra["bang_bang_duration"] = float(bang.duration)
        if bang.mvc.size:
            res.mvc = np.interp(res.s, bang.s, bang.mvc)
    return res
