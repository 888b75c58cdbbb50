"""From a phase-plane profile to a certified Result.

The certificate does not trust the solver's path dynamics: it samples q(s), qdot = q' sdot,
qddot = q' a + q'' b from the returned profile, recomputes tau = M qddot + V qdot + g with
the model (inverse dynamics), allocates tensions by the problem's mode and checks them against
the tension box (shrunk by the margin), the joint limits and the boundary speeds, on a bound
over whole segments (five samples each plus a second-difference remainder, :func:`_bound`),
within a tolerance per tendon relative to its box width (TensionBox.tolerance, with an absolute
floor) and per limit relative to its cap.

Evaluation (the checks themselves do not depend on it): chunks of CHUNK segments at a time
(bounded memory), the model's inverse dynamics as one compiled batch call per chunk
(tot.model.compiled) and only if some check needs tau (tendons or torque limits), the node
samples that finish() evaluated reused, tensions allocated per chunk in one call.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import allocation as alloc
from .allocation.box import TOL_REL  # per tendon: relative to the width of its box (with a floor)
from .constraints.discretization import POSITIONS
from .constraints.limits import LIMITS
from .hermite import at, segment_times
from .problem import Problem
from .result import Certificate, Profile, Result, Status



class Samples(NamedTuple):
    """Recomputed trajectory at sample points: q, qdot, qddot, tau (K, n), G (K, n, m)."""

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    tau: np.ndarray
    G: np.ndarray


CHUNK = 2048  # segments (3 or 2 samples each) evaluated and checked at a time: bounded memory


def _dynamics(problem: Problem, q, qdot, qddot):
    """tau (K, n), G (K, n, m) by the model's inverse dynamics in one batch call (compiled:
    tot.model.compiled); zeros (no evaluation) when no constraint involves tau."""
    K, n = q.shape
    if not problem.needs_dynamics:  # kinematic limits only: tau and G never enter a check
        return np.zeros((K, n)), np.zeros((K, n, 0))
    tau, G = problem.model.batch("inverse_dynamics")(q, qdot, qddot)  # compiled, one C loop
    if problem.model.m == 0:
        G = np.zeros((K, n, 0))
    return tau, G


def _kinematics(qs, qss, a, b):
    sdot = np.sqrt(np.maximum(b, 0.0))  # NaN stays NaN (np.maximum propagates it)
    with np.errstate(invalid="ignore"):
        return qs * sdot[:, None], qs * a[:, None] + qss * b[:, None]


def _inverse_dynamics(problem: Problem, s, a, b) -> Samples:
    path = problem.path
    with np.errstate(invalid="ignore"):
        q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    qdot, qddot = _kinematics(qs, qss, a, b)
    return Samples(q, qdot, qddot, *_dynamics(problem, q, qdot, qddot))


class _Tensions:
    """Allocation of one stream of samples, called chunk by chunk in order: least squares by
    Corollary 2 (batched), free and minmax by eta_inf with one allocator warm-started along the
    whole stream (as one call of :func:`tensions_for` over all of it)."""

    def __init__(self, problem: Problem, mode: str | None = None):
        from .feasibility import RANK_TOL, rank_scale

        self.mode = mode or problem.allocation
        self.box = problem.box
        self.allocator = None
        scale = rank_scale(problem) if problem.has_tendons and problem.path is not None else None
        self.rank_tol = None if scale is None else RANK_TOL * scale  # where G drops rank on the path

    def __call__(self, G, tau) -> np.ndarray:
        box = self.box
        if self.mode == "least_squares":
            return alloc.least_squares_batch(G, tau, box.t_min, box.t_max, tol=self.rank_tol)
        if self.allocator is None:  # warm-started along the path
            self.allocator = alloc.MinMaxAllocator(box.t_min, box.t_max, box=box, rank_tol=self.rank_tol)
        return _minmax_stream(self.allocator, G, tau)


def _minmax_stream(allocator, G, tau) -> np.ndarray:
    return allocator.batch(G, tau)  # in order, warm-started: as one call per point


def tensions_for(problem: Problem, G: np.ndarray, tau: np.ndarray, mode: str | None = None):
    """Tensions (N, m) and saturation S (N,) by the allocation mode: least_squares by
    Corollary 2, free and minmax by eta_inf (the min-max choice among all admissible t)."""
    t = _Tensions(problem, mode)(G, tau)
    return t, problem.box.saturation(t)


def _finite_rows(G: np.ndarray, tau: np.ndarray) -> np.ndarray:
    N = len(tau)
    return np.all(np.isfinite(tau), axis=1) & np.all(np.isfinite(G.reshape(N, -1)), axis=1)


def _tensions_finite(problem: Problem, G: np.ndarray, tau: np.ndarray, good: np.ndarray | None = None,
                     tensions=None, saturation: bool = True, finite: bool = False):
    """Tensions and S (None without ``saturation``) where G and tau are finite (and ``good``);
    NaN elsewhere (never allocated). ``finite``: ``good`` already excludes every row of G and
    tau that is not finite."""
    N, m = len(tau), problem.model.m
    if finite:
        fin = good
    else:
        fin = _finite_rows(G, tau) if good is None else good & _finite_rows(G, tau)
    allocate = tensions or _Tensions(problem)
    if fin.all():  # (no copies of G and tau where every point is allocated)
        t = allocate(G, tau)
        return t, (problem.box.saturation(t) if saturation else None)
    t = np.full((N, m), np.nan)
    S = np.full(N, np.nan) if saturation else None
    if np.any(fin):
        t[fin] = allocate(G[fin], tau[fin])
        if saturation:
            S[fin] = problem.box.saturation(t[fin])
    return t, S


SUBSAMPLES = POSITIONS  # positions within each segment that are checked (and enforced)
BETWEEN = (0.25, 0.75)  # the quarter points: with SUBSAMPLES the five positions W5
W5 = (0.0, 0.25, 0.5, 0.75, 1.0)  # equally spaced: the between-sample bound of _bound


def _sample(s, a_seg, b, w, a_end=None):
    """Points at positions w of every segment: s, a, b of the representation (tot.hermite.at:
    the segment's a and b linear in s where a_end == a, the Hermite cubic's a and b elsewhere)."""
    return at(s, b, a_seg, a_seg if a_end is None else a_end, w)


def _nanmax(x: float, y: float) -> float:
    """max that propagates NaN (as np.max over the union of two sets of samples)."""
    return x if np.isnan(x) else (y if np.isnan(y) else max(x, y))


SAFETY = 2.0  # factor on the second-difference remainder of _bound


def _bound(F: np.ndarray) -> np.ndarray:
    """An upper bound of a one-sided excess f (<= 0 inside) over whole segments, from its values
    F (nk, 5, r) at the equally spaced positions W5 of every segment (spacing h = ds / 4).

    On the interval [x_j, x_j+1] (u in [0, 1]) f lies below its chord plus the parabola of its
    concavity, f <= F_j + d u + c u (1 - u) with d = F_j+1 - F_j and 2 c = h^2 max(-f'', 0)
    there (f - chord vanishes at both ends), whose maximum is taken in closed form (at
    u* = 1/2 + d / (2 c), clipped to [0, 1]). h^2 f'' is estimated by the two second
    differences D = F_i-1 - 2 F_i + F_i+1 = h^2 f''(xi_i) nearest to the interval (centers j,
    j + 1, clipped to 1 .. 3): 2 c = SAFETY max(0, -D', -D''), SAFETY = 2. Exact (with the
    factor 2 to spare) for a cubic f on the inner intervals, for a quadratic on all; on the end
    intervals it holds while f'' changes by less than its size across a stencil. Kinks: f is a
    smooth function of s for least squares (linear in tau) and the limits; the min-max value is
    convex in tau (an LP's value), so its kinks along a smooth tau(s) are convex, below the
    chord, and need no remainder.

    Evaluated exactly only where the cheap bound max F + SAFETY max |D| / 8 (>= it) is positive:
    elsewhere that cheap bound (<= 0: inside) stands in. Returns (nk, r); NaN gives inf."""
    with np.errstate(invalid="ignore"):
        D = F[:, :-2] - 2.0 * F[:, 1:-1] + F[:, 2:]  # (nk, 3, r): centers 1, 2, 3
        out = np.max(F, axis=1) + (SAFETY / 8.0) * np.max(np.abs(D), axis=1)
    k, j = np.nonzero(~(out <= 0.0))  # (NaN included)
    if k.size:
        out[k, j] = _bound_exact(F[k, :, j], D[k, :, j])
    return out


def _bound_exact(X: np.ndarray, D: np.ndarray) -> np.ndarray:
    """:func:`_bound` on rows X (K, 5) with their second differences D (K, 3)."""
    Dp, Dq = D[:, [0, 0, 1, 1]], D[:, [1, 1, 2, 2]]  # the two stencils nearest to interval j = 0 .. 3
    F0, F1 = X[:, :-1], X[:, 1:]
    with np.errstate(invalid="ignore", divide="ignore"):  # inf samples (not finite): inf or NaN
        d = F1 - F0
        c = 0.5 * SAFETY * np.maximum(-np.minimum(Dp, Dq), 0.0)
        u = np.where(c > 0, np.clip(0.5 + d / np.where(c > 0, 2.0 * c, 1.0), 0.0, 1.0), (d > 0) * 1.0)
        g = F0 + d * u + c * u * (1.0 - u)
        out = np.max(np.maximum(g, np.maximum(F0, F1)), axis=1)
    bad = np.any(np.isnan(X), axis=1) | np.isnan(out)
    return np.where(bad, np.inf, out)


RANK_TOL = 1e-9  # as tot.constraints.rows: sigma_min(G) <= RANK_TOL x the segment's largest sigma_1
# the value at position p of W5 from the other four (cubic through positions 1, 2, 3 for the
# ends: the quadratic through them, extrapolated)
_FROM_OTHERS = np.array([[0, 3, -3, 1, 0], [0.25, 0, 1.5, -1, 0.25], [-1 / 6, 2 / 3, 0, 2 / 3, -1 / 6],
                         [0.25, -1, 1.5, 0, 0.25], [0, 1, -3, 3, 0]])


def _at_rank_drops(F: np.ndarray, cand: np.ndarray, G3: np.ndarray, G2: np.ndarray):
    """F (nk, 5, m) with the tensions of segments ``cand`` at a sample where G drops rank
    replaced by their limit from the segment's other samples (at G = 0 every t is admissible
    and the allocation picks one: it is checked there, but it is no value of the continuous
    t(s) the bound needs; a path coasting through G = 0 has t -> a finite limit). One such
    sample per segment at most; None where none is found. G3, G2: G at the checked samples and
    the quarter points (as in :func:`_by_position`)."""
    k = cand
    Gk = np.empty((len(k), 5) + G3.shape[1:])
    Gk[:, 0::2] = G3[(3 * k)[:, None] + np.arange(3)]
    Gk[:, 1::2] = G2[(2 * k)[:, None] + np.arange(2)]
    if not np.all(np.isfinite(Gk)) or Gk.shape[-1] == 0:
        Gk = np.nan_to_num(Gk)
    sv = np.linalg.svd(Gk, compute_uv=False)  # (K, 5, min(n, m))
    scale = np.max(sv[:, :, 0], axis=1)
    drop = sv[:, :, -1] <= RANK_TOL * scale[:, None]
    one = np.nonzero((np.sum(drop, axis=1) == 1) & (scale > 0))[0]
    if not one.size:
        return None
    out = F.copy()
    p = np.argmax(drop[one], axis=1)
    out[k[one], p] = np.einsum("kq,kqm->km", _FROM_OTHERS[p], F[k[one]])
    return out


def _by_position(x3: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """(nk, 5, ...) in the order of W5 from the checked samples x3 (3 per segment: start,
    midpoint, end) and the quarter points x2 (2 per segment)."""
    nk = len(x3) // 3
    a3, a2 = x3.reshape((nk, 3) + x3.shape[1:]), x2.reshape((nk, 2) + x2.shape[1:])
    out = np.empty((nk, 5) + x3.shape[1:])
    out[:, 0::2], out[:, 1::2] = a3, a2
    return out


def _finite_or_inf(x: np.ndarray) -> np.ndarray:
    return np.where(np.isnan(x), np.inf, x)


class _Excess:
    """The certificate's reductions over a stream of sample chunks, in sample order: at the
    checked samples (start, midpoint, end of every segment) the worst tension excess beyond the
    box with its (sample, tendon), max |G t - tau|, every limit's worst relative excess, max
    |tau|; at the quarter points the same excesses (reported); over whole segments the bound of
    :func:`_bound` per tendon (against its tolerance, TensionBox.tolerance) and per limit row.
    Equal to the reductions over all samples at once."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.tensions = _Tensions(problem) if problem.has_tendons else None
        self.tensions_b = _Tensions(problem) if problem.has_tendons else None  # quarter points' stream
        m = problem.model.m
        self.best, self.worst, self.best_b = -np.inf, None, -np.inf
        self.ratio, self.ratio_at = -np.inf, None  # worst bound / tolerance and its (s, tendon)
        self.bound = -np.inf  # worst bound (N)
        self.up, self.down = np.full(m, -np.inf), np.full(m, -np.inf)  # per tendon: beyond hi, below lo
        self.resid = float("nan") if not problem.has_tendons else -np.inf
        self.limits = [-np.inf] * len(LIMITS)
        self.limits_b = [-np.inf] * len(LIMITS)
        self.limits_bound = [-np.inf] * len(LIMITS)
        self.limit_rows: dict[str, np.ndarray] = {}  # per limit: worst bound per component
        # per segment (chunks, concatenated by seg()): tension bounds beyond hi / below lo (N, m),
        # each limit's bound per component (N, n): where the back-off of tot.solvers.base acts
        self.up_seg, self.down_seg, self.limit_seg = [], [], {}
        self.tau_max = 0.0
        self.any = False

    @staticmethod
    def _bad(n, x: Samples) -> np.ndarray:
        bad = np.zeros(n, dtype=bool)
        for arr in x:
            if not np.isfinite(arr).all():  # (the per-sample test only where something is not finite)
                bad |= ~np.all(np.isfinite(arr.reshape(n, -1)), axis=1)
        return bad

    def _tension_bounds(self, F):
        """(up, down, B) (nk, m): bounds over every segment of each tendon's excess beyond hi,
        below lo, and either, from the tensions F (nk, 5, m) at W5."""
        box = self.problem.box
        if self.problem.allocation == "least_squares":  # t(s) unique and smooth: each tendon
            up, down = _bound(F - box.hi), _bound(box.lo - F)
            return up, down, np.maximum(up, down)
        # a min-max choice of t need not be unique (nor continuous): its value is, V =
        # max_j excess_j / w_j (= S - delta, scaled), and every excess_j <= V w_j
        w = box.hi - box.lo
        U, L = F - box.hi, box.lo - F
        V = np.max(np.maximum(U, L) / w, axis=2, keepdims=True)  # (nk, 5, 1)
        Bv = _bound(_finite_or_inf(V))[:, 0]
        with np.errstate(invalid="ignore"):
            R = np.where(np.isfinite(Bv), Bv - np.max(V[:, :, 0], axis=1), np.inf)[:, None]
        B = Bv[:, None] * w
        up = np.minimum(_finite_or_inf(U.max(axis=1)) + R * w, B)  # per tendon, for the back-off
        down = np.minimum(_finite_or_inf(L.max(axis=1)) + R * w, B)
        return up, down, B

    def add(self, ss, x: Samples, sb, xb: Samples):
        """Reduce one chunk: checked samples (ss, x), quarter points (sb, xb). Returns (t,
        allocated): the checked samples' tensions and where they were allocated (None without
        tendons)."""
        problem = self.problem
        # NaN anywhere (profile, path, dynamics) fails: it is never read as a zero violation
        bad, bad_b = self._bad(len(ss), x), self._bad(len(sb), xb)
        out = None
        if self.tensions is not None:
            box = problem.box
            t, _ = _tensions_finite(problem, x.G, x.tau, ~bad, self.tensions, saturation=False, finite=True)
            tb, _ = _tensions_finite(problem, xb.G, xb.tau, ~bad_b, self.tensions_b, saturation=False,
                                     finite=True)
            out = (t, ~bad)
            excess = _finite_or_inf(box.excess(t))  # NaN: G t = tau unsolvable, or a bad sample
            k, j = np.unravel_index(np.argmax(excess), excess.shape)
            if excess[k, j] > self.best:  # the first of equal maxima, as one argmax over all
                self.best = float(excess[k, j])
                self.worst = (float(ss[k]), problem.model.tendon_names[j])
            self.best_b = max(self.best_b, float(np.max(_finite_or_inf(box.excess(tb)))))
            F = _by_position(t, tb)  # (nk, 5, m)
            up, down, B = self._tension_bounds(F)
            cand = np.nonzero(np.max(B, axis=1) > 0.5 * np.min(box.tolerance))[0]
            if cand.size:  # where it matters: a sample at a rank drop of G carries no limit value
                fixed = _at_rank_drops(F, cand, x.G, xb.G)
                if fixed is not None:
                    up, down, B = self._tension_bounds(fixed)
            self.up, self.down = np.maximum(self.up, up.max(axis=0)), np.maximum(self.down, down.max(axis=0))
            self.up_seg.append(up)
            self.down_seg.append(down)
            r = B / box.tolerance
            k, j = np.unravel_index(np.argmax(r), r.shape)
            if r[k, j] > self.ratio:
                self.ratio = float(r[k, j])
                self.ratio_at = (float(ss[3 * k + 1]), problem.model.tendon_names[j])
            self.bound = max(self.bound, float(np.max(B)))
            for tt, xx in ((t, x), (tb, xb)):
                ok = np.all(np.isfinite(tt), axis=1)
                if np.all(ok):
                    res = np.abs(np.einsum("knm,km->kn", xx.G, tt) - xx.tau)
                else:
                    res = np.abs(np.einsum("knm,km->kn", xx.G[ok], tt[ok]) - xx.tau[ok]) if np.any(ok) else None
                if res is not None and res.size:
                    self.resid = _nanmax(self.resid, float(np.max(res)))
        elif (np.any(bad) or np.any(bad_b)) and self.best < np.inf:
            self.best = self.ratio = self.bound = np.inf
            where = ss[int(np.argmax(bad))] if np.any(bad) else sb[int(np.argmax(bad_b))]
            self.worst = self.ratio_at = (float(where), None)
        for i, limit in enumerate(LIMITS):
            rows, rows_b = limit.excess_rows(problem, x), limit.excess_rows(problem, xb)
            if rows is None or rows_b is None:  # a limit that reports only its worst excess
                e, eb = (limit.excess(problem, y) for y in (x, xb))
                e, eb = (np.inf if np.isnan(v) else v for v in (e, eb))
                self.limits[i], self.limits_b[i] = max(self.limits[i], e), max(self.limits_b[i], eb)
                self.limits_bound[i] = max(self.limits_bound[i], e, eb)
                continue
            rows, rows_b = _finite_or_inf(rows), _finite_or_inf(rows_b)
            if not rows.shape[1]:
                continue
            self.limits[i] = max(self.limits[i], float(np.max(rows)))
            self.limits_b[i] = max(self.limits_b[i], float(np.max(rows_b)))
            Bs = _bound(_by_position(rows, rows_b))  # (nk, 2n): per segment and row
            Bl = Bs.max(axis=0)  # per row, over the chunk's segments
            n = rows.shape[1] // 2
            comp = np.maximum(Bl[:n], Bl[n:])  # the +x and -x rows of one component
            self.limit_seg.setdefault(limit.name, []).append(np.maximum(Bs[:, :n], Bs[:, n:]))
            prev = self.limit_rows.get(limit.name)
            self.limit_rows[limit.name] = comp if prev is None else np.maximum(prev, comp)
            self.limits_bound[i] = max(self.limits_bound[i], float(np.max(Bl)))
        for tau in (x.tau, xb.tau):
            if tau.size:
                tm = float(np.max(np.abs(tau)))
                self.tau_max = _nanmax(self.tau_max, tm if np.isfinite(tm) else np.inf)
        self.any = True
        return out

    def seg(self):
        """(up, down, limits): the per-segment bounds, (N, m), (N, m), {name: (N, n)}."""
        m = self.problem.model.m
        cat = (lambda x: np.concatenate(x) if x else np.zeros((0, m)))
        return cat(self.up_seg), cat(self.down_seg), {k: np.concatenate(v) for k, v in self.limit_seg.items()}

    def result(self):
        """(viol, worst, resid, lim, tau_max) at the checked samples, as the one-shot
        evaluation over all samples."""
        viol, worst = 0.0, None
        if self.any:
            viol = max(self.best, 0.0)
            worst = self.worst if viol > 0 else None
        lim = max([0.0] + (self.limits if self.any else []))
        return viol, worst, self.resid, max(lim, 0.0), self.tau_max


