"""What every body builder returns (tot.model.bodies, tot.model.tree): its bars or links as
CasADi expressions in q, its nodes, joints and fixed points."""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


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
