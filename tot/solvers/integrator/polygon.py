"""Exact admissible polygons for free / minmax allocation by LP (Sec. 5), without the facet list.

At a point s, with tau = m_s a + c_s b + g_s and the tension box [lo, hi], the admissible set in
(a, b) = (sddot, sdot^2) is the slice of the zonotope Z = G [lo, hi]^m by the plane of torques
the path can ask for:

    P(s) = {(a, b) : b >= 0, exists t in [lo, hi] with G t = m_s a + c_s b + g_s}.

``tot.constraints.canonical`` writes Z as all its facets (up to 2 C(m, n-1), too many for
Plant 2). Here P(s) is computed as a polygon by support-function LPs in x = (t, a, b),

    max  w_a a + w_b b   s.t.   G t - m_s a - c_s b = g_s,   lo <= t <= hi,   b >= 0,

solved by one persistent, warm-started HiGHS object (the directions at s start from the vertex
directions found at the previous s):

    1. the vertex for each start direction; consecutive equal vertices are merged;
    2. for each pair of consecutive vertices u -> v (counter-clockwise) the edge is confirmed or
       split: if a facet row of Z is tight at both u and v, the segment is an edge (the row is
       valid and u, v are in P); otherwise an LP in the outward normal w of u -> v either
       returns w.u (an edge) or a new vertex between them, and both halves are processed.

Every polygon edge lies in a facet of Z, nu . tau <= h_Z(nu) with nu orthogonal to n-1 columns
G_S and h_Z(nu) = nu . G t_c + sum_j |nu . G_j| r_j. The facet is read off the LP: the tendons
strictly inside their bounds at u and v (or the columns orthogonal to the LP's equality duals in
the normal direction) are S. A facet is stored by (S, orientation), so its row is the same
closed-form function of s as in ``canonical`` (unit nu, same A, B, C): the union of the facets
found on the table is one row set, evaluated exactly at any s. Edges on b = 0 or on the
numerical caps |a|, b <= CAP are dropped (b >= 0 is implicit in the phase plane). Degenerate
edges (their S does not have rank n-1) keep the LP's dual normal nu fixed in s (a row valid at
every s, tight where found); as a last resort a half-plane is kept at its table point only.

Exact vs interpolated:
  * at every discovery point (the PhaseTable: output nodes, their midpoints, the path's knots)
    the rows cut out exactly P(s) (up to the LP tolerances, ~1e-9 relative);
  * each row is evaluated exactly at any s (``PolygonRows.canonical``); a row is "live" at a
    table point if it is an edge there or at a neighbouring table point, and inert
    (A = B = 0, C = -1) elsewhere, so between two table points the rows are the edges of both
    ends and of their neighbours: exact unless a facet is an edge only strictly between two
    table points (then P is slightly over-estimated there). The PhaseTable then interpolates
    these rows linearly, exactly as it does the explicit facet rows.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...allocation.highs import quiet_highs
from ...constraints.facets import facet_normal
from ...constraints.rows import Canonical, canonical, check_rank
from ...errors import TotError
from ...problem import PathCoeffs, Problem

CAP = 1e9            # |a| <= CAP, b <= CAP: keeps every LP bounded; edges on the caps are dropped
TIGHT = 1e-8         # a row is tight at a vertex when |row| <= TIGHT * (|A a| + |B b| + |C|)
SAME = 1e-10         # vertices closer than SAME (1 + |u|) are one vertex
FREE = 1e-9          # a tension is strictly inside its bounds when farther than FREE (hi - lo)
ZERO = 1e-7          # |nu . G_j| <= ZERO |G_j| : column j lies in the facet of nu
START = 8            # start directions at the first point
MAX_LP = 4000        # per point: more LPs than this is a failure


@dataclass
class PolygonStats:
    points: int = 0
    lps: int = 0
    edges: int = 0
    facets: int = 0
    fixed: int = 0
    local: int = 0
    degenerate: int = 0
    infeasible: int = 0
    seconds: float = 0.0


class _LP:
    """max w.x over P(s) with a persistent HiGHS object, warm-started across calls and points."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, n: int):
        import highspy

        self._hs = highspy
        self.lo, self.hi, self.n, self.m = lo, hi, n, len(lo)
        h = quiet_highs(highspy)  # the constructor prints a banner otherwise
        h.setOptionValue("output_flag", False)
        h.setOptionValue("presolve", "off")
        h.setOptionValue("primal_feasibility_tolerance", 1e-10)
        h.setOptionValue("dual_feasibility_tolerance", 1e-10)
        self.h = h
        self._basis = None
        m = self.m
        self._cols = np.array([m, m + 1], dtype=np.int32)
        self._start = np.arange(0, n * (m + 2) + 1, n, dtype=np.int32)
        self._index = np.tile(np.arange(n, dtype=np.int32), m + 2)

    def set_point(self, G, m_s, c_s, g_s) -> None:
        hs, n, m = self._hs, self.n, self.m
        lp = hs.HighsLp()
        lp.num_col_, lp.num_row_ = m + 2, n
        lp.col_cost_ = np.zeros(m + 2)
        lp.col_lower_ = np.r_[self.lo, -CAP, 0.0]
        lp.col_upper_ = np.r_[self.hi, CAP, CAP]
        lp.row_lower_ = np.asarray(g_s, float)
        lp.row_upper_ = np.asarray(g_s, float)
        lp.a_matrix_.format_ = hs.MatrixFormat.kColwise
        lp.a_matrix_.start_ = self._start
        lp.a_matrix_.index_ = self._index
        lp.a_matrix_.value_ = np.hstack([G, -m_s[:, None], -c_s[:, None]]).T.ravel()
        lp.sense_ = hs.ObjSense.kMaximize
        self.h.passModel(lp)
        if self._basis is not None:
            self.h.setBasis(self._basis)

    def keep_basis(self) -> None:
        self._basis = self.h.getBasis()

    def solve(self, w: np.ndarray):
        """(a, b), t and the equality duals at the optimum, or None if P(s) is empty."""
        h, hs = self.h, self._hs
        h.changeColsCost(2, self._cols, np.asarray(w, float))
        h.run()
        st = h.getModelStatus()
        if st != hs.HighsModelStatus.kOptimal:
            h.clearSolver()  # cold restart once (a stale basis can stall)
            h.run()
            st = h.getModelStatus()
        if st == hs.HighsModelStatus.kInfeasible:
            return None
        if st != hs.HighsModelStatus.kOptimal:
            raise TotError(f"free allocation polygon: the support LP ended with {h.modelStatusToString(st)}")
        sol = h.getSolution()
        x = np.asarray(sol.col_value)
        return x[self.m:], x[:self.m], np.asarray(sol.row_dual)