class _Nodes(NamedTuple):
    """What finish() evaluated at the nodes s_k with a_k (a_end_N-1 at s_N): path q, q', q''
    and the samples there. ``collect`` = (t (N+1, m), allocated (N+1,)): filled by the
    certificate with the tensions it allocates at the nodes, where the allocation is a function
    of the point alone (:func:`_per_point`): finish() takes its node tensions from there instead
    of allocating them apart."""

    qs: np.ndarray
    qss: np.ndarray
    x: Samples
    collect: tuple | None = None


def _per_point(problem: Problem) -> bool:
    """Whether the allocation of a sample depends on that sample alone: least squares
    (Corollary 2), or min-max with a one-dimensional null space (the exact 1-D minimum); the
    simplex of larger null spaces is warm-started along the stream."""
    return problem.allocation == "least_squares" or problem.model.m - problem.model.n == 1


def _streams(problem: Problem, s, a_seg, b, nodes: _Nodes | None, a_end=None):
    """The checked samples and the quarter points, chunk by chunk: ((s, Samples), (s, Samples)).

    Checked (SUBSAMPLES = start, midpoint, end of every segment, in that order), each with the
    representation's own (a, b): a_k at a segment's start, a_end_k at its end, the midpoint by
    tot.hermite.at. The segment starts and the last end are the nodes that finish() evaluated
    (same point, same a); the other ends share q, q', q'' with the nodes. The quarter points
    (BETWEEN) come from the same tot.hermite.at call and path evaluation as the midpoints."""
    path = problem.path
    N = len(s) - 1
    a_end = a_seg if a_end is None else a_end
    if nodes is None:
        q_n, qs_n, qss_n = path(s, 0), path(s, 1), path(s, 2)
        qdot_n, qddot_n = _kinematics(qs_n, qss_n, np.concatenate([a_seg, a_end[-1:]]), b)
        nodes = _Nodes(qs_n, qss_n, Samples(q_n, qdot_n, qddot_n, *_dynamics(problem, q_n, qdot_n, qddot_n)))
    xn = nodes.x
    ds = np.diff(s)
    W = (BETWEEN[0], 0.5, BETWEEN[1])
    dyn = problem.needs_dynamics
    for k0 in range(0, N, CHUNK):
        k1 = min(k0 + CHUNK, N)
        nk = k1 - k0
        K = 3 * nk
        last = k1 == N  # the last segment's end is s_N, evaluated by finish with a_end_N-1

        def by_seg(v):  # rows 3k, 3k + 1, 3k + 2 of segment k as v[k, 0 .. 2] (a view)
            return v.reshape((nk, 3) + v.shape[1:])

        # the points at W of every segment (segment k's three first): midpoints and quarter points
        sw, aw, bw = _sample(s[k0:k1 + 1], a_seg[k0:k1], b[k0:k1 + 1], W, a_end[k0:k1])
        qw, qsw, qssw = path(sw, 0), path(sw, 1), path(sw, 2)
        qdot_w, qddot_w = _kinematics(qsw, qssw, aw, bw)
        # the segment ends: node k + 1 with a_end_k (elementwise: node N's values are finish's)
        qdot_e, qddot_e = _kinematics(nodes.qs[k0 + 1:k1 + 1], nodes.qss[k0 + 1:k1 + 1], a_end[k0:k1],
                                      b[k0 + 1:k1 + 1])
        q_m, qdot_m, qddot_m = by_seg(qw)[:, 1], by_seg(qdot_w)[:, 1], by_seg(qddot_w)[:, 1]
        if dyn:  # midpoints and ends anew (node N: finish's)
            ne = nk - 1 if last else nk
            tau_new, G_new = _dynamics(problem, np.concatenate([q_m, xn.q[k0 + 1:k0 + 1 + ne]]),
                                       np.concatenate([qdot_m, qdot_e[:ne]]),
                                       np.concatenate([qddot_m, qddot_e[:ne]]))
            tau_e, G_e = tau_new[nk:], G_new[nk:]
            if last:
                tau_e, G_e = np.concatenate([tau_e, xn.tau[N:]]), np.concatenate([G_e, xn.G[N:]])

        # interleave: sample 3k node k (finish's), 3k+1 midpoint k, 3k+2 node k+1 with a_end_k
        def weave(node_vals, mid_vals, end_vals):
            out = np.empty((nk, 3) + node_vals.shape[1:])
            out[:, 0], out[:, 1], out[:, 2] = node_vals, mid_vals, end_vals
            return out.reshape((K,) + node_vals.shape[1:])

        ss = weave(s[k0:k1], by_seg(sw)[:, 1], s[k0:k1] + ds[k0:k1])
        q = weave(xn.q[k0:k1], q_m, xn.q[k0 + 1:k1 + 1])
        qdot = weave(xn.qdot[k0:k1], qdot_m, qdot_e)
        qddot = weave(xn.qddot[k0:k1], qddot_m, qddot_e)
        if dyn:
            x = Samples(q, qdot, qddot, weave(xn.tau[k0:k1], tau_new[:nk], tau_e),
                        weave(xn.G[k0:k1], G_new[:nk], G_e))
        else:
            x = Samples(q, qdot, qddot, *_dynamics(problem, q, qdot, qddot))  # (zeros)
        # the quarter points, in order (segment k: w = 1/4, 3/4)
        quarter = [by_seg(v)[:, ::2].reshape((2 * nk,) + v.shape[1:]) for v in (sw, qw, qdot_w, qddot_w)]
        xb = Samples(*quarter[1:], *_dynamics(problem, *quarter[1:]))
        start = np.arange(0, K, 3)
        at = (start, np.arange(k0, k1))  # (samples, nodes): the nodes among the checked samples
        if last:
            at = (np.append(start, K - 1), np.append(at[1], N))
        yield (ss, x, at), (quarter[0], xb)


