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
# # 2. Allocation and saturation (paper Sec. 2-4)
#
# Given a torque $\tau$ and a configuration $q$, every tension vector with $G t = \tau$ is
#
# $$t = G^+ \tau + G^\perp \eta \qquad (2)$$
#
# with free parameters $\eta$ in the null space. The *percent saturation*
#
# $$S(\eta) = \|D\,(G^\perp \eta + G^+ \tau - t_d)\|_\infty, \quad D = \mathrm{diag}(2/(f_y - t_{\min})),\ t_d = (t_{\min} + f_y)/2 \qquad (3)$$
#
# is 0 at mid-range and 1 when some tendon goes slack or yields. Two choices of $\eta$:
# least squares $\eta_2$ (closed form, Corollary 2) and min-max $\eta_\infty$ (a small LP, the
# smallest possible $S$).

# %%
# %matplotlib inline
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import tot
from tot import allocation as alloc
from tot.plots import saturation as ps
from tot.allocation.maps import one_dof_grid

PROBLEMS = Path("../problems") if Path("../problems").exists() else Path("problems")
sys1 = tot.Problem.from_file(PROBLEMS / "fig2_system1.yaml")  # pulley: G_1 = r [1, -1]
sys2 = tot.Problem.from_file(PROBLEMS / "fig2_system2.yaml")  # tensegrity link, two tendons
print(sys1.model.eval("G", [1.0]), sys2.model.eval("G", [1.0]))

# %% [markdown]
# ## Fig. 3: level curves of $S(\eta_p^*)$ over torque and geometry
#
# A grid over $\tau / f_y$ and $\theta$ (here 3-degree steps, 61 torque values; `tot saturation`
# makes the same maps at full resolution and writes them as CSV).

# %%
grids = {}
for name, p in (("system 1", sys1), ("system 2", sys2)):
    grids[name] = one_dof_grid(p.model, 0.6, (5.0, 175.0), 61, n_theta=57)
tau1, th1, Si1, _ = grids["system 1"]
tau2, th2, Si2, S22 = grids["system 2"]
ps.fig3([(tau1, th1, Si1, "system 1 (pulley), p = inf"), (tau2, th2, Si2, "system 2, p = inf"),
         (tau2, th2, S22, "system 2, p = 2")])

# %% [markdown]
# ## $\eta_2$ against $\eta_\infty$
#
# Min-max is never worse: $S(\eta_\infty) \le S(\eta_2)$ everywhere (Fig. 3b against 3c). How
# much torque each sustains at each $\theta$ (the largest $|\tau|$ with $S \le 1$, to the grid's
# resolution of 0.02 $f_y$):

# %%
def sustainable(tau, S):
    ok = S <= 1 + 1e-9
    return np.array([np.abs(tau)[row].max() if row.any() else 0.0 for row in ok])

sus_inf, sus_2, sus_1 = sustainable(tau2, Si2), sustainable(tau2, S22), sustainable(tau1, Si1)
print("S_inf <= S_2 everywhere:", bool(np.all(Si2 <= S22 + 1e-12)))
fig = Figure(figsize=(7, 3.6), layout="constrained")
ax = fig.subplots()
ax.plot(th2, sus_inf, label=r"system 2, $\eta_\infty$ (min-max)")
ax.plot(th2, sus_2, "--", label=r"system 2, $\eta_2$ (least squares)")
ax.plot(th1, sus_1, ":", label=r"system 1 (pulley), $\eta_\infty$")
ax.set_xlabel(r"$\theta$ [deg]")
ax.set_ylabel(r"sustainable $|\tau| / f_y$")
ax.grid(alpha=0.3)
ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
fig

# %% [markdown]
# The same comparison on a multi-DOF plant: Plant 1 along its path at rest and under a load.
# `least_squares_batch` allocates a whole path at once; `MinMaxAllocator` is the real-time
# min-max allocator (warm-started, microseconds per call).

# %%
plant1 = tot.Problem.from_file(PROBLEMS / "plant1.yaml")
s = np.linspace(0, 1, 101)
c = plant1.coeffs(s)
m1 = plant1.model
b = 3000.0  # sdot^2 [1/s^2] at zero path acceleration: tau = c_s b + g_s
tau = c.c_s * b + c.g_s
t2 = alloc.least_squares_batch(c.G, tau, m1.t_min, m1.t_max)
mm = alloc.MinMaxAllocator(m1.t_min, m1.t_max)
tinf = np.array([mm(Gk, tk).t for Gk, tk in zip(c.G, tau)])
box = plant1.box
fig = Figure(figsize=(7, 3.4), layout="constrained")
ax = fig.subplots()
ax.plot(s, 100 * box.saturation(t2), "--", label=r"$S(\eta_2)$")
ax.plot(s, 100 * box.saturation(tinf), label=r"$S(\eta_\infty)$")
ax.set_xlabel(r"path parameter $s$")
ax.set_ylabel(r"saturation $S$ [%]")
ax.set_title(rf"Plant 1 at $\dot s^2$ = {b:g} 1/s$^2$, $\ddot s = 0$", fontsize=10)
ax.grid(alpha=0.3)
ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
fig

# %% [markdown]
# ## The leverage advantage (Sec. 4)
#
# For a pulley robot $S_1 \le (\|\tau\|_\infty / r)(2/f_y)$; for a tensegrity
# $S_2 \le (k_1(q) + k_2(q)\,\|\tau\|_\infty / a)(2/f_y)$. With link length $a \gg r$ and
# $k_1 \approx 0$, $k_2 \approx 1$, the tensegrity sustains about $a / r$ times the torque.
# For Fig. 2 ($a = \sqrt 3/2$, $r = 1/10$):

# %%
a, r, f_y = np.sqrt(3) / 2, 0.1, 100.0
print(" theta   k_1 [N]   k_2    bound S_2 at |tau| = 5 N m   S_inf    pulley bound S_1")
for th in (30, 60, 90, 120, 150):
    G2 = sys2.model.eval("G", [np.radians(th)])
    k1, k2 = alloc.leverage_k(G2, sys2.model.t_min, sys2.model.t_max, a)
    tau5 = np.array([5.0])
    S_inf = alloc.allocate(G2, tau5, sys2.model.t_min, sys2.model.t_max).S
    print(f"{th:5d} {k1:9.3f} {k2:7.3f} {alloc.tensegrity_bound(G2, tau5, sys2.model.t_min, sys2.model.t_max):22.3f}"
          f" {S_inf:12.3f} {alloc.pulley_bound(tau5, r, f_y):14.3f}")
