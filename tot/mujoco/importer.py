"""MJCF -> tot spec (``tot import mjcf``): a MuJoCo model's plant as one ``type: tree`` body.

Read from MuJoCo's compiled model (defaults, includes, orientations and inertias from geoms all
resolved by MuJoCo itself), so tot gets what mj_fullM and qfrc_bias use.

Coordinates: MuJoCo's qpos, in its order and meaning (relative hinge angles). A body with hinge
joints at jpos becomes a link whose origin is the body's pos/quat composed with jpos (and a
rotation by -ref about the axis, so the tree's angle is qpos itself), its centre of mass,
inertia (principal moments with iquat as inertia_rpy), sites and children shifted by -jpos;
a body with several hinges becomes a chain of massless links, one per hinge, the body's mass on
the last; a body without joints is a fixed link. World sites are anchors, body sites link points.

Tendons: a fixed tendon L = sum c_i qpos_i is a pulley tendon with radius -c_i on joint i
(tot: L = L0 - r q, so G = -c: a positive coefficient means pulling turns the joint
negatively); a spatial tendon through sites is a straight tendon with via points, and a
cylinder geom between two of its sites a wrap on that segment (tot.spec.wrap: centre and axis
nodes added on the geom's body, its sidesite as the wrap's side). Bounds: the
tendon's motor gives t = -gear gain ctrl (tot's t >= 0 pulls, MuJoCo's force acts along
increasing length), so ctrlrange and forcerange map to [t_min, f_y] (t_min at least 0: a tendon
cannot push); a tendon without bounds takes ``f_y`` (``--f-y``) or is an error.

Everything tot cannot represent is an error naming the element: slide, ball and free joints,
equality constraints, contacts that can occur (contact pairs, or two geoms of different bodies
whose contype/conaffinity collide, unless contacts are disabled), wrapping spheres, sidesites
inside a cylinder and pulleys, joint or tendon springs, dampers, friction and armature, actuators not on a
tendon or not plain motors, mocap bodies, gravity compensation, fluid forces, flexes.
Joint ranges (limits MuJoCo enforces only when reached) are listed in ``notes``, not imported.
"""
from __future__ import annotations

import re

import numpy as np

from ..errors import SpecError
from . import require

REST_KEY = "tot.rest_length."  # <custom><numeric> of a fixed tendon's rest length (tot.mujoco.export)


def _clean(name: str, fallback: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_-]+", "_", name or "").strip("_")[:64]
    return s or fallback


class _Names:
    """Unique tot names from MuJoCo names (characters outside [A-Za-z0-9_-] become '_')."""

    def __init__(self, reserved=()):
        self.used = set(reserved)

    def __call__(self, name: str, fallback: str) -> str:
        base = _clean(name, fallback)
        out, k = base, 1
        while out in self.used:
            k += 1
            out = f"{base[:60]}_{k}"
        self.used.add(out)
        return out


def _rpy(R: np.ndarray) -> list[float]:
    """URDF roll-pitch-yaw of R = Rz(y) Ry(p) Rx(r) (scipy's extrinsic xyz; at pitch +-pi/2 one
    of the equivalent triples, without scipy's gimbal-lock warning)."""
    import warnings

    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return [float(x) for x in Rotation.from_matrix(R).as_euler("xyz")]


def _quat_matrix(quat) -> np.ndarray:
    mujoco = require()
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def _axis_matrix(axis, angle: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    a = np.asarray(axis, dtype=float)
    return Rotation.from_rotvec(a / np.linalg.norm(a) * angle).as_matrix()


def _name(mj, kind: str, i: int) -> str:
    mujoco = require()
    return mujoco.mj_id2name(mj, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), i) or ""


def _what(mj, kind: str, i: int) -> str:
    nm = _name(mj, kind, i)
    return f"{kind} {nm!r}" if nm else f"{kind} #{i}"


def _nonzero(x) -> bool:
    return bool(np.any(np.abs(np.asarray(x, dtype=float)) > 0))


