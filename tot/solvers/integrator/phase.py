"""Phase-plane machinery for the switching-point integrator (Sec. 5, Theorem 2).

With a = sddot and b = sdot^2 every constraint at s is a row (tot.constraints.canonical)

    A_i(s) a + B_i(s) b + C_i(s) <= 0,        0 <= b <= b_max(s)   (velocity limits)

At fixed (s, b) each row is a 1-D LP in a with a closed-form answer:

    A_i > 0:  a <= -(B_i b + C_i) / A_i          (an upper bound: enters g)
    A_i < 0:  a >= -(B_i b + C_i) / A_i          (a lower bound: enters f)
    A_i = 0:  B_i b + C_i <= 0                   (a bound on b only)

    g(s, b) = min over upper rows,   f(s, b) = max over lower rows.

h(b) = g - f is concave in b (a min of affine functions minus a max of affine functions), so
{b >= 0 : f <= g} is an interval and the maximum-velocity curve (MVC) b_mvc(s) is its upper
end. It is found exactly by Newton's method from the right: on a piecewise-linear concave
function each step lands on the root of the currently active pair of rows, and the iteration
stops after finitely many steps (``mvc_rows``).

``PhaseTable`` holds the rows on a fine table in s (uniform plus the path's knots) and
interpolates them piecewise-linearly for the ODE right-hand sides; ``exact`` re-evaluates the
rows from the path dynamics where accuracy matters (switch-point location).

Free / minmax allocation with more zonotope facets than ``FACET_LIMIT``: the tendon rows are
the facets that are edges of the admissible polygon P(s) at some table point, found by LP
(tot.solvers.integrator.polygon.PolygonRows, exact at the table points); ``exact`` evaluates that row
set in closed form at any s.
"""
from __future__ import annotations

from bisect import bisect_right
from math import acos

import numpy as np
from numba import njit

from ...constraints.discretization import three_point
from ...constraints.mvc import mvc_rows
from ...constraints.rows import Canonical, FacetLimitError, canonical
from ...problem import Problem
from .polygon import PolygonRows


