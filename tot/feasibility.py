"""One feasibility pre-check that runs before any solver (``Solver.solve``).

It tests conditions every admissible motion needs, each exactly (no discretization of the
motion), and names the first s where one fails, the tendon and the number:

    rank      where G(q(s)) drops row rank (a fine table, local minima of the smallest singular
              value refined between its points: a link passing through a configuration where G
              vanishes between two grid points is found), the path must not need a generalized
              force the tendons cannot produce there: some a and b >= 0 with tau = m_s a +
              c_s b + g_s in the range of G (coasting through with a = 0, say); else the error
              names s and the direction u in the left null space of G;
    motion    at every table point some b = sdot^2 >= 0 is admissible (the MVC exists);
    start     (s = 0, sdot_start) is admissible; from rest the largest path acceleration is
              positive (else the path cannot start: gravity wins, or the tendons only push back);
    end       (s = 1, sdot_end) is admissible; to come to rest the largest deceleration is
              negative (pulley tendons wound the same way can accelerate but never decelerate).

The static holding saturation S(s) (the least S of tensions that hold the path at rest,
against the margin delta) is computed along the path: it is reported with a failing start or
end (unless a joint's tendons cannot push it both ways there, tot.model.diagnose: then that
structural cause is named instead of a saturation figure), and ``Diagnosis.static`` gives the
first s where S > delta, which the solvers add to an infeasibility they find later. Holding at rest mid-path is not required (a motion may pass
such a point with speed), so that alone is not an error.
"""
from __future__ import annotations

import numpy as np

from .allocation.highs import linprog_highs  # noqa: F401 - its former home: importable from here too
from .errors import InfeasibleError
from .problem import Problem
from .rank import RANK_TOL, TABLE, _drops, rank_drops, rank_scale  # noqa: F401 - the same

STATIC_TABLE = 400  # points of the static-holding profile (computed only for a diagnosis)


