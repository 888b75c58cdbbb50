"""toppra as an external cross-check: the same problem posed through toppra's own API.

Nothing of tot's path dynamics (m_s, c_s, g_s) or canonical rows is handed to toppra; it gets

    path        ``_GeometricPath``: problem.path wrapped as a toppra AbstractGeometricPath
                (exact: q, q', q'' are tot's own spline / expression, no resampling)
    dynamics    inv_dyn(q, qdot, qddot) = M qddot + V qdot + g, the model's inverse dynamics;
                toppra derives a(s), b(s), c(s) itself by evaluating it along the path
    tendons     SecondOrderConstraint: w = inv_dyn(...) must satisfy F(q) w <= h(q) with
      free / minmax   F, h = the facets of the zonotope Z(q) = G(q) [lo, hi]^m:
                      nu . tau <= nu . G t_c + sum_j |nu . G_j| r_j, nu orthogonal to n-1
                      columns of G (up to 2 C(m, n-1) rows; minmax is feasible exactly where
                      free is, so both share them)
      least_squares   t = G_pinv tau + (I - G_pinv G) t_d in [lo, hi] (2m rows, Corollary 2)
    limits      JointVelocityConstraint, JointAccelerationConstraint, JointTorqueConstraint

All second-order constraints use toppra's Interpolation scheme: stage k also enforces the
constraint at s_k+1 with the same a_k, so the returned piecewise-constant-acceleration profile
is feasible at both ends of every segment (toppra's Collocation scheme errs low and violates
the limits at s = 1; notes/algorithms.md). The solver wrapper is seidel (toppra's fastest).
The returned Profile (b = sdot^2, a = sddot) is certified by tot.certify, which recomputes the
tensions from the model.

toppra shrinks every forward step by max(1e-8, 1e-4 relative), so its duration is biased high by
a few 1e-5 and grows with N; compare to it with that in mind.
"""
from __future__ import annotations

import time

import numpy as np

from ..constraints import FACET_LIMIT, FacetLimitError, check_rank_G, facet_count, tension_rows
from ..constraints.rows import flat_width
from ..feasibility import rank_scale
from ..constraints.limits import active_limits
from ..errors import InfeasibleError, TotError
from ..problem import Problem
from .base import Profile, Solver, register

MEMORY_LIMIT_BYTES = 1 << 30  # F arrays toppra would hold: (N+1) x rows x n doubles (x2: interpolation)


def _toppra():
    """Import toppra lazily (the registry checks availability with find_spec)."""
    import toppra
    import toppra.algorithm
    import toppra.constraint
    import toppra.interpolator

    return toppra


def _geometric_path_class():
    ta = _toppra()

    class GeometricPath(ta.interpolator.AbstractGeometricPath):
        """tot's path q(s), s in [0, 1], as a toppra geometric path (exact, no resampling)."""

        def __init__(self, path):
            super().__init__()
            self._path = path
            self._dof = int(path.n)
            self._cache: dict[tuple[int, bytes], np.ndarray] = {}  # toppra re-evaluates the grid often

        def __call__(self, path_positions, order=0):
            if order not in (0, 1, 2):
                raise ValueError(f"invalid order {order}")
            scalar = np.ndim(path_positions) == 0
            ss = np.atleast_1d(np.asarray(path_positions, dtype=float))
            key = (order, ss.tobytes())
            out = self._cache.get(key)
            if out is None:
                if len(self._cache) > 16:
                    self._cache.clear()
                out = self._cache[key] = self._path(ss, order)
                out.setflags(write=False)
            return out[0] if scalar else out

        @property
        def dof(self):
            return self._dof

        @property
        def path_interval(self):
            return np.array([0.0, 1.0])

    return GeometricPath


