"""The phase-plane profile between nodes: b = sdot^2 on segment k = [s_k, s_k+1] from the node
values b_k, b_k+1 and the path accelerations a_k at its start and a_end_k at its end.

    a_k == a_end_k:  constant a on the segment and b linear in s (the chord), today's grid scheme
                     (whatever a is: a solver's a may differ from the chord by rounding, toppra's
                     by ~1e-6; the samples and the certificate use that a and the linear b);
    otherwise:       the cubic Hermite through (b_k, b' = 2 a_k) and (b_k+1, b' = 2 a_end_k), and
                     a = b'(s) / 2 of that cubic (a linear in s when b_k+1 - b_k = ds (a_k + a_end_k)).

In u = (s - s_k) / ds in [0, 1], with slopes m0 = 2 a_k ds, m1 = 2 a_end_k ds:

    b(u) = h00 b_k + h10 m0 + h01 b_k+1 + h11 m1,  a(u) = b'(u) / (2 ds).

Time on a segment: ds * int du / sqrt(b(u)): closed form 2 ds / (sqrt b_k + sqrt b_k+1) for the
linear segments; closed form (log / atan) where the cubic is a quadratic (a linear in s, the
grid solvers' scheme "linear"); adaptive 16-point Gauss-Legendre otherwise, every interval substituted
u = u_0 + L v^2 toward its end with the smaller b (smooth for any positive b, and removes the
1/sqrt singularity where b = 0 at a segment end), intervals bisected until two levels agree to
RTOL.
"""
from __future__ import annotations

import numpy as np

from numba import njit

GL_X, GL_W = np.polynomial.legendre.leggauss(16)
GL_V, GL_WV = 0.5 * (GL_X + 1), 0.5 * GL_W  # on [0, 1]
RTOL = 1e-13  # two bisection levels agree to this (relative): accept the finer (far better)
MAX_DEPTH = 60


def hermite_b(b0, b1, m0, m1, u):
    """b at u (broadcast) of the cubic Hermite with end values b0, b1 and u-slopes m0, m1."""
    u2 = u * u
    u3 = u2 * u
    return ((2 * u3 - 3 * u2 + 1) * b0 + (u3 - 2 * u2 + u) * m0
            + (3 * u2 - 2 * u3) * b1 + (u3 - u2) * m1)


def hermite_db(b0, b1, m0, m1, u):
    """db/du of :func:`hermite_b`."""
    u2 = u * u
    return 6 * (u - u2) * (b1 - b0) + (3 * u2 - 4 * u + 1) * m0 + (3 * u2 - 2 * u) * m1


def curved(a, a_end) -> np.ndarray:
    """The segments that are Hermite cubics (a_k != a_end_k); the others are linear in b."""
    return np.asarray(a) != np.asarray(a_end)


def at(s, b, a, a_end, w):
    """(s, a, b) at positions w (1-D, in [0, 1]) of every segment: arrays (K-1, len w) raveled
    segment by segment (segment k's points first). :func:`state` at every (segment, w)."""
    w = np.atleast_1d(np.asarray(w, dtype=float))
    N = len(s) - 1
    return state(s, b, a, a_end, np.repeat(np.arange(N), len(w)), np.tile(w, N))