def _check_model(mj) -> None:
    """SpecError naming the first element tot cannot represent (module docstring)."""
    mujoco = require()
    J = mujoco.mjtJoint
    kinds = {int(J.mjJNT_SLIDE): "slide", int(J.mjJNT_BALL): "ball", int(J.mjJNT_FREE): "free"}
    for j in range(mj.njnt):
        t = int(mj.jnt_type[j])
        if t in kinds:
            raise SpecError(f"{_what(mj, 'joint', j)}: {kinds[t]} joints are not supported (tot imports hinges)")
        for key in ("jnt_stiffness", "jnt_stiffnesspoly"):
            if _nonzero(getattr(mj, key, np.zeros((mj.njnt, 1)))[j]):
                raise SpecError(f"{_what(mj, 'joint', j)}: stiffness (a joint spring) is not supported")
    for d in range(mj.nv):
        for key, what in (("dof_armature", "armature"), ("dof_damping", "damping"),
                          ("dof_dampingpoly", "damping"), ("dof_frictionloss", "frictionloss")):
            if _nonzero(getattr(mj, key, np.zeros((mj.nv, 1)))[d]):
                raise SpecError(f"{_what(mj, 'joint', int(mj.dof_jntid[d]))}: {what} is not supported "
                                "(tot's plant has no joint springs, dampers, friction or armature)")
    if mj.neq:
        raise SpecError(f"{_what(mj, 'equality', 0)}: equality constraints are not supported")
    if getattr(mj, "nflex", 0):
        raise SpecError(f"{_what(mj, 'flex', 0)}: flexes are not supported")
    for b in range(1, mj.nbody):
        if int(mj.body_mocapid[b]) >= 0:
            raise SpecError(f"{_what(mj, 'body', b)}: mocap bodies are not supported")
        if _nonzero(mj.body_gravcomp[b]):
            raise SpecError(f"{_what(mj, 'body', b)}: gravcomp (gravity compensation) is not supported")
    if _nonzero(mj.opt.density) or _nonzero(mj.opt.viscosity) or _nonzero(mj.opt.wind):
        raise SpecError("option: density / viscosity / wind (fluid forces) are not supported")
    _check_contacts(mj)


def _check_contacts(mj) -> None:
    mujoco = require()
    D = mujoco.mjtDisableBit
    if mj.opt.disableflags & int(D.mjDSBL_CONTACT) or mj.opt.disableflags & int(D.mjDSBL_CONSTRAINT):
        return
    if mj.npair:
        raise SpecError(f"{_what(mj, 'pair', 0)}: explicit contact pairs are not supported")
    weld = mj.body_weldid
    excluded = {tuple(sorted((int(weld[b1]), int(weld[b2])))) for b1, b2 in
                zip(mj.exclude_signature >> 16, mj.exclude_signature & 0xFFFF)} if mj.nexclude else set()
    filterparent = not (mj.opt.disableflags & int(D.mjDSBL_FILTERPARENT))
    for g1 in range(mj.ngeom):
        for g2 in range(g1 + 1, mj.ngeom):
            if not (mj.geom_contype[g1] & mj.geom_conaffinity[g2] or mj.geom_contype[g2] & mj.geom_conaffinity[g1]):
                continue
            w1, w2 = int(weld[mj.geom_bodyid[g1]]), int(weld[mj.geom_bodyid[g2]])
            if w1 == w2 or tuple(sorted((w1, w2))) in excluded:
                continue
            p1, p2 = int(weld[mj.body_parentid[w1]]), int(weld[mj.body_parentid[w2]])
            if filterparent and ((p1 == w2 and w2 != 0) or (p2 == w1 and w1 != 0)):
                continue
            raise SpecError(f"{_what(mj, 'geom', g1)} and {_what(mj, 'geom', g2)}: these geoms can collide "
                            "(contacts are not supported; contype/conaffinity 0 or <flag contact=\"disable\"/>)")


