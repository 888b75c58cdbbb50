"""Closed-loop simulation: true plant, tendon actuators, controller at a control rate.

At rate R (default 1000 Hz) the controller runs at t_k = k / R on the measured state and its
tension command is held until t_k+1: the feedback computed at t_k plus what the plan means over
[t_k, t_k+1] (its exact average, ``held_plan``; ``hold="sample"``: the plan's value at t_k); the plant is stepped by fixed-step RK4
(4 substeps, at most T_a / 20; ``integrator="cvodes"`` for CVODES at reltol 1e-9, abstol 1e-11),
see ``integrate``. rate = 0 (``None``) runs the controller continuously inside the right-hand
side (least-squares allocation, CVODES) and records at 1 kHz and at every reference sample time.
The state is (q, qdot) plus the tendon forces f when T_a > 0. The plant starts on the reference,
q(0) = q_d(0) (+ ``q0_offset``, ``--initial-error``), qdot(0) = qdot_d(0), the actuators at their first (clipped) command.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from .. import allocation as alloc
from ..errors import TotError
from ..problem import Problem
from .controller import Controller, default_gains
from .gains import _inverse_dynamics, apriori_condition, gain_from_condition, kd_headroom
from .integrate import ABSTOL, RELTOL, closed_integrator, closed_params, zoh_integrator
from .plant import Plant, make_plant
from .reference import Reference

RTOL, ATOL = RELTOL, ABSTOL


@dataclass
class SimResult:
    """Samples at the control instants (or record times when continuous) and the summary numbers.

    ``stats`` (the JSON summary): max_tracking_error / final_tracking_error (max_i abs(z_i), over the
    run / at the end; rad, or m for free-bar coordinates), clipped_steps (samples with a clipped
    tendon command), min_margin (smallest gamma of the commanded tensions, N; negative: beyond a
    bound), lyapunov_increase (largest V1(k+1) - V1(k) over consecutive points of the fine grid,
    the integrator's substeps, lyapunov_grid_dt apart, both outside the boundary layer
    norm(r)_2 > rho, J; negative: V1 fell at every such step; 0 if r never left it; with
    lyapunov_steps_outside such steps, lyapunov_steps_increasing of them with V1 rising;
    lyapunov_increase_control_instants the same at the control instants only),
    lyapunov_increase_inside (the same inside the layer), max_tension_rate (of the commands, N/s),
    gain_condition (max norm(d_t)_inf / ((1 - g_bar) abs(k_d)) along the run with the true plant's
    d_t: a diagnostic; kd_required_apriori / condition_5_holds_apriori: (5) from the a-priori
    bound of the uncertainty, ``apriori_condition``, what k_d is chosen by; kd_source: how
    k_d was chosen, kd_headroom: ``kd_headroom``, the cap when (5) cannot hold a priori),
    error_bound / ultimate_error_bound (boundary-layer predictions for max abs(z) and for abs(z)
    after the transient), kd, kd_required, g_bar, timing."""

    problem: str
    controller: str
    allocator: str
    reference: str
    config: dict
    time: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_d: np.ndarray
    z: np.ndarray
    r: np.ndarray
    V1: np.ndarray
    t_cmd: np.ndarray        # commanded tensions t_hat (before clipping)
    t_applied: np.ndarray    # the tendon forces f acting on the plant
    t_plan: np.ndarray       # the plan at the same times (``planned_tensions``)
    clipped: np.ndarray      # per sample: some command was clipped
    gamma: np.ndarray        # saturation margin of t_hat (Corollary 1), N
    S: np.ndarray            # saturation S(t_hat)
    d_t: np.ndarray          # ||d_t||_inf, the total disturbance of Sec. 6 along the run
    g_bar: np.ndarray        # ||G G_hat^+ - I||_inf along the run
    t_min: np.ndarray
    t_max: np.ndarray
    stats: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """The JSON summary (keys are a contract: add freely, never rename or drop)."""
        return {"problem": self.problem, "controller": self.controller, "allocator": self.allocator,
                "reference": self.reference, **{k: _num(v) for k, v in self.stats.items()},
                "config": {k: _num(v) for k, v in self.config.items()}}

    @property
    def max_tracking_error(self) -> float:
        return self.stats["max_tracking_error"]


def _num(x):
    if isinstance(x, (bool, str, type(None))):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    try:
        x = float(x)
    except (TypeError, ValueError):
        return str(x)
    return x if np.isfinite(x) else None


def planned_tau(problem: Problem, ref: Reference) -> np.ndarray:
    """Planned generalized forces at the reference samples (nominal inverse dynamics), (N, n)."""
    return _inverse_dynamics(problem.model, ref)[0]


def planned_tensions(problem: Problem, ref: Reference, times, allocator: str) -> np.ndarray:
    """The plan at any times: the nominal inverse dynamics of the reference allocated like the
    controller does (least squares or min-max); equals the Result's tensions at its samples."""
    nom = problem.model
    q, qd, qdd = ref.sample(times)
    N = len(q)
    tau, G = nom.mapped("inverse_dynamics", N)(q.T, qd.T, qdd.T)
    tau, G = np.asarray(tau).T, nom.unstack_G(G, N)
    if allocator == "minmax":
        a = alloc.MinMaxAllocator(nom.t_min, nom.t_max)
        return np.array([a(Gk, tk).t for Gk, tk in zip(G, tau)])
    return alloc.least_squares_batch(G, tau, nom.t_min, nom.t_max)


