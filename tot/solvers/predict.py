"""The certificate's between-node excess predicted from the stage rows, for scheme "linear".

The grid solvers enforce a row f = A a + B b + C <= 0 at w = 0, 1/2, 1 of every segment (the
points of tot.constraints.discretization); the certificate bounds f over the whole segment
(tot.certify._bound, from f at w = 0, 1/4, 1/2, 3/4, 1). On segment k of a solved profile a is
linear and b quadratic in w, so f at the quarter points is, to O(ds^3 f'''), the quadratic
through its three enforced values: f(1/4) = (3 f_0 + 6 f_1/2 - f_1) / 8, f(3/4) = (-f_0 +
6 f_1/2 + 3 f_1) / 8. Active at two of the points and below at the third, that quadratic bulges
above 0 between them (by |f_1| / 8 at w = 1/4 when f_0 = f_1/2 = 0): the excess the certificate
finds. :func:`tightened` re-solves with every such row moved in by PREDICT_GAIN x its predicted
bound (tapered over PREDICT_TAPER segments each side) until no row's predicted bound is positive,
before any certificate is computed: the local back-off of tot.solvers.base applied to the stage
rows, with the rows' own evaluation instead of a certificate per round. The certificate of the
result (against the original problem) still decides; the back-off of tot.solvers.base follows
where it fails.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..allocation.box import TOL_REL
from ..constraints import Canonical
from ..constraints.limits import LIMITS
from ..problem import Problem
from ..segment_kernels import bound_one

PREDICT_ROUNDS = 6  # re-solves at most
PREDICT_GAIN = 1.25  # a row moves in by this x its predicted bound
PREDICT_TAPER = 5  # segments over which a segment's back-off falls linearly to 0 each side
PREDICT_MAX = 0.05  # of a row's scale (cap, box width; b_max): beyond, left to tot.solvers.base
SAFETY = 2.0  # as tot.certify.SAFETY


@njit(cache=True)
def _taper(x: np.ndarray) -> np.ndarray:
    """x (N, r) >= 0 per segment: the max over segments j of x_j (1 - |k - j| / (TAPER + 1))."""
    out = x.copy()
    N, r = x.shape
    for d in range(1, PREDICT_TAPER + 1):
        w = 1.0 - d / (PREDICT_TAPER + 1)
        for k in range(N - 1, d - 1, -1):  # out[d:] = max(out[d:], w x[:-d]) ...
            for i in range(r):
                out[k, i] = max(out[k, i], w * x[k - d, i])
        for k in range(N - d):  # ... then out[:-d] = max(out[:-d], w x[d:])
            for i in range(r):
                out[k, i] = max(out[k, i], w * x[k + d, i])
    return out


def _at_points(x: np.ndarray) -> np.ndarray:
    """Per segment (N, ...) to the 2N+1 points: a node takes the larger of its two segments."""
    N = len(x)
    out = np.zeros((2 * N + 1,) + x.shape[1:])
    out[1::2] = x
    out[0:-1:2] = x
    out[2::2] = np.maximum(out[2::2], x)
    return out


def row_tolerance(problem: Problem, can: Canonical) -> np.ndarray:
    """The certificate's tolerance (R,) in each row's units: a tendon's bound row (least squares,
    t_j - hi_j in N) TensionBox.tolerance; a limit's row TOL_REL x its cap; others (zonotope
    facets, rank-drop rows) inf: not predicted (the certificate and tot.solvers.base decide)."""
    caps = {lim.name: lim.cap(problem) for lim in LIMITS if hasattr(lim, "cap") and lim.cap(problem) is not None}
    tol = np.full(len(can.labels), np.inf)
    for r, label in enumerate(can.labels):
        word = label.split()
        if word[0] == "tendon" and len(word) == 3:
            tol[r] = problem.box.tolerance[int(word[1])]
        elif word[0] in caps and len(word) == 2 and word[1][:-1].isdigit():
            tol[r] = TOL_REL * caps[word[0]][int(word[1][:-1])]
    return tol


@njit(cache=True)
def predicted(A, B, C, b_max, s, b, ap, am, safety, E):
    """The certificate's bound of every row over every segment, into E (N, R + 1; the last:
    b <= b_max, -inf where unlimited), predicted from the rows at the 2N+1 points (A, B, C,
    b_max) and the profile (b at the nodes s, a from a+ to a- on each segment): the quadratic
    through the three enforced values of a row gives its values at the quarter points (module
    docstring)."""
    N, R = s.shape[0] - 1, A.shape[1]
    f5 = np.empty(5)
    fa = np.empty(3)
    fb = np.empty(3)
    for k in range(N):
        ds = s[k + 1] - s[k]
        fa[0], fa[1], fa[2] = ap[k], 0.5 * (ap[k] + am[k]), am[k]
        fb[0], fb[1], fb[2] = b[k], b[k] + 0.25 * ds * (3.0 * ap[k] + am[k]), b[k + 1]
        for i in range(R + 1):
            fin = True
            for p in range(3):
                e = 2 * k + p
                if i < R:
                    v = A[e, i] * fa[p] + B[e, i] * fb[p] + C[e, i]
                else:
                    v = fb[p] - b_max[e]
                f5[2 * p] = v
                fin = fin and np.isfinite(v)
            if not fin:
                E[k, i] = -np.inf if i == R else np.nan
                continue
            f5[1] = (3.0 * f5[0] + 6.0 * f5[2] - f5[4]) / 8.0
            f5[3] = (-f5[0] + 6.0 * f5[2] + 3.0 * f5[4]) / 8.0
            E[k, i] = bound_one(f5, safety)


def tightened(problem: Problem, can: Canonical, s: np.ndarray, solve, workspace: dict):
    """Solve (``solve(can) -> Profile``), then re-solve with the rows whose predicted bound
    exceeds half their tolerance (:func:`row_tolerance`; b <= b_max: 2 TOL_REL b_max, qdot's)
    moved in (module docstring), at most PREDICT_ROUNDS times, and while the back-off stays
    within PREDICT_MAX of a row's scale (``workspace``: where its arrays are kept). Returns the last profile, its rows, and what was done
    (for Result.extra: predicted_rounds, predicted_segments[_rel], predicted_segments_b_max,
    predicted_rel: the largest move of a row / its scale, predicted_tension_N: of a tendon's
    bound, duration_before_prediction: the discrete optimum)."""
    prof = solve(can)
    first = prof.duration
    tol = row_tolerance(problem, can)
    with np.errstate(invalid="ignore"):
        tol_b = np.where(np.isfinite(can.b_max), 2.0 * TOL_REL * np.abs(can.b_max), np.inf)[0:-1:2]
    byC, byb = 0.0, 0.0  # the back-off so far at the points ((2N+1, R), (2N+1,) once moved)
    E = workspace.get(("predicted", can.C.shape))
    if E is None:
        E = workspace[("predicted", can.C.shape)] = np.empty((len(s) - 1, can.C.shape[1] + 1))
    cur, rounds = can, 0
    for rounds in range(PREDICT_ROUNDS + 1):
        predicted(can.A, can.B, can.C, can.b_max, s, prof.b, prof.a, prof.a_end, SAFETY, E)
        over = np.isfinite(E[:, :-1]) & (E[:, :-1] > 0.5 * tol)
        overb = E[:, -1] > 0.5 * tol_b
        if rounds == PREDICT_ROUNDS or not (np.any(over) or np.any(overb)):
            break
        newC = byC + _at_points(_taper(np.where(over, PREDICT_GAIN * E[:, :-1], 0.0)))
        newb = byb + _at_points(_taper(np.where(overb, PREDICT_GAIN * E[:, -1], 0.0)[:, None]))[:, 0]
        with np.errstate(invalid="ignore"):
            if np.any(newb > PREDICT_MAX * np.abs(can.b_max)) or np.any(newC > PREDICT_MAX * tol / TOL_REL):
                break
        byC, byb = newC, newb
        with np.errstate(invalid="ignore"):
            cur = Canonical(can.s, can.A, can.B, can.C + byC,
                            np.where(np.isfinite(can.b_max), can.b_max - byb, can.b_max), can.labels)
        prof = solve(cur)
    if not rounds:  # nothing moved
        return prof, cur, {"predicted_rounds": 0, "predicted_tension_N": 0.0, "predicted_segments": 0,
                           "predicted_segments_rel": 0.0, "predicted_segments_b_max": 0, "predicted_rel": 0.0,
                           "duration_before_prediction": float(first)}
    seg_C = np.any((byC[0:-1:2] > 0) | (byC[1::2] > 0) | (byC[2::2] > 0), axis=1)
    seg_b = (byb[0:-1:2] > 0) | (byb[1::2] > 0) | (byb[2::2] > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = [float(np.max(np.where(byC > 0, byC * TOL_REL / tol, 0.0), initial=0.0)),
               float(np.max(np.where(byb > 0, byb / np.abs(can.b_max), 0.0), initial=0.0))]
    tendon = np.array([lab.startswith("tendon ") for lab in can.labels], dtype=bool)
    info = {"predicted_rounds": rounds, "predicted_tension_N": float(np.max(byC[:, tendon], initial=0.0)), "predicted_segments": int(np.sum(seg_C | seg_b)),
            "predicted_segments_rel": float(np.mean(seg_C | seg_b)), "predicted_segments_b_max": int(np.sum(seg_b)),
            "predicted_rel": max(rel), "duration_before_prediction": float(first)}
    return prof, cur, info
