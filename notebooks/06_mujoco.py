# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 6. A MuJoCo model in tot, and the plan back in MuJoCo
#
# requires: mujoco
#
# A tendon-driven finger written for MuJoCo (MJCF) becomes a tot plant (`tot import mjcf`,
# here `tot.mujoco.importer.from_mjcf`); tot plans a minimum-time motion for it, and MuJoCo
# plays the planned tensions (`tot replay`, here `tot.mujoco.replay.replay`). docs/mujoco.md
# has the conventions: MuJoCo's qpos are the coordinates, ctrl = t with gear -1.

# %%
import tempfile
from pathlib import Path

import tot
from tot.mujoco.importer import from_mjcf
from tot.mujoco.replay import replay

FINGER = """
<mujoco model="finger">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 -9.81 0"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <site name="up" pos="0 0.03 0"/>
    <site name="down" pos="0 -0.03 0"/>
    <body name="proximal">
      <joint name="mcp" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="0.5"/>
      <site name="p_up" pos="0.04 0.012 0"/>
      <site name="p_down" pos="0.04 -0.012 0"/>
      <body name="distal" pos="0.1 0 0">
        <joint name="pip" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.08 0 0" size="0.008" mass="0.3"/>
        <site name="tip" pos="0.08 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="extensor"><site site="up"/><site site="p_up"/></spatial>
    <spatial name="flexor"><site site="down"/><site site="p_down"/></spatial>
    <fixed name="pip_up"><joint joint="mcp" coef="-0.008"/><joint joint="pip" coef="-0.008"/></fixed>
    <fixed name="pip_down"><joint joint="mcp" coef="0.008"/><joint joint="pip" coef="0.008"/></fixed>
  </tendon>
  <actuator>
    <motor name="extensor" tendon="extensor" gear="-1" ctrlrange="0 30"/>
    <motor name="flexor" tendon="flexor" gear="-1" ctrlrange="0 30"/>
    <motor name="pip_up" tendon="pip_up" gear="-1" ctrlrange="0 30"/>
    <motor name="pip_down" tendon="pip_down" gear="-1" ctrlrange="0 30"/>
  </actuator>
</mujoco>
"""
model_file = Path(tempfile.mkdtemp()) / "finger.xml"
model_file.write_text(FINGER)
spec, notes = from_mjcf(model_file)
[(t["name"], t.get("nodes") or t["pulleys"], t["f_y"]) for t in spec["tendons"]]

# %% [markdown]
# The imported spec holds the plant only. Add a joint-space path and solve it.

# %%
spec.update(path={"type": "waypoints", "q": [[0.0, 0.0], [0.6, 0.9]]}, margin=0.9,
            allocation="least_squares")
problem = tot.Problem.from_dict(spec)
result = tot.solve(problem, "reachability", grid=1000)
print(result.status.value, result.certificate.ok, f"T = {result.duration:.6f} s")

# %% [markdown]
# Replay in MuJoCo from the planned start: the planned tensions (exact at RK4's stages, the
# exact step average where a step holds a switch), so the drift from the plan is integration
# error and shrinks when the step halves
# (4.0e-6 rad at 0.5 ms, 1.35e-6 at 0.25 ms).

# %%
for dt in (5e-4, 2.5e-4):
    r = replay(result, problem, dt)
    print(f"dt {r['timestep']:.3g} s: max joint error {r['max_joint_error']:.3g} rad (MuJoCo {r['mujoco_version']})")
