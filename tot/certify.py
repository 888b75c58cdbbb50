"""From a phase-plane profile to a certified Result.

The certificate does not trust the solver's path dynamics: it samples q(s), qdot = q' sdot,
qddot = q' a + q'' b from the returned profile, recomputes tau = M qddot + V qdot + g with
the model (inverse dynamics), allocates tensions by the problem's mode and checks them against
the tension box (shrunk by the margin), the joint limits and the boundary speeds, on a bound
over whole segments (five samples each plus a second-difference remainder, :func:`segment_bound`),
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

from .allocation.box import TOL_REL  # per tendon: relative to the width of its box (with a floor)
from .constraints.discretization import POSITIONS
from .constraints.limits import LIMITS
from .hermite import at, segment_times
from .problem import Problem
from .recompute import Recomputed, Tensions, dynamics, finite_rows, kinematics, tensions_finite
from .recompute import tensions_for  # noqa: F401 - its former home: importable from here too
from .result import Certificate, Profile, Residual, Result, Status
from .segment_bound import W5, at_rank_drops, by_position, finite_or_inf, nanmax, segment_bound

CHUNK = 2048  # segments (3 or 2 samples each) evaluated and checked at a time: bounded memory

SUBSAMPLES = POSITIONS  # positions within each segment that are checked (and enforced)
BETWEEN = (0.25, 0.75)  # the quarter points: with SUBSAMPLES the five positions W5


def _sample(s, a_seg, b, w, a_end=None):
    """Points at positions w of every segment: s, a, b of the representation (tot.hermite.at:
    the segment's a and b linear in s where a_end == a, the Hermite cubic's a and b elsewhere)."""
    return at(s, b, a_seg, a_seg if a_end is None else a_end, w)



class _Excess:
    """The certificate's reductions over a stream of sample chunks, in sample order: at the
    checked samples (start, midpoint, end of every segment) the worst tension excess beyond the
    box with its (sample, tendon), max |G t - tau|, every limit's worst relative excess, max
    |tau|; at the quarter points the same excesses (reported); over whole segments the bound of
    :func:`segment_bound` per tendon (against its tolerance, TensionBox.tolerance) and per limit row.
    Equal to the reductions over all samples at once."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.tensions = Tensions(problem) if problem.has_tendons else None
        self.tensions_b = Tensions(problem) if problem.has_tendons else None  # quarter points' stream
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
    def _bad(n, x: Recomputed) -> np.ndarray:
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
            up, down = segment_bound(F - box.hi), segment_bound(box.lo - F)
            return up, down, np.maximum(up, down)
        # a min-max choice of t need not be unique (nor continuous): its value is, V =
        # max_j excess_j / w_j (= S - delta, scaled), and every excess_j <= V w_j
        w = box.hi - box.lo
        U, L = F - box.hi, box.lo - F
        V = np.max(np.maximum(U, L) / w, axis=2, keepdims=True)  # (nk, 5, 1)
        Bv = segment_bound(finite_or_inf(V))[:, 0]
        with np.errstate(invalid="ignore"):
            R = np.where(np.isfinite(Bv), Bv - np.max(V[:, :, 0], axis=1), np.inf)[:, None]
        B = Bv[:, None] * w
        up = np.minimum(finite_or_inf(U.max(axis=1)) + R * w, B)  # per tendon, for the back-off
        down = np.minimum(finite_or_inf(L.max(axis=1)) + R * w, B)
        return up, down, B

    def add(self, ss, x: Recomputed, sb, xb: Recomputed):
        """Reduce one chunk: checked samples (ss, x), quarter points (sb, xb). Returns (t,
        allocated): the checked samples' tensions and where they were allocated (None without
        tendons)."""
        problem = self.problem
        # NaN anywhere (profile, path, dynamics) fails: it is never read as a zero violation
        bad, bad_b = self._bad(len(ss), x), self._bad(len(sb), xb)
        out = None
        if self.tensions is not None:
            box = problem.box
            t, _ = tensions_finite(problem, x.G, x.tau, ~bad, self.tensions, saturation=False, finite=True)
            tb, _ = tensions_finite(problem, xb.G, xb.tau, ~bad_b, self.tensions_b, saturation=False,
                                     finite=True)
            out = (t, ~bad)
            excess = finite_or_inf(box.excess(t))  # NaN: G t = tau unsolvable, or a bad sample
            k, j = np.unravel_index(np.argmax(excess), excess.shape)
            if excess[k, j] > self.best:  # the first of equal maxima, as one argmax over all
                self.best = float(excess[k, j])
                self.worst = (float(ss[k]), problem.model.tendon_names[j])
            self.best_b = max(self.best_b, float(np.max(finite_or_inf(box.excess(tb)))))
            F = by_position(t, tb)  # (nk, 5, m)
            up, down, B = self._tension_bounds(F)
            cand = np.nonzero(np.max(B, axis=1) > 0.5 * np.min(box.tolerance))[0]
            if cand.size:  # where it matters: a sample at a rank drop of G carries no limit value
                fixed = at_rank_drops(F, cand, x.G, xb.G)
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
                    self.resid = nanmax(self.resid, float(np.max(res)))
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
            rows, rows_b = finite_or_inf(rows), finite_or_inf(rows_b)
            if not rows.shape[1]:
                continue
            self.limits[i] = max(self.limits[i], float(np.max(rows)))
            self.limits_b[i] = max(self.limits_b[i], float(np.max(rows_b)))
            Bs = segment_bound(by_position(rows, rows_b))  # (nk, 2n): per segment and row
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
                self.tau_max = nanmax(self.tau_max, tm if np.isfinite(tm) else np.inf)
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
    x: Recomputed
    collect: tuple | None = None


