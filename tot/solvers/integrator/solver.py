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
    3. Curves, each an upper bound on every admissible profile: forward from (0, b_0) with g;
       per candidate (in s order, skipping those already under the envelope) backward with f
       until it rises above the envelope built so far (curves intersect) or meets the MVC, and
       forward with g until it meets the MVC; finally backward from (1, b_1) with f.
       Adaptive DOP853 (scipy.integrate.solve_ivp, rtol 1e-12) in s with terminal events; the
       envelope the events compare with is the curves' own dense output. A curve follows the
       bound of its active row alone (smooth) and is restarted where another row takes over
       (a kink of a, by an event with margin KINK_TOL) and at the rows' own breaks (the path's
       knots, kinks of a row): no ODE step straddles a kink, whose dense output would miss the
       ODE's own a by ~1e-11 relative to b. The dense output is also checked against the MVC
       between the steps (SUBSTEPS per step).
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
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ...constraints import bounds
from ...constraints.discretization import grid_nodes
from ...constraints.mvc import mvc_rows
from ...errors import InfeasibleError, TotError
from ...problem import Problem
from ...result import SwitchPoint
from ..base import Profile, Solver, end_sets, register
from .curves import Candidate, Curve, _dense, _Envelope
from .exact_profile import Envelope as ExactEnvelope, build, exact_times, initial_nodes
from .exact_table import ExactTable
from .grid import grid_profile
from .phase import PhaseTable
from .switch_points import SAME_S, active_text, candidates