def state(s, b, a, a_end, k, u):
    """(s, a, b) of the representation at positions u in [0, 1] of segments k (arrays of one
    shape): the one evaluation of a profile between its nodes, for the certificate (:func:`at`)
    and the trajectory (tot.trajectory). Linear b and the segment's a where a_end == a, else the
    Hermite cubic and a = b' / 2; at u = 0 and 1 exactly the node values (b_k, a_k; b_k+1, a_end_k)."""
    s, b, a, a_end = (np.asarray(x, dtype=float) for x in (s, b, a, a_end))
    k, u = np.asarray(k, dtype=np.intp), np.asarray(u, dtype=float)
    s0, h = s[k], s[k + 1] - s[k]
    b0, b1, ak, ae = b[k], b[k + 1], a[k], a_end[k]
    ss = s0 + u * h
    bb = b0 + u * (b1 - b0)  # linear: the chord
    aa = ak.copy()
    cv = ak != ae
    if np.any(cv):
        h_, u_ = h[cv], u[cv]
        P = (b0[cv], b1[cv], 2 * ak[cv] * h_, 2 * ae[cv] * h_)
        bc, ac = hermite_b(*P, u_), hermite_db(*P, u_) / (2 * h_)
        bb[cv] = np.where(u_ == 0, P[0], np.where(u_ == 1, P[1], bc))
        aa[cv] = np.where(u_ == 0, ak[cv], np.where(u_ == 1, ae[cv], ac))
    return ss, aa, bb


def integral(b0, b1, m0, m1, u0, u1) -> np.ndarray:
    """int_u0^u1 du / sqrt(b(u)) for arrays of Hermite segments (b0, b1, m0, m1) and bounds
    0 <= u0 <= u1 <= 1: adaptive Gauss-Legendre with the substitution toward the smaller end.
    inf where b is not positive inside an interval (the profile rests or goes negative there)."""
    b0, b1, m0, m1, u0, u1 = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (b0, b1, m0, m1, u0, u1)))
    b0, b1, m0, m1, u0, u1 = (x.ravel() for x in (b0, b1, m0, m1, u0, u1))
    n = len(b0)
    out = np.zeros(n)
    idx = np.arange(n)
    lo, hi = u0.copy(), u1.copy()
    keep = hi > lo
    idx, lo, hi = idx[keep], lo[keep], hi[keep]
    coarse = _gl(b0[idx], b1[idx], m0[idx], m1[idx], lo, hi)
    whole = np.abs(coarse)  # each item's first estimate: the scale of the absolute tolerance
    owner = np.arange(len(idx))
    for _ in range(MAX_DEPTH):
        if not idx.size:
            break
        mid = 0.5 * (lo + hi)
        P = (b0[idx], b1[idx], m0[idx], m1[idx])
        left, right = _gl(*P, lo, mid), _gl(*P, mid, hi)
        fine = left + right
        with np.errstate(invalid="ignore"):
            diff = np.abs(fine - coarse)
            done = ((diff <= RTOL * np.abs(fine)) | (diff <= 1e-2 * RTOL * whole[owner])
                    | ~np.isfinite(fine) | (mid <= lo) | (mid >= hi))
        if idx.size > 64 * n + 1024:  # a runaway (rounding-level disagreement): take the finer
            done[:] = True
        np.add.at(out, idx[done], np.where(np.isfinite(fine[done]), fine[done], np.inf))
        go = ~done
        idx, owner = np.concatenate([idx[go], idx[go]]), np.concatenate([owner[go], owner[go]])
        lo, hi = np.concatenate([lo[go], mid[go]]), np.concatenate([mid[go], hi[go]])
        coarse = np.concatenate([left[go], right[go]])
    if idx.size:  # out of depth: the finest estimate
        np.add.at(out, idx, coarse)
    return out


def _gl(b0, b1, m0, m1, lo, hi) -> np.ndarray:
    """16-point Gauss-Legendre of 1/sqrt(b) on [lo, hi], in v with u = end + sign L v^2 from the
    end with the smaller b (both zero: the plain rule, which the bisection then splits). From
    the upper end the cubic is evaluated mirrored, in r = 1 - u = (1 - hi) + L v^2 (exact
    near u = 1, where u itself cannot resolve r)."""
    L = hi - lo
    from_lo = hermite_b(b0, b1, m0, m1, lo) <= hermite_b(b0, b1, m0, m1, hi)
    v = GL_V[None, :]
    x = np.where(from_lo, lo, 1.0 - hi)[:, None] + L[:, None] * v * v  # u from lo, r = 1 - u from hi
    c = from_lo[:, None]
    bb = hermite_b(np.where(c, b0[:, None], b1[:, None]), np.where(c, b1[:, None], b0[:, None]),
                   np.where(c, m0[:, None], -m1[:, None]), np.where(c, m1[:, None], -m0[:, None]), x)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(bb > 0, 2 * L[:, None] * v / np.sqrt(np.where(bb > 0, bb, 1.0)), np.inf)
    return np.sum(GL_WV[None, :] * f, axis=1)