HOLDS = ("average", "sample")
_GL5 = np.polynomial.legendre.leggauss(5)


def held_plan(problem: Problem, ref: Reference, times, allocator: str, T_a: float = 0.0) -> np.ndarray:
    """What the plan means over each control period [t_k, t_k+1]: the exact average of the
    planned tensions (``planned_tensions``), Gauss-Legendre (5 points) on every piece between
    the reference's samples (where a bang-bang plan jumps), (K, m) for the K periods. With a
    tendon lag T_a fdot = u - f the plan's lag inverse u = t + T_a tdot is averaged instead:
    mean(t) + T_a (t(t_k+1^-) - t(t_k^+)) / h (no derivative taken; a jump inside a period
    contributes T_a jump / h)."""
    times = np.asarray(times, float)
    inner = ref.time[(ref.time > times[0]) & (ref.time < times[-1])]
    brk = np.union1d(times, inner)
    a, b = brk[:-1], brk[1:]
    x, w = _GL5
    pts = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * x[None, :]).ravel()
    ten = planned_tensions(problem, ref, pts, allocator).reshape(len(a), len(x), -1)
    piece = np.einsum("j,kjm->km", 0.5 * w, ten) * (b - a)[:, None]  # integral over each piece
    step = np.searchsorted(times, a, side="right") - 1
    h = np.diff(times)
    avg = np.zeros((len(h), ten.shape[2]))
    np.add.at(avg, step, piece)
    avg /= h[:, None]
    if T_a > 0:
        eps = 1e-9 * float(np.min(h))
        ends = planned_tensions(problem, ref, np.r_[times[:-1] + eps, times[1:] - eps], allocator)
        avg += T_a * (ends[len(h):] - ends[:len(h)]) / h[:, None]
    return avg




def _fine_lyapunov(plant: Plant, ref: Reference, gains, rho: float, times, X, fine_x):
    """V1 = r^T M r / 2 on the substep grid: (max increase over fine steps with both ends
    outside ||r||_2 > rho, the same inside, number of such outside steps, of them increasing, dt)."""
    n = plant.n
    sub = fine_x[0].shape[0]
    h = np.diff(times)[:len(fine_x)]
    tf = np.concatenate([[times[0]]] + [times[k] + h[k] * np.arange(1, sub + 1) / sub for k in range(len(fine_x))])
    Xf = np.vstack([X[:1]] + fine_x)
    Q, QD = Xf[:, :n], Xf[:, n:2 * n]
    Qd, QDd, _ = ref.sample(tf)
    r = gains.Lambda * (Q - Qd) + (QD - QDd)
    M = plant.terms_batch(Q, QD)[0]
    V1 = 0.5 * np.einsum("ki,kij,kj->k", r, M, r)
    out = np.linalg.norm(r, axis=1) > rho
    both, inside = out[:-1] & out[1:], ~out[:-1] & ~out[1:]
    dV = np.diff(V1)
    return (float(np.max(dV[both])) if np.any(both) else 0.0, float(np.max(dV[inside])) if np.any(inside) else 0.0,
            int(np.sum(both)), int(np.sum(dV[both] > 0)), float(np.min(np.diff(tf))))


