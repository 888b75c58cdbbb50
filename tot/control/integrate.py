"""CasADi CVODES integrators of the true plant over one control (or record) interval.

The interval [t0, t0 + h] is mapped to tau in [0, 1] (dx/dtau = h f), so one integrator serves
every interval length. CVODES tolerances: reltol 1e-9, abstol 1e-11 (BDF with Newton). The
zero-order-hold step defaults to fixed-step RK4 with 4 substeps (0.25 ms at 1 kHz, and at
most T_a / 20), which agrees with CVODES at reltol 1e-12 to about 1e-12 on the shipped plants
(tests/test_control.py); CVODES is there for checking (``integrator="cvodes"``).
The disturbance is linear in t across an interval, between its values at both ends.

* ``zoh``: the tendon command u is a parameter (held); f = u (ideal) or T_a fdot = u - f.
* ``closed``: the Sec. 6 law with least-squares allocation runs inside the right-hand side
  (continuous control), the reference being the interval's quintic piece.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..allocation.box import TensionBox
from ..model import Model
from .plant import Plant

RELTOL, ABSTOL = 1e-9, 1e-11


def _accel(plant: Plant, q, qd, f, d):
    mdl = plant.model
    rhs = mdl.G(q) @ f - mdl.V(q, qd) @ qd - mdl.g(q) - d
    return ca.solve(mdl.M(q), rhs)


def _opts(reltol, abstol):
    return {"reltol": reltol, "abstol": abstol, "max_num_steps": 100000}


def zoh_integrator(plant: Plant, reltol: float = RELTOL, abstol: float = ABSTOL, method: str = "rk4",
                   substeps: int = 4, fine: bool = False) -> ca.Function:
    """F(x0, p) -> xf with p = [t0, h, u (m), d0 (n), d1 (n)]; ``fine`` (rk4): F(x0, p) -> (xf,
    the states at the ends of the substeps, (nx, substeps)), the fine grid of the diagnostics.

    method 'rk4': classical Runge-Kutta, ``substeps`` fixed steps per interval (one compiled SX
    function, the fast default; with the control held the interval's dynamics are smooth and
    non-stiff); 'cvodes': CVODES with reltol / abstol."""
    n, m = plant.n, plant.m
    T_a = plant.tendons.T_a
    lag = T_a > 0
    x = ca.SX.sym("x", 2 * n + (m if lag else 0))
    tau = ca.SX.sym("tau")
    t0, h = ca.SX.sym("t0"), ca.SX.sym("h")
    u, d0, d1 = ca.SX.sym("u", m), ca.SX.sym("d0", n), ca.SX.sym("d1", n)
    q, qd = x[:n], x[n:2 * n]
    f = x[2 * n:] if lag else u
    qdd = _accel(plant, q, qd, f, d0 + (d1 - d0) * tau)
    xdot = ca.vertcat(qd, qdd, (u - f) / T_a) if lag else ca.vertcat(qd, qdd)
    p = ca.vertcat(t0, h, u, d0, d1)
    if method == "cvodes":
        F = ca.integrator("zoh", "cvodes", {"x": x, "t": tau, "p": p, "ode": h * xdot}, 0.0, 1.0,
                          _opts(reltol, abstol))
        return ca.Function("zoh_step", [x, p], [F(x0=x, p=p)["xf"]])
    if method != "rk4":
        raise ValueError(f"integrator method {method!r}: 'rk4' or 'cvodes'")
    ode = ca.Function("ode", [x, tau, p], [h * xdot])
    X, dt = x, 1.0 / substeps
    subs = []
    for i in range(substeps):
        t = i * dt
        k1 = ode(X, t, p)
        k2 = ode(X + 0.5 * dt * k1, t + 0.5 * dt, p)
        k3 = ode(X + 0.5 * dt * k2, t + 0.5 * dt, p)
        k4 = ode(X + dt * k3, t + dt, p)
        X = X + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        subs.append(X)
    if fine:
        return ca.Function("zoh_step_fine", [x, p], [X, ca.horzcat(*subs)])
    return ca.Function("zoh_step", [x, p], [X])


def closed_integrator(plant: Plant, nominal: Model, kind: str, reltol: float = RELTOL,
                      abstol: float = ABSTOL, term: str = "sat") -> ca.Function:
    """F(x0, p) -> xf with p = [t0, h, t_k, c (6 n, row-major), Lambda (n), K_r (n n), |k_d|, eps, d0, d1]."""
    n, m = plant.n, plant.m
    T_a = plant.tendons.T_a
    lag = T_a > 0
    x = ca.SX.sym("x", 2 * n + (m if lag else 0))
    tau = ca.SX.sym("tau")
    t0, h, tk = ca.SX.sym("t0"), ca.SX.sym("h"), ca.SX.sym("tk")
    c = ca.SX.sym("c", 6 * n)
    lam, K = ca.SX.sym("lam", n), ca.SX.sym("K", n * n)
    kd, eps = ca.SX.sym("kd"), ca.SX.sym("eps")
    d0, d1 = ca.SX.sym("d0", n), ca.SX.sym("d1", n)
    q, qd = x[:n], x[n:2 * n]
    s = t0 + h * tau - tk
    C = [c[j * n:(j + 1) * n] for j in range(6)]
    q_d = sum((C[j] * s**j for j in range(6)), ca.SX.zeros(n))
    qd_d = sum((j * C[j] * s**(j - 1) for j in range(1, 6)), ca.SX.zeros(n))
    qdd_d = sum((j * (j - 1) * C[j] * s**(j - 2) for j in range(2, 6)), ca.SX.zeros(n))
    Km = ca.reshape(K, n, n).T
    if kind == "open-loop":
        qc, qdc, lamc, Kc = q_d, qd_d, ca.SX.zeros(n), ca.SX.zeros(n, n)
    else:
        qc, qdc, lamc, Kc = q, qd, lam, Km
    z, zd = qc - q_d, qdc - qd_d
    r = lamc * z + zd
    Y_phi = nominal.M(qc) @ (lamc * zd - qdd_d) + nominal.V(qc, qdc) @ (lamc * z - qd_d) - nominal.g(qc)
    tau_c = -Y_phi - Kc @ r
    if kind == "robust":
        tau_c = tau_c - kd * (ca.sign(r) if term == "sign" else ca.fmin(1, ca.fmax(-1, r / eps)))
    Gh = nominal.G(qc)
    t_d = ca.DM(TensionBox(nominal.t_min, nominal.t_max).t_d)
    t_hat = t_d + Gh.T @ ca.solve(Gh @ Gh.T, tau_c - Gh @ t_d)
    u = ca.fmin(ca.DM(plant.tendons.f_y), ca.fmax(ca.DM(plant.tendons.t_min), t_hat))
    f = x[2 * n:] if lag else u
    qdd = _accel(plant, q, qd, f, d0 + (d1 - d0) * tau)
    xdot = ca.vertcat(qd, qdd, (u - f) / T_a) if lag else ca.vertcat(qd, qdd)
    p = ca.vertcat(t0, h, tk, c, lam, K, kd, eps, d0, d1)
    dae = {"x": x, "t": tau, "p": p, "ode": h * xdot}
    F = ca.integrator("closed", "cvodes", dae, 0.0, 1.0, _opts(reltol, abstol))
    return ca.Function("closed_step", [x, p], [F(x0=x, p=p)["xf"]])


def closed_params(t0, h, tk, c, lam, K, kd, eps, d0, d1) -> np.ndarray:
    return np.concatenate([[t0, h, tk], np.asarray(c).ravel(), lam, np.asarray(K).ravel(), [kd, eps], d0, d1])
