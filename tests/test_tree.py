"""The spatial tree body (issue 24, tot.model.tree): a planar tree equal to a planar chain (map
the absolute angles to relative ones) has the same M, V qdot, g, G and minimum time; a spatial
branched tree with full inertia tensors against kinetic and potential energy computed by hand
(finite differences of the rotations) and Lagrange's equation by finite differences of M; against
pinocchio to 1e-12 when it is installed; and the spec errors, one line naming the key."""
from pathlib import Path

import numpy as np
import pytest
import yaml

import tot
from tot.errors import SpecError
from tot.model import build_model
from tot.model.tree import rpy_matrix
from tot.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]


def chain_as_tree(bars, name="arm"):
    """The links of a planar chain (bar frames: x along the bar, z normal) as a tree spec body."""
    links, parent, offset = [], "world", 0.0
    for b in bars:
        a, m = b["length"], b["mass"]
        J = b.get("inertia", m * a**2 / 12)
        pts = {"tail": [0, 0, 0], "tip": [a, 0, 0], **b.get("points", {})}
        links.append({"name": b["name"], "parent": parent,
                      "joint": {"name": b["name"], "type": "revolute", "axis": [0, 0, 1],
                                "origin": {"xyz": [offset, 0, 0]}},
                      "mass": m, "com": [b.get("com", a / 2), 0, 0], "inertia": [0, J, J, 0, 0, 0],
                      "points": {k: v for k, v in pts.items() if k != "tail"}})
        parent, offset = b["name"], a
    return {"type": "tree", "name": name, "links": links}


def tree_copy(d):
    """A chain spec (one planar chain based at the origin) rewritten with a tree: nodes
    arm.<bar>.tail -> arm.<bar>.origin, absolute -> relative angles in waypoints and seeds."""
    (chain,) = d["bodies"]
    assert chain["planar"] and chain["base"] == [0, 0, 0]
    text = yaml.safe_dump(dict(d, bodies=[chain_as_tree(chain["bars"])]))
    out = yaml.safe_load(text.replace(".tail", ".origin"))
    path = out.get("path", {})
    rel = lambda q: [q[0]] + [b - a for a, b in zip(q[:-1], q[1:])]  # noqa: E731
    if path.get("type") == "waypoints":
        path["q"] = [rel(q) for q in path["q"]]
    if "q_seed" in path:
        path["q_seed"] = rel(path["q_seed"])
    return out


@pytest.mark.parametrize("name", ["two_link_pulley", "three_link_lift"])
def test_planar_tree_equals_chain(name):
    d = yaml.safe_load((ROOT / "problems" / f"{name}.yaml").read_text())
    chain, tree = build_model(parse_spec(d)), build_model(parse_spec(tree_copy(d)))
    n = chain.n
    A = np.tril(np.ones((n, n)))  # q_abs = A q_rel
    rng = np.random.default_rng(1)
    for _ in range(5):
        qr, qdr = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        q, qd = A @ qr, A @ qdr
        np.testing.assert_allclose(tree.eval("M", qr), A.T @ chain.eval("M", q) @ A, atol=1e-13)
        np.testing.assert_allclose(tree.eval("V", qr, qdr) @ qdr, A.T @ chain.eval("V", q, qd) @ qd, atol=1e-13)
        np.testing.assert_allclose(tree.eval("g", qr), A.T @ chain.eval("g", q), atol=1e-13)
        np.testing.assert_allclose(tree.eval("G", qr), A.T @ chain.eval("G", q), atol=1e-13)
        Pc, Pt = chain.node_positions(q), tree.node_positions(qr)
        for k, p in Pc.items():
            if k.endswith(".tail"):
                k = k.replace(".tail", ".origin")
            if k in Pt:
                np.testing.assert_allclose(Pt[k], p, atol=1e-14)


@pytest.mark.parametrize("name", ["two_link_pulley", "three_link_lift"])
def test_planar_tree_same_minimum_time(name):
    d = yaml.safe_load((ROOT / "problems" / f"{name}.yaml").read_text())
    a = tot.solve(tot.Problem.from_dict(d), solver="reachability", grid=100)
    b = tot.solve(tot.Problem.from_dict(tree_copy(d)), solver="reachability", grid=100)
    assert a.certificate.ok and b.certificate.ok
    assert abs(a.duration - b.duration) <= 1e-9 * a.duration


