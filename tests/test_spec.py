"""Spec validation (tot.spec, and the checks that need the model: tot.model, tot.problem).

Every malformed spec gives a SpecError whose message is one line and names the offending key
(dotted path into the YAML, list items by index: ``bodies.0.bars.0.mass``). The format itself
is documented in docs/spec.md.
"""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from tot.model import build_model
from tot.problem import Problem
from tot.spec import SpecError, load_spec, parse_spec

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"
PROBLEMS = sorted(p.stem for p in PROBLEMS_DIR.glob("*.yaml"))

NAN, INF = float("nan"), float("inf")

FREE_BAR = {"type": "free_bar", "name": "fb", "length": 1.0, "mass": 1.0, "planar": False}


def plant1() -> dict:
    """A valid spec to break: problems/plant1.yaml (4 DOF, 6 tendons) as a plain dict."""
    return yaml.safe_load((PROBLEMS_DIR / "plant1.yaml").read_text())


def _walk(d, path):
    for k in path[:-1]:
        d = d[k]
    return d


def put(path: tuple, value):
    """Mutation: set d[path] = value (creating the last key)."""
    def f(d):
        _walk(d, path)[path[-1]] = value
    return f


def drop(path: tuple):
    def f(d):
        del _walk(d, path)[path[-1]]
    return f


def add_body(body: dict):
    def f(d):
        d["bodies"].append(body)
    return f


# pydantic reports a discriminated union member as an extra location component: the message
# reads 'bodies.0.chain.bars.0.mass' (and 'path.waypoints.q', 'limits.qdot.float').
# (fixed: _format_error drops the union tags; the tag column is kept for the record)

