"""The integrator's exact profile as a Profile: nodes, exact b, exact one-sided a, refinement.

The time-optimal profile is the lower envelope of the integrator's curves (b(s) of the ODE
b' = 2 g or 2 f, dense output) and the MVC. On every interval between neighbouring nodes one
of them is lowest (its ``owner``); its path acceleration is exact there:

    acc curve:  a = g(s, b(s)),   dec curve:  a = f(s, b(s))      (rows of the ExactTable)
    lead-in:    a = the singular point's L'Hopital slope a*      (b linear)
    MVC:        a = b_mvc'(s) / 2                               (central difference)

The returned Profile has at every node the exact b and on every segment the exact one-sided
accelerations: a at its start (the right limit), a_end at its end (the left limit), so b is the
cubic Hermite of tot.hermite through them (O(ds^4) in b, O(ds^3) in a). The nodes are the output
grid, every curve end, switch-point candidate and crossing (the envelope changes owner only at
nodes); then every segment is bisected until

    b:     its Hermite b at w = 1/4, 1/2, 3/4 matches the owner's b to B_RTOL (relative) plus
           B_FLOOR max b (the ODE's absolute accuracy; near rest no bisection could do better);
    rows:  the Hermite (a, b) at w = 1/4, 1/2, 3/4 exceed no row by more than ROW_TOL (relative
           to the row's scale; near a rank drop of G times sigma_min(G) / sigma_1, since the
           tensions there are the rows' excess over sigma_min: ExactTable.tension_weight) beyond
           the exact profile's own excess there: what the certificate checks, with margin.
           A segment within its own width of a rank drop of G is split again only while
           splitting shrinks that excess (by CONVERGE): below some width next to the drop the
           Hermite a is the rounding of b over ds, which splitting makes worse.

A segment in which the active row of its curve changes (a kink of a) is split at the kink
(Brent's method on the two rows' bounds along the curve), any other failing one at its midpoint;
the budget is ``max_nodes``, and segments narrower than MIN_WIDTH are not split (there the
Hermite a, differences of the ODE's b over ds, would be rounding noise).
"""
from __future__ import annotations

import numpy as np

from ...constraints.mvc import bounds
from ...errors import TotError
from ...hermite import hermite_b, hermite_db

B_RTOL = 1e-11  # Hermite b vs the owner's b inside a segment (relative) ...
B_FLOOR = 1e-12  # ... plus this fraction of max b (the ODE's absolute accuracy: atol)
ROW_TOL = 1e-8  # relative row excess of the Hermite (a, b) inside a segment
CONVERGE = 0.5  # near a rank drop: a segment whose split did not shrink its row excess by this is kept
CHECK_W = np.array([0.25, 0.5, 0.75])
NEAR = 1e-9  # a grid point this close to a switch point or curve end is dropped
LINEAR_BELOW = 1e-9  # segments narrower than this: constant a (their Hermite a would be noise)
LEAD_SLACK = 1e-12  # nodes this close to a singular lead-in's ends take its slope
MIN_WIDTH = 1e-7  # narrower, the Hermite a (differences of b over ds) is rounding noise
GL_X, GL_W = np.polynomial.legendre.leggauss(16)
GL_U, GL_WU = 0.5 * (GL_X + 1), 0.5 * GL_W  # on [0, 1]


