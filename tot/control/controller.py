"""The robust Lyapunov tracking law of Sec. 6 on the nominal model (hats: nominal).

    z = q - q_d,  r = Lambda z + zdot                          filtered tracking error
    Y phi_hat = M_hat(q) (Lambda zdot - qddot_d) + V_hat(q, qdot) (Lambda z - qdot_d) - g_hat(q)
    tau_hat   = -Y phi_hat - K_r r                              nominal input
    t_hat     = G_perp_hat eta + G_pinv_hat tau_hat + u_r,     u_r = k_d G_pinv_hat sat(r / eps)
                                                              (or k_d G_pinv_hat sgn(r): ``term="sign"``)

k_d <= 0 as in (5) (k_d = -|k_d|); ``kd`` below is |k_d|. sat is the componentwise saturation
min(1, max(-1, .)), the finite-bandwidth form of sgn (Sec. 6, after Qu & Dawson); ``term="sign"``
is the paper's discontinuous law itself. Since G_pinv_hat is linear,
G_pinv_hat tau_hat + u_r = G_pinv_hat (tau_hat + k_d sat(r/eps)); eta is chosen for that total
generalized force: least squares eta_2 = G_perp_hat^T t_d (then t_hat = t_d + G_pinv_hat (tau_c - G_hat t_d)),
or min-max eta_inf by the real-time ``tot.allocation.MinMaxAllocator`` (Theorem 2: the largest
saturation margin).

Controllers: 'open-loop' (the plan: tau_hat from the reference state, no feedback), 'nominal'
(K_r, Lambda, k_d = 0), 'robust' (with u_r).

Defaults (stated): Lambda = lambda I and K_r = k_r diag(M_hat(q_d(0))) with
lambda = k_r = max(10, 5 / T) [1/s], T the reference duration (10 1/s for the two-link arm,
44 1/s for Plant 1's 0.11 s move); the boundary layer eps = DEFAULT_EPS = 0.05 [rad/s, or m/s
for translational coordinates], whatever |k_d| is (inside it the robust term is the linear
gain |k_d| / eps, outside it is |k_d|: a larger |k_d| acts more strongly in both); |k_d| from
the a-priori bound of (5) with a safety factor 1.5 (``tot.control.gains.apriori_condition``)
or by hand.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .. import allocation as alloc
from ..errors import TotError
from ..model import Model

CONTROLLERS = ("open-loop", "nominal", "robust")
ALLOCATORS = ("least_squares", "minmax")

DEFAULT_LAMBDA = 10.0  # lower limit, 1/s (the default is max(10, 5 / T))
DEFAULT_KR = 10.0
DEFAULT_EPS = 0.05     # the boundary layer of sat(r / eps) [rad/s or m/s], independent of |k_d|
TERMS = ("sat", "sign")


@dataclass
class Gains:
    """Lambda (n,) diagonal, K_r (n, n) positive definite, eps > 0, kd = |k_d| >= 0, term
    'sat' (sat(r / eps)) or 'sign' (sgn(r), the paper's law; no boundary layer)."""

    Lambda: np.ndarray
    K_r: np.ndarray
    eps: float
    kd: float
    term: str = "sat"

    def boundary_layer(self) -> float:
        """rho = sqrt(n eps |k_d| / (4 lambda_min(K_r))): outside ||r||_2 > rho, V1dot <= 0 when (5) holds.

        From V1dot <= -r^T K_r r + sum_i (|r_i| c - |k_d| r_i sat(r_i/eps)) with c <= |k_d| by (5):
        components with |r_i| >= eps add nothing, the others at most eps |k_d| / 4 each.
        For the sign term rho = 0 (V1dot <= -r^T K_r r everywhere)."""
        if self.term == "sign":
            return 0.0
        n = self.Lambda.size
        return float(np.sqrt(n * self.eps * self.kd / (4.0 * np.linalg.eigvalsh(self.K_r).min())))


def default_gains(model: Model, q0, lam: float | None = None, k_r: float | None = None,
                  eps: float | None = None, kd: float = 0.0, duration: float | None = None,
                  term: str = "sat") -> Gains:
    """The stated defaults (module doc) for whatever is None; ``duration`` the reference's T."""
    base = max(DEFAULT_LAMBDA, 5.0 / duration) if duration else DEFAULT_LAMBDA
    lam = base if lam is None else lam
    k_r = base if k_r is None else k_r
    Mh = model.eval("M", q0)
    eps = DEFAULT_EPS if eps is None else eps
    if term not in TERMS:
        raise TotError(f"robust term {term!r} is not one of {TERMS}")
    if lam <= 0 or k_r <= 0 or eps <= 0 or kd < 0:
        raise TotError(f"gains: need Lambda > 0, K_r > 0, eps > 0, k_d >= 0 (got {lam}, {k_r}, {eps}, {kd})")
    return Gains(np.full(model.n, float(lam)), k_r * np.diag(np.diag(Mh)), float(eps), float(kd), term)


def _law(model: Model, kind: str, gains: Gains) -> ca.Function:
    """One call per control step: in = [q, qdot, s, c (6 n)] with the reference piece
    q_d = sum_j c_j s^j; out = [t_ls (m), tau_c (n), tau_hat (n), r (n), u_r (m), G_hat (n m, column-major),
    G_pinv_hat (m n, column-major)]; t_ls is the least-squares allocation of tau_c = tau_hat + k_d sat(r/eps)."""
    n = model.n
    v = ca.SX.sym("in", 2 * n + 1 + 6 * n)
    q, qd, s = v[:n], v[n:2 * n], v[2 * n]
    C = [v[2 * n + 1 + j * n:2 * n + 1 + (j + 1) * n] for j in range(6)]
    q_d = sum((C[j] * s**j for j in range(6)), ca.SX.zeros(n))
    qd_d = sum((j * C[j] * s**(j - 1) for j in range(1, 6)), ca.SX.zeros(n))
    qdd_d = sum((j * (j - 1) * C[j] * s**(j - 2) for j in range(2, 6)), ca.SX.zeros(n))
    lam, K = ca.DM(gains.Lambda), ca.DM(gains.K_r)
    r = lam * (q - q_d) + (qd - qd_d)
    if kind == "open-loop":  # the plan: computed torque on the reference state, no feedback
        qc, qdc, lamc, Kc = q_d, qd_d, ca.DM.zeros(n), ca.DM.zeros(n, n)
    else:
        qc, qdc, lamc, Kc = q, qd, lam, K
    z, zd = qc - q_d, qdc - qd_d
    Y_phi = model.M(qc) @ (lamc * zd - qdd_d) + model.V(qc, qdc) @ (lamc * z - qd_d) - model.g(qc)
    tau = -Y_phi - Kc @ (lamc * z + zd)
    G = model.G(qc)
    pinv = G.T @ ca.solve(G @ G.T, ca.SX.eye(n))  # G^+ for full row rank (checked; SVD otherwise)
    unit = ca.sign(r) if gains.term == "sign" else ca.fmin(1, ca.fmax(-1, r / gains.eps))
    w = -gains.kd * unit if kind == "robust" and gains.kd > 0 else ca.SX.zeros(n)
    tau_c = tau + w
    t_d = ca.DM(alloc.TensionBox(model.t_min, model.t_max).t_d)
    t_ls = t_d + pinv @ (tau_c - G @ t_d)
    out = ca.vertcat(t_ls, tau_c, tau, r, pinv @ w, ca.vec(G), ca.vec(pinv))
    return ca.Function("law", [v], [out])


class Controller:
    """``controller(q, qd, q_d, qd_d, qdd_d) -> (t_hat (m,), info)`` on the nominal model;
    ``controller.step(q, qd, s, c)`` the same for a reference piece (simulator's fast path).

    info: tau_hat (n,), r (n,), u_r (m,) the robust part of t_hat, G_hat (n, m), pinv (m, n)."""

    def __init__(self, model: Model, kind: str, gains: Gains, allocator: str = "least_squares"):
        if kind not in CONTROLLERS:
            raise TotError(f"controller {kind!r} is not one of {CONTROLLERS}")
        if allocator not in ALLOCATORS:
            raise TotError(f"allocator {allocator!r} is not one of {ALLOCATORS}")
        if model.m == 0:
            raise TotError(f"{model.spec.name}: no tendons to control")
        self.model, self.kind, self.gains, self.allocator = model, kind, gains, allocator
        self.n, self.m = model.n, model.m
        self._fn = _law(model, kind, gains)
        self._t_d = alloc.TensionBox(model.t_min, model.t_max).t_d
        self._minmax = alloc.MinMaxAllocator(model.t_min, model.t_max) if allocator == "minmax" else None
        n, m = self.n, self.m
        self._cuts = np.cumsum([m, n, n, n, m, n * m])
        self.fallbacks = 0  # min-max steps that fell back to least squares (no admissible solution)

    def reset(self) -> None:
        if self._minmax is not None:
            self._minmax = alloc.MinMaxAllocator(self.model.t_min, self.model.t_max)
        self.fallbacks = 0

    def __call__(self, q, qd, q_d, qd_d, qdd_d):
        c = np.zeros((6, self.n))
        c[0], c[1], c[2] = q_d, qd_d, 0.5 * np.asarray(qdd_d)
        return self.step(q, qd, 0.0, c)

    def step(self, q, qd, s: float, c):
        n, m = self.n, self.m
        out = np.asarray(self._fn(np.concatenate([q, qd, [s], np.ravel(c)]))).ravel()
        t_ls, tau_c, tau, r, u_r, G, pinv = np.split(out, self._cuts)
        G = G.reshape(m, n).T
        pinv = pinv.reshape(n, m).T
        if not np.all(np.isfinite(pinv)) or np.abs(G @ pinv - np.eye(n)).max() > 1e-8:
            U, sv, Vt = np.linalg.svd(G, full_matrices=False)
            k = int(np.sum(sv > max(G.shape) * np.finfo(float).eps * sv[0]))
            pinv = (Vt[:k].T / sv[:k]) @ U[:, :k].T
            t_ls = self._t_d + pinv @ (tau_c - G @ self._t_d)
            u_r = pinv @ (tau_c - tau)
        t = t_ls
        if self._minmax is not None:
            t = self._minmax(G, tau_c).t
            if not np.all(np.isfinite(t)):
                self.fallbacks += 1
                t = t_ls
        return t, {"tau_hat": tau, "r": r, "u_r": u_r, "G_hat": G, "pinv": pinv}
