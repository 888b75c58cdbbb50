"""Rigid bodies of Sec. 7 as CasADi SX expressions: serial-link chains and free links.

Each body owns a slice of q and contributes nodes (named positions: bar ends and the points a
bar declares in its frame, :func:`frame`), its kinetic energy K
(translational m/2 |pdot_c|^2 plus rotational J/2 |betadot|^2 of a thin bar, eq. 6) and its
potential energy U = -m gravity . p_c.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..spec import BODY_TYPES, ChainSpec, FreeBarSpec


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


@dataclass
class Bar:
    """One bar's geometry as expressions in q: its nodes, mass centre and direction."""

    name: str
    mass: float
    length: float
    inertia: float  # about the mass centre, perpendicular to the bar
    tail: ca.SX
    tip: ca.SX
    p_c: ca.SX
    beta: ca.SX
    theta: ca.SX  # absolute angles (expressions in q)
    phi: ca.SX
    points: dict[str, ca.SX] = field(default_factory=dict)  # declared points (name without prefix)


@dataclass
class Body:
    name: str
    coords: list[str]
    bars: list[Bar] = field(default_factory=list)
    # joint name -> (theta, phi) joint angles relative to the previous bar (for pulleys)
    joints: dict[str, tuple[ca.SX, ca.SX]] = field(default_factory=dict)
    fixed: dict[str, ca.SX] = field(default_factory=dict)  # fixed named points (a chain's base)
    links: list = field(default_factory=list)  # the links of a spatial tree (tot.model.tree.Link)

    def nodes(self) -> dict[str, ca.SX]:
        out: dict[str, ca.SX] = {}
        for b in self.bars:
            out[f"{b.name}.tail"] = b.tail
            out[f"{b.name}.tip"] = b.tip
            out.update({f"{b.name}.{k}": p for k, p in b.points.items()})
        for link in self.links:
            out.update(link.nodes())
        out.update(self.fixed)
        return out

    def owners(self) -> dict[str, str]:
        """node -> the rigid part (bar or link) it is fixed on."""
        out = {nm: b.name for b in self.bars for nm in (f"{b.name}.tail", f"{b.name}.tip",
                                                       *(f"{b.name}.{x}" for x in b.points))}
        out.update({nm: link.name for link in self.links for nm in link.nodes()})
        return out

    def weighted_points(self) -> list[ca.SX]:
        """Positions whose velocities give K = 1/2 sum |d/dt x|^2: sqrt(m_i) p_ci and
        sqrt(J_i) beta_i of a bar (eq. 6), sqrt(m) p_c and sqrt(s_k) R e_k of a link (tot.model.tree)."""
        rows = [x for bar in self.bars for x in (np.sqrt(bar.mass) * bar.p_c, np.sqrt(bar.inertia) * bar.beta)]
        return rows + [x for link in self.links for x in (np.sqrt(link.mass) * link.p_c, *link.axes)]

    def mass_centres(self) -> list[tuple[float, ca.SX]]:
        return [(b.mass, b.p_c) for b in self.bars] + [(x.mass, x.p_c) for x in self.links]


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


from .tree import tree_body  # noqa: E402 (builds on Body)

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
