"""tot import mjcf (issue 25): a MuJoCo model's plant as a tot spec (a tree body), the same dynamics.

At random states the imported model's M, V qdot + g and G equal MuJoCo's mj_fullM, qfrc_bias and
-ten_J^T (q = qpos), and the motors' qfrc_actuator equals G t with t = -gear gain ctrl: on a
spatial model with quats, euler, joint offsets, a ref, two hinges in one body, full and rotated
diagonal inertias, inertia from a geom, a branch, site tendons with via points on four bodies and
a fixed tendon (measured <= 1.2e-15 relative), and on every shipped planar problem exported and
read back (<= 1e-15). Round trip export -> import: the same tot model (with the coordinate map
of the export, qpos = A q) to 1e-12 (measured <= 1e-15). Tolerances: 1e-9 (the issue's), 1e-12.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tot.mujoco import MISSING, available

pytestmark = pytest.mark.skipif(not available(), reason=MISSING)

ROOT = Path(__file__).resolve().parent.parent
RTOL = 1e-9

HAND = """
<mujoco model="hand test">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0.3 -2.0 -9.81"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <site name="a1" pos="0.1 0.2 0.3"/>
    <site name="a2" pos="-0.2 0.1 -0.1"/>
    <body name="base" pos="0.05 -0.02 0.1" quat="0.9 0.1 -0.3 0.2">
      <joint name="j1" type="hinge" axis="0.2 0.3 1" pos="0.01 0.02 -0.03"/>
      <inertial pos="0.1 0.02 0.01" mass="1.3" fullinertia="0.05 0.04 0.03 0.002 -0.001 0.003"/>
      <site name="s1" pos="0.2 0.05 0"/>
      <site name="s1b" pos="0.1 -0.05 0.02"/>
      <body name="upper" pos="0.3 0 0" euler="0.2 -0.4 0.5">
        <joint name="j2" type="hinge" axis="0 1 0" pos="0.0 0.01 0" ref="0.3"/>
        <joint name="j3" type="hinge" axis="1 0 0.2" pos="0.02 0 0.01"/>
        <inertial pos="0.15 0 0.01" quat="0.8 0.2 0.1 -0.3" mass="0.7" diaginertia="0.02 0.015 0.01"/>
        <site name="s2" pos="0.25 0.03 0"/>
        <body name="hand" pos="0.3 0 0.05">
          <joint name="j4" type="hinge" axis="0 0 1"/>
          <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.02"/>
          <site name="s3" pos="0.1 0 0"/>
        </body>
      </body>
      <body name="side" pos="0 0.2 0">
        <geom type="box" size="0.05 0.02 0.01" density="500"/>
        <site name="s4" pos="0.05 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="flex"><site site="a1"/><site site="s1"/><site site="s2"/><site site="s3"/></spatial>
    <spatial name="ext"><site site="a2"/><site site="s1b"/><site site="s4"/><site site="s2"/></spatial>
    <fixed name="coupled"><joint joint="j1" coef="0.05"/><joint joint="j3" coef="-0.03"/><joint joint="j4" coef="0.02"/></fixed>
  </tendon>
  <actuator>
    <motor name="m_flex" tendon="flex" gear="-2" ctrlrange="0 40"/>
    <motor name="m_ext" tendon="ext" gear="1" ctrlrange="-50 10"/>
    <motor name="m_c" tendon="coupled" gear="-1" forcerange="-5 30" forcelimited="true"/>
  </actuator>
