"""tot replay --engine mujoco (issue 25): the planned tensions played in MuJoCo from the planned start.

Open loop the drift is integration error: at most 1e-4 rad at 0.5 ms and at least 2.5x smaller
at 0.25 ms. Measured (reachability, grid 1000): two_link_pulley 1.32e-6 -> 2.11e-7 rad (6.3x),
fig2_system2 1.44e-5 -> 1.38e-6 (10.4x). The step averages are exact across a switch. An
open-loop-unstable plan (three_link_lift: antagonistic tendons near saturation, the error grows
40x per 0.1 s; tot simulate's open loop diverges alike) diverges open loop and is tracked by the
Sec. 6 law closed around MuJoCo (measured 9.0e-7 rad at grid 300); on stable plans the closed loop
tracks at least as well as open loop.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tot.mujoco import MISSING, available

pytestmark = pytest.mark.skipif(not available(), reason=MISSING)

ROOT = Path(__file__).resolve().parent.parent


def _plan(name: str, grid: int = 1000):
    from tot.problem import Problem
    from tot.solvers.base import get_solver
    from tot.spec import load_spec

    problem = Problem.from_spec(load_spec(ROOT / "problems" / f"{name}.yaml"))
    result = get_solver("reachability").solve(problem, grid=grid)
    assert result.ok
    return problem, result


@pytest.mark.parametrize("name", ["two_link_pulley", "fig2_system2"])
def test_open_loop_drift_is_integration_error(name):
    from tot.mujoco.replay import replay

    problem, result = _plan(name)
    coarse = replay(result, problem, 5e-4)
    fine = replay(result, problem, 2.5e-4)
    assert coarse["max_joint_error"] <= 1e-4  # measured 1.3e-6 / 1.4e-5
    assert coarse["max_joint_error"] >= 2.5 * fine["max_joint_error"]  # measured 6.3x / 10.4x
    assert coarse["timestep"] <= 5e-4 and abs(coarse["steps"] * coarse["timestep"] - result.duration) < 1e-12
    if name == "two_link_pulley":  # a task path: the tip's drift too
        assert coarse["node"] == "arm.l2.tip" and 0 < coarse["max_node_error"] <= 1e-4
    else:
        assert coarse["max_node_error"] is None


def test_long_plan_meets_the_bound_with_exact_stage_inputs():
    """robot6_vel_acc (T = 7.6 s): held step averages on every step drift 2.6e-4 rad at 0.5 ms
    (scipy's DOP853 on the same held forces: the same 2.6e-4, so the hold, not RK4); with the
    exact input at RK4's stages on the steps without a node it is 3.1e-5 (margin 3x)."""
    from tot.mujoco.replay import replay

    problem, result = _plan("robot6_vel_acc")
    r = replay(result, problem, 5e-4)
    assert r["max_joint_error"] <= 1e-4 and 0 < r["averaged_steps"] < r["steps"] / 10


def test_step_average_is_exact_across_the_switch():
    """fig2_system1 is bang-bang, t = (f_y, 0) then (0, f_y), the switch at T/2 (symmetry); the
    step holding T/2 averages to f_y times the fractions of the step on either side."""
    from tot.mujoco.replay import step_averages
    from tot.trajectory import Trajectory

    problem, result = _plan("fig2_system1", 200)
    traj = Trajectory(result, problem)
    T = traj.duration
    edges = np.linspace(0.0, T, 102)  # 101 steps: T/2 in the middle of step 50
    u = step_averages(traj, edges)
    k = 50
    frac = (T / 2 - edges[k]) / (edges[k + 1] - edges[k])
    assert 0.4 < frac < 0.6
    assert np.allclose(u[k], [100 * frac, 100 * (1 - frac)], rtol=0, atol=1e-9)
    assert np.allclose(u[:k], [100, 0], atol=1e-9) and np.allclose(u[k + 1:], [0, 100], atol=1e-9)


def test_robust_tracks_an_open_loop_unstable_plan():
    from tot.mujoco.replay import replay

    problem, result = _plan("three_link_lift", 300)
    assert replay(result, problem, 5e-4)["max_joint_error"] > 0.1  # open loop: diverges (measured 31 rad)
    closed = replay(result, problem, 5e-4, "robust")
    assert closed["max_joint_error"] < 1e-4 and closed["controller"] == "robust"  # measured 9.0e-7


@pytest.mark.parametrize("name", ["two_link_pulley", "three_link_redundant"])
def test_robust_is_at_least_as_good_as_open_loop_on_a_stable_plan(name):
    """The closed loop's feedforward is the open loop's exact step average and its reference the
    plan's own state at the step start, so on a stable plan it tracks at least as well (measured
    5.3e-7 against 1.32e-6 rad, 2.0e-7 against 5.7e-7)."""
    from tot.mujoco.replay import replay

    problem, result = _plan(name)
    open_loop = replay(result, problem, 5e-4)["max_joint_error"]
    assert replay(result, problem, 5e-4, "robust")["max_joint_error"] <= open_loop


def test_replay_cli_on_a_saved_result(tmp_path):
    from tot.cli import main

    out = tmp_path / "run"
    spec = ROOT / "problems" / "fig2_system2.yaml"
    assert main(["solve", str(spec), "--solver", "reachability", "--grid", "400", "--out", str(out),
                 "--no-plots", "-q"]) == 0
    js = tmp_path / "replay.json"
    assert main(["replay", str(out), "--engine", "mujoco", "--timestep", "0.001", "--json", str(js), "-q"]) == 0
    r = json.loads(js.read_text())
    for key in ("max_joint_error", "final_joint_error", "max_node_error", "timestep", "mujoco_version"):
        assert key in r
    assert r["solver"] == "reachability" and r["grid"] == 400 and r["max_joint_error"] < 1e-3
    assert main(["replay", str(spec), "--timestep", "-1", "-q"]) == 2


def test_docs_worked_example(tmp_path):
    """docs/mujoco.md: its finger.xml imported, the path appended, solved and replayed, with the
    figures the page quotes (T = 0.2379386 s; drift 3.98e-6 rad at 0.5 ms, 1.35e-6 at 0.25 ms)."""
    import re

    from tot.cli import main

    text = (ROOT / "docs" / "mujoco.md").read_text()
    xml = re.search(r"```xml\n(.*?)```", text, re.S).group(1)
    path = re.search(r"```yaml\n(path:.*?)```", text, re.S).group(1)
    (tmp_path / "finger.xml").write_text(xml)
    spec = tmp_path / "finger.yaml"
    assert main(["import", "mjcf", str(tmp_path / "finger.xml"), "--out", str(spec), "-q"]) == 0
    spec.write_text(spec.read_text() + path)
    out = tmp_path / "tot_out"
    assert main(["solve", str(spec), "--solver", "reachability", "--out", str(out), "--no-plots",
                 "--json", str(tmp_path / "s.json"), "-q"]) == 0
    assert abs(json.loads((tmp_path / "s.json").read_text())["results"][0]["duration"] - 0.2379386) < 1e-6
    for dt, quoted in ((5e-4, 3.98e-6), (2.5e-4, 1.35e-6)):
        js = tmp_path / f"r{dt}.json"
        assert main(["replay", str(out), "--timestep", str(dt), "--json", str(js), "-q"]) == 0
        assert abs(json.loads(js.read_text())["max_joint_error"] / quoted - 1) < 0.05