class PhaseTable:
    """Rows, velocity caps and the MVC on a fine table in s, with fast scalar interpolation.

    mvc = min(b_dyn, b_max): b_dyn from the acceleration rows, b_max from velocity limits."""

    def __init__(self, problem: Problem, size: int = 2000):
        self.problem = problem
        s = np.linspace(0.0, 1.0, size + 1)
        knots = np.asarray(getattr(problem.require_path(), "knots", []), dtype=float)
        if knots.size:
            s = np.union1d(s, knots[(knots > 0) & (knots < 1)])
        self.polygons: PolygonRows | None = None
        c = problem.coeffs(s)
        try:
            can = canonical(problem, c)
        except FacetLimitError:  # too many facets to list: the polygon edges by LP instead
            self.polygons = PolygonRows(problem, c)
            can = self.polygons.canonical(c)
        self.n_rows = can.A.shape[1]
        self.labels = can.labels
        self._set(s, can)

    # -- construction -------------------------------------------------------------------------
    def exact(self, s) -> Canonical:
        """Rows evaluated from the path dynamics at arbitrary s (no interpolation)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        c = self.problem.coeffs(s)
        return canonical(self.problem, c) if self.polygons is None else self.polygons.canonical(c)

    def _set(self, s: np.ndarray, can: Canonical) -> None:
        self.s = s
        self.A, self.B, self.C = can.A, can.B, can.C
        self.b_max = can.b_max
        self.b_dyn = mvc_rows(can.A, can.B, can.C, np.full(len(s), np.inf))
        self.mvc = np.where(self.b_dyn < 0, -1.0, np.minimum(self.b_dyn, self.b_max))
        self._sl = s.tolist()
        self._dA, self._dB, self._dC = np.diff(self.A, axis=0), np.diff(self.B, axis=0), np.diff(self.C, axis=0)
        self._h = np.diff(s)
        self._mvc_l = self.mvc.tolist()
        # row scale for relative violations
        self.row_scale = np.maximum(np.max(np.abs(self.C), axis=0), 1e-12)

    def exact_mvc(self, s) -> tuple[np.ndarray, Canonical]:
        can = self.exact(s)
        if can.A.shape[1] != self.n_rows:
            raise RuntimeError("row set changed between evaluations")
        dyn = mvc_rows(can.A, can.B, can.C, np.full(len(can.s), np.inf))
        return np.where(dyn < 0, -1.0, np.minimum(dyn, can.b_max)), can

    # -- fast scalar access (the ODE right-hand sides) ------------------------------------------
    def _index(self, s: float) -> tuple[int, float]:
        j = bisect_right(self._sl, s) - 1
        j = min(max(j, 0), len(self._sl) - 2)
        return j, (s - self._sl[j]) / self._h[j]

    def rows(self, s: float):
        j, w = self._index(s)
        return (self.A[j] + w * self._dA[j], self.B[j] + w * self._dB[j], self.C[j] + w * self._dC[j])

    def row(self, s: float, i: int) -> tuple[float, float, float]:
        """(A_i, B_i, C_i) at one s."""
        A, B, C = self.rows(s)
        return float(A[i]), float(B[i]), float(C[i])

    def g(self, s: float, b: float) -> float:
        A, B, C = self.rows(s)
        up = A > 0
        return float(np.min(-(B[up] * b + C[up]) / A[up])) if up.any() else np.inf

    def f(self, s: float, b: float) -> float:
        A, B, C = self.rows(s)
        dn = A < 0
        return float(np.max(-(B[dn] * b + C[dn]) / A[dn])) if dn.any() else -np.inf

    def mvc_at(self, s: float) -> float:
        j, w = self._index(s)
        m0, m1 = self._mvc_l[j], self._mvc_l[j + 1]
        if m0 == np.inf or m1 == np.inf:
            return np.inf if (w > 0.5 and m1 == np.inf) or (w <= 0.5 and m0 == np.inf) else min(m0, m1)
        return m0 + w * (m1 - m0)

    def mvc_on(self, s: np.ndarray) -> np.ndarray:
        """MVC linearly interpolated on an array of s (inf stays inf)."""
        s = np.asarray(s, dtype=float)
        j = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        w = (s - self.s[j]) / self._h[j]
        m0, m1 = self.mvc[j], self.mvc[j + 1]
        fin = np.isfinite(m0) & np.isfinite(m1)
        with np.errstate(invalid="ignore"):
            lin = m0 + w * (m1 - m0)
        near = np.where(w <= 0.5, m0, m1)
        return np.where(fin, lin, near)

    def rows_on(self, s: np.ndarray):
        """Rows linearly interpolated on an array of s: (K, r) each."""
        s = np.asarray(s, dtype=float)
        j = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        w = ((s - self.s[j]) / self._h[j])[:, None]
        return (self.A[j] + w * self._dA[j], self.B[j] + w * self._dB[j], self.C[j] + w * self._dC[j])

    def violation(self, s: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Worst relative row excess max_i (A_i a + B_i b + C_i)_+ / scale_i at each point."""
        A, B, C = self.rows_on(s)
        v = (A * a[:, None] + B * b[:, None] + C) / self.row_scale
        return np.maximum(v.max(axis=1), 0.0)


