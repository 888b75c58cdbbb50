"""payload: {node, mass} (issue 24): a point mass at a node. A payload at a bar's tip equals the
bar with the merged mass, mass centre and inertia (parallel axes), and at a tree link's point the
link with the merged full tensor: same M, g and minimum time. (problems/three_link_payload.yaml's
solvers, certificates and gravity's effect: tests/test_lift.py.)"""
import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

import tot
from tot.errors import SpecError
from tot.model import build_model
from tot.model.tree import rpy_matrix
from tot.spec import parse_spec

from test_tree import spatial_tree, spec_of

ROOT = Path(__file__).resolve().parents[1]
LIFT = ROOT / "problems" / "three_link_lift.yaml"
PAYLOAD = ROOT / "problems" / "three_link_payload.yaml"


def merged_tip(d, mp):
    """The last bar carrying mp at its tip, as a heavier bar: m' = m + mp, c' the joint mass
    centre, J' = J + m (a/2 - c')^2 + mp (a - c')^2 (a point on the bar's axis: both normal axes)."""
    d = copy.deepcopy(d)
    bar = d["bodies"][0]["bars"][-1]
    a, m = bar["length"], bar["mass"]
    c = (m * a / 2 + mp * a) / (m + mp)
    bar.update(mass=m + mp, com=c, inertia=m * a**2 / 12 + m * (a / 2 - c) ** 2 + mp * (a - c) ** 2)
    return d


def test_payload_at_a_tip_is_a_heavier_bar():
    d = yaml.safe_load(PAYLOAD.read_text())
    del d["payload"]
    a = tot.Problem.from_dict(dict(d, payload={"node": "arm.l3.tip", "mass": 0.3}))
    b = tot.Problem.from_dict(merged_tip(d, 0.3))
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        np.testing.assert_allclose(a.model.eval("M", q), b.model.eval("M", q), atol=1e-14)
        np.testing.assert_allclose(a.model.eval("V", q, qd), b.model.eval("V", q, qd), atol=1e-14)
        np.testing.assert_allclose(a.model.eval("g", q), b.model.eval("g", q), atol=1e-13)
    ra = tot.solve(a, solver="reachability", grid=100)
    rb = tot.solve(b, solver="reachability", grid=100)
    assert ra.certificate.ok and rb.certificate.ok
    assert abs(ra.duration - rb.duration) <= 1e-9 * rb.duration


def test_payload_on_a_tree_point_is_a_heavier_link():
    body, mp = spatial_tree(8), 0.7
    link = body["links"][2]  # fore, with its point p
    with_load = build_model(spec_of(body, payload={"node": "arm.fore.p", "mass": mp}))
    m, c, p = link["mass"], np.array(link["com"]), np.array(link["points"]["p"])
    ixx, iyy, izz, ixy, ixz, iyz = link["inertia"]
    Ri = rpy_matrix(link["inertia_rpy"])
    I = Ri @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ Ri.T
    c2 = (m * c + mp * p) / (m + mp)
    shift = lambda d: d @ d * np.eye(3) - np.outer(d, d)  # noqa: E731 (parallel axes)
    I2 = I + m * shift(c - c2) + mp * shift(p - c2)
    merged = copy.deepcopy(body)
    merged["links"][2].update(mass=m + mp, com=c2.tolist(), inertia_rpy=[0, 0, 0],
                              inertia=[I2[0, 0], I2[1, 1], I2[2, 2], I2[0, 1], I2[0, 2], I2[1, 2]])
    heavier = build_model(spec_of(merged))
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        np.testing.assert_allclose(with_load.eval("M", q), heavier.eval("M", q), atol=1e-13)
        np.testing.assert_allclose(with_load.eval("V", q, qd) @ qd, heavier.eval("V", q, qd) @ qd, atol=1e-13)
        np.testing.assert_allclose(with_load.eval("g", q), heavier.eval("g", q), atol=1e-12)


def test_payload_needs_the_stronger_tendons():
    """At the lift's f_y = 200 N the arm with the payload cannot start from rest (pre-check)."""
    d = yaml.safe_load(PAYLOAD.read_text())
    d["tendon_defaults"]["f_y"] = 200
    r = tot.solve(tot.Problem.from_dict(d), solver="integrator", grid=200)
    assert r.status.value == "infeasible" and "s = 0" in r.message


@pytest.mark.parametrize("payload, pattern", [
    ({"node": "arm.l9.tip", "mass": 1}, r"^payload\.node: 'arm\.l9\.tip' is not a node of a body"),
    ({"node": "up", "mass": 1}, r"^payload\.node: 'up' is not a node of a body"),
    ({"node": "arm.l3.tip", "mass": 0}, r"^payload\.mass: Input should be greater than 0$"),
    ({"node": "arm.l3.tip", "mass": 1, "size": 2}, r"^payload\.size: unknown key$"),
    ({"mass": 1}, r"^payload\.node: required key missing$"),
])
def test_payload_errors(payload, pattern):
    d = yaml.safe_load(LIFT.read_text())
    with pytest.raises(SpecError, match=pattern):
        parse_spec(dict(d, payload=payload))


def test_no_payload_dumps_as_before():
    spec = tot.Problem.from_file(LIFT).spec
    assert "payload" not in spec.model_dump() and spec.payload is None
    with_load = tot.Problem.from_file(PAYLOAD).spec
    assert with_load.model_dump()["payload"] == {"node": "arm.l3.tip", "mass": 1.0}
    assert parse_spec(with_load.model_dump(mode="json")) == with_load