</mujoco>
"""

# the exported shipped problems the importer reads back (plant2 has free bars: slide joints)
PLANAR = [p for p in sorted((ROOT / "problems").glob("*.yaml")) if p.stem != "plant2"]


def _rel(a, b, scale=None) -> float:
    scale = np.abs(b).max() if scale is None else scale
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / scale) if np.size(b) else 0.0


def _import(xml_text: str, tmp_path: Path, **kw):
    from tot.model import build_model
    from tot.mujoco.importer import from_mjcf
    from tot.spec import parse_spec

    f = tmp_path / "model.xml"
    f.write_text(xml_text)
    data, _ = from_mjcf(f, **kw)
    spec = parse_spec(data)
    return spec, build_model(spec), f


def _equal_to_mujoco(model, mj, seed=3, states=4):
    import mujoco

    from tot.mujoco import dynamics

    rng = np.random.default_rng(seed)
    scale = -mj.actuator_gear[:, 0] * mj.actuator_gainprm[:, 0]  # t = scale ctrl
    for _ in range(states):
        q, qd = rng.uniform(-2, 2, model.n), rng.uniform(-2, 2, model.n)
        M_mj, bias, ten_J = dynamics(mj, q, qd)
        M, g = model.eval("M", q), model.eval("g", q)
        assert _rel(M_mj, M) < RTOL
        assert _rel(bias, model.eval("V", q, qd) @ qd + g,
                    np.abs(M).max() * (1 + np.abs(qd).max() ** 2) + np.abs(g).max()) < RTOL
        if model.m:
            G = model.eval("G", q)
            assert _rel(-ten_J.T, G) < RTOL
            t = rng.uniform(model.t_min, model.t_max)
            d = mujoco.MjData(mj)
            d.qpos[:], d.qvel[:], d.ctrl[:] = q, qd, t / scale
            mujoco.mj_forward(mj, d)
            assert _rel(d.qfrc_actuator, G @ t) < RTOL


def test_spatial_model_dynamics_equal_mujoco(tmp_path):
    import mujoco

    spec, model, f = _import(HAND, tmp_path)
    mj = mujoco.MjModel.from_xml_path(str(f))
    assert model.n == mj.nv == 4 and model.coords == ("mj.j1", "mj.j2", "mj.j3", "mj.j4")
    assert [x.name for x in spec.bodies[0].links] == ["base", "upper_0", "upper", "hand", "side"]
    assert spec.q0 == [0.0, 0.3, 0.0, 0.0]  # qpos0 (the ref of j2)
    bounds = {t.name: (t.t_min, t.f_y) for t in spec.tendons}
    assert bounds == {"flex": (0.0, 80.0), "ext": (0.0, 50.0), "coupled": (0.0, 30.0)}
    assert spec.tendons[0].nodes == ("a1", "mj.base.s1", "mj.upper.s2", "mj.hand.s3")
    assert [(p.joint, p.radius) for p in spec.tendons[2].pulleys] == [("mj.j1", -0.05), ("mj.j3", 0.03), ("mj.j4", -0.02)]
    _equal_to_mujoco(model, mj)


@pytest.mark.parametrize("path", PLANAR, ids=lambda p: p.stem)
def test_round_trip_export_import(path, tmp_path):
    """export -> import: MuJoCo's dynamics (q = qpos), and tot's model of the original spec through
    qpos = A q: M = A^T M' A, V qdot + g = A^T (V' qdot' + g'), G = A^T G', lengths, nodes."""
    import mujoco

    from tot.model import build_model
    from tot.mujoco.export import coordinate_map, to_mjcf
    from tot.spec import load_spec

    spec0 = load_spec(path)
    model0 = build_model(spec0)
    spec, model, f = _import(to_mjcf(spec0), tmp_path)
    _equal_to_mujoco(model, mujoco.MjModel.from_xml_path(str(f)))
    A = coordinate_map(spec0)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, qd = rng.uniform(-2, 2, model0.n), rng.uniform(-2, 2, model0.n)
        x, xd = A @ q, A @ qd
        M0 = model0.eval("M", q)
        assert _rel(A.T @ model.eval("M", x) @ A, M0) < 1e-12
        b0 = model0.eval("V", q, qd) @ qd + model0.eval("g", q)
        b = model.eval("V", x, xd) @ xd + model.eval("g", x)
        assert _rel(A.T @ b, b0, np.abs(M0).max() * (1 + np.abs(qd).max() ** 2) + np.abs(model0.eval("g", q)).max()) < 1e-12
        if model0.m:
            assert _rel(A.T @ model.eval("G", x), model0.eval("G", q)) < 1e-12
            assert _rel(model.eval("L", x), model0.eval("L", q)) < 1e-12  # rest lengths kept
        nodes0, nodes = model0.node_positions(q), model.node_positions(x)
        for name, p in nodes0.items():  # arm.l1.tip -> mj.arm_l1.tip; anchors and bases by name
            parts = name.split(".")
            key = f"mj.{parts[0]}_{parts[1]}.{parts[2]}" if len(parts) == 3 else name.replace(".", "_")
            assert _rel(nodes[key], p, 1.0) < 1e-12
    assert [t.name for t in spec.tendons] == list(model0.tendon_names)
    assert np.array_equal(model.t_max, model0.t_max) and np.array_equal(model.t_min, model0.t_min)