def grid_profile(tab: PhaseTable, s: np.ndarray, b_guide: np.ndarray, b0: float, b1: float,
                 tighten: float = 1e-10) -> np.ndarray:
    """The largest b on the grid s, under the continuous profile b_guide, that is admissible
    the way a grid profile is certified: constant a_k = (b_k+1 - b_k) / (2 ds) on each segment,
    rows at both ends and at the midpoint (with b = (b_k + b_k+1)/2), velocity caps likewise.

    Each segment's rows are affine in (y, x) = (b_k, b_k+1): alpha x + beta y + gamma <= 0, so
    one backward pass (largest y given x) and one forward pass (largest x given y) do it in
    closed form. The rows at s and at the midpoints are taken from the table (exact there).
    ``tighten``: a margin (of each row's scale) the rows are held by, times
    ExactTable.tension_weight (none where G drops rank: the strip there is a line)."""
    idx = np.searchsorted(tab.s, s - 1e-12)
    mid = 0.5 * (s[:-1] + s[1:])
    im = np.searchsorted(tab.s, mid - 1e-12)
    if not (np.allclose(tab.s[np.minimum(idx, len(tab.s) - 1)], s, rtol=0, atol=1e-12)
            and np.allclose(tab.s[np.minimum(im, len(tab.s) - 1)], mid, rtol=0, atol=1e-12)):
        can_n, can_m = tab.exact(s), tab.exact(mid)
        An, Bn, Cn, cap_n = can_n.A, can_n.B, can_n.C, can_n.b_max
        Am, Bm, Cm, cap_m = can_m.A, can_m.B, can_m.C, can_m.b_max
    else:
        An, Bn, Cn, cap_n = tab.A[idx], tab.B[idx], tab.C[idx], tab.b_max[idx]
        Am, Bm, Cm, cap_m = tab.A[im], tab.B[im], tab.C[im], tab.b_max[im]
    K = len(s) - 1
    k2 = 1.0 / (2 * np.diff(s))[:, None]
    sc = tighten * tab.row_scale
    weight = getattr(tab, "tension_weight", None)  # near a rank drop the strip closes: no margin there
    wn, wm = (np.ones(len(s)), np.ones(K)) if weight is None else (weight(s), weight(mid))
    # rows per segment at [node k, node k+1, midpoint]; a_k = (x - y) / (2 ds), x = b_k+1, y = b_k
    alpha, beta = [], []
    for A, B, w in ((An[:-1], Bn[:-1], 0.0), (An[1:], Bn[1:], 1.0), (Am, Bm, 0.5)):
        Aa, Bk, Bk1 = three_point(A, B, np.full(K, w))
        alpha.append(Aa * k2 + Bk1)
        beta.append(-Aa * k2 + Bk)
    alpha, beta = np.hstack(alpha), np.hstack(beta)
    gamma = np.hstack([Cn[:-1], Cn[1:], Cm]) + np.hstack([sc * wn[:-1, None], sc * wn[1:, None], sc * wm[:, None]])
    u = np.minimum(np.asarray(b_guide, dtype=float), cap_n)
    u[0], u[-1] = b0, b1
    v = u.copy()
    for k in range(K - 1, 0, -1):  # backward: largest y = b_k given x = b_k+1
        x = v[k + 1]
        be = beta[k]
        rhs = -(alpha[k] * x + gamma[k])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = rhs / be
        y_up = np.min(r[be > 0]) if np.any(be > 0) else np.inf
        v[k] = max(min(v[k], y_up, 2 * cap_m[k] - x), 0.0)
    w = v.copy()
    for k in range(K - 1):  # forward: largest x = b_k+1 given y = b_k
        y = w[k]
        al = alpha[k]
        rhs = -(beta[k] * y + gamma[k])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = rhs / al
        x_up = np.min(r[al > 0]) if np.any(al > 0) else np.inf
        w[k + 1] = max(min(w[k + 1], x_up, 2 * cap_m[k] - y), 0.0)
    return w


