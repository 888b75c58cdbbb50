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
# # 3. Minimum-time path following (paper Sec. 5 and 8)
#
# Along a path $q(s)$, $s \in [0, 1]$, the dynamics become $\tau = m_s(s)\,\ddot s + c_s(s)\,\dot s^2 + g_s(s)$
# (eq. 4). With $b = \dot s^2$ and $a = \ddot s$ the tension bounds are linear in $(a, b)$, and the
# fastest motion is the largest $\dot s(s)$ below the maximum-velocity curve (MVC) that starts and
# ends at rest. tot has four solvers behind one interface; every result is *certified* (tensions
# recomputed from the trajectory with the model and checked against the bounds).
#
# The problem: the two-link pulley manipulator of Sec. 8 (tip path $x = 4(s - 1/2)^3$, $y = s + 5$,
# least-squares allocation, tensions 5..95 N).

# %%
# %matplotlib inline
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

import tot
from tot.plots import solve as plotting

PROBLEMS = Path("../problems") if Path("../problems").exists() else Path("problems")
problem = tot.Problem.from_file(PROBLEMS / "two_link_pulley.yaml")
problem

# %% [markdown]
# ## Every solver on the same grid

# %%
N = 200
results = {name: tot.solve(problem, solver=name, grid=N) for name in tot.solver_names()}
ref = results["integrator"]
print(f"{'solver':13s} {'T [s]':>10s} {'rel. to integrator':>19s} {'solve [s]':>10s} {'violation [N]':>14s}  certified")
for name, r in results.items():
    print(f"{name:13s} {r.duration:10.6f} {(r.duration - ref.duration) / ref.duration:+19.2e} "
          f"{r.solve_time_s:10.3f} {r.certificate.max_violation:14.2e}  {r.certificate.ok}")

# %% [markdown]
# reachability and collocation solve the same discretized problem and agree to ~1e-6 (relative);
# the integrator integrates the exact switching curves, so it is the $N \to \infty$ limit (its
# grid profile, used for the samples, is interpolated on the same nodes). toppra poses its own,
# first-order discretization of the problem: at this $N$ its time is about 0.6 % longer (0.14 % at
# N = 1000). It enforces its constraints only at its grid points, so its certificate (which
# bounds every segment) reports a small violation: an outside cross-check, listed and drawn as
# uncertified, never a result.
#
# ## Phase plane with the MVC (Fig. 7b analogue)

# %%
plotting.phase_plane(list(results.values()), title="two-link manipulator: phase plane")

# %% [markdown]
# Markers are the integrator's switch points by kind; where the MVC rises far above the solution
# (near the singular point at $s \approx 0.5$) it is cut at the top of the axis and hatched,
# and the legend gives its true maximum.
#
# ## Tendon forces and saturation (Fig. 7a analogue)
#
# Bang-bang: at every instant some tendon sits on a bound (here the margin-shrunk 5..95 N),
# i.e. $S(t) = \delta = 0.9$, except at the switches, drawn on both sides of the jump.

# %%
plotting.tensions(ref, problem.model.tendon_names, problem.tension_box(), problem=problem,
                  title="tendon forces (integrator, least squares)")

# %%
plotting.saturation(list(results.values()), margin=problem.margin, problem=problem)

# %% [markdown]
# ## Convergence with N against the integrator
#
# The grid problem enforces the bounds at the start, midpoint and end of each segment (default
# scheme `linear`: $a$ linear on each segment, $b$ quadratic); its minimum time converges to the
# exact one as $N$ grows, like $N^{-2}$ (the error quarters when $N$ doubles; the fit below prints
# the measured order, about 1.9 here: the MVC's corners at the singular switch points cost a little).
# `scheme="constant"` (constant $a$ per segment) is first order.

# %%
Ns = [25, 50, 100, 200, 400]
T_exact = ref.duration
err = {"reachability": [abs(tot.solve(problem, solver="reachability", grid=n).duration - T_exact) / T_exact
                         for n in Ns]}  # collocation gives the same T_N to ~1e-6 (table above)
fig = Figure(figsize=(6.5, 3.6), layout="constrained")
ax = fig.subplots()
for name, e in err.items():
    ax.loglog(Ns, e, "o-" if name == "reachability" else "s--", mfc="none", label=name)
ax.loglog(Ns, err["reachability"][0] * (Ns[0] / np.array(Ns)), "k:", lw=0.8, label=r"slope $N^{-1}$")
ax.loglog(Ns, err["reachability"][0] * (Ns[0] / np.array(Ns)) ** 2, "k-.", lw=0.8, label=r"slope $N^{-2}$")
ax.set_xticks(Ns, [str(n) for n in Ns])
ax.xaxis.set_minor_locator(NullLocator())
ax.set_xlabel(r"grid segments $N$")
ax.set_ylabel(r"$|T_N - T_{\mathrm{integrator}}| / T_{\mathrm{integrator}}$")
ax.grid(alpha=0.3, which="both")
ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
for n, e in zip(Ns, err["reachability"]):
    print(f"N = {n:4d}: relative error {e:.2e}")
order = np.polyfit(np.log(Ns), np.log(err["reachability"]), 1)[0]
print(f"fitted order: {-order:.2f}")
fig

# %% [markdown]
# ## The trajectory in time
#
# `result.trajectory()` evaluates the certified solution at any $t$: $s(t)$ is piecewise quadratic
# (constant $\ddot s$ per segment), $q = q(s)$, and tensions come from the model. `resample(dt)`
# gives a uniform time grid for a controller; `write_csv` (or `tot solve --export csv --dt DT`)
# writes it with names and units.

# %%
traj = ref.trajectory()
smp = traj.resample(dt=0.002)
fig = Figure(figsize=(7, 4.5), layout="constrained")
ax1, ax2 = fig.subplots(2, 1, sharex=True)
for j, cname in enumerate(problem.model.coords):
    ax1.plot(smp.t, smp.q[:, j], label=cname)
    ax2.plot(smp.t, smp.qdot[:, j], label=cname)
ax1.set_ylabel(r"$q$ [rad]")
ax2.set_ylabel(r"$\dot q$ [rad/s]")
ax2.set_xlabel(r"time $t$ [s]")
for a in (ax1, ax2):
    a.grid(alpha=0.3)
    a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
Path("_build").mkdir(exist_ok=True)
print(smp, "->", smp.write_csv("_build/two_link_trajectory.csv"))
print(open("_build/two_link_trajectory.csv").readline())
fig