# (id, mutation, key the message must name, union tag in the way)
CASES = [
    # unknown keys
    ("unknown-top", put(("colour",), "red"), "colour", False),
    ("unknown-bar", put(("bodies", 0, "bars", 0, "colour"), 1), "bodies.0.bars.0.colour", True),
    ("unknown-chain", put(("bodies", 1, "joint_limits"), 1), "bodies.1.joint_limits", True),
    ("unknown-anchor", put(("anchors",), [{"name": "A", "position": [0, 0, 0], "fixed": True}]),
     "anchors.0.fixed", False),
    ("unknown-tendon", put(("tendons", 2, "stiffness"), 1e3), "tendons.2.stiffness", False),
    ("unknown-defaults", put(("tendon_defaults", "f_max"), 1), "tendon_defaults.f_max", False),
    ("unknown-limits", put(("limits",), {"jerk": 1}), "limits.jerk", False),
    ("unknown-path", put(("path",), {"type": "expression", "q": ["s"] * 4, "speed": 1}), "path.speed", True),
    # wrong sizes (those that need n are in test_problem_level_errors)
    ("gravity-2", put(("gravity",), [0, -9.81]), "gravity", False),
    ("gravity-4", put(("gravity",), [0, 0, -9.81, 0]), "gravity", False),
    ("base-4", put(("bodies", 0, "base"), [0, 0, 0, 0]), "bodies.0.base", True),
    ("anchor-2", put(("anchors",), [{"name": "A", "position": [0, 0]}]), "anchors.0.position", False),
    # more than two nodes are via points (tests/test_points_via.py); more than MAX_VIA is an error
    ("tendon-101-nodes", put(("tendons", 0, "nodes"), ["arm1.base", "arm2.b3.tip"] * 50 + ["arm1.base"]),
     "tendons.0.nodes", False),
    ("tendon-1-node", put(("tendons", 0, "nodes"), ["arm1.base"]), "tendons.0.nodes", False),
    ("no-bodies", put(("bodies",), []), "bodies", False),
    ("no-bars", put(("bodies", 0, "bars"), []), "bodies.0.bars", True),
    ("waypoints-1", put(("path",), {"type": "waypoints", "q": [[0, 0, 0, 0]]}), "path.q", True),
    ("task-r-4", put(("path",), {"type": "task", "node": "arm1.b2.tip", "r": ["s"] * 4,
                                 "q_seed": [0, 0, 0, 0]}), "path.r", True),
    # non-numeric
    ("mass-text", put(("bodies", 0, "bars", 0, "mass"), "heavy"), "bodies.0.bars.0.mass", True),
    ("gravity-text", put(("gravity",), ["down", 0, 0]), "gravity.0", False),
    ("q0-text", put(("q0",), [1.2, "x", 1.94, 2.84]), "q0.1", False),
    ("f_y-text", put(("tendons", 1, "f_y"), "strong"), "tendons.1.f_y", False),
    ("margin-list", put(("margin",), [0.5]), "margin", False),
    ("limits-text", put(("limits",), {"qdot": "fast"}), "limits.qdot", False),
    ("name-list", put(("name",), ["a"]), "name", False),
    # non-finite
    ("mass-nan", put(("bodies", 0, "bars", 1, "mass"), NAN), "bodies.0.bars.1.mass", True),
    ("length-inf", put(("bodies", 1, "bars", 0, "length"), INF), "bodies.1.bars.0.length", True),
    ("gravity-nan", put(("gravity",), [0, 0, NAN]), "gravity.2", False),
    ("base-inf", put(("bodies", 1, "base"), [INF, 0, 0]), "bodies.1.base.0", True),
    ("anchor-nan", put(("anchors",), [{"name": "A", "position": [0, NAN, 0]}]), "anchors.0.position.1", False),
    ("q0-inf", put(("q0",), [1.2, 0.3, -INF, 2.84]), "q0.2", False),
    ("f_y-inf", put(("tendons", 0, "f_y"), INF), "tendons.0.f_y", False),
    ("defaults-f_y-nan", put(("tendon_defaults", "f_y"), NAN), "tendon_defaults.f_y", False),
    ("margin-nan", put(("margin",), NAN), "margin", False),
    ("limits-nan", put(("limits",), {"qddot": NAN}), "limits.qddot", False),
    ("sdot-inf", put(("sdot_end",), INF), "sdot_end", False),
    # non-positive masses, lengths, inertias, bounds
    ("mass-0", put(("bodies", 0, "bars", 0, "mass"), 0), "bodies.0.bars.0.mass", True),
    ("mass-neg", put(("bodies", 1, "bars", 1, "mass"), -0.6), "bodies.1.bars.1.mass", True),
    ("length-0", put(("bodies", 0, "bars", 1, "length"), 0.0), "bodies.0.bars.1.length", True),
    ("length-neg", put(("bodies", 0, "bars", 0, "length"), -1.0), "bodies.0.bars.0.length", True),
    ("inertia-0", put(("bodies", 0, "bars", 0, "inertia"), 0), "bodies.0.bars.0.inertia", True),
    ("com-neg", put(("bodies", 0, "bars", 0, "com"), -0.1), "bodies.0.bars.0.com", True),
    ("free-mass-0", add_body({**FREE_BAR, "mass": 0}), "bodies.2.mass", True),
    ("free-length-neg", add_body({**FREE_BAR, "length": -1}), "bodies.2.length", True),
    ("free-inertia-neg", add_body({**FREE_BAR, "inertia": -1}), "bodies.2.inertia", True),
    ("f_y-0", put(("tendons", 3, "f_y"), 0), "tendons.3.f_y", False),
    ("t_min-neg", put(("tendons", 0, "t_min"), -1), "tendons.0.t_min", False),
    ("defaults-f_y-neg", put(("tendon_defaults", "f_y"), -100), "tendon_defaults.f_y", False),
    ("rest-length-0", put(("tendons", 0), {"name": "t1", "pulleys": [{"joint": "arm1.b1", "radius": 0.1}],
                                           "rest_length": 0}), "tendons.0.rest_length", False),
    ("margin-0", put(("margin",), 0), "margin", False),
    ("margin-above-1", put(("margin",), 1.5), "margin", False),
    ("sdot-neg", put(("sdot_start",), -1), "sdot_start", False),
    # missing keys, wrong choices, inconsistent tendons
    ("no-name", drop(("name",)), "name", False),
    ("no-gravity", drop(("gravity",)), "gravity", False),
    ("no-planar", drop(("bodies", 0, "planar")), "bodies.0.planar", True),
    ("no-bar-mass", drop(("bodies", 0, "bars", 1, "mass")), "bodies.0.bars.1.mass", True),
    ("body-type", put(("bodies", 0, "type"), "blob"), "bodies.0", False),
    ("no-body-type", drop(("bodies", 0, "type")), "bodies.0", False),
    ("path-type", put(("path",), {"type": "spiral"}), "path", False),
    ("allocation", put(("allocation",), "magic"), "allocation", False),
    ("pulley-angle", put(("tendons", 0), {"name": "t1", "pulleys": [{"joint": "arm1.b1", "radius": 0.1,
                                                                     "angle": "psi"}]}),
     "tendons.0.pulleys.0.angle", False),
    ("tendon-both-kinds", put(("tendons", 0, "pulleys"), [{"joint": "arm1.b1", "radius": 0.1}]), "tendons.0", False),
    ("tendon-no-kind", drop(("tendons", 0, "nodes")), "tendons.0", False),
    ("tendon-empty-pulleys", put(("tendons", 0), {"name": "t1", "pulleys": []}), "tendons.0", False),
]


