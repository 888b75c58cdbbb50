"""The grid schemes shared by the grid solvers and the certificate (notes/algorithms.md).

Every row is enforced at the start, midpoint and end of every segment k = [s_k, s_k+1]
(positions w = 0, 1/2, 1, s = s_k + w ds_k), with the a and b the scheme gives there.

scheme "constant" (first order): constant a_k on the segment, so b = sdot^2 is linear in s:

    A a_k + B b(w) + C <= 0,    b(w) = (1 - w) b_k + w b_k+1 = b_k + 2 w ds_k a_k.

:func:`three_point` gives a row's coefficients of (a_k, b_k, b_k+1) in that one form; each solver
eliminates what it does not carry (reachability: b_k+1 = b_k + 2 ds a_k; the integrator's grid
projection: a_k = (b_k+1 - b_k) / (2 ds)).

scheme "linear" (second order, the default): a linear in s on the segment, from a+_k at its start
to a-_k at its end (discontinuous across nodes), so b is quadratic, b' = 2 a, and
b_k+1 = b_k + ds (a+_k + a-_k). In the variables (b_k, b_k+1, a+_k) (a- eliminated):

    a(w) = (1 - 2 w) a+ + w (b_k+1 - b_k) / ds
    b(w) = (1 - w^2) b_k + w^2 b_k+1 + 2 ds w (1 - w) a+

(w = 0: (a+, b_k); w = 1/2: ((b_k+1 - b_k) / (2 ds), (3 b_k + b_k+1) / 4 + ds a+ / 2);
w = 1: (a- = (b_k+1 - b_k) / ds - a+, b_k+1)); with a+ = the chord (b_k+1 - b_k) / (2 ds) it is the
constant scheme. :func:`linear_point` gives those coefficients. The state shared between segments
is still b_k alone (a+ and a- belong to one segment).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

POSITIONS = (0.0, 0.5, 1.0)  # where a segment's rows are enforced (and certified)
SCHEMES = ("linear", "constant")  # the grid solvers' option scheme=; the first is the default
ORDER = {"linear": 2, "constant": 1}  # T(N) - T* ~ c / N^order


def grid_nodes(problem, N: int) -> np.ndarray:
    """The grid solvers' nodes: N uniform segments, with every rank drop of G on the path
    (tot.rank.rank_drops, located to ~1e-15 between table points) made a node: the
    nearest interior node moved there (N segments still). The rows hold only at nodes and
    midpoints; a rank drop inside a segment would let a profile pass it with a != a*(b), which
    only enormous tensions produce between the nodes (the certificate fails it). At a node the
    rows there force the limit a = a*(b) (coasting through, a = 0, where the path needs no force)."""
    s = np.linspace(0.0, 1.0, int(N) + 1)
    from ..rank import rank_drops

    for x in rank_drops(problem) if getattr(problem, "has_tendons", False) and N >= 2 else ():
        k = int(np.argmin(np.abs(s - x)))
        if s[k] == x or not 0.0 < x < 1.0:
            continue
        k = min(max(k, 1), len(s) - 2)  # the ends stay
        if s[k - 1] < x < s[k + 1]:
            s[k] = x
        else:  # (a second drop took the node nearest to this one)
            s = np.sort(np.append(s, x))
    return s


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


def linear_point(w, ds):
    """Scheme "linear": coefficients of a(w) and b(w) in (b_k, b_k+1, a+_k), each a tuple of
    three arrays broadcast over w and ds (position w in [0, 1] of a segment of length ds)."""
    w, ds = np.asarray(w, dtype=float), np.asarray(ds, dtype=float)
    ca = (-w / ds, w / ds, 1.0 - 2.0 * w)
    cb = (1.0 - w * w, w * w, 2.0 * ds * w * (1.0 - w))
    return ca, cb


def check_scheme(scheme: str) -> str:
    from ..errors import TotError

    if scheme not in SCHEMES:
        raise TotError(f"unknown grid scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    return scheme


def error_estimate(T_fine: float, T_coarse: float, n_coarse: int, n_fine: int, order: int) -> float:
    """The fine duration's excess over the continuous optimum from T(N) = T* + c / N^order through
    N_coarse and N_fine (Richardson)."""
    return (T_coarse - T_fine) / ((n_fine / n_coarse) ** order - 1.0)


@lru_cache(maxsize=None)
def time_nodes(n: int = 8):
    """Quadrature of  int_0^1 dw / sqrt(b(w))  on a segment: (w, W) for each of three cases, the
    integral being sum_j W_j / sqrt(b(w_j)): b > 0 at both ends (Gauss-Legendre, n points), b = 0
    at the start (w = u^2: the 1 / sqrt(w) becomes smooth) and b = 0 at the end (w = 1 - u^2).
    For the quadratic b of scheme "linear" the error is below 1e-12 relative unless b nearly
    vanishes inside the segment."""
    u, W = np.polynomial.legendre.leggauss(n)
    u, W = 0.5 * (u + 1.0), 0.5 * W  # on [0, 1]
    return {"inner": (u, W), "rest_start": (u * u, 2 * u * W), "rest_end": (1.0 - u * u, 2 * u * W)}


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
