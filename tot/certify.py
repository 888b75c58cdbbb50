"""From a phase-plane profile to a certified Result.

The certificate does not trust the solver's path dynamics: it samples q(s), qdot = q' sdot,
qddot = q' a + q'' b from the returned profile, recomputes tau = M qddot + V qdot + g with
the model (inverse dynamics), allocates tensions by the problem's mode and checks them against
the tension box (shrunk by the margin), the joint limits and the boundary speeds.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import allocation as alloc
from .constraints.discretization import POSITIONS, times
from .constraints.limits import LIMITS
from .problem import Problem
from .result import Certificate, Profile, Result, Status

TOL_REL = 1e-6


class Samples(NamedTuple):
    """Recomputed trajectory at sample points: q, qdot, qddot, tau (K, n), G (K, n, m)."""

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    tau: np.ndarray
    G: np.ndarray


def _inverse_dynamics(problem: Problem, s, a, b) -> Samples:
    path = problem.path
    with np.errstate(invalid="ignore"):
        q, qs, qss = path(s, 0), path(s, 1), path(s, 2)
    sdot = np.where(np.isnan(b), np.nan, np.sqrt(np.maximum(b, 0.0)))
    with np.errstate(invalid="ignore"):
        qdot = qs * sdot[:, None]
        qddot = qs * a[:, None] + qss * b[:, None]
    N = len(s)
    tau, G = problem.model.mapped("inverse_dynamics", N)(q.T, qdot.T, qddot.T)
    return Samples(q, qdot, qddot, np.asarray(tau).T, problem.model.unstack_G(G, N))


def tensions_for(problem: Problem, G: np.ndarray, tau: np.ndarray, mode: str | None = None):
    """Tensions (N, m) and saturation S (N,) by the allocation mode: least_squares by
    Corollary 2, free and minmax by eta_inf (the min-max choice among all admissible t)."""
    mode = mode or problem.allocation
    box = problem.box
    t_min, t_max = box.t_min, box.t_max
    if mode == "least_squares":
        t = alloc.least_squares_batch(G, tau, t_min, t_max)
    else:
        allocator = alloc.MinMaxAllocator(t_min, t_max)  # warm-started along the path
        t = np.array([allocator(Gk, tk).t for Gk, tk in zip(G, tau)])
    return t, box.saturation(t)


def _tensions_finite(problem: Problem, G: np.ndarray, tau: np.ndarray, good: np.ndarray | None = None):
    """tensions_for where G and tau are finite (and ``good``); NaN elsewhere."""
    N, m = len(tau), problem.model.m
    fin = np.all(np.isfinite(tau), axis=1) & np.all(np.isfinite(G.reshape(N, -1)), axis=1)
    if good is not None:
        fin &= good
    t, S = np.full((N, m), np.nan), np.full(N, np.nan)
    if np.any(fin):
        t[fin], S[fin] = tensions_for(problem, G[fin], tau[fin])
    return t, S


SUBSAMPLES = POSITIONS  # positions within each segment that are checked (and enforced)
BETWEEN = (0.25, 0.75)  # further positions, reported only: the O(ds^2) interpolation error


def _sample(s, a_seg, b, w):
    """Points at positions w of every segment: s, a (the segment's), b (linear in s: exact)."""
    w = np.asarray(w)
    ss = (s[:-1, None] + w[None, :] * np.diff(s)[:, None]).ravel()
    bb = (b[:-1, None] + w[None, :] * np.diff(b)[:, None]).ravel()
    return ss, np.repeat(a_seg, len(w)), bb


def _excess(problem: Problem, ss, aa, bb):
    """Worst tension excess beyond the box (N) with (sample, tendon), |G t - tau|, and the worst
    relative excess of the joint limits, at the given points."""
    x = _inverse_dynamics(problem, ss, aa, bb)
    tau, G = x.tau, x.G
    viol, worst, resid = 0.0, None, float("nan")
    # NaN anywhere (profile, path, dynamics) fails: it is never read as a zero violation
    bad = ~(np.isfinite(aa) & np.isfinite(bb) & (bb >= 0))
    for arr in x:
        bad |= ~np.all(np.isfinite(arr.reshape(len(ss), -1)), axis=1)
    if problem.has_tendons:
        t, _ = _tensions_finite(problem, G, tau, ~bad)
        excess = np.nan_to_num(problem.box.excess(t), nan=np.inf)  # NaN: G t = tau unsolvable
        excess[bad] = np.inf
        k, j = np.unravel_index(np.argmax(excess), excess.shape)
        viol = max(float(excess[k, j]), 0.0)
        worst = (float(ss[k]), problem.model.tendon_names[j]) if viol > 0 else None
        resid = float(np.max(np.abs(np.einsum("knm,km->kn", G, t) - tau)))
    elif np.any(bad):
        viol, worst = np.inf, (float(ss[int(np.argmax(bad))]), None)
    exc = [limit.excess(problem, x) for limit in LIMITS]
    lim = max([0.0] + [np.inf if np.isnan(e) else e for e in exc])  # NaN never reads as no excess
    tau_max = float(np.max(np.abs(tau))) if tau.size else 0.0
    return viol, worst, resid, max(lim, 0.0), tau_max if np.isfinite(tau_max) else np.inf


def certify(problem: Problem, s, a_seg, b) -> Certificate:
    """Check the profile densely: every segment at SUBSAMPLES (both ends included, so every node
    is checked with the accelerations of both adjacent segments); the verdict ``ok`` is taken
    there. The quarter points BETWEEN are checked too and reported (``*_between``): what the
    piecewise-constant-acceleration trajectory does between the points a grid method enforces."""
    s, a_seg, b = (np.asarray(x, dtype=float) for x in (s, a_seg, b))
    scale = problem.box.scale
    ss, aa, bb = _sample(s, a_seg, b, SUBSAMPLES)
    viol, worst, resid, lim, tau_max = _excess(problem, ss, aa, bb)
    cert = Certificate(samples=len(ss), tolerance=TOL_REL, max_violation=viol, max_violation_rel=viol / scale,
                       max_residual=resid, limit_violation=lim)
    if worst is not None:
        cert.worst_s, cert.worst_tendon = worst
    viol_b, _, _, lim_b, _ = _excess(problem, *_sample(s, a_seg, b, BETWEEN))
    cert.max_violation_between, cert.limit_violation_between = viol_b, lim_b
    cert.sdot_start, cert.sdot_end = float(np.sqrt(b[0])), float(np.sqrt(b[-1]))
    cert.boundary_error = max(abs(cert.sdot_start - problem.sdot_start), abs(cert.sdot_end - problem.sdot_end))
    res_ok = not problem.has_tendons or resid <= 1e-6 * max(1.0, tau_max)
    cert.ok = bool(cert.max_violation_rel <= TOL_REL and cert.limit_violation <= TOL_REL
                   and cert.boundary_error <= 1e-6 and res_ok and np.all(np.isfinite(s))
                   and np.isfinite(_duration(s, b)))
    return cert


def _duration(s, b) -> float:
    """sum 2 ds / (sqrt b_k + sqrt b_k+1): inf where sdot = 0 at both ends of a segment, NaN
    if anything is NaN."""
    v = np.sqrt(np.maximum(b, 0.0))
    v = np.where(np.isnan(b), np.nan, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.sum(2 * np.diff(s) / (v[:-1] + v[1:])))


def finish(problem: Problem, solver: str, grid: int, prof: Profile, elapsed: float) -> Result:
    """Time samples at the nodes, tensions, saturation, certificate."""
    s, b, a = prof.s, prof.b, prof.a
    v = np.sqrt(b)
    with np.errstate(divide="ignore", invalid="ignore"):
        time = prof.time if prof.time is not None else times(s, b)  # a solver's own times (integrator)
    a_node = np.concatenate([a, a[-1:]])
    q, qdot, qddot, tau, G = _inverse_dynamics(problem, s, a_node, b)
    res = Result(solver, problem.allocation, grid, Status.OPTIMAL, solve_time_s=elapsed,
                 duration=float(prof.extra.get("duration_exact", time[-1])), s=s, sdot=v, sddot=a,
                 mvc=np.sqrt(np.maximum(prof.mvc_b, 0.0)) if prof.mvc_b is not None else np.zeros(0),
                 switch_points=prof.switch_points, time=time, q=q, qdot=qdot, qddot=qddot)
    res.extra = {k: val for k, val in prof.extra.items() if k != "duration_exact"}
    res.extra["duration_grid"] = float(time[-1])
    if problem.has_tendons:
        res.tensions, res.saturation = _tensions_finite(problem, G, tau)
    res.certificate = certify(problem, s, a, b)
    # the rule: optimal only with a finite duration and a passing certificate
    if not np.isfinite(res.duration):
        res.status = Status.FAILED
        stop = np.nonzero((b[:-1] <= 0) & (b[1:] <= 0))[0]
        res.fail_s = float(s[stop[0]]) if stop.size else None
        res.message = (f"duration is not finite ({res.duration}): "
                       + (f"sdot = 0 on [{s[stop[0]]:.6g}, {s[stop[0] + 1]:.6g}], the profile never moves on"
                          if stop.size else "the profile is not a number"))
    elif not res.certificate.ok:
        c = res.certificate
        res.status = Status.FAILED
        res.fail_s = c.worst_s
        res.message = (f"certificate failed: tension violation {c.max_violation:.3g} N at s = {c.worst_s}"
                       + (f", tendon {c.worst_tendon}" if c.worst_tendon is not None else "")
                       + f"; limit excess {c.limit_violation:.3g}; boundary error {c.boundary_error:.3g}")
        res.extra["certificate_failed"] = True
    return res