def _message(mutation) -> str:
    data = plant1()
    mutation(data)
    with pytest.raises(SpecError) as info:
        parse_spec(data, "bad.yaml")
    return str(info.value)


def _loc(msg: str) -> list[str]:
    """The key of 'source: key: text' as its dotted components."""
    return msg.split(": ")[1].split(".")


def _is_subsequence(part: list[str], whole: list[str]) -> bool:
    it = iter(whole)
    return all(p in it for p in part)


@pytest.mark.parametrize("mutation, key", [
    pytest.param(m, k, id=i) for i, m, k, tag in CASES])
def test_bad_spec_names_key(mutation, key):
    msg = _message(mutation)
    assert "\n" not in msg
    assert msg.startswith("bad.yaml: ")
    parts = key.split(".")
    assert _loc(msg)[:len(parts)] == parts, msg  # the key, or an item of it (gravity.2)


@pytest.mark.parametrize("mutation, key", [pytest.param(m, k, id=i) for i, m, k, _ in CASES])
def test_bad_spec_one_line_error(mutation, key):
    """Every case fails with one line whose key contains the expected key's components in
    order (union tags such as 'chain' may sit in between until the xfail above is fixed)."""
    msg = _message(mutation)
    assert "\n" not in msg and "Traceback" not in msg
    assert _is_subsequence(key.split("."), _loc(msg)), msg


@pytest.mark.parametrize("value", [True, "1.0"], ids=["bool", "numeric-string"])
def test_non_numeric_scalars_are_rejected(value):
    msg = _message(put(("bodies", 0, "bars", 0, "mass"), value))
    assert "mass" in msg


def test_short_vector_message_says_expected_size():
    msg = _message(put(("gravity",), [0, -9.81]))
    assert "missing" not in msg and "3" in msg


def test_limits_list_with_nan_names_the_item():
    msg = _message(put(("limits",), {"qdot": [1.0, NAN, 1.0, 1.0]}))
    assert "limits.qdot.1" in msg and "finite" in msg


def test_duplicate_names():
    assert "'arm1'" in _message(put(("bodies", 1, "name"), "arm1"))
    assert "'arm1'" in _message(put(("anchors",), [{"name": "arm1", "position": [0, 0, 0]}]))
    assert "'t1'" in _message(put(("tendons", 1, "name"), "t1"))


def test_tendon_without_f_y_names_tendon():
    msg = _message(drop(("tendon_defaults",)))
    assert "'t1'" in msg and "f_y" in msg


def test_not_a_mapping():
    for data in ([1, 2], None, "plant"):
        with pytest.raises(SpecError, match="bad.yaml: the spec must be a YAML mapping"):
            parse_spec(data, "bad.yaml")


# ---------------------------------------------------------------------------------------------
# Errors found when building the model (node and joint names, bounds)
# ---------------------------------------------------------------------------------------------

