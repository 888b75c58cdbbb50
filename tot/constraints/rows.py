"""Path-acceleration constraints in canonical form (Sec. 5, notes/algorithms.md).

At each s every second-order constraint is affine in (a, b) = (sddot, sdot^2):

    A_i(s) a + B_i(s) b + C_i(s) <= 0,      0 <= b <= b_max(s)

Tendon rows, by allocation mode (tension box [lo, hi] already shrunk by the margin delta):
  least_squares  t = G_pinv tau + G_perp G_perp^T t_d (Corollary 2): 2m rows lo <= t <= hi.
  free / minmax  tau in the zonotope Z = G [lo, hi]: one row per facet, normal nu orthogonal to
                 n-1 columns of G, nu . tau <= nu . G t_c + sum_j |nu . G_j| r_j (up to 2 C(m, n-1)).
                 minmax is feasible exactly where free is (every t with G t = tau is
                 G_pinv tau + G_perp eta), so both modes share these rows.
Joint limits come from the row builders in tot.constraints.limits (LIMITS): |q' a + q'' b| <=
qddot_max, |m_s a + c_s b + g_s| <= tau_max, and b <= (qdot_max / |q'|)^2 into b_max.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from ..errors import InfeasibleError, TotError
from ..problem import PathCoeffs, Problem
from ..rank import RANK_TOL  # G counts as rank-deficient on the path where sigma_min <= RANK_TOL sigma_max
from .facets import facet_count, facet_normals, support
from .limits import LIMITS

FACET_LIMIT = 20000


class FacetLimitError(TotError):
    """The zonotope of free allocation has too many facets for an explicit H-representation."""


@dataclass(frozen=True)
class Canonical:
    """Rows A a + B b + C <= 0 (each (N, r)) and b <= b_max (N,) on the s values ``s``."""

    s: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    b_max: np.ndarray
    labels: tuple[str, ...]  # what each row is, for error messages

    def take(self, idx: np.ndarray) -> "Canonical":
        return Canonical(self.s[idx], self.A[idx], self.B[idx], self.C[idx], self.b_max[idx], self.labels)


def deficient(G: np.ndarray, scale: float | None = None) -> np.ndarray:
    """Mask (N,) of the points where G (N, n, m) has row rank < n: sigma_min <= RANK_TOL sigma,
    sigma the largest singular value there or ``scale`` (the path's largest), whichever is larger."""
    N, n, m = G.shape
    bad = np.zeros(N, dtype=bool)
    if m == 0 or n == 0 or not N:
        return bad
    unsure = np.ones(N, dtype=bool)
    if n <= m:  # compiled QR: rank n is certain where n cond_1(R) < 1 / RANK_TOL
        from ..allocation._qr import _cond1_R

        unsure = ~(n * _cond1_R(np.ascontiguousarray(G)) < 0.01 / RANK_TOL)
    if scale is not None:
        unsure |= np.abs(G).max(axis=(1, 2)) <= RANK_TOL * scale * 10
    if np.any(unsure):
        sv = np.linalg.svd(G[unsure], compute_uv=False)
        ref = np.maximum(sv[:, 0], 1e-300 if scale is None else scale)
        bad[unsure] = sv[:, -1] <= RANK_TOL * ref
    return bad


def split_range(G: np.ndarray, scale: float | None = None):
    """For one G (n, m): (U_r (n, r), U_0 (n, n - r)), orthonormal bases of the range of G and of
    its left null space, the rank r by RANK_TOL (relative to ``scale`` if larger than sigma_1)."""
    U, sv, _ = np.linalg.svd(G)
    ref = max(float(sv[0]) if sv.size else 0.0, scale or 0.0, 1e-300)
    r = int(np.sum(sv > RANK_TOL * ref))
    return U[:, :r], U[:, r:]


NEED_RTOL = 1e-9  # a coefficient of the need u . tau below this (of its largest on the path) is 0


def check_rank(c: PathCoeffs, who: str = "", scale: float | None = None) -> None:
    """Judge every point where G(q(s)) drops row rank by what the path needs there (Sec. 3:
    G t = tau is solvable iff U_0^T tau = 0, U_0 the left null space of G): raise InfeasibleError
    (s, direction) where no b >= 0 and a give U_0^T (m_s a + c_s b + g_s) = 0. Where some (a, b)
    does (coasting through with a = 0, say), the point is kept: the tendon rows there are the
    flat zonotope's (equality rows along U_0, facets in the range). ``scale``: the path's largest
    singular value of G (tot.rank.rank_scale), if known."""
    if c.G.shape[2] == 0 or not len(c.s):
        return
    bad = np.nonzero(deficient(c.G, scale))[0]
    if not len(bad):
        return
    scales = path_scale(c, scale)
    for k in bad:
        msg = need_outside_range(c.take(np.array([k])), scales)
        if msg:
            raise InfeasibleError(f"{who}{msg}", s=float(c.s[k]))


def check_rank_G(G: np.ndarray, s: np.ndarray, who: str = "", coeffs=None) -> None:
    """check_rank for G (N, n, m) given at the points s (N,); ``coeffs(idx)`` gives the
    PathCoeffs at the rank-deficient points (without it such a point is an error)."""
    bad = deficient(G)
    if not np.any(bad):
        return
    if coeffs is None:
        k = int(np.argmax(bad))
        raise InfeasibleError(f"{who}G drops rank at s = {s[k]:.6g}: the tendons cannot produce every torque "
                              f"there", s=float(s[k]))
    check_rank(coeffs(np.nonzero(bad)[0]), who, scale=float(np.max(np.linalg.norm(G, ord=2, axis=(1, 2)))))


def path_scale(c: PathCoeffs, sigma: float | None = None):
    """(sigma_1 of G, |m_s|, |c_s|, |g_s|): the largest of each over the points of c (sigma: if
    given, the first)."""
    if sigma is None:
        sigma = float(np.max(np.linalg.norm(c.G, ord=2, axis=(1, 2)))) if len(c.s) else 0.0
    return (sigma,) + tuple(float(np.max(np.linalg.norm(x, axis=1))) for x in (c.m_s, c.c_s, c.g_s))


def need_outside_range(c: PathCoeffs, scale) -> str:
    """At one point (c of length 1) where G drops rank: "" if some a and b >= 0 give
    U_0^T tau = 0 (tau = m_s a + c_s b + g_s), else the message naming s and the direction u
    (the vector of U_0 along which tau would need a component). Coefficients below NEED_RTOL of
    their path scale count as 0 (the point s is known to ~1e-13 only)."""
    from ..allocation.highs import linprog_highs

    _, U0 = split_range(c.G[0], scale[0])
    if U0.shape[1] == 0:
        return ""
    cols = []
    for x, sc in zip((c.m_s[0], c.c_s[0], c.g_s[0]), scale[1:]):
        y = U0.T @ x
        sc = np.linalg.norm(x) if sc is None else sc
        cols.append(np.where(np.abs(y) <= NEED_RTOL * max(sc, 1e-300), 0.0, y))
    al, be, ga = cols
    r = linprog_highs(np.zeros(2), A_eq=np.stack([al, be], axis=1), b_eq=-ga, bounds=[(None, None), (0.0, None)])
    if r.status == 0:
        return ""
    # the direction: the part of U_0 in which tau cannot vanish (least-squares residual at b = 0,
    # or along the b-column when a cannot help)
    if np.any(al):
        proj = np.eye(len(al)) - np.outer(al, al) / (al @ al)
        w = proj @ (be if np.linalg.norm(proj @ be) > 0 else ga)
    else:
        w = be if np.any(be) else ga
    u = U0 @ (w / max(np.linalg.norm(w), 1e-300))
    if float(u @ c.g_s[0]) < 0 or (not np.any(u @ c.g_s[0]) and float(u @ c.c_s[0]) < 0):
        u = -u
    k = [float(u @ x[0]) for x in (c.m_s, c.c_s, c.g_s)]
    k = [0.0 if abs(v) <= NEED_RTOL * max(np.linalg.norm(x[0]) if sc is None else sc, 1e-300) else v
         for v, x, sc in zip(k, (c.m_s, c.c_s, c.g_s), scale[1:])]
    u = np.where(np.abs(u) <= 1e-12, 0.0, u)
    return (f"G drops rank at s = {c.s[0]:.6g} (rank {c.G.shape[1] - U0.shape[1]} < n = {c.G.shape[1]}) and the "
            f"path needs a generalized force along u = [{', '.join(f'{x:.4g}' for x in u)}] there (the left null "
            f"space of G, which the tendons cannot produce): u . tau = {k[0]:.4g} a + {k[1]:.4g} b + {k[2]:.4g} "
            f"is not 0 for any a and b = sdot^2 >= 0")


def flat_zonotope(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, facets: bool = True, scale: float | None = None):
    """The flat zonotope G [lo, hi] at one rank-deficient G (n, m) as (U_0^T (n-r, n), e (n-r,),
    W (f, n), h (f,)): U_0^T tau = e (tau in the range, e = U_0^T G t_c ~ 0) and W tau <= h, the
    facets within the range (with ``facets``; normals U_r w, w orthogonal to r-1 columns of
    U_r^T G, both orientations, h the support)."""
    Ur, U0 = split_range(G, scale)
    e = U0.T @ (G @ (0.5 * (lo + hi)))
    W = np.zeros((0, G.shape[0]))
    if facets and Ur.shape[1]:
        w = facet_normals((Ur.T @ G)[None])[0]  # (C(m, r-1), r)
        w = w[np.any(w != 0, axis=1)]
        W = np.concatenate([w @ Ur.T, -(w @ Ur.T)])
    return U0.T, e, W, support(W[None], G[None], lo, hi)[0]


def _flat_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, facets: bool, scale: float | None = None):
    """:func:`flat_zonotope` as rows nu . tau <= h only (the equalities as pairs +-u, h the
    support of +-u: ~0)."""
    U0t, _, W, hw = flat_zonotope(G, lo, hi, facets, scale)
    nu = np.concatenate([U0t, -U0t])
    return np.concatenate([nu, W]), np.concatenate([support(nu[None], G[None], lo, hi)[0], hw])


