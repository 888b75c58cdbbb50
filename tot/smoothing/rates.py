"""Tension and torque rates in the paper's form (eq. 9), by CasADi AD through the allocation.

Along the path q(s), with a = sddot, b = sdot^2 and the path jerk j = sdddot (the paper prints
sddot in the first term of eq. 9; it is the jerk):

    tau    = m_s a + c_s b + g_s                                         (eq. 4)
    taudot = nu(s) j + upsilon(s, sdot, a)                               (eq. 9, second line)
             nu = m_s,   upsilon = sdot (m_s' a + c_s' b + g_s') + 2 sdot a c_s

Every solution of G t = tau is t = G_pinv tau + P z with the null-space projector
P = I - G_pinv G = G_perp G_perp^T (smooth in s while G keeps full row rank, unlike an SVD
basis G_perp). With Ta = G_pinv m_s, Tb = G_pinv c_s, Tg = G_pinv g_s (each (m,)):

    t      = Ta a + Tb b + Tg + P z
    tdot   = theta(s) j + lambda(s, sdot, a)                             (eq. 9, first line)
             theta = Ta,
             lambda = sdot (Ta' a + Tb' b + Tg' + P' z) + P zdot + 2 sdot a Tb

* least_squares (Corollary 2): z = t_d, zdot = 0, so P z = G_perp G_perp^T t_d = G_perp eta_2,
  the paper's eta = (f_y/2) G_perp^T e for t_min = 0; lambda does not depend on j.
* free / minmax: z(s) is a smooth decision function (only its null-space part matters); the
  tensions are then decision variables whose rates are bounded directly.

The primes are d/ds, taken by CasADi AD through G_pinv, P and the path dynamics:
d/ds F(q, q', q'') = F_q q' + F_q' q'' + F_q'' q''' (``ca.jtimes``), so the path must provide
q''' (``path(s, 3)``). G_pinv = G^T (G G^T)^-1 symbolically: G must keep full row rank n.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import allocation as alloc
from ..errors import TotError
from ..problem import Problem

_FUNCS: dict[int, tuple] = {}  # id(model) -> (model, ca.Function, batch evaluator); the model is kept alive


def _rate_batch(model):
    """(ca.Function (q, qs, qss, qsss) -> Ta, Tb, Tg, P (vec), m_s, c_s, g_s, G (vec) and their
    d/ds, its batch evaluator ``tot.model.compiled.batch_function``: compiled C where
    cached or worth compiling, else CasADi's VM on numpy buffers, no DM conversion)."""
    hit = _FUNCS.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1], hit[2]
    n, m = model.n, model.m
    q, qs, qss, qsss = (ca.SX.sym(nm, n) for nm in ("q", "qs", "qss", "qsss"))
    m_s, c_s, g_s, G = model.path_coeffs(q, qs, qss)
    outs = {"m_s": m_s, "c_s": c_s, "g_s": g_s}
    if m > 0:
        G_pinv = ca.solve(G @ G.T, G).T  # G^T (G G^T)^-1, (m, n)
        P = ca.SX.eye(m) - G_pinv @ G
        outs.update(Ta=G_pinv @ m_s, Tb=G_pinv @ c_s, Tg=G_pinv @ g_s, P=ca.vec(P), G=ca.vec(G))
    X, Xdot = ca.vertcat(q, qs, qss), ca.vertcat(qs, qss, qsss)
    names = list(outs)
    exprs = [outs[k] for k in names] + [ca.jtimes(outs[k], X, Xdot) for k in names]
    names = names + [f"d{k}" for k in names]
    fn = ca.Function("rate_coeffs", [q, qs, qss, qsss], exprs, ["q", "qs", "qss", "qsss"], names)
    from ..model.compiled import batch_function

    _FUNCS[id(model)] = (model, fn, batch_function(fn))
    return fn, _FUNCS[id(model)][2]


