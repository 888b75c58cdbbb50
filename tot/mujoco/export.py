"""tot spec -> MJCF (``tot export mjcf``): the plant as a MuJoCo model with the same dynamics.

Bodies. A chain bar is a MuJoCo body at its proximal node (the chain's base or the parent bar's
tip), x along the bar. tot's chain angles are ABSOLUTE (theta_i of bar i against the world x
axis, Sec. 7); a MuJoCo hinge measures the angle RELATIVE to its parent, so a planar chain's
qpos is q_mj_i = theta_i - theta_(i-1): q_mj = A q with A lower bidiagonal (:func:`coordinate_map`),
qvel likewise, and the dynamics map as M = A^T M_mj A, V qdot + g = A^T qfrc_bias,
G = -A^T ten_J^T. A spatial chain of one bar is two hinges at its base, z (theta) then the
rotated y (phi): R = Rz(theta) Ry(phi), tot's frame, absolute = relative. A spatial chain of
several bars has no exact hinge tree (the child's absolute (theta, phi) are not joint angles
about fixed axes of the parent) and is an error. A free bar is three slides (x, y, z) and the
hinges z, y at its mass centre: q_mj = q exactly (planar: slides x, y and hinge z).

Masses: each bar's mass at its centre, inertia diag(AXIAL J, J, J) in the bar frame (a thin bar:
K_rot = J/2 |betadot|^2, no inertia about its own axis; MuJoCo requires a positive one, so AXIAL
= 1e-12 of J, which changes a spatial bar's M by at most 1e-12 relative and a planar one's not). Anchors and chain bases are world
sites, bar nodes and points sites of their bar. A straight tendon (with via points) is a
spatial tendon through those sites (MuJoCo's length: the sum of the segments, as tot's). A
wrap (tot.spec.wrap) is a cylinder geom on the body of its centre node between the segment's
sites (with its side node as sidesite). A
pulley tendon is a fixed tendon L = sum c_i qpos_i with c_i = -r_i (tot: L = L0 - r . angle);
its rest length L0 is kept in <custom><numeric name="tot.rest_length.NAME">. A payload (a point
mass at a node) is a body without joints at the node, welded to the node's body.

Motors. One <motor> per tendon, named after it, gear -1, so ctrl = t: MuJoCo's tendon force
acts along increasing length (qfrc = gear ctrl ten_J^T) and tot's t >= 0 pulls (G t = -ten_J^T t).
ctrlrange is [t_min, f_y]. Contacts are disabled; the geoms are visual only.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from ..errors import SpecError
from ..spec.wrap import wrap_segments

RADIUS = 0.01  # visual bar radius per metre of the longest bar
# a thin bar has no inertia about its axis, MuJoCo needs it positive (> mjMINVAL = 1e-15): AXIAL J,
# which enters only a spatial bar's M, by at most AXIAL relative (a planar bar's hinge is normal to it)
AXIAL = 1e-12


def _f(x) -> str:
    return repr(float(x))


def _v(xs) -> str:
    return " ".join(_f(x) for x in xs)


def coordinate_map(spec) -> np.ndarray:
    """A (n x n) with qpos = A q (and qvel = A qdot): relative hinge angles of planar chains,
    identity for everything else (see the module docstring)."""
    n = sum(b.n_coords for b in spec.bodies)
    A = np.eye(n)
    k = 0
    for b in spec.bodies:
        if b.type == "chain" and b.planar:
            for i in range(1, len(b.bars)):
                A[k + i, k + i - 1] = -1.0
        k += b.n_coords
    return A


def _check(spec) -> None:
    for i, b in enumerate(spec.bodies):
        if b.type == "chain" and not b.planar and len(b.bars) > 1:
            raise SpecError(f"bodies.{i}: spatial chain {b.name!r} of {len(b.bars)} bars cannot be "
                            "expressed in MuJoCo exactly (its bars' angles are absolute, not angles "
                            "about the parent's axes); only one-bar spatial chains export")
        if b.type not in ("chain", "free_bar", "tree", "urdf"):
            raise SpecError(f"bodies.{i}: body type {b.type!r} does not export to MJCF yet")


def _sites(el, prefix: str, offsets: dict, size: float) -> None:
    for name, p in offsets.items():
        ET.SubElement(el, "site", name=f"{prefix}.{name}", pos=_v(p), size=_f(size))


def _bar_body(parent, name, pos, bar, length, inertia, com, points, tail_x, size):
    """A bar body: its mass at x = com (bar frame), sites at its nodes and points (frame offset
    tail_x: 0 for a chain bar whose frame is at its tail, -a/2 for a free bar's centre frame)."""
    body = ET.SubElement(parent, "body", name=name, pos=_v(pos))
    return body, dict(inertial=dict(pos=_v((com + tail_x, 0, 0)), mass=_f(bar.mass),
                                    diaginertia=_v((AXIAL * inertia, inertia, inertia))),
                      sites={"tail": (tail_x, 0, 0), "tip": (tail_x + length, 0, 0),
                             **{k: (tail_x + v[0], v[1], v[2]) for k, v in points.items()}})


def _finish(body, name, extra, geom_r, size):
    ET.SubElement(body, "inertial", **extra["inertial"])
    t, e = extra["sites"]["tail"], extra["sites"]["tip"]
    ET.SubElement(body, "geom", type="capsule", fromto=_v((*t, *e)), size=_f(geom_r),
                  contype="0", conaffinity="0", group="1")
    _sites(body, name, extra["sites"], size)


def to_mjcf(spec) -> str:
    """The MJCF text of a spec's plant (module docstring: bodies, coordinates, tendons, motors)."""
    from ..model.bodies import _inertia

    _check(spec)
    longest = max([x.length for b in spec.bodies if b.type in ("chain", "free_bar")
                   for x in getattr(b, "bars", [b])] + [0.1])
    geom_r, size = RADIUS * longest, 0.5 * RADIUS * longest
    root = ET.Element("mujoco", model=spec.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false",
                  balanceinertia="false", boundmass="0", boundinertia="0")
    opt = ET.SubElement(root, "option", gravity=_v(spec.gravity), integrator="RK4", timestep="0.0005")
    ET.SubElement(opt, "flag", contact="disable")
    world = ET.SubElement(root, "worldbody")
    for a in spec.anchors:
        ET.SubElement(world, "site", name=a.name, pos=_v(a.position), size=_f(2 * size), rgba="0.8 0.2 0.2 1")
    for b in spec.bodies:
        if b.type == "chain":
            ET.SubElement(world, "site", name=f"{b.name}.base", pos=_v(b.base), size=_f(2 * size))
            parent, pos = world, b.base
            for x in b.bars:
                name = f"{b.name}.{x.name}"
                com = x.com if x.com is not None else x.length / 2
                body, extra = _bar_body(parent, name, pos, x, x.length, _inertia(x.inertia, x.mass, x.length),
                                        com, x.points, 0.0, size)
                if b.planar:
                    ET.SubElement(body, "joint", name=name, type="hinge", axis="0 0 1")
                else:
                    ET.SubElement(body, "joint", name=f"{name}.theta", type="hinge", axis="0 0 1")
                    ET.SubElement(body, "joint", name=f"{name}.phi", type="hinge", axis="0 1 0")
                _finish(body, name, extra, geom_r, size)
                parent, pos = body, (x.length, 0, 0)
        elif b.type in ("tree", "urdf"):
            _tree(world, b.tree(), size, _floors(spec))
        else:
            body, extra = _bar_body(world, b.name, (0, 0, 0), b, b.length, _inertia(b.inertia, b.mass, b.length),
                                    b.length / 2, b.points, -b.length / 2, size)
            for c, axis in zip("xyz"[:2 if b.planar else 3], ("1 0 0", "0 1 0", "0 0 1")):
                ET.SubElement(body, "joint", name=f"{b.name}.{c}", type="slide", axis=axis)
            ET.SubElement(body, "joint", name=f"{b.name}.theta", type="hinge", axis="0 0 1")
            if not b.planar:
                ET.SubElement(body, "joint", name=f"{b.name}.phi", type="hinge", axis="0 1 0")
            _finish(body, b.name, extra, geom_r, size)
    if spec.payload is not None:
        _payload(world, spec.payload)
    _tendons(spec, root)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def _payload(world, payload) -> None:
    """The spec's payload (a point mass at a node): a body without joints at the node's site,
    welded to the site's body, mass m and no inertia."""
    for body in world.iter("body"):
        for site in body.findall("site"):
            if site.get("name") == payload.node:
                el = ET.SubElement(body, "body", name=f"{payload.node}.payload", pos=site.get("pos"))
                ET.SubElement(el, "inertial", pos="0 0 0", mass=_f(payload.mass), diaginertia="0 0 0")
                return
    raise SpecError(f"payload.node: {payload.node!r} is not a node on a moving body")


def _floors(spec) -> tuple[float, float]:
    """(mass, moment) floors of the moving tree links: 1e-12 of the largest (MuJoCo needs every
    moving body's mass and principal moments above mjMINVAL = 1e-15)."""
    links = [x for b in spec.bodies if b.type in ("tree", "urdf") for x in b.tree().links]
    m = max([x.mass for x in links] + [1e-3])
    i = max([max(abs(v) for v in x.inertia) for x in links] + [1e-6])
    return max(AXIAL * m, 1e-14), max(AXIAL * i, 1e-14)


def _tree(world, tree, size, floors) -> None:
    """A tree body (tot.spec.tree): one MuJoCo body per link at its origin (pos, quat from rpy),
    its hinge at the body origin along its axis, the inertia rotated into the link frame
    (fullinertia); links that move get at least the mass and moments ``floors`` (1e-12 of the
    largest: a massless link between two hinges, a point mass), which changes M by <= 1e-12
    relative. Sites: <tree>.<link>.origin and the points."""
    from scipy.spatial.transform import Rotation

    from ..model.tree import rpy_matrix
    from ..spec.tree import inertia_matrix

    m_min, i_min = floors
    els = {"world": world}
    moving = {"world": False}
    for x in tree.links:
        name = f"{tree.name}.{x.name}"
        qx, qy, qz, qw = Rotation.from_euler("xyz", x.joint.origin.rpy).as_quat()
        el = ET.SubElement(els[x.parent], "body", name=name, pos=_v(x.joint.origin.xyz), quat=_v((qw, qx, qy, qz)))
        moving[x.name] = moving[x.parent] or x.joint.type == "revolute"
        if x.joint.type == "revolute":
            ET.SubElement(el, "joint", name=f"{tree.name}.{x.joint.name}", type="hinge", axis=_v(x.joint.axis))
        R = rpy_matrix(x.inertia_rpy)
        I = R @ inertia_matrix(x.inertia) @ R.T
        mass = x.mass
        if moving[x.name]:
            mass = max(mass, m_min)
            if np.linalg.eigvalsh(I)[0] < i_min:
                I = I + i_min * np.eye(3)
        if mass > 0:
            ET.SubElement(el, "inertial", pos=_v(x.com), mass=_f(mass),
                          fullinertia=_v((I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])))
        _sites(el, name, {"origin": (0, 0, 0), **x.points}, size)
        els[x.name] = el