def _inertia(rng):
    """A random full inertia tensor [ixx, iyy, izz, ixy, ixz, iyz] of a real mass distribution."""
    s = rng.uniform(0.01, 0.2, 3)  # second moments along principal axes
    lam = s.sum() - s  # principal moments s_j + s_k: the triangle inequality holds
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    I = Q @ np.diag(lam) @ Q.T
    return [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


def spatial_tree(seed=0):
    """A branched spatial tree: base (fixed) -> upper (revolute) -> fore (revolute); upper ->
    wrist (fixed) -> hand (revolute); tilted axes, rpy origins, inertia_rpy, full tensors."""
    rng = np.random.default_rng(seed)
    v = lambda k=3, a=0.3: rng.uniform(-a, a, k).round(6).tolist()  # noqa: E731

    def link(name, parent, jname, jtype, **kw):
        return {"name": name, "parent": parent,
                "joint": {"name": jname, "type": jtype, "axis": v(a=1.0), "origin": {"xyz": v(), "rpy": v(a=1.5)}},
                "mass": float(rng.uniform(0.3, 2.0)), "com": v(), "inertia": _inertia(rng),
                "inertia_rpy": v(a=1.5), "points": {"p": v()}, **kw}

    return {"type": "tree", "name": "arm", "links": [
        link("base", "world", "mount", "fixed"), link("upper", "base", "shoulder", "revolute"),
        link("fore", "upper", "elbow", "revolute"), link("wrist", "upper", "bracket", "fixed"),
        link("hand", "wrist", "twist", "revolute")]}


def spec_of(body, gravity=(0.3, -9.81, 1.2), **kw):
    return parse_spec({"name": "t", "gravity": list(gravity), "bodies": [body], **kw})


def _frames(body, q):
    """World position and rotation of every link frame, by hand (numpy, Rodrigues via expm)."""
    from scipy.linalg import expm

    out, k = {"world": (np.zeros(3), np.eye(3))}, 0
    for x in body["links"]:
        p0, R0 = out[x["parent"]]
        j = x["joint"]
        R = R0 @ rpy_matrix(j["origin"]["rpy"])
        p = p0 + R0 @ np.array(j["origin"]["xyz"])
        if j["type"] == "revolute":
            a = np.array(j["axis"]) / np.linalg.norm(j["axis"])
            R = R @ expm(q[k] * np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]))
            k += 1
        out[x["name"]] = (p, R)
    return out


def _energies(body, gravity, q, qd, h=1e-6):
    """K by hand from v_c and w (central differences of the frames) and U = -sum m g . p_c."""
    F, Fp, Fm = _frames(body, q), _frames(body, q + h * qd), _frames(body, q - h * qd)
    K = U = 0.0
    for x in body["links"]:
        p, R = F[x["name"]]
        c = np.array(x["com"])
        v = ((Fp[x["name"]][0] + Fp[x["name"]][1] @ c) - (Fm[x["name"]][0] + Fm[x["name"]][1] @ c)) / (2 * h)
        W = R.T @ (Fp[x["name"]][1] - Fm[x["name"]][1]) / (2 * h)  # [w]x in the link frame
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        ixx, iyy, izz, ixy, ixz, iyz = x["inertia"]
        Ri = rpy_matrix(x["inertia_rpy"])
        I = Ri @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ Ri.T
        K += 0.5 * x["mass"] * v @ v + 0.5 * w @ I @ w
        U -= x["mass"] * np.dot(gravity, p + R @ c)
    return K, U


def test_spatial_tree_energies_by_hand():
    body, gravity = spatial_tree(), np.array([0.3, -9.81, 1.2])
    model = build_model(spec_of(body, gravity))
    assert model.coords == ("arm.shoulder", "arm.elbow", "arm.twist") and model.n == 3
    rng = np.random.default_rng(2)
    for _ in range(4):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        K, U = _energies(body, gravity, q, qd)
        assert abs(0.5 * qd @ model.eval("M", q) @ qd - K) <= 1e-8 * K  # central differences, h = 1e-6
        assert abs(float(model.eval("U", q)[0]) - U) <= 1e-12 * (1 + abs(U))
        # g = dU/dq against central differences of U by hand
        gfd = [(_energies(body, gravity, q + 1e-6 * e, qd)[1] - _energies(body, gravity, q - 1e-6 * e, qd)[1]) / 2e-6
               for e in np.eye(3)]
        np.testing.assert_allclose(model.eval("g", q), gfd, atol=1e-7)
        P = model.node_positions(q)
        F = _frames(body, q)
        for x in body["links"]:
            p, R = F[x["name"]]
            np.testing.assert_allclose(P[f"arm.{x['name']}.origin"], p, atol=1e-14)
            np.testing.assert_allclose(P[f"arm.{x['name']}.p"], p + R @ x["points"]["p"], atol=1e-14)