def _links(mj, names: _Names):
    """(links, body -> (link name, offset jpos), coordinates in qpos order, notes)."""
    links, where, notes = [], {0: ("world", np.zeros(3))}, []
    for b in range(1, mj.nbody):
        parent, d_parent = where[int(mj.body_parentid[b])]
        R = _quat_matrix(mj.body_quat[b])
        pos = np.asarray(mj.body_pos[b], dtype=float) - d_parent  # in the parent link's frame
        bname = _name(mj, "body", b)
        joints = list(range(int(mj.body_jntadr[b]), int(mj.body_jntadr[b]) + int(mj.body_jntnum[b])))
        offset = np.zeros(3)
        stages = []  # (link name, joint name, origin xyz, R, axis, revolute)
        for k, j in enumerate(joints):
            jpos = np.asarray(mj.jnt_pos[j], dtype=float)
            axis = np.asarray(mj.jnt_axis[j], dtype=float)
            ref = float(mj.qpos0[mj.jnt_qposadr[j]])
            xyz = pos + R @ jpos if k == 0 else jpos - offset
            Rk = (R if k == 0 else np.eye(3)) @ _axis_matrix(axis, -ref)
            link = names(bname if k == len(joints) - 1 else f"{bname}_{k}", f"body{b}")
            stages.append((link, _clean(_name(mj, "joint", j), f"joint{j}"), xyz, Rk, axis, True))
            if mj.jnt_limited[j]:
                notes.append(f"{_what(mj, 'joint', j)}: range {list(map(float, mj.jnt_range[j]))} not imported")
            offset = jpos
        if not joints:
            link = names(bname, f"body{b}")
            stages.append((link, f"{link}_fixed", pos, R, np.array([1.0, 0, 0]), False))
        for k, (link, joint, xyz, Rk, axis, revolute) in enumerate(stages):
            last = k == len(stages) - 1
            x = {"name": link, "parent": parent,
                 "joint": {"name": joint, "type": "revolute" if revolute else "fixed",
                           "axis": [float(v) for v in axis],
                           "origin": {"xyz": [float(v) for v in xyz], "rpy": _rpy(Rk)}},
                 "mass": float(mj.body_mass[b]) if last else 0.0}
            if last:
                x["com"] = [float(v) for v in np.asarray(mj.body_ipos[b]) - offset]
                I = [float(v) for v in mj.body_inertia[b]]
                x["inertia"] = [*I, 0.0, 0.0, 0.0]
                x["inertia_rpy"] = _rpy(_quat_matrix(mj.body_iquat[b]))
            links.append(x)
            parent = link
        where[b] = (parent, offset)
    return links, where, notes


def _points(mj, links, where, tree: str, names_used: set):
    """Sites: world sites -> anchors, body sites -> points of the body's link; site id -> node."""
    anchors, node = [], {}
    by_name = {x["name"]: x for x in links}
    taken = {x["name"]: set() for x in links}
    anchor_names = _Names(names_used)
    for s in range(mj.nsite):
        b = int(mj.site_bodyid[s])
        sname = _name(mj, "site", s)
        if b == 0:
            a = anchor_names(sname, f"site{s}")
            anchors.append({"name": a, "position": [float(v) for v in mj.site_pos[s]]})
            node[s] = a
            continue
        link, offset = where[b]
        bname = _name(mj, "body", b)
        short = sname[len(bname) + 1:] if bname and sname.startswith(bname + ".") else sname
        p = _clean(short, f"site{s}")
        if p == "origin" or p in taken[link]:
            k = 2
            while f"{p}_{k}" in taken[link]:
                k += 1
            p = f"{p}_{k}"
        taken[link].add(p)
        by_name[link].setdefault("points", {})[p] = [float(v) for v in np.asarray(mj.site_pos[s]) - offset]
        node[s] = f"{tree}.{link}.{p}"
    return anchors, node


def _rest_lengths(mj) -> dict[str, float]:
    out = {}
    for k in range(mj.nnumeric):
        nm = _name(mj, "numeric", k)
        if nm.startswith(REST_KEY):
            out[nm[len(REST_KEY):]] = float(mj.numeric_data[mj.numeric_adr[k]])
    return out


def _bounds(mj, i: int, what: str, f_y: float | None) -> tuple[float, float]:
    """[t_min, f_y] of tendon i from its motor (module docstring)."""
    mujoco = require()
    acts = [a for a in range(mj.nu) if int(mj.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_TENDON)
            and int(mj.actuator_trnid[a, 0]) == i]
    if len(acts) > 1:
        raise SpecError(f"{what}: {len(acts)} actuators on one tendon are not supported")
    lo, hi = 0.0, np.inf
    if acts:
        a = acts[0]
        aw = _what(mj, "actuator", a)
        if (int(mj.actuator_gaintype[a]) != int(mujoco.mjtGain.mjGAIN_FIXED)
                or int(mj.actuator_biastype[a]) != int(mujoco.mjtBias.mjBIAS_NONE)
                or int(mj.actuator_dyntype[a]) != int(mujoco.mjtDyn.mjDYN_NONE)):
            raise SpecError(f"{aw}: only plain motors (fixed gain, no bias, no dynamics) are supported")
        scale = -float(mj.actuator_gear[a, 0]) * float(mj.actuator_gainprm[a, 0])  # t = scale ctrl
        if mj.actuator_ctrllimited[a]:
            lo, hi = sorted(scale * np.asarray(mj.actuator_ctrlrange[a], dtype=float))
        else:
            lo, hi = -np.inf, np.inf
        if mj.actuator_forcelimited[a]:
            flo, fhi = sorted(-float(mj.actuator_gear[a, 0]) * np.asarray(mj.actuator_forcerange[a], dtype=float))
            lo, hi = max(lo, flo), min(hi, fhi)
        if hi <= 0:
            raise SpecError(f"{aw}: its tension range [{lo:g}, {hi:g}] N only pushes (tot's t >= 0 pulls: "
                            "t = -gear gain ctrl)")
        lo = max(lo, 0.0)
    if not np.isfinite(hi):
        if f_y is None:
            raise SpecError(f"{what}: no bounded motor gives its tension range (ctrlrange / forcerange); "
                            "give --f-y N for such tendons")
        hi = float(f_y)
    return float(lo), float(hi)