def boundary_error(problem, sdot_start: float, sdot_end: float) -> float:
    """|sdot - sdot_start| at s = 0 and |sdot - sdot_end| at s = 1; at an end at rest (q' = 0:
    tot.path.paths.rest_ends) the condition is on qdot = q' sdot, which holds for any sdot, so
    the error there is |q'| |sdot - sdot_start| (zero up to the rounding of q')."""
    from .path.paths import rest_ends

    err = [abs(sdot_start - problem.sdot_start), abs(sdot_end - problem.sdot_end)]
    rest = rest_ends(problem.path) if problem.path is not None else (False, False)
    if any(rest):
        qs = np.max(np.abs(problem.path(np.array([0.0, 1.0]), 1)), axis=1)
        err = [e * float(q) if r else e for e, q, r in zip(err, qs, rest)]
    return max(err)


def certify(problem: Problem, s, a_seg, b, _nodes: _Nodes | None = None, a_end=None, dt=None) -> Certificate:
    """Check the profile densely: every segment at W5 = 0, 1/4, 1/2, 3/4, 1 (both ends included,
    so every node is checked with the accelerations of both adjacent segments: a_end of the one
    ending there, a of the one starting there), in the representation of tot.hermite that the
    Result and its trajectory() carry. The verdict ``ok`` is taken on a bound of every excess
    over whole segments (:func:`_bound`): per tendon (least squares; min-max: the allocation's
    value V = max_j excess_j / w_j) within TensionBox.tolerance = max(TOL_REL x box width,
    floor), per limit within TOL_REL of its cap. ``max_violation`` / ``limit_violation``
    report the excess at SUBSAMPLES (the points a grid method enforces), ``*_between`` at the
    quarter points, ``*_bound`` and ``violation_ratio`` the verdict's quantities.

    Evaluation: in chunks of CHUNK segments (bounded memory), one mapped inverse-dynamics call
    per chunk and only where a check needs tau (tendons or torque limits); the node samples that
    finish() already evaluated are reused (``_nodes``), and so are the representation's segment
    times ``dt`` (Profile.segment_times) when given."""
    s, a_seg, b = (np.asarray(x, dtype=float) for x in (s, a_seg, b))
    a_end = a_seg if a_end is None else np.asarray(a_end, dtype=float)
    box = problem.box
    ex = _Excess(problem)
    collect = _nodes.collect if _nodes is not None else None
    for (ss, x, at), (sb, xb) in _streams(problem, s, a_seg, b, _nodes, a_end):
        out = ex.add(ss, x, sb, xb)
        if collect is not None and out is not None:
            collect[0][at[1]] = out[0][at[0]]
            collect[1][at[1]] = out[1][at[0]]
    viol, worst, resid, lim, tau_max = ex.result()
    cert = Certificate(samples=3 * (len(s) - 1), tolerance=TOL_REL, max_violation=viol,
                       max_violation_rel=viol / box.scale, max_residual=resid, limit_violation=lim)
    if worst is not None:
        cert.worst_s, cert.worst_tendon = worst
    if ex.any:
        cert.max_violation_between = max(ex.best_b, 0.0) if problem.has_tendons else 0.0
        cert.limit_violation_between = max([0.0] + ex.limits_b)
        cert.max_violation_bound = max(ex.bound, 0.0) if problem.has_tendons else 0.0
        cert.violation_ratio = max(ex.ratio, 0.0) if problem.has_tendons else 0.0
        cert.limit_violation_bound = max([0.0] + ex.limits_bound)
        if ex.ratio > 1.0 and ex.ratio_at is not None:
            cert.bound_s, cert.bound_tendon = ex.ratio_at
    cert.samples_per_segment = len(W5)
    cert.tolerance_floor = box.floor
    cert.tolerance_min = float(np.min(box.tolerance)) if box.m else 0.0
    cert.sdot_start, cert.sdot_end = float(np.sqrt(b[0])), float(np.sqrt(b[-1]))
    cert.boundary_error = boundary_error(problem, cert.sdot_start, cert.sdot_end)
    res_ok = not problem.has_tendons or resid <= 1e-6 * max(1.0, tau_max)
    rest_ok = bool(cert.boundary_error <= 1e-6 and res_ok and np.all(np.isfinite(s))
                   and np.isfinite(_duration(s, b, a_seg, a_end, dt)))
    cert.ok = bool(cert.violation_ratio <= 1.0 and cert.limit_violation_bound <= TOL_REL and rest_ok)
    # per tendon and limit component, for the back-off of tot.solvers.base (not saved); rest_ok:
    # everything but the bounds passes
    up_seg, down_seg, limits_seg = ex.seg()
    cert.excess_detail = {"tension_hi": ex.up, "tension_lo": ex.down, "limits": dict(ex.limit_rows),
                          "tolerance": box.tolerance, "rest_ok": rest_ok, "s": s,
                          "tension_hi_seg": up_seg, "tension_lo_seg": down_seg, "limits_seg": limits_seg}
    return cert