QUADRATIC_TOL = 1e-13  # a segment counts as quadratic where |cubic coefficient| <= this x its scale


def quadratic_integral(b0, b1, m0, m1) -> tuple[np.ndarray, np.ndarray]:
    """int_0^1 du / sqrt(b(u)) in closed form for segments whose Hermite cubic is a quadratic,
    b = b0 + m0 u + c2 u^2 with c2 = (m1 - m0) / 2 (a linear in s; b1 = b0 + (m0 + m1) / 2 up to
    rounding), and the mask of the segments where it applies (|cubic coefficient| <= QUADRATIC_TOL
    x scale, b0, b1 >= 0, b > 0 inside).

    A segment on which b decreases throughout is mirrored (u -> 1 - u: b0 <-> b1, m0, m1 ->
    -m1, -m0; the integral is the same), so m0 >= 0 unless b has its minimum inside. With
    r = sqrt(b), q = sqrt(|c2|), Delta = m0^2 - 4 c2 b0 (= b'^2 - 4 c2 b everywhere) and
    r1 - r0 = (m0 + m1) / (2 (r0 + r1)):
      c2 > 0:  I = ln((2 q r1 + m1) / D0) / q = log1p(2 q (r1 - r0 + q) / D0) / q, with
               D0 = 2 q r0 + m0, or -Delta / (2 q r0 - m0) where m0 < 0 (minimum inside);
      c2 < 0:  I = (asin(m0 / sqrt Delta) - asin(m1 / sqrt Delta)) / q
             = atan2(2 q (m0 r1 - m1 r0), 4 q^2 r0 r1 + m0 m1) / q, with m0 r1 - m1 r0 formed
               as m0 (r1 - r0) + (m0 - m1) r0 where m1 >= 0 (b increasing);
      c2 = 0:  I = 2 / (r0 + r1).
    Every sum has terms of one sign; all forms tend to 2 / (r0 + r1) as c2 -> 0. The integral is
    NaN where the mask is False. Compiled (:func:`_quadratic`)."""
    b0, b1, m0, m1 = (np.ascontiguousarray(x, dtype=float).ravel() for x in
                      np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (b0, b1, m0, m1))))
    out, ok = np.empty(b0.shape), np.empty(b0.shape, dtype=np.bool_)
    _quadratic(b0, b1, m0, m1, out, ok)  # NaN where not ok
    return out, ok


@njit(cache=True)
def _quadratic(b0, b1, m0, m1, out, ok):
    """:func:`quadratic_integral` segment by segment (no division by zero is formed)."""
    for k in range(b0.shape[0]):
        B0, B1, M0, M1 = b0[k], b1[k], m0[k], m1[k]
        out[k], ok[k] = np.nan, False
        c3 = M0 + M1 + 2.0 * (B0 - B1)
        scale = abs(B0) + abs(B1) + abs(M0) + abs(M1)
        if M0 < 0 and M1 <= 0:  # decreasing throughout: mirror
            B0, B1, M0, M1 = B1, B0, -M1, -M0
        if not (abs(c3) <= QUADRATIC_TOL * scale and B0 >= 0 and B1 >= 0):
            continue
        c2 = 0.5 * (M1 - M0)
        r0, r1 = np.sqrt(B0), np.sqrt(B1)
        rsum = r0 + r1
        if not rsum > 0:
            continue
        dr = 0.5 * (M0 + M1) / rsum  # r1 - r0
        q = np.sqrt(abs(c2))
        if c2 > 0:
            delta = M0 * M0 - 4.0 * c2 * B0
            if M0 < 0 and delta >= 0:  # a convex b with its minimum inside reaches 0
                continue
            d0 = 2 * q * r0 + M0 if M0 >= 0 else -delta / (2 * q * r0 - M0)
            if not d0 > 0:
                continue
            v = np.log1p(2 * q * (dr + q) / d0) / q
        elif c2 < 0:
            cross = M0 * dr + (M0 - M1) * r0 if M1 >= 0 else M0 * r1 - M1 * r0
            v = np.arctan2(2 * q * cross, 4 * q * q * r0 * r1 + M0 * M1) / q
        else:
            v = 2.0 / rsum
        if np.isfinite(v) and v > 0:
            out[k], ok[k] = v, True


