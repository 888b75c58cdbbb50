"""Replay a plan in MuJoCo (``tot replay --engine mujoco``): the exported model (tot.mujoco.export)
driven by the planned tensions from the planned start.

Open loop. Step k of MuJoCo holds ctrl = the EXACT average of the planned tensions t(time) over
[t_k, t_k+1] (Gauss-Legendre on each piece between the plan's node times, so a switch inside a
step is integrated, not smeared); a plant without tendons gets its planned generalized forces
tau the same way (qfrc_applied = A^-T tau). The timestep is T / ceil(T / dt), so the last step
ends at T. MuJoCo's RK4 integrates (the input is constant on a step: the error of the average
is O(dt^2), the integrator's O(dt^4)). Errors: max / final |q_mujoco - q_plan| in tot's
coordinates (A^-1 qpos, absolute angles) and, for a task path, the path node's distance from
its planned position.

Robust. Every step k holds the open loop's exact average u_k plus the feedback of tot's Sec. 6
law (tot.control.Controller, on tot's model; min-max or least-squares allocation as the spec's
mode) at MuJoCo's state against the plan's own state at t_k (the Trajectory, exact, not the
samples interpolated): t_k = u_k + law(x, x_d(t_k)) - law(x_d(t_k), x_d(t_k)). On the plan the
law returns the planned tensions, so the feedback vanishes there and the closed loop is the
open loop plus a correction (holding law(x) itself would add the hold's O(dt) error:
4.0e-4 rad on the docs finger, against 4.1e-6 open loop). MuJoCo clips the tensions to
[t_min, f_y] (ctrlrange). MuJoCo's plant is tot's model (to 1e-13), so condition (5) asks
|k_d| >= 0: k_d is 0 unless given (``kd``).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import SpecError
from . import require
from .export import coordinate_map, to_mjcf

GAUSS = 5  # Gauss-Legendre points per smooth piece of a step (exact to degree 9)
CONTROLLERS = ("open-loop", "robust")


def planned_input(traj, t: np.ndarray) -> np.ndarray:
    """The plan's input at times t: the tensions (K, m), or for a plant without tendons the
    generalized forces tau = M qddot + V qdot + g (K, n) by the model's inverse dynamics."""
    x = traj(t)
    if traj.problem.model.m:
        return x.tensions
    tau, _ = traj.problem.model.batch("inverse_dynamics")(x.q, x.qdot, x.qddot)
    return np.asarray(tau).reshape(len(t), -1)


def step_averages(traj, edges: np.ndarray) -> np.ndarray:
    """Exact averages of the planned input (:func:`planned_input`) over [edges_k, edges_k+1]:
    each step cut at the plan's node times inside it, Gauss-Legendre on every piece."""
    x, w = np.polynomial.legendre.leggauss(GAUSS)
    nodes = traj.t_nodes
    cuts = np.unique(np.concatenate([edges, nodes[(nodes > edges[0]) & (nodes < edges[-1])]]))
    a, b = cuts[:-1], cuts[1:]
    t = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * x[None, :]).ravel()
    vals = planned_input(traj, t).reshape(len(a), GAUSS, -1)
    integral = np.einsum("p,kpj->kj", w, vals) * (0.5 * (b - a))[:, None]
    step = np.searchsorted(edges, 0.5 * (a + b)) - 1  # the step each piece lies in
    out = np.zeros((len(edges) - 1, vals.shape[2]))
    np.add.at(out, step, integral)
    return out / np.diff(edges)[:, None]


def replay(result, problem, timestep: float = 5e-4, controller: str = "open-loop", kd: float = 0.0) -> dict:
    """Play ``result`` (a certified plan of ``problem``) in MuJoCo; the report of the module doc."""
    mujoco = require()
    if not (timestep > 0 and math.isfinite(timestep)):
        raise SpecError(f"--timestep: must be a positive number, got {timestep}")
    if controller not in CONTROLLERS:
        raise SpecError(f"--controller: one of {', '.join(CONTROLLERS)}, got {controller!r}")
    from ..trajectory import Trajectory

    spec = problem.spec
    model = problem.model
    traj = Trajectory(result, problem)
    T = traj.duration
    steps = max(1, math.ceil(T / timestep - 1e-9))
    edges = np.linspace(0.0, T, steps + 1)
    mj = mujoco.MjModel.from_xml_string(to_mjcf(spec))
    mj.opt.timestep = T / steps
    mj.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    data = mujoco.MjData(mj)
    A = coordinate_map(spec)
    A_inv = np.linalg.inv(A)
    plan = traj(edges)
    data.qpos[:], data.qvel[:] = A @ plan.q[0], A @ plan.qdot[0]
    tendons = model.m > 0
    if controller == "robust" and not tendons:
        raise SpecError(f"--controller robust: {problem.name} has no tendons to control")
    u = step_averages(traj, edges) if tendons or controller == "open-loop" else None
    law = _robust(problem, plan, u, T, kd) if controller == "robust" else None
    task = getattr(spec.path, "type", None) == "task"
    site = mj.site(spec.path.node).id if task else None
    if task:  # the path node's planned positions at the step ends
        k_node = list(model.node_names).index(spec.path.node)
        P = np.array([np.asarray(model.nodes(q))[:, k_node] for q in plan.q])
    q_err = np.zeros(steps + 1)
    node_err = np.zeros(steps + 1)
    for k in range(steps):
        if law is not None:
            data.ctrl[:] = law(A_inv @ data.qpos, A_inv @ data.qvel, k)
        elif tendons:
            data.ctrl[:] = u[k]
        else:
            data.qfrc_applied[:] = A_inv.T @ u[k]
        mujoco.mj_step(mj, data)
        q = A_inv @ data.qpos
        q_err[k + 1] = np.abs(q - plan.q[k + 1]).max()
        if task:
            mujoco.mj_kinematics(mj, data)  # site positions at the new qpos
            node_err[k + 1] = np.linalg.norm(data.site_xpos[site] - P[k + 1])
    return {"engine": "mujoco", "mujoco_version": mujoco.__version__, "controller": controller,
            "timestep": float(mj.opt.timestep), "steps": steps, "duration": T, "integrator": "RK4",
            "max_joint_error": float(q_err.max()), "final_joint_error": float(q_err[-1]),
            "max_node_error": float(node_err.max()) if task else None,
            "node": spec.path.node if task else None, "kd": float(kd) if law is not None else None,
            "final_q": (A_inv @ data.qpos).tolist(), "planned_final_q": plan.q[-1].tolist()}


def _robust(problem, plan, u, T, kd: float):
    """The Sec. 6 law on tot's model (tot.control.Controller; the allocator of the spec's mode,
    as ``tot simulate``), evaluated on MuJoCo's state at the start of every step k against the
    plan's own state there (``plan``: the Trajectory at the step edges, exact, not interpolated
    from the saved samples)."""
    from ..control import Controller, default_gains

    allocator = "least_squares" if problem.allocation == "least_squares" else "minmax"
    ctl = Controller(problem.model, "robust", default_gains(problem.model, plan.q[0], kd=kd, duration=T),
                     allocator)

    def law(q, qd, k):
        ref = plan.q[k], plan.qdot[k], plan.qddot[k]
        return u[k] + ctl(q, qd, *ref)[0] - ctl(*ref[:2], *ref)[0]

    return law