def _joint_name(spec, pulley) -> str:
    for b in spec.bodies:
        if b.type in ("tree", "urdf") and pulley.joint in b.tree().joint_names():
            return pulley.joint
        if b.type == "chain" and pulley.joint.startswith(f"{b.name}.") and \
                pulley.joint[len(b.name) + 1:] in [x.name for x in b.bars]:
            return pulley.joint if b.planar else f"{pulley.joint}.{pulley.angle}"
    raise SpecError(f"pulleys: unknown joint {pulley.joint!r}")


def _site(root, name: str):
    """(MJCF body element, local position) of the site of node ``name``."""
    for body in [root.find("worldbody"), *root.iter("body")]:
        for site in body.findall("site"):
            if site.get("name") == name:
                return body, np.array([float(v) for v in site.get("pos").split()])
    raise SpecError(f"wraps: node {name!r} has no site in the exported model")


def _cylinder(root, name: str, w) -> str:
    """A wrapping cylinder geom (tot.spec.wrap) in the body of its centre node, its z axis along
    centre -> axis node (both on that body); its name."""
    body, c = _site(root, w.center)
    body_a, e = _site(root, w.axis)
    if body_a is not body:
        raise SpecError(f"wraps of {name.rsplit('.', 1)[0]!r}: centre {w.center!r} and axis {w.axis!r} are "
                        "on different bodies (a MuJoCo cylinder is fixed on one body)")
    u = (e - c) / np.linalg.norm(e - c)
    quat = np.array([1.0 + u[2], -u[1], u[0], 0.0])  # z -> u: (1 + z.u, z x u), normalized by MuJoCo
    if np.linalg.norm(quat) < 1e-9:
        quat = np.array([0.0, 1.0, 0.0, 0.0])
    ET.SubElement(body, "geom", name=name, type="cylinder", pos=_v(c), quat=_v(quat / np.linalg.norm(quat)),
                  size=_v((w.radius, w.radius)), contype="0", conaffinity="0", group="2")
    return name


