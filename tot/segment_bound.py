"""The certificate's bound of an excess over whole segments (tot.certify._bound), compiled: the
same arithmetic in the same order, for the segments whose five samples are all finite."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def bound5(F, safety):
    """F (nk, 5, r): the bound (nk, r) of tot.certify._bound for every (segment, row) whose five
    values are finite, NaN where one is not (the caller evaluates those)."""
    nk, _, r = F.shape
    out = np.empty((nk, r))
    D = np.empty(3)
    for k in range(nk):
        for j in range(r):
            fin = True
            for p in range(5):
                if not np.isfinite(F[k, p, j]):
                    fin = False
            if not fin:
                out[k, j] = np.nan
                continue
            fmax = F[k, 0, j]
            for p in range(1, 5):
                fmax = max(fmax, F[k, p, j])
            dmax = 0.0
            for i in range(3):
                D[i] = F[k, i, j] - 2.0 * F[k, i + 1, j] + F[k, i + 2, j]
                dmax = max(dmax, abs(D[i]))
            cheap = fmax + (safety / 8.0) * dmax
            if cheap <= 0.0:
                out[k, j] = cheap
                continue
            best = -np.inf
            for i in range(4):  # interval i: the stencils centred at i and i + 1, clipped to 1 .. 3
                dp, dq = D[min(max(i - 1, 0), 1)], D[min(max(i, 1), 2)]
                f0, f1 = F[k, i, j], F[k, i + 1, j]
                d = f1 - f0
                c = 0.5 * safety * max(-min(dp, dq), 0.0)
                if c > 0:
                    u = min(max(0.5 + d / (2.0 * c), 0.0), 1.0)
                else:
                    u = 1.0 if d > 0 else 0.0
                g = f0 + d * u + c * u * (1.0 - u)
                best = max(best, max(g, max(f0, f1)))
            out[k, j] = best
    return out
