"""The gain |k_d| of the robust term (Sec. 6): condition (5) on the true plant along the reference
(``gain_from_condition``, a diagnostic), its a-priori bound over the parameter box
(``apriori_condition``), and the largest gain the tension headroom of the plan allows
(``kd_headroom``)."""
from __future__ import annotations

import numpy as np

from .. import allocation as alloc
from ..problem import Problem
from .plant import Plant
from .reference import Reference


def _inverse_dynamics(model, ref: Reference):
    """tau (N, n) and G (N, n, m) of ``model`` along the reference samples."""
    N = len(ref.time)
    tau, G = model.mapped("inverse_dynamics", N)(ref.q_samples.T, ref.qdot_samples.T, ref.qddot_samples.T)
    return np.asarray(tau).T, model.unstack_G(G, N)


def _nominal_plan(nom, ref: Reference, allocator: str):
    """tau_hat, G_hat and the nominal allocation t_hat along the reference samples."""
    tau_h, G_h = _inverse_dynamics(nom, ref)
    if allocator == "minmax":
        a = alloc.MinMaxAllocator(nom.t_min, nom.t_max)
        return tau_h, G_h, np.array([a(G, tau).t for G, tau in zip(G_h, tau_h)])
    return tau_h, G_h, alloc.least_squares_batch(G_h, tau_h, nom.t_min, nom.t_max)


def gain_from_condition(problem: Problem, plant: Plant, ref: Reference, allocator: str = "least_squares",
                        d_bound: float = 0.0) -> tuple[float, float, float]:
    """The gain condition (5) evaluated along the reference (z = 0):

        |k_d| >= ||d_t||_inf / (1 - g_bar),  d_t = d_w + tau_tilde + (G_hat - G) t_hat,
        g_bar = max ||G G_hat^+ - I||_inf

    with ||d_w|| <= d_bound, tau_tilde = tau - tau_hat the standard error of the computed torque
    (true minus nominal), t_hat the nominal allocation. Uses the true plant (a simulation knows
    it): returns (required |k_d|, max ||d_t - d_w||_inf, g_bar); inf if g_bar >= 1."""
    nom, tru = problem.model, plant.model
    tau_h, G_h, t = _nominal_plan(nom, ref, allocator)
    tau_t, G_t = _inverse_dynamics(tru, ref)
    d = tau_t - tau_h + np.einsum("knm,km->kn", G_h - G_t, t)
    d_max = float(np.max(np.abs(d)))
    I = np.eye(nom.n)
    g_bar = max(float(np.max(np.sum(np.abs(Gt @ np.linalg.pinv(Gh) - I), axis=1))) for Gt, Gh in zip(G_t, G_h))
    need = (d_max + d_bound) / (1.0 - g_bar) if g_bar < 1 else float("inf")
    return need, d_max, g_bar


def apriori_condition(problem: Problem, ref: Reference, P: float, d_bound: float = 0.0,
                      allocator: str = "least_squares") -> dict:
    """Condition (5) from an a-priori bound of the uncertainty (the plant's error not known,
    only its size): every parameter within a relative error P (positions within P l_c, as
    ``perturb_spec``) and ||d_w||_inf <= d_bound. To first order in P, d_t - d_w and
    E = G G_hat^+ - I are linear in the parameter errors, so over the whole parameter box

        ||d_t||_inf <= max_k max_i sum_p |d_t,i(p; s_k)| + d_bound,
        g_bar      <= max_k max_i sum_j sum_p |E_ij(p; s_k)|,

    with d_t(p), E(p) the changes made by parameter p alone at +P (one model per parameter,
    along the reference). Returns {kd_required, d_bound (model part), g_bar, parameters}; the
    bound is first order (the O(P^2) terms are not covered): reported as such."""
    from ..model import build_model
    from .plant import perturb_spec

    nom = problem.model
    N = len(ref.time)
    tau_h, G_h, t = _nominal_plan(nom, ref, allocator)
    pinv = np.linalg.pinv(G_h)
    D = np.zeros_like(tau_h)
    E = np.zeros((N, nom.n, nom.n))
    count = len(perturb_spec(nom.spec, 0.5, 0)[1]) if P > 0 else 0
    for i in range(count):
        spec_i, _ = perturb_spec(nom.spec, P, 0, only=i)
        tau_t, G_t = _inverse_dynamics(build_model(spec_i), ref)
        D += np.abs(tau_t - tau_h + np.einsum("knm,km->kn", G_h - G_t, t))
        E += np.abs(np.einsum("knm,kmj->knj", G_t - G_h, pinv))
    d_max = float(np.max(D)) if count else 0.0
    g_bar = float(np.max(np.sum(E, axis=2))) if count else 0.0
    need = (d_max + d_bound) / (1.0 - g_bar) if g_bar < 1 else float("inf")
    return {"kd_required": need, "d_bound": d_max, "g_bar": g_bar, "parameters": count}


def kd_headroom(problem: Problem, ref: Reference, allocator: str = "least_squares") -> float:
    """The largest |k_d| whose robust term fits the tension headroom the plan leaves: along the
    reference, u_r = k_d G_pinv_hat sat(r / eps) with sat saturated on any one coordinate
    (|sat_i| = 1) stays inside t_min <= t_hat + u_r <= f_y,

        |k_d| <= min_k min_j min(f_y,j - t_hat,j, t_hat,j - t_min,j) / max_i |G_pinv_hat,ji|.

    Nominal model only (what a controller knows); the default when (5) cannot hold a priori."""
    nom = problem.model
    _, G_h, t = _nominal_plan(nom, ref, allocator)
    head = np.minimum(nom.t_max - t, t - nom.t_min)
    col = np.max(np.abs(np.linalg.pinv(G_h)), axis=2)
    with np.errstate(divide="ignore"):
        return float(max(np.min(head / col), 0.0))