@dataclass
class _Vertex:
    theta: float      # direction that found it
    x: np.ndarray     # (a, b)
    t: np.ndarray     # tensions there


@dataclass
class _RowBook:
    """The union row set: facets (S, sigma), fixed normals nu, and local half-planes."""

    facets: dict = field(default_factory=dict)    # (S tuple, sigma) -> row index
    normals: dict = field(default_factory=dict)   # rounded nu -> row index
    kinds: list = field(default_factory=list)     # per row: ("facet", S, sigma) / ("normal", nu) / ("local", k, abc)

    def add(self, key, kind) -> int:
        book = self.facets if kind[0] == "facet" else self.normals
        if key is not None and key in book:
            return book[key]
        self.kinds.append(kind)
        if key is not None:
            book[key] = len(self.kinds) - 1
        return len(self.kinds) - 1


def _rows_from_nu(nu, G, m_s, c_s, g_s, t_c, r):
    """Row (A, B, C) of nu . tau <= h_Z(nu) for stacked nu (K, n) and point data (K, ...)."""
    NG = np.einsum("kn,knm->km", nu, G)
    h = NG @ t_c + np.abs(NG) @ r
    return (np.einsum("kn,kn->k", nu, m_s), np.einsum("kn,kn->k", nu, c_s),
            np.einsum("kn,kn->k", nu, g_s) - h)


