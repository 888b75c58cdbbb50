"""Rigid bodies of Sec. 7 as CasADi SX expressions: serial-link chains and free links.

Each body owns a slice of q and contributes nodes (named positions: bar ends and the points a
bar declares in its frame, :func:`frame`), its kinetic energy K
(translational m/2 |pdot_c|^2 plus rotational J/2 |betadot|^2 of a thin bar, eq. 6) and its
potential energy U = -m gravity . p_c.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..spec import BODY_TYPES, ChainSpec, FreeBarSpec
from .body import Bar, Body


def beta(theta: ca.SX, phi: ca.SX | float) -> ca.SX:
    """Bar direction beta_i = [c theta c phi, s theta c phi, -s phi] (Sec. 7)."""
    return ca.vertcat(ca.cos(theta) * ca.cos(phi), ca.sin(theta) * ca.cos(phi), -ca.sin(phi))


def frame(theta: ca.SX, phi: ca.SX | float) -> ca.SX:
    """A bar's frame R = Rz(theta) Ry(phi), columns x = beta (along the bar), y = [-s theta,
    c theta, 0] (to its left in the x-y plane) and z = x cross y = [c theta s phi, s theta s phi,
    c phi] (+z for a planar bar); a point [x, y, z] of the bar is at tail + R [x, y, z]."""
    y = ca.vertcat(-ca.sin(theta), ca.cos(theta), 0)
    z = ca.vertcat(ca.cos(theta) * ca.sin(phi), ca.sin(theta) * ca.sin(phi), ca.cos(phi))
    return ca.horzcat(beta(theta, phi), y, z)


def _points(spec_points: dict, tail: ca.SX, theta: ca.SX, phi: ca.SX | float) -> dict[str, ca.SX]:
    if not spec_points:
        return {}
    R = frame(theta, phi)
    return {k: tail + R @ ca.DM(list(v)) for k, v in spec_points.items()}


def _inertia(spec_inertia: float | None, mass: float, length: float) -> float:
    return spec_inertia if spec_inertia is not None else mass * length**2 / 12.0


def chain(spec: ChainSpec, q: ca.SX) -> Body:
    """Serial-link model (Fig. 4b): p_i = p_o + sum_k a_k beta_k, p_ci = p_(i-1) + a_ci beta_i."""
    per = 1 if spec.planar else 2
    p = ca.SX(ca.DM(spec.base))
    body = Body(spec.name, [], fixed={f"{spec.name}.base": p})
    prev = (ca.SX(0), ca.SX(0))
    for i, bs in enumerate(spec.bars):
        theta = q[per * i]
        phi = ca.SX(0) if spec.planar else q[per * i + 1]
        name = f"{spec.name}.{bs.name}"
        body.coords += [f"{name}.theta"] + ([] if spec.planar else [f"{name}.phi"])
        b = beta(theta, phi)
        a_c = bs.com if bs.com is not None else bs.length / 2
        tip = p + bs.length * b
        body.bars.append(Bar(name, bs.mass, bs.length, _inertia(bs.inertia, bs.mass, bs.length),
                             p, tip, p + a_c * b, b, theta, phi, _points(bs.points, p, theta, phi)))
        body.joints[name] = (theta - prev[0], phi - prev[1])
        prev = (theta, phi)
        p = tip
    return body


def free_bar(spec: FreeBarSpec, q: ca.SX) -> Body:
    """Free-link model (Fig. 4a): q = [p_c; theta; phi], nodes p_c -/+ (a/2) beta."""
    if spec.planar:
        p_c = ca.vertcat(q[0], q[1], 0)
        theta, phi = q[2], ca.SX(0)
        coords = ["x", "y", "theta"]
    else:
        p_c = q[0:3]
        theta, phi = q[3], q[4]
        coords = ["x", "y", "z", "theta", "phi"]
    b = beta(theta, phi)
    half = spec.length / 2
    bar = Bar(spec.name, spec.mass, spec.length, _inertia(spec.inertia, spec.mass, spec.length),
              p_c - half * b, p_c + half * b, p_c, b, theta, phi, _points(spec.points, p_c - half * b, theta, phi))
    return Body(spec.name, [f"{spec.name}.{c}" for c in coords], [bar])


from .tree import tree_body  # noqa: E402

# body type tag (tot.spec.BODY_TYPES) -> builder(spec, q slice) -> Body
BUILDERS = {"chain": chain, "free_bar": free_bar, "tree": tree_body, "urdf": tree_body}
assert BUILDERS.keys() == BODY_TYPES.keys(), "every body type of tot.spec needs a builder"


def build_body(spec, q: ca.SX) -> Body:
    return BUILDERS[spec.type](spec, q)


def kinetic_energy(body: Body, q: ca.SX, qdot: ca.SX) -> ca.SX:
    """K = 1/2 sum_i (m_i |pdot_ci|^2 + J_i |betadot_i|^2), eq. (6) (and the links' energy)."""
    K = ca.SX(0)
    for x in body.weighted_points():
        v = ca.jtimes(x, q, qdot)
        K += 0.5 * ca.dot(v, v)
    return K


def potential_energy(body: Body, gravity: ca.DM) -> ca.SX:
    """U = -sum_i m_i gravity . p_ci (the paper's V = sum p_ci^T f_gi with f_gi = -m_i gravity)."""
    U = ca.SX(0)
    for m, p_c in body.mass_centres():
        U -= m * ca.dot(gravity, p_c)
    return U
