"""Replay a plan in MuJoCo (``tot replay --engine mujoco``): the exported model (tot.mujoco.export)
driven by the planned tensions from the planned start.

Open loop. On a step with one of the plan's node times strictly inside (where the input may
switch) MuJoCo holds ctrl = the EXACT average of the planned tensions t(time) over [t_k, t_k+1]
(Gauss-Legendre on each piece between the node times, so a switch inside a step is integrated,
not smeared). On every other step the input is smooth and MuJoCo's RK4 gets it exactly at its
stage times t_k, t_k + h/2, t_k+1 (mjcb_control, which MuJoCo calls at every stage): holding the
average there would add an O(dt^2) error that long plans accumulate (robot6_vel_acc: 2.6e-4 rad
at 0.5 ms held, 3.1e-5 so). A plant without tendons gets its planned generalized forces tau the
same way (qfrc_applied = A^-T tau). The timestep is T / ceil(T / dt), so the last step ends at T.
The control callback is process-global: it is set for the replay and the previous one restored.
Errors: max / final |q_mujoco - q_plan| in tot's coordinates (A^-1 qpos, absolute angles) and,
for a task path, the path node's distance from its planned position.

Robust. Every step k adds to the open loop's input the feedback of tot's Sec. 6
law (tot.control.Controller, on tot's model; min-max or least-squares allocation as the spec's
mode) at MuJoCo's state against the plan's own state at t_k (the Trajectory, exact, not the
samples interpolated), held over the step: law(x, x_d(t_k)) - law(x_d(t_k), x_d(t_k)). On the
plan the law returns the planned tensions, so the feedback vanishes there and the closed loop is
the open loop plus a correction (holding law(x) itself would add the hold's O(dt) error:
4.0e-4 rad on the docs finger, against 4.0e-6 open loop). MuJoCo clips the tensions to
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


def planned_input(traj, t: np.ndarray, side: str = "right") -> np.ndarray:
    """The plan's input at times t (limits from ``side`` at node times): the tensions (K, m), or
    for a plant without tendons the generalized forces tau = M qddot + V qdot + g (K, n) by the
    model's inverse dynamics."""
    x = traj(t, side)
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


def stage_inputs(traj, edges: np.ndarray):
    """(smooth, start, mid, end): smooth[k] when no node time of the plan lies strictly inside
    step k (the input is smooth on it), and the planned input at the RK4 stage times t_k,
    t_k + h/2 and t_k+1 (the left limit) of every step."""
    nodes = traj.t_nodes
    h = np.diff(edges)
    inner = nodes[(nodes > edges[0]) & (nodes < edges[-1])]
    k = np.clip(np.searchsorted(edges, inner, side="right") - 1, 0, len(h) - 1)
    smooth = np.ones(len(h), dtype=bool)
    smooth[k[inner > edges[k] + 1e-12 * edges[-1]]] = False
    return (smooth, planned_input(traj, edges[:-1]), planned_input(traj, edges[:-1] + 0.5 * h),
            planned_input(traj, edges[1:], "left"))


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
    u = step_averages(traj, edges)
    smooth, *stage = stage_inputs(traj, edges)
    law = _robust(problem, plan, T, kd) if controller == "robust" else None
    task = getattr(spec.path, "type", None) == "task"
    site = mj.site(spec.path.node).id if task else None
    if task:  # the path node's planned positions at the step ends
        k_node = list(model.node_names).index(spec.path.node)
        P = np.array([np.asarray(model.nodes(q))[:, k_node] for q in plan.q])
    q_err = np.zeros(steps + 1)
    node_err = np.zeros(steps + 1)
    now = {"k": 0, "fb": 0.0}
    h = float(mj.opt.timestep)

    def control(m, d):  # MuJoCo calls it at every RK4 stage, d.time the stage's time
        k = now["k"]
        if smooth[k]:
            f = (d.time - edges[k]) / h
            v = stage[0][k] if f < 0.25 else stage[1][k] if f < 0.75 else stage[2][k]
        else:
            v = u[k]
        if tendons:
            d.ctrl[:] = v + now["fb"]
        else:
            d.qfrc_applied[:] = A_inv.T @ v

    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(control)
    try:
        for k in range(steps):
            now["k"] = k
            if law is not None:
                now["fb"] = law(A_inv @ data.qpos, A_inv @ data.qvel, k)
            data.time = edges[k]
            mujoco.mj_step(mj, data)
            q = A_inv @ data.qpos
            q_err[k + 1] = np.abs(q - plan.q[k + 1]).max()
            if task:
                mujoco.mj_kinematics(mj, data)  # site positions at the new qpos
                node_err[k + 1] = np.linalg.norm(data.site_xpos[site] - P[k + 1])
    finally:
        mujoco.set_mjcb_control(previous)
    return {"engine": "mujoco", "mujoco_version": mujoco.__version__, "controller": controller,
            "timestep": float(mj.opt.timestep), "steps": steps, "duration": T, "integrator": "RK4",
            "max_joint_error": float(q_err.max()), "final_joint_error": float(q_err[-1]),
            "max_node_error": float(node_err.max()) if task else None,
            "node": spec.path.node if task else None, "kd": float(kd) if law is not None else None,
            "input": "exact at the RK4 stages; the step average on steps with a plan node inside",
            "averaged_steps": int((~smooth).sum()),
            "final_q": (A_inv @ data.qpos).tolist(), "planned_final_q": plan.q[-1].tolist()}


def _robust(problem, plan, T, kd: float):
    """The Sec. 6 law on tot's model (tot.control.Controller; the allocator of the spec's mode,
    as ``tot simulate``), evaluated on MuJoCo's state at the start of every step k against the
    plan's own state there (``plan``: the Trajectory at the step edges, exact, not interpolated
    from the saved samples)."""
    from ..control import Controller, default_gains

    allocator = "least_squares" if problem.allocation == "least_squares" else "minmax"
    ctl = Controller(problem.model, "robust", default_gains(problem.model, plan.q[0], kd=kd, duration=T),
                     allocator)

    def law(q, qd, k):  # the feedback: zero on the plan
        ref = plan.q[k], plan.qdot[k], plan.qddot[k]
        return ctl(q, qd, *ref)[0] - ctl(*ref[:2], *ref)[0]

    return law
