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
rows from the path dynamics where accuracy matters (switch-point location). Beside it:
rowfit.py (RowFit, exact rows by piecewise Chebyshev interpolation), exact_table.py (ExactTable:
the table on those rows; limit rows at rank drops of G) and grid.py (grid_profile).

Free / minmax allocation with more zonotope facets than ``FACET_LIMIT``: the tendon rows are
the facets that are edges of the admissible polygon P(s) at some table point, found by LP
(tot.solvers.integrator.polygon.PolygonRows, exact at the table points); ``exact`` evaluates that row
set in closed form at any s.
"""
from __future__ import annotations

from bisect import bisect_right

import numpy as np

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
