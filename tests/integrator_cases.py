"""Random waypoint problems of the robot6 kind for the integrator's property test (issue 22):
planar chains of 2-7 bars, a not-a-knot cubic spline through 5 waypoints at s = 0, 1/4, .., 1,
per-joint speed and acceleration limits; some with torque limits and gravity, some driven by
antagonistic pulley tendons (free or least-squares allocation). Seeded, generated here."""
from __future__ import annotations

import numpy as np

from tot.problem import Problem
from tot.spec import parse_spec


def random_waypoint_spec(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    kind = ["kinematic", "kinematic", "kinematic", "torque", "tendons"][seed % 5]
    n = int(rng.integers(2, 8)) if kind == "kinematic" else int(rng.integers(2, 4))
    bars = [{"name": f"b{k}", "length": float(rng.uniform(0.2, 0.5)), "mass": float(rng.uniform(0.3, 1.5))}
            for k in range(n)]
    q0 = rng.uniform(-1.0, 1.0, n)
    way = [q0]
    for _ in range(4):
        way.append(way[-1] + rng.normal(0.0, 0.8, n))
    spec = {
        "name": f"waypoints{seed}",
        "gravity": [0, 0, 0] if kind == "kinematic" else [0, -9.81, 0],
        "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True, "bars": bars}],
        "path": {"type": "waypoints", "s": [0.0, 0.25, 0.5, 0.75, 1.0], "bc": "not-a-knot",
                 "q": [[float(x) for x in w] for w in way]},
        "limits": {"qdot": [float(x) for x in rng.uniform(1.0, 3.0, n)],
                   "qddot": [float(x) for x in rng.uniform(2.0, 6.0, n)]},
        "sdot_start": 0.0, "sdot_end": 0.0,
    }
    if kind == "torque":
        spec["limits"]["tau"] = [float(x) for x in rng.uniform(1.3, 2.5, n)]  # x the static load (below)
    if kind == "tendons":
        tendons = []
        for k in range(n):
            for sign in (1, -1):
                r = sign * float(rng.uniform(0.05, 0.1))
                tendons.append({"name": f"t{len(tendons)}", "pulleys": [{"joint": f"arm.b{k}", "radius": r}]})
        spec["tendon_defaults"] = {"f_y": float(rng.uniform(300.0, 600.0))}
        spec["tendons"] = tendons
        spec["allocation"] = str(rng.choice(["free", "least_squares"]))
    return spec


def random_waypoint_problem(seed: int) -> Problem:
    """The problem of :func:`random_waypoint_spec`; torque limits are its factors times the
    largest gravity torque of each joint along the path (plus 1 N m), so rest is admissible."""
    spec = random_waypoint_spec(seed)
    p = Problem.from_spec(parse_spec(spec))
    if p.tau_max is not None:
        s = np.linspace(0.0, 1.0, 201)
        hold = np.max(np.abs(p.coeffs(s).g_s), axis=0)  # tau at rest = g(q(s))
        p = p.replace(tau_max=np.asarray(spec["limits"]["tau"]) * hold + 1.0)
    return p


def straight_tendon_arm() -> Problem:
    """A planar 2-link arm (0.5 m, 1 kg bars, gravity in the plane) driven by 5 straight tendons
    from base anchors to the link tips, free allocation, through a cubic joint path."""
    spec = {
        "name": "two_link_straight5",
        "gravity": [0, -9.81, 0],
        "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True,
                    "bars": [{"name": "l1", "length": 0.5, "mass": 1.0}, {"name": "l2", "length": 0.5, "mass": 1.0}]}],
        "anchors": [{"name": "p0", "position": [-0.6, 0.4, 0]}, {"name": "p1", "position": [0.6, 0.5, 0]},
                    {"name": "p2", "position": [-0.5, -0.6, 0]}, {"name": "p3", "position": [0.7, -0.4, 0]},
                    {"name": "p4", "position": [0.0, 0.9, 0]}],
        "tendon_defaults": {"f_y": 200.0},
        "tendons": [{"name": "t0", "nodes": ["p0", "arm.l1.tip"]}, {"name": "t1", "nodes": ["p1", "arm.l1.tip"]},
                    {"name": "t2", "nodes": ["p2", "arm.l2.tip"]}, {"name": "t3", "nodes": ["p3", "arm.l2.tip"]},
                    {"name": "t4", "nodes": ["p4", "arm.l2.tip"]}],
        "path": {"type": "expression", "q": ["-0.9 + 1.2*s", "0.6 + 0.8*s - 0.4*s^2"]},
        "allocation": "free",
    }
    return Problem.from_spec(parse_spec(spec))