def _per_point(problem: Problem) -> bool:
    """Whether the allocation of a sample depends on that sample alone: least squares
    (Corollary 2), or min-max with a one-dimensional null space (the exact 1-D minimum); the
    simplex of larger null spaces is warm-started along the stream."""
    return problem.allocation == "least_squares" or problem.model.m - problem.model.n == 1


def _streams(problem: Problem, s, a_seg, b, nodes: _Nodes | None, a_end=None):
    """The checked samples and the quarter points, chunk by chunk: ((s, Recomputed), (s, Recomputed)).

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
        qdot_n, qddot_n = kinematics(qs_n, qss_n, np.concatenate([a_seg, a_end[-1:]]), b)
        nodes = _Nodes(qs_n, qss_n, Recomputed(q_n, qdot_n, qddot_n, *dynamics(problem, q_n, qdot_n, qddot_n)))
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
        qdot_w, qddot_w = kinematics(qsw, qssw, aw, bw)
        # the segment ends: node k + 1 with a_end_k (elementwise: node N's values are finish's)
        qdot_e, qddot_e = kinematics(nodes.qs[k0 + 1:k1 + 1], nodes.qss[k0 + 1:k1 + 1], a_end[k0:k1],
                                      b[k0 + 1:k1 + 1])
        q_m, qdot_m, qddot_m = by_seg(qw)[:, 1], by_seg(qdot_w)[:, 1], by_seg(qddot_w)[:, 1]
        if dyn:  # midpoints and ends anew (node N: finish's)
            ne = nk - 1 if last else nk
            tau_new, G_new = dynamics(problem, np.concatenate([q_m, xn.q[k0 + 1:k0 + 1 + ne]]),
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
            x = Recomputed(q, qdot, qddot, weave(xn.tau[k0:k1], tau_new[:nk], tau_e),
                        weave(xn.G[k0:k1], G_new[:nk], G_e))
        else:
            x = Recomputed(q, qdot, qddot, *dynamics(problem, q, qdot, qddot))  # (zeros)
        # the quarter points, in order (segment k: w = 1/4, 3/4)
        quarter = [by_seg(v)[:, ::2].reshape((2 * nk,) + v.shape[1:]) for v in (sw, qw, qdot_w, qddot_w)]
        xb = Recomputed(*quarter[1:], *dynamics(problem, *quarter[1:]))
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
    over whole segments (:func:`segment_bound`): per tendon (least squares; min-max: the allocation's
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
    cert.residuals = _residuals(problem, cert, ex, resid, tau_max, s, _duration(s, b, a_seg, a_end, dt))
    cert.decide()
    rest_ok = all(r.ok for r in cert.residuals if r.name not in ("tension", "limits"))
    # per tendon and limit component, for the back-off of tot.solvers.base (not saved); rest_ok:
    # everything but the bounds passes
    up_seg, down_seg, limits_seg = ex.seg()
    cert.excess_detail = {"tension_hi": ex.up, "tension_lo": ex.down, "limits": dict(ex.limit_rows),
                          "tolerance": box.tolerance, "rest_ok": rest_ok, "s": s,
                          "tension_hi_seg": up_seg, "tension_lo_seg": down_seg, "limits_seg": limits_seg}
    return cert


def _residuals(problem: Problem, cert: Certificate, ex: _Excess, resid: float, tau_max: float, s,
               duration: float) -> list[Residual]:
    """The verdict's checks: tension bound over every segment (per tendon, against its
    TensionBox.tolerance), limit bound (relative to the cap), allocation residual, boundary
    speeds, a finite grid and duration."""
    out = []
    if problem.has_tendons:
        s_at, tendon = ex.ratio_at if ex.ratio_at is not None else (None, None)
        out.append(Residual("tension", "max_seg,j B_j / tol_j, B_j >= max(t_j - hi_j, lo_j - t_j) over the "
                            "segment, tol_j = max(TOL_REL (hi_j - lo_j), floor)", cert.violation_ratio, 1.0,
                            s=s_at, tendon=tendon))
    worst = int(np.argmax(ex.limits_bound)) if ex.any and LIMITS else None
    out.append(Residual("limits", "max_seg,limit bound of the excess rows +-x / cap - 1 (Limit.excess_rows)",
                        cert.limit_violation_bound, TOL_REL, limit=LIMITS[worst].name if worst is not None and cert.limit_violation_bound > 0
                        else None))
    if problem.has_tendons:
        out.append(Residual("allocation", "|G t - tau|_inf (tau = M qddot + V qdot + g)", resid,
                            1e-6 * max(1.0, tau_max)))
    out.append(Residual("boundary", "max(|sdot(0) - sdot_start|, |sdot(1) - sdot_end|)", cert.boundary_error, 1e-6))
    finite = bool(np.all(np.isfinite(s)) and np.isfinite(duration))
    out.append(Residual("finite", "s and T = sum dt finite (0: yes)", 0.0 if finite else float("inf"), 0.0))
    return out


def _duration(s, b, a_seg, a_end, dt=None) -> float:
    """The representation's traversal time (tot.hermite.segment_times, or the given ``dt``):
    inf where sdot = 0 at both ends of a segment, NaN or inf if anything is NaN."""
    if dt is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            dt = segment_times(s, b, a_seg, a_end)
    return float(np.sum(dt))


def _node_tensions(problem: Problem, G, tau, t, allocated):
    """What :func:`tensions_finite` (problem, G, tau) returns, from the tensions ``t`` allocated
    already where ``allocated``: the other nodes where G and tau are finite are allocated here."""
    fin = finite_rows(G, tau)
    todo = fin & ~allocated
    if np.any(todo):
        t[todo] = Tensions(problem)(G[todo], tau[todo])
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
    qdot, qddot = kinematics(qs, qss, a_node, b)
    tau, G = dynamics(problem, q, qdot, qddot)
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
        res.tensions, res.saturation = tensions_finite(problem, G, tau)
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = prof.segment_times()
    nodes = _Nodes(qs, qss, Recomputed(q, qdot, qddot, tau, G), collect)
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
        parts = []
        if c.worst_tendon is not None or c.max_violation > 0 or c.max_violation_bound > 0:
            parts.append(f"tension violation {c.max_violation:.3g} N"
                         + (f" at s = {c.worst_s:.6g}" if c.worst_s is not None else "")
                         + (f", tendon {c.worst_tendon}" if c.worst_tendon is not None else "")
                         + f"; bound over every segment {c.max_violation_bound:.3g} N = "
                         f"{c.violation_ratio:.3g} x the tolerance"
                         + (f" at s = {c.bound_s:.6g}, tendon {c.bound_tendon}" if c.bound_s is not None else ""))
        if c.limit_violation or c.limit_violation_bound:
            parts.append(f"limit excess {c.limit_violation:.3g} (bound {c.limit_violation_bound:.3g}, "
                         f"tolerance {c.tolerance:g})")
        if c.boundary_error or not parts:
            parts.append(f"boundary error {c.boundary_error:.3g}")
        res.message = "certificate failed: " + "; ".join(parts)
        res.extra["certificate_failed"] = True
    return res