def _duration(s, b, a_seg, a_end, dt=None) -> float:
    """The representation's traversal time (tot.hermite.segment_times, or the given ``dt``):
    inf where sdot = 0 at both ends of a segment, NaN or inf if anything is NaN."""
    if dt is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = segment_times(s, b, a_seg, a_end)
    return float(np.sum(dt))


def _node_tensions(problem: Problem, G, tau, t, allocated):
    """What :func:`_tensions_finite` (problem, G, tau) returns, from the tensions ``t`` allocated
    already where ``allocated``: the other nodes where G and tau are finite are allocated here."""
    fin = _finite_rows(G, tau)
    todo = fin & ~allocated
    if np.any(todo):
        t[todo] = _Tensions(problem)(G[todo], tau[todo])
    t[~fin] = np.nan
    if fin.all():
        return t, problem.box.saturation(t)
    S = np.full(len(tau), np.nan)
    if np.any(fin):
        S[fin] = problem.box.saturation(t[fin])
    return t, S


def finish(problem: Problem, solver: str, grid: int, prof: Profile, elapsed: float) -> Result:
    """Time samples at the nodes, tensions, saturation, certificate."""
    s, a, a_end = prof.s, prof.a, prof.a_end
    v = np.sqrt(prof.b)
    b = v * v  # what the Result carries (sdot) and its trajectory uses: the certified representation
    with np.errstate(divide="ignore", invalid="ignore"):
        # a solver's own times (integrator), else the representation's exact segment times
        time = prof.time if prof.time is not None else prof.times()
    a_node = np.concatenate([a, a_end[-1:]])  # a_k at node k, a_end_N-1 at s_N
    path = problem.path
    with np.errstate(invalid="ignore"):
        q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    qdot, qddot = _kinematics(qs, qss, a_node, b)
    tau, G = _dynamics(problem, q, qdot, qddot)
    res = Result(solver, problem.allocation, grid, Status.OPTIMAL, solve_time_s=elapsed,
                 duration=float(prof.extra.get("duration_exact", time[-1])), s=s, sdot=v, sddot=a,
                 sddot_end=a_end,
                 mvc=np.sqrt(np.maximum(prof.mvc_b, 0.0)) if prof.mvc_b is not None else np.zeros(0),
                 switch_points=prof.switch_points, time=time, q=q, qdot=qdot, qddot=qddot)
    res.extra = {k: val for k, val in prof.extra.items() if k != "duration_exact"}
    res.extra["duration_grid"] = float(time[-1])
    # an allocation that is a function of the point alone: the node tensions are those the
    # certificate allocates at its node samples (the same points, (G, tau) and allocation; least
    # squares factors G once for them and the samples at the same nodes with a_end); others here
    collect = None
    if problem.has_tendons and _per_point(problem):
        collect = (np.full((len(s), problem.model.m), np.nan), np.zeros(len(s), dtype=bool))
    elif problem.has_tendons:
        res.tensions, res.saturation = _tensions_finite(problem, G, tau)
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = prof.segment_times()
    nodes = _Nodes(qs, qss, Samples(q, qdot, qddot, tau, G), collect)
    res.certificate = certify(problem, s, a, b, nodes, a_end, dt)
    if collect is not None:
        res.tensions, res.saturation = _node_tensions(problem, G, tau, *collect)
    # the rule: optimal only with a finite duration and a passing certificate
    if not np.isfinite(res.duration):
        res.status = Status.FAILED
        stop = np.nonzero((b[:-1] <= 0) & (b[1:] <= 0))[0]
        res.fail_s = float(s[stop[0]]) if stop.size else None
        res.message = (f"duration is not finite ({res.duration}): "
                       + (f"sdot = 0 on [{s[stop[0]]:.6g}, {s[stop[0] + 1]:.6g}], the profile never moves on"
                          if stop.size else "the profile is not a number"))
    elif not res.certificate.ok:
        c = res.certificate
        res.status = Status.FAILED
        res.fail_s = c.bound_s if c.bound_s is not None else c.worst_s
        res.message = (f"certificate failed: tension violation {c.max_violation:.3g} N at s = {c.worst_s}"
                       + (f", tendon {c.worst_tendon}" if c.worst_tendon is not None else "")
                       + f"; bound over every segment {c.max_violation_bound:.3g} N = "
                       f"{c.violation_ratio:.3g} x the tolerance"
                       + (f" at s = {c.bound_s:.6g}, tendon {c.bound_tendon}" if c.bound_s is not None else "")
                       + f"; limit excess {c.limit_violation:.3g} (bound {c.limit_violation_bound:.3g}, "
                       f"tolerance {c.tolerance:g}); boundary error {c.boundary_error:.3g}")
        res.extra["certificate_failed"] = True
    return res
