"""Problem.replace: every spec key reaches the solve, or raises SpecError (issue 30).

Before, ``replace(limits={...})`` was dropped silently (the old limits were written back over it).
Oracle: the Problem that a spec *file* with the same change builds (Problem.from_file), compared
on everything a solver reads (the model's functions at a test configuration, the path, limits,
box, boundary speeds) and on the certified reachability optimum. The lists of changes and of bad
values are checked against Spec.model_fields, so a new spec key cannot be left out.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import tot
from tot.errors import SpecError
from tot.problem import Problem
from tot.spec import Spec

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
BASE = "two_link_pulley.yaml"
GRID = 200  # N = 40 is too coarse to certify with qdot limits: 5.5 % above the cap between rows
Q_TEST = np.array([0.7, 1.9])
S_TEST = np.linspace(0.0, 1.0, 7)

# one change per top-level spec key, each one a different problem
CHANGES = {
    "name": "renamed",
    "description": "another description",
    "gravity": [0.0, -9.81, 0.0],  # in the plane of the arm: g(q) != 0
    "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True,
                "bars": [{"name": "l1", "length": 3.5, "mass": 0.1}, {"name": "l2", "length": 3.5, "mass": 0.4}]}],
    "anchors": [{"name": "post", "position": [1.0, 0.0, 0.0]}],  # one more node
    "tendon_defaults": {"f_y": 120.0, "t_min": 2.0},
    "tendons": None,  # the base's tendons with t1's f_y set (filled in below)
    "q0": [0.9, 2.1],
    "path": {"type": "expression", "q": ["0.8 + 0.4*s", "2.0 + 0.3*s"]},
    "allocation": "minmax",
    "margin": 0.5,
    "limits": {"qdot": 0.3, "tau": 30.0},
    "sdot_start": 0.2,
    "sdot_end": 0.1,
    "payload": {"node": "arm.l2.tip", "mass": 0.5},  # M changes
}

BAD = {
    "name": 5, "description": 5, "gravity": [0.0, 0.0], "bodies": [], "anchors": [{"name": "post"}],
    "tendon_defaults": {"f_y": -1.0}, "tendons": [{"name": "t1"}], "q0": [1.0], "path": {"type": "spiral"},
    "allocation": "fastest", "margin": 2.0, "limits": {"qdot": -1.0}, "sdot_start": -1.0, "sdot_end": "fast",
    "payload": {"node": "nowhere", "mass": 1.0},
}


@pytest.fixture(scope="module")
def base():
    return Problem.from_file(PROBLEMS / BASE)


def _change(base: Problem, key: str):
    if key == "tendons":
        tendons = base.spec.model_dump(mode="json")["tendons"]
        tendons[0]["f_y"] = 80.0
        return tendons
    return CHANGES[key]


def fingerprint(p: Problem) -> dict:
    """What a solver reads from a Problem, as plain values, and the certified optimum."""
    m = p.model
    fp = {"spec": p.spec.model_dump(mode="json"), "model.spec": m.spec.model_dump(mode="json"),
          "n": m.n, "m": m.m, "tendons": m.tendon_names, "t_min": m.t_min, "t_max": m.t_max,
          "coords": m.coords, "nodes": m.node_names, "allocation": p.allocation, "margin": p.margin,
          "q0": p.q0, "sdot": (p.sdot_start, p.sdot_end), "box": p.tension_box()}
    for f in ("qdot_max", "qddot_max", "tau_max", "tension_rate", "tau_rate"):
        fp[f] = getattr(p, f)
    qdot = np.array([0.3, -0.2])
    for f, args in (("M", (Q_TEST,)), ("V", (Q_TEST, qdot)), ("g", (Q_TEST,)), ("G", (Q_TEST,)), ("L", (Q_TEST,))):
        fp[f] = m.eval(f, *args)
    for d in range(3):
        fp[f"path{d}"] = p.path(S_TEST, d)
    r = tot.solve(p, solver="reachability", grid=GRID)
    assert r.ok, (p, r)
    fp["duration"] = r.duration
    return fp


def _equal(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return a is None and b is None or (a is not None and b is not None and np.array_equal(a, b))
    if isinstance(a, tuple) and a and isinstance(a[0], np.ndarray):
        return all(np.array_equal(x, y) for x, y in zip(a, b))
    return a == b


def _differences(a: dict, b: dict) -> list[str]:
    return [k for k in a if not _equal(a[k], b[k])]


def test_every_spec_key_has_a_change_and_a_bad_value():
    assert set(CHANGES) == set(Spec.model_fields) == set(BAD)


@pytest.fixture(scope="module")
def base_fp(base):
    return fingerprint(base)


@pytest.mark.parametrize("key", sorted(CHANGES))
def test_replace_builds_the_problem_of_the_changed_spec_file(base, base_fp, key, tmp_path):
    value = _change(base, key)
    got = base.replace(**{key: value})
    data = base.spec.model_dump(mode="json")
    data[key] = value
    f = tmp_path / "changed.yaml"
    f.write_text(yaml.safe_dump(data))
    want = Problem.from_file(f)
    fp_got, fp_want = fingerprint(got), fingerprint(want)
    assert _differences(fp_got, fp_want) == [], key
    changed = set(_differences(fp_got, base_fp)) - {"spec", "model.spec"}
    if key not in ("name", "description"):  # metadata: only the spec differs
        assert changed, f"{key}: replace had no effect on the problem"
    assert got.model.spec == got.spec  # the model carries the spec it is built from (tot.animation reads it)


@pytest.mark.parametrize("key", sorted(BAD))
def test_replace_with_a_bad_value_raises(base, key):
    with pytest.raises(SpecError):
        base.replace(**{key: BAD[key]})


def test_speed_limit_given_as_limits_reaches_the_solve(base):
    """The reported case: limits={...} was dropped, the speed-limited optimum equals the
    unlimited one. Now it equals replace(qdot_max=...) and is slower."""
    free = tot.solve(base, solver="reachability", grid=GRID)
    lim = tot.solve(base.replace(limits={"qdot": 0.3}), solver="reachability", grid=GRID)
    field = tot.solve(base.replace(qdot_max=0.3), solver="reachability", grid=GRID)
    assert free.ok and lim.ok and field.ok
    assert lim.duration == field.duration
    assert lim.duration > 1.2 * free.duration  # measured 0.8784 vs 0.5642 s at N = 200


def test_limits_replace_whole_and_problem_fields_apply_after(base):
    p = base.replace(limits={"qdot": 0.3, "tau": 30.0})
    q = p.replace(limits={"qddot": 2.0})  # a whole limits entry, as in a spec file
    assert q.qdot_max is None and q.tau_max is None and np.array_equal(q.qddot_max, [2.0, 2.0])
    r = p.replace(limits={"qddot": 2.0}, qdot_max=np.array([0.5, 0.6]))
    assert np.array_equal(r.qdot_max, [0.5, 0.6]) and np.array_equal(r.qddot_max, [2.0, 2.0])
    t = base.replace(tension_rate=50.0, tau_rate=[10.0, 20.0])
    assert np.array_equal(t.tension_rate, [50.0] * 4) and np.array_equal(t.tau_rate, [10.0, 20.0])
    assert base.replace(limits=p.spec.limits).qdot_max.tolist() == [0.3, 0.3]  # a LimitsSpec object
    with pytest.raises(SpecError, match="unknown key 'limit'"):
        base.replace(limit={"qdot": 1.0})
