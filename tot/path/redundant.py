"""Redundant task paths: a node follows r(s) in d < n task coordinates.

The joint path is not fixed by r(s) alone; tot resolves the redundancy by one documented
rule, closed-loop minimum-norm joint velocity with a posture term (Liegeois' gradient
projection):

    q'(s) = J^+ (r_s(s) + lam (r(s) - r(q)))  +  k (I - J^+ J) (q_p - q),      J = dr/dq (d x n)

with J^+ = J^T (J J^T)^-1. The first term is the smallest joint motion that moves the node
along the path (the lam term removes numerical drift off r(s)); the second pulls the
configuration toward the posture q_p inside the null space of J, without moving the node.
q(0) is the configuration nearest to q_p that reaches r(0) (min ||q - q_p|| subject to
r(q) = r(0), by projected Newton steps from q_seed). q(s) is the solution of this ODE
(DOP853, rtol 1e-11; its dense output evaluated for all points at once, bit for bit scipy's
own evaluation: _Dop853Table); q' is the right-hand side at q(s) and q'' = (df/dq) q' + df/ds,
both by CasADi AD, so q' and q'' are exact for the q(s) that is returned.

Spec keys (``path: {type: task, ...}``): ``posture`` (n values, default q_seed) and
``posture_gain`` k [1/unit s] (default 1; 0 = pure minimum-norm velocity).
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from ..errors import TotError
from ..spec import SpecError
from .paths import Path, parse_expression

CLIK_GAIN = 50.0  # lam: drift correction toward r(s), per unit s


class RedundantTaskPath(Path):
    """q(s) for a task path with fewer task coordinates than joints (module docstring)."""

    COND_MAX = 1e6

    def __init__(self, model, node: str, exprs: list[str], q_seed, posture=None, gain: float = 1.0):
        if node not in model.node_names:
            raise SpecError(f"path.node: unknown node {node!r}")
        n, d = model.n, len(exprs)
        if d >= n:
            raise SpecError(f"path.r: {d} task coordinates for {n} joints is not redundant")
        if len(q_seed) != n:
            raise SpecError(f"path.q_seed: {len(q_seed)} values, expected {n}")
        posture = q_seed if posture is None else posture
        if len(posture) != n:
            raise SpecError(f"path.posture: {len(posture)} values, expected {n}")
        if not gain >= 0:
            raise SpecError(f"path.posture_gain: must be >= 0, got {gain}")
        self.n, self.d = n, d
        self.posture = np.asarray(posture, dtype=float)
        self.gain = float(gain)
        k = model.node_names.index(node)
        s = ca.SX.sym("s")
        q = ca.SX.sym("q", n)
        rt = ca.vertcat(*[parse_expression(e, s, f"path.r.{i}") for i, e in enumerate(exprs)])
        rt_s = ca.jacobian(rt, s)
        r = model.nodes(q)[:d, k]
        J = ca.jacobian(r, q)
        JJt = J @ J.T
        Jp = J.T @ ca.inv(JJt) if d <= 3 else J.T @ ca.solve(JJt, ca.SX.eye(d))
        N = ca.SX.eye(n) - Jp @ J
        qp = ca.DM(self.posture)
        f = Jp @ (rt_s + CLIK_GAIN * (rt - r)) + self.gain * (N @ (qp - q))
        f_q, f_s = ca.jacobian(f, q), ca.jacobian(f, s)
        self._f = ca.Function("f", [q, s], [f])
        self._fdf = ca.Function("fdf", [q, s], [f, f_q @ f + f_s])
        self._err = ca.Function("err", [q, s], [rt - r, J, Jp, N, ca.sqrt(ca.fabs(ca.det(JJt)))])
        q0 = self._start(np.asarray(q_seed, dtype=float), qp_np=self.posture)
        rhs = _buffered(self._f)  # the right-hand side on numpy buffers: ~4 us a call, not ~140
        sol = solve_ivp(rhs, (0.0, 1.0), q0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
        if not sol.success:
            raise TotError(f"redundant task path: integration failed ({sol.message})")
        self._sol = sol.sol
        self._dense = _Dop853Table.of(sol.sol)  # None: another interpolant, scipy's own loop
        self._maps: dict = {}
        # check the result once on a fine grid: on the path, away from singularities (one mapped
        # call of err over the grid, one batched SVD: the numbers of the point-by-point calls)
        grid = np.linspace(0.0, 1.0, 401)
        qg = self._dense(grid) if self._dense is not None else self._sol(grid)
        e, Jg = (np.asarray(x) for x in self._err.map(len(grid))(qg, grid[None, :])[:2])
        err_max = float(np.max(np.abs(e)))
        sv_ = np.linalg.svd(Jg.reshape(d, len(grid), n).transpose(1, 0, 2), compute_uv=False)
        cond_max = float(np.max(sv_[:, 0] / np.maximum(sv_[:, -1], 1e-300)))
        if cond_max > self.COND_MAX:
            raise TotError(f"redundant task path meets a kinematic singularity (cond(J) = {cond_max:.3g})")
        if err_max > 1e-6:
            raise TotError(f"redundant task path: the node leaves r(s) by {err_max:.3g} (workspace boundary?)")
        self.task_error, self.cond_max = err_max, cond_max

    def _start(self, q, qp_np, iters: int = 200, tol: float = 1e-12) -> np.ndarray:
        """min ||q - q_p|| s.t. r(q) = r(0): projected Newton (KKT: e = 0, N (q_p - q) = 0)."""
        for _ in range(iters):
            e, _, Jp, N, _ = (np.asarray(x) for x in self._err(q, 0.0))
            step = Jp @ e.ravel() + N @ (qp_np - q)
            q = q + step
            if np.max(np.abs(step)) < tol:
                return q
        e = np.asarray(self._err(q, 0.0)[0]).ravel()
        if np.max(np.abs(e)) > 1e-9:
            raise TotError("redundant task path: no configuration reaches r(0) from q_seed")
        return q

    def _eval(self, s, order):
        if order > 2:
            raise ValueError("order <= 2")
        # q, q', q'' of the last s kept: callers ask for the three orders in a row
        last = self.__dict__.get("_last")
        if last is None or last[0].shape != s.shape or not np.array_equal(last[0], s):
            q = self._dense(s) if self._dense is not None else self._sol(s)
            last = self._last = (s.copy(), q, None)  # q (n, N)
        q = last[1]
        if order == 0:
            return q.T.copy()
        if last[2] is None:
            if "fdf" not in self._maps:  # batch evaluator (tot.model.compiled): the numbers of fdf.map
                from ..model.compiled import batch_function

                self._maps["fdf"] = batch_function(self._fdf)
            last = self._last = (last[0], q, self._maps["fdf"](q.T, s[:, None]))  # f, df (N, n)
        f, df = last[2]
        return (f if order == 1 else df).copy()


def _buffered(fn: ca.Function):
    """``(s, q) -> fn(q, s)`` (first output, flat) evaluated on numpy buffers (CasADi's
    ``Function.buffer``: the same virtual machine and numbers as ``fn(q, s)``, without the DM
    conversions); the plain call where ``buffer`` does not exist."""
    if not hasattr(fn, "buffer"):
        return lambda sv, qv: np.asarray(fn(qv, sv)).ravel()
    buf, run = fn.buffer()
    q_in, s_in, out = np.zeros(fn.size1_in(0)), np.zeros(1), np.zeros(fn.size1_out(0))
    buf.set_arg(0, memoryview(q_in))
    buf.set_arg(1, memoryview(s_in))
    buf.set_res(0, memoryview(out))

    def call(sv, qv):
        q_in[:] = qv
        s_in[0] = sv
        run()
        return out.copy()

    call.buffers = (buf, q_in, s_in, out)  # kept alive with the closure
    return call


class _Dop853Table:
    """scipy's DOP853 dense output (``OdeSolution`` of ``Dop853DenseOutput`` pieces) evaluated
    for all points at once: the same segment choice (``searchsorted`` on the step times, side
    "left", clipped) and, per point, the same floating-point operations in the same order as
    ``Dop853DenseOutput._call_impl``, so the values are bit for bit those of ``sol(s)``.

    ``OdeSolution.__call__`` loops in Python over the steps the points fall in; this is a few
    vectorized numpy passes (timing: benchmarks/speed.md). tests/test_redundant.py pins the
    equality with scipy's own call."""

    def __init__(self, ts, t_old, h, y_old, F):
        # per step: t_old, h (steps,); y_old (n, steps); F reversed, (m, n, steps): point-last layout
        self.ts, self.t_old, self.h, self.y_old, self.F = ts, t_old, h, y_old, F

    @classmethod
    def of(cls, sol):
        """The table of an ascending OdeSolution of Dop853DenseOutput pieces, else None."""
        pieces = getattr(sol, "interpolants", None)
        if (not pieces or not getattr(sol, "ascending", False) or getattr(sol, "side", None) != "left"
                or any(type(p).__name__ != "Dop853DenseOutput" for p in pieces)):
            return None
        try:
            t_old = np.array([p.t_old for p in pieces], dtype=float)
            h = np.array([p.h for p in pieces], dtype=float)
            y_old = np.ascontiguousarray(np.array([p.y_old for p in pieces], dtype=float).T)
            F = np.ascontiguousarray(np.array([p.F[::-1] for p in pieces], dtype=float).transpose(1, 2, 0))
            ts = np.asarray(sol.ts_sorted, dtype=float)
        except (AttributeError, ValueError):
            return None
        if F.ndim != 3 or y_old.shape != F.shape[1:] or len(ts) != len(pieces) + 1:
            return None
        return cls(ts, t_old, h, y_old, F)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """q at the points t (1-D): (n, len(t)), as ``sol(t)``."""
        seg = np.searchsorted(self.ts, t, side="left") - 1
        np.clip(seg, 0, len(self.h) - 1, out=seg)
        x = (t - self.t_old[seg]) / self.h[seg]
        x1 = 1 - x
        Fs = self.F[:, :, seg]  # (m, n, K)
        y = np.zeros((self.y_old.shape[0], len(t)))
        for i in range(len(Fs)):  # F reversed: _call_impl's loop, the same operations per point
            y += Fs[i]
            y *= x if i % 2 == 0 else x1
        y += self.y_old[:, seg]
        return y
