"""Exact rows for the switching-point integrator: piecewise Chebyshev interpolation of the rows
A, B, C and the velocity cap in s, with an error estimate and refinement (RowFit)."""
from __future__ import annotations

from bisect import bisect_right
from math import acos

import numpy as np
from numba import njit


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