MVC_TOL = 1e-10  # relative: a curve has met the MVC when b > (1 + MVC_TOL) b_mvc
# straight lead-in out of a singular point (slope a*): its row excess grows as LEAD (1e-5: ~1e-5 f_y)
LEAD = 1e-8
MAX_PIECES = 400  # ODE restarts per curve (one per kink of a)
KINK_TOL = 1e-10  # relative: another row takes over a curve once it is tighter by this (a kink)
KINK_STEP = 1e-9  # rows tied at a point: the active one is the tighter this far along the curve
WELL_POSED = 1e-3  # a curve follows its active row alone while |A_i| >= this x max_s |A_i|
MAX_CANDIDATES = 256  # switch-point candidates at most (robot6_vel_acc: 37; 2 cos(2000 s) path: 2609, > 300 s)
SUBSTEPS = 8  # a curve's dense output is checked against the MVC at this many points per ODE step
DROP_SNAP = 1e-4  # a crossing this close to a rank drop of G, where the curves agree ...
DROP_BTOL = 1e-10  # ... to this (relative to b), is at the rank drop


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
            from ..stages import first_infeasible

            where = first_infeasible(problem, grid)
            if where is None or (err.s is not None and abs(where[0] - err.s) <= 1.0 / grid):
                raise
            raise InfeasibleError(f"{where[1]} (integrator: {err})", s=where[0]) from None

    def _bang_bang(self, problem: Problem, grid: int, table: int = 2000, rtol: float = 1e-12,
                   output: str = "exact", max_samples: int = 20_000, **options) -> Profile:
        problem.require_path()
        b0, b1 = problem.sdot_start ** 2, problem.sdot_end ** 2
        rest = [k for k, free in zip((0, 1), end_sets(problem)) if free[1] > free[0]]
        if rest:  # a = -(B b + C) / A is 0 / 0 there and the curves into that end are stiff
            raise TotError(f"integrator: the path is at rest at s = {rest[0]} (q' = 0, sdot free there); the "
                           "integrator does not handle such ends yet: use --solver reachability, collocation "
                           "or toppra", s=float(rest[0]))
        tab = ExactTable(problem, size=table)  # rows exact at every s (RowFit), not tied to grid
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
        if len(cands) > MAX_CANDIDATES:  # two ODE curves each: a path whose rows change this often
            raise TotError(f"integrator: {len(cands)} switch-point candidates along the path (more than "
                           f"{MAX_CANDIDATES}: the active constraint changes too often, e.g. an oscillating "
                           "path); use --solver reachability", s=float(cands[MAX_CANDIDATES].s))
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
        fns = ExactEnvelope(tab, curves, MVC_TOL, self._atol).fns  # (the MVC with the curves' MVC_TOL)
        S, crossings = self._crossings(S, fns, [cv.at for cv in curves] + [tab.mvc_at])
        S, crossings = self._at_drops(tab, S, crossings, fns)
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
        """One curve b' = 2 g (acc) or 2 f (dec) from (s0, b0) until the MVC, rest, the envelope
        (``env``) or the end. The ODE is restarted wherever the row that bounds a changes (a kink
        of a = g or f), and between restarts b' = 2 x the active row's bound (smooth; the event
        fires once another row is tighter by KINK_TOL): a DOP853 step across a kink has a dense
        output that misses the ODE's own a by ~1e-11 (relative to b) against ~1e-16 elsewhere,
        which the exact profile's Hermite segments would amplify by 1 / ds."""
        s_end = 1.0 if direction > 0 else 0.0
        if s0 == s_end:
            return Curve(kind, s0, s0, _dense(None, s0, b0, lead), origin, "end" if direction > 0 else "start", s0,
                         lead=lead, b0=b0)
        rhs_ab = tab.g if kind == "acc" else tab.f
        active = [-1]

        a_scale = np.max(np.abs(tab.A), axis=0)

        def rhs(s, y):  # the active row's bound (smooth), not g / f, so no step sees a kink ...
            i = active[0]
            if i >= 0:
                A, B, C = tab.row(s, i)
                if abs(A) >= WELL_POSED * a_scale[i]:
                    return (-2.0 * (B * y[0] + C) / A,)
            # ... except near a singular point of that row (A_i ~ 0: its bound alone is stiff)
            return (2.0 * rhs_ab(s, y[0]),)

        def hit_mvc(s, y):
            m = tab.mvc_at(s)
            return -1.0 if m == np.inf else y[0] - m * (1 + MVC_TOL) - self._atol

        hit_mvc.terminal, hit_mvc.direction = True, 1

        def zero(s, y):
            return y[0]

        zero.terminal, zero.direction = True, -1
        events, names = [hit_mvc, zero], ["mvc", "zero"]
        if env is not None:
            def meet(s, y):
                return y[0] - env.at(s)

            meet.terminal, meet.direction = True, 1
            events.append(meet)
            names.append("meet")
        sign = 1.0 if kind == "acc" else -1.0  # acc: g = min of upper bounds; dec: f = max of lower
        active[0] = _active_row(tab, s0, b0, kind, direction)

        def kink(s, y):  # > 0 once another row bounds a more tightly than the active one
            r = _row_bounds(tab, s, y[0], kind)
            i = active[0]
            if i < 0 or not np.isfinite(r[i]):
                return -1.0
            ri, r[i] = r[i], sign * np.inf
            rj = np.min(r) if sign > 0 else np.max(r)
            if not np.isfinite(rj):
                return -1.0
            # margin: rows equal up to rounding (duplicates) never take turns
            return sign * (ri - rj) - KINK_TOL * (abs(ri) + abs(rj)) - self._atol

        kink.terminal, kink.direction = True, 1
        events.append(kink)
        names.append("kink")
        pieces, kinks = [], []
        s, b = s0, b0
        breaks = np.asarray(getattr(tab, "breaks", ()), dtype=float)  # rows not smooth there: no step across
        drops, met = set(getattr(tab, "drops", ()).tolist() if hasattr(tab, "drops") else ()), False
        for _ in range(MAX_PIECES):
            ahead = breaks[breaks > s] if direction > 0 else breaks[breaks < s][::-1]
            stop_at = float(ahead[0]) if ahead.size else s_end
            sol = solve_ivp(rhs, (s, stop_at), [b], method="DOP853", rtol=self._rtol, atol=self._atol,
                            max_step=self._max_step, events=events, dense_output=True)
            t_last = float(sol.t[-1])
            if t_last != s or not pieces:  # (a zero-length first run: the curve ends where it starts)
                pieces.append(sol)
            if sol.status == 0 and stop_at != s_end:  # a break of the rows: continue from there
                s, b = stop_at, float(sol.y[0, -1])
                if env is not None and s in drops and b >= env.at(s) * (1 - DROP_BTOL) - self._atol:
                    met = True  # it meets the envelope at a rank drop, where both are tangent (a = a*)
                    break
                active[0] = _active_row(tab, s, b, kind, direction)
                kinks.append(s)
                continue
            if sol.status != 1:
                break
            if _event(sol, names) != "kink":  # the MVC, rest, the envelope: the curve ends
                break
            s_k, b_k = t_last, float(sol.y[0, -1])  # a kink: continue with the row that took over
            r = _row_bounds(tab, s_k, b_k, kind)
            r[active[0]] = sign * np.inf
            nxt = int(np.argmin(r) if sign > 0 else np.argmax(r))
            if s_k == s:  # no progress (rows tied at s): the row active just beyond s
                nxt = _active_row(tab, s_k, b_k, kind, direction, exclude=active[0])
                if nxt == active[0] or nxt < 0:
                    break
            active[0] = nxt
            kinks.append(s_k)
            s, b = s_k, b_k
        sol = _join(pieces) if pieces else None
        s_stop = float(pieces[-1].t[-1]) if pieces else s0
        last = pieces[-1] if pieces else None
        if last is None:
            stop = "stuck"
        elif last.status == 1:
            stop = _event(last, names)
            stop = "stuck" if stop == "kink" else stop  # out of pieces
        elif last.status == 0:
            stop = "end" if direction > 0 else "start"
        else:
            stop = "stuck"
        stop = "meet" if met else stop
        nodes = np.concatenate([np.asarray(p.t) for p in pieces]) if pieces else np.array([s0])
        if sol is not None and s_stop != s0:  # the MVC between the steps (events see only step ends)
            cross = self._first_above_mvc(tab, sol, nodes, s0, s_stop)
            if cross is not None:
                s_stop, stop = cross, "mvc"
                nodes = nodes[(nodes - s0) * (s_stop - nodes) >= 0]
                kinks = [x for x in kinks if (x - s0) * (s_stop - x) >= 0]
        lo, hi = sorted((s0, s_stop))
        cv = Curve(kind, lo, hi, _dense(sol, s0, b0, lead), origin, stop, s_stop, nodes, sol, lead, b0)
        cv.kinks = np.asarray(kinks, dtype=float)
        return cv

    def _first_above_mvc(self, tab, sol, nodes, s0, s1):
        """The first s from s0 toward s1 where the curve is above b_mvc (1 + MVC_TOL) + atol,
        its dense output checked at SUBSTEPS points per ODE step (a curve that rises above the MVC
        and back within one step, e.g. from a point just before a tangency, is not an event)."""
        u = np.linspace(0.0, 1.0, SUBSTEPS + 1)[1:]
        t = np.sort(np.unique(np.concatenate([nodes, [s0, s1]])))
        x = (t[:-1, None] + np.diff(t)[:, None] * u[None, :]).ravel()
        x = x if s1 > s0 else x[::-1]
        x = x[(x - s0) * (s1 - x) > 0]
        if not x.size:
            return None

        def excess(y):
            y = np.atleast_1d(y)
            return np.asarray(sol(y)).reshape(-1) - tab.mvc_on(y) * (1 + MVC_TOL) - self._atol

        with np.errstate(invalid="ignore"):
            up = np.flatnonzero(excess(x) > 0)
        if not up.size:
            return None
        k = int(up[0])
        prev = s0 if k == 0 else float(x[k - 1])
        try:
            return float(brentq(lambda y: float(excess(y)[0]), *sorted((prev, float(x[k]))), xtol=1e-15))
        except ValueError:
            return prev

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




