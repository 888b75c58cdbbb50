"""HiGHS fallback of the min-max allocation LP: one persistent, warm-started HiGHS model

    min s   s.t.   -s <= d_k (t_k - t_d,k) <= s   (k = 1..m),   G t = tau,

of which only the n equality rows change between calls. Used by
:class:`tot.allocation.minmax.MinMaxAllocator` where its compiled dual simplex gives up.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


def quiet_highs(highspy):
    """A silent Highs object: its constructor prints a banner on the C-level stdout."""
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.silent()
    return h


class HighsMinMax:
    """The LP above for fixed scaling d, t_d (m,); ``solve(G, tau)`` -> (status, t, active) with
    status "optimal", "infeasible" (G t = tau unsolvable) or "failed", and the active rows as
    (tendon indices, signs) or None."""

    def __init__(self, d: np.ndarray, t_d: np.ndarray, warm_start: bool = True):
        self.d, self.t_d, self.m = d, t_d, d.size
        self.warm_start = warm_start
        self._h = None
        self._n = None
        self._basis = None

    def _setup(self, n: int) -> None:
        import highspy

        m, inf = self.m, highspy.kHighsInf
        h = quiet_highs(highspy)
        h.setOptionValue("presolve", "off")
        d, td = self.d, self.t_d
        lp = highspy.HighsLp()
        lp.num_col_ = m + 1
        lp.num_row_ = 2 * m
        lp.col_cost_ = np.r_[np.zeros(m), 1.0]
        lp.col_lower_ = np.r_[np.full(m, -inf), 0.0]
        lp.col_upper_ = np.full(m + 1, inf)
        # rows 0..m-1:  d_k t_k - s <= d_k td_k;  rows m..2m-1:  d_k t_k + s >= d_k td_k
        lp.row_lower_ = np.r_[np.full(m, -inf), d * td]
        lp.row_upper_ = np.r_[d * td, np.full(m, inf)]
        start = np.r_[np.arange(0, 2 * m + 1, 2), 4 * m].astype(np.int32)
        index = np.r_[np.c_[np.arange(m), np.arange(m) + m].ravel(), np.arange(2 * m)].astype(np.int32)
        value = np.r_[np.repeat(d, 2), -np.ones(m), np.ones(m)]
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = start
        lp.a_matrix_.index_ = index
        lp.a_matrix_.value_ = value
        h.passModel(lp)
        # placeholder equality rows G t = tau, replaced on every call
        self._row_start = (np.arange(n) * m).astype(np.int32)
        self._row_index = np.tile(np.arange(m, dtype=np.int32), n)
        h.addRows(n, np.zeros(n), np.zeros(n), n * m, self._row_start, self._row_index,
                  np.ones(n * m))
        self._eq_rows = np.arange(2 * m, 2 * m + n, dtype=np.int32)
        self._h, self._n, self._basis = h, n, None
        self._hs = highspy

    def solve(self, G, tau):
        n, m = G.shape
        if self._h is None or self._n != n:
            self._setup(n)
        h, hs = self._h, self._hs
        h.deleteRows(n, self._eq_rows)
        h.addRows(n, tau, tau, n * m, self._row_start, self._row_index, G.ravel())
        if self._basis is not None:
            h.setBasis(self._basis)
        h.run()
        st = h.getModelStatus()
        if st != hs.HighsModelStatus.kOptimal:
            self._basis = None
            return ("infeasible" if st == hs.HighsModelStatus.kInfeasible else "failed"), None, None
        self._basis = h.getBasis() if self.warm_start else None
        sol = h.getSolution()
        ks = np.flatnonzero(np.abs(np.asarray(sol.row_dual[:2 * m])) > 1e-12)   # active rows
        if ks.size != m + 1 - n:   # degenerate vertex: take the nonbasic rows instead
            rs = self._basis.row_status if self._basis is not None else h.getBasis().row_status
            kb = hs.HighsBasisStatus.kBasic
            ks = np.array([k for k in range(2 * m) if rs[k] != kb], dtype=int)
        return "optimal", np.asarray(sol.col_value[:m]), (ks % m, np.where(ks < m, 1.0, -1.0))


class _LP(NamedTuple):
    status: int  # as scipy's linprog: 0 optimal, 2 infeasible, 3 unbounded, 4 other
    x: np.ndarray | None


def linprog_highs(c, A_ub=None, b_ub=None, A_eq=None, b_eq=None, bounds=None) -> _LP:
    """``scipy.optimize.linprog(c, A_ub, b_ub, A_eq, b_eq, bounds, method="highs")`` on highspy
    directly, with the same model (rows A_ub x <= b_ub, then A_eq x = b_eq; the nonzeros by
    column), HiGHS's defaults (dual simplex, presolve) and scipy's status codes. Importing
    scipy.optimize costs about half a second of every ``tot solve``; highspy a twentieth."""
    import highspy

    inf = highspy.kHighsInf
    c = np.asarray(c, dtype=float)
    nv = len(c)
    blocks, lo, hi = [], [], []
    if A_ub is not None:
        blocks.append(np.asarray(A_ub, dtype=float).reshape(-1, nv))
        hi.append(np.asarray(b_ub, dtype=float))
        lo.append(np.full(len(hi[-1]), -np.inf))
    if A_eq is not None:
        blocks.append(np.asarray(A_eq, dtype=float).reshape(-1, nv))
        lo.append(np.asarray(b_eq, dtype=float))
        hi.append(lo[-1])
    A = np.vstack(blocks) if blocks else np.zeros((0, nv))
    bounds = [(0.0, None)] * nv if bounds is None else bounds
    col_lo = np.array([-np.inf if b[0] is None else float(b[0]) for b in bounds])
    col_hi = np.array([np.inf if b[1] is None else float(b[1]) for b in bounds])

    def finite(v):
        return np.where(np.isposinf(v), inf, np.where(np.isneginf(v), -inf, v))

    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = nv, A.shape[0]
    lp.col_cost_ = c
    lp.col_lower_, lp.col_upper_ = finite(col_lo), finite(col_hi)
    lp.row_lower_ = finite(np.concatenate(lo)) if lo else np.zeros(0)
    lp.row_upper_ = finite(np.concatenate(hi)) if hi else np.zeros(0)
    nz = A.T != 0  # column by column, the structural nonzeros (as scipy's csc_array)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.r_[0, np.cumsum(nz.sum(axis=1))].astype(np.int32)
    lp.a_matrix_.index_ = np.nonzero(nz)[1].astype(np.int32)
    lp.a_matrix_.value_ = A.T[nz]
    h = quiet_highs(highspy)
    h.passModel(lp)
    h.run()
    st, S = h.getModelStatus(), highspy.HighsModelStatus
    if st == S.kOptimal:
        return _LP(0, np.asarray(h.getSolution().col_value, dtype=float))
    return _LP({S.kInfeasible: 2, S.kModelError: 2, S.kUnbounded: 3}.get(st, 4), None)