# -- exact rows: piecewise Chebyshev interpolation with an error estimate and refinement --------
class RowFit:
    """The rows A, B, C (each (r,)) and the velocity cap as functions of s (the cap as the smooth
    per-joint speeds q'_i / qdot_max,i, b_max = 1 / max_i of their squares, when ``evaluate``
    returns them beside the rows, else as w = 1/sqrt(b_max), 0 where unlimited):
    piecewise Chebyshev interpolants of degree ``degree`` on panels between the path's knots,
    each panel bisected until the interpolant matches the exactly evaluated rows at the
    ``degree`` interleaved check points to ``tol`` (relative to each column's scale), or until
    it is narrower than ``min_width`` (a kink or jump of a row: its effect is confined there).
    ``evaluate(s) -> Canonical`` (or ``(Canonical, speeds)``) is called on whole batches of points
    (one mapped CasADi call). Panels still failing at ``min_width`` are kept in ``rough`` and
    interpolated by the chord between their end values (a degree-16 interpolant of a jump
    overshoots: spurious dips of the MVC inside)."""

    MAX_PANELS = 16384  # bisected panels at most (33 evaluations each): bounded work and memory

    def __init__(self, evaluate, knots=(), degree: int = 16, tol: float = 1e-11, panels: int = 16,
                 min_width: float = 1e-7, max_rounds: int = 40):
        self.evaluate, self.d, self.tol = evaluate, degree, tol
        d = degree
        self._x = np.cos(np.pi * np.arange(d + 1) / d)[::-1]  # Chebyshev-Lobatto points in [-1, 1]
        self._xc = np.cos(np.pi * (np.arange(d) + 0.5) / d)[::-1]  # check points between them
        self._k = np.arange(d + 1, dtype=float)
        self._Vinv = np.linalg.inv(np.polynomial.chebyshev.chebvander(self._x, d))
        edges = np.union1d(np.linspace(0.0, 1.0, panels + 1), np.asarray(knots, dtype=float))
        edges = edges[(edges >= 0) & (edges <= 1)]
        todo = list(zip(edges[:-1], edges[1:]))
        done: list[tuple[float, float, np.ndarray]] = []
        self.rough: list[tuple[float, float]] = []  # panels left unresolved: a kink or jump of a row inside
        self.pinned: dict[float, np.ndarray] = {}  # columns at single points (:meth:`pin`)
        self.evaluations = 0
        self.scale = None
        for _ in range(max_rounds):
            if not todo:
                break
            lo = np.array([p[0] for p in todo])
            hi = np.array([p[1] for p in todo])
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            xs = np.concatenate([self._x, self._xc])
            pts = (mid[:, None] + half[:, None] * xs[None, :]).ravel()
            vals = self._columns(evaluate(pts)).reshape(len(todo), len(xs), -1)
            self.evaluations += pts.size
            if self.scale is None:
                self._set_scale(vals)
            coef = np.einsum("ij,pjc->pic", self._Vinv, vals[:, :d + 1])
            Tc = np.polynomial.chebyshev.chebvander(self._xc, d)  # (d, d+1)
            err = np.abs(np.einsum("ki,pic->pkc", Tc, coef) - vals[:, d + 1:]) / self.scale
            bad = err.reshape(len(todo), -1).max(axis=1) > tol
            nxt = []
            for k, (a, b) in enumerate(todo):
                if bad[k] and b - a > 2 * min_width:
                    m = 0.5 * (a + b)
                    nxt += [(a, m), (m, b)]
                elif bad[k]:  # unresolved (a kink or jump inside): the chord, which cannot overshoot
                    done.append((a, b, self._chord(vals[k, :d + 1])))
                    self.rough.append((a, b))
                else:
                    done.append((a, b, coef[k]))
            todo = nxt
            if len(todo) + len(done) > self.MAX_PANELS:
                from ...errors import TotError

                at = 0.5 * (todo[0][0] + todo[-1][1])
                raise TotError(f"the path's rows vary too fast to be resolved (more than {self.MAX_PANELS} "
                               f"panels, near s = {todo[0][0]:.6g} to {todo[-1][1]:.6g}): a path oscillating "
                               "this fast is not meaningful; use a grid solver (reachability)", s=float(at))
        for a, b in todo:  # out of rounds: the chord
            self.rough.append((a, b))
            pts = 0.5 * (a + b) + 0.5 * (b - a) * self._x
            done.append((a, b, self._chord(self._columns(evaluate(pts)))))
        done.sort(key=lambda p: p[0])
        self.edges = np.array([p[0] for p in done] + [done[-1][1]])
        self._el = self.edges.tolist()
        self.coef = np.stack([p[2] for p in done])  # (P, d+1, cols)
        self.panels = len(done)

    def _chord(self, vals: np.ndarray) -> np.ndarray:
        """Chebyshev coefficients (d+1, cols) of the straight line through a panel's end values
        (vals at the Lobatto points, whose first and last are the ends)."""
        out = np.zeros((self.d + 1, vals.shape[-1]))
        out[0] = 0.5 * (vals[0] + vals[-1])
        out[1] = 0.5 * (vals[-1] - vals[0])
        return out

    def _columns(self, can) -> np.ndarray:
        # (Canonical, speeds): speeds (K, n) = q'_i / qdot_max,i with b_max = 1 / max_i speeds_i^2, or None
        can, speeds = can if isinstance(can, tuple) else (can, None)
        if not hasattr(self, "r"):
            self.r = can.A.shape[1]
            self.labels = can.labels
            self.per_joint = speeds is not None
        if self.per_joint:  # smooth columns: the cap's kinks (where the limiting joint changes) stay exact
            return np.hstack([can.A, can.B, can.C, speeds])
        with np.errstate(divide="ignore"):
            w = np.where(np.isfinite(can.b_max), 1.0 / np.sqrt(np.maximum(can.b_max, 1e-300)), 0.0)
        return np.hstack([can.A, can.B, can.C, w[:, None]])

    def _set_scale(self, vals: np.ndarray) -> None:
        r = self.r
        mx = np.abs(vals).reshape(-1, vals.shape[-1]).max(axis=0)
        row = np.maximum.reduce([mx[:r], mx[r:2 * r], mx[2 * r:3 * r]])
        tail = mx[3 * r:]
        tail_floor = np.full(len(tail), np.max(tail) * 1e-6 if self.per_joint and tail.size else 0.0)
        floor = np.concatenate([row, row, row, tail_floor]) * np.r_[np.full(3 * r, 1e-6), np.ones(len(tail))]
        self.scale = np.maximum(np.maximum(mx, floor), 1e-300)

    def cap(self, tail: np.ndarray) -> np.ndarray:
        """b_max from the fitted cap columns (the last axis): 1 / max_i speeds_i^2, or 1 / w^2."""
        if self.per_joint:
            m = np.max(tail * tail, axis=-1) if tail.shape[-1] else np.zeros(tail.shape[:-1])
        else:
            m = tail[..., 0] ** 2
        with np.errstate(divide="ignore"):
            return np.where(m > 1e-300, 1.0 / np.maximum(m, 1e-300), np.inf)

    def pin(self, s: float, cols: np.ndarray) -> None:
        """Use ``cols`` (the columns at s, as :meth:`_columns` gives them) at exactly s instead of
        the interpolant (the limit rows at a rank drop of G: :func:`limit_rows`)."""
        self.pinned[float(s)] = np.asarray(cols, dtype=float)

    # -- evaluation ---------------------------------------------------------------------------
    def _panel(self, s: float) -> int:
        j = bisect_right(self._el, s) - 1
        return min(max(j, 0), self.panels - 1)

    def at(self, s: float) -> np.ndarray:
        """All columns at one s (Clenshaw-free: T_k(x) by recurrence, then one dot)."""
        if self.pinned and s in self.pinned:
            return self.pinned[s]
        j = self._panel(s)
        a, b = self._el[j], self._el[j + 1]
        x = min(max((2 * s - a - b) / (b - a), -1.0), 1.0)
        return np.cos(self._k * acos(x)) @ self.coef[j]  # T_k(x) = cos(k arccos x)

    def on(self, s: np.ndarray) -> np.ndarray:
        """All columns at every s (K, cols): each point's panel interpolant by the Chebyshev
        recurrence (one compiled loop over the points)."""
        s = np.asarray(s, dtype=float).reshape(-1)
        j = np.clip(np.searchsorted(self.edges, s, side="right") - 1, 0, self.panels - 1)
        a, b = self.edges[j], self.edges[j + 1]
        x = np.clip((2 * s - a - b) / (b - a), -1.0, 1.0)
        out = _cheb_on(self.coef, j, x)
        for p, cols in self.pinned.items():
            out[s == p] = cols
        return out

    def split(self, cols: np.ndarray):
        r = self.r
        return cols[..., :r], cols[..., r:2 * r], cols[..., 2 * r:3 * r], self.cap(cols[..., 3 * r:])


