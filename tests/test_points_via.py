"""Points on bars and via points (issue 24): forward kinematics by hand, G = -dL/dq against
central differences of L, an eyelet that runs on to the same bar, and the spec errors."""
import numpy as np
import pytest

from tot.errors import SpecError
from tot.model import build_model
from tot.problem import Problem
from tot.spec import parse_spec


def _spec(bars=None, tendons=None, planar=True, extra=None, path=None):
    d = {
        "name": "pts", "gravity": [0, -9.81, 0],
        "bodies": [{"type": "chain", "name": "arm", "base": [0.1, 0.2, 0.0], "planar": planar,
                    "bars": bars or [{"name": "l1", "length": 0.5, "mass": 1.0},
                                     {"name": "l2", "length": 0.4, "mass": 0.5,
                                      "points": {"eye": [0.1, 0.05, 0.02], "hook": [0.3, -0.04, 0.0]}}]}],
        "anchors": [{"name": "A", "position": [-0.3, 0.0, 0.0]}, {"name": "B", "position": [0.2, 0.6, 0.0]}],
        "tendon_defaults": {"f_y": 100},
        "tendons": tendons or [],
    }
    if extra:
        d["bodies"].append(extra)
    if path:
        d["path"] = path
    return parse_spec(d)


def _Rz(t):
    return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])


def _Ry(p):  # Ry(phi) maps x to [c phi, 0, -s phi]: phi > 0 points the bar towards -z
    return np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])


def test_planar_points_by_hand():
    model = build_model(_spec())
    q = np.array([0.3, 1.1])
    P = model.node_positions(q)
    tail = np.array([0.1, 0.2, 0]) + 0.5 * np.array([np.cos(0.3), np.sin(0.3), 0])
    x, y = np.array([np.cos(1.1), np.sin(1.1), 0]), np.array([-np.sin(1.1), np.cos(1.1), 0])
    np.testing.assert_allclose(P["arm.l2.eye"], tail + 0.1 * x + 0.05 * y + [0, 0, 0.02], atol=1e-15)
    np.testing.assert_allclose(P["arm.l2.hook"], tail + 0.3 * x - 0.04 * y, atol=1e-15)
    assert "arm.l2.eye" in model.node_names


def test_spatial_and_free_bar_points_by_hand():
    fb = {"type": "free_bar", "name": "rod", "length": 0.6, "mass": 1.0, "planar": False,
          "points": {"p": [0.2, 0.1, -0.05]}}
    spec = _spec(planar=False, extra=fb,
                 bars=[{"name": "l1", "length": 0.5, "mass": 1.0, "points": {"e": [0.2, 0.03, 0.07]}}])
    model = build_model(spec)
    q = np.array([0.7, -0.4, 0.3, -0.2, 0.5, 1.2, 0.35])  # arm theta, phi; rod x, y, z, theta, phi
    P = model.node_positions(q)
    R = _Rz(0.7) @ _Ry(-0.4)
    np.testing.assert_allclose(P["arm.l1.e"], np.array([0.1, 0.2, 0]) + R @ [0.2, 0.03, 0.07], atol=1e-15)
    np.testing.assert_allclose(R[:, 0], (np.array(P["arm.l1.tip"]) - [0.1, 0.2, 0]) / 0.5, atol=1e-15)
    R2 = _Rz(1.2) @ _Ry(0.35)
    tail = np.array([0.3, -0.2, 0.5]) - 0.3 * R2[:, 0]
    np.testing.assert_allclose(P["rod.tail"], tail, atol=1e-15)
    np.testing.assert_allclose(P["rod.p"], tail + R2 @ [0.2, 0.1, -0.05], atol=1e-15)


def _fd_G(model, q, h=1e-6):
    cols = []
    for i in range(model.n):
        e = np.zeros(model.n)
        e[i] = h
        cols.append(-(model.eval("L", q + e) - model.eval("L", q - e)) / (2 * h))
    return np.array(cols)  # n x m