class Diagnosis:
    """What the pre-check knows beyond its verdict; ``static`` (computed on first use, for an
    infeasibility found later) names the first s where holding at rest needs S > delta."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self._static: str | None = None

    @property
    def static(self) -> str:
        if self._static is None:
            self._static = ""
            p = self.problem
            if p.has_tendons:
                s = np.linspace(0.0, 1.0, STATIC_TABLE + 1)
                c = p.coeffs(s)
                S, tendon = static_saturation(p, c.G, c.g_s)
                over = S > p.margin * (1 + 1e-9) + 1e-12
                if np.any(over):
                    k = int(np.argmax(over))
                    note = structural_note(p, c.G[k])
                    self._static = (f"the tendons cannot hold the path at rest from s = {s[k]:.6g}: {note}" if note else
                                    f"the tendons cannot hold the path at rest from s = {s[k]:.6g} (static "
                                    f"saturation S = {S[k]:.4g} > delta = {p.margin:g}, tendon {tendon[k]})")
        return self._static


def precheck(problem: Problem, table: int = TABLE) -> Diagnosis:
    """Raise InfeasibleError (with ``s``) where a necessary condition fails; else a Diagnosis.
    The verdict is kept on the (frozen) problem: ``tot solve --solver all`` checks once."""
    key = ("_precheck", table)
    cached = problem.__dict__.get(key[0])
    if cached is None or cached[0] != table:
        try:
            cached = (table, _precheck(problem, table))
        except InfeasibleError as err:
            cached = (table, err)
        object.__setattr__(problem, key[0], cached)
    if isinstance(cached[1], InfeasibleError):
        raise InfeasibleError(str(cached[1]), s=cached[1].s)
    return cached[1]


def _precheck(problem: Problem, table: int) -> Diagnosis:
    path = problem.require_path()
    s = np.linspace(0.0, 1.0, table + 1)
    knots = np.asarray(getattr(path, "knots", []), dtype=float)
    if knots.size:
        s = np.sort(np.concatenate([s, knots[(knots > 0) & (knots < 1)]]))
        s = s[np.r_[True, s[1:] != s[:-1]]]  # np.union1d (np.unique would import numpy.ma: start-up)
    c = problem.coeffs(s)
    diag = Diagnosis(problem)
    if problem.has_tendons:
        check_rank_refined(problem, c)

    def holding(k: int) -> str:
        if not problem.has_tendons:
            return ""
        note = structural_note(problem, c.G[k])
        if note:
            return f"; {note}"
        S, tendon = static_saturation(problem, c.G[[k]], c.g_s[[k]])
        return (f"; holding it at rest there needs static saturation S = {S[0]:.4g} "
                f"({'>' if S[0] > problem.margin * (1 + 1e-9) else '<='} delta = {problem.margin:g}, tendon {tendon[0]})")

    _check_motion(problem, c, holding)
    b0, b1 = problem.sdot_start ** 2, problem.sdot_end ** 2
    from .path.paths import rest_ends

    rest = rest_ends(problem.path) if problem.path is not None else (False, False)
    for k, sk, b, name in ((0, 0.0, b0, "sdot_start"), (-1, 1.0, b1, "sdot_end")):
        if rest[k] or clearly_admissible(problem, sk, b, start=k == 0):  # at rest: sdot free there
            continue  # the LP below could only agree (and its numbers only enter the messages)
        f, g, t_f, t_g = accel_range(problem, sk, b)
        speed = problem.sdot_start if k == 0 else problem.sdot_end
        if f > g:
            raise InfeasibleError(f"{name} = {speed:g} is not admissible at s = {sk:g}: no tensions / limits "
                                  f"allow that path speed there" + (holding(k) if b == 0 else ""), s=sk)
        tol = 1e-9 * max([abs(x) for x in (f, g) if np.isfinite(x)] + [1e-300])
        if k == 0 and b == 0 and g <= tol:
            raise InfeasibleError(f"the path cannot start from rest at s = 0: the largest path acceleration "
                                  f"there is {g:.4g} (<= 0){_at_bounds(problem, t_g)}" + holding(0), s=0.0)
        if k == -1 and b == 0 and f >= -tol:
            raise InfeasibleError(f"the path cannot come to rest at s = 1: the tendons cannot decelerate it "
                                  f"there (the least path acceleration is {max(f, 0.0):.4g} >= 0){_at_bounds(problem, t_f)}"
                                  + holding(-1),
                                  s=1.0)
    return diag


def structural_note(problem: Problem, G: np.ndarray) -> str:
    """'' or why a joint cannot be pushed both ways at G (tot.model.diagnose)."""
    from .model.diagnose import structural_note as note

    return note(problem.model, G, problem.margin)


def structural_error(problem: Problem) -> InfeasibleError | None:
    """The pre-check's InfeasibleError when it names a structural cause (a joint whose tendons
    cannot push it both ways where the path fails), else None: ``tot saturation`` reports it
    instead of a map, with the same s as ``tot solve``."""
    try:
        precheck(problem)
    except InfeasibleError as err:
        if err.s is not None and structural_note(problem, problem.coeffs(np.array([err.s])).G[0]):
            return err
    return None


def check_rank_refined(problem: Problem, c) -> None:
    """Find the points where sigma_min(G) <= RANK_TOL * (largest sigma_max on the path), the local
    minima of sigma_min between the table points c.s refined, and judge each by what the path
    needs there (tot.constraints.rows.need_outside_range): InfeasibleError at the first where
    tau cannot lie in the range of G for any a and b >= 0."""
    from .constraints.rows import need_outside_range, path_scale

    hits, sigma = _drops(problem, c.s, c.G)
    object.__setattr__(problem, "_rank_drops", (hits, sigma))
    if not hits:
        return
    scales = path_scale(c)
    for x in sorted(hits):
        msg = need_outside_range(problem.coeffs(np.array([x])), scales)
        if msg:
            raise InfeasibleError(msg, s=x)


def static_saturation(problem: Problem, G: np.ndarray, g_s: np.ndarray):
    """S (N,) of the tensions that hold the path at rest (tau = g), by the allocation mode (the
    least S over all t with G t = g for free / minmax), and the tendon at that S."""
    from .recompute import tensions_for

    t, S = tensions_for(problem, G, g_s)
    t_min, t_max = problem.model.t_min, problem.model.t_max
    sat = np.abs(2 * (t - 0.5 * (t_min + t_max)) / (t_max - t_min))
    names = problem.model.tendon_names
    return np.where(np.isfinite(S), S, np.inf), [names[j] for j in np.argmax(np.nan_to_num(sat, nan=np.inf), axis=1)]


def _check_motion(problem: Problem, c, holding) -> None:
    """At every table point some b >= 0 must be admissible (explicit rows; skipped where the
    zonotope has too many facets to list)."""
    from .constraints import FacetLimitError, canonical, mvc

    try:
        can = canonical(problem, c)
    except FacetLimitError:
        return
    b = mvc(can)
    if np.any(b < 0):
        k = int(np.argmax(b < 0))
        raise InfeasibleError(f"no admissible motion at s = {c.s[k]:.6g}, at any path speed" + holding(k),
                              s=float(c.s[k]))


CLEAR_MARGIN = 1e-6  # of clearly_admissible, far beyond HiGHS's feasibility tolerance (1e-7)


def clearly_admissible(problem: Problem, s: float, b: float, start: bool) -> bool:
    """Whether the end checks of the precheck pass at (s, b) beyond doubt, without an LP: for a
    plant without tendons the path acceleration a at (s, b) has joint rows A a <= r only, its
    range is [max r_i / A_i (A_i < 0), min r_i / A_i (A_i > 0)] (rows with A_i = 0: r_i >= 0),
    and True means that range is nonempty, and (at rest) reaches above 0 at the start / below 0
    at the end, each by CLEAR_MARGIN times its scale (in a and in every row). Anything else,
    tendons, or rows not finite: False, and accel_range decides by LP (HiGHS) as before. A `tot
    solve` of such a problem then needs no HiGHS (nor its import)."""
    if problem.has_tendons:
        return False
    from .constraints import canonical

    joint = canonical(problem, problem.coeffs(np.array([s])), tendons=False)
    if np.isfinite(joint.b_max[0]) and not b < joint.b_max[0] * (1 - CLEAR_MARGIN):
        return False
    A, r = joint.A[0], -(joint.B[0] * b + joint.C[0])
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(r))):
        return False
    zero, neg, pos = A == 0, A < 0, A > 0
    if np.any(r[zero] <= CLEAR_MARGIN * (1.0 + np.abs(r[zero]))):
        return False
    lo = float(np.max(r[neg] / A[neg])) if np.any(neg) else -np.inf
    hi = float(np.min(r[pos] / A[pos])) if np.any(pos) else np.inf
    scale = max([1.0] + [abs(x) for x in (lo, hi) if np.isfinite(x)])
    a_min = float(np.min(np.abs(A[~zero]))) if np.any(~zero) else 1.0
    margin = CLEAR_MARGIN * (scale + 1.0 / a_min)  # in a: CLEAR_MARGIN in the least steep row too
    if not hi - lo > margin:
        return False
    if b == 0 and start and not hi > margin:
        return False
    if b == 0 and not start and not lo < -margin:
        return False
    return True


def accel_range(problem: Problem, s: float, b: float):
    """(f, g): the least and largest path acceleration a at (s, b = sdot^2) over all admissible
    tensions (by LP, HiGHS), with the tensions at each; f > g where (s, b) is not admissible."""
    from .constraints import canonical, least_squares_tau_rows

    c = problem.coeffs(np.array([s]))
    joint = canonical(problem, c, tendons=False)
    if np.isfinite(joint.b_max[0]) and b > joint.b_max[0] * (1 + 1e-12):
        return np.inf, -np.inf, None, None
    A_ub = [joint.A[0][:, None]]
    b_ub = [-(joint.B[0] * b + joint.C[0])]
    m = problem.model.m
    lo, hi = problem.tension_box()
    A_eq = b_eq = None
    if problem.has_tendons and problem.allocation != "least_squares":
        nv = 1 + m
        A_ub = [np.hstack([A_ub[0], np.zeros((len(b_ub[0]), m))])]
        A_eq = np.hstack([-c.m_s[0][:, None], c.G[0]])
        b_eq = c.c_s[0] * b + c.g_s[0]
        bounds = [(None, None)] + list(zip(lo, hi))
    else:
        nv = 1
        bounds = [(None, None)]
        if problem.has_tendons:
            F, h = least_squares_tau_rows(c.G, lo, hi)
            A_ub.append((F[0] @ c.m_s[0])[:, None])
            b_ub.append(h[0] - F[0] @ (c.c_s[0] * b + c.g_s[0]))
    A_ub, b_ub = np.vstack(A_ub), np.concatenate(b_ub)
    if not len(b_ub):
        A_ub = b_ub = None
    out = []
    for sense in (1.0, -1.0):
        cost = np.zeros(nv)
        cost[0] = sense
        r = linprog_highs(cost, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds)
        if r.status == 2:
            return np.inf, -np.inf, None, None
        if r.status == 3:
            out.append((-sense * np.inf, None))
        elif r.status == 0:
            a = float(r.x[0])
            if nv > 1:
                t = r.x[1:]
            elif problem.has_tendons:
                F, h = least_squares_tau_rows(c.G, lo, hi)
                tau = c.m_s[0] * a + c.c_s[0] * b + c.g_s[0]
                t = np.linalg.pinv(c.G[0]) @ tau + (np.eye(m) - np.linalg.pinv(c.G[0]) @ c.G[0]) @ (0.5 * (lo + hi))
            else:
                t = None
            out.append((a, t))
        else:
            out.append((-sense * np.inf, None))
    (f, t_f), (g, t_g) = out
    return f, g, t_f, t_g


def _at_bounds(problem: Problem, t) -> str:
    """'; tendons t1, t2 at their bounds' for the tensions of an extreme acceleration."""
    if t is None or not problem.has_tendons:
        return ""
    lo, hi = problem.tension_box()
    tol = 1e-7 * (hi - lo)
    names = problem.model.tendon_names
    at_lo = [names[j] for j in range(len(t)) if t[j] <= lo[j] + tol[j]]
    at_hi = [names[j] for j in range(len(t)) if t[j] >= hi[j] - tol[j]]
    parts = []
    if at_lo:
        parts.append(f"{', '.join(at_lo[:4])}{' ...' if len(at_lo) > 4 else ''} at the lower bound")
    if at_hi:
        parts.append(f"{', '.join(at_hi[:4])}{' ...' if len(at_hi) > 4 else ''} at the upper bound")
    return f" with {'; '.join(parts)}" if parts else ""