class ExactTable(PhaseTable):
    """A PhaseTable whose rows come from a :class:`RowFit` (exact to ``tol``) at every s: the
    ODE right-hand sides, the MVC (Newton on the fitted rows at s, not interpolated), and the
    table arrays used to find switch-point candidates."""

    def __init__(self, problem: Problem, size: int = 2000, tol: float = 1e-11):
        self.problem = problem
        knots = np.asarray(getattr(problem.require_path(), "knots", []), dtype=float)
        knots = knots[(knots > 0) & (knots < 1)]
        self.polygons = None

        def evaluate(s, at_drop: bool = False):
            c = problem.coeffs(s)
            can = None
            if self.polygons is None:
                try:
                    can = canonical(problem, c)
                except FacetLimitError:  # too many facets to list: the polygon edges by LP instead
                    self.polygons = PolygonRows(problem, problem.coeffs(np.union1d(np.linspace(0, 1, size + 1), knots)))
            can = can if can is not None else self.polygons.canonical(c)
            # rounding noise in B (e.g. c_s = 2e-17 on a 1-DOF link) would make the MVC a finite
            # 1e17 with spurious switch-point candidates: such B are zero
            if ls_scale:
                can = _through_rank_drop(can, c.G, ls_scale, at_drop)
            B = np.where(np.abs(can.B) <= 1e-14 * (np.abs(can.A) + np.abs(can.C)), 0.0, can.B)
            return Canonical(can.s, can.A, B, can.C, can.b_max, can.labels), _speeds(problem, c, can.b_max)

        # rank drops of G (tot.rank.rank_drops): the rows kink there and their strip
        # around the line a = a*(b) closes; panel edges and breaks, their limit rows pinned
        from ...rank import rank_drops, rank_scale

        self.drops = np.array(sorted(x for x in rank_drops(problem) if 0 < x < 1), dtype=float)
        ls_scale = rank_scale(problem) if self.drops.size and problem.allocation == "least_squares" else None
        self.ls_scale = ls_scale
        self.fit = RowFit(evaluate, np.union1d(knots, self.drops), tol=tol)
        for x in self.drops:
            self.fit.pin(x, limit_rows(self.fit, self.fit._columns(evaluate(np.array([x]), at_drop=True))[0]))
        # where the rows are not smooth: the path's knots, the rank drops and the edges of the
        # fit's unresolved panels (kinks of a row); curves are integrated piecewise between them
        rough = np.array([x for p in self.fit.rough for x in p], dtype=float)
        br = np.unique(np.concatenate([knots, self.drops, rough]))
        self.breaks = br[(br > 0) & (br < 1)]
        s = np.union1d(np.union1d(np.linspace(0.0, 1.0, size + 1), knots), self.fit.edges)
        self.n_rows = self.fit.r
        self.labels = self.fit.labels
        self._set(s, self.exact(s))

    def tension_weight(self, s: np.ndarray) -> np.ndarray:
        """sigma_min(G(s)) / sigma_1 (sigma_1: the path's largest) where G drops rank somewhere on
        the path, else 1: a row excess relative to the row's scale on the path is a tension
        excess relative to the box larger by 1 / this (t ~ tau / sigma near a rank drop; least
        squares: its square, the rows' factor of :func:`_through_rank_drop`), so the exact
        profile's row tolerance is this times its own (tot.solvers.integrator.exact_profile)."""
        s = np.asarray(s, dtype=float)
        if not self.drops.size:
            return np.ones(s.shape)
        G = self.problem.model.G_batch(self.problem.path(s.reshape(-1), 0))
        sv = np.linalg.svd(G, compute_uv=False)
        from ...feasibility import rank_scale

        w = np.minimum(sv[:, -1] / rank_scale(self.problem), 1.0).reshape(s.shape)
        return w * w if self.ls_scale else w  # least squares: rows times (sigma_min / sigma)^2

    def exact(self, s) -> Canonical:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        A, B, C, cap = self.fit.split(self.fit.on(s))
        return Canonical(s, A, B, C, cap, self.labels)

    def rows(self, s: float):
        v, r = self.fit.at(s), self.n_rows
        return v[:r], v[r:2 * r], v[2 * r:3 * r]

    def row(self, s: float, i: int) -> tuple[float, float, float]:
        """(A_i, B_i, C_i) at one s from the fit (three dot products)."""
        fit, r = self.fit, self.n_rows
        if fit.pinned and s in fit.pinned:
            v = fit.pinned[s]
            return float(v[i]), float(v[r + i]), float(v[2 * r + i])
        j = fit._panel(s)
        a, b = fit._el[j], fit._el[j + 1]
        T = np.cos(fit._k * acos(min(max((2 * s - a - b) / (b - a), -1.0), 1.0)))
        c = fit.coef[j]
        return float(T @ c[:, i]), float(T @ c[:, r + i]), float(T @ c[:, 2 * r + i])

    def _fg(self, s: float, b: float) -> tuple[float, float]:
        fit = self.fit
        if fit.pinned and s in fit.pinned:  # the limit rows at a rank drop
            return PhaseTable.f(self, s, b), PhaseTable.g(self, s, b)
        j = fit._panel(s)
        return _fg_cheb(fit.coef[j], fit._el[j], fit._el[j + 1], s, self.n_rows, b)

    def g(self, s: float, b: float) -> float:
        return self._fg(s, b)[1]

    def f(self, s: float, b: float) -> float:
        return self._fg(s, b)[0]

    def rows_on(self, s: np.ndarray):
        A, B, C, _ = self.fit.split(self.fit.on(np.asarray(s, dtype=float)))
        return A, B, C

    def mvc_at(self, s: float) -> float:
        v, r = self.fit.at(s), self.n_rows
        return _mvc1(v[:r], v[r:2 * r], v[2 * r:3 * r], float(self.fit.cap(v[3 * r:])))

    def mvc_on(self, s: np.ndarray) -> np.ndarray:
        """The MVC at every s: :meth:`mvc_at`'s compiled Newton (tot.constraints.mvc.mvc_rows
        for one point) on the fitted rows, in one loop."""
        can = self.exact(s)
        return _mvc_batch(can.A, can.B, can.C, can.b_max)