class Envelope:
    """The curves (tot.solvers.integrator.Curve) and the MVC as owners 0 .. n - 1, n."""

    def __init__(self, tab, curves, rtol: float = 0.0, atol: float = 0.0):
        """The MVC owner is b_mvc (1 + rtol) + atol: a curve that reaches the MVC only to within
        that (where its integration does not stop, tot.solvers.integrator.MVC_TOL) keeps owning
        the envelope, so rounding of the MVC at a touching point cannot leave a sliver of MVC
        whose a (differences of b over a width of ~1e-12) would be noise."""
        self.tab, self.curves = tab, curves
        self.fns = list(curves) + [lambda x: tab.mvc_on(x) * (1 + rtol) + atol]
        self.kinds = [cv.kind for cv in curves] + ["mvc"]

    def owners(self, S: np.ndarray) -> np.ndarray:
        """The lowest function on each interval of S (at its midpoint)."""
        mid = 0.5 * (S[:-1] + S[1:])
        return np.argmin(np.vstack([fn(mid) for fn in self.fns]), axis=0)

    def owners_of(self, S: np.ndarray, k: np.ndarray) -> np.ndarray:
        """The lowest function on the intervals k of S."""
        mid = 0.5 * (S[k] + S[k + 1])
        return np.argmin(np.vstack([fn(mid) for fn in self.fns]), axis=0)

    def value(self, o: int, s: np.ndarray) -> np.ndarray:
        """b of owner o at s; a curve's s clipped to its span (a node within rounding of a
        curve's end belongs to it)."""
        if o < len(self.curves):
            cv = self.curves[o]
            s = np.clip(s, cv.lo, cv.hi)
        return self.fns[o](s)

    def b(self, own: np.ndarray, s: np.ndarray) -> np.ndarray:
        """b of owner own[i] at s[i]."""
        out = np.empty(len(s))
        for o in np.unique(own):
            m = own == o
            out[m] = self.value(o, s[m])
        return out

    def split_points(self, own, s0, s1) -> np.ndarray:
        """Where to split the segments [s0, s1] (owners own): where the active row of an acc /
        dec curve changes inside (a kink of a, found by Brent's method on the two rows' bounds
        along the curve), else the midpoint. Bisecting at a kink would only shrink the segment
        until the Hermite a is rounding noise of b over ds."""
        from scipy.optimize import brentq

        out = 0.5 * (s0 + s1)
        cand = np.array([self.kinds[o] in ("acc", "dec") and self.curves[o].lead is None for o in own], dtype=bool)
        if not np.any(cand):
            return out
        idx = np.flatnonzero(cand)
        x = np.concatenate([s0[idx], s1[idx]])
        oo = np.concatenate([own[idx], own[idx]])
        A, B, C = self.tab.rows_on(x)
        bx = self.b(oo, x)
        act = np.empty(len(x), dtype=int)
        for kind, pick in (("acc", np.argmin), ("dec", np.argmax)):
            m = np.array([self.kinds[o] == kind for o in oo], dtype=bool)
            if np.any(m):
                act[m] = pick(_bound_rows(A[m], B[m], C[m], bx[m], kind), axis=1)
        n_c = len(idx)
        for q in np.flatnonzero(act[:n_c] != act[n_c:]):
            n, i, j = idx[q], int(act[q]), int(act[n_c + q])
            o, kind = own[n], self.kinds[own[n]]

            def phi(y, i=i, j=j, o=o, kind=kind):
                yy = np.array([y])
                Ay, By, Cy = self.tab.rows_on(yy)
                r = _bound_rows(Ay, By, Cy, self.value(o, yy), kind)[0]
                return float(r[i] - r[j])

            try:
                fa, fb = phi(s0[n]), phi(s1[n])
                if np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0:
                    y = brentq(phi, s0[n], s1[n], xtol=1e-14, rtol=1e-15)
                    width = s1[n] - s0[n]
                    if s0[n] + 1e-6 * width < y < s1[n] - 1e-6 * width:
                        out[n] = y
            except ValueError:
                pass
        return out

    def a(self, own: np.ndarray, s: np.ndarray, b: np.ndarray, side=0, width=None) -> np.ndarray:
        """Exact path acceleration of owner own[i] at (s[i], b[i]). On the MVC, b_mvc' / 2 by
        differences: central (side 0), or one-sided of second order into the segment (side +1
        at a segment's start, -1 at its end; step at most a quarter of ``width``), so a kink of
        the MVC at a node (a singular point) is not smeared across it."""
        tab = self.tab
        out = np.empty(len(s))
        for o in np.unique(own):
            m = np.flatnonzero(own == o)
            kind = self.kinds[o]
            if kind == "mvc":
                e = np.full(len(m), 1e-6) if width is None else np.minimum(1e-6, 0.25 * width[m])
                x = s[m]
                if side == 0:
                    lo, hi = np.maximum(x - e, 0.0), np.minimum(x + e, 1.0)
                    out[m] = 0.5 * (tab.mvc_on(hi) - tab.mvc_on(lo)) / (hi - lo)
                else:
                    f0, f1, f2 = (tab.mvc_on(x + side * j * e) for j in (0, 1, 2))
                    out[m] = 0.5 * side * (-3 * f0 + 4 * f1 - f2) / (2 * e)
                continue
            A, B, C = tab.rows_on(s[m])
            f, g = bounds(A, B, C, b[m])
            out[m] = g if kind == "acc" else f
            lead = self.curves[o].lead
            if lead is not None:
                sa, sb, _, a_lead = lead
                # (a node merged with the singular point to 1e-12 is on the lead: g there is 0 / 0)
                inside = (s[m] >= min(sa, sb) - LEAD_SLACK) & (s[m] <= max(sa, sb) + LEAD_SLACK)
                out[m[inside]] = a_lead
        return out