def test_spatial_tree_lagrange_by_finite_differences():
    """V qdot = Mdot qdot - 1/2 d/dq (qdot^T M qdot), with central differences of M."""
    model = build_model(spec_of(spatial_tree(3)))
    rng = np.random.default_rng(4)
    h = 1e-5
    for _ in range(4):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        dM = [(model.eval("M", q + h * e) - model.eval("M", q - h * e)) / (2 * h) for e in np.eye(3)]
        Mdot = sum(qd[i] * dM[i] for i in range(3))
        rhs = Mdot @ qd - 0.5 * np.array([qd @ dM[i] @ qd for i in range(3)])
        np.testing.assert_allclose(model.eval("V", q, qd) @ qd, rhs, atol=1e-8)
        # energy: d/dt (K + U) = qdot^T (tau - ...) = 0 for tau = 0: qd^T (M qdd + V qd + g) with
        # qdd = -M^-1 (V qd + g) makes dE/dt = qd^T M qdd + 1/2 qd^T Mdot qd + g^T qd = 0 iff
        # qd^T (Mdot / 2 - V) qd = 0 (skew symmetry of Mdot - 2 V)
        assert abs(qd @ (Mdot - 2 * model.eval("V", q, qd)) @ qd) <= 1e-8


def _pinocchio_model(body, gravity):
    pin = pytest.importorskip("pinocchio")
    model = pin.Model()
    model.gravity.linear = np.array(gravity, dtype=float)
    where = {"world": (0, pin.SE3.Identity())}  # link -> (pinocchio joint, placement in its frame)
    for x in body["links"]:
        jid, X0 = where[x["parent"]]
        j = x["joint"]
        X = X0 * pin.SE3(rpy_matrix(j["origin"]["rpy"]), np.array(j["origin"]["xyz"], dtype=float))
        if j["type"] == "revolute":
            a = np.array(j["axis"], dtype=float) / np.linalg.norm(j["axis"])
            jid, X = model.addJoint(jid, pin.JointModelRevoluteUnaligned(a), X, j["name"]), pin.SE3.Identity()
        ixx, iyy, izz, ixy, ixz, iyz = x["inertia"]
        Ri = rpy_matrix(x["inertia_rpy"])
        I = Ri @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ Ri.T
        model.appendBodyToJoint(jid, pin.Inertia(x["mass"], np.array(x["com"], dtype=float), I), X)
        where[x["name"]] = (jid, X)
    return pin, model


