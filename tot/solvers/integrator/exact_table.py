"""The integrator's phase table on exact rows (ExactTable: a PhaseTable whose rows come from a
RowFit at every s), the limit rows at rank drops of G, and the compiled MVC / (f, g) kernels on
the fitted rows (Sec. 5, Theorem 2)."""
from __future__ import annotations

from math import acos

import numpy as np
from numba import njit

from ...constraints.rows import Canonical, FacetLimitError, canonical
from ...problem import Problem
from .phase import PhaseTable
from .polygon import PolygonRows
from .rowfit import RowFit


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
