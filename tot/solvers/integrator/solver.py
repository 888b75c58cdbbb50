"""Switching-point integrator: the bang-bang solution of Theorem 2, computed directly.

Phase plane (s, b = sdot^2), db/ds = 2 sddot = 2 a. Admissible a: f(s, b) <= a <= g(s, b)
(tot.solvers.integrator.phase). The time-optimal profile uses a = g (maximum acceleration) or a = f
(maximum deceleration) and switches between them at points on the MVC (Bobrow; Slotine & Yang;
Pham's TOPP for dynamic singularities):

    1. Rows exact at every s: tot.solvers.integrator.phase.RowFit, piecewise Chebyshev interpolants of
       the rows (degree 16) on panels bisected until they match the exactly evaluated rows at
       interleaved check points to 1e-11 (relative), so the ODE sees the rows themselves, not
       a piecewise-linear table. The MVC at any s is Newton on those rows (exact). Free / minmax
       allocation with more zonotope facets than FACET_LIMIT: the rows are the edges of the LP
       polygons P(s) at table points (tot.solvers.integrator.polygon), exact in closed form elsewhere.
    2. Switch-point candidates on the MVC (tot.solvers.integrator.switch_points): tangent points
       (Delta = 2 a_mvc - b_mvc' changes sign from + to -, or the MVC kinks there),
       discontinuities (jumps of the MVC, the path's knots, and on the velocity cap of
       first-order limits: where following it starts or stops being admissible, where the MVC
       changes between the cap and the rows, where the limiting joint changes), dynamic
       singularities (A_i = 0 on the MVC, left along the L'Hopital slope a*), all located on
       exactly evaluated rows.
    3. Curves (tot.solvers.integrator.integrate), each an upper bound on every admissible
       profile: forward from (0, b_0) with g;
       per candidate (in s order, skipping those already under the envelope) backward with f
       until it rises above the envelope built so far (curves intersect) or meets the MVC, and
       forward with g until it meets the MVC; finally backward from (1, b_1) with f.
       Adaptive DOP853 (scipy.integrate.solve_ivp, rtol 1e-12) in s with terminal events; the
       envelope the events compare with is the curves' own dense output. A curve follows the
       bound of its active row alone (smooth) and is restarted where another row takes over
       (a kink of a, by an event with margin KINK_TOL) and at the rows' own breaks (the path's
       knots, kinks of a row): no ODE step straddles a kink, whose dense output would miss the
       ODE's own a by ~1e-11 relative to b. The dense output is also checked against the MVC
       between the steps (SUBSTEPS per step). At an end at rest (q' = 0: tot.path.paths.rest_ends,
       sdot free there) the rows' a-coefficient M q' vanishes, so b_0 (b_1) is the largest b the
       rows B b + C <= 0 admit there; the curve leaves it along a straight lead-in (the ODE is
       0 / 0 at the end, and contracts onto this curve beyond it) and curves stop at REST_CAP x
       the MVC's scale (a ~ 1 / q' into the other rest end).
    4. The profile is the lower envelope of all curves and the MVC, sampled at every output
       point, ODE step, curve end, candidate and crossing (crossings located by Brent's method);
       the MVC counts as b_mvc (1 + MVC_TOL) + atol there (the curves' own stopping rule), so a
       curve touching it within rounding is not cut by a sliver of MVC.
       It is checked against the rows (a failure names s and the reason: the MVC reaches zero,
       integration stuck at a singularity, no switch point found).
    5. Output. ``output="exact"`` (default): the exact profile itself
       (tot.solvers.integrator.exact_profile): nodes = the output grid (N = grid uniform segments) and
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

from ...constraints import bounds
from ...constraints.discretization import grid_nodes
from ...constraints.mvc import mvc_rows
from ...errors import InfeasibleError, TotError
from ...problem import Problem
from ...result import SwitchPoint
from ..base import Profile, Solver, end_sets, register
from .curves import Candidate, Curve, _Envelope
from .exact_profile import Envelope as ExactEnvelope, build, exact_times, initial_nodes
from .integrate import DROP_BTOL, MVC_TOL, REST_CAP, CurveIntegration, _rest_b
from .exact_table import ExactTable
from .grid import grid_profile
from .phase import PhaseTable
from .switch_points import SAME_S, active_text, candidates

MAX_CANDIDATES = 256  # switch-point candidates at most (robot6_vel_acc: 37; 2 cos(2000 s) path: 2609, > 300 s)
DROP_SNAP = 1e-4  # a crossing this close to a rank drop of G, where the curves agree to DROP_BTOL, is at it


@register
class IntegratorSolver(CurveIntegration, Solver):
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
            from ..stages import first_infeasible

            where = first_infeasible(problem, grid)
            if where is None or (err.s is not None and abs(where[0] - err.s) <= 1.0 / grid):
                raise
            raise InfeasibleError(f"{where[1]} (integrator: {err})", s=where[0]) from None

    def _bang_bang(self, problem: Problem, grid: int, table: int = 2000, rtol: float = 1e-12,
                   output: str = "exact", max_samples: int = 20_000, **options) -> Profile:
        problem.require_path()
        b0, b1 = problem.sdot_start ** 2, problem.sdot_end ** 2
        rest = [free[1] > free[0] for free in end_sets(problem)]  # q' = 0: sdot free there
        tab = ExactTable(problem, size=table)  # rows exact at every s (RowFit), not tied to grid
        b0 = _rest_b(tab, 0.0) if rest[0] else b0
        b1 = _rest_b(tab, 1.0) if rest[1] else b1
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
        self._cap = REST_CAP * scale if any(rest) else np.inf  # a ~ 1 / q' into a rest end: b -> inf

        cands = self._candidates(tab)
        if len(cands) > MAX_CANDIDATES:  # two ODE curves each: a path whose rows change this often
            raise TotError(f"integrator: {len(cands)} switch-point candidates along the path (more than "
                           f"{MAX_CANDIDATES}: the active constraint changes too often, e.g. an oscillating "
                           "path); use --solver reachability", s=float(cands[MAX_CANDIDATES].s))
        env = _Envelope()
        curves: list[Curve] = []
        used: list[tuple[Candidate, Curve]] = []
        clean: list[Candidate] = []

        first = (self._from_rest(tab, 0.0, b0, +1, None) if rest[0]
                 else self._integrate(tab, 0.0, b0, +1, "acc", origin="start"))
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
        last = (self._from_rest(tab, 1.0, b1, -1, env) if rest[1]
                else self._integrate(tab, 1.0, b1, -1, "dec", origin="end", env=env))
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
        fns = ExactEnvelope(tab, curves, MVC_TOL, self._atol).fns  # (the MVC with the curves' MVC_TOL)
        S, crossings = self._crossings(S, fns, [cv.at for cv in curves] + [tab.mvc_at])
        S, crossings = self._at_drops(tab, S, crossings, fns)
        S, b, who = self._sample(S, fns)
        if np.any(b >= self._cap * (1 - 1e-6)):  # (never without a rest end: the cap is inf)
            k = int(np.argmax(b >= self._cap * (1 - 1e-6)))
            raise TotError(f"integrator: the curves out of the rest ends do not meet below b = {self._cap:.3g} "
                           f"(near s = {S[k]:.6g}); use --solver reachability", s=float(S[k]))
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
            S, b, a, a_end, dt, _ = build(ExactEnvelope(tab, curves, MVC_TOL, self._atol), nodes, max_nodes=max(max_samples, len(nodes)),
                                          refine=max_samples > 0)
            b[0], b[-1] = b0, b1
            info.update(duration_optimum=float(np.sum(dt)), samples=len(S))
            return Profile(S, b, a=a, a_end=a_end, mvc_b=tab.mvc_on(S), switch_points=switch, **info)
        if output not in ("grid", "certified"):
            raise TotError(f"integrator: output must be 'exact' or 'grid', not {output!r}")
        env_x = ExactEnvelope(tab, curves, MVC_TOL, self._atol)
        info["duration_optimum"] = float(np.sum(exact_times(env_x, S, b, env_x.owners(S))))
        # the largest admissible constant-a profile on the output grid under the exact one
        s_out = grid_nodes(problem, int(grid))  # (rank drops of G as nodes, as the grid solvers')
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

    def _at_drops(self, tab, S, crossings, fns):
        """A crossing within DROP_SNAP of a rank drop of G where the two curves agree (to
        DROP_BTOL b + atol) is at the rank drop: both have a = a*(b) there (f = g), so they are
        tangent and the root of their difference lies ~sqrt(rounding) off it (6e-9 for a 1e-15
        difference); a segment that short next to the drop has a Hermite a of rounding noise,
        which the tensions (~ row excess / sigma_min there) amplify to ~65 N."""
        drops = getattr(tab, "drops", np.zeros(0))
        if not drops.size or not crossings.size:
            return S, crossings
        keep, add = np.ones(len(crossings), dtype=bool), []
        for i, x in enumerate(crossings):
            d = float(drops[np.argmin(np.abs(drops - x))])
            w = abs(x - d)
            if w == 0 or w > DROP_SNAP:
                continue
            side = np.array([min(x, d) - w, max(x, d) + w])
            vals = np.vstack([fn(side) for fn in fns])
            I, J = np.argmin(vals, axis=0)
            at = [float(fns[o](np.array([d]))[0]) for o in (I, J)]
            if I != J and abs(at[0] - at[1]) <= DROP_BTOL * max(at) + self._atol:
                keep[i] = False
                add.append(d)
        if keep.all():
            return S, crossings
        S = np.union1d(S[~np.isin(S, crossings[~keep])], add)
        return S, np.union1d(crossings[keep], add)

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
                               f"curve leaves the MVC there ({active_text(tab, sing[0])})", s=sing[0])
            raise TotError(f"no switch point found: the profile would have to follow the MVC at "
                           f"s = {sk:.6g}, which is not admissible (relative row excess {v[k]:.2g}; "
                           f"{active_text(tab, sk)})", s=sk)
        if np.any(b[1:-1] <= 0):
            k = int(np.argmax(b[1:-1] <= 0)) + 1
            raise TotError(f"the profile reaches sdot = 0 at s = {S[k]:.6g}", s=float(S[k]))

    # -- candidates ---------------------------------------------------------------------------
    def _candidates(self, tab: PhaseTable) -> list[Candidate]:
        return candidates(tab)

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