def flat_width(n: int, m: int, facets: bool) -> int:
    """Rows :func:`_flat_rows` can give at a rank-deficient point (rank r < n): 2 (n - r) along
    U_0, with ``facets`` 2 C(m, r - 1) in the range; n = 1 zonotopes need none (their two rows
    +-tau <= h are exact at G = 0 too)."""
    if facets:
        return 0 if n == 1 else max(2 * (n - r) + 2 * comb(m, r - 1) for r in range(1, n))
    return 2 * n


def _with_flat_rows(G, F, h, lo, hi, facets: bool, width: int | None = None, scale: float | None = None):
    """F, h with the rows of :func:`_flat_rows` appended at the rank-deficient points of G (zero
    rows, always satisfied, elsewhere). ``width``: that many rows appended at every point (a
    problem whose path drops rank: the same row count on every set of points); None: as many as
    the points of G need (none if G keeps full row rank)."""
    N, n, m = G.shape
    if width == 0 or (facets and n == 1):
        return F, h
    bad = np.nonzero(deficient(G, scale))[0]
    if not len(bad) and width is None:
        return F, h
    two = np.ndim(lo) == 2  # bounds per point (a backed-off box)
    extra = [_flat_rows(G[k], lo[k] if two else lo, hi[k] if two else hi, facets, scale) for k in bad]
    width = max(len(e[1]) for e in extra) if width is None else width
    F2 = np.zeros(F.shape[:1] + (width,) + F.shape[2:])
    h2 = np.zeros(h.shape[:1] + (width,))
    for k, (nu, hk) in zip(bad, extra):
        F2[k, :len(hk)], h2[k, :len(hk)] = nu, hk
    return np.concatenate([F, F2], axis=1), np.concatenate([h, h2], axis=1)


