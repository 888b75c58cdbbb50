"""The phase-plane curve of the spline method (tot.smoothing.spline): b(s) = w(s) beta(sigma(s)) (*),
its knots, B-spline basis and evaluation (independent of the NLP).

Ends (sdot ~ t^2 at a rest end with tensions held at the static allocation). If the tensions
start at the static allocation of q(0), a(0) = 0 (t = Ta a + Tb b + Tg + P z with b = 0), and
with the jerk j0 > 0 that the rate bound allows, s = j0 t^3/6, sdot = j0 t^2/2, so
b = (j0/2)^(2/3) (6 s)^(4/3) / ... ~ s^(4/3): not a polynomial in s. A spline b with b(0) = 0
and b'(0) = 0 behaves like s^2 instead, and int ds / sqrt(b) then diverges (the robot never
leaves s = 0). The weight exponent p0 = 4/3 builds the right behaviour into (*): beta(0) > 0
is free, a = b'/2 ~ s^(1/3) -> 0, and j(0) = (2/9) beta(0)^(3/2) is finite and nonzero. The
jerk then varies (j = j0 + j1 t + ...), so b / w = beta0 + beta1 s^(1/3) + ...: smooth in
sigma ~ s^(1/3) (q0 = 3), not in s; hence the spline in sigma.
With ``free_ends`` (tensions chosen by the optimizer, as in the bang-bang answer) p0 = 1:
b ~ beta(0) s, a(0) = beta(0)/2 free, j(0) = 0. A moving start (sdot_start > 0) has p0 = 0
and beta(0) = sdot_start^2. The same holds at s = 1 with p1. The exact end points s = 0, 1
(where 0 * inf forms appear in eq. 9) are not grid points: the grid points are cell midpoints,
and the tensions at the ends are exactly the static ones by construction.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

from ..result import Result
from .common import Setup, SmoothState

POINTS = 8  # evaluation points per knot interval
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


def end_exponents(setup: Setup) -> tuple[float, float]:
    p = setup.problem

    def one(sdot_end: float, fixed: bool) -> float:
        if sdot_end > 0:
            return 0.0
        return 4.0 / 3.0 if fixed else 1.0

    return one(p.sdot_start, setup.fixed_start), one(p.sdot_end, setup.fixed_end)


def weight(s, p0: float, p1: float):
    """w, w', w'' of w(s) = s^p0 (1 - s)^p1 on 0 < s < 1."""
    s = np.asarray(s, dtype=float)
    w = s ** p0 * (1 - s) ** p1
    u = p0 / s - p1 / (1 - s)
    return w, w * u, w * (u * u - p0 / s ** 2 - p1 / (1 - s) ** 2)


KNOT_MIX = 0.3  # time-uniform knots (from the coarse solution) blended with 30 % graded ones
GRADING = 0.8  # knots s_k = (1 - GRADING) u_k + GRADING h(u_k), u uniform, h the quintic smoothstep


def knots(K) -> np.ndarray:
    """K knot positions in [0, 1], graded towards the ends (where s ~ t^3 at rest ends); an
    array of positions is returned as it is."""
    if np.ndim(K) == 1:
        return np.asarray(K, dtype=float)
    u = np.linspace(0.0, 1.0, K)
    h = u ** 3 * (10 - 15 * u + 6 * u ** 2)
    return (1 - GRADING) * u + GRADING * h


def time_knots(K: int, ref_time: np.ndarray, ref_s: np.ndarray, mix: float = KNOT_MIX) -> np.ndarray:
    """K knots uniform in the time of a reference trajectory, blended with the graded ones:
    s_k = (1 - mix) s_ref(k T / (K - 1)) + mix knots(K). Uniform in time puts knots where the
    trajectory spends its time: densely near rest ends (s ~ t^3) and at slow passages."""
    tk = np.linspace(0.0, ref_time[-1], K)
    kn = (1 - mix) * np.interp(tk, ref_time, ref_s) + mix * knots(K)
    kn[0], kn[-1] = 0.0, 1.0
    return np.maximum.accumulate(kn)


MONITOR_MIX = 0.5  # monitor knots: this fraction uniform in time, the rest by the variation of the rates