def _bound_rows(A, B, C, b, kind):
    """Per row the bound it puts on a at b (K, r): upper rows for "acc" (g = min), lower rows
    for "dec" (f = max); rows that do not bound a on that side are +inf / -inf."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = -(B * b[:, None] + C) / A
    if kind == "acc":
        return np.where(A > 0, ratio, np.inf)
    return np.where(A < 0, ratio, -np.inf)


def initial_nodes(grid: int, curves, candidates, crossings) -> np.ndarray:
    """The output grid (grid uniform segments) and every curve end (and singular lead-in end),
    kink (where the row bounding a changes), switch-point candidate and crossing; grid points within NEAR of one of those dropped (a
    segment that short has a Hermite a of rounding noise), points closer than 1e-12 merged."""
    ends = [x for cv in curves for x in (cv.lo, cv.hi, cv.stop_s)]
    ends += [x for cv in curves if cv.lead is not None for x in cv.lead[:2]]
    ends += [x for cv in curves for x in getattr(cv, "kinks", ())]  # where a curve's active row changes
    special = np.concatenate([ends, candidates, crossings])
    special = np.unique(np.clip(special[np.isfinite(special)], 0.0, 1.0))
    grid_pts = np.linspace(0.0, 1.0, int(grid) + 1)
    if special.size:
        j = np.clip(np.searchsorted(special, grid_pts), 1, len(special)) - 1
        gap = np.minimum(np.abs(grid_pts - special[j]), np.abs(grid_pts - special[np.minimum(j + 1, len(special) - 1)]))
        grid_pts = grid_pts[(gap > NEAR) | (grid_pts == 0.0) | (grid_pts == 1.0)]
    nodes = np.unique(np.concatenate([grid_pts, special]))
    nodes = nodes[np.r_[True, np.diff(nodes) > 1e-12]]
    nodes[-1] = 1.0
    return nodes


def exact_times(env: Envelope, S: np.ndarray, b: np.ndarray, own: np.ndarray, k=None) -> np.ndarray:
    """Time of the intervals k (default: all) of the nodes S, int ds / sqrt(b) by 16-point
    Gauss-Legendre on each interval's own function, with s = s_0 + ds u^2 from an end where b
    vanishes."""
    k = np.arange(len(S) - 1) if k is None else k
    x0, x1, own = S[k], S[k + 1], own[k]
    L = x1 - x0
    from_lo = b[k] <= b[k + 1]  # u = v^2 toward the smaller end: exact at rest, smooth elsewhere
    x = np.where(from_lo[:, None], x0[:, None] + L[:, None] * GL_U[None, :] ** 2,
                 x1[:, None] - L[:, None] * GL_U[None, :] ** 2)
    jac = 2 * L[:, None] * GL_U[None, :]
    dt = np.zeros(len(L))
    for o in np.unique(own):
        m = own == o
        bb = np.asarray(env.value(o, x[m].ravel()), dtype=float).reshape(x[m].shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            dt[m] = np.sum(GL_WU[None, :] * jac[m] / np.sqrt(np.maximum(bb, 0.0)), axis=1)
    if not np.all(np.isfinite(dt)):
        j = int(np.argmax(~np.isfinite(dt)))
        raise TotError(f"the profile rests inside the path near s = {x0[j]:.6g}", s=float(x0[j]))
    return dt


def _check(env: Envelope, S, b, a0, a1, own, k, row_tol, b_rtol, b_floor) -> np.ndarray:
    """For segments k: does the representation (tot.hermite: the cubic where a_end != a, else
    linear b) at CHECK_W miss the owner's exact b by more than b_rtol (relative, plus b_floor)
    or exceed a row by more than row_tol?"""
    s0, s1, b0, b1, p, q = S[k], S[k + 1], b[k], b[k + 1], a0[k], a1[k]
    h = s1 - s0
    cv = (p != q)[:, None]
    m0, m1 = (2 * p * h)[:, None], (2 * q * h)[:, None]
    u = CHECK_W[None, :]
    ss = s0[:, None] + h[:, None] * u
    bb = np.where(cv, hermite_b(b0[:, None], b1[:, None], m0, m1, u), b0[:, None] + u * (b1 - b0)[:, None])
    aa = np.where(cv, hermite_db(b0[:, None], b1[:, None], m0, m1, u) / (2 * h[:, None]), p[:, None])
    w = np.repeat(h, len(CHECK_W))
    ex = env.b(np.repeat(own[k], len(CHECK_W)), ss.ravel()).reshape(ss.shape)
    bad_b = \
        ~np.all(np.abs(bb - ex) <= b_rtol * np.abs(ex) + b_floor, axis=1)
    v = env.tab.violation(ss.ravel(), aa.ravel(), bb.ravel()).reshape(ss.shape)
    # the exact profile's own excess there (within the ODE's and the fit's accuracy of a row)
    own_k = np.repeat(own[k], len(CHECK_W))
    v_ex = env.tab.violation(ss.ravel(), env.a(own_k, ss.ravel(), ex.ravel(), 0, w), ex.ravel()).reshape(ss.shape)
    weight = getattr(env.tab, "tension_weight", None)  # near a rank drop of G: tensions ~ rows / sigma_min
    tol = row_tol if weight is None else row_tol * weight(ss)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.max((v - v_ex) / tol, axis=1)
    return bad_b | ~np.all(v <= v_ex + tol, axis=1), np.where(np.isnan(ratio), np.inf, ratio)


def build(env: Envelope, S: np.ndarray, max_nodes: int = 20_000, row_tol: float = ROW_TOL,
          b_rtol: float = B_RTOL, refine: bool = True):
    """(S, b, a, a_end, dt_exact, own) on the nodes S, bisected until every segment passes
    (or the node budget is spent). Each round checks only the segments it created."""
    S = np.asarray(S, dtype=float)
    own = env.owners(S)
    b = np.maximum(env.b(np.concatenate([own, own[-1:]]), S), 0.0)
    a0 = env.a(own, S[:-1], b[:-1], +1, np.diff(S))  # right limits at the segment starts
    a1 = env.a(own, S[1:], b[1:], -1, np.diff(S))  # left limits at the segment ends
    b_floor = B_FLOOR * float(np.max(b))  # the ODE's own absolute accuracy (its atol)
    k = np.arange(len(S) - 1)
    drops = np.asarray(getattr(env.tab, "drops", ()))
    prev = np.full(len(S) - 1, np.inf)  # the row excess ratio of each segment's parent
    for _ in range(60 if refine else 0):
        bad_k, ratio = _check(env, S, b, a0, a1, own, k, row_tol, b_rtol, b_floor)
        bad = bad_k & (S[k + 1] - S[k] > MIN_WIDTH)
        if drops.size:  # next to a drop, a split that did not shrink the excess: rounding noise
            x0, x1 = S[k], S[k + 1]
            gap = np.min([np.maximum(np.maximum(x0 - d, d - x1), 0.0) for d in drops], axis=0)
            bad &= ~((ratio > CONVERGE * prev[k]) & (gap <= x1 - x0))
        kb = k[bad]
        if not kb.size or len(S) + kb.size > max_nodes:
            break
        r_kb = ratio[bad]
        mid = env.split_points(own[kb], S[kb], S[kb + 1])
        S = np.insert(S, kb + 1, mid)
        first = kb + np.arange(kb.size)  # the new left halves' indices; right halves: first + 1
        prev = np.insert(prev, kb + 1, 0.0)
        prev[first], prev[first + 1] = r_kb, r_kb
        k = np.sort(np.concatenate([first, first + 1]))
        own = np.insert(own, kb + 1, own[kb])
        own[k] = env.owners_of(S, k)  # a crossing the nodes missed is found by the bisection
        b = np.insert(b, kb + 1, 0.0)
        b[first + 1] = np.maximum(env.b(own[first + 1], S[first + 1]), 0.0)
        a0, a1 = (np.insert(x, kb + 1, 0.0) for x in (a0, a1))
        a0[k] = env.a(own[k], S[k], b[k], +1, S[k + 1] - S[k])
        a1[k] = env.a(own[k], S[k + 1], b[k + 1], -1, S[k + 1] - S[k])
    tiny = np.diff(S) < LINEAR_BELOW  # (two switch points this close): constant a, b linear
    a1 = np.where(tiny, a0, a1)
    return S, b, a0, a1, exact_times(env, S, b, own), own