def _cylinders(mj, links, where, tree: str, anchors: list) -> dict:
    """Wrapping cylinder geoms -> (centre node, axis node): points of the geom's link (or anchors
    for world geoms) at the geom's centre and one metre along its z axis."""
    mujoco = require()
    out = {}
    by_name = {x["name"]: x for x in links}
    used = {a["name"] for a in anchors}
    geoms = sorted({int(mj.wrap_objid[w]) for w in range(mj.nwrap)
                    if int(mj.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_CYLINDER)})
    for g in geoms:
        c = np.asarray(mj.geom_pos[g], dtype=float)
        e = c + _quat_matrix(mj.geom_quat[g])[:, 2]
        base = _clean(_name(mj, "geom", g), f"geom{g}")
        b = int(mj.geom_bodyid[g])
        if b == 0:
            names = _Names(used)
            cn, an = names(base, base), names(f"{base}_axis", base)
            anchors += [{"name": cn, "position": [float(v) for v in c]},
                        {"name": an, "position": [float(v) for v in e]}]
            out[g] = (cn, an)
            continue
        link, offset = where[b]
        pts = by_name[link].setdefault("points", {})
        names = _Names({"origin", *pts})
        cn, an = names(base, base), names(f"{base}_axis", base)
        pts[cn], pts[an] = [float(v) for v in c - offset], [float(v) for v in e - offset]
        out[g] = (f"{tree}.{link}.{cn}", f"{tree}.{link}.{an}")
    return out


def _wrapped(mj, what: str, wraps, node: dict, cylinder: dict):
    """(nodes, wraps) of a spatial tendon site - cylinder [sidesite] - site ... (tot.spec.wrap)."""
    mujoco = require()
    W = mujoco.mjtWrap
    nodes, out = [], []
    wraps = list(wraps)
    data = mujoco.MjData(mj)
    mujoco.mj_forward(mj, data)
    for k, w in enumerate(wraps):
        if int(mj.wrap_type[w]) == int(W.mjWRAP_SITE):
            nodes.append(node[int(mj.wrap_objid[w])])
            continue
        g = int(mj.wrap_objid[w])
        if not nodes or k + 1 >= len(wraps) or int(mj.wrap_type[wraps[k + 1]]) != int(W.mjWRAP_SITE):
            raise SpecError(f"{what}: a wrapping cylinder must lie between two sites")
        r = float(mj.geom_size[g, 0])
        x = {"after": len(nodes) - 1, "center": cylinder[g][0], "axis": cylinder[g][1], "radius": r}
        side = int(round(float(mj.wrap_prm[w])))
        if side >= 0:
            s = data.geom_xmat[g].reshape(3, 3).T @ (data.site_xpos[side] - data.geom_xpos[g])
            if np.linalg.norm(s) < r:
                raise SpecError(f"{what}: {_what(mj, 'site', side)} lies inside the cylinder "
                                f"{_what(mj, 'geom', g)} (MuJoCo's inside wrap) and is not supported")
            x["side"] = node[side]
        out.append(x)
    return nodes, out