def monitor_knots(K: int, ref: Result, mix: float = MONITOR_MIX) -> np.ndarray:
    """K knots equidistributing a monitor over the time of a coarse smooth solution ``ref``:
    F(t) = mix t / T + (1 - mix) V(t) / V(T), V the total variation of the normalized rates
    tdot_j / R_j (and taudot_i / tau_rate_i) up to t. The optimum switches between rate arcs
    (|tdot_j| = R_j) and box arcs (tdot_j = 0), where b'' jumps; a C2 spline resolves each
    switch only over a knot interval, so the knots gather where the rates change."""
    time, s = ref.time, ref.s
    rates = []
    if ref.extra.get("rate_bound") is not None and ref.extra["tension_rates"].size:
        rates.append(ref.extra["tension_rates"] / np.asarray(ref.extra["rate_bound"]))
    if ref.extra.get("tau_rate_bound") is not None:
        rates.append(ref.extra["tau_rates"] / np.asarray(ref.extra["tau_rate_bound"]))
    r = np.hstack(rates)
    dv = np.sum(np.abs(np.diff(r, axis=0)), axis=1)
    V = np.r_[0.0, np.cumsum(dv)]
    F = mix * time / time[-1] + (1 - mix) * V / max(V[-1], 1e-300)
    F = np.maximum.accumulate(F)
    kn = np.interp(np.linspace(0.0, 1.0, K), F, s)
    kn[0], kn[-1] = 0.0, 1.0
    return np.maximum.accumulate(kn)


def knot_vector(K, emap: "EndMap | None" = None) -> np.ndarray:
    kn = knots(K)
    if emap is not None:
        kn = emap.sigma(kn)
    return np.r_[[0.0] * 3, kn, [1.0] * 3]


def basis(K, s, nu: int = 0) -> np.ndarray:
    """Values (nu = 0) or derivatives of the K + 2 clamped cubic B-splines at s: (N, K + 2)."""
    tk = knot_vector(K)
    nb = len(tk) - 4
    return BSpline(tk, np.eye(nb), 3, extrapolate=False)(np.asarray(s, float), nu)


_SIGMA_CACHE: list = []


class EndMap:
    """The spline variable sigma = psi(s) in [0, 1]: s = phi(sigma) = I_sigma(q0, q1), the
    regularized incomplete beta function, q = 2 / (2 - p) from the end exponent p of w (q = 3
    at a rest end with static tensions, 2 with free ends, 1 at a moving end). Near s = 0,
    s ~ sigma^q0, which is how s grows with time there (s ~ t^3, t^2, t), so beta, a smooth
    function of t, is a smooth function of sigma but not of s (beta = beta0 + beta1 s^(1/3) + ...
    at a rest end with static tensions). p0 = p1 = 0: sigma = s."""

    def __init__(self, p0: float, p1: float):
        from scipy.special import beta as _beta

        self.q0, self.q1 = round(2.0 / (2.0 - p0), 12), round(2.0 / (2.0 - p1), 12)  # 3, 2 or 1
        self.identity = self.q0 == 1.0 and self.q1 == 1.0
        self._B = _beta(self.q0, self.q1)

    def sigma(self, s):
        """psi(s): Newton on I_sigma(q0, q1) = s from the end asymptotics / a table (scipy's
        betaincinv is 15x slower); the last few grids are cached."""
        from scipy.special import betainc

        s = np.asarray(s, float)
        if self.identity:
            return s.copy()
        if s.ndim == 0:
            return self.sigma(s[None])[0]
        key = (self.q0, self.q1, s.shape, s.tobytes())
        for k, v in _SIGMA_CACHE:
            if k == key:
                return v.copy()
        q0, q1, B = self.q0, self.q1, self._B
        tab = np.linspace(0.0, 1.0, 257)
        sig = np.interp(s, betainc(q0, q1, tab), tab)
        lo, hi = s < betainc(q0, q1, tab[1]), s > betainc(q0, q1, tab[-2])
        sig[lo] = (s[lo] * q0 * B) ** (1 / q0)  # I ~ sigma^q0 / (q0 B) near 0
        sig[hi] = 1 - ((1 - s[hi]) * q1 * B) ** (1 / q1)
        for _ in range(8):
            dphi = sig ** (q0 - 1) * (1 - sig) ** (q1 - 1) / B
            step = (betainc(q0, q1, sig) - s) / np.where(dphi > 0, dphi, np.inf)
            sig = np.clip(sig - step, 0.5 * sig, 0.5 * (1 + sig))
            if np.all(np.abs(step) <= 1e-14 * np.minimum(sig, 1 - sig) + 1e-300):
                break
        sig[s <= 0], sig[s >= 1] = 0.0, 1.0
        _SIGMA_CACHE.insert(0, (key, sig))
        del _SIGMA_CACHE[8:]
        return sig.copy()

    def phi(self, sig):
        from scipy.special import betainc

        sig = np.asarray(sig, float)
        return sig.copy() if self.identity else betainc(self.q0, self.q1, sig)

    def derivs(self, s):
        """sigma, dsigma/ds, d2sigma/ds2 at 0 < s < 1."""
        sig = self.sigma(s)
        if self.identity:
            return sig, np.ones_like(sig), np.zeros_like(sig)
        dphi = sig ** (self.q0 - 1) * (1 - sig) ** (self.q1 - 1) / self._B
        d2phi = dphi * ((self.q0 - 1) / sig - (self.q1 - 1) / (1 - sig))
        d1 = 1.0 / dphi
        return sig, d1, -d2phi * d1 ** 3

    def compose(self, values, s):
        """beta and its s-derivatives from f(sigma) = values(sigma, nu) (a callable)."""
        sig, d1, d2 = self.derivs(s)
        f0, f1, f2 = (values(sig, k) for k in range(3))
        if f0.ndim == 2:
            d1, d2 = d1[:, None], d2[:, None]
        return f0, f1 * d1, f2 * d1 ** 2 + f1 * d2


