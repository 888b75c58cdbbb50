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
# # 5. Design your own tendon arm
#
# A first design rarely works. This notebook walks a one-joint arm from two failing designs to a
# working one, the way you would with your own robot: write the spec, ask tot, read what it
# says, change the design. Every spec key used here is in `docs/spec.md`.
#
# The arm: one link of length $a = 0.8$ m and mass 1 kg, turning about a pulley at its joint
# from 30 to 120 degrees, from rest to rest. Two tendons wind on the pulley; a tendon of a
# pulley of radius $r$ gives the joint the torque $r\,t$, so the tendon matrix (paper eq. 1,
# $\tau = G t$) is the row of the two signed radii.

# %%
# %matplotlib inline
import tempfile
from pathlib import Path

import numpy as np

import tot
from tot import allocation as alloc
from tot.plots import solve as plotting
from tot.plots.animation import draw

work = Path(tempfile.mkdtemp())


def arm(r1: float, r2: float, f_y: float, g: float) -> tot.Problem:
    """The spec of the arm as you would write it in my_arm.yaml, loaded by tot."""
    text = f"""
name: my_arm
gravity: [0, {-g}, 0]
bodies:
  - type: chain
    name: arm
    base: [0, 0, 0]
    planar: true
    bars:
      - {{name: link, length: 0.8, mass: 1.0, com: 0.4}}
tendon_defaults: {{f_y: {f_y}, t_min: 0}}
tendons:
  - {{name: t1, pulleys: [{{joint: arm.link, radius: {r1}}}], rest_length: 1.0}}
  - {{name: t2, pulleys: [{{joint: arm.link, radius: {r2}}}], rest_length: 1.0}}
path:
  type: expression
  q: ["pi/6 + (pi/2) * s"]
"""
    spec = work / "my_arm.yaml"
    spec.write_text(text)
    return tot.Problem.from_file(spec)


# %% [markdown]
# ## Design 1: both tendons wound the same way
#
# The natural mistake: two tendons for strength, both wound clockwise ($r_1 = r_2 = 0.05$ m).
# No gravity yet, so the only job is to accelerate the link and stop it again.

# %%
p1 = arm(0.05, 0.05, f_y=100, g=0.0)
print("G at s = 0:", p1.coeffs([0.0]).G[0])
r1 = tot.solve(p1, solver="integrator", grid=200)
print(r1)
print("why:", r1.message)

# %% [markdown]
# tot says the arm cannot come to rest at the end: with both tendons wound the same way every
# tension turns the joint the same way ($G t = 0.05\,(t_1 + t_2) \ge 0$), so nothing can brake
# the link. An antagonistic pair needs opposite signs: then $G^\perp \propto [1, 1]$ is a
# *positive* null-space direction, the pair can be prestressed, and both torque signs are
# reachable (paper Sec. 2). The sign structure is visible before any solve:

# %%
for r_2 in (0.05, -0.05):
    G = np.array([[0.05, r_2]])
    G_perp = alloc.decompose(G)[1].ravel()
    brake = alloc.allocate(G, [-1.0], [0, 0], [100, 100])  # a braking torque of -1 N m
    verdict = f"tensions {np.round(brake.t, 1)} N" if brake.feasible else brake.message
    print(f"r2 = {r_2:+.2f}: G_perp = {np.round(G_perp, 3)}; a braking torque of -1 N m: {verdict}")

# %% [markdown]
# ## Design 2: antagonistic, but the tendons are too weak for gravity
#
# Now wound in opposite senses, with gravity on and light tendons ($f_y = 40$ N). Holding the
# link still at 30 degrees already needs $m g\,(a/2) \cos 30° = 3.4$ N m, i.e. 68 N on a
# 5 cm pulley.

# %%
p2 = arm(0.05, -0.05, f_y=40, g=9.81)
r2 = tot.solve(p2, solver="integrator", grid=200)
print(r2)
print("why:", r2.message)

# %% [markdown]
# The message names where (s = 0, the start) and what: the static saturation needed to hold the
# link there is above 100 % (the tension box is too small: one tendon would have to push). Two ways out: stronger tendons, or a
# larger pulley (more leverage, paper Sec. 4). Let's check what the larger pulley alone buys,
# with the percent saturation (eq. 3) of the rest torque at the start:

# %%
tau0 = p2.coeffs([0.0]).g_s[0]  # gravity torque at s = 0 (at rest, tau = g_s)
print(f"torque to hold the link at the start: {float(tau0[0]):.2f} N m")
for r in (0.05, 0.10, 0.15):
    a = alloc.allocate([[r, -r]], tau0, [0, 0], [40, 40])
    print(f"pulley r = {r:.2f} m: rest tensions {np.round(a.t, 1)} N, S = {100 * a.S:.0f} %")

# %% [markdown]
# ## Design 3: a 15 cm pulley
#
# Below 100 % at rest means the arm can hold itself (10 cm would do, at 85 %); 15 cm leaves
# more of the tension box for moving. Solve it, read the certificate, look at it.

# %%
p3 = arm(0.15, -0.15, f_y=40, g=9.81)
r3 = tot.solve(p3, solver="integrator", grid=200)
print(r3)
print(r3.certificate)

# %%
plotting.phase_plane([r3], title="my_arm: phase plane")

# %%
plotting.tensions(r3, p3.model.tendon_names, p3.tension_box(), problem=p3, title="my_arm: tendon forces")

# %%
k = int(np.argmin(np.abs(r3.s - 0.5)))
draw(p3, q=p3.coeffs([r3.s[k]]).q[0], tensions=r3.tensions[k], title=f"my_arm at s = {r3.s[k]:.2f}")

# %% [markdown]
# The motion is bang-bang in the tendon forces: at every instant one tendon sits on a bound
# (S = 100 %, the margin $\delta$ = 1 of this spec), with a switch where the link stops
# accelerating and starts braking. From the command line the same design is
# `tot solve my_arm.yaml`; `tot sweep my_arm.yaml --param tendons.0.pulleys.0.radius=0.1:0.3:9 ...`
# maps the minimum time against the pulley radius.
