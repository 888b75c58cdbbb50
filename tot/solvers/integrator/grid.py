"""The grid output of the switching-point integrator: the largest constant-a profile on a grid
under the exact one, admissible the way a grid profile is certified (the three-point rows, Sec. 6)."""
from __future__ import annotations

import numpy as np

from ...constraints.discretization import three_point
from .phase import PhaseTable


def grid_profile(tab: PhaseTable, s: np.ndarray, b_guide: np.ndarray, b0: float, b1: float,
                 tighten: float = 1e-10) -> np.ndarray:
    """The largest b on the grid s, under the continuous profile b_guide, that is admissible
    the way a grid profile is certified: constant a_k = (b_k+1 - b_k) / (2 ds) on each segment,
    rows at both ends and at the midpoint (with b = (b_k + b_k+1)/2), velocity caps likewise.

    Each segment's rows are affine in (y, x) = (b_k, b_k+1): alpha x + beta y + gamma <= 0, so
    one backward pass (largest y given x) and one forward pass (largest x given y) do it in
    closed form. The rows at s and at the midpoints are taken from the table (exact there).
    ``tighten``: a margin (of each row's scale) the rows are held by, times
    ExactTable.tension_weight (none where G drops rank: the strip there is a line)."""
    idx = np.searchsorted(tab.s, s - 1e-12)
    mid = 0.5 * (s[:-1] + s[1:])
    im = np.searchsorted(tab.s, mid - 1e-12)
    if not (np.allclose(tab.s[np.minimum(idx, len(tab.s) - 1)], s, rtol=0, atol=1e-12)
            and np.allclose(tab.s[np.minimum(im, len(tab.s) - 1)], mid, rtol=0, atol=1e-12)):
        can_n, can_m = tab.exact(s), tab.exact(mid)
        An, Bn, Cn, cap_n = can_n.A, can_n.B, can_n.C, can_n.b_max
        Am, Bm, Cm, cap_m = can_m.A, can_m.B, can_m.C, can_m.b_max
    else:
        An, Bn, Cn, cap_n = tab.A[idx], tab.B[idx], tab.C[idx], tab.b_max[idx]
        Am, Bm, Cm, cap_m = tab.A[im], tab.B[im], tab.C[im], tab.b_max[im]
    K = len(s) - 1
    k2 = 1.0 / (2 * np.diff(s))[:, None]
    sc = tighten * tab.row_scale
    weight = getattr(tab, "tension_weight", None)  # near a rank drop the strip closes: no margin there
    wn, wm = (np.ones(len(s)), np.ones(K)) if weight is None else (weight(s), weight(mid))
    # rows per segment at [node k, node k+1, midpoint]; a_k = (x - y) / (2 ds), x = b_k+1, y = b_k
    alpha, beta = [], []
    for A, B, w in ((An[:-1], Bn[:-1], 0.0), (An[1:], Bn[1:], 1.0), (Am, Bm, 0.5)):
        Aa, Bk, Bk1 = three_point(A, B, np.full(K, w))
        alpha.append(Aa * k2 + Bk1)
        beta.append(-Aa * k2 + Bk)
    alpha, beta = np.hstack(alpha), np.hstack(beta)
    gamma = np.hstack([Cn[:-1], Cn[1:], Cm]) + np.hstack([sc * wn[:-1, None], sc * wn[1:, None], sc * wm[:, None]])
    u = np.minimum(np.asarray(b_guide, dtype=float), cap_n)
    u[0], u[-1] = b0, b1
    v = u.copy()
    for k in range(K - 1, 0, -1):  # backward: largest y = b_k given x = b_k+1
        x = v[k + 1]
        be = beta[k]
        rhs = -(alpha[k] * x + gamma[k])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = rhs / be
        y_up = np.min(r[be > 0]) if np.any(be > 0) else np.inf
        v[k] = max(min(v[k], y_up, 2 * cap_m[k] - x), 0.0)
    w = v.copy()
    for k in range(K - 1):  # forward: largest x = b_k+1 given y = b_k
        y = w[k]
        al = alpha[k]
        rhs = -(beta[k] * y + gamma[k])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = rhs / al
        x_up = np.min(r[al > 0]) if np.any(al > 0) else np.inf
        w[k + 1] = max(min(w[k + 1], x_up, 2 * cap_m[k] - y), 0.0)
    return w