PINCH = 1e-9  # rows whose bounds on a differ by this (of their scale on the path) meet at a rank drop


def limit_rows(fit: RowFit, cols: np.ndarray) -> np.ndarray:
    """The rows at a rank drop of G (fit columns ``cols`` there): where the needed torque lies in
    the range of G the admissible set degenerates to a line a = a*(b) = p b + q, an upper row
    a <= p_i b + q_i meeting a lower one a >= p_j b + q_j (equal up to rounding: the strip between
    them is empty by 1e-16 or open by as little). Every row of such a pair becomes the common line
    exactly, written with A = +-1 (a <= p b + q, -a >= -(p b + q)), so f = g = a*(b) there in
    floating point too; (p, q) the mean over the rows that meet. Rows that meet no other are kept.
    Rows are compared by their bounds relative to their scale on the path (fit.scale: a bound
    differing by PINCH of it, with G's rank threshold 1e-9 sigma_max, is the same line)."""
    r = fit.r
    A, B, C = cols[:r], cols[r:2 * r], cols[2 * r:3 * r]
    sA, sB, sC = fit.scale[:r], fit.scale[r:2 * r], fit.scale[2 * r:3 * r]
    live = np.abs(A) > PINCH * sA
    with np.errstate(divide="ignore", invalid="ignore"):
        p, q = np.where(live, -B / A, 0.0), np.where(live, -C / A, 0.0)
        tp, tq = PINCH * sB / sA, PINCH * sC / sA  # a bound's scale: the row's C (and B b) over A
    up, dn = np.flatnonzero(live & (A > 0)), np.flatnonzero(live & (A < 0))
    meet = np.zeros(r, dtype=bool)
    for i in up:
        for j in dn:
            if abs(p[i] - p[j]) <= max(tp[i], tp[j]) and abs(q[i] - q[j]) <= max(tq[i], tq[j]):
                meet[i] = meet[j] = True
    out = cols.copy()
    gone = ~live & (np.abs(B) <= PINCH * sB) & (np.abs(C) <= PINCH * sC)  # rows that vanish there: 0 <= 0
    out[:r][gone], out[r:2 * r][gone], out[2 * r:3 * r][gone] = 0.0, 0.0, 0.0
    if not meet.any():
        return out
    pm, qm = float(np.mean(p[meet])), float(np.mean(q[meet]))
    sgn = np.sign(A[meet])
    out[:r][meet], out[r:2 * r][meet], out[2 * r:3 * r][meet] = sgn, -sgn * pm, -sgn * qm
    return out