MODEL_CASES = [
    ("missing-node", put(("tendons", 0, "nodes"), ["arm1.base", "arm2.b9.tip"]), ["tendons.t1.nodes", "'arm2.b9.tip'"]),
    ("missing-anchor", put(("tendons", 1, "nodes"), ["nowhere", "arm2.base"]), ["tendons.t2.nodes", "'nowhere'"]),
    ("bar-not-node", put(("tendons", 2, "nodes"), ["arm1.b1", "arm2.b3.tip"]), ["tendons.t3.nodes", "'arm1.b1'"]),
    ("no-tail-suffix", put(("tendons", 2, "nodes"), ["arm1.b1.middle", "arm2.b3.tip"]),
     ["tendons.t3.nodes", "'arm1.b1.middle'"]),
    ("same-ends", put(("tendons", 0, "nodes"), ["arm1.base", "arm1.base"]), ["tendons.t1.nodes", "'arm1.base'"]),
    ("pulley-joint", put(("tendons", 0), {"name": "t1", "pulleys": [{"joint": "arm1.b7", "radius": 0.1}]}),
     ["tendons.t1.pulleys", "'arm1.b7'"]),
    ("t_min-above-f_y", put(("tendons", 5, "t_min"), 150), ["tendons.t6", "f_y"]),
]


@pytest.mark.parametrize("mutation, words", [pytest.param(m, w, id=i) for i, m, w in MODEL_CASES])
def test_model_level_errors(mutation, words):
    data = plant1()
    mutation(data)
    spec = parse_spec(data, "bad.yaml")
    with pytest.raises(SpecError) as info:
        build_model(spec)
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_free_bar_nodes_resolve():
    """<free_bar>.tail/.tip and <chain>.base are node names; a free bar has no .base."""
    data = plant1()
    data["bodies"].append(FREE_BAR)
    data["tendons"].append({"name": "t7", "nodes": ["arm1.b2.tip", "fb.tail"]})
    data["tendons"].append({"name": "t8", "nodes": ["fb.tip", "arm2.base"]})
    model = build_model(parse_spec(data))
    assert {"fb.tail", "fb.tip", "arm1.base", "arm2.base", "arm1.b1.tail"} <= set(model.node_names)
    data["tendons"].append({"name": "t9", "nodes": ["fb.base", "arm2.base"]})
    with pytest.raises(SpecError, match=r"tendons\.t9\.nodes: unknown node 'fb.base'"):
        build_model(parse_spec(data))


# ---------------------------------------------------------------------------------------------
# Errors that need n: sizes of q0, limits and the path (Problem.from_spec)
# ---------------------------------------------------------------------------------------------

def _case(case_id, mutation, key):
    return pytest.param(mutation, key, id=case_id)


PROBLEM_CASES = [
    _case("q0-short", put(("q0",), [1.2, 0.3, 1.94]), "q0"),
    _case("q0-long", put(("q0",), [1.2, 0.3, 1.94, 2.84, 0.0]), "q0"),
    _case("limits-qdot-size", put(("limits",), {"qdot": [1, 2, 3]}), "limits.qdot"),
    _case("limits-qddot-size", put(("limits",), {"qddot": [1, 2, 3, 4, 5]}), "limits.qddot"),
    _case("limits-tau-zero", put(("limits",), {"tau": [1, 1, 0, 1]}), "limits.tau"),
    _case("limits-qdot-neg", put(("limits",), {"qdot": -1.0}), "limits.qdot"),
    _case("path-expr-count", put(("path",), {"type": "expression", "q": ["s", "s", "s"]}), "path.q"),
    _case("path-expr-name", put(("path",), {"type": "expression", "q": ["s", "s", "s", "foo(s)"]}), "path.q.3"),
    _case("path-expr-syntax", put(("path",), {"type": "expression", "q": ["s", "s", "s", "(s"]}), "path.q.3"),
    _case("path-waypoint-width", put(("path",), {"type": "waypoints", "q": [[0, 0, 0], [1, 1, 1]]}), "path.q"),
    _case("path-s-count", put(("path",), {"type": "waypoints", "q": [[0, 0, 0, 0], [1, 1, 1, 1]], "s": [0, 0.5, 1]}),
     "path.s"),
    _case("path-s-order", put(("path",), {"type": "waypoints", "q": [[0] * 4, [1] * 4, [2] * 4], "s": [0, 1, 0.5]}),
     "path.s"),
    _case("task-node", put(("path",), {"type": "task", "node": "arm9.tip", "r": ["s"] * 3, "q_seed": [0] * 4}),
     "path.node"),
    pytest.param(put(("path",), {"type": "waypoints", "q": [[0, 0, 0, 0], [1, 1, 1]]}), "path.q",
                 id="path-waypoints-ragged"),
]