def _event(sol, names) -> str:
    """The terminal event that ended a solve_ivp run (the one at its last time)."""
    hit = [k for k, te in enumerate(sol.t_events) if len(te) and te[-1] == sol.t[-1]]
    hit = hit or [k for k, te in enumerate(sol.t_events) if len(te)]
    return names[hit[0]]


def _row_bounds(tab, s: float, b: float, kind: str) -> np.ndarray:
    """The bound each row puts on a at (s, b): upper rows (A > 0) for acc, lower rows for dec;
    the others +inf (acc) / -inf (dec)."""
    A, B, C = tab.rows(s)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = -(B * b + C) / A
    if kind == "acc":
        return np.where(A > 0, r, np.inf)
    return np.where(A < 0, r, -np.inf)


def _active_row(tab, s: float, b: float, kind: str, direction: int, exclude: int = -1) -> int:
    """The row that bounds a just beyond s (in ``direction``): ties at s broken a step KINK_STEP
    along the curve's tangent."""
    r = _row_bounds(tab, s, b, kind)
    if exclude >= 0:
        r[exclude] = np.inf if kind == "acc" else -np.inf
    pick = np.argmin if kind == "acc" else np.argmax
    best = r[pick(r)]
    if not np.isfinite(best):
        return -1
    tied = np.flatnonzero(np.abs(r - best) <= 1e-12 * (1 + abs(best)))
    if len(tied) > 1:
        x = s + direction * KINK_STEP
        r2 = _row_bounds(tab, x, b + 2 * best * (x - s), kind)[tied]
        return int(tied[pick(r2)])
    return int(pick(r))


def _join(pieces):
    """One OdeSolution from consecutive solve_ivp runs (each starting where the last ended)."""
    if len(pieces) == 1:
        return pieces[0].sol
    from scipy.integrate._ivp.common import OdeSolution

    pieces = [p for p in pieces if p.t[-1] != p.t[0]] or pieces[:1]
    if len(pieces) == 1:
        return pieces[0].sol
    ts, ip = [pieces[0].sol.ts], list(pieces[0].sol.interpolants)
    for p in pieces[1:]:
        ts.append(p.sol.ts[1:])
        ip += list(p.sol.interpolants)
    return OdeSolution(np.concatenate(ts), ip)
