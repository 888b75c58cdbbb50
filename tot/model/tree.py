"""The spatial tree body (``type: tree``, and ``type: urdf`` read into it) as CasADi expressions.

    X_world_child = X_world_parent T(xyz, rpy) Rot(axis, q)     (URDF: R_rpy = Rz(y) Ry(p) Rx(r))
    K_link = m/2 |v_c|^2 + 1/2 w^T I_c w

The rotational energy is written as the energy of three point directions: with the second moment
S = tr(I_c)/2 1 - I_c = sum_k s_k e_k e_k^T (positive semidefinite exactly when the principal
moments satisfy the triangle inequality), 1/2 w^T I_c w = 1/2 sum_k s_k |w x e_k|^2 =
1/2 sum_k |d/dt (sqrt(s_k) R e_k)|^2. So every link contributes positions sqrt(m) p_c and
sqrt(s_k) R e_k whose Jacobians give M = J^T J and V = J^T dJ/dt as for the chains (eq. 6-7).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..spec.tree import TreeSpec, inertia_matrix
from .body import Body


def rpy_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return Rz @ Ry @ Rx


def axis_rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rodrigues: R = 1 + sin(q) [a]x + (1 - cos(q)) [a]x^2 for a unit axis a."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    Kx = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return ca.DM(np.eye(3)) + ca.sin(angle) * ca.DM(Kx) + (1 - ca.cos(angle)) * ca.DM(Kx @ Kx)


def second_moment_axes(inertia, rpy) -> list[np.ndarray]:
    """sqrt(s_k) e_k (link frame) of the second moment S = tr(I)/2 1 - I of the inertia rotated
    by ``rpy`` into the link frame: sum_k |w x sqrt(s_k) e_k|^2 = w^T I w."""
    R = rpy_matrix(rpy)
    I = R @ inertia_matrix(inertia) @ R.T
    S = np.trace(I) / 2 * np.eye(3) - I
    s, E = np.linalg.eigh(S)
    return [np.sqrt(sk) * E[:, k] for k, sk in enumerate(s) if sk > 0]


@dataclass
class Link:
    """One link's geometry as expressions in q."""

    name: str  # <tree>.<link>
    mass: float
    origin: ca.SX  # the link frame's origin (world)
    R: ca.SX  # the link frame's orientation (world)
    p_c: ca.SX
    axes: list[ca.SX]  # sqrt(s_k) R e_k (world)
    points: dict[str, ca.SX] = field(default_factory=dict)

    def nodes(self) -> dict[str, ca.SX]:
        return {f"{self.name}.origin": self.origin, **{f"{self.name}.{k}": p for k, p in self.points.items()}}


def tree_body(spec: TreeSpec, q: ca.SX):
    """The Body of a tree: its links (in spec order, parents first), its revolute joints as
    coordinates and pulley joints."""

    spec = spec.tree()
    body = Body(spec.name, spec.joint_names())
    frames = {"world": (ca.SX(ca.DM.zeros(3)), ca.SX(ca.DM.eye(3)))}
    k = 0
    for x in spec.links:
        p0, R0 = frames[x.parent]
        R = R0 @ ca.DM(rpy_matrix(x.joint.origin.rpy))
        p = p0 + R0 @ ca.DM(list(x.joint.origin.xyz))
        if x.joint.type == "revolute":
            R = R @ axis_rotation(np.array(x.joint.axis, dtype=float), q[k])
            body.joints[f"{spec.name}.{x.joint.name}"] = (q[k], None)
            k += 1
        frames[x.name] = (p, R)
        name = f"{spec.name}.{x.name}"
        axes = [R @ ca.DM(a) for a in second_moment_axes(x.inertia, x.inertia_rpy)]
        points = {nm: p + R @ ca.DM(list(v)) for nm, v in x.points.items()}
        body.links.append(Link(name, float(x.mass), p, R, p + R @ ca.DM(list(x.com)), axes, points))
    return body