def test_G_is_minus_dL_dq_for_points_and_via_points():
    fb = {"type": "free_bar", "name": "rod", "length": 0.6, "mass": 1.0, "planar": True,
          "points": {"mid": [0.3, 0.02, 0.0]}}
    tendons = [{"name": "t1", "nodes": ["A", "arm.l2.eye"]},
               {"name": "t2", "nodes": ["B", "arm.l1.tip", "arm.l2.hook"]},  # eyelet on the elbow
               {"name": "t3", "nodes": ["A", "B", "arm.l2.tip"]},  # eyelet on a fixed anchor
               {"name": "t4", "nodes": ["arm.l1.tail", "rod.mid", "arm.l2.eye", "rod.tip"]}]
    model = build_model(_spec(tendons=tendons, extra=fb))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = np.r_[rng.uniform(-2, 2, 2), rng.uniform(-0.5, 0.5, 2), rng.uniform(-2, 2)]
        G = model.eval("G", q)
        np.testing.assert_allclose(G, _fd_G(model, q), atol=1e-8)  # FD error ~1e-10 here
        P = {k: np.array(v) for k, v in model.node_positions(q).items()}
        seg = lambda *ns: sum(np.linalg.norm(P[b] - P[a]) for a, b in zip(ns[:-1], ns[1:]))  # noqa: E731
        L = model.eval("L", q)
        np.testing.assert_allclose(L, [seg("A", "arm.l2.eye"), seg("B", "arm.l1.tip", "arm.l2.hook"),
                                       seg("A", "B", "arm.l2.tip"),
                                       seg("arm.l1.tail", "rod.mid", "arm.l2.eye", "rod.tip")], atol=1e-14)


def test_running_on_from_an_eyelet_to_the_same_bar_is_tied_at_the_eyelet():
    tendons = [{"name": "tied", "nodes": ["A", "arm.l2.eye"]},
               {"name": "runs_on", "nodes": ["A", "arm.l2.eye", "arm.l2.tip"]},
               {"name": "runs_on2", "nodes": ["A", "arm.l2.eye", "arm.l2.hook", "arm.l2.tip"]}]
    model = build_model(_spec(tendons=tendons))
    for q in ([0.3, 1.1], [-1.0, 2.5], [2.0, -0.7]):
        G = model.eval("G", np.array(q))
        assert np.all(G[:, 0] != 0)
        np.testing.assert_array_equal(G[:, 1], G[:, 0])  # the on-bar segment takes exactly no force
        np.testing.assert_array_equal(G[:, 2], G[:, 0])
        L = model.eval("L", np.array(q))
        np.testing.assert_allclose(L[1] - L[0], np.linalg.norm([0.3, -0.05, -0.02]),
                                   atol=1e-14)


def test_task_path_follows_a_point():
    tendons = [{"name": "t1", "nodes": ["A", "arm.l2.eye"]}]
    x0, y0, _ = build_model(_spec(tendons=tendons)).node_positions(np.array([0.6, 1.6]))["arm.l2.eye"]
    path = {"type": "task", "node": "arm.l2.eye", "r": [f"{x0!r} + 0.1 * s", f"{y0!r}"], "q_seed": [0.6, 1.6]}
    p = Problem.from_spec(_spec(tendons=tendons, path=path))
    s = np.linspace(0, 1, 7)
    q = p.path(s, 0)
    k = p.model.node_names.index("arm.l2.eye")
    for sk, qk in zip(s, q):
        np.testing.assert_allclose(np.asarray(p.model.nodes(qk))[:2, k], [x0 + 0.1 * sk, y0], atol=1e-8)


@pytest.mark.parametrize("change, key", [
    (lambda d: d["bodies"][0]["bars"][1]["points"].update({"tip": [0, 0, 0]}), "bodies.0.bars.1.points"),
    (lambda d: d["bodies"][0]["bars"][1]["points"].update({"a.b": [0, 0, 0]}), "bodies.0.bars.1.points"),
    (lambda d: d["bodies"][0]["bars"][1]["points"].update({"x": [0, 0]}), "bodies.0.bars.1.points.x"),
    (lambda d: d["tendons"].append({"name": "t", "nodes": ["A"]}), "tendons.0.nodes"),
    (lambda d: d["anchors"].append({"name": "arm.l2.eye", "position": [0, 0, 0]}), "anchors.2.name"),
])
def test_spec_errors_name_the_key(change, key):
    d = _spec().model_dump(mode="python")
    change(d)
    with pytest.raises(SpecError) as err:
        parse_spec(d)
    assert str(err.value).startswith(key + ":"), str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("nodes, words", [
    (["A", "arm.l2.eye", "arm.l2.eye", "arm.l2.tip"], "same point"),
    (["A", "arm.l1.tip", "arm.l2.tail"], "same point"),  # one point by two names
    (["arm.l2.eye", "arm.l2.tip"], "one rigid bar"),
    (["A", "B"], "fixed points"),
    (["A", "nowhere"], "unknown node"),
])
def test_build_errors(nodes, words):
    with pytest.raises(SpecError, match=words) as err:
        build_model(_spec(tendons=[{"name": "t", "nodes": nodes}]))
    assert str(err.value).startswith("tendons.t.nodes:")


def test_a_spec_without_points_dumps_as_before():
    """The spec digest (tot.saved.spec_digest: every key written out) of a spec without points
    is the one it had before points existed, so saved results still load."""
    d = _spec().model_dump(mode="json")
    assert "points" not in d["bodies"][0]["bars"][0] and d["bodies"][0]["bars"][1]["points"]
    assert parse_spec(d) == _spec()
