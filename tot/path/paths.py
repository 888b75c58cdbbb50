"""Paths q(s), s in [0, 1]. A path is a callable taking the derivative order, as in toppra:
``path(ss, 0)`` is q(s), ``path(ss, 1)`` is q'(s), ``path(ss, 2)`` is q''(s); each (N, n).
``path(ss, 3)`` is q'''(s), needed only by the tension-rate constraints (tot.smoothing).
"""
from __future__ import annotations

import ast

import numpy as np

from ..errors import TotError
from ..spec import SpecError

_ALLOWED = {"sin", "cos", "tan", "exp", "log", "sqrt", "tanh", "sinh", "cosh", "arctan", "atan",
            "arcsin", "asin", "arccos", "acos", "pi", "s", "fabs", "abs"}


_OPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd)
_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Call, ast.Name, ast.Constant, ast.Load) + _OPS
MAX_NODES = 2000  # syntax-tree nodes of one expression (its text is at most spec.MAX_EXPR characters)


def parse_expression(text: str, s: ca.SX, where: str) -> ca.SX:
    """Parse an expression in s (``^`` or ``**`` for powers) into CasADi SX.

    Only arithmetic (+ - * / **, unary -), numbers, ``s``, ``pi`` and the whitelisted functions
    are allowed; every number is made a float within the spec's numeric range before anything
    is evaluated, so ``9**9**9`` overflows at once instead of computing a huge integer and
    ``[0]*10**8`` is a syntax error, not a 800 MB list."""
    import casadi as ca  # here and in the expression/task paths only: a spline path needs no CasADi

    from ..spec import MAX_ABS, MAX_EXPR

    def short(x: str) -> str:
        r = repr(x)
        return r if len(r) <= 60 else r[:60] + "..."

    if not isinstance(text, str) or len(text) > MAX_EXPR:
        raise SpecError(f"{where}: an expression is a string of at most {MAX_EXPR} characters")
    src = text.replace("^", "**")
    try:
        tree = ast.parse(src.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise SpecError(f"{where}: cannot parse expression {short(text)}") from None
    count = 0
    for node in ast.walk(tree):
        count += 1
        if count > MAX_NODES:
            raise SpecError(f"{where}: expression too long (more than {MAX_NODES} terms)")
        if not isinstance(node, _NODES):
            raise SpecError(f"{where}: unsupported syntax {type(node).__name__} in {short(text)} "
                            "(arithmetic, numbers, s, pi and the listed functions only)")
        if isinstance(node, ast.Name) and node.id not in _ALLOWED:
            raise SpecError(f"{where}: unknown name {short(node.id)} in {short(text)}")
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id in ("s", "pi"):
                raise SpecError(f"{where}: unsupported syntax in {short(text)}")
            if len(node.args) != 1 or node.keywords:
                raise SpecError(f"{where}: {node.func.id}() takes exactly one argument in {short(text)}")
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise SpecError(f"{where}: only numbers may appear as constants in {short(text)}")
            if isinstance(v, int) and v.bit_length() > 64 or abs(v) > MAX_ABS or v != v:
                raise SpecError(f"{where}: constant out of range (at most {MAX_ABS:g} in magnitude) "
                                f"in {short(text)}")
            node.value = float(v)
    ns = {"s": s, "pi": np.pi, "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "exp": ca.exp,
          "log": ca.log, "sqrt": ca.sqrt, "tanh": ca.tanh, "sinh": ca.sinh, "cosh": ca.cosh,
          "arctan": ca.atan, "atan": ca.atan, "arcsin": ca.asin, "asin": ca.asin,
          "arccos": ca.acos, "acos": ca.acos, "fabs": ca.fabs, "abs": ca.fabs}
    try:
        value = eval(compile(tree, where, "eval"), {"__builtins__": {}}, ns)  # noqa: S307
        if isinstance(value, float) and not np.isfinite(value):
            raise OverflowError("not finite")
        return ca.SX(value)
    except Exception as err:  # the whitelist leaves only arithmetic; report anything else plainly
        reason = {OverflowError: "a number overflows", ZeroDivisionError: "division by zero",
                  RecursionError: "nested too deeply", MemoryError: "too large"}.get(type(err))
        reason = reason or (str(err).strip().splitlines() or [type(err).__name__])[0][:80]
        raise SpecError(f"{where}: cannot evaluate {short(text)} ({reason})") from None


class Path:
    """Base class: subclasses implement ``_eval(s, order)`` on a 1-D float array."""

    n: int
    knots: np.ndarray = np.array([])  # spline knots (q''' jumps there)
    rest: tuple[bool, bool] | None = None  # (q'(0) = 0, q'(1) = 0), set by check_path (rest_ends)

    def __call__(self, s, order: int = 0) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return self._eval(s, order)

    def _eval(self, s: np.ndarray, order: int) -> np.ndarray:
        raise NotImplementedError


class SplinePath(Path):
    """Joint-space cubic spline through waypoints (scipy.interpolate.CubicSpline)."""

    def __init__(self, q: np.ndarray, s: np.ndarray | None = None, bc: str = "not-a-knot"):
        q = np.asarray(q, dtype=float)
        s = np.linspace(0.0, 1.0, len(q)) if s is None else np.asarray(s, dtype=float)
        if len(s) != len(q):
            raise SpecError(f"path.s: {len(s)} values for {len(q)} waypoints")
        if abs(s[0]) > 1e-12 or abs(s[-1] - 1) > 1e-12 or np.any(np.diff(s) <= 0):
            raise SpecError("path.s: must increase strictly from 0 to 1")
        self.n = q.shape[1]
        bc_type = "clamped" if bc == "clamped" else ("natural" if bc == "natural" else "not-a-knot")
        if len(q) == 2 and bc_type == "not-a-knot":
            bc_type = "natural"  # two points: a straight line
        from scipy.interpolate import CubicSpline

        self._cs = CubicSpline(s, q, axis=0, bc_type=bc_type)  # C2: q'' continuous at knots
        self.knots = s[1:-1]
        self._clamped = bc_type == "clamped"

    def _eval(self, s, order):
        out = self._cs(s, order)
        if order == 1 and self._clamped:  # q'(1) = 0 exactly (the cubic evaluated at s = 1 rounds)
            out[s == 1.0] = 0.0
        return out


class ExpressionPath(Path):
    """q(s) given as expressions; q', q'' and q''' by CasADi AD."""

    def __init__(self, exprs: list[str], where: str = "path.q"):
        import casadi as ca

        s = ca.SX.sym("s")
        q = ca.vertcat(*[parse_expression(e, s, f"{where}.{i}") for i, e in enumerate(exprs)])
        qs = ca.jacobian(q, s)
        qss = ca.jacobian(qs, s)
        qsss = ca.jacobian(qss, s)
        self.n = q.shape[0]
        self._f = [ca.Function(f"q{k}", [s], [e]) for k, e in enumerate((q, qs, qss, qsss))]
        self._b: dict = {}

    def _eval(self, s, order):
        if order > 3:
            raise ValueError("order <= 3")
        if order not in self._b:  # batch evaluators (tot.model.compiled): numpy in, numpy out
            from ..model.compiled import batch_function

            self._b[order] = batch_function(self._f[order])
        return self._b[order](s[:, None])[0].reshape(len(s), self.n)


class TaskPath(Path):
    """A node follows r(s) (Sec. 5): q(s) by Newton continuation, r_q q' = r_s,
    r_q q'' = r_ss - (d r_q / ds) q'. Raises where the path leaves the workspace or meets a
    kinematic singularity (r_q loses rank)."""

    GRID = 2001
    COND_MAX = 1e6

    def __init__(self, model, node: str, exprs: list[str], q_seed):
        if node not in model.node_names:
            raise SpecError(f"path.node: unknown node {node!r}")
        k = model.node_names.index(node)
        d = len(exprs)
        if d != model.n:
            raise SpecError(f"path.r: {d} task coordinates for {model.n} generalized coordinates "
                            "(kinematic inversion needs as many)")
        if len(q_seed) != model.n:
            raise SpecError(f"path.q_seed: {len(q_seed)} values, expected {model.n}")
        import casadi as ca

        s = ca.SX.sym("s")
        q = ca.SX.sym("q", model.n)
        qs = ca.SX.sym("qs", model.n)
        r_tilde = ca.vertcat(*[parse_expression(e, s, f"path.r.{i}") for i, e in enumerate(exprs)])
        r = model.nodes(q)[:d, k]
        r_q = ca.jacobian(r, q)
        qss = ca.SX.sym("qss", model.n)
        r_s = ca.jacobian(r_tilde, s)
        r_ss = ca.jacobian(r_s, s)
        self._rt = ca.Function("rt", [s], [r_tilde, r_s, r_ss])
        self._rsss = ca.Function("rsss", [s], [ca.jacobian(r_ss, s)])
        self._r = ca.Function("r", [q], [r, r_q])
        psi = ca.jacobian(r_q @ qs, q) @ qs  # (d r_q / ds) q' along the path
        self._rqdot = ca.Function("rqdot", [q, qs], [psi])
        # d/ds [r_q q'' + psi(q, q')] = r_q q''' + (d r_q / ds) q'' + psi_q q' + psi_qs q''
        self._rq3 = ca.Function("rq3", [q, qs, qss], [ca.jacobian(r_q @ qss, q) @ qs
                                                       + ca.jacobian(psi, q) @ qs + ca.jacobian(psi, qs) @ qss])
        self.n = model.n
        self._grid = np.linspace(0, 1, self.GRID)
        self._qgrid = self._continuation(np.asarray(q_seed, dtype=float))
        self._cache: dict = {}
        self._maps: dict = {}

    def _newton(self, q, s_val, iters=30, tol=1e-12):
        target = np.asarray(self._rt(s_val)[0]).ravel()
        if not np.all(np.isfinite(target)):
            raise SpecError(f"path.r: r(s) is not finite at s = {s_val:.6g} (an expression undefined there, "
                            "e.g. asin or sqrt beyond its domain)")
        for _ in range(iters):
            r, J = (np.asarray(x) for x in self._r(q))
            J = J.reshape(self.n, self.n)
            err = target - r.ravel()
            if not (np.all(np.isfinite(err)) and np.all(np.isfinite(J))):
                return None, None
            if np.max(np.abs(err)) < tol:
                return q, J
            try:
                q = q + np.linalg.lstsq(J, err, rcond=None)[0]
            except np.linalg.LinAlgError:
                return None, None
        return None, None

    def _continuation(self, q):
        out = np.empty((self.GRID, self.n))
        for i, sv in enumerate(self._grid):
            q_new, J = self._newton(q, sv)
            if q_new is None:
                raise TotError(f"path.r: task path leaves the workspace near s = {sv:.4g} "
                               f"(no configuration reaches r(s))")
            c = np.linalg.cond(J)
            if not np.isfinite(c) or c > self.COND_MAX:
                raise TotError(f"path.r: task path meets a kinematic singularity at s = {sv:.4g} "
                               f"(cond(r_q) = {c:.3g})")
            out[i] = q = q_new
        return out

    def _mapped(self, name: str, N: int | None = None):
        """``name`` as a batch evaluator (tot.model.compiled: compiled C where cached or large,
        else CasADi's VM on numpy buffers; the same numbers as ``fn.map``): inputs and outputs
        (points, values), J of r as (points, n, n)."""
        if name not in self._maps:
            from ..model.compiled import batch_function

            self._maps[name] = batch_function(getattr(self, f"_{name}"))
        return self._maps[name]

    def _solve_batch(self, s: np.ndarray, iters: int = 12, tol: float = 1e-12):
        """Vectorized Newton from the continuation grid: q, r_q, r_s, r_ss at every s."""
        q = np.array([np.interp(s, self._grid, self._qgrid[:, j]) for j in range(self.n)])  # (n, N)
        rt, r_s, r_ss = (x.T for x in self._mapped("rt")(s[:, None]))  # (n, N) each
        rmap = self._mapped("r")
        N = len(s)
        r_s, r_ss, rt = (x.reshape(self.n, N) for x in (r_s, r_ss, rt))
        for _ in range(iters):
            r, J = rmap(q.T)  # (N, n), (N, n, n)
            J = np.asarray(J).reshape(N, self.n, self.n)  # (a 1 x 1 matrix comes as (N, 1))
            err = rt - r.reshape(N, self.n).T
            if np.max(np.abs(err)) < tol:
                break
            q = q + _solve(J, err.T, s, "inverse kinematics").T
        else:
            k = int(np.argmax(np.max(np.abs(err), axis=0)))
            raise TotError(f"path.r: task path: inverse kinematics failed at s = {s[k]:.6g}")
        return q, J, r_s, r_ss

    def _eval(self, s, order):
        if order > 3:
            raise ValueError("order <= 3")
        key = (order, s.tobytes())
        if key in self._cache:
            return self._cache[key]
        bkey = ("batch", key[1])  # q, q', q'' of one s array share one Newton solve
        if bkey not in self._cache:
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[bkey] = self._solve_batch(s)
        q, J, r_s, r_ss = self._cache[bkey]
        if order == 0:
            out = q.T
        else:  # the lower orders on the way are cached too (q''' needs q' and q'')
            q_s = self._cache.get((1, key[1]))
            if q_s is None:
                q_s = _solve(J, r_s.T, s, "q'")  # r_q q' = r_s
            self._cache[(1, key[1])] = out = q_s
            if order >= 2:  # r_q q'' = r_ss - (d r_q / ds) q'
                out = self._cache.get((2, key[1]))
                if out is None:
                    rqdot = self._mapped("rqdot")(q.T, q_s)[0].reshape(len(s), self.n).T
                    out = _solve(J, (r_ss - rqdot).T, s, "q''")
                self._cache[(2, key[1])] = out
                if order == 3:  # r_q q''' = r_sss - [(d r_q / ds) q'' + d psi / ds]
                    r_sss = self._mapped("rsss")(s[:, None])[0].reshape(len(s), self.n).T
                    e3 = self._mapped("rq3")(q.T, q_s, out)[0].reshape(len(s), self.n).T
                    out = _solve(J, (r_sss - e3).T, s, "q'''")
        if len(self._cache) > 16:
            self._cache.clear()
        self._cache[key] = out
        return out


def _solve(J: np.ndarray, b: np.ndarray, s: np.ndarray, what: str) -> np.ndarray:
    """x with J_k x_k = b_k at every s_k (J (N, n, n), b (N, n)); a singular or non-finite r_q
    is a TotError naming path.r and the first such s, never a LinAlgError."""
    rhs_bad = ~np.all(np.isfinite(b), axis=1)
    if np.any(rhs_bad):
        raise SpecError(f"path.r: the derivatives of r(s) are not finite at s = {s[int(np.argmax(rhs_bad))]:.6g} "
                        "(an expression at the edge of its domain, e.g. asin(1) or sqrt(0))")
    with np.errstate(all="ignore"):
        try:
            x = np.linalg.solve(J, b[:, :, None])[:, :, 0]
            bad = ~np.all(np.isfinite(x), axis=1)
        except np.linalg.LinAlgError:
            x, bad = None, ~np.all(np.isfinite(J), axis=(1, 2)) | (np.linalg.det(np.nan_to_num(J)) == 0)
    if x is None or np.any(bad):
        k = int(np.argmax(bad)) if np.any(bad) else 0
        raise TotError(f"path.r: {what} of the task path is undefined at s = {s[k]:.6g} "
                       "(a kinematic singularity: r_q is singular there)")
    return x


CHECK_POINTS = 2000  # intervals of the validation grid (nodes and midpoints are evaluated)
STALL_RTOL = 1e-8  # |q'| below this fraction of its largest value: the path stops there
MAX_TRAVEL = 1e3  # int |q_i'| ds of one coordinate: 159 turns of a joint, 1 km of a free bar


def check_path(path: Path, intervals: int = CHECK_POINTS) -> None:
    """Reject a path that does not exist or stops, naming the s: q, q' or q'' not finite (a
    pole, a log or sqrt of a negative number), q or q' not the integral of its derivative on
    some interval (a pole or jump between the samples), or q' = 0 (the whole vector: sdot is
    undefined there and the phase-plane rows lose their a-coefficient)."""
    s = np.linspace(0.0, 1.0, 2 * intervals + 1)
    knots = np.asarray(getattr(path, "knots", []), dtype=float)
    with np.errstate(all="ignore"):
        try:
            Q = [np.asarray(path(s, k), dtype=float).reshape(len(s), -1) for k in range(3)]
        except (SpecError, TotError):
            raise
        except (np.linalg.LinAlgError, FloatingPointError, ValueError) as err:  # never an internal error
            raise TotError(f"path: cannot evaluate the path on [0, 1] ({type(err).__name__}: "
                           f"{str(err).splitlines()[0][:80] if str(err) else 'numerical failure'})") from None
    names = ("q", "q'", "q''")
    for name, X in zip(names, Q):
        bad = ~np.all(np.isfinite(X), axis=1)
        if np.any(bad):
            raise SpecError(f"path: {name}(s) is not finite at s = {s[int(np.argmax(bad))]:.6g} "
                            "(a pole or an expression undefined there)")
    h = s[2] - s[0]
    for k in (0, 1):  # q(s1) - q(s0) against Simpson's rule on q' (and q' against q'')
        X, D = Q[k], Q[k + 1]
        lhs = X[2::2] - X[:-2:2]
        rhs = h / 6 * (D[:-2:2] + 4 * D[1::2] + D[2::2])
        size = np.abs(lhs) + h * (np.abs(D[:-2:2]) + np.abs(D[1::2]) + np.abs(D[2::2]))
        floor = 1e-9 * (np.max(np.abs(X)) + np.max(np.abs(D)) + 1e-300)
        bad = np.any(np.abs(lhs - rhs) > 1e-3 * size + floor, axis=1)
        if np.any(bad):
            j = int(np.argmax(bad))
            raise SpecError(f"path: {names[k]}(s) is not continuous near s in [{s[2 * j]:.6g}, "
                            f"{s[2 * j + 2]:.6g}] (a pole or a jump: {names[k]} does not change as "
                            f"{names[k + 1]} says)")
    travel = np.sum(np.abs(Q[1]), axis=0) * (s[1] - s[0])  # sum |q'| ds: never less than max - min of q
    if np.any(travel > MAX_TRAVEL):
        i = int(np.argmax(travel))
        raise SpecError(f"path: coordinate {i} travels {travel[i]:.3g} along the path (int |q'| ds; at most "
                        f"{MAX_TRAVEL:g}: {MAX_TRAVEL / (2 * np.pi):.0f} turns of a joint, or {MAX_TRAVEL:g} m): "
                        "not a meaningful motion, and the rows along it could not be resolved")
    speed = np.max(np.abs(Q[1]), axis=1)
    scale = float(np.max(speed))
    if scale == 0.0:
        raise SpecError("path: q(s) does not move (q' = 0 for every s)")
    path.rest = (bool(speed[0] <= STALL_RTOL * scale), bool(speed[-1] <= STALL_RTOL * scale))
    cand = np.nonzero((speed <= np.r_[np.inf, speed[:-1]]) & (speed <= np.r_[speed[1:], np.inf])
                      & (speed < 1e-2 * scale))[0]
    if knots.size:
        cand = np.sort(np.concatenate([cand, np.searchsorted(s, knots)]))
        cand = cand[np.r_[True, cand[1:] != cand[:-1]]]  # np.union1d (np.unique imports numpy.ma: start-up)
    for i in cand:
        lo, hi = s[max(i - 1, 0)], s[min(i + 1, len(s) - 1)]
        x, v = float(s[i]), float(speed[i])
        if v > STALL_RTOL * scale:
            from scipy.optimize import minimize_scalar

            r = minimize_scalar(lambda u: float(np.max(np.abs(path(np.array([s[i] + u]), 1)))),
                                bounds=(lo - s[i], hi - s[i]), method="bounded", options={"xatol": 1e-15})
            if r.fun < v:
                x, v = float(s[i] + r.x), float(r.fun)
        if v <= STALL_RTOL * scale and _interior(x, s[1] - s[0]):  # an end at rest is rest_ends
            raise SpecError(f"path: q'(s) = 0 at s = {x:.6g} (|q'| = {v:.3g}, largest {scale:.3g}): the "
                            "path stops inside, so the path speed sdot is undefined there; only an end may be at "
                            "rest: split the path there (two rest-to-rest paths) or reparametrize it")


def rest_ends(path: Path) -> tuple[bool, bool]:
    """Whether q'(s) = 0 at s = 0 and at s = 1 (a clamped spline: rest to rest). There
    qdot = q' sdot = 0 for any sdot, so sdot is free at that end (bounded by the MVC only) and
    sdot_start / sdot_end hold trivially, as in toppra."""
    if path.rest is None:
        speed = np.max(np.abs(np.asarray(path(np.linspace(0.0, 1.0, 201), 1), dtype=float)), axis=1)
        scale = float(np.max(speed))
        path.rest = (bool(speed[0] <= STALL_RTOL * scale), bool(speed[-1] <= STALL_RTOL * scale))
    return path.rest


def _interior(x: float, h: float) -> bool:
    """x is inside (0, 1), not at an end (q' = 0 at an end is a rest condition, as in toppra)."""
    return h < x < 1 - h
