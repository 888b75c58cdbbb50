"""Percent-saturation maps (paper Sec. 4, Fig. 3): S of the min-max and least-squares
allocations over load and configuration (``tot saturation``, notebooks/02_allocation.py)."""
from __future__ import annotations

import math

import numpy as np

from .box import TensionBox
from .formulas import least_squares_batch
from .minmax import MinMaxAllocator


def one_dof_grid(model, tau_max: float, theta_deg: tuple[float, float], n_tau: int, n_theta: int | None = None):
    """S(eta_inf) and S(eta_2) (eq. 3) of a one-DOF model (q = [theta]) on a grid: returns tau / f_y
    (n_tau,) in [-tau_max, tau_max], theta (n_theta,) [deg] (1 degree steps by default) and
    S_inf, S_2 (n_theta, n_tau); f_y = max(f_y,i). S_inf by the min-max allocator (eta_inf,
    Theorem 2), S_2 of the least-squares tensions (eta_2, Corollary 2); inf where G t = tau
    has no solution."""
    f_y = float(np.max(model.t_max))
    tau = np.linspace(-tau_max, tau_max, n_tau)
    if n_theta is None:
        n_theta = max(int(round(theta_deg[1] - theta_deg[0])) + 1, 2)
    th = np.linspace(theta_deg[0], theta_deg[1], n_theta)
    alloc = MinMaxAllocator(model.t_min, model.t_max)
    S_inf = np.empty((th.size, tau.size))
    Gs = np.empty((th.size, 1, model.m))
    for i, thd in enumerate(th):
        G = model.eval("G", [math.radians(thd)])
        Gs[i] = G
        for j, tj in enumerate(tau):
            S_inf[i, j] = alloc(G, np.array([tj * f_y])).S
    Gb = np.repeat(Gs, tau.size, axis=0)
    taub = np.tile(tau * f_y, th.size)[:, None]
    t2 = least_squares_batch(Gb, taub, model.t_min, model.t_max)
    S_2 = TensionBox(model.t_min, model.t_max).saturation(t2).reshape(th.size, tau.size)
    return tau, th, S_inf, S_2
