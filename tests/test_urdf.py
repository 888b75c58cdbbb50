"""URDF arms (issue 24, tot.spec.urdf): a URDF copy of problems/two_link_pulley.yaml's arm has
the native spec's M, G and minimum time (1e-9); a branched spatial URDF (rpy origins, inertial
rpy, full tensors, fixed and continuous joints) against pinocchio's own URDF reader to 1e-12;
files relative to the spec's directory; unsupported joints, loops and bad files are one-line
errors naming the key and the joint."""
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

import tot
from tot.errors import SpecError
from tot.model import build_model
from tot.spec import load_spec, parse_spec

pytest.importorskip("yourdfpy")

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"


def pulley_copy(urdf: str) -> dict:
    """problems/two_link_pulley.yaml with its chain replaced by the URDF arm: pulleys on the
    joints arm.shoulder, arm.elbow, the tip a point of l2, the seed in relative angles."""
    d = yaml.safe_load((ROOT / "problems" / "two_link_pulley.yaml").read_text())
    d["bodies"] = [{"type": "urdf", "name": "arm", "file": urdf, "points": {"l2": {"tip": [3.5, 0, 0]}}}]
    for t in d["tendons"]:
        for p in t["pulleys"]:
            p["joint"] = {"arm.l1": "arm.shoulder", "arm.l2": "arm.elbow"}[p["joint"]]
    d["path"]["q_seed"] = [1.0, 1.2]
    return d


def test_two_link_pulley_from_urdf_same_model_and_time():
    d = yaml.safe_load((ROOT / "problems" / "two_link_pulley.yaml").read_text())
    native, urdf = tot.Problem.from_dict(d), tot.Problem.from_dict(pulley_copy(str(DATA / "two_link_arm.urdf")))
    A = np.array([[1.0, 0.0], [1.0, 1.0]])  # absolute = A relative
    for qr in ([0.3, 0.4], [1.0, 1.2], [-2.0, 0.7]):
        qr = np.array(qr)
        np.testing.assert_allclose(urdf.model.eval("M", qr), A.T @ native.model.eval("M", A @ qr) @ A, atol=1e-13)
        np.testing.assert_allclose(urdf.model.eval("G", qr), A.T @ native.model.eval("G", A @ qr), atol=1e-15)
    a = tot.solve(native, solver="reachability", grid=100)
    b = tot.solve(urdf, solver="reachability", grid=100)
    assert a.certificate.ok and b.certificate.ok
    assert abs(a.duration - b.duration) <= 1e-9 * a.duration


def test_spatial_urdf_against_pinocchio():
    pin = pytest.importorskip("pinocchio")
    gravity = [0.4, -1.1, -9.81]
    pm = pin.buildModelFromUrdf(str(DATA / "spatial_arm.urdf"))
    pm.gravity.linear = np.array(gravity)
    data = pm.createData()
    spec = parse_spec({"name": "u", "gravity": gravity,
                       "bodies": [{"type": "urdf", "name": "arm", "file": str(DATA / "spatial_arm.urdf")}]})
    model = build_model(spec)
    assert model.coords == tuple(f"arm.{pm.names[i]}" for i in range(1, pm.njoints))
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        # pinocchio's configuration of a continuous joint (elbow) is [cos q, sin q]
        qp = np.concatenate([[np.cos(x), np.sin(x)] if pm.nqs[i + 1] == 2 else [x] for i, x in enumerate(q)])
        Mp = pin.crba(pm, data, qp)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(model.eval("M", q), Mp, rtol=0, atol=1e-12)
        nle = pin.nonLinearEffects(pm, data, qp, qd)
        np.testing.assert_allclose(model.eval("V", q, qd) @ qd + model.eval("g", q), nle, rtol=0, atol=1e-12)
        pin.forwardKinematics(pm, data, qp)
        for i in range(1, pm.njoints):  # the joint frames are the child links' origins
            child = {"shoulder": "upper", "elbow": "fore", "twist": "hand"}[pm.names[i]]
            np.testing.assert_allclose(model.node_positions(q)[f"arm.{child}.origin"],
                                       data.oMi[i].translation, atol=1e-14)


def test_file_relative_to_the_spec_and_dump_reparses(tmp_path, monkeypatch):
    (tmp_path / "robots").mkdir()
    shutil.copy(DATA / "two_link_arm.urdf", tmp_path / "robots" / "arm.urdf")
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(pulley_copy("robots/arm.urdf")))
    monkeypatch.chdir(ROOT)  # not the spec's directory
    p = tot.Problem.from_file(tmp_path / "p.yaml")
    assert p.model.n == 2 and Path(p.spec.bodies[0].file) == tmp_path / "robots" / "arm.urdf"
    p2 = p.replace(margin=0.8)  # dumps and re-parses the spec
    assert p2.model.coords == ("arm.shoulder", "arm.elbow")
    with pytest.raises(SpecError, match=r"bodies\.0\.file: cannot read .*arm\.urdf"):
        tot.Problem.from_dict(pulley_copy("robots/arm.urdf"))  # relative to the current directory


