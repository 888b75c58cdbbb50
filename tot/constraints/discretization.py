"""The grid scheme shared by the grid solvers and the certificate (notes/algorithms.md):

constant a_k on segment k = [s_k, s_k+1], so b = sdot^2 is linear in s there, and every row is
enforced at the start, midpoint and end of every segment (positions w = 0, 1/2, 1), each with the
segment's a:

    A a_k + B b(w) + C <= 0,    b(w) = (1 - w) b_k + w b_k+1 = b_k + 2 w ds_k a_k.

:func:`three_point` gives a row's coefficients of (a_k, b_k, b_k+1) in that one form; each solver
eliminates what it does not carry (reachability: b_k+1 = b_k + 2 ds a_k; the integrator's grid
projection: a_k = (b_k+1 - b_k) / (2 ds)).
"""
from __future__ import annotations

import numpy as np

POSITIONS = (0.0, 0.5, 1.0)  # where a segment's rows are enforced (and certified)


def segment_points(s: np.ndarray):
    """Start, midpoint and end of every segment: the 2N+1 distinct points (nodes and midpoints)
    and, for the 3N evaluation points (segment k: 3k, 3k+1, 3k+2), their index into them, the
    segment and the position w = 0, 1/2, 1 within it."""
    N = len(s) - 1
    fine = np.empty(2 * N + 1)
    fine[0::2], fine[1::2] = s, 0.5 * (s[:-1] + s[1:])
    seg = np.repeat(np.arange(N), 3)
    w = np.tile(POSITIONS, N)
    return fine, (2 * seg + 2 * w).astype(int), seg, w


def three_point(A: np.ndarray, B: np.ndarray, w: np.ndarray):
    """Coefficients of (a_k, b_k, b_k+1) of rows A a + B b(w) (A, B: (E, R); w: (E,))."""
    w = np.asarray(w, dtype=float)[:, None]
    return A, B * (1.0 - w), B * w


def segment_times(s: np.ndarray, b: np.ndarray) -> np.ndarray:
    """dt_k = 2 ds_k / (sqrt b_k + sqrt b_k+1): exact for constant a on each segment (inf where
    the profile rests at both ends of a segment)."""
    v = np.sqrt(np.maximum(np.asarray(b, dtype=float), 0.0))
    with np.errstate(divide="ignore"):
        return 2 * np.diff(s) / (v[:-1] + v[1:])


def duration(s: np.ndarray, b: np.ndarray) -> float:
    """Traversal time: the sum of :func:`segment_times`."""
    return float(np.sum(segment_times(s, b)))


def times(s: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Time at every node s_k (the cumulative sum of :func:`segment_times`)."""
    return np.concatenate([[0.0], np.cumsum(segment_times(s, b))])