class _RowTable:
    """F(q), h(q) of the tendon constraint, keyed by q.

    toppra calls F and h once per grid point, on q = path(gridpoints). Computing the facets one
    q at a time costs a Python loop over C(m, n-1) subsets per point, so the rows of the whole
    grid are computed in one batch up front and looked up by the bytes of q; any other q is
    computed on the spot. Either way F, h are functions of q alone, built from G(q)."""

    def __init__(self, problem: Problem, mode: str, q_grid: np.ndarray):
        self.problem = problem
        self.mode = mode
        self.lo, self.hi = problem.tension_box()
        self.n, self.m = problem.model.n, problem.model.m
        self.keep = None
        scale = rank_scale(problem)  # the rank-drop rows as tot.constraints.canonical's (one width)
        self.flat = (0, None) if scale is None else (flat_width(self.n, self.m, self.mode != "least_squares"), scale)
        F, h = self._rows(q_grid, first=True)
        self._table = {q.tobytes(): (Fk, hk) for q, Fk, hk in zip(q_grid, F, h)}

    def _rows(self, q: np.ndarray, first: bool = False):
        G = self.problem.model.G_batch(q)
        bad = ~np.all(np.isfinite(G), axis=(1, 2))
        if np.any(bad):
            # toppra probes F(0) for its shape; a configuration off the path may have
            # coincident nodes (tendon direction undefined). Those rows are inert (0 <= 1).
            G = np.where(bad[:, None, None], 0.0, G)
        F, h = self._finite_rows(G, first)
        F[bad], h[bad] = 0.0, 1.0
        return F, h

    def _finite_rows(self, G: np.ndarray, first: bool):
        F, h = tension_rows(G, self.lo, self.hi, self.mode, *self.flat)
        if self.mode == "least_squares":
            return F, h
        if first:  # drop the facets of subsets degenerate all along the path
            self.keep = np.any(np.abs(F) > 0, axis=(0, 2))
        return F[:, self.keep], h[:, self.keep]

    def _lookup(self, q):
        q = np.ascontiguousarray(q, dtype=float)
        hit = self._table.get(q.tobytes())
        if hit is None:
            F, h = self._rows(q[None, :])
            hit = self._table[q.tobytes()] = (F[0], h[0])
        return hit

    def F(self, q):
        return self._lookup(q)[0]

    def h(self, q):
        return self._lookup(q)[1]


class _InverseDynamics:
    """inv_dyn(q, qdot, qddot) = M(q) qddot + V(q, qdot) qdot + g(q), the model's inverse dynamics.

    toppra calls it once per grid point and argument pattern (q, 0, 0), (q, 0, q'),
    (q, q', q''); one CasADi call costs ~20 us from Python, so ``prime`` evaluates those
    patterns on the grid in one mapped call and the per-point calls are looked up by the bytes
    of their arguments (any other argument is evaluated on the spot)."""

    def __init__(self, model):
        self.fn = model.inverse_dynamics
        self.n = model.n
        self._table: dict[bytes, np.ndarray] = {}

    @staticmethod
    def _key(q, qdot, qddot) -> bytes:
        return b"".join(np.ascontiguousarray(x, dtype=float).tobytes() for x in (q, qdot, qddot))

    def prime(self, q: np.ndarray, qs: np.ndarray, qss: np.ndarray) -> None:
        N, z = len(q), np.zeros_like(q)
        fn = self.fn.map(3 * N)
        args = [np.concatenate(x).T for x in ((q, q, q), (z, z, qs), (z, qs, qss))]
        tau = np.asarray(fn(*args)[0]).T  # (3N, n)
        for k, (qk, vk, ak) in enumerate(zip(*(np.concatenate(x) for x in ((q, q, q), (z, z, qs), (z, qs, qss))))):
            self._table[self._key(qk, vk, ak)] = tau[k]

    def __call__(self, q, qdot, qddot) -> np.ndarray:
        key = self._key(q, qdot, qddot)
        w = self._table.get(key)
        if w is None:
            w = np.asarray(self.fn(q, qdot, qddot)[0]).ravel()
        return w