def test_spatial_tree_against_pinocchio():
    body, gravity = spatial_tree(5), [0.3, -9.81, 1.2]
    pin, pm = _pinocchio_model(body, gravity)
    data = pm.createData()
    model = build_model(spec_of(body, gravity))
    rng = np.random.default_rng(6)
    for _ in range(10):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        Mp = pin.crba(pm, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(model.eval("M", q), Mp, rtol=0, atol=1e-12)
        nle = pin.nonLinearEffects(pm, data, q, qd)
        np.testing.assert_allclose(model.eval("V", q, qd) @ qd + model.eval("g", q), nle, rtol=0, atol=1e-12)


def test_tree_nodes_for_tendons_pulleys_and_task_paths():
    body = spatial_tree(7)
    spec = spec_of(body, anchors=[{"name": "A", "position": [0.5, 0.5, 0.5]}],
                   tendon_defaults={"f_y": 100},
                   tendons=[{"name": "s", "nodes": ["A", "arm.upper.p", "arm.fore.p"]},
                            {"name": "w", "pulleys": [{"joint": "arm.elbow", "radius": 0.05},
                                                      {"joint": "arm.twist", "radius": -0.02}]}],
                   path={"type": "task", "node": "arm.fore.origin", "r": ["0.2 + 0.0*s", "0", "0"], "q_seed": [0, 0, 0]})
    model = build_model(spec)
    q = np.array([0.4, -0.7, 1.1])
    G = model.eval("G", q)
    np.testing.assert_array_equal(G[:, 1], [0.0, 0.05, -0.02])
    h = 1e-6  # G = -dL/dq of the via-point tendon
    fd = [-(model.eval("L", q + h * e)[0] - model.eval("L", q - h * e)[0]) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(G[:, 0], fd, atol=1e-8)
    with pytest.raises(SpecError, match="one angle"):
        build_model(spec.model_copy(update={"tendons": [spec.tendons[1].model_copy(update={"pulleys": [
            spec.tendons[1].pulleys[0].model_copy(update={"angle": "phi"})]})]}))


def _bad(edit, pattern):
    body = spatial_tree()
    edit(body)
    with pytest.raises(SpecError, match=pattern) as e:
        spec_of(body)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("edit, pattern", [
    (lambda b: b["links"][1].update(colour=1), r"^bodies\.0\.links\.1\.colour: unknown key$"),
    (lambda b: b["links"][1]["joint"].update(kind=1), r"^bodies\.0\.links\.1\.joint\.kind: unknown key$"),
    (lambda b: b["links"][2].update(mass=-1), r"^bodies\.0\.links\.2\.mass: Input should be greater than or equal to 0$"),
    (lambda b: b["links"][2].update(inertia=[1, 1, 1, 2, 0, 0]), r"^bodies\.0\.links\.2\.inertia: the inertia is not positive semidefinite"),
    (lambda b: b["links"][2].update(inertia=[1, 1, 3, 0, 0, 0]), r"^bodies\.0\.links\.2\.inertia: the principal moments .* triangle"),
    (lambda b: b["links"][2].update(inertia=[1, 1, 1]), r"^bodies\.0\.links\.2\.inertia: List should have at least 6 items"),
    (lambda b: b["links"][2]["joint"].update(axis=[0, 0, 0]), r"^bodies\.0\.links\.2\.joint\.axis: the axis must be non-zero$"),
    (lambda b: b["links"][2]["joint"].update(type="prismatic"), r"^bodies\.0\.links\.2\.joint\.type: should be 'revolute' or 'fixed'$"),
    (lambda b: b["links"][2].update(parent="hand"), r"^bodies\.0\.links\.2\.parent: 'hand' is neither 'world' nor an earlier link$"),
    (lambda b: b["links"][2].update(name="upper"), r"^bodies\.0\.links\.2\.name: duplicate link name 'upper'$"),
    (lambda b: b["links"][2]["joint"].update(name="shoulder"), r"^bodies\.0\.links\.2\.joint\.name: duplicate joint name 'shoulder'$"),
    (lambda b: b["links"][2].update(points={"origin": [0, 0, 0]}), r"^bodies\.0\.links\.2\.points: point name 'origin' is reserved"),
    (lambda b: b["links"][2].update(name="a.b"), r"^bodies\.0\.links\.2\.name: a name is 1 to 64 characters"),
    (lambda b: b.update(links=[]), r"^bodies\.0\.links: List should have at least 1 item"),
    (lambda b: [x["joint"].update(type="fixed") for x in b["links"]], r"^bodies\.0\.links: no revolute joint \(the tree has no coordinate\)$"),
])
def test_spec_errors(edit, pattern):
    _bad(edit, pattern)


def test_perturbation_refuses_trees():
    from tot.control.plant import perturb_spec
    from tot.errors import TotError

    with pytest.raises(TotError, match=r"perturbing a tree or URDF body \(arm\) is not supported"):
        perturb_spec(spec_of(spatial_tree()), 0.1)


def test_animation_draws_the_links():
    """tot animate: a tree's links are drawn from each link's origin to its children's origins
    and its points, its pulleys as rings at the joint's link origin."""
    from tot.plots.animation import Scene

    d = yaml.safe_load((ROOT / "problems" / "two_link_pulley.yaml").read_text())
    p = tot.Problem.from_dict(tree_copy(d))
    scene, idx = Scene(p), {n: k for k, n in enumerate(p.model.node_names)}
    assert sorted(scene.bars) == sorted([(idx["arm.l1.origin"], idx["arm.l2.origin"]),
                                         (idx["arm.l1.origin"], idx["arm.l1.tip"]),
                                         (idx["arm.l2.origin"], idx["arm.l2.tip"])])
    assert {node for _, node, _ in scene.rings} == {idx["arm.l1.origin"], idx["arm.l2.origin"]}


def test_diagnosis_names_tree_joints():
    """A tree joint whose tendons all pull one way is named as a joint (tot.model.diagnose)."""
    from tot.model.diagnose import diagnose, one_way_sentence

    spec = spec_of(spatial_tree(), tendon_defaults={"f_y": 100}, tendons=[
        {"name": "a", "pulleys": [{"joint": "arm.shoulder", "radius": 0.05}]},
        {"name": "b", "pulleys": [{"joint": "arm.shoulder", "radius": -0.05}]},
        {"name": "c", "pulleys": [{"joint": "arm.elbow", "radius": 0.05}]},
        {"name": "d", "pulleys": [{"joint": "arm.twist", "radius": 0.05}, {"joint": "arm.elbow", "radius": -0.02}]}])
    model = build_model(spec)
    elbow, twist = diagnose(model, model.eval("G", [0.1, 0.2, 0.3])).one_way  # d cannot pull elbow alone
    assert one_way_sentence(model, twist).startswith("joint arm.twist: its tendons (d) all pull one way (+arm.twist)")
    assert one_way_sentence(model, elbow).startswith("joint arm.elbow: no tensions t >= 0 give a generalized "
                                                     "force along -arm.elbow")
