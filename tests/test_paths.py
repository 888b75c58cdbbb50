"""Paths: kinematic inversion of task-space paths (Sec. 5) checked by forward kinematics and
finite differences; clear errors outside the workspace and at singularities."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from tot.errors import TotError
from tot.problem import Problem
from tot.spec import SpecError, parse_spec

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture(scope="module")
def two_link():
    return Problem.from_file(PROBLEMS / "two_link_pulley.yaml")


def test_task_path_follows_r(two_link, rng):
    s = rng.uniform(0, 1, 20)
    q = two_link.path(s)
    k = two_link.model.node_names.index("arm.l2.tip")
    for sv, qv in zip(s, q):
        tip = np.asarray(two_link.model.nodes(qv))[:2, k]
        assert np.allclose(tip, [4 * (sv - 0.5) ** 3, sv + 5], atol=1e-10)


def test_task_path_derivatives_by_finite_differences(two_link, rng):
    s = rng.uniform(0.05, 0.95, 10)
    h = 1e-5
    for order in (1, 2):
        fd = (two_link.path(s + h, order - 1) - two_link.path(s - h, order - 1)) / (2 * h)
        assert np.allclose(two_link.path(s, order), fd, atol=1e-6)


def test_expression_and_spline_paths(rng):
    base = yaml.safe_load((PROBLEMS / "fig2_system1.yaml").read_text())
    p = Problem.from_spec(parse_spec(base))
    s = rng.uniform(0, 1, 5)
    assert np.allclose(p.path(s, 0)[:, 0], np.pi / 6 + np.pi / 2 * s)
    assert np.allclose(p.path(s, 1), np.pi / 2) and np.allclose(p.path(s, 2), 0)
    base["path"] = {"type": "waypoints", "q": [[0.0], [0.4], [1.0]]}
    p = Problem.from_spec(parse_spec(base))
    assert np.allclose(p.path([0.0, 0.5, 1.0])[:, 0], [0.0, 0.4, 1.0])


def _two_link_with(r):
    data = yaml.safe_load((PROBLEMS / "two_link_pulley.yaml").read_text())
    data["path"]["r"] = r
    return parse_spec(data)


def test_task_path_outside_workspace():
    with pytest.raises(TotError, match="workspace"):
        Problem.from_spec(_two_link_with(["0", "5 + 3*s"]))  # reach is 7 m


def test_task_path_through_singularity():
    with pytest.raises(TotError, match="singular|workspace"):
        Problem.from_spec(_two_link_with(["0", "6 + sin(pi*s)"]))  # full extension (7 m) at s = 0.5


def test_bad_expression():
    with pytest.raises(SpecError, match="unknown name"):
        Problem.from_spec(_two_link_with(["__import__('os')", "s"]))