@dataclass
class RateCoeffs:
    """The coefficient functions of eq. 9 on points s (arrays over s; d* = d/ds).

    Ta, Tb, Tg, dTa, dTb, dTg: (N, m); P, dP: (N, m, m); m_s, c_s, g_s and d*: (N, n);
    G: (N, n, m); q, qs, qss: (N, n)."""

    s: np.ndarray
    q: np.ndarray
    qs: np.ndarray
    qss: np.ndarray
    m_s: np.ndarray
    c_s: np.ndarray
    g_s: np.ndarray
    dm_s: np.ndarray
    dc_s: np.ndarray
    dg_s: np.ndarray
    Ta: np.ndarray | None = None
    Tb: np.ndarray | None = None
    Tg: np.ndarray | None = None
    dTa: np.ndarray | None = None
    dTb: np.ndarray | None = None
    dTg: np.ndarray | None = None
    P: np.ndarray | None = None
    dP: np.ndarray | None = None
    G: np.ndarray | None = None

    # ------------------------------------------------------------------ eq. 9
    @property
    def theta(self) -> np.ndarray:
        """theta(s) = G_pinv m_s, (N, m): the coefficient of the jerk in tdot."""
        return self.Ta

    @property
    def nu(self) -> np.ndarray:
        """nu(s) = m_s, (N, n): the coefficient of the jerk in taudot."""
        return self.m_s

    def lam(self, sdot, a, z=None, zdot=None) -> np.ndarray:
        """lambda(s, sdot, a) of eq. 9, (N, m); z (N, m) or (m,) (None: 0), zdot = dz/dt (N, m)."""
        sdot, a = np.asarray(sdot, float)[:, None], np.asarray(a, float)[:, None]
        b = sdot ** 2
        ds = self.dTa * a + self.dTb * b + self.dTg
        if z is not None:
            ds = ds + np.einsum("kij,kj->ki", self.dP, np.broadcast_to(z, self.Tg.shape))
        out = sdot * ds + 2 * sdot * a * self.Tb
        if zdot is not None:
            out = out + np.einsum("kij,kj->ki", self.P, zdot)
        return out

    def upsilon(self, sdot, a) -> np.ndarray:
        """upsilon(s, sdot, a) of eq. 9, (N, n)."""
        sdot, a = np.asarray(sdot, float)[:, None], np.asarray(a, float)[:, None]
        return sdot * (self.dm_s * a + self.dc_s * sdot ** 2 + self.dg_s) + 2 * sdot * a * self.c_s

    # ------------------------------------------------------------------ values and rates
    def tensions(self, a, b, z) -> np.ndarray:
        """t = Ta a + Tb b + Tg + P z, (N, m)."""
        a, b = np.asarray(a, float)[:, None], np.asarray(b, float)[:, None]
        return self.Ta * a + self.Tb * b + self.Tg + np.einsum("kij,kj->ki", self.P, np.broadcast_to(z, self.Tg.shape))

    def tension_rates(self, sdot, a, j, z, zdot=None) -> np.ndarray:
        """tdot = theta j + lambda, (N, m)."""
        return self.theta * np.asarray(j, float)[:, None] + self.lam(sdot, a, z, zdot)

    def tau(self, a, b) -> np.ndarray:
        a, b = np.asarray(a, float)[:, None], np.asarray(b, float)[:, None]
        return self.m_s * a + self.c_s * b + self.g_s

    def tau_rates(self, sdot, a, j) -> np.ndarray:
        """taudot = nu j + upsilon, (N, n)."""
        return self.nu * np.asarray(j, float)[:, None] + self.upsilon(sdot, a)


_CACHE: list = []  # the last few (model, path, s bytes, RateCoeffs): a solve evaluates the same grids repeatedly
_CACHE_SIZE = 6


def rate_coeffs(problem: Problem, s) -> RateCoeffs:
    """Evaluate the eq. 9 coefficient functions at every s (one mapped CasADi call). The last
    few grids are cached (the warm start, the re-tightening loop and the certificate evaluate
    the same grids); the returned arrays are shared: read them, do not modify them."""
    path = problem.require_path()
    s = np.atleast_1d(np.asarray(s, dtype=float))
    key = s.tobytes()
    for model, pth, k, rc in _CACHE:
        if model is problem.model and pth is path and k == key:
            return rc
    rc = _rate_coeffs(problem, path, s)
    _CACHE.insert(0, (problem.model, path, key, rc))
    del _CACHE[_CACHE_SIZE:]
    return rc


def _rate_coeffs(problem: Problem, path, s: np.ndarray) -> RateCoeffs:
    N, n, m = len(s), problem.model.n, problem.model.m
    q, qs, qss, qsss = (path(s, k) for k in range(4))
    fn, batch = _rate_batch(problem.model)
    out = dict(zip(fn.name_out(), batch(q, qs, qss, qsss)))  # (N, rows) each
    vec = {k: out[k] for k in ("m_s", "c_s", "g_s", "dm_s", "dc_s", "dg_s")}
    rc = RateCoeffs(s=s, q=q, qs=qs, qss=qss, **vec)
    if m > 0:
        for k in ("Ta", "Tb", "Tg", "dTa", "dTb", "dTg"):
            setattr(rc, k, out[k])
        # ca.vec is column-major: P[i, j] is entry i + m j
        rc.P = out["P"].reshape(N, m, m).transpose(0, 2, 1)
        rc.dP = out["dP"].reshape(N, m, m).transpose(0, 2, 1)
        rc.G = out["G"].reshape(N, m, n).transpose(0, 2, 1)
        if not np.all(np.isfinite(rc.P)):
            k = int(np.flatnonzero(~np.all(np.isfinite(rc.P), axis=(1, 2)))[0])
            raise TotError(f"G loses full row rank at s = {s[k]:.6g}: the tension rates of eq. 9 "
                           "need G_pinv = G^T (G G^T)^-1")
    return rc


def static_tensions(problem: Problem, s) -> np.ndarray:
    """The tensions holding the robot still at q(s) (a = b = 0, tau = g_s), (N, m), by the
    problem's allocation: least squares t = G_pinv g_s + P t_d; free / minmax the min-max
    (eta_inf) choice."""
    rc = rate_coeffs(problem, s)
    t_d = problem.box.t_d
    if problem.allocation == "least_squares":
        return rc.Tg + np.einsum("kij,j->ki", rc.P, t_d)
    allocator = alloc.MinMaxAllocator(problem.model.t_min, problem.model.t_max)
    return np.array([allocator(Gk, gk).t for Gk, gk in zip(rc.G, rc.g_s)])