def _tendons(mj, tree: str, joint_of: dict, node: dict, f_y: float | None, cylinder: dict):
    mujoco = require()
    W = mujoco.mjtWrap
    rest = _rest_lengths(mj)
    names, out = _Names(), []
    for i in range(mj.ntendon):
        what = _what(mj, "tendon", i)
        for key, desc in (("tendon_stiffness", "stiffness"), ("tendon_damping", "damping"),
                          ("tendon_frictionloss", "frictionloss"), ("tendon_armature", "armature")):
            if _nonzero(getattr(mj, key, np.zeros(mj.ntendon))[i]):
                raise SpecError(f"{what}: {desc} is not supported")
        raw = _name(mj, "tendon", i)
        t = {"name": names(raw, f"tendon{i}")}
        adr, num = int(mj.tendon_adr[i]), int(mj.tendon_num[i])
        types = [int(mj.wrap_type[w]) for w in range(adr, adr + num)]
        if all(x == int(W.mjWRAP_JOINT) for x in types):
            t["pulleys"] = [{"joint": joint_of[int(mj.wrap_objid[w])], "radius": -float(mj.wrap_prm[w])}
                            for w in range(adr, adr + num)]
            if raw in rest:
                t["rest_length"] = rest[raw]
        elif all(x == int(W.mjWRAP_SITE) for x in types):
            t["nodes"] = [node[int(mj.wrap_objid[w])] for w in range(adr, adr + num)]
        elif all(x in (int(W.mjWRAP_SITE), int(W.mjWRAP_CYLINDER)) for x in types):
            t["nodes"], t["wraps"] = _wrapped(mj, what, range(adr, adr + num), node, cylinder)
        else:
            bad = next(x for x in types if x not in (int(W.mjWRAP_JOINT), int(W.mjWRAP_SITE)))
            kind = {int(W.mjWRAP_SPHERE): "wrapping spheres", int(W.mjWRAP_CYLINDER): "wrapping cylinders",
                    int(W.mjWRAP_PULLEY): "pulleys (divisors)"}.get(bad, f"wrap type {bad}")
            raise SpecError(f"{what}: {kind} are not supported (tot imports fixed tendons and spatial "
                            "tendons through sites)")
        if mj.tendon_limited[i]:
            raise SpecError(f"{what}: a tendon length range (limit) is not supported")
        t["t_min"], t["f_y"] = _bounds(mj, i, what, f_y)
        out.append(t)
    return out


def from_mjcf(path, body: str = "mj", f_y: float | None = None) -> tuple[dict, list[str]]:
    """(spec data, notes) of an MJCF file: a tree body named ``body``, anchors, tendons, gravity,
    no path (module docstring). SpecError on what tot cannot represent."""
    mujoco = require()
    try:
        mj = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:  # MuJoCo's own message: the file and what is wrong
        msg = " ".join(str(err).split())
        raise SpecError(f"{path}: MuJoCo cannot load it: {msg[:300]}") from None
    if mj.nbody < 2 or mj.njnt == 0:
        raise SpecError(f"{path}: the model has no joints (nothing moves)")
    _check_model(mj)
    for a in range(mj.nu):
        if int(mj.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_TENDON):
            raise SpecError(f"{_what(mj, 'actuator', a)}: only actuators on tendons are supported "
                            "(tot drives the plant by tendon tensions)")
    tree = _clean(body, "mj")
    links, where, notes = _links(mj, _Names())
    _check_joint_names(links)
    joint_of = {}  # joint id (hinges in qpos order) -> tot joint name
    for x in links:
        if x["joint"]["type"] == "revolute":
            joint_of[len(joint_of)] = f"{tree}.{x['joint']['name']}"
    anchors, node = _points(mj, links, where, tree, set())
    name = bytes(mj.names[:list(mj.names).index(0)]).decode(errors="replace") if mj.names[0] else ""
    gravity = [0.0, 0.0, 0.0] if mj.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_GRAVITY) \
        else [float(v) for v in mj.opt.gravity]
    spec = {"name": _clean(name, "mjcf"),
            "description": f"imported from {getattr(path, 'name', path)} by tot import mjcf (MuJoCo {mujoco.__version__}); "
                           "coordinates: MuJoCo's qpos (relative hinge angles)",
            "gravity": gravity,
            "bodies": [{"type": "tree", "name": tree, "links": links}]}
    cylinder = _cylinders(mj, links, where, tree, anchors)
    tendons = _tendons(mj, tree, joint_of, node, f_y, cylinder)
    if anchors:
        spec["anchors"] = anchors
    if tendons:
        spec["tendons"] = tendons
    q0 = [float(v) for v in mj.qpos0]
    if any(q0):
        spec["q0"] = q0
    return spec, notes


def _check_joint_names(links) -> None:
    """Joint names unique (MuJoCo's are; unnamed or cleaned ones may collide): suffix _2, _3 ..."""
    seen = set()
    for x in links:
        j, k = x["joint"]["name"], 1
        while x["joint"]["name"] in seen:
            k += 1
            x["joint"]["name"] = f"{j}_{k}"
        seen.add(x["joint"]["name"])


def dump_yaml(spec: dict) -> str:
    """The spec as YAML, block style with lists of numbers on one line, floats as repr (exact)."""
    import yaml

    class Dumper(yaml.SafeDumper):
        pass

    def seq(dumper, data):
        flow = all(isinstance(v, (int, float)) for v in data) or all(isinstance(v, str) for v in data)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)

    Dumper.add_representer(list, seq)
    return yaml.dump(spec, Dumper=Dumper, sort_keys=False, width=100, allow_unicode=True)