def test_import_cli_then_tot_model(tmp_path):
    import json

    import mujoco

    from tot.cli import main
    from tot.mujoco import dynamics

    xml = tmp_path / "hand.xml"
    xml.write_text(HAND)
    out = tmp_path / "hand.yaml"
    assert main(["import", "mjcf", str(xml), "--out", str(out), "-q"]) == 0
    js = tmp_path / "m.json"
    q, qd = [0.1, -0.4, 0.7, 1.1], [0.3, -0.2, 0.5, -0.9]
    assert main(["model", str(out), "--q", ",".join(map(str, q)), "--qdot", ",".join(map(str, qd)),
                 "--json", str(js), "-q"]) == 0
    r = json.loads(js.read_text())
    M_mj, bias, ten_J = dynamics(mujoco.MjModel.from_xml_path(str(xml)), q, qd)
    assert _rel(r["M"], M_mj) < RTOL and _rel(-ten_J.T, r["G"]) < RTOL
    assert _rel(np.array(r["V"]) @ qd + np.array(r["g"]), bias) < RTOL


BAD = {
    "slide": ('<body><joint name="sl" type="slide"/><geom size="0.1" mass="1"/></body>', "joint 'sl': slide"),
    "ball": ('<body><joint name="bl" type="ball"/><geom size="0.1" mass="1"/></body>', "joint 'bl': ball"),
    "free": ('<body><freejoint name="fr"/><geom size="0.1" mass="1"/></body>', "joint 'fr': free"),
    "damping": ('<body><joint name="d" damping="0.1"/><geom size="0.1" mass="1"/></body>', "joint 'd': damping"),
    "armature": ('<body><joint name="a" armature="0.1"/><geom size="0.1" mass="1"/></body>', "joint 'a': armature"),
    "contact": ('<geom name="floor" type="plane" size="1 1 0.1"/><body><joint name="h"/>'
                '<geom name="ball" size="0.1" mass="1"/></body>', "geom 'floor' and geom 'ball'"),
}