def _independent(G: np.ndarray, cols: np.ndarray, n: int, tol: float = 1e-9) -> np.ndarray | None:
    """The first n-1 linearly independent columns among cols (Gram-Schmidt in index order) if
    G[:, cols] has rank exactly n-1, else None. Tendon columns are often dependent (several
    tendons on one node span a 2-D subspace), so a facet can hold more than n-1 columns; the
    index-order choice names it the same way at every s."""
    Q = np.zeros((n, 0))
    keep: list[int] = []
    for j in cols:
        g = G[:, j]
        r = g - Q @ (Q.T @ g)
        r = r - Q @ (Q.T @ r)
        nr = np.linalg.norm(r)
        if nr > tol * max(np.linalg.norm(g), 1e-300):
            if len(keep) == n - 1:
                return None  # rank n: not a facet
            keep.append(int(j))
            Q = np.hstack([Q, (r / nr)[:, None]])
    return np.array(keep, dtype=int) if len(keep) == n - 1 else None


class PolygonRows:
    """Discover P(s) on the s values of ``coeffs`` (the table) and keep the union of the facet
    rows found; ``canonical(coeffs)`` evaluates them (plus the joint-limit rows) at any s."""

    def __init__(self, problem: Problem, coeffs: PathCoeffs):
        import time

        t0 = time.perf_counter()
        self.problem = problem
        check_rank(coeffs)
        lo, hi = problem.tension_box()
        self.t_c, self.r = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self.lo, self.hi = lo, hi
        N, n, m = coeffs.G.shape
        self.n, self.m = n, m
        self.s = np.asarray(coeffs.s, dtype=float)
        if np.any(np.diff(self.s) <= 0):
            raise ValueError("PolygonRows: the table s must be strictly increasing")
        self.book = _RowBook()
        self._span: dict = {}  # zero set of a facet -> its first n-1 independent columns
        self.stats = PolygonStats(points=N)
        lp = _LP(lo, hi, n)
        edges_at: list[set[int]] = []
        thetas = np.linspace(0.0, 2 * np.pi, START, endpoint=False) + 0.1
        for k in range(N):
            pt = (coeffs.G[k], coeffs.m_s[k], coeffs.c_s[k], coeffs.g_s[k])
            lp.set_point(*pt)
            rows, thetas_next = self._polygon(lp, k, pt, thetas)
            edges_at.append(rows)
            if thetas_next is not None and len(thetas_next) >= 3:
                thetas = thetas_next
        # live at k: edges at k - 1, k, k + 1 (local rows only at their own point)
        R = len(self.book.kinds)
        self.live = np.zeros((N, R), dtype=bool)
        local = np.array([kd[0] == "local" for kd in self.book.kinds], dtype=bool)
        for k, rows in enumerate(edges_at):
            idx = np.fromiter(rows, dtype=int, count=len(rows))
            for j in (k - 1, k, k + 1):
                if 0 <= j < N:
                    self.live[j, idx[~local[idx]]] = True
            self.live[k, idx[local[idx]]] = True
        st = self.stats
        st.facets = sum(kd[0] == "facet" for kd in self.book.kinds)
        st.fixed = sum(kd[0] == "normal" for kd in self.book.kinds)
        st.local = int(local.sum())
        st.seconds = time.perf_counter() - t0
        self.labels = tuple(self._label(kd) for kd in self.book.kinds)

    @staticmethod
    def _label(kind) -> str:
        if kind[0] == "facet":
            return f"facet {'+' if kind[2] > 0 else '-'}{{{','.join(map(str, kind[1]))}}}"
        if kind[0] == "normal":
            return "zonotope support (fixed normal)"
        return f"polygon edge at table point {kind[1]}"

    # -- one point --------------------------------------------------------------------------
    def _polygon(self, lp: _LP, k: int, pt, thetas) -> tuple[set[int], np.ndarray | None]:
        st = self.stats
        lps0 = st.lps

        def vertex(theta):
            st.lps += 1
            if st.lps - lps0 > MAX_LP:
                raise TotError(f"free allocation polygon at s = {self.s[k]:.6g}: no convergence "
                               f"after {MAX_LP} LPs")
            out = lp.solve(np.array([np.cos(theta), np.sin(theta)]))
            return None if out is None else _Vertex(float(theta), out[0], out[1])

        first = vertex(float(thetas[0]))
        if first is None:
            st.infeasible += 1
            return {self.book.add(None, ("local", k, (0.0, 0.0, 1.0)))}, None
        lp.keep_basis()
        ring = [first] + [vertex(float(th)) for th in thetas[1:]]
        uniq: list[_Vertex] = []
        for v in ring:
            if not uniq or not self._same(v.x, uniq[-1].x):
                uniq.append(v)
        if len(uniq) > 1 and self._same(uniq[0].x, uniq[-1].x):
            uniq.pop()
        if len(uniq) == 1:  # P(s) is a point: keep it as three half-planes at this point
            st.degenerate += 1
            a0, b0 = uniq[0].x
            return {self.book.add(None, ("local", k, (1.0, 0.0, -a0))),
                    self.book.add(None, ("local", k, (-1.0, 0.0, a0))),
                    self.book.add(None, ("local", k, (0.0, 1.0, -b0)))}, None
        rows: set[int] = set()
        normals: list[float] = []  # edge normal angles, counter-clockwise
        L = len(uniq)
        for i in range(L):
            u, v = uniq[i], uniq[(i + 1) % L]
            thv = v.theta if i + 1 < L else v.theta + 2 * np.pi
            self._pair(lp, k, pt, u, v, u.theta, thv, vertex, rows, normals)
        st.edges += len(normals)
        if len(normals) < 2:
            return rows, None
        # next start directions: bisectors of consecutive edge normals (inside each vertex's cone)
        nm = np.unwrap(np.asarray(normals))
        nxt = np.r_[nm, nm[0] + 2 * np.pi]
        bis = 0.5 * (nxt[:-1] + nxt[1:])
        return rows, np.sort(np.mod(bis, 2 * np.pi))

    def _same(self, x, y) -> bool:
        return bool(np.linalg.norm(x - y) <= SAME * (1.0 + np.linalg.norm(x) + np.linalg.norm(y)))

    def _pair(self, lp, k, pt, u, v, thu, thv, vertex, rows, normals) -> None:
        """Confirm u -> v as an edge or split it; appends edge rows and normal angles in order."""
        stack = [(u, v, thu, thv)]
        while stack:
            u, v, thu, thv = stack.pop()
            d = v.x - u.x
            w = np.array([d[1], -d[0]])
            w /= np.linalg.norm(w)
            thw = float(np.arctan2(w[1], w[0]))
            thw = thu + np.mod(thw - thu, 2 * np.pi)
            if not (thu < thw < thv):  # rounding on a tiny edge: split at the bisector
                thw = 0.5 * (thu + thv)
                w = np.array([np.cos(thw), np.sin(thw)])
            if self._on_bound(u.x, v.x):
                normals.append(thw)
                continue
            row = self._facet_by_free(k, pt, u, v)
            if row is not None:
                rows.add(row)
                normals.append(thw)
                continue
            x = vertex(thw)
            val, ref = float(w @ x.x), max(float(w @ u.x), float(w @ v.x))
            scale = 1.0 + np.abs(w) @ (np.abs(u.x) + np.abs(v.x))
            if val <= ref + 1e-9 * scale or self._same(x.x, u.x) or self._same(x.x, v.x):
                rows.add(self._edge_row(lp, k, pt, u, v, w))
                normals.append(thw)
                continue
            # a new vertex between u and v: process (u, x) first (push it last)
            stack.append((x, v, thw, thv))
            stack.append((u, x, thu, thw))

    @staticmethod
    def _on_bound(x, y) -> bool:
        tol = 1e-9 * CAP
        if abs(x[1]) <= 1e-12 * (1 + abs(x[0])) and abs(y[1]) <= 1e-12 * (1 + abs(y[0])):
            return True  # b = 0
        return bool((abs(x[1] - CAP) <= tol and abs(y[1] - CAP) <= tol)
                    or (abs(abs(x[0]) - CAP) <= tol and abs(abs(y[0]) - CAP) <= tol and x[0] * y[0] > 0))

    def _free(self, t) -> np.ndarray:
        gap = FREE * (self.hi - self.lo)
        return (t > self.lo + gap) & (t < self.hi - gap)

    def _tight(self, abc, xs) -> bool:
        A, B, C = abc
        for x in xs:
            val = A * x[0] + B * x[1] + C
            if abs(val) > TIGHT * (abs(A * x[0]) + abs(B * x[1]) + abs(C) + 1e-300):
                return False
        return True

    def _null_normal(self, G, cols) -> np.ndarray | None:
        """Unit nu orthogonal to the columns cols if they have rank exactly n-1, else None."""
        n = self.n
        if len(cols) < n - 1:
            return None
        if n == 1:
            return np.ones(1)
        U, sv, _ = np.linalg.svd(G[:, cols], full_matrices=True)
        rank = int(np.sum(sv > 1e-9 * sv[0]))
        return U[:, n - 1] if rank == n - 1 else None

    def _try_facet(self, k, pt, nu, u, v) -> int | None:
        """The facet row with normal +-nu if it is tight at u and v (then u -> v is an edge).

        The facet is named by the whole zero set Z = {j : nu . G_j = 0} and the side, so it gets
        the same key wherever it is found (tendon columns are often dependent: several tendons
        on one node span a 2-D subspace, and a facet can hold more than n-1 columns)."""
        G, m_s, c_s, g_s = pt
        NG = nu @ G
        if not np.any(np.abs(NG) > 0):
            return None
        j = int(np.argmax(np.abs(NG)))
        if (NG[j] > 0) != (u.t[j] > self.t_c[j]):  # outward: nu . G_j > 0 where t_j is at hi
            nu, NG = -nu, -NG
        abc = _rows_from_nu(nu[None], G[None], m_s[None], c_s[None], g_s[None], self.t_c, self.r)
        if not self._tight(tuple(float(x[0]) for x in abc), (u.x, v.x)):
            return None
        zero = np.abs(NG) <= ZERO * np.linalg.norm(G, axis=0)
        zkey = tuple(np.where(zero)[0].tolist())
        S = self._span.get(zkey)
        if S is None:
            S = np.zeros(0, dtype=int) if self.n == 1 else _independent(G, np.where(zero)[0], self.n, tol=1e-7)
            if S is None:
                return None
            self._span[zkey] = S
        # the row function of key (S, sigma) is sigma * unit cofactor of G_S(s); check it is nu here
        # (if c(s) changes sign along the path, so does this det: the key follows the facet)
        if self.n == 1:
            sigma = float(np.sign(nu[0]))
        else:
            GS = G[:, S]
            d = np.linalg.det(np.column_stack([nu, GS]))
            if abs(d) <= 1e-10 * np.prod(np.linalg.norm(GS, axis=0)):
                return None  # G_S nearly rank-deficient here: the orientation is not reliable
            sigma = float(np.sign(d))
        key = (tuple(int(x) for x in S), sigma)
        return self.book.add(key, ("facet", key[0], sigma))

    def _facet_by_free(self, k, pt, u, v) -> int | None:
        S = np.where(self._free(u.t) | self._free(v.t))[0]
        nu = self._null_normal(pt[0], S)
        return None if nu is None else self._try_facet(k, pt, nu, u, v)

    def _edge_row(self, lp, k, pt, u, v, w) -> int:
        """The row of a confirmed edge u -> v with outward normal w (the LP just solved in w)."""
        G, m_s, c_s = pt[0], pt[1], pt[2]
        y = np.asarray(lp.h.getSolution().row_dual, float)
        ny = np.linalg.norm(y)
        if ny > 0:
            nu = y / ny
            if (np.array([nu @ m_s, nu @ c_s]) @ w) < 0:
                nu = -nu
            NG = nu @ G
            zero = np.where(np.abs(NG) <= ZERO * np.linalg.norm(G, axis=0))[0]
            nf = self._null_normal(G, zero)
            if nf is not None:
                row = self._try_facet(k, pt, nf, u, v)
                if row is not None:
                    return row
            abc = _rows_from_nu(nu[None], G[None], m_s[None], c_s[None], pt[3][None], self.t_c, self.r)
            if self._tight(tuple(float(x[0]) for x in abc), (u.x, v.x)):
                key = tuple(np.round(nu, 12))
                return self.book.add(key, ("normal", nu))
        # last resort: the supporting half-plane w . x <= w . u, at this table point only
        return self.book.add(None, ("local", k, (float(w[0]), float(w[1]), -float(w @ u.x))))

    # -- evaluation -------------------------------------------------------------------------
    def live_at(self, s: np.ndarray) -> np.ndarray:
        """(K, R) rows live at each s: a table point's own set, else the union of its bracket's."""
        s = np.asarray(s, dtype=float)
        j = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 1)
        on = np.isclose(self.s[j], s, rtol=0, atol=1e-13)
        j1 = np.minimum(j + 1, len(self.s) - 1)
        live = self.live[j] | np.where(on[:, None], False, self.live[j1])
        # points outside the table (or exactly at it) use the nearest table point
        return live

    def tendon_rows(self, c: PathCoeffs):
        K = len(c.s)
        R = len(self.book.kinds)
        A = np.zeros((K, R))
        B = np.zeros((K, R))
        C = np.full((K, R), -1.0)
        live = self.live_at(c.s)
        on = None
        for r, kind in enumerate(self.book.kinds):
            ks = np.where(live[:, r])[0]
            if not ks.size:
                continue
            if kind[0] == "local":
                if on is None:
                    j = np.clip(np.searchsorted(self.s, c.s, side="right") - 1, 0, len(self.s) - 1)
                    on = np.where(np.isclose(self.s[j], c.s, rtol=0, atol=1e-13), j, -1)
                ks = ks[on[ks] == kind[1]]
                A[ks, r], B[ks, r], C[ks, r] = kind[2]
                continue
            G = c.G[ks]
            nu = kind[2] * facet_normal(G, kind[1])[0] if kind[0] == "facet" else np.tile(kind[1], (len(ks), 1))
            A[ks, r], B[ks, r], C[ks, r] = _rows_from_nu(nu, G, c.m_s[ks], c.c_s[ks], c.g_s[ks], self.t_c, self.r)
        return A, B, C

    def canonical(self, c: PathCoeffs) -> Canonical:
        """Tendon rows (this row set, exact at c.s) and the joint-limit rows of ``canonical``."""
        check_rank(c)
        A, B, C = self.tendon_rows(c)
        joint = canonical(self.problem, c, tendons=False)
        return Canonical(c.s, np.hstack([A, joint.A]), np.hstack([B, joint.B]), np.hstack([C, joint.C]),
                         joint.b_max, self.labels + joint.labels)


def polygon_rows(problem: Problem, coeffs: PathCoeffs) -> Canonical:
    """The admissible polygons P(s) at the s values of ``coeffs`` as canonical rows (tendon
    facets found by LP, plus the joint-limit rows): the same f, g and MVC there as the explicit
    facet rows of ``canonical``, for any number of tendons."""
    return PolygonRows(problem, coeffs).canonical(coeffs)
