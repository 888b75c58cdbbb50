"""Switching-point integrator: the bang-bang solution of Theorem 2, computed directly.

Phase plane (s, b = sdot^2), db/ds = 2 sddot = 2 a. Admissible a: f(s, b) <= a <= g(s, b)
(tot.constraints.phase). The time-optimal profile uses a = g (maximum acceleration) or a = f
(maximum deceleration) and switches between them at points on the MVC (Bobrow; Slotine & Yang;
Pham's TOPP for dynamic singularities):

    1. Rows exact at every s: tot.constraints.phase.RowFit, piecewise Chebyshev interpolants of
       the rows (degree 16) on panels bisected until they match the exactly evaluated rows at
       interleaved check points to 1e-11 (relative), so the ODE sees the rows themselves, not
       a piecewise-linear table. The MVC at any s is Newton on those rows (exact). Free / minmax
       allocation with more zonotope facets than FACET_LIMIT: the rows are the edges of the LP
       polygons P(s) at table points (tot.constraints.polygon), exact in closed form elsewhere.
    2. Switch-point candidates on the MVC:
         tangent        Delta(s) = 2 a_mvc(s) - b_mvc'(s) changes sign from + to -
                        (refined by Brent's method on exactly evaluated rows);
         discontinuity  the MVC jumps (refined by bisection), or the velocity cap starts or
                        stops being followable;
         singular       a row's coefficient A_i(s) of a crosses zero where that row bounds the
                        MVC: b* = -C_i/B_i; leave along the L'Hopital slope
                        a* = -(B_i' b* + C_i') / (A_i' + 2 B_i).
    3. Curves, each an upper bound on every admissible profile: forward from (0, b_0) with g;
       per candidate (in s order, skipping those already under the envelope) backward with f
       until it rises above the envelope built so far (curves intersect) or meets the MVC, and
       forward with g until it meets the MVC; finally backward from (1, b_1) with f.
       Adaptive DOP853 (scipy.integrate.solve_ivp, rtol 1e-12) in s with terminal events; the
       envelope the events compare with is the curves' own dense output.
    4. The profile is the lower envelope of all curves and the MVC, sampled at every output
       point, ODE step, curve end, candidate and crossing (crossings located by Brent's method).
       It is checked against the rows (a failure names s and the reason: the MVC reaches zero,
       integration stuck at a singularity, no switch point found).
    5. Output. ``output="exact"`` (default): the exact profile itself
       (tot.constraints.exact_profile): nodes = the output grid (N = grid uniform segments) and
       every curve end, candidate and crossing, the exact b there and per segment the exact
       one-sided accelerations (a = g or f of the segment's own curve at its start and end), so
       b is the cubic Hermite of tot.hermite; segments are bisected where the Hermite b or
       its rows at w = 1/4, 1/2, 3/4 miss the exact ones (up to ``max_samples`` nodes). Its
       duration is its own end time (Profile.times) and the continuous optimum: it matches
       ``duration_optimum`` (16-point Gauss-Legendre on the curves, s = s_0 + ds u^2 toward the
       smaller end) to ~1e-11 and does not depend on ``grid``. ``output="grid"`` (formerly
       "certified"): the largest constant-a profile on the output grid under the exact one
       that passes the three-point rows (grid_profile), the certified trajectory the grid
       solvers also return; its duration is above the optimum by O(1/N).

Every curve starts on the MVC or at a boundary point and is integrated with extremal
accelerations, so by the comparison principle it bounds every admissible profile from above;
the envelope is therefore optimal once it is admissible. A spurious candidate is harmless
(its curves leave the MVC at once); a missed one leaves a gap that the check reports.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..errors import InfeasibleError, TotError
from ..problem import Problem
from ..result import SwitchPoint
from .base import Profile, Solver, register
from ..constraints import bounds, mvc_rows
from ..constraints.curves import Candidate, Curve, _dense, _Envelope
from ..constraints.exact_profile import Envelope as ExactEnvelope, build, exact_times, initial_nodes
from ..constraints.phase import ExactTable, PhaseTable, grid_profile

MVC_TOL = 1e-10  # relative: a curve has met the MVC when b > (1 + MVC_TOL) b_mvc
# straight lead-in out of a singular point (slope a*): its row excess grows as LEAD (1e-5: ~1e-5 f_y)
LEAD = 1e-8
SAME_S = 1e-7  # candidates closer than this in s (and 1e-9 in b) are one point


@register
class IntegratorSolver(Solver):
    """Bang-bang phase-plane integration with switch points (Theorem 2)."""

    name = "integrator"

    def profile(self, problem: Problem, grid: int, table: int = 2000, rtol: float = 1e-12,
                output: str = "exact", max_samples: int = 20_000, **options) -> Profile:
        try:
            return self._bang_bang(problem, grid, table=table, rtol=rtol, output=output,
                                   max_samples=max_samples, **options)
        except InfeasibleError as err:
            # curves integrated backward fail where their sweep stopped; name the first s where a
            # motion from the start fails instead (the forward reachable sets on the output grid)
            from .reachability import first_infeasible

            where = first_infeasible(problem, grid)
            if where is None or (err.s is not None and abs(where[0] - err.s) <= 1.0 / grid):
                raise
            raise InfeasibleError(f"{where[1]} (integrator: {err})", s=where[0]) from None

    def _bang_bang(self, problem: Problem, grid: int, table: int = 2000, rtol: float = 1e-12,
                   output: str = "exact", max_samples: int = 20_000, **options) -> Profile:
        problem.require_path()
        tab = ExactTable(problem, size=table)  # rows exact at every s (RowFit), not tied to grid
        b0, b1 = problem.sdot_start ** 2, problem.sdot_end ** 2
        self._check_mvc(tab, b0, b1)
        self._max_step = 1.0 / 64
        self._rtol = rtol
        fin = tab.mvc[np.isfinite(tab.mvc) & (tab.mvc > 0)]
        scale = float(np.median(fin)) if fin.size else np.inf  # robust to near-infinite MVC spikes
        g0 = bounds(tab.A, tab.B, tab.C, np.zeros(len(tab.s)))[1]  # b reached from rest, ignoring b
        reach = 2 * float(np.sum(np.diff(tab.s) * np.clip(np.where(np.isfinite(g0), g0, 0), 0, None)[:-1]))
        scale = min(scale, reach) if reach > 0 else scale  # an MVC of rounding noise (B ~ 1e-17) is huge
        scale = scale if np.isfinite(scale) else 1.0
        scale = max(scale, 1e-6, b0, b1)
        self._atol = 1e-14 * scale

        cands = self._candidates(tab)
        env = _Envelope()
        curves: list[Curve] = []
        used: list[tuple[Candidate, Curve]] = []
        clean: list[Candidate] = []

        first = self._integrate(tab, 0.0, b0, +1, "acc", origin="start")
        curves.append(first)
        env.add(first)
        if first.stop == "zero":
            raise InfeasibleError(f"maximum acceleration cannot keep the path moving: sdot reaches 0 at "
                                  f"s = {first.stop_s:.6g}", s=first.stop_s)
        for c in cands:
            if first.stop == "end":
                break
            if env.at(c.s) < c.b * (1 - 1e-9):
                continue  # already under the envelope: its curves cannot lower it
            if any(abs(c.s - u.s) <= SAME_S and abs(c.b - u.b) <= 1e-9 * u.b for u in clean):
                continue  # a candidate at the same point already left it cleanly: same curves
            bwd = self._from_candidate(tab, c, -1, env)
            fwd = self._from_candidate(tab, c, +1, env)
            if all(cv is None or cv.stop != "stuck" for cv in (bwd, fwd)):
                clean.append(c)
            for cv in (bwd, fwd):
                if cv is not None:
                    curves.append(cv)
            if bwd is not None and bwd.stop == "zero":
                raise InfeasibleError(f"the path cannot be followed without stopping: maximum deceleration "
                                      f"from the switch point at s = {c.s:.6g} reaches sdot = 0 at "
                                      f"s = {bwd.stop_s:.6g}", s=bwd.stop_s)
            if bwd is not None and bwd.stop == "start" and bwd(np.array([0.0]))[0] < b0 * (1 - 1e-9):
                raise InfeasibleError(f"sdot_start = {problem.sdot_start:g} is too fast to decelerate in time "
                                      f"for s = {c.s:.6g}", s=0.0)
            if fwd is not None and fwd.stop == "zero":
                raise InfeasibleError(f"maximum acceleration cannot keep the path moving: sdot reaches 0 at "
                                      f"s = {fwd.stop_s:.6g}", s=fwd.stop_s)
            for cv in (bwd, fwd):
                if cv is not None:
                    env.add(cv)
            used.append((c, bwd))
        last = self._integrate(tab, 1.0, b1, -1, "dec", origin="end", env=env)
        curves.append(last)
        env.add(last)
        if last.stop == "zero":
            raise InfeasibleError(f"the path cannot be followed: maximum deceleration into s = 1 reaches "
                                  f"sdot = 0 at s = {last.stop_s:.6g}", s=last.stop_s)
        if last.stop == "start" and last(np.array([0.0]))[0] < b0 * (1 - 1e-9):
            raise InfeasibleError("sdot_start is too fast to reach the end state from s = 0", s=0.0)

        # the envelope exactly: every output point, ODE step, curve end, candidate and crossing
        pts = [np.linspace(0.0, 1.0, int(grid) + 1), tab.s[::max(1, len(tab.s) // 512)]]
        pts += [cv.nodes for cv in curves]
        pts.append(np.array([x for cv in curves for x in (cv.lo, cv.hi, cv.stop_s)] + [c.s for c in cands]))
        S = np.unique(np.clip(np.concatenate(pts), 0.0, 1.0))
        S = S[np.isfinite(S)]
        S = S[np.r_[True, np.diff(S) > 1e-12]]  # near-duplicates (a curve end at 1 - 1e-16)
        S[-1] = 1.0
        fns = [cv for cv in curves] + [lambda x: tab.mvc_on(x)]
        S, crossings = self._crossings(S, fns, [cv.at for cv in curves] + [tab.mvc_at])
        S, b, who = self._sample(S, fns)
        if b[-1] < b1 * (1 - 1e-6) - self._atol:  # the end state lies above every admissible profile
            raise InfeasibleError(f"sdot_end = {problem.sdot_end:g} cannot be reached: maximum acceleration "
                                  f"from the start reaches at most sdot = {np.sqrt(max(b[-1], 0.0)):.6g} at s = 1",
                                  s=1.0)
        self._check_envelope(tab, S, b, who, len(curves), cands)
        switch = self._switch_points(S, b, who, curves, used)
        info = dict(curves=len(curves), candidates=len(cands), table=len(tab.s), row_panels=tab.fit.panels,
                    row_evaluations=tab.fit.evaluations)
        if output == "exact":  # the exact profile itself: Hermite segments with exact one-sided a
            nodes = initial_nodes(grid, curves, [c.s for c in cands], crossings)
            S, b, a, a_end, dt, _ = build(ExactEnvelope(tab, curves), nodes, max_nodes=max(max_samples, len(nodes)),
                                          refine=max_samples > 0)
            b[0], b[-1] = b0, b1
            info.update(duration_optimum=float(np.sum(dt)), samples=len(S))
            return Profile(S, b, a=a, a_end=a_end, mvc_b=tab.mvc_on(S), switch_points=switch, **info)
        if output not in ("grid", "certified"):
            raise TotError(f"integrator: output must be 'exact' or 'grid', not {output!r}")
        env_x = ExactEnvelope(tab, curves)
        info["duration_optimum"] = float(np.sum(exact_times(env_x, S, b, env_x.owners(S))))
        # the largest admissible constant-a profile on the output grid under the exact one
        s_out = np.linspace(0.0, 1.0, int(grid) + 1)
        b_out = grid_profile(tab, s_out, self._sample(s_out, fns)[1], b0, b1)
        return Profile(s_out, b_out, mvc_b=tab.mvc_on(s_out), switch_points=switch, **info)

    # -- the envelope -------------------------------------------------------------------------
    @staticmethod
    def _sample(S, fns):
        vals = np.vstack([fn(S) for fn in fns])
        who = np.argmin(vals, axis=0)
        return S, vals[who, np.arange(len(S))], who

    @staticmethod
    def _crossings(S, fns, scalar=None):
        """Insert every point where the lowest function changes between neighbouring samples
        (two curves crossing, a curve meeting the MVC), located to 1e-14 in s by the Illinois
        variant of regula falsi on all of them at once (vectorized evaluations)."""
        S, b, who = IntegratorSolver._sample(S, fns)
        k = np.where(who[:-1] != who[1:])[0]
        I, J = who[k], who[k + 1]

        def d(x, m):
            out = np.empty(len(x))
            for o in np.unique(I[m]):
                q = I[m] == o
                out[q] = fns[o](x[q])
            for o in np.unique(J[m]):
                q = J[m] == o
                out[q] -= fns[o](x[q])
            return out

        lo, hi = S[k].copy(), S[k + 1].copy()
        all_ = np.arange(len(k))
        with np.errstate(invalid="ignore"):
            flo, fhi = d(lo, all_), d(hi, all_)
            act = np.isfinite(flo) & np.isfinite(fhi) & (flo * fhi < 0)
        keep = act.copy()
        x = 0.5 * (lo + hi)
        side = np.zeros(len(k), dtype=int)
        for it in range(200):
            m = np.flatnonzero(act)
            if not m.size:
                break
            xs = (lo[m] * fhi[m] - hi[m] * flo[m]) / (fhi[m] - flo[m])
            mid = 0.5 * (lo[m] + hi[m])
            xs = np.where(np.isfinite(xs) & (xs > lo[m]) & (xs < hi[m]) & (it % 8 != 7), xs, mid)
            fx = d(xs, m)
            x[m] = xs
            left = fx * flo[m] > 0  # root in [xs, hi]
            right = ~left & (fx != 0)
            # Illinois: halve the retained end's value when the same end is kept twice
            lo_m, hi_m, flo_m, fhi_m, sd = lo[m], hi[m], flo[m], fhi[m], side[m]
            lo_m, flo_m = np.where(left, xs, lo_m), np.where(left, fx, flo_m)
            fhi_m = np.where(left & (sd == 1), 0.5 * fhi_m, fhi_m)
            hi_m, fhi_m = np.where(right, xs, hi_m), np.where(right, fx, fhi_m)
            flo_m = np.where(right & (sd == -1), 0.5 * flo_m, flo_m)
            sd = np.where(left, 1, np.where(right, -1, 0))
            lo[m], hi[m], flo[m], fhi[m], side[m] = lo_m, hi_m, flo_m, fhi_m, sd
            done = (fx == 0) | ~np.isfinite(fx) | (hi_m - lo_m <= 1e-14 + 1e-15 * np.abs(xs))
            act[m[done]] = False
        new = x[keep]
        return (np.unique(np.concatenate([S, new])) if new.size else S), new

    @staticmethod
    def _owners(S, fns):
        """The lowest function on each interval (at its midpoint)."""
        mid = 0.5 * (S[:-1] + S[1:])
        vals = np.vstack([fn(mid) for fn in fns])
        return np.argmin(vals, axis=0)

    # -- checks -------------------------------------------------------------------------------
    @staticmethod
    def _check_mvc(tab: PhaseTable, b0: float, b1: float) -> None:
        bad = tab.mvc < 0
        if np.any(bad):
            k = int(np.argmax(bad))
            ex = PhaseTable.exact(tab, tab.s[[k]])  # the rows from the path dynamics, not the fit
            if mvc_rows(ex.A, ex.B, ex.C, ex.b_max)[0] >= 0:  # e.g. the strip a = 0 where G = 0
                raise TotError(f"the integrator cannot pass s = {tab.s[k]:.6g}: its fitted rows admit no path "
                               f"acceleration there, the exact rows do (a rank drop of G?); use the "
                               f"reachability solver", s=float(tab.s[k]))
            raise InfeasibleError(f"no admissible path acceleration even at rest at s = {tab.s[k]:.6g} "
                                  f"(the MVC does not exist there)", s=float(tab.s[k]))
        interior = tab.mvc[1:-1] <= 0
        if np.any(interior):
            k = int(np.argmax(interior)) + 1
            raise TotError(f"the MVC reaches zero at s = {tab.s[k]:.6g}: the path cannot be followed "
                           f"without stopping there", s=float(tab.s[k]))
        if b0 > tab.mvc[0] * (1 + 1e-9):
            raise InfeasibleError(f"sdot_start^2 = {b0:g} is above the MVC {tab.mvc[0]:g} at s = 0", s=0.0)
        if b1 > tab.mvc[-1] * (1 + 1e-9):
            raise InfeasibleError(f"sdot_end^2 = {b1:g} is above the MVC {tab.mvc[-1]:g} at s = 1", s=1.0)

    @staticmethod
    def _check_envelope(tab, S, b, who, n_curves, cands) -> None:
        """Rows at both ends of each segment with the segment's constant a; gaps on the MVC
        where no curve reaches are where switch points are missing (or stuck)."""
        ds = np.diff(S)
        a = np.diff(b) / (2 * ds)
        v = np.maximum(tab.violation(S[:-1], a, b[:-1]), tab.violation(S[1:], a, b[1:]))
        on_mvc = (who[:-1] == n_curves) & (who[1:] == n_curves)
        bad = on_mvc & (v > 1e-4)
        if np.any(bad):
            k = int(np.argmax(bad))
            sk = float(S[k])
            sing = [c.s for c in cands if c.kind == "singular" and abs(c.s - sk) < 0.02]
            if sing:
                raise TotError(f"integration stuck at a singularity near s = {sing[0]:.6g}: no admissible "
                               f"curve leaves the MVC there", s=sing[0])
            raise TotError(f"no switch point found: the profile would have to follow the MVC at "
                           f"s = {sk:.6g}, which is not admissible (relative row excess {v[k]:.2g})", s=sk)
        if np.any(b[1:-1] <= 0):
            k = int(np.argmax(b[1:-1] <= 0)) + 1
            raise TotError(f"the profile reaches sdot = 0 at s = {S[k]:.6g}", s=float(S[k]))

    # -- candidates ---------------------------------------------------------------------------
    def _candidates(self, tab: PhaseTable) -> list[Candidate]:
        s, m = tab.s, tab.mvc
        fin = np.isfinite(m) & (m > 0)
        out: list[Candidate] = []
        if not np.any(fin):
            return out
        mm = np.where(fin, m, 0.0)
        f_m, g_m = bounds(tab.A, tab.B, tab.C, mm)
        dyn = fin & (tab.b_dyn <= tab.b_max)
        slope = np.gradient(mm, s)
        delta = 2 * np.where(np.isfinite(g_m), g_m, f_m) - slope
        # tangent: + -> - on dynamic portions
        sc = np.where(dyn[:-1] & dyn[1:] & (delta[:-1] > 0) & (delta[1:] <= 0))[0]
        for j in sc:
            out.append(self._tangent(tab, s[j], s[j + 1], delta[j], delta[j + 1]))
        # discontinuities: jumps of the MVC
        db = np.abs(np.diff(mm))
        nb = np.maximum(np.concatenate([[0], db[:-1]]), np.concatenate([db[1:], [0]]))
        jump = fin[:-1] & fin[1:] & (db > 20 * nb + 1e-3 * np.maximum(mm[:-1], mm[1:]))
        for j in np.where(jump)[0]:
            out.append(self._discontinuity(tab, s[j], s[j + 1]))
        # velocity cap: where following it starts or stops being admissible, or dyn/cap switch
        cap = fin & ~dyn
        if np.any(cap):
            slide = cap & (2 * f_m <= slope + 1e-9 * np.abs(slope) + 1e-12) & (slope <= 2 * g_m + 1e-9 * np.abs(slope) + 1e-12)
            change = np.where((slide[:-1] != slide[1:]) | (dyn[:-1] != dyn[1:]))[0]
            for j in change:
                for k in (j, j + 1):
                    if fin[k]:
                        out.append(Candidate(float(s[k]), float(m[k]), "discontinuity"))
        # dynamic singularities
        out.extend(self._singular(tab))
        out.sort(key=lambda c: c.s)
        out = [c for c in out if 0.0 <= c.s <= 1.0 and np.isfinite(c.b) and c.b > 0]
        # candidates at one point (a singular point also shows as a tangent one): singular first
        rank = {"singular": 0, "discontinuity": 1, "tangent": 2}
        i = 0
        while i < len(out):
            j = i + 1
            while j < len(out) and out[j].s - out[j - 1].s <= SAME_S:
                j += 1
            out[i:j] = sorted(out[i:j], key=lambda c: rank.get(c.kind, 3))
            i = j
        return out

    def _tangent(self, tab, sa, sb, da, db) -> Candidate:
        e = 1e-6

        def delta(x):
            mv, can = tab.exact_mvc(np.array([x - e, x, x + e]))
            f, g = bounds(can.A[1:2], can.B[1:2], can.C[1:2], mv[1:2])
            am = g[0] if np.isfinite(g[0]) else f[0]
            return 2 * am - (mv[2] - mv[0]) / (2 * e), mv[1]

        try:
            lo, hi = delta(sa)[0], delta(sb)[0]
            if lo > 0 >= hi:
                x = brentq(lambda x: delta(x)[0], sa, sb, xtol=1e-13, rtol=1e-12)
            else:
                x = sa + (sb - sa) * da / (da - db)
            return Candidate(float(x), float(delta(x)[1]), "tangent")
        except (RuntimeError, ValueError):
            x = sa + (sb - sa) * da / (da - db)
            return Candidate(float(x), float(tab.mvc_at(x)), "tangent")

    def _discontinuity(self, tab, sa, sb) -> Candidate:
        """Bisect the jump of the MVC between sa and sb; the candidate is the lower side."""
        try:
            ma, mb = tab.exact_mvc(np.array([sa, sb]))[0]
            for _ in range(40):
                mid = 0.5 * (sa + sb)
                mm = tab.exact_mvc(np.array([mid]))[0][0]
                if abs(mm - ma) < abs(mm - mb):
                    sa, ma = mid, mm
                else:
                    sb, mb = mid, mm
            mv = np.array([ma, mb])
        except RuntimeError:
            mv = np.array([tab.mvc_at(sa), tab.mvc_at(sb)])
        x = sa if mv[0] <= mv[1] else sb
        return Candidate(float(x), float(min(mv)), "discontinuity")

    def _singular(self, tab: PhaseTable) -> list[Candidate]:
        A = tab.A
        out = []
        sgn = np.sign(A)
        cross = (sgn[:-1] * sgn[1:] < 0) | ((sgn[:-1] == 0) & (sgn[1:] != 0))
        for j, i in zip(*np.where(cross)):
            sa, sb = tab.s[j], tab.s[j + 1]
            x = sa if A[j, i] == 0 else sa + (sb - sa) * A[j, i] / (A[j, i] - A[j + 1, i])
            # a cheap pre-filter on the table: the row must be near-active on the MVC there
            Bi = tab.B[j, i] + (x - sa) / (sb - sa) * (tab.B[j + 1, i] - tab.B[j, i])
            Ci = tab.C[j, i] + (x - sa) / (sb - sa) * (tab.C[j + 1, i] - tab.C[j, i])
            if Bi <= 0:
                continue
            bstar = -Ci / Bi
            if not (0 < bstar <= tab.mvc_at(x) * (1 + 1e-2) + 1e-12):
                continue
            c = self._singular_exact(tab, i, x, sa, sb)
            if c is not None:
                out.append(c)
        return out

    def _singular_exact(self, tab, i, x, sa, sb) -> Candidate | None:
        e = 1e-6
        try:
            for _ in range(3):  # secant refinement of A_i(x) = 0 on exact rows
                can = tab.exact(np.array([x - e, x + e]))
                Aa, Ab = can.A[0, i], can.A[1, i]
                if Ab == Aa:
                    break
                x = float(np.clip(x - e - 2 * e * Aa / (Ab - Aa), sa, sb))
            can = tab.exact(np.array([x - e, x, x + e]))
            if can.A.shape[1] != tab.n_rows:
                raise RuntimeError
        except RuntimeError:
            return None
        A, B, C = can.A, can.B, can.C
        if B[1, i] <= 0:
            return None
        bstar = -C[1, i] / B[1, i]
        others = np.ones(A.shape[1], bool)
        others[i] = False
        m_others = mvc_rows(A[1:2, others], B[1:2, others], C[1:2, others], can.b_max[1:2])[0]
        if not (0 < bstar <= m_others * (1 + 1e-9)):
            return None
        dA, dB, dC = ((X[2, i] - X[0, i]) / (2 * e) for X in (A, B, C))
        den = dA + 2 * B[1, i]
        if den == 0:
            return None
        astar = -(dB * bstar + dC) / den
        f, g = bounds(A[1:2, others], B[1:2, others], C[1:2, others], np.array([bstar]))
        astar = float(np.clip(astar, f[0], g[0]))
        return Candidate(float(x), float(bstar), "singular", astar)

    # -- integration --------------------------------------------------------------------------
    def _from_candidate(self, tab, c: Candidate, direction: int, env: _Envelope) -> Curve | None:
        if (direction < 0 and c.s <= 0) or (direction > 0 and c.s >= 1):
            return None
        kind = "dec" if direction < 0 else "acc"
        lead = None
        s0, b0 = c.s, c.b * (1 - 1e-12)
        if c.kind == "singular" and c.a is not None:
            d = min(LEAD, 0.5 * (c.s if direction < 0 else 1 - c.s))
            s1 = c.s + direction * d
            b1 = c.b + 2 * c.a * (s1 - c.s)
            lead = (c.s, s1, c.b, c.a)
            s0, b0 = s1, min(b1, tab.mvc_at(s1) * (1 - 1e-12))
        cv = self._integrate(tab, s0, b0, direction, kind, origin=c.kind,
                             env=env if direction < 0 else None, lead=lead)
        if lead is not None:
            cv.lo, cv.hi = min(cv.lo, c.s), max(cv.hi, c.s)
        return cv

    def _integrate(self, tab: PhaseTable, s0: float, b0: float, direction: int, kind: str,
                   origin: str = "", env: _Envelope | None = None, lead=None) -> Curve:
        s_end = 1.0 if direction > 0 else 0.0
        if s0 == s_end:
            return Curve(kind, s0, s0, _dense(None, s0, b0, lead), origin, "end" if direction > 0 else "start", s0,
                         lead=lead, b0=b0)
        rhs_ab = tab.g if kind == "acc" else tab.f

        def rhs(s, y):
            return (2.0 * rhs_ab(s, y[0]),)

        def hit_mvc(s, y):
            m = tab.mvc_at(s)
            return -1.0 if m == np.inf else y[0] - m * (1 + MVC_TOL) - self._atol

        hit_mvc.terminal, hit_mvc.direction = True, 1

        def zero(s, y):
            return y[0]

        zero.terminal, zero.direction = True, -1
        events = [hit_mvc, zero]
        if env is not None:
            def meet(s, y):
                return y[0] - env.at(s)

            meet.terminal, meet.direction = True, 1
            events.append(meet)
        sol = solve_ivp(rhs, (s0, s_end), [b0], method="DOP853", rtol=self._rtol, atol=self._atol,
                        max_step=self._max_step, events=events, dense_output=True)
        s_stop = float(sol.t[-1])
        if sol.status == 1:
            hit = [k for k, te in enumerate(sol.t_events) if len(te)]
            stop = ("mvc", "zero", "meet")[hit[0]]
        elif sol.status == 0:
            stop = "end" if direction > 0 else "start"
        else:
            stop = "stuck"
        lo, hi = sorted((s0, s_stop))
        return Curve(kind, lo, hi, _dense(sol.sol, s0, b0, lead), origin, stop, s_stop, np.asarray(sol.t),
                     sol.sol, lead, b0)

    # -- output -------------------------------------------------------------------------------
    @staticmethod
    def _switch_points(S, b, who, curves, used) -> list[SwitchPoint]:
        out = []
        env_at = lambda x: float(np.interp(x, S, b))  # noqa: E731
        for c, bwd in used:
            if abs(env_at(c.s) - c.b) <= 1e-6 * c.b:
                out.append(SwitchPoint(c.s, float(np.sqrt(c.b)), c.kind))
        # acc -> dec: where the envelope passes from a g-curve to an f-curve
        kinds = np.array([cv.kind for cv in curves] + ["mvc"])
        kw = kinds[who]
        for k in np.where((kw[:-1] == "acc") & (kw[1:] == "dec"))[0]:
            x = float(S[k + 1]) if who[k + 1] < len(curves) else float(S[k])
            cv = curves[who[k + 1]]
            x = cv.stop_s if cv.stop == "meet" and abs(cv.stop_s - S[k]) < 2 * (S[k + 1] - S[k]) + 1e-12 else x
            if not any(abs(sp.s - x) < 1e-6 for sp in out):
                out.append(SwitchPoint(x, float(np.sqrt(env_at(x))), "acc-dec"))
        # one switch point per location: a singular point also shows as a sign change of Delta
        rank = {"singular": 0, "discontinuity": 1, "tangent": 2, "acc-dec": 3}
        out.sort(key=lambda sp: (rank[sp.kind], sp.s))
        kept: list[SwitchPoint] = []
        for sp in out:
            if not any(abs(sp.s - k.s) < 1e-4 for k in kept):
                kept.append(sp)
        kept.sort(key=lambda sp: sp.s)
        return kept


