"""A URDF file -> the data of the spatial tree body (tot.spec.tree.TreeSpec), read with yourdfpy.

Revolute and continuous joints become revolute links, fixed joints fixed ones; the root link
hangs on the world by a fixed joint ``world_<root>``. Masses, centres of mass and full inertia
tensors with the inertial origin's rpy are kept; joint limits, visuals and meshes are ignored.
Prismatic, floating and planar joints, mimic joints and closed loops are errors naming the joint.
Every error is a ValueError whose message starts with the spec key (``file: ...``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_URDF_BYTES = 8 * 1024 * 1024


def _rpy(R: np.ndarray) -> list[float]:
    """Fixed-axis roll-pitch-yaw of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return [float(np.arctan2(R[2, 1], R[2, 2])), float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))),
            float(np.arctan2(R[1, 0], R[0, 0]))]


def _origin(T) -> dict:
    T = np.eye(4) if T is None else np.asarray(T, dtype=float)
    return {"xyz": T[:3, 3].tolist(), "rpy": _rpy(T[:3, :3])}


def _load(path: Path):
    try:
        import yourdfpy
    except ImportError:
        raise ValueError("file: reading a URDF needs yourdfpy (pip install 'tot[urdf]')") from None
    try:
        if not path.is_file():  # missing, a directory, a device or a FIFO (whose open would block)
            why = "not a regular file" if path.exists() else "no such file"
            raise ValueError(f"file: cannot read {str(path)!r} ({why})")
        with path.open("rb") as fh:
            raw = fh.read(MAX_URDF_BYTES + 1)
    except OSError as err:
        raise ValueError(f"file: cannot read {str(path)!r} ({err.strerror or type(err).__name__})") from None
    if len(raw) > MAX_URDF_BYTES:
        raise ValueError(f"file: {str(path)!r} is larger than {MAX_URDF_BYTES // 2**20} MB")
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw:  # entity expansion: a URDF needs none
        raise ValueError(f"file: {str(path)!r}: DOCTYPE / ENTITY declarations are not allowed in a URDF")
    import io
    import logging

    from lxml import etree  # yourdfpy's parser: strict here (yourdfpy retries broken XML leniently)

    try:
        etree.fromstring(raw, etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False))
    except etree.XMLSyntaxError as err:
        raise ValueError(f"file: {str(path)!r} is not well-formed XML ({str(err)[:120]})") from None
    logging.getLogger("yourdfpy").setLevel(logging.CRITICAL)  # its parse errors are ours to report
    try:
        return yourdfpy.URDF.load(io.BytesIO(raw), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False).robot
    except Exception as err:  # noqa: BLE001 (lxml / yourdfpy raise many kinds)
        why = str(err).splitlines()[0][:120] if str(err) else type(err).__name__
        raise ValueError(f"file: {str(path)!r} is not a readable URDF ({why})") from None


def read_urdf(path: Path, name: str, points: dict):
    """The data of a :class:`~tot.spec.tree.TreeSpec` read from a URDF file, with ``points``
    ({link: {point: xyz}}) added to its links; links ordered parents first, in the file's joint
    order (tot.spec.tree validates it)."""
    robot = _load(path)
    links = {x.name: x for x in robot.links}
    child_of: dict[str, object] = {}
    for j in robot.joints:
        where = f"file: joint {j.name!r}"
        if j.type not in ("revolute", "continuous", "fixed"):
            raise ValueError(f"{where} is {j.type}: only revolute, continuous and fixed joints are supported")
        if getattr(j, "mimic", None) is not None:
            raise ValueError(f"{where} mimics another joint: mimic joints are not supported")
        for end in (j.parent, j.child):
            if end not in links:
                raise ValueError(f"{where} names link {end!r}, which the file does not define")
        if j.child in child_of:
            raise ValueError(f"{where}: link {j.child!r} is already the child of joint "
                             f"{child_of[j.child].name!r} (a closed loop; URDF trees only)")
        child_of[j.child] = j
    roots = [x.name for x in robot.links if x.name not in child_of]
    if len(roots) != 1:
        raise ValueError(f"file: the links form {len(roots)} trees (roots {', '.join(map(repr, roots[:4]))}), "
                         "expected one" if roots else "file: every link is some joint's child (a closed loop)")
    for link in points:
        if link not in links:
            raise ValueError(f"points: {link!r} is not a link of {path.name}")
    children: dict[str, list] = {}
    for j in robot.joints:
        children.setdefault(j.parent, []).append(j)
    root = roots[0]
    names = {j.name for j in robot.joints}
    root_joint = next(f"world_{root}" + "_" * k for k in range(len(names) + 1) if f"world_{root}" + "_" * k not in names)
    out = [_link(links[root], "world", {"name": root_joint, "type": "fixed"}, points)]
    stack = list(reversed(children.get(root, [])))
    while stack:  # depth first, children in file order: parents before children
        j = stack.pop()
        axis = [1.0, 0.0, 0.0] if j.axis is None else np.asarray(j.axis, dtype=float).tolist()
        joint = {"name": j.name, "type": "fixed" if j.type == "fixed" else "revolute", "axis": axis,
                 "origin": _origin(j.origin)}
        if j.type == "fixed":
            joint.pop("axis")
        out.append(_link(links[j.child], j.parent, joint, points))
        stack.extend(reversed(children.get(j.child, [])))
    if len(out) != len(links):
        raise ValueError("file: some links are not reachable from the root (a closed loop)")
    return {"type": "tree", "name": name, "links": out}


def _link(link, parent: str, joint: dict, points: dict) -> dict:
    d = {"name": link.name, "parent": parent, "joint": joint, "points": dict(points.get(link.name, {}))}
    inertial = link.inertial
    if inertial is not None:
        T = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
        I = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia, dtype=float)
        d.update(mass=float(inertial.mass or 0.0), com=T[:3, 3].tolist(), inertia_rpy=_rpy(T[:3, :3]),
                 inertia=[I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    else:
        d["mass"] = 0.0
    return d
