"""An upper bound of a one-sided excess over whole segments from its values at five equally
spaced positions of every segment (W5) plus a second-difference remainder: the certificate's
verdict (tot.certify) between its samples."""
from __future__ import annotations

import numpy as np

from .rank import RANK_TOL  # sigma_min(G) <= RANK_TOL x the segment's largest sigma_1: a rank drop

W5 = (0.0, 0.25, 0.5, 0.75, 1.0)  # equally spaced: the positions segment_bound reads


def nanmax(x: float, y: float) -> float:
    """max that propagates NaN (as np.max over the union of two sets of samples)."""
    return x if np.isnan(x) else (y if np.isnan(y) else max(x, y))


SAFETY = 2.0  # factor on the second-difference remainder of segment_bound


def segment_bound(F: np.ndarray) -> np.ndarray:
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
    elsewhere that cheap bound (<= 0: inside) stands in. Returns (nk, r); NaN gives inf.
    Compiled (tot.segment_kernels.bound5, the same arithmetic) where the five values are finite."""
    from .segment_kernels import bound5

    out = bound5(np.ascontiguousarray(F, dtype=float), SAFETY)
    k = np.unique(np.nonzero(np.isnan(out))[0])
    if k.size:  # a value not finite (each (segment, row) is bounded on its own)
        out[k] = _bound_numpy(F[k])
    return out


def _bound_numpy(F: np.ndarray) -> np.ndarray:
    """:func:`segment_bound` in numpy, for every segment (not finite values included)."""
    with np.errstate(invalid="ignore"):
        D = F[:, :-2] - 2.0 * F[:, 1:-1] + F[:, 2:]  # (nk, 3, r): centers 1, 2, 3
        out = np.max(F, axis=1) + (SAFETY / 8.0) * np.max(np.abs(D), axis=1)
    k, j = np.nonzero(~(out <= 0.0))  # (NaN included)
    if k.size:
        out[k, j] = _bound_exact(F[k, :, j], D[k, :, j])
    return out


def _bound_exact(X: np.ndarray, D: np.ndarray) -> np.ndarray:
    """:func:`segment_bound` on rows X (K, 5) with their second differences D (K, 3)."""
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


# the value at position p of W5 from the other four (cubic through positions 1, 2, 3 for the
# ends: the quadratic through them, extrapolated)
_FROM_OTHERS = np.array([[0, 3, -3, 1, 0], [0.25, 0, 1.5, -1, 0.25], [-1 / 6, 2 / 3, 0, 2 / 3, -1 / 6],
                         [0.25, -1, 1.5, 0, 0.25], [0, 1, -3, 3, 0]])


def at_rank_drops(F: np.ndarray, cand: np.ndarray, G3: np.ndarray, G2: np.ndarray):
    """F (nk, 5, m) with the tensions of segments ``cand`` at a sample where G drops rank
    replaced by their limit from the segment's other samples (at G = 0 every t is admissible
    and the allocation picks one: it is checked there, but it is no value of the continuous
    t(s) the bound needs; a path coasting through G = 0 has t -> a finite limit). One such
    sample per segment at most; None where none is found. G3, G2: G at the checked samples and
    the quarter points (as in :func:`by_position`)."""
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


def by_position(x3: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """(nk, 5, ...) in the order of W5 from the checked samples x3 (3 per segment: start,
    midpoint, end) and the quarter points x2 (2 per segment)."""
    nk = len(x3) // 3
    a3, a2 = x3.reshape((nk, 3) + x3.shape[1:]), x2.reshape((nk, 2) + x2.shape[1:])
    out = np.empty((nk, 5) + x3.shape[1:])
    out[:, 0::2], out[:, 1::2] = a3, a2
    return out


def finite_or_inf(x: np.ndarray) -> np.ndarray:
    return np.where(np.isnan(x), np.inf, x)

