"""The trajectory recomputed from a phase-plane profile, independently of the solvers' path
dynamics: q, q' and q'' from the path, qdot = q' sdot, qddot = q' a + q'' b, tau and G by the
model's inverse dynamics (tau = M qddot + V qdot + g, one compiled batch call), tensions by the
problem's allocation mode (least squares by Corollary 2, free and minmax by eta_inf). Shared by
the certificate (tot.certify), Result.trajectory() (tot.trajectory), the pre-check's static
saturation (tot.feasibility) and smoothing."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import allocation as alloc
from .problem import Problem


class Recomputed(NamedTuple):
    """Recomputed trajectory at sample points: q, qdot, qddot, tau (K, n), G (K, n, m)."""

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    tau: np.ndarray
    G: np.ndarray




def dynamics(problem: Problem, q, qdot, qddot):
    """tau (K, n), G (K, n, m) by the model's inverse dynamics in one batch call (compiled:
    tot.model.compiled); zeros (no evaluation) when no constraint involves tau."""
    K, n = q.shape
    if not problem.needs_dynamics:  # kinematic limits only: tau and G never enter a check
        return np.zeros((K, n)), np.zeros((K, n, 0))
    tau, G = problem.model.batch("inverse_dynamics")(q, qdot, qddot)  # compiled, one C loop
    if problem.model.m == 0:
        G = np.zeros((K, n, 0))
    return tau, G


def kinematics(qs, qss, a, b):
    sdot = np.sqrt(np.maximum(b, 0.0))  # NaN stays NaN (np.maximum propagates it)
    with np.errstate(invalid="ignore"):
        return qs * sdot[:, None], qs * a[:, None] + qss * b[:, None]


def inverse_dynamics(problem: Problem, s, a, b) -> Recomputed:
    path = problem.path
    with np.errstate(invalid="ignore"):
        q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    qdot, qddot = kinematics(qs, qss, a, b)
    return Recomputed(q, qdot, qddot, *dynamics(problem, q, qdot, qddot))


class Tensions:
    """Allocation of one stream of samples, called chunk by chunk in order: least squares by
    Corollary 2 (batched), free and minmax by eta_inf with one allocator warm-started along the
    whole stream (as one call of :func:`tensions_for` over all of it)."""

    def __init__(self, problem: Problem, mode: str | None = None):
        from .rank import RANK_TOL, rank_scale

        self.mode = mode or problem.allocation
        self.box = problem.box
        self.allocator = None
        scale = rank_scale(problem) if problem.has_tendons and problem.path is not None else None
        self.rank_tol = None if scale is None else RANK_TOL * scale  # where G drops rank on the path

    def __call__(self, G, tau) -> np.ndarray:
        box = self.box
        if self.mode == "least_squares":
            return alloc.least_squares_batch(G, tau, box.t_min, box.t_max, tol=self.rank_tol)
        if self.allocator is None:  # warm-started along the path
            self.allocator = alloc.MinMaxAllocator(box.t_min, box.t_max, box=box, rank_tol=self.rank_tol)
        return _minmax_stream(self.allocator, G, tau)


def _minmax_stream(allocator, G, tau) -> np.ndarray:
    return allocator.batch(G, tau)  # in order, warm-started: as one call per point


def tensions_for(problem: Problem, G: np.ndarray, tau: np.ndarray, mode: str | None = None):
    """Tensions (N, m) and saturation S (N,) by the allocation mode: least_squares by
    Corollary 2, free and minmax by eta_inf (the min-max choice among all admissible t)."""
    t = Tensions(problem, mode)(G, tau)
    return t, problem.box.saturation(t)


def finite_rows(G: np.ndarray, tau: np.ndarray) -> np.ndarray:
    N = len(tau)
    return np.all(np.isfinite(tau), axis=1) & np.all(np.isfinite(G.reshape(N, -1)), axis=1)


def tensions_finite(problem: Problem, G: np.ndarray, tau: np.ndarray, good: np.ndarray | None = None,
                     tensions=None, saturation: bool = True, finite: bool = False):
    """Tensions and S (None without ``saturation``) where G and tau are finite (and ``good``);
    NaN elsewhere (never allocated). ``finite``: ``good`` already excludes every row of G and
    tau that is not finite."""
    N, m = len(tau), problem.model.m
    if finite:
        fin = good
    else:
        fin = finite_rows(G, tau) if good is None else good & finite_rows(G, tau)
    allocate = tensions or Tensions(problem)
    if fin.all():  # (no copies of G and tau where every point is allocated)
        t = allocate(G, tau)
        return t, (problem.box.saturation(t) if saturation else None)
    t = np.full((N, m), np.nan)
    S = np.full(N, np.nan) if saturation else None
    if np.any(fin):
        t[fin] = allocate(G[fin], tau[fin])
        if saturation:
            S[fin] = problem.box.saturation(t[fin])
    return t, S