def _through_rank_drop(can: Canonical, G: np.ndarray, sigma: float, at_drop: bool) -> Canonical:
    """Least-squares rows on a path through a rank drop of G: the tendon rows t = t_0 + G_pinv tau
    in the box have a pole there (G_pinv ~ 1 / sigma_min), so each is multiplied by
    (sigma_min / sigma)^2 > 0 (the same constraint where G keeps its rank): smooth, and its A
    crosses zero at the drop (a singular point of the phase plane, its bound -(B b + C) / A -> the
    limit a*). The rank-drop rows (nonzero only where G drops rank) are zero but at the drop
    itself (``at_drop``), where they are the line a = a*(b) (:func:`limit_rows`)."""
    sv = np.linalg.svd(G, compute_uv=False)[:, -1] / sigma
    w = (sv * sv)[:, None]
    ten = np.array([lab.startswith("tendon ") for lab in can.labels])
    flat = np.array([lab.startswith("rank-drop row") for lab in can.labels])
    A, B, C = (np.where(ten, X * w, X) for X in (can.A, can.B, can.C))
    if not at_drop:
        A, B, C = (np.where(flat, 0.0, X) for X in (A, B, C))
    return Canonical(can.s, A, B, C, can.b_max, can.labels)


def _speeds(problem: Problem, c, b_max: np.ndarray):
    """q'_i / qdot_max,i (K, n), smooth, when the speed limits are the only cap on b (b_max =
    1 / max_i of their squares, tot.constraints.limits.QdotLimit); else None (the cap is fitted
    as w = 1 / sqrt(b_max), whose kinks the fit resolves only to its panels' width)."""
    if problem.qdot_max is None:
        return None
    v = c.qs / problem.qdot_max
    m = np.max(v * v, axis=1)
    with np.errstate(divide="ignore"):
        cap = np.where(m > 0, 1.0 / np.where(m > 0, m, 1.0), np.inf)
    same = (cap == b_max) | (np.abs(cap - b_max) <= 1e-12 * np.abs(b_max))
    return v if np.all(same) else None