def least_squares_tau_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, width: int | None = None,
                           scale: float | None = None, by=None):
    """Corollary 2 as rows F tau <= h: t = P tau + t_0 with P = G_pinv, t_0 = G_perp G_perp^T t_d,
    lo <= t <= hi. F (N, 2m, n), h (N, 2m). Where G has full row rank G_pinv = G^T (G G^T)^-1.
    Where G drops rank G_pinv is the pseudo-inverse truncated at RANK_TOL, so t is the
    tension nearest t_d with G t = tau (tau in the reduced range, by the rows appended there:
    see :func:`_with_flat_rows`); t may jump at such a point, by a vector G maps to 0.
    ``by`` = (lo_by, hi_by) (N, m): the bounds moved in per point (Problem.backoff), t_d kept."""
    t_d = 0.5 * (lo + hi)
    bad = deficient(G, scale) if width != 0 else np.zeros(len(G), dtype=bool)  # 0: full rank on the path
    try:
        P = np.swapaxes(np.linalg.solve(G @ np.swapaxes(G, 1, 2), G), 1, 2)  # (N, m, n)
    except np.linalg.LinAlgError:  # rank-deficient somewhere
        P = np.linalg.pinv(G)
    if np.any(bad):
        U, sv, Vt = np.linalg.svd(G[bad], full_matrices=False)
        keep = sv > RANK_TOL * np.maximum(scale or 0.0, sv[:, :1])
        inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
        P[bad] = np.einsum("kji,kj,klj->kil", Vt, inv, U)  # V diag(1/sigma, truncated) U^T
    t0 = t_d - (P @ (G @ t_d)[:, :, None])[:, :, 0]  # (I - G_pinv G) t_d
    lo_in, hi_in = (lo, hi) if by is None else (lo + by[0], hi - by[1])
    return _with_flat_rows(G, np.concatenate([P, -P], axis=1), np.concatenate([hi_in - t0, t0 - lo_in], axis=1),
                           lo_in, hi_in, facets=False, width=width, scale=scale)


