"""Wrapping cylinders (tot.spec.wrap, tot.model.wrap; issue 25): an MJCF arm whose spatial
tendons wrap cylinders (site - cylinder [sidesite] - site), imported, has MuJoCo's ten_length
as its tendon lengths L and -ten_J^T as its G at random states, wrapped or not (MuJoCo's
ten_wrapnum says which; both occur for every wrap), to 1e-9 relative (measured over 2000
states: L 6.6e-16, G 8.7e-15, mujoco 4.2.0); and export -> import keeps the wraps (the same L and G to 1e-12).
"""
from __future__ import annotations

import numpy as np
import pytest

from tot.mujoco import MISSING, available

pytestmark = pytest.mark.skipif(not available(), reason=MISSING)

ARM = """
<mujoco model="wrap arm">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 -9.81 0"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <site name="w1" pos="-0.05 0.06 0.01"/>
    <site name="w2" pos="-0.04 -0.07 -0.02"/>
    <geom name="post" type="cylinder" pos="0.0 0.0 0.0" size="0.02 0.05" quat="0.98 0.1 0.15 0"/>
    <body name="upper">
      <joint name="shoulder" axis="0 0 1"/>
      <joint name="twist" axis="1 0 0" pos="0.01 0 0"/>
      <geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.01" mass="0.7"/>
      <site name="u1" pos="0.08 0.015 0.01"/>
      <site name="u2" pos="0.08 -0.015 -0.01"/>
      <site name="side_up" pos="0.2 0.06 0"/>
      <body name="fore" pos="0.2 0 0">
        <joint name="elbow" axis="0 0.2 1"/>
        <geom name="elbow_drum" type="cylinder" size="0.025 0.02" quat="0.99 0 0.12 0"/>
        <geom type="capsule" fromto="0 0 0 0.15 0 0" size="0.008" mass="0.4"/>
        <site name="f1" pos="0.07 0.012 0.005"/>
        <site name="f2" pos="0.07 -0.012 -0.004"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="over"><site site="w1"/><geom geom="post"/><site site="u1"/>
      <geom geom="elbow_drum" sidesite="side_up"/><site site="f1"/></spatial>
    <spatial name="under"><site site="w2"/><geom geom="post"/><site site="u2"/><site site="f2"/></spatial>
    <spatial name="flex"><site site="u2"/><geom geom="elbow_drum"/><site site="f2"/></spatial>
  </tendon>
  <actuator>
    <motor name="over" tendon="over" gear="-1" ctrlrange="0 40"/>
    <motor name="under" tendon="under" gear="-1" ctrlrange="0 40"/>
    <motor name="flex" tendon="flex" gear="-1" ctrlrange="0 40"/>
  </actuator>
</mujoco>
"""
RTOL = 1e-9


def _import(text, tmp_path):
    from tot.model import build_model
    from tot.mujoco.importer import from_mjcf
    from tot.spec import parse_spec

    f = tmp_path / "arm.xml"
    f.write_text(text)
    spec = parse_spec(from_mjcf(f)[0])
    return spec, build_model(spec), f


def _mujoco(mj, q):
    """MuJoCo's (ten_length, ten_J dense, ten_wrapnum) at qpos q."""
    import mujoco

    from tot.mujoco import dynamics

    d = mujoco.MjData(mj)
    d.qpos[:] = q
    mujoco.mj_forward(mj, d)
    return d.ten_length.copy(), dynamics(mj, q, np.zeros(mj.nv))[2], d.ten_wrapnum.copy()


def test_wrapped_tendons_equal_mujoco(tmp_path):
    import mujoco

    if int(mujoco.__version__.split(".")[0]) < 4:
        pytest.skip("tot follows MuJoCo 4's sidesite rule (3.x chose the side differently)")

    spec, model, f = _import(ARM, tmp_path)
    mj = mujoco.MjModel.from_xml_path(str(f))
    over = spec.tendons[0]
    assert over.nodes == ("w1", "mj.upper.u1", "mj.fore.f1")
    assert [(w.after, w.center, w.radius, w.side) for w in over.wraps] == [
        (0, "post", 0.02, None), (1, "mj.fore.elbow_drum", 0.025, "mj.upper.side_up")]
    rng = np.random.default_rng(5)
    wrapped = np.zeros((200, mj.ntendon), dtype=int)
    worst = 0.0
    for k in range(200):
        q = rng.uniform(-2.5, 2.5, model.n)
        L_mj, J_mj, wrapped[k] = _mujoco(mj, q)
        L, G = model.eval("L", q), model.eval("G", q)
        assert np.abs(L - L_mj).max() / np.abs(L_mj).max() < RTOL
        err = np.abs(G + J_mj.T).max() / np.abs(J_mj).max()
        assert err < RTOL, (q, err)
        worst = max(worst, err)
    # every tendon both wrapped and straight somewhere among the states (3 points per wrap)
    straight = {0: 3, 1: 3, 2: 2}
    for j, n in straight.items():
        assert (wrapped[:, j] == n).any() and (wrapped[:, j] > n).any(), (j, np.unique(wrapped[:, j]))


def test_wrap_round_trip(tmp_path):
    from tot.model import build_model
    from tot.mujoco.export import to_mjcf

    spec, model, _ = _import(ARM, tmp_path)
    spec2, model2, _ = _import(to_mjcf(spec), tmp_path)
    assert [len(t.wraps or []) for t in spec2.tendons] == [2, 1, 1]
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(-2.5, 2.5, model.n)
        assert np.abs(model2.eval("L", q) - model.eval("L", q)).max() < 1e-12
        assert np.abs(model2.eval("G", q) - model.eval("G", q)).max() < 1e-12


def test_wrap_spec_errors():
    from tot.errors import SpecError
    from tot.model import build_model
    from tot.spec import parse_spec

    base = {"name": "w", "gravity": [0, 0, 0], "tendon_defaults": {"f_y": 10},
            "anchors": [{"name": "a", "position": [0, 0, 0]}, {"name": "c", "position": [1, 0, 0]},
                        {"name": "e", "position": [1, 0, 1]}],
            "bodies": [{"type": "chain", "name": "arm", "base": [0, 0, 0], "planar": True,
                        "bars": [{"name": "b1", "length": 1, "mass": 1}]}]}

    def spec(wraps, nodes=("a", "arm.b1.tip")):
        return {**base, "tendons": [{"name": "t", "nodes": list(nodes), "wraps": wraps}]}

    w = {"after": 0, "center": "c", "axis": "e", "radius": 0.1}
    with pytest.raises(SpecError, match="after"):
        parse_spec(spec([{**w, "after": 1}]))
    with pytest.raises(SpecError, match="already has a wrap"):
        parse_spec(spec([w, {**w, "after": "a"}]))
    with pytest.raises(SpecError, match="radius"):
        parse_spec(spec([{**w, "radius": -1}]))
    with pytest.raises(SpecError, match="unknown node 'nowhere'"):
        build_model(parse_spec(spec([{**w, "side": "nowhere"}])))
    build_model(parse_spec(spec([w])))