@pytest.mark.parametrize("mutation, key", PROBLEM_CASES)
def test_problem_level_errors(mutation, key):
    data = plant1()
    mutation(data)
    spec = parse_spec(data, "bad.yaml")
    with pytest.raises(SpecError) as info:
        Problem.from_spec(spec)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{key}: "), msg


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------


def test_malformed_yaml(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("name: broken\nbodies: [\n  {type: chain\n")
    with pytest.raises(SpecError) as info:
        load_spec(f)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{f}: malformed YAML at line ")


def test_missing_file(tmp_path):
    with pytest.raises(SpecError, match="cannot read"):
        load_spec(tmp_path / "nope.yaml")


def test_empty_file(tmp_path):
    f = tmp_path / "empty.yaml"
    f.write_text("")
    with pytest.raises(SpecError, match="must be a YAML mapping"):
        load_spec(f)


def test_yaml_nan_is_rejected(tmp_path):
    """YAML's own .nan / .inf literals reach the finite-number check."""
    text = (PROBLEMS_DIR / "plant1.yaml").read_text().replace("gravity: [0, 0, -9.81]", "gravity: [0, 0, .nan]")
    f = tmp_path / "nan.yaml"
    f.write_text(text)
    with pytest.raises(SpecError, match=r"gravity\.2: Input should be a finite number"):
        load_spec(f)


def test_error_names_the_file(tmp_path):
    data = plant1()
    data["bodies"][0]["bars"][0]["mass"] = -1
    f = tmp_path / "neg.yaml"
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(SpecError, match=rf"^{f}: bodies\.0\..*mass: "):
        load_spec(f)


# ---------------------------------------------------------------------------------------------
# Valid specs: the problem library, defaults, immutability
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PROBLEMS)
def test_problem_library_parses_and_builds(name):
    spec = load_spec(PROBLEMS_DIR / f"{name}.yaml")
    assert spec.name == name
    model = build_model(spec)
    assert model.n >= 1 and model.m == len(spec.tendons)
    assert np.all(model.t_min < model.t_max)


def test_documented_defaults():
    data = plant1()
    for key in ("allocation", "margin", "path", "description", "sdot_start", "sdot_end", "anchors"):
        data.pop(key, None)
    spec = parse_spec(data)
    assert spec.allocation == "free" and spec.margin == 1.0
    assert spec.sdot_start == spec.sdot_end == 0.0
    assert spec.anchors == [] and spec.path is None and spec.description == ""
    bar = spec.bodies[0].bars[0]
    assert bar.inertia is None  # the model uses m a^2 / 12
    model = build_model(spec)
    np.testing.assert_array_equal(model.t_min, 0.0)  # Definition 1: 0 <= t <= f_y
    np.testing.assert_array_equal(model.t_max, 100.0)


def test_spec_is_frozen():
    spec = parse_spec(plant1())
    with pytest.raises(Exception):
        spec.margin = 0.5  # type: ignore[misc]
    with pytest.raises(Exception):
        spec.bodies[0].bars[0].mass = 2.0  # type: ignore[misc]


def test_parse_does_not_mutate_input():
    data = plant1()
    before = copy.deepcopy(data)
    parse_spec(data)
    assert data == before


def test_docs_example_is_valid():
    """The short example of docs/spec.md parses, builds and has a path."""
    text = (Path(__file__).resolve().parent.parent / "docs" / "spec.md").read_text()
    example = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    problem = Problem.from_spec(parse_spec(yaml.safe_load(example), "docs/spec.md"))
    assert (problem.model.n, problem.model.m) == (1, 2)
    assert problem.path is not None


def test_duplicate_bar_names():
    msg = _message(put(("bodies", 0, "bars", 1, "name"), "b1"))
    assert "'b1'" in msg


def test_anchor_named_like_a_node():
    data = plant1()
    data["anchors"] = [{"name": "arm1.base", "position": [5.0, 5.0, 0.0]}]
    with pytest.raises(SpecError, match="arm1.base"):
        build_model(parse_spec(data))