def beta_basis(K, emap: EndMap, s) -> list[np.ndarray]:
    """The basis of beta(s) = sum c_i B_i(psi(s)) and its first two s-derivatives: 3 x (N, K + 2)."""
    tk = knot_vector(K, emap)
    nb = len(tk) - 4
    f = BSpline(tk, np.eye(nb), 3, extrapolate=False)
    return list(emap.compose(lambda x, nu: np.nan_to_num(f(np.clip(x, 0.0, 1.0), nu)), np.asarray(s, float)))


def cell_edges(K, points: int = POINTS) -> np.ndarray:
    """Every knot interval split into ``points`` equal cells: the (K - 1) points + 1 edges."""
    kn = knots(K)
    w = np.arange(points) / points
    return np.r_[(kn[:-1, None] + w[None, :] * np.diff(kn)[:, None]).ravel(), 1.0]


def eval_grid(K, points: int = POINTS) -> np.ndarray:
    """The cell midpoints: ``points`` per knot interval, never an end point."""
    e = cell_edges(K, points)
    return 0.5 * (e[:-1] + e[1:])


def _gauss_cells(edges: np.ndarray, p0: float, p1: float):
    """Gauss points (C, 8) and weights (C, 8) per cell for int w^-1/2 f ds, the weight included:
    substitution s = v^q (left half) or 1 - s = v^q (right half), q = 2 / (2 - p), which makes
    w^-1/2 ds smooth at the end."""
    return _gauss_pairs(edges[:-1], edges[1:], p0, p1)


def _gauss_pairs(c0: np.ndarray, c1: np.ndarray, p0: float, p1: float):
    """``_gauss_cells`` for the cells [c0_i, c1_i] (c0 <= c1, each inside one half of [0, 1])."""
    left = 0.5 * (c0 + c1) <= 0.5
    p = np.where(left, p0, p1)
    qe = np.where(p > 0, 2.0 / (2.0 - p), 1.0)[:, None]
    d0 = np.where(left, c0, 1 - c1)[:, None]  # distance from the nearer end
    d1 = np.where(left, c1, 1 - c0)[:, None]
    v0, v1 = d0 ** (1 / qe), d1 ** (1 / qe)
    v = 0.5 * (v0 + v1) + 0.5 * (v1 - v0) * _GL_X[None, :]
    d = v ** qe
    jac = qe * v ** (qe - 1) * 0.5 * (v1 - v0)
    s = np.where(left[:, None], d, 1 - d)
    w = weight(s, p0, p1)[0]
    return s, _GL_W[None, :] * jac / np.sqrt(w)


def cell_weights(edges, p0, p1) -> np.ndarray:
    """int over each cell of w(s)^-1/2 ds."""
    return _gauss_cells(np.asarray(edges, float), p0, p1)[1].sum(axis=1)


