"""tot.segment_bound.segment_bound compiled: the same arithmetic in the same order, for the
(segment, row) pairs whose five samples are all finite (bound5), and for one row (bound_one:
the back-off prediction, tot.solvers.predict)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def bound_one(f, safety):
    """tot.segment_bound.segment_bound of one row over one segment from its five finite values f (5,)."""
    fmax = f[0]
    for p in range(1, 5):
        fmax = max(fmax, f[p])
    d0 = f[0] - 2.0 * f[1] + f[2]
    d1 = f[1] - 2.0 * f[2] + f[3]
    d2 = f[2] - 2.0 * f[3] + f[4]
    cheap = fmax + (safety / 8.0) * max(max(abs(d0), abs(d1)), abs(d2))
    if cheap <= 0.0:
        return cheap
    best = -np.inf
    for i in range(4):  # interval i: the stencils centred at i and i + 1, clipped to 1 .. 3
        dp = d0 if i < 2 else d1
        dq = d1 if i < 2 else d2
        f0, f1 = f[i], f[i + 1]
        d = f1 - f0
        c = 0.5 * safety * max(-min(dp, dq), 0.0)
        if c > 0:
            u = min(max(0.5 + d / (2.0 * c), 0.0), 1.0)
        else:
            u = 1.0 if d > 0 else 0.0
        g = f0 + d * u + c * u * (1.0 - u)
        best = max(best, max(g, max(f0, f1)))
    return best


@njit(cache=True)
def bound5(F, safety):
    """F (nk, 5, r): the bound (nk, r) of tot.segment_bound.segment_bound for every (segment, row) whose five
    values are finite, NaN where one is not (the caller evaluates those)."""
    nk, _, r = F.shape
    out = np.empty((nk, r))
    f = np.empty(5)
    for k in range(nk):
        for j in range(r):
            fin = True
            for p in range(5):
                f[p] = F[k, p, j]
                if not np.isfinite(f[p]):
                    fin = False
            out[k, j] = bound_one(f, safety) if fin else np.nan
    return out
