"""The integrator's curves (Sec. 5, step 3 of tot.solvers.integrator.solver): b' = 2 g (maximum
acceleration) or 2 f (maximum deceleration) from a point, adaptive DOP853 with terminal events
(the MVC, sdot = 0, the envelope, a kink of a where another row takes over), restarted at every
kink and break of the rows; out of a singular point and out of a rest end (q' = 0, where the rows'
a-coefficient vanishes and b starts at the largest b the rows admit) along a straight lead-in."""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ...constraints.mvc import mvc_rows
from ...errors import InfeasibleError, TotError
from .curves import Candidate, Curve, _dense, _Envelope
from .phase import PhaseTable

MVC_TOL = 1e-10  # relative: a curve has met the MVC when b > (1 + MVC_TOL) b_mvc
# straight lead-in out of a singular point (slope a*): its row excess grows as LEAD (1e-5: ~1e-5 f_y)
LEAD = 1e-8
MAX_PIECES = 400  # ODE restarts per curve (one per kink of a)
KINK_TOL = 1e-10  # relative: another row takes over a curve once it is tighter by this (a kink)
KINK_STEP = 1e-9  # rows tied at a point: the active one is the tighter this far along the curve
WELL_POSED = 1e-3  # a curve follows its active row alone while |A_i| >= this x max_s |A_i|
SUBSTEPS = 8  # a curve's dense output is checked against the MVC at this many points per ODE step
DROP_BTOL = 1e-10  # relative to b: a curve at a rank drop of G within this of the envelope meets it there
REST_LEAD = 1e-7  # straight lead-in out of a rest end (q' = 0)
REST_CAP = 1e6  # with a rest end: a curve stops at b = REST_CAP x the MVC's scale (a ~ 1/q' into a rest end)
REST_WORK = 200_000  # with a rest end: ODE right-hand sides per curve at most (a stiff curve out of it: a
# single pulley link, r = 0.1, ran past 100 s; fig2_system1 and two_link_pulley need far fewer)


class CurveIntegration:
    """The curves of IntegratorSolver (a mixin: self._rtol, _atol, _max_step and _cap are set per solve)."""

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

    def _from_rest(self, tab, s_r: float, b_r: float, direction: int, env) -> Curve:
        """The curve out of a rest end (q'(s_r) = 0): there every row's a-coefficient A = M q'
        vanishes, so b_r is the largest b the rows admit (_rest_b) and the ODE is 0 / 0; a straight
        lead-in of REST_LEAD with the slope a that solves the active row at its far end (as the
        singular points' L'Hopital slope), then the ODE (it contracts toward this curve, ~ s^-2)."""
        kind = "acc" if direction > 0 else "dec"
        s1 = s_r + direction * REST_LEAD
        i = _active_row(tab, s1, b_r, kind, direction)
        if i < 0:
            raise TotError(f"integrator: no row bounds the path acceleration next to the rest end s = {s_r:g}",
                           s=s_r)
        A, B, C = tab.row(s1, i)
        a = -(B * b_r + C) / (A + 2 * B * (s1 - s_r))  # a on the row at (s1, b_r + 2 a (s1 - s_r))
        lead = (s_r, s1, b_r, float(a))
        cv = self._integrate(tab, s1, b_r + 2 * a * (s1 - s_r), direction, kind,
                             origin="start" if direction > 0 else "end", env=env, lead=lead)
        cv.lo, cv.hi = min(cv.lo, s_r), max(cv.hi, s_r)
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

        work = [0]

        def rhs(s, y):  # the active row's bound (smooth), not g / f, so no step sees a kink ...
            if self._cap != np.inf:  # a path at rest at an end: bounded work (the curves may be stiff)
                work[0] += 1
                if work[0] > REST_WORK:
                    raise TotError(f"integrator: the curve through s = {s:.6g} out of a rest end (q' = 0) "
                                   f"needs more than {REST_WORK} steps (stiff there); use --solver "
                                   "reachability or collocation", s=float(s))
            i = active[0]
            if i >= 0:
                A, B, C = tab.row(s, i)
                if abs(A) >= WELL_POSED * a_scale[i]:
                    return (-2.0 * (B * y[0] + C) / A,)
            # ... except near a singular point of that row (A_i ~ 0: its bound alone is stiff)
            return (2.0 * rhs_ab(s, y[0]),)

        def hit_mvc(s, y):
            m = tab.mvc_at(s)
            if m == np.inf:  # (the cap: only with a rest end, where the curve into it blows up)
                return -1.0 if self._cap == np.inf else y[0] - self._cap
            return y[0] - m * (1 + MVC_TOL) - self._atol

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


def _rest_b(tab, s: float) -> float:
    """The largest b the rows admit at a rest end s (q'(s) = 0): their a-coefficient A = M q'
    vanishes there (exactly, up to rounding), so each row is B b + C <= 0 alone."""
    ex = PhaseTable.exact(tab, np.array([s]))
    A = np.zeros_like(np.asarray(ex.A, dtype=float))
    b = float(np.asarray(mvc_rows(A, ex.B, ex.C, ex.b_max)).reshape(-1)[0])
    if not b > 0 or not np.isfinite(b):
        raise InfeasibleError(f"the rows admit no motion out of the rest end s = {s:g} (largest b there: {b:g})",
                              s=s)
    return b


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