def zonotope_tau_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, width: int | None = None,
                      scale: float | None = None):
    """tau = G t with lo <= t <= hi as facet rows nu . tau <= h(nu) = nu . G t_c + |nu . G| r.
    F (N, 2 C(m, n-1), n), h (N, 2 C(m, n-1)); rows of degenerate subsets are zero. Where G drops
    rank, the flat zonotope's rows are appended (:func:`_with_flat_rows`)."""
    N, n, m = G.shape
    F = facet_count(m, n)
    if F > FACET_LIMIT:
        raise FacetLimitError(f"free allocation: the tension zonotope has up to {F} facets "
                              f"(2 C({m}, {n - 1})), more than the explicit limit {FACET_LIMIT}")
    nu = facet_normals(G)  # (N, F/2, n)
    nu = np.concatenate([nu, -nu], axis=1)
    if np.ndim(lo) == 2:  # bounds per point (a backed-off box): h = NG t_c + |NG| r per point
        NG = np.einsum("kfn,knm->kfm", nu, G)
        h = np.einsum("kfm,km->kf", NG, 0.5 * (lo + hi)) + np.einsum("kfm,km->kf", np.abs(NG), 0.5 * (hi - lo))
    else:
        h = support(nu, G, lo, hi)
    return _with_flat_rows(G, nu, h, lo, hi, facets=True, width=width, scale=scale)


def tension_rows(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, mode: str, width: int | None = None,
                 scale: float | None = None):
    """Rows F tau <= h of the tension constraint for an allocation mode (free and minmax share
    the zonotope: minmax is feasible exactly where free is); width, scale: of the rank-drop rows
    (:func:`_with_flat_rows`)."""
    if mode == "least_squares":
        return least_squares_tau_rows(G, lo, hi, width, scale)
    return zonotope_tau_rows(G, lo, hi, width, scale)


def _ab_rows(c: PathCoeffs, F: np.ndarray, h: np.ndarray):
    """F tau <= h with tau = m_s a + c_s b + g_s  ->  A a + B b + C <= 0."""
    X = F @ np.stack([c.m_s, c.c_s, c.g_s], axis=2)  # (N, r, 3)
    return X[:, :, 0], X[:, :, 1], X[:, :, 2] - h


CHUNK = 4096  # points per block of tendon rows (bounded memory: F is (points, 2m, n))