@pytest.mark.parametrize("kind", list(BAD))
def test_unsupported_elements_are_errors_naming_them(kind, tmp_path, capsys):
    from tot.cli import main

    body, words = BAD[kind]
    default = "" if kind == "contact" else '<default><geom contype="0" conaffinity="0"/></default>'
    xml = tmp_path / "m.xml"
    xml.write_text(f'<mujoco>{default}<worldbody>{body}</worldbody></mujoco>')
    out = tmp_path / "s.yaml"
    assert main(["import", "mjcf", str(xml), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0] and not out.exists(), err


WRAPS = {  # (geoms and sites, wrap element, message); cylinders import (tests/test_mujoco_wrap.py)
    "sphere": ('<geom name="wrapS" type="sphere" size="0.05" pos="0.2 0 0"/>', '<geom geom="wrapS"/>',
               "wrapping spheres are not supported"),
    "cylinder_inside": ('<geom name="wrapC" type="cylinder" size="0.05 0.1" pos="0.2 0 0"/><site name="in" pos="0.21 0 0"/>',
                        '<geom geom="wrapC" sidesite="in"/>', r"site 'in' lies inside the cylinder geom 'wrapC' \(MuJoCo's inside wrap\)"),
}


@pytest.mark.parametrize("kind", list(WRAPS))
def test_wrapping_geometry_is_an_error(kind, tmp_path):
    from tot.errors import SpecError
    from tot.mujoco.importer import from_mjcf

    geom, wrap, words = WRAPS[kind]
    xml = tmp_path / "m.xml"
    xml.write_text(f"""<mujoco><default><geom contype="0" conaffinity="0"/></default><worldbody>
      <site name="a" pos="0 0.2 0"/>{geom}
      <body><joint name="h"/><geom size="0.05" mass="1" pos="0.4 0 0"/><site name="b" pos="0.4 0 0"/></body>
      </worldbody><tendon><spatial name="w"><site site="a"/>{wrap}<site site="b"/></spatial></tendon>
      <actuator><motor tendon="w" gear="-1" ctrlrange="0 10"/></actuator></mujoco>""")
    with pytest.raises(SpecError, match=f"tendon 'w': {words}"):
        from_mjcf(xml)


def test_equality_joint_motor_and_unbounded_tendon(tmp_path):
    from tot.errors import SpecError
    from tot.mujoco.importer import from_mjcf

    head = '<mujoco><default><geom contype="0" conaffinity="0"/></default><worldbody>' \
           '<body><joint name="h1"/><geom size="0.05" mass="1"/><body pos="0.3 0 0"><joint name="h2"/>' \
           '<geom size="0.05" mass="1"/></body></body></worldbody>'
    cases = [('<equality><joint name="eq" joint1="h1" joint2="h2"/></equality>', "equality 'eq'"),
             ('<actuator><motor name="jm" joint="h1"/></actuator>', "actuator 'jm': only actuators on tendons"),
             ('<tendon><fixed name="f"><joint joint="h1" coef="0.1"/></fixed></tendon>', "tendon 'f': no bounded motor"),
             ('<tendon><fixed name="f"><joint joint="h1" coef="0.1"/></fixed></tendon><actuator>'
              '<motor name="push" tendon="f" gear="1" ctrlrange="0 5"/></actuator>', "actuator 'push'")]
    for k, (tail, words) in enumerate(cases):
        xml = tmp_path / f"m{k}.xml"
        xml.write_text(head + tail + "</mujoco>")
        with pytest.raises(SpecError, match=words):
            from_mjcf(xml)
    spec, _ = from_mjcf(tmp_path / "m2.xml", f_y=50.0)  # --f-y bounds the unbounded tendon
    assert spec["tendons"] == [{"name": "f", "pulleys": [{"joint": "mj.h1", "radius": -0.1}], "t_min": 0.0, "f_y": 50.0}]


def test_import_then_export_gives_mujoco_back(tmp_path):
    """MJCF -> tot (tree body) -> MJCF: the exported tree has the original's dynamics (q = qpos;
    measured 1.4e-12 relative: the mass floor of the massless link between j2 and j3)."""
    import mujoco

    from tot.mujoco import dynamics
    from tot.mujoco.export import to_mjcf

    spec, model, f = _import(HAND, tmp_path)
    mj0 = mujoco.MjModel.from_xml_path(str(f))
    mj1 = mujoco.MjModel.from_xml_string(to_mjcf(spec))
    assert [mj1.tendon(i).name for i in range(mj1.ntendon)] == ["flex", "ext", "coupled"]
    rng = np.random.default_rng(5)
    for _ in range(4):
        q, qd = rng.uniform(-2, 2, 4), rng.uniform(-2, 2, 4)
        for a, b in zip(dynamics(mj0, q, qd), dynamics(mj1, q, qd)):
            assert _rel(b, a) < RTOL
    _equal_to_mujoco(model, mj1)
