"""Where G(q(s)) drops row rank along the path: a table of TABLE intervals, local minima of
sigma_min refined between its points (cached on the problem), and the one threshold RANK_TOL
that every rank test uses (the pre-check, the certificate, the constraint rows)."""
from __future__ import annotations

import numpy as np

from .errors import InfeasibleError
from .problem import Problem

TABLE = 500  # table intervals (rank minima are refined between the points)
RANK_TOL = 1e-9  # sigma_min(G) <= RANK_TOL x its reference sigma_max: G drops rank


def rank_drops(problem: Problem) -> list:
    """The s where G drops rank on the path (the precheck's, or the same scan of a TABLE table:
    cached on the problem); [] without tendons."""
    if not problem.has_tendons or problem.path is None:
        return []
    return _rank_cache(problem)[0]


def rank_scale(problem: Problem) -> float | None:
    """The largest singular value of G on the path where G drops rank somewhere, else None. A
    rank test against it (RANK_TOL times it: an absolute threshold, so G = 1e-17 at theta = 0 is
    0) replaces each point's own relative one there."""
    return _rank_cache(problem)[1] if rank_drops(problem) else None


def _rank_cache(problem: Problem):
    cached = problem.__dict__.get("_rank_drops")
    if cached is None:
        s = np.linspace(0.0, 1.0, TABLE + 1)
        cached = _drops(problem, s, problem.coeffs(s).G)
        object.__setattr__(problem, "_rank_drops", cached)
    return cached


def _drops(problem: Problem, s: np.ndarray, G: np.ndarray) -> tuple[list, float]:
    """(the table points and refined local minima where sigma_min(G) <= RANK_TOL * sigma_max,
    sigma_max: the largest singular value of G on the table)."""
    sv = np.linalg.svd(G, compute_uv=False)
    scale = float(np.max(sv[:, 0]))
    if not np.isfinite(scale) or scale <= 0:
        raise InfeasibleError("G = 0 on the whole path: the tendons produce no generalized force", s=0.0)
    lo = sv[:, -1]
    cand = np.nonzero((lo <= np.r_[np.inf, lo[:-1]]) & (lo <= np.r_[lo[1:], np.inf]) & (lo < 0.05 * scale))[0]
    path, model = problem.path, problem.model

    def smin(x: float) -> float:
        Gx = model.G_batch(path(np.array([x]), 0))[0]
        return float(np.linalg.svd(Gx, compute_uv=False)[-1])

    hits = []
    for i in cand:
        x, v = float(s[i]), float(lo[i])
        if v > RANK_TOL * scale:
            from scipy.optimize import minimize_scalar

            # in u = x - s_i: Brent's relative x tolerance is then ~1e-12 of the table step
            r = minimize_scalar(lambda u: smin(s[i] + u), bounds=(s[max(i - 1, 0)] - s[i], s[min(i + 1, len(s) - 1)] - s[i]),
                                method="bounded", options={"xatol": 1e-15})
            if r.fun < v:
                x, v = float(s[i] + r.x), float(r.fun)
        if v <= RANK_TOL * scale:
            h = float(s[min(i + 1, len(s) - 1)] - s[max(i - 1, 0)])
            hits.append(_signed_root(problem, x, v, h))
    return hits, scale


def _signed_root(problem: Problem, x: float, v: float, h: float) -> float:
    """A rank drop found as a minimum of sigma_min (to ~1e-12: sigma_min is |.|-shaped there)
    refined to a root of the signed smallest singular value u^T G(s) v (u, v: the singular
    vectors at x; Brent's method to rounding within x +- h), kept if sigma_min is smaller there."""
    from scipy.optimize import brentq

    path, model = problem.path, problem.model

    def G(y: float) -> np.ndarray:
        return model.G_batch(path(np.array([y]), 0))[0]

    U, sv, Vt = np.linalg.svd(G(x))
    j = len(sv) - 1
    u, w = U[:, j], Vt[j]
    lo, hi = max(x - h, 0.0), min(x + h, 1.0)
    phi = lambda y: float(u @ G(y) @ w)  # noqa: E731
    try:
        if not phi(lo) * phi(hi) < 0:
            return x
        r = float(brentq(phi, lo, hi, xtol=1e-300, rtol=8.9e-16))
    except ValueError:
        return x
    return r if np.linalg.svd(G(r), compute_uv=False)[-1] < v else x