def simulate(problem: Problem, reference, *, controller: str = "robust", allocator: str | None = None,
             uncertainty: float = 0.0, disturbance: float = 0.0, disturbance_kind: str = "sine",
             disturbance_freq: float = 2.0, T_a: float = 0.0, seed: int = 0, rate: float | None = 1000.0,
             t_end: float | None = None, lam: float | None = None, k_r: float | None = None,
             eps: float | None = None, kd: float | str = "auto", kd_factor: float = 1.5,
             plant: Plant | None = None, q0_offset=None, integrator: str = "rk4", rtol: float = RTOL,
             atol: float = ATOL, hold: str = "average", lag_feedforward: bool = True,
             robust_term: str = "sat", fine: bool = True) -> SimResult:
    """Track ``reference`` (any Result with time, q, qdot, qddot, tensions samples) on a true plant.

    uncertainty P: relative parameter error of the plant (seeded by ``seed``); disturbance D:
    amplitude of d_w as a fraction of the peak planned |tau_i| per coordinate (kind 'constant',
    'sine' at ``disturbance_freq`` Hz, 'noise' band-limited to ``disturbance_freq`` Hz);
    T_a: tendon time constant (s). controller: 'open-loop', 'nominal', 'robust'; allocator:
    'least_squares' (eta_2) or 'minmax' (eta_inf); default from the problem's allocation mode.
    kd: |k_d| (N or N m), or 'auto': kd_factor times the a-priori bound of condition (5) along
    the reference (``apriori_condition``; if its g_bar >= 1, where (5) cannot hold, kd_factor
    times the bound on ||d_t||_inf, at most ``kd_headroom``: stats kd_source). rate: control rate in Hz (zero-order hold), 0 or None:
    continuous (CVODES, least squares). q0_offset: initial error z(0) (default 0: start on the
    reference). integrator: 'rk4' (default) or 'cvodes' for the
    zero-order-hold steps. t_end: default the reference duration + max(0.25 s, 25 %).
    hold: what is held over a control period: 'average' (default) the feedback computed at
    t_k plus the plan's exact average over the period in place of its value at t_k
    (``held_plan``), 'sample' the controller's value at t_k as it is (the plan sampled).
    lag_feedforward: with T_a > 0, the held plan is that of the lag inverse t + T_a tdot
    (T_a taken as known), so that the tendon forces f follow the plan.
    robust_term: 'sat' (sat(r / eps), eps default DEFAULT_EPS, independent of |k_d|) or 'sign'
    (the paper's sgn(r); with a control rate only). kd 'auto' is kd_factor times the a-priori
    bound of (5) (``apriori_condition``: P = uncertainty, D given); the true plant's ratio
    (``gain_from_condition``, ``gain_condition``) is reported as a diagnostic.
    fine: evaluate V1 on the integrator's substeps (rk4), not only at the control instants.
    """
    t0_wall = _time.perf_counter()
    if not problem.has_tendons:
        raise TotError(f"{problem.name}: no tendons, nothing to simulate")
    ref = reference if isinstance(reference, Reference) else Reference(reference)
    if ref.n != problem.model.n:
        raise TotError(f"reference has {ref.n} coordinates, the problem {problem.model.n}")
    allocator = allocator or ("least_squares" if problem.allocation == "least_squares" else "minmax")
    t_end = ref.t_end + max(0.25, 0.25 * ref.t_end) if t_end is None else float(t_end)
    if t_end <= 0:
        raise TotError(f"t_end = {t_end}: must be positive")
    if rate is not None and not rate >= 0:
        raise TotError(f"control rate {rate}: must be >= 0 Hz (0: continuous)")
    if hold not in HOLDS:
        raise TotError(f"hold {hold!r} is not one of {HOLDS}")
    nom = problem.model
    n, m = nom.n, nom.m
    peak = np.max(np.abs(planned_tau(problem, ref)), axis=0)
    if plant is None:
        plant = make_plant(nom, uncertainty, seed, disturbance_kind, disturbance * peak, disturbance_freq,
                           t_end + 0.1, T_a)
    need, d_model, g_bar_ref = gain_from_condition(problem, plant, ref, allocator, plant.disturbance.bound)
    prior = apriori_condition(problem, ref, uncertainty, plant.disturbance.bound, allocator) \
        if controller == "robust" else {"kd_required": float("nan"), "d_bound": float("nan"),
                                          "g_bar": float("nan"), "parameters": 0}
    head = kd_headroom(problem, ref, allocator) if controller == "robust" else float("nan")
    kd_source = "given" if kd != "auto" else ("none" if controller != "robust" else "a-priori (5)")
    if kd == "auto":
        # (5) from the a-priori bound; it cannot hold when g_bar >= 1 (the G error alone can
        # undo u_r): then k_d covers ||d_t|| as if g_bar were 0 (kd_required_apriori = inf),
        # at most what the tension headroom allows (``kd_headroom``), so the default does not saturate
        if np.isfinite(prior["kd_required"]):
            kd_val = kd_factor * prior["kd_required"] if controller == "robust" else 0.0
        else:
            kd_val = kd_factor * (prior["d_bound"] + plant.disturbance.bound) if controller == "robust" else 0.0
            if kd_val > head:
                kd_val, kd_source = head, "tension headroom ((5) cannot hold a priori)"
    else:
        kd_val = float(kd) if controller == "robust" else 0.0
    gains = default_gains(nom, ref(0.0)[0], lam, k_r, eps, kd_val, ref.t_end, robust_term)
    ctrl = Controller(nom, controller, gains, allocator)
    rho = gains.boundary_layer()
    T_a = plant.tendons.T_a
    lag = T_a > 0
    dist, tend = plant.disturbance, plant.tendons
    continuous = not rate
    if continuous:
        times = np.union1d(np.arange(0.0, t_end, 1e-3), ref.time[ref.time < t_end])
        times = np.append(times, t_end) if times[-1] < t_end - 1e-12 else times
    else:
        K = int(round(t_end * rate))
        times = np.arange(K + 1) / float(rate)

    q0, qd0, _ = ref(0.0)
    if q0_offset is not None:
        q0 = q0 + np.broadcast_to(np.asarray(q0_offset, dtype=float), (n,))
    cmd0, _ = ctrl(q0, qd0, *ref(0.0))
    f0, _ = tend.clip(cmd0)
    ctrl.reset()
    x = np.concatenate([q0, qd0, f0]) if lag else np.concatenate([q0, qd0])
    if continuous:
        if allocator != "least_squares":
            raise TotError("continuous control runs least-squares allocation only; give a control rate "
                           "for the min-max allocator")
        if robust_term == "sign" and controller == "robust":
            raise TotError("the sign robust term is discontinuous: give a control rate (continuous control "
                           "runs the saturated term only)")
        F = closed_integrator(plant, nom, controller, rtol, atol, robust_term)
    else:
        sub = max(4, int(np.ceil(20.0 / (rate * T_a)))) if lag else 4
        fine = fine and integrator == "rk4"
        F = zoh_integrator(plant, rtol, atol, integrator, sub, fine=fine)
    fine = fine and not continuous
    fine_x = []  # the states at the substeps (fine grid of the V1 diagnostics)

    N = len(times)
    ff = np.zeros((N, m))  # added to the controller's command at t_k: held plan - plan(t_k)
    held = "continuous" if continuous else hold
    if not continuous and hold == "average":
        ff[:-1] = held_plan(problem, ref, times, allocator, T_a if lag_feedforward else 0.0) \
            - planned_tensions(problem, ref, times[:-1], allocator)
        held = "plan average + feedback at t_k" + (" (lag inverse)" if lag and lag_feedforward else "")
    X = np.zeros((N, x.size))
    cmds, forces = np.zeros((N, m)), np.zeros((N, m))
    taus, urs, dws = np.zeros((N, n)), np.zeros((N, m)), np.zeros((N, n))
    Ghs = np.zeros((N, n, m))
    pinvs = np.zeros((N, m, n))
    clipped_flags = np.zeros(N, dtype=bool)
    lamv, Kr = gains.Lambda, gains.K_r
    t_ctrl = 0.0
    d_now = dist(0.0)
    for k, tk in enumerate(times):
        q, qd = x[:n], x[n:2 * n]
        c0 = _time.perf_counter()
        t_piece, cc = ref.piece(tk)
        cmd, info = ctrl.step(q, qd, tk - t_piece, cc)
        cmd = cmd + ff[k]
        u, clipped = tend.clip(cmd)
        t_ctrl += _time.perf_counter() - c0
        X[k], cmds[k], clipped_flags[k], dws[k] = x, cmd, clipped, d_now
        forces[k] = x[2 * n:] if lag else u
        taus[k], urs[k], Ghs[k], pinvs[k] = info["tau_hat"], info["u_r"], info["G_hat"], info["pinv"]
        if k == N - 1:
            break
        t1 = times[k + 1]
        d_next = dist(t1)
        if continuous:
            t_piece, cc = ref.piece(tk, start=True)
            p = closed_params(tk, t1 - tk, t_piece, cc, lamv, Kr, gains.kd, gains.eps, d_now, d_next)
        else:
            p = np.concatenate([[tk, t1 - tk], u, d_now, d_next])
        try:
            if fine:
                xf, xs = F(x, p)
                x = np.asarray(xf).ravel()
                fine_x.append(np.asarray(xs).T)
            else:
                x = np.asarray(F(x, p)).ravel()
        except RuntimeError as err:
            raise TotError(f"integration failed at t = {tk:.6g}: {str(err).splitlines()[-1]}") from None
        d_now = d_next
        if not np.all(np.isfinite(x)):
            raise TotError(f"simulation diverged at t = {tk:.6g}")
    wall = _time.perf_counter() - t0_wall

    # diagnostics, vectorized over the samples
    Q, QD = X[:, :n], X[:, n:2 * n]
    Qd, QDd, QDDd = ref.sample(times)
    z, zd = Q - Qd, QD - QDd
    r = lamv * z + zd
    M, Vm, g, G = plant.terms_batch(Q, QD)
    V1 = 0.5 * np.einsum("ki,kij,kj->k", r, M, r)
    I_n = np.eye(n)
    gb = np.max(np.sum(np.abs(G @ pinvs - I_n), axis=2), axis=1)
    if controller != "open-loop":
        tau_need = (np.einsum("kij,kj->ki", M, QDDd - lamv * zd) + np.einsum("kij,kj->ki", Vm, QDd - lamv * z) + g)
        t_a = cmds - urs
        d_t = (dws + tau_need - (taus + r @ Kr.T) + np.einsum("kij,kj->ki", Ghs - G, t_a)
               + np.einsum("kij,kj->ki", G, cmds - forces))
        dt_norm = np.max(np.abs(d_t), axis=1)
    else:
        dt_norm = np.full(N, np.nan)
    box = alloc.TensionBox(tend.t_min, tend.f_y)  # the plant's actuators
    gam, S = box.gamma(cmds), box.saturation(cmds)
    clip_count = int(np.sum(np.clip(cmds, tend.t_min, tend.f_y) != cmds))
    plan = planned_tensions(problem, ref, times, allocator)
    during = times <= ref.t_end + 1e-12
    rn = np.linalg.norm(r, axis=1)
    outside = rn > rho
    both = outside[:-1] & outside[1:]
    dV = np.diff(V1)
    lyap_coarse = float(np.max(dV[both])) if np.any(both) else 0.0  # negative: V1 fell at every such step
    inside = ~outside[:-1] & ~outside[1:]
    lyap_in = float(np.max(dV[inside])) if np.any(inside) else 0.0
    lyap, lyap_steps, lyap_up = lyap_coarse, int(np.sum(both)), int(np.sum(dV[both] > 0))
    fine_dt = float(np.min(np.diff(times)))
    if fine and fine_x:
        lyap, lyap_in, lyap_steps, lyap_up, fine_dt = _fine_lyapunov(plant, ref, gains, rho, times, X, fine_x)
    eig = np.linalg.eigvalsh(M)
    m_lo, m_hi = float(eig[:, 0].min()), float(eig[:, -1].max())
    # V1(t) <= max(V1(0), m_hi rho^2 / 2) while (5) holds, so |r| <= r_sup; zdot = -Lambda z + r
    r_sup = np.sqrt(max(2.0 * V1[0], m_hi * rho**2) / m_lo)
    z_bound = float(np.max(np.abs(z[0]))) + r_sup / float(np.min(lamv))
    dts = np.diff(times)
    kd_gain = gains.kd
    closed = kd_gain > 0 and controller != "open-loop"
    stats = {
        "max_tracking_error": float(np.max(np.abs(z))),
        "final_tracking_error": float(np.max(np.abs(z[-1]))),
        "rms_tracking_error": float(np.sqrt(np.mean(z**2))),
        "clipped_steps": int(np.sum(clipped_flags)),
        "clipped_tendon_steps": clip_count,
        "steps": int(N),
        "min_margin": float(np.min(gam)),
        "max_saturation": float(np.max(S)),
        "lyapunov_increase": lyap,
        "lyapunov_increase_control_instants": lyap_coarse,
        "lyapunov_steps_outside": lyap_steps,
        "lyapunov_steps_increasing": lyap_up,
        "lyapunov_grid_dt": fine_dt,
        "lyapunov_increase_rel": lyap / max(float(np.max(V1)), 1e-300),
        "lyapunov_increase_inside": lyap_in,
        "max_V1": float(np.max(V1)),
        "max_tension_rate": float(np.max(np.abs(np.diff(cmds, axis=0)) / dts[:, None])),
        "max_force_rate": float(np.max(np.abs(np.diff(forces, axis=0)) / dts[:, None])),
        "max_plan_deviation_rel": float(np.max(np.abs(cmds - plan - ff)[during]) / np.max(tend.f_y)),
        "max_r": float(np.max(rn)),
        "kd": kd_gain,
        "kd_required": need,
        "kd_required_apriori": prior["kd_required"],
        "model_error_bound_apriori": prior["d_bound"],
        "g_bar_apriori": prior["g_bar"],
        "apriori_parameters": prior["parameters"],
        "condition_5": "a-priori, first order in P" if controller == "robust" else "none",
        "kd_source": kd_source,
        "kd_headroom": head,
        "condition_5_holds_apriori": bool(kd_gain >= prior["kd_required"]) if controller == "robust" else False,
        "robust_term": robust_term,
        "initial_error": float(np.max(np.abs(z[0]))),
        "model_error_bound": d_model,
        "disturbance_bound": dist.bound,
        "g_bar": g_bar_ref,
        "gain_condition": float(np.max(dt_norm / (1.0 - gb))) / kd_gain if closed else float("nan"),
        "boundary_layer": rho,
        "error_bound": z_bound if closed else float("nan"),
        "ultimate_error_bound": rho * np.sqrt(m_hi / m_lo) / float(np.min(lamv)) if closed else float("nan"),
        "steps_outside_boundary_layer": int(np.sum(outside)),
        "wall_time_s": wall,
        "control_time_per_step_ms": 1e3 * t_ctrl / N,
        "time_per_step_ms": 1e3 * wall / N,
        "minmax_fallbacks": ctrl.fallbacks,
        "hold": held,
    }
    config = {"uncertainty": uncertainty, "disturbance": disturbance, "disturbance_kind": dist.kind,
              "disturbance_freq": disturbance_freq, "T_a": T_a, "seed": seed, "rate": rate or 0.0,
              "t_end": t_end, "Lambda": float(lamv[0]), "K_r_scale": float(gains.K_r[0, 0] / nom.eval("M", ref(0.0)[0])[0, 0]),
              "eps": gains.eps, "kd_factor": kd_factor, "integrator": "cvodes" if continuous else integrator,
              "rtol": rtol, "atol": atol, "hold_mode": "continuous" if continuous else hold,
              "lag_feedforward": bool(lag and lag_feedforward and not continuous and hold == "average")}
    return SimResult(problem.name, controller, allocator, getattr(reference, "solver", "reference"), config,
                     times, Q, QD, Qd, z, r, V1, cmds, forces, plan, clipped_flags, gam, S, dt_norm, gb,
                     tend.t_min, tend.f_y, stats)
