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
# # 1. Modelling: from a spec to M, V, g and G
#
# A tot problem is a YAML spec (docs/spec.md): bars, nodes, tendons, and optionally a path.
# `tot.Problem.from_file` derives the model symbolically with CasADi (paper Sec. 7):
#
# * $M(q)$, the mass matrix (eq. 6), and $V(q, \dot q)$ from the Christoffel symbols (eq. 7),
# * $g(q)$, the gravity vector,
# * $G(q) = -H C^T D$, the tendon coupling: $\tau = G\,t$ (a tendon can only pull, $t \ge 0$).
#
# We look at the paper's two tensegrity plants: Plant 1 (two planar double-link arms joined by
# six tendons, Fig. 5) and Plant 2 (a two-stage 3D tensegrity, 21 coordinates, 30 tendons, Fig. 6).

# %%
# %matplotlib inline
from pathlib import Path

import numpy as np
from IPython.display import Image, display

import tot
from tot import allocation as alloc
from tot.plots.animation import animate, draw

PROBLEMS = Path("../problems") if Path("../problems").exists() else Path("problems")
plant1 = tot.Problem.from_file(PROBLEMS / "plant1.yaml")
plant1

# %% [markdown]
# ## Plant 1: the matrices at the start of the path
#
# `problem.model.eval(name, ...)` evaluates one compiled function to numpy. The generalized
# coordinates are absolute bar angles (rad).

# %%
model = plant1.model
q0 = plant1.q0
qdot = np.array([0.3, -0.2, 0.1, 0.4])  # some velocity [rad/s]
np.set_printoptions(precision=4, suppress=True)
print("coordinates:", model.coords)
print("tendons:    ", model.tendon_names)
print("M(q0) =\n", model.eval("M", q0))
print("V(q0, qdot) =\n", model.eval("V", q0, qdot))
print("g(q0) =", model.eval("g", q0), "(gravity is normal to the plane of motion)")
G = model.eval("G", q0)
print("G(q0) =\n", G)

# %% [markdown]
# Checks a modeller wants: $M$ is symmetric positive definite, $\dot M - 2V$ is skew-symmetric
# (the Christoffel form), and $G$ has full row rank $n$, so any torque $\tau$ can be produced
# by some tensions; the null space of $G$ ($m - n = 2$ dimensions) holds the *prestress*.

# %%
M = model.eval("M", q0)
h = 1e-6
Mdot = (model.eval("M", q0 + h * qdot) - model.eval("M", q0 - h * qdot)) / (2 * h)
N = Mdot - 2 * model.eval("V", q0, qdot)
print("eig M:", np.linalg.eigvalsh(M))
print("|Mdot - 2V + (Mdot - 2V)^T| =", np.abs(N + N.T).max())
print("rank G =", alloc.rank(G), " null-space dimension rho =", alloc.rho(G))

# %% [markdown]
# **Prestress.** With $\tau = 0$ (at rest, no gravity in the plane) the tensions must lie in
# $\mathrm{null}(G)$ and inside $0 \le t \le f_y$. The min-max allocation $\eta_\infty$ finds
# the prestress closest to mid-range (50 % of yield in every tendon): the structure is
# prestressable when the saturation $S < 1$.

# %%
rest = alloc.allocate(G, np.zeros(model.n), model.t_min, model.t_max, mode="minmax")
print("rest tensions [N]:", rest.t, " S =", round(rest.S, 4), rest.status.value)
print("G t =", G @ rest.t)
draw(plant1, tensions=rest.t, title="Plant 1 at q0, prestressed")

# %% [markdown]
# ## Plant 2: the 3D two-stage tensegrity
#
# Three ball-jointed bars (stage 1) and three free bars (stage 2): $n = 21$, $m = 30$. Rank
# and prestress are checked along the whole path (this is what `tot model` reports).

# %%
plant2 = tot.Problem.from_file(PROBLEMS / "plant2.yaml")
print(plant2)
m2 = plant2.model
ss = np.linspace(0, 1, 21)
c = plant2.coeffs(ss)
sv = np.linalg.svd(c.G, compute_uv=False)
print("rank G along the path:", sorted({alloc.rank(Gk) for Gk in c.G}),
      f" smallest sigma_min = {sv[:, -1].min():.3f}")
t_ls = alloc.least_squares_batch(c.G, np.zeros((len(ss), m2.n)), m2.t_min, m2.t_max)
print(f"least-squares rest tensions (G t = 0) along the path: min {t_ls.min():.1f} N, max {t_ls.max():.1f} N")
draw(plant2, tensions=t_ls[0], title="Plant 2 at q0 (least-squares prestress)")

# %% [markdown]
# ## A motion: Plant 1 along its path in minimum time
#
# The fast `reachability` solver on a coarse grid; the animation shows bars, nodes and every
# tendon coloured by its tension (the bar chart gives the values against the bounds).

# %%
res = tot.solve(plant1, solver="reachability", grid=100)
print(res)
gif = animate(res, out="_build/01", frames=16, fps=8)["gif"]
display(Image(filename=str(gif)))