@register
class ToppraSolver(Solver):
    """TOPP-RA (Pham & Pham 2018) through the toppra library, as an independent cross-check."""

    name = "toppra"
    requires = ("toppra",)
    # toppra enforces constraints at its gridpoints only; between them its trajectory may exceed
    # a bound by O(ds^2). Its certificate is reported, but a failure there is not tot's error.
    external = True

    def constraints(self, problem: Problem, gridpoints: np.ndarray, path=None) -> list:
        """toppra constraint objects for the problem (tendons, then joint limits); ``path`` is
        the geometric path they will be evaluated on (default: problem.path)."""
        ta = _toppra()
        tc = ta.constraint
        interp = tc.DiscretizationType.Interpolation
        model = problem.model
        n, m = model.n, model.m
        out = []

        inv_dyn = _InverseDynamics(model)
        path = path if path is not None else problem.require_path()
        if problem.has_tendons or problem.tau_max is not None:
            inv_dyn.prime(path(gridpoints, 0), path(gridpoints, 1), path(gridpoints, 2))

        if problem.has_tendons:
            mode = problem.allocation
            q_grid = path(gridpoints, 0)
            check_rank_G(problem.model.G_batch(q_grid), gridpoints, who="toppra: ",
                         coeffs=lambda idx: problem.coeffs(gridpoints[idx]))
            if mode in ("free", "minmax"):
                F = facet_count(m, n)
                mem = 2 * len(gridpoints) * F * n * 8
                if F > FACET_LIMIT or mem > MEMORY_LIMIT_BYTES:
                    raise FacetLimitError(
                        f"toppra: allocation {mode!r} is out of the toppra adapter's reach for "
                        f"{problem.name}: the tension zonotope (n = {n}, m = {m}) has up to {F:.4g} "
                        f"facets (2 C({m}, {n - 1})), which toppra would need as explicit rows "
                        f"(limit {FACET_LIMIT} facets, {MEMORY_LIMIT_BYTES >> 20} MiB); "
                        "use allocation least_squares (2m rows) or the collocation solver")
            table = _RowTable(problem, mode, q_grid)
            out.append(tc.SecondOrderConstraint(inv_dyn, table.F, table.h, n, discretization_scheme=interp))
        for limit in active_limits(problem):
            con = limit.toppra(problem, tc, inv_dyn, interp)
            if con is None:
                raise FacetLimitError(f"toppra: the {limit.name} limit has no toppra form")
            out.append(con)
        if not out:
            raise TotError(f"{problem.name}: no constraints (no tendons and no limits): the minimum time is zero")
        return out

    def instance(self, problem: Problem, grid: int, solver_wrapper: str = "seidel"):
        """The toppra.algorithm.TOPPRA instance on the grid solvers' gridpoints (grid uniform
        segments, rank drops of G as nodes: tot.constraints.discretization.grid_nodes)."""
        from ..constraints.discretization import grid_nodes

        ta = _toppra()
        path = _geometric_path_class()(problem.require_path())
        gridpoints = grid_nodes(problem, int(grid))
        constraints = self.constraints(problem, gridpoints, path)
        return ta.algorithm.TOPPRA(constraints, path, gridpoints=gridpoints,
                                   solver_wrapper=solver_wrapper, parametrizer="ParametrizeConstAccel")

    def profile(self, problem: Problem, grid: int, solver_wrapper: str = "seidel", **_):
        ta = _toppra()
        codes = ta.algorithm.ParameterizationReturnCode
        t0 = time.perf_counter()
        inst = self.instance(problem, grid, solver_wrapper)
        t1 = time.perf_counter()
        sd_start, sd_end = _free_ends(problem, inst)
        sdd, sd, _v, K = inst.compute_parameterization(sd_start, sd_end, return_data=True)
        t2 = time.perf_counter()
        s = inst.gridpoints
        code = inst.problem_data.return_code
        if code == codes.FailUncontrollable:
            err = _uncontrollable(problem, s, K)
            from .stages import first_infeasible

            where = first_infeasible(problem, len(s) - 1)
            if where is not None:  # the first s (tot's forward sweep), not where the backward pass stopped
                raise InfeasibleError(f"toppra: not controllable (FailUncontrollable); {where[1]}", s=where[0])
            raise err
        if code != codes.Ok or sd is None or np.any(~np.isfinite(sd)):
            raise TotError(f"toppra: parameterization failed ({code.name}: {code.value})")
        return Profile(s, sd**2, a=sdd, toppra_return_code=code.name, toppra_setup_s=t1 - t0,
                       toppra_solve_s=t2 - t1, toppra_solver_wrapper=solver_wrapper)


def _free_ends(problem: Problem, inst) -> tuple[float, float]:
    """toppra's (sd_start, sd_end); at an end at rest (q' = 0: tot.solvers.base.end_sets) sdot is
    free: the controllable sets are computed from the end set [0, MVC(1)] (toppra's own
    ``compute_controllable_sets(sdmin, sdmax)``, kept for ``compute_parameterization``) and the
    start is the largest controllable sdot."""
    from ..constraints import canonical, mvc
    from .base import end_sets

    (b0, b0_hi), (b1, b1_hi) = end_sets(problem)
    if b0_hi == b0 and b1_hi == b1:
        return problem.sdot_start, problem.sdot_end
    b1_hi = min(b1_hi, float(mvc(canonical(problem, problem.coeffs(np.array([1.0]))))[0]))
    K = inst.compute_controllable_sets(np.sqrt(b1), np.sqrt(max(b1_hi, b1)))
    inst.compute_controllable_sets = lambda *_: K  # compute_parameterization(sd, sd_end) asks again
    ok = not np.isnan(K).any()
    return (float(np.sqrt(K[0, 1])) if ok and b0_hi > b0 else problem.sdot_start), 0.0


def _uncontrollable(problem: Problem, s: np.ndarray, K) -> InfeasibleError:
    """Where toppra's backward pass found the controllable set empty (K is NaN from there on),
    or s = 0 when the start velocity lies outside the controllable set K_0."""
    if K is not None and np.any(np.isnan(K)):
        k = int(np.max(np.nonzero(np.isnan(K).any(axis=1))[0]))
        return InfeasibleError(f"toppra: not controllable (FailUncontrollable): the controllable set is "
                               f"empty at s = {s[k]:.6g} (backward pass from s = 1); no admissible "
                               "tensions / limits there", s=float(s[k]))
    lo_b, hi_b = (float("nan"), float("nan")) if K is None else (K[0, 0], K[0, 1])
    return InfeasibleError(f"toppra: not controllable (FailUncontrollable): the start speed sdot = "
                           f"{problem.sdot_start:.6g} is outside the controllable set "
                           f"sdot^2 in [{lo_b:.6g}, {hi_b:.6g}] at s = 0", s=0.0)
