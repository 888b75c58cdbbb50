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
(tot.constraints.polygon.PolygonRows, exact at the table points); ``exact`` evaluates that row
set in closed form at any s.
"""
from __future__ import annotations

from bisect import bisect_right

import numpy as np

from .discretization import three_point
from .mvc import mvc_rows
from .rows import Canonical, FacetLimitError, canonical
from ..problem import Problem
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
    closed form. The rows at s and at the midpoints are taken from the table (exact there)."""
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
    # rows per segment at [node k, node k+1, midpoint]; a_k = (x - y) / (2 ds), x = b_k+1, y = b_k
    alpha, beta = [], []
    for A, B, w in ((An[:-1], Bn[:-1], 0.0), (An[1:], Bn[1:], 1.0), (Am, Bm, 0.5)):
        Aa, Bk, Bk1 = three_point(A, B, np.full(K, w))
        alpha.append(Aa * k2 + Bk1)
        beta.append(-Aa * k2 + Bk)
    alpha, beta = np.hstack(alpha), np.hstack(beta)
    gamma = np.hstack([Cn[:-1], Cn[1:], Cm]) + np.hstack([sc, sc, sc])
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