@njit(cache=True)
def _cheb_on(coef, j, x):
    """out[i] = sum_k T_k(x_i) coef[j_i, k] (coef (P, d+1, cols))."""
    n, d1, cols = len(x), coef.shape[1], coef.shape[2]
    out = np.zeros((n, cols))
    for i in range(n):
        c = coef[j[i]]
        t0, t1 = 1.0, x[i]
        for q in range(cols):
            out[i, q] = c[0, q]
        if d1 > 1:
            for q in range(cols):
                out[i, q] += c[1, q] * t1
        for k in range(2, d1):
            t0, t1 = t1, 2 * x[i] * t1 - t0
            for q in range(cols):
                out[i, q] += c[k, q] * t1
    return out


@njit(cache=True)
def _fg1(A, B, C, b):
    """(f, g) at one point (tot.constraints.mvc.bounds for one s)."""
    f, g = -np.inf, np.inf
    for i in range(A.shape[0]):
        if A[i] > 0:
            g = min(g, -(B[i] * b + C[i]) / A[i])
        elif A[i] < 0:
            f = max(f, -(B[i] * b + C[i]) / A[i])
    return f, g


@njit(cache=True)
def _mvc1(A, B, C, cap):
    """tot.constraints.mvc.mvc_rows for one point: the largest b in [0, cap] with f(b) <= g(b)."""
    r = A.shape[0]
    P = np.zeros(r)
    Q = np.zeros(r)
    lo, hi = 0.0, cap
    dead = False
    nu = 0
    nd = 0
    for i in range(r):
        if A[i] == 0.0:
            if B[i] > 0:
                hi = min(hi, -C[i] / B[i])
            elif B[i] < 0:
                lo = max(lo, -C[i] / B[i])
            elif C[i] > 0:
                dead = True
        else:
            P[i], Q[i] = -B[i] / A[i], -C[i] / A[i]
            if A[i] > 0:
                nu += 1
            else:
                nd += 1
    b = hi
    if nu > 0 and nd > 0:
        if not np.isfinite(b):
            iu, il = -1, -1
            for i in range(r):
                if A[i] > 0 and (iu < 0 or P[i] < P[iu] or (P[i] == P[iu] and Q[i] < Q[iu])):
                    iu = i
                if A[i] < 0 and (il < 0 or P[i] > P[il] or (P[i] == P[il] and Q[i] > Q[il])):
                    il = i
            slope = P[iu] - P[il]
            if slope > 0 or (slope == 0 and Q[iu] >= Q[il]):
                b = np.inf
            elif slope == 0:  # parallel lines, the upper below the lower: no b at all
                b = -1.0
            else:
                b = (Q[il] - Q[iu]) / slope
        if np.isfinite(b):
            for _ in range(r + 8):
                iu, il = -1, -1
                gv, fv = np.inf, -np.inf
                for i in range(r):
                    if A[i] > 0:
                        x = P[i] * b + Q[i]
                        if x < gv:
                            gv, iu = x, i
                    elif A[i] < 0:
                        x = P[i] * b + Q[i]
                        if x > fv:
                            fv, il = x, i
                if gv - fv >= -1e-12 * (abs(gv) + abs(fv) + 1e-300):
                    break
                slope = P[iu] - P[il]
                if slope >= 0:
                    b = -1.0
                    break
                root = (Q[il] - Q[iu]) / slope
                if not root < b:
                    break
                b = root
    if dead or b < lo or b < 0:
        return -1.0
    return b


@njit(cache=True)
def _mvc_batch(A, B, C, cap):
    out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        out[i] = _mvc1(A[i], B[i], C[i], cap[i])
    return out


@njit(cache=True)
def _fg_cheb(coef, a, b_, s, r, b):
    """(f, g) at (s, b) from one panel's Chebyshev coefficients (d+1, cols): the rows by the
    three-term recurrence, then the 1-D LP in a of every row (the ODE right-hand side)."""
    x = min(max((2 * s - a - b_) / (b_ - a), -1.0), 1.0)
    d1 = coef.shape[0]
    f, g = -np.inf, np.inf
    for i in range(r):
        vals = np.zeros(3)
        for c in range(3):
            col = c * r + i
            t0, t1 = 1.0, x
            acc = coef[0, col] + (coef[1, col] * x if d1 > 1 else 0.0)
            for k in range(2, d1):
                t2 = 2 * x * t1 - t0
                acc += coef[k, col] * t2
                t0, t1 = t1, t2
            vals[c] = acc
        A, B, C = vals[0], vals[1], vals[2]
        if A > 0:
            g = min(g, -(B * b + C) / A)
        elif A < 0:
            f = max(f, -(B * b + C) / A)
    return f, g