def least_squares_rows(c: PathCoeffs, lo: np.ndarray, hi: np.ndarray, width: int | None = None,
                       scale: float | None = None, by=None):
    """Corollary 2 rows in (a, b): t - hi <= 0 and lo - t <= 0 for every tendon (then, where G
    drops rank somewhere, the equality rows along its left null space); ``by``: as
    :func:`least_squares_tau_rows`, at the points of c."""
    m = len(lo)
    labels = tuple(f"tendon {j} upper" for j in range(m)) + tuple(f"tendon {j} lower" for j in range(m))
    N = len(c.s)
    def part(i):
        b = None if by is None else (by[0][i:i + CHUNK], by[1][i:i + CHUNK])
        return _ab_rows(c.take(slice(i, i + CHUNK)), *least_squares_tau_rows(c.G[i:i + CHUNK], lo, hi, width, scale, b))

    parts = [part(i) for i in range(0, max(N, 1), CHUNK)]
    width = max(p[0].shape[1] for p in parts)
    if width > 2 * m:
        parts = [tuple(np.pad(x, ((0, 0), (0, width - x.shape[1]))) for x in p) for p in parts]
        labels += tuple(f"rank-drop row {j}" for j in range(width - 2 * m))
    if len(parts) == 1:
        return (*parts[0], labels)
    return (*(np.concatenate([p[i] for p in parts]) for i in range(3)), labels)


def zonotope_rows(c: PathCoeffs, lo: np.ndarray, hi: np.ndarray, width: int | None = None,
                  scale: float | None = None):
    """Free / minmax rows in (a, b): the zonotope facets, degenerate subsets dropped."""
    nu, h = zonotope_tau_rows(c.G, lo, hi, width, scale)
    A, B, C = _ab_rows(c, nu, h)
    F = facet_count(c.G.shape[2], c.G.shape[1])
    keep = np.any(np.abs(nu) > 0, axis=(0, 2)) | (np.arange(nu.shape[1]) >= F)  # rank-drop rows: always
    labels = tuple(f"facet {f}" if f < F else f"rank-drop row {f - F}" for f in range(nu.shape[1]))
    return A[:, keep], B[:, keep], C[:, keep], tuple(l for l, k in zip(labels, keep) if k)


def canonical(problem: Problem, c: PathCoeffs, allocation: str | None = None,
              tendons: bool = True) -> Canonical:
    """All rows of the problem at the s values of ``c``: the tendon rows (``tendons=False``: left
    out), then every active limit of tot.constraints.limits.LIMITS, in that order."""
    mode = allocation or problem.allocation
    N, n = c.q.shape
    rows: list[tuple] = []
    if problem.has_tendons and tendons:
        from ..rank import rank_scale

        scale = rank_scale(problem)  # None: G keeps full row rank on the whole path
        check_rank(c, scale=scale)
        box = problem.box
        width = 0 if scale is None else flat_width(n, problem.model.m, mode != "least_squares")
        by = None if problem.backoff is None else problem.backoff.tension(c.s)  # local back-off
        if mode == "least_squares":
            rows.append(least_squares_rows(c, box.lo, box.hi, width, scale, by))
        else:
            lo, hi = (box.lo, box.hi) if by is None else (box.lo + by[0], box.hi - by[1])
            rows.append(zonotope_rows(c, lo, hi, width, scale))
    b_max = np.full(N, np.inf)
    for limit in LIMITS:
        r = limit.rows(problem, c)
        if r is not None:
            rows.append(r)
        cap = limit.b_max(problem, c)
        if cap is not None:
            b_max = np.minimum(b_max, cap)
    if not rows and tendons:
        raise TotError(f"{problem.name}: no constraints (no tendons and no limits): the minimum time is zero")
    empty = np.zeros((N, 0))
    A = np.hstack([empty] + [r[0] for r in rows])
    B = np.hstack([empty] + [r[1] for r in rows])
    C = np.hstack([empty] + [r[2] for r in rows])
    labels = sum((r[3] for r in rows), ())
    return Canonical(c.s, A, B, C, b_max, labels)
