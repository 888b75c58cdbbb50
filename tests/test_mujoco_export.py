"""tot export mjcf (issue 25): every shipped problem as a MuJoCo model with tot's dynamics.

At random states, with qpos = A q (tot.mujoco.export.coordinate_map: relative hinge angles),
MuJoCo's mj_fullM, qfrc_bias and tendon Jacobian equal tot's M, V qdot + g and G:
M = A^T M_mj A, V qdot + g = A^T qfrc_bias, G = -A^T ten_J^T, and the motors (gear -1,
ctrl = t) give qfrc_actuator = G t. Also on shapes no shipped problem has (EXTRA: pulleys on a
spatial bar's theta and phi, bar and free-bar points, a URDF tree body). Measured: <= 1.2e-13
relative (plant2 and spatial_pulleys, whose bars' axial inertia is AXIAL = 1e-12 J), <= 1.3e-15
elsewhere; the tolerance 1e-9 is the issue's.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tot.mujoco import MISSING, available

pytestmark = pytest.mark.skipif(not available(), reason=MISSING)

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))
RTOL = 1e-9


def _rel(a, b, scale=None) -> float:
    scale = np.abs(b).max() if scale is None else scale
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / scale) if np.size(b) else 0.0


# shapes no shipped problem has: pulleys on a spatial bar's theta and phi, points on bars and a
# planar free bar, tendons between bodies, a URDF (tree) body with a pulley on a tree joint
EXTRA = {
    "spatial_pulleys": {
        "name": "sp", "gravity": [0.2, -1.0, -9.81],
        "bodies": [{"type": "chain", "name": "c", "base": [0.1, 0, 0.2], "planar": False,
                    "bars": [{"name": "a", "length": 0.7, "mass": 1.2, "com": 0.3, "inertia": 0.05,
                              "points": {"p": [0.4, 0.05, -0.03]}}]},
                   {"type": "free_bar", "name": "f", "length": 0.5, "mass": 0.4, "planar": True,
                    "points": {"e": [0.1, 0.02, 0]}}],
        "anchors": [{"name": "w", "position": [0.3, 0.4, 0.1]}],
        "tendon_defaults": {"f_y": 50},
        "tendons": [{"name": "th", "pulleys": [{"joint": "c.a", "radius": 0.04}, {"joint": "c.a", "radius": -0.02, "angle": "phi"}]},
                    {"name": "ph", "pulleys": [{"joint": "c.a", "radius": 0.03, "angle": "phi"}], "rest_length": 0.3},
                    {"name": "v", "nodes": ["w", "c.a.p", "f.e", "f.tip"]}]},
    "urdf": {
        "name": "u", "gravity": [0, 0, -9.81],
        "bodies": [{"type": "urdf", "name": "arm", "file": str(ROOT / "tests" / "data" / "spatial_arm.urdf")}],
        "tendon_defaults": {"f_y": 50}, "tendons": []},
}


def _spec(case):
    from tot.spec import load_spec, parse_spec

    if isinstance(case, Path):
        return load_spec(case)
    d = EXTRA[case]
    if case == "urdf":
        pytest.importorskip("yourdfpy")
        probe = parse_spec({k: v for k, v in d.items() if k != "tendons"})
        joints = probe.bodies[0].tree().joint_names()
        d = {**d, "tendons": [{"name": "p", "pulleys": [{"joint": joints[0], "radius": 0.05},
                                                        {"joint": joints[-1], "radius": -0.02}]}]}
    return parse_spec(d)


@pytest.mark.parametrize("case", PROBLEMS + list(EXTRA), ids=lambda p: p.stem if isinstance(p, Path) else p)
def test_exported_dynamics_equal_tot(case):
    import mujoco

    from tot.model import build_model
    from tot.mujoco import dynamics
    from tot.mujoco.export import coordinate_map, to_mjcf

    spec = _spec(case)
    model = build_model(spec)
    mj = mujoco.MjModel.from_xml_string(to_mjcf(spec))
    A = coordinate_map(spec)
    assert (mj.nq, mj.nv, mj.ntendon, mj.nu) == (model.n, model.n, model.m, model.m)
    assert [mj.actuator(j).name for j in range(mj.nu)] == list(model.tendon_names)
    rng = np.random.default_rng(7)
    for _ in range(4):
        q, qd = rng.uniform(-2, 2, model.n), rng.uniform(-2, 2, model.n)
        M_mj, bias, ten_J = dynamics(mj, A @ q, A @ qd)
        M = model.eval("M", q)
        g = model.eval("g", q)
        b = model.eval("V", q, qd) @ qd + g
        assert _rel(A.T @ M_mj @ A, M) < RTOL
        # V qdot + g may vanish (one bar, no gravity): relative to |M| |qdot|^2 + |g|
        assert _rel(A.T @ bias, b, np.abs(M).max() * (1 + np.abs(qd).max() ** 2) + np.abs(g).max()) < RTOL
        if model.m:
            G = model.eval("G", q)
            assert _rel(-A.T @ ten_J.T, G) < RTOL
            t = rng.uniform(model.t_min, model.t_max)
            d = mujoco.MjData(mj)
            d.qpos[:], d.qvel[:], d.ctrl[:] = A @ q, A @ qd, t
            mujoco.mj_forward(mj, d)
            assert _rel(A.T @ d.qfrc_actuator, G @ t) < RTOL
            L = model.eval("L", q)  # lengths: spatial tendons equal; fixed ones up to the rest length
            rest = np.array([0.0 if x.nodes is not None else (x.rest_length or 1.0) for x in spec.tendons])
            assert _rel(d.ten_length + rest, L, 1.0) < RTOL


def test_export_cli_writes_a_model_mujoco_loads(tmp_path):
    import mujoco

    from tot.cli import main

    out = tmp_path / "lift.xml"
    assert main(["export", "mjcf", str(ROOT / "problems" / "three_link_lift.yaml"), "--out", str(out), "-q"]) == 0
    mj = mujoco.MjModel.from_xml_path(str(out))
    assert mj.nq == 3 and mj.ntendon == 6 and list(mj.opt.gravity) == [0, -9.81, 0]
    assert [mj.site(k).name for k in range(2)] == ["up", "down"]  # anchors are world sites
    assert all(mj.site_bodyid[k] == 0 for k in range(2))


def test_export_refuses_what_mujoco_cannot_express(tmp_path, capsys):
    """A spatial chain of two bars (absolute angles): one line naming the body, exit 2, no file."""
    import yaml

    from tot.cli import main

    d = {"name": "two3d", "gravity": [0, 0, 0],
         "bodies": [{"type": "chain", "name": "c", "base": [0, 0, 0], "planar": False,
                     "bars": [{"name": "a", "length": 1, "mass": 1}, {"name": "b", "length": 1, "mass": 1}]}]}
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump(d))
    out = tmp_path / "m.xml"
    assert main(["export", "mjcf", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bodies.0" in err[0] and "'c'" in err[0] and not out.exists()
