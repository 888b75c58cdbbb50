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
# # 4. Smoothing and feedback (paper Sec. 6 and 8)
#
# The minimum-time answer is bang-bang: the tensions jump at every switch, which real tendon
# actuators cannot follow. `tot.smoothing.smooth` bounds the tension rates $|\dot t_j| \le R$
# (eq. 9) and returns a smooth minimum-time trajectory, a Result like the solvers'. Then
# `tot.control.simulate` tracks a reference on a *true* plant with parameter error and a
# disturbance, with the Sec. 6 controller (or without its robust term), optionally with
# first-order tendon actuators of time constant $T_a$.

# %%
# %matplotlib inline
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import tot
from tot.control import simulate
from tot.smoothing import smooth

PROBLEMS = Path("../problems") if Path("../problems").exists() else Path("problems")
problem = tot.Problem.from_file(PROBLEMS / "two_link_pulley.yaml")
bang = tot.solve(problem, solver="reachability", grid=200)
bang

# %% [markdown]
# ## The rate-bound trade-off
#
# A tighter bound on the tension rate costs time. Spline method (the paper's), 20 knots.

# %%
rates = [2000.0, 500.0]  # N/s
smooths = {R: smooth(problem, rate=R, knots=20, reference=bang) for R in rates}
print(f"bang-bang: T = {bang.duration:.4f} s")
for R, r in smooths.items():
    print(f"R = {R:6.0f} N/s: {r.status.value}, T = {r.duration:.4f} s (+{100 * (r.duration / bang.duration - 1):.1f} %), "
          f"certified {r.certificate.ok}")

# %%
fig = Figure(figsize=(7.5, 4.2), layout="constrained")
ax = fig.subplots()
ax.plot(bang.time, bang.tensions[:, 0], "k-", lw=1, label=f"bang-bang, T = {bang.duration:.3f} s")
for R, r in smooths.items():
    ax.plot(r.time, r.tensions[:, 0], label=rf"$|\dot t| \leq$ {R:g} N/s, T = {r.duration:.3f} s")
ax.set_xlabel(r"time $t$ [s]")
ax.set_ylabel(r"tension $t_1$ [N]")
ax.set_title("tendon t1: bang-bang against rate-bounded", fontsize=10)
ax.grid(alpha=0.3)
ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
fig

# %% [markdown]
# ## Tracking with and without the robust term
#
# True plant: 10 % parameter error, a sinusoidal disturbance of 5 % of the peak planned torque;
# controller at 500 Hz. Open loop replays the planned tensions; "nominal" is computed torque on
# the nominal model; "robust" adds the Sec. 6 robust term with the gain from condition (5).

# %%
ref = smooths[2000.0]
sims = {c: simulate(problem, ref, controller=c, uncertainty=0.1, disturbance=0.05, rate=500.0)
        for c in ("open-loop", "nominal", "robust")}
for c, sim in sims.items():
    print(f"{c:10s} max |z| = {sim.max_tracking_error:.2e} rad, clipped steps {sim.stats.get('clipped_steps')}")

# %% [markdown]
# ## Finite tendon bandwidth
#
# First-order tendon actuators $T_a \dot f = \hat t - f$: the robust controller with slower tendons.

# %%
for Ta in (0.005, 0.02):
    sims[rf"robust, $T_a$ = {Ta:g} s"] = simulate(problem, ref, controller="robust", uncertainty=0.1,
                                               disturbance=0.05, rate=500.0, T_a=Ta)
fig = Figure(figsize=(7.5, 4.0), layout="constrained")
ax = fig.subplots()
for label, sim in sims.items():
    ax.semilogy(sim.time, np.maximum(np.max(np.abs(sim.z), axis=1), 1e-12), label=label)
ax.axvline(ref.duration, color="k", ls=":", lw=0.8, label="end of the reference")
ax.set_ylim(bottom=1e-5)
ax.set_xlabel(r"time $t$ [s]")
ax.set_ylabel(r"tracking error $\max_i |z_i|$ [rad]")
ax.grid(alpha=0.3, which="both")
ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1), frameon=False)
for label, sim in sims.items():
    print(f"{label.replace('$', ''):24s} max |z| = {sim.max_tracking_error:.2e} rad")
fig