JOINT = """<joint name="{name}" type="{type}"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>{extra}</joint>"""


def _urdf(tmp_path, joints, links=("a", "b", "c"), head=""):
    text = (f'<?xml version="1.0"?>{head}<robot name="r">'
            + "".join(f'<link name="{x}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
                      f'ixy="0" ixz="0" iyz="0"/></inertial></link>' for x in links)
            + "".join(JOINT.format(extra="", **j) for j in joints) + "</robot>")
    f = tmp_path / "r.urdf"
    f.write_text(text)
    return str(f)


def _err(file, points=None):
    with pytest.raises(SpecError) as e:
        parse_spec({"name": "u", "gravity": [0, 0, -9.81],
                    "bodies": [{"type": "urdf", "name": "arm", "file": file, "points": points or {}}]})
    msg = str(e.value)
    assert "\n" not in msg and "Traceback" not in msg
    return msg


@pytest.mark.parametrize("kind", ["prismatic", "floating", "planar"])
def test_unsupported_joint_named(tmp_path, kind):
    f = _urdf(tmp_path, [{"name": "j1", "type": "revolute", "parent": "a", "child": "b"},
                         {"name": "slide", "type": kind, "parent": "b", "child": "c"}])
    assert _err(f) == f"bodies.0.file: joint 'slide' is {kind}: only revolute, continuous and fixed joints are supported"


def test_closed_loop_named(tmp_path):
    f = _urdf(tmp_path, [{"name": "j1", "type": "revolute", "parent": "a", "child": "b"},
                         {"name": "j2", "type": "revolute", "parent": "a", "child": "c"},
                         {"name": "close", "type": "revolute", "parent": "b", "child": "c"}])
    assert _err(f).startswith("bodies.0.file: joint 'close': link 'c' is already the child of joint 'j2'")


def test_bad_files(tmp_path):
    assert _err(str(tmp_path / "none.urdf")) == f"bodies.0.file: cannot read {str(tmp_path / 'none.urdf')!r} (no such file)"
    (tmp_path / "x.urdf").write_text("<robot name='r'><link name='a'>")
    assert "is not well-formed XML" in _err(str(tmp_path / "x.urdf"))
    (tmp_path / "y.urdf").write_text("<robot name='r'><link/></robot>")
    assert "is not a readable URDF" in _err(str(tmp_path / "y.urdf"))
    f = _urdf(tmp_path, [], links=("a",), head='<!DOCTYPE r [<!ENTITY e "x">]>')
    assert "DOCTYPE / ENTITY declarations are not allowed" in _err(f)
    f = _urdf(tmp_path, [{"name": "j1", "type": "revolute", "parent": "a", "child": "b"}], links=("a", "b"))
    assert _err(f, {"nope": {"p": [0, 0, 0]}}) == "bodies.0.points: 'nope' is not a link of r.urdf"
    assert _err(f, {"b": {"origin": [0, 0, 0]}}).startswith("bodies.0.points.b: point name 'origin' is reserved")
    assert _err(f, {"b": {"p": [0, 0]}}) == "bodies.0.points.b.p: expected 3 values"
    assert _err(str(tmp_path)) == f"bodies.0.file: cannot read {str(tmp_path)!r} (not a regular file)"
    assert _err("/dev/zero") == "bodies.0.file: cannot read '/dev/zero' (not a regular file)"
    f = _urdf(tmp_path, [{"name": "j", "type": "fixed", "parent": "a", "child": "b"}], links=("a", "b"))
    assert _err(f) == "bodies.0.file: the URDF's links: no revolute joint (the tree has no coordinate)"


def test_bad_inertia_in_urdf_names_the_link(tmp_path):
    f = tmp_path / "r.urdf"
    f.write_text('<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
                 '<inertia ixx="0.01" iyy="0.01" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>'
                 '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>')
    assert _err(str(f)).startswith("bodies.0.file: link 'b' (links.1.inertia): the principal moments")


def test_load_spec_reads_a_shipped_style_file(tmp_path):
    shutil.copy(DATA / "two_link_arm.urdf", tmp_path / "arm.urdf")
    (tmp_path / "p.yaml").write_text(yaml.safe_dump(pulley_copy("arm.urdf")))
    spec = load_spec(tmp_path / "p.yaml")
    assert spec.bodies[0].n_coords == 2 and "arm.l2.tip" in spec.bodies[0].node_names()
