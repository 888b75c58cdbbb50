"""What both formulations share: the rate bounds and end conditions of a problem, the
trajectory samples they return, the certificate and the Result.

A formulation returns a :class:`SmoothState`: samples of s, sdot, a = sddot, j = sdddot and
the null-space function z (with zdot = dz/dt) on points in increasing time, with the time of
each. Everything reported (tensions, rates, the certificate) is recomputed from those samples.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import allocation as alloc
from ..recompute import Recomputed
from ..constraints.limits import active_limits
from ..errors import InfeasibleError, SpecError, TotError
from ..problem import Problem
from ..result import Certificate, Residual, Result, Status
from ..validate import check_rate_bound
from .rates import rate_coeffs, static_tensions

TOL_REL = 1e-6  # tension box: <= 1e-6 f_y; rates: <= (1 + 1e-6) R
RESAMPLE = 10  # the certificate resamples 10x denser than the evaluation grid


@dataclass
class Setup:
    """Rate bounds and end conditions of a smoothing problem.

    rate: (m,) tension-rate bounds R_j [N/s] or None; tau_rate: (n,) [N m/s] or None;
    lo, hi: the margin-shrunk tension box; fixed_start / fixed_end: the tensions are held at
    the static allocation t_start / t_end there (rest ends without --free-ends)."""

    problem: Problem
    rate: np.ndarray | None
    tau_rate: np.ndarray | None
    free_ends: bool
    lo: np.ndarray
    hi: np.ndarray
    t_d: np.ndarray
    fixed_start: bool
    fixed_end: bool
    t_start: np.ndarray
    t_end: np.ndarray

    @property
    def m(self) -> int:
        return self.problem.model.m

    @property
    def free_allocation(self) -> bool:
        return self.problem.allocation != "least_squares"


def _rate_vector(value, size: int, what: str) -> np.ndarray | None:
    if value is None:
        return None
    v = np.asarray(value, dtype=float).ravel()
    if v.size == 1:
        v = np.full(size, float(v[0]))
    if v.size != size:
        raise SpecError(f"{what}: {v.size} values, expected {size}")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise SpecError(f"{what}: rate bounds must be positive and finite")
    return v


def make_setup(problem: Problem, rate=None, free_ends: bool = False) -> Setup:
    """Resolve the bounds (``rate`` overrides ``limits.tension_rate``) and check that the robot
    can be held still along the whole path inside the box (else no rate bound can be met)."""
    problem.require_path()
    m = problem.model.m
    R = _rate_vector(rate if rate is not None else problem.tension_rate, m, "rate")
    tau_rate = problem.tau_rate
    check_rate_bound(R, None, tau_rate)
    if R is not None and m == 0:
        raise SpecError("rate: the problem has no tendons; bound limits.tau_rate instead")
    lo, hi = problem.tension_box() if m else (np.zeros(0), np.zeros(0))
    t_d = problem.box.t_d
    fixed_start = not free_ends and problem.sdot_start == 0.0
    fixed_end = not free_ends and problem.sdot_end == 0.0
    t_start = t_end = np.zeros(m)
    if m:
        s_chk = np.linspace(0.0, 1.0, 201)
        t_static = static_tensions(problem, s_chk)
        excess = np.nan_to_num(np.maximum(t_static - hi, lo - t_static), nan=np.inf)
        k, j = np.unravel_index(np.argmax(excess), excess.shape)
        if excess[k, j] > TOL_REL * float(np.max(problem.model.t_max)):
            side = "above" if t_static[k, j] > hi[j] else "below"
            raise InfeasibleError(
                f"tendon {problem.model.tendon_names[j]} cannot hold the robot still at s = {s_chk[k]:.4g}: "
                f"its static tension {t_static[k, j]:.4g} N is {side} the box [{lo[j]:.4g}, {hi[j]:.4g}] N "
                f"(margin {problem.margin:g}); no rate bound can be met while moving", s=float(s_chk[k]))
        t_start, t_end = t_static[0], t_static[-1]
    return Setup(problem, R, tau_rate, free_ends, lo, hi, t_d, fixed_start, fixed_end, t_start, t_end)


def rate_scale(setup: Setup, bang_bang_duration: float) -> float:
    """R_0 = max_j (hi_j - lo_j) / T_bb [N/s]: the rate that swings a tension over its whole
    (margin-shrunk) range once in the bang-bang time. A rest-to-rest motion that can be held
    still meets every R > 0 (move slowly enough), so there is no smallest feasible bound; R_0 is
    the scale against which "large" and "small" bounds are measured (docs/smoothing.md). Every
    full-range tension swing costs about range / (2 R) of time, i.e. T_bb R_0 / (2 R): at
    R = 100 R_0, 0.5 % of T_bb per swing."""
    if not setup.m or not np.isfinite(bang_bang_duration) or bang_bang_duration <= 0:
        return float("nan")
    return float(np.max(setup.hi - setup.lo) / bang_bang_duration)


# mumps_pivot_order 0 (AMD): the KKT systems here (a few dozen variables, thousands of
# inequality rows) factor 2-3x faster than with MUMPS' automatic choice (measured).
# max_wall_time: every IPOPT call ends within MAX_WALL_S (issue 29: a smooth that never ends);
# a solve that hits it returns failed with IPOPT's reason, the tendon and the s (``worst_point``)
MAX_WALL_S = 300.0
IPOPT_OPTIONS = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10,
                 "ipopt.acceptable_tol": 1e-7, "ipopt.max_iter": 1000, "ipopt.mu_strategy": "adaptive",
                 "ipopt.mumps_pivot_order": 0, "ipopt.max_wall_time": MAX_WALL_S}
# No MUMPS row/column scaling, for the spline NLP (its rows are scaled to O(1) already): the
# same iterates and durations to ~1e-15 on the default problem and Plant 1 at R = 1000, 3000,
# and its solves about 1.6x faster (measured). Not for the time grid: there it takes 2-4x more
# iterations (Plant 1, R = 3000: 71 -> 253 at N = 100).
MUMPS_UNSCALED = {"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0}
# a re-solve after a local tightening starts from the previous primal-dual point
IPOPT_WARM = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-7, "ipopt.warm_start_bound_push": 1e-8,
              "ipopt.warm_start_mult_bound_push": 1e-8, "ipopt.warm_start_slack_bound_push": 1e-8}


class ConstraintList:
    """lo <= g(x, p) <= hi rows for ca.nlpsol, collected with their bounds (no parallel lists)."""

    def __init__(self):
        self._rows: list = []

    def add(self, expr, lo, hi) -> None:
        k = expr.numel()
        self._rows.append((ca.vec(expr), np.broadcast_to(np.asarray(lo, float), (k,)),
                           np.broadcast_to(np.asarray(hi, float), (k,))))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.concatenate([r[1] for r in self._rows]), np.concatenate([r[2] for r in self._rows])

    def solver(self, name: str, x, p, f, options: dict | None = None) -> ca.Function:
        g = ca.vertcat(*[r[0] for r in self._rows])
        return ca.nlpsol(name, "ipopt", {"x": x, "p": p, "f": f, "g": g}, {**IPOPT_OPTIONS, **(options or {})})


def limit_rows(problem: Problem, c) -> tuple[np.ndarray, ...]:
    """Every active limit of the registry (tot.constraints.limits.LIMITS) as rows
    lo <= P a + Q b + R <= hi (``Limit.scaled``) on the path coefficients c at N points:
    P, Q, R (N, k), lo, hi (k,), stacked over the limits (k = 0 without any)."""
    parts = [r for r in (lim.scaled(problem, c) for lim in active_limits(problem)) if r is not None]
    if not parts:
        N = len(c.qs)
        return np.zeros((N, 0)), np.zeros((N, 0)), np.zeros((N, 0)), np.zeros(0), np.zeros(0)
    return tuple(np.hstack([p[i] for p in parts]) for i in range(3)) + \
        tuple(np.concatenate([p[i] for p in parts]) for i in (3, 4))


def limit_excess(rows, a, b) -> np.ndarray:
    """How far each row of ``limit_rows`` lies outside [lo, hi] at numeric a, b (N,): (N, k)."""
    P, Q, R, lo, hi = rows
    x = P * a[:, None] + Q * b[:, None] + R
    return np.maximum(x - hi, lo - x)


def add_limit_rows(g: ConstraintList, rows, a, b, margin, coeffs=None) -> None:
    """Add the rows of ``limit_rows`` for symbolic a, b (N, 1), each tightened by margin(k) >= 0
    (symbolic, in the row's units: hi - margin, lo + margin). ``coeffs``: P, Q, R as they enter
    the NLP (e.g. interpolated at symbolic s; default: the numeric rows); all-zero coefficients
    are left out (no structural zeros in the Jacobian)."""
    P, Q, R, lo, hi = rows
    coeffs = coeffs or tuple(ca.DM(X) for X in (P, Q, R))
    for k in range(len(lo)):
        terms = [Xs[:, k] * v for X, Xs, v in zip((P, Q, R), coeffs, (a, b, 1)) if np.any(X[:, k])]
        if not terms:
            continue
        expr = sum(terms[1:], terms[0])
        if np.isfinite(lo[k]) and np.isfinite(hi[k]):
            mid, half = 0.5 * (hi[k] + lo[k]), 0.5 * (hi[k] - lo[k])
            g.add((expr - mid if mid else expr) / (half - margin(k)), -1, 1)
        elif np.isfinite(hi[k]):
            g.add(expr + margin(k), -np.inf, hi[k])
        else:
            g.add(expr - margin(k), lo[k], np.inf)


@dataclass
class SmoothState:
    """Samples in increasing time: s, sdot, a, j (N,), z, zdot = dz/dt (N, m) (z = t_d, zdot = 0
    for least squares)."""

    time: np.ndarray
    s: np.ndarray
    sdot: np.ndarray
    a: np.ndarray
    j: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    extra: dict = field(default_factory=dict)


def evaluate(setup: Setup, traj: SmoothState):
    """Tensions, rates (eq. 9), tau and its rate, q, qdot, qddot at the samples."""
    problem = setup.problem
    rc = rate_coeffs(problem, traj.s)
    b = traj.sdot ** 2
    out = {"rc": rc, "tau": rc.tau(traj.a, b), "tau_rate": rc.tau_rates(traj.sdot, traj.a, traj.j)}
    if setup.m:
        out["t"] = rc.tensions(traj.a, b, traj.z)
        out["t_rate"] = rc.tension_rates(traj.sdot, traj.a, traj.j, traj.z, traj.zdot)
    out["q"] = rc.q
    out["qdot"] = rc.qs * traj.sdot[:, None]
    out["qddot"] = rc.qs * traj.a[:, None] + rc.qss * b[:, None]
    return out


def certify_smooth(setup: Setup, traj: SmoothState) -> Certificate:
    """Check a densely resampled trajectory independently of the formulation's NLP: tau by the
    model's inverse dynamics (not the path coefficients), least-squares tensions by
    ``allocation.least_squares_batch``, free tensions checked for G t = tau; rates by eq. 9 and
    by finite differences of t(time). The bang-bang certificate's residuals (tension, allocation,
    limits, boundary) plus the end tensions and the rate residual: |tdot_j| / R_j and
    |taudot_i| / tau_rate_i on a resampling 10x denser than the evaluation grid (<= 1 + 1e-6);
    reported beside them, the same rates by finite differences of t(time) and the continuity of
    t and tdot."""
    problem, model = setup.problem, setup.problem.model
    ev = evaluate(setup, traj)
    tau_id, G = model.mapped("inverse_dynamics", len(traj.s))(ev["q"].T, ev["qdot"].T, ev["qddot"].T)
    tau_id, G = np.asarray(tau_id).T, model.unstack_G(G, len(traj.s))
    cert = Certificate(samples=len(traj.s), tolerance=TOL_REL)
    scale = float(np.max(model.t_max)) if setup.m else 1.0
    checks = []
    if setup.m:
        t = ev["t"]
        if setup.free_allocation:
            resid = float(np.max(np.abs(np.einsum("knm,km->kn", G, t) - tau_id)))
        else:
            t_ls = alloc.least_squares_batch(G, tau_id, model.t_min, model.t_max)
            resid = float(np.max(np.abs(t_ls - t)))  # the eq. 9 tensions are the allocation's
            t = t_ls
        excess = np.nan_to_num(np.maximum(t - setup.hi, setup.lo - t), nan=np.inf)
        k, j = np.unravel_index(np.argmax(excess), excess.shape)
        cert.max_violation = max(float(excess[k, j]), 0.0)
        cert.max_violation_rel = cert.max_violation / scale
        if cert.max_violation > 0:
            cert.worst_s, cert.worst_tendon = float(traj.s[k]), model.tendon_names[j]
        cert.max_residual = resid
        checks.append(Residual("tension", "max_k,j max(t_j - hi_j, lo_j - t_j) / max t_max", cert.max_violation_rel,
                               TOL_REL, s=cert.worst_s, tendon=cert.worst_tendon))
        checks.append(Residual("allocation", "|G t - tau|_inf (tau by inverse dynamics)" if setup.free_allocation
                               else "|t_ls - t|_inf (t_ls: least squares of tau by inverse dynamics)", resid,
                               1e-6 * max(1.0, float(np.max(np.abs(tau_id))))))
        # continuity: no jump between neighbours beyond what the rates explain
        dt = np.diff(traj.time)[:, None]
        predicted = 0.5 * (ev["t_rate"][1:] + ev["t_rate"][:-1]) * dt
        cert.tension_jump = float(np.max(np.abs(np.diff(ev["t"], axis=0) - predicted)))
        if setup.rate is not None:
            cert.rate_jump = float(np.max(np.abs(np.diff(ev["t_rate"], axis=0)) / setup.rate))
        ends = []
        if setup.fixed_start:
            ends.append(np.max(np.abs(ev["t"][0] - setup.t_start)))
        if setup.fixed_end:
            ends.append(np.max(np.abs(ev["t"][-1] - setup.t_end)))
        cert.end_tension_error = float(max(ends)) if ends else 0.0
        checks.append(Residual("end_tensions", "|t - static allocation|_inf at the fixed ends",
                               cert.end_tension_error, 1e-6 * scale))
    rel, where = [], []
    if setup.rate is not None:
        r = np.abs(ev["t_rate"]) / setup.rate
        rel.append(r)
        where += [model.tendon_names[j] for j in range(setup.m)]
        fd = np.diff(ev["t"], axis=0) / np.diff(traj.time)[:, None]
        mid = 0.5 * (ev["t_rate"][1:] + ev["t_rate"][:-1])
        cert.rate_fd_error = float(np.max(np.abs(fd - mid) / setup.rate))
    if setup.tau_rate is not None:
        rel.append(np.abs(ev["tau_rate"]) / setup.tau_rate)
        where += [f"tau[{i}]" for i in range(model.n)]
    allr = np.hstack(rel)
    k, j = np.unravel_index(np.argmax(allr), allr.shape)
    cert.max_rate = float(allr[k, j])
    cert.worst_rate_s, cert.worst_rate_tendon = float(traj.s[k]), where[j]
    checks.append(Residual("rate", "max_k,j |tdot_j| / R_j, |taudot_i| / tau_rate_i (eq. 9)", cert.max_rate,
                           1 + TOL_REL, s=cert.worst_rate_s, tendon=cert.worst_rate_tendon))
    x = Recomputed(ev["q"], ev["qdot"], ev["qddot"], tau_id, G)
    cert.limit_violation = max([0.0] + [lim.excess(problem, x) for lim in active_limits(problem)])
    cert.sdot_start, cert.sdot_end = float(traj.sdot[0]), float(traj.sdot[-1])
    cert.boundary_error = max(abs(cert.sdot_start - problem.sdot_start), abs(cert.sdot_end - problem.sdot_end),
                              abs(traj.s[0]), abs(traj.s[-1] - 1.0))
    checks.append(Residual("limits", "max_k,limit +-x / cap - 1 (Limit.excess)", cert.limit_violation, TOL_REL))
    checks.append(Residual("boundary", "max(|sdot(0) - sdot_start|, |sdot(T) - sdot_end|, |s(0)|, |s(T) - 1|)",
                           cert.boundary_error, 1e-6))
    cert.residuals = checks
    cert.decide()
    return cert


def build_result(setup: Setup, solver: str, grid: int, out: SmoothState, dense: SmoothState,
                 reference: Result | None, elapsed: float, extra: dict) -> Result:
    """The Result: samples of ``out`` (the contract's s, sdot, sddot per segment, time, q, qdot,
    qddot, tensions, saturation; tension rates and jerk in extra) and the certificate of ``dense``."""
    problem = setup.problem
    ev = evaluate(setup, out)
    a_seg = 0.5 * (out.a[1:] + out.a[:-1])
    res = Result(solver, problem.allocation, grid, Status.OPTIMAL, solve_time_s=elapsed,
                 duration=float(out.time[-1]), s=out.s, sdot=out.sdot, sddot=a_seg, sddot_end=a_seg.copy(), time=out.time,
                 q=ev["q"], qdot=ev["qdot"], qddot=ev["qddot"])
    if reference is not None and reference.mvc.size:
        res.mvc = np.interp(out.s, reference.s, reference.mvc)
    if setup.m:
        res.tensions = ev["t"]
        res.saturation = problem.box.saturation(ev["t"])
    cert = certify_smooth(setup, dense)
    res.certificate = cert
    res.extra = {"method": extra.pop("method"), "max_rate": cert.max_rate, "max_violation": cert.max_violation,
                 "bang_bang_duration": float(reference.duration) if reference is not None else float("nan"),
                 "tension_rates": ev.get("t_rate", np.zeros((len(out.s), 0))), "tau_rates": ev["tau_rate"],
                 "jerk": out.j, "sddot_nodes": out.a, "z_nodes": out.z,
                 "rate_bound": setup.rate.tolist() if setup.rate is not None else None,
                 "tau_rate_bound": setup.tau_rate.tolist() if setup.tau_rate is not None else None,
                 "free_ends": setup.free_ends, **extra}
    if not cert.ok:
        res.message = (f"certificate failed: tension violation {cert.max_violation:.3g} N at s = {cert.worst_s} "
                       f"(tendon {cert.worst_tendon}); worst rate {cert.max_rate:.6g} R at s = {cert.worst_rate_s:.4g} "
                       f"({cert.worst_rate_tendon}); limit excess {cert.limit_violation:.3g}; "
                       f"boundary error {cert.boundary_error:.3g}; end tensions off by {cert.end_tension_error:.3g} N")
    return res


def failed(problem: Problem, solver: str, grid: int, status: Status, message: str, elapsed: float,
           s: float | None = None) -> Result:
    return Result(solver, problem.allocation, grid, status, message=message, fail_s=s, solve_time_s=elapsed)


def worst_point(setup: Setup, traj: SmoothState) -> tuple[str, float, str]:
    """Where a (failed) iterate is furthest outside its bounds: (tendon or tau[i], s, what)."""
    ev = evaluate(setup, traj)
    cand = []
    names = setup.problem.model.tendon_names
    if setup.m:
        half = 0.5 * (setup.hi - setup.lo)
        ex = np.maximum(ev["t"] - setup.hi, setup.lo - ev["t"]) / half
        k, j = np.unravel_index(np.argmax(ex), ex.shape)
        cand.append((float(ex[k, j]), names[j], float(traj.s[k]), "tension box"))
    if setup.rate is not None:
        ex = np.abs(ev["t_rate"]) / setup.rate - 1
        k, j = np.unravel_index(np.argmax(ex), ex.shape)
        cand.append((float(ex[k, j]), names[j], float(traj.s[k]), "tension rate"))
    if setup.tau_rate is not None:
        ex = np.abs(ev["tau_rate"]) / setup.tau_rate - 1
        k, j = np.unravel_index(np.argmax(ex), ex.shape)
        cand.append((float(ex[k, j]), f"tau[{j}]", float(traj.s[k]), "torque rate"))
    if not cand:
        raise TotError("nothing to bound")
    _, name, s, what = max(cand)
    return name, s, what