def _tendons(spec, root) -> None:
    if not spec.tendons:
        return
    custom = ET.SubElement(root, "custom")
    tendon = ET.SubElement(root, "tendon")
    act = ET.SubElement(root, "actuator")
    for t in spec.tendons:
        if t.nodes is not None:
            el = ET.SubElement(tendon, "spatial", name=t.name, width=_f(0.002))
            wraps = wrap_segments(t.nodes, t.wraps) if t.wraps else {}
            for k, nm in enumerate(t.nodes):
                ET.SubElement(el, "site", site=nm)
                if k in wraps:
                    w = wraps[k]
                    g = _cylinder(root, f"{t.name}.wrap{k}", w)
                    ET.SubElement(el, "geom", geom=g, **({"sidesite": w.side} if w.side else {}))
        else:
            el = ET.SubElement(tendon, "fixed", name=t.name)
            coef: dict[str, float] = {}
            for p in t.pulleys:  # one coefficient per joint (a joint may carry several pulleys)
                j = _joint_name(spec, p)
                coef[j] = coef.get(j, 0.0) - p.radius
            for j, c in coef.items():
                ET.SubElement(el, "joint", joint=j, coef=_f(c))
            ET.SubElement(custom, "numeric", name=f"tot.rest_length.{t.name}",
                          data=_f(t.rest_length if t.rest_length is not None else 1.0))
        lo = t.t_min if t.t_min is not None else spec.tendon_defaults.t_min
        hi = t.f_y if t.f_y is not None else spec.tendon_defaults.f_y
        ET.SubElement(act, "motor", name=t.name, tendon=t.name, gear="-1", ctrlrange=_v((lo, hi)))
    if not len(custom):
        root.remove(custom)