class SplineProfile:
    """b(s) = w(s) beta(s) from coefficients c, evaluated with scipy (independent of the NLP)."""

    def __init__(self, K: int, c: np.ndarray, p0: float, p1: float, zc: np.ndarray | None = None):
        self.K, self.p0, self.p1 = K, p0, p1
        self.emap = EndMap(p0, p1)
        self._beta_sigma = BSpline(knot_vector(K, self.emap), np.asarray(c, float), 3)
        tk = knot_vector(K)
        self.z = None if zc is None else BSpline(tk, np.asarray(zc, float), 3)  # zc: (K + 2, m)

    def beta(self, s, nu: int = 0):
        """beta(s) (nu = 0) or its s-derivative of order nu <= 2."""
        s = np.asarray(s, float)
        if nu == 0:
            return self._beta_sigma(self.emap.sigma(s))
        return self.emap.compose(self._beta_sigma, s)[nu]

    def at(self, s) -> dict:
        s = np.asarray(s, float)
        w, w1, w2 = weight(s, self.p0, self.p1)
        be, be1, be2 = self.emap.compose(self._beta_sigma, s)
        b = w * be
        b1 = w1 * be + w * be1
        b2 = w2 * be + 2 * w1 * be1 + w * be2
        sdot = np.sqrt(np.maximum(b, 0.0))
        return {"b": b, "sdot": sdot, "a": 0.5 * b1, "j": 0.5 * sdot * b2}

    def times(self, s_nodes) -> np.ndarray:
        """t(s) at increasing s_nodes (from s_nodes[0] = 0), Gauss per cell with the weight."""
        x, wt = _gauss_cells(np.asarray(s_nodes, float), self.p0, self.p1)
        dt = np.sum(wt / np.sqrt(np.maximum(self.beta(x), 1e-300)), axis=1)
        return np.concatenate([[0.0], np.cumsum(dt)])

    def times_from(self, s0, s1) -> np.ndarray:
        """int_s0^s1 ds / sqrt(b) for pairs s0 <= s1 in the same half of [0, 1] (Gauss, as ``times``)."""
        x, wt = _gauss_pairs(np.asarray(s0, float), np.asarray(s1, float), self.p0, self.p1)
        return np.sum(wt / np.sqrt(np.maximum(self.beta(x), 1e-300)), axis=1)

    def trajectory(self, s, setup: Setup) -> SmoothState:
        """Samples at s (increasing, may include 0 and 1)."""
        tr = self.state(s, setup)
        s = tr.s
        tr.time = self.times(s) if s[0] == 0 else np.full(len(s), np.nan)
        return tr

    def state(self, s, setup: Setup) -> SmoothState:
        """sdot, a, j, z, zdot at any s in [0, 1] (time not computed: nan)."""
        s = np.asarray(s, float)
        inner = (s > 0) & (s < 1)
        v = {k: np.zeros(len(s)) for k in ("sdot", "a", "j")}
        got = self.at(s[inner])
        for k in v:
            v[k][inner] = got[k]
        for idx, sv, p, beta_end in ((s <= 0, 0.0, self.p0, self.beta(0.0)), (s >= 1, 1.0, self.p1, self.beta(1.0))):
            if not np.any(idx):
                continue
            if p == 0:  # moving end: b = beta there
                e = self.at(np.array([1e-12 if sv == 0 else 1 - 1e-12]))
                v["sdot"][idx], v["a"][idx], v["j"][idx] = e["sdot"][0], e["a"][0], e["j"][0]
            elif p == 1:  # free end: b ~ beta(end) d (d: distance from the end), a = +-beta/2, j = 0
                v["a"][idx] = 0.5 * beta_end * (1 if sv == 0 else -1)
            else:  # p = 4/3: b ~ beta(end) d^(4/3), a = 0, j = (2/9) beta^(3/2) at either end
                v["j"][idx] = (2.0 / 9.0) * beta_end ** 1.5
        m = setup.m
        if self.z is None:
            z = np.broadcast_to(setup.t_d, (len(s), m)).copy()
            zdot = np.zeros((len(s), m))
        else:
            z, zdot = self.z(s), self.z(s, 1) * v["sdot"][:, None]
        return SmoothState(np.full(len(s), np.nan), s, v["sdot"], v["a"], v["j"], z, zdot)
