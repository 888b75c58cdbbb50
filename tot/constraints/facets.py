"""Facets of the tension zonotope Z = G [lo, hi] (free / minmax allocation, Sec. 3-4).

A facet of G [-1, 1]^m is spanned by n-1 columns G_S; its unit normal nu is orthogonal to them,
oriented so that det([nu, G_S]) > 0 (nu is then the normalised cofactor vector c of G_S, the c
with c . x = det([x, G_S])), and its support value is h(nu) = nu . G t_c + sum_j |nu . G_j| r_j.
This is the one place that computes facet normals: the explicit rows (tot.constraints.rows) and
the LP polygons (tot.solvers.integrator.polygon) both call :func:`facet_normal`.
"""
from __future__ import annotations

from itertools import combinations
from math import comb

import numpy as np

DEGENERATE_RTOL = 1e-12  # a subset whose |det([nu, G_S])| is below this (relative) spans no facet


def facet_count(m: int, n: int) -> int:
    """Upper bound 2 C(m, n-1) on the facets of an m-generator zonotope in R^n."""
    return 2 * comb(m, n - 1) if n >= 1 else 0


def facet_normal(G: np.ndarray, S) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (K, n) of the facet spanned by columns S of stacked G (K, n, m), oriented
    det([nu, G_S]) >= 0, and |det([nu, G_S])| (K,) (= the cofactor norm; 0 if G_S is degenerate)."""
    S = np.asarray(S, dtype=int)
    K, n = G.shape[:2]
    if S.size == 0:  # n = 1: the cofactor of an empty set is 1
        return np.ones((K, 1)), np.ones(K)
    GS = G[:, :, S]  # (K, n, n-1)
    Q, _ = np.linalg.qr(GS, mode="complete")
    u = Q[:, :, -1]
    d = np.linalg.det(np.concatenate([u[:, :, None], GS], axis=2))
    return np.where(d < 0, -1.0, 1.0)[:, None] * u, np.abs(d)


def facet_normals(G: np.ndarray) -> np.ndarray:
    """Normals (K, C(m, n-1), n) of every (n-1)-subset of columns, in ``combinations`` order;
    zero rows for degenerate subsets (|det| below DEGENERATE_RTOL of the largest at that point)."""
    K, n, m = G.shape
    subsets = list(combinations(range(m), n - 1))
    out = np.empty((K, len(subsets), n))
    size = np.empty((K, len(subsets)))
    for f, S in enumerate(subsets):
        out[:, f], size[:, f] = facet_normal(G, S)
    ok = size > DEGENERATE_RTOL * np.maximum(size.max(axis=1, keepdims=True), 1e-300)
    return np.where(ok[:, :, None], out, 0.0)


def support(nu: np.ndarray, G: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """h(nu) = max over lo <= t <= hi of nu . G t, for normals nu (K, F, n) and G (K, n, m): (K, F)."""
    NG = np.einsum("kfn,knm->kfm", nu, G)
    return NG @ (0.5 * (lo + hi)) + np.abs(NG) @ (0.5 * (hi - lo))