def segment_times(s, b, a, a_end) -> np.ndarray:
    """dt_k on every segment: the closed form where a_k == a_end_k (linear b; the same array as
    tot.constraints.discretization.segment_times), the closed form of :func:`quadratic_integral`
    where the Hermite cubic is a quadratic (scheme "linear"), the quadrature on the other cubic
    segments."""
    s, b, a, a_end = (np.asarray(x, dtype=float) for x in (s, b, a, a_end))
    v = np.sqrt(np.maximum(b, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        dt = 2 * np.diff(s) / (v[:-1] + v[1:])
    cv = curved(a, a_end)
    if np.any(cv):
        h = np.diff(s)[cv]
        b0, b1 = np.maximum(b[:-1][cv], 0.0), np.maximum(b[1:][cv], 0.0)
        m0, m1 = 2 * a[cv] * h, 2 * a_end[cv] * h
        I, quad = quadratic_integral(b0, b1, m0, m1)
        if not np.all(quad):
            other = ~quad
            I[other] = integral(b0[other], b1[other], m0[other], m1[other], 0.0, 1.0)
        dt[cv] = h * I
    return dt


def invert(b0, b1, m0, m1, h, tau, T) -> np.ndarray:
    """u in [0, 1] with h int_0^u du / sqrt(b) = tau on Hermite segments of total time T
    (arrays): safeguarded Newton on the exact time (bisection where a step leaves the bracket).
    tau <= 0 gives 0, tau >= T gives 1 exactly."""
    b0, b1, m0, m1, h, tau, T = (np.asarray(x, dtype=float).ravel() for x in
                                  np.broadcast_arrays(b0, b1, m0, m1, h, tau, T))
    lo, hi = np.zeros_like(tau), np.ones_like(tau)
    u = np.clip(tau / np.where(T > 0, T, 1.0), 0.0, 1.0)
    act = (tau > 0) & (tau < T)
    for _ in range(100):
        k = np.flatnonzero(act)
        if not k.size:
            break
        P = (b0[k], b1[k], m0[k], m1[k])
        tk = h[k] * integral(*P, 0.0, u[k])
        r = tk - tau[k]
        lo[k] = np.where(r <= 0, u[k], lo[k])
        hi[k] = np.where(r > 0, u[k], hi[k])
        bu = np.maximum(hermite_b(*P, u[k]), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = r * np.sqrt(bu) / h[k]
        new = u[k] - step
        bad = ~np.isfinite(new) | (new <= lo[k]) | (new >= hi[k])
        new = np.where(bad, 0.5 * (lo[k] + hi[k]), new)
        hit = np.abs(r) <= 1e-15 * T[k]  # u solves it: keep u
        conv = hit | (np.abs(new - u[k]) <= 4e-16 * np.maximum(new, 1e-300)) | (hi[k] - lo[k] <= 1e-16)
        u[k] = np.where(hit, u[k], new)
        act[k[conv]] = False
    return np.where(tau <= 0, 0.0, np.where(tau >= T, 1.0, u))
